//! The thesis's vehicles on the general co-simulation master ([`cosim`]): the vehicles as SSP
//! systems of our FMUs ([`vehicle`]), the monolithic reference ([`monolithic`]), the studies
//! and their summaries ([`study`], [`trace`], the energy account [`account`]), the experiments of chapters 3 and 4
//! ([`reproduce`], [`chapter4`]) and their plots ([`plot`]). The `hev` command line is
//! `src/main.rs`.

pub mod account;
pub mod bound;
pub mod capability;
pub mod chapter4;
pub mod check;
pub mod cli_doc;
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
pub mod vehicle_doc;

/// Where [`default_fmu_dir`] looks, as `hev --help` says it (the `--fmu-dir` defaults are
/// found at run time, so their help points here).
pub const FMU_DIR_RULE: &str = "The FMUs (every command's --fmu-dir default): $HEV_FMU_DIR if set; else fmu/ beside the \
    executable's folder (target/release/hev finds target/fmu) or inside it (bin/hev with bin/fmu/); else target/fmu \
    in the working directory. With --fmi 3 (and no --fmu-dir): $HEV_FMU3_DIR, else build-fmu's fmu3/ folder, found the same way.";

/// The built FMI 2.0 FMUs when `--fmu-dir` is not given (every command of `hev`, the sweeps
/// too): `$HEV_FMU_DIR` if set; else `fmu/` beside the executable's folder (`target/release/hev`
/// finds `target/fmu`, build-fmu's output) or inside it (an installed `bin/hev` with
/// `bin/fmu/`); else `target/fmu` in the working directory. Never a path fixed at compile time.
pub fn default_fmu_dir() -> std::path::PathBuf {
    default_dir("HEV_FMU_DIR", "fmu")
}

/// The built FMI 3.0 FMUs (`--fmi 3` without `--fmu-dir`): as [`default_fmu_dir`], with
/// `$HEV_FMU3_DIR` and build-fmu's `fmu3/` folder.
pub fn default_fmu3_dir() -> std::path::PathBuf {
    default_dir("HEV_FMU3_DIR", "fmu3")
}

fn default_dir(env: &str, name: &str) -> std::path::PathBuf {
    if let Some(d) = std::env::var_os(env) {
        return std::path::PathBuf::from(d);
    }
    let exe_dir = std::env::current_exe().ok().and_then(|e| e.canonicalize().ok()).and_then(|e| e.parent().map(std::path::Path::to_path_buf));
    let mut candidates = Vec::new();
    if let Some(d) = &exe_dir {
        candidates.extend(d.parent().map(|p| p.join(name)));
        candidates.push(d.join(name));
    }
    candidates.push(std::path::Path::new("target").join(name));
    candidates.iter().find(|d| d.join("Controller.fmu").is_file()).cloned().unwrap_or_else(|| candidates.remove(0))
}

/// The FMI version of the FMUs a command runs (`--fmi`): build-fmu writes both from one
/// binary, FMI 2.0 to `target/fmu` and FMI 3.0 to `target/fmu3`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FmiVersion {
    /// FMI 2.0 Co-Simulation.
    #[value(name = "2")]
    Fmi2,
    /// FMI 3.0 Co-Simulation.
    #[value(name = "3")]
    Fmi3,
}

impl FmiVersion {
    /// The `fmiVersion` attribute of a model description of this version.
    pub fn attribute(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "2.0",
            FmiVersion::Fmi3 => "3.0",
        }
    }
}

/// Where a command takes the vehicles' FMUs from: `--fmu-dir`, or build-fmu's folder of the
/// `--fmi` version.
#[derive(clap::Args, Clone, Debug)]
pub struct FmuDirArgs {
    /// Folder with the built FMUs (build-fmu's output; default: see `hev --help`).
    #[arg(long)]
    pub fmu_dir: Option<std::path::PathBuf>,
    /// The FMI version of the FMUs: 2 or 3. Without --fmu-dir it picks build-fmu's folder of
    /// that version; with it, the FMUs there must be of that version (checked before any run).
    #[arg(long)]
    pub fmi: Option<FmiVersion>,
}

impl FmuDirArgs {
    /// The folder, checked against `--fmi` when it is given (its Controller.fmu's
    /// `fmiVersion`; every vehicle has a Controller).
    pub fn dir(&self) -> Result<std::path::PathBuf, String> {
        let dir = match (&self.fmu_dir, self.fmi) {
            (Some(d), _) => d.clone(),
            (None, Some(FmiVersion::Fmi3)) => default_fmu3_dir(),
            (None, _) => default_fmu_dir(),
        };
        if let Some(v) = self.fmi {
            let fmu = dir.join("Controller.fmu");
            let found = check::fmi_version_of(&fmu)?;
            if found != v.attribute() {
                return Err(format!(
                    "--fmi {}: {} is an FMI {found} FMU (build-fmu --fmi both writes FMI 2.0 FMUs to target/fmu and FMI 3.0 ones to target/fmu3)",
                    &v.attribute()[..1],
                    fmu.display()
                ));
            }
        }
        Ok(dir)
    }
}
