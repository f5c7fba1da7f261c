#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The FMI calls a communication step makes, counted where they arrive (Probe.fmu compiled to
//! count its fmi2GetReal calls, or its set calls).

mod common;

use common::{counting_probe, probe, set_counting_probe};
use cosim::master::{self, Loaded, Options, Ordering, Recorder};
use cosim::ssp::{Component, Connection, System};

/// Keeps the last row.
#[derive(Default)]
struct Last(Vec<f64>);

impl Recorder for Last {
    fn header(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, v: &[f64]) -> std::io::Result<()> {
        self.0 = v.to_vec();
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The fmi2GetReal calls made on `a` in a run of `steps` steps of 0.1 s (rows at the start and
/// the end only), the system `a.y -> b.x`, `a.y -> c.x`, `a.ix -> c.x_d`.
fn gets_on_a(ordering: Ordering, steps: u32) -> f64 {
    gets_on_a_recording(ordering, steps, u64::from(steps), &["a.steps"])
}

/// As [`gets_on_a`], with a row every `every` steps of the variables `record` (the last one
/// `a.steps`).
fn gets_on_a_recording(ordering: Ordering, steps: u32, every: u64, record: &[&str]) -> f64 {
    let comp = |name: &str| Component { name: name.into(), source: "resources/Probe.fmu".into(), parameters: vec![] };
    let sys = System {
        name: "fan-out".into(),
        components: vec![comp("a"), comp("b"), comp("c")],
        connections: vec![Connection::new("a", "y", "b", "x"), Connection::new("a", "y", "c", "x"), Connection::new("a", "ix", "c", "x_d")],
        start_time: 0.0,
        stop_time: None,
        ..System::default()
    };
    let loaded = Loaded::open(&vec![counting_probe(); 3]).unwrap();
    let stop = 0.1 * f64::from(steps);
    let record = record.iter().map(|&r| r.to_owned()).collect();
    let opts = Options { start: 0.0, stop, step: 0.1, ordering, output_every: every, record, extrapolate: false };
    let mut rec = Last::default();
    master::run_quiet(&sys, &loaded, &opts, &mut rec).unwrap();
    rec.0.last().copied().unwrap()
}

/// A row reads the recorded numbers in one call per instance and type: the two Reals of `a`
/// (and its Integer `steps`, the count) cost one fmi2GetReal a row (two when they were read
/// one by one). With Jacobi a row makes no other call (its values are those after the step).
#[test]
fn a_row_reads_an_instance_once() {
    let record = ["a.y", "a.ix", "a.steps"];
    let rows = gets_on_a_recording(Ordering::Jacobi, 10, 1, &record);
    let ends = gets_on_a_recording(Ordering::Jacobi, 10, 10, &record);
    assert_eq!((rows - ends) / 9.0, 1.0, "{rows} calls with a row at every step, {ends} with rows at the start and the end");
}

/// Every value an instance gives between two of its steps is read in one call: `a`'s outputs
/// feed three inputs of two instances, and each step reads them with one fmi2GetReal, with
/// Gauss-Seidel (`b` and `c` step after `a`, which does not change in between; two calls when
/// each instance read its own inputs) and with Jacobi (every output read before any input is
/// set; three calls when the values were read link by link).
#[test]
fn each_source_is_read_once_per_step() {
    for ordering in [Ordering::GaussSeidel, Ordering::Jacobi] {
        let per_step = (gets_on_a(ordering, 20) - gets_on_a(ordering, 10)) / 10.0;
        assert_eq!(per_step, 1.0, "{ordering:?}");
    }
}

/// The set calls made on `c` in a run of `steps` steps of 0.1 s (rows at the start and the end
/// only), 100 per fmi2SetReal, 10 per fmi2SetInteger, 1 per fmi2SetBoolean, its four inputs
/// fed by `a` and `b` in links that alternate the types: Real, Integer, Real, Boolean.
fn sets_on_c(ordering: Ordering, steps: u32) -> f64 {
    let comp = |name: &str| Component { name: name.into(), source: "resources/Probe.fmu".into(), parameters: vec![] };
    let sys = System {
        name: "fan-in".into(),
        components: vec![comp("a"), comp("b"), comp("c")],
        connections: vec![Connection::new("a", "y", "c", "x"), Connection::new("a", "i_out", "c", "i_in"), Connection::new("b", "y", "c", "x_d"), Connection::new("a", "b_out", "c", "b_in")],
        start_time: 0.0,
        stop_time: None,
        ..System::default()
    };
    let loaded = Loaded::open(&vec![set_counting_probe(); 3]).unwrap();
    let opts = Options { start: 0.0, stop: 0.1 * f64::from(steps), step: 0.1, ordering, output_every: u64::from(steps), record: vec!["c.steps".into()], extrapolate: false };
    let mut rec = Last::default();
    master::run_quiet(&sys, &loaded, &opts, &mut rec).unwrap();
    rec.0.last().copied().unwrap()
}

/// A step sets an instance's inputs in one call per type, whatever the order of the links into
/// it, and only the types whose values changed: `c`'s two Reals (`a.y` moves with the time) in
/// one fmi2SetReal each step; its Integer and its Boolean, whose sources give the same value at
/// every step, not again after the first step (100 a step, with Gauss-Seidel and with Jacobi;
/// 111 when every type was set at each step, 211 when a Real run was cut by the links of
/// another type, set in the links' order).
#[test]
fn each_destination_is_set_once_per_type_per_step() {
    for ordering in [Ordering::GaussSeidel, Ordering::Jacobi] {
        let per_step = (sets_on_c(ordering, 20) - sets_on_c(ordering, 10)) / 10.0;
        assert_eq!(per_step, 100.0, "{ordering:?}");
    }
}

/// Keeps every row.
#[derive(Default)]
struct Rows(Vec<Vec<f64>>);

impl Recorder for Rows {
    fn header(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, v: &[f64]) -> std::io::Result<()> {
        self.0.push(v.to_vec());
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// An input whose source moves is set at every step (a set is left out only where the input
/// holds the same value already): `a.steps`, a new count at each step, feeds `c.i_in`, and
/// `c.i_out` (its `count`, 1, + `c.i_in`) follows it at every row, while the Integer `b.i_out`
/// into `c`'s other instance `d` stays 1: with Gauss-Seidel `c` takes `a.steps` after `a`'s
/// step (`c.i_out` = `a.steps` + 1), with Jacobi before it (`c.i_out` = `a.steps`).
#[test]
fn a_changed_value_is_always_set() {
    let comp = |name: &str| Component { name: name.into(), source: "resources/Probe.fmu".into(), parameters: vec![] };
    let sys = System {
        name: "count".into(),
        components: vec![comp("a"), comp("b"), comp("c"), comp("d")],
        connections: vec![Connection::new("a", "steps", "c", "i_in"), Connection::new("b", "i_out", "d", "i_in")],
        start_time: 0.0,
        stop_time: None,
        ..System::default()
    };
    let loaded = Loaded::open(&vec![probe(); 4]).unwrap();
    for (ordering, late) in [(Ordering::GaussSeidel, 1.0), (Ordering::Jacobi, 0.0)] {
        let record = ["a.steps", "c.i_out", "d.i_out"].map(String::from).to_vec();
        let opts = Options { start: 0.0, stop: 2.0, step: 0.1, ordering, output_every: 1, record, extrapolate: false };
        let mut rec = Rows::default();
        master::run_quiet(&sys, &loaded, &opts, &mut rec).unwrap();
        assert_eq!(rec.0.len(), 21, "{ordering:?}");
        for (k, row) in rec.0.iter().enumerate().skip(1) {
            assert_eq!(row[0], k as f64, "{ordering:?}: a.steps at row {k}");
            assert_eq!(row[1], row[0] + late, "{ordering:?}: c.i_out at row {k}, a.steps {}", row[0]);
            assert_eq!(row[2], 2.0, "{ordering:?}: d.i_out at row {k}");
        }
    }
}

/// The exchange before a Gauss-Seidel row reads a source instance in one call for all its
/// values that feed links, not link by link: `a` feeds three links (`a.y` twice, `a.ix` once),
/// and a row costs one fmi2GetReal on `a` for the exchange and one for the recorded values (four
/// when the exchange read each link's source on its own).
#[test]
fn a_row_exchange_reads_a_source_once() {
    let record = ["a.y", "a.ix", "a.steps"];
    let rows = gets_on_a_recording(Ordering::GaussSeidel, 10, 1, &record);
    let ends = gets_on_a_recording(Ordering::GaussSeidel, 10, 10, &record);
    assert_eq!((rows - ends) / 9.0, 2.0, "{rows} calls with a row at every step, {ends} with rows at the start and the end");
}

/// The fmi2GetReal calls made on `a` per step of 0.1 s with Gauss-Seidel, rows every `every`
/// steps (`None`: at the start and the end only), in the loop `c.ix -> a.x`, `a.ix -> b.x`, `b.ix -> c.x` (integrals: no direct
/// feedthrough) with `a.ix -> d.x` too: the order is b, c, a, d, so that `b` reads `a` before
/// `a` steps and `d` after it.
fn gets_on_a_in_a_loop(every: Option<u64>) -> f64 {
    let comp = |name: &str| Component { name: name.into(), source: "resources/Probe.fmu".into(), parameters: vec![] };
    let sys = System {
        name: "loop".into(),
        components: vec![comp("a"), comp("b"), comp("c"), comp("d")],
        connections: vec![Connection::new("c", "ix", "a", "x"), Connection::new("a", "ix", "b", "x"), Connection::new("b", "ix", "c", "x"), Connection::new("a", "ix", "d", "x")],
        start_time: 0.0,
        stop_time: None,
        ..System::default()
    };
    let loaded = Loaded::open(&vec![counting_probe(); 4]).unwrap();
    let run = |steps: u32| {
        let opts = Options { start: 0.0, stop: 0.1 * f64::from(steps), step: 0.1, ordering: Ordering::GaussSeidel, output_every: every.unwrap_or(u64::from(steps)), record: vec!["a.steps".into()], extrapolate: false };
        let mut rec = Last::default();
        master::run_quiet(&sys, &loaded, &opts, &mut rec).unwrap();
        rec.0.last().copied().unwrap()
    };
    (run(20) - run(10)) / 10.0
}

/// What `a` gives after its step in one step is what it gives before its step in the next
/// (nothing is set into it or steps it in between), so that `b`'s read of `a.ix` at the start of
/// a Gauss-Seidel step is the value `d` read at the end of the step before: one fmi2GetReal on
/// `a` a step (two when each step read `a` before and after its step). With a row at every
/// step, two: the row's exchange reads `a` too (and sets nothing into it: `a.x` holds what `c`
/// gives after its step already), and the row itself records only the Integer `a.steps`.
#[test]
fn a_value_read_after_a_step_serves_the_next_step() {
    assert_eq!(gets_on_a_in_a_loop(None), 1.0);
    assert_eq!(gets_on_a_in_a_loop(Some(1)), 2.0);
}
