"""Whole-vehicle figures cross-checked against references computed here, per run (the first
200 s of NEDC at 10 ms, every step recorded; about 2 s per car):

- the fuel against the engine's efficiency map: the fuel flow of the Engine FMU's own steady
  states (computed here on a speed x throttle grid) integrated along the run's operating points
  (speed, brake torque) is the fuel the run burnt, to the engine's transients (manifold filling,
  fuel film, lambda loop); and the brake work is at most the indicated efficiency bound of
  eq. 2.10, eta_ig,ch (1 - r_c^(1 - gamma)), times the fuel's heating value;
- the SOC change against the integral of the battery current (eq. 2.17);
- the road-load energy and the positive work at the wheels against the demanded speed trace
  of the cycle (cycles/NEDC.csv) and the Driveline's documented road load and mass (2.3.8):
  the car follows the trace, so its work is the trace's.

A fuel, SOC or road-load regression of a few per cent in the coupling or the recording fails
here whatever the strategy. (The co-simulation-vs-monolithic tests elsewhere check the
coupling only: the reference calls the same physics.)
"""
import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import FMU_DIR, ROOT, Slave, LogCapture, fmu_path
from test_whole_vehicle import hev, read_csv

STOP, STEP = 200.0, 0.01
CARS = [("parallel", "excluding"), ("parallel", "ecms"), ("series", "series"), ("conventional", "conventional")]
# The cars with the iterated Jacobi ordering: there every FMU holds over a step the inputs
# recorded at its start (exchanged to a fixed point before the row), so the recorded rows are the
# whole account. With Gauss-Seidel they are not, for any car, since its rows no longer leak into
# its steps (the exchange before a row is set back after it; see
# test_gauss_seidel_soc_departs_from_the_recorded_current_by_a_first_order_term; the fuel
# likewise, 1.7 % off the integral of the recorded flow at 10 ms), nor with the one-pass `jacobi`,
# whose rows hold the outputs computed with the previous step's inputs.
ORDERING = {"parallel": "jacobi-iterated", "series": "jacobi-iterated", "conventional": "jacobi-iterated"}
# the engines the master puts in the cars (fmu-src/master/src/vehicle.rs: the conventional
# reference car's 2.3 L, the hybrids' 1.15 L)
DISPLACEMENT_L = {"parallel": 1.15, "series": 1.15, "conventional": 2.3}
# seconds after each engine start left out of the map comparison: the fuel film fills then
# (eq. 2.6: injected fuel that has not reached the cylinders yet) and the lambda loop settles
START_TRANSIENT_S = 3.0


def start_values(name):
    md = read_model_description(str(fmu_path(name)))
    return {v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type in ("Real", "Integer")}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("accounts")
    out = {}
    for vehicle, strategy in CARS:
        dest = d / f"{vehicle}_{strategy}"
        hev("simulate", "--vehicle", vehicle, "--strategy", strategy, "--cycle", "NEDC", "--stop", STOP,
            "--step", STEP, "--output-interval", STEP, "--ordering", ORDERING.get(vehicle, "gauss-seidel"),
            "--no-plots", "--fmu-dir", FMU_DIR, "--out", dest)
        out[(vehicle, strategy)] = read_csv(dest / "results.csv")
    return out


@pytest.fixture(scope="module")
def engine_maps(tmp_path_factory):
    """Per displacement: brake torque and fuel flow of the Engine FMU's steady states (it
    initializes there) on a grid of speeds x accelerator signals."""
    d = tmp_path_factory.mktemp("engine_map")
    with zipfile.ZipFile(fmu_path("Engine")) as z:
        z.extractall(d)
    s = Slave(d, "map", LogCapture())
    speeds, signals = np.linspace(45.0, 650.0, 56), np.linspace(0.0, 1.0, 51)
    maps, first = {}, True
    for v_d in sorted(set(DISPLACEMENT_L.values())):
        torque, fuel = np.zeros((len(speeds), len(signals))), np.zeros((len(speeds), len(signals)))
        for i, w in enumerate(speeds):
            for j, x in enumerate(signals):
                if not first:
                    s.fmu.reset()
                first = False
                s.init({"V_d": v_d, "S_ice": x, "omega_ice": w, "engine_on": True})
                torque[i, j], fuel[i, j] = s.get("P_ice") / w, s.get("m_dot_fuel")
        maps[v_d] = (speeds, torque, fuel)
    s.free()
    return maps


def map_fuel(engine_map, w, t):
    """Steady-state fuel flow at (w, t): linear in the torque along each grid speed (the torque
    rises with the accelerator signal), linear between speeds."""
    speeds, torque, fuel = engine_map
    i = int(np.clip(np.searchsorted(speeds, w) - 1, 0, len(speeds) - 2))
    a = (w - speeds[i]) / (speeds[i + 1] - speeds[i])
    return (1 - a) * np.interp(t, torque[i], fuel[i]) + a * np.interp(t, torque[i + 1], fuel[i + 1])


@pytest.mark.parametrize("car", CARS, ids=lambda c: f"{c[0]}-{c[1]}")
def test_fuel_is_the_engine_maps_along_the_operating_points(runs, engine_maps, car):
    r = runs[car]
    p = start_values("Engine")
    t = r["time"]
    dt = np.diff(t, prepend=t[0])
    running = r["engine.running"] > 0
    starts = t[1:][running[1:] & ~running[:-1]]
    settled = running & np.array([not np.any((starts <= x) & (x < starts + START_TRANSIENT_S)) for x in t])
    w = r["driveline.omega_ice"]
    brake_torque = r["engine.P_ice"] / np.where(w > 0, w, 1.0)
    emap = engine_maps[DISPLACEMENT_L[car[0]]]
    # each recorded row holds the outputs at the end of the step it closes
    quasi_static = sum(map_fuel(emap, w[k], brake_torque[k]) * dt[k] for k in np.flatnonzero(settled))
    injected = np.sum(r["engine.m_dot_fuel"][settled] * dt[settled])
    burnt = r["engine.fuel_volume"][-1] * p["rho_fuel"]
    assert burnt > 1e-3 and injected > 0.5 * burnt, (burnt, injected)  # the engine ran, settled half of it
    # the recorded fuel is the integral of the recorded flow (trapezoidal, to its variation
    # within a step: 0.3 % for the series genset, which starts and stops within steps)
    assert np.trapezoid(r["engine.m_dot_fuel"], t) == pytest.approx(burnt, rel=5e-3)
    print(f"\n{car}: fuel {burnt * 1e3:.3f} g, {injected * 1e3:.3f} g of it settled; the map along the "
          f"settled points {quasi_static * 1e3:.3f} g ({(injected / quasi_static - 1) * 100:+.2f} %)")
    assert injected == pytest.approx(quasi_static, rel=0.01)
    # eq. 2.10's indicated efficiency is an upper bound of the brake efficiency
    eta_max = p["eta_ig_ch"] * (1 - p["r_c"] ** (1 - p["gamma_cyl"]))
    work = np.sum(np.maximum(r["engine.P_ice"], 0.0) * dt)
    assert 0 < work < eta_max * burnt * p["q_HV"], (work, eta_max * burnt * p["q_HV"])


@pytest.mark.parametrize("car", [c for c in CARS if c[0] != "conventional"], ids=lambda c: f"{c[0]}-{c[1]}")
def test_soc_is_the_integral_of_the_battery_current(runs, car):
    """Eq. 2.17 with eta_coulomb 1: SOC(t) = SOC_init - int i dt / (3600 Q_max). The current
    recorded at a communication point is the one the battery delivers over the next step (its
    inputs exchanged there)."""
    r = runs[car]
    p = start_values("Battery")
    i, t, soc = r["battery.i_actual"], r["time"], r["battery.SOC"]
    charge = np.concatenate([[0.0], np.cumsum(i[:-1] * np.diff(t))])
    expected = p["SOC_init"] - charge / (3600.0 * p["Q_max"])
    assert np.ptp(soc) > 1e-3
    np.testing.assert_allclose(soc, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("car", CARS, ids=lambda c: f"{c[0]}-{c[1]}")
def test_road_load_and_wheel_work_are_the_cycles(runs, car):
    r = runs[car]
    p = start_values("Driveline")
    cycle = np.loadtxt(ROOT / "cycles" / "NEDC.csv", delimiter=",", skiprows=1)
    h = 1e-3
    t = np.arange(0.0, STOP, h) + h / 2
    v = np.interp(t, cycle[:, 0], cycle[:, 1] / 3.6)
    a = np.diff(np.interp(np.arange(0.0, STOP + h / 2, h), cycle[:, 0], cycle[:, 1] / 3.6)) / h
    f_road = p["m_vehicle"] * p["g_gravity"] * p["C_rr"] * (v > 0) + 0.5 * p["rho_air"] * p["C_d"] * p["A_front"] * v ** 2
    e_road = np.sum(f_road * v) * h
    traction = np.sum(np.maximum((p["m_vehicle"] * a + f_road) * v, 0.0)) * h
    distance = np.sum(v) * h
    dt = np.diff(r["time"], prepend=r["time"][0])
    p_wheel = r["driveline.shaft_torque"] * r["driveline.omega_wheel"]
    print(f"\n{car}: road {r['driveline.E_road'][-1] / 1e3:.2f} kJ (cycle {e_road / 1e3:.2f}), positive wheel "
          f"work {np.sum(np.maximum(p_wheel, 0) * dt) / 1e3:.2f} kJ (cycle {traction / 1e3:.2f}), "
          f"distance {r['driveline.distance'][-1]:.2f} m (cycle {distance:.2f})")
    assert r["driveline.distance"][-1] == pytest.approx(distance, rel=2e-3)
    assert r["driveline.E_road"][-1] == pytest.approx(e_road, rel=5e-3)
    assert np.sum(np.maximum(p_wheel, 0.0) * dt) == pytest.approx(traction, rel=0.03)


def soc_departure(dest):
    """The largest |SOC(t) - (SOC_init - int i_actual dt / (3600 Q_max))| of a run, the current
    integrated as recorded (each row's current held over the next step)."""
    r = read_csv(dest / "results.csv")
    p = start_values("Battery")
    i, t = r["battery.i_actual"], r["time"]
    charge = np.concatenate([[0.0], np.cumsum(i[:-1] * np.diff(t))])
    return np.max(np.abs(r["battery.SOC"] - (p["SOC_init"] - charge / (3600.0 * p["Q_max"]))))


def test_gauss_seidel_soc_departs_from_the_recorded_current_by_a_first_order_term(tmp_path):
    """The series car under Gauss-Seidel: its SOC is not the integral of the recorded current
    (2.7e-4 after 140 s at 10 ms), and should not be. In a Gauss-Seidel pass the Battery steps
    on the machines' i_batt as they were when it was its turn: the generator's computed after
    the generator's step, with the generator's other inputs (u_batt, r_source, S_gen) from
    before the pass. The row recorded at t + h is taken after all the inputs are exchanged
    again, so it holds different currents (e.g. at 143.05 s the generator's uncontrolled
    rectification: the Battery held -50 A, its charge limit, the rows show +48 and -41 A). That
    difference is a splitting error of the sequential coupling: per step the inputs the Battery
    held lag the exchanged ones by one step, a difference O(h) where the inputs move smoothly and
    O(1) on the O(1) steps where they jump (a start, a rectifier conducting), each held for h,
    so over a fixed time the SOC departs by O(h): first order. Halving the step must about halve
    it (measured: 5.8e-4, 2.7e-4, 1.0e-4 at 20, 10, 5 ms); a charge the Battery lost or counted
    twice, or rows recorded a step late against the SOC, would not shrink so."""
    departure = {}
    for h in (0.01, 0.005):
        dest = tmp_path / f"gs_{h}"
        hev("simulate", "--vehicle", "series", "--strategy", "series", "--cycle", "NEDC", "--stop", STOP,
            "--step", h, "--output-interval", h, "--ordering", "gauss-seidel", "--no-plots",
            "--fmu-dir", FMU_DIR, "--out", dest)
        departure[h] = soc_departure(dest)
    print(f"\nGauss-Seidel SOC departure: {departure[0.01]:.3g} at 10 ms, {departure[0.005]:.3g} at 5 ms")
    # the departure is there (the account is not the recorded rows') but small against the
    # SOC's own swing over the run (0.03)
    assert 1e-5 < departure[0.01] < 1e-3
    # first order: at half the step at most 0.7 of it (0.37 measured; 0.5 is the asymptote)
    assert departure[0.005] < 0.7 * departure[0.01]
