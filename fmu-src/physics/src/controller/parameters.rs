//! The Controller's parameters (SI units): defaults and their check. The defaults' sources
//! are in modelDescription/Controller.xml and the FMU's documentation.

use super::kmh;
use super::rules::U_BATT_NOMINAL;
use crate::driveline::DrivelineParameters;
use crate::electric_machine::ElectricMachineParameters;
use crate::engine::{EngineParameters, rpm};
use serde::{Deserialize, Serialize};

/// The parameters (SI units; defaults and their sources in the Controller FMU's model
/// description and documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerParameters {
    /// Driver PI (eqs. 2.1–2.3): proportional gain [s/m] and integral gain [1/m].
    pub k_p: f64,
    pub k_i: f64,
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
    /// Mixed strategy, ICE propelling: the EM provides the part of the driver's signal above
    /// this (at `SOC_target`; the threshold follows the SOC, `parallel::assist_threshold`).
    pub s_assist: f64,
    /// Parallel strategies, ICE propelling: the EM takes this power from the shaft to charge,
    /// fully when the SOC is 0.05 or more below `soc_target`, fading to 0 at it \[W\].
    pub p_charge: f64,
    pub soc_target: f64,
    /// CVT limits (Driveline's G_ice) and the time constant of the power request filter \[s\].
    pub g_ice_min: f64,
    pub g_ice_max: f64,
    pub tau_cvt: f64,
    /// The CVT's rule: false, the optimal operating line's speed for the filtered power (2.3.7:
    /// "choose a gear ratio that lets it work at its optimal operating point"); true, the step
    /// gearbox's schedule followed softly (the thesis's Fig. 3.10, `rules::stepped_cvt_ratio`).
    #[serde(default)]
    pub cvt_stepped: bool,
    /// Final drive ratio (the Driveline's G_f).
    pub g_f: f64,
    /// Fixed EM gear ratio (the Driveline's G_em): the coupled traction EM turns at
    /// G_em G_f ω_wheel (eqs. 2.21–2.27), which the mixed strategy keeps within its speed rating.
    #[serde(default = "default_g_em")]
    pub g_em: f64,
    /// Engine displacement \[m³\] for the optimal operating line (the Engine's V_d).
    pub v_d: f64,
    /// Idle speed [rad/s], and the engine speed held while the clutch slips at a launch
    /// (conventional car, and a parallel hybrid launching on its ICE) [rad/s].
    pub omega_idle: f64,
    pub omega_launch: f64,
    /// The starter cranks the engine while it is below this speed [rad/s] (above the Engine's
    /// N_min, where combustion begins).
    pub omega_start: f64,
    /// Clutch engagement (the Driveline's `clutch_ice_engagement`) per unit of the driver's
    /// signal while the clutch slips at a launch, in [0, 1].
    pub clutch_launch_engagement: f64,
    /// Parallel strategies: when the source in use cannot deliver what the driver asks and the
    /// car falls this far behind the cycle [m/s], the other source steps in, for at least
    /// `t_behind_min` \[s\] and until the car has caught up.
    pub v_behind: f64,
    pub t_behind_min: f64,
    /// Idle / launch speed PI on ω_ice: [1/(rad/s)] and [1/rad].
    pub k_p_idle: f64,
    pub k_i_idle: f64,
    /// Conventional: upshift speeds 1→2, 2→3, 3→4, 4→5 [m/s]; downshift at these − v_downshift.
    pub v_shift: [f64; 4],
    pub v_downshift: f64,
    /// Conventional: while the driver's demand is at its limit, the gear is held (no upshift)
    /// until the engine reaches this speed [rad/s] (a kickdown, as automatic and performance
    /// shift schedules hold gears under full load).
    #[serde(default = "default_omega_kickdown")]
    pub omega_kickdown: f64,
    /// Conventional: the step gearbox's ratios (the Driveline's G_gear_1…5), for the engine
    /// speed a kickdown downshift would give.
    #[serde(default = "default_gear_ratios")]
    pub gear_ratios: [f64; 5],
    /// Series operating point: the genset power \[W\], on the optimal operating line, or at the
    /// speed `omega_series` [rad/s] if that is positive (0 = on the line).
    pub p_series: f64,
    pub omega_series: f64,
    /// Series: the genset's boost power on the optimal line while the car is behind (the
    /// traction EM at its DC-bus budget) \[W\].
    pub p_series_max: f64,
    /// Generator: neutral duty per genset speed [s/rad] (k_em / u_batt) and the speed PI.
    pub alpha_gen: f64,
    /// The traction EM as the ElectricMachine has it (the vehicle sets both from one machine
    /// set, `ElectricMachineParameters::named`): the EM laws invert its steady state within its
    /// envelope (`rules::em_duty_for_torque`). Of it the Controller uses k_em, R_em, the field
    /// weakening's base speed and the ratings (currents, torque, power, speed).
    pub em: ElectricMachineParameters,
    /// Series strategy: the generator's torque constant [N·m/A] and resistance \[Ω\], and the
    /// battery current the genset's start (the generator motoring it below
    /// `CRANK_SPEED_FRACTION` of its set speed) may draw \[A\], reserved from the EM's share.
    pub k_gen: f64,
    pub r_gen: f64,
    /// Series: the generator's field-weakening base speed [rad/s] (its ElectricMachine
    /// omega_base; 0: none).
    pub omega_base_gen: f64,
    pub i_crank: f64,
    pub k_p_gen: f64,
    pub k_i_gen: f64,
    /// Shaft oscillation regulation (eq. 3.2): PID on ω_final − ω_wheel, filtered derivative.
    pub shaft_damping: bool,
    pub k_p_shaft: f64,
    pub k_i_shaft: f64,
    pub k_d_shaft: f64,
    pub tau_d_shaft: f64,
    /// Overlap of the control signals at an engine switch, over `overlap_time` \[s\].
    pub signal_overlap: bool,
    pub overlap_time: f64,
    /// Zero-torque switch: ramp the outgoing engine to zero over `zero_torque_time` \[s\], switch,
    /// ramp the incoming one up over the same time.
    pub zero_torque_switch: bool,
    pub zero_torque_time: f64,
    /// Online strategies (ecms, mpc): the policy is evaluated every `split_period` \[s\] and its
    /// split held in between.
    pub split_period: f64,
    /// ECMS equivalence factor at SOC_target and its SOC feedback gain [1/unit SOC] (defaults:
    /// calibrated in the co-simulation, see modelDescription/Controller.xml).
    pub ecms_s0: f64,
    pub ecms_k_p: f64,
    /// MPC prediction horizon \[s\].
    pub mpc_horizon: f64,
}

impl Default for ControllerParameters {
    fn default() -> Self {
        // The series generator's defaults are the thesis's Appendix A machine (the vehicles
        // set their own generator's).
        let generator = ElectricMachineParameters::appendix_a();
        ControllerParameters {
            k_p: 1.0,
            k_i: 0.3,
            v_em_limit: kmh(30.0),
            v_em_disengage: kmh(70.0),
            v_hysteresis: kmh(2.0),
            soc_min_drive: 0.3,
            soc_on: 0.4,
            soc_off: 0.8,
            s_assist: 0.18,
            p_charge: 6_000.0,
            soc_target: 0.6,
            g_ice_min: 0.56,
            g_ice_max: 3.5,
            tau_cvt: 1.0,
            cvt_stepped: false,
            g_f: DrivelineParameters::default().g_f,
            g_em: default_g_em(),
            v_d: EngineParameters::default().v_d,
            omega_idle: rpm(800.0),
            omega_launch: rpm(2000.0),
            omega_start: rpm(550.0),
            clutch_launch_engagement: 0.5,
            v_behind: kmh(1.0),
            t_behind_min: 2.0,
            k_p_idle: 0.002,
            k_i_idle: 0.005,
            v_shift: [kmh(15.0), kmh(35.0), kmh(50.0), kmh(70.0)],
            v_downshift: kmh(5.0),
            omega_kickdown: default_omega_kickdown(),
            gear_ratios: default_gear_ratios(),
            p_series: 8_000.0,
            omega_series: rpm(4000.0),
            p_series_max: 32_000.0,
            alpha_gen: generator.k / U_BATT_NOMINAL,
            em: ElectricMachineParameters::parallel_em(),
            k_gen: generator.k,
            r_gen: generator.resistance,
            omega_base_gen: generator.omega_base,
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
            ecms_s0: 0.5545,
            ecms_k_p: 20.0,
            mpc_horizon: 60.0,
        }
    }
}

/// The Driveline's default G_em (a saved Controller state from before G_em was a parameter
/// restores with it).
fn default_g_em() -> f64 {
    DrivelineParameters::default().g_em
}

/// 5000 rpm: where the 2.3 L engine gives 94 kW of its 104 kW peak at full load (Engine map).
fn default_omega_kickdown() -> f64 {
    rpm(5000.0)
}

/// The Driveline's default gearbox.
fn default_gear_ratios() -> [f64; 5] {
    DrivelineParameters::default().gear_ratios
}

impl ControllerParameters {
    pub fn check(&self) -> Result<(), String> {
        let reals = [
            ("K_p", self.k_p),
            ("K_i", self.k_i),
            ("v_em_limit", self.v_em_limit),
            ("v_em_disengage", self.v_em_disengage),
            ("v_hysteresis", self.v_hysteresis),
            ("S_assist", self.s_assist),
            ("P_charge", self.p_charge),
            ("SOC_target", self.soc_target),
            ("tau_cvt", self.tau_cvt),
            ("omega_idle", self.omega_idle),
            ("omega_launch", self.omega_launch),
            ("omega_start", self.omega_start),
            ("clutch_launch_engagement", self.clutch_launch_engagement),
            ("v_behind", self.v_behind),
            ("t_behind_min", self.t_behind_min),
            ("K_p_idle", self.k_p_idle),
            ("K_i_idle", self.k_i_idle),
            ("v_downshift", self.v_downshift),
            ("P_series", self.p_series),
            ("omega_series", self.omega_series),
            ("P_series_max", self.p_series_max),
            ("alpha_gen", self.alpha_gen),
            ("k_gen", self.k_gen),
            ("R_gen", self.r_gen),
            ("omega_base_gen", self.omega_base_gen),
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
        if !(self.tau_cvt > 0.0 && self.tau_d_shaft > 0.0 && self.r_gen > 0.0) {
            return Err("tau_cvt, tau_d_shaft and R_gen must be positive".into());
        }
        self.em.check().map_err(|e| format!("the traction EM: {e}"))?;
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
        if !(self.g_em.is_finite() && self.g_em > 0.0) {
            return Err(format!("G_em = {} must be positive", self.g_em));
        }
        if self.s_assist > 1.0 {
            return Err(format!("S_assist = {} must lie in [0, 1]", self.s_assist));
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
        if self.clutch_launch_engagement > 1.0 {
            return Err(format!("clutch_launch_engagement = {} must lie in [0, 1]", self.clutch_launch_engagement));
        }
        if self.omega_launch < self.omega_idle {
            return Err(format!("omega_launch = {} rad/s must not be below omega_idle = {} rad/s", self.omega_launch, self.omega_idle));
        }
        Ok(())
    }
}
