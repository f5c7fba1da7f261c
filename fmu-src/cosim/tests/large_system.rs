#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! A system of 40 000 components and 80 000 connections (59 s and more than 120 s before the
//! first check when the checks compared every pair): every check of the whole system is linear.

use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
use cosim::ssp::{self, Component, Connection};

mod common;
use common::{probe, ssd};

/// A system of `n` Probe components in a chain, two connections from each to the next, and
/// `last` appended to the connections.
fn chain_ssd(n: usize, last: &str) -> String {
    use std::fmt::Write as _;
    let mut body = String::from("<ssd:Elements>\n");
    for i in 0..n {
        let _ = writeln!(body, r#"<ssd:Component name="p{i}" source="resources/Probe.fmu"/>"#);
    }
    body.push_str("</ssd:Elements>\n<ssd:Connections>\n");
    for i in 0..n {
        let j = (i + 1) % n;
        let _ = writeln!(body, r#"<ssd:Connection startElement="p{i}" startConnector="y" endElement="p{j}" endConnector="x"/>"#);
        let _ = writeln!(body, r#"<ssd:Connection startElement="p{i}" startConnector="i_out" endElement="p{j}" endConnector="i_in"/>"#);
    }
    body.push_str(last);
    body.push_str("</ssd:Connections>");
    ssd(&body)
}

/// Each error is at the end, so every check before it has run over the whole system: the SSD's
/// (an unknown component in the last connection), the master's wiring (a recorded variable that
/// does not exist, resolved after every connection), before any instance is made.
#[test]
fn a_large_system_reaches_its_checks() {
    let n = 40_000;
    let unknown = chain_ssd(n, r#"<ssd:Connection startElement="p7" startConnector="y" endElement="nobody" endConnector="x"/>"#);
    let t = std::time::Instant::now();
    let e = ssp::System::from_ssd(&unknown, "big.ssd").unwrap_err().to_string();
    eprintln!("{n} components, {} connections: from_ssd {:.3} s", 2 * n + 1, t.elapsed().as_secs_f64());
    assert_eq!(e, "big.ssd: a connection names the unknown component 'nobody'");
    // the same system, made here (parsing it again would only take time)
    let mut sys = ssp::System::from_ssd(&chain_ssd(2, ""), "two.ssd").unwrap();
    let (component, connections) = (sys.components[0].clone(), sys.connections.clone());
    sys.components = (0..n).map(|i| Component { name: format!("p{i}"), ..component.clone() }).collect();
    sys.connections = (0..2 * n)
        .map(|k| {
            let (i, c) = (k / 2, &connections[k % 2]);
            Connection { start_element: format!("p{i}"), end_element: format!("p{}", (i + 1) % n), ..c.clone() }
        })
        .collect();
    let t = std::time::Instant::now();
    let loaded = Loaded::open(&vec![probe(); n]).unwrap();
    let record = vec!["p0.y".to_owned(), format!("p{}.nope", n - 1)];
    let opts = Options { start: 0.0, stop: 1.0, step: 0.5, ordering: Ordering::GaussSeidel, output_every: 1, record, extrapolate: false };
    let e = master::run(&sys, &loaded, &opts, &mut CsvRecorder::new(std::io::sink()), &mut |_, _| {}).unwrap_err().to_string();
    eprintln!("open and wire: {:.3} s", t.elapsed().as_secs_f64());
    assert!(e.contains(&format!("component 'p{}' (", n - 1)) && e.ends_with("Probe.fmu) has no variable 'nope'"), "{e}");
}

/// A ring of Integer feedthroughs (i_out = count + i_in) never settles: the error names the
/// first few connections still moving and counts the rest (a ring of 40 000 components gave a
/// message of 2 MB).
#[test]
fn an_algebraic_loop_names_a_bounded_number_of_connections() {
    let sys = ssp::System::from_ssd(&chain_ssd(20, ""), "ring.ssd").unwrap();
    let loaded = Loaded::open(&vec![probe(); 20]).unwrap();
    let opts = Options { start: 0.0, stop: 1.0, step: 0.5, ordering: Ordering::Jacobi, output_every: 1, record: vec![], extrapolate: false };
    let e = master::run(&sys, &loaded, &opts, &mut CsvRecorder::new(std::io::sink()), &mut |_, _| {}).unwrap_err().to_string();
    assert!(e.contains("do not settle after 500 passes") && e.contains("p0.i_out -> p1.i_in (") && e.ends_with("; and 12 more"), "{e}");
    assert_eq!(e.matches(".i_in (").count(), 8, "{e}");
}
