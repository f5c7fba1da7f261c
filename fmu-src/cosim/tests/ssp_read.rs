#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! SSP 1.0 as other tools write it, read and run with Probe (`tests/probe/`): parameter values
//! that match no variable (SSP 1.0.1 ignores them), and transformations on connections
//! (`ssc:LinearTransformation`, `ssc:BooleanMappingTransformation`,
//! `ssc:IntegerMappingTransformation`), checked against their closed forms.

use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
use cosim::ssp;
use std::path::Path;

mod common;
use common::{ssd, ssp_with};

fn opts(stop: f64, step: f64, ordering: Ordering, record: &[&str]) -> Options {
    Options { start: 0.0, stop, step, ordering, output_every: 1, record: record.iter().map(|s| s.to_string()).collect(), extrapolate: false }
}

/// Reads `body` as an SSP of Probe components.
fn read(dir: &Path, body: &str) -> Result<(ssp::System, Loaded), String> {
    let path = ssp_with(dir, &ssd(body), &[]);
    let (sys, fmus) = ssp::read_ssp(&path, &dir.join("x")).map_err(|e| e.to_string())?;
    let loaded = Loaded::open(&fmus).map_err(|e| e.to_string())?;
    Ok((sys, loaded))
}

/// Runs and returns the columns `record` (parsed) by row, or the error.
fn run(sys: &ssp::System, loaded: &Loaded, o: &Options) -> Result<Vec<Vec<f64>>, String> {
    let mut buf = Vec::new();
    let mut rec = CsvRecorder::new(&mut buf);
    master::run(sys, loaded, o, &mut rec, &mut |_, _| {}).map_err(|e| e.to_string())?;
    drop(rec);
    let text = String::from_utf8(buf).unwrap();
    Ok(text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect())
}

/// A component's inline set and the system's binding with values that name nothing: one named
/// as no variable of Probe, one as no component, one as no connector of the system.
const UNMATCHED: &str = r#"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="s"><ssv:Parameters>
  <ssv:Parameter name="nothing"><ssv:Real value="1"/></ssv:Parameter>
  <ssv:Parameter name="ghost.x"><ssv:Real value="2"/></ssv:Parameter>
  <ssv:Parameter name="p.count"><ssv:Integer value="5"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
  <ssv:Parameter name="no_such"><ssv:Real value="3"/></ssv:Parameter>
  <ssv:Parameter name="flag"><ssv:Boolean value="true"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component></ssd:Elements>"#;

/// SSP 1.0.1 ignores a value that matches no connector: read and run with the others applied
/// (count 5: i_out = count + i_in = 5; flag: b_out = flag xor b_in = 1).
#[test]
fn values_that_match_nothing_are_ignored_and_listed() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut sys, loaded) = read(tmp.path(), UNMATCHED).unwrap();
    master::ignore_unmatched(&mut sys, &loaded);
    let o = opts(0.2, 0.1, Ordering::GaussSeidel, &["p.i_out", "p.b_out"]);
    let rows = run(&sys, &loaded, &o).unwrap();
    assert_eq!(rows.last().unwrap()[1..], [5.0, 1.0]);
}

/// The values that name nothing are listed once each, as `component.parameter` or as the
/// system's binding named them; a run without [`master::ignore_unmatched`] still refuses a
/// value that names no variable (a system built in code means every value it holds).
#[test]
fn the_ignored_values_are_listed_and_a_plain_run_refuses_them() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut sys, loaded) = read(tmp.path(), UNMATCHED).unwrap();
    let o = opts(0.2, 0.1, Ordering::GaussSeidel, &["p.i_out"]);
    let e = run(&sys, &loaded, &o).unwrap_err();
    assert!(e.contains("component 'p'") && e.contains("has no variable 'no_such'"), "{e}");
    let mut ignored = master::ignore_unmatched(&mut sys, &loaded);
    ignored.sort();
    assert_eq!(ignored, ["ghost.x", "nothing", "p.no_such"]);
    assert_eq!(run(&sys, &loaded, &o).unwrap().last().unwrap()[1], 5.0);
    // nothing left to ignore the second time but the system's own record
    assert_eq!(master::ignore_unmatched(&mut sys, &loaded).len(), 2);
}

/// a's time_s (= t), i_out (count 5 + 0) and b_out (flag true xor false) drive b's x, i_in and
/// b_in through a transformation each: x = 2 t + 3, i_in = 7 (5 maps to 7), b_in = false
/// (true maps to false).
const TRANSFORMED: &str = r#"<ssd:Elements>
  <ssd:Component name="a" source="resources/Probe.fmu"><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="a"><ssv:Parameters>
    <ssv:Parameter name="count"><ssv:Integer value="5"/></ssv:Parameter>
    <ssv:Parameter name="flag"><ssv:Boolean value="true"/></ssv:Parameter>
  </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>
  <ssd:Component name="b" source="resources/Probe.fmu"><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="b"><ssv:Parameters>
    <ssv:Parameter name="count"><ssv:Integer value="10"/></ssv:Parameter>
  </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>
</ssd:Elements>
<ssd:Connections>
  <ssd:Connection startElement="a" startConnector="time_s" endElement="b" endConnector="x"><ssc:LinearTransformation factor="2" offset="3"/></ssd:Connection>
  <ssd:Connection startElement="a" startConnector="i_out" endElement="b" endConnector="i_in"><ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/><ssc:MapEntry source="5" target="7"/></ssc:IntegerMappingTransformation></ssd:Connection>
  <ssd:Connection startElement="a" startConnector="b_out" endElement="b" endConnector="b_in"><ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/><ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation></ssd:Connection>
</ssd:Connections>"#;

/// The transformed values reach b, and b computes with them: y = gain x + t = 3 t + 3, i_out
/// = count + i_in = 17, b_out = flag xor b_in = false xor false = 0; at every row with the
/// orderings that exchange before a row is recorded, and a step late with the Jacobi of
/// fmpy.ssp, libcosim and ecos (x set at t - h: y = 2 (t - h) + 3 + t, x = 3 at the first row).
#[test]
fn transformations_on_connections_are_applied_as_their_closed_forms() {
    let tmp = tempfile::tempdir().unwrap();
    let (sys, loaded) = read(tmp.path(), TRANSFORMED).unwrap();
    let h = 0.1;
    for ordering in [Ordering::GaussSeidel, Ordering::JacobiIterated, Ordering::Jacobi] {
        let o = opts(0.5, h, ordering, &["b.x", "b.y", "b.i_in", "b.i_out", "b.b_in", "b.b_out"]);
        let rows = run(&sys, &loaded, &o).unwrap();
        assert_eq!(rows.len(), 6, "{ordering:?}");
        for r in &rows {
            let t = r[0];
            let held = if ordering == Ordering::Jacobi { (t - h).max(0.0) } else { t };
            let x = 2.0 * held + 3.0;
            assert!((r[1] - x).abs() < 1e-12 && (r[2] - (x + t)).abs() < 1e-12, "{ordering:?} t = {t}: x {} y {} against {x} {}", r[1], r[2], x + t);
            assert_eq!(r[3..], [7.0, 17.0, 0.0, 0.0], "{ordering:?} t = {t}");
        }
    }
}

/// A transformation that cannot be right is refused by name: when the SSD is read (a mapping
/// without entries, a value twice, a value not of its type, two transformations, a factor that
/// is no number), before the run (on connections whose types it does not take, or on the
/// system's own connector), or at the value it has no answer for (the connection and the
/// value named: an unmapped Integer, a linear result beyond the doubles).
#[test]
fn transformations_that_cannot_be_right_are_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let two = r#"<ssd:Elements><ssd:Component name="a" source="resources/Probe.fmu"/><ssd:Component name="b" source="resources/Probe.fmu"/></ssd:Elements>"#;
    let with = |from: &str, to: &str, t: &str| format!(r#"{two}<ssd:Connections><ssd:Connection startElement="a" startConnector="{from}" endElement="b" endConnector="{to}">{t}</ssd:Connection></ssd:Connections>"#);
    let at_read = [
        (with("i_out", "i_in", "<ssc:IntegerMappingTransformation/>"), "the connection a.i_out -> b.i_in: its mapping has no MapEntry (one at least)"),
        (
            with("i_out", "i_in", r#"<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/><ssc:MapEntry source="1" target="3"/></ssc:IntegerMappingTransformation>"#),
            "the connection a.i_out -> b.i_in: the source value 1 is mapped twice",
        ),
        (
            with("b_out", "b_in", r#"<ssc:BooleanMappingTransformation><ssc:MapEntry source="yes" target="false"/></ssc:BooleanMappingTransformation>"#),
            "the connection a.b_out -> b.b_in: the MapEntry's value 'yes' is not of the mapping's type",
        ),
        (with("y", "x", r#"<ssc:LinearTransformation factor="2"/><ssc:LinearTransformation/>"#), "the connection a.y -> b.x has two transformations (one at most)"),
        (with("y", "x", r#"<ssc:LinearTransformation factor="NaN"/>"#), r#"LinearTransformation factor="NaN" is not a finite number"#),
    ];
    for (body, expected) in at_read {
        let e = read(tmp.path(), &body).map(|_| ()).unwrap_err();
        assert!(e.contains(expected) && e.contains("probe.ssp"), "expected '{expected}' in: {e}");
    }
    let o = opts(0.5, 0.1, Ordering::GaussSeidel, &["b.y"]);
    let system_input = format!(
        r#"<ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors>{two}<ssd:Connections><ssd:Connection startConnector="u" endElement="b" endConnector="x"><ssc:LinearTransformation factor="2"/></ssd:Connection></ssd:Connections>"#
    );
    let at_run = [
        (with("i_out", "i_in", r#"<ssc:LinearTransformation factor="2"/>"#), "connection a.i_out -> b.i_in: a ssc:LinearTransformation joins Reals, not Integer -> Integer"),
        (
            with("y", "x", r#"<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/></ssc:BooleanMappingTransformation>"#),
            "connection a.y -> b.x: a ssc:BooleanMappingTransformation joins Booleans, not Real -> Real",
        ),
        (system_input, "connection .u -> b.x: a ssc:LinearTransformation on a connection of the system's own connector is not supported"),
        // a's i_out is count 1 + 0: no entry maps 1
        (
            with("i_out", "i_in", r#"<ssc:IntegerMappingTransformation><ssc:MapEntry source="5" target="7"/></ssc:IntegerMappingTransformation>"#),
            "its output 'i_out' is 1 at t = 0 s, and the connection to b.i_in: its ssc:IntegerMappingTransformation has no MapEntry for it",
        ),
        // time_s = 0.1 s: 1.7e307 + 1.7e308 is beyond the largest double (1.8e308)
        (
            with("time_s", "x", r#"<ssc:LinearTransformation factor="1.7e308" offset="1.7e308"/>"#),
            "its output 'time_s' is 0.1 at t = 0.1 s, and the connection to b.x: its ssc:LinearTransformation (factor 1.7e308, offset 1.7e308) gives no finite number for it",
        ),
    ];
    for (body, expected) in at_run {
        let (sys, loaded) = read(tmp.path(), &body).unwrap();
        let e = run(&sys, &loaded, &o).unwrap_err();
        assert!(e.contains(expected), "expected '{expected}' in: {e}");
    }
    // a loop a.y -> b.x, b.ix -> a.x times 1e10 (y = x + t, ix the integral of x): b's integral
    // grows some 1e9-fold a step of 0.1 s, finite for 35 steps, then beyond the doubles;
    // the value is shown in exponent form, not as a number of 300 digits
    let growing = format!(
        r#"{two}<ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="x"/><ssd:Connection startElement="b" startConnector="ix" endElement="a" endConnector="x"><ssc:LinearTransformation factor="1e10"/></ssd:Connection></ssd:Connections>"#
    );
    let (sys, loaded) = read(tmp.path(), &growing).unwrap();
    let e = run(&sys, &loaded, &opts(10.0, 0.1, Ordering::GaussSeidel, &["b.y"])).unwrap_err();
    let at = time_of(&e);
    assert!(at > 1.0, "it overflowed only after many steps: {e}");
    assert!(e.contains("its output 'ix' is ") && e.contains("e30") && e.contains("(factor 10000000000, offset 0) gives no finite number"), "{e}");
    assert!(!e.contains(&"0".repeat(20)), "a number of hundreds of digits in: {e}");
}

/// The `t = ... s` of an error message.
fn time_of(e: &str) -> f64 {
    e.split("at t = ").nth(1).and_then(|r| r.split(' ').next()).and_then(|t| t.parse().ok()).unwrap_or(f64::NAN)
}

/// A sub-system (`ssd:System` in `ssd:Elements`) with its own connectors and bindings: `in`
/// fed from src, `out` feeding dst and the system's output `total`, `k` set by its binding
/// (nothing outside feeds it), its component's gain by its binding of `p.gain`.
const NESTED: &str = r#"<ssd:Connectors><ssd:Connector name="total" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>
<ssd:Elements>
  <ssd:Component name="src" source="resources/Probe.fmu"/>
  <ssd:System name="sub">
    <ssd:Connectors>
      <ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="k" kind="input"><ssc:Integer/></ssd:Connector>
      <ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="sub"><ssv:Parameters>
      <ssv:Parameter name="p.gain"><ssv:Real value="2"/></ssv:Parameter>
      <ssv:Parameter name="k"><ssv:Integer value="4"/></ssv:Parameter>
      <ssv:Parameter name="p.nothing"><ssv:Real value="2"/></ssv:Parameter>
    </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    <ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/></ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startConnector="in" endElement="p" endConnector="x"/>
      <ssd:Connection startConnector="k" endElement="p" endConnector="i_in"/>
      <ssd:Connection startElement="p" startConnector="y" endConnector="out"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Component name="dst" source="resources/Probe.fmu"/>
</ssd:Elements>
<ssd:Connections>
  <ssd:Connection startElement="src" startConnector="y" endElement="sub" endConnector="in"/>
  <ssd:Connection startElement="sub" startConnector="out" endElement="dst" endConnector="x"/>
  <ssd:Connection startElement="sub" startConnector="out" endConnector="total"/>
</ssd:Connections>"#;

/// The sub-system flattened: its component named sub.p, the connections through its
/// connectors followed to their sources (src.y -> sub.p.x, sub.p.y -> dst.x and -> total), its
/// bound input given to p (i_in = 4: i_out = count 1 + 4 = 5), its unmatched value listed as
/// sub.p.nothing. The closed forms (src.y = t, x = 0 there): sub.p.y = 2 t + t = 3 t, dst.y =
/// 3 t + t = 4 t, total = 3 t, with the orderings that exchange before a row.
#[test]
fn a_nested_system_is_flattened_with_its_connectors_and_bindings() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut sys, loaded) = read(tmp.path(), NESTED).unwrap();
    let names: Vec<&str> = sys.components.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["src", "sub.p", "dst"]);
    let links: Vec<String> = sys.connections.iter().map(|c| format!("{}.{}>{}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector)).collect();
    assert_eq!(links, ["src.y>sub.p.x", "sub.p.y>dst.x", "sub.p.y>.total"]);
    assert_eq!(master::ignore_unmatched(&mut sys, &loaded), ["sub.p.nothing"]);
    for ordering in [Ordering::GaussSeidel, Ordering::JacobiIterated] {
        let rows = run(&sys, &loaded, &opts(0.5, 0.1, ordering, &["sub.p.y", "dst.y", "total", "sub.p.i_out"])).unwrap();
        assert_eq!(rows.len(), 6);
        for r in &rows {
            let t = r[0];
            assert!((r[1] - 3.0 * t).abs() < 1e-12 && (r[2] - 4.0 * t).abs() < 1e-12 && (r[3] - 3.0 * t).abs() < 1e-12, "{ordering:?} t = {t}: {r:?}");
            assert_eq!(r[4], 5.0, "{ordering:?} t = {t}");
        }
    }
}

/// A sub-system with nothing to run (OMSimulator writes such, holding only connectors and
/// annotations) is read as nothing; a system with nothing to run at all is refused.
#[test]
fn an_empty_sub_system_is_nothing_and_an_empty_system_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let sub = r#"<ssd:System name="inner"><ssd:Connectors><ssd:Connector name="c" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:System>"#;
    let (sys, _) = read(tmp.path(), &format!(r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/>{sub}<ssd:System name="void"/></ssd:Elements>"#)).unwrap();
    assert_eq!(sys.components.len(), 1);
    let e = read(tmp.path(), &format!("<ssd:Elements>{sub}</ssd:Elements>")).map(|_| ()).unwrap_err();
    assert!(e.ends_with("the system 'probes' has no components"), "{e}");
}

/// A sub-system's wiring that cannot be followed is refused by name.
#[test]
fn a_nested_system_that_cannot_be_flattened_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (NESTED.replace(r#"endElement="sub" endConnector="in""#, r#"endElement="sub" endConnector="nope""#), "names the connector 'nope' of the sub-system 'sub', which it does not declare"),
        (NESTED.replace(r#"<ssd:Component name="dst""#, r#"<ssd:Component name="sub""#).replace(r#"endElement="dst""#, r#"endElement="sub""#), "a component and a sub-system are both named 'sub'"),
        (NESTED.replace(r#"startElement="sub" startConnector="out" endElement="dst""#, r#"startElement="sub" startConnector="in" endElement="dst""#), "the sub-system 'sub''s input connector 'in' cannot start it"),
        (
            NESTED.replace(r#"<ssd:Connection startElement="sub" startConnector="out" endElement="dst" endConnector="x"/>"#, r#"<ssd:Connection startElement="sub" startConnector="out" endElement="dst" endConnector="x"><ssc:LinearTransformation factor="2"/></ssd:Connection>"#)
                .replace(r#"<ssd:Connection startElement="p" startConnector="y" endConnector="out"/>"#, r#"<ssd:Connection startElement="p" startConnector="y" endConnector="out"><ssc:LinearTransformation factor="3"/></ssd:Connection>"#),
            "both transform the value",
        ),
    ];
    for (body, expected) in cases {
        let e = read(tmp.path(), &body).map(|_| ()).unwrap_err();
        assert!(e.contains(expected) && e.contains("probe.ssp"), "expected '{expected}' in: {e}");
    }
}

/// A transformation on one link of a chain through a sub-system's connector acts on the whole
/// chain: on sub.out -> dst.x or on the sub-system's own p.y -> out, dst.x = 2 · 3 t, dst.y =
/// 6 t + t = 7 t. (The chain from p.y to the system's output total then carries it too, which
/// is refused by name: a system output is recorded as its source is.)
#[test]
fn a_transformation_on_a_chain_through_a_sub_system_is_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let outer = r#"<ssd:Connection startElement="sub" startConnector="out" endElement="dst" endConnector="x"/>"#;
    let inner = r#"<ssd:Connection startElement="p" startConnector="y" endConnector="out"/>"#;
    let total = r#"<ssd:Connection startElement="sub" startConnector="out" endConnector="total"/>"#;
    for link in [outer, inner] {
        let body = NESTED.replace(link, &link.replace("/>", r#"><ssc:LinearTransformation factor="2"/></ssd:Connection>"#));
        let (mut sys, mut loaded) = read(tmp.path(), &body).unwrap();
        master::ignore_unmatched(&mut sys, &loaded);
        let o = opts(0.5, 0.1, Ordering::GaussSeidel, &["dst.x", "dst.y"]);
        if link == inner {
            let e = run(&sys, &loaded, &o).unwrap_err();
            assert!(e.contains("connection sub.p.y -> .total: a ssc:LinearTransformation on a connection of the system's own connector is not supported"), "{e}");
            let (s, l) = read(tmp.path(), &body.replace(total, "").replace(r#"<ssd:Connector name="total" kind="output"><ssc:Real/></ssd:Connector>"#, "")).unwrap();
            (sys, loaded) = (s, l);
            master::ignore_unmatched(&mut sys, &loaded);
        }
        for r in &run(&sys, &loaded, &o).unwrap() {
            let t = r[0];
            assert!((r[1] - 6.0 * t).abs() < 1e-12 && (r[2] - 7.0 * t).abs() < 1e-12, "{link} t = {t}: {r:?}");
        }
    }
}

/// The system's binding of a sub-system's input connector (`sub.k`) is that connector's value,
/// as the sub-system's own binding of `k` is: p.i_in = 4, i_out = 5; it is no unmatched value.
#[test]
fn a_binding_of_a_sub_systems_connector_sets_what_it_feeds() {
    let tmp = tempfile::tempdir().unwrap();
    let top = r#"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="top"><ssv:Parameters>
      <ssv:Parameter name="sub.k"><ssv:Integer value="4"/></ssv:Parameter>
    </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
<ssd:Elements>"#;
    let body = NESTED.replace(r#"<ssv:Parameter name="k"><ssv:Integer value="4"/></ssv:Parameter>"#, "").replacen("<ssd:Elements>", top, 1);
    let (mut sys, loaded) = read(tmp.path(), &body).unwrap();
    assert_eq!(master::ignore_unmatched(&mut sys, &loaded), ["sub.p.nothing"]);
    let rows = run(&sys, &loaded, &opts(0.2, 0.1, Ordering::GaussSeidel, &["sub.p.i_out"])).unwrap();
    assert_eq!(rows.last().unwrap()[1], 5.0);
    // a value that would have to pass a transformation is refused, by either binding
    let mapped = |b: &str| {
        b.replace(
            r#"<ssd:Connection startConnector="k" endElement="p" endConnector="i_in"/>"#,
            r#"<ssd:Connection startConnector="k" endElement="p" endConnector="i_in"><ssc:IntegerMappingTransformation><ssc:MapEntry source="4" target="5"/></ssc:IntegerMappingTransformation></ssd:Connection>"#,
        )
    };
    for (b, expected) in [
        (mapped(&body), "a ssc:IntegerMappingTransformation on the connection from the sub-system 'sub''s input 'k', which the binding 'sub.k' sets, is not supported"),
        (mapped(NESTED), "the sub-system 'sub': a ssc:IntegerMappingTransformation on the connection from its input 'k', which its binding sets, is not supported"),
    ] {
        let e = read(tmp.path(), &b).map(|_| ()).unwrap_err();
        assert!(e.contains(expected) && e.contains("probe.ssp"), "expected '{expected}' in: {e}");
    }
}

/// Systems nested as deep as [`cosim::MAX_SYSTEM_DEPTH`] are read (their component named by
/// the path of sub-systems); one level more is refused before anything is unpacked, naming the
/// sub-system and where it is (a chain 30000 deep took 32 s).
#[test]
fn systems_nested_too_deep_are_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let nested = |n: usize| {
        let open: String = (1..=n).map(|k| format!(r#"<ssd:System name="s{k}"><ssd:Elements>"#)).collect();
        format!(r#"<ssd:Elements>{open}<ssd:Component name="p" source="resources/Probe.fmu"/>{}</ssd:Elements>"#, "</ssd:Elements></ssd:System>".repeat(n))
    };
    let deepest = cosim::MAX_SYSTEM_DEPTH - 1; // below the top system
    let (sys, _) = read(tmp.path(), &nested(deepest)).unwrap();
    let path: Vec<String> = (1..=deepest).map(|k| format!("s{k}")).collect();
    assert_eq!(sys.components.iter().map(|c| c.name.clone()).collect::<Vec<_>>(), [format!("{}.p", path.join("."))]);
    let e = read(tmp.path(), &nested(deepest + 1)).map(|_| ()).unwrap_err();
    assert!(e.contains(&format!("systems nested more than {} deep (at line ", cosim::MAX_SYSTEM_DEPTH)) && e.contains(&format!("sub-system 's{}'): refused", deepest + 1)), "{e}");
}

/// A component's source with a `..` is refused as such, even where it would come back inside
/// the archive (before: "outside the archive", which it was not); an absolute one is outside.
#[test]
fn a_source_with_a_parent_step_is_named_as_such() {
    let tmp = tempfile::tempdir().unwrap();
    let e = read(tmp.path(), r#"<ssd:Elements><ssd:Component name="p" source="resources/../resources/Probe.fmu"/></ssd:Elements>"#).map(|_| ()).unwrap_err();
    assert!(e.ends_with("component 'p' has the source 'resources/../resources/Probe.fmu' with a '..': a source names an entry of the archive from its root, without '..'"), "{e}");
    let e = read(tmp.path(), r#"<ssd:Elements><ssd:Component name="p" source="/resources/Probe.fmu"/></ssd:Elements>"#).map(|_| ()).unwrap_err();
    assert!(e.ends_with("component 'p' has the absolute source '/resources/Probe.fmu', outside the archive"), "{e}");
}
