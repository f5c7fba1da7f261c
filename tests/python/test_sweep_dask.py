"""The sweep on Dask (python/hev_sweep): a LocalCluster of 2 workers gives the same sweep.csv,
figure for figure, as `hev sweep --jobs 2` (each run's wall_time_s aside), resumes the same way
(only the missing runs are submitted), and loses no row when a worker dies; a worker's
long-lived `hev sweep-case --serve` gives the same figures for a case however many runs it made
before, gives a failed run as a row with its error, refuses a case its FMUs give another key
without ending, and is started again after it died."""
import csv
import json
import os
import pathlib
import re
import subprocess

import pytest

from conftest import FMU_DIR
from hostile import hostile_fmus
from test_whole_vehicle import HEV

hev_sweep = pytest.importorskip("hev_sweep", reason="pip install -r python/hev_sweep/requirements.txt ./python/hev_sweep")

# 8 runs of NEDC's first 20 s
SPEC = """[base]
vehicle = "parallel"
stop = 20.0

[grid]
"controller.v_em_limit" = [5.0, 10.0]
"battery.n_modules" = [30, 38]
strategy = ["excluding", "mixed"]
"""


def figures(path):
    """sweep.csv's rows without wall_time_s (the one column that differs between two sweeps)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    i = rows[0].index("wall_time_s")
    return [r[:i] + r[i + 1:] for r in rows]


def test_a_local_cluster_of_two_workers_gives_hev_sweeps_figures(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    local, dask = tmp_path / "local", tmp_path / "dask"
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--jobs", "2", "--no-plots"], check=True, capture_output=True)
    s = hev_sweep.run_sweep(spec, dask, n_workers=2, hev=str(HEV), plots=False)
    assert (s["total"], s["submitted"], s["ok"], s["not_run"]) == (8, 8, 8, 0)
    want = figures(local / "sweep.csv")
    assert len(want) == 9
    assert figures(dask / "sweep.csv") == want
    # resumable: nothing to submit; a row deleted is the one submitted again
    assert hev_sweep.run_sweep(spec, dask, n_workers=2, hev=str(HEV), plots=False)["submitted"] == 0
    lines = (dask / "sweep.csv").read_text().splitlines()
    (dask / "sweep.csv").write_text("\n".join(lines[:3] + lines[4:]) + "\n")
    s = hev_sweep.run_sweep(spec, dask, n_workers=2, hev=str(HEV), plots=False)
    assert s["submitted"] == 1
    assert figures(dask / "sweep.csv") == want
    # and `hev sweep` on the Dask sweep's folder finds nothing missing
    p = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(dask), "--no-plots"], check=True, capture_output=True, text=True)
    assert "(0 run now)" in p.stdout


def test_a_worker_whose_fmus_give_another_run_key_refuses_the_case(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    assert len(plan["cases"]) == 8 and plan["pending"] == [c["run_id"] for c in plan["cases"]]
    entry = {"run_id": "0000000000000000", "case": plan["cases"][0]["case"]}
    p = subprocess.run([str(HEV), "sweep-case", "-", "--fmu-dir", plan["fmu_dir"]], input=json.dumps(entry), text=True, capture_output=True)
    assert p.returncode != 0 and "differ from the client's" in p.stderr, p.stderr


def failing_case(tmp_path, base):
    """A case whose run fails at its start: a Battery SOC window the Battery refuses (SOC_min
    above SOC_max; each value within its declared range, so the plan passes it)."""
    (tmp_path / "failing.toml").write_text(f'[base]\nstop = 20.0\n{base}[grid]\n"battery.SOC_min" = [0.95]\n')
    return hev_sweep.plan(tmp_path / "failing.toml", tmp_path / "out2", hev=str(HEV))["cases"][0]


def cells_without_wall_time(reply):
    return {k: v for k, v in reply["cells"].items() if k != "wall_time_s"}


def test_a_served_case_gives_the_same_figures_after_other_runs_and_a_refused_case(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    c0, c1 = plan["cases"][0], plan["cases"][7]
    wrong = {"run_id": "0000000000000000", "case": c1["case"]}
    failing = failing_case(tmp_path, "")
    lines = [json.dumps(c0), json.dumps(failing), json.dumps(c1), json.dumps(wrong), "{not json", json.dumps(c0)]
    p = subprocess.run([str(HEV), "sweep-case", "--serve", "--fmu-dir", plan["fmu_dir"]], input="\n".join(lines) + "\n", text=True, capture_output=True)
    assert p.returncode == 0, p.stderr
    replies = [json.loads(line) for line in p.stdout.splitlines()]
    assert len(replies) == 6  # one line per case, the refused ones too
    assert [r["run_id"] for r in replies] == [c0["run_id"], failing["run_id"], c1["run_id"], "0000000000000000", None, c0["run_id"]]
    assert replies[0]["cells"]["status"] == "ok" and replies[2]["cells"]["status"] == "ok"
    # a failed run is a row with its error, no figure, and the next case runs
    assert replies[1]["cells"]["status"] == "error" and "the SOC window [0.95, 0.9]" in replies[1]["cells"]["error"]
    assert replies[1]["cells"]["fuel_l_per_10km"] == ""
    assert "differ from the client's" in replies[3]["refused"]
    assert "the case" in replies[4]["refused"]
    # the second run of c0 is on FMUs that ran four cases (other strategies among them):
    # instances keep nothing from one run to the next
    assert cells_without_wall_time(replies[5]) == cells_without_wall_time(replies[0])
    # and a fresh process gives the same
    one = subprocess.run([str(HEV), "sweep-case", "-", "--fmu-dir", plan["fmu_dir"]], input=json.dumps(c0), text=True, capture_output=True, check=True)
    assert cells_without_wall_time(json.loads(one.stdout)) == cells_without_wall_time(replies[0])


def plan_fmus(plan):
    """The plan's FMUs as the client ships them to a worker: name -> bytes."""
    return {f.name: f.read_bytes() for f in pathlib.Path(plan["fmu_dir"]).glob("*.fmu")}


def dying_worker(tmp_path, action):
    """The plan of SPEC into tmp_path/out, and a worker whose first hev does `action`
    (`dying_hev`)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    return plan, hev_sweep.HevWorker(plan_fmus(plan), dying_hev(tmp_path, action))


def dying_hev(tmp_path, action):
    """A stand-in for the workers' hev: the first process started does `action` (shell) when
    its first case comes in; every later one is the real hev, as is its help (which `hev
    sweep --worker-hev` asks for first)."""
    script = tmp_path / "hev-dies-once"
    script.write_text(f"""#!/bin/sh
[ "$2" = --help ] && exec "{HEV}" "$@"
if mkdir "{tmp_path}/died" 2>/dev/null; then read line; {action}; fi
exec "{HEV}" "$@"
""")
    script.chmod(0o755)
    return str(script)


def test_a_worker_hev_that_dies_mid_case_is_an_error_row_and_is_started_again(tmp_path):
    """A worker's hev that ends by itself mid-case (exit status 3) makes the case an error row
    naming that and the process's last message; the next case starts a new process."""
    plan, w = dying_worker(tmp_path, "echo 'a crash' >&2; exit 3")
    w.setup()
    try:
        died = w.run(plan["cases"][0])
        row = w.run(plan["cases"][0])
    finally:
        w.teardown()
    run_id = plan["cases"][0]["run_id"]
    assert (died["status"], died["run_id"]) == ("error", run_id)
    assert died["error"] == f"the run ended its worker process, which exited with status 3 (an FMU crashed or ended the process) during run {run_id}; a new worker runs the next case; its last message: a crash"
    assert row["status"] == "ok" and row["run_id"] == run_id
    assert w._proc is None  # teardown ended it


def test_a_case_in_flight_when_its_worker_closes_stays_missing(tmp_path):
    """The plugin's own ending of its hev (the worker closing) is not the case's crash: the
    case raises (it stays missing, to be run again), no error row."""
    import threading
    import time

    plan, w = dying_worker(tmp_path, "exec sleep 600")
    w.setup()
    got = []

    def run():
        try:
            got.append(w.run({k: v for k, v in plan["cases"][0].items() if not k.startswith("time_limit")}))
        except RuntimeError as e:
            got.append(e)

    t = threading.Thread(target=run)
    t.start()
    while not (tmp_path / "died").is_dir():
        time.sleep(0.05)
    time.sleep(0.5)
    w.teardown()
    t.join(60)
    assert not t.is_alive()
    [e] = got
    assert isinstance(e, RuntimeError) and "as its worker closed" in str(e) and "stays missing" in str(e), e


def test_a_worker_that_dies_loses_no_row(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    local, dask = tmp_path / "local", tmp_path / "dask"
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--jobs", "2", "--no-plots"], check=True, capture_output=True)
    # the first worker hev started kills its worker (the Python process) at its first case:
    # Dask's nanny starts the worker again and the scheduler gives the lost case to a worker
    s = hev_sweep.run_sweep(spec, dask, n_workers=2, hev=str(HEV), worker_hev=dying_hev(tmp_path, "kill -9 $PPID; exit 1"), plots=False)
    assert (tmp_path / "died").is_dir()
    assert (s["submitted"], s["ok"], s["not_run"]) == (8, 8, 0)
    assert figures(dask / "sweep.csv") == figures(local / "sweep.csv")


# 4 runs of NEDC's first 30 s, each keeping its results.csv and summary.txt
RESULTS_SPEC = """[base]
vehicle = "parallel"
stop = 30.0
results = true

[grid]
"controller.v_em_limit" = [5.0, 10.0]
strategy = ["excluding", "mixed"]
"""


def run_files(out):
    """{run_id: {name: bytes}} of out/runs/, every file there (a stray .partial too)."""
    runs = out / "runs"
    return {d.name: {f.name: f.read_bytes() for f in d.iterdir()} for d in runs.iterdir()} if runs.is_dir() else {}


def modes(out):
    """{path relative to `out`: its permission bits} of everything in `out` (its lock aside)."""
    return {str(p.relative_to(out)): oct(p.lstat().st_mode & 0o7777) for p in sorted(out.rglob("*")) if p.name != ".hev.lock"}


def test_results_true_on_dask_keeps_each_runs_files_as_hev_sweep_does(tmp_path):
    """... with the same modes as hev sweep's, the umask respected (under umask 027: 0640 and
    0750; the client's run files were 0600)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(RESULTS_SPEC)
    local, dask = tmp_path / "local", tmp_path / "dask"
    old = os.umask(0o027)
    try:
        subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--jobs", "2", "--no-plots"], check=True, capture_output=True)
        s = hev_sweep.run_sweep(spec, dask, n_workers=2, hev=str(HEV), plots=False)
    finally:
        os.umask(old)
    want_modes = modes(local)
    assert want_modes["sweep.csv"] == "0o640" and set(want_modes.values()) == {"0o640", "0o750"}, want_modes
    assert modes(dask) == want_modes
    assert (s["total"], s["submitted"], s["ok"], s["not_run"]) == (4, 4, 4, 0)
    want = run_files(local)
    assert len(want) == 4 and all(sorted(f) == ["results.csv", "summary.txt"] for f in want.values())
    got = run_files(dask)
    # the same runs, each with exactly its two files (no temporary file left), byte for byte:
    # neither file has a wall time (that is only sweep.csv's wall_time_s)
    assert got.keys() == want.keys()
    for run_id, files in want.items():
        assert got[run_id] == files, run_id
        assert files["results.csv"].startswith(b"time,controller.v_demand,") and len(files["results.csv"].splitlines()) == 302
        assert b"simulated          0 to 30.0 s" in files["summary.txt"]
    assert figures(dask / "sweep.csv") == figures(local / "sweep.csv")
    # each row of sweep.csv has its folder
    with open(dask / "sweep.csv", newline="") as f:
        assert {r["run_id"] for r in csv.DictReader(f)} == set(got)


def test_a_served_case_with_results_gives_its_files_in_the_reply(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(RESULTS_SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    assert plan["results"] is True and all("results" not in c for c in plan["cases"])
    c0 = plan["cases"][0]
    failing = failing_case(tmp_path, "results = true\n")
    lines = [json.dumps({**c0, "results": True}), json.dumps({**failing, "results": True}), json.dumps(c0)]
    # the worker's temporary folders in a folder of the test's: each is removed after its case
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    p = subprocess.run([str(HEV), "sweep-case", "--serve", "--fmu-dir", plan["fmu_dir"]], input="\n".join(lines) + "\n", text=True, capture_output=True, env=env)
    assert p.returncode == 0, p.stderr
    ok, failed, plain = [json.loads(line) for line in p.stdout.splitlines()]
    assert list(tmp.iterdir()) == []
    assert ok["cells"]["status"] == "ok" and sorted(ok["files"]) == ["results.csv", "summary.txt"]
    rows = list(csv.reader(ok["files"]["results.csv"].splitlines()))
    assert rows[0][0] == "time" and len(rows) == 302 and float(rows[-1][0]) == pytest.approx(30.0)
    # a run that failed before its first row has no files; a case not asking has no "files"
    assert failed["cells"]["status"] == "error" and failed["files"] == {}
    assert "files" not in plain and cells_without_wall_time(plain) == cells_without_wall_time(ok)
    # the files are those `hev sweep-case CASE --results DIR` writes
    d = tmp_path / "one"
    subprocess.run([str(HEV), "sweep-case", "-", "--fmu-dir", plan["fmu_dir"], "--results", str(d)], input=json.dumps(c0), text=True, capture_output=True, check=True)
    assert {f.name: f.read_text() for f in d.iterdir()} == ok["files"]
    # the client writes them where hev sweep would, refusing a run_id that is not one folder
    hev_sweep.write_run_files(tmp_path / "client", c0["run_id"], ok["files"])
    assert {f.name: f.read_text() for f in (tmp_path / "client" / "runs" / c0["run_id"]).iterdir()} == ok["files"]
    for bad in ["../escape", "a/b", "..", "", "/abs"]:
        with pytest.raises(ValueError, match="not a plain folder name"):
            hev_sweep.write_run_files(tmp_path / "client", bad, ok["files"])
    with pytest.raises(ValueError, match="unexpected files"):
        hev_sweep.write_run_files(tmp_path / "client", c0["run_id"], {"../x": ""})
    assert not (tmp_path / "escape").exists()


def test_a_worker_hev_that_ignores_results_fails_the_case_instead_of_dropping_the_files(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(RESULTS_SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    # a stand-in for an older hev, whose cases had no "results" (serde ignored it)
    script = tmp_path / "hev-without-results"
    script.write_text(f"""#!/bin/sh
sed -u 's/, "results": true//' | exec "{HEV}" "$@"
""")
    script.chmod(0o755)
    fmus = plan_fmus(plan)
    w = hev_sweep.HevWorker(fmus, str(script))
    w.setup()
    try:
        with pytest.raises(RuntimeError, match="sent no files"):
            w.reply({**plan["cases"][0], "results": True})
    finally:
        w.teardown()


def test_a_case_past_its_time_limit_ends_its_worker_hev_and_the_next_runs(tmp_path):
    """The plan gives each case its time limit (hev sweep's default: 20 s and 0.25 ms for each
    of its steps, 25 s for 20 s at 1 ms; or --case-timeout); a worker whose hev hangs past it
    has that process ended (with what it started) and the case is an error row naming the
    limit, and the next case runs."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    assert {c["time_limit_s"] for c in hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))["cases"]} == {25.0}
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV), case_timeout=2)
    assert {c["time_limit_s"] for c in plan["cases"]} == {2.0}
    fmus = plan_fmus(plan)
    w = hev_sweep.HevWorker(fmus, dying_hev(tmp_path, "exec sleep 600"))
    w.setup()
    try:
        late = w.run(plan["cases"][0])
        row = w.run(plan["cases"][0])
    finally:
        w.teardown()
    assert (late["status"], late["run_id"]) == ("error", plan["cases"][0]["run_id"])
    assert late["error"] == "the run took longer than the limit of 2 s a case (--case-timeout), and its worker was ended"
    assert row["status"] == "ok" and row["run_id"] == plan["cases"][0]["run_id"]


def csv_rows(path):
    """sweep.csv's rows, each by column."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_case_past_its_time_limit_is_hev_sweeps_error_row_and_a_resume_runs_it_not_again(tmp_path):
    """A case whose worker hev hangs past the plan's time limit is an error row in sweep.csv
    naming that limit, the row hev sweep writes for it (its worker also hanging), and a resume
    does not submit it again."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('[5.0, 10.0]', '[5.0]').replace('[30, 38]', '[30]').replace('["excluding", "mixed"]', '["excluding"]'))
    local, dask = tmp_path / "local", tmp_path / "dask"
    (tmp_path / "l").mkdir()
    (tmp_path / "d").mkdir()
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--no-plots", "--case-timeout", "2", "--worker-hev", dying_hev(tmp_path / "l", "exec sleep 600")], check=True, capture_output=True)
    s = hev_sweep.run_sweep(spec, dask, n_workers=1, hev=str(HEV), worker_hev=dying_hev(tmp_path / "d", "exec sleep 600"), plots=False, case_timeout=2)
    assert (s["submitted"], s["failed"], s["not_run"]) == (1, 1, 0)
    [want], [got] = csv_rows(local / "sweep.csv"), csv_rows(dask / "sweep.csv")
    said = "the run took longer than the limit of 2 s a case (--case-timeout), and its worker was ended"
    assert want["error"].startswith(said + "; ") and got["error"] == said
    assert {k: v for k, v in got.items() if k != "error"} == {k: v for k, v in want.items() if k != "error"}
    assert got["status"] == "error" and got["run_id"] == hev_sweep.plan(spec, tmp_path / "o", hev=str(HEV))["cases"][0]["run_id"]
    assert hev_sweep.run_sweep(spec, dask, n_workers=1, hev=str(HEV), plots=False, case_timeout=2)["submitted"] == 0


ONE_CASE = SPEC.replace('[5.0, 10.0]', '[5.0]').replace('[30, 38]', '[30]').replace('["excluding", "mixed"]', '["excluding"]')


def without_fmu_folder(row):
    """A row with the folder of the FMU its error names left out (a Dask worker runs its own
    copy of the FMUs, in a folder named by their hash)."""
    return {k: re.sub(r"\(/[^()]*/Battery\.fmu\)", "(Battery.fmu)", v) for k, v in row.items()}


@pytest.mark.parametrize("act", [
    "if (t >= 1.0) *(volatile int *)0 = 0",
    # bytes that are not UTF-8 on the worker's stderr first
    r'if (t >= 1.0) { fputs("\xff\xfe not UTF-8\n", stderr); fflush(stderr); *(volatile int *)0 = 0; }',
], ids=["segfault", "not-utf8-then-segfault"])
def test_a_case_whose_fmu_segfaults_is_hev_sweeps_error_row_and_a_resume_runs_it_not_again(tmp_path, act):
    """An FMU that segfaults in fmi2DoStep (at t = 1 s) kills its worker's hev: the case is the
    error row `hev sweep` writes for it (the signal, and the component, call and time the
    worker's last message names, whatever bytes the FMU wrote there before), not a case left
    missing that every resume runs again."""
    spec = tmp_path / "spec.toml"
    spec.write_text(ONE_CASE)
    fmus = hostile_fmus(tmp_path, act)
    local, dask = tmp_path / "local", tmp_path / "dask"
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--no-plots", "--fmu-dir", str(fmus)], check=True, capture_output=True)
    s = hev_sweep.run_sweep(spec, dask, n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)
    assert (s["submitted"], s["failed"], s["not_run"]) == (1, 1, 0)
    [want], [got] = csv_rows(local / "sweep.csv"), csv_rows(dask / "sweep.csv")
    assert "which was killed by signal 11 (SIGSEGV)" in want["error"] and "crashed with SIGSEGV in fmi2DoStep at t = 1 s" in want["error"], want["error"]
    assert without_fmu_folder(got) == without_fmu_folder(want)
    assert hev_sweep.run_sweep(spec, dask, n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)["submitted"] == 0


def test_a_case_that_kills_every_worker_running_it_is_an_error_row_naming_that(tmp_path, monkeypatch):
    """An FMU that kills its worker's Python process (its hev's parent) at t = 1 s: Dask runs
    the case on another worker, and after `allowed-failures` + 1 deaths gives up on it
    (KilledWorker); the client writes hev's error row for it and the sweep ends, not a lost
    row or an aborted sweep. The folders of run files of the killed workers (no teardown ran)
    are removed by the next worker's setup, and one in use is not (they stayed in /tmp)."""
    import dask
    import tempfile

    spec = tmp_path / "spec.toml"
    spec.write_text(ONE_CASE)
    fmus = hostile_fmus(tmp_path, "if (t >= 1.0) kill(getppid(), SIGKILL)")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))  # (the workers' temporary folder)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        s = hev_sweep.run_sweep(spec, tmp_path / "dask", n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)
    assert (s["submitted"], s["failed"], s["not_run"]) == (1, 1, 0)
    [row] = csv_rows(tmp_path / "dask" / "sweep.csv")
    assert row["status"] == "error" and row["fuel_l_per_10km"] == ""
    assert row["error"].startswith("Dask gave up on the run: each of the 2 worker processes that ran it died during it (KilledWorker, the last tcp://"), row["error"]
    left = sorted(p.name for p in tmp.glob("hev-sweep-runs-*"))
    assert left, "the killed workers left no folder: the test tests nothing"
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    live = hev_sweep.HevWorker({}, str(HEV))
    live.setup()
    try:
        assert sorted(tmp.glob("hev-sweep-runs-*")) == [live.runs_root], left
        other = hev_sweep.HevWorker({}, str(HEV))
        other.setup()  # (a second worker's setup keeps the first's, in use)
        assert live.runs_root.is_dir()
        other.teardown()
    finally:
        live.teardown()
    assert list(tmp.glob("hev-sweep-runs-*")) == []


def test_a_run_whose_fmu_segfaults_with_results_true_keeps_its_rows_so_far_on_dask_as_hev_sweep_does(tmp_path):
    """(on Dask nothing of it reached the client) results = true and an FMU that segfaults at
    t = 15 s: the client's runs/<run_id>/ has the results.csv.partial that `hev sweep` leaves,
    byte for byte (its rows up to the crash, as far as they reached the disk), and the error
    row names it there; a case that ends well after it keeps its two files."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstop = 20.0\nresults = true\n[grid]\nstrategy = ["excluding"]\n')
    fmus = hostile_fmus(tmp_path, "if (t >= 15.0) *(volatile int *)0 = 0")
    local, dask = tmp_path / "local", tmp_path / "dask"
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--no-plots", "--fmu-dir", str(fmus)], check=True, capture_output=True)
    s = hev_sweep.run_sweep(spec, dask, n_workers=1, hev=str(HEV), fmu_dir=fmus, plots=False)
    assert (s["submitted"], s["failed"], s["not_run"]) == (1, 1, 0)
    want, got = run_files(local), run_files(dask)
    [run_id] = want
    assert list(want[run_id]) == ["results.csv.partial"] and want[run_id]["results.csv.partial"].startswith(b"time,controller.v_demand,")
    assert got == want
    [row] = csv_rows(dask / "sweep.csv")
    assert f"runs/{run_id}/results.csv.partial holds the rows written to disk so far" in row["error"] and str(tmp_path) not in row["error"].replace(str(fmus), ""), row["error"]
    # a worker's next case, that ends, has its files, and no folder of the crashed run is left
    plan = hev_sweep.plan(spec, tmp_path / "o", hev=str(HEV))
    w = hev_sweep.HevWorker(plan_fmus(plan), str(HEV))
    w.setup()
    try:
        reply = w.reply({**plan["cases"][0], "results": True})
        assert sorted(reply["files"]) == ["results.csv", "summary.txt"] and reply["cells"]["status"] == "ok"
        assert list((w.runs_root / "runs").iterdir()) == []
    finally:
        w.teardown()
    assert not w.runs_root.exists()


def test_a_run_dask_gave_up_on_with_results_true_says_its_rows_were_lost(tmp_path):
    """The row of a case whose every worker died (KilledWorker) with results = true says that
    the rows its run had written were lost with those workers (they had them)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(RESULTS_SPEC)
    entry = {**hev_sweep.plan(spec, tmp_path / "o", hev=str(HEV))["cases"][0], "results": True}
    reply = json.loads(subprocess.run([str(HEV), "sweep-case", "--workers-died", "2", "-"], input=json.dumps(entry), capture_output=True, text=True, check=True).stdout)
    assert reply["cells"]["error"].endswith(f"; the rows it had written (runs/{entry['run_id']}/results.csv.partial) were lost with those workers"), reply["cells"]["error"]
    assert reply["files"] == {}


def test_a_worker_hev_that_floods_its_stderr_holds_only_its_end(tmp_path):
    """(a 5 s run held 40 MB in the worker's file; a whole NEDC 9.4 GB) An FMU that prints 8 kB
    on stdout each step (which hev sends to its stderr): the worker holds at most 2 × 64 kB of
    it, and the error row of its crash at t = 4 s still quotes hev's last message."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nstop = 5.0\n[grid]\nstrategy = ["excluding"]\n')
    fmus = hostile_fmus(tmp_path, r'printf("%8000d\n", 1); if (t >= 4.0) *(volatile int *)0 = 0')
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV), fmu_dir=fmus)
    w = hev_sweep.HevWorker({f.name: f.read_bytes() for f in fmus.glob("*.fmu")}, str(HEV))
    w.setup()
    import threading
    import time

    most, running = [0], [True]

    def watch():
        while running[0]:
            most[0] = max(most[0], w.log_held())
            time.sleep(0.01)

    t = threading.Thread(target=watch)
    t.start()
    try:
        row = w.run(plan["cases"][0])
    finally:
        running[0] = False
        t.join()
        w.teardown()
    assert 0 < most[0] <= 2 * 65536, most[0]
    assert row["status"] == "error" and "crashed with SIGSEGV in fmi2DoStep at t = 4 s" in row["error"], row["error"]


def test_a_link_planted_as_the_workers_fmu_cache_is_refused_not_followed(tmp_path, monkeypatch):
    """(the FMUs were written through it) The workers' cache of the FMUs is in the shared
    temporary folder: a link planted there, where its name is known (a hash of the FMUs), is
    refused with a message; nothing is written where it points."""
    import tempfile

    tmp, victim = tmp_path / "tmp", tmp_path / "victim"
    tmp.mkdir()
    victim.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    for name in ["hev_sweep_fmus", f"hev_sweep_fmus-{os.getuid()}"]:
        (tmp / name).symlink_to(victim)
    w = hev_sweep.HevWorker({"Battery.fmu": (FMU_DIR / "Battery.fmu").read_bytes()}, str(HEV))
    with pytest.raises(RuntimeError, match="is not this user's own folder"):
        w.setup()
    assert list(victim.iterdir()) == []


def _cache_folders(tmp):
    """The folders of the workers' FMU cache in `tmp`."""
    return sorted(p.name for p in (tmp / f"hev_sweep_fmus-{os.getuid()}").iterdir() if p.is_dir())


def _fmus(tag: bytes):
    """A set of FMUs of its own (its own hash): our Battery.fmu's bytes with `tag` after them."""
    return {"Battery.fmu": (FMU_DIR / "Battery.fmu").read_bytes() + tag}


def test_the_workers_fmu_cache_keeps_only_the_copies_a_worker_holds(tmp_path, monkeypatch):
    """(each build swept left 4.5 MB in the temporary folder, never removed: 93 folders, 420 MB
    after a day of this suite) A worker's setup removes the cache folders no worker holds: those
    of plugins torn down, and one made by a version that kept no lock; the folder of a worker
    still set up is kept, with its files, whatever other FMUs are set up beside it."""
    import tempfile

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    root = tmp / f"hev_sweep_fmus-{os.getuid()}"
    a = hev_sweep.HevWorker(_fmus(b"a"), str(HEV))
    a.setup()
    old = root / "0123456789abcdef"  # (a folder of a version before the locks)
    old.mkdir()
    (old / "Battery.fmu").write_bytes(b"old")
    b = hev_sweep.HevWorker(_fmus(b"b"), str(HEV))
    b.setup()
    try:
        # a's folder is held: kept beside b's; the old one is gone
        assert _cache_folders(tmp) == sorted([a.fmu_dir.name, b.fmu_dir.name])
        assert (a.fmu_dir / "Battery.fmu").read_bytes() == _fmus(b"a")["Battery.fmu"]
        a2 = hev_sweep.HevWorker(_fmus(b"a"), str(HEV))  # (a second worker of the same FMUs)
        a2.setup()
        assert a2.fmu_dir == a.fmu_dir
        a.teardown()
        c = hev_sweep.HevWorker(_fmus(b"c"), str(HEV))
        c.setup()
        # a2 still holds a's folder
        assert _cache_folders(tmp) == sorted([a.fmu_dir.name, b.fmu_dir.name, c.fmu_dir.name])
        a2.teardown()
        c.teardown()
        c.setup()  # (set up again: a's folder, held by no one now, goes)
        assert _cache_folders(tmp) == sorted([b.fmu_dir.name, c.fmu_dir.name])
        assert (c.fmu_dir / "Battery.fmu").read_bytes() == _fmus(b"c")["Battery.fmu"]
        c.teardown()
    finally:
        b.teardown()
    d = hev_sweep.HevWorker(_fmus(b"c"), str(HEV))
    d.setup()
    d.teardown()
    assert _cache_folders(tmp) == [d.fmu_dir.name]
    # only the folders have lock files
    assert sorted(p.name for p in root.iterdir() if p.is_file()) == [d.fmu_dir.name + ".lock"]


def test_the_fmu_cache_folder_of_a_killed_worker_is_removed_by_the_next_setup(tmp_path):
    """A worker killed (SIGKILL: no teardown) leaves its copy of the FMUs; its lock goes with its
    process, and the next worker's setup, of other FMUs, removes the folder."""
    import signal
    import sys

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    code = """
import os, signal, sys
import hev_sweep
from pathlib import Path
w = hev_sweep.HevWorker({"Battery.fmu": Path(sys.argv[1]).read_bytes() + sys.argv[2].encode()}, sys.argv[3])
w.setup()
print(w.fmu_dir.name, flush=True)
if sys.argv[2] == "killed":
    os.kill(os.getpid(), signal.SIGKILL)
w.teardown()
"""
    p = subprocess.run([sys.executable, "-c", code, str(FMU_DIR / "Battery.fmu"), "killed", str(HEV)], env=env, capture_output=True, text=True)
    assert p.returncode == -signal.SIGKILL, p.stderr
    killed = p.stdout.strip()
    assert _cache_folders(tmp) == [killed]
    p = subprocess.run([sys.executable, "-c", code, str(FMU_DIR / "Battery.fmu"), "next", str(HEV)], env=env, capture_output=True, text=True, check=True)
    assert _cache_folders(tmp) == [p.stdout.strip()] and p.stdout.strip() != killed


def test_a_lock_of_the_fmu_cache_removed_while_waited_for_is_taken_again(tmp_path):
    """A worker that waits for a cache folder's lock while a cleaner holds it, and the cleaner
    removes the lock file: the worker's lock is on the file at that path once it holds it (a
    lock on the removed file would protect nothing), not on the one it opened first."""
    import fcntl
    import threading

    lock = tmp_path / "0123456789abcdef.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)
    first = os.fstat(fd).st_ino
    got = []
    t = threading.Thread(target=lambda: got.append(hev_sweep._hold_shared(lock)))
    t.start()
    t.join(0.3)
    assert t.is_alive() and not got, "took the lock a cleaner holds"
    os.unlink(lock)
    # (the cleaner done: its lock released, the removed file kept open so that the new one
    # cannot have its inode number)
    fcntl.flock(fd, fcntl.LOCK_UN)
    t.join(10)
    [held] = got
    try:
        assert os.fstat(held).st_ino == os.lstat(lock).st_ino != first
    finally:
        os.close(held)
        os.close(fd)


@pytest.mark.parametrize("wrapper", [None, "forks"])
def test_a_worker_hev_does_not_outlive_its_killed_worker(tmp_path, wrapper):
    """A Dask worker process killed (SIGKILL: its plugin cannot end anything) while its hev runs
    a case whose FMU hangs in fmi2DoStep: that hev is killed with it, not left hanging; also
    where the worker's hev is a wrapper script that forks hev and waits for it (hev's parent,
    the script, lives on: hev watches a pipe the worker holds, not only its parent)."""
    import signal
    import sys
    import time

    spec = tmp_path / "spec.toml"
    spec.write_text(ONE_CASE)
    fmus = hostile_fmus(tmp_path, "if (t >= 1.0) for (;;) sleep(1)")
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV), fmu_dir=fmus)
    (tmp_path / "case.json").write_text(json.dumps(plan["cases"][0]))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    worker_hev = str(HEV)
    if wrapper:
        script = tmp_path / "hev-wrapper"
        script.write_text(f'#!/bin/sh\n"{HEV}" "$@"\nstatus=$?\nexit $status\n')
        script.chmod(0o755)
        worker_hev = str(script)
    worker = subprocess.Popen([sys.executable, "-c", f"""
import json, pathlib, hev_sweep
fmus = pathlib.Path({str(fmus)!r})
w = hev_sweep.HevWorker({{f.name: f.read_bytes() for f in fmus.glob("*.fmu")}}, {worker_hev!r})
w.setup()
w.run(json.loads(pathlib.Path({str(tmp_path / "case.json")!r}).read_text()))
"""], env={**os.environ, "TMPDIR": str(tmp)})

    def served():
        pids = []
        for d in pathlib.Path("/proc").iterdir():
            try:
                args = (d / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"--serve" in args and any(a.startswith(str(tmp).encode()) for a in args):
                pids.append(int(d.name))
        return pids

    deadline = time.monotonic() + 60
    while len(served()) < (2 if wrapper else 1) and time.monotonic() < deadline:
        time.sleep(0.05)
    pids = served()
    assert len(pids) == (2 if wrapper else 1), pids
    time.sleep(2)  # in its hung call by then
    worker.send_signal(signal.SIGKILL)
    worker.wait()
    deadline = time.monotonic() + 10
    while set(pids) & set(served()) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = set(pids) & set(served())
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"{left} outlived their worker"


def test_a_worker_hev_older_than_the_plugin_leaves_the_case_missing_not_an_error_row(tmp_path):
    """A worker's hev that refuses the plugin's options (one older than this package, without
    --parent-fd) runs nothing: the case raises and stays missing, to be run by a resume with the
    right binary, rather than a permanent error row naming its exit status."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    script = tmp_path / "hev-old"
    script.write_text(f"""#!/bin/sh
for a in "$@"; do [ "$a" = --parent-fd ] && {{ echo "error: unexpected argument '--parent-fd' found" >&2; exit 2; }}; done
exec "{HEV}" "$@"
""")
    script.chmod(0o755)
    w = hev_sweep.HevWorker(plan_fmus(plan), str(script))
    w.setup()
    try:
        with pytest.raises(RuntimeError, match="older than this package.*the case stays missing"):
            w.reply(plan["cases"][0])
    finally:
        w.teardown()


@pytest.mark.parametrize("planted", ["runs", "runs/0123456789abcdef"])
def test_a_link_planted_as_the_clients_runs_folder_is_refused_not_written_through(tmp_path, planted):
    """(the client wrote a run's files through it) A symbolic link planted in --out as runs/ or
    runs/<run_id>/ is refused, as `hev sweep` refuses it; nothing is written where it points."""
    out, victim = tmp_path / "out", tmp_path / "victim"
    victim.mkdir()
    (out / planted).parent.mkdir(parents=True)
    (out / planted).symlink_to(victim)
    with pytest.raises(RuntimeError, match="is a symbolic link: refused"):
        hev_sweep.write_run_files(out, "0123456789abcdef", {"results.csv": "time\n"})
    assert list(victim.iterdir()) == []


def test_a_link_planted_as_runs_refuses_a_dask_sweep_with_results_before_submitting(tmp_path):
    """With results = true a link planted as --out's runs/ is refused before any case is
    submitted (not found at each run's files, each then a case not run)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(RESULTS_SPEC)
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.mkdir()
    (out / "runs").symlink_to(victim)
    with pytest.raises(RuntimeError, match="runs folder .* is a symbolic link: refused"):
        hev_sweep.run_sweep(spec, out, n_workers=1, hev=str(HEV), plots=False)
    assert list(victim.iterdir()) == [] and not (out / "sweep.csv").exists()


def grid_spec(path, n):
    """A spec of `n` short cases (a multiple of 10): v_em_limit × 10 initial SOCs, 2 s each."""
    v = ", ".join(repr(3.0 + 16.0 * i / n) for i in range(n // 10))
    soc = ", ".join(repr(0.5 + 0.02 * i) for i in range(10))
    path.write_text(f'[base]\nstop = 2.0\n[grid]\n"controller.v_em_limit" = [{v}]\n"battery.SOC_init" = [{soc}]\n')
    return path


def client_peak_kb(spec, out):
    """The peak resident memory [kB] (VmHWM) of `python -m hev_sweep SPEC --out OUT` (one
    worker), read once its first row is in sweep.csv (the plan read, the first cases
    submitted; at most 10 minutes), after which the client is interrupted (SIGINT)."""
    import signal
    import sys
    import time

    env = {**os.environ, "PYTHONPATH": str(pathlib.Path(hev_sweep.__file__).resolve().parents[1])}
    log = open(out.parent / f"{out.name}.log", "w")  # (the client's messages, for a failure)
    p = subprocess.Popen([sys.executable, "-m", "hev_sweep", str(spec), "--out", str(out), "--hev", str(HEV), "--workers", "1", "--no-plots"],
                         stdout=subprocess.DEVNULL, stderr=log, env=env)
    log.close()
    try:
        end = time.monotonic() + 600
        rows = out / "sweep.csv"
        while p.poll() is None and time.monotonic() < end and not (rows.is_file() and rows.read_bytes().count(b"\n") >= 2):
            time.sleep(0.2)
        if p.poll() is not None:
            pytest.fail(f"the client ended (status {p.returncode}) before its first row: {(out.parent / f'{out.name}.log').read_text()[-2000:]}")
        with open(f"/proc/{p.pid}/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_the_client_reads_the_plan_as_a_stream_and_holds_a_bounded_number_of_cases(tmp_path):
    """(the client held the whole plan's JSON, some 760 bytes a case and kilobytes more as
    Python objects, and a future for every case: 1e6 cases took gigabytes) The client's memory,
    once its first row is in, of a sweep of 30 000 cases above that of one of 2 000 (both more
    than IN_FLIGHT, the cases submitted at a time): under 100 bytes a case."""
    assert hev_sweep.IN_FLIGHT < 2_000
    small = client_peak_kb(grid_spec(tmp_path / "g2e3.toml", 2_000), tmp_path / "o2e3")
    big = client_peak_kb(grid_spec(tmp_path / "g3e4.toml", 30_000), tmp_path / "o3e4")
    per_case = (big - small) * 1024 / (30_000 - 2_000)
    assert per_case < 100, f"{per_case:.0f} bytes a case ({small} kB for 2 000 cases, {big} kB for 30 000)"


def test_a_workers_folder_whose_removal_was_cut_short_is_removed_by_the_next_cleaner(tmp_path, monkeypatch):
    """The folder of a worker's run files is removed with its lock file last: a removal cut short
    (here: interrupted at its second entry) leaves the lock file, by which the next worker's
    setup finds the folder abandoned and removes it (a folder without one is taken for one
    being made, and was left for ever)."""
    import shutil
    import tempfile

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    d, fd = hev_sweep._private_tempdir(hev_sweep.RUNS_KIND)
    for sub in ["a", "b", "c"]:
        (d / "runs" / sub).mkdir(parents=True)
        (d / "runs" / sub / "results.csv").write_text("t\n")
    (d / "x").mkdir()
    calls = []

    def cut(path, *args, **kw):
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt  # (the process ended here)
        return real(path, *args, **kw)

    real = shutil.rmtree
    monkeypatch.setattr(shutil, "rmtree", cut)
    with pytest.raises(KeyboardInterrupt):
        hev_sweep._remove_locked(d)
    monkeypatch.setattr(shutil, "rmtree", real)
    os.close(fd)  # (the process's end: its lock released)
    assert (d / hev_sweep.LOCK_FILE).is_file() and len(calls) == 2
    live = hev_sweep.HevWorker({}, str(HEV))
    live.setup()
    try:
        assert not d.exists()
        assert sorted(tmp.glob(f"{hev_sweep.RUNS_KIND}-*")) == [live.runs_root]
    finally:
        live.teardown()
    assert list(tmp.glob(f"{hev_sweep.RUNS_KIND}-*")) == []
