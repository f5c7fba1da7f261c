//! The online policies of the Controller FMU (thesis chapter 5): ECMS and receding-horizon MPC as
//! [`hev_physics::controller::PowerSplitPolicy`], on the accurate convex model
//! ([`AccurateModel`], 1 s samples) and the quasi-static demand of the drive cycle (eq. 4.2,
//! [`PowerDemand`], the Driveline's road load). The Controller's driver PI (eqs. 2.1–2.3)
//! tracks the speed; the policy only shares the power between the engines.
//!
//! Both are pure functions of (t, SOC): nothing to serialize, rebuilt deterministically from
//! the cycle and the parameters.

use crate::convex::{AccurateModel, BatteryForm};
use crate::ecms::{ecms_split, Ecms};
use crate::model::{PowerDemand, Split, SplitBounds, Vehicle};
use crate::machine::MachinePlant;
use crate::mpc::{mpc_step_accurate, mpc_step_machine};
use hev_physics::controller::{ControllerParameters, PolicySplit, PowerSplitPolicy, Strategy};
use hev_physics::cycle::DriveCycle;

/// Which policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// ECMS with SOC feedback s = s0 + k_p (SOC_ref − SOC).
    Ecms { s0: f64, k_p: f64 },
    /// MPC over the next `horizon` samples, SOC back to SOC_ref at the window's end.
    Mpc { horizon: usize },
}

/// An online policy on a drive cycle.
#[derive(Debug, Clone)]
pub struct OnlinePolicy {
    pub kind: Kind,
    pub demand: PowerDemand,
    /// Start time of the cycle \[s\] (sample k covers [t0 + k T_s, t0 + (k+1) T_s]).
    pub t0: f64,
    pub soc_ref: f64,
    ecms: Ecms<AccurateModel>,
    /// MPC: plan on the ElectricMachine's DC machine at each sample's speed instead of the
    /// constant η_em ([`OnlinePolicy::with_dc_machine`]).
    machine: Option<MachinePlant>,
}

impl OnlinePolicy {
    /// The policy on `cycle` with 1 s samples.
    pub fn new(kind: Kind, cycle: &DriveCycle, soc_ref: f64) -> Result<Self, String> {
        let plant = AccurateModel::default_for(1.0)?;
        // What the powertrain cannot deliver is not planned for (the driver PI falls behind).
        // (0.1 % below the bound, see `with_dc_machine`)
        let (demand, _, _) = PowerDemand::from_cycle(cycle, &Vehicle::default(), 1.0)?.clipped(plant.max_propulsion_power() * (1.0 - 1e-3));
        let mut ecms = Ecms::new(plant);
        ecms.soc_ref = soc_ref;
        if let Kind::Ecms { s0, k_p } = kind {
            ecms.s0 = s0;
            ecms.k_p = k_p;
        }
        if kind == (Kind::Mpc { horizon: 0 }) {
            return Err("the MPC horizon must be at least one sample".into());
        }
        Ok(OnlinePolicy { kind, demand, t0: cycle.start_time(), soc_ref, ecms, machine: None })
    }

    /// The MPC on the DC machine as the Controller with parameters `p` runs it
    /// (`machine::MachinePlant::for_controller`: its k_em, R_em, v_em_disengage): the demand is
    /// clipped, per sample, to what the ICE and the EM at that speed can deliver.
    pub fn with_dc_machine(mut self, p: &ControllerParameters) -> Self {
        let mp = MachinePlant::for_controller(self.ecms.plant.clone(), &self.demand.v_mean, p);
        // 0.1 % (at least 50 W) below the bound: a demand exactly at it leaves the convex
        // program a feasible set without interior (one point), which the interior-point
        // solver may call infeasible
        self.demand = self.demand.clipped_by(|k| {
            let max = mp.max_propulsion_at(k);
            (max - (1e-3 * max).max(50.0)).max(0.0)
        }).0;
        self.machine = Some(mp);
        self
    }

    /// The sample at time t (None past the cycle's end).
    fn sample(&self, t: f64) -> Option<usize> {
        let k = ((t - self.t0) / self.demand.ts + 1e-9).floor();
        if k < 0.0 {
            return Some(0);
        }
        let k = k as usize;
        (k < self.demand.p_prop.len()).then_some(k)
    }
}

impl PowerSplitPolicy for OnlinePolicy {
    fn split(&self, t: f64, soc: f64) -> Result<PolicySplit, String> {
        let Some(k) = self.sample(t) else {
            return Ok(PolicySplit::default()); // after the cycle: standstill
        };
        let p = self.demand.p_prop[k];
        match self.kind {
            Kind::Ecms { .. } => {
                let start = std::time::Instant::now();
                let u = ecms_split(p, soc, &self.ecms);
                Ok(PolicySplit { p_demand: p, p_ice: u.p_ice, p_em: u.p_em, solve_seconds: start.elapsed().as_secs_f64() })
            }
            Kind::Mpc { horizon } => {
                let end = (k + horizon).min(self.demand.p_prop.len());
                let soc_m = soc.clamp(0.0, 1.0);
                let ahead = &self.demand.p_prop[k..end];
                let (u, seconds) = match &self.machine {
                    Some(mp) => mpc_step_machine(mp, k, ahead, soc_m, self.soc_ref),
                    None => mpc_step_accurate(&self.ecms.plant, ahead, soc_m, self.soc_ref, BatteryForm::Cone),
                }
                .map_err(|e| format!("MPC at t = {t} s (SOC {soc:.4}): {e}"))?;
                Ok(PolicySplit { p_demand: p, p_ice: u.p_ice, p_em: u.p_em, solve_seconds: seconds })
            }
        }
    }
}

/// A precomputed split replayed against time (strategy `replay`, the validation of thesis
/// 4.4.4): sample k of the schedule holds over [t0 + k T_s, t0 + (k+1) T_s]; the measured SOC is
/// not used (open loop, as in the thesis). After the schedule's end: no power.
#[derive(Debug, Clone)]
pub struct SchedulePolicy {
    pub schedule: Split,
    /// Time of the schedule's first sample \[s\] (the cycle's start).
    pub t0: f64,
}

impl SchedulePolicy {
    /// The schedule of a [`Split::write_csv`] file, its powers within `bounds`; `origin` names
    /// it in errors.
    pub fn from_csv(text: &str, origin: &str, t0: f64, bounds: &SplitBounds) -> Result<Self, String> {
        Ok(SchedulePolicy { schedule: Split::from_csv(text, origin, bounds)?, t0 })
    }
}

/// The powers a schedule replayed by the Controller with parameters `p` may hold: from its
/// engine's maximum on the optimal operating line (a `V_d` engine, as the Controller plans
/// it) and its traction EM's power rating (a machine without one: what its inverter's
/// current rating passes at the battery's nominal voltage).
pub fn schedule_bounds(p: &ControllerParameters) -> Result<SplitBounds, String> {
    use hev_physics::engine::{EngineParameters, OperatingLine};
    let line = OperatingLine::default_for(&EngineParameters::with_displacement(p.v_d))?;
    let em = &p.em;
    let p_em_max = if em.p_max > 0.0 { em.p_max } else { em.i_motor_max.max(em.i_generator_max) * hev_physics::controller::U_BATT_NOMINAL };
    Ok(SplitBounds { p_ice_max: line.max_power(), p_em_max })
}

impl PowerSplitPolicy for SchedulePolicy {
    fn split(&self, t: f64, _soc: f64) -> Result<PolicySplit, String> {
        let k = ((t - self.t0) / self.schedule.ts + 1e-9).floor().max(0.0) as usize;
        let s = &self.schedule;
        Ok(match (s.p_prop.get(k), s.p_ice.get(k), s.p_em.get(k)) {
            (Some(&p_demand), Some(&p_ice), Some(&p_em)) => PolicySplit { p_demand, p_ice, p_em, solve_seconds: 0.0 },
            _ => PolicySplit::default(),
        })
    }
}

/// The policy a Controller with `strategy` runs (None for the rule-based strategies): ECMS or
/// MPC from the parameters on `cycle`, or the schedule of the file `split_schedule` (replay,
/// an absolute path). The one place the Controller FMU and the monolithic reference build it.
pub fn policy_for(
    strategy: Strategy,
    p: &ControllerParameters,
    cycle: &DriveCycle,
    split_schedule: &str,
) -> Result<Option<std::sync::Arc<dyn PowerSplitPolicy>>, String> {
    use std::sync::Arc;
    Ok(Some(match strategy {
        Strategy::Replay => {
            let name = split_schedule.trim();
            if name.is_empty() || !std::path::Path::new(name).is_absolute() {
                return Err(format!("strategy replay needs split_schedule, the absolute path of a split schedule CSV (got '{name}')"));
            }
            let text = hev_physics::csvfile::read_text_file(std::path::Path::new(name), "the split schedule")?;
            Arc::new(SchedulePolicy::from_csv(&text, name, cycle.start_time(), &schedule_bounds(p)?)?)
        }
        Strategy::Mpc => Arc::new(OnlinePolicy::new(Kind::Mpc { horizon: (p.mpc_horizon.round() as usize).max(1) }, cycle, p.soc_target)?.with_dc_machine(p)),
        Strategy::Ecms => Arc::new(OnlinePolicy::new(Kind::Ecms { s0: p.ecms_s0, k_p: p.ecms_k_p }, cycle, p.soc_target)?),
        _ => return Ok(None),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cycle() -> DriveCycle {
        DriveCycle::from_csv("time_s,speed_kmh\n0,0\n20,50\n80,50\n100,0\n120,0\n", "test").unwrap()
    }

    #[test]
    fn ecms_splits_the_demand_and_regenerates_when_braking() {
        // the Controller's defaults (calibrated in the co-simulation, Controller.xml)
        let p = hev_physics::controller::ControllerParameters::default();
        let pol = OnlinePolicy::new(Kind::Ecms { s0: p.ecms_s0, k_p: p.ecms_k_p }, &cycle(), p.soc_target).unwrap();
        for t in [5.5, 50.0, 90.0] {
            let s = pol.split(t, 0.6).unwrap();
            let k = t.floor() as usize;
            assert_eq!(s.p_demand, pol.demand.p_prop[k]);
            if s.p_demand > 0.0 {
                assert!((s.p_ice + s.p_em - s.p_demand).abs() < 1e-6, "{s:?}");
            } else {
                assert!(s.p_em < 0.0 && s.p_ice == 0.0, "{s:?}");
            }
        }
        // after the cycle: nothing, from the end of its last sample on
        assert_eq!(pol.split(500.0, 0.6).unwrap(), PolicySplit::default());
        let end = pol.t0 + pol.demand.p_prop.len() as f64 * pol.demand.ts;
        assert!(pol.split(end - 0.5, 0.6).is_ok()); // the last sample
        assert_eq!(pol.split(end, 0.6).unwrap(), PolicySplit::default());
        // a low SOC makes battery energy dearer: the EM gives less
        let lo = pol.split(50.0, 0.45).unwrap();
        let hi = pol.split(50.0, 0.75).unwrap();
        assert!(lo.p_em <= hi.p_em, "{lo:?} {hi:?}");
    }

    #[test]
    fn mpc_first_element_balances_power_and_a_one_sample_window_keeps_the_charge() {
        let pol = OnlinePolicy::new(Kind::Mpc { horizon: 60 }, &cycle(), 0.6).unwrap();
        let a = pol.split(10.0, 0.6).unwrap();
        assert!((a.p_ice + a.p_em - a.p_demand).abs() < 1e-3 * a.p_demand.abs().max(1.0), "{a:?}");
        assert!(a.solve_seconds > 0.0);
        // A one-sample window from SOC_ref back to SOC_ref: the battery may not change its
        // charge over the sample, so the EM gives nothing and the ICE all the demand (the
        // closed-form solution of the window's program, whatever the fuel model).
        let one = OnlinePolicy::new(Kind::Mpc { horizon: 1 }, &cycle(), 0.6).unwrap();
        for t in [10.0, 30.0, 50.0] {
            let s = one.split(t, 0.6).unwrap();
            assert!(s.p_demand > 1e3, "{t}: {s:?}");
            assert!(s.p_em.abs() < 1e-4 * s.p_demand, "{t}: {s:?}");
            assert!((s.p_ice - s.p_demand).abs() < 1e-3 * s.p_demand, "{t}: {s:?}");
        }
        // near the end: the window shrinks to the remaining samples, still solvable
        assert!(pol.split(118.5, 0.6).is_ok());
        assert!(OnlinePolicy::new(Kind::Mpc { horizon: 0 }, &cycle(), 0.6).is_err());
    }

    #[test]
    fn the_dc_machine_mpc_plans_no_em_power_at_rest_and_balances_power() {
        let pol = OnlinePolicy::new(Kind::Mpc { horizon: 30 }, &cycle(), 0.6).unwrap().with_dc_machine(&ControllerParameters::default());
        // 110 s: standing still at the end of the cycle
        assert_eq!(pol.split(110.0, 0.6).unwrap().p_em, 0.0);
        let a = pol.split(50.0, 0.6).unwrap();
        assert!((a.p_ice + a.p_em - a.p_demand).abs() < 1e-3 * a.p_demand.abs().max(1.0), "{a:?}");
        // a low SOC: the EM gives less (or charges more) than at a high one
        assert!(pol.split(50.0, 0.5).unwrap().p_em <= pol.split(50.0, 0.7).unwrap().p_em);
    }

    /// With the DC machine the planned demand is what the powertrain can deliver at each
    /// sample, the ICE's limit plus the EM's (eq. 4.1 at both limits), less the margin of
    /// 0.1 % (at least 50 W): a launch to 100 km/h in 8 s asks for more at its end, which
    /// is clipped to that bound exactly; below it the demand is unchanged.
    #[test]
    fn the_dc_machine_demand_is_clipped_below_what_the_powertrain_delivers() {
        use crate::plant::Plant;
        let launch = DriveCycle::from_csv("time_s,speed_kmh\n0,0\n8,100\n20,100\n", "launch").unwrap();
        let raw = OnlinePolicy::new(Kind::Mpc { horizon: 5 }, &launch, 0.6).unwrap();
        let pol = raw.clone().with_dc_machine(&ControllerParameters::default());
        let mp = pol.machine.as_ref().unwrap();
        let mut clipped = 0;
        for (k, (&p, &p_raw)) in pol.demand.p_prop.iter().zip(&raw.demand.p_prop).enumerate() {
            let deliverable: f64 = mp.p_ice_max_at(k) + mp.p_em_range_at(k).1;
            let bound = (deliverable - (1e-3 * deliverable).max(50.0)).max(0.0);
            if p_raw > bound {
                clipped += 1;
                assert!((p - bound).abs() <= 1e-9 * bound, "{k}: {p} W, the bound {bound} W");
            } else {
                assert_eq!(p, p_raw, "{k}");
            }
        }
        assert!(clipped > 0, "the launch exceeds the bound somewhere");
    }

    #[test]
    fn a_schedule_is_replayed_sample_by_sample_whatever_the_soc() {
        let text = "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n0,5,0,5,0,0.6\n2,20,25,-5,0,0.59\n4,-8,0,-6,-2,0.6\n6,,,,,0.61\n";
        let pol = SchedulePolicy::from_csv(text, "s.csv", 10.0, &schedule_bounds(&ControllerParameters::default()).unwrap()).unwrap();
        let at = |t: f64, soc: f64| pol.split(t, soc).unwrap();
        assert_eq!(at(10.0, 0.6), PolicySplit { p_demand: 5e3, p_ice: 0.0, p_em: 5e3, solve_seconds: 0.0 });
        assert_eq!(at(11.99, 0.3), at(10.0, 0.9));
        assert_eq!(at(12.0, 0.6).p_ice, 25e3);
        assert_eq!(at(15.5, 0.6).p_em, -6e3);
        // before the start: the first sample; after the end: nothing
        assert_eq!(at(0.0, 0.6).p_em, 5e3);
        assert_eq!(at(16.0, 0.6), PolicySplit::default());
        assert!(SchedulePolicy::from_csv("time_s,speed_kmh\n0,0\n", "bad.csv", 0.0, &SplitBounds::UNRATED).unwrap_err().contains("bad.csv:1"));
    }

    /// A schedule is checked against the replaying car's ratings when it is read: 1e305 kW, a
    /// P_em of -1e6 kW, an SOC of 7 are refused with the file, line and column and the expected
    /// range (they used to run as an all-zero schedule). The bounds are the parallel car's:
    /// its 1 L engine's line maximum, 53.5 kW, and its EM's 33 kW rating, each twice.
    #[test]
    fn a_schedule_beyond_the_cars_ratings_is_refused_where_it_is() {
        let p = ControllerParameters::default();
        let b = schedule_bounds(&p).unwrap();
        assert!((b.p_ice_max - 53.5e3).abs() < 1e3 && b.p_em_max == 33e3, "{b:?}");
        let head = "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n0,5,0,5,0,0.6\n";
        for (row, column, what) in [
            ("1,1e305,1e305,0,0,0.6", 2, "P_prop_kW = 1e305 is outside [-173.0, 173.0] kW"),
            ("1,10,1e305,0,0,0.6", 3, "P_ice_kW = 1e305 is outside [-0.0, 107.0] kW"),
            ("1,-1e6,0,-1e6,0,0.6", 2, "P_prop_kW"),
            ("1,0,0,-1e6,0,0.6", 4, "P_em_kW = -1e6 is outside [-66.0, 66.0] kW (2 × the traction EM's rating 33.0 kW)"),
            ("1,0,0,70,-70,0.6", 4, "P_em_kW = 70 is outside"),
            ("1,0,-5,5,0,0.6", 3, "the engine gives no negative power"),
            ("1,0,0,0,5,0.6", 5, "the brakes take power only"),
            ("1,5,0,5,0,7", 6, "SOC 7 is outside [0, 1]"),
            ("1,,,,,-0.1", 6, "SOC -0.1 is outside [0, 1]"),
        ] {
            let e = SchedulePolicy::from_csv(&format!("{head}{row}\n"), "s.csv", 0.0, &b).unwrap_err();
            assert!(e.starts_with(&format!("s.csv:3, column {column}: ")) && e.contains(what), "{row}: {e}");
        }
        // the SOC is a fraction whatever the ratings
        assert!(SchedulePolicy::from_csv(&format!("{head}1,5,0,5,0,7\n"), "s.csv", 0.0, &SplitBounds::UNRATED).is_err());
    }

    /// What the project's own planner writes passes the check: the thesis's LP optimum on
    /// US06, whose demand (90 kW) exceeds the parallel car's powertrain, written as
    /// `hev reproduce chapter4` writes it and read back under the Controller's bounds.
    #[test]
    fn the_thesis_lp_optimum_on_us06_passes_the_check() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../cycles/US06.csv")).unwrap();
        let cycle = DriveCycle::from_csv(&text, "US06").unwrap();
        let demand = PowerDemand::from_cycle(&cycle, &Vehicle::default(), 1.0).unwrap();
        let pb = crate::model::LinearProblem::thesis(&demand);
        let split = crate::linear::solve_interval(&pb, &demand.p_prop, 0.6, 0.6).unwrap().split;
        assert!(split.p_ice.iter().copied().fold(0.0, f64::max) > 60e3, "the plan asks more than the engine's line gives");
        let mut buf = Vec::new();
        split.write_csv(&mut buf).unwrap();
        let b = schedule_bounds(&ControllerParameters::default()).unwrap();
        let read = SchedulePolicy::from_csv(std::str::from_utf8(&buf).unwrap(), "US06_split.csv", 0.0, &b).unwrap();
        assert_eq!(read.schedule.p_ice.len(), split.p_ice.len());
    }
}
