//! Everything a run is given, checked before any work (bad input gets a clear error before any time is spent): the numbers (finite,
//! positive, a whole number of steps, a bounded count of them), the `--set` overrides against
//! the vehicle's components and their FMUs' model descriptions, the strategy against the
//! vehicle, and one source for the cycle. Each error says what is wrong and where.

use crate::vehicle::{Topology, VehicleConfig};
use cosim::OsFailure;
use cosim::ssp::Value;
use fmi_model_description::{Causality, ModelDescription, VarType};
use std::collections::HashMap;
use std::io::Read as _;
use std::path::Path;

/// The most communication steps a run takes unless told otherwise (`--max-steps`): NEDC at
/// 1 ms is 1.18 million; 50 million is about an hour of the parallel car at 1 ms steps.
pub const MAX_STEPS: u64 = 50_000_000;

/// `x` (given as `what`, e.g. "--step") is a finite number above zero.
pub fn positive(what: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 { Ok(x) } else { Err(format!("{what} {x}: expected a finite number above 0")) }
}

pub use cosim::number;

/// The number of `step`s in `span` \[s\]: a whole number (to 1e-9 of a step) of at most
/// `max_steps`. `what` names the span in errors ("the cycle's 10 s").
pub fn whole_steps(what: &str, span: f64, step: f64, step_flag: &str, max_steps: u64) -> Result<u64, String> {
    let n = span / step;
    let whole = n.round();
    if (n - whole).abs() > 1e-9 * n.max(1.0) || whole < 1.0 {
        let below = (n.floor() * step * 1e9).round() / 1e9;
        // (a span shorter than one step has no whole number of steps below it: --stop 0 is no run)
        let or_stop = if below > 0.0 { format!(", or --stop {below}") } else { format!(" (it is shorter than one step: a --stop of {} s or more)", number(step)) };
        return Err(format!("{what} is not a whole number of {step_flag} {} s steps ({n:.4} steps): choose a step that divides it{or_stop}", number(step)));
    }
    if whole > max_steps as f64 {
        let count = if whole < 1e18 { format!("{whole:.0}") } else { format!("{whole:.3e}") };
        return Err(format!("{what} at {step_flag} {} s is {count} steps, more than the limit of {max_steps} (--max-steps N raises it)", number(step)));
    }
    Ok(whole as u64)
}

/// Every `output_every` steps a row: the output interval is a whole number of steps (of the
/// flag `step_flag`: `--step`, or the reference's `--dt`).
pub fn output_every(interval: f64, step: f64, step_flag: &str) -> Result<u64, String> {
    positive("--output-interval", interval)?;
    let n = interval / step;
    let whole = n.round();
    if whole < 1.0 || (n - whole).abs() > 1e-9 * n.max(1.0) {
        return Err(format!("--output-interval {interval} s is not a whole number of {step_flag} {step} s steps ({n:.4})"));
    }
    Ok(whole as u64)
}

/// The rows a run of `steps` steps records with a row every `every` steps: the first, one
/// every `every` steps, and the last where `steps` is not a multiple of `every`.
pub fn recorded_rows(steps: u64, every: u64) -> u64 {
    let every = every.max(1);
    steps / every + 1 + u64::from(!steps.is_multiple_of(every))
}

/// What a run keeps in memory for each recorded row of `columns` values, beside the rows
/// themselves (8 bytes a value and the time): the columns the summary and the plots take
/// from them. Measured: the parallel car's whole NEDC recording every step (1.18 million rows
/// of 42 values, 0.41 GB of rows) peaked at 0.44 GB without plots and 0.55 GB with them
/// (`maxrss`); 1.5 times the rows covers both.
pub const MEMORY_PER_ROW_FACTOR: f64 = 1.5;

/// The memory \[bytes\] a run keeps for `rows` rows of `columns` values ([`MEMORY_PER_ROW_FACTOR`]).
pub fn rows_memory(rows: u64, columns: usize) -> f64 {
    rows as f64 * (columns as f64 + 1.0) * 8.0 * MEMORY_PER_ROW_FACTOR
}

/// The memory the machine has available for new work \[bytes\]: Linux's `MemAvailable`
/// (`/proc/meminfo`); None where the machine does not say.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb: u64 = text.lines().find_map(|l| l.strip_prefix("MemAvailable:"))?.split_whitespace().next()?.parse().ok()?;
    kb.checked_mul(1024)
}

/// A run's recorded rows ([`recorded_rows`] of `columns` values), which it keeps in memory for
/// its summary and plots, fit in the memory the machine has available (`available`, from
/// [`available_memory`]; None: not known, not checked): else the error that says how much they
/// need, refused before the run rather than ended by the kernel's out-of-memory killer part way
/// (`interval` and `span`: the output interval and the simulated time \[s\], for the message).
pub fn recorded_rows_fit(rows: u64, columns: usize, interval: f64, span: f64, available: Option<u64>) -> Result<(), String> {
    let need = rows_memory(rows, columns);
    match available {
        Some(have) if need > have as f64 => Err(format!(
            "a row every {} s over {} s is {rows} rows of {columns} values, kept in memory for the summary and the plots: \
             about {:.1} GB, more than the {:.1} GB this machine has available (MemAvailable): \
             record less often (--output-interval) or stop sooner (--stop)",
            number(interval),
            number(span),
            need / 1e9,
            have as f64 / 1e9
        )),
        _ => Ok(()),
    }
}

/// The closest of `known` to `name` (case-insensitive edit distance), for "did you mean".
pub fn did_you_mean<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = name.to_lowercase();
    known
        .into_iter()
        .map(|k| (distance(&lower, &k.to_lowercase()), k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The strategy fits the vehicle: the parallel car's strategies, `series`, `conventional`.
pub fn strategy_fits(t: Topology, strategy: &str) -> Result<(), String> {
    if fits(t, hev_physics::controller::Strategy::from_name(strategy)?) {
        return Ok(());
    }
    Err(format!("--strategy {strategy} does not fit the {} vehicle (it takes {})", t.name(), strategies_listed(t)))
}

/// The strategies that fit a vehicle, in the Controller's order ([`Strategy::NAMES`]).
///
/// [`Strategy::NAMES`]: hev_physics::controller::Strategy::NAMES
pub fn strategies_of(t: Topology) -> Vec<&'static str> {
    use hev_physics::controller::Strategy;
    Strategy::NAMES.into_iter().filter(|name| Strategy::from_name(name).is_ok_and(|s| fits(t, s))).collect()
}

fn fits(t: Topology, s: hev_physics::controller::Strategy) -> bool {
    use hev_physics::controller::Strategy;
    match t {
        Topology::Parallel => s.is_parallel(),
        Topology::Series => s == Strategy::Series,
        Topology::Conventional => s == Strategy::Conventional,
    }
}

/// [`strategies_of`] as text: `a, b or c`.
pub fn strategies_listed(t: Topology) -> String {
    match strategies_of(t).split_last() {
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// The model description inside an `.fmu` (read from the archive, bounded, nothing unpacked).
pub fn model_description_of(fmu: &Path) -> Result<ModelDescription, OsFailure> {
    description_of(fmu).map(|(_, md)| md)
}

/// [`model_description_of`] and the text it was parsed from.
pub fn description_of(fmu: &Path) -> Result<(String, ModelDescription), OsFailure> {
    let xml = description_text(fmu)?;
    let md = cosim::parse_model_description(&xml, &format!("{}/modelDescription.xml", fmu.display())).map_err(|e| e.to_string())?;
    Ok((xml, md))
}

/// The `fmiVersion` of the model description inside an `.fmu`, read without parsing the rest
/// (a description without one: the error [`model_description_of`] gives for it).
pub fn fmi_version_of(fmu: &Path) -> Result<String, OsFailure> {
    match cosim::fmi_version(&description_text(fmu)?) {
        Some(v) => Ok(v),
        None => model_description_of(fmu).map(|md| md.fmi_version),
    }
}

/// The text of the model description inside an `.fmu` (bounded, nothing unpacked); an error
/// of the OS (too few descriptors, no memory) with its number, taken where the call failed.
fn description_text(fmu: &Path) -> Result<String, OsFailure> {
    let shown = fmu.display();
    let (file, _) = hev_physics::csvfile::open_regular(fmu).map_err(|e| {
        let message = match std::fs::symlink_metadata(fmu) {
            Ok(_) => format!("{shown}: {e}"),
            Err(_) => format!("{shown}: {e} (run `cargo run --release -p build-fmu` first)"),
        };
        OsFailure { message, errno: e.errno }
    })?;
    let zip_failure = |message: String, e: &zip::result::ZipError| OsFailure { message, errno: if let zip::result::ZipError::Io(io) = e { io.raw_os_error() } else { None } };
    let mut zip = zip::ZipArchive::new(file).map_err(|e| zip_failure(format!("{shown}: not a valid FMU (zip) archive: {e}"), &e))?;
    let mut xml = Vec::new();
    zip.by_name("modelDescription.xml")
        .map_err(|e| zip_failure(format!("{shown}: no modelDescription.xml: {e}"), &e))?
        .take(cosim::MAX_MODEL_DESCRIPTION_BYTES)
        .read_to_end(&mut xml)
        .map_err(|e| OsFailure::io(format!("{shown}/modelDescription.xml: {e}"), &e))?;
    String::from_utf8(xml).map_err(|e| format!("{shown}/modelDescription.xml: {e}").into())
}

/// The user's `--set` overrides, each parameter set once: given twice (`--set battery.SOC_init=0.5
/// --set battery.SOC_init=0.6`), which one is meant cannot be known (the last won, silently).
pub fn given_once(overrides: Vec<(String, String, Value)>) -> Result<Vec<(String, String, Value)>, String> {
    for (i, (c, n, v)) in overrides.iter().enumerate() {
        if let Some((_, _, first)) = overrides[..i].iter().find(|(c0, n0, _)| c0 == c && n0 == n) {
            return Err(format!("--set {c}.{n} is given twice ({} and {}): give it once", shown(first), shown(v)));
        }
    }
    Ok(overrides)
}

/// The `--set` overrides of `cfg`: each names a component of the vehicle exactly and a
/// parameter of its FMU (`mds`: by the component's source), with a value of the parameter's
/// type; the overrides that would contradict the command line (the cycle, the strategy, the
/// Driveline's topology) are refused with the option to use instead.
pub fn overrides(cfg: &VehicleConfig, mds: &HashMap<String, ModelDescription>) -> Result<(), String> {
    let system = cfg.system();
    let names: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
    for (component, name, value) in &cfg.overrides {
        let set = format!("--set {component}.{name}");
        let Some(c) = system.component(component) else {
            let hint = did_you_mean(component, names.iter().copied()).map(|n| format!(" (did you mean '{n}'?)")).unwrap_or_default();
            return Err(format!("{set}: the {} vehicle has no component '{component}'{hint}; its components are {}", cfg.topology.name(), names.join(", ")));
        };
        match (component.as_str(), name.as_str()) {
            ("controller", "cycle") => return Err(format!("{set}: the cycle is --cycle's (the Controller's and the summary's one source)")),
            ("controller", "strategy") => return Err(format!("{set}: the strategy is --strategy's")),
            ("driveline", "topology") => return Err(format!("{set}: the Driveline's topology is --vehicle's")),
            _ => {}
        }
        let md = mds.get(&c.source).ok_or_else(|| format!("{set}: no model description for {}", c.source))?;
        let params: Vec<&str> = md.variables().iter().filter(|v| v.causality == Causality::Parameter).map(|v| v.name.as_str()).collect();
        let Some(v) = md.variable(name).filter(|v| v.causality == Causality::Parameter) else {
            let hint = did_you_mean(name, params.iter().copied()).map(|n| format!(" (did you mean '{n}'?)")).unwrap_or_default();
            return Err(format!("{set}: '{component}' ({}) has no parameter '{name}'{hint}", c.source));
        };
        let ty = v.var_type();
        let fits = matches!(
            (ty, value),
            (Some(VarType::Real), Value::Real(_) | Value::Integer(_))
                | (Some(VarType::Integer | VarType::Enumeration), Value::Integer(_))
                | (Some(VarType::Boolean), Value::Boolean(_))
                | (Some(VarType::String), Value::String(_))
        );
        if !fits {
            let want = ty.map_or("?", |t| t.name());
            return Err(format!("{set}: the parameter is a {want}, the value {} is not (a Boolean takes true or false)", shown(value)));
        }
        let x = match value {
            Value::Real(x) => Some(*x),
            Value::Integer(i) => Some(f64::from(*i)),
            _ => None,
        };
        if let Some(x) = x {
            let (lo, hi) = v.range();
            if lo.is_some_and(|lo| x < lo) || hi.is_some_and(|hi| x > hi) {
                return Err(format!("{set}={x}: outside the parameter's range [{}, {}]", lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY)));
            }
        }
    }
    Ok(())
}

fn shown(v: &Value) -> String {
    match v {
        Value::Real(x) => x.to_string(),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => format!("'{s}'"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows a run records, their memory, and the refusal of those that do not fit.
    #[test]
    fn recorded_rows_are_counted_and_refused_where_they_do_not_fit() {
        // NEDC at 1 ms, a row every 0.1 s: 11 801 rows; every step: 1 180 001; 10 steps of 3
        assert_eq!((recorded_rows(1_180_000, 100), recorded_rows(1_180_000, 1), recorded_rows(10, 3), recorded_rows(0, 5)), (11_801, 1_180_001, 5, 1));
        assert_eq!(rows_memory(1000, 42), 1000.0 * 43.0 * 8.0 * 1.5);
        let need = rows_memory(1_180_001, 42) as u64;
        assert_eq!(recorded_rows_fit(1_180_001, 42, 0.001, 1180.0, Some(need)), Ok(()));
        assert_eq!(recorded_rows_fit(1_180_001, 42, 0.001, 1180.0, None), Ok(()));
        let e = recorded_rows_fit(1_180_001, 42, 0.001, 1180.0, Some(need - 1)).unwrap_err();
        assert_eq!(
            e,
            "a row every 0.001 s over 1180 s is 1180001 rows of 42 values, kept in memory for the summary and the plots: about 0.6 GB, more than the 0.6 GB this machine has available (MemAvailable): record less often (--output-interval) or stop sooner (--stop)"
        );
        // this machine says what it has (Linux)
        if cfg!(target_os = "linux") {
            assert!(available_memory().is_some_and(|m| m > 0));
        }
    }

    #[test]
    fn numbers_and_steps() {
        assert_eq!(positive("--step", f64::NAN).unwrap_err(), "--step NaN: expected a finite number above 0");
        assert!(positive("--dt", 0.0).is_err() && positive("--dt", -1.0).is_err() && positive("--dt", f64::INFINITY).is_err());
        assert_eq!(whole_steps("the cycle's 1180 s", 1180.0, 1e-3, "--step", MAX_STEPS), Ok(1_180_000));
        assert_eq!(
            whole_steps("the cycle's 10 s", 10.0, 0.3, "--step", MAX_STEPS).unwrap_err(),
            "the cycle's 10 s is not a whole number of --step 0.3 s steps (33.3333 steps): choose a step that divides it, or --stop 9.9"
        );
        assert!(whole_steps("1e12 s", 1e12, 1e-3, "--step", MAX_STEPS).unwrap_err().contains("more than the limit of 50000000 (--max-steps N raises it)"));
        // shorter than one step: no "--stop 0" (itself refused) suggested
        assert_eq!(
            whole_steps("--stop 1e-12 s", 1e-12, 1e-3, "--step", MAX_STEPS).unwrap_err(),
            "--stop 1e-12 s is not a whole number of --step 0.001 s steps (0.0000 steps): choose a step that divides it (it is shorter than one step: a --stop of 0.001 s or more)"
        );
        assert!(whole_steps("1 s", 1.0, 1e-12, "--step", MAX_STEPS).unwrap_err().contains("more than the limit"));
        assert_eq!(output_every(0.1, 1e-3, "--step"), Ok(100));
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(output_every(bad, 1e-3, "--step").unwrap_err().starts_with("--output-interval"), "{bad}");
        }
        assert!(output_every(0.15, 0.1, "--step").unwrap_err().contains("not a whole number"));
        // the reference's step is --dt; a number of 300 digits is shown as 1e300
        assert_eq!(output_every(0.001, 0.01, "--dt").unwrap_err(), "--output-interval 0.001 s is not a whole number of --dt 0.01 s steps (0.1000)");
        assert_eq!(
            whole_steps("--stop 2 s", 2.0, 1e-300, "--step", MAX_STEPS).unwrap_err(),
            "--stop 2 s at --step 1e-300 s is 2.000e300 steps, more than the limit of 50000000 (--max-steps N raises it)"
        );
        assert_eq!(number(1e300), "1e300");
        let set = |v: f64| ("battery".to_owned(), "SOC_init".to_owned(), Value::Real(v));
        assert_eq!(given_once(vec![set(0.5), set(0.6)]).unwrap_err(), "--set battery.SOC_init is given twice (0.5 and 0.6): give it once");
        assert_eq!(given_once(vec![set(0.5)]).unwrap().len(), 1);
        assert_eq!((number(1180.0), number(0.001), number(0.0)), ("1180".to_owned(), "0.001".to_owned(), "0".to_owned()));
    }

    #[test]
    fn suggestions() {
        assert_eq!(did_you_mean("Controller", ["controller", "engine"]), Some("controller"));
        assert_eq!(did_you_mean("v_em_limt", ["v_em_limit", "K_p"]), Some("v_em_limit"));
        assert_eq!(did_you_mean("zzz", ["controller", "engine"]), None);
    }

    #[test]
    fn strategies_fit_their_vehicles() {
        assert!(strategy_fits(Topology::Parallel, "mpc").is_ok());
        assert_eq!(strategy_fits(Topology::Parallel, "conventional").unwrap_err(), "--strategy conventional does not fit the parallel vehicle (it takes excluding, mixed, ecms, mpc or replay)");
        assert!(strategy_fits(Topology::Conventional, "excluding").is_err());
        assert!(strategy_fits(Topology::Series, "teleport").unwrap_err().contains("unknown"));
    }
}
