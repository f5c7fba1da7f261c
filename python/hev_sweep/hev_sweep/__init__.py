"""The sweeps of ``hev sweep`` on a Dask cluster.

The spec is read, checked and expanded by the ``hev`` binary itself (``hev sweep SPEC --out DIR
--plan``: every case resolved, with its run key, and the runs still missing from DIR/sweep.csv),
so a spec means the same here as in ``hev sweep``. Each missing case is one Dask task, so that
the rows come back one by one, in any order, from any worker: a sweep interrupted, or a worker
lost, keeps every row already returned. The client registers a worker plugin
(:class:`HevWorker`) that carries the FMUs: on each worker (those that join later too) it
writes them once to a cache folder named by their hash, and it keeps one long-lived
``hev sweep-case --serve`` process that opens them once and runs the worker's cases one after
another (a case in on its stdin, the row out on its stdout), as ``hev sweep``'s threads share
one set of opened FMUs. The rows are appended to DIR/sweep.csv as they arrive (an interrupted
sweep started again submits only what is missing), and at the end ``hev sweep SPEC --out DIR
--no-run`` writes the file in the spec's order with the SOC-balanced figures, and draws the
plots: the same file, figure for figure, as ``hev sweep`` writes (``wall_time_s`` aside, each
run's own).

What a worker needs: Python with this package's requirements (requirements.txt), this package,
and the ``hev`` binary built for the worker's platform (``--worker-hev`` gives its path on the
workers; by default the client's path, right for a LocalCluster or a shared file system). The
FMUs travel with the plugin.
"""
from __future__ import annotations

import csv
import hashlib
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import threading
import uuid

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["plan", "run_sweep", "run_case", "HevWorker", "local_cluster", "QUIET_DASK"]


def _hev(hev: str, *args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    p = subprocess.run([hev, *args], input=stdin, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"{hev} {' '.join(args)}: {p.stderr.strip() or p.stdout.strip()}")
    return p


def plan(spec: str | os.PathLike, out: str | os.PathLike, hev: str = "hev", fmu_dir: str | os.PathLike | None = None) -> dict:
    """The spec checked and expanded by ``hev sweep --plan``: {"columns", "cases", "pending"}."""
    args = ["sweep", str(spec), "--out", str(out), "--plan"]
    if fmu_dir is not None:
        args += ["--fmu-dir", str(fmu_dir)]
    return json.loads(_hev(hev, *args).stdout)


def _fmu_cache(fmus: dict[str, bytes]) -> pathlib.Path:
    """The worker's folder with these FMUs, written once (by their hash)."""
    h = hashlib.sha256()
    for name in sorted(fmus):
        h.update(name.encode())
        h.update(hashlib.sha256(fmus[name]).digest())
    d = pathlib.Path(tempfile.gettempdir()) / "hev_sweep_fmus" / h.hexdigest()[:16]
    if not all((d / n).is_file() for n in fmus):
        d.mkdir(parents=True, exist_ok=True)
        for name, data in fmus.items():
            tmp = d / f".{name}.{os.getpid()}.partial"
            tmp.write_bytes(data)
            os.replace(tmp, d / name)
    return d


class HevWorker(WorkerPlugin):
    """A worker's ``hev sweep-case --serve`` on the FMUs shipped with the plugin.

    The process starts at the worker's first case and lives until the plugin is removed (the
    end of the sweep) or the worker closes; one that ended (killed, crashed) is started again
    at the next case. A run that fails is a row with status "error" (as in ``hev sweep``); a
    case the worker cannot run at all (no hev binary, other FMUs than the client's: another
    run key, the process ending mid-case) raises, and the case stays missing.
    """

    def __init__(self, fmus: dict[str, bytes], hev: str):
        self.fmus = fmus
        self.hev = hev
        # one plugin per sweep: two sweeps on one cluster each remove their own at their end
        self.name = f"hev-sweep-{uuid.uuid4().hex[:12]}"
        self._proc = None
        self._err = None
        self._lock = threading.Lock()

    def __getstate__(self):  # what travels: the FMUs and the binary's path
        return {"fmus": self.fmus, "hev": self.hev, "name": self.name}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._proc, self._err, self._lock = None, None, threading.Lock()

    def setup(self, worker=None):
        self.fmu_dir = _fmu_cache(self.fmus)

    def teardown(self, worker=None):
        with self._lock:
            self._stop()

    def _stop(self):
        p, self._proc = self._proc, None
        if p is None:
            return
        try:
            p.stdin.close()  # the process ends at the end of its input
            p.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            p.kill()
            p.wait()
        p.stdout.close()
        if self._err is not None:
            self._err.close()
            self._err = None

    def _start(self):
        self._stop()
        # its stderr in a file, not a pipe nobody reads (a full pipe would block the process)
        self._err = tempfile.TemporaryFile(mode="w+")
        cmd = [self.hev, "sweep-case", "--serve", "--fmu-dir", str(self.fmu_dir)]
        try:
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._err, text=True, bufsize=1)
        except OSError as e:
            raise RuntimeError(f"{' '.join(cmd)}: {e}") from e

    def run(self, entry: dict) -> dict:
        """The case's sweep.csv row, by column."""
        with self._lock:
            if self._proc is None or self._proc.poll() is not None:
                self._start()
            try:
                self._proc.stdin.write(json.dumps(entry) + "\n")
                self._proc.stdin.flush()
                line = self._proc.stdout.readline()
            except OSError:
                line = ""
            if not line:  # the process ended mid-case: say how, and start a new one next time
                code = self._proc.wait()
                self._err.seek(0)
                tail = self._err.read()[-2000:].strip()
                self._stop()
                raise RuntimeError(f"{self.hev} sweep-case --serve ended (exit status {code}) during case {entry.get('run_id')}: {tail}")
        reply = json.loads(line)
        if "refused" in reply:
            raise RuntimeError(f"{self.hev} sweep-case: {reply['refused']}")
        return reply["cells"]


def run_case(entry: dict, plugin: str) -> dict:
    """One case on this worker (a Dask task): its row, from the worker's :class:`HevWorker`
    named `plugin`."""
    from dask.distributed import get_worker

    return get_worker().plugins[plugin].run(entry)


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


def _client(scheduler: str | None, n_workers: int):
    from dask.distributed import Client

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
) -> dict:
    """Runs the cases of `spec` missing from `out`/sweep.csv on a Dask cluster (`scheduler`
    tcp://host:8786, or a LocalCluster of `n_workers`), then finishes sweep.csv with ``hev``.
    Returns {"total", "submitted", "ok", "failed", "not_run"}."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    p = plan(spec, out, hev, fmu_dir)
    columns = p["columns"]
    csv_path = out / "sweep.csv"
    finish = ["sweep", str(spec), "--out", str(out), "--no-run"]
    if fmu_dir is not None:
        finish += ["--fmu-dir", str(fmu_dir)]
    if csv_path.is_file():
        with open(csv_path, newline="") as f:
            header = next(csv.reader(f), None)
        if header != columns:
            # rows of another spec's columns: let hev rewrite them in this spec's
            _hev(hev, *finish, "--no-plots")
    pending = set(p["pending"])
    todo, seen = [], set()
    for e in p["cases"]:
        if e["run_id"] in pending and e["run_id"] not in seen:
            seen.add(e["run_id"])
            todo.append(e)
    stats = {"total": len(p["cases"]), "submitted": len(todo), "ok": 0, "failed": 0, "not_run": 0}
    if todo:
        fmu_root = pathlib.Path(fmu_dir if fmu_dir is not None else p["fmu_dir"])
        fmus = {f.name: f.read_bytes() for f in sorted(fmu_root.glob("*.fmu"))}
        if not fmus:
            raise RuntimeError(f"no FMUs in {fmu_root} (give fmu_dir)")
        plugin = HevWorker(fmus, worker_hev or hev)
        client, cluster = _client(scheduler, n_workers)
        try:
            from dask.distributed import as_completed

            client.register_plugin(plugin)
            futures = [client.submit(run_case, e, plugin.name, key=f"hev-sweep-{e['run_id']}", pure=False) for e in todo]
            new_file = not csv_path.is_file() or csv_path.stat().st_size == 0
            with open(csv_path, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
                if new_file:
                    w.writeheader()
                for i, fut in enumerate(as_completed(futures), 1):
                    try:
                        row = fut.result()
                    except Exception as exc:  # the worker could not run it: it stays missing
                        stats["not_run"] += 1
                        print(f"hev_sweep: a case was not run: {exc}", file=log)
                        continue
                    w.writerow(row)
                    f.flush()
                    stats["ok" if row.get("status") == "ok" else "failed"] += 1
                    print(f"hev_sweep: {i}/{len(todo)} runs", file=log)
        finally:
            try:
                client.unregister_worker_plugin(plugin.name)  # each worker's hev process ends
            except Exception as exc:  # a cluster already gone: its processes went with it
                print(f"hev_sweep: removing the worker plugin: {exc}", file=log)
            client.close()
            if cluster is not None:
                cluster.close()
    _hev(hev, *finish, *([] if plots else ["--no-plots"]))
    return stats
