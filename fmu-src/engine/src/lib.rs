//! The Engine FMU: thesis section 2.3.2, the mean value engine model of eqs. 2.4–2.13
//! (intake manifold, throttle, fuel film and λ loop, torque with the FMEP model), and a 12 V
//! pinion starter (an extension: the thesis has no engine start) whose torque is added to the brake torque in `T_ice`. The physics
//! is `hev_physics::engine`; this crate maps it onto the variables of
//! `modelDescription/Engine.xml` (converting its units: L, rpm, cm² to SI).

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use hev_physics::engine::{Engine, EngineInputs, EngineOutputs, EngineParameters, rpm, to_rpm};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EngineFmu {
    /// Parameters live in the engine; its states are set from them at initialization.
    engine: Engine,
    inputs: EngineInputs,
    /// The `starter` input (the starter's solenoid engaged).
    #[serde(default)]
    starter: bool,
    /// `running` after the last step (for the event when it changes).
    was_running: bool,
    /// The speed input was negative after the last step (for the warning when it becomes so).
    was_negative: bool,
    /// `cranking` after the last step (for the event when it changes).
    #[serde(default)]
    was_cranking: bool,
    /// The outputs for the present states and inputs, computed once when the glue brings the
    /// outputs up to date (initialization, a step, `update_outputs`) rather than at every
    /// read; `None` after any set (and in a restored state), when a read computes them.
    #[serde(skip)]
    outputs: Option<EngineOutputs>,
}

impl EngineFmu {
    fn speed_text(&self) -> String {
        format!("{:.0} rpm", to_rpm(self.inputs.omega))
    }

    fn cranking(&self) -> bool {
        self.engine.p.starter_cranking(self.inputs.omega, self.starter)
    }

    fn starter_torque(&self) -> f64 {
        self.engine.starter_torque(&self.inputs, self.starter)
    }
}


impl Model for EngineFmu {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        let inputs = EngineInputs { s_ice: 0.0, omega: 0.0, on: false };
        Ok(EngineFmu {
            engine: Engine::new(EngineParameters::default(), inputs)?,
            inputs,
            starter: false,
            was_running: false,
            was_negative: false,
            was_cranking: false,
            outputs: None,
        })
    }

    #[inline]
    fn get_real(&self, r: u32) -> Option<f64> {
        let e = &self.engine;
        let p = &e.p;
        let x = &e.x;
        // (a field of the kept outputs read where it lies: taking a copy of them for each value
        // read cost 18 instructions a value)
        let o = |field: fn(&EngineOutputs) -> f64| match &self.outputs {
            Some(kept) => field(kept),
            None => field(&e.outputs(&self.inputs)),
        };
        Some(match r {
            vr::V_d => p.v_d * 1e3,
            vr::bore_stroke_ratio => p.bore_stroke_ratio,
            vr::r_c => p.r_c,
            vr::eta_ig_ch => p.eta_ig_ch,
            vr::gamma_cyl => p.gamma_cyl,
            vr::q_HV => p.q_hv,
            vr::AF_s => p.af_s,
            vr::rho_fuel => p.rho_fuel * 1e-3,
            vr::V_i_rel => p.v_i_rel,
            vr::T_im => p.t_im,
            vr::p_amb => p.p_amb,
            vr::T_amb => p.t_amb,
            vr::p_em => p.p_em,
            vr::R_air => p.r_air,
            vr::gamma_air => p.gamma_air,
            vr::A_th_per_litre => p.a_th_per_vd * 10.0,
            vr::A_leak_rel => p.a_leak_rel,
            vr::eta_vol_max => p.eta_vol_max,
            vr::N_vol_peak => to_rpm(p.omega_vol_peak),
            vr::eta_vol_drop => p.eta_vol_drop,
            vr::chi => p.chi,
            vr::tau_fp => p.tau_fp,
            vr::k_lambda => p.k_lambda,
            vr::tau_lambda_sensor => p.tau_lambda_sensor,
            vr::xi_aux => p.xi_aux,
            vr::Pi_bl => p.pi_bl,
            vr::N_min => to_rpm(p.omega_min),
            vr::N_drag_ramp => to_rpm(p.omega_drag_ramp),
            vr::T_starter_per_litre => p.t_starter_per_vd * 1e-3,
            vr::omega_starter_free => p.omega_starter_free,
            vr::T_starter_stall => p.starter_stall_torque(),
            vr::bore => p.bore(),
            vr::stroke => p.stroke(),
            vr::V_i => p.v_i() * 1e3,
            vr::A_th_max => p.a_th_max() * 1e4,
            vr::S_ice => self.inputs.s_ice,
            vr::omega_ice => self.inputs.omega,
            vr::T_ice => o(|k| k.torque) + self.starter_torque(),
            vr::P_ice => o(|k| k.power),
            vr::m_dot_fuel => o(|k| k.m_fi),
            vr::m_dot_fc => o(|k| k.m_fc),
            vr::fuel_volume_flow => o(|k| k.m_fi) / p.rho_fuel * 1e3,
            vr::fuel_mass => x.fuel_mass,
            vr::fuel_volume => x.fuel_mass / p.rho_fuel * 1e3,
            vr::lambda => o(|k| k.lambda),
            vr::lambda_reg => x.lambda_reg,
            vr::lambda_measured => x.lambda_meas,
            vr::p_im => x.p_im,
            vr::m_dot_at => o(|k| k.m_at),
            vr::m_dot_ac => o(|k| k.m_ac),
            vr::m_fp => x.m_fp,
            vr::BMEP => o(|k| k.bmep),
            vr::eta_brake => o(|k| k.eta_brake),
            vr::E_ice => x.work,
            vr::T_starter => self.starter_torque(),
            vr::P_starter => self.starter_torque() * self.inputs.omega.max(0.0),
            vr::E_starter => x.starter_work,
            _ => return None,
        })
    }

    #[inline]
    fn set_real(&mut self, r: u32, v: f64) -> bool {
        self.outputs = None;
        let p = &mut self.engine.p;
        match r {
            vr::V_d => p.v_d = v * 1e-3,
            vr::bore_stroke_ratio => p.bore_stroke_ratio = v,
            vr::r_c => p.r_c = v,
            vr::eta_ig_ch => p.eta_ig_ch = v,
            vr::gamma_cyl => p.gamma_cyl = v,
            vr::q_HV => p.q_hv = v,
            vr::AF_s => p.af_s = v,
            vr::rho_fuel => p.rho_fuel = v * 1e3,
            vr::V_i_rel => p.v_i_rel = v,
            vr::T_im => p.t_im = v,
            vr::p_amb => p.p_amb = v,
            vr::T_amb => p.t_amb = v,
            vr::p_em => p.p_em = v,
            vr::R_air => p.r_air = v,
            vr::gamma_air => p.gamma_air = v,
            vr::A_th_per_litre => p.a_th_per_vd = v * 0.1,
            vr::A_leak_rel => p.a_leak_rel = v,
            vr::eta_vol_max => p.eta_vol_max = v,
            vr::N_vol_peak => p.omega_vol_peak = rpm(v),
            vr::eta_vol_drop => p.eta_vol_drop = v,
            vr::chi => p.chi = v,
            vr::tau_fp => p.tau_fp = v,
            vr::k_lambda => p.k_lambda = v,
            vr::tau_lambda_sensor => p.tau_lambda_sensor = v,
            vr::xi_aux => p.xi_aux = v,
            vr::Pi_bl => p.pi_bl = v,
            vr::N_min => p.omega_min = rpm(v),
            vr::N_drag_ramp => p.omega_drag_ramp = rpm(v),
            vr::T_starter_per_litre => p.t_starter_per_vd = v * 1e3,
            vr::omega_starter_free => p.omega_starter_free = v,
            vr::S_ice => self.inputs.s_ice = v,
            vr::omega_ice => self.inputs.omega = v,
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_integer(&self, r: u32) -> Option<i32> {
        (r == vr::n_cyl).then(|| i32::try_from(self.engine.p.n_cyl).unwrap_or(i32::MAX))
    }

    #[inline]
    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        self.outputs = None;
        match (r, u32::try_from(x)) {
            (vr::n_cyl, Ok(n)) => {
                self.engine.p.n_cyl = n;
                true
            }
            _ => false,
        }
    }

    #[inline]
    fn get_boolean(&self, r: u32) -> Option<bool> {
        match r {
            vr::engine_on => Some(self.inputs.on),
            vr::running => Some(self.engine.running(&self.inputs)),
            vr::starter => Some(self.starter),
            vr::cranking => Some(self.cranking()),
            _ => None,
        }
    }

    #[inline]
    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        self.outputs = None;
        match r {
            vr::engine_on => self.inputs.on = x,
            vr::starter => self.starter = x,
            _ => return false,
        }
        true
    }

    fn initialize(&mut self, _start_time: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        // Validates the parameters and starts at the steady state of the inputs.
        self.engine = Engine::new(self.engine.p.clone(), self.inputs).map_err(ModelError::Error)?;
        let p = &self.engine.p;
        if p.t_starter_per_vd > 0.0 && p.omega_starter_free <= p.omega_min {
            log.warning(&format!(
                "omega_starter_free = {:.1} rad/s ({:.0} rpm) is not above N_min = {:.0} rpm: the starter alone can never bring the engine to its firing speed",
                p.omega_starter_free,
                to_rpm(p.omega_starter_free),
                to_rpm(p.omega_min)
            ));
        }
        self.was_running = self.engine.running(&self.inputs);
        self.was_negative = self.inputs.omega < 0.0;
        self.was_cranking = self.cranking();
        self.outputs = Some(self.engine.outputs(&self.inputs));
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        // Every output is a function of the states and the inputs: computed once here.
        self.outputs = Some(self.engine.outputs(&self.inputs));
        Ok(())
    }

    // (inlined into fmi2DoStep/fmi3DoStep: a call of its own, with its frame and its result
    // passed through memory, cost about 20 instructions a step)
    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        // bounded work per call: the internal sub-steps are fixed by the dynamics
        fmi_glue::bounded_step(t, h, hev_physics::MAX_COMMUNICATION_STEP, hev_physics::engine::MAX_SUBSTEP)?;
        self.outputs = None;
        let negative = self.inputs.omega < 0.0;
        if negative && !self.was_negative {
            log.warning(&format!(
                "t = {t:.6} s: negative engine speed {:.3} rad/s is treated as 0 (the engine cannot run backwards)",
                self.inputs.omega
            ));
        }
        self.was_negative = negative;
        let running = self.engine.running(&self.inputs);
        if running != self.was_running {
            let why = if running {
                format!("switched on at {}", self.speed_text())
            } else if !self.inputs.on {
                "switched off".to_owned()
            } else {
                format!("speed {} below N_min = {:.0} rpm", self.speed_text(), to_rpm(self.engine.p.omega_min))
            };
            log.event(&format!("t = {t:.6} s: the engine {} ({why})", if running { "starts running" } else { "stops running" }));
            self.was_running = running;
        }
        let cranking = self.cranking();
        if cranking != self.was_cranking {
            let what = if cranking { "engages" } else { "disengages" };
            let why = if !self.starter {
                "switched off".to_owned()
            } else {
                format!("{} {} omega_starter_free", self.speed_text(), if cranking { "below" } else { "at or above" })
            };
            log.event(&format!("t = {t:.6} s: the starter {what} ({why})"));
            self.was_cranking = cranking;
        }
        // A step that fails leaves the model as it was: a step changes only the state (the
        // parameters and the held inputs stay), so the state alone is kept to undo it, not a
        // copy of the whole engine.
        let before = self.engine.x;
        self.engine.step_with_starter(&self.inputs, self.starter, h);
        let x = &self.engine.x;
        let finite = [x.p_im, x.m_fp, x.lambda_reg, x.lambda_meas, x.fuel_mass, x.work, x.starter_work];
        if finite.iter().any(|v| !v.is_finite()) {
            let message = format!("t = {t} s: the engine states are not finite: {x:?}");
            self.engine.x = before;
            return Err(ModelError::Error(message));
        }
        self.outputs = Some(self.engine.outputs(&self.inputs));
        Ok(())
    }

    fn validate_restored(&self) -> Result<(), String> {
        self.engine.p.check()?;
        let x = &self.engine.x;
        let finite =
            [x.p_im, x.m_fp, x.lambda_reg, x.lambda_meas, x.fuel_mass, x.work, x.starter_work, self.inputs.s_ice, self.inputs.omega];
        if finite.iter().any(|v| !v.is_finite()) || x.p_im < 0.0 || x.m_fp < 0.0 || x.fuel_mass < 0.0 || x.starter_work < 0.0 {
            return Err(format!("engine state {x:?} is not physical"));
        }
        Ok(())
    }
}

fmi_glue::export_fmu!(EngineFmu);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_glue::conformance::NullLog;

    /// The outputs kept after a step, an update or the initialization are, bit for bit, the
    /// ones computed from the states and inputs at the read; any set drops them.
    #[test]
    fn kept_outputs_are_the_computed_ones() {
        let mut m = fmi_glue::conformance::with_start_values::<EngineFmu>(None).unwrap();
        assert!(m.set_boolean(vr::engine_on, true));
        assert!(m.set_real(vr::omega_ice, 200.0));
        m.initialize(0.0, &mut NullLog).unwrap();
        let reals: Vec<u32> = MODEL_INFO.variables.iter().filter(|v| v.ty == fmi_glue::VarType::Real).map(|v| v.vr).collect();
        let compare = |m: &EngineFmu| {
            assert!(m.outputs.is_some());
            let mut fresh = m.clone();
            fresh.outputs = None;
            for &r in &reals {
                assert_eq!(m.get_real(r).map(f64::to_bits), fresh.get_real(r).map(f64::to_bits), "vr {r}");
            }
        };
        compare(&m);
        for k in 0..500 {
            assert!(m.set_real(vr::S_ice, 0.5 + 0.5 * (f64::from(k) * 0.02).sin()));
            assert!(m.outputs.is_none());
            m.update_outputs().unwrap();
            compare(&m);
            m.do_step(f64::from(k) * 1e-3, 1e-3, &mut NullLog).unwrap();
            compare(&m);
        }
    }

    #[test]
    fn model_and_model_description_agree() {
        let problems = fmi_glue::conformance::check_model::<EngineFmu>(None);
        assert!(problems.is_empty(), "{problems:#?}");
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("T_ice").map(|v| v.vr), Some(vr::T_ice));
        assert_eq!(MODEL_INFO.variable_by_name("S_ice").map(|v| v.vr), Some(vr::S_ice));
        assert_eq!(MODEL_INFO.model_identifier, "Engine");
    }

    #[test]
    fn parameter_units_round_trip_to_si() {
        let mut m = EngineFmu::new(None).unwrap();
        for (r, x) in [(vr::V_d, 2.3), (vr::rho_fuel, 0.745), (vr::A_th_per_litre, 7.5), (vr::N_min, 600.0), (vr::T_starter_per_litre, 25.0)] {
            assert!(m.set_real(r, x));
            assert!((m.get_real(r).unwrap() - x).abs() < 1e-12 * x);
        }
        assert!((m.engine.p.v_d - 2.3e-3).abs() < 1e-15);
        assert!((m.engine.p.omega_min - 600.0 * std::f64::consts::PI / 30.0).abs() < 1e-12);
        // the stall torque follows the displacement: 25 N.m/L at 2.3 L
        assert!((m.get_real(vr::T_starter_stall).unwrap() - 57.5).abs() < 1e-9);
    }

    /// T_ice is the brake torque plus the starter's while it cranks; the starter's own
    /// outputs follow its characteristic; the brake power and work exclude it.
    #[test]
    fn t_ice_includes_the_starter_and_p_ice_does_not() {
        let mut m = fmi_glue::conformance::with_start_values::<EngineFmu>(None).unwrap();
        let omega = 300.0 * std::f64::consts::PI / 30.0;
        assert!(m.set_real(vr::omega_ice, omega) && m.set_real(vr::S_ice, 0.0));
        m.initialize(0.0, &mut NullLog).unwrap();
        let brake = m.get_real(vr::T_ice).unwrap();
        assert_eq!(m.get_real(vr::T_starter), Some(0.0));
        assert_eq!(m.get_boolean(vr::cranking), Some(false));
        assert!(m.set_boolean(vr::starter, true));
        // 20 N.m/L x 1.15 L x (1 - 300/1400)
        let expected = 23.0 * (1.0 - 300.0 / 1400.0);
        let ts = m.get_real(vr::T_starter).unwrap();
        assert!((ts - expected).abs() < 1e-9, "{ts}");
        assert_eq!(m.get_boolean(vr::cranking), Some(true));
        assert!((m.get_real(vr::T_ice).unwrap() - (brake + ts)).abs() < 1e-12);
        assert!((m.get_real(vr::P_ice).unwrap() - brake * omega).abs() < 1e-9);
        assert!((m.get_real(vr::P_starter).unwrap() - ts * omega).abs() < 1e-9);
        m.do_step(0.0, 0.1, &mut NullLog).unwrap();
        assert!((m.get_real(vr::E_starter).unwrap() - ts * omega * 0.1).abs() < 1e-9);
        assert!(m.get_real(vr::E_ice).unwrap() < 0.0); // drag only: the starter's work is not in it
        // above the free speed the overrunning clutch disengages
        assert!(m.set_real(vr::omega_ice, 1500.0 * std::f64::consts::PI / 30.0));
        assert_eq!(m.get_real(vr::T_starter), Some(0.0));
        assert_eq!(m.get_boolean(vr::cranking), Some(false));
    }

    /// The physics defaults are the model description's start values (the XML is the source;
    /// the monolithic reference and the optimizer use the defaults).
    #[test]
    fn physics_defaults_are_the_start_values() {
        let m = fmi_glue::conformance::with_start_values::<EngineFmu>(None).unwrap();
        assert_eq!(m.engine.p, hev_physics::engine::EngineParameters::default());
    }

    /// A step whose states are no longer finite fails and leaves the engine as it was before
    /// it (parameters and states), as it was when the step ran on a copy of the engine: only
    /// the states are kept to undo it now.
    #[test]
    fn a_failed_step_leaves_the_engine_as_it_was() {
        let mut m = fmi_glue::conformance::with_start_values::<EngineFmu>(None).unwrap();
        assert!(m.set_boolean(vr::engine_on, true));
        assert!(m.set_real(vr::omega_ice, 200.0));
        assert!(m.set_real(vr::S_ice, 0.3));
        m.initialize(0.0, &mut NullLog).unwrap();
        for k in 0..200 {
            m.do_step(f64::from(k) * 1e-3, 1e-3, &mut NullLog).unwrap();
        }
        assert!(m.set_real(vr::omega_ice, 1e308));
        let (p, x) = (m.engine.p.clone(), m.engine.x);
        assert!(x.fuel_mass > 0.0, "the engine ran before the failed step");
        let e = m.do_step(0.2, 1e-3, &mut NullLog).unwrap_err();
        assert!(matches!(&e, ModelError::Error(s) if s.contains("not finite")), "{e:?}");
        assert_eq!((m.engine.p, m.engine.x), (p, x));
    }

    /// A step of 1e4 to 1e9 s is refused at once with fmi2Discard, the instance unchanged.
    #[test]
    fn a_huge_step_is_discarded_at_once() {
        fmi_glue::conformance::check_huge_steps_discarded::<EngineFmu>(None, hev_physics::MAX_COMMUNICATION_STEP).unwrap();
    }
}
