"""Battery FMU physics against the analytic solution of eq. 2.17 with the OCV curve f(SOC).

The reference is computed here, independently of the Rust code: SOC is linear in time for a
constant current, and the voltage is numpy's linear interpolation of the CSV the FMU ships.
"""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu_path

N_MODULES, Q_AH, R_DIS, R_CHG = 38, 6.2, 0.030, 0.020


def ocv_module(extracted):
    data = np.loadtxt(extracted("Battery") / "resources" / "ocv_nimh_module.csv", delimiter=",", skiprows=1)
    return lambda soc: np.interp(soc, data[:, 0], data[:, 1])


def analytic(t, soc0, i, q_ah=Q_AH):
    return soc0 - i * t / (3600.0 * q_ah)


def test_constant_current_matches_the_analytic_solution(extracted):
    ocv = ocv_module(extracted)
    r = simulate_fmu(str(fmu_path("Battery")), fmi_type="CoSimulation", stop_time=600, step_size=10,
                     output_interval=10, start_values={"i_batt": 15.0})
    soc = analytic(r["time"], 0.6, 15.0)
    np.testing.assert_allclose(r["SOC"], soc, rtol=0, atol=1e-12)
    u = N_MODULES * (ocv(soc) - R_DIS * 15.0)
    np.testing.assert_allclose(r["u_terminal"], u, rtol=1e-12)
    np.testing.assert_allclose(r["p_terminal"], u * 15.0, rtol=1e-12)
    assert not r["limit_active"].any()


def test_step_current_profile(extracted):
    """Discharge at 40 A for 200 s, then charge at 30 A: SOC piecewise linear."""
    ocv = ocv_module(extracted)
    signal = np.array([(0.0, 40.0), (200.0, 40.0), (200.0, -30.0), (500.0, -30.0)],
                      dtype=[("time", np.float64), ("i_batt", np.float64)])
    r = simulate_fmu(str(fmu_path("Battery")), fmi_type="CoSimulation", stop_time=500, step_size=1,
                     output_interval=1, input=signal)
    t = r["time"]
    soc = np.where(t <= 200, analytic(t, 0.6, 40.0), analytic(200, 0.6, 40.0) + 30.0 * (t - 200) / (3600 * Q_AH))
    np.testing.assert_allclose(r["SOC"], soc, atol=1e-12)
    charging = t > 200.5
    u = N_MODULES * (ocv(soc[charging]) + R_CHG * 30.0)
    np.testing.assert_allclose(r["u_terminal"][charging], u, rtol=1e-12)
    # Energy bookkeeping: E_terminal + E_loss equals the exact integral of n·ocv·i (fine sum).
    tf = np.linspace(0, 200, 200001)
    e_dis = np.trapezoid(N_MODULES * ocv(analytic(tf, 0.6, 40.0)) * 40.0, tf)
    k200 = np.searchsorted(t, 200.0)
    e_out = r["E_terminal"][k200] + r["E_loss"][k200]
    assert e_out == pytest.approx(e_dis, rel=1e-9)
    assert r["E_loss"][k200] == pytest.approx(N_MODULES * R_DIS * 40.0**2 * 200, rel=1e-12)


def test_two_instances_with_different_parameters(make_slave):
    a = make_slave("Battery", "small")
    b = make_slave("Battery", "large")
    a.fmu.setupExperiment(startTime=0)
    b.fmu.setupExperiment(startTime=0)
    a.set({"Q_max": 3.1, "SOC_init": 0.8})
    b.set({"Q_max": 12.4, "SOC_init": 0.5})
    for s in (a, b):
        s.fmu.enterInitializationMode()
        s.set({"i_batt": 20.0})
        s.fmu.exitInitializationMode()
    for k in range(100):
        a.fmu.doStep(k * 2.0, 2.0)
        b.fmu.doStep(k * 2.0, 2.0)
    assert a.get("SOC") == pytest.approx(analytic(200, 0.8, 20.0, 3.1), abs=1e-12)
    assert b.get("SOC") == pytest.approx(analytic(200, 0.5, 20.0, 12.4), abs=1e-12)


def test_empty_pack_stops_delivering_current(make_slave, log):
    """At SOC_min the BMS stops the discharge inside the step; SOC never goes below it."""
    s = make_slave("Battery", "empty", logging_on=True)
    s.init({"SOC_init": 0.12})
    s.set({"i_batt": 80.0})
    t, h = 0.0, 5.0
    for _ in range(40):
        s.fmu.doStep(t, h)
        t += h
    assert s.get("SOC") == 0.1
    assert s.get("i_actual") == 0.0
    assert s.get("limit_active") is True
    assert s.get("i_discharge_available") == 0.0
    # it reached SOC_min after (0.12 - 0.10) * Q / 80 A = 5.58 s, and says so
    events = [m for m in log.messages if m[2] == "logEvents"]
    assert any("SOC reached the BMS limit" in m[3] and "t = 5.580000" in m[3] for m in events), log.text()
    # charging is still accepted
    s.set({"i_batt": -10.0})
    s.fmu.doStep(t, 10.0)
    assert s.get("SOC") == pytest.approx(0.1 + 10.0 * 10 / (3600 * Q_AH), abs=1e-12)
    assert s.get("limit_active") is False


def test_current_limits_clamp_the_demand(make_slave):
    s = make_slave("Battery")
    s.init()
    s.set({"i_batt": 200.0})
    assert s.get("i_actual") == 80.0 and s.get("limit_active") is True
    s.set({"i_batt": -200.0})
    assert s.get("i_actual") == -50.0
    s.fmu.doStep(0.0, 36.0)
    assert s.get("SOC") == pytest.approx(0.6 + 50.0 * 36 / (3600 * Q_AH), abs=1e-12)


def test_user_ocv_table_by_absolute_path(make_slave, tmp_path):
    table = tmp_path / "flat 3.7 V cell.csv"
    table.write_text("soc,ocv_module_V\n0,3.7\n1,3.7\n")
    s = make_slave("Battery")
    s.fmu.setupExperiment(startTime=0)
    s.set({"ocv_table": str(table), "n_modules": 10})
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.get("u_ocv") == pytest.approx(37.0)


def test_broken_ocv_table_is_an_error_naming_the_file(make_slave, tmp_path, log):
    from fmpy.fmi1 import FMICallException
    table = tmp_path / "broken.csv"
    table.write_text("soc,ocv_module_V\n0,7\nabc,8\n1,9\n")
    s = make_slave("Battery", "broken")
    s.fmu.setupExperiment(startTime=0)
    s.set({"ocv_table": str(table)})
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert "broken.csv, line 3" in log.text()


def test_no_resource_location_is_reported_when_the_table_is_relative(extracted, log):
    import ctypes
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    d = str(extracted("Battery"))
    md = read_model_description(d)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="Battery", instanceName="nores")
    c = fmu.fmi2Instantiate(b"nores", 1, md.guid.encode(), None, ctypes.byref(log.callbacks), 0, 0)
    assert c is not None  # instantiation without resources is allowed ...
    fmu.component = c
    fmu.setupExperiment(startTime=0)
    fmu.enterInitializationMode()
    from fmpy.fmi1 import FMICallException
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()  # ... but the default relative table cannot be found
    assert "no fmuResourceLocation" in log.text()
    fmu.freeInstance()


def test_two_current_inputs_add(make_slave):
    """i_batt + i_aux: a motor drawing 30 A while the generator charges with 20 A."""
    s = make_slave("Battery")
    s.init({"i_batt": 30.0, "i_aux": -20.0})
    assert s.get("i_actual") == 10.0
    s.fmu.doStep(0.0, 100.0)
    assert s.get("SOC") == pytest.approx(analytic(100.0, 0.6, 10.0), abs=1e-12)
