//! The conventional reference car (thesis 3.2): the 2.3 L engine with a 5-speed gearbox, its
//! shift schedule, and the launch from idle.

use super::coupling::CouplingRequest;
use super::{Commands, Controller, DriverSignals, Launch, Measurements, Mode};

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
    pub(super) fn advance_conventional(&mut self, h: f64, t1: f64, u: f64, m: &Measurements) {
        self.x.gear = scheduled_gear(self.x.gear, m.v_vehicle.max(0.0), &self.p.v_shift, self.p.v_downshift);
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
