"""A sweep whose machine fails stops and says so: a full `runs/` or TMPDIR (ENOSPC), too few
file descriptors (EMFILE) are not the case's results. `hev sweep` and the Dask client start no
further case, keep every row already written, leave the failed case missing (no error row, so
a resume runs it) and end with an error naming the error, the file and the case; a resume with
room runs what is missing and gives the sweep.csv of an uninterrupted run. A run's unpacked
FMU folders are removed even when descriptors are short (by path, one descriptor at a time)."""
import contextlib
import csv
import os
import resource
import subprocess

import pytest

from conftest import FMU_DIR
from test_sweep_dask import figures
from test_whole_vehicle import HEV

# 4 runs of NEDC's first 2 s; with results = true each keeps some 12 kB (three 4 kB pages)
SPEC = """[base]
stop = 2.0
results = {results}

[grid]
strategy = ["excluding", "mixed", "ecms", "mpc"]
"""

needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="mounts a tmpfs (root, as CI runs)")


@contextlib.contextmanager
def tmpfs(path, options, fill=False):
    """A tmpfs mounted on `path` (made) with `options` ("size=28k"), `fill`ed to its last
    byte, unmounted after."""
    path.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], check=True)
    try:
        if fill:
            with contextlib.suppress(OSError), open(path / "fill", "wb", buffering=0) as f:
                while True:
                    f.write(b"\0" * 4096)
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=True)


def spec_file(tmp_path, results):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(results=str(results).lower()))
    return spec


def sweep(spec, out, *flags, env=None, nofile=None):
    def limit():
        if nofile is not None:
            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))
    return subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots", *flags],
                          capture_output=True, text=True, env={**os.environ, **(env or {})}, preexec_fn=limit)


def rows(path):
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """sweep.csv's figures of an uninterrupted `hev sweep` of SPEC, by `results`."""
    got = {}
    for results in (True, False):
        d = tmp_path_factory.mktemp(f"whole-{results}")
        p = sweep(spec_file(d, results), d / "out")
        assert p.returncode == 0, p.stderr
        got[results] = figures(d / "out" / "sweep.csv")
        assert len(got[results]) == 5
    return got


def assert_stopped(p, out, error, file, started_at_most):
    """`hev sweep` stopped on the machine's error: exit != 0, its message names the error, the
    file and a case that has no row; the rows written are all results (none an error row),
    and no case was started after the failed one (`started_at_most` rows and it)."""
    assert p.returncode != 0, p.stdout + p.stderr
    got = rows(out / "sweep.csv")
    assert all(r["status"] == "ok" for r in got), [r["error"] for r in got]
    assert len(got) <= started_at_most, len(got)
    assert error in p.stderr and file in p.stderr and "the sweep stopped" in p.stderr, p.stderr
    stopped_at = p.stderr.split("the sweep stopped at case ")[1][:16]
    assert stopped_at not in {r["run_id"] for r in got}, p.stderr
    assert "the same command runs them" in p.stderr, p.stderr
    return got


@needs_root
@pytest.mark.parametrize("in_process", [False, True], ids=["workers", "in-process"])
@pytest.mark.parametrize("options,said,at_most", [
    ("size=28k", "No space left on device", 3),
    ("size=1m,ro", "Read-only file system", 0),
], ids=["full", "read-only"])
def test_a_full_or_read_only_runs_folder_stops_the_sweep_and_a_resume_completes_it(tmp_path, uninterrupted, in_process, options, said, at_most):
    spec = spec_file(tmp_path, True)
    out = tmp_path / "out"
    flags = ["--in-process"] if in_process else []
    with tmpfs(out / "runs", options):
        p = sweep(spec, out, *flags)
        got = assert_stopped(p, out, said, f"{out}/runs/", at_most)
        # no case after the failed one: only its folder and those of the rows are there
        assert len(list((out / "runs").iterdir())) <= len(got) + 1
    p = sweep(spec, out, *flags)
    assert p.returncode == 0, p.stderr
    assert figures(out / "sweep.csv") == uninterrupted[True]


@needs_root
@pytest.mark.parametrize("in_process", [False, True], ids=["workers", "in-process"])
def test_a_full_tmpdir_stops_the_sweep_and_a_resume_completes_it(tmp_path, uninterrupted, in_process):
    spec = spec_file(tmp_path, False)
    out = tmp_path / "out"
    flags = ["--in-process"] if in_process else []
    with tmpfs(tmp_path / "tmp", "size=64k", fill=True) as tmp:
        p = sweep(spec, out, *flags, env={"TMPDIR": str(tmp)})
        if in_process:  # the FMUs are unpacked once, before any case: refused at once
            assert p.returncode != 0 and "No space left on device" in p.stderr and str(tmp) in p.stderr, p.stderr
            assert rows(out / "sweep.csv") == []
        else:
            assert_stopped(p, out, "No space left on device", f"{tmp}/cosim-fmu-", 0)
    p = sweep(spec, out, *flags)
    assert p.returncode == 0, p.stderr
    assert figures(out / "sweep.csv") == uninterrupted[False]


def worker_wrapper(tmp_path, line):
    """A `--worker-hev` that runs `line` (shell) before it becomes the real hev (its help too)."""
    script = tmp_path / "worker-hev"
    script.write_text(f'#!/bin/sh\n[ "$2" = --help ] && exec "{HEV}" "$@"\n{line}\nexec "{HEV}" "$@"\n')
    script.chmod(0o755)
    return script


@pytest.mark.parametrize("where,said", [
    ("sweep", "Too many open files"),
    ("ulimit -n 9", "Too many open files"),
    ("ulimit -n 7", "Battery.fmu: cannot open: Too many open files"),
    ("ulimit -n 6", "stdin: Too many open files"),
    ("ulimit -n 4", "stdout: Too many open files"),
    ("ulimit -n 3", "error while loading shared libraries"),
], ids=["sweep", "worker", "worker-reread", "worker-stdin", "worker-stdout", "worker-loader"])
def test_too_few_descriptors_stop_the_sweep_and_a_resume_completes_it(tmp_path, uninterrupted, where, said):
    """`ulimit -n` too low for the sweep to start its worker (its pipes), for the worker to
    unpack its FMUs, to read again the FMUs the plan read (at 7 it has the descriptor for a
    model description but not the two for the archive's digest of the run's key: before, the
    worker refused the case, an error row for each), to take its own copies of stdin and stdout
    (at 6 and 4: before, its reply went to its stderr, or it said that stdout was closed, and
    each case was an error row), or for the loader to start the worker at all: EMFILE stops
    the sweep; with the limit lifted a resume completes it."""
    spec = spec_file(tmp_path, False)
    out = tmp_path / "out"
    if where == "sweep":
        p = sweep(spec, out, nofile=10)
    else:
        p = sweep(spec, out, "--worker-hev", str(worker_wrapper(tmp_path, where)))
    assert_stopped(p, out, said, "", 0)
    assert "the machine failed (EMFILE)" in p.stderr, p.stderr
    p = sweep(spec, out)
    assert p.returncode == 0, p.stderr
    assert figures(out / "sweep.csv") == uninterrupted[False]


def cosim_folders(tmp):
    return sorted(p.name for p in tmp.iterdir() if p.name.startswith("cosim-fmu-"))


@pytest.mark.parametrize("nofile", [10, 12, 14])
def test_a_run_short_of_descriptors_leaves_no_unpacked_fmu_folder(tmp_path, nofile):
    """At `ulimit -n` 10 to 14 `hev simulate` fails to unpack an FMU (or just runs): either way
    no unpacked FMU folder is left in TMPDIR for the next run's cleaner."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()

    def limit():
        resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))
    p = subprocess.run([str(HEV), "simulate", "--fmu-dir", str(FMU_DIR), "--stop", "2", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, env={**os.environ, "TMPDIR": str(tmp), "HEV_NO_SUPERVISOR": "1"}, preexec_fn=limit)
    assert p.returncode == 0 or "Too many open files" in p.stderr, p.stderr
    assert cosim_folders(tmp) == [], (p.returncode, p.stderr)


# --- the same on Dask -------------------------------------------------------------------------

hev_sweep = pytest.importorskip("hev_sweep", reason="pip install -r python/hev_sweep/requirements.txt ./python/hev_sweep")


def dask_sweep(spec, out, **kw):
    return hev_sweep.run_sweep(spec, out, n_workers=1, hev=str(HEV), fmu_dir=FMU_DIR, plots=False, **kw)


@needs_root
def test_a_full_runs_folder_stops_a_dask_sweep_and_a_resume_completes_it(tmp_path, uninterrupted):
    """The client's runs/ full: it submits no more, the case stays missing, the rows returned
    before are kept, and run_sweep raises naming the error, the file and the case."""
    spec = spec_file(tmp_path, True)
    out = tmp_path / "out"
    with tmpfs(out / "runs", "size=28k"):
        with pytest.raises(RuntimeError, match=r"the sweep stopped at case [0-9a-f]{16}") as e:
            dask_sweep(spec, out)
        said = str(e.value)
        assert "No space left on device" in said and f"{out}/runs/" in said, said
        got = rows(out / "sweep.csv")
        assert len(got) <= 3 and all(r["status"] == "ok" for r in got), got
        assert said.split("the sweep stopped at case ")[1][:16] not in {r["run_id"] for r in got}
    s = dask_sweep(spec, out)
    assert s["not_run"] == 0 and s["failed"] == 0, s
    assert figures(out / "sweep.csv") == uninterrupted[True]


@pytest.mark.parametrize("line,error", [
    (None, "No space left on device"),
    ("ulimit -n 9", "Too many open files"),
    ("ulimit -n 7", "Battery.fmu: cannot open: Too many open files"),
    ("ulimit -n 5", "stdin: Too many open files"),
    ("ulimit -n 4", "stdout: Too many open files"),
    ("ulimit -n 3", "error while loading shared libraries"),
], ids=["full-tmpdir", "too-few-descriptors", "too-few-to-read-again", "too-few-for-stdin", "too-few-for-stdout", "too-few-for-the-loader"])
def test_a_machine_error_on_a_dask_worker_stops_the_sweep_and_a_resume_completes_it(tmp_path, uninterrupted, line, error):
    """A worker's hev that cannot unpack its FMUs (its TMPDIR full, or `ulimit -n` too low),
    read again the FMUs the plan read, or take its own copies of stdin and stdout (before:
    error rows, the sweep went on; at 4 it said stdout was closed) replies with the machine's
    error, not a row: the client stops, the cases stay missing."""
    if line is None and os.geteuid() != 0:
        pytest.skip("mounts a tmpfs (root, as CI runs)")
    spec = spec_file(tmp_path, False)
    out = tmp_path / "out"
    with contextlib.ExitStack() as stack:
        if line is None:
            tmp = stack.enter_context(tmpfs(tmp_path / "tmp", "size=64k", fill=True))
            line = f"export TMPDIR={tmp}"
        with pytest.raises(RuntimeError, match=r"the sweep stopped at case [0-9a-f]{16}") as e:
            dask_sweep(spec, out, worker_hev=str(worker_wrapper(tmp_path, line)))
    assert error in str(e.value), str(e.value)
    assert rows(out / "sweep.csv") == []
    s = dask_sweep(spec, out)
    assert (s["submitted"], s["ok"], s["not_run"]) == (4, 4, 0), s
    assert figures(out / "sweep.csv") == uninterrupted[False]


# --- an FMU's words are not the machine's failure -----------------------------------------------

from hostile import hostile_fmus  # noqa: E402

TWO_CASES = '[base]\nstop = 2.0\n[grid]\nstrategy = ["excluding", "mixed"]\n'
# what the FMU says in each: words of a full disk, of a file-descriptor shortage, of a loader
# that could not start the process; none of them is the machine's
ENOSPC_WORDS = "No space left on device (os error 28)"
HOSTILE_WORDS = {
    # fmi2DoStep logs the words and fails
    "logs": ("", f'if (t >= 1.0) {{ cb->logger(cb->env, "battery", 3, "logError", "{ENOSPC_WORDS}"); return 3; }}'),
    # the library does not load: dlopen's error names an undefined symbol of those words
    "fails-to-load": ("extern void no_space_left_on_device_os_error_28__(void);", "if (t < 0.0) no_space_left_on_device_os_error_28__()"),
    # prints the dynamic loader's words of a descriptor shortage, then ends the worker with
    # the loader's status
    "prints-the-loader": ("", r'if (t >= 1.0) { fprintf(stderr, "hev: error while loading shared libraries: libgcc_s.so.1: cannot open shared object file: Error 24\n"); fflush(stderr); _exit(127); }'),
}




def words_fmus(tmp_path, what):
    file_scope, act = HOSTILE_WORDS[what]
    return hostile_fmus(tmp_path, act, file_scope, (b"no_space_left_on_device_os_error_28__", ENOSPC_WORDS.encode()))


@pytest.mark.parametrize("what", sorted(HOSTILE_WORDS))
def test_an_fmus_words_of_a_full_disk_or_a_failed_loader_are_an_error_row_not_the_machines_failure(tmp_path, what):
    """An FMU that logs, fails to load or prints words of the machine's failures ("No space left
    on device (os error 28)", the loader's "error while loading shared libraries") in `hev
    sweep`'s workers: each case is an error row and the sweep goes on to its end (exit 0),
    never "the machine failed"."""
    fmus = words_fmus(tmp_path, what)
    spec = tmp_path / "spec.toml"
    spec.write_text(TWO_CASES)
    out = tmp_path / "out"
    p = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(fmus), "--no-plots"], capture_output=True, text=True)
    assert p.returncode == 0 and "the machine failed" not in p.stderr, p.stderr
    got = rows(out / "sweep.csv")
    assert [r["status"] for r in got] == ["error", "error"], got
    assert all("machine" not in r["error"] for r in got), [r["error"] for r in got]


@pytest.mark.parametrize("what", sorted(HOSTILE_WORDS))
def test_an_fmus_words_of_the_machines_failures_are_an_error_row_on_dask(tmp_path, what):
    """The same FMUs on a Dask worker: error rows, and the sweep ends (no RuntimeError)."""
    fmus = words_fmus(tmp_path, what)
    spec = tmp_path / "spec.toml"
    spec.write_text(TWO_CASES)
    s = hev_sweep.run_sweep(spec, tmp_path / "out", n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)
    assert (s["submitted"], s["failed"], s["not_run"]) == (2, 2, 0), s
    got = rows(tmp_path / "out" / "sweep.csv")
    assert all(r["status"] == "error" and "machine" not in r["error"] for r in got), got


@pytest.mark.parametrize("nofile", [None, 4], ids=["descriptors", "too-few-descriptors"])
@pytest.mark.parametrize("stdout", ["devnull", "closed"])
def test_a_worker_whose_stdout_goes_nowhere_is_refused_also_short_of_descriptors(stdout, nofile):
    """`hev sweep-case --serve` with stdout at /dev/null or closed says its replies would be
    lost and ends with status 1, also when it has no descriptor to spare (stdout is looked at
    itself, not through a copy of it: a failed copy is the machine's EMFILE, not "closed")."""
    def limit():
        if stdout == "closed":
            os.close(1)
        if nofile is not None:
            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))
    p = subprocess.run([str(HEV), "sweep-case", "--serve", "--fmu-dir", str(FMU_DIR)], input="", stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True, preexec_fn=limit)
    assert p.returncode == 1 and "stdout is closed (or /dev/null): the replies, each run's row, would be lost" in p.stderr, p.stderr
