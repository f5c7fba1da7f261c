#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The co-simulation algorithm on a system of two Battery FMUs: `a` is discharged at 10 A,
//! `b` is fed with the current that flows in `a` (a.i_actual -> b.i_batt).

use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
use cosim::ssp::{Component, Connection, System, Value};
use std::path::{Path, PathBuf};

fn battery_fmu() -> PathBuf {
    std::env::var_os("HEV_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu"))
        .join("Battery.fmu")
}

fn system() -> System {
    System {
        name: "two packs".into(),
        components: vec![
            Component { name: "b".into(), source: "resources/Battery.fmu".into(), parameters: vec![("SOC_init".into(), Value::Real(0.7))] },
            Component { name: "a".into(), source: "resources/Battery.fmu".into(), parameters: vec![("i_batt".into(), Value::Real(10.0))] },
        ],
        connections: vec![Connection::new("a", "i_actual", "b", "i_batt")],
        start_time: 0.0,
        stop_time: Some(100.0),
        ..System::default()
    }
}

fn run(ordering: Ordering) -> Vec<Vec<f64>> {
    let loaded = Loaded::open(&[battery_fmu(), battery_fmu()]).unwrap();
    let opts = Options { start: 0.0, stop: 100.0, step: 0.5, ordering, output_every: 20, record: vec!["a.SOC".into(), "b.SOC".into(), "b.i_batt".into()], extrapolate: false };
    let mut buf = Vec::new();
    let mut rec = CsvRecorder::new(&mut buf);
    let mut calls = 0;
    let stats = master::run(&system(), &loaded, &opts, &mut rec, &mut |_, _| calls += 1).unwrap();
    drop(rec);
    assert_eq!(stats.steps, 200);
    assert_eq!(calls, 200);
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,a.SOC,b.SOC,b.i_batt"));
    lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect()
}

#[test]
fn every_ordering_follows_eq_2_17_and_the_connection() {
    for ordering in [Ordering::Jacobi, Ordering::JacobiIterated, Ordering::GaussSeidel] {
        let rows = run(ordering);
        assert_eq!(rows.len(), 11); // t = 0, 10, ..., 100
        for r in &rows {
            let t = r[0];
            assert!((r[1] - (0.6 - 10.0 * t / (3600.0 * 6.2))).abs() < 1e-12, "{ordering:?} a at {t}");
            // b gets a's current from the initialization on (exchanged in initialization mode)
            assert!((r[2] - (0.7 - 10.0 * t / (3600.0 * 6.2))).abs() < 1e-12, "{ordering:?} b at {t}");
            assert_eq!(r[3], 10.0);
        }
    }
}

#[test]
fn ssp_archive_round_trip_runs_the_same() {
    let tmp = tempfile::tempdir().unwrap();
    let ssp = tmp.path().join("two packs.ssp");
    let sys = system();
    let xml = sys.to_ssd(&|_| vec![]);
    cosim::ssp::write_ssp(&ssp, &xml, &[("resources/Battery.fmu".into(), battery_fmu())]).unwrap();
    let (back, paths) = cosim::ssp::read_ssp(&ssp, &tmp.path().join("x")).unwrap();
    assert_eq!(back, sys);
    assert_eq!(paths.len(), 2);
    assert!(paths[0].is_file());
}

#[test]
fn bad_wiring_is_reported_before_running() {
    let loaded = Loaded::open(&[battery_fmu(), battery_fmu()]).unwrap();
    let mut sys = system();
    sys.connections[0].start_connector = "i_batt".into(); // an input as a source
    let opts = Options { start: 0.0, stop: 1.0, step: 0.5, ordering: Ordering::Jacobi, output_every: 1, record: vec![], extrapolate: false };
    let mut rec = CsvRecorder::new(Vec::new());
    let e = master::run(&sys, &loaded, &opts, &mut rec, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("'a.i_batt' has causality input, where a connection needs output"), "{e}");
    let mut sys = system();
    sys.connections[0].end_connector = "nothing".into();
    let e = master::run(&sys, &loaded, &opts, &mut rec, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("has no variable 'nothing'"), "{e}");
    let opts = Options { stop: 1.2, ..opts };
    let e = master::run(&system(), &loaded, &opts, &mut rec, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("not a whole number"), "{e}");
}

#[test]
fn a_refused_parameter_stops_the_run_naming_the_component_and_cause() {
    let loaded = Loaded::open(&[battery_fmu(), battery_fmu()]).unwrap();
    let mut sys = system();
    sys.components[1].parameters.push(("SOC_init".into(), Value::Real(0.101)));
    sys.components[1].parameters.push(("i_batt".into(), Value::Real(80.0)));
    sys.components[0].parameters.push(("SOC_max".into(), Value::Real(2.0))); // outside [0, 1]
    let opts = Options { start: 0.0, stop: 10.0, step: 1.0, ordering: Ordering::Jacobi, output_every: 1, record: vec!["a.SOC".into()], extrapolate: false };
    let mut rec = CsvRecorder::new(Vec::new());
    let e = master::run(&sys, &loaded, &opts, &mut rec, &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("'b'") && e.contains("fmi2SetReal") && e.contains("outside its range"), "{e}");
}

/// Stops the run once a.SOC falls below a threshold.
struct StopBelow {
    threshold: f64,
    rows: Vec<(f64, f64)>,
}

impl master::Recorder for StopBelow {
    fn header(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, t: f64, v: &[f64]) -> std::io::Result<()> {
        self.rows.push((t, v[0]));
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
    fn stop_requested(&self) -> bool {
        self.rows.last().is_some_and(|r| r.1 < self.threshold)
    }
}

#[test]
fn a_recorder_can_end_the_run_at_a_recorded_row() {
    let loaded = Loaded::open(&[battery_fmu(), battery_fmu()]).unwrap();
    let opts = Options { start: 0.0, stop: 100.0, step: 0.5, ordering: Ordering::GaussSeidel, output_every: 20, record: vec!["a.SOC".into()], extrapolate: false };
    // a.SOC = 0.6 − 10 t / (3600 · 6.2): below 0.595 from t = 11.16 s, the first row after it 20 s
    let mut rec = StopBelow { threshold: 0.595, rows: Vec::new() };
    let stats = master::run(&system(), &loaded, &opts, &mut rec, &mut |_, _| {}).unwrap();
    assert_eq!(stats.end_time, 20.0);
    assert_eq!(stats.steps, 40);
    assert_eq!(rec.rows.iter().map(|r| r.0).collect::<Vec<_>>(), [0.0, 10.0, 20.0]);
}

/// An FMU that several components use is unpacked once per run, not once per component: out
/// of the SSP one file (the two paths are the same), and one opened, unpacked FMU shared by
/// the components.
#[test]
fn an_fmu_used_by_several_components_is_unpacked_once() {
    let tmp = tempfile::tempdir().unwrap();
    let ssp = tmp.path().join("two packs.ssp");
    let sys = system();
    cosim::ssp::write_ssp(&ssp, &sys.to_ssd(&|_| vec![]), &[("resources/Battery.fmu".into(), battery_fmu())]).unwrap();
    let dir = tmp.path().join("x");
    let (_, paths) = cosim::ssp::read_ssp(&ssp, &dir).unwrap();
    assert_eq!(paths, [dir.join("resources/Battery.fmu"), dir.join("resources/Battery.fmu")]);
    assert_eq!(std::fs::read_dir(dir.join("resources")).unwrap().count(), 1);
    let loaded = Loaded::open(&paths).unwrap();
    let (a, b) = (loaded.fmu(0).unwrap(), loaded.fmu(1).unwrap());
    assert!(std::ptr::eq(a, b), "each component has its own unpacked copy");
    assert_eq!(a.resource_uri(), b.resource_uri());
}
