//! The thesis's optimization (Table 4.1) as a linear program, solved with Clarabel, and the
//! horizon study of Table 4.2.
//!
//! Variables per sample k of an interval of n samples: P_ice\[k\], P_em\[k\], and SOC[0..=n].
//! P_brake = P_prop − P_ice − P_em (eq. 4.1) is eliminated; P_brake ≤ 0 becomes
//! P_ice + P_em ≥ P_prop. Objective: T_s Σ ψ(P_ice\[k\]) (eqs. 4.7, 4.8, 4.10); SOC dynamics
//! (4.3 with 4.9); SOC\[n\] = SOC\[0\] = SOC_start (4.4); the bounds of Table 4.1.
//! Internally powers are in kW, SOC in percent and fuel in ml, so that the LP is well scaled.

use crate::lp::{Certificate, Lp, LpSolution};
use crate::model::{LinearProblem, PowerDemand, Split};

/// The LP of one optimization interval, with the index map of its variables.
#[derive(Debug, Clone)]
pub struct IntervalLp {
    pub lp: Lp,
    pub n: usize,
    /// The constant part of the objective \[ml\] (n T_s ψ0).
    pub constant_ml: f64,
}

impl IntervalLp {
    pub fn ice(&self, k: usize) -> usize {
        k
    }
    pub fn em(&self, k: usize) -> usize {
        self.n + k
    }
    pub fn soc(&self, k: usize) -> usize {
        2 * self.n + k
    }
}

/// Builds the LP of Table 4.1 for `p_prop` \[W\] from `soc0` to `soc_end`.
pub fn build(pb: &LinearProblem, p_prop: &[f64], soc0: f64, soc_end: f64) -> IntervalLp {
    let n = p_prop.len();
    let mut lp = Lp::new(3 * n + 1);
    let it = IntervalLp { lp: Lp::default(), n, constant_ml: n as f64 * pb.ts * pb.psi0 * 1e3 };
    let (ice, em, soc) = (|k| it.ice(k), |k| it.em(k), |k| it.soc(k));
    // fuel [ml] per kW of P_ice over one sample
    for k in 0..n {
        lp.q[ice(k)] = pb.ts * pb.psi1 * 1e6;
    }
    // SOC[k+1] − SOC[k] + c P_em[k] = 0, c in %/kW (eq. 4.3 with 4.9)
    let c = 100.0 * pb.ts * 1e3 / (pb.eta_em * pb.energy_capacity);
    lp.eq(vec![(soc(0), 1.0)], 100.0 * soc0);
    lp.eq(vec![(soc(n), 1.0)], 100.0 * soc_end);
    for k in 0..n {
        lp.eq(vec![(soc(k + 1), 1.0), (soc(k), -1.0), (em(k), c)], 0.0);
    }
    for (k, &pp) in p_prop.iter().enumerate() {
        lp.le(vec![(ice(k), -1.0)], 0.0);
        lp.le(vec![(ice(k), 1.0)], pb.p_ice_max / 1e3);
        lp.le(vec![(em(k), 1.0)], pb.p_em_max / 1e3);
        lp.le(vec![(em(k), -1.0)], -pb.p_em_min / 1e3);
        // P_brake = P_prop − P_ice − P_em ≤ 0
        lp.le(vec![(ice(k), -1.0), (em(k), -1.0)], -pp / 1e3);
    }
    for k in 1..n {
        lp.le(vec![(soc(k), 1.0)], 100.0 * pb.soc_max);
        lp.le(vec![(soc(k), -1.0)], -100.0 * pb.soc_min);
    }
    IntervalLp { lp, ..it }
}

/// One solved interval: the split, and the LP with its solution for certificate checks.
#[derive(Debug, Clone)]
pub struct IntervalSolution {
    pub split: Split,
    pub lp: IntervalLp,
    pub solution: LpSolution,
}

impl IntervalSolution {
    pub fn certificate(&self) -> Certificate {
        self.lp.lp.certificate(&self.solution.x, &self.solution.z)
    }
}

/// Which solver [`solve_interval_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpSolver {
    /// [`crate::lp_banded`]: an interior-point method on the LP's tridiagonal structure.
    Banded,
    /// Clarabel (general sparse interior point).
    Clarabel,
}

/// Solves one interval of Table 4.1 with Clarabel. The split's fuel is eq. 4.7 evaluated on
/// the solution; tiny solver round-off outside the bounds is clipped (P_ice ≥ 0, P_brake ≤ 0).
///
/// Clarabel stays the default: the LP is degenerate (its optimal face is wide, see the
/// crate's README), so another interior-point method returns the same fuel but another split
/// among the optimal ones (up to ~3 kW apart on the whole NEDC), and the splits of record
/// (Figs. 4.4–4.8, the replay of 4.4.4) are Clarabel's. [`LpSolver::Banded`] solves the
/// whole cycle several times faster ([`solve_interval_with`]).
pub fn solve_interval(pb: &LinearProblem, p_prop: &[f64], soc0: f64, soc_end: f64) -> Result<IntervalSolution, String> {
    solve_interval_with(pb, p_prop, soc0, soc_end, LpSolver::Clarabel)
}

/// [`solve_interval`] with a chosen solver (both return the LP's solution and duals in the
/// layout of [`build`], checked by [`IntervalSolution::certificate`]).
pub fn solve_interval_with(pb: &LinearProblem, p_prop: &[f64], soc0: f64, soc_end: f64, solver: LpSolver) -> Result<IntervalSolution, String> {
    let n = p_prop.len();
    if n == 0 {
        return Err("an optimization interval needs at least one sample".into());
    }
    let lp = build(pb, p_prop, soc0, soc_end);
    let solution = match solver {
        LpSolver::Banded => crate::lp_banded::solve(pb, p_prop, soc0, soc_end)?,
        LpSolver::Clarabel => lp.lp.solve()?,
    };
    let x = &solution.x;
    let p_ice: Vec<f64> = (0..n).map(|k| (x[lp.ice(k)] * 1e3).max(0.0)).collect();
    let p_em: Vec<f64> = (0..n).map(|k| x[lp.em(k)] * 1e3).collect();
    let p_brake: Vec<f64> = (0..n).map(|k| (p_prop[k] - p_ice[k] - p_em[k]).min(0.0)).collect();
    let soc: Vec<f64> = (0..=n).map(|k| x[lp.soc(k)] / 100.0).collect();
    let fuel = p_ice.iter().map(|&p| pb.fuel(p)).sum();
    let split = Split { ts: pb.ts, p_prop: p_prop.to_vec(), p_ice, p_em, p_brake, soc, fuel };
    Ok(IntervalSolution { split, lp, solution })
}

/// The split of a zero prediction horizon (§4.4.1): no EM, all positive power from the ICE,
/// all negative power on the brakes.
pub fn zero_horizon(pb: &LinearProblem, p_prop: &[f64]) -> Split {
    let p_ice: Vec<f64> = p_prop.iter().map(|&p| p.max(0.0)).collect();
    let fuel = p_ice.iter().map(|&p| pb.fuel(p)).sum();
    Split {
        ts: pb.ts,
        p_prop: p_prop.to_vec(),
        p_brake: p_prop.iter().map(|&p| p.min(0.0)).collect(),
        p_em: vec![0.0; p_prop.len()],
        soc: vec![pb.soc_start; p_prop.len() + 1],
        p_ice,
        fuel,
    }
}

/// The horizon study (§4.4.2): the cycle cut into consecutive intervals of `horizon` samples
/// (the last one shorter), each optimized with SOC start = end = SOC_start (4.4).
/// `horizon` 0 (or 1, which leaves the EM no freedom) is the zero-horizon reference.
pub fn split_with_horizon(pb: &LinearProblem, demand: &PowerDemand, horizon: usize) -> Result<Split, String> {
    if horizon <= 1 {
        return Ok(zero_horizon(pb, &demand.p_prop));
    }
    let mut split = Split::default();
    let mut a = 0;
    while a < demand.len() {
        let b = (a + horizon).min(demand.len());
        let s = solve_interval(pb, &demand.p_prop[a..b], pb.soc_start, pb.soc_start)?;
        split.extend(s.split);
        a = b;
    }
    Ok(split)
}

/// Table 4.2 of the thesis: (PH \[s\], FC [l/10 km], I [%]).
pub const THESIS_TABLE_4_2: [(u32, f64, f64); 9] = [
    (0, 0.593, 0.0),
    (10, 0.582, 1.9),
    (30, 0.551, 7.1),
    (60, 0.512, 13.7),
    (80, 0.478, 19.4),
    (100, 0.471, 20.6),
    (120, 0.469, 20.9),
    (300, 0.468, 21.1),
    (1200, 0.465, 21.6),
];

/// One row of our Table 4.2.
#[derive(Debug, Clone)]
pub struct HorizonRow {
    /// The thesis's horizon label \[s\].
    pub ph_label: u32,
    /// The horizon actually used \[samples\] (1200 s on the 1180 s NEDC is the whole cycle).
    pub horizon: usize,
    pub fuel_l: f64,
    pub fc_l_per_10km: f64,
    pub improvement_pct: f64,
    pub split: Split,
    pub solve_seconds: f64,
}

/// Our Table 4.2 for a demand: the thesis's horizons (in samples of `demand.ts`).
pub fn table_4_2(pb: &LinearProblem, demand: &PowerDemand) -> Result<Vec<HorizonRow>, String> {
    let mut rows: Vec<HorizonRow> = Vec::new();
    for &(ph, _, _) in THESIS_TABLE_4_2.iter() {
        let horizon = ((f64::from(ph) / demand.ts).round() as usize).min(demand.len());
        let t = std::time::Instant::now();
        let split = split_with_horizon(pb, demand, horizon)?;
        let solve_seconds = t.elapsed().as_secs_f64();
        let fc = split.fuel / (demand.distance / 10_000.0);
        let base = rows.first().map_or(fc, |r| r.fc_l_per_10km);
        rows.push(HorizonRow {
            ph_label: ph,
            horizon,
            fuel_l: split.fuel,
            fc_l_per_10km: fc,
            improvement_pct: 100.0 * (1.0 - fc / base),
            split,
            solve_seconds,
        });
    }
    Ok(rows)
}

/// Writes `table_4_2.csv` (with the thesis's columns beside ours), `fig_4_3.csv`
/// (improvement vs horizon) and `split_PH<ph>.csv` for every horizon (Figs. 4.4–4.8) in `dir`.
pub fn write_table_csvs(rows: &[HorizonRow], dir: &std::path::Path) -> std::io::Result<()> {
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let mut t = std::io::BufWriter::new(std::fs::File::create(dir.join("table_4_2.csv"))?);
    writeln!(t, "PH_s,horizon_samples,FC_l_per_10km,I_pct,thesis_FC_l_per_10km,thesis_I_pct,fuel_l")?;
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("fig_4_3.csv"))?);
    writeln!(f, "PH_s,I_pct,thesis_I_pct")?;
    for r in rows {
        let th = THESIS_TABLE_4_2.iter().find(|x| x.0 == r.ph_label);
        let (tf, ti) = th.map_or((String::new(), String::new()), |x| (x.1.to_string(), x.2.to_string()));
        writeln!(t, "{},{},{:.4},{:.2},{},{},{:.5}", r.ph_label, r.horizon, r.fc_l_per_10km, r.improvement_pct, tf, ti, r.fuel_l)?;
        writeln!(f, "{},{:.3},{}", r.ph_label, r.improvement_pct, ti)?;
        let mut s = std::io::BufWriter::new(std::fs::File::create(dir.join(format!("split_PH{}.csv", r.ph_label)))?);
        r.split.write_csv(&mut s)?;
    }
    Ok(())
}
