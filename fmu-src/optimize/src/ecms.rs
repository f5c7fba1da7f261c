//! The equivalent consumption minimization strategy (ECMS), a causal policy: at each sample
//! the split minimises the equivalent fuel rate H = ψ(P_ice) + s(SOC) λ_ref P_batt(P_em),
//! where λ_ref [l/J] converts battery power to fuel and the equivalence factor has a SOC
//! feedback s(SOC) = s0 + k_p (SOC_ref − SOC) that sustains the charge. Plain Rust, no
//! allocation per call: usable inside the Controller FMU.

use crate::model::Split;
use crate::plant::Plant;

/// The powers of one sample \[W\] (eq. 4.1: p_prop = p_ice + p_em + p_brake).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PowerSplit {
    pub p_ice: f64,
    pub p_em: f64,
    pub p_brake: f64,
}

/// ECMS parameters with the plant model it optimises on.
#[derive(Debug, Clone, PartialEq)]
pub struct Ecms<P> {
    pub plant: P,
    /// Equivalence factor at SOC_ref.
    pub s0: f64,
    /// SOC feedback gain [1/unit SOC].
    pub k_p: f64,
    pub soc_ref: f64,
    /// Fuel per joule of battery energy at s = 1 [l/J] (the engine's marginal fuel).
    pub lambda_ref: f64,
    /// Candidate EM powers evaluated between the limits (besides the kinks).
    pub n_candidates: usize,
}

impl<P: Plant> Ecms<P> {
    /// λ_ref from the plant's fuel curve between 10 and 20 kW, s0 = 1, k_p = 2, SOC_ref 0.6.
    pub fn new(plant: P) -> Self {
        let lambda_ref = (plant.fuel_rate(20e3) - plant.fuel_rate(10e3)) / 10e3;
        Ecms { plant, s0: 1.0, k_p: 2.0, soc_ref: 0.6, lambda_ref, n_candidates: 64 }
    }
}

/// The ECMS split for a demand \[W\] at a SOC. Candidates: a uniform grid over the EM range and
/// the kinks of H (0, the limits, pure electric, the ICE at its limit); a candidate that
/// would leave the SOC window or overload the ICE is skipped; P_em = 0 with the ICE at
/// max(P_prop, 0) is the fallback. A non-finite demand or SOC gives the all-zero split (no
/// panic, no NaN out).
///
/// ```
/// use hev_optimize::convex::AccurateModel;
/// use hev_optimize::ecms::{ecms_split, Ecms};
/// let policy = Ecms { s0: 0.69, k_p: 2.0, ..Ecms::new(AccurateModel::default_for(1.0).unwrap()) };
/// let u = ecms_split(-8e3, 0.6, &policy); // braking: the EM regenerates
/// assert!(u.p_em < 0.0 && u.p_ice == 0.0);
/// let u = ecms_split(15e3, 0.6, &policy);
/// assert!((15e3 - u.p_ice - u.p_em - u.p_brake).abs() < 1e-9); // eq. 4.1
/// ```
pub fn ecms_split<P: Plant>(p_prop: f64, soc: f64, params: &Ecms<P>) -> PowerSplit {
    if !(p_prop.is_finite() && soc.is_finite()) {
        return PowerSplit::default();
    }
    let pl = &params.plant;
    let (lo, hi) = pl.p_em_range();
    let (soc_lo, soc_hi) = pl.soc_range();
    let s = params.s0 + params.k_p * (params.soc_ref - soc);
    let lambda = s * params.lambda_ref;
    let mut best = (f64::INFINITY, PowerSplit { p_ice: p_prop.max(0.0), p_em: 0.0, p_brake: p_prop.min(0.0) });
    let n = params.n_candidates.max(2);
    let kinks = [0.0, lo, hi, p_prop.clamp(lo, hi), (p_prop - pl.p_ice_max()).clamp(lo, hi)];
    let grid = (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64);
    for p_em in kinks.into_iter().chain(grid) {
        let next = soc + pl.dsoc(p_em);
        if (next < soc_lo && p_em > 0.0) || (next > soc_hi && p_em < 0.0) {
            continue;
        }
        let Some((p_ice, p_brake, fuel)) = pl.step(p_prop, p_em) else { continue };
        let h = fuel / pl.ts() + lambda * pl.battery_power(p_em);
        if h < best.0 - 1e-15 {
            best = (h, PowerSplit { p_ice, p_em, p_brake });
        }
    }
    best.1
}

/// Runs ECMS over a demand from `soc0` on the plant (the quasi-static simulation).
pub fn simulate<P: Plant>(params: &Ecms<P>, p_prop: &[f64], soc0: f64) -> Split {
    let pl = &params.plant;
    let mut split = Split { ts: pl.ts(), p_prop: p_prop.to_vec(), soc: vec![soc0], ..Default::default() };
    let mut soc = soc0;
    for &p in p_prop {
        let u = ecms_split(p, soc, params);
        soc += pl.dsoc(u.p_em);
        split.fuel += pl.step(p, u.p_em).map_or(0.0, |s| s.2);
        split.p_ice.push(u.p_ice);
        split.p_em.push(u.p_em);
        split.p_brake.push(u.p_brake);
        split.soc.push(soc);
    }
    split
}

/// Tunes s0 by bisection so that the final SOC equals the start (charge sustaining on this
/// cycle: the non-causal best ECMS, a reference for the causal one). Returns s0 and the run.
pub fn tune_s0<P: Plant + Clone>(params: &Ecms<P>, p_prop: &[f64], soc0: f64) -> (f64, Split) {
    let run = |s0: f64| simulate(&Ecms { s0, ..params.clone() }, p_prop, soc0);
    let (mut a, mut b) = (0.0, 5.0);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        // a higher s0 makes battery energy dearer: more charging, higher final SOC
        if run(m).soc.last().copied().unwrap_or(soc0) > soc0 {
            b = m;
        } else {
            a = m;
        }
    }
    let s0 = 0.5 * (a + b);
    (s0, run(s0))
}
