//! The internal combustion engine (thesis section 2.3.2, eqs. 2.4–2.13): a mean value engine
//! model (after Eriksson & Nielsen, the thesis's reference \[4\]) of a naturally aspirated,
//! port-injected four-stroke spark-ignition engine.
//!
//! - Intake manifold: isothermal filling and emptying (eq. 2.5) between the air flow past the
//!   throttle, `m_at`, and the air flow into the cylinders, `m_ac` (eq. 2.4).
//! - Throttle: the isentropic compressible flow of a restriction (Eriksson & Nielsen, *Modeling
//!   and Control of Engines and Drivelines*, Wiley 2014, ch. 7): `m_at = p_amb / sqrt(R T_amb)
//!   · A_th(S_ice) · Ψ(p_im / p_amb)`, with the flow function linearised close to Π = 1 (their
//!   `Π_li`) so that it stays Lipschitz. The effective area grows linearly with the
//!   accelerator signal from a leakage area (idle air) at `S_ice = 0` to `A_th_max`.
//! - Fuel: wall wetting (eq. 2.6, Aquino's fuel puddle) and the injection of eq. 2.7 with a
//!   closed λ loop: `λ_reg` is the state of an integral controller on a measured λ (a
//!   first-order λ sensor), so a fast change of the air flow shows the λ excursion of the film.
//! - Torque: indicated gross work (2.10), pumping work (2.9) and friction work with the FMEP
//!   model (2.11, 2.12). Eqs. 2.8 and 2.13 with 2.9–2.12 are linear in BMEP, which is solved in
//!   closed form ([`bmep`]).
//! - Starter: a 12 V pinion starter through its overrunning (Bendix) clutch, with the linear
//!   torque–speed characteristic of a DC starter referred to the crankshaft
//!   ([`EngineParameters::starter_torque`]); the thesis has no engine start, so this is an
//!   extension, kept apart from the engine's own torque, fuel and work.
//!
//! The same equations in steady state (`m_at = m_ac`, λ = 1, no film transient) give the
//! engine map and the fuel-optimal operating line (thesis Figs. 4.1–4.2): [`steady_state`],
//! [`steady_state_for_torque`], [`engine_map`], [`optimal_operating_line`] and the CSV writers.
//!
//! Units are SI throughout (m³, Pa, K, kg/s, rad/s); `N` is the engine speed in revolutions
//! per second (the thesis's N in eq. 2.4 and 2.10).
//!
//! One module per concern: [`parameters`] (the parameters and the parameter-only terms of
//! eqs. 2.4 and 2.8–2.13, BMEP in closed form), [`dynamic`] (the mean value engine model's
//! states and their integration, eqs. 2.4–2.13), [`starter`] (the pinion starter), [`steady`]
//! (the steady state and the map) and [`operating_line`] (the fuel-optimal line, Figs. 4.1–4.2).

pub mod dynamic;
pub mod operating_line;
pub mod parameters;
pub mod starter;
pub mod steady;
#[cfg(test)]
mod tests;

pub use dynamic::{Engine, EngineInputs, EngineOutputs, EngineState, LAMBDA_REG_MAX, LAMBDA_REG_MIN, LAMBDA_REPORT_MAX, MAX_SUBSTEP};
pub use operating_line::{
    OperatingLine, OptimalPoint, default_line_speeds, optimal_operating_line, thesis_linear_fuel_l_per_s,
    write_optimal_line_csv,
};
pub use parameters::{EngineParameters, EngineTerms, PI_LI, bmep, bmep_with};
pub use starter::{STARTER_FREE_SPEED, STARTER_TORQUE_PER_LITRE};
pub use steady::{
    OperatingPoint, default_map_speeds, engine_map, full_load_curve, linspace, steady_pressure, steady_state,
    steady_state_for_torque, write_map_csv,
};

use std::f64::consts::PI;

/// Revolutions per cycle, n_r (four-stroke).
pub const N_R: f64 = 2.0;

/// rpm to rad/s.
pub fn rpm(n: f64) -> f64 {
    n * PI / 30.0
}

/// rad/s to rpm.
pub fn to_rpm(omega: f64) -> f64 {
    omega * 30.0 / PI
}
