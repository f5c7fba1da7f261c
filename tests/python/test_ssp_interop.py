"""Other tools run the project's systems, and `hev run` runs systems made elsewhere.

- fmpy's own SSP master (fmpy.ssp.simulation: a plain fixed-step loop that starts every
  connector at 0, applies no initialization exchange and none of the SSD's parameter bindings)
  drives the three exported vehicles with the parameter set each SSP carries for it
  (`resources/parameters.ssv`, `component.parameter` names) and agrees with `hev run`.
- Probe, the C test FMU of cosim's tests (fmu-src/cosim/tests/probe, compiled here): an FMU that
  ends the simulation by fmi2Discard ends `hev run` there as it ends fmpy's simulate_fmu;
  parameters from an .ssv; results.csv numbers read back by pandas to the same float.
- `hev export-ssp` with a relative cycle path and without --fmu-dir, from another folder.
"""
import csv
import subprocess
import zipfile

import numpy as np
import pandas as pd
import pytest
from fmpy import simulate_fmu
import fmpy.ssp.simulation as fmpy_ssp
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv

from conftest import ROOT
from test_whole_vehicle import HEV, hev, read_csv, ssp_dir  # noqa: F401  (the module-scoped fixture)

PROBE = ROOT / "fmu-src" / "cosim" / "tests" / "probe"


def test_fmpy_ssp_simulates_the_parallel_vehicle(ssp_dir):  # noqa: F811
    r = simulate_ssp(str(ssp_dir / "parallel.ssp"), stop_time=30.0, step_size=0.01)
    v = r["driveline.v_vehicle"]
    demand = r["controller.v_demand"]
    assert v.min() > -0.05  # never backwards
    assert r["driveline.distance"][-1] > 0.5 * np.trapezoid(demand, r["time"])
    assert r["battery.SOC"][-1] < 0.6  # the EM drove it


# A step that doubles hold exactly (1/128 s): fmpy.ssp's time, a sum of steps, is then the same
# k h as ours. With 10 ms its times drift by ~1e-13 s from 11 s on, where the cycle's speed ramps:
# 1e-13 of the range in the hybrids' speed, and in the conventional car a clutch decision that
# flips at 56.2 s.
PEER_STOP, PEER_STEP = 60.0, 2.0**-7


@pytest.mark.parametrize("vehicle,at_start_values", [("parallel", False), ("series", False), ("conventional", True)])
def test_hev_run_jacobi_is_fmpy_ssp_jacobi_on_each_exported_vehicle(ssp_dir, tmp_path, monkeypatch, vehicle, at_start_values):  # noqa: F811
    """60 s of NEDC at 1/128 s, `--ordering jacobi` against fmpy.ssp (one pass per step: every output
    read at t, every input set, every FMU steps): speed, SOC, fuel and distance agree to 1e-9 of
    their range at every step. fmpy.ssp labels the values after the step from t with t: its row k
    is ours at t_(k+1).

    fmpy.ssp sets every connected input to 0 for its first step. The hybrids start at rest, where
    that step changes nothing: fmpy.ssp runs as it is. The conventional car starts idling, and 0 for
    the Engine's inputs (speed, throttle, on) stops it for that step, then cranks it: there fmpy.ssp's
    connectors start at the values its FMUs' inputs hold after its own initialization (the start
    values of the SSP's parameter set), the one change to its loop, made by wrapping its
    instantiate_fmu."""
    if at_start_values:
        original = fmpy_ssp.instantiate_fmu

        def instantiate_at_start_values(component, *args, **kwargs):
            original(component, *args, **kwargs)
            for c in component.connectors:
                if c.kind == "input":
                    c.value = fmpy_ssp.get_value(component, c.name)

        monkeypatch.setattr(fmpy_ssp, "instantiate_fmu", instantiate_at_start_values)
    ssp = str(ssp_dir / f"{vehicle}.ssp")
    r = fmpy_ssp.simulate_ssp(ssp, stop_time=PEER_STOP, step_size=PEER_STEP, parameter_set=read_ssv(ssp, resource="resources/parameters.ssv"))
    hev("run", ssp, "--stop", PEER_STOP, "--step", PEER_STEP, "--ordering", "jacobi", "--output-interval", PEER_STEP, "--out", tmp_path)
    rust = read_csv(tmp_path / "results.csv")
    n = round(PEER_STOP / PEER_STEP)
    assert len(rust["time"]) == n + 1
    assert len(r) == n
    np.testing.assert_array_equal(r["time"] + PEER_STEP, rust["time"][1:])
    names = ["driveline.v_vehicle", "driveline.distance", "engine.fuel_volume"] + (["battery.SOC"] if vehicle != "conventional" else [])
    for name in names:
        ours, theirs = rust[name][1:], r[name][:n]
        scale = max(ours.max() - ours.min(), 1e-300)
        diff = np.abs(ours - theirs).max()
        print(f"{vehicle} {name}: max difference {diff:.3g} ({diff / scale:.3g} of the range)")
        assert diff <= 1e-9 * scale, (vehicle, name, diff, scale)
    assert rust["driveline.distance"][-1] > 90.0  # the car drove (NEDC: 95.6 m by 60 s)
    if vehicle == "conventional":
        assert rust["engine.fuel_volume"][-1] > 0.0


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("probe")
    so = d / "Probe.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-fvisibility=hidden", "-O1", "-o", str(so), str(PROBE / "probe.c")], check=True)
    fmu = d / "Probe.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(PROBE / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/Probe.so")
    return fmu


SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="probes">
  <ssd:System name="probes">
    <ssd:Connectors>
      <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/system.ssv"/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="tiny" source="resources/Probe.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/tiny.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="huge" source="resources/Probe.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/huge.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startConnector="u" endElement="tiny" endConnector="x"/>
      <ssd:Connection startConnector="u" endElement="huge" endConnector="x"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""


def ssv(**params):
    rows = "".join(f'<ssv:Parameter name="{n}"><ssv:Real value="{v!r}"/></ssv:Parameter>' for n, v in params.items())
    return ('<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">'
            f"<ssv:Parameters>{rows}</ssv:Parameters></ssv:ParameterSet>")


def test_an_fmu_that_ends_early_ends_hev_run_as_it_ends_fmpy(probe_fmu, tmp_path):
    """Probe answers fmi2Discard (fmi2Terminated) for the step past stop_at = 0.35 s: fmpy stops at
    0.3 s, and so does `hev run`, exit 0, saying who ended it and when; the values agree; the
    parameters come from .ssv files; results.csv holds 2.2e-308 and 1.7e308 as pandas reads them."""
    ssp = tmp_path / "probes.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", SSD)
        z.write(probe_fmu, "resources/Probe.fmu")
        z.writestr("resources/system.ssv", ssv(u=1.0))
        z.writestr("resources/tiny.ssv", ssv(gain=2.2e-308, stop_at=0.35))
        z.writestr("resources/huge.ssv", ssv(gain=1.7e308))
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "run", str(ssp), "--step", "0.1", "--output-interval", "0.1", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "tiny" in r.stderr and "ended the simulation at t = 0.30000000000000004 s (fmi2Discard)" in r.stderr, r.stderr
    assert "before the stop time 1 s" in r.stdout, r.stdout
    ref = simulate_fmu(str(probe_fmu), stop_time=1.0, output_interval=0.1, start_values={"gain": 2.2e-308, "stop_at": 0.35, "x": 1.0},
                       output=["y", "time_s", "steps"])
    csv_text = (out / "results.csv").read_text()
    assert "2.2e-308" in csv_text and "1.7e308" in csv_text and len(max(csv_text.splitlines(), key=len)) < 400
    df = pd.read_csv(out / "results.csv")
    assert df["time"].iloc[-1] == ref["time"][-1]
    np.testing.assert_array_equal(df["tiny.steps"], np.unique(ref["steps"]))
    np.testing.assert_allclose(df["tiny.y"], np.unique(ref["y"]), rtol=0, atol=1e-15)
    assert df["tiny.y"][0] == 2.2e-308 and df["huge.y"][0] == 1.7e308
    # every number as pandas reads it is the float the text denotes (Python's float() rounds
    # correctly): the shortest round-trip form loses nothing
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    for i, name in enumerate(rows[0]):
        if name.endswith("s_out"):
            assert df[name].iloc[-1] == "probe:" and rows[-1][i] == "probe:"  # the String outputs, as text
            continue
        np.testing.assert_array_equal(df[name].to_numpy(dtype=float), [float(r[i]) for r in rows[1:]], err_msg=name)


LONE_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="lone">
  <ssd:System name="lone">
    <ssd:Elements>
      <ssd:Component name="stair" source="resources/Probe.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


def test_a_lone_fmu_ending_inside_a_step_ends_hev_run_where_it_ends_fmpy(probe_fmu, tmp_path):
    """Probe with `partial` computes up to stop_at = 0.35 s inside the step from 0.3 s and answers
    fmi2Discard with fmi2LastSuccessfulTime 0.35 s (as the Reference-FMUs' Stair does): fmpy's
    simulate_fmu records its outputs there, and so does `hev run`."""
    ssp = tmp_path / "lone.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", LONE_SSD)
        z.write(probe_fmu, "resources/Probe.fmu")
        z.writestr("resources/p.ssv", ssv(stop_at=0.35, x=1.0).replace("</ssv:Parameters>",
                   '<ssv:Parameter name="partial"><ssv:Boolean value="true"/></ssv:Parameter></ssv:Parameters>'))
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "run", str(ssp), "--stop", "1", "--step", "0.1", "--output-interval", "0.1", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "ended the simulation at t = 0.35 s (fmi2Discard)" in r.stderr, r.stderr
    ref = simulate_fmu(str(probe_fmu), stop_time=1.0, output_interval=0.1, start_values={"stop_at": 0.35, "x": 1.0, "partial": True},
                       output=["y", "time_s"])
    df = pd.read_csv(out / "results.csv")
    assert df["time"].iloc[-1] == ref["time"][-1] == 0.35
    np.testing.assert_array_equal(df["stair.y"].iloc[-1], ref["y"][-1])
    np.testing.assert_allclose(df["stair.time_s"], np.unique(ref["time_s"]), rtol=0, atol=1e-15)


def test_export_with_a_relative_cycle_and_no_fmu_dir_runs_from_elsewhere(tmp_path):
    """The SSPs name the cycle file by its absolute path, and `hev` finds the FMUs beside its
    executable (target/release/hev -> target/fmu) whatever the working directory."""
    work = tmp_path / "work"
    (work / "cycles").mkdir(parents=True)
    (work / "cycles" / "ramp.csv").write_text("time_s,speed_kmh\n0,0\n10,36\n20,36\n")
    r = subprocess.run([str(HEV), "export-ssp", "--out", "ssp", "--cycle", "cycles/ramp.csv"], cwd=work, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = subprocess.run([str(HEV), "run", str(work / "ssp" / "parallel.ssp"), "--step", "0.01", "--out", "out"], cwd=elsewhere,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = read_csv(elsewhere / "out" / "results.csv")
    assert res["time"][-1] == pytest.approx(20.0)
    assert res["controller.v_demand"][-1] == pytest.approx(10.0)
