//! The Controller FMU: the driver of thesis 2.3.1 (eqs. 2.1–2.3) on a drive cycle, the CVT ratio
//! of 2.3.7, the strategies of chapter 3 and the shaft-oscillation regulation of 3.5.2 (eq. 3.2).
//! The control laws are `hev_physics::controller`; this crate maps them onto the variables of
//! `modelDescription/Controller.xml` and reads the drive cycle (a shipped one from the
//! resources folder, or a user's CSV file).

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use hev_optimize::online::policy_for;
use hev_physics::controller::{Commands, Controller, ControllerParameters, Measurements, PowerSplitPolicy, Strategy};
use std::sync::Arc;
use hev_physics::cycle::DriveCycle;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

/// The drive cycles shipped in the FMU's resources folder (the project's `cycles/`).
pub const SHIPPED_CYCLES: [&str; 6] = ["NEDC", "US06", "UDDS", "FTP75", "HWFET", "WLTC3b"];

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControllerFmu {
    p: ControllerParameters,
    /// The parameter `strategy`: the item value, [`Strategy::item`] (the items of the type
    /// Strategy, in that order).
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
        let strategy = Strategy::from_item(self.strategy)?;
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

/// The commands whose changes over a step are events (`do_step`).
#[derive(Clone, Copy)]
struct Switches {
    clutch_ice: bool,
    clutch_em: bool,
    starter: bool,
    behind: bool,
    gear: i32,
}

impl Switches {
    fn of(c: &Commands) -> Self {
        Switches { clutch_ice: c.clutch_ice, clutch_em: c.clutch_em, starter: c.starter, behind: c.behind, gear: c.gear }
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

    #[inline]
    fn get_real(&self, r: u32) -> Option<f64> {
        let p = &self.p;
        let m = &self.m;
        let o = self.out();
        Some(match r {
            vr::v_em_limit => p.v_em_limit,
            vr::v_em_disengage => p.v_em_disengage,
            vr::v_hysteresis => p.v_hysteresis,
            vr::K_p => p.k_p,
            vr::K_i => p.k_i,
            vr::SOC_min_drive => p.soc_min_drive,
            vr::SOC_on => p.soc_on,
            vr::SOC_off => p.soc_off,
            vr::S_assist => p.s_assist,
            vr::SOC_target => p.soc_target,
            vr::G_ice_min => p.g_ice_min,
            vr::G_ice_max => p.g_ice_max,
            vr::tau_cvt => p.tau_cvt,
            vr::G_f => p.g_f,
            vr::G_em => p.g_em,
            vr::omega_kickdown => p.omega_kickdown,
            vr::G_gear_1 => p.gear_ratios[0],
            vr::G_gear_2 => p.gear_ratios[1],
            vr::G_gear_3 => p.gear_ratios[2],
            vr::G_gear_4 => p.gear_ratios[3],
            vr::G_gear_5 => p.gear_ratios[4],
            vr::V_d => p.v_d * 1e3,
            vr::omega_idle => p.omega_idle,
            vr::omega_launch => p.omega_launch,
            vr::K_p_idle => p.k_p_idle,
            vr::K_i_idle => p.k_i_idle,
            vr::v_shift_12 => p.v_shift[0],
            vr::v_shift_23 => p.v_shift[1],
            vr::v_shift_34 => p.v_shift[2],
            vr::v_shift_45 => p.v_shift[3],
            vr::v_downshift => p.v_downshift,
            vr::P_series => p.p_series,
            vr::omega_series => p.omega_series,
            vr::P_series_max => p.p_series_max,
            vr::alpha_gen => p.alpha_gen,
            vr::K_p_gen => p.k_p_gen,
            vr::K_i_gen => p.k_i_gen,
            vr::K_p_shaft => p.k_p_shaft,
            vr::K_i_shaft => p.k_i_shaft,
            vr::K_d_shaft => p.k_d_shaft,
            vr::tau_d_shaft => p.tau_d_shaft,
            vr::overlap_time => p.overlap_time,
            vr::zero_torque_time => p.zero_torque_time,
            vr::v_vehicle => m.v_vehicle,
            vr::SOC => m.soc,
            vr::omega_ice => m.omega_ice,
            vr::omega_em => m.omega_em,
            vr::omega_gen => m.omega_gen,
            vr::omega_wheel => m.omega_wheel,
            vr::omega_final => m.omega_final,
            vr::i_discharge_available => m.i_discharge_available,
            vr::i_charge_available => m.i_charge_available,
            vr::P_ice => m.p_ice,
            vr::u_batt => m.u_batt,
            vr::i_gen => m.i_gen,
            vr::k_em => p.em.k,
            vr::R_em => p.em.resistance,
            vr::omega_base_em => p.em.omega_base,
            vr::I_em_motor_max => p.em.i_motor_max,
            vr::I_em_generator_max => p.em.i_generator_max,
            vr::T_em_max => p.em.t_max,
            vr::P_em_max => p.em.p_max,
            vr::omega_em_max => p.em.omega_max,
            vr::P_charge => p.p_charge,
            vr::omega_start => p.omega_start,
            vr::clutch_launch_engagement => p.clutch_launch_engagement,
            vr::v_behind => p.v_behind,
            vr::t_behind_min => p.t_behind_min,
            vr::clutch_ice_engagement => o.clutch_ice_engagement,
            vr::T_em_request => o.t_em_request,
            vr::k_gen => p.k_gen,
            vr::R_gen => p.r_gen,
            vr::omega_base_gen => p.omega_base_gen,
            vr::I_crank => p.i_crank,
            vr::v_demand => o.v_demand,
            vr::S_ice => o.s_ice,
            vr::S_em => o.s_em,
            vr::S_gen => o.s_gen,
            vr::S_brake => o.s_brake,
            vr::G_ice => o.g_ice,
            vr::driver_signal => o.driver_signal,
            vr::P_ice_request => o.p_ice_request,
            vr::omega_ice_request => o.omega_ice_request,
            vr::shaft_correction => o.shaft_correction,
            vr::cycle_end_time => self.ctl.demand.cycle.end_time(),
            vr::cycle_distance => self.ctl.demand.cycle.distance(),
            vr::omega_gen_set => self.ctl.series_point.0,
            vr::S_ice_series => self.ctl.series_point.1,
            vr::T_series => self.ctl.series_point.2,
            vr::split_period => p.split_period,
            vr::ecms_s0 => p.ecms_s0,
            vr::ecms_k_p => p.ecms_k_p,
            vr::mpc_horizon => p.mpc_horizon,
            vr::P_demand => self.ctl.x.split.p_demand,
            vr::P_ice_split => self.ctl.x.split.p_ice,
            vr::P_em_split => self.ctl.x.split.p_em,
            vr::split_solve_time => self.ctl.x.split.solve_seconds,
            _ => return None,
        })
    }

    #[inline]
    fn set_real(&mut self, r: u32, x: f64) -> bool {
        let p = &mut self.p;
        let m = &mut self.m;
        match r {
            vr::v_em_limit => p.v_em_limit = x,
            vr::v_em_disengage => p.v_em_disengage = x,
            vr::v_hysteresis => p.v_hysteresis = x,
            vr::K_p => p.k_p = x,
            vr::K_i => p.k_i = x,
            vr::SOC_min_drive => p.soc_min_drive = x,
            vr::SOC_on => p.soc_on = x,
            vr::SOC_off => p.soc_off = x,
            vr::S_assist => p.s_assist = x,
            vr::SOC_target => p.soc_target = x,
            vr::G_ice_min => p.g_ice_min = x,
            vr::G_ice_max => p.g_ice_max = x,
            vr::tau_cvt => p.tau_cvt = x,
            vr::G_f => p.g_f = x,
            vr::G_em => p.g_em = x,
            vr::omega_kickdown => p.omega_kickdown = x,
            vr::G_gear_1 => p.gear_ratios[0] = x,
            vr::G_gear_2 => p.gear_ratios[1] = x,
            vr::G_gear_3 => p.gear_ratios[2] = x,
            vr::G_gear_4 => p.gear_ratios[3] = x,
            vr::G_gear_5 => p.gear_ratios[4] = x,
            vr::V_d => p.v_d = x * 1e-3,
            vr::omega_idle => p.omega_idle = x,
            vr::omega_launch => p.omega_launch = x,
            vr::K_p_idle => p.k_p_idle = x,
            vr::K_i_idle => p.k_i_idle = x,
            vr::v_shift_12 => p.v_shift[0] = x,
            vr::v_shift_23 => p.v_shift[1] = x,
            vr::v_shift_34 => p.v_shift[2] = x,
            vr::v_shift_45 => p.v_shift[3] = x,
            vr::v_downshift => p.v_downshift = x,
            vr::P_series => p.p_series = x,
            vr::omega_series => p.omega_series = x,
            vr::P_series_max => p.p_series_max = x,
            vr::alpha_gen => p.alpha_gen = x,
            vr::K_p_gen => p.k_p_gen = x,
            vr::K_i_gen => p.k_i_gen = x,
            vr::K_p_shaft => p.k_p_shaft = x,
            vr::K_i_shaft => p.k_i_shaft = x,
            vr::K_d_shaft => p.k_d_shaft = x,
            vr::tau_d_shaft => p.tau_d_shaft = x,
            vr::overlap_time => p.overlap_time = x,
            vr::zero_torque_time => p.zero_torque_time = x,
            vr::v_vehicle => m.v_vehicle = x,
            vr::SOC => m.soc = x,
            vr::omega_ice => m.omega_ice = x,
            vr::omega_em => m.omega_em = x,
            vr::omega_gen => m.omega_gen = x,
            vr::omega_wheel => m.omega_wheel = x,
            vr::omega_final => m.omega_final = x,
            vr::i_discharge_available => m.i_discharge_available = x,
            vr::i_charge_available => m.i_charge_available = x,
            vr::P_ice => m.p_ice = x,
            vr::u_batt => m.u_batt = x,
            vr::i_gen => m.i_gen = x,
            vr::k_em => p.em.k = x,
            vr::R_em => p.em.resistance = x,
            vr::omega_base_em => p.em.omega_base = x,
            vr::I_em_motor_max => p.em.i_motor_max = x,
            vr::I_em_generator_max => p.em.i_generator_max = x,
            vr::T_em_max => p.em.t_max = x,
            vr::P_em_max => p.em.p_max = x,
            vr::omega_em_max => p.em.omega_max = x,
            vr::P_charge => p.p_charge = x,
            vr::omega_start => p.omega_start = x,
            vr::clutch_launch_engagement => p.clutch_launch_engagement = x,
            vr::v_behind => p.v_behind = x,
            vr::t_behind_min => p.t_behind_min = x,
            vr::k_gen => p.k_gen = x,
            vr::R_gen => p.r_gen = x,
            vr::omega_base_gen => p.omega_base_gen = x,
            vr::I_crank => p.i_crank = x,
            vr::split_period => p.split_period = x,
            vr::ecms_s0 => p.ecms_s0 = x,
            vr::ecms_k_p => p.ecms_k_p = x,
            vr::mpc_horizon => p.mpc_horizon = x,
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_integer(&self, r: u32) -> Option<i32> {
        match r {
            vr::strategy => Some(self.strategy),
            vr::gear => Some(self.out().gear),
            vr::mode => Some(self.out().mode as i32),
            vr::clutch_ice_state => Some(self.m.clutch_ice_state),
            _ => None,
        }
    }

    #[inline]
    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match r {
            vr::clutch_ice_state => self.m.clutch_ice_state = x,
            vr::strategy => self.strategy = x, // an item of Strategy: the glue checks it
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_boolean(&self, r: u32) -> Option<bool> {
        let o = self.out();
        Some(match r {
            vr::shaft_damping => self.p.shaft_damping,
            vr::cvt_stepped => self.p.cvt_stepped,
            vr::signal_overlap => self.p.signal_overlap,
            vr::zero_torque_switch => self.p.zero_torque_switch,
            vr::engine_on => o.engine_on,
            vr::clutch_ice => o.clutch_ice,
            vr::clutch_em => o.clutch_em,
            vr::genset_on => o.genset_on,
            vr::starter => o.starter,
            vr::em_saturated => o.em_saturated,
            vr::behind => o.behind,
            _ => return None,
        })
    }

    #[inline]
    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        match r {
            vr::shaft_damping => self.p.shaft_damping = x,
            vr::cvt_stepped => self.p.cvt_stepped = x,
            vr::signal_overlap => self.p.signal_overlap = x,
            vr::zero_torque_switch => self.p.zero_torque_switch = x,
            _ => return false,
        }
        true
    }

    fn get_string(&self, r: u32) -> Option<&str> {
        match r {
            vr::cycle => Some(self.cycle.as_str()),
            vr::split_schedule => Some(self.split_schedule.as_str()),
            _ => None,
        }
    }

    fn set_string(&mut self, r: u32, x: &str) -> bool {
        match r {
            vr::cycle => self.cycle = x.to_owned(),
            vr::split_schedule => {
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

    // (inlined into fmi2DoStep/fmi3DoStep: a call of its own, with its frame and its result
    // passed through memory, cost about 20 instructions a step)
    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        // (only what the events below compare is kept from before the step, and the commands
        // after it are read where they lie: copying both sets of commands cost 40 instructions
        // a step)
        let before = Switches::of(self.out());
        let genset_before = self.ctl.x.genset_on;
        if self.ctl.strategy.uses_policy() {
            self.ensure_policy().map_err(ModelError::Error)?;
            match self.policy.as_deref() {
                Some(policy) => self.ctl.step_with_policy(t, h, &self.m, policy).map_err(ModelError::Error)?,
                None => return Err(ModelError::Error("the online power-split policy is missing".into())),
            };
        } else {
            self.ctl.step(t, h, &self.m);
        }
        let after = Switches::of(self.out());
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
                self.out().v_demand * 3.6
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

fmi_glue::export_fmu!(ControllerFmu);

#[cfg(test)]
mod tests {
    use super::*;

    fn resources() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles")
    }

    #[test]
    fn model_and_model_description_agree() {
        let problems = fmi_glue::conformance::check_model::<ControllerFmu>(Some(&resources()));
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
        for v in MODEL_INFO.variables.iter().filter(|v| v.causality == fmi_glue::Causality::Parameter) {
            match v.start {
                fmi_glue::StartValue::Real(s) => {
                    let d = defaults.get_real(v.vr).unwrap();
                    assert!((d - s).abs() <= 1e-9 * s.abs(), "{}: the default {d} is not the start value {s}", v.name);
                    checked += 1;
                }
                fmi_glue::StartValue::Boolean(s) => assert_eq!(defaults.get_boolean(v.vr), Some(s), "{}", v.name),
                _ => {}
            }
        }
        assert!(checked > 40, "{checked} Real parameters");
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("S_em").map(|v| v.vr), Some(vr::S_em));
        assert_eq!(MODEL_INFO.variable_by_name("strategy").map(|v| v.vr), Some(vr::strategy));
        assert_eq!(MODEL_INFO.model_identifier, "Controller");
    }

    /// The items of the FMI 3.0 description's Strategy are the strategies by their
    /// [`Strategy::item`], and the FMI 2.0 description's Integer ranges over them.
    #[test]
    fn the_strategy_items_are_the_strategies_in_order() {
        let md = fmi_model_description::fmi3::parse(&fmi_glue::describe::fmi3(&MODEL_INFO), "Controller fmi3").unwrap();
        let v = md.variable("strategy").unwrap();
        let items: Vec<(&str, i32)> = md.enumeration_items(v).iter().map(|i| (i.name.as_str(), i.value)).collect();
        let expected: Vec<(&str, i32)> = Strategy::NAMES.iter().map(|n| (*n, Strategy::from_name(n).unwrap().item())).collect();
        assert_eq!(items, expected);
        let xml = include_str!("../../../modelDescription/Controller.xml");
        let md = fmi_model_description::ModelDescription::parse(xml, "Controller.xml").unwrap();
        let v = md.variable("strategy").unwrap();
        assert_eq!(v.var_type(), Some(fmi_model_description::VarType::Integer));
        assert_eq!(v.range(), (Some(1.0), Some(items.len() as f64)));
    }
}
