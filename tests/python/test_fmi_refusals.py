"""Calls an FMU must refuse, through fmpy on every FMU of the project: a communication step
that cannot advance the time, a non-finite start or stop time, a fixed parameter set after
initialization. Each is fmi2Error with a logged reason under the instance's name; after an
fmi2Error the instance is in the standard's error state (FMI 2.0.2, 2.1.3: "the simulation
cannot be continued with this FMU instance"), and a call refused there says why."""
import pytest

from conftest import FMU_NAMES
from test_fmi_common import ERROR, expect_error

pytestmark = pytest.mark.parametrize("name", FMU_NAMES)


def errors_of(log, instance):
    return [m for n, s, c, m in log.messages if n == instance and s == ERROR]


@pytest.mark.parametrize("t0,h,why", [(1e300, 1.0, "t + h == t"), (1.5e308, 1e308, "not a finite time")])
def test_a_step_that_cannot_advance_the_time_is_refused(name, make_slave, log, t0, h, why):
    s = make_slave(name, "far")
    s.init(start_time=t0)
    expect_error(lambda: s.fmu.doStep(t0, h))
    text = "\n".join(errors_of(log, "far"))
    assert "fmi2DoStep" in text and why in text, log.text()
    # the time did not move: a second try is refused the same way, never accepted
    expect_error(lambda: s.fmu.doStep(t0, h))


@pytest.mark.parametrize("start,stop", [(float("inf"), None), (float("nan"), None), (0.0, float("inf"))])
def test_a_non_finite_start_or_stop_time_is_refused(name, make_slave, log, start, stop):
    s = make_slave(name, "times")
    expect_error(lambda: s.fmu.setupExperiment(startTime=start, stopTime=stop))
    assert any("fmi2SetupExperiment" in m and "finite" in m for m in errors_of(log, "times")), log.text()


def test_a_fixed_parameter_after_initialization_says_so_and_later_calls_say_why(name, make_slave, log):
    s = make_slave(name, "fixed")
    fixed = [v for v in s.md.modelVariables if v.causality == "parameter" and v.variability == "fixed" and v.type == "Real"]
    if not fixed:
        pytest.skip(f"{name} has no fixed Real parameter")
    v = fixed[0]
    s.init()
    expect_error(lambda: s.fmu.setReal([v.valueReference], [float(v.start)]))
    first = f"'{v.name}' is a fixed parameter: it cannot be set after initialization"
    assert errors_of(log, "fixed") == [f"fmi2SetReal: {first}"], log.text()
    expect_error(lambda: s.fmu.doStep(0.0, 0.1))
    later = errors_of(log, "fixed")[-1]
    assert "in error since an earlier call" in later and first in later, later
    assert "Terminated" not in later
    # reset ends the error state: the instance steps again
    s.fmu.reset()
    s.init()
    s.fmu.doStep(0.0, 0.1)
