//! The C types of the FMI 3.0 headers (`fmi3PlatformTypes.h`, `fmi3FunctionTypes.h`).
//!
//! `fmi3Status` has the values of `fmi2Status` (OK 0 … Fatal 4, no Pending): the glue returns
//! [`Fmi2Status`] for both, which these FMUs never set to Pending in FMI 3.0.

use crate::ffi::Fmi2Status;
use std::ffi::{c_char, c_void};

/// `fmi3Instance`: an instance, as the importer holds it (a `Box` of [`crate::Instance`]).
pub type Fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the importer's pointer, handed back to its callbacks.
pub type Fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`: a saved FMU state, owned by the instance that made it.
pub type Fmi3FMUState = *mut c_void;
/// `fmi3ValueReference`.
pub type Fmi3ValueReference = u32;
/// `fmi3Float64` (an FMI 2.0 Real).
pub type Fmi3Float64 = f64;
/// `fmi3Int32` (an FMI 2.0 Integer or Enumeration).
pub type Fmi3Int32 = i32;
/// `fmi3Boolean` is C's `bool` (one byte). Read as a byte, so that any non-zero value an
/// importer passes is true (a Rust `bool` other than 0 or 1 would be undefined behaviour).
pub type Fmi3Boolean = u8;
/// `fmi3String`: a NUL-terminated UTF-8 string.
pub type Fmi3String = *const c_char;
/// `fmi3Byte`: an element of a serialized FMU state.
pub type Fmi3Byte = u8;
/// `fmi3Binary` (no variable of this type is ever declared).
pub type Fmi3Binary = *const u8;
/// `fmi3Clock` (no clocks are ever declared).
pub type Fmi3Clock = u8;
/// `fmi3Status`: the same values as [`Fmi2Status`] (see the module documentation).
pub type Fmi3Status = Fmi2Status;
/// `fmi3DependencyKind` and `fmi3IntervalQualifier`: only passed through (never written).
pub type Fmi3Enum = std::ffi::c_int;

/// `fmi3True`.
pub const FMI3_TRUE: Fmi3Boolean = 1;
/// `fmi3False`.
pub const FMI3_FALSE: Fmi3Boolean = 0;

/// `fmi3LogMessageCallback`: not variadic, and without the instance name (the glue puts it
/// into the message).
pub type Fmi3LogMessageCallback = Option<
    unsafe extern "C" fn(
        instance_environment: Fmi3InstanceEnvironment,
        status: Fmi3Status,
        category: Fmi3String,
        message: Fmi3String,
    ),
>;

/// `fmi3IntermediateUpdateCallback` (never called: `providesIntermediateUpdate` is false).
pub type Fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        instance_environment: Fmi3InstanceEnvironment,
        intermediate_update_time: f64,
        intermediate_variable_set_requested: Fmi3Boolean,
        intermediate_variable_get_allowed: Fmi3Boolean,
        intermediate_step_finished: Fmi3Boolean,
        can_return_early: Fmi3Boolean,
        early_return_requested: *mut Fmi3Boolean,
        early_return_time: *mut f64,
    ),
>;
/// `fmi3ClockUpdateCallback` (Scheduled Execution, refused).
pub type Fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(instance_environment: Fmi3InstanceEnvironment)>;
/// `fmi3LockPreemptionCallback` / `fmi3UnlockPreemptionCallback` (Scheduled Execution, refused).
pub type Fmi3PreemptionCallback = Option<unsafe extern "C" fn()>;
