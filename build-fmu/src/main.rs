//! `build-fmu`: builds FMU crates (cdylibs of the `fmi-glue` glue) in one `cargo build` and
//! packages each as `<modelIdentifier>.fmu`, FMI 2.0 and/or 3.0 Co-Simulation.
//!
//! Any crate, in this workspace or outside it (`--manifest-path`): the model description is
//! read from the built binary (generated from the crate's declaration, `fmi_glue::model!`) and
//! checked; `documentation/index.html` is generated from it around the crate's `doc.html`;
//! `resources/` holds the crate's `resources/` folder or the files its
//! `[package.metadata.fmu]` names. Before an FMU is written, the generic FMI checks
//! ([`checks`]) run on its binary in a child process ([`sandbox`]), unless `--no-check`.

mod binary;
mod cargo;
mod checks;
mod package;
// the book's FMU pages, written and kept current by its test (FMI_BLESS=1)
#[cfg(test)]
mod pages;
mod sandbox;

use clap::{Parser, ValueEnum};
use fmi_model_description::ModelDescription;
use package::Version;
use std::path::{Path, PathBuf};
use std::os::unix::fs::MetadataExt as _;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FmiChoice {
    #[value(name = "2")]
    Two,
    #[value(name = "3")]
    Three,
    Both,
}

#[derive(Parser)]
#[command(
    about = "Build FMU crates (release mode) and package each as <modelIdentifier>.fmu",
    long_about = "Build FMU crates (release mode) and package each as <modelIdentifier>.fmu.\n\n\
        Without -p, every workspace member with a [package.metadata.fmu] table is packaged (in \
        this project: its five FMUs), or else the manifest's own package."
)]
struct Args {
    /// The Cargo.toml of the crate (or workspace) to package [default: the one cargo finds from here].
    #[arg(long, value_name = "PATH")]
    manifest_path: Option<PathBuf>,
    /// Package only these cargo packages.
    #[arg(short = 'p', long = "package", value_name = "NAME")]
    packages: Vec<String>,
    /// Package only the FMUs with these model identifiers (e.g. Battery).
    #[arg(long = "only", value_name = "NAME")]
    only: Vec<String>,
    /// The FMI version(s) to package.
    #[arg(long, value_enum, default_value = "2")]
    fmi: FmiChoice,
    /// Output folder of the FMI 2.0 .fmu files [default: fmu/ in the target folder].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Output folder of the FMI 3.0 .fmu files [default: fmu3/ in the target folder].
    #[arg(long)]
    out3: Option<PathBuf>,
    /// Use the debug profile instead of release (faster to build, for development).
    #[arg(long)]
    debug: bool,
    /// Parallel jobs of the cargo build.
    #[arg(short = 'j', long)]
    jobs: Option<u32>,
    /// Skip the generic FMI checks (start values, FMU state round trip, reset, call sequence,
    /// bad arguments) run on each FMU before it is packaged.
    #[arg(long)]
    no_check: bool,
    /// The longest the checks of one FMU may take; an FMU still busy then is an error.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    check_timeout: f64,
    /// (internal) Run the checks on this library in this process, reporting on stdout: how
    /// build-fmu runs them in a child process of its own.
    #[arg(long, hide = true, value_name = "LIB")]
    check_binary: Option<PathBuf>,
    /// (internal) The resource URI for --check-binary.
    #[arg(long, hide = true, value_name = "URI")]
    check_resources: Option<String>,
}

#[derive(Debug, thiserror::Error)]
enum Error {
    #[error("{0}")]
    Message(String),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    ModelDescription(#[from] fmi_model_description::Error),
    #[error("{path}: {source}")]
    Zip { path: PathBuf, source: zip::result::ZipError },
}

/// The crate's hand-written documentation (equations, sources): its `[package.metadata.fmu]`
/// `documentation`, else its `doc.html`, else none.
fn documentation_fragment(c: &cargo::Crate) -> Result<String, Error> {
    // (a FIFO or a device is refused before it is opened, as a resource is)
    Ok(match &c.fmu.documentation {
        Some(p) => {
            let p = c.dir.join(p);
            resource_kind(&p)?;
            std::fs::read_to_string(&p).map_err(io(&p))?
        }
        None => {
            let p = c.dir.join("doc.html");
            if std::fs::symlink_metadata(&p).is_ok() {
                resource_kind(&p)?;
            }
            std::fs::read_to_string(p).unwrap_or_default()
        }
    })
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

fn absolute(p: &Path) -> Result<PathBuf, Error> {
    if p.is_absolute() { Ok(p.to_path_buf()) } else { Ok(std::env::current_dir().map_err(io(Path::new(".")))?.join(p)) }
}

/// The files of `resources/`: (name in the archive, file). A folder ships its files, by their
/// paths inside it.
fn resources(c: &cargo::Crate) -> Result<Vec<(String, PathBuf)>, Error> {
    let listed = match &c.fmu.resources {
        Some(list) => list.iter().map(|p| c.dir.join(p)).collect(),
        None => {
            let d = c.dir.join("resources");
            if d.is_dir() { vec![d] } else { vec![] }
        }
    };
    let mut out = Vec::new();
    for p in listed {
        let meta = resource_kind(&p)?;
        if meta.is_dir() {
            // each folder with the folders it is in, by device and inode: a link to one of them
            // (`a -> .`) would be walked without end (two such links: 2^40 paths before the
            // kernel's limit of links in a path)
            let mut stack = vec![(p.clone(), Vec::new())];
            while let Some((dir, mut above)) = stack.pop() {
                let m = std::fs::metadata(&dir).map_err(io(&dir))?;
                if above.contains(&(m.dev(), m.ino())) {
                    return Err(Error::Message(format!("{}: a link to a folder it is in (a loop): refused, its files would be shipped without end", dir.display())));
                }
                above.push((m.dev(), m.ino()));
                let mut entries: Vec<_> =
                    std::fs::read_dir(&dir).map_err(io(&dir))?.collect::<Result<_, _>>().map_err(io(&dir))?;
                entries.sort_by_key(|e| e.path());
                for e in entries {
                    let path = e.path();
                    if resource_kind(&path)?.is_dir() {
                        stack.push((path, above.clone()));
                    } else if let Ok(rel) = path.strip_prefix(&p) {
                        out.push((rel.to_string_lossy().replace('\\', "/"), path.clone()));
                    }
                }
            }
        } else if let Some(name) = p.file_name() {
            out.push((name.to_string_lossy().into_owned(), p.clone()));
        }
    }
    Ok(out)
}

/// A resource's metadata (links followed): a regular file or a folder; a FIFO, a device or a
/// socket is refused before it is opened (reading one would wait for ever, or never end).
fn resource_kind(p: &Path) -> Result<std::fs::Metadata, Error> {
    let meta = std::fs::metadata(p).map_err(io(p))?;
    if meta.is_dir() || meta.is_file() {
        Ok(meta)
    } else {
        Err(Error::Message(format!("{}: not a regular file or a folder (a named pipe, a device or a socket): a resource is a file's contents", p.display())))
    }
}

/// The FMI rules are errors; this project's own rules ("project rule: …") are errors only
/// for the crates that ask for them (`rules = "hev"`), warnings for any other.
fn check(md: &ModelDescription, c: &cargo::Crate, documentation: &str) -> Result<(), Error> {
    let hev = c.fmu.rules.as_deref() == Some("hev");
    let mut problems = md.check();
    if hev && !documentation.contains("eq.") {
        problems.push("project rule: the documentation cites no equation (\"eq. N\") of the thesis".into());
    }
    let (errors, warnings): (Vec<String>, Vec<String>) =
        problems.into_iter().partition(|p| hev || !p.starts_with("project rule"));
    for w in &warnings {
        eprintln!("build-fmu: warning: {}: {}", c.package, w.trim_start_matches("project rule: "));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(Error::Message(format!(
            "{} ({}): the model description its declaration generates breaks {} rule(s):\n  - {}",
            c.package,
            c.dir.display(),
            errors.len(),
            errors.join("\n  - ")
        )))
    }
}

fn run() -> Result<(), Error> {
    let args = Args::parse();
    if let Some(lib) = &args.check_binary {
        return sandbox::child(lib, args.check_resources.as_deref());
    }
    if !(args.check_timeout.is_finite() && args.check_timeout > 0.0) {
        return Err(Error::Message(format!("--check-timeout {}: give a positive number of seconds", args.check_timeout)));
    }
    let manifest = args.manifest_path.as_deref().map(absolute).transpose()?;
    let (crates, target) = cargo::select(manifest.as_deref(), &args.packages)?;
    let versions: Vec<Version> = match args.fmi {
        FmiChoice::Two => vec![Version::Fmi2],
        FmiChoice::Three => vec![Version::Fmi3],
        FmiChoice::Both => vec![Version::Fmi2, Version::Fmi3],
    };
    let out2 = args.out.as_deref().map(absolute).transpose()?.unwrap_or_else(|| target.join("fmu"));
    let out3 = args.out3.as_deref().map(absolute).transpose()?.unwrap_or_else(|| target.join("fmu3"));
    // Both versions of an FMU have one file name: in one folder the FMI 3.0 archive would
    // replace the FMI 2.0 one just written (refused before any build; links resolved).
    let same = |a: &Path, b: &Path| a == b || std::fs::canonicalize(a).is_ok_and(|a| std::fs::canonicalize(b).is_ok_and(|b| a == b));
    if versions.len() == 2 && same(&out2, &out3) {
        return Err(Error::Message(format!(
            "--fmi both into one folder ({}): the FMI 3.0 FMUs would replace the FMI 2.0 ones of the same names; give --out and --out3 two folders",
            out2.display()
        )));
    }
    // an --out or --out3 that is a file (or a device) is no folder to write into
    for (flag, out) in [("--out", &out2), ("--out3", &out3)] {
        if std::fs::metadata(out).is_ok_and(|m| !m.is_dir()) {
            return Err(Error::Message(format!("{flag} {} is not a folder", out.display())));
        }
    }
    let libs = cargo::build(manifest.as_deref(), &crates, args.debug, args.jobs)?;
    let mut described = Vec::new();
    for (c, lib) in crates.iter().zip(&libs) {
        // FMI 2.0's description is read (and checked) always: the documentation comes from it.
        let texts = binary::descriptions(lib, &[2, 3])?;
        let Some(fmi2_xml) = texts[0].clone() else {
            return Err(Error::Message(format!("{}: its binary provides no FMI 2.0 description", c.package)));
        };
        let md = ModelDescription::parse(&fmi2_xml, &format!("{} (generated)", c.package))?;
        let id = md.model_identifier().unwrap_or(&md.model_name).to_owned();
        described.push((c, lib, texts, fmi2_xml, md, id));
    }
    // an --only that names no FMU built is refused before any is written (it came after the
    // others were, which the error then did not name)
    let seen: Vec<&str> = described.iter().map(|d| d.5.as_str()).collect();
    if let Some(unknown) = args.only.iter().find(|n| !seen.contains(&n.as_str())) {
        return Err(Error::Message(format!("no FMU '{unknown}' among the packages built; built: {}", seen.join(", "))));
    }
    let mut written = Vec::new();
    for (c, lib, texts, fmi2_xml, md, id) in described {
        if !args.only.is_empty() && !args.only.contains(&id) {
            continue;
        }
        let fragment = documentation_fragment(c)?;
        let documentation = package::documentation(&md, &fragment);
        check(&md, c, &documentation)?;
        let binary = std::fs::read(lib).map_err(io(lib))?;
        let resources = resources(c)?;
        if !args.no_check {
            sandbox::check(lib, &resources, &c.package, args.check_timeout)?;
        }
        for v in &versions {
            let (xml, out) = match v {
                Version::Fmi2 => (Some(fmi2_xml.clone()), &out2),
                Version::Fmi3 => (texts[1].clone(), &out3),
            };
            let Some(xml) = xml else {
                return Err(Error::Message(format!(
                    "{}: its binary provides no FMI {} description (built with a glue without FMI {} support)",
                    c.package,
                    v.number(),
                    v.number()
                )));
            };
            let archive = package::Archive {
                model_identifier: &id,
                version: *v,
                description: &xml,
                binary: &binary,
                documentation: &documentation,
                resources: &resources,
            };
            written.push(package::write(&archive, out)?);
        }
    }
    for dest in written {
        let size = std::fs::metadata(&dest).map(|m| m.len()).unwrap_or(0);
        println!("wrote {} ({} kB)", dest.display(), size / 1024);
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("build-fmu: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
