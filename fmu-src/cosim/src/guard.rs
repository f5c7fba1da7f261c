//! What the process says when an FMU ends it from inside a call. An FMU is native code: it
//! may call `exit()` or crash (a segfault, `abort()`) inside `fmi2DoStep`, and the process
//! would end with no word (and, for `exit(0)`, with the status of a success). While a thread is
//! inside an FMU call it records which instance, which function and at what time, in
//! thread-local storage written with plain stores (no allocation or formatting per call); an
//! `atexit` handler and a handler of the crash signals read it, write one line to stderr
//! and end the process: after an `exit()` with status [`EXIT_IN_FMU`], after a crash by the
//! same signal again (so a shell or a supervising process still sees the signal).
//!
//! Both run on the thread that called into the FMU: `exit()` runs the `atexit` handlers on the
//! calling thread, and a synchronous fault is delivered to the faulting thread, so the record
//! can be per thread (runs on several threads at once each have their own).

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU32, AtomicU64, AtomicU8, Ordering};
use std::sync::{Mutex, Once};

/// The status the process ends with when an FMU called `exit()` inside a call (whatever
/// status it asked for: the run did not end, the FMU ended it).
pub const EXIT_IN_FMU: i32 = 1;

/// An instance as the messages name it: "component 'battery' (Battery.fmu)", formatted once.
pub struct Label(Box<str>);

impl Label {
    /// The label `text`.
    pub fn new(text: String) -> Label {
        Label(text.into_boxed_str())
    }
}

/// What a run's results will be if the process is ended now (set by the application, e.g.
/// "results.csv is as before; results.csv.partial has the rows written so far"), while the
/// value lives.
pub struct Note(Box<str>);

impl Note {
    /// Sets this thread's note to `text` until the value is dropped.
    pub fn set(text: String) -> Note {
        let note = Note(text.into_boxed_str());
        NOTE.with(|n| n.set(&*note.0 as *const str));
        note
    }
}

impl Drop for Note {
    fn drop(&mut self) {
        NOTE.with(|n| {
            if std::ptr::addr_eq(n.get(), &*self.0 as *const str) {
                n.set(EMPTY);
            }
        });
    }
}

const EMPTY: *const str = "";
/// No instance.
const NONE: *const str = std::ptr::slice_from_raw_parts(std::ptr::null::<u8>(), 0) as *const str;

thread_local! {
    /// The instance in a call (null when none), the call and the time.
    static WHO: Cell<*const str> = const { Cell::new(NONE) };
    static CALL: Cell<&'static str> = const { Cell::new("") };
    static TIME: Cell<f64> = const { Cell::new(0.0) };
    static NOTE: Cell<*const str> = const { Cell::new(EMPTY) };
    /// How many calls this thread has entered, and that count when [`end_hung_calls`] marked
    /// it inside a call (`u64::MAX`: not marked).
    static SERIAL: Cell<u64> = const { Cell::new(0) };
    static MARKED: Cell<u64> = const { Cell::new(u64::MAX) };
}

/// Inside an FMU call while the value lives.
pub struct InCall(());

impl Drop for InCall {
    #[inline(always)]
    fn drop(&mut self) {
        WHO.with(|w| w.set(NONE));
    }
}

/// Records that this thread calls `call` of `who` at `time` (NaN: none, e.g. loading the library)
/// until the value is dropped. `who` must outlive the value (the instance's label, alive while the instance is).
#[inline(always)]
pub fn enter(who: &Label, call: &'static str, time: f64) -> InCall {
    CALL.with(|c| c.set(call));
    TIME.with(|t| t.set(time));
    SERIAL.with(|n| n.set(n.get().wrapping_add(1)));
    WHO.with(|w| w.set(&*who.0 as *const str));
    InCall(())
}

/// The crash signals reported, and the handlers they had before (restored before the signal is
/// raised again).
const SIGNALS: [(libc::c_int, &str); 5] =
    [(libc::SIGSEGV, "SIGSEGV"), (libc::SIGBUS, "SIGBUS"), (libc::SIGABRT, "SIGABRT"), (libc::SIGFPE, "SIGFPE"), (libc::SIGILL, "SIGILL")];
static mut PREVIOUS: [std::mem::MaybeUninit<libc::sigaction>; 5] = [const { std::mem::MaybeUninit::uninit() }; 5];

static INSTALL: Once = Once::new();

/// The descriptor a supervising process reads (see [`report_to`]); -1: none.
static REPORT_FD: AtomicI32 = AtomicI32::new(-1);

/// Reports to a supervising process on the descriptor `fd` (a pipe it reads): `T <message>`
/// when this module tells an FMU's exit or crash (the supervisor writes the message on its
/// stderr; without one this module writes it on stderr itself), and `P <what>` for [`phase`], so that a
/// process that ends with no chance to speak (SIGKILL, an `_exit` in a library's initializer)
/// is still reported, and reported once; "S" when a signal to stop ([`end_hung_calls`]) has
/// arrived.
pub fn report_to(fd: libc::c_int) {
    REPORT_FD.store(fd, Ordering::Relaxed);
}

fn report(line: &[u8]) {
    let fd = REPORT_FD.load(Ordering::Relaxed);
    if fd >= 0 {
        // SAFETY: write(2) of a live buffer (async-signal-safe; a failed write is of no consequence).
        unsafe { libc::write(fd, line.as_ptr().cast(), line.len()) };
    }
}

/// Tells a supervising process (see [`report_to`]) what the process is doing now, in a few
/// words (e.g. loading an FMU's library): what it reports if the process ends without a word.
/// Rare events only: one `write` each.
pub fn phase(what: &str) {
    if REPORT_FD.load(Ordering::Relaxed) >= 0 {
        let mut line = Vec::with_capacity(what.len() + 3);
        line.extend_from_slice(b"P ");
        line.extend(what.bytes().map(|b| if b == b'\n' { b' ' } else { b }).take(500));
        line.push(b'\n');
        report(&line);
    }
}

/// The process's umask before any FMU was loaded (`u32::MAX`: not read yet).
static UMASK: AtomicU32 = AtomicU32::new(u32::MAX);

/// The umask of the process as it was before any FMU was loaded (read by [`install`], which
/// every loading calls first, or now if no FMU was loaded yet): code an FMU runs may change it.
pub fn umask_at_start() -> u32 {
    let m = UMASK.load(Ordering::Relaxed);
    if m != u32::MAX {
        return m;
    }
    // SAFETY: umask only sets the process's file mode mask; it is set back at once (POSIX
    // has no call that only reads it).
    let m = unsafe {
        let m = libc::umask(0o022);
        libc::umask(m);
        m
    };
    let _ = UMASK.compare_exchange(u32::MAX, m, Ordering::Relaxed, Ordering::Relaxed);
    UMASK.load(Ordering::Relaxed)
}

/// Installs the `atexit` and signal handlers (once per process; later calls do nothing).
pub fn install() {
    umask_at_start();
    INSTALL.call_once(|| {
        // SAFETY: registering a handler with no captured state; it touches only this module's
        // thread-local cells and async-signal-safe calls.
        unsafe {
            libc::atexit(at_exit);
            for (i, (sig, _)) in SIGNALS.iter().enumerate() {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_crash as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) as libc::sighandler_t;
                // on the alternate stack (the Rust runtime's), so an FMU's stack overflow is told too
                action.sa_flags = libc::SA_ONSTACK | libc::SA_SIGINFO;
                libc::sigemptyset(&mut action.sa_mask);
                let previous = &raw mut PREVIOUS;
                libc::sigaction(*sig, &action, (*previous)[i].as_mut_ptr());
            }
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_wake as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_ONSTACK | libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(WAKE, &action, std::ptr::null_mut());
            libc::pthread_atfork(None, None, Some(forked));
        }
    });
}

/// Set in the copy of the process that an FMU's `fork()` makes (`pthread_atfork`'s child
/// handler), never in the process itself.
static FORKED: AtomicBool = AtomicBool::new(false);

extern "C" fn forked() {
    FORKED.store(true, Ordering::Relaxed);
}

/// Ends this process at once, silently, if it is a copy that an FMU made by calling `fork()`
/// inside a call and that came back from it into hev (POSIX `fork`: the copy returns from the
/// same call). Such a copy would go on as a second master: write rows into the same open
/// results file, reply to the same sweep that sent the case (a reply the sweep then takes for
/// the next case's). An FMU's child that runs its own code or `exec`s never comes here; the
/// process itself goes on. To be called before anything the run tells the world: a row, a
/// reply. `_exit`: no `atexit` handler runs (the copy would be told as an FMU's `exit()`) and
/// no buffered output of the process is written twice.
#[inline]
pub fn end_if_forked_copy() {
    if FORKED.load(Ordering::Relaxed) {
        // SAFETY: _exit ends the process without running any of its code.
        unsafe { libc::_exit(0) }
    }
}

/// A fixed buffer for the message (no allocation in a handler).
struct Buf {
    bytes: [u8; 1024],
    len: usize,
}

impl std::fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let n = s.len().min(self.bytes.len() - self.len);
        self.bytes[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

/// Writes "hev: error: WHO `what` CALL at t = T s`then`: the run is cut short; NOTE" to stderr
/// if this thread is inside an FMU call; whether it was. Small on the stack: it may run on the
/// alternate signal stack; `format_args!` allocates nothing.
fn tell(what: std::fmt::Arguments, then: std::fmt::Arguments) -> bool {
    use std::fmt::Write as _;
    let who = WHO.with(Cell::get);
    if who.cast::<u8>().is_null() {
        return false;
    }
    // SAFETY: WHO points at a live label while it is not null; NOTE at a live note or "".
    let (who, note) = unsafe { (&*who, &*NOTE.with(Cell::get)) };
    let mut buf = Buf { bytes: [0; 1024], len: 0 };
    let _ = write!(buf, "hev: error: {who} {what} {}", CALL.with(Cell::get));
    // NaN: a call outside the simulated time (loading the library)
    let time = TIME.with(Cell::get);
    if !time.is_nan() {
        let _ = write!(buf, " at t = {time} s");
    }
    let _ = write!(buf, "{then}: the run is cut short");
    if !note.is_empty() {
        let _ = write!(buf, "; {note}");
    }
    let _ = buf.write_str("\n");
    told(&buf);
    // told once: a handler that runs after this one (the Rust runtime's stack-overflow handler
    // aborts) says nothing more in our name
    WHO.with(|w| w.set(NONE));
    true
}

/// Writes the message `buf` (a line): through a supervising process if there is one, else on
/// stderr.
fn told(buf: &Buf) {
    if REPORT_FD.load(Ordering::Relaxed) >= 0 {
        // told through the supervising process, which writes it on its own stderr: the FMU
        // that ends this process may have closed or redirected this one's
        let mut line = [0u8; 1026];
        line[..2].copy_from_slice(b"T ");
        let n = buf.len.min(line.len() - 2);
        for (to, from) in line[2..2 + n].iter_mut().zip(&buf.bytes[..n]) {
            *to = if *from == b'\n' { b' ' } else { *from };
        }
        line[1 + n] = b'\n';
        report(&line[..2 + n]);
    } else {
        // SAFETY: write(2) of an initialized buffer.
        unsafe { libc::write(libc::STDERR_FILENO, buf.bytes.as_ptr().cast(), buf.len) };
    }
}

extern "C" fn at_exit() {
    if tell(format_args!("called exit() in"), format_args!("")) {
        // SAFETY: ends the process without running the other handlers, which would run the
        // master's own shutdown from inside the FMU's call.
        unsafe { libc::_exit(EXIT_IN_FMU) };
    }
}

extern "C" fn on_crash(sig: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    let Some(i) = SIGNALS.iter().position(|(s, _)| *s == sig) else { return };
    tell(format_args!("crashed with {} in", SIGNALS[i].1), format_args!(""));
    // SAFETY: restoring the action saved at install (the Rust runtime's stack-overflow handler,
    // or the default). A fault the kernel raised happens again when this handler returns, and
    // reaches that action with its own details (the faulting address); a signal a process sent
    // (abort's raise, a kill) is raised again, delivered to it when this one returns.
    unsafe {
        let previous = &raw const PREVIOUS;
        libc::sigaction(sig, (*previous)[i].as_ptr(), std::ptr::null_mut());
        if info.is_null() || (*info).si_code <= 0 {
            libc::raise(sig);
        }
    }
}

/// The threads with live instances (the ones that may be inside a call), with how many each.
static THREADS: Mutex<Vec<(libc::pthread_t, usize)>> = Mutex::new(Vec::new());

/// The signal sent to those threads by [`end_hung_calls`]: SIGURG, whose default action is to
/// be ignored, so a thread that gets it outside a call (or before the handler is installed)
/// goes on.
const WAKE: libc::c_int = libc::SIGURG;
/// The signal that asked the run to stop, and the grace it was given [ms].
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);
static GRACE_MS: AtomicU64 = AtomicU64::new(0);

/// This thread has a live instance while the value lives (an instance is used and dropped on
/// the thread that made it).
pub struct OnThisThread(());

impl OnThisThread {
    /// Counts this thread as having a live instance.
    pub fn register() -> OnThisThread {
        // SAFETY: pthread_self always succeeds.
        let me = unsafe { libc::pthread_self() };
        let mut threads = THREADS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        match threads.iter_mut().find(|(t, _)| *t == me) {
            Some((_, n)) => *n += 1,
            None => threads.push((me, 1)),
        }
        OnThisThread(())
    }
}

impl Drop for OnThisThread {
    fn drop(&mut self) {
        // SAFETY: pthread_self always succeeds.
        let me = unsafe { libc::pthread_self() };
        let mut threads = THREADS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(i) = threads.iter().position(|(t, _)| *t == me) {
            threads[i].1 -= 1;
            if threads[i].1 == 0 {
                threads.swap_remove(i);
            }
        }
    }
}

/// For a run that `signal` (SIGINT, SIGTERM) has just asked to stop: waits `grace`, then every
/// thread that is still inside the FMU call it was in when the signal came (the same call, not
/// a later one: a call that does not return, an FMU that hangs) says so and ends the process
/// with status 128 + `signal`, as the signal would. Threads outside a call, or in a later one,
/// go on.
pub fn end_hung_calls(signal: libc::c_int, grace: std::time::Duration) {
    // the supervising process learns that the signal arrived (see [`report_to`]): a process
    // that never says so ignores it, or is stopped, and is ended by the supervisor
    report(b"S\n");
    STOP_SIGNAL.store(signal, Ordering::SeqCst);
    GRACE_MS.store(u64::try_from(grace.as_millis()).unwrap_or(u64::MAX), Ordering::SeqCst);
    wake_all(PHASE_MARK);
    std::thread::sleep(grace);
    let before = WOKEN.load(Ordering::SeqCst);
    let asked = wake_all(PHASE_CHECK);
    // Each thread asked runs its handler at once, unless it blocks signals (an FMU may block
    // them on the thread that calls it): then it cannot be asked where it is, and its call
    // has had the grace too.
    for _ in 0..100 {
        if WOKEN.load(Ordering::SeqCst).wrapping_sub(before) >= asked {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let mut buf = Buf { bytes: [0; 1024], len: 0 };
    let _ = std::fmt::Write::write_fmt(
        &mut buf,
        format_args!(
            "hev: error: a thread that runs an FMU blocks signals (code the FMU runs blocked them) and did not end within {} s of {}: the run is cut short\n",
            grace.as_secs_f64(),
            signal_name(signal)
        ),
    );
    told(&buf);
    // SAFETY: ends the process as the signal would have (a thread is inside the FMU).
    unsafe { libc::_exit(128 + signal) };
}

/// How many [`WAKE`]s of [`PHASE_CHECK`] the threads have handled.
static WOKEN: AtomicU64 = AtomicU64::new(0);

fn signal_name(sig: libc::c_int) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "the signal to stop",
    }
}

/// What a [`WAKE`] asks: note the call this thread is in, or end the process if it is still in it.
const PHASE_MARK: u8 = 1;
const PHASE_CHECK: u8 = 2;
static PHASE: AtomicU8 = AtomicU8::new(0);

/// Sends [`WAKE`] to every thread with a live instance; how many.
fn wake_all(phase: u8) -> u64 {
    PHASE.store(phase, Ordering::SeqCst);
    // Held while signalling: a listed thread cannot drop its last instance and end meanwhile.
    let threads = THREADS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for (t, _) in threads.iter() {
        // SAFETY: a listed thread is alive (it holds an instance, see above).
        unsafe { libc::pthread_kill(*t, WAKE) };
    }
    threads.len() as u64
}

extern "C" fn on_wake(_: libc::c_int) {
    let in_call = !WHO.with(Cell::get).cast::<u8>().is_null();
    let serial = SERIAL.with(Cell::get);
    let phase = PHASE.load(Ordering::SeqCst);
    if phase == PHASE_CHECK {
        WOKEN.fetch_add(1, Ordering::SeqCst);
    }
    match phase {
        PHASE_MARK => MARKED.with(|m| m.set(if in_call { serial } else { u64::MAX })),
        PHASE_CHECK if in_call && MARKED.with(Cell::get) == serial => {
            let sig = STOP_SIGNAL.load(Ordering::SeqCst);
            let name = signal_name(sig);
            let grace = GRACE_MS.load(Ordering::SeqCst) as f64 / 1000.0;
            tell(format_args!("did not return from"), format_args!(" within {grace} s of {name}"));
            // SAFETY: ends the process as the signal would have, without the master's shutdown
            // (its thread is inside the FMU).
            unsafe { libc::_exit(128 + sig) };
        }
        _ => {}
    }
}
