//! The machine's failures in a sweep: a full disk or quota, a read-only folder, too few file
//! descriptors, no memory for a run's setup. They are not the case's result: a case that meets
//! one has no row (so that a resume runs it), no further case is started, and the sweep ends
//! with an error naming the error, the file and the case ([`MachineError`]).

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
}

/// The name of the machine's OS error ([`ERRNOS`]) that `message` ends with, if any: Rust's
/// `io::Error` ends such a text with "(os error N)", the dynamic loader (`dlerror`, which
/// cosim's "cannot load" quotes last) with the error's own words after a colon.
fn errno_in(message: &str) -> Option<&'static str> {
    ERRNOS
        .iter()
        .find(|(n, _)| {
            let io = std::io::Error::from_raw_os_error(*n).to_string();
            let words = io.rsplit_once(" (os error").map_or(io.as_str(), |(w, _)| w);
            // (the loader starting a process, short of descriptors for strerror's table,
            // gives the number: "cannot open shared object file: Error 24")
            message.contains(&format!("(os error {n})"))
                || message.contains("cannot load ") && message.ends_with(&format!(": {words}"))
                || message.contains(&format!("shared object file: Error {n}"))
        })
        .map(|(_, name)| *name)
}

impl MachineError {
    /// `message`, an error of the master's own work (on a file it names: unpacking an FMU,
    /// writing a run's files, starting a worker), as a machine's error if its OS error is one
    /// of `ERRNOS`. (An FMU's own errors are not given here: they are the case's.)
    pub fn of(message: &str) -> Option<MachineError> {
        errno_in(message).map(|_| MachineError { message: message.to_owned() })
    }

    /// The name of its OS error (ENOSPC, …).
    pub fn errno(&self) -> &'static str {
        errno_in(&self.message).unwrap_or("an OS error")
    }

    /// The sweep's error once it stopped at case `run_id` (its `cells`, the spec's keys) for
    /// this failure, `missing` cases having no row.
    pub fn stopped(&self, run_id: &str, cells: &str, missing: usize) -> String {
        format!(
            "the sweep stopped at case {run_id} ({cells}): the machine failed ({}), not the case: {}; no further case was started; the rows written are kept in sweep.csv, and the {missing} case(s) not run (this one among them) have no row: once the machine has room (space, descriptors, memory), the same command runs them",
            self.errno(),
            self.message
        )
    }
}

/// What an error of the master's own work is: the machine's ([`MachineError::of`]) or the
/// case's (an error row).
pub fn classify(message: String) -> Result<String, MachineError> {
    MachineError::of(&message).map_or(Ok(message), Err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk, too many open files (from Rust's io::Error and from dlopen's words) are the
    /// machine's; a missing file, a refused value, or the same words without their OS error's
    /// form are not.
    #[test]
    fn the_machines_errors_are_told_by_their_os_error() {
        let full = "writing out/runs/ab/summary.partial failed: No space left on device (os error 28); out/runs/ab/summary.txt is as before";
        assert_eq!(MachineError::of(full).map(|m| m.errno()), Some("ENOSPC"));
        let fds = "fmu/Battery.fmu: cannot load binaries/linux64/Battery.so: /tmp/x/binaries/linux64/Battery.so: cannot open shared object file: Too many open files";
        assert_eq!(MachineError::of(fds).map(|m| m.errno()), Some("EMFILE"));
        let memory = "fmu/Battery.fmu: cannot load binaries/linux64/Battery.so: /tmp/x/binaries/linux64/Battery.so: failed to map segment from shared object: Cannot allocate memory";
        assert_eq!(MachineError::of(memory).map(|m| m.errno()), Some("ENOMEM"));
        let ro = format!("the run's folder out/runs/ab: {}", std::io::Error::from_raw_os_error(libc::EROFS));
        assert_eq!(MachineError::of(&ro).map(|m| m.errno()), Some("EROFS"));
        for not in ["cycle.csv: No such file or directory (os error 2)", "the SOC window [0.95, 0.9] is empty", "an FMU said: No space left on device", "cannot load x.so: y.so: cannot open shared object file: No such file or directory"] {
            assert_eq!(MachineError::of(not), None, "{not}");
        }
    }
}
