//! The conventional reference car (thesis 3.2): the 2.3 L engine with a 5-speed gearbox, its
//! shift schedule, and the launch from idle.

use super::coupling::CouplingRequest;
use super::{Commands, Controller, DriverSignals, Launch, Measurements, Mode};

/// The driver's demand at or above which the conventional car holds its gear (kickdown): the
/// driver PI's output is saturated there (eq. 2.1, at most 1).
pub const KICKDOWN_DEMAND: f64 = 0.99;

/// A kickdown downshifts while the engine would turn at most this share of `omega_kickdown` in
/// the lower gear: the gap keeps the upshift at `omega_kickdown` from being undone at once.
pub const KICKDOWN_DOWNSHIFT_SHARE: f64 = 0.9;

/// The gear of a kickdown: one lower if the driver's demand is saturated and the engine,
/// turning at `omega_ice` in `gear` of `ratios`, would stay below `KICKDOWN_DOWNSHIFT_SHARE`
/// × `omega_kickdown` in it; else `gear`.
pub fn kickdown_gear(gear: i32, omega_ice: f64, ratios: &[f64; 5], omega_kickdown: f64) -> i32 {
    let ratio = |g: i32| usize::try_from(g - 1).ok().and_then(|i| ratios.get(i)).copied();
    match (ratio(gear), ratio(gear - 1)) {
        (Some(now), Some(lower)) if now > 0.0 && omega_ice * lower / now <= KICKDOWN_DOWNSHIFT_SHARE * omega_kickdown => gear - 1,
        _ => gear,
    }
}

/// The gear after a step of the shift schedule (upshift above `v_shift[g-1]`, downshift below
/// `v_shift[g-2] − v_downshift`), one gear at a time. `hold`: no upshift (a kickdown: the driver
/// asks for all the engine gives and it is below its power speed; the thesis's NEDC shift points
/// are a manual gearbox's for that cycle's gentle accelerations, UN ECE R83).
pub fn scheduled_gear(gear: i32, v: f64, v_shift: &[f64; 4], v_downshift: f64, hold: bool) -> i32 {
    let g = gear.clamp(1, 5);
    let idx = |g: i32| usize::try_from(g).unwrap_or(0);
    if g < 5 && v > v_shift[idx(g - 1)] && !hold {
        g + 1
    } else if g > 1 && v < v_shift[idx(g - 2)] - v_downshift {
        g - 1
    } else {
        g
    }
}

impl Controller {
    pub(super) fn advance_conventional(&mut self, h: f64, t1: f64, u: f64, m: &Measurements) {
        let saturated = u >= KICKDOWN_DEMAND && self.x.launch == Launch::Driving;
        let hold = saturated && m.omega_ice < self.p.omega_kickdown;
        let scheduled = scheduled_gear(self.x.gear, m.v_vehicle.max(0.0), &self.p.v_shift, self.p.v_downshift, hold);
        self.x.gear = if saturated && scheduled == self.x.gear {
            kickdown_gear(self.x.gear, m.omega_ice, &self.p.gear_ratios, self.p.omega_kickdown)
        } else {
            scheduled
        };
        let v_d = self.demand.speed(t1);
        let req = CouplingRequest {
            run: true,
            propel: v_d > 0.0 && u > 0.0,
            // Stopping: first gear, below idle speed, the driver not asking for traction.
            stop: self.x.gear == 1 && m.omega_ice < self.p.omega_idle && u <= 0.0,
            // a step gearbox cannot match the engine's speed: the clutch slips until it locks
            synchronized: false,
        };
        self.advance_coupling(h, req, m);
        if self.x.launch != Launch::Driving {
            self.x.gear = 1; // the car launches in first gear
        }
    }

    /// The commands of the conventional car: eq. 2.1 on the engine (through the coupling: the
    /// start, the slipping launch), eq. 2.2 on the brake.
    pub(super) fn conventional_commands(&self, c: &mut Commands, d: &DriverSignals, m: &Measurements) {
        c.g_ice = 1.0;
        c.clutch_em = false;
        self.coupling_commands(c, d.drive, m);
        c.s_brake = d.brake; // eq. 2.2
        c.mode = if d.brake > 0.0 && m.v_vehicle > 0.0 {
            Mode::Braking
        } else if self.ice_propelling(c) && d.drive > 0.0 {
            Mode::Ice
        } else {
            Mode::Standstill
        };
    }
}
