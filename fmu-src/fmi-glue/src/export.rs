//! The C entry points, generic over the model. [`export_fmu!`](crate::export_fmu) defines the
//! `fmi2*` symbols of a cdylib and forwards each to the function of the same name here.
//!
//! Every function here: catches unwinding (a panic is logged and returns `fmi2Fatal`), refuses
//! a NULL or foreign instance pointer, checks the state machine ("illegal call sequence"),
//! turns NULL arrays into errors (except `nvr == 0`), and logs every failure with the instance
//! name and the cause.

use crate::Model;
use crate::ffi::*;
use crate::instance::{CallResult, INSTANCE_MAGIC, Instance, error};
use crate::logger::{Known, Logger};
use crate::snapshot::Snapshot;
use crate::state::{Call, Phase};
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The text of a panic payload.
pub(crate) fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned())
}

/// Borrows the instance behind `c`, if it is one of ours.
///
/// # Safety
/// `c` must be NULL or a pointer returned by `fmi2Instantiate` of this model and not yet freed.
#[inline(always)]
pub(crate) unsafe fn instance<'a, M: Model>(c: Fmi2Component) -> Option<&'a mut Instance<M>> {
    if c.is_null() {
        return None;
    }
    // SAFETY: per the contract above, c points to a live Instance<M>.
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    (inst.magic == INSTANCE_MAGIC).then_some(inst)
}

#[cold]
fn illegal_call<M: Model>(inst: &mut Instance<M>, call: Call) -> Fmi2Status {
    let message = match (&inst.error_cause, inst.phase) {
        // (the phase Terminated also stands for the standard's error state: say which)
        (Some(cause), Phase::Terminated) => {
            let fmi = inst.logger.fmi();
            let free = if fmi == crate::Fmi::V2 { "fmi2FreeInstance" } else { "fmi3FreeInstance" };
            format!(
                "illegal call sequence: the instance is in error since an earlier call: {cause} (only the getters, \
                 {}, {} and {free} remain)",
                Call::SetFMUstate.name_in(fmi),
                Call::Reset.name_in(fmi)
            )
        }
        (_, phase) => format!("illegal call sequence: not allowed in phase {phase:?}"),
    };
    inst.fail(call, crate::instance::Failure { status: Fmi2Status::Error, message })
}

/// Runs `body` for the instance behind `c` as the FMI function `call`.
///
/// # Safety
/// As [`instance`]; `body` must uphold the safety of the raw pointers it captured.
///
/// Inlined into every entry point, so that `call` is a constant there: the state check is one
/// AND with a constant mask.
#[inline(always)]
pub(crate) unsafe fn with_instance<M: Model>(
    c: Fmi2Component,
    call: Call,
    body: impl FnOnce(&mut Instance<M>) -> CallResult,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    let Some(inst) = (unsafe { instance::<M>(c) }) else {
        return Fmi2Status::Error;
    };
    if inst.logger.enabled(Known::Calls) {
        log_call(inst, call);
    }
    checked(inst, call, body)
}

/// [`with_instance`] for an entry point called several times a step: its arguments `args`
/// handed by value to `body`, which captures nothing, so that the call's log (category
/// `logCalls`) out of line takes them along, where with [`with_instance`] they are kept
/// across the log call in callee-saved registers, saved and restored on every call.
///
/// # Safety
/// As [`with_instance`].
#[inline(always)]
pub(crate) unsafe fn with_args<M: Model, A: Copy>(
    c: Fmi2Component,
    call: Call,
    args: A,
    body: impl FnOnce(&mut Instance<M>, A) -> CallResult,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    let Some(inst) = (unsafe { instance::<M>(c) }) else {
        return Fmi2Status::Error;
    };
    if inst.logger.enabled(Known::Calls) {
        // (a copy made here, handed by its address: the one the good path reads stays in
        // registers, not stored at the entry for this branch)
        return logged(inst, std::hint::black_box(call), std::hint::black_box(args), body);
    }
    checked(inst, call, move |inst| body(inst, args))
}

/// [`with_args`] with the call logged first.
#[cold]
#[inline(never)]
fn logged<M: Model, A: Copy>(
    inst: &mut Instance<M>,
    call: Call,
    args: A,
    body: impl FnOnce(&mut Instance<M>, A) -> CallResult,
) -> Fmi2Status {
    log_call(inst, call);
    checked(inst, call, move |inst| body(inst, args))
}

/// [`with_instance`] after the instance's check and the call's log: the call sequence's check,
/// then `body` inside the panic guard.
#[inline(always)]
fn checked<M: Model>(inst: &mut Instance<M>, call: Call, body: impl FnOnce(&mut Instance<M>) -> CallResult) -> Fmi2Status {
    if !call.allowed_in(inst.phase) {
        return illegal_call(inst, call);
    }
    // The body's failure is turned into its status inside the guarded closure, so that what
    // leaves it is the status alone (no `CallResult` carried out of the unwinding frame and
    // matched again on every call).
    let inst: *mut Instance<M> = inst;
    let guarded = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `inst` is the live instance borrowed above; nothing else holds it.
        let inst = unsafe { &mut *inst };
        match body(&mut *inst) {
            Ok(status) => status,
            Err(failure) => inst.fail(call, failure),
        }
    }));
    match guarded {
        Ok(status) => status,
        // SAFETY: as above; the closure's borrow ended with its unwinding.
        Err(payload) => panicked(unsafe { &mut *inst }, call, payload),
    }
}

/// The call's name in the category `logCalls` (apart: the name is looked up only when the
/// category is on).
#[cold]
#[inline(never)]
fn log_call<M: Model>(inst: &Instance<M>, call: Call) {
    inst.logger.log_known(Fmi2Status::OK, Known::Calls, call.name_in(inst.logger.fmi()));
}

/// A panic caught in an entry point: logged, `fmi2Fatal`.
#[cold]
#[inline(never)]
fn panicked<M: Model>(inst: &mut Instance<M>, call: Call, payload: Box<dyn std::any::Any + Send>) -> Fmi2Status {
    inst.fail(call, crate::instance::Failure {
        status: Fmi2Status::Fatal,
        message: format!("internal error (panic): {}", panic_text(payload.as_ref())),
    })
}

#[cold]
fn null_array<T>(what: &str, n: usize) -> CallResult<T> {
    error(format!("{what} is NULL with {n} elements"))
}

/// A C array as a slice; NULL is allowed only for `n == 0`.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` readable elements.
#[inline(always)]
pub(crate) unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> CallResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return null_array(what, n);
    }
    // SAFETY: contract above.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// # Safety
/// A non-NULL `ptr` must point to `n` writable elements.
#[inline(always)]
pub(crate) unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> CallResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return null_array(what, n);
    }
    // SAFETY: contract above.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

/// # Safety
/// A non-NULL `s` must be a NUL-terminated string.
pub(crate) unsafe fn string(s: Fmi2String, what: &str) -> CallResult<String> {
    if s.is_null() {
        return error(format!("{what} is NULL"));
    }
    // SAFETY: contract above.
    let c = unsafe { CStr::from_ptr(s) };
    c.to_str().map(str::to_owned).or_else(|_| error(format!("{what} is not valid UTF-8")))
}

/// `fmi2GetTypesPlatform`: `"default"` (the types of [`crate::ffi`]).
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// The name of the function every FMU of this glue exports beside the FMI ones, for a packager
/// to read the model description from the binary (see [`model_description`]).
pub const DESCRIPTION_SYMBOL: &str = "fmi_glue_model_description";

/// The model description of `M` for FMI version `fmi_version` (2 or 3), generated from its
/// declaration: copies at most `capacity` bytes of the UTF-8 text into `buffer` (which may be
/// NULL when `capacity` is 0) and returns the text's length, 0 for a version not provided. A
/// packager calls it twice: for the length, then for the text.
///
/// # Safety
/// `buffer` must be NULL or valid for `capacity` bytes of writes.
pub unsafe fn model_description<M: Model>(fmi_version: u32, buffer: *mut u8, capacity: usize) -> usize {
    let text = std::panic::catch_unwind(|| match fmi_version {
        2 => Some(crate::describe::fmi2(M::INFO)),
        3 => Some(crate::describe::fmi3(M::INFO)),
        _ => None,
    });
    let Ok(Some(text)) = text else { return 0 };
    if !buffer.is_null() {
        let n = text.len().min(capacity);
        // SAFETY: the caller gives `capacity` writable bytes at `buffer`; n <= capacity.
        unsafe { std::ptr::copy_nonoverlapping(text.as_ptr(), buffer, n) };
    }
    text.len()
}

/// `fmi2Instantiate`.
///
/// # Safety
/// Pointer arguments must be NULL or valid as the FMI standard requires.
pub unsafe fn instantiate<M: Model>(
    instance_name: Fmi2String,
    fmu_type: Fmi2Type,
    guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL, points to the importer's callback struct (copied here).
        let functions = unsafe { *functions };
        let logger = |name: &str, on: bool| {
            Logger::new(functions.logger, functions.component_environment, name, M::INFO.log_categories, on)
        };
        let refusal = (fmu_type != FMI2_CO_SIMULATION).then(|| {
            format!("fmuType {fmu_type} requested; {} is a Co-Simulation FMU only", M::INFO.model_identifier)
        });
        let resources = || {
            if resource_location.is_null() {
                return Ok(None);
            }
            // SAFETY: NUL-terminated per FMI.
            let uri = unsafe { string(resource_location, "fmuResourceLocation") }.map_err(|f| f.message)?;
            crate::resource::uri_to_path(&uri).map(Some)
        };
        // SAFETY: forwarded contract.
        unsafe {
            create_instance::<M>(
                "fmi2Instantiate",
                instance_name,
                logger,
                logging_on != FMI2_FALSE,
                refusal,
                (guid, "fmuGUID"),
                resources,
            )
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// What `fmi2Instantiate` and `fmi3InstantiateCoSimulation` have in common: the instance name
/// (NULL or empty refused), a refusal particular to the version, the GUID or instantiation
/// token (`token`: the pointer and its name in the standard), the resources folder; each
/// failure logged through `logger(instance name, logging on)` with the function's name.
///
/// # Safety
/// `instance_name` and `token.0` must be NULL or NUL-terminated strings.
pub(crate) unsafe fn create_instance<M: Model>(
    function: &str,
    instance_name: Fmi2String,
    logger: impl Fn(&str, bool) -> Logger,
    logging_on: bool,
    refusal: Option<String>,
    token: (Fmi2String, &str),
    resources: impl FnOnce() -> Result<Option<std::path::PathBuf>, String>,
) -> Fmi2Component {
    let name = if instance_name.is_null() {
        None
    } else {
        // SAFETY: NUL-terminated per FMI.
        unsafe { CStr::from_ptr(instance_name) }.to_str().ok().map(str::to_owned)
    };
    let log = logger(name.as_deref().filter(|n| !n.is_empty()).unwrap_or(M::INFO.model_identifier), logging_on);
    let fail = |message: String| {
        log.error(&format!("{function}: {message}"));
        std::ptr::null_mut()
    };
    match name.as_deref() {
        None => return fail("instanceName is NULL or not UTF-8".into()),
        Some("") => return fail("instanceName is empty".into()),
        Some(_) => {}
    }
    if let Some(why) = refusal {
        return fail(why);
    }
    let (token, what) = token;
    // SAFETY: NUL-terminated per FMI.
    match unsafe { string(token, what) } {
        Err(f) => return fail(f.message),
        Ok(g) if g != M::INFO.guid => {
            return fail(format!(
                "{what} '{g}' does not match this FMU's '{}': the model description and the binary do not belong together",
                M::INFO.guid
            ));
        }
        Ok(_) => {}
    }
    let resources = match resources() {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    match Instance::<M>::new(log, resources) {
        Ok(inst) => Box::into_raw(Box::new(inst)) as Fmi2Component,
        Err(e) => {
            // The logger moved into the failed attempt: make a new one to report.
            logger(name.as_deref().unwrap_or_default(), true).error(&format!("{function}: {e}"));
            std::ptr::null_mut()
        }
    }
}

/// `fmi2FreeInstance`: allowed in every phase; also frees the FMU states still held.
///
/// # Safety
/// `c` must be NULL or an instance of this model not yet freed.
pub unsafe fn free_instance<M: Model>(c: Fmi2Component) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: forwarded contract.
        if let Some(inst) = unsafe { instance::<M>(c) } {
            for addr in inst.fmu_states.drain() {
                // SAFETY: every address in the set came from Box::into_raw of a Snapshot<M>.
                drop(unsafe { Box::from_raw(addr as *mut Snapshot<M>) });
            }
            inst.magic = 0;
            // SAFETY: c came from Box::into_raw in instantiate.
            drop(unsafe { Box::from_raw(c as *mut Instance<M>) });
        }
    }));
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `categories` must hold `n` strings if non-NULL.
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetDebugLogging, |inst| {
            let names = slice(categories, n, "categories")?
                .iter()
                .map(|&s| string(s, "a category"))
                .collect::<CallResult<Vec<_>>>()?;
            inst.set_debug_logging(logging_on != FMI2_FALSE, &names)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed.
pub unsafe fn setup_experiment<M: Model>(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    let stop = (stop_time_defined != FMI2_FALSE).then_some(stop_time);
    // SAFETY: forwarded contract.
    unsafe { with_instance::<M>(c, Call::SetupExperiment, |inst| inst.setup_experiment(start_time, stop)) }
}

macro_rules! simple_call {
    ($(#[$doc:meta])* $fn:ident, $call:ident, $method:ident) => {
        $(#[$doc])*
        /// # Safety
        /// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed.
        pub unsafe fn $fn<M: Model>(c: Fmi2Component) -> Fmi2Status {
            // SAFETY: forwarded contract.
            unsafe { with_instance::<M>(c, Call::$call, |inst| inst.$method()) }
        }
    };
}

simple_call!(enter_initialization_mode, EnterInitializationMode, enter_initialization_mode);
simple_call!(exit_initialization_mode, ExitInitializationMode, exit_initialization_mode);
simple_call!(terminate, Terminate, terminate);
simple_call!(reset, Reset, reset);

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_real<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *mut f64) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetReal, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            inst.get_real(vrs, out, false)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_integer<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *mut Fmi2Integer) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetInteger, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            inst.get_integer(vrs, out)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_boolean<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *mut Fmi2Boolean) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetBoolean, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            inst.get_boolean(vrs, out)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_string<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *mut Fmi2String) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetString, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            let ptrs = inst.get_string(vrs)?;
            out.copy_from_slice(&ptrs);
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_real<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *const f64) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetReal, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            inst.set_real(vrs, values, false)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_integer<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *const Fmi2Integer) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetInteger, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            inst.set_integer(vrs, values)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_boolean<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *const Fmi2Boolean) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetBoolean, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?;
            inst.set_boolean(vrs, values)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_string<M: Model>(c: Fmi2Component, vr: *const u32, nvr: usize, value: *const Fmi2String) -> Fmi2Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetString, |inst| {
            let vrs = slice(vr, nvr, "vr")?;
            let values = slice(value, nvr, "value")?
                .iter()
                .map(|&s| string(s, "a string value"))
                .collect::<CallResult<Vec<_>>>()?;
            inst.set_string(vrs, &values)
        })
    }
}

/// Resolves an FMU state pointer handed out by this instance.
pub(crate) fn own_state<M: Model>(inst: &Instance<M>, state: Fmi2FMUstate) -> CallResult<*mut Snapshot<M>> {
    if state.is_null() {
        return error("FMUstate is NULL");
    }
    if !inst.fmu_states.contains(&(state as usize)) {
        return error("FMUstate was not created by this instance (or was already freed)");
    }
    Ok(state as *mut Snapshot<M>)
}

/// Stores `snapshot` in `*state`: into the existing state if it is ours, else in a new one.
fn store_state<M: Model>(inst: &mut Instance<M>, state: &mut Fmi2FMUstate, snapshot: Snapshot<M>) -> CallResult {
    if state.is_null() {
        let ptr = Box::into_raw(Box::new(snapshot));
        inst.fmu_states.insert(ptr as usize);
        *state = ptr as Fmi2FMUstate;
    } else {
        let ptr = own_state(inst, *state)?;
        // SAFETY: ptr is one of our live boxed snapshots.
        unsafe { *ptr = snapshot };
    }
    Ok(Fmi2Status::OK)
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `state` must be NULL or point to an `fmi2FMUstate`.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FMUstate) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::GetFMUstate, |inst| {
            let slot = state.as_mut().ok_or(()).or_else(|_| error("FMUstate* is NULL"))?;
            let snapshot = inst.snapshot();
            store_state(inst, slot, snapshot)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed.
pub unsafe fn set_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FMUstate) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::SetFMUstate, |inst| {
            let ptr = own_state(inst, state)?;
            // SAFETY: ptr is one of our live boxed snapshots.
            let snapshot = (*ptr).clone();
            inst.restore(&snapshot);
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `state` must be NULL or point to an `fmi2FMUstate`.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FMUstate) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::FreeFMUstate, |inst| {
            let Some(slot) = state.as_mut() else { return Ok(Fmi2Status::OK) };
            if slot.is_null() {
                return Ok(Fmi2Status::OK);
            }
            let ptr = own_state(inst, *slot)?;
            inst.fmu_states.remove(&(ptr as usize));
            drop(Box::from_raw(ptr));
            *slot = std::ptr::null_mut();
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `size` must be NULL or writable.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: Fmi2Component, state: Fmi2FMUstate, size: *mut usize) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::SerializedFMUstateSize, |inst| {
            let ptr = own_state(inst, state)?;
            let out = size.as_mut().ok_or(()).or_else(|_| error("size is NULL"))?;
            *out = inst.serialize(&*ptr)?.len();
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `bytes` must hold `size` writable bytes if non-NULL.
pub unsafe fn serialize_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FMUstate, bytes: *mut Fmi2Byte, size: usize) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::SerializeFMUstate, |inst| {
            let ptr = own_state(inst, state)?;
            let data = inst.serialize(&*ptr)?;
            if size < data.len() {
                return error(format!("the buffer has {size} bytes, the state needs {}", data.len()));
            }
            let out = slice_mut(bytes as *mut u8, data.len(), "serializedState")?;
            out.copy_from_slice(&data);
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `bytes` must hold `size` readable bytes if non-NULL; `state` must be
/// NULL or point to an `fmi2FMUstate`.
pub unsafe fn deserialize_fmu_state<M: Model>(c: Fmi2Component, bytes: *const Fmi2Byte, size: usize, state: *mut Fmi2FMUstate) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::DeSerializeFMUstate, |inst| {
            let data = slice(bytes as *const u8, size, "serializedState")?;
            let slot = state.as_mut().ok_or(()).or_else(|_| error("FMUstate* is NULL"))?;
            let snapshot = inst.deserialize(data)?;
            store_state(inst, slot, snapshot)
        })
    }
}

/// A function these FMUs do not provide: `fmi2Error` with the message `$why` (an expression
/// that may name the model `M`), through the same checks and failure path as every call.
macro_rules! unsupported {
    ($fn:ident, $call:ident, $why:expr, ($($arg:ident : $ty:ty),*)) => {
        /// Not provided by this project's FMUs: `fmi2Error`, with the reason logged.
        ///
        /// # Safety
        /// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed.
        pub unsafe fn $fn<M: Model>(c: Fmi2Component, $(_: $ty),*) -> Fmi2Status {
            // SAFETY: forwarded contract.
            unsafe { with_instance::<M>(c, Call::$call, |_| error($why)) }
        }
    };
}

unsupported!(get_directional_derivative, GetDirectionalDerivative,
    "not supported: providesDirectionalDerivative is false",
    (a: *const u32, b: usize, d: *const u32, e: usize, f: *const f64, g: *mut f64));
unsupported!(set_real_input_derivatives, SetRealInputDerivatives,
    "not supported: canInterpolateInputs is false",
    (a: *const u32, b: usize, d: *const Fmi2Integer, e: *const f64));
unsupported!(get_real_output_derivatives, GetRealOutputDerivatives,
    "not supported: maxOutputDerivativeOrder is 0",
    (a: *const u32, b: usize, d: *const Fmi2Integer, e: *mut f64));

/// Why a Model Exchange function is refused: the model description declares Co-Simulation only
/// (and fmi2Instantiate refuses fmi2ModelExchange), so no instance is ever in a Model Exchange
/// mode.
#[cold]
pub(crate) fn co_simulation_only<M: Model>() -> String {
    format!(
        "not supported: {} is a Co-Simulation-only FMU (its model description has no ModelExchange element)",
        M::INFO.model_identifier
    )
}

unsupported!(enter_event_mode, EnterEventMode, co_simulation_only::<M>(), ());
unsupported!(new_discrete_states, NewDiscreteStates, co_simulation_only::<M>(), (a: *mut Fmi2EventInfo));
unsupported!(enter_continuous_time_mode, EnterContinuousTimeMode, co_simulation_only::<M>(), ());
unsupported!(completed_integrator_step, CompletedIntegratorStep, co_simulation_only::<M>(),
    (a: Fmi2Boolean, b: *mut Fmi2Boolean, d: *mut Fmi2Boolean));
unsupported!(set_time, SetTime, co_simulation_only::<M>(), (a: f64));
unsupported!(set_continuous_states, SetContinuousStates, co_simulation_only::<M>(), (a: *const f64, b: usize));
unsupported!(get_derivatives, GetDerivatives, co_simulation_only::<M>(), (a: *mut f64, b: usize));
unsupported!(get_event_indicators, GetEventIndicators, co_simulation_only::<M>(), (a: *mut f64, b: usize));
unsupported!(get_continuous_states, GetContinuousStates, co_simulation_only::<M>(), (a: *mut f64, b: usize));
unsupported!(get_nominals_of_continuous_states, GetNominalsOfContinuousStates, co_simulation_only::<M>(),
    (a: *mut f64, b: usize));

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed.
pub unsafe fn do_step<M: Model>(c: Fmi2Component, t: f64, h: f64, _no_set_fmu_state_prior: Fmi2Boolean) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { with_instance::<M>(c, Call::DoStep, |inst| inst.do_step(t, h)) }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed. Steps are never asynchronous here, so this is always an illegal call.
pub unsafe fn cancel_step<M: Model>(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { with_instance::<M>(c, Call::CancelStep, |_| error("no step is in progress")) }
}

/// The Co-Simulation status functions. FMI 2.0 (section 4.2.3): a status the slave cannot
/// provide is answered with `fmi2Discard`.
///
/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `value` must be NULL or writable.
pub unsafe fn get_status<M: Model>(c: Fmi2Component, _kind: Fmi2StatusKind, _value: *mut Fmi2Status) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::GetStatus, |inst| {
            inst.logger.log_known(Fmi2Status::Discard, Known::Discard,
                "fmi2GetStatus: not available: fmi2DoStep never returns fmi2Pending (canRunAsynchronuously is false)");
            Ok(Fmi2Status::Discard)
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `value` must be NULL or writable.
pub unsafe fn get_real_status<M: Model>(c: Fmi2Component, kind: Fmi2StatusKind, value: *mut f64) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::GetRealStatus, |inst| {
            let out = value.as_mut().ok_or(()).or_else(|_| error("value is NULL"))?;
            if kind == FMI2_LAST_SUCCESSFUL_TIME {
                *out = inst.last_successful_time();
                Ok(Fmi2Status::OK)
            } else {
                Ok(Fmi2Status::Discard)
            }
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `value` must be NULL or writable.
pub unsafe fn get_integer_status<M: Model>(c: Fmi2Component, _kind: Fmi2StatusKind, _value: *mut Fmi2Integer) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { with_instance::<M>(c, Call::GetIntegerStatus, |_| Ok(Fmi2Status::Discard)) }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `value` must be NULL or writable.
pub unsafe fn get_boolean_status<M: Model>(c: Fmi2Component, kind: Fmi2StatusKind, value: *mut Fmi2Boolean) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::GetBooleanStatus, |inst| {
            let out = value.as_mut().ok_or(()).or_else(|_| error("value is NULL"))?;
            if kind == FMI2_TERMINATED {
                *out = if inst.terminated() { FMI2_TRUE } else { FMI2_FALSE };
                Ok(Fmi2Status::OK)
            } else {
                Ok(Fmi2Status::Discard)
            }
        })
    }
}

/// # Safety
/// `c` must be NULL or a pointer [`instantiate`] returned for `M`, not yet freed; `value` must be NULL or writable.
pub unsafe fn get_string_status<M: Model>(c: Fmi2Component, _kind: Fmi2StatusKind, _value: *mut Fmi2String) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { with_instance::<M>(c, Call::GetStringStatus, |_| Ok(Fmi2Status::Discard)) }
}

/// The phase of an instance (for tests of the glue).
///
/// # Safety
/// `c` must be NULL or a live instance of `M`.
pub unsafe fn phase_of<M: Model>(c: Fmi2Component) -> Option<Phase> {
    // SAFETY: forwarded contract.
    unsafe { instance::<M>(c) }.map(|i| i.phase)
}

/// Why an instance is in the standard's error state: the message of the call that put it
/// there (for tests of the glue).
///
/// # Safety
/// `c` must be NULL or a live instance of `M`.
pub unsafe fn error_cause_of<M: Model>(c: Fmi2Component) -> Option<String> {
    // SAFETY: forwarded contract.
    unsafe { instance::<M>(c) }.and_then(|i| i.error_cause.clone())
}

/// Defines every function of `fmi2Functions.h` in a cdylib for `$model`, with the exact C names
/// and signatures of the header: the common and Co-Simulation ones, and the Model Exchange ones,
/// which answer `fmi2Error` (the FMUs are Co-Simulation only) but let an importer that resolves
/// every function of the header load the library. Beside them, every function of
/// `fmi3Functions.h` ([`crate::export3`]): one binary is both the FMI 2.0 and the FMI 3.0 FMU.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use $crate::export as x;
            use $crate::ffi::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char { x::get_types_platform() }
            /// The model description, generated from the declaration (see `export::model_description`).
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi_glue_model_description(fmi_version: u32, buffer: *mut u8, capacity: usize) -> usize {
                unsafe { x::model_description::<M>(fmi_version, buffer, capacity) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char { x::get_version() }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(c: Fmi2Component, on: Fmi2Boolean, n: usize, cats: *const Fmi2String) -> Fmi2Status {
                unsafe { x::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(name: Fmi2String, ty: Fmi2Type, guid: Fmi2String, res: Fmi2String,
                f: *const Fmi2CallbackFunctions, visible: Fmi2Boolean, logging_on: Fmi2Boolean) -> Fmi2Component {
                unsafe { x::instantiate::<M>(name, ty, guid, res, f, visible, logging_on) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) { unsafe { x::free_instance::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(c: Fmi2Component, tol_def: Fmi2Boolean, tol: f64, start: f64, stop_def: Fmi2Boolean, stop: f64) -> Fmi2Status {
                unsafe { x::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status { unsafe { x::enter_initialization_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status { unsafe { x::exit_initialization_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status { unsafe { x::terminate::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status { unsafe { x::reset::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Real) -> Fmi2Status { unsafe { x::get_real::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Integer) -> Fmi2Status { unsafe { x::get_integer::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Boolean) -> Fmi2Status { unsafe { x::get_boolean::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2String) -> Fmi2Status { unsafe { x::get_string::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Real) -> Fmi2Status { unsafe { x::set_real::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Integer) -> Fmi2Status { unsafe { x::set_integer::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2Boolean) -> Fmi2Status { unsafe { x::set_boolean::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *const Fmi2String) -> Fmi2Status { unsafe { x::set_string::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, s: *mut Fmi2FMUstate) -> Fmi2Status { unsafe { x::get_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, s: Fmi2FMUstate) -> Fmi2Status { unsafe { x::set_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, s: *mut Fmi2FMUstate) -> Fmi2Status { unsafe { x::free_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Fmi2Component, s: Fmi2FMUstate, size: *mut usize) -> Fmi2Status { unsafe { x::serialized_fmu_state_size::<M>(c, s, size) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(c: Fmi2Component, s: Fmi2FMUstate, b: *mut Fmi2Byte, size: usize) -> Fmi2Status { unsafe { x::serialize_fmu_state::<M>(c, s, b, size) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: Fmi2Component, b: *const Fmi2Byte, size: usize, s: *mut Fmi2FMUstate) -> Fmi2Status { unsafe { x::deserialize_fmu_state::<M>(c, b, size, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: Fmi2Component, u: *const Fmi2ValueReference, nu: usize, z: *const Fmi2ValueReference, nz: usize, dv: *const Fmi2Real, dz: *mut Fmi2Real) -> Fmi2Status {
                unsafe { x::get_directional_derivative::<M>(c, u, nu, z, nz, dv, dz) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, order: *const Fmi2Integer, v: *const Fmi2Real) -> Fmi2Status {
                unsafe { x::set_real_input_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, order: *const Fmi2Integer, v: *mut Fmi2Real) -> Fmi2Status {
                unsafe { x::get_real_output_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(c: Fmi2Component, t: Fmi2Real, h: Fmi2Real, no_prior: Fmi2Boolean) -> Fmi2Status { unsafe { x::do_step::<M>(c, t, h, no_prior) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status { unsafe { x::cancel_step::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, k: Fmi2StatusKind, v: *mut Fmi2Status) -> Fmi2Status { unsafe { x::get_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, k: Fmi2StatusKind, v: *mut Fmi2Real) -> Fmi2Status { unsafe { x::get_real_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, k: Fmi2StatusKind, v: *mut Fmi2Integer) -> Fmi2Status { unsafe { x::get_integer_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, k: Fmi2StatusKind, v: *mut Fmi2Boolean) -> Fmi2Status { unsafe { x::get_boolean_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status { unsafe { x::enter_event_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(c: Fmi2Component, info: *mut Fmi2EventInfo) -> Fmi2Status { unsafe { x::new_discrete_states::<M>(c, info) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status { unsafe { x::enter_continuous_time_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(c: Fmi2Component, no_prior: Fmi2Boolean, enter_event_mode: *mut Fmi2Boolean, terminate: *mut Fmi2Boolean) -> Fmi2Status {
                unsafe { x::completed_integrator_step::<M>(c, no_prior, enter_event_mode, terminate) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetTime(c: Fmi2Component, t: Fmi2Real) -> Fmi2Status { unsafe { x::set_time::<M>(c, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetContinuousStates(c: Fmi2Component, xs: *const Fmi2Real, nx: usize) -> Fmi2Status { unsafe { x::set_continuous_states::<M>(c, xs, nx) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDerivatives(c: Fmi2Component, dx: *mut Fmi2Real, nx: usize) -> Fmi2Status { unsafe { x::get_derivatives::<M>(c, dx, nx) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetEventIndicators(c: Fmi2Component, z: *mut Fmi2Real, ni: usize) -> Fmi2Status { unsafe { x::get_event_indicators::<M>(c, z, ni) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetContinuousStates(c: Fmi2Component, xs: *mut Fmi2Real, nx: usize) -> Fmi2Status { unsafe { x::get_continuous_states::<M>(c, xs, nx) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: Fmi2Component, nominal: *mut Fmi2Real, nx: usize) -> Fmi2Status {
                unsafe { x::get_nominals_of_continuous_states::<M>(c, nominal, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, k: Fmi2StatusKind, v: *mut Fmi2String) -> Fmi2Status { unsafe { x::get_string_status::<M>(c, k, v) } }
        }
        $crate::export_fmi3!($model);
    };
}

#[cfg(test)]
mod tests {
    use super::panic_text;

    /// The log's "internal error (panic): …" names what the model said: a literal, a formatted
    /// message, or "unknown panic" for a payload that is no text.
    #[test]
    fn a_panic_is_logged_with_its_message() {
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {})); // these panics are expected: keep the output quiet
        let literal = std::panic::catch_unwind(|| panic!("unlucky input")).unwrap_err();
        let formatted = std::panic::catch_unwind(|| panic!("x = {} would pass {}", 101, 100)).unwrap_err();
        let other = std::panic::catch_unwind(|| std::panic::panic_any(42_i32)).unwrap_err();
        std::panic::set_hook(hook);
        assert_eq!(panic_text(literal.as_ref()), "unlucky input");
        assert_eq!(panic_text(formatted.as_ref()), "x = 101 would pass 100");
        assert_eq!(panic_text(other.as_ref()), "unknown panic");
    }
}
