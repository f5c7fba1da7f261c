"""Physics of the Engine FMU (thesis section 2.3.2, eqs. 2.4-2.13), driven through the FMU by fmpy.

Each test checks a physical fact against an independent reference written here from the
equations (the thesis's, and the textbook isentropic throttle flow), not against the model's
own earlier output.
"""
import math

import numpy as np
import pytest

NAME = "Engine"
RPM = math.pi / 30.0


def params(s):
    """The parameter start values (in the model description's units) as a dict."""
    return {v.name: float(v.start) for v in s.md.modelVariables
            if v.causality == "parameter" and v.type in ("Real", "Integer")}


def geometry(p):
    v_d = p["V_d"] * 1e-3
    bore = (4.0 * p["bore_stroke_ratio"] * v_d / (math.pi * p["n_cyl"])) ** (1.0 / 3.0)
    return v_d, bore, bore / p["bore_stroke_ratio"]


def psi_and_slope(pi, gamma, pi_li=0.99):
    """Isentropic restriction flow function and dPsi/dPi (choked below the critical ratio,
    linear above pi_li, as documented)."""
    def psi0(x):
        return math.sqrt(2 * gamma / (gamma - 1) * (x ** (2 / gamma) - x ** ((gamma + 1) / gamma)))
    crit = (2 / (gamma + 1)) ** (gamma / (gamma - 1))
    if pi <= crit:
        return psi0(crit), 0.0
    if pi > pi_li:
        slope = -psi0(pi_li) / (1 - pi_li)
        return slope * (pi - 1), slope
    h = 1e-7
    return psi0(pi), (psi0(pi + h) - psi0(pi - h)) / (2 * h)


def run(s, t, h, n, inputs=None, record=()):
    if inputs:
        s.set(inputs)
    rows = []
    for _ in range(n):
        s.fmu.doStep(t, h)
        t += h
        rows.append([t] + [s.get(name) for name in record])
    return t, np.array(rows)


# every efficiency and thermodynamic parameter of eqs. 2.4-2.13 away from its default
MOVED = {"eta_ig_ch": 0.61, "eta_vol_max": 0.86, "eta_vol_drop": 0.2, "N_vol_peak": 3500.0,
         "q_HV": 42.5e6, "gamma_cyl": 1.33, "r_c": 11.0, "AF_s": 14.2, "T_im": 320.0,
         "R_air": 290.0, "p_em": 105000.0, "xi_aux": 1.2, "Pi_bl": 1.1, "V_d": 1.4,
         "bore_stroke_ratio": 0.95, "n_cyl": 3, "A_leak_rel": 0.006, "A_th_per_litre": 7.0,
         "p_amb": 98000.0, "T_amb": 290.0, "gamma_air": 1.38}


@pytest.mark.parametrize("moved", [{}, MOVED], ids=["defaults", "moved"])
def test_steady_state_satisfies_eqs_2_4_and_2_8_to_2_13(make_slave, moved):
    s = make_slave(NAME)
    s.init({"S_ice": 0.1, "omega_ice": 3000 * RPM, **moved})
    s.set({"S_ice": 0.3})
    t, _ = run(s, 0.0, 0.05, 100)  # 5 s: manifold, film and lambda loop settled
    p = {**params(s), **moved}
    v_d, bore, stroke = geometry(p)
    omega = 3000 * RPM
    n = omega / (2 * math.pi)
    p_im, m_ac, m_at = s.get("p_im"), s.get("m_dot_ac"), s.get("m_dot_at")
    m_fc, lam = s.get("m_dot_fc"), s.get("lambda")
    torque, bmep = s.get("T_ice"), s.get("BMEP")
    assert m_at == pytest.approx(m_ac, rel=1e-6)  # eq. 2.5 in steady state
    assert lam == pytest.approx(1.0, abs=1e-4)
    assert lam == pytest.approx(m_ac / (p["AF_s"] * m_fc), rel=1e-12)  # the definition of lambda
    assert s.get("m_dot_fuel") == pytest.approx(m_fc, rel=1e-5)  # film in equilibrium
    # eq. 2.4 with the documented eta_vol(N)
    x = (3000 - p["N_vol_peak"]) / p["N_vol_peak"]
    eta_vol = p["eta_vol_max"] - p["eta_vol_drop"] * x * x
    assert m_ac == pytest.approx(eta_vol * v_d * n * p_im / (2 * p["R_air"] * p["T_im"]), rel=1e-9)
    # eq. 2.10, 2.9, 2.12, then 2.8 and 2.13 must both give the torque
    m_f = m_fc * 2 / n
    w_ig = m_f * p["q_HV"] * p["eta_ig_ch"] * (1 - p["r_c"] ** (1 - p["gamma_cyl"])) * min(1.0, lam)
    w_p = v_d * (p["p_em"] - p_im)
    mps = 2 * stroke * n
    fmep = p["xi_aux"] * (0.075 / bore) ** 0.5 * ((0.464 + 0.0072 * mps ** 1.8) * p["Pi_bl"] * 1e5 + 0.0215 * bmep)
    assert torque == pytest.approx((w_ig - w_p - v_d * fmep) / (4 * math.pi), rel=1e-6)
    assert torque == pytest.approx(v_d * bmep / (4 * math.pi), rel=1e-12)
    assert s.get("P_ice") == pytest.approx(torque * omega, rel=1e-12)
    assert s.get("eta_brake") == pytest.approx(torque * omega / (m_fc * p["q_HV"]), rel=1e-9)
    # the throttle passes the same air by the isentropic flow formula
    psi, _ = psi_and_slope(p_im / p["p_amb"], p["gamma_air"])
    area = (p["A_leak_rel"] + 0.3 * (1 - p["A_leak_rel"])) * p["A_th_per_litre"] * 1e-4 * p["V_d"]
    assert m_at == pytest.approx(p["p_amb"] / math.sqrt(p["R_air"] * p["T_amb"]) * area * psi, rel=1e-9)


@pytest.mark.parametrize("speed_rpm", [800, 2000, 4000])
def test_throttle_step_shows_the_manifold_filling_time_constant(make_slave, speed_rpm):
    """A small throttle step: p_im reaches 63.2 % of its change after the time constant of the
    linearised eq. 2.5, tau = (V_i/(R T_i)) / (dm_ac/dp - dm_at/dp)."""
    s = make_slave(NAME)
    omega = speed_rpm * RPM
    s0 = 0.005 if speed_rpm == 800 else 0.05
    s.init({"S_ice": s0, "omega_ice": omega})
    p0 = s.get("p_im")
    h = 5e-4
    n = 6000 if speed_rpm == 800 else 2000  # 15 time constants
    t, rows = run(s, 0.0, h, n, {"S_ice": s0 * 1.04}, record=("p_im", "m_dot_ac", "m_dot_at"))
    p = params(s)
    p_end, m_ac, m_at = rows[-1, 1:]
    assert m_at == pytest.approx(m_ac, rel=1e-6)
    _, dpsi = psi_and_slope(p_end / p["p_amb"], p["gamma_air"])
    psi, _ = psi_and_slope(p_end / p["p_amb"], p["gamma_air"])
    dm_at = m_at * dpsi / psi / p["p_amb"]
    v_i = p["V_i_rel"] * p["V_d"] * 1e-3
    tau = v_i / (p["R_air"] * p["T_im"]) / (m_ac / p_end - dm_at)
    target = p0 + (1 - math.exp(-1)) * (p_end - p0)
    t63 = rows[np.argmax(rows[:, 1] >= target), 0]
    print(f"\nmanifold time constant at {speed_rpm} rpm, p_im {p_end:.0f} Pa: {t63 * 1e3:.1f} ms "
          f"(linearisation {tau * 1e3:.1f} ms)")
    assert t63 == pytest.approx(tau, rel=0.03, abs=h)


def test_throttle_opening_gives_a_lean_lambda_excursion_that_the_loop_removes(make_slave):
    s = make_slave(NAME)
    s.init({"S_ice": 0.05, "omega_ice": 2000 * RPM})
    p = params(s)
    t, up = run(s, 0.0, 1e-3, 4000, {"S_ice": 0.4}, record=("lambda", "p_im", "lambda_reg"))
    peak = up[:, 1].max()
    t_peak = up[np.argmax(up[:, 1]), 0]
    # lean (the puddle takes chi of the extra fuel), but never leaner than an instant step
    # of the air flow with no fuel from the puddle, lambda = 1/(1 - chi)
    assert 1.05 < peak < 1 / (1 - p["chi"])
    assert abs(up[-1, 1] - 1) < 2e-3
    assert up[-1, 3] == pytest.approx(1.0, abs=0.01)  # lambda_reg back to 1 in steady state
    t, down = run(s, t, 1e-3, 4000, {"S_ice": 0.05}, record=("lambda",))
    dip = down[:, 1].min()
    assert dip < 0.95  # closing: the puddle keeps evaporating, the mixture goes rich
    assert abs(down[-1, 1] - 1) < 2e-3
    print(f"\nlambda after a throttle step 0.05 -> 0.4 at 2000 rpm: peak {peak:.3f} at {t_peak * 1e3:.0f} ms; "
          f"back 0.4 -> 0.05: minimum {dip:.3f}")


def test_open_loop_lambda_recovers_with_the_puddle_time_constant(make_slave):
    """k_lambda = 0: once the manifold has settled, m_fi is constant and by eq. 2.6
    1 - 1/lambda = (m_fi - m_fc)/m_fi decays as exp(-t/tau_fp)."""
    s = make_slave(NAME)
    s.init({"S_ice": 0.05, "omega_ice": 2000 * RPM, "k_lambda": 0.0, "tau_fp": 0.4, "chi": 0.25})
    t, rows = run(s, 0.0, 0.01, 200, {"S_ice": 0.3}, record=("lambda",))
    y = 1 - 1 / rows[:, 1]
    i1, i2 = 49, 149  # t = 0.5 s and 1.5 s
    tau = (rows[i2, 0] - rows[i1, 0]) / math.log(y[i1] / y[i2])
    assert tau == pytest.approx(0.4, rel=0.01)
    assert s.get("lambda_reg") == 1.0


def test_fuel_is_never_negative_and_its_integral_is_consistent(make_slave):
    s = make_slave(NAME)
    s.init()
    p = params(s)
    rng = np.random.default_rng(7)
    t = 0.0
    fuel_prev = s.get("fuel_mass")
    for _ in range(120):
        inputs = {"S_ice": rng.uniform(0, 1), "omega_ice": rng.uniform(-50, 650),
                  "engine_on": bool(rng.uniform() < 0.8)}
        s.set(inputs)
        h = float(rng.choice([0.001, 0.01, 0.1, 0.5]))
        for k in range(int(0.5 / h) if h < 0.5 else 1):
            before = s.get("fuel_mass")
            flow0 = s.get("m_dot_fuel")
            s.fmu.doStep(t, h)
            t += h
            flow1 = s.get("m_dot_fuel")
            after = s.get("fuel_mass")
            for name in ("m_dot_fuel", "m_dot_fc", "fuel_volume_flow", "m_fp", "m_dot_ac", "p_im"):
                assert s.get(name) >= 0.0, name
            assert after >= before
            if not inputs["engine_on"] or inputs["omega_ice"] < p["N_min"] * RPM:
                assert after == before and flow1 == 0.0
            elif h == 0.001 and k >= 10:
                # over a short step, once the fast manifold transient after the input change
                # is over, the consumed fuel is the trapezoid of the flow
                assert after - before == pytest.approx(0.5 * h * (flow0 + flow1), rel=0.02, abs=1e-9)
            assert s.get("fuel_volume") == pytest.approx(after / p["rho_fuel"], rel=1e-12)
        fuel_prev = after
    assert fuel_prev > 0


def test_engine_off_burns_nothing_and_only_drags(make_slave, log):
    s = make_slave(NAME, "off")
    s.fmu.setDebugLogging(True, ["logEvents", "logStatusWarning"])
    s.init({"S_ice": 0.3, "omega_ice": 2000 * RPM})
    assert s.get("running")
    t, _ = run(s, 0.0, 0.01, 10, {"engine_on": False, "S_ice": 0.9})
    assert not s.get("running")
    fuel = s.get("fuel_mass")
    t, rows = run(s, t, 0.1, 30, record=("T_ice", "m_dot_fuel", "fuel_mass", "eta_brake"))
    assert np.all(rows[:, 1] < 0) and np.all(rows[:, 2] == 0) and np.all(rows[:, 3] == fuel)
    assert np.all(rows[:, 4] == 0)
    # drag of a motored engine with a closed throttle: friction (eq. 2.12 with BMEP = T 4pi/V_d)
    # plus pumping; larger than friction alone
    p = params(s)
    v_d, bore, stroke = geometry(p)
    mps = 2 * stroke * 2000 / 60
    k = (0.075 / bore) ** 0.5
    fmep_alone = k * (0.464 + 0.0072 * mps ** 1.8) * 1e5
    assert -rows[-1, 1] > v_d * fmep_alone / (4 * math.pi) * 0.9
    # standstill: no torque at all; a negative speed counts as standstill
    t, _ = run(s, t, 0.1, 5, {"omega_ice": 0.0})
    assert s.get("T_ice") == 0.0 and s.get("m_dot_ac") == 0.0
    t, _ = run(s, t, 0.1, 2, {"omega_ice": -20.0})
    assert s.get("T_ice") == 0.0
    # switched on but below N_min (cranking at 300 rpm): still no fuel, no combustion
    t, _ = run(s, t, 0.1, 5, {"omega_ice": 300 * RPM, "engine_on": True, "S_ice": 0.2})
    assert not s.get("running") and s.get("m_dot_fuel") == 0.0 and s.get("T_ice") < 0
    t, _ = run(s, t, 0.1, 5, {"omega_ice": 1000 * RPM})
    assert s.get("running") and s.get("m_dot_fuel") > 0 and s.get("fuel_mass") > fuel
    text = log.text()
    assert "stops running (switched off)" in text
    assert "starts running" in text
    assert "negative engine speed" in text


def test_full_load_efficiency_and_torque_are_plausible_for_a_small_si_engine(make_slave):
    s = make_slave(NAME)
    results = {}
    for rpm_ in (1000, 2000, 3000, 4000, 6000):
        s.fmu.reset()
        s.init({"S_ice": 1.0, "omega_ice": rpm_ * RPM})
        run(s, 0.0, 0.5, 2)
        results[rpm_] = (s.get("T_ice"), s.get("eta_brake"), s.get("P_ice"))
    print("\nfull load: " + ", ".join(f"{k} rpm {v[0]:.1f} N.m eta {v[1]:.3f}" for k, v in results.items()))
    torques = [v[0] for v in results.values()]
    # naturally aspirated SI: 80-100 N.m per litre at full load, flat-ish curve
    assert 80 * 1.15 < max(torques) < 100 * 1.15
    assert min(torques) > 0.8 * max(torques)
    assert 40e3 < results[6000][2] < 60e3
    etas = [v[1] for v in results.values()]
    assert 0.30 < max(etas) < 0.37
    assert results[6000][1] < max(etas)
    # part load at 2000 rpm: much less efficient (pumping and friction weigh more)
    s.fmu.reset()
    s.init({"S_ice": 0.02, "omega_ice": 2000 * RPM})
    assert 0 < s.get("eta_brake") < 0.8 * results[2000][1]


def test_the_2_3_litre_engine_of_the_reference_car_has_twice_the_torque(make_slave):
    s = make_slave(NAME)
    s.init({"S_ice": 1.0, "omega_ice": 3500 * RPM})
    small = s.get("T_ice")
    s.fmu.reset()
    s.init({"S_ice": 1.0, "omega_ice": 3500 * RPM, "V_d": 2.3})
    big = s.get("T_ice")
    assert 1.9 < big / small < 2.2
    assert s.get("V_i") == pytest.approx(1.2 * 2.3)
    # same manifold time constant: V_i and the pumping both scale with V_d
    print(f"\nfull load at 3500 rpm: 1.15 L {small:.1f} N.m, 2.3 L {big:.1f} N.m")


def test_invalid_parameters_are_refused_with_the_parameter_named(make_slave, log):
    s = make_slave(NAME, "bad")
    s.fmu.setupExperiment(startTime=0.0)
    s.set({"N_drag_ramp": 900.0})  # above N_min
    s.fmu.enterInitializationMode()
    with pytest.raises(Exception):
        s.fmu.exitInitializationMode()
    assert "N_drag_ramp" in log.text()


def test_a_starter_that_cannot_reach_n_min_is_warned_about(make_slave, log):
    s = make_slave(NAME, "slow_starter")
    s.fmu.setDebugLogging(True, ["logStatusWarning"])
    s.init({"omega_starter_free": 400 * RPM, "omega_ice": 0.0, "starter": True})
    assert "omega_starter_free" in log.text() and "N_min" in log.text()
    # and it indeed stops below N_min: its torque is 0 from its free speed on
    s.set({"omega_ice": 400 * RPM})
    assert s.get("T_starter") == 0.0 and not s.get("cranking")


def test_large_communication_steps_agree_with_small_ones(make_slave):
    """Any step size: a full throttle opening (the stiffest case) in 1 s steps and in 1 ms steps."""
    results = []
    for h, n in ((1.0, 3), (0.001, 3000)):
        s = make_slave(NAME, f"h{h}")
        s.init({"S_ice": 0.05, "omega_ice": 3000 * RPM})
        run(s, 0.0, h, n, {"S_ice": 1.0})
        results.append({k: s.get(k) for k in ("fuel_mass", "E_ice", "p_im", "m_fp", "lambda")})
    coarse, fine = results
    for k in coarse:
        assert coarse[k] == pytest.approx(fine[k], rel=1e-4), k


# --- The starter (an extension) ----------------------------------------------------------

I_ICE = 0.1  # kg m^2, the thesis's ICE inertia (Appendix A): the Driveline integrates with it


def friction_and_vacuum_drag(p, omega):
    """Bounds of the drag torque of the engine not running [N m] from eqs. 2.9, 2.12 and 2.13:
    friction alone (p_im = p_em, the least) and friction plus pumping against a full vacuum
    (p_im = 0, the most), faded in below N_drag_ramp as documented."""
    v_d, bore, stroke = geometry(p)
    mps = 2 * stroke * omega / (2 * math.pi)
    k = p["xi_aux"] * (0.075 / bore) ** 0.5
    f0 = k * (0.464 + 0.0072 * mps ** 1.8) * p["Pi_bl"] * 1e5
    fade = min(1.0, omega / (p["N_drag_ramp"] * RPM))

    def torque(pumping):
        return v_d * (pumping + f0) / (1 + 0.0215 * k) / (4 * math.pi) * fade
    return torque(0.0), torque(p["p_em"])


def starter_curve(p, omega):
    """The documented characteristic: linear from the stall torque to 0 at the free speed."""
    stall = p["T_starter_per_litre"] * p["V_d"]
    return max(0.0, stall * (1 - max(omega, 0.0) / p["omega_starter_free"]))


def time_to_reach(p, omega_end, drag):
    """t = integral of I domega / (T_starter(omega) - drag(omega)) from 0 to omega_end."""
    w = np.linspace(0.0, omega_end, 20001)
    mid = 0.5 * (w[1:] + w[:-1])
    net = np.array([starter_curve(p, x) - drag(x) for x in mid])
    if np.any(net <= 0):
        return math.inf
    return float(np.sum(I_ICE * np.diff(w) / net))


def test_starter_torque_characteristic_and_overrunning_clutch(make_slave):
    s = make_slave(NAME)
    s.init({"S_ice": 0.0, "omega_ice": 0.0, "V_d": 2.3})
    p = params(s)
    p["V_d"] = 2.3
    stall = s.get("T_starter_stall")
    assert stall == pytest.approx(p["T_starter_per_litre"] * 2.3, rel=1e-12)
    free = p["omega_starter_free"]
    for omega in [0.0, 10.0, 0.3 * free, 0.7 * free, 0.999 * free, free, 1.2 * free, 5 * free, -3.0]:
        s.set({"omega_ice": omega, "starter": False})
        brake = s.get("T_ice")
        assert s.get("T_starter") == 0.0 and s.get("P_starter") == 0.0 and not s.get("cranking")
        s.set({"starter": True})
        expected = stall * (1 - max(omega, 0) / free) if omega < free else 0.0
        assert s.get("T_starter") == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert s.get("T_starter") >= 0.0  # the overrunning clutch: never a negative torque
        assert s.get("cranking") == (omega < free)
        assert s.get("T_ice") == pytest.approx(brake + expected, rel=1e-12, abs=1e-12)
        assert s.get("P_starter") == pytest.approx(expected * max(omega, 0), rel=1e-12, abs=1e-12)
        # the engine's brake power is not the starter's
        assert s.get("P_ice") == pytest.approx(brake * max(omega, 0), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("litres", [1.15, 2.3])
@pytest.mark.parametrize("s_ice", [0.0, 0.15])
def test_start_from_standstill_reaches_n_min_as_the_starter_curve_predicts(make_slave, log, litres, s_ice):
    """A start at standstill with the Driveline's ICE speed equation, I_ice domega/dt = T_ice,
    integrated here over 1 ms FMU steps: the engine must reach N_min between the times that
    the starter's curve minus the least drag (friction alone) and the most drag (friction and
    pumping against a vacuum) give; no fuel before N_min; E_starter is the integral of
    T_starter omega. S_ice 0: closed throttle; 0.15: about what the controller's idle PI asks
    at standstill."""
    s = make_slave(NAME, "start")
    s.fmu.setDebugLogging(True, ["logEvents"])
    s.init({"S_ice": s_ice, "omega_ice": 0.0, "engine_on": True, "V_d": litres})
    p = params(s)
    p["V_d"] = litres
    n_min = p["N_min"] * RPM
    free = p["omega_starter_free"]
    t_lo = time_to_reach(p, n_min, lambda w: friction_and_vacuum_drag(p, w)[0])
    t_hi = time_to_reach(p, n_min, lambda w: friction_and_vacuum_drag(p, w)[1])
    s.set({"starter": True})
    h, t, omega, energy = 1e-3, 0.0, 0.0, 0.0
    t_run, rows = None, []
    while t < 1.5:
        s.set({"omega_ice": omega})
        torque, ts, fuel, running = s.get("T_ice"), s.get("T_starter"), s.get("m_dot_fuel"), s.get("running")
        assert ts == pytest.approx(starter_curve(p, omega), rel=1e-12, abs=1e-12)
        if omega < n_min:
            assert fuel == 0.0 and not running and s.get("fuel_mass") == 0.0
        elif t_run is None:
            t_run = t
            assert running and fuel > 0.0
            # so far the engine has only dragged: its brake work is negative, the starter's
            # work is not in it
            assert s.get("E_ice") < 0.0 < s.get("E_starter")
        rows.append((t, omega, ts))
        s.fmu.doStep(t, h)
        energy += ts * omega * h
        t += h
        omega += h * torque / I_ICE
    print(f"\n{litres} L, S_ice {s_ice}: N_min after {t_run:.3f} s (bounds {t_lo:.3f} .. {t_hi:.3f} s), "
          f"{omega / RPM:.0f} rpm after 1.5 s, starter work {energy:.0f} J")
    assert t_run is not None and t_lo - h <= t_run <= t_hi + 2 * h
    assert t_run < 1.0
    assert s.get("E_starter") == pytest.approx(energy, rel=1e-9)
    # above the free speed (the engine running up) the starter gives no torque
    above = [r for r in rows if r[1] >= free]
    assert all(r[2] == 0.0 for r in above)
    if s_ice > 0.1:
        assert above, "the running engine should overtake the starter"
    # starter off: no torque, no more work
    s.set({"starter": False})
    e = s.get("E_starter")
    s.fmu.doStep(t, 0.1)
    assert s.get("T_starter") == 0.0 and not s.get("cranking") and s.get("E_starter") == e
    assert "the starter engages" in log.text()


def test_starter_alone_spins_a_switched_off_engine_below_its_free_speed(make_slave):
    """engine_on false: the starter turns the engine without fuel; the speed settles where the
    starter's torque equals the drag (throttle at its leakage area), between the speeds where
    the curve meets the drag bounds."""
    s = make_slave(NAME)
    s.init({"S_ice": 0.5, "omega_ice": 0.0, "engine_on": False, "starter": True})
    p = params(s)
    h, t, omega = 1e-3, 0.0, 0.0
    while t < 6.0:
        s.set({"omega_ice": omega})
        torque = s.get("T_ice")
        s.fmu.doStep(t, h)
        t += h
        omega += h * torque / I_ICE
    assert s.get("fuel_mass") == 0.0 and not s.get("running") and s.get("cranking")
    grid = np.linspace(1.0, p["omega_starter_free"], 4000)
    net_lo = [starter_curve(p, w) - friction_and_vacuum_drag(p, w)[0] for w in grid]
    net_hi = [starter_curve(p, w) - friction_and_vacuum_drag(p, w)[1] for w in grid]
    w_max = grid[np.argmax(np.array(net_lo) <= 0)]
    w_min = grid[np.argmax(np.array(net_hi) <= 0)]
    print(f"\nstarter alone: {omega / RPM:.0f} rpm (bounds {w_min / RPM:.0f} .. {w_max / RPM:.0f} rpm)")
    assert w_min <= omega <= w_max
    assert abs(s.get("T_ice")) < 0.05  # settled
