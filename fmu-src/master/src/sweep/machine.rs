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
pub(super) fn is_machines(errno: Option<i32>) -> bool {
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
        MachineError::of(&OsFailure::from(e))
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

    /// `read` run in a child process whose soft RLIMIT_NOFILE is its lowest free descriptor
    /// (every open fails with EMFILE; a child, so that the test's other threads keep theirs):
    /// its exit status is the OS error `read` gave (100 + n: none, it read, the limit not set).
    fn errno_without_descriptors(read: impl FnOnce() -> Result<(), OsFailure>) -> i32 {
        // SAFETY: the child runs `read` (system calls, allocations) and _exits.
        let pid = unsafe { libc::fork() };
        assert!(pid >= 0);
        if pid == 0 {
            // SAFETY: plain system calls on an rlimit read back first.
            let limited = unsafe {
                let free = libc::dup(0);
                libc::close(free);
                let mut lim = std::mem::zeroed::<libc::rlimit>();
                libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim);
                lim.rlim_cur = free as libc::rlim_t;
                libc::setrlimit(libc::RLIMIT_NOFILE, &lim) == 0
            };
            let code = match (limited, read()) {
                (false, _) => 102,
                (true, Ok(())) => 101,
                (true, Err(f)) => f.errno.unwrap_or(100),
            };
            // SAFETY: ends the child without the parent's exit handlers.
            unsafe { libc::_exit(code) };
        }
        let mut status = 0;
        // SAFETY: waits for the child forked above.
        assert_eq!(unsafe { libc::waitpid(pid, &mut status, 0) }, pid);
        assert!(libc::WIFEXITED(status), "{status}");
        libc::WEXITSTATUS(status)
    }

    /// Reading again what the plan read, an FMU's model description, a cycle file (for the
    /// run's key and for the run), with too few descriptors fails with EMFILE, the number
    /// taken from the failed open: the machine's failure; the same files refused (a folder)
    /// are not.
    #[test]
    fn rereading_an_fmus_description_or_a_cycle_file_without_descriptors_is_the_machines_failure() {
        let dir = tempfile::tempdir().unwrap();
        let fmu = dir.path().join("Battery.fmu");
        let cycle = dir.path().join("city.csv");
        std::fs::write(&fmu, b"PK").unwrap();
        std::fs::write(&cycle, "time_s,speed_kmh\n0,0\n10,20\n").unwrap();
        let c = cycle.display().to_string();
        let description = || crate::check::model_description_of(&fmu).map(drop);
        let key_bytes = || super::super::cycle_file_bytes(&c).map(drop);
        let run_cycle = || crate::study::load_cycle(dir.path(), &c).map(drop);
        assert_eq!(errno_without_descriptors(description), libc::EMFILE, "the model description");
        assert_eq!(errno_without_descriptors(key_bytes), libc::EMFILE, "the cycle file's bytes");
        assert_eq!(errno_without_descriptors(run_cycle), libc::EMFILE, "the cycle");
        let e = crate::check::model_description_of(dir.path()).unwrap_err();
        assert_eq!((e.errno, MachineError::of(&e)), (None, None), "{e}");
        let e = crate::study::load_cycle(dir.path(), &format!("{}/", dir.path().display())).unwrap_err();
        assert_eq!((e.errno, MachineError::of(&e)), (None, None), "{e}");
    }

    /// The sweep's own process resolves each case again before its run (the plan keeps only
    /// its key): a cycle file it cannot read again for too few descriptors is the machine's
    /// failure (EMFILE), one since removed is the case's (ENOENT, an error row).
    #[test]
    fn a_case_resolved_again_without_descriptors_is_the_machines_failure() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("city.csv"), "time_s,speed_kmh\n0,0\n10,20\n20,0\n").unwrap();
        let spec_path = dir.path().join("s.toml");
        std::fs::write(&spec_path, "[base]\nstop = 2.0\ncycle = \"city.csv\"\n[grid]\nstrategy = [\"excluding\"]\n").unwrap();
        let spec = super::super::spec::read(&spec_path, super::super::spec::MAX_CASES).unwrap();
        let fmu_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu");
        let mut r = super::super::Resolver::new(&spec, &fmu_dir);
        super::super::plan(&mut r).unwrap();
        assert_eq!(errno_without_descriptors(|| r.planned(0).map(drop)), libc::EMFILE);
        std::fs::remove_file(dir.path().join("city.csv")).unwrap();
        let e = r.planned(0).unwrap_err();
        assert_eq!((e.errno, classify(e.clone()).is_ok()), (Some(libc::ENOENT), true), "{e}");
    }
}
