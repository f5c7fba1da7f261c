//! A general FMI 2.0 and 3.0 Co-Simulation master, as a library. It knows nothing of the
//! vehicles it is used for: any SSP of FMI 2.0 or 3.0 Co-Simulation FMUs (mixed too) runs on it.
//!
//! - The importer (this module): opens an `.fmu` (safely unzipped into a private temporary
//!   folder), reads its model description (FMI 2.0, or 3.0: [`fmi_model_description::fmi3`]),
//!   loads its shared library with `dlopen`, resolves every common and Co-Simulation function
//!   of its version (FMI 3.0's: [`fmi3`]), and drives instances through one safe API
//!   ([`Slave`], which dispatches on the version). Every failure is an [`Error`] naming the FMU file (or the instance), the call
//!   and the simulation time, with the messages the FMU logged.
//! - [`ssp`]: SSP 1.0 archives (the system structure, read and written).
//! - [`master`]: the co-simulation algorithms (Jacobi, Gauss-Seidel, input extrapolation) and
//!   the recording of results.
//!
//! # Guide
//!
//! The examples run Probe.fmu, a small FMI 2.0 FMU in C that this crate's tests build
//! (`tests/probe/`): its Real input `x`, parameter `gain`, outputs `y = gain · x + time` and
//! `ix`, the integral of `x` as held over each step. (The hidden first lines of each example
//! compile it; with an FMU of your own, `fmu` is its path.)
//!
//! ## One FMU, driven call by call
//!
//! [`Fmu::open`] unpacks the FMU, reads its model description and loads its library; a
//! [`Slave`] is an instance of it, freed when dropped. The calls are FMI's, in FMI's order:
//! values set before initialization, the experiment, initialization, steps; each failure is an
//! [`Error`] naming the instance, the call and the time.
//!
//! ```
//! # mod probe { include!(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/common/fmus.rs")); }
//! # let tmp = tempfile::tempdir()?;
//! # let fmu = probe::probe_in(tmp.path(), &[]);
//! use cosim::{Causality, Fmu, Slave, Step};
//!
//! let fmu = Fmu::open(&fmu)?;
//! // its model description, typed
//! let md = fmu.model_description();
//! let outputs: Vec<&str> = md.variables().iter().filter(|v| v.causality == Causality::Output).map(|v| v.name.as_str()).collect();
//! assert!(outputs.contains(&"y") && outputs.contains(&"ix"), "{outputs:?}");
//! let mut p = Slave::new(&fmu, "p", false)?; // instance "p", FMU logging off
//! let (gain, x, y, ix) = (p.vr("gain")?, p.vr("x")?, p.vr("y")?, p.vr("ix")?);
//! p.set_real(&[gain, x], &[2.0, 3.0])?;
//! p.setup_experiment(0.0, Some(1.0))?;
//! p.enter_initialization_mode()?;
//! p.exit_initialization_mode()?;
//! let h = 0.1;
//! for k in 0..10 {
//!     assert_eq!(p.do_step(k as f64 * h, h)?, Step::Completed);
//! }
//! let mut out = [0.0; 2];
//! p.get_real(&[y, ix], &mut out)?;
//! // at t = 1 s: y = 2 · 3 + 1, and x = 3 held for 1 s
//! assert!((out[0] - 7.0).abs() < 1e-12 && (out[1] - 3.0).abs() < 1e-12, "{out:?}");
//! p.terminate()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## A system built in code
//!
//! A [`ssp::System`] names its components (FMU instances, with parameter values) and the
//! connections between them; [`master::Loaded`] opens the FMUs (component `i` is
//! `fmus[i]`), and [`master::run_quiet`] (or [`master::run`], with a progress report) runs it
//! with [`master::Options`] into a [`master::Recorder`], here the CSV one.
//!
//! ```
//! # mod probe { include!(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/common/fmus.rs")); }
//! # let tmp = tempfile::tempdir()?;
//! # let fmu = probe::probe_in(tmp.path(), &[]);
//! use cosim::master::{self, CsvRecorder, Loaded, Options, Ordering};
//! use cosim::ssp::{Component, Connection, System, Value};
//!
//! let probe = |name: &str, parameters: Vec<(String, Value)>| Component { name: name.into(), source: "Probe.fmu".into(), parameters };
//! // a.y = time (its x stays 0) feeds b.x: b.ix integrates the time
//! let system = System {
//!     name: "two probes".into(),
//!     components: vec![probe("a", vec![]), probe("b", vec![("gain".into(), Value::Real(1.0))])],
//!     connections: vec![Connection::new("a", "y", "b", "x")],
//!     ..System::default()
//! };
//! let loaded = Loaded::open(&[fmu.clone(), fmu])?;
//! let opts = Options { stop: 1.0, step: 0.1, ordering: Ordering::Jacobi, record: vec!["b.ix".into()], ..Options::default() };
//! let mut csv = Vec::new();
//! let stats = master::run_quiet(&system, &loaded, &opts, &mut CsvRecorder::new(&mut csv))?;
//! assert_eq!(stats.steps, 10);
//! // Jacobi: b holds a.y at the step's start, t_k, over each step: ∫ = Σ t_k · 0.1 = 0.45
//! let csv = String::from_utf8(csv)?;
//! let last = csv.lines().last().unwrap_or_default();
//! let (time, ix) = last.split_once(',').unwrap_or_default();
//! assert_eq!(time.parse::<f64>()?, 1.0);
//! assert!((ix.parse::<f64>()? - 0.45).abs() < 1e-12, "{csv}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## An SSP file
//!
//! [`ssp::read_ssp`] reads an `.ssp` archive's system and unpacks its FMUs (into a folder of
//! the caller's); [`ssp::write_ssp`] writes one, e.g. of a system built in code, that other
//! tools (fmpy.ssp) run too. Its `DefaultExperiment` gives the times.
//!
//! ```
//! # mod probe { include!(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/common/fmus.rs")); }
//! # let tmp = tempfile::tempdir()?;
//! # let fmu = probe::probe_in(tmp.path(), &[]);
//! use cosim::master::{self, CsvRecorder, Loaded, Options};
//! use cosim::ssp::{self, Component, System, Value};
//!
//! // an .ssp of one Probe with gain = 2 and x = 1 (its input's value from the system), to 0.5 s
//! let one = System {
//!     name: "one".into(),
//!     components: vec![Component { name: "p".into(), source: "resources/Probe.fmu".into(), parameters: vec![("gain".into(), Value::Real(2.0)), ("x".into(), Value::Real(1.0))] }],
//!     stop_time: Some(0.5),
//!     ..System::default()
//! };
//! let file = tmp.path().join("one.ssp");
//! ssp::write_ssp(&file, &one.to_ssd(&|_| vec![]), &[("resources/Probe.fmu".into(), fmu)])?;
//!
//! let (system, fmus) = ssp::read_ssp(&file, &tmp.path().join("unpacked"))?;
//! assert_eq!(system, one);
//! let loaded = Loaded::open(&fmus)?;
//! let record = master::outputs(&system, &loaded); // every output, as `hev run` records
//! let stop = system.stop_time.ok_or("no stopTime")?;
//! let opts = Options { start: system.start_time, stop, step: 0.1, record, ..Options::default() };
//! let mut csv = Vec::new();
//! master::run_quiet(&system, &loaded, &opts, &mut CsvRecorder::new(&mut csv))?;
//! let csv = String::from_utf8(csv)?;
//! let header: Vec<&str> = csv.lines().next().unwrap_or_default().split(',').collect();
//! let y = header.iter().position(|c| *c == "p.y").ok_or("no p.y")?;
//! let last: Vec<&str> = csv.lines().last().unwrap_or_default().split(',').collect();
//! // at t = 0.5 s: y = 2 · 1 + 0.5
//! assert!((last[y].parse::<f64>()? - 2.5).abs() < 1e-12, "{csv}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]
#![deny(rustdoc::broken_intra_doc_links)]

pub mod csvout;
pub mod fmi3;
mod fpenv;
pub mod guard;
pub mod master;
mod slave;
pub mod ssp;

pub use slave::Slave;

/// The model description types this crate's API takes and returns, so that a user of `cosim`
/// need not depend on [`fmi_model_description`] too (all of it: [`model_description`]).
pub use fmi_model_description::{Causality, ModelDescription, ScalarVariable, Start, ValueType, VarType, Variability};

/// The model description crate, [`fmi_model_description`], whose types [`Fmu::model_description`]
/// holds (its FMI 3.0 reader, the description's elements, its checks).
pub use fmi_model_description as model_description;
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::{Path, PathBuf};

/// The largest `modelDescription.xml` or `SystemStructure.ssd` read \[bytes\].
pub const MAX_MODEL_DESCRIPTION_BYTES: u64 = 16 << 20;
/// The largest file an archive (FMU or SSP) may unpack \[bytes\] (the project's FMUs are below 1 MB).
pub const MAX_ENTRY_BYTES: u64 = 256 << 20;
/// The most an archive may unpack in all \[bytes\].
pub const MAX_ARCHIVE_BYTES: u64 = 1 << 30;
/// The most entries an archive (FMU or SSP) may have (the project's have fewer than 20).
pub const MAX_ARCHIVE_ENTRIES: usize = 10_000;
/// The deepest nesting of systems an SSD may have (the top system is 1 deep): each level's
/// names carry the path of the levels above (`s1.s2.….p`), so a system nested n deep takes time
/// as n² (`hev run` of a chain through n sub-systems: 0.2 s at 1000, 32 s at 30000).
pub const MAX_SYSTEM_DEPTH: usize = 1000;

/// Opens the zip archive `path` (`kind`: "FMU", ".ssp") for reading: a regular file, complete
/// (a truncated archive is reported as such, not read through an archive stored inside it), with
/// at most [`MAX_ARCHIVE_ENTRIES`] entries and [`MAX_ARCHIVE_BYTES`] in all, no symbolic link,
/// no name twice and no backslash in a name. The error is an [`Error::Archive`] naming `path`.
pub fn open_archive(path: &Path, kind: &str) -> Result<zip::ZipArchive<std::fs::File>, Error> {
    open_zip(path, kind).map_err(|f| Error::Archive { path: path.to_path_buf(), message: f.message, errno: f.errno })
}

fn open_zip(path: &Path, kind: &str) -> Result<zip::ZipArchive<std::fs::File>, OsFailure> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let cannot = |e: std::io::Error| OsFailure::io(format!("cannot open: {e}"), &e);
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if !meta.is_file() {
        return Err("cannot open: not a regular file".into());
    }
    // Without blocking, and checked again on the descriptor: a FIFO put there since is refused
    // instead of waiting for a writer (O_NONBLOCK changes nothing for a regular file's reads).
    let file = std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(cannot)?;
    if !file.metadata().is_ok_and(|m| m.is_file()) {
        return Err("cannot open: not a regular file".into());
    }
    let names_of = file.try_clone().map_err(cannot)?;
    // the count the archive declares, before the zip reader parses (and allocates for) every entry
    if let Some(n) = declared_entries(&names_of, meta.len())
        && n > MAX_ARCHIVE_ENTRIES
    {
        return Err(format!("the {kind} archive has {n} entries, more than the limit of {MAX_ARCHIVE_ENTRIES}").into());
    }
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("not a valid {kind} (zip) archive, or a truncated one: {e}"))?;
    if zip.offset() != 0 {
        return Err(format!(
            "the {kind} archive is truncated or damaged: its own directory is missing ({} bytes precede the only zip directory found, an archive stored inside it)",
            zip.offset()
        )
        .into());
    }
    if zip.len() > MAX_ARCHIVE_ENTRIES {
        return Err(format!("the {kind} archive has {} entries, more than the limit of {MAX_ARCHIVE_ENTRIES}", zip.len()).into());
    }
    if let Some(total) = zip.decompressed_size()
        && total > u128::from(MAX_ARCHIVE_BYTES)
    {
        return Err(format!("the {kind} archive unpacks to {total} bytes, more than the limit of {MAX_ARCHIVE_BYTES}").into());
    }
    check_entries(&mut zip, &names_of)?;
    Ok(zip)
}

/// The entries a zip can hold and a folder cannot, each named as such before anything is
/// unpacked: a symbolic link (an FMU's or SSP's files are files: a link would be followed out
/// of the unpacked folder, or written as a file holding its target's name), a name twice (which
/// one would be used? the zip reader keeps the last one silently), a name with backslashes
/// (APPNOTE 4.4.17: the separator is '/'; in a zip made on Windows with '\\' nothing is in a
/// folder). The names are read from the central directory itself, where a duplicate is still
/// there.
fn check_entries(zip: &mut zip::ZipArchive<std::fs::File>, file: &std::fs::File) -> Result<(), String> {
    let mut names = std::collections::HashSet::new();
    let all = central_names(file, zip.central_directory_start())?;
    for name in &all {
        if name.contains('\\') {
            return Err(format!("entry '{name}' uses backslashes (a zip made on Windows?): zip entries are separated by '/'"));
        }
        if !names.insert(name.trim_end_matches('/').to_owned()) {
            return Err(format!("entry '{name}' appears twice in the archive"));
        }
    }
    // a file entry that another entry's path takes as a folder: one name cannot be both
    let files: std::collections::HashSet<&str> = all.iter().filter(|n| !n.ends_with('/')).map(String::as_str).collect();
    for name in &all {
        let mut folders = name.trim_end_matches('/').match_indices('/').map(|(i, _)| &name[..i]);
        if let Some(file) = folders.find(|f| files.contains(f)) {
            let what = match zip.index_for_name(file) {
                Some(i) if zip.by_index_raw(i).is_ok_and(|e| e.is_symlink()) => format!("a symbolic link (to '{}')", link_target(zip, i)),
                _ => "a file".to_owned(),
            };
            return Err(format!("entry '{file}' is {what}, and the entry '{name}' puts it in a folder of that name"));
        }
    }
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| format!("zip entry {i}: {e}"))?;
        if !entry.is_symlink() {
            continue;
        }
        let name = entry.name().to_owned();
        drop(entry);
        return Err(format!("entry '{name}' is a symbolic link (to '{}'); an archive's entries must be files or folders", link_target(zip, i)));
    }
    Ok(())
}

/// The target of the symbolic link entry `i`, escaped for a message: its content (a path,
/// short), at most 4 KB of it read.
fn link_target(zip: &mut zip::ZipArchive<std::fs::File>, i: usize) -> String {
    let mut target = Vec::new();
    if let Ok(e) = zip.by_index(i) {
        let _ = std::io::Read::read_to_end(&mut std::io::Read::take(e, 4096), &mut target);
    }
    String::from_utf8_lossy(&target).escape_default().to_string()
}

/// The number of entries the end of central directory record declares (APPNOTE 4.3.16: the
/// last 22 bytes of the archive, or before a comment of up to 65 535 bytes; where it says
/// 0xFFFF, the zip64 end record's count, 4.3.14-15); `None` where neither is found (the zip
/// reader's own count is checked then).
fn declared_entries(file: &std::fs::File, len: u64) -> Option<usize> {
    use std::io::{Read as _, Seek as _};
    let mut r = file;
    let mut read_at = |offset: u64, n: u64| -> Option<Vec<u8>> {
        r.seek(std::io::SeekFrom::Start(offset)).ok()?;
        let mut buf = Vec::new();
        (&mut r).take(n).read_to_end(&mut buf).ok()?;
        Some(buf)
    };
    let tail = len.min(22 + 65_535);
    let buf = read_at(len - tail, tail)?;
    let at = buf.len().checked_sub(22)?;
    let eocd = (0..=at).rev().find(|&i| buf[i..i + 4] == [0x50, 0x4b, 0x05, 0x06])?;
    let n = u16::from_le_bytes([buf[eocd + 10], buf[eocd + 11]]);
    let count = if n != u16::MAX {
        Some(usize::from(n))
    } else {
        // the zip64 locator: 20 bytes before, with the zip64 end record's offset
        let loc = buf.get(eocd.checked_sub(20)?..eocd)?;
        let offset = (loc[..4] == [0x50, 0x4b, 0x06, 0x07]).then(|| u64::from_le_bytes(loc[8..16].try_into().unwrap_or_default()))?;
        let rec = read_at(offset, 56)?;
        (rec.len() == 56 && rec[..4] == [0x50, 0x4b, 0x06, 0x06]).then(|| u64::from_le_bytes(rec[32..40].try_into().unwrap_or_default())).map(|n| usize::try_from(n).unwrap_or(usize::MAX))
    };
    r.seek(std::io::SeekFrom::Start(0)).ok()?;
    count
}

/// The names of the central directory's file headers (APPNOTE 4.3.12), from `start`, at most
/// [`MAX_ARCHIVE_ENTRIES`] + 1 of them.
fn central_names(file: &std::fs::File, start: u64) -> Result<Vec<String>, String> {
    use std::io::{Read as _, Seek as _};
    let mut r = std::io::BufReader::new(file);
    r.seek(std::io::SeekFrom::Start(start)).map_err(|e| format!("reading the zip directory: {e}"))?;
    let mut names = Vec::new();
    let mut header = [0u8; 46];
    while names.len() <= MAX_ARCHIVE_ENTRIES && r.read_exact(&mut header).is_ok() && header[..4] == [0x50, 0x4b, 0x01, 0x02] {
        let field = |at: usize| u64::from(u16::from_le_bytes([header[at], header[at + 1]]));
        let (name_len, rest) = (field(28), field(30) + field(32));
        let mut name = Vec::new();
        (&mut r).take(name_len).read_to_end(&mut name).map_err(|e| format!("reading the zip directory: {e}"))?;
        r.seek_relative(i64::try_from(rest).unwrap_or(0)).map_err(|e| format!("reading the zip directory: {e}"))?;
        names.push(String::from_utf8_lossy(&name).into_owned());
    }
    Ok(names)
}

/// A fresh file `path` for writing: whatever is at the name (a stale file of a killed run,
/// a planted symbolic link, a FIFO) is removed first, never opened, and the file is created
/// with `O_EXCL|O_NOFOLLOW`, so it is the one this call made. A folder at the name is refused.
/// Its mode is 0666 less the umask the process started with ([`guard::umask_at_start`]), not
/// one an FMU set since (`umask(0)` would make the results writable by anyone).
pub fn create_fresh(path: &Path) -> Result<std::fs::File, OsFailure> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let shown = path.display();
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => return Err(format!("{shown} is a folder: a file of that name is written here (move the folder away)").into()),
        Ok(_) => std::fs::remove_file(path).map_err(|e| OsFailure::io(format!("{shown}: cannot replace it: {e}"), &e))?,
        Err(_) => {}
    }
    std::fs::OpenOptions::new().write(true).create_new(true).custom_flags(libc::O_NOFOLLOW).mode(0o666 & !guard::umask_at_start()).open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            format!("{shown} appeared again while it was replaced (another process writes into its folder): refused").into()
        } else {
            OsFailure::io(format!("{shown}: {e}"), &e)
        }
    })
}

/// A failure of the importer's (or its application's) own work on a file or on the process,
/// with the OS error it failed with where the OS gave one: the number, taken where the call
/// failed, tells a machine's failure (a full disk, too few descriptors) from any other,
/// whatever a message says (an FMU's words are never one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OsFailure {
    /// What failed, naming the file.
    pub message: String,
    /// The OS error (errno), if the failure is one.
    pub errno: Option<i32>,
}

impl OsFailure {
    /// `message`, of the OS error `e`.
    pub fn io(message: String, e: &std::io::Error) -> OsFailure {
        OsFailure { message, errno: e.raw_os_error() }
    }
}

impl From<String> for OsFailure {
    /// A failure that is no OS error (a refusal, a check).
    fn from(message: String) -> Self {
        OsFailure { message, errno: None }
    }
}

impl From<&str> for OsFailure {
    fn from(message: &str) -> Self {
        OsFailure { message: message.to_owned(), errno: None }
    }
}

impl From<OsFailure> for String {
    fn from(f: OsFailure) -> Self {
        f.message
    }
}

impl From<&Error> for OsFailure {
    /// The failure `e`, its OS error ([`Error::errno`]) kept.
    fn from(e: &Error) -> Self {
        OsFailure { message: e.to_string(), errno: e.errno() }
    }
}

impl std::fmt::Display for OsFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl Error {
    /// The OS error that the importer's own work on an FMU or archive failed with
    /// ([`Error::Load`], [`Error::Archive`]), if any: never taken from a message.
    pub fn errno(&self) -> Option<i32> {
        match self {
            Error::Load { errno, .. } | Error::Archive { errno, .. } => *errno,
            _ => None,
        }
    }
}

/// Copies the entry `name` of the archive `archive` to `out`, at most [`MAX_ENTRY_BYTES`] and
/// `budget` (what the archive may still unpack, decreased): an entry larger than its header
/// says is caught too. The error is an [`Error::Archive`] naming `archive` (and `into`, the
/// file `out` writes, when writing failed).
pub fn copy_bounded(entry: &mut impl std::io::Read, archive: &Path, name: &str, out: &mut dyn std::io::Write, into: &Path, budget: &mut u64) -> Result<(), Error> {
    copy_limited(entry, name, out, into, budget).map_err(|f| Error::Archive { path: archive.to_path_buf(), message: f.message, errno: f.errno })
}

fn copy_limited(entry: &mut impl std::io::Read, name: &str, out: &mut dyn std::io::Write, into: &Path, budget: &mut u64) -> Result<(), OsFailure> {
    let limit = MAX_ENTRY_BYTES.min(*budget);
    // (through a buffer of COPY_BUFFER bytes, which std::io::copy reads into: a library of
    // 1 MB in 4 writes, not in 128 of 8 kB)
    let mut out = std::io::BufWriter::with_capacity(COPY_BUFFER, WriteSide { out, failed: false });
    let copied = std::io::copy(&mut std::io::Read::take(entry, limit + 1), &mut out).and_then(|n| std::io::Write::flush(&mut out).map(|()| n));
    // (taken apart, not dropped: what a failed write left in the buffer is not written again)
    let (side, _unwritten) = out.into_parts();
    let failed = side.failed;
    let n = copied.map_err(|e| {
        // a write that fails is the destination's (a full or read-only temporary folder), a
        // read that fails the archive's
        if failed { OsFailure::io(format!("extracting '{name}' to {}: {e}", into.display()), &e) } else { format!("extracting '{name}': {e}").into() }
    })?;
    if n > limit {
        return Err(if limit == MAX_ENTRY_BYTES {
            format!("'{name}' unpacks to more than the limit of {MAX_ENTRY_BYTES} bytes per file")
        } else {
            format!("the archive unpacks to more than the limit of {MAX_ARCHIVE_BYTES} bytes (at '{name}')")
        }
        .into());
    }
    *budget -= n;
    Ok(())
}

/// The buffer an archive's entry is unpacked through \[bytes\].
const COPY_BUFFER: usize = 256 << 10;

/// A writer that tells whether a write failed (not the reader that fed it).
struct WriteSide<'a> {
    out: &'a mut dyn std::io::Write,
    failed: bool,
}

impl std::io::Write for WriteSide<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf).inspect_err(|_| self.failed = true)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush().inspect_err(|_| self.failed = true)
    }
}

/// The lock file of a [`PrivateDir`]: held (`flock`) by the process that made the folder, for
/// as long as the folder is in use.
pub const LOCK_FILE: &str = ".lock";

/// A private temporary folder, removed when dropped, that its process holds locked (an
/// exclusive `flock` on [`LOCK_FILE`] inside it) while it lives: the lock, not a process id,
/// tells a live folder from an abandoned one, whichever PID namespace the process runs in.
pub struct PrivateDir {
    dir: tempfile::TempDir,
    /// Held while the folder lives (None only while it is removed).
    lock: Option<std::fs::File>,
}

impl PrivateDir {
    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for PrivateDir {
    fn drop(&mut self) {
        // Removed by path, one descriptor at a time, with the lock still held: a run that
        // failed for want of descriptors (`ulimit -n`) has few left, where a removal that
        // opens each level of the tree (the standard library's, `TempDir`'s own, after this
        // one) fails and would leave the folder to the next run's cleaner. With none left at
        // all, the lock's own is given up for it (a cleaner that takes the lock meanwhile
        // removes the same folder).
        remove_locked(self.dir.path());
        if std::fs::symlink_metadata(self.dir.path()).is_ok() {
            drop(self.lock.take());
            remove_locked(self.dir.path());
        }
    }
}

/// Removes the locked folder `dir` ([`PrivateDir`]) by path ([`remove_by_path`]), its
/// [`LOCK_FILE`] last: a removal cut short (the process killed meanwhile, a cleaner's or the
/// run's own) leaves a folder that still has its lock file, which the next run's cleaner takes
/// and removes, where one without it would be taken for a folder being made and left for ever.
/// (Only the empty folder is left without it, between the lock file's removal and its own.)
fn remove_locked(dir: &Path) {
    remove_contents(dir, Some(LOCK_FILE));
    let _ = std::fs::remove_file(dir.join(LOCK_FILE));
    let _ = std::fs::remove_dir(dir);
}

/// Removes the folder `dir` and what it holds, by path: each folder's entries are listed (its
/// descriptor closed) before any is removed, so that at most one descriptor is open at a time.
/// A symbolic link is removed, never followed. What cannot be removed is left.
fn remove_by_path(dir: &Path) {
    remove_contents(dir, None);
    let _ = std::fs::remove_dir(dir);
}

/// What the folder `dir` holds, removed as [`remove_by_path`] removes it, but its entry `keep`.
fn remove_contents(dir: &Path, keep: Option<&str>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let entries: Vec<(PathBuf, bool)> = entries
        .flatten()
        .filter(|e| keep.is_none_or(|k| e.file_name() != k))
        .map(|e| (e.path(), e.file_type().is_ok_and(|t| t.is_dir())))
        .collect();
    for (path, is_dir) in entries {
        if is_dir {
            remove_by_path(&path);
        } else {
            let _ = std::fs::remove_file(&path);
        }
    }
}

/// A temporary folder `<kind>-<pid>-XXXXXX` (removed when dropped), locked while it lives. The
/// first call for a kind in a process also removes the folders of that kind that were
/// abandoned (a run ended by SIGKILL cannot clean up after itself): see [`sweep_abandoned`].
pub fn private_tempdir(kind: &str) -> std::io::Result<PrivateDir> {
    static SWEPT: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    if let Ok(mut swept) = SWEPT.lock()
        && !swept.iter().any(|k| k == kind)
    {
        swept.push(kind.to_owned());
        sweep_abandoned(&std::env::temp_dir(), kind);
    }
    let dir = tempfile::Builder::new().prefix(&format!("{kind}-{}-", std::process::id())).tempdir()?;
    // Locked under another name, then renamed: a LOCK_FILE that exists is one that is (or was)
    // held, so a cleaner never takes the lock of a folder being made.
    let fresh = dir.path().join(".lock.new");
    let lock = std::fs::OpenOptions::new().write(true).create_new(true).open(&fresh)?;
    flock(&lock, libc::LOCK_EX)?;
    std::fs::rename(&fresh, dir.path().join(LOCK_FILE))?;
    Ok(PrivateDir { dir, lock: Some(lock) })
}

fn flock(file: &std::fs::File, op: c_int) -> std::io::Result<()> {
    use std::os::fd::AsRawFd as _;
    // SAFETY: flock on a descriptor the file owns.
    if unsafe { libc::flock(file.as_raw_fd(), op) } == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
}

/// The private temporary folder ([`private_tempdir`]: `<kind>-<pid>-*` in the temporary folder,
/// holding a [`LOCK_FILE`]) that `path` lies in, links resolved, if any: such a folder and all
/// it holds is removed when its run ends (or by a later run's cleaner, once abandoned), so a
/// user's output folder there would go with it.
pub fn inside_private_tempdir(path: &Path) -> Option<PathBuf> {
    let tmp = std::fs::canonicalize(std::env::temp_dir()).ok()?;
    // the deepest part of `path` that exists, its links resolved, and the rest as given
    let existing = path.ancestors().find_map(|a| std::fs::canonicalize(a).ok().map(|c| (a, c)))?;
    let full = existing.1.join(path.strip_prefix(existing.0).unwrap_or(Path::new("")));
    let below = full.strip_prefix(&tmp).ok()?;
    let first = below.components().next()?;
    let name = first.as_os_str().to_str()?;
    // `<kind>-<pid>-XXXXXX` (tempfile's six random characters)
    let parts: Vec<&str> = name.rsplitn(3, '-').collect();
    let private = matches!(parts[..], [random, pid, kind] if random.len() == 6 && random.bytes().all(|b| b.is_ascii_alphanumeric())
        && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && !kind.is_empty());
    let dir = tmp.join(name);
    (private && std::fs::symlink_metadata(dir.join(LOCK_FILE)).is_ok_and(|m| m.is_file())).then_some(dir)
}

/// Removes the abandoned `dir/<kind>-<pid>-*` folders of this user: those whose [`LOCK_FILE`]
/// no process holds (taken here, without waiting, and held while the folder is removed). A
/// folder whose lock is held is in use, whatever its recorded pid; one with no lock file is
/// being made (or was made by a version that kept none) and is left alone.
pub fn sweep_abandoned(dir: &Path, kind: &str) {
    use std::os::unix::fs::{MetadataExt as _, OpenOptionsExt as _};
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    // SAFETY: getuid has no preconditions.
    let uid = unsafe { libc::getuid() };
    for e in entries.flatten() {
        let name = e.file_name();
        let ours_by_name = name.to_str().and_then(|n| n.strip_prefix(kind)).and_then(|n| n.strip_prefix('-')).and_then(|n| n.split_once('-')).is_some_and(|(p, _)| p.parse::<u32>().is_ok());
        // (the entry's own metadata: a symbolic link is not followed)
        if !ours_by_name || !e.metadata().is_ok_and(|m| m.is_dir() && m.uid() == uid) {
            continue;
        }
        let lock = std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK).open(e.path().join(LOCK_FILE));
        let Ok(lock) = lock else { continue };
        if lock.metadata().is_ok_and(|m| m.is_file()) && flock(&lock, libc::LOCK_EX | libc::LOCK_NB).is_ok() {
            remove_locked(&e.path());
        }
    }
}

/// The FMU's status codes (any other integer an FMU may return is `Invalid`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// `fmi2OK`: all well.
    Ok,
    /// `fmi2Warning`: done, but something looks wrong (the log says what).
    Warning,
    /// `fmi2Discard`: the call's result cannot be used (from `fmi2DoStep`: the step was not
    /// completed).
    Discard,
    /// `fmi2Error`: the call failed; the instance may still be freed.
    Error,
    /// `fmi2Fatal`: the FMU cannot be used any more.
    Fatal,
    /// `fmi2Pending`: an asynchronous step is running (never asked for by this master).
    Pending,
    /// A code the standard does not define.
    Invalid(i32),
}

impl Status {
    /// The status as an error message names it: its name, or the code where it is none the
    /// standard defines.
    pub fn shown(&self) -> String {
        match self {
            Status::Invalid(code) => format!("{code}, which is no status of the standard (0 to 5)"),
            other => format!("{other:?}"),
        }
    }
}

impl From<c_int> for Status {
    fn from(s: c_int) -> Self {
        match s {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            other => Status::Invalid(other),
        }
    }
}

/// A message the FMU sent to the logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// The instance name the FMU gave (at most 256 bytes kept).
    pub instance: String,
    /// The status of the message.
    pub status: Status,
    /// Its log category (at most 256 bytes kept).
    pub category: String,
    /// The text.
    pub message: String,
}

/// Every error of this crate: each names the FMU file or the instance (or, for SSP, the file),
/// and what went wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An FMU that cannot be opened: not an archive, a bad model description, no binary for
    /// this platform, a library that does not load or lacks a function.
    #[error("{fmu}: {message}")]
    Load {
        /// The FMU file (as named to [`Fmu::open_as`]).
        fmu: PathBuf,
        /// What is wrong.
        message: String,
        /// The OS error (errno) that the importer's own work on it failed with, where the OS
        /// gave one (unpacking it, reading its files, the loader's for its library): what
        /// tells a machine's failure from the FMU's, whatever the message says.
        errno: Option<i32>,
    },
    /// An FMU function that returned an error status.
    #[error("FMU instance '{instance}': {call} returned {} at t = {time} s{log}", .status.shown())]
    Call {
        /// The instance name.
        instance: String,
        /// The FMI function called.
        call: &'static str,
        /// What it returned.
        status: Status,
        /// The simulation time of the call \[s\].
        time: f64,
        /// The last messages the FMU logged, as text lines (empty if none).
        log: String,
    },
    /// What this master refuses or cannot do, for an instance or a system: an unknown
    /// variable, a value of the wrong type, an answer of the FMU it cannot use, options that
    /// cannot be run, results that cannot be written.
    #[error("FMU instance '{instance}': {message}")]
    Usage {
        /// The instance (or system) name.
        instance: String,
        /// What is wrong.
        message: String,
    },
    /// A value of an instance that cannot be used (e.g. an output that is not a finite number).
    #[error("component '{instance}' ({}): {message}", fmu.display())]
    Value {
        /// The component (instance) name.
        instance: String,
        /// Its FMU file.
        fmu: PathBuf,
        /// What is wrong with the value.
        message: String,
    },
    /// An SSP archive or system structure that cannot be read or written ([`ssp`]): the
    /// message names the file (and, where it can, the element, line and column).
    #[error("{0}")]
    Ssp(String),
    /// A zip archive (FMU or SSP) that cannot be read or unpacked within the limits
    /// ([`open_archive`], [`copy_bounded`]).
    #[error("{}: {message}", path.display())]
    Archive {
        /// The archive.
        path: PathBuf,
        /// What is wrong.
        message: String,
        /// The OS error (errno) that reading or unpacking it failed with, where the OS gave one.
        errno: Option<i32>,
    },
    /// A model description that cannot be read ([`parse_model_description`]); it names its
    /// origin, and where it can the line and column.
    #[error(transparent)]
    Description(#[from] fmi_model_description::Error),
}

type Comp = *mut c_void;
type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

#[repr(C)]
struct Callbacks {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    component_environment: *mut c_void,
}

unsafe extern "C" {
    fn fmi_glue_logger(env: *mut c_void, instance: *const c_char, status: c_int, category: *const c_char, message: *const c_char, ...);
}

type SinkFn = extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char);

/// `componentEnvironment` as the C shim reads it.
#[repr(C)]
struct LogEnv {
    sink: SinkFn,
    user: *mut c_void,
}

fn c_text(s: *const c_char) -> String {
    if s.is_null() {
        return String::new();
    }
    // SAFETY: the shim passes NUL-terminated strings.
    unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
}

/// The most messages kept from the start of an instance's log, and from its end: an FMU that
/// logs at every step would otherwise grow the master's memory without limit. With the
/// shim's 8 KB per message, at most about 1 MB an instance.
pub const LOG_KEPT_FIRST: usize = 50;
/// See [`LOG_KEPT_FIRST`].
pub const LOG_KEPT_LAST: usize = 50;
/// The longest instance name or category kept from a message [bytes].
const LOG_MAX_LABEL: usize = 256;

/// The messages of one instance: the first [`LOG_KEPT_FIRST`], the last [`LOG_KEPT_LAST`] and
/// how many were left out between them.
#[derive(Debug, Default)]
struct LogBuffer {
    first: Vec<LogMessage>,
    last: std::collections::VecDeque<LogMessage>,
    left_out: u64,
}

impl LogBuffer {
    fn push(&mut self, m: LogMessage) {
        if self.first.len() < LOG_KEPT_FIRST {
            self.first.push(m);
            return;
        }
        if self.last.len() == LOG_KEPT_LAST {
            self.last.pop_front();
            self.left_out += 1;
        }
        self.last.push_back(m);
    }

    /// How many messages the FMU logged (kept or not).
    fn count(&self) -> u64 {
        (self.first.len() + self.last.len()) as u64 + self.left_out
    }

    /// The texts kept, in order, with a line saying how many were left out where they were.
    fn texts(&self) -> Vec<String> {
        let mut out: Vec<String> = self.first.iter().map(|m| m.message.clone()).collect();
        if self.left_out > 0 {
            out.push(format!("… {} messages left out …", self.left_out));
        }
        out.extend(self.last.iter().map(|m| m.message.clone()));
        out
    }

    /// The last `n` texts kept.
    fn last_texts(&self, n: usize) -> Vec<String> {
        let all: Vec<&LogMessage> = self.first.iter().chain(self.last.iter()).collect();
        all[all.len().saturating_sub(n)..].iter().map(|m| m.message.clone()).collect()
    }
}

/// At most `max` bytes of `s`, cut at a character boundary.
fn truncated(mut s: String, max: usize) -> String {
    if s.len() > max {
        let mut end = max;
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.truncate(end);
    }
    s
}

extern "C" fn sink(user: *mut c_void, instance: *const c_char, status: c_int, category: *const c_char, message: *const c_char) {
    // SAFETY: user is the slave's boxed log, alive while the instance exists.
    let log = unsafe { &*(user as *const RefCell<LogBuffer>) };
    if let Ok(mut log) = log.try_borrow_mut() {
        log.push(LogMessage {
            instance: truncated(c_text(instance), LOG_MAX_LABEL),
            status: Status::from(status),
            category: truncated(c_text(category), LOG_MAX_LABEL),
            message: c_text(message),
        });
    }
}

/// The FMI 2.0 functions the master calls, resolved from the shared library (FMI 3.0's: [`fmi3::Api`]).
#[allow(clippy::type_complexity)]
struct Api {
    instantiate: unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const Callbacks, c_int, c_int) -> Comp,
    free_instance: unsafe extern "C" fn(Comp),
    setup_experiment: unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    enter_initialization_mode: unsafe extern "C" fn(Comp) -> c_int,
    exit_initialization_mode: unsafe extern "C" fn(Comp) -> c_int,
    terminate: unsafe extern "C" fn(Comp) -> c_int,
    reset: unsafe extern "C" fn(Comp) -> c_int,
    get_real: unsafe extern "C" fn(Comp, *const u32, usize, *mut f64) -> c_int,
    set_real: unsafe extern "C" fn(Comp, *const u32, usize, *const f64) -> c_int,
    get_integer: unsafe extern "C" fn(Comp, *const u32, usize, *mut c_int) -> c_int,
    set_integer: unsafe extern "C" fn(Comp, *const u32, usize, *const c_int) -> c_int,
    get_boolean: unsafe extern "C" fn(Comp, *const u32, usize, *mut c_int) -> c_int,
    set_boolean: unsafe extern "C" fn(Comp, *const u32, usize, *const c_int) -> c_int,
    get_string: unsafe extern "C" fn(Comp, *const u32, usize, *mut *const c_char) -> c_int,
    set_string: unsafe extern "C" fn(Comp, *const u32, usize, *const *const c_char) -> c_int,
    do_step: unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int,
    get_boolean_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    get_real_status: unsafe extern "C" fn(Comp, c_int, *mut f64) -> c_int,
}

/// `fmi2StatusKind` values.
pub(crate) const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
pub(crate) const FMI2_TERMINATED: c_int = 3;

/// How an `fmi2DoStep` ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// The step was completed (`fmi2OK` or `fmi2Warning`).
    Completed,
    /// The FMU answered `fmi2Discard` and wants the simulation to end (`fmi2GetBooleanStatus(
    /// fmi2Terminated)` true, or the FMU cannot tell): its values are valid up to the step's
    /// start; `last_successful_time` is what `fmi2GetRealStatus(fmi2LastSuccessfulTime)` said.
    Terminated {
        /// The time up to which the FMU's values are valid, if it said.
        last_successful_time: Option<f64>,
    },
}

/// Every function an FMI 2.0 Co-Simulation FMU must export.
pub const REQUIRED_SYMBOLS: [&str; 34] = [
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
];

/// The functions of an FMU, of its FMI version.
enum Binding {
    Fmi2(Api),
    Fmi3(fmi3::Api),
}

/// An opened FMU: its extracted folder, model description and loaded library.
pub struct Fmu {
    path: PathBuf,
    dir: PrivateDir,
    md: ModelDescription,
    handle: *mut c_void,
    api: Binding,
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: handle came from dlopen; every Slave borrows the Fmu, so none is alive.
        unsafe { libc::dlclose(self.handle) };
    }
}

/// The library `path` (named `so` in messages) is an ELF shared object of this process's class
/// and machine (the ELF header, System V gABI: `e_ident[EI_CLASS]` at 4, `e_machine` at 18):
/// dlopen's own words for another machine's library are "cannot open shared object file: No
/// such file or directory", for a file that is there.
fn check_elf(path: &Path, so: &str) -> Result<(), String> {
    let mut head = [0u8; 20];
    let read = std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head));
    if read.is_err() || head[..4] != *b"\x7fELF" {
        return Err(format!("{so} is not a shared library (no ELF header)"));
    }
    let bits = if cfg!(target_pointer_width = "64") { 2 } else { 1 };
    if head[4] != bits {
        let (it, me) = if head[4] == 1 { (32, 64) } else { (64, 32) };
        return Err(format!("{so} is a {it}-bit library; this process is {me}-bit"));
    }
    let machine = u16::from_le_bytes([head[18], head[19]]);
    let name = match machine {
        3 => "x86",
        40 => "arm",
        62 => "x86_64",
        183 => "aarch64",
        243 => "riscv64",
        _ => "",
    };
    let here = std::env::consts::ARCH;
    if !name.is_empty() && name != here || name.is_empty() && matches!(here, "x86_64" | "aarch64") {
        let it = if name.is_empty() { format!("the ELF machine {machine}") } else { name.to_owned() };
        return Err(format!("{so} is built for {it}, not for this machine ({here})"));
    }
    Ok(())
}

/// `x` as a message shows it: in exponent form where the plain one would run to dozens of
/// digits (1e300 s, a step of 1e-300 s, a value that overflows a transformation).
pub fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-6..1e15).contains(&x.abs()) { format!("{x:e}") } else { format!("{x}") }
}

/// A name that is one file in one folder: not empty, no separator, not `.` or `..`, no NUL or
/// other control character.
pub fn plain_file_name(s: &str) -> bool {
    !s.is_empty() && s != "." && s != ".." && !s.contains(['/', '\\']) && !s.contains(char::is_control) && !s.starts_with('~')
}

impl Fmu {
    /// Opens `path`: unzips it safely, checks the model description and loads the library.
    pub fn open(path: &Path) -> Result<Fmu, Error> {
        Fmu::open_as(path, path)
    }

    /// [`Fmu::open`], naming the FMU `name` in every message (e.g. `system.ssp/resources/X.fmu`
    /// for an FMU that was extracted from an SSP into a temporary folder).
    pub fn open_as(path: &Path, name: &Path) -> Result<Fmu, Error> {
        Fmu::open_known(path, name, None)
    }

    /// [`Fmu::open_as`] with the description `known` gives (its text and that text parsed by
    /// [`parse_model_description`], as a caller that read the archive before had it), taken
    /// where the archive's description is that text, byte for byte (parsed again otherwise);
    /// every check of it is made as after a parse.
    pub fn open_known(path: &Path, name: &Path, known: Option<(String, ModelDescription)>) -> Result<Fmu, Error> {
        let failed = |f: OsFailure| Error::Load { fmu: name.to_path_buf(), message: f.message, errno: f.errno };
        let err = |message: String| failed(message.into());
        let os = |message: String, e: &std::io::Error| failed(OsFailure::io(message, e));
        let mut zip = open_zip(path, "FMU").map_err(failed)?;
        let mut budget = MAX_ARCHIVE_BYTES;
        let dir = private_tempdir("cosim-fmu").map_err(|e| os(format!("cannot create a temporary folder: {e}"), &e))?;
        for i in 0..zip.len() {
            let mut entry = zip.by_index(i).map_err(|e| err(format!("zip entry {i}: {e}")))?;
            let Some(rel) = entry.enclosed_name() else {
                return Err(err(format!("zip entry '{}' would be written outside the FMU's folder", entry.name())));
            };
            let dest = dir.path().join(rel);
            if entry.is_dir() {
                std::fs::create_dir_all(&dest).map_err(|e| os(format!("{}: {e}", dest.display()), &e))?;
                continue;
            }
            if let Some(parent) = dest.parent() {
                std::fs::create_dir_all(parent).map_err(|e| os(format!("{}: {e}", parent.display()), &e))?;
            }
            if entry.size() > MAX_ENTRY_BYTES {
                return Err(err(format!("'{}' unpacks to {} bytes, more than the limit of {MAX_ENTRY_BYTES} bytes per file", entry.name(), entry.size())));
            }
            let name = entry.name().to_owned();
            let mut out = std::fs::File::create(&dest).map_err(|e| os(format!("{}: {e}", dest.display()), &e))?;
            copy_limited(&mut entry, &name, &mut out, &dest, &mut budget).map_err(failed)?;
        }
        let md_path = dir.path().join("modelDescription.xml");
        if !md_path.is_file() {
            return Err(err("the archive has no modelDescription.xml".into()));
        }
        if md_path.metadata().map_or(0, |m| m.len()) > MAX_MODEL_DESCRIPTION_BYTES {
            return Err(err(format!("modelDescription.xml is more than the limit of {MAX_MODEL_DESCRIPTION_BYTES} bytes")));
        }
        let bytes = std::fs::read(&md_path).map_err(|e| os(format!("modelDescription.xml: {e}"), &e))?;
        let xml = utf8_text(bytes, "modelDescription.xml").map_err(err)?;
        // The version first: an FMI 1.0 or 3.0 description does not parse as FMI 2.0.
        let version = fmi_version(&xml).ok_or_else(|| err("modelDescription.xml has no fmiModelDescription element with an fmiVersion".into()))?;
        let fmi3 = version == "3.0";
        if !fmi3 && version != "2.0" {
            let shown = if version.starts_with("1.") { "1.0" } else { version.as_str() };
            return Err(err(format!("FMI {shown} is not supported (fmiVersion={version}): this importer runs FMI 2.0 and 3.0 Co-Simulation FMUs")));
        }
        let md = match known {
            Some((text, md)) if text == xml => md,
            _ => parse_model_description(&xml, "modelDescription.xml").map_err(|e| err(e.to_string()))?,
        };
        // (the FMI 3.0 reader makes its own checks of names and value references)
        let problems = if fmi3 { md.check_values() } else { md.check_import() };
        if !problems.is_empty() {
            return Err(err(format!("modelDescription.xml: {}", problems.join("; "))));
        }
        let id = md
            .model_identifier()
            .ok_or_else(|| err("the FMU does not support Co-Simulation (no CoSimulation element)".into()))?
            .to_owned();
        if !plain_file_name(&id) {
            return Err(err(format!("the modelIdentifier '{}' is not a plain file name (no folders, no '..', no control characters): the library must be the FMU's own", id.escape_debug())));
        }
        // the platform folder: FMI 2.0's name, or FMI 3.0's tuple (FMI 3.0, 2.5.1.1)
        let platform = if fmi3 { format!("{}-linux", std::env::consts::ARCH) } else { "linux64".to_owned() };
        let so = format!("binaries/{platform}/{id}.so");
        let lib = dir.path().join(&so);
        if !lib.is_file() {
            return Err(err(format!("no binary for this platform: {so} is missing")));
        }
        check_elf(&lib, &so).map_err(err)?;
        let c_lib = CString::new(lib.as_os_str().as_encoded_bytes()).map_err(|e| err(e.to_string()))?;
        guard::install();
        let label = guard::Label::new(format!("FMU {}", name.display()));
        guard::phase(&format!("loading the library of FMU {} (dlopen runs its initializers)", name.display()));
        let in_call = guard::enter(&label, "loading its library (dlopen runs its initializers)", f64::NAN);
        // SAFETY: loading a library runs its initializers: that is what importing an FMU means.
        // (errno cleared first: what it holds after a failed load is the loader's)
        let handle = unsafe {
            *libc::__errno_location() = 0;
            libc::dlopen(c_lib.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL)
        };
        let errno = std::io::Error::last_os_error();
        drop(in_call);
        if handle.is_null() {
            // SAFETY: dlerror returns a message or NULL.
            let why = c_text(unsafe { libc::dlerror() });
            // the loader's OS error, where its message is of that error (a failure to open or
            // map a file: "…: cannot open shared object file: Too many open files"); a missing
            // symbol or library, whatever its name, is none
            let words = errno.to_string();
            let words = words.rsplit_once(" (os error").map_or(words.as_str(), |(w, _)| w);
            let errno = errno.raw_os_error().filter(|n| *n != 0 && why.ends_with(&format!(": {words}")));
            return Err(failed(OsFailure { message: format!("cannot load {so}: {why}"), errno }));
        }
        let required: &[&str] = if fmi3 { &fmi3::REQUIRED_SYMBOLS } else { &REQUIRED_SYMBOLS };
        let missing: Vec<&str> = required
            .iter()
            .copied()
            .filter(|s| {
                let name = CString::new(*s).unwrap_or_default();
                // SAFETY: handle is a live library handle.
                unsafe { libc::dlsym(handle, name.as_ptr()) }.is_null()
            })
            .collect();
        if !missing.is_empty() {
            // SAFETY: handle is live and unused.
            unsafe { libc::dlclose(handle) };
            return Err(err(format!("{so} does not export {}", missing.join(", "))));
        }
        macro_rules! sym {
            ($name:literal) => {{
                // SAFETY: the symbol exists (checked above) and has the standard's signature
                // (the target type is the Api field it is assigned to).
                #[allow(clippy::missing_transmute_annotations)]
                unsafe { std::mem::transmute::<*mut c_void, _>(libc::dlsym(handle, concat!($name, "\0").as_ptr().cast())) }
            }};
        }
        let api = if fmi3 {
            // SAFETY: handle is live and exports every required symbol (checked above).
            Binding::Fmi3(unsafe { fmi3::Api::resolve(handle) })
        } else {
            Binding::Fmi2(Api {
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
            terminate: sym!("fmi2Terminate"),
            reset: sym!("fmi2Reset"),
            get_real: sym!("fmi2GetReal"),
            set_real: sym!("fmi2SetReal"),
            get_integer: sym!("fmi2GetInteger"),
            set_integer: sym!("fmi2SetInteger"),
            get_boolean: sym!("fmi2GetBoolean"),
            set_boolean: sym!("fmi2SetBoolean"),
            get_string: sym!("fmi2GetString"),
            set_string: sym!("fmi2SetString"),
            do_step: sym!("fmi2DoStep"),
            get_boolean_status: sym!("fmi2GetBooleanStatus"),
            get_real_status: sym!("fmi2GetRealStatus"),
        })
        };
        Ok(Fmu { path: name.to_path_buf(), dir, md, handle, api })
    }

    /// The FMU file, as named when opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its model description (FMI 2.0, or FMI 3.0 read into the same types).
    pub fn model_description(&self) -> &ModelDescription {
        &self.md
    }

    /// The `file:` URI of the extracted `resources` folder.
    pub fn resource_uri(&self) -> String {
        let mut uri = String::from("file://");
        for b in self.dir.path().join("resources").as_os_str().as_encoded_bytes() {
            match *b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => uri.push(*b as char),
                other => uri.push_str(&format!("%{other:02X}")),
            }
        }
        uri
    }

    /// The value reference and type of a variable, by name.
    pub fn variable(&self, name: &str) -> Option<(u32, VarType)> {
        self.md.variable(name).and_then(|v| v.var_type().map(|t| (v.value_reference, t)))
    }
}

/// A model description of FMI 2.0 or 3.0 (by its `fmiVersion`), read into the one typed form;
/// `origin` names it in messages. (Nothing is checked beyond what reading needs: see
/// [`Fmu::open`] for an importer's checks.)
pub fn parse_model_description(xml: &str, origin: &str) -> Result<ModelDescription, Error> {
    match fmi_version(xml).as_deref() {
        Some("3.0") => fmi_model_description::fmi3::parse(xml, origin),
        _ => ModelDescription::parse(xml, origin),
    }
    .map_err(Error::Description)
}

/// The `fmiVersion` attribute of the root element of a model description (the one
/// [`parse_model_description`] reads it by), read without reading the rest.
pub fn fmi_version(xml: &str) -> Option<String> {
    let mut reader = quick_xml::Reader::from_str(xml);
    loop {
        match reader.read_event().ok()? {
            quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e) => {
                if e.local_name().as_ref() != b"fmiModelDescription" {
                    return None;
                }
                return e
                    .attributes()
                    .flatten()
                    .find(|a| a.key.as_ref() == b"fmiVersion")
                    .and_then(|a| a.unescape_value().ok().map(|v| v.trim().to_owned()));
            }
            quick_xml::events::Event::Eof => return None,
            _ => {}
        }
    }
}

/// A file's bytes as text: FMI's XML files are UTF-8 (FMI 2.0 section 2.2, FMI 3.0 section
/// 2.4.1). Text in another encoding is named as such where its byte order mark or its zero
/// bytes say so (UTF-16 or UTF-32, as some Windows tools write), not as a bad byte at an offset.
pub(crate) fn utf8_text(bytes: Vec<u8>, name: &str) -> Result<String, String> {
    String::from_utf8(bytes).map_err(|e| {
        let b = e.as_bytes();
        let wide = b.starts_with(&[0xFF, 0xFE]) || b.starts_with(&[0xFE, 0xFF]) || b.iter().take(64).any(|&c| c == 0);
        if wide {
            format!("{name} is not UTF-8 but a wide encoding (UTF-16 or UTF-32, by its byte order mark or its zero bytes): FMI requires UTF-8; save it as UTF-8")
        } else {
            format!("{name} is not UTF-8: {}", e.utf8_error())
        }
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn extraction_is_bounded_per_entry_and_in_all() {
        let mut budget = 10;
        let mut out = Vec::new();
        let zip = Path::new("x.fmu");
        copy_bounded(&mut &b"12345"[..], zip, "a", &mut out, zip, &mut budget).unwrap();
        assert_eq!((out.len(), budget), (5, 5));
        let e = copy_bounded(&mut &b"123456"[..], zip, "b", &mut out, zip, &mut budget).unwrap_err();
        assert!(matches!(&e, Error::Archive { path, .. } if path == zip), "{e:?}");
        assert_eq!(e.to_string(), format!("x.fmu: the archive unpacks to more than the limit of {MAX_ARCHIVE_BYTES} bytes (at 'b')"));
        // an entry larger than MAX_ENTRY_BYTES, whatever its header says, without allocating it
        let mut budget = MAX_ARCHIVE_BYTES;
        let e = copy_bounded(&mut std::io::Read::take(std::io::repeat(0), MAX_ENTRY_BYTES + 10), zip, "big", &mut std::io::sink(), zip, &mut budget).unwrap_err();
        assert_eq!(e.to_string(), format!("x.fmu: 'big' unpacks to more than the limit of {MAX_ENTRY_BYTES} bytes per file"));
    }

    #[test]
    fn the_log_keeps_its_first_and_last_messages_and_counts_the_rest() {
        let mut log = LogBuffer::default();
        let n = 100_000;
        for i in 0..n {
            log.push(LogMessage { instance: "b".into(), status: Status::Ok, category: "c".into(), message: format!("m{i}") });
        }
        assert_eq!(log.count(), n as u64);
        assert_eq!((log.first.len(), log.last.len()), (LOG_KEPT_FIRST, LOG_KEPT_LAST));
        let texts = log.texts();
        assert_eq!(texts.len(), LOG_KEPT_FIRST + 1 + LOG_KEPT_LAST);
        assert_eq!((texts[0].as_str(), texts[LOG_KEPT_FIRST - 1].as_str()), ("m0", "m49"));
        assert_eq!(texts[LOG_KEPT_FIRST], format!("… {} messages left out …", n - LOG_KEPT_FIRST - LOG_KEPT_LAST));
        assert_eq!(texts.last().unwrap(), &format!("m{}", n - 1));
        assert_eq!(log.last_texts(2), vec![format!("m{}", n - 2), format!("m{}", n - 1)]);
        assert_eq!(truncated("aé".repeat(200), 255).len(), 255);
        assert_eq!(truncated("é".repeat(200), 255).len(), 254);
    }

    #[test]
    fn a_description_in_utf16_is_named_as_such() {
        let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain("<?xml version=\"1.0\"?>".encode_utf16().flat_map(u16::to_le_bytes)).collect();
        let e = utf8_text(utf16, "modelDescription.xml").unwrap_err();
        assert!(e.contains("not UTF-8 but a wide encoding (UTF-16 or UTF-32"), "{e}");
        let e = utf8_text(b"<a name=\"\xE9\"/>".to_vec(), "modelDescription.xml").unwrap_err();
        assert!(e.starts_with("modelDescription.xml is not UTF-8: invalid utf-8"), "{e}");
        assert_eq!(utf8_text(b"<a/>".to_vec(), "x").unwrap(), "<a/>");
    }

    #[test]
    fn a_status_the_standard_does_not_define_is_named_as_such() {
        let e = |status| Error::Call { instance: "b".into(), call: "fmi2DoStep", status, time: 1.0, log: String::new() }.to_string();
        assert_eq!(e(Status::from(42)), "FMU instance 'b': fmi2DoStep returned 42, which is no status of the standard (0 to 5) at t = 1 s");
        assert_eq!(e(Status::from(3)), "FMU instance 'b': fmi2DoStep returned Error at t = 1 s");
    }

    #[test]
    fn a_model_identifier_is_a_plain_file_name() {
        assert!(plain_file_name("Battery"));
        // a line break too (an XML attribute's "&#10;": the library would be "Probe\n.so")
        for bad in ["", ".", "..", "../x", "/tmp/evil", "a\\b", "~x", "a\0b", "Probe\n", "a\tb"] {
            assert!(!plain_file_name(bad), "{bad:?}");
        }
    }

    #[test]
    fn only_complete_regular_archives_are_opened() {
        let e = open_archive(Path::new("/dev/zero"), "FMU").err().unwrap();
        assert!(matches!(&e, Error::Archive { path, .. } if path == Path::new("/dev/zero")), "{e:?}");
        assert_eq!(e.to_string(), "/dev/zero: cannot open: not a regular file");
        let dir = tempfile::tempdir().unwrap();
        // an archive stored inside another, whose own directory was cut off
        let inner = {
            let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
            z.start_file("x", zip::write::SimpleFileOptions::default()).unwrap();
            std::io::Write::write_all(&mut z, b"data").unwrap();
            z.finish().unwrap().into_inner()
        };
        let mut outer = vec![b'P', b'K', 3, 4];
        outer.extend_from_slice(&[0; 60]);
        outer.extend_from_slice(&inner);
        let p = dir.path().join("cut.ssp");
        std::fs::write(&p, &outer).unwrap();
        let e = open_archive(&p, ".ssp").err().unwrap().to_string();
        assert!(e.starts_with(&format!("{}: the .ssp archive", p.display())) && e.contains("the .ssp archive is truncated or damaged: its own directory is missing (64 bytes precede"), "{e}");
    }
}

#[cfg(test)]
mod sweep_tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A folder whose lock no process holds is removed, whatever its recorded pid; one whose
    /// lock another process holds stays though its recorded pid is gone (a run in another PID
    /// namespace); so do one without a lock file, other names, and this process's own.
    #[test]
    fn abandoned_folders_are_swept_by_their_lock() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let (live, gone, unlocked_alive) = (format!("cosim-fmu-{dead}-live"), format!("cosim-fmu-{dead}-gone"), format!("cosim-fmu-{}-mine", std::process::id()));
        for n in [&live, &gone, &unlocked_alive] {
            std::fs::create_dir(dir.path().join(n)).unwrap();
            std::fs::write(dir.path().join(n).join(LOCK_FILE), "").unwrap();
        }
        for n in [format!("cosim-fmu-{dead}-nolock"), "cosim-fmu-x-1".into(), format!("other-{dead}-a")] {
            std::fs::create_dir(dir.path().join(n)).unwrap();
        }
        // another process holds the live folder's lock: flock(1) of util-linux, then a sleep
        let held = dir.path().join(&live).join(LOCK_FILE);
        let mut holder = std::process::Command::new("flock")
            .args(["--nonblock", "--no-fork"])
            .arg(&held)
            .args(["sh", "-c", "echo locked; exec sleep 600"])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufRead::read_line(&mut std::io::BufReader::new(holder.stdout.take().unwrap()), &mut line).unwrap();
        assert_eq!(line.trim(), "locked");
        sweep_abandoned(dir.path(), "cosim-fmu");
        holder.kill().unwrap();
        holder.wait().unwrap();
        let mut left: Vec<String> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        left.sort();
        let mut want = vec![live, format!("cosim-fmu-{dead}-nolock"), "cosim-fmu-x-1".into(), format!("other-{dead}-a")];
        want.sort();
        // (this process's own unlocked folder is not a live one: its lock is free, so it goes)
        assert_eq!(left, want);
    }

    /// A folder made by [`private_tempdir`] is held locked while it lives: a cleanup (here, in
    /// the same process, through another descriptor) leaves it; it is gone when dropped.
    #[test]
    fn a_private_folder_is_locked_while_it_lives() {
        let d = private_tempdir("cosim-locktest").unwrap();
        let parent = d.path().parent().unwrap().to_path_buf();
        assert!(d.path().join(LOCK_FILE).is_file() && !d.path().join(".lock.new").exists());
        sweep_abandoned(&parent, "cosim-locktest");
        assert!(d.path().is_dir());
        let path = d.path().to_path_buf();
        drop(d);
        assert!(!path.exists());
    }

    /// A private folder's removal takes its lock file last: cut short before that (here: its
    /// contents removed, the lock file not yet), the folder still has the lock file by which the
    /// next run's cleaner finds it abandoned; the cleaner removes it the same way.
    #[test]
    fn a_removal_cut_short_leaves_the_lock_file_for_the_cleaner() {
        let parent = tempfile::tempdir().unwrap();
        let d = parent.path().join("cosim-cut-1-abcdef");
        std::fs::create_dir_all(d.join("documentation/deep")).unwrap();
        std::fs::create_dir(d.join("resources")).unwrap();
        for f in ["a", "documentation/index.html", "documentation/deep/b", "z"] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        std::fs::write(d.join(LOCK_FILE), "").unwrap();
        remove_contents(&d, Some(LOCK_FILE));
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, [LOCK_FILE]);
        sweep_abandoned(parent.path(), "cosim-cut");
        assert!(!d.exists());
    }
}
