//! One vehicle on one cycle, end to end: the system co-simulated, results as CSV, the summary
//! (fuel in l/10 km, distance, SOC, whether the car followed the trace: [`crate::trace`]) and the
//! plots.

use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering, Recorder};
use crate::capability::{Beyond, catch_up_text};
use crate::trace::{self, EnergyAudit, StrandWatch, Stranding};
use crate::outdir::OsFailure;
use crate::vehicle::{Preset, Topology, VehicleConfig};
use hev_physics::cycle::DriveCycle;
use std::fmt::Write as _;
use std::io::Read;
use std::path::{Path, PathBuf};

/// How to simulate.
#[derive(Debug, Clone)]
pub struct SimOptions {
    pub fmu_dir: PathBuf,
    pub step: f64,
    pub ordering: Ordering,
    /// Seconds between recorded rows.
    pub output_interval: f64,
    pub plots: bool,
    /// End the run here instead of at the end of the cycle.
    pub stop_time: Option<f64>,
    /// First-order input extrapolation (see [`cosim::master::Options::extrapolate`]).
    pub extrapolate: bool,
    /// A stranded car ([`crate::trace::StrandWatch`]) does not end the run with an error: the
    /// run goes on to the end and the summary carries the warning.
    pub allow_trace_miss: bool,
    /// The most communication steps the run may take ([`crate::check::MAX_STEPS`] by default).
    pub max_steps: u64,
}

/// Recorded results, in memory: each row's time, and its values one row after another
/// (`names.len()` a row, 8 bytes each: no allocation of its own per row).
#[derive(Debug, Clone, Default)]
pub struct Results {
    pub names: Vec<String>,
    pub time: Vec<f64>,
    values: Vec<f64>,
}

impl Results {
    /// The results of `names` with these rows (each of `names.len()` values) at `time`.
    pub fn from_rows(names: Vec<String>, time: Vec<f64>, rows: &[Vec<f64>]) -> Results {
        let mut r = Results { names, time: Vec::new(), values: Vec::new() };
        for (&t, row) in time.iter().zip(rows) {
            r.push(t, row);
        }
        r
    }

    /// Adds the row `values` (one per name; a row of another length is cut or padded with NaN,
    /// so that every column stays in its place) at `time`.
    pub fn push(&mut self, time: f64, values: &[f64]) {
        let width = self.names.len();
        self.time.push(time);
        self.values.extend(values.iter().copied().chain(std::iter::repeat(f64::NAN)).take(width));
    }

    /// The value of column `column` in row `row`, set to `value` (a row or column that does
    /// not exist is left).
    pub fn set(&mut self, row: usize, column: usize, value: f64) {
        if column < self.names.len()
            && let Some(x) = self.values.get_mut(row * self.names.len() + column)
        {
            *x = value;
        }
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.values.iter().skip(i).step_by(self.names.len()).copied().collect())
    }
    fn last(&self, name: &str) -> Option<f64> {
        self.column(name).and_then(|c| c.last().copied())
    }
    fn first(&self, name: &str) -> Option<f64> {
        self.column(name).and_then(|c| c.first().copied())
    }
    fn series(&self, name: &str, scale: f64) -> Vec<(f64, f64)> {
        self.column(name).map(|c| self.time.iter().copied().zip(c.into_iter().map(|v| v * scale)).collect()).unwrap_or_default()
    }
}

/// Writes CSV, keeps the rows and watches them for stranding.
struct Tee<W: std::io::Write> {
    csv: crate::outdir::Guarded<CsvRecorder<W>>,
    results: Results,
    watch: StrandWatch,
    /// The columns of the vehicle's and the demanded speed.
    speeds: Option<(usize, usize)>,
    /// End the run when the car strands.
    stop_on_strand: bool,
    /// The master's warnings, for the summary.
    warnings: Vec<String>,
}

impl<W: std::io::Write> Recorder for Tee<W> {
    fn header(&mut self, names: &[String]) -> std::io::Result<()> {
        self.results.names = names.to_vec();
        let at = |n: &str| names.iter().position(|x| x == n);
        self.speeds = at(V_VEHICLE).zip(at(V_DEMAND));
        self.csv.header(names)
    }
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        if let Some((v, d)) = self.speeds
            && let (Some(&v), Some(&d)) = (values.get(v), values.get(d))
        {
            self.watch.observe(time, v, d);
        }
        self.csv.row(time, values)?;
        self.results.push(time, values);
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        self.csv.finish()
    }
    fn stop_requested(&self) -> bool {
        self.csv.stop_requested() || (self.stop_on_strand && self.watch.first.is_some())
    }
    /// Every column a vehicle records is there for its summary or its plots
    /// ([`crate::vehicle::VehicleConfig::record`]): a value that is not a finite number ends the
    /// run with an error naming it, rather than a figure computed from it.
    fn feeds_summary(&self, _column: usize) -> bool {
        true
    }
    fn warn(&mut self, message: &str) {
        self.warnings.push(message.to_owned());
        self.csv.warn(message)
    }
}

/// The recorded columns of the vehicle's speed and of the demand [m/s].
const V_VEHICLE: &str = "driveline.v_vehicle";
const V_DEMAND: &str = "controller.v_demand";

/// The figures of one run.
#[derive(Debug, Clone)]
pub struct Summary {
    pub vehicle: String,
    pub strategy: String,
    pub cycle: String,
    /// The distance driven \[km\] (the Driveline's `distance` at the end of the run).
    pub distance_km: f64,
    /// The cycle's distance over the simulated interval, 0 to [`Summary::end_time_s`] \[km\].
    pub cycle_distance_km: f64,
    pub fuel_l: f64,
    /// Fuel per the distance driven [l/10 km].
    pub fuel_l_per_10km: f64,
    /// Fuel per the cycle's distance [l/10 km].
    pub fuel_l_per_10km_cycle: f64,
    pub soc_start: Option<f64>,
    pub soc_end: Option<f64>,
    /// Fuel with the SOC difference compensated (thesis 3.4, series): the pack energy from the
    /// end SOC back to the start costed at the genset's fuel per electrical joule at its
    /// operating point, measured in the run ([`crate::soc_correction`]), per the distance driven.
    pub fuel_l_per_10km_soc_corrected: Option<f64>,
    /// Speed error v_vehicle − v_demand over the recorded points: RMS (SAE J2951's RMSSE) and
    /// maximum magnitude [km/h].
    pub speed_error_rms_kmh: f64,
    pub speed_error_max_kmh: f64,
    /// Time outside the EPA band (±2 mph, ±1 s) \[s\], see [`crate::trace`].
    pub time_outside_band_s: f64,
    /// The Driveline's energy balance.
    pub energy_audit: EnergyAudit,
    /// Where the run ended \[s\], and where it was to end (the cycle's end or `--stop`).
    pub end_time_s: f64,
    pub planned_end_s: f64,
    /// The first stranding, if the car stranded, and the time spent stranded in all \[s\].
    pub stranding: Option<Stranding>,
    pub stranded_s: f64,
    /// The communication step of the run \[s\].
    pub step_s: f64,
    /// The signal that stopped the run at [`Summary::end_time_s`], if one did.
    pub interrupted: Option<String>,
    /// The master's warnings of the run (e.g. an FMU that changed the floating-point
    /// environment), as it gave them.
    pub run_warnings: Vec<String>,
    /// The seconds of the cycle beyond the car ([`crate::capability`]) and the speed error
    /// outside them.
    pub beyond: Beyond,
    /// The vehicle's preset, and what of it an explicit option replaced
    /// ([`VehicleConfig::overridden`]).
    pub preset: Preset,
    pub overridden: Vec<String>,
}

/// The largest communication step the vehicles are validated at \[s\]: their
/// controllers' loops (the genset speed loop at about 30 rad/s, the driver at 5.6 rad/s, the
/// engine's launch speed) and the slipping clutch's lock-up are resolved at 1 ms and agree with
/// the monolithic reference there (`hev reproduce convergence`); above 10 ms the fuel figures
/// move by tens of per cent.
pub const VALIDATED_STEP: f64 = 0.01;

/// A car that has moved less than this \[km\] (1 mm) has not moved: the distance a cycle that
/// stands still asks.
pub const STANDSTILL_DISTANCE_KM: f64 = 1e-6;

impl Summary {
    /// The distance driven against the cycle's, relative ((driven − cycle) / cycle).
    /// Up to a standstill the cycle covers no distance: the car has followed it if it has
    /// not moved either (0, within), and missed it without measure if it has (+∞).
    pub fn distance_difference(&self) -> f64 {
        if self.cycle_distance_km > 0.0 {
            self.distance_km / self.cycle_distance_km - 1.0
        } else if self.distance_km.abs() <= STANDSTILL_DISTANCE_KM {
            0.0
        } else {
            f64::INFINITY
        }
    }

    fn speed_missed(&self) -> bool {
        !trace::within(self.speed_error_max_kmh / 3.6, trace::SPEED_TOLERANCE)
    }

    fn distance_missed(&self) -> bool {
        !trace::within(self.distance_difference(), trace::DISTANCE_TOLERANCE)
    }

    fn audit_failed(&self) -> bool {
        self.energy_audit.residual().is_none_or(|r| !trace::within(r, trace::ENERGY_AUDIT_TOLERANCE))
    }

    /// The tolerances the run exceeded, as short codes: `stranded`, `speed`, `distance`,
    /// `energy_audit` (the audit exceeded or not available).
    pub fn trace_misses(&self) -> Vec<&'static str> {
        let mut m = Vec::new();
        if self.interrupted.is_some() {
            m.push("interrupted");
        }
        if self.stranding.is_some() {
            m.push("stranded");
        }
        if self.speed_missed() {
            m.push("speed");
        }
        if self.distance_missed() {
            m.push("distance");
        }
        if self.audit_failed() {
            m.push("energy_audit");
        }
        m
    }

    /// The car drove the cycle: it never stranded, and its speed and distance are within
    /// FASTSim's tolerances.
    pub fn followed_trace(&self) -> bool {
        self.interrupted.is_none() && self.stranding.is_none() && !self.speed_missed() && !self.distance_missed()
    }

    /// For a table's "followed the trace" column: `yes`, or `no (` the missed tolerances `)`.
    pub fn followed_trace_label(&self) -> String {
        if self.followed_trace() {
            return "yes".into();
        }
        let missed: Vec<&str> = self.trace_misses().into_iter().filter(|m| *m != "energy_audit").collect();
        format!("no ({})", missed.join(", "))
    }

    /// One plain `WARNING:` line per exceeded tolerance.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(sig) = &self.interrupted {
            w.push(crate::outdir::interrupted_warning(sig, self.end_time_s, self.planned_end_s));
        }
        for m in &self.run_warnings {
            w.push(format!("WARNING: the co-simulation: {m}"));
        }
        if self.step_s > VALIDATED_STEP {
            w.push(format!(
                "WARNING: the communication step {} s is above the {} s the vehicles are validated at: their controllers and the clutch's lock-up are not resolved, every figure may be off by tens of per cent (hev reproduce convergence)",
                self.step_s, VALIDATED_STEP
            ));
        }
        if let Some(s) = &self.stranding {
            let ended = if self.end_time_s < self.planned_end_s - 1e-9 {
                format!("; the run ended there, at t = {:.1} s of {:.1} s, and every figure is up to there", self.end_time_s, self.planned_end_s)
            } else {
                String::new()
            };
            w.push(format!(
                "WARNING: the car stranded: it stood still from t = {:.1} s while the cycle demanded motion ({:.1} km/h at t = {:.1} s; {:.1} s stranded in all){ended}",
                s.since_s, s.demand_kmh, s.at_s, self.stranded_s
            ));
        }
        if self.speed_missed() {
            let why = match &self.beyond {
                Beyond::Computed { seconds, speed_error_max_kmh, ranges, catching_up_s, .. } if *seconds > 0.0 => format!(
                    "; the cycle asks more than the car can give in {seconds:.0} s (t = {ranges} s), outside them (and {}) the error reaches {speed_error_max_kmh:.2} km/h{}",
                    catch_up_text(*catching_up_s),
                    if trace::within(speed_error_max_kmh / 3.6, trace::SPEED_TOLERANCE) { ": the misses are the car's limits" } else { ": the car's control misses too" }
                ),
                Beyond::Computed { em_alone: Some(e), .. } => format!(
                    "; nowhere does the cycle ask more than the car can give, but below {:.0} km/h, where the strategy gives the EM alone the demand, it asks more than the EM's {:.1} N·m (k_em × I_motor_max) and the battery give in {:.0} s (t = {} s): the trace gives way there until the ICE joins",
                    e.v_limit_kmh, e.torque_nm, e.seconds, e.ranges
                ),
                Beyond::Computed { .. } => "; nowhere does the cycle ask more than the car can give: the misses are the car's control".to_owned(),
                _ => String::new(),
            };
            w.push(format!(
                "WARNING: the speed error reaches {:.2} km/h, above the tolerance of {:.1} km/h ({} m/s){why}",
                self.speed_error_max_kmh,
                trace::SPEED_TOLERANCE * 3.6,
                trace::SPEED_TOLERANCE
            ));
        }
        if self.distance_missed() && self.cycle_distance_km <= 0.0 {
            w.push(format!(
                "WARNING: the car drove {:.4} km where the cycle covers none up to t = {} s",
                self.distance_km,
                crate::outdir::secs(self.end_time_s)
            ));
        } else if self.distance_missed() {
            w.push(format!(
                "WARNING: the distance driven, {:.4} km, is {:+.2} % off the cycle's {:.4} km (tolerance {} %): the fuel per km is not the cycle's",
                self.distance_km,
                100.0 * self.distance_difference(),
                self.cycle_distance_km,
                100.0 * trace::DISTANCE_TOLERANCE
            ));
        }
        match &self.energy_audit {
            EnergyAudit::Residual { relative, .. } if self.audit_failed() => w.push(format!(
                "WARNING: the Driveline's energy audit leaves {:.3} % of the work in unaccounted (tolerance {} %)",
                100.0 * relative,
                100.0 * trace::ENERGY_AUDIT_TOLERANCE
            )),
            EnergyAudit::NotAvailable(why) => w.push(format!("WARNING: no energy audit: {why}")),
            EnergyAudit::Residual { .. } => {}
        }
        w
    }

    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "vehicle            {}", self.vehicle);
        let _ = writeln!(s, "strategy           {}", self.strategy);
        let _ = writeln!(s, "cycle              {}", self.cycle);
        if self.overridden.is_empty() {
            let _ = writeln!(s, "preset             {}", self.preset.name());
        } else {
            let _ = writeln!(s, "preset             {} (overridden by explicit options: {})", self.preset.name(), self.overridden.join(", "));
        }
        let _ = writeln!(
            s,
            "simulated          0 to {:.1} s{}",
            self.end_time_s,
            if self.end_time_s < self.planned_end_s - 1e-9 { format!(" of {:.1} s (ended early)", self.planned_end_s) } else { String::new() }
        );
        let _ = writeln!(s, "distance, cycle    {:.4} km", self.cycle_distance_km);
        if self.cycle_distance_km > 0.0 {
            let _ = writeln!(s, "distance, driven   {:.4} km ({:+.3} % of the cycle's)", self.distance_km, 100.0 * self.distance_difference());
        } else {
            let _ = writeln!(s, "distance, driven   {:.4} km (the cycle covers none up to here)", self.distance_km);
        }
        let _ = writeln!(s, "fuel               {:.4} l", self.fuel_l);
        let per = |x: f64| if x.is_finite() { format!("{x:.3} l/10 km") } else { "not defined (no distance)".to_owned() };
        let _ = writeln!(
            s,
            "fuel consumption   {} over the distance driven, {} over the cycle's",
            per(self.fuel_l_per_10km),
            per(self.fuel_l_per_10km_cycle)
        );
        if let (Some(a), Some(b)) = (self.soc_start, self.soc_end) {
            let _ = writeln!(s, "SOC start / end    {a:.4} / {b:.4} (difference {:+.4})", b - a);
        }
        match self.fuel_l_per_10km_soc_corrected {
            Some(c) => {
                let _ = writeln!(s, "fuel, SOC-corrected {} (thesis 3.4: the SOC difference costed at the genset's measured fuel per kWh at its operating point)", per(c));
            }
            None if self.vehicle == Topology::Series.name() => {
                let _ = writeln!(s, "fuel, SOC-corrected not computed: no distance driven, or the genset never ran at its operating point (no measured cost)");
            }
            None => {}
        }
        let _ = writeln!(s, "speed error        {:.3} km/h RMS, {:.3} km/h max", self.speed_error_rms_kmh, self.speed_error_max_kmh);
        let _ = writeln!(s, "outside EPA band   {:.1} s (speed beyond the demand's range over t ± 1 s, ± 2 mph)", self.time_outside_band_s);
        match &self.beyond {
            Beyond::Computed { ranges, seconds, speed_error_max_kmh, catching_up_s, .. } => {
                let at = if ranges.is_empty() { String::new() } else { format!(" (t = {ranges} s)") };
                let after = if *seconds > 0.0 { format!(" (and {})", catch_up_text(*catching_up_s)) } else { String::new() };
                let _ = writeln!(s, "beyond the car     {seconds:.0} s of the cycle{at}; speed error outside them{after} {speed_error_max_kmh:.3} km/h max");
            }
            Beyond::NotComputed(why) => {
                let _ = writeln!(s, "beyond the car     not computed: {why}");
            }
            Beyond::NotAvailable => {}
        }
        match &self.energy_audit {
            EnergyAudit::Residual { relative, work_in_j } => {
                let _ = writeln!(s, "energy audit       {relative:.2e} of the Driveline's {:.3} MJ work in unaccounted", work_in_j / 1e6);
            }
            EnergyAudit::NotAvailable(_) => {
                let _ = writeln!(s, "energy audit       not available");
            }
        }
        let _ = writeln!(s, "followed the trace {}", if self.followed_trace() { "yes" } else { "no" });
        for w in self.warnings() {
            let _ = writeln!(s, "{w}");
        }
        s
    }

    /// The CSV header: the first eleven columns as before the trace-miss figures, then those.
    pub fn csv_header() -> &'static str {
        "vehicle,strategy,cycle,distance_km,fuel_l,fuel_l_per_10km,soc_start,soc_end,fuel_l_per_10km_soc_corrected,speed_error_rms_kmh,speed_error_max_kmh,\
         cycle_distance_km,distance_difference_pct,fuel_l_per_10km_cycle,time_outside_band_s,energy_audit_residual,end_time_s,planned_end_s,\
         stranded_at_s,stranded_s,followed_trace,trace_miss,beyond_car_s,speed_error_max_within_car_kmh"
    }

    /// The row's cells, one per column of [`Summary::csv_header`], as text.
    pub fn csv_cells(&self) -> Vec<String> {
        let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
        vec![
            self.vehicle.clone(),
            self.strategy.clone(),
            self.cycle.clone(),
            self.distance_km.to_string(),
            self.fuel_l.to_string(),
            self.fuel_l_per_10km.to_string(),
            o(self.soc_start),
            o(self.soc_end),
            o(self.fuel_l_per_10km_soc_corrected),
            self.speed_error_rms_kmh.to_string(),
            self.speed_error_max_kmh.to_string(),
            self.cycle_distance_km.to_string(),
            (100.0 * self.distance_difference()).to_string(),
            self.fuel_l_per_10km_cycle.to_string(),
            self.time_outside_band_s.to_string(),
            self.energy_audit.residual().map(|r| format!("{r:e}")).unwrap_or_default(),
            self.end_time_s.to_string(),
            self.planned_end_s.to_string(),
            o(self.stranding.map(|s| s.at_s)),
            self.stranded_s.to_string(),
            self.followed_trace().to_string(),
            self.trace_misses().join(";"),
            match &self.beyond {
                Beyond::Computed { seconds, .. } => seconds.to_string(),
                _ => String::new(),
            },
            match &self.beyond {
                Beyond::Computed { speed_error_max_kmh, .. } => speed_error_max_kmh.to_string(),
                _ => String::new(),
            },
        ]
    }

    /// The row as CSV (no line end), through the `csv` crate: a cycle file's path with a comma
    /// or a quote is quoted (RFC 4180).
    pub fn csv_row(&self) -> String {
        csv_line(&self.csv_cells())
    }
}

/// summary.csv's header: [`Summary::csv_header`]'s columns, then the preset and what of it was
/// overridden (sweep.csv and chapter3.csv keep the summary's own columns).
pub fn summary_csv_header() -> String {
    format!("{},preset,overridden", Summary::csv_header())
}

/// summary.csv: [`summary_csv_header`] and the run's row (the overridden names `;`-separated).
pub fn summary_csv(s: &Summary) -> String {
    let mut cells = s.csv_cells();
    cells.extend([s.preset.name().to_owned(), s.overridden.join(";")]);
    format!("{}\n{}\n", summary_csv_header(), csv_line(&cells))
}

/// One CSV line (no line end) of `cells`, quoted where RFC 4180 needs it.
pub fn csv_line<S: AsRef<[u8]>>(cells: &[S]) -> String {
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    // (writing into memory cannot fail)
    let _ = w.write_record(cells);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(bytes.strip_suffix(b"\n").unwrap_or(&bytes)).into_owned()
}

pub use crate::outdir::write_atomic;

/// The file a `--cycle` names, if it names one (an absolute path, a path with a folder, or a
/// `.csv`); otherwise it is a shipped cycle's name.
pub fn cycle_file(cycle: &str) -> Option<&Path> {
    let p = Path::new(cycle);
    (p.is_absolute() || cycle.contains('/') || cycle.ends_with(".csv")).then_some(p)
}

/// A `--cycle` as the Controller FMU takes it: a file relative to the current folder made
/// absolute (the FMU reads a shipped name or an absolute path), anything else as it is.
pub fn cycle_for_fmu(cycle: &str) -> Result<String, String> {
    match cycle_file(cycle) {
        Some(p) if p.is_relative() => {
            let abs = std::env::current_dir().map_err(|e| format!("--cycle {cycle}: the current folder: {e}"))?.join(p);
            abs.to_str().map(str::to_owned).ok_or_else(|| format!("--cycle {}: the path is not valid UTF-8", abs.display()))
        }
        _ => Ok(cycle.to_owned()),
    }
}

/// The drive cycle, read from the Controller FMU's own resources (shipped names) or the user's
/// file: the same data the Controller uses.
pub fn load_cycle(fmu_dir: &Path, cycle: &str) -> Result<DriveCycle, OsFailure> {
    if let Some(p) = cycle_file(cycle) {
        let text = hev_physics::csvfile::read_text(p, "the drive cycle").map_err(crate::outdir::file_failure)?;
        return Ok(DriveCycle::from_csv(&text, &p.display().to_string())?);
    }
    let fmu = fmu_dir.join("Controller.fmu");
    let (file, _) = hev_physics::csvfile::open_regular(&fmu).map_err(|e| {
        let message = match std::fs::symlink_metadata(&fmu) {
            Ok(_) => format!("{}: {e}", fmu.display()),
            Err(_) => format!("{}: {e} (run build-fmu first)", fmu.display()),
        };
        OsFailure { message, errno: e.errno }
    })?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let entry = format!("resources/{cycle}.csv");
    let mut bytes = Vec::new();
    let known: Vec<String> = zip
        .file_names()
        .filter_map(|n| n.strip_prefix("resources/").and_then(|n| n.strip_suffix(".csv")).map(str::to_owned))
        .collect();
    zip.by_name(&entry)
        .map_err(|_| format!("unknown cycle '{cycle}': shipped cycles are {}; or give a path to a time_s,speed_kmh CSV", known.join(", ")))?
        .take(hev_physics::csvfile::MAX_TABLE_BYTES)
        .read_to_end(&mut bytes)
        .map_err(|e| OsFailure::io(format!("{}/{entry}: {e}", fmu.display()), &e))?;
    let text = hev_physics::csvfile::text_of(bytes, &format!("{}/{entry}", fmu.display()))?;
    Ok(DriveCycle::from_csv(&text, cycle)?)
}

/// Simulates `cfg`, writes `results.csv`, `summary.txt`, `summary.csv` and the plots to `out`.
///
/// A car that strands ([`crate::trace::StrandWatch`]) ends the run there with an error naming the
/// time, after `results.csv` (complete up to that row), the summary (with the stranding) and the
/// plots are written; with [`SimOptions::allow_trace_miss`] the run goes on and the summary
/// carries the warning.
pub fn simulate(cfg: &VehicleConfig, opts: &SimOptions, out: &Path, progress: &mut dyn FnMut(u64, u64)) -> Result<(Summary, Results), String> {
    let plan = plan(cfg, opts)?;
    for w in &plan.warnings {
        eprintln!("hev: warning: {w}");
    }
    let Plan { cycle, stop, steps, every, mut descriptions, .. } = plan;
    let _lock = crate::outdir::lock(out)?;
    let system = cfg.system();
    let paths: Vec<PathBuf> = system
        .components
        .iter()
        .map(|c| opts.fmu_dir.join(Path::new(&c.source).file_name().unwrap_or_default()))
        .collect();
    for p in &paths {
        if !p.is_file() {
            return Err(format!("{} is missing: run `cargo run --release -p build-fmu` first", p.display()));
        }
    }
    // (the descriptions the checks read, not parsed again where the archives still hold them)
    let loaded = Loaded::open_known(&paths, &paths, &mut |p| descriptions.remove(p)).map_err(|e| e.to_string())?;
    // The vehicle's variables, and every energy output the Driveline has (for the audit).
    let (record, energy) = recorded_with_energy(cfg, &system, &loaded);
    let rows = crate::check::recorded_rows(steps, every);
    crate::check::recorded_rows_fit(rows, record.len(), every as f64 * opts.step, stop, crate::check::available_memory())?;
    let options = Options { start: 0.0, stop, step: opts.step, ordering: opts.ordering, output_every: every, record, extrapolate: opts.extrapolate };
    let csv_path = out.join("results.csv");
    let (partial, file) = crate::outdir::Partial::create(csv_path.clone())?;
    let mut tee = Tee {
        csv: crate::outdir::Guarded::new(CsvRecorder::new(file)),
        results: Results::default(),
        watch: StrandWatch::default(),
        speeds: None,
        stop_on_strand: !opts.allow_trace_miss,
        warnings: Vec::new(),
    };
    let run = to_the_end(&system, master::run(&system, &loaded, &options, &mut tee, progress));
    partial.settle(&mut tee.csv, run, " and the summary", Some(&STALE))?;
    if tee.speeds.is_none() {
        return Err(format!("the results have no {V_VEHICLE} or {V_DEMAND}: cannot tell whether the car followed the cycle"));
    }
    let (results, watch) = (tee.results, tee.watch);
    let mut summary = summarize(cfg, &cycle, &results, &watch, stop, &energy)?;
    summary.step_s = opts.step;
    summary.interrupted = crate::outdir::interrupted().map(crate::outdir::signal_name);
    summary.run_warnings = tee.warnings;
    // results.csv is this run's from here: a file that cannot be written (a disk that filled
    // meanwhile) leaves none of an earlier run's summary or plots beside it
    write_atomic(&out.join("summary.txt"), &summary.text()).map_err(|e| unwritten(out, &csv_path, e.into(), &STALE, "no summary and no plots"))?;
    write_atomic(&out.join("summary.csv"), &summary_csv(&summary)).map_err(|e| unwritten(out, &csv_path, e.into(), &STALE[1..], "summary.txt, no summary.csv and no plots"))?;
    if opts.plots && summary.interrupted.is_none() {
        plots(cfg, &results, out).map_err(|e| unwritten(out, &csv_path, e, &PLOTS, "its summary, no plots"))?;
    } else {
        crate::outdir::remove_stale(out, &PLOTS);
    }
    if let Some(sig) = &summary.interrupted {
        return Err(format!(
            "interrupted by {sig} at t = {} s: {} has the complete rows up to there, {} says so",
            crate::outdir::secs(summary.end_time_s),
            csv_path.display(),
            out.join("summary.txt").display()
        ));
    }
    if let (Some(s), false) = (summary.stranding, opts.allow_trace_miss) {
        return Err(format!(
            "the car stands still at t = {:.1} s while the cycle demands {:.0} km/h (since t = {:.1} s, {} s or more: stranded); \
             results up to there are in {}, the summary in {} (--allow-trace-miss lets the run go on)",
            s.at_s,
            s.demand_kmh,
            s.since_s,
            trace::STRAND_SECONDS,
            csv_path.display(),
            out.join("summary.txt").display()
        ));
    }
    Ok((summary, results))
}

/// The error `e` of a file of the run that could not be written after `csv`, this run's
/// results, was: the earlier run's files `stale` that are left are removed (they describe
/// another run), and the message says what `csv` is with (`with`: "no summary", …).
pub fn unwritten(out: &Path, csv: &Path, e: String, stale: &[&str], with: &str) -> String {
    crate::outdir::remove_stale(out, stale);
    // (the writer's "… is as before" is no longer so: the earlier file is removed)
    let before = stale.iter().find_map(|n| e.strip_suffix(&format!("; {} is as before", out.join(n).display())));
    format!("{}; {} holds this run's rows, with {with} (those of an earlier run removed: they described another run)", before.unwrap_or(&e), csv.display())
}

/// What [`plan`] found a run to be.
pub struct Plan {
    pub cycle: DriveCycle,
    /// The run's end \[s\] (a whole number of steps) and its number of steps.
    pub stop: f64,
    pub steps: u64,
    /// A row every so many steps.
    pub every: u64,
    /// What the user should know (the step coarser than the cycle or the controller's sample).
    pub warnings: Vec<String>,
    /// Each FMU's model description as the checks read it (its text and the text parsed), by
    /// the FMU's path.
    pub descriptions: std::collections::HashMap<PathBuf, (String, cosim::ModelDescription)>,
}

/// Checks everything `cfg` and `opts` give before any work ([`crate::check`]): the strategy
/// against the vehicle, every `--set` against the vehicle's FMUs, the step, the stop time and
/// the output interval, the number of steps; reads the cycle.
pub fn plan(cfg: &VehicleConfig, opts: &SimOptions) -> Result<Plan, String> {
    use crate::check;
    check::strategy_fits(cfg.topology, &cfg.strategy)?;
    numbers(opts)?;
    let cycle = load_cycle(&opts.fmu_dir, &cfg.cycle)?;
    let mut mds = std::collections::HashMap::new();
    let mut descriptions = std::collections::HashMap::new();
    for c in cfg.system().components {
        if !mds.contains_key(&c.source) {
            let path = opts.fmu_dir.join(Path::new(&c.source).file_name().unwrap_or_default());
            let (text, md) = check::description_of(&path)?;
            mds.insert(c.source.clone(), md.clone());
            descriptions.insert(path, (text, md));
        }
    }
    check::overrides(cfg, &mds)?;
    let Timing { stop, steps, every, warnings } = timing(cfg, opts, &cycle)?;
    Ok(Plan { cycle, stop, steps, every, warnings, descriptions })
}

/// The step, the stop time and the output interval each on its own: finite and positive, the
/// interval a whole number of steps; gives the step and a row every so many steps.
fn numbers(opts: &SimOptions) -> Result<(f64, u64), String> {
    use crate::check;
    let step = check::positive("--step", opts.step)?;
    if let Some(s) = opts.stop_time {
        check::positive("--stop", s)?;
    }
    Ok((step, check::output_every(opts.output_interval, step, "--step")?))
}

/// What [`timing`] found a run's time axis to be.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// The run's end \[s\] (a whole number of steps) and its number of steps.
    pub stop: f64,
    pub steps: u64,
    /// A row every so many steps.
    pub every: u64,
    /// What the user should know (the step coarser than the cycle or the controller's sample).
    pub warnings: Vec<String>,
}

/// The time axis of a run of `cfg` on `cycle` with `opts`' step, stop time, output interval and
/// most steps, checked as [`plan`] checks it (every way of running a vehicle calls this: `hev
/// simulate`, `hev sweep`, `hev sweep-case`): the numbers ([`crate::check`]), the run's end a
/// whole number of steps, at most `opts.max_steps` of them; and the warnings of a step coarser
/// than the cycle's resolution or the Controller's split period.
pub fn timing(cfg: &VehicleConfig, opts: &SimOptions, cycle: &DriveCycle) -> Result<Timing, String> {
    let (step, every) = numbers(opts)?;
    let (end, what) = match opts.stop_time {
        Some(s) if s < cycle.end_time() => (s, format!("--stop {} s", crate::check::number(s))),
        _ => (cycle.end_time(), format!("the cycle's {} s", crate::check::number(cycle.end_time()))),
    };
    let steps = crate::check::whole_steps(&what, end, step, "--step", opts.max_steps)?;
    let mut warnings = Vec::new();
    if step > cycle.resolution() {
        warnings.push(format!("--step {step} s is coarser than the cycle's resolution of {} s: the demand is sampled, not followed", cycle.resolution()));
    }
    let policy = hev_physics::controller::Strategy::from_name(&cfg.strategy).is_ok_and(|s| s.uses_policy());
    let split_period = cfg
        .overrides
        .iter()
        .find(|(c, n, _)| c == "controller" && n == "split_period")
        .and_then(|(_, _, v)| match v {
            cosim::ssp::Value::Real(x) => Some(*x),
            cosim::ssp::Value::Integer(i) => Some(f64::from(*i)),
            _ => None,
        })
        .unwrap_or(1.0);
    if policy && step > split_period {
        warnings.push(format!("--step {step} s is coarser than the Controller's split_period of {split_period} s: the {} policy is evaluated once per step", cfg.strategy));
    }
    Ok(Timing { stop: steps as f64 * step, steps, every, warnings })
}

/// A vehicle's run that an FMU ended before the stop (fmi2Discard with fmi2Terminated, FMI
/// 3.0's terminateSimulation) has no summary to give: an error, in `simulate` and in a sweep
/// alike (a sweep's row was "ok" with figures over the part run).
pub fn to_the_end(system: &cosim::ssp::System, run: Result<master::RunStats, cosim::Error>) -> Result<master::RunStats, cosim::Error> {
    run.and_then(|stats| match stats.ended_early {
        Some(end) => Err(cosim::Error::Usage { instance: system.name.clone(), message: format!("{end}, before the end of the cycle") }),
        None => Ok(stats),
    })
}

/// The plots a run writes, and every file besides results.csv (removed when a run leaves
/// results without them, so that none describes other results: `reference` and `run`, which
/// write fewer files into an --out, remove them too).
const PLOTS: [&str; 2] = ["traces.png", "operating_points.png"];
pub const STALE: [&str; 4] = ["summary.txt", "summary.csv", "traces.png", "operating_points.png"];

/// The variables a run of `cfg` records: the vehicle's own, and every energy output of the
/// Driveline (the audit's terms, also returned by name).
pub fn recorded_with_energy(cfg: &VehicleConfig, system: &cosim::ssp::System, loaded: &Loaded) -> (Vec<String>, Vec<String>) {
    let mut record = cfg.record();
    let driveline = system.components.iter().position(|c| c.name == DRIVELINE).and_then(|i| loaded.fmu(i));
    let energy: Vec<String> = driveline
        .map(|f| {
            f.model_description()
                .variables()
                .iter()
                .filter(|v| v.causality == fmi_model_description::Causality::Output && v.name.starts_with("E_"))
                .map(|v| v.name.clone())
                .collect()
        })
        .unwrap_or_default();
    for e in &energy {
        let name = format!("{DRIVELINE}.{e}");
        if !record.contains(&name) {
            record.push(name);
        }
    }
    (record, energy)
}

/// The component whose energy outputs the audit reads.
const DRIVELINE: &str = "driveline";

/// The summary of the recorded run `r`, planned to end at `planned_end` \[s\]; `energy` are the
/// Driveline's energy outputs (recorded as `driveline.<name>`).
pub fn summarize(cfg: &VehicleConfig, cycle: &DriveCycle, r: &Results, watch: &StrandWatch, planned_end: f64, energy: &[String]) -> Result<Summary, String> {
    let need = |n: &str| r.last(n).ok_or_else(|| format!("the results have no column {n}"));
    let distance_m = need("driveline.distance")?;
    let fuel_l = need("engine.fuel_volume")?;
    let v = r.column(V_VEHICLE).ok_or_else(|| format!("the results have no column {V_VEHICLE}"))?;
    let vd = r.column(V_DEMAND).ok_or_else(|| format!("the results have no column {V_DEMAND}"))?;
    let (rms, max) = trace::speed_error(&v, &vd);
    let end_time = r.time.last().copied().unwrap_or(0.0);
    let cycle_distance_m = trace::distance_until(cycle.points(), end_time);
    let mut terms = Vec::new();
    for e in energy {
        let name = format!("{DRIVELINE}.{e}");
        if let (Some(a), Some(b)) = (r.first(&name), r.last(&name)) {
            terms.push((e.clone(), a, b));
        }
    }
    let energy_audit = if energy.is_empty() {
        EnergyAudit::NotAvailable(format!("the system has no component '{DRIVELINE}' with energy outputs"))
    } else {
        trace::energy_audit(&terms)
    };
    let (soc_start, soc_end) = (r.first("battery.SOC"), r.last("battery.SOC"));
    let per10 = |fuel: f64, d: f64| if d > 0.0 { fuel / (d / 1e4) } else { f64::NAN };
    // As the thesis (3.4): the series vehicle's figure is corrected to its start SOC. (For the
    // parallel hybrids, whose ICE also drives, the genset's cost is no basis for it: their SOC
    // difference is reported beside the fuel, and SAE J1711's regression balances them.)
    let corrected = match (cfg.topology, soc_start, soc_end) {
        (Topology::Series, Some(a), Some(b)) if distance_m > 0.0 => crate::soc_correction::corrected_fuel(cfg, r, fuel_l, a, b)?.map(|f| per10(f, distance_m)),
        _ => None,
    };
    Ok(Summary {
        vehicle: cfg.topology.name().into(),
        strategy: cfg.strategy.clone(),
        cycle: cycle.name.clone(),
        distance_km: distance_m / 1000.0,
        cycle_distance_km: cycle_distance_m / 1000.0,
        fuel_l,
        fuel_l_per_10km: per10(fuel_l, distance_m),
        fuel_l_per_10km_cycle: per10(fuel_l, cycle_distance_m),
        soc_start,
        soc_end,
        fuel_l_per_10km_soc_corrected: corrected,
        speed_error_rms_kmh: rms * 3.6,
        speed_error_max_kmh: max * 3.6,
        time_outside_band_s: trace::time_outside_band(&r.time, &v, &vd),
        beyond: Beyond::of_run(cfg, &cycle.points().collect::<Vec<_>>(), end_time, &r.time, &v, &vd),
        energy_audit,
        end_time_s: end_time,
        planned_end_s: planned_end,
        stranding: watch.first,
        stranded_s: watch.stranded_s(),
        step_s: f64::NAN,
        interrupted: None,
        run_warnings: Vec::new(),
        preset: cfg.preset,
        overridden: cfg.overridden(),
    })
}

fn plots(cfg: &VehicleConfig, r: &Results, out: &Path) -> Result<(), String> {
    use crate::plot::{Series, operating_points, panels};
    let title = format!("{} vehicle, {} strategy", cfg.topology.name(), cfg.strategy);
    let mut p = vec![(
        "speed [km/h]",
        vec![
            Series { name: "demanded", points: r.series("controller.v_demand", 3.6) },
            Series { name: "vehicle", points: r.series("driveline.v_vehicle", 3.6) },
        ],
    )];
    if cfg.topology.has_battery() {
        p.push(("SOC [-]", vec![Series { name: "SOC", points: r.series("battery.SOC", 1.0) }]));
    }
    p.push(("ICE power [kW]", vec![Series { name: "ICE", points: r.series("engine.P_ice", 1e-3) }]));
    if cfg.topology.has_battery() {
        let mut em = vec![Series { name: "EM (mechanical)", points: r.series("em.p_mechanical", 1e-3) }];
        if cfg.topology == Topology::Series {
            em.push(Series { name: "generator (electrical)", points: r.series("generator.p_electric", 1e-3) });
        }
        p.push(("EM power [kW]", em));
    }
    panels(&out.join("traces.png"), &title, "time [s]", &p)?;

    // Operating points over the engine's map (thesis Figs 3.3, 3.11).
    let engine = hev_physics::engine::EngineParameters::with_displacement(cfg.topology.displacement_l() * 1e-3);
    let speeds = hev_physics::engine::linspace(800.0, 6000.0, 27);
    let full: Vec<(f64, f64)> = hev_physics::engine::full_load_curve(&engine, &speeds.iter().map(|n| n * std::f64::consts::PI / 30.0).collect::<Vec<_>>())
        .iter()
        .map(|p| (p.omega * 30.0 / std::f64::consts::PI, p.torque))
        .collect();
    let mut map = Vec::new();
    let t_max = full.iter().map(|p| p.1).fold(0.0, f64::max);
    for &n in &speeds {
        for k in 1..=24 {
            let torque = t_max * k as f64 / 24.0;
            if let Some(op) = hev_physics::engine::steady_state_for_torque(&engine, n * std::f64::consts::PI / 30.0, torque, 1.0) {
                map.push((n, torque, op.eta_brake));
            }
        }
    }
    let (w, t, on) = (r.column("driveline.omega_ice").unwrap_or_default(), r.column("engine.T_ice").unwrap_or_default(), r.column("engine.running").unwrap_or_default());
    let points: Vec<(f64, f64)> = w
        .iter()
        .zip(&t)
        .zip(&on)
        .filter(|((_, t), on)| **on > 0.5 && **t > 0.0)
        .map(|((w, t), _)| (w * 30.0 / std::f64::consts::PI, *t))
        .collect();
    operating_points(&out.join("operating_points.png"), &format!("{title}: ICE operating points"), &map, &full, &points)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cycle given as a relative path with a '/' is read from that file, whatever its
    /// extension: it is not looked up among the shipped cycles (here no FMU folder at all).
    #[test]
    fn a_relative_cycle_path_without_csv_is_read_as_a_file() {
        let dir = tempfile::Builder::new().tempdir_in(".").unwrap();
        let name = dir.path().file_name().unwrap().to_string_lossy().into_owned();
        std::fs::write(dir.path().join("mine.txt"), "time_s,speed_kmh\n0,0\n10,36\n").unwrap();
        let c = load_cycle(Path::new("/no/such/fmu/dir"), &format!("{name}/mine.txt")).unwrap();
        assert_eq!((c.name.as_str(), c.end_time(), c.max_speed()), ("mine", 10.0, 10.0));
    }

    /// The Controller gets a relative cycle file as an absolute path (from the current folder),
    /// a shipped name and an absolute path as they are.
    #[test]
    fn a_relative_cycle_file_reaches_the_controller_as_an_absolute_path() {
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(cycle_for_fmu("NEDC").unwrap(), "NEDC");
        assert_eq!(cycle_for_fmu("/abs/c.csv").unwrap(), "/abs/c.csv");
        assert_eq!(cycle_for_fmu("cyc/short.csv").unwrap(), cwd.join("cyc/short.csv").to_str().unwrap());
        assert_eq!(cycle_for_fmu("mine.csv").unwrap(), cwd.join("mine.csv").to_str().unwrap());
    }

    /// A car standing still (0 m/s) while 10 m/s is demanded strands after 5 s of it
    /// (trace.rs's definition): from that row the run is asked to stop, unless trace misses are
    /// allowed (`stop_on_strand` false), and not before.
    #[test]
    fn a_stranded_car_stops_the_run_unless_trace_misses_are_allowed() {
        for stop_on_strand in [true, false] {
            let mut tee = Tee { csv: crate::outdir::Guarded::new(CsvRecorder::new(Vec::new())), results: Results::default(), watch: StrandWatch::default(), speeds: None, stop_on_strand, warnings: Vec::new() };
            tee.header(&[V_VEHICLE.to_owned(), V_DEMAND.to_owned()]).unwrap();
            for t in 0..5 {
                tee.row(f64::from(t), &[0.0, 10.0]).unwrap();
                assert!(!tee.stop_requested(), "t = {t} s");
            }
            tee.row(5.0, &[0.0, 10.0]).unwrap();
            assert_eq!(tee.stop_requested(), stop_on_strand);
        }
    }

    /// A run that followed the trace: 1 km of a 1 km cycle, speed error 3 km/h at most.
    fn followed() -> Summary {
        Summary {
            vehicle: "parallel".into(),
            strategy: "excluding".into(),
            cycle: "test".into(),
            distance_km: 1.0005,
            cycle_distance_km: 1.0,
            fuel_l: 0.05,
            fuel_l_per_10km: 0.05 / 1.0005 * 10.0,
            fuel_l_per_10km_cycle: 0.5,
            soc_start: Some(0.6),
            soc_end: Some(0.59),
            fuel_l_per_10km_soc_corrected: None,
            speed_error_rms_kmh: 1.0,
            speed_error_max_kmh: 3.0,
            time_outside_band_s: 0.0,
            energy_audit: EnergyAudit::Residual { relative: 1e-12, work_in_j: 1e6 },
            end_time_s: 100.0,
            planned_end_s: 100.0,
            stranding: None,
            stranded_s: 0.0,
            step_s: 1e-3,
            interrupted: None,
            run_warnings: Vec::new(),
            beyond: Beyond::NotAvailable,
            preset: Preset::Sized,
            overridden: Vec::new(),
        }
    }

    /// The summary's start and end values (SOC, the energy accounts) are the first and the
    /// last recorded rows of their column; a column not recorded has none.
    #[test]
    fn the_first_and_last_values_are_the_first_and_last_rows() {
        let r = Results::from_rows(
            vec!["battery.SOC".into(), "driveline.E_road".into()],
            vec![0.0, 0.5, 1.0],
            &[vec![0.6, 0.0], vec![0.59, 12.5], vec![0.585, 30.0]],
        );
        assert_eq!((r.first("battery.SOC"), r.last("battery.SOC")), (Some(0.6), Some(0.585)));
        assert_eq!((r.first("driveline.E_road"), r.last("driveline.E_road")), (Some(0.0), Some(30.0)));
        assert_eq!((r.first("engine.fuel_volume"), r.last("engine.fuel_volume")), (None, None));
    }

    /// A stranded car's warning says the run ended at the stranding only where it did: a run
    /// that went on to its planned end (allow_trace_miss) does not say so.
    #[test]
    fn the_stranding_warning_says_where_the_run_ended_only_if_it_ended_early() {
        let stranded = |end: f64| Summary {
            stranding: Some(crate::trace::Stranding { since_s: 40.0, at_s: 45.0, demand_kmh: 30.0 }),
            stranded_s: 5.0,
            end_time_s: end,
            ..followed()
        };
        let text = |s: &Summary| s.warnings().into_iter().find(|w| w.contains("stranded")).unwrap();
        let early = text(&stranded(45.0));
        assert!(early.contains("the run ended there, at t = 45.0 s of 100.0 s"), "{early}");
        let full = text(&stranded(100.0));
        assert!(!full.contains("ended there"), "{full}");
    }

    #[test]
    fn a_run_within_every_tolerance_has_no_warning() {
        let s = followed();
        assert!(s.followed_trace() && s.warnings().is_empty(), "{:?}", s.warnings());
        assert!(!s.text().contains("WARNING"));
        assert!(s.text().contains("followed the trace yes"));
        assert_eq!(s.followed_trace_label(), "yes");
    }

    #[test]
    fn each_exceeded_tolerance_gives_one_warning() {
        // the speed error just above 1 m/s
        let s = Summary { speed_error_max_kmh: 3.61, ..followed() };
        assert_eq!(s.warnings().len(), 1);
        assert!(s.warnings()[0].starts_with("WARNING: the speed error reaches 3.61 km/h"), "{:?}", s.warnings());
        assert_eq!(s.trace_misses(), ["speed"]);
        assert!(!s.followed_trace());
        // the distance 0.11 % short
        let s = Summary { distance_km: 0.9989, ..followed() };
        assert_eq!(s.trace_misses(), ["distance"]);
        assert!(s.warnings()[0].contains("-0.11 %"), "{:?}", s.warnings());
        // the energy audit: exceeded, or not available; neither is a trace miss
        let s = Summary { energy_audit: EnergyAudit::Residual { relative: -0.0021, work_in_j: 1e6 }, ..followed() };
        assert_eq!(s.trace_misses(), ["energy_audit"]);
        assert!(s.followed_trace() && s.warnings()[0].contains("-0.210 %"), "{:?}", s.warnings());
        let s = Summary { energy_audit: EnergyAudit::NotAvailable("because".into()), ..followed() };
        assert_eq!(s.warnings(), ["WARNING: no energy audit: because"]);
        // stranded, and the run ended there
        let st = Stranding { since_s: 40.0, at_s: 45.0, demand_kmh: 32.0 };
        let s = Summary { stranding: Some(st), stranded_s: 5.0, end_time_s: 45.0, ..followed() };
        assert_eq!(s.trace_misses(), ["stranded"]);
        assert_eq!(s.followed_trace_label(), "no (stranded)");
        assert!(s.warnings()[0].contains("t = 40.0 s") && s.warnings()[0].contains("ended there"), "{:?}", s.warnings());
        assert!(s.text().contains("of 100.0 s (ended early)"));
        // a cycle that stands still (hev simulate --stop 5 on NEDC): a car that has not moved
        // followed it (no "NaN % off"); one that moved missed it, and the warning says so
        let s = Summary { cycle_distance_km: 0.0, distance_km: 0.0, ..followed() };
        assert!(s.trace_misses().is_empty() && s.followed_trace(), "{:?}", s.trace_misses());
        assert!(s.text().contains("the cycle covers none up to here") && !s.text().contains("NaN"), "{}", s.text());
        let s = Summary { cycle_distance_km: 0.0, ..followed() };
        assert_eq!(s.trace_misses(), ["distance"]);
        assert!(s.warnings()[0].contains("drove 1.0005 km where the cycle covers none up to t = 100 s"), "{:?}", s.warnings());
    }

    #[test]
    fn the_csv_keeps_its_old_columns_first_and_one_value_per_column() {
        let old = "vehicle,strategy,cycle,distance_km,fuel_l,fuel_l_per_10km,soc_start,soc_end,fuel_l_per_10km_soc_corrected,speed_error_rms_kmh,speed_error_max_kmh";
        assert!(Summary::csv_header().starts_with(&format!("{old},")));
        let header: Vec<&str> = Summary::csv_header().split(',').collect();
        assert!(header.iter().all(|h| !h.is_empty() && !h.contains(char::is_whitespace)), "{header:?}");
        let st = Stranding { since_s: 40.0, at_s: 45.0, demand_kmh: 32.0 };
        let s = Summary { stranding: Some(st), speed_error_max_kmh: 20.0, ..followed() };
        let row = s.csv_row();
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{row}");
        let at = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()];
        assert_eq!(at("followed_trace"), "false");
        assert_eq!(at("trace_miss"), "stranded;speed");
        assert_eq!(at("stranded_at_s"), "45");
        assert_eq!(at("distance_difference_pct").parse::<f64>().unwrap(), 100.0 * (1.0005 / 1.0 - 1.0));
    }

    /// A cycle file's path with a comma and a quote: quoted in summary.csv (RFC 4180), read back
    /// as it was by a CSV reader, every other cell in its column.
    #[test]
    fn a_cycle_path_with_a_comma_keeps_the_columns() {
        let s = Summary { cycle: "/data/run 1,\"hot\".csv".into(), ..followed() };
        let text = format!("{}\n{}\n", Summary::csv_header(), s.csv_row());
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let header = r.headers().unwrap().clone();
        let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].len(), header.len());
        let at = |name: &str| rows[0][header.iter().position(|h| h == name).unwrap()].to_owned();
        assert_eq!(at("cycle"), "/data/run 1,\"hot\".csv");
        assert_eq!(at("followed_trace"), "true");
    }
}
