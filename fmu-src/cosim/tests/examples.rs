#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The programs of `examples/`, run here as a user would run them (their functions called on
//! Probe.fmu and an .ssp of it), their results checked against what Probe computes.

#[allow(dead_code)]
#[path = "../examples/simulate.rs"]
mod simulate;

mod common;
use common::{probe, ssd, ssp_with};

/// The value of column `name` in the last row of `csv`.
fn last(csv: &str, name: &str) -> f64 {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    csv.lines().last().unwrap().split(',').nth(i).unwrap().parse().unwrap()
}

/// An FMU alone: Probe with x = 0 (its start value) and gain 1 gives y = time; over 0.5 s in
/// steps of 0.1 s, 5 steps and a last row at 0.5 s. Without STOP: Probe's stopTime 1 s and
/// stepSize 0.1 s.
#[test]
fn simulate_runs_an_fmu_to_its_times_or_the_given_ones() {
    let fmu = probe().display().to_string();
    let mut out = Vec::new();
    let stats = simulate::simulate(&[fmu.clone(), "0.5".into(), "0.1".into()], &mut out).unwrap();
    let csv = String::from_utf8(out).unwrap();
    assert_eq!((stats.steps, stats.end_time), (5, 0.5));
    assert_eq!((last(&csv, "time"), last(&csv, "Probe.y"), last(&csv, "Probe.time_s")), (0.5, 0.5, 0.5), "{csv}");
    let mut out = Vec::new();
    let stats = simulate::simulate(&[fmu], &mut out).unwrap();
    assert_eq!((stats.steps, stats.end_time), (10, 1.0));
}

/// An .ssp: Probe p with gain 2 and x = 1 bound by the system, to the SSD's stopTime 0.5 s at
/// the default step (1 ms: 500 steps): y = 2 · 1 + 0.5.
#[test]
fn simulate_runs_an_ssp() {
    let tmp = tempfile::tempdir().unwrap();
    let body = r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
<ssv:Parameter name="gain"><ssv:Real value="2"/></ssv:Parameter><ssv:Parameter name="x"><ssv:Real value="1"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component></ssd:Elements>"#;
    let path = ssp_with(tmp.path(), &ssd(body), &[]);
    let mut out = Vec::new();
    let stats = simulate::simulate(&[path.display().to_string()], &mut out).unwrap();
    let csv = String::from_utf8(out).unwrap();
    assert_eq!(stats.steps, 500);
    assert!((last(&csv, "p.y") - 2.5).abs() < 1e-12, "{csv}");
}

/// Bad input is an error that names it, before anything is run.
#[test]
fn simulate_names_what_it_cannot_run() {
    let e = simulate::simulate(&[], &mut std::io::sink()).unwrap_err().to_string();
    assert!(e.starts_with("usage: simulate"), "{e}");
    let e = simulate::simulate(&["/nonexistent/x.fmu".into()], &mut std::io::sink()).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/x.fmu: cannot open"), "{e}");
    let e = simulate::simulate(&[probe().display().to_string(), "soon".into()], &mut std::io::sink()).unwrap_err().to_string();
    assert!(e.starts_with("STOP 'soon': "), "{e}");
    // 0.25 s is not a whole number of Probe's 0.1 s steps
    let e = simulate::simulate(&[probe().display().to_string(), "0.25".into()], &mut std::io::sink()).unwrap_err().to_string();
    assert!(e.contains("not a whole number"), "{e}");
}
