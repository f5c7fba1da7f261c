//! Design-space sweeps: many vehicles × strategies × cycles × parameters from one
//! spec ([`spec`]), checked whole before the first run, run in parallel in worker processes
//! ([`workers`]) or on threads of one process ([`run`]), resumed strictly from what
//! `sweep.csv` holds ([`resume`]), gathered into `sweep.csv` (one row per run, resumable by each run's key) and
//! plotted ([`plot`]). The same cases can be sent to a Dask cluster by the Python package
//! `python/hev_sweep`, whose workers each keep one `hev sweep-case --serve` fed case after case.

pub mod cli;
pub mod machine;
pub mod plot;
pub mod resume;
pub mod run;
pub mod spec;
pub mod stored;
pub mod workers;

use crate::outdir::OsFailure;
use crate::study;
use crate::vehicle::{Machines, Preset, Topology, VehicleConfig};
use cosim::ssp::Value;
use fmi_model_description::{Causality, ModelDescription, VarType};
use hev_physics::cycle::DriveCycle;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use spec::{Case, Errors, Fixed, Origin, Scalar, Spec};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One run, resolved: everything that decides its result. Serialized as the case a Dask
/// worker receives (`hev sweep-case`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunCase {
    pub vehicle: String,
    pub strategy: String,
    pub cycle: String,
    pub machines: String,
    /// The preset the vehicle starts from (a case without it, an older client's: sized).
    #[serde(default = "default_preset")]
    pub preset: String,
    pub step: f64,
    pub stop: Option<f64>,
    pub output_interval: f64,
    pub allow_trace_miss: bool,
    pub flexible_shaft: bool,
    /// `component.parameter` and its value's text, in the order applied.
    pub parameters: Vec<(String, ParamValue)>,
    /// The parameter columns' cells of sweep.csv (the case's keys; the run's own).
    pub cells: Vec<(String, String)>,
    /// The most communication steps the run may take (not in the key: it decides only whether
    /// the run is refused). A case without it (an older client's) has `simulate`'s default.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
}

fn default_preset() -> String {
    Preset::Sized.name().to_owned()
}

fn default_max_steps() -> u64 {
    crate::check::MAX_STEPS
}

/// The parameters that name an input table by its path (read by the plan, their contents in
/// the run's key).
const INPUT_FILE_PARAMETERS: [&str; 2] = ["controller.split_schedule", "battery.ocv_table"];

/// A parameter value as it travels in JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ParamValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl ParamValue {
    pub fn value(&self) -> Value {
        match self {
            ParamValue::Real(x) => Value::Real(*x),
            ParamValue::Integer(i) => Value::Integer(*i),
            ParamValue::Boolean(b) => Value::Boolean(*b),
            ParamValue::String(s) => Value::String(s.clone()),
        }
    }
    fn from_value(v: &Value) -> ParamValue {
        match v {
            Value::Real(x) => ParamValue::Real(*x),
            Value::Integer(i) => ParamValue::Integer(*i),
            Value::Boolean(b) => ParamValue::Boolean(*b),
            Value::String(s) => ParamValue::String(s.clone()),
        }
    }
    /// Canonical text for the run's key (`{:?}` of a float round-trips exactly).
    fn canonical(&self) -> String {
        match self {
            ParamValue::Real(x) => format!("real:{x:?}"),
            ParamValue::Integer(i) => format!("integer:{i}"),
            ParamValue::Boolean(b) => format!("boolean:{b}"),
            ParamValue::String(s) => format!("string:{s:?}"),
        }
    }
}

impl RunCase {
    pub fn topology(&self) -> Result<Topology, String> {
        self.vehicle.parse()
    }

    /// The vehicle of this run.
    pub fn config(&self) -> Result<VehicleConfig, String> {
        let mut cfg = VehicleConfig::with_preset(self.topology()?, self.preset.parse::<Preset>()?);
        cfg.strategy = self.strategy.clone();
        cfg.cycle = self.cycle.clone();
        cfg.machines = self.machines.parse::<Machines>()?;
        cfg.flexible_shaft = self.flexible_shaft;
        for (name, v) in &self.parameters {
            let (c, p) = name.split_once('.').ok_or_else(|| format!("'{name}': expected component.parameter"))?;
            cfg.overrides.push((c.to_owned(), p.to_owned(), v.value()));
        }
        Ok(cfg)
    }

    /// Whether the case's cells, the sweep.csv columns its row is labelled with, are its own
    /// settings' (the plan makes them so): the key covers the settings, not the labels, so a
    /// case sent with other cells (a hand-made or edited one) would give a row labelled with
    /// values it did not run, or with a cell put over one of the run's own columns (`status`).
    pub fn check_cells(&self) -> Result<(), String> {
        // a file's cell is the spec's text, the case holds it made absolute (spec_file)
        let names_file = |full: &str, cell: &str| {
            let rel: PathBuf = Path::new(cell).components().filter(|c| !matches!(c, std::path::Component::CurDir)).collect();
            full == cell || (!rel.as_os_str().is_empty() && Path::new(full).ends_with(&rel))
        };
        let number = |cell: &str, x: f64| cell.trim().parse::<f64>().is_ok_and(|c| c == x);
        for (k, cell) in &self.cells {
            let fits = match k.as_str() {
                "vehicle" => *cell == self.vehicle,
                "strategy" => *cell == self.strategy,
                "machines" => *cell == self.machines,
                spec::PRESET => *cell == self.preset,
                "step" => number(cell, self.step),
                "cycle" => cell.eq_ignore_ascii_case(&self.cycle) || names_file(&self.cycle, cell),
                _ => match self.parameters.iter().find(|(p, _)| p == k).map(|(_, v)| v) {
                    Some(ParamValue::Real(x)) => number(cell, *x),
                    Some(ParamValue::Integer(i)) => number(cell, f64::from(*i)),
                    Some(ParamValue::Boolean(b)) => *cell == b.to_string(),
                    Some(ParamValue::String(s)) => names_file(s, cell),
                    None => false,
                },
            };
            if !fits {
                let shown: String = cell.chars().take(80).collect();
                return Err(format!(
                    "the case's cell {k} = {shown:?} is not one of its settings or parameters, or not its value: the row would be labelled with what the run did not run; the case was edited (send the cases of `hev sweep --plan` as they are)"
                ));
            }
        }
        // (the plan labels every row with its strategy and machines: a case without them
        // would give a row with those columns blank)
        if let Some(k) = ["strategy", "machines"].into_iter().find(|k| !self.cells.iter().any(|(c, _)| c == k)) {
            return Err(format!("the case has no cell {k}, which the plan gives every case: its row would have it blank; the case was edited (send the cases of `hev sweep --plan` as they are)"));
        }
        Ok(())
    }

    /// How `hev simulate` would be told to run this case.
    pub fn sim_options(&self, fmu_dir: &Path) -> study::SimOptions {
        study::SimOptions {
            fmu_dir: fmu_dir.to_path_buf(),
            step: self.step,
            ordering: cosim::master::Ordering::GaussSeidel,
            output_interval: self.output_interval,
            plots: false,
            stop_time: self.stop,
            extrapolate: false,
            allow_trace_miss: self.allow_trace_miss,
            max_steps: self.max_steps,
        }
    }

    /// The run's time axis, checked by the function `hev simulate` checks its own with
    /// ([`study::timing`]); its messages name the spec's keys (`step`, `stop`,
    /// `output_interval`) where simulate's name its options.
    pub fn timing(&self, cfg: &VehicleConfig, cycle: &DriveCycle) -> Result<study::Timing, String> {
        let keys = |m: String| m.replace("--step", "step").replace("--stop", "stop").replace("--output-interval", "output_interval");
        let mut t = study::timing(cfg, &self.sim_options(Path::new("")), cycle).map_err(keys)?;
        t.warnings = t.warnings.into_iter().map(keys).collect();
        Ok(t)
    }

    /// The run's key: a hash of everything that decides its result — the vehicle, strategy,
    /// cycle (a file's contents too), machines, step, stop, recording, the parameters every
    /// component gets (`effective`: [`Descriptions::effective_parameters`], so that a value
    /// set to what the vehicle or the FMU has anyway is the same run), and the FMUs it runs
    /// (`guids`: FMU file name, GUID and content digest), and the contents of the tables its
    /// parameters name (`INPUT_FILE_PARAMETERS`).
    pub fn key(&self, effective: &[String], guids: &[(String, String)], cycle_file: Option<&[u8]>) -> Result<String, OsFailure> {
        let mut t = String::from("hev-sweep run v1\n");
        t.push_str(&format!("vehicle={}\nstrategy={}\ncycle={}\nmachines={}\n", self.vehicle, self.strategy, self.cycle, self.machines));
        if let Some(bytes) = cycle_file {
            t.push_str(&format!("cycle_sha256={:x}\n", Sha256::digest(bytes)));
        }
        t.push_str(&format!(
            "step={:?}\nstop={:?}\noutput_interval={:?}\nallow_trace_miss={}\nflexible_shaft={}\n",
            self.step, self.stop, self.output_interval, self.allow_trace_miss, self.flexible_shaft
        ));
        for line in effective {
            t.push_str(&format!("parameter {line}\n"));
        }
        for (f, g) in guids {
            t.push_str(&format!("fmu {f} guid={g}\n"));
        }
        // the tables a parameter names by their absolute path decide the result as the cycle
        // file does: an edited schedule or OCV table is another run (unreadable: its error row;
        // unread for the machine's failure, too few descriptors: that failure, by its number)
        for (name, v) in &self.parameters {
            if let (true, ParamValue::String(path)) = (INPUT_FILE_PARAMETERS.contains(&name.as_str()), v)
                && Path::new(path).is_absolute()
            {
                let digest = match hev_physics::csvfile::read_text(Path::new(path), name) {
                    Ok(text) => format!("{:x}", Sha256::digest(text.as_bytes())),
                    Err(e) if machine::is_machines(e.errno) => return Err(crate::outdir::file_failure(e)),
                    Err(_) => "unreadable".to_owned(),
                };
                t.push_str(&format!("file {name} sha256={digest}\n"));
            }
        }
        let h = Sha256::digest(t.as_bytes());
        Ok(h.iter().take(8).map(|b| format!("{b:02x}")).collect())
    }
}

/// A file a spec names (a cycle file, a table of `INPUT_FILE_PARAMETERS`) by its absolute
/// path, as the FMUs are given it (they take no path relative to the spec): a relative path is
/// relative to the spec's folder `spec_dir`, one rule for every path in a spec. (A spec may
/// name any file by its absolute path, so a `..` in a relative one is allowed as well; the
/// plan reads each file with the checks of `hev simulate`, naming no byte of it.)
fn spec_file(spec_dir: &Path, path: &str) -> String {
    if Path::new(path).is_absolute() {
        return path.to_owned();
    }
    let joined = spec_dir.join(path);
    std::path::absolute(&joined).unwrap_or(joined).display().to_string()
}

/// The contents of the cycle file `cycle` names, for the run's key (None: a shipped cycle):
/// read as the cycle is read, a regular file of bounded size, so that a case naming a FIFO or a
/// device (a hand-made case sent to `hev sweep-case`) cannot block or exhaust the worker before
/// it is refused; a file that cannot be read is an error with its OS error (too few descriptors
/// are the machine's failure, not a key of other bytes).
pub fn cycle_file_bytes(cycle: &str) -> Result<Option<Vec<u8>>, OsFailure> {
    if !is_cycle_file(cycle) {
        return Ok(None);
    }
    let text = hev_physics::csvfile::read_text(Path::new(cycle), "the drive cycle").map_err(crate::outdir::file_failure)?;
    Ok(Some(text.into_bytes()))
}

/// Whether `cycle` names a file (not a shipped cycle): as [`study::load_cycle`] decides.
pub fn is_cycle_file(cycle: &str) -> bool {
    Path::new(cycle).is_absolute() || cycle.contains('/') || cycle.ends_with(".csv")
}

/// The FMU file names of a system's components, in order.
pub fn fmu_files(cfg: &VehicleConfig) -> Vec<String> {
    cfg.system()
        .components
        .iter()
        .map(|c| Path::new(&c.source).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default())
        .collect()
}

/// The model descriptions of the FMUs in `fmu_dir`, read from the archives (by file name).
pub struct Descriptions {
    pub fmu_dir: PathBuf,
    mds: HashMap<String, ModelDescription>,
    digests: HashMap<String, String>,
}

impl Descriptions {
    pub fn new(fmu_dir: &Path) -> Self {
        Descriptions { fmu_dir: fmu_dir.to_path_buf(), mds: HashMap::new(), digests: HashMap::new() }
    }

    pub fn get(&mut self, file: &str) -> Result<&ModelDescription, OsFailure> {
        if !self.mds.contains_key(file) {
            let path = self.fmu_dir.join(file);
            // its model description read from it, bounded, as every command reads it (a
            // missing file, a folder, a FIFO or a device refused as simulate refuses it, before
            // it is opened, where reading it could block), then the archive hashed as it would
            // be unpacked
            let md = crate::check::model_description_of(&path)?;
            self.digest(file)?;
            self.mds.insert(file.to_owned(), md);
        }
        self.mds.get(file).ok_or_else(|| format!("{file}: not read").into())
    }

    /// The (file name, GUID and content digest) of each FMU of the vehicle, sorted and once
    /// each. The digest (SHA-256 of the archive's entries, names and bytes, not the zip's
    /// timestamps) changes with the FMU's binary even where its GUID, which this project keeps
    /// in the hand-written model description, does not.
    pub fn guids(&mut self, cfg: &VehicleConfig) -> Result<Vec<(String, String)>, OsFailure> {
        let mut files = fmu_files(cfg);
        files.sort();
        files.dedup();
        files
            .into_iter()
            .map(|f| {
                let guid = self.get(&f)?.guid.clone();
                Ok((f.clone(), format!("{guid} sha256={}", self.digest(&f)?)))
            })
            .collect()
    }

    /// The parameters each component of the vehicle is given (the vehicle's own and the
    /// overrides), as sorted `component.name=type:value` lines, leaving out those equal to the
    /// FMU's start value.
    pub fn effective_parameters(&mut self, cfg: &VehicleConfig) -> Result<Vec<String>, OsFailure> {
        use fmi_model_description::Start;
        let mut lines = Vec::new();
        for c in cfg.system().components {
            let file = Path::new(&c.source).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
            let md = self.get(&file)?;
            for (name, v) in &c.parameters {
                let var = md.variable(name);
                let ty = var.and_then(|v| v.var_type());
                let value = match (ty, v) {
                    (Some(VarType::Real), Value::Integer(i)) => ParamValue::Real(f64::from(*i)),
                    (_, v) => ParamValue::from_value(v),
                };
                let start = var.and_then(|v| v.start());
                let same = match (&value, &start) {
                    (ParamValue::Real(x), Some(Start::Real(s))) => x.to_bits() == s.to_bits(),
                    (ParamValue::Integer(i), Some(Start::Integer(s))) => i == s,
                    (ParamValue::Boolean(b), Some(Start::Boolean(s))) => b == s,
                    (ParamValue::String(a), Some(Start::String(s))) => a == s,
                    _ => false,
                };
                if !same {
                    lines.push(format!("{}.{name}={}", c.name, value.canonical()));
                }
            }
        }
        lines.sort();
        Ok(lines)
    }

    fn digest(&mut self, file: &str) -> Result<String, OsFailure> {
        if let Some(d) = self.digests.get(file) {
            return Ok(d.clone());
        }
        let path = self.fmu_dir.join(file);
        let at = |e: String| format!("{}: {e}", path.display());
        // opened and read as an FMU is unpacked: every entry streamed into the hash, each at
        // most cosim::MAX_ENTRY_BYTES and all at most cosim::MAX_ARCHIVE_BYTES
        let mut zip = cosim::open_archive(&path, "FMU").map_err(|e| OsFailure::from(&e))?;
        let mut names: Vec<String> = zip.file_names().map(str::to_owned).collect();
        names.sort();
        let mut h = Sha256::new();
        let mut budget = cosim::MAX_ARCHIVE_BYTES;
        for n in names {
            let mut e = zip.by_name(&n).map_err(|e| at(format!("{n}: {e}")))?;
            let size = e.size();
            h.update((n.len() as u64).to_le_bytes());
            h.update(n.as_bytes());
            h.update(size.to_le_bytes());
            let before = budget;
            cosim::copy_bounded(&mut e, &path, &n, &mut h, &path, &mut budget).map_err(|e| OsFailure::from(&e))?;
            if before - budget != size {
                return Err(at(format!("'{n}' unpacks to {} bytes, not the {size} its header says", before - budget)).into());
            }
        }
        let d = format!("{:x}", h.finalize());
        self.digests.insert(file.to_owned(), d.clone());
        Ok(d)
    }
}

/// A case checked and resolved, with its key.
#[derive(Debug, Clone)]
pub struct Planned {
    pub run_id: String,
    pub case: RunCase,
    /// What `hev simulate` would warn of for this case, at the spec's line.
    pub warnings: Vec<String>,
    /// Its communication steps (what its default time limit is made of).
    pub steps: u64,
}

/// A spec's cases resolved one at a time ([`Resolver::planned`]), with the FMUs' model
/// descriptions and the cycles read once for all of them.
pub struct Resolver<'a> {
    pub spec: &'a Spec,
    spec_dir: PathBuf,
    pub mds: Descriptions,
    pub cycles: HashMap<String, DriveCycle>,
}

impl<'a> Resolver<'a> {
    pub fn new(spec: &'a Spec, fmu_dir: &Path) -> Self {
        Resolver { spec, spec_dir: spec.path.parent().map(Path::to_path_buf).unwrap_or_default(), mds: Descriptions::new(fmu_dir), cycles: HashMap::new() }
    }

    /// Case `i` checked and resolved ([`plan`]'s checks), with its key.
    /// An error has the OS error of a file it failed to read again, if any ([`Errors::errno`]).
    pub fn planned(&mut self, i: usize) -> Result<Planned, OsFailure> {
        let case = self.spec.cases.get(i).ok_or_else(|| format!("the spec has no case {i}"))?;
        let mut errors = Errors::default();
        let p = resolve(&case, &self.spec.fixed, &self.spec_dir, &mut self.mds, &mut self.cycles, &mut errors);
        let errno = errors.errno();
        errors.into_result().map_err(|message| OsFailure { message, errno })?;
        Ok(p.ok_or_else(|| format!("case {i} could not be resolved"))?)
    }
}

/// What a sweep keeps of each case between its check and its run: its key, its steps, the
/// FMUs it opens and its cells, a few dozen bytes (a case resolved, [`Planned`], is some
/// 1.5 kB: a million cases would take gigabytes); each case is resolved again where it is
/// needed whole ([`Resolver::planned`]), for its run or for the plan's JSON.
pub struct Plan {
    /// Per case: its run_id (16 hexadecimal digits), its communication steps, which of
    /// `lists` it opens.
    entries: Vec<([u8; 16], u64, u32)>,
    /// The FMU file lists of the cases, each once.
    pub lists: Vec<Vec<String>>,
    /// Per case, one per key of the spec (`keys`): its cell's text in `values`, or NO_CELL.
    cells: Vec<u32>,
    keys: Vec<String>,
    values: Vec<String>,
    value_index: HashMap<String, u32>,
    /// What `hev simulate` would warn of for the cases, each once, in order.
    pub warnings: Vec<String>,
    warned: std::collections::HashSet<String>,
}

const NO_CELL: u32 = u32::MAX;

impl Plan {
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Case `i`'s run_id.
    pub fn run_id(&self, i: usize) -> &str {
        self.entries.get(i).and_then(|e| std::str::from_utf8(&e.0).ok()).unwrap_or_default()
    }

    /// Case `i`'s communication steps.
    pub fn steps(&self, i: usize) -> u64 {
        self.entries.get(i).map_or(0, |e| e.1)
    }

    /// Case `i`'s FMU files ([`fmu_files`]).
    pub fn fmu_list(&self, i: usize) -> &[String] {
        self.entries.get(i).and_then(|e| self.lists.get(e.2 as usize)).map_or(&[], Vec::as_slice)
    }

    /// Case `i`'s cells (its `RunCase::cells`), by key, in the order of the spec's keys.
    pub fn cells(&self, i: usize) -> impl Iterator<Item = (&str, &str)> + '_ {
        let n = self.keys.len();
        self.cells.get(i * n..(i + 1) * n).unwrap_or_default().iter().zip(&self.keys).filter(|(v, _)| **v != NO_CELL).map(|(v, k)| (k.as_str(), self.values.get(*v as usize).map_or("", String::as_str)))
    }

    /// Case `i`'s cell of `key`, if it has one.
    pub fn cell(&self, i: usize, key: &str) -> Option<&str> {
        self.cells(i).find(|(k, _)| *k == key).map(|(_, v)| v)
    }
}

/// Checks every case of the spec against the vehicles and their FMUs (every parameter
/// exists in its component's FMU as a parameter, its value has the type and lies within the
/// declared range; the vehicle, strategy, machines and cycle exist), all errors at once with
/// the line each value came from; then resolves each case and keeps its key ([`Plan`]).
pub fn plan(r: &mut Resolver) -> Result<Plan, String> {
    let spec = r.spec;
    let mut errors = Errors::default();
    let mut plan = Plan::new(&spec.keys);
    plan.entries.reserve(spec.cases.len());
    for case in spec.cases.iter() {
        if let Some(p) = resolve(&case, &spec.fixed, &r.spec_dir, &mut r.mds, &mut r.cycles, &mut errors) {
            plan.push(p)?;
        }
    }
    errors.into_result()?;
    Ok(plan)
}

impl Plan {
    fn new(keys: &[String]) -> Plan {
        Plan { entries: Vec::new(), lists: Vec::new(), cells: Vec::new(), keys: keys.to_vec(), values: Vec::new(), value_index: HashMap::new(), warnings: Vec::new(), warned: std::collections::HashSet::new() }
    }

    /// The plan of these resolved cases, whose spec has these keys.
    pub fn of(keys: &[String], planned: &[Planned]) -> Result<Plan, String> {
        let mut plan = Plan::new(keys);
        for p in planned {
            plan.push(p.clone())?;
        }
        Ok(plan)
    }

    /// Keeps what the plan needs of `p`, the next case.
    fn push(&mut self, p: Planned) -> Result<(), String> {
        let list = fmu_files(&p.case.config()?);
        let l = match self.lists.iter().position(|x| *x == list) {
            Some(l) => l,
            None => {
                self.lists.push(list);
                self.lists.len() - 1
            }
        };
        let id: [u8; 16] = p.run_id.as_bytes().try_into().map_err(|_| format!("run_id {} is not 16 digits", p.run_id))?;
        self.entries.push((id, p.steps, u32::try_from(l).unwrap_or(u32::MAX)));
        for k in &self.keys {
            let v = match p.case.cells.iter().find(|(c, _)| c == k) {
                Some((_, v)) => match self.value_index.get(v) {
                    Some(i) => *i,
                    None => {
                        let i = u32::try_from(self.values.len()).ok().filter(|i| *i != NO_CELL).ok_or("more distinct cells than 2^32 - 1")?;
                        self.values.push(v.clone());
                        self.value_index.insert(v.clone(), i);
                        i
                    }
                },
                None => NO_CELL,
            };
            self.cells.push(v);
        }
        for w in p.warnings {
            if self.warned.insert(w.clone()) {
                self.warnings.push(w);
            }
        }
        Ok(())
    }
}

fn text<'a>(case: &'a Case, key: &str, errors: &mut Errors) -> Option<(&'a str, &'a Origin)> {
    let (v, o) = case.get(key)?;
    match v {
        Scalar::Text(s) => Some((s.as_str(), o)),
        other => {
            errors.at(o, format!("{key} must be text, not {}", spec::kind(other)));
            None
        }
    }
}

fn resolve(case: &Case, fixed: &Fixed, spec_dir: &Path, mds: &mut Descriptions, cycles: &mut HashMap<String, DriveCycle>, errors: &mut Errors) -> Option<Planned> {
    let n_errors = errors.0.len();
    let (vehicle, vo) = text(case, "vehicle", errors)?;
    let topology: Topology = match vehicle.parse() {
        Ok(t) => t,
        Err(e) => {
            errors.at(vo, e);
            return None;
        }
    };
    let strategy = match text(case, "strategy", errors) {
        Some((s, o)) => {
            if !crate::check::strategies_of(topology).contains(&s) {
                errors.at(o, format!("the {} vehicle has no strategy '{s}' (it runs {})", topology.name(), crate::check::strategies_of(topology).join(", ")));
            }
            s.to_owned()
        }
        None => topology.default_strategy().to_owned(),
    };
    let preset = match text(case, spec::PRESET, errors) {
        Some((p, o)) => p.parse::<Preset>().unwrap_or_else(|e| {
            errors.at(o, e);
            Preset::Sized
        }),
        None => Preset::Sized,
    };
    let machines = match text(case, "machines", errors) {
        Some((m, o)) => match m.parse::<Machines>() {
            Ok(x) => x.name().to_owned(),
            Err(e) => {
                errors.at(o, e);
                m.to_owned()
            }
        },
        None => preset.machines().name().to_owned(),
    };
    let mut cycle = "NEDC".to_owned();
    if let Some((c, o)) = text(case, "cycle", errors) {
        cycle = if is_cycle_file(c) { spec_file(spec_dir, c) } else { c.to_owned() };
        if !cycles.contains_key(&cycle) {
            match study::load_cycle(&mds.fmu_dir, &cycle) {
                Ok(dc) => {
                    cycles.insert(cycle.clone(), dc);
                }
                Err(e) => errors.at_os(o, e),
            }
        }
    }
    // (its range is checked with the stop and the output interval, as simulate checks them)
    let mut step = 1e-3;
    let step_origin = case.get("step").map(|(_, o)| o.clone()).unwrap_or_else(|| vo.clone());
    if let Some((v, o)) = case.get("step") {
        match v.as_f64() {
            Some(x) => step = x,
            None => errors.at(o, format!("step must be a number of seconds, not {}", spec::kind(v))),
        }
    }
    let mut cfg = VehicleConfig::new(topology);
    cfg.strategy = strategy.clone();
    let system = cfg.system();
    let mut parameters: Vec<(String, ParamValue)> = Vec::new();
    for (key, (v, o)) in &case.values {
        if spec::SETTINGS.contains(&key.as_str()) || key == spec::PRESET {
            continue;
        }
        let Some((comp, name)) = key.split_once('.') else {
            errors.at(o, format!("'{key}' is neither a setting ({}) nor a parameter component.parameter", spec::SETTINGS.join(", ")));
            continue;
        };
        let Some(c) = system.component(comp) else {
            let names: Vec<&str> = system.components.iter().map(|c| c.name.as_str()).collect();
            errors.at(o, format!("{key}: the {} vehicle has no component '{comp}' (it has {})", topology.name(), names.join(", ")));
            continue;
        };
        let file = Path::new(&c.source).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        let md = match mds.get(&file) {
            Ok(md) => md,
            Err(e) => {
                errors.at_os(o, e);
                continue;
            }
        };
        let Some(var) = md.variable(name) else {
            errors.at(o, format!("{key}: {file} has no variable '{name}'"));
            continue;
        };
        if var.causality != Causality::Parameter {
            errors.at(o, format!("{key}: '{name}' of {file} is a {:?}, not a parameter", var.causality));
            continue;
        }
        let value = match (var.var_type(), v) {
            (Some(VarType::Real), Scalar::Int(_) | Scalar::Float(_)) => Value::Real(v.as_f64().unwrap_or(f64::NAN)),
            (Some(VarType::Integer | VarType::Enumeration), Scalar::Int(i)) => match i32::try_from(*i) {
                Ok(i) => Value::Integer(i),
                Err(_) => {
                    errors.at(o, format!("{key} = {i} does not fit an Integer"));
                    continue;
                }
            },
            (Some(VarType::Boolean), Scalar::Bool(b)) => Value::Boolean(*b),
            (Some(VarType::String), Scalar::Text(s)) if INPUT_FILE_PARAMETERS.contains(&key.as_str()) && !s.is_empty() => Value::String(spec_file(spec_dir, s)),
            (Some(VarType::String), Scalar::Text(s)) => Value::String(s.clone()),
            (ty, v) => {
                errors.at(o, format!("{key} is a {} parameter, the value {} is {}", ty.map_or("untyped", |t| t.name()), v.cell(), spec::kind(v)));
                continue;
            }
        };
        if let Some(x) = v.as_f64() {
            let (lo, hi) = var.range();
            let unit = var.real.as_ref().and_then(|r| r.unit.clone()).map(|u| format!(" {u}")).unwrap_or_default();
            if !x.is_finite() {
                errors.at(o, format!("{key} = {x} is not a finite number"));
            }
            if let Some(lo) = lo.filter(|lo| x < *lo) {
                errors.at(o, format!("{key} = {x} is below the parameter's minimum {lo}{unit} ({file})"));
            }
            if let Some(hi) = hi.filter(|hi| x > *hi) {
                errors.at(o, format!("{key} = {x} is above the parameter's maximum {hi}{unit} ({file})"));
            }
        }
        parameters.push((key.clone(), ParamValue::from_value(&value)));
    }
    // The Controller's copy of the engine's displacement follows the Engine's.
    if let Some((_, v)) = parameters.iter().find(|(k, _)| k == "engine.V_d").cloned()
        && !parameters.iter().any(|(k, _)| k == "controller.V_d")
        && system.component("controller").is_some()
    {
        parameters.push(("controller.V_d".into(), v));
    }
    if errors.0.len() > n_errors {
        return None;
    }
    let cells: Vec<(String, String)> = case
        .values
        .iter()
        .map(|(k, (v, _))| {
            let cell = match k.as_str() {
                "strategy" => strategy.clone(),
                "machines" => machines.clone(),
                spec::PRESET => preset.name().to_owned(),
                "cycle" => cycles.get(&cycle).map_or(cycle.clone(), |_| v.cell()),
                _ => v.cell(),
            };
            (k.clone(), cell)
        })
        .chain([("strategy".to_owned(), strategy.clone()), ("machines".to_owned(), machines.clone())])
        .fold(Vec::new(), |mut acc, (k, c)| {
            if !acc.iter().any(|(x, _): &(String, String)| *x == k) {
                acc.push((k, c));
            }
            acc
        });
    let rc = RunCase {
        vehicle: topology.name().into(),
        strategy,
        cycle: cycle.clone(),
        machines,
        preset: preset.name().to_owned(),
        step,
        stop: fixed.stop,
        output_interval: fixed.output_interval,
        allow_trace_miss: fixed.allow_trace_miss,
        flexible_shaft: fixed.flexible_shaft,
        parameters,
        cells,
        max_steps: fixed.max_steps,
    };
    let cfg = match rc.config() {
        Ok(c) => c,
        Err(e) => {
            errors.at(vo, e);
            return None;
        }
    };
    let Some(dc) = cycles.get(&cycle) else {
        errors.at(vo, format!("cycle '{cycle}' not loaded"));
        return None;
    };
    if rc.strategy == "replay"
        && let Err(e) = crate::monolithic::Plant::check_replayed_schedule(&cfg, dc)
    {
        errors.at(case.get("controller.split_schedule").map_or(vo, |(_, o)| o), e);
        return None;
    }
    // an OCV table given by its absolute path is read as the Battery reads it (SOC from 0 to 1,
    // positive voltages; errors at the file's line), before any run
    if let Some((_, ParamValue::String(path))) = rc.parameters.iter().find(|(k, _)| k == "battery.ocv_table")
        && Path::new(path).is_absolute()
        && let Err(e) = hev_physics::csvfile::read_text(Path::new(path), "the OCV table").map_err(crate::outdir::file_failure).and_then(|t| Ok(hev_physics::battery::read_ocv_csv(&t, path).map(drop)?))
    {
        errors.at_os(case.get("battery.ocv_table").map_or(vo, |(_, o)| o), e);
        return None;
    }
    let (warnings, steps) = match rc.timing(&cfg, dc) {
        Ok(t) => (t.warnings.iter().map(|w| format!("{step_origin}: warning: {w}")).collect(), t.steps),
        Err(e) => {
            errors.at(&step_origin, e);
            return None;
        }
    };
    let (guids, effective) = match (mds.guids(&cfg), mds.effective_parameters(&cfg)) {
        (Ok(g), Ok(p)) => (g, p),
        (Err(e), _) | (_, Err(e)) => {
            errors.at_os(vo, e);
            return None;
        }
    };
    let cycle_origin = case.get("cycle").map_or(vo, |(_, o)| o);
    let bytes = match cycle_file_bytes(&cycle) {
        Ok(b) => b,
        Err(e) => {
            errors.at_os(cycle_origin, e);
            return None;
        }
    };
    match rc.key(&effective, &guids, bytes.as_deref()) {
        Ok(run_id) => Some(Planned { run_id, case: rc, warnings, steps }),
        Err(e) => {
            errors.at_os(vo, e);
            None
        }
    }
}


#[cfg(test)]
mod tests {
    use super::is_cycle_file;

    /// A path (absolute, with a folder, or a .csv name) is a file; a bare name is a shipped cycle.
    #[test]
    fn paths_and_csv_names_are_files_and_bare_names_shipped_cycles() {
        for f in ["/data/city", "cycles/city", "./city", "city.csv", "/data/city.csv"] {
            assert!(is_cycle_file(f), "{f}");
        }
        for c in ["nedc", "ftp75", "city"] {
            assert!(!is_cycle_file(c), "{c}");
        }
    }
}
