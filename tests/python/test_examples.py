"""The user FMUs of examples/ (each its own crate on fmi-glue by path), packaged by build-fmu as
a user runs it, validated by fmpy and simulated by fmpy's simulate_fmu against references
computed here: the mass-spring-damper against the closed form of its free and step responses
and against the exact zero-order-hold discretization of m x'' + d x' + k x = F; the PI
controller against its discrete law (limits, anti-windup, mode, enable) evaluated step by step."""
import math
import pathlib

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from test_export_any_crate import ROOT, build_fmu, user_copy


@pytest.fixture(scope="module")
def packaged(tmp_path_factory):
    """name -> the .fmu build-fmu wrote for examples/<name> (each packaged once)."""
    out = tmp_path_factory.mktemp("examples")
    cache = {}

    def get(name, model):
        if name not in cache:
            r = build_fmu(ROOT / "examples" / name / "Cargo.toml", out)
            assert r.returncode == 0, r.stderr[-3000:]
            cache[name] = out / f"{model}.fmu"
        return cache[name]

    return get


def msd(packaged):
    return packaged("mass-spring-damper", "MassSpringDamper")


def pi(packaged):
    return packaged("pi-controller", "PiController")


@pytest.mark.parametrize("which", [msd, pi])
def test_fmpy_validates_the_example(packaged, which):
    assert validate_fmu(str(which(packaged))) == []


def test_the_mass_spring_damper_declares_its_interface(packaged):
    md = read_model_description(str(msd(packaged)))
    v = {x.name: x for x in md.modelVariables}
    assert [(n, v[n].causality, v[n].unit) for n in ["m", "k", "d", "F", "x", "v", "a"]] == [
        ("m", "parameter", "kg"), ("k", "parameter", "N/m"), ("d", "parameter", "N.s/m"),
        ("F", "input", "N"), ("x", "output", "m"), ("v", "output", "m/s"), ("a", "output", "m/s2")]
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert deps == {"x": [], "v": [], "a": ["F"]}


M, K, D, X0 = 1.0, 4.0, 0.4, 0.1


def underdamped(t, x0, v0, f):
    """m x'' + d x' + k x = f (constant), x(0) = x0, x'(0) = v0, d^2 < 4 k m: x, v, a."""
    w0 = math.sqrt(K / M)
    zeta = D / (2 * math.sqrt(K * M))
    wd = w0 * math.sqrt(1 - zeta**2)
    xs = f / K
    c1, c2 = x0 - xs, (v0 + zeta * w0 * (x0 - xs)) / wd
    env = np.exp(-zeta * w0 * t)
    x = xs + env * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))
    v = env * ((c2 * wd - zeta * w0 * c1) * np.cos(wd * t) - (c1 * wd + zeta * w0 * c2) * np.sin(wd * t))
    return x, v, (f - K * x - D * v) / M


@pytest.mark.parametrize("x0, force", [(X0, 0.0), (0.0, 1.0)], ids=["free", "step"])
def test_the_mass_spring_damper_follows_the_closed_form(packaged, x0, force):
    """Free response from x0 = 0.1 m and the response to a 1 N step from rest, 10 s (about
    three periods, zeta = 0.1): x, v, a within 1e-9 of the closed form."""
    inputs = np.array([(0.0, force), (10.0, force)], dtype=[("time", float), ("F", float)])
    r = simulate_fmu(str(msd(packaged)), stop_time=10.0, output_interval=0.01, input=inputs,
                     start_values={"x0": x0})
    x, v, a = underdamped(r["time"], x0, 0.0, force)
    assert len(r) == 1001
    for name, ref in [("x", x), ("v", v), ("a", a)]:
        assert np.max(np.abs(r[name] - ref)) <= 1e-9, name
    assert np.ptp(r["x"]) > 0.1, "it moves"


def test_the_mass_spring_damper_is_the_exact_zero_order_hold_discretization(packaged):
    """A force F(t) = sin(1.3 t) N held over each 0.05 s step (as the FMU holds its input):
    the states equal those of x[k+1] = Phi x[k] + Gamma F[k], Phi = exp(A h), computed here by
    eigendecomposition of A = [[0, 1], [-k/m, -d/m]], within 1e-9."""
    h = 0.05
    t = np.arange(0, 201) * h
    f = np.sin(1.3 * t)
    inputs = np.array(list(zip(t, f)), dtype=[("time", float), ("F", float)])
    r = simulate_fmu(str(msd(packaged)), stop_time=10.0, output_interval=h, input=inputs)
    a = np.array([[0.0, 1.0], [-K / M, -D / M]])
    lam, vec = np.linalg.eig(a)
    phi = (vec @ np.diag(np.exp(lam * h)) @ np.linalg.inv(vec)).real
    gamma = np.linalg.solve(a, (phi - np.eye(2)) @ np.array([0.0, 1.0 / M]))
    s = np.array([X0, 0.0])
    ref = [s]
    for fk in f[:-1]:
        s = phi @ s + gamma * fk
        ref.append(s)
    ref = np.array(ref)
    assert np.max(np.abs(r["x"] - ref[:, 0])) <= 1e-9
    assert np.max(np.abs(r["v"] - ref[:, 1])) <= 1e-9


def test_the_pi_controller_declares_its_interface(packaged):
    """An Integer mode with its range, a Boolean enable, u depending on every input, and the
    integral as a local (fmi_glue::decl's local(), added for it)."""
    md = read_model_description(str(pi(packaged)))
    v = {x.name: x for x in md.modelVariables}
    assert (v["mode"].type, v["mode"].causality, v["mode"].min, v["mode"].max, v["mode"].start) == ("Integer", "input", "0", "2", "2")
    assert (v["enable"].type, v["enable"].causality, v["enable"].start) == ("Boolean", "input", "true")
    assert (v["I"].causality, v["I"].variability, v["I"].initial) == ("local", "discrete", "calculated")
    deps = {o.variable.name: sorted(d.name for d in o.dependencies) for o in md.outputs}
    assert deps == {"u": ["enable", "mode", "r", "y"]}


KP, KI, U_MIN, U_MAX, H = 0.5, 1.0, -1.0, 1.0, 0.1


def pi_law(r, y, mode, enable):
    """The discrete PI law at the communication points t_k = k h, the inputs of t_k held over
    [t_k, t_k+1): e = r - y; u = clamp(Kp e + I) (mode 2), clamp(Kp e) (mode 1), 0 (mode 0);
    while disabled u holds and I is frozen; I integrates Ki h e in mode 2 unless u is at a
    limit and e pushes it further (anti-windup), and is 0 in modes 0 and 1. Returns the u and
    I an importer reads at each t_k after the step that ends there (at t_0: after
    initialization)."""
    integral, u = 0.0, 0.0
    us, integrals = [], []

    def output(k):
        e = r[k] - y[k]
        unlimited = {2: KP * e + integral, 1: KP * e, 0: 0.0}[mode[k]]
        return unlimited, min(max(unlimited, U_MIN), U_MAX)

    u = output(0)[1] if enable[0] else 0.0
    us.append(u), integrals.append(integral)
    for k in range(len(r) - 1):
        e = r[k] - y[k]
        unlimited, _ = output(k)
        if enable[k] and mode[k] != 2:
            integral = 0.0
        elif enable[k] and not (unlimited >= U_MAX and e > 0 or unlimited <= U_MIN and e < 0):
            integral += KI * H * e
        if enable[k]:
            u = output(k)[1]
        us.append(u), integrals.append(integral)
    return np.array(us), np.array(integrals)


def test_the_pi_controller_follows_its_discrete_law(packaged):
    """10 s at h = 0.1 s: a setpoint step 1 -> -0.8 at 5 s against a sinusoidal measurement,
    mode 2 except proportional-only over [2, 3) s and off over [3.5, 4) s, disabled over
    [6, 7) s. u and I equal the law computed here within 1e-12; the anti-windup and each
    input are exercised (asserted below, so that the signals cannot go slack)."""
    t = np.arange(0, 101) * H
    r = np.where(t < 5 - 1e-9, 1.0, -0.8)
    y = 0.3 * np.sin(0.7 * t)
    mode = np.where((t > 2 - 1e-9) & (t < 3 - 1e-9), 1, np.where((t > 3.5 - 1e-9) & (t < 4 - 1e-9), 0, 2))
    enable = ~((t > 6 - 1e-9) & (t < 7 - 1e-9))
    inputs = np.array(list(zip(t, r, y, mode, enable)),
                      dtype=[("time", float), ("r", float), ("y", float), ("mode", np.int32), ("enable", np.bool_)])
    res = simulate_fmu(str(pi(packaged)), stop_time=10.0, output_interval=H, input=inputs, output=["u", "I"])
    u, integral = pi_law(r, y, mode, enable)
    assert len(res) == len(t)
    assert np.max(np.abs(res["u"] - u)) <= 1e-12
    assert np.max(np.abs(res["I"] - integral)) <= 1e-12
    # the signals exercise every branch: saturation at both limits with the integral frozen,
    # u = 0 while off, u held while disabled
    assert np.isclose(u, U_MAX).sum() >= 5 and np.isclose(u, U_MIN).sum() >= 5
    assert np.all(res["u"][(t > 3.55) & (t < 4.05)] == 0.0)
    held = (t > 6.05) & (t < 7.05)
    assert np.all(res["u"][held] == res["u"][held][0]) and np.ptp(res["I"][held]) == 0.0
    windup_free = integral.max()
    assert windup_free < U_MAX, "without the anti-windup I would grow past u_max"


def test_an_fmu_whose_state_loses_a_variable_is_not_packaged(tmp_path):
    """The generic FMI checks build-fmu runs on every FMU it packages: the PI controller with
    its mode left out of the serialized FMU state (one serde attribute) builds but is refused,
    the error naming the check, the calls and the variable; nothing is written. With
    --no-check it is packaged."""
    manifest = user_copy(tmp_path, ("    mode: i32,", "    #[serde(skip)]\n    mode: i32,"),
                         example=ROOT / "examples" / "pi-controller")
    # another package name: two packages of one name in one target folder share one library file
    manifest.write_text(manifest.read_text().replace('name = "pi-controller"', 'name = "pi-controller-broken"'))
    r = build_fmu(manifest, tmp_path / "out")
    assert r.returncode != 0
    assert "1 of the 5 generic FMI checks failed" in r.stderr, r.stderr[-3000:]
    assert ("state round trip: after fmi2SerializeFMUstate, fmi2DeSerializeFMUstate and fmi2SetFMUstate "
            "into another instance, 'mode' is 0 instead of 2") in r.stderr, r.stderr[-3000:]
    assert not (tmp_path / "out").exists()
    r = build_fmu(manifest, tmp_path / "out", "--no-check")
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "out" / "PiController.fmu").is_file()


@pytest.mark.parametrize("body, options, message", [
    ("std::process::abort();", [], "the FMU crashed in the check 'state round trip' (signal 6)"),
    ("loop { std::hint::spin_loop() }", ["--check-timeout", "2"],
     "the check 'state round trip' did not finish within 2 s (--check-timeout)"),
], ids=["abort", "hang"])
def test_an_fmu_that_crashes_or_hangs_in_a_check_is_an_error_naming_it(tmp_path, body, options, message):
    """The checks run in a child process: a do_step that aborts the process or never returns
    (the first check that steps is the state round trip) is an error naming the check, and
    build-fmu itself returns, without writing the FMU."""
    manifest = user_copy(tmp_path, ("let [c, g, t_amb, q, t] = self.0;", f"let [c, g, t_amb, q, t] = self.0; {body}"))
    manifest.write_text(manifest.read_text().replace('name = "thermal-mass"', 'name = "thermal-mass-broken"'))
    r = build_fmu(manifest, tmp_path / "out", *options)
    assert r.returncode != 0
    assert message in r.stderr, r.stderr[-3000:]
    assert not (tmp_path / "out").exists()
