//! The thesis's experiments from the command line.
//!
//! - `chapter3`: fuel consumption of the conventional car and of the excluding, mixed and
//!   series strategies on NEDC and US06 (thesis 3.2–3.4), beside the thesis's figures; the
//!   hybrids with the sized machines and with the thesis's Appendix A machine. Every hybrid
//!   runs from SOC 0.45, 0.6 and 0.75 for SAE J1711's regression (the SOC-balanced figure);
//!   the series car's genset-corrected figure is SAE J1711's preconditioning from each of the
//!   three starts (`precondition`: the cycle repeated from the previous run's end SOC until a
//!   run ends within [`BALANCED_SOC`] of its start, at most [`BALANCE_RUNS`] repeats, that run
//!   corrected by `crate::soc_correction`), so that it does not depend on the start (spread
//!   0.0016 % on NEDC, 0.003 % on WLTC3b, 0.11 % on US06 with the sized machines, against the
//!   one-run correction's 1.06 %, 0.08 %, 0.58 %); the one-run correction stays beside it as
//!   the diagnostic `hev simulate` gives. The preconditioning repeats are the cost: one to
//!   three more runs per start (`DIR/balanced_k` below the start's folder), the repeat from
//!   0.6's end the same run as the former balanced run.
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

/// The most repeats the preconditioning from one start may take: the demand start holds the
/// series car's end SOC whatever its start on NEDC and WLTC3b (one repeat balances them), US06
/// from 0.75 takes two; with the thesis's machines on US06 none balances (the SOC climbs
/// towards the pack's limit), and the bound keeps that row at three repeats per start.
pub const BALANCE_RUNS: usize = 3;

/// The series car's figure from one start by SAE J1711's preconditioning (thesis 3.4's "run the
/// electric machine until the SOC values are equal"): the cycle run again from the SOC the run
/// `from` ended at, and again from each repeat's end, until a repeat ends within
/// [`BALANCED_SOC`] of its own start, at most [`BALANCE_RUNS`] repeats (`dir/balanced_k`). The
/// figure is that repeat's SOC-corrected l/10 km (what is left of its SOC difference costed as
/// the genset's), or the last repeat's where none balanced.
fn precondition(
    cfg: &VehicleConfig, opts: &SimOptions, dir: &Path, label: &str, from: &Summary, progress: &mut WithProgress,
) -> Result<Preconditioned, String> {
    let mut end = from.soc_end;
    let mut last = Preconditioned { runs: 0, soc_residual: None, l_per_10km: None };
    for k in 1..=BALANCE_RUNS {
        let Some(soc) = end else { break };
        let mut c = cfg.clone();
        c.overrides.push(("battery".into(), "SOC_init".into(), Value::Real(soc)));
        let o = SimOptions { plots: false, ..opts.clone() };
        let d = dir.join(format!("balanced_{k}"));
        let s = progress(&format!("{label} balanced run {k}"), &mut |p| study::simulate(&c, &o, &d, p))?.0;
        last = Preconditioned { runs: k, soc_residual: s.soc_start.zip(s.soc_end).map(|(a, b)| b - a), l_per_10km: s.fuel_l_per_10km_soc_corrected };
        if last.balanced() {
            break;
        }
        end = s.soc_end;
    }
    Ok(last)
}

/// What the preconditioning from one start gives (`precondition`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preconditioned {
    /// The repeats run (0 when the run it starts from recorded no SOC).
    pub runs: usize,
    /// The end SOC − the start SOC of the last repeat, the one the figure comes from (None: no
    /// SOC recorded).
    pub soc_residual: Option<f64>,
    /// That repeat's SOC-corrected l/10 km (None: not computed, e.g. the genset never ran at its
    /// operating point).
    pub l_per_10km: Option<f64>,
}

impl Preconditioned {
    /// Whether the figure's repeat ended within [`BALANCED_SOC`] of its start.
    pub fn balanced(&self) -> bool {
        self.soc_residual.is_some_and(|r| r.abs() <= BALANCED_SOC)
    }

    /// Why the figure is not a balanced repeat's, in words (None when it is).
    fn problem(&self) -> Option<String> {
        let Some(r) = self.soc_residual else { return Some("no SOC recorded".into()) };
        let off = (r.abs() > BALANCED_SOC).then(|| format!("not balanced in {} runs (the last ends {r:+.4} from its start)", self.runs));
        let uncorrected = self.l_per_10km.is_none().then(|| format!("repeat {} has no corrected figure", self.runs));
        let both: Vec<String> = off.into_iter().chain(uncorrected).collect();
        (!both.is_empty()).then(|| both.join(", "))
    }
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

/// The index in [`SOC_INITS`] of the run behind the raw figure, the plots and the account (0.6).
pub const RAW_START: usize = 1;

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
    /// The series car's SOC-corrected l/10 km from each of [`SOC_INITS`], in that order, by
    /// preconditioning ([`Chapter3Row::preconditioned`]), where every start has one: the figure
    /// that does not depend on the start.
    pub corrected_by_start: Option<[f64; 3]>,
    /// The one-run correction of the runs from each of [`SOC_INITS`] (each run's own end SOC
    /// priced back to its start, `Summary::fuel_l_per_10km_soc_corrected`), where every one has
    /// it: the diagnostic a single `hev simulate` gives.
    pub one_run_by_start: Option<[f64; 3]>,
    /// The series car's preconditioning from each of [`SOC_INITS`] (empty for the other cars).
    pub preconditioned: Vec<Preconditioned>,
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
         soc_corrected_spread_pct,soc_balanced_run_l_per_10km,soc_preconditioned_l_per_10km,soc_preconditioned_min_l_per_10km,\
         soc_preconditioned_max_l_per_10km,soc_preconditioned_spread_pct,soc_preconditioned_balanced,soc_preconditioned_residual_max,\
         soc_preconditioned_runs,thesis_source,ours_l_per_10km,ours_method,difference_l_per_10km,difference_pct,{}\n",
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
            let mut one_run = Vec::new();
            let mut preconditioned = Vec::new();
            let balanced = if topology.has_battery() {
                let mut points = Vec::new();
                for soc in SOC_INITS {
                    let (s, d) = if soc == SOC_INITS[RAW_START] {
                        (summary.clone(), dir.clone())
                    } else {
                        let mut c = cfg.clone();
                        c.overrides.push(("battery".into(), "SOC_init".into(), Value::Real(soc)));
                        let o = SimOptions { plots: false, ..opts.clone() };
                        let d = dir.join(format!("soc_init_{soc}"));
                        (progress(&format!("{label} SOC_init {soc}"), &mut |p| study::simulate(&c, &o, &d, p))?.0, d)
                    };
                    if let (Some(a), Some(b)) = (s.soc_start, s.soc_end) {
                        points.push((b - a, s.fuel_l / s.distance_km * 10.0));
                    }
                    one_run.extend(s.fuel_l_per_10km_soc_corrected);
                    if topology == Topology::Series {
                        preconditioned.push(precondition(&cfg, opts, &d, &format!("{label} from {soc}"), &s, progress)?);
                    }
                }
                let all_same_side = points.iter().all(|p| p.0 < 0.0) || points.iter().all(|p| p.0 > 0.0);
                soc_balanced_fuel(&points).map(|f| (f, all_same_side))
            } else {
                None
            };
            let one_run_by_start: Option<[f64; 3]> = one_run.try_into().ok();
            let corrected_by_start: Option<[f64; 3]> = preconditioned.iter().map(|p| p.l_per_10km).collect::<Option<Vec<f64>>>().and_then(|v| v.try_into().ok());
            let row = Chapter3Row { summary, machines, thesis, source, balanced, corrected_by_start, one_run_by_start, preconditioned, account };
            let ((ours, method), (d, d_pct)) = (row.ours(), row.difference());
            let number = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
            let min_max = |b: Option<[f64; 3]>| {
                b.map_or([String::new(), String::new()], |c| {
                    let (lo, hi) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                    [lo.to_string(), hi.to_string()]
                })
            };
            let from_raw_start = row.preconditioned.get(RAW_START);
            let series = !row.preconditioned.is_empty();
            let mut cells = vec![machines.map_or("", Machines::name).to_owned(), thesis.to_string(), number(balanced.map(|b| b.0))];
            cells.extend(min_max(one_run_by_start));
            cells.push(number(one_run_by_start.map(|b| spread_pct(&b))));
            cells.push(number(from_raw_start.filter(|p| p.balanced()).and_then(|p| p.l_per_10km)));
            cells.push(number(from_raw_start.and_then(|p| p.l_per_10km)));
            cells.extend(min_max(corrected_by_start));
            cells.push(number(corrected_by_start.map(|b| spread_pct(&b))));
            cells.push(if series { row.preconditioned.iter().all(Preconditioned::balanced).to_string() } else { String::new() });
            let residual = row.preconditioned.iter().map(|p| p.soc_residual.map(f64::abs)).collect::<Option<Vec<f64>>>();
            cells.push(number(residual.filter(|_| series).map(|r| r.into_iter().fold(0.0, f64::max))));
            cells.push(if series { row.preconditioned.iter().map(|p| p.runs).sum::<usize>().to_string() } else { String::new() });
            cells.extend([source.to_owned(), ours.to_string(), method.to_owned(), d.to_string(), d_pct.to_string()]);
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
         - raw: the run from SOC 0.6; genset-corrected (series, thesis 3.4: the SOC made equal, as SAE J1711's preconditioning): from each start SOC the cycle run again from the SOC the previous run ended at until a run ends within {BALANCED_SOC} of its own start (at most {BALANCE_RUNS} runs), that run's fuel with what is left of its SOC difference costed at the genset's fuel per kWh at its operating point, measured in the run; the figure from SOC 0.6, in brackets those from 0.45 / 0.6 / 0.75 and their spread, a start whose last run did not balance, and the one-run correction (the run from 0.6 corrected by its own SOC difference, as `hev simulate` gives it) with its spread over the three starts.\n\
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
        let corrected = corrected_cell(&r.preconditioned, s.fuel_l_per_10km_soc_corrected, r.one_run_by_start);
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

/// The genset-corrected cell (series): the preconditioned figure from SOC 0.6, those from the
/// three starts ([`SOC_INITS`], `pre` in that order) with their spread (max − min over their
/// mean), every start whose figure is not a balanced run's and why, and the one-run correction
/// of the run from 0.6 (`one_run`) with its spread over the starts (`one_run_by_start`).
fn corrected_cell(pre: &[Preconditioned], one_run: Option<f64>, one_run_by_start: Option<[f64; 3]>) -> String {
    let Some(raw) = pre.get(RAW_START) else { return "–".into() };
    let figure = |x: Option<f64>| x.map_or("–".to_owned(), |f| format!("{f:.3}"));
    let mut parts = Vec::new();
    if let Some(b) = pre.iter().map(|p| p.l_per_10km).collect::<Option<Vec<f64>>>().and_then(|v| <[f64; 3]>::try_from(v).ok()) {
        parts.push(format!("{:.3} / {:.3} / {:.3}, spread {:.1} %", b[0], b[1], b[2], spread_pct(&b)));
    }
    parts.extend(SOC_INITS.iter().zip(pre).filter_map(|(soc, p)| p.problem().map(|why| format!("from {soc}: {why}"))));
    let spread = one_run_by_start.map_or(String::new(), |b| format!(" (spread {:.1} %)", spread_pct(&b)));
    parts.push(format!("one run: {}{spread}", figure(one_run)));
    format!("{} ({})", figure(raw.l_per_10km), parts.join("; "))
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
    fn the_corrected_cell_gives_the_three_starts_their_spread_and_what_did_not_balance() {
        let ok = |f: f64| Preconditioned { runs: 1, soc_residual: Some(1e-4), l_per_10km: Some(f) };
        // spread (0.506 − 0.490) / 0.4977 = 3.2 %; the one-run correction's (0.52 − 0.48) / 0.5 = 8.0 %
        assert_eq!(
            corrected_cell(&[ok(0.497), ok(0.49), ok(0.506)], Some(0.5), Some([0.48, 0.5, 0.52])),
            "0.490 (0.497 / 0.490 / 0.506, spread 3.2 %; one run: 0.500 (spread 8.0 %))"
        );
        assert_eq!(corrected_cell(&[], Some(0.5), None), "–");
        // the last of three repeats still 0.031 above its start: its figure, marked
        let off = Preconditioned { runs: 3, soc_residual: Some(0.0312), l_per_10km: Some(0.854) };
        assert!(!off.balanced() && ok(0.5).balanced());
        assert_eq!(
            corrected_cell(&[ok(0.85), off, ok(0.86)], Some(0.85), None),
            "0.854 (0.850 / 0.854 / 0.860, spread 1.2 %; from 0.6: not balanced in 3 runs (the last ends +0.0312 from its start); one run: 0.850)"
        );
        // a balanced repeat without a corrected figure, one neither balanced nor corrected, none run
        let none = Preconditioned { runs: 2, soc_residual: Some(0.0), l_per_10km: None };
        let neither = Preconditioned { runs: 3, soc_residual: Some(0.029), l_per_10km: None };
        assert_eq!(
            corrected_cell(&[none, neither, Preconditioned { runs: 0, soc_residual: None, l_per_10km: None }], None, None),
            "– (from 0.45: repeat 2 has no corrected figure; from 0.6: not balanced in 3 runs (the last ends +0.0290 from its start), \
             repeat 3 has no corrected figure; from 0.75: no SOC recorded; one run: –)"
        );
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
