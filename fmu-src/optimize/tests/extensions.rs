//! The chapter-5 extensions: the accurate convex model (against DP), ECMS and MPC.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use hev_optimize::convex::{self, AccurateModel, lower_convex_hull, max_affine};
use hev_optimize::dp::{self, DpGrid};
use hev_optimize::ecms::{self, Ecms, ecms_split};
use hev_optimize::linear;
use hev_optimize::model::{LinearProblem, PowerDemand};
use hev_optimize::mpc;
use hev_optimize::plant::Plant;


mod common;
use common::{nedc, synthetic};

/// The receding intervals of a horizon cover the whole demand, each from and back to the start
/// SOC (eq. 4.4 per interval): NEDC's first 250 samples in intervals of 60, the last one shorter.
#[test]
fn a_horizon_split_covers_the_demand_interval_by_interval() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let full = nedc();
    let d = PowerDemand { p_prop: full.p_prop[..250].to_vec(), v_mean: full.v_mean[..250].to_vec(), ..full };
    let s = convex::split_with_horizon(&m, &d, 60, convex::BatteryForm::Tangents(24)).unwrap();
    assert_eq!((s.p_em.len(), s.p_ice.len()), (d.len(), d.len()));
    assert!(s.p_em.iter().any(|&p| p != 0.0), "the EM is used");
    for k in [60, 120, 180, 240] {
        assert!((s.soc[k] - m.soc_start).abs() < 1e-6, "SOC at {k} s: {}", s.soc[k]);
    }
    assert!((s.soc[d.len()] - m.soc_start).abs() < 1e-6);
}

#[test]
fn lower_convex_hull_is_below_the_points_and_convex() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let (x, y) = (m.line.x(), m.line.y());
    for (&xi, &yi) in x.iter().zip(y) {
        assert!(max_affine(&m.hull, xi) <= yi + convex::HULL_TOL_L_PER_S * (1.0 + 1e-9), "hull above the line at {xi} W");
        let full = lower_convex_hull(x, y);
        assert!(max_affine(&full, xi) <= yi * (1.0 + 1e-12), "full hull above the line at {xi} W");
    }
    for w in m.hull.windows(2) {
        assert!(w[1].b > w[0].b, "slopes must increase");
    }
    // Close to the line: within 5 % everywhere, and equal at both ends.
    let worst = x.iter().zip(y).map(|(&a, &b)| 1.0 - max_affine(&m.hull, a) / b).fold(0.0, f64::max);
    assert!(worst < 0.05, "{worst}");
    assert!((max_affine(&m.hull, x[0]) - y[0]).abs() < 1e-15);
    // The simplification keeps few pieces and stays within its tolerance of the full hull.
    let full = lower_convex_hull(x, y);
    assert!(m.hull.len() < full.len() && m.hull.len() <= 20, "{} of {}", m.hull.len(), full.len());
    let simplification = x.iter().map(|&a| max_affine(&m.hull, a) - max_affine(&full, a)).fold(0.0, f64::max);
    assert!(simplification <= convex::HULL_TOL_L_PER_S * (1.0 + 1e-9), "{simplification}");
    eprintln!("hull: {} pieces (full {}), worst below the line {worst}", m.hull.len(), full.len());
    // A convex input is its own hull.
    let xs: Vec<f64> = (0..10).map(f64::from).collect();
    let ys: Vec<f64> = xs.iter().map(|v| v * v).collect();
    let h = lower_convex_hull(&xs, &ys);
    assert_eq!(h.len(), 9);
    for (&a, &b) in xs.iter().zip(&ys) {
        assert!((max_affine(&h, a) - b).abs() < 1e-12);
    }
    // The engine's line idles near the thesis's 0.1026e-3 l/s and its slope is near 1e-7 l/J.
    assert!((y[0] / 0.1026e-3 - 1.0).abs() < 0.2, "idle {}", y[0]);
}

#[test]
fn battery_curve_has_losses_and_inverts() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let (lo, hi) = m.em_range();
    assert!(lo < -15e3 && hi > 10e3, "{lo} {hi}");
    for k in 0..=20 {
        let p = lo + (hi - lo) * f64::from(k) / 20.0;
        let pb = m.battery_power_exact(p);
        // Losses both ways: the battery gives more than the EM delivers, takes less than it gets.
        assert!(pb >= p - 1e-9, "{p} → {pb}");
        let back = m.em_for_battery_power(pb).unwrap();
        assert!((back - p).abs() < 1e-6 * (1.0 + p.abs()), "{p} → {pb} → {back}");
    }
    // Current at the limit: U I − R I² at 80 A.
    let pt = m.u * 80.0 - m.r_discharge * 6400.0;
    assert!((m.current(pt).unwrap() - 80.0).abs() < 1e-9);
    // Tangents are below the curve and tight with 24 per side (what the tests' LPs use).
    let t = m.battery_tangents(24);
    let mut worst: f64 = 0.0;
    for k in 0..=200 {
        let p = lo + (hi - lo) * f64::from(k) / 200.0;
        let g = m.battery_power_exact(p);
        let a = max_affine(&t, p);
        assert!(a <= g + 1e-6, "tangent above the curve at {p}");
        worst = worst.max(g - a);
    }
    eprintln!("largest tangent error {worst} W");
    assert!(worst < 25.0, "{worst} W");
}

#[test]
fn accurate_lp_has_a_certificate_and_agrees_with_dp() {
    let p = synthetic(24, 11);
    let mut m = AccurateModel::default_for(1.0).unwrap();
    // The same SOC window for the LP and the DP grid (small, so that the test is fast).
    m.soc_min = 0.59;
    m.soc_max = 0.61;
    let lp = convex::solve_interval(&m, &p, 0.6, 0.6, 24).unwrap();
    assert!(lp.certificate().holds(1e-6), "{:?}", lp.certificate());
    let lp_value = (lp.solution.objective) / 1e3;
    // The tightened split is feasible on the exact curves and costs no more than a tangent error.
    let s = &lp.split;
    for k in 0..p.len() {
        assert!((s.p_prop[k] - s.p_ice[k] - s.p_em[k] - s.p_brake[k]).abs() < 1e-6);
        assert!(s.p_brake[k] <= 0.0 && s.p_ice[k] >= 0.0);
        let ds = s.soc[k + 1] - s.soc[k] - m.dsoc(s.p_em[k]);
        assert!(ds.abs() < 1e-9, "{k}: {ds}");
    }
    assert!((s.soc[p.len()] - 0.6).abs() < 1e-8);
    assert!(s.fuel >= lp_value - 1e-9 && s.fuel < lp_value * (1.0 + 5e-4), "{} vs {lp_value}", s.fuel);
    let mut gaps = Vec::new();
    let mut dp_finest = f64::NAN;
    for delta in [2e-4, 5e-5, 1.25e-5] {
        let r = dp::solve(&m, &p, 0.6, 0.6, DpGrid { delta, soc_lo: 0.0, soc_hi: 1.0 }).unwrap();
        dp_finest = r.split.fuel;
        assert!(r.split.fuel >= lp_value - 1e-9, "DP {} below the LP bound {lp_value}", r.split.fuel);
        gaps.push(r.split.fuel / lp_value - 1.0);
    }
    eprintln!("accurate model: LP {lp_value} l, DP relative gaps {gaps:?}");
    // The grid error: each sample's EM power is rounded to a SOC step (δ = 1.25e-5 is 76 W of
    // battery power); it shrinks about linearly with δ.
    assert!(gaps[2] < gaps[1] && gaps[1] < gaps[0], "{gaps:?}");
    assert!(gaps[2] < 2e-3, "{gaps:?}");
    // The exact second-order-cone form: its own certificate, no tangent error, so its value
    // is at or above the tangent LP's and the tightened split costs no more.
    let socp = convex::solve_interval_socp(&m, &p, 0.6, 0.6).unwrap();
    assert!(socp.certificate().holds(1e-6), "{:?}", socp.certificate());
    let socp_value = socp.solution.objective / 1e3;
    eprintln!("SOCP {socp_value} l (split {}), tangent LP {lp_value} l (split {})", socp.split.fuel, s.fuel);
    assert!(socp_value >= lp_value - 1e-9 && socp_value < lp_value * (1.0 + 5e-4));
    assert!((socp.split.fuel - socp_value).abs() < 1e-6 * socp_value, "{} vs {socp_value}", socp.split.fuel);
    assert!((socp.split.soc[p.len()] - 0.6).abs() < 1e-8);
    // DP's feasible path is never better than the exact convex optimum.
    assert!(dp_finest >= socp_value - 1e-9 && dp_finest < socp_value * (1.0 + 2e-3), "{dp_finest} vs {socp_value}");
    for k in 0..p.len() {
        assert!((socp.split.soc[k + 1] - socp.split.soc[k] - m.dsoc(socp.split.p_em[k])).abs() < 1e-8);
    }
    // The EM pays: better than no EM.
    let none = convex::split_with_horizon(&m, &PowerDemand { ts: 1.0, p_prop: p.clone(), v_mean: vec![1.0; 24], distance: 24.0 }, 0, convex::BatteryForm::Tangents(24)).unwrap();
    assert!(s.fuel < none.fuel);
}

#[test]
fn a_demand_at_the_grids_largest_em_power_is_feasible_and_one_above_is_not() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let delta = 1e-4;
    let grid = DpGrid { delta, soc_lo: 0.1, soc_hi: 0.9 };
    let em = dp::max_em_power_on_grid(&m, delta).unwrap();
    let (_, em_hi) = m.em_range();
    // within one grid step's worth of EM power below the range's end
    let step_power = delta * m.energy_capacity() / m.ts();
    assert!(em <= em_hi && em > em_hi - step_power, "{em} vs {em_hi}");
    // a short peak above the ICE's maximum, then easy driving to recharge
    let mut p = vec![m.p_ice_max + em, m.p_ice_max + em];
    p.extend(std::iter::repeat_n(8e3, 40));
    let r = dp::solve(&m, &p, 0.6, 0.6, grid).unwrap();
    assert!((r.split.p_em[0] - em).abs() < 1e-6 * em && r.split.p_ice[0] <= m.p_ice_max * (1.0 + 1e-12), "{:?}", &r.split.p_em[..2]);
    p[0] += 1.0;
    assert!(dp::solve(&m, &p, 0.6, 0.6, grid).is_err());
}

#[test]
fn dp_on_the_dc_machine_plant_is_the_brute_force_optimum() {
    // 5 samples of 1 s at different speeds (one at standstill): every sequence of SOC moves on
    // the grid enumerated by hand, with the plant's own per-sample EM powers
    use hev_optimize::machine::MachinePlant;
    let mut base = AccurateModel::default_for(1.0).unwrap();
    base.engine_can_stop = true;
    let v = [3.0, 8.0, 0.0, 12.0, 6.0];
    let p_prop = [9e3, 14e3, 0.0, -6e3, 5e3];
    let m = MachinePlant::new(base, &v);
    let delta = 5e-4;
    let grid = DpGrid { delta, soc_lo: 0.58, soc_hi: 0.62 };
    let r = dp::solve(&m, &p_prop, 0.6, 0.6, grid).unwrap();
    let cap = m.energy_capacity();
    let mut best = f64::INFINITY;
    let js: Vec<i64> = (-8..=8).collect(); // one sample moves at most 3.6e-3 = 7.2 grid steps
    let mut seq = [0usize; 5];
    loop {
        let moves: Vec<i64> = seq.iter().map(|&i| js[i]).collect();
        let mut soc = 0;
        let mut fuel = 0.0;
        let mut ok = moves.iter().sum::<i64>() == 0;
        for (k, &j) in moves.iter().enumerate() {
            soc += j;
            ok &= (-40..=40).contains(&soc); // the grid window 0.58..0.62
            let p_em = m.em_for_battery_power_at(k, -(j as f64) * delta * cap / m.ts());
            match p_em.and_then(|p| m.step_at(k, p_prop[k], p)) {
                Some((_, _, f)) if ok => fuel += f,
                _ => ok = false,
            }
        }
        if ok {
            best = best.min(fuel);
        }
        // next sequence
        let mut i = 0;
        while i < 5 {
            seq[i] += 1;
            if seq[i] < js.len() {
                break;
            }
            seq[i] = 0;
            i += 1;
        }
        if i == 5 {
            break;
        }
    }
    assert!(best.is_finite());
    assert!((r.split.fuel - best).abs() < 1e-12, "DP {} vs brute force {best}", r.split.fuel);
    assert_eq!(r.split.p_em[2], 0.0); // standstill: no EM power
    // the work the DP reports (the benchmark's throughput): one evaluation per sample, grid
    // point and feasible move that stays on the grid, counted here move by move
    assert_eq!(r.grid_points, 81);
    let mut count = 0u64;
    for (k, &pp) in p_prop.iter().enumerate() {
        for i in 0..81i64 {
            for &j in &js {
                let p_em = m.em_for_battery_power_at(k, -(j as f64) * delta * cap / m.ts());
                if (0..81).contains(&(i + j)) && p_em.and_then(|p| m.step_at(k, pp, p)).is_some() {
                    count += 1;
                }
            }
        }
    }
    assert_eq!(r.transitions_evaluated, count);
}

#[test]
fn the_dc_machine_socp_has_a_certificate_and_agrees_with_dp() {
    use hev_optimize::machine::MachinePlant;
    // the first 40 s of NEDC's second ECE hill (launch, 15 km/h, stop, launch) and a
    // synthetic demand at urban speeds: the speeds give each sample its EM range and losses
    let d = nedc();
    let (a, b) = (45, 85);
    let v = d.v_mean[a..b].to_vec();
    let mut m = AccurateModel::default_for(1.0).unwrap();
    m.soc_min = 0.59;
    m.soc_max = 0.61;
    let mp = MachinePlant::new(m.clone(), &v);
    // the launches ask more than the EM alone gives (the ICE cannot yet run coupled): the
    // demand clipped to what the DP grid's moves deliver, as `hev reproduce chapter4` does
    let delta = 1.25e-5;
    let p: Vec<f64> = (a..b).map(|k| d.p_prop[k].min(mp.p_ice_max_at(k - a) + dp::max_em_power_on_grid_at(&mp, k - a, delta).unwrap())).collect();
    let s = convex::solve_interval_socp_machine(&mp, &p, 0.6, 0.6).unwrap();
    assert!(s.certificate().holds(1e-6), "{:?}", s.certificate());
    let value = s.solution.objective / 1e3;
    assert!((s.split.fuel - value).abs() < 1e-6 * value, "{} vs {value}", s.split.fuel);
    for (k, &vk) in v.iter().enumerate() {
        // the split is exact on the machine's curves, within its per-sample range
        let (lo, hi) = mp.p_em_range_at(k);
        let e = s.split.p_em[k];
        assert!(e >= lo - 1e-6 && e <= hi + 1e-6, "{k}: {e} not in [{lo}, {hi}]");
        let ds = s.split.soc[k + 1] - s.split.soc[k] + mp.battery_power_at(k, e) / mp.energy_capacity();
        assert!(ds.abs() < 1e-8, "{k}: {ds}");
        if vk == 0.0 {
            assert_eq!(e, 0.0);
        }
    }
    // DP on the same plant: a feasible path, never below the convex optimum, close to it
    let r = dp::solve(&mp, &p, 0.6, 0.6, DpGrid { delta, soc_lo: 0.0, soc_hi: 1.0 }).unwrap();
    assert!(r.split.fuel >= value - 1e-9 && r.split.fuel < value * (1.0 + 3e-3), "DP {} vs SOCP {value}", r.split.fuel);
}

#[test]
fn the_soft_end_equals_the_hard_one_when_reachable_and_spends_least_when_not() {
    use hev_optimize::machine::MachinePlant;
    let m = AccurateModel::default_for(1.0).unwrap();
    let d = nedc();
    let (a, b) = (45, 85);
    let mp = MachinePlant::new(m.clone(), &d.v_mean[a..b]);
    let p: Vec<f64> = (a..b).map(|k| d.p_prop[k].min(mp.max_propulsion_at(k - a) - 50.0)).collect();
    let p = &p[..];
    let hard = convex::solve_interval_socp_machine(&mp, p, 0.6, 0.6).unwrap();
    let soft = convex::solve_interval_socp_machine_soft(&mp, p, 0.6, 0.6, mpc::SOFT_END_PRICE_ML_PER_PCT).unwrap();
    assert!((soft.split.fuel - hard.split.fuel).abs() < 1e-6 * hard.split.fuel, "{} vs {}", soft.split.fuel, hard.split.fuel);
    assert!((soft.split.soc[p.len()] - 0.6).abs() < 1e-6);
    // a full-power launch after a stop: 5 s at rest, then 5 s of 0 -> 50 km/h at the ICE's
    // limit; the DC machine cannot charge at rest and hardly at launch speeds, so the
    // window cannot win back what the EM must add
    let v: Vec<f64> = (0..10).map(|k| if k < 5 { 0.0 } else { 2.8 * (k - 4) as f64 }).collect();
    let mp = MachinePlant::new(m.clone(), &v);
    let p: Vec<f64> = (0..10).map(|k| if k < 5 { 0.0 } else { mp.p_ice_max_at(k) + (0.5 * mp.p_em_range_at(k).1).min(4e3) }).collect();
    assert!(convex::solve_interval_socp_machine(&mp, &p, 0.55, 0.55).is_err());
    let s = convex::solve_interval_socp_machine_soft(&mp, &p, 0.55, 0.55, mpc::SOFT_END_PRICE_ML_PER_PCT).unwrap();
    let end = s.split.soc[p.len()];
    assert!(end < 0.55 && end > 0.54, "{end}");
    // the ICE at its maximum wherever the EM must add: no more discharge than needed
    for (k, &pk) in p.iter().enumerate().skip(5) {
        let ice = mp.p_ice_max_at(k);
        assert!(s.split.p_em[k] <= pk - ice + 1.0 || s.split.p_ice[k] < ice - 1.0, "{k}");
    }
}

#[test]
fn dp_with_engine_stop_is_no_worse_than_idling() {
    let p = synthetic(30, 5);
    let mut m = AccurateModel::default_for(1.0).unwrap();
    let grid = DpGrid { delta: 5e-5, soc_lo: 0.55, soc_hi: 0.65 };
    let idle = dp::solve(&m, &p, 0.6, 0.6, grid).unwrap();
    m.engine_can_stop = true;
    let stop = dp::solve(&m, &p, 0.6, 0.6, grid).unwrap();
    // stopping saves at least the idle fuel of the braking samples
    let braking = p.iter().filter(|&&x| x <= 0.0).count() as f64;
    assert!(stop.split.fuel < idle.split.fuel - 0.5 * braking * m.line.y()[0], "{} vs {}", stop.split.fuel, idle.split.fuel);
}

#[test]
fn ecms_sustains_charge_and_lies_between_the_bounds() {
    let d = nedc().slice(0, 400);
    let pb = LinearProblem::thesis(&d);
    let m = AccurateModel::default_for(1.0).unwrap();
    let params = Ecms::new(m.clone());
    // The policy: regenerate when braking, balance holds.
    let u = ecms_split(-10e3, 0.6, &params);
    assert!(u.p_em < -5e3 && u.p_ice == 0.0, "{u:?}");
    let u = ecms_split(20e3, 0.6, &params);
    assert!((20e3 - u.p_ice - u.p_em - u.p_brake).abs() < 1e-9);
    // Above the ICE's maximum with the EM's energy priced high, the cheapest feasible split is
    // the ICE at its maximum and the EM the rest, exactly (a kink of the candidates).
    let dear = Ecms { s0: 10.0, ..params.clone() };
    let p_max = m.p_ice_max();
    let u = ecms_split(p_max + 5e3, 0.6, &dear);
    assert!((u.p_em - 5e3).abs() < 1e-6 && (u.p_ice - p_max).abs() < 1e-6, "{u:?} for {} W (ICE max {p_max} W)", p_max + 5e3);
    // Never NaN out, whatever comes in.
    for (p, soc) in [(f64::NAN, 0.6), (1e4, f64::NAN), (f64::INFINITY, 0.6)] {
        let u = ecms_split(p, soc, &params);
        assert_eq!(u, ecms::PowerSplit::default());
    }
    // At the SOC limits: no discharge below soc_min, no charge above soc_max.
    assert!(ecms_split(10e3, m.soc_min, &params).p_em <= 0.0);
    assert!(ecms_split(-10e3, m.soc_max, &params).p_em >= 0.0);
    let (s0, run) = ecms::tune_s0(&params, &d.p_prop, 0.6);
    let end = run.soc[run.soc.len() - 1];
    assert!((end - 0.6).abs() < 1e-3, "s0 {s0}: end SOC {end}");
    // Against the optimum (LP on the accurate model over the whole window) and no EM.
    let opt = convex::solve_interval(&m, &d.p_prop, 0.6, 0.6, 24).unwrap().split.fuel;
    let none = convex::split_with_horizon(&m, &d, 0, convex::BatteryForm::Cone).unwrap().fuel;
    eprintln!("ECMS s0 {s0}: {} l; optimum {opt} l; no EM {none} l", run.fuel);
    assert!(run.fuel >= opt * (1.0 - 1e-3) && run.fuel < none, "{} {opt} {none}", run.fuel);
    // With the SOC feedback only (s0 = 1) the SOC stays in a band around the reference.
    let fb = ecms::simulate(&Ecms { k_p: 20.0, ..params }, &d.p_prop, 0.6);
    assert!(fb.soc.iter().all(|&s| (s - 0.6).abs() < 0.08));
    let _ = pb;
}

#[test]
fn mpc_with_a_full_window_reaches_the_optimum() {
    let p = synthetic(30, 9);
    let d = PowerDemand { ts: 1.0, p_prop: p.clone(), v_mean: vec![1.0; 30], distance: 30.0 };
    let pb = LinearProblem::thesis(&d);
    let opt = linear::solve_interval(&pb, &p, 0.6, 0.6).unwrap().split.fuel;
    let run = mpc::run(&pb, &p, 0.6, 30, |ahead, soc| mpc::mpc_step_linear(&pb, ahead, soc, 0.6)).unwrap();
    assert!((run.split.fuel - opt).abs() < 1e-6 * opt, "MPC {} vs {opt}", run.split.fuel);
    assert!((run.split.soc[30] - 0.6).abs() < 1e-6);
    assert_eq!(run.solve_times.len(), 30);
    // A short window is causal-ish and cannot do better.
    let short = mpc::run(&pb, &p, 0.6, 5, |ahead, soc| mpc::mpc_step_linear(&pb, ahead, soc, 0.6)).unwrap();
    assert!(short.split.fuel >= opt - 1e-9);
    // The accurate model, full window, also reaches its LP optimum (up to the tangent error).
    let m = AccurateModel::default_for(1.0).unwrap();
    let opt_a = convex::solve_interval(&m, &p, 0.6, 0.6, 24).unwrap().split.fuel;
    let run_a = mpc::run(&m, &p, 0.6, 30, |ahead, soc| mpc::mpc_step_accurate(&m, ahead, soc, 0.6, convex::BatteryForm::Tangents(24))).unwrap();
    assert!((run_a.split.fuel - opt_a).abs() < 2e-4 * opt_a, "MPC {} vs {opt_a}", run_a.split.fuel);
}

/// The quasi-static sample integrates rates over its period T_s: with a 2 s sample the accurate
/// model (and the machine plant built on it) burns twice the fuel of a 1 s sample and moves the
/// SOC twice as far (eq. 4.3: ΔSOC = −T_s P_batt / (Q U)), at the same powers.
#[test]
fn a_longer_sample_burns_and_charges_in_proportion() {
    let one = AccurateModel::default_for(1.0).unwrap();
    let two = AccurateModel::default_for(2.0).unwrap();
    let v = [8.0, 12.0];
    let (m1, m2) = (hev_optimize::machine::MachinePlant::new(one.clone(), &v), hev_optimize::machine::MachinePlant::new(two.clone(), &v));
    let plants: [(&dyn Plant, &dyn Plant); 2] = [(&one, &two), (&m1, &m2)];
    for (a, b) in plants {
        assert_eq!((a.ts(), b.ts()), (1.0, 2.0));
        for p_em in [-5e3, 3e3] {
            let (sa, sb) = (a.step_at(1, 20e3, p_em).unwrap(), b.step_at(1, 20e3, p_em).unwrap());
            assert!(sa.2 > 0.0 && (sb.2 - 2.0 * sa.2).abs() <= 1e-12 * sb.2, "{sa:?} {sb:?}");
            assert!(a.dsoc(p_em) != 0.0 && (b.dsoc(p_em) - 2.0 * a.dsoc(p_em)).abs() <= 1e-12 * b.dsoc(p_em).abs());
        }
    }
}

/// ECMS's split minimises the equivalent fuel rate H(P_em) = ψ(P_prop − P_em) + s λ_ref P_batt(P_em)
/// over the EM's range (the thesis's §5.2 equivalent fuel; Paganelli et al. 2002), checked by
/// brute force on a grid 300 times finer than the policy's 64 candidates: on the accurate model
/// (P_batt strictly convex, ψ a hull of kinks) the minimiser is often between the kinks, where
/// only the uniform candidates reach it, and never outside the EM's limits.
#[test]
fn ecms_minimises_the_equivalent_fuel_rate_over_the_em_range() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let (lo, hi) = m.p_em_range();
    let mut worst: f64 = 0.0;
    for s0 in [0.6, 0.8, 1.0, 1.3] {
        let params = Ecms { s0, k_p: 0.0, ..Ecms::new(m.clone()) };
        let lambda = s0 * params.lambda_ref;
        let h = |p: f64, e: f64| m.fuel_rate((p - e).max(0.0)) + lambda * m.battery_power(e);
        for p in [-12e3, -3e3, 2e3, 7e3, 15e3, 25e3, 40e3] {
            let u = ecms_split(p, 0.6, &params);
            assert!(u.p_em >= lo && u.p_em <= hi, "P_em {} W outside [{lo}, {hi}] W", u.p_em);
            // the fine grid, feasible for the ICE, and H's Lipschitz constant L on it
            let n = 20_000;
            let fine: Vec<(f64, f64)> = (0..=n).map(|i| lo + (hi - lo) * i as f64 / n as f64).filter(|&e| p - e <= m.p_ice_max).map(|e| (e, h(p, e))).collect();
            let best = fine.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            let lip = fine.windows(2).map(|w| ((w[1].1 - w[0].1) / (w[1].0 - w[0].0)).abs()).fold(0.0, f64::max);
            // a uniform grid of 64 points over [lo, hi] has one within Δ/2 of the minimiser
            let bound = lip * 0.5 * (hi - lo) / 63.0;
            let ours = h(p, u.p_em);
            assert!(ours <= best + bound, "s0 {s0}, {p} W: H({}) = {ours} above the minimum {best} + {bound}", u.p_em);
            worst = worst.max((ours - best) / bound);
        }
    }
    eprintln!("worst {worst} of the bound");
}

/// The SOC window of Table 4.1 (SOC_min ≤ SOC ≤ SOC_max) holds after every ECMS sample: just
/// above SOC_min with battery energy priced at nothing (s0 = 0, no feedback) discharging is
/// what H prefers, yet the next SOC, SOC + ΔSOC (eq. 4.3: −T_s P_batt / (Q_max U), written out
/// here), stays at or above SOC_min, and a charge that would leave SOC_min behind is allowed.
#[test]
fn ecms_never_discharges_below_the_soc_window() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let free = Ecms { s0: 0.0, k_p: 0.0, ..Ecms::new(m.clone()) };
    let cap = m.capacity_ah * 3600.0 * m.u;
    for p in [5e3, 15e3, 30e3] {
        // away from the bound the free battery is used
        assert!(ecms_split(p, 0.6, &free).p_em > 1e3, "{p} W");
        for soc in [m.soc_min, m.soc_min + 1e-5, m.soc_min + 1e-3] {
            let u = ecms_split(p, soc, &free);
            let next = soc - m.ts * m.battery_power(u.p_em) / cap;
            assert!(next >= m.soc_min - 1e-15, "{p} W at SOC {soc}: P_em {} W leaves SOC {next}", u.p_em);
        }
    }
    // below the window, charging (towards it) remains possible: priced high, it is chosen
    let dear = Ecms { s0: 5.0, k_p: 0.0, ..Ecms::new(m.clone()) };
    assert!(ecms_split(10e3, m.soc_min - 1e-3, &dear).p_em < 0.0);
}

/// The MPC step on the tangent form plans on the tangent LP (the battery curve replaced by the
/// maximum T of its tangents, an outer approximation), not on the exact cone. Reference: the
/// two-sample LP by brute force. With the end SOC fixed (eq. 4.4) its one freedom is the first
/// sample's battery power β (the second's is −β, eq. 4.3); for a battery power the cheapest EM
/// power is the largest e with T(e) ≤ β (T increasing; bisection), the ICE supplies the rest
/// within its limit, and the fuel is the hull's (eqs. 4.8/4.10). The step's first EM power,
/// taken back to its battery power on the exact curve (as the split reports it), must reach
/// the brute-force minimum over β. The second sample exceeds the ICE's limit, so the battery
/// must be charged first.
#[test]
fn the_tangent_form_mpc_step_plans_on_the_tangent_lp() {
    let m = AccurateModel::default_for(1.0).unwrap();
    let (lo, hi) = m.em_range();
    let t = m.battery_tangents(1);
    let tangent = |e: f64| max_affine(&t, e);
    let em_for = |beta: f64| {
        if tangent(lo) > beta {
            return None;
        }
        let (mut a, mut b) = (lo, hi);
        if tangent(hi) <= beta {
            return Some(hi);
        }
        for _ in 0..100 {
            let c = 0.5 * (a + b);
            if tangent(c) <= beta { a = c } else { b = c }
        }
        Some(a)
    };
    let sample = |p: f64, beta: f64| -> f64 {
        match em_for(beta) {
            Some(e) if p - e <= m.p_ice_max => m.ts * max_affine(&m.hull, (p - e).max(0.0)),
            _ => f64::INFINITY,
        }
    };
    let (b_lo, b_hi) = (-m.u * m.i_charge_max, m.u * m.i_discharge_max);
    for (p1, d) in [(5e3, 2e3), (15e3, 5e3), (30e3, 8e3)] {
        let p = [p1, m.p_ice_max + d];
        let fuel = |beta: f64| sample(p[0], beta) + sample(p[1], -beta);
        let n = 200_000;
        let best = (0..=n).map(|i| fuel(b_lo + (b_hi - b_lo) * i as f64 / n as f64)).fold(f64::INFINITY, f64::min);
        let (u, _) = mpc::mpc_step_accurate(&m, &p, 0.6, 0.6, convex::BatteryForm::Tangents(1)).unwrap();
        let ours = fuel(m.battery_power(u.p_em));
        assert!(ours <= best * (1.0 + 1e-6), "{p1} W then {} W: P_em {} W, fuel {ours} l vs the minimum {best} l", p[1], u.p_em);
    }
}
