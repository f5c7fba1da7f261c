#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! An FMU opened with a description its caller read before ([`Fmu::open_known`]): taken only
//! where the archive holds that text.

mod common;

use common::probe;
use cosim::{Fmu, parse_model_description};
use std::path::Path;

fn probe_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/probe/modelDescription.xml")).unwrap()
}

/// A description that is not the archive's (the FMU replaced since it was read: here one whose
/// parameter `gain` is named otherwise) is not taken: the FMU has the archive's own.
#[test]
fn a_known_description_other_than_the_archives_is_not_taken() {
    let other = probe_text().replace("name=\"gain\"", "name=\"gain_elsewhere\"");
    let md = parse_model_description(&other, "other").unwrap();
    assert!(md.variable("gain_elsewhere").is_some());
    let fmu = Fmu::open_known(&probe(), &probe(), Some((other, md))).unwrap();
    assert!(fmu.model_description().variable("gain").is_some());
    assert!(fmu.model_description().variable("gain_elsewhere").is_none());
}

/// The archive's own text: its description is the one given, checked as a parsed one is (a
/// description the importer refuses is refused all the same: here one without CoSimulation).
#[test]
fn a_known_description_is_checked_as_a_parsed_one() {
    let text = probe_text();
    let same = parse_model_description(&text, "probe").unwrap();
    let fmu = Fmu::open_known(&probe(), &probe(), Some((text.clone(), same))).unwrap();
    assert!(fmu.model_description().variable("gain").is_some());
    let start = text.find("<CoSimulation").unwrap();
    let end = start + text[start..].find("/>").unwrap() + 2;
    let without = format!("{}{}", &text[..start], &text[end..]);
    let md = parse_model_description(&without, "probe").unwrap();
    let e = Fmu::open_known(&probe(), &probe(), Some((text, md))).err().unwrap().to_string();
    assert!(e.contains("does not support Co-Simulation"), "{e}");
}
