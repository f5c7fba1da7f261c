//! The thesis's linear problem: Clarabel's LP against its own dual certificate, the exact
//! structural solution, and dynamic programming.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use hev_optimize::dp::{self, DpGrid};
use hev_optimize::exact;
use hev_optimize::linear::{self, solve_interval};
use hev_optimize::model::{LinearProblem, PowerDemand, Split, Vehicle};


mod common;
use common::{nedc, synthetic};

fn problem_for(p: &[f64]) -> LinearProblem {
    let d = PowerDemand { ts: 1.0, p_prop: p.to_vec(), v_mean: vec![1.0; p.len()], distance: p.len() as f64 };
    LinearProblem::thesis(&d)
}

fn assert_split_feasible(pb: &LinearProblem, s: &Split, soc0: f64) {
    let tol = 1e-6 * 1e3; // W
    let n = s.p_prop.len();
    assert_eq!(s.soc.len(), n + 1);
    assert!((s.soc[0] - soc0).abs() < 1e-8 && (s.soc[n] - soc0).abs() < 1e-7, "SOC start {} end {}", s.soc[0], s.soc[n]);
    for k in 0..n {
        // eq. 4.1
        let bal = s.p_prop[k] - s.p_ice[k] - s.p_em[k] - s.p_brake[k];
        assert!(bal.abs() < tol, "power balance at {k}: {bal} W");
        assert!(s.p_ice[k] >= 0.0 && s.p_ice[k] <= pb.p_ice_max + tol, "P_ice {k}");
        assert!(s.p_brake[k] <= 0.0, "P_brake {k}");
        assert!(s.p_em[k] >= pb.p_em_min - tol && s.p_em[k] <= pb.p_em_max + tol, "P_em {k} = {}", s.p_em[k]);
        // eq. 4.3
        let ds = s.soc[k + 1] - s.soc[k] - pb.dsoc(s.p_em[k]);
        assert!(ds.abs() < 1e-7, "SOC dynamics at {k}: {ds}");
        assert!(s.soc[k] >= pb.soc_min - 1e-8 && s.soc[k] <= pb.soc_max + 1e-8);
    }
    let fuel: f64 = s.p_ice.iter().map(|&p| pb.fuel(p)).sum();
    assert!((fuel - s.fuel).abs() < 1e-12);
}

#[test]
fn thesis_limits_follow_from_the_battery_current_limits() {
    let pb = problem_for(&[1.0, 2.0]);
    assert!((pb.p_em_max - 0.8 * 273.6 * 80.0).abs() < 1e-9);
    assert!((pb.p_em_min + 273.6 * 50.0 / 0.8).abs() < 1e-9);
    // "50 A ≈ 17 kW at the wheels" (§4.4.3)
    assert!((pb.p_em_min / 1e3 + 17.0).abs() < 0.2);
    assert!((pb.energy_capacity - 6.2 * 3600.0 * 273.6).abs() < 1e-6);
}

#[test]
fn lp_matches_the_exact_structural_solution_and_its_dual_certificate() {
    for seed in 1..6 {
        let p = synthetic(40, seed);
        let pb = problem_for(&p);
        let sol = solve_interval(&pb, &p, 0.6, 0.6).unwrap();
        let cert = sol.certificate();
        assert!(cert.holds(1e-6), "{cert:?}");
        assert_split_feasible(&pb, &sol.split, 0.6);
        let ex = exact::optimal_interval(&pb, &p, 0.6).expect("bounds do not bind on 40 samples");
        assert_split_feasible(&pb, &ex, 0.6);
        let rel = (sol.split.fuel - ex.fuel).abs() / ex.fuel;
        assert!(rel < 1e-7, "seed {seed}: LP {} l, exact {} l", sol.split.fuel, ex.fuel);
        // The LP's objective (plus its constant) is the fuel in ml.
        let obj_l = (sol.solution.objective + sol.lp.constant_ml) / 1e3;
        assert!((obj_l - sol.split.fuel).abs() < 1e-8);
        // And the EM really is used: the optimum beats the zero horizon.
        assert!(sol.split.fuel < linear::zero_horizon(&pb, &p).fuel - 1e-4);
        // With nothing to recover (an EM that cannot generate, p_em_min = 0) nothing is stored
        // or delivered: the EM idles, the ICE takes the demand, the brakes the braking.
        assert!(p.iter().any(|&x| x < 0.0), "seed {seed}: the demand brakes somewhere");
        let idle = exact::optimal_interval(&LinearProblem { p_em_min: 0.0, ..pb.clone() }, &p, 0.6).unwrap();
        assert!(idle.p_em.iter().all(|&x| x == 0.0) && idle.fuel.is_finite(), "seed {seed}: {:?}", idle.p_em);
    }
}

#[test]
fn the_certificate_check_detects_a_non_optimal_point() {
    let p = synthetic(30, 7);
    let pb = problem_for(&p);
    let sol = solve_interval(&pb, &p, 0.6, 0.6).unwrap();
    let mut x = sol.solution.x.clone();
    x[0] += 1.0; // 1 kW more ICE power at the first sample: feasible but worse
    let c = sol.lp.lp.certificate(&x, &sol.solution.z);
    assert!(!c.holds(1e-6), "{c:?}");
    let mut z = sol.solution.z.clone();
    for v in z.iter_mut() {
        *v *= 0.5;
    }
    assert!(!sol.lp.lp.certificate(&sol.solution.x, &z).holds(1e-6));
}

#[test]
fn dp_agrees_with_the_lp_up_to_the_grid_error() {
    let p = synthetic(60, 3);
    let mut pb = problem_for(&p);
    // A narrow SOC window that binds, so that the exact formula does not apply: DP is the
    // second method.
    pb.soc_min = 0.597;
    pb.soc_max = 0.603;
    let lp = solve_interval(&pb, &p, 0.6, 0.6).unwrap();
    assert!(lp.certificate().holds(1e-6));
    assert_split_feasible(&pb, &lp.split, 0.6);
    let unbounded = exact::optimal_interval(&problem_for(&p), &p, 0.6).unwrap();
    assert!(lp.split.fuel > unbounded.fuel + 1e-5, "the window must bind");
    let mut gaps = Vec::new();
    for delta in [2e-4, 5e-5, 1e-5] {
        let r = dp::solve(&pb, &p, 0.6, 0.6, DpGrid { delta, soc_lo: 0.0, soc_hi: 1.0 }).unwrap();
        assert_split_feasible(&pb, &r.split, 0.6);
        // DP's path is feasible: never better than the LP optimum.
        assert!(r.split.fuel >= lp.split.fuel - 1e-9, "DP {} < LP {}", r.split.fuel, lp.split.fuel);
        gaps.push(r.split.fuel - lp.split.fuel);
    }
    eprintln!("LP {} l, DP gaps {gaps:?} l", lp.split.fuel);
    // The linear problem's optimal face is wide (any charging beyond the free braking power
    // costs exactly what its use saves), so even the coarsest grid (one step ≈ 1 kW of EM
    // power) contains an optimal path: the DP meets the LP to round-off.
    for g in &gaps {
        assert!(g.abs() < 1e-9 * lp.split.fuel.max(1.0), "{gaps:?}");
    }
}

#[test]
fn nedc_window_with_horizon_keeps_soc_and_power_balance() {
    let d = nedc().slice(0, 200);
    let pb = LinearProblem::thesis(&d);
    let s = linear::split_with_horizon(&pb, &d, 50).unwrap();
    assert_split_feasible(&pb, &s, 0.6);
    for k in (0..=200).step_by(50) {
        assert!((s.soc[k] - 0.6).abs() < 1e-7, "SOC at the interval boundary {k}: {}", s.soc[k]);
    }
    let z = linear::zero_horizon(&pb, &d.p_prop);
    assert!(s.fuel < z.fuel);
}

/// One speed sample is no interval: an empty demand; two are one sample.
#[test]
fn a_demand_has_one_sample_per_interval_between_speeds() {
    let v = Vehicle::default();
    let one = PowerDemand::from_speeds(&[5.0], &v, 1.0);
    assert!(one.is_empty() && one.p_prop.is_empty());
    let two = PowerDemand::from_speeds(&[5.0, 6.0], &v, 1.0);
    assert!(!two.is_empty() && two.len() == 1);
}

#[test]
fn quasi_static_power_of_eq_4_2() {
    let v = Vehicle::default();
    // Constant 20 m/s: P = v (½ ρ C_d A v² + m g C_rr).
    let d = PowerDemand::from_speeds(&[20.0, 20.0], &v, 1.0);
    let expected = 20.0 * (0.5 * 1.2 * 0.30 * 2.25 * 400.0 + 1700.0 * 9.81 * 0.010);
    assert!((d.p_prop[0] - expected).abs() < 1e-9);
    // Standing still: no power, no rolling resistance.
    assert_eq!(PowerDemand::from_speeds(&[0.0, 0.0], &v, 1.0).p_prop[0], 0.0);
    // The NEDC: its distance, and the kinetic energy balances over the cycle (start = end = 0).
    let n = nedc();
    assert_eq!(n.len(), 1180);
    assert!((n.distance / 1e3 - 11.0132).abs() < 1e-3);
    let inertial: f64 = n.p_prop.iter().zip(&n.v_mean).map(|(p, &vm)| p - vm * (0.5 * 1.2 * 0.3 * 2.25 * vm * vm + if vm > 0.0 { 1700.0 * 9.81 * 0.01 } else { 0.0 })).sum();
    assert!(inertial.abs() < 1e-6, "{inertial}");
}

#[test]
fn dp_rejects_bad_grids() {
    let p = synthetic(5, 1);
    let pb = problem_for(&p);
    let g = |delta, lo, hi| DpGrid { delta, soc_lo: lo, soc_hi: hi };
    assert!(dp::solve(&pb, &p, 0.6, 0.6, g(0.0, 0.0, 1.0)).unwrap_err().contains("must be positive"));
    assert!(dp::solve(&pb, &p, 0.6, 0.6, g(1e-3, 0.7, 0.8)).unwrap_err().contains("outside the grid window"));
    assert!(dp::solve(&pb, &p, 0.6, 0.6, g(1e-9, 0.0, 1.0)).unwrap_err().contains("too fine"));
    // A demand the ICE cannot meet even with the EM at its limit has no path.
    let mut weak = pb.clone();
    weak.p_ice_max = 1.0;
    assert!(dp::solve(&weak, &[50e3, 50e3], 0.6, 0.6, g(1e-4, 0.0, 1.0)).is_err());
}

#[test]
fn an_infeasible_interval_is_an_error_not_a_panic() {
    let mut pb = problem_for(&[1.0]);
    pb.p_ice_max = 1e3;
    // 50 kW for 3 s cannot come from 1 kW of ICE and 17.5 kW of EM.
    let e = linear::solve_interval(&pb, &[50e3, 50e3, 50e3], 0.6, 0.6).unwrap_err();
    assert!(e.contains("Infeasible"), "{e}");
    assert!(linear::solve_interval(&pb, &[], 0.6, 0.6).is_err());
}

#[test]
fn table_4_2_on_the_nedc_and_its_csvs() {
    let d = nedc();
    let pb = LinearProblem::thesis(&d);
    let rows = linear::table_4_2(&pb, &d).unwrap();
    assert_eq!(rows.len(), 9);
    assert_eq!(rows[8].horizon, 1180);
    // PH = 0: all positive power from the ICE, the idle term at every sample.
    let e_pos: f64 = d.p_prop.iter().map(|p| p.max(0.0)).sum();
    let ph0 = 1180.0 * pb.psi0 + pb.psi1 * e_pos;
    assert!((rows[0].fuel_l - ph0).abs() < 1e-12);
    // The whole cycle: the exact structural optimum (no SOC bound binds on the NEDC).
    let ex = exact::optimal_interval(&pb, &d.p_prop, 0.6).unwrap();
    assert!((rows[8].fuel_l - ex.fuel).abs() < 1e-7 * ex.fuel, "{} vs {}", rows[8].fuel_l, ex.fuel);
    for r in &rows {
        assert_split_feasible(&pb, &r.split, 0.6);
        assert!(r.improvement_pct >= -1e-9 && r.improvement_pct <= rows[8].improvement_pct + 1e-6, "{}", r.ph_label);
    }
    // The figures quoted in the README (regression, 1e-4 l/10 km).
    for (r, fc) in rows.iter().zip([0.5681, 0.5490, 0.4947, 0.4748, 0.4821, 0.4427, 0.4356, 0.4356, 0.4356]) {
        assert!((r.fc_l_per_10km - fc).abs() < 1e-4, "PH {}: {}", r.ph_label, r.fc_l_per_10km);
    }
    let dir = std::env::temp_dir().join(format!("hev-optimize-test-{}", std::process::id()));
    linear::write_table_csvs(&rows, &dir).unwrap();
    let table = std::fs::read_to_string(dir.join("table_4_2.csv")).unwrap();
    assert_eq!(table.lines().count(), 10);
    assert!(table.lines().nth(9).unwrap().starts_with("1200,1180,0.4356"), "{table}");
    let split = std::fs::read_to_string(dir.join("split_PH1200.csv")).unwrap();
    assert_eq!(split.lines().count(), 1 + 1180 + 1);
    assert!(split.lines().last().unwrap().ends_with(",0.600000"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every solver's split carries what it was solved for: the plant's sample period (2 s here,
/// the demand's) and the demand, with one SOC more than samples, starting at the start SOC;
/// the causal strategies' SOC is the plant's eq. 4.3 applied to their EM powers.
#[test]
fn the_splits_carry_their_sample_period_demand_and_soc_trajectory() {
    use hev_optimize::{ecms, mpc};
    let p = synthetic(40, 7);
    let d = PowerDemand { ts: 2.0, p_prop: p.clone(), v_mean: vec![1.0; p.len()], distance: 2.0 * p.len() as f64 };
    let pb = LinearProblem::thesis(&d);
    let dp_split = dp::solve(&pb, &p, 0.6, 0.6, DpGrid { delta: 1e-4, soc_lo: 0.0, soc_hi: 1.0 }).unwrap().split;
    let ecms_split = ecms::simulate(&ecms::Ecms::new(pb.clone()), &p, 0.6);
    let mpc_split = mpc::run(&pb, &p, 0.6, 5, |ahead, soc| mpc::mpc_step_linear(&pb, ahead, soc, 0.6)).unwrap().split;
    for (name, s) in [("dp", &dp_split), ("ecms", &ecms_split), ("mpc", &mpc_split)] {
        assert_eq!(s.ts, 2.0, "{name}");
        assert_eq!(s.p_prop, p, "{name}");
        assert_eq!(s.soc.len(), p.len() + 1, "{name}");
        assert_eq!(s.soc[0], 0.6, "{name}");
        for k in 0..p.len() {
            let ds = s.soc[k + 1] - s.soc[k] - pb.dsoc(s.p_em[k]);
            assert!(ds.abs() < 1e-7, "{name}: SOC dynamics at {k}: {ds}");
        }
    }
}

#[test]
fn dp_evaluates_each_feasible_move_that_stays_on_the_grid_once() {
    // A plant where one SOC grid step is one kW over the sample (1 s, 1 MJ, η_em = 1, grid
    // 1e-3): from grid point i the move j means P_em = −j kW. The first sample's demand
    // (28.5 kW, the ICE at most 10 kW) forces a discharge of 19 or 20 steps, so the lowest
    // grid points have no move on the grid at all; the others are open from −20 to 9 or more.
    let pb = LinearProblem {
        ts: 1.0,
        energy_capacity: 1e6,
        eta_em: 1.0,
        p_ice_max: 10e3,
        p_em_max: 20e3,
        p_em_min: -20e3,
        soc_min: 0.0,
        soc_max: 1.0,
        soc_start: 0.6,
        psi0: 1e-4,
        psi1: 2e-8,
    };
    let p = [28.5e3, 0.5e3, 0.5e3, -4.5e3, 0.5e3];
    let r = dp::solve(&pb, &p, 0.6, 0.6, DpGrid { delta: 1e-3, soc_lo: 0.5, soc_hi: 0.7 }).unwrap();
    assert_eq!(r.grid_points, 201);
    assert!(r.split.p_em[0] > 19e3 - 1e-6, "the forced discharge: {} W", r.split.p_em[0]);
    // counted by hand: the EM within ±20 kW, the ICE's rest P_prop − P_em within [0, 10 kW]
    // (below 0 the brakes take it), the next point on the grid
    let mut count = 0u64;
    for &pp in &p {
        for i in 0..201i64 {
            for j in -20..=20i64 {
                let p_em = -1e3 * j as f64;
                if pp - p_em <= 10e3 && (0..201).contains(&(i + j)) {
                    count += 1;
                }
            }
        }
    }
    assert_eq!(r.transitions_evaluated, count);
}

/// At a sample period other than 1 s the LP's SOC dynamics are eq. 4.3 with 4.9,
/// SOC[k+1] − SOC[k] = −T_s P_em[k] / (η_em Q_max U), written out here; summed over the
/// interval they are the energy balance Σ_k T_s P_em[k] = (SOC_0 − SOC_n) η_em Q_max U: a 1 %
/// SOC drop over ten 2 s samples is 1 % of η_em Q_max U delivered by the EM.
#[test]
fn the_lp_soc_dynamics_scale_with_the_sample_period() {
    let p: Vec<f64> = (0..10).map(|k| 8e3 + 1e3 * k as f64).collect();
    let d = PowerDemand { ts: 2.0, p_prop: p.clone(), v_mean: vec![1.0; p.len()], distance: 20.0 };
    let pb = LinearProblem::thesis(&d);
    assert_eq!(pb.ts, 2.0);
    let s = solve_interval(&pb, &p, 0.6, 0.59).unwrap().split;
    let e_em: f64 = s.p_em.iter().map(|&x| 2.0 * x).sum();
    let expected = 0.01 * pb.eta_em * pb.energy_capacity;
    assert!((e_em - expected).abs() < 1e-6 * expected, "EM energy {e_em} J vs {expected} J");
    for k in 0..p.len() {
        let ds = s.soc[k + 1] - s.soc[k] + 2.0 * s.p_em[k] / (pb.eta_em * pb.energy_capacity);
        assert!(ds.abs() < 1e-8, "SOC dynamics at {k}: {ds}");
    }
}

/// Table 4.2's improvement column is I = 100 (1 − FC/FC_0), FC_0 the zero horizon's
/// consumption, so the PH = 0 row is 0 exactly and, the distance being common, every row's I
/// is 100 (1 − fuel/fuel_0). fuel_0 by hand: the ICE supplies every positive demand, the idle
/// term at every sample (eqs. 4.7, 4.10): Σ T_s (ψ0 + ψ1 max(P_prop, 0)).
#[test]
fn the_improvement_column_is_relative_to_the_zero_horizon() {
    let p = synthetic(40, 3);
    let d = PowerDemand { ts: 1.0, p_prop: p.clone(), v_mean: vec![1.0; p.len()], distance: 400.0 };
    let pb = LinearProblem::thesis(&d);
    let rows = linear::table_4_2(&pb, &d).unwrap();
    let fuel0: f64 = p.iter().map(|&x| pb.psi0 + pb.psi1 * x.max(0.0)).sum();
    assert!((rows[0].fuel_l - fuel0).abs() < 1e-12 * fuel0);
    assert!((rows[0].fc_l_per_10km - fuel0 / 0.04).abs() < 1e-12 * fuel0 / 0.04);
    assert_eq!(rows[0].improvement_pct, 0.0);
    for r in &rows {
        let i = 100.0 * (1.0 - r.fuel_l / fuel0);
        assert!((r.improvement_pct - i).abs() < 1e-9, "PH {}: {} vs {i}", r.ph_label, r.improvement_pct);
    }
    assert!(rows[8].improvement_pct > 1.0, "the whole interval saves fuel: {}", rows[8].improvement_pct);
}
