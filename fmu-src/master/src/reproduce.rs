//! The thesis's experiments from the command line.
//!
//! - `chapter3`: fuel consumption of the conventional car and of the excluding, mixed and
//!   series strategies on NEDC and US06 (thesis 3.2–3.4), beside the thesis's figures; the
//!   hybrids with the sized machines and with the thesis's Appendix A machine.
//! - `shaft`: the engine switch of the parallel vehicle with the flexible drive shaft (3.5),
//!   without and with the oscillation damping (Fig. 3.24).

use cosim::ssp::Value;
use crate::account::{self, Account};
use crate::study::{self, Results, SimOptions, Summary, write_atomic};
use crate::vehicle::{Machines, Preset, Topology, VehicleConfig};
use std::fmt::Write as _;
use std::path::Path;

/// Runs `f` with a progress callback, labelled.
pub type WithProgress<'a> =
    dyn FnMut(&str, &mut dyn FnMut(&mut dyn FnMut(u64, u64)) -> Result<(Summary, Results), String>) -> Result<(Summary, Results), String> + 'a;

/// A run counts as balanced when it ends within this of its start SOC.
pub const BALANCED_SOC: f64 = 0.002;

/// The most runs a balanced run may take: the demand start holds the series car's end SOC
/// whatever its start on NEDC and WLTC3b (one repeat balances them), US06 from 0.75 takes two.
pub const BALANCE_RUNS: usize = 3;

/// The series car's balanced run (SAE J1711's preconditioning; thesis 3.4's "until the SOC
/// values are equal"): the cycle run again from the SOC the run `from` ended at, and again from
/// each repeat's end, until a run ends within [`BALANCED_SOC`] of its start, at most
/// [`BALANCE_RUNS`] runs. Its SOC-corrected l/10 km (what is left of its SOC difference costed
/// as the genset's), or why there is none (no run balanced, or the one that did has no
/// corrected figure).
fn balanced_run(
    cfg: &VehicleConfig, opts: &SimOptions, dir: &Path, label: &str, from: &Summary, progress: &mut WithProgress,
) -> Result<Result<f64, String>, String> {
    let mut end = from.soc_end;
    for k in 1..=BALANCE_RUNS {
        let Some(soc) = end else { return Ok(Err("no SOC recorded".into())) };
        let mut c = cfg.clone();
        c.overrides.push(("battery".into(), "SOC_init".into(), Value::Real(soc)));
        let o = SimOptions { plots: false, ..opts.clone() };
        let d = dir.join(format!("balanced_{k}"));
        let s = progress(&format!("{label} balanced run {k}"), &mut |p| study::simulate(&c, &o, &d, p))?.0;
        if let (Some(a), Some(b)) = (s.soc_start, s.soc_end)
            && (b - a).abs() <= BALANCED_SOC
        {
            return Ok(s.fuel_l_per_10km_soc_corrected.ok_or_else(|| format!("run {k} balanced, its correction not computed")));
        }
        end = s.soc_end;
    }
    Ok(Err(format!("no run balanced in {BALANCE_RUNS}")))
}

/// One of the thesis's chapter 3 fuel figures [l/10 km], with the section that states it.
#[derive(Debug, Clone, Copy)]
pub struct ThesisFigure {
    pub topology: Topology,
    pub strategy: &'static str,
    pub nedc: f64,
    pub us06: f64,
    /// The thesis's section whose text gives both figures (it has no table of them).
    pub source: &'static str,
}

/// The thesis's chapter 3 figures, each as its section's text gives it ("… l per 10 km").
pub const THESIS_CHAPTER3: [ThesisFigure; 4] = [
    ThesisFigure { topology: Topology::Conventional, strategy: "conventional", nedc: 0.84, us06: 0.75, source: "3.2" },
    ThesisFigure { topology: Topology::Parallel, strategy: "excluding", nedc: 0.65, us06: 0.69, source: "3.3.1" },
    ThesisFigure { topology: Topology::Parallel, strategy: "mixed", nedc: 0.56, us06: 0.55, source: "3.3.2" },
    ThesisFigure { topology: Topology::Series, strategy: "series", nedc: 0.50, us06: 0.49, source: "3.4" },
];

/// The excluding strategy's EM speed limit: 30 km/h on NEDC, 52 km/h on US06 (thesis 3.3.1).
pub(crate) fn em_limit_kmh(cycle: &str) -> f64 {
    if cycle == "US06" { 52.0 } else { 30.0 }
}

/// Initial SOCs of the extra runs of each hybrid for the SOC-balanced figure.
pub const SOC_INITS: [f64; 3] = [0.45, 0.6, 0.75];

/// Fuel at zero SOC change, by the least-squares line of fuel \[l\] over the SOC change of runs
/// started at different SOCs (the regression of SAE J1711's charge-sustaining correction);
/// `None` with fewer than two distinct SOC changes.
pub fn soc_balanced_fuel(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    if points.len() < 2 || sxx < 1e-12 {
        return None;
    }
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    Some(my - sxy / sxx * mx)
}

/// One row of the chapter 3 table.
pub struct Chapter3Row {
    pub summary: Summary,
    /// The hybrids' machine set (`None` for the conventional car, which has none).
    pub machines: Option<Machines>,
    pub thesis: f64,
    /// The thesis's section that gives [`Chapter3Row::thesis`].
    pub source: &'static str,
    /// l/10 km at zero SOC change (hybrids), and whether it is an extrapolation.
    pub balanced: Option<(f64, bool)>,
    /// The SOC-corrected l/10 km of the runs from each of `SOC_INITS` (series), in that order,
    /// where every one of them has it: a correction that does its job gives one figure.
    pub corrected_by_start: Option<[f64; 3]>,
    /// The series car's balanced run, the corrected l/10 km of the first repeat of the cycle
    /// from its predecessor's end SOC that ends within [`BALANCED_SOC`] of its start (or why
    /// it has none); None for the other cars.
    pub balanced_run: Option<Result<f64, String>>,
    /// The energy account of the run from SOC 0.6 (the run behind the raw figure and the plots).
    pub account: Account,
}

impl Chapter3Row {
    /// The figure set beside the thesis's: the SOC-balanced one (SAE J1711) of a hybrid, the
    /// run's own of the conventional car; and its method.
    pub fn ours(&self) -> (f64, &'static str) {
        match self.balanced {
            Some((f, _)) => (f, "SAE J1711 balanced"),
            None => (self.summary.fuel_l_per_10km, "raw"),
        }
    }

    /// Ours − the thesis's [l/10 km], and relative to the thesis's [%].
    pub fn difference(&self) -> (f64, f64) {
        let d = self.ours().0 - self.thesis;
        (d, 100.0 * d / self.thesis)
    }
}

/// With `preset`'s values for every car (its machine set is one of the two the hybrids run).
pub fn chapter3(opts: &SimOptions, preset: Preset, out: &Path, progress: &mut WithProgress) -> Result<(), String> {
    crate::outdir::ensure_folder(out, "--out")?;
    let mut rows = Vec::new();
    let mut csv = format!(
        "{},machines,thesis_l_per_10km,soc_balanced_l_per_10km,soc_corrected_min_l_per_10km,soc_corrected_max_l_per_10km,\
         soc_corrected_spread_pct,soc_balanced_run_l_per_10km,thesis_source,ours_l_per_10km,ours_method,difference_l_per_10km,difference_pct,{}\n",
        Summary::csv_header(),
        account::CSV_HEADER
    );
    let cases = THESIS_CHAPTER3.iter().flat_map(|f| {
        let sets: Vec<Option<Machines>> = if f.topology.has_battery() { Machines::ALL.iter().map(|&m| Some(m)).collect() } else { vec![None] };
        sets.into_iter().flat_map(move |m| [("NEDC", f.nedc), ("US06", f.us06)].map(|(cycle, thesis)| (f.topology, f.strategy, m, cycle, thesis, f.source)))
    });
    for (topology, strategy, machines, cycle, thesis, source) in cases {
        {
            let mut cfg = VehicleConfig::with_preset(topology, preset);
            cfg.strategy = strategy.into();
            cfg.cycle = cycle.into();
            if let Some(m) = machines {
                cfg.machines = m;
            }
            if topology == Topology::Parallel {
                cfg.overrides.push(("controller".into(), "v_em_limit".into(), Value::Real(em_limit_kmh(cycle) / 3.6)));
            }
            let set = machines.map_or(String::new(), |m| format!("_{}", m.name()));
            let dir = out.join(format!("{}_{}{set}_{}", topology.name(), strategy, cycle));
            let label = format!("{} {strategy}{} {cycle}", topology.name(), set.replace('_', " "));
            let (summary, results) = progress(&label, &mut |p| study::simulate(&cfg, opts, &dir, p))?;
            let account = Account::of_run(&cfg, &results).map_err(|e| format!("{label}: {e}"))?;
            let mut corrected = Vec::new();
            let balanced = if topology.has_battery() {
                let mut points = Vec::new();
                for soc in SOC_INITS {
                    let s = if soc == 0.6 {
                        summary.clone()
                    } else {
                        let mut c = cfg.clone();
                        c.overrides.push(("battery".into(), "SOC_init".into(), Value::Real(soc)));
                        let o = SimOptions { plots: false, ..opts.clone() };
                        let d = dir.join(format!("soc_init_{soc}"));
                        progress(&format!("{label} SOC_init {soc}"), &mut |p| study::simulate(&c, &o, &d, p))?.0
                    };
                    if let (Some(a), Some(b)) = (s.soc_start, s.soc_end) {
                        points.push((b - a, s.fuel_l / s.distance_km * 10.0));
                    }
                    corrected.extend(s.fuel_l_per_10km_soc_corrected);
                }
                let all_same_side = points.iter().all(|p| p.0 < 0.0) || points.iter().all(|p| p.0 > 0.0);
                soc_balanced_fuel(&points).map(|f| (f, all_same_side))
            } else {
                None
            };
            let corrected_by_start: Option<[f64; 3]> = corrected.try_into().ok();
            let balanced_run = match topology {
                Topology::Series => Some(balanced_run(&cfg, opts, &dir, &label, &summary, progress)?),
                _ => None,
            };
            let (lo, hi) = corrected_by_start.map_or((String::new(), String::new()), |c| {
                let (lo, hi) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                (lo.to_string(), hi.to_string())
            });
            let row = Chapter3Row { summary, machines, thesis, source, balanced, corrected_by_start, balanced_run, account };
            let ((ours, method), (d, d_pct)) = (row.ours(), row.difference());
            let mut cells = vec![machines.map_or("", Machines::name).to_owned(), thesis.to_string(), balanced.map_or(String::new(), |b| b.0.to_string()), lo, hi];
            let spread = corrected_by_start.map_or(String::new(), |b| spread_pct(&b).to_string());
            let balanced_cell = row.balanced_run.as_ref().and_then(|b| b.as_ref().ok()).map_or(String::new(), f64::to_string);
            cells.extend([spread, balanced_cell, source.to_owned(), ours.to_string(), method.to_owned(), d.to_string(), d_pct.to_string()]);
            cells.extend(row.account.csv_cells());
            let _ = writeln!(csv, "{},{}", row.summary.csv_row(), study::csv_line(&cells));
            rows.push(row);
        }
    }
    write_atomic(&out.join("chapter3.csv"), &csv)?;
    let table = chapter3_table(&rows);
    write_atomic(&out.join("chapter3.md"), &table)?;
    print!("{table}");
    print!("\n{}", crate::differences::write(opts, out, progress)?);
    Ok(())
}

/// The table: ours beside the thesis's, with the saving relative to the conventional car.
fn chapter3_table(rows: &[Chapter3Row]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Fuel consumption, l/10 km (thesis chapter 3).\n\
         - SOC-balanced: the fuel at zero SOC change, from the least-squares line of fuel over SOC change of three runs started at SOC 0.45, 0.6 and 0.75 (the regression of SAE J1711); * marks an extrapolation (all three runs end below, or all above, their start).\n\
         - raw: the run from SOC 0.6; genset-corrected (series, thesis 3.4: the SOC made equal): the pack energy from the end SOC back to the start costed at the genset's fuel per kWh at its operating point, measured in the run; the run from SOC 0.6, in brackets the runs from 0.45 / 0.6 / 0.75 and their spread (what is left is the runs' own difference, not the SOC's), and the balanced run: the cycle run again from the SOC the run from 0.6 ended at until a run ends within {BALANCED_SOC} of its start (SAE J1711's preconditioning; at most {BALANCE_RUNS} runs).\n\
         - savings are the SOC-balanced figures against the conventional car; thesis: its figure and the section whose text gives it; \
         difference: ours (SOC-balanced; the conventional car's raw) − the thesis's, and relative to the thesis's.\n"
    );
    let _ = writeln!(t, "| vehicle | strategy | machines | cycle | ours, SOC-balanced (SAE J1711) | ours, raw | ours, genset-corrected (series) | thesis | difference | saving ours | saving thesis | SOC 0.6 → end | speed error RMS / max km/h | followed the trace |");
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let reference = |cycle: &str| rows.iter().find(|r| r.summary.vehicle == "conventional" && r.summary.cycle == cycle);
    for r in rows {
        let s = &r.summary;
        let ours = r.balanced.map_or(s.fuel_l_per_10km, |b| b.0);
        let (saving, saving_thesis) = match reference(&s.cycle) {
            Some(c) if s.vehicle != "conventional" => {
                let base = c.summary.fuel_l_per_10km;
                (format!("{:.0} %", 100.0 * (1.0 - ours / base)), format!("{:.0} %", 100.0 * (1.0 - r.thesis / c.thesis)))
            }
            _ => ("–".into(), "–".into()),
        };
        let soc = match (s.soc_start, s.soc_end) {
            (Some(a), Some(b)) => format!("{a:.3} → {b:.3}"),
            _ => "–".into(),
        };
        let balanced = r.balanced.map_or("–".into(), |(f, x)| format!("{f:.3}{}", if x { "*" } else { "" }));
        let corrected = corrected_cell(s.fuel_l_per_10km_soc_corrected, r.corrected_by_start, r.balanced_run.as_ref());
        let (d, d_pct) = r.difference();
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {balanced} | {:.3} | {corrected} | {:.2} ({}) | {d:+.3} ({d_pct:+.0} %) | {saving} | {saving_thesis} | {soc} | {:.2} / {:.1} | {} |",
            s.vehicle,
            s.strategy,
            r.machines.map_or("–", Machines::name),
            s.cycle,
            s.fuel_l_per_10km,
            r.thesis,
            r.source,
            s.speed_error_rms_kmh,
            s.speed_error_max_kmh,
            s.followed_trace_label()
        );
    }
    let _ = writeln!(
        t,
        "\nEnergy account of each run from SOC 0.6 (energies in MJ; see the account's definitions in `hev_master::account`): \
         mean ICE efficiency = ICE work / fuel energy; regenerated braking: the traction EM's generating work while the wheels drive the shaft; \
         the account residual: the Driveline's balance with the integrated works in place of its own.\n"
    );
    let _ = writeln!(t, "| vehicle | strategy | machines | cycle {}", account::TABLE_HEADER.replacen("\n|", "\n|---|---|---|---|", 1));
    for r in rows {
        let s = &r.summary;
        let _ = writeln!(t, "| {} | {} | {} | {} | {} |", s.vehicle, s.strategy, r.machines.map_or("–", Machines::name), s.cycle, account::table_cells(&r.account));
    }
    t
}

/// The genset-corrected cell: the run's figure, those of the three starts with their spread
/// (max − min over their mean), and the balanced run's.
fn corrected_cell(run: Option<f64>, by_start: Option<[f64; 3]>, balanced_run: Option<&Result<f64, String>>) -> String {
    let Some(c) = run else { return "–".into() };
    let balanced = match balanced_run {
        Some(Ok(f)) => format!("; balanced run {f:.3}"),
        Some(Err(why)) => format!("; balanced run: {why}"),
        None => String::new(),
    };
    match by_start {
        Some(b) => format!("{c:.3} ({:.3} / {:.3} / {:.3}, spread {:.1} %{balanced})", b[0], b[1], b[2], spread_pct(&b)),
        None if balanced.is_empty() => format!("{c:.3}"),
        None => format!("{c:.3} ({})", balanced.trim_start_matches("; ")),
    }
}

/// The spread of the figures of the three starts: (max − min) / mean [%].
fn spread_pct(b: &[f64; 3]) -> f64 {
    let (lo, hi) = b.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), &x| (a.min(x), z.max(x)));
    100.0 * (hi - lo) / (b.iter().sum::<f64>() / 3.0)
}

/// Peak-to-peak of `values` over `time` in [t0, t1].
fn peak_to_peak(time: &[f64], values: &[f64], t0: f64, t1: f64) -> f64 {
    let w: Vec<f64> = time.iter().zip(values).filter(|(t, _)| **t >= t0 && **t <= t1).map(|(_, v)| *v).collect();
    let (lo, hi) = w.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if w.is_empty() { 0.0 } else { hi - lo }
}

pub fn shaft(opts: &SimOptions, out: &Path, progress: &mut WithProgress) -> Result<(), String> {
    crate::outdir::ensure_folder(out, "--out")?;
    let mut report = String::from("Drive-shaft oscillations at the engine switch (thesis 3.5, Fig. 3.24), parallel vehicle, excluding strategy, NEDC\n\n");
    let _ = writeln!(report, "| damping | switch at | shaft torque p-p, 2 s after [N.m] | shaft speed difference p-p [rad/s] | speed difference RMS 0.3-2 s after [rad/s] |");
    let _ = writeln!(report, "|---|---|---|---|---|");
    let mut csv = String::from("case,switch_time_s,shaft_torque_pp_Nm,speed_difference_pp_rad_s,speed_difference_rms_late_rad_s\n");
    for (label, damping) in [("off", false), ("on (PID, eq. 3.2)", true)] {
        let mut cfg = VehicleConfig::new(Topology::Parallel);
        cfg.flexible_shaft = true;
        cfg.overrides.push(("controller".into(), "shaft_damping".into(), Value::Boolean(damping)));
        let dir = out.join(if damping { "damping_on" } else { "damping_off" });
        // The first ECE segment: the excluding strategy hands over to the ICE at 30 km/h (~60 s).
        let o = SimOptions { output_interval: opts.step.max(1e-3), stop_time: Some(90.0), ..opts.clone() };
        let (_, r) = progress(&format!("shaft damping {label}"), &mut |p| study::simulate(&cfg, &o, &dir, p))?;
        let mode = r.column("controller.mode").unwrap_or_default();
        // The first switch from the EM to the ICE.
        let switch = r.time.iter().zip(mode.windows(2)).find(|(_, m)| m[0] != 2.0 && m[0] != 3.0 && (m[1] == 2.0 || m[1] == 3.0)).map(|(t, _)| *t);
        let Some(ts) = switch else {
            return Err("no switch from EM to ICE drive found in the run".into());
        };
        let torque = r.column("driveline.shaft_torque").unwrap_or_default();
        let wf = r.column("driveline.omega_final").unwrap_or_default();
        let ww = r.column("driveline.omega_wheel").unwrap_or_default();
        let diff: Vec<f64> = wf.iter().zip(&ww).map(|(a, b)| a - b).collect();
        let tpp = peak_to_peak(&r.time, &torque, ts, ts + 2.0);
        let dpp = peak_to_peak(&r.time, &diff, ts, ts + 2.0);
        // After the clutch shock (the first 0.3 s), what the damping acts on: the residual ringing.
        let late: Vec<f64> = r.time.iter().zip(&diff).filter(|(t, _)| **t >= ts + 0.3 && **t <= ts + 2.0).map(|(_, d)| *d).collect();
        let mean = late.iter().sum::<f64>() / late.len().max(1) as f64;
        let rms = (late.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / late.len().max(1) as f64).sqrt();
        let _ = writeln!(report, "| {label} | {ts:.2} s | {tpp:.1} | {dpp:.3} | {rms:.4} |");
        let _ = writeln!(csv, "{},{ts},{tpp},{dpp},{rms}", if damping { "on" } else { "off" });
        // (--no-plots: none, this figure too)
        if !opts.plots {
            continue;
        }
        let window = switch_window(&r.time, ts);
        let pick = |v: &[f64], s: f64| window.iter().map(|&i| (r.time[i], v[i] * s)).collect::<Vec<_>>();
        let v = r.column("driveline.v_vehicle").unwrap_or_default();
        crate::plot::panels(
            &dir.join("switch.png"),
            &format!("engine switch, flexible shaft, damping {label}"),
            "time [s]",
            &[
                ("shaft torque [N.m]", vec![crate::plot::Series { name: "shaft", points: pick(&torque, 1.0) }]),
                ("shaft speed difference [rad/s]", vec![crate::plot::Series { name: "final - wheel", points: pick(&diff, 1.0) }]),
                ("vehicle speed [km/h]", vec![crate::plot::Series { name: "vehicle", points: pick(&v, 3.6) }]),
            ],
        )?;
    }
    write_atomic(&out.join("shaft.csv"), &csv)?;
    write_atomic(&out.join("shaft.md"), &report)?;
    print!("{report}");
    Ok(())
}

/// The co-simulation's fuel and SOC at communication steps of 100, 10 and 1 ms against the
/// monolithic reference at 0.1 ms (parallel vehicle, excluding strategy, NEDC).
pub fn convergence(opts: &SimOptions, out: &Path, progress: &mut WithProgress) -> Result<(), String> {
    crate::outdir::ensure_folder(out, "--out")?;
    let cfg = VehicleConfig::new(Topology::Parallel);
    let cycle = study::load_cycle(&opts.fmu_dir, &cfg.cycle)?;
    let stop = opts.stop_time.unwrap_or(cycle.end_time());
    let dt = 1e-4;
    let reference = crate::monolithic::run(&cfg, cycle, stop, dt, &mut |_, _| {})?;
    let mut report = format!(
        "Co-simulation vs the monolithic reference (dt = {dt} s): parallel vehicle, excluding strategy, NEDC to t = {stop} s\n\n\
         reference: fuel {:.6} l, distance {:.2} m, SOC end {:.5}\n\n\
         | communication step | fuel [l] | fuel error | SOC end | SOC error | distance error [m] |\n|---|---|---|---|---|---|\n",
        reference.fuel_l,
        reference.distance_m,
        reference.soc_end.unwrap_or(f64::NAN)
    );
    let mut csv = String::from("step_s,fuel_l,fuel_rel_error,soc_end,soc_error,distance_error_m\n");
    for h in [0.1, 0.01, 0.001] {
        let o = SimOptions { step: h, output_interval: 1.0, plots: false, stop_time: Some(stop), ..opts.clone() };
        let (s, _) = progress(&format!("co-simulation h = {h} s"), &mut |p| study::simulate(&cfg, &o, &out.join(format!("h_{h}")), p))?;
        let fe = s.fuel_l / reference.fuel_l - 1.0;
        let se = s.soc_end.unwrap_or(f64::NAN) - reference.soc_end.unwrap_or(f64::NAN);
        let de = s.distance_km * 1e3 - reference.distance_m;
        let _ = writeln!(report, "| {h} s | {:.6} | {:+.3e} | {:.5} | {se:+.2e} | {de:+.3} |", s.fuel_l, fe, s.soc_end.unwrap_or(f64::NAN));
        let _ = writeln!(csv, "{h},{},{fe},{},{se},{de}", s.fuel_l, s.soc_end.unwrap_or(f64::NAN));
    }
    write_atomic(&out.join("convergence.csv"), &csv)?;
    write_atomic(&out.join("convergence.md"), &report)?;
    print!("{report}");
    Ok(())
}

/// The rows the switch plot shows: from 1 s before the engine switch at `ts` to 3 s after it
/// (the clutch shock and the ringing that follows).
fn switch_window(time: &[f64], ts: f64) -> Vec<usize> {
    (0..time.len()).filter(|&i| time[i] >= ts - 1.0 && time[i] <= ts + 3.0).collect()
}

#[cfg(test)]
mod tests {
    /// The switch plot runs from 1 s before the switch to 3 s after it, both ends included.
    #[test]
    fn the_switch_plot_shows_a_second_before_and_three_after() {
        let time: Vec<f64> = (0..=100).map(|k| f64::from(k) * 0.1).collect();
        let w = super::switch_window(&time, 5.0);
        assert_eq!((w[0], *w.last().unwrap(), w.len()), (40, 80, 41), "{w:?}");
    }

    use super::*;

    #[test]
    fn soc_balanced_fuel_is_the_regression_line_at_zero() {
        // exactly on a line: the intercept
        let f = soc_balanced_fuel(&[(-0.2, 0.6), (-0.1, 0.55), (0.1, 0.45)]).unwrap();
        assert!((f - 0.5).abs() < 1e-12, "{f}");
        // least squares through noisy points: intercept of the fitted line
        let f = soc_balanced_fuel(&[(-0.2, 0.61), (-0.1, 0.54), (0.0, 0.50), (0.1, 0.46)]).unwrap();
        assert!((f - 0.5).abs() < 0.01, "{f}");
        assert!(soc_balanced_fuel(&[(0.1, 0.5), (0.1, 0.6)]).is_none());
        assert!(soc_balanced_fuel(&[(0.1, 0.5)]).is_none());
    }

    #[test]
    fn soc_balanced_fuel_of_a_fuel_independent_of_the_soc_change_is_that_fuel() {
        // When every run burns the same fuel whatever its SOC change, the regression line is
        // flat and its value at zero SOC change is that fuel, exactly: also for SOC changes
        // close together and far from zero (an extrapolation, the worst-conditioned case).
        for (x0, d) in [(0.7, 1e-6), (0.5, 1e-6), (-0.3, 2e-6), (0.05, 1e-4)] {
            for fuel in [0.5, 0.56, 0.75] {
                let points = [(x0, fuel), (x0 + d, fuel), (x0 + 2.0 * d, fuel)];
                let f = soc_balanced_fuel(&points).unwrap();
                assert!((f - fuel).abs() < 1e-12 * fuel, "{points:?}: {f}");
            }
        }
    }

    #[test]
    fn the_corrected_cell_gives_the_three_starts_and_their_spread() {
        // spread (0.506 − 0.490) / 0.4977 = 3.2 %
        assert_eq!(corrected_cell(Some(0.49), Some([0.497, 0.49, 0.506]), None), "0.490 (0.497 / 0.490 / 0.506, spread 3.2 %)");
        assert_eq!(corrected_cell(Some(0.49), None, None), "0.490");
        assert_eq!(corrected_cell(None, Some([0.497, 0.49, 0.506]), Some(&Ok(0.5))), "–");
        assert_eq!(
            corrected_cell(Some(0.49), Some([0.497, 0.49, 0.506]), Some(&Ok(0.4951))),
            "0.490 (0.497 / 0.490 / 0.506, spread 3.2 %; balanced run 0.495)"
        );
        assert_eq!(corrected_cell(Some(0.49), None, Some(&Err("no run balanced in 3".into()))), "0.490 (balanced run: no run balanced in 3)");
    }

    #[test]
    fn peak_to_peak_is_max_minus_min_inside_the_closed_window() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let v = [100.0, 3.0, -2.0, 5.5, 0.25, -100.0];
        // [1, 4]: 3, -2, 5.5, 0.25 (the ends included): 5.5 - (-2)
        assert_eq!(peak_to_peak(&t, &v, 1.0, 4.0), 7.5);
        // [1.5, 3.5]: -2, 5.5
        assert_eq!(peak_to_peak(&t, &v, 1.5, 3.5), 7.5);
        // [3.5, 4.5]: one sample, no swing
        assert_eq!(peak_to_peak(&t, &v, 3.5, 4.5), 0.0);
        // the whole run: 100 - (-100)
        assert_eq!(peak_to_peak(&t, &v, -1.0, 9.0), 200.0);
        // no sample inside: 0
        assert_eq!(peak_to_peak(&t, &v, 6.0, 7.0), 0.0);
    }
}
