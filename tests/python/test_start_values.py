"""The start values of the connected inputs are the values their sources give after initialization.

A master need not set any input during initialization, and an input it does not set starts at
its start value (FMI 2.0, 2.2.7); fmpy's SSP master sets none. So that such a master starts
each exported vehicle as `hev run` does (which exchanges the connected values during
initialization), for every connection of the three SSPs the receiving input's start value in
its FMU's model description is compared with what the source outputs at t = 0 in `hev run`.
The mismatches fail when they change the receiver's behaviour: the receiver initialized with
them at their start values (and then driven with every input at the `hev run` values) gives
other outputs, after initialization or over the first 0.1 s, than when it is initialized with
the `hev run` values. The effect of each one alone is printed. The accepted mismatches are
listed below, each with its reason.
"""
import csv
import pathlib

import pytest
from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd, read_ssv

from conftest import Slave
from test_whole_vehicle import hev, ssp_dir  # noqa: F401  (the module-scoped fixture)

STEP, STEPS = 1e-3, 100

# (vehicle, receiving component.input): why a start value that differs from the source's value
# after initialization is accepted. The SSP's resources/parameters.ssv carries every
# connected input's value after initialization except a Boolean false (fmpy.ssp sets a Boolean
# from an .ssv as `value != 0.0` on its text: always true), so a vehicle-dependent start value
# is accepted only when that set carries the value (checked below).
CARRIED = "the value differs between the vehicles (one FMU serves all three): the SSP's parameter set carries it"
ACCEPTED = {
    # the conventional car starts with its engine idling (thesis 3.2: the reference car), the
    # hybrids with it at rest and off (3.3, 3.4): the start values are the hybrids'
    ("conventional", "controller.omega_ice"): CARRIED,
    ("conventional", "controller.P_ice"): CARRIED,
    ("conventional", "engine.S_ice"): CARRIED,
    ("conventional", "engine.omega_ice"): CARRIED,
}


def vehicle_data(ssp):
    """The SSD's components {name: FMU name}, its connections, the parameter set {name: value}."""
    ssd = read_ssd(str(ssp))
    components = {c.name: pathlib.Path(c.source).stem for c in ssd.system.elements}
    connections = [(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections]
    parameters = {p.name: p.value for p in read_ssv(str(ssp), resource="resources/parameters.ssv").parameters}
    return components, connections, parameters


def hev_initial_values(ssp, out):
    """Every recorded variable of `hev run` at t = 0, after its initialization exchange."""
    hev("run", ssp, "--stop", STEP, "--step", STEP, "--output-interval", STEP, "--ordering", "jacobi", "--out", out)
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    assert float(rows[1][0]) == 0.0
    return dict(zip(rows[0], rows[1]))


def typed(var, text):
    """A value (a start value, an .ssv's or results.csv's text) as the variable's type."""
    text = str(text)
    if var.type == "Real":
        return float(text)
    if var.type == "Boolean":
        return text.strip().lower() in ("true", "1", "1.0")
    return int(float(text))


def run(extracted, log, fmu, parameters, inputs, left_out):
    """The receiver's outputs after initialization and after each of STEPS steps, its inputs
    at `inputs` throughout except those in `left_out` at their start values during
    initialization."""
    s = Slave(extracted(fmu), "receiver", log)
    try:
        s.init({**parameters, **{n: v for n, v in inputs.items() if n not in left_out}})
        rows = [s.outputs()]
        s.set(inputs)
        for k in range(STEPS):
            s.fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
            rows.append(s.outputs())
        return rows
    finally:
        s.free()


def first_difference(a, b):
    for k, (ra, rb) in enumerate(zip(a, b)):
        for name, x in ra.items():
            y = rb[name]
            if isinstance(x, float) and abs(x - y) <= 1e-12 * max(1.0, abs(x), abs(y)):
                continue
            if x != y:
                return f"{name} at {'initialization' if k == 0 else f't = {k * STEP:.3f} s'}: {x} against {y}"
    return None


@pytest.mark.parametrize("vehicle", ["parallel", "series", "conventional"])
def test_connected_inputs_start_as_their_sources_after_initialization(ssp_dir, tmp_path, extracted, log, vehicle):  # noqa: F811
    ssp = ssp_dir / f"{vehicle}.ssp"
    components, connections, ssv = vehicle_data(ssp)
    t0 = hev_initial_values(ssp, tmp_path)
    connected = {f"{e}.{i}" for _, _, e, i in connections}
    problems, mismatched = [], set()
    for component, fmu in components.items():
        md_vars = {v.name: v for v in read_model_description(str(extracted(fmu))).modelVariables}
        mine = [(s, o, i) for s, o, e, i in connections if e == component]
        parameters = {n[len(component) + 1:]: typed(md_vars[n[len(component) + 1:]], v) for n, v in ssv.items()
                      if n.startswith(component + ".") and n not in connected}
        inputs = {i: typed(md_vars[i], t0[f"{s}.{o}"]) for s, o, i in mine}
        starts = {i: typed(md_vars[i], md_vars[i].start) for _, _, i in mine}
        source = {i: f"{s}.{o}" for s, o, i in mine}
        differ = [i for i in inputs if starts[i] != inputs[i]]
        mismatched.update((vehicle, f"{component}.{i}") for i in differ)
        for i in differ:
            if ACCEPTED.get((vehicle, f"{component}.{i}")) == CARRIED:
                # what an importer that applies the SSP's parameter set starts from
                assert typed(md_vars[i], ssv[f"{component}.{i}"]) == pytest.approx(inputs[i], rel=1e-12), (component, i)
        # a master that sets no input during initialization: the mismatched inputs not accepted
        # at their start values, against every input at the value `hev run` exchanges
        left_out = [i for i in differ if (vehicle, f"{component}.{i}") not in ACCEPTED]
        if not left_out:
            continue
        reference = run(extracted, log, fmu, parameters, inputs, [])
        change = first_difference(run(extracted, log, fmu, parameters, inputs, left_out), reference)
        for i in left_out:
            alone = first_difference(run(extracted, log, fmu, parameters, inputs, [i]), reference)
            print(f"{vehicle}: {component}.{i} starts at {starts[i]}, {source[i]} gives {inputs[i]}: "
                  f"{alone or 'the same behaviour'}")
        if change is not None:
            problems.append(f"{component}: the inputs {', '.join(f'{i} (start {starts[i]}, {source[i]} gives {inputs[i]})' for i in left_out)} "
                            f"at their start values during initialization change {component}: {change}")
    stale = [k for k in ACCEPTED if k[0] == vehicle and k not in mismatched]
    assert not stale, f"accepted mismatches that are none (remove them from ACCEPTED): {stale}"
    assert not problems, "\n".join(problems)
