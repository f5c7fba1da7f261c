//! `hev sweep` and `hev sweep-case` (the Dask workers' command).

use super::run::{self, Row};
use super::{Plan, Planned, Resolver, RunCase, plan, resume, spec};
use crate::default_fmu_dir;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::io::Read as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Clone)]
pub struct SweepArgs {
    /// The sweep's spec (TOML): base, grid, table, sample (see `fmu-src/master/src/sweep/spec.rs`
    /// and docs/sweeps.md).
    pub spec: PathBuf,
    /// Output folder: sweep.csv, the plots, runs/<run_id>/ (with `results = true`).
    #[arg(long, value_parser = crate::outdir::absolute)]
    pub out: PathBuf,
    /// Runs at once (worker processes, or threads with --in-process; each run its own FMU
    /// instances).
    #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub jobs: usize,
    #[command(flatten)]
    pub fmus: crate::FmuDirArgs,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Check the spec and print the plan as JSON (columns, every case with its run_id and
    /// the runs still missing from --out): what `python -m hev_sweep` submits to Dask.
    #[arg(long)]
    pub plan: bool,
    /// Check the spec and print the plan as JSON Lines, for a client that reads it as it
    /// comes: a first line {"columns", "cases": how many, "pending": how many runs are missing
    /// from --out, "results", "fmu_dir"}, then one line for each missing run (its first case,
    /// as in --plan's "cases"), in order.
    #[arg(long, conflicts_with_all = ["plan", "no_run"])]
    pub plan_lines: bool,
    /// Run nothing: rewrite sweep.csv from the rows it has (in the spec's order, the
    /// SOC-balanced figures) and draw the plots (after Dask workers added rows).
    #[arg(long)]
    pub no_run: bool,
    /// The most cases the spec may expand to (its grid, table and sample are counted before
    /// any case is made).
    #[arg(long, default_value_t = spec::MAX_CASES)]
    pub max_cases: u64,
    /// The most communication steps a run may take (as `hev simulate --max-steps`).
    #[arg(long, default_value_t = crate::check::MAX_STEPS)]
    pub max_steps: u64,
    /// Run the cases on threads of this process instead of in worker processes (one `hev
    /// sweep-case --serve` per job, where a run whose FMU crashes or exits is an error row and
    /// the sweep goes on). In process, an FMU that crashes ends the whole sweep, and the time
    /// limit is checked between communication steps: an FMU call that never returns is not
    /// stopped.
    #[arg(long)]
    pub in_process: bool,
    /// The longest a case may take, in seconds; a case that takes longer (an FMU that hangs)
    /// ends its worker (with --in-process: is stopped at its next communication step) and is an
    /// error row that says so, and the sweep goes on. Without it each case has its own: 20 s and
    /// 0.25 ms for each of its communication steps.
    #[arg(long)]
    pub case_timeout: Option<f64>,
    /// The hev binary the worker processes run (default: this one).
    #[arg(long, conflicts_with = "in_process")]
    pub worker_hev: Option<PathBuf>,
    /// Drop the rows of --out's sweep.csv whose runs are not cases of this spec (another
    /// spec's, this one's before a change, runs on other FMUs); without it such rows are a
    /// refusal, not dropped.
    #[arg(long)]
    pub drop_other_rows: bool,
}

#[derive(clap::Args, Clone)]
pub struct CaseArgs {
    /// The case as JSON ({"run_id", "case"}: one entry of `hev sweep --plan`), or - for stdin.
    #[arg(required_unless_present = "serve", conflicts_with = "serve")]
    pub case: Option<PathBuf>,
    /// Folder with the built FMUs (build-fmu's output; default: see `hev --help`).
    #[arg(long, default_value_os_t = default_fmu_dir(), hide_default_value = true)]
    pub fmu_dir: PathBuf,
    /// Also write the run's results.csv and summary.txt to this folder.
    #[arg(long, conflicts_with = "serve", value_parser = crate::outdir::absolute)]
    pub results: Option<PathBuf>,
    /// Run case after case: one case (JSON, as above) per line on stdin, one line of JSON per
    /// case on stdout (the row; the reason the case was refused; or, for a case the machine
    /// could not run, a full disk or too few descriptors, {"run_id", "machine": error, "errno":
    /// its OS error number}: not a row, the sender stops), until stdin ends; the FMUs
    /// are opened once for all of them (a Dask worker's long-lived process). A case with
    /// `"results": true` has its run's files in its reply line (`"files"`: name to contents).
    #[arg(long)]
    pub serve: bool,
    /// With --serve: a case with `"results": true` keeps its run's files in
    /// DIR/runs/<run_id>/, as `hev sweep` does, instead of sending them in its reply (the
    /// worker processes of `hev sweep`, which share the machine's folders).
    #[arg(long, requires = "serve", value_parser = crate::outdir::absolute)]
    pub results_root: Option<PathBuf>,
    /// With --serve: the read end of a pipe whose write end only the process that sends the
    /// cases holds (a Dask worker); this process ends as soon as that end closes, that process
    /// having died, even where a wrapper script (`--worker-hev`) stands between the two and
    /// is still alive, which the check of this process's own parent misses.
    #[arg(long, requires = "serve", value_name = "FD")]
    pub parent_fd: Option<i32>,
    /// Run nothing: reply with the error row of the case (one entry of the plan, with its
    /// `time_limit_s` and `time_limit_why`) that took longer than its limit, the row `hev
    /// sweep` writes for it (what a Dask worker sends for a case whose `--serve` it ended).
    #[arg(long, conflicts_with_all = ["serve", "results"])]
    pub timed_out: bool,
    /// Run nothing: reply with the error row of the case whose worker process (`--serve`) ended
    /// mid-case with this status (as Python's `Popen.returncode`: the exit status, or minus
    /// the signal that killed it), the row `hev sweep` writes for it; the case's JSON may carry
    /// `"worker_log"`, what that process wrote on its stderr (its last line is quoted).
    #[arg(long, allow_negative_numbers = true, value_name = "STATUS", conflicts_with_all = ["serve", "results", "timed_out"])]
    pub ended: Option<i32>,
    /// Run nothing: reply with the error row of the case on which Dask gave up after this many
    /// worker processes died running it (`KilledWorker`); the case's JSON may carry
    /// `"last_worker"`, the address of the last.
    #[arg(long, value_name = "N", conflicts_with_all = ["serve", "results", "timed_out", "ended"])]
    pub workers_died: Option<u32>,
}


/// One entry of the plan; as a case of `hev sweep-case`, `results` asks for the run's files.
#[derive(Serialize, Deserialize)]
pub struct PlanEntry {
    pub run_id: String,
    pub case: RunCase,
    /// `hev sweep-case`: run the case with a results folder (a fresh temporary one, removed
    /// after) and give the files it kept (results.csv, summary.txt) in the reply's `"files"`,
    /// name to contents, so that they travel to a client on another machine. Absent (false) in
    /// the plan's cases: the plan's `results` says it for the whole sweep.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub results: bool,
}

/// The files a run with a results folder may keep, in the order a reply lists them.
pub const RUN_FILES: [&str; 2] = ["results.csv", "summary.txt"];

#[derive(Serialize, Deserialize)]
pub struct PlanJson {
    pub columns: Vec<String>,
    pub cases: Vec<PlanEntry>,
    /// run_ids not yet in --out's sweep.csv (each once), in order.
    pub pending: Vec<String>,
    /// Whether each run keeps its results.csv (the spec's `results`).
    pub results: bool,
    /// The FMUs the plan was made with (what the workers need).
    pub fmu_dir: PathBuf,
}

/// [`PlanJson`] as `--plan` writes it: streamed to stdout, each case resolved again as it is
/// written (a plan of a million cases is some 500 MB of JSON).
#[derive(Serialize)]
struct PlanOut<'a, 'b> {
    columns: Vec<String>,
    cases: PlanCases<'a, 'b>,
    pending: Vec<&'a str>,
    results: bool,
    fmu_dir: PathBuf,
}

/// The plan's cases, resolved one by one as they are written.
struct PlanCases<'a, 'b> {
    resolver: std::cell::RefCell<&'b mut Resolver<'a>>,
    n: usize,
    case_timeout: Option<std::time::Duration>,
}

impl Serialize for PlanCases<'_, '_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error as _, SerializeSeq as _};
        let mut seq = s.serialize_seq(Some(self.n))?;
        let mut r = self.resolver.try_borrow_mut().map_err(S::Error::custom)?;
        for i in 0..self.n {
            let p = r.planned(i).map_err(S::Error::custom)?;
            seq.serialize_element(&EntryOut::of(&p, self.case_timeout))?;
        }
        seq.end()
    }
}

/// The first line of `--plan-lines`: [`PlanJson`] with counts for its cases and pending runs.
#[derive(Serialize)]
struct PlanHead {
    columns: Vec<String>,
    cases: usize,
    pending: usize,
    results: bool,
    fmu_dir: PathBuf,
}

/// `--plan-lines`: [`PlanHead`], then the entry of each of `pending` (a case's index), one a
/// line, each resolved as it is written.
fn write_plan_lines(head: &PlanHead, resolver: &mut Resolver, pending: &[usize], case_timeout: Option<std::time::Duration>) -> Result<(), String> {
    let mut w = std::io::BufWriter::new(std::io::stdout().lock());
    if !written(json_line(&mut w, head))? {
        return Ok(());
    }
    for &i in pending {
        let p = resolver.planned(i)?;
        if !written(json_line(&mut w, &EntryOut::of(&p, case_timeout)))? {
            return Ok(());
        }
    }
    written(std::io::Write::flush(&mut w)).map(drop)
}

/// `v` as JSON and a line end.
fn json_line(w: &mut impl std::io::Write, v: &impl Serialize) -> std::io::Result<()> {
    serde_json::to_writer(&mut *w, v)?;
    writeln!(w)
}

/// Whether a write to stdout went through: false where its reader has gone (the client had
/// what it needed, `| head`), which ends the output quietly, as Unix tools do.
fn written(r: std::io::Result<()>) -> Result<bool, String> {
    match r {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(format!("stdout: {e}")),
    }
}

#[derive(Serialize)]
struct EntryOut<'a> {
    run_id: &'a str,
    case: &'a RunCase,
    /// The longest the case may take \[s\] (as `hev sweep`'s workers limit it), for a Dask
    /// worker to end a run that hangs.
    time_limit_s: f64,
    /// Where that limit comes from, for the error row of a case past it.
    time_limit_why: String,
}

impl<'a> EntryOut<'a> {
    fn of(p: &'a Planned, case_timeout: Option<std::time::Duration>) -> Self {
        let limit = super::workers::CaseLimit::of(p, case_timeout);
        EntryOut { run_id: &p.run_id, case: &p.case, time_limit_s: limit.time.as_secs_f64(), time_limit_why: limit.why().to_owned() }
    }
}

/// What `hev sweep-case --timed-out`, `--ended` and `--workers-died` read of a case besides its
/// entry: its plan's limit, what its worker process wrote, the last Dask worker that ran it.
#[derive(Deserialize)]
struct LostCase {
    time_limit_s: Option<f64>,
    time_limit_why: Option<String>,
    #[serde(default)]
    worker_log: String,
    /// What the worker wrote on its stderr since the case was sent, if all of it was kept.
    #[serde(default)]
    worker_log_of_case: Option<String>,
    /// The cases the worker's process had replied to before this one.
    #[serde(default)]
    worker_cases_before: usize,
    /// Whether it ended before reading the case (its line still unread in the process's input).
    #[serde(default)]
    worker_read_nothing: bool,
    #[serde(default)]
    last_worker: Option<String>,
}

/// How a Dask worker lost a case it sent no row for: the row's error, written here once (or,
/// for a worker whose loader could not start it, the machine's failure: no row).
fn lost_error(a: &CaseArgs, entry: &PlanEntry, text: &str) -> Result<Option<Result<String, super::machine::MachineError>>, String> {
    if !a.timed_out && a.ended.is_none() && a.workers_died.is_none() {
        return Ok(None);
    }
    let l: LostCase = serde_json::from_str(text).map_err(|e| format!("the case: {e}"))?;
    if a.timed_out {
        let (Some(time), Some(why)) = (l.time_limit_s, l.time_limit_why) else { return Err("the case has no time_limit_s and time_limit_why (an entry of hev sweep --plan)".into()) };
        return Ok(Some(Ok(super::workers::CaseLimit::planned(time, why)?.timed_out())));
    }
    if let Some(code) = a.ended {
        let end = super::workers::WorkerEnd {
            code,
            run_id: &entry.run_id,
            log: &l.worker_log,
            log_of_case: l.worker_log_of_case.as_deref(),
            cases_before: l.worker_cases_before,
            read_nothing: l.worker_read_nothing,
        };
        return Ok(Some(super::workers::ended_error(&end)));
    }
    let n = a.workers_died.unwrap_or_default();
    let last = l.last_worker.map(|w| format!(", the last {w}")).unwrap_or_default();
    // (the files of a run are sent with its row by the worker that ran it: one that died sent none)
    let files = if entry.results { format!("; the rows it had written (runs/{}/results.csv.partial) were lost with those workers", entry.run_id) } else { String::new() };
    Ok(Some(Ok(format!(
        "Dask gave up on the run: each of the {n} worker processes that ran it died during it (KilledWorker{last}), as one whose FMU kills its process or takes more memory than a worker may have does{files}"
    ))))
}

fn bar(total: usize) -> ProgressBar {
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("sweep [{bar:40}] {pos}/{len} runs, {elapsed_precise} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Writes `text` and a line end to stdout; a reader that has gone (`hev sweep --plan | head`)
/// ends the output quietly, as Unix tools do.
fn print_line(text: &str) -> Result<(), String> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
        _ => Ok(()),
    }
}

pub fn sweep(a: &SweepArgs) -> Result<(), String> {
    let mut spec = spec::read(&a.spec, a.max_cases)?;
    spec.fixed.max_steps = a.max_steps;
    let fmu_dir = a.fmus.dir()?;
    let mut resolver = Resolver::new(&spec, &fmu_dir);
    let plan = plan(&mut resolver)?;
    for w in &plan.warnings {
        eprintln!("{w}");
    }
    let csv_path = a.out.join("sweep.csv");
    let plan_only = a.plan || a.plan_lines;
    let workers = match (&a.worker_hev, a.in_process || plan_only || a.no_run) {
        (_, true) => None,
        (Some(w), false) => Some(w.clone()),
        (None, false) => Some(std::env::current_exe().map_err(|e| format!("the hev binary for the worker processes: {e} (--in-process runs without them)"))?),
    };
    // a worker binary that cannot serve would make every case an error row, for good
    if let Some(w) = &workers {
        super::workers::check_worker(w).map_err(|e| format!("--worker-hev {}: {e}", w.display()))?;
    }
    // the plan only reads; a run and --no-run write, under simulate's lock of --out
    let _lock = if plan_only { None } else { Some(crate::outdir::lock(&a.out)?) };
    let resume = resume::read(&csv_path, &spec.keys, &plan, &a.spec, a.drop_other_rows)?;
    for n in &resume.notes {
        eprintln!("hev: {n}");
    }
    let case_timeout = match a.case_timeout {
        Some(t) => Some(std::time::Duration::try_from_secs_f64(crate::check::positive("--case-timeout", t)?).map_err(|e| format!("--case-timeout {t:e}: {e}"))?),
        None => None,
    };
    if a.plan_lines {
        let mut seen = std::collections::HashSet::new();
        let pending: Vec<usize> = (0..plan.len()).filter(|&i| !resume.rows.contains_key(plan.run_id(i)) && seen.insert(plan.run_id(i))).collect();
        drop(seen);
        let head = PlanHead {
            columns: run::header(&spec.keys),
            cases: plan.len(),
            pending: pending.len(),
            results: spec.fixed.results,
            fmu_dir: fmu_dir.canonicalize().unwrap_or_else(|_| fmu_dir.clone()),
        };
        return write_plan_lines(&head, &mut resolver, &pending, case_timeout);
    }
    if a.plan {
        let mut seen = std::collections::HashSet::new();
        let pending = (0..plan.len()).map(|i| plan.run_id(i)).filter(|id| !resume.rows.contains_key(*id) && seen.insert(*id)).collect();
        drop(seen);
        let out = PlanOut {
            columns: run::header(&spec.keys),
            cases: PlanCases { resolver: std::cell::RefCell::new(&mut resolver), n: plan.len(), case_timeout },
            pending,
            results: spec.fixed.results,
            fmu_dir: fmu_dir.canonicalize().unwrap_or_else(|_| fmu_dir.clone()),
        };
        use std::io::Write as _;
        let mut w = std::io::BufWriter::new(std::io::stdout().lock());
        // a reader that has gone (`--plan | head`) ends the output quietly, as Unix tools do
        return match serde_json::to_writer(&mut w, &out).map_err(std::io::Error::from).and_then(|()| writeln!(w)).and_then(|()| w.flush()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
            _ => Ok(()),
        };
    }
    let report = if a.no_run {
        let mut rows = resume.rows;
        run::write_rows(&csv_path, &spec.keys, &plan, &mut rows)?;
        None
    } else {
        let distinct: std::collections::HashSet<&str> = (0..plan.len()).map(|i| plan.run_id(i)).collect();
        eprintln!("{}: {} cases ({} distinct runs), checked", a.spec.display(), plan.len(), distinct.len());
        drop(distinct);
        let b = bar(0);
        let opts = run::ExecOptions { fmu_dir: fmu_dir.clone(), out: a.out.clone(), jobs: a.jobs, keep_results: spec.fixed.results, workers, case_timeout };
        let r = run::execute(&plan, &spec.keys, &std::sync::Mutex::new(resolver), &opts, resume.rows, &mut |done, total| {
            b.set_length(total as u64);
            b.set_position(done as u64);
        });
        b.finish_and_clear();
        Some(r?)
    };
    if !a.no_plots {
        let rows = resume::read(&csv_path, &spec.keys, &plan, &a.spec, false)?.rows;
        let ordered: Vec<super::stored::Stored> = (0..plan.len()).filter_map(|i| rows.get(plan.run_id(i)).cloned()).collect();
        run_plots(&a.out, &spec, &ordered)?;
    }
    // (an FMU run in this process, --in-process, may have closed stdout)
    if let Some(w) = crate::outdir::stdout_back() {
        eprintln!("hev: warning: {w}");
    }
    match report {
        Some(r) => print_line(&format!(
            "{} runs ({} run now): {} ok, {} failed, {} missed the trace; {}",
            r.total,
            r.ran,
            r.ok,
            r.failed,
            r.missed_trace,
            csv_path.display()
        )),
        None => print_line(&csv_path.display().to_string()),
    }
}

fn run_plots(out: &Path, spec: &spec::Spec, rows: &[super::stored::Stored]) -> Result<(), String> {
    super::plot::all(out, &spec.axes, rows, &spec.fixed.pareto).map(drop)
}

/// The row of one case, as JSON on stdout: {"run_id", "cells": {column: text}} (and "files"
/// for a case with `"results": true`, see [`reply`]); with `--serve` one such line per case
/// read, or {"run_id", "refused": why} for a case this worker cannot run.
pub fn case(a: &CaseArgs) -> Result<(), String> {
    if a.results.is_none() && stdout_goes_nowhere() {
        return Err("stdout is closed (or /dev/null): the replies, each run's row, would be lost; give hev sweep-case a stdout that is read".into());
    }
    use std::io::Write as _;
    // (descriptor 1 is still stdout if its copy could not be made)
    let mut out = std::io::LineWriter::new(replies_stream().map_err(|e| not_started(a.serve, e, &mut std::io::stdout().lock()))?);
    let mut worker = run::Worker::new(&a.fmu_dir);
    if a.serve {
        end_with_parent(a.parent_fd).map_err(|e| not_started(true, e, &mut out))?;
        let requests = requests_stream().map_err(|e| not_started(true, e, &mut out))?;
        serve(&mut worker, std::io::BufReader::new(requests), &mut out, a.results_root.as_deref())?;
        return out.flush().map_err(|e| format!("stdout: {e}"));
    }
    let text = match a.case.as_deref() {
        Some(p) if p.as_os_str() != "-" => {
            use std::os::unix::fs::FileTypeExt as _;
            // a regular file or a pipe (`<(…)`), read as stdin is: a device (/dev/zero) or a
            // folder is refused before it is opened
            let meta = std::fs::metadata(p).map_err(|e| format!("{}: {e}", p.display()))?;
            if !(meta.is_file() || meta.file_type().is_fifo()) {
                return Err(format!("{}: not a case: {} (give a file of one entry of `hev sweep --plan`, or - for stdin)", p.display(), hev_physics::csvfile::kind_of(meta.file_type())));
            }
            let file = std::fs::File::open(p).map_err(|e| format!("{}: {e}", p.display()))?;
            read_case(file, &p.display().to_string())?
        }
        _ => read_case(std::io::stdin(), "stdin")?,
    };
    let entry: PlanEntry = serde_json::from_str(&text).map_err(|e| format!("the case: {e}"))?;
    let reply = match lost_error(a, &entry, &text)? {
        Some(Ok(error)) => lost(&entry, &error),
        Some(Err(m)) => machine_reply(serde_json::json!(entry.run_id), &m),
        None => reply(&mut worker, &entry, a.results.as_deref()).map_err(|why| match why {
            run::NoRow::Refused(e) => e,
            run::NoRow::Machine(m) => m.message,
        })?,
    };
    writeln!(out, "{reply}").and_then(|()| out.flush()).map_err(|e| format!("stdout: {e}"))
}

/// The error `e` of a worker (`serve`) that could not start serving: one of the machine's (too
/// few descriptors for its replies' stream or its requests', no memory for a thread) is also
/// said as the reply to the case it was sent, `{"run_id": null, "machine": e}` on `out`, the
/// replies' stream (best effort), so that the sender stops the sweep rather than make that
/// case an error row.
fn not_started(serve: bool, e: crate::outdir::OsFailure, out: &mut dyn std::io::Write) -> String {
    if serve && let Some(m) = super::machine::MachineError::of(&e) {
        let _ = writeln!(out, "{}", machine_reply(serde_json::Value::Null, &m)).and_then(|()| out.flush());
    }
    e.message
}

/// The reply to a case the machine's failure `m` kept from running: `{"run_id", "machine":
/// its message, "errno": its OS error}`.
fn machine_reply(run_id: serde_json::Value, m: &super::machine::MachineError) -> serde_json::Value {
    serde_json::json!({"run_id": run_id, MACHINE_REPLY: m.message, MACHINE_ERRNO: m.errno})
}

/// The case `from` (`what`: stdin or its file) holds: UTF-8 text of at most [`MAX_CASE_BYTES`].
fn read_case(from: impl std::io::Read, what: &str) -> Result<String, String> {
    let mut bytes = Vec::new();
    from.take(MAX_CASE_BYTES as u64 + 1).read_to_end(&mut bytes).map_err(|e| format!("{what}: {e}"))?;
    if bytes.len() > MAX_CASE_BYTES {
        return Err(format!("the case on {what} is longer than {MAX_CASE_BYTES} bytes: not a case of `hev sweep --plan`"));
    }
    String::from_utf8(bytes).map_err(|_| format!("the case on {what} is not UTF-8 text"))
}

/// Ends this process (a worker serving cases) once the process that started it has died (a
/// Dask worker or a sweep killed: nothing else would end a case whose FMU hangs), checked each
/// second by a thread; with `parent_fd` (`--parent-fd`) also once that pipe's write end has
/// closed, which the sender's death does however many processes stand between the two. (Not
/// PR_SET_PDEATHSIG: it fires when the parent's *thread* that started the worker ends, which a
/// Dask worker's thread pool may do while another thread's case runs.)
fn end_with_parent(parent_fd: Option<i32>) -> Result<(), crate::outdir::OsFailure> {
    if let Some(fd) = parent_fd {
        // SAFETY: fstat(2) on a descriptor number into a zeroed struct this function owns.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        if fd < 0 || unsafe { libc::fstat(fd, &mut st) } != 0 || st.st_mode & libc::S_IFMT != libc::S_IFIFO {
            return Err(format!("--parent-fd {fd}: not an open pipe of this process (the read end of one whose write end the process sending the cases holds)").into());
        }
    }
    // SAFETY: getppid(2) cannot fail and touches no memory.
    let parent = unsafe { libc::getppid() };
    std::thread::Builder::new()
        .name("parent-watch".into())
        .spawn(move || {
            loop {
                let ended = match parent_fd {
                    Some(fd) => pipe_closed(fd, 1000),
                    None => {
                        std::thread::sleep(std::time::Duration::from_secs(1));
                        false
                    }
                };
                // SAFETY: as above; _exit(2) ends the process without running anything of it
                // (the case in flight has no row to give: its client is gone).
                unsafe {
                    if ended || libc::getppid() != parent {
                        libc::_exit(1);
                    }
                }
            }
        })
        .map(drop)
        .map_err(|e| crate::outdir::OsFailure::io(format!("a thread watching the worker's parent: {e}"), &e))
}

/// Whether the write end of the pipe `fd` reads from has closed, waiting at most `ms` for it
/// (bytes written into it, which its holder does not, are read and dropped).
fn pipe_closed(fd: i32, ms: i32) -> bool {
    let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    // SAFETY: poll on one pollfd this function owns.
    let r = unsafe { libc::poll(&mut p, 1, ms) };
    if r <= 0 {
        // (EINTR: looked at again at the next turn)
        return false;
    }
    if p.revents & (libc::POLLHUP | libc::POLLERR | libc::POLLNVAL) != 0 {
        return true;
    }
    let mut buf = [0u8; 64];
    // SAFETY: read(2) into a buffer this function owns, at most its length.
    unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) == 0 }
}

fn row_json(run_id: &str, row: &Row) -> serde_json::Value {
    let cells: std::collections::BTreeMap<&String, &String> = row.iter().collect();
    serde_json::json!({"run_id": run_id, "cells": cells})
}

/// The reply to a case a Dask worker lost ([`lost_error`]): the error row `hev sweep` writes
/// for it (for a case past its limit, but for the tail `hev sweep` adds on how its worker
/// ended), with no files.
fn lost(entry: &PlanEntry, error: &str) -> serde_json::Value {
    let row = run::with_case(run::error_row(error), &entry.run_id, &entry.case);
    let mut v = row_json(&entry.run_id, &row);
    if entry.results {
        v["files"] = serde_json::json!({});
    }
    v
}

/// The reply to one case: its row; with `results_dir` the run's files are kept there; else,
/// for a case that asks for them (`"results": true`), the run has a fresh temporary folder
/// and the reply carries the files it kept, `"files": {name: contents}` (none for a run that
/// failed before its first row; a run that failed later keeps its results.csv up to there, as
/// `hev sweep` keeps it), and the folder is removed. An error is a case this worker refuses.
pub fn reply(worker: &mut run::Worker, entry: &PlanEntry, results_dir: Option<&Path>) -> Result<serde_json::Value, run::NoRow> {
    if results_dir.is_some() || !entry.results {
        return Ok(row_json(&entry.run_id, &worker.run(&entry.run_id, &entry.case, results_dir)?));
    }
    let own = |what: String, e: std::io::Error| run::NoRow::of(crate::outdir::OsFailure::io(format!("{what}: {e}"), &e));
    let tmp = tempfile::Builder::new().prefix("hev-sweep-case-").tempdir().map_err(|e| own("a temporary folder for the run's files".into(), e))?;
    let mut row = worker.run(&entry.run_id, &entry.case, Some(tmp.path()))?;
    // an error that names the temporary folder names the client's folder of the run instead
    if let Some(e) = row.get_mut("error") {
        *e = e.replace(&tmp.path().display().to_string(), &format!("runs/{}", entry.run_id));
    }
    let mut files = serde_json::Map::new();
    for name in RUN_FILES {
        let path = tmp.path().join(name);
        if path.is_file() {
            let text = std::fs::read_to_string(&path).map_err(|e| own(format!("the run's {name}"), e))?;
            files.insert(name.to_owned(), serde_json::Value::String(text));
        }
    }
    tmp.close().map_err(|e| own("removing the run's temporary folder".into(), e))?;
    let mut v = row_json(&entry.run_id, &row);
    v["files"] = serde_json::Value::Object(files);
    Ok(v)
}

/// The key of `hev sweep-case --serve`'s reply to a case it could not run for a failure of
/// the machine (a full disk, too few descriptors, no memory: [`super::machine`]), its value the
/// error naming the file: `{"run_id", "machine": error}`. Not a row: the sender stops the
/// sweep and leaves the case missing, for a resume to run.
pub const MACHINE_REPLY: &str = "machine";

/// The key of the OS error (errno, a number) beside [`MACHINE_REPLY`]'s message: what makes the
/// failure the machine's, carried from where it happened.
pub const MACHINE_ERRNO: &str = "errno";

/// The reply to a case a served worker gives no row for.
fn no_row(run_id: &str, why: run::NoRow) -> serde_json::Value {
    match why {
        run::NoRow::Refused(e) => serde_json::json!({"run_id": run_id, "refused": e}),
        run::NoRow::Machine(m) => machine_reply(serde_json::json!(run_id), &m),
    }
}

/// The longest case `hev sweep-case` reads (a case of a plan is a few kB; a table's case with
/// many parameters some more): a longer line is refused without being held.
pub const MAX_CASE_BYTES: usize = 16 << 20;

/// The next line of `input` (without its line end), or None at its end; a line longer than
/// `max` bytes is read to its end without being kept and given as Err (why), as is one that
/// is not UTF-8.
fn next_line(input: &mut impl std::io::BufRead, max: usize) -> std::io::Result<Option<Result<String, String>>> {
    let (mut line, mut len, mut any) = (Vec::new(), 0usize, false);
    loop {
        let chunk = input.fill_buf()?;
        if chunk.is_empty() {
            break;
        }
        any = true;
        let (take, end) = chunk.iter().position(|b| *b == b'\n').map_or((chunk.len(), false), |i| (i, true));
        if len + take <= max {
            line.extend_from_slice(&chunk[..take]);
        }
        len += take;
        input.consume(take + usize::from(end));
        if end {
            break;
        }
    }
    if !any {
        return Ok(None);
    }
    if len > max {
        return Ok(Some(Err(format!("a line of {len} bytes, longer than the {max} bytes of any case: not read"))));
    }
    Ok(Some(String::from_utf8(line).map_err(|_| "the line is not UTF-8 text".to_owned())))
}

/// The folder a served case keeps its files in: `root/runs/<run_id>/` for a case that asks for
/// them when the worker has a root, the run_id a run's key (one plain folder name); None: the
/// files, if asked for, travel in the reply.
fn kept_in(root: Option<&Path>, entry: &PlanEntry) -> Result<Option<PathBuf>, String> {
    let (Some(root), true) = (root, entry.results) else { return Ok(None) };
    let id = &entry.run_id;
    if id.len() != 16 || !id.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
        return Err("the case's run_id is not a run's key (16 hexadecimal digits)".into());
    }
    Ok(Some(root.join("runs").join(id)))
}

/// The replies' own copy of stdout, with stdout itself (descriptor 1) pointed at stderr: what
/// an FMU prints (a `printf` in fmi2DoStep) goes to the worker's log, never into the replies
/// its reader parses.
fn replies_stream() -> Result<std::fs::File, crate::outdir::OsFailure> {
    use std::os::fd::AsFd as _;
    let replies = std::io::stdout().as_fd().try_clone_to_owned().map_err(|e| crate::outdir::OsFailure::io(format!("stdout: {e}"), &e))?;
    // SAFETY: dup2 of this process's own stderr onto its descriptor 1; the replies keep the
    // copy just made, and nothing holds descriptor 1 apart from Rust's stdout, which then
    // writes to stderr.
    if unsafe { libc::dup2(2, 1) } < 0 {
        let e = std::io::Error::last_os_error();
        return Err(crate::outdir::OsFailure::io(format!("stdout: {e}"), &e));
    }
    Ok(std::fs::File::from(replies))
}

/// The cases' own copy of stdin, with /dev/null put at descriptor 0: an FMU that closes its
/// standard input (or reads it) touches /dev/null, never the stream the worker's next cases come
/// on (which it read at descriptor 0: the next case found it closed, or a file hev opened there
/// since, and the worker ended).
fn requests_stream() -> Result<std::fs::File, crate::outdir::OsFailure> {
    use std::os::fd::{AsFd as _, AsRawFd as _};
    let os = |e: std::io::Error| crate::outdir::OsFailure::io(format!("stdin: {e}"), &e);
    let requests = std::io::stdin().as_fd().try_clone_to_owned().map_err(os)?;
    let null = std::fs::File::open("/dev/null").map_err(os)?;
    // SAFETY: dup2 of a descriptor this function holds onto descriptor 0, which only Rust's
    // stdin uses, and nothing reads from it now.
    if unsafe { libc::dup2(null.as_raw_fd(), 0) } < 0 {
        return Err(os(std::io::Error::last_os_error()));
    }
    Ok(std::fs::File::from(requests))
}

/// Puts /dev/null at descriptor 0 if it is closed (an FMU of the last case closed it), so
/// that no file hev opens next takes that number, which an FMU that closes it again would
/// close under hev.
fn null_stdin() -> std::io::Result<()> {
    // SAFETY: fcntl(F_GETFD) only asks whether descriptor 0 is open.
    if unsafe { libc::fcntl(0, libc::F_GETFD) } < 0 {
        // (the lowest free descriptor: 0)
        std::mem::forget(std::fs::File::open("/dev/null")?);
    }
    Ok(())
}

/// Whether stdout goes nowhere: closed when hev started (Rust then opens /dev/null in its place,
/// and a write to a closed descriptor would be taken as done anyway) or /dev/null, so that
/// every reply would be lost without a word.
fn stdout_goes_nowhere() -> bool {
    use std::os::unix::fs::MetadataExt as _;
    // fstat(1) itself, no copy of it: a process short of descriptors has stdout all the same
    // (its replies' stream then fails with EMFILE, the machine's failure)
    // SAFETY: fstat(2) on descriptor 1 into a zeroed struct this function owns.
    let mut st: libc::stat = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstat(1, &mut st) } != 0 {
        return std::io::Error::last_os_error().raw_os_error() == Some(libc::EBADF);
    }
    let Ok(null) = std::fs::metadata("/dev/null") else { return false };
    st.st_mode & libc::S_IFMT == libc::S_IFCHR && st.st_rdev == null.rdev()
}

/// `hev sweep-case --serve`: a line in, a line out (flushed), so that the reader gets each row
/// as its run ends.
/// With `results_root`, a case that asks for its files keeps them in `results_root/runs/<run_id>/`.
pub fn serve(worker: &mut run::Worker, mut input: impl std::io::BufRead, out: &mut impl std::io::Write, results_root: Option<&Path>) -> Result<(), String> {
    while let Some(line) = next_line(&mut input, MAX_CASE_BYTES).map_err(|e| format!("stdin: {e}"))? {
        // (best effort: a process out of descriptors fails its case's own work, and says so)
        let _ = null_stdin();
        let reply = match line {
            Ok(line) if line.trim().is_empty() => continue,
            Ok(line) => match serde_json::from_str::<PlanEntry>(&line) {
                Ok(entry) => kept_in(results_root, &entry)
                    .map_err(run::NoRow::Refused)
                    .and_then(|dir| reply(worker, &entry, dir.as_deref()))
                    .unwrap_or_else(|why| no_row(&entry.run_id, why)),
                Err(e) => serde_json::json!({"run_id": null, "refused": format!("the case: {e}")}),
            },
            Err(why) => serde_json::json!({"run_id": null, "refused": format!("the case: {why}")}),
        };
        writeln!(out, "{reply}").and_then(|()| out.flush()).map_err(|e| format!("stdout: {e}"))?;
    }
    Ok(())
}

/// The plan of a spec and each of its cases resolved (for tests and tools).
pub fn planned(spec_path: &Path, fmu_dir: &Path) -> Result<(spec::Spec, Plan, Vec<Planned>), String> {
    let spec = spec::read(spec_path, spec::MAX_CASES)?;
    let mut r = Resolver::new(&spec, fmu_dir);
    let plan = plan(&mut r)?;
    let all = (0..plan.len()).map(|i| r.planned(i)).collect::<Result<Vec<_>, _>>()?;
    drop(r);
    Ok((spec, plan, all))
}
