//! The engine's start and its friction clutch, shared by the conventional car (3.2) and the
//! parallel hybrids (3.3): the engine's start by its starter and the launch on the slipping
//! clutch, extensions of the thesis (which has neither) that let the cars drive off on the engine.
//!
//! - `Off`: engine off, clutch open (a hybrid driving on its EM).
//! - `Cranking`: the Engine's starter turns the engine, clutch open, until it runs above
//!   `omega_start` (the Engine burns fuel from its N_min on).
//! - `Idle`: clutch open, the idle-speed PI holds `omega_idle`.
//! - `Slipping`: the clutch slips with an engagement proportional to the driver's signal
//!   (`clutch_launch_engagement`, faded out towards idle speed so that the clutch never stalls
//!   the engine), while the speed PI holds the engine at `omega_launch`: the engine's torque
//!   drives the car through the slipping clutch until the Driveline reports it locked, or, on
//!   the parallel car, until its CVT can bring the final node to the engine's speed: the
//!   clutch then closes at once (a lock that waited for the locked torque to cross the small
//!   launch capacity was caught or missed depending on the step size).
//! - `Driving`: the clutch is locked and held fully engaged; the accelerator follows the
//!   driver (eq. 2.1).
//!
//! A locked engine that is pulled below `omega_start` (the car slowing in a high ratio)
//! declutches and is cranked again.

use super::driver::Pi;
use super::{Commands, Controller, Launch, Measurements};

/// The Driveline's `clutch_ice_state` of a locked clutch (0 open, 1 slipping, 2 locked).
pub const CLUTCH_LOCKED: i32 = 2;

/// What the strategy asks of the engine for this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingRequest {
    /// The engine should run (hybrids: the strategy wants the ICE; the reference car: always).
    pub run: bool,
    /// The engine should drive the wheels now (the driver asks for traction from it).
    pub propel: bool,
    /// Stopping: open the clutch and idle (the reference car in first gear below idle speed).
    pub stop: bool,
    /// The transmission can bring the final node to the engine's speed (the parallel car's CVT
    /// within its range): a slipping clutch then closes at once, the ratio synchronizing it.
    pub synchronized: bool,
}

impl Controller {
    /// The engine-speed PI on the accelerator (idle, launch): [1/(rad/s)] and [1/rad].
    pub(super) fn idle_pi(&self) -> Pi {
        Pi { k_p: self.p.k_p_idle, k_i: self.p.k_i_idle, lo: 0.0, hi: 1.0 }
    }

    /// Advances the coupling's state and its speed PI over `h` with the measurements held.
    pub(super) fn advance_coupling(&mut self, h: f64, req: CouplingRequest, m: &Measurements) {
        let running = m.omega_ice >= self.p.omega_start;
        let locked = m.clutch_ice_state == CLUTCH_LOCKED;
        self.x.launch = match self.x.launch {
            _ if !req.run => Launch::Off,
            // Not started yet, or stalling (a locked engine pulled below omega_start): the
            // clutch opens and the starter cranks.
            _ if !running => Launch::Cranking,
            Launch::Off | Launch::Cranking => Launch::Idle,
            Launch::Idle if req.propel => Launch::Slipping,
            Launch::Slipping if locked || req.synchronized => Launch::Driving,
            Launch::Slipping if !req.propel => Launch::Idle,
            Launch::Driving if req.stop => Launch::Idle,
            s => s,
        };
        match self.speed_target() {
            Some(target) => {
                let e = target - m.omega_ice;
                let pi = self.idle_pi();
                pi.step(&mut self.x.idle_integral, e * h, e);
            }
            None => self.x.idle_integral = 0.0,
        }
    }

    /// The engine speed the speed PI holds in the present state, if any.
    fn speed_target(&self) -> Option<f64> {
        match self.x.launch {
            Launch::Cranking | Launch::Idle => Some(self.p.omega_idle),
            Launch::Slipping => Some(self.p.omega_launch),
            Launch::Off | Launch::Driving => None,
        }
    }

    /// The engine's and the clutch's commands: `drive` is the driver's accelerator signal for
    /// the ICE (its share of eq. 2.1).
    pub(super) fn coupling_commands(&self, c: &mut Commands, drive: f64, m: &Measurements) {
        let launch = self.x.launch;
        c.engine_on = launch != Launch::Off;
        c.starter = launch == Launch::Cranking;
        c.clutch_ice = matches!(launch, Launch::Slipping | Launch::Driving);
        c.s_ice = match self.speed_target() {
            Some(target) => self.idle_pi().output(self.x.idle_integral, target - m.omega_ice),
            None if launch == Launch::Driving => (drive + c.shaft_correction).clamp(0.0, 1.0), // eq. 2.1
            None => 0.0,
        };
        c.clutch_ice_engagement = match launch {
            Launch::Driving => 1.0,
            Launch::Slipping => {
                // Faded out between idle and launch speed: the clutch never pulls the engine
                // below its idle speed.
                let span = (self.p.omega_launch - self.p.omega_idle).max(1.0);
                let fade = ((m.omega_ice - self.p.omega_idle) / span).clamp(0.0, 1.0);
                (drive * self.p.clutch_launch_engagement * fade).clamp(0.0, 1.0)
            }
            _ => 0.0,
        };
    }

    /// Is the engine driving the wheels (slipping with torque, or locked)?
    pub(super) fn ice_propelling(&self, c: &Commands) -> bool {
        match self.x.launch {
            Launch::Driving => true,
            Launch::Slipping => c.clutch_ice_engagement > 0.0,
            _ => false,
        }
    }
}
