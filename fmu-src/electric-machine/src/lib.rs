//! The ElectricMachine FMU: thesis section 2.3.3, eqs. 2.14-2.16 (a permanent-magnet DC
//! machine) with field weakening above a base speed, with the current, torque, power and speed
//! ratings its inverter enforces; with other parameters, the generator of the series topology
//! (section 2.3.5). The defaults are the sized parallel EM
//! (`ElectricMachineParameters::parallel_em`); the thesis's machine is
//! `ElectricMachineParameters::appendix_a`. The physics is `hev_physics::electric_machine`; this
//! crate maps it onto the variables of `modelDescription/ElectricMachine.xml`.
//!
//! The shaft speed is an input: the Driveline integrates it (eqs. 2.21, 2.27), with the rotor's
//! inertia as its own parameter (`I_em`, `I_gen`), so this FMU has none (an inertia here would
//! be a second copy of the Driveline's that nothing reads).

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use hev_physics::electric_machine::{Applied, ElectricMachine, ElectricMachineParameters, MachineInputs};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ElectricMachineFmu {
    /// Parameters live in the machine; it is rebuilt from them at initialization.
    machine: ElectricMachine,
    inputs: MachineInputs,
    limit_was_active: bool,
    uncontrolled_was: bool,
    over_speed_was: bool,
    e_electric: f64,
    e_mechanical: f64,
    e_loss: f64,
    /// The inverter's action at the end of the last step ([`ElectricMachine::applied`] of the
    /// inputs and the current then), kept until a value is set (the inputs or the parameters
    /// it depends on may change) or the machine is made again: the step computes it for its
    /// events, and the outputs a master reads after the step (`i_batt`, `u_em`,
    /// `current_limited`) take it rather than each computing it again. Not part of a saved
    /// state (computed again after a restore).
    #[serde(skip)]
    kept: Option<Applied>,
}

impl ElectricMachineFmu {
    /// The inverter's action now: the kept one, or computed.
    #[inline]
    fn applied(&self) -> Applied {
        self.kept.unwrap_or_else(|| self.machine.applied(&self.inputs))
    }

    fn u_em(&self) -> f64 {
        self.applied().voltage
    }
}

impl Model for ElectricMachineFmu {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(ElectricMachineFmu {
            machine: ElectricMachine::new(ElectricMachineParameters::default())?,
            inputs: MachineInputs::default(),
            limit_was_active: false,
            uncontrolled_was: false,
            over_speed_was: false,
            e_electric: 0.0,
            e_mechanical: 0.0,
            e_loss: 0.0,
            kept: None,
        })
    }

    #[inline]
    fn get_real(&self, r: u32) -> Option<f64> {
        let m = &self.machine;
        let p = &m.p;
        let u = &self.inputs;
        Some(match r {
            vr::R_em => p.resistance,
            vr::L_em => p.inductance,
            vr::k_em => p.k,
            vr::I_motor_max => p.i_motor_max,
            vr::I_generator_max => p.i_generator_max,
            vr::i_em_init => p.i_init,
            vr::S_em => u.s,
            vr::u_batt => u.u_batt,
            vr::r_source => u.r_source,
            vr::omega_em => u.omega,
            vr::T_em => m.torque_at(u.omega),
            vr::i_em => m.current,
            vr::i_batt => m.battery_current_with(u, self.applied()),
            vr::u_em => self.u_em(),
            vr::p_electric => self.u_em() * m.current,
            vr::p_mechanical => m.mechanical_power(u.omega),
            vr::p_loss => m.loss_power(),
            vr::efficiency => m.efficiency(u.omega),
            vr::back_emf => m.back_emf(u.omega),
            vr::E_electric => self.e_electric,
            vr::E_mechanical => self.e_mechanical,
            vr::E_loss => self.e_loss,
            vr::E_magnetic => m.magnetic_energy(),
            vr::omega_base => p.omega_base,
            vr::T_max => p.t_max,
            vr::P_max => p.p_max,
            vr::omega_max => p.omega_max,
            vr::k_eff => p.k_eff(u.omega),
            vr::i_limit_motor => p.current_limits(u.omega).positive,
            vr::i_limit_generator => p.current_limits(u.omega).negative,
            _ => return None,
        })
    }

    #[inline]
    fn set_real(&mut self, r: u32, x: f64) -> bool {
        self.kept = None;
        let p = &mut self.machine.p;
        let u = &mut self.inputs;
        match r {
            vr::R_em => p.resistance = x,
            vr::L_em => p.inductance = x,
            vr::k_em => p.k = x,
            vr::I_motor_max => p.i_motor_max = x,
            vr::I_generator_max => p.i_generator_max = x,
            vr::i_em_init => p.i_init = x,
            vr::omega_base => p.omega_base = x,
            vr::T_max => p.t_max = x,
            vr::P_max => p.p_max = x,
            vr::omega_max => p.omega_max = x,
            vr::S_em => u.s = x,
            vr::u_batt => u.u_batt = x,
            vr::r_source => u.r_source = x,
            vr::omega_em => u.omega = x,
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_boolean(&self, r: u32) -> Option<bool> {
        match r {
            vr::current_limited => Some(self.applied().limited),
            vr::over_speed => Some(self.machine.p.over_speed(self.inputs.omega)),
            _ => None,
        }
    }

    fn initialize(&mut self, _start_time: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.kept = None;
        self.machine = ElectricMachine::new(self.machine.p.clone()).map_err(ModelError::Error)?;
        self.e_electric = 0.0;
        self.e_mechanical = 0.0;
        self.e_loss = 0.0;
        let a = self.machine.applied(&self.inputs);
        self.limit_was_active = a.limited;
        self.uncontrolled_was = a.uncontrolled;
        self.over_speed_was = self.machine.p.over_speed(self.inputs.omega);
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        Ok(()) // every output is computed from the state and the inputs when read
    }

    // (inlined into fmi2DoStep/fmi3DoStep: a call of its own, with its frame and its result
    // passed through memory, cost about 20 instructions a step)
    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        self.kept = None;
        let s = self.machine.step(&self.inputs, h);
        self.e_electric += s.e_electric;
        self.e_mechanical += s.e_mechanical;
        self.e_loss += s.e_loss;
        if let Some(tc) = s.limit_reached_after {
            log.event(&format!(
                "t = {:.6} s: the current reached its limit {} A (S_em {}, omega_em {} rad/s)",
                t + tc,
                self.machine.current,
                self.inputs.s,
                self.inputs.omega
            ));
        }
        let a = self.machine.applied(&self.inputs);
        if a.uncontrolled && !self.uncontrolled_was {
            log.warning(&format!(
                "t = {:.6} s: overspeed: the back-EMF {:.1} V exceeds what the battery voltage {:.1} V can hold at the current limit; the current is {:.2} A",
                t + h,
                self.machine.back_emf(self.inputs.omega),
                self.inputs.u_batt,
                self.machine.current
            ));
        }
        self.uncontrolled_was = a.uncontrolled;
        let over_speed = self.machine.p.over_speed(self.inputs.omega);
        if over_speed != self.over_speed_was {
            log.event(&format!(
                "t = {:.6} s: over_speed {}: |omega_em| = {} rad/s, omega_max = {} rad/s{}",
                t + h,
                if over_speed { "engaged" } else { "released" },
                self.inputs.omega.abs(),
                self.machine.p.omega_max,
                if over_speed { "; the machine does not motor" } else { "" }
            ));
            self.over_speed_was = over_speed;
        }
        if a.limited != self.limit_was_active {
            log.event(&format!(
                "t = {:.6} s: current limit {} (i_em {:.3} A, u_em {:.2} V, S_em u_batt {:.2} V)",
                t + h,
                if a.limited { "engaged" } else { "released" },
                self.machine.current,
                a.voltage,
                self.inputs.s * self.inputs.u_batt
            ));
            self.limit_was_active = a.limited;
        }
        self.kept = Some(a);
        Ok(())
    }

    fn validate_restored(&self) -> Result<(), String> {
        self.machine.p.check()?;
        let u = &self.inputs;
        let values = [self.machine.current, u.s, u.u_batt, u.omega, self.e_electric, self.e_mechanical, self.e_loss];
        if values.iter().any(|x| !x.is_finite()) || !(-1.0..=1.0).contains(&u.s) || u.u_batt < 0.0 || self.e_loss < 0.0 {
            return Err(format!(
                "current {} A, inputs {u:?} or energies are not physical",
                self.machine.current
            ));
        }
        Ok(())
    }
}

fmi_glue::export_fmu!(ElectricMachineFmu);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_and_model_description_agree() {
        let problems = fmi_glue::conformance::check_model::<ElectricMachineFmu>(None);
        assert!(problems.is_empty(), "{problems:#?}");
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("T_em").map(|v| v.vr), Some(vr::T_em));
        assert_eq!(MODEL_INFO.variable_by_name("S_em").map(|v| v.vr), Some(vr::S_em));
        assert_eq!(MODEL_INFO.model_identifier, "ElectricMachine");
    }

    #[test]
    fn start_values_of_the_description_are_the_physics_defaults() {
        // The XML is the source of truth; the Rust defaults must not silently differ from it.
        let d = ElectricMachineParameters::default();
        let start = |name: &str| match MODEL_INFO.variable_by_name(name).map(|v| v.start) {
            Some(fmi_glue::StartValue::Real(x)) => x,
            other => panic!("{name}: {other:?}"),
        };
        assert_eq!(start("R_em"), d.resistance);
        assert_eq!(start("L_em"), d.inductance);
        assert_eq!(start("k_em"), d.k);
        assert_eq!(start("I_motor_max"), d.i_motor_max);
        assert_eq!(start("I_generator_max"), d.i_generator_max);
        assert_eq!(start("i_em_init"), d.i_init);
        assert_eq!(start("omega_base"), d.omega_base);
        assert_eq!(start("T_max"), d.t_max);
        assert_eq!(start("P_max"), d.p_max);
        assert_eq!(start("omega_max"), d.omega_max);
        // and the default is the sized parallel EM
        assert_eq!(d, ElectricMachineParameters::parallel_em());
    }

    /// The conformance check perturbs the inputs at the start values only (no current flows);
    /// here the declared direct dependencies are checked at operating points with a current,
    /// including both limits and overspeed.
    #[test]
    fn declared_dependencies_are_complete_at_operating_points() {
        let outputs: Vec<_> = MODEL_INFO
            .variables
            .iter()
            .filter(|v| v.causality == fmi_glue::Causality::Output && v.ty == fmi_glue::VarType::Real)
            .collect();
        let inputs = [vr::S_em, vr::u_batt, vr::omega_em];
        // Points below and above the base speed (94.3 rad/s), at the torque and power limits, and
        // above the speed rating (628.3 rad/s) with a motoring current.
        let points = [
            (0.6, 300.0, 40.0),
            (1.0, 50.0, 218.75),
            (1.0, 300.0, 68.75),
            (0.0, 400.0, -51.5625),
            (0.0, 800.0, -111.0),
            (1.0, 628.3, 50.0),
            (-0.5, -200.0, 10.0),
        ];
        for (s, omega, current) in points {
            let mut m = ElectricMachineFmu::new(None).unwrap();
            m.set_real(vr::S_em, s);
            m.set_real(vr::u_batt, 273.6);
            m.set_real(vr::omega_em, omega);
            m.machine.current = current;
            for input in inputs {
                let mut p = m.clone();
                let x = p.get_real(input).unwrap();
                p.set_real(input, if input == vr::S_em && x > 0.9 { x - 0.01 } else { x + 0.01 });
                for v in &outputs {
                    if p.get_real(v.vr) != m.get_real(v.vr) {
                        let deps = v.depends_on.unwrap_or(&[]);
                        assert!(deps.contains(&input), "{} moves with input vr {input} at S {s}, omega {omega}, i {current}", v.name);
                    }
                }
                for b in [vr::current_limited, vr::over_speed] {
                    if p.get_boolean(b) != m.get_boolean(b) {
                        let deps = MODEL_INFO.variable(b).and_then(|v| v.depends_on).unwrap_or(&[]);
                        assert!(deps.contains(&input), "Boolean vr {b} moves with input vr {input}");
                    }
                }
            }
        }
    }

    /// The inverter's action kept from a step gives every output bit for bit as computed from
    /// the state and the inputs at the read; any set drops it. Commands that reach both current
    /// limits, field weakening and overspeed (the limit law active, the action not the command).
    #[test]
    fn kept_action_gives_the_computed_outputs() {
        let mut m = fmi_glue::conformance::with_start_values::<ElectricMachineFmu>(None).unwrap();
        m.initialize(0.0, &mut fmi_glue::conformance::NullLog).unwrap();
        let reals: Vec<u32> = MODEL_INFO.variables.iter().filter(|v| v.ty == fmi_glue::VarType::Real).map(|v| v.vr).collect();
        let compare = |m: &ElectricMachineFmu| {
            let mut fresh = m.clone();
            fresh.kept = None;
            for &r in &reals {
                assert_eq!(m.get_real(r).map(f64::to_bits), fresh.get_real(r).map(f64::to_bits), "vr {r}");
            }
            for b in [vr::current_limited, vr::over_speed] {
                assert_eq!(m.get_boolean(b), fresh.get_boolean(b), "vr {b}");
            }
        };
        assert!(m.set_real(vr::u_batt, 273.6));
        let mut limited = 0;
        for k in 0..600 {
            let x = f64::from(k) * 0.05;
            assert!(m.set_real(vr::S_em, x.sin()));
            assert!(m.set_real(vr::omega_em, 700.0 * (0.3 * x).sin()));
            assert!(m.kept.is_none(), "a set drops the kept action");
            compare(&m);
            m.do_step(x, 0.01, &mut fmi_glue::conformance::NullLog).unwrap();
            assert!(m.kept.is_some());
            limited += usize::from(m.get_boolean(vr::current_limited) == Some(true));
            compare(&m);
        }
        assert!(limited > 20, "the limit law was active at {limited} steps only: the test misses it");
    }

    #[test]
    fn battery_current_follows_the_command_without_a_step() {
        // i_batt = (u_em/u_batt) i_em moves with S_em at once (a declared direct dependency).
        let mut m = ElectricMachineFmu::new(None).unwrap();
        m.machine.current = 10.0;
        let before = m.get_real(vr::i_batt).unwrap();
        m.set_real(vr::S_em, 0.5);
        assert_ne!(m.get_real(vr::i_batt).unwrap(), before);
    }

    /// The physics defaults are the model description's start values (the XML is the source;
    /// the monolithic reference and the optimizer use the defaults).
    #[test]
    fn physics_defaults_are_the_start_values() {
        let m = fmi_glue::conformance::with_start_values::<ElectricMachineFmu>(None).unwrap();
        assert_eq!(m.machine.p, hev_physics::electric_machine::ElectricMachineParameters::default());
    }
}
