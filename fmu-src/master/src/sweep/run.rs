//! Running a sweep: the cases still missing from `DIR/sweep.csv` run on `jobs` threads in this
//! process, each run with its own FMU instances of FMUs unpacked once for the whole sweep, or
//! each thread feeding its cases to a worker process ([`super::workers`]); each
//! finished run becomes a row (a failed run a row with its error); `sweep.csv` is rewritten
//! (atomically) as rows come in, in the spec's order, so that an interrupted sweep started
//! again runs only what is missing.

use super::machine::MachineError;
use super::stored::Stored;
use super::{Descriptions, Plan, Resolver, RunCase, fmu_files};
use crate::study::{self, Results};
use crate::trace::StrandWatch;
use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering, Recorder};
use hev_physics::cycle::DriveCycle;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering as AtomicOrdering};
use std::time::{Duration, Instant};

/// The columns after the parameters, in order. `wall_time_s` is last: the only column that
/// differs between two sweeps of the same spec.
/// What a summary column of sweep.csv holds, as [`run_case`] writes it: a resumed sweep reads
/// each cell back by it (`super::resume`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// A number in every row of a run that ended (ok, stranded); empty in an error row.
    Number,
    /// A number, or empty (an SOC the conventional car has not, the series car's correction, …).
    OptionalNumber,
    /// true or false in every row of a run that ended.
    Flag,
    /// true, false or empty.
    OptionalFlag,
    /// Free text (a trace miss's codes, an error).
    Text,
    /// ok, stranded or error.
    Status,
    /// The run's wall time: a number in every row.
    WallTime,
}

pub const SUMMARY_COLUMNS: [(&str, Cell); 24] = [
    ("fuel_l_per_10km", Cell::Number),
    ("fuel_l_per_10km_soc_balanced", Cell::OptionalNumber),
    ("soc_balanced_extrapolated", Cell::OptionalFlag),
    ("fuel_l_per_10km_soc_corrected", Cell::OptionalNumber),
    ("fuel_l", Cell::Number),
    ("fuel_l_per_10km_cycle", Cell::Number),
    ("soc_start", Cell::OptionalNumber),
    ("soc_end", Cell::OptionalNumber),
    ("distance_km", Cell::Number),
    ("cycle_distance_km", Cell::Number),
    ("distance_difference_pct", Cell::Number),
    ("speed_error_rms_kmh", Cell::Number),
    ("speed_error_max_kmh", Cell::Number),
    ("time_outside_band_s", Cell::Number),
    ("beyond_car_s", Cell::OptionalNumber),
    ("speed_error_max_within_car_kmh", Cell::OptionalNumber),
    ("energy_audit_residual", Cell::OptionalNumber),
    ("end_time_s", Cell::Number),
    ("planned_end_s", Cell::Number),
    ("followed_trace", Cell::Flag),
    ("trace_miss", Cell::Text),
    ("status", Cell::Status),
    ("error", Cell::Text),
    ("wall_time_s", Cell::WallTime),
];

/// The key on which the SOC-balanced figure regresses (the runs that differ only in it).
pub const SOC_INIT_KEY: &str = "battery.SOC_init";

/// One row of sweep.csv, by column.
pub type Row = HashMap<String, String>;

/// The header of sweep.csv for a spec with these parameter columns.
pub fn header(keys: &[String]) -> Vec<String> {
    std::iter::once("run_id".to_owned()).chain(keys.iter().cloned()).chain(SUMMARY_COLUMNS.iter().map(|(s, _)| s.to_string())).collect()
}

/// Fills `fuel_l_per_10km_soc_balanced`: for the runs that differ only in the start SOC
/// ([`SOC_INIT_KEY`]), the fuel at zero SOC change from the least-squares line of l/10 km over
/// the SOC change (SAE J1711's regression, as `hev reproduce chapter3`); empty where fewer than
/// two such runs with distinct SOC changes finished.
fn balance(keys: &[String], plan: &Plan, rows: &mut HashMap<String, Stored>) {
    let group_key = |i: usize| -> String { keys.iter().filter(|k| k.as_str() != SOC_INIT_KEY).map(|k| plan.cell(i, k).unwrap_or("")).collect::<Vec<_>>().join("\u{1f}") };
    let mut groups: HashMap<String, Vec<&str>> = HashMap::new();
    for i in 0..plan.len() {
        groups.entry(group_key(i)).or_default().push(plan.run_id(i));
    }
    let num = |r: &Stored, c: &str| r.get(c).and_then(|s| s.parse::<f64>().ok());
    for ids in groups.values() {
        let points: Vec<(f64, f64)> = ids
            .iter()
            .filter_map(|id| rows.get(*id))
            .filter(|r| r.get("status").is_some_and(|s| s == "ok"))
            .filter_map(|r| Some((num(r, "soc_end")? - num(r, "soc_start")?, num(r, "fuel_l_per_10km")?)))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect();
        let fuel = crate::reproduce::soc_balanced_fuel(&points);
        let balanced = fuel.map(|f| f.to_string()).unwrap_or_default();
        // every run ended below (or every run above) its start: zero SOC change lies outside them
        let one_side = points.iter().all(|p| p.0 < 0.0) || points.iter().all(|p| p.0 > 0.0);
        let extrapolated = fuel.map(|_| one_side.to_string()).unwrap_or_default();
        for id in ids {
            if let Some(r) = rows.get_mut(*id) {
                r.set("fuel_l_per_10km_soc_balanced", &balanced);
                r.set("soc_balanced_extrapolated", &extrapolated);
            }
        }
    }
}

/// Writes sweep.csv: the planned runs that have a row, in the spec's order.
pub fn write_rows(path: &Path, keys: &[String], plan: &Plan, rows: &mut HashMap<String, Stored>) -> Result<(), String> {
    balance(keys, plan, rows);
    // (streamed to the file: a copy of it in memory would be 300 MB for 1e6 rows)
    crate::outdir::write_atomic_with(path, |out| {
        let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(out);
        w.write_record(header(keys)).map_err(|e| e.to_string())?;
        for i in 0..plan.len() {
            if let Some(r) = rows.get(plan.run_id(i)) {
                // (each row is stored in this header's columns, `super::resume` and `execute`)
                w.write_record(r.cells()).map_err(|e| e.to_string())?;
            }
        }
        w.flush().map_err(|e| e.to_string())
    })
    .map_err(String::from)
}

/// The opened FMUs of a sweep, each archive unpacked once: one [`Loaded`] per list of
/// component FMUs, where a vehicle whose list is the beginning of another's (the conventional
/// car's of the parallel car's, the parallel car's of the series car's) shares the longer one.
pub struct Pool {
    sets: Vec<(Vec<String>, Loaded)>,
}

// SAFETY: a `Loaded` holds the unpacked folders, the model descriptions and the shared
// libraries' handles and function pointers, none of which change after opening. Each run
// creates, steps and frees its own instances on its own thread; the project's FMUs keep no
// global state (any number of instances per process, docs/fmus.md's FMI behaviour), and FMUs
// that declare canBeInstantiatedOnlyOncePerProcess are refused by `Pool::open`. The pool is
// dropped (the libraries closed) on the thread that opened it, after every run has ended.
unsafe impl Sync for Pool {}

impl Pool {
    pub fn open(fmu_dir: &Path, lists: &[Vec<String>]) -> Result<Pool, String> {
        let mut lists = lists.to_vec();
        lists.sort_by_key(|l| std::cmp::Reverse(l.len()));
        let mut sets: Vec<(Vec<String>, Loaded)> = Vec::new();
        for l in lists {
            if sets.iter().any(|(s, _)| s.starts_with(&l)) {
                continue;
            }
            let paths: Vec<PathBuf> = l.iter().map(|f| fmu_dir.join(f)).collect();
            let loaded = Loaded::open(&paths).map_err(|e| e.to_string())?;
            for i in 0..l.len() {
                if let Some(f) = loaded.fmu(i)
                    && f.model_description().co_simulation.as_ref().is_some_and(|c| c.can_be_instantiated_only_once_per_process)
                {
                    return Err(format!("{}: canBeInstantiatedOnlyOncePerProcess: its runs cannot run side by side in one process", f.path().display()));
                }
            }
            sets.push((l, loaded));
        }
        Ok(Pool { sets })
    }

    fn get(&self, files: &[String]) -> Option<&Loaded> {
        self.sets.iter().find(|(s, _)| s.starts_with(files)).map(|(_, l)| l)
    }
}

/// Keeps the rows in memory (and writes results.csv when asked), watching for stranding, as
/// `hev simulate` does.
struct SweepRecorder {
    csv: Option<crate::outdir::Guarded<CsvRecorder<std::fs::File>>>,
    results: Results,
    watch: StrandWatch,
    speeds: Option<(usize, usize)>,
    stop_on_strand: bool,
    /// In process: when the run's time limit is over (checked between communication steps).
    deadline: Option<Instant>,
    /// Whether the run was stopped at its deadline.
    late: std::cell::Cell<bool>,
}

impl Recorder for SweepRecorder {
    fn header(&mut self, names: &[String]) -> std::io::Result<()> {
        self.results.names = names.to_vec();
        let at = |n: &str| names.iter().position(|x| x == n);
        self.speeds = at("driveline.v_vehicle").zip(at("controller.v_demand"));
        self.csv.as_mut().map_or(Ok(()), |c| c.header(names))
    }
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        // a copy that an FMU's fork() made ends here (it would reply to the sweep as this process)
        cosim::guard::end_if_forked_copy();
        if let Some((v, d)) = self.speeds
            && let (Some(&v), Some(&d)) = (values.get(v), values.get(d))
        {
            self.watch.observe(time, v, d);
        }
        self.results.push(time, values);
        self.csv.as_mut().map_or(Ok(()), |c| c.row(time, values))
    }
    fn finish(&mut self) -> std::io::Result<()> {
        self.csv.as_mut().map_or(Ok(()), |c| c.finish())
    }
    fn stop_requested(&self) -> bool {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            self.late.set(true);
            return true;
        }
        self.stop_on_strand && self.watch.first.is_some()
    }
}

/// Runs one case on `loaded` (whose components are the case's vehicle's, or begin with them)
/// and gives its row's summary cells; a failed run is a row with its status and message, a
/// failure of the machine (writing its files on a full disk, …) is no row
/// ([`MachineError`]). With `limit` (in process, where no supervising process can end the
/// run) the run is stopped between two communication steps once it has taken longer, and is
/// an error row saying so.
pub fn run_case(case: &RunCase, loaded: &Loaded, cycle: &DriveCycle, results_dir: Option<&Path>, limit: Option<&super::workers::CaseLimit>) -> Result<Row, MachineError> {
    let started = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| simulate(case, loaded, cycle, results_dir, limit)))
        .unwrap_or_else(|_| Err(Failure::Case("the run panicked".into())));
    // (an FMU that forked in its last calls, after the last row)
    cosim::guard::end_if_forked_copy();
    let mut row: Row = SUMMARY_COLUMNS.iter().map(|(c, _)| (c.to_string(), String::new())).collect();
    match outcome {
        Ok((s, stranded_early)) => {
            // the figures as `hev simulate`'s summary.csv has them, by its column names
            // (the header's names have no comma; a cell may: a cycle file's path)
            let (names, values): (Vec<&str>, Vec<String>) = (study::Summary::csv_header().split(',').collect(), s.csv_cells());
            if names.len() != values.len() {
                row.insert("status".into(), "error".into());
                row.insert("error".into(), "the summary's CSV row does not fit its header".into());
            } else {
                for (k, v) in names.into_iter().zip(values) {
                    if row.contains_key(k) {
                        row.insert(k.into(), v);
                    }
                }
                row.insert("status".into(), if stranded_early { "stranded" } else { "ok" }.to_owned());
            }
            if stranded_early {
                row.insert("error".into(), "the car stranded; the run ended there and every figure is up to end_time_s (allow_trace_miss = true lets it go on)".into());
            }
        }
        Err(Failure::Machine(m)) => return Err(m),
        Err(Failure::Case(e)) => {
            row.insert("status".into(), "error".into());
            // one line per row
            row.insert("error".into(), e.replace(['\n', '\r'], " "));
        }
    }
    row.insert("wall_time_s".into(), format!("{:.3}", started.elapsed().as_secs_f64()));
    Ok(row)
}

/// Why a run gave no figures: its own failure (an error row) or the machine's (no row).
enum Failure {
    Case(String),
    Machine(MachineError),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Failure::Case(e)
    }
}

/// `r`, the outcome of the master's own work on the run's files: an OS error of the machine's
/// ([`MachineError::of`]) is the machine's failure, any other the run's.
fn own<T>(r: Result<T, crate::outdir::OsFailure>) -> Result<T, Failure> {
    r.map_err(|e| super::machine::classify(e).map_or_else(Failure::Machine, Failure::Case))
}

/// The run itself: as `study::simulate`, without plots, results.csv only when asked.
fn simulate(case: &RunCase, loaded: &Loaded, cycle: &DriveCycle, results_dir: Option<&Path>, limit: Option<&super::workers::CaseLimit>) -> Result<(study::Summary, bool), Failure> {
    let cfg = case.config()?;
    let system = cfg.system();
    for (i, c) in system.components.iter().enumerate() {
        let want = Path::new(&c.source).file_name().map(|f| f.to_os_string()).unwrap_or_default();
        if loaded.fmu(i).and_then(|f| f.path().file_name()).map(|f| f.to_os_string()) != Some(want) {
            return Err(Failure::Case(format!("component '{}': the sweep's opened FMUs do not fit this vehicle", c.name)));
        }
    }
    let study::Timing { stop, steps, every, .. } = case.timing(&cfg, cycle)?;
    let (record, energy) = crate::study::recorded_with_energy(&cfg, &system, loaded);
    // (each case alone: the sweep's other jobs keep their own rows beside it)
    let rows = crate::check::recorded_rows(steps, every);
    crate::check::recorded_rows_fit(rows, record.len(), every as f64 * case.step, stop, crate::check::available_memory())
        .map_err(|e| e.replace("--output-interval", "output_interval").replace("--stop", "stop"))?;
    let options = Options { start: 0.0, stop, step: case.step, ordering: Ordering::GaussSeidel, output_every: every, record, extrapolate: false };
    // results.csv written as results.csv.partial and renamed when its rows are complete
    // (crate::outdir::Partial::settle: a failed write keeps nothing, and says so)
    let (partial, csv) = match results_dir {
        Some(d) => {
            // runs/ and runs/<run_id>/ are hev's own folders: a link or a file there is refused
            if let Some(runs) = d.parent() {
                own(crate::outdir::ensure_own_folder(runs, "the sweep's runs folder"))?;
            }
            own(crate::outdir::ensure_own_folder(d, "the run's folder"))?;
            let (partial, file) = own(crate::outdir::Partial::create(d.join("results.csv")))?;
            (Some(partial), Some(crate::outdir::Guarded::new(CsvRecorder::new(file))))
        }
        None => (None, None),
    };
    let deadline = limit.and_then(|l| Instant::now().checked_add(l.time));
    let mut rec = SweepRecorder { csv, results: Results::default(), watch: StrandWatch::default(), speeds: None, stop_on_strand: !case.allow_trace_miss, deadline, late: false.into() };
    let result = study::to_the_end(&system, master::run(&system, loaded, &options, &mut rec, &mut |_, _| {}));
    let end_time = result.as_ref().map(|r| r.end_time).ok();
    match (partial, rec.csv.as_mut()) {
        (Some(partial), Some(csv)) => {
            // a write of results.csv that failed is the master's own work, the machine's
            // failure by its OS error; an error of the run itself (an FMU's) is the case's,
            // whatever its words
            let errno = csv.write_errno;
            let settled = partial.settle(csv, result, "", None).map(drop);
            own(settled.map_err(|message| crate::outdir::OsFailure { message, errno }))?
        }
        _ => result.map(drop).map_err(|e| e.to_string())?,
    }
    if let (true, Some(l), Some(t)) = (rec.late.get(), limit, end_time) {
        return Err(Failure::Case(l.stopped_in_process(t)));
    }
    if rec.speeds.is_none() {
        return Err(Failure::Case("the results have no driveline.v_vehicle or controller.v_demand".into()));
    }
    let mut summary = study::summarize(&cfg, cycle, &rec.results, &rec.watch, stop, &energy)?;
    summary.step_s = case.step;
    let stranded_early = summary.stranding.is_some() && !case.allow_trace_miss;
    if let Some(d) = results_dir {
        own(study::write_atomic(&d.join("summary.txt"), &summary.text()))?;
    }
    Ok((summary, stranded_early))
}

/// What a finished sweep reports.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub total: usize,
    pub ran: usize,
    pub ok: usize,
    pub failed: usize,
    pub missed_trace: usize,
}

/// Runs the planned cases missing from `out/sweep.csv` on `jobs` threads, rewriting sweep.csv
/// as runs finish; `progress(done, total)` after each.
/// Where and how a sweep runs.
#[derive(Debug, Clone)]
pub struct ExecOptions {
    pub fmu_dir: PathBuf,
    pub out: PathBuf,
    pub jobs: usize,
    /// Keep each run's results.csv under `out/runs/<run_id>/`.
    pub keep_results: bool,
    /// Run each job's cases in a worker process of this `hev` binary (`hev sweep-case
    /// --serve`, [`super::workers`]), so that a run whose FMU crashes or exits is an error row
    /// and the sweep goes on; None: on threads of this process.
    pub workers: Option<PathBuf>,
    /// The longest a case may take before its worker is ended (in process: before the run is
    /// stopped between two steps) and the case is an error row (None: each case's default,
    /// [`super::workers::CaseLimit::of_steps`]).
    pub case_timeout: Option<Duration>,
}

/// `rows`: those `out/sweep.csv` has ([`super::resume::read`]), which are not run again.
/// Each case to run is resolved again by `resolver` (the plan keeps only its key and cells).
/// A case the machine fails ([`MachineError`]) stops the sweep: no case is started after it,
/// the rows so far are written, and the error ([`MachineError::stopped`]) names it.
pub fn execute(plan: &Plan, keys: &[String], resolver: &std::sync::Mutex<Resolver>, opts: &ExecOptions, rows: HashMap<String, Stored>, progress: &mut dyn FnMut(usize, usize)) -> Result<Report, String> {
    let (fmu_dir, out, jobs, keep_results) = (opts.fmu_dir.as_path(), opts.out.as_path(), opts.jobs, opts.keep_results);
    crate::outdir::ensure_folder(out, "--out")?;
    if keep_results {
        // (a link or a file there would make every run an error row, kept for good: refused
        // now, before any run)
        crate::outdir::ensure_own_folder(&out.join("runs"), "the sweep's runs folder")?;
    }
    let csv_path = out.join("sweep.csv");
    let mut rows = rows;
    // the cases to run: each run once (the first case of its run_id), in order
    let pending: Vec<usize> = {
        let mut seen = std::collections::HashSet::new();
        (0..plan.len()).filter(|i| !rows.contains_key(plan.run_id(*i)) && seen.insert(plan.run_id(*i))).collect()
    };
    if keep_results {
        // a run's folder that is a file or a link would make its run an error row kept for
        // good (a resume after it is moved away would not run it): refused before any run
        for i in &pending {
            let d = out.join("runs").join(plan.run_id(*i));
            if std::fs::symlink_metadata(&d).is_ok_and(|m| !m.is_dir()) {
                crate::outdir::ensure_own_folder(&d, "the run's folder")?;
            }
        }
    }
    let mut lists: Vec<Vec<String>> = Vec::new();
    for i in &pending {
        let l = plan.fmu_list(*i);
        if !lists.iter().any(|x| x.as_slice() == l) {
            lists.push(l.to_vec());
        }
    }
    // (worker processes open their own FMUs)
    let pool = if opts.workers.is_some() { Pool { sets: Vec::new() } } else { Pool::open(fmu_dir, &lists)? };
    let total = pending.len();
    let next = AtomicUsize::new(0);
    let mut report = Report { total: plan.len(), ran: total, ..Report::default() };
    progress(0, total);
    // a failure of the machine (a full disk, too few descriptors) stops the sweep: no case is
    // started after it, its case has no row
    let stop = AtomicBool::new(false);
    let mut stopped: Option<(usize, MachineError)> = None;
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<Row, MachineError>)>();
    let result = std::thread::scope(|s| -> Result<(), String> {
        for _ in 0..jobs.max(1).min(total.max(1)) {
            let tx = tx.clone();
            let (pending, pool, next, stop) = (&pending, &pool, &next, &stop);
            let mut worker = opts.workers.as_deref().map(|exe| super::workers::WorkerProcess::new(exe, fmu_dir, out));
            s.spawn(move || {
                // a row for the receiver; the machine failed: this thread starts no further
                // case (the receiver stops the others; before it has, this one would start
                // its next case, and a worker that ended gives it an error row)
                let send = |case: usize, row: Result<Row, MachineError>| {
                    if row.is_err() {
                        stop.store(true, AtomicOrdering::SeqCst);
                    }
                    tx.send((case, row)).is_ok()
                };
                while !stop.load(AtomicOrdering::SeqCst) {
                    let i = next.fetch_add(1, AtomicOrdering::SeqCst);
                    let Some(&case) = pending.get(i) else { break };
                    // the case whole again, and its cycle (all read by the plan)
                    let resolved = resolver.lock().map_err(|_| crate::outdir::OsFailure::from("the plan's resolver was poisoned")).and_then(|mut r| {
                        let p = r.planned(case)?;
                        let cycle = r.cycles.get(&p.case.cycle).cloned();
                        Ok((p, cycle))
                    });
                    let (p, cycle) = match resolved {
                        Ok(x) => x,
                        Err(e) => {
                            // (a file it names changed since the plan: its error row; one that
                            // cannot be read for the machine's failure: none)
                            let row = super::machine::classify(e).map(|e| {
                                let mut row = error_row(&e);
                                row.insert("run_id".into(), plan.run_id(case).to_owned());
                                row.extend(plan.cells(case).map(|(k, v)| (k.to_owned(), v.to_owned())));
                                row
                            });
                            if !send(case, row) {
                                break;
                            }
                            continue;
                        }
                    };
                    let row = match (p.case.config(), cycle) {
                        _ if worker.is_some() => {
                            let limit = super::workers::CaseLimit::of(&p, opts.case_timeout);
                            worker.as_mut().map_or_else(|| Ok(error_row("no worker")), |w| w.run(&p, keep_results, &limit))
                        }
                        (Ok(cfg), Some(cycle)) => match pool.get(&fmu_files(&cfg)) {
                            Some(loaded) => {
                                let dir = keep_results.then(|| out.join("runs").join(&p.run_id));
                                run_case(&p.case, loaded, &cycle, dir.as_deref(), Some(&super::workers::CaseLimit::of(&p, opts.case_timeout)))
                            }
                            None => Ok(error_row("no opened FMUs for this vehicle")),
                        },
                        (Err(e), _) => Ok(error_row(&e)),
                        (_, None) => Ok(error_row(&format!("cycle '{}' not loaded", p.case.cycle))),
                    };
                    if !send(case, row.map(|r| with_case(r, &p.run_id, &p.case))) {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let head: std::sync::Arc<[String]> = header(keys).into();
        let mut next_write = Instant::now() + MIN_WRITE_INTERVAL;
        let mut done = 0;
        for (case, row) in rx {
            done += 1;
            let row = match row {
                Ok(row) => row,
                Err(m) => {
                    stop.store(true, AtomicOrdering::SeqCst);
                    stopped.get_or_insert((case, m));
                    continue;
                }
            };
            rows.insert(plan.run_id(case).to_owned(), Stored::new(&head, &row));
            if Instant::now() >= next_write {
                let started = Instant::now();
                if let Err(e) = write_rows(&csv_path, keys, plan, &mut rows) {
                    stop.store(true, AtomicOrdering::SeqCst);
                    return Err(e);
                }
                next_write = Instant::now() + next_write_after(started.elapsed());
                count_write();
            }
            progress(done, total);
        }
        Ok(())
    });
    write_rows(&csv_path, keys, plan, &mut rows)?;
    count_write();
    result?;
    if let Some((case, m)) = stopped {
        let missing = pending.iter().filter(|i| !rows.contains_key(plan.run_id(**i))).count();
        let cells: Vec<String> = plan.cells(case).map(|(k, v)| format!("{k} = {v}")).collect();
        return Err(m.stopped(plan.run_id(case), &cells.join(", "), missing));
    }
    for i in 0..plan.len() {
        if let Some(r) = rows.get(plan.run_id(i)) {
            match r.get("status") {
                Some("ok") => report.ok += 1,
                _ => report.failed += 1,
            }
            if r.get("followed_trace") == Some("false") {
                report.missed_trace += 1;
            }
        }
    }
    Ok(report)
}

/// The least time between two rewrites of sweep.csv while a sweep runs.
const MIN_WRITE_INTERVAL: Duration = Duration::from_secs(1);

/// How long after a rewrite of sweep.csv that took `took` the next one may begin: at least
/// [`MIN_WRITE_INTERVAL`] and 20 times as long, so that rewriting the whole file (O(rows)
/// bytes: 300 MB for 1e6 rows) takes at most 1/21 of a sweep's time whatever its size; what
/// an interrupted sweep loses is the rows since the last rewrite, which a resume runs again.
fn next_write_after(took: Duration) -> Duration {
    MIN_WRITE_INTERVAL.max(took.saturating_mul(20))
}

/// With `HEV_SWEEP_COUNT_WRITES` set (the tests' hook), each rewrite of sweep.csv says so on
/// stderr, for a test to count them.
fn count_write() {
    if std::env::var_os("HEV_SWEEP_COUNT_WRITES").is_some() {
        eprintln!("hev: sweep.csv written");
    }
}

pub(super) fn error_row(e: &str) -> Row {
    let mut row: Row = SUMMARY_COLUMNS.iter().map(|(c, _)| (c.to_string(), String::new())).collect();
    row.insert("status".into(), "error".into());
    row.insert("error".into(), e.replace(['\n', '\r'], " "));
    row.insert("wall_time_s".into(), "0.000".into());
    row
}

/// A Dask worker's runs (`hev sweep-case`): one case at a time, on FMUs opened once and kept
/// for the next case (with the model descriptions, the archives' digests and the shipped
/// cycles), as `hev sweep`'s threads share one [`Pool`]. Each run still creates, steps and
/// frees its own FMU instances.
pub struct Worker {
    fmu_dir: PathBuf,
    mds: Descriptions,
    sets: Vec<(Vec<String>, Loaded)>,
    cycles: HashMap<String, DriveCycle>,
}

impl Worker {
    pub fn new(fmu_dir: &Path) -> Worker {
        Worker { fmu_dir: fmu_dir.to_path_buf(), mds: Descriptions::new(fmu_dir), sets: Vec::new(), cycles: HashMap::new() }
    }

    /// Checks the key against this machine's FMUs (a worker with other FMUs would compute
    /// other figures under the same key), runs the case and gives its row; a case this worker
    /// refuses (its row would not be the client's) or cannot run for a failure of the machine
    /// (its FMUs not unpacked for a full temporary folder, …) has none ([`NoRow`]); a failed
    /// run is a row.
    pub fn run(&mut self, run_id: &str, case: &RunCase, results_dir: Option<&Path>) -> Result<Row, NoRow> {
        // (reading the FMUs' descriptions and the cycle again, unpacking the FMUs: the
        // master's own work, whose OS errors may be the machine's, by their number)
        let own = NoRow::of;
        let cfg = case.config().map_err(NoRow::Refused)?;
        let guids = self.mds.guids(&cfg).map_err(own)?;
        let effective = self.mds.effective_parameters(&cfg).map_err(own)?;
        let file = super::is_cycle_file(&case.cycle);
        let bytes = super::cycle_file_bytes(&case.cycle).map_err(own)?;
        let key = case.key(&effective, &guids, bytes.as_deref()).map_err(own)?;
        if key != run_id {
            // (the key it has here is not told: it would let an edited case be sent again as it)
            return Err(NoRow::Refused(format!(
                "the case's run_id {run_id} is not its key here: this worker's FMUs ({}), cycle file or input tables differ from the client's, or the case was edited",
                self.fmu_dir.display()
            )));
        }
        // a cycle file is read again for each case (its contents are in the key); a shipped
        // cycle is in the FMUs, which do not change under a key
        let cycle = match self.cycles.get(&case.cycle) {
            Some(c) if !file => c.clone(),
            _ => {
                let c = study::load_cycle(&self.fmu_dir, &case.cycle).map_err(own)?;
                if !file {
                    self.cycles.insert(case.cycle.clone(), c.clone());
                }
                c
            }
        };
        // a case `hev simulate` would refuse is refused here too (a client's plan refuses it)
        case.timing(&cfg, &cycle).map_err(NoRow::Refused)?;
        case.check_cells().map_err(NoRow::Refused)?;
        let files = fmu_files(&cfg);
        if !self.sets.iter().any(|(s, _)| s.starts_with(&files)) {
            let paths: Vec<PathBuf> = files.iter().map(|f| self.fmu_dir.join(f)).collect();
            match Loaded::open(&paths) {
                Ok(l) => self.sets.push((files.clone(), l)),
                // the machine's by the OS error of unpacking or loading; else the FMUs' own
                // failure, the case's error row
                Err(e) => return MachineError::of_load(&e).map_or_else(|| Ok(with_case(error_row(&e.to_string()), run_id, case)), |m| Err(NoRow::Machine(m))),
            }
        }
        let loaded = self.sets.iter().find(|(s, _)| s.starts_with(&files)).map(|(_, l)| l).ok_or_else(|| NoRow::Refused("no opened FMUs for this vehicle".into()))?;
        // (no limit here: the process that sent the case ends this one past its limit)
        let row = run_case(case, loaded, &cycle, results_dir, None).map_err(NoRow::Machine)?;
        Ok(with_case(row, run_id, case))
    }
}

/// Why a worker gives no row for a case.
#[derive(Debug)]
pub enum NoRow {
    /// It cannot run this case here (not this worker's key, a case `hev simulate` refuses).
    Refused(String),
    /// The machine failed ([`MachineError`]): a resume runs the case.
    Machine(MachineError),
}

impl NoRow {
    /// A failure of the worker's own work on its files: the machine's, or a refusal.
    pub fn of(e: crate::outdir::OsFailure) -> NoRow {
        super::machine::classify(e).map_or_else(NoRow::Machine, NoRow::Refused)
    }
}

/// `row` as a row of sweep.csv: with its run_id and its case's parameter cells.
pub(super) fn with_case(mut row: Row, run_id: &str, case: &RunCase) -> Row {
    row.insert("run_id".into(), run_id.to_owned());
    for (k, v) in &case.cells {
        row.insert(k.clone(), v.clone());
    }
    row
}

#[cfg(test)]
mod tests {
    use super::super::Planned;
    use super::*;

    fn planned(id: &str, soc: &str, strategy: &str) -> Planned {
        let id = format!("{id:0>16}");
        let case = RunCase {
            vehicle: "parallel".into(),
            strategy: strategy.into(),
            cycle: "NEDC".into(),
            machines: "sized".into(),
            preset: "sized".into(),
            step: 1e-3,
            stop: None,
            output_interval: 0.1,
            allow_trace_miss: false,
            flexible_shaft: false,
            parameters: Vec::new(),
            cells: vec![("strategy".into(), strategy.into()), (SOC_INIT_KEY.into(), soc.into())],
            max_steps: crate::check::MAX_STEPS,
        };
        Planned { run_id: id, case, warnings: Vec::new(), steps: 0 }
    }

    fn row(soc_start: &str, soc_end: &str, fuel: &str) -> Row {
        [("status", "ok"), ("soc_start", soc_start), ("soc_end", soc_end), ("fuel_l_per_10km", fuel)].into_iter().map(|(a, b)| (a.to_owned(), b.to_owned())).collect()
    }

    #[test]
    fn the_soc_balanced_fuel_is_extrapolated_where_every_run_ended_on_one_side_of_its_start() {
        // group "ecms": SOC changes -0.25 and -0.125 with 6 and 5 l/10 km, both below the
        // start: the line through them, slope -1 / 0.125 = -8, is 5 - 8 * 0.125 = 4 at zero
        // change, beyond both runs. Group "mixed": changes -0.25 and +0.25 with 6 and 4: 5
        // at zero change, between them.
        let keys: Vec<String> = ["strategy", SOC_INIT_KEY].map(String::from).to_vec();
        let planned = Plan::of(&keys, &[planned("a", "0.5", "ecms"), planned("b", "0.75", "ecms"), planned("c", "0.5", "mixed"), planned("d", "0.25", "mixed")]).unwrap();
        let head: std::sync::Arc<[String]> = header(&keys).into();
        let mut rows: HashMap<String, Stored> =
            [("a", row("0.5", "0.25", "6")), ("b", row("0.75", "0.625", "5")), ("c", row("0.5", "0.25", "6")), ("d", row("0.25", "0.5", "4"))]
                .into_iter()
                .map(|(id, r)| (format!("{id:0>16}"), Stored::new(&head, &r)))
                .collect();
        balance(&keys, &planned, &mut rows);
        for (id, fuel, extrapolated) in [("a", "4", "true"), ("b", "4", "true"), ("c", "5", "false"), ("d", "5", "false")] {
            let r = &rows[&format!("{id:0>16}")];
            assert_eq!((r.get("fuel_l_per_10km_soc_balanced"), r.get("soc_balanced_extrapolated")), (Some(fuel), Some(extrapolated)), "run {id}");
        }
    }
}
