//! One instance of an FMU ([`Slave`]), driven through the Co-Simulation calls of its FMI
//! version: every method dispatches on the FMU's [`Binding`], so that the master's algorithms,
//! recording and checks are one for FMI 2.0 and 3.0.
//!
//! Values cross as the master's two kinds: a number (an `f64`, which holds every Float32,
//! Float64, Boolean and integer of up to 32 bits exactly) or a text (a String, a Binary as
//! hexadecimal, a 64-bit integer in decimal: exact, where a double is not above 2^53).

use crate::fmi3;
use crate::fpenv;
use crate::{Binding, Callbacks, Comp, Error, FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED, Fmu, LogBuffer, LogEnv, LogMessage, Status, Step, guard, fmi_glue_logger, sink};
use fmi_model_description::{ValueType, VarType};
use std::cell::{Cell, RefCell};
use std::ffi::{CStr, CString, c_char, c_int, c_void};

/// One instance of an FMU, driven through the FMI 2.0 or 3.0 Co-Simulation calls.
pub struct Slave<'f> {
    fmu: &'f Fmu,
    c: Comp,
    name: String,
    pub(crate) time: f64,
    /// The experiment's start and stop time (FMI 3.0 takes them when initialization begins).
    start: f64,
    stop: Option<f64>,
    // Boxed so that their addresses, handed to the FMU, never move.
    log: Box<RefCell<LogBuffer>>,
    /// How crash and exit messages name it.
    label: guard::Label,
    _thread: guard::OnThisThread,
    /// The master's floating-point control bits (see [`fpenv`]), set back after any call that
    /// changed them; the first such call (its name, time and the FMU's bits) until it is told.
    fp: u32,
    fp_changed: Cell<Option<(&'static str, f64, u32)>>,
    fp_told: Cell<bool>,
    /// How many calls so far may have changed the values its inputs hold (see
    /// [`Slave::input_changes`]).
    input_changes: Cell<u64>,
    /// `fmi3DoStep`'s four output arguments, set once here and read after each step (not
    /// initialised on the stack for every call).
    step_out: StepOutputs,
    _env: Box<LogEnv>,
    _callbacks: Box<Callbacks>,
}

impl Drop for Slave<'_> {
    fn drop(&mut self) {
        let _in = guard::enter(&self.label, self.named("fmi2FreeInstance", "fmi3FreeInstance"), self.time);
        // SAFETY: c is a live instance of this FMU.
        match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.free_instance)(self.c) },
            Binding::Fmi3(api) => unsafe { (api.free_instance)(self.c) },
        }
        // (nobody is told any more: the environment is only set back for what runs next)
        fpenv::restore(self.fp);
    }
}

/// Where `fmi3DoStep` writes its output arguments (FMI 3.0, 4.2.1): cells, so that their
/// addresses may be handed to the FMU from a shared borrow of the slave. The FMU must write
/// all four on every return; one that did not would leave the previous step's values, of a
/// step that did not end the simulation, since the run ends at one that does (and a reset
/// sets them back).
struct StepOutputs {
    event_handling_needed: Cell<bool>,
    terminate: Cell<bool>,
    early_return: Cell<bool>,
    last_successful_time: Cell<f64>,
}

impl Default for StepOutputs {
    fn default() -> Self {
        StepOutputs {
            event_handling_needed: Cell::new(false),
            terminate: Cell::new(false),
            early_return: Cell::new(false),
            last_successful_time: Cell::new(f64::NAN),
        }
    }
}

/// `fmi3LogMessageCallback`: the instance environment is the slave's boxed log.
extern "C" fn log3(env: *mut c_void, status: c_int, category: *const c_char, message: *const c_char) {
    sink(env, std::ptr::null(), status, category, message);
}

/// `$value` as `$t`, or the error that it does not fit (a value out of range, or a fraction,
/// set into an integer): never wrapped or rounded silently.
macro_rules! exact {
    ($slave:expr, $value:expr, $t:ty, $kind:expr, $vr:expr) => {{
        let v: f64 = $value;
        // (through i128, which every integral double of these types' ranges converts to exactly)
        let i = v as i128;
        if v.fract() != 0.0 || i < <$t>::MIN as i128 || i > <$t>::MAX as i128 {
            return Err($slave.unfit($kind, $vr, &v.to_string()));
        }
        i as $t
    }};
}

/// One value of one variable through the FMI 3.0 getter `$get` of element type `$t`.
macro_rules! get3 {
    ($slave:expr, $api:expr, $get:ident, $name:literal, $vr:expr, $t:ty) => {{
        let mut v: [$t; 1] = Default::default();
        // SAFETY: one value reference, one value.
        let s = $slave.call($name, $slave.time, || unsafe { ($api.$get)($slave.c, &$vr, 1, v.as_mut_ptr(), 1) });
        $slave.check($name, s)?;
        v[0]
    }};
}

macro_rules! set3 {
    ($slave:expr, $api:expr, $set:ident, $name:literal, $vr:expr, $v:expr) => {{
        let v = [$v];
        // SAFETY: one value reference, one value.
        let s = $slave.set_call($name, $slave.time, || unsafe { ($api.$set)($slave.c, &$vr, 1, v.as_ptr(), 1) });
        $slave.check($name, s).map(drop)
    }};
}

impl<'f> Slave<'f> {
    /// Instantiates for Co-Simulation (`fmi2Instantiate`, or `fmi3InstantiateCoSimulation`
    /// without event mode and without early return), with the resources folder and a logger
    /// that keeps the messages.
    pub fn new(fmu: &'f Fmu, name: &str, logging_on: bool) -> Result<Self, Error> {
        let log: Box<RefCell<LogBuffer>> = Box::default();
        let user = &*log as *const RefCell<LogBuffer> as *mut c_void;
        let env = Box::new(LogEnv { sink, user });
        let callbacks = Box::new(Callbacks {
            logger: Some(fmi_glue_logger),
            allocate_memory: Some(libc::calloc),
            free_memory: Some(libc::free),
            step_finished: None,
            component_environment: &*env as *const LogEnv as *mut c_void,
        });
        let usage = |message: String| Error::Usage { instance: name.to_owned(), message };
        let c_name = CString::new(name).map_err(|e| usage(e.to_string()))?;
        let token = CString::new(fmu.md.guid.as_str()).map_err(|e| usage(e.to_string()))?;
        guard::install();
        let label = guard::Label::new(format!("component '{name}' ({})", fmu.path.display()));
        let thread = guard::OnThisThread::register();
        let fp = fpenv::control();
        let (call, c) = match &fmu.api {
            Binding::Fmi2(api) => {
                let uri = CString::new(fmu.resource_uri()).map_err(|e| usage(e.to_string()))?;
                let _in = guard::enter(&label, "fmi2Instantiate", 0.0);
                // SAFETY: all pointers are valid for the call; callbacks and env outlive the instance.
                ("fmi2Instantiate", unsafe { (api.instantiate)(c_name.as_ptr(), 1, token.as_ptr(), uri.as_ptr(), &*callbacks, 0, c_int::from(logging_on)) })
            }
            Binding::Fmi3(api) => {
                // FMI 3.0, 2.3.1: the resources folder as a native path ending with a separator
                let mut path = fmu.dir.path().join("resources").into_os_string();
                path.push("/");
                let path = CString::new(path.into_encoded_bytes()).map_err(|e| usage(e.to_string()))?;
                let _in = guard::enter(&label, "fmi3InstantiateCoSimulation", 0.0);
                // SAFETY: all pointers are valid for the call; the log outlives the instance;
                // no intermediate variables, no intermediate update callback.
                let c = unsafe {
                    (api.instantiate)(c_name.as_ptr(), token.as_ptr(), path.as_ptr(), false, logging_on, false, false, std::ptr::null(), 0, user, Some(log3), std::ptr::null())
                };
                ("fmi3InstantiateCoSimulation", c)
            }
        };
        let theirs = fpenv::control();
        let fp_changed = Cell::new((theirs != fp).then_some((call, 0.0, theirs)));
        fpenv::restore(fp);
        if c.is_null() {
            let msgs = log.borrow().texts();
            let message = if msgs.is_empty() { format!("{call} of '{name}' returned NULL (no instance) and logged nothing") } else { format!("{call} of '{name}' failed: {}", msgs.join("; ")) };
            return Err(Error::Load { fmu: fmu.path.clone(), message, errno: None });
        }
        Ok(Slave { fmu, c, name: name.to_owned(), time: 0.0, start: 0.0, stop: None, log, label, _thread: thread, fp, fp_changed, fp_told: Cell::new(false), input_changes: Cell::new(0), step_out: StepOutputs::default(), _env: env, _callbacks: callbacks })
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The FMU it is an instance of.
    pub fn fmu(&self) -> &Fmu {
        self.fmu
    }

    /// The name of a call in the FMU's FMI version.
    #[inline(always)]
    fn named(&self, fmi2: &'static str, fmi3: &'static str) -> &'static str {
        match self.fmu.api {
            Binding::Fmi2(_) => fmi2,
            Binding::Fmi3(_) => fmi3,
        }
    }

    /// How this instance ends a simulation early, as its FMI version says it.
    pub fn termination_signal(&self) -> &'static str {
        self.named("fmi2Discard", "fmi3DoStep's terminateSimulation")
    }

    /// The messages kept of those logged so far (the first and last ones), how many were left
    /// out between them, and clears them.
    pub fn take_messages(&self) -> (Vec<LogMessage>, u64) {
        let LogBuffer { mut first, last, left_out } = std::mem::take(&mut *self.log.borrow_mut());
        first.extend(last);
        (first, left_out)
    }

    /// The status of a call: OK and Warning pass (one compare, inlined into every call), anything
    /// else is an error with the messages the FMU logged.
    #[inline(always)]
    fn check(&self, call: &'static str, status: c_int) -> Result<Status, Error> {
        match status {
            0 => Ok(Status::Ok),
            1 => Ok(Status::Warning),
            _ => Err(self.failed(call, status)),
        }
    }

    /// An FMU call `name` at `time`, recorded while it runs (see [`guard`]).
    #[inline(always)]
    fn call<R>(&self, name: &'static str, time: f64, f: impl FnOnce() -> R) -> R {
        let _in = guard::enter(&self.label, name, time);
        f()
    }

    /// [`Slave::call`] of a call that sets values (a set, whatever its outcome: a failed one may
    /// have stored some of them).
    #[inline(always)]
    fn set_call<R>(&self, name: &'static str, time: f64, f: impl FnOnce() -> R) -> R {
        self.inputs_may_change();
        self.call(name, time, f)
    }

    /// Counts a call after which the inputs may hold other values than this master set.
    #[inline(always)]
    fn inputs_may_change(&self) {
        self.input_changes.set(self.input_changes.get().wrapping_add(1));
    }

    /// A count that moves with every call that may change the values the instance's inputs
    /// hold: every set, the calls of instantiation and initialization (an FMU may set its
    /// inputs back to their start values there), `fmi2Reset`, `fmi2Terminate`. Between two reads
    /// that give the same count, the inputs hold what they held (FMI 2.0 and 3.0: an input keeps
    /// the value last set until it is set again), so that a set of the same values is
    /// redundant. (This master restores no FMU state; a call that did, `fmi2SetFMUstate` or
    /// `fmi3SetFMUState`, would have to count here too.)
    #[inline(always)]
    pub(crate) fn input_changes(&self) -> u64 {
        self.input_changes.get()
    }

    /// [`Slave::call`] of a call that runs the model (initialization, a step, terminate,
    /// reset): the floating-point environment checked after it. (Not after the gets and sets,
    /// which run once per variable type and step: +3 % of the instructions of a Jacobi run.)
    #[inline(always)]
    fn run<R>(&self, name: &'static str, time: f64, f: impl FnOnce() -> R) -> R {
        let r = self.call(name, time, f);
        let theirs = fpenv::control();
        if theirs != self.fp {
            self.fp_restored(name, time, theirs);
        }
        r
    }

    /// After call `name` at `time` left the control bits `theirs`: the master's set back, and
    /// the first time kept to be told ([`Slave::take_fp_warning`]).
    #[cold]
    #[inline(never)]
    fn fp_restored(&self, name: &'static str, time: f64, theirs: u32) {
        fpenv::restore(self.fp);
        if !self.fp_told.get() && self.fp_changed.get().is_none() {
            self.fp_changed.set(Some((name, time, theirs)));
        }
    }

    /// The warning, once per instance, that a call of it changed the master's floating-point
    /// environment (set back after that call and every later one: the results are the master's
    /// own arithmetic, but the FMU computed that call, and may compute every later one, with
    /// its own).
    pub fn take_fp_warning(&self) -> Option<String> {
        let (call, time, theirs) = self.fp_changed.take()?;
        self.fp_told.set(true);
        Some(format!(
            "component '{}' ({}): {call} at t = {time} s changed the floating-point environment ({}); the master set its own back after that call and sets it back after every later one, without another warning",
            self.name,
            self.fmu.path.display(),
            fpenv::describe(self.fp, theirs)
        ))
    }

    #[cold]
    #[inline(never)]
    fn failed(&self, call: &'static str, status: c_int) -> Error {
        let status = Status::from(status);
        let msgs = self.log.borrow();
        let log = match msgs.count() {
            0 => String::new(),
            n @ 1..=5 => format!(": {}", msgs.last_texts(n as usize).join("; ")),
            n => format!(" (the last 5 of the {n} messages it logged): {}", msgs.last_texts(5).join("; ")),
        };
        Error::Call { instance: self.name.clone(), call, status, time: self.time, log }
    }

    #[cold]
    #[inline(never)]
    fn lengths_differ(&self, call: &str) -> Error {
        Error::Usage { instance: self.name.clone(), message: format!("{call}: lengths differ") }
    }

    /// The variable of value reference `vr` and type `kind`, for messages.
    fn var_name(&self, kind: ValueType, vr: u32) -> String {
        self.fmu.md.variables().iter().find(|v| v.value_reference == vr && v.value_type() == Some(kind)).map_or_else(|| format!("value reference {vr}"), |v| format!("'{}'", v.name))
    }

    /// The error that `value` does not fit the variable's type.
    #[cold]
    #[inline(never)]
    fn unfit(&self, kind: ValueType, vr: u32, value: &str) -> Error {
        Error::Usage { instance: self.name.clone(), message: format!("{value} cannot be set into the {} {} at t = {} s: it is not a value of that type", kind.name(), self.var_name(kind, vr), self.time) }
    }

    /// A value of a type this FMU's FMI version has not, or one asked of the wrong kind (a text
    /// as a number): the master's own mistake, said as such.
    #[cold]
    #[inline(never)]
    fn no_such(&self, kind: ValueType, vr: u32, what: &str) -> Error {
        Error::Usage { instance: self.name.clone(), message: format!("the {} {} cannot be {what}", kind.name(), self.var_name(kind, vr)) }
    }

    /// `fmi2SetupExperiment` from `start`, to `stop` if given, without a tolerance (FMI 3.0:
    /// the times are kept for [`Slave::enter_initialization_mode`]).
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), Error> {
        self.time = start;
        (self.start, self.stop) = (start, stop);
        self.inputs_may_change();
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                // SAFETY: live instance.
                let s = self.run("fmi2SetupExperiment", self.time, || unsafe { (api.setup_experiment)(self.c, 0, 0.0, start, c_int::from(stop.is_some()), stop.unwrap_or(0.0)) });
                self.check("fmi2SetupExperiment", s).map(drop)
            }
            // (FMI 3.0 has no such call: the times go with fmi3EnterInitializationMode)
            Binding::Fmi3(_) => Ok(()),
        }
    }

    /// `fmi2EnterInitializationMode` (FMI 3.0: `fmi3EnterInitializationMode` with the times
    /// of [`Slave::setup_experiment`]).
    pub fn enter_initialization_mode(&mut self) -> Result<(), Error> {
        let (start, stop) = (self.start, self.stop);
        self.inputs_may_change();
        let (name, s) = match &self.fmu.api {
            // SAFETY: live instance.
            Binding::Fmi2(api) => ("fmi2EnterInitializationMode", self.run("fmi2EnterInitializationMode", self.time, || unsafe { (api.enter_initialization_mode)(self.c) })),
            Binding::Fmi3(api) => (
                "fmi3EnterInitializationMode",
                // SAFETY: live instance; no tolerance.
                self.run("fmi3EnterInitializationMode", self.time, || unsafe { (api.enter_initialization_mode)(self.c, false, 0.0, start, stop.is_some(), stop.unwrap_or(0.0)) }),
            ),
        };
        self.check(name, s).map(drop)
    }

    /// `fmi2ExitInitializationMode`: the instance is ready to step.
    pub fn exit_initialization_mode(&mut self) -> Result<(), Error> {
        let name = self.named("fmi2ExitInitializationMode", "fmi3ExitInitializationMode");
        self.inputs_may_change();
        // SAFETY: live instance.
        let s = self.run(name, self.time, || match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.exit_initialization_mode)(self.c) },
            Binding::Fmi3(api) => unsafe { (api.exit_initialization_mode)(self.c) },
        });
        self.check(name, s).map(drop)
    }

    /// `fmi2Terminate`: the simulation is over (the instance is freed when dropped).
    pub fn terminate(&mut self) -> Result<(), Error> {
        let name = self.named("fmi2Terminate", "fmi3Terminate");
        self.inputs_may_change();
        // SAFETY: live instance.
        let s = self.run(name, self.time, || match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.terminate)(self.c) },
            Binding::Fmi3(api) => unsafe { (api.terminate)(self.c) },
        });
        self.check(name, s).map(drop)
    }

    /// `fmi2Reset`: back to the state after instantiation (the time to 0).
    pub fn reset(&mut self) -> Result<(), Error> {
        let name = self.named("fmi2Reset", "fmi3Reset");
        self.inputs_may_change();
        // SAFETY: live instance.
        let s = self.run(name, self.time, || match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.reset)(self.c) },
            Binding::Fmi3(api) => unsafe { (api.reset)(self.c) },
        });
        self.time = 0.0;
        self.step_out = StepOutputs::default();
        self.check(name, s).map(drop)
    }

    /// A communication step from `t` over `h`.
    ///
    /// FMI 2.0: `fmi2Discard` is the FMU's way to end the simulation (Stair at its end, a model
    /// that reached a terminal condition): the standard has the master ask
    /// `fmi2GetBooleanStatus(fmi2Terminated)`; when it says so (or the FMU cannot answer) the
    /// result is [`Step::Terminated`], as in fmpy. FMI 3.0: `fmi3DoStep` says so itself
    /// (`terminateSimulation`, with `lastSuccessfulTime`), whatever its status but an error.
    /// A step discarded without termination would have to be repeated with a smaller size,
    /// which a fixed-step master cannot do: an error.
    #[inline(always)]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<Step, Error> {
        // (OK and Warning, the step done: inlined into the master's loop; the rest is not)
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                // SAFETY: live instance.
                let s = self.run("fmi2DoStep", t, || unsafe { (api.do_step)(self.c, t, h, 1) });
                if s <= 1 {
                    self.time = t + h;
                    return Ok(Step::Completed);
                }
                self.fmi2_step_not_done(t, h, s)
            }
            Binding::Fmi3(api) => {
                let o = &self.step_out;
                // SAFETY: live instance; four output values, cells of this slave that nothing
                // borrows during the call. (No state is ever set back.)
                let s = self.run("fmi3DoStep", t, || unsafe {
                    (api.do_step)(self.c, t, h, true, o.event_handling_needed.as_ptr(), o.terminate.as_ptr(), o.early_return.as_ptr(), o.last_successful_time.as_ptr())
                });
                let terminate = o.terminate.get();
                if s <= 1 && !(terminate | o.early_return.get()) {
                    self.time = t + h;
                    return Ok(Step::Completed);
                }
                self.fmi3_step_not_done(t, h, s, terminate, self.step_out.last_successful_time.get())
            }
        }
    }

    /// [`Slave::do_step`] in FMI 2.0 after `fmi2DoStep` returned `s`, neither OK nor Warning.
    #[cold]
    #[inline(never)]
    fn fmi2_step_not_done(&mut self, t: f64, h: f64, s: c_int) -> Result<Step, Error> {
        if Status::from(s) != Status::Discard {
            self.check("fmi2DoStep", s)?;
            self.time = t + h;
            return Ok(Step::Completed);
        }
        let Binding::Fmi2(api) = &self.fmu.api else { return Err(self.no_such(ValueType::Float64, 0, "asked its FMI 2.0 status")) };
        let mut terminated: c_int = 0;
        // SAFETY: live instance, one output value.
        let ts = Status::from(self.call("fmi2GetBooleanStatus", self.time, || unsafe { (api.get_boolean_status)(self.c, FMI2_TERMINATED, &mut terminated) }));
        let mut last = 0.0;
        // SAFETY: live instance, one output value.
        let ls = Status::from(self.call("fmi2GetRealStatus", self.time, || unsafe { (api.get_real_status)(self.c, FMI2_LAST_SUCCESSFUL_TIME, &mut last) }));
        self.step_ended("fmi2DoStep", t, !(ts <= Status::Warning && terminated == 0), (ls <= Status::Warning).then_some(last))
    }

    /// [`Slave::do_step`] in FMI 3.0 after `fmi3DoStep` returned `s` and `terminateSimulation`
    /// (`terminate`, at `last`), not a step done.
    #[cold]
    #[inline(never)]
    fn fmi3_step_not_done(&mut self, t: f64, h: f64, s: c_int, terminate: bool, last: f64) -> Result<Step, Error> {
        if Status::from(s) != Status::Discard {
            self.check("fmi3DoStep", s)?;
            if !terminate {
                // (an early return short of t + h, which this master did not allow at
                // instantiation, would have the step's rows recorded as if it were whole)
                if self.step_out.early_return.get() && last != t + h {
                    return Err(Error::Usage {
                        instance: self.name.clone(),
                        message: format!(
                            "fmi3DoStep returned early at t = {t} s (earlyReturn, lastSuccessfulTime = {last} s, not the step's end {} s), though instantiated with earlyReturnAllowed = false: this fixed-step master cannot go on from part of a step",
                            t + h
                        ),
                    });
                }
                self.time = t + h;
                return Ok(Step::Completed);
            }
        }
        self.step_ended("fmi3DoStep", t, terminate, Some(last))
    }

    /// A step that `name` did not complete: ended by the FMU (`terminated`, its last successful
    /// time `last`), or the error that it must be repeated.
    fn step_ended(&self, name: &str, t: f64, terminated: bool, last: Option<f64>) -> Result<Step, Error> {
        if !terminated {
            return Err(Error::Usage {
                instance: self.name.clone(),
                message: format!(
                    "{name} returned Discard at t = {t} s without ending the simulation: the step would have to be repeated with a smaller size, which this fixed-step master does not do"
                ),
            });
        }
        Ok(Step::Terminated { last_successful_time: last.filter(|x| x.is_finite()) })
    }

    /// A String variable's value (an FMU that gives no string, or bytes that are not UTF-8, is
    /// an error).
    pub fn get_string(&mut self, vr: u32) -> Result<String, Error> {
        let mut p: *const c_char = std::ptr::null();
        let name = self.named("fmi2GetString", "fmi3GetString");
        // SAFETY: one-element arrays; the FMU owns the string until its next call.
        let s = self.call(name, self.time, || match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.get_string)(self.c, &vr, 1, &mut p) },
            Binding::Fmi3(api) => unsafe { (api.get_string)(self.c, &vr, 1, &mut p, 1) },
        });
        self.check(name, s)?;
        if p.is_null() {
            return Err(self.bad_string(vr, "no string (a NULL pointer)".into()));
        }
        // SAFETY: a non-NULL string is NUL-terminated, the FMU's until its next call. (Read
        // as part of the call: a pointer that is no string's crashes there, and is told so.)
        let bytes = self.call(name, self.time, || unsafe { CStr::from_ptr(p) }.to_bytes());
        match std::str::from_utf8(bytes) {
            Ok(text) => Ok(text.to_owned()),
            Err(_) => Err(self.bad_string(vr, format!("bytes that are not UTF-8 ({} of them, from {})", bytes.len(), bytes.iter().take(16).flat_map(|b| std::ascii::escape_default(*b)).map(char::from).collect::<String>()))),
        }
    }

    /// A String the FMU gave that cannot be used (recorded as "" or with U+FFFD it would be a
    /// wrong result), naming the variable and the time.
    #[cold]
    #[inline(never)]
    fn bad_string(&self, vr: u32, what: String) -> Error {
        let var = self.fmu.md.variables().iter().find(|v| v.value_reference == vr && v.var_type() == Some(VarType::String)).map_or_else(|| format!("value reference {vr}"), |v| format!("'{}'", v.name));
        Error::Usage { instance: self.name.clone(), message: format!("{} gave {what} for {var} at t = {} s", self.named("fmi2GetString", "fmi3GetString"), self.time) }
    }

    /// Real (FMI 2.0) or Float64 (FMI 3.0) values.
    #[inline(always)]
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), Error> {
        if vrs.len() != out.len() {
            return Err(self.lengths_differ("get_real"));
        }
        // (one call per version, each closure a single call: inlined)
        // SAFETY: arrays of vrs.len() elements (scalar variables: one value each).
        let s = match &self.fmu.api {
            Binding::Fmi2(api) => self.call("fmi2GetReal", self.time, || unsafe { (api.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }),
            Binding::Fmi3(api) => self.call("fmi3GetFloat64", self.time, || unsafe { (api.get_float64)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) }),
        };
        self.check(self.named("fmi2GetReal", "fmi3GetFloat64"), s).map(drop)
    }

    /// Real (FMI 2.0) or Float64 (FMI 3.0) values.
    #[inline(always)]
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Error> {
        if vrs.len() != values.len() {
            return Err(self.lengths_differ("set_real"));
        }
        // SAFETY: arrays of vrs.len() elements.
        let s = match &self.fmu.api {
            Binding::Fmi2(api) => self.set_call("fmi2SetReal", self.time, || unsafe { (api.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }),
            Binding::Fmi3(api) => self.set_call("fmi3SetFloat64", self.time, || unsafe { (api.set_float64)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) }),
        };
        self.check(self.named("fmi2SetReal", "fmi3SetFloat64"), s).map(drop)
    }

    /// Integers (FMI 2.0 Integer or Enumeration, FMI 3.0 Int32), or with `boolean` Booleans
    /// (as 0 or 1), of several variables in one call for all of them, the values of
    /// [`Slave::get_integer`] and [`Slave::get_boolean`] for each. (FMI 3.0's Booleans are
    /// C bools, read as bytes and given as 0 or 1.)
    #[inline(always)]
    pub fn get_discrete(&mut self, boolean: bool, vrs: &[u32], out: &mut [i32]) -> Result<(), Error> {
        if vrs.len() != out.len() {
            return Err(self.lengths_differ("get_discrete"));
        }
        let (name, s) = match (&self.fmu.api, boolean) {
            // SAFETY: arrays of vrs.len() elements (an fmi2Integer and an fmi2Boolean are C ints).
            (Binding::Fmi2(api), false) => ("fmi2GetInteger", self.call("fmi2GetInteger", self.time, || unsafe { (api.get_integer)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) })),
            (Binding::Fmi2(api), true) => ("fmi2GetBoolean", self.call("fmi2GetBoolean", self.time, || unsafe { (api.get_boolean)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) })),
            // SAFETY: arrays of vrs.len() elements.
            (Binding::Fmi3(api), false) => ("fmi3GetInt32", self.call("fmi3GetInt32", self.time, || unsafe { (api.get_int32)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) })),
            (Binding::Fmi3(_), true) => return self.get_booleans3(vrs, out),
        };
        self.check(name, s)?;
        if boolean {
            // (an fmi2Boolean other than 0 is true, as get_boolean reads it)
            out.iter_mut().for_each(|v| *v = i32::from(*v != 0));
        }
        Ok(())
    }

    /// Sets Integers (FMI 2.0 Integer or Enumeration, FMI 3.0 Int32), or with `boolean`
    /// Booleans (as 0 or 1), of several variables in one call: the values
    /// [`Slave::set_integer`] and [`Slave::set_boolean`] set one by one.
    #[inline(always)]
    pub fn set_discrete(&mut self, boolean: bool, vrs: &[u32], values: &[i32]) -> Result<(), Error> {
        if vrs.len() != values.len() {
            return Err(self.lengths_differ("set_discrete"));
        }
        let (name, s) = match (&self.fmu.api, boolean) {
            // SAFETY: arrays of vrs.len() elements (an fmi2Integer is a C int).
            (Binding::Fmi2(api), false) => ("fmi2SetInteger", self.set_call("fmi2SetInteger", self.time, || unsafe { (api.set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) })),
            // SAFETY: arrays of vrs.len() elements (an fmi2Boolean is a C int, fmi2True 1 or fmi2False 0).
            (Binding::Fmi2(api), true) => ("fmi2SetBoolean", self.set_call("fmi2SetBoolean", self.time, || unsafe { (api.set_boolean)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) })),
            // SAFETY: arrays of vrs.len() elements.
            (Binding::Fmi3(api), false) => ("fmi3SetInt32", self.set_call("fmi3SetInt32", self.time, || unsafe { (api.set_int32)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) })),
            (Binding::Fmi3(_), true) => return self.set_booleans3(vrs, values),
        };
        self.check(name, s).map(drop)
    }

    /// FMI 3.0's Booleans of [`Slave::get_discrete`], in one call (C bools read as bytes, as
    /// [`Slave::get_boolean`] reads one: a byte other than 0 is true).
    #[inline(never)]
    fn get_booleans3(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<(), Error> {
        // (as bytes, as get_boolean reads one: on the stack for up to 64 of them)
        let (mut few, mut many) = ([0u8; 64], Vec::new());
        let v = scratch(&mut few, &mut many, out.len());
        self.get_bool_bytes(vrs, v)?;
        for (x, &b) in out.iter_mut().zip(v.iter()) {
            *x = i32::from(b != 0);
        }
        Ok(())
    }

    /// FMI 3.0's Booleans in one call as the C bools `fmi3GetBoolean` writes, each a byte (read
    /// as bytes: a C bool the FMU wrote as another value than 0 or 1 is never an invalid Rust
    /// bool); in FMI 2.0 an error.
    #[inline(always)]
    pub(crate) fn get_bool_bytes(&mut self, vrs: &[u32], bytes: &mut [u8]) -> Result<(), Error> {
        let Binding::Fmi3(api) = &self.fmu.api else { return Err(self.no_such(ValueType::Boolean, vrs.first().copied().unwrap_or(0), "read by fmi3GetBoolean in FMI 2.0")) };
        if vrs.len() != bytes.len() {
            return Err(self.lengths_differ("get_bool_bytes"));
        }
        // SAFETY: arrays of vrs.len() elements, each of the size of C's bool.
        let s = self.call("fmi3GetBoolean", self.time, || unsafe { (api.get_boolean)(self.c, vrs.as_ptr(), vrs.len(), bytes.as_mut_ptr().cast(), bytes.len()) });
        self.check("fmi3GetBoolean", s).map(drop)
    }

    /// FMI 3.0's Booleans of [`Slave::set_discrete`], in one call (as C bools: on the stack
    /// for up to 64 of them, nothing allocated per call).
    #[inline(never)]
    fn set_booleans3(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), Error> {
        let Binding::Fmi3(api) = &self.fmu.api else { return Err(self.no_such(ValueType::Boolean, vrs.first().copied().unwrap_or(0), "set by fmi3SetBoolean in FMI 2.0")) };
        let (mut few, mut many) = ([false; 64], Vec::new());
        let v = scratch(&mut few, &mut many, values.len());
        for (b, &x) in v.iter_mut().zip(values) {
            *b = x != 0;
        }
        // SAFETY: arrays of vrs.len() elements (a Rust bool is a C bool).
        let s = self.set_call("fmi3SetBoolean", self.time, || unsafe { (api.set_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr(), v.len()) });
        self.check("fmi3SetBoolean", s).map(drop)
    }

    /// The integer that [`Slave::set_number`] sets into an Integer or Enumeration (FMI 2.0) or
    /// Int32 (FMI 3.0) variable from `v`: in FMI 2.0 `v` as C converts it, in FMI 3.0 `v` itself,
    /// which must be an Int32 (else an error naming the variable).
    #[inline]
    pub fn integer_of(&self, vr: u32, kind: ValueType, v: f64) -> Result<i32, Error> {
        Ok(match &self.fmu.api {
            Binding::Fmi2(_) => v as i32,
            Binding::Fmi3(_) => exact!(self, v, i32, kind, vr),
        })
    }

    /// An Integer (FMI 2.0) or Int32 (FMI 3.0).
    #[inline]
    pub fn get_integer(&mut self, vr: u32) -> Result<i32, Error> {
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                let mut v = 0;
                // SAFETY: one-element arrays.
                let s = self.call("fmi2GetInteger", self.time, || unsafe { (api.get_integer)(self.c, &vr, 1, &mut v) });
                self.check("fmi2GetInteger", s).map(|_| v)
            }
            Binding::Fmi3(api) => Ok(get3!(self, api, get_int32, "fmi3GetInt32", vr, i32)),
        }
    }

    /// An Integer (FMI 2.0) or Int32 (FMI 3.0).
    #[inline]
    pub fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), Error> {
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                // SAFETY: one-element arrays.
                let s = self.set_call("fmi2SetInteger", self.time, || unsafe { (api.set_integer)(self.c, &vr, 1, &value) });
                self.check("fmi2SetInteger", s).map(drop)
            }
            Binding::Fmi3(api) => set3!(self, api, set_int32, "fmi3SetInt32", vr, value),
        }
    }

    /// A Boolean.
    #[inline]
    pub fn get_boolean(&mut self, vr: u32) -> Result<bool, Error> {
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                let mut v = 0;
                // SAFETY: one-element arrays.
                let s = self.call("fmi2GetBoolean", self.time, || unsafe { (api.get_boolean)(self.c, &vr, 1, &mut v) });
                self.check("fmi2GetBoolean", s).map(|_| v != 0)
            }
            Binding::Fmi3(api) => {
                // (read as a byte: a C bool the FMU wrote as another value than 0 or 1 is
                // true, as in C, and never an invalid Rust bool)
                let mut v = [0u8];
                // SAFETY: one value reference, one value of the size of C's bool.
                let s = self.call("fmi3GetBoolean", self.time, || unsafe { (api.get_boolean)(self.c, &vr, 1, v.as_mut_ptr().cast(), 1) });
                self.check("fmi3GetBoolean", s).map(|_| v[0] != 0)
            }
        }
    }

    /// A Boolean.
    #[inline]
    pub fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), Error> {
        match &self.fmu.api {
            Binding::Fmi2(api) => {
                let v = c_int::from(value);
                // SAFETY: one-element arrays.
                let s = self.set_call("fmi2SetBoolean", self.time, || unsafe { (api.set_boolean)(self.c, &vr, 1, &v) });
                self.check("fmi2SetBoolean", s).map(drop)
            }
            Binding::Fmi3(api) => set3!(self, api, set_boolean, "fmi3SetBoolean", vr, value),
        }
    }

    /// A String (one with a NUL byte is an error: C cannot hold it).
    pub fn set_string(&mut self, vr: u32, value: &str) -> Result<(), Error> {
        let v = CString::new(value).map_err(|e| Error::Usage { instance: self.name.clone(), message: e.to_string() })?;
        let p = v.as_ptr();
        let name = self.named("fmi2SetString", "fmi3SetString");
        // SAFETY: one-element arrays; v lives across the call.
        let s = self.set_call(name, self.time, || match &self.fmu.api {
            Binding::Fmi2(api) => unsafe { (api.set_string)(self.c, &vr, 1, &p) },
            Binding::Fmi3(api) => unsafe { (api.set_string)(self.c, &vr, 1, &p, 1) },
        });
        self.check(name, s).map(drop)
    }

    /// A Binary's bytes (FMI 3.0).
    pub fn get_binary(&mut self, vr: u32) -> Result<Vec<u8>, Error> {
        let Binding::Fmi3(api) = &self.fmu.api else { return Err(self.no_such(ValueType::Binary, vr, "read in FMI 2.0")) };
        let (mut size, mut p): (usize, *const u8) = (0, std::ptr::null());
        // SAFETY: one value reference, one size and one pointer out.
        let s = self.call("fmi3GetBinary", self.time, || unsafe { (api.get_binary)(self.c, &vr, 1, &mut size, &mut p, 1) });
        self.check("fmi3GetBinary", s)?;
        if p.is_null() {
            return if size == 0 { Ok(Vec::new()) } else { Err(self.no_such(ValueType::Binary, vr, &format!("read: fmi3GetBinary gave {size} bytes at a NULL pointer"))) };
        }
        // SAFETY: the FMU gave `size` bytes at p, its own until its next call. (Copied as part
        // of the call: a size or pointer that is not the FMU's bytes crashes there, told so.)
        Ok(self.call("fmi3GetBinary", self.time, || unsafe { std::slice::from_raw_parts(p, size) }.to_vec()))
    }

    /// Sets a Binary's bytes (FMI 3.0).
    pub fn set_binary(&mut self, vr: u32, bytes: &[u8]) -> Result<(), Error> {
        let Binding::Fmi3(api) = &self.fmu.api else { return Err(self.no_such(ValueType::Binary, vr, "set in FMI 2.0")) };
        let (size, p) = (bytes.len(), bytes.as_ptr());
        // SAFETY: one value reference, one size and one pointer to `size` bytes alive across the call.
        let s = self.set_call("fmi3SetBinary", self.time, || unsafe { (api.set_binary)(self.c, &vr, 1, &size, &p, 1) });
        self.check("fmi3SetBinary", s).map(drop)
    }

    /// The value of a variable of a numeric `kind` (a float, an integer, a Boolean as 0 or 1,
    /// an Enumeration's integer) as a double: exact for every kind but the 64-bit integers,
    /// which are an error where a double cannot hold them (they are read as text, see
    /// [`Slave::get_text`]).
    #[inline]
    pub fn get_number(&mut self, vr: u32, kind: ValueType) -> Result<f64, Error> {
        use ValueType as T;
        let api = match &self.fmu.api {
            Binding::Fmi2(_) => {
                return match kind {
                    T::Float64 => {
                        let mut v = [0.0];
                        self.get_real(&[vr], &mut v)?;
                        Ok(v[0])
                    }
                    T::Int32 | T::Enumeration => Ok(f64::from(self.get_integer(vr)?)),
                    T::Boolean => Ok(f64::from(u8::from(self.get_boolean(vr)?))),
                    other => Err(self.no_such(other, vr, "read as a number in FMI 2.0")),
                };
            }
            Binding::Fmi3(api) => api,
        };
        let wide = |slave: &Self, v: i128| -> Result<f64, Error> {
            // within ±2^53 a double holds every integer
            if v.unsigned_abs() <= 1 << 53 { Ok(v as f64) } else { Err(slave.no_such(kind, vr, &format!("read as a double (its value {v} is not one)"))) }
        };
        Ok(match kind {
            T::Float32 => f64::from(get3!(self, api, get_float32, "fmi3GetFloat32", vr, f32)),
            T::Float64 => get3!(self, api, get_float64, "fmi3GetFloat64", vr, f64),
            T::Int8 => f64::from(get3!(self, api, get_int8, "fmi3GetInt8", vr, i8)),
            T::UInt8 => f64::from(get3!(self, api, get_uint8, "fmi3GetUInt8", vr, u8)),
            T::Int16 => f64::from(get3!(self, api, get_int16, "fmi3GetInt16", vr, i16)),
            T::UInt16 => f64::from(get3!(self, api, get_uint16, "fmi3GetUInt16", vr, u16)),
            T::Int32 => f64::from(get3!(self, api, get_int32, "fmi3GetInt32", vr, i32)),
            T::UInt32 => f64::from(get3!(self, api, get_uint32, "fmi3GetUInt32", vr, u32)),
            // FMI 3.0: an Enumeration is an Int64
            T::Int64 | T::Enumeration => wide(self, i128::from(get3!(self, api, get_int64, "fmi3GetInt64", vr, i64)))?,
            T::UInt64 => wide(self, i128::from(get3!(self, api, get_uint64, "fmi3GetUInt64", vr, u64)))?,
            T::Boolean => f64::from(u8::from(self.get_boolean(vr)?)),
            T::String | T::Binary => return Err(self.no_such(kind, vr, "read as a number")),
        })
    }

    /// Sets a variable of a numeric `kind` from a double: a Float32 takes the nearest float; an
    /// integer (FMI 3.0) must be one of its type (else an error naming the variable); a Boolean
    /// is true where `v` is not 0. FMI 2.0 Integers take `v` as C converts it, as always.
    #[inline]
    pub fn set_number(&mut self, vr: u32, kind: ValueType, v: f64) -> Result<(), Error> {
        use ValueType as T;
        let api = match &self.fmu.api {
            Binding::Fmi2(_) => {
                return match kind {
                    T::Float64 => self.set_real(&[vr], &[v]),
                    T::Int32 | T::Enumeration => self.set_integer(vr, self.integer_of(vr, kind, v)?),
                    T::Boolean => self.set_boolean(vr, v != 0.0),
                    other => Err(self.no_such(other, vr, "set as a number in FMI 2.0")),
                };
            }
            Binding::Fmi3(api) => api,
        };
        match kind {
            T::Float32 => set3!(self, api, set_float32, "fmi3SetFloat32", vr, v as f32),
            T::Float64 => set3!(self, api, set_float64, "fmi3SetFloat64", vr, v),
            T::Int8 => set3!(self, api, set_int8, "fmi3SetInt8", vr, exact!(self, v, i8, kind, vr)),
            T::UInt8 => set3!(self, api, set_uint8, "fmi3SetUInt8", vr, exact!(self, v, u8, kind, vr)),
            T::Int16 => set3!(self, api, set_int16, "fmi3SetInt16", vr, exact!(self, v, i16, kind, vr)),
            T::UInt16 => set3!(self, api, set_uint16, "fmi3SetUInt16", vr, exact!(self, v, u16, kind, vr)),
            T::Int32 => set3!(self, api, set_int32, "fmi3SetInt32", vr, self.integer_of(vr, kind, v)?),
            T::UInt32 => set3!(self, api, set_uint32, "fmi3SetUInt32", vr, exact!(self, v, u32, kind, vr)),
            T::Int64 | T::Enumeration => set3!(self, api, set_int64, "fmi3SetInt64", vr, exact!(self, v, i64, kind, vr)),
            T::UInt64 => set3!(self, api, set_uint64, "fmi3SetUInt64", vr, exact!(self, v, u64, kind, vr)),
            T::Boolean => self.set_boolean(vr, v != 0.0),
            T::String | T::Binary => Err(self.no_such(kind, vr, "set as a number")),
        }
    }

    /// The value of a variable as text, exact for every kind: a String as it is, a Binary in
    /// hexadecimal, an integer in decimal (a 64-bit one read as such, never through a
    /// double), another number as results.csv writes it.
    pub fn get_text(&mut self, vr: u32, kind: ValueType) -> Result<String, Error> {
        use ValueType as T;
        match (kind, &self.fmu.api) {
            (T::String, _) => self.get_string(vr),
            (T::Binary, _) => Ok(fmi3::hex(&self.get_binary(vr)?)),
            (T::Int64, Binding::Fmi3(api)) => Ok(get3!(self, api, get_int64, "fmi3GetInt64", vr, i64).to_string()),
            (T::UInt64, Binding::Fmi3(api)) => Ok(get3!(self, api, get_uint64, "fmi3GetUInt64", vr, u64).to_string()),
            (T::Enumeration, Binding::Fmi3(api)) => Ok(get3!(self, api, get_int64, "fmi3GetInt64", vr, i64).to_string()),
            _ => Ok(crate::csvout::csv_number(self.get_number(vr, kind)?)),
        }
    }

    /// Sets a variable from text as [`Slave::get_text`] writes it: a String as it is, a Binary
    /// from hexadecimal, an integer from decimal (checked against its type's range).
    pub fn set_text(&mut self, vr: u32, kind: ValueType, text: &str) -> Result<(), Error> {
        use ValueType as T;
        match kind {
            T::String => return self.set_string(vr, text),
            T::Binary => {
                let bytes = fmi3::unhex(text).map_err(|m| self.unfit(kind, vr, &m))?;
                return self.set_binary(vr, &bytes);
            }
            _ => {}
        }
        let Some((lo, hi)) = kind.integer_range() else { return Err(self.no_such(kind, vr, "set from text")) };
        let v = text.trim().parse::<i128>().ok().filter(|v| (lo..=hi).contains(v)).ok_or_else(|| self.unfit(kind, vr, &format!("'{text}'")))?;
        match (kind, &self.fmu.api) {
            (T::Int64 | T::Enumeration, Binding::Fmi3(api)) => set3!(self, api, set_int64, "fmi3SetInt64", vr, v as i64),
            (T::UInt64, Binding::Fmi3(api)) => set3!(self, api, set_uint64, "fmi3SetUInt64", vr, v as u64),
            // (every other integer is exact as a double)
            _ => self.set_number(vr, kind, v as f64),
        }
    }

    /// The value reference of a variable, or an error naming it.
    pub fn vr(&self, name: &str) -> Result<u32, Error> {
        self.fmu.variable(name).map(|(vr, _)| vr).ok_or_else(|| Error::Usage {
            instance: self.name.clone(),
            message: format!("{} has no variable '{name}'", self.fmu.path.display()),
        })
    }
}

/// `n` elements to fill for one call: in `few` on the stack, `many` allocated only beyond 64.
fn scratch<'a, T: Copy + Default>(few: &'a mut [T; 64], many: &'a mut Vec<T>, n: usize) -> &'a mut [T] {
    match few.get_mut(..n) {
        Some(v) => v,
        None => {
            many.resize(n, T::default());
            many
        }
    }
}
