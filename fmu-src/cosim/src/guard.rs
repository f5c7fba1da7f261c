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
use std::sync::Once;

/// The status the process ends with when an FMU called `exit()` inside a call (whatever
/// status it asked for: the run did not end, the FMU ended it).
pub const EXIT_IN_FMU: i32 = 1;

/// An instance as the messages name it: "component 'battery' (Battery.fmu)", formatted once.
pub struct Label(Box<str>);

impl Label {
    pub fn new(text: String) -> Label {
        Label(text.into_boxed_str())
    }
}

/// What a run's results will be if the process is ended now (set by the application, e.g.
/// "results.csv is as before; results.csv.partial has the rows written so far"), while the
/// value lives.
pub struct Note(Box<str>);

impl Note {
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
}

/// Inside an FMU call while the value lives.
pub struct InCall(());

impl Drop for InCall {
    #[inline(always)]
    fn drop(&mut self) {
        WHO.with(|w| w.set(NONE));
    }
}

/// Records that this thread calls `call` of `who` at `time` until the value is dropped. `who`
/// must outlive the value (the instance's label, alive while the instance is).
#[inline(always)]
pub fn enter(who: &Label, call: &'static str, time: f64) -> InCall {
    CALL.with(|c| c.set(call));
    TIME.with(|t| t.set(time));
    WHO.with(|w| w.set(&*who.0 as *const str));
    InCall(())
}

/// The crash signals reported, and the handlers they had before (restored before the signal is
/// raised again).
const SIGNALS: [(libc::c_int, &str); 5] =
    [(libc::SIGSEGV, "SIGSEGV"), (libc::SIGBUS, "SIGBUS"), (libc::SIGABRT, "SIGABRT"), (libc::SIGFPE, "SIGFPE"), (libc::SIGILL, "SIGILL")];
static mut PREVIOUS: [std::mem::MaybeUninit<libc::sigaction>; 5] = [const { std::mem::MaybeUninit::uninit() }; 5];

static INSTALL: Once = Once::new();

/// Installs the `atexit` and signal handlers (once per process; later calls do nothing).
pub fn install() {
    INSTALL.call_once(|| {
        // SAFETY: registering a handler with no captured state; it touches only this module's
        // thread-local cells and async-signal-safe calls.
        unsafe {
            libc::atexit(at_exit);
            for (i, (sig, _)) in SIGNALS.iter().enumerate() {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_crash as extern "C" fn(libc::c_int) as libc::sighandler_t;
                // on the alternate stack (the Rust runtime's), so an FMU's stack overflow is told too
                action.sa_flags = libc::SA_ONSTACK;
                libc::sigemptyset(&mut action.sa_mask);
                let previous = &raw mut PREVIOUS;
                libc::sigaction(*sig, &action, (*previous)[i].as_mut_ptr());
            }
        }
    });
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

/// Writes "hev: error: WHO WHAT in CALL at t = T s: the run is cut short; NOTE" to stderr if
/// this thread is inside an FMU call (WHAT: `what` then `signal`); whether it was. Small on the
/// stack: it may run on the alternate signal stack.
fn tell(what: &str, signal: &str) -> bool {
    use std::fmt::Write as _;
    let who = WHO.with(Cell::get);
    if who.cast::<u8>().is_null() {
        return false;
    }
    // SAFETY: WHO points at a live label while it is not null; NOTE at a live note or "".
    let (who, note) = unsafe { (&*who, &*NOTE.with(Cell::get)) };
    let mut buf = Buf { bytes: [0; 1024], len: 0 };
    let _ = write!(buf, "hev: error: {who} {what}{signal} in {} at t = {} s: the run is cut short", CALL.with(Cell::get), TIME.with(Cell::get));
    if !note.is_empty() {
        let _ = write!(buf, "; {note}");
    }
    let _ = buf.write_str("\n");
    // SAFETY: write(2) of an initialized buffer.
    unsafe { libc::write(libc::STDERR_FILENO, buf.bytes.as_ptr().cast(), buf.len) };
    true
}

extern "C" fn at_exit() {
    if tell("called exit()", "") {
        // SAFETY: ends the process without running the other handlers, which would run the
        // master's own shutdown from inside the FMU's call.
        unsafe { libc::_exit(EXIT_IN_FMU) };
    }
}

extern "C" fn on_crash(sig: libc::c_int) {
    let Some(i) = SIGNALS.iter().position(|(s, _)| *s == sig) else { return };
    tell("crashed with ", SIGNALS[i].1);
    // SAFETY: restoring the action saved at install, then raising the signal again: it is
    // delivered to that handler (or the default action) when this one returns.
    unsafe {
        let previous = &raw const PREVIOUS;
        libc::sigaction(sig, (*previous)[i].as_ptr(), std::ptr::null_mut());
        libc::raise(sig);
    }
}
