//! Writes the steady-state map of the engine model (thesis section 2.3.2 in steady state) and
//! its fuel-optimal operating line (the best speed for a demanded power, thesis Figs. 4.1–4.2)
//! as CSV files:
//!
//! ```text
//! cargo run -p hev-physics --example engine_map -- OUT_DIR [DISPLACEMENT_LITRES]
//! ```
//!
//! writes `OUT_DIR/engine_map.csv` (1000–6000 rpm in 250 rpm steps × S_ice 0, 0.02, …, 1),
//! `OUT_DIR/engine_full_load.csv` (S_ice = 1, 1000–6000 rpm in 100 rpm steps) and
//! `OUT_DIR/engine_optimal_line.csv` (0.5 kW steps up to the peak power; candidate speeds
//! 1000–6000 rpm in 10 rpm steps). The displacement defaults to 1.15 L (the hybrids); 2.3 gives
//! the conventional reference car's engine.

use hev_physics::engine::{
    EngineParameters, default_line_speeds, default_map_speeds, engine_map, full_load_curve, linspace,
    optimal_operating_line, rpm, to_rpm, write_map_csv, write_optimal_line_csv,
};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

fn write(path: &Path, f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = BufWriter::new(file);
    f(&mut w).and_then(|()| w.flush()).map_err(|e| format!("{}: {e}", path.display()))
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: engine_map OUT_DIR [DISPLACEMENT_LITRES]")?);
    let litres = match args.next() {
        Some(a) => a.parse::<f64>().map_err(|e| format!("displacement '{a}': {e}"))?,
        None => 1.15,
    };
    let p = EngineParameters::with_displacement(litres * 1e-3);
    p.check()?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;

    let map = engine_map(&p, &default_map_speeds(), &linspace(0.0, 1.0, 51));
    write(&out.join("engine_map.csv"), |w| write_map_csv(w, &map))?;

    let full = full_load_curve(&p, &linspace(1000.0, 6000.0, 51).into_iter().map(rpm).collect::<Vec<_>>());
    write(&out.join("engine_full_load.csv"), |w| write_map_csv(w, &full))?;

    let p_max = full.iter().map(|o| o.power).fold(0.0, f64::max);
    let powers = linspace(500.0, (p_max / 500.0).floor() * 500.0, (p_max / 500.0).floor() as usize);
    let line = optimal_operating_line(&p, &powers, &default_line_speeds(), 1.0);
    write(&out.join("engine_optimal_line.csv"), |w| write_optimal_line_csv(w, &line))?;

    let best = map.iter().max_by(|a, b| a.eta_brake.total_cmp(&b.eta_brake)).ok_or("empty map")?;
    let peak_t = full.iter().max_by(|a, b| a.torque.total_cmp(&b.torque)).ok_or("empty curve")?;
    println!(
        "{litres} L: peak torque {:.1} N.m at {:.0} rpm, peak power {:.1} kW, peak brake efficiency {:.3} at {:.0} rpm / {:.1} N.m",
        peak_t.torque,
        to_rpm(peak_t.omega),
        p_max / 1e3,
        best.eta_brake,
        to_rpm(best.omega),
        best.torque
    );
    println!("wrote {} map points, {} full-load points, {} optimal-line points to {}", map.len(), full.len(), line.len(), out.display());
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("engine_map: {e}");
            ExitCode::FAILURE
        }
    }
}
