//! What cargo knows: the packages to package (`cargo metadata`) and the libraries it built
//! (`cargo build --message-format=json`), so that any crate, in this workspace or outside it,
//! is packaged from where cargo put it.

use crate::Error;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// `[package.metadata.fmu]` of a crate's Cargo.toml: what is shipped beside the binary.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuMetadata {
    /// Files (or folders, shipped with their files) for `resources/`, relative to the crate;
    /// default: the crate's `resources/` folder if it has one.
    #[serde(default)]
    pub resources: Option<Vec<PathBuf>>,
    /// An HTML fragment (equations, sources) put before the generated variable tables in
    /// `documentation/index.html`; default: the crate's `doc.html` if it has one.
    #[serde(default)]
    pub documentation: Option<PathBuf>,
    /// `"hev"`: this project's own rules apply too (every variable described, equation
    /// numbers in the documentation); otherwise they are warnings.
    #[serde(default)]
    pub rules: Option<String>,
}

#[derive(Debug, Deserialize)]
struct Metadata {
    packages: Vec<Package>,
    workspace_members: Vec<String>,
    target_directory: PathBuf,
    resolve: Option<Resolve>,
}

#[derive(Debug, Deserialize)]
struct Resolve {
    root: Option<String>,
}

#[derive(Debug, Deserialize)]
struct Package {
    id: String,
    name: String,
    manifest_path: PathBuf,
    targets: Vec<Target>,
    #[serde(default)]
    metadata: Option<PackageMetadata>,
}

#[derive(Debug, Deserialize)]
struct PackageMetadata {
    fmu: Option<serde_json::Value>,
}

#[derive(Debug, Deserialize)]
struct Target {
    kind: Vec<String>,
}

/// A crate to package.
#[derive(Debug, Clone)]
pub struct Crate {
    /// The cargo package name.
    pub package: String,
    /// The folder of its Cargo.toml.
    pub dir: PathBuf,
    pub fmu: FmuMetadata,
}

fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

/// The crates to package and the target folder: the packages named, or else every workspace
/// member with a `[package.metadata.fmu]` table, or else the manifest's own package if it is a
/// `cdylib`.
pub fn select(manifest: Option<&Path>, named: &[String]) -> Result<(Vec<Crate>, PathBuf), Error> {
    let mut cmd = cargo();
    cmd.args(["metadata", "--format-version", "1"]);
    if let Some(m) = manifest {
        cmd.arg("--manifest-path").arg(m);
    }
    let out = cmd.stderr(Stdio::inherit()).output().map_err(|e| Error::Message(format!("cannot run cargo metadata: {e}")))?;
    if !out.status.success() {
        return Err(Error::Message(format!("cargo metadata failed ({})", out.status)));
    }
    let md: Metadata = serde_json::from_slice(&out.stdout)
        .map_err(|e| Error::Message(format!("cargo metadata printed what this build-fmu cannot read: {e}")))?;
    let members: Vec<&Package> = md.packages.iter().filter(|p| md.workspace_members.contains(&p.id)).collect();
    let is_cdylib = |p: &Package| p.targets.iter().any(|t| t.kind.iter().any(|k| k == "cdylib"));
    let fmu_table = |p: &Package| p.metadata.as_ref().and_then(|m| m.fmu.clone());
    let chosen: Vec<&Package> = if !named.is_empty() {
        named
            .iter()
            .map(|n| {
                members.iter().copied().find(|p| &p.name == n).ok_or_else(|| {
                    let mut known: Vec<&str> = members.iter().filter(|p| is_cdylib(p)).map(|p| p.name.as_str()).collect();
                    known.sort_unstable();
                    Error::Message(format!("no package '{n}' in the workspace; its cdylib packages: {}", known.join(", ")))
                })
            })
            .collect::<Result<_, _>>()?
    } else {
        let tagged: Vec<&Package> = members.iter().copied().filter(|p| fmu_table(p).is_some()).collect();
        if !tagged.is_empty() {
            tagged
        } else {
            let root = md.resolve.as_ref().and_then(|r| r.root.as_deref());
            members.iter().copied().filter(|p| Some(p.id.as_str()) == root).collect()
        }
    };
    if chosen.is_empty() {
        return Err(Error::Message(
            "nothing to package: name a package (-p), or give the crates to package a [package.metadata.fmu] table".into(),
        ));
    }
    let mut crates = Vec::new();
    for p in chosen {
        if !is_cdylib(p) {
            return Err(Error::Message(format!(
                "{}: package '{}' is no cdylib: add [lib] crate-type = [\"cdylib\"] to its Cargo.toml",
                p.manifest_path.display(),
                p.name
            )));
        }
        let fmu: FmuMetadata = match fmu_table(p) {
            None => FmuMetadata::default(),
            Some(v) => serde_json::from_value(v).map_err(|e| {
                Error::Message(format!("{}: [package.metadata.fmu]: {e}", p.manifest_path.display()))
            })?,
        };
        let dir = p.manifest_path.parent().map(Path::to_path_buf).unwrap_or_default();
        crates.push(Crate { package: p.name.clone(), dir, fmu });
    }
    Ok((crates, md.target_directory))
}

#[derive(Debug, Deserialize)]
struct Message {
    reason: String,
    #[serde(default)]
    package_id: String,
    #[serde(default)]
    target: Option<MessageTarget>,
    #[serde(default)]
    filenames: Vec<PathBuf>,
}

#[derive(Debug, Deserialize)]
struct MessageTarget {
    kind: Vec<String>,
}

/// Builds the crates' libraries in one `cargo build` (release unless `debug`) and returns the
/// shared library of each, in the order of `crates`.
pub fn build(manifest: Option<&Path>, crates: &[Crate], debug: bool, jobs: Option<u32>) -> Result<Vec<PathBuf>, Error> {
    let mut cmd = cargo();
    cmd.args(["build", "--lib", "--message-format=json-render-diagnostics"]);
    if let Some(m) = manifest {
        cmd.arg("--manifest-path").arg(m);
    }
    if !debug {
        cmd.arg("--release");
    }
    if let Some(j) = jobs {
        cmd.arg("-j").arg(j.to_string());
    }
    for c in crates {
        cmd.args(["-p", &c.package]);
    }
    let out = cmd.stderr(Stdio::inherit()).output().map_err(|e| Error::Message(format!("cannot run cargo build: {e}")))?;
    if !out.status.success() {
        return Err(Error::Message(format!("cargo build failed ({})", out.status)));
    }
    let mut libs: Vec<(String, PathBuf)> = Vec::new();
    for line in out.stdout.split(|b| *b == b'\n').filter(|l| !l.is_empty()) {
        let Ok(m) = serde_json::from_slice::<Message>(line) else { continue };
        if m.reason != "compiler-artifact" || !m.target.is_some_and(|t| t.kind.iter().any(|k| k == "cdylib")) {
            continue;
        }
        if let Some(so) = m.filenames.into_iter().find(|f| f.extension().is_some_and(|e| e == "so")) {
            libs.push((m.package_id, so));
        }
    }
    crates
        .iter()
        .map(|c| {
            // A package id names the package first (`name version (source)`) or, since cargo
            // 1.77, as a URL ending in `#name@version` (or `#version` when the name is the folder's).
            let stem = format!("lib{}.so", c.package.replace('-', "_"));
            libs.iter()
                .find(|(_, so)| so.file_name().is_some_and(|f| f == stem.as_str()))
                .map(|(_, so)| so.clone())
                .ok_or_else(|| Error::Message(format!("cargo built no shared library for '{}'", c.package)))
        })
        .collect()
}
