//! Tree gravity against direct summation, conservation and determinism.

mod common;

use common::{disk, quantile, relative_errors, SplitMix};
use engine::gravity::{direct_field, tree_field};
use engine::kernel::{softened_force_factor, softened_potential_factor};
use engine::particles::PointMasses;

#[test]
fn tree_accuracy_on_the_disk_and_convergence_in_theta() {
    // The disk's own gravity: no star, whose exact pull would hide the errors.
    let d = disk(20_000, 1);
    let particles = PointMasses::new(&d.position, &d.mass, &d.softening).unwrap();
    let reference = direct_field(particles);
    let mut previous_median = f64::INFINITY;
    for &theta in &[1.0, 0.7, 0.5] {
        let field = tree_field(particles, theta).unwrap();
        let errors = relative_errors(&field.acceleration, &reference.acceleration);
        let (median, p99) = (quantile(&errors, 0.5), quantile(&errors, 0.99));
        eprintln!("theta {theta}: median {median:.2e} p99 {p99:.2e}");
        if theta == 0.7 {
            // Below the thesis code's tree at the same θ (median 7.7e-4, p99
            // 4.1e-3 on the 1e4 disk; tests/test_gravity.py compares the two).
            assert!(median <= 4e-4, "median relative error {median:.3e} at theta 0.7");
            assert!(p99 <= 4e-3, "99th percentile {p99:.3e} at theta 0.7");
        }
        assert!(median < 0.5 * previous_median, "error did not shrink with theta");
        previous_median = median;
    }
}

#[test]
fn tree_with_the_star_is_dominated_by_its_exact_pull() {
    let mut d = disk(10_000, 2);
    d.position.push([0.0, 0.0, 0.0]);
    d.mass.push(1.0);
    d.softening.push(0.4);
    let particles = PointMasses::new(&d.position, &d.mass, &d.softening).unwrap();
    let reference = direct_field(particles);
    let field = tree_field(particles, 0.7).unwrap();
    let median = quantile(&relative_errors(&field.acceleration, &reference.acceleration), 0.5);
    assert!(median <= 1e-5, "median relative error with the star {median:.3e}");
}

#[test]
fn tree_potential_matches_direct_summation() {
    let d = disk(5_000, 3);
    let particles = PointMasses::new(&d.position, &d.mass, &d.softening).unwrap();
    let reference = direct_field(particles);
    let field = tree_field(particles, 0.7).unwrap();
    let errors: Vec<f64> = field
        .potential
        .iter()
        .zip(&reference.potential)
        .map(|(p, q)| ((p - q) / q).abs())
        .collect();
    assert!(quantile(&errors, 0.99) < 1e-4);
}

#[test]
fn direct_summation_conserves_momentum() {
    let d = disk(2_000, 4);
    let particles = PointMasses::new(&d.position, &d.mass, &d.softening).unwrap();
    let field = direct_field(particles);
    let mut total = [0.0f64; 3];
    let mut scale = 0.0;
    for (a, m) in field.acceleration.iter().zip(&d.mass) {
        for i in 0..3 {
            total[i] += m * a[i];
            scale += (m * a[i]).abs();
        }
    }
    for t in total {
        assert!(t.abs() < 1e-13 * scale, "sum of m a = {t:e} against scale {scale:e}");
    }
}

#[test]
fn two_particles_feel_the_analytic_softened_force() {
    // Mutual softening (0.2 + 0.4)/2 = 0.3; separations on all three branches.
    for &r in &[0.15f64, 0.45, 0.75] {
        let pos = [[0.0, 0.0, 0.0], [r, 0.0, 0.0]];
        let mass = [2.0, 3.0];
        let soft = [0.2, 0.4];
        let field = direct_field(PointMasses::new(&pos, &mass, &soft).unwrap());
        let eps: f64 = 0.3;
        let u = r / eps;
        let expected =
            if u >= 2.0 { 3.0 / (r * r) } else { 3.0 * r / eps.powi(3) * softened_force_factor(u) };
        assert!((field.acceleration[0][0] - expected).abs() < 1e-14 * expected, "r = {r}");
        assert!((field.acceleration[1][0] + 2.0 / 3.0 * expected).abs() < 1e-14 * expected);
        let phi = 3.0 / eps * softened_potential_factor(u);
        assert!((field.potential[0] - phi).abs() < 1e-14 * phi.abs());
        if u >= 2.0 {
            assert!((field.potential[0] + 3.0 / r).abs() < 1e-14 * 3.0 / r);
        }
    }
}

#[test]
fn results_are_identical_for_one_and_two_threads() {
    // Large enough for the tree's build and walk to split their work between threads.
    let (large, small) = (disk(40_000, 5), disk(5_000, 5));
    let tree_particles = PointMasses::new(&large.position, &large.mass, &large.softening).unwrap();
    let particles = PointMasses::new(&small.position, &small.mass, &small.softening).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| (tree_field(tree_particles, 0.7).unwrap(), direct_field(particles)))
    };
    assert!(run(1) == run(2), "results differ between 1 and 2 threads");
}

#[test]
fn coincident_and_clustered_particles_do_not_break_the_tree() {
    let mut rng = SplitMix(9);
    let mut pos = vec![[1.0, 1.0, 1.0]; 50];
    for _ in 0..500 {
        pos.push([rng.uniform(), rng.uniform() * 1e-9, rng.uniform()]);
    }
    let mass = vec![1e-3; pos.len()];
    let soft = vec![0.01; pos.len()];
    let particles = PointMasses::new(&pos, &mass, &soft).unwrap();
    let reference = direct_field(particles);
    let field = tree_field(particles, 0.7).unwrap();
    let errors = relative_errors(&field.acceleration, &reference.acceleration);
    // The sheet's in-plane pull is a small residual, as in a disk: allow its
    // relative error the disk's 99th-percentile scale.
    assert!(errors.iter().all(|e| e.is_finite()));
    assert!(quantile(&errors, 0.5) < 1e-3 && quantile(&errors, 0.99) < 1e-2);
}

#[test]
fn bad_input_is_an_error_naming_the_argument() {
    let pos = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let err = |e: engine::EngineError| match e {
        engine::EngineError::InvalidArgument { argument, .. } => argument,
        other => panic!("unexpected error {other}"),
    };
    assert_eq!(err(PointMasses::new(&pos, &[1.0], &[0.1, 0.1]).err().unwrap()), "mass");
    assert_eq!(err(PointMasses::new(&pos, &[1.0, -1.0], &[0.1, 0.1]).err().unwrap()), "mass");
    assert_eq!(err(PointMasses::new(&pos, &[1.0, 1.0], &[0.1, -0.1]).err().unwrap()), "softening");
    let nan = [[0.0, f64::NAN, 0.0], [1.0, 0.0, 0.0]];
    assert_eq!(err(PointMasses::new(&nan, &[1.0, 1.0], &[0.1, 0.1]).err().unwrap()), "pos");
    let ok = PointMasses::new(&pos, &[1.0, 1.0], &[0.1, 0.1]).unwrap();
    assert_eq!(err(tree_field(ok, 0.0).err().unwrap()), "theta");
}
