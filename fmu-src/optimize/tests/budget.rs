//! The structured MPC solver (`budget`, the dual of the SOC budget with a 1-D root find)
//! checked independently against Clarabel on random windows (fixed seed): the same optimum,
//! a feasible split, a zero duality gap, and each sample's EM power the minimiser of its
//! Lagrangian term on a fine grid (the KKT stationarity, checked by brute force).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::too_many_arguments, clippy::needless_range_loop)]

use hev_optimize::budget::{self, Outcome};
use hev_optimize::convex::{self, AccurateModel};
use hev_optimize::machine::MachinePlant;
use hev_optimize::model::{PowerDemand, Vehicle};
use hev_optimize::mpc;
use hev_optimize::plant::Plant;

mod common;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random speed trace [m/s]: stops, accelerations, cruising and braking, 0..25 m/s.
fn speeds(r: &mut Rng, n: usize) -> Vec<f64> {
    let mut v = vec![if r.next() < 0.3 { 0.0 } else { 25.0 * r.next() }];
    let mut acc = 0.0;
    for _ in 0..n {
        if r.next() < 0.2 {
            acc = 3.0 * (r.next() - 0.55);
        }
        let last = v[v.len() - 1];
        v.push((last + acc).clamp(0.0, 25.0));
    }
    v
}

#[derive(Default, Debug)]
struct Tally {
    solved: usize,
    first: usize,
    infeasible: usize,
    delegated: usize,
    max_fuel_rel: f64,
    max_p_em_w: f64,
    max_first_w: f64,
    max_gap_rel: f64,
}

/// Compares one window; `plant` is the model the solution must be optimal on.
fn check(
    t: &mut Tally,
    plant: &dyn Plant,
    p: &[f64],
    soc0: f64,
    soc_end: f64,
    ours: Outcome,
    clarabel: Result<convex::AccurateSolution, String>,
    what: &str,
) {
    match (ours, clarabel) {
        (Outcome::Solved(s), Ok(c)) => {
            t.solved += 1;
            let cert = c.certificate();
            assert!(cert.holds(1e-6), "{what}: Clarabel's certificate {cert:?}");
            let rel = (s.split.fuel - c.split.fuel).abs() / c.split.fuel;
            t.max_fuel_rel = t.max_fuel_rel.max(rel);
            assert!(rel < 1e-6, "{what}: fuel {} vs Clarabel {}", s.split.fuel, c.split.fuel);
            // the optimum is unique: the same EM powers to the solver's tolerance
            let d = s.split.p_em.iter().zip(&c.split.p_em).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            t.max_p_em_w = t.max_p_em_w.max(d);
            t.max_first_w = t.max_first_w.max((s.split.p_em[0] - c.split.p_em[0]).abs());
            assert!(d < 5.0, "{what}: EM power differs by {d} W");
            // feasibility on the plant's own curves
            let n = p.len();
            assert!((s.split.soc[n] - soc_end).abs() < 1e-9, "{what}: end SOC {}", s.split.soc[n]);
            let mut soc = soc0;
            for k in 0..n {
                let (lo, hi) = plant.p_em_range_at(k);
                let e = s.split.p_em[k];
                assert!(e >= lo - 1e-6 && e <= hi + 1e-6, "{what} {k}: {e} not in [{lo}, {hi}]");
                assert!(s.split.p_ice[k] >= 0.0 && s.split.p_ice[k] <= plant.p_ice_max_at(k) * (1.0 + 1e-9) + 1e-6);
                assert!(s.split.p_brake[k] <= 0.0);
                assert!((s.split.p_ice[k] + e + s.split.p_brake[k] - p[k]).abs() < 1e-6 * (1.0 + p[k].abs()));
                let pb = plant.battery_power_at(k, e);
                assert!((pb - s.p_batt[k]).abs() < 1e-6 * (1.0 + pb.abs()), "{what} {k}: battery power {pb} vs {}", s.p_batt[k]);
                soc -= plant.ts() * pb / plant.energy_capacity();
            }
            assert!((soc - soc_end).abs() < 1e-8, "{what}: the plant's SOC ends at {soc}");
            // zero duality gap: the dual bound D(μ*) equals the fuel
            let gap = (s.split.fuel - s.dual).abs() / s.split.fuel;
            t.max_gap_rel = t.max_gap_rel.max(gap);
            assert!(gap < 1e-9, "{what}: gap {gap}");
            // stationarity: P*_k minimises ψ + μ P_batt over the sample's range (fine grid)
            for k in 0..n {
                let (lo, hi) = plant.p_em_range_at(k);
                let lo = lo.max(p[k] - plant.p_ice_max_at(k));
                let h = |e: f64| budget::sample_cost(plant, k, p[k], s.mu, e);
                let best = h(s.split.p_em[k]);
                for j in 0..=200 {
                    let e = lo + (hi - lo) * f64::from(j) / 200.0;
                    assert!(best <= h(e) + 1e-12 * best.abs(), "{what} {k}: h({e}) = {} below h(P*) = {best}", h(e));
                }
            }
        }
        (Outcome::Infeasible, Err(_)) => t.infeasible += 1,
        (Outcome::First { p_ice, p_em, p_brake }, Ok(c)) => {
            // a surplus the window must burn: only the first element is unique
            t.first += 1;
            let d = (p_em - c.split.p_em[0]).abs();
            t.max_first_w = t.max_first_w.max(d);
            assert!(d < 5.0, "{what}: first EM power {p_em} vs Clarabel {}", c.split.p_em[0]);
            assert!((p_ice + p_em + p_brake - p[0]).abs() < 1e-6 * (1.0 + p[0].abs()));
        }
        (Outcome::First { .. }, Err(e)) => panic!("{what}: Clarabel failed ({e}), we gave a first element"),
        (Outcome::Delegate(why), _) => {
            eprintln!("{what}: delegated ({why})");
            t.delegated += 1;
        }
        (Outcome::Infeasible, Ok(c)) => panic!("{what}: infeasible for us, Clarabel solved it: {}", c.split.fuel),
        (Outcome::Solved(s), Err(e)) => panic!("{what}: Clarabel failed ({e}), we found {}", s.split.fuel),
    }
}

#[test]
fn the_structured_mpc_solver_agrees_with_clarabel_on_random_windows() {
    let mut r = Rng(20261216);
    let m = AccurateModel::default_for(1.0).unwrap();
    let veh = Vehicle::default();
    let (mut tm, mut ta) = (Tally::default(), Tally::default());
    for case in 0..80 {
        let n = 2 + (r.next() * 70.0) as usize;
        let v = speeds(&mut r, n);
        let d = PowerDemand::from_speeds(&v, &veh, 1.0);
        let soc0 = 0.58 + 0.04 * r.next();
        let soc_end = if r.next() < 0.7 { 0.6 } else { soc0 };
        // the DC machine, the demand clipped as the Controller's MPC clips it
        let mp = MachinePlant::new(m.clone(), &d.v_mean);
        let p: Vec<f64> = (0..n).map(|k| d.p_prop[k].min(mp.max_propulsion_at(k) - (1e-3 * mp.max_propulsion_at(k)).max(50.0)).max(d.p_prop[k].min(0.0))).collect();
        let ours = budget::solve_machine(&mp, &p, soc0, soc_end);
        let c = convex::solve_interval_socp_machine(&mp, &p, soc0, soc_end);
        check(&mut tm, &mp, &p, soc0, soc_end, ours, c, &format!("machine case {case} (n {n}, SOC {soc0} → {soc_end})"));
        // the constant-η model on the same demand (clipped to its own limit)
        let pa: Vec<f64> = d.p_prop.iter().map(|&x| x.min(m.max_propulsion_power() * 0.999)).collect();
        let ours = budget::solve_accurate(&m, &pa, soc0, soc_end);
        let c = convex::solve_interval_socp(&m, &pa, soc0, soc_end);
        check(&mut ta, &m, &pa, soc0, soc_end, ours, c, &format!("accurate case {case} (n {n}, SOC {soc0} → {soc_end})"));
    }
    eprintln!("machine: {tm:?}\naccurate: {ta:?}");
    assert!(tm.solved >= 40 && ta.solved >= 40 && tm.first + ta.first >= 5, "too few solved: {tm:?} {ta:?}");
}

#[test]
fn the_structured_soft_end_agrees_with_clarabel() {
    // the full-power launch of `extensions.rs`: the hard end cannot be reached
    let m = AccurateModel::default_for(1.0).unwrap();
    let v: Vec<f64> = (0..10).map(|k| if k < 5 { 0.0 } else { 2.8 * (k - 4) as f64 }).collect();
    let mp = MachinePlant::new(m.clone(), &v);
    let p: Vec<f64> = (0..10).map(|k| if k < 5 { 0.0 } else { mp.p_ice_max_at(k) + (0.5 * mp.p_em_range_at(k).1).min(4e3) }).collect();
    assert!(matches!(budget::solve_machine(&mp, &p, 0.55, 0.55), Outcome::Infeasible));
    let c = convex::solve_interval_socp_machine_soft(&mp, &p, 0.55, 0.55, mpc::SOFT_END_PRICE_ML_PER_PCT).unwrap();
    let Outcome::Solved(s) = budget::solve_machine_soft(&mp, &p, 0.55, 0.55, mpc::SOFT_END_PRICE_ML_PER_PCT) else { panic!("soft end not solved") };
    let d = s.split.p_em.iter().zip(&c.split.p_em).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(d < 5.0, "EM power differs by {d} W");
    assert!((s.split.soc[10] - c.split.soc[10]).abs() < 1e-6, "{} vs {}", s.split.soc[10], c.split.soc[10]);
    // reachable: the soft end is the hard one
    let d = common::nedc();
    let (a, b) = (45, 85);
    let mp = MachinePlant::new(m, &d.v_mean[a..b]);
    let p: Vec<f64> = (a..b).map(|k| d.p_prop[k].min(mp.max_propulsion_at(k - a) - 50.0)).collect();
    let Outcome::Solved(h) = budget::solve_machine(&mp, &p, 0.6, 0.6) else { panic!() };
    let Outcome::Solved(s) = budget::solve_machine_soft(&mp, &p, 0.6, 0.6, mpc::SOFT_END_PRICE_ML_PER_PCT) else { panic!() };
    assert!((h.split.fuel - s.split.fuel).abs() < 1e-9 * h.split.fuel);
    // the splits carry the plant's sample period (1 s), as Clarabel's does
    assert!(h.split.ts == 1.0 && s.split.ts == mp.ts() && c.split.ts == 1.0, "{} {} {}", h.split.ts, s.split.ts, c.split.ts);
}

#[test]
fn a_machine_whose_charging_power_peaks_inside_its_current_range_is_solved() {
    // A DC machine's charging power P_t = P + a P² is most negative at P = −1/(2a) (the
    // current k ω / (2R)); the parallel car's machine with 5 or 20 times its 0.0766 Ω (0.38
    // and 1.5 Ω, about the thesis's Appendix A machine's 0.705 Ω) reaches that point within
    // its current limits at these speeds, where the ICE can charge through it. There
    // the battery power's slope at the window's lower end is 0 and the multiplier has no
    // finite upper bracket: the solver must still find Clarabel's optimum.
    let m = AccurateModel::default_for(1.0).unwrap();
    let mut t = Tally::default();
    for (factor, v0) in [(5.0, 8.0), (20.0, 3.0)] {
        let v = [v0, v0 + 0.5, v0 + 1.0, v0 + 1.5];
        let mut mp = MachinePlant::new(m.clone(), &v);
        mp.em.resistance *= factor;
        let peak = -0.5 / mp.loss_coefficient(0).unwrap();
        let (lo, _) = mp.p_em_range_at(0);
        assert!(peak > lo, "R × {factor}: the charging peak {peak} W must lie inside the range from {lo} W");
        let p = [2e3, 8e3, 10e3, 12e3];
        let ours = budget::solve_machine(&mp, &p, 0.6, 0.6);
        let c = convex::solve_interval_socp_machine(&mp, &p, 0.6, 0.6);
        check(&mut t, &mp, &p, 0.6, 0.6, ours, c, &format!("R × {factor} at {v0} m/s"));
    }
    assert_eq!(t.solved, 2, "{t:?}");
}

/// A window that must spend more charge than it can use (μ* = 0, the budget above the useful
/// spend) has many optima, but every one runs each sample at its fuel minimum P_em ≥ P_prop
/// (the ICE idling at P_ice = 0, eq. 4.1) and within the EM's limit: here the first sample's
/// demand lies a micro-watt below that limit, so its EM power is P_prop to rounding (the
/// interval [P_prop, P_em,max] is 1e-6 W wide) and the structured solver must answer it, as
/// Clarabel on the same SOCP does (the second solver as reference), not delegate it.
#[test]
fn a_wasting_window_whose_first_demand_is_at_the_em_limit_has_that_first_split() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let (_, hi) = m.em_range();
    let p = [hi - 1e-6, 0.0, 0.0];
    // twice the largest discharge power U I_max over one sample: more than the first sample
    // can use (P_batt(hi) < U I_max), less than the three can burn (3 U I_max)
    let spend = 2.0 * m.u * m.i_discharge_max;
    let soc_end = 0.6 - m.ts * spend / m.energy_capacity_j();
    let ours = budget::solve_accurate(&m, &p, 0.6, soc_end);
    let Outcome::First { p_ice, p_em, p_brake } = ours else { panic!("not the first element: {ours:?}") };
    assert!((p_em - p[0]).abs() < 1e-6 && p_ice == 0.0 && p_brake.abs() < 1e-6, "{p_ice} {p_em} {p_brake}");
    let c = convex::solve_interval_socp(&m, &p, 0.6, soc_end).unwrap();
    assert!((c.split.p_em[0] - p_em).abs() < 1.0 && c.split.p_ice[0] < 1.0, "Clarabel: P_em {} W, P_ice {} W", c.split.p_em[0], c.split.p_ice[0]);
}
