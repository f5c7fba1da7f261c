//! A run's output folder: one run at a time (an exclusive lock), `results.csv`
//! written to a temporary file and renamed only when it holds complete rows, and SIGINT/SIGTERM
//! turned into a stop at the next recorded row (a second signal ends the process at once).
//!
//! Every entry `hev` makes in a folder it manages is a fresh file (`O_CREAT|O_EXCL|O_NOFOLLOW`:
//! whatever was at the name, a link planted there included, is removed first, never followed)
//! renamed over its destination (a rename replaces a link, it does not write through it); the
//! folder itself may be a link (a user's own `--out`), which is followed.

use cosim::master::Recorder;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};

/// The signal that asked the run to stop (0: none).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);
static SEEN: AtomicBool = AtomicBool::new(false);

/// SIGINT and SIGTERM stop the run at the next recorded row ([`interrupted`]); a second one
/// takes the default action (the process ends); a run still inside an FMU call
/// [`HUNG_CALL_GRACE`] after the first ends with a message naming the call.
pub fn install_signal_handlers() -> Result<(), String> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    for s in [SIGINT, SIGTERM] {
        let e = |e: std::io::Error| format!("cannot install the handler of signal {s}: {e}");
        signal_hook::flag::register_conditional_default(s, &SEEN).map_err(e)?;
        signal_hook::flag::register(s, &SEEN).map_err(e)?;
        signal_hook::flag::register_usize(s, &SIGNAL, s as usize).map_err(e)?;
    }
    // A run inside an FMU call that does not return never reaches its next row: after a grace,
    // such a call is named and ends the process (the thread waits on a pipe, costing nothing).
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).map_err(|e| format!("cannot watch SIGINT and SIGTERM: {e}"))?;
    std::thread::Builder::new()
        .name("hung-call watch".into())
        .spawn(move || {
            if let Some(s) = signals.forever().next() {
                cosim::guard::end_hung_calls(s, HUNG_CALL_GRACE);
            }
        })
        .map_err(|e| format!("cannot start the thread that watches for hung FMU calls: {e}"))?;
    Ok(())
}

/// How long after SIGINT or SIGTERM an FMU call that has not returned is taken as hung.
pub const HUNG_CALL_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// A write beyond the process's file-size limit (`ulimit -f`, RLIMIT_FSIZE) fails with EFBIG
/// instead of ending the process by SIGXFSZ (POSIX `write`): the run's own error handling then
/// says what is on disk, as for a full disk.
pub fn ignore_file_size_signal() -> Result<(), String> {
    // SAFETY: setting a signal's disposition to SIG_IGN installs no handler code.
    let previous = unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    if previous == libc::SIG_ERR {
        return Err(format!("cannot ignore SIGXFSZ: {}", std::io::Error::last_os_error()));
    }
    Ok(())
}

/// A copy of standard output as hev was given it (a descriptor; -1: none), see [`stdout_back`].
static STDOUT_COPY: AtomicI32 = AtomicI32::new(-1);

/// Keeps a copy of standard output (descriptor 1), before any FMU is loaded, for
/// [`stdout_back`].
pub fn keep_stdout() {
    // SAFETY: fcntl(F_DUPFD_CLOEXEC) of descriptor 1 into a new descriptor this module owns (it
    // fails, giving -1, if descriptor 1 is closed).
    let fd = unsafe { libc::fcntl(1, libc::F_DUPFD_CLOEXEC, 3) };
    STDOUT_COPY.store(fd, Ordering::Relaxed);
    // A process an FMU forks (a daemon that closes its standard streams and lives on) must not
    // hold hev's standard output open through the copy: a reader of hev's output would wait
    // for that process to end.
    // SAFETY: registers a child handler of fork that only closes the copy.
    unsafe { libc::pthread_atfork(None, None, Some(close_stdout_copy)) };
}

extern "C" fn close_stdout_copy() {
    let fd = STDOUT_COPY.swap(-1, Ordering::Relaxed);
    if fd >= 0 {
        // SAFETY: close(2) of this module's copy, in the child of a fork (async-signal-safe).
        unsafe { libc::close(fd) };
    }
}

/// Puts standard output back where hev was given it if code it loaded (an FMU, native code in
/// this process) closed descriptor 1 or made it another file during the run: what hev prints
/// next (the summary) would go nowhere, without a word (a write to a closed standard output is
/// taken as done), or into that file. Gives the warning to print then, or nothing if
/// descriptor 1 is as it was.
pub fn stdout_back() -> Option<String> {
    let copy = STDOUT_COPY.load(Ordering::Relaxed);
    if copy < 0 {
        return None;
    }
    let id = |fd: libc::c_int| {
        // SAFETY: fstat into a zeroed stat buffer of this closure's.
        let (r, st) = unsafe {
            let mut st: libc::stat = std::mem::zeroed();
            (libc::fstat(fd, &mut st), st)
        };
        (r == 0).then_some((st.st_dev, st.st_ino))
    };
    if id(1).is_some() && id(1) == id(copy) {
        return None;
    }
    // SAFETY: dup2 of this module's copy onto descriptor 1 (closing what an FMU left there).
    if unsafe { libc::dup2(copy, 1) } < 0 {
        return Some(format!("code hev loaded (an FMU) closed or replaced standard output during the run, and it cannot be put back ({}): hev's summary there is lost; its files are complete", std::io::Error::last_os_error()));
    }
    Some("code hev loaded (an FMU) closed or replaced standard output during the run: hev put it back for its own output".into())
}

/// The signal received, if any (2 SIGINT, 15 SIGTERM).
pub fn interrupted() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => i32::try_from(s).ok(),
    }
}

/// A time for a message: rounded to the nanosecond (9.2, not 9.200000000000001).
pub fn secs(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// The name of a signal number.
pub fn signal_name(s: i32) -> String {
    match s {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

/// The summary's line for a run that signal `sig` (its name) stopped at `end` of `planned` \[s\].
pub fn interrupted_warning(sig: &str, end: f64, planned: f64) -> String {
    format!("WARNING: interrupted at t = {} s by {sig}, of {} s planned: the run is incomplete, every figure is up to there", secs(end), secs(planned))
}

/// An output folder's argument (`--out`) as the path hev uses: made absolute against the
/// working folder when hev starts (`std::path::absolute`: lexically, no link resolved, so a
/// user's `--out` that is a link is still followed). An FMU is native code in this process and
/// may `chdir()` (to its resources, say) during a run; a relative path would then name a
/// folder elsewhere, and the files written after the change would land there.
pub fn absolute(arg: &str) -> Result<PathBuf, String> {
    std::path::absolute(arg).map_err(|e| format!("{arg:?}: {e}"))
}

/// The exclusive lock on an output folder, held while the value lives.
pub struct OutLock {
    _file: File,
}

/// The folder below which hev makes every folder itself (see [`manage_below`]).
static MANAGED_ROOT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

/// Marks `root` (`hev reproduce --out`) as a folder whose subfolders (each run's, each table's)
/// hev makes itself: from here on [`ensure_folder`] makes a folder below it one level at a
/// time as [`ensure_own_folder`] does, so a link planted at any of them is refused, not
/// followed out of `root` (`root` itself, the user's, may be a link). Once per process.
pub fn manage_below(root: &Path) {
    let _ = MANAGED_ROOT.set(root.to_path_buf());
}

/// `dir` as a folder to write into: created (with its parents) if missing, followed if it is a
/// link to a folder; anything else is refused before any work, naming it: "--out /dev/null is
/// not a folder (a character device)". `what` names it ("--out"). Below a root given to
/// [`manage_below`], each level is hev's own folder ([`ensure_own_folder`]).
pub fn ensure_folder(dir: &Path, what: &str) -> Result<(), String> {
    use hev_physics::csvfile::kind_of;
    if let Some(tmp) = cosim::inside_private_tempdir(dir) {
        return Err(format!(
            "{what} {} is inside {}, a temporary folder of hev's (unpacked FMUs) that is removed with all it holds when its run ends: choose a folder of your own",
            dir.display(),
            tmp.display()
        ));
    }
    if let Some(root) = MANAGED_ROOT.get()
        && let Ok(below) = dir.strip_prefix(root)
        && !below.as_os_str().is_empty()
    {
        ensure_folder(root, "--out")?;
        let mut at = root.clone();
        for level in below.components() {
            at.push(level);
            ensure_own_folder(&at, what)?;
        }
        return Ok(());
    }
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => Err(format!("{what} {} is not a folder ({})", dir.display(), kind_of(m.file_type()))),
        Err(_) if std::fs::symlink_metadata(dir).is_ok() => Err(format!("{what} {} is a symbolic link to nothing: not a folder", dir.display())),
        Err(_) => std::fs::create_dir_all(dir).map_err(|e| {
            // a file where a parent folder should be
            let blocked = dir.ancestors().skip(1).find(|a| std::fs::metadata(a).is_ok_and(|m| !m.is_dir()));
            match blocked {
                Some(a) => format!("{what} {}: {} is not a folder", dir.display(), a.display()),
                None => format!("{what} {}: {e}", dir.display()),
            }
        }),
    }
}

/// `dir` as a folder that hev makes itself inside one it manages (a sweep's `runs/` and
/// `runs/<id>`): created if missing (its parent must exist), kept if it is a folder; a
/// symbolic link there is refused (a planted link would take the writes out of the folder), and
/// so is anything else, naming what it is.
pub fn ensure_own_folder(dir: &Path, what: &str) -> Result<(), OsFailure> {
    use hev_physics::csvfile::kind_of;
    let shown = dir.display();
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) if m.file_type().is_symlink() => Err(format!("{what} {shown} is a symbolic link: refused (hev makes this folder itself; remove the link)").into()),
        Ok(m) => Err(format!("{what} {shown} is not a folder ({}): move it away", kind_of(m.file_type())).into()),
        Err(_) => match std::fs::create_dir(dir) {
            Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => Err(OsFailure::io(format!("{what} {shown}: {e}"), &e)),
            // (made by another process meanwhile: checked again, once)
            Err(_) if !std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir()) => Err(format!("{what} {shown} appeared as something else than a folder: refused").into()),
            _ => Ok(()),
        },
    }
}

pub use cosim::{OsFailure, create_fresh};

/// A table or FMU file that could not be read ([`hev_physics::csvfile::FileError`]) as the
/// master's failure, its OS error kept.
pub fn file_failure(e: hev_physics::csvfile::FileError) -> OsFailure {
    OsFailure { message: e.message, errno: e.errno }
}

/// Writes `data` to `path` through a fresh temporary file (`name.partial`, [`create_fresh`])
/// renamed over it, so `path` is either old or complete and never written through a link; a
/// failed write (a full disk) removes the temporary file and says that `path` is unchanged.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), OsFailure> {
    write_atomic_bytes(path, text.as_bytes())
}

/// [`write_atomic`] for bytes (a PNG).
pub fn write_atomic_bytes(path: &Path, data: &[u8]) -> Result<(), OsFailure> {
    write_atomic_os(path, |w| w.write_all(data).map_err(|e| OsFailure::io(e.to_string(), &e)))
}

/// [`write_atomic`] of what `write` writes (buffered), for a file too big to hold in memory
/// whole first (a sweep's sweep.csv).
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&mut dyn std::io::Write) -> Result<(), String>) -> Result<(), OsFailure> {
    write_atomic_os(path, |w| write(w).map_err(OsFailure::from))
}

fn write_atomic_os(path: &Path, write: impl FnOnce(&mut dyn std::io::Write) -> Result<(), OsFailure>) -> Result<(), OsFailure> {
    use std::io::Write as _;
    let tmp = path.with_extension("partial");
    let written = create_fresh(&tmp).and_then(|f| {
        let mut w = std::io::BufWriter::new(f);
        write(&mut w)?;
        w.flush().map_err(|e| OsFailure::io(e.to_string(), &e))
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(OsFailure { message: format!("writing {} failed: {e}; {} is as before", tmp.display(), path.display()), errno: e.errno });
    }
    std::fs::rename(&tmp, path).map_err(|e| OsFailure::io(format!("{}: {e}", path.display()), &e))
}

/// Creates `out` ([`ensure_folder`]) and takes its lock (`out/.hev.lock`, `flock`): a second
/// run into the same folder is refused while the first one holds it. The lock file is kept
/// from run to run, so it is opened, not replaced: a symbolic link at its name is refused
/// (`O_NOFOLLOW`) and so is anything but a regular file (opened without blocking).
pub fn lock(out: &Path) -> Result<OutLock, String> {
    use std::os::fd::AsRawFd as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    ensure_folder(out, "--out")?;
    let path = out.join(".hev.lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(&path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => format!("{} is a symbolic link: refused (hev's lock is a file of its own; remove the link)", path.display()),
            // (a folder of the kernel's, /proc/self or /sys, gives ENOENT or EACCES here)
            _ => format!("cannot create hev's lock {} in --out {}: {e}; --out must be a folder hev can create files in", path.display(), out.display()),
        })?;
    match file.metadata() {
        Ok(m) if m.is_file() => {}
        Ok(m) => return Err(format!("{} is not a regular file ({}): remove it", path.display(), hev_physics::csvfile::kind_of(m.file_type()))),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    }
    // SAFETY: flock on a file descriptor this function owns.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r != 0 {
        let e = std::io::Error::last_os_error();
        return Err(if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            format!("another hev run is writing into {} (it holds {}): wait for it to end, or choose another --out", out.display(), path.display())
        } else {
            format!("cannot lock {}: {e}", path.display())
        });
    }
    Ok(OutLock { _file: file })
}

/// `results.csv` being written: `results.csv.partial` until [`Partial::keep`] renames it.
pub struct Partial {
    pub tmp: PathBuf,
    pub dest: PathBuf,
    /// The device and inode of the file this run writes: what `tmp` must still be when it is
    /// renamed (a file or link put in its place while the run wrote would become `dest`).
    file_id: (u64, u64),
    /// What an FMU that ends the process while the file is written leaves on disk.
    _note: cosim::guard::Note,
}

impl Partial {
    /// Starts `dest`'s partial file (fresh, [`create_fresh`]); a folder at `dest`, which the
    /// rename at the end could not replace, is refused now, before any work.
    pub fn create(dest: PathBuf) -> Result<(Partial, File), OsFailure> {
        if std::fs::symlink_metadata(&dest).is_ok_and(|m| m.is_dir()) {
            return Err(format!("{} is a folder: hev writes a file of that name (move the folder away)", dest.display()).into());
        }
        let mut tmp = dest.clone().into_os_string();
        tmp.push(".partial");
        let tmp = PathBuf::from(tmp);
        let file = create_fresh(&tmp)?;
        let m = file.metadata().map_err(|e| OsFailure::io(format!("{}: {e}", tmp.display()), &e))?;
        let file_id = (std::os::unix::fs::MetadataExt::dev(&m), std::os::unix::fs::MetadataExt::ino(&m));
        let note = cosim::guard::Note::set(format!("{} is as before the run; {} holds the rows written to disk so far", dest.display(), tmp.display()));
        Ok((Partial { tmp, dest, file_id, _note: note }, file))
    }
    /// The file is complete (up to where the run ended): it becomes `dest`, if `tmp` is still
    /// the file this run wrote (not a link or another file put in its place meanwhile: the
    /// rows are then in no file, and the error says so; `dest` is as before).
    pub fn keep(self) -> Result<(), String> {
        self.still_ours()?;
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| format!("{}: {e}", self.dest.display()))
    }
    /// Whether `tmp` is still the file this run wrote ([`Partial::keep`]).
    fn still_ours(&self) -> Result<(), String> {
        use std::os::unix::fs::MetadataExt as _;
        match std::fs::symlink_metadata(&self.tmp) {
            Ok(m) if m.file_type().is_file() && (m.dev(), m.ino()) == self.file_id => Ok(()),
            Ok(m) => Err(format!(
                "{} is no longer the file this run wrote (now {}, put there while the run wrote it): its rows are lost; nothing is renamed, {} is as before the run",
                self.tmp.display(),
                if m.file_type().is_file() { "another file" } else { hev_physics::csvfile::kind_of(m.file_type()) },
                self.dest.display()
            )),
            Err(e) => Err(format!("{} (removed while the run wrote it?): {e}; its rows are lost, {} is as before the run", self.tmp.display(), self.dest.display())),
        }
    }
    /// Nothing of it is kept (`dest`, if any, is unchanged).
    pub fn discard(self) {
        let _ = std::fs::remove_file(&self.tmp);
    }

    /// Settles the file after the run that `rec` recorded (`result` its outcome), so that what
    /// is on disk is what the message says:
    /// - a write failed (a full disk, a file-size limit): the file may end anywhere, so none of
    ///   it is kept; `dest` (and whatever `besides` names, e.g. " and the summary") is as
    ///   before the run, and the error says so;
    /// - the run failed after complete rows: they become `dest`, and the error names the last
    ///   row's time; `stale` (the files of an earlier run that would describe other results) are
    ///   removed and the error says there is no summary;
    /// - the run failed before any row: nothing is kept, the error is the run's;
    /// - the run ended (to its end, or stopped by a signal): `stale` are removed and the file
    ///   becomes `dest`.
    pub fn settle<R: Recorder, T, E: std::fmt::Display>(self, rec: &mut Guarded<R>, result: Result<T, E>, besides: &str, stale: Option<&[&str]>) -> Result<T, String> {
        // (an FMU that forked in its last calls: its copy ends here, before it renames the file)
        cosim::guard::end_if_forked_copy();
        if let Some(e) = rec.write_error.take() {
            let (tmp, dest) = (self.tmp.display().to_string(), self.dest.display().to_string());
            self.discard();
            let verb = if besides.is_empty() { "is" } else { "are" };
            return Err(format!("writing {tmp} failed: {e}; nothing of this run is kept ({dest}{besides} {verb} as before the run)"));
        }
        match (result, rec.last_row) {
            (Ok(v), _) => {
                let dest = self.dest.clone();
                // (checked before the earlier run's files go: they stay if nothing replaces them)
                self.still_ours()?;
                // the files of the earlier run go first: a process that ends between the rename
                // and the new summary (killed, a thread an FMU left crashing) leaves none of
                // them beside results they do not describe
                if let (Some(stale), Some(out)) = (stale, dest.parent()) {
                    remove_stale(out, stale);
                }
                self.keep()?;
                // what a supervisor says of an end from here on (a thread an FMU left running)
                cosim::guard::phase(&format!("{} (its rows complete in {})", crate::supervise::AFTER_RUN, dest.display()));
                Ok(v)
            }
            (Err(e), Some(t)) => {
                let dest = self.dest.clone();
                self.keep()?;
                let mut note = String::new();
                if let (Some(stale), Some(out)) = (stale, dest.parent()) {
                    remove_stale(out, stale);
                    note.push_str("; no summary");
                }
                Err(format!("{e} (the results up to t = {} s are in {}{note})", secs(t), dest.display()))
            }
            (Err(e), None) => {
                self.discard();
                Err(e.to_string())
            }
        }
    }
}

/// Removes the files of an earlier run that this one does not replace (they would sit beside
/// results they do not describe).
pub fn remove_stale(out: &Path, names: &[&str]) {
    for n in names {
        let _ = std::fs::remove_file(out.join(n));
    }
}

/// A recorder that stops at the next row after a signal, and remembers a write failure.
pub struct Guarded<R: Recorder> {
    pub inner: R,
    pub write_error: Option<String>,
    /// The OS error of that failure, if it was one (ENOSPC: a full disk).
    pub write_errno: Option<i32>,
    /// The time of the last row written in full.
    pub last_row: Option<f64>,
}

impl<R: Recorder> Guarded<R> {
    pub fn new(inner: R) -> Self {
        Guarded { inner, write_error: None, write_errno: None, last_row: None }
    }
    fn note<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && self.write_error.is_none()
        {
            self.write_error = Some(e.to_string());
            self.write_errno = e.raw_os_error();
        }
        r
    }
}

// Every row first ends a copy of the process that an FMU's fork() made (it would write its
// rows into the same open file): cosim::guard::end_if_forked_copy.
impl<R: Recorder> Recorder for Guarded<R> {
    fn header(&mut self, names: &[String]) -> std::io::Result<()> {
        cosim::guard::end_if_forked_copy();
        let r = self.inner.header(names);
        self.note(r)
    }
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        cosim::guard::end_if_forked_copy();
        let r = self.inner.row(time, values);
        self.note(r)?;
        self.last_row = Some(time);
        Ok(())
    }
    fn row_text(&mut self, time: f64, values: &[f64], texts: &[Option<String>]) -> std::io::Result<()> {
        cosim::guard::end_if_forked_copy();
        let r = self.inner.row_text(time, values, texts);
        self.note(r)?;
        self.last_row = Some(time);
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        cosim::guard::end_if_forked_copy();
        let r = self.inner.finish();
        self.note(r)
    }
    fn stop_requested(&self) -> bool {
        interrupted().is_some() || self.inner.stop_requested()
    }
    fn feeds_summary(&self, column: usize) -> bool {
        self.inner.feeds_summary(column)
    }
    fn warn(&mut self, message: &str) {
        self.inner.warn(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (an --out inside an unpacked FMUs' folder went with it: removed, results and all, when
    /// its run ended or by the next run's cleaner once it was abandoned) An output folder inside
    /// one of hev's private temporary folders, directly or through a link, is refused before
    /// anything is made; a folder of the user's in the temporary folder is not.
    #[test]
    fn an_out_inside_hevs_temporary_folder_is_refused() {
        let private = cosim::private_tempdir("hev-outtest").unwrap();
        let out = private.path().join("out");
        let e = ensure_folder(&out, "--out").unwrap_err();
        assert!(e.contains("a temporary folder of hev's (unpacked FMUs) that is removed with all it holds when its run ends"), "{e}");
        assert!(!out.exists());
        let own = tempfile::tempdir().unwrap();
        let link = own.path().join("link");
        std::os::unix::fs::symlink(private.path(), &link).unwrap();
        assert!(ensure_folder(&link.join("out"), "--out").unwrap_err().contains("is inside"));
        assert!(lock(&link.join("deeper/out")).is_err() && !private.path().join("deeper").exists());
        ensure_folder(&own.path().join("out"), "--out").unwrap();
    }

    /// A time in a message is the time to the nanosecond, without the binary round-off of its
    /// sum of steps.
    #[test]
    fn a_time_in_a_message_is_rounded_to_the_nanosecond() {
        assert_eq!(secs(0.1 + 0.2), 0.3);
        assert_eq!(secs(92.0 * 0.1), 9.2);
        assert_eq!(secs(1.234_567_890_4), 1.234_567_89);
        assert_eq!(secs(0.0), 0.0);
    }

    /// The summary's line for an interrupted run names the signal, the time reached and the
    /// time planned.
    #[test]
    fn the_interrupted_warning_names_the_signal_and_both_times() {
        assert_eq!(
            interrupted_warning("SIGINT", 0.1 + 0.2, 30.0),
            "WARNING: interrupted at t = 0.3 s by SIGINT, of 30 s planned: the run is incomplete, every figure is up to there"
        );
    }

    /// No signal has reached this test process (it installs no handler): nothing is
    /// interrupted, and a guarded recorder whose own recorder goes on asks no stop.
    #[test]
    fn without_a_signal_nothing_is_interrupted() {
        assert_eq!(interrupted(), None);
        assert!(!Guarded::new(cosim::master::CsvRecorder::new(Vec::new())).stop_requested());
    }

    /// After it, SIGXFSZ is ignored (its disposition asked of the kernel), so a write beyond
    /// RLIMIT_FSIZE fails with EFBIG instead of ending the process.
    #[test]
    fn the_file_size_signal_is_ignored() {
        // SAFETY: the default disposition, no handler code.
        unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_DFL) };
        ignore_file_size_signal().unwrap();
        // SAFETY: a zeroed sigaction, filled by the query (no new action given).
        let mut now: libc::sigaction = unsafe { std::mem::zeroed() };
        // SAFETY: queries only.
        assert_eq!(unsafe { libc::sigaction(libc::SIGXFSZ, std::ptr::null(), &mut now) }, 0);
        assert_eq!(now.sa_sigaction, libc::SIG_IGN);
    }

    #[test]
    fn a_second_lock_on_one_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let first = lock(dir.path()).unwrap();
        let e = lock(dir.path()).err().unwrap();
        assert!(e.starts_with(&format!("another hev run is writing into {}", dir.path().display())), "{e}");
        drop(first);
        assert!(lock(dir.path()).is_ok());
    }

    /// A full disk: the failure is remembered (the run's caller then keeps nothing of it and
    /// says so), and the row that failed is not counted as written.
    #[test]
    fn a_write_failure_is_remembered() {
        let mut g = Guarded::new(cosim::master::CsvRecorder::new(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap()));
        let names = vec!["x".to_owned()];
        let r = g.header(&names).and_then(|()| g.row(0.0, &[1.0])).and_then(|()| g.finish());
        assert!(r.is_err());
        assert_eq!(g.write_error.as_deref(), Some("No space left on device (os error 28)"));
        assert!(g.last_row.is_none() || g.finish().is_err());
    }

    /// A link planted at any name hev writes is replaced, never written through: the partial
    /// results, a text written atomically, the destination itself; a folder in the way is named.
    #[test]
    fn a_planted_link_is_replaced_never_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "precious").unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        for n in ["results.csv.partial", "summary.partial", "summary.txt", "traces.png"] {
            std::os::unix::fs::symlink(&victim, out.join(n)).unwrap();
        }
        let (p, f) = Partial::create(out.join("results.csv")).unwrap();
        std::io::Write::write_all(&mut &f, b"rows").unwrap();
        p.keep().unwrap();
        write_atomic(&out.join("summary.txt"), "summary").unwrap();
        write_atomic_bytes(&out.join("traces.png"), b"png").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        for (n, text) in [("results.csv", "rows"), ("summary.txt", "summary"), ("traces.png", "png")] {
            assert!(!out.join(n).is_symlink(), "{n}");
            assert_eq!(std::fs::read_to_string(out.join(n)).unwrap(), text);
        }
        std::fs::create_dir(out.join("a.csv")).unwrap();
        let e = Partial::create(out.join("a.csv")).err().unwrap().message;
        assert_eq!(e, format!("{} is a folder: hev writes a file of that name (move the folder away)", out.join("a.csv").display()));
        assert!(!out.join("a.csv.partial").exists());
        std::fs::create_dir(out.join("x.partial")).unwrap();
        let e = write_atomic(&out.join("x.csv"), "x").unwrap_err().message;
        assert!(e.contains(&format!("{} is a folder", out.join("x.partial").display())), "{e}");
    }

    /// A link planted as the lock file is refused, naming it, and nothing is created where it
    /// points; an --out that is itself a link to a folder is followed.
    #[test]
    fn a_planted_lock_link_is_refused_and_a_linked_out_is_followed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        let target = dir.path().join("created");
        std::os::unix::fs::symlink(&target, out.join(".hev.lock")).unwrap();
        let e = lock(&out).err().unwrap();
        assert!(e.starts_with(&format!("{} is a symbolic link: refused", out.join(".hev.lock").display())), "{e}");
        assert!(!target.exists());
        let real = dir.path().join("real");
        std::fs::create_dir(&real).unwrap();
        std::os::unix::fs::symlink(&real, dir.path().join("link")).unwrap();
        let held = lock(&dir.path().join("link")).unwrap();
        assert!(real.join(".hev.lock").is_file());
        drop(held);
    }

    /// An output folder that is a file, a device or a dangling link is named as not a folder.
    #[test]
    fn an_out_that_is_not_a_folder_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "x").unwrap();
        assert_eq!(ensure_folder(&file, "--out").unwrap_err(), format!("--out {} is not a folder (a regular file)", file.display()));
        assert_eq!(ensure_folder(Path::new("/dev/null"), "--out").unwrap_err(), "--out /dev/null is not a folder (a character device)");
        let e = ensure_folder(&file.join("sub"), "the run's folder").unwrap_err();
        assert_eq!(e, format!("the run's folder {}: {} is not a folder", file.join("sub").display(), file.display()));
        std::os::unix::fs::symlink(dir.path().join("nothing"), dir.path().join("dangling")).unwrap();
        assert!(ensure_folder(&dir.path().join("dangling"), "--out").unwrap_err().ends_with("is a symbolic link to nothing: not a folder"));
        ensure_folder(&dir.path().join("a/b"), "--out").unwrap();
        assert!(dir.path().join("a/b").is_dir());
    }

    /// Below a root given to `manage_below` (hev reproduce's --out), a folder asked for is made
    /// level by level as hev's own: a link planted at any level is refused and nothing is made
    /// where it points; the root itself may be a link (the user's); outside the root, folders
    /// are as before (a link followed).
    #[test]
    fn below_a_managed_root_every_level_is_hevs_own_folder() {
        let dir = tempfile::tempdir().unwrap();
        let (real, root, elsewhere) = (dir.path().join("real"), dir.path().join("root"), dir.path().join("elsewhere"));
        std::fs::create_dir(&real).unwrap();
        std::fs::create_dir(&elsewhere).unwrap();
        std::os::unix::fs::symlink(&real, &root).unwrap();
        manage_below(&root);
        ensure_folder(&root.join("a/b"), "the run's folder").unwrap();
        assert!(real.join("a/b").is_dir());
        std::os::unix::fs::symlink(&elsewhere, real.join("a/planted")).unwrap();
        let e = ensure_folder(&root.join("a/planted/run"), "the run's folder").unwrap_err();
        assert_eq!(e, format!("the run's folder {} is a symbolic link: refused (hev makes this folder itself; remove the link)", root.join("a/planted").display()));
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
        let other = dir.path().join("other");
        std::os::unix::fs::symlink(&elsewhere, &other).unwrap();
        ensure_folder(&other, "--out").unwrap();
    }

    /// A folder hev makes inside one it manages is made, or kept if it is one; a link or a
    /// file at its name is refused, naming it, and nothing is made through the link.
    #[test]
    fn an_own_folder_is_a_folder_never_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let runs = dir.path().join("runs");
        ensure_own_folder(&runs, "the runs folder").unwrap();
        ensure_own_folder(&runs, "the runs folder").unwrap();
        assert!(runs.is_dir());
        let elsewhere = dir.path().join("elsewhere");
        std::fs::create_dir(&elsewhere).unwrap();
        std::os::unix::fs::symlink(&elsewhere, runs.join("linked")).unwrap();
        let e = ensure_own_folder(&runs.join("linked"), "the run's folder").unwrap_err().message;
        assert_eq!(e, format!("the run's folder {} is a symbolic link: refused (hev makes this folder itself; remove the link)", runs.join("linked").display()));
        std::fs::write(runs.join("abc"), "x").unwrap();
        let e = ensure_own_folder(&runs.join("abc"), "the run's folder").unwrap_err().message;
        assert_eq!(e, format!("the run's folder {} is not a folder (a regular file): move it away", runs.join("abc").display()));
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
    }

    #[test]
    fn a_partial_file_is_kept_or_discarded() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("results.csv");
        std::fs::write(&dest, "old").unwrap();
        let (p, _) = Partial::create(dest.clone()).unwrap();
        assert!(dir.path().join("results.csv.partial").exists());
        p.discard();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old");
        let (p, f) = Partial::create(dest.clone()).unwrap();
        std::io::Write::write_all(&mut &f, b"new").unwrap();
        p.keep().unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "new");
        assert!(!dir.path().join("results.csv.partial").exists());
    }

    /// A link or another file put in place of the partial file while the run wrote it is not
    /// renamed to `dest` (which would then be the planted file, the rows gone without a word):
    /// the error names it, `dest` and the link's target are as they were.
    #[test]
    fn a_partial_file_replaced_during_the_run_is_not_kept() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("results.csv");
        std::fs::write(&dest, "old").unwrap();
        let target = dir.path().join("elsewhere.csv");
        std::fs::write(&target, "theirs").unwrap();
        let tmp = dir.path().join("results.csv.partial");
        for planted in ["link", "file"] {
            let (p, f) = Partial::create(dest.clone()).unwrap();
            std::io::Write::write_all(&mut &f, b"rows").unwrap();
            std::fs::remove_file(&tmp).unwrap();
            if planted == "link" {
                std::os::unix::fs::symlink(&target, &tmp).unwrap();
            } else {
                std::fs::write(&tmp, "theirs").unwrap();
            }
            let e = p.keep().unwrap_err();
            let now = if planted == "link" { "a symbolic link" } else { "another file" };
            assert!(e.contains(&format!("{} is no longer the file this run wrote (now {now}", tmp.display())), "{e}");
            assert!(e.contains("its rows are lost"), "{e}");
            assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old");
            assert_eq!(std::fs::read_to_string(&target).unwrap(), "theirs");
            std::fs::remove_file(&tmp).unwrap();
        }
        let (p, _) = Partial::create(dest.clone()).unwrap();
        std::fs::remove_file(&tmp).unwrap();
        let e = p.keep().unwrap_err();
        assert!(e.contains("removed while the run wrote it"), "{e}");
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old");
    }
}
