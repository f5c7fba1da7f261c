//! The fuel-optimal operating line (thesis Figs. 4.1–4.2): for each demanded power the steady
//! operating point of least fuel flow, as a list, as look-up tables for a controller or an
//! optimizer, and as CSV beside the thesis's linear fuel model (eq. 4.7).

use super::parameters::EngineParameters;
use super::rpm;
use super::steady::{OperatingPoint, POINT_HEADER, linspace, steady_state, steady_state_for_torque, write_point};
use crate::table::Table1D;
use serde::{Deserialize, Serialize};
use std::io::Write;

/// A point of the optimal operating line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OptimalPoint {
    /// The demanded power \[W\].
    pub power: f64,
    pub point: OperatingPoint,
}

/// The fuel-optimal operating line: for each demanded power \[W\], the steady operating point of
/// least fuel flow among the candidate speeds `omegas` [rad/s] with an accelerator signal in
/// [0, `s_max`] (a power no candidate speed reaches is left out). This is what the CVT and the
/// optimization of thesis chapter 4 use (Figs. 4.1–4.2): the best speed for a demanded power.
pub fn optimal_operating_line(p: &EngineParameters, powers: &[f64], omegas: &[f64], s_max: f64) -> Vec<OptimalPoint> {
    powers
        .iter()
        .filter_map(|&power| {
            omegas
                .iter()
                .filter(|&&w| w > 0.0)
                .filter_map(|&w| steady_state_for_torque(p, w, power / w, s_max))
                .min_by(|a, b| a.fuel.total_cmp(&b.fuel))
                .map(|point| OptimalPoint { power, point })
        })
        .collect()
}

/// The optimal operating line as look-up tables over the demanded power, for a controller or
/// an optimizer: the best speed, its torque, accelerator signal and fuel flow for a power
/// (linear interpolation between the computed points, clamped at the ends).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingLine {
    /// Speed [rad/s] over power \[W\].
    pub omega: Table1D,
    /// Torque [N·m] over power \[W\].
    pub torque: Table1D,
    /// Accelerator signal [-] over power \[W\].
    pub s_ice: Table1D,
    /// Fuel mass flow [kg/s] over power \[W\].
    pub fuel: Table1D,
}

impl OperatingLine {
    /// The line from 0 W to the largest multiple of `power_step` \[W\] that a candidate speed
    /// reaches with an accelerator signal up to `s_max`.
    pub fn new(p: &EngineParameters, power_step: f64, omegas: &[f64], s_max: f64) -> Result<Self, String> {
        p.check()?;
        if !(power_step.is_finite() && power_step > 0.0) {
            return Err(format!("power step {power_step} W must be positive"));
        }
        let s_top = s_max.clamp(0.0, 1.0);
        let p_max = omegas.iter().map(|&w| steady_state(p, w, s_top).power).fold(0.0, f64::max);
        let n = (p_max / power_step).floor() as usize;
        let powers: Vec<f64> = (0..=n).map(|k| k as f64 * power_step).collect();
        let line = optimal_operating_line(p, &powers, omegas, s_top);
        if line.len() < 2 {
            return Err("the optimal operating line has fewer than 2 points".into());
        }
        let pw: Vec<f64> = line.iter().map(|o| o.power).collect();
        let table = |f: fn(&OperatingPoint) -> f64| Table1D::new(pw.clone(), line.iter().map(|o| f(&o.point)).collect());
        Ok(OperatingLine {
            omega: table(|o| o.omega)?,
            torque: table(|o| o.torque)?,
            s_ice: table(|o| o.s_ice)?,
            fuel: table(|o| o.fuel)?,
        })
    }

    /// The default line of an engine: 500 W steps, candidate speeds of [`default_line_speeds`],
    /// accelerator up to 1.
    pub fn default_for(p: &EngineParameters) -> Result<Self, String> {
        OperatingLine::new(p, 500.0, &default_line_speeds(), 1.0)
    }

    /// The largest power on the line \[W\].
    pub fn max_power(&self) -> f64 {
        self.omega.x().last().copied().unwrap_or(0.0)
    }
}
/// The candidate speeds of the default optimal line: 1000 … 6000 rpm in 10 rpm steps (the
/// lower bound, above idle, keeps the engine out of the region a real calibration avoids).
pub fn default_line_speeds() -> Vec<f64> {
    linspace(1000.0, 6000.0, 501).into_iter().map(rpm).collect()
}

/// The thesis's linearised fuel model, eq. 4.7: ψ = 10⁻³ (0.1026 + 0.0001 P) litres per second.
pub fn thesis_linear_fuel_l_per_s(power: f64) -> f64 {
    1e-3 * (0.1026 + 0.0001 * power)
}

/// Writes the optimal operating line as CSV: the demanded power, the operating point, and the
/// thesis's linear fuel model (eq. 4.7) at that power for comparison.
pub fn write_optimal_line_csv(w: &mut dyn Write, line: &[OptimalPoint]) -> std::io::Result<()> {
    writeln!(w, "power_demand_W,{POINT_HEADER},psi_eq_4_7_l_s")?;
    for o in line {
        write!(w, "{:.3},", o.power)?;
        write_point(w, &o.point)?;
        writeln!(w, ",{:.6e}", thesis_linear_fuel_l_per_s(o.power))?;
    }
    Ok(())
}
