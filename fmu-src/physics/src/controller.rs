//! The vehicle controller of the thesis: the driver (section 2.3.1, eqs. 2.1–2.3), the CVT ratio
//! (2.3.7), the control strategies of chapter 3 (the conventional reference car 3.2, the parallel
//! excluding 3.3.1 and mixed 3.3.2 strategies, the series one-point strategy 3.4) and the
//! regulation of the drive-shaft oscillations (3.5.2, eq. 3.2), in plain Rust.
//!
//! It is a sampled controller: [`Controller::step`] advances its states over `[t, t + h]` with
//! the measurements held (zero-order hold) and computes the commands at `t + h` from the states,
//! the held measurements and the demanded speed at `t + h`. No command depends directly on a
//! measurement set within the same communication point, which keeps the co-simulation free of
//! algebraic loops. Every integrator is integrated exactly over the step (the measurements are
//! constant and the drive cycle is piecewise linear), so the result does not depend on how a
//! time span is cut into steps as long as the measurements are the same.
//!
//! Sign conventions are those of the other FMUs: `S_em` is the chopper duty of the
//! ElectricMachine (`U_em = S_em · u_batt`, eq. 2.16), so a machine at speed draws no current at
//! `S_em = k_em ω_em / u_batt` (its back-EMF), motors above and generates below; the battery
//! current is `S_em · i_em` (ideal chopper), so `S_em = 0` draws no battery current at all.
//! `G_ice` is the Driveline's CVT ratio, `ω_ice = G_ice G_f ω_final`.

use crate::cycle::DriveCycle;
use crate::engine::{EngineParameters, OperatingLine, rpm, steady_state_for_torque};
use serde::{Deserialize, Serialize};

/// Below this speed with a zero demand the vehicle counts as standing still (`mode` 0) [m/s].
pub const STANDSTILL_SPEED: f64 = 0.1;

/// The series genset's accelerator is cut above this multiple of its set speed.
pub const OVERSPEED: f64 = 1.2;

/// km/h to m/s.
pub fn kmh(v: f64) -> f64 {
    v / 3.6
}

/// The control strategy (thesis chapter 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Strategy {
    /// The 2.3 L reference car with a step gearbox (3.2).
    Conventional,
    /// Parallel: EM alone below a speed limit, ICE above (3.3.1).
    Excluding,
    /// Parallel: excluding at low speed, EM assist at accelerations (3.3.2).
    Mixed,
    /// Series one-point strategy (3.4).
    Series,
    /// Parallel, online: the P_ice / P_em split of an ECMS with SOC feedback (issue 5), from a
    /// [`PowerSplitPolicy`] plugged in by the caller.
    Ecms,
    /// Parallel, online: receding-horizon MPC over the known cycle ahead (issue 5), from a
    /// [`PowerSplitPolicy`] plugged in by the caller.
    Mpc,
    /// Parallel, open loop: a precomputed P_ice / P_em split replayed against time (the
    /// validation of thesis 4.4.4: the optimizer's split applied to the dynamic vehicle), from
    /// a [`PowerSplitPolicy`] plugged in by the caller.
    Replay,
}

impl Strategy {
    pub const NAMES: [&'static str; 7] = ["conventional", "excluding", "mixed", "series", "ecms", "mpc", "replay"];

    pub fn from_name(name: &str) -> Result<Self, String> {
        match name.trim().to_ascii_lowercase().as_str() {
            "conventional" => Ok(Strategy::Conventional),
            "excluding" => Ok(Strategy::Excluding),
            "mixed" => Ok(Strategy::Mixed),
            "series" => Ok(Strategy::Series),
            "ecms" => Ok(Strategy::Ecms),
            "mpc" => Ok(Strategy::Mpc),
            "replay" => Ok(Strategy::Replay),
            _ => Err(format!("strategy '{name}' is unknown; the known strategies are {}", Strategy::NAMES.join(", "))),
        }
    }

    pub fn is_parallel(self) -> bool {
        matches!(self, Strategy::Excluding | Strategy::Mixed | Strategy::Ecms | Strategy::Mpc | Strategy::Replay)
    }

    /// Does the strategy take its power split from a [`PowerSplitPolicy`]?
    pub fn uses_policy(self) -> bool {
        matches!(self, Strategy::Ecms | Strategy::Mpc | Strategy::Replay)
    }
}

/// The power split of an online policy at one instant [W] (eq. 4.1: P_demand = P_ice + P_em
/// + P_brake).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PolicySplit {
    /// The demanded propulsion power the split was made for (the policy's own estimate).
    pub p_demand: f64,
    pub p_ice: f64,
    pub p_em: f64,
    /// Wall-clock time of the computation [s] (0 if not measured).
    pub solve_seconds: f64,
}

/// An online power-split policy (ECMS, MPC, ...): from the time and the measured SOC, the
/// split of the demanded propulsion power between the ICE and the EM. The policy knows the
/// demand itself (e.g. the quasi-static P_prop of the drive cycle, eq. 4.2), so that a
/// predictive one can look ahead. Implemented outside hev-physics (hev-optimize::online), so
/// that this crate does not depend on an optimizer. It must be a pure function of its inputs
/// (no hidden state): the Controller's state then serializes without it.
pub trait PowerSplitPolicy: std::fmt::Debug + Send + Sync {
    fn split(&self, t: f64, soc: f64) -> Result<PolicySplit, String>;
}


/// What propels the vehicle (the `mode` output).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Standing still, nothing propels (0).
    Standstill = 0,
    /// The EM alone (1).
    Em = 1,
    /// The ICE alone (2).
    Ice = 2,
    /// Both engines (3): EM assist, or the overlap of a switch.
    Both = 3,
    /// The driver brakes (4): regenerative braking and/or the friction brake.
    Braking = 4,
}

/// The parameters (SI units; defaults and their sources in the Controller FMU's model
/// description and documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerParameters {
    /// Driver PI (eqs. 2.1–2.3): proportional gain [s/m] and integral gain [1/m].
    pub k_p: f64,
    pub k_i: f64,
    /// α of eq. 2.3 [s/m]: the EM duty that balances its back-EMF at a speed.
    pub alpha: f64,
    /// Below it the EM propels alone (excluding, mixed) [m/s].
    pub v_em_limit: f64,
    /// Above it the EM clutch opens [m/s].
    pub v_em_disengage: f64,
    /// Hysteresis of the speed thresholds (switch back below threshold − this) [m/s].
    pub v_hysteresis: f64,
    /// Below this SOC the EM does not propel (parallel strategies).
    pub soc_min_drive: f64,
    /// Series genset on below / off above.
    pub soc_on: f64,
    pub soc_off: f64,
    /// Battery current at which the EM has full authority; below it the motoring (discharge)
    /// and regenerating (charge) parts of S_em scale with the available current [A].
    pub i_batt_ref: f64,
    /// Largest part of a negative driver PI output taken by the EM (regenerative braking).
    pub s_regen_max: f64,
    /// Mixed strategy: the EM assists with the driver PI output above this.
    pub s_assist: f64,
    /// Parallel strategies, ICE propelling: the EM charges with this duty below its neutral
    /// one, fully when the SOC is 0.05 or more below `soc_target`, fading to 0 at it.
    pub s_charge: f64,
    pub soc_target: f64,
    /// CVT limits (Driveline's G_ice) and the time constant of the power request filter [s].
    pub g_ice_min: f64,
    pub g_ice_max: f64,
    pub tau_cvt: f64,
    /// Final drive ratio (the Driveline's G_f).
    pub g_f: f64,
    /// Engine displacement [m³] for the optimal operating line (the Engine's V_d).
    pub v_d: f64,
    /// Idle speed [rad/s] and the conventional car's launch speed [rad/s].
    pub omega_idle: f64,
    pub omega_launch: f64,
    /// Conventional: the clutch closes on the revved engine once the demand reaches this speed
    /// (the speed the slip-free coupling throws the car to) [m/s].
    pub v_launch: f64,
    /// Idle / launch speed PI on ω_ice: [1/(rad/s)] and [1/rad].
    pub k_p_idle: f64,
    pub k_i_idle: f64,
    /// Conventional: upshift speeds 1→2, 2→3, 3→4, 4→5 [m/s]; downshift at these − v_downshift.
    pub v_shift: [f64; 4],
    pub v_downshift: f64,
    /// Series operating point: the genset power [W], on the optimal operating line, or at the
    /// speed `omega_series` [rad/s] if that is positive (0 = on the line).
    pub p_series: f64,
    pub omega_series: f64,
    /// Generator: neutral duty per genset speed [s/rad] (k_em / u_batt) and the speed PI.
    pub alpha_gen: f64,
    /// Series strategy: the traction EM's torque constant [N·m/A] and resistance [Ω], for the
    /// DC-bus current limit of S_em ([`em_duty_for_battery_current`]).
    pub k_em: f64,
    pub r_em: f64,
    /// Series strategy: the generator's torque constant [N·m/A] and resistance [Ω], and the
    /// battery current the genset's start (the generator motoring it below
    /// `CRANK_SPEED_FRACTION` of its set speed) may draw [A], reserved from the EM's share.
    pub k_gen: f64,
    pub r_gen: f64,
    pub i_crank: f64,
    pub k_p_gen: f64,
    pub k_i_gen: f64,
    /// Shaft oscillation regulation (eq. 3.2): PID on ω_final − ω_wheel, filtered derivative.
    pub shaft_damping: bool,
    pub k_p_shaft: f64,
    pub k_i_shaft: f64,
    pub k_d_shaft: f64,
    pub tau_d_shaft: f64,
    /// Overlap of the control signals at an engine switch, over `overlap_time` [s].
    pub signal_overlap: bool,
    pub overlap_time: f64,
    /// Zero-torque switch: ramp the outgoing engine to zero over `zero_torque_time` [s], switch,
    /// ramp the incoming one up over the same time.
    pub zero_torque_switch: bool,
    pub zero_torque_time: f64,
    /// Online strategies (ecms, mpc): the policy is evaluated every `split_period` [s] and its
    /// split held in between.
    pub split_period: f64,
    /// ECMS equivalence factor at SOC_target and its SOC feedback gain [1/unit SOC] (defaults:
    /// calibrated in the co-simulation, see modelDescription/Controller.xml).
    pub ecms_s0: f64,
    pub ecms_k_p: f64,
    /// MPC prediction horizon [s].
    pub mpc_horizon: f64,
}

/// The EM duty that balances the back-EMF per vehicle speed: k_em G_em G_f / (r_wheel u_batt)
/// with the ElectricMachine's k_em = 0.44 N·m/A, the Driveline's G_em = 2.0, G_f = 4.056,
/// r_wheel = 0.3 m and the Battery's 38 NiMH modules at SOC 0.5 (38 × 7.691 V = 292.3 V).
pub const ALPHA_DEFAULT: f64 = 0.0407;

impl Default for ControllerParameters {
    fn default() -> Self {
        ControllerParameters {
            k_p: 0.5,
            k_i: 0.05,
            alpha: ALPHA_DEFAULT,
            v_em_limit: kmh(30.0),
            v_em_disengage: kmh(70.0),
            v_hysteresis: kmh(2.0),
            soc_min_drive: 0.3,
            soc_on: 0.4,
            soc_off: 0.8,
            i_batt_ref: 20.0,
            s_regen_max: 0.12,
            s_assist: 0.6,
            s_charge: 0.12,
            soc_target: 0.6,
            g_ice_min: 0.56,
            g_ice_max: 3.5,
            tau_cvt: 1.0,
            g_f: 4.056,
            v_d: 1.15e-3,
            omega_idle: rpm(800.0),
            omega_launch: rpm(5500.0),
            v_launch: kmh(5.0),
            k_p_idle: 0.002,
            k_i_idle: 0.005,
            v_shift: [kmh(15.0), kmh(35.0), kmh(50.0), kmh(70.0)],
            v_downshift: kmh(5.0),
            p_series: 8_000.0,
            omega_series: rpm(4000.0),
            alpha_gen: 0.44 / 292.3,
            k_em: 0.44,
            r_em: 0.705,
            k_gen: 0.44,
            r_gen: 0.705,
            i_crank: 20.0,
            k_p_gen: 0.005,
            k_i_gen: 0.02,
            shaft_damping: false,
            k_p_shaft: 0.0,
            k_i_shaft: 0.0,
            k_d_shaft: 0.001,
            tau_d_shaft: 0.01,
            signal_overlap: false,
            overlap_time: 1.0,
            zero_torque_switch: false,
            zero_torque_time: 0.5,
            split_period: 1.0,
            ecms_s0: 0.931,
            ecms_k_p: 20.0,
            mpc_horizon: 60.0,
        }
    }
}

impl ControllerParameters {
    pub fn check(&self) -> Result<(), String> {
        let reals = [
            ("K_p", self.k_p),
            ("K_i", self.k_i),
            ("alpha", self.alpha),
            ("v_em_limit", self.v_em_limit),
            ("v_em_disengage", self.v_em_disengage),
            ("v_hysteresis", self.v_hysteresis),
            ("I_batt_ref", self.i_batt_ref),
            ("S_regen_max", self.s_regen_max),
            ("S_assist", self.s_assist),
            ("S_charge", self.s_charge),
            ("SOC_target", self.soc_target),
            ("tau_cvt", self.tau_cvt),
            ("omega_idle", self.omega_idle),
            ("omega_launch", self.omega_launch),
            ("v_launch", self.v_launch),
            ("K_p_idle", self.k_p_idle),
            ("K_i_idle", self.k_i_idle),
            ("v_downshift", self.v_downshift),
            ("P_series", self.p_series),
            ("omega_series", self.omega_series),
            ("alpha_gen", self.alpha_gen),
            ("k_em", self.k_em),
            ("R_em", self.r_em),
            ("k_gen", self.k_gen),
            ("R_gen", self.r_gen),
            ("I_crank", self.i_crank),
            ("K_p_gen", self.k_p_gen),
            ("K_i_gen", self.k_i_gen),
            ("K_p_shaft", self.k_p_shaft),
            ("K_i_shaft", self.k_i_shaft),
            ("K_d_shaft", self.k_d_shaft),
            ("overlap_time", self.overlap_time),
            ("zero_torque_time", self.zero_torque_time),
            ("ecms_s0", self.ecms_s0),
            ("ecms_k_p", self.ecms_k_p),
        ];
        if let Some((name, x)) = reals.iter().find(|(_, x)| !(x.is_finite() && *x >= 0.0)) {
            return Err(format!("{name} = {x} must be a finite, non-negative number"));
        }
        if !(self.tau_cvt > 0.0 && self.tau_d_shaft > 0.0 && self.i_batt_ref > 0.0 && self.r_em > 0.0 && self.r_gen > 0.0) {
            return Err("tau_cvt, tau_d_shaft, I_batt_ref, R_em and R_gen must be positive".into());
        }
        if !(self.split_period.is_finite() && self.split_period > 0.0) {
            return Err(format!("split_period = {} s must be positive", self.split_period));
        }
        if !(self.mpc_horizon.is_finite() && self.mpc_horizon >= 1.0) {
            return Err(format!("mpc_horizon = {} s must be at least 1 s", self.mpc_horizon));
        }
        if !(0.0..=1.0).contains(&self.soc_min_drive) {
            return Err(format!("SOC_min_drive = {} must lie in [0, 1]", self.soc_min_drive));
        }
        if !(0.0 <= self.soc_on && self.soc_on < self.soc_off && self.soc_off <= 1.0) {
            return Err(format!("SOC_on = {} must be below SOC_off = {} (both in [0, 1])", self.soc_on, self.soc_off));
        }
        if self.v_em_limit > self.v_em_disengage {
            return Err(format!(
                "v_em_limit = {} m/s must not exceed v_em_disengage = {} m/s",
                self.v_em_limit, self.v_em_disengage
            ));
        }
        if !(self.g_ice_min > 0.0 && self.g_ice_min <= self.g_ice_max && self.g_ice_max.is_finite()) {
            return Err(format!("the CVT limits G_ice_min = {} and G_ice_max = {} must satisfy 0 < min <= max", self.g_ice_min, self.g_ice_max));
        }
        if !(self.g_f.is_finite() && self.g_f > 0.0) {
            return Err(format!("G_f = {} must be positive", self.g_f));
        }
        if !(self.v_d.is_finite() && self.v_d > 0.0) {
            return Err(format!("V_d = {} m3 must be positive", self.v_d));
        }
        if self.v_shift.windows(2).any(|w| w[1] <= w[0]) || self.v_shift[0] <= self.v_downshift {
            return Err(format!(
                "the upshift speeds v_shift_12..v_shift_45 = {:?} m/s must increase and exceed v_downshift = {} m/s",
                self.v_shift, self.v_downshift
            ));
        }
        if self.omega_launch < self.omega_idle {
            return Err(format!("omega_launch = {} rad/s must not be below omega_idle = {} rad/s", self.omega_launch, self.omega_idle));
        }
        Ok(())
    }
}

/// The measurements, held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Measurements {
    pub v_vehicle: f64,
    pub soc: f64,
    pub omega_ice: f64,
    pub omega_em: f64,
    pub omega_gen: f64,
    pub omega_wheel: f64,
    pub omega_final: f64,
    pub i_discharge_available: f64,
    pub i_charge_available: f64,
    pub p_ice: f64,
    /// Battery terminal voltage [V] (series DC-bus limit; <= 1 V: not connected).
    pub u_batt: f64,
    /// Battery current of the series generator [A], positive when drawing from the battery.
    pub i_gen: f64,
}

/// The commands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Commands {
    pub v_demand: f64,
    pub s_ice: f64,
    pub engine_on: bool,
    pub s_em: f64,
    pub s_gen: f64,
    pub s_brake: f64,
    pub clutch_ice: bool,
    pub clutch_em: bool,
    pub g_ice: f64,
    pub gear: i32,
    pub mode: Mode,
    /// The driver PI output PI(v_demand, v_actual) of eqs. 2.1–2.3, in [−1, 1].
    pub driver_signal: f64,
    /// The filtered engine power the CVT ratio is chosen for [W].
    pub p_ice_request: f64,
    /// The ICE speed the CVT aims at [rad/s] (optimal operating line).
    pub omega_ice_request: f64,
    pub genset_on: bool,
    /// The eq. 3.2 correction added to the engines' signals.
    pub shaft_correction: f64,
}

impl Default for Commands {
    fn default() -> Self {
        Commands {
            v_demand: 0.0,
            s_ice: 0.0,
            engine_on: false,
            s_em: 0.0,
            s_gen: 0.0,
            s_brake: 0.0,
            clutch_ice: false,
            clutch_em: true,
            g_ice: 1.0,
            gear: 1,
            mode: Mode::Standstill,
            driver_signal: 0.0,
            p_ice_request: 0.0,
            omega_ice_request: 0.0,
            genset_on: false,
            shaft_correction: 0.0,
        }
    }
}

/// Below this terminal voltage [V] the series strategy treats `u_batt` as not connected.
pub const U_BATT_CONNECTED: f64 = 1.0;

/// Margin [A] the series DC-bus limit keeps from the battery's current limits: the limit uses
/// the measurements of the previous communication point and the EM's steady-state current.
pub const SERIES_CURRENT_MARGIN: f64 = 3.0;

/// Below this fraction of its set speed the series genset is starting (cranked by the
/// generator from the battery, within `i_crank`).
pub const CRANK_SPEED_FRACTION: f64 = 0.9;

/// Series strategy: the battery's share of the EM's current fades linearly to 0 over this SOC
/// span above `soc_min_drive` (below it the EM draws only what the genset delivers, so the SOC
/// does not run into the BMS's lower limit).
pub const SERIES_SOC_FADE: f64 = 0.05;

/// The EM duty at which the EM's steady-state battery current equals `i_batt` [A] (positive:
/// discharge), for a machine with back-EMF `e = k ω` [V], resistance `r` [Ω] on the terminal
/// voltage `u` [V]. With the ElectricMachine's ideal chopper (eq. 2.16) and the steady current
/// i = (S u − e)/r, the battery current is S i = S (S u − e)/r: the duty solves
/// u S² − e S − r i_batt = 0. For a discharge the larger root; for a charge (i_batt < 0) the
/// larger root too (the duty closest to the neutral e/u), or 0 when no duty in [0, e/u] charges
/// with more than |i_batt| (the largest charge current, at S = e/(2u), is e²/(4 u r)).
pub fn em_duty_for_battery_current(e: f64, r: f64, u: f64, i_batt: f64) -> f64 {
    let d = e * e + 4.0 * u * r * i_batt;
    if d <= 0.0 { 0.0 } else { ((e + d.sqrt()) / (2.0 * u)).max(0.0) }
}

/// A PI regulator whose integral state is integrated exactly over a step, with anti-windup by
/// conditional integration: the integral does not grow in the direction in which the output
/// is already saturated beyond its limits [lo, hi].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pi {
    pub k_p: f64,
    pub k_i: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Pi {
    /// Advances the integral `state` by `k_i ∫e dt` (`error_integral`) and returns the output
    /// `k_p e1 + state` at the end of the step (`e1` the error there), clamped to [lo, hi].
    pub fn step(&self, state: &mut f64, error_integral: f64, e1: f64) -> f64 {
        let mut x = *state + self.k_i * error_integral;
        let p = self.k_p * e1;
        if error_integral > 0.0 && p + x > self.hi {
            x = x.min(state.max(self.hi - p));
        } else if error_integral < 0.0 && p + x < self.lo {
            x = x.max(state.min(self.lo - p));
        }
        *state = x;
        (p + x).clamp(self.lo, self.hi)
    }

    pub fn output(&self, state: f64, e: f64) -> f64 {
        (self.k_p * e + state).clamp(self.lo, self.hi)
    }
}

/// The demand of the drive cycle with the exact integral of its piecewise-linear trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demand {
    pub cycle: DriveCycle,
    times: Vec<f64>,
}

impl Demand {
    pub fn new(cycle: DriveCycle) -> Self {
        let times = cycle.points().map(|(t, _)| t).collect();
        Demand { cycle, times }
    }

    pub fn speed(&self, t: f64) -> f64 {
        self.cycle.speed(t)
    }

    /// ∫ v_demand dt over [a, b] (exact: trapezoids between the cycle's breakpoints).
    pub fn integral(&self, a: f64, b: f64) -> f64 {
        if b <= a {
            return 0.0;
        }
        let lo = self.times.partition_point(|&x| x <= a);
        let hi = self.times.partition_point(|&x| x < b);
        let mut sum = 0.0;
        let mut t0 = a;
        let mut v0 = self.speed(a);
        for &t in &self.times[lo..hi] {
            let v = self.speed(t);
            sum += 0.5 * (v0 + v) * (t - t0);
            t0 = t;
            v0 = v;
        }
        sum + 0.5 * (v0 + self.speed(b)) * (b - t0)
    }
}

/// Which engine propels a parallel car (the strategy's decision), and a switch in progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Source {
    Em,
    Ice,
}

/// The conventional car's clutch state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Launch {
    /// Clutch open, idle-speed PI.
    Idle,
    /// Clutch open, the engine revved to `omega_launch` before the clutch closes.
    Revving,
    /// Clutch closed.
    Driving,
}

/// The controller's states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    pub driver_integral: f64,
    pub source: Source,
    /// The source before the switch in progress and the time since it began [s].
    pub switching_from: Option<(Source, f64)>,
    pub genset_on: bool,
    pub gen_integral: f64,
    pub idle_integral: f64,
    pub launch: Launch,
    pub gear: i32,
    pub p_request: f64,
    pub shaft_integral: f64,
    pub shaft_filter: f64,
    /// Online strategies: the held split and the time of the next evaluation [s].
    #[serde(default)]
    pub split: PolicySplit,
    #[serde(default)]
    pub next_split: f64,
}

/// The controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    pub p: ControllerParameters,
    pub strategy: Strategy,
    pub demand: Demand,
    /// The optimal operating line of the engine (hybrids only).
    pub line: Option<OperatingLine>,
    /// The series operating point: genset speed [rad/s], accelerator signal, torque [N·m].
    pub series_point: (f64, f64, f64),
    pub x: ControllerState,
    pub out: Commands,
}

/// The series operating point of a displacement: the optimal line's speed, accelerator signal and
/// torque at the power `p_series`.
pub fn series_point(line: &OperatingLine, p_series: f64) -> (f64, f64, f64) {
    (line.omega.eval(p_series), line.s_ice.eval(p_series), line.torque.eval(p_series))
}

/// The CVT ratio for an ICE speed request at a wheel speed (2.3.7, G_ice = ω_ice,req /
/// ω_prop,req with the Driveline's ω_ice = G_ice G_f ω_final), within the CVT limits.
pub fn cvt_ratio(omega_ice_req: f64, omega_wheel: f64, g_f: f64, g_min: f64, g_max: f64) -> f64 {
    let prop = g_f * omega_wheel.max(0.0);
    if prop <= 0.0 { g_max } else { (omega_ice_req / prop).clamp(g_min, g_max) }
}

/// The gear after a step of the shift schedule (upshift above `v_shift[g-1]`, downshift below
/// `v_shift[g-2] − v_downshift`), one gear at a time.
pub fn scheduled_gear(gear: i32, v: f64, v_shift: &[f64; 4], v_downshift: f64) -> i32 {
    let g = gear.clamp(1, 5);
    let idx = |g: i32| usize::try_from(g).unwrap_or(0);
    if g < 5 && v > v_shift[idx(g - 1)] {
        g + 1
    } else if g > 1 && v < v_shift[idx(g - 2)] - v_downshift {
        g - 1
    } else {
        g
    }
}

impl Controller {
    pub fn new(p: ControllerParameters, strategy: Strategy, cycle: DriveCycle) -> Result<Self, String> {
        p.check()?;
        let (line, series) = if strategy == Strategy::Conventional {
            (None, (0.0, 0.0, 0.0))
        } else {
            let ep = EngineParameters::with_displacement(p.v_d);
            let line = OperatingLine::default_for(&ep)?;
            if strategy == Strategy::Series && !(p.p_series > 0.0 && p.p_series <= line.max_power()) {
                return Err(format!(
                    "P_series = {} W must lie in (0, {:.0}] W, the power range of the optimal operating line of a {} L engine",
                    p.p_series,
                    line.max_power(),
                    p.v_d * 1e3
                ));
            }
            let sp = if p.omega_series > 0.0 {
                let op = steady_state_for_torque(&ep, p.omega_series, p.p_series / p.omega_series, 1.0).ok_or_else(|| {
                    format!(
                        "the engine ({} L) cannot deliver P_series = {} W at omega_series = {} rad/s",
                        p.v_d * 1e3,
                        p.p_series,
                        p.omega_series
                    )
                })?;
                (op.omega, op.s_ice, op.torque)
            } else {
                series_point(&line, p.p_series)
            };
            (Some(line), sp)
        };
        let x = ControllerState {
            driver_integral: 0.0,
            source: Source::Em,
            switching_from: None,
            genset_on: false,
            gen_integral: 0.0,
            idle_integral: 0.0,
            launch: Launch::Idle,
            gear: 1,
            p_request: 0.0,
            shaft_integral: 0.0,
            shaft_filter: 0.0,
            split: PolicySplit::default(),
            next_split: 0.0,
        };
        Ok(Controller { p, strategy, demand: Demand::new(cycle), line, series_point: series, x, out: Commands::default() })
    }

    fn driver_pi(&self) -> Pi {
        Pi { k_p: self.p.k_p, k_i: self.p.k_i, lo: -1.0, hi: 1.0 }
    }

    /// Sets the states for a start at `t0` and computes the commands there.
    pub fn initialize(&mut self, t0: f64, m: &Measurements) {
        let v = m.v_vehicle.max(0.0);
        self.x.driver_integral = 0.0;
        self.x.source = if self.wants_em(v, Source::Em, m) { Source::Em } else { Source::Ice };
        self.x.switching_from = None;
        self.x.genset_on = self.strategy == Strategy::Series && m.soc < self.p.soc_on;
        self.x.gen_integral = 0.0;
        self.x.idle_integral = 0.0;
        self.x.launch = if v > 0.5 { Launch::Driving } else { Launch::Idle };
        self.x.gear = (1..=5).fold(1, |g, _| scheduled_gear(g, v, &self.p.v_shift, self.p.v_downshift));
        self.x.p_request = m.p_ice.max(0.0);
        self.x.shaft_integral = 0.0;
        self.x.shaft_filter = m.omega_final - m.omega_wheel;
        self.x.split = PolicySplit::default();
        self.x.next_split = t0;
        let e = self.demand.speed(t0) - m.v_vehicle;
        let u = self.driver_pi().output(self.x.driver_integral, e);
        self.out = self.commands(t0, u, m);
    }

    /// May the EM propel (parallel strategies)?
    fn em_available(&self, m: &Measurements) -> bool {
        m.soc >= self.p.soc_min_drive && m.i_discharge_available > 0.0
    }

    /// The parallel strategies' choice of engine at speed `v`, given the present one (hysteresis).
    fn wants_em(&self, v: f64, current: Source, m: &Measurements) -> bool {
        if self.strategy.uses_policy() {
            // The policy's split decides: the ICE runs when it is given power (a policy that
            // is absent leaves the split at zero: EM only, the ICE when the battery cannot).
            // The quasi-static split knows no clutch: at low speed the CVT cannot bring the
            // ICE up to its operating-line speed for the planned power, so the EM launches.
            let omega_req = self.line.as_ref().map_or(self.p.omega_idle, |l| l.omega.eval(self.x.split.p_ice)).max(self.p.omega_idle);
            let reach = self.p.g_ice_max * self.p.g_f * m.omega_wheel.max(0.0) * if current == Source::Ice { 1.1 } else { 1.0 };
            return (self.x.split.p_ice <= 0.0 || reach < omega_req) && self.em_available(m);
        }
        let limit = if current == Source::Em { self.p.v_em_limit } else { self.p.v_em_limit - self.p.v_hysteresis };
        v < limit && self.em_available(m)
    }

    /// Advances the states over [t, t + h] with the measurements `m` held and computes the
    /// commands at t + h.
    pub fn step(&mut self, t: f64, h: f64, m: &Measurements) -> &Commands {
        self.advance(t, h, m)
    }

    /// [`Controller::step`] with an online power-split policy (strategies ecms and mpc): the
    /// policy is evaluated at t from the measured SOC when its period is due (before any
    /// state changes: on `Err` the controller is unchanged), and its split held.
    pub fn step_with_policy(&mut self, t: f64, h: f64, m: &Measurements, policy: &dyn PowerSplitPolicy) -> Result<&Commands, String> {
        if self.strategy.uses_policy() && t >= self.x.next_split - 1e-9 {
            let s = policy.split(t, m.soc)?;
            if !(s.p_ice.is_finite() && s.p_em.is_finite() && s.p_demand.is_finite()) {
                return Err(format!("the power-split policy returned a non-finite split at t = {t} s"));
            }
            self.x.split = s;
            // next evaluation on the grid of split_period
            let period = self.p.split_period;
            self.x.next_split = ((t + 1e-9) / period).floor() * period + period;
        }
        Ok(self.advance(t, h, m))
    }

    fn advance(&mut self, t: f64, h: f64, m: &Measurements) -> &Commands {
        let t1 = t + h;
        let v = m.v_vehicle;
        // Driver PI, eqs. 2.1–2.3: e = v_demand − v_actual, ∫e exact over the step.
        let e_int = self.demand.integral(t, t1) - v * h;
        let e1 = self.demand.speed(t1) - v;
        let u = self.driver_pi().step(&mut self.x.driver_integral, e_int, e1);
        // Power request of the CVT: first-order filter, exact over the step, of the larger of
        // the measured ICE power and the accelerator's share of the line's maximum power (so
        // that a saturated accelerator moves the engine up its line towards more power).
        let a = 1.0 - (-h / self.p.tau_cvt).exp();
        let p_max = self.line.as_ref().map_or(0.0, OperatingLine::max_power);
        let mut target = m.p_ice.max(0.0).max(self.out.s_ice * p_max);
        if self.strategy.uses_policy() && self.x.split.p_ice > 0.0 {
            // the planned ICE power plus what it charges (P_em < 0) sets the operating point
            target = target.max(self.x.split.p_ice);
        }
        self.x.p_request += (target - self.x.p_request) * a;
        // Shaft PID states (eq. 3.2): ∫Δω and the filtered Δω for the derivative.
        let dw = m.omega_final - m.omega_wheel;
        self.x.shaft_integral += dw * h;
        self.x.shaft_filter += (dw - self.x.shaft_filter) * (1.0 - (-h / self.p.tau_d_shaft).exp());
        match self.strategy {
            Strategy::Excluding | Strategy::Mixed | Strategy::Ecms | Strategy::Mpc | Strategy::Replay => self.advance_parallel(h, v.max(0.0), m),
            Strategy::Series => self.advance_series(h, m),
            Strategy::Conventional => self.advance_conventional(h, t1, u, m),
        }
        self.out = self.commands(t1, u, m);
        &self.out
    }

    fn switch_duration(&self) -> f64 {
        if self.p.zero_torque_switch {
            2.0 * self.p.zero_torque_time
        } else if self.p.signal_overlap {
            self.p.overlap_time
        } else {
            0.0
        }
    }

    fn advance_parallel(&mut self, h: f64, v: f64, m: &Measurements) {
        if let Some((from, elapsed)) = self.x.switching_from {
            let elapsed = elapsed + h;
            self.x.switching_from = if elapsed >= self.switch_duration() { None } else { Some((from, elapsed)) };
        }
        if self.x.switching_from.is_none() {
            let want = if self.wants_em(v, self.x.source, m) { Source::Em } else { Source::Ice };
            if want != self.x.source {
                let from = self.x.source;
                self.x.source = want;
                if self.switch_duration() > 0.0 {
                    self.x.switching_from = Some((from, 0.0));
                }
            }
        }
    }

    fn advance_series(&mut self, h: f64, m: &Measurements) {
        // One-point strategy hysteresis (3.4): on below SOC_on, off above SOC_off.
        if !self.x.genset_on && m.soc < self.p.soc_on {
            self.x.genset_on = true;
        } else if self.x.genset_on && m.soc > self.p.soc_off {
            self.x.genset_on = false;
        }
        if self.x.genset_on {
            let e = self.series_point.0 - m.omega_gen;
            let pi = self.gen_pi();
            pi.step(&mut self.x.gen_integral, e * h, e);
        } else {
            self.x.gen_integral = 0.0;
        }
    }

    fn gen_pi(&self) -> Pi {
        Pi { k_p: self.p.k_p_gen, k_i: self.p.k_i_gen, lo: -1.0, hi: 1.0 }
    }

    fn idle_pi(&self) -> Pi {
        Pi { k_p: self.p.k_p_idle, k_i: self.p.k_i_idle, lo: 0.0, hi: 1.0 }
    }

    fn advance_conventional(&mut self, h: f64, t1: f64, u: f64, m: &Measurements) {
        self.x.gear = scheduled_gear(self.x.gear, m.v_vehicle.max(0.0), &self.p.v_shift, self.p.v_downshift);
        let v_d = self.demand.speed(t1);
        let stall = rpm(500.0) * 1.1;
        self.x.launch = match self.x.launch {
            Launch::Idle if v_d > 0.0 && u > 0.0 => Launch::Revving,
            Launch::Revving if m.omega_ice >= self.p.omega_launch && v_d >= self.p.v_launch => Launch::Driving,
            Launch::Revving if v_d <= 0.0 => Launch::Idle,
            // Stopping: first gear below idle with the demand below the launch speed.
            Launch::Driving if self.x.gear == 1 && m.omega_ice < self.p.omega_idle && v_d < self.p.v_launch && u <= 0.0 => {
                Launch::Idle
            }
            Launch::Driving if m.omega_ice < stall && u > 0.0 && v_d > 0.0 => Launch::Revving,
            Launch::Driving if m.omega_ice < stall => Launch::Idle,
            s => s,
        };
        match self.x.launch {
            Launch::Idle | Launch::Revving => {
                let target = if self.x.launch == Launch::Idle { self.p.omega_idle } else { self.p.omega_launch };
                let e = target - m.omega_ice;
                let pi = self.idle_pi();
                pi.step(&mut self.x.idle_integral, e * h, e);
                if self.x.launch == Launch::Revving {
                    self.x.gear = 1;
                }
            }
            Launch::Driving => self.x.idle_integral = 0.0,
        }
    }

    /// The eq. 3.2 correction: −PID(ω_final − ω_wheel), added to the coupled engines' signals.
    fn shaft_correction(&self, m: &Measurements) -> f64 {
        if !self.p.shaft_damping {
            return 0.0;
        }
        let dw = m.omega_final - m.omega_wheel;
        let d = (dw - self.x.shaft_filter) / self.p.tau_d_shaft;
        -(self.p.k_p_shaft * dw + self.p.k_i_shaft * self.x.shaft_integral + self.p.k_d_shaft * d)
    }

    /// The series DC-bus limits of S_em: the duties at which the EM's battery current reaches
    /// the discharge it may draw (i_discharge_available − i_gen − margin) and the charge it may
    /// give (i_charge_available + i_gen − margin), from the held measurements. `None` when
    /// `u_batt` is not connected.
    fn series_em_duty_limits(&self, m: &Measurements) -> (Option<f64>, Option<f64>) {
        if m.u_batt.is_nan() || m.u_batt <= U_BATT_CONNECTED {
            return (None, None);
        }
        let e = self.p.k_em * m.omega_em.max(0.0);
        let i_batt_share = self.series_battery_share(m);
        let i_gen = if self.series_cranking(m) { m.i_gen.max(self.p.i_crank) } else { m.i_gen };
        let i_dis = (i_batt_share - i_gen - SERIES_CURRENT_MARGIN).max(0.0);
        let i_chg = (m.i_charge_available + m.i_gen - SERIES_CURRENT_MARGIN).max(0.0);
        let hi = if i_batt_share > 0.0 || i_gen < 0.0 {
            em_duty_for_battery_current(e, self.p.r_em, m.u_batt, i_dis)
        } else {
            0.0
        };
        let lo = em_duty_for_battery_current(e, self.p.r_em, m.u_batt, -i_chg);
        (Some(lo), Some(hi))
    }

    /// Series: the discharge current the EM may take from the battery itself [A]:
    /// i_discharge_available, fading to 0 over `SERIES_SOC_FADE` above `soc_min_drive`.
    fn series_battery_share(&self, m: &Measurements) -> f64 {
        m.i_discharge_available.max(0.0) * ((m.soc - self.p.soc_min_drive) / SERIES_SOC_FADE).clamp(0.0, 1.0)
    }

    /// Series: the genset is on and below `CRANK_SPEED_FRACTION` of its set speed.
    fn series_cranking(&self, m: &Measurements) -> bool {
        self.x.genset_on && m.omega_gen < CRANK_SPEED_FRACTION * self.series_point.0
    }

    /// The authority of the EM from the available battery currents: motoring (discharge) and
    /// regenerating (charge), each in [0, 1].
    fn battery_authority(&self, m: &Measurements) -> (f64, f64) {
        let f = |i: f64| (i / self.p.i_batt_ref).clamp(0.0, 1.0);
        (f(m.i_discharge_available), f(m.i_charge_available))
    }

    fn commands(&self, t1: f64, u: f64, m: &Measurements) -> Commands {
        let v_demand = self.demand.speed(t1);
        let mut c = Commands {
            v_demand,
            driver_signal: u,
            p_ice_request: self.x.p_request,
            genset_on: self.x.genset_on,
            gear: self.x.gear,
            shaft_correction: self.shaft_correction(m),
            ..Commands::default()
        };
        let drive = u.max(0.0);
        let brake = (-u).max(0.0);
        let (f_dis, f_chg) = self.battery_authority(m);
        let neutral = self.p.alpha * v_demand; // eq. 2.3's α v_demand
        match self.strategy {
            Strategy::Conventional => {
                c.engine_on = true;
                c.g_ice = 1.0;
                c.clutch_em = false;
                match self.x.launch {
                    Launch::Idle | Launch::Revving => {
                        let target = if self.x.launch == Launch::Idle { self.p.omega_idle } else { self.p.omega_launch };
                        c.s_ice = self.idle_pi().output(self.x.idle_integral, target - m.omega_ice);
                        c.clutch_ice = false;
                        c.s_brake = brake;
                    }
                    Launch::Driving => {
                        c.clutch_ice = true;
                        c.s_ice = (drive + c.shaft_correction).clamp(0.0, 1.0); // eq. 2.1
                        c.s_brake = brake; // eq. 2.2
                    }
                }
                c.mode = if brake > 0.0 && m.v_vehicle > 0.0 {
                    Mode::Braking
                } else if c.clutch_ice && drive > 0.0 {
                    Mode::Ice
                } else {
                    Mode::Standstill
                };
            }
            Strategy::Series => {
                c.clutch_ice = true;
                c.clutch_em = true;
                c.g_ice = 1.0;
                // EM: eq. 2.3, motoring within the discharge authority, regenerating within the
                // charge authority, the friction brake for the rest (eq. 2.2).
                // With u_batt connected, the DC-bus limit (thesis 3.4: the EM must not draw more
                // than flows in): the EM's battery current stays within what the battery may
                // give plus what the generator delivers, and its regeneration within what the
                // battery may take less what the generator charges, so that the battery's net
                // current never reaches its limits.
                let (s_lo, s_hi) = self.series_em_duty_limits(m);
                let regen = brake.min(self.p.s_regen_max * if s_lo.is_some() { 1.0 } else { f_chg }).min(neutral);
                let s_cmd = if drive > 0.0 { neutral + drive } else { neutral - regen } + c.shaft_correction;
                c.s_em = match (s_lo, s_hi) {
                    (Some(lo), Some(hi)) => s_cmd.min(hi).max(lo.min(hi)).clamp(0.0, 1.0),
                    _ if drive > 0.0 => (f_dis * s_cmd).clamp(0.0, 1.0),
                    _ => s_cmd.clamp(0.0, 1.0),
                };
                // What regeneration the charge limit did not allow goes to the friction brake.
                let regen_taken = if drive > 0.0 { 0.0 } else { (regen - (c.s_em - s_cmd).max(0.0)).max(0.0) };
                c.s_brake = (brake - regen_taken).clamp(0.0, 1.0);
                // Genset: the one-point strategy.
                if self.x.genset_on {
                    let (omega_set, s_ice, _) = self.series_point;
                    c.engine_on = true;
                    // Overspeed protection: no accelerator above 1.2 times the set point (a
                    // generator that cannot absorb the engine torque lets the genset run away).
                    c.s_ice = if m.omega_gen > OVERSPEED * omega_set { 0.0 } else { s_ice.clamp(0.0, 1.0) };
                    let pi = self.gen_pi().output(self.x.gen_integral, omega_set - m.omega_gen);
                    let neutral_gen = self.p.alpha_gen * m.omega_gen;
                    // Motoring the genset (start-up) draws from the battery: not when empty.
                    let pi = if pi > 0.0 { pi * f_dis } else { pi };
                    c.s_gen = (neutral_gen + pi).clamp(-1.0, 1.0);
                    // With u_batt connected, the start draws at most i_crank (reserved from the
                    // EM's share by the DC-bus limit), and nothing when the battery is empty.
                    if s_lo.is_some() && self.series_cranking(m) {
                        let budget = self.p.i_crank.min(m.i_discharge_available.max(0.0));
                        let e_gen = self.p.k_gen * m.omega_gen.max(0.0);
                        c.s_gen = c.s_gen.min(em_duty_for_battery_current(e_gen, self.p.r_gen, m.u_batt, budget));
                    }
                    c.omega_ice_request = omega_set;
                }
                c.mode = if c.v_demand <= 0.0 && m.v_vehicle < STANDSTILL_SPEED {
                    Mode::Standstill
                } else if brake > 0.0 && m.v_vehicle > 0.0 {
                    Mode::Braking
                } else if drive > 0.0 {
                    Mode::Em
                } else {
                    Mode::Standstill
                };
            }
            Strategy::Excluding | Strategy::Mixed | Strategy::Ecms | Strategy::Mpc | Strategy::Replay => {
                self.parallel_commands(&mut c, drive, brake, neutral, f_dis, f_chg, m);
            }
        }
        c
    }

    /// Propulsion weights of the EM and the ICE, and whether the ICE clutch is closed, for the
    /// present source and switch in progress.
    fn weights(&self) -> (f64, f64, bool) {
        let steady = |s: Source| match s {
            Source::Em => (1.0, 0.0, false),
            Source::Ice => (0.0, 1.0, true),
        };
        let Some((from, elapsed)) = self.x.switching_from else {
            return steady(self.x.source);
        };
        let to = self.x.source;
        let (w_from, w_to, to_engaged, from_engaged) = if self.p.zero_torque_switch {
            let x = elapsed / self.p.zero_torque_time.max(f64::MIN_POSITIVE);
            if x < 1.0 { (1.0 - x, 0.0, false, true) } else { (0.0, (x - 1.0).min(1.0), true, false) }
        } else {
            let x = (elapsed / self.p.overlap_time.max(f64::MIN_POSITIVE)).min(1.0);
            (1.0 - x, x, true, true)
        };
        let ice_engaged = match (from, to) {
            (Source::Ice, _) => from_engaged,
            (_, Source::Ice) => to_engaged,
            _ => false,
        };
        let (w_em, w_ice) = if to == Source::Ice { (w_from, w_to) } else { (w_to, w_from) };
        (w_em, w_ice, ice_engaged)
    }

    #[allow(clippy::too_many_arguments)]
    fn parallel_commands(&self, c: &mut Commands, drive: f64, brake: f64, neutral: f64, f_dis: f64, f_chg: f64, m: &Measurements) {
        let v = m.v_vehicle.max(0.0);
        let (mut w_em, mut w_ice, ice_engaged) = self.weights();
        let policy = self.strategy.uses_policy();
        if policy && ice_engaged && self.x.switching_from.is_none() {
            // Both propel in the ratio of the policy's split (the driver PI's demand shared).
            let (p_ice, p_em) = (self.x.split.p_ice.max(0.0), self.x.split.p_em.max(0.0));
            w_em = if p_ice + p_em > 0.0 { p_em / (p_ice + p_em) } else { 0.0 };
            w_ice = 1.0 - w_em;
        }
        c.clutch_ice = ice_engaged;
        c.engine_on = ice_engaged;
        // The EM clutch: closed below v_em_disengage (hysteresis), open when the EM may neither
        // propel (battery empty) nor regenerate.
        let em_speed_ok = if self.out.clutch_em { v < self.p.v_em_disengage } else { v < self.p.v_em_disengage - self.p.v_hysteresis };
        let em_drive_possible = f_dis > 0.0 && m.soc >= self.p.soc_min_drive;
        c.clutch_em = em_speed_ok && (em_drive_possible || (brake > 0.0 && f_chg > 0.0));
        // The ICE: eq. 2.1 weighted by the switch.
        c.s_ice = if ice_engaged { (w_ice * drive + c.shaft_correction).clamp(0.0, 1.0) } else { 0.0 };
        // CVT ratio from the optimal operating line (2.3.7).
        let omega_req = self.line.as_ref().map_or(self.p.omega_idle, |l| l.omega.eval(self.x.p_request)).max(self.p.omega_idle);
        c.omega_ice_request = omega_req;
        c.g_ice = cvt_ratio(omega_req, m.omega_wheel, self.p.g_f, self.p.g_ice_min, self.p.g_ice_max);
        // The EM: eq. 2.3 (α v_demand + PI): its propelling share, the mixed strategy's assist,
        // regenerative braking; the friction brake takes the rest (eq. 2.2).
        let mut regen = 0.0;
        if c.clutch_em {
            let assist = if self.strategy == Strategy::Mixed { (drive - self.p.s_assist).max(0.0) * (1.0 - w_em) } else { 0.0 };
            let em_drive = if em_drive_possible { (w_em * drive + assist) * f_dis } else { 0.0 };
            // Regenerative braking down to zero duty at most (a negative duty would plug the
            // machine and discharge the battery); in ICE mode below SOC_target the EM charges.
            regen = brake.min(self.p.s_regen_max * f_chg).min(neutral);
            let charge = if policy {
                if ice_engaged && drive > 0.0 && self.x.split.p_em < 0.0 {
                    policy_charge_duty(-self.x.split.p_em, m, &self.p).min(self.p.s_regen_max) * f_chg
                } else {
                    0.0
                }
            } else if ice_engaged && w_em == 0.0 && drive > 0.0 && assist == 0.0 {
                self.p.s_charge * f_chg * ((self.p.soc_target - m.soc) / 0.05).clamp(0.0, 1.0)
            } else {
                0.0
            };
            c.s_em = if drive > 0.0 && !em_drive_possible {
                0.0 // no discharge: the chopper draws nothing from the battery
            } else {
                (neutral + em_drive - regen - charge + c.shaft_correction).clamp(0.0, 1.0)
            };
            if em_drive > 0.0 && ice_engaged && w_ice * drive > 0.0 {
                c.mode = Mode::Both;
            } else if em_drive > 0.0 {
                c.mode = Mode::Em;
            }
        } else {
            c.s_em = 0.0;
        }
        if c.mode == Mode::Standstill && ice_engaged && w_ice * drive > 0.0 {
            c.mode = Mode::Ice;
        }
        c.s_brake = (brake - regen).clamp(0.0, 1.0);
        if brake > 0.0 && v > 0.0 {
            c.mode = Mode::Braking;
        }
        if c.v_demand <= 0.0 && v < STANDSTILL_SPEED {
            c.mode = Mode::Standstill;
        }
    }
}

/// The EM duty below its neutral one that makes the EM take `p_charge` [W] from the shaft:
/// the EM's current (S u − k ω)/R gives P ≈ k ω u ΔS / R (ElectricMachine physics), with
/// u = u_batt when connected, else the Battery's 292.3 V at SOC 0.5.
pub fn policy_charge_duty(p_charge: f64, m: &Measurements, p: &ControllerParameters) -> f64 {
    let u = if m.u_batt > U_BATT_CONNECTED { m.u_batt } else { 292.3 };
    let omega = m.omega_em.abs().max(1.0);
    (p_charge.max(0.0) * p.r_em / (p.k_em * omega * u)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::to_rpm;

    fn cycle(text: &str) -> DriveCycle {
        DriveCycle::from_csv(text, "test.csv").unwrap()
    }

    fn flat(v_kmh: f64) -> DriveCycle {
        cycle(&format!("time_s,speed_kmh\n0,{v_kmh}\n1000,{v_kmh}\n"))
    }

    fn meas(v: f64, soc: f64) -> Measurements {
        Measurements {
            v_vehicle: v,
            soc,
            omega_wheel: v / 0.3,
            omega_final: v / 0.3,
            i_discharge_available: 80.0,
            i_charge_available: 50.0,
            ..Measurements::default()
        }
    }

    #[test]
    fn demand_integral_is_exact_for_the_piecewise_linear_trace() {
        let d = Demand::new(cycle("time_s,speed_kmh\n0,0\n10,36\n20,36\n30,0\n"));
        // 0..10: ramp 0→10 m/s; 10..20: 10 m/s; 20..30: ramp down.
        assert!((d.integral(0.0, 30.0) - 200.0).abs() < 1e-12);
        assert!((d.integral(5.0, 15.0) - (0.5 * (5.0 + 10.0) * 5.0 + 50.0)).abs() < 1e-12);
        assert!((d.integral(2.5, 2.75) - 0.25 * 0.5 * (2.5 + 2.75)).abs() < 1e-12);
        assert!((d.integral(25.0, 40.0) - 12.5).abs() < 1e-12);
    }

    #[test]
    fn pi_integrates_exactly_and_is_step_size_independent() {
        let pi = Pi { k_p: 0.5, k_i: 0.05, lo: -1.0, hi: 1.0 };
        let (mut a, mut b) = (0.0, 0.0);
        pi.step(&mut a, 0.2 * 1.0, 0.2);
        for _ in 0..100 {
            pi.step(&mut b, 0.2 * 0.01, 0.2);
        }
        assert!((a - 0.01).abs() < 1e-15 && (b - 0.01).abs() < 1e-15, "{a} {b}");
        // The driver PI with a ramp demand: the integral is the exact area.
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Excluding, cycle("time_s,speed_kmh\n0,0\n10,36\n")).unwrap();
        let m = meas(0.0, 0.6);
        c.initialize(0.0, &m);
        for k in 0..40 {
            c.step(k as f64 * 0.1, 0.1, &m);
        }
        // ∫0^4 t dt = 8 (m/s·s): integral 0.05·8 = 0.4, output 0.5·4 + 0.4 saturates at 1.
        // The integral stops growing once the output saturates (anti-windup).
        assert!(c.x.driver_integral < 0.4 && c.out.driver_signal == 1.0);
        let mut d = Controller::new(ControllerParameters::default(), Strategy::Excluding, cycle("time_s,speed_kmh\n0,0\n10,3.6\n")).unwrap();
        d.initialize(0.0, &m);
        for k in 0..4 {
            d.step(k as f64 * 0.5, 0.5, &m);
        }
        // v_demand = 0.1 t: ∫0^2 = 0.2; integral 0.05·0.2 = 0.01; output 0.5·0.2 + 0.01.
        assert!((d.x.driver_integral - 0.01).abs() < 1e-15);
        assert!((d.out.driver_signal - 0.11).abs() < 1e-15);
    }

    #[test]
    fn anti_windup_stops_the_integral_when_saturated() {
        let pi = Pi { k_p: 1.0, k_i: 1.0, lo: -1.0, hi: 1.0 };
        let mut x = 0.0;
        for _ in 0..100 {
            assert_eq!(pi.step(&mut x, 0.1 * 5.0, 5.0), 1.0);
        }
        assert!(x <= 0.5 + 1e-12, "{x}"); // grew only while unsaturated
        // The error reverses: the output leaves saturation at once.
        let y = pi.step(&mut x, -0.1 * 0.5, -0.5);
        assert!(y < 1.0);
    }

    #[test]
    fn excluding_uses_the_em_below_30_kmh_and_the_ice_above() {
        for (v_kmh, em) in [(10.0, true), (29.0, true), (31.0, false), (50.0, false), (80.0, false)] {
            let mut c = Controller::new(ControllerParameters::default(), Strategy::Excluding, flat(v_kmh + 5.0)).unwrap();
            let m = meas(kmh(v_kmh), 0.6);
            c.initialize(0.0, &m);
            let o = *c.step(0.0, 0.01, &m);
            assert!(o.driver_signal > 0.0);
            assert_eq!(o.engine_on, !em, "{v_kmh}");
            assert_eq!(o.clutch_ice, !em);
            assert_eq!(o.mode, if em { Mode::Em } else { Mode::Ice }, "{v_kmh}");
            assert_eq!(o.clutch_em, v_kmh < 70.0, "{v_kmh}");
            if em {
                assert_eq!(o.s_ice, 0.0);
                assert!(o.s_em > ALPHA_DEFAULT * kmh(v_kmh + 5.0));
            } else {
                assert!(o.s_ice > 0.0);
                // Not propelling: the EM is at its neutral duty α v_demand (or open above 70).
                let neutral = if v_kmh < 70.0 { ALPHA_DEFAULT * kmh(v_kmh + 5.0) } else { 0.0 };
                assert!((o.s_em - neutral).abs() < 1e-12, "{}", o.s_em);
            }
        }
    }

    #[test]
    fn switch_has_hysteresis_and_low_soc_sends_the_ice() {
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Excluding, flat(40.0)).unwrap();
        c.initialize(0.0, &meas(kmh(20.0), 0.6));
        c.step(0.0, 0.01, &meas(kmh(31.0), 0.6));
        assert_eq!(c.x.source, Source::Ice);
        c.step(0.01, 0.01, &meas(kmh(29.0), 0.6));
        assert_eq!(c.x.source, Source::Ice, "within the 2 km/h hysteresis");
        c.step(0.02, 0.01, &meas(kmh(27.9), 0.6));
        assert_eq!(c.x.source, Source::Em);
        c.step(0.03, 0.01, &meas(kmh(20.0), 0.25));
        assert_eq!(c.x.source, Source::Ice, "below SOC_min_drive the EM does not propel");
        assert!(c.out.s_em <= 0.0 || c.out.s_em <= ALPHA_DEFAULT * kmh(40.0));
    }

    #[test]
    fn regenerative_braking_first_then_the_friction_brake() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Excluding, flat(20.0)).unwrap();
        let m = meas(kmh(25.0), 0.6); // too fast: the driver brakes
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        let brake = -o.driver_signal;
        assert!(brake > p.s_regen_max);
        assert!((o.s_em - (ALPHA_DEFAULT * kmh(20.0) - p.s_regen_max)).abs() < 1e-12);
        assert!((o.s_brake - (brake - p.s_regen_max)).abs() < 1e-12);
        assert_eq!(o.mode, Mode::Braking);
        // A full battery takes no charge: the friction brake takes it all.
        let mut full = meas(kmh(25.0), 0.95);
        full.i_charge_available = 0.0;
        let o = *c.step(0.01, 0.01, &full);
        assert!((o.s_brake + o.driver_signal).abs() < 1e-12);
    }

    #[test]
    fn no_discharge_current_means_no_motoring() {
        for strategy in [Strategy::Excluding, Strategy::Mixed, Strategy::Series] {
            let mut c = Controller::new(ControllerParameters::default(), strategy, flat(25.0)).unwrap();
            let mut m = meas(kmh(20.0), 0.6);
            m.i_discharge_available = 0.0;
            c.initialize(0.0, &m);
            let o = *c.step(0.0, 0.01, &m);
            assert!(o.driver_signal > 0.0);
            assert!(o.s_em <= 0.0, "{strategy:?}: {}", o.s_em);
        }
    }

    #[test]
    fn the_ice_charges_the_battery_through_the_em_below_soc_target() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Excluding, flat(52.0)).unwrap();
        for (soc, charge) in [(0.5, p.s_charge), (0.575, 0.5 * p.s_charge), (0.6, 0.0), (0.7, 0.0)] {
            let m = meas(kmh(50.0), soc);
            c.initialize(0.0, &m);
            let o = *c.step(0.0, 0.01, &m);
            assert_eq!(o.mode, Mode::Ice);
            assert!((o.s_em - (ALPHA_DEFAULT * kmh(52.0) - charge)).abs() < 1e-12, "SOC {soc}: {}", o.s_em);
        }
    }

    #[test]
    fn regeneration_never_plugs_the_machine() {
        // At standstill with a small negative PI output the EM duty stays at 0 (no reverse
        // voltage); the friction brake holds the car.
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Excluding, flat(0.0)).unwrap();
        let m = meas(0.05, 0.6);
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(o.driver_signal < 0.0);
        assert_eq!(o.s_em, 0.0);
        assert!((o.s_brake + o.driver_signal).abs() < 1e-12);
        assert_eq!(o.mode, Mode::Standstill);
    }

    #[test]
    fn mixed_assists_at_strong_accelerations() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Mixed, flat(50.0)).unwrap();
        let m = meas(kmh(40.0), 0.6);
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert_eq!(o.driver_signal, 1.0);
        assert_eq!(o.mode, Mode::Both);
        assert!((o.s_em - (ALPHA_DEFAULT * kmh(50.0) + (1.0 - p.s_assist))).abs() < 1e-12, "{}", o.s_em);
        // A gentle demand: the ICE alone.
        let mut c = Controller::new(p.clone(), Strategy::Mixed, flat(40.2)).unwrap();
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(o.driver_signal > 0.0 && o.driver_signal < p.s_assist);
        assert_eq!(o.mode, Mode::Ice);
    }

    #[test]
    fn series_genset_hysteresis_40_80() {
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Series, flat(30.0)).unwrap();
        c.initialize(0.0, &meas(kmh(30.0), 0.6));
        let mut t = 0.0;
        let mut on_at = vec![];
        for soc in [0.6, 0.45, 0.41, 0.399, 0.5, 0.79, 0.801, 0.7, 0.41, 0.39] {
            c.step(t, 0.1, &meas(kmh(30.0), soc));
            t += 0.1;
            on_at.push(c.out.genset_on);
            assert_eq!(c.out.engine_on, c.out.genset_on);
        }
        assert_eq!(on_at, [false, false, false, true, true, true, false, false, false, true]);
    }

    #[test]
    fn series_point_lies_on_the_optimal_line_and_generator_holds_speed() {
        let p = ControllerParameters { p_series: 12e3, omega_series: 0.0, ..ControllerParameters::default() };
        let c = Controller::new(p.clone(), Strategy::Series, flat(30.0)).unwrap();
        let (w, s, torque) = c.series_point;
        assert!((w * torque - p.p_series).abs() / p.p_series < 0.02, "{} rpm, {torque} N.m", to_rpm(w));
        assert!(s > 0.0 && s <= 1.0);
        // Below the set point the generator motors the genset (duty above its neutral), above it
        // it brakes (generates).
        let mut c = c;
        let mut m = meas(kmh(30.0), 0.3);
        m.omega_gen = 0.5 * w;
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(o.genset_on && o.s_gen > p.alpha_gen * m.omega_gen);
        m.omega_gen = 1.1 * w;
        let o = *c.step(0.01, 0.01, &m);
        assert!(o.s_gen < p.alpha_gen * m.omega_gen);
        assert_eq!(o.s_ice, s);
        m.omega_gen = 1.21 * w;
        assert_eq!(c.step(0.02, 0.01, &m).s_ice, 0.0, "overspeed cut");
    }

    #[test]
    fn em_duty_for_battery_current_solves_the_steady_state_chopper_equation() {
        let (r, u) = (0.705, 290.0);
        let battery_current = |e: f64, s: f64| s * (s * u - e) / r;
        for e in [0.0, 50.0, 150.0, 250.0] {
            for i in [0.0, 10.0, 77.0, 120.0] {
                let s = em_duty_for_battery_current(e, r, u, i);
                assert!((battery_current(e, s) - i).abs() < 1e-9, "e {e} i {i}: S {s}");
                assert!(s >= e / u - 1e-12, "motoring duty above neutral");
            }
            // Charging: the duty closest to neutral that gives the charge current, or 0 when
            // no duty charges that much (the largest charge is e²/(4 u r) at S = e/(2u)).
            for i in [5.0, 20.0, 45.0] {
                let s = em_duty_for_battery_current(e, r, u, -i);
                if e * e / (4.0 * u * r) >= i {
                    assert!((battery_current(e, s) + i).abs() < 1e-9 && s <= e / u && s >= e / (2.0 * u) - 1e-12);
                } else {
                    assert_eq!(s, 0.0);
                }
            }
        }
    }

    #[test]
    fn series_em_draws_at_most_the_battery_limit_plus_the_generator_current() {
        let p = ControllerParameters::default();
        let (r, u, omega_em) = (p.r_em, 280.0, 300.0);
        let e = p.k_em * omega_em;
        let battery_current = |s: f64| s * (s * u - e) / r;
        // Full accelerator: the EM is limited by the DC bus, more when the genset charges.
        let mut hi = vec![];
        for i_gen in [0.0, -30.0] {
            let mut c = Controller::new(p.clone(), Strategy::Series, flat(100.0)).unwrap();
            let mut m = meas(kmh(60.0), 0.5);
            m.omega_em = omega_em;
            m.u_batt = u;
            m.i_gen = i_gen;
            c.initialize(0.0, &m);
            let o = *c.step(0.0, 0.01, &m);
            assert_eq!(o.driver_signal, 1.0);
            let i = battery_current(o.s_em);
            assert!((i - (80.0 - i_gen - SERIES_CURRENT_MARGIN)).abs() < 1e-9, "i_gen {i_gen}: EM battery current {i}");
            hi.push(o.s_em);
        }
        assert!(hi[1] > hi[0]);
        // Braking while the genset charges with 45 A of the 50 A the battery takes: the EM
        // regenerates at most 2 A, the friction brake takes the rest.
        let mut c = Controller::new(p.clone(), Strategy::Series, flat(20.0)).unwrap();
        let mut m = meas(kmh(60.0), 0.5);
        m.omega_em = omega_em;
        m.u_batt = u;
        m.i_gen = -45.0;
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(o.driver_signal < -p.s_regen_max);
        let i = battery_current(o.s_em);
        assert!((-(50.0 - 45.0 - SERIES_CURRENT_MARGIN) - 1e-9..0.0).contains(&i), "{i}");
        // The duty the charge limit allows lies above α v_demand − S_regen_max: the EM takes
        // none of the braking signal, the friction brake all of it.
        assert!(o.s_em > p.alpha * kmh(20.0) - p.s_regen_max + p.s_regen_max);
        assert_eq!(o.s_brake, -o.driver_signal);
        // An empty battery and no generator: no battery current at all.
        m.i_gen = 0.0;
        m.i_discharge_available = 0.0;
        let mut c = Controller::new(p, Strategy::Series, flat(100.0)).unwrap();
        c.initialize(0.0, &m);
        assert_eq!(c.step(0.0, 0.01, &m).s_em, 0.0);
    }

    #[test]
    fn series_genset_start_draws_at_most_i_crank_reserved_from_the_em() {
        let p = ControllerParameters { k_gen: 1.6, p_series: 12e3, omega_series: 0.0, ..ControllerParameters::default() };
        let (u, omega_em, omega_gen) = (290.0, 300.0, 50.0);
        let mut c = Controller::new(p.clone(), Strategy::Series, flat(100.0)).unwrap();
        let mut m = meas(kmh(60.0), 0.35); // below SOC_on: the genset starts
        m.omega_em = omega_em;
        m.omega_gen = omega_gen;
        m.u_batt = u;
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(o.genset_on && o.driver_signal == 1.0);
        let steady = |k: f64, r: f64, w: f64, s: f64| s * (s * u - k * w) / r;
        let i_gen = steady(p.k_gen, p.r_gen, omega_gen, o.s_gen);
        let i_em = steady(p.k_em, p.r_em, omega_em, o.s_em);
        assert!((i_gen - p.i_crank).abs() < 1e-9, "generator {i_gen} A");
        assert!((i_em - (80.0 - p.i_crank - SERIES_CURRENT_MARGIN)).abs() < 1e-9, "EM {i_em} A");
    }

    #[test]
    fn series_battery_share_fades_above_soc_min_drive() {
        let p = ControllerParameters::default();
        let (u, omega_em) = (280.0, 300.0);
        let e = p.k_em * omega_em;
        for (soc, share) in [(0.5, 80.0), (0.35, 80.0), (0.325, 40.0), (0.3, 0.0), (0.2, 0.0)] {
            let mut c = Controller::new(p.clone(), Strategy::Series, flat(100.0)).unwrap();
            let mut m = meas(kmh(60.0), soc);
            m.omega_em = omega_em;
            m.u_batt = u;
            m.i_gen = -30.0;
            c.initialize(0.0, &m);
            c.x.genset_on = true;
            c.x.gen_integral = 0.0;
            m.omega_gen = c.series_point.0; // running, not starting
            let o = *c.step(0.0, 0.01, &m);
            let i = o.s_em * (o.s_em * u - e) / p.r_em;
            assert!((i - (share + 30.0 - SERIES_CURRENT_MARGIN)).abs() < 1e-9, "SOC {soc}: {i} A");
        }
    }

    #[test]
    fn the_genset_is_not_cranked_from_an_empty_battery() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Series, flat(30.0)).unwrap();
        let mut m = meas(kmh(30.0), 0.3);
        m.omega_gen = 100.0;
        c.initialize(0.0, &m);
        assert!(c.step(0.0, 0.01, &m).s_gen > p.alpha_gen * m.omega_gen, "cranks with current available");
        m.i_discharge_available = 0.0;
        let o = *c.step(0.01, 0.01, &m);
        assert!(o.genset_on && (o.s_gen - p.alpha_gen * m.omega_gen).abs() < 1e-12, "{}", o.s_gen);
    }

    #[test]
    fn series_point_at_a_chosen_speed() {
        let p = ControllerParameters { p_series: 10e3, omega_series: rpm(4500.0), ..ControllerParameters::default() };
        let c = Controller::new(p, Strategy::Series, flat(30.0)).unwrap();
        let (w, s, torque) = c.series_point;
        assert_eq!(w, rpm(4500.0));
        assert!((w * torque - 10e3).abs() < 1e-6 && s > 0.0 && s < 1.0);
        let p = ControllerParameters { p_series: 40e3, omega_series: rpm(1000.0), ..ControllerParameters::default() };
        let e = Controller::new(p, Strategy::Series, flat(30.0)).unwrap_err();
        assert!(e.contains("cannot deliver"), "{e}");
    }

    #[test]
    fn shift_schedule_up_and_down() {
        let p = ControllerParameters::default();
        let mut g = 1;
        let mut up = vec![];
        for v in (0..130).map(|k| kmh(k as f64 + 0.5)) {
            let n = scheduled_gear(g, v, &p.v_shift, p.v_downshift);
            if n != g {
                up.push((n, (v * 36.0).round() / 10.0));
            }
            g = n;
        }
        assert_eq!(up, [(2, 15.5), (3, 35.5), (4, 50.5), (5, 70.5)]);
        let mut down = vec![];
        for v in (0..130).rev().map(|k| kmh(k as f64 + 0.5)) {
            let n = scheduled_gear(g, v, &p.v_shift, p.v_downshift);
            if n != g {
                down.push((n, (v * 36.0).round() / 10.0));
            }
            g = n;
        }
        assert_eq!(down, [(4, 64.5), (3, 44.5), (2, 29.5), (1, 9.5)]);
    }

    #[test]
    fn cvt_ratio_puts_the_engine_on_its_optimal_line() {
        let p = ControllerParameters::default();
        let line = OperatingLine::default_for(&EngineParameters::with_displacement(p.v_d)).unwrap();
        for (power, v_kmh) in [(5e3, 40.0), (15e3, 60.0), (25e3, 100.0)] {
            let w_wheel = kmh(v_kmh) / 0.3;
            let g = cvt_ratio(line.omega.eval(power), w_wheel, p.g_f, p.g_ice_min, p.g_ice_max);
            let omega_ice = g * p.g_f * w_wheel;
            assert!((omega_ice - line.omega.eval(power)).abs() < 1e-9, "{power} W at {v_kmh} km/h: G {g}");
        }
        assert_eq!(cvt_ratio(300.0, 0.0, 4.056, 0.56, 3.5), 3.5);
        assert_eq!(cvt_ratio(100.0, 200.0, 4.056, 0.56, 3.5), 0.56);
        // In closed loop: the controller measures P_ice and asks for the line's speed.
        let mut c = Controller::new(p.clone(), Strategy::Excluding, flat(60.0)).unwrap();
        let mut m = meas(kmh(60.0), 0.6); // on the demand: the accelerator stays small
        m.p_ice = 15e3;
        c.initialize(0.0, &m);
        for k in 0..1000 {
            c.step(k as f64 * 0.01, 0.01, &m);
        }
        let omega = c.out.g_ice * p.g_f * m.omega_wheel;
        assert!((omega - line.omega.eval(15e3)).abs() < 1.0, "{} rpm", to_rpm(omega));
    }

    #[test]
    fn conventional_idles_then_launches_and_drives() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Conventional, cycle("time_s,speed_kmh\n0,0\n10,0\n20,20\n")).unwrap();
        let mut m = meas(0.0, 0.6);
        m.omega_ice = rpm(700.0);
        c.initialize(0.0, &m);
        let o = *c.step(0.0, 0.01, &m);
        assert!(!o.clutch_ice && o.engine_on && o.s_ice > 0.0);
        m.omega_ice = rpm(900.0);
        let o = *c.step(0.01, 0.01, &m);
        assert!(!o.clutch_ice);
        let mut t = 0.02;
        let mut integral_before = c.x.idle_integral;
        for _ in 0..10 {
            c.step(t, 0.01, &m);
            t += 0.01;
            assert!(c.x.idle_integral <= integral_before);
            integral_before = c.x.idle_integral;
        }
        // The demand starts: revving up with the clutch open, then the clutch closes once the
        // engine is at omega_launch and the demand at v_launch (5 km/h: t = 12.5 s here).
        c.step(11.0, 0.01, &m);
        assert_eq!(c.x.launch, Launch::Revving);
        assert!(!c.out.clutch_ice && c.out.s_ice > 0.5);
        m.omega_ice = p.omega_launch;
        c.step(11.01, 0.01, &m);
        assert!(!c.out.clutch_ice, "the demand is still below v_launch");
        c.step(12.5, 0.01, &m);
        assert!(c.out.clutch_ice && c.out.mode == Mode::Ice && c.out.gear == 1);
    }

    #[test]
    fn zero_torque_switch_and_overlap_profiles() {
        let mut p = ControllerParameters { zero_torque_switch: true, ..ControllerParameters::default() };
        let mut c = Controller::new(p.clone(), Strategy::Excluding, flat(60.0)).unwrap();
        c.initialize(0.0, &meas(kmh(20.0), 0.6));
        let m = meas(kmh(31.0), 0.6);
        let mut trace = vec![];
        for k in 0..12 {
            c.step(k as f64 * 0.1, 0.1, &m);
            trace.push((c.out.clutch_ice, c.weights()));
        }
        // First 0.5 s: the EM ramps down, the ICE not engaged; then the ICE ramps up.
        assert!(!trace[2].0 && trace[2].1.0 > 0.0 && trace[2].1.1 == 0.0);
        assert!(trace[7].0 && trace[7].1.0 == 0.0 && trace[7].1.1 > 0.0);
        assert_eq!(trace[11].1, (0.0, 1.0, true));
        p.zero_torque_switch = false;
        p.signal_overlap = true;
        let mut c = Controller::new(p, Strategy::Excluding, flat(60.0)).unwrap();
        c.initialize(0.0, &meas(kmh(20.0), 0.6));
        c.step(0.0, 0.1, &m);
        c.step(0.1, 0.4, &m);
        let (w_em, w_ice, engaged) = c.weights();
        // The switch began at the end of the first step: 0.4 s of the 1 s overlap have passed.
        assert!(engaged && (w_em - 0.6).abs() < 1e-12 && (w_ice - 0.4).abs() < 1e-12, "{w_em} {w_ice}");
        assert_eq!(c.out.mode, Mode::Both);
    }

    #[test]
    fn shaft_damping_opposes_the_shaft_speed_difference() {
        let p = ControllerParameters { shaft_damping: true, k_p_shaft: 0.05, ..ControllerParameters::default() };
        let mut c = Controller::new(p.clone(), Strategy::Excluding, flat(20.0)).unwrap();
        let mut m = meas(kmh(19.0), 0.6);
        c.initialize(0.0, &m);
        let base = c.step(0.0, 0.01, &m).s_em;
        m.omega_final = m.omega_wheel + 2.0;
        let o = *c.step(0.01, 0.01, &m);
        // P part −K_p Δω, D part −K_d (Δω − Δω_f)/τ on the filtered Δω (exact first-order filter).
        let filtered = 2.0 * (1.0 - (-0.01 / p.tau_d_shaft).exp());
        let expected = -(p.k_p_shaft * 2.0 + p.k_d_shaft * (2.0 - filtered) / p.tau_d_shaft);
        assert!((o.shaft_correction - expected).abs() < 1e-12, "{} {expected}", o.shaft_correction);
        assert!(o.s_em < base);
    }

    #[test]
    fn unknown_strategy_lists_the_known_ones() {
        let e = Strategy::from_name("hybrid").unwrap_err();
        assert!(e.contains("'hybrid'") && e.contains("conventional, excluding, mixed, series"), "{e}");
    }
}

#[cfg(test)]
mod policy_tests {
    use super::*;

    /// A fixed split, for the glue tests.
    #[derive(Debug)]
    struct Fixed(f64, f64);
    impl PowerSplitPolicy for Fixed {
        fn split(&self, _t: f64, _soc: f64) -> Result<PolicySplit, String> {
            Ok(PolicySplit { p_demand: self.0 + self.1, p_ice: self.0, p_em: self.1, solve_seconds: 0.0 })
        }
    }
    #[derive(Debug)]
    struct Failing;
    impl PowerSplitPolicy for Failing {
        fn split(&self, _t: f64, _soc: f64) -> Result<PolicySplit, String> {
            Err("no".into())
        }
    }

    fn flat(v_kmh: f64) -> DriveCycle {
        DriveCycle::from_csv(&format!("time_s,speed_kmh\n0,{v_kmh}\n2000,{v_kmh}\n"), "flat").unwrap()
    }

    fn meas(v: f64, soc: f64) -> Measurements {
        Measurements {
            v_vehicle: v,
            soc,
            omega_em: v / 0.3 * 4.056 * 2.0,
            omega_wheel: v / 0.3,
            omega_final: v / 0.3,
            i_discharge_available: 80.0,
            i_charge_available: 50.0,
            u_batt: 290.0,
            ..Measurements::default()
        }
    }

    #[test]
    fn new_names_are_known_and_unknown_lists_them() {
        assert_eq!(Strategy::from_name("ECMS").unwrap(), Strategy::Ecms);
        assert_eq!(Strategy::from_name("mpc").unwrap(), Strategy::Mpc);
        assert_eq!(Strategy::from_name("Replay").unwrap(), Strategy::Replay);
        let e = Strategy::from_name("dp").unwrap_err();
        assert!(e.contains("ecms") && e.contains("mpc"), "{e}");
    }

    #[test]
    fn the_split_chooses_the_engine_and_is_held_over_the_period() {
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Ecms, flat(50.0)).unwrap();
        let m = meas(kmh(45.0), 0.6);
        c.initialize(0.0, &m);
        // ICE only: after the step the ICE clutch is closed and the engine runs
        let o = *c.step_with_policy(0.0, 0.01, &m, &Fixed(10e3, 0.0)).unwrap();
        assert!(o.clutch_ice && o.engine_on && o.s_ice > 0.0);
        // within the period the held split stays, whatever the policy now says
        let _ = c.step_with_policy(0.01, 0.01, &m, &Fixed(0.0, 5e3)).unwrap();
        assert_eq!(c.x.split.p_ice, 10e3);
        // at the next period: EM only, the ICE clutch opens
        let mut t = 0.02;
        while t < 1.0 {
            let _ = c.step_with_policy(t, 0.01, &m, &Fixed(0.0, 5e3)).unwrap();
            t += 0.01;
        }
        let o = *c.step_with_policy(1.0, 0.01, &m, &Fixed(0.0, 5e3)).unwrap();
        assert_eq!(c.x.split.p_em, 5e3);
        assert!(!o.clutch_ice && !o.engine_on && o.s_em > 0.0);
    }

    #[test]
    fn a_negative_em_power_charges_while_the_ice_drives_within_the_charge_limit() {
        let p = ControllerParameters::default();
        let mut c = Controller::new(p.clone(), Strategy::Mpc, flat(50.0)).unwrap();
        let m = meas(kmh(45.0), 0.6);
        c.initialize(0.0, &m);
        let o = *c.step_with_policy(0.0, 0.01, &m, &Fixed(15e3, -3e3)).unwrap();
        let neutral = p.alpha * kmh(50.0);
        assert!(o.clutch_ice && o.s_em < neutral, "{o:?}");
        // expected duty offset from P ≈ k ω u ΔS / R
        let ds = 3e3 * p.r_em / (p.k_em * m.omega_em * m.u_batt);
        assert!((neutral - o.s_em - ds).abs() < 1e-9 + 1e-6, "{} vs {ds}", neutral - o.s_em);
        // no charge current available: no charging
        let mut c = Controller::new(p.clone(), Strategy::Mpc, flat(50.0)).unwrap();
        let m0 = Measurements { i_charge_available: 0.0, ..m };
        c.initialize(0.0, &m0);
        let o = *c.step_with_policy(0.0, 0.01, &m0, &Fixed(15e3, -3e3)).unwrap();
        assert!((o.s_em - neutral).abs() < 1e-12);
    }

    #[test]
    fn no_discharge_current_means_no_motoring_whatever_the_policy_says() {
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Ecms, flat(25.0)).unwrap();
        let m = Measurements { i_discharge_available: 0.0, ..meas(kmh(20.0), 0.6) };
        c.initialize(0.0, &m);
        let o = *c.step_with_policy(0.0, 0.01, &m, &Fixed(0.0, 8e3)).unwrap();
        assert!(o.s_em <= 0.0 + 1e-12 && o.clutch_ice, "{o:?}");
    }

    #[test]
    fn a_failing_policy_leaves_the_controller_unchanged() {
        let mut c = Controller::new(ControllerParameters::default(), Strategy::Ecms, flat(25.0)).unwrap();
        let m = meas(kmh(20.0), 0.6);
        c.initialize(0.0, &m);
        let before = c.clone();
        assert!(c.step_with_policy(0.0, 0.01, &m, &Failing).is_err());
        assert_eq!(c, before);
    }
}
