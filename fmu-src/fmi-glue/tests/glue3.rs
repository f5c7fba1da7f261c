#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The FMI 3.0 entry points with the toy model of glue.rs: instantiation and its refusals,
//! fmi3DoStep's output arguments on a complete step, a discard and a termination, the Step
//! Mode kept after a discard, the independent variable, nValues, and the messages (each naming
//! the instance and the FMI 3.0 function).

use fmi_glue::export as x2;
use fmi_glue::export3 as x;
use fmi_glue::ffi::Fmi2Status as S;
use fmi_glue::ffi3::*;
use fmi_glue::state::Phase;
use std::ffi::{CStr, CString, c_void};
use std::ptr::null;
use std::sync::Mutex;

mod toy;
use toy::*;

/// The messages of one test's instances: the instance environment points to it.
type Messages = Mutex<Vec<(S, String, String)>>;

unsafe extern "C" fn keep(env: Fmi3InstanceEnvironment, status: S, category: Fmi3String, message: Fmi3String) {
    let messages = unsafe { &*(env as *const Messages) };
    let text = |p| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    messages.lock().unwrap().push((status, text(category), text(message)));
}

fn instantiate(messages: &Messages, name: &str, token: &str, event_mode: bool, n_required: usize) -> Fmi3Instance {
    let name = CString::new(name).unwrap();
    let token = CString::new(token).unwrap();
    let required = [0u32; 2];
    let env = messages as *const Messages as *mut c_void;
    unsafe {
        x::instantiate_co_simulation::<Toy>(name.as_ptr(), token.as_ptr(), null(), 0, 0, u8::from(event_mode), 1,
            required.as_ptr(), n_required, env, Some(keep), None)
    }
}

/// Through initialization (no tolerance, start 0, no stop time) into Step Mode.
fn initialized(c: Fmi3Instance) {
    unsafe {
        assert_eq!(x::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 0, 0.0), S::OK);
        assert_eq!(x2::exit_initialization_mode::<Toy>(c), S::OK);
    }
}

fn last_message(messages: &Messages) -> String {
    messages.lock().unwrap().last().map(|m| m.2.clone()).unwrap_or_default()
}

fn set(c: Fmi3Instance, vr: u32, v: f64) -> S {
    unsafe { x::set_float64::<Toy>(c, &vr, 1, &v, 1) }
}

fn get(c: Fmi3Instance, vr: u32) -> f64 {
    let mut v = f64::NAN;
    assert_eq!(unsafe { x::get_float64::<Toy>(c, &vr, 1, &mut v, 1) }, S::OK);
    v
}

/// fmi3DoStep and its output arguments (eventHandlingNeeded, terminateSimulation, earlyReturn,
/// lastSuccessfulTime), each preset to the opposite of what is expected.
fn step(c: Fmi3Instance, t: f64, h: f64) -> (S, (u8, u8, u8, f64)) {
    let (mut e, mut term, mut early, mut last) = (7u8, 7u8, 7u8, f64::NAN);
    let status = unsafe { x::do_step::<Toy>(c, t, h, 1, &mut e, &mut term, &mut early, &mut last) };
    (status, (e, term, early, last))
}

fn phase(c: Fmi3Instance) -> Phase {
    unsafe { x2::phase_of::<Toy>(c) }.unwrap()
}

#[test]
fn a_step_a_discard_and_a_termination_report_through_the_output_arguments() {
    let log = Messages::default();
    let c = instantiate(&log, "toy3", INFO.guid, false, 0);
    assert!(!c.is_null());
    let discard = [c"logStatusDiscard".as_ptr()];
    unsafe {
        assert_eq!(x::set_debug_logging::<Toy>(c, 1, 1, discard.as_ptr()), S::OK);
        initialized(c);
    }
    assert_eq!(set(c, U, 2.0), S::OK);
    assert_eq!(step(c, 0.0, 0.5), (S::OK, (0, 0, 0, 0.5)));
    assert_eq!(get(c, XS), 1.0); // k u h = 1 · 2 · 0.5
    // the independent variable: the first value reference after the declared ones
    let time = fmi_glue::describe::time_vr(INFO).unwrap();
    assert_eq!(time, 7);
    assert_eq!(get(c, time), 0.5);

    // a discard: the model is left at t = 0.5, no termination, still in Step Mode
    assert_eq!(set(c, U, -1.0), S::OK);
    assert_eq!(step(c, 0.5, 0.5), (S::Discard, (0, 0, 0, 0.5)));
    assert_eq!(phase(c), Phase::StepComplete);
    assert_eq!(get(c, XS), 1.0);
    assert_eq!(set(c, U, 2.0), S::OK);
    assert_eq!(step(c, 0.5, 0.5), (S::OK, (0, 0, 0, 1.0)));
    assert_eq!(get(c, XS), 2.0);

    // a termination: x would pass 100; terminateSimulation, the time stays, only terminate goes on
    assert_eq!(set(c, U, 1000.0), S::OK);
    assert_eq!(step(c, 1.0, 1.0), (S::Discard, (0, 1, 0, 1.0)));
    assert!(last_message(&log).starts_with("[toy3] fmi3DoStep: the model ends the simulation: x would pass 100"));
    assert_eq!(phase(c), Phase::StepFailed); // no further step, fmi3Terminate is next
    assert_eq!(get(c, XS), 2.0);
    assert_eq!(unsafe { x2::terminate::<Toy>(c) }, S::OK);
    assert_eq!(step(c, 1.0, 0.1).0, S::Error);
    assert!(last_message(&log).contains("fmi3DoStep: illegal call sequence"), "{}", last_message(&log));
    unsafe { x2::free_instance::<Toy>(c) };
}

/// `fmi3DoStep` writes its outputs before the model's step as a step done leaves them, and a
/// step that is not done writes them again: a step refused (not at the instance's time)
/// reports the instance's time and no termination, not t + h. The logged way in (`logCalls`
/// on, out of line) steps alike; NULL outputs on an instance that may not step are refused as
/// the illegal call first, as every call's checks come before its arguments'.
#[test]
fn fmi3_do_step_reports_the_instance_as_it_is_on_every_way_out() {
    let log = Messages::default();
    let c = instantiate(&log, "out3", INFO.guid, false, 0);
    let calls = [c"logCalls".as_ptr()];
    unsafe {
        assert_eq!(x::set_debug_logging::<Toy>(c, 1, 1, calls.as_ptr()), S::OK);
        initialized(c);
    }
    assert_eq!(set(c, U, 2.0), S::OK);
    assert_eq!(step(c, 0.0, 0.5), (S::OK, (0, 0, 0, 0.5)));
    assert_eq!(last_message(&log), "[out3] fmi3DoStep");
    assert_eq!(get(c, XS), 1.0);
    assert_eq!(step(c, 0.5, 0.5), (S::OK, (0, 0, 0, 1.0)));
    assert_eq!(get(c, XS), 2.0);
    // refused: t = 0.25 is not the instance's time 1.0
    assert_eq!(step(c, 0.25, 0.5), (S::Error, (0, 0, 0, 1.0)));
    assert!(last_message(&log).contains("currentCommunicationPoint 0.25 does not match the instance's time 1"), "{}", last_message(&log));
    let status = unsafe { x::do_step::<Toy>(c, 1.0, 0.5, 1, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut()) };
    assert_eq!(status, S::Error);
    assert!(last_message(&log).contains("fmi3DoStep: illegal call sequence"), "{}", last_message(&log));
    unsafe { x2::free_instance::<Toy>(c) };
}

#[test]
fn bad_arguments_are_refused_with_a_message_naming_the_instance_and_the_function() {
    let log = Messages::default();
    let c = instantiate(&log, "args", INFO.guid, false, 0);
    unsafe {
        assert_eq!(x::enter_initialization_mode::<Toy>(c, 0, 0.0, 0.0, 1, 10.0), S::OK);
        assert_eq!(x2::exit_initialization_mode::<Toy>(c), S::OK);
    }
    let mut two = [0.0; 2];
    assert_eq!(unsafe { x::get_float64::<Toy>(c, &XS, 1, two.as_mut_ptr(), 2) }, S::Error);
    assert!(last_message(&log).starts_with("[args] fmi3GetFloat64: nValues = 2 for nValueReferences = 1"));
    unsafe { x2::reset::<Toy>(c) };
    let mut b = 0u8;
    assert_eq!(unsafe { x::get_boolean::<Toy>(c, &K, 1, &mut b, 1) }, S::Error); // a getter before initialization
    assert!(last_message(&log).contains("fmi3GetBoolean: illegal call sequence"));
    unsafe { x2::reset::<Toy>(c) };
    assert_eq!(unsafe { x::enter_initialization_mode::<Toy>(c, 0, 0.0, 2.0, 1, 1.0) }, S::Error);
    assert!(last_message(&log).starts_with("[args] fmi3EnterInitializationMode: stopTime 1 is not a finite time after startTime 2"));
    unsafe { x2::reset::<Toy>(c) };
    assert_eq!(set(c, 7, 1.0), S::Error);
    assert!(last_message(&log).contains("'time' is the independent variable"));
    unsafe { x2::reset::<Toy>(c) };
    assert_eq!(unsafe { x::no_variable_of_type::<Toy>(c, "fmi3SetFloat32", "Float32", &U, 1, Some(1)) }, S::Error);
    assert_eq!(last_message(&log), "[args] fmi3SetFloat32: value reference 2 is the Float64 variable 'u', not a Float32");
    unsafe { x2::reset::<Toy>(c) };
    // the boolean input reaches the model from a C bool of any non-zero value
    unsafe {
        assert_eq!(x::set_boolean::<Toy>(c, &HOLD, 1, &2u8, 1), S::OK);
        initialized(c);
        assert_eq!(x::get_boolean::<Toy>(c, &HOLD, 1, &mut b, 1), S::OK);
    }
    assert_eq!(b, 1);
    let (mut e, mut early) = (0u8, 0u8);
    let status = unsafe { x::do_step::<Toy>(c, 0.0, 0.1, 1, &mut e, std::ptr::null_mut(), &mut early, std::ptr::null_mut()) };
    assert_eq!(status, S::Error);
    assert_eq!(last_message(&log), "[args] fmi3DoStep: the output arguments terminateSimulation, lastSuccessfulTime are NULL");
    unsafe { x2::free_instance::<Toy>(c) };
}

#[test]
fn instantiation_refuses_event_mode_intermediate_variables_a_wrong_token_and_other_kinds() {
    let log = Messages::default();
    assert!(instantiate(&log, "ev", INFO.guid, true, 0).is_null());
    assert!(last_message(&log).starts_with("[ev] fmi3InstantiateCoSimulation: eventModeUsed is true"));
    assert!(instantiate(&log, "iv", INFO.guid, false, 2).is_null());
    assert!(last_message(&log).contains("2 required intermediate variables"));
    assert!(instantiate(&log, "tok", "{other}", false, 0).is_null());
    assert!(last_message(&log).starts_with("[tok] fmi3InstantiateCoSimulation: instantiationToken '{other}' does not match"));
    assert!(instantiate(&log, "", INFO.guid, false, 0).is_null());
    assert!(last_message(&log).contains("instanceName is empty"));
    let env = &log as *const Messages as *mut c_void;
    let me = unsafe { x::instantiate_model_exchange::<Toy>(c"me".as_ptr(), env, Some(keep)) };
    assert!(me.is_null());
    assert_eq!(
        last_message(&log),
        "[me] fmi3InstantiateModelExchange: not supported: Toy is a Co-Simulation FMU only (its model description has no ModelExchange element)"
    );
    assert!(unsafe { x::instantiate_scheduled_execution::<Toy>(c"se".as_ptr(), env, Some(keep)) }.is_null());
    assert!(last_message(&log).starts_with("[se] fmi3InstantiateScheduledExecution: not supported"));
    assert!(log.lock().unwrap().iter().all(|m| m.0 == S::Error && m.1 == "logStatusError"));
}

/// The FMI 3.0 description of the toy, against what its declaration says (written out here):
/// the variables by type, the independent variable, the outputs' dependencies and the
/// initial unknowns' by value reference.
#[test]
fn the_fmi3_description_of_the_toy() {
    let xml = fmi_glue::describe::fmi3(INFO);
    for expected in [
        "fmiVersion=\"3.0\"",
        &format!("instantiationToken=\"{}\"", INFO.guid),
        "<Float64 name=\"time\" valueReference=\"7\" causality=\"independent\" variability=\"continuous\"",
        "<Float64 name=\"k\" valueReference=\"0\" causality=\"parameter\" variability=\"fixed\"",
        "<Float64 name=\"u\" valueReference=\"2\" causality=\"input\" variability=\"continuous\"",
        "<Boolean name=\"positive\" valueReference=\"5\" causality=\"output\" variability=\"discrete\"",
        "<Output valueReference=\"3\" dependencies=\"\"/>",
        "<Output valueReference=\"4\" dependencies=\"2\"/>",
        // knowns of initialization mode: the parameters k, g, the inputs u, hold, and time
        "<InitialUnknown valueReference=\"3\" dependencies=\"0 1 2 6 7\"/>",
        "hasEventMode=\"false\"",
        "Messages of calls that return fmi3Error",
    ] {
        assert!(xml.contains(expected), "missing {expected} in\n{xml}");
    }
    assert!(!xml.contains("<Real") && !xml.contains("guid=") && !xml.contains("fmi2Error"), "{xml}");
    assert_eq!(xml.matches("<InitialUnknown ").count(), 3); // x, y, positive
}

/// The typed getters' and setters' arguments that a master's call does not have (the good path
/// checks them in one branch): NULL arrays with no element pass; otherwise nValues, then
/// valueReferences, then values, each with its message; `time` is read among the Real
/// variables in their order, and a refused value reference beside it is named.
#[test]
fn array_arguments_off_the_good_path_keep_their_order_and_messages() {
    use std::ptr::null_mut;
    let log = Messages::default();
    let c = instantiate(&log, "arr", INFO.guid, false, 0);
    let init = || initialized(c);
    let refused = |status: S, message: &str| {
        assert_eq!(status, S::Error);
        assert_eq!(last_message(&log), message);
        unsafe { x2::reset::<Toy>(c) };
        init();
    };
    init();
    unsafe {
        assert_eq!(x::get_float64::<Toy>(c, null(), 0, null_mut(), 0), S::OK);
        assert_eq!(x::set_float64::<Toy>(c, null(), 0, null(), 0), S::OK);
        assert_eq!(x::get_int32::<Toy>(c, &K, 0, null_mut(), 0), S::OK);
        assert_eq!(x::set_boolean::<Toy>(c, null(), 0, &1u8, 0), S::OK);
        refused(x::set_float64::<Toy>(c, null(), 1, null(), 2),
            "[arr] fmi3SetFloat64: nValues = 2 for nValueReferences = 1: every variable of this FMU is a scalar, so they must be equal");
        refused(x::set_float64::<Toy>(c, null(), 1, null(), 1), "[arr] fmi3SetFloat64: valueReferences is NULL with 1 elements");
        refused(x::get_float64::<Toy>(c, &XS, 1, null_mut(), 1), "[arr] fmi3GetFloat64: values is NULL with 1 elements");
        refused(x::get_int64::<Toy>(c, &K, 1, null_mut(), 1), "[arr] fmi3GetInt64: values is NULL with 1 elements");
    }
    assert_eq!(set(c, U, 1.0), S::OK);
    assert_eq!(step(c, 0.0, 0.25).0, S::OK);
    let x_now = get(c, XS);
    let vrs = [XS, 7, U, 7];
    let mut out = [f64::NAN; 4];
    assert_eq!(unsafe { x::get_float64::<Toy>(c, vrs.as_ptr(), 4, out.as_mut_ptr(), 4) }, S::OK);
    assert_eq!(out, [x_now, 0.25, 1.0, 0.25]);
    let vrs = [7, HOLD];
    assert_eq!(unsafe { x::get_float64::<Toy>(c, vrs.as_ptr(), 2, out.as_mut_ptr(), 2) }, S::Error);
    assert!(last_message(&log).starts_with(&format!("[arr] fmi3GetFloat64: value reference {HOLD} is the Boolean variable")),
        "{}", last_message(&log));
    unsafe { x2::free_instance::<Toy>(c) };
}
