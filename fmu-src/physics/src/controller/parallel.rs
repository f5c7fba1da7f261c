//! The parallel strategies: excluding (thesis 3.3.1), mixed (3.3.2), and the online
//! power-split policies (ECMS, MPC, the replay of an optimal split; chapter 4): which engine
//! propels, the switch between them (signal overlap, zero-torque switch, 3.5.2), the engine's
//! start and clutch ([`super::coupling`]), and the commands of the EM, the ICE, the CVT and the
//! brake.
//!
//! No strategy leaves the car behind (FASTSim's 1 m/s trace tolerance): when the source in use cannot deliver what the
//! driver asks (the EM at its envelope or the battery's limit, the ICE at full throttle) and the
//! car falls `v_behind` behind the cycle, the other source steps in for at least `t_behind_min`
//! and until the car has caught up: the ICE joins the EM (or the EM the ICE) in every parallel
//! strategy. Excluding too: its "one source at a time" is the thesis's rule for the power split,
//! and handing a launch that the EM cannot manage over to the weaker ICE alone left its car
//! 11 km/h behind US06 where both together follow it within 1 m/s. While the ICE starts and its clutch slips, the EM keeps its
//! full share. Below `SOC_min_drive` the ICE drives and charges.
//!
//! Mixed (3.3.2): "the excluding strategy is used for low speeds, and the electric machine
//! provides peak power at accelerations and high speeds", with "the EM power increased at the
//! end of the cycle". Above the EM's speed limit the ICE propels and the EM gives the part of
//! the driver's signal above `S_assist` ([`Controller::assist_threshold`]: the engine's
//! best-efficiency share of its line's peak power, from `SOC_target` up; no assist when the SOC
//! is well below it, where the ICE charges), and the EM stays coupled up to its own speed
//! rating rather than the 70 km/h at which excluding lets it go (the thesis declutches it there
//! "since it is unnecessary to have the battery engaged when it is already full", 3.3.1): it
//! assists and recovers braking energy at high speeds too. The ICE is "turned off when not
//! used" (3.3.2) while the driver brakes ([`Controller::ice_rests`]), and the speed below which
//! the EM propels alone rises with the SOC above its target ([`Controller::em_speed_limit`]: the
//! thesis raised it by hand, to 52 km/h on US06, "if the SOC is going to start and stop at the
//! same level").

use super::coupling::CouplingRequest;
use super::rules::{U_BATT_CONNECTED, U_BATT_NOMINAL, cvt_ratio, em_duty_for_torque, em_envelope, stepped_cvt_ratio};
use super::{Commands, Controller, DriverSignals, Launch, Measurements, Mode, STANDSTILL_SPEED, Source, Strategy};

/// The EM propels again once the SOC is this far above `SOC_min_drive` (hysteresis of the
/// charge-sustaining fallback).
pub const SOC_DRIVE_HYSTERESIS: f64 = 0.02;

/// A policy's planned ICE power up to this is none [W]: a solver's round-off (1e-10 W seen
/// from an interior-point method on a braking sample) must not start or keep the engine.
pub const P_ICE_PLANNED_MIN: f64 = 1.0;

/// A coupled EM kept in above `v_em_disengage` while the car is behind is let go at this
/// fraction of its speed rating `omega_max` (before the ElectricMachine reports over-speed).
pub const EM_SPEED_MARGIN: f64 = 0.97;

/// The SOC band over which the parallel strategies' charging (`P_charge`) and the mixed
/// strategy's assist fade in and out around `SOC_target`.
pub const SOC_FADE: f64 = 0.05;

/// Mixed: the driver's braking signal beyond which the ICE is stopped (then until the driver
/// asks for traction again): a brake the driver applies, not the PI's ripple around zero at a
/// steady speed.
pub const ICE_REST_BRAKE: f64 = 0.05;

/// The propulsion weights of the EM and the ICE and whether the ICE is to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Plan {
    pub w_em: f64,
    pub w_ice: f64,
    pub ice_run: bool,
}

impl Controller {
    /// May the EM propel (parallel strategies)? With hysteresis: once below `SOC_min_drive`, not
    /// before the SOC is `SOC_DRIVE_HYSTERESIS` above it again.
    pub(super) fn em_available(&self, m: &Measurements) -> bool {
        let soc_min = if self.x.source == Source::Em { self.p.soc_min_drive } else { self.p.soc_min_drive + SOC_DRIVE_HYSTERESIS };
        m.soc >= soc_min && m.i_discharge_available > 0.0
    }

    /// The parallel strategies' choice of engine at speed `v`, given the present one (hysteresis).
    pub(super) fn wants_em(&self, v: f64, current: Source, m: &Measurements) -> bool {
        if self.strategy.uses_policy() {
            // The policy's split decides: the ICE runs when it is given power (a policy that
            // is absent leaves the split at zero: EM only, the ICE when the battery cannot).
            // The quasi-static split knows no clutch: at low speed the CVT cannot bring the
            // ICE up to its operating-line speed for the planned power, so the EM launches.
            let omega_req = self.line.as_ref().map_or(self.p.omega_idle, |l| l.omega.eval(self.x.split.p_ice)).max(self.p.omega_idle);
            let reach = self.p.g_ice_max * self.p.g_f * m.omega_wheel.max(0.0) * if current == Source::Ice { 1.1 } else { 1.0 };
            return (self.x.split.p_ice <= P_ICE_PLANNED_MIN || reach < omega_req) && self.em_available(m);
        }
        let v_limit = self.em_speed_limit(m.soc);
        let limit = if current == Source::Em { v_limit } else { v_limit - self.p.v_hysteresis };
        v < limit && self.em_available(m)
    }

    /// The mixed strategy's assist threshold on the driver's signal at the SOC `soc`: `S_assist`
    /// at `SOC_target`; above it the threshold falls linearly to 0 at `SOC_target + SOC_FADE`
    /// (a fuller battery gives more: charge sustaining, and regenerated energy used rather than
    /// refused at `SOC_max`), below it rises to 1 (no assist) at `SOC_target − SOC_FADE`, where
    /// the ICE charges with `P_charge` instead.
    pub(super) fn assist_threshold(&self, soc: f64) -> f64 {
        let s = self.p.s_assist;
        s + (1.0 - s) * ((self.p.soc_target - soc) / SOC_FADE).clamp(0.0, 1.0)
    }

    /// The speed below which the EM propels alone: `v_em_limit`; in the mixed strategy it rises
    /// with the SOC above `SOC_target`, to `v_em_disengage` at `SOC_target + SOC_FADE`.
    pub(super) fn em_speed_limit(&self, soc: f64) -> f64 {
        if self.strategy != Strategy::Mixed {
            return self.p.v_em_limit;
        }
        let x = ((soc - self.p.soc_target) / SOC_FADE).clamp(0.0, 1.0);
        self.p.v_em_limit + (self.p.v_em_disengage - self.p.v_em_limit) * x
    }

    /// May the traction EM stay coupled (`coupled`: its clutch is closed now) at the measured
    /// speeds? Below `v_em_disengage` (hysteresis `v_hysteresis`) for every parallel strategy;
    /// the mixed one, and any while the car is behind, keep it up to `EM_SPEED_MARGIN` of its
    /// speed rating and of the speed where its back-EMF reaches the battery's voltage (beyond
    /// it the chopper cannot hold the machine at zero current, even at full duty: a machine
    /// without field weakening, such as the thesis's, would brake the car and charge the battery
    /// uncommanded). Its speed when coupled, G_em G_f ω_wheel (eqs. 2.21–2.23), is measured at
    /// the wheel, so that a declutched machine (spinning on its own) re-engages at the same
    /// point less the speed hysteresis.
    pub(super) fn em_coupling_allowed(&self, coupled: bool, m: &Measurements) -> bool {
        let v = m.v_vehicle.max(0.0);
        let hyst = if coupled { 0.0 } else { self.p.v_hysteresis };
        if v < self.p.v_em_disengage - hyst {
            return true;
        }
        let beyond = self.strategy == Strategy::Mixed || (coupled && self.x.behind.is_some());
        if !beyond || v <= 0.0 {
            return false;
        }
        // The machine's speed if coupled, at the vehicle speed plus the hysteresis.
        let omega = self.p.g_em * self.p.g_f * m.omega_wheel.max(0.0) * (v + hyst) / v;
        let rated = self.p.em.omega_max <= 0.0 || omega < EM_SPEED_MARGIN * self.p.em.omega_max;
        let u = if m.u_batt > U_BATT_CONNECTED { m.u_batt } else { U_BATT_NOMINAL };
        rated && em_envelope(&self.p, omega).emf < EM_SPEED_MARGIN * u
    }

    /// Mixed: is the ICE "turned off when not used" (3.3.2)? While the driver brakes (the PI
    /// output below `-ICE_REST_BRAKE`, then until it asks for traction again) and the EM is
    /// coupled to regenerate and can carry the car while the ICE starts again. Excluding keeps its
    /// ICE running above `v_em_limit`: its EM may not propel there (one source at a time) and so
    /// could not cover the restart.
    pub(super) fn ice_rests(&self, u: f64, m: &Measurements) -> bool {
        let braking = if self.x.source == Source::Em { u <= 0.0 } else { u < -ICE_REST_BRAKE };
        self.strategy == Strategy::Mixed && braking && self.x.behind.is_none() && self.em_coupling_allowed(self.out.clutch_em, m) && self.em_available(m)
    }

    pub(super) fn switch_duration(&self) -> f64 {
        if self.p.zero_torque_switch {
            2.0 * self.p.zero_torque_time
        } else if self.p.signal_overlap {
            self.p.overlap_time
        } else {
            0.0
        }
    }

    pub(super) fn advance_parallel(&mut self, h: f64, t1: f64, u: f64, m: &Measurements) {
        let v = m.v_vehicle.max(0.0);
        if let Some((from, elapsed)) = self.x.switching_from {
            let elapsed = elapsed + h;
            self.x.switching_from = if elapsed >= self.switch_duration() { None } else { Some((from, elapsed)) };
        }
        // Behind the cycle with the source in use at its limit (seen in the last commands)?
        let e1 = self.demand.speed(t1) - m.v_vehicle;
        let limited = match self.x.source {
            Source::Em => self.out.em_saturated || !self.em_available(m),
            // (an online policy shares the demand: its EM at its limit leaves the ICE short)
            Source::Ice => self.x.launch == Launch::Driving && (self.out.s_ice >= 0.99 || (self.strategy.uses_policy() && self.out.em_saturated)),
        };
        self.update_behind(h, e1, u, limited);
        // A hard acceleration ahead brings the other source in before the one in use runs out
        // and the car falls behind (the engine needs ~0.5 s to start and its clutch as long to
        // slip in).
        if self.x.behind.is_none() && self.hard_acceleration_ahead(t1) && self.em_available(m) {
            self.x.behind = Some(0.0);
        }
        if self.x.switching_from.is_none() {
            let em = self.wants_em(v, self.x.source, m) || self.ice_rests(u, m);
            let want = if em { Source::Em } else { Source::Ice };
            if want != self.x.source {
                let from = self.x.source;
                self.x.source = want;
                if self.switch_duration() > 0.0 {
                    self.x.switching_from = Some((from, 0.0));
                }
            }
        }
        let plan = self.parallel_plan();
        let req = CouplingRequest {
            run: plan.ice_run,
            propel: plan.ice_run && plan.w_ice * u > 0.0,
            stop: m.omega_ice < self.p.omega_idle && u <= 0.0,
            synchronized: {
                let node = self.p.g_f * m.omega_final.max(0.0);
                node > 0.0 && (self.p.g_ice_min * node..=self.p.g_ice_max * node).contains(&m.omega_ice)
            },
        };
        self.advance_coupling(h, req, m);
    }

    /// The weights of the present source and switch, the policy's split, and the help of the
    /// other source when the car is behind.
    pub(super) fn parallel_plan(&self) -> Plan {
        let (mut w_em, mut w_ice, mut ice_run) = self.weights();
        if self.strategy.uses_policy() && ice_run && self.x.switching_from.is_none() {
            // Both propel in the ratio of the policy's split (the driver PI's demand shared).
            let (p_ice, p_em) = (self.x.split.p_ice.max(0.0), self.x.split.p_em.max(0.0));
            w_em = if p_ice + p_em > 0.0 { p_em / (p_ice + p_em) } else { 0.0 };
            w_ice = 1.0 - w_em;
        }
        if self.x.behind.is_some() {
            (w_em, w_ice, ice_run) = (1.0, 1.0, true);
        }
        Plan { w_em, w_ice, ice_run }
    }

    /// Propulsion weights of the EM and the ICE, and whether the ICE clutch is closed, for the
    /// present source and switch in progress.
    pub(super) fn weights(&self) -> (f64, f64, bool) {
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

    pub(super) fn parallel_commands(&self, c: &mut Commands, d: &DriverSignals, m: &Measurements) {
        let DriverSignals { drive, brake } = *d;
        let v = m.v_vehicle.max(0.0);
        let Plan { mut w_em, mut w_ice, ice_run } = self.parallel_plan();
        let policy = self.strategy.uses_policy();
        c.behind = self.x.behind.is_some();
        // The EM clutch: closed below v_em_disengage (hysteresis). While the car is behind, and
        // always in the mixed strategy, a coupled EM stays in above v_em_disengage up to its own
        // speed rating: the thesis disengages it at 70 km/h only because the battery is full by
        // then (3.3.1), not because the machine cannot.
        let em_speed_ok = self.em_coupling_allowed(self.out.clutch_em, m);
        let em_drive_possible = self.em_available(m);
        if ice_run && !(em_speed_ok && em_drive_possible) {
            w_ice = 1.0; // the EM cannot take its share: the ICE takes the whole demand
        }
        // The ICE: its start and clutch, eq. 2.1 weighted by the plan.
        self.coupling_commands(c, w_ice * drive, m);
        let ice_on = self.x.launch == Launch::Driving;
        if c.engine_on && !ice_on {
            w_em = 1.0; // the ICE is starting or slipping in: the EM keeps the whole demand
        }
        // CVT ratio from the optimal operating line (2.3.7); while the clutch slips, the ratio
        // that brings the final node to the engine's speed (the clutch then locks).
        let omega_req = self.line.as_ref().map_or(self.p.omega_idle, |l| l.omega.eval(self.x.p_request)).max(self.p.omega_idle);
        c.omega_ice_request = omega_req;
        c.g_ice = if self.x.launch == Launch::Slipping {
            cvt_ratio(m.omega_ice, m.omega_final, self.p.g_f, self.p.g_ice_min, self.p.g_ice_max)
        } else if self.p.cvt_stepped {
            stepped_cvt_ratio(&self.p, m.v_vehicle, m.omega_wheel)
        } else {
            cvt_ratio(omega_req, m.omega_wheel, self.p.g_f, self.p.g_ice_min, self.p.g_ice_max)
        };
        // The EM's torque request (eq. 2.3 as a torque: the driver's signal times the machine's
        // torque rating): its propelling share, the mixed strategy's assist, regenerative
        // braking first (eq. 2.2: the friction brake takes the rest), and charging while the
        // ICE drives below SOC_target (or as the policy's split says).
        let t_scale = self.em_torque_scale();
        let assist = if self.strategy == Strategy::Mixed { (drive - self.assist_threshold(m.soc)).max(0.0) * (1.0 - w_em) } else { 0.0 };
        let t_drive = if em_drive_possible { (w_em * drive + assist).min(1.0) * t_scale } else { 0.0 };
        let p_chg = if !(ice_on && drive > 0.0) {
            0.0
        } else if policy && em_drive_possible {
            (-self.x.split.p_em).max(0.0)
        } else if (w_em == 0.0 || !em_drive_possible) && assist == 0.0 {
            self.p.p_charge * ((self.p.soc_target - m.soc) / SOC_FADE).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let t_charge = p_chg / m.omega_em.abs().max(1.0);
        let t_regen = brake * t_scale;
        // The EM clutch is open when the EM may neither propel, charge nor regenerate.
        c.clutch_em = em_speed_ok && (em_drive_possible || t_charge > 0.0 || (brake > 0.0 && m.i_charge_available > 0.0));
        let mut regen_taken = 0.0;
        if c.clutch_em {
            let t_req = t_drive - t_regen - t_charge + c.shaft_correction * t_scale;
            let em = self.command_em(c, t_req, w_em * drive + assist, brake, m);
            regen_taken = em.regen_taken;
            if t_drive > 0.0 && em.torque > 0.0 {
                c.mode = if ice_on && w_ice * drive > 0.0 { Mode::Both } else { Mode::Em };
            }
        } else {
            // Declutched, the machine spins on its own: the chopper holds it at zero current
            // (its back-EMF); a zero duty would short-circuit it and brake it on its own inertia.
            c.s_em = em_duty_for_torque(&self.p, 0.0, m).0;
            c.em_saturated = t_drive > 0.0;
        }
        if c.mode == Mode::Standstill && self.ice_propelling(c) && w_ice * drive > 0.0 {
            c.mode = Mode::Ice;
        }
        c.s_brake = (brake - regen_taken).clamp(0.0, 1.0);
        if brake > 0.0 && v > 0.0 {
            c.mode = Mode::Braking;
        }
        if c.v_demand <= 0.0 && v < STANDSTILL_SPEED {
            c.mode = Mode::Standstill;
        }
    }

    /// The EM torque per unit of the driver's signal [N·m]: its torque rating (or, without
    /// one, its current rating times k_em).
    pub(super) fn em_torque_scale(&self) -> f64 {
        if self.p.em.t_max > 0.0 { self.p.em.t_max } else { self.p.em.k * self.p.em.i_motor_max }.max(f64::MIN_POSITIVE)
    }
}
