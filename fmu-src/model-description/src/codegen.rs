//! Rust source generated from a model description, so that an FMU's value references and
//! variable table are declared once, in its XML.
//!
//! The generated file defines `pub mod vr` (one `u32` constant per variable, named after it in
//! upper case) and `pub static MODEL_INFO: hev_fmi2::ModelInfo`, the table the FMI glue uses to
//! check every get/set call (type, causality, variability, range) and to apply the start values.

use crate::{Causality, Initial, ModelDescription, Start, Variability, VarType};
use std::collections::HashSet;
use std::fmt::Write;

/// The Rust constant name of a variable: upper case, every other character an underscore.
pub fn constant_name(variable_name: &str) -> String {
    let mut s: String = variable_name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' })
        .collect();
    if s.chars().next().is_none_or(|c| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "Parameter",
        Causality::CalculatedParameter => "CalculatedParameter",
        Causality::Input => "Input",
        Causality::Output => "Output",
        Causality::Local => "Local",
        Causality::Independent => "Independent",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "Constant",
        Variability::Fixed => "Fixed",
        Variability::Tunable => "Tunable",
        Variability::Discrete => "Discrete",
        Variability::Continuous => "Continuous",
    }
}

fn initial(i: Option<Initial>) -> &'static str {
    match i {
        None => "None",
        Some(Initial::Exact) => "Some(::hev_fmi2::Initial::Exact)",
        Some(Initial::Approx) => "Some(::hev_fmi2::Initial::Approx)",
        Some(Initial::Calculated) => "Some(::hev_fmi2::Initial::Calculated)",
    }
}

fn float(x: f64) -> String {
    // `{:?}` is the shortest text that reads back to the same f64, always with a dot or exponent.
    format!("{x:?}")
}

/// Generates the Rust module for `md`. `origin` is quoted in the header comment.
/// Fails with the list of problems if [`ModelDescription::check`] finds any.
pub fn rust_source(md: &ModelDescription, origin: &str) -> Result<String, Vec<String>> {
    let problems = md.check();
    if !problems.is_empty() {
        return Err(problems);
    }
    let mut used = HashSet::new();
    let mut out = String::new();
    let mut vr_mod = String::new();
    let mut table = String::new();
    let index_to_vr = |index: usize| md.variable_at(index).map(|v| v.value_reference);
    for v in md.variables() {
        let name = constant_name(&v.name);
        if !used.insert(name.clone()) {
            return Err(vec![format!("two variables map to the Rust constant {name}")]);
        }
        let desc = v.description.clone().unwrap_or_default();
        let _ = writeln!(vr_mod, "    /// `{}`: {}", v.name, desc.replace('\n', " "));
        let _ = writeln!(vr_mod, "    pub const {name}: u32 = {};", v.value_reference);

        let ty = match v.var_type() {
            Some(VarType::Real) => "Real",
            Some(VarType::Integer) => "Integer",
            Some(VarType::Boolean) => "Boolean",
            Some(VarType::String) => "String",
            Some(VarType::Enumeration) => "Enumeration",
            None => return Err(vec![format!("variable '{}' has no type", v.name)]),
        };
        let start = match v.start() {
            None => "::hev_fmi2::StartValue::None".to_owned(),
            Some(Start::Real(x)) => format!("::hev_fmi2::StartValue::Real({})", float(x)),
            Some(Start::Integer(i)) => format!("::hev_fmi2::StartValue::Integer({i})"),
            Some(Start::Boolean(b)) => format!("::hev_fmi2::StartValue::Boolean({b})"),
            Some(Start::String(s)) => format!("::hev_fmi2::StartValue::String({s:?})"),
        };
        let unit = v.unit().map_or("None".to_owned(), |u| format!("Some({u:?})"));
        let (min, max) = v.range();
        let opt = |x: Option<f64>| x.map_or("None".to_owned(), |x| format!("Some({})", float(x)));
        // Direct dependencies of an output on inputs, from ModelStructure/Outputs.
        let index = md.variables().iter().position(|w| std::ptr::eq(w, v)).map(|i| i + 1);
        let deps = md
            .model_structure
            .outputs
            .iter()
            .flat_map(|o| o.unknowns.iter())
            .find(|u| Some(u.index) == index)
            .map(|u| u.dependency_indices());
        let deps = match deps {
            None => "None".to_owned(),
            Some(Ok(None)) => "None".to_owned(),
            Some(Ok(Some(list))) => {
                let vrs: Vec<String> =
                    list.into_iter().filter_map(index_to_vr).map(|r| r.to_string()).collect();
                format!("Some(&[{}])", vrs.join(", "))
            }
            Some(Err(e)) => return Err(vec![e]),
        };
        let _ = writeln!(
            table,
            "        ::hev_fmi2::VariableInfo {{ name: {:?}, vr: {}, ty: ::hev_fmi2::VarType::{ty}, \
             causality: ::hev_fmi2::Causality::{}, variability: ::hev_fmi2::Variability::{}, \
             initial: {}, start: {start}, min: {}, max: {}, depends_on: {deps}, \
             description: {desc:?}, unit: {unit}, declared_type: None }},",
            v.name,
            v.value_reference,
            causality(v.causality),
            variability(v.variability()),
            initial(v.initial()),
            opt(min),
            opt(max),
        );
    }
    let cats: Vec<String> = md.log_category_names().iter().map(|c| format!("{c:?}")).collect();
    let model_identifier = md.model_identifier().unwrap_or_default();
    let _ = writeln!(out, "// @generated from {origin} by hev-model-description. Do not edit: edit the XML.");
    let _ = writeln!(out, "\n/// Value references of {origin}.\n#[allow(dead_code)]\npub mod vr {{\n{vr_mod}}}\n");
    let _ = writeln!(
        out,
        "/// The variables of {origin}, as the FMI glue checks and initialises them.\n\
         pub static MODEL_INFO: ::hev_fmi2::ModelInfo = ::hev_fmi2::ModelInfo {{\n    \
         model_identifier: {model_identifier:?},\n    guid: {:?},\n    \
         description: \"\", version: \"\", author: \"\", license: \"\", events: \"\",\n    \
         default_experiment: None, units: &[],\n    \
         log_categories: &[{}],\n    variables: &[\n{table}    ],\n}};",
        md.guid,
        cats.join(", "),
    );
    Ok(out)
}

/// The whole `build.rs` of an FMU crate: reads `modelDescription/<name>.xml` at the top of the
/// workspace, checks it, and writes `$OUT_DIR/model_description.rs` for `include!`. Problems
/// stop the build with the list.
pub fn build_script(name: &str) -> Result<(), String> {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?;
    let out_dir = std::env::var("OUT_DIR").map_err(|e| e.to_string())?;
    let root = std::path::Path::new(&manifest)
        .ancestors()
        .find(|p| p.join("modelDescription").is_dir())
        .ok_or("no modelDescription/ folder above the crate")?
        .to_path_buf();
    let xml = root.join("modelDescription").join(format!("{name}.xml"));
    println!("cargo:rerun-if-changed={}", xml.display());
    let md = ModelDescription::read(&xml).map_err(|e| e.to_string())?;
    if md.model_identifier() != Some(name) {
        return Err(format!("{}: modelIdentifier must be '{name}'", xml.display()));
    }
    let origin = format!("modelDescription/{name}.xml");
    let source = rust_source(&md, &origin)
        .map_err(|p| format!("{}:\n  - {}", xml.display(), p.join("\n  - ")))?;
    std::fs::write(std::path::Path::new(&out_dir).join("model_description.rs"), source)
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_names() {
        assert_eq!(constant_name("SOC_init"), "SOC_INIT");
        assert_eq!(constant_name("der(x)"), "DER_X_");
        assert_eq!(constant_name("1st"), "_1ST");
    }
}
