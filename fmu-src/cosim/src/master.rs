//! The co-simulation algorithm: a fixed communication step, time kept as an integer count of
//! steps, three orderings (see [`Ordering`]), initial values exchanged during initialization,
//! and results recorded at an output interval.
//!
//! Initialization, whatever the ordering: every instance is instantiated, given the
//! experiment (`fmi2SetupExperiment`), then its parameters and the values its inputs hold from
//! the system, then enters initialization mode (the order of fmpy and libcosim: an FMU may reset
//! in `fmi2SetupExperiment` what was set before it). In initialization mode the connected values
//! are exchanged by repeated passes over the connections until nothing changes, so that direct
//! feedthrough (an output that depends on an input without a step) is propagated whatever the
//! order of the connections, as libcosim's initialization does with its passes; a loop of direct
//! feedthroughs (an algebraic loop) that does not settle is an error naming the connections.
//! The same exchange follows `fmi2ExitInitializationMode`. (fmpy.ssp exchanges nothing before its
//! first step: its inputs hold 0 there.)
//!
//! A step sets each instance's inputs in one call per type (`plan::Sets`), but not a type whose
//! values are, bit for bit, those the last such call set, with no call since that may have
//! changed the inputs (every set, and initialization, reset and terminate, counted by
//! `Slave::input_changes`): an input keeps its value until it is set again (FMI 2.0 and 3.0),
//! so the call would change nothing. The discrete inputs change a few times a cycle.

use crate::ssp::{System, Transformation, Value};
use crate::{Error, Fmu, Slave, Step, guard};
use fmi_model_description::{Causality, ValueType, VarType};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod plan;
use plan::{InputPlan, OnDemand, Pass, Reads};

/// How the components are stepped within one communication step. The default is
/// [`Ordering::GaussSeidel`] (the `hev` command's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ordering {
    /// Jacobi as fmpy.ssp, libcosim and ecos run it: one pass per communication step, every
    /// connected output read at t (before any input is set), then every input set, then every
    /// component steps; the outputs are recorded as they are after the step. An output with
    /// direct feedthrough reaches its destination one step late (the value its source had with
    /// the inputs of the previous step), and so does every value around an algebraic loop: the
    /// loop is not solved, nor refused.
    Jacobi,
    /// Jacobi with the values exchanged to a fixed point at each communication point: the
    /// inputs set from the outputs at t, the outputs read again, until no value moves (relative
    /// 1e-10), so that direct feedthrough is propagated within the step; then every component
    /// steps, and before a row is recorded the exchange is run again. An algebraic loop converges
    /// as a fixed-point iteration, or, if it does not settle in 500 passes, stops the run with an
    /// error naming the connections still moving.
    JacobiIterated,
    /// Components step one after the other, sources first (the order a depth-first search along
    /// the connections gives; the feedback connections, which every closed-loop system has, are
    /// cut where the search meets them). Each component's inputs are set just before its step,
    /// from its sources as they are then: the outputs at t + h of the components already stepped
    /// (direct feedthrough included), at t of the others (the feedback connections: an algebraic
    /// loop is broken there, its value one step late). Before a row is recorded the values are
    /// exchanged to a fixed point as in [`Ordering::JacobiIterated`], so that a row shows the
    /// outputs with the inputs they are computed with; the inputs are set back after the row, so
    /// that the results do not depend on the output interval.
    #[default]
    GaussSeidel,
}

impl std::str::FromStr for Ordering {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "jacobi" => Ok(Ordering::Jacobi),
            "jacobi-iterated" => Ok(Ordering::JacobiIterated),
            "gauss-seidel" | "gaussseidel" | "gs" => Ok(Ordering::GaussSeidel),
            _ => Err(format!("unknown ordering '{s}' (use jacobi, jacobi-iterated or gauss-seidel)")),
        }
    }
}

/// How a system is run: the time span, the communication step, the ordering, what is recorded.
///
/// [`Options::default`] runs from 0 s to 1 s (fmpy's stop time where the FMU gives none) with a
/// 1 ms communication step (the `hev` command's), Gauss-Seidel, every step recorded, no
/// extrapolation, and records nothing: set [`Options::record`] (e.g. to [`outputs`]).
#[derive(Debug, Clone)]
pub struct Options {
    /// The start time \[s\].
    pub start: f64,
    /// The stop time \[s\]: `stop - start` must be a whole number of steps.
    pub stop: f64,
    /// The communication step \[s\].
    pub step: f64,
    /// How the components are stepped within a communication step.
    pub ordering: Ordering,
    /// Record every `output_every` communication steps (and the last one).
    pub output_every: u64,
    /// Variables to record, as `component.variable`.
    pub record: Vec<String>,
    /// First-order input extrapolation: a continuous Real input gets, for the step from t_k,
    /// the value of its source extrapolated linearly from t_(k-1) and t_k to the middle of the
    /// step, u_k + (u_k - u_(k-1))/2, instead of u_k held (only where the source has not
    /// stepped yet: all links with the iterated Jacobi, the feedback links with Gauss-Seidel).
    /// [`Ordering::Jacobi`] extrapolates only the outputs that depend on no input of their FMU
    /// (by its ModelStructure): the others are a step late already, around an algebraic loop
    /// too, and extrapolating them was measured wrong (the parallel car over 150 s of NEDC at
    /// 5 ms: fuel 84 % off the monolithic reference with them extrapolated, 0.23 % held, 0.19 %
    /// with only the others extrapolated).
    pub extrapolate: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { start: 0.0, stop: 1.0, step: 1e-3, ordering: Ordering::default(), output_every: 1, record: Vec::new(), extrapolate: false }
    }
}

/// Receives the results as they are computed.
pub trait Recorder {
    /// The names of the recorded variables ([`Options::record`], in order), before any row.
    fn header(&mut self, names: &[String]) -> std::io::Result<()>;
    /// A row: the time \[s\] and the recorded variables' values, in the header's order (a
    /// Boolean as 0 or 1, an integer as a double).
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()>;
    /// Flushes; called on success and on failure, so what was computed stays readable.
    fn finish(&mut self) -> std::io::Result<()>;
    /// Asked after each step: `true` ends the run there, with a row recorded at that step (the
    /// instances terminated, the run's [`RunStats::end_time`] that row's time), e.g. when the
    /// recorded values show that going on is pointless, or the user interrupted the run.
    fn stop_requested(&self) -> bool {
        false
    }
    /// A row where some recorded variables are Strings: `texts[i]` is the value of the i-th
    /// recorded variable where it is a String (`values[i]` is NaN there). A recorder that cannot
    /// keep text refuses (the default), so that no String is recorded as a number or dropped.
    fn row_text(&mut self, time: f64, values: &[f64], texts: &[Option<String>]) -> std::io::Result<()> {
        let _ = (time, values, texts);
        Err(std::io::Error::other("this recorder cannot record String variables"))
    }
    /// Whether the caller computes a summary figure from the `column`-th recorded variable: a
    /// value there that is not a finite number is an error naming the FMU, the variable and the
    /// time (no figure computed from it could be right); elsewhere it is recorded, with a
    /// [`warning`](Recorder::warn).
    fn feeds_summary(&self, column: usize) -> bool {
        let _ = column;
        false
    }
    /// Something the user should know about the results (e.g. a recorded value that is not a
    /// finite number): written to stderr unless the recorder keeps it elsewhere.
    fn warn(&mut self, message: &str) {
        eprintln!("warning: {message}");
    }
}

/// A recorder that keeps nothing: a run wanted for its statistics or its end alone.
pub struct NoRecording;

impl Recorder for NoRecording {
    fn header(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, _: &[f64]) -> std::io::Result<()> {
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

// results.csv (written through the `csv` crate, see [`crate::csvout`]).
pub use crate::csvout::{CsvRecorder, csv_number};

/// The opened FMUs of a system (each FMU file once, however many components use it).
pub struct Loaded {
    fmus: Vec<Fmu>,
    component_fmu: Vec<usize>,
}

impl Loaded {
    /// `fmu_paths[i]` is the FMU of `system.components[i]`.
    pub fn open(fmu_paths: &[PathBuf]) -> Result<Loaded, Error> {
        Loaded::open_as(fmu_paths, fmu_paths)
    }

    /// [`Loaded::open`], each FMU named `names[i]` in messages (see [`Fmu::open_as`]).
    pub fn open_as(fmu_paths: &[PathBuf], names: &[PathBuf]) -> Result<Loaded, Error> {
        Loaded::open_known(fmu_paths, names, &mut |_| None)
    }

    /// [`Loaded::open_as`], each FMU's description taken from `known(path)` where it gives
    /// the archive's (see [`Fmu::open_known`]).
    pub fn open_known(fmu_paths: &[PathBuf], names: &[PathBuf], known: &mut dyn FnMut(&Path) -> Option<(String, crate::ModelDescription)>) -> Result<Loaded, Error> {
        let mut fmus: Vec<Fmu> = Vec::new();
        let mut seen: HashMap<PathBuf, usize> = HashMap::new();
        // the same path given again needs no canonicalization (40 000 components of one FMU)
        let mut given: HashMap<&PathBuf, usize> = HashMap::new();
        let mut component_fmu = Vec::new();
        for (i, p) in fmu_paths.iter().enumerate() {
            if let Some(&idx) = given.get(p) {
                component_fmu.push(idx);
                continue;
            }
            let canon = p.canonicalize().unwrap_or_else(|_| p.clone());
            let idx = match seen.get(&canon) {
                Some(&i) => i,
                None => {
                    fmus.push(Fmu::open_known(p, names.get(i).unwrap_or(p), known(p))?);
                    seen.insert(canon, fmus.len() - 1);
                    fmus.len() - 1
                }
            };
            given.insert(p, idx);
            component_fmu.push(idx);
        }
        Ok(Loaded { fmus, component_fmu })
    }

    /// The FMU of component `i`.
    pub fn fmu(&self, i: usize) -> Option<&Fmu> {
        self.fmus.get(*self.component_fmu.get(i)?)
    }
}

#[derive(Debug, Clone, Copy)]
struct Port {
    slave: usize,
    vr: u32,
    ty: VarType,
    /// The type as the FMU declares it (FMI 3.0's sizes), by which the instance is called.
    kind: ValueType,
}

struct Link {
    from: Port,
    to: Port,
    last: Option<f64>,
    /// The destination is a continuous Real input (a candidate for extrapolation).
    continuous: bool,
    /// The source output depends directly on an input of its FMU (see
    /// [`outputs_without_feedthrough`]).
    feedthrough: bool,
    /// The source's value at the previous and the current communication point (transformed:
    /// a linear transformation and the extrapolation commute).
    history: [Option<f64>; 2],
    /// The destination's declared range: an extrapolated value is kept inside it.
    range: (f64, f64),
    /// The index of the connection in the system.
    connection: usize,
    /// The connection's transformation (the system's, copied here for the exchange loops).
    transformation: Option<Transformation>,
    /// The values of the items of the source's type where it is an Enumeration: a value that is
    /// none of them is no value of the source (the link is then not plain: see `plan`).
    items: Option<Box<[i32]>>,
}

impl Link {
    /// The value the destination gets for `v`, read from the link's source: `v` transformed as
    /// the connection says, or the error that a value which is not a finite number would feed
    /// the destination (the FMU computing with it would give no right result), or that the
    /// transformation has no value for it.
    #[inline(always)]
    fn passed(&self, v: f64, system: &System, slaves: &[Slave]) -> Result<f64, Error> {
        if !v.is_finite() {
            return Err(self.not_finite(v, system, slaves));
        }
        if let Some(items) = &self.items
            && !is_item(items, v)
        {
            let c = &system.connections[self.connection];
            let s = &slaves[self.from.slave];
            return Err(no_item(s, &c.start_connector, v, s.time, &format!(", and it feeds {}.{}", c.end_element, c.end_connector)));
        }
        match &self.transformation {
            None => Ok(v),
            Some(t) => t.apply(v).ok_or_else(|| self.not_transformed(t, v, system, slaves)),
        }
    }

    #[cold]
    #[inline(never)]
    fn not_transformed(&self, t: &Transformation, v: f64, system: &System, slaves: &[Slave]) -> Error {
        let c = &system.connections[self.connection];
        let s = &slaves[self.from.slave];
        let why = match t {
            Transformation::Linear { factor, offset } => format!("its {} (factor {}, offset {}) gives no finite number for it", t.element(), crate::number(*factor), crate::number(*offset)),
            _ => format!("its {} has no MapEntry for it", t.element()),
        };
        Error::Value {
            instance: s.name().to_owned(),
            fmu: s.fmu().path().to_path_buf(),
            message: format!("its output '{}' is {} at t = {} s, and the connection to {}.{}: {why}", c.start_connector, crate::number(v), s.time, c.end_element, c.end_connector),
        }
    }

    #[cold]
    #[inline(never)]
    fn not_finite(&self, v: f64, system: &System, slaves: &[Slave]) -> Error {
        let c = &system.connections[self.connection];
        let s = &slaves[self.from.slave];
        not_finite(s, &c.start_connector, v, s.time, &format!(", and it feeds {}.{}", c.end_element, c.end_connector))
    }
}

/// The error (or warning) that instance `s`'s output `var` is `v`, not a finite number, at its
/// present time; `consequence` says what it would feed.
#[cold]
#[inline(never)]
fn not_finite(s: &Slave, var: &str, v: f64, time: f64, consequence: &str) -> Error {
    Error::Value { instance: s.name().to_owned(), fmu: s.fmu().path().to_path_buf(), message: format!("its output '{var}' is {v} at t = {time} s{consequence}") }
}

/// The values of the items of `p`'s type, where it is an Enumeration.
fn items_of(fmu: &Fmu, p: Port) -> Option<Box<[i32]>> {
    if p.ty != VarType::Enumeration {
        return None;
    }
    let md = fmu.model_description();
    let v = md.variables().iter().find(|v| v.value_reference == p.vr && v.var_type() == Some(VarType::Enumeration))?;
    Some(md.enumeration_items(v).iter().map(|i| i.value).collect())
}

/// Whether `v` is the value of one of `items`.
fn is_item(items: &[i32], v: f64) -> bool {
    items.iter().any(|&i| f64::from(i) == v)
}

/// The error (or warning) that instance `s`'s Enumeration output `var` is `v`, none of its
/// type's items, at `time` (FMI 2.0, 2.2.3; FMI 3.0, 2.4.4: an Enumeration's value is one
/// of its items); `consequence` says what it would feed.
#[cold]
#[inline(never)]
fn no_item(s: &Slave, var: &str, v: f64, time: f64, consequence: &str) -> Error {
    Error::Value { instance: s.name().to_owned(), fmu: s.fmu().path().to_path_buf(), message: format!("its Enumeration output '{var}' is {v} at t = {time} s, none of its type's items{consequence}") }
}

impl Link {
    /// Records the source value at a communication point.
    fn remember(&mut self, v: f64) {
        self.history = [self.history[1], Some(v)];
    }
    /// The value to hold over the next step: extrapolated to its middle where enabled.
    fn extrapolated(&self, v: f64) -> f64 {
        match self.history {
            [Some(prev), Some(_)] if self.continuous => (v + 0.5 * (v - prev)).clamp(self.range.0, self.range.1),
            _ => v,
        }
    }
}

/// The outputs of an FMU that depend on none of its inputs, by its ModelStructure (FMI 2.0,
/// 2.2.8: an output listed without `dependencies`, or not listed, depends on every input).
fn outputs_without_feedthrough(md: &fmi_model_description::ModelDescription) -> std::collections::HashSet<&str> {
    let unknowns = md.model_structure.outputs.as_ref().map(|u| u.unknowns.as_slice()).unwrap_or_default();
    unknowns
        .iter()
        .filter(|u| match u.dependency_indices() {
            Ok(Some(deps)) => deps.iter().all(|&d| md.variable_at(d).is_some_and(|v| v.causality != Causality::Input)),
            _ => false,
        })
        .filter_map(|u| md.variable_at(u.index).map(|v| v.name.as_str()))
        .collect()
}

fn read(slaves: &mut [Slave], p: Port) -> Result<f64, Error> {
    // Texts (Strings, Binaries, 64-bit integers) go through `TextLink`s, never as numbers.
    if p.kind.is_text() { Ok(f64::NAN) } else { slaves[p.slave].get_number(p.vr, p.kind) }
}

fn write(slaves: &mut [Slave], p: Port, v: f64) -> Result<(), Error> {
    if p.kind.is_text() { Ok(()) } else { slaves[p.slave].set_number(p.vr, p.kind, v) }
}

/// A connection of texts (Strings, Binaries, 64-bit integers: transferred as text, compared as
/// text).
struct TextLink {
    from: Port,
    to: Port,
    last: Option<String>,
    /// The index of the connection in the system.
    connection: usize,
}

/// Which FMU ended the run early, and when.
#[derive(Debug, Clone, PartialEq)]
pub struct EarlyEnd {
    /// The component (instance) name.
    pub instance: String,
    /// The FMU file.
    pub fmu: PathBuf,
    /// Where the run ended, every result up to it complete: the communication point the last
    /// step started from, or, in a system of this one instance, its `fmi2LastSuccessfulTime`
    /// inside that step (recorded there, as fmpy does).
    pub time: f64,
    /// What the FMU said by `fmi2GetRealStatus(fmi2LastSuccessfulTime)` (FMI 3.0: `fmi3DoStep`'s
    /// `lastSuccessfulTime`), if it could.
    pub last_successful_time: Option<f64>,
    /// How it said so: `fmi2Discard`, or FMI 3.0's `terminateSimulation`.
    pub signal: &'static str,
}

impl std::fmt::Display for EarlyEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}) ended the simulation at t = {} s ({})", self.instance, self.fmu.display(), self.time, self.signal)
    }
}

/// What a run reports besides the recorded values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    /// The communication steps taken.
    pub steps: u64,
    /// The time the run ended at \[s\]: the stop time, or where it ended early.
    pub end_time: f64,
    /// Set when an FMU ended the simulation before the stop time (`fmi2Discard` from
    /// `fmi2DoStep` with `fmi2Terminated`): the run is complete up to `end_time` only.
    pub ended_early: Option<EarlyEnd>,
}

/// Sets up the instances, runs the system and records. On an FMU error the run stops with an
/// error naming the FMU instance, the call and the time; the recorder is flushed first. An FMU
/// that ends the simulation (`fmi2Discard`, [`Step::Terminated`]) ends the run there, as in
/// fmpy: the instances are terminated, the results up to that time kept, and
/// [`RunStats::ended_early`] says who and when.
///
/// `progress(steps done, steps in all)` is called as the run goes on (see [`run_quiet`] for a
/// run without it).
pub fn run(
    system: &System,
    loaded: &Loaded,
    opts: &Options,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunStats, Error> {
    let result = run_inner(system, loaded, opts, recorder, progress);
    let flushed = recorder.finish();
    let stats = result?;
    flushed.map_err(|e| Error::Usage { instance: system.name.clone(), message: format!("writing results: {e}") })?;
    Ok(stats)
}

/// [`run`] without a progress report.
pub fn run_quiet(system: &System, loaded: &Loaded, opts: &Options, recorder: &mut dyn Recorder) -> Result<RunStats, Error> {
    run(system, loaded, opts, recorder, &mut |_, _| {})
}

/// Every output of every component (`component.variable`, Strings included) and the system's
/// output connectors (by their names): what `hev run` records.
pub fn outputs(system: &System, loaded: &Loaded) -> Vec<String> {
    let mut record = Vec::new();
    for (i, c) in system.components.iter().enumerate() {
        if let Some(fmu) = loaded.fmu(i) {
            for v in fmu.model_description().variables() {
                if v.causality == Causality::Output {
                    record.push(format!("{}.{}", c.name, v.name));
                }
            }
        }
    }
    record.extend(system.connectors.iter().filter(|k| k.kind == "output").map(|k| k.name.clone()));
    record
}

/// Drops the parameter values of `system`'s components that name no variable of their FMU
/// (SSP 1.0.1: values for parameters that match no connector are ignored) and returns, as
/// `component.parameter`, the names of every value ignored: those, and the system's own
/// [`System::ignored`]. A [`run`] refuses a value that names no variable: an SSP's reader
/// calls this first to run the file as the standard has it, and reports (or refuses) the list.
pub fn ignore_unmatched(system: &mut System, loaded: &Loaded) -> Vec<String> {
    let mut ignored = Vec::new();
    for (i, c) in system.components.iter_mut().enumerate() {
        let Some(md) = loaded.fmu(i).map(Fmu::model_description) else { continue };
        c.parameters.retain(|(name, _)| {
            let known = md.variable(name).is_some();
            if !known {
                ignored.push(format!("{}.{name}", c.name));
            }
            known
        });
    }
    ignored.extend(system.ignored.iter().cloned());
    ignored
}

/// The value of every connected component input after this master's initialization (the
/// parameters set, the connected values exchanged until they settle), as `component.input`:
/// start values that give a master which exchanges nothing during initialization (fmpy.ssp)
/// the same initial state. String, Binary and 64-bit integer inputs are left out, and so is an
/// integer an SSP Integer (32 bits) cannot hold.
pub fn initial_inputs(system: &System, loaded: &Loaded) -> Result<Vec<(String, Value)>, Error> {
    struct FirstRow(Option<Vec<f64>>);
    impl Recorder for FirstRow {
        fn header(&mut self, _: &[String]) -> std::io::Result<()> {
            Ok(())
        }
        fn row(&mut self, _: f64, values: &[f64]) -> std::io::Result<()> {
            if self.0.is_none() {
                self.0 = Some(values.to_vec());
            }
            Ok(())
        }
        fn finish(&mut self) -> std::io::Result<()> {
            Ok(())
        }
        fn stop_requested(&self) -> bool {
            true
        }
    }
    let by_name: HashMap<&str, usize> = system.components.iter().enumerate().map(|(i, c)| (c.name.as_str(), i)).collect();
    let mut inputs: Vec<(String, VarType)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for c in system.connections.iter().filter(|c| !c.end_element.is_empty()) {
        let name = format!("{}.{}", c.end_element, c.end_connector);
        let i = by_name.get(c.end_element.as_str()).copied();
        let var = i.and_then(|i| loaded.fmu(i)).and_then(|f| f.model_description().variable(&c.end_connector));
        // (texts, 64-bit integers among them, have no Value an .ssv holds exactly)
        if let Some((ty, kind)) = var.and_then(|v| v.var_type().zip(v.value_type()))
            && !kind.is_text()
            && seen.insert(name.clone())
        {
            inputs.push((name, ty));
        }
    }
    let step = 1e-3;
    let opts = Options {
        start: system.start_time,
        stop: system.start_time + step,
        step,
        ordering: Ordering::Jacobi,
        output_every: 1,
        record: inputs.iter().map(|(n, _)| n.clone()).collect(),
        extrapolate: false,
    };
    let mut rec = FirstRow(None);
    run(system, loaded, &opts, &mut rec, &mut |_, _| {})?;
    let row = rec.0.unwrap_or_default();
    Ok(inputs
        .into_iter()
        .zip(row)
        .filter_map(|((name, ty), v)| {
            let value = match ty {
                // (an SSP Integer is 32 bits: a UInt32 above it is left out, never wrapped)
                VarType::Integer | VarType::Enumeration => Value::Integer(i32::try_from(v as i64).ok().filter(|&i| f64::from(i) == v)?),
                VarType::Boolean => Value::Boolean(v != 0.0),
                _ => Value::Real(v),
            };
            Some((name, value))
        })
        .collect())
}

fn usage(system: &System, message: String) -> Error {
    Error::Usage { instance: system.name.clone(), message }
}

/// Sets a parameter (or a held input) by the variable's declared type (an integer given for a
/// Real is fine).
fn set_value(system: &System, slave: &mut Slave, p: Port, what: &str, value: &Value) -> Result<(), Error> {
    match (p.ty, value) {
        (VarType::Real, Value::Real(x)) => slave.set_number(p.vr, p.kind, *x),
        (VarType::Real | VarType::Integer | VarType::Enumeration, Value::Integer(x)) => slave.set_number(p.vr, p.kind, f64::from(*x)),
        (VarType::Boolean, Value::Boolean(x)) => slave.set_boolean(p.vr, *x),
        (VarType::Boolean, Value::Integer(x)) => slave.set_boolean(p.vr, *x != 0),
        // (a Binary in hexadecimal)
        (VarType::String, Value::String(x)) => slave.set_text(p.vr, p.kind, x),
        // an Enumeration by the name of its item (`--set controller.strategy=series`)
        (VarType::Enumeration, Value::String(x)) => {
            let md = slave.fmu().model_description();
            let items = md
                .variables()
                .iter()
                .find(|v| v.value_reference == p.vr && v.var_type() == Some(VarType::Enumeration))
                .map(|v| md.enumeration_items(v))
                .unwrap_or_default();
            match items.iter().find(|i| i.name == *x) {
                Some(i) => slave.set_number(p.vr, p.kind, f64::from(i.value)),
                None => {
                    let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
                    Err(usage(system, format!("{what} is an Enumeration: '{x}' is none of its items ({})", names.join(", "))))
                }
            }
        }
        (ty, v) => Err(usage(system, format!("{what} is a {}, the value {v:?} does not fit", ty.name()))),
    }
}

/// The spacing of doubles at `x` (its unit in the last place).
fn ulp(x: f64) -> f64 {
    let x = x.abs();
    f64::from_bits(x.to_bits() + 1) - x
}

/// The communication points start + k h must be told apart and land on their times: near 1e17 s
/// doubles are 16 s apart, and steps of 1 s there repeat time stamps and end short of the stop.
/// Refused where the spacing of the times exceeds a millionth of the step (the tolerance of
/// the whole-number-of-steps check).
fn check_time_resolution(system: &System, opts: &Options) -> Result<(), Error> {
    let far = opts.start.abs().max(opts.stop.abs());
    let spacing = ulp(far);
    if spacing > 1e-6 * opts.step {
        return Err(usage(
            system,
            format!(
                "the times near {far:e} s are {spacing} s apart: a step of {} s cannot advance them exactly (the step must be a million times the spacing; start nearer 0 s or take a longer step)",
                opts.step
            ),
        ));
    }
    Ok(())
}

fn run_inner(
    system: &System,
    loaded: &Loaded,
    opts: &Options,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunStats, Error> {
    if !(opts.step > 0.0 && opts.step.is_finite() && opts.stop > opts.start) {
        return Err(usage(system, format!("need step > 0 and stop > start (step {}, {}..{})", opts.step, opts.start, opts.stop)));
    }
    let span = (opts.stop - opts.start) / opts.step;
    let n_steps = span.round() as u64;
    if (span - n_steps as f64).abs() > 1e-6 {
        return Err(usage(system, format!("the interval {}..{} s is not a whole number of {} s steps", opts.start, opts.stop, opts.step)));
    }
    check_time_resolution(system, opts)?;
    // (what a supervisor tells of a process that ends without a word from here on: no longer
    // the loading of the last FMU's library)
    guard::phase(&format!("instantiating and initializing the system '{}'", system.name));
    // The wiring is checked in full before any instance exists, each look-up hashed: a system
    // of 40 000 components and 80 000 connections is checked in a fraction of a second.
    let fmus: Vec<&Fmu> = system
        .components
        .iter()
        .enumerate()
        .map(|(i, c)| loaded.fmu(i).ok_or_else(|| usage(system, format!("component '{}' has no FMU loaded", c.name))))
        .collect::<Result<_, _>>()?;
    let by_name: HashMap<&str, usize> = system.components.iter().enumerate().map(|(i, c)| (c.name.as_str(), i)).collect();
    let index = |name: &str| by_name.get(name).copied();
    let port = |comp: usize, var: &str, want: &[Causality]| -> Result<Port, Error> {
        let md = fmus[comp].model_description();
        let v = md.variable(var).ok_or_else(|| {
            usage(system, format!("component '{}' ({}) has no variable '{var}'", system.components[comp].name, fmus[comp].path().display()))
        })?;
        if !want.is_empty() && !want.contains(&v.causality) {
            let wanted: Vec<&str> = want.iter().map(|c| c.name()).collect();
            return Err(usage(system, format!("'{}.{var}' has causality {}, where a connection needs {}", system.components[comp].name, v.causality.name(), wanted.join(" or "))));
        }
        // (the importer refused a variable with no type element or two)
        let (ty, kind) = v.var_type().zip(v.value_type()).ok_or_else(|| usage(system, format!("'{}.{var}' ({}) has no type", system.components[comp].name, fmus[comp].path().display())))?;
        Ok(Port { slave: comp, vr: v.value_reference, ty, kind })
    };
    let system_values: HashMap<&str, &Value> = system.parameters.iter().map(|(n, v)| (n.as_str(), v)).collect();
    let mut links = Vec::new();
    let mut text_links = Vec::new();
    // each FMU's outputs without direct feedthrough, looked up once per FMU
    let mut no_feedthrough: HashMap<*const Fmu, std::collections::HashSet<&str>> = HashMap::new();
    // Inputs fed by the system's own input connectors: (port, value) held from the start.
    let mut held: Vec<(Port, String, Value)> = Vec::new();
    // The system's output connectors: name -> the component output connected to it.
    let mut system_outputs: HashMap<&str, (Port, &str)> = HashMap::new();
    for (ci, c) in system.connections.iter().enumerate() {
        let name = || format!("{}.{} -> {}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector);
        if let Some(t) = &c.transformation
            && (c.start_element.is_empty() || c.end_element.is_empty())
        {
            return Err(usage(system, format!("connection {}: a {} on a connection of the system's own connector is not supported", name(), t.element())));
        }
        if c.start_element.is_empty() {
            // A system input: its value from the system's parameter binding, else the FMU
            // input's own start value (SSP 1.0 connectors have no start value).
            let b = index(&c.end_element).ok_or_else(|| usage(system, format!("connection {}: unknown component", name())))?;
            let to = port(b, &c.end_connector, &[Causality::Input, Causality::Parameter])?;
            if let Some(v) = system_values.get(c.start_connector.as_str()) {
                held.push((to, format!("'{}.{}' (from the system's input '{}')", c.end_element, c.end_connector, c.start_connector), (*v).clone()));
            }
            continue;
        }
        let a = index(&c.start_element).ok_or_else(|| usage(system, format!("connection {}: unknown component", name())))?;
        let from = port(a, &c.start_connector, &[Causality::Output])?;
        if c.end_element.is_empty() {
            system_outputs.insert(c.end_connector.as_str(), (from, c.start_connector.as_str()));
            continue;
        }
        let b = index(&c.end_element).ok_or_else(|| usage(system, format!("connection {}: unknown component", name())))?;
        let to = port(b, &c.end_connector, &[Causality::Input])?;
        let (src, dest) = (fmus[a].model_description().variable(&c.start_connector), fmus[b].model_description().variable(&c.end_connector));
        // The same SSP connector type, or Enumerations and Integers (integers to the FMU).
        if !from.kind.connects_to(to.kind) {
            return Err(usage(system, format!("connection {}: types differ ({} -> {})", name(), from.kind.ssp_type(), to.kind.ssp_type())));
        }
        // (a linear transformation is the conversion the system's author wrote: the units of
        // its two ends may differ)
        let converted = matches!(c.transformation, Some(Transformation::Linear { .. }));
        if let (Some(u), Some(w)) = (src.and_then(|v| v.unit()), dest.and_then(|v| v.unit()))
            && u != w
            && !converted
        {
            return Err(usage(system, format!("connection {}: units differ ('{u}' -> '{w}'); this master converts no units", name())));
        }
        if let Some(t) = &c.transformation {
            let fits = |ty: VarType| match t {
                Transformation::Linear { .. } => ty == VarType::Real,
                Transformation::Boolean(_) => ty == VarType::Boolean,
                Transformation::Integer(_) => matches!(ty, VarType::Integer | VarType::Enumeration),
            };
            if !(fits(from.ty) && fits(to.ty)) || from.kind.is_text() || to.kind.is_text() {
                let takes = match t {
                    Transformation::Linear { .. } => "Reals",
                    Transformation::Boolean(_) => "Booleans",
                    Transformation::Integer(_) => "Integers and Enumerations",
                };
                return Err(usage(system, format!("connection {}: a {} joins {}, not {} -> {}", name(), t.element(), takes, from.kind.ssp_type(), to.kind.ssp_type())));
            }
        }
        if from.kind.is_text() || to.kind.is_text() {
            text_links.push(TextLink { from, to, last: None, connection: ci });
            continue;
        }
        let continuous = dest.is_some_and(|v| v.variability() == fmi_model_description::Variability::Continuous && from.ty == VarType::Real);
        let (lo, hi) = dest.map(|v| v.range()).unwrap_or((None, None));
        let range = (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY));
        let free = no_feedthrough.entry(std::ptr::from_ref(fmus[a])).or_insert_with(|| outputs_without_feedthrough(fmus[a].model_description()));
        let feedthrough = !free.contains(c.start_connector.as_str());
        let transformation = c.transformation.clone();
        let items = items_of(fmus[a], from);
        links.push(Link { from, to, last: None, continuous, feedthrough, history: [None, None], range, connection: ci, transformation, items });
    }
    for k in system.connectors.iter().filter(|k| k.kind == "output") {
        if !system_outputs.contains_key(k.name.as_str()) {
            return Err(usage(system, format!("the system's output '{}' is connected to no component output", k.name)));
        }
    }
    let mut recorded = Vec::new();
    // the variable of each recorded port (for messages)
    let mut recorded_vars: Vec<&str> = Vec::new();
    for r in &opts.record {
        if let Some((p, var)) = system_outputs.get(r.as_str()) {
            recorded.push(*p);
            recorded_vars.push(var);
            continue;
        }
        // component.variable, where either may contain dots (SSP allows them): the longest
        // component name that prefixes it
        let ci = r
            .match_indices('.')
            .filter_map(|(dot, _)| (dot + 1 < r.len()).then(|| index(&r[..dot])).flatten())
            .max_by_key(|&i| system.components[i].name.len())
            .ok_or_else(|| usage(system, format!("record '{r}': expected component.variable of a component of the system, or a system output")))?;
        let var = &r[system.components[ci].name.len() + 1..];
        recorded.push(port(ci, var, &[])?);
        recorded_vars.push(var);
    }
    let any_text = recorded.iter().any(|p| p.kind.is_text());
    // The parameters of each component, and the values its inputs hold from the system.
    let mut settings: Vec<Vec<(Port, String, &Value)>> = vec![Vec::new(); system.components.len()];
    for (i, c) in system.components.iter().enumerate() {
        for (name, value) in &c.parameters {
            let what = format!("parameter '{}.{name}'", c.name);
            settings[i].push((port(i, name, &[])?, what, value));
        }
    }
    for (p, what, value) in &held {
        settings[p.slave].push((*p, what.clone(), value));
    }
    // a value the run would compute with, as an .ssv's is refused
    for (_, what, value) in settings.iter().flatten() {
        if let Value::Real(x) = value
            && !x.is_finite()
        {
            return Err(usage(system, format!("{what}: {x} is not a finite number")));
        }
    }

    let mut slaves: Vec<Slave> = Vec::with_capacity(fmus.len());
    for (c, fmu) in system.components.iter().zip(&fmus) {
        slaves.push(Slave::new(fmu, &c.name, false)?);
    }
    // Initialization: experiment, then parameters (an FMU may reset in fmi2SetupExperiment what
    // was set before it), initial outputs exchanged in initialization mode.
    for (i, set) in settings.iter().enumerate() {
        slaves[i].setup_experiment(opts.start, Some(opts.stop))?;
        for (p, what, value) in set {
            set_value(system, &mut slaves[i], *p, what, value)?;
        }
        slaves[i].enter_initialization_mode()?;
    }
    let sources = OnDemand::new(&links.iter().map(|l| l.from).collect::<Vec<_>>(), &slaves);
    let mut ex = Exchange { system, links: &mut links, text_links: &mut text_links, sources };
    ex.run(&mut slaves)?;
    for s in &mut slaves {
        s.exit_initialization_mode()?;
    }
    ex.run(&mut slaves)?;

    let order = gauss_seidel_order(system.components.len(), ex.links);
    // the links into each component, in their order
    let mut into: Vec<Vec<usize>> = vec![Vec::new(); slaves.len()];
    for (k, l) in ex.links.iter().enumerate() {
        if let Some(v) = into.get_mut(l.to.slave) {
            v.push(k);
        }
    }
    // Gauss-Seidel's reads: at each component in turn, the links into it (a component fed by
    // itself reads link by link, each value after the sets before it, and has no plan); the
    // component changes there. Jacobi's: every link at once, before any input is set.
    let inputs = |i: usize| into.get(i).map_or(&[][..], Vec::as_slice);
    let fed_by_itself = |i: usize| inputs(i).iter().any(|&k| ex.links[k].from.slave == i);
    let mut planned = vec![true; ex.links.len()];
    for &i in order.iter().filter(|&&i| fed_by_itself(i)) {
        inputs(i).iter().for_each(|&k| planned[k] = false);
    }
    let sequence: Vec<(Vec<usize>, Option<usize>)> = order.iter().map(|&i| (inputs(i).to_vec(), Some(i))).collect();
    let link_sources: Vec<Port> = ex.links.iter().map(|l| l.from).collect();
    let mut gs_reads = Reads::new(&link_sources, &slaves, &sequence, &planned);
    let mut plans: Vec<Option<InputPlan>> = order.iter().map(|&i| InputPlan::new(i, ex.links, inputs(i), &slaves, &gs_reads)).collect();
    let mut jacobi = Pass::new(ex.links, &slaves);
    let mut text_into: Vec<Vec<usize>> = vec![Vec::new(); slaves.len()];
    for (k, l) in ex.text_links.iter().enumerate() {
        if let Some(v) = text_into.get_mut(l.to.slave) {
            v.push(k);
        }
    }
    let any_text_link = !ex.text_links.is_empty();
    let mut stepped = vec![false; slaves.len()];
    let mut sampled_text = vec![String::new(); ex.text_links.len()];
    let names = opts.record.clone();
    recorder.header(&names).map_err(|e| usage(system, format!("writing results: {e}")))?;
    let mut values = vec![0.0; recorded.len()];
    let mut texts: Vec<Option<String>> = vec![None; recorded.len()];
    let last_row = std::cell::Cell::new(f64::NEG_INFINITY);
    let mut warned = vec![false; recorded.len()];
    let recorded_items: Vec<Option<Box<[i32]>>> = recorded.iter().map(|p| items_of(fmus[p.slave], *p)).collect();
    // A row's numbers in one get call per instance and type (nothing is set between them: the
    // same values as one by one).
    let mut row_reads = Reads::new(&recorded, &slaves, &[((0..recorded.len()).collect(), None)], &vec![true; recorded.len()]);
    let mut record = |slaves: &mut [Slave], t: f64, recorder: &mut dyn Recorder| -> Result<(), Error> {
        // an FMU that changed the floating-point environment (set back after the call), told
        // with the first row after it
        for s in slaves.iter() {
            if let Some(w) = s.take_fp_warning() {
                recorder.warn(&w);
            }
        }
        row_reads.fetch(0, slaves)?;
        for (j, ((v, text), p)) in values.iter_mut().zip(texts.iter_mut()).zip(&recorded).enumerate() {
            if p.kind.is_text() {
                *v = f64::NAN;
                *text = Some(slaves[p.slave].get_text(p.vr, p.kind)?);
            } else {
                *v = row_reads.value(j, *p, slaves)?;
            }
        }
        // A value that is not a finite number: an error where the caller computes a summary
        // from it, else a warning (once per variable) and recorded as it is. (One that feeds an
        // input stopped the exchange before.)
        for (j, v) in values.iter().enumerate() {
            if v.is_finite() || recorded[j].kind.is_text() {
                continue;
            }
            let s = &slaves[recorded[j].slave];
            if recorder.feeds_summary(j) {
                return Err(not_finite(s, recorded_vars[j], *v, t, ", and the results' summary is computed from it"));
            }
            if !warned[j] {
                warned[j] = true;
                recorder.warn(&not_finite(s, recorded_vars[j], *v, t, " (recorded as it is; it feeds no input)").to_string());
            }
        }
        // An Enumeration's value that is none of its items, as one that is not finite.
        for (j, items) in recorded_items.iter().enumerate() {
            let Some(items) = items else { continue };
            if is_item(items, values[j]) {
                continue;
            }
            let s = &slaves[recorded[j].slave];
            if recorder.feeds_summary(j) {
                return Err(no_item(s, recorded_vars[j], values[j], t, ", and the results' summary is computed from it"));
            }
            if !warned[j] {
                warned[j] = true;
                recorder.warn(&no_item(s, recorded_vars[j], values[j], t, " (recorded as it is; it feeds no input)").to_string());
            }
        }
        last_row.set(t);
        let r = if any_text { recorder.row_text(t, &values, &texts) } else { recorder.row(t, &values) };
        r.map_err(|e| usage(system, format!("writing results: {e}")))
    };
    record(&mut slaves, opts.start, recorder)?;
    guard::phase(&format!("stepping the system '{}' from t = {} s", system.name, opts.start));
    // Ends the run at t because slave `i` ended the simulation (the callers record the values
    // at t first, if they were not and no instance has stepped past t yet).
    let end_early = |slaves: &mut [Slave], i: usize, t: f64, k: u64, last: Option<f64>| -> Result<RunStats, Error> {
        for s in slaves.iter_mut() {
            s.terminate()?;
        }
        let fmu = slaves[i].fmu().path().to_path_buf();
        Ok(RunStats { steps: k, end_time: t, ended_early: Some(EarlyEnd { instance: slaves[i].name().to_owned(), fmu, time: t, last_successful_time: last, signal: slaves[i].termination_signal() }) })
    };
    let output_every = opts.output_every.max(1);
    let mut row_in = output_every;
    for k in 0..n_steps {
        let t = opts.start + k as f64 * opts.step;
        match opts.ordering {
            Ordering::Jacobi | Ordering::JacobiIterated => {
                if opts.ordering == Ordering::Jacobi {
                    one_pass(system, &mut slaves, ex.links, ex.text_links, &mut jacobi, &mut sampled_text, opts.extrapolate)?;
                } else {
                    ex.iterated(&mut slaves, k == 0, opts.extrapolate)?;
                }
                for i in 0..slaves.len() {
                    if let Step::Terminated { last_successful_time } = slaves[i].do_step(t, opts.step)? {
                        if let Some(ts) = partial_end(slaves.len(), t, opts.step, last_successful_time) {
                            record(&mut slaves, ts, recorder)?;
                            return end_early(&mut slaves, i, ts, k, last_successful_time);
                        }
                        if i == 0 && last_row.get() < t && !opts.extrapolate {
                            record(&mut slaves, t, recorder)?;
                        }
                        return end_early(&mut slaves, i, t, k, last_successful_time);
                    }
                }
            }
            Ordering::GaussSeidel => {
                // (which instances stepped matters only to the extrapolation)
                if opts.extrapolate {
                    stepped.iter_mut().for_each(|s| *s = false);
                }
                gs_reads.carry_over(&mut slaves)?;
                for (n, (&i, plan)) in order.iter().zip(&mut plans).enumerate() {
                    gs_reads.fetch(n, &mut slaves)?;
                    match plan {
                        Some(plan) => plan.set_inputs(system, &mut slaves, ex.links, &gs_reads, &stepped, opts.extrapolate)?,
                        None => {
                            for &k in into.get(i).map_or(&[][..], Vec::as_slice) {
                                let l = &mut ex.links[k];
                                let v = l.passed(read(&mut slaves, l.from)?, system, &slaves)?;
                                let x = if opts.extrapolate && !stepped[l.from.slave] {
                                    l.remember(v);
                                    l.extrapolated(v)
                                } else {
                                    v
                                };
                                write(&mut slaves, l.to, x)?;
                                l.last = Some(x);
                            }
                        }
                    }
                    for &k in text_into.get(i).filter(|_| any_text_link).map_or(&[][..], Vec::as_slice) {
                        let l = &mut ex.text_links[k];
                        let v = slaves[l.from.slave].get_text(l.from.vr, l.from.kind)?;
                        slaves[i].set_text(l.to.vr, l.to.kind, &v)?;
                        l.last = Some(v);
                    }
                    if let Step::Terminated { last_successful_time } = slaves[i].do_step(t, opts.step)? {
                        if let Some(ts) = partial_end(slaves.len(), t, opts.step, last_successful_time) {
                            record(&mut slaves, ts, recorder)?;
                            return end_early(&mut slaves, i, ts, k, last_successful_time);
                        }
                        if n == 0 && last_row.get() < t && !opts.extrapolate {
                            record(&mut slaves, t, recorder)?;
                        }
                        return end_early(&mut slaves, i, t, k, last_successful_time);
                    }
                    if opts.extrapolate {
                        stepped[i] = true;
                    }
                }
            }
        }
        let done = k + 1;
        // a stop asked between rows (e.g. by a signal) ends the run at this step, recorded
        // (`row_in`: steps until the next multiple of the output interval)
        row_in -= 1;
        if row_in == 0 || done == n_steps || recorder.stop_requested() {
            row_in = output_every;
            // Outputs at t + h with the inputs they were computed with: the exchange propagates
            // first (Jacobi records the values as they are after the step, as its peers do).
            // Jacobi-iterated starts its next step from its own fixed point; Gauss-Seidel's next
            // step must start from the inputs it set, not from the exchange's, or the results
            // would move with the output interval: they are set back after the row.
            // (the plans leave the links' `last` to this: every plan has set its values)
            let restore = match opts.ordering {
                Ordering::Jacobi => {
                    jacobi.sync_last(ex.links);
                    None
                }
                Ordering::JacobiIterated => {
                    ex.run(&mut slaves)?;
                    None
                }
                Ordering::GaussSeidel => {
                    plans.iter().flatten().for_each(|p| p.sync_last(ex.links));
                    let before = ex.destinations();
                    ex.run(&mut slaves)?;
                    Some(before)
                }
            };
            record(&mut slaves, opts.start + done as f64 * opts.step, recorder)?;
            if let Some(before) = restore {
                ex.set_destinations(&mut slaves, before)?;
            }
            if recorder.stop_requested() {
                for s in &mut slaves {
                    s.terminate()?;
                }
                return Ok(RunStats { steps: done, end_time: opts.start + done as f64 * opts.step, ended_early: None });
            }
        }
        progress(done, n_steps);
    }
    for s in &mut slaves {
        s.terminate()?;
    }
    Ok(RunStats { steps: n_steps, end_time: opts.start + n_steps as f64 * opts.step, ended_early: None })
}

/// One Jacobi pass at a communication point: every link's source read first (`pass.held`, the
/// outputs at t with the inputs of the previous step), then every destination set, so that no
/// value read depends on the order of the connections or on a value set in this pass.
fn one_pass(
    system: &System,
    slaves: &mut [Slave],
    links: &mut [Link],
    text_links: &mut [TextLink],
    pass: &mut Pass,
    sampled_text: &mut [String],
    extrapolate: bool,
) -> Result<(), Error> {
    pass.reads.fetch(0, slaves)?;
    if !extrapolate && text_links.is_empty() && pass.set_read(slaves, links)? {
        return Ok(());
    }
    let Pass { reads, writes, held: sampled } = pass;
    for (k, v) in sampled.iter_mut().enumerate().take(links.len()) {
        let x = reads.value(k, links[k].from, slaves)?;
        *v = links[k].passed(x, system, slaves)?;
    }
    for (l, v) in text_links.iter().zip(sampled_text.iter_mut()) {
        *v = slaves[l.from.slave].get_string(l.from.vr)?;
    }
    for (l, v) in links.iter_mut().zip(sampled.iter_mut()) {
        if extrapolate && !l.feedthrough {
            l.remember(*v);
            *v = l.extrapolated(*v);
        }
        l.last = Some(*v);
    }
    writes.set(slaves, links, sampled)?;
    for (l, v) in text_links.iter_mut().zip(sampled_text.iter()) {
        slaves[l.to.slave].set_string(l.to.vr, v)?;
        l.last = Some(v.clone());
    }
    Ok(())
}

/// Where a run of `components` instances ends when one of them, stepping from `t` over `h`,
/// ended the simulation inside the step: at its `fmi2LastSuccessfulTime` (FMI 2.0, 4.2.3: the
/// time up to which the slave computed successfully; its outputs are valid there), when that
/// lies after `t` and the instance is the system's only one, as fmpy's simulate_fmu records it.
/// With other instances the system has no consistent state there (they are at `t` or `t + h`),
/// so the run ends at `t`: `None`.
fn partial_end(components: usize, t: f64, h: f64, last_successful_time: Option<f64>) -> Option<f64> {
    let ts = last_successful_time?;
    (components == 1 && ts > t && ts <= t + h * (1.0 + 1e-9)).then_some(ts)
}

/// Relative change below which a connected value counts as settled.
const SETTLED: f64 = 1e-10;
/// Passes over the connections before a loop of direct feedthroughs is reported: a loop
/// whose gain is close to 1 (the battery voltage and a current-limited inverter, gain ~0.7)
/// converges slowly, so the bound is generous; it costs only where such a loop is active.
const MAX_PASSES: usize = 500;

/// The connections of a run, exchanged at a communication point.
struct Exchange<'a> {
    system: &'a System,
    links: &'a mut Vec<Link>,
    text_links: &'a mut Vec<TextLink>,
    /// The links' sources as [`Exchange::run`] reads them.
    sources: OnDemand,
}

impl Exchange<'_> {
    /// The values last set into each connection's destination.
    fn destinations(&self) -> (Vec<Option<f64>>, Vec<Option<String>>) {
        (self.links.iter().map(|l| l.last).collect(), self.text_links.iter().map(|l| l.last.clone()).collect())
    }

    /// Sets every destination whose value moved since [`Exchange::destinations`] back to it.
    fn set_destinations(&mut self, slaves: &mut [Slave], (reals, texts): (Vec<Option<f64>>, Vec<Option<String>>)) -> Result<(), Error> {
        for (l, before) in self.links.iter_mut().zip(reals) {
            if let Some(v) = before
                && l.last.is_none_or(|now| now.to_bits() != v.to_bits())
            {
                write(slaves, l.to, v)?;
                l.last = Some(v);
            }
        }
        for (l, before) in self.text_links.iter_mut().zip(texts) {
            if let Some(v) = before
                && l.last.as_ref() != Some(&v)
            {
                slaves[l.to.slave].set_string(l.to.vr, &v)?;
                l.last = Some(v);
            }
        }
        Ok(())
    }

    /// The exchange of [`Ordering::JacobiIterated`] before the step from a communication point
    /// (at the first one the values are those of the initialization's exchange), with the
    /// continuous inputs then extrapolated over the step where asked.
    fn iterated(&mut self, slaves: &mut [Slave], first: bool, extrapolate: bool) -> Result<(), Error> {
        if extrapolate {
            // the inputs hold extrapolated values: set every one from its source again
            self.links.iter_mut().for_each(|l| l.last = None);
        }
        if !first || extrapolate {
            self.run(slaves)?;
        }
        if extrapolate {
            for l in self.links.iter_mut() {
                let v = l.passed(read(slaves, l.from)?, self.system, slaves)?;
                l.remember(v);
                let x = l.extrapolated(v);
                if x != v {
                    write(slaves, l.to, x)?;
                }
            }
        }
        Ok(())
    }

    /// Sets every connected input from its source, repeating until no value changes (more than
    /// [`SETTLED`]; a String when its text changes): direct feedthroughs settle in as many passes
    /// as the longest chain of them, and a contracting algebraic loop (e.g. battery voltage <->
    /// a current-limited inverter's battery current) converges as a fixed-point iteration.
    ///
    /// A Real link is read again only if its source component was set since the link last read
    /// it: an instance's outputs are a function of its state and inputs, so an output read twice
    /// with nothing set in between is the same value, and it did not move the second time either
    /// (it was either written then, or within [`SETTLED`] of the value held). The passes that
    /// confirm that nothing moves cost no calls where no feedthrough is active.
    fn run(&mut self, slaves: &mut [Slave]) -> Result<(), Error> {
        // What moved in the last pass: a Real link's index and its values (formatted only for
        // the error: this is the hot path of every step), a String link's connection and texts.
        let mut moving: Vec<(usize, Option<f64>, f64)> = Vec::new();
        let mut moving_text: Vec<(usize, Option<String>, String)> = Vec::new();
        // Sets into each component during this exchange, and the count each link's source had
        // when the link read it.
        let mut sets = vec![0u64; slaves.len()];
        let mut seen: Vec<Option<u64>> = vec![None; self.links.len()];
        self.sources.forget();
        for _ in 0..MAX_PASSES {
            moving.clear();
            moving_text.clear();
            for (i, l) in self.links.iter_mut().enumerate() {
                let generation = sets[l.from.slave];
                if seen[i] == Some(generation) {
                    continue;
                }
                seen[i] = Some(generation);
                let v = l.passed(self.sources.value(i, l.from, slaves, &sets)?, self.system, slaves)?;
                let moved = match l.last {
                    None => true,
                    Some(old) => (v - old).abs() > SETTLED * v.abs().max(old.abs()).max(1.0) || (v.is_nan() != old.is_nan()),
                };
                if moved {
                    moving.push((i, l.last, v));
                    write(slaves, l.to, v)?;
                    l.last = Some(v);
                    sets[l.to.slave] += 1;
                }
            }
            for l in self.text_links.iter_mut() {
                let v = slaves[l.from.slave].get_text(l.from.vr, l.from.kind)?;
                if l.last.as_deref() != Some(v.as_str()) {
                    slaves[l.to.slave].set_text(l.to.vr, l.to.kind, &v)?;
                    moving_text.push((l.connection, l.last.take(), v.clone()));
                    l.last = Some(v);
                    sets[l.to.slave] += 1;
                }
            }
            if moving.is_empty() && moving_text.is_empty() {
                return Ok(());
            }
        }
        let links = &*self.links;
        // the first few by name (a loop through 40 000 components would be a message of megabytes)
        const SHOWN: usize = 8;
        let more = (moving.len() + moving_text.len()).saturating_sub(SHOWN);
        let mut which: Vec<String> = moving
            .iter()
            .map(|(i, old, new)| (links.get(*i).map_or(0, |l| l.connection), old.map(|x| x.to_string()), new.to_string()))
            .chain(moving_text)
            .map(|(i, old, new)| {
                let c = &self.system.connections[i];
                format!("{}.{} -> {}.{} ({} -> {new})", c.start_element, c.start_connector, c.end_element, c.end_connector, old.as_deref().unwrap_or("unset"))
            })
            .take(SHOWN)
            .collect();
        if more > 0 {
            which.push(format!("and {more} more"));
        }
        Err(usage(self.system, format!("the connected values do not settle after {MAX_PASSES} passes (a loop of direct feedthroughs); still moving: {}", which.join("; "))))
    }
}

/// Components ordered sources-first along the connections (depth-first; feedback edges, which
/// every closed-loop system has, are cut where the depth-first search meets them).
fn gauss_seidel_order(n: usize, links: &[Link]) -> Vec<usize> {
    // the sources of each component, in the links' order
    let mut sources: Vec<Vec<usize>> = vec![Vec::new(); n];
    for l in links {
        if let Some(s) = sources.get_mut(l.to.slave) {
            s.push(l.from.slave);
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
    // depth-first without recursion (a chain of 40 000 components would overflow the stack):
    // (component, how many of its sources were visited)
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if state[root] != 0 {
            continue;
        }
        state[root] = 1;
        stack.push((root, 0));
        while let Some(top) = stack.last_mut() {
            let (i, next) = *top;
            match sources[i].get(next) {
                Some(&src) => {
                    top.1 += 1;
                    if state.get(src) == Some(&0) {
                        state[src] = 1;
                        stack.push((src, 0));
                    }
                }
                None => {
                    state[i] = 2;
                    order.push(i);
                    stack.pop();
                }
            }
        }
    }
    order
}
