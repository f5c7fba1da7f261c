//! A supervising parent for the commands that load FMUs: an FMU's code runs in this process, and
//! a few ways it can end the process leave no chance to speak — SIGKILL (the kernel's
//! out-of-memory killer, or the FMU killing itself), `_exit()` in a library's initializer. The
//! in-process guard (`cosim::guard`) tells every exit and crash it can catch; for the rest, `hev`
//! runs itself as a child and the parent, which loads no FMU, reports how the child ended and
//! what it was doing.
//!
//! The child reports on a pipe (descriptor `FD`, 3): `P <what>` at each phase (loading an FMU's
//! library, stepping), `T <message>` when the guard tells an exit or crash (written here, on
//! the parent's stderr), "S" when a forwarded signal to stop arrived, "D" when `hev` ends
//! normally, whatever its status. The parent forwards SIGINT, SIGTERM, SIGHUP and SIGQUIT to the
//! child (which runs in its own process group, so a terminal's Ctrl-C reaches it once, through
//! the parent) and ends as the child did: with its status, or killed by the same signal.

use std::io::Read as _;
use std::os::fd::{AsRawFd, OwnedFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::ExitCode;
use std::sync::atomic::{AtomicI32, Ordering};

/// The environment variable that marks the child (its value: the report descriptor).
const ENV: &str = "HEV_SUPERVISED";
/// Set (to anything) to run unsupervised, in one process: e.g. under a profiler that follows
/// one process.
pub const OPT_OUT: &str = "HEV_NO_SUPERVISOR";
/// The phase once a run's rows are complete (`P` reports that begin so): an end from there on,
/// such as a crash of a thread an FMU left running after fmi2FreeInstance, cuts no run short,
/// and the message says what may be missing instead.
pub const AFTER_RUN: &str = "finishing after the run";

/// The child's report descriptor.
const FD: i32 = 3;

static CHILD: AtomicI32 = AtomicI32::new(0);

/// The first signal forwarded (0: none yet), for the deadline of a child that does not end.
static FORWARDED_SIGNAL: AtomicI32 = AtomicI32::new(0);

/// How long after the first forwarded signal a child that has not said it arrived ("S") is
/// killed: code the child loaded may ignore the signal or have stopped the process (SIGSTOP).
/// A child that said so ends a hung call itself ([`crate::outdir::HUNG_CALL_GRACE`]) and may
/// take its time to end a slow one.
const KILL_AFTER: std::time::Duration = crate::outdir::HUNG_CALL_GRACE;

extern "C" fn forward(sig: libc::c_int) {
    let pid = CHILD.load(Ordering::Relaxed);
    if pid > 0 {
        // SAFETY: kill(2) is async-signal-safe. SIGCONT after it: a child stopped (by code it
        // loaded raising SIGSTOP) gets the signal now, not when someone continues it.
        unsafe {
            libc::kill(pid, sig);
            libc::kill(pid, libc::SIGCONT);
        }
        let _ = FORWARDED_SIGNAL.compare_exchange(0, sig, Ordering::Relaxed, Ordering::Relaxed);
    }
}

const FORWARDED: [libc::c_int; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT];

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGHUP => "SIGHUP",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGXFSZ => "SIGXFSZ",
        libc::SIGXCPU => "SIGXCPU",
        libc::SIGALRM => "SIGALRM",
        libc::SIGVTALRM => "SIGVTALRM",
        libc::SIGPROF => "SIGPROF",
        libc::SIGUSR1 => "SIGUSR1",
        libc::SIGUSR2 => "SIGUSR2",
        libc::SIGSYS => "SIGSYS",
        libc::SIGTRAP => "SIGTRAP",
        _ => "a signal",
    }
}

/// In the child (`hev` run by its supervisor): reports to the parent from now on. Returns
/// whether this process is a supervised child.
pub fn child() -> bool {
    match std::env::var(ENV) {
        Ok(v) if v == FD.to_string() => {
            // SAFETY: F_GETFD inspects a descriptor number; F_SETFD closes it on exec, so that
            // a process this one starts does not take it for its own report pipe (the variable
            // is inherited, the descriptor is not).
            if unsafe { libc::fcntl(FD, libc::F_GETFD) } >= 0 && unsafe { libc::fcntl(FD, libc::F_SETFD, libc::FD_CLOEXEC) } >= 0 {
                cosim::guard::report_to(FD);
                return true;
            }
            false
        }
        _ => false,
    }
}

/// In the child: `hev` ends normally (its status is its own).
pub fn finished() {
    // SAFETY: write(2) of a static buffer on the report descriptor.
    unsafe { libc::write(FD, b"D\n".as_ptr().cast(), 2) };
}

/// What the child reported so far.
#[derive(Default)]
struct Report {
    /// It ended normally ("D").
    done: bool,
    /// The guard told how it ended ("T").
    told: bool,
    /// A forwarded signal arrived ("S").
    heard: bool,
    /// What it was doing ("P").
    phase: String,
}

impl Report {
    fn take(&mut self, line: &[u8]) {
        match line.first() {
            Some(b'D') => self.done = true,
            Some(b'S') => self.heard = true,
            Some(b'T') => {
                self.told = true;
                // the guard's message, written here: the child's stderr may be closed or
                // redirected by the code that ended it
                if let Some(text) = line.get(2..) {
                    eprintln!("{}", String::from_utf8_lossy(text));
                }
            }
            Some(b'P') => self.phase = String::from_utf8_lossy(line.get(2..).unwrap_or_default()).into_owned(),
            _ => {}
        }
    }
}

/// The report pipe's read end, read without blocking from the supervisor's own loop: no thread
/// (under a low `ulimit -v` a thread can start and then fail to allocate its signal stack, which
/// the standard library reports only by a panic), and a process the child started (an FMU's
/// fork) that holds the pipe open after the child ended keeps no one waiting.
struct Reports {
    pipe: std::io::PipeReader,
    /// The bytes of a line not yet ended.
    part: Vec<u8>,
    /// The pipe has ended (every writer closed it).
    closed: bool,
}

/// The longest report line kept \[bytes\] (a guard's message is some hundred): the rest of a
/// longer one is dropped.
const MAX_REPORT_LINE: usize = 64 << 10;

impl Reports {
    fn new(pipe: std::io::PipeReader) -> Option<Reports> {
        let fd = pipe.as_raw_fd();
        // SAFETY: fcntl(2) on a descriptor this process owns, adding O_NONBLOCK to its flags.
        let ok = unsafe { libc::fcntl(fd, libc::F_SETFL, libc::fcntl(fd, libc::F_GETFL) | libc::O_NONBLOCK) } == 0;
        ok.then_some(Reports { pipe, part: Vec::new(), closed: false })
    }

    /// Waits until the pipe has bytes or has ended, the child has ended (`exit`, its pidfd), a
    /// signal has arrived, or `most` has passed.
    fn wait(&self, exit: Option<&OwnedFd>, most: std::time::Duration) {
        let fd = |f: Option<libc::c_int>| libc::pollfd { fd: f.unwrap_or(-1), events: libc::POLLIN, revents: 0 };
        // (a descriptor of -1 is left out: the pipe once it has ended, where it would wake the
        // wait at once, every time)
        let mut fds = [fd((!self.closed).then(|| self.pipe.as_raw_fd())), fd(exit.map(AsRawFd::as_raw_fd))];
        let ms = libc::c_int::try_from(most.as_millis()).unwrap_or(libc::c_int::MAX);
        // SAFETY: poll(2) on an array of two pollfd that lives across the call. Its result
        // needs no look: the caller reads the pipe and asks for the child in any case.
        unsafe { libc::poll(fds.as_mut_ptr(), 2, ms) };
    }

    /// Gives `r` the lines the pipe holds now; whether any byte came.
    fn drain(&mut self, r: &mut Report) -> bool {
        let mut buf = [0u8; 4096];
        let mut any = false;
        while !self.closed {
            match self.pipe.read(&mut buf) {
                Ok(0) => {
                    // (a last line the child could not end is still its report)
                    if !self.part.is_empty() {
                        r.take(&self.part);
                        self.part.clear();
                    }
                    self.closed = true;
                }
                Ok(n) => {
                    any = true;
                    for &b in &buf[..n] {
                        if b == b'\n' {
                            r.take(&self.part);
                            self.part.clear();
                        } else if self.part.len() < MAX_REPORT_LINE {
                            self.part.push(b);
                        }
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                // (WouldBlock: nothing more now; another error: read as the pipe's end)
                Err(e) => {
                    self.closed = e.kind() != std::io::ErrorKind::WouldBlock;
                    break;
                }
            }
        }
        any
    }
}

/// How often the supervisor looks at a child it cannot wait for by a pidfd (a kernel before
/// 5.3, or one that refuses the call): the child's end is seen up to this late.
const POLL_EVERY: std::time::Duration = std::time::Duration::from_millis(20);

/// How long the supervisor waits at most between two looks at a child whose end wakes it (by
/// its pidfd): the deadline of [`KILL_AFTER`] is kept to this (a signal that arrives just
/// before a wait does not end that wait).
const WAKE_AT_LEAST_EVERY: std::time::Duration = std::time::Duration::from_millis(250);

/// A descriptor that becomes readable when process `pid`, a child of this one, ends
/// (pidfd_open(2)); `None` where the kernel does not give one.
fn pidfd(pid: u32) -> Option<OwnedFd> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    // SAFETY: pidfd_open(2) with no flags; a result >= 0 is a new descriptor that this process
    // owns (a child not yet waited for has a pid that no other process can take).
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    let fd = libc::c_int::try_from(fd).ok().filter(|&fd| fd >= 0)?;
    // SAFETY: a descriptor just opened, owned by nothing else.
    Some(unsafe { <OwnedFd as std::os::fd::FromRawFd>::from_raw_fd(fd) })
}

/// Runs this executable again as a supervised child with the same arguments, and ends as it
/// did, telling what the child could not. `None`: the child could not be started (the caller
/// goes on unsupervised, as before).
pub fn run_child() -> Option<ExitCode> {
    let exe = std::env::current_exe().ok()?;
    let (read, write) = std::io::pipe().ok()?;
    let write_fd = OwnedFd::from(write);
    let raw = write_fd.as_raw_fd();
    let mut cmd = std::process::Command::new(exe);
    cmd.args(std::env::args_os().skip(1)).env(ENV, FD.to_string());
    // SAFETY: between fork and exec only async-signal-safe calls: dup2 onto the report
    // descriptor, a process group of its own (a terminal's signals reach it through the
    // parent, once), and SIGKILL if the parent dies first (never an orphaned run; a parent
    // killed by SIGKILL cannot forward it, and the run ends as if it had been hev's own).
    unsafe {
        cmd.pre_exec(move || {
            if libc::dup2(raw, FD) < 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::setpgid(0, 0);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        });
    }
    // (read in this loop, without blocking: `Reports`)
    let mut reports = Reports::new(read)?;
    let mut child = cmd.spawn().ok()?;
    drop(write_fd);
    CHILD.store(i32::try_from(child.id()).unwrap_or(0), Ordering::Relaxed);
    for sig in FORWARDED {
        // SAFETY: a handler that only calls kill(2).
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = forward as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
    let mut r = Report::default();
    let (mut signalled_at, mut killed) = (None, None);
    // (woken by the child's end itself where the kernel gives a descriptor for it)
    let exit = pidfd(child.id());
    let status = loop {
        reports.drain(&mut r);
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) => {}
            Err(e) => {
                eprintln!("hev: error: cannot wait for the process running the command: {e}");
                return Some(ExitCode::FAILURE);
            }
        }
        let sig = FORWARDED_SIGNAL.load(Ordering::Relaxed);
        if sig != 0 && killed.is_none() && !r.heard {
            let at = *signalled_at.get_or_insert_with(std::time::Instant::now);
            if at.elapsed() >= KILL_AFTER {
                let _ = child.kill();
                killed = Some(sig);
            }
        }
        // (a forwarded signal ends the wait early: poll(2) is never restarted after a handler)
        reports.wait(exit.as_ref(), if exit.is_some() { WAKE_AT_LEAST_EVERY } else { POLL_EVERY });
    };
    // what the child wrote before it ended is in the pipe: read until the pipe is closed or
    // quiet for 200 ms
    let quiet = std::time::Duration::from_millis(200);
    let mut quiet_since = std::time::Instant::now();
    while !reports.closed && quiet_since.elapsed() < quiet {
        if reports.drain(&mut r) {
            quiet_since = std::time::Instant::now();
        }
        reports.wait(None, quiet.saturating_sub(quiet_since.elapsed()));
    }
    let Report { done, told, phase, .. } = r;
    let doing = if phase.is_empty() { String::new() } else { format!(" while {phase}") };
    let cut_short = if phase.starts_with(AFTER_RUN) {
        "the summary and plots not written yet are missing (none of an earlier run is left beside the rows)"
    } else {
        "the run is cut short (what was written before is kept)"
    };
    if let Some(sig) = killed
        && !told
    {
        eprintln!(
            "hev: error: the process running the simulation did not take {} within {} s{doing} (code it loaded ignores the signal or stopped the process): killed; {cut_short}",
            signal_name(sig),
            KILL_AFTER.as_secs()
        );
        return Some(ExitCode::from(u8::try_from(128 + sig).unwrap_or(1)));
    }
    if let Some(sig) = status.signal() {
        if !told && !done {
            eprintln!(
                "hev: error: the process running the simulation was killed by {} (signal {sig}){doing}: {cut_short}",
                signal_name(sig)
            );
        }
        // end as the child did, so that a shell or a supervisor sees the same signal
        // SAFETY: the default action, then the signal to this process.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
        return Some(ExitCode::from(u8::try_from(128 + sig).unwrap_or(1)));
    }
    let code = status.code().unwrap_or(1);
    if !done && !told {
        eprintln!(
            "hev: error: the process running the simulation ended with status {code} before it finished{doing}, without a word: code it loaded (an FMU's) ended it; {}",
            cut_short.trim_end_matches(" (what was written before is kept)")
        );
        return Some(ExitCode::from(u8::try_from(code).ok().filter(|&c| c != 0).unwrap_or(1)));
    }
    Some(ExitCode::from(u8::try_from(code).unwrap_or(1)))
}
