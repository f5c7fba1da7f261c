//! A sweep's runs in worker processes: each of `hev sweep`'s `--jobs` keeps one `hev sweep-case
//! --serve` (the Dask workers' process: the FMUs opened once, one case in on its stdin, its row
//! out on its stdout), so that an FMU that crashes, aborts or calls `exit()` ends only that
//! worker: its run becomes an error row that says how the worker ended, a new worker takes the
//! next case, and the sweep goes on. A worker that cannot be started, or replies that the
//! machine failed ([`super::machine`]), gives no row: the sweep stops.

use super::Planned;
use super::cli::PlanEntry;
use super::machine::MachineError;
use super::run::{Row, error_row};
use crate::outdir::OsFailure;
use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::sync::{Arc, Mutex, mpsc};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

/// One worker process while it runs.
struct Running {
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
    /// The end of what it writes on its stderr.
    err: LogTail,
    /// The cases it replied to.
    served: usize,
}

/// The most of a worker's stderr kept \[bytes\]: its last message is what a row quotes, and an
/// FMU that prints a lot (8 kB a step: 9.4 GB over a whole NEDC) must not fill the disk.
const LOG_TAIL: usize = 64 << 10;

/// A worker's stderr, drained as it comes by a thread (a full pipe would block the worker),
/// its last [`LOG_TAIL`] bytes kept, with the count of all the bytes it wrote.
struct LogTail {
    tail: Arc<Mutex<(Vec<u8>, u64)>>,
    /// Told when the pipe has ended (the worker and whatever it started are gone).
    ended: mpsc::Receiver<()>,
}

impl LogTail {
    fn start(mut from: std::process::ChildStderr) -> Result<Self, OsFailure> {
        let tail = Arc::new(Mutex::new((Vec::new(), 0)));
        let (tx, ended) = mpsc::channel();
        let kept = Arc::clone(&tail);
        std::thread::Builder::new()
            .name("worker-stderr".into())
            .spawn(move || {
                let mut buf = [0u8; 8192];
                loop {
                    match from.read(&mut buf) {
                        Ok(0) => break,
                        Ok(n) => {
                            if let Ok(mut kept) = kept.lock() {
                                let (v, total) = &mut *kept;
                                *total += n as u64;
                                v.extend_from_slice(&buf[..n]);
                                if v.len() > 2 * LOG_TAIL {
                                    let cut = v.len() - LOG_TAIL;
                                    v.drain(..cut);
                                }
                            }
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(_) => break,
                    }
                }
                let _ = tx.send(());
            })
            .map_err(|e| OsFailure::io(format!("a thread for a worker's stderr: {e}"), &e))?;
        Ok(LogTail { tail, ended })
    }

    /// The bytes kept (at most 2 [`LOG_TAIL`]).
    #[cfg(test)]
    fn held(&self) -> usize {
        self.tail.lock().map_or(0, |v| v.0.len())
    }

    /// How many bytes the worker has written so far (the mark of a case's start).
    fn written(&self) -> u64 {
        self.tail.lock().map_or(0, |v| v.1)
    }

    /// The last [`LOG_TAIL`] bytes, as text (an FMU's bytes need not be UTF-8), once the pipe
    /// has ended or after a second (a process the worker started may hold it open), and those
    /// of them written after `mark` ([`LogTail::written`]; None if some were not kept).
    fn text(&self, mark: u64) -> (String, Option<String>) {
        let _ = self.ended.recv_timeout(Duration::from_secs(1));
        let Ok(kept) = self.tail.lock() else { return (String::new(), None) };
        let (v, total) = &*kept;
        let last = &v[v.len().saturating_sub(LOG_TAIL)..];
        let since = usize::try_from(total.saturating_sub(mark)).ok().filter(|n| *n <= last.len()).map(|n| String::from_utf8_lossy(&last[last.len() - n..]).into_owned());
        (String::from_utf8_lossy(last).into_owned(), since)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        // the worker ends at the end of its input; one that does not is ended
        drop(self.stdin.take());
        if !matches!(self.child.try_wait(), Ok(Some(_))) {
            std::thread::sleep(std::time::Duration::from_millis(50));
            if !matches!(self.child.try_wait(), Ok(Some(_))) {
                let _ = self.child.kill();
            }
        }
        let _ = self.child.wait();
    }
}

/// A worker of one of the sweep's jobs, started at its first case and again after one ended.
pub struct WorkerProcess {
    exe: PathBuf,
    fmu_dir: PathBuf,
    /// The sweep's --out, where a run that keeps its files writes them (runs/<run_id>/).
    out: PathBuf,
    running: Option<Running>,
}

/// The longest a case may take before its worker is ended, and where that limit comes from
/// (for its error row).
pub struct CaseLimit {
    pub time: Duration,
    why: String,
}

/// A case's limit when `--case-timeout` sets none: this much for the run's start (a worker's
/// first case opens the FMUs; a run of 20 s takes some 0.1 s in all)...
const DEFAULT_START: Duration = Duration::from_secs(20);
/// ... and this much a communication step, a speed of 4000 steps a second: the parallel car
/// ran 100 s of NEDC at 1 ms (100 000 steps) in 0.45 s (ECMS) and 0.58 s (MPC) of CPU, 1.4 and
/// 1.8 s on a machine at load 9, some 50 to 70 times faster.
const DEFAULT_PER_STEP: Duration = Duration::from_micros(250);

impl CaseLimit {
    /// `--case-timeout`'s limit, the same for every case.
    pub fn given(time: Duration) -> Self {
        CaseLimit { time, why: "a case (--case-timeout)".into() }
    }

    /// Case `p`'s limit: `--case-timeout`'s if given, else its default.
    pub fn of(p: &Planned, case_timeout: Option<Duration>) -> Self {
        case_timeout.map_or_else(|| CaseLimit::of_steps(p.steps), CaseLimit::given)
    }

    /// The limit a plan gives a case (its `time_limit_s` and `time_limit_why`), for the error
    /// row of a case that went past it on a Dask worker.
    pub fn planned(time_s: f64, why: String) -> Result<Self, String> {
        let time = Duration::try_from_secs_f64(crate::check::positive("time_limit_s", time_s)?).map_err(|e| format!("time_limit_s {time_s}: {e}"))?;
        Ok(CaseLimit { time, why })
    }

    /// Where the limit comes from, as its error row says it.
    pub fn why(&self) -> &str {
        &self.why
    }

    /// The error of a run that took longer than this limit and had its worker ended.
    pub fn timed_out(&self) -> String {
        format!("the run took longer than the limit of {} s {}, and its worker was ended", self.time.as_secs_f64(), self.why)
    }

    /// The error of an in-process run stopped at `t` \[s\] (simulated) because it took longer
    /// than this limit.
    pub fn stopped_in_process(&self, t: f64) -> String {
        format!(
            "the run took longer than the limit of {} s {} and was stopped at t = {} s (in process: the limit is checked between communication steps; an FMU call that never returns cannot be stopped there: run without --in-process)",
            self.time.as_secs_f64(),
            self.why,
            crate::outdir::secs(t)
        )
    }

    /// The default limit of a run of `steps` communication steps.
    pub fn of_steps(steps: u64) -> Self {
        let time = DEFAULT_START.saturating_add(DEFAULT_PER_STEP.saturating_mul(u32::try_from(steps).unwrap_or(u32::MAX)));
        let why = format!(
            "for its {steps} steps: by default {} s and {} ms a step; --case-timeout S sets one for every case",
            DEFAULT_START.as_secs_f64(),
            DEFAULT_PER_STEP.as_secs_f64() * 1e3
        );
        CaseLimit { time, why }
    }
}

/// Checks that `exe` is a `hev` that serves cases (`hev sweep-case --serve`), as the sweep's
/// workers run it, before any case is given to it: one that cannot be started, or is another
/// program or version, would make each case an error row that a resume does not run again.
pub fn check_worker(exe: &Path) -> Result<(), String> {
    let mut child = Command::new(exe)
        .args(["sweep-case", "--help"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot be run: {e}"))?;
    // (its help, some 5 kB, fits the pipe: the process ends without a reader)
    let started = std::time::Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if started.elapsed() < Duration::from_secs(10) => std::thread::sleep(Duration::from_millis(10)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return Err("`sweep-case --help` did not end within 10 s".into());
            }
        }
    };
    let mut text = String::new();
    if let Some(out) = child.stdout.take() {
        let _ = out.take(1 << 20).read_to_string(&mut text);
    }
    if !status.success() || !text.contains("--serve") || !text.contains("--results-root") {
        return Err(format!("`sweep-case --help` {}: not a hev whose workers serve this sweep (build it, or give this hev's path)", if status.success() { "names no --serve --results-root".to_owned() } else { describe(status) }));
    }
    Ok(())
}

impl WorkerProcess {
    /// `exe`: the `hev` binary the workers run.
    pub fn new(exe: &Path, fmu_dir: &Path, out: &Path) -> Self {
        WorkerProcess { exe: exe.to_path_buf(), fmu_dir: fmu_dir.to_path_buf(), out: out.to_path_buf(), running: None }
    }

    fn start(&self) -> Result<Running, OsFailure> {
        use std::os::unix::process::CommandExt as _;
        let mut cmd = Command::new(&self.exe);
        cmd.arg("sweep-case").arg("--serve").arg("--fmu-dir").arg(&self.fmu_dir).arg("--results-root").arg(&self.out);
        let parent = std::process::id();
        // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid, _exit):
        // a worker is killed when the sweep's thread that started it dies (the sweep killed:
        // nothing would end a case that hangs), or at once if it already has.
        unsafe {
            cmd.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                if u32::try_from(libc::getppid()).ok() != Some(parent) {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| OsFailure::io(format!("starting a worker process, {} sweep-case --serve: {e}", self.exe.display()), &e))?;
        let (Some(stdin), Some(stdout), Some(stderr)) = (child.stdin.take(), child.stdout.take(), child.stderr.take()) else {
            let _ = child.kill();
            return Err("a worker without its pipes".into());
        };
        let err = match LogTail::start(stderr) {
            Ok(e) => e,
            Err(e) => {
                let _ = child.kill();
                return Err(e);
            }
        };
        Ok(Running { child, stdin: Some(stdin), stdout: BufReader::new(stdout), err, served: 0 })
    }

    /// The row of planned case `p`, run in this worker (with `keep_results`, the run's files
    /// are in out/runs/<run_id>/): a worker that ends mid-case, takes longer than `limit` (it
    /// is then ended) or refuses the case gives an error row that says so; one that cannot be
    /// started, or replies that the machine failed (a full disk, too few descriptors), gives
    /// no row ([`MachineError`]): that is not the case's result.
    pub fn run(&mut self, p: &Planned, keep_results: bool, limit: &CaseLimit) -> Result<Row, MachineError> {
        if self.running.is_none() {
            // (the case never reached a worker: whatever stopped the start is the machine's)
            self.running = Some(self.start().map_err(|f| MachineError { message: f.message, errno: f.errno })?);
        }
        let Some(w) = self.running.as_mut() else { return Ok(error_row("no worker")) };
        let entry = PlanEntry { run_id: p.run_id.clone(), case: p.case.clone(), results: keep_results };
        let line = match serde_json::to_string(&entry) {
            Ok(l) => l,
            Err(e) => return Ok(error_row(&format!("the case as JSON: {e}"))),
        };
        let mark = w.err.written();
        let sent = w.stdin.as_mut().map_or(Ok(()), |s| writeln!(s, "{line}").and_then(|()| s.flush()));
        let case = Sent { run_id: &p.run_id, mark, bytes: sent.is_ok().then_some(line.len() + 1) };
        if sent.is_ok() && !reply_within(&w.stdout, limit.time) {
            let _ = w.child.kill();
            let row = self.ended(&case).unwrap_or_else(|m| error_row(&m.message));
            return Ok(error_row(&format!("{}; {}", limit.timed_out(), row.get("error").map_or("", String::as_str))));
        }
        let mut reply = String::new();
        let got = sent.and_then(|()| w.stdout.read_line(&mut reply));
        if !matches!(got, Ok(n) if n > 0) {
            return self.ended(&case);
        }
        w.served += 1;
        row_of(&reply)
    }

    /// The error row of a run whose worker ended without its reply ([`ended_error`]); the
    /// worker is replaced at the next case.
    fn ended(&mut self, case: &Sent) -> Result<Row, MachineError> {
        let Some(mut w) = self.running.take() else { return Ok(error_row("no worker")) };
        // the case's line still whole in the worker's input: it ended before reading it
        let read_nothing = case.bytes.is_none_or(|n| w.stdin.as_ref().and_then(unread).is_some_and(|left| left == n));
        drop(w.stdin.take());
        let code = match w.child.wait() {
            Ok(status) => returncode(status),
            Err(e) => return Ok(error_row(&format!("the worker process of run {} ended, and could not be waited for: {e}", case.run_id))),
        };
        let (log, log_of_case) = w.err.text(case.mark);
        let end = WorkerEnd { code, run_id: case.run_id, log: &log, log_of_case: log_of_case.as_deref(), cases_before: w.served, read_nothing };
        ended_error(&end).map(|e| error_row(&e))
    }
}

/// A case sent to a worker: its run, the mark of the worker's log at its start, the bytes of
/// its line written (None: the write failed, the worker gone).
struct Sent<'a> {
    run_id: &'a str,
    mark: u64,
    bytes: Option<usize>,
}

/// The bytes written into the pipe `to` and not read yet (`FIONREAD`, which Linux answers on
/// either end of a pipe).
fn unread(to: &ChildStdin) -> Option<usize> {
    use std::os::fd::AsRawFd as _;
    let mut n: libc::c_int = 0;
    // SAFETY: FIONREAD writes one int into `n`, on a descriptor the ChildStdin holds open.
    let r = unsafe { libc::ioctl(to.as_raw_fd(), libc::FIONREAD, &mut n) };
    if r == 0 { usize::try_from(n).ok() } else { None }
}

/// A process's end as Python's `Popen.returncode` has it: the exit status, or minus the signal.
fn returncode(status: std::process::ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt as _;
    status.code().or_else(|| status.signal().map(|s| -s)).unwrap_or(-1)
}

/// How a worker process ended mid-case, as the process that sent the case knows it (`hev
/// sweep`'s [`WorkerProcess`], or a Dask worker through `hev sweep-case --ended`).
pub struct WorkerEnd<'a> {
    /// Its end as `Popen.returncode`: the exit status, or minus the signal.
    pub code: i32,
    pub run_id: &'a str,
    /// The end of what it wrote on its stderr.
    pub log: &'a str,
    /// What it wrote on its stderr since the case was sent (None: not known).
    pub log_of_case: Option<&'a str>,
    /// The cases it had replied to before this one.
    pub cases_before: usize,
    /// Whether it ended before reading the case (the case's line still unread in its input).
    pub read_nothing: bool,
}

/// The error of a run whose worker process ended mid-case, with the last line of what the
/// worker wrote on its stderr: the same text for `hev sweep`'s workers and a Dask worker's
/// (`hev sweep-case --ended`).
/// - A fresh worker that ended before it read its first case ran nothing of the case and no
///   FMU code (it loads FMUs for a case it has read): if its dynamic loader says it could not
///   start it for one of the machine's OS errors ("error while loading shared libraries: …:
///   Error 24", as at `ulimit -n 3`), that is the machine's failure; else an error row saying
///   the case did not run. The same words from a worker that had read the case are an FMU's.
/// - A crash (SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL) that hev's crash handler did not tell
///   happened outside any FMU call of the case (the handler tells every crash inside one,
///   naming the FMU and the call): a thread an FMU left running, on a worker that had run
///   earlier cases most likely one of theirs.
pub fn ended_error(end: &WorkerEnd) -> Result<String, MachineError> {
    let how = describe_returncode(end.code);
    let case_log = end.log_of_case.unwrap_or(end.log);
    // (hev's own message may end a line an FMU left unfinished, its printf cut by the crash:
    // it is quoted from where it begins)
    let last_line = case_log.lines().rev().find(|l| !l.trim().is_empty());
    let last = last_line
        .map(|l| l.rfind("hev: error: ").map_or(l, |i| &l[i..]))
        .map(|l| format!("; its last message: {}", l.chars().take(300).collect::<String>()))
        .unwrap_or_default();
    let run_id = end.run_id;
    if end.read_nothing && end.cases_before == 0 {
        let loader = last_line.filter(|l| l.contains(": error while loading shared libraries: "));
        if let Some((l, errno)) = loader.and_then(|l| super::machine::loader_errno(l).map(|n| (l, n))) {
            return Err(MachineError { message: format!("the worker process {how} before it could run anything (its dynamic loader: {})", l.chars().take(300).collect::<String>()), errno: Some(errno) });
        }
        return Ok(format!("the worker process {how} before it read run {run_id}, its first case: nothing of the case ran (a worker that cannot start?); a new worker runs the next case{last}"));
    }
    let crashed = end.code < 0 && [libc::SIGSEGV, libc::SIGBUS, libc::SIGABRT, libc::SIGFPE, libc::SIGILL].contains(&end.code.saturating_neg());
    if crashed && end.log_of_case.is_some_and(|l| !l.contains("hev: error: ")) {
        let whose = if end.cases_before > 0 {
            format!("a thread left running by the FMU of an earlier case? this worker had run {} case(s) before", end.cases_before)
        } else {
            "a thread this case's FMU left running?".to_owned()
        };
        return Ok(format!("the run ended its worker process, which {how}: it crashed outside this case's FMU calls ({whose}) during run {run_id}; a new worker runs the next case{last}"));
    }
    Ok(format!("the run ended its worker process, which {how} (an FMU crashed or ended the process) during run {run_id}; a new worker runs the next case{last}"))
}

/// `describe` of a process's end as Python's `Popen.returncode` gives it: the exit status,
/// or minus the signal that ended it.
pub fn describe_returncode(code: i32) -> String {
    use std::os::unix::process::ExitStatusExt as _;
    // (a wait status: the exit status in the second byte, or the signal in the low 7 bits)
    let raw = if code < 0 { code.saturating_neg() & 0x7f } else { (code & 0xff) << 8 };
    describe(std::process::ExitStatus::from_raw(raw))
}

/// Whether the worker's reply (or its end) comes within `limit`: a reply already read into the
/// buffer has, else the pipe is polled.
fn reply_within(stdout: &BufReader<ChildStdout>, limit: Duration) -> bool {
    use std::os::fd::AsRawFd as _;
    if !stdout.buffer().is_empty() {
        return true;
    }
    let mut fd = libc::pollfd { fd: stdout.get_ref().as_raw_fd(), events: libc::POLLIN, revents: 0 };
    let ms = i32::try_from(limit.as_millis()).unwrap_or(i32::MAX);
    loop {
        // SAFETY: poll on one pollfd this function owns, for a descriptor the reader holds open.
        let r = unsafe { libc::poll(&mut fd, 1, ms) };
        if r >= 0 || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
            // (an error other than EINTR: the read that follows reports it)
            return r != 0;
        }
    }
}

/// How a worker process ended: its exit status or the signal that ended it.
fn describe(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt as _;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exited with status {c}"),
        (None, Some(s)) => format!("was killed by signal {s}{}", signal_name(s).map(|n| format!(" ({n})")).unwrap_or_default()),
        _ => "ended".to_owned(),
    }
}

fn signal_name(s: i32) -> Option<&'static str> {
    Some(match s {
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        _ => return None,
    })
}

/// A worker's reply as a row: its cells, or an error row with why it refused the case; a
/// reply that the machine failed is no row.
fn row_of(reply: &str) -> Result<Row, MachineError> {
    let v: serde_json::Value = match serde_json::from_str(reply) {
        Ok(v) => v,
        Err(e) => return Ok(error_row(&format!("the worker's reply is not JSON: {e}"))),
    };
    if let Some(message) = v.get(super::cli::MACHINE_REPLY) {
        let errno = v.get(super::cli::MACHINE_ERRNO).and_then(serde_json::Value::as_i64).and_then(|n| i32::try_from(n).ok());
        return Err(MachineError { message: message.as_str().unwrap_or_default().to_owned(), errno });
    }
    if let Some(why) = v.get("refused") {
        return Ok(error_row(&format!("the worker refused the case: {}", why.as_str().unwrap_or_default())));
    }
    let Some(cells) = v.get("cells").and_then(|c| c.as_object()) else { return Ok(error_row("the worker's reply has no cells")) };
    Ok(cells.iter().map(|(k, c)| (k.clone(), c.as_str().unwrap_or_default().to_owned())).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row quotes hev's last message from where it begins, also after a line an FMU left
    /// unfinished (a printf cut by its crash).
    #[test]
    fn the_last_message_is_quoted_from_where_hev_began_it() {
        let log = format!("an earlier line\n{}hev: error: component 'battery' crashed with SIGSEGV\n\n", " ".repeat(7000));
        let end = |code, log, read_nothing| WorkerEnd { code, run_id: "ab", log, log_of_case: Some(log), cases_before: 0, read_nothing };
        let e = ended_error(&end(-11, &log, false)).unwrap();
        assert!(e.ends_with("during run ab; a new worker runs the next case; its last message: hev: error: component 'battery' crashed with SIGSEGV"), "{e}");
        assert!(ended_error(&end(3, "", false)).unwrap().ends_with("the next case"));
        // a worker its loader could not start ran nothing: the machine's failure, not a row;
        // the same words from a worker that had read the case are an FMU's: a row
        let loader = "/usr/bin/hev: error while loading shared libraries: libgcc_s.so.1: cannot open shared object file: Error 24\n";
        assert!(ended_error(&end(127, loader, true)).is_err_and(|m| m.message.contains("before it could run anything") && m.errno == Some(libc::EMFILE)));
        assert!(ended_error(&end(127, loader, false)).is_ok_and(|e| e.contains("an FMU crashed or ended the process")));
        // a crash hev's handler did not tell: outside the case's FMU calls
        let e = ended_error(&WorkerEnd { cases_before: 2, ..end(-11, "", false) }).unwrap();
        assert!(e.contains("crashed outside this case's FMU calls (a thread left running by the FMU of an earlier case? this worker had run 2 case(s) before)"), "{e}");
    }

    /// A worker that writes 50 MB on its stderr, then its last message: the tail holds at most
    /// 2 × 64 kB of it while it comes, and gives that message at the end.
    #[test]
    fn a_workers_stderr_is_kept_bounded_to_its_end() {
        let mut child = Command::new("sh")
            .arg("-c")
            .arg("head -c 50000000 /dev/zero | tr '\\0' x >&2; printf '\\377 not UTF-8\\nthe last message\\n' >&2")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let tail = LogTail::start(child.stderr.take().unwrap()).unwrap();
        let mut most = 0;
        while child.try_wait().unwrap().is_none() {
            most = most.max(tail.held());
            std::thread::sleep(Duration::from_millis(5));
        }
        let (text, since) = tail.text(0);
        assert_eq!(since, None, "more was written than kept");
        assert!(most <= 2 * LOG_TAIL && tail.held() <= 2 * LOG_TAIL, "{most}");
        assert!(text.len() >= LOG_TAIL && text.ends_with("\u{fffd} not UTF-8\nthe last message\n"), "{}", &text[text.len() - 40..]);
    }
}
