"""Whole vehicles: the project's .ssp files read by fmpy.ssp, and the Rust master (`hev run`)
against a Python master on fmpy's FMU2Slave (fmpy_master.py), both with the Jacobi scheme iterated
to a fixed point at each communication point (`--ordering jacobi-iterated`),
which does not depend on the order of the components.
"""
import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from conftest import FMU_DIR, ROOT
import fmpy_master

HEV = pathlib.Path(os.environ.get("HEV_BIN", ROOT / "target" / "release" / "hev"))


def hev(*args):
    if not HEV.is_file():
        pytest.fail(f"{HEV} is missing: run `cargo build --release -p hev-master` first")
    r = subprocess.run([str(HEV), *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.fixture(scope="module")
def ssp_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp")
    hev("export-ssp", "--out", d, "--fmu-dir", FMU_DIR, "--cycle", "NEDC")
    return d


@pytest.mark.parametrize("vehicle,n_components", [("parallel", 5), ("series", 6), ("conventional", 3)])
def test_fmpy_ssp_reads_the_shipped_vehicles(ssp_dir, vehicle, n_components):
    ssd = read_ssd(str(ssp_dir / f"{vehicle}.ssp"), validate=True)
    assert len(ssd.system.elements) == n_components
    names = {c.name for c in ssd.system.elements}
    for conn in ssd.system.connections:
        assert conn.startElement in names and conn.endElement in names


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(header)}


RECORD = ["driveline.v_vehicle", "driveline.distance", "engine.fuel_volume", "battery.SOC",
          "em.T_em", "engine.T_ice", "controller.v_demand"]


def test_rust_master_agrees_with_an_fmpy_master(ssp_dir, tmp_path):
    """60 s of NEDC (EM drive up to 30 km/h, then the switch to the ICE) at 10 ms, Jacobi with the
    values exchanged to a fixed point at each communication point (fmpy_master's scheme, the
    master's `jacobi-iterated`)."""
    stop, step = 70.0, 0.01
    out = tmp_path / "rust"
    hev("run", ssp_dir / "parallel.ssp", "--stop", stop, "--step", step, "--ordering", "jacobi-iterated",
        "--output-interval", 1.0, "--out", out)
    rust = read_csv(out / "results.csv")
    t, py = fmpy_master.run_ssp(str(ssp_dir / "parallel.ssp"), stop, step, RECORD, output_every=100)
    np.testing.assert_allclose(rust["time"], t, rtol=0, atol=1e-9)
    for name in RECORD:
        np.testing.assert_allclose(rust[name], py[name], rtol=1e-7, atol=1e-9, err_msg=name)
    # the run is not trivial: the car moved, burnt fuel after the switch and used the battery
    assert py["driveline.distance"][-1] > 100.0  # the cycle itself covers 0.19 km by 70 s
    assert py["engine.fuel_volume"][-1] > 0.0
    assert py["battery.SOC"][-1] < 0.6


def test_cosimulation_converges_to_the_monolithic_reference(tmp_path):
    """The first 150 s of NEDC (EM drive, the switch to the ICE at 30 km/h, braking): fuel and
    SOC of the co-simulation at 100, 10 and 1 ms against the physics run directly at 0.1 ms."""
    hev("reproduce", "convergence", "--out", tmp_path, "--stop", 150, "--fmu-dir", FMU_DIR)
    rows = read_csv(tmp_path / "convergence.csv")
    fuel_err = np.abs(rows["fuel_rel_error"])
    soc_err = np.abs(rows["soc_error"])
    assert list(rows["step_s"]) == [0.1, 0.01, 0.001]
    assert fuel_err[0] > fuel_err[1] > fuel_err[2], fuel_err
    # the SOC errors of the coarse steps may cancel in part; the finest step is the closest
    assert soc_err[2] < min(soc_err[0], soc_err[1]), soc_err
    assert fuel_err[2] < 5e-4 and soc_err[2] < 1e-5
    # the SOC error is the co-simulation's end SOC less the reference's (convergence.md gives it
    # to 5 decimals)
    md = (tmp_path / "convergence.md").read_text()
    ref_soc = float(md.split("SOC end ")[1].split()[0])
    np.testing.assert_allclose(rows["soc_error"], rows["soc_end"] - ref_soc, rtol=0, atol=6e-6)
    # each co-simulation recorded once a second (its results.csv: the end state is what counts),
    # to the --stop, and not plotted
    for h in ("0.1", "0.01", "0.001"):
        t = read_csv(tmp_path / f"h_{h}" / "results.csv")["time"]
        np.testing.assert_allclose(t, np.arange(0.0, 151.0), rtol=0, atol=1e-9)
        assert not list((tmp_path / f"h_{h}").glob("*.png")), h


def test_series_vehicle_feeds_the_em_from_battery_and_genset_within_the_battery_limits(tmp_path):
    """The first 300 s of NEDC with the series vehicle, started at SOC 0.41 so that the genset
    starts at SOC 0.4 within the first minute: the traction EM draws more than the battery's
    80 A discharge limit when the genset charges, yet the battery's BMS never clamps its net
    current (limit_active stays false, and its current is exactly the EM's plus the
    generator's: no energy goes missing); the genset runs at its point on the engine's optimal
    line (12 kW at 1260 rpm), below it while the car brakes (the EM's regeneration first); the
    car follows the demand (1 km/h RMS, 3.6 km/h at most)."""
    hev("simulate", "--vehicle", "series", "--cycle", "NEDC", "--stop", 300, "--no-plots",
        "--set", "battery.SOC_init=0.41", "--fmu-dir", FMU_DIR, "--out", tmp_path)
    r = read_csv(tmp_path / "results.csv")
    i_em, i_gen, i_batt = r["em.i_batt"], r["generator.i_batt"], r["battery.i_actual"]
    assert not r["battery.limit_active"].any()
    np.testing.assert_allclose(i_batt, i_em + i_gen, rtol=0, atol=1e-6)
    assert i_em.max() > 90.0 and i_batt.max() <= 80.0
    assert i_batt.min() >= -50.0
    started = np.argmax(r["engine.running"] > 0)
    assert 0 < r["time"][started] < 60.0, r["time"][started]
    running = r["time"] > r["time"][started] + 20.0
    assert r["engine.running"][running].all()
    omega_line = 1260 * np.pi / 30
    assert np.all(np.abs(r["driveline.omega_gen"][running] / omega_line - 1) < 0.1)
    # at its point while the car drives or stands; lowered while it brakes, where the traction
    # EM's regeneration has the pack's charge current first (before: 12.0 kW braking too)
    braking = r["controller.mode"] == 4
    assert np.mean(r["engine.P_ice"][running & ~braking]) == pytest.approx(12e3, rel=0.02)
    assert np.mean(r["engine.P_ice"][running & braking]) < 0.95 * 12e3
    with open(tmp_path / "summary.csv") as f:
        summary = next(csv.DictReader(f))
    assert float(summary["speed_error_rms_kmh"]) < 1.0
    assert float(summary["speed_error_max_kmh"]) < 3.6