//! The electric machine (thesis section 2.3.3), and the generator of the series topology
//! (section 2.3.5, the same equations): a permanent-magnet DC machine fed by the battery through
//! an ideal chopper (the inverter).
//!
//! - eq. 2.14: `T_em = k_em · i_em`
//! - eq. 2.15: `L_em · di_em/dt = U_em − R_em · i_em − k_em · ω_em`
//! - eq. 2.16: `U_em = U_max · S_acc · f(SOC)`; here the battery supplies its terminal voltage
//!   `u_batt` (which is `U_max`-scaled `f(SOC)` less its internal drop), so the commanded
//!   voltage is `U_cmd = S_em · u_batt` with `S_em ∈ [−1, 1]`.
//!
//! **Field weakening** (an extension of eqs. 2.14–2.15, not in the thesis): above the base
//! speed `ω_base` the magnetization is weakened so that the back-EMF stays constant,
//! `k_eff(ω) = k_em · min(1, ω_base/|ω|)`, and eqs. 2.14–2.15 read `T = k_eff·i`,
//! `L di/dt = U − R i − k_eff·ω`. Below base speed the machine has constant torque per ampere,
//! above it constant back-EMF, hence constant power at a given current: what a separately
//! excited DC machine does by lowering its field current, and a PMSM by its d-axis current
//! (e.g. Chapman, *Electric Machinery Fundamentals*, the DC motor's speed control by field
//! resistance; the Prius machines' "constant torque to base speed, constant power above" of
//! ORNL/TM-2006/423). `ω_base = 0` is the thesis's machine (no field weakening). The speed is
//! an input held over a step, so `k_eff` is constant over the step and the integration below
//! stays exact.
//!
//! Sign conventions: the current `i_em` and torque are positive when motoring in the forward
//! direction (`ω_em > 0`); the battery current `i_batt` is positive when the battery
//! discharges. The chopper is ideal (lossless): `u_batt · i_batt = U_em · i_em`, so
//! `i_batt = d · i_em` with the applied duty `d = U_em / u_batt` (= `S_em` unless the inverter
//! limits the current).
//!
//! **Ratings.** The inverter keeps the machine current in `[−i_lo(ω), i_hi(ω)]` with
//! `i_hi = min(I_motor_max, T_max/k_eff, P_max/(k_eff|ω|))` and
//! `i_lo = min(I_generator_max, T_max/k_eff, P_max/(k_eff|ω|))`: the inverter's current rating,
//! the machine's torque rating and its power rating (a rating of 0 means "no such rating").
//! Above the speed rating `ω_max` (0: none) it refuses to motor: the current limit in the
//! direction that drives the rotation (`i_hi` for `ω > 0`, `i_lo` for `ω < 0`) is 0. The limits
//! depend on the speed only, so they are constant over a step. The control law, a function of
//! the present current and the (constant) inputs:
//! - while `i ≥ i_hi` and the command would drive it higher (`U_cmd > U_hold_hi`, with
//!   `U_hold_hi = R·i_hi + k_eff·ω` the voltage that holds the current at the limit), it
//!   applies `max(U_hold_hi, −u_batt)`;
//! - while `i ≤ −i_lo` and `U_cmd < U_hold_lo = −R·i_lo + k_eff·ω`, it applies
//!   `min(U_hold_lo, u_batt)`;
//! - otherwise it applies `U_cmd`.
//!
//! If a limit falls below the present current (the speed crossed `ω_max`, or a power limit
//! fell with the speed), the hold voltage makes the current decay towards the limit with the
//! time constant L/R.
//!
//! Holding a limit needs `|U_hold| ≤ u_batt`. When the back-EMF is too large for that
//! (`k_eff·ω > u_batt + R·i_lo`, or the mirror image backwards), no voltage the chopper
//! can make holds the current: the inverter applies its full opposing voltage and the current
//! flows beyond the limit (through the freewheeling diodes of a real bridge). The model says so
//! ([`StepReport::uncontrolled`]) instead of pretending. With field weakening the back-EMF never
//! exceeds `k_em·ω_base`, so a machine sized with `k_em·ω_base < u_batt` never gets there.
//!
//! Integration: for constant inputs eq. 2.15 is linear with constant coefficients, so over a
//! step with a constant applied voltage the current is exactly
//! `i(t) = i_ss + (i0 − i_ss)·exp(−t·R/L)`, `i_ss = (U − k_eff·ω)/R`, and ∫i dt and ∫i² dt have
//! closed forms. A limit is reached at the exact crossing time
//! `t_c = (L/R)·ln((i_ss − i0)/(i_ss − i_lim))`; from there on the hold voltage applies. Any
//! step size is therefore exact and stable, and the energies close:
//! `∫U·i dt = k_eff·ω∫i dt + R∫i² dt + L·(i1² − i0²)/2`.
//!
//! **Named machines.** [`ElectricMachineParameters::appendix_a`] is the thesis's machine;
//! [`ElectricMachineParameters::parallel_em`], [`ElectricMachineParameters::series_traction`]
//! and [`ElectricMachineParameters::series_generator`] are sized from public data for the
//! thesis's battery (see [`sizing`]). The default is the parallel car's EM, as the FMU's model
//! description.

use serde::{Deserialize, Serialize};

/// The sizing rule of the sized machines, and the battery numbers it rests on.
///
/// Each sized machine has a torque rating `T_max` from 0 to its base speed and a power rating
/// `P_max` above it, so `ω_base = P_max/T_max`. Its inverter must still be able to drive the
/// full torque at base speed at the lowest battery voltage it meets: the Battery FMU's defaults
/// (38 modules, ADVISOR ESS_NIMH6 open-circuit voltage 7.587 V at SOC 0.3, 0.030 Ω per module
/// discharging) at the battery's 80 A discharge limit give
/// `38·7.587 − 80·38·0.030 = 288.3 − 91.2 = 197.1 V`. With 15 % headroom for the current
/// controller, the design voltage is `U_d = 0.85·197.1 = 167.5 V`:
/// `k·ω_base + R·T_max/k ≤ U_d`. The copper loss at the rated corner (T_max, ω_base) is set by
/// an efficiency of 90 %, the low end of the 90–95 % that ORNL measured on the Prius machines
/// (ORNL/TM-2006/423; the corner is their least efficient high-power point), so
/// `R·(T_max/k)² = P_max·(1/0.9 − 1)`. Together: the current at full torque is
/// `I_T = P_max/(0.9·U_d)` and `k = T_max/I_T` (rounded), then `R` from the loss. `L` keeps the
/// Appendix A machine's time constant `L/R = 0.0091/0.7050 = 12.9 ms`. The inverter's current
/// rating is a round number just above `T_max/k`, so that the torque rating is the one that binds.
/// All three machines reach the same `k·ω_base = 150 V` and about 167 V at full torque.
pub mod sizing {
    /// Lowest battery terminal voltage under the full discharge current \[V\]: 38 modules at
    /// SOC 0.3 (7.587 V, ADVISOR ESS_NIMH6) less 80 A through 38 × 0.030 Ω.
    pub const U_BATT_MIN: f64 = 38.0 * 7.587 - 80.0 * 38.0 * 0.030;
    /// The design voltage \[V\]: 85 % of [`U_BATT_MIN`].
    pub const U_DESIGN: f64 = 0.85 * U_BATT_MIN;
    /// Efficiency at the rated corner (T_max, ω_base) that sets R.
    pub const ETA_RATED: f64 = 0.90;
    /// The Appendix A machine's electrical time constant L/R \[s\] (12.9 ms), kept by the sized ones.
    pub const TIME_CONSTANT: f64 = 0.0091 / 0.7050;
}

/// 6000 rpm [rad/s]: the top speed of the Prius MG2 (NHW11 and NHW20) and of the engine map.
pub const RPM_6000: f64 = 628.3185307179587;

/// Machine parameters. Defaults in the ElectricMachine FMU's model description, with sources.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElectricMachineParameters {
    /// R_em \[Ω\] (Appendix A: 0.7050).
    pub resistance: f64,
    /// L_em \[H\] (Appendix A: 0.0091).
    pub inductance: f64,
    /// k_em [N·m/A = V·s/rad], the magnetization of eqs. 2.14–2.15 (below base speed).
    pub k: f64,
    /// Rotor inertia [kg·m²] (Appendix A: 0.01). Not used here: the driveline integrates ω
    /// (eqs. 2.21, 2.27); the master gives it to the Driveline as `I_em` or `I_gen`.
    pub inertia: f64,
    /// Inverter current rating while motoring \[A\], a positive number (the current may reach
    /// `+i_motor_max`).
    pub i_motor_max: f64,
    /// Inverter current rating while generating \[A\], a positive number (the current may reach
    /// `−i_generator_max`).
    pub i_generator_max: f64,
    /// Current at the start \[A\].
    pub i_init: f64,
    /// Base speed of field weakening ω_base [rad/s]; 0 = no field weakening (the thesis).
    pub omega_base: f64,
    /// Torque rating T_max [N·m], both directions; 0 = no torque rating.
    pub t_max: f64,
    /// Mechanical power rating P_max \[W\], both directions; 0 = no power rating.
    pub p_max: f64,
    /// Speed rating ω_max [rad/s]: above it the machine does not motor; 0 = no speed rating.
    pub omega_max: f64,
}

impl Default for ElectricMachineParameters {
    /// The parallel car's EM ([`ElectricMachineParameters::parallel_em`]), as the FMU's
    /// model description.
    fn default() -> Self {
        Self::parallel_em()
    }
}

/// The current limits of the inverter at one speed \[A\], both positive numbers: the current
/// stays in `[−negative, positive]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentLimits {
    /// Upper bound of i_em (the motoring limit when ω ≥ 0).
    pub positive: f64,
    /// Magnitude of the lower bound of i_em (the generating limit when ω ≥ 0).
    pub negative: f64,
}

impl ElectricMachineParameters {
    /// The thesis's machine, Appendix A: R 0.7050 Ω, L 0.0091 H, J 0.01 kg·m²; k_em 0.44 N·m/A
    /// (not in the thesis: the no-load speed 273.6/0.44 = 622 rad/s is the Prius MG2's
    /// 6000 rpm), the battery's 80 A / 50 A (thesis 2.3.4) as its current limits, no field
    /// weakening and no torque, power or speed rating. This is the machine of the project
    /// before the sized sets: about 17 kW and 35 N·m.
    pub fn appendix_a() -> Self {
        ElectricMachineParameters {
            resistance: 0.7050,
            inductance: 0.0091,
            k: 0.44,
            inertia: 0.01,
            i_motor_max: 80.0,
            i_generator_max: 50.0,
            i_init: 0.0,
            omega_base: 0.0,
            t_max: 0.0,
            p_max: 0.0,
            omega_max: 0.0,
        }
    }

    /// The parallel car's EM: the Prius NHW11 (2000–2003) traction motor MG2, which ran on the
    /// thesis's 273.6 V pack: 350 N·m from 0 to about 400 rpm, 33 kW from about 1040 rpm, up to
    /// about 6000 rpm (Toyota specifications, public summaries of the XW10 Prius; the project's
    /// PARAMETERS.md). Here: T_max 350 N·m, P_max 33 kW, so ω_base = P_max/T_max = 94.3 rad/s
    /// (900 rpm, between the two published corners), ω_max 6000 rpm (628 rad/s; through the
    /// Driveline's G_em 2.0 × G_f 4.056 the EM turns at 525 rad/s at 70 km/h, where the
    /// strategies declutch it). By the rule of [`sizing`]: I_T = 33 kW/(0.9 × 167.5 V) = 219 A,
    /// k_em = 1.6 N·m/A (I_T = 218.75 A), R_em = 3.67 kW/218.75² = 0.0766 Ω, L_em = 0.99 mH
    /// (12.9 ms), k·ω_base + R·I_T = 150.9 + 16.8 = 167.6 V. Inverter rating 220 A both ways.
    /// J 0.01 kg·m²: the thesis's Appendix A (the driveline's own parameter integrates ω).
    pub fn parallel_em() -> Self {
        ElectricMachineParameters {
            resistance: 0.0766,
            inductance: 0.00099,
            k: 1.6,
            inertia: 0.01,
            i_motor_max: 220.0,
            i_generator_max: 220.0,
            i_init: 0.0,
            omega_base: 94.28571428571429, // 33 kW / 350 N·m
            t_max: 350.0,
            p_max: 33_000.0,
            omega_max: RPM_6000,
        }
    }

    /// The series car's traction motor, which alone carries all the traction power: the Prius
    /// NHW20 (2004) MG2, 50 kW over 1200–1540 rpm, 400 N·m, 6000 rpm (ORNL/TM-2006/423,
    /// "Evaluation of 2004 Toyota Prius Hybrid Electric Drive System", Staunton et al. 2006; it
    /// ran at up to 500 V from a boost converter, here it is wound for the 273.6 V pack).
    /// T_max 400 N·m, P_max 50 kW, ω_base = 125 rad/s (1194 rpm), ω_max 6000 rpm. By the rule
    /// of [`sizing`]: I_T = 50 kW/(0.9 × 167.5 V) = 332 A, k_em = 1.2 N·m/A (I_T = 333.3 A),
    /// R_em = 5.56 kW/333.3² = 0.0500 Ω, L_em = 0.645 mH (12.9 ms), k·ω_base + R·I_T =
    /// 150 + 16.7 = 166.7 V. Inverter rating 340 A both ways. Through a series gear
    /// G_em 1.25 × G_f 4.056 it turns at 615 rad/s at 131 km/h (WLTC class 3b's top speed) and
    /// gives 2030 N·m at the wheels (4 m/s² for 1700 kg).
    pub fn series_traction() -> Self {
        ElectricMachineParameters {
            resistance: 0.0500,
            inductance: 0.000645,
            k: 1.2,
            inertia: 0.01,
            i_motor_max: 340.0,
            i_generator_max: 340.0,
            i_init: 0.0,
            omega_base: 125.0, // 50 kW / 400 N·m
            t_max: 400.0,
            p_max: 50_000.0,
            omega_max: RPM_6000,
        }
    }

    /// The series car's generator, on the engine's crankshaft (ratio 1). The Prius's MG1 is a
    /// 15 kW class machine (ADVISOR GC_PRIUS_JPN: 15 kW, 55 N·m to 2500 rpm, 0.0226 kg·m²), but
    /// behind the power-split planetary it carries only 30/108 of the engine torque; on the
    /// crankshaft of a series genset it must carry all of it. Sized for the genset's range on
    /// the 1.15 L engine's optimal line (about 12–25 kW at 1300–2500 rpm) and the engine's
    /// full-load torque (96 N·m): T_max 110 N·m at its 25 kW corner, so ω_base = 227 rad/s
    /// (2170 rpm), ω_max 6000 rpm (the engine map's top speed). By the rule of [`sizing`] at
    /// the corner: I_T = 25 kW/(0.9 × 167.5 V) = 166 A, k_em = 0.66 N·m/A (I_T = 166.7 A),
    /// R_em = 2.78 kW/166.7² = 0.100 Ω, L_em = 1.29 mH (12.9 ms). With field weakening its
    /// back-EMF never exceeds k·ω_base = 150 V, below the battery's lowest 197 V at every speed,
    /// so the chopper always holds or reverses the current. Above the corner its inverter
    /// carries 240 A both ways: P_max = 150 V × 240 A = 36 kW, the power a series car's genset
    /// must sustain on the road (WLTC class 3b at 131 km/h: about 26 kW at the wheels, 32 kW at
    /// the engine on its optimal line at 3170 rpm); a range-extender's generator of the same
    /// class (the Chevrolet Volt's is rated 55 kW). Efficiency there 0.84 (copper loss 5.8 kW).
    /// J 0.0226 kg·m²: ADVISOR GC_PRIUS_JPN's rotor.
    pub fn series_generator() -> Self {
        ElectricMachineParameters {
            resistance: 0.100,
            inductance: 0.00129,
            k: 0.66,
            inertia: 0.0226,
            i_motor_max: 240.0,
            i_generator_max: 240.0,
            i_init: 0.0,
            omega_base: 227.27272727272728, // the 25 kW corner / 110 N·m
            t_max: 110.0,
            p_max: 36_000.0,
            omega_max: RPM_6000,
        }
    }

    /// The names of the machine sets, for command lines and SSP parameter sets.
    pub const SET_NAMES: [&'static str; 4] = ["appendix_a", "parallel_em", "series_traction", "series_generator"];

    /// A machine set by its name in [`ElectricMachineParameters::SET_NAMES`] (`-` may stand
    /// for `_`), `None` for another name.
    pub fn named(name: &str) -> Option<Self> {
        match name.replace('-', "_").as_str() {
            "appendix_a" => Some(Self::appendix_a()),
            "parallel_em" => Some(Self::parallel_em()),
            "series_traction" => Some(Self::series_traction()),
            "series_generator" => Some(Self::series_generator()),
            _ => None,
        }
    }

    pub fn check(&self) -> Result<(), String> {
        let named = [
            ("R_em", self.resistance),
            ("L_em", self.inductance),
            ("k_em", self.k),
            ("inertia", self.inertia),
            ("I_motor_max", self.i_motor_max),
            ("I_generator_max", self.i_generator_max),
            ("i_em_init", self.i_init),
            ("omega_base", self.omega_base),
            ("T_max", self.t_max),
            ("P_max", self.p_max),
            ("omega_max", self.omega_max),
        ];
        if let Some((name, x)) = named.iter().find(|(_, x)| !x.is_finite()) {
            return Err(format!("{name} = {x} is not a finite number"));
        }
        // R > 0 and L > 0: the electrical time constant L/R must exist and be positive. The
        // lower bounds keep R/L representable (no overflow in the exponent).
        if self.resistance < 1e-6 {
            return Err(format!("R_em = {} Ohm must be at least 1e-6 Ohm (a DC machine has a winding resistance)", self.resistance));
        }
        if self.inductance < 1e-9 {
            return Err(format!("L_em = {} H must be at least 1e-9 H", self.inductance));
        }
        if self.k <= 0.0 {
            return Err(format!("k_em = {} N.m/A must be positive", self.k));
        }
        if self.inertia < 0.0 {
            return Err(format!("the rotor inertia {} kg.m2 must not be negative", self.inertia));
        }
        if self.i_motor_max < 0.0 || self.i_generator_max < 0.0 {
            return Err(format!(
                "the current limits I_motor_max = {} A and I_generator_max = {} A must not be negative",
                self.i_motor_max, self.i_generator_max
            ));
        }
        let ratings = [("omega_base", self.omega_base), ("T_max", self.t_max), ("P_max", self.p_max), ("omega_max", self.omega_max)];
        if let Some((name, x)) = ratings.iter().find(|(_, x)| *x < 0.0) {
            return Err(format!("{name} = {x} must not be negative (0 means: none)"));
        }
        if !(-self.i_generator_max..=self.i_motor_max).contains(&self.i_init) {
            return Err(format!(
                "i_em_init = {} A is outside the current limits [-{}, {}] A",
                self.i_init, self.i_generator_max, self.i_motor_max
            ));
        }
        Ok(())
    }

    /// The electrical time constant L/R \[s\].
    pub fn time_constant(&self) -> f64 {
        self.inductance / self.resistance
    }

    /// The magnetization at speed ω [N·m/A = V·s/rad], eqs. 2.14–2.15 with field weakening:
    /// `k_em · min(1, ω_base/|ω|)` (`k_em` when `ω_base = 0`).
    pub fn k_eff(&self, omega: f64) -> f64 {
        let w = omega.abs();
        if self.omega_base > 0.0 && w > self.omega_base { self.k * (self.omega_base / w) } else { self.k }
    }

    /// Back-EMF k_eff(ω)·ω \[V\] (eq. 2.15); constant `±k_em·ω_base` above base speed.
    pub fn back_emf(&self, omega: f64) -> f64 {
        self.k_eff(omega) * omega
    }

    /// True above the speed rating: the machine refuses to motor.
    pub fn over_speed(&self, omega: f64) -> bool {
        self.omega_max > 0.0 && omega.abs() > self.omega_max
    }

    /// The inverter's current limits at speed ω (module documentation):
    /// `min(I_max, T_max/k_eff, P_max/(k_eff|ω|))` each way, and 0 in the motoring direction
    /// above `ω_max`.
    pub fn current_limits(&self, omega: f64) -> CurrentLimits {
        let k_eff = self.k_eff(omega);
        let w = omega.abs();
        let torque = if self.t_max > 0.0 { self.t_max / k_eff } else { f64::INFINITY };
        let power = if self.p_max > 0.0 && w > 0.0 { self.p_max / (k_eff * w) } else { f64::INFINITY };
        let rating = torque.min(power);
        let mut lim = CurrentLimits { positive: self.i_motor_max.min(rating), negative: self.i_generator_max.min(rating) };
        if self.over_speed(omega) {
            if omega > 0.0 {
                lim.positive = 0.0;
            } else {
                lim.negative = 0.0;
            }
        }
        lim
    }

    /// The steady-state torque range `(T_lo ≤ 0, T_hi ≥ 0)` [N·m] at speed ω and battery voltage
    /// `u_batt`, for a controller: eq. 2.15 with di/dt = 0, `U = k_eff ω + R i`, within the
    /// inverter's current limits and `|U| ≤ u_batt` (duty within [−1, 1]):
    /// `T_hi = k_eff · min(i_hi, (u_batt − k_eff ω)/R)` and
    /// `T_lo = −k_eff · min(i_lo, (u_batt + k_eff ω)/R)`, each at least 0 in magnitude.
    /// (Where the back-EMF exceeds `u_batt`, without field weakening above the no-load speed,
    /// even `U = u_batt` leaves a braking current; the range then has `T_hi = 0`.)
    pub fn steady_state_torque_range(&self, omega: f64, u_batt: f64) -> (f64, f64) {
        let k_eff = self.k_eff(omega);
        let emf = k_eff * omega;
        let lim = self.current_limits(omega);
        let u = u_batt.max(0.0);
        let i_hi = lim.positive.min((u - emf) / self.resistance).max(0.0);
        let i_lo = lim.negative.min((u + emf) / self.resistance).max(0.0);
        (-k_eff * i_lo, k_eff * i_hi)
    }
}

/// The inputs, held constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MachineInputs {
    /// S_em ∈ [−1, 1], the duty command of the chopper.
    pub s: f64,
    /// Battery terminal voltage \[V\], ≥ 0.
    pub u_batt: f64,
    /// Shaft speed ω_em [rad/s].
    pub omega: f64,
    /// Internal resistance of the source behind `u_batt` \[Ω\], ≥ 0 (the Battery's `r_internal`);
    /// 0: an ideal voltage source. Over a step the DC voltage then falls with the machine's own
    /// battery current, `u_b = u_batt − r_source (d i − d i0)`, solved with the current (see
    /// [`ElectricMachine::step`]).
    pub r_source: f64,
}

/// What the inverter does at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// The voltage at the machine's terminals \[V\].
    pub voltage: f64,
    /// The current limit law is active (the applied voltage is not the commanded one).
    pub limited: bool,
    /// The limit cannot be held: even the full opposing voltage lets the current grow.
    pub uncontrolled: bool,
}

/// What happened during one step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StepReport {
    /// ∫ U_em·i dt \[J\]: the electrical energy into the machine (= from the battery).
    pub e_electric: f64,
    /// ∫ T·ω dt \[J\]: the mechanical energy delivered at the shaft.
    pub e_mechanical: f64,
    /// ∫ R·i² dt \[J\]: the copper losses.
    pub e_loss: f64,
    /// If the current reached a limit inside the step: the time \[s\] from the step start.
    pub limit_reached_after: Option<f64>,
    /// The inverter could not hold the limit during (part of) the step.
    pub uncontrolled: bool,
}

/// One stretch of eq. 2.15 with a constant applied voltage: the current moves exponentially
/// from `i0` towards `i_ss` with rate `a = R/L`. Returns (i at the end, ∫i dt, ∫i² dt).
fn exponential_segment(i0: f64, i_ss: f64, a: f64, d: f64) -> (f64, f64, f64) {
    let delta = i0 - i_ss;
    let e = (-a * d).exp();
    // (1 − e^{−ad})/a and (1 − e^{−2ad})/(2a), accurate for small a·d too.
    let g1 = -(-a * d).exp_m1() / a;
    let g2 = -(-2.0 * a * d).exp_m1() / (2.0 * a);
    let i1 = i_ss + delta * e;
    let int_i = i_ss * d + delta * g1;
    let int_i2 = i_ss * i_ss * d + 2.0 * i_ss * delta * g1 + delta * delta * g2;
    (i1, int_i, int_i2)
}

/// A DC machine with its inverter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElectricMachine {
    pub p: ElectricMachineParameters,
    /// i_em \[A\], the state of eq. 2.15.
    pub current: f64,
    /// The magnetization k_eff of the last step [N·m/A] (k_em before the first step), for
    /// [`ElectricMachine::torque`].
    k_last: f64,
}

impl ElectricMachine {
    pub fn new(p: ElectricMachineParameters) -> Result<Self, String> {
        p.check()?;
        let current = p.i_init;
        let k_last = p.k;
        Ok(ElectricMachine { p, current, k_last })
    }

    /// T_em = k_eff(ω) · i_em [N·m] at speed ω (eq. 2.14 with field weakening).
    pub fn torque_at(&self, omega: f64) -> f64 {
        self.p.k_eff(omega) * self.current
    }

    /// T_em = k_eff · i_em [N·m] with the magnetization of the last step (k_em before the
    /// first step; always k_em without field weakening). [`ElectricMachine::torque_at`] gives
    /// it at the present speed.
    pub fn torque(&self) -> f64 {
        self.k_last * self.current
    }

    /// Back-EMF k_eff(ω) · ω_em \[V\] (eq. 2.15).
    pub fn back_emf(&self, omega: f64) -> f64 {
        self.p.back_emf(omega)
    }

    /// The inverter's current limits at speed ω \[A\].
    pub fn current_limits(&self, omega: f64) -> CurrentLimits {
        self.p.current_limits(omega)
    }

    /// The energy in the inductance, L·i²/2 \[J\].
    pub fn magnetic_energy(&self) -> f64 {
        0.5 * self.p.inductance * self.current * self.current
    }

    /// Copper losses R·i² \[W\].
    pub fn loss_power(&self) -> f64 {
        self.p.resistance * self.current * self.current
    }

    /// Mechanical power T·ω at the shaft \[W\] (positive when motoring).
    pub fn mechanical_power(&self, omega: f64) -> f64 {
        self.torque_at(omega) * omega
    }

    /// The conversion efficiency at the present operating point, without the (transient)
    /// magnetic storage term:
    /// motoring (T·ω > 0): `T·ω / (T·ω + R·i²)`; generating (T·ω < 0) with net electrical
    /// output: `(|T·ω| − R·i²) / |T·ω|`; otherwise (no shaft power, or braking where the
    /// shaft power does not even cover the copper losses) 0. Always in [0, 1], never NaN.
    pub fn efficiency(&self, omega: f64) -> f64 {
        let p_mech = self.mechanical_power(omega);
        let p_loss = self.loss_power();
        if p_mech > 0.0 {
            p_mech / (p_mech + p_loss)
        } else if p_mech < 0.0 && -p_mech > p_loss {
            (-p_mech - p_loss) / -p_mech
        } else {
            0.0
        }
    }

    fn hold_voltages(&self, omega: f64, lim: &CurrentLimits) -> (f64, f64) {
        let emf = self.back_emf(omega);
        (self.p.resistance * lim.positive + emf, -self.p.resistance * lim.negative + emf)
    }

    /// The inverter's control law at the present current (see the module documentation).
    pub fn applied(&self, u: &MachineInputs) -> Applied {
        let u_cmd = u.s * u.u_batt;
        let lim = self.current_limits(u.omega);
        let (u_hi, u_lo) = self.hold_voltages(u.omega, &lim);
        if self.current >= lim.positive && u_cmd > u_hi {
            Applied { voltage: u_hi.max(-u.u_batt), limited: true, uncontrolled: u_hi < -u.u_batt }
        } else if self.current <= -lim.negative && u_cmd < u_lo {
            Applied { voltage: u_lo.min(u.u_batt), limited: true, uncontrolled: u_lo > u.u_batt }
        } else {
            Applied { voltage: u_cmd, limited: false, uncontrolled: false }
        }
    }

    // #[inline] (here and on battery_current): read by the Electric Machine FMU on every
    // output read, where a call into this crate is not inlined otherwise.
    /// The applied chopper duty d = U_em / u_batt (S_em when the battery voltage is 0).
    #[inline]
    pub fn duty(&self, u: &MachineInputs) -> f64 {
        Self::duty_of(u, || self.applied(u))
    }

    /// [`ElectricMachine::duty`] with the inverter's action `applied` (what [`ElectricMachine::applied`]
    /// gives for `u` at the present current), computed only where the battery voltage is above 0.
    #[inline]
    fn duty_of(u: &MachineInputs, applied: impl FnOnce() -> Applied) -> f64 {
        if u.u_batt > 0.0 { applied().voltage / u.u_batt } else { u.s }
    }

    /// The battery current \[A\], positive = discharge: i_batt = d · i_em, so that
    /// u_batt · i_batt = U_em · i_em (ideal chopper).
    #[inline]
    pub fn battery_current(&self, u: &MachineInputs) -> f64 {
        self.duty(u) * self.current
    }

    /// [`ElectricMachine::battery_current`] where the inverter's action for `u` at the present
    /// current is known (`applied`: [`ElectricMachine::applied`]'s value), the same number.
    #[inline]
    pub fn battery_current_with(&self, u: &MachineInputs, applied: Applied) -> f64 {
        Self::duty_of(u, || applied) * self.current
    }

    /// Advances by `h` seconds with the inputs held constant, exactly.
    pub fn step(&mut self, u: &MachineInputs, h: f64) -> StepReport {
        let p = &self.p;
        let a = p.resistance / p.inductance;
        let emf = self.back_emf(u.omega);
        let u_cmd = u.s * u.u_batt;
        let lim = self.current_limits(u.omega);
        let (u_hi, u_lo) = self.hold_voltages(u.omega, &lim);
        let mut report = StepReport::default();
        let mut i = self.current;
        let mut t = 0.0;
        // The source's resistance (a Thevenin source, `r_source`): while the duty is S, the
        // battery current is S i and the DC voltage u_batt − r_s S (i − i0), so the machine
        // sees U = S u_batt + r_s S² i0 − r_s S² i: eq. 2.15 stays linear with the resistance
        // R + r_s S² (exact over the step, and stable for any step where the source's
        // resistance dominates the machine's: with the sized machines L/(r_s S²) ~ 2 ms).
        let r_s = u.r_source.max(0.0) * u.s * u.s;
        let u_free = u_cmd + r_s * self.current;
        let a_free = (p.resistance + r_s) / p.inductance;
        // Each stretch: (source voltage, its resistance, steady-state current, rate, duration).
        let run = |report: &mut StepReport, i: &mut f64, voltage: f64, r_src: f64, i_ss: f64, rate: f64, d: f64| {
            let (i1, int_i, int_i2) = exponential_segment(*i, i_ss, rate, d);
            report.e_electric += voltage * int_i - r_src * int_i2;
            report.e_mechanical += emf * int_i;
            report.e_loss += p.resistance * int_i2;
            *i = i1;
        };
        let free_ss = (u_free - emf) / (p.resistance + r_s);
        // The limit the command pushes towards, if it pushes beyond one: (limit, hold voltage
        // the chopper can make, steady state under it, uncontrolled?).
        let towards = if free_ss > lim.positive {
            let v = u_hi.max(-u.u_batt);
            let ss = if v == u_hi { lim.positive } else { (v - emf) / p.resistance };
            Some((lim.positive, v, ss, u_hi < -u.u_batt, 1.0))
        } else if free_ss < -lim.negative {
            let v = u_lo.min(u.u_batt);
            let ss = if v == u_lo { -lim.negative } else { (v - emf) / p.resistance };
            Some((-lim.negative, v, ss, u_lo > u.u_batt, -1.0))
        } else {
            None
        };
        match towards {
            None => run(&mut report, &mut i, u_free, r_s, free_ss, a_free, h),
            Some((limit, v_hold, hold_ss, uncontrolled, sign)) => {
                // `sign·(limit − i) > 0`: the current has not reached the limit yet.
                let gap = sign * (limit - i);
                if gap > 0.0 {
                    // The free solution crosses the limit at t_c = (L/R) ln((i_ss − i0)/(i_ss − i_lim)).
                    // `beyond` > 0 since the command pushes beyond the limit, except for
                    // rounding when the command is within an ulp of the hold voltage: then the
                    // limit is never reached.
                    let beyond = sign * (free_ss - limit);
                    let t_c = if beyond > 0.0 { (gap / beyond).ln_1p() / a_free } else { f64::INFINITY };
                    if t_c >= h {
                        run(&mut report, &mut i, u_free, r_s, free_ss, a_free, h);
                    } else {
                        run(&mut report, &mut i, u_free, r_s, free_ss, a_free, t_c);
                        i = limit; // exactly at the limit (the crossing is exact up to rounding)
                        t = t_c;
                        report.limit_reached_after = Some(t_c);
                    }
                }
                if t < h && sign * (i - limit) >= 0.0 {
                    run(&mut report, &mut i, v_hold, 0.0, hold_ss, a, h - t);
                    report.uncontrolled = uncontrolled;
                }
            }
        }
        self.current = i;
        self.k_last = p.k_eff(u.omega);
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis's Appendix A machine: these tests are the ones from before the sized
    /// machines, with their numbers unchanged (k 0.44, 80/50 A), so the set reproduces the
    /// earlier behaviour exactly.
    fn machine() -> ElectricMachine {
        ElectricMachine::new(ElectricMachineParameters::appendix_a()).unwrap()
    }

    fn inputs(s: f64, omega: f64) -> MachineInputs {
        MachineInputs { s, u_batt: 273.6, omega, r_source: 0.0 }
    }

    /// k_em min(1, ω_base/|ω|), written here from the definition (no field weakening when
    /// ω_base = 0).
    fn k_eff_reference(p: &ElectricMachineParameters, omega: f64) -> f64 {
        if p.omega_base == 0.0 || omega.abs() <= p.omega_base { p.k } else { p.k * p.omega_base / omega.abs() }
    }

    /// Fine RK4 of eq. 2.15 with the inverter law, as an independent reference.
    fn rk4(m: &ElectricMachine, u: &MachineInputs, h: f64, n: usize) -> f64 {
        let mut x = m.clone();
        let dt = h / n as f64;
        let f = |x: &ElectricMachine, i: f64| {
            let mut y = x.clone();
            y.current = i;
            (y.applied(u).voltage - x.p.resistance * i - k_eff_reference(&x.p, u.omega) * u.omega) / x.p.inductance
        };
        for _ in 0..n {
            let i = x.current;
            let k1 = f(&x, i);
            let k2 = f(&x, i + 0.5 * dt * k1);
            let k3 = f(&x, i + 0.5 * dt * k2);
            let k4 = f(&x, i + dt * k3);
            x.current = i + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        x.current
    }

    #[test]
    fn steady_state_torque_is_k_u_minus_k_omega_over_r() {
        let mut m = machine();
        let u = inputs(0.6, 300.0);
        m.step(&u, 1.0); // 77 time constants
        let expected = 0.44 * (0.6 * 273.6 - 0.44 * 300.0) / 0.7050;
        assert!((m.torque() - expected).abs() < 1e-9, "{} vs {expected}", m.torque());
    }

    #[test]
    fn current_rises_with_the_time_constant_l_over_r() {
        let mut m = machine();
        let u = inputs(0.1, 0.0);
        let tau = 0.0091 / 0.7050;
        m.step(&u, tau);
        let i_ss = 0.1 * 273.6 / 0.7050;
        assert!((m.current / i_ss - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn one_big_step_equals_many_small_ones() {
        let u = inputs(0.5, 200.0);
        let mut big = machine();
        let mut small = machine();
        let r_big = big.step(&u, 0.1);
        let mut e = 0.0;
        for _ in 0..1000 {
            e += small.step(&u, 1e-4).e_electric;
        }
        assert!((big.current - small.current).abs() < 1e-10);
        assert!((r_big.e_electric - e).abs() < 1e-9 * e.abs());
    }

    #[test]
    fn energy_balance_closes_with_and_without_limiting() {
        for (s, omega) in [(0.5, 200.0), (1.0, 0.0), (0.0, 500.0), (-1.0, 100.0), (0.0, 800.0), (1.0, -800.0)] {
            let mut m = machine();
            let u = inputs(s, omega);
            let e_mag0 = m.magnetic_energy();
            let r = m.step(&u, 0.05);
            let residual = r.e_electric - r.e_mechanical - r.e_loss - (m.magnetic_energy() - e_mag0);
            assert!(residual.abs() < 1e-10 * r.e_electric.abs().max(1.0), "S {s}, omega {omega}: {residual}");
        }
    }

    #[test]
    fn motoring_limit_is_reached_at_the_exact_time_and_held() {
        let mut m = machine();
        let u = inputs(1.0, 0.0);
        let i_ss: f64 = 273.6 / 0.7050;
        let tau = 0.0091 / 0.7050;
        let r = m.step(&u, 0.1);
        let t_c = tau * (i_ss / (i_ss - 80.0)).ln();
        assert!((r.limit_reached_after.unwrap() - t_c).abs() < 1e-14);
        assert_eq!(m.current, 80.0);
        let a = m.applied(&u);
        assert!(a.limited && !a.uncontrolled);
        assert!((a.voltage - 0.7050 * 80.0).abs() < 1e-12);
        // The battery delivers U·i: i_batt = (R·80/273.6)·80.
        assert!((m.battery_current(&u) - 0.705 * 80.0 * 80.0 / 273.6).abs() < 1e-9);
    }

    #[test]
    fn generating_limit_holds_and_the_battery_is_charged() {
        let mut m = machine();
        let u = inputs(0.0, 500.0);
        m.step(&u, 0.1);
        assert_eq!(m.current, -50.0);
        assert!(m.applied(&u).limited);
        assert!(m.battery_current(&u) < 0.0);
        assert!((m.applied(&u).voltage - (0.44 * 500.0 - 0.705 * 50.0)).abs() < 1e-9);
    }

    #[test]
    fn overspeed_cannot_be_held_and_says_so() {
        // k·ω = 352 V > 273.6 V + R·50 A: the current goes beyond −50 A through the diodes.
        let mut m = machine();
        let u = inputs(0.0, 800.0);
        let r = m.step(&u, 1.0);
        assert!(r.uncontrolled);
        let i_diode = (273.6 - 352.0) / 0.7050;
        assert!((m.current - i_diode).abs() < 1e-9);
        assert!(m.applied(&u).uncontrolled);
    }

    #[test]
    fn matches_a_fine_rk4_including_limits() {
        let seq = [(0.3, 0.0), (1.0, 50.0), (1.0, 150.0), (-0.2, 300.0), (0.0, 600.0), (0.7, 400.0), (0.0, 800.0), (0.5, 300.0)];
        let mut m = machine();
        for (s, omega) in seq {
            let u = inputs(s, omega);
            let reference = rk4(&m, &u, 0.02, 200_000);
            m.step(&u, 0.02);
            // RK4 chatters around a held limit by about dt·di/dt (the inverter law switches
            // there, ~1e-4 A at dt = 1e-7 s); 1e-3 A covers that (a wrong crossing is ~1 A off).
            assert!((m.current - reference).abs() < 1e-3, "S {s}, omega {omega}: {} vs {reference}", m.current);
        }
    }

    #[test]
    fn commands_within_rounding_of_the_hold_voltage_stay_finite() {
        // S_em u_batt a few ulps either side of R·I_motor_max + k·ω, for many speeds: where
        // rounding puts the free steady state a hair below the limit although the command is
        // above the hold voltage, the crossing time must not become NaN.
        for n in 0..2000 {
            let omega = f64::from(n) * 0.2505;
            let s0: f64 = (0.7050 * 80.0 + 0.44 * omega) / 273.6;
            if s0 > 1.0 {
                break;
            }
            for k in -4i64..=4 {
                let s = f64::from_bits(s0.to_bits().wrapping_add_signed(k)).min(1.0);
                let mut m = machine();
                m.current = 80.0 - 1e-3;
                let r = m.step(&inputs(s, omega), 0.01);
                assert!(m.current.is_finite() && r.e_electric.is_finite() && r.e_loss.is_finite(), "S {s}");
                assert!(m.current <= 80.0 + 1e-9, "S {s}: {}", m.current);
            }
        }
    }

    #[test]
    fn efficiency_is_defined_everywhere() {
        let mut m = machine();
        assert_eq!(m.efficiency(0.0), 0.0);
        m.current = 40.0;
        let e = 0.44 * 300.0;
        assert!((m.efficiency(300.0) - e / (e + 0.705 * 40.0)).abs() < 1e-12);
        m.current = -40.0;
        assert!((m.efficiency(300.0) - (e - 0.705 * 40.0) / e).abs() < 1e-12);
        assert_eq!(m.efficiency(10.0), 0.0); // braking that does not cover the losses
        assert_eq!(m.efficiency(0.0), 0.0);
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let p = ElectricMachineParameters { resistance: 0.0, ..ElectricMachineParameters::appendix_a() };
        assert!(ElectricMachine::new(p).unwrap_err().contains("R_em"));
        let p = ElectricMachineParameters { inductance: 0.0, ..ElectricMachineParameters::appendix_a() };
        assert!(ElectricMachine::new(p).unwrap_err().contains("L_em"));
        let p = ElectricMachineParameters { i_init: 100.0, ..ElectricMachineParameters::appendix_a() };
        assert!(ElectricMachine::new(p).unwrap_err().contains("i_em_init"));
        for (name, p) in [
            ("omega_base", ElectricMachineParameters { omega_base: -1.0, ..ElectricMachineParameters::parallel_em() }),
            ("T_max", ElectricMachineParameters { t_max: -1.0, ..ElectricMachineParameters::parallel_em() }),
            ("P_max", ElectricMachineParameters { p_max: f64::NAN, ..ElectricMachineParameters::parallel_em() }),
            ("omega_max", ElectricMachineParameters { omega_max: -5.0, ..ElectricMachineParameters::parallel_em() }),
        ] {
            assert!(ElectricMachine::new(p).unwrap_err().contains(name), "{name}");
        }
    }

    // ---- the sized machines: field weakening, ratings, sizing ----

    fn sized(p: ElectricMachineParameters) -> ElectricMachine {
        ElectricMachine::new(p).unwrap()
    }

    /// The lowest battery voltage, from the Battery model's own defaults (not from `sizing`):
    /// SOC 0.3 at the 80 A discharge limit.
    fn battery_min_voltage() -> f64 {
        use crate::battery::{read_ocv_csv, Battery, BatteryParameters, NIMH_MODULE_OCV_CSV};
        let p = BatteryParameters { soc_init: 0.3, ..BatteryParameters::default() };
        let i = p.i_discharge_max;
        let b = Battery::new(p, read_ocv_csv(NIMH_MODULE_OCV_CSV, "test").unwrap()).unwrap();
        b.terminal_voltage(i)
    }

    #[test]
    fn every_named_set_is_valid_and_found_by_name() {
        for name in ElectricMachineParameters::SET_NAMES {
            let p = ElectricMachineParameters::named(name).unwrap();
            p.check().unwrap();
            assert_eq!(ElectricMachineParameters::named(&name.replace('_', "-")), Some(p));
        }
        assert_eq!(ElectricMachineParameters::named("appendix_a"), Some(ElectricMachineParameters::appendix_a()));
        assert!(ElectricMachineParameters::named("prius").is_none());
    }

    #[test]
    fn appendix_a_is_the_machine_without_ratings() {
        let p = ElectricMachineParameters::appendix_a();
        for omega in [0.0, 100.0, 622.0, 1000.0, -1000.0] {
            assert_eq!(p.k_eff(omega), 0.44);
            assert_eq!(p.current_limits(omega), CurrentLimits { positive: 80.0, negative: 50.0 });
            assert!(!p.over_speed(omega));
        }
        assert_eq!((p.resistance, p.inductance, p.inertia), (0.7050, 0.0091, 0.01));
    }

    #[test]
    fn torque_speed_envelope_of_the_parallel_em_in_steady_state() {
        // Full command at the lowest battery voltage, stepped to steady state (1 s = 1000 L/R):
        // 350 N.m up to the base speed, 33 kW above it, no motoring above 6000 rpm; and the
        // mirror image generating (S = -1), which stays allowed above 6000 rpm.
        let u_batt = battery_min_voltage();
        let omega_base = 33_000.0 / 350.0;
        for omega in [0.0, 20.0, 60.0, 94.0, 120.0, 200.0, 350.0, 525.8, 620.0, 640.0, 700.0] {
            let expected: f64 = if omega > 6000.0 * std::f64::consts::PI / 30.0 {
                0.0
            } else if omega <= omega_base {
                350.0
            } else {
                33_000.0 / omega
            };
            let mut m = sized(ElectricMachineParameters::parallel_em());
            m.step(&MachineInputs { s: 1.0, u_batt, omega, r_source: 0.0 }, 1.0);
            assert!((m.torque_at(omega) - expected).abs() < 1e-9 * 350.0, "omega {omega}: {} vs {expected}", m.torque_at(omega));
            assert!(m.applied(&MachineInputs { s: 1.0, u_batt, omega, r_source: 0.0 }).limited);
            let (t_lo, t_hi) = m.p.steady_state_torque_range(omega, u_batt);
            assert!((t_hi - expected).abs() < 1e-9 * 350.0, "range at {omega}: {t_hi}");
            let generating: f64 = if omega <= omega_base { -350.0 } else { -33_000.0 / omega };
            let mut g = sized(ElectricMachineParameters::parallel_em());
            g.step(&MachineInputs { s: -1.0, u_batt, omega, r_source: 0.0 }, 1.0);
            assert!((g.torque_at(omega) - generating).abs() < 1e-9 * 350.0, "omega {omega}: {} vs {generating}", g.torque_at(omega));
            assert!((t_lo - generating).abs() < 1e-9 * 350.0);
            println!("omega {omega:6.1} rad/s: motoring {:7.2} N.m, generating {:7.2} N.m", m.torque_at(omega), g.torque_at(omega));
        }
    }

    #[test]
    fn field_weakened_back_emf_is_constant_above_base_speed() {
        let p = ElectricMachineParameters::parallel_em();
        let k_wb = 1.6 * 33_000.0 / 350.0; // 150.86 V
        for omega in [1.01, 1.5, 3.0, 6.0].map(|x| x * p.omega_base) {
            assert!((p.back_emf(omega) - k_wb).abs() < 1e-9, "{omega}");
            assert!((p.back_emf(-omega) + k_wb).abs() < 1e-9);
        }
        assert!((p.back_emf(50.0) - 1.6 * 50.0).abs() < 1e-12); // below base speed: k_em omega
        // The steady current for one voltage is then the same at every speed above base:
        // (U - k omega_base)/R = 100 A.
        let u_batt = 273.6;
        let s = (k_wb + 0.0766 * 100.0) / u_batt;
        for omega in [150.0, 300.0, 600.0] {
            let mut m = sized(p.clone());
            m.step(&MachineInputs { s, u_batt, omega, r_source: 0.0 }, 1.0);
            assert!((m.current - 100.0).abs() < 1e-9, "omega {omega}: {}", m.current);
            // and the torque k_eff i falls as 1/omega: constant power
            assert!((m.torque_at(omega) * omega - k_wb * 100.0).abs() < 1e-6);
        }
    }

    /// Inputs that cross the base speed, hit the torque, power and current limits, go above
    /// the speed rating with a motoring current, and generate.
    const SIZED_SEQUENCE: [(f64, f64); 10] = [
        (1.0, 0.0),
        (1.0, 80.0),
        (1.0, 200.0),
        (0.7, 400.0),
        (0.6, 600.0),
        (1.0, 700.0),
        (-1.0, 700.0),
        (0.3, 300.0),
        (-0.5, 50.0),
        (-1.0, -300.0),
    ];

    #[test]
    fn energy_closes_with_field_weakening_and_ratings() {
        for p in [ElectricMachineParameters::parallel_em(), ElectricMachineParameters::series_traction(), ElectricMachineParameters::series_generator()] {
            let mut m = sized(p);
            m.current = 150.0; // start with a motoring current (within every set's limits)
            for h in [1e-3, 0.05] {
                for (s, omega) in SIZED_SEQUENCE {
                    let u = MachineInputs { s, u_batt: 250.0, omega, r_source: 0.0 };
                    let e_mag0 = m.magnetic_energy();
                    let i0 = m.current;
                    let r = m.step(&u, h);
                    let residual = r.e_electric - r.e_mechanical - r.e_loss - (m.magnetic_energy() - e_mag0);
                    let scale = r.e_electric.abs() + r.e_mechanical.abs() + r.e_loss;
                    assert!(residual.abs() < 1e-10 * scale.max(1.0), "S {s}, omega {omega}, i0 {i0}: {residual}");
                    // the mechanical energy is the torque k_eff i times omega, integrated
                    assert!(r.e_mechanical.is_finite() && r.e_loss >= 0.0);
                }
            }
        }
    }

    #[test]
    fn matches_a_fine_rk4_with_field_weakening_and_ratings() {
        let mut m = sized(ElectricMachineParameters::parallel_em());
        m.current = 150.0;
        for (s, omega) in SIZED_SEQUENCE {
            let u = MachineInputs { s, u_batt: 250.0, omega, r_source: 0.0 };
            let reference = rk4(&m, &u, 0.01, 200_000);
            m.step(&u, 0.01);
            // RK4 chatters around a held limit by up to dt di/dt (dt = 5e-8 s, di/dt up to
            // 400 V / 0.99 mH: 0.02 A; 1e-2 A covers it, a wrong crossing time or limit is
            // amperes off).
            assert!((m.current - reference).abs() < 1e-2, "S {s}, omega {omega}: {} vs {reference}", m.current);
        }
    }

    #[test]
    fn above_the_speed_rating_the_machine_does_not_motor() {
        let p = ElectricMachineParameters::parallel_em();
        for omega in [700.0f64, -700.0] {
            let mut m = sized(p.clone());
            m.current = omega.signum() * 150.0; // motoring in the direction of rotation
            let u = MachineInputs { s: omega.signum(), u_batt: 273.6, omega, r_source: 0.0 };
            assert!(p.over_speed(omega));
            let lim = p.current_limits(omega);
            assert_eq!(if omega > 0.0 { lim.positive } else { lim.negative }, 0.0);
            m.step(&u, 1.0); // the current decays with L/R = 12.9 ms to 0
            assert!(m.current.abs() < 1e-9, "{omega}: {}", m.current);
            assert!(m.applied(&u).limited);
        }
        assert!(!p.over_speed(600.0) && !p.over_speed(-600.0));
    }

    #[test]
    fn steady_state_torque_range_has_the_voltage_limit() {
        // Appendix A at 273.6 V and 500 rad/s: the voltage allows (273.6 - 220)/0.705 = 76.0 A,
        // less than its 80 A; a full command in steady state gives exactly that.
        let p = ElectricMachineParameters::appendix_a();
        let i_v = (273.6 - 0.44 * 500.0) / 0.705;
        let (t_lo, t_hi) = p.steady_state_torque_range(500.0, 273.6);
        assert!((t_hi - 0.44 * i_v).abs() < 1e-9);
        assert!((t_lo + 0.44 * 50.0).abs() < 1e-12);
        let mut m = machine();
        m.step(&MachineInputs { s: 1.0, u_batt: 273.6, omega: 500.0, r_source: 0.0 }, 1.0);
        assert!((m.torque() - t_hi).abs() < 1e-9);
        // above the no-load speed it cannot motor at all
        assert_eq!(p.steady_state_torque_range(700.0, 273.6).1, 0.0);
    }

    #[test]
    fn sized_machines_follow_the_sizing_rule() {
        // Independent references: the Battery model's lowest voltage, the public ratings, the
        // Appendix A time constant, and the speeds the cars need.
        let u_min = battery_min_voltage();
        assert!((u_min - 197.106).abs() < 1e-9, "{u_min}");
        assert!((sizing::U_BATT_MIN - u_min).abs() < 1e-9);
        let kmh = |v: f64| v / 3.6;
        let em_speed = |g_em: f64, v_kmh: f64| kmh(v_kmh) / 0.3 * g_em * 4.056;
        let sets = [
            ("parallel EM (NHW11 MG2)", ElectricMachineParameters::parallel_em(), 350.0, 33_000.0, em_speed(2.0, 70.0)),
            ("series traction (NHW20 MG2)", ElectricMachineParameters::series_traction(), 400.0, 50_000.0, em_speed(1.25, 131.3)),
            ("series generator", ElectricMachineParameters::series_generator(), 110.0, 25_000.0, 2500.0 * std::f64::consts::PI / 30.0),
        ];
        for (name, p, t_max, p_max, omega_needed) in sets {
            // the corner power T_max ω_base (the generator is rated above it: see below)
            assert_eq!(p.t_max, t_max, "{name}");
            assert!((p.omega_base - p_max / t_max).abs() < 1e-12, "{name}: omega_base = P/T");
            let i_t = t_max / p.k;
            let v_full = p.k * p.omega_base + p.resistance * i_t;
            assert!(v_full < 0.86 * u_min, "{name}: {v_full} V at full torque and base speed vs {u_min} V");
            let eta = p_max / (p_max + p.resistance * i_t * i_t);
            assert!((eta - 0.90).abs() < 0.005, "{name}: rated efficiency {eta}");
            assert!((p.time_constant() / (0.0091 / 0.7050) - 1.0).abs() < 0.01, "{name}: L/R {}", p.time_constant());
            if name == "series generator" {
                // rated above its corner: the inverter's current gives P_max at the field-weakened
                // back-EMF k ω_base (150 V), the genset's sustained road power
                assert!((p.p_max - p.k * p.omega_base * p.i_generator_max).abs() < 1e-6 && p.p_max >= 32e3, "{name}: {}", p.p_max);
            } else {
                assert_eq!(p.p_max, p_max, "{name}");
                assert!(p.i_motor_max >= i_t && p.i_motor_max <= 1.03 * i_t, "{name}: inverter rating {} vs T/k {i_t}", p.i_motor_max);
            }
            assert!(p.omega_max >= omega_needed, "{name}: {} < {omega_needed}", p.omega_max);
            // the back-EMF stays below the lowest battery voltage at every speed
            for omega in [0.0, p.omega_base, p.omega_max, 2.0 * p.omega_max] {
                assert!(p.back_emf(omega) < 0.8 * u_min, "{name}: back-EMF {} V at {omega}", p.back_emf(omega));
            }
            // the full-torque envelope is reachable at the lowest voltage: range = ratings
            let (_, t_hi) = p.steady_state_torque_range(p.omega_base, u_min);
            assert!((t_hi - t_max).abs() < 1e-9 * t_max, "{name}: {t_hi}");
            println!("{name}: k {} N.m/A, R {} Ohm, L {} H, I_T {i_t:.1} A, {v_full:.1} V of {u_min:.1} V, eta_rated {eta:.4}", p.k, p.resistance, p.inductance);
        }
    }

    /// Steady-state motoring efficiency from eqs. 2.14-2.15 with di/dt = 0, written here:
    /// i = T/k_eff, P_el = T w + R i^2. `None` where the machine cannot give the torque at
    /// `u_batt` (its ratings or the voltage k_eff w + R i <= u_batt).
    fn steady_efficiency(p: &ElectricMachineParameters, omega: f64, torque: f64, u_batt: f64, i_limit: f64) -> Option<f64> {
        let k_eff = k_eff_reference(p, omega);
        let i = torque / k_eff;
        let p_mech = torque * omega;
        let rated = (p.t_max == 0.0 || torque <= p.t_max) && (p.p_max == 0.0 || p_mech <= p.p_max);
        (rated && i <= i_limit && k_eff * omega + p.resistance * i <= u_batt).then(|| p_mech / (p_mech + p.resistance * i * i))
    }

    #[test]
    fn series_traction_motor_is_efficient_over_nedc_operating_points() {
        // The operating points of NEDC (ECE-15 urban cycles and the EUDC): cruises and
        // accelerations [km/h, m/s2], as the series car's only traction machine drives them
        // through G_em 1.25 x G_f 4.056, with the Driveline's road load (1700 kg, C_rr 0.010,
        // C_d 0.30, A 2.25 m2). The target: >= 80 % motoring efficiency.
        let d = crate::driveline::DrivelineParameters::default();
        let gear = 1.25 * d.g_f;
        let points = [
            (5.0, 1.04), (10.0, 1.04), (15.0, 0.0), (20.0, 0.69), (32.0, 0.0), (35.0, 0.0), (40.0, 0.52),
            (50.0, 0.0), (60.0, 0.5), (70.0, 0.0), (85.0, 0.43), (100.0, 0.0), (110.0, 0.28), (120.0, 0.0),
        ];
        let demand = |v_kmh: f64, a: f64| {
            let v = v_kmh / 3.6;
            let force = d.mass * a + d.mass * 9.81 * d.c_rr + 0.5 * d.rho_air * d.c_d * d.area * v * v;
            (v / d.r_wheel * gear, force * d.r_wheel / gear) // (EM speed, EM torque)
        };
        let u_batt = battery_min_voltage();
        let sized_p = ElectricMachineParameters::series_traction();
        let (mut e_mech, mut e_el) = (0.0, 0.0);
        for (v, a) in points {
            let (omega, torque) = demand(v, a);
            let eta = steady_efficiency(&sized_p, omega, torque, u_batt, sized_p.i_motor_max);
            let eta = eta.unwrap_or_else(|| panic!("{v} km/h, {a} m/s2: {torque:.1} N.m at {omega:.0} rad/s is out of range"));
            assert!(eta >= 0.80, "{v} km/h, {a} m/s2: {eta}");
            e_mech += torque * omega;
            e_el += torque * omega / eta;
            println!("{v:5.1} km/h {a:4.2} m/s2: {torque:6.1} N.m at {omega:5.1} rad/s, efficiency {eta:.3}");
        }
        println!("power-weighted: {:.3}", e_mech / e_el);
        assert!(e_mech / e_el > 0.90);
        // The same points with the physics stepped to steady state (S such that U = k_eff w + R i)
        for (v, a) in [(10.0, 1.04), (50.0, 0.0), (120.0, 0.0)] {
            let (omega, torque) = demand(v, a);
            let mut m = sized(sized_p.clone());
            let i = torque / k_eff_reference(&sized_p, omega);
            let s = (k_eff_reference(&sized_p, omega) * omega + sized_p.resistance * i) / u_batt;
            m.step(&MachineInputs { s, u_batt, omega, r_source: 0.0 }, 1.0);
            assert!((m.torque_at(omega) - torque).abs() < 1e-9 * torque.max(1.0));
            let eta = steady_efficiency(&sized_p, omega, torque, u_batt, sized_p.i_motor_max).unwrap();
            assert!((m.efficiency(omega) - eta).abs() < 1e-9);
        }
        // The thesis's Appendix A machine (with the series car's 160 A) fails the same test:
        // it cannot give the launch torque, and at 32 km/h it converts less than 80 %.
        let a = ElectricMachineParameters { i_motor_max: 160.0, ..ElectricMachineParameters::appendix_a() };
        let (omega, torque) = demand(10.0, 1.04);
        assert!(steady_efficiency(&a, omega, torque, u_batt, 160.0).is_none());
        let (omega, torque) = demand(32.0, 0.0);
        assert!(steady_efficiency(&a, omega, torque, u_batt, 160.0).unwrap() < 0.80);
    }

    #[test]
    fn generator_holds_the_genset_operating_points() {
        // The series genset on the 1.15 L engine's optimal line: about 12 kW at 1260 rpm up to
        // 25 kW at 2500 rpm. The generator takes the torque (negative current) at every point,
        // within its ratings, and the chopper can hold it at the lowest battery voltage.
        let p = ElectricMachineParameters::series_generator();
        let u_min = battery_min_voltage();
        let rpm = |n: f64| n * std::f64::consts::PI / 30.0;
        for (n, power) in [(1260.0, 12_000.0), (1800.0, 18_000.0), (2500.0, 25_000.0)] {
            let omega = rpm(n);
            let torque = power / omega;
            let (t_lo, _) = p.steady_state_torque_range(omega, u_min);
            assert!(-t_lo >= torque - 1e-9, "{n} rpm: {t_lo}");
            let k_eff = k_eff_reference(&p, omega);
            let i = torque / k_eff;
            let eta = (power - p.resistance * i * i) / power;
            let u_em = k_eff * omega - p.resistance * i;
            assert!(u_em > 0.0 && u_em < u_min);
            println!("generator at {n} rpm, {:.1} kW: {torque:.1} N.m, {i:.1} A, efficiency {eta:.3}", power / 1e3);
            assert!(eta > 0.8);
        }
    }

    /// The Thevenin source (`r_source`): over a step the machine sees the pack's voltage fall
    /// with its own battery current. Independent reference: RK4 of the circuit
    /// L di/dt = S (E − r S i) − R i − e with E = u_batt + r S i0 (the pack's EMF behind its
    /// resistance), written here.
    #[test]
    fn a_source_resistance_is_solved_with_the_current_exactly_and_stably() {
        let p = ElectricMachineParameters::parallel_em();
        let (s_duty, omega, r_b) = (0.62, 150.0, 1.14);
        let mut m = ElectricMachine::new(p.clone()).unwrap();
        m.current = 40.0;
        let u0 = 280.0;
        let u = MachineInputs { s: s_duty, u_batt: u0, omega, r_source: r_b };
        let e_src = u0 + r_b * s_duty * m.current;
        let emf = p.back_emf(omega);
        let f = |i: f64| (s_duty * (e_src - r_b * s_duty * i) - p.resistance * i - emf) / p.inductance;
        let (mut i, n) = (m.current, 20_000);
        let dt = 0.01 / n as f64;
        for _ in 0..n {
            let k1 = f(i);
            let k2 = f(i + 0.5 * dt * k1);
            let k3 = f(i + 0.5 * dt * k2);
            let k4 = f(i + dt * k3);
            i += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        let e0 = m.magnetic_energy();
        let rep = m.step(&u, 0.01);
        assert!((m.current - i).abs() < 1e-9, "{} vs RK4 {i}", m.current);
        // energy: what the terminals took = shaft + copper + magnetic
        let closure = rep.e_electric - rep.e_mechanical - rep.e_loss - (m.magnetic_energy() - e0);
        assert!(closure.abs() < 1e-9 * rep.e_electric.abs(), "{closure}");
        // Coupled with the pack at 10 ms communication steps (the pack's voltage set from the
        // machine's battery current at each point, as a master does): with r_source the
        // current settles on the circuit's steady state; as an ideal source it does not.
        let pack = |i: f64| 300.0 - r_b * s_duty * i;
        let i_ss = (s_duty * 300.0 - emf) / (p.resistance + r_b * s_duty * s_duty);
        for (r_source, settles) in [(r_b, true), (0.0, false)] {
            let mut m = ElectricMachine::new(p.clone()).unwrap();
            for _ in 0..100 {
                let u = MachineInputs { s: s_duty, u_batt: pack(m.current).max(0.0), omega, r_source };
                m.step(&u, 0.01);
            }
            let settled = (m.current - i_ss).abs() < 1e-6 * i_ss.abs();
            assert_eq!(settled, settles, "r_source {r_source}: {} vs {i_ss}", m.current);
        }
    }
}
