//! The co-simulation algorithm: a fixed communication step, time kept as an integer count of
//! steps, Jacobi or Gauss-Seidel ordering (the order derived from the connections), initial
//! outputs exchanged during initialization, and results recorded at an output interval.
//!
//! Values are exchanged at a communication point by repeated passes over the connections until
//! nothing changes, so that direct feedthrough (an output that depends on an input without a
//! step) is propagated whatever the order of the connections; a loop of direct feedthroughs
//! (an algebraic loop) that does not settle is an error naming the components.

use crate::ssp::{System, Value};
use crate::{Error, Fmu, Slave};
use hev_model_description::{Causality, VarType};
use std::io::Write as _;
use std::path::PathBuf;

/// How the components are stepped within one communication step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ordering {
    /// All inputs from the outputs at t, then every component steps.
    Jacobi,
    /// Components step one after the other (sources first); each takes its inputs from the
    /// components already stepped (their outputs at t + h).
    GaussSeidel,
}

impl std::str::FromStr for Ordering {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "jacobi" => Ok(Ordering::Jacobi),
            "gauss-seidel" | "gaussseidel" | "gs" => Ok(Ordering::GaussSeidel),
            _ => Err(format!("unknown ordering '{s}' (use jacobi or gauss-seidel)")),
        }
    }
}

#[derive(Debug, Clone)]
pub struct Options {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    pub ordering: Ordering,
    /// Record every `output_every` communication steps (and the last one).
    pub output_every: u64,
    /// Variables to record, as `component.variable`.
    pub record: Vec<String>,
    /// First-order input extrapolation: a continuous Real input gets, for the step from t_k,
    /// the value of its source extrapolated linearly from t_(k-1) and t_k to the middle of the
    /// step, u_k + (u_k - u_(k-1))/2, instead of u_k held (only where the source has not
    /// stepped yet: all links with Jacobi, the feedback links with Gauss-Seidel).
    pub extrapolate: bool,
}

/// Receives the results as they are computed.
pub trait Recorder {
    fn header(&mut self, names: &[String]) -> std::io::Result<()>;
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()>;
    /// Flushes; called on success and on failure, so what was computed stays readable.
    fn finish(&mut self) -> std::io::Result<()>;
    /// Asked after each step: `true` ends the run there, with a row recorded at that step (the
    /// instances terminated, the run's [`RunStats::end_time`] that row's time), e.g. when the
    /// recorded values show that going on is pointless, or the user interrupted the run.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// CSV results (`time,<comp.var>...`), readable by pandas and fmpy's tools.
pub struct CsvRecorder<W: std::io::Write> {
    out: std::io::BufWriter<W>,
}

impl<W: std::io::Write> CsvRecorder<W> {
    pub fn new(w: W) -> Self {
        CsvRecorder { out: std::io::BufWriter::new(w) }
    }
}

impl<W: std::io::Write> Recorder for CsvRecorder<W> {
    fn header(&mut self, names: &[String]) -> std::io::Result<()> {
        writeln!(self.out, "time,{}", names.join(","))
    }
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        write!(self.out, "{time}")?;
        for v in values {
            write!(self.out, ",{v}")?;
        }
        writeln!(self.out)
    }
    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// The opened FMUs of a system (each FMU file once, however many components use it).
pub struct Loaded {
    fmus: Vec<Fmu>,
    component_fmu: Vec<usize>,
}

impl Loaded {
    /// `fmu_paths[i]` is the FMU of `system.components[i]`.
    pub fn open(fmu_paths: &[PathBuf]) -> Result<Loaded, Error> {
        let mut fmus: Vec<Fmu> = Vec::new();
        let mut seen: Vec<PathBuf> = Vec::new();
        let mut component_fmu = Vec::new();
        for p in fmu_paths {
            let canon = p.canonicalize().unwrap_or_else(|_| p.clone());
            let idx = match seen.iter().position(|s| *s == canon) {
                Some(i) => i,
                None => {
                    fmus.push(Fmu::open(p)?);
                    seen.push(canon);
                    fmus.len() - 1
                }
            };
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
}

struct Link {
    from: Port,
    to: Port,
    last: Option<f64>,
    /// The destination is a continuous Real input (a candidate for extrapolation).
    continuous: bool,
    /// The source's value at the previous and the current communication point.
    history: [Option<f64>; 2],
    /// The destination's declared range: an extrapolated value is kept inside it.
    range: (f64, f64),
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

fn read(slaves: &mut [Slave], p: Port) -> Result<f64, Error> {
    let s = &mut slaves[p.slave];
    Ok(match p.ty {
        VarType::Real => {
            let mut v = [0.0];
            s.get_real(&[p.vr], &mut v)?;
            v[0]
        }
        VarType::Integer | VarType::Enumeration => f64::from(s.get_integer(p.vr)?),
        VarType::Boolean => f64::from(u8::from(s.get_boolean(p.vr)?)),
        VarType::String => f64::NAN,
    })
}

fn write(slaves: &mut [Slave], p: Port, v: f64) -> Result<(), Error> {
    let s = &mut slaves[p.slave];
    match p.ty {
        VarType::Real => s.set_real(&[p.vr], &[v]),
        VarType::Integer | VarType::Enumeration => s.set_integer(p.vr, v as i32),
        VarType::Boolean => s.set_boolean(p.vr, v != 0.0),
        VarType::String => Ok(()),
    }
}

/// What a run reports besides the recorded values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    pub steps: u64,
    pub end_time: f64,
}

/// Sets up the instances, runs the system and records. On an FMU error the run stops with an
/// error naming the FMU instance, the call and the time; the recorder is flushed first.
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

fn usage(system: &System, message: String) -> Error {
    Error::Usage { instance: system.name.clone(), message }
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
    let mut slaves: Vec<Slave> = Vec::new();
    for (i, c) in system.components.iter().enumerate() {
        slaves.push(Slave::new(&loaded.fmus[loaded.component_fmu[i]], &c.name, false)?);
    }
    let index = |name: &str| system.components.iter().position(|c| c.name == name);
    let port = |slaves: &[Slave], comp: usize, var: &str, want: &[Causality]| -> Result<Port, Error> {
        let md = slaves[comp].fmu().model_description();
        let v = md.variable(var).ok_or_else(|| {
            usage(system, format!("component '{}' ({}) has no variable '{var}'", system.components[comp].name, slaves[comp].fmu().path().display()))
        })?;
        if !want.is_empty() && !want.contains(&v.causality) {
            return Err(usage(system, format!("'{}.{var}' is a {:?}, expected {:?}", system.components[comp].name, v.causality, want)));
        }
        let ty = v.var_type().ok_or_else(|| usage(system, format!("'{var}' has no type")))?;
        Ok(Port { slave: comp, vr: v.value_reference, ty })
    };
    let mut links = Vec::new();
    for c in &system.connections {
        let (Some(a), Some(b)) = (index(&c.start_element), index(&c.end_element)) else {
            return Err(usage(system, format!("connection {}.{} -> {}.{}: unknown component", c.start_element, c.start_connector, c.end_element, c.end_connector)));
        };
        let from = port(&slaves, a, &c.start_connector, &[Causality::Output])?;
        let to = port(&slaves, b, &c.end_connector, &[Causality::Input])?;
        if from.ty != to.ty {
            return Err(usage(system, format!("connection {}.{} ({:?}) -> {}.{} ({:?}): types differ", c.start_element, c.start_connector, from.ty, c.end_element, c.end_connector, to.ty)));
        }
        let dest = slaves[b].fmu().model_description().variable(&c.end_connector);
        let continuous = dest.is_some_and(|v| v.variability() == hev_model_description::Variability::Continuous && from.ty == VarType::Real);
        let (lo, hi) = dest.map(|v| v.range()).unwrap_or((None, None));
        let range = (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY));
        links.push(Link { from, to, last: None, continuous, history: [None, None], range });
    }
    let mut recorded = Vec::new();
    for r in &opts.record {
        // component.variable, where either may contain dots (SSP allows them): the longest
        // component name that prefixes it
        let ci = system
            .components
            .iter()
            .enumerate()
            .filter(|(_, c)| r.len() > c.name.len() + 1 && r.starts_with(c.name.as_str()) && r.as_bytes()[c.name.len()] == b'.')
            .max_by_key(|(_, c)| c.name.len())
            .map(|(i, _)| i)
            .ok_or_else(|| usage(system, format!("record '{r}': expected component.variable of a component of the system")))?;
        recorded.push(port(&slaves, ci, &r[system.components[ci].name.len() + 1..], &[])?);
    }

    // Initialization: parameters, experiment, initial outputs exchanged in initialization mode.
    for (i, c) in system.components.iter().enumerate() {
        for (name, value) in &c.parameters {
            let p = port(&slaves, i, name, &[])?;
            let s = &mut slaves[i];
            // By the variable's declared type (an integer given for a Real is fine).
            match (p.ty, value) {
                (VarType::Real, Value::Real(x)) => s.set_real(&[p.vr], &[*x])?,
                (VarType::Real, Value::Integer(x)) => s.set_real(&[p.vr], &[f64::from(*x)])?,
                (VarType::Integer | VarType::Enumeration, Value::Integer(x)) => s.set_integer(p.vr, *x)?,
                (VarType::Boolean, Value::Boolean(x)) => s.set_boolean(p.vr, *x)?,
                (VarType::Boolean, Value::Integer(x)) => s.set_boolean(p.vr, *x != 0)?,
                (VarType::String, Value::String(x)) => s.set_string(p.vr, x)?,
                (ty, v) => {
                    return Err(usage(system, format!("parameter '{}.{name}' is a {}, the value {v:?} does not fit", c.name, ty.name())));
                }
            }
        }
        slaves[i].setup_experiment(opts.start, Some(opts.stop))?;
        slaves[i].enter_initialization_mode()?;
    }
    exchange(system, &mut slaves, &mut links)?;
    for s in &mut slaves {
        s.exit_initialization_mode()?;
    }
    exchange(system, &mut slaves, &mut links)?;

    let order = gauss_seidel_order(system.components.len(), &links);
    let mut plans: Vec<Option<InputPlan>> = order.iter().map(|&i| InputPlan::new(i, &links)).collect();
    let mut stepped = vec![false; slaves.len()];
    let names = opts.record.clone();
    recorder.header(&names).map_err(|e| usage(system, format!("writing results: {e}")))?;
    let mut values = vec![0.0; recorded.len()];
    let mut record = |slaves: &mut [Slave], t: f64, recorder: &mut dyn Recorder| -> Result<(), Error> {
        for (v, p) in values.iter_mut().zip(&recorded) {
            *v = read(slaves, *p)?;
        }
        recorder.row(t, &values).map_err(|e| usage(system, format!("writing results: {e}")))
    };
    record(&mut slaves, opts.start, recorder)?;
    for k in 0..n_steps {
        let t = opts.start + k as f64 * opts.step;
        match opts.ordering {
            Ordering::Jacobi => {
                if opts.extrapolate {
                    // the inputs hold extrapolated values: set every one from its source again
                    links.iter_mut().for_each(|l| l.last = None);
                }
                if k > 0 || opts.extrapolate {
                    exchange(system, &mut slaves, &mut links)?;
                }
                if opts.extrapolate {
                    for l in links.iter_mut() {
                        let v = read(&mut slaves, l.from)?;
                        l.remember(v);
                        let x = l.extrapolated(v);
                        if x != v {
                            write(&mut slaves, l.to, x)?;
                        }
                    }
                }
                for s in &mut slaves {
                    s.do_step(t, opts.step)?;
                }
            }
            Ordering::GaussSeidel => {
                stepped.iter_mut().for_each(|s| *s = false);
                for (&i, plan) in order.iter().zip(&mut plans) {
                    match plan {
                        Some(plan) => plan.set_inputs(&mut slaves, &mut links, &stepped, opts.extrapolate)?,
                        None => {
                            for l in links.iter_mut().filter(|l| l.to.slave == i) {
                                let v = read(&mut slaves, l.from)?;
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
                    slaves[i].do_step(t, opts.step)?;
                    stepped[i] = true;
                }
            }
        }
        let done = k + 1;
        // a stop asked between rows (e.g. by a signal) ends the run at this step, recorded
        if done % opts.output_every.max(1) == 0 || done == n_steps || recorder.stop_requested() {
            // Outputs at t + h with the inputs they were computed with: propagate first.
            exchange(system, &mut slaves, &mut links)?;
            record(&mut slaves, opts.start + done as f64 * opts.step, recorder)?;
            if recorder.stop_requested() {
                for s in &mut slaves {
                    s.terminate()?;
                }
                return Ok(RunStats { steps: done, end_time: opts.start + done as f64 * opts.step });
            }
        }
        progress(done, n_steps);
    }
    for s in &mut slaves {
        s.terminate()?;
    }
    Ok(RunStats { steps: n_steps, end_time: opts.start + n_steps as f64 * opts.step })
}

/// The inputs of one component in a Gauss-Seidel step, batched: one `fmi2GetReal` per source
/// component for all its outputs this component reads, one `fmi2SetReal` for all its inputs.
/// The same values as link by link: the sources are other instances, whose outputs do not
/// depend on this component's inputs (a component fed by itself keeps the link-by-link path),
/// and the inputs are set in the links' order.
struct InputPlan {
    /// (source component, its value references), in the links' order of first appearance.
    reads: Vec<(usize, Vec<u32>)>,
    /// The value references of this component's inputs, one per link in `links_in`.
    write_vrs: Vec<u32>,
    /// The links into this component, in their order.
    links_in: Vec<usize>,
    /// The slot of each link of `links_in` in the read buffers: (read group, position).
    slots: Vec<(usize, usize)>,
    buffers: Vec<Vec<f64>>,
    values: Vec<f64>,
    slave: usize,
}

impl InputPlan {
    /// The plan of component `i`, if every link into it is a Real one from another component.
    fn new(i: usize, links: &[Link]) -> Option<InputPlan> {
        let links_in: Vec<usize> = (0..links.len()).filter(|&k| links[k].to.slave == i).collect();
        if links_in.iter().any(|&k| links[k].from.slave == i || links[k].from.ty != VarType::Real || links[k].to.ty != VarType::Real) {
            return None;
        }
        let mut reads: Vec<(usize, Vec<u32>)> = Vec::new();
        let mut slots = Vec::new();
        for &k in &links_in {
            let from = links[k].from;
            let g = match reads.iter().position(|r| r.0 == from.slave) {
                Some(g) => g,
                None => {
                    reads.push((from.slave, Vec::new()));
                    reads.len() - 1
                }
            };
            slots.push((g, reads[g].1.len()));
            reads[g].1.push(from.vr);
        }
        let buffers = reads.iter().map(|r| vec![0.0; r.1.len()]).collect();
        let write_vrs = links_in.iter().map(|&k| links[k].to.vr).collect();
        let values = vec![0.0; links_in.len()];
        Some(InputPlan { reads, write_vrs, links_in, slots, buffers, values, slave: i })
    }

    fn set_inputs(&mut self, slaves: &mut [Slave], links: &mut [Link], stepped: &[bool], extrapolate: bool) -> Result<(), Error> {
        for ((src, vrs), buf) in self.reads.iter().zip(self.buffers.iter_mut()) {
            slaves[*src].get_real(vrs, buf)?;
        }
        for ((&k, &(g, j)), x) in self.links_in.iter().zip(&self.slots).zip(self.values.iter_mut()) {
            let l = &mut links[k];
            let v = self.buffers[g][j];
            *x = if extrapolate && !stepped[l.from.slave] {
                l.remember(v);
                l.extrapolated(v)
            } else {
                v
            };
            l.last = Some(*x);
        }
        if self.write_vrs.is_empty() {
            return Ok(());
        }
        slaves[self.slave].set_real(&self.write_vrs, &self.values)
    }
}

/// Relative change below which a connected value counts as settled.
const SETTLED: f64 = 1e-10;
/// Passes over the connections before a loop of direct feedthroughs is reported: a loop
/// whose gain is close to 1 (the battery voltage and a current-limited inverter, gain ~0.7)
/// converges slowly, so the bound is generous; it costs only where such a loop is active.
const MAX_PASSES: usize = 500;

/// Sets every connected input from its source, repeating until no value changes (more than
/// [`SETTLED`]): direct feedthroughs settle in as many passes as the longest chain of them, and
/// a contracting algebraic loop (e.g. battery voltage <-> a current-limited inverter's battery
/// current) converges as a fixed-point iteration.
///
/// A link is read again only if its source component was set since the link last read it:
/// an instance's outputs are a function of its state and inputs, so an output read twice with
/// nothing set in between is the same value, and it did not move the second time either (it
/// was either written then, or within [`SETTLED`] of the value held). The passes that confirm
/// that nothing moves cost no calls where no feedthrough is active.
fn exchange(system: &System, slaves: &mut [Slave], links: &mut [Link]) -> Result<(), Error> {
    let mut moving = Vec::new();
    // Sets into each component during this exchange, and the count each link's source had
    // when the link read it.
    let mut sets = vec![0u64; slaves.len()];
    let mut seen: Vec<Option<u64>> = vec![None; links.len()];
    for _ in 0..MAX_PASSES {
        moving.clear();
        for (i, l) in links.iter_mut().enumerate() {
            let generation = sets[l.from.slave];
            if seen[i] == Some(generation) {
                continue;
            }
            seen[i] = Some(generation);
            let v = read(slaves, l.from)?;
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
        if moving.is_empty() {
            return Ok(());
        }
    }
    let which: Vec<String> = moving
        .iter()
        .map(|(i, old, new)| {
            let c = &system.connections[*i];
            format!("{}.{} -> {}.{} ({} -> {new})", c.start_element, c.start_connector, c.end_element, c.end_connector, old.unwrap_or(f64::NAN))
        })
        .collect();
    Err(usage(system, format!("the connected values do not settle after {MAX_PASSES} passes (a loop of direct feedthroughs); still moving: {}", which.join("; "))))
}

/// Components ordered sources-first along the connections (depth-first; feedback edges, which
/// every closed-loop system has, are cut where the depth-first search meets them).
fn gauss_seidel_order(n: usize, links: &[Link]) -> Vec<usize> {
    let mut order = Vec::with_capacity(n);
    let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
    fn visit(i: usize, links: &[Link], state: &mut [u8], order: &mut Vec<usize>) {
        if state[i] != 0 {
            return;
        }
        state[i] = 1;
        for l in links.iter().filter(|l| l.to.slave == i) {
            visit(l.from.slave, links, state, order);
        }
        state[i] = 2;
        order.push(i);
    }
    for i in 0..n {
        visit(i, links, &mut state, &mut order);
    }
    order
}
