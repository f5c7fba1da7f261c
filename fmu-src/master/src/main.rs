//! `hev`: whole-vehicle studies with the project's FMUs.
//!
//! - `hev simulate --vehicle parallel --strategy mixed --cycle NEDC --out DIR`
//! - `hev export-ssp --out DIR`: the thesis's vehicles as SSP 1.0 archives (for any SSP tool)
//! - `hev run SYSTEM.ssp --stop T --out DIR`: any SSP system of FMI 2.0 and 3.0 Co-Simulation
//!   FMUs, or one `.fmu` alone
//! - `hev reproduce chapter3 --out DIR`: the thesis's chapter 3 table and figures

use clap::{Parser, Subcommand};
use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
use hev_master::{FmuDirArgs, reproduce};
use cosim::ssp;
use hev_master::study::{self, SimOptions};
use hev_master::vehicle::{Machines, Preset, Topology, VehicleConfig, parse_override};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "hev", version, about = "Co-simulate the HEV FMUs of 'Optimal control of hybrid electric vehicles'", after_help = hev_master::FMU_DIR_RULE)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How the co-simulation steps (shared by `simulate`, `reproduce` and `run`).
#[derive(clap::Args, Clone)]
struct StepArgs {
    /// Communication step, in seconds.
    #[arg(long, default_value_t = 1e-3)]
    step: f64,
    /// jacobi (one pass per step, as fmpy.ssp, libcosim and ecos: every output read at t, every
    /// input set, every FMU steps; direct feedthrough and algebraic loops one step late),
    /// jacobi-iterated (the values exchanged to a fixed point at each step; a loop that does not
    /// settle is an error) or gauss-seidel (sources first, each FMU fed by those stepped before
    /// it; docs/cli.md, "the orderings", says more).
    #[arg(long, default_value = "gauss-seidel")]
    ordering: Ordering,
    /// Seconds between recorded rows of results.csv.
    #[arg(long, default_value_t = 0.1)]
    output_interval: f64,
    /// Extrapolate continuous inputs linearly over each step (first order; with jacobi only
    /// those fed by an output that depends on no input).
    #[arg(long)]
    extrapolate: bool,
    /// Stop before the end of the cycle (or the system's stop time), in seconds.
    #[arg(long)]
    stop: Option<f64>,
    /// The most communication steps a run may take.
    #[arg(long, default_value_t = hev_master::check::MAX_STEPS)]
    max_steps: u64,
}

/// Which vehicle, strategy and cycle (shared by `simulate` and `reference`).
#[derive(clap::Args, Clone)]
struct VehicleArgs {
    /// parallel, series or conventional.
    #[arg(long, default_value = "parallel")]
    vehicle: Topology,
    #[arg(long, help = strategy_help())]
    strategy: Option<String>,
    /// A shipped cycle (NEDC, US06, UDDS, FTP75, HWFET, WLTC3b) or a time_s,speed_kmh CSV file.
    #[arg(long, default_value = "NEDC")]
    cycle: String,
    /// The hybrids' electric machines: sized (from public data) or thesis (the thesis's
    /// Appendix A machine); default: the preset's. Given, it overrides the preset's (the
    /// summary says so).
    #[arg(long)]
    machines: Option<Machines>,
    #[command(flatten)]
    preset: PresetArg,
}

/// The configuration the vehicles start from (shared by `simulate`, `reference`, `export-ssp`
/// and `reproduce`).
#[derive(clap::Args, Clone)]
struct PresetArg {
    /// sized (the project's: sized machines, the Driveline's road load, the CVT on the optimal
    /// operating line; the default) or thesis (Appendix A's machine, the battery's 80 A / 50 A,
    /// the CVT following the step gearbox as the thesis's Fig. 3.10 shows it, C_rr 0.012
    /// calibrated on the conventional car: docs/thesis.md). An explicit --machines or --set
    /// overrides a value of the preset, and the summary says so.
    #[arg(long, default_value = "sized")]
    preset: Preset,
}

impl VehicleArgs {
    fn config(&self) -> Result<VehicleConfig, String> {
        let mut cfg = VehicleConfig::with_preset(self.vehicle, self.preset.preset);
        if let Some(m) = self.machines {
            cfg.machines = m;
        }
        if let Some(s) = &self.strategy {
            cfg.strategy = s.clone();
        }
        cfg.cycle = study::cycle_for_fmu(&self.cycle)?;
        Ok(cfg)
    }
}

#[derive(clap::Args, Clone)]
struct SimArgs {
    #[command(flatten)]
    fmus: FmuDirArgs,
    /// Skip the PNG plots.
    #[arg(long)]
    no_plots: bool,
    #[command(flatten)]
    steps: StepArgs,
}

impl SimArgs {
    fn options(&self) -> Result<SimOptions, String> {
        Ok(SimOptions {
            fmu_dir: self.fmus.dir()?,
            step: self.steps.step,
            ordering: self.steps.ordering,
            output_interval: self.steps.output_interval,
            plots: !self.no_plots,
            stop_time: self.steps.stop,
            extrapolate: self.steps.extrapolate,
            allow_trace_miss: false,
            max_steps: self.steps.max_steps,
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one vehicle on one drive cycle: results.csv, summary.txt/.csv and plots in --out.
    Simulate {
        #[command(flatten)]
        vehicle: VehicleArgs,
        /// Use the flexible drive shaft (eq. 3.1).
        #[arg(long)]
        flexible_shaft: bool,
        /// Parameter overrides, component.parameter=value (repeatable), e.g. controller.v_em_limit=14.44.
        #[arg(long = "set", value_name = "C.P=V")]
        set: Vec<String>,
        /// Go on when the car strands (stands still while the cycle demands motion for 5 s or
        /// more): the run completes, exits 0, and its summary carries the warning. Without it the
        /// run ends there with an error (results so far kept).
        #[arg(long)]
        allow_trace_miss: bool,
        /// Output folder: results.csv, summary.txt, summary.csv and the plots (locked while a
        /// run writes into it).
        #[arg(long, value_parser = hev_master::outdir::absolute)]
        out: PathBuf,
        #[command(flatten)]
        sim: SimArgs,
    },
    /// Write the thesis's three vehicles as SSP 1.0 archives (FMUs included) to --out.
    ExportSsp {
        /// Output folder: parallel.ssp, series.ssp and conventional.ssp.
        #[arg(long, value_parser = hev_master::outdir::absolute)]
        out: PathBuf,
        /// The FMUs packed into each SSP.
        #[command(flatten)]
        fmus: FmuDirArgs,
        /// The Controller's cycle: a shipped cycle's name, or a time_s,speed_kmh CSV file
        /// (written by its absolute path).
        #[arg(long, default_value = "NEDC")]
        cycle: String,
        /// The hybrids' electric machines: sized or thesis (Appendix A); default: the preset's.
        #[arg(long)]
        machines: Option<Machines>,
        #[command(flatten)]
        preset: PresetArg,
    },
    /// Run any SSP 1.0 system of FMI 2.0 and 3.0 Co-Simulation FMUs, or one FMU alone (its
    /// inputs at their start values, over its DefaultExperiment, as fmpy's simulate_fmu);
    /// records every output.
    Run {
        /// The SSP archive (.ssp) to run, or an FMU (.fmu).
        ssp: PathBuf,
        #[command(flatten)]
        steps: StepArgs,
        /// Output folder: results.csv (every component output and the system's outputs).
        #[arg(long, value_parser = hev_master::outdir::absolute)]
        out: PathBuf,
        /// Refuse parameter values that match no connector or variable (SSP 1.0.1 ignores
        /// them; without --strict they are ignored with one warning that lists them).
        #[arg(long)]
        strict: bool,
    },
    /// The monolithic reference (physics called directly, no FMI) of a vehicle on a cycle.
    Reference {
        #[command(flatten)]
        vehicle: VehicleArgs,
        /// The fixed step, in seconds.
        #[arg(long, default_value_t = 1e-4)]
        dt: f64,
        /// Stop before the end of the cycle, in seconds.
        #[arg(long)]
        stop: Option<f64>,
        /// The most steps the run may take.
        #[arg(long, default_value_t = hev_master::check::MAX_STEPS)]
        max_steps: u64,
        /// Parameter overrides, component.parameter=value (repeatable): the parameters the
        /// vehicles set (the machines, the displacement, the series genset's) and the battery's,
        /// controller.v_em_limit, shaft_damping, cvt_stepped, mpc_horizon, ecms_s0, ecms_k_p,
        /// split_schedule, driveline.C_rr;
        /// any other is refused by name.
        #[arg(long = "set", value_name = "C.P=V")]
        set: Vec<String>,
        /// The FMUs (a shipped cycle is read from the Controller.fmu).
        #[command(flatten)]
        fmus: FmuDirArgs,
        /// Write results.csv and summary.txt here (as `simulate` does: locked, atomic).
        #[arg(long, value_parser = hev_master::outdir::absolute)]
        out: Option<PathBuf>,
        /// Seconds between recorded rows of results.csv.
        #[arg(long, default_value_t = 0.1)]
        output_interval: f64,
    },
    /// A design-space sweep from a TOML spec: a grid, a table or a sample of vehicles,
    /// strategies, cycles and parameters, run in parallel into DIR/sweep.csv (resumable) with plots.
    Sweep(hev_master::sweep::cli::SweepArgs),
    /// Run one case of a sweep plan (JSON) and print its sweep.csv row as JSON; with --serve,
    /// case after case from stdin (a Dask worker's long-lived process).
    SweepCase(hev_master::sweep::cli::CaseArgs),
    /// Reproduce an experiment of the thesis: chapter3 (the fuel table and figures, then the
    /// differences from the thesis), chapter4 (Table 4.2, all strategies, the 4.4.4 validation),
    /// differences (that table alone), shaft (Fig. 3.24) or convergence.
    Reproduce {
        /// chapter3 (with the differences table), chapter4 (Table 4.2, all strategies against the
        /// DP optimum, the 4.4.4 validation), differences (the "differences from the thesis" table
        /// alone), shaft or convergence (co-simulation vs the monolithic reference).
        experiment: String,
        /// Output folder: the experiment's tables (.md, .csv), figures and each run's folder.
        #[arg(long, value_parser = hev_master::outdir::absolute)]
        out: PathBuf,
        /// chapter4 only: the cycles of the all-strategies table (shipped names, comma-separated;
        /// default NEDC,US06,UDDS,WLTC3b). Refused by the other experiments.
        #[arg(long, value_delimiter = ',')]
        cycles: Option<Vec<String>>,
        /// chapter4 only: the machine sets of the all-strategies table, side by side (sized,
        /// thesis; comma-separated; default both). Refused by the other experiments (chapter3
        /// always runs both).
        #[arg(long, value_delimiter = ',')]
        machines: Option<Vec<String>>,
        /// chapter4 only: pieces run at once (threads: the DP references, Table 4.2 and the
        /// co-simulated runs; the files and tables are the same for any number). Default: the
        /// machine's available parallelism. Refused by the other experiments (their runs go
        /// one at a time).
        #[arg(long)]
        jobs: Option<usize>,
        /// chapter3: the preset of every car (its values; the hybrids run both machine sets).
        #[command(flatten)]
        preset: PresetArg,
        #[command(flatten)]
        sim: SimArgs,
    },
}

/// The `--strategy` help: the strategies the Controller knows, by the vehicle they fit.
fn strategy_help() -> String {
    let by_vehicle: Vec<String> = Topology::ALL.iter().map(|&t| format!("{}: {}", t.name(), hev_master::check::strategies_listed(t))).collect();
    format!("The control strategy (default: the vehicle's own); {}", by_vehicle.join("; "))
}

/// A cycle as written into an exported SSP: a file path made absolute (the SSP is run from
/// anywhere), a shipped cycle's name as it is. A path with a line break or another control
/// character is refused: an XML reader normalizes it in an attribute (a newline reads as a
/// space, XML 1.0 section 3.3.3), so the SSP would name another file.
fn cycle_for_export(cycle: &str) -> Result<String, String> {
    let Some(p) = study::cycle_file(cycle) else { return Ok(cycle.to_owned()) };
    let abs = p.canonicalize().map_err(|e| format!("cycle {cycle}: {e}"))?;
    let abs = abs.to_str().ok_or_else(|| format!("cycle {}: the path is not valid UTF-8", abs.display()))?;
    if abs.chars().any(char::is_control) {
        return Err(format!("cycle {abs:?}: the path has a line break or another control character, which an SSP (XML) cannot carry: rename the file or a folder"));
    }
    Ok(abs.to_owned())
}

fn progress_bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>28} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(label.to_owned());
    bar
}

/// Runs `f`, its progress (steps done, total) shown on `bar`, which is cleared at the end.
fn drive_bar<T>(bar: &ProgressBar, f: impl FnOnce(&mut dyn FnMut(u64, u64)) -> T) -> T {
    let result = f(&mut |done, total| {
        if done == 1 {
            bar.set_length(total);
        }
        if done % 100 == 0 || done == total {
            bar.set_position(done);
        }
    });
    bar.finish_and_clear();
    result
}

fn run_with_bar<T>(label: &str, f: impl FnOnce(&mut dyn FnMut(u64, u64)) -> T) -> T {
    drive_bar(&progress_bar(label), f)
}

/// As [`run_with_bar`], the bar one of several shown at once (runs on several threads).
fn run_with_bars<T>(bars: &MultiProgress, label: &str, f: impl FnOnce(&mut dyn FnMut(u64, u64)) -> T) -> T {
    let bar = bars.add(progress_bar(label));
    let result = drive_bar(&bar, f);
    bars.remove(&bar);
    result
}

fn main() -> ExitCode {
    // the settings given on the command line (not their defaults) of `reproduce` and
    // `reference`: an experiment refuses one it would not use, and so does a reference
    // without --out its --output-interval (the matches dropped at once, as Cli::parse does:
    // the supervising process below starts its thread under a `ulimit -v` of a few MB)
    let (cli, given) = {
        let matches = <Cli as clap::CommandFactory>::command().get_matches();
        let cli = match <Cli as clap::FromArgMatches>::from_arg_matches(&matches) {
            Ok(cli) => cli,
            Err(e) => e.exit(),
        };
        let given: Vec<String> = matches
            .subcommand()
            .filter(|(name, _)| ["reproduce", "reference"].contains(name))
            .map(|(_, m)| m)
            .map(|m| m.ids().filter(|id| m.value_source(id.as_str()) == Some(clap::parser::ValueSource::CommandLine)).map(|id| id.to_string()).collect())
            .unwrap_or_default();
        (cli, given)
    };
    // The commands that load FMUs run in a supervised child: see hev_master::supervise.
    let supervised = hev_master::supervise::child();
    if matches!(cli.command, Command::Simulate { .. } | Command::Run { .. } | Command::Reproduce { .. })
        && !supervised
        && std::env::var_os(hev_master::supervise::OPT_OUT).is_none()
        && let Some(code) = hev_master::supervise::run_child()
    {
        return code;
    }
    let code = run_main(cli, &given);
    if supervised {
        hev_master::supervise::finished();
    }
    code
}

fn run_main(cli: Cli, given: &[String]) -> ExitCode {
    hev_master::outdir::keep_stdout();
    if let Err(e) = hev_master::outdir::ignore_file_size_signal() {
        eprintln!("hev: error: {e}");
        return ExitCode::FAILURE;
    }
    if matches!(cli.command, Command::Simulate { .. } | Command::Run { .. } | Command::Reproduce { .. } | Command::Reference { .. })
        && let Err(e) = hev_master::outdir::install_signal_handlers()
    {
        eprintln!("hev: error: {e}");
        return ExitCode::FAILURE;
    }
    match run(cli, given) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hev: error: {e}");
            // 128 + the signal, as a shell reports a process the signal ended
            match hev_master::outdir::interrupted() {
                Some(s) => ExitCode::from(u8::try_from(128 + s).unwrap_or(1)),
                None => ExitCode::FAILURE,
            }
        }
    }
}

/// The files besides results.csv that a run into an --out may find there (`simulate`'s summary
/// and plots): removed when a `reference` or a `run` puts its rows in place, so that none of
/// another run is left beside rows it does not describe.
const STALE: &[&str] = &hev_master::study::STALE;

fn run(cli: Cli, given: &[String]) -> Result<(), String> {
    match cli.command {
        Command::Simulate { vehicle: va, flexible_shaft, set, allow_trace_miss, out, sim } => {
            let vehicle = va.vehicle;
            let mut cfg = va.config()?;
            cfg.flexible_shaft = flexible_shaft;
            cfg.overrides = hev_master::check::given_once(set.iter().map(|s| parse_override(s)).collect::<Result<_, _>>()?)?;
            let label = format!("{} {} {}", vehicle.name(), cfg.strategy, cfg.cycle);
            let options = SimOptions { allow_trace_miss, ..sim.options()? };
            let (summary, _) = run_with_bar(&label, |p| study::simulate(&cfg, &options, &out, p))?;
            if let Some(w) = hev_master::outdir::stdout_back() {
                eprintln!("hev: warning: {w}");
            }
            print!("{}", summary.text());
            println!("results in {}", out.display());
            Ok(())
        }
        Command::ExportSsp { out, fmus, cycle, machines, preset } => {
            let fmu_dir = fmus.dir()?;
            let cycle = cycle_for_export(&cycle)?;
            hev_master::outdir::ensure_folder(&out, "--out")?;
            for t in Topology::ALL {
                let mut cfg = VehicleConfig::with_preset(t, preset.preset);
                cfg.cycle = cycle.clone();
                if let Some(m) = machines {
                    cfg.machines = m;
                }
                let c = study::load_cycle(&fmu_dir, &cycle)?;
                let mut system = cfg.system();
                system.stop_time = Some(c.end_time());
                let dest = out.join(format!("{}.ssp", t.name()));
                export(&system, &fmu_dir, &dest)?;
                println!("wrote {}", dest.display());
            }
            Ok(())
        }
        Command::Run { ssp: path, steps, out, strict } => {
            use hev_master::check;
            let StepArgs { step, ordering, output_interval, extrapolate, stop, max_steps } = steps;
            check::positive("--step", step)?;
            if let Some(s) = stop {
                check::positive("--stop", s)?;
            }
            let every = check::output_every(output_interval, step, "--step")?;
            let dir = cosim::private_tempdir("hev-ssp").map_err(|e| format!("cannot create a temporary folder: {e}"))?;
            // one FMU alone is opened first: its description gives the system's times
            let single = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("fmu"));
            let (mut system, fmus, opened) = if single {
                let loaded = Loaded::open(std::slice::from_ref(&path)).map_err(|e| e.to_string())?;
                let md = loaded.fmu(0).map(|f| f.model_description()).ok_or("the FMU did not open")?;
                (ssp::System::of_fmu(md, &path), vec![path.clone()], Some(loaded))
            } else {
                let (system, fmus) = ssp::read_ssp(&path, dir.path()).map_err(|e| e.to_string())?;
                (system, fmus, None)
            };
            let kind = if single { "FMU" } else { "SSP" };
            if !system.start_time.is_finite() {
                return Err(format!("{}: the DefaultExperiment's startTime {} is not a finite number", path.display(), system.start_time));
            }
            if system.stop_time.is_some_and(|s| !s.is_finite()) && stop.is_none() {
                return Err(format!("the {kind}'s stopTime is not a finite number (its text overflows a double, above 1.8e308)"));
            }
            let (stop, what) = match (stop, system.stop_time) {
                (Some(s), _) => (s, format!("--stop {} s", check::number(s))),
                (None, Some(s)) => (s, format!("the {kind}'s stopTime {} s", check::number(s))),
                (None, None) => return Err(format!("no --stop and no stopTime in the {kind}'s DefaultExperiment")),
            };
            if !(stop.is_finite() && stop > system.start_time) {
                return Err(format!("{what} is not after the start time {} s", check::number(system.start_time)));
            }
            check::whole_steps(&format!("{what} from {} s", check::number(system.start_time)), stop - system.start_time, step, "--step", max_steps)?;
            // messages name the FMU inside the SSP, not the temporary folder it was extracted to
            let loaded = match opened {
                Some(loaded) => loaded,
                None => {
                    let names: Vec<PathBuf> = system.components.iter().map(|c| path.join(&c.source)).collect();
                    Loaded::open_as(&fmus, &names).map_err(|e| e.to_string())?
                }
            };
            // SSP 1.0.1: values for parameters that match no connector are ignored
            let ignored = master::ignore_unmatched(&mut system, &loaded);
            let ignored = (!ignored.is_empty()).then(|| {
                // the first ten by name: an .ssv of 200 000 made a warning of megabytes
                let more = ignored.len().saturating_sub(10);
                let more = if more > 0 { format!(" and {more} more") } else { String::new() };
                format!("{}: {} parameter value(s) match no connector or variable: {}{more}", path.display(), ignored.len(), ignored[..ignored.len().min(10)].join(", "))
            });
            if let Some(note) = &ignored {
                if strict {
                    return Err(format!("{note} (refused: --strict)"));
                }
                eprintln!("hev: warning: {note} (ignored, as SSP 1.0.1 has it; --strict refuses them)");
            }
            // every output (Strings too) and the system's outputs
            let record = master::outputs(&system, &loaded);
            // The one thing results.csv cannot represent: a column name twice (a reader such as
            // pandas renames the second). Any other name is written, quoted where it needs it.
            let mut columns = std::collections::HashSet::from(["time"]);
            if let Some(n) = record.iter().find(|n| !columns.insert(n.as_str())) {
                return Err(format!(
                    "{}: two results.csv columns would be named '{n}' (a system output named as the time or as a component's \
                     output, or a dot in a component's name joining it to another's): rename one",
                    path.display()
                ));
            }
            let _lock = hev_master::outdir::lock(&out)?;
            let opts = Options { start: system.start_time, stop, step, ordering, output_every: every, record, extrapolate };
            let csv = out.join("results.csv");
            let (partial, file) = hev_master::outdir::Partial::create(csv.clone())?;
            let mut rec = hev_master::outdir::Guarded::new(CsvRecorder::new(file));
            let result = run_with_bar(&system.name, |p| master::run(&system, &loaded, &opts, &mut rec, p));
            let stats = partial.settle(&mut rec, result, "", Some(STALE))?;
            if let Some(w) = hev_master::outdir::stdout_back() {
                eprintln!("hev: warning: {w}");
            }
            if let Some(s) = hev_master::outdir::interrupted() {
                return Err(format!(
                    "interrupted by {} at t = {} s: {} has the complete rows up to there",
                    hev_master::outdir::signal_name(s),
                    hev_master::outdir::secs(stats.end_time),
                    csv.display()
                ));
            }
            if let Some(end) = &stats.ended_early {
                // An FMU's own end of the simulation (fmi2Discard with fmi2Terminated, FMI 3.0's
                // terminateSimulation) is a result, as in fmpy: exit 0, but never passed off as
                // a run to the stop time.
                let msg = format!("{end}: the run ended before the stop time {stop} s; results up to t = {} s", stats.end_time);
                eprintln!("hev: {msg}");
                println!("ENDED EARLY: {msg}");
            }
            println!("{} steps to t = {} s; results in {}", stats.steps, stats.end_time, csv.display());
            if let Some(note) = &ignored {
                println!("WARNING: {note} (ignored)");
            }
            Ok(())
        }
        Command::Reference { vehicle: va, dt, stop, max_steps, set, fmus, out, output_interval } => {
            let fmu_dir = fmus.dir()?;
            use hev_master::{check, monolithic, outdir};
            let (vehicle, cycle) = (va.vehicle, va.cycle.clone());
            let mut cfg = va.config()?;
            cfg.overrides = hev_master::check::given_once(set.iter().map(|s| parse_override(s)).collect::<Result<_, _>>()?)?;
            check::strategy_fits(vehicle, &cfg.strategy)?;
            check::positive("--dt", dt)?;
            if let Some(s) = stop {
                check::positive("--stop", s)?;
            }
            let c = study::load_cycle(&fmu_dir, &cycle)?;
            let stop = stop.map_or(c.end_time(), |s| s.min(c.end_time()));
            check::whole_steps(&format!("{} s", check::number(stop)), stop, dt, "--dt", max_steps)?;
            // (rows are recorded only into --out: without it an --output-interval given would not be used)
            if out.is_none() && given.iter().any(|g| g == "output_interval") {
                return Err("--output-interval sets the rows of results.csv, which only --out writes: without --out it would not be used".into());
            }
            let every = if out.is_some() { check::output_every(output_interval, dt, "--dt")? } else { u64::MAX };
            let label = "monolithic reference";
            let summary = |o: &monolithic::Outcome| {
                // (over no distance, e.g. a stop before the cycle moves, no consumption: not NaN)
                let consumption = if o.distance_m > 0.0 { format!(" = {:.4} l/10 km", o.fuel_l / (o.distance_m / 1e4)) } else { ", consumption not defined (no distance)".to_owned() };
                let mut text = format!(
                    "monolithic {} {} {}: t = {} s, distance {:.4} km, fuel {:.6} l{consumption}, SOC end {}\n",
                    vehicle.name(),
                    cfg.strategy,
                    cycle,
                    outdir::secs(o.end_time),
                    o.distance_m / 1e3,
                    o.fuel_l,
                    o.soc_end.map_or("-".into(), |s| format!("{s:.5}"))
                );
                if let Some(s) = outdir::interrupted() {
                    text.push_str(&outdir::interrupted_warning(&outdir::signal_name(s), o.end_time, stop));
                    text.push('\n');
                }
                text
            };
            let Some(out) = out else {
                let mut rec = outdir::Guarded::new(cosim::master::NoRecording);
                let o = run_with_bar(label, |p| monolithic::run_recorded(&cfg, c, stop, dt, every, &mut rec, p))?;
                print!("{}", summary(&o));
                return match outdir::interrupted() {
                    Some(s) => Err(format!("interrupted by {} at t = {} s (no --out: nothing written)", outdir::signal_name(s), outdir::secs(o.end_time))),
                    None => Ok(()),
                };
            };
            let _lock = outdir::lock(&out)?;
            let csv = out.join("results.csv");
            let (partial, file) = outdir::Partial::create(csv.clone())?;
            let mut rec = outdir::Guarded::new(CsvRecorder::new(file));
            let result = run_with_bar(label, |p| monolithic::run_recorded(&cfg, c, stop, dt, every, &mut rec, p));
            let o = partial.settle(&mut rec, result, " and the summary", Some(STALE))?;
            let text = summary(&o);
            let summary_path = out.join("summary.txt");
            study::write_atomic(&summary_path, &text).map_err(|e| study::unwritten(&out, &csv, e.into(), STALE, "no summary"))?;
            print!("{text}");
            if let Some(s) = outdir::interrupted() {
                return Err(format!(
                    "interrupted by {} at t = {} s: {} has the complete rows up to there, {} says so",
                    outdir::signal_name(s),
                    outdir::secs(o.end_time),
                    csv.display(),
                    summary_path.display()
                ));
            }
            println!("results in {}", out.display());
            Ok(())
        }
        Command::Sweep(a) => hev_master::sweep::cli::sweep(&a),
        Command::SweepCase(a) => hev_master::sweep::cli::case(&a),
        Command::Reproduce { experiment, out, cycles, machines, jobs, preset, sim } => {
            if experiment != "chapter4" {
                let given = [("--cycles", cycles.is_some()), ("--machines", machines.is_some()), ("--jobs", jobs.is_some())];
                if let Some((name, _)) = given.iter().find(|(_, g)| *g) {
                    return Err(format!("{name} applies to chapter4 only: {experiment} would not use it"));
                }
            }
            // shaft runs NEDC's first 90 s with a row every step (Fig. 3.24); convergence its own
            // steps with a row every second
            let own: &[(&str, &str)] = match experiment.as_str() {
                "shaft" => &[("stop", "--stop"), ("output_interval", "--output-interval")],
                "convergence" => &[("step", "--step"), ("output_interval", "--output-interval")],
                _ => &[],
            };
            if let Some((_, flag)) = own.iter().find(|(id, _)| given.iter().any(|g| g == id)) {
                return Err(format!("{flag} does not apply to {experiment}, which sets its own: it would not use it"));
            }
            let cycles = cycles.unwrap_or_else(|| hev_master::chapter4::CYCLES.map(String::from).to_vec());
            let machines = machines.map_or(Ok(Machines::ALL.to_vec()), |m| m.iter().map(|m| m.parse::<Machines>()).collect::<Result<Vec<_>, _>>())?;
            let jobs = jobs.unwrap_or_else(hev_master::parallel::default_jobs);
            let preset = preset.preset;
            if preset != Preset::Sized && experiment != "chapter3" {
                return Err(format!("--preset {}: only chapter3 takes a preset ({experiment} runs its own configurations)", preset.name()));
            }
            // A study goes on past a stranded run: its tables say which runs followed the trace.
            let o = SimOptions { allow_trace_miss: true, ..sim.options()? };
            // every folder below --out is the study's own: a link planted there is refused
            hev_master::outdir::manage_below(&out);
            match experiment.as_str() {
                "chapter3" => reproduce::chapter3(&o, preset, &out, &mut |label, f| run_with_bar(label, f)),
                "differences" => hev_master::outdir::ensure_folder(&out, "--out").and_then(|()| {
                    hev_master::differences::write(&o, &out, &mut |label, f| run_with_bar(label, f)).map(|t| print!("{t}"))
                }),
                "shaft" => reproduce::shaft(&o, &out, &mut |label, f| run_with_bar(label, f)),
                "convergence" => reproduce::convergence(&o, &out, &mut |label, f| run_with_bar(label, f)),
                "chapter4" => cycles
                    .iter()
                    .try_for_each(|c| study::load_cycle(&o.fmu_dir, c).map(drop).map_err(|e| format!("--cycles: {e}")))
                    .and_then(|()| if jobs == 0 { Err("--jobs: 0 runs at once: give 1 or more".to_owned()) } else { Ok(()) })
                    .and_then(|()| {
                        let bars = MultiProgress::new();
                        hev_master::chapter4::run(&o, &out, &cycles, &machines, jobs, &|label, f| run_with_bars(&bars, label, f))
                    }),
                other => Err(format!("unknown experiment '{other}' (use chapter3, chapter4, differences, shaft or convergence)")),
            }
        }
    }
}

/// Writes `system` as an SSP archive with its FMUs under resources/, connectors from each FMU.
fn export(system: &ssp::System, fmu_dir: &Path, dest: &Path) -> Result<(), String> {
    let mut fmus: Vec<(String, PathBuf)> = Vec::new();
    let mut descriptions = std::collections::HashMap::new();
    for c in &system.components {
        let file = Path::new(&c.source).file_name().unwrap_or_default().to_owned();
        let path = fmu_dir.join(&file);
        if !fmus.iter().any(|(s, _)| s == &c.source) {
            // read from the archive, nothing unpacked
            descriptions.insert(c.source.clone(), hev_master::check::model_description_of(&path)?);
            fmus.push((c.source.clone(), path));
        }
    }
    let connectors = |c: &ssp::Component| -> Vec<ssp::ConnectorInfo> {
        use fmi_model_description::Causality as C;
        descriptions
            .get(&c.source)
            .map(|md| {
                md.variables()
                    .iter()
                    .filter_map(|v| {
                        let kind = match v.causality {
                            // Only connected inputs are declared: an unconnected one keeps its
                            // FMU start value (fmpy.ssp wires every declared input connector).
                            C::Input if !system.connections.iter().any(|k| k.end_element == c.name && k.end_connector == v.name) => return None,
                            C::Input => "input",
                            C::Output => "output",
                            C::Parameter => "parameter",
                            _ => return None,
                        };
                        Some((v.name.clone(), kind.to_owned(), v.var_type()?.name().to_owned()))
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    // The same parameters as one set, for fmpy.ssp (which applies no binding of the SSD):
    // `simulate_ssp(ssp, parameter_set=read_ssv(ssp, resource="resources/parameters.ssv"))`.
    let mut set = ssp::flat_parameter_set(system, &|c| descriptions.get(&c.source).cloned());
    // and the connected inputs' values after the initialization exchange (fmpy.ssp exchanges
    // nothing then): the same initial state, e.g. the Engine's steady state at the idle speed
    let paths: Vec<PathBuf> = system.components.iter().map(|c| fmu_dir.join(Path::new(&c.source).file_name().unwrap_or_default())).collect();
    let loaded = Loaded::open(&paths).map_err(|e| e.to_string())?;
    let initial = master::initial_inputs(system, &loaded).map_err(|e| e.to_string())?;
    let starts = ssp::System {
        components: system
            .components
            .iter()
            .map(|c| {
                let prefix = format!("{}.", c.name);
                let parameters = initial.iter().filter_map(|(n, v)| n.strip_prefix(&prefix).map(|p| (p.to_owned(), v.clone()))).collect();
                ssp::Component { parameters, ..c.clone() }
            })
            .collect(),
        ..ssp::System::default()
    };
    set.extend(ssp::flat_parameter_set(&starts, &|c| descriptions.get(&c.source).cloned()));
    let ssv = ssp::to_ssv(&system.name, &set);
    ssp::write_ssp_with(dest, &system.to_ssd(&connectors), &fmus, &[("resources/parameters.ssv".into(), ssv)]).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// `--strategy`'s help names every strategy the Controller accepts (its own list,
    /// `Strategy::NAMES`, each checked to parse), in `simulate` and in `reference`.
    #[test]
    fn the_help_lists_every_strategy_the_code_accepts() {
        use hev_physics::controller::Strategy;
        for sub in ["simulate", "reference"] {
            let mut cli = Cli::command();
            let help = cli.find_subcommand_mut(sub).unwrap().render_help().to_string();
            for name in Strategy::NAMES {
                assert!(Strategy::from_name(name).is_ok(), "{name}");
                assert!(help.split(|c: char| !c.is_ascii_alphanumeric()).any(|w| w == name), "hev {sub} --help does not list {name}:\n{help}");
            }
        }
    }

    /// `--no-plots` turns the plots off, and without it they are on (the flag's meaning).
    #[test]
    fn no_plots_turns_the_plots_off_and_they_are_on_without_it() {
        let options = |extra: &[&str]| {
            let args = ["hev", "simulate", "--out", "o"].into_iter().chain(extra.iter().copied());
            let Command::Simulate { sim, .. } = Cli::try_parse_from(args).unwrap().command else { panic!("not simulate") };
            sim.options().unwrap()
        };
        assert!(options(&[]).plots);
        assert!(!options(&["--no-plots"]).plots);
    }

    /// A shipped cycle's name is written as it is; a file by its absolute path (the repository's
    /// cycles/ folder, two up from this crate's manifest), and a missing file is named.
    #[test]
    fn an_exported_cycle_is_a_name_as_given_or_a_file_by_its_absolute_path() {
        assert_eq!(cycle_for_export("NEDC").unwrap(), "NEDC");
        assert_eq!(cycle_for_export("US06").unwrap(), "US06");
        // cargo runs the tests in the crate's folder, fmu-src/master
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().parent().unwrap();
        assert_eq!(cycle_for_export("../../cycles/NEDC.csv").unwrap(), format!("{}/cycles/NEDC.csv", root.display()));
        let e = cycle_for_export("no/such.csv").unwrap_err();
        assert!(e.starts_with("cycle no/such.csv: "), "{e}");
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("a\nb")).unwrap();
        std::fs::write(dir.path().join("a\nb/c.csv"), "").unwrap();
        let e = cycle_for_export(dir.path().join("a\nb/c.csv").to_str().unwrap()).unwrap_err();
        assert!(e.ends_with("the path has a line break or another control character, which an SSP (XML) cannot carry: rename the file or a folder"), "{e}");
    }

    /// The bar takes the run's total at its first step, then shows every 100th step and the
    /// last one (250 steps: 0 until step 100, 100 until 200, 200 until 250, then 250).
    #[test]
    fn the_bar_takes_the_total_at_the_first_step_and_shows_every_100th_and_the_last() {
        let bar = progress_bar("test");
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        let seen = bar.clone();
        let mut log = vec![(seen.length(), seen.position())];
        drive_bar(&bar, |p| {
            for done in 1..=250 {
                p(done, 250);
                log.push((seen.length(), seen.position()));
            }
        });
        assert_eq!(log[0], (Some(1), 0));
        for (done, pos) in [(1, 0), (99, 0), (100, 100), (150, 100), (199, 100), (200, 200), (249, 200), (250, 250)] {
            assert_eq!(log[done], (Some(250), pos), "after step {done}");
        }
    }

    /// docs/cli-reference.md is what `hev`'s clap definitions render (`FMI_BLESS=1 cargo test
    /// -p hev-master --bin hev committed_cli_reference_is_current` rewrites it).
    #[test]
    fn committed_cli_reference_is_current() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/cli-reference.md");
        let intro = "Every command and option of `hev`, rendered from its clap definitions \
            (`fmu-src/master/src/main.rs`, `fmu-src/master/src/sweep/cli.rs`) by \
            `hev_master::cli_doc`: `hev COMMAND --help` prints the same. Generated, not edited: \
            [Contributing](contributing.md#generated-pages) says how to regenerate it. What the \
            commands do: [The hev command](cli.md).";
        let page = hev_master::cli_doc::markdown(Cli::command(), intro);
        // rustdoc's escape of a bracket (`\[s\]`) is printed as typed by --help
        assert!(!page.contains("\\["), "a help text shows a backslash before a bracket: write the unit in words");
        // a default computed at run time (a path found from here) would make the page differ
        // from machine to machine: such an option is marked hide_default_value, its help says it
        let here = [std::env::current_exe().unwrap().parent().unwrap().to_path_buf(), std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))];
        for dir in here.iter().filter_map(|d| d.parent()) {
            assert!(!page.contains(&*dir.to_string_lossy()), "the reference shows a default found at run time ({}): mark it hide_default_value", dir.display());
        }
        assert_eq!(fmi_glue::describe::committed_text_is_current(path, &page, "hev's command-line definition (clap)"), Ok(()));
    }

    /// Every `--option` the pages about `hev` alone name is an option of one of its commands
    /// (cargo's `--release` aside), and in a code span of any page (README.md, docs/) that runs
    /// `hev COMMAND` (`target/release/hev`, `cargo run … -p hev-master --`) an option of that
    /// command (or of its subcommands): a page that names one `hev` does not have sends a user
    /// to an error.
    #[test]
    fn the_pages_about_hev_name_only_its_options() {
        /// The long options of `c` and of its subcommands.
        fn longs(c: &clap::Command, out: &mut std::collections::BTreeSet<String>) {
            out.extend(c.get_arguments().filter_map(|a| a.get_long().map(str::to_owned)));
            out.insert("help".to_owned());
            for s in c.get_subcommands() {
                longs(s, out);
            }
        }
        /// The `--name`s of `text`.
        fn options(text: &str) -> Vec<String> {
            let mut found = Vec::new();
            for (i, _) in text.match_indices("--") {
                let name: String = text[i + 2..].chars().take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '-').collect();
                if name.starts_with(|c: char| c.is_ascii_lowercase()) && !text[..i].ends_with('-') {
                    found.push(name);
                }
            }
            found
        }
        let cli = Cli::command();
        let mut all = std::collections::BTreeSet::from(["release".to_owned()]);
        longs(&cli, &mut all);
        let mut unknown = Vec::new();
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
        let mut pages: Vec<std::path::PathBuf> = std::fs::read_dir(format!("{root}/docs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "md")).collect();
        pages.push(format!("{root}/README.md").into());
        for path in pages {
            let text = std::fs::read_to_string(&path).unwrap();
            let page = path.file_name().unwrap().to_string_lossy();
            if ["cli.md", "warnings.md", "vehicles.md", "ssp-and-peers.md"].contains(&&*page) {
                unknown.extend(options(&text).into_iter().filter(|o| !all.contains(o)).map(|o| format!("{page}: --{o}")));
            }
            for span in text.split('`').skip(1).step_by(2) {
                // `hev …`, `target/release/hev …` or `cargo run --release -p hev-master -- …`
                let args = span.trim_start_matches("target/release/").strip_prefix("hev ").or_else(|| span.split_once("-p hev-master -- ").map(|(_, r)| r));
                // the command line up to its end (a line break, `&&`, `;` or a pipe)
                let Some(args) = args.and_then(|r| r.split(['\n', '&', ';', '|']).next()) else { continue };
                let Some(command) = args.split(' ').next().and_then(|n| cli.find_subcommand(n)) else { continue };
                let mut its = std::collections::BTreeSet::new();
                longs(command, &mut its);
                unknown.extend(options(args).into_iter().filter(|o| !its.contains(o)).map(|o| format!("{page}: `{args}`: --{o}")));
            }
        }
        assert!(unknown.is_empty(), "options hev does not have: {unknown:?}");
    }

    /// Every subcommand, option and argument of `hev` has a help text.
    #[test]
    fn every_option_is_documented() {
        fn walk(c: &clap::Command, path: &str, missing: &mut Vec<String>) {
            for a in c.get_arguments().filter(|a| !matches!(a.get_id().as_str(), "help" | "version")) {
                if a.get_help().is_none() {
                    missing.push(format!("{path} {}", a.get_long().map_or_else(|| a.get_id().to_string(), |l| format!("--{l}"))));
                }
            }
            for s in c.get_subcommands().filter(|s| s.get_name() != "help") {
                if s.get_about().is_none() {
                    missing.push(format!("{path} {}", s.get_name()));
                }
                walk(s, &format!("{path} {}", s.get_name()), missing);
            }
        }
        let mut missing = Vec::new();
        walk(&Cli::command(), "hev", &mut missing);
        assert!(missing.is_empty(), "undocumented: {missing:?}");
    }
}
