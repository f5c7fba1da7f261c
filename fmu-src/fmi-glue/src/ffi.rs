//! The C types of the FMI 2.0 headers (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), with
//! the "default" platform types.

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: an instance, as the importer holds it (a `Box` of [`crate::Instance`]).
pub type Fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's pointer, handed back to its callbacks.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a saved FMU state, owned by the instance that made it.
pub type Fmi2FMUstate = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type Fmi2Real = f64;
/// `fmi2Integer`.
pub type Fmi2Integer = c_int;
/// `fmi2Boolean`: an `int`; any non-zero value an importer passes is read as true.
pub type Fmi2Boolean = c_int;
/// `fmi2Char`.
pub type Fmi2Char = c_char;
/// `fmi2String`: a NUL-terminated UTF-8 string.
pub type Fmi2String = *const c_char;
/// `fmi2Byte`: an element of a serialized FMU state.
pub type Fmi2Byte = c_char;

/// `fmi2True`.
pub const FMI2_TRUE: Fmi2Boolean = 1;
/// `fmi2False`.
pub const FMI2_FALSE: Fmi2Boolean = 0;

/// `fmi2Status`. Only ever returned by the FMU, never read from the importer, so a Rust enum
/// is safe here. Ordered by severity.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Fmi2Status {
    /// `fmi2OK`: all is well.
    OK = 0,
    /// `fmi2Warning`: things are not quite right, the computation continues.
    Warning = 1,
    /// `fmi2Discard`: the step (or value) was not accepted; the instance is usable.
    Discard = 2,
    /// `fmi2Error`: the call failed; only the getters, FMU-state functions, reset and free remain.
    Error = 3,
    /// `fmi2Fatal`: the instance is beyond repair; only `fmi2FreeInstance` remains.
    Fatal = 4,
    /// `fmi2Pending`: asynchronous steps, never returned by these FMUs.
    Pending = 5,
}

/// `fmi2Type` as received from the importer: kept as an integer, since any value may arrive.
pub type Fmi2Type = c_int;
/// `fmi2ModelExchange` (refused: these FMUs are Co-Simulation only).
pub const FMI2_MODEL_EXCHANGE: Fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: Fmi2Type = 1;

/// `fmi2StatusKind`, as an integer for the same reason.
pub type Fmi2StatusKind = c_int;
/// `fmi2DoStepStatus`.
pub const FMI2_DO_STEP_STATUS: Fmi2StatusKind = 0;
/// `fmi2PendingStatus`.
pub const FMI2_PENDING_STATUS: Fmi2StatusKind = 1;
/// `fmi2LastSuccessfulTime`.
pub const FMI2_LAST_SUCCESSFUL_TIME: Fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const FMI2_TERMINATED: Fmi2StatusKind = 3;

/// `fmi2CallbackLogger`: variadic, called with the format "%s" and the message, so that a '%'
/// in a message is never read as a conversion.
pub type Fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        component_environment: Fmi2ComponentEnvironment,
        instance_name: Fmi2String,
        status: Fmi2Status,
        category: Fmi2String,
        message: Fmi2String,
        ...
    ),
>;
/// `fmi2CallbackAllocateMemory` (never called: the glue allocates with Rust's allocator).
pub type Fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(nobj: usize, size: usize) -> *mut c_void>;
/// `fmi2CallbackFreeMemory` (never called, as `allocate_memory`).
pub type Fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(obj: *mut c_void)>;
/// `fmi2StepFinished` (never called: `fmi2DoStep` never returns `fmi2Pending`).
pub type Fmi2StepFinished = Option<unsafe extern "C" fn(env: Fmi2ComponentEnvironment, status: Fmi2Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    /// Where messages go (may be NULL: nothing is logged).
    pub logger: Fmi2CallbackLogger,
    /// See [`Fmi2CallbackAllocateMemory`].
    pub allocate_memory: Fmi2CallbackAllocateMemory,
    /// See [`Fmi2CallbackFreeMemory`].
    pub free_memory: Fmi2CallbackFreeMemory,
    /// See [`Fmi2StepFinished`].
    pub step_finished: Fmi2StepFinished,
    /// Passed back to `logger` with every message.
    pub component_environment: Fmi2ComponentEnvironment,
}

/// `fmi2EventInfo` (Model Exchange): only passed through by these Co-Simulation FMUs, which
/// never write it.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Fmi2EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: Fmi2Boolean,
    /// `terminateSimulation`.
    pub terminate_simulation: Fmi2Boolean,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    /// `valuesOfContinuousStatesChanged`.
    pub values_of_continuous_states_changed: Fmi2Boolean,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: Fmi2Boolean,
    /// `nextEventTime`.
    pub next_event_time: Fmi2Real,
}
