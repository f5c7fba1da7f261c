"""What an FMU does to the worker process that runs it, told for what it is: an FMU that closes
the worker's standard input cannot cut the worker off from its cases (it reads them from its
own copy of the pipe, with /dev/null at descriptor 0), and a crash in a thread an FMU left
running, outside any FMU call of the case it ends, says so in that case's error row; in `hev
sweep`'s workers and on a Dask worker alike."""
import csv
import subprocess

import pytest

from hostile import hostile_fmus
from test_sweep_dask import figures
from test_whole_vehicle import HEV
from conftest import FMU_DIR

hev_sweep = pytest.importorskip("hev_sweep", reason="pip install -r python/hev_sweep/requirements.txt ./python/hev_sweep")

# 3 runs of NEDC's first 2 s, one after another on one worker
SPEC = '[base]\nstop = 2.0\n[grid]\nstrategy = ["excluding", "mixed", "ecms"]\n'

# fmi2DoStep closes descriptor 0 once per process, at t = 1 s of its first run
CLOSES_STDIN = ("static int closed;", "if (t >= 1.0 && !closed) { closed = 1; close(0); }", "")
# the first instance starts a thread that crashes (SIGSEGV) once a second instance, in the next
# case on the same worker, reaches t = 1 s; that instance's step then waits for the crash, so
# the crash falls in that case whatever the machine's speed (on the thread's own stack: outside
# any of the case's FMU calls, which are the main thread's)
LEAVES_A_THREAD = (
    "#include <pthread.h>\nstatic volatile int made, go;\n"
    "static void *bomb(void *a) { (void)a; while (!go) usleep(1000); *(volatile int *)0 = 0; return 0; }",
    "if (made >= 2 && t >= 1.0) { go = 1; for (;;) usleep(1000); }",
    "if (++made == 1) { pthread_t th; pthread_create(&th, 0, bomb, 0); }",
)


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def sweep(tmp_path, fmus, out):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    p = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(fmus), "--no-plots", "--jobs", "1"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return rows(out / "sweep.csv")


def dask_sweep(tmp_path, fmus, out):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    s = hev_sweep.run_sweep(spec, out, n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)
    assert s["not_run"] == 0, s
    return rows(out / "sweep.csv")


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    d = tmp_path_factory.mktemp("clean")
    sweep(d, FMU_DIR, d / "out")
    return figures(d / "out" / "sweep.csv")


@pytest.mark.parametrize("how", [sweep, dask_sweep], ids=["hev-sweep", "dask"])
def test_an_fmu_that_closes_the_workers_stdin_leaves_every_row_right(tmp_path, clean, how):
    """close(0) in fmi2DoStep of the worker's first case: that case and the next ones on the
    same worker run to their end with the figures of the real FMUs (before, the next case was an
    error row "exited with status 1 (an FMU crashed or ended the process)": the worker read
    its cases on descriptor 0)."""
    fmus = hostile_fmus(tmp_path, CLOSES_STDIN[1], CLOSES_STDIN[0])
    got = how(tmp_path, fmus, tmp_path / "out")
    assert [r["status"] for r in got] == ["ok"] * 3, [r["error"] for r in got]
    # (the run_id differs: it is the key of the FMUs' contents)
    assert [r[1:] for r in figures(tmp_path / "out" / "sweep.csv")] == [r[1:] for r in clean]


@pytest.mark.parametrize("how", [sweep, dask_sweep], ids=["hev-sweep", "dask"])
def test_a_crash_in_a_thread_left_by_an_earlier_cases_fmu_says_so_in_the_row(tmp_path, how):
    """The first case's FMU leaves a thread that crashes during the second case: the first row
    stays ok, the second is an error row saying that the worker crashed outside this case's
    FMU calls, most likely in a thread of an earlier case's FMU; a new worker runs the third."""
    scope, act, instantiate = LEAVES_A_THREAD
    fmus = hostile_fmus(tmp_path, act, scope, instantiate_act=instantiate)
    got = how(tmp_path, fmus, tmp_path / "out")
    assert [r["status"] for r in got] == ["ok", "error", "ok"], [r["error"] for r in got]
    e = got[1]["error"]
    assert "killed by signal 11 (SIGSEGV): it crashed outside this case's FMU calls (a thread left running by the FMU of an earlier case? this worker had run 1 case(s) before)" in e, e
    assert "an FMU crashed or ended the process" not in e, e
