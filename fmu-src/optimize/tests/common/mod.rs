//! Demands shared by the integration tests.
#![allow(clippy::unwrap_used, dead_code)]

use hev_optimize::model::{PowerDemand, Vehicle};
use hev_physics::cycle::DriveCycle;

/// The NEDC's quasi-static demand (eq. 4.2) at 1 s samples.
pub fn nedc() -> PowerDemand {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles/NEDC.csv");
    let c = DriveCycle::from_csv(&std::fs::read_to_string(&path).unwrap(), "NEDC.csv").unwrap();
    PowerDemand::from_cycle(&c, &Vehicle::default(), 1.0).unwrap()
}

/// A deterministic demand [W] with driving and braking phases (pseudo-random, LCG).
pub fn synthetic(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|k| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let r = (s >> 33) as f64 / (1u64 << 31) as f64; // [0, 1)
            12e3 * (k as f64 * 0.37).sin() + 16e3 * (r - 0.5)
        })
        .collect()
}
