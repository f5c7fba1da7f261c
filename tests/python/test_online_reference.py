"""The online strategies (ecms, mpc, replay) in the co-simulation converge to the monolithic
reference running the same policy on the physics called directly (hev reference, 0.1 ms):
the first 150 s of NEDC, parallel vehicle, Gauss-Seidel at 1 ms. The policy is evaluated every
second from the measured SOC, so the two runs only agree if the FMUs' coupling, the Controller
FMU's policy and its held split are right."""
import csv
import re

import pytest

from conftest import FMU_DIR
from test_whole_vehicle import hev

STOP = 150


def last_row(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return dict(zip(rows[0], map(float, rows[-1])))


@pytest.fixture(scope="module")
def schedule(tmp_path_factory):
    """The DP optimum of the first 150 s of NEDC, from reproduce chapter4's own DP."""
    d = tmp_path_factory.mktemp("schedule")
    hev("reproduce", "chapter4", "--out", d, "--cycles", "NEDC", "--stop", STOP, "--step", 0.05, "--no-plots", "--machines", "sized",
        "--fmu-dir", FMU_DIR)
    return d / "NEDC" / "DP_optimum_DC_machine_split.csv", d / "NEDC" / f"NEDC_to_{STOP}s.csv"


@pytest.mark.parametrize("strategy", ["ecms", "mpc", "replay"])
def test_online_policy_cosimulation_agrees_with_the_monolithic_reference(tmp_path, schedule, strategy):
    split, cycle = schedule
    args = ["--vehicle", "parallel", "--strategy", strategy, "--cycle", cycle, "--stop", STOP]
    if strategy == "replay":
        args += ["--set", f"controller.split_schedule={split}"]
    ref = hev("reference", *args, "--dt", 1e-4, "--fmu-dir", FMU_DIR)
    fuel_ref = float(re.search(r"fuel ([0-9.]+) l", ref).group(1))
    soc_ref = float(re.search(r"SOC end ([0-9.]+)", ref).group(1))
    hev("simulate", *args, "--step", 1e-3, "--output-interval", 1, "--no-plots", "--out", tmp_path, "--fmu-dir", FMU_DIR)
    r = last_row(tmp_path / "results.csv")
    assert fuel_ref > 0.0 and 0.4 < soc_ref < 0.8
    # measured: fuel 1.0e-4 (ecms), 2.4e-5 (mpc), 1.6e-4 (replay) relative; SOC within 2e-6
    # (excluding, the convergence test: 8e-5 and 1e-6)
    assert r["engine.fuel_volume"] == pytest.approx(fuel_ref, rel=1e-3), (r["engine.fuel_volume"], fuel_ref)
    assert r["battery.SOC"] == pytest.approx(soc_ref, abs=1e-4), (r["battery.SOC"], soc_ref)


@pytest.mark.parametrize("vehicle,strategy", [("parallel", "excluding"), ("parallel", "ecms"), ("conventional", "conventional"),
                                              ("series", "series")])
def test_the_monolithic_reference_mirrors_the_cosimulation_step_for_step(tmp_path, vehicle, strategy):
    """At the co-simulation's own step (1 ms, Gauss-Seidel) the reference runs the FMUs' order
    (Engine, generator, Battery, EM, Driveline, then the Controller with the measurements at
    t + h), their held inputs and the master's initialization: the two agree to the printed
    digits (measured: 3e-11 relative in fuel on the parallel car; only the master's exchange at
    the recorded points, here the last one, differs)."""
    args = ["--vehicle", vehicle, "--strategy", strategy, "--cycle", "NEDC", "--stop", STOP]
    ref = hev("reference", *args, "--dt", 1e-3, "--fmu-dir", FMU_DIR)
    fuel_ref = float(re.search(r"fuel ([0-9.]+) l", ref).group(1))
    distance_ref = float(re.search(r"distance ([0-9.]+) km", ref).group(1))
    hev("simulate", *args, "--step", 1e-3, "--output-interval", STOP, "--no-plots", "--out", tmp_path, "--fmu-dir", FMU_DIR)
    r = last_row(tmp_path / "results.csv")
    assert r["engine.fuel_volume"] == pytest.approx(fuel_ref, rel=5e-5, abs=1e-6)
    assert r["driveline.distance"] / 1e3 == pytest.approx(distance_ref, abs=1e-4)
    if vehicle != "conventional":
        soc_ref = float(re.search(r"SOC end ([0-9.]+)", ref).group(1))
        assert r["battery.SOC"] == pytest.approx(soc_ref, abs=1e-5)
