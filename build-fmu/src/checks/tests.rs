//! The checks on a toy FMU of the glue, called in this process through its exported C
//! functions: as exported, it passes every check; with one function broken as an FMU could
//! break it, exactly the check of that rule fails, saying what it saw.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
use super::*;
use fmi_glue::{Log, Model, ModelError, ModelInfo, decl};
use serde::{Deserialize, Serialize};

fmi_glue::model! {
    /// dx/dt = k u; positive = x > 0.
    Toy { events: "none", experiment: (0.0, 1.0, 0.1) }
    /// gain
    k: decl::Real::parameter(2.0).range(0.0, 10.0);
    /// a count
    n: decl::Integer::parameter(3);
    /// input
    u: decl::Real::input(1.0);
    /// integral of k u
    x: decl::Real::output().depends(&[]);
    /// x > 0
    positive: decl::Boolean::output().depends(&[]);
}

#[derive(Clone, Serialize, Deserialize)]
struct Toy {
    k: f64,
    n: i32,
    u: f64,
    x: f64,
}

impl Model for Toy {
    const INFO: &'static ModelInfo = &MODEL_INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(Toy { k: 0.0, n: 0, u: 0.0, x: 0.0 })
    }
    fn get_real(&self, vr: u32) -> Option<f64> {
        [self.k, f64::NAN, self.u, self.x].get(vr as usize).copied().filter(|_| vr != vr::n)
    }
    fn set_real(&mut self, vr: u32, v: f64) -> bool {
        match vr {
            vr::k => self.k = v,
            vr::u => self.u = v,
            _ => return false,
        }
        true
    }
    fn get_integer(&self, vr: u32) -> Option<i32> {
        (vr == vr::n).then_some(self.n)
    }
    fn set_integer(&mut self, vr: u32, v: i32) -> bool {
        (vr == vr::n).then(|| self.n = v).is_some()
    }
    fn get_boolean(&self, vr: u32) -> Option<bool> {
        (vr == vr::positive).then_some(self.x > 0.0)
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.x = 0.0;
        Ok(())
    }
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.x += self.k * self.u * h;
        Ok(())
    }
}

fmi_glue::export_fmu!(Toy);
use fmi2_exports as e;

fn api() -> Api {
    Api {
        instantiate: e::fmi2Instantiate,
        free_instance: e::fmi2FreeInstance,
        setup_experiment: e::fmi2SetupExperiment,
        enter_initialization_mode: e::fmi2EnterInitializationMode,
        exit_initialization_mode: e::fmi2ExitInitializationMode,
        terminate: e::fmi2Terminate,
        reset: e::fmi2Reset,
        get_real: e::fmi2GetReal,
        get_integer: e::fmi2GetInteger,
        get_boolean: e::fmi2GetBoolean,
        set_real: e::fmi2SetReal,
        set_integer: e::fmi2SetInteger,
        set_boolean: e::fmi2SetBoolean,
        get_fmu_state: e::fmi2GetFMUstate,
        set_fmu_state: e::fmi2SetFMUstate,
        free_fmu_state: e::fmi2FreeFMUstate,
        serialized_fmu_state_size: e::fmi2SerializedFMUstateSize,
        serialize_fmu_state: e::fmi2SerializeFMUstate,
        deserialize_fmu_state: e::fmi2DeSerializeFMUstate,
        do_step: e::fmi2DoStep,
    }
}

fn failures(api: Api) -> Vec<(&'static str, String)> {
    let md = ModelDescription::parse(&fmi_glue::describe::fmi2(&MODEL_INFO), "toy").unwrap();
    run(&api, &md, None, &mut |_| {}).unwrap().into_iter().map(|f| (f.check, f.what)).collect()
}

#[test]
fn the_toy_as_exported_passes_every_check() {
    assert_eq!(failures(api()), vec![]);
}

/// A getter that answers 0 for every Real.
unsafe extern "C" fn zero_reals(c: Fmi2Component, vr: *const Vr, n: usize, v: *mut f64) -> Fmi2Status {
    let s = unsafe { e::fmi2GetReal(c, vr, n, v) };
    if s == Fmi2Status::OK {
        unsafe { std::slice::from_raw_parts_mut(v, n) }.fill(0.0);
    }
    s
}
/// fmi2SetFMUstate that restores nothing (and refuses a NULL state, as it should).
unsafe extern "C" fn keep_state(c: Fmi2Component, s: Fmi2FMUstate) -> Fmi2Status {
    if s.is_null() { unsafe { e::fmi2SetFMUstate(c, s) } } else { Fmi2Status::OK }
}
/// fmi2Reset that resets nothing (and refuses a NULL instance).
unsafe extern "C" fn no_reset(c: Fmi2Component) -> Fmi2Status {
    if c.is_null() { unsafe { e::fmi2Reset(c) } } else { Fmi2Status::OK }
}
/// fmi2DoStep that answers OK in any state (and does nothing).
unsafe extern "C" fn always_step(c: Fmi2Component, t: f64, h: f64, np: Fmi2Boolean) -> Fmi2Status {
    if c.is_null() { unsafe { e::fmi2DoStep(c, t, h, np) } } else { Fmi2Status::OK }
}
/// fmi2GetReal that answers OK for NULL arrays (without reading them).
unsafe extern "C" fn null_ok(c: Fmi2Component, vr: *const Vr, n: usize, v: *mut f64) -> Fmi2Status {
    if vr.is_null() || v.is_null() { Fmi2Status::OK } else { unsafe { e::fmi2GetReal(c, vr, n, v) } }
}

#[test]
fn each_check_fails_on_an_fmu_that_breaks_its_rule() {
    let cases: [(&str, Api, &str); 5] = [
        ("start values", Api { get_real: zero_reals, ..api() }, "'k' reads Real(0.0) in initialization mode, not"),
        ("state round trip", Api { set_fmu_state: keep_state, ..api() }, "after fmi2SetFMUstate 'x' is"),
        ("reset", Api { reset: no_reset, ..api() }, "after fmi2Reset, fmi2SetupExperiment returned Error"),
        ("call sequence", Api { do_step: always_step, ..api() }, "fmi2DoStep before initialization returned OK instead of Error"),
        ("bad arguments", Api { get_real: null_ok, ..api() }, "into a NULL array returned OK instead of Error"),
    ];
    for (check, broken, message) in cases {
        let found = failures(broken);
        assert_eq!(found.iter().map(|f| f.0).collect::<Vec<_>>(), [check], "{found:?}");
        assert!(found[0].1.contains(message), "{check}: {}", found[0].1);
    }
}
