//! Solve-time benchmarks (criterion): `cargo bench -p hev-optimize` (about 3 min on 2 cores);
//! one group: `cargo bench -p hev-optimize -- dp_vs_grid`. All on the NEDC at 1 s samples.
//!
//! - `thesis_lp_vs_horizon`: the LP of Table 4.1 (`linear::solve_interval`) for one interval
//!   from t = 0, SOC 0.6 → 0.6, horizon 10 … 1180 s (the whole cycle); throughput = samples.
//! - `accurate_vs_horizon`: the accurate convex model (`convex::solve`) as an SOCP (`Cone`) and
//!   as an LP with 24 tangents per side (`Tangents(24)`).
//! - `dp_vs_grid`: `dp::solve` over the whole NEDC, SOC grid on [0.45, 0.75], δ 1e-3 … 1e-4;
//!   the parameter is the number of grid points; thesis model and accurate model with the
//!   operating-line fuel and the engine allowed to stop (the non-convex case only DP solves).
//! - `mpc_step`: one receding-horizon step (`mpc::mpc_step_linear`, `mpc::mpc_step_accurate`
//!   with `Cone`), window N = 10/30/60/120 s, at t = 100 s (SOC 0.6) and at the closed loop's
//!   worst step ([`WORST`]).
//! - `ecms_call`: one `ecms::ecms_split` call (accurate model, 69 candidates), and a sweep
//!   over the NEDC's 1180 samples (throughput = calls).
//!
//! `HEV_BENCH_FIND_WORST=1 cargo bench -p hev-optimize -- mpc_step --list` runs the MPC closed
//! loops (about 1.5 min) and prints the worst step of each: the table [`WORST`] is its output
//! (without `--list` the timing follows).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use hev_optimize::convex::{self, AccurateModel, BatteryForm, FuelCurve};
use hev_optimize::dp::{self, DpGrid};
use hev_optimize::ecms::{Ecms, PowerSplit, ecms_split};
use hev_optimize::linear::{self, LpSolver};
use hev_optimize::model::{LinearProblem, PowerDemand};
use hev_optimize::mpc;
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/common/mod.rs"]
mod common;

const HORIZONS: [usize; 8] = [10, 30, 60, 120, 300, 600, 900, 1180];
const ACCURATE_HORIZONS: [usize; 7] = [10, 30, 60, 120, 300, 600, 1180];
const MPC_WINDOWS: [usize; 4] = [10, 30, 60, 120];
const DP_DELTAS: [f64; 4] = [1e-3, 5e-4, 2e-4, 1e-4];

struct Setup {
    demand: PowerDemand,
    pb: LinearProblem,
    acc: AccurateModel,
}

fn setup() -> Setup {
    let demand = common::nedc();
    let pb = LinearProblem::thesis(&demand);
    let acc = AccurateModel::default_for(demand.ts).unwrap();
    Setup { demand, pb, acc }
}

fn thesis_lp_vs_horizon(c: &mut Criterion) {
    let s = setup();
    let mut g = c.benchmark_group("thesis_lp_vs_horizon");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for h in HORIZONS {
        let p = &s.demand.p_prop[..h];
        let r = linear::solve_interval(&s.pb, p, 0.6, 0.6).unwrap();
        eprintln!("thesis LP, horizon {h} s: {} variables, {} iterations", r.lp.lp.n(), r.solution.iterations);
        g.throughput(Throughput::Elements(h as u64));
        let r = linear::solve_interval_with(&s.pb, p, 0.6, 0.6, LpSolver::Banded).unwrap();
        eprintln!("  banded interior point: {} iterations, fuel {:.9} l (Clarabel {:.9} l)", r.solution.iterations, r.split.fuel, linear::solve_interval(&s.pb, p, 0.6, 0.6).unwrap().split.fuel);
        for (name, solver) in [("clarabel", LpSolver::Clarabel), ("banded", LpSolver::Banded)] {
            g.bench_with_input(BenchmarkId::new(name, h), p, |b, p| b.iter(|| linear::solve_interval_with(&s.pb, black_box(p), 0.6, 0.6, solver).unwrap()));
        }
    }
    g.finish();
}

fn accurate_vs_horizon(c: &mut Criterion) {
    let s = setup();
    let mut g = c.benchmark_group("accurate_vs_horizon");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for (name, form) in [("cone", BatteryForm::Cone), ("tangents24", BatteryForm::Tangents(24))] {
        for h in ACCURATE_HORIZONS {
            let p = &s.demand.p_prop[..h];
            let r = convex::solve(&s.acc, p, 0.6, 0.6, form).unwrap();
            eprintln!("accurate {name}, horizon {h} s: {} variables, {} iterations", r.lp.lp.n(), r.solution.iterations);
            g.throughput(Throughput::Elements(h as u64));
            g.bench_with_input(BenchmarkId::new(name, h), p, |b, p| b.iter(|| convex::solve(&s.acc, black_box(p), 0.6, 0.6, form).unwrap()));
        }
    }
    g.finish();
}

fn dp_vs_grid(c: &mut Criterion) {
    let s = setup();
    let mut stop = s.acc.clone();
    stop.fuel_curve = FuelCurve::Line;
    stop.engine_can_stop = true;
    let mut g = c.benchmark_group("dp_vs_grid");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    let plants: [(&str, &dyn hev_optimize::plant::Plant); 2] = [("thesis", &s.pb), ("accurate_engine_stop", &stop)];
    for (name, plant) in plants {
        for delta in DP_DELTAS {
            let grid = DpGrid { delta, soc_lo: 0.45, soc_hi: 0.75 };
            let r = dp::solve(plant, &s.demand.p_prop, 0.6, 0.6, grid).unwrap();
            eprintln!(
                "DP {name}, delta {delta:e}: {} grid points, {} transitions, fuel {:.6} l",
                r.grid_points, r.transitions_evaluated, r.split.fuel
            );
            g.throughput(Throughput::Elements(r.transitions_evaluated));
            g.bench_with_input(BenchmarkId::new(name, r.grid_points), &grid, |b, &grid| {
                b.iter(|| dp::solve(plant, black_box(&s.demand.p_prop), 0.6, 0.6, grid).unwrap())
            });
        }
    }
    g.finish();
}

/// The worst step of each MPC closed loop over the NEDC (from SOC 0.6, target 0.6): the one
/// with the most interior-point work, iterations × window length (the time per iteration
/// grows with the window). (model, N, step k = t [s], the closed loop's SOC there, iterations);
/// found with `HEV_BENCH_FIND_WORST=1`. Iterations are deterministic, solve times on a shared
/// machine are not, so the worst is not chosen by time. No step needed the fallback. The SOC
/// is kept at full precision: the SOCP's iteration count is sensitive to it (from SOC
/// 0.6 + 8e-13 the N = 10 step at t = 6 s takes 27 iterations, from 0.6 exactly 23).
const WORST: [(&str, usize, usize, f64, u32); 8] = [
    ("thesis", 10, 77, 0.5991993627706802, 9),
    ("thesis", 30, 20, 0.5968574031280617, 9),
    ("thesis", 60, 41, 0.6068170662999794, 9),
    ("thesis", 120, 0, 0.6, 9),
    ("accurate", 10, 6, 0.6000000000008255, 27),
    ("accurate", 30, 1070, 0.6000000000125596, 32),
    ("accurate", 60, 1126, 0.529957856196565, 37),
    ("accurate", 120, 1069, 0.5775035560512362, 42),
];

/// Runs the closed loops and prints [`WORST`].
fn find_worst(s: &Setup) {
    for model in ["thesis", "accurate"] {
        for n in MPC_WINDOWS {
            // (work, k, soc, iterations)
            let mut worst = (0u64, 0usize, 0.0f64, 0u32);
            let mut k = 0usize;
            let first = |sp: &hev_optimize::model::Split| PowerSplit { p_ice: sp.p_ice[0], p_em: sp.p_em[0], p_brake: sp.p_brake[0] };
            let mut step = |ahead: &[f64], soc: f64| -> Result<(PowerSplit, f64), String> {
                // as mpc::mpc_step_linear / mpc_step_accurate, counting iterations
                let (u, it) = if model == "thesis" {
                    let (r, extra) = match linear::solve_interval(&s.pb, ahead, soc, 0.6) {
                        Ok(r) => (r, 0),
                        Err(_) => (linear::solve_interval(&s.pb, ahead, soc, soc)?, 1000),
                    };
                    (first(&r.split), r.solution.iterations + extra)
                } else {
                    let (r, extra) = match convex::solve(&s.acc, ahead, soc, 0.6, BatteryForm::Cone) {
                        Ok(r) => (r, 0),
                        Err(_) => (convex::solve(&s.acc, ahead, soc, soc, BatteryForm::Cone)?, 1000),
                    };
                    (first(&r.split), r.solution.iterations + extra)
                };
                let work = u64::from(it) * ahead.len() as u64;
                if work > worst.0 {
                    worst = (work, k, soc, it);
                }
                k += 1;
                Ok((u, 0.0))
            };
            if model == "thesis" {
                mpc::run(&s.pb, &s.demand.p_prop, 0.6, n, &mut step).unwrap();
            } else {
                mpc::run(&s.acc, &s.demand.p_prop, 0.6, n, &mut step).unwrap();
            }
            println!("    (\"{model}\", {n}, {}, {:?}, {}),", worst.1, worst.2, worst.3);
        }
    }
}

fn mpc_step(c: &mut Criterion) {
    let s = setup();
    if std::env::var_os("HEV_BENCH_FIND_WORST").is_some() {
        find_worst(&s);
    }
    let p = &s.demand.p_prop;
    let window = |k: usize, n: usize| &p[k..(k + n).min(p.len())];
    let mut g = c.benchmark_group("mpc_step");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for &(model, n, k_worst, soc_worst, it_worst) in &WORST {
        for (at, k, soc) in [("t100", 100, 0.6), ("worst", k_worst, soc_worst)] {
            let ahead = window(k, n);
            let id = BenchmarkId::new(format!("{model}_{at}"), n);
            let iterations = if model == "thesis" {
                linear::solve_interval(&s.pb, ahead, soc, 0.6).map(|r| r.solution.iterations)
            } else {
                convex::solve(&s.acc, ahead, soc, 0.6, BatteryForm::Cone).map(|r| r.solution.iterations)
            };
            let found = if at == "worst" { format!(" (closed loop: {it_worst})") } else { String::new() };
            eprintln!("MPC {model} N = {n} at t = {k} s, SOC {soc}: window {} samples, iterations {iterations:?}{found}", ahead.len());
            if model == "thesis" {
                g.bench_with_input(id, ahead, |b, ahead| b.iter(|| mpc::mpc_step_linear(&s.pb, black_box(ahead), soc, 0.6).unwrap()));
            } else {
                g.bench_with_input(id, ahead, |b, ahead| {
                    b.iter(|| mpc::mpc_step_accurate(&s.acc, black_box(ahead), soc, 0.6, BatteryForm::Cone).unwrap())
                });
            }
        }
    }
    g.finish();
}

/// The Controller's online MPC (`mpc::mpc_step_machine`: the DC machine, N = 60, the demand
/// clipped as `online::OnlinePolicy::with_dc_machine` clips it), structured solver against
/// Clarabel: at t = 100 s (SOC 0.6), at t = 839 s (SOC 0.5916, the closed loop's: a window
/// that must burn a surplus, first element at the EM's limit) and at t = 1145 s (SOC 0.6: the final
/// deceleration's surplus, first element not unique: the structured solver delegates).
fn mpc_machine(c: &mut Criterion) {
    use hev_optimize::machine::MachinePlant;
    use hev_physics::controller::ControllerParameters;
    let s = setup();
    let (d, _, _) = s.demand.clipped(s.acc.max_propulsion_power() * (1.0 - 1e-3));
    let mp = MachinePlant::for_controller(s.acc.clone(), &d.v_mean, &ControllerParameters::default());
    let d = d.clipped_by(|k| {
        let max = mp.max_propulsion_at(k);
        (max - (1e-3 * max).max(50.0)).max(0.0)
    }).0;
    let mut g = c.benchmark_group("mpc_machine");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    let n = 60;
    for (at, k, soc) in [("t100", 100, 0.6), ("t839", 839, 0.5915984083651924), ("t1145", 1145, 0.6000000003418006)] {
        let ahead = &d.p_prop[k..(k + n).min(d.len())];
        let w = mp.window(k, k + ahead.len());
        eprintln!("MPC machine N = {n} at t = {k} s, SOC {soc}: structured {:?}", match hev_optimize::budget::solve_machine(&w, ahead, soc, 0.6) {
            hev_optimize::budget::Outcome::Solved(r) => format!("solved ({} root-find iterations)", r.iterations),
            other => format!("{other:?}"),
        });
        for (name, solver) in [("structured", mpc::Solver::Structured), ("clarabel", mpc::Solver::Clarabel)] {
            g.bench_with_input(BenchmarkId::new(format!("{name}_{at}"), n), ahead, |b, ahead| {
                b.iter(|| mpc::mpc_step_machine_with(&mp, k, black_box(ahead), soc, 0.6, solver).unwrap())
            });
        }
    }
    g.finish();
}

fn ecms_call(c: &mut Criterion) {
    let s = setup();
    let e = Ecms::new(s.acc.clone());
    let mut g = c.benchmark_group("ecms_call");
    g.warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for (name, p_prop) in [("drive_15kW", 15e3), ("brake_-8kW", -8e3)] {
        g.bench_function(name, |b| b.iter(|| ecms_split(black_box(p_prop), black_box(0.6), &e)));
    }
    g.throughput(Throughput::Elements(s.demand.len() as u64));
    g.bench_function("nedc_sweep", |b| {
        b.iter(|| {
            let mut sink = 0.0;
            for (k, &p) in s.demand.p_prop.iter().enumerate() {
                sink += ecms_split(black_box(p), 0.6 + 1e-5 * k as f64, &e).p_em;
            }
            sink
        })
    });
    g.finish();
}

criterion_group!(benches, thesis_lp_vs_horizon, accurate_vs_horizon, dp_vs_grid, mpc_step, mpc_machine, ecms_call);
criterion_main!(benches);
