//! The one-sample quasi-static plant that dynamic programming, ECMS and MPC evaluate: for a
//! demanded power and an EM power, the ICE power, brake power, fuel and SOC change.

use crate::model::LinearProblem;

/// A quasi-static plant on the sample grid. Powers in W, fuel in l, SOC as a fraction.
pub trait Plant {
    fn ts(&self) -> f64;
    /// Q_max U \[J\]: SOC changes by −T_s P_batt / capacity over a sample.
    fn energy_capacity(&self) -> f64;
    /// Allowed EM (mechanical) power range \[W\].
    fn p_em_range(&self) -> (f64, f64);
    fn p_ice_max(&self) -> f64;
    fn soc_range(&self) -> (f64, f64);
    /// Battery (internal, SOC-changing) power for an EM power \[W\].
    fn battery_power(&self, p_em: f64) -> f64;
    /// The EM power whose battery power is `p_batt` (inverse of [`Plant::battery_power`]),
    /// `None` outside the allowed range.
    fn em_for_battery_power(&self, p_batt: f64) -> Option<f64>;
    /// Fuel rate [l/s] at an ICE power ≥ 0 while the engine runs.
    fn fuel_rate(&self, p_ice: f64) -> f64;
    /// Whether the engine may stop (fuel 0) when P_ice = 0. The thesis's model: no, it idles.
    fn engine_can_stop(&self) -> bool;

    /// The EM power range at sample `k` of the demand (a plant whose EM limits depend on the
    /// sample, e.g. on the vehicle's speed, overrides the three `_at` methods).
    fn p_em_range_at(&self, _k: usize) -> (f64, f64) {
        self.p_em_range()
    }
    /// The ICE's power limit at sample `k` (a plant where the engine can deliver less at
    /// some samples, e.g. at launch, overrides it).
    fn p_ice_max_at(&self, _k: usize) -> f64 {
        self.p_ice_max()
    }
    /// [`Plant::battery_power`] at sample `k`.
    fn battery_power_at(&self, _k: usize, p_em: f64) -> f64 {
        self.battery_power(p_em)
    }
    /// [`Plant::em_for_battery_power`] at sample `k`.
    fn em_for_battery_power_at(&self, _k: usize, p_batt: f64) -> Option<f64> {
        self.em_for_battery_power(p_batt)
    }

    /// SOC change over one sample.
    fn dsoc(&self, p_em: f64) -> f64 {
        -self.ts() * self.battery_power(p_em) / self.energy_capacity()
    }

    /// One sample: (P_ice, P_brake, fuel \[l\]) for a demand and an EM power (eq. 4.1 with
    /// P_ice ≥ 0, P_brake ≤ 0), `None` if the ICE cannot supply the rest.
    fn step(&self, p_prop: f64, p_em: f64) -> Option<(f64, f64, f64)> {
        self.step_at(0, p_prop, p_em)
    }

    /// [`Plant::step`] at sample `k` (with the ICE limit of that sample).
    fn step_at(&self, k: usize, p_prop: f64, p_em: f64) -> Option<(f64, f64, f64)> {
        let rest = p_prop - p_em;
        let p_ice = rest.max(0.0);
        if p_ice > self.p_ice_max_at(k) * (1.0 + 1e-12) + 1e-9 {
            return None;
        }
        let fuel = if p_ice <= 0.0 && self.engine_can_stop() { 0.0 } else { self.ts() * self.fuel_rate(p_ice) };
        Some((p_ice, rest.min(0.0), fuel))
    }
}

impl Plant for LinearProblem {
    fn ts(&self) -> f64 {
        self.ts
    }
    fn energy_capacity(&self) -> f64 {
        self.energy_capacity
    }
    fn p_em_range(&self) -> (f64, f64) {
        (self.p_em_min, self.p_em_max)
    }
    fn p_ice_max(&self) -> f64 {
        self.p_ice_max
    }
    fn soc_range(&self) -> (f64, f64) {
        (self.soc_min, self.soc_max)
    }
    /// Eq. 4.3: the battery delivers P_em / η_em.
    fn battery_power(&self, p_em: f64) -> f64 {
        p_em / self.eta_em
    }
    fn em_for_battery_power(&self, p_batt: f64) -> Option<f64> {
        let p = p_batt * self.eta_em;
        let tol = 1e-9 * (self.p_em_max - self.p_em_min);
        (p >= self.p_em_min - tol && p <= self.p_em_max + tol).then_some(p.clamp(self.p_em_min, self.p_em_max))
    }
    fn fuel_rate(&self, p_ice: f64) -> f64 {
        self.psi0 + self.psi1 * p_ice
    }
    fn engine_can_stop(&self) -> bool {
        false
    }
}
