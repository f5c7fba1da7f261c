//! Rules shared by the strategies: the CVT ratio from the optimal operating line (2.3.7) or
//! following the step gearbox's schedule (Fig. 3.10), the
//! EM duty for a battery current (eq. 2.16 with the ElectricMachine's ideal chopper), the EM's
//! authority from the battery's available currents, and the drive-shaft damping of eq. 3.2.

use super::{Commands, Controller, ControllerParameters, Measurements};

/// A demand rising faster than this over the next second [m/s²] is a hard acceleration that
/// brings the car's other source in at once (the parallel car's ICE, the series car's genset):
/// above every certification cycle's but US06's (NEDC 1.04, UDDS and FTP-75 1.48, HWFET 1.43,
/// WLTC class 3b 1.67 m/s²; US06 3.75 m/s², from the shipped cycles), so that the thesis's
/// cycles run as before.
pub const HARD_ACCELERATION: f64 = 2.0;

/// Below this terminal voltage \[V\] the series strategy treats `u_batt` as not connected.
pub const U_BATT_CONNECTED: f64 = 1.0;

/// The EM duty at which the EM's steady-state battery current equals `i_batt` \[A\] (positive:
/// discharge), for a machine with back-EMF `e = k ω` \[V\], resistance `r` \[Ω\] on the terminal
/// voltage `u` \[V\]. With the ElectricMachine's ideal chopper (eq. 2.16) and the steady current
/// i = (S u − e)/r, the battery current is S i = S (S u − e)/r: the duty solves
/// u S² − e S − r i_batt = 0. For a discharge the larger root; for a charge (i_batt < 0) the
/// larger root too (the duty closest to the neutral e/u), or 0 when no duty in [0, e/u] charges
/// with more than |i_batt| (the largest charge current, at S = e/(2u), is e²/(4 u r)).
pub fn em_duty_for_battery_current(e: f64, r: f64, u: f64, i_batt: f64) -> f64 {
    let d = e * e + 4.0 * u * r * i_batt;
    if d <= 0.0 { 0.0 } else { ((e + d.sqrt()) / (2.0 * u)).max(0.0) }
}

/// The CVT ratio for an ICE speed request at a wheel speed (2.3.7, G_ice = ω_ice,req /
/// ω_prop,req with the Driveline's ω_ice = G_ice G_f ω_final), within the CVT limits.
pub fn cvt_ratio(omega_ice_req: f64, omega_wheel: f64, g_f: f64, g_min: f64, g_max: f64) -> f64 {
    let prop = g_f * omega_wheel.max(0.0);
    if prop <= 0.0 { g_max } else { (omega_ice_req / prop).clamp(g_min, g_max) }
}

/// The CVT ratio that follows the step gearbox's schedule softly (the CVT of the thesis's
/// Fig. 3.10, which "follows the behaviour of the step transmission quite well, but changes more
/// softly and often chooses a slightly different gear"): linear in the vehicle speed `v` [m/s]
/// between the ratios of the gears (`p.gear_ratios`) at the middle of their speed bands of the
/// shift schedule (upshifts at `p.v_shift`; the fifth gear's band taken as wide as the fourth's),
/// gear 1 below its middle and gear 5 above its own; never a ratio that would turn the engine
/// below `p.omega_idle` at the wheel speed `omega_wheel` [rad/s] (a step gearbox's driver shifts
/// down before the engine lugs); within the CVT limits.
pub fn stepped_cvt_ratio(p: &ControllerParameters, v: f64, omega_wheel: f64) -> f64 {
    let (v_shift, gear_ratios) = (&p.v_shift, &p.gear_ratios);
    let mids = [
        0.5 * v_shift[0],
        0.5 * (v_shift[0] + v_shift[1]),
        0.5 * (v_shift[1] + v_shift[2]),
        0.5 * (v_shift[2] + v_shift[3]),
        v_shift[3] + 0.5 * (v_shift[3] - v_shift[2]),
    ];
    let v = v.max(0.0);
    let scheduled = if v <= mids[0] {
        gear_ratios[0]
    } else {
        (1..5)
            .find(|&k| v <= mids[k])
            .map_or(gear_ratios[4], |k| gear_ratios[k - 1] + (gear_ratios[k] - gear_ratios[k - 1]) * (v - mids[k - 1]) / (mids[k] - mids[k - 1]))
    };
    let prop = p.g_f * omega_wheel.max(0.0);
    let not_below_idle = if prop > 0.0 { scheduled.max(p.omega_idle / prop) } else { p.g_ice_max };
    not_below_idle.clamp(p.g_ice_min, p.g_ice_max)
}

/// What the traction EM gives for a torque request ([`Controller::command_em`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct EmApplied {
    /// Its steady current [A] and torque [N·m].
    pub current: f64,
    pub torque: f64,
    /// The part of the driver's braking signal its regeneration takes (the friction brake
    /// takes the rest, eq. 2.2).
    pub regen_taken: f64,
}

impl Controller {
    /// Sets the EM's duty for the torque request `t_req` (within its envelope and the currents
    /// `m` allows), the request itself and whether the EM is at its limit: the envelope or the
    /// battery cut the request, or the driver already asks all it has (`asked`, the driver's
    /// share of the EM's rating, at 1).
    pub(super) fn command_em(&self, c: &mut Commands, t_req: f64, asked: f64, brake: f64, m: &Measurements) -> EmApplied {
        let (s, current, torque) = em_duty_for_torque(&self.p, t_req, m);
        c.s_em = s;
        c.t_em_request = t_req;
        c.em_saturated = t_req > 0.0 && (torque < 0.98 * t_req || asked >= 0.999);
        let regen_taken = if brake > 0.0 { ((-torque).max(0.0) / self.em_torque_scale()).min(brake) } else { 0.0 };
        EmApplied { current, torque, regen_taken }
    }

    /// The catch-up rule shared by the parallel and series strategies (so that a car follows the
    /// cycle within FASTSim's 1 m/s tolerance where its hardware can): the car is behind when
    /// it is `v_behind` behind the cycle (speed error `e1` at the end of the step), the driver
    /// asks for traction (`u` > 0) and the source in use is at its limit; it stays behind for
    /// at least `t_behind_min` and until it has caught up (`e1` ≤ 0) with the source
    /// in use no longer at its limit (else the help would stop and the car fall behind again).
    pub(super) fn update_behind(&mut self, h: f64, e1: f64, u: f64, limited: bool) {
        self.x.behind = match self.x.behind {
            None if e1 > self.p.v_behind && u > 0.0 && limited => Some(0.0),
            Some(t) if t + h >= self.p.t_behind_min && e1 <= 0.0 && !limited => None,
            Some(t) => Some(t + h),
            None => None,
        };
    }

    /// Is a hard acceleration ahead at `t1` (the demand rising by more than `HARD_ACCELERATION`
    /// over the next second)? The driver sees the trace ahead, as a chassis-dynamometer
    /// driver's aid shows it, and a production hybrid starts its engine on the driver's power
    /// request rather than on a speed error.
    pub(super) fn hard_acceleration_ahead(&self, t1: f64) -> bool {
        self.demand.speed(t1 + 1.0) - self.demand.speed(t1) > HARD_ACCELERATION
    }

    /// The eq. 3.2 correction: −PID(ω_final − ω_wheel), added to the coupled engines' signals.
    pub(super) fn shaft_correction(&self, m: &Measurements) -> f64 {
        if !self.p.shaft_damping {
            return 0.0;
        }
        let dw = m.omega_final - m.omega_wheel;
        let d = (dw - self.x.shaft_filter) / self.p.tau_d_shaft;
        -(self.p.k_p_shaft * dw + self.p.k_i_shaft * self.x.shaft_integral + self.p.k_d_shaft * d)
    }
}

/// The Battery's terminal voltage at SOC 0.5 with no current, to 0.1 V \[V\]: the default pack's
/// module count times its module OCV (eq. 2.16's source voltage; 38 NiMH modules × 7.691 V,
/// ADVISOR ESS_NIMH6, `crate::battery`), checked against them by
/// `nominal_battery_voltage_is_the_default_packs_ocv_at_half_charge`. The EM laws' voltage
/// when `u_batt` is not connected, and the generator's neutral duty per speed by default.
pub const U_BATT_NOMINAL: f64 = 292.3;

/// What the traction EM can do at its present speed: the ElectricMachine's field-weakened
/// torque constant and the inverter's current limits there (its ratings: current, torque,
/// power, speed), and the back-EMF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmEnvelope {
    /// k_eff = k_em min(1, ω_base/|ω|) [N·m/A] (field weakening above base speed).
    pub k_eff: f64,
    /// Back-EMF k_eff ω \[V\].
    pub emf: f64,
    /// Motoring and generating current limits at this speed \[A\], both ≥ 0.
    pub i_motor: f64,
    pub i_generator: f64,
}

/// The traction EM's envelope at speed `omega` [rad/s]: the ElectricMachine's own law
/// (`hev_physics::electric_machine`: field weakening, the inverter's rated current limits).
pub fn em_envelope(p: &super::ControllerParameters, omega: f64) -> EmEnvelope {
    let k_eff = p.em.k_eff(omega);
    let lim = p.em.current_limits(omega);
    // ω ≥ 0 in a vehicle driving forwards: the positive limit motors, the negative generates.
    let (i_motor, i_generator) = if omega >= 0.0 { (lim.positive, lim.negative) } else { (lim.negative, lim.positive) };
    EmEnvelope { k_eff, emf: k_eff * omega, i_motor, i_generator }
}

/// The largest motoring current of a machine with back-EMF `e` and resistance `r` whose battery
/// current (ideal chopper: S i with S = (e + r i)/u, eq. 2.16) stays within `i_batt` \[A\]:
/// the positive root of r i² + e i − u i_batt = 0.
pub fn em_current_for_discharge(e: f64, r: f64, u: f64, i_batt: f64) -> f64 {
    let e = e.max(0.0);
    let d = e * e + 4.0 * r * u * i_batt.max(0.0);
    ((d.sqrt() - e) / (2.0 * r)).max(0.0)
}

/// The largest generating current magnitude |i| (i < 0) whose battery charge current −S i stays
/// within `i_batt` \[A\], with S ≥ 0 (no plugging: i ≥ −e/r): the smaller root of
/// r i² − e |i| + u i_batt = 0, or e/r (zero duty) when every duty charges less.
pub fn em_current_for_charge(e: f64, r: f64, u: f64, i_batt: f64) -> f64 {
    let e = e.max(0.0);
    let d = e * e - 4.0 * r * u * i_batt.max(0.0);
    if d <= 0.0 { e / r } else { ((e - d.sqrt()) / (2.0 * r)).max(0.0) }
}

/// The EM's duty for a torque request (eq. 2.3 with the machine's inverse steady state, eq. 2.15
/// at di/dt = 0: S = (k_eff ω + R i)/u with i = T/k_eff), within the machine's envelope, the
/// battery's available currents and S ∈ [0, 1] (a negative duty would plug the machine). Returns
/// the duty, the steady current it gives and that current's torque.
pub fn em_duty_for_torque(p: &super::ControllerParameters, torque: f64, m: &Measurements) -> (f64, f64, f64) {
    let u = if m.u_batt > U_BATT_CONNECTED { m.u_batt } else { U_BATT_NOMINAL };
    let env = em_envelope(p, m.omega_em);
    let r = p.em.resistance;
    let hi = env.i_motor.min(em_current_for_discharge(env.emf, r, u, m.i_discharge_available));
    let lo = -env.i_generator.min(em_current_for_charge(env.emf, r, u, m.i_charge_available));
    let i = (torque / env.k_eff).clamp(lo.min(0.0), hi.max(0.0));
    let s = ((env.emf + r * i) / u).clamp(0.0, 1.0);
    // the current that duty gives in steady state (less than asked where the voltage binds:
    // S = 1 above the speed where the back-EMF nears u, without field weakening)
    let i = ((s * u - env.emf) / r).clamp(lo.min(0.0), hi.max(0.0));
    (s, i, i * env.k_eff)
}
