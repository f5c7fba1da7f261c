//! The thesis's vehicles on the general co-simulation master ([`cosim`]): the vehicles as SSP
//! systems of our FMUs ([`vehicle`]), the monolithic reference ([`monolithic`]), the studies
//! and their summaries ([`study`], [`trace`]), the experiments of chapters 3 and 4
//! ([`reproduce`], [`chapter4`]) and their plots ([`plot`]). The `hev` command line is
//! `src/main.rs`.

pub mod capability;
pub mod chapter4;
pub mod check;
pub mod differences;
pub mod monolithic;
pub mod outdir;
pub mod parallel;
pub mod plot;
pub mod reproduce;
pub mod soc_correction;
pub mod study;
pub mod supervise;
pub mod sweep;
pub mod trace;
pub mod vehicle;

/// The built FMUs when `--fmu-dir` is not given (every command of `hev`, the sweeps too):
/// `$HEV_FMU_DIR` if set; else `fmu/` beside the executable's folder (`target/release/hev`
/// finds `target/fmu`, build-fmu's output) or inside it (an installed `bin/hev` with
/// `bin/fmu/`); else `target/fmu` in the working directory. Never a path fixed at compile time.
pub fn default_fmu_dir() -> std::path::PathBuf {
    if let Some(d) = std::env::var_os("HEV_FMU_DIR") {
        return std::path::PathBuf::from(d);
    }
    let exe_dir = std::env::current_exe().ok().and_then(|e| e.canonicalize().ok()).and_then(|e| e.parent().map(std::path::Path::to_path_buf));
    let mut candidates = Vec::new();
    if let Some(d) = &exe_dir {
        candidates.extend(d.parent().map(|p| p.join("fmu")));
        candidates.push(d.join("fmu"));
    }
    candidates.push(std::path::PathBuf::from("target/fmu"));
    candidates.iter().find(|d| d.join("Controller.fmu").is_file()).cloned().unwrap_or_else(|| candidates.remove(0))
}
