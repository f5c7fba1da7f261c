"""The series car's SOC correction (thesis 3.4: the start and end SOC made equal before the fuel
is counted) gives one figure whichever SOC the run starts from, and the car brakes the same from
every start.

Whole-cycle runs (1 ms, the sized machines) from SOC_init 0.45, 0.6 and 0.75. Their corrected
figures must agree within the cycle's SPREAD of their mean, and each must lie within TO_J1711 of
SAE J1711's balanced figure of the same three runs (the least-squares line of fuel over SOC
change, read at zero change, computed here with numpy, independently of the master's
correction).

Measured (2026-12-24, 1 ms), before -> after the genset's demand start (it starts at its one
point when the traction motor would leave the battery less than the start's current, where it
started at its boost point once the car had fallen behind):
- NEDC corrected 0.486 / 0.459 / 0.478 -> 0.461 / 0.459 / 0.456 l/10 km, spread 5.7 -> 1.06 %
  (J1711 0.475 -> 0.456);
- WLTC3b corrected 0.583 / 0.583 / 0.581 -> 0.576 / 0.576 / 0.575, spread 0.32 -> 0.08 % (J1711
  0.583 -> 0.576);
- (US06, not run here: 0.833 / 0.839 / 0.869 -> 0.833 / 0.837 / 0.835, 4.2 -> 0.53 %);
- friction-braked on NEDC 0.18 MJ from every start, before and after.

Before it, NEDC's runs followed different genset trajectories: the run from 0.6 had its genset
on at its operating point through the EUDC; the runs from 0.45 and 0.75 (genset off there,
hysteresis 0.4 / 0.8) drove the EUDC's accelerations on the battery to its discharge limit, fell
behind and boosted (79 s and 59 s at 0.115 to 0.118 l/MJ of electrical output against the
point's 0.108). Now all three start their genset at the first ECE acceleration to 32 km/h (58 s)
and end near SOC_off (0.765). NEDC's SPREAD, 1.2 %, is what remains (the account by term in
`hev_master::soc_correction`): the run from 0.45 pays 16.0 ml more in losses charging from the
genset than the run from 0.75 and saves 10.7 ml on its trajectory (fewer genset starts, less
boost, less traction from the pack), +5.3 ml; on WLTC3b the two cancel. No price of the SOC
difference removes it on every cycle (pricing the charge losses too: NEDC 2.6 % the other way).

The balanced run: the car started at the SOC the run from 0.6 ends at ends there again (the
demand start holds the end SOC whatever the start), so its raw figure is the cycle's
charge-sustaining fuel, measured rather than extrapolated (NEDC's three runs all end above their
start: J1711's figure extrapolates). Every corrected figure must lie within TO_BALANCED of it.
Measured (2026-12-24): balanced NEDC 0.4550 (from 0.7654, ends 0.76547), WLTC3b 0.5751 (from
0.5796, ends 0.57956) l/10 km; the corrected figures +0.20 to +1.26 %, +0.06 to +0.13 % from it.
"""
import csv
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from conftest import FMU_DIR, ROOT
from test_whole_vehicle import hev

SOC_INIT = (0.45, 0.6, 0.75)
SPREAD = {"NEDC": 0.012, "WLTC3b": 0.003}
TO_J1711 = {"NEDC": 0.012, "WLTC3b": 0.003}
# every corrected figure lies within this of the balanced run's (relative)
TO_BALANCED = {"NEDC": 0.014, "WLTC3b": 0.003}
# the balanced run ends within this of its start SOC (reproduce.rs's BALANCED_SOC), in at most
# BALANCE_RUNS repeats
BALANCED_SOC = 0.002
BALANCE_RUNS = 3
# the preconditioned figures from the three starts agree within this of their mean; measured
# (2026-12-24, 1 ms) NEDC 0.45491 / 0.45492 / 0.45491 l/10 km, 0.0016 %; WLTC3b 0.5752 from
# each, 0.003 %; US06 0.8323 / 0.8313 / 0.8323, 0.11 % (the three balanced repeats start within
# 2e-5 of SOC of each other and end within 2e-5 of their starts: their raw figures differ as
# much). The one-run correction's spread on NEDC, 1.06 %, fails every one of them.
PRECONDITIONED_SPREAD = {"NEDC": 0.001, "WLTC3b": 0.001, "US06": 0.003}
# the friction-braked energies of the three NEDC runs agree within this of their mean
BRAKE_SPREAD = 0.10


def one_run(base, cycle, soc, machines="sized"):
    """(summary, first row, last row of results.csv) of the series car on `cycle` from `soc` (a
    number or the text of a summary's SOC, passed as written: the exact SOC it ended at)."""
    out = base / f"series_{machines}_{cycle}_{soc}"
    if not (out / "summary.csv").is_file():
        hev("simulate", "--vehicle", "series", "--cycle", cycle, "--machines", machines, "--no-plots",
            "--output-interval", 1.0, "--fmu-dir", FMU_DIR, "--out", out, "--set", f"battery.SOC_init={soc}")
    with open(out / "summary.csv") as f:
        summary = next(csv.DictReader(f))
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    return summary, rows[0], rows[-1]


def preconditioned(base, cycle, start, machines="sized"):
    """SAE J1711's preconditioning, computed here from `hev simulate` runs: the cycle run again
    from the SOC the previous run ended at until a run ends within BALANCED_SOC of its own start,
    at most BALANCE_RUNS repeats. The summaries of the repeats (the figure is the last's)."""
    previous, repeats = one_run(base, cycle, start, machines)[0], []
    for _ in range(BALANCE_RUNS):
        s = one_run(base, cycle, previous["soc_end"], machines)[0]
        repeats.append(s)
        if abs(float(s["soc_end"]) - float(s["soc_start"])) <= BALANCED_SOC:
            break
        previous = s
    return repeats


def three_runs(base, cycle):
    """[`one_run`] of the series car on `cycle` from each SOC_INIT."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(lambda soc: one_run(base, cycle, soc), SOC_INIT))


@pytest.fixture(scope="module", params=["NEDC", "WLTC3b"])
def runs(request, tmp_path_factory):
    base = tmp_path_factory.mktemp("series_soc")
    return request.param, three_runs(base, request.param), base


def test_the_series_car_friction_brakes_the_same_from_every_start(runs):
    """Regenerative braking comes before the genset's charging: what the traction EM can
    recover is not friction-braked because the genset happened to be on (before: 0.30 / 0.63 /
    0.52 MJ on NEDC)."""
    cycle, three, _ = runs
    brake = np.array([float(last["driveline.E_brake"]) - float(first["driveline.E_brake"]) for _, first, last in three])
    spread = (brake.max() - brake.min()) / brake.mean()
    assert spread <= BRAKE_SPREAD, f"{cycle}: friction-braked {brake / 1e6} MJ"


def test_the_series_soc_correction_gives_one_figure_from_every_start(runs):
    cycle, three, _ = runs
    runs = [summary for summary, _, _ in three]
    d_soc = np.array([float(r["soc_end"]) - float(r["soc_start"]) for r in runs])
    # the runs end far apart from their starts: the correction has SOC differences to remove
    assert d_soc.max() - d_soc.min() > 0.25, d_soc
    raw = np.array([float(r["fuel_l_per_10km"]) for r in runs])
    j1711 = np.polyfit(d_soc, raw, 1)[1]
    corrected = np.array([float(r["fuel_l_per_10km_soc_corrected"]) for r in runs])
    spread = (corrected.max() - corrected.min()) / corrected.mean()
    assert spread <= SPREAD[cycle], f"{cycle}: corrected {corrected} l/10 km: spread {100 * spread:.1f} %"
    off = np.abs(corrected / j1711 - 1.0)
    assert off.max() <= TO_J1711[cycle], f"{cycle}: corrected {corrected} against J1711's {j1711:.4f} l/10 km"


def test_the_corrected_figures_lie_at_the_balanced_run(runs):
    """The run started at the SOC the run from 0.6 ended at ends there again, and its raw figure
    (no correction to speak of) is what every start's corrected figure must give."""
    cycle, three, base = runs
    soc = three[1][0]["soc_end"]
    balanced, _, _ = one_run(base, cycle, soc)
    d_soc = float(balanced["soc_end"]) - float(balanced["soc_start"])
    assert abs(d_soc) <= BALANCED_SOC, f"{cycle}: from {soc} the run ends {d_soc:+.4f} away"
    reference = float(balanced["fuel_l_per_10km"])
    corrected = np.array([float(s["fuel_l_per_10km_soc_corrected"]) for s, _, _ in three])
    off = corrected / reference - 1.0
    assert np.abs(off).max() <= TO_BALANCED[cycle], f"{cycle}: corrected {corrected} against the balanced run's {reference:.4f} l/10 km"


@pytest.mark.parametrize("cycle", ["NEDC", "WLTC3b", "US06"])
def test_the_preconditioned_correction_gives_one_figure_from_every_start(cycle, tmp_path_factory):
    """The figure the chapter 3 table gives as genset-corrected: from each start the cycle
    repeated until a run ends where it started, that run's corrected figure. It must not depend
    on the start (the one-run correction spreads 1.06 % on NEDC)."""
    base = tmp_path_factory.mktemp(f"preconditioned_{cycle}")
    with ThreadPoolExecutor(max_workers=2) as pool:
        chains = list(pool.map(lambda soc: preconditioned(base, cycle, soc), SOC_INIT))
    for soc, repeats in zip(SOC_INIT, chains):
        last = repeats[-1]
        assert abs(float(last["soc_end"]) - float(last["soc_start"])) <= BALANCED_SOC, (cycle, soc, repeats)
    figures = np.array([float(r[-1]["fuel_l_per_10km_soc_corrected"]) for r in chains])
    spread = (figures.max() - figures.min()) / figures.mean()
    print(f"\n{cycle}: preconditioned {figures} l/10 km in {[len(r) for r in chains]} repeats, spread {100 * spread:.3f} %")
    assert spread <= PRECONDITIONED_SPREAD[cycle], f"{cycle}: preconditioned {figures} l/10 km: spread {100 * spread:.2f} %"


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


def test_the_thesis_machines_on_us06_do_not_balance_and_the_table_says_so(tmp_path):
    """With the Appendix A machines on US06 the SOC climbs run after run towards the pack's limit
    (measured 0.709, 0.804, 0.871, 0.900 from 0.6): no repeat ends where it started, and the
    chapter 3 table (docs/thesis.md, written by `hev reproduce chapter3`) gives the last repeat's
    corrected figure marked as not balanced, with how far off it ended. (The last two repeats
    have no corrected figure: their genset never ran at its operating point, and the table says
    that too.)"""
    repeats = preconditioned(tmp_path, "US06", 0.6, "thesis")
    residuals = [float(r["soc_end"]) - float(r["soc_start"]) for r in repeats]
    assert len(repeats) == BALANCE_RUNS and min(abs(d) for d in residuals) > BALANCED_SOC, residuals
    page = (ROOT / "docs" / "thesis.md").read_text()
    row = next(line for line in page.splitlines() if line.startswith("| series | series | thesis | US06 |"))
    corrected = repeats[-1]["fuel_l_per_10km_soc_corrected"]
    figure = f"{float(corrected):.3f}" if corrected else "–"
    assert f"| {figure} (" in row, (figure, row)
    if not corrected:
        assert f"from 0.6: not balanced in {BALANCE_RUNS} runs (the last ends {residuals[-1]:+.4f} from its start), repeat {BALANCE_RUNS} has no corrected figure" in row, row
    assert f"from 0.6: not balanced in {BALANCE_RUNS} runs (the last ends {residuals[-1]:+.4f} from its start)" in row, (residuals, row)
