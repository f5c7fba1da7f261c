#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The importer, the master and SSP against Probe, a small FMU written for these tests in C
//! (`tests/probe/`, compiled here with the system's C compiler): every variable type, String
//! connections, an early end by fmi2Discard, parameters from .ssv files, system connectors, and
//! the features refused by name.

use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
use cosim::ssp::{self, Component, Connection, System, Value};
use std::io::Read;
use std::path::Path;

mod common;
use common::{forgetful_probe, probe, ssd, ssp_with, zip_files};

fn comp(name: &str, parameters: Vec<(&str, Value)>) -> Component {
    Component { name: name.into(), source: "resources/Probe.fmu".into(), parameters: parameters.into_iter().map(|(n, v)| (n.into(), v)).collect() }
}

fn conn(a: &str, ac: &str, b: &str, bc: &str) -> Connection {
    Connection::new(a, ac, b, bc)
}

fn opts(stop: f64, step: f64, ordering: Ordering, record: &[&str]) -> Options {
    Options { start: 0.0, stop, step, ordering, output_every: 1, record: record.iter().map(|s| s.to_string()).collect(), extrapolate: false }
}

/// Runs and returns the stats and the CSV text.
fn run_csv(sys: &System, o: &Options) -> (master::RunStats, String) {
    let paths = vec![probe(); sys.components.len()];
    let loaded = Loaded::open(&paths).unwrap();
    let mut buf = Vec::new();
    let mut rec = CsvRecorder::new(&mut buf);
    let stats = master::run(sys, &loaded, o, &mut rec, &mut |_, _| {}).unwrap();
    drop(rec);
    (stats, String::from_utf8(buf).unwrap())
}

fn column(csv: &str, name: &str) -> Vec<String> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    lines.map(|l| l.split(',').nth(i).unwrap().to_owned()).collect()
}

/// Input extrapolation acts on continuous Real inputs only: a's output time_s = time (no input
/// feeds it) or y = time (x = 0, gain 1; y depends on x by the ModelStructure) drives b's
/// continuous x and its discrete x_d, and b integrates each as held over the steps, at 0.1 s to
/// 0.5 s: x_d holds the source at t_k over each step, ∫ = Σ t_k h = 0.1 (0 + 0.1 + 0.2 + 0.3 +
/// 0.4) = 0.1; with extrapolation x holds it extrapolated to the middle of the step from the
/// second step on, t_k + 0.05, ∫ = 0.1 + 4 · 0.05 · 0.1 = 0.12; without, x is held as x_d. Jacobi
/// extrapolates no output with direct feedthrough (y): ∫ 0.1 there.
#[test]
fn extrapolation_leaves_a_discrete_real_input_at_its_exchanged_value() {
    for source in ["time_s", "y"] {
        let sys = System {
            name: "x".into(),
            components: vec![comp("a", vec![]), comp("b", vec![])],
            connections: vec![conn("a", source, "b", "x"), conn("a", source, "b", "x_d")],
            ..System::default()
        };
        for ordering in [Ordering::Jacobi, Ordering::JacobiIterated] {
            let extrapolated = if ordering == Ordering::Jacobi && source == "y" { 0.1 } else { 0.12 };
            for (extrapolate, ix) in [(true, extrapolated), (false, 0.1)] {
                let o = Options { extrapolate, ..opts(0.5, 0.1, ordering, &["b.ix", "b.ix_d"]) };
                let (_, csv) = run_csv(&sys, &o);
                let last = |c: &str| column(&csv, c).last().unwrap().parse::<f64>().unwrap();
                assert!((last("b.ix_d") - 0.1).abs() < 1e-12, "{source} {ordering:?} extrapolate {extrapolate}: ∫x_d {}", last("b.ix_d"));
                assert!((last("b.ix") - ix).abs() < 1e-12, "{source} {ordering:?} extrapolate {extrapolate}: ∫x {} against {ix}", last("b.ix"));
            }
        }
    }
}

#[test]
fn an_fmu_that_discards_ends_the_run_there_with_the_results_kept() {
    for ordering in [Ordering::Jacobi, Ordering::JacobiIterated, Ordering::GaussSeidel] {
        // the ending FMU stepped first, and after another one
        for first in [true, false] {
            let ender = comp("ender", vec![("stop_at", Value::Real(0.35))]);
            let other = comp("other", vec![]);
            let components = if first { vec![ender, other] } else { vec![other, ender] };
            let sys = System { name: "early".into(), components, ..System::default() };
            let (stats, csv) = run_csv(&sys, &opts(1.0, 0.1, ordering, &["ender.time_s", "other.steps", "ender.steps"]));
            let end = stats.ended_early.clone().expect("the run ended early");
            assert_eq!(end.instance, "ender");
            assert!((end.time - 0.3).abs() < 1e-12 && stats.end_time == end.time, "{stats:?}");
            assert_eq!(end.last_successful_time.map(|t| (t * 10.0).round()), Some(3.0));
            assert!(end.to_string().contains("ender (") && end.to_string().contains("ended the simulation at t = 0.3"), "{end}");
            assert_eq!(stats.steps, 3);
            // every row up to 0.3 s, none after
            assert_eq!(column(&csv, "time").len(), 4, "{ordering:?} {first}: {csv}");
            assert_eq!(column(&csv, "ender.steps"), ["0", "1", "2", "3"]);
        }
    }
}

#[test]
fn a_lone_fmu_that_ends_inside_a_step_is_recorded_at_its_last_successful_time() {
    // stop_at 0.35 s inside the step from 0.3 s; with `partial` Probe computes up to it and says
    // so by fmi2LastSuccessfulTime, as the Reference-FMUs' Stair does at its last event
    let partial = vec![("stop_at", Value::Real(0.35)), ("partial", Value::Boolean(true))];
    for ordering in [Ordering::Jacobi, Ordering::JacobiIterated, Ordering::GaussSeidel] {
        let sys = System { name: "alone".into(), components: vec![comp("ender", partial.clone())], ..System::default() };
        let (stats, csv) = run_csv(&sys, &opts(1.0, 0.1, ordering, &["ender.time_s", "ender.y"]));
        let end = stats.ended_early.clone().expect("the run ended early");
        assert_eq!((end.time, stats.end_time, end.last_successful_time), (0.35, 0.35, Some(0.35)), "{ordering:?}");
        assert_eq!(stats.steps, 3);
        // the rows at 0, 0.1, 0.2, 0.3 s and the last one at 0.35 s, with the FMU's values there
        let time = column(&csv, "time");
        assert_eq!(time.len(), 5, "{ordering:?}: {csv}");
        assert_eq!((time[4].as_str(), column(&csv, "ender.time_s")[4].as_str(), column(&csv, "ender.y")[4].as_str()), ("0.35", "0.35", "0.35"));
        // beside another instance the system has no state at 0.35 s: it ends at 0.3 s
        let sys = System { name: "two".into(), components: vec![comp("ender", partial.clone()), comp("other", vec![])], ..System::default() };
        let (stats, csv) = run_csv(&sys, &opts(1.0, 0.1, ordering, &["ender.time_s"]));
        assert!((stats.end_time - 0.3).abs() < 1e-12 && column(&csv, "time").len() == 4, "{ordering:?}: {stats:?} {csv}");
    }
}

#[test]
fn every_type_is_set_transferred_and_recorded() {
    let sys = System {
        name: "types".into(),
        components: vec![
            comp(
                "a",
                vec![
                    ("label", Value::String("al,\"pha\"".into())),
                    ("count", Value::Integer(5)),
                    ("flag", Value::Boolean(true)),
                    ("mode", Value::Integer(3)),
                    ("gain", Value::Integer(2)),
                ],
            ),
            comp("b", vec![("label", Value::String("beta".into()))]),
        ],
        connections: vec![conn("a", "s_out", "b", "s_in"), conn("a", "i_out", "b", "i_in"), conn("a", "b_out", "b", "b_in"), conn("a", "y", "b", "x")],
        ..System::default()
    };
    for ordering in [Ordering::Jacobi, Ordering::JacobiIterated, Ordering::GaussSeidel] {
        let (stats, csv) = run_csv(&sys, &opts(0.2, 0.1, ordering, &["a.s_out", "b.s_out", "b.i_out", "b.b_out", "a.e_out", "b.y"]));
        assert!(stats.ended_early.is_none());
        assert_eq!(csv.lines().next().unwrap(), "time,a.s_out,b.s_out,b.i_out,b.b_out,a.e_out,b.y");
        let last = csv.lines().last().unwrap();
        // Strings with a comma or a quote quoted (RFC 4180): the comma and the quotes of a's
        // label survive
        assert!(last.starts_with("0.2,\"al,\"\"pha\"\":\",\"beta:al,\"\"pha\"\":\",6,1,3,"), "{ordering:?}: {last}");
        // b.y = b.gain * b.x + t with b.x = a.y = 2 * 0 + t: at 0.2 s a.y(0.2) + 0.2 where the
        // exchange settles b before the row is recorded, in Jacobi the value b.x held over the
        // step, a.y(0.1)
        let y: f64 = last.rsplit(',').next().unwrap().parse().unwrap();
        let want = if ordering == Ordering::Jacobi { 0.3 } else { 0.4 };
        assert!((y - want).abs() < 1e-12, "{ordering:?}: {y} against {want}");
    }
}

#[test]
fn results_csv_numbers_are_short_and_round_trip() {
    assert_eq!(master::csv_number(2.2e-308), "2.2e-308");
    assert_eq!(master::csv_number(1e-308), "1e-308");
    assert_eq!(master::csv_number(5e-324), "5e-324");
    assert_eq!(master::csv_number(1.5e300), "1.5e300");
    assert_eq!(master::csv_number(0.1), "0.1");
    assert_eq!(master::csv_number(-1234.5), "-1234.5");
    assert_eq!(master::csv_number(0.0), "0");
    assert_eq!(master::csv_number(f64::NAN), "NaN");
    let mut x = 1.0e-320_f64;
    while x < 1e300 {
        for v in [x, -x, x * 1.234_567_890_123_456_7, std::f64::consts::PI * x] {
            let s = master::csv_number(v);
            assert!(s.len() <= 24, "{s}");
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
        x *= 7.3;
    }
}

const SSV: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">
  <ssv:Parameters>
    <ssv:Parameter name="gain"><ssv:Real value="3.5"/></ssv:Parameter>
    <ssv:Parameter name="label"><ssv:String value="from ssv"/></ssv:Parameter>
    <ssv:Parameter name="flag"><ssv:Boolean value="true"/></ssv:Parameter>
    <ssv:Parameter name="scaled"><ssv:Real value="2"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>"#;

#[test]
fn parameters_from_ssv_files_inline_sets_mappings_and_system_connectors() {
    let tmp = tempfile::tempdir().unwrap();
    let body = r#"<ssd:Connectors>
  <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="k" kind="input"><ssc:Integer/></ssd:Connector>
  <ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>
  <ssd:Connector name="text" kind="output"><ssc:String/></ssd:Connector>
</ssd:Connectors>
<ssd:ParameterBindings>
  <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="system">
    <ssv:Parameters>
      <ssv:Parameter name="u"><ssv:Real value="2.5"/></ssv:Parameter>
      <ssv:Parameter name="q.count"><ssv:Integer value="40"/></ssv:Parameter>
    </ssv:Parameters>
  </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
</ssd:ParameterBindings>
<ssd:Elements>
  <ssd:Component name="p" type="application/x-fmu-sharedlibrary" source="resources/Probe.fmu">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/p.ssv">
        <ssd:ParameterMapping><ssm:ParameterMapping>
          <ssm:MappingEntry source="scaled" target="stop_at"><ssc:LinearTransformation factor="0.1" offset="0.05"/></ssm:MappingEntry>
        </ssm:ParameterMapping></ssd:ParameterMapping>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="q" type="application/x-fmu-sharedlibrary" source="resources/Probe.fmu">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="q">
        <ssv:Parameters>
          <ssv:Parameter name="count"><ssv:Integer value="7"/></ssv:Parameter>
          <ssv:Parameter name="label"><ssv:String value="inline &amp; q"/></ssv:Parameter>
        </ssv:Parameters>
      </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
    </ssd:ParameterBindings>
  </ssd:Component>
</ssd:Elements>
<ssd:Connections>
  <ssd:Connection startConnector="u" endElement="p" endConnector="x"/>
  <ssd:Connection startConnector="k" endElement="q" endConnector="i_in"/>
  <ssd:Connection startElement="p" startConnector="s_out" endElement="q" endConnector="s_in"/>
  <ssd:Connection startElement="p" startConnector="y" endConnector="out"/>
  <ssd:Connection startElement="q" startConnector="s_out" endConnector="text"/>
</ssd:Connections>"#;
    let path = ssp_with(tmp.path(), &ssd(body), &[("resources/p.ssv", SSV)]);
    let (sys, fmus) = ssp::read_ssp(&path, &tmp.path().join("x")).unwrap();
    let p = sys.component("p").unwrap();
    assert_eq!(
        p.parameters,
        vec![
            ("gain".to_owned(), Value::Real(3.5)),
            ("label".to_owned(), Value::String("from ssv".into())),
            ("flag".to_owned(), Value::Boolean(true)),
            ("stop_at".to_owned(), Value::Real(0.25)),
        ]
    );
    // q's own value, then the system's (which wins)
    assert_eq!(sys.component("q").unwrap().parameters.last(), Some(&("count".to_owned(), Value::Integer(40))));
    assert_eq!(sys.parameters, vec![("u".to_owned(), Value::Real(2.5))]);
    let loaded = Loaded::open(&fmus).unwrap();
    let record = master::outputs(&sys, &loaded);
    assert!(record.contains(&"out".to_owned()) && record.contains(&"text".to_owned()) && record.contains(&"q.s_out".to_owned()));
    let o = Options { stop: 0.5, ..opts(0.5, 0.1, Ordering::GaussSeidel, &["out", "text", "p.x", "q.i_out", "p.b_out"]) };
    let mut buf = Vec::new();
    let mut rec = CsvRecorder::new(&mut buf);
    let stats = master::run(&sys, &loaded, &o, &mut rec, &mut |_, _| {}).unwrap();
    drop(rec);
    let csv = String::from_utf8(buf).unwrap();
    // p ends the simulation by its stop_at from the mapping: 2 * 0.1 + 0.05 = 0.25 s
    assert!((stats.end_time - 0.2).abs() < 1e-12, "{stats:?}");
    let last = csv.lines().last().unwrap();
    // out = 3.5 * 2.5 + 0.2; q.i_out = 40 + k (k unbound: the input's start value 0); b_out = flag
    // (a String quoted only where RFC 4180 needs it: this one has no comma, quote or line break)
    assert_eq!(last, "0.2,8.95,inline & q:from ssv:,2.5,40,1", "{csv}");
}

/// A parameter mapping by `source` (an .ssm file; the ssd:ParameterMapping element itself
/// empty) maps its parameter, and the components after it are read as usual.
#[test]
fn a_parameter_mapping_from_an_ssm_file_maps_and_the_rest_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    let ssm = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0">
  <ssm:MappingEntry source="scaled" target="stop_at"><ssc:LinearTransformation factor="0.1" offset="0.05"/></ssm:MappingEntry>
</ssm:ParameterMapping>"#;
    let body = r#"<ssd:Elements>
  <ssd:Component name="p" type="application/x-fmu-sharedlibrary" source="resources/Probe.fmu">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/p.ssv"><ssd:ParameterMapping source="resources/m.ssm"/></ssd:ParameterBinding>
    </ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="q" type="application/x-fmu-sharedlibrary" source="resources/Probe.fmu"/>
</ssd:Elements>"#;
    let path = ssp_with(tmp.path(), &ssd(body), &[("resources/p.ssv", SSV), ("resources/m.ssm", ssm)]);
    let (sys, _) = ssp::read_ssp(&path, &tmp.path().join("x")).unwrap();
    // scaled = 2 in the .ssv: stop_at = 0.1 * 2 + 0.05
    assert_eq!(sys.component("p").unwrap().parameters.last(), Some(&("stop_at".to_owned(), Value::Real(0.25))));
    assert!(sys.component("q").is_some(), "the component after the mapping");
}

#[test]
fn unsupported_ssp_features_are_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let component = |binding: &str| {
        format!(r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"><ssd:ParameterBindings>{binding}</ssd:ParameterBindings></ssd:Component></ssd:Elements>"#)
    };
    let enum_ssv = SSV.replace(r#"<ssv:Real value="3.5"/>"#, r#"<ssv:Enumeration value="high"/>"#);
    // (the system's body, extra files in the archive, the expected message)
    type Case<'a> = (String, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (component(r#"<ssd:ParameterBinding source="resources/missing.ssv"/>"#), vec![], "resources/missing.ssv': not in the archive"),
        (component(r#"<ssd:ParameterBinding prefix="p." source="resources/p.ssv"/>"#), vec![("resources/p.ssv", SSV)], "with a prefix is not supported"),
        (component(r#"<ssd:ParameterBinding sourceBase="component" source="resources/p.ssv"/>"#), vec![], "sourceBase=\"component\" is not supported"),
        (component(r#"<ssd:ParameterBinding source="resources/p.ssv"/>"#), vec![("resources/p.ssv", enum_ssv.as_str())], "ssv:Enumeration values are not supported"),
        (
            component(r#"<ssd:ParameterBinding source="resources/p.ssv"><ssd:ParameterMapping><ssm:ParameterMapping><ssm:MappingEntry source="a" target="b"><ssc:BooleanMappingTransformation/></ssm:MappingEntry></ssm:ParameterMapping></ssd:ParameterMapping></ssd:ParameterBinding>"#),
            vec![("resources/p.ssv", SSV)],
            "BooleanMappingTransformation are not supported",
        ),
        (
            r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/><ssd:Component name="q" source="resources/Probe.fmu"/></ssd:Elements><ssd:Connections><ssd:Connection startElement="p" startConnector="y" endElement="q" endConnector="x"><ssc:EnumerationMappingTransformation><ssc:MapEntry source="a" target="b"/></ssc:EnumerationMappingTransformation></ssd:Connection></ssd:Connections>"#.into(),
            vec![],
            "the connection p.y -> q.x has an ssc:EnumerationMappingTransformation, which is not supported (Linear, Boolean and Integer mappings are)",
        ),
        (
            r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/></ssd:Elements><ssd:Connections><ssd:Connection startConnector="nope" endElement="p" endConnector="x"/></ssd:Connections>"#.into(),
            vec![],
            "the system connector 'nope', which the system does not declare",
        ),
        (
            r#"<ssd:Elements><ssd:Component name="p" type="application/x-ssp-package" source="resources/x.ssp"/></ssd:Elements>"#.into(),
            vec![],
            "only FMUs (application/x-fmu-sharedlibrary) are supported",
        ),
        (
            r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/></ssd:Elements><ssd:SignalDictionaries><ssd:SignalDictionary name="d"/></ssd:SignalDictionaries>"#.into(),
            vec![],
            "signal dictionaries are not supported",
        ),
        (
            r#"<ssd:Elements><ssd:SignalDictionaryReference name="r" dictionary="d"/><ssd:Component name="p" source="resources/Probe.fmu"/></ssd:Elements>"#.into(),
            vec![],
            "signal dictionaries are not supported",
        ),
    ];
    for (body, extra, expected) in cases {
        let path = ssp_with(tmp.path(), &ssd(&body), &extra);
        let e = ssp::read_ssp(&path, &tmp.path().join("x")).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(expected) && e.contains("probe.ssp"), "expected '{expected}' in: {e}");
    }
}

/// FMI 1.0 and a pre-release of 3.0 are refused by their version; an FMI 3.0 description is
/// read as such (Probe's FMI 2.0 variables named as what FMI 3.0 has not).
#[test]
fn fmi_1_and_pre_release_3_fmus_are_refused_by_version_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let mut src = zip::ZipArchive::new(std::fs::File::open(probe()).unwrap()).unwrap();
    let mut md = String::new();
    src.by_name("modelDescription.xml").unwrap().read_to_string(&mut md).unwrap();
    for (version, shown) in [("1.0", "1.0"), ("1.0.1", "1.0"), ("3.0-beta.2", "3.0-beta.2"), ("3.0", "")] {
        // an FMI 3.0 description has no guid: instantiationToken instead
        let text = md.replace(r#"fmiVersion="2.0""#, &format!(r#"fmiVersion="{version}""#)).replace(" guid=", " instantiationToken=");
        let fmu = tmp.path().join(format!("v{version}.fmu"));
        zip_files(&fmu, &[("modelDescription.xml", text.into_bytes())]);
        let name = Path::new("system.ssp/resources/Probe.fmu");
        let e = cosim::Fmu::open_as(&fmu, name).err().expect("refused").to_string();
        if version == "3.0" {
            assert!(e.starts_with("system.ssp/resources/Probe.fmu: modelDescription.xml: ") && e.contains("variable 'x' (line 19): 'ScalarVariable' is no FMI 3.0 variable type"), "{e}");
        } else {
            assert!(e.starts_with("system.ssp/resources/Probe.fmu: FMI ") && e.contains(&format!("FMI {shown} is not supported (fmiVersion={version})")), "{e}");
        }
        assert!(!e.contains("guid") && !e.contains(tmp.path().to_str().unwrap()), "{e}");
    }
}

#[test]
fn an_enumeration_is_set_by_the_name_of_its_item() {
    let sys = System { name: "enum".into(), components: vec![comp("p", vec![("mode", Value::String("high".into()))])], ..System::default() };
    let (_, csv) = run_csv(&sys, &opts(0.1, 0.1, Ordering::Jacobi, &["p.e_out"]));
    assert_eq!(column(&csv, "p.e_out"), ["3", "3"]);
    let sys = System { name: "enum".into(), components: vec![comp("p", vec![("mode", Value::String("max".into()))])], ..System::default() };
    let loaded = Loaded::open(&[probe()]).unwrap();
    let e = master::run(&sys, &loaded, &opts(0.1, 0.1, Ordering::Jacobi, &[]), &mut CsvRecorder::new(Vec::new()), &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("'p.mode'") && e.contains("'max' is none of its items (low, mid, high)"), "{e}");
}

/// A component fed by itself (y = gain x + time into its own x, gain 0.5: the fixed point
/// x = y = 2 t) takes its inputs link by link in Gauss-Seidel, and the exchange settles it at
/// every recorded point, as in iterated Jacobi. Jacobi, one pass per step as its peers run it,
/// solves no loop: x holds over the step from t_(k-1) the y recorded there, so the recorded
/// y_k = 0.5 y_(k-1) + t_k (y_0 = 0, settled in the initialization), and b.x_k = y_(k-1).
#[test]
fn a_component_fed_by_itself_settles_at_its_fixed_point_or_lags_a_step_in_jacobi() {
    let sys = System { name: "self".into(), components: vec![comp("a", vec![("gain", Value::Real(0.5))]), comp("b", vec![])], connections: vec![conn("a", "y", "a", "x"), conn("a", "y", "b", "x")], ..System::default() };
    for ordering in [Ordering::JacobiIterated, Ordering::GaussSeidel] {
        let (_, csv) = run_csv(&sys, &opts(0.5, 0.1, ordering, &["a.y", "b.x"]));
        for (name, col) in [("a.y", column(&csv, "a.y")), ("b.x", column(&csv, "b.x"))] {
            for (k, v) in col.iter().enumerate() {
                let (v, want): (f64, f64) = (v.parse().unwrap(), 2.0 * 0.1 * k as f64);
                assert!((v - want).abs() < 1e-9, "{ordering:?} {name} row {k}: {v} against {want}");
            }
        }
    }
    let (_, csv) = run_csv(&sys, &opts(0.5, 0.1, Ordering::Jacobi, &["a.y", "b.x"]));
    let (y, bx) = (column(&csv, "a.y"), column(&csv, "b.x"));
    assert_eq!(y.len(), 6);
    let mut prev = 0.0;
    for (k, (y, bx)) in y.iter().zip(&bx).enumerate() {
        let (y, bx): (f64, f64) = (y.parse().unwrap(), bx.parse().unwrap());
        let want = if k == 0 { 0.0 } else { 0.5 * prev + 0.1 * k as f64 };
        assert!((y - want).abs() < 1e-12 && (bx - prev).abs() < 1e-12, "Jacobi row {k}: y {y} against {want}, b.x {bx} against {prev}");
        prev = want;
    }
}

/// The call order of fmpy and libcosim: instantiate, fmi2SetupExperiment, then the parameters and
/// the inputs' values, then initialization. Probe compiled to forget in fmi2SetupExperiment
/// every value set before it (as 20-sim's FMUs do) first shows that it forgets (gain 3 and
/// x 2.5 set before: y = 1 * 0 + 0 after the initialization); run by the master, every value it
/// is given is kept: each type's parameter, and x from the system's input connector (y = 3 * 2.5
/// + t, i_out = count, e_out = mode, b_out = flag, s_out = label + ":").
#[test]
fn no_value_is_lost_by_an_fmu_that_resets_in_setup_experiment() {
    let fmu = cosim::Fmu::open(&forgetful_probe()).unwrap();
    let mut s = cosim::Slave::new(&fmu, "early", false).unwrap();
    let (x, gain, y) = (s.vr("x").unwrap(), s.vr("gain").unwrap(), s.vr("y").unwrap());
    s.set_real(&[gain, x], &[3.0, 2.5]).unwrap();
    s.setup_experiment(0.0, Some(1.0)).unwrap();
    s.enter_initialization_mode().unwrap();
    s.exit_initialization_mode().unwrap();
    let mut v = [f64::NAN];
    s.get_real(&[y], &mut v).unwrap();
    assert_eq!(v[0], 0.0, "the test FMU does not forget what was set before fmi2SetupExperiment");
    drop(s);

    let parameters = vec![
        ("gain", Value::Real(3.0)),
        ("count", Value::Integer(5)),
        ("mode", Value::String("high".into())),
        ("flag", Value::Boolean(true)),
        ("label", Value::String("kept".into())),
    ];
    let sys = System {
        name: "forgetful".into(),
        components: vec![comp("p", parameters)],
        connections: vec![Connection::new("", "u", "p", "x")],
        connectors: vec![ssp::SystemConnector { name: "u".into(), kind: "input".into(), type_name: "Real".into() }],
        parameters: vec![("u".into(), Value::Real(2.5))],
        ..System::default()
    };
    let loaded = Loaded::open(&[forgetful_probe()]).unwrap();
    for ordering in [Ordering::Jacobi, Ordering::JacobiIterated, Ordering::GaussSeidel] {
        let mut buf = Vec::new();
        let mut rec = CsvRecorder::new(&mut buf);
        let o = opts(0.2, 0.1, ordering, &["p.y", "p.i_out", "p.e_out", "p.b_out", "p.s_out"]);
        master::run(&sys, &loaded, &o, &mut rec, &mut |_, _| {}).unwrap();
        drop(rec);
        let csv = String::from_utf8(buf).unwrap();
        let y: Vec<f64> = column(&csv, "p.y").iter().map(|v| v.parse().unwrap()).collect();
        assert_eq!(y.len(), 3, "{csv}");
        for (k, y) in y.iter().enumerate() {
            assert!((y - (7.5 + 0.1 * k as f64)).abs() < 1e-12, "{ordering:?} row {k}: y {y}");
        }
        assert_eq!(column(&csv, "p.i_out"), ["5"; 3], "{ordering:?}");
        assert_eq!(column(&csv, "p.e_out"), ["3"; 3], "{ordering:?}");
        assert_eq!(column(&csv, "p.b_out"), ["1"; 3], "{ordering:?}");
        assert_eq!(column(&csv, "p.s_out"), ["kept:"; 3], "{ordering:?}");
    }
}
