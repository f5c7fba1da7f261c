//! The online policies of the Controller FMU (issue 5): ECMS and receding-horizon MPC as
//! [`hev_physics::controller::PowerSplitPolicy`], on the accurate convex model
//! ([`AccurateModel`], 1 s samples) and the quasi-static demand of the drive cycle (eq. 4.2,
//! [`PowerDemand`], the Driveline's road load). The Controller's driver PI (eqs. 2.1–2.3)
//! tracks the speed; the policy only shares the power between the engines.
//!
//! Both are pure functions of (t, SOC): nothing to serialize, rebuilt deterministically from
//! the cycle and the parameters.

use crate::convex::{AccurateModel, BatteryForm};
use crate::ecms::{ecms_split, Ecms};
use crate::model::{PowerDemand, Vehicle};
use crate::mpc::mpc_step_accurate;
use hev_physics::controller::{PolicySplit, PowerSplitPolicy};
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
    /// Start time of the cycle [s] (sample k covers [t0 + k T_s, t0 + (k+1) T_s]).
    pub t0: f64,
    pub soc_ref: f64,
    ecms: Ecms<AccurateModel>,
}

impl OnlinePolicy {
    /// The policy on `cycle` with 1 s samples.
    pub fn new(kind: Kind, cycle: &DriveCycle, soc_ref: f64) -> Result<Self, String> {
        let demand = PowerDemand::from_cycle(cycle, &Vehicle::default(), 1.0)?;
        let plant = AccurateModel::default_for(1.0)?;
        let mut ecms = Ecms::new(plant);
        ecms.soc_ref = soc_ref;
        if let Kind::Ecms { s0, k_p } = kind {
            ecms.s0 = s0;
            ecms.k_p = k_p;
        }
        if kind == (Kind::Mpc { horizon: 0 }) {
            return Err("the MPC horizon must be at least one sample".into());
        }
        Ok(OnlinePolicy { kind, demand, t0: cycle.start_time(), soc_ref, ecms })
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
                let (u, seconds) = mpc_step_accurate(&self.ecms.plant, &self.demand.p_prop[k..end], soc_m, self.soc_ref, BatteryForm::Cone)
                    .map_err(|e| format!("MPC at t = {t} s (SOC {soc:.4}): {e}"))?;
                Ok(PolicySplit { p_demand: p, p_ice: u.p_ice, p_em: u.p_em, solve_seconds: seconds })
            }
        }
    }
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
        // after the cycle: nothing
        assert_eq!(pol.split(500.0, 0.6).unwrap(), PolicySplit::default());
        // a low SOC makes battery energy dearer: the EM gives less
        let lo = pol.split(50.0, 0.45).unwrap();
        let hi = pol.split(50.0, 0.75).unwrap();
        assert!(lo.p_em <= hi.p_em, "{lo:?} {hi:?}");
    }

    #[test]
    fn mpc_first_element_balances_power_and_is_deterministic() {
        let pol = OnlinePolicy::new(Kind::Mpc { horizon: 60 }, &cycle(), 0.6).unwrap();
        let a = pol.split(10.0, 0.6).unwrap();
        let b = pol.split(10.0, 0.6).unwrap();
        assert!((a.p_ice + a.p_em - a.p_demand).abs() < 1e-3 * a.p_demand.abs().max(1.0), "{a:?}");
        assert!((a.p_em - b.p_em).abs() < 1e-9 && a.solve_seconds > 0.0);
        // near the end: the window shrinks to the remaining samples, still solvable
        assert!(pol.split(118.5, 0.6).is_ok());
        assert!(OnlinePolicy::new(Kind::Mpc { horizon: 0 }, &cycle(), 0.6).is_err());
    }
}
