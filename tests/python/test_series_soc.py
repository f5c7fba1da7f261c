"""The series car's SOC correction (thesis 3.4: the start and end SOC made equal before the fuel
is counted) gives one figure whichever SOC the run starts from.

Three whole-NEDC runs (1 ms, the sized machines) from SOC_init 0.45, 0.6 and 0.75 end at 0.59,
0.49 and 0.45. Their corrected figures must agree within SPREAD of their mean, and each must lie
within TO_J1711 of SAE J1711's balanced figure of the same three runs (the least-squares line of
fuel over SOC change, read at zero change, computed here with numpy, independently of the
master's correction). Measured (2026-12-24): 0.497 / 0.490 / 0.506 l/10 km, J1711 0.496. The
correction it replaced (the surplus driven electrically at the run's own electric consumption)
gave 0.477 / 0.505 / 0.587: spread 20.9 %, 18 % above J1711 from 0.75.

Why SPREAD is 4 % and not 1 %: the runs themselves differ, not only in SOC. The run from 0.6 has
its genset charging through the EUDC's final braking, where the generator's current takes the
pack's 50 A charge limit and the traction EM friction-brakes 0.59 MJ (0.30 MJ from 0.45); the
run from 0.75 uses its genset's boost point on the EUDC's acceleration. No correction of the SOC
alone removes that: the best straight line through the three (J1711's) leaves residuals of
-0.008 to +0.005 l/10 km, a 2.5 % spread.
"""
import csv
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from conftest import FMU_DIR
from test_whole_vehicle import hev

SOC_INIT = (0.45, 0.6, 0.75)
SPREAD = 0.04
TO_J1711 = 0.025


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("series_soc")

    def one(soc):
        out = base / f"series_{soc}"
        hev("simulate", "--vehicle", "series", "--cycle", "NEDC", "--no-plots", "--output-interval", 1.0,
            "--fmu-dir", FMU_DIR, "--out", out, "--set", f"battery.SOC_init={soc}")
        with open(out / "summary.csv") as f:
            return next(csv.DictReader(f))

    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(one, SOC_INIT))


def test_the_series_soc_correction_gives_one_figure_from_every_start(runs):
    d_soc = np.array([float(r["soc_end"]) - float(r["soc_start"]) for r in runs])
    # the runs end on both sides of their start: the correction adds fuel and takes it off
    assert d_soc.min() < -0.05 and d_soc.max() > 0.05, d_soc
    raw = np.array([float(r["fuel_l_per_10km"]) for r in runs])
    j1711 = np.polyfit(d_soc, raw, 1)[1]
    corrected = np.array([float(r["fuel_l_per_10km_soc_corrected"]) for r in runs])
    spread = (corrected.max() - corrected.min()) / corrected.mean()
    assert spread <= SPREAD, f"corrected {corrected} l/10 km: spread {100 * spread:.1f} %"
    off = np.abs(corrected / j1711 - 1.0)
    assert off.max() <= TO_J1711, f"corrected {corrected} against J1711's {j1711:.4f} l/10 km"


def test_a_series_run_whose_genset_never_ran_says_its_correction_is_not_computed(tmp_path):
    """The first 30 s of NEDC from SOC 0.6 are driven on the battery alone: the genset's cost is
    not measured, and the summary says so instead of giving a figure."""
    hev("simulate", "--vehicle", "series", "--cycle", "NEDC", "--stop", 30, "--no-plots", "--fmu-dir", FMU_DIR, "--out", tmp_path)
    with open(tmp_path / "summary.csv") as f:
        s = next(csv.DictReader(f))
    assert float(s["fuel_l"]) == 0.0 and float(s["soc_end"]) < float(s["soc_start"]), s
    assert s["fuel_l_per_10km_soc_corrected"] == "", s
    text = (tmp_path / "summary.txt").read_text()
    assert "fuel, SOC-corrected not computed: no distance driven, or the genset never ran at its operating point" in text, text
