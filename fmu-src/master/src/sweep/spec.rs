//! The sweep's specification (TOML): a base case, and the cases made from it by a full grid of
//! axes, an explicit table of cases (CSV) and/or a seeded random or Latin-hypercube sample of
//! ranges. Every value keeps where it came from (the spec's or the table's line) so that the
//! whole sweep is checked before the first run with errors that name the line.
//!
//! ```toml
//! [base]
//! vehicle = "parallel"          # parallel, series, conventional
//! strategy = "ecms"             # default: the vehicle's own
//! cycle = "NEDC"                # a shipped cycle or a time_s,speed_kmh CSV (relative to the spec)
//! machines = "sized"            # sized or thesis (default: the preset's)
//! preset = "thesis"             # optional: sized or thesis (hev simulate --preset)
//! step = 0.001                  # communication step [s]
//! stop = 60.0                   # optional: the cycle's first 60 s
//! output_interval = 0.1         # recorded rows [s] (results.csv, the summary's speed error)
//! allow_trace_miss = false      # a stranded car ends its run (status "stranded")
//! results = false               # also keep each run's results.csv under runs/<run_id>/
//! set = { "controller.ecms_s0" = 0.55 }   # a file it names (split_schedule, ocv_table): relative to the spec
//!
//! [grid]                        # every combination; the first axis varies slowest
//! "engine.V_d" = [1.0, 1.15, 1.5]
//! "battery.n_modules" = [30, 38]
//! cycle = ["NEDC", "WLTC3b"]
//!
//! [table]                       # or: one case per row of a CSV (header: the keys)
//! file = "cases.csv"
//!
//! [sample]                      # or: n points of the ranges, random or Latin hypercube
//! method = "lhs"                # lhs or random
//! n = 20
//! seed = 1
//! ranges = { "controller.v_em_limit" = [2.8, 19.4], "battery.n_modules" = [30, 46] }
//!
//! [plots]
//! pareto = "speed_error_rms_kmh"   # the Pareto front's second objective (a sweep.csv column of numbers)
//! ```
//!
//! A table's rows or the sample's points are each combined with the whole grid. Keys are
//! `vehicle`, `strategy`, `cycle`, `machines`, `preset`, `step`, or a parameter `component.parameter` of
//! the vehicle's system (the `--set` of `hev simulate`). `engine.V_d` also sets the
//! Controller's copy of the displacement (`controller.V_d`, its optimal operating line) unless
//! the case sets that itself.

use cosim::ssp::Value;
use indexmap::IndexMap;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Where a value came from: a file and a line (1-based).
#[derive(Debug, Clone, PartialEq)]
pub struct Origin {
    /// (shared by every value from one file: a sweep of a million cases holds millions)
    pub file: std::sync::Arc<str>,
    pub line: usize,
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file, self.line)
    }
}

/// A value of a key: what TOML or a CSV cell gives.
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
}

impl Scalar {
    fn from_toml(v: &toml::Value) -> Option<Scalar> {
        match v {
            toml::Value::Integer(i) => Some(Scalar::Int(*i)),
            toml::Value::Float(x) => Some(Scalar::Float(*x)),
            toml::Value::Boolean(b) => Some(Scalar::Bool(*b)),
            toml::Value::String(s) => Some(Scalar::Text(s.clone())),
            _ => None,
        }
    }

    /// A CSV cell: an integer, a number, true/false, or text.
    pub fn from_cell(s: &str) -> Scalar {
        let s = s.trim();
        if let Ok(i) = s.parse::<i64>() {
            Scalar::Int(i)
        } else if let Ok(x) = s.parse::<f64>() {
            Scalar::Float(x)
        } else if s == "true" || s == "false" {
            Scalar::Bool(s == "true")
        } else {
            Scalar::Text(s.to_owned())
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Scalar::Int(i) => Some(*i as f64),
            Scalar::Float(x) => Some(*x),
            _ => None,
        }
    }

    /// The text of the value in sweep.csv (and in the run's key).
    pub fn cell(&self) -> String {
        match self {
            Scalar::Int(i) => i.to_string(),
            Scalar::Float(x) => x.to_string(),
            Scalar::Bool(b) => b.to_string(),
            Scalar::Text(s) => s.clone(),
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            Scalar::Int(_) => "an integer",
            Scalar::Float(_) => "a number",
            Scalar::Bool(_) => "a boolean",
            Scalar::Text(_) => "text",
        }
    }
}

/// The most cases a sweep expands to unless told otherwise (`hev sweep --max-cases`): a
/// sweep's size is checked against it before any case is made, so that a grid, table or
/// sample too large to hold gives an error at once instead of taking the machine's memory.
pub const MAX_CASES: u64 = 1_000_000;

/// The keys that are not parameters.
pub const SETTINGS: [&str; 5] = ["vehicle", "strategy", "cycle", "machines", "step"];

/// The preset key (`hev simulate --preset`): a setting too, a sweep.csv column only where a
/// case has it; without it a case has the machine set `sized` by default, with it the preset's.
pub const PRESET: &str = "preset";

/// One case of the sweep: each key's value and where it came from, in the order of the spec.
#[derive(Debug, Clone, Default)]
pub struct Case {
    pub values: IndexMap<String, (Scalar, Origin)>,
}

impl Case {
    pub fn get(&self, key: &str) -> Option<&(Scalar, Origin)> {
        self.values.get(key)
    }
}

/// Settings of every run that the axes do not change.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixed {
    pub stop: Option<f64>,
    pub output_interval: f64,
    pub allow_trace_miss: bool,
    pub flexible_shaft: bool,
    /// Keep each run's results.csv.
    pub results: bool,
    /// The second objective of the Pareto front (a sweep.csv column).
    pub pareto: String,
    /// The most communication steps a run may take (`hev sweep --max-steps`, as `simulate`'s).
    pub max_steps: u64,
}

/// The cases of a spec, made one at a time from the base, the table's rows (or the sample's
/// points) and the grid's axes, never all held: a million cases would take gigabytes.
#[derive(Debug, Clone)]
pub struct Cases {
    base: Case,
    /// The table's rows or the sample's points (one empty row without either).
    rows: Vec<Vec<(String, Scalar, Origin)>>,
    /// The grid's axes, the first varying slowest.
    grid: Vec<(String, Vec<(Scalar, Origin)>)>,
    /// Cases per row: the grid's size (at most the case limit, checked before).
    per_row: usize,
}

impl Cases {
    /// How many cases there are.
    pub fn len(&self) -> usize {
        self.rows.len() * self.per_row
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Case `i`: row `i / per_row` combined with the grid's point `i % per_row` (the base's
    /// values, then the row's, then the grid's, each replacing a value of the same key).
    pub fn get(&self, i: usize) -> Option<Case> {
        let row = self.rows.get(i / self.per_row.max(1))?;
        let mut c = self.base.clone();
        for (k, v, o) in row {
            c.values.insert(k.clone(), (v.clone(), o.clone()));
        }
        let mut rest = i % self.per_row.max(1);
        let mut stride = self.per_row;
        for (k, values) in &self.grid {
            stride /= values.len().max(1);
            let (v, o) = values.get(rest / stride.max(1))?;
            rest %= stride.max(1);
            c.values.insert(k.clone(), (v.clone(), o.clone()));
        }
        Some(c)
    }

    /// Every case, in order.
    pub fn iter(&self) -> impl Iterator<Item = Case> + '_ {
        (0..self.len()).filter_map(|i| self.get(i))
    }

    /// Every key a case has, in the order they first appear (case by case, as [`Cases::get`]
    /// orders each case's keys): the same for every case of one row, so one case a row.
    fn keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = Vec::new();
        for r in 0..self.rows.len() {
            for k in self.get(r * self.per_row).iter().flat_map(|c| c.values.keys()) {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        keys
    }
}

/// The spec, checked for its size: its cases made on demand.
#[derive(Debug, Clone)]
pub struct Spec {
    pub path: PathBuf,
    pub fixed: Fixed,
    pub cases: Cases,
    /// The grid's axes (keys), the table's columns or the sample's ranges: what the plots put
    /// on their x axes.
    pub axes: Vec<String>,
    /// Every key any case has, in order (the parameter columns of sweep.csv).
    pub keys: Vec<String>,
}

/// Keys with their lists of values, each spanned.
type Axes = IndexMap<Spanned<String>, Spanned<Vec<Spanned<toml::Value>>>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    base: Option<RawBase>,
    grid: Option<Axes>,
    table: Option<RawTable>,
    sample: Option<RawSample>,
    plots: Option<RawPlots>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBase {
    vehicle: Option<Spanned<String>>,
    strategy: Option<Spanned<String>>,
    cycle: Option<Spanned<String>>,
    machines: Option<Spanned<String>>,
    preset: Option<Spanned<String>>,
    step: Option<Spanned<f64>>,
    stop: Option<Spanned<f64>>,
    output_interval: Option<Spanned<f64>>,
    allow_trace_miss: Option<bool>,
    flexible_shaft: Option<bool>,
    results: Option<bool>,
    set: Option<IndexMap<Spanned<String>, Spanned<toml::Value>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTable {
    file: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    method: Spanned<String>,
    n: Spanned<i64>,
    seed: Option<u64>,
    ranges: Axes,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlots {
    pareto: Option<Spanned<String>>,
}

/// The 1-based line of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes().iter().take(offset).filter(|b| **b == b'\n').count() + 1
}

/// Errors collected while reading: all are reported at once.
#[derive(Default)]
pub struct Errors(pub Vec<String>, Option<i32>);

impl Errors {
    pub fn at(&mut self, o: &Origin, msg: impl std::fmt::Display) {
        let m = format!("{o}: {msg}");
        if !self.0.contains(&m) {
            self.0.push(m);
        }
    }

    /// [`Errors::at`] for a failure of reading a file, its OS error kept: the machine's if
    /// any is, else the first ([`Errors::errno`]).
    pub fn at_os(&mut self, o: &Origin, f: crate::outdir::OsFailure) {
        if !super::machine::is_machines(self.1) && f.errno.is_some() {
            self.1 = f.errno;
        }
        self.at(o, f.message);
    }

    /// The OS error of a file's failure among these errors ([`Errors::at_os`]).
    pub fn errno(&self) -> Option<i32> {
        self.1
    }
    /// All errors, ordered by file and line.
    pub fn into_result(mut self) -> Result<(), String> {
        let line = |m: &str| -> (String, usize) {
            let mut parts = m.splitn(3, ':');
            let file = parts.next().unwrap_or_default().to_owned();
            (file, parts.next().and_then(|l| l.parse().ok()).unwrap_or(0))
        };
        self.0.sort_by_key(|m| line(m));
        if self.0.is_empty() { Ok(()) } else { Err(format!("the sweep spec has {} error(s):\n  {}", self.0.len(), self.0.join("\n  "))) }
    }
}

/// A SplitMix64 generator: small, seeded, the same sequence everywhere.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.unit() * n as f64) as usize % n.max(1)
    }
}

/// `n` points in [0, 1)^dims: Latin hypercube (each dimension's n strata used once) or random.
pub fn unit_sample(method_lhs: bool, n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng(seed);
    let mut points = vec![vec![0.0; dims]; n];
    for d in 0..dims {
        if method_lhs {
            let mut strata: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                strata.swap(i, j);
            }
            for (p, s) in points.iter_mut().zip(strata) {
                p[d] = (s as f64 + rng.unit()) / n as f64;
            }
        } else {
            for p in points.iter_mut() {
                p[d] = rng.unit();
            }
        }
    }
    points
}

/// Reads and expands the spec at `path` (syntax and structure only; `validate`
/// checks the values against the vehicles and their FMUs).
/// A spec of more than `max_cases` cases is refused before it is expanded.
pub fn read(path: &Path, max_cases: u64) -> Result<Spec, String> {
    use std::io::Read as _;
    use std::os::unix::fs::FileTypeExt as _;
    let shown = path.display();
    // a regular file, or a pipe (`hev sweep <(make-spec)`): a device (/dev/zero) or a folder
    // is refused before it is opened, and what is read is bounded
    let meta = std::fs::metadata(path).map_err(|e| format!("{shown}: {e}"))?;
    if !(meta.is_file() || meta.file_type().is_fifo()) {
        return Err(format!("{shown}: not a sweep spec: {} (give the spec's TOML file)", hev_physics::csvfile::kind_of(meta.file_type())));
    }
    let mut bytes = Vec::new();
    let max = hev_physics::csvfile::MAX_TABLE_BYTES;
    std::fs::File::open(path).and_then(|f| f.take(max + 1).read_to_end(&mut bytes)).map_err(|e| format!("{shown}: {e}"))?;
    if bytes.len() as u64 > max {
        return Err(format!("{shown}: more than {max} bytes, more than a sweep spec holds (a long list of cases goes in a [table] file)"));
    }
    let text = hev_physics::csvfile::text_of(bytes, &shown.to_string())?;
    parse(&text, path, max_cases)
}

/// The error of a sweep of `what` (its size, as text), more than `max` cases.
fn too_many(what: &str, max: u64) -> String {
    format!("{what}, more than the limit of {max} cases (--max-cases N raises it)")
}

/// As [`read`], from the spec's text; `path` names it in errors and anchors relative files.
pub fn parse(text: &str, path: &Path, max_cases: u64) -> Result<Spec, String> {
    let file: std::sync::Arc<str> = path.display().to_string().into();
    let raw: RawSpec = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| format!(":{}", line_of(text, s.start))).unwrap_or_default();
        format!("{file}{line}: {}", e.message())
    })?;
    let at = |span: std::ops::Range<usize>| Origin { file: file.clone(), line: line_of(text, span.start) };
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut errors = Errors::default();
    let mut base = Case::default();
    let b = raw.base.unwrap_or(RawBase {
        vehicle: None,
        strategy: None,
        cycle: None,
        machines: None,
        preset: None,
        step: None,
        stop: None,
        output_interval: None,
        allow_trace_miss: None,
        flexible_shaft: None,
        results: None,
        set: None,
    });
    let text_setting = |base: &mut Case, key: &str, v: &Option<Spanned<String>>| {
        if let Some(v) = v {
            base.values.insert(key.into(), (Scalar::Text(v.get_ref().clone()), at(v.span())));
        }
    };
    text_setting(&mut base, "vehicle", &b.vehicle);
    if !base.values.contains_key("vehicle") {
        base.values.insert("vehicle".into(), (Scalar::Text("parallel".into()), Origin { file: file.clone(), line: 1 }));
    }
    text_setting(&mut base, "strategy", &b.strategy);
    text_setting(&mut base, "cycle", &b.cycle);
    if !base.values.contains_key("cycle") {
        base.values.insert("cycle".into(), (Scalar::Text("NEDC".into()), Origin { file: file.clone(), line: 1 }));
    }
    text_setting(&mut base, "machines", &b.machines);
    // (the default machine set is the preset's: given below unless a case has a preset)
    let machines_at = (!base.values.contains_key("machines")).then_some(base.values.len());
    text_setting(&mut base, PRESET, &b.preset);
    match &b.step {
        Some(s) => base.values.insert("step".into(), (Scalar::Float(*s.get_ref()), at(s.span()))),
        None => base.values.insert("step".into(), (Scalar::Float(1e-3), Origin { file: file.clone(), line: 1 })),
    };
    let positive = |errors: &mut Errors, v: &Option<Spanned<f64>>, what: &str| -> Option<f64> {
        let v = v.as_ref()?;
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            errors.at(&at(v.span()), format!("{what} must be a positive number of seconds, not {x}"));
        }
        Some(x)
    };
    let stop = positive(&mut errors, &b.stop, "stop");
    let output_interval = positive(&mut errors, &b.output_interval, "output_interval").unwrap_or(0.1);
    for (k, v) in b.set.iter().flatten() {
        match Scalar::from_toml(v.get_ref()) {
            Some(s) => {
                base.values.insert(k.get_ref().clone(), (s, at(k.span())));
            }
            None => errors.at(&at(v.span()), format!("{}: a value must be a number, a boolean or text", k.get_ref())),
        }
    }
    // The grid first: its size bounds the table's rows and the sample's points.
    let mut grid_axes = Vec::new();
    let mut grid: Vec<(String, Vec<(Scalar, Origin)>)> = Vec::new();
    for (k, vs) in raw.grid.iter().flatten() {
        let mut values = Vec::new();
        for v in vs.get_ref() {
            match Scalar::from_toml(v.get_ref()) {
                Some(s) => values.push((s, at(v.span()))),
                None => errors.at(&at(v.span()), format!("{}: a value must be a number, a boolean or text", k.get_ref())),
            }
        }
        if values.is_empty() {
            errors.at(&at(vs.span()), format!("grid axis {} has no values", k.get_ref()));
        }
        grid_axes.push(k.get_ref().clone());
        grid.push((k.get_ref().clone(), values));
    }
    let grid_cases: u128 = grid.iter().fold(1u128, |a, (_, v)| a.saturating_mul(v.len().max(1) as u128));
    let grid_what = if grid.is_empty() { String::new() } else { format!(" × {grid_cases} cases of the grid") };
    let grid_origin = raw.grid.iter().flatten().next().map_or(Origin { file: file.clone(), line: 1 }, |(k, _)| at(k.span()));
    let mut axes = Vec::new();
    // The rows (table or sample) each combined with the grid.
    let mut rows: Vec<Vec<(String, Scalar, Origin)>> = vec![Vec::new()];
    if raw.table.is_some() && raw.sample.is_some() {
        errors.at(&Origin { file: file.clone(), line: 1 }, "give [table] or [sample], not both (each is combined with [grid])");
    }
    if let Some(t) = &raw.table {
        let csv_path = dir.join(t.file.get_ref());
        let csv_name: std::sync::Arc<str> = csv_path.display().to_string().into();
        match csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(&csv_path) {
            Err(e) => errors.at(&at(t.file.span()), format!("cannot read the table {csv_name}: {e}")),
            Ok(mut r) => {
                // (a second handle, to tell a record's own line after a CRLF line end)
                let raw_file = std::fs::File::open(&csv_path).ok();
                let line_of = |p: &csv::Position| raw_file.as_ref().map_or(p.line(), |f| super::resume::record_start(f, p).0) as usize;
                let header: Vec<String> = r.headers().map(|h| h.iter().map(str::to_owned).collect()).unwrap_or_default();
                // (a key twice: one of its values would be dropped without a word)
                if let Some((i, k)) = header.iter().enumerate().find(|(i, k)| header[..*i].contains(k)) {
                    errors.at(&Origin { file: csv_name.clone(), line: 1 }, format!("column {} of the header, {k}, is column {} again: a case has one value of a key", i + 1, header.iter().position(|h| h == k).map_or(0, |p| p + 1)));
                }
                axes.extend(header.iter().cloned());
                rows.clear();
                let max_rows = u128::from(max_cases) / grid_cases;
                for rec in r.records() {
                    if rows.len() as u128 >= max_rows {
                        errors.at(&at(t.file.span()), too_many(&format!("the table {csv_name} has more than {max_rows} rows{grid_what}"), max_cases));
                        break;
                    }
                    match rec {
                        Err(e) => errors.at(&Origin { file: csv_name.clone(), line: e.position().map_or(0, line_of) }, e),
                        Ok(rec) => {
                            let line = rec.position().map_or(0, line_of);
                            let o = Origin { file: csv_name.clone(), line };
                            rows.push(
                                header
                                    .iter()
                                    .zip(rec.iter())
                                    .filter(|(_, c)| !c.is_empty())
                                    .map(|(h, c)| (h.clone(), Scalar::from_cell(c), o.clone()))
                                    .collect(),
                            );
                        }
                    }
                }
                if rows.is_empty() {
                    errors.at(&at(t.file.span()), format!("the table {csv_name} has no cases"));
                }
            }
        }
    }
    if let Some(s) = &raw.sample {
        let lhs = match s.method.get_ref().as_str() {
            "lhs" | "latin-hypercube" => true,
            "random" => false,
            other => {
                errors.at(&at(s.method.span()), format!("sample method '{other}' is unknown (use lhs or random)"));
                true
            }
        };
        let n = *s.n.get_ref();
        if n < 1 {
            errors.at(&at(s.n.span()), "sample n must be at least 1");
        }
        let cases = (n.max(0) as u128).saturating_mul(grid_cases);
        let n = if cases > u128::from(max_cases) {
            errors.at(&at(s.n.span()), too_many(&format!("sample n = {n}{grid_what}: {cases} cases"), max_cases));
            0
        } else {
            n
        };
        let mut ranges = Vec::new();
        for (k, v) in &s.ranges {
            let o = at(k.span());
            let vals: Vec<Scalar> = v.get_ref().iter().filter_map(|x| Scalar::from_toml(x.get_ref())).collect();
            match vals.as_slice() {
                [lo, hi] if lo.as_f64().is_some() && hi.as_f64().is_some() => {
                    let integer = matches!((lo, hi), (Scalar::Int(_), Scalar::Int(_)));
                    let (a, b) = (lo.as_f64().unwrap_or(0.0), hi.as_f64().unwrap_or(0.0));
                    if a > b {
                        errors.at(&o, format!("{}: the range's low end {a} is above its high end {b}", k.get_ref()));
                    }
                    ranges.push((k.get_ref().clone(), a, b, integer, o));
                }
                _ => errors.at(&o, format!("{}: a range is [low, high] with two numbers", k.get_ref())),
            }
            axes.push(k.get_ref().clone());
        }
        let points = unit_sample(lhs, n.max(0) as usize, ranges.len(), s.seed.unwrap_or(0));
        rows = points
            .iter()
            .map(|p| {
                ranges
                    .iter()
                    .zip(p)
                    .map(|((k, a, b, integer, o), u)| {
                        let v = if *integer {
                            // each integer of [a, b] equally likely
                            Scalar::Int(((a + u * (b - a + 1.0)).floor()).min(*b) as i64)
                        } else {
                            Scalar::Float(a + u * (b - a))
                        };
                        (k.clone(), v, o.clone())
                    })
                    .collect()
            })
            .collect();
    }
    axes.extend(grid_axes);
    if raw.table.is_none() && raw.sample.is_none() && grid_cases > u128::from(max_cases) {
        let sizes: Vec<String> = grid.iter().map(|(_, v)| v.len().to_string()).collect();
        errors.at(&grid_origin, too_many(&format!("the grid's {} = {grid_cases} cases", sizes.join(" × ")), max_cases));
    }
    // the Pareto front's objective: a column of sweep.csv that holds numbers (a parameter's, or
    // a figure of the summary), checked now rather than found missing when the plots are drawn
    let pareto = raw.plots.and_then(|p| p.pareto).map(|p| {
        let name = p.get_ref();
        let figure = super::run::SUMMARY_COLUMNS.iter().find(|(c, _)| c == name).map(|(_, kind)| *kind);
        let is_key = name.contains('.') && (base.values.contains_key(name) || grid.iter().any(|(k, _)| k == name) || rows.iter().flatten().any(|(k, _, _)| k == name));
        use super::run::Cell;
        if !(is_key || matches!(figure, Some(Cell::Number | Cell::OptionalNumber | Cell::WallTime))) {
            let numbers: Vec<&str> = super::run::SUMMARY_COLUMNS.iter().filter(|(_, k)| matches!(k, Cell::Number | Cell::OptionalNumber)).map(|(c, _)| *c).collect();
            errors.at(&at(p.span()), format!("pareto = \"{name}\" is not a column of sweep.csv that holds numbers: a parameter of the spec's cases, or one of {}", numbers.join(", ")));
        }
        name.clone()
    });
    errors.into_result()?;
    let uses_preset = base.values.contains_key(PRESET) || grid.iter().any(|(k, _)| k == PRESET) || rows.iter().flatten().any(|(k, _, _)| k == PRESET);
    if let (Some(at), false) = (machines_at, uses_preset) {
        base.values.shift_insert(at, "machines".into(), (Scalar::Text("sized".into()), Origin { file: file.clone(), line: 1 }));
    }
    // (the grid's size is at most the case limit here, which fits a usize)
    let per_row = usize::try_from(grid_cases).map_err(|_| too_many(&format!("the grid's {grid_cases} cases"), max_cases))?;
    let cases = Cases { base, rows, grid, per_row };
    // the settings first (strategy even where only the vehicle's default gives it), then the
    // parameters in the order they appear
    let mut keys: Vec<String> = SETTINGS.iter().map(|s| s.to_string()).collect();
    for k in cases.keys() {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let fixed = Fixed {
        stop,
        output_interval,
        allow_trace_miss: b.allow_trace_miss.unwrap_or(false),
        flexible_shaft: b.flexible_shaft.unwrap_or(false),
        results: b.results.unwrap_or(false),
        pareto: pareto.unwrap_or_else(|| "speed_error_rms_kmh".into()),
        max_steps: crate::check::MAX_STEPS,
    };
    Ok(Spec { path: path.to_path_buf(), fixed, cases, axes, keys })
}

/// The kind of a key's value: `Value` of the FMU's parameter from a spec's scalar.
pub fn parameter_value(s: &Scalar) -> Value {
    match s {
        Scalar::Int(i) => i32::try_from(*i).map_or(Value::Real(*i as f64), Value::Integer),
        Scalar::Float(x) => Value::Real(*x),
        Scalar::Bool(b) => Value::Boolean(*b),
        Scalar::Text(t) => Value::String(t.clone()),
    }
}

/// A short description of what a scalar is, for errors.
pub fn kind(s: &Scalar) -> &'static str {
    s.kind()
}

#[cfg(test)]
mod tests {
    use super::Rng;

    /// The sample's generator is SplitMix64 (Steele, Lea & Flood 2014; Vigna's reference
    /// splitmix64.c): seeded with 0 it gives 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4,
    /// 0x06c45d188009454f, so a seed means the same sample on every machine and in every
    /// version.
    #[test]
    fn the_generator_is_splitmix64() {
        let mut r = Rng(0);
        assert_eq!([r.next_u64(), r.next_u64(), r.next_u64()], [0xe220_a839_7b1d_cdaf, 0x6e78_9e6a_a1b9_65f4, 0x06c4_5d18_8009_454f]);
    }
}
