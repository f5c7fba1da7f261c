"""The mixed parallel strategy as thesis 3.3.2 describes it, against the excluding one (3.3.1),
on the whole cycles, co-simulated (1 ms, the sized machines).

"The excluding strategy is used for low speeds, and the electric machine provides peak power at
accelerations and high speeds ... the EM power increased at the end of the cycle" (NEDC's
extra-urban part, after 800 s), and the fuel is lower. The fuel figures compared are SOC-balanced
as SAE J1711 does it: the least-squares line of fuel over SOC change through three runs started
at SOC 0.45, 0.6 and 0.75, read at zero change (computed here with numpy, independently of
`hev reproduce`). Measured (main, 2026-12-23): NEDC 0.381 mixed against 0.394 excluding l/10 km,
WLTC3b 0.446 against 0.452. (US06: test_trace_following.py, mixed within 3.27 km/h of the trace
outside the seconds beyond the car, as before the change.)
"""
import csv
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

from conftest import FMU_DIR
from test_whole_vehicle import hev

SOC_INIT = (0.45, 0.6, 0.75)


def simulate(out, strategy, cycle, soc, interval):
    hev("simulate", "--vehicle", "parallel", "--strategy", strategy, "--cycle", cycle, "--no-plots",
        "--output-interval", interval, "--fmu-dir", FMU_DIR, "--out", out, "--set", f"battery.SOC_init={soc}")
    with open(out / "summary.csv") as f:
        return next(csv.DictReader(f))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every (strategy, cycle, SOC_init) run of the module, two at a time."""
    base = tmp_path_factory.mktemp("mixed")
    keys = [(st, cy, soc) for st in ("excluding", "mixed") for cy in ("NEDC", "WLTC3b") for soc in SOC_INIT]

    def one(key):
        st, cy, soc = key
        out = base / f"{st}_{cy}_{soc}"
        # NEDC from 0.6 recorded every 0.1 s for the energies after 800 s
        return key, (out, simulate(out, st, cy, soc, 0.1 if (cy, soc) == ("NEDC", 0.6) else 1.0))

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(one, keys))


def balanced(runs, strategy, cycle):
    """The J1711 figure and the three runs' SOC changes."""
    d_soc = np.array([float(runs[(strategy, cycle, s)][1]["soc_end"]) - float(runs[(strategy, cycle, s)][1]["soc_start"]) for s in SOC_INIT])
    fuel = np.array([float(runs[(strategy, cycle, s)][1]["fuel_l_per_10km"]) for s in SOC_INIT])
    slope, intercept = np.polyfit(d_soc, fuel, 1)
    return intercept, d_soc


def after_800_s(out):
    r = pd.read_csv(out / "results.csv")
    late = r[r["time"] > 800.0]
    dt = late["time"].diff().fillna(0.0)
    both = dt[late["controller.mode"] == 3].sum()
    em_motoring = (late["em.p_mechanical"].clip(lower=0.0) * dt).sum()
    return both, em_motoring


def test_mixed_assists_in_the_extra_urban_part_of_nedc(runs):
    """After 800 s (NEDC's extra-urban part) the mixed car has both sources propelling for at
    least 10 s and its EM motors with more energy than the excluding car's."""
    both_m, em_m = after_800_s(runs[("mixed", "NEDC", 0.6)][0])
    both_e, em_e = after_800_s(runs[("excluding", "NEDC", 0.6)][0])
    assert both_m >= 10.0, f"both sources propelling {both_m:.1f} s after 800 s"
    assert both_e == 0.0
    assert em_m > 1.5 * em_e > 0.0, f"EM motoring after 800 s: mixed {em_m / 3.6e6:.4f} kWh, excluding {em_e / 3.6e6:.4f} kWh"


@pytest.mark.parametrize("cycle", ["NEDC", "WLTC3b"])
def test_mixed_uses_less_fuel_than_excluding_soc_balanced(runs, cycle):
    """The balanced fuel of mixed is below excluding's, and mixed keeps its SOC: the three runs
    end on both sides of their start (the balanced figure an interpolation, not an
    extrapolation), and every run follows the trace."""
    f_mixed, d_mixed = balanced(runs, "mixed", cycle)
    f_excl, _ = balanced(runs, "excluding", cycle)
    assert f_mixed < f_excl, f"{cycle}: mixed {f_mixed:.4f} against excluding {f_excl:.4f} l/10 km"
    assert d_mixed.min() < 0.0 < d_mixed.max(), f"{cycle}: mixed's SOC changes {d_mixed}"
    for soc in SOC_INIT:
        for st in ("mixed", "excluding"):
            s = runs[(st, cycle, soc)][1]
            assert s["followed_trace"] == "true", (st, cycle, soc, s)
