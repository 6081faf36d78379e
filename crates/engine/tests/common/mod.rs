#![allow(dead_code)]
//! Shared fixtures for the engine's integration tests.

/// A small deterministic generator (SplitMix64) for test configurations.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The disk of the gravity accuracy tests: `n` gas particles of a 0.01 Msun
/// disk from 1 to 25 AU with Σ ∝ R^-1.5 and H/R = 0.05, gas softening from
/// SPEC §3, and a 1 M_Jup planet at 5.2 AU (ε = r_H/5) as the last particle.
pub struct Disk {
    pub position: Vec<[f64; 3]>,
    pub mass: Vec<f64>,
    pub softening: Vec<f64>,
}

pub fn disk(n: usize, seed: u64) -> Disk {
    let (r_in, r_out, disk_mass, aspect) = (1.0f64, 25.0f64, 0.01, 0.05);
    let m_gas = disk_mass / n as f64;
    let eps_gas = (m_gas / (4.0 / 3.0 * std::f64::consts::PI * 3.73e-5)).cbrt();
    let mut rng = SplitMix(seed);
    let mut d = Disk { position: Vec::new(), mass: Vec::new(), softening: Vec::new() };
    for _ in 0..n {
        let s = rng.uniform() * (r_out.sqrt() - r_in.sqrt()) + r_in.sqrt();
        let r = s * s;
        let phi = 2.0 * std::f64::consts::PI * rng.uniform();
        let z = aspect * r * rng.normal();
        d.position.push([r * phi.cos(), r * phi.sin(), z]);
        d.mass.push(m_gas);
        d.softening.push(eps_gas);
    }
    let m_jup = 9.547919e-4;
    let hill = 5.2 * (m_jup / 3.0f64).cbrt();
    d.position.push([5.2, 0.0, 0.0]);
    d.mass.push(m_jup);
    d.softening.push(hill / 5.0);
    d
}

/// Relative acceleration errors |a − a_ref|/|a_ref| of each particle.
pub fn relative_errors(acc: &[[f64; 3]], reference: &[[f64; 3]]) -> Vec<f64> {
    acc.iter()
        .zip(reference)
        .map(|(a, r)| {
            let e = ((a[0] - r[0]).powi(2) + (a[1] - r[1]).powi(2) + (a[2] - r[2]).powi(2)).sqrt();
            e / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
        })
        .collect()
}

/// The q-quantile (0 ≤ q ≤ 1) of a sample.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}
