"""Physics of the ElectricMachine FMU (thesis 2.3.3, eqs. 2.14-2.16), driven through fmpy.

Every test compares the FMU with an independent reference: the closed-form solution of
eq. 2.15 for constant inputs, the energy balance U i = T w + R i^2 + d/dt(L i^2/2), a fine
Runge-Kutta integration written here, or the inverter's hold voltage R i_lim + k w.

The tests of eqs. 2.14-2.16 themselves run the thesis's Appendix A machine (start values
APPENDIX_A: k 0.44, 80/50 A, no field weakening, no ratings), the FMU's defaults before the
sized machines, so their numbers are those of the thesis's machine. The tests of field
weakening and the ratings run the FMU's defaults, the sized parallel EM (Prius NHW11 MG2
class: 350 N.m, 33 kW, 6000 rpm).
"""
import math

import numpy as np
import pytest

NAME = "ElectricMachine"
R, L, K = 0.7050, 0.0091, 0.44  # Appendix A; k_em of the Appendix A set
TAU = L / R  # 12.908 ms
U_BATT = 273.6
I_MOT, I_GEN = 80.0, 50.0
# The thesis's Appendix A machine as start values (ElectricMachineParameters::appendix_a()).
APPENDIX_A = {"R_em": R, "L_em": L, "k_em": K, "I_motor_max": I_MOT, "I_generator_max": I_GEN,
              "omega_base": 0.0, "T_max": 0.0, "P_max": 0.0, "omega_max": 0.0}

# The defaults: the sized parallel EM (Prius NHW11 MG2 on the 273.6 V pack), from its data.
T_RATED, P_RATED = 350.0, 33e3  # N.m, W (Toyota specifications)
W_BASE = P_RATED / T_RATED  # 94.29 rad/s
W_MAX = 6000 * math.pi / 30  # 6000 rpm
K_SIZED, R_SIZED = 1.6, 0.0766
# The Battery FMU's lowest terminal voltage: 38 modules at SOC 0.3 (7.587 V) less 80 A x 38 x 0.030 Ohm
U_MIN = 38 * 7.587 - 80 * 38 * 0.030  # 197.1 V


@pytest.fixture
def em(make_slave):
    """An initialized instance: the Appendix A machine (with `start_values` on top), or the
    FMU's defaults with `sized=True`."""
    def make(start_values=None, instance_name="em", logging_on=False, sized=False):
        s = make_slave(NAME, instance_name, logging_on=logging_on)
        s.init({**({} if sized else APPENDIX_A), **(start_values or {})})
        return s
    return make


def run(s, inputs, h, n, t0=0.0, names=("i_em",)):
    """Holds `inputs`, steps n times by h; returns times and the named outputs after each step."""
    s.set(inputs)
    t, rows = [], []
    for k in range(n):
        s.fmu.doStep(t0 + k * h, h)
        t.append(t0 + (k + 1) * h)
        rows.append([s.get(v) for v in names])
    return np.array(t), np.array(rows, dtype=float)


def limited(s):
    """The Boolean output current_limited (fmpy returns FMI Booleans as integers)."""
    return bool(s.get("current_limited"))


def free_current(i0, u, omega, t):
    """Closed form of eq. 2.15 for a constant voltage u and speed omega."""
    i_ss = (u - K * omega) / R
    return i_ss + (i0 - i_ss) * np.exp(-np.asarray(t) / TAU)


def test_appendix_a_start_values_are_the_thesis_values(em):
    s = em()
    assert s.get("R_em") == R and s.get("L_em") == L
    assert s.get("k_em") == K
    assert s.get("u_batt") == U_BATT
    # no field weakening, no ratings: the limits are the 80/50 A at every speed
    for w in (0.0, 300.0, 1000.0):
        s.set({"omega_em": w})
        assert s.get("k_eff") == K
        assert (s.get("i_limit_motor"), s.get("i_limit_generator")) == (I_MOT, I_GEN)
        assert not s.get("over_speed")


def test_defaults_are_the_sized_parallel_em(em):
    s = em(sized=True)
    got = {n: s.get(n) for n in ("R_em", "L_em", "k_em", "I_motor_max", "I_generator_max",
                                 "omega_base", "T_max", "P_max", "omega_max", "i_em_init")}
    assert got == {"R_em": R_SIZED, "L_em": 0.00099, "k_em": K_SIZED, "I_motor_max": 220.0,
                   "I_generator_max": 220.0, "omega_base": pytest.approx(W_BASE, rel=1e-15), "T_max": T_RATED,
                   "P_max": P_RATED, "omega_max": pytest.approx(W_MAX, rel=1e-15), "i_em_init": 0.0}
    # the rated point: 90 % efficient, and the full-torque voltage within the battery's lowest
    i_t = T_RATED / K_SIZED
    assert P_RATED / (P_RATED + R_SIZED * i_t ** 2) == pytest.approx(0.90, abs=1e-3)
    assert K_SIZED * W_BASE + R_SIZED * i_t < 0.86 * U_MIN
    assert s.get("L_em") / s.get("R_em") == pytest.approx(TAU, rel=0.01)  # Appendix A's L/R kept


@pytest.mark.parametrize("s_em, omega", [(0.6, 300.0), (0.2, 0.0), (0.4, 300.0), (0.9, 500.0), (-0.3, -150.0)])
def test_steady_state_torque_is_k_times_u_minus_k_omega_over_r(em, s_em, omega):
    s = em()
    u = s_em * U_BATT
    expected_i = (u - K * omega) / R
    assert -I_GEN < expected_i < I_MOT  # an operating point inside the limits
    _, y = run(s, {"S_em": s_em, "u_batt": U_BATT, "omega_em": omega}, 1e-3, 500, names=("T_em", "i_em"))
    expected_t = K * (u - K * omega) / R  # after 500 ms = 39 time constants
    assert y[-1, 0] == pytest.approx(expected_t, rel=1e-9, abs=1e-9)
    assert y[-1, 1] == pytest.approx(expected_i, rel=1e-9, abs=1e-9)
    print(f"S {s_em}, w {omega}: T = {y[-1, 0]:.12g} N.m, k(U - k w)/R = {expected_t:.12g} N.m, "
          f"error {y[-1, 0] - expected_t:.2e}")
    assert not limited(s)
    assert s.get("u_em") == pytest.approx(u)
    assert s.get("back_emf") == pytest.approx(K * omega)


def test_electrical_time_constant_from_the_step_response(em):
    s = em()
    h = 1e-4
    t, y = run(s, {"S_em": 0.1, "u_batt": U_BATT, "omega_em": 0.0}, h, 2000)
    i = y[:, 0]
    i_final = i[-1]  # 0.2 s = 15.5 time constants: the step response has settled
    assert i_final == pytest.approx(0.1 * U_BATT / R, rel=1e-6)
    # the 63.2 % point, by linear interpolation between the communication points
    target = (1 - math.exp(-1)) * i_final
    k = int(np.argmax(i >= target))
    t63 = t[k - 1] + (target - i[k - 1]) / (i[k] - i[k - 1]) * h
    assert t63 == pytest.approx(0.0091 / 0.7050, rel=1e-3)
    # and the whole response is the exponential of eq. 2.15
    np.testing.assert_allclose(i, free_current(0.0, 0.1 * U_BATT, 0.0, t), rtol=1e-9, atol=1e-9)
    print(f"time constant from the 63.2 % point: {t63 * 1e3:.6f} ms (L/R = {TAU * 1e3:.6f} ms, "
          f"relative difference {t63 / TAU - 1:.1e})")


def energy_residual(s, e_mag0=0.0):
    e_el, e_mech, e_loss, e_mag = (s.get(n) for n in ("E_electric", "E_mechanical", "E_loss", "E_magnetic"))
    residual = e_el - e_mech - e_loss - (e_mag - e_mag0)
    throughput = abs(e_el) + abs(e_mech) + e_loss
    return residual, throughput


# A driving-like profile: (duration, S_em, omega_em), with motoring, limiting at both limits,
# regeneration and coasting.
PROFILE = [(0.3, 1.0, 0.0), (0.3, 1.0, 150.0), (0.4, 0.6, 300.0), (0.3, 0.3, 400.0),
           (0.3, 0.0, 500.0), (0.2, -0.5, 100.0), (0.2, 0.5, 250.0)]


@pytest.mark.parametrize("h", [1e-3, 0.1])
def test_energy_balance_closes(em, h):
    s = em()
    t = 0.0
    limited_seen = set()
    for duration, s_em, omega in PROFILE:
        n = int(round(duration / h))
        s.set({"S_em": s_em, "omega_em": omega})
        for _ in range(n):
            s.fmu.doStep(t, h)
            t += h
            limited_seen.add(limited(s))
            # the ideal chopper: what the battery delivers is what the machine takes
            assert s.get("p_electric") == pytest.approx(U_BATT * s.get("i_batt"), rel=1e-12, abs=1e-9)
            assert s.get("p_electric") == pytest.approx(s.get("u_em") * s.get("i_em"), rel=1e-12, abs=1e-9)
    assert limited_seen == {True, False}
    residual, throughput = energy_residual(s)
    assert throughput > 5e3  # the run moved energy through the machine
    assert abs(residual) < 1e-3 * throughput  # 0.1 % of the throughput
    assert abs(residual) < 1e-10 * throughput  # the closed form is exact up to rounding
    print(f"h = {h}: energy-balance residual {residual:.3e} J of {throughput:.1f} J "
          f"({residual / throughput:.1e})")


def test_energies_match_the_closed_form(em):
    # One step of 0.1 s from rest: i(t) = i_ss (1 - e^{-t/tau}) integrated analytically here.
    s_em, omega, T = 0.5, 200.0, 0.1
    s = em()
    run(s, {"S_em": s_em, "omega_em": omega}, T, 1)
    u = s_em * U_BATT
    i_ss = (u - K * omega) / R
    e = math.exp(-T / TAU)
    int_i = i_ss * (T - TAU * (1 - e))
    int_i2 = i_ss ** 2 * (T - 2 * TAU * (1 - e) + TAU / 2 * (1 - e * e))
    assert s.get("E_electric") == pytest.approx(u * int_i, rel=1e-12)
    assert s.get("E_mechanical") == pytest.approx(K * omega * int_i, rel=1e-12)
    assert s.get("E_loss") == pytest.approx(R * int_i2, rel=1e-12)
    assert s.get("E_magnetic") == pytest.approx(0.5 * L * (i_ss * (1 - e)) ** 2, rel=1e-12)


def test_one_large_step_equals_many_small_ones(em):
    inputs = {"S_em": 0.5, "omega_em": 200.0}
    names = ("i_em", "E_electric", "E_mechanical", "E_loss")
    _, small = run(em(instance_name="small"), inputs, 1e-3, 100, names=names)
    _, big = run(em(instance_name="big"), inputs, 0.1, 1, names=names)
    np.testing.assert_allclose(big[-1], small[-1], rtol=1e-10)


def rk4_reference(profile, h, substeps=2000):
    """Eq. 2.15 integrated here by classical RK4 (no limits: the profile stays inside them)."""
    i, out = 0.0, []
    for s_em, omega in profile:
        u = s_em * U_BATT
        f = lambda x: (u - R * x - K * omega) / L
        dt = h / substeps
        for _ in range(substeps):
            k1 = f(i); k2 = f(i + dt / 2 * k1); k3 = f(i + dt / 2 * k2); k4 = f(i + dt * k3)
            i += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(i)
    return np.array(out)


def test_varying_inputs_follow_an_independent_rk4(em):
    rng = np.random.default_rng(7)
    h = 0.02
    omega = np.linspace(0.0, 500.0, 40)
    # commands with the steady current inside the limits: U between k w - R 40 A and k w + R 60 A
    s_cmd = (K * omega + R * rng.uniform(-40.0, 60.0, omega.size)) / U_BATT
    s_cmd = np.clip(s_cmd, -1, 1)
    profile = list(zip(s_cmd, omega))
    reference = rk4_reference(profile, h)
    s = em()
    got = []
    for k, (s_em, w) in enumerate(profile):
        s.set({"S_em": float(s_em), "omega_em": float(w)})
        s.fmu.doStep(k * h, h)
        got.append(s.get("i_em"))
        assert not limited(s)
    np.testing.assert_allclose(got, reference, rtol=1e-8, atol=1e-8)


def test_motoring_current_limit_is_held_and_flagged(em):
    s = em()
    omega = 100.0
    h = 1e-4
    t, y = run(s, {"S_em": 1.0, "omega_em": omega}, h, 1000, names=("i_em", "u_em", "T_em"))
    i = y[:, 0]
    i_ss = (U_BATT - K * omega) / R  # 326 A unlimited
    t_c = TAU * math.log(i_ss / (i_ss - I_MOT))  # the free response reaches 80 A here
    before = t < t_c - 1e-12
    np.testing.assert_allclose(i[before], free_current(0.0, U_BATT, omega, t[before]), rtol=1e-9)
    assert np.all(i[~before] == I_MOT)  # held exactly, never exceeded
    assert i.max() == I_MOT
    assert limited(s)
    assert s.get("u_em") == pytest.approx(R * I_MOT + K * omega)  # the hold voltage
    assert s.get("T_em") == pytest.approx(K * I_MOT)
    # the battery delivers u_em i_em: less than u_batt * 80 A
    assert s.get("i_batt") == pytest.approx((R * I_MOT + K * omega) * I_MOT / U_BATT)
    print(f"limit reached after {t_c * 1e3:.3f} ms")
    # release: a command whose steady current is inside the limits
    t2, y2 = run(s, {"S_em": 0.3}, 1e-3, 300, t0=0.1, names=("i_em",))
    assert not limited(s)
    expected = (0.3 * U_BATT - K * omega) / R
    assert y2[-1, 0] == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(y2[:, 0], free_current(I_MOT, 0.3 * U_BATT, omega, t2 - 0.1), rtol=1e-9)


def test_generating_current_limit_is_held_and_charges_the_battery(em):
    s = em()
    omega = 400.0
    run(s, {"S_em": 0.2, "omega_em": omega}, 0.01, 20)
    assert s.get("i_em") == -I_GEN
    assert limited(s)
    u_hold = -R * I_GEN + K * omega
    assert s.get("u_em") == pytest.approx(u_hold)
    assert s.get("i_batt") == pytest.approx(u_hold * -I_GEN / U_BATT)
    assert s.get("i_batt") < 0  # charging
    assert s.get("p_electric") < 0 and s.get("p_mechanical") < 0


def test_battery_current_sign_convention(em):
    # motoring: the battery discharges (i_batt > 0), and i_batt = S_em i_em
    s = em(instance_name="motoring")
    run(s, {"S_em": 0.6, "omega_em": 300.0}, 0.01, 50)
    assert s.get("i_em") > 0 and s.get("i_batt") > 0
    assert s.get("i_batt") == pytest.approx(0.6 * s.get("i_em"))
    assert s.get("p_electric") > s.get("p_mechanical") > 0
    # generating (regenerative braking): the battery is charged (i_batt < 0)
    g = em(instance_name="generating")
    run(g, {"S_em": 0.5, "omega_em": 350.0}, 0.01, 50)
    assert g.get("i_em") < 0 and g.get("i_batt") < 0
    assert g.get("i_batt") == pytest.approx(0.5 * g.get("i_em"))
    assert g.get("p_mechanical") < g.get("p_electric") < 0
    assert not limited(g)


def test_efficiency_is_the_operating_point_efficiency_and_never_nan(em):
    s = em()
    assert s.get("efficiency") == 0.0  # at rest: no power, no NaN
    run(s, {"S_em": 0.6, "omega_em": 300.0}, 0.01, 50)
    i, emf = s.get("i_em"), K * 300.0
    assert s.get("efficiency") == pytest.approx(emf * i / (emf * i + R * i * i), rel=1e-12)
    run(s, {"S_em": 0.4}, 0.01, 50, t0=0.5)
    i = s.get("i_em")
    assert i < 0
    assert s.get("efficiency") == pytest.approx((emf * -i - R * i * i) / (emf * -i), rel=1e-12)
    # locked rotor: torque but no shaft power
    run(s, {"S_em": 0.1, "omega_em": 0.0}, 0.01, 50, t0=1.0)
    assert s.get("T_em") > 0 and s.get("efficiency") == 0.0


def test_overspeed_beyond_the_hold_voltage_is_flagged(em, log):
    # k w = 352 V > u_batt + R I_gen = 308.9 V: no voltage the chopper can make holds -50 A;
    # the current goes to (u_batt - k w)/R through the bridge.
    s = em(instance_name="overspeed", logging_on=True)
    s.fmu.setDebugLogging(True, ["logStatusWarning", "logEvents"])
    run(s, {"S_em": 0.0, "omega_em": 800.0}, 0.01, 100)
    assert s.get("i_em") == pytest.approx((U_BATT - K * 800.0) / R, rel=1e-9)
    assert s.get("i_em") < -I_GEN
    assert limited(s)
    assert s.get("u_em") == pytest.approx(U_BATT)
    assert "overspeed" in log.text()


def test_parameters_outside_the_limits_are_refused_by_name(make_slave, log):
    from fmpy.fmi1 import FMICallException
    s = make_slave(NAME, "badinit")
    s.fmu.setupExperiment(startTime=0.0)
    s.set({"i_em_init": 300.0})  # beyond the default 220 A rating
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert "i_em_init" in log.text()


def test_generator_parameters(em):
    # The series generator of 2.3.5: the same FMU, driven by the engine's speed; with the
    # charge limit as its generating limit and a k_em for the engine's speed range.
    s = em({"k_em": 0.7, "I_generator_max": 50.0, "I_motor_max": 20.0})
    omega = 4000 * 2 * math.pi / 60  # ICE at 4000 rpm
    run(s, {"S_em": 0.0, "omega_em": omega}, 0.01, 50)  # the generator asks for full current
    assert s.get("i_em") == -50.0 and limited(s)
    p_el = s.get("p_electric")
    assert p_el == pytest.approx(-(0.7 * omega - R * 50.0) * 50.0)
    assert s.get("p_mechanical") == pytest.approx(-0.7 * omega * 50.0)  # the engine's load
    print(f"generator at 4000 rpm, 50 A: {-p_el / 1e3:.2f} kW into the battery, "
          f"efficiency {s.get('efficiency'):.3f}")


def test_zero_resistance_is_refused_and_a_tiny_inductance_works(make_slave, em, log):
    from fmpy.fmi1 import FMICallException
    s = make_slave(NAME, "r_zero")
    s.fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        s.set({"R_em": 0.0})  # R > 0: eq. 2.15 needs a time constant L/R
    assert "R_em" in log.text()
    # L = 1e-9 H: time constant 1.4 ns, stiff for any explicit method; exact here at 10 ms steps
    t = em({"L_em": 1e-9}, instance_name="l_tiny")
    run(t, {"S_em": 0.6, "omega_em": 300.0}, 0.01, 10)
    assert t.get("i_em") == pytest.approx((0.6 * U_BATT - K * 300.0) / R, rel=1e-12)
    residual, throughput = energy_residual(t)
    assert abs(residual) < 1e-10 * throughput


# ---- field weakening and the ratings, with the FMU's defaults (the sized parallel EM) ----

def envelope(w):
    """The NHW11 MG2's published envelope: 350 N.m to base speed, 33 kW above, 0 above 6000 rpm."""
    if abs(w) > W_MAX:
        return 0.0
    return T_RATED if abs(w) <= W_BASE else P_RATED / abs(w)


@pytest.mark.parametrize("omega", [0.0, 50.0, 94.0, 150.0, 300.0, 525.8, 620.0, 650.0])
def test_torque_speed_envelope_in_steady_state(em, omega):
    # Full command at the battery's lowest voltage, stepped to steady state (0.5 s = 500 L/R).
    s = em(sized=True, instance_name=f"env{omega}")
    _, y = run(s, {"S_em": 1.0, "u_batt": U_MIN, "omega_em": omega}, 0.01, 50, names=("T_em", "i_em"))
    assert y[-1, 0] == pytest.approx(envelope(omega), rel=1e-9, abs=1e-9)
    assert bool(s.get("over_speed")) == (omega > W_MAX)
    k_eff = K_SIZED * min(1.0, W_BASE / omega) if omega > 0 else K_SIZED
    assert s.get("k_eff") == pytest.approx(k_eff, rel=1e-12)
    assert s.get("T_em") == pytest.approx(k_eff * s.get("i_em"), rel=1e-12)
    assert s.get("i_limit_motor") == pytest.approx(envelope(omega) / k_eff, rel=1e-12, abs=1e-12)
    assert limited(s)
    # generating, the mirror image; above 6000 rpm generating stays allowed
    g = em(sized=True, instance_name=f"gen{omega}")
    run(g, {"S_em": -1.0, "u_batt": U_MIN, "omega_em": omega}, 0.01, 50)
    gen = T_RATED if omega <= W_BASE else P_RATED / omega
    assert g.get("T_em") == pytest.approx(-gen, rel=1e-9)
    assert g.get("i_limit_generator") == pytest.approx(gen / k_eff, rel=1e-12)
    print(f"omega {omega:6.1f} rad/s: motoring {y[-1, 0]:7.2f} N.m, generating {g.get('T_em'):7.2f} N.m")


def test_field_weakened_back_emf_is_constant_above_base_speed(em):
    s = em(sized=True)
    for w in (50.0, W_BASE, 150.0, 300.0, 600.0):
        s.set({"omega_em": w})
        assert s.get("back_emf") == pytest.approx(K_SIZED * min(w, W_BASE), rel=1e-12)
        assert s.get("k_eff") * w == pytest.approx(s.get("back_emf"), rel=1e-12)
    # the steady current for one voltage is the same at every speed above base: constant power
    u = K_SIZED * W_BASE + R_SIZED * 100.0
    for w in (150.0, 300.0, 600.0):
        t = em(sized=True, instance_name=f"fw{w}")
        run(t, {"S_em": u / U_BATT, "omega_em": w}, 0.01, 50)
        assert t.get("i_em") == pytest.approx(100.0, rel=1e-9)
        assert t.get("p_mechanical") == pytest.approx(K_SIZED * W_BASE * 100.0, rel=1e-9)


def test_limits_and_k_eff_follow_the_speed_without_a_step(em):
    # k_eff and the limits depend on omega_em directly (declared in ModelStructure)
    s = em(sized=True)
    s.set({"omega_em": 200.0})
    assert s.get("i_limit_motor") == pytest.approx(P_RATED / (K_SIZED * W_BASE), rel=1e-12)
    s.set({"omega_em": 700.0})
    assert s.get("i_limit_motor") == 0.0 and s.get("over_speed")
    assert s.get("i_limit_generator") == pytest.approx(P_RATED / (K_SIZED * W_BASE), rel=1e-12)
    s.set({"omega_em": -700.0})
    assert s.get("i_limit_generator") == 0.0 and s.get("i_limit_motor") > 0


# Crosses the base speed, both limits, the power limit, 6000 rpm with a motoring current, and
# generation: (duration, S_em, omega_em)
SIZED_PROFILE = [(0.3, 1.0, 0.0), (0.3, 1.0, 80.0), (0.3, 1.0, 200.0), (0.3, 0.7, 450.0), (0.2, 1.0, 700.0),
                 (0.2, -1.0, 700.0), (0.3, 0.64, 300.0), (0.3, -0.6, 60.0)]


@pytest.mark.parametrize("h", [1e-3, 0.1])
def test_energy_balance_closes_with_field_weakening_and_ratings(em, log, h):
    s = em(sized=True, logging_on=True)
    s.fmu.setDebugLogging(True, ["logEvents"])
    t = 0.0
    seen = set()
    for duration, s_em, omega in SIZED_PROFILE:
        s.set({"S_em": s_em, "u_batt": 250.0, "omega_em": omega})
        for _ in range(int(round(duration / h))):
            s.fmu.doStep(t, h)
            t += h
            seen.add((limited(s), bool(s.get("over_speed"))))
            assert s.get("p_electric") == pytest.approx(250.0 * s.get("i_batt"), rel=1e-12, abs=1e-9)
    assert {(True, False), (True, True), (False, False)} <= seen
    residual, throughput = energy_residual(s)
    assert throughput > 5e4
    assert abs(residual) < 1e-10 * throughput
    assert "over_speed engaged" in log.text()
    print(f"h = {h}: energy-balance residual {residual:.3e} J of {throughput:.1f} J ({residual / throughput:.1e})")


def test_sized_series_generator_takes_the_genset_power(em):
    # The series generator set (ElectricMachineParameters::series_generator): 110 N.m to its
    # 25 kW corner, 36 kW (240 A) above, k 0.66, R 0.1 Ohm. At the genset's 12 kW point (1260 rpm, 91 N.m) it holds the
    # commanded current with the chopper, at the lowest battery voltage.
    gen = {"R_em": 0.1, "L_em": 0.00129, "k_em": 0.66, "I_motor_max": 240.0,
           "I_generator_max": 240.0, "omega_base": 25e3 / 110, "T_max": 110.0, "P_max": 36e3,
           "omega_max": W_MAX}
    s = em(gen, instance_name="gen")
    w = 1260 * math.pi / 30
    torque = 12e3 / w
    i = -torque / 0.66
    u = 0.66 * w + 0.1 * i
    run(s, {"S_em": u / U_MIN, "u_batt": U_MIN, "omega_em": w}, 0.01, 50)
    assert s.get("T_em") == pytest.approx(-torque, rel=1e-9)
    assert not limited(s)
    assert s.get("efficiency") == pytest.approx((12e3 - 0.1 * i * i) / 12e3, rel=1e-9)
    # with field weakening its back-EMF stays at 0.66 x 227 = 150 V, below the battery, up to 6000 rpm
    s.set({"omega_em": W_MAX})
    assert s.get("back_emf") == pytest.approx(0.66 * 25e3 / 110, rel=1e-12) and s.get("back_emf") < U_MIN
