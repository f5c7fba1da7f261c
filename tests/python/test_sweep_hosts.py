"""The sweep on Dask across hosts: a `dask scheduler` and two `dask worker`s, each in its own
network namespace (made with `ip netns`, joined by veth pairs to a bridge in the scheduler's
namespace, addresses on the private 10.77.0.0/24) stand for three machines. The client runs on
the scheduler's host. The sweep gives `hev sweep`'s sweep.csv; a worker host cut off mid-sweep
(its veth link down) loses no row: the scheduler drops it after `distributed.scheduler.worker-ttl`
without a heartbeat (set here to 5 s) and gives its cases to the other worker, and when the link
comes back no row appears twice. Needs root (CI runs as root); skipped with the reason otherwise."""
import csv
import os
import pathlib
import re
import shutil
import subprocess
import sys
import time

import pytest

from test_sweep_dask import SPEC, figures, hev_sweep
from test_whole_vehicle import HEV

NET = "10.77.0"
PORT = 8786
# The scheduler drops a worker it has not heard from for this long (distributed's
# distributed.yaml: "Time to live for workers. They must heartbeat faster than this"), checked
# every TTL: a host cut off is dropped between 5 and 10 s after its last heartbeat.
TTL = "5s"
# the client's bound once the cases are let go: a lost case never given to the other worker
# would hang it until here
SWEEP_TIMEOUT = 60


def held_hev(tmp_path):
    """The workers' hev: each process's first case goes through at once, every later one waits
    while tmp_path/HOLD exists, so that the test decides when a worker is mid-case (its second
    case in flight, held) and when the sweep goes on."""
    hold = tmp_path / "HOLD"
    hold.touch()
    script = tmp_path / "hev-held"
    script.write_text(f"""#!/bin/sh
n=0
while IFS= read -r line; do
    if [ $n -gt 0 ]; then while [ -e "{hold}" ]; do sleep 0.1; done; fi
    n=$((n + 1))
    printf '%s\\n' "$line"
done | exec "{HEV}" "$@"
""")
    script.chmod(0o755)
    return hold, script


def sh(*args, check=True):
    return subprocess.run(list(args), capture_output=True, text=True, check=check)


class Hosts:
    """Three network namespaces: the scheduler's (with the bridge and the client) and two
    workers', each a veth pair from the bridge; their processes and logs."""

    def __init__(self, tmp: pathlib.Path):
        tag = f"hev{os.getpid() % 100000}"
        self.sched, self.workers = f"{tag}s", [f"{tag}w1", f"{tag}w2"]
        self.tmp = tmp
        self.procs = []

    def links(self):
        sh("ip", "netns", "add", self.sched)
        for ns in self.workers:
            sh("ip", "netns", "add", ns)
        s = ["ip", "netns", "exec", self.sched]
        sh(*s, "ip", "link", "set", "lo", "up")
        sh(*s, "ip", "link", "add", "br0", "type", "bridge")
        sh(*s, "ip", "addr", "add", f"{NET}.1/24", "dev", "br0")
        sh(*s, "ip", "link", "set", "br0", "up")
        for i, ns in enumerate(self.workers, 1):
            # the host's end in the scheduler's namespace, on the bridge; eth0 in the worker's
            sh(*s, "ip", "link", "add", self.veth(i), "type", "veth", "peer", "name", "eth0", "netns", ns)
            sh(*s, "ip", "link", "set", self.veth(i), "master", "br0", "up")
            w = ["ip", "netns", "exec", ns]
            sh(*w, "ip", "link", "set", "lo", "up")
            sh(*w, "ip", "addr", "add", f"{NET}.{i + 1}/24", "dev", "eth0")
            sh(*w, "ip", "link", "set", "eth0", "up")

    @staticmethod
    def veth(i):
        return f"vw{i}"

    def link(self, i, state):
        sh("ip", "netns", "exec", self.sched, "ip", "link", "set", self.veth(i), state)

    def env(self):
        # this package (the one the test imports) on every host, Dask's diagnostics quieted
        env = {**os.environ, "PYTHONPATH": str(pathlib.Path(hev_sweep.__file__).resolve().parents[1])}
        for k, v in hev_sweep.QUIET_DASK.items():
            env["DASK_" + k.upper().replace(".", "__").replace("-", "_")] = str(v)
        return env

    def start(self, ns, name, args, env):
        log = open(self.tmp / f"{name}.log", "w")
        p = subprocess.Popen(["ip", "netns", "exec", ns, *args], stdout=log, stderr=subprocess.STDOUT, env=env)
        self.procs.append(p)
        return p

    def log(self, name):
        return (self.tmp / f"{name}.log").read_text()

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        for ns in [self.sched, *self.workers]:
            # what the processes started left running in the namespace (their hev children)
            for pid in sh("ip", "netns", "pids", ns, check=False).stdout.split():
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            sh("ip", "netns", "del", ns, check=False)


@pytest.fixture
def hosts(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("network namespaces (ip netns) need root")
    if shutil.which("ip") is None:
        pytest.skip("no ip command (iproute2) for the network namespaces")
    h = Hosts(tmp_path)
    try:
        h.links()
    except subprocess.CalledProcessError as e:
        h.close()
        pytest.skip(f"ip netns / veth / bridge not available here: {' '.join(e.cmd)}: {e.stderr.strip()}")
    yield h
    h.close()


def wait_for(what, cond, timeout):
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"not within {timeout} s: {what}")
        time.sleep(0.2)


def data_rows(path):
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.reader(f))[1:]


def test_a_sweep_on_three_hosts_loses_no_row_when_a_worker_host_is_cut_off(hosts, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    local, dask = tmp_path / "local", tmp_path / "dask"
    subprocess.run([str(HEV), "sweep", str(spec), "--out", str(local), "--jobs", "2", "--no-plots"], check=True, capture_output=True)
    want = figures(local / "sweep.csv")
    assert len(want) == 9

    env = hosts.env()
    dask_cli = str(pathlib.Path(sys.executable).parent / "dask")
    address = f"tcp://{NET}.1:{PORT}"
    hosts.start(hosts.sched, "scheduler", [dask_cli, "scheduler", "--host", f"{NET}.1", "--port", str(PORT), "--no-dashboard"], {**env, "DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL": TTL})
    workers = []
    for i, ns in enumerate(hosts.workers, 1):
        # no nanny: a nanny cut off with its worker would be waited for (up to 30 s) before
        # the scheduler drops the worker (docs/sweeps.md)
        args = [dask_cli, "worker", address, "--host", f"{NET}.{i + 1}", "--name", f"w{i}", "--nthreads", "1", "--no-nanny", "--no-dashboard"]
        workers.append(hosts.start(ns, f"w{i}", args, env))
    wait_for("both workers registered", lambda: hosts.log("scheduler").count("Register worker") >= 2, 60)

    hold, worker_hev = held_hev(tmp_path)
    args = [sys.executable, "-m", "hev_sweep", str(spec), "--out", str(dask), "--scheduler", address, "--hev", str(HEV), "--worker-hev", str(worker_hev), "--no-plots"]
    client = hosts.start(hosts.sched, "client", args, env)
    # each worker ran one case and holds its next: the first host is cut off mid-case
    wait_for("a row from each worker", lambda: len(data_rows(dask / "sweep.csv")) >= 2 or client.poll() is not None, 60)
    assert client.poll() is None, hosts.log("client")
    cut = time.monotonic()
    hosts.link(1, "down")
    wait_for("the scheduler dropping the host cut off", lambda: "failed to heartbeat" in hosts.log("scheduler"), 30)
    dropped = time.monotonic() - cut
    # the host dropped is the one cut off, with a case in its hands (Dask's WorkerState says
    # how many it was processing): that case is given to the other worker
    line = hosts.log("scheduler").split("failed to heartbeat", 1)[1].splitlines()[0]
    assert f"{NET}.2" in line and int(re.search(r"processing: (\d+)", line)[1]) > 0, line
    # the link back while the sweep still runs: the worker cut off hears it was dropped and
    # closes, its case in flight ended (a reply it got meanwhile would reach a scheduler that no
    # longer waits for it)
    hosts.link(1, "up")
    workers[0].wait(timeout=30)
    assert re.search("Reason: scheduler-remove-worker|Scheduler was unaware of this worker", hosts.log("w1")), hosts.log("w1")
    assert client.poll() is None, hosts.log("client")
    hold.unlink()
    client.wait(timeout=SWEEP_TIMEOUT)
    print(f"worker host dropped {dropped:.1f} s after the cut (worker-ttl {TTL}), the sweep done {time.monotonic() - cut:.1f} s after it")
    assert client.returncode == 0, hosts.log("client")
    assert "8 runs (8 submitted): 8 ok, 0 failed, 0 not run" in hosts.log("client"), hosts.log("client")
    run_ids = [r[0] for r in data_rows(dask / "sweep.csv")]
    assert len(run_ids) == len(set(run_ids)) == 8
    assert figures(dask / "sweep.csv") == want
