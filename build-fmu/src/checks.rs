//! The generic FMI 2.0 checks build-fmu runs on every FMU it packages (unless `--no-check`),
//! through the C ABI of the built binary: what any Co-Simulation FMU must do whatever its
//! model (FMI 2.0.4, sections 2.1 and 4.2).
//! - start values: after instantiation every variable with a start value reads it back, and a
//!   parameter set before initialization reads back the value set (within 4 units in the last
//!   place: a model may store a value in other units);
//! - state round trip: `fmi2GetFMUstate`/`fmi2SetFMUstate` and `fmi2SerializeFMUstate`/
//!   `fmi2DeSerializeFMUstate` (into another instance) restore every variable and give the
//!   same steps afterwards, bit for bit;
//! - reset: after `fmi2Reset` an instance runs exactly as a new one;
//! - call sequence: calls the state machine does not allow answer `fmi2Error`;
//! - bad arguments: NULL pointers, an unknown value reference, a variable of another type,
//!   a wrong GUID, a foreign FMU state: refused with `fmi2Error` (or NULL), nothing crashes.
//!
//! The instances get inputs a little off their start values, so that the states move.

use fmi_glue::ffi::*;
use fmi_model_description::{Causality, Initial, ModelDescription, ScalarVariable, Start, VarType, Variability};
use std::ffi::{CString, c_void};
use std::ptr::{null, null_mut};

type Vr = Fmi2ValueReference;

/// The functions of `fmi2Functions.h` the checks call.
#[derive(Clone, Copy)]
#[allow(missing_docs)]
pub struct Api {
    pub instantiate: unsafe extern "C" fn(Fmi2String, Fmi2Type, Fmi2String, Fmi2String, *const Fmi2CallbackFunctions, Fmi2Boolean, Fmi2Boolean) -> Fmi2Component,
    pub free_instance: unsafe extern "C" fn(Fmi2Component),
    pub setup_experiment: unsafe extern "C" fn(Fmi2Component, Fmi2Boolean, f64, f64, Fmi2Boolean, f64) -> Fmi2Status,
    pub enter_initialization_mode: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    pub exit_initialization_mode: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    pub terminate: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    pub reset: unsafe extern "C" fn(Fmi2Component) -> Fmi2Status,
    pub get_real: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *mut f64) -> Fmi2Status,
    pub get_integer: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *mut Fmi2Integer) -> Fmi2Status,
    pub get_boolean: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *mut Fmi2Boolean) -> Fmi2Status,
    pub set_real: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *const f64) -> Fmi2Status,
    pub set_integer: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *const Fmi2Integer) -> Fmi2Status,
    pub set_boolean: unsafe extern "C" fn(Fmi2Component, *const Vr, usize, *const Fmi2Boolean) -> Fmi2Status,
    pub get_fmu_state: unsafe extern "C" fn(Fmi2Component, *mut Fmi2FMUstate) -> Fmi2Status,
    pub set_fmu_state: unsafe extern "C" fn(Fmi2Component, Fmi2FMUstate) -> Fmi2Status,
    pub free_fmu_state: unsafe extern "C" fn(Fmi2Component, *mut Fmi2FMUstate) -> Fmi2Status,
    pub serialized_fmu_state_size: unsafe extern "C" fn(Fmi2Component, Fmi2FMUstate, *mut usize) -> Fmi2Status,
    pub serialize_fmu_state: unsafe extern "C" fn(Fmi2Component, Fmi2FMUstate, *mut Fmi2Byte, usize) -> Fmi2Status,
    pub deserialize_fmu_state: unsafe extern "C" fn(Fmi2Component, *const Fmi2Byte, usize, *mut Fmi2FMUstate) -> Fmi2Status,
    pub do_step: unsafe extern "C" fn(Fmi2Component, f64, f64, Fmi2Boolean) -> Fmi2Status,
}

impl Api {
    /// The functions of a loaded FMU binary; the error names a missing one.
    pub fn load(lib: &crate::binary::Library) -> Result<Api, String> {
        fn symbol<F: Copy>(lib: &crate::binary::Library, name: &str) -> Result<F, String> {
            let p: *mut c_void = lib.symbol(name).ok_or_else(|| format!("the binary exports no {name}"))?;
            if size_of::<F>() != size_of::<*mut c_void>() {
                return Err(format!("{name}: not a function pointer"));
            }
            // SAFETY: fmi2Functions.h gives the symbol the signature F (the field it is
            // stored in); F is pointer-sized (checked above).
            Ok(unsafe { std::mem::transmute_copy::<*mut c_void, F>(&p) })
        }
        macro_rules! f {
            ($name:literal) => {
                symbol(lib, $name)?
            };
        }
        Ok(Api {
            instantiate: f!("fmi2Instantiate"),
            free_instance: f!("fmi2FreeInstance"),
            setup_experiment: f!("fmi2SetupExperiment"),
            enter_initialization_mode: f!("fmi2EnterInitializationMode"),
            exit_initialization_mode: f!("fmi2ExitInitializationMode"),
            terminate: f!("fmi2Terminate"),
            reset: f!("fmi2Reset"),
            get_real: f!("fmi2GetReal"),
            get_integer: f!("fmi2GetInteger"),
            get_boolean: f!("fmi2GetBoolean"),
            set_real: f!("fmi2SetReal"),
            set_integer: f!("fmi2SetInteger"),
            set_boolean: f!("fmi2SetBoolean"),
            get_fmu_state: f!("fmi2GetFMUstate"),
            set_fmu_state: f!("fmi2SetFMUstate"),
            free_fmu_state: f!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: f!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: f!("fmi2SerializeFMUstate"),
            deserialize_fmu_state: f!("fmi2DeSerializeFMUstate"),
            do_step: f!("fmi2DoStep"),
        })
    }
}

/// The names of the checks, in the order they run.
pub const CHECKS: [&str; 5] = ["start values", "state round trip", "reset", "call sequence", "bad arguments"];

/// A check that failed: its name and what it found.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// One of [`CHECKS`].
    pub check: &'static str,
    /// What went wrong, naming the call and the variable.
    pub what: String,
}

/// The FMU under check: its functions, its description, and what every instance is created
/// with.
struct Fmu<'a> {
    api: &'a Api,
    md: &'a ModelDescription,
    guid: CString,
    resources: Option<CString>,
    callbacks: Fmi2CallbackFunctions,
    start: f64,
    step: f64,
}

/// Every variable's value, by type (Strings aside), in the description's order.
#[derive(Debug, Clone, PartialEq)]
struct Values {
    real: Vec<u64>,
    integer: Vec<i32>,
    boolean: Vec<i32>,
}

/// An instance, freed when dropped.
struct Instance<'f, 'a> {
    fmu: &'f Fmu<'a>,
    c: Fmi2Component,
}

impl Drop for Instance<'_, '_> {
    fn drop(&mut self) {
        // SAFETY: c came from fmi2Instantiate of this FMU and is freed once.
        unsafe { (self.fmu.api.free_instance)(self.c) }
    }
}

fn status(what: &str, s: Fmi2Status) -> Result<(), String> {
    if matches!(s, Fmi2Status::OK | Fmi2Status::Warning) { Ok(()) } else { Err(format!("{what} returned {s:?}")) }
}

fn refused(what: &str, s: Fmi2Status) -> Result<(), String> {
    if s == Fmi2Status::Error || s == Fmi2Status::Fatal { Ok(()) } else { Err(format!("{what} returned {s:?} instead of Error")) }
}

fn vrs_of(md: &ModelDescription, pick: impl Fn(&ScalarVariable) -> bool) -> Vec<(Vr, String)> {
    md.variables().iter().filter(|v| pick(v)).map(|v| (v.value_reference, v.name.clone())).collect()
}

fn of_type(md: &ModelDescription, t: VarType) -> Vec<(Vr, String)> {
    vrs_of(md, |v| {
        v.var_type() == Some(t) || (t == VarType::Integer && v.var_type() == Some(VarType::Enumeration))
    })
}

/// A value near `start` inside [min, max]: start + 1 % of max(|start|, 1), or below it if that
/// leaves the range, or start.
fn nudged(start: f64, (lo, hi): (Option<f64>, Option<f64>)) -> f64 {
    let d = 1e-2 * start.abs().max(1.0);
    let inside = |x: f64| lo.is_none_or(|lo| x >= lo) && hi.is_none_or(|hi| x <= hi);
    [start + d, start - d].into_iter().find(|&x| inside(x)).unwrap_or(start)
}

impl<'a> Fmu<'a> {
    fn instance(&self) -> Result<Instance<'_, 'a>, String> {
        let name = c"check";
        let res = self.resources.as_ref().map_or(null(), |r| r.as_ptr());
        // SAFETY: every pointer is a NUL-terminated string or the callbacks, alive for the call.
        let c = unsafe { (self.api.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, self.guid.as_ptr(), res, &self.callbacks, 0, 0) };
        if c.is_null() {
            return Err("fmi2Instantiate returned NULL for a valid call".into());
        }
        Ok(Instance { fmu: self, c })
    }

    /// (vr, name, value) of the inputs, each a little off its start value.
    fn nudged_inputs(&self) -> Vec<(Vr, String, Start)> {
        self.md
            .variables()
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .filter_map(|v| {
                let s = match v.start()? {
                    Start::Real(x) => Start::Real(nudged(x, v.range())),
                    other => other,
                };
                Some((v.value_reference, v.name.clone(), s))
            })
            .collect()
    }
}

impl Instance<'_, '_> {
    fn api(&self) -> &Api {
        self.fmu.api
    }

    fn initialize(&self) -> Result<(), String> {
        let t0 = self.fmu.start;
        // SAFETY: a live instance.
        unsafe {
            status("fmi2SetupExperiment", (self.api().setup_experiment)(self.c, 0, 0.0, t0, 0, 0.0))?;
            status("fmi2EnterInitializationMode", (self.api().enter_initialization_mode)(self.c))?;
            self.set_inputs()?;
            status("fmi2ExitInitializationMode", (self.api().exit_initialization_mode)(self.c))
        }
    }

    fn set_inputs(&self) -> Result<(), String> {
        for (vr, name, value) in self.fmu.nudged_inputs() {
            // SAFETY: one value reference, one value.
            let s = unsafe {
                match value {
                    Start::Real(x) => (self.api().set_real)(self.c, &vr, 1, &x),
                    Start::Integer(k) => (self.api().set_integer)(self.c, &vr, 1, &k),
                    Start::Boolean(b) => (self.api().set_boolean)(self.c, &vr, 1, &Fmi2Boolean::from(b)),
                    Start::String(_) => continue,
                }
            };
            status(&format!("setting input '{name}'"), s)?;
        }
        Ok(())
    }

    fn values(&self) -> Result<Values, String> {
        let vrs = |t| of_type(self.fmu.md, t).into_iter().map(|v| v.0).collect::<Vec<Vr>>();
        let vr = vrs(VarType::Real);
        let mut real = vec![0.0; vr.len()];
        // SAFETY: buffers of the lengths given.
        status("fmi2GetReal of every Real", unsafe { (self.api().get_real)(self.c, vr.as_ptr(), vr.len(), real.as_mut_ptr()) })?;
        let vi = vrs(VarType::Integer);
        let mut integer = vec![0; vi.len()];
        // SAFETY: as above.
        status("fmi2GetInteger of every Integer", unsafe { (self.api().get_integer)(self.c, vi.as_ptr(), vi.len(), integer.as_mut_ptr()) })?;
        let vb = vrs(VarType::Boolean);
        let mut boolean = vec![0; vb.len()];
        // SAFETY: as above.
        status("fmi2GetBoolean of every Boolean", unsafe { (self.api().get_boolean)(self.c, vb.as_ptr(), vb.len(), boolean.as_mut_ptr()) })?;
        Ok(Values { real: real.iter().map(|x| x.to_bits()).collect(), integer, boolean })
    }

    /// `n` steps from `t`, with every variable's value after each.
    fn run(&self, t: f64, n: usize) -> Result<Vec<Values>, String> {
        let h = self.fmu.step;
        (0..n)
            .map(|k| {
                let tk = t + k as f64 * h;
                // SAFETY: a live instance.
                status(&format!("fmi2DoStep at t = {tk}"), unsafe { (self.api().do_step)(self.c, tk, h, 1) })?;
                self.values()
            })
            .collect()
    }
}

/// Names the first variable that differs between `a` and `b`.
fn difference(md: &ModelDescription, a: &Values, b: &Values) -> Option<String> {
    let reals = of_type(md, VarType::Real);
    for ((x, y), (_, name)) in a.real.iter().zip(&b.real).zip(&reals) {
        if x != y {
            return Some(format!("'{name}' is {} instead of {}", f64::from_bits(*y), f64::from_bits(*x)));
        }
    }
    let ints = of_type(md, VarType::Integer);
    for ((x, y), (_, name)) in a.integer.iter().zip(&b.integer).zip(&ints) {
        if x != y {
            return Some(format!("'{name}' is {y} instead of {x}"));
        }
    }
    let bools = of_type(md, VarType::Boolean);
    for ((x, y), (_, name)) in a.boolean.iter().zip(&b.boolean).zip(&bools) {
        if x != y {
            return Some(format!("'{name}' is {y} instead of {x}"));
        }
    }
    None
}

fn same_run(md: &ModelDescription, what: &str, expected: &[Values], got: &[Values]) -> Result<(), String> {
    for (k, (a, b)) in expected.iter().zip(got).enumerate() {
        if let Some(d) = difference(md, a, b) {
            return Err(format!("{what}, after step {}: {d}", k + 1));
        }
    }
    Ok(())
}

fn start_values(f: &Fmu) -> Result<(), String> {
    let i = f.instance()?;
    // Parameters set to another value before initialization must read back that value.
    let changed: Vec<(Vr, String, f64)> = f
        .md
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Parameter && v.initial() == Some(Initial::Exact))
        .filter_map(|v| match v.start()? {
            Start::Real(x) if v.variability() != Variability::Constant => {
                Some((v.value_reference, v.name.clone(), nudged(x, v.range())))
            }
            _ => None,
        })
        .collect();
    let half = changed.len() / 2; // the other half keeps its start value
    for (vr, name, x) in &changed[..half] {
        // SAFETY: one value reference, one value.
        status(&format!("setting parameter '{name}'"), unsafe { (f.api.set_real)(i.c, vr, 1, x) })?;
    }
    // SAFETY: a live instance.
    unsafe {
        status("fmi2SetupExperiment", (f.api.setup_experiment)(i.c, 0, 0.0, f.start, 0, 0.0))?;
        status("fmi2EnterInitializationMode", (f.api.enter_initialization_mode)(i.c))?;
    }
    for v in f.md.variables() {
        let vr = v.value_reference;
        let set = changed[..half].iter().find(|c| c.0 == vr);
        let expected = match (set, v.start()) {
            (Some(c), _) => Start::Real(c.2),
            (None, Some(s)) if v.initial() != Some(Initial::Calculated) => s,
            _ => continue,
        };
        // SAFETY: one value reference, one value each.
        let (s, got) = unsafe {
            match expected {
                Start::Real(_) => {
                    let mut x = f64::NAN;
                    ((f.api.get_real)(i.c, &vr, 1, &mut x), Start::Real(x))
                }
                Start::Integer(_) => {
                    let mut k = 0;
                    ((f.api.get_integer)(i.c, &vr, 1, &mut k), Start::Integer(k))
                }
                Start::Boolean(_) => {
                    let mut b = 0;
                    ((f.api.get_boolean)(i.c, &vr, 1, &mut b), Start::Boolean(b != 0))
                }
                Start::String(_) => continue,
            }
        };
        status(&format!("getting '{}' in initialization mode", v.name), s)?;
        let what = if set.is_some() { "the value set before initialization" } else { "its start value" };
        let same = match (&got, &expected) {
            // A few units in the last place: a model that stores a parameter in other units
            // (rpm as rad/s) reads it back through two roundings.
            (Start::Real(a), Start::Real(b)) => a == b || (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()),
            (a, b) => a == b,
        };
        if !same {
            return Err(format!("'{}' reads {got:?} in initialization mode, not {what} {expected:?}", v.name));
        }
    }
    Ok(())
}

fn state_round_trip(f: &Fmu) -> Result<(), String> {
    let (api, md) = (f.api, f.md);
    let a = f.instance()?;
    a.initialize()?;
    a.run(f.start, 3)?;
    let t = f.start + 3.0 * f.step;
    let mut s: Fmi2FMUstate = null_mut();
    // SAFETY: a live instance, a place for the state.
    status("fmi2GetFMUstate", unsafe { (api.get_fmu_state)(a.c, &mut s) })?;
    let snapshot = a.values()?;
    let reference = a.run(t, 5)?;
    // SAFETY: s is a state of this instance.
    status("fmi2SetFMUstate", unsafe { (api.set_fmu_state)(a.c, s) })?;
    if let Some(d) = difference(md, &snapshot, &a.values()?) {
        return Err(format!("after fmi2SetFMUstate {d}"));
    }
    same_run(md, "the steps after fmi2SetFMUstate", &reference, &a.run(t, 5)?)?;
    let mut size = 0usize;
    // SAFETY: s is a state of this instance; the buffer has `size` bytes.
    let bytes = unsafe {
        status("fmi2SerializedFMUstateSize", (api.serialized_fmu_state_size)(a.c, s, &mut size))?;
        let mut bytes = vec![0u8; size];
        status("fmi2SerializeFMUstate", (api.serialize_fmu_state)(a.c, s, bytes.as_mut_ptr().cast(), size))?;
        status("fmi2FreeFMUstate", (api.free_fmu_state)(a.c, &mut s))?;
        bytes
    };
    let b = f.instance()?;
    b.initialize()?;
    let mut s2: Fmi2FMUstate = null_mut();
    // SAFETY: the bytes fmi2SerializeFMUstate wrote; s2 is b's.
    unsafe {
        status("fmi2DeSerializeFMUstate", (api.deserialize_fmu_state)(b.c, bytes.as_ptr().cast(), bytes.len(), &mut s2))?;
        status("fmi2SetFMUstate of the deserialized state", (api.set_fmu_state)(b.c, s2))?;
        status("fmi2FreeFMUstate", (api.free_fmu_state)(b.c, &mut s2))?;
    }
    if let Some(d) = difference(md, &snapshot, &b.values()?) {
        return Err(format!("after fmi2SerializeFMUstate, fmi2DeSerializeFMUstate and fmi2SetFMUstate into another instance, {d}"));
    }
    same_run(md, "the steps of another instance after fmi2DeSerializeFMUstate", &reference, &b.run(t, 5)?)
}

fn reset(f: &Fmu) -> Result<(), String> {
    let fresh = f.instance()?;
    fresh.initialize()?;
    let reference = fresh.run(f.start, 4)?;
    let a = f.instance()?;
    // Another value of a parameter before the first run: reset must bring back its start.
    if let Some((vr, name, x)) = f.md.variables().iter().find_map(|v| match v.start() {
        Some(Start::Real(x)) if v.causality == Causality::Parameter && v.initial() == Some(Initial::Exact) => {
            Some((v.value_reference, v.name.clone(), nudged(x, v.range())))
        }
        _ => None,
    }) {
        // SAFETY: one value reference, one value.
        status(&format!("setting parameter '{name}'"), unsafe { (f.api.set_real)(a.c, &vr, 1, &x) })?;
    }
    a.initialize()?;
    a.run(f.start, 6)?;
    // SAFETY: a live instance.
    status("fmi2Reset after steps", unsafe { (f.api.reset)(a.c) })?;
    a.initialize().map_err(|e| format!("after fmi2Reset, {e}"))?;
    same_run(f.md, "after fmi2Reset, the steps", &reference, &a.run(f.start, 4)?)
}

fn call_sequence(f: &Fmu) -> Result<(), String> {
    let api = f.api;
    let (h, t0) = (f.step, f.start);
    let output = vrs_of(f.md, |v| v.causality == Causality::Output && v.var_type() == Some(VarType::Real)).pop();
    let fixed = vrs_of(f.md, |v| {
        v.causality == Causality::Parameter && v.variability() == Variability::Fixed && v.var_type() == Some(VarType::Real)
    })
    .pop();
    let real = of_type(f.md, VarType::Real).pop();
    // (what, how far to bring the instance: 0 instantiated, 1 initialization mode, 2 stepping,
    // 3 terminated, the illegal call)
    type Probe<'p> = (String, u8, Box<dyn Fn(Fmi2Component) -> Fmi2Status + 'p>);
    let mut probes: Vec<Probe> = vec![
        // SAFETY (every probe): a live instance, pointers to locals.
        ("fmi2DoStep before initialization".into(), 0, Box::new(|c| unsafe { (api.do_step)(c, t0, h, 1) })),
        ("fmi2ExitInitializationMode before fmi2EnterInitializationMode".into(), 0, Box::new(|c| unsafe { (api.exit_initialization_mode)(c) })),
        ("fmi2EnterInitializationMode twice".into(), 1, Box::new(|c| unsafe { (api.enter_initialization_mode)(c) })),
        ("fmi2DoStep in initialization mode".into(), 1, Box::new(|c| unsafe { (api.do_step)(c, t0, h, 1) })),
        ("fmi2SetupExperiment after initialization".into(), 2, Box::new(|c| unsafe { (api.setup_experiment)(c, 0, 0.0, t0, 0, 0.0) })),
        ("fmi2EnterInitializationMode after initialization".into(), 2, Box::new(|c| unsafe { (api.enter_initialization_mode)(c) })),
        ("fmi2DoStep after fmi2Terminate".into(), 3, Box::new(|c| unsafe { (api.do_step)(c, t0, h, 1) })),
    ];
    if let Some((vr, name)) = &real {
        let what = format!("fmi2GetReal('{name}') before initialization");
        probes.push((what, 0, Box::new(move |c| {
            let mut x = 0.0;
            unsafe { (api.get_real)(c, vr, 1, &mut x) }
        })));
    }
    if let Some((vr, name)) = &output {
        let what = format!("fmi2SetReal of the output '{name}'");
        probes.push((what, 2, Box::new(move |c| unsafe { (api.set_real)(c, vr, 1, &0.0) })));
    }
    if let Some((vr, name)) = &fixed {
        let what = format!("fmi2SetReal of the fixed parameter '{name}' after initialization");
        probes.push((what, 2, Box::new(move |c| unsafe { (api.set_real)(c, vr, 1, &0.0) })));
    }
    for (what, phase, call) in probes {
        let i = f.instance()?;
        if phase == 1 {
            // SAFETY: a live instance.
            unsafe {
                status("fmi2SetupExperiment", (api.setup_experiment)(i.c, 0, 0.0, t0, 0, 0.0))?;
                status("fmi2EnterInitializationMode", (api.enter_initialization_mode)(i.c))?;
            }
        } else if phase >= 2 {
            i.initialize()?;
            i.run(t0, 1)?;
        }
        if phase == 3 {
            // SAFETY: a live instance.
            status("fmi2Terminate", unsafe { (api.terminate)(i.c) })?;
        }
        refused(&what, call(i.c))?;
    }
    Ok(())
}

fn bad_arguments(f: &Fmu) -> Result<(), String> {
    let api = f.api;
    let mut x = [0.0f64; 2];
    let mut k = [0i32; 2];
    // SAFETY (this block): every call is one the standard lets an importer make with these
    // arguments; a conforming FMU refuses them without dereferencing a NULL.
    unsafe {
        let n = null_mut();
        refused("fmi2SetupExperiment(NULL instance)", (api.setup_experiment)(n, 0, 0.0, f.start, 0, 0.0))?;
        refused("fmi2EnterInitializationMode(NULL instance)", (api.enter_initialization_mode)(n))?;
        refused("fmi2DoStep(NULL instance)", (api.do_step)(n, f.start, f.step, 1))?;
        refused("fmi2GetReal(NULL instance)", (api.get_real)(n, &0, 1, x.as_mut_ptr()))?;
        refused("fmi2SetReal(NULL instance)", (api.set_real)(n, &0, 1, x.as_ptr()))?;
        refused("fmi2Reset(NULL instance)", (api.reset)(n))?;
        refused("fmi2GetFMUstate(NULL instance)", (api.get_fmu_state)(n, &mut null_mut()))?;
        (api.free_instance)(n);
        let wrong_guid = c"{00000000-0000-0000-0000-000000000000}";
        let res = f.resources.as_ref().map_or(null(), |r| r.as_ptr());
        let inst = |name: *const Fmi2Char, ty, guid: *const Fmi2Char, cb: *const Fmi2CallbackFunctions| {
            let c = (api.instantiate)(name, ty, guid, res, cb, 0, 0);
            if !c.is_null() {
                (api.free_instance)(c);
            }
            c.is_null()
        };
        let name = c"check".as_ptr();
        for (what, is_null) in [
            ("fmi2Instantiate with another GUID", inst(name, FMI2_CO_SIMULATION, wrong_guid.as_ptr(), &f.callbacks)),
            ("fmi2Instantiate with a NULL GUID", inst(name, FMI2_CO_SIMULATION, null(), &f.callbacks)),
            ("fmi2Instantiate with a NULL instance name", inst(null(), FMI2_CO_SIMULATION, f.guid.as_ptr(), &f.callbacks)),
            ("fmi2Instantiate with NULL callbacks", inst(name, FMI2_CO_SIMULATION, f.guid.as_ptr(), null())),
        ] {
            if !is_null {
                return Err(format!("{what} returned an instance instead of NULL"));
            }
        }
        if f.md.model_exchange.is_none() && !inst(name, FMI2_MODEL_EXCHANGE, f.guid.as_ptr(), &f.callbacks) {
            return Err("fmi2Instantiate as Model Exchange (the FMU declares Co-Simulation only) returned an instance".into());
        }
    }
    let all: Vec<Vr> = f.md.variables().iter().map(|v| v.value_reference).collect();
    let unknown = all.iter().max().map_or(0, |m| m.saturating_add(1));
    let real = of_type(f.md, VarType::Real).pop();
    let integer = of_type(f.md, VarType::Integer).pop();
    type Probe<'p> = (String, Box<dyn Fn(Fmi2Component) -> Fmi2Status + 'p>);
    let mut probes: Vec<Probe> = Vec::new();
    let xp = x.as_mut_ptr();
    let kp = k.as_mut_ptr();
    // SAFETY (every probe): a live instance; the buffers are locals of two elements.
    probes.push((format!("fmi2GetReal of the unknown value reference {unknown}"), Box::new(move |c| unsafe { (api.get_real)(c, &unknown, 1, xp) })));
    probes.push(("fmi2GetFMUstate with a NULL state pointer".into(), Box::new(|c| unsafe { (api.get_fmu_state)(c, null_mut()) })));
    probes.push(("fmi2SetFMUstate(NULL state)".into(), Box::new(|c| unsafe { (api.set_fmu_state)(c, null_mut()) })));
    probes.push((
        "fmi2DeSerializeFMUstate of 64 bytes that are no state".into(),
        Box::new(|c| {
            let junk = [0xA5u8; 64];
            let mut s: Fmi2FMUstate = null_mut();
            unsafe { (api.deserialize_fmu_state)(c, junk.as_ptr().cast(), junk.len(), &mut s) }
        }),
    ));
    probes.push(("fmi2DeSerializeFMUstate of NULL bytes".into(), Box::new(|c| unsafe { (api.deserialize_fmu_state)(c, null(), 8, &mut null_mut()) })));
    if let Some((vr, name)) = &real {
        probes.push((format!("fmi2GetReal('{name}') into a NULL array"), Box::new(move |c| unsafe { (api.get_real)(c, vr, 1, null_mut()) })));
        probes.push((format!("fmi2GetReal with a NULL value reference array ('{name}')"), Box::new(move |c| unsafe { (api.get_real)(c, null(), 1, xp) })));
        probes.push((format!("fmi2GetInteger of the Real '{name}'"), Box::new(move |c| unsafe { (api.get_integer)(c, vr, 1, kp) })));
        probes.push((format!("fmi2SetReal('{name}') from a NULL array"), Box::new(move |c| unsafe { (api.set_real)(c, vr, 1, null()) })));
    }
    if let Some((vr, name)) = &integer {
        probes.push((format!("fmi2GetReal of the Integer '{name}'"), Box::new(move |c| unsafe { (api.get_real)(c, vr, 1, xp) })));
    }
    for (what, call) in probes {
        let i = f.instance()?;
        i.initialize()?;
        refused(&what, call(i.c))?;
    }
    Ok(())
}

type Check = fn(&Fmu) -> Result<(), String>;

/// Runs every check on the FMU whose functions are `api` and whose description is `md`;
/// `resources` is the `file:` URI of its resources folder; `starting` is told each check's
/// name before it runs. Returns the checks that failed.
pub fn run(api: &Api, md: &ModelDescription, resources: Option<&str>, starting: &mut dyn FnMut(&str)) -> Result<Vec<Failure>, String> {
    let de = md.default_experiment.as_ref();
    let start = de.and_then(|d| d.start_time).unwrap_or(0.0);
    let step = de
        .and_then(|d| d.step_size)
        .or_else(|| Some((de?.stop_time? - start) / 100.0))
        .filter(|h| h.is_finite() && *h > 0.0)
        .unwrap_or(1e-3);
    let fmu = Fmu {
        api,
        md,
        guid: CString::new(md.guid.as_str()).map_err(|_| "the GUID has a NUL byte")?,
        resources: resources.map(CString::new).transpose().map_err(|_| "the resource URI has a NUL byte")?,
        callbacks: Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: Some(libc::calloc),
            free_memory: Some(libc::free),
            step_finished: None,
            component_environment: null_mut(),
        },
        start,
        step,
    };
    let checks: [Check; 5] = [start_values, state_round_trip, reset, call_sequence, bad_arguments];
    Ok(CHECKS
        .iter()
        .zip(checks)
        .filter_map(|(&check, f)| {
            starting(check);
            f(&fmu).err().map(|what| Failure { check, what })
        })
        .collect())
}

#[cfg(test)]
mod tests;
