//! One FMU instance: the FMI 2.0 semantics of every call, in safe Rust. The C entry points in
//! [`crate::export`] check pointers, catch panics and enforce the state machine, then call the
//! methods here, which check the arguments and drive the [`Model`].

use crate::ffi::Fmi2Status;
use crate::logger::{Logger, ModelLog};
use crate::snapshot::{self, Snapshot};
use crate::state::{Call, Phase};
use crate::logger::Known;
use crate::{Model, ModelError, StartValue, VarType, VariableInfo, VrTable};
use std::ffi::CString;
use std::path::PathBuf;

/// Marks a live instance, so that a pointer that is not one of ours (or a freed one that was
/// overwritten) is refused instead of used.
pub(crate) const INSTANCE_MAGIC: u64 = 0x4845_5646_4d49_3249; // "HEVFMI2I"

/// The result of a call that failed: the status to return and why.
pub(crate) struct Failure {
    pub status: Fmi2Status,
    pub message: String,
}

pub(crate) type CallResult<T = Fmi2Status> = Result<T, Failure>;

pub(crate) fn error<T>(message: impl Into<String>) -> CallResult<T> {
    Err(Failure { status: Fmi2Status::Error, message: message.into() })
}

fn discard<T>(message: impl Into<String>) -> CallResult<T> {
    Err(Failure { status: Fmi2Status::Discard, message: message.into() })
}

/// A C boolean: `fmi2Boolean` (an int) or `fmi3Boolean` (C's one-byte bool, read as a byte).
pub(crate) trait CBool: Copy {
    fn from_bool(b: bool) -> Self;
    /// Any value other than false is true (as C reads it).
    fn is_true(self) -> bool;
}

impl CBool for crate::ffi::Fmi2Boolean {
    fn from_bool(b: bool) -> Self {
        if b { crate::ffi::FMI2_TRUE } else { crate::ffi::FMI2_FALSE }
    }
    fn is_true(self) -> bool {
        self != crate::ffi::FMI2_FALSE
    }
}

impl CBool for crate::ffi3::Fmi3Boolean {
    fn from_bool(b: bool) -> Self {
        if b { crate::ffi3::FMI3_TRUE } else { crate::ffi3::FMI3_FALSE }
    }
    fn is_true(self) -> bool {
        self != crate::ffi3::FMI3_FALSE
    }
}

/// An Integer value as the setters take it: `fmi2Integer`/`fmi3Int32`, or an `fmi3Int64`
/// (an Enumeration's) already checked to fit an `i32`.
pub(crate) trait IntValue: Copy {
    fn to_i32(self) -> i32;
}

impl IntValue for i32 {
    #[inline(always)]
    fn to_i32(self) -> i32 {
        self
    }
}

impl IntValue for i64 {
    #[inline(always)]
    fn to_i32(self) -> i32 {
        // (the caller refused every value outside i32 first)
        i32::try_from(self).unwrap_or(if self < 0 { i32::MIN } else { i32::MAX })
    }
}

/// The name of a variable type in the version `fmi` of the standard (FMI 3.0: Float64, Int32).
pub(crate) fn type_name(ty: VarType, fmi: crate::Fmi) -> &'static str {
    match (ty, fmi) {
        (VarType::Real, crate::Fmi::V3) => "Float64",
        (VarType::Integer, crate::Fmi::V3) => "Int32",
        _ => ty.name(),
    }
}

/// Relative tolerance when comparing the master's communication point with the instance's time.
const TIME_TOLERANCE: f64 = 1e-9;

/// The largest relative difference between a step h and the step t + h − t it makes in
/// floating point: a master stepping 1 ms at t = 1e5 s is off by 2e-8.
const STEP_ROUNDING: f64 = 1e-6;

/// An FMU instance of model `M`.
pub struct Instance<M: Model> {
    pub(crate) magic: u64,
    pub(crate) logger: Logger,
    pub(crate) phase: Phase,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    /// The latest end of a step `stop_time` allows (with its tolerance), +inf without
    /// one: computed where the stop time is set, so that a step compares with it alone.
    stop_limit: f64,
    /// A value was set since the outputs were last computed.
    dirty: bool,
    /// The model asked to end the simulation (fmi2Terminated status).
    terminated: bool,
    resources: Option<PathBuf>,
    model: M,
    index: VrTable,
    /// FMU states handed out by this instance (their addresses): only these are accepted back.
    pub(crate) fmu_states: std::collections::HashSet<usize>,
    /// Backing store of the strings returned by the last fmi2GetString.
    strings: Vec<CString>,
    /// The failure ("fmi2SetReal: …") that put the instance in the standard's error state, so
    /// that a later call refused there says why instead of naming the phase that stands for it.
    pub(crate) error_cause: Option<String>,
    /// The value reference of the independent variable `time` of the FMI 3.0 model
    /// description, if the glue adds it ([`crate::describe::time_vr`]).
    pub(crate) time_vr: Option<u32>,
    /// Where `fmi3DoStep` writes `terminateSimulation` and `lastSuccessfulTime` during a step:
    /// kept here for a step refused or not done, which writes them again, so that the good
    /// path keeps no pointer across the model's step.
    pub(crate) step_outputs: (*mut u8, *mut f64),
}

impl<M: Model> Instance<M> {
    /// A new instance with the start values of the model description applied.
    pub(crate) fn new(logger: Logger, resources: Option<PathBuf>) -> Result<Self, String> {
        let index = VrTable::new(M::INFO.variables);
        let model = Self::fresh_model(resources.as_deref())?;
        Ok(Instance {
            magic: INSTANCE_MAGIC,
            logger,
            phase: Phase::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            stop_limit: f64::INFINITY,
            dirty: true,
            terminated: false,
            resources,
            model,
            index,
            fmu_states: Default::default(),
            strings: Vec::new(),
            error_cause: None,
            time_vr: crate::describe::time_vr(M::INFO),
            step_outputs: (std::ptr::null_mut(), std::ptr::null_mut()),
        })
    }

    fn fresh_model(resources: Option<&std::path::Path>) -> Result<M, String> {
        let mut model = M::new(resources)?;
        for v in M::INFO.variables {
            let ok = match v.start {
                StartValue::None => true,
                StartValue::Real(x) => model.set_real(v.vr, x),
                StartValue::Integer(i) => model.set_integer(v.vr, i),
                StartValue::Boolean(b) => model.set_boolean(v.vr, b),
                StartValue::String(s) => model.set_string(v.vr, s),
            };
            if !ok && v.causality != crate::Causality::Output {
                return Err(format!("internal error: the model does not accept the start value of '{}'", v.name));
            }
        }
        Ok(model)
    }

    /// The model, as the last call left it.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The instance's current time \[s\]: the start time until the first step, then the end
    /// of the last step accepted.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Logs a failure, moves the instance on as FMI says and returns the status. After
    /// fmi2Error "the simulation cannot be continued with this FMU instance" (FMI 2.0.2, 2.1.3):
    /// only a restore of an earlier FMU state, fmi2Reset or fmi2FreeInstance go on, which is
    /// the phase Terminated here; the first such failure is kept as the cause. Fatal:
    /// StartAndEnd.
    #[cold]
    pub(crate) fn fail(&mut self, call: Call, failure: Failure) -> Fmi2Status {
        let (status, category) = match failure.status {
            Fmi2Status::Discard => (Fmi2Status::Discard, Known::Discard),
            Fmi2Status::Warning => (Fmi2Status::Warning, Known::Warning),
            Fmi2Status::Fatal => (Fmi2Status::Fatal, Known::Fatal),
            _ => (Fmi2Status::Error, Known::Error),
        };
        let text = format!("{}: {}", call.name_in(self.logger.fmi()), failure.message);
        if self.logger.enabled(category) {
            self.logger.log_known(status, category, &text);
        }
        match failure.status {
            Fmi2Status::Error if self.phase != Phase::StartAndEnd => {
                self.phase = Phase::Terminated;
                self.error_cause.get_or_insert(text);
            }
            Fmi2Status::Fatal => self.phase = Phase::StartAndEnd,
            _ => {}
        }
        failure.status
    }

    fn model_failure(&mut self, e: ModelError) -> Failure {
        match e {
            ModelError::Discard(m) => Failure { status: Fmi2Status::Discard, message: m },
            ModelError::Terminate(m) => {
                self.terminated = true;
                Failure { status: Fmi2Status::Discard, message: format!("the model ends the simulation: {m}") }
            }
            ModelError::Error(m) => Failure { status: Fmi2Status::Error, message: m },
        }
    }

    // --- life cycle -------------------------------------------------------------------------

    pub(crate) fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> CallResult {
        if !start.is_finite() {
            return error(format!("startTime {start} is not finite"));
        }
        if let Some(stop) = stop
            && (!stop.is_finite() || stop < start) {
                return error(format!("stopTime {stop} is not a finite time after startTime {start}"));
            }
        self.start_time = start;
        self.time = start;
        self.set_stop_time(stop);
        Ok(Fmi2Status::OK)
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> CallResult {
        self.phase = Phase::InitializationMode;
        self.time = self.start_time;
        self.dirty = true;
        Ok(Fmi2Status::OK)
    }

    /// Computes the outputs if a value was set since they were last computed (the test in
    /// the getter, the computation apart).
    #[inline(always)]
    fn bring_up_to_date(&mut self) -> CallResult<()> {
        if !self.dirty {
            return Ok(());
        }
        self.compute_outputs()
    }

    #[inline(never)]
    fn compute_outputs(&mut self) -> CallResult<()> {
        let result = if self.phase == Phase::InitializationMode {
            let mut log = ModelLog(&self.logger);
            self.model.initialize(self.start_time, &mut log)
        } else {
            self.model.update_outputs()
        };
        match result {
            Ok(()) => {
                self.dirty = false;
                Ok(())
            }
            Err(e) => Err(self.model_failure(e)),
        }
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> CallResult {
        self.dirty = true; // always initialize once, even if nothing was set
        self.bring_up_to_date()?;
        self.phase = Phase::StepComplete;
        Ok(Fmi2Status::OK)
    }

    pub(crate) fn terminate(&mut self) -> CallResult {
        self.phase = Phase::Terminated;
        Ok(Fmi2Status::OK)
    }

    pub(crate) fn reset(&mut self) -> CallResult {
        self.model = Self::fresh_model(self.resources.as_deref()).or_else(error)?;
        self.phase = Phase::Instantiated;
        self.time = 0.0;
        self.start_time = 0.0;
        self.set_stop_time(None);
        self.dirty = true;
        self.terminated = false;
        self.error_cause = None;
        Ok(Fmi2Status::OK)
    }

    pub(crate) fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> CallResult {
        match self.logger.set_debug_logging(on, categories) {
            Ok(()) => Ok(Fmi2Status::OK),
            Err(unknown) => error(format!(
                "unknown log categor{} {}; declared: {}",
                if unknown.len() == 1 { "y" } else { "ies" },
                unknown.join(", "),
                M::INFO.log_categories.join(", ")
            )),
        }
    }

    // --- variables --------------------------------------------------------------------------

    /// The variable behind `vr` if it has type `ty`. The table look-up is an index; the error
    /// message is built only on the error path.
    #[inline]
    fn lookup(&self, vr: u32, ty: VarType) -> CallResult<&'static VariableInfo> {
        match self.index.get(vr) {
            Some(v) if v.ty == ty => Ok(v),
            found => Err(Self::lookup_failure(vr, ty, found, self.logger.fmi())),
        }
    }

    #[cold]
    fn lookup_failure(vr: u32, ty: VarType, found: Option<&VariableInfo>, fmi: crate::Fmi) -> Failure {
        let message = match found {
            None => format!("unknown value reference {vr}"),
            Some(v) => format!(
                "value reference {vr} is the {} variable '{}', not a {}",
                type_name(v.type_in(fmi), fmi),
                v.name,
                type_name(ty, fmi)
            ),
        };
        Failure { status: Fmi2Status::Error, message }
    }

    /// Checks that every value reference is a variable of type `ty` (FMI 3.0 serves each type
    /// by its own functions: Int32 and Enumeration apart): a table load and a comparison a
    /// value, the refusal out of line.
    #[inline(always)]
    pub(crate) fn check_type(&self, vrs: &[u32], ty: VarType) -> CallResult<()> {
        let index = &self.index;
        if vrs.iter().all(|&vr| index.type_of(vr) == Some(ty)) {
            return Ok(());
        }
        self.refuse_types(vrs, ty)
    }

    /// The refusal of the first value reference that is no variable of type `ty`.
    #[cold]
    #[inline(never)]
    fn refuse_types(&self, vrs: &[u32], ty: VarType) -> CallResult<()> {
        for &vr in vrs {
            self.lookup(vr, ty)?;
        }
        Ok(())
    }

    #[inline]
    fn check_settable(&self, vr: u32, ty: VarType) -> CallResult<&'static VariableInfo> {
        let v = self.lookup(vr, ty)?;
        if !v.settable_in(self.phase) {
            return Err(self.not_settable(v));
        }
        Ok(v)
    }

    #[cold]
    fn not_settable(&self, v: &VariableInfo) -> Failure {
        use crate::{Causality as C, Variability as V};
        let what = match (v.causality, v.variability) {
            (_, V::Constant) => "a constant",
            (C::Parameter, V::Fixed) => "a fixed parameter",
            (C::Parameter, _) => "a tunable parameter",
            (C::CalculatedParameter, _) => "a calculated parameter",
            (C::Output, _) => "an output",
            (C::Input, _) => "an input",
            (C::Local, _) => "a local variable",
            (C::Independent, _) => "the independent variable",
        };
        let when = match self.phase {
            Phase::Instantiated => "before initialization",
            Phase::InitializationMode => "in initialization mode",
            _ => "after initialization",
        };
        // (before initialization only a start value may be set: initial exact or approx;
        // in initialization mode only an exact one)
        let why = match (self.phase, v.initial) {
            (Phase::Instantiated | Phase::InitializationMode, Some(crate::Initial::Calculated) | None) => " (it has no start value to set: initial=\"calculated\")",
            (Phase::InitializationMode, Some(crate::Initial::Approx)) => " (its start value is an approximation, settable only before initialization)",
            _ => "",
        };
        Failure { status: Fmi2Status::Error, message: format!("'{}' is {what}: it cannot be set {when}{why}", v.name) }
    }

    #[inline]
    fn check_range(v: &VariableInfo, x: f64) -> CallResult<()> {
        if v.min.is_some_and(|lo| x < lo) || v.max.is_some_and(|hi| x > hi) {
            return Self::out_of_range(v, x);
        }
        Ok(())
    }

    #[cold]
    fn out_of_range(v: &VariableInfo, x: f64) -> CallResult<()> {
        error(format!(
            "value {x} for '{}' is outside its range [{}, {}]",
            v.name,
            v.min.map_or("-inf".into(), |x| x.to_string()),
            v.max.map_or("inf".into(), |x| x.to_string())
        ))
    }

    #[cold]
    fn model_lacks_vr(vr: u32) -> Failure {
        let name = M::INFO.variable(vr).map_or("?", |v| v.name);
        Failure {
            status: Fmi2Status::Error,
            message: format!("internal error: the model does not handle variable '{name}' (vr {vr})"),
        }
    }

    #[cold]
    fn model_lacks(v: &VariableInfo) -> Failure {
        Failure {
            status: Fmi2Status::Error,
            message: format!("internal error: the model does not handle variable '{}'", v.name),
        }
    }

    // The getters check every value reference first (no output written for a refused call),
    // then compute the outputs once, then read: no allocation on this hot path of a master.
    // Inlined into the entry points (fmi2GetReal, fmi3GetFloat64): one call per FMI call.
    /// `fmi3`: the instance's `time_vr` reads its time (FMI 3.0's independent variable); it is
    /// looked at only for a value reference that is no Real variable's, so that the good path
    /// (Real variables only) is FMI 2.0's.
    #[inline(always)]
    pub(crate) fn get_real(&mut self, vrs: &[u32], out: &mut [f64], fmi3: bool) -> CallResult {
        // (what is not a Real variable's is refused out of line, where the messages are built:
        // the loop here is a table load and a comparison a value)
        let index = &self.index;
        if !vrs.iter().all(|&vr| index.type_of(vr) == Some(VarType::Real)) {
            return self.get_real_checked(vrs, out, fmi3);
        }
        self.read_reals(vrs, out)
    }

    #[inline(always)]
    fn read_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        self.bring_up_to_date()?;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.model.get_real(vr).ok_or_else(|| Self::model_lacks_vr(vr))?;
        }
        Ok(Fmi2Status::OK)
    }

    /// [`Self::get_real`] where a value reference is no Real variable's: FMI 3.0's `time`,
    /// or the refusal of the first.
    #[cold]
    #[inline(never)]
    fn get_real_checked(&mut self, vrs: &[u32], out: &mut [f64], fmi3: bool) -> CallResult {
        if fmi3 {
            return self.get_real_with_time(vrs, out);
        }
        self.refuse_types(vrs, VarType::Real)?;
        self.read_reals(vrs, out)
    }

    /// [`Self::get_real`] for FMI 3.0 where a value reference is no Real variable's: `time`,
    /// read with the others in their order, or the refusal of the first that is neither.
    #[cold]
    #[inline(never)]
    fn get_real_with_time(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        let is_time = |inst: &Self, vr: u32| Some(vr) == inst.time_vr && inst.index.type_of(vr) != Some(VarType::Real);
        for &vr in vrs {
            if self.index.type_of(vr) != Some(VarType::Real) && !is_time(self, vr) {
                self.lookup(vr, VarType::Real)?;
            }
        }
        self.bring_up_to_date()?;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = if is_time(self, vr) {
                self.time
            } else {
                self.model.get_real(vr).ok_or_else(|| Self::model_lacks_vr(vr))?
            };
        }
        Ok(Fmi2Status::OK)
    }

    #[inline(always)]
    pub(crate) fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        let index = &self.index;
        if !vrs.iter().all(|&vr| matches!(index.type_of(vr), Some(VarType::Integer | VarType::Enumeration))) {
            self.refuse_integers(vrs)?;
        }
        self.read_integers(vrs, out)
    }

    /// The values of `vrs`, each already checked to be an Integer or an Enumeration variable
    /// (by [`Self::get_integer`], or by the FMI 3.0 getters' narrower [`Self::check_type`]).
    #[inline(always)]
    pub(crate) fn read_integers(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        self.bring_up_to_date()?;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.model.get_integer(vr).ok_or_else(|| Self::model_lacks_vr(vr))?;
        }
        Ok(Fmi2Status::OK)
    }

    /// The refusal of the first value reference that is no Integer or Enumeration variable's.
    #[cold]
    #[inline(never)]
    fn refuse_integers(&self, vrs: &[u32]) -> CallResult<()> {
        for &vr in vrs {
            self.lookup(vr, VarType::Integer).or_else(|_| self.lookup(vr, VarType::Enumeration))?;
        }
        Ok(())
    }

    #[inline(always)]
    pub(crate) fn get_boolean<B: CBool>(&mut self, vrs: &[u32], out: &mut [B]) -> CallResult {
        self.check_type(vrs, VarType::Boolean)?;
        self.bring_up_to_date()?;
        for (&vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let b = self.model.get_boolean(vr).ok_or_else(|| Self::model_lacks_vr(vr))?;
            *slot = B::from_bool(b);
        }
        Ok(Fmi2Status::OK)
    }

    /// Returns pointers valid until the next `fmi2GetString` on this instance.
    pub(crate) fn get_string(&mut self, vrs: &[u32]) -> CallResult<Vec<*const std::ffi::c_char>> {
        let vars = vrs.iter().map(|&vr| self.lookup(vr, VarType::String)).collect::<CallResult<Vec<_>>>()?;
        self.bring_up_to_date()?;
        let mut strings = Vec::with_capacity(vars.len());
        for v in &vars {
            let s = self.model.get_string(v.vr).ok_or_else(|| Self::model_lacks(v))?;
            strings.push(CString::new(s.replace('\0', "")).unwrap_or_default());
        }
        self.strings = strings;
        Ok(self.strings.iter().map(|s| s.as_ptr()).collect())
    }

    /// `fmi3`: the instance's `time_vr` is FMI 3.0's independent variable, refused first of
    /// all the checks (it is never an input, so the good path below does not meet it).
    #[inline(always)]
    pub(crate) fn set_real(&mut self, vrs: &[u32], values: &[f64], fmi3: bool) -> CallResult {
        // The call of a master's every step: Real inputs only, finite values within their
        // ranges. Inputs may be set in every phase that allows fmi2SetReal at all (the state
        // machine checked it), so these are all the checks there are: the values are stored as
        // they are. (A value to clamp, or to refuse, takes the checks below.)
        let index = &self.index;
        if vrs.iter().zip(values).all(|(&vr, &x)| index.takes_real_input(vr, x)) {
            for (&vr, &x) in vrs.iter().zip(values) {
                if !self.model.set_real(vr, x) {
                    return Err(Self::model_refuses(vr));
                }
            }
            self.dirty |= !vrs.is_empty();
            return Ok(Fmi2Status::OK);
        }
        self.set_real_checked(vrs, values, fmi3)
    }

    /// [`Self::set_real`] for values that are not all inputs within their ranges: apart, so
    /// that the good path is the one place that calls the model's setter (and may inline it).
    #[cold]
    #[inline(never)]
    fn set_real_checked(&mut self, vrs: &[u32], values: &[f64], fmi3: bool) -> CallResult {
        if fmi3
            && let Some(t) = self.time_vr
            && vrs.contains(&t)
        {
            return Err(Self::time_is_not_settable());
        }
        // Check everything first, so that a refused call changes nothing.
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = self.check_settable(vr, VarType::Real)?;
            if !x.is_finite() {
                return Self::not_finite(v, x);
            }
            if v.causality != crate::Causality::Input {
                Self::check_range(v, x)?;
            }
        }
        let mut status = Fmi2Status::OK;
        for (&vr, &x) in vrs.iter().zip(values) {
            let x = self.clamp_input(vr, x, Call::SetReal, &mut status);
            if !self.model.set_real(vr, x) {
                return Err(Self::model_refuses(vr));
            }
        }
        self.dirty |= !vrs.is_empty();
        Ok(status)
    }

    #[cold]
    fn time_is_not_settable() -> Failure {
        Failure { status: Fmi2Status::Error, message: "'time' is the independent variable: it cannot be set".into() }
    }

    #[cold]
    fn not_finite(v: &VariableInfo, x: f64) -> CallResult {
        error(format!("value {x} for '{}' is not a finite number", v.name))
    }

    #[cold]
    fn model_refuses(vr: u32) -> Failure {
        Failure {
            status: Fmi2Status::Error,
            message: format!("internal error: the model does not accept value reference {vr}"),
        }
    }

    /// An input outside its declared [min, max] is clamped into it, with fmi2Warning and a
    /// message (a parameter outside its range is an error): masters that start every signal at
    /// 0 before the first exchange (e.g. fmpy.ssp) stay usable, and the model never computes
    /// with a value it is not designed for.
    #[inline(always)]
    fn clamp_input(&self, vr: u32, x: f64, call: Call, status: &mut Fmi2Status) -> f64 {
        let Some(v) = self.index.get(vr) else { return x };
        if v.causality != crate::Causality::Input {
            return x;
        }
        let (lo, hi) = (v.min.unwrap_or(f64::NEG_INFINITY), v.max.unwrap_or(f64::INFINITY));
        let c = x.clamp(lo, hi);
        if c != x {
            self.clamped(v, call, x, c);
            *status = Fmi2Status::Warning;
        }
        c
    }

    #[cold]
    fn clamped(&self, v: &VariableInfo, call: Call, x: f64, c: f64) {
        if self.logger.enabled(Known::Warning) {
            let (lo, hi) = (v.min.unwrap_or(f64::NEG_INFINITY), v.max.unwrap_or(f64::INFINITY));
            self.logger.log_known(
                Fmi2Status::Warning,
                Known::Warning,
                &format!(
                    "{}: value {x} for input '{}' is outside its range [{lo}, {hi}]: {c} is used",
                    call.name_in(self.logger.fmi()),
                    v.name
                ),
            );
        }
    }

    /// fmi2SetInteger, fmi3SetInt32 (`i32` values) and fmi3SetInt64 (`i64` values, each
    /// already checked to fit an `i32`).
    #[inline(always)]
    pub(crate) fn set_integer<T: IntValue>(&mut self, vrs: &[u32], values: &[T]) -> CallResult {
        // A master's every step: Integer inputs within their ranges, stored as they are (as
        // for fmi2SetReal: an input may be set in every phase the state machine let through).
        let index = &self.index;
        if vrs.iter().zip(values).all(|(&vr, &x)| index.takes_integer_input(vr, x.to_i32())) {
            for (&vr, &x) in vrs.iter().zip(values) {
                if !self.model.set_integer(vr, x.to_i32()) {
                    return Err(Self::model_refuses(vr));
                }
            }
            self.dirty |= !vrs.is_empty();
            return Ok(Fmi2Status::OK);
        }
        self.set_integer_checked(vrs, values)
    }

    /// [`Self::set_integer`] for values that are not all Integer inputs within their ranges
    /// (apart, as [`Self::set_real_checked`]).
    #[cold]
    #[inline(never)]
    fn set_integer_checked<T: IntValue>(&mut self, vrs: &[u32], values: &[T]) -> CallResult {
        let phase = self.phase;
        for (&vr, &x) in vrs.iter().zip(values) {
            let x = x.to_i32();
            // A variable settable now, by the table (an index, nothing built); else the checks
            // that say why not.
            let v = match self.index.get(vr) {
                Some(v)
                    if self.index.settable_as(vr, VarType::Integer, phase)
                        || self.index.settable_as(vr, VarType::Enumeration, phase) =>
                {
                    v
                }
                _ => self
                    .check_settable(vr, VarType::Integer)
                    .or_else(|_| self.check_settable(vr, VarType::Enumeration))?,
            };
            if v.causality != crate::Causality::Input {
                Self::check_range(v, f64::from(x))?;
            }
            if let Some(t) = v.declared_type
                && !t.items.iter().any(|i| i.1 == x)
            {
                return Self::no_item(v, t, x);
            }
        }
        let mut status = Fmi2Status::OK;
        for (&vr, &x) in vrs.iter().zip(values) {
            let x = self.clamp_input(vr, f64::from(x.to_i32()), Call::SetInteger, &mut status) as i32;
            if !self.model.set_integer(vr, x) {
                return Err(Self::model_refuses(vr));
            }
        }
        self.dirty |= !vrs.is_empty();
        Ok(status)
    }

    /// An Enumeration's value that is none of its items (FMI 2.0 section 2.2.3, FMI 3.0 section
    /// 2.4.7.6: its values are the items'), also where FMI 2.0 declares it an Integer.
    #[cold]
    fn no_item(v: &VariableInfo, t: &crate::decl::EnumType, x: i32) -> CallResult {
        error(format!("value {x} for '{}' is no item of its type {} ({})", v.name, t.name, t.listing()))
    }

    #[inline(always)]
    pub(crate) fn set_boolean<B: CBool>(&mut self, vrs: &[u32], values: &[B]) -> CallResult {
        let (index, phase) = (&self.index, self.phase);
        if !vrs.iter().all(|&vr| index.settable_as(vr, VarType::Boolean, phase)) {
            self.refuse_booleans(vrs)?;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if !self.model.set_boolean(vr, x.is_true()) {
                return Err(Self::model_refuses(vr));
            }
        }
        self.dirty |= !vrs.is_empty();
        Ok(Fmi2Status::OK)
    }

    /// The refusal of the first value reference that is no Boolean settable now (out of line,
    /// as [`Self::set_real_checked`]).
    #[cold]
    #[inline(never)]
    fn refuse_booleans(&self, vrs: &[u32]) -> CallResult<()> {
        for &vr in vrs {
            self.check_settable(vr, VarType::Boolean)?;
        }
        Ok(())
    }

    pub(crate) fn set_string(&mut self, vrs: &[u32], values: &[String]) -> CallResult {
        for &vr in vrs {
            self.check_settable(vr, VarType::String)?;
        }
        for (&vr, x) in vrs.iter().zip(values) {
            if !self.model.set_string(vr, x) {
                return discard(format!("value '{x}' for value reference {vr} is not accepted by the model"));
            }
        }
        self.dirty |= !vrs.is_empty();
        Ok(Fmi2Status::OK)
    }

    // --- stepping ---------------------------------------------------------------------------

    #[inline(always)]
    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> CallResult {
        // The checks of `check_step` as one expression, every part true for a step it accepts
        // (all the values finite: `<=` is its `!(>)`); a step that fails one takes them in
        // order, for the message. With h > 0, the rounding test holds only if t, h and t + h
        // are finite (an infinity or a NaN among them makes (t + h − t) − h a NaN or an
        // infinity), so it stands for the finiteness tests too.
        let end = t + h;
        let good = h > 0.0
            && ((end - t) - h).abs() <= STEP_ROUNDING * h
            && (t - self.time).abs() <= TIME_TOLERANCE * self.time.abs().max(1.0)
            && end <= self.stop_limit;
        if !good {
            self.check_step(t, h)?;
        }
        let mut log = ModelLog(&self.logger);
        match self.model.do_step(t, h, &mut log) {
            Ok(()) => {
                // Take the master's time, so that rounding does not accumulate here.
                self.time = t + h;
                self.dirty = false;
                Ok(Fmi2Status::OK)
            }
            Err(e) => {
                let failure = self.model_failure(e);
                if failure.status == Fmi2Status::Discard {
                    self.phase = Phase::StepFailed;
                }
                Err(failure)
            }
        }
    }

    fn set_stop_time(&mut self, stop: Option<f64>) {
        self.stop_time = stop;
        self.stop_limit = stop.map_or(f64::INFINITY, Self::stop_limit_of);
    }

    /// The latest end of a step the stop time `stop` allows: the test `check_step` makes.
    fn stop_limit_of(stop: f64) -> f64 {
        stop + TIME_TOLERANCE * stop.abs().max(1.0)
    }

    /// Why the step from `t` by `h` is refused: the first of the checks that fails.
    #[cold]
    #[inline(never)]
    fn check_step(&self, t: f64, h: f64) -> CallResult<()> {
        if !t.is_finite() || !h.is_finite() {
            return error(format!("non-finite communication point {t} or step size {h}"));
        }
        if h <= 0.0 {
            return error(format!("communication step size {h} is not positive"));
        }
        Self::check_step_advances(t, h)?;
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if (t - self.time).abs() > tol {
            return error(format!(
                "currentCommunicationPoint {t} does not match the instance's time {}",
                self.time
            ));
        }
        if let Some(stop) = self.stop_time
            && t + h > Self::stop_limit_of(stop) {
                return error(format!("the step to {} goes past the stop time {stop}", t + h));
            }
        Ok(())
    }

    /// A step whose end t + h is not finite, is t itself (h below the spacing of doubles at t),
    /// or is off from t by more than `STEP_ROUNDING` h, cannot advance the time by h: it would
    /// repeat a time stamp or integrate over another step than the master's.
    fn check_step_advances(t: f64, h: f64) -> CallResult<()> {
        let end = t + h;
        if !end.is_finite() {
            return error(format!("the step from t = {t} s by h = {h} s ends at {end}, not a finite time"));
        }
        let advanced = end - t;
        if advanced == 0.0 {
            return error(format!("the step h = {h} s cannot advance the time t = {t} s: t + h == t in double precision"));
        }
        if (advanced - h).abs() > STEP_ROUNDING * h {
            return error(format!(
                "the step h = {h} s cannot advance the time t = {t} s by h: in double precision t + h - t = {advanced} s"
            ));
        }
        Ok(())
    }

    pub(crate) fn last_successful_time(&self) -> f64 {
        self.time
    }

    pub(crate) fn terminated(&self) -> bool {
        self.terminated
    }

    // --- FMU state --------------------------------------------------------------------------

    pub(crate) fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            phase: self.phase,
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            dirty: self.dirty,
            terminated: self.terminated,
            model: self.model.clone(),
        }
    }

    pub(crate) fn restore(&mut self, s: &Snapshot<M>) {
        self.phase = s.phase;
        self.time = s.time;
        self.start_time = s.start_time;
        self.set_stop_time(s.stop_time);
        self.dirty = s.dirty;
        self.terminated = s.terminated;
        self.model = s.model.clone();
        self.error_cause = None;
    }

    pub(crate) fn serialize(&self, s: &Snapshot<M>) -> CallResult<Vec<u8>> {
        snapshot::encode(M::INFO.guid, s).or_else(error)
    }

    pub(crate) fn deserialize(&self, bytes: &[u8]) -> CallResult<Snapshot<M>> {
        let s: Snapshot<M> = snapshot::decode(M::INFO.guid, bytes).or_else(error)?;
        if s.phase == Phase::StartAndEnd || s.phase == Phase::StepInProgress {
            return error(format!("serialized FMU state is in phase {:?}, which cannot be restored", s.phase));
        }
        if s.stop_time.is_some_and(|t| !t.is_finite() || t < s.start_time) || s.time < s.start_time {
            return error(format!("serialized FMU state is invalid: time {} s outside its experiment (start {} s, stop {:?})", s.time, s.start_time, s.stop_time));
        }
        s.model.validate_restored().or_else(|e| error(format!("serialized FMU state is invalid: {e}")))?;
        // Whatever the model checks itself: every Real it reports is finite, every parameter
        // within its declared range (as fmi2Set* would have required); once initialized (before,
        // the outputs are not computed yet).
        let computed = !matches!(s.phase, Phase::Instantiated | Phase::InitializationMode);
        for v in M::INFO.variables.iter().filter(|_| computed) {
            let x = match v.ty {
                crate::VarType::Real => s.model.get_real(v.vr),
                crate::VarType::Integer | crate::VarType::Enumeration => s.model.get_integer(v.vr).map(f64::from),
                _ => None,
            };
            let Some(x) = x else { continue };
            if !x.is_finite() {
                return error(format!("serialized FMU state is invalid: {} = {x} is not finite", v.name));
            }
            let out_of_range = v.min.is_some_and(|lo| x < lo) || v.max.is_some_and(|hi| x > hi);
            if v.causality == crate::Causality::Parameter && out_of_range {
                return error(format!("serialized FMU state is invalid: parameter {} = {x} is outside [{:?}, {:?}]", v.name, v.min, v.max));
            }
        }
        Ok(s)
    }
}
