//! The Driveline FMU: thesis sections 2.3.6–2.3.8 (eqs. 2.18–2.27, T_vehicle, I_vehicle) and
//! the flexible drive shaft of section 3.5.1 (eq. 3.1). The physics is
//! `hev_physics::driveline`; this crate maps it onto the variables of
//! `modelDescription/Driveline.xml`.

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use hev_physics::driveline::{Driveline, DrivelineInputs, DrivelineOutputs, DrivelineParameters};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DrivelineFmu {
    /// Parameters and state; the state is set from the parameters at initialization.
    driveline: Driveline,
    inputs: DrivelineInputs,
    was_standstill: bool,
    /// The outputs for the present state and inputs, computed once when the glue brings the
    /// outputs up to date (initialization, a step, `update_outputs`) rather than at every
    /// read; `None` after any set (and in a restored state), when a read computes them.
    #[serde(skip)]
    outputs: Option<DrivelineOutputs>,
}

impl DrivelineFmu {
    /// `f` of the outputs now: the cached ones, or computed if a value was set since.
    #[inline]
    fn with_outputs<R>(&self, f: impl FnOnce(&DrivelineOutputs) -> R) -> R {
        match &self.outputs {
            Some(o) => f(o),
            None => self.with_computed_outputs(f),
        }
    }

    /// `f` of the outputs computed now: apart, so that a read of the kept ones needs no room
    /// for them on its stack.
    #[cold]
    #[inline(never)]
    fn with_computed_outputs<R>(&self, f: impl FnOnce(&DrivelineOutputs) -> R) -> R {
        f(&self.driveline.outputs(&self.inputs))
    }
}



impl Model for DrivelineFmu {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(DrivelineFmu {
            driveline: Driveline::new(DrivelineParameters::default()),
            inputs: DrivelineInputs::default(),
            was_standstill: true,
            outputs: None,
        })
    }

    #[inline]
    fn get_real(&self, r: u32) -> Option<f64> {
        let p = &self.driveline.p;
        let u = &self.inputs;
        Some(match r {
            // (one match on the value reference, a jump table: the gear ratios among the rest,
            // the outputs kept or computed at the read)
            vr::G_gear_1 => p.gear_ratios[0],
            vr::G_gear_2 => p.gear_ratios[1],
            vr::G_gear_3 => p.gear_ratios[2],
            vr::G_gear_4 => p.gear_ratios[3],
            vr::G_gear_5 => p.gear_ratios[4],
            vr::m_vehicle => p.mass,
            vr::r_wheel => p.r_wheel,
            vr::I_ice => p.i_ice,
            vr::I_em => p.i_em,
            vr::I_gen => p.i_gen,
            vr::G_f => p.g_f,
            vr::G_em => p.g_em,
            vr::C_d => p.c_d,
            vr::A_front => p.area,
            vr::C_rr => p.c_rr,
            vr::F1_linear => p.f1,
            vr::rho_air => p.rho_air,
            vr::g_gravity => p.g,
            vr::K_brake => p.k_brake,
            vr::k_shaft => p.k_shaft,
            vr::c_shaft => p.c_shaft,
            vr::T_clutch_max => p.t_clutch_max,
            vr::v_init => p.v_init,
            vr::omega_ice_init => p.omega_ice_init,
            vr::omega_em_init => p.omega_em_init,
            vr::shaft_twist_init => p.twist_init,
            vr::I_vehicle => p.i_vehicle(),
            vr::a0 => p.a0(),
            vr::a1 => p.a1(),
            vr::a2 => p.a2(),
            vr::T_ice => u.t_ice,
            vr::T_em => u.t_em,
            vr::T_gen => u.t_gen,
            vr::S_brake => u.s_brake,
            vr::G_ice => u.g_ice,
            vr::road_grade => u.grade,
            vr::clutch_ice_engagement => self.driveline.clutch_ice_engagement,
            vr::omega_ice => self.with_outputs(|o| o.omega_ice),
            vr::omega_em => self.with_outputs(|o| o.omega_em),
            vr::omega_gen => self.with_outputs(|o| o.omega_gen),
            vr::omega_wheel => self.with_outputs(|o| o.omega_wheel),
            vr::omega_final => self.with_outputs(|o| o.omega_final),
            vr::v_vehicle => self.with_outputs(|o| o.v_vehicle),
            vr::distance => self.with_outputs(|o| o.distance),
            vr::shaft_torque => self.with_outputs(|o| o.shaft_torque),
            vr::shaft_twist => self.with_outputs(|o| o.shaft_twist),
            vr::P_tractive => self.with_outputs(|o| o.p_tractive),
            vr::E_ice => self.with_outputs(|o| o.energies.ice),
            vr::E_em => self.with_outputs(|o| o.energies.em),
            vr::E_gen => self.with_outputs(|o| o.energies.gen_),
            vr::E_brake => self.with_outputs(|o| o.energies.brake),
            vr::E_road => self.with_outputs(|o| o.energies.road),
            vr::E_grade => self.with_outputs(|o| o.energies.grade),
            vr::E_shaft_damping => self.with_outputs(|o| o.energies.damping),
            vr::E_clutch => self.with_outputs(|o| o.energies.clutch),
            vr::E_ratio => self.with_outputs(|o| o.energies.ratio),
            vr::E_kinetic => self.with_outputs(|o| o.e_kinetic),
            vr::E_shaft_potential => self.with_outputs(|o| o.e_shaft_potential),
            vr::clutch_ice_slip => self.with_outputs(|o| o.clutch_ice_slip),
            vr::T_clutch_ice => self.with_outputs(|o| o.t_clutch_ice),
            _ => return None,
        })
    }

    #[inline]
    fn set_real(&mut self, r: u32, x: f64) -> bool {
        self.outputs = None;
        self.set_real_value(r, x)
    }

    #[inline]
    fn get_integer(&self, r: u32) -> Option<i32> {
        match r {
            vr::topology => Some(self.driveline.p.topology),
            vr::gear => Some(self.inputs.gear),
            vr::clutch_ice_state => Some(self.with_outputs(|o| o.clutch_ice_state.as_i32())),
            _ => None,
        }
    }

    #[inline]
    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        self.outputs = None;
        match r {
            vr::topology => self.driveline.p.topology = x,
            vr::gear => self.inputs.gear = x,
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_boolean(&self, r: u32) -> Option<bool> {
        match r {
            vr::flexible_shaft => Some(self.driveline.p.flexible_shaft),
            vr::clutch_ice => Some(self.inputs.clutch_ice),
            vr::clutch_em => Some(self.inputs.clutch_em),
            vr::standstill => Some(self.with_outputs(|o| o.standstill)),
            _ => None,
        }
    }

    #[inline]
    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        self.outputs = None;
        match r {
            vr::flexible_shaft => self.driveline.p.flexible_shaft = x,
            vr::clutch_ice => self.inputs.clutch_ice = x,
            vr::clutch_em => self.inputs.clutch_em = x,
            _ => return false,
        }
        true
    }

    fn initialize(&mut self, _start_time: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.outputs = None;
        self.driveline.initialize(&self.inputs).map_err(ModelError::Error)?;
        let o = self.driveline.outputs(&self.inputs);
        self.was_standstill = o.standstill;
        self.outputs = Some(o);
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        // Every output is a function of the state and the inputs: computed once here.
        self.outputs = Some(self.driveline.outputs(&self.inputs));
        Ok(())
    }

    // (inlined into fmi2DoStep/fmi3DoStep: a call of its own, with its frame and its result
    // passed through memory, cost about 20 instructions a step)
    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        // bounded work per call: the internal sub-steps are fixed by the dynamics
        fmi_glue::bounded_step(t, h, hev_physics::MAX_COMMUNICATION_STEP, hev_physics::driveline::SUBSTEP_MAX)?;
        self.outputs = None;
        // A step that fails leaves the model as it was: a step changes only the state and the
        // energies (not the parameters nor the held inputs), so those two are kept to undo it,
        // not the whole model.
        let (state, energies) = (self.driveline.s.clone(), self.driveline.e.clone());
        // The configuration inputs set since the last step (clutches, engagement, ratio, gear)
        // are the values at this communication point, set in whatever order the master chose:
        // the step applies them together, from the configuration before to the one they give
        // (`Driveline::configured`), so no order of the set calls can change the result. Until
        // then the state holds the configuration before, and the outputs show the new one
        // (`Driveline::outputs`); a saved FMU state carries the pending change as its inputs.
        let rep = self.driveline.step(&self.inputs, h);
        let o = self.driveline.outputs(&self.inputs);
        let finite = [o.omega_ice, o.omega_em, o.omega_gen, o.omega_wheel, o.omega_final, o.shaft_twist, o.distance];
        if finite.iter().any(|x| !x.is_finite()) {
            (self.driveline.s, self.driveline.e) = (state, energies);
            return Err(ModelError::Error(format!("t = {t} s: the driveline state is no longer finite")));
        }
        if rep.engaged {
            log.event(&format!("t = {t:.6} s: clutch engaged, {:.3} J of kinetic energy lost", rep.clutch_loss));
        }
        if rep.disengaged {
            log.event(&format!("t = {t:.6} s: clutch disengaged"));
        }
        if rep.ice_locked {
            log.event(&format!("t = {t:.6} s + {h} s: the ICE clutch locked up (slip reached zero)"));
        }
        if rep.ice_broke_away {
            log.event(&format!("t = {t:.6} s + {h} s: the ICE clutch broke away (torque above its capacity)"));
        }
        if o.standstill != self.was_standstill {
            log.event(&format!(
                "t = {:.6} s: the vehicle {}",
                t + h,
                if o.standstill { "has stopped (held by brake and rolling resistance)" } else { "moves" }
            ));
        }
        self.was_standstill = o.standstill;
        self.outputs = Some(o);
        Ok(())
    }

    fn validate_restored(&self) -> Result<(), String> {
        self.driveline.p.check()?;
        let s = &self.driveline.s;
        let values = [s.omega_wheel, s.omega_final, s.twist, s.omega_ice_free, s.omega_em_free, s.omega_gen, s.distance];
        if values.iter().any(|x| !x.is_finite()) {
            return Err("a driveline state is not finite".into());
        }
        if !(0.0..=1.0).contains(&self.driveline.clutch_ice_engagement) {
            return Err(format!("clutch_ice_engagement = {} is outside [0, 1]", self.driveline.clutch_ice_engagement));
        }
        Ok(())
    }
}

impl DrivelineFmu {
    fn set_real_value(&mut self, r: u32, x: f64) -> bool {
        let p = &mut self.driveline.p;
        let u = &mut self.inputs;
        match r {
            vr::G_gear_1 => p.gear_ratios[0] = x,
            vr::G_gear_2 => p.gear_ratios[1] = x,
            vr::G_gear_3 => p.gear_ratios[2] = x,
            vr::G_gear_4 => p.gear_ratios[3] = x,
            vr::G_gear_5 => p.gear_ratios[4] = x,
            vr::m_vehicle => p.mass = x,
            vr::r_wheel => p.r_wheel = x,
            vr::I_ice => p.i_ice = x,
            vr::I_em => p.i_em = x,
            vr::I_gen => p.i_gen = x,
            vr::G_f => p.g_f = x,
            vr::G_em => p.g_em = x,
            vr::C_d => p.c_d = x,
            vr::A_front => p.area = x,
            vr::C_rr => p.c_rr = x,
            vr::F1_linear => p.f1 = x,
            vr::rho_air => p.rho_air = x,
            vr::g_gravity => p.g = x,
            vr::K_brake => p.k_brake = x,
            vr::k_shaft => p.k_shaft = x,
            vr::c_shaft => p.c_shaft = x,
            vr::T_clutch_max => p.t_clutch_max = x,
            vr::v_init => p.v_init = x,
            vr::omega_ice_init => p.omega_ice_init = x,
            vr::omega_em_init => p.omega_em_init = x,
            vr::shaft_twist_init => p.twist_init = x,
            vr::T_ice => u.t_ice = x,
            vr::T_em => u.t_em = x,
            vr::T_gen => u.t_gen = x,
            vr::S_brake => u.s_brake = x,
            vr::G_ice => u.g_ice = x,
            vr::road_grade => u.grade = x,
            vr::clutch_ice_engagement => self.driveline.clutch_ice_engagement = x,
            _ => return false,
        }
        true
    }

}

fmi_glue::export_fmu!(DrivelineFmu);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_glue::conformance::NullLog;

    #[test]
    fn model_and_model_description_agree() {
        let problems = fmi_glue::conformance::check_model::<DrivelineFmu>(None);
        assert!(problems.is_empty(), "{problems:#?}");
    }

    #[test]
    fn model_and_model_description_agree_flexible_and_moving() {
        // The dependency check again with the shaft flexible and the vehicle moving, the ICE
        // clutch locked or slipping: every output then changes with more inputs.
        for (flexible, slipping) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut m = DrivelineFmu::new(None).unwrap();
            m.driveline.p.flexible_shaft = flexible;
            m.driveline.p.v_init = 10.0;
            if slipping {
                m.driveline.clutch_ice_engagement = 0.0;
                m.driveline.p.omega_ice_init = 300.0;
            }
            m.inputs.clutch_ice = true;
            m.inputs.t_ice = 50.0;
            m.inputs.t_em = 20.0;
            m.inputs.s_brake = 0.1;
            m.inputs.grade = 0.02;
            let mut log = NullLog;
            m.initialize(0.0, &mut log).unwrap();
            if slipping {
                assert!(m.set_real(vr::clutch_ice_engagement, 0.5));
            }
            m.do_step(0.0, 0.01, &mut log).unwrap();
            let state = m.get_integer(vr::clutch_ice_state).unwrap();
            assert_eq!(state, if slipping { 1 } else { 2 });
            // Real and Integer outputs (the Integer as a Real for the comparison)
            let real_outputs = |m: &DrivelineFmu| -> Vec<(u32, f64)> {
                MODEL_INFO
                    .variables
                    .iter()
                    .filter(|v| v.causality == fmi_glue::Causality::Output)
                    .filter_map(|v| match v.ty {
                        fmi_glue::VarType::Real => m.get_real(v.vr).map(|x| (v.vr, x)),
                        fmi_glue::VarType::Integer => m.get_integer(v.vr).map(|x| (v.vr, f64::from(x))),
                        _ => None,
                    })
                    .collect()
            };
            let before = real_outputs(&m);
            type Change = Box<dyn Fn(&mut DrivelineFmu)>;
            let perturb: [(u32, Change); 10] = [
                (vr::T_ice, Box::new(|m| m.inputs.t_ice += 1.0)),
                (vr::T_em, Box::new(|m| m.inputs.t_em += 1.0)),
                (vr::T_gen, Box::new(|m| m.inputs.t_gen += 1.0)),
                (vr::S_brake, Box::new(|m| m.inputs.s_brake += 0.1)),
                (vr::G_ice, Box::new(|m| m.inputs.g_ice += 0.1)),
                (vr::road_grade, Box::new(|m| m.inputs.grade += 0.01)),
                (vr::clutch_ice, Box::new(|m| m.inputs.clutch_ice = false)),
                (vr::clutch_em, Box::new(|m| m.inputs.clutch_em = false)),
                (vr::gear, Box::new(|m| m.inputs.gear = 2)),
                (vr::clutch_ice_engagement, Box::new(|m| m.driveline.clutch_ice_engagement = 1e-4)),
            ];
            for (input, change) in perturb.iter() {
                let mut q = m.clone();
                change(&mut q);
                for ((o, y0), (_, y1)) in before.iter().zip(real_outputs(&q)) {
                    if *y0 != y1 {
                        let deps = MODEL_INFO.variable(*o).and_then(|v| v.depends_on).unwrap();
                        assert!(deps.contains(input), "output vr {o} depends on input vr {input} (flexible {flexible}, slipping {slipping})");
                    }
                }
            }
        }
    }

    /// The outputs kept after a step, an update or the initialization are, bit for bit, the
    /// ones computed from the state and inputs at the read; any set drops them.
    #[test]
    fn kept_outputs_are_the_computed_ones() {
        let mut m = fmi_glue::conformance::with_start_values::<DrivelineFmu>(None).unwrap();
        m.initialize(0.0, &mut NullLog).unwrap();
        let reals: Vec<u32> = MODEL_INFO.variables.iter().filter(|v| v.ty == fmi_glue::VarType::Real).map(|v| v.vr).collect();
        let compare = |m: &DrivelineFmu| {
            assert!(m.outputs.is_some());
            let mut fresh = m.clone();
            fresh.outputs = None;
            for &r in &reals {
                assert_eq!(m.get_real(r).map(f64::to_bits), fresh.get_real(r).map(f64::to_bits), "vr {r}");
            }
            assert_eq!(m.get_boolean(vr::standstill), fresh.get_boolean(vr::standstill));
            assert_eq!(m.get_integer(vr::clutch_ice_state), fresh.get_integer(vr::clutch_ice_state));
        };
        compare(&m);
        for k in 0..2000 {
            assert!(m.set_real(vr::T_em, 80.0 * (f64::from(k) * 0.01).sin()));
            assert!(m.outputs.is_none());
            m.update_outputs().unwrap();
            compare(&m);
            m.do_step(f64::from(k) * 1e-3, 1e-3, &mut NullLog).unwrap();
            compare(&m);
        }
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("omega_wheel").map(|v| v.vr), Some(vr::omega_wheel));
        assert_eq!(MODEL_INFO.variable_by_name("T_ice").map(|v| v.vr), Some(vr::T_ice));
        assert_eq!(MODEL_INFO.model_identifier, "Driveline");
    }

    /// The physics defaults are the model description's start values (the XML is the source;
    /// the monolithic reference and the optimizer use the defaults).
    #[test]
    fn physics_defaults_are_the_start_values() {
        let m = fmi_glue::conformance::with_start_values::<DrivelineFmu>(None).unwrap();
        assert_eq!(m.driveline.p, hev_physics::driveline::DrivelineParameters::default());
    }

    /// A step whose state is no longer finite fails and leaves the whole driveline as it was
    /// before it (parameters, state, energies, held inputs), as it was when the step ran on a
    /// copy of the model: only the state and the energies are kept to undo it now.
    #[test]
    fn a_failed_step_leaves_the_driveline_as_it_was() {
        let mut m = fmi_glue::conformance::with_start_values::<DrivelineFmu>(None).unwrap();
        m.initialize(0.0, &mut NullLog).unwrap();
        for k in 0..200 {
            assert!(m.set_real(vr::T_em, 50.0));
            m.do_step(f64::from(k) * 1e-3, 1e-3, &mut NullLog).unwrap();
        }
        assert!(m.set_real(vr::T_em, 1e308));
        assert!(m.set_real(vr::T_ice, 1e308));
        let before = m.driveline.clone();
        assert!(before.s.omega_wheel > 0.0, "the car moves before the failed step");
        let e = m.do_step(0.2, 1e-3, &mut NullLog).unwrap_err();
        assert!(matches!(&e, ModelError::Error(s) if s.contains("no longer finite")), "{e:?}");
        assert_eq!(m.driveline, before);
    }

    /// A step that fails with a configuration change pending (the clutch opened and the gear
    /// changed since the last step) leaves it pending: the driveline as it was, and the next
    /// step, with finite torques, does what a model that never took the failed step does.
    #[test]
    fn a_failed_step_keeps_a_pending_configuration_change() {
        let mut m = fmi_glue::conformance::with_start_values::<DrivelineFmu>(None).unwrap();
        m.driveline.p.topology = 3;
        m.driveline.p.v_init = 12.0;
        m.driveline.p.omega_ice_init = 0.0;
        assert!(m.set_boolean(vr::clutch_ice, true));
        assert!(m.set_integer(vr::gear, 2));
        m.initialize(0.0, &mut NullLog).unwrap();
        assert!(m.set_real(vr::T_ice, 20.0));
        m.do_step(0.0, 0.1, &mut NullLog).unwrap();
        assert!(m.set_boolean(vr::clutch_ice, false));
        assert!(m.set_integer(vr::gear, 1));
        assert!(m.set_real(vr::T_ice, 0.0));
        let good = m.clone();
        assert!(m.set_real(vr::T_em, 1e308));
        assert!(m.set_real(vr::T_ice, 1e308));
        let before = m.driveline.clone();
        assert!(before.s.coupling.n_ice.is_some(), "the change is pending: the clutch still locked in the state");
        assert!(m.do_step(0.1, 0.1, &mut NullLog).is_err());
        assert_eq!(m.driveline, before);
        assert!(m.set_real(vr::T_em, 0.0));
        assert!(m.set_real(vr::T_ice, 0.0));
        let mut reference = good;
        m.do_step(0.1, 0.1, &mut NullLog).unwrap();
        reference.do_step(0.1, 0.1, &mut NullLog).unwrap();
        assert_eq!(m.driveline, reference.driveline);
        assert_eq!(m.get_integer(vr::clutch_ice_state), Some(0));
    }

    /// A step of 1e4 to 1e9 s is refused at once with fmi2Discard, the instance unchanged.
    #[test]
    fn a_huge_step_is_discarded_at_once() {
        fmi_glue::conformance::check_huge_steps_discarded::<DrivelineFmu>(None, hev_physics::MAX_COMMUNICATION_STEP).unwrap();
    }
}
