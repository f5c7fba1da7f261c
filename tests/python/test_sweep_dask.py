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
import subprocess

import pytest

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


def cells_without_wall_time(reply):
    return {k: v for k, v in reply["cells"].items() if k != "wall_time_s"}


def test_a_served_case_gives_the_same_figures_after_other_runs_and_a_refused_case(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    c0, c1 = plan["cases"][0], plan["cases"][7]
    wrong = {"run_id": "0000000000000000", "case": c1["case"]}
    # a run that fails: the replay strategy on a schedule file that does not exist
    (tmp_path / "cases.csv").write_text("strategy,controller.split_schedule\nreplay,/nonexistent/schedule.csv\n")
    (tmp_path / "failing.toml").write_text('[base]\nstop = 20.0\n[table]\nfile = "cases.csv"\n')
    failing = hev_sweep.plan(tmp_path / "failing.toml", tmp_path / "out2", hev=str(HEV))["cases"][0]
    lines = [json.dumps(c0), json.dumps(failing), json.dumps(c1), json.dumps(wrong), "{not json", json.dumps(c0)]
    p = subprocess.run([str(HEV), "sweep-case", "--serve", "--fmu-dir", plan["fmu_dir"]], input="\n".join(lines) + "\n", text=True, capture_output=True)
    assert p.returncode == 0, p.stderr
    replies = [json.loads(line) for line in p.stdout.splitlines()]
    assert len(replies) == 6  # one line per case, the refused ones too
    assert [r["run_id"] for r in replies] == [c0["run_id"], failing["run_id"], c1["run_id"], "0000000000000000", None, c0["run_id"]]
    assert replies[0]["cells"]["status"] == "ok" and replies[2]["cells"]["status"] == "ok"
    # a failed run is a row with its error, no figure, and the next case runs
    assert replies[1]["cells"]["status"] == "error" and "split schedule" in replies[1]["cells"]["error"]
    assert replies[1]["cells"]["fuel_l_per_10km"] == ""
    assert "differ from the client's" in replies[3]["refused"]
    assert "the case" in replies[4]["refused"]
    # the second run of c0 is on FMUs that ran four cases (other strategies among them):
    # instances keep nothing from one run to the next
    assert cells_without_wall_time(replies[5]) == cells_without_wall_time(replies[0])
    # and a fresh process gives the same
    one = subprocess.run([str(HEV), "sweep-case", "-", "--fmu-dir", plan["fmu_dir"]], input=json.dumps(c0), text=True, capture_output=True, check=True)
    assert cells_without_wall_time(json.loads(one.stdout)) == cells_without_wall_time(replies[0])


def dying_hev(tmp_path, action):
    """A stand-in for the workers' hev: the first process started does `action` (shell) when
    its first case comes in; every later one is the real hev."""
    script = tmp_path / "hev-dies-once"
    script.write_text(f"""#!/bin/sh
if mkdir "{tmp_path}/died" 2>/dev/null; then read line; {action}; fi
exec "{HEV}" "$@"
""")
    script.chmod(0o755)
    return str(script)


def test_a_worker_hev_that_dies_mid_case_fails_that_case_and_is_started_again(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    plan = hev_sweep.plan(spec, tmp_path / "out", hev=str(HEV))
    fmus = {f.name: f.read_bytes() for f in pathlib.Path(plan["fmu_dir"]).glob("*.fmu")}
    w = hev_sweep.HevWorker(fmus, dying_hev(tmp_path, "echo 'a crash' >&2; exit 3"))
    w.setup()
    try:
        with pytest.raises(RuntimeError, match=r"ended \(exit status 3\).*a crash"):
            w.run(plan["cases"][0])
        row = w.run(plan["cases"][0])
    finally:
        w.teardown()
    assert row["status"] == "ok" and row["run_id"] == plan["cases"][0]["run_id"]
    assert w._proc is None  # teardown ended it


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
