//! The mean value engine model in time (thesis section 2.3.2, eqs. 2.4–2.13): the states
//! (manifold pressure, fuel puddle, λ loop), the outputs they give and their integration over a
//! communication step.

use super::N_R;
use super::parameters::{EngineParameters, EngineTerms, bmep_with};
use super::steady::steady_pressure;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The largest internal integration sub-step \[s\] of [`Engine::step`].
pub const MAX_SUBSTEP: f64 = 1e-3;
/// The λ reported when (almost) no fuel reaches the cylinders: the lean end of a wide-band
/// λ sensor.
pub const LAMBDA_REPORT_MAX: f64 = 10.0;
/// Limits of the λ correction factor λ_reg (anti-windup of the integral controller).
pub const LAMBDA_REG_MIN: f64 = 0.5;
pub const LAMBDA_REG_MAX: f64 = 2.0;

/// The inputs of the engine, held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineInputs {
    /// Accelerator signal S_ice in [0, 1] (clamped).
    pub s_ice: f64,
    /// Engine speed [rad/s]; a negative speed is treated as 0.
    pub omega: f64,
    /// Engine switched on (ignition and injection enabled).
    pub on: bool,
}

impl EngineInputs {
    pub(super) fn omega(&self) -> f64 {
        self.omega.max(0.0)
    }
}

/// The states of the engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineState {
    /// Intake manifold pressure p_im \[Pa\] (eq. 2.5).
    pub p_im: f64,
    /// Fuel puddle mass m_fp \[kg\] (eq. 2.6).
    pub m_fp: f64,
    /// λ correction factor λ_reg (eq. 2.7), the integral controller's state.
    pub lambda_reg: f64,
    /// The λ sensor's reading.
    pub lambda_meas: f64,
    /// Fuel injected (taken from the tank) since the start \[kg\].
    pub fuel_mass: f64,
    /// Brake work delivered at the crankshaft since the start \[J\].
    pub work: f64,
    /// The starter's mechanical work at the crankshaft since the start \[J\] (not engine work).
    #[serde(default)]
    pub starter_work: f64,
}

/// Everything the engine computes from its states and inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EngineOutputs {
    /// Combustion possible: switched on and at least the minimum speed.
    pub running: bool,
    pub torque: f64,
    pub power: f64,
    pub bmep: f64,
    pub m_at: f64,
    pub m_ac: f64,
    /// Injected fuel flow m_fi [kg/s] (eq. 2.7), the flow out of the tank.
    pub m_fi: f64,
    /// Fuel flow into the cylinders m_fc [kg/s] (eq. 2.6).
    pub m_fc: f64,
    /// In-cylinder air/fuel equivalence ratio λ (reported at most `LAMBDA_REPORT_MAX`).
    pub lambda: f64,
    /// Brake efficiency P / (m_fc q_HV) while running and delivering power, else 0.
    pub eta_brake: f64,
}

/// The time derivatives of the fuel-path states and the integrated flows.
#[derive(Debug, Clone, Copy)]
struct FuelRates {
    m_fp: f64,
    lambda_reg: f64,
    lambda_meas: f64,
    fuel: f64,
    work: f64,
}

/// The engine model: parameters and states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Engine {
    pub p: EngineParameters,
    pub x: EngineState,
}

impl Engine {
    /// An engine at the steady state of `inputs` (see [`Engine::reset_to_steady_state`]).
    pub fn new(p: EngineParameters, inputs: EngineInputs) -> Result<Self, String> {
        p.check()?;
        let x = EngineState { p_im: p.p_amb, m_fp: 0.0, lambda_reg: 1.0, lambda_meas: 1.0, fuel_mass: 0.0, work: 0.0, starter_work: 0.0 };
        let mut e = Engine { p, x };
        e.reset_to_steady_state(inputs);
        Ok(e)
    }

    /// Sets the states to the steady state of the inputs: p_im with m_at = m_ac, the puddle
    /// in equilibrium (m_fp = χ τ_fp m_fi), λ_reg = λ_measured = 1; the integrals to 0.
    pub fn reset_to_steady_state(&mut self, inputs: EngineInputs) {
        let running = self.running(&inputs);
        let area = self.throttle_area(&inputs);
        let p_im = steady_pressure(&self.p, area, inputs.omega());
        let m_fi = if running { self.p.m_ac(inputs.omega(), p_im) / self.p.af_s } else { 0.0 };
        self.x = EngineState {
            p_im,
            m_fp: self.p.chi * self.p.tau_fp * m_fi,
            lambda_reg: 1.0,
            lambda_meas: 1.0,
            fuel_mass: 0.0,
            work: 0.0,
            starter_work: 0.0,
        };
    }

    /// Can the engine burn fuel with these inputs?
    pub fn running(&self, inputs: &EngineInputs) -> bool {
        inputs.on && inputs.omega() >= self.p.omega_min
    }

    /// The throttle area: the accelerator's while on, the leakage area while off.
    fn throttle_area(&self, inputs: &EngineInputs) -> f64 {
        self.p.throttle_area(if inputs.on { inputs.s_ice } else { 0.0 })
    }

    /// The outputs for states `x` and inputs.
    pub fn outputs_at(&self, x: &EngineState, inputs: &EngineInputs) -> EngineOutputs {
        self.outputs_with(&self.p.terms(), x, inputs)
    }

    /// [`Engine::outputs_at`] with the parameter terms computed beforehand.
    fn outputs_with(&self, t: &EngineTerms, x: &EngineState, inputs: &EngineInputs) -> EngineOutputs {
        let p = &self.p;
        let omega = inputs.omega();
        let running = self.running(inputs);
        let area = self.throttle_area(inputs);
        let p_im = x.p_im.max(0.0);
        let (m_at, _) = t.m_at(area, p_im);
        let m_ac = p.m_ac(omega, p_im);
        // Eq. 2.7: injection proportional to the air flow, corrected by λ_reg; none unless running.
        let m_fi = if running { m_ac * x.lambda_reg / p.af_s } else { 0.0 };
        // Eq. 2.6: the direct part and the evaporation from the puddle.
        let m_fc = (1.0 - p.chi) * m_fi + x.m_fp.max(0.0) / p.tau_fp;
        let lambda = if m_fc * LAMBDA_REPORT_MAX * p.af_s > m_ac { m_ac / (p.af_s * m_fc) } else { LAMBDA_REPORT_MAX };
        let n = omega / (2.0 * PI);
        // Eq. 2.10 with m_f = m_fc n_r / N, the fuel per cycle; no combustion unless running.
        let w_ig = if running && n > 0.0 { m_fc * N_R / n * p.q_hv * t.eta_ig * lambda.min(1.0) } else { 0.0 };
        let b = bmep_with(p, t, w_ig, p_im, omega);
        // A stopped engine has no drag: fade it in over the first N_drag_ramp (only ever
        // reached while not running, since N_drag_ramp <= N_min).
        let fade = (omega / p.omega_drag_ramp).min(1.0);
        let torque = p.torque_from_bmep(b) * fade;
        let power = torque * omega;
        let eta_brake = if running && power > 0.0 && m_fc > 0.0 { power / (m_fc * p.q_hv) } else { 0.0 };
        EngineOutputs { running, torque, power, bmep: b * fade, m_at, m_ac, m_fi, m_fc, lambda, eta_brake }
    }

    /// The outputs now.
    pub fn outputs(&self, inputs: &EngineInputs) -> EngineOutputs {
        self.outputs_at(&self.x, inputs)
    }

    /// Solves the stage equation `Y = c + a f(Y)` of the implicit scheme for p_im, where
    /// f = (R T_i / V_i)(m_at − m_ac). g(Y) = Y − c − a f(Y) has g' >= 1 (f decreases with
    /// p_im), so the root is unique and lies between Y0 and Y0 − g(Y0); safeguarded Newton.
    fn solve_stage(&self, t: &EngineTerms, c: f64, a: f64, area: f64, c_ac: f64, y0: f64) -> f64 {
        let p = &self.p;
        let k = p.r_air * p.t_im / p.v_i();
        let g = |y: f64| {
            let (m_at, dm_at) = t.m_at(area, y);
            (y - c - a * k * (m_at - c_ac * y), 1.0 - a * k * (dm_at - c_ac))
        };
        let (g0, _) = g(y0);
        if g0 == 0.0 {
            return y0;
        }
        let (mut lo, mut hi) = if g0 < 0.0 { (y0, y0 - g0) } else { (y0 - g0, y0) };
        let mut y = y0;
        let tol = 1e-10 * p.p_amb;
        for _ in 0..100 {
            let (gy, dg) = g(y);
            if gy == 0.0 {
                return y;
            }
            if gy < 0.0 {
                lo = y;
            } else {
                hi = y;
            }
            let mut next = y - gy / dg;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - y).abs() <= tol || hi - lo <= tol {
                return next;
            }
            y = next;
        }
        y
    }

    /// Advances p_im over one sub-step `h` by the two-stage, L-stable, stiffly accurate SDIRK
    /// method of order 2 (Alexander), γ = 1 − 1/√2.
    fn step_pressure(&self, t: &EngineTerms, p_im: f64, area: f64, c_ac: f64, h: f64) -> f64 {
        let gamma = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
        let y1 = self.solve_stage(t, p_im, gamma * h, area, c_ac, p_im);
        let k1 = (y1 - p_im) / (gamma * h);
        let c2 = p_im + (1.0 - gamma) * h * k1;
        self.solve_stage(t, c2, gamma * h, area, c_ac, y1)
    }

    fn fuel_rates(&self, t: &EngineTerms, x: &EngineState, inputs: &EngineInputs) -> FuelRates {
        let p = &self.p;
        let o = self.outputs_with(t, x, inputs);
        let (lambda_meas, lambda_reg) = if o.running {
            // The sensor reads λ; the controller integrates its error (eq. 2.7's λ_reg).
            ((o.lambda - x.lambda_meas) / p.tau_lambda_sensor, p.k_lambda * (x.lambda_meas - 1.0))
        } else {
            (0.0, 0.0) // closed loop held while not running
        };
        FuelRates {
            m_fp: p.chi * o.m_fi - x.m_fp / p.tau_fp,
            lambda_reg,
            lambda_meas,
            fuel: o.m_fi,
            work: o.power,
        }
    }

    /// Advances the states by `h` seconds with the inputs held. Fixed sub-steps of at most
    /// [`MAX_SUBSTEP`]: p_im by an L-stable SDIRK2 (its time constant goes down to a fraction
    /// of a millisecond at full throttle), then the fuel path (time constants of 0.01 s and
    /// more) by Heun's method with p_im at both ends of the sub-step. The fuel consumed and the
    /// work are integrated with the same Heun stages, so the fuel mass balance
    /// `fuel_mass = ∫ m_fc dt + Δm_fp` holds to rounding.
    pub fn step(&mut self, inputs: &EngineInputs, h: f64) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let n = (h / MAX_SUBSTEP).ceil().max(1.0);
        let dt = h / n;
        let area = self.throttle_area(inputs);
        let c_ac = self.p.c_ac(inputs.omega());
        let terms = self.p.terms();
        let t = &terms;
        let steps = n as u64;
        for _ in 0..steps {
            let x0 = self.x;
            let p1 = self.step_pressure(t, x0.p_im, area, c_ac, dt).max(0.0);
            let k1 = self.fuel_rates(t, &x0, inputs);
            let pred = EngineState {
                p_im: p1,
                m_fp: x0.m_fp + dt * k1.m_fp,
                lambda_reg: x0.lambda_reg + dt * k1.lambda_reg,
                lambda_meas: x0.lambda_meas + dt * k1.lambda_meas,
                ..x0
            };
            let k2 = self.fuel_rates(t, &pred, inputs);
            let half = 0.5 * dt;
            self.x = EngineState {
                p_im: p1,
                m_fp: (x0.m_fp + half * (k1.m_fp + k2.m_fp)).max(0.0),
                lambda_reg: (x0.lambda_reg + half * (k1.lambda_reg + k2.lambda_reg))
                    .clamp(LAMBDA_REG_MIN, LAMBDA_REG_MAX),
                lambda_meas: x0.lambda_meas + half * (k1.lambda_meas + k2.lambda_meas),
                fuel_mass: x0.fuel_mass + half * (k1.fuel + k2.fuel),
                work: x0.work + half * (k1.work + k2.work),
                starter_work: x0.starter_work,
            };
        }
    }
}
