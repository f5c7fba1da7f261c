"""Input scenarios that make every FMU's outputs move, for the generic FMI tests.

Each scenario gives start values, a start time, a communication step, a number of steps and the
inputs as a function of time (set before every doStep): ramps, steps and a cycle segment, so that
a restore that does nothing, an instance that shares state with another, or a reset that keeps
something cannot pass unseen.
"""
import math
from dataclasses import dataclass, field
from typing import Callable, Dict


@dataclass
class Scenario:
    start_values: Dict[str, object]
    inputs: Callable[[float], Dict[str, object]]
    t0: float
    step: float
    n_steps: int
    # outputs that legitimately differ between identical runs (wall-clock time)
    nondeterministic: tuple = field(default_factory=tuple)
    # inputs held at these values where a step is split into sub-steps with the inputs held
    # (an input whose meaning is tied to the step start, e.g. the EM's u_batt with r_source)
    split_overrides: Dict[str, object] = field(default_factory=dict)

    def signal(self, md):
        """The communication times and the inputs at each as fmpy's `simulate_fmu` takes them
        (a structured array: `time`, then each input in the type the model description `md`
        gives it)."""
        import numpy as np
        types = {v.name: v.type for v in md.modelVariables}
        times = [self.t0 + k * self.step for k in range(self.n_steps + 1)]
        rows = [self.inputs(t) for t in times]
        keys = list(rows[0])
        dtypes = {"Real": np.float64, "Boolean": np.bool_, "Integer": np.int32}
        signal = np.array([tuple([t] + [r[k] for k in keys]) for t, r in zip(times, rows)],
                          dtype=[("time", np.float64)] + [(k, dtypes[types[k]]) for k in keys])
        return times, signal


def _battery(t):
    # discharge, then a charge step, with a ripple on the second current
    return {"i_batt": 60.0 if t < 10.0 else -40.0, "i_aux": 5.0 * math.sin(0.7 * t)}


def _electric_machine(t):
    # a duty ramp, a speed ramp, a step to generating at 0.12 s, a sagging battery voltage
    # above the base speed (field weakening), the duty near the back-EMF's so that the current
    # moves within its limits, then a step to generating
    return {"S_em": 0.56 + 0.03 * math.sin(60.0 * t) if t < 0.12 else 0.53,
            "omega_em": 120.0 + 500.0 * t, "u_batt": 273.6 - 50.0 * t, "r_source": 0.5}


def _driveline(t):
    # parallel car launched on the slipping ICE clutch, CVT ratio ramp, EM clutch opening and
    # closing again, a grade, then braking
    return {"T_ice": 80.0, "T_em": 120.0 if t < 1.2 else 20.0, "G_ice": 2.5 - 0.4 * t,
            "clutch_ice": t >= 0.2, "clutch_ice_engagement": 0.25 + 0.1 * t,
            "clutch_em": not (1.2 <= t < 1.5),
            "road_grade": 0.03, "S_brake": 0.0 if t < 1.6 else 0.2}


def _engine(t):
    # a throttle step and a speed ramp: the manifold, the fuel film and the lambda loop move
    return {"S_ice": 0.2 if t < 0.1 else 0.6, "omega_ice": 150.0 + 400.0 * t, "engine_on": True}


def _controller(t):
    # NEDC's first acceleration (11-15 s to 15 km/h); the car follows a little behind
    v = max(0.0, min(15.0 / 3.6, (t - 11.5) * 15.0 / 3.6 / 4.0))
    w = v / 0.3
    return {"v_vehicle": v, "omega_wheel": w, "omega_final": w, "omega_em": 2.0 * 4.056 * w,
            "omega_ice": 83.8 + 20.0 * (t - 8.0), "SOC": 0.6 - 0.002 * (t - 8.0),
            "P_ice": 2000.0 * (t - 8.0), "u_batt": 270.0, "i_gen": 0.0}


SCENARIOS = {
    "Battery": Scenario({}, _battery, 0.0, 1.0, 20),
    # u_batt is the pack's voltage at the step start's current when r_source > 0: a master that
    # splits a step updates it, so the split comparison uses an ideal source
    "ElectricMachine": Scenario({}, _electric_machine, 0.0, 0.005, 40, split_overrides={"r_source": 0.0}),
    "Driveline": Scenario({"omega_ice_init": 150.0, "v_init": 2.0, "clutch_ice": False}, _driveline, 0.0, 0.05, 40),
    "Engine": Scenario({}, _engine, 0.0, 0.01, 40),
    "Controller": Scenario({"strategy": "ecms"}, _controller, 8.0, 0.2, 40,
                           nondeterministic=("split_solve_time",)),
}
