//! Runs an FMU (FMI 2.0 or 3.0 Co-Simulation) or an SSP and writes every output as CSV to
//! stdout, as a program of your own would use `cosim`:
//!
//! ```text
//! cargo run -p cosim --example simulate -- FILE.fmu|FILE.ssp [STOP [STEP]]
//! ```
//!
//! STOP defaults to the file's `DefaultExperiment` stopTime, STEP to an FMU's stepSize (else
//! [`Options::default`]'s). An error (a bad file, an FMU that fails) is a message on stderr
//! and exit status 1.

use cosim::master::{self, CsvRecorder, Loaded, Options, RunStats};
use cosim::ssp::{self, System};
use std::path::Path;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match simulate(&args, &mut std::io::stdout().lock()) {
        Ok(stats) => {
            if let Some(early) = stats.ended_early {
                eprintln!("note: {early}");
            }
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs `args[0]` (an `.fmu` or an `.ssp`) to `args[1]` at steps of `args[2]`, the CSV to `out`.
pub fn simulate(args: &[String], out: &mut dyn std::io::Write) -> Result<RunStats, Box<dyn std::error::Error>> {
    let [file, times @ ..] = args else {
        return Err("usage: simulate FILE.fmu|FILE.ssp [STOP [STEP]]".into());
    };
    let path = Path::new(file);
    // an .ssp's FMUs are unpacked here, for the run's duration
    let unpacked = tempfile::tempdir()?;
    let (system, loaded, step) = if path.extension().is_some_and(|e| e == "ssp") {
        let (system, fmus) = ssp::read_ssp(path, unpacked.path())?;
        // messages name the FMU inside the .ssp, not the temporary folder
        let names: Vec<_> = system.components.iter().map(|c| path.join(&c.source)).collect();
        let loaded = Loaded::open_as(&fmus, &names)?;
        (system, loaded, None)
    } else {
        let loaded = Loaded::open(&[path.to_path_buf()])?;
        let md = loaded.fmu(0).ok_or("no FMU opened")?.model_description();
        let step = md.default_experiment.as_ref().and_then(|d| d.step_size);
        (System::of_fmu(md, path), loaded, step)
    };
    let stop = match times.first() {
        Some(s) => s.parse().map_err(|e| format!("STOP '{s}': {e}"))?,
        None => system.stop_time.ok_or("no STOP given and no stopTime in the file's DefaultExperiment")?,
    };
    let step = match times.get(1) {
        Some(s) => s.parse().map_err(|e| format!("STEP '{s}': {e}"))?,
        None => step.unwrap_or(Options::default().step),
    };
    let opts = Options { start: system.start_time, stop, step, record: master::outputs(&system, &loaded), ..Options::default() };
    Ok(master::run_quiet(&system, &loaded, &opts, &mut CsvRecorder::new(out))?)
}
