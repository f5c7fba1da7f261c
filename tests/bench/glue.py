"""Benchmark (not a test) of the FMI glue's cost and of the vehicles against the monolithic reference. Prints, each measured side by
side in this one run:

1. the glue's cost per FMU per step (fmi2SetReal + fmi2DoStep + fmi2GetReal) on a one-state
   integrator FMU built only for this benchmark (tests/bench/integrator, not packaged by
   build-fmu): the model's Rust step called directly, the glue's entry points in-process (FMI
   2.0 and FMI 3.0), the master's importer (cosim::Slave on the .fmu), and fmpy's loop
   (FMU2Slave) on the same .fmu; with --callgrind, also the instructions per step of the FMI
   2.0 and the FMI 3.0 glue;
2. the parallel car on NEDC at 1 ms: `hev simulate` (Gauss-Seidel and Jacobi) against the
   monolithic `hev reference --dt 0.001`, in --pairs rounds of the three runs in turn (the order
   rotated through all six, every run on one CPU, --cpu), FMI 2.0 or 3.0 (--fmi): the medians,
   and the median of the rounds' ratios with its 95 % interval, whose place against the target
   gives the verdict (this VM host's speed wanders by tens of percent for seconds to minutes at
   a time, independently on each core: the spread of the runs alone would void any verdict);
3. with --callgrind SECONDS: valgrind callgrind instruction counts (stable where wall time is
   noisy) of `hev simulate` (both orderings) and `hev reference` over the first SECONDS of NEDC;
4. with --mpc: the parallel car on NEDC with the online MPC against ECMS (`hev simulate
   --strategy mpc|ecms`, --pairs runs in turn): the run's wall time and the policy's time per
   call (the median of the Controller's split_solve_time over the recorded rows);
5. with --lp: the thesis LP over the whole NEDC (Table 4.1, 1180 samples): the banded
   interior-point solver and Clarabel (the lp_check example, best of 5 each), and scipy's HiGHS
   on the same LP (the example writes it as JSON; median of 5 linprog solves, the objective
   compared; needs scipy in the venv: `.venv/bin/python -m pip install scipy`, not a test
   requirement);
6. with --chapter4: `hev reproduce chapter4` on its four cycles and both machine sets (--jobs:
   the available parallelism by default): wall time, CPU time (user + sys; on a shared machine
   CPU time / cores is the idle machine's wall time, if the pieces keep every core busy) and
   peak RSS.

usage: .venv/bin/python tests/bench/glue.py [--pairs 3] [--steps 2000000] [--fmpy-steps 200000]
           [--callgrind 200] [--mpc] [--lp] [--chapter4] [--jobs N] [--skip-vehicle] [--hev target/release/hev] [--fmi 2|3] [--fmu-dir target/fmu] [--cpu 0]
           [--integrator-dir DIR (a cargo release folder with libbench_integrator.so and examples/glue_overhead built
           at another commit, e.g. CARGO_TARGET_DIR=/tmp/base cargo build --release -p bench-integrator --lib --example glue_overhead)]
"""
import argparse
import atexit
import math
import pathlib
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
BENCH = ROOT / "tests" / "bench" / "integrator"


def build_integrator(tmp, prebuilt):
    """The Integrator .fmu (zipped here) and the glue_overhead benchmark binary."""
    if prebuilt is None:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "bench-integrator", "--lib", "--example", "glue_overhead"],
                       cwd=ROOT, check=True)
        prebuilt = ROOT / "target" / "release"
        exe = prebuilt / "examples" / "glue_overhead"
    else:
        prebuilt = pathlib.Path(prebuilt)
        exe = prebuilt / "examples" / "glue_overhead"
    fmu = tmp / "Integrator.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(BENCH / "modelDescription.xml", "modelDescription.xml")
        z.write(prebuilt / "libbench_integrator.so", "binaries/linux64/Integrator.so")
    return fmu, exe


def fmpy_loop(fmu, steps, h=1e-3):
    """fmpy's FMU2Slave on the same FMU and the same feedback loop; ns per step."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    u, x_ = [vrs["u"]], [vrs["x"]]
    x, t = 0.0, 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        s.setReal(u, [1.0 - x * 1e-3])
        s.doStep(t, h)
        t += h
        x = s.getReal(x_)[0]
    dt = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return dt * 1e9 / steps


def timed(cmd, cpu=None):
    """Wall time of one run; on one CPU if `cpu` is given (the runs compared then share a core:
    on this VM host the cores' speeds wander apart independently, for seconds to minutes)."""
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True, preexec_fn=pin)
    return time.perf_counter() - t0


def median_ci(xs, level=0.95):
    """The median of xs and a distribution-free confidence interval for it (the sign test's: the
    order statistics k and n + 1 - k with P(Binomial(n, 1/2) < k) <= (1 - level) / 2); None for
    the interval where n is too small to give one at that level (n < 6 at 95 %)."""
    xs, n = sorted(xs), len(xs)
    tail, k, below = (1 - level) / 2, 0, 0.0
    while below + math.comb(n, k) / 2 ** n <= tail:
        below += math.comb(n, k) / 2 ** n
        k += 1
    return statistics.median(xs), ((xs[k - 1], xs[n - k]) if k >= 1 else None)


def callgrind(cmd, tmp, tag):
    out = tmp / f"callgrind.{tag}"
    # one process: hev's supervising parent would be measured instead of the run (HEV_NO_SUPERVISOR)
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd],
                       check=True, capture_output=True, text=True, env=dict(os.environ, HEV_NO_SUPERVISOR="1"))
    m = re.search(r"Collected\s*:\s*([0-9]+)", r.stderr)
    return int(m.group(1)) if m else float("nan")


# How far apart repeated runs may lie (their range over their median) for a verdict on them.
SPREAD = 0.10


class Verdict:
    """A wall-time target's verdict, given only where the figure is not noise: the machine was
    not loaded (its 1-minute load average, at the start of the measurement and at the verdict,
    at most its cores: this benchmark is one of the jobs) and the repeated runs agree (their
    range within SPREAD of their median). Else it says why there is none. (callgrind counts,
    stable on a loaded machine, are judged as they are.)"""

    def __init__(self):
        self.start = os.getloadavg()[0]

    def __call__(self, ok, missed, runs=()):
        why = self.loaded()
        if len(runs) > 1:
            spread = (max(runs) - min(runs)) / statistics.median(runs)
            if spread > SPREAD:
                why.append(f"the runs spread over {100 * spread:.0f} % of their median (more than {100 * SPREAD:.0f} %)")
        if why:
            return "no verdict: " + "; ".join(why) + ": noise"
        return "met" if ok else missed

    def loaded(self):
        end, cores = os.getloadavg()[0], os.cpu_count() or 1
        if max(self.start, end) > cores:
            return [f"the machine is loaded: load average {self.start:.1f} -> {end:.1f} on {cores} cores"]
        return []

    def paired(self, ratios, target):
        """The verdict on a ratio from pairs of runs taken side by side: by the 95 % interval of
        the pairs' median ratio, which the runs' spread widens but does not void (each pair's two
        runs meet the same state of a machine whose speed wanders over tens of percent): met
        where the interval lies at or below the target, missed where above, else no verdict."""
        med, ci = median_ci(ratios)
        why = self.loaded()
        if ci is None:
            why.append(f"{len(ratios)} round(s) give no 95 % interval (at least 6)")
        elif ci[0] <= target < ci[1]:
            why.append(f"the target lies inside the rounds' 95 % interval {ci[0]:.3f}-{ci[1]:.3f}")
        if why:
            return "no verdict: " + "; ".join(why)
        return (f"met (95 % interval {ci[0]:.3f}-{ci[1]:.3f})" if ci[1] <= target
                else f"missed by {med - target:.3f} (95 % interval {ci[0]:.3f}-{ci[1]:.3f})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2_000_000)
    ap.add_argument("--fmpy-steps", type=int, default=200_000)
    ap.add_argument("--callgrind", type=float, default=0.0, help="seconds of NEDC under callgrind (0: skip)")
    ap.add_argument("--mpc", action="store_true", help="NEDC with the online MPC against ECMS")
    ap.add_argument("--lp", action="store_true", help="the thesis LP: banded solver, Clarabel, scipy's HiGHS")
    ap.add_argument("--chapter4", action="store_true", help="time `hev reproduce chapter4` (minutes)")
    ap.add_argument("--jobs", type=int, default=0, help="chapter4's --jobs (0: its default)")
    ap.add_argument("--skip-vehicle", action="store_true")
    ap.add_argument("--skip-glue", action="store_true")
    ap.add_argument("--hev", default=str(ROOT / "target" / "release" / "hev"))
    ap.add_argument("--fmu-dir", default=None, help="the FMUs' folder (default: build-fmu's for --fmi)")
    ap.add_argument("--fmi", choices=("2", "3"), default="2", help="the FMI version of the vehicles' FMUs")
    ap.add_argument("--cpu", type=int, default=0, help="the CPU every timed vehicle run is pinned to (-1: none)")
    ap.add_argument("--integrator-dir", default=None)
    a = ap.parse_args()
    if a.fmu_dir is None:
        a.fmu_dir = str(ROOT / "target" / ("fmu" if a.fmi == "2" else "fmu3"))
    cpu = None if a.cpu < 0 else a.cpu
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_glue_"))
    # (removed at the end, but where callgrind's files were asked for: kept, and named)
    if a.callgrind <= 0:
        atexit.register(shutil.rmtree, tmp, True)

    if not a.skip_glue:
        fmu, exe = build_integrator(tmp, a.integrator_dir)
        verdict = Verdict()
        r = subprocess.run([str(exe), str(fmu), "--steps", str(a.steps)], check=True, capture_output=True, text=True).stdout
        print(r.rstrip())
        got = dict(kv.split("=") for kv in r.split("RESULT", 1)[1].split())
        direct = float(got["direct_ns"])
        f = fmpy_loop(fmu, a.fmpy_steps)
        print(f"  fmpy's loop (FMU2Slave, same .fmu)       {f:8.1f}   overhead {f - direct:6.1f}")
        over = float(got["master_ns"]) - direct
        print(f"glue target: <= 100 ns overhead per FMU per step through the master: {over:.1f} ns "
              f"({verdict(over <= 100, f'missed by {over - 100:.1f} ns')}); fmpy {f / float(got['master_ns']):.0f}x the master")
        if a.callgrind > 0:
            # instructions per step of each way (one run of 100000 steps, minus a run of none:
            # the set-up), the glue's cost the difference to the direct step
            n = 100_000
            ir = {way: (callgrind([str(exe), str(fmu), "--steps", str(n), "--repeat", "1", "--only", way], tmp, way)
                        - callgrind([str(exe), str(fmu), "--steps", "0", "--repeat", "1", "--only", way], tmp, way + "0")) / n
                  for way in ("direct", "glue", "glue3")}
            g2, g3 = ir["glue"] - ir["direct"], ir["glue3"] - ir["direct"]
            print(f"callgrind, instructions per step: direct {ir['direct']:.1f}, the glue's cost FMI 2.0 {g2:.1f}, "
                  f"FMI 3.0 {g3:.1f} ({100 * (g3 / g2 - 1):+.1f} %; target within 10 %: {'met' if g3 <= 1.1 * g2 else 'missed'})")

    if not a.skip_vehicle:
        hev, fmus = a.hev, a.fmu_dir
        sim = lambda ordering: [hev, "simulate", "--vehicle", "parallel", "--cycle", "NEDC", "--step", "0.001", "--ordering",
                                ordering, "--no-plots", "--fmi", a.fmi, "--fmu-dir", fmus, "--out", str(tmp / f"sim_{ordering}")]
        # (both record every 0.1 s, their default output interval, into results.csv)
        ref = [hev, "reference", "--vehicle", "parallel", "--cycle", "NEDC", "--dt", "0.001", "--fmi", a.fmi, "--fmu-dir", fmus,
               "--out", str(tmp / "ref")]
        cmds = {"reference": ref, "gauss-seidel": sim("gauss-seidel"), "jacobi": sim("jacobi")}
        ts = {k: [] for k in cmds}
        verdict = Verdict()
        order = list(cmds)
        for i in range(a.pairs):
            # each round the three in another order (all six in turn), none always first or last
            perm = [order[(j + i) % 3] for j in range(3)] if i % 2 == 0 else [order[(2 - j + i) % 3] for j in range(3)]
            for k in perm:
                ts[k].append(timed(cmds[k], cpu))
        med = {k: statistics.median(v) for k, v in ts.items()}
        where = "on one CPU" if cpu is not None else "on any CPU"
        print(f"parallel car, NEDC, 1 ms, FMI {a.fmi}, {a.pairs} rounds of the three (in turn, the order rotated, {where}):")
        print(f"  hev reference --dt 0.001 (monolithic)   median {med['reference']:6.2f} s  "
              f"(runs {min(ts['reference']):.2f}-{max(ts['reference']):.2f} s)")
        for o, target in (("gauss-seidel", 1.2), ("jacobi", 1.2)):
            ratios = [s / r for s, r in zip(ts[o], ts["reference"])]
            print(f"  hev simulate --ordering {o:<13}   median {med[o]:6.2f} s  (runs {min(ts[o]):.2f}-{max(ts[o]):.2f} s); "
                  f"ratio of the medians {med[o] / med['reference']:.3f}; median of the {len(ratios)} rounds' ratios "
                  f"{statistics.median(ratios):.3f}; target <= {target}: {verdict.paired(ratios, target)}")
        print("  rounds (reference, gauss-seidel, jacobi; s): " +
              " ".join(f"{r:.2f}/{g:.2f}/{j:.2f}" for r, g, j in zip(ts["reference"], ts["gauss-seidel"], ts["jacobi"])))

    if a.callgrind > 0:
        stop = str(a.callgrind)
        hev, fmus = a.hev, a.fmu_dir
        ir_ref = callgrind([hev, "reference", "--vehicle", "parallel", "--cycle", "NEDC", "--dt", "0.001", "--stop", stop,
                            "--fmi", a.fmi, "--fmu-dir", fmus, "--out", str(tmp / "cg_ref")], tmp, "reference")
        print(f"callgrind, first {stop} s of NEDC, 1 ms: hev reference {ir_ref:,} instructions")
        for o, target in (("gauss-seidel", 1.2), ("jacobi", 1.2)):
            ir = callgrind([hev, "simulate", "--vehicle", "parallel", "--cycle", "NEDC", "--step", "0.001", "--stop", stop,
                            "--ordering", o, "--no-plots", "--fmi", a.fmi, "--fmu-dir", fmus, "--out", str(tmp / f"cg_sim_{o}")], tmp, o)
            print(f"  hev simulate --ordering {o:<13} {ir:,} instructions: ratio {ir / ir_ref:.3f} "
                  f"(target <= {target}: {'met' if ir <= target * ir_ref else 'missed'})")
        print(f"  (files in {tmp})")

    if a.mpc:
        import csv
        hev, fmus = a.hev, a.fmu_dir
        runs = {"mpc": [], "ecms": []}
        verdict = Verdict()
        per_call = {}
        for _ in range(a.pairs):
            for strategy in ("ecms", "mpc"):
                out = tmp / f"policy_{strategy}"
                runs[strategy].append(timed([hev, "simulate", "--vehicle", "parallel", "--cycle", "NEDC", "--strategy", strategy,
                                             "--no-plots", "--fmu-dir", fmus, "--out", str(out)]))
                with open(out / "results.csv") as f:
                    col = [float(r["controller.split_solve_time"]) for r in csv.DictReader(f)]
                per_call.setdefault(strategy, []).extend(x for x in col if x > 0)
        med = {k: statistics.median(v) for k, v in runs.items()}
        ratio = med["mpc"] / med["ecms"]
        print(f"parallel car, NEDC, 1 ms, medians of {a.pairs} (runs in turn): ECMS {med['ecms']:.2f} s, MPC {med['mpc']:.2f} s: "
              f"ratio {ratio:.2f} (pairs {[round(m / e, 2) for m, e in zip(runs['mpc'], runs['ecms'])]}; target <= 1.5: "
              f"{verdict(ratio <= 1.5, 'missed', [m / e for m, e in zip(runs['mpc'], runs['ecms'])])})")
        for k in ("ecms", "mpc"):
            v = per_call.get(k, [])
            if v:
                print(f"  {k} policy per call (split_solve_time at the recorded rows, n = {len(v)}): median {1e3 * statistics.median(v):.3f} ms, "
                      f"max {1e3 * max(v):.3f} ms" + (" (target <= 2 ms median)" if k == "mpc" else ""))

    if a.lp:
        import json
        lp_file = tmp / "thesis_lp.json"
        verdict = Verdict()
        r = subprocess.run(["cargo", "run", "--release", "-q", "-p", "hev-optimize", "--example", "lp_check", "--", "--json", str(lp_file)],
                           cwd=ROOT, check=True, capture_output=True, text=True).stdout
        line = next(l for l in r.splitlines() if l.startswith("h 1180:"))
        m = re.search(r"banded ([\d.]+) ms .*Clarabel ([\d.]+) ms .*fuel ([\d.]+) vs ([\d.]+) l", line)
        banded, clarabel, fuel_banded, fuel_clarabel = (float(g) for g in m.groups())
        print(f"thesis LP, whole NEDC (1180 samples), best of 5: banded interior point {banded:.2f} ms (target <= 10 ms: "
              f"{verdict(banded <= 10, 'missed')}), Clarabel {clarabel:.2f} ms; fuel {fuel_banded:.9f} / {fuel_clarabel:.9f} l")
        try:
            import numpy as np
            from scipy.optimize import linprog
            from scipy.sparse import csr_matrix
        except ImportError:
            print("  scipy's HiGHS: skipped (scipy is not installed: .venv/bin/python -m pip install scipy)")
        else:
            d = json.loads(lp_file.read_text())
            n = len(d["q"])

            def matrix(rows):
                i = [k for k, (a, _) in enumerate(rows) for _ in a]
                j = [t[0] for a, _ in rows for t in a]
                v = [t[1] for a, _ in rows for t in a]
                return csr_matrix((v, (i, j)), shape=(len(rows), n)), np.array([b for _, b in rows])

            a_eq, b_eq = matrix(d["eq"])
            a_ub, b_ub = matrix(d["le"])
            times, res = [], None
            for _ in range(5):
                t0 = time.perf_counter()
                res = linprog(d["q"], A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=(None, None), method="highs")
                times.append(time.perf_counter() - t0)
            # the objective is in ml (with its constant part): the fuel in litres
            fuel = (res.fun + d["constant"]) * 1e-3
            print(f"  scipy's HiGHS on the same LP ({n} variables, {len(d['eq'])} + {len(d['le'])} rows): median {1e3 * statistics.median(times):.2f} ms "
                  f"(status {res.status}); fuel {fuel:.9f} l, {abs(fuel - fuel_clarabel) / fuel_clarabel:.1e} from Clarabel's")

    if a.chapter4:
        import os
        import resource
        cmd = [a.hev, "reproduce", "chapter4", "--out", str(tmp / "chapter4"), "--fmu-dir", a.fmu_dir]
        if a.jobs > 0:
            cmd += ["--jobs", str(a.jobs)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        cores = os.cpu_count() or 1
        # ru_maxrss: the largest child so far, in kB on Linux (the reproduce run is the largest,
        # unless callgrind ran in this invocation: run --chapter4 with --skip-glue --skip-vehicle)
        print(f"hev reproduce chapter4 (4 cycles, both machine sets, plots): wall {wall:.0f} s, CPU {cpu:.0f} s "
              f"(CPU / {cores} cores = {cpu / cores:.0f} s; target <= 180 s), peak RSS {after.ru_maxrss / 1024:.0f} MB, "
              f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    sys.exit(main())
