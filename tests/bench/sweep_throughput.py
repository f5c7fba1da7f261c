"""Sweep throughput and memory (a benchmark, not a test).

Runs one sweep of N runs (default 200: a Latin-hypercube sample of the excluding strategy's
speed limit and the start SOC, each run the first 120 s of NEDC at 1 ms) three ways, each into a
fresh folder: `hev sweep --jobs 1`, `hev sweep --jobs 2`, and python/hev_sweep on a LocalCluster
of 2 workers. Prints runs per minute, the scaling from 1 to 2 jobs, the LocalCluster's overhead
against `--jobs 2`, and the memory: the peak resident set of `hev sweep` with 1 and 2 jobs
(the difference is what one more concurrent run costs) and of one `hev sweep-case` (a worker's
run).

    .venv/bin/python tests/bench/sweep_throughput.py [--runs 200] [--stop 120] [--skip-dask]
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
HEV = pathlib.Path(os.environ.get("HEV_BIN", ROOT / "target" / "release" / "hev"))

SPEC = """[base]
vehicle = "parallel"
strategy = "excluding"
cycle = "NEDC"
stop = {stop}
step = 0.001

[sample]
method = "lhs"
n = {runs}
seed = 12
ranges = {{ "controller.v_em_limit" = [2.8, 19.4], "battery.SOC_init" = [0.5, 0.7] }}
"""


def peak_rss_mb(cmd):
    """Wall time and peak RSS [MB] of a child process (its own, via wait4)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"{cmd}: {p.stderr.read()}")
    return time.perf_counter() - t0, usage.ru_maxrss / 1024


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--runs", type=int, default=200)
    a.add_argument("--stop", type=float, default=120.0)
    a.add_argument("--skip-dask", action="store_true")
    args = a.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="hev-sweep-bench-"))
    spec = tmp / "spec.toml"
    spec.write_text(SPEC.format(runs=args.runs, stop=args.stop))
    print(f"{args.runs} runs of NEDC's first {args.stop:g} s at 1 ms; {os.cpu_count()} cores; in {tmp}")
    rate = {}
    rss = {}
    for jobs in (1, 2):
        wall, mb = peak_rss_mb([str(HEV), "sweep", str(spec), "--out", str(tmp / f"jobs{jobs}"), "--jobs", str(jobs), "--no-plots"])
        rate[jobs] = args.runs / wall * 60
        rss[jobs] = mb
        print(f"hev sweep --jobs {jobs}: {wall:.1f} s, {rate[jobs]:.1f} runs/min, peak RSS {mb:.1f} MB")
    print(f"scaling 1 -> 2 jobs: {rate[2] / rate[1]:.2f}x")
    print(f"memory per concurrent run: {rss[2] - rss[1]:.1f} MB (peak RSS with 2 jobs less with 1)")
    plan = json.loads(subprocess.run([str(HEV), "sweep", str(spec), "--out", str(tmp / "case"), "--plan"], check=True, capture_output=True, text=True).stdout)
    case = tmp / "case.json"
    case.write_text(json.dumps(plan["cases"][0]))
    _, mb = peak_rss_mb([str(HEV), "sweep-case", str(case)])
    print(f"one hev sweep-case (a Dask worker's run): peak RSS {mb:.0f} MB")
    if not args.skip_dask:
        sys.path.insert(0, str(ROOT / "python" / "hev_sweep"))
        import hev_sweep
        from dask.distributed import LocalCluster

        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        start = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            s = hev_sweep.run_sweep(spec, tmp / "dask", scheduler=cluster.scheduler_address, hev=str(HEV), plots=False, log=open(os.devnull, "w"))
            wall = time.perf_counter() - t0
        finally:
            cluster.close()
        assert s["ok"] + s["failed"] == args.runs, s
        r = args.runs / wall * 60
        print(f"LocalCluster, 2 workers: started in {start:.1f} s; the sweep {wall:.1f} s, {r:.1f} runs/min, overhead against --jobs 2: {100 * (rate[2] / r - 1):+.1f} %")
        print(f"  with the cluster's start: {100 * (rate[2] / (args.runs / (wall + start) * 60) - 1):+.1f} %")

if __name__ == "__main__":
    main()
