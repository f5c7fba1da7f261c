//! Model predictive control (thesis §4.4.5): at every sample, optimise the split over the
//! known demand of the next N samples from the measured SOC, with the SOC back at its
//! reference at the end of the window (4.4), and apply the first element only.

use crate::budget::{self, Outcome};
use crate::convex::{self, AccurateModel, AccurateSolution, BatteryForm};
use crate::ecms::PowerSplit;
use crate::linear;
use crate::machine::MachinePlant;
use crate::model::{LinearProblem, Split};
use crate::plant::Plant;

/// The first element of the optimal split over `p_ahead` (the demand from now on, at least
/// one sample) for the thesis's linear problem. If the window cannot reach `soc_target`
/// (the LP is infeasible), it is solved again with the end SOC equal to the measured one.
pub fn mpc_step_linear(pb: &LinearProblem, p_ahead: &[f64], soc: f64, soc_target: f64) -> Result<(PowerSplit, f64), String> {
    let t = std::time::Instant::now();
    let s = match linear::solve_interval(pb, p_ahead, soc, soc_target) {
        Ok(s) => s,
        Err(_) => linear::solve_interval(pb, p_ahead, soc, soc)?,
    };
    let u = PowerSplit { p_ice: s.split.p_ice[0], p_em: s.split.p_em[0], p_brake: s.split.p_brake[0] };
    Ok((u, t.elapsed().as_secs_f64()))
}

/// Which solver an MPC step of the SOCP uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// [`crate::budget`] (the dual of the SOC budget, a 1-D root find; exact), Clarabel where
    /// it gives no unique answer (multiplier 0, a binding intermediate SOC bound).
    Structured,
    /// Clarabel (interior point) on the whole SOCP at every step.
    Clarabel,
}

fn first(s: &Split) -> PowerSplit {
    PowerSplit { p_ice: s.p_ice[0], p_em: s.p_em[0], p_brake: s.p_brake[0] }
}

/// The first element of the structured solver's answer, or of the general solver's where the
/// structure gives none.
fn first_of(o: impl FnOnce() -> Outcome, general: impl FnOnce() -> Result<AccurateSolution, String>, solver: Solver) -> Result<PowerSplit, String> {
    if solver == Solver::Clarabel {
        return general().map(|s| first(&s.split));
    }
    match o() {
        Outcome::Solved(s) => Ok(first(&s.split)),
        Outcome::Infeasible => Err("the window has no feasible split".into()),
        Outcome::First { p_ice, p_em, p_brake } => Ok(PowerSplit { p_ice, p_em, p_brake }),
        Outcome::Delegate(_) => general().map(|s| first(&s.split)),
    }
}

/// The same on the accurate convex model (the SOCP by the structured solver, see
/// [`mpc_step_machine`]; the tangent LP with Clarabel).
pub fn mpc_step_accurate(m: &AccurateModel, p_ahead: &[f64], soc: f64, soc_target: f64, form: BatteryForm) -> Result<(PowerSplit, f64), String> {
    mpc_step_accurate_with(m, p_ahead, soc, soc_target, form, Solver::Structured)
}

/// [`mpc_step_accurate`] with a chosen solver for the SOCP.
pub fn mpc_step_accurate_with(m: &AccurateModel, p_ahead: &[f64], soc: f64, soc_target: f64, form: BatteryForm, solver: Solver) -> Result<(PowerSplit, f64), String> {
    let t = std::time::Instant::now();
    let solver = if form == BatteryForm::Cone { solver } else { Solver::Clarabel };
    let attempt = |end: f64| first_of(|| budget::solve_accurate(m, p_ahead, soc, end), || convex::solve(m, p_ahead, soc, end, form), solver);
    let u = match attempt(soc_target) {
        Ok(u) => u,
        Err(_) => attempt(soc)?,
    };
    Ok((u, t.elapsed().as_secs_f64()))
}

/// The price of each percent of SOC a window ends short of its target when it cannot reach
/// it [ml of fuel]: 20 ml/% = 2 l per unit SOC, about three times the fuel that recharging
/// 6.1 MJ (the pack's 6.2 Ah at 273.6 V) through the engine at 30 % and the EM costs
/// (6.1 MJ / 0.3 / 32 MJ/l = 0.64 l), so the soft end reaches the target whenever it can.
pub const SOFT_END_PRICE_ML_PER_PCT: f64 = 20.0;

/// The same with the ElectricMachine's DC machine ([`MachinePlant`] over the whole cycle; the
/// window is its samples `[k, k + p_ahead.len())`). A window that can reach neither the
/// target nor the measured SOC (it must discharge more than it can recharge) ends as close to
/// the target as it can, at [`SOFT_END_PRICE_ML_PER_PCT`].
///
/// Solved by [`crate::budget`] (exact, ~50 µs at N = 60), with Clarabel where the structure
/// gives no unique answer; [`mpc_step_machine_with`] chooses the solver.
pub fn mpc_step_machine(mp: &MachinePlant, k: usize, p_ahead: &[f64], soc: f64, soc_target: f64) -> Result<(PowerSplit, f64), String> {
    mpc_step_machine_with(mp, k, p_ahead, soc, soc_target, Solver::Structured)
}

/// [`mpc_step_machine`] with a chosen solver.
pub fn mpc_step_machine_with(mp: &MachinePlant, k: usize, p_ahead: &[f64], soc: f64, soc_target: f64, solver: Solver) -> Result<(PowerSplit, f64), String> {
    let t = std::time::Instant::now();
    let w = mp.window(k, k + p_ahead.len());
    let hard = |end: f64| first_of(|| budget::solve_machine(&w, p_ahead, soc, end), || convex::solve_interval_socp_machine(&w, p_ahead, soc, end), solver);
    let u = match hard(soc_target) {
        Ok(u) => u,
        Err(_) => match hard(soc) {
            Ok(u) => u,
            // the window must spend charge it cannot win back: as little as possible
            Err(_) => first_of(
                || budget::solve_machine_soft(&w, p_ahead, soc, soc_target, SOFT_END_PRICE_ML_PER_PCT),
                || convex::solve_interval_socp_machine_soft(&w, p_ahead, soc, soc_target, SOFT_END_PRICE_ML_PER_PCT),
                solver,
            )?,
        },
    };
    Ok((u, t.elapsed().as_secs_f64()))
}

/// A closed-loop MPC run: the split, and the solve time of every step \[s\].
#[derive(Debug, Clone)]
pub struct MpcRun {
    pub split: Split,
    pub solve_times: Vec<f64>,
}

/// Runs a receding-horizon controller `step(p_ahead, soc) -> (split, seconds)` over a demand
/// on a plant: the window is the next `horizon` samples (shorter at the end of the cycle).
pub fn run(
    plant: &dyn Plant,
    p_prop: &[f64],
    soc0: f64,
    horizon: usize,
    mut step: impl FnMut(&[f64], f64) -> Result<(PowerSplit, f64), String>,
) -> Result<MpcRun, String> {
    let mut split = Split { ts: plant.ts(), p_prop: p_prop.to_vec(), soc: vec![soc0], ..Default::default() };
    let mut times = Vec::with_capacity(p_prop.len());
    let mut soc = soc0;
    for k in 0..p_prop.len() {
        let end = (k + horizon.max(1)).min(p_prop.len());
        let (u, dt) = step(&p_prop[k..end], soc)?;
        times.push(dt);
        // Apply the EM power to the plant; the ICE and brake follow from eq. 4.1.
        let (p_ice, p_brake, fuel) = plant.step(p_prop[k], u.p_em).ok_or("MPC: the ICE cannot supply the demand")?;
        soc += plant.dsoc(u.p_em);
        split.p_ice.push(p_ice);
        split.p_em.push(u.p_em);
        split.p_brake.push(p_brake);
        split.fuel += fuel;
        split.soc.push(soc);
    }
    Ok(MpcRun { split, solve_times: times })
}
