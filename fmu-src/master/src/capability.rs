//! What a vehicle can give against what a cycle asks: the seconds of a drive cycle in which the
//! power the cycle demands at the wheels exceeds the most the vehicle's engines together can
//! deliver there, found from the demand alone, not from a run (so that no run's control can
//! hide or cause them). A car that misses the trace in those seconds meets a limit of its
//! hardware; a miss anywhere else is its control's.
//!
//! Both sides are bounds, so that a listed second is beyond the car for certain:
//! - the demand is a lower bound: the road load of the Driveline (eqs. 2.18–2.27 on level road:
//!   m a + m g C_rr + F1 v + ½ ρ C_d A v²) with the vehicle's mass alone (no rotating inertia),
//!   the cycle's speed linear between its points as the driver's demand is;
//! - what the car gives is an upper bound, in steady state, losses only where they bound the
//!   power: the engine at full throttle (its steady state, eqs. 2.4–2.13) at any speed its
//!   gearing allows between its lowest running speed and the top of its map (6000 rpm,
//!   `hev_physics::engine::default_map_speeds`), or slipping its clutch below that with its
//!   largest torque; the electric machine within its ratings (torque, power, current with field
//!   weakening, speed) and what the battery gives at its discharge limit at the start SOC
//!   (OCV less the internal drop, 2.17), less the machine's copper loss (2.14–2.15). The series
//!   car's traction motor is fed by the battery and the generator: the most the generator gives
//!   the DC bus, its shaft power within its ratings and the engine's full throttle less its own
//!   copper loss, at the best genset speed.
//!
//! A car behind the cycle after such a second catches up with what it has left; while it is
//! behind and delivers its full power (the power its recorded speed asks of the road load, the
//! lower bound above, within `FULL_POWER_MARGIN` of the upper bound), its speed error is still
//! its hardware's.
//!
//! The plant's parameters are the vehicle's defaults ([`crate::monolithic::Plant`]); overrides of
//! the plant are not applied (the summary says so).

use crate::monolithic::Plant;
use crate::vehicle::{Topology, VehicleConfig};
use hev_physics::battery::{Battery, NIMH_MODULE_OCV_CSV, read_ocv_csv};
use hev_physics::electric_machine::ElectricMachineParameters;
use hev_physics::engine::{EngineParameters, rpm, steady_state};

/// The top of the engine's map and optimal line [rad/s].
pub fn engine_speed_max() -> f64 {
    rpm(6000.0)
}

/// One second (one segment between two points) of the cycle beyond the car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortfall {
    /// The segment [t0, t1] \[s\].
    pub t0: f64,
    pub t1: f64,
    /// The power the cycle asks at the wheels and the most the car gives there \[W\] (at the
    /// end of the segment where the shortfall is larger).
    pub demand_w: f64,
    pub available_w: f64,
}

/// The vehicle's bounds, evaluated at a speed.
#[derive(Debug, Clone)]
pub struct Capability {
    topology: Topology,
    plant: Plant,
    /// What the battery gives at its discharge limit [W].
    battery_w: f64,
    /// The series car: the most its generator gives the DC bus [W] (0 for the other cars).
    generator_w: f64,
    /// The engine's largest full-throttle torque over its running range, at most the clutch's
    /// capacity (what a slipping clutch passes) \[N m\]: the same at every speed, found once.
    engine_t_max: f64,
}

impl Capability {
    pub fn new(cfg: &VehicleConfig) -> Result<Capability, String> {
        let plant = Plant::of(&VehicleConfig { overrides: Vec::new(), ..cfg.clone() })?;
        let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in NiMH curve")?;
        let battery = Battery::new(plant.battery.clone(), ocv)?;
        let i = plant.battery.i_discharge_max;
        let battery_w = if cfg.topology.has_battery() { (battery.ocv() - battery.resistance(i) * i) * i } else { 0.0 };
        let e: &EngineParameters = &plant.engine;
        let (lo, hi) = (e.omega_min, engine_speed_max());
        let engine_t_max = (0..=100)
            .map(|k| steady_state(e, lo + (hi - lo) * f64::from(k) / 100.0, 1.0).torque)
            .fold(0.0, f64::max)
            .min(plant.driveline.t_clutch_max);
        let generator_w = if cfg.topology == Topology::Series { generator_bus_w(&plant.generator, &plant.engine) } else { 0.0 };
        Ok(Capability { topology: cfg.topology, plant, battery_w: battery_w.max(0.0), generator_w, engine_t_max })
    }

    /// The least force the cycle asks at the wheels at speed `v` [m/s] with acceleration `a`
    /// [m/s²] \[N\].
    pub fn demand_force(&self, v: f64, a: f64) -> f64 {
        let d = &self.plant.driveline;
        let rolling = if v > 0.0 { d.mass * d.g * d.c_rr } else { 0.0 };
        d.mass * a + rolling + d.f1 * v + 0.5 * d.rho_air * d.c_d * d.area * v * v
    }

    /// The most the engine gives at the wheels at speed `v` through any of `ratios` (overall,
    /// engine speed per wheel speed) [W].
    fn engine_w(&self, v: f64, ratios: &[f64]) -> f64 {
        let e: &EngineParameters = &self.plant.engine;
        let omega_wheel = v / self.plant.driveline.r_wheel;
        let (lo, hi) = (e.omega_min, engine_speed_max());
        let t_max = self.engine_t_max;
        ratios
            .iter()
            .map(|&g| {
                let omega = g * omega_wheel;
                if omega > hi {
                    0.0
                } else if omega >= lo {
                    steady_state(e, omega, 1.0).power.max(0.0)
                } else {
                    // the clutch slips: the engine above its lowest speed, its torque through
                    t_max * omega
                }
            })
            .fold(0.0, f64::max)
    }

    /// The most an electric machine gives at its shaft at `omega` [rad/s] fed with at most
    /// `supply_w` [W].
    fn machine_w(m: &ElectricMachineParameters, omega: f64, supply_w: f64) -> f64 {
        let omega = omega.abs();
        if omega <= 0.0 || (m.omega_max > 0.0 && omega > m.omega_max) {
            return 0.0;
        }
        let k_eff = if m.omega_base > 0.0 { m.k * (m.omega_base / omega).min(1.0) } else { m.k };
        let mut p = k_eff * m.i_motor_max * omega;
        if m.t_max > 0.0 {
            p = p.min(m.t_max * omega);
        }
        if m.p_max > 0.0 {
            p = p.min(m.p_max);
        }
        // The supply feeds the shaft power and the copper loss: R (P / (k_eff ω))² + P = supply.
        let c = m.resistance / (k_eff * omega).powi(2);
        let from_supply = if c > 0.0 { ((1.0 + 4.0 * c * supply_w).sqrt() - 1.0) / (2.0 * c) } else { supply_w };
        p.min(from_supply.max(0.0))
    }

    /// The most the car gives at the wheels at speed `v` [m/s] \[W\].
    pub fn available_w(&self, v: f64) -> f64 {
        let d = &self.plant.driveline;
        let omega_wheel = v / d.r_wheel;
        match self.topology {
            Topology::Conventional => {
                let ratios: Vec<f64> = d.gear_ratios.iter().map(|g| g * d.g_f).collect();
                self.engine_w(v, &ratios)
            }
            Topology::Parallel => {
                // the CVT's range, G_ice from the Controller's limits (its defaults)
                let c = hev_physics::controller::ControllerParameters::default();
                let ratios: Vec<f64> = (0..=50).map(|k| (c.g_ice_min + (c.g_ice_max - c.g_ice_min) * f64::from(k) / 50.0) * d.g_f).collect();
                self.engine_w(v, &ratios) + Self::machine_w(&self.plant.traction, d.g_em * d.g_f * omega_wheel, self.battery_w)
            }
            Topology::Series => Self::machine_w(&self.plant.traction, d.g_em * d.g_f * omega_wheel, self.battery_w + self.generator_w),
        }
    }

    /// The segments of the cycle `points` (time \[s\], speed [m/s]) beyond the car.
    pub fn shortfalls(&self, points: &[(f64, f64)]) -> Vec<Shortfall> {
        // (once per point: a point ends one segment and starts the next; once per speed, as a
        // function of it alone: a cycle holds its speeds, NEDC has 147 in its 1181 points)
        let mut by_speed = std::collections::HashMap::new();
        let available: Vec<f64> = points.iter().map(|p| *by_speed.entry(p.1.to_bits()).or_insert_with(|| self.available_w(p.1))).collect();
        points
            .windows(2)
            .zip(available.windows(2))
            .filter_map(|(w, available)| {
                let ((t0, v0), (t1, v1)) = (w[0], w[1]);
                if t1 <= t0 {
                    return None;
                }
                let a = (v1 - v0) / (t1 - t0);
                [(v0, available[0]), (v1, available[1])]
                    .into_iter()
                    .map(|(v, available_w)| (self.demand_force(v, a) * v, available_w))
                    .filter(|(demand, available)| demand > available)
                    .max_by(|x, y| (x.0 - x.1).total_cmp(&(y.0 - y.1)))
                    .map(|(demand_w, available_w)| Shortfall { t0, t1, demand_w, available_w })
            })
            .collect()
    }
}

/// The most a generator on the engine's crankshaft gives the DC bus [W]: over the engine's
/// running speeds, its shaft power (within its torque, current with field weakening, power and
/// speed ratings, and the engine's full-throttle power, eqs. 2.4–2.13) less its copper loss
/// R i² (2.14–2.15). (The sized generator: 36 kW at its shaft at 240 A, 30.2 kW to the bus.)
fn generator_bus_w(g: &ElectricMachineParameters, e: &EngineParameters) -> f64 {
    let (lo, hi) = (e.omega_min, if g.omega_max > 0.0 { engine_speed_max().min(g.omega_max) } else { engine_speed_max() });
    (0..=200)
        .map(|k| {
            let omega = lo + (hi - lo) * f64::from(k) / 200.0;
            let k_eff = if g.omega_base > 0.0 { g.k * (g.omega_base / omega).min(1.0) } else { g.k };
            let mut p = (k_eff * g.i_generator_max * omega).min(steady_state(e, omega, 1.0).power.max(0.0));
            if g.t_max > 0.0 {
                p = p.min(g.t_max * omega);
            }
            if g.p_max > 0.0 {
                p = p.min(g.p_max);
            }
            if k_eff * omega <= 0.0 {
                return 0.0;
            }
            let i = p / (k_eff * omega);
            p - g.resistance * i * i
        })
        .fold(0.0, f64::max)
}

/// After a second beyond the car, the car is given this long to catch up before a speed error
/// counts as its control's \[s\].
pub const CATCH_UP_MARGIN: f64 = 3.0;

/// After that margin, a car still behind the cycle counts as catching up at its full power
/// while the power its recorded speed asks of the road load (a lower bound of what its engines
/// give) is at least this fraction short of what the car gives at most there (an upper bound):
/// 3 %. (The series car catching up after US06's 138–143 s delivers 42.0 kW of its 42.3 kW.)
pub const FULL_POWER_MARGIN: f64 = 0.03;

/// The plant components whose overrides the capability does not apply.
const PLANT: [&str; 5] = ["engine", "driveline", "em", "battery", "generator"];

/// A run's speed error against what its car can give.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Beyond {
    /// Not computed (the reason).
    NotComputed(String),
    /// The seconds of the simulated cycle beyond the car, as ranges ("" for none) and in all
    /// \[s\], the seconds after them (and `CATCH_UP_MARGIN`) in which the car caught up at its
    /// full power \[s\], the largest speed error outside all of them [km/h], and where the
    /// parallel car's EM alone is short of the demand (see [`EmAlone`]).
    Computed { ranges: String, seconds: f64, catching_up_s: f64, speed_error_max_kmh: f64, em_alone: Option<EmAlone> },
    #[default]
    NotAvailable,
}

impl Beyond {
    /// The seconds of the cycle `points` (to `end` \[s\]) beyond the vehicle `cfg`, and the
    /// largest speed error of the recorded run (times `t`, speed `v`, demand `vd`, [m/s])
    /// outside them.
    pub fn of_run(cfg: &VehicleConfig, points: &[(f64, f64)], end: f64, t: &[f64], v: &[f64], vd: &[f64]) -> Beyond {
        if let Some((c, n, _)) = cfg.overrides.iter().find(|(c, _, _)| PLANT.contains(&c.as_str())) {
            return Beyond::NotComputed(format!("the plant is overridden ({c}.{n})"));
        }
        let cap = match Capability::new(cfg) {
            Ok(c) => c,
            Err(e) => return Beyond::NotComputed(e),
        };
        let points: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 <= end + 1e-9).collect();
        let mut s = cap.shortfalls(&points);
        // A cycle that starts faster than the car (a user's cycle cut from a longer drive): the
        // step at the start is an acceleration no car gives; its first second counts as beyond.
        if let (Some(&t0), Some(&v0), Some(&vd0)) = (t.first(), v.first(), vd.first())
            && vd0 - v0 > crate::trace::SPEED_TOLERANCE
        {
            s.insert(0, Shortfall { t0, t1: t0 + 1.0, demand_w: f64::INFINITY, available_w: cap.available_w(vd0) });
        }
        // Each recorded point: within a shortfall (and the margin after it), or catching up at
        // full power straight after one (behind, at its full power, as at the point before).
        let n = t.len().min(v.len()).min(vd.len());
        let mut excluded = vec![false; n];
        let mut catching_up_s = 0.0;
        for i in 0..n {
            excluded[i] = near_shortfall(&s, t[i], CATCH_UP_MARGIN);
            if !excluded[i] && i > 0 && excluded[i - 1] && v[i] < vd[i] && cap.at_full_power(t, v, i) {
                excluded[i] = true;
                catching_up_s += t[i] - t[i - 1];
            }
        }
        let max = (0..n).filter(|&i| !excluded[i]).map(|i| ((v[i] - vd[i]) * 3.6).abs()).fold(0.0, f64::max);
        let em_alone = EmAlone::of(cfg, &cap, &points);
        Beyond::Computed { ranges: ranges(&s), seconds: s.iter().map(|x| x.t1 - x.t0).sum::<f64>() + 0.0, catching_up_s, speed_error_max_kmh: max, em_alone }
    }
}

impl Capability {
    /// Does the car at the recorded point `i` (times `t`, speeds `v` [m/s]) deliver its full
    /// power: the road load of its recorded speed and acceleration (central difference) within
    /// `FULL_POWER_MARGIN` of the most it gives at that speed?
    fn at_full_power(&self, t: &[f64], v: &[f64], i: usize) -> bool {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(v.len() - 1));
        if b <= a || t[b] <= t[a] || v[i] <= 0.0 {
            return false;
        }
        let accel = (v[b] - v[a]) / (t[b] - t[a]);
        let delivered = self.demand_force(v[i], accel) * v[i];
        let available = self.available_w(v[i]);
        available > 0.0 && delivered >= (1.0 - FULL_POWER_MARGIN) * available
    }
}

/// What the speed error outside the seconds beyond the car leaves out after them, for a
/// summary: `CATCH_UP_MARGIN`, and the seconds the car caught up at its full power.
pub fn catch_up_text(catching_up_s: f64) -> String {
    if catching_up_s > 0.0 {
        format!("{CATCH_UP_MARGIN} s after, and {catching_up_s:.1} s more in which the car caught up at its full power")
    } else {
        format!("{CATCH_UP_MARGIN} s after")
    }
}

/// Where the parallel car's EM alone cannot give what the cycle asks although the car could:
/// below `v_em_limit`, where the excluding and mixed strategies give the EM the whole demand, the
/// machine within its ratings (its torque k_em × I_motor_max at low speed: 35 N·m for Appendix
/// A's machine) and the battery's discharge limit. There the car falls behind until the ICE
/// joins (the Controller's catch-up, `v_behind`): what gives way is the trace, not the car.
#[derive(Debug, Clone, PartialEq)]
pub struct EmAlone {
    pub ranges: String,
    pub seconds: f64,
    /// The EM's most torque at its shaft [N·m] and the speed below which it drives alone [km/h].
    pub torque_nm: f64,
    pub v_limit_kmh: f64,
}

impl EmAlone {
    fn of(cfg: &VehicleConfig, cap: &Capability, points: &[(f64, f64)]) -> Option<EmAlone> {
        let strategy = hev_physics::controller::Strategy::from_name(&cfg.strategy).ok()?;
        if cfg.topology != Topology::Parallel || !matches!(strategy, hev_physics::controller::Strategy::Excluding | hev_physics::controller::Strategy::Mixed) {
            return None;
        }
        let system = cfg.system();
        let v_limit = match system.component("controller").and_then(|c| c.parameters.iter().find(|(n, _)| n == "v_em_limit")).map(|(_, v)| v) {
            Some(cosim::ssp::Value::Real(x)) => *x,
            _ => hev_physics::controller::ControllerParameters::default().v_em_limit,
        };
        let (d, m) = (&cap.plant.driveline, &cap.plant.traction);
        let s: Vec<Shortfall> = points
            .windows(2)
            .filter_map(|w| {
                let ((t0, v0), (t1, v1)) = (w[0], w[1]);
                if t1 <= t0 || v1 >= v_limit {
                    return None;
                }
                let demand_w = cap.demand_force(v1, (v1 - v0) / (t1 - t0)) * v1;
                let available_w = Capability::machine_w(m, d.g_em * d.g_f * v1 / d.r_wheel, cap.battery_w);
                (demand_w > available_w).then_some(Shortfall { t0, t1, demand_w, available_w })
            })
            .collect();
        let torque_nm = if m.t_max > 0.0 { (m.k * m.i_motor_max).min(m.t_max) } else { m.k * m.i_motor_max };
        (!s.is_empty()).then(|| EmAlone { ranges: ranges(&s), seconds: s.iter().map(|x| x.t1 - x.t0).sum(), torque_nm, v_limit_kmh: v_limit * 3.6 })
    }
}

/// Is time `t` within `margin` \[s\] after a shortfall (the car catches up after it)?
pub fn near_shortfall(shortfalls: &[Shortfall], t: f64, margin: f64) -> bool {
    shortfalls.iter().any(|s| t >= s.t0 && t <= s.t1 + margin)
}

/// The shortfalls as "t0–t1" ranges, merged where they touch, for a summary line.
pub fn ranges(shortfalls: &[Shortfall]) -> String {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for s in shortfalls {
        match out.last_mut() {
            Some(last) if s.t0 <= last.1 + 1e-9 => last.1 = s.t1,
            _ => out.push((s.t0, s.t1)),
        }
    }
    out.iter().map(|(a, b)| format!("{a:.0}–{b:.0}")).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::vehicle::Machines;

    fn car(t: Topology) -> Capability {
        Capability::new(&VehicleConfig { machines: Machines::Sized, ..VehicleConfig::new(t) }).unwrap()
    }

    #[test]
    fn demand_is_the_road_load_by_hand() {
        let c = car(Topology::Parallel);
        let d = DrivelineDefaults::get();
        // 20 m/s, 1 m/s²: m a + m g C_rr + ½ ρ C_d A v²
        let by_hand = d.0 * 1.0 + d.0 * 9.81 * d.1 + 0.5 * 1.2 * d.2 * d.3 * 400.0;
        assert!((c.demand_force(20.0, 1.0) - by_hand).abs() < 1e-9 * by_hand);
        // standing still, no rolling resistance
        assert_eq!(c.demand_force(0.0, 0.0), 0.0);
    }

    /// (mass, C_rr, C_d, A) of the Driveline's defaults.
    struct DrivelineDefaults;
    impl DrivelineDefaults {
        fn get() -> (f64, f64, f64, f64) {
            let d = hev_physics::driveline::DrivelineParameters::default();
            (d.mass, d.c_rr, d.c_d, d.area)
        }
    }

    #[test]
    fn the_machine_bound_is_its_rating_or_its_supply() {
        let m = ElectricMachineParameters::named("parallel_em").unwrap();
        // Unlimited supply: the lower of T_max ω and P_max.
        let w = 50.0;
        assert!((Capability::machine_w(&m, w, 1e12) - (m.t_max * w).min(m.p_max)).abs() < 1e-6);
        // Above its speed rating: nothing.
        assert_eq!(Capability::machine_w(&m, 1.01 * m.omega_max, 1e12), 0.0);
        // Supply-limited: the shaft power plus the copper loss R i² is the supply.
        let (w, s) = (300.0, 10_000.0);
        let p = Capability::machine_w(&m, w, s);
        let k_eff = m.k * (m.omega_base / w).min(1.0);
        let i = p / (k_eff * w);
        assert!(p < m.p_max && (p + m.resistance * i * i - s).abs() < 1e-6 * s, "p {p}");
    }

    /// A power rating caps the shaft power: k i_max ω = 0.5 · 100 · 100 = 5 kW, P_max 3 kW
    /// (no torque or speed rating, no field weakening, no copper loss).
    #[test]
    fn the_power_rating_caps_the_machine() {
        let m = ElectricMachineParameters { resistance: 0.0, k: 0.5, i_motor_max: 100.0, omega_base: 0.0, t_max: 0.0, p_max: 3000.0, omega_max: 0.0, ..ElectricMachineParameters::default() };
        assert!((Capability::machine_w(&m, 100.0, 1e12) - 3000.0).abs() < 1e-9);
        // without the rating: 5 kW
        assert!((Capability::machine_w(&ElectricMachineParameters { p_max: 0.0, ..m }, 100.0, 1e12) - 5000.0).abs() < 1e-9);
    }

    #[test]
    fn a_gentle_cycle_is_within_every_car_and_a_200_kmh_one_beyond() {
        let gentle: Vec<(f64, f64)> = (0..=60).map(|k| (f64::from(k), (f64::from(k) * 0.5).min(15.0))).collect();
        let fast = [(0.0, 200.0 / 3.6), (1.0, 200.0 / 3.6)];
        for t in [Topology::Parallel, Topology::Series, Topology::Conventional] {
            let c = car(t);
            assert!(c.shortfalls(&gentle).is_empty(), "{t:?}: {:?}", c.shortfalls(&gentle));
            let s = c.shortfalls(&fast);
            assert_eq!(s.len(), 1, "{t:?}");
            assert!(s[0].demand_w > s[0].available_w);
        }
    }

    /// A cycle that starts at 36 km/h with the car standing: the first second is beyond the
    /// car (its miss there is no control's), the speed error after it (and the catch-up margin)
    /// is what the run's control makes of the rest.
    #[test]
    fn a_cycle_that_starts_faster_than_the_car_is_beyond_it_at_the_start() {
        let cfg = VehicleConfig::new(Topology::Parallel);
        let points = [(0.0, 10.0), (60.0, 10.0)];
        let t: Vec<f64> = (0..=60).map(f64::from).collect();
        let v: Vec<f64> = t.iter().map(|&t| if t < 3.0 { t * 3.0 } else { 10.0 + if t == 30.0 { 0.5 } else { 0.0 } }).collect();
        let vd = vec![10.0; t.len()];
        match Beyond::of_run(&cfg, &points, 60.0, &t, &v, &vd) {
            Beyond::Computed { ranges, seconds, speed_error_max_kmh, .. } => {
                assert_eq!((ranges.as_str(), seconds), ("0–1", 1.0));
                assert!((speed_error_max_kmh - 1.8).abs() < 1e-9, "{speed_error_max_kmh}");
            }
            other => panic!("{other:?}"),
        }
        // starting with the cycle: nothing beyond the car, the start's error counts
        let v0: Vec<f64> = vec![10.0; t.len()];
        match Beyond::of_run(&cfg, &points, 60.0, &t, &v0, &vd) {
            Beyond::Computed { seconds, .. } => assert_eq!(seconds, 0.0),
            other => panic!("{other:?}"),
        }
    }

    /// The sized generator at its corner and above: 36 kW at its shaft at 240 A (k_eff ω =
    /// 0.66 × 227.3 = 150 V), less R i² = 0.1 × 240² = 5.76 kW: 30.24 kW to the bus (the
    /// genset's electric power measured at its boost point on US06).
    #[test]
    fn the_series_generator_gives_the_bus_its_shaft_rating_less_its_copper_loss() {
        let c = car(Topology::Series);
        assert!((c.generator_w - 30_240.0).abs() < 1.0, "{}", c.generator_w);
        assert_eq!(car(Topology::Parallel).generator_w, 0.0);
    }

    /// The series car behind a cycle at 20 m/s from a standstill (its first second beyond the
    /// car, a step no car follows): accelerating at its full power (the road load of its speed
    /// equal to what it gives at most, Euler at 1 ms), it is still catching up after the catch-up
    /// margin, and its error there is its hardware's; at 90 % of that power the same error is
    /// its control's.
    #[test]
    fn a_car_catching_up_at_its_full_power_is_beyond_it_until_it_has_caught_up() {
        let cfg = VehicleConfig { machines: Machines::Sized, ..VehicleConfig::new(Topology::Series) };
        let c = Capability::new(&cfg).unwrap();
        let points = [(0.0, 20.0), (30.0, 20.0)];
        let run = |share: f64| {
            let (mut t, mut v) = (vec![0.0], vec![0.0]);
            let mut x: f64 = 0.0;
            for k in 1..=30_000 {
                // a = (P / v − road load at a = 0) / m, the power from a small speed on
                let p = share * c.available_w(x.max(0.5));
                let a = ((p / x.max(0.5) - c.demand_force(x, 0.0)) / c.plant.driveline.mass).max(0.0);
                x = (x + a * 1e-3).min(20.0);
                if k % 100 == 0 {
                    t.push(f64::from(k) * 1e-3);
                    v.push(x);
                }
            }
            let vd = vec![20.0; t.len()];
            match Beyond::of_run(&cfg, &points, 30.0, &t, &v, &vd) {
                Beyond::Computed { seconds, catching_up_s, speed_error_max_kmh, .. } => (seconds, catching_up_s, speed_error_max_kmh, v),
                other => panic!("{other:?}"),
            }
        };
        let (seconds, catching_up_s, max, v) = run(1.0);
        // 4 s after the start (the second beyond and the margin) it is still well behind
        assert!(v[40] < 15.0, "{}", v[40]);
        assert_eq!(seconds, 1.0);
        assert!(catching_up_s > 1.0 && max < 0.5, "{catching_up_s} s, {max} km/h");
        let (_, catching_up_s, max, v) = run(0.9);
        assert!(v[40] < 15.0);
        assert_eq!(catching_up_s, 0.0);
        assert!(max >= 3.6 * (20.0 - v[41]) - 1e-9, "{max} km/h: the error just after the margin");
    }

    #[test]
    fn the_parallel_car_gives_more_than_its_engine_alone_below_the_ems_speed_limit() {
        let p = car(Topology::Parallel);
        let v = 10.0;
        let em = Capability::machine_w(&p.plant.traction, p.plant.driveline.g_em * p.plant.driveline.g_f * v / p.plant.driveline.r_wheel, p.battery_w);
        let engine = p.engine_w(v, &[p.plant.driveline.g_f * 3.5]);
        assert!(em > 10_000.0 && engine > 10_000.0, "{em} {engine}");
        assert!(p.available_w(v) >= em + engine - 1e-6);
        // the battery at its discharge limit: OCV 38 modules at SOC 0.6 less the drop, ~21 kW
        assert!((15_000.0..30_000.0).contains(&p.battery_w), "{}", p.battery_w);
    }

    #[test]
    fn ranges_merge_touching_seconds() {
        let s = |t0: f64| Shortfall { t0, t1: t0 + 1.0, demand_w: 1.0, available_w: 0.0 };
        assert_eq!(ranges(&[s(3.0), s(4.0), s(9.0)]), "3–5, 9–10");
        assert!(near_shortfall(&[s(3.0)], 5.5, 2.0) && !near_shortfall(&[s(3.0)], 6.5, 2.0));
    }
}
