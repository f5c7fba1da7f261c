"""The experiment commands produce their tables (short runs; the full runs are in the notes)."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from conftest import FMU_DIR, ROOT
from test_whole_vehicle import HEV, hev

sys.path.insert(0, str(ROOT / "tests" / "docs"))
import figures  # noqa: E402


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# Labelled regressions, not references: this code's own chapter 3 table rows of the 40 s runs
# below (10 ms, Gauss-Seidel), recorded at commit 8e63fdf on 2026-12-16, so that a change in any
# number is seen. A commit that moves one updates it here and says why. (The physics behind
# them is checked independently in test_vehicle_accounts.py.) vehicle, strategy, machines,
# cycle: l/10 km over the distance driven, SOC at the end, the SOC-balanced l/10 km (None: no
# battery). Tolerances: 0.5 % of the fuel (or 1e-6 l/10 km of a run that burns none: the
# sized hybrids drive the first 40 s of NEDC electrically), 1e-4 of the SOC (the runs move it by
# 2e-3 to 1.6e-2); round-off across platforms moves them by far less. Moved since: the
# conventional car on US06, 1.2057 -> 1.2161 with its kickdown (held gears, the engine faster
# under full demand; 2026-12-24); the sized series car on US06, fuel 0.90882 -> 0.89361, SOC
# 0.58878 -> 0.58931, balanced 0.96624 -> 0.98273, since Gauss-Seidel's exchange before a
# recorded row (every 0.1 s of these 10 ms runs) no longer sets the inputs of the next step
# (2026-12-24; the series genset and the 50 A charge limit make it the run that moves most);
# both series cars on US06 (sized 0.89361 -> 0.94386, SOC 0.58931 -> 0.59035, balanced
# 0.98273 -> 0.98959; thesis 2.3156 -> 2.3320, 0.60063 -> 0.60129, 2.1768 -> 2.1179) since the
# genset starts before a hard acceleration, at US06's launch at 10 s (2026-12-24). Every row
# since the driver releases the brake when the cycle moves off and brakes with the cycle's
# deceleration fed forward, and the series genset boosts in the SOC fade (2026-12-24: the
# conventional car on NEDC 2.7281 -> 2.7430, the thesis machines' parallel car 0.56639 -> 0.56999
# and series car 3.3591 -> 3.3851 on NEDC; the sized series car's US06 balanced 0.98959 -> 0.88811).
# The parallel car's US06 rows since the Driveline takes an instant's inputs together (2026-12-24:
# the ICE clutch closing at the instant the CVT ratio changes engages at the new ratio, where it
# used to lock at the old one and then change ratio; at the 10 ms step here: sized excluding
# 0.90225 -> 0.88619, mixed 0.8232 -> 0.80368; measured against the build before that change).
# The sized series car's US06 row since its regenerative braking comes before the genset's
# charging at the pack's charge limit, the engine's accelerator cut above its set speed
# meanwhile (2026-12-24, against the build before: fuel 0.9447 -> 0.88152, SOC 0.5903 ->
# 0.58739, balanced 0.88811 -> 1.0052, three 40 s runs extrapolated; every other row within
# 0.1 %). Both series cars since the genset's demand start (2026-12-24, against the build
# before; it starts at its one point when the traction motor would leave the battery less than
# the start's current, and runs to SOC_off): sized US06 fuel 0.88152 -> 1.0213, SOC 0.58739 ->
# 0.59797, balanced 1.0052 -> 1.0385; the thesis machines on NEDC, whose genset the demand
# start runs longer in these 40 s, 3.3851 -> 8.3963, 0.59998 -> 0.62783, 3.3922 -> 12.065
# (three 40 s runs extrapolated); US06 balanced 2.0684 -> 2.0665.
CHAPTER3_PINNED = {
    ("conventional", "conventional", "", "NEDC"): (2.743, None, None),
    ("conventional", "conventional", "", "US06"): (1.2188, None, None),
    ("parallel", "excluding", "sized", "NEDC"): (0.0, 0.59814, 0.0),
    # excluding's catch-up adds the ICE to the EM (2026-12-23; it handed over to the ICE alone)
    ("parallel", "excluding", "sized", "US06"): (0.88619, 0.60365, 0.82546),
    ("parallel", "excluding", "thesis", "NEDC"): (0.56999, 0.59708, 0.57002),
    ("parallel", "excluding", "thesis", "US06"): (1.012, 0.59751, 1.0584),
    ("parallel", "mixed", "sized", "NEDC"): (0.0, 0.59814, 0.0),
    # mixed as thesis 3.3.2 describes it (2026-12-23: assist above the engine's best point, the EM
    # coupled up to its speed rating, the ICE off while braking)
    ("parallel", "mixed", "sized", "US06"): (0.80368, 0.60221, 0.80549),
    ("parallel", "mixed", "thesis", "NEDC"): (0.56999, 0.59708, 0.57002),
    ("parallel", "mixed", "thesis", "US06"): (0.97146, 0.59761, 1.0261),
    ("series", "series", "sized", "NEDC"): (0.0, 0.59784, 0.0),
    ("series", "series", "sized", "US06"): (1.0213, 0.59797, 1.0385),
    ("series", "series", "thesis", "NEDC"): (8.3963, 0.62783, 12.065),
    ("series", "series", "thesis", "US06"): (2.3439, 0.60160, 2.0665),
}


def pinned_fuel(got, pinned):
    return float(got) == pytest.approx(pinned, rel=5e-3, abs=1e-6)


def test_a_study_goes_on_past_a_stranded_run_and_its_table_says_so(tmp_path):
    """`reproduce` goes on past a run whose car strands (as `simulate --allow-trace-miss` does):
    with a battery of 1/100 of the voltage (its OCV table scaled in a copy of Battery.fmu) the
    series car's traction motor cannot move it off the line. Chapter 3 completes (exit 0), every
    series run goes on to the stop time and says it stranded, and every other row is there."""
    import shutil
    import zipfile
    fmus = tmp_path / "fmu"
    shutil.copytree(FMU_DIR, fmus)
    with zipfile.ZipFile(FMU_DIR / "Battery.fmu") as src, zipfile.ZipFile(fmus / "Battery.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/ocv_nimh_module.csv":
                head, *body = data.decode().splitlines()
                data = "\n".join([head] + [f"{soc},{float(v) / 100}" for soc, v in (l.split(",") for l in body if l)]).encode()
            dst.writestr(item, data)
    out = tmp_path / "c3"
    r = subprocess.run([str(HEV), "reproduce", "chapter3", "--out", str(out), "--stop", "40", "--step", "0.01", "--no-plots",
                        "--fmu-dir", str(fmus)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    table = rows(out / "chapter3.csv")
    assert len(table) == len(CHAPTER3_PINNED)
    series = [row for row in table if row["vehicle"] == "series"]
    assert len(series) == 4
    for row in series:
        assert "stranded" in row["trace_miss"].split(";") and row["followed_trace"] == "false", row
        assert 0 < float(row["stranded_at_s"]) < 40 and float(row["end_time_s"]) == 40.0, row


def test_chapter3_table_has_every_case_beside_the_thesis(tmp_path):
    hev("reproduce", "chapter3", "--out", tmp_path, "--stop", 40, "--step", 0.01, "--no-plots", "--fmu-dir", FMU_DIR)
    r = rows(tmp_path / "chapter3.csv")
    # the hybrids with both machine sets: the sized ones and the thesis's Appendix A machine
    assert [(x["vehicle"], x["strategy"], x["machines"], x["cycle"]) for x in r] == [
        ("conventional", "conventional", "", "NEDC"), ("conventional", "conventional", "", "US06")] + [
        (v, st, m, c) for v, st in [("parallel", "excluding"), ("parallel", "mixed"), ("series", "series")]
        for m in ["sized", "thesis"] for c in ["NEDC", "US06"]]
    for x in r:
        assert float(x["thesis_l_per_10km"]) > 0  # the thesis's figure beside ours (a label)
        assert float(x["fuel_l"]) > 0 or x["vehicle"] != "conventional"
        # the figures from their definitions: the cycle's distance (trapezoid of cycles/*.csv
        # over the 40 s run, computed here), the fuel per distance driven and per the cycle's
        cycle = np.loadtxt(ROOT / "cycles" / f"{x['cycle']}.csv", delimiter=",", skiprows=1)
        tt = np.linspace(0.0, 40.0, 40001)
        cycle_km = np.trapezoid(np.interp(tt, cycle[:, 0], cycle[:, 1] / 3.6), tt) / 1e3
        assert float(x["cycle_distance_km"]) == pytest.approx(cycle_km, rel=1e-6)
        fuel, km = float(x["fuel_l"]), float(x["distance_km"])
        assert float(x["fuel_l_per_10km"]) == pytest.approx(10 * fuel / km, rel=1e-12)
        assert float(x["fuel_l_per_10km_cycle"]) == pytest.approx(10 * fuel / cycle_km, rel=1e-6)
        assert float(x["distance_difference_pct"]) == pytest.approx(100 * (km / cycle_km - 1), abs=1e-6)
        # a SOC-balanced figure for every hybrid, none for the conventional car
        assert (x["soc_balanced_l_per_10km"] != "") == (x["vehicle"] != "conventional")
    # the rows pinned (CHAPTER3_PINNED)
    assert [(x["vehicle"], x["strategy"], x["machines"], x["cycle"]) for x in r] == list(CHAPTER3_PINNED)
    for x in r:
        fuel, soc, balanced = CHAPTER3_PINNED[(x["vehicle"], x["strategy"], x["machines"], x["cycle"])]
        assert pinned_fuel(x["fuel_l_per_10km"], fuel), (x, fuel)
        if soc is None:
            assert x["soc_end"] == "" and x["soc_balanced_l_per_10km"] == "", x
        else:
            assert float(x["soc_end"]) == pytest.approx(soc, abs=1e-4), (x, soc)
            assert pinned_fuel(x["soc_balanced_l_per_10km"], balanced), (x, balanced)
    md = (tmp_path / "chapter3.md").read_text()
    assert "| parallel | excluding | sized | NEDC |" in md and "| parallel | excluding | thesis | NEDC |" in md
    # the SOC-balanced figure from its definition: the least-squares line of l/10 km over the
    # SOC change of the runs from SOC 0.45, 0.6 and 0.75 (their summary.csv files), at zero SOC
    # change; an extrapolation (* in the table) when all three end below, or all above, their start
    table = {tuple(c.strip() for c in line.split("|")[1:5]): line.split("|")[5].strip()
             for line in md.split("\nEnergy account")[0].splitlines()
             if line.startswith("| ") and line.split("|")[5].strip() not in ("–", "ours, SOC-balanced (SAE J1711)")}
    marked = []
    for x in r:
        if x["vehicle"] == "conventional":
            continue
        d = tmp_path / f"{x['vehicle']}_{x['strategy']}_{x['machines']}_{x['cycle']}"
        runs = [rows(p / "summary.csv")[0] for p in (d / "soc_init_0.45", d, d / "soc_init_0.75")]
        assert [float(s["soc_start"]) for s in runs] == pytest.approx([0.45, 0.6, 0.75], abs=1e-12)
        dsoc = np.array([float(s["soc_end"]) - float(s["soc_start"]) for s in runs])
        fuel = np.array([10 * float(s["fuel_l"]) / float(s["distance_km"]) for s in runs])
        intercept = np.polyfit(dsoc, fuel, 1)[1]
        assert float(x["soc_balanced_l_per_10km"]) == pytest.approx(intercept, rel=1e-9, abs=1e-12), (x, intercept)
        cell = table[(x["vehicle"], x["strategy"], x["machines"], x["cycle"])]
        extrapolated = bool((dsoc < 0).all() or (dsoc > 0).all())
        assert cell == f"{float(x['soc_balanced_l_per_10km']):.3f}" + ("*" if extrapolated else ""), (x, dsoc, cell)
        marked.append((extrapolated, bool((dsoc > 0).all())))
    # the runs here have both: unmarked rows, rows whose three runs all discharge, and all charge
    assert {m for m in marked} == {(False, False), (True, False), (True, True)}, marked


def test_chapter3_plots_the_runs_from_soc_0_6_alone(tmp_path):
    # the extra runs from SOC 0.45 and 0.75 feed the SOC-balanced figure only, the series car's
    # repeats its preconditioning from each start: no plots of theirs
    hev("reproduce", "chapter3", "--out", tmp_path, "--stop", 2, "--step", 0.01, "--fmu-dir", FMU_DIR)
    # (the differences table's runs are in their own folder, plotted by none)
    cases = sorted(p for p in tmp_path.iterdir() if p.is_dir() and p.name != "differences")
    assert len(cases) == 14 and (tmp_path / "differences.md").is_file()
    assert not list((tmp_path / "differences").rglob("*.png"))
    for d in cases:
        assert (d / "traces.png").is_file() and (d / "operating_points.png").is_file(), d
        extra = sorted(p.name for p in d.iterdir() if p.is_dir())
        starts = [] if d.name.startswith("conventional") else ["soc_init_0.45", "soc_init_0.75"]
        # the series car's balanced run: its repeats, one to three
        repeats = [e for e in extra if e.startswith("balanced_")]
        assert repeats == ([f"balanced_{k}" for k in range(1, len(repeats) + 1)] if d.name.startswith("series") else []), d
        assert d.name.startswith("series") <= (1 <= len(repeats) <= 3), d
        assert extra == sorted(repeats + starts), d
        for e in extra:
            assert (d / e / "summary.csv").is_file() and not list((d / e).glob("*.png")), d / e
        # the preconditioning from 0.45 and 0.75: their repeats below their own folders
        for e in starts:
            inner = sorted(p.name for p in (d / e).iterdir() if p.is_dir())
            assert d.name.startswith("series") <= (1 <= len(inner) <= 3), d / e
            assert inner == ([f"balanced_{k}" for k in range(1, len(inner) + 1)] if d.name.startswith("series") else []), d / e
            for k in inner:
                assert (d / e / k / "summary.csv").is_file() and not list((d / e / k).glob("*.png")), d / e / k


# Labelled regressions, not references: this code's own chapter 4 figures of the run below
# (NEDC; table 4.2 is the whole cycle's DP; the strategies on its first 100 s at 10 ms),
# recorded at commit 8e63fdf on 2026-12-16, so that a change in any number is seen. A commit
# that moves one updates it here and says why. Table 4.2, per prediction horizon PH [s]: the
# fuel l/10 km, 0.2 % (a changed grid, plant or cost moves the DP by more; it is deterministic),
# and its improvement over PH 0 [%], 0.1 point. The strategies (machines, strategy): l/10 km,
# 0.5 %, and the SOC change, 1e-4 (the runs move it by up to 1.1e-2).
TABLE_4_2_PINNED = {
    0: (0.5681, 0.00),
    10: (0.5490, 3.35),
    30: (0.4947, 12.92),
    60: (0.4748, 16.41),
    80: (0.4821, 15.12),
    100: (0.4427, 22.07),
    120: (0.4356, 23.32),
    300: (0.4356, 23.32),
    1200: (0.4356, 23.32),
}
# Re-measured 2026-12-24 after the driver's brake release and feed-forward and the Driveline
# taking an instant's inputs together (the clutch closing with a ratio change engages at the new
# ratio): the thesis machines' excluding 0.56424 -> 0.54674 and mixed 0.55908 -> 0.54124 (their
# engine joins, at 10 ms, at an instant the CVT ratio changes), the others within 2 %.
STRATEGIES_PINNED = {
    ("sized", "DP optimum (DC machine)"): (0.22302, 0),
    ("sized", "DP optimum (eta_em 0.9)"): (0.27864, 0),
    ("sized", "excluding"): (0.25745, -0.00293),
    ("sized", "mixed"): (0.25068, -0.00306),  # mixed as 3.3.2 describes it (2026-12-23)
    ("sized", "ecms"): (0.24326, -0.00214),
    ("sized", "mpc 10 s"): (0.35084, 0.00557),
    ("sized", "mpc 30 s"): (0.31787, -0.000528),
    ("sized", "mpc 60 s"): (0.31682, -0.000528),
    ("sized", "mpc 120 s"): (0.29118, -0.000531),
    ("sized", "replay DP optimum (DC machine)"): (0.21122, -0.000793),
    ("sized", "replay DP optimum (eta_em 0.9)"): (0.22779, 0.000137),
    ("sized", "replay thesis LP optimum"): (0.27453, -0.00758),
    ("thesis", "DP optimum (DC machine)"): (0.43907, 0),
    ("thesis", "DP optimum (eta_em 0.9)"): (0.27864, 0),
    ("thesis", "excluding"): (0.54674, -0.00455),  # its catch-up adds the ICE to the EM (2026-12-23)
    ("thesis", "mixed"): (0.54124, -0.00456),  # (2026-12-23, as above)
    ("thesis", "ecms"): (0.42806, -0.0072),
    ("thesis", "mpc 10 s"): (0.58668, 0.000176),
    ("thesis", "mpc 30 s"): (0.58575, -0.000334),
    ("thesis", "mpc 60 s"): (0.58552, -0.000334),
    ("thesis", "mpc 120 s"): (0.58552, -0.000334),
    ("thesis", "replay DP optimum (DC machine)"): (0.56892, 0.00084),
    ("thesis", "replay DP optimum (eta_em 0.9)"): (0.33486, -0.0109),
    ("thesis", "replay thesis LP optimum"): (0.52828, -0.0109),
}


def test_chapter4_table_4_2_all_strategies_and_the_validation(tmp_path):
    # Table 4.2 is always the whole NEDC; the co-simulated strategies on its first 100 s here
    # (the full four cycles are in the notes: they take minutes)
    hev("reproduce", "chapter4", "--out", tmp_path, "--cycles", "NEDC", "--stop", 100, "--step", 0.01,
        "--fmu-dir", FMU_DIR)
    r = rows(tmp_path / "table_4_2.csv")
    assert [int(x["PH_s"]) for x in r] == [0, 10, 30, 60, 80, 100, 120, 300, 1200]
    imp = [float(x["I_pct"]) for x in r]
    assert imp[0] == 0.0 and imp[-1] >= max(imp[:-1]) - 1e-9  # the whole cycle is the best
    assert 15.0 < imp[-1] < 30.0

    # the documentation's Table 4.2 (tests/docs/figures.py --write) is this one
    stale = figures.stale_table_4_2(figures.PAGE.read_text(), r)
    assert stale == [], "regenerate: .venv/bin/python tests/docs/figures.py --write\n" + "\n".join(stale)

    # table 4.2 pinned (TABLE_4_2_PINNED)
    assert [int(x["PH_s"]) for x in r] == list(TABLE_4_2_PINNED)
    for x in r:
        fc, i_pct = TABLE_4_2_PINNED[int(x["PH_s"])]
        assert float(x["FC_l_per_10km"]) == pytest.approx(fc, rel=2e-3), (x, fc)
        assert float(x["I_pct"]) == pytest.approx(i_pct, abs=0.1), (x, i_pct)

    both = rows(tmp_path / "strategies.csv")
    # the strategies pinned (STRATEGIES_PINNED)
    assert [(x["machines"], x["strategy"]) for x in both] == list(STRATEGIES_PINNED)
    for x in both:
        fuel, soc_change = STRATEGIES_PINNED[(x["machines"], x["strategy"])]
        assert float(x["fuel_l_per_10km"]) == pytest.approx(fuel, rel=5e-3), (x, fuel)
        assert float(x["soc_change"]) == pytest.approx(soc_change, abs=1e-4), (x, soc_change)
    dp_rows = ["DP optimum (DC machine)", "DP optimum (eta_em 0.9)"]
    names = dp_rows + ["excluding", "mixed", "ecms", "mpc 10 s", "mpc 30 s", "mpc 60 s", "mpc 120 s",
                       *("replay " + d for d in dp_rows), "replay thesis LP optimum"]
    # both machine sets side by side, each with every strategy
    assert [(x["machines"], x["strategy"]) for x in both] == [("sized", n) for n in names] + [("thesis", n) for n in names]
    s = [x for x in both if x["machines"] == "sized"]
    thesis = [x for x in both if x["machines"] == "thesis"]
    # the Appendix A machine (0.705 ohm, its 35 N·m at 80 A) loses more: its optimum burns more,
    # and so does each causal strategy
    assert float(thesis[0]["fuel_l_per_10km"]) > 1.5 * float(s[0]["fuel_l_per_10km"])
    for a, b in zip(s[2:9], thesis[2:9]):
        assert float(b["fuel_l_per_10km_soc_corrected"]) > float(a["fuel_l_per_10km_soc_corrected"]), (a, b)
    dp = float(s[0]["fuel_l_per_10km"])
    # the sized DC machine (efficiency 0.94-0.99 at urban speeds, hev_physics's electric_machine
    # tests) loses less than the constant eta_em 0.9: the constant-efficiency optimum burns more
    assert float(s[1]["fuel_l_per_10km"]) > dp > 0
    for x in s[2:]:
        # the quasi-static optimum is a lower bound of the causal strategies (their SOC change
        # priced at the optimum's marginal fuel of charge); its own split replayed on the
        # dynamic vehicle lands on it within 1 % (measured -0.17 % on these 100 s: the sized
        # machine's dynamics and the plant's quasi-static one differ that little, either way)
        if x["strategy"] == "replay DP optimum (DC machine)":
            assert float(x["fuel_l_per_10km_soc_corrected"]) == pytest.approx(dp, rel=0.01), x
        else:
            assert float(x["fuel_l_per_10km_soc_corrected"]) > dp, x
        assert (float(x["vs_dp_pct"]) > 0 or x["strategy"] == "replay DP optimum (DC machine)") and float(x["soc_start"]) == pytest.approx(0.6, abs=1e-9)
        assert float(x["distance_km"]) > 0.9 * float(s[0]["distance_km"]), x  # the cycle is driven
        # the price of charge is positive: a deficit adds fuel, a surplus removes it
        assert (float(x["fuel_l_per_10km_soc_corrected"]) > float(x["fuel_l_per_10km"])) == (float(x["soc_change"]) < 0)
    online = [x for x in s if x["strategy"].startswith(("mpc", "ecms"))]
    assert all(float(x["policy_median_ms"]) > 0 for x in online)

    v_both = rows(tmp_path / "validation.csv")
    assert [(x["machines"], x["split"]) for x in v_both] == [(m, n) for m in ("sized", "thesis") for n in dp_rows + ["thesis LP optimum"]]
    v = [x for x in v_both if x["machines"] == "sized"]
    # the Appendix A machine converts far worse on the dynamic vehicle (measured 0.49-0.72)
    assert all(float(x["em_efficiency_motoring"]) < 0.8 for x in v_both if x["machines"] == "thesis")
    # the replayed DP split is the reference's own
    assert float(v[0]["predicted_l_per_10km"]) == pytest.approx(dp, rel=1e-9)
    for x in v:
        assert float(x["predicted_soc_end"]) == pytest.approx(0.6, abs=1e-6)
        assert 0 < float(x["soc_rms_difference"]) <= float(x["soc_max_difference"]) < 0.1
        assert float(x["ice_work_simulated_MJ"]) > 0
        # the sized EM's conversion on the dynamic vehicle: high, as its quasi-static DC-machine
        # model says (0.94-0.99 at urban points), not the constant 0.9 (the Appendix A machine
        # was 0.2-0.9 here), and below 1
        for k in ("em_efficiency_motoring", "em_efficiency_generating"):
            assert 0.85 < float(x[k]) < 1.0, (k, x[k])
    assert (tmp_path / "NEDC" / "sized" / "replay_DP_optimum_DC_machine" / "fig_4_9.png").stat().st_size > 5000
    assert "| NEDC | sized | **DP optimum (DC machine)** (quasi-static)" in (tmp_path / "strategies.md").read_text()


def test_chapter4_on_two_threads_gives_the_tables_of_one(tmp_path):
    # the independent pieces (DP references, Table 4.2, the co-simulated runs) on one thread and
    # on two: the same files, the same rows in the order the cycles were given (the longer US06
    # second here: the threads start on the longest cycle first) with the same figures; all but
    # the wall-clock times (the LP's solve time, the MPC's step, the policy's time per call)
    clocks = {"solve_seconds", "solve_time_ms", "MPC_mean_step_ms", "policy_median_ms", "policy_max_ms"}
    out = {}
    for jobs in (1, 2):
        d = tmp_path / f"jobs_{jobs}"
        hev("reproduce", "chapter4", "--out", d, "--cycles", "NEDC,US06", "--machines", "sized", "--stop", 30,
            "--step", 0.01, "--no-plots", "--jobs", jobs, "--fmu-dir", FMU_DIR)
        files = sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())
        tables = {f: [{k: v for k, v in x.items() if k not in clocks} for x in rows(d / f)]
                  for f in ("strategies.csv", "validation.csv", "table_4_2.csv", "fig_4_3_mpc.csv")}
        out[jobs] = files, tables
    assert out[1] == out[2]
    files, tables = out[2]
    assert [x["cycle"] for x in tables["strategies.csv"]] == ["NEDC"] * 12 + ["US06"] * 11
    assert "US06/replay_DP_optimum_DC_machine/results.csv" in files


def test_shaft_experiment_reports_both_cases(tmp_path):
    hev("reproduce", "shaft", "--out", tmp_path, "--step", 0.002, "--fmu-dir", FMU_DIR)
    r = rows(tmp_path / "shaft.csv")
    assert [x["case"] for x in r] == ["off", "on"]
    # the switch to ICE drive: the excluding strategy starts the ICE at 30 km/h (NEDC's second
    # ECE hill, from cycles/NEDC.csv) and drives on it once its clutch has slipped in
    cycle = np.loadtxt(ROOT / "cycles" / "NEDC.csv", delimiter=",", skiprows=1)
    tt = np.linspace(40.0, 70.0, 30001)
    t30 = tt[np.argmax(np.interp(tt, cycle[:, 0], cycle[:, 1]) >= 30.0)]
    for x in r:
        assert t30 < float(x["switch_time_s"]) < t30 + 2.0, (t30, x)
    off, on = r
    # eq. 3.2's regulation damps the shaft mode the switch excites: less ringing after the
    # clutch shock, a smaller swing of the speed difference (measured 0.0601 -> 0.0569 rad/s,
    # 8.76 -> 8.46 rad/s)
    assert float(on["speed_difference_rms_late_rad_s"]) < 0.98 * float(off["speed_difference_rms_late_rad_s"])
    assert float(on["speed_difference_pp_rad_s"]) < float(off["speed_difference_pp_rad_s"])
    assert (tmp_path / "damping_on" / "switch.png").is_file()
    # the figures from their definitions, on each case's results.csv: recorded at every 2 ms step
    # over the first ECE segment (to 90 s); the switch is the first step from a mode without the
    # ICE to one with it (2, the ICE alone; 3, both); over the 2 s after it the peak-to-peak of
    # the shaft torque and of the speed difference omega_final - omega_wheel, and the RMS about
    # its mean of that difference from 0.3 s to 2 s after it
    for x in r:
        res = np.genfromtxt(tmp_path / f"damping_{x['case']}" / "results.csv", delimiter=",", names=True,
                            deletechars="")
        t = res["time"]
        np.testing.assert_allclose(np.diff(t), 0.002, rtol=0, atol=1e-9)
        assert t[0] == 0.0 and t[-1] == pytest.approx(90.0, abs=1e-9)
        mode = res["controller.mode"]
        ice = (mode == 2) | (mode == 3)
        k = np.flatnonzero(~ice[:-1] & ice[1:])[0]
        ts = t[k]
        assert float(x["switch_time_s"]) == pytest.approx(ts, abs=1e-9), (x, ts)
        diff = res["driveline.omega_final"] - res["driveline.omega_wheel"]
        w = (t >= ts) & (t <= ts + 2.0)
        torque = res["driveline.shaft_torque"]
        assert float(x["shaft_torque_pp_Nm"]) == pytest.approx(np.ptp(torque[w]), rel=1e-9), x
        assert float(x["speed_difference_pp_rad_s"]) == pytest.approx(np.ptp(diff[w]), rel=1e-9), x
        late = diff[(t >= ts + 0.3) & (t <= ts + 2.0)]
        assert float(x["speed_difference_rms_late_rad_s"]) == pytest.approx(np.std(late), rel=1e-6), x


def test_shaft_with_no_plots_draws_none(tmp_path):
    """(--no-plots was accepted and each case's switch.png drawn all the same) With --no-plots
    the experiment writes its tables and runs and no PNG at all."""
    hev("reproduce", "shaft", "--out", tmp_path, "--step", 0.002, "--no-plots", "--fmu-dir", FMU_DIR)
    assert (tmp_path / "shaft.csv").is_file() and (tmp_path / "damping_on" / "results.csv").is_file()
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png")) == []


@pytest.mark.parametrize("option", [["--jobs", "4"], ["--machines", "sized"], ["--cycles", "NEDC"]])
def test_an_option_of_chapter4_given_to_another_experiment_is_refused(tmp_path, option):
    """chapter3 always runs both machine sets on NEDC and US06, one run at a time: a --jobs,
    --machines or --cycles given to it would not be applied, so it is refused, before any run."""
    r = subprocess.run([str(HEV), "reproduce", "chapter3", *option, "--out", str(tmp_path / "o"), "--fmu-dir", str(FMU_DIR)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and f"{option[0]} applies to chapter4 only: chapter3 would not use it" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()
