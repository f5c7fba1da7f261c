"""Master options measured against the monolithic reference: input extrapolation.

First 150 s of NEDC, parallel vehicle, Jacobi at 5 ms: with the inputs extrapolated linearly
to the middle of each step, the fuel and SOC errors against the reference (physics at 0.1 ms)
are smaller than with the inputs held (zero-order hold). Measured (2026-12-24): `jacobi-iterated`
fuel 1.6e-3 held, 5.7e-6 extrapolated, SOC 1.1e-4 and 3.5e-5; `jacobi` (one pass per step, which
extrapolates no output with direct feedthrough) fuel 2.3e-3 and 1.9e-3, SOC 8.6e-5 and 4.9e-5.
(At 0.1 s, where this was first measured, the vehicles with their engine start, slipping clutch
and sized machines are outside their step range: the summary warns above 10 ms.)
"""
import csv
import re

from conftest import FMU_DIR
from test_whole_vehicle import hev


def last_row(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return dict(zip(rows[0], map(float, rows[-1])))


def test_input_extrapolation_reduces_the_jacobi_error(tmp_path):
    ref = hev("reference", "--vehicle", "parallel", "--stop", 150, "--dt", 1e-4, "--fmu-dir", FMU_DIR)
    fuel_ref = float(re.search(r"fuel ([0-9.]+) l", ref).group(1))
    soc_ref = float(re.search(r"SOC end ([0-9.]+)", ref).group(1))
    for ordering in ("jacobi", "jacobi-iterated"):
        errors = {}
        for flag in ([], ["--extrapolate"]):
            out = tmp_path / ordering / ("x" if flag else "zoh")
            hev("simulate", "--vehicle", "parallel", "--stop", 150, "--step", 0.005, "--ordering", ordering,
                "--output-interval", 1, "--no-plots", "--out", out, "--fmu-dir", FMU_DIR, *flag)
            r = last_row(out / "results.csv")
            errors[bool(flag)] = (abs(r["engine.fuel_volume"] / fuel_ref - 1), abs(r["battery.SOC"] - soc_ref))
        print(ordering, errors)
        assert errors[True][0] < errors[False][0], (ordering, errors)
        assert errors[True][1] < errors[False][1], (ordering, errors)


def rows_at(path, times):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {round(float(r["time"]), 9): r for r in rows if round(float(r["time"]), 9) in times}


def test_no_ordering_moves_with_the_output_interval(tmp_path):
    """The output interval chooses which rows are written, not the numbers: 20 s of NEDC at 1 ms
    recorded every step and every 2 s give the same values at every whole 2 s, bit for bit, with
    every ordering (Gauss-Seidel moved by 2.7e-4 of the SOC's range in 60 s while it exchanged
    values before each row)."""
    times = {float(t) for t in range(2, 21, 2)}
    for ordering in ("gauss-seidel", "jacobi", "jacobi-iterated"):
        got = {}
        for interval in (0.001, 2):
            out = tmp_path / ordering / str(interval)
            hev("simulate", "--vehicle", "parallel", "--stop", 20, "--ordering", ordering, "--output-interval", interval,
                "--no-plots", "--out", out, "--fmu-dir", FMU_DIR)
            got[interval] = rows_at(out / "results.csv", times)
        assert set(got[0.001]) == set(got[2]) == times
        assert got[0.001] == got[2], ordering
