"""`hev reproduce chapter3` explains itself: beside each figure the thesis's (checked here against
the thesis's own text), the difference, and the energy account of the run behind it, which must
close.

One chapter 3 run (every case's first 40 s at 10 ms, every step recorded, the iterated Jacobi
ordering, where each FMU holds over a step the inputs recorded at its start, so that the rows are
the whole account: see test_vehicle_accounts.py; about 20 s) feeds the tests. The account's figures are recomputed here from each run's results.csv and the FMUs' own
model descriptions, independently of the master's code (fmu-src/master/src/account.rs):

- the fuel energy: the Engine's fuel_volume times its rho_fuel and q_HV start values;
- the ICE work: the Driveline's E_ice; the mean efficiency times the fuel energy is the ICE work,
  below eq. 2.10's indicated bound eta_ig,ch (1 - r_c^(1 - gamma));
- the EM work: the positive and negative parts of em.p_mechanical (and of the generator's
  T_em * omega_gen) integrated; their net must be the Driveline's exact E_em (E_gen) and the
  Driveline's whole balance must close with them in place of its own, within ACCOUNT_CLOSURE;
- the battery losses: R_i i^2 integrated from the recorded current (R_i from the Battery's
  start values; each row's current held over the next step) is the Battery's own E_loss;
- the friction-braked energy: the Driveline's E_brake; the regenerated braking energy at most
  the EM's generating work (all of it in the series car, whose traction EM only brakes the car).

ACCOUNT_CLOSURE, 1.5 % of the Driveline's work in: measured at most 1.0 % here (the series car
with the Appendix A machines, NEDC: the machines' power T omega at a recorded point against the
Driveline's integral of the held torque times the speed that changes over the step, a
first-order term of the 10 ms step), 1e-5 on a whole NEDC at 1 ms recorded every 0.1 s. A term left out or counted with the wrong sign moves it by the
term's share, 5 % or more of the work in for every one of these cars that uses it.
"""
import csv
import os
import pathlib
import re

import numpy as np
import pytest

from conftest import FMU_DIR, ROOT
from test_vehicle_accounts import start_values
from test_whole_vehicle import hev, read_csv

ACCOUNT_CLOSURE = 0.015
ACCOUNT_COLUMNS = ["fuel_energy_mj", "ice_work_mj", "ice_efficiency", "em_motoring_mj", "em_generating_mj",
                   "generator_motoring_mj", "generator_generating_mj", "regenerated_braking_mj", "friction_braked_mj",
                   "battery_loss_mj", "engine_on_s", "account_residual"]
PRECONDITIONED_COLUMNS = ["soc_balanced_run_l_per_10km", "soc_preconditioned_l_per_10km", "soc_preconditioned_min_l_per_10km",
                          "soc_preconditioned_max_l_per_10km", "soc_preconditioned_spread_pct", "soc_preconditioned_balanced",
                          "soc_preconditioned_residual_max", "soc_preconditioned_runs"]
THESIS_SECTIONS = {"3.2": "3.2 A Conventional Vehicle", "3.3.1": "3.3.1 Excluding Strategy",
                   "3.3.2": "3.3.2 Mixed Strategy", "3.4": "3.4 Series HEV Control Strategies"}


def thesis_text():
    candidates = [pathlib.Path(os.environ["HEV_THESIS_DIR"])] if "HEV_THESIS_DIR" in os.environ else []
    candidates += [ROOT.parent / "shared" / "thesis", ROOT.parent.parent / "shared" / "thesis"]
    for d in candidates:
        f = d / "optimal-control-of-hybrid-electric-vehicles.txt"
        if f.is_file():
            return f.read_text()
    pytest.skip(f"the thesis's text is not in {', '.join(map(str, candidates))} (HEV_THESIS_DIR)")


@pytest.fixture(scope="module")
def chapter3(tmp_path_factory):
    out = tmp_path_factory.mktemp("chapter3_account")
    hev("reproduce", "chapter3", "--out", out, "--stop", 40, "--step", 0.01, "--output-interval", 0.01,
        "--ordering", "jacobi-iterated", "--no-plots", "--fmu-dir", FMU_DIR)
    with open(out / "chapter3.csv") as f:
        return out, list(csv.DictReader(f))


def run_dir(out, x):
    machines = f"_{x['machines']}" if x["machines"] else ""
    return out / f"{x['vehicle']}_{x['strategy']}{machines}_{x['cycle']}"


def test_the_account_has_its_columns_and_closes(chapter3):
    out, table = chapter3
    engine, battery = start_values("Engine"), start_values("Battery")
    eta_max = engine["eta_ig_ch"] * (1 - engine["r_c"] ** (1 - engine["gamma_cyl"]))
    worst = 0.0
    for x in table:
        assert set(ACCOUNT_COLUMNS) <= set(x), sorted(set(ACCOUNT_COLUMNS) - set(x))
        r = read_csv(run_dir(out, x) / "results.csv")
        t = r["time"]
        change = lambda c: (r[c][-1] - r[c][0]) / 1e6
        fuel = r["engine.fuel_volume"][-1] * engine["rho_fuel"] * engine["q_HV"] / 1e6
        assert float(x["fuel_energy_mj"]) == pytest.approx(fuel, rel=1e-9, abs=1e-12), x
        ice = float(x["ice_work_mj"])
        assert ice == pytest.approx(change("driveline.E_ice"), rel=1e-9, abs=1e-12), x
        if fuel > 0:
            assert float(x["ice_efficiency"]) * fuel == pytest.approx(ice, rel=1e-9), x
            assert 0 < float(x["ice_efficiency"]) < eta_max, x
        else:
            assert x["ice_efficiency"] == "" and abs(ice) < 1e-6, x
        assert float(x["friction_braked_mj"]) == pytest.approx(change("driveline.E_brake"), rel=1e-9, abs=1e-12), x
        running = (r["engine.running"] > 0.5).astype(float)
        assert float(x["engine_on_s"]) == pytest.approx(np.trapezoid(running, t), abs=1e-9), x
        machines = [("em", "em.p_mechanical", "driveline.E_em")]
        if x["vehicle"] == "series":
            machines.append(("generator", None, "driveline.E_gen"))
        for name, column, exact in machines if x["vehicle"] != "conventional" else []:
            p = r[column] if column else r["generator.T_em"] * r["driveline.omega_gen"]
            motoring, generating = np.trapezoid(np.maximum(p, 0), t) / 1e6, np.trapezoid(np.maximum(-p, 0), t) / 1e6
            assert float(x[f"{name}_motoring_mj"]) == pytest.approx(motoring, rel=1e-9, abs=1e-12), x
            assert float(x[f"{name}_generating_mj"]) == pytest.approx(generating, rel=1e-9, abs=1e-12), x
            # the net of the rows is the Driveline's exact work, to the recording's resolution
            assert motoring - generating == pytest.approx(change(exact), rel=0.01, abs=1e-4), (x, name)
        if x["vehicle"] == "conventional":
            assert all(x[c] == "" for c in ACCOUNT_COLUMNS if c.startswith(("em_", "generator_", "regenerated", "battery"))), x
            # the Driveline's balance: work in = the ICE's (no machine) and the ratio changes'
            assert abs(float(x["account_residual"])) <= 0.005, x
            continue
        regen, generating = float(x["regenerated_braking_mj"]), float(x["em_generating_mj"])
        assert 0 <= regen <= generating + 1e-12, x
        if x["vehicle"] == "series":
            # (to the half intervals at the recorded points where the wheel's power is nought)
            assert regen == pytest.approx(generating, rel=1e-3), x
        i = r["battery.i_actual"]
        resistance = battery["n_modules"] * np.where(i >= 0, battery["R_module_discharge"], battery["R_module_charge"])
        joule = np.sum((resistance * i ** 2)[:-1] * np.diff(t)) / 1e6
        assert float(x["battery_loss_mj"]) == pytest.approx(change("battery.E_loss"), rel=1e-9), x
        assert float(x["battery_loss_mj"]) == pytest.approx(joule, rel=1e-6), (x, joule)
        residual = float(x["account_residual"])
        worst = max(worst, abs(residual))
        assert abs(residual) <= ACCOUNT_CLOSURE, x
    print(f"\nworst account residual of a hybrid: {100 * worst:.2f} % of the work in")


def preconditioning(start):
    """The summaries of the repeats in `start`/balanced_k, checked to start each at the SOC its
    predecessor (the run in `start` first) ended at and to stop at the first that balances."""
    repeats = sorted(start.glob("balanced_*"), key=lambda p: int(p.name.split("_")[1]))
    summaries = [next(csv.DictReader(open(p / "summary.csv"))) for p in repeats]
    previous = next(csv.DictReader(open(start / "summary.csv")))
    for k, r in enumerate(summaries):
        assert repeats[k].name == f"balanced_{k + 1}", repeats
        assert float(r["soc_start"]) == pytest.approx(float(previous["soc_end"]), rel=1e-12, abs=0), (start, k, r)
        balanced = abs(float(r["soc_end"]) - float(r["soc_start"])) <= 0.002
        assert not balanced or k == len(summaries) - 1, (start, k)
        previous = r
    assert 1 <= len(summaries) <= 3 and (balanced or len(summaries) == 3), (start, summaries)
    return summaries


def test_the_thesis_figures_are_the_thesis_s_and_the_difference_is_ours_minus_them(chapter3):
    out, table = chapter3
    series_cells = {}
    text = thesis_text()
    headings = re.compile(r"^\d\.\d(\.\d)? [A-Z]", re.M)
    for x in table:
        heading = THESIS_SECTIONS[x["thesis_source"]]
        start = text.index("\n" + heading + "\n")
        rest = text[start + len(heading) + 2:]
        following = headings.search(rest)
        section = rest[:following.start()] if following else rest
        # each section's text gives the NEDC figure, then the US06 one
        figures = [float(f) for f in re.findall(r"(\d\.\d+) l per 10 km", section)]
        assert len(figures) == 2, (heading, figures)
        thesis = figures[0] if x["cycle"] == "NEDC" else figures[1]
        assert float(x["thesis_l_per_10km"]) == thesis, (x, heading, figures)
        # ours: the SOC-balanced figure of a hybrid, the conventional car's raw one
        hybrid = x["vehicle"] != "conventional"
        ours = float(x["soc_balanced_l_per_10km"] if hybrid else x["fuel_l_per_10km"])
        assert x["ours_method"] == ("SAE J1711 balanced" if hybrid else "raw"), x
        assert float(x["ours_l_per_10km"]) == ours, x
        assert float(x["difference_l_per_10km"]) == pytest.approx(ours - thesis, abs=1e-12), x
        assert float(x["difference_pct"]) == pytest.approx(100 * (ours / thesis - 1), abs=1e-9), x
        # the series correction's spread over the three starts, from their summaries (none of
        # these 40 s runs has a figure from every start: the genset has not run from 0.75; the
        # spread's arithmetic is reproduce.rs's the_corrected_cell_gives_the_three_starts_their_spread_and_what_did_not_balance)
        d = run_dir(out, x)
        starts = [d / "soc_init_0.45", d, d / "soc_init_0.75"] if hybrid else []
        corrected = [next(csv.DictReader(open(p / "summary.csv")))["fuel_l_per_10km_soc_corrected"] for p in starts]
        if x["vehicle"] == "series" and all(corrected):
            c = np.array([float(v) for v in corrected])
            assert float(x["soc_corrected_spread_pct"]) == pytest.approx(100 * np.ptp(c) / c.mean(), rel=1e-9), x
        else:
            assert x["soc_corrected_spread_pct"] == "", x
        # the series car's preconditioning from each start: each repeat starts at the SOC its
        # predecessor (the run from the start first) ended at, and the figure is the corrected
        # one of the first repeat that ends within 0.002 of its start, the last; the last of
        # three where none does, the row then saying it did not balance
        if x["vehicle"] != "series":
            assert not list(d.glob("**/balanced_*")), x
            assert [x[c] for c in PRECONDITIONED_COLUMNS] == [""] * len(PRECONDITIONED_COLUMNS), x
            continue
        chains = [preconditioning(p) for p in starts]
        balanced_from_06 = chains[1][-1] if abs(float(chains[1][-1]["soc_end"]) - float(chains[1][-1]["soc_start"])) <= 0.002 else None
        assert x["soc_balanced_run_l_per_10km"] == ("" if balanced_from_06 is None else balanced_from_06["fuel_l_per_10km_soc_corrected"]), x
        assert x["soc_preconditioned_l_per_10km"] == chains[1][-1]["fuel_l_per_10km_soc_corrected"], x
        figures = [c[-1]["fuel_l_per_10km_soc_corrected"] for c in chains]
        if all(figures):
            f = np.array([float(v) for v in figures])
            assert (float(x["soc_preconditioned_min_l_per_10km"]), float(x["soc_preconditioned_max_l_per_10km"])) == (f.min(), f.max()), x
            assert float(x["soc_preconditioned_spread_pct"]) == pytest.approx(100 * np.ptp(f) / f.mean(), rel=1e-9), x
        else:
            assert x["soc_preconditioned_min_l_per_10km"] == x["soc_preconditioned_spread_pct"] == "", x
        residuals = [abs(float(c[-1]["soc_end"]) - float(c[-1]["soc_start"])) for c in chains]
        assert x["soc_preconditioned_balanced"] == str(max(residuals) <= 0.002).lower(), (x, residuals)
        assert float(x["soc_preconditioned_residual_max"]) == max(residuals), (x, residuals)
        assert int(x["soc_preconditioned_runs"]) == sum(len(c) for c in chains), x
        series_cells[(x["machines"], x["cycle"])] = [(soc, r) for soc, r in zip(("0.45", "0.6", "0.75"), residuals) if r > 0.002]
    md = (out / "chapter3.md").read_text()
    main, account = md.split("\nEnergy account")
    # a start that did not balance is named in the genset-corrected cell
    for (machines, cycle), off in series_cells.items():
        line = next(l for l in main.splitlines() if l.startswith(f"| series | series | {machines} | {cycle} |"))
        assert [soc for soc, _ in off] == re.findall(r"from ([0-9.]+): not balanced in 3 runs", line), (line, off)
    for x in table:
        machines = x["machines"] or "–"
        key = f"| {x['vehicle']} | {x['strategy']} | {machines} | {x['cycle']} |"
        d = float(x["difference_l_per_10km"])
        assert f"{key} " in main and f"| {float(x['thesis_l_per_10km']):.2f} ({x['thesis_source']}) | {d:+.3f} (" in main, key
        line = next(l for l in account.splitlines() if l.startswith(key))
        assert f"| {float(x['fuel_energy_mj']):.3f} | {float(x['ice_work_mj']):.3f} |" in line, line


def test_every_chapter3_column_is_documented(chapter3):
    """docs/cli.md's "Chapter 3's columns" names every chapter3.csv column beyond the summary's
    and the account's (each documented with their own)."""
    out, table = chapter3
    summary = next(csv.reader(open(run_dir(out, table[0]) / "summary.csv")))
    own = [c for c in table[0] if c not in summary and c not in ACCOUNT_COLUMNS]
    cli = (ROOT / "docs" / "cli.md").read_text()
    section = cli.split("## Chapter 3's columns", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"`([a-z0-9_]+)`", section))
    assert "soc_preconditioned_spread_pct" in own and [c for c in own if c not in documented] == [], own
