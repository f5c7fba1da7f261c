//! Checks that a [`Model`] and its model description agree. Every FMU crate runs
//! [`check_model`] in its unit tests, so that the XML (the contract) and the Rust code can
//! never drift apart unnoticed:
//! - every declared variable is handled by the model's getters, with its declared type;
//! - every parameter and input accepts its start value;
//! - the log categories the glue writes to are declared;
//! - the direct dependencies of outputs on inputs declared in `ModelStructure/Outputs` are
//!   complete: an input that changes an output without a step must be listed for it.

use crate::{Causality, Log, Model, StartValue, VarType, category};
use std::path::Path;

/// A log that drops every message: for checks and tests that call a model directly.
pub struct NullLog;
impl Log for NullLog {
    fn event(&mut self, _: &str) {}
    fn warning(&mut self, _: &str) {}
}

fn apply_starts<M: Model>(model: &mut M, problems: &mut Vec<String>) {
    for v in M::INFO.variables {
        let accepted = match v.start {
            StartValue::None => continue,
            StartValue::Real(x) => model.set_real(v.vr, x),
            StartValue::Integer(i) => model.set_integer(v.vr, i),
            StartValue::Boolean(b) => model.set_boolean(v.vr, b),
            StartValue::String(s) => model.set_string(v.vr, s),
        };
        if !accepted && matches!(v.causality, Causality::Parameter | Causality::Input) {
            problems.push(format!("'{}': the model does not accept its start value", v.name));
        }
    }
}

fn real_outputs<M: Model>(model: &M) -> Vec<(u32, &'static str, f64)> {
    M::INFO
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output && v.ty == VarType::Real)
        .map(|v| (v.vr, v.name, model.get_real(v.vr).unwrap_or(f64::NAN)))
        .collect()
}

/// Returns the problems found (empty: model and description agree).
pub fn check_model<M: Model>(resources: Option<&Path>) -> Vec<String> {
    let mut problems = Vec::new();
    for c in category::REQUIRED {
        if !M::INFO.log_categories.contains(&c) {
            problems.push(format!("log category '{c}' is not declared in the model description"));
        }
    }
    let mut model = match M::new(resources) {
        Ok(m) => m,
        Err(e) => return vec![format!("the model cannot be created: {e}")],
    };
    apply_starts(&mut model, &mut problems);
    if let Err(e) = model.initialize(0.0, &mut NullLog) {
        problems.push(format!("initialize with the start values fails: {e:?}"));
        return problems;
    }
    for v in M::INFO.variables {
        let handled = match v.ty {
            VarType::Real => model.get_real(v.vr).is_some(),
            VarType::Integer | VarType::Enumeration => model.get_integer(v.vr).is_some(),
            VarType::Boolean => model.get_boolean(v.vr).is_some(),
            VarType::String => model.get_string(v.vr).is_some(),
        };
        if !handled {
            problems.push(format!("'{}' (vr {}, {}) is not handled by the model's getter", v.name, v.vr, v.ty.name()));
        }
        if v.ty == VarType::Real
            && let Some(x) = model.get_real(v.vr)
                && !x.is_finite() {
                    problems.push(format!("'{}' is {x} after initialization with the start values", v.name));
                }
    }
    // Direct feedthrough: perturb each Real input and see which outputs move without a step.
    if let Err(e) = model.update_outputs() {
        problems.push(format!("update_outputs fails: {e:?}"));
        return problems;
    }
    let before = real_outputs(&model);
    for input in M::INFO.variables.iter().filter(|v| v.causality == Causality::Input && v.ty == VarType::Real) {
        let StartValue::Real(s) = input.start else { continue };
        let delta = 1e-3 * s.abs().max(1.0);
        let x = if input.max.is_some_and(|hi| s + delta > hi) { s - delta } else { s + delta };
        let mut perturbed = model.clone();
        perturbed.set_real(input.vr, x);
        if let Err(e) = perturbed.update_outputs() {
            problems.push(format!("update_outputs fails after perturbing '{}': {e:?}", input.name));
            continue;
        }
        for ((vr, name, y0), (_, _, y1)) in before.iter().zip(real_outputs(&perturbed)) {
            if y0 != &y1 {
                let declared = M::INFO.variable(*vr).and_then(|v| v.depends_on);
                if declared.is_some_and(|deps| !deps.contains(&input.vr)) {
                    problems.push(format!(
                        "output '{name}' changes with input '{}' without a step, but ModelStructure does not list that dependency",
                        input.name
                    ));
                }
            }
        }
    }
    problems
}

/// A new model with the model description's start values applied, as an instance starts:
/// lets an FMU crate check that its physics defaults are the XML's start values (one source).
pub fn with_start_values<M: Model>(resources: Option<&Path>) -> Result<M, String> {
    let mut model = M::new(resources)?;
    let mut problems = Vec::new();
    apply_starts(&mut model, &mut problems);
    if problems.is_empty() { Ok(model) } else { Err(problems.join("; ")) }
}

/// Checks that steps longer than `max_step` \[s\], up to `f64::MAX`, are refused at once with
/// `fmi2Discard` (the model's work per call is bounded, [`crate::bounded_step`]) and that a 1 ms
/// step still goes.
pub fn check_huge_steps_discarded<M: Model>(resources: Option<&Path>, max_step: f64) -> Result<(), String> {
    let mut m = with_start_values::<M>(resources)?;
    m.initialize(0.0, &mut NullLog).map_err(|e| format!("{e:?}"))?;
    let start = std::time::Instant::now();
    for h in [max_step * 1e2, max_step * 1e4, max_step * 1e7, f64::MAX] {
        match m.do_step(0.0, h, &mut NullLog) {
            Err(crate::ModelError::Discard(msg)) if msg.contains("one call takes") => {}
            other => return Err(format!("h = {h} s was not discarded: {other:?}")),
        }
    }
    if start.elapsed().as_secs_f64() > 1.0 {
        return Err(format!("refusing the huge steps took {:?}", start.elapsed()));
    }
    m.do_step(0.0, 1e-3, &mut NullLog).map_err(|e| format!("a 1 ms step after them: {e:?}"))
}
