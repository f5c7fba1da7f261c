"""The sweeps of ``hev sweep`` on a Dask cluster.

The spec is read, checked and expanded by the ``hev`` binary itself (``hev sweep SPEC --out DIR
--plan-lines``: every case resolved, with its run key, and the runs still missing from
DIR/sweep.csv, one a line), so a spec means the same here as in ``hev sweep``; the client reads
it as it comes and keeps at most :data:`IN_FLIGHT` cases submitted at a time, so that its memory
does not grow with the sweep. Each missing case is one Dask task, so that the rows come back one
by one, in any order, from any worker: a sweep interrupted, or a worker lost, keeps every row
already returned. The client registers a worker plugin
(:class:`HevWorker`) that carries the FMUs: on each worker (those that join later too) it
writes them once to a cache folder named by their hash, and it keeps one long-lived
``hev sweep-case --serve`` process that opens them once and runs the worker's cases one after
another (a case in on its stdin, the row out on its stdout), as ``hev sweep``'s threads share
one set of opened FMUs. The rows are appended to DIR/sweep.csv as they arrive (an interrupted
sweep started again submits only what is missing), and at the end ``hev sweep SPEC --out DIR
--no-run`` writes the file in the spec's order with the SOC-balanced figures, and draws the
plots: the same file, figure for figure, as ``hev sweep`` writes (``wall_time_s`` aside, each
run's own).

A spec with ``results = true`` keeps each run's files, as ``hev sweep`` does: the client asks for
them with each case (``"results": true`` on its line), the worker's ``hev`` writes them to
runs/<run_id>/ in the plugin's own fresh temporary folder (``--results-root``), and the plugin
sends their contents back with the row (``"files": {"results.csv": ..., "summary.txt": ...}``;
the run's folder is then removed), so that workers on other machines need no shared file
system. The client writes them to DIR/runs/<run_id>/ (each through a temporary file in that
folder and ``os.replace``) before it appends the run's row to DIR/sweep.csv: a row there always
has its files. A run that failed before its first row has none (its row says why); one that
failed later has its results.csv up to there, as with ``hev sweep``. A run whose worker's
``hev`` crashed, exited or was ended past its time limit keeps, as under ``hev sweep``, the rows
written so far as DIR/runs/<run_id>/results.csv.partial, and its error row names that file; a
run whose Dask worker died with it (``KilledWorker``) has no files, and its row says that they
were lost with that worker. A worker whose ``hev`` sends no files when asked (an older binary)
fails the case: it stays missing, with a message, rather than a row without its files.

What a worker needs: Python with this package's requirements (requirements.txt), this package,
and the ``hev`` binary built for the worker's platform (``--worker-hev`` gives its path on the
workers; by default the client's path, right for a LocalCluster or a shared file system). The
FMUs travel with the plugin.
"""
from __future__ import annotations

import csv
import errno
import fcntl
import hashlib
import json
import os
import pathlib
import re
import select
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import uuid

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["plan", "run_sweep", "OutLock", "run_case", "write_run_files", "HevWorker", "local_cluster", "QUIET_DASK", "RUN_FILES"]

# the files a run with a results folder keeps (``hev sweep-case``'s RUN_FILES)
RUN_FILES = ("results.csv", "summary.txt")
# what is left of a run whose worker's hev ended mid-run: the rows it had written
PARTIAL = "results.csv.partial"
# the key of a worker's reply to a case it could not run for a failure of the machine (hev
# sweep-case's MACHINE_REPLY): not a row; the client stops and leaves the case missing
MACHINE = "machine"
# beside it, the OS error (errno) that made the failure the machine's (hev's MACHINE_ERRNO)
MACHINE_ERRNO = "errno"
# the OS errors that are the machine's, not the case's (hev's sweep::machine): a full disk or
# quota, a read-only folder, too few descriptors, no memory
MACHINE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EMFILE, errno.ENFILE, errno.ENOMEM}


def _machine_error(e: BaseException) -> bool:
    """Whether `e` is an OS error of the machine's (:data:`MACHINE_ERRNOS`)."""
    return isinstance(e, OSError) and e.errno in MACHINE_ERRNOS


def _hev(hev: str, *args: str, stdin: str | None = None, log=None) -> subprocess.CompletedProcess:
    try:
        p = subprocess.run([hev, *args], input=stdin, capture_output=True, text=True)
    except OSError as e:
        raise RuntimeError(f"{hev}: cannot run it: {e.strerror or e} (give --hev, the hev binary's path)") from None
    if p.returncode != 0:
        raise RuntimeError(f"{hev} {' '.join(args)}: {p.stderr.strip() or p.stdout.strip()}")
    if log is not None and p.stderr.strip():
        # what hev tells the user (its warnings, a cut-off line of sweep.csv) reaches them
        print(p.stderr.strip(), file=log)
    return p


def _sweep_args(spec, out, fmu_dir, max_cases, max_steps, drop_other_rows, case_timeout=None) -> list[str]:
    """``hev sweep``'s arguments that every call of one sweep shares."""
    args = ["sweep", str(spec), "--out", str(out)]
    if case_timeout is not None:
        args += ["--case-timeout", str(case_timeout)]
    if fmu_dir is not None:
        args += ["--fmu-dir", str(fmu_dir)]
    if max_cases is not None:
        args += ["--max-cases", str(max_cases)]
    if max_steps is not None:
        args += ["--max-steps", str(max_steps)]
    if drop_other_rows:
        args.append("--drop-other-rows")
    return args


def plan(
    spec: str | os.PathLike,
    out: str | os.PathLike,
    hev: str = "hev",
    fmu_dir: str | os.PathLike | None = None,
    max_cases: int | None = None,
    max_steps: int | None = None,
    drop_other_rows: bool = False,
    log=None,
    case_timeout: float | None = None,
) -> dict:
    """The spec checked and expanded by ``hev sweep --plan`` (every check of ``hev sweep``:
    the spec's size, each case's step, stop and output interval as ``hev simulate`` checks
    them, DIR/sweep.csv read strictly), read whole (:func:`run_sweep` reads ``--plan-lines``
    as it comes instead): {"columns", "cases", "pending", ...}; each case has
    its ``time_limit_s`` (``hev sweep``'s default for its steps, or `case_timeout`) and its
    ``time_limit_why`` (where that limit comes from, for the error row of a case past it)."""
    args = _sweep_args(spec, out, fmu_dir, max_cases, max_steps, drop_other_rows, case_timeout) + ["--plan"]
    return json.loads(_hev(hev, *args, log=log).stdout)


class OutLock:
    """The lock ``hev simulate`` and ``hev sweep`` take on an output folder (an exclusive
    ``flock`` of DIR/.hev.lock), held while the client writes DIR/sweep.csv: a ``hev`` or
    another client writing into DIR at the same time is refused, and so is this one while
    another holds it. ``with OutLock(out): ...``, or :meth:`acquire` and :meth:`release`."""

    def __init__(self, out: str | os.PathLike):
        self.out = pathlib.Path(out)
        self.path = self.out / ".hev.lock"
        self._fd = None

    def acquire(self):
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RuntimeError(f"another hev run is writing into {self.out} (it holds {self.path}): wait for it to end, or choose another --out") from None
        self._fd = fd

    def release(self):
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()


def _needs_rewrite(csv_path: pathlib.Path, columns: list[str]) -> bool:
    """Whether hev must rewrite sweep.csv before rows are appended to it: its last line has no
    line end (an interrupted write, which hev leaves out; a row appended onto it would be lost
    with it) or its header is not this spec's (rows hev was asked to drop)."""
    if not csv_path.is_file() or csv_path.stat().st_size == 0:
        return False
    with open(csv_path, "rb") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) != b"\n":
            return True
    with open(csv_path, newline="") as f:
        return next(csv.reader(f), None) != columns


def _own_folder(path: pathlib.Path) -> pathlib.Path:
    """`path`, made (mode 0700) or found as this user's own folder that no one else may write
    in: a link planted there (the temporary folder is shared), or another user's folder, is
    refused, never followed."""
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    st = os.lstat(path)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
        raise RuntimeError(f"{path} is not this user's own folder (a link, another user's, or writable by others): remove it, or give the workers another TMPDIR")
    return path


# a folder of the workers' FMU cache: the first 16 hex digits of the FMUs' hash; beside it,
# <key>.lock, which every worker using the folder holds (a shared ``flock``) while it lives
_CACHE_KEY = re.compile(r"[0-9a-f]{16}")
_CACHE_LOCK = ".lock"


def _open_lock(path: pathlib.Path, nonblocking: bool = False) -> int:
    """A descriptor of the lock file `path` of this user's cache folder, made if missing (never
    through a link: O_NOFOLLOW)."""
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | (os.O_NONBLOCK if nonblocking else 0)
    return os.open(path, flags, 0o600)


def _is_still(fd: int, path: pathlib.Path) -> bool:
    """Whether the file `fd` is open on is the one at `path` now (a cleaner that held it may have
    removed it while this process waited for its lock: a lock on a removed file protects nothing)."""
    st = os.fstat(fd)
    try:
        now = os.lstat(path)
    except FileNotFoundError:
        return False
    return stat.S_ISREG(now.st_mode) and (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino)


def _hold_shared(path: pathlib.Path) -> int:
    """A descriptor holding a shared ``flock`` on the lock file `path`, the one at that path once
    the lock is held (taken again where a cleaner removed the file meanwhile)."""
    for _ in range(100):
        fd = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)
            if _is_still(fd, path):
                return fd
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)
    raise RuntimeError(f"{path}: removed each of 100 times it was locked: another process keeps removing the workers' FMU cache")


def _remove_unheld(root: pathlib.Path, keep: str) -> None:
    """Removes the folders of the FMU cache `root` that no worker holds, but `keep`'s: each
    folder's lock taken without waiting (a folder whose lock is held is in use) and held while
    the folder, then its lock file, is removed; a folder with no lock file (made by a version
    before the locks) gets one to take. What cannot be removed is left."""
    try:
        names = {e.name.removesuffix(_CACHE_LOCK) for e in os.scandir(root)}
    except OSError:
        return
    for key in sorted(names):
        if key == keep or not _CACHE_KEY.fullmatch(key):
            continue
        lock = root / (key + _CACHE_LOCK)
        try:
            fd = _open_lock(lock, nonblocking=True)
        except OSError:  # a link planted there, a folder: not ours to take
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if not _is_still(fd, lock):
                continue
            d = root / key
            if d.is_dir() and not d.is_symlink():
                shutil.rmtree(d, ignore_errors=True)
            if not d.exists() and not d.is_symlink():
                os.unlink(lock)
        except OSError:  # held: in use
            pass
        finally:
            os.close(fd)


def _fmu_cache(fmus: dict[str, bytes]) -> tuple[pathlib.Path, int]:
    """The worker's folder with these FMUs, written once (by their hash), in this user's own
    folder of the temporary folder; each file written to a fresh temporary file there, then
    renamed into place. Returned with the descriptor that holds the folder's lock (shared,
    with the other workers of these FMUs) until it is closed: the folders no worker holds (those
    of sweeps that have ended, or whose workers were killed) are removed here, so that the
    cache holds the FMUs of the sweeps running now, not one copy per build ever swept."""
    h = hashlib.sha256()
    for name in sorted(fmus):
        h.update(name.encode())
        h.update(hashlib.sha256(fmus[name]).digest())
    root = _own_folder(pathlib.Path(tempfile.gettempdir()) / f"hev_sweep_fmus-{os.getuid()}")
    key = h.hexdigest()[:16]
    fd = _hold_shared(root / (key + _CACHE_LOCK))
    try:
        _remove_unheld(root, keep=key)
        d = _own_folder(root / key)
        if not all((d / n).is_file() for n in fmus):
            for name, data in fmus.items():
                _write_atomically(d, name, data)
    except BaseException:
        os.close(fd)
        raise
    return d, fd


def _umask() -> int:
    """The process's umask, read without changing it (Linux's /proc/self/status), else by
    setting it and back."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def _write_atomically(d: pathlib.Path, name: str, data: bytes) -> None:
    """`data` as the file `d`/`name`: written to a fresh temporary file in `d` (never through a
    link planted at a known name), then renamed into place, with the mode a file ``hev``
    creates has (0666 less the umask: 0644 by default, where ``mkstemp`` gives 0600); on any
    failure the temporary file is removed and the old file, if any, is left as it was."""
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".partial", dir=d)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, d / name)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


# the kind of a worker's folder of run files ([`_private_tempdir`])
RUNS_KIND = "hev-sweep-runs"
# the lock file of such a folder (cosim's LOCK_FILE: the same protocol as hev's own folders)
LOCK_FILE = ".lock"


def _remove_locked(d) -> None:
    """Removes the locked folder `d` (:func:`_private_tempdir`), its :data:`LOCK_FILE` last, as
    hev removes its own (cosim's ``remove_locked``): a removal cut short (the process killed
    meanwhile) leaves a folder that still has its lock file, which the next cleaner takes and
    removes, where one without it would be taken for a folder being made and left for ever.
    What cannot be removed is left."""
    try:
        entries = [e for e in os.scandir(d) if e.name != LOCK_FILE]
    except OSError:
        return
    for e in entries:
        try:
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path, ignore_errors=True)
            else:
                os.unlink(e.path)
        except OSError:
            pass
    for remove in (lambda: os.unlink(os.path.join(d, LOCK_FILE)), lambda: os.rmdir(d)):
        try:
            remove()
        except OSError:
            pass


def _sweep_abandoned(root: pathlib.Path, kind: str) -> None:
    """Removes the abandoned `root`/`kind`-<pid>-* folders of this user, as hev removes its own
    (cosim's ``sweep_abandoned``): those whose :data:`LOCK_FILE` no process holds (taken here
    without waiting, held while the folder is removed). A held lock is a live folder whatever
    its pid (another PID namespace); a folder with no lock file is being made, and left."""
    pattern = re.compile(re.escape(kind) + r"-[0-9]+-.+")
    try:
        entries = list(os.scandir(root))
    except OSError:
        return
    for e in entries:
        try:
            if not pattern.fullmatch(e.name) or not e.is_dir(follow_symlinks=False) or e.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
            fd = os.open(os.path.join(e.path, LOCK_FILE), os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError:
            continue
        try:
            if stat.S_ISREG(os.fstat(fd).st_mode):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                _remove_locked(e.path)
        except OSError:  # held: in use
            pass
        finally:
            os.close(fd)


def _private_tempdir(kind: str) -> tuple[pathlib.Path, int]:
    """A fresh folder `kind`-<pid>-XXXXXXXX of the temporary folder (mode 0700) and the
    descriptor of its :data:`LOCK_FILE`, held locked (``flock``) until it is closed, as hev's
    own temporary folders are (cosim's ``private_tempdir``); the abandoned folders of that
    kind are removed first (:func:`_sweep_abandoned`)."""
    _sweep_abandoned(pathlib.Path(tempfile.gettempdir()), kind)
    d = pathlib.Path(tempfile.mkdtemp(prefix=f"{kind}-{os.getpid()}-"))
    # locked under another name, then renamed: a lock file that exists is held (or was)
    fd = os.open(d / ".lock.new", os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.rename(d / ".lock.new", d / LOCK_FILE)
    except BaseException:
        os.close(fd)
        shutil.rmtree(d, ignore_errors=True)
        raise
    return d, fd


# the most of a worker hev's stderr kept [bytes] (hev sweep's workers keep as much): its last
# message is what an error row quotes, and an FMU that prints a lot (8 kB a step: 9.4 GB over a
# whole NEDC) must not fill the worker's disk or memory
LOG_TAIL = 64 << 10


class _LogTail:
    """A process's stderr, drained as it comes by a thread (a full pipe would block the
    process), its last :data:`LOG_TAIL` bytes kept."""

    def __init__(self, pipe):
        self._buf = bytearray()
        self._total = 0  # (every byte the process wrote)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, args=(pipe,), name="hev-stderr", daemon=True)
        self._thread.start()

    def _drain(self, pipe):
        fd = pipe.fileno()
        try:
            while chunk := os.read(fd, 65536):
                with self._lock:
                    self._buf += chunk
                    self._total += len(chunk)
                    if len(self._buf) > 2 * LOG_TAIL:
                        del self._buf[:-LOG_TAIL]
        except OSError:
            pass
        finally:
            pipe.close()

    def held(self) -> int:
        """The bytes kept (at most 2 :data:`LOG_TAIL`)."""
        with self._lock:
            return len(self._buf)

    def written(self) -> int:
        """How many bytes the process has written so far (the mark of a case's start)."""
        with self._lock:
            return self._total

    def text(self, mark: int = 0) -> tuple[str, str | None]:
        """The last :data:`LOG_TAIL` bytes as text (an FMU's bytes need not be UTF-8), once the
        pipe has ended or after a second (a process hev started may hold it open), and those
        of them written after `mark` (:meth:`written`; None if some were not kept)."""
        self._thread.join(1.0)
        with self._lock:
            last = bytes(self._buf[-LOG_TAIL:])
            n = self._total - mark
            since = last[len(last) - n:].decode("utf-8", errors="replace") if n <= len(last) else None
            return last.decode("utf-8", errors="replace"), since


class HevWorker(WorkerPlugin):
    """A worker's ``hev sweep-case --serve`` on the FMUs shipped with the plugin.

    The process starts at the worker's first case and lives until the plugin is removed (the
    end of the sweep) or the worker closes; one that ended (killed, crashed) is started again
    at the next case. A run that fails is a row with status "error" (as in ``hev sweep``), as
    is one that takes longer than its ``time_limit_s`` (its process is ended) and one whose
    process ends mid-case by itself (an FMU that crashes or exits: the row ``hev sweep`` writes
    for it, naming the exit status or signal and the process's last message). The plugin
    tells those from its own ending of the process: :meth:`teardown` records that the worker
    is closing before it ends the process, and a case that process was running raises and
    stays missing, to be run again by a resume. A case the worker cannot run at all (no hev
    binary, other FMUs than the client's: another run key) raises too.
    """

    def __init__(self, fmus: dict[str, bytes], hev: str):
        self.fmus = fmus
        self.hev = hev
        # one plugin per sweep: two sweeps on one cluster each remove their own at their end
        self.name = f"hev-sweep-{uuid.uuid4().hex[:12]}"
        self._proc = None
        self._err = None
        self._lock = threading.Lock()
        self._closing = False

    def __getstate__(self):  # what travels: the FMUs and the binary's path
        return {"fmus": self.fmus, "hev": self.hev, "name": self.name}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._proc, self._err, self._lock, self._closing = None, None, threading.Lock(), False
        self._runs_lock, self._machine, self._fmu_lock = None, None, None

    def setup(self, worker=None):
        self._machine = None
        try:
            self.fmu_dir, self._fmu_lock = _fmu_cache(self.fmus)
        except OSError as e:
            if not _machine_error(e):
                raise
            # (the worker's temporary folder full: each case is told so, not a row)
            self._machine = {MACHINE: f"writing the worker's copy of the FMUs: {e}", MACHINE_ERRNO: e.errno}
            return
        # where the worker's hev writes a case's files (runs/<run_id>/), as hev sweep's workers
        # write them into --out: a fresh folder of this user's (mode 0700), so that what a run
        # that crashed had written is there to be sent to the client; locked while this
        # process lives, so that the folder of a worker that was killed (no teardown) is
        # removed by the next worker's setup
        self.runs_root, self._runs_lock = _private_tempdir(RUNS_KIND)

    def teardown(self, worker=None):
        # a case in flight (a run that hangs, a host cut off from the scheduler) holds the
        # lock until its reply: its process is ended first, so that the reply returns (an
        # error) and the worker can close; recorded first, so that the end of that process is
        # not taken for the case's own crash (the case stays missing, to be run again)
        self._closing = True
        p = self._proc
        if p is not None:
            _end(p)
        with self._lock:
            self._stop()
            root = getattr(self, "runs_root", None)
            if root is not None:
                _remove_locked(root)
            lock, self._runs_lock = getattr(self, "_runs_lock", None), None
            if lock is not None:
                os.close(lock)
            # (the FMUs' folder is left to the next worker's setup, which removes it if no
            # worker holds it then)
            lock, self._fmu_lock = getattr(self, "_fmu_lock", None), None
            if lock is not None:
                os.close(lock)

    def _stop(self, kill=False):
        p, self._proc = self._proc, None
        if p is None:
            return
        _end(p, kill)
        p.stdout.close()
        os.close(self._lifeline)
        self._err = None  # (its thread ends with the pipe)

    def _start(self):
        self._stop()
        # the read end of a pipe whose write end only this process holds (not inherited by
        # anything else it starts): hev ends when it closes, this process having died, even
        # where a wrapper script (worker_hev) is hev's parent and lives on
        r, self._lifeline = os.pipe()
        cmd = [self.hev, "sweep-case", "--serve", "--fmu-dir", str(self.fmu_dir), "--results-root", str(self.runs_root), "--parent-fd", str(r)]
        try:
            # its own process group: ended with whatever it started (a wrapper's children too)
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1, start_new_session=True, pass_fds=(r,))
        except OSError as e:
            os.close(self._lifeline)
            raise RuntimeError(f"{' '.join(cmd)}: {e}") from e
        finally:
            os.close(r)
        self._err = _LogTail(self._proc.stderr)
        self._served = 0  # (the cases this process replied to)

    def _take_files(self, run_id) -> dict:
        """The files the worker's hev kept of run `run_id` (a plain folder name: the plan's
        run key) in runs/<run_id>/ of the plugin's folder, name to contents (a run ended
        mid-way: its rows so far as :data:`PARTIAL`); the folder is removed."""
        if not isinstance(run_id, str) or not _SAFE_RUN_ID.fullmatch(run_id):
            raise RuntimeError(f"run_id {run_id!r} is not a plain folder name")
        d = self.runs_root / "runs" / run_id
        files = {}
        for name in (*RUN_FILES, PARTIAL):
            try:
                files[name] = (d / name).read_bytes().decode("utf-8", errors="replace")
            except FileNotFoundError:
                pass
        shutil.rmtree(d, ignore_errors=True)
        return files

    def log_held(self) -> int:
        """The bytes held of the worker hev's stderr (0 without a process)."""
        return self._err.held() if self._err is not None else 0

    def run(self, entry: dict) -> dict:
        """The case's sweep.csv row, by column."""
        return self.reply(entry)["cells"]

    def reply(self, entry: dict) -> dict:
        """The worker's reply to the case: {"run_id", "cells": the row by column} and, for a
        case with ``"results": true``, "files": {name: contents} (what the run kept)."""
        run_id = entry.get("run_id")
        with self._lock:
            if getattr(self, "_machine", None):
                return {"run_id": run_id, **self._machine}
            if self._proc is None or self._proc.poll() is not None:
                try:
                    self._start()
                except RuntimeError as e:
                    if not _machine_error(e.__cause__):
                        raise
                    # (the case never reached a hev: too few descriptors, no memory)
                    return {"run_id": run_id, MACHINE: f"starting the worker's hev: {e}", MACHINE_ERRNO: e.__cause__.errno}
            limit = entry.get("time_limit_s")
            # (the folder of the run's files, named in hev's messages, as the client has it)
            here, there = str(self.runs_root / "runs" / str(run_id)), f"runs/{run_id}"
            mark, sent = self._err.written(), None
            try:
                line = json.dumps(entry) + "\n"
                self._proc.stdin.write(line)
                self._proc.stdin.flush()
                sent = len(line.encode())
                if limit is not None and not select.select([self._proc.stdout], [], [], limit)[0]:
                    # a run that hangs: ended with its process, as hev sweep ends its worker,
                    # and hev's error row for it is the reply (the sweep runs it not again)
                    self._stop(kill=True)
                    line = _hev(self.hev, "sweep-case", "--timed-out", "-", stdin=json.dumps(entry)).stdout
                else:
                    line = self._proc.stdout.readline()
            except OSError:
                line = ""
            if not line:  # the process ended mid-case; a new one is started next time
                p, err, served = self._proc, self._err, self._served
                # the case's line still whole in hev's input: it ended before reading it
                read_nothing = sent is None or _unread(p.stdin) == sent
                self._stop()
                log, log_of_case = (t.replace(here, there) if t is not None else None for t in err.text(mark))
                if self._closing:  # ended by teardown: not the case's doing
                    raise RuntimeError(f"{self.hev} sweep-case --serve was ended during case {run_id} as its worker closed (exit status {p.returncode}): the case stays missing")
                if p.returncode == 2 and "unexpected argument" in log:
                    # a hev that does not take this plugin's options (older than this package)
                    # ran nothing: not the case's error row
                    raise RuntimeError(f"{self.hev} does not take `{' '.join(p.args[1:])}` (a hev binary older than this package?): {log.strip().splitlines()[0]}; the case stays missing")
                # by itself (an FMU crashed or exited): hev sweep's error row for it (or hev's
                # word that the machine failed: its loader could not start it)
                try:
                    told = {"worker_log": log, "worker_log_of_case": log_of_case, "worker_cases_before": served, "worker_read_nothing": read_nothing}
                    line = _hev(self.hev, "sweep-case", "--ended", str(p.returncode), "-", stdin=json.dumps({**entry, **told})).stdout
                except RuntimeError as e:
                    # a hev that cannot run even to say so (too few descriptors for its loader):
                    # the machine's failure, not the case's
                    return {"run_id": run_id, MACHINE: f"the worker's hev could not be run: {e}"}
            else:
                self._served += 1
            reply = json.loads(line)
            if MACHINE in reply:  # (the client stops: the case stays missing)
                return reply
            if "refused" in reply:
                raise RuntimeError(f"{self.hev} sweep-case: {reply['refused']}")
            if entry.get("results"):
                # what the run wrote, ended or cut short (then its rows so far, as PARTIAL)
                files = self._take_files(run_id)
                cells = reply.get("cells", {})
                if cells.get("status") in ("ok", "stranded") and not set(RUN_FILES) <= set(files):
                    raise RuntimeError(f"{self.hev} sweep-case sent no files for case {run_id} with results = true (a hev binary older than this package?)")
                reply["files"] = files
                if "error" in cells:
                    cells["error"] = cells["error"].replace(here, there)
        return reply


def _unread(pipe) -> int | None:
    """The bytes written into `pipe` (a process's stdin) and not read yet (FIONREAD, which Linux
    answers on either end of a pipe), or None."""
    import array
    import termios

    n = array.array("i", [0])
    try:
        fcntl.ioctl(pipe.fileno(), termios.FIONREAD, n)
    except (OSError, ValueError):
        return None
    return n[0]


def _end(p: subprocess.Popen, kill: bool = False) -> None:
    """Ends a worker's ``hev sweep-case --serve``: at the end of its input, or killed with its
    process group after 5 s (at once with `kill`)."""
    try:
        p.stdin.close()  # the process ends at the end of its input
    except OSError:
        pass
    try:
        p.wait(timeout=0 if kill else 5)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait()


def _workers_died(hev: str, entry: dict, exc) -> dict:
    """hev's reply for a case on which Dask gave up (`exc`, its ``KilledWorker``): the error row
    naming how many worker processes died running it and the last one."""
    last = getattr(getattr(exc, "last_worker", None), "address", None)
    n = getattr(exc, "allowed_failures", 0) + 1
    extra = {"last_worker": str(last)} if last else {}
    return json.loads(_hev(hev, "sweep-case", "--workers-died", str(n), "-", stdin=json.dumps({**entry, **extra})).stdout)


def run_case(entry: dict, plugin: str) -> dict:
    """One case on this worker (a Dask task): the reply of the worker's :class:`HevWorker`
    named `plugin`, {"run_id", "cells": the row, and "files" when the entry asks for them}."""
    from dask.distributed import get_worker

    return get_worker().plugins[plugin].reply(entry)


_SAFE_RUN_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def _hevs_folder(path: pathlib.Path, what: str) -> pathlib.Path:
    """`path`, a folder hev makes itself in `out` (runs/, runs/<run_id>/), made or found as a
    real folder: a symbolic link planted there, or a file, is refused, never followed (as
    ``hev sweep`` refuses them)."""
    try:
        os.mkdir(path)
    except FileExistsError:
        pass
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        raise RuntimeError(f"{what} {path} is a symbolic link: refused (hev makes this folder itself; remove the link)")
    if not stat.S_ISDIR(st.st_mode):
        raise RuntimeError(f"{what} {path} is not a folder: move it away")
    return path


def write_run_files(out: str | os.PathLike, run_id: str, files: dict[str, str]) -> None:
    """Writes a run's files (name to contents, from a worker's reply) to `out`/runs/`run_id`/,
    each atomically (a temporary file in that folder, then ``os.replace``); no files, no
    folder. `run_id` must be one plain path component and each name one of :data:`RUN_FILES`
    or :data:`PARTIAL` (both come from the worker)."""
    if not isinstance(run_id, str) or not _SAFE_RUN_ID.fullmatch(run_id):
        raise ValueError(f"run_id {run_id!r} is not a plain folder name")
    if not files:
        return
    unknown = sorted(set(files) - {*RUN_FILES, PARTIAL})
    if unknown:
        raise ValueError(f"run {run_id}: unexpected files {unknown} (a run keeps {', '.join(RUN_FILES)}, or {PARTIAL} when it was cut short)")
    pathlib.Path(out).mkdir(parents=True, exist_ok=True)  # (the user's: a link to a folder is followed)
    d = _hevs_folder(_hevs_folder(pathlib.Path(out) / "runs", "the sweep's runs folder") / run_id, "the run's folder")
    for name in (*RUN_FILES, PARTIAL):
        if name not in files:
            continue
        # the bytes hev wrote: UTF-8, its own line ends
        _write_atomically(d, name, files[name].encode("utf-8"))


# Dask's diagnostics that wake every process many times a second, for a dashboard the sweep's
# LocalCluster does not start: the statistical profiler (every 10 ms), the event loop's
# blocked-loop check (every 20 ms), the system monitor (500 ms), the nanny's memory check
# (100 ms). A LocalCluster of 2 workers idling took 11 % of one core with Dask's defaults,
# 1.5 % with these (the worker's memory limit is still enforced, checked each second).
QUIET_DASK = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def local_cluster(n_workers: int = 2):
    """The sweep's LocalCluster: `n_workers` processes of one thread (one run at a time each),
    no dashboard, and Dask's diagnostics quieted (:data:`QUIET_DASK`)."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set(QUIET_DASK):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)


class _QuietCancelRace:
    """A logging filter that drops one record: the traceback distributed (2026.11.0 and the
    releases before it) logs, through tornado's "tornado.application" logger, when Ctrl-C
    reaches a client's blocking call before that call's coroutine has started: its ``sync()``
    then schedules a ``cancel`` that reads the coroutine's future before it was assigned and
    raises NameError in the event loop. There is nothing to cancel then (the call never
    started), the KeyboardInterrupt goes on as it should, and the sweep says it was
    interrupted; the traceback would only tell a user who pressed Ctrl-C that something broke.
    Every other record passes."""

    def filter(self, record) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if not isinstance(exc, NameError):
            return True
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        code = tb.tb_frame.f_code if tb is not None else None
        return not (code is not None and code.co_name == "cancel" and pathlib.PurePath(code.co_filename).parts[-2:] == ("distributed", "utils.py"))


def _quiet_cancel_race() -> None:
    """Installs :class:`_QuietCancelRace` on tornado's logger, once."""
    import logging

    logger = logging.getLogger("tornado.application")
    if not any(isinstance(f, _QuietCancelRace) for f in logger.filters):
        logger.addFilter(_QuietCancelRace())


def _client(scheduler: str | None, n_workers: int):
    from dask.distributed import Client

    _quiet_cancel_race()
    if scheduler:
        return Client(scheduler), None
    cluster = local_cluster(n_workers)
    return Client(cluster), cluster


def run_sweep(
    spec: str | os.PathLike,
    out: str | os.PathLike,
    scheduler: str | None = None,
    n_workers: int = 2,
    hev: str = "hev",
    worker_hev: str | None = None,
    fmu_dir: str | os.PathLike | None = None,
    plots: bool = True,
    log=sys.stderr,
    max_cases: int | None = None,
    max_steps: int | None = None,
    drop_other_rows: bool = False,
    case_timeout: float | None = None,
    worker_wait: float = 60.0,
) -> dict:
    """Runs the cases of `spec` missing from `out`/sweep.csv on a Dask cluster (`scheduler`
    tcp://host:8786, or a LocalCluster of `n_workers`, at least 1), then finishes sweep.csv with
    ``hev``; a scheduler that no worker joins within `worker_wait` seconds is an error.
    Returns {"total", "submitted", "ok", "failed", "not_run"}. With the spec's ``results = true``
    each run's results.csv and summary.txt come back with its row and are written to
    `out`/runs/<run_id>/ before the row is appended to sweep.csv.

    The client holds `out`'s lock (:class:`OutLock`, the one ``hev`` takes) from its plan to its
    last appended row, and ``hev sweep --no-run`` takes it for the end; the plan refuses what
    ``hev sweep`` refuses (`max_cases`, `max_steps` and `drop_other_rows` are its
    ``--max-cases``, ``--max-steps`` and ``--drop-other-rows``). A case that takes longer than
    its ``time_limit_s`` (`case_timeout`, ``--case-timeout``, or ``hev sweep``'s default for its
    steps) has its worker's ``hev`` ended and is the error row ``hev sweep`` writes for it,
    naming the limit (a resume does not run it again); so is a case whose worker's ``hev``
    ends by itself mid-case (an FMU that crashes or exits), and a case on which Dask gives up
    because every worker process that ran it died (``KilledWorker``) is an error row naming
    that. A failure of the machine (a worker's hev replying ``"machine"``: its TMPDIR full, too
    few descriptors; the client unable to write a run's files) is no row: nothing more is
    submitted, the queued cases are cancelled, and a RuntimeError names the error, the file
    and the case, which stays missing for a resume."""
    if not scheduler and n_workers < 1:
        raise RuntimeError(f"n_workers = {n_workers}: a LocalCluster needs at least 1 worker (--workers)")
    out = pathlib.Path(out)
    if out.exists() and not out.is_dir():
        raise RuntimeError(f"--out {out} is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RuntimeError(f"--out {out}: cannot make the folder: {e.strerror or e}") from None
    shared = _sweep_args(spec, out, fmu_dir, max_cases, max_steps, drop_other_rows, case_timeout)
    finish = shared + ["--no-run"]
    csv_path = out / "sweep.csv"
    lock = OutLock(out)
    lock.acquire()
    try:
        stats = _run_locked(out, hev, worker_hev, fmu_dir, scheduler, n_workers, log, shared, finish, csv_path, lock, worker_wait)
    finally:
        lock.release()
    _hev(hev, *finish, *([] if plots else ["--no-plots"]), log=log)
    return stats


# the most cases submitted and not yet handled, at least (twice the cluster's threads, if
# more): the client and the scheduler hold a few kB for each, where a sweep of 1e6 cases
# submitted whole held them all (its plan alone was 760 MB of JSON)
IN_FLIGHT = 1000


class _PlanStream:
    """``hev sweep --plan-lines``, read as it comes: :attr:`head` (its first line: "columns",
    "cases" and "pending" counts, "results", "fmu_dir") and :meth:`cases` (the entry of each
    pending run, one a line); hev's messages (warnings, a cut-off line of sweep.csv) go to
    `log` once the first line is in, an error of hev's is raised with its message."""

    def __init__(self, hev: str, args: list[str], log=None):
        self.args = [*args, "--plan-lines"]
        self.hev = hev
        # (a file, not a pipe: hev's messages can never block it)
        self._err = tempfile.TemporaryFile()
        try:
            self.proc = subprocess.Popen([hev, *self.args], stdout=subprocess.PIPE, stderr=self._err, text=True)
        except OSError as e:
            self._err.close()
            raise RuntimeError(f"{hev}: cannot run it: {e.strerror or e} (give --hev, the hev binary's path)") from None
        try:
            line = self.proc.stdout.readline()
            if not line:
                self.close()  # (raises hev's error)
                raise RuntimeError(f"{hev} {' '.join(self.args)}: no plan written")
            self.head = json.loads(line)
        except BaseException:
            self.close(check=False)
            raise
        said = self._said().strip()
        if log is not None and said:
            print(said, file=log)

    def _said(self) -> str:
        self._err.seek(0)
        return self._err.read().decode("utf-8", errors="replace")

    def cases(self):
        """The pending runs' entries, one at a time; at the end, hev's error if it failed."""
        for line in self.proc.stdout:
            yield json.loads(line)
        self.close()

    def close(self, check: bool = True) -> None:
        """Ends hev (killed if it is still writing: a plan writes nothing else) and raises its
        error (`check`) if it failed."""
        if self.proc.returncode is not None:
            return  # (closed before)
        if self.proc.poll() is None and not check:
            self.proc.kill()
        self.proc.stdout.close()
        rc = self.proc.wait()
        said = self._said()
        self._err.close()
        if check and rc != 0:
            raise RuntimeError(f"{self.hev} {' '.join(self.args)}: {said.strip()}")


def _run_locked(out, hev, worker_hev, fmu_dir, scheduler, n_workers, log, shared, finish, csv_path, lock, worker_wait) -> dict:
    """:func:`run_sweep` under `out`'s lock, up to the last appended row: the plan read as a
    stream (:class:`_PlanStream`), at most :data:`IN_FLIGHT` cases submitted at a time."""
    plan = _PlanStream(hev, shared, log)
    try:
        if _needs_rewrite(csv_path, plan.head["columns"]):
            # hev rewrites the file (a cut-off last line left out, rows it was asked to drop)
            # under its own lock; then the plan again, under this client's
            plan.close(check=False)
            lock.release()
            _hev(hev, *finish, "--no-plots", log=log)
            lock.acquire()
            plan = _PlanStream(hev, shared)
            if _needs_rewrite(csv_path, plan.head["columns"]):
                raise RuntimeError(f"{csv_path} changed while hev rewrote it: another writer? start the sweep again")
        return _run_plan(plan, out, hev, worker_hev, fmu_dir, scheduler, n_workers, log, csv_path, worker_wait)
    finally:
        plan.close(check=False)


def _run_plan(plan, out, hev, worker_hev, fmu_dir, scheduler, n_workers, log, csv_path, worker_wait) -> dict:
    """The cases of `plan` (a :class:`_PlanStream`) run on the cluster, each row appended to
    `csv_path` as it comes."""
    columns = plan.head["columns"]
    head = plan.head
    results = bool(head.get("results"))
    n = head["pending"]
    if n and results:
        # (a link there is refused before any case is submitted, not at each run's files)
        _hevs_folder(out / "runs", "the sweep's runs folder")
    stats = {"total": head["cases"], "submitted": n, "ok": 0, "failed": 0, "not_run": 0}
    if not n:
        return stats
    fmu_root = pathlib.Path(fmu_dir if fmu_dir is not None else head["fmu_dir"])
    fmus = {f.name: f.read_bytes() for f in sorted(fmu_root.glob("*.fmu"))}
    if not fmus:
        raise RuntimeError(f"no FMUs in {fmu_root} (give fmu_dir)")
    plugin = HevWorker(fmus, worker_hev or hev)
    client, cluster = _client(scheduler, n_workers)
    try:
        from dask.distributed import as_completed
        from distributed import KilledWorker

        try:
            # (a scheduler no worker joins would hold every case for ever)
            client.wait_for_workers(1, timeout=worker_wait)
        except TimeoutError:
            raise RuntimeError(f"no Dask worker joined the scheduler {client.scheduler.address} within {worker_wait:g} s: start `dask worker {client.scheduler.address}` on the workers' hosts") from None
        client.register_plugin(plugin)
        cases = plan.cases()
        # the entry of each case submitted and not yet handled
        futures = {}
        running = as_completed()
        # the case at which the machine failed, and its error: no case is submitted after it
        stopped = None

        def submit_next() -> None:
            e = None if stopped else next(cases, None)
            if e is not None:
                e = {**e, "results": True} if results else e
                fut = client.submit(run_case, e, plugin.name, key=f"hev-sweep-{e['run_id']}", pure=False)
                futures[fut] = e
                running.add(fut)

        for _ in range(max(IN_FLIGHT, 2 * sum(client.nthreads().values()))):
            submit_next()
        new_file = not csv_path.is_file() or csv_path.stat().st_size == 0
        with open(csv_path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
            if new_file:
                w.writeheader()
            for i, fut in enumerate(running, 1):
                # dropped once handled: a result (with results = true a run's files, 6 MB
                # for a whole NEDC) is then released from its worker's memory
                entry = futures.pop(fut)
                run_id = entry["run_id"]
                if fut.cancelled():  # (after the machine failed: it stays missing)
                    continue
                submit_next()
                try:
                    try:
                        reply = fut.result()
                    except KilledWorker as exc:
                        # every worker that ran it died (Dask gave up): hev's error row
                        reply = _workers_died(hev, entry, exc)
                    if MACHINE in reply:
                        raise _MachineFailed(reply[MACHINE])
                    row = reply["cells"]
                    if row.get("run_id") != run_id:
                        raise RuntimeError(f"the worker's row is of run {row.get('run_id')!r}")
                    if results:
                        files = reply["files"]
                        if row.get("status") in ("ok", "stranded") and sorted(files) != sorted(RUN_FILES):
                            raise RuntimeError(f"the worker sent {sorted(files)} for a run that ended, not {list(RUN_FILES)}")
                        # the files first: a row in sweep.csv always has its files
                        try:
                            write_run_files(out, run_id, files)
                        except OSError as e:
                            if _machine_error(e):
                                raise _MachineFailed(f"writing the run's files to {out / 'runs' / run_id}: {e}") from None
                            raise
                except _MachineFailed as e:
                    # not the case's result: it stays missing, and no case is started after it
                    if stopped is None:
                        stopped = (entry, str(e))
                        client.cancel([x for x in futures if not x.done()])
                    continue
                except Exception as exc:  # the worker could not run it: it stays missing
                    stats["not_run"] += 1
                    print(f"hev_sweep: case {run_id} was not run: {exc}", file=log)
                    continue
                w.writerow(row)
                f.flush()
                stats["ok" if row.get("status") == "ok" else "failed"] += 1
                print(f"hev_sweep: {i}/{n} runs", file=log)
    finally:
        try:
            client.unregister_worker_plugin(plugin.name)  # each worker's hev process ends
        except Exception as exc:  # a cluster already gone: its processes went with it
            print(f"hev_sweep: removing the worker plugin: {exc}", file=log)
        client.close()
        if cluster is not None:
            cluster.close()
    if stopped is not None:
        entry, error = stopped
        cells = ", ".join(f"{k} = {v}" for k, v in entry["case"].get("cells", []))
        missing = n - stats["ok"] - stats["failed"]
        raise RuntimeError(
            f"the sweep stopped at case {entry['run_id']} ({cells}): the machine failed, not the case: {error}; no further case was started; "
            f"the rows returned are kept in {csv_path}, and the {missing} case(s) not run (this one among them) have no row: once the machine has room "
            "(space, descriptors, memory), the same command runs them")
    return stats


class _MachineFailed(Exception):
    """A case that could not be run for a failure of the machine (a worker's hev said so, or
    the client could not write its files): the sweep stops, the case stays missing."""
