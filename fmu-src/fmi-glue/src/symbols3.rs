//! The `fmi3*` symbols of a cdylib: [`export_fmi3!`](crate::export_fmi3), each a C function
//! with the exact name and signature of `fmi3Functions.h` forwarding to [`crate::export3`] (or to
//! [`crate::export`] where FMI 3.0 has the FMI 2.0 call).

/// Defines the `fmi3*` functions of `fmi3Functions.h` for `$model` (called by
/// [`export_fmu!`](crate::export_fmu), beside the FMI 2.0 ones): exact C names and signatures.
#[doc(hidden)]
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod fmi3_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use super::*;
            use $crate::export as x2;
            use $crate::export3 as x;
            use $crate::ffi3::*;
            type M = $model;
            type VR = Fmi3ValueReference;
            type I = Fmi3Instance;
            type S = Fmi3Status;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const ::std::ffi::c_char { x::get_version() }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(c: I, on: Fmi3Boolean, n: usize, cats: *const Fmi3String) -> S {
                unsafe { x::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(name: Fmi3String, _token: Fmi3String, _res: Fmi3String,
                _visible: Fmi3Boolean, _logging_on: Fmi3Boolean, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback) -> I {
                unsafe { x::instantiate_model_exchange::<M>(name, env, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(name: Fmi3String, token: Fmi3String, res: Fmi3String,
                visible: Fmi3Boolean, logging_on: Fmi3Boolean, event_mode_used: Fmi3Boolean, early_return_allowed: Fmi3Boolean,
                required: *const VR, n_required: usize, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback,
                intermediate: Fmi3IntermediateUpdateCallback) -> I {
                unsafe { x::instantiate_co_simulation::<M>(name, token, res, visible, logging_on, event_mode_used,
                    early_return_allowed, required, n_required, env, log, intermediate) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(name: Fmi3String, _token: Fmi3String, _res: Fmi3String,
                _visible: Fmi3Boolean, _logging_on: Fmi3Boolean, env: Fmi3InstanceEnvironment, log: Fmi3LogMessageCallback,
                _clock: Fmi3ClockUpdateCallback, _lock: Fmi3PreemptionCallback, _unlock: Fmi3PreemptionCallback) -> I {
                unsafe { x::instantiate_scheduled_execution::<M>(name, env, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(c: I) { unsafe { x2::free_instance::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(c: I, tol_def: Fmi3Boolean, tol: f64, start: f64, stop_def: Fmi3Boolean, stop: f64) -> S {
                unsafe { x::enter_initialization_mode::<M>(c, tol_def, tol, start, stop_def, stop) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: I) -> S { unsafe { x2::exit_initialization_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterEventMode(c: I) -> S { unsafe { x::enter_event_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(c: I) -> S { unsafe { x2::terminate::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(c: I) -> S { unsafe { x2::reset::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(c: I, vr: *const VR, nvr: usize, v: *mut f64, nv: usize) -> S { unsafe { x::get_float64::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt32(c: I, vr: *const VR, nvr: usize, v: *mut i32, nv: usize) -> S { unsafe { x::get_int32::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt64(c: I, vr: *const VR, nvr: usize, v: *mut i64, nv: usize) -> S { unsafe { x::get_int64::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt64(c: I, vr: *const VR, nvr: usize, v: *const i64, nv: usize) -> S { unsafe { x::set_int64::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBoolean(c: I, vr: *const VR, nvr: usize, v: *mut Fmi3Boolean, nv: usize) -> S { unsafe { x::get_boolean::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetString(c: I, vr: *const VR, nvr: usize, v: *mut Fmi3String, nv: usize) -> S { unsafe { x::get_string::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(c: I, vr: *const VR, nvr: usize, v: *const f64, nv: usize) -> S { unsafe { x::set_float64::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt32(c: I, vr: *const VR, nvr: usize, v: *const i32, nv: usize) -> S { unsafe { x::set_int32::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBoolean(c: I, vr: *const VR, nvr: usize, v: *const Fmi3Boolean, nv: usize) -> S { unsafe { x::set_boolean::<M>(c, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetString(c: I, vr: *const VR, nvr: usize, v: *const Fmi3String, nv: usize) -> S { unsafe { x::set_string::<M>(c, vr, nvr, v, nv) } }

            // The types of FMI 3.0 this FMU declares no variable of.
            $crate::export_fmi3!(@none M, fmi3GetFloat32, fmi3SetFloat32, f32, "Float32");
            $crate::export_fmi3!(@none M, fmi3GetInt8, fmi3SetInt8, i8, "Int8");
            $crate::export_fmi3!(@none M, fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8");
            $crate::export_fmi3!(@none M, fmi3GetInt16, fmi3SetInt16, i16, "Int16");
            $crate::export_fmi3!(@none M, fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16");
            $crate::export_fmi3!(@none M, fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32");
            $crate::export_fmi3!(@none M, fmi3GetUInt64, fmi3SetUInt64, u64, "UInt64");
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(c: I, vr: *const VR, nvr: usize, _sizes: *mut usize, _v: *mut Fmi3Binary, nv: usize) -> S {
                unsafe { x::no_variable_of_type::<M>(c, "fmi3GetBinary", "Binary", vr, nvr, Some(nv)) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(c: I, vr: *const VR, nvr: usize, _sizes: *const usize, _v: *const Fmi3Binary, nv: usize) -> S {
                unsafe { x::no_variable_of_type::<M>(c, "fmi3SetBinary", "Binary", vr, nvr, Some(nv)) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetClock(c: I, vr: *const VR, nvr: usize, _v: *mut Fmi3Clock) -> S {
                unsafe { x::no_variable_of_type::<M>(c, "fmi3GetClock", "Clock", vr, nvr, None) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetClock(c: I, vr: *const VR, nvr: usize, _v: *const Fmi3Clock) -> S {
                unsafe { x::no_variable_of_type::<M>(c, "fmi3SetClock", "Clock", vr, nvr, None) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: I, vr: VR, n: *mut usize) -> S {
                unsafe { x::get_number_of_variable_dependencies::<M>(c, vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(c: I, dependent: VR, e1: *mut usize, independents: *mut VR,
                e2: *mut usize, kinds: *mut Fmi3Enum, n: usize) -> S {
                unsafe { x::get_variable_dependencies::<M>(c, dependent, e1, independents, e2, kinds, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(c: I, s: *mut Fmi3FMUState) -> S { unsafe { x2::get_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(c: I, s: Fmi3FMUState) -> S { unsafe { x2::set_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: I, s: *mut Fmi3FMUState) -> S { unsafe { x2::free_fmu_state::<M>(c, s) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: I, s: Fmi3FMUState, size: *mut usize) -> S { unsafe { x2::serialized_fmu_state_size::<M>(c, s, size) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(c: I, s: Fmi3FMUState, b: *mut Fmi3Byte, size: usize) -> S {
                unsafe { x2::serialize_fmu_state::<M>(c, s, b as *mut _, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(c: I, b: *const Fmi3Byte, size: usize, s: *mut Fmi3FMUState) -> S {
                unsafe { x2::deserialize_fmu_state::<M>(c, b as *const _, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: I, u: *const VR, nu: usize, k: *const VR, nk: usize,
                seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) -> S {
                unsafe { x::get_directional_derivative::<M>(c, u, nu, k, nk, seed, ns, sens, nsens) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: I, u: *const VR, nu: usize, k: *const VR, nk: usize,
                seed: *const f64, ns: usize, sens: *mut f64, nsens: usize) -> S {
                unsafe { x::get_adjoint_derivative::<M>(c, u, nu, k, nk, seed, ns, sens, nsens) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: I) -> S { unsafe { x::enter_configuration_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: I) -> S { unsafe { x::exit_configuration_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalDecimal(c: I, vr: *const VR, n: usize, i: *mut f64, q: *mut Fmi3Enum) -> S {
                unsafe { x::get_interval_decimal::<M>(c, vr, n, i, q) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalFraction(c: I, vr: *const VR, n: usize, k: *mut u64, r: *mut u64, q: *mut Fmi3Enum) -> S {
                unsafe { x::get_interval_fraction::<M>(c, vr, n, k, r, q) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftDecimal(c: I, vr: *const VR, n: usize, s: *mut f64) -> S {
                unsafe { x::get_shift_decimal::<M>(c, vr, n, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftFraction(c: I, vr: *const VR, n: usize, k: *mut u64, r: *mut u64) -> S {
                unsafe { x::get_shift_fraction::<M>(c, vr, n, k, r) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalDecimal(c: I, vr: *const VR, n: usize, i: *const f64) -> S {
                unsafe { x::set_interval_decimal::<M>(c, vr, n, i) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalFraction(c: I, vr: *const VR, n: usize, k: *const u64, r: *const u64) -> S {
                unsafe { x::set_interval_fraction::<M>(c, vr, n, k, r) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftDecimal(c: I, vr: *const VR, n: usize, s: *const f64) -> S {
                unsafe { x::set_shift_decimal::<M>(c, vr, n, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftFraction(c: I, vr: *const VR, n: usize, k: *const u64, r: *const u64) -> S {
                unsafe { x::set_shift_fraction::<M>(c, vr, n, k, r) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: I) -> S { unsafe { x::evaluate_discrete_states::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(c: I, a: *mut Fmi3Boolean, b: *mut Fmi3Boolean, d: *mut Fmi3Boolean,
                e: *mut Fmi3Boolean, f: *mut Fmi3Boolean, g: *mut f64) -> S {
                unsafe { x::update_discrete_states::<M>(c, a, b, d, e, f, g) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: I) -> S { unsafe { x::enter_continuous_time_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: I, no_prior: Fmi3Boolean, a: *mut Fmi3Boolean, b: *mut Fmi3Boolean) -> S {
                unsafe { x::completed_integrator_step::<M>(c, no_prior, a, b) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetTime(c: I, t: f64) -> S { unsafe { x::set_time::<M>(c, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(c: I, v: *const f64, n: usize) -> S { unsafe { x::set_continuous_states::<M>(c, v, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: I, v: *mut f64, n: usize) -> S { unsafe { x::get_continuous_state_derivatives::<M>(c, v, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: I, v: *mut f64, n: usize) -> S { unsafe { x::get_event_indicators::<M>(c, v, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: I, v: *mut f64, n: usize) -> S { unsafe { x::get_continuous_states::<M>(c, v, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: I, v: *mut f64, n: usize) -> S { unsafe { x::get_nominals_of_continuous_states::<M>(c, v, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: I, n: *mut usize) -> S { unsafe { x::get_number_of_event_indicators::<M>(c, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: I, n: *mut usize) -> S { unsafe { x::get_number_of_continuous_states::<M>(c, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: I) -> S { unsafe { x::enter_step_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: I, vr: *const VR, nvr: usize, orders: *const i32, v: *mut f64, nv: usize) -> S {
                unsafe { x::get_output_derivatives::<M>(c, vr, nvr, orders, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(c: I, t: f64, h: f64, no_prior: Fmi3Boolean, event: *mut Fmi3Boolean,
                terminate: *mut Fmi3Boolean, early: *mut Fmi3Boolean, last: *mut f64) -> S {
                unsafe { x::do_step::<M>(c, t, h, no_prior, event, terminate, early, last) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(c: I, clock: VR, t: f64) -> S { unsafe { x::activate_model_partition::<M>(c, clock, t) } }
        }
    };
    (@none $m:ty, $get:ident, $set:ident, $t:ty, $name:literal) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(c: Fmi3Instance, vr: *const Fmi3ValueReference, nvr: usize, _v: *mut $t, nv: usize) -> Fmi3Status {
            unsafe { $crate::export3::no_variable_of_type::<$m>(c, stringify!($get), $name, vr, nvr, Some(nv)) }
        }
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(c: Fmi3Instance, vr: *const Fmi3ValueReference, nvr: usize, _v: *const $t, nv: usize) -> Fmi3Status {
            unsafe { $crate::export3::no_variable_of_type::<$m>(c, stringify!($set), $name, vr, nvr, Some(nv)) }
        }
    };
}
