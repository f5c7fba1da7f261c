//! The battery (thesis section 2.3.4): state of charge by coulomb counting (eq. 2.17), terminal
//! voltage from an open-circuit-voltage curve f(SOC) (the look-up table of eq. 2.16) and an
//! internal resistance, and the limits a battery management system (BMS) enforces.
//!
//! Sign convention: the current is positive when the battery discharges (delivers power).
//! Eq. 2.17 with this convention: SOC(t) = SOC_init − 1/Q_max ∫ i dt (× η_c while charging).
//!
//! At the limits, as a real pack with a BMS: the current the pack accepts is the demanded one
//! clamped to the current limits (`i_discharge_max`, `i_charge_max`); at `soc_min` the pack
//! delivers no more current (only charging is possible), at `soc_max` it accepts no more
//! charge. When the SOC reaches a limit inside a step, the current flows until that instant and
//! is zero for the rest of the step (the contactor opens); the SOC never leaves
//! [`soc_min`, `soc_max`] through a current, and never leaves [0, 1]. Whenever the accepted
//! current differs from the demanded one, `limit_active` says so.

use crate::table::Table1D;
use serde::{Deserialize, Serialize};

/// The public NiMH module curve (NREL ADVISOR `ESS_NIMH6`, the Prius NHW11 modules), as
/// `soc,ocv_module_V` CSV. The Battery FMU ships the same file in its `resources/`.
pub const NIMH_MODULE_OCV_CSV: &str = include_str!("../data/ocv_nimh_module.csv");

/// Reads an open-circuit-voltage table `soc,ocv_module_V` (through [`crate::csvfile`]; SOC
/// from 0 to 1, finite values, errors with the file and the line).
pub fn read_ocv_csv(text: &str, origin: &str) -> Result<Table1D, String> {
    use crate::csvfile::{number, read_rows};
    let at = |line: u64| format!("{origin}, line {line}");
    let rows = read_rows(text, &["soc", "ocv_module_V"], &at)?;
    let mut soc = Vec::new();
    let mut ocv = Vec::new();
    for r in &rows {
        soc.push(number(r, 0, "soc", &at)?);
        let v = number(r, 1, "ocv_module_V", &at)?;
        if v <= 0.0 {
            return Err(format!("{}: open-circuit voltage {v} V is not positive", at(r.line)));
        }
        ocv.push(v);
    }
    if soc.first() != Some(&0.0) || soc.last() != Some(&1.0) {
        return Err(format!("{origin}: the SOC column must run from 0 to 1"));
    }
    Table1D::new(soc, ocv).map_err(|e| format!("{origin}: {e}"))
}

/// Battery parameters (per module where it says so). Defaults in the Battery FMU's model
/// description, with their sources.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatteryParameters {
    pub soc_init: f64,
    /// Q_max [A·h].
    pub capacity_ah: f64,
    pub n_modules: u32,
    /// Internal resistance per module while discharging \[Ω\].
    pub r_module_discharge: f64,
    /// Internal resistance per module while charging \[Ω\].
    pub r_module_charge: f64,
    /// BMS current limits \[A\], both positive numbers.
    pub i_discharge_max: f64,
    pub i_charge_max: f64,
    /// BMS state-of-charge window.
    pub soc_min: f64,
    pub soc_max: f64,
    /// Coulombic efficiency while charging (1 in eq. 2.17).
    pub eta_coulomb: f64,
}

impl Default for BatteryParameters {
    fn default() -> Self {
        BatteryParameters {
            soc_init: 0.6,
            capacity_ah: 6.2,
            n_modules: 38,
            r_module_discharge: 0.030,
            r_module_charge: 0.020,
            i_discharge_max: 80.0,
            i_charge_max: 50.0,
            soc_min: 0.1,
            soc_max: 0.9,
            eta_coulomb: 1.0,
        }
    }
}

impl BatteryParameters {
    pub fn check(&self) -> Result<(), String> {
        let finite = [
            self.soc_init,
            self.capacity_ah,
            self.r_module_discharge,
            self.r_module_charge,
            self.i_discharge_max,
            self.i_charge_max,
            self.soc_min,
            self.soc_max,
            self.eta_coulomb,
        ];
        if finite.iter().any(|x| !x.is_finite()) {
            return Err("a battery parameter is not finite".into());
        }
        if !(0.0..=1.0).contains(&self.soc_init) {
            return Err(format!("SOC_init {} is outside [0, 1]", self.soc_init));
        }
        if !(0.0 <= self.soc_min && self.soc_min < self.soc_max && self.soc_max <= 1.0) {
            return Err(format!("the SOC window [{}, {}] must satisfy 0 <= SOC_min < SOC_max <= 1", self.soc_min, self.soc_max));
        }
        if self.capacity_ah <= 0.0 || self.n_modules == 0 {
            return Err("capacity and module count must be positive".into());
        }
        if self.r_module_discharge < 0.0 || self.r_module_charge < 0.0 || self.i_discharge_max < 0.0 || self.i_charge_max < 0.0 {
            return Err("resistances and current limits must not be negative".into());
        }
        if !(self.eta_coulomb > 0.0 && self.eta_coulomb <= 1.0) {
            return Err(format!("eta_coulomb {} is outside (0, 1]", self.eta_coulomb));
        }
        Ok(())
    }
}

/// What happened during one step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BatteryStep {
    /// The current the pack accepted \[A\] (after the current limits), until `cut_after`.
    pub current: f64,
    /// If the SOC reached its limit inside the step: the time \[s\] from the step start at which
    /// the current stopped.
    pub cut_after: Option<f64>,
    /// Energy delivered at the terminals during the step \[J\] (negative while charging).
    pub terminal_energy: f64,
    /// Energy dissipated in the internal resistance \[J\].
    pub loss_energy: f64,
}

/// A battery pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Battery {
    pub p: BatteryParameters,
    /// Open-circuit voltage of one module over SOC (f(SOC) of eq. 2.16, in volts).
    pub ocv_module: Table1D,
    pub soc: f64,
}

impl Battery {
    pub fn new(p: BatteryParameters, ocv_module: Table1D) -> Result<Self, String> {
        p.check()?;
        let soc = p.soc_init;
        Ok(Battery { p, ocv_module, soc })
    }

    /// Q_max in coulombs.
    pub fn capacity_c(&self) -> f64 {
        self.p.capacity_ah * 3600.0
    }

    pub fn n(&self) -> f64 {
        f64::from(self.p.n_modules)
    }

    // #[inline] on this and the small accessors below: the Battery FMU calls them on every
    // step and output read, and without it a call into this crate is not inlined there.
    /// Pack open-circuit voltage \[V\].
    #[inline]
    pub fn ocv(&self) -> f64 {
        self.n() * self.ocv_module.eval(self.soc)
    }

    /// Pack internal resistance for a current \[Ω\].
    #[inline]
    pub fn resistance(&self, current: f64) -> f64 {
        self.n() * if current >= 0.0 { self.p.r_module_discharge } else { self.p.r_module_charge }
    }

    /// The discharge current the BMS allows now \[A\] (0 at or below SOC_min).
    #[inline]
    pub fn discharge_available(&self) -> f64 {
        if self.soc <= self.p.soc_min { 0.0 } else { self.p.i_discharge_max }
    }

    /// The charge current the BMS allows now \[A\], as a positive number (0 at or above SOC_max).
    #[inline]
    pub fn charge_available(&self) -> f64 {
        if self.soc >= self.p.soc_max { 0.0 } else { self.p.i_charge_max }
    }

    /// The current the pack lets flow for a demanded one.
    #[inline]
    pub fn accepted_current(&self, demanded: f64) -> f64 {
        demanded.clamp(-self.charge_available(), self.discharge_available())
    }

    /// Terminal voltage for a current flowing now \[V\].
    #[inline]
    pub fn terminal_voltage(&self, current: f64) -> f64 {
        self.ocv() - self.resistance(current) * current
    }

    /// dSOC/dt for a current [1/s] (eq. 2.17).
    fn soc_rate(&self, current: f64) -> f64 {
        let eta = if current < 0.0 { self.p.eta_coulomb } else { 1.0 };
        -eta * current / self.capacity_c()
    }

    /// Advances by `h` seconds with the demanded current held constant. Exact: the SOC is
    /// linear in time for a constant current, and the terminal energy is integrated exactly
    /// over the piecewise-linear open-circuit curve.
    pub fn step(&mut self, demanded: f64, h: f64) -> BatteryStep {
        let current = self.accepted_current(demanded);
        let rate = self.soc_rate(current);
        let soc0 = self.soc;
        let free = soc0 + rate * h;
        let (soc1, duration, cut_after) = if rate < 0.0 && free < self.p.soc_min {
            let tau = ((self.p.soc_min - soc0) / rate).clamp(0.0, h);
            (self.p.soc_min, tau, Some(tau))
        } else if rate > 0.0 && free > self.p.soc_max {
            let tau = ((self.p.soc_max - soc0) / rate).clamp(0.0, h);
            (self.p.soc_max, tau, Some(tau))
        } else {
            (free, h, None)
        };
        // ∫ n·ocv(SOC(t)) i dt: with SOC linear in t, ∫ ocv dt = ∫ ocv dSOC / rate.
        let ocv_time_integral = if rate != 0.0 {
            self.n() * self.ocv_module.integral(soc0, soc1) / rate
        } else {
            self.n() * self.ocv_module.eval(soc0) * duration
        };
        let loss_energy = self.resistance(current) * current * current * duration;
        let terminal_energy = current * ocv_time_integral - loss_energy;
        self.soc = soc1;
        BatteryStep { current, cut_after, terminal_energy, loss_energy }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pack() -> Battery {
        let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in").unwrap();
        Battery::new(BatteryParameters::default(), ocv).unwrap()
    }

    #[test]
    fn nominal_pack_voltage_is_plausible() {
        let b = pack();
        // 38 modules at 7.729 V (SOC 0.6): 293.7 V open circuit; nominal 273.6 V is 7.2 V/module.
        assert!((b.ocv() - 38.0 * 7.729).abs() < 1e-9);
        // 80 A discharge: drop of 38 * 0.03 * 80 = 91.2 V.
        assert!((b.terminal_voltage(80.0) - (b.ocv() - 91.2)).abs() < 1e-9);
    }

    #[test]
    fn constant_current_soc_is_linear_and_exact() {
        let mut b = pack();
        let mut stepped = b.clone();
        b.step(10.0, 600.0);
        for _ in 0..600 {
            stepped.step(10.0, 1.0);
        }
        let expected = 0.6 - 10.0 * 600.0 / (6.2 * 3600.0);
        assert!((b.soc - expected).abs() < 1e-14);
        assert!((stepped.soc - expected).abs() < 1e-12);
    }

    #[test]
    fn energy_balance_of_a_step_is_exact() {
        // Terminal energy + loss = ∫ ocv·i dt = i · n ∫ ocv(SOC) dSOC / rate, cross-checked
        // here with a fine midpoint sum.
        let mut b = pack();
        let soc0 = b.soc;
        let s = b.step(40.0, 150.0); // SOC 0.6 -> 0.33, inside the window
        let n = 100_000;
        let dt = 150.0 / n as f64;
        let mut e = 0.0;
        for k in 0..n {
            let soc = soc0 - 40.0 * (k as f64 + 0.5) * dt / (6.2 * 3600.0);
            e += 38.0 * b.ocv_module.eval(soc) * 40.0 * dt;
        }
        assert!((s.terminal_energy + s.loss_energy - e).abs() / e < 1e-9, "{} vs {e}", s.terminal_energy + s.loss_energy);
        assert!((s.loss_energy - 38.0 * 0.03 * 1600.0 * 150.0).abs() < 1e-6);
    }

    /// The mirror of the empty pack: charging from just below SOC_max the current stops when
    /// the SOC reaches it, at τ = ΔSOC Q / (η_c |i|) (eq. 2.17), and the loss is R i² τ.
    #[test]
    fn full_pack_stops_the_charge_at_the_limit_time() {
        let mut b = pack();
        let (soc_max, q, eta) = (b.p.soc_max, b.capacity_c(), b.p.eta_coulomb);
        b.soc = soc_max - 1e-4;
        let s = b.step(-40.0, 10.0);
        let tau = 1e-4 * q / (eta * 40.0);
        assert!((s.cut_after.unwrap() - tau).abs() < 1e-9 * tau, "{:?} against {tau} s", s.cut_after);
        assert_eq!(b.soc, soc_max);
        let r = b.resistance(-40.0);
        assert!((s.loss_energy - r * 1600.0 * tau).abs() < 1e-9 * s.loss_energy, "{} J", s.loss_energy);
    }

    #[test]
    fn empty_pack_stops_the_current_and_soc_stays_at_the_limit() {
        let mut b = pack();
        b.soc = 0.1 + 1e-4;
        let s = b.step(80.0, 10.0);
        let tau = 1e-4 * 6.2 * 3600.0 / 80.0;
        assert!((s.cut_after.unwrap() - tau).abs() < 1e-9);
        assert_eq!(b.soc, 0.1);
        assert_eq!(b.discharge_available(), 0.0);
        assert_eq!(b.accepted_current(30.0), 0.0);
        // charging is still possible
        assert_eq!(b.accepted_current(-30.0), -30.0);
        let s = b.step(50.0, 100.0);
        assert_eq!(s.current, 0.0);
        assert_eq!(b.soc, 0.1);
    }

    #[test]
    fn current_limits_clamp_the_demand() {
        let b = pack();
        assert_eq!(b.accepted_current(200.0), 80.0);
        assert_eq!(b.accepted_current(-200.0), -50.0);
    }

    #[test]
    fn full_pack_accepts_no_charge() {
        let mut b = pack();
        b.soc = 0.9;
        assert_eq!(b.accepted_current(-10.0), 0.0);
        assert_eq!(b.accepted_current(10.0), 10.0);
    }

    /// A negative resistance or current limit is refused, each one alone; zero is allowed (an
    /// ideal source, or a pack that takes no current that way).
    #[test]
    fn negative_resistances_and_current_limits_are_refused() {
        let d = BatteryParameters::default();
        let each: [fn(&mut BatteryParameters, f64); 4] = [
            |p, x| p.r_module_discharge = x,
            |p, x| p.r_module_charge = x,
            |p, x| p.i_discharge_max = x,
            |p, x| p.i_charge_max = x,
        ];
        for (k, set) in each.iter().enumerate() {
            let mut p = d.clone();
            set(&mut p, -1e-3);
            assert_eq!(p.check().unwrap_err(), "resistances and current limits must not be negative", "parameter {k}");
            set(&mut p, 0.0);
            assert!(p.check().is_ok(), "parameter {k}: zero is allowed");
        }
    }

    #[test]
    fn malformed_ocv_tables_are_rejected_with_the_line() {
        let e = read_ocv_csv("soc,ocv_module_V\n0,7\nx,8\n1,9\n", "f.csv").unwrap_err();
        assert!(e.contains("f.csv, line 3"), "{e}");
        assert!(read_ocv_csv("soc,ocv_module_V\n0.1,7\n1,8\n", "f").is_err());
        assert_eq!(read_ocv_csv("soc,ocv_module_V\n0,7\n0.5,-1\n1,8\n", "f").unwrap_err(), "f, line 3: open-circuit voltage -1 V is not positive");
        assert_eq!(read_ocv_csv("soc,ocv_module_V\n0,7\n0.5,NaN\n1,8\n", "f").unwrap_err(), "f, line 3, column 2: ocv_module_V NaN is not finite");
        assert_eq!(read_ocv_csv("soc,ocv\n0,7\n1,8\n", "f").unwrap_err(), "f, line 1, column 2: expected the header soc,ocv_module_V");
        assert!(read_ocv_csv(&format!("\u{feff}{NIMH_MODULE_OCV_CSV}"), "f").is_ok());
    }
}
