//! Generates the straight-line code of the Cartesian multipole algebra
//! (src/multipole.rs) for one expansion order: with every index a literal,
//! the compiler keeps the coefficients in registers instead of walking tables.

use std::fmt::Write as _;
use std::path::Path;

/// Highest order of moments, coefficients and local expansions (5: beyond the hexadecapole).
const ORDER: usize = 5;

fn count_up_to(n: usize) -> usize {
    (n + 1) * (n + 2) * (n + 3) / 6
}

/// Multi-indices ordered by degree, then by descending x and y exponent.
fn exponents() -> Vec<[usize; 3]> {
    let mut out = Vec::new();
    for degree in 0..=ORDER {
        for x in (0..=degree).rev() {
            for y in (0..=degree - x).rev() {
                out.push([x, y, degree - x - y]);
            }
        }
    }
    out
}

fn index_of(all: &[[usize; 3]], k: [usize; 3]) -> usize {
    all.iter().position(|e| *e == k).expect("multi-index within the order")
}

fn degree(k: [usize; 3]) -> usize {
    k[0] + k[1] + k[2]
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// C(k, j) for multi-indices.
fn multi_binomial(k: [usize; 3], j: [usize; 3]) -> f64 {
    binomial(k[0], j[0]) * binomial(k[1], j[1]) * binomial(k[2], j[2])
}

/// k! = k_x! k_y! k_z! for a multi-index.
fn factorial(k: [usize; 3]) -> f64 {
    k.iter().map(|&n| (1..=n).product::<usize>() as f64).product()
}

fn leq(j: [usize; 3], k: [usize; 3]) -> bool {
    j[0] <= k[0] && j[1] <= k[1] && j[2] <= k[2]
}

fn minus(k: [usize; 3], j: [usize; 3]) -> [usize; 3] {
    [k[0] - j[0], k[1] - j[1], k[2] - j[2]]
}

/// Joins `terms` with " + ", or "T::splat(0.0)" when there are none (generic code).
fn typed_sum(terms: &[String]) -> String {
    if terms.is_empty() {
        "T::splat(0.0)".to_string()
    } else {
        terms.join(" + ")
    }
}

/// Joins `terms` with " + ", or "0.0" when there are none.
fn sum(terms: &[String]) -> String {
    if terms.is_empty() {
        "0.0".to_string()
    } else {
        terms.join(" + ")
    }
}

fn main() {
    let e = exponents();
    let n = e.len();
    assert_eq!(n, count_up_to(ORDER));
    let mut code = String::new();
    let w = &mut code;
    writeln!(w, "/// Highest order kept in moments, coefficients and local expansions.").unwrap();
    writeln!(w, "pub const ORDER: usize = {ORDER};").unwrap();
    writeln!(w, "/// Number of moments per cell, and of coefficients of a local expansion.")
        .unwrap();
    writeln!(w, "pub const N_MOMENTS: usize = {n};").unwrap();

    // d^k for every k, from powers of the components.
    writeln!(w, "#[inline(always)]\nfn monomials(d: [f64; 3]) -> [f64; N_MOMENTS] {{").unwrap();
    for axis in 0..3 {
        writeln!(w, "    let p{axis}_0 = 1.0f64;").unwrap();
        for power in 1..=ORDER {
            writeln!(w, "    let p{axis}_{power} = p{axis}_{} * d[{axis}];", power - 1).unwrap();
        }
    }
    let items: Vec<String> =
        e.iter().map(|k| format!("p0_{} * p1_{} * p2_{}", k[0], k[1], k[2])).collect();
    writeln!(w, "    [{}]\n}}", items.join(", ")).unwrap();

    // Taylor coefficients of 1/r by the recurrence of Duan & Krasny (2001),
    // for one cell (f64) or several side by side (Lanes).
    writeln!(
        w,
        "#[inline(always)]\nfn taylor_coefficients<T: Real>(r: [T; 3]) -> [T; N_MOMENTS] {{"
    )
    .unwrap();
    writeln!(w, "    let inv_r2 = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).recip();").unwrap();
    writeln!(w, "    let mut a = [T::splat(0.0); N_MOMENTS];\n    a[0] = inv_r2.sqrt();").unwrap();
    for (p, k) in e.iter().enumerate().skip(1) {
        let d = degree(*k) as f64;
        let mut first = Vec::new();
        let mut second = Vec::new();
        for i in 0..3 {
            if k[i] >= 1 {
                let mut lower = *k;
                lower[i] -= 1;
                first.push(format!("r[{i}] * a[{}]", index_of(&e, lower)));
            }
            if k[i] >= 2 {
                let mut lower = *k;
                lower[i] -= 2;
                second.push(format!("a[{}]", index_of(&e, lower)));
            }
        }
        let first_weight = (2.0 * d - 1.0) / d;
        let second_weight = (d - 1.0) / d;
        writeln!(
            w,
            "    a[{p}] = -(T::splat({first_weight:?}) * ({}) + T::splat({second_weight:?}) * ({})) * inv_r2;",
            typed_sum(&first),
            typed_sum(&second)
        )
        .unwrap();
    }
    writeln!(w, "    a\n}}").unwrap();

    // 1/k! of every multi-index: moments are kept divided by it.
    let inverse_factorials: Vec<String> =
        e.iter().map(|k| format!("{:?}", 1.0 / factorial(*k))).collect();
    writeln!(w, "/// 1/k! of every multi-index k.").unwrap();
    writeln!(
        w,
        "pub const INVERSE_FACTORIAL: [f64; N_MOMENTS] = [{}];",
        inverse_factorials.join(", ")
    )
    .unwrap();

    // Moment-to-local, scaled: l! Λ_l −= Σ_k (k + l)! a_{k+l} M_k/k!, |k| + |l| ≤ ORDER,
    // |k| ≠ 1; with the derivatives (k + l)! a_{k+l} formed once per cell, one
    // product per term.
    writeln!(
        w,
        "#[inline(always)]\nfn translate<T: Real>(scaled_local: &mut [T; N_MOMENTS], a: &[T; N_MOMENTS], m: &[T; N_MOMENTS]) {{"
    )
    .unwrap();
    let derivatives: Vec<String> = e
        .iter()
        .enumerate()
        .map(|(p, k)| {
            let f = factorial(*k);
            if f == 1.0 {
                format!("a[{p}]")
            } else {
                format!("T::splat({f:?}) * a[{p}]")
            }
        })
        .collect();
    writeln!(w, "    let d = [{}];", derivatives.join(", ")).unwrap();
    for (l, lk) in e.iter().enumerate() {
        let mut terms = Vec::new();
        for (k, kk) in e.iter().enumerate() {
            if degree(*kk) == 1 || degree(*lk) + degree(*kk) > ORDER {
                continue;
            }
            let total = [lk[0] + kk[0], lk[1] + kk[1], lk[2] + kk[2]];
            terms.push(format!("d[{}] * m[{k}]", index_of(&e, total)));
        }
        writeln!(w, "    scaled_local[{l}] = scaled_local[{l}] - ({});", typed_sum(&terms))
            .unwrap();
    }
    writeln!(w, "}}").unwrap();

    // Moment shift (M2M) of moments divided by k!: out_k += Σ_{j ≤ k} d^{k−j}/(k−j)! M_j/j!,
    // `d` holding the scaled powers d^n/n!.
    writeln!(
        w,
        "#[inline(always)]\nfn shift_moments(out: &mut [f64; N_MOMENTS], d: &[f64; N_MOMENTS], m: &[f64; N_MOMENTS]) {{"
    )
    .unwrap();
    for (k, kk) in e.iter().enumerate() {
        let terms: Vec<String> = e
            .iter()
            .enumerate()
            .filter(|(_, jj)| leq(**jj, *kk))
            .map(|(j, jj)| format!("d[{}] * m[{j}]", index_of(&e, minus(*kk, *jj))))
            .collect();
        writeln!(w, "    out[{k}] += {};", sum(&terms)).unwrap();
    }
    writeln!(w, "}}").unwrap();

    // Local shift (L2L): out_l = Σ_{j ≥ l} C(j, l) d^{j−l} Λ_j.
    writeln!(
        w,
        "#[inline(always)]\nfn shift_local(d: &[f64; N_MOMENTS], local: &[f64; N_MOMENTS]) -> [f64; N_MOMENTS] {{"
    )
    .unwrap();
    let items: Vec<String> = e
        .iter()
        .map(|ll| {
            let terms: Vec<String> = e
                .iter()
                .enumerate()
                .filter(|(_, jj)| leq(*ll, **jj))
                .map(|(j, jj)| {
                    let c = multi_binomial(*jj, *ll);
                    format!("{c:?} * d[{}] * local[{j}]", index_of(&e, minus(*jj, *ll)))
                })
                .collect();
            sum(&terms)
        })
        .collect();
    writeln!(w, "    [{}]\n}}", items.join(",\n     ")).unwrap();

    // Gradient of a local expansion at offset s: ∂_i Σ_l Λ_l s^l.
    writeln!(
        w,
        "#[inline(always)]\nfn local_gradient(local: &[f64; N_MOMENTS], s: &[f64; N_MOMENTS]) -> [f64; 3] {{"
    )
    .unwrap();
    let items: Vec<String> = (0..3)
        .map(|i| {
            let terms: Vec<String> = e
                .iter()
                .enumerate()
                .filter(|(_, ll)| ll[i] > 0)
                .map(|(l, ll)| {
                    let mut lower = *ll;
                    lower[i] -= 1;
                    format!("{:?} * local[{l}] * s[{}]", ll[i] as f64, index_of(&e, lower))
                })
                .collect();
            sum(&terms)
        })
        .collect();
    writeln!(w, "    [{}]\n}}", items.join(",\n     ")).unwrap();

    let out = Path::new(&std::env::var("OUT_DIR").unwrap()).join("multipole_terms.rs");
    std::fs::write(out, code).unwrap();
    println!("cargo:rerun-if-changed=build.rs");
}
