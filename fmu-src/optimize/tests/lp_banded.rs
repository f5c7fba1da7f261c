//! The banded interior-point solver of the thesis LP (`lp_banded`) checked independently
//! against Clarabel on random intervals (fixed seed): the same optimal fuel, a feasible split
//! (eqs. 4.1, 4.3, 4.4 and the bounds of Table 4.1), and its own primal–dual certificate
//! (`Lp::certificate`, from the problem data: residuals and the duality gap), also where SOC
//! bounds bind and where the interval is infeasible.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use hev_optimize::linear::{self, LpSolver};
use hev_optimize::model::{LinearProblem, PowerDemand};

mod common;

#[test]
fn the_banded_lp_solver_agrees_with_clarabel_on_random_intervals() {
    let mut worst_rel = 0.0f64;
    let (mut solved, mut infeasible) = (0, 0);
    for case in 0..40u64 {
        let n = 2 + (case as usize * 37) % 200;
        let p = common::synthetic(n, 1000 + case);
        let d = PowerDemand { ts: 1.0, p_prop: p.clone(), v_mean: vec![1.0; n], distance: n as f64 };
        let mut pb = LinearProblem::thesis(&d);
        // every third case: a narrow SOC window that binds; every fifth: another end SOC
        if case % 3 == 0 {
            pb.soc_min = 0.595;
            pb.soc_max = 0.606;
        }
        let soc_end = if case % 5 == 0 { 0.603 } else { 0.6 };
        let ours = linear::solve_interval_with(&pb, &p, 0.6, soc_end, LpSolver::Banded);
        let clarabel = linear::solve_interval_with(&pb, &p, 0.6, soc_end, LpSolver::Clarabel);
        match (ours, clarabel) {
            (Ok(a), Ok(b)) => {
                solved += 1;
                let cert = a.certificate();
                assert!(cert.holds(1e-8), "case {case}: {cert:?}");
                let rel = (a.split.fuel - b.split.fuel).abs() / b.split.fuel;
                worst_rel = worst_rel.max(rel);
                assert!(rel < 1e-8, "case {case}: {} vs Clarabel {}", a.split.fuel, b.split.fuel);
                let s = &a.split;
                assert!((s.soc[n] - soc_end).abs() < 1e-9 && (s.soc[0] - 0.6).abs() < 1e-12);
                for k in 0..n {
                    assert!((s.p_prop[k] - s.p_ice[k] - s.p_em[k] - s.p_brake[k]).abs() < 1e-3);
                    assert!(s.p_ice[k] >= 0.0 && s.p_ice[k] <= pb.p_ice_max + 1e-3 && s.p_brake[k] <= 0.0);
                    assert!(s.p_em[k] >= pb.p_em_min - 1e-3 && s.p_em[k] <= pb.p_em_max + 1e-3);
                    let dsoc = s.soc[k + 1] - s.soc[k] + pb.ts * s.p_em[k] / (pb.eta_em * pb.energy_capacity);
                    assert!(dsoc.abs() < 1e-10, "case {case} {k}: eq. 4.3 off by {dsoc}");
                    if k > 0 {
                        assert!(s.soc[k] >= pb.soc_min - 1e-9 && s.soc[k] <= pb.soc_max + 1e-9);
                    }
                }
            }
            (Err(a), Err(_)) => {
                infeasible += 1;
                assert!(a.contains("Infeasible"), "{a}");
            }
            (a, b) => panic!("case {case}: banded {:?} vs Clarabel {:?}", a.map(|s| s.split.fuel), b.map(|s| s.split.fuel)),
        }
    }
    eprintln!("{solved} solved, {infeasible} infeasible, worst relative fuel difference {worst_rel:e}");
    assert!(solved >= 30);
    // a plainly infeasible interval
    let mut pb = LinearProblem::thesis(&PowerDemand { ts: 1.0, p_prop: vec![1.0], v_mean: vec![1.0], distance: 1.0 });
    pb.p_ice_max = 1e3;
    let e = linear::solve_interval_with(&pb, &[50e3, 50e3, 50e3], 0.6, 0.6, LpSolver::Banded).unwrap_err();
    assert!(e.contains("Infeasible"), "{e}");
}

#[test]
fn the_banded_lp_solver_gives_the_whole_nedc_optimum() {
    let d = common::nedc();
    let pb = LinearProblem::thesis(&d);
    let a = linear::solve_interval_with(&pb, &d.p_prop, 0.6, 0.6, LpSolver::Banded).unwrap();
    assert!(a.certificate().holds(1e-9), "{:?}", a.certificate());
    // the README's whole-cycle figure (Table 4.2, 0.4356 l/10 km) and the exact structural optimum
    let ex = hev_optimize::exact::optimal_interval(&pb, &d.p_prop, 0.6).unwrap();
    assert!((a.split.fuel - ex.fuel).abs() < 1e-8 * ex.fuel, "{} vs {}", a.split.fuel, ex.fuel);
    assert!((a.split.fuel / (d.distance / 1e4) - 0.4356).abs() < 5e-5);
}
