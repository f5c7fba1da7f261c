"""The sweep on Dask (python/hev_sweep): a LocalCluster of 2 workers gives the same
sweep.csv, figure for figure, as `hev sweep --jobs 2` (each run's wall_time_s aside), and
resumes the same way (only the missing runs are submitted)."""
import csv
import json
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
