//! Model predictive control (thesis §4.4.5): at every sample, optimise the split over the
//! known demand of the next N samples from the measured SOC, with the SOC back at its
//! reference at the end of the window (4.4), and apply the first element only.

use crate::convex::{self, AccurateModel, BatteryForm};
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

/// The same on the accurate convex model.
pub fn mpc_step_accurate(m: &AccurateModel, p_ahead: &[f64], soc: f64, soc_target: f64, form: BatteryForm) -> Result<(PowerSplit, f64), String> {
    let t = std::time::Instant::now();
    let s = match convex::solve(m, p_ahead, soc, soc_target, form) {
        Ok(s) => s,
        Err(_) => convex::solve(m, p_ahead, soc, soc, form)?,
    };
    let u = PowerSplit { p_ice: s.split.p_ice[0], p_em: s.split.p_em[0], p_brake: s.split.p_brake[0] };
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
pub fn mpc_step_machine(mp: &MachinePlant, k: usize, p_ahead: &[f64], soc: f64, soc_target: f64) -> Result<(PowerSplit, f64), String> {
    let t = std::time::Instant::now();
    let w = mp.window(k, k + p_ahead.len());
    let s = match convex::solve_interval_socp_machine(&w, p_ahead, soc, soc_target) {
        Ok(s) => s,
        Err(_) => match convex::solve_interval_socp_machine(&w, p_ahead, soc, soc) {
            Ok(s) => s,
            // the window must spend charge it cannot win back: as little as possible
            Err(_) => convex::solve_interval_socp_machine_soft(&w, p_ahead, soc, soc_target, SOFT_END_PRICE_ML_PER_PCT)?,
        },
    };
    let u = PowerSplit { p_ice: s.split.p_ice[0], p_em: s.split.p_em[0], p_brake: s.split.p_brake[0] };
    Ok((u, t.elapsed().as_secs_f64()))
}

/// A closed-loop MPC run: the split, and the solve time of every step [s].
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
