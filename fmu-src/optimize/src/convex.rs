//! The convex programs of the more accurate model (thesis §5.2 "a more accurate model, that is
//! still convex"; the model, [`AccurateModel`], in [`crate::accurate`]): one interval as an LP
//! or as an SOCP, with the constant-efficiency EM or the ElectricMachine's DC machine
//! ([`MachinePlant`]), and the horizon study.
//!
//! In the LP the convex battery curve is replaced by tangents (P_batt ≥ each tangent: an
//! outer approximation), the fuel by the hull pieces. The relaxation P_batt ≥ g(P_em) is
//! exact in value: any slack can be turned into more EM power plus braking (P_brake has no
//! lower bound).

pub use crate::accurate::{
    AccurateModel, Affine, FuelCurve, HULL_TOL_L_PER_S, lower_convex_hull, max_affine, simplified_convex_hull,
};
use crate::lp::{Certificate, Lp, LpSolution};
use crate::machine::MachinePlant;
use crate::model::{PowerDemand, Split};
use crate::plant::Plant;

/// The LP of the accurate model for one interval (variables: P_ice, P_em, ψ, P_batt per
/// sample, SOC per instant; kW, %, ml internally).
pub struct AccurateLp {
    pub lp: Lp,
    pub n: usize,
}

/// One solved interval.
pub struct AccurateSolution {
    pub split: Split,
    pub lp: AccurateLp,
    pub solution: LpSolution,
    /// The battery power of the LP \[W\] (≥ the exact curve; equal where it matters).
    pub p_batt: Vec<f64>,
}

impl AccurateSolution {
    pub fn certificate(&self) -> Certificate {
        self.lp.lp.certificate(&self.solution.x, &self.solution.z)
    }
}

/// Solves the accurate convex problem on `p_prop` \[W\] from `soc0` to `soc_end`, with
/// `n_tangents` tangents per side for the battery curve. The split's fuel is the hull fuel of
/// its P_ice, its SOC the LP's (P_batt from the LP).
pub fn solve_interval(m: &AccurateModel, p_prop: &[f64], soc0: f64, soc_end: f64, n_tangents: usize) -> Result<AccurateSolution, String> {
    let n = p_prop.len();
    if n == 0 {
        return Err("an optimization interval needs at least one sample".into());
    }
    let (ice, em, psi, bat, soc) = (|k| k, |k| n + k, |k| 2 * n + k, |k| 3 * n + k, |k| 4 * n + k);
    let mut lp = Lp::new(5 * n + 1);
    for k in 0..n {
        lp.q[psi(k)] = m.ts; // ψ in ml/s
    }
    let c = 100.0 * m.ts * 1e3 / m.energy_capacity_j();
    lp.eq(vec![(soc(0), 1.0)], 100.0 * soc0);
    lp.eq(vec![(soc(n), 1.0)], 100.0 * soc_end);
    for k in 0..n {
        lp.eq(vec![(soc(k + 1), 1.0), (soc(k), -1.0), (bat(k), c)], 0.0);
    }
    let tangents = m.battery_tangents(n_tangents.max(1));
    let (em_lo, em_hi) = m.em_range();
    for (k, &pp) in p_prop.iter().enumerate() {
        lp.le(vec![(ice(k), -1.0)], 0.0);
        lp.le(vec![(ice(k), 1.0)], m.p_ice_max / 1e3);
        lp.le(vec![(em(k), 1.0)], em_hi / 1e3);
        lp.le(vec![(em(k), -1.0)], -em_lo / 1e3);
        lp.le(vec![(ice(k), -1.0), (em(k), -1.0)], -pp / 1e3);
        // ψ ≥ a + b P_ice [ml/s] with P in kW: 1e3 a + 1e6 b P
        for h in &m.hull {
            lp.le(vec![(ice(k), 1e6 * h.b), (psi(k), -1.0)], -1e3 * h.a);
        }
        for t in &tangents {
            lp.le(vec![(em(k), t.b), (bat(k), -1.0)], -t.a / 1e3);
        }
        lp.le(vec![(bat(k), 1.0)], m.u * m.i_discharge_max / 1e3);
        lp.le(vec![(bat(k), -1.0)], m.u * m.i_charge_max / 1e3);
    }
    for k in 1..n {
        lp.le(vec![(soc(k), 1.0)], 100.0 * m.soc_max);
        lp.le(vec![(soc(k), -1.0)], -100.0 * m.soc_min);
    }
    let solution = lp.solve()?;
    let x = &solution.x;
    // Make the split exact on the model's own curves: the EM power is the one whose exact
    // battery power is the LP's P_batt (any relaxation slack becomes EM power that the brake
    // absorbs), and a tangent error that leaves power missing is covered by the ICE.
    let p_batt: Vec<f64> = (0..n).map(|k| x[bat(k)] * 1e3).collect();
    let mut p_ice: Vec<f64> = (0..n).map(|k| (x[ice(k)] * 1e3).max(0.0)).collect();
    let mut p_em = Vec::with_capacity(n);
    let mut p_brake = Vec::with_capacity(n);
    for k in 0..n {
        let e = m.em_for_battery_power(p_batt[k]).unwrap_or(x[em(k)] * 1e3);
        let rest = p_prop[k] - p_ice[k] - e;
        if rest > 0.0 {
            p_ice[k] += rest;
        }
        p_em.push(e);
        p_brake.push(rest.min(0.0));
    }
    let soc: Vec<f64> = (0..=n).map(|k| x[soc(k)] / 100.0).collect();
    let fuel = p_ice.iter().map(|&p| m.ts * max_affine(&m.hull, p)).sum();
    let split = Split { ts: m.ts, p_prop: p_prop.to_vec(), p_ice, p_em, p_brake, soc, fuel };
    Ok(AccurateSolution { split, lp: AccurateLp { lp, n }, solution, p_batt })
}

/// How the convex battery curve enters the optimization.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatteryForm {
    /// An LP with this many tangents per side (an outer approximation).
    Tangents(usize),
    /// Second-order cones (exact).
    Cone,
}

/// Solves one interval of the accurate problem in the given form.
pub fn solve(m: &AccurateModel, p_prop: &[f64], soc0: f64, soc_end: f64, form: BatteryForm) -> Result<AccurateSolution, String> {
    match form {
        BatteryForm::Tangents(n) => solve_interval(m, p_prop, soc0, soc_end, n),
        BatteryForm::Cone => solve_interval_socp(m, p_prop, soc0, soc_end),
    }
}

/// The horizon study on the accurate model (as [`crate::linear::split_with_horizon`]).
pub fn split_with_horizon(m: &AccurateModel, demand: &PowerDemand, horizon: usize, form: BatteryForm) -> Result<Split, String> {
    if horizon <= 1 {
        let p_ice: Vec<f64> = demand.p_prop.iter().map(|&p| p.max(0.0)).collect();
        let fuel = p_ice.iter().map(|&p| m.ts * max_affine(&m.hull, p)).sum();
        return Ok(Split {
            ts: m.ts,
            p_prop: demand.p_prop.clone(),
            p_brake: demand.p_prop.iter().map(|&p| p.min(0.0)).collect(),
            p_em: vec![0.0; demand.len()],
            soc: vec![m.soc_start; demand.len() + 1],
            p_ice,
            fuel,
        });
    }
    let mut split = Split::default();
    let mut a = 0;
    while a < demand.len() {
        let b = (a + horizon).min(demand.len());
        split.extend(solve(m, &demand.p_prop[a..b], m.soc_start, m.soc_start, form)?.split);
        a = b;
    }
    Ok(split)
}

/// The same problem with the battery as second-order cones instead of tangents (exact
/// convex, no approximation error): per sample the currents I⁺, I⁻ ≥ 0 (discharge, charge),
/// P_batt = U (I⁺ − I⁻), the losses L_d ≥ R_d I⁺², L_c ≥ R_c I⁻² (each a rotated cone),
/// P_batt − P_t ≥ L_d + L_c, P_t ≥ P_em/η_em and P_t ≥ η_em P_em. As for the tangent LP, the
/// relaxation is exact in value and the split is made exact on the true curve.
pub fn solve_interval_socp(m: &AccurateModel, p_prop: &[f64], soc0: f64, soc_end: f64) -> Result<AccurateSolution, String> {
    socp(m, None, p_prop, soc0, EndSoc::Exact(soc_end))
}

/// The same SOCP with the ElectricMachine's DC machine instead of the constant η_em
/// ([`MachinePlant`], its samples those of `p_prop`): per sample the EM's own power range, and
/// P_t − P_em ≥ a_k P_em² with a_k = R / (k ω_k)² (one more rotated cone), P_em = 0 at standstill.
pub fn solve_interval_socp_machine(mp: &MachinePlant, p_prop: &[f64], soc0: f64, soc_end: f64) -> Result<AccurateSolution, String> {
    if mp.omega.len() < p_prop.len() {
        return Err(format!("the machine plant has {} samples, the demand {}", mp.omega.len(), p_prop.len()));
    }
    socp(&mp.base, Some(mp), p_prop, soc0, EndSoc::Exact(soc_end))
}

/// [`solve_interval_socp_machine`] with a soft end: SOC_end ≤ `soc_target`, and each percent
/// short of it costs `price_ml_per_pct` ml of fuel in the objective. For windows that cannot
/// bring the SOC back (a launch at full power: the DC machine can hardly charge at low speed);
/// with a price above the hard constraint's multiplier it reaches the target whenever it can.
pub fn solve_interval_socp_machine_soft(mp: &MachinePlant, p_prop: &[f64], soc0: f64, soc_target: f64, price_ml_per_pct: f64) -> Result<AccurateSolution, String> {
    if mp.omega.len() < p_prop.len() {
        return Err(format!("the machine plant has {} samples, the demand {}", mp.omega.len(), p_prop.len()));
    }
    socp(&mp.base, Some(mp), p_prop, soc0, EndSoc::AtMost { target: soc_target, price_ml_per_pct })
}

/// The end condition of a SOCP interval.
#[derive(Debug, Clone, Copy, PartialEq)]
enum EndSoc {
    Exact(f64),
    AtMost { target: f64, price_ml_per_pct: f64 },
}

fn socp(m: &AccurateModel, machine: Option<&MachinePlant>, p_prop: &[f64], soc0: f64, end: EndSoc) -> Result<AccurateSolution, String> {
    let n = p_prop.len();
    if n == 0 {
        return Err("an optimization interval needs at least one sample".into());
    }
    // variables: kW for powers, A for currents, % for SOC
    let v = |k: usize, j: usize| 9 * k + j;
    let (ice, em, psi, pt, bat, ip, im, ld, lc) = (0, 1, 2, 3, 4, 5, 6, 7, 8);
    let soc = |k: usize| 9 * n + k;
    let mut lp = Lp::new(10 * n + 1);
    for k in 0..n {
        lp.q[v(k, psi)] = m.ts;
    }
    let c = 100.0 * m.ts * 1e3 / m.energy_capacity_j();
    lp.eq(vec![(soc(0), 1.0)], 100.0 * soc0);
    match end {
        EndSoc::Exact(soc_end) => lp.eq(vec![(soc(n), 1.0)], 100.0 * soc_end),
        EndSoc::AtMost { target, price_ml_per_pct } => {
            lp.le(vec![(soc(n), 1.0)], 100.0 * target);
            lp.le(vec![(soc(n), -1.0)], -100.0 * m.soc_min);
            lp.q[soc(n)] = -price_ml_per_pct;
        }
    }
    for (k, &pp) in p_prop.iter().enumerate() {
        let (em_lo, em_hi) = machine.map_or_else(|| m.em_range(), |mp| mp.p_em_range_at(k));
        lp.eq(vec![(soc(k + 1), 1.0), (soc(k), -1.0), (v(k, bat), c)], 0.0);
        lp.eq(vec![(v(k, bat), 1.0), (v(k, ip), -m.u / 1e3), (v(k, im), m.u / 1e3)], 0.0);
        lp.le(vec![(v(k, ice), -1.0)], 0.0);
        lp.le(vec![(v(k, ice), 1.0)], machine.map_or(m.p_ice_max, |mp| mp.p_ice_max_at(k)) / 1e3);
        lp.le(vec![(v(k, em), 1.0)], em_hi / 1e3);
        lp.le(vec![(v(k, em), -1.0)], -em_lo / 1e3);
        lp.le(vec![(v(k, ice), -1.0), (v(k, em), -1.0)], -pp / 1e3);
        for h in &m.hull {
            lp.le(vec![(v(k, ice), 1e6 * h.b), (v(k, psi), -1.0)], -1e3 * h.a);
        }
        match machine.map(|mp| mp.loss_coefficient(k)) {
            // P_t − P_em ≥ a P_em² [kW: a 1e3]  ⇔  (q + 1, 2 √(1e3 a) P_em, q − 1) ∈ Q³, q = P_t − P_em
            Some(Some(a)) => {
                let q = vec![(v(k, pt), -1.0), (v(k, em), 1.0)];
                lp.cone([(q.clone(), 1.0), (vec![(v(k, em), -2.0 * (1e3 * a).sqrt())], 0.0), (q, -1.0)]);
            }
            Some(None) => lp.le(vec![(v(k, em), 1.0), (v(k, pt), -1.0)], 0.0), // at rest: P_em = 0 ≤ P_t
            None => {
                lp.le(vec![(v(k, em), 1.0 / m.eta_em), (v(k, pt), -1.0)], 0.0);
                lp.le(vec![(v(k, em), m.eta_em), (v(k, pt), -1.0)], 0.0);
            }
        }
        lp.le(vec![(v(k, pt), 1.0), (v(k, ld), 1.0), (v(k, lc), 1.0), (v(k, bat), -1.0)], 0.0);
        for (i, cap) in [(ip, m.i_discharge_max), (im, m.i_charge_max)] {
            lp.le(vec![(v(k, i), -1.0)], 0.0);
            lp.le(vec![(v(k, i), 1.0)], cap);
        }
        // L ≥ (R/1000) I²  ⇔  (L + 1, 2 √(R/1000) I, L − 1) ∈ Q³
        for (i, l, r) in [(ip, ld, m.r_discharge), (im, lc, m.r_charge)] {
            let s = 2.0 * (r / 1e3).sqrt();
            lp.cone([(vec![(v(k, l), -1.0)], 1.0), (vec![(v(k, i), -s)], 0.0), (vec![(v(k, l), -1.0)], -1.0)]);
        }
    }
    for k in 1..n {
        lp.le(vec![(soc(k), 1.0)], 100.0 * m.soc_max);
        lp.le(vec![(soc(k), -1.0)], -100.0 * m.soc_min);
    }
    let solution = lp.solve()?;
    let x = &solution.x;
    let p_batt: Vec<f64> = (0..n).map(|k| x[v(k, bat)] * 1e3).collect();
    let mut p_ice: Vec<f64> = (0..n).map(|k| (x[v(k, ice)] * 1e3).max(0.0)).collect();
    let mut p_em = Vec::with_capacity(n);
    let mut p_brake = Vec::with_capacity(n);
    for k in 0..n {
        let e = match machine {
            // within the sample's range (solver round-off: exactly 0 at standstill)
            Some(mp) => {
                let (lo, hi) = mp.p_em_range_at(k);
                mp.em_for_battery_power_at(k, p_batt[k]).unwrap_or(x[v(k, em)] * 1e3).clamp(lo, hi)
            }
            None => m.em_for_battery_power(p_batt[k]).unwrap_or(x[v(k, em)] * 1e3),
        };
        let rest = p_prop[k] - p_ice[k] - e;
        if rest > 0.0 {
            p_ice[k] += rest;
        }
        p_em.push(e);
        p_brake.push(rest.min(0.0));
    }
    let soc_v: Vec<f64> = (0..=n).map(|k| x[soc(k)] / 100.0).collect();
    let fuel = p_ice.iter().map(|&p| m.ts * max_affine(&m.hull, p)).sum();
    let split = Split { ts: m.ts, p_prop: p_prop.to_vec(), p_ice, p_em, p_brake, soc: soc_v, fuel };
    Ok(AccurateSolution { split, lp: AccurateLp { lp, n }, solution, p_batt })
}
