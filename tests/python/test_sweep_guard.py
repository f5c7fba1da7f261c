"""The Dask sweep (python/hev_sweep) loses nothing and refuses what `hev sweep` refuses: it takes
the lock `hev` takes on its output folder, a resume after a last line of sweep.csv cut short
(an interrupted write) runs that run again instead of appending onto the cut line, another
spec's rows are refused unless asked to drop them, and a case `hev simulate` would refuse is
refused before anything is submitted."""
import fcntl
import io
import os
import subprocess

import pytest

from test_sweep_dask import figures
from test_whole_vehicle import HEV

hev_sweep = pytest.importorskip("hev_sweep", reason="pip install -r python/hev_sweep/requirements.txt ./python/hev_sweep")

# 2 runs of NEDC's first 2 s
SPEC = """[base]
stop = 2.0

[grid]
strategy = ["excluding", "mixed"]
"""


def dask_sweep(spec, out, **kw):
    return hev_sweep.run_sweep(spec, out, n_workers=1, hev=str(HEV), plots=False, **kw)


def test_a_dask_resume_after_a_cut_short_last_line_runs_that_run_again(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    assert dask_sweep(spec, out)["ok"] == 2
    want = figures(out / "sweep.csv")
    text = (out / "sweep.csv").read_text()
    last = text.splitlines()[2]
    # an interrupted write: half of the last row, no line end
    (out / "sweep.csv").write_text(text[: len(text) - 1 - len(last) // 2])
    log = io.StringIO()
    s = dask_sweep(spec, out, log=log)
    assert (s["submitted"], s["ok"], s["not_run"]) == (1, 1, 0), log.getvalue()
    assert "sweep.csv:3: the last line is cut short" in log.getvalue() and "runs again" in log.getvalue(), log.getvalue()
    assert figures(out / "sweep.csv") == want


def test_a_dask_sweep_takes_the_lock_hev_takes(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    out.mkdir()
    # another writer holds the folder's lock (as a running `hev simulate` or `hev sweep` does)
    fd = os.open(out / ".hev.lock", os.O_WRONLY | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        with pytest.raises(RuntimeError, match=r"another hev run is writing into .* wait for it to end, or choose another --out"):
            dask_sweep(spec, out)
    finally:
        os.close(fd)
    assert not (out / "sweep.csv").exists()
    # and while the client holds it, `hev sweep` into the folder is refused with the same words
    with hev_sweep.OutLock(out):
        p = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--no-plots"], capture_output=True, text=True)
    assert p.returncode != 0 and f"another hev run is writing into {out}" in p.stderr, p.stderr
    assert not (out / "sweep.csv").exists()


def test_a_dask_sweep_refuses_a_case_simulate_would_refuse_before_submitting(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text("[base]\nstep = 0.3\noutput_interval = 0.3\nstop = 10.0\n[grid]\nstrategy = [\"excluding\"]\n")
    with pytest.raises(RuntimeError, match=r"spec.toml:2: stop 10 s is not a whole number of step 0.3 s steps"):
        dask_sweep(spec, tmp_path / "out")
    assert not (tmp_path / "out" / "sweep.csv").exists()


def test_another_specs_rows_in_a_dask_out_are_refused_unless_asked_to_drop(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    dask_sweep(spec, out)
    before = (out / "sweep.csv").read_text()
    other = tmp_path / "other.toml"
    other.write_text(SPEC.replace('"mixed"', '"ecms"'))
    with pytest.raises(RuntimeError, match=r"1 row of a run that is not a case of .*--drop-other-rows"):
        dask_sweep(other, out)
    assert (out / "sweep.csv").read_text() == before
    log = io.StringIO()
    s = dask_sweep(other, out, drop_other_rows=True, log=log)
    assert (s["submitted"], s["ok"]) == (1, 1)
    assert "dropped 1 row" in log.getvalue(), log.getvalue()
    after = (out / "sweep.csv").read_text().splitlines()
    assert after[1] == before.splitlines()[1] and ",ecms," in after[2]


@pytest.mark.parametrize("n", [0, -1])
def test_a_local_cluster_of_no_workers_is_refused_before_anything(tmp_path, n):
    """(it waited for ever) A LocalCluster of no worker would never run a case: refused at
    once, nothing written."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    with pytest.raises(RuntimeError, match=f"n_workers = {n}: a LocalCluster needs at least 1 worker"):
        hev_sweep.run_sweep(spec, tmp_path / "out", n_workers=n, hev=str(HEV), plots=False)
    assert not (tmp_path / "out").exists()


def test_a_scheduler_with_no_worker_is_an_error_after_the_wait_for_one(tmp_path):
    """(it waited for ever) A scheduler that no worker joins within `worker_wait` seconds ends
    the sweep with an error naming it; sweep.csv is not created."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    cluster = hev_sweep.local_cluster(0)
    try:
        with pytest.raises(RuntimeError, match=f"no Dask worker joined the scheduler {cluster.scheduler_address} within 3 s"):
            hev_sweep.run_sweep(spec, tmp_path / "out", scheduler=cluster.scheduler_address, hev=str(HEV), plots=False, worker_wait=3)
    finally:
        cluster.close()
    assert not (tmp_path / "out" / "sweep.csv").exists()


@pytest.mark.parametrize("what", ["no hev", "--out a file", "--out under a file"])
def test_python_m_hev_sweep_says_what_is_wrong_without_a_traceback(tmp_path, what):
    """(each ended in a Python traceback) A hev binary that is not there, an --out that is a
    file or cannot be made: exit status 1 and one line naming it."""
    import sys

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    (tmp_path / "a-file").write_text("")
    hev, out, said = {
        "no hev": (tmp_path / "no-hev", tmp_path / "out", f"{tmp_path / 'no-hev'}: cannot run it:"),
        "--out a file": (HEV, tmp_path / "a-file", f"--out {tmp_path / 'a-file'} is not a folder"),
        "--out under a file": (HEV, tmp_path / "a-file" / "out", f"--out {tmp_path / 'a-file' / 'out'}: cannot make the folder:"),
    }[what]
    r = subprocess.run([sys.executable, "-m", "hev_sweep", str(spec), "--out", str(out), "--hev", str(hev), "--workers", "1", "--no-plots"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and f"hev_sweep: error: {said}" in r.stderr, r.stderr


def test_python_m_hev_sweep_interrupted_keeps_its_rows_and_says_so(tmp_path):
    """(a traceback) SIGINT mid-sweep: exit status 130, one line saying the rows kept and that a
    run again resumes, no traceback; every row of sweep.csv whole, and the resume submits only
    what is missing."""
    import signal
    import sys
    import time

    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nstop = 20.0\n[grid]\nstrategy = ["excluding", "mixed"]\n"controller.v_em_limit" = [5.0, 6.0, 7.0, 8.0, 9.0, 10.0]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "hev_sweep", str(spec), "--out", str(out), "--hev", str(HEV), "--workers", "1", "--no-plots"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    csv_path = out / "sweep.csv"
    deadline = time.monotonic() + 120
    while not (csv_path.is_file() and len(csv_path.read_text().splitlines()) >= 3) and time.monotonic() < deadline:
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "hev_sweep: interrupted: the rows returned are in" in err, err
    lines = csv_path.read_text().splitlines()
    kept = len(lines) - 1
    assert 2 <= kept < 12 and csv_path.read_text().endswith("\n")
    s = hev_sweep.run_sweep(spec, out, n_workers=1, hev=str(HEV), plots=False)
    assert (s["submitted"], s["ok"]) == (12 - kept, 12 - kept)


# Ctrl-C while a Dask client's blocking call has not started its coroutine yet (the loop busy):
# distributed's sync() then schedules a cancel that raises NameError in the event loop, which
# tornado logs with its traceback. Run apart: the interrupt is this script's own.
CANCEL_RACE = """
import asyncio, os, signal, sys, threading, time
import hev_sweep
from distributed.utils import LoopRunner, sync
if sys.argv[1] == "quieted":
    hev_sweep._quiet_cancel_race()
runner = LoopRunner(asynchronous=False)
runner.start()
async def never():
    await asyncio.sleep(10)
runner.loop.add_callback(lambda: time.sleep(0.5))
threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
try:
    sync(runner.loop, never)
except KeyboardInterrupt:
    print("interrupted")
time.sleep(1.0)
runner.stop()
"""


def test_ctrl_c_before_a_dask_call_starts_prints_no_library_traceback():
    """(a traceback) The race that made test_python_m_hev_sweep_interrupted_keeps_its_rows_and_says_so
    fail now and then: reproduced as it is (distributed's NameError and traceback on stderr),
    then with hev_sweep's filter on tornado's logger, which a sweep's client installs: the
    interrupt as before, no traceback. (Should distributed mend its sync(), the first half fails:
    the filter can go.)"""
    import sys

    bare = subprocess.run([sys.executable, "-c", CANCEL_RACE, "bare"], capture_output=True, text=True, timeout=60)
    assert "interrupted" in bare.stdout and "NameError" in bare.stderr and "in cancel" in bare.stderr, (bare.stdout, bare.stderr)
    quieted = subprocess.run([sys.executable, "-c", CANCEL_RACE, "quieted"], capture_output=True, text=True, timeout=60)
    assert "interrupted" in quieted.stdout and "Traceback" not in quieted.stderr and "NameError" not in quieted.stderr, (quieted.stdout, quieted.stderr)


def test_the_cancel_race_filter_passes_every_other_record():
    """(a traceback) The filter drops only distributed's NameError in its sync()'s cancel: a
    NameError elsewhere, another exception there, a record without one all pass."""
    import logging

    import distributed.utils

    def record_of(exc_type, name, filename):
        code = compile(f"def {name}():\n    raise {exc_type.__name__}('x')\n", filename, "exec")
        scope = {}
        exec(code, scope)
        try:
            scope[name]()
        except exc_type as e:
            return logging.LogRecord("tornado.application", logging.ERROR, filename, 1, "Exception in callback", None, (exc_type, e, e.__traceback__))
        raise AssertionError("not raised")

    f = hev_sweep._QuietCancelRace()
    assert not f.filter(record_of(NameError, "cancel", distributed.utils.__file__))
    assert f.filter(record_of(NameError, "cancel", "/elsewhere/utils.py"))
    assert f.filter(record_of(NameError, "other", distributed.utils.__file__))
    assert f.filter(record_of(ValueError, "cancel", distributed.utils.__file__))
    assert f.filter(logging.LogRecord("tornado.application", logging.ERROR, "x", 1, "no exception", None, None))


def test_python_m_hev_sweep_with_no_scheduler_there_says_so(tmp_path):
    """(a traceback) A scheduler address where none listens: exit status 1 and one line, after
    Dask's connect timeout (2 s here)."""
    import sys

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}
    r = subprocess.run([sys.executable, "-m", "hev_sweep", str(spec), "--out", str(tmp_path / "out"), "--hev", str(HEV), "--scheduler", "tcp://127.0.0.1:1", "--no-plots"], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and "hev_sweep: error: Timed out trying to connect to tcp://127.0.0.1:1 after 2 s" in r.stderr, r.stderr
