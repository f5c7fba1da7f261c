//! The FMI 3.0 Co-Simulation entry points, generic over the model: what differs from FMI 2.0,
//! on the same [`Instance`](crate::Instance) and state machine ([`crate::state`]). [`export_fmu!`](crate::export_fmu)
//! defines the `fmi3*` symbols beside the `fmi2*` ones in the same library.
//!
//! The differences (FMI 3.0, chapters 2 and 4): instantiation by kind (only Co-Simulation
//! here, without event mode), a resources *path*; `fmi3EnterInitializationMode` takes the
//! experiment (no `fmi3SetupExperiment`); typed get/set with a count of values (`nValues`,
//! equal to the count of value references since every variable is a scalar); `fmi3DoStep`
//! reports through its output arguments; after `fmi3Discard` without a termination request
//! the instance stays in Step Mode (FMI 3.0 has no "step failed" state); the independent
//! variable `time` is in the model description. The calls FMI 2.0 has too (terminate, reset,
//! FMU state, logging) are [`crate::export`]'s, unchanged.

use crate::{Model, VarType};
use crate::export::{self as x, co_simulation_only, create_instance, slice, string, with_instance};
use crate::ffi::Fmi2Status;
use crate::ffi3::*;
use crate::instance::{CallResult, error, type_name};
use crate::logger::Logger;
use crate::state::{Call, Phase};
use std::ffi::c_char;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi3GetVersion`: `"3.0"`.
pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
/// See [`crate::export::set_debug_logging`].
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    n: usize,
    categories: *const Fmi3String,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { x::set_debug_logging::<M>(c, i32::from(logging_on != FMI3_FALSE), n, categories) }
}

/// Reports through `log` (if any) why an instantiate function of another interface type is
/// refused, and returns NULL.
fn refuse_kind<M: Model>(
    function: &str,
    name: Fmi3String,
    environment: Fmi3InstanceEnvironment,
    log: Fmi3LogMessageCallback,
    kind: &str,
) -> Fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let name = if name.is_null() {
            M::INFO.model_identifier.to_owned()
        } else {
            // SAFETY: NUL-terminated per FMI.
            unsafe { std::ffi::CStr::from_ptr(name) }.to_string_lossy().into_owned()
        };
        Logger::fmi3(log, environment, &name, M::INFO.log_categories, true).error(&format!(
            "{function}: not supported: {} is a Co-Simulation FMU only (its model description has no {kind} element)",
            M::INFO.model_identifier
        ));
    }));
    std::ptr::null_mut()
}

/// `fmi3InstantiateModelExchange`: refused (NULL), with the reason logged.
///
/// # Safety
/// `name` must be NULL or NUL-terminated; `log` a valid callback or NULL.
pub unsafe fn instantiate_model_exchange<M: Model>(
    name: Fmi3String,
    environment: Fmi3InstanceEnvironment,
    log: Fmi3LogMessageCallback,
) -> Fmi3Instance {
    refuse_kind::<M>("fmi3InstantiateModelExchange", name, environment, log, "ModelExchange")
}

/// `fmi3InstantiateScheduledExecution`: refused (NULL), with the reason logged.
///
/// # Safety
/// As [`instantiate_model_exchange`].
pub unsafe fn instantiate_scheduled_execution<M: Model>(
    name: Fmi3String,
    environment: Fmi3InstanceEnvironment,
    log: Fmi3LogMessageCallback,
) -> Fmi3Instance {
    refuse_kind::<M>("fmi3InstantiateScheduledExecution", name, environment, log, "ScheduledExecution")
}

/// `fmi3InstantiateCoSimulation`. Event mode is refused (`hasEventMode` is false), as are
/// intermediate variables (`providesIntermediateUpdate` is false); `earlyReturnAllowed` is
/// ignored: these FMUs never return early (`canReturnEarlyAfterIntermediateUpdate` is false).
///
/// # Safety
/// Pointer arguments must be NULL or valid as the FMI standard requires.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    environment: Fmi3InstanceEnvironment,
    log: Fmi3LogMessageCallback,
    _intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let logger =
            |name: &str, on: bool| Logger::fmi3(log, environment, name, M::INFO.log_categories, on);
        let refusal = if event_mode_used != FMI3_FALSE {
            Some("eventModeUsed is true, but this FMU has no event mode (hasEventMode=\"false\")".to_owned())
        } else if n_required_intermediate_variables > 0 {
            Some(format!(
                "{n_required_intermediate_variables} required intermediate variables: this FMU provides no intermediate update"
            ))
        } else {
            None
        };
        // FMI 3.0 passes a file system path (with a trailing separator), not a URI; NULL or
        // empty when there is no resources folder.
        let resources = || {
            if resource_path.is_null() {
                return Ok(None);
            }
            // SAFETY: NUL-terminated per FMI.
            let path = unsafe { string(resource_path, "resourcePath") }.map_err(|f| f.message)?;
            Ok((!path.is_empty()).then(|| std::path::PathBuf::from(path)))
        };
        // SAFETY: forwarded contract.
        unsafe {
            create_instance::<M>(
                "fmi3InstantiateCoSimulation",
                instance_name,
                logger,
                logging_on != FMI3_FALSE,
                refusal,
                (instantiation_token, "instantiationToken"),
                resources,
            )
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi3EnterInitializationMode`: the experiment (`fmi2SetupExperiment`'s checks) and the
/// entry into initialization mode, in one call.
///
/// # Safety
/// See `export::with_instance` (the checks every call makes).
pub unsafe fn enter_initialization_mode<M: Model>(
    c: Fmi3Instance,
    _tolerance_defined: Fmi3Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi3Boolean,
    stop_time: f64,
) -> Fmi3Status {
    let stop = (stop_time_defined != FMI3_FALSE).then_some(stop_time);
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::EnterInitializationMode, |inst| {
            inst.setup_experiment(start_time, stop)?;
            inst.enter_initialization_mode()
        })
    }
}

/// Every variable here is a scalar: `nValues` must equal `nValueReferences`.
fn scalars(nvr: usize, n_values: usize) -> CallResult<()> {
    if nvr != n_values {
        return error(format!(
            "nValues = {n_values} for nValueReferences = {nvr}: every variable of this FMU is a scalar, so they must be equal"
        ));
    }
    Ok(())
}

/// The arrays of a typed get or set: the value references and the values' pointer, valid for
/// `nvr` elements. A master's call (`nValues` equal to `nValueReferences`, both arrays given)
/// passes in one branch; any other takes the checks in order ([`scalars`], then
/// `valueReferences`, then `values`), for the message (NULL arrays with no element pass).
///
/// # Safety
/// Non-NULL arrays must hold `nvr` elements.
#[inline(always)]
unsafe fn arrays<'a, T>(vr: *const u32, nvr: usize, values: *const T, n_values: usize) -> CallResult<(&'a [u32], *const T)> {
    if (nvr != n_values) | vr.is_null() | values.is_null() {
        // SAFETY: forwarded contract.
        return unsafe { arrays_checked(vr, nvr, values, n_values) };
    }
    // SAFETY: vr is not NULL and holds nvr elements (contract above).
    Ok((unsafe { std::slice::from_raw_parts(vr, nvr) }, values))
}

/// # Safety
/// As [`arrays`].
#[cold]
#[inline(never)]
unsafe fn arrays_checked<'a, T>(vr: *const u32, nvr: usize, values: *const T, n_values: usize) -> CallResult<(&'a [u32], *const T)> {
    scalars(nvr, n_values)?;
    // SAFETY: forwarded contract.
    let vrs = unsafe { slice(vr, nvr, "valueReferences") }?;
    // SAFETY: forwarded contract; an empty slice's pointer is not NULL.
    let values = unsafe { slice(values, nvr, "values") }?;
    Ok((vrs, values.as_ptr()))
}

/// [`arrays`] for a get: the values' array as the slice to write.
///
/// # Safety
/// As [`arrays`]; a non-NULL `values` must be writable.
#[inline(always)]
unsafe fn outputs<'a, T>(vr: *const u32, nvr: usize, values: *mut T, n_values: usize) -> CallResult<(&'a [u32], &'a mut [T])> {
    // SAFETY: forwarded contract.
    let (vrs, values) = unsafe { arrays(vr, nvr, values.cast_const(), n_values) }?;
    // SAFETY: `arrays` checked it (not NULL, nvr elements), writable per the contract.
    Ok((vrs, unsafe { std::slice::from_raw_parts_mut(values.cast_mut(), nvr) }))
}

/// [`arrays`] for a set: the values as a slice.
///
/// # Safety
/// As [`arrays`].
#[inline(always)]
unsafe fn inputs<'a, T>(vr: *const u32, nvr: usize, values: *const T, n_values: usize) -> CallResult<(&'a [u32], &'a [T])> {
    // SAFETY: forwarded contract.
    let (vrs, values) = unsafe { arrays(vr, nvr, values, n_values) }?;
    // SAFETY: `arrays` checked it (not NULL, nvr elements).
    Ok((vrs, unsafe { std::slice::from_raw_parts(values, nvr) }))
}

/// `fmi3GetFloat64`: the Real variables and the independent variable `time`.
///
/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_float64<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *mut f64, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetReal, |inst| {
            let (vrs, out) = outputs(vr, nvr, value, n_values)?;
            // (the independent variable `time` read with the others, in their order)
            inst.get_real(vrs, out, true)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_int32<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *mut i32, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetInteger, |inst| {
            let (vrs, out) = outputs(vr, nvr, value, n_values)?;
            inst.check_type(vrs, VarType::Integer)?;
            inst.read_integers(vrs, out)
        })
    }
}

/// `fmi3GetInt64`: the Enumeration variables (FMI 3.0 section 2.4.7.6: an Enumeration is
/// read and written as an Int64).
///
/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_int64<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *mut i64, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::Other("fmi3GetInt64"), |inst| {
            let (vrs, out) = outputs(vr, nvr, value, n_values)?;
            inst.check_type(vrs, VarType::Enumeration)?;
            // read as Int32 through a buffer on the stack (no allocation), widened
            let mut buffer = [0i32; 16];
            let mut status = Fmi2Status::OK;
            for (vrs, out) in vrs.chunks(buffer.len()).zip(out.chunks_mut(buffer.len())) {
                let values = &mut buffer[..vrs.len()];
                status = inst.read_integers(vrs, values)?;
                for (slot, &v) in out.iter_mut().zip(values.iter()) {
                    *slot = i64::from(v);
                }
            }
            Ok(status)
        })
    }
}

/// `fmi3SetInt64`: the Enumeration variables (see [`get_int64`]); a value outside the items'
/// Int32 range is refused.
///
/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_int64<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *const i64, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::Other("fmi3SetInt64"), |inst| {
            let (vrs, values) = inputs(vr, nvr, value, n_values)?;
            inst.check_type(vrs, VarType::Enumeration)?;
            if let Some((&v, vr)) = values.iter().zip(vrs).find(|(v, _)| i32::try_from(**v).is_err()) {
                return error(format!("value {v} for value reference {vr} is no item of its enumeration"));
            }
            inst.set_integer(vrs, values)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_boolean<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *mut Fmi3Boolean, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetBoolean, |inst| {
            let (vrs, out) = outputs(vr, nvr, value, n_values)?;
            inst.get_boolean(vrs, out)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn get_string<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *mut Fmi3String, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::GetString, |inst| {
            let (vrs, out) = outputs(vr, nvr, value, n_values)?;
            let ptrs = inst.get_string(vrs)?;
            out.copy_from_slice(&ptrs);
            Ok(Fmi2Status::OK)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_float64<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *const f64, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetReal, |inst| {
            let (vrs, values) = inputs(vr, nvr, value, n_values)?;
            inst.set_real(vrs, values, true)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_int32<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *const i32, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetInteger, |inst| {
            let (vrs, values) = inputs(vr, nvr, value, n_values)?;
            inst.check_type(vrs, VarType::Integer)?;
            inst.set_integer(vrs, values)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_boolean<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *const Fmi3Boolean, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetBoolean, |inst| {
            let (vrs, values) = inputs(vr, nvr, value, n_values)?;
            inst.set_boolean(vrs, values)
        })
    }
}

/// # Safety
/// See `export::with_instance` (the checks every call makes); arrays must hold `nvr` elements if non-NULL.
pub unsafe fn set_string<M: Model>(c: Fmi3Instance, vr: *const u32, nvr: usize, value: *const Fmi3String, n_values: usize) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::SetString, |inst| {
            let (vrs, values) = inputs(vr, nvr, value, n_values)?;
            let values = values
                .iter()
                .map(|&s| string(s, "a string value"))
                .collect::<CallResult<Vec<_>>>()?;
            inst.set_string(vrs, &values)
        })
    }
}

/// A get or set of a type this FMU declares no variable of (Float32, Int8 … UInt32, UInt64,
/// Binary, Clock): with no value reference it does nothing; every value reference is refused by
/// what it is ("unknown value reference 7", "value reference 3 is the Float64 variable 'u',
/// not a Float32").
///
/// # Safety
/// See `export::with_instance` (the checks every call makes); `vr` must hold `nvr` elements if non-NULL.
pub unsafe fn no_variable_of_type<M: Model>(
    c: Fmi3Instance,
    function: &'static str,
    ty: &'static str,
    vr: *const u32,
    nvr: usize,
    n_values: Option<usize>,
) -> Fmi3Status {
    // SAFETY: forwarded contracts.
    unsafe {
        with_instance::<M>(c, Call::Other(function), |inst| {
            if let Some(n) = n_values {
                scalars(nvr, n)?;
            }
            let vrs = slice(vr, nvr, "valueReferences")?;
            match vrs.first() {
                None => Ok(Fmi2Status::OK),
                Some(&v) => {
                    let fmi = inst.logger.fmi();
                    match M::INFO.variable(v) {
                        Some(var) => error(format!(
                            "value reference {v} is the {} variable '{}', not a {ty}",
                            type_name(var.ty, fmi),
                            var.name
                        )),
                        None if inst.time_vr == Some(v) => {
                            error(format!("value reference {v} is the Float64 variable 'time', not a {ty}"))
                        }
                        None => error(format!("unknown value reference {v} (this FMU has no {ty} variable)")),
                    }
                }
            }
        })
    }
}

/// `fmi3DoStep`. Writes its output arguments on every return that gets past the argument
/// checks: `eventHandlingNeeded` and `earlyReturn` false (no event mode, no early return),
/// `terminateSimulation` true when the model ends the simulation, `lastSuccessfulTime` the
/// instance's time (t + h after a complete step; t after a step refused or discarded, since
/// the model is left as it was). After `fmi3Discard` without termination the instance stays
/// in Step Mode, so that the importer may retry with a shorter step.
///
/// # Safety
/// See `export::with_instance` (the checks every call makes); the output pointers must be NULL or writable.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub unsafe fn do_step<M: Model>(
    c: Fmi3Instance,
    t: f64,
    h: f64,
    _no_set_fmu_state_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut f64,
) -> Fmi3Status {
    // Tested before the instance's checks, so that the body has one way out; the refusal takes
    // them through those checks, in the same order, for the same messages. Written as a loop
    // over the three Boolean pointers and one test, this is four tests and branches (joined
    // by `|` or `||` they became a vector compare, by `min` three compares and moves).
    for p in [event_handling_needed, terminate_simulation, early_return] {
        if p.is_null() {
            // SAFETY: forwarded contract.
            return unsafe { null_output::<M>(c, event_handling_needed, terminate_simulation, early_return, last_successful_time) };
        }
    }
    if last_successful_time.is_null() {
        // SAFETY: forwarded contract.
        return unsafe { null_output::<M>(c, event_handling_needed, terminate_simulation, early_return, last_successful_time) };
    }
    let outputs = (event_handling_needed, terminate_simulation, early_return, last_successful_time);
    // SAFETY: forwarded contract; the output pointers are not NULL, writable per the contract.
    unsafe { x::with_args::<M, _>(c, Call::DoStep, (t, h, outputs), |inst, (t, h, (event, terminate, early, last))| {
        // All four written before the model's step, with what a step done leaves (the time
        // t + h, `terminated` unchanged by it), so that no pointer is kept across the step on
        // its good path; a step refused or not done writes the two it changes again, through
        // the pointers kept in the instance.
        *event = FMI3_FALSE;
        *early = FMI3_FALSE;
        *terminate = if inst.terminated() { FMI3_TRUE } else { FMI3_FALSE };
        *last = t + h;
        inst.step_outputs = (terminate, last);
        // (the result returned as the step gave it, as `fmi2DoStep` does, the failure's
        // status looked at apart: matched and made again, it went through memory)
        let result = inst.do_step(t, h);
        if let Err(failure) = &result {
            step_not_taken(inst, failure.status);
        }
        result
    }) }
}

/// A step refused or not completed: `terminateSimulation` and `lastSuccessfulTime` as the
/// instance is left (the model's request to end the simulation, the time before the step);
/// after fmi3Discard without termination the instance stays in Step Mode (FMI 3.0 has no
/// "step failed" state).
#[cold]
fn step_not_taken<M: Model>(inst: &mut crate::instance::Instance<M>, status: Fmi2Status) {
    let (terminate_simulation, last_successful_time) = inst.step_outputs;
    // SAFETY: the pointers of this call's arguments, checked not NULL, writable per its contract.
    unsafe {
        *terminate_simulation = if inst.terminated() { FMI3_TRUE } else { FMI3_FALSE };
        *last_successful_time = inst.last_successful_time();
    }
    if status == Fmi2Status::Discard && !inst.terminated() {
        inst.phase = Phase::StepComplete;
    }
}

/// `fmi3DoStep` with a NULL output argument: through the checks every call makes, then
/// refused, every NULL one named.
///
/// # Safety
/// See `export::with_instance`.
#[cold]
#[inline(never)]
unsafe fn null_output<M: Model>(c: Fmi3Instance, event: *mut u8, terminate: *mut u8, early: *mut u8, last: *mut f64) -> Fmi3Status {
    let names = [
        (event.is_null(), "eventHandlingNeeded"),
        (terminate.is_null(), "terminateSimulation"),
        (early.is_null(), "earlyReturn"),
        (last.is_null(), "lastSuccessfulTime"),
    ];
    // SAFETY: forwarded contract.
    unsafe {
        with_instance::<M>(c, Call::DoStep, |_| {
            let null: Vec<&str> = names.iter().filter(|(n, _)| *n).map(|(_, s)| *s).collect();
            let (s, are) = if null.len() == 1 { ("", "is") } else { ("s", "are") };
            error(format!("the output argument{s} {} {are} NULL", null.join(", ")))
        })
    }
}

/// A function these FMUs do not provide: `fmi3Error` with the reason `$why` (an expression
/// that may name the model `M`), logged with the instance's name, through the same checks as
/// every call.
macro_rules! unsupported {
    ($fn:ident, $call:expr, $why:expr, ($($ty:ty),*)) => {
        /// Not provided by this project's FMUs: `fmi3Error`, with the reason logged.
        ///
        /// # Safety
        /// See `export::with_instance` (the checks every call makes).
        #[allow(clippy::too_many_arguments)]
        pub unsafe fn $fn<M: Model>(c: Fmi3Instance, $(_: $ty),*) -> Fmi3Status {
            // SAFETY: forwarded contract.
            unsafe { with_instance::<M>(c, $call, |_| error($why)) }
        }
    };
}

const NO_EVENT_MODE: &str = "not supported: event mode is not used (hasEventMode is false): the instance is in Step Mode from fmi3ExitInitializationMode on";
const NO_CLOCKS: &str = "not supported: this FMU has no clocks";
const NO_STRUCTURAL_PARAMETERS: &str = "not supported: this FMU has no structural parameters (no configuration mode)";

unsupported!(enter_event_mode, Call::EnterEventMode, NO_EVENT_MODE, ());
unsupported!(enter_step_mode, Call::Other("fmi3EnterStepMode"), NO_EVENT_MODE, ());
unsupported!(evaluate_discrete_states, Call::Other("fmi3EvaluateDiscreteStates"), NO_EVENT_MODE, ());
unsupported!(update_discrete_states, Call::NewDiscreteStates, NO_EVENT_MODE,
    (*mut Fmi3Boolean, *mut Fmi3Boolean, *mut Fmi3Boolean, *mut Fmi3Boolean, *mut Fmi3Boolean, *mut f64));
unsupported!(get_number_of_variable_dependencies, Call::Other("fmi3GetNumberOfVariableDependencies"),
    "not supported: providesPerElementDependencies is false (the dependencies are in the model description's ModelStructure)",
    (u32, *mut usize));
unsupported!(get_variable_dependencies, Call::Other("fmi3GetVariableDependencies"),
    "not supported: providesPerElementDependencies is false (the dependencies are in the model description's ModelStructure)",
    (u32, *mut usize, *mut u32, *mut usize, *mut Fmi3Enum, usize));
unsupported!(get_directional_derivative, Call::Other("fmi3GetDirectionalDerivative"),
    "not supported: providesDirectionalDerivatives is false",
    (*const u32, usize, *const u32, usize, *const f64, usize, *mut f64, usize));
unsupported!(get_adjoint_derivative, Call::Other("fmi3GetAdjointDerivative"),
    "not supported: providesAdjointDerivatives is false",
    (*const u32, usize, *const u32, usize, *const f64, usize, *mut f64, usize));
unsupported!(enter_configuration_mode, Call::Other("fmi3EnterConfigurationMode"), NO_STRUCTURAL_PARAMETERS, ());
unsupported!(exit_configuration_mode, Call::Other("fmi3ExitConfigurationMode"), NO_STRUCTURAL_PARAMETERS, ());
unsupported!(get_interval_decimal, Call::Other("fmi3GetIntervalDecimal"), NO_CLOCKS,
    (*const u32, usize, *mut f64, *mut Fmi3Enum));
unsupported!(get_interval_fraction, Call::Other("fmi3GetIntervalFraction"), NO_CLOCKS,
    (*const u32, usize, *mut u64, *mut u64, *mut Fmi3Enum));
unsupported!(get_shift_decimal, Call::Other("fmi3GetShiftDecimal"), NO_CLOCKS, (*const u32, usize, *mut f64));
unsupported!(get_shift_fraction, Call::Other("fmi3GetShiftFraction"), NO_CLOCKS,
    (*const u32, usize, *mut u64, *mut u64));
unsupported!(set_interval_decimal, Call::Other("fmi3SetIntervalDecimal"), NO_CLOCKS, (*const u32, usize, *const f64));
unsupported!(set_interval_fraction, Call::Other("fmi3SetIntervalFraction"), NO_CLOCKS,
    (*const u32, usize, *const u64, *const u64));
unsupported!(set_shift_decimal, Call::Other("fmi3SetShiftDecimal"), NO_CLOCKS, (*const u32, usize, *const f64));
unsupported!(set_shift_fraction, Call::Other("fmi3SetShiftFraction"), NO_CLOCKS,
    (*const u32, usize, *const u64, *const u64));
unsupported!(activate_model_partition, Call::Other("fmi3ActivateModelPartition"),
    "not supported: this FMU is Co-Simulation only (no Scheduled Execution)", (u32, f64));
unsupported!(get_output_derivatives, Call::Other("fmi3GetOutputDerivatives"),
    "not supported: maxOutputDerivativeOrder is 0",
    (*const u32, usize, *const i32, *mut f64, usize));
unsupported!(enter_continuous_time_mode, Call::EnterContinuousTimeMode, co_simulation_only::<M>(), ());
unsupported!(completed_integrator_step, Call::CompletedIntegratorStep, co_simulation_only::<M>(),
    (Fmi3Boolean, *mut Fmi3Boolean, *mut Fmi3Boolean));
unsupported!(set_time, Call::SetTime, co_simulation_only::<M>(), (f64));
unsupported!(set_continuous_states, Call::SetContinuousStates, co_simulation_only::<M>(), (*const f64, usize));
unsupported!(get_continuous_state_derivatives, Call::GetDerivatives, co_simulation_only::<M>(), (*mut f64, usize));
unsupported!(get_event_indicators, Call::GetEventIndicators, co_simulation_only::<M>(), (*mut f64, usize));
unsupported!(get_continuous_states, Call::GetContinuousStates, co_simulation_only::<M>(), (*mut f64, usize));
unsupported!(get_nominals_of_continuous_states, Call::GetNominalsOfContinuousStates, co_simulation_only::<M>(),
    (*mut f64, usize));
unsupported!(get_number_of_event_indicators, Call::Other("fmi3GetNumberOfEventIndicators"), co_simulation_only::<M>(),
    (*mut usize));
unsupported!(get_number_of_continuous_states, Call::Other("fmi3GetNumberOfContinuousStates"), co_simulation_only::<M>(),
    (*mut usize));
