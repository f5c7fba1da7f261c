//! The engine's starter: a 12 V pinion starter through its overrunning (Bendix) clutch, with
//! the linear torque–speed characteristic of a DC starter referred to the crankshaft. The
//! thesis has no engine start, so this is an extension, kept apart from the engine's own
//! torque, fuel and work (eqs. 2.4–2.13).

use super::dynamic::{Engine, EngineInputs};
use super::parameters::EngineParameters;
use std::f64::consts::PI;

/// Default stall torque of the starter at the crankshaft per litre of displacement [N·m/L]
/// (see the Engine FMU's documentation for the sizing).
pub const STARTER_TORQUE_PER_LITRE: f64 = 20.0;
/// Default free speed of the starter at the crankshaft [rad/s] (1400 rpm).
pub const STARTER_FREE_SPEED: f64 = 1400.0 * PI / 30.0;

impl EngineParameters {
    /// Stall torque of the starter at the crankshaft [N·m]: `t_starter_per_vd · V_d`.
    pub fn starter_stall_torque(&self) -> f64 {
        self.t_starter_per_vd * self.v_d
    }

    /// Is the starter cranking: switched on and its overrunning clutch engaged, i.e. the
    /// crankshaft below the starter's free speed (a negative speed counts as standstill)?
    pub fn starter_cranking(&self, omega: f64, starter: bool) -> bool {
        starter && omega.max(0.0) < self.omega_starter_free
    }

    /// The starter's torque at the crankshaft [N·m]: the linear characteristic of a DC
    /// starter motor (the thesis's DC machine, eqs. 2.14–2.15, in steady state at a fixed
    /// voltage: the torque is proportional to the armature current, which falls linearly with
    /// the back EMF, i.e. the speed) through its fixed pinion/ring-gear ratio,
    /// `T = T_stall (1 − ω/ω_free)` while cranking; 0 at and above the free speed (the
    /// overrunning clutch transmits no negative torque) and when the starter is off.
    pub fn starter_torque(&self, omega: f64, starter: bool) -> f64 {
        if !self.starter_cranking(omega, starter) {
            return 0.0;
        }
        (self.starter_stall_torque() * (1.0 - omega.max(0.0) / self.omega_starter_free)).max(0.0)
    }
}

impl Engine {
    /// The starter's torque at the crankshaft for these inputs [N·m] (see
    /// [`EngineParameters::starter_torque`]).
    pub fn starter_torque(&self, inputs: &EngineInputs, starter: bool) -> f64 {
        self.p.starter_torque(inputs.omega(), starter)
    }

    /// The torque the engine delivers to the driveline [N·m]: its brake torque (eqs. 2.8–2.13)
    /// plus the starter's torque while it cranks.
    pub fn shaft_torque(&self, inputs: &EngineInputs, starter: bool) -> f64 {
        self.outputs(inputs).torque + self.starter_torque(inputs, starter)
    }

    /// [`Engine::step`] with the starter: the engine's states as there, and the starter's
    /// work `∫ T_starter ω dt`, exact for the speed held over the step (the starter has no
    /// state of its own: its torque is a function of the held speed).
    pub fn step_with_starter(&mut self, inputs: &EngineInputs, starter: bool, h: f64) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let power = self.starter_torque(inputs, starter) * inputs.omega();
        self.step(inputs, h);
        self.x.starter_work += power * h;
    }
}
