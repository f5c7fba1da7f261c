//! The machine's failures in a sweep: a full disk or quota, a read-only folder, too few file
//! descriptors, no memory for a run's setup. They are not the case's result: a case that meets
//! one has no row (so that a resume runs it), no further case is started, and the sweep ends
//! with an error naming the error, the file and the case ([`MachineError`]).
//!
//! A failure is the machine's by its OS error number, taken where the master's own call failed
//! (unpacking an FMU, writing a run's files, starting a worker; the loader's errno where its
//! message is of that error: [`cosim::Error::errno`]) and carried up to here, through a
//! worker's reply too (`{"run_id", "machine", "errno"}`), never by the words of a message: an
//! FMU's own messages (logged, returned, printed) can never make one.

use crate::outdir::OsFailure;

/// The OS errors that are the machine's, not the case's, with their names.
const ERRNOS: [(i32, &str); 6] = [
    (libc::ENOSPC, "ENOSPC"),
    (libc::EDQUOT, "EDQUOT"),
    (libc::EROFS, "EROFS"),
    (libc::EMFILE, "EMFILE"),
    (libc::ENFILE, "ENFILE"),
    (libc::ENOMEM, "ENOMEM"),
];

/// A case that could not be run for a failure of the machine (an OS error of `ERRNOS`):
/// `message` names the file (or the process) and the OS error.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineError {
    pub message: String,
    /// The OS error (of `ERRNOS`; None only in a reply of a worker that did not give it).
    pub errno: Option<i32>,
}

/// Whether the OS error `errno` is the machine's ([`ERRNOS`]).
fn is_machines(errno: Option<i32>) -> bool {
    errno.is_some_and(|n| ERRNOS.iter().any(|(e, _)| *e == n))
}

impl MachineError {
    /// `f`, a failure of the master's own work (on a file it names: unpacking an FMU, writing
    /// a run's files, starting a worker), as a machine's error if its OS error is one of
    /// `ERRNOS`.
    pub fn of(f: &OsFailure) -> Option<MachineError> {
        is_machines(f.errno).then(|| MachineError { message: f.message.clone(), errno: f.errno })
    }

    /// `message`, of the OS error `e`, as a machine's error if `e` is one of `ERRNOS`.
    pub fn of_io(message: String, e: &std::io::Error) -> Result<MachineError, String> {
        MachineError::of(&OsFailure::io(message.clone(), e)).ok_or(message)
    }

    /// The failure `e` of opening FMUs (unpacking them, loading their libraries), as a
    /// machine's error if its OS error ([`cosim::Error::errno`]) is one of `ERRNOS`.
    pub fn of_load(e: &cosim::Error) -> Option<MachineError> {
        MachineError::of(&OsFailure { message: e.to_string(), errno: e.errno() })
    }

    /// The name of its OS error (ENOSPC, …).
    pub fn errno_name(&self) -> &'static str {
        ERRNOS.iter().find(|(n, _)| Some(*n) == self.errno).map_or("an OS error", |(_, name)| *name)
    }

    /// The sweep's error once it stopped at case `run_id` (its `cells`, the spec's keys) for
    /// this failure, `missing` cases having no row.
    pub fn stopped(&self, run_id: &str, cells: &str, missing: usize) -> String {
        format!(
            "the sweep stopped at case {run_id} ({cells}): the machine failed ({}), not the case: {}; no further case was started; the rows written are kept in sweep.csv, and the {missing} case(s) not run (this one among them) have no row: once the machine has room (space, descriptors, memory), the same command runs them",
            self.errno_name(),
            self.message
        )
    }
}

/// What a failure of the master's own work is: the machine's ([`MachineError::of`]) or the
/// case's (its message, for an error row).
pub fn classify(f: OsFailure) -> Result<String, MachineError> {
    MachineError::of(&f).map_or(Ok(f.message), Err)
}

/// The OS error of the dynamic loader's message `line` ("hev: error while loading shared
/// libraries: libc.so.6: cannot open shared object file: Error 24", or its error's words), for
/// a worker process known to have ended before it read its first case (nothing of hev ran, nor
/// any FMU: the words can only be the loader's).
pub fn loader_errno(line: &str) -> Option<i32> {
    ERRNOS.iter().map(|(n, _)| *n).find(|n| {
        let io = std::io::Error::from_raw_os_error(*n).to_string();
        let words = io.rsplit_once(" (os error").map_or(io.as_str(), |(w, _)| w);
        line.ends_with(&format!(": Error {n}")) || line.ends_with(&format!(": {words}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk, too many open files (from Rust's io::Error) are the machine's by their
    /// number; a missing file, a refusal, and any text without its number (the same words as
    /// an FMU's message, "(os error 28)" written out) are not.
    #[test]
    fn the_machines_errors_are_told_by_their_os_error_number_not_by_words() {
        let full = OsFailure::io("writing out/runs/ab/summary.partial failed".into(), &std::io::Error::from_raw_os_error(libc::ENOSPC));
        assert_eq!(MachineError::of(&full).map(|m| m.errno_name()), Some("ENOSPC"));
        let fds = OsFailure { message: "fmu/Battery.fmu: cannot load binaries/linux64/Battery.so: …: Too many open files".into(), errno: Some(libc::EMFILE) };
        assert_eq!(MachineError::of(&fds).map(|m| m.errno_name()), Some("EMFILE"));
        let ro = std::io::Error::from_raw_os_error(libc::EROFS);
        assert!(MachineError::of_io(format!("the run's folder out/runs/ab: {ro}"), &ro).is_ok_and(|m| m.errno_name() == "EROFS"));
        let missing = std::io::Error::from_raw_os_error(libc::ENOENT);
        assert!(MachineError::of_io(format!("cycle.csv: {missing}"), &missing).is_err());
        for words in ["an FMU said: No space left on device (os error 28)", "cannot load x.so: x.so: undefined symbol: No space left on device (os error 28)"] {
            assert_eq!(MachineError::of(&OsFailure::from(words)), None, "{words}");
        }
        assert_eq!(loader_errno("hev: error while loading shared libraries: libgcc_s.so.1: cannot open shared object file: Error 24"), Some(libc::EMFILE));
        assert_eq!(loader_errno("hev: error while loading shared libraries: libc.so.6: failed to map segment from shared object: Cannot allocate memory"), Some(libc::ENOMEM));
        assert_eq!(loader_errno("hev: error while loading shared libraries: libx.so: cannot open shared object file: No such file or directory"), None);
    }
}
