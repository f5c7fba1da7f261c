//! The Controller FMU: the driver of thesis 2.3.1 (eqs. 2.1–2.3) on a drive cycle, the CVT ratio
//! of 2.3.7, the strategies of chapter 3 and the shaft-oscillation regulation of 3.5.2 (eq. 3.2).
//! The control laws are `hev_physics::controller`; this crate maps them onto the variables of
//! `modelDescription/Controller.xml` and reads the drive cycle (a shipped one from the
//! resources folder, or a user's CSV file).

use hev_fmi2::{Log, Model, ModelError, ModelInfo};
use hev_optimize::online::policy_for;
use hev_physics::controller::{Commands, Controller, ControllerParameters, Measurements, PowerSplitPolicy, Strategy};
use std::sync::Arc;
use hev_physics::cycle::DriveCycle;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/model_description.rs"));

/// The drive cycles shipped in the FMU's resources folder (the project's `cycles/`).
pub const SHIPPED_CYCLES: [&str; 6] = ["NEDC", "US06", "UDDS", "FTP75", "HWFET", "WLTC3b"];

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControllerFmu {
    p: ControllerParameters,
    /// The Enumeration `strategy`: the item value, 1-based in [`Strategy::NAMES`] (the items of
    /// the type Strategy in the model description, in that order).
    strategy: i32,
    cycle: String,
    /// Strategy replay: the path of the split schedule.
    split_schedule: String,
    resources: Option<PathBuf>,
    m: Measurements,
    ctl: Controller,
    /// What `ctl` was built from (its optimal operating line is costly): parameters, strategy
    /// and cycle text.
    built_for: Option<(ControllerParameters, Strategy, String)>,
    /// The online strategies' power-split policy (hev-optimize). A pure function of (t, SOC),
    /// so it is not serialized: rebuilt deterministically from the parameters and the cycle
    /// after a state restore.
    #[serde(skip)]
    policy: Option<Arc<dyn PowerSplitPolicy>>,
}

impl ControllerFmu {
    /// The text of the drive cycle and the name used in messages.
    fn cycle_text(&self) -> Result<(String, String), String> {
        let name = self.cycle.trim();
        if let Some(shipped) = SHIPPED_CYCLES.iter().find(|c| c.eq_ignore_ascii_case(name)) {
            let dir = self.resources.as_ref().ok_or_else(|| {
                format!("cycle '{name}' is a shipped cycle in the resources folder, but the importer gave no fmuResourceLocation")
            })?;
            let path = dir.join(format!("{shipped}.csv"));
            let text = hev_physics::csvfile::read_text_file(&path, "the drive cycle")?;
            return Ok((text, path.display().to_string()));
        }
        let path = Path::new(name);
        if !path.is_absolute() {
            return Err(format!(
                "cycle '{name}' is neither a shipped cycle ({}) nor an absolute path to a time_s,speed_kmh CSV file",
                SHIPPED_CYCLES.join(", ")
            ));
        }
        let text = hev_physics::csvfile::read_text_file(path, "the drive cycle")?;
        Ok((text, name.to_owned()))
    }

    fn build(&mut self) -> Result<(), String> {
        let name = usize::try_from(self.strategy - 1).ok().and_then(|i| Strategy::NAMES.get(i)).copied().unwrap_or_default();
        let strategy = Strategy::from_name(name)?;
        let (text, origin) = self.cycle_text()?;
        let key = (self.p.clone(), strategy, text);
        if self.built_for.as_ref() != Some(&key) {
            let cycle = DriveCycle::from_csv(&key.2, &origin)?;
            self.ctl = Controller::new(self.p.clone(), strategy, cycle)?;
            self.built_for = Some(key);
            self.policy = None;
        }
        self.ensure_policy()
    }

    /// Builds the online policy if the strategy needs one and it is missing.
    fn ensure_policy(&mut self) -> Result<(), String> {
        if self.ctl.strategy.uses_policy() && self.policy.is_none() {
            self.policy = policy_for(self.ctl.strategy, &self.p, &self.ctl.demand.cycle, &self.split_schedule)?;
        }
        Ok(())
    }

    fn out(&self) -> &Commands {
        &self.ctl.out
    }
}

fn placeholder() -> Result<Controller, String> {
    let cycle = DriveCycle::from_csv("time_s,speed_kmh\n0,0\n1,0\n", "placeholder")?;
    Controller::new(ControllerParameters::default(), Strategy::Conventional, cycle)
}

impl Model for ControllerFmu {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(resources: Option<&Path>) -> Result<Self, String> {
        Ok(ControllerFmu {
            p: ControllerParameters::default(),
            strategy: 0,
            cycle: String::new(),
            split_schedule: String::new(),
            resources: resources.map(Path::to_path_buf),
            m: Measurements::default(),
            ctl: placeholder()?,
            built_for: None,
            policy: None,
        })
    }

    fn get_real(&self, r: u32) -> Option<f64> {
        let p = &self.p;
        let m = &self.m;
        let o = self.out();
        Some(match r {
            vr::V_EM_LIMIT => p.v_em_limit,
            vr::V_EM_DISENGAGE => p.v_em_disengage,
            vr::V_HYSTERESIS => p.v_hysteresis,
            vr::K_P => p.k_p,
            vr::K_I => p.k_i,
            vr::SOC_MIN_DRIVE => p.soc_min_drive,
            vr::SOC_ON => p.soc_on,
            vr::SOC_OFF => p.soc_off,
            vr::S_ASSIST => p.s_assist,
            vr::SOC_TARGET => p.soc_target,
            vr::G_ICE_MIN => p.g_ice_min,
            vr::G_ICE_MAX => p.g_ice_max,
            vr::TAU_CVT => p.tau_cvt,
            vr::G_F => p.g_f,
            vr::G_EM => p.g_em,
            vr::V_D => p.v_d * 1e3,
            vr::OMEGA_IDLE => p.omega_idle,
            vr::OMEGA_LAUNCH => p.omega_launch,
            vr::K_P_IDLE => p.k_p_idle,
            vr::K_I_IDLE => p.k_i_idle,
            vr::V_SHIFT_12 => p.v_shift[0],
            vr::V_SHIFT_23 => p.v_shift[1],
            vr::V_SHIFT_34 => p.v_shift[2],
            vr::V_SHIFT_45 => p.v_shift[3],
            vr::V_DOWNSHIFT => p.v_downshift,
            vr::P_SERIES => p.p_series,
            vr::OMEGA_SERIES => p.omega_series,
            vr::P_SERIES_MAX => p.p_series_max,
            vr::ALPHA_GEN => p.alpha_gen,
            vr::K_P_GEN => p.k_p_gen,
            vr::K_I_GEN => p.k_i_gen,
            vr::K_P_SHAFT => p.k_p_shaft,
            vr::K_I_SHAFT => p.k_i_shaft,
            vr::K_D_SHAFT => p.k_d_shaft,
            vr::TAU_D_SHAFT => p.tau_d_shaft,
            vr::OVERLAP_TIME => p.overlap_time,
            vr::ZERO_TORQUE_TIME => p.zero_torque_time,
            vr::V_VEHICLE => m.v_vehicle,
            vr::SOC => m.soc,
            vr::OMEGA_ICE => m.omega_ice,
            vr::OMEGA_EM => m.omega_em,
            vr::OMEGA_GEN => m.omega_gen,
            vr::OMEGA_WHEEL => m.omega_wheel,
            vr::OMEGA_FINAL => m.omega_final,
            vr::I_DISCHARGE_AVAILABLE => m.i_discharge_available,
            vr::I_CHARGE_AVAILABLE => m.i_charge_available,
            vr::P_ICE => m.p_ice,
            vr::U_BATT => m.u_batt,
            vr::I_GEN => m.i_gen,
            vr::K_EM => p.em.k,
            vr::R_EM => p.em.resistance,
            vr::OMEGA_BASE_EM => p.em.omega_base,
            vr::I_EM_MOTOR_MAX => p.em.i_motor_max,
            vr::I_EM_GENERATOR_MAX => p.em.i_generator_max,
            vr::T_EM_MAX => p.em.t_max,
            vr::P_EM_MAX => p.em.p_max,
            vr::OMEGA_EM_MAX => p.em.omega_max,
            vr::P_CHARGE => p.p_charge,
            vr::OMEGA_START => p.omega_start,
            vr::CLUTCH_LAUNCH_ENGAGEMENT => p.clutch_launch_engagement,
            vr::V_BEHIND => p.v_behind,
            vr::T_BEHIND_MIN => p.t_behind_min,
            vr::CLUTCH_ICE_ENGAGEMENT => o.clutch_ice_engagement,
            vr::T_EM_REQUEST => o.t_em_request,
            vr::K_GEN => p.k_gen,
            vr::R_GEN => p.r_gen,
            vr::OMEGA_BASE_GEN => p.omega_base_gen,
            vr::I_CRANK => p.i_crank,
            vr::V_DEMAND => o.v_demand,
            vr::S_ICE => o.s_ice,
            vr::S_EM => o.s_em,
            vr::S_GEN => o.s_gen,
            vr::S_BRAKE => o.s_brake,
            vr::G_ICE => o.g_ice,
            vr::DRIVER_SIGNAL => o.driver_signal,
            vr::P_ICE_REQUEST => o.p_ice_request,
            vr::OMEGA_ICE_REQUEST => o.omega_ice_request,
            vr::SHAFT_CORRECTION => o.shaft_correction,
            vr::CYCLE_END_TIME => self.ctl.demand.cycle.end_time(),
            vr::CYCLE_DISTANCE => self.ctl.demand.cycle.distance(),
            vr::OMEGA_GEN_SET => self.ctl.series_point.0,
            vr::S_ICE_SERIES => self.ctl.series_point.1,
            vr::T_SERIES => self.ctl.series_point.2,
            vr::SPLIT_PERIOD => p.split_period,
            vr::ECMS_S0 => p.ecms_s0,
            vr::ECMS_K_P => p.ecms_k_p,
            vr::MPC_HORIZON => p.mpc_horizon,
            vr::P_DEMAND => self.ctl.x.split.p_demand,
            vr::P_ICE_SPLIT => self.ctl.x.split.p_ice,
            vr::P_EM_SPLIT => self.ctl.x.split.p_em,
            vr::SPLIT_SOLVE_TIME => self.ctl.x.split.solve_seconds,
            _ => return None,
        })
    }

    fn set_real(&mut self, r: u32, x: f64) -> bool {
        let p = &mut self.p;
        let m = &mut self.m;
        match r {
            vr::V_EM_LIMIT => p.v_em_limit = x,
            vr::V_EM_DISENGAGE => p.v_em_disengage = x,
            vr::V_HYSTERESIS => p.v_hysteresis = x,
            vr::K_P => p.k_p = x,
            vr::K_I => p.k_i = x,
            vr::SOC_MIN_DRIVE => p.soc_min_drive = x,
            vr::SOC_ON => p.soc_on = x,
            vr::SOC_OFF => p.soc_off = x,
            vr::S_ASSIST => p.s_assist = x,
            vr::SOC_TARGET => p.soc_target = x,
            vr::G_ICE_MIN => p.g_ice_min = x,
            vr::G_ICE_MAX => p.g_ice_max = x,
            vr::TAU_CVT => p.tau_cvt = x,
            vr::G_F => p.g_f = x,
            vr::G_EM => p.g_em = x,
            vr::V_D => p.v_d = x * 1e-3,
            vr::OMEGA_IDLE => p.omega_idle = x,
            vr::OMEGA_LAUNCH => p.omega_launch = x,
            vr::K_P_IDLE => p.k_p_idle = x,
            vr::K_I_IDLE => p.k_i_idle = x,
            vr::V_SHIFT_12 => p.v_shift[0] = x,
            vr::V_SHIFT_23 => p.v_shift[1] = x,
            vr::V_SHIFT_34 => p.v_shift[2] = x,
            vr::V_SHIFT_45 => p.v_shift[3] = x,
            vr::V_DOWNSHIFT => p.v_downshift = x,
            vr::P_SERIES => p.p_series = x,
            vr::OMEGA_SERIES => p.omega_series = x,
            vr::P_SERIES_MAX => p.p_series_max = x,
            vr::ALPHA_GEN => p.alpha_gen = x,
            vr::K_P_GEN => p.k_p_gen = x,
            vr::K_I_GEN => p.k_i_gen = x,
            vr::K_P_SHAFT => p.k_p_shaft = x,
            vr::K_I_SHAFT => p.k_i_shaft = x,
            vr::K_D_SHAFT => p.k_d_shaft = x,
            vr::TAU_D_SHAFT => p.tau_d_shaft = x,
            vr::OVERLAP_TIME => p.overlap_time = x,
            vr::ZERO_TORQUE_TIME => p.zero_torque_time = x,
            vr::V_VEHICLE => m.v_vehicle = x,
            vr::SOC => m.soc = x,
            vr::OMEGA_ICE => m.omega_ice = x,
            vr::OMEGA_EM => m.omega_em = x,
            vr::OMEGA_GEN => m.omega_gen = x,
            vr::OMEGA_WHEEL => m.omega_wheel = x,
            vr::OMEGA_FINAL => m.omega_final = x,
            vr::I_DISCHARGE_AVAILABLE => m.i_discharge_available = x,
            vr::I_CHARGE_AVAILABLE => m.i_charge_available = x,
            vr::P_ICE => m.p_ice = x,
            vr::U_BATT => m.u_batt = x,
            vr::I_GEN => m.i_gen = x,
            vr::K_EM => p.em.k = x,
            vr::R_EM => p.em.resistance = x,
            vr::OMEGA_BASE_EM => p.em.omega_base = x,
            vr::I_EM_MOTOR_MAX => p.em.i_motor_max = x,
            vr::I_EM_GENERATOR_MAX => p.em.i_generator_max = x,
            vr::T_EM_MAX => p.em.t_max = x,
            vr::P_EM_MAX => p.em.p_max = x,
            vr::OMEGA_EM_MAX => p.em.omega_max = x,
            vr::P_CHARGE => p.p_charge = x,
            vr::OMEGA_START => p.omega_start = x,
            vr::CLUTCH_LAUNCH_ENGAGEMENT => p.clutch_launch_engagement = x,
            vr::V_BEHIND => p.v_behind = x,
            vr::T_BEHIND_MIN => p.t_behind_min = x,
            vr::K_GEN => p.k_gen = x,
            vr::R_GEN => p.r_gen = x,
            vr::OMEGA_BASE_GEN => p.omega_base_gen = x,
            vr::I_CRANK => p.i_crank = x,
            vr::SPLIT_PERIOD => p.split_period = x,
            vr::ECMS_S0 => p.ecms_s0 = x,
            vr::ECMS_K_P => p.ecms_k_p = x,
            vr::MPC_HORIZON => p.mpc_horizon = x,
            _ => return false,
        }
        true
    }

    fn get_integer(&self, r: u32) -> Option<i32> {
        match r {
            vr::STRATEGY => Some(self.strategy),
            vr::GEAR => Some(self.out().gear),
            vr::MODE => Some(self.out().mode as i32),
            vr::CLUTCH_ICE_STATE => Some(self.m.clutch_ice_state),
            _ => None,
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match r {
            vr::CLUTCH_ICE_STATE => self.m.clutch_ice_state = x,
            vr::STRATEGY => self.strategy = x, // within [1, 7]: the glue checks min and max
            _ => return false,
        }
        true
    }

    fn get_boolean(&self, r: u32) -> Option<bool> {
        let o = self.out();
        Some(match r {
            vr::SHAFT_DAMPING => self.p.shaft_damping,
            vr::SIGNAL_OVERLAP => self.p.signal_overlap,
            vr::ZERO_TORQUE_SWITCH => self.p.zero_torque_switch,
            vr::ENGINE_ON => o.engine_on,
            vr::CLUTCH_ICE => o.clutch_ice,
            vr::CLUTCH_EM => o.clutch_em,
            vr::GENSET_ON => o.genset_on,
            vr::STARTER => o.starter,
            vr::EM_SATURATED => o.em_saturated,
            vr::BEHIND => o.behind,
            _ => return None,
        })
    }

    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        match r {
            vr::SHAFT_DAMPING => self.p.shaft_damping = x,
            vr::SIGNAL_OVERLAP => self.p.signal_overlap = x,
            vr::ZERO_TORQUE_SWITCH => self.p.zero_torque_switch = x,
            _ => return false,
        }
        true
    }

    fn get_string(&self, r: u32) -> Option<&str> {
        match r {
            vr::CYCLE => Some(self.cycle.as_str()),
            vr::SPLIT_SCHEDULE => Some(self.split_schedule.as_str()),
            _ => None,
        }
    }

    fn set_string(&mut self, r: u32, x: &str) -> bool {
        match r {
            vr::CYCLE => self.cycle = x.to_owned(),
            vr::SPLIT_SCHEDULE => {
                self.split_schedule = x.to_owned();
                self.policy = None; // read again at initialization
            }
            _ => return false,
        }
        true
    }

    fn initialize(&mut self, start_time: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.build().map_err(ModelError::Error)?;
        self.ctl.initialize(start_time, &self.m);
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        Ok(()) // a sampled controller: the outputs change in do_step only
    }

    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        let before = *self.out();
        let genset_before = self.ctl.x.genset_on;
        let after = if self.ctl.strategy.uses_policy() {
            self.ensure_policy().map_err(ModelError::Error)?;
            match self.policy.as_deref() {
                Some(policy) => *self.ctl.step_with_policy(t, h, &self.m, policy).map_err(ModelError::Error)?,
                None => return Err(ModelError::Error("the online power-split policy is missing".into())),
            }
        } else {
            *self.ctl.step(t, h, &self.m)
        };
        let t1 = t + h;
        if after.clutch_ice != before.clutch_ice {
            log.event(&format!(
                "t = {t1:.6} s: ICE clutch {} (v = {:.2} km/h, SOC {:.3})",
                if after.clutch_ice { "closes" } else { "opens" },
                self.m.v_vehicle * 3.6,
                self.m.soc
            ));
        }
        if after.clutch_em != before.clutch_em {
            log.event(&format!(
                "t = {t1:.6} s: EM clutch {} (v = {:.2} km/h)",
                if after.clutch_em { "closes" } else { "opens" },
                self.m.v_vehicle * 3.6
            ));
        }
        if after.starter != before.starter {
            log.event(&format!("t = {t1:.6} s: starter {} (omega_ice = {:.1} rad/s)", if after.starter { "on" } else { "off" }, self.m.omega_ice));
        }
        if after.behind != before.behind {
            log.event(&format!(
                "t = {t1:.6} s: {} (v = {:.2} km/h, demand {:.2} km/h)",
                if after.behind { "the car fell behind: the other source steps in" } else { "caught up with the cycle" },
                self.m.v_vehicle * 3.6,
                after.v_demand * 3.6
            ));
        }
        if self.ctl.x.genset_on != genset_before {
            log.event(&format!(
                "t = {t1:.6} s: genset {} at SOC {:.4}",
                if self.ctl.x.genset_on { "starts" } else { "stops" },
                self.m.soc
            ));
        }
        if after.gear != before.gear && self.ctl.strategy == Strategy::Conventional {
            log.event(&format!("t = {t1:.6} s: gear {} -> {} at {:.2} km/h", before.gear, after.gear, self.m.v_vehicle * 3.6));
        }
        Ok(())
    }

    fn validate_restored(&self) -> Result<(), String> {
        self.p.check()?;
        let x = &self.ctl.x;
        if ![x.driver_integral, x.gen_integral, x.idle_integral, x.p_request, x.shaft_integral, x.shaft_filter, x.soc.unwrap_or(0.0)].iter().all(|v| v.is_finite()) {
            return Err("a controller state is not finite".into());
        }
        Ok(())
    }
}

hev_fmi2::export_fmu!(ControllerFmu);

#[cfg(test)]
mod tests {
    use super::*;

    fn resources() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles")
    }

    #[test]
    fn model_and_model_description_agree() {
        let problems = hev_fmi2::conformance::check_model::<ControllerFmu>(Some(&resources()));
        assert!(problems.is_empty(), "{problems:#?}");
    }

    /// The physics defaults are the model description's start values (the XML is the contract;
    /// the monolithic reference and the optimizer use the defaults, which compute the values
    /// that follow from other parameters: G_f, G_em, V_d, the generator's k, R and alpha_gen).
    /// (Real start values to the 10 significant digits the model description writes them with.)
    #[test]
    fn physics_defaults_are_the_start_values() {
        let defaults = ControllerFmu::new(Some(&resources())).unwrap();
        let mut checked = 0;
        for v in MODEL_INFO.variables.iter().filter(|v| v.causality == hev_fmi2::Causality::Parameter) {
            match v.start {
                hev_fmi2::StartValue::Real(s) => {
                    let d = defaults.get_real(v.vr).unwrap();
                    assert!((d - s).abs() <= 1e-9 * s.abs(), "{}: the default {d} is not the start value {s}", v.name);
                    checked += 1;
                }
                hev_fmi2::StartValue::Boolean(s) => assert_eq!(defaults.get_boolean(v.vr), Some(s), "{}", v.name),
                _ => {}
            }
        }
        assert!(checked > 40, "{checked} Real parameters");
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("S_em").map(|v| v.vr), Some(vr::S_EM));
        assert_eq!(MODEL_INFO.variable_by_name("strategy").map(|v| v.vr), Some(vr::STRATEGY));
        assert_eq!(MODEL_INFO.model_identifier, "Controller");
    }

    #[test]
    fn the_strategy_items_are_the_strategies_in_order() {
        let xml = include_str!("../../../modelDescription/Controller.xml");
        let md = hev_model_description::ModelDescription::parse(xml, "Controller.xml").unwrap();
        let v = md.variable("strategy").unwrap();
        let items: Vec<(&str, i32)> = md.enumeration_items(v).iter().map(|i| (i.name.as_str(), i.value)).collect();
        let expected: Vec<(&str, i32)> = Strategy::NAMES.iter().zip(1..).map(|(n, i)| (*n, i)).collect();
        assert_eq!(items, expected);
    }
}
