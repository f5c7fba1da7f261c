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
}

/// The most of a worker's stderr kept \[bytes\]: its last message is what a row quotes, and an
/// FMU that prints a lot (8 kB a step: 9.4 GB over a whole NEDC) must not fill the disk.
const LOG_TAIL: usize = 64 << 10;

/// A worker's stderr, drained as it comes by a thread (a full pipe would block the worker),
/// its last [`LOG_TAIL`] bytes kept.
struct LogTail {
    tail: Arc<Mutex<Vec<u8>>>,
    /// Told when the pipe has ended (the worker and whatever it started are gone).
    ended: mpsc::Receiver<()>,
}

impl LogTail {
    fn start(mut from: std::process::ChildStderr) -> Result<Self, String> {
        let tail = Arc::new(Mutex::new(Vec::new()));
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
                            if let Ok(mut v) = kept.lock() {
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
            .map_err(|e| format!("a thread for a worker's stderr: {e}"))?;
        Ok(LogTail { tail, ended })
    }

    /// The bytes kept (at most 2 [`LOG_TAIL`]).
    #[cfg(test)]
    fn held(&self) -> usize {
        self.tail.lock().map_or(0, |v| v.len())
    }

    /// The last [`LOG_TAIL`] bytes, as text (an FMU's bytes need not be UTF-8), once the pipe
    /// has ended or after a second (a process the worker started may hold it open).
    fn text(&self) -> String {
        let _ = self.ended.recv_timeout(Duration::from_secs(1));
        self.tail.lock().map_or_else(|_| String::new(), |v| String::from_utf8_lossy(&v[v.len().saturating_sub(LOG_TAIL)..]).into_owned())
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

    fn start(&self) -> Result<Running, String> {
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
            .map_err(|e| format!("starting a worker process, {} sweep-case --serve: {e}", self.exe.display()))?;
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
        Ok(Running { child, stdin: Some(stdin), stdout: BufReader::new(stdout), err })
    }

    /// The row of planned case `p`, run in this worker (with `keep_results`, the run's files
    /// are in out/runs/<run_id>/): a worker that ends mid-case, takes longer than `limit` (it
    /// is then ended) or refuses the case gives an error row that says so; one that cannot be
    /// started, or replies that the machine failed (a full disk, too few descriptors), gives
    /// no row ([`MachineError`]): that is not the case's result.
    pub fn run(&mut self, p: &Planned, keep_results: bool, limit: &CaseLimit) -> Result<Row, MachineError> {
        if self.running.is_none() {
            // (the case never reached a worker: whatever stopped the start is the machine's)
            self.running = Some(self.start().map_err(|message| MachineError { message })?);
        }
        let Some(w) = self.running.as_mut() else { return Ok(error_row("no worker")) };
        let entry = PlanEntry { run_id: p.run_id.clone(), case: p.case.clone(), results: keep_results };
        let line = match serde_json::to_string(&entry) {
            Ok(l) => l,
            Err(e) => return Ok(error_row(&format!("the case as JSON: {e}"))),
        };
        let sent = w.stdin.as_mut().map_or(Ok(()), |s| writeln!(s, "{line}").and_then(|()| s.flush()));
        if sent.is_ok() && !reply_within(&w.stdout, limit.time) {
            let _ = w.child.kill();
            let row = self.ended(&p.run_id).unwrap_or_else(|m| error_row(&m.message));
            return Ok(error_row(&format!("{}; {}", limit.timed_out(), row.get("error").map_or("", String::as_str))));
        }
        let mut reply = String::new();
        let got = sent.and_then(|()| w.stdout.read_line(&mut reply));
        if !matches!(got, Ok(n) if n > 0) {
            return self.ended(&p.run_id);
        }
        row_of(&reply)
    }

    /// The error row of a run whose worker ended without its reply ([`ended_error`]); the
    /// worker is replaced at the next case.
    fn ended(&mut self, run_id: &str) -> Result<Row, MachineError> {
        let Some(mut w) = self.running.take() else { return Ok(error_row("no worker")) };
        drop(w.stdin.take());
        let how = match w.child.wait() {
            Ok(status) => describe(status),
            Err(e) => format!("could not be waited for: {e}"),
        };
        ended_error(&how, run_id, &w.err.text()).map(|e| error_row(&e))
    }
}

/// The error of run `run_id` whose worker process ended mid-case (`how`: `describe`'s text),
/// with the last line of what the worker wrote on its stderr (`log`): the same text for `hev
/// sweep`'s workers and a Dask worker's (`hev sweep-case --ended`). A worker whose dynamic
/// loader could not start it (its last message the loader's "error while loading shared
/// libraries", as at `ulimit -n 3`: nothing of hev ran, nor the case) is the machine's failure.
pub fn ended_error(how: &str, run_id: &str, log: &str) -> Result<String, MachineError> {
    // (hev's own message may end a line an FMU left unfinished, its printf cut by the crash:
    // it is quoted from where it begins)
    let last = log
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map(|l| l.rfind("hev: error: ").map_or(l, |i| &l[i..]))
        .map(|l| format!("; its last message: {}", l.chars().take(300).collect::<String>()))
        .unwrap_or_default();
    if let Some(l) = log.lines().rev().find(|l| !l.trim().is_empty()).filter(|l| l.contains(": error while loading shared libraries: ")) {
        return Err(MachineError { message: format!("the worker process {how} before it could run anything (its dynamic loader: {})", l.chars().take(300).collect::<String>()) });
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
        return Err(MachineError { message: message.as_str().unwrap_or_default().to_owned() });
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
        let e = ended_error("was killed by signal 11 (SIGSEGV)", "ab", &log).unwrap();
        assert!(e.ends_with("during run ab; a new worker runs the next case; its last message: hev: error: component 'battery' crashed with SIGSEGV"), "{e}");
        assert!(ended_error("exited with status 3", "ab", "").unwrap().ends_with("the next case"));
        // a worker its loader could not start ran nothing: the machine's failure, not a row
        let loader = "/usr/bin/hev: error while loading shared libraries: libgcc_s.so.1: cannot open shared object file: Error 24\n";
        assert!(ended_error("exited with status 127", "ab", loader).is_err_and(|m| m.message.contains("before it could run anything")));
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
        let text = tail.text();
        assert!(most <= 2 * LOG_TAIL && tail.held() <= 2 * LOG_TAIL, "{most}");
        assert!(text.len() >= LOG_TAIL && text.ends_with("\u{fffd} not UTF-8\nthe last message\n"), "{}", &text[text.len() - 40..]);
    }
}
