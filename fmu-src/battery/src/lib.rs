//! The Battery FMU: thesis section 2.3.4, eq. 2.17 (SOC) with the open-circuit-voltage curve
//! f(SOC) of eq. 2.16, an internal resistance and the limits of a BMS. The physics is
//! `hev_physics::battery`; this crate maps it onto the variables of
//! `modelDescription/Battery.xml`.

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use hev_physics::battery::{Battery, BatteryParameters, NIMH_MODULE_OCV_CSV, read_ocv_csv};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BatteryFmu {
    /// Parameters live in the battery; it is rebuilt from them at initialization.
    battery: Battery,
    ocv_table: String,
    resources: Option<PathBuf>,
    i_batt: f64,
    i_aux: f64,
    limit_was_active: bool,
    e_terminal: f64,
    e_loss: f64,
    /// The current flowing (`i_actual`), kept from the end of the last step or of the
    /// initialization until a value is set: a step's BMS event and the reads of its outputs
    /// take it from here rather than each computing it again; `None` (after a set, and in a
    /// restored state): computed where it is read.
    #[serde(skip)]
    kept_i_actual: Option<f64>,
}

impl BatteryFmu {
    /// The demanded current: the sum of the two current inputs.
    fn demanded(&self) -> f64 {
        self.i_batt + self.i_aux
    }

    fn i_actual(&self) -> f64 {
        self.kept_i_actual.unwrap_or_else(|| self.battery.accepted_current(self.demanded()))
    }

    /// Keeps the current flowing now (after a step or the initialization).
    fn keep_i_actual(&mut self) {
        self.kept_i_actual = Some(self.battery.accepted_current(self.demanded()));
    }

    fn limit_active(&self) -> bool {
        self.i_actual() != self.demanded()
    }

    fn ocv_path(&self) -> Result<PathBuf, String> {
        let p = Path::new(&self.ocv_table);
        if p.is_absolute() {
            return Ok(p.to_path_buf());
        }
        match &self.resources {
            Some(dir) => fmi_glue::resource::inside_resources(dir, &self.ocv_table).map_err(|how| {
                format!("ocv_table '{}' leaves the FMU's resources folder {how}: give a file inside it, or an absolute path", self.ocv_table)
            }),
            None => Err(format!(
                "ocv_table '{}' is relative to the resources folder, but the importer gave no fmuResourceLocation",
                self.ocv_table
            )),
        }
    }
}

impl Model for BatteryFmu {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(resources: Option<&Path>) -> Result<Self, String> {
        // A valid battery from the start (built-in curve); initialization rebuilds it from the
        // parameters and the ocv_table file.
        let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in NiMH curve")?;
        Ok(BatteryFmu {
            battery: Battery::new(BatteryParameters::default(), ocv)?,
            ocv_table: String::new(),
            resources: resources.map(Path::to_path_buf),
            i_batt: 0.0,
            i_aux: 0.0,
            limit_was_active: false,
            e_terminal: 0.0,
            e_loss: 0.0,
            kept_i_actual: None,
        })
    }

    #[inline]
    fn get_real(&self, r: u32) -> Option<f64> {
        let b = &self.battery;
        let p = &b.p;
        Some(match r {
            vr::SOC_init => p.soc_init,
            vr::Q_max => p.capacity_ah,
            vr::R_module_discharge => p.r_module_discharge,
            vr::R_module_charge => p.r_module_charge,
            vr::I_discharge_max => p.i_discharge_max,
            vr::I_charge_max => p.i_charge_max,
            vr::SOC_min => p.soc_min,
            vr::SOC_max => p.soc_max,
            vr::eta_coulomb => p.eta_coulomb,
            vr::i_batt => self.i_batt,
            vr::i_aux => self.i_aux,
            vr::SOC => b.soc,
            vr::u_terminal => b.terminal_voltage(self.i_actual()),
            vr::u_ocv => b.ocv(),
            vr::i_actual => self.i_actual(),
            vr::p_terminal => b.terminal_voltage(self.i_actual()) * self.i_actual(),
            vr::p_loss => b.resistance(self.i_actual()) * self.i_actual().powi(2),
            vr::r_internal => b.resistance(self.i_actual()),
            vr::i_discharge_available => b.discharge_available(),
            vr::i_charge_available => b.charge_available(),
            vr::E_terminal => self.e_terminal,
            vr::E_loss => self.e_loss,
            _ => return None,
        })
    }

    #[inline]
    fn set_real(&mut self, r: u32, x: f64) -> bool {
        self.kept_i_actual = None;
        let p = &mut self.battery.p;
        match r {
            vr::SOC_init => p.soc_init = x,
            vr::Q_max => p.capacity_ah = x,
            vr::R_module_discharge => p.r_module_discharge = x,
            vr::R_module_charge => p.r_module_charge = x,
            vr::I_discharge_max => p.i_discharge_max = x,
            vr::I_charge_max => p.i_charge_max = x,
            vr::SOC_min => p.soc_min = x,
            vr::SOC_max => p.soc_max = x,
            vr::eta_coulomb => p.eta_coulomb = x,
            vr::i_batt => self.i_batt = x,
            vr::i_aux => self.i_aux = x,
            _ => return false,
        }
        true
    }

    #[inline]
    fn get_integer(&self, r: u32) -> Option<i32> {
        (r == vr::n_modules).then(|| i32::try_from(self.battery.p.n_modules).unwrap_or(i32::MAX))
    }

    #[inline]
    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        self.kept_i_actual = None;
        match (r, u32::try_from(x)) {
            (vr::n_modules, Ok(n)) => {
                self.battery.p.n_modules = n;
                true
            }
            _ => false,
        }
    }

    #[inline]
    fn get_boolean(&self, r: u32) -> Option<bool> {
        (r == vr::limit_active).then(|| self.limit_active())
    }

    fn get_string(&self, r: u32) -> Option<&str> {
        (r == vr::ocv_table).then_some(self.ocv_table.as_str())
    }

    fn set_string(&mut self, r: u32, x: &str) -> bool {
        if r != vr::ocv_table {
            return false;
        }
        self.kept_i_actual = None;
        self.ocv_table = x.to_owned();
        true
    }

    fn initialize(&mut self, _start_time: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.kept_i_actual = None;
        let path = self.ocv_path().map_err(ModelError::Error)?;
        let text = hev_physics::csvfile::read_text_file(&path, "the OCV table").map_err(ModelError::Error)?;
        let ocv = read_ocv_csv(&text, &path.display().to_string()).map_err(ModelError::Error)?;
        self.battery = Battery::new(self.battery.p.clone(), ocv).map_err(ModelError::Error)?;
        self.e_terminal = 0.0;
        self.e_loss = 0.0;
        self.keep_i_actual();
        self.limit_was_active = self.limit_active();
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        Ok(()) // every output is computed from the state and the input when read
    }

    // (inlined into fmi2DoStep/fmi3DoStep: a call of its own, with its frame and its result
    // passed through memory, cost about 20 instructions a step)
    #[inline(always)]
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> Result<(), ModelError> {
        self.kept_i_actual = None;
        let s = self.battery.step(self.demanded(), h);
        self.e_terminal += s.terminal_energy;
        self.e_loss += s.loss_energy;
        if let Some(tau) = s.cut_after {
            log.event(&format!(
                "t = {:.6} s: SOC reached the BMS limit {}; the current ({:.3} A) stops",
                t + tau,
                self.battery.soc,
                s.current
            ));
        }
        self.keep_i_actual();
        let active = self.limit_active();
        if active != self.limit_was_active {
            log.event(&format!(
                "t = {:.6} s: BMS limit {} (demanded {:.3} A, flowing {:.3} A, SOC {:.4})",
                t + h,
                if active { "engaged" } else { "released" },
                self.demanded(),
                self.i_actual(),
                self.battery.soc
            ));
            self.limit_was_active = active;
        }
        Ok(())
    }

    fn validate_restored(&self) -> Result<(), String> {
        self.battery.p.check()?;
        if !(0.0..=1.0).contains(&self.battery.soc) || !self.demanded().is_finite() {
            return Err(format!("SOC {} or current {} is not physical", self.battery.soc, self.i_batt));
        }
        Ok(())
    }
}

fmi_glue::export_fmu!(BatteryFmu);

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_glue::conformance::NullLog;

    fn resources() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../physics/data")
    }

    /// The current kept after a step or the initialization gives, bit for bit, the outputs
    /// computed from the state and the inputs at the read; any set drops it (here: currents that
    /// reach the BMS limits, so that the current flowing is not the demanded one).
    #[test]
    fn kept_current_gives_the_computed_outputs() {
        let mut m = fmi_glue::conformance::with_start_values::<BatteryFmu>(Some(&resources())).unwrap();
        m.initialize(0.0, &mut NullLog).unwrap();
        let reals: Vec<u32> = MODEL_INFO.variables.iter().filter(|v| v.ty == fmi_glue::VarType::Real).map(|v| v.vr).collect();
        let compare = |m: &BatteryFmu| {
            let mut fresh = m.clone();
            fresh.kept_i_actual = None;
            for &r in &reals {
                assert_eq!(m.get_real(r).map(f64::to_bits), fresh.get_real(r).map(f64::to_bits), "vr {r}");
            }
            assert_eq!(m.get_boolean(vr::limit_active), fresh.get_boolean(vr::limit_active));
        };
        assert!(m.kept_i_actual.is_some());
        compare(&m);
        for k in 0..400 {
            assert!(m.set_real(vr::i_batt, 2000.0 * (f64::from(k) * 0.05).sin()));
            assert!(m.kept_i_actual.is_none(), "a set drops the kept current");
            compare(&m);
            m.do_step(f64::from(k), 1.0, &mut NullLog).unwrap();
            assert!(m.kept_i_actual.is_some());
            compare(&m);
        }
    }

    #[test]
    fn model_and_model_description_agree() {
        let problems = fmi_glue::conformance::check_model::<BatteryFmu>(Some(&resources()));
        assert!(problems.is_empty(), "{problems:#?}");
    }

    #[test]
    fn every_variable_has_a_constant_with_its_value_reference() {
        assert_eq!(MODEL_INFO.variable_by_name("SOC").map(|v| v.vr), Some(vr::SOC));
        assert_eq!(MODEL_INFO.variable_by_name("i_batt").map(|v| v.vr), Some(vr::i_batt));
        assert_eq!(MODEL_INFO.model_identifier, "Battery");
    }

    /// The physics defaults are the model description's start values (the XML is the source;
    /// the monolithic reference and the optimizer use the defaults).
    #[test]
    fn physics_defaults_are_the_start_values() {
        let m = fmi_glue::conformance::with_start_values::<BatteryFmu>(Some(&resources())).unwrap();
        assert_eq!(m.battery.p, hev_physics::battery::BatteryParameters::default());
    }
}
