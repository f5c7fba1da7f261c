//! The chapter-5 extensions on the NEDC: `cargo run --release -p hev-optimize --example
//! chapter5 -- OUT_DIR`. The horizon study on the accurate convex model, DP (global optimum,
//! also with the engine allowed to stop), ECMS and MPC, all on the quasi-static model, with
//! fuel in l/10 km; the splits go to OUT_DIR as CSV.

use hev_optimize::convex::{self, AccurateModel, BatteryForm, FuelCurve};
use hev_optimize::dp::{self, DpGrid};
use hev_optimize::ecms::{self, Ecms};
use hev_optimize::linear::{self, THESIS_TABLE_4_2};
use hev_optimize::model::{LinearProblem, PowerDemand, Split, Vehicle};
use hev_optimize::mpc;
use hev_physics::cycle::DriveCycle;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn save(dir: &Path, name: &str, s: &Split) -> Result<(), String> {
    let path = dir.join(format!("{name}.csv"));
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?);
    s.write_csv(&mut f).map_err(|e| format!("{}: {e}", path.display()))
}

/// ECMS on the NEDC: s0 tuned on the NEDC itself (non-causal reference), and s0 calibrated
/// on the UDDS then run with SOC feedback on the NEDC (causal).
fn report_ecms<P: hev_optimize::plant::Plant + Clone>(
    name: &str,
    e: &Ecms<P>,
    e_udds: &Ecms<P>,
    optimum: f64,
    d: &PowerDemand,
    udds: &PowerDemand,
    out: &Path,
) -> Result<(), String> {
    let per10 = 10_000.0 / d.distance;
    let (s0, tuned) = ecms::tune_s0(e, &d.p_prop, 0.6);
    let (s0u, _) = ecms::tune_s0(e_udds, &udds.p_prop, 0.6);
    println!(
        "  {name}: optimum {:.4}; s0 tuned on the NEDC itself ({s0:.4}): {:.4} (end SOC {:.4})",
        optimum * per10,
        tuned.fuel * per10,
        tuned.soc[tuned.soc.len() - 1]
    );
    save(out, &format!("ecms_{}_tuned", name.replace(' ', "_")), &tuned)?;
    for k_p in [0.0, 2.0, 10.0] {
        let run = ecms::simulate(&Ecms { s0: s0u, k_p, ..e.clone() }, &d.p_prop, 0.6);
        println!(
            "      s0 from the UDDS ({s0u:.4}), SOC feedback k_p = {k_p}: {:.4} (end SOC {:.4}, SOC range {:.3} .. {:.3})",
            run.fuel * per10,
            run.soc[run.soc.len() - 1],
            run.soc.iter().copied().fold(f64::MAX, f64::min),
            run.soc.iter().copied().fold(f64::MIN, f64::max)
        );
        save(out, &format!("ecms_{}_udds_kp{k_p}", name.replace(' ', "_")), &run)?;
    }
    Ok(())
}

fn main() -> Result<(), String> {
    let out = PathBuf::from(std::env::args().nth(1).ok_or("usage: chapter5 OUT_DIR")?);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles/NEDC.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let cycle = DriveCycle::from_csv(&text, "NEDC.csv")?;
    let d = PowerDemand::from_cycle(&cycle, &Vehicle::default(), 1.0)?;
    let per10 = 10_000.0 / d.distance;
    let pb = LinearProblem::thesis(&d);
    let m = AccurateModel::default_for(1.0)?;
    let (lo, hi) = m.em_range();
    println!(
        "accurate model: {} hull pieces of the engine's line (P_ice ≤ {:.1} kW, idle {:.4e} l/s); U {} V, R {:.2}/{:.2} Ω, η_em {}; P_em in [{:.2}, {:.2}] kW",
        m.hull.len(),
        m.p_ice_max / 1e3,
        m.line.y()[0],
        m.u,
        m.r_discharge,
        m.r_charge,
        m.eta_em,
        lo / 1e3,
        hi / 1e3
    );

    println!("\nHorizon study on the accurate convex model (battery as second-order cones, exact), l/10 km:");
    println!(" PH[s] | accurate FC | I[%]  | thesis model FC | thesis's own FC");
    let thesis_rows = linear::table_4_2(&pb, &d)?;
    let mut base = f64::NAN;
    for (r, th) in thesis_rows.iter().zip(THESIS_TABLE_4_2.iter()) {
        let s = convex::split_with_horizon(&m, &d, r.horizon, BatteryForm::Cone)?;
        let fc = s.fuel * per10;
        if r.ph_label == 0 {
            base = fc;
        }
        println!(" {:>5} | {:>11.4} | {:>5.2} | {:>15.4} | {:>6.3}", r.ph_label, fc, 100.0 * (1.0 - fc / base), r.fc_l_per_10km, th.1);
        save(&out, &format!("accurate_PH{}", r.ph_label), &s)?;
    }
    let acc_opt = convex::solve(&m, &d.p_prop, 0.6, 0.6, BatteryForm::Cone)?;
    let acc_lp_value = acc_opt.solution.objective / 1e3;
    let c = acc_opt.certificate();
    println!(
        "accurate SOCP whole cycle: objective {acc_lp_value:.6} l, split on the exact curves {:.6} l; certificate: primal {:.1e}, dual {:.1e}, cone/sign {:.1e}, gap {:.1e}",
        acc_opt.split.fuel, c.primal_residual, c.dual_residual, c.dual_sign_violation, c.relative_gap
    );
    let tang = convex::solve(&m, &d.p_prop, 0.6, 0.6, BatteryForm::Tangents(24))?;
    println!("  the same with 24 tangents per side (LP, a lower bound): objective {:.6} l", tang.solution.objective / 1e3);

    println!("\nDP over the whole NEDC (SOC grid on [0.45, 0.75]):");
    for (name, curve, stop) in
        [("hull fuel, idling", FuelCurve::Hull, false), ("line fuel, idling", FuelCurve::Line, false), ("line fuel, engine may stop", FuelCurve::Line, true)]
    {
        let mm = AccurateModel { fuel_curve: curve, engine_can_stop: stop, ..m.clone() };
        for delta in [1e-4, 5e-5, 2.5e-5] {
            let t = Instant::now();
            let r = dp::solve(&mm, &d.p_prop, 0.6, 0.6, DpGrid { delta, soc_lo: 0.45, soc_hi: 0.75 })?;
            let extra = if curve == FuelCurve::Hull { format!(", {:+.2e} vs the SOCP optimum", r.split.fuel / acc_lp_value - 1.0) } else { String::new() };
            println!(
                "  {name:<27} delta {delta:<7e} ({:>5} points, {:>5.1} s): {:.4} l/10km{extra}",
                r.grid_points,
                t.elapsed().as_secs_f64(),
                r.split.fuel * per10
            );
            if delta == 2.5e-5 {
                save(&out, &format!("dp_{}", name.replace([' ', ','], "_")), &r.split)?;
            }
        }
    }

    println!("\nECMS, fuel l/10 km and end SOC (optimum: the whole-cycle LP of the same model):");
    // s0 calibrated on another cycle (UDDS), then applied with SOC feedback on the NEDC: causal.
    let upath = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cycles/UDDS.csv");
    let utext = std::fs::read_to_string(&upath).map_err(|e| format!("{}: {e}", upath.display()))?;
    let udds = PowerDemand::from_cycle(&DriveCycle::from_csv(&utext, "UDDS.csv")?, &Vehicle::default(), 1.0)?;
    let thesis_opt = linear::solve_interval(&pb, &d.p_prop, 0.6, 0.6)?.split.fuel;
    report_ecms("thesis model", &Ecms::new(pb.clone()), &Ecms::new(LinearProblem::thesis(&udds)), thesis_opt, &d, &udds, &out)?;
    report_ecms("accurate model", &Ecms::new(m.clone()), &Ecms::new(m.clone()), acc_opt.split.fuel, &d, &udds, &out)?;

    println!("\nMPC (receding horizon, SOC back to 0.6 at each window's end, first element applied):");
    for n in [10usize, 30, 60, 120] {
        let run = mpc::run(&pb, &d.p_prop, 0.6, n, |a, soc| mpc::mpc_step_linear(&pb, a, soc, 0.6))?;
        let mean = run.solve_times.iter().sum::<f64>() / run.solve_times.len() as f64;
        println!(
            "  thesis model   N = {n:>3}: {:.4} l/10km (optimum {:.4}), end SOC {:.4}, {:.2} ms per step",
            run.split.fuel * per10,
            thesis_opt * per10,
            run.split.soc[run.split.soc.len() - 1],
            mean * 1e3
        );
        save(&out, &format!("mpc_thesis_N{n}"), &run.split)?;
    }
    for n in [10usize, 30, 60] {
        let run = mpc::run(&m, &d.p_prop, 0.6, n, |a, soc| mpc::mpc_step_accurate(&m, a, soc, 0.6, BatteryForm::Cone))?;
        let mean = run.solve_times.iter().sum::<f64>() / run.solve_times.len() as f64;
        println!(
            "  accurate model N = {n:>3} (cones): {:.4} l/10km (optimum {:.4}), end SOC {:.4}, {:.2} ms per step",
            run.split.fuel * per10,
            acc_opt.split.fuel * per10,
            run.split.soc[run.split.soc.len() - 1],
            mean * 1e3
        );
        save(&out, &format!("mpc_accurate_N{n}"), &run.split)?;
    }
    println!("\nwrote the splits to {}", out.display());
    Ok(())
}
