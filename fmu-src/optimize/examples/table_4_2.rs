//! Table 4.2 of the thesis on the NEDC: `cargo run --release -p hev-optimize --example
//! table_4_2 -- OUT_DIR [CYCLE.csv]`. Prints our table beside the thesis's and writes
//! table_4_2.csv, fig_4_3.csv and split_PH<ph>.csv (Figs. 4.4–4.8) to OUT_DIR.

use hev_optimize::dp::{self, DpGrid};
use hev_optimize::linear::{self, THESIS_TABLE_4_2};
use hev_optimize::model::{LinearProblem, PowerDemand, Vehicle};
use hev_physics::cycle::DriveCycle;
use std::path::PathBuf;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: table_4_2 OUT_DIR [CYCLE.csv]")?);
    let cycle_path = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../cycles/NEDC.csv"));
    let text = std::fs::read_to_string(&cycle_path).map_err(|e| format!("{}: {e}", cycle_path.display()))?;
    let cycle = DriveCycle::from_csv(&text, &cycle_path.display().to_string())?;
    let vehicle = Vehicle::default();
    let demand = PowerDemand::from_cycle(&cycle, &vehicle, 1.0)?;
    let pb = LinearProblem::thesis(&demand);
    println!(
        "{}: {} samples of {} s, {:.4} km; vehicle m = {} kg, C_d = {}, A = {} m², C_rr = {}, rho = {} kg/m³",
        cycle.name,
        demand.len(),
        demand.ts,
        demand.distance / 1e3,
        vehicle.mass,
        vehicle.c_d,
        vehicle.area,
        vehicle.c_rr,
        vehicle.rho_air
    );
    let e_pos: f64 = demand.p_prop.iter().map(|p| p.max(0.0)).sum::<f64>() * demand.ts;
    let e_neg: f64 = demand.p_prop.iter().map(|p| p.min(0.0)).sum::<f64>() * demand.ts;
    let p_max = demand.p_prop.iter().copied().fold(f64::MIN, f64::max);
    let p_min = demand.p_prop.iter().copied().fold(f64::MAX, f64::min);
    println!(
        "P_prop: max {:.2} kW, min {:.2} kW; positive energy {:.3} MJ, negative {:.3} MJ",
        p_max / 1e3,
        p_min / 1e3,
        e_pos / 1e6,
        e_neg / 1e6
    );
    println!(
        "limits: P_em in [{:.2}, {:.2}] kW (eta_em {}), P_ice in [0, {:.2}] kW, SOC in [{}, {}], SOC start = end = {}",
        pb.p_em_min / 1e3,
        pb.p_em_max / 1e3,
        pb.eta_em,
        pb.p_ice_max / 1e3,
        pb.soc_min,
        pb.soc_max,
        pb.soc_start
    );
    // The two readings of the idle term at PH = 0.
    let per10 = 10_000.0 / demand.distance;
    let idle_always: f64 = demand.p_prop.iter().map(|&p| pb.fuel(p.max(0.0))).sum();
    let idle_only_driving: f64 = demand.p_prop.iter().filter(|&&p| p > 0.0).map(|&p| pb.fuel(p)).sum();
    println!(
        "PH = 0 readings of eq. 4.7: constant term at every sample {:.4} l/10km; only while P_prop > 0 {:.4} l/10km; slope term alone {:.4} l/10km (thesis 0.593)",
        idle_always * per10,
        idle_only_driving * per10,
        e_pos * pb.psi1 * per10
    );
    let rows = linear::table_4_2(&pb, &demand)?;
    println!("\n PH[s] | horizon | FC[l/10km] |  I[%]  | thesis FC | thesis I | SOC range        | brake energy [MJ] | time [s]");
    for r in &rows {
        let th = THESIS_TABLE_4_2.iter().find(|x| x.0 == r.ph_label).map_or((f64::NAN, f64::NAN), |x| (x.1, x.2));
        let lo = r.split.soc.iter().copied().fold(f64::MAX, f64::min);
        let hi = r.split.soc.iter().copied().fold(f64::MIN, f64::max);
        let brake: f64 = r.split.p_brake.iter().sum::<f64>() * demand.ts / 1e6;
        println!(
            "{:>6} | {:>7} | {:>10.4} | {:>6.2} | {:>9.3} | {:>8.1} | {:.4} .. {:.4} | {:>17.3} | {:.3}",
            r.ph_label, r.horizon, r.fc_l_per_10km, r.improvement_pct, th.0, th.1, lo, hi, brake, r.solve_seconds
        );
    }
    // Independent checks of the whole-cycle optimum: the LP's dual certificate, and DP.
    let whole = linear::solve_interval(&pb, &demand.p_prop, pb.soc_start, pb.soc_start)?;
    let c = whole.certificate();
    println!(
        "\nwhole cycle LP ({} variables, {} iterations, {:.1} ms): fuel {:.6} l; certificate: primal {:.1e}, dual {:.1e}, gap {:.1e}",
        whole.lp.lp.n(),
        whole.solution.iterations,
        whole.solution.solve_time * 1e3,
        whole.split.fuel,
        c.primal_residual,
        c.dual_residual,
        c.relative_gap
    );
    for delta in [1e-3, 2e-4, 1e-4] {
        let t = std::time::Instant::now();
        let r = dp::solve(&pb, &demand.p_prop, pb.soc_start, pb.soc_start, DpGrid { delta, soc_lo: 0.4, soc_hi: 0.8 })?;
        println!(
            "DP on [0.4, 0.8], delta {delta:e} ({} points, {:.2} s): fuel {:.6} l, {:+.2e} relative to the LP",
            r.grid_points,
            t.elapsed().as_secs_f64(),
            r.split.fuel,
            r.split.fuel / whole.split.fuel - 1.0
        );
    }
    let mut narrow = pb.clone();
    narrow.soc_min = 0.4;
    narrow.soc_max = 0.8;
    let w = linear::split_with_horizon(&narrow, &demand, demand.len())?;
    println!("with the SOC window 0.4 .. 0.8 instead: whole-cycle fuel {:.6} l", w.fuel);
    // Sensitivity to the EM limits (the thesis, §4.4.3: 1.5 × the currents gives 23.8 %
    // instead of 20.6 % at PH = 100 s).
    let base0 = rows[0].fuel_l;
    println!("\nsensitivity of the improvement [%] to the EM limits:    PH = 100 s | PH = 1200 s");
    let variants: [(&str, f64, f64); 3] = [
        ("ours: eta U I_d, -U I_c / eta", pb.p_em_max, pb.p_em_min),
        ("1.5 x both currents (thesis: 23.8 % at 100 s)", 1.5 * pb.p_em_max, 1.5 * pb.p_em_min),
        ("U I without eta: +21.9 / -13.7 kW", pb.p_em_max / pb.eta_em, pb.p_em_min * pb.eta_em),
    ];
    for (name, hi, lo) in variants {
        let v = LinearProblem { p_em_max: hi, p_em_min: lo, ..pb.clone() };
        let f100 = linear::split_with_horizon(&v, &demand, 100)?.fuel;
        let f1200 = linear::split_with_horizon(&v, &demand, demand.len())?.fuel;
        println!("  {name:<50} {:>9.2} | {:>10.2}", 100.0 * (1.0 - f100 / base0), 100.0 * (1.0 - f1200 / base0));
    }
    linear::write_table_csvs(&rows, &out).map_err(|e| format!("{}: {e}", out.display()))?;
    // What a coarser sample time does to the whole-cycle optimum (the thesis had to raise it
    // at 1200 s and corrected by a factor).
    println!("\nwhole cycle with a coarser sample time (P_prop from the same cycle, eq. 4.2 over each sample):");
    for ts in [1.0, 2.0, 5.0, 10.0] {
        let dd = PowerDemand::from_cycle(&cycle, &vehicle, ts)?;
        let p2 = LinearProblem::thesis(&dd);
        let z = linear::split_with_horizon(&p2, &dd, 0)?.fuel;
        let w = linear::split_with_horizon(&p2, &dd, dd.len())?.fuel;
        println!(
            "  T_s = {ts:>4} s: PH0 {:.4}, whole cycle {:.4} l/10km, I = {:.2} %",
            z * 10_000.0 / dd.distance,
            w * 10_000.0 / dd.distance,
            100.0 * (1.0 - w / z)
        );
    }
    println!("\nwrote {}/table_4_2.csv, fig_4_3.csv, split_PH*.csv (the MPC beside Table 4.2 and the plots: hev reproduce chapter4)", out.display());
    Ok(())
}
