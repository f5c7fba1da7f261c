"""A co-simulation master in Python on fmpy's FMU2Slave: the reference against which the Rust
master (`hev run`) is checked, and the Python side of the benchmark.

It reads an SSP 1.0 archive with fmpy.ssp (so the project's .ssp files are proven readable by
fmpy), instantiates every component with fmpy, applies the parameter bindings, and runs a fixed
communication step with the Jacobi scheme: at each communication point every connected input is
set from its source, repeated until nothing changes (direct feedthrough), then every component
steps. Jacobi results do not depend on the order of the components, so they must agree with the
Rust master's `jacobi-iterated` run (its `jacobi` is fmpy.ssp's single pass, which sets no input
again within a step).
"""
import os
import tempfile
import zipfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

SETTLED = 1e-13


class _Port:
    def __init__(self, slave, md_vars, name):
        v = md_vars[name]
        self.slave, self.vr, self.type = slave, v.valueReference, v.type

    def get(self):
        if self.type == "Real":
            return self.slave.getReal([self.vr])[0]
        if self.type in ("Integer", "Enumeration"):
            return float(self.slave.getInteger([self.vr])[0])
        return float(bool(self.slave.getBoolean([self.vr])[0]))

    def set(self, x):
        if self.type == "Real":
            self.slave.setReal([self.vr], [x])
        elif self.type in ("Integer", "Enumeration"):
            self.slave.setInteger([self.vr], [int(x)])
        else:
            self.slave.setBoolean([self.vr], [x != 0.0])


def run_ssp(ssp_path, stop, step, record, output_every=1):
    """Runs the SSP; returns (time array, {name: array}) for `record` = ["comp.var", ...]. The
    archive is unpacked into a temporary folder, removed after the run."""
    with tempfile.TemporaryDirectory(prefix="fmpy_master_") as workdir:
        return _run_in(workdir, ssp_path, stop, step, record, output_every)


def _run_in(workdir, ssp_path, stop, step, record, output_every):
    with zipfile.ZipFile(ssp_path) as z:
        z.extractall(workdir)
    ssd = read_ssd(ssp_path)
    system = ssd.system
    slaves, varmaps, unzipped = {}, {}, {}
    for c in system.elements:
        fmu_file = os.path.join(workdir, c.source)
        if c.source not in unzipped:
            unzipped[c.source] = extract(fmu_file, unzipdir=os.path.join(workdir, "unzipped", os.path.basename(c.source)))
        d = unzipped[c.source]
        md = read_model_description(d)
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
        s.instantiate()
        vars_ = {v.name: v for v in md.modelVariables}
        params = [p for b in (c.parameterBindings or []) for ps in b.parameterValues for p in ps.parameters]
        for p in params:
                v = vars_[p.name]
                if v.type == "Real":
                    s.setReal([v.valueReference], [float(p.value)])
                elif v.type in ("Integer", "Enumeration"):
                    s.setInteger([v.valueReference], [int(p.value)])
                elif v.type == "Boolean":
                    s.setBoolean([v.valueReference], [p.value in ("true", "1")])
                else:
                    s.setString([v.valueReference], [str(p.value)])
        s.setupExperiment(startTime=0.0, stopTime=stop)
        s.enterInitializationMode()
        slaves[c.name], varmaps[c.name] = s, vars_
    links = []
    for conn in system.connections:
        links.append([_Port(slaves[conn.startElement], varmaps[conn.startElement], conn.startConnector),
                      _Port(slaves[conn.endElement], varmaps[conn.endElement], conn.endConnector), None])

    def exchange():
        for _ in range(50):
            changed = False
            for link in links:
                v = link[0].get()
                old = link[2]
                if old is None or abs(v - old) > SETTLED * max(abs(v), abs(old), 1.0):
                    link[1].set(v)
                    link[2] = v
                    changed = True
            if not changed:
                return
        raise RuntimeError("connected values do not settle")

    ports = [_Port(slaves[r.split(".", 1)[0]], varmaps[r.split(".", 1)[0]], r.split(".", 1)[1]) for r in record]
    exchange()
    for s in slaves.values():
        s.exitInitializationMode()
    exchange()
    n = int(round(stop / step))
    times, rows = [0.0], [[p.get() for p in ports]]
    for k in range(n):
        t = k * step
        if k > 0:
            exchange()
        for s in slaves.values():
            s.doStep(t, step)
        if (k + 1) % output_every == 0 or k + 1 == n:
            exchange()
            times.append((k + 1) * step)
            rows.append([p.get() for p in ports])
    for s in slaves.values():
        s.terminate()
        s.freeInstance()
    arr = np.array(rows)
    return np.array(times), {name: arr[:, i] for i, name in enumerate(record)}
