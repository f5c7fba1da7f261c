//! The quasi-static plant with the ElectricMachine FMU's own DC machine instead of a constant
//! η_em: eqs. 2.14–2.16 in steady state (di/dt = 0). In the parallel car the EM is geared to
//! the wheels, so its speed at each sample is known from the cycle:
//! ω = G_em G_f v̄ / r_w (the Driveline's defaults). With the current i:
//!
//! - shaft power P_em = k ω i (eq. 2.14: T = k i; k = k_eff(ω) with field weakening above the
//!   base speed),
//! - terminal power P_t = U_em i = (k ω + R i) i = P_em + R (P_em / k ω)² (eq. 2.15, di/dt = 0),
//! - the inverter's rated limits at the speed (current, torque, power, speed), and the
//!   chopper's U_em = k ω + R i ≤ U
//!   (duty ≤ 1: above the speed where the back-EMF reaches the battery voltage the EM cannot
//!   motor), and P_em = 0 at standstill (the EM turns with the wheels: no charging at rest) and
//!   where the Controller opens the EM clutch (at and above v_em_disengage, 70 km/h, thesis 3.3.1);
//! - the launch: the Controller drives on the EM alone while the CVT at G_ice_max cannot bring
//!   the engine to its operating-line speed for the power, so at each sample the ICE gives at
//!   most the line's power at the reachable speed G_ice_max G_f v̄ / r_w (none below ~8 km/h).
//!
//! The battery, SOC dynamics and fuel are those of [`AccurateModel`]. P_t(P_em) is convex, so
//! P_batt(P_em) stays convex per sample: the plant serves DP (through the per-sample `_at`
//! methods of [`Plant`]) and the exact SOCP (`convex::solve_interval_socp_machine`, one more
//! rotated cone per sample), hence the online MPC (`mpc::mpc_step_machine`). At the NEDC's
//! urban speeds the DC machine is far lossier than the constant η_em = 0.9 of
//! [`AccurateModel`] (motoring 40 A at 20 km/h: 0.70), at moderate speed and current it is
//! better (10 A at 50 km/h: 0.96); and it cannot charge at standstill, which the constant-η
//! model (and the thesis's linear problem) allow.

use crate::accurate::AccurateModel;
use crate::plant::Plant;
use hev_physics::controller::ControllerParameters;
use hev_physics::driveline::DrivelineParameters;
use hev_physics::electric_machine::ElectricMachineParameters;

/// The plant on one cycle's samples.
#[derive(Debug, Clone, PartialEq)]
pub struct MachinePlant {
    pub base: AccurateModel,
    /// The EM (the ElectricMachine's parameters): its field-weakened k_eff(ω) [V·s/rad], R_em
    /// \[Ω\] and the inverter's rated current limits at each speed.
    pub em: ElectricMachineParameters,
    /// EM speed per sample [rad/s]; 0 where the EM is not coupled (standstill, or declutched
    /// above `v_em_disengage`): no EM power there.
    pub omega: Vec<f64>,
    /// The ICE's power limit per sample \[W\]: the Controller launches on the EM while the CVT
    /// at `G_ice_max` cannot bring the engine to its operating-line speed for the power
    /// (G_ice_max G_f ω_wheel < ω_line(P_ice)), so the ICE gives at most the line's power at
    /// that reachable speed (nothing below about 8 km/h, the line's 1000 rpm at G_ice_max).
    pub p_ice_max: Vec<f64>,
}

impl MachinePlant {
    /// The defaults of the ElectricMachine and Driveline FMUs on samples of mean speed `v_mean`
    /// [m/s] (e.g. [`crate::model::PowerDemand::v_mean`]).
    /// The EM is declutched at and above the Controller's default `v_em_disengage`.
    pub fn new(base: AccurateModel, v_mean: &[f64]) -> Self {
        Self::for_controller(base, v_mean, &ControllerParameters::default())
    }

    /// The machine as a Controller with parameters `p` runs it: its EM (`p.em`: k_em, R_em,
    /// field weakening, ratings), and the EM clutch open at and above `v_em_disengage` (thesis
    /// 3.3.1: 70 km/h; the EM then gives and takes nothing).
    pub fn for_controller(base: AccurateModel, v_mean: &[f64], p: &ControllerParameters) -> Self {
        let d = DrivelineParameters::default();
        let gear = d.g_em * d.g_f / d.r_wheel;
        MachinePlant {
            em: p.em.clone(),
            omega: v_mean.iter().map(|&v| if v < p.v_em_disengage { gear * v.max(0.0) } else { 0.0 }).collect(),
            p_ice_max: v_mean.iter().map(|&v| base.line_power_at_speed(p.g_ice_max * p.g_f * v.max(0.0) / d.r_wheel)).collect(),
            base,
        }
    }

    /// The samples `[a, b)` as a plant of their own (an MPC window).
    pub fn window(&self, a: usize, b: usize) -> MachinePlant {
        let b = b.min(self.omega.len());
        let b_ice = b.min(self.p_ice_max.len());
        // field by field: only the window's samples are copied (this runs at every MPC step)
        MachinePlant {
            base: self.base.clone(),
            em: self.em.clone(),
            omega: self.omega[a.min(b)..b].to_vec(),
            p_ice_max: self.p_ice_max[a.min(b_ice)..b_ice].to_vec(),
        }
    }

    /// a_k = R / (k ω_k)² [1/W] of the copper loss R i² = a_k P_em², `None` at standstill.
    pub fn loss_coefficient(&self, k: usize) -> Option<f64> {
        let w = self.omega_at(k);
        (w > 1e-9).then(|| self.em.resistance / (self.em.k_eff(w) * w).powi(2))
    }

    /// The most propulsion power the ICE and the EM give together at sample k \[W\].
    pub fn max_propulsion_at(&self, k: usize) -> f64 {
        self.p_ice_max_at(k) + self.p_em_range_at(k).1
    }

    fn omega_at(&self, k: usize) -> f64 {
        self.omega.get(k).copied().unwrap_or(0.0)
    }

    /// The machine current range at sample k \[A\]: the inverter's rated limits at the speed,
    /// the voltage limit k_eff ω + R i ≤ U, and none at standstill.
    pub fn current_range(&self, k: usize) -> (f64, f64) {
        let w = self.omega_at(k);
        if w <= 1e-9 {
            return (0.0, 0.0);
        }
        let lim = self.em.current_limits(w);
        let hi = lim.positive.min((self.base.u - self.em.back_emf(w)) / self.em.resistance).max(0.0);
        (-lim.negative, hi)
    }

    /// Terminal power \[W\] for shaft power `p_em` at sample k (`None` outside the current range).
    pub fn terminal_power_at(&self, k: usize, p_em: f64) -> Option<f64> {
        let w = self.omega_at(k);
        let (lo, hi) = self.current_range(k);
        if w <= 1e-9 {
            return (p_em.abs() <= 1e-9).then_some(0.0);
        }
        let i = p_em / (self.em.k_eff(w) * w);
        (i >= lo * (1.0 + 1e-12) - 1e-12 && i <= hi * (1.0 + 1e-12) + 1e-12).then_some(p_em + self.em.resistance * i * i)
    }

    /// The shaft power whose terminal power is `p_t` (the root of P_em + a P_em² = P_t on the
    /// branch through 0), `None` outside the current range.
    pub fn shaft_power_for_terminal(&self, k: usize, p_t: f64) -> Option<f64> {
        let w = self.omega_at(k);
        if w <= 1e-9 {
            return (p_t.abs() <= 1e-9).then_some(0.0);
        }
        let a = self.em.resistance / (self.em.k_eff(w) * w).powi(2);
        let disc = 1.0 + 4.0 * a * p_t;
        if disc < 0.0 {
            return None;
        }
        let p_em = 2.0 * p_t / (1.0 + disc.sqrt());
        let i = p_em / (self.em.k_eff(w) * w);
        let (lo, hi) = self.current_range(k);
        (i >= lo * (1.0 + 1e-9) - 1e-9 && i <= hi * (1.0 + 1e-9) + 1e-9).then_some(p_em)
    }
}

impl Plant for MachinePlant {
    fn ts(&self) -> f64 {
        self.base.ts
    }
    fn energy_capacity(&self) -> f64 {
        self.base.energy_capacity_j()
    }
    /// The widest range over the samples (the battery's); per sample see `p_em_range_at`.
    fn p_em_range(&self) -> (f64, f64) {
        (0..self.omega.len()).map(|k| self.p_em_range_at(k)).fold((0.0, 0.0), |(a, b), (c, d)| (f64::min(a, c), f64::max(b, d)))
    }
    fn p_ice_max(&self) -> f64 {
        self.base.p_ice_max
    }
    fn soc_range(&self) -> (f64, f64) {
        (self.base.soc_min, self.base.soc_max)
    }
    fn battery_power(&self, p_em: f64) -> f64 {
        self.battery_power_at(0, p_em)
    }
    fn em_for_battery_power(&self, p_batt: f64) -> Option<f64> {
        self.em_for_battery_power_at(0, p_batt)
    }
    fn fuel_rate(&self, p_ice: f64) -> f64 {
        self.base.fuel_rate(p_ice)
    }
    fn engine_can_stop(&self) -> bool {
        self.base.engine_can_stop
    }

    fn p_ice_max_at(&self, k: usize) -> f64 {
        self.p_ice_max.get(k).copied().unwrap_or(self.base.p_ice_max)
    }
    fn p_em_range_at(&self, k: usize) -> (f64, f64) {
        let w = self.omega_at(k);
        let (lo, hi) = self.current_range(k);
        // also within what the battery's current limits allow at the terminals
        let (b_lo, b_hi) = battery_terminal_range(&self.base);
        let shaft = |i: f64, bound: f64| {
            let p = self.em.back_emf(w) * i;
            let pt = p + self.em.resistance * i * i;
            if (pt > bound && bound >= 0.0) || (pt < bound && bound < 0.0) { self.shaft_power_for_terminal(k, bound).unwrap_or(0.0) } else { p }
        };
        (shaft(lo, b_lo), shaft(hi, b_hi))
    }
    fn battery_power_at(&self, k: usize, p_em: f64) -> f64 {
        match self.terminal_power_at(k, p_em) {
            Some(p_t) => self.base.current(p_t).map_or(f64::INFINITY, |i| self.base.u * i),
            None => f64::INFINITY,
        }
    }
    fn em_for_battery_power_at(&self, k: usize, p_batt: f64) -> Option<f64> {
        let b = &self.base;
        let i = p_batt / b.u;
        if i > b.i_discharge_max * (1.0 + 1e-12) || i < -b.i_charge_max * (1.0 + 1e-12) {
            return None;
        }
        let r = if i >= 0.0 { b.r_discharge } else { b.r_charge };
        self.shaft_power_for_terminal(k, b.u * i - r * i * i)
    }
}

/// The terminal power range the battery's current limits allow [W] (U I − R I² at the limits).
fn battery_terminal_range(b: &AccurateModel) -> (f64, f64) {
    (-(b.u * b.i_charge_max + b.r_charge * b.i_charge_max.powi(2)), b.u * b.i_discharge_max - b.r_discharge * b.i_discharge_max.powi(2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hev_physics::electric_machine::{ElectricMachine, MachineInputs};

    fn plant(v: &[f64]) -> MachinePlant {
        // the thesis's Appendix A machine (the numbers of these tests are its own)
        let c = ControllerParameters { em: ElectricMachineParameters::appendix_a(), ..ControllerParameters::default() };
        MachinePlant::for_controller(AccurateModel::default_for(1.0).unwrap(), v, &c)
    }

    #[test]
    fn the_terminal_power_is_the_dc_machines_in_steady_state() {
        // independent: the ElectricMachine physics itself, stepped to steady state at a fixed
        // duty, gives (P_mech, P_elec); the plant maps the same P_mech to the same P_t
        let p = plant(&[10.0]);
        let w = p.omega[0];
        for s in [0.45, 0.6, 0.75] {
            let mut em = ElectricMachine::new(ElectricMachineParameters::appendix_a()).unwrap();
            let u = MachineInputs { s, u_batt: 273.6, omega: w, r_source: 0.0 };
            for _ in 0..2000 {
                em.step(&u, 1e-3);
            }
            let p_mech = em.mechanical_power(w);
            let p_el = em.applied(&u).voltage * em.current;
            let p_t = p.terminal_power_at(0, p_mech).unwrap();
            assert!((p_t - p_el).abs() < 1e-6 * p_el.abs().max(1.0), "S {s}: {p_t} vs {p_el}");
            let back = p.shaft_power_for_terminal(0, p_t).unwrap();
            assert!((back - p_mech).abs() < 1e-6 * p_mech.abs().max(1.0));
        }
    }

    #[test]
    fn the_ice_gives_nothing_at_launch_and_its_line_power_at_the_reachable_speed_above() {
        let p = plant(&[1.0, 3.0, 6.0, 25.0]);
        let c = ControllerParameters::default();
        let d = DrivelineParameters::default();
        // 1 m/s: G_ice_max G_f ω_wheel = 3.5 · 4.056 · 3.33 = 47 rad/s, below the line's lowest speed
        assert_eq!(p.p_ice_max_at(0), 0.0);
        // 3 and 6 m/s: the line's power at the reachable speed, growing with it
        let reach = |v: f64| c.g_ice_max * c.g_f * v / d.r_wheel;
        for (k, v) in [(1, 3.0), (2, 6.0)] {
            let pk = p.p_ice_max_at(k);
            assert!(pk > 0.0 && pk < p.base.p_ice_max, "{k}: {pk}");
            let line_speed = p.base.line_omega.eval(pk);
            assert!(line_speed <= reach(v) + 1e-6, "{line_speed} vs {}", reach(v));
        }
        assert!(p.p_ice_max_at(2) > p.p_ice_max_at(1));
        // 25 m/s: the whole line
        assert_eq!(p.p_ice_max_at(3), p.base.p_ice_max);
    }

    #[test]
    fn no_em_power_at_standstill_and_no_motoring_above_the_back_emf_speed() {
        let p = plant(&[0.0, 30.0, 5.0]);
        assert_eq!(p.p_em_range_at(0), (0.0, 0.0));
        assert_eq!(p.em_for_battery_power_at(0, 1e3), None);
        assert_eq!(p.em_for_battery_power_at(0, 0.0), Some(0.0));
        // 30 m/s (108 km/h): above v_em_disengage the EM is declutched
        assert_eq!(p.p_em_range_at(1), (0.0, 0.0));
        // 19 m/s (68 km/h), still coupled: k ω = 0.44 · 514 rad/s = 226 V; motoring is bound by
        // U_em = k ω + R i ≤ 273.6 V (67 A) and, first, by the battery's terminal power at 80 A
        let q = plant(&[19.0]);
        let (lo, hi) = q.p_em_range_at(0);
        let i_hi = hi / (q.em.k * q.omega[0]);
        let b = &q.base;
        let terminal_max = b.u * b.i_discharge_max - b.r_discharge * b.i_discharge_max.powi(2);
        assert!(lo < -10e3 && hi > 0.0 && i_hi <= (273.6 - q.em.k * q.omega[0]) / q.em.resistance, "{lo} {hi} {i_hi}");
        assert!((q.terminal_power_at(0, hi).unwrap() - terminal_max).abs() < 1e-6 * terminal_max);
        // 5 m/s (18 km/h): the current limits bound it, both ways, and the machine is lossy
        let (lo, hi) = p.p_em_range_at(2);
        assert!(lo < 0.0 && hi > 0.0);
        let eta_motor = hi / p.terminal_power_at(2, hi).unwrap();
        assert!(eta_motor > 0.5 && eta_motor < 0.8, "{eta_motor}");
        // the SOC-changing battery power grows faster than the shaft power (convex, increasing)
        let f = |x: f64| p.battery_power_at(2, x);
        assert!(f(0.5 * hi) > 0.5 * hi && f(hi) - f(0.5 * hi) > f(0.5 * hi) - f(0.0));
    }

    /// The terminal power exists only within the machine's current range: at either limit it
    /// is P_em + R i² (eq. 2.15 in steady state), a per cent past either none. At 10 m/s the
    /// machine's charging power peaks beyond its generating limit (k ω / (2R) = 84 A > 50 A),
    /// so both limits lie on the branch through 0 and the shaft power of their terminal power
    /// is the limit's own.
    #[test]
    fn the_terminal_power_is_defined_within_the_current_limits_only() {
        let p = plant(&[10.0]);
        let w = p.omega[0];
        let (i_lo, i_hi) = p.current_range(0);
        assert!(i_lo < 0.0 && i_hi > 0.0, "{i_lo} {i_hi}");
        let k = p.em.k_eff(w);
        assert!(k * w / (2.0 * p.em.resistance) > -i_lo, "the charging peak {} A", k * w / (2.0 * p.em.resistance));
        for i in [i_lo, i_hi] {
            let p_em = k * w * i;
            let p_t = p.terminal_power_at(0, p_em).unwrap();
            assert!((p_t - (p_em + p.em.resistance * i * i)).abs() < 1e-9 * p_em.abs(), "{i} A: {p_t} W");
            assert_eq!(p.terminal_power_at(0, 1.01 * p_em), None, "{} A", 1.01 * i);
            // and back: the shaft power of that terminal power is the limit's own
            let back = p.shaft_power_for_terminal(0, p_t).unwrap();
            assert!((back - p_em).abs() < 1e-9 * p_em.abs(), "{i} A: {back} W against {p_em} W");
        }
    }

    /// The plant's EM range is the widest over its samples: from the lowest lower limit to
    /// the highest upper one (at standstill the range is a point at 0).
    #[test]
    fn the_plants_em_range_is_the_widest_of_its_samples() {
        let p = plant(&[0.0, 3.0, 10.0, 19.0]);
        let ranges: Vec<(f64, f64)> = (0..4).map(|k| p.p_em_range_at(k)).collect();
        let lo = ranges.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        let hi = ranges.iter().map(|r| r.1).fold(f64::NEG_INFINITY, f64::max);
        assert!(lo < -1e3 && hi > 1e3, "{ranges:?}");
        assert_eq!(p.p_em_range(), (lo, hi));
    }
}
