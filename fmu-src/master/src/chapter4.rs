//! The experiments of thesis chapter 4 and of the extensions its chapter 5 asks for:
//!
//! - Table 4.2: the horizon study of the thesis's linear problem on the NEDC (hev-optimize).
//! - The all-strategies table: the rule-based strategies of chapter 3, ECMS, MPC at several
//!   horizons and the dynamic-programming optimum replayed, each running in the dynamic
//!   co-simulation of the parallel vehicle, on NEDC, US06, UDDS and WLTC3b, against the DP
//!   optimum of the quasi-static model (the lower bound on that model).
//! - The validation of 4.4.4: an optimizer's split replayed open loop on the dynamic vehicle
//!   (Controller strategy `replay`), its fuel and SOC trace against the prediction (Fig. 4.9).

use crate::plot::{Series, panels};
use cosim::ssp::Value;
use crate::study::{self, Results, SimOptions, Summary, write_atomic};
use crate::vehicle::{Machines, Topology, VehicleConfig};
use hev_optimize::convex::{AccurateModel, FuelCurve};
use hev_optimize::dp::{self, DpGrid};
use hev_optimize::machine::MachinePlant;
use hev_optimize::plant::Plant;
use hev_optimize::model::{LinearProblem, PowerDemand, Split, Vehicle};
use hev_physics::cycle::DriveCycle;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The cycles of the all-strategies table.
pub const CYCLES: [&str; 4] = ["NEDC", "US06", "UDDS", "WLTC3b"];
/// The MPC prediction horizons of the table \[s\].
pub const MPC_HORIZONS_S: [u32; 4] = [10, 30, 60, 120];
/// SOC at the start, and the target at the end, of every run (4.4).
pub const SOC_REF: f64 = 0.6;
/// The DP's SOC grid: spacing, and the Battery's whole BMS window (the grid error at 1e-4 is
/// below 1e-5 relative on the NEDC, hev-optimize README).
pub const DP_GRID: DpGrid = DpGrid { delta: 1e-4, soc_lo: 0.1, soc_hi: 0.9 };
/// Above this speed error [km/h RMS] a run is marked as having driven a gentler cycle.
const SLOWER_DRIVE_KMH: f64 = 3.0;
/// The end-SOC offset of the DP runs that price a SOC deviation [-].
const DP_SENSITIVITY: f64 = 0.01;

/// The EM of the quasi-static model the DP optimizes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EmModel {
    /// The ElectricMachine FMU's DC machine in steady state, at the speed of each sample
    /// (`hev_optimize::machine::MachinePlant`): the reference of the table.
    DcMachine,
    /// The accurate convex model's constant η_em = 0.9 (`AccurateModel`).
    ConstantEfficiency,
}

impl EmModel {
    pub fn label(self) -> &'static str {
        match self {
            EmModel::DcMachine => "DP optimum (DC machine)",
            EmModel::ConstantEfficiency => "DP optimum (eta_em 0.9)",
        }
    }
}

/// A DP optimum of the quasi-static model on one cycle.
#[derive(Debug, Clone)]
pub struct DpReference {
    pub em: EmModel,
    pub split: Split,
    /// Distance of the quasi-static cycle \[m\].
    pub distance_m: f64,
    /// Fuel of the optimum from SOC_REF back to SOC_REF \[l\].
    pub fuel_l: f64,
    /// The optimum's marginal fuel of charge dJ/dSOC_end [l per unit SOC], by central
    /// difference of DP runs ending at SOC_REF ± 0.01 (one-sided, or a smaller step, where an
    /// end SOC cannot be reached): the price of a run's SOC deviation.
    pub fuel_per_soc: f64,
    /// Samples whose demand exceeds what ICE and EM give together (on the DP's grid), clipped
    /// to it, and the energy not delivered \[J\].
    pub clipped_samples: usize,
    pub clipped_energy_j: f64,
    pub seconds: f64,
}

impl DpReference {
    pub fn l_per_10km(&self) -> f64 {
        self.fuel_l / self.distance_m * 1e4
    }

    /// Fuel of a run corrected to zero SOC change with the optimum's marginal fuel of charge.
    pub fn soc_corrected_fuel(&self, fuel_l: f64, soc_start: f64, soc_end: f64) -> f64 {
        fuel_l + self.fuel_per_soc * (soc_start - soc_end)
    }
}

/// The quasi-static model the DP optimizes: the accurate convex model's parts (the Engine's
/// optimal operating line, battery resistance, η_em 0.9) with the engine allowed to stop —
/// the dynamic vehicle's parallel strategies stop it too.
pub fn dp_model() -> Result<AccurateModel, String> {
    Ok(AccurateModel { fuel_curve: FuelCurve::Line, engine_can_stop: true, ..AccurateModel::default_for(1.0)? })
}

/// The demand without what the ICE and the EM cannot deliver together at each sample (on the
/// DP grid's moves): the demand, the samples clipped and the energy not delivered [J].
fn deliverable(plant: &dyn Plant, full: &PowerDemand) -> (PowerDemand, usize, f64) {
    full.clipped_by(|k| plant.p_ice_max_at(k) + dp::max_em_power_on_grid_at(plant, k, DP_GRID.delta).unwrap_or(0.0))
}

/// The DP optimum on `cycle` (1 s samples, the Driveline's road load) with the EM model `em`
/// (the DC machine: the parallel EM of the machine set `machines`).
pub fn dp_reference(cycle: &DriveCycle, em: EmModel, machines: Machines) -> Result<DpReference, String> {
    let start = std::time::Instant::now();
    let base = dp_model()?;
    let full = PowerDemand::from_cycle(cycle, &Vehicle::default(), 1.0)?;
    let plant: Box<dyn Plant> = match em {
        EmModel::DcMachine => {
            let c = hev_physics::controller::ControllerParameters { em: machines.traction(Topology::Parallel), ..Default::default() };
            Box::new(MachinePlant::for_controller(base.clone(), &full.v_mean, &c))
        }
        EmModel::ConstantEfficiency => Box::new(base.clone()),
    };
    let (demand, clipped_samples, clipped_energy_j) = deliverable(plant.as_ref(), &full);
    let solve = |end: f64| dp::solve(plant.as_ref(), &demand.p_prop, SOC_REF, end, DP_GRID).map_err(|e| format!("DP ({}) on {}: {e}", em.label(), cycle.name));
    let opt = solve(SOC_REF)?;
    // The price of charge: a central difference, one-sided where one side cannot be reached
    // (a short cycle may not be able to charge 0.01 more), smaller steps if neither can.
    let mut fuel_per_soc = None;
    for d in [DP_SENSITIVITY, DP_SENSITIVITY / 2.0, DP_SENSITIVITY / 5.0, DP_SENSITIVITY / 10.0] {
        fuel_per_soc = match (solve(SOC_REF + d), solve(SOC_REF - d)) {
            (Ok(up), Ok(down)) => Some((up.split.fuel - down.split.fuel) / (2.0 * d)),
            (Ok(up), Err(_)) => Some((up.split.fuel - opt.split.fuel) / d),
            (Err(_), Ok(down)) => Some((opt.split.fuel - down.split.fuel) / d),
            (Err(_), Err(_)) => None,
        };
        if fuel_per_soc.is_some() {
            break;
        }
    }
    let fuel_per_soc = fuel_per_soc.ok_or_else(|| format!("DP ({}) on {}: no end SOC near {SOC_REF} but itself is reachable", em.label(), cycle.name))?;
    Ok(DpReference {
        em,
        fuel_l: opt.split.fuel,
        fuel_per_soc,
        split: opt.split,
        distance_m: demand.distance,
        clipped_samples,
        clipped_energy_j,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Table 4.2 of the thesis (the predictive optimization on NEDC, the cycle split into intervals
/// of PH seconds, SOC start = end = 0.6 in each), solved with `hev_optimize` at the full 1 s
/// sample time, beside the thesis's numbers and the receding-horizon MPC with the same window
/// (4.4.5); CSVs and plots of Fig. 4.3 and of the splits (Figs 4.4–4.8). Gives the table's text.
pub fn table_4_2(opts: &SimOptions, out: &Path) -> Result<String, String> {
    use hev_optimize::linear::{THESIS_TABLE_4_2, table_4_2, write_table_csvs};
    use hev_optimize::mpc;
    crate::outdir::ensure_folder(out, "--out")?;
    let cycle = study::load_cycle(&opts.fmu_dir, "NEDC")?;
    let vehicle = Vehicle::default();
    let demand = PowerDemand::from_cycle(&cycle, &vehicle, 1.0)?;
    let pb = LinearProblem::thesis(&demand);
    let rows = table_4_2(&pb, &demand)?;
    write_table_csvs(&rows, out).map_err(|e| format!("{}: {e}", out.display()))?;
    let base = rows.first().map_or(f64::NAN, |r| r.fuel_l);
    let mut t = String::from(
        "Table 4.2: optimal fuel consumption vs prediction horizon, NEDC, 1 s samples, linear fuel model (4.7); beside it the receding-horizon MPC (4.4.5) with a window of the same length, re-solved every second (quasi-static, the same model)\n\n\
         | PH [s] | FC [l/10 km] | I [%] | thesis FC | thesis I [%] | solve time [ms] | MPC FC [l/10 km] | MPC I [%] | MPC mean step [ms] |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut mpc_csv = String::from("PH_s,MPC_FC_l_per_10km,MPC_I_pct,MPC_mean_step_ms\n");
    let mut mpc_points = Vec::new();
    for r in &rows {
        let th = THESIS_TABLE_4_2.iter().find(|x| x.0 == r.ph_label);
        // the MPC over the whole cycle is the whole-cycle optimum; at PH 0 there is no window
        let m = if (10..=300).contains(&r.ph_label) {
            let run = mpc::run(&pb, &demand.p_prop, pb.soc_start, r.horizon, |a, soc| mpc::mpc_step_linear(&pb, a, soc, pb.soc_start))?;
            let ms = run.solve_times.iter().sum::<f64>() / run.solve_times.len().max(1) as f64 * 1e3;
            let i = 100.0 * (1.0 - run.split.fuel / base);
            let _ = writeln!(mpc_csv, "{},{},{i},{ms}", r.ph_label, run.split.fuel / demand.distance * 1e4);
            mpc_points.push((f64::from(r.ph_label), i));
            format!("{:.4} | {i:.2} | {ms:.2}", run.split.fuel / demand.distance * 1e4)
        } else {
            "– | – | –".to_owned()
        };
        let _ = writeln!(
            t,
            "| {} | {:.4} | {:.2} | {} | {} | {:.1} | {m} |",
            r.ph_label,
            r.fc_l_per_10km,
            r.improvement_pct,
            th.map_or("".into(), |x| format!("{:.3}", x.1)),
            th.map_or("".into(), |x| format!("{:.1}", x.2)),
            r.solve_seconds * 1e3
        );
    }
    write_atomic(&out.join("table_4_2.md"), &t)?;
    write_atomic(&out.join("fig_4_3_mpc.csv"), &mpc_csv)?;
    if opts.plots {
        let pick = |f: fn(&hev_optimize::linear::HorizonRow) -> Option<f64>| rows.iter().filter_map(|r| f(r).map(|y| (f64::from(r.ph_label), y))).collect::<Vec<_>>();
        panels(
            &out.join("fig_4_3.png"),
            "Improvement in fuel consumption vs prediction horizon, NEDC (thesis Fig. 4.3)",
            "prediction horizon [s]",
            &[(
                "improvement over PH 0 [%]",
                vec![
                    Series { name: "block optimization (Table 4.2), this work", points: pick(|r| Some(r.improvement_pct)) },
                    Series { name: "thesis Table 4.2", points: pick(|r| THESIS_TABLE_4_2.iter().find(|x| x.0 == r.ph_label).map(|x| x.2)) },
                    Series { name: "receding-horizon MPC, window PH", points: mpc_points },
                ],
            )],
        )?;
        // Figs 4.4–4.8: the splits at PH 0, 30, 80, 120 and the whole cycle
        for r in rows.iter().filter(|r| [0, 30, 80, 120, 1200].contains(&r.ph_label)) {
            let s = &r.split;
            let series = |v: &[f64]| sample_midpoints_kw(s.ts, v);
            panels(
                &out.join(format!("fig_split_PH{}.png", r.ph_label)),
                &format!("Power split, prediction horizon {} s, NEDC (thesis Figs 4.4-4.8)", r.ph_label),
                "time [s]",
                &[
                    (
                        "power [kW]",
                        vec![
                            Series { name: "P_prop", points: series(&s.p_prop) },
                            Series { name: "P_ice", points: series(&s.p_ice) },
                            Series { name: "P_em", points: series(&s.p_em) },
                            Series { name: "P_brake", points: series(&s.p_brake) },
                        ],
                    ),
                    ("SOC [-]", vec![Series { name: "SOC", points: s.soc.iter().enumerate().map(|(k, x)| (k as f64 * s.ts, *x)).collect() }]),
                ],
            )?;
        }
    }
    Ok(t)
}

/// Runs one labelled co-simulation with its progress display; called from several threads at
/// once (`--jobs`).
pub type Progress<'a> =
    dyn Fn(&str, &mut dyn FnMut(&mut dyn FnMut(u64, u64)) -> Result<(Summary, Results), String>) -> Result<(Summary, Results), String> + Sync + 'a;

/// `hev reproduce chapter4`: Table 4.2, then every strategy on `cycles` in the co-simulation
/// with the DP reference and the 4.4.4 validation; the pieces that do not depend on one another
/// run on `jobs` threads (the files and tables are the same for any `jobs`).
pub fn run(opts: &SimOptions, out: &Path, cycles: &[String], machine_sets: &[Machines], jobs: usize, progress: &Progress) -> Result<(), String> {
    // a stop that is no time (inf, NaN, 0, negative) is refused before any work, as `simulate`
    // refuses it (the cycles are cut at a finite stop)
    if let Some(stop) = opts.stop_time {
        crate::check::positive("--stop", stop)?;
    }
    crate::outdir::ensure_folder(out, "--out")?;
    let (table, rest) = strategies(opts, out, cycles, machine_sets, jobs, progress, true)?;
    if let Some(t) = table {
        println!("{t}");
    }
    print!("{rest}");
    Ok(())
}

/// One co-simulated strategy.
#[derive(Debug, Clone, PartialEq)]
pub enum Run {
    /// A chapter-3 strategy (excluding, mixed) with its speed limit for the cycle.
    Rule(&'static str),
    Ecms,
    Mpc(u32),
    /// An optimizer's split replayed open loop (4.4.4), from its file.
    Replay(Box<Plan>),
}

/// A split to replay and what it predicts.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub label: String,
    pub schedule: PathBuf,
    pub split: Split,
    /// Distance of the quasi-static cycle \[m\].
    pub distance_m: f64,
    /// The optimizer's EM model, for the validation table.
    pub em_model: String,
}

impl Run {
    pub fn label(&self) -> String {
        match self {
            Run::Rule(s) => (*s).to_owned(),
            Run::Ecms => "ecms".into(),
            Run::Mpc(n) => format!("mpc {n} s"),
            Run::Replay(plan) => format!("replay {}", plan.label),
        }
    }

    fn dir_name(&self) -> String {
        file_name(&self.label())
    }

    /// The vehicle of this run on `cycle` (a shipped name or a file) with the machine set
    /// `machines`.
    pub fn config(&self, cycle_name: &str, cycle: &str, machines: Machines) -> VehicleConfig {
        let mut cfg = VehicleConfig::new(Topology::Parallel);
        cfg.cycle = cycle.to_owned();
        cfg.machines = machines;
        let set = |cfg: &mut VehicleConfig, p: &str, v: Value| cfg.overrides.push(("controller".into(), p.into(), v));
        match self {
            Run::Rule(s) => {
                cfg.strategy = (*s).to_owned();
                // thesis 3.3.1: the EM drives alone up to 30 km/h (52 km/h on US06)
                let limit = if cycle_name == "US06" { 52.0 } else { 30.0 };
                set(&mut cfg, "v_em_limit", Value::Real(limit / 3.6));
            }
            Run::Ecms => cfg.strategy = "ecms".into(),
            Run::Mpc(n) => {
                cfg.strategy = "mpc".into();
                set(&mut cfg, "mpc_horizon", Value::Real(f64::from(*n)));
            }
            Run::Replay(plan) => {
                cfg.strategy = "replay".into();
                set(&mut cfg, "split_schedule", Value::String(plan.schedule.display().to_string()));
            }
        }
        cfg
    }
}

/// A label as a file or folder name: runs of characters other than [A-Za-z0-9.-] become one '_'.
fn file_name(label: &str) -> String {
    let s: String = label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { ' ' }).collect();
    s.split_whitespace().collect::<Vec<_>>().join("_")
}

/// One row of the all-strategies table.
#[derive(Debug, Clone)]
pub struct StrategyRow {
    pub cycle: String,
    pub machines: Machines,
    pub label: String,
    pub summary: Summary,
    /// l/10 km with the SOC change priced at the DP's marginal fuel of charge.
    pub corrected_l_per_10km: f64,
    /// Policy evaluation time per call: median and maximum \[s\] (online policies).
    pub policy_seconds: Option<(f64, f64)>,
}

/// The SOC and ICE power of a run against the split it replayed (4.4.4, Fig. 4.9).
#[derive(Debug, Clone)]
pub struct Validation {
    pub cycle: String,
    pub machines: Machines,
    pub label: String,
    pub predicted_l_per_10km: f64,
    pub simulated_l_per_10km: f64,
    pub predicted_soc_end: f64,
    pub simulated_soc_end: f64,
    /// RMS and largest |SOC_sim − SOC_pred| at the sample instants.
    pub soc_rms: f64,
    pub soc_max: f64,
    /// ICE work \[J\]: planned (Σ P_ice T_s) and delivered (∫ max(P_ice, 0) dt).
    pub ice_work_predicted_j: f64,
    pub ice_work_simulated_j: f64,
    /// The dynamic EM's energy efficiency motoring (∫P_mech / ∫P_elec where P_elec > 0) and
    /// generating (∫P_elec / ∫P_mech where P_elec < 0), against the optimizer's constant η_em.
    pub em_efficiency: (f64, f64),
    pub em_model: String,
}

/// Linear interpolation of the recorded `(time, value)` at `t`.
fn at(time: &[f64], v: &[f64], t: f64) -> f64 {
    match time.iter().position(|&x| x >= t) {
        Some(0) => v[0],
        Some(i) => v[i - 1] + (v[i] - v[i - 1]) * (t - time[i - 1]) / (time[i] - time[i - 1]),
        None => v.last().copied().unwrap_or(f64::NAN),
    }
}

/// Compares a replayed run with the split it replayed.
pub fn validate(cycle: &str, machines: Machines, plan: &Plan, summary: &Summary, r: &Results) -> Result<Validation, String> {
    let (label, split, distance_m) = (plan.label.as_str(), &plan.split, plan.distance_m);
    let soc = r.column("battery.SOC").ok_or("the results have no battery.SOC")?;
    let p_ice = r.column("engine.P_ice").ok_or("the results have no engine.P_ice")?;
    let t_end = r.time.last().copied().unwrap_or(0.0);
    let diffs: Vec<f64> = split
        .soc
        .iter()
        .enumerate()
        .map(|(k, s)| (k as f64 * split.ts, s))
        .filter(|(t, _)| *t <= t_end + 1e-9)
        .map(|(t, s)| at(&r.time, &soc, t) - s)
        .collect();
    let soc_rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len().max(1) as f64).sqrt();
    let soc_max = diffs.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let work: f64 = r.time.windows(2).zip(p_ice.windows(2)).map(|(t, p)| 0.5 * (p[0].max(0.0) + p[1].max(0.0)) * (t[1] - t[0])).sum();
    let (pe, pm) = (r.column("em.p_electric").ok_or("the results have no em.p_electric")?, r.column("em.p_mechanical").ok_or("the results have no em.p_mechanical")?);
    // rectangle rule on the recorded rows (every output interval)
    let (mut e_in, mut m_out, mut m_in, mut e_out) = (0.0, 0.0, 0.0, 0.0);
    for ((e, m), dt) in pe.iter().zip(&pm).zip(r.time.windows(2).map(|w| w[1] - w[0])) {
        if *e > 0.0 {
            e_in += e * dt;
            m_out += m * dt;
        } else if *e < 0.0 {
            e_out -= e * dt;
            m_in -= m * dt;
        }
    }
    let eta = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    Ok(Validation {
        cycle: cycle.to_owned(),
        machines,
        label: label.to_owned(),
        predicted_l_per_10km: split.fuel / distance_m * 1e4,
        simulated_l_per_10km: summary.fuel_l_per_10km,
        predicted_soc_end: split.soc.last().copied().unwrap_or(f64::NAN),
        simulated_soc_end: summary.soc_end.unwrap_or(f64::NAN),
        soc_rms,
        soc_max,
        ice_work_predicted_j: split.p_ice.iter().map(|p| p * split.ts).sum(),
        ice_work_simulated_j: work,
        em_efficiency: (eta(m_out, e_in), eta(e_out, m_in)),
        em_model: plan.em_model.clone(),
    })
}

/// Fig. 4.9: the SOC of the dynamic vehicle replaying a split against the split's own, and the
/// planned against the delivered ICE power.
fn plot_validation(path: &Path, title: &str, split: &Split, r: &Results) -> Result<(), String> {
    let pred_soc: Vec<(f64, f64)> = split.soc.iter().enumerate().map(|(k, s)| (k as f64 * split.ts, *s)).collect();
    let pred_ice: Vec<(f64, f64)> = split.p_ice.iter().enumerate().map(|(k, p)| ((k as f64 + 0.5) * split.ts, p / 1e3)).collect();
    let col = |n: &str, s: f64| -> Vec<(f64, f64)> { r.column(n).map(|c| r.time.iter().copied().zip(c.into_iter().map(|v| v * s)).collect()).unwrap_or_default() };
    panels(
        path,
        title,
        "time [s]",
        &[
            ("SOC [-]", vec![Series { name: "optimizer (quasi-static)", points: pred_soc }, Series { name: "dynamic vehicle", points: col("battery.SOC", 1.0) }]),
            ("ICE power [kW]", vec![Series { name: "planned", points: pred_ice }, Series { name: "delivered", points: col("engine.P_ice", 1e-3) }]),
            ("speed [km/h]", vec![Series { name: "demanded", points: col("controller.v_demand", 3.6) }, Series { name: "vehicle", points: col("driveline.v_vehicle", 3.6) }]),
        ],
    )
}

fn write_split(path: &Path, s: &Split) -> Result<(), String> {
    let mut buf = Vec::new();
    s.write_csv(&mut buf).map_err(|e| format!("{}: {e}", path.display()))?;
    write_atomic(path, &String::from_utf8_lossy(&buf)).map_err(String::from)
}

/// `cycle` cut at `stop` \[s\] as a `time_s,speed_kmh` CSV (the speed interpolated at `stop`).
pub fn truncated_csv(cycle: &DriveCycle, stop: f64) -> String {
    let mut s = String::from("time_s,speed_kmh\n");
    for (t, v) in cycle.points().take_while(|(t, _)| *t < stop) {
        let _ = writeln!(s, "{t},{}", v * 3.6);
    }
    let _ = writeln!(s, "{stop},{}", cycle.speed(stop) * 3.6);
    s
}

fn median_max(v: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| *x > 0.0).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some((v[v.len() / 2], v[v.len() - 1]))
}

/// The cycles' part of `hev reproduce chapter4`: every strategy on every cycle of `cycles` in
/// the co-simulation, with the DP optimum as the reference, and the replayed optima validated
/// (4.4.4); with `with_table_4_2`, Table 4.2 besides. Writes strategies.csv/.md,
/// validation.csv/.md, the splits, and per run its results in `out/<cycle>/<run>/`; gives the
/// texts of Table 4.2 (when asked) and of the two tables.
///
/// The DP references, the thesis LP, Table 4.2 and the runs that do not replay a split are
/// independent of one another: they run first, on `jobs` threads; then the replays of the
/// splits they found. The rows come in the order of the loops over cycles, machine sets and
/// strategies whatever the threads' order.
fn strategies(opts: &SimOptions, out: &Path, cycles: &[String], machine_sets: &[Machines], jobs: usize, progress: &Progress, with_table_4_2: bool) -> Result<(Option<String>, String), String> {
    // The cycles as the runs see them.
    let mut cases: Vec<CycleCase> = Vec::new();
    for name in cycles {
        let dir = out.join(name);
        crate::outdir::ensure_folder(&dir, "the cycle's folder")?;
        let full = study::load_cycle(&opts.fmu_dir, name)?;
        // A shortened cycle (--stop) is a cycle of its own: the DP, the policies' preview and
        // the driver all see the same one.
        let (cycle, arg) = match opts.stop_time {
            Some(stop) if stop < full.end_time() => {
                let path = std::path::absolute(dir.join(format!("{name}_to_{stop}s.csv"))).map_err(|e| format!("{}: {e}", dir.display()))?;
                let text = truncated_csv(&full, stop);
                write_atomic(&path, &text)?;
                (DriveCycle::from_csv(&text, &path.display().to_string())?, path.display().to_string())
            }
            _ => (full, name.clone()),
        };
        for &machines in machine_sets {
            let mdir = if machine_sets.len() > 1 { dir.join(machines.name()) } else { dir.clone() };
            crate::outdir::ensure_folder(&mdir, "the machines' folder")?;
        }
        cases.push(CycleCase { name: name.clone(), dir, cycle, arg });
    }
    let mdir = |c: &CycleCase, machines: Machines| if machine_sets.len() > 1 { c.dir.join(machines.name()) } else { c.dir.clone() };
    // The longest cycles first: the threads end together.
    let mut by_length: Vec<usize> = (0..cases.len()).collect();
    by_length.sort_by(|&a, &b| cases[b].cycle.end_time().total_cmp(&cases[a].cycle.end_time()));
    let online = || {
        let mut runs = vec![Run::Rule("excluding"), Run::Rule("mixed"), Run::Ecms];
        runs.extend(MPC_HORIZONS_S.iter().map(|&n| Run::Mpc(n)));
        runs
    };
    let mut first: Vec<Job> = Vec::new();
    if with_table_4_2 {
        first.push(Job::Table42);
    }
    for &c in &by_length {
        // The references and splits that do not depend on the machine set: the DP with the
        // constant-efficiency EM and the thesis's own linear problem (4.4.4) on the NEDC; and
        // per set the reference: the DP optimum with the set's DC machine, the model closest to
        // the vehicle.
        first.push(Job::Dp { cycle: c, em: EmModel::ConstantEfficiency, machines: Machines::Sized });
        if cases[c].name == "NEDC" {
            first.push(Job::Lp { cycle: c });
        }
        first.extend(machine_sets.iter().map(|&machines| Job::Dp { cycle: c, em: EmModel::DcMachine, machines }));
    }
    for &c in &by_length {
        for &machines in machine_sets {
            first.extend(online().into_iter().map(|run| Job::Sim { cycle: c, machines, run }));
        }
    }
    let simulate = |c: &CycleCase, machines: Machines, run: &Run| -> Result<SimDone, String> {
        let cfg = run.config(&c.name, &c.arg, machines);
        let o = SimOptions { stop_time: None, ..opts.clone() };
        let rdir = mdir(c, machines).join(run.dir_name());
        let label = if machine_sets.len() > 1 { format!("{} {} ({} machines)", c.name, run.label(), machines.name()) } else { format!("{} {}", c.name, run.label()) };
        let (mut summary, r) = progress(&label, &mut |p| study::simulate(&cfg, &o, &rdir, p))?;
        summary.cycle = c.name.clone();
        let policy_seconds = r.column("controller.split_solve_time").and_then(|v| median_max(&v));
        let validation = match run {
            Run::Replay(plan) => {
                if opts.plots {
                    let title = format!("{}: the {} split replayed on the dynamic vehicle (thesis Fig. 4.9)", c.name, plan.label);
                    plot_validation(&rdir.join("fig_4_9.png"), &title, &plan.split, &r)?;
                }
                Some(validate(&c.name, machines, plan, &summary, &r)?)
            }
            _ => None,
        };
        Ok(SimDone { summary, policy_seconds, validation })
    };
    let work = |jobs_list: &[Job]| {
        let one = |i: usize| -> Result<Done, String> {
            match jobs_list.get(i) {
                Some(Job::Table42) => table_4_2(opts, out).map(Done::Table),
                Some(Job::Dp { cycle, em, machines }) => dp_reference(&cases[*cycle].cycle, *em, *machines).map(Done::Dp),
                Some(Job::Lp { cycle }) => {
                    let demand = PowerDemand::from_cycle(&cases[*cycle].cycle, &Vehicle::default(), 1.0)?;
                    let pb = LinearProblem::thesis(&demand);
                    let split = hev_optimize::linear::solve_interval(&pb, &demand.p_prop, SOC_REF, SOC_REF)?.split;
                    Ok(Done::Lp { split, distance_m: demand.distance, eta_em: pb.eta_em })
                }
                Some(Job::Sim { cycle, machines, run }) => simulate(&cases[*cycle], *machines, run).map(|d| Done::Sim(Box::new(d))),
                None => Err(format!("no job {i}")),
            }
        };
        crate::parallel::in_order(jobs_list.len(), jobs, &one)
    };
    let done_first = work(&first)?;
    let find = |want: &dyn Fn(&Job) -> bool| first.iter().zip(&done_first).find(|(j, _)| want(j)).map(|(_, d)| d);
    let dp_of = |c: usize, em: EmModel, m: Machines| -> Result<&DpReference, String> {
        match find(&|j| matches!(j, Job::Dp { cycle, em: e, machines } if *cycle == c && *e == em && (em == EmModel::ConstantEfficiency || *machines == m))) {
            Some(Done::Dp(r)) => Ok(r),
            _ => Err(format!("no DP reference ({}) on {}", em.label(), cases[c].name)),
        }
    };
    // The splits to replay, written beside the runs.
    let eta_em = dp_model()?.eta_em;
    let mut replays: Vec<Job> = Vec::new();
    for &c in &by_length {
        let case = &cases[c];
        let mut shared_plans = vec![plan_of(&case.dir, dp_of(c, EmModel::ConstantEfficiency, Machines::Sized)?, format!("eta_em {eta_em}"))?];
        if let Some(Done::Lp { split, distance_m, eta_em }) = find(&|j| matches!(j, Job::Lp { cycle } if *cycle == c)) {
            let schedule = std::path::absolute(case.dir.join("thesis_LP_optimum_split.csv")).map_err(|e| format!("{}: {e}", case.dir.display()))?;
            write_split(&schedule, split)?;
            shared_plans.push(Plan { label: "thesis LP optimum".into(), schedule, split: split.clone(), distance_m: *distance_m, em_model: format!("eta_em {eta_em}") });
        }
        for &machines in machine_sets {
            let mut plans = vec![plan_of(&mdir(case, machines), dp_of(c, EmModel::DcMachine, machines)?, "DC machine".into())?];
            plans.extend(shared_plans.iter().cloned());
            replays.extend(plans.into_iter().map(|p| Job::Sim { cycle: c, machines, run: Run::Replay(Box::new(p)) }));
        }
    }
    let done_replays = work(&replays)?;
    // The tables, in the order of the cycles, the machine sets and the strategies.
    let mut rows: Vec<StrategyRow> = Vec::new();
    let mut references: Vec<(String, Machines, Vec<DpReference>)> = Vec::new();
    let mut validations: Vec<Validation> = Vec::new();
    let sims = first.iter().zip(&done_first).chain(replays.iter().zip(&done_replays));
    let sims: Vec<(usize, Machines, &Run, &SimDone)> = sims
        .filter_map(|(j, d)| match (j, d) {
            (Job::Sim { cycle, machines, run }, Done::Sim(s)) => Some((*cycle, *machines, run, &**s)),
            _ => None,
        })
        .collect();
    for (c, case) in cases.iter().enumerate() {
        for &machines in machine_sets {
            let reference = dp_of(c, EmModel::DcMachine, machines)?;
            let mut order = online();
            let planned = replays.iter().filter_map(|j| match j {
                Job::Sim { cycle, machines: m, run } if *cycle == c && *m == machines => Some(run.clone()),
                _ => None,
            });
            order.extend(planned);
            for run in &order {
                let Some((_, _, _, s)) = sims.iter().find(|(cc, m, r, _)| *cc == c && *m == machines && *r == run) else {
                    return Err(format!("{} {}: the run is missing", case.name, run.label()));
                };
                let summary = s.summary.clone();
                let (a, b) = (summary.soc_start.unwrap_or(SOC_REF), summary.soc_end.unwrap_or(SOC_REF));
                let corrected = reference.soc_corrected_fuel(summary.fuel_l, a, b) / (summary.distance_km * 1e3) * 1e4;
                validations.extend(s.validation.clone());
                rows.push(StrategyRow { cycle: case.name.clone(), machines, label: run.label(), summary, corrected_l_per_10km: corrected, policy_seconds: s.policy_seconds });
            }
            references.push((case.name.clone(), machines, vec![reference.clone(), dp_of(c, EmModel::ConstantEfficiency, machines)?.clone()]));
        }
    }
    let (csv, md) = strategies_table(&rows, &references);
    write_atomic(&out.join("strategies.csv"), &csv)?;
    write_atomic(&out.join("strategies.md"), &md)?;
    let (vcsv, vmd) = validation_table(&validations);
    write_atomic(&out.join("validation.csv"), &vcsv)?;
    write_atomic(&out.join("validation.md"), &vmd)?;
    let table = done_first.iter().find_map(|d| match d {
        Done::Table(t) => Some(t.clone()),
        _ => None,
    });
    Ok((table, format!("{md}\n{vmd}")))
}

/// A cycle of the all-strategies table as its runs see it: a shipped name, or the file of the
/// cycle cut at `--stop`.
struct CycleCase {
    name: String,
    dir: PathBuf,
    cycle: DriveCycle,
    arg: String,
}

/// A piece of `hev reproduce chapter4` that runs on its own (indices into the cycles).
enum Job {
    Table42,
    Dp { cycle: usize, em: EmModel, machines: Machines },
    Lp { cycle: usize },
    Sim { cycle: usize, machines: Machines, run: Run },
}

/// What a [`Job`] gives.
enum Done {
    Table(String),
    Dp(DpReference),
    Lp { split: Split, distance_m: f64, eta_em: f64 },
    Sim(Box<SimDone>),
}

/// What the tables need of a co-simulated run (not its recorded results: those of every run
/// together would not fit in memory).
struct SimDone {
    summary: Summary,
    policy_seconds: Option<(f64, f64)>,
    validation: Option<Validation>,
}

/// The replay plan of a DP reference, its split written into `dir`.
fn plan_of(dir: &Path, r: &DpReference, em_model: String) -> Result<Plan, String> {
    let schedule = std::path::absolute(dir.join(format!("{}_split.csv", file_name(r.em.label())))).map_err(|e| format!("{}: {e}", dir.display()))?;
    write_split(&schedule, &r.split)?;
    Ok(Plan { label: r.em.label().to_owned(), schedule, split: r.split.clone(), distance_m: r.distance_m, em_model })
}

fn strategies_table(rows: &[StrategyRow], references: &[(String, Machines, Vec<DpReference>)]) -> (String, String) {
    let mut csv = String::from(
        "cycle,machines,strategy,fuel_l_per_10km,soc_start,soc_end,soc_change,fuel_l_per_10km_soc_corrected,vs_dp_pct,speed_error_rms_kmh,policy_median_ms,policy_max_ms,distance_km,followed_trace\n",
    );
    let mut md = String::from(
        "All strategies, parallel vehicle (1.15 L), each in the dynamic co-simulation, against the DP optimum of the quasi-static model (engine on/off, 1 s samples, SOC grid 1e-4, SOC 0.6 back to 0.6). The reference (first row of each cycle) has the ElectricMachine FMU's DC machine at each sample's speed; the second DP row has the accurate convex model's constant eta_em 0.9.\n\
         - SOC-corrected: the fuel plus the reference's marginal fuel of charge (dJ/dSOC_end, central difference ±0.01) times the SOC deficit.\n\
         - vs DP: the SOC-corrected figure against the reference. The quasi-static optimum knows no transients, clutch, CVT lag or launch: no dynamic run reaches it.\n\
         - replay: the optimizer's split applied open loop (4.4.4); mpc N s: receding horizon of N s, re-solved every second closed loop.\n\
         - †: the car fell behind the cycle (speed error above 3 km/h RMS; the launches on the EM alone, and on US06 the 1.15 L car's power): it drove a gentler cycle than the optimum's, so its gap is not like for like.\n\n\
         - machines: the EM set (sized: a Prius NHW11 MG2 class machine, the default; thesis: the thesis's Appendix A DC machine); the DP reference has the set's machine.\n\n\
         | cycle | machines | strategy | fuel [l/10 km] | SOC end − start | SOC-corrected [l/10 km] | vs DP | speed error RMS [km/h] | followed the trace (FASTSim's tolerances) | policy time median / max [ms] |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (name, machines, refs) in references {
        let set = machines.name();
        let Some(r) = refs.first() else { continue };
        for d in refs {
            let clipped = if d.clipped_samples > 0 {
                format!(" ({} samples clipped to the powertrain's maximum, {:.2} MJ not delivered)", d.clipped_samples, d.clipped_energy_j / 1e6)
            } else {
                String::new()
            };
            let vs = if std::ptr::eq(d, r) { "reference".to_owned() } else { format!("{:+.1} %", 100.0 * (d.l_per_10km() / r.l_per_10km() - 1.0)) };
            let _ = writeln!(
                md,
                "| {name} | {set} | **{}** (quasi-static){clipped} | {:.4} | 0 | {:.4} | {vs} | – | – | {:.1} s for the DP runs |",
                d.em.label(),
                d.l_per_10km(),
                d.l_per_10km(),
                d.seconds
            );
            let _ = writeln!(
                csv,
                "{name},{set},{},{},{SOC_REF},{SOC_REF},0,{},{},,,,{},",
                d.em.label(),
                d.l_per_10km(),
                d.l_per_10km(),
                100.0 * (d.l_per_10km() / r.l_per_10km() - 1.0),
                d.distance_m / 1e3
            );
        }
        for row in rows.iter().filter(|x| &x.cycle == name && x.machines == *machines) {
            let s = &row.summary;
            let (a, b) = (s.soc_start.unwrap_or(f64::NAN), s.soc_end.unwrap_or(f64::NAN));
            let vs = 100.0 * (row.corrected_l_per_10km / r.l_per_10km() - 1.0);
            let pt = row.policy_seconds.map_or("–".into(), |(m, x)| format!("{:.3} / {:.3}", m * 1e3, x * 1e3));
            let _ = writeln!(
                md,
                "| {name} | {set} | {} | {:.4} | {:+.4} | {:.4} | {vs:+.1} %{} | {:.2} | {} | {pt} |",
                row.label,
                s.fuel_l_per_10km,
                b - a,
                row.corrected_l_per_10km,
                if s.speed_error_rms_kmh > SLOWER_DRIVE_KMH { " †" } else { "" },
                s.speed_error_rms_kmh,
                s.followed_trace_label()
            );
            let (pm, px) = row.policy_seconds.map_or((String::new(), String::new()), |(m, x)| ((m * 1e3).to_string(), (x * 1e3).to_string()));
            let _ = writeln!(
                csv,
                "{name},{set},{},{},{a},{b},{},{},{vs},{},{pm},{px},{},{}",
                row.label,
                s.fuel_l_per_10km,
                b - a,
                row.corrected_l_per_10km,
                s.speed_error_rms_kmh,
                s.distance_km,
                s.followed_trace()
            );
        }
    }
    (csv, md)
}

fn validation_table(v: &[Validation]) -> (String, String) {
    let mut csv = String::from(
        "cycle,machines,split,predicted_l_per_10km,simulated_l_per_10km,fuel_difference_pct,predicted_soc_end,simulated_soc_end,soc_rms_difference,soc_max_difference,ice_work_predicted_MJ,ice_work_simulated_MJ,em_efficiency_motoring,em_efficiency_generating,optimizer_em_model\n",
    );
    let mut md = String::from(
        "Validation (thesis 4.4.4, Fig. 4.9): the optimal split replayed open loop on the dynamic vehicle (fig_4_9.png in each replay folder). Thesis: 0.44 l/10 km on the dynamic model vs 0.465 predicted.\n\n\
         | cycle | machines | split | predicted [l/10 km] | dynamic vehicle [l/10 km] | difference | SOC end predicted / dynamic | SOC difference RMS / max | ICE work planned / delivered [MJ] | dynamic EM's efficiency motoring / generating (optimizer's EM model) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for x in v {
        let d = 100.0 * (x.simulated_l_per_10km / x.predicted_l_per_10km - 1.0);
        // in the order of the CSV header
        let n = [
            x.predicted_l_per_10km,
            x.simulated_l_per_10km,
            d,
            x.predicted_soc_end,
            x.simulated_soc_end,
            x.soc_rms,
            x.soc_max,
            x.ice_work_predicted_j / 1e6,
            x.ice_work_simulated_j / 1e6,
            x.em_efficiency.0,
            x.em_efficiency.1,
        ];
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.4} | {:.4} | {:+.1} % | {:.4} / {:.4} | {:.4} / {:.4} | {:.2} / {:.2} | {:.3} / {:.3} ({}) |",
            x.cycle, x.machines.name(), x.label, n[0], n[1], n[2], n[3], n[4], n[5], n[6], n[7], n[8], n[9], n[10], x.em_model
        );
        let numbers: Vec<String> = n.iter().map(f64::to_string).collect();
        let _ = writeln!(csv, "{},{},{},{},{}", x.cycle, x.machines.name(), x.label, numbers.join(","), x.em_model);
    }
    (csv, md)
}

/// Powers held over samples of `ts` [s] as points at the samples' midpoints, in kW.
fn sample_midpoints_kw(ts: f64, p: &[f64]) -> Vec<(f64, f64)> {
    p.iter().enumerate().map(|(k, p)| ((k as f64 + 0.5) * ts, p / 1e3)).collect()
}

#[cfg(test)]
mod tests {
    /// Options of the tests' short runs: 10 ms steps, rows every 0.1 s, no plots, to `stop`.
    fn quick(stop: f64) -> SimOptions {
        SimOptions {
            fmu_dir: Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu"),
            step: 0.01,
            ordering: cosim::master::Ordering::GaussSeidel,
            output_interval: 0.1,
            plots: false,
            stop_time: Some(stop),
            extrapolate: false,
            allow_trace_miss: true,
            max_steps: crate::check::MAX_STEPS,
        }
    }

    /// A stop that is no time is refused before any work: no output folder, no run.
    #[test]
    fn a_stop_that_is_no_time_is_refused_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        for stop in [f64::INFINITY, f64::NAN, 0.0, -5.0] {
            let out = dir.path().join("out");
            let opts = SimOptions { allow_trace_miss: false, ..quick(stop) };
            let progress: &Progress = &|_, f| f(&mut |_, _| {});
            let e = super::run(&opts, &out, &["US06".to_owned()], &[Machines::Sized], 1, progress).unwrap_err();
            assert!(e.starts_with("--stop") && e.contains("expected a finite number above 0"), "{stop}: {e}");
            assert!(!out.exists(), "{stop}: the output folder was created");
        }
    }

    use super::*;

    #[test]
    fn a_truncated_cycle_ends_at_the_stop_with_the_interpolated_speed() {
        let c = DriveCycle::from_csv("time_s,speed_kmh\n0,0\n10,36\n20,36\n30,0\n", "c").unwrap();
        let t = DriveCycle::from_csv(&truncated_csv(&c, 25.0), "t").unwrap();
        assert_eq!(t.end_time(), 25.0);
        assert!((t.speed(25.0) - 5.0).abs() < 1e-12 && (t.speed(5.0) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn the_recorded_trace_is_interpolated_linearly() {
        let (t, v) = ([0.0, 1.0, 3.0], [1.0, 2.0, 6.0]);
        assert_eq!(at(&t, &v, 2.0), 4.0);
        assert_eq!(at(&t, &v, -1.0), 1.0);
        assert_eq!(at(&t, &v, 9.0), 6.0);
    }

    #[test]
    fn the_dp_reference_prices_charge_positively_and_consistently() {
        // 3 min of urban driving: the optimum, and a positive marginal fuel of charge (more
        // charge at the end costs fuel).
        let c = DriveCycle::from_csv("time_s,speed_kmh\n0,0\n15,50\n60,50\n75,0\n90,0\n105,35\n150,35\n165,0\n180,0\n", "c").unwrap();
        let r = dp_reference(&c, EmModel::DcMachine, Machines::Sized).unwrap();
        assert!(r.fuel_l > 0.0 && r.fuel_per_soc > 0.0, "{r:?}");
        assert!((r.split.soc[0] - SOC_REF).abs() < 1e-12 && (r.split.soc.last().unwrap() - SOC_REF).abs() < 1e-9);
        // at most the launches are clipped: the first seconds from rest, where the ICE cannot yet
        // run coupled and the EM near stall gives little; a small part of the cycle's work (the
        // sized EM, 350 N·m, gives these launches whole: nothing is clipped)
        let full = PowerDemand::from_cycle(&c, &Vehicle::default(), 1.0).unwrap();
        let m = MachinePlant::new(dp_model().unwrap(), &full.v_mean);
        let (d, n, e) = deliverable(&m, &full);
        assert_eq!((n, e), (r.clipped_samples, r.clipped_energy_j));
        for k in 0..full.len() {
            if d.p_prop[k] < full.p_prop[k] {
                assert!(full.v_mean[k] < 3.0 && m.p_ice_max_at(k) < m.base.p_ice_max, "sample {k} at {} m/s", full.v_mean[k]);
            }
        }
        let work: f64 = full.p_prop.iter().filter(|p| **p > 0.0).sum();
        assert!(e < 0.05 * work, "{n} samples, {e} J of {work} J");
        // pricing is consistent: ending 0.01 higher costs about fuel_per_soc × 0.01 more
        let up = dp::solve(&m, &d.p_prop, SOC_REF, SOC_REF + 0.01, DP_GRID).unwrap().split.fuel;
        let e = (up - r.fuel_l) / (0.01 * r.fuel_per_soc) - 1.0;
        assert!(e.abs() < 0.5, "one-sided vs central difference: {e}");
        // the sized DC machine (0.94-0.99 efficient at these urban points, hev_physics's
        // electric_machine tests) loses less than the constant 0.9: its optimum burns less
        let eta = dp_reference(&c, EmModel::ConstantEfficiency, Machines::Sized).unwrap();
        assert!(eta.fuel_l > r.fuel_l, "{} vs {}", eta.fuel_l, r.fuel_l);
        // and the DC machine optimum never uses the EM at standstill
        for (k, v) in full.v_mean.iter().enumerate() {
            if *v == 0.0 {
                assert_eq!(r.split.p_em[k], 0.0, "sample {k}");
            }
        }
    }

    /// A run's summary with the figures `validate` and the tables read; the rest plausible.
    fn summary(fuel_l: f64, distance_km: f64, soc_end: f64) -> Summary {
        Summary {
            vehicle: "parallel".into(),
            strategy: "replay".into(),
            cycle: "c".into(),
            distance_km,
            cycle_distance_km: distance_km,
            fuel_l,
            fuel_l_per_10km: fuel_l / distance_km * 10.0,
            fuel_l_per_10km_cycle: fuel_l / distance_km * 10.0,
            soc_start: Some(SOC_REF),
            soc_end: Some(soc_end),
            fuel_l_per_10km_soc_corrected: None,
            speed_error_rms_kmh: 0.5,
            speed_error_max_kmh: 1.0,
            time_outside_band_s: 0.0,
            energy_audit: crate::trace::EnergyAudit::NotAvailable("test".into()),
            end_time_s: 5.0,
            planned_end_s: 5.0,
            stranding: None,
            stranded_s: 0.0,
            step_s: 1e-3,
            interrupted: None,
            run_warnings: Vec::new(),
            beyond: crate::capability::Beyond::NotAvailable,
            preset: crate::vehicle::Preset::Sized,
            overridden: Vec::new(),
        }
    }

    #[test]
    fn the_soc_correction_adds_the_deficit_at_the_price_of_charge() {
        let r = DpReference {
            em: EmModel::DcMachine,
            split: Split { ts: 1.0, p_prop: vec![], p_ice: vec![], p_em: vec![], p_brake: vec![], soc: vec![], fuel: 0.0 },
            distance_m: 1000.0,
            fuel_l: 0.05,
            fuel_per_soc: 2.0,
            clipped_samples: 0,
            clipped_energy_j: 0.0,
            seconds: 0.0,
        };
        // 0.1 l burnt, SOC 0.6 -> 0.59: 0.01 of charge owed at 2 l per unit SOC = 0.02 l more
        assert!((r.soc_corrected_fuel(0.1, 0.6, 0.59) - 0.12).abs() < 1e-12);
        // a surplus is credited; no change, no correction
        assert!((r.soc_corrected_fuel(0.1, 0.6, 0.62) - 0.06).abs() < 1e-12);
        assert_eq!(r.soc_corrected_fuel(0.1, 0.6, 0.6), 0.1);
    }

    #[test]
    fn the_dp_model_burns_along_the_operating_line_and_nothing_with_the_engine_stopped() {
        let m = dp_model().unwrap();
        // the Engine's steady states along its optimal operating line [kg/s], in litres
        let e = hev_physics::engine::EngineParameters::default();
        let line = hev_physics::engine::OperatingLine::default_for(&e).unwrap();
        let (p, f) = (line.fuel.x(), line.fuel.y());
        let mut off_hull = 0.0f64;
        for (k, (&p, &f)) in p.iter().zip(f).enumerate() {
            let want = f * 1e3 / e.rho_fuel;
            assert!((m.fuel_rate(p) - want).abs() <= 1e-12 * want.max(1e-6), "point {k}: {p} W: {} vs {want} l/s", m.fuel_rate(p));
            off_hull = off_hull.max(want - hev_optimize::accurate::max_affine(&m.hull, p));
        }
        // the line is not convex everywhere: a hull model would burn less somewhere
        assert!(off_hull > 1e-6, "{off_hull}");
        // the engine may stop: 30 s at standstill from SOC 0.6 back to 0.6 burn nothing
        let s = dp::solve(&m, &[0.0; 30], SOC_REF, SOC_REF, DP_GRID).unwrap().split;
        assert_eq!(s.fuel, 0.0, "{s:?}");
    }

    #[test]
    fn the_thesis_machine_dp_stays_within_its_torque_limits() {
        // The Appendix A DC machine: T = k·i with k = 0.44 V·s, i within +80 / -50 A: the shaft
        // power at each sample within 35.2·ω motoring and -22·ω generating, ω = g_em·g_f/r·v
        // (2 · 4.056 / 0.3 · v). The sized machine's 350 N·m would break it in every launch.
        let c = DriveCycle::from_csv("time_s,speed_kmh\n0,0\n15,50\n60,50\n75,0\n90,0\n105,35\n150,35\n165,0\n180,0\n", "c").unwrap();
        let r = dp_reference(&c, EmModel::DcMachine, Machines::Thesis).unwrap();
        let full = PowerDemand::from_cycle(&c, &Vehicle::default(), 1.0).unwrap();
        let v_off = hev_physics::controller::ControllerParameters::default().v_em_disengage;
        let mut top = 0.0f64;
        for (k, (&v, &p)) in full.v_mean.iter().zip(&r.split.p_em).enumerate() {
            let w = if v < v_off { 2.0 * 4.056 / 0.3 * v.max(0.0) } else { 0.0 };
            assert!(p <= 0.44 * 80.0 * w * (1.0 + 1e-9) + 1e-9 && p >= -0.44 * 50.0 * w * (1.0 + 1e-9) - 1e-9, "sample {k}: {p} W at {w} rad/s");
            if w > 0.0 {
                top = top.max(p / (0.44 * 80.0 * w));
            }
        }
        // the launches use the machine to its limit
        assert!(top > 0.99, "{top}");
    }

    #[test]
    fn a_replay_is_compared_with_its_split_sample_by_sample() {
        // the split: 2 s samples, SOC 0.6, 0.59, 0.58; ICE 1 kW then 2 kW (6 kJ planned)
        let split = Split { ts: 2.0, p_prop: vec![0.0; 2], p_ice: vec![1000.0, 2000.0], p_em: vec![0.0; 2], p_brake: vec![0.0; 2], soc: vec![0.6, 0.59, 0.58], fuel: 0.002 };
        let plan = Plan { label: "DP".into(), schedule: PathBuf::from("s.csv"), split, distance_m: 50.0, em_model: "eta_em 0.9".into() };
        let r = Results::from_rows(
            ["battery.SOC", "engine.P_ice", "em.p_electric", "em.p_mechanical"].map(String::from).to_vec(),
            vec![0.0, 2.0, 4.0, 5.0],
            &[vec![0.6, 0.0, 1000.0, 900.0], vec![0.592, 1000.0, -800.0, -1000.0], vec![0.577, 3000.0, -400.0, -500.0], vec![0.57, -500.0, 7.0, 7.0]],
        );
        let v = validate("c", Machines::Sized, &plan, &summary(0.0025, 0.05, 0.57), &r).unwrap();
        assert!((v.predicted_l_per_10km - 0.4).abs() < 1e-12 && (v.simulated_l_per_10km - 0.5).abs() < 1e-12);
        assert_eq!((v.predicted_soc_end, v.simulated_soc_end), (0.58, 0.57));
        // SOC differences at 0, 2, 4 s: 0, +0.002, -0.003
        assert!((v.soc_rms - (13e-6f64 / 3.0).sqrt()).abs() < 1e-12 && (v.soc_max - 0.003).abs() < 1e-12, "{v:?}");
        // ICE work: trapezoids of max(P, 0): 1000·2/2 + (1000 + 3000)·2/2 + 3000·1/2 = 6500 J
        assert!((v.ice_work_predicted_j - 6000.0).abs() < 1e-9 && (v.ice_work_simulated_j - 6500.0).abs() < 1e-9, "{v:?}");
        // the EM by rectangles of the rows before each interval: motoring 1800 J out of 2000 J
        // in; generating 1600 + 400 J out of 2000 + 500 J in
        assert!((v.em_efficiency.0 - 0.9).abs() < 1e-12 && (v.em_efficiency.1 - 0.8).abs() < 1e-12, "{:?}", v.em_efficiency);
    }

    #[test]
    fn the_validation_table_has_a_row_per_replay_in_both_forms() {
        let v = Validation {
            cycle: "NEDC".into(),
            machines: Machines::Thesis,
            label: "thesis LP optimum".into(),
            predicted_l_per_10km: 0.5,
            simulated_l_per_10km: 0.55,
            predicted_soc_end: 0.6,
            simulated_soc_end: 0.59,
            soc_rms: 0.004,
            soc_max: 0.01,
            ice_work_predicted_j: 2.5e6,
            ice_work_simulated_j: 2.75e6,
            em_efficiency: (0.9, 0.8),
            em_model: "eta_em 0.9".into(),
        };
        let (csv, md) = validation_table(&[v]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 2, "{csv}");
        let header: Vec<&str> = lines[0].split(',').collect();
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(header.len(), row.len());
        let cell = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
        assert_eq!((cell("cycle"), cell("machines"), cell("split"), cell("optimizer_em_model")), ("NEDC", "thesis", "thesis LP optimum", "eta_em 0.9"));
        // 0.55 against 0.5 predicted: 10 % more
        assert!((cell("fuel_difference_pct").parse::<f64>().unwrap() - 10.0).abs() < 1e-9);
        assert_eq!((cell("ice_work_predicted_MJ"), cell("ice_work_simulated_MJ"), cell("em_efficiency_generating")), ("2.5", "2.75", "0.8"));
        assert!(md.contains("| NEDC | thesis | thesis LP optimum | 0.5000 | 0.5500 | +10.0 % | 0.6000 / 0.5900 | 0.0040 / 0.0100 | 2.50 / 2.75 | 0.900 / 0.800 (eta_em 0.9) |"), "{md}");
    }

    #[test]
    fn a_stopped_cycle_is_a_cycle_of_its_own_and_every_run_is_priced_at_the_dps_charge() {
        // US06 cut at 30 s (standstill to 6 s, the launch to 90 km/h): the DP, the runs and
        // their replays on the same 30 s.
        let dir = tempfile::tempdir().unwrap();
        let opts = quick(30.0);
        let progress: &Progress = &|_, f| f(&mut |_, _| {});
        strategies(&opts, dir.path(), &["US06".to_owned()], &[Machines::Sized], 2, progress, false).unwrap();
        // the cut cycle, written beside the runs: US06's points to 30 s
        let full = study::load_cycle(&opts.fmu_dir, "US06").unwrap();
        let cut = std::fs::read_to_string(dir.path().join("US06").join("US06_to_30s.csv")).unwrap();
        let c = DriveCycle::from_csv(&cut, "cut").unwrap();
        let p: Vec<(f64, f64)> = full.points().take_while(|(t, _)| *t <= 30.0).collect();
        assert_eq!((c.points().collect::<Vec<_>>(), c.end_time()), (p.clone(), 30.0));
        // the distance of the first 30 s by trapezoids of US06's 1 s speeds
        let km: f64 = p.windows(2).map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0)).sum::<f64>() / 1e3;
        let csv = std::fs::read_to_string(dir.path().join("strategies.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        let f = |r: &[&str], name: &str| r[col(name)].parse::<f64>().unwrap();
        assert_eq!(rows.len(), 2 + 7 + 2, "{csv}");
        assert!((f(&rows[0], "distance_km") - km).abs() < 0.02 * km, "{} vs {km} km", f(&rows[0], "distance_km"));
        // the price of charge: the DP's own on the cut cycle
        let price = dp_reference(&c, EmModel::DcMachine, Machines::Sized).unwrap().fuel_per_soc;
        for r in &rows[2..] {
            let d = f(r, "distance_km");
            assert!((d - km).abs() < 0.1 * km, "{r:?}: {d} vs {km} km");
            // corrected = (fuel + price (SOC start − end)) / distance, per 10 km
            let want = f(r, "fuel_l_per_10km") + price * (f(r, "soc_start") - f(r, "soc_end")) / d * 10.0;
            assert!((f(r, "fuel_l_per_10km_soc_corrected") - want).abs() < 1e-9 * want.abs().max(1e-3), "{r:?}: {want}");
        }
    }

    #[test]
    fn a_power_held_over_a_sample_is_drawn_at_its_midpoint() {
        // 2 s samples: [0, 2) at 1 s, [2, 4) at 3 s, [4, 6) at 5 s; W to kW
        assert_eq!(sample_midpoints_kw(2.0, &[1500.0, -250.0, 0.0]), vec![(1.0, 1.5), (3.0, -0.25), (5.0, 0.0)]);
    }
}
