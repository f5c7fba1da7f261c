"""Sweep throughput, CPU time and memory (a benchmark, not a test).

Runs one sweep of N runs (default 200: a Latin-hypercube sample of the excluding strategy's
speed limit and the start SOC, each run the first 120 s of NEDC at 1 ms), each time into a fresh
folder: `hev sweep --jobs 1` once, then `--rounds` rounds (default 2) of `hev sweep --jobs 2`
and python/hev_sweep on a fresh LocalCluster of 2 workers, alternated (A B A B), so that a load
that changes during the benchmark weighs on both. Prints for each: wall time, runs per minute
and CPU time per run (user + sys of every process it ran: for Dask the hev processes, the
worker processes and this process's scheduler and client, each counted apart), with the load
average; then the scaling from 1 to 2 jobs, the LocalCluster's overhead against `--jobs 2`
(wall time, best of the rounds, and CPU time), and the memory: the peak resident set of
`hev sweep` with 1 and 2 jobs (the difference is what one more concurrent run costs), of one
`hev sweep-case`, and of each Dask worker's processes (Python and its hev).

    .venv/bin/python tests/bench/sweep_throughput.py [--runs 200] [--stop 120] [--rounds 2] [--skip-dask]
"""
import argparse
import json
import os
import pathlib
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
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


def load():
    return "load %.1f" % os.getloadavg()[0]


def child(cmd):
    """Wall time, CPU time (user + sys) and peak RSS [MB] of a child process (via wait4)."""
    t0 = time.perf_counter()
    # stdout to a file, not /dev/null: `hev sweep-case` refuses a stdout where its reply is lost
    with tempfile.TemporaryFile() as out:
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(p.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{cmd}: {p.stderr.read()}")
    return time.perf_counter() - t0, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def cpu(t):
    return t.user + t.system


class PeakRss(threading.Thread):
    """Samples (each second) the resident set of the Dask workers' processes and of their
    children (the workers' hev): the peak of each kind."""

    def __init__(self, workers):
        super().__init__(daemon=True)
        self.workers, self.peak, self.stop = workers, {}, threading.Event()

    def run(self):
        import psutil

        while not self.stop.wait(1.0):
            for w in self.workers:
                try:
                    procs = [("a worker's Python", w)] + [("its hev", c) for c in w.children()]
                    for kind, p in procs:
                        self.peak[kind] = max(self.peak.get(kind, 0.0), p.memory_info().rss / 2**20)
                except psutil.Error:
                    continue


def dask_sweep(spec, out):
    """One sweep on a fresh LocalCluster of 2 workers: wall time of the sweep (the cluster's
    start apart) and its CPU time by process kind."""
    import hev_sweep
    import psutil

    t0 = time.perf_counter()
    cluster = hev_sweep.local_cluster(2)  # as python -m hev_sweep starts it
    start = time.perf_counter() - t0
    workers = [p for p in psutil.Process().children() if p.name() != "hev"]
    peak = PeakRss(workers)
    peak.start()
    try:
        before = {p.pid: p.cpu_times() for p in workers}
        self0, children0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        s = hev_sweep.run_sweep(spec, out, scheduler=cluster.scheduler_address, hev=str(HEV), plots=False, log=open(os.devnull, "w"))
        wall = time.perf_counter() - t0
        self1, children1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        after = {p.pid: p.cpu_times() for p in workers}
    finally:
            cluster.close()
    # the workers' hev processes ended when the sweep removed its plugin: their CPU time is
    # in the workers' children; `hev sweep --plan` and `--no-run` are this process's children
    hev_cpu = sum(after[k].children_user + after[k].children_system - before[k].children_user - before[k].children_system for k in after)
    hev_cpu += (children1.ru_utime + children1.ru_stime) - (children0.ru_utime + children0.ru_stime)
    worker_cpu = sum(cpu(after[k]) - cpu(before[k]) for k in after)
    self_cpu = (self1.ru_utime + self1.ru_stime) - (self0.ru_utime + self0.ru_stime)
    return s, start, wall, hev_cpu, worker_cpu, self_cpu, peak.peak


def main():
    a = argparse.ArgumentParser()
    a.add_argument("--runs", type=int, default=200)
    a.add_argument("--stop", type=float, default=120.0)
    a.add_argument("--rounds", type=int, default=2, help="rounds of --jobs 2 then Dask, alternated")
    a.add_argument("--skip-dask", action="store_true")
    args = a.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="hev-sweep-bench-"))
    spec = tmp / "spec.toml"
    spec.write_text(SPEC.format(runs=args.runs, stop=args.stop))
    n = args.runs
    print(f"{n} runs of NEDC's first {args.stop:g} s at 1 ms; {os.cpu_count()} cores; {load()}; in {tmp}")
    sys.path.insert(0, str(ROOT / "python" / "hev_sweep"))
    sys.stdout.flush()

    def hev_sweep_jobs(jobs, tag):
        wall, c, mb = child([str(HEV), "sweep", str(spec), "--out", str(tmp / tag), "--jobs", str(jobs), "--no-plots"])
        print(f"hev sweep --jobs {jobs}: {wall:.1f} s, {n / wall * 60:.0f} runs/min, CPU {1000 * c / n:.0f} ms/run, peak RSS {mb:.1f} MB ({load()})", flush=True)
        return wall, c, mb

    wall1, cpu1, rss1 = hev_sweep_jobs(1, "jobs1")
    # before Dask is imported: a child's peak RSS counts this process's pages before its exec
    plan = json.loads(subprocess.run([str(HEV), "sweep", str(spec), "--out", str(tmp / "case"), "--plan"], check=True, capture_output=True, text=True).stdout)
    case = tmp / "case.json"
    case.write_text(json.dumps(plan["cases"][0]))
    _, _, rss_case = child([str(HEV), "sweep-case", str(case)])
    walls2, cpus2, walls_d, cpus_d, rss2, worker_rss = [], [], [], [], None, {}
    for r in range(args.rounds):
        w, c, mb = hev_sweep_jobs(2, f"jobs2-{r}")
        rss2 = mb if rss2 is None else rss2
        walls2.append(w)
        cpus2.append(c)
        if args.skip_dask:
            continue
        s, start, w, hev_cpu, worker_cpu, self_cpu, worker_rss = dask_sweep(spec, tmp / f"dask-{r}")
        assert s["ok"] + s["failed"] == n, s
        total = hev_cpu + worker_cpu + self_cpu
        walls_d.append(w)
        cpus_d.append((hev_cpu, total))
        print(
            f"LocalCluster, 2 workers: {w:.1f} s ({start:.1f} s to start it apart), {n / w * 60:.0f} runs/min, CPU {1000 * total / n:.0f} ms/run "
            f"(hev {1000 * hev_cpu / n:.0f}, the workers' Python {1000 * worker_cpu / n:.0f}, scheduler and client {1000 * self_cpu / n:.0f}) ({load()})",
            flush=True,
        )
    print(f"scaling 1 -> 2 jobs: x{wall1 / min(walls2):.2f} (best of {len(walls2)}); CPU per run with 2 jobs against 1: {100 * (min(cpus2) / cpu1 - 1):+.1f} %")
    if walls_d:
        wall_r = [d / j - 1 for j, d in zip(walls2, walls_d)]
        cpu_r = [d[1] / j - 1 for j, d in zip(cpus2, cpus_d)]
        hev_r = [d[0] / j - 1 for j, d in zip(cpus2, cpus_d)]

        def rounds(r):
            return f"median {100 * statistics.median(r):+.1f} % (rounds: " + ", ".join(f"{100 * x:+.1f} %" for x in r) + ")"

        print(f"LocalCluster against --jobs 2 in the same round, wall time: {rounds(wall_r)}; best of each {100 * (min(walls_d) / min(walls2) - 1):+.1f} %")
        print(f"LocalCluster against --jobs 2 in the same round, CPU time: {rounds(cpu_r)}; in hev alone: {rounds(hev_r)}")
    print(f"memory per concurrent run: {rss2 - rss1:.1f} MB (peak RSS of hev sweep with 2 jobs less with 1)")
    print(f"one hev sweep-case: peak RSS {rss_case:.0f} MB")
    if worker_rss:
        print("a Dask worker: " + ", ".join(f"{k} {v:.0f} MB" for k, v in sorted(worker_rss.items())) + " (peak RSS, sampled each second)")


if __name__ == "__main__":
    main()
