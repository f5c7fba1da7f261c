"""The hev command with bad input: each gives a clear error saying what and where, exits
non-zero, and leaves nothing half-written."""
import json
import os
import pathlib
import re
import shutil
import subprocess

import pytest

from conftest import FMU_DIR
from test_whole_vehicle import HEV


def run(*args):
    return subprocess.run([str(HEV), *map(str, args)], capture_output=True, text=True)


def test_reproduce_with_no_jobs_is_refused_before_any_work(tmp_path):
    r = run("reproduce", "chapter4", "--jobs", 0, "--cycles", "NEDC", "--stop", 5, "--out", tmp_path / "c4",
            "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0 and "--jobs" in r.stderr, r.stderr
    assert not (tmp_path / "c4").exists()


@pytest.mark.parametrize("experiment, flag, value", [
    ("shaft", "--stop", 10), ("shaft", "--output-interval", 0.5),
    ("convergence", "--step", 0.05), ("convergence", "--output-interval", 0.5),
])
def test_reproduce_refuses_a_step_setting_its_experiment_would_not_use(tmp_path, experiment, flag, value):
    # shaft runs NEDC's first 90 s with a row every step; convergence its own steps with a row
    # every second: a --stop, --step or --output-interval given to them was ignored (the study
    # ran, exit 0, with other settings than the ones asked for)
    r = subprocess.run([str(HEV), "reproduce", experiment, flag, str(value), "--out", str(tmp_path / "r"), "--fmu-dir", str(FMU_DIR)],
                       capture_output=True, text=True, timeout=20)
    assert r.returncode == 1 and f"hev: error: {flag} does not apply to {experiment}" in r.stderr, r.stderr
    assert not (tmp_path / "r").exists()


def test_unknown_strategy_is_named_with_the_known_ones(tmp_path):
    r = run("simulate", "--vehicle", "parallel", "--strategy", "teleport", "--stop", 1, "--out", tmp_path,
            "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0
    assert "teleport" in r.stderr and "excluding" in r.stderr, r.stderr
    assert not (tmp_path / "summary.txt").exists()


def test_malformed_cycle_file_names_file_and_line(tmp_path):
    bad = tmp_path / "my cycle.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,10\n2,fast\n")
    r = run("simulate", "--cycle", bad, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0
    # located by line and column; the cell itself is not shown (a file's bytes are not for a message)
    assert "my cycle.csv, line 4, column 2: speed_kmh is not a number" in r.stderr and "fast" not in r.stderr, r.stderr


def test_unknown_shipped_cycle_lists_the_shipped_ones(tmp_path):
    r = run("simulate", "--cycle", "ARTEMIS", "--out", tmp_path, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0
    assert "unknown cycle 'ARTEMIS'" in r.stderr and "NEDC" in r.stderr and "WLTC3b" in r.stderr, r.stderr


def test_unknown_vehicle_and_bad_override(tmp_path):
    r = run("simulate", "--vehicle", "tandem", "--out", tmp_path)
    assert r.returncode != 0 and "tandem" in r.stderr
    r = run("simulate", "--set", "controller.no_such_parameter=1", "--stop", 1, "--out", tmp_path,
            "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0 and "no_such_parameter" in r.stderr, r.stderr


def test_broken_ssp_is_refused(tmp_path):
    bad = tmp_path / "broken.ssp"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    r = run("run", bad, "--stop", 1, "--out", tmp_path / "out")
    assert r.returncode != 0 and "broken.ssp" in r.stderr, r.stderr


# Trace-miss reporting (FASTSim's tolerances, SAE J2951). Short user cycles: a launch to 15 km/h, and a gentle
# one (0 -> 10 km/h in 10 s) that the series car follows within every tolerance.
LAUNCH = "time_s,speed_kmh\n0,0\n2,0\n6,15\n20,15\n25,0\n30,0\n"
# (long enough at its cruise that the distance tolerance of 0.1 % is not a few centimetres)
GENTLE = "time_s,speed_kmh\n0,0\n2,0\n12,10\n212,10\n222,0\n227,0\n"
# A car that cannot move whatever its strategy: 100 t with a rolling resistance of 0.1 needs
# 98 kN at the wheels (the stick state at v = 0 holds it).
IMMOVABLE = ["--set", "driveline.m_vehicle=100000", "--set", "driveline.C_rr=0.1"]


def summary_row(path):
    import csv
    with open(path) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1, rows
    return rows[0]


def results(path):
    import csv
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in body), "a row of results.csv is incomplete"
    return header, body


def test_a_stranded_car_ends_the_run_naming_the_time_and_keeps_the_results(tmp_path):
    cycle = tmp_path / "launch.csv"
    cycle.write_text(LAUNCH)
    out = tmp_path / "out"
    r = run("simulate", "--vehicle", "parallel", "--cycle", cycle, *IMMOVABLE, "--out", out,
            "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode != 0
    # the demand passes 1 m/s at t = 2.96 s (the 3.0 s row); stranded 5 s later
    assert "stands still at t = 8.0 s" in r.stderr and "15 km/h" in r.stderr, r.stderr
    assert "results.csv" in r.stderr and "--allow-trace-miss" in r.stderr, r.stderr
    header, body = results(out / "results.csv")
    assert float(body[-1][0]) == 8.0 and len(body) == 81
    s = summary_row(out / "summary.csv")
    assert s["followed_trace"] == "false" and "stranded" in s["trace_miss"].split(";")
    assert float(s["stranded_at_s"]) == 8.0 and float(s["end_time_s"]) == 8.0
    assert float(s["planned_end_s"]) == 30.0
    text = (out / "summary.txt").read_text()
    assert "WARNING: the car stranded" in text and "t = 3.0 s" in text, text


def test_allow_trace_miss_goes_on_and_says_so(tmp_path):
    cycle = tmp_path / "launch.csv"
    cycle.write_text(LAUNCH)
    out = tmp_path / "out"
    r = run("simulate", "--vehicle", "parallel", "--cycle", cycle, *IMMOVABLE, "--allow-trace-miss",
            "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "WARNING: the car stranded" in r.stdout
    header, body = results(out / "results.csv")
    assert float(body[-1][0]) == 30.0
    text = (out / "summary.txt").read_text()
    warnings = [l for l in text.splitlines() if l.startswith("WARNING:")]
    assert any("stranded" in w for w in warnings), text
    assert any("speed error" in w for w in warnings) and any("distance" in w for w in warnings), text
    assert "followed the trace no" in text
    s = summary_row(out / "summary.csv")
    # stranded from t = 3.0 s until the demand falls below 1 m/s (23.8 s; the last row 23.7 s)
    assert float(s["stranded_s"]) == pytest.approx(20.7, abs=1e-6)
    assert float(s["distance_km"]) == 0.0 and float(s["distance_difference_pct"]) == -100.0
    # the cycle's distance: 4 s ramp to 15 km/h, 14 s at it, 5 s down
    assert float(s["cycle_distance_km"]) == pytest.approx(15 / 3.6 * (2 + 14 + 2.5) / 1e3, rel=1e-12)


def test_a_run_that_follows_the_trace_has_no_warning(tmp_path):
    cycle = tmp_path / "gentle.csv"
    cycle.write_text(GENTLE)
    out = tmp_path / "out"
    r = run("simulate", "--vehicle", "series", "--cycle", cycle, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    text = (out / "summary.txt").read_text()
    assert "WARNING" not in text and "followed the trace yes" in text, text
    s = summary_row(out / "summary.csv")
    assert s["followed_trace"] == "true" and s["trace_miss"] == ""
    assert float(s["cycle_distance_km"]) == pytest.approx(10 / 3.6 * (5 + 200 + 5) / 1e3, rel=1e-12)
    assert abs(float(s["distance_difference_pct"])) < 0.1
    assert float(s["speed_error_max_kmh"]) < 3.6 and float(s["time_outside_band_s"]) == 0.0
    assert abs(float(s["energy_audit_residual"])) < 1e-9
    # the old columns are still there, distance_km the distance driven
    assert float(s["distance_km"]) == pytest.approx(float(s["cycle_distance_km"]), rel=1e-3)
    assert s["end_time_s"] == s["planned_end_s"] == "227"


# Issue 11: everything checked before any work. Each case: the arguments, the exact error; the
# run exits 1 and --out is not even created.
BEFORE_ANY_WORK = [
    (["--set", "Controller.v_em_limit=3"],
     "hev: error: --set Controller.v_em_limit: the parallel vehicle has no component 'Controller' (did you mean "
     "'controller'?); its components are controller, engine, driveline, em, battery"),
    (["--set", "contoller.v_em_limit=3"], "(did you mean 'controller'?)"),
    (["--set", "controller.v_em_limt=3"],
     "hev: error: --set controller.v_em_limt: 'controller' (resources/Controller.fmu) has no parameter 'v_em_limt' "
     "(did you mean 'v_em_limit'?)"),
    (["--strategy", "conventional"],
     "hev: error: --strategy conventional does not fit the parallel vehicle (it takes excluding, mixed, ecms, mpc or replay)"),
    (["--vehicle", "conventional", "--strategy", "excluding"],
     "hev: error: --strategy excluding does not fit the conventional vehicle (it takes conventional)"),
    (["--set", "driveline.topology=3"], "hev: error: --set driveline.topology: the Driveline's topology is --vehicle's"),
    (["--set", "controller.cycle=US06"],
     "hev: error: --set controller.cycle: the cycle is --cycle's (the Controller's and the summary's one source)"),
    (["--set", "controller.strategy=mixed"], "hev: error: --set controller.strategy: the strategy is --strategy's"),
    (["--set", "controller.shaft_damping=TRUE"],
     "hev: error: --set controller.shaft_damping: the parameter is a Boolean, the value 'TRUE' is not (a Boolean takes true or false)"),
    (["--set", "controller.v_em_limit=nan"], "hev: error: 'controller.v_em_limit=nan': the value nan is not a finite number"),
    (["--set", "battery.SOC_init=7"], "hev: error: --set battery.SOC_init=7: outside the parameter's range"),
    (["--set", "battery.SOC_init=0.5", "--set", "battery.SOC_init=0.6"],
     "hev: error: --set battery.SOC_init is given twice (0.5 and 0.6): give it once"),
    (["--stop", "nan"], "hev: error: --stop NaN: expected a finite number above 0"),
    (["--stop=-1"], "hev: error: --stop -1: expected a finite number above 0"),
    (["--step", "inf"], "hev: error: --step inf: expected a finite number above 0"),
    (["--output-interval", "0"], "hev: error: --output-interval 0: expected a finite number above 0"),
    (["--output-interval", "nan"], "hev: error: --output-interval NaN: expected a finite number above 0"),
    (["--output-interval=-1"], "hev: error: --output-interval -1: expected a finite number above 0"),
    (["--step", "0.3", "--output-interval", "0.3", "--stop", "10"],
     "hev: error: --stop 10 s is not a whole number of --step 0.3 s steps (33.3333 steps): choose a step that divides it, or --stop 9.9"),
    (["--step", "1e-12"], "hev: error: the cycle's 1180 s at --step 1e-12 s is 1180000000000000 steps, "
     "more than the limit of 50000000 (--max-steps N raises it)"),
    (["--max-steps", "999", "--stop", "1"], "hev: error: --stop 1 s at --step 0.001 s is 1000 steps, more than the limit of 999"),
    (["--cycle", "/dev/zero"], "hev: error: cannot read the drive cycle /dev/zero: not a regular file"),
]


@pytest.mark.parametrize("args,error", BEFORE_ANY_WORK, ids=[" ".join(a) for a, _ in BEFORE_ANY_WORK])
def test_bad_input_is_refused_before_any_work(tmp_path, args, error):
    out = tmp_path / "out"
    r = run("simulate", *args, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1, r.stderr
    assert error in r.stderr, r.stderr
    assert not out.exists()


@pytest.mark.parametrize("text,error", [
    ("time_s,speed_kmh\n0,0\n1,5,3\n2,0\n",
     "c.csv, line 3: 3 fields, expected 2 (time_s,speed_kmh); a decimal comma? numbers take a decimal point"),
    ("time_s,speed_kmh\n-5,0\n0,0\n10,10\n", "c.csv, line 2: negative time -5 s (a cycle starts at 0 s or later)"),
    ("time_s,speed_kmh\n0,0\n10,1e300\n", "c.csv, line 3: speed 1e300 km/h is above 250 km/h, beyond any drive cycle"),
    ("time_s,speed_kmh\n0,0\n10000,100000\n", "c.csv, line 3: speed 100000 km/h is above 250 km/h"),
    ("time_s,speed_kmh\n0,0\n1,100\n", "c.csv, line 3: 27.8 m/s² from the previous point (0 km/h at 0 s to 100 km/h at 1 s)"),
    ("time_s,speed_kmh\n0,0\n1,nan\n", "c.csv, line 3, column 2: speed_kmh NaN is not finite"),
])
def test_implausible_cycles_are_refused_with_the_line(tmp_path, text, error):
    cycle = tmp_path / "c.csv"
    cycle.write_text(text)
    r = run("simulate", "--cycle", cycle, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1 and error in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_a_bom_cycle_from_excel_is_read(tmp_path):
    cycle = tmp_path / "excel.csv"
    cycle.write_bytes(b"\xef\xbb\xbftime_s,speed_kmh\r\n0,0\r\n\"2\",\"0\"\r\n")
    r = run("simulate", "--cycle", cycle, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "cycle              excel" in r.stdout


def test_a_coarse_step_warns(tmp_path):
    r = run("simulate", "--step", 2, "--output-interval", 2, "--stop", 4, "--out", tmp_path / "out",
            "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "hev: warning: --step 2 s is coarser than the cycle's resolution of 1 s" in r.stderr, r.stderr


@pytest.mark.parametrize("args,error", [
    (["--dt", "nan"], "hev: error: --dt NaN: expected a finite number above 0"),
    (["--dt", "0"], "hev: error: --dt 0: expected a finite number above 0"),
    (["--dt", "0.3", "--stop", "10"], "hev: error: 10 s is not a whole number of --dt 0.3 s steps"),
    (["--strategy", "series"], "hev: error: --strategy series does not fit the parallel vehicle"),
    # (without --out an output interval was not checked at all: accepted, and not used)
    (["--stop", "1", "--output-interval=-1"], "hev: error: --output-interval sets the rows of results.csv, which only --out writes"),
    (["--stop", "1", "--output-interval", "0.2"], "hev: error: --output-interval sets the rows of results.csv, which only --out writes"),
])
def test_reference_refuses_bad_numbers(args, error):
    r = run("reference", *args, "--fmu-dir", FMU_DIR)
    assert r.returncode == 1 and error in r.stderr, r.stderr


def test_a_reference_that_drives_no_distance_gives_no_nan_consumption(tmp_path):
    """(NEDC's first second, standing still: "fuel 0.000000 l = NaN l/10 km") The consumption
    over no distance is said not to be defined, as simulate's summary says it, on stdout and in
    summary.txt."""
    r = run("reference", "--stop", 1, "--dt", 0.001, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR)
    assert r.returncode == 0, r.stderr
    for text in (r.stdout, (tmp_path / "out" / "summary.txt").read_text()):
        assert "NaN" not in text and "fuel 0.000000 l, consumption not defined (no distance)" in text, text


def test_a_reference_or_a_run_into_simulates_out_leaves_none_of_its_summary_or_plots(tmp_path):
    """(a reference into an --out that a simulate had written left its summary.csv and plots,
    of a 2 s run, beside the reference's rows of 1 s; `hev run` left all four) The rows that
    take results.csv's place have no file of another run beside them."""
    out = tmp_path / "out"
    files = lambda: sorted(p.name for p in out.iterdir())
    for second, left in [(["reference", "--stop", 1, "--fmu-dir", FMU_DIR], ["results.csv", "summary.txt"]),
                         (["run", FMU_DIR / "Battery.fmu", "--stop", 1], ["results.csv"])]:
        r = run("simulate", "--stop", 2, "--out", out, "--fmu-dir", FMU_DIR)
        assert r.returncode == 0 and {"summary.csv", "summary.txt", "traces.png"} <= set(files()), r.stderr
        r = run(*second, "--out", out)
        assert r.returncode == 0, r.stderr
        assert files() == [".hev.lock", *left], (second[0], files())


def test_chapter4_refuses_an_unknown_cycle_before_any_work(tmp_path):
    r = run("reproduce", "chapter4", "--cycles", "NEDC,FOO", "--out", tmp_path / "out", "--fmu-dir", FMU_DIR)
    assert r.returncode == 1
    assert r.stderr.startswith("hev: error: --cycles: unknown cycle 'FOO'"), r.stderr
    assert not (tmp_path / "out").exists()


# Issue 11: outputs never lost. A signal stops the run at the next row: complete rows in
# results.csv, the summary says "interrupted", no plots, no unpacked FMU left, exit 128 + signal.
def start(out, tmp, *extra):
    import subprocess
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp))
    return subprocess.Popen([str(HEV), "simulate", "--cycle", "NEDC", "--out", str(out), "--fmu-dir", str(FMU_DIR), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_for_rows(path, n, proc, timeout=60):
    import time
    end = time.time() + timeout
    while time.time() < end:
        if path.exists() and path.read_bytes().count(b"\n") > n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"no progress in {path}")


@pytest.mark.parametrize("sig,code,name", [(2, 130, "SIGINT"), (15, 143, "SIGTERM")])
def test_a_signal_stops_the_run_and_keeps_complete_rows(tmp_path, sig, code, name):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    # an earlier run's plots, which would not describe these results
    out.mkdir()
    (out / "traces.png").write_bytes(b"old")
    p = start(out, tmp)
    wait_for_rows(out / "results.csv.partial", 20, p)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == code, stderr
    header, body = results(out / "results.csv")
    t_end = float(body[-1][0])
    assert 2.0 <= t_end < 1180.0
    assert f"interrupted by {name} at t = {round(t_end, 9):g} s" in stderr, stderr
    text = (out / "summary.txt").read_text()
    assert f"WARNING: interrupted at t = {round(t_end, 9):g} s by {name}, of 1180 s planned" in text, text
    assert "followed the trace no" in text
    s = summary_row(out / "summary.csv")
    assert "interrupted" in s["trace_miss"].split(";") and float(s["end_time_s"]) == t_end
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv", "summary.csv", "summary.txt"]
    assert list(tmp.iterdir()) == [], "unpacked FMUs left behind"


def test_a_second_run_into_one_out_is_refused(tmp_path):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    first = start(out, tmp, "--no-plots")
    wait_for_rows(out / "results.csv.partial", 5, first)
    r = run("simulate", "--cycle", "NEDC", "--stop", 1, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert r.stderr.startswith(f"hev: error: another hev run is writing into {out} (it holds {out}/.hev.lock)"), r.stderr
    first.send_signal(15)
    first.communicate(timeout=60)
    assert first.returncode == 143
    results(out / "results.csv")  # the first run's rows, complete
    # the lock is free again
    r = run("simulate", "--stop", 1, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr


def test_a_run_failing_at_initialization_keeps_the_earlier_results(tmp_path):
    out = tmp_path / "out"
    r = run("simulate", "--stop", 1, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    before = {n: (out / n).read_bytes() for n in ("results.csv", "summary.txt", "summary.csv")}
    # a split schedule that does not exist: the Controller refuses it at initialization
    r = run("simulate", "--strategy", "replay", "--set", f"controller.split_schedule={tmp_path}/none.csv", "--stop", 1,
            "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1 and "none.csv" in r.stderr, r.stderr
    assert {n: (out / n).read_bytes() for n in before} == before
    assert not (out / "results.csv.partial").exists()


# Issue 11: archives trusted no further than they should be (hev run).
def ssd(components, connections="", params=""):
    comps = "".join(
        f'<ssd:Component name="{n}" type="application/x-fmu-sharedlibrary" source="{s}">{params if i == 0 else ""}</ssd:Component>'
        for i, (n, s) in enumerate(components))
    return ('<?xml version="1.0" encoding="UTF-8"?>'
            '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
            'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="t">'
            f'<ssd:System name="t"><ssd:Elements>{comps}</ssd:Elements>'
            f'<ssd:Connections>{connections}</ssd:Connections></ssd:System>'
            '<ssd:DefaultExperiment startTime="0.0" stopTime="1.0"/></ssd:SystemStructureDescription>')


def write_ssp(path, text, fmus=(("resources/Battery.fmu", None),)):
    import zipfile
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", text)
        for name, data in fmus:
            z.writestr(name, data if data is not None else (FMU_DIR / "Battery.fmu").read_bytes(), zipfile.ZIP_STORED)
    return path


def param(name, kind, value):
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p">'
            f'<ssv:Parameters><ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter></ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


BATTERY = ("battery", "resources/Battery.fmu")
TWICE = ('<ssd:Connection startElement="a" startConnector="i_actual" endElement="b" endConnector="i_batt"/>'
         '<ssd:Connection startElement="b" startConnector="i_actual" endElement="b" endConnector="i_batt"/>')
BAD_SSPS = [
    ("duplicate", ssd([BATTERY, BATTERY]), "SystemStructure.ssd: two components are named 'battery' (names must be unique)"),
    ("twice", ssd([("a", BATTERY[1]), ("b", BATTERY[1])], TWICE),
     "SystemStructure.ssd: the input b.i_batt is connected twice (from a.i_actual and from b.i_actual); an input takes one source"),
    ("maybe", ssd([BATTERY], params=param("flag", "Boolean", "maybe")),
     "SystemStructure.ssd: parameter 'flag' of 'battery': bad value 'maybe'"),
    ("TRUE", ssd([BATTERY], params=param("flag", "Boolean", "TRUE")), "bad value 'TRUE'"),
]


@pytest.mark.parametrize("name,text,error", BAD_SSPS, ids=[b[0] for b in BAD_SSPS])
def test_a_bad_system_is_refused(tmp_path, name, text, error):
    path = write_ssp(tmp_path / "s.ssp", text)
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1 and error in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_a_component_name_with_a_comma_and_quotes_is_quoted_and_read_back_by_pandas(tmp_path):
    import pandas as pd
    # (in the XML attribute, &quot; is the quote)
    path = write_ssp(tmp_path / "s.ssp", ssd([("bat,&quot;1&quot;", BATTERY[1]), ("plain", BATTERY[1])]))
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "out" / "results.csv").read_text()
    # RFC 4180: the field quoted, its quotes doubled; the plain component's columns unquoted
    assert '"bat,""1"".SOC"' in text.splitlines()[0] and ",plain.SOC," in text.splitlines()[0] + ",", text.splitlines()[0]
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert 'bat,"1".SOC' in df.columns and "plain.SOC" in df.columns
    # both components are the same battery: the same values, each under its own name
    assert (df['bat,"1".SOC'] == df["plain.SOC"]).all() and df["time"].iloc[-1] == 1.0
    assert df['bat,"1".SOC'].iloc[0] == 0.6


@pytest.mark.parametrize("column", ["time", "battery.SOC"])
def test_a_column_name_twice_is_refused(tmp_path, column):
    connector = (f'<ssd:Connectors><ssd:Connector name="{column}" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>'
                 '<ssd:Elements>')
    text = ssd([BATTERY], f'<ssd:Connection startElement="battery" startConnector="SOC" endConnector="{column}"/>')
    text = text.replace("<ssd:Elements>", connector, 1).replace(
        'xmlns:ssv=', 'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv=', 1)
    path = write_ssp(tmp_path / "s.ssp", text)
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert r.stderr.startswith(f"hev: error: {path}: two results.csv columns would be named '{column}'"), r.stderr
    assert not (tmp_path / "out").exists()


def test_a_dotted_component_name_is_recorded(tmp_path):
    path = write_ssp(tmp_path / "s.ssp", ssd([("pack.1", BATTERY[1])]))
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    header, body = results(tmp_path / "out" / "results.csv")
    assert "pack.1.SOC" in header and float(body[-1][0]) == 1.0


def test_the_step_limit_counts_the_steps_from_the_start_time(tmp_path):
    """A system from t = 1 s to 3 s at 1 ms is (3 - 1) / 0.001 = 2000 steps: within
    --max-steps 2000, over --max-steps 1999, and results.csv runs from 1 s to 3 s."""
    text = ssd([BATTERY]).replace('startTime="0.0" stopTime="1.0"', 'startTime="1.0" stopTime="3.0"')
    path = write_ssp(tmp_path / "s.ssp", text)
    r = run("run", path, "--step", 0.001, "--max-steps", 2000, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("2000 steps to t = 3 s;"), r.stdout
    header, body = results(tmp_path / "out" / "results.csv")
    assert float(body[0][0]) == 1.0 and float(body[-1][0]) == 3.0
    r = run("run", path, "--step", 0.001, "--max-steps", 1999, "--out", tmp_path / "refused")
    assert r.returncode == 1
    assert "the SSP's stopTime 3 s from 1 s at --step 0.001 s is 2000 steps, more than the limit of 1999" in r.stderr, r.stderr
    assert not (tmp_path / "refused").exists()


def test_a_truncated_ssp_is_reported_as_truncated(tmp_path):
    import struct
    whole = write_ssp(tmp_path / "whole.ssp", ssd([BATTERY])).read_bytes()
    cut = tmp_path / "cut.ssp"
    # cut just before the archive's own central directory: the FMU stored last is whole, and
    # a reader that searches for any directory finds the FMU's
    eocd = whole.rindex(b"PK\x05\x06")
    cd_offset = struct.unpack("<I", whole[eocd + 16:eocd + 20])[0]
    cut.write_bytes(whole[:cd_offset])
    r = run("run", cut, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "cut.ssp: the .ssp archive is truncated or damaged: its own directory is missing" in r.stderr, r.stderr
    cut.write_bytes(whole[: len(whole) // 2])
    r = run("run", cut, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "cut.ssp: not a valid .ssp (zip) archive, or a truncated one" in r.stderr, r.stderr


def test_a_model_identifier_outside_the_fmu_is_refused(tmp_path):
    import io
    import zipfile
    buf = io.BytesIO()
    with zipfile.ZipFile(FMU_DIR / "Battery.fmu") as src, zipfile.ZipFile(buf, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelIdentifier="Battery"', b'modelIdentifier="../../../../tmp/evil"')
            dst.writestr(item, data)
    path = write_ssp(tmp_path / "s.ssp", ssd([BATTERY]), [("resources/Battery.fmu", buf.getvalue())])
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "the modelIdentifier '../../../../tmp/evil' is not a plain file name" in r.stderr, r.stderr


def test_a_zip_bomb_system_structure_is_refused(tmp_path):
    # 20 MB of XML whitespace, about 20 kB compressed
    text = ssd([BATTERY]).replace("<ssd:System ", " " * (20 << 20) + "<ssd:System ", 1)
    path = write_ssp(tmp_path / "bomb.ssp", text)
    assert path.stat().st_size < 2 << 20
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "SystemStructure.ssd is more than the limit of 16777216 bytes" in r.stderr, r.stderr


def test_a_cycle_of_1e12_s_is_refused_before_any_work(tmp_path):
    cycle = tmp_path / "long.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n1e12,0\n")
    r = run("simulate", "--cycle", cycle, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert r.stderr == ("hev: error: the cycle's 1000000000000 s at --step 0.001 s is 1000000000000000 steps, more than the "
                        "limit of 50000000 (--max-steps N raises it)\n"), r.stderr
    assert not (tmp_path / "out").exists()
    r = run("reference", "--cycle", cycle, "--fmu-dir", FMU_DIR)
    assert r.returncode == 1
    assert r.stderr == ("hev: error: 1000000000000 s at --dt 0.0001 s is 10000000000000000 steps, more than the limit of "
                        "50000000 (--max-steps N raises it)\n"), r.stderr


def test_an_ssp_stop_time_of_1e12_s_is_refused_before_any_work(tmp_path):
    path = write_ssp(tmp_path / "s.ssp", ssd([BATTERY]).replace('stopTime="1.0"', 'stopTime="1e12"'))
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert ("hev: error: the SSP's stopTime 1000000000000 s from 0 s at --step 0.001 s is 1000000000000000 steps, more "
            "than the limit of 50000000") in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_an_fmus_stop_time_beyond_a_double_is_named_as_such(tmp_path):
    # a stopTime whose text overflows a double reads as infinite: said so (before: "the FMU's
    # stopTime inf s is not after the start time 0 s")
    import zipfile
    fmu = tmp_path / "Battery.fmu"
    with zipfile.ZipFile(FMU_DIR / "Battery.fmu") as src, zipfile.ZipFile(fmu, "w") as dst:
        for i in src.infolist():
            data = src.read(i)
            if i.filename == "modelDescription.xml":
                data = re.sub(rb'stopTime="[^"]*"', b'stopTime="1e400"', data, count=1)
            dst.writestr(i, data)
    r = run("run", fmu, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "hev: error: the FMU's stopTime is not a finite number (its text overflows a double, above 1.8e308)" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_a_start_time_in_a_message_is_written_to_its_size(tmp_path):
    # (before: -1e308 written out with its 308 digits)
    path = write_ssp(tmp_path / "s.ssp", ssd([BATTERY]).replace('startTime="0.0" stopTime="1.0"', 'startTime="-1e308" stopTime="1.0"'))
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 1
    assert "hev: error: the SSP's stopTime 1 s from -1e308 s at --step 0.001 s is inf steps" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args,error", [
    (["--stop", "nan"], "hev: error: --stop NaN: expected a finite number above 0"),
    (["--step", "0.3"], "hev: error: --output-interval 0.1 s is not a whole number of --step 0.3 s steps"),
    (["--step", "0.3", "--output-interval", "0.3"], "hev: error: the SSP's stopTime 1 s from 0 s is not a whole number of --step 0.3 s steps"),
    (["--step", "1e-9"], "more than the limit of 50000000 (--max-steps N raises it)"),
])
def test_run_checks_its_numbers_first(tmp_path, args, error):
    path = write_ssp(tmp_path / "s.ssp", ssd([BATTERY]))
    r = run("run", path, *args, "--out", tmp_path / "out")
    assert r.returncode == 1 and error in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args,error", [
    (["--strategy", "replay", "--set", "controller.split_schedule=/dev/zero"],
     "cannot read the split schedule /dev/zero: not a regular file"),
    (["--set", "battery.ocv_table=/dev/urandom"], "cannot read the OCV table /dev/urandom: not a regular file"),
])
def test_devices_are_refused_by_the_fmus_with_a_message(tmp_path, args, error):
    r = run("simulate", *args, "--stop", 1, "--out", tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1 and error in r.stderr, r.stderr
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_fifo_cycle_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "cycle.csv"
    os.mkfifo(fifo)
    r = subprocess.run([str(HEV), "simulate", "--cycle", str(fifo), "--out", str(tmp_path / "out"), "--fmu-dir", str(FMU_DIR)],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1
    assert f"hev: error: cannot read the drive cycle {fifo}: not a regular file" in r.stderr, r.stderr


def test_a_signal_between_rows_stops_at_the_current_step(tmp_path):
    import time
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    # a row every 1000 s: the signal comes between rows
    p = start(out, tmp, "--no-plots", "--output-interval", "1000")
    while not (out / "results.csv.partial").exists():  # (the rows are buffered: none on disk yet)
        assert p.poll() is None
        time.sleep(0.05)
    time.sleep(1.0)
    sent = time.time()
    p.send_signal(2)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert time.time() - sent < 5.0
    header, body = results(out / "results.csv")
    assert [float(r[0]) for r in body][0] == 0.0 and len(body) == 2
    assert 0.0 < float(body[-1][0]) < 1000.0


def test_after_a_sigkill_the_old_results_stay_and_the_next_run_sweeps_the_unpacked_fmus(tmp_path):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    r = subprocess.run([str(HEV), "simulate", "--stop", "1", "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    before = (out / "results.csv").read_bytes()
    p = start(out, tmp, "--no-plots")
    wait_for_rows(out / "results.csv.partial", 20, p)
    p.kill()
    p.communicate(timeout=60)
    # SIGKILL cannot be handled: the earlier results are intact, the partial file is beside them
    assert (out / "results.csv").read_bytes() == before
    # the FMUs were unpacked by the process that ran them, hev's supervised child, which the
    # kernel kills with its parent (hev_master::supervise): wait until it is gone
    left = [d.name for d in tmp.iterdir()]
    assert left and all(n.startswith("cosim-fmu-") for n in left), left
    import time
    for pid in {int(n.split("-")[2]) for n in left}:
        end = time.time() + 30
        while os.path.exists(f"/proc/{pid}") and time.time() < end:
            time.sleep(0.05)
        assert not os.path.exists(f"/proc/{pid}"), pid
    # the next run removes what the killed one left behind
    r = subprocess.run([str(HEV), "simulate", "--stop", "1", "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert list(tmp.iterdir()) == []
    assert not (out / "results.csv.partial").exists()  # the next run's own, renamed


# The monolithic reference keeps its outputs as simulate does (lock, results.csv
# written as .partial and renamed, signals stop it with complete rows and a summary saying so).
def start_reference(out, *extra):
    return subprocess.Popen([str(HEV), "reference", "--dt", "1e-4", "--out", str(out), "--fmu-dir", str(FMU_DIR), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("sig,code,name", [(2, 130, "SIGINT"), (15, 143, "SIGTERM")])
def test_a_signal_stops_the_reference_and_keeps_complete_rows(tmp_path, sig, code, name):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.txt").write_text("an earlier run's")
    p = start_reference(out)
    wait_for_rows(out / "results.csv.partial", 20, p)
    # the folder is locked while it runs
    r = run("reference", "--stop", 1, "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 1
    assert r.stderr.startswith(f"hev: error: another hev run is writing into {out} (it holds {out}/.hev.lock)"), r.stderr
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == code, stderr
    header, body = results(out / "results.csv")
    assert header[:3] == ["time", "controller.v_demand", "driveline.v_vehicle"] and "battery.SOC" in header
    t_end = float(body[-1][0])
    assert 2.0 <= t_end < 1180.0 and float(body[0][0]) == 0.0
    assert f"hev: error: interrupted by {name} at t = {round(t_end, 9):g} s: {out}/results.csv has the complete rows" in stderr, stderr
    text = (out / "summary.txt").read_text()
    assert text.startswith(f"monolithic parallel excluding NEDC: t = {round(t_end, 9):g} s,"), text
    assert f"WARNING: interrupted at t = {round(t_end, 9):g} s by {name}, of 1180 s planned" in text, text
    assert text in stdout
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv", "summary.txt"]


def test_a_signal_stops_a_reference_without_out_with_its_figures_so_far(tmp_path):
    import time
    p = subprocess.Popen([str(HEV), "reference", "--dt", "1e-4", "--fmu-dir", str(FMU_DIR)], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    assert p.poll() is None
    p.send_signal(15)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 143, stderr
    t_end = float(stdout.split("t = ")[1].split(" s,")[0])
    assert 0.0 < t_end < 1180.0
    assert f"WARNING: interrupted at t = {t_end:g} s by SIGTERM, of 1180 s planned" in stdout, stdout
    assert stderr.endswith(f"hev: error: interrupted by SIGTERM at t = {t_end:g} s (no --out: nothing written)\n"), stderr
    assert list(tmp_path.iterdir()) == []


def test_a_reference_failing_before_its_first_row_keeps_the_earlier_results(tmp_path):
    out = tmp_path / "out"
    r = run("reference", "--stop", 2, "--dt", "1e-3", "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 0, r.stderr
    header, body = results(out / "results.csv")
    assert len(body) == 21 and float(body[-1][0]) == 2.0
    # the results are the printed run's: the distance at the end, in metres and km
    assert f"distance {float(body[-1][header.index('driveline.distance')]) / 1e3:.4f} km" in r.stdout
    before = {n: (out / n).read_bytes() for n in ("results.csv", "summary.txt")}
    r = run("reference", "--strategy", "replay", "--set", f"controller.split_schedule={tmp_path}/none.csv", "--stop", 2,
            "--dt", "1e-3", "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 1 and "none.csv" in r.stderr, r.stderr
    assert {n: (out / n).read_bytes() for n in before} == before
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv", "summary.txt"]


def test_the_references_results_are_the_cosimulations_columns_row_by_row(tmp_path):
    """At the co-simulation's step (1 ms, Gauss-Seidel) the reference runs the FMUs' own order and
    held inputs: its results.csv, under the co-simulation's names, agrees with simulate's row by
    row (measured over NEDC's first 200 s: speed 1.3e-6 m/s, distance 4e-6 m, SOC 4e-8, fuel
    1.6e-8 l; the ICE speed 0.11 rad/s in the engine's start transients; only the master's
    exchange at each recorded row differs)."""
    import pandas as pd
    args = ["--stop", 200, "--fmu-dir", FMU_DIR]
    assert run("simulate", *args, "--step", 1e-3, "--out", tmp_path / "co", "--no-plots").returncode == 0
    assert run("reference", *args, "--dt", 1e-3, "--out", tmp_path / "ref").returncode == 0
    co, ref = pd.read_csv(tmp_path / "co" / "results.csv"), pd.read_csv(tmp_path / "ref" / "results.csv")
    assert set(ref.columns) <= set(co.columns), set(ref.columns) - set(co.columns)
    assert len(ref) == len(co) == 2001 and (ref["time"] == co["time"]).all()
    assert ref["engine.fuel_volume"].iloc[-1] > 0.01 and ref["driveline.omega_ice"].max() > 100  # the engine ran
    tolerance = {"controller.v_demand": 0.0, "driveline.v_vehicle": 1e-5, "driveline.distance": 1e-4, "battery.SOC": 1e-6,
                 "engine.fuel_volume": 1e-6, "driveline.omega_ice": 1.0, "controller.S_ice": 1e-4, "controller.S_em": 1e-4}
    assert set(tolerance) == set(ref.columns) - {"time"}
    for c, tol in tolerance.items():
        assert (ref[c] - co[c]).abs().max() <= tol, (c, (ref[c] - co[c]).abs().max())


# A full disk. A file-size limit (RLIMIT_FSIZE, no root needed) makes a write fail
# mid-run with EFBIG (hev ignores SIGXFSZ): the run says nothing of it is kept, and nothing is.
# The limit is above the largest FMU library unpacked (1.4 MB) and far below results.csv.
FSIZE = 3 << 20


def limited(limit):
    import resource
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_full_disk_keeps_nothing_of_the_run_and_says_so(tmp_path):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    r = run("simulate", "--stop", 1, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    before = {n: (out / n).read_bytes() for n in ("results.csv", "summary.txt", "summary.csv")}
    # rows every 1 ms: about 0.5 MB per simulated second
    r = subprocess.run([str(HEV), "simulate", "--stop", "60", "--output-interval", "0.001", "--out", str(out), "--fmu-dir",
                        str(FMU_DIR), "--no-plots"], capture_output=True, text=True, env=env, preexec_fn=limited(FSIZE))
    assert r.returncode == 1, r.stderr
    assert r.stderr.endswith(f"hev: error: writing {out}/results.csv.partial failed: File too large (os error 27); nothing of "
                             f"this run is kept ({out}/results.csv and the summary are as before the run)\n"), r.stderr
    assert {n: (out / n).read_bytes() for n in before} == before
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv", "summary.csv", "summary.txt"]
    assert list(tmp.iterdir()) == [], "unpacked FMUs left behind"


@pytest.mark.parametrize("command", ["run", "reference"])
def test_a_full_disk_keeps_nothing_of_a_system_run_or_a_reference_run(tmp_path, command):
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    if command == "run":
        args = [command, write_ssp(tmp_path / "s.ssp", ssd([BATTERY])), "--out", out]
        long = ["--stop", 3000, "--output-interval", 0.001]  # about 0.3 MB per simulated second
        kept, unchanged = ["results.csv"], f"{out}/results.csv is as before the run"
    else:
        args = [command, "--dt", 1e-3, "--fmu-dir", FMU_DIR, "--out", out]
        long = ["--output-interval", 0.001]  # about 0.1 MB per simulated second
        kept, unchanged = ["results.csv", "summary.txt"], f"{out}/results.csv and the summary are as before the run"
    r = run(*args, "--stop", 1)
    assert r.returncode == 0, r.stderr
    before = {n: (out / n).read_bytes() for n in kept}
    r = subprocess.run([str(HEV), *map(str, args + long)], capture_output=True, text=True, env=env, preexec_fn=limited(FSIZE))
    assert r.returncode == 1, r.stderr
    assert r.stderr.endswith(f"hev: error: writing {out}/results.csv.partial failed: File too large (os error 27); nothing of "
                             f"this run is kept ({unchanged})\n"), r.stderr
    assert {n: (out / n).read_bytes() for n in before} == before
    assert sorted(p.name for p in out.iterdir()) == sorted([".hev.lock", *kept])
    assert list(tmp.iterdir()) == [], "unpacked FMUs left behind"


def test_a_full_disk_in_a_sweep_keeps_no_half_written_results(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstop = 30.0\noutput_interval = 0.001\nresults = true\n\n'
                    '[grid]\nstrategy = ["excluding", "mixed"]\n')
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                       capture_output=True, text=True, preexec_fn=limited(FSIZE))
    with open(out / "sweep.csv", newline="") as f:
        import csv
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    for row in rows:
        d = out / "runs" / row["run_id"]
        assert row["status"] == "error", row
        assert row["error"] == (f"writing {d}/results.csv.partial failed: File too large (os error 27); nothing of this run is "
                                f"kept ({d}/results.csv is as before the run)"), row["error"]
        assert not d.exists() or list(d.iterdir()) == []
    assert "2 runs (2 run now): 0 ok, 2 failed" in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("blocked, left, says", [
    ("summary.partial", [], "no summary and no plots"),
    ("traces.partial", ["summary.csv", "summary.txt"], "its summary, no plots"),
])
def test_a_summary_or_plot_that_cannot_be_written_leaves_no_earlier_one_beside_the_results(tmp_path, blocked, left, says):
    """A write that fails after results.csv is this run's (here a folder where the summary's or
    a plot's temporary file goes; a disk that fills then does the same) leaves no summary or
    plot of the earlier run beside the new rows: they described another run."""
    out = tmp_path / "out"
    r = run("simulate", "--stop", 20, "--out", out, "--fmu-dir", FMU_DIR, "--strategy", "excluding")
    assert r.returncode == 0, r.stderr
    assert "traces.png" in {p.name for p in out.iterdir()}
    (out / blocked).mkdir()
    r = run("simulate", "--stop", 20, "--out", out, "--fmu-dir", FMU_DIR, "--strategy", "ecms")
    assert r.returncode == 1, r.stderr
    assert f"{out}/{blocked} is a folder" in r.stderr and f"{out}/results.csv holds this run's rows, with {says} (those of an earlier run removed" in r.stderr, r.stderr
    assert "is as before" not in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted([".hev.lock", "results.csv", blocked, *left])
    if left:
        assert "ecms" in (out / "summary.txt").read_text()


def test_a_reference_summary_that_cannot_be_written_leaves_no_earlier_one(tmp_path):
    """`hev reference`, as simulate: the earlier summary.txt is not left beside new rows."""
    out = tmp_path / "out"
    r = run("reference", "--stop", 5, "--dt", 0.01, "--fmu-dir", FMU_DIR, "--out", out)
    assert r.returncode == 0, r.stderr
    (out / "summary.partial").mkdir()
    r = run("reference", "--stop", 6, "--dt", 0.01, "--fmu-dir", FMU_DIR, "--out", out)
    assert r.returncode == 1, r.stderr
    assert f"{out}/results.csv holds this run's rows, with no summary (those of an earlier run removed" in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv", "summary.partial"]


def test_a_full_disk_keeps_a_sweeps_earlier_plots_whole(tmp_path):
    """A plot that cannot be written (EFBIG under a file-size limit below a PNG's size) leaves
    the earlier plot as it was, says so, and leaves no half-written picture."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstrategy = "excluding"\nstop = 20.0\nstep = 0.01\n\n[grid]\n"engine.V_d" = [1.0, 1.3]\n')
    out = tmp_path / "out"
    args = [str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(FMU_DIR), "--jobs", "1"]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    before = (out / "fuel_vs_engine.V_d.png").read_bytes()
    assert len(before) > 40_000
    r = subprocess.run(args, capture_output=True, text=True, preexec_fn=limited(20_000))
    assert r.returncode == 1, r.stderr
    assert f"writing {out}/fuel_vs_engine.V_d.partial failed: File too large (os error 27); {out}/fuel_vs_engine.V_d.png is as before" in r.stderr, r.stderr
    assert (out / "fuel_vs_engine.V_d.png").read_bytes() == before
    assert not (out / "fuel_vs_engine.V_d.partial").exists()


def test_a_full_disk_under_export_ssp_names_the_archive_and_keeps_none_of_it(tmp_path):
    """An archive that cannot be written is named, with its error, once (no stray message from
    the zip writer), and nothing half-written is left."""
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "export-ssp", "--out", str(out), "--fmu-dir", str(FMU_DIR)], capture_output=True, text=True,
                       preexec_fn=limited(FSIZE))
    assert r.returncode == 1, r.stderr
    assert r.stderr == (f"hev: error: writing {out}/parallel.ssp.partial failed: File too large (os error 27); "
                        f"{out}/parallel.ssp is as before\n"), r.stderr
    assert list(out.iterdir()) == []


def test_a_full_temporary_folder_names_it_and_leaves_nothing_there(tmp_path):
    """Unpacking an FMU into a $TMPDIR that has no room (EFBIG under a file-size limit below
    the libraries' size) names the file it was writing, in that folder, and removes what it
    unpacked."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    r = subprocess.run([str(HEV), "simulate", "--stop", "1", "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                       capture_output=True, text=True, env=env, preexec_fn=limited(100_000))
    assert r.returncode == 1, r.stderr
    assert re.search(rf"extracting 'binaries/linux64/\w+\.so' to {tmp}/cosim-fmu-[^/]+/binaries/linux64/\w+\.so: File too large", r.stderr), r.stderr
    assert list(tmp.iterdir()) == [], "unpacked FMUs left behind"
    assert not (out / "results.csv").exists()


def test_an_address_space_limit_ends_hev_with_a_message_never_a_panic(tmp_path):
    """Under `ulimit -v` from where the loader can start hev (8 MB) to where the run succeeds,
    hev ends with an error that says what could not be had (a thread, a library's mapping, an
    allocation: the supervisor names the crash, or Rust's runtime its "memory allocation of N
    bytes failed" where the allocation that fails is the supervising process's own, which then
    aborts: where that falls moves with the address space's layout from run to run) or
    succeeds; never a panic (the supervisor's reader thread that could not start panicked at
    10-11 MB). The one panic accepted is the Rust runtime's own before `main`, where the
    loader mapped the executable but no room is left for the main thread's signal stack
    ("failed to allocate an alternative stack: Cannot allocate memory", then an abort): no code
    of hev's has run, and whether a megabyte of the scan falls there moves with the
    executable's size (at 9 MB after a 10 KB larger build)."""
    import resource
    out = tmp_path / "out"
    ends = []
    for mb in range(8, 25):
        limit = mb << 20
        r = subprocess.run([str(HEV), "simulate", "--stop", "1", "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                           capture_output=True, text=True, timeout=60,
                           preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)))
        runtime = re.search(r"panicked at \S*/std/src/sys/pal/unix/stack_overflow\.rs:\d+:\d+:\nfailed to allocate an alternative stack: Cannot allocate memory", r.stderr)
        assert ("panicked" not in r.stderr or runtime) and r.returncode != 101, (mb, r.stderr)
        said = "error" in r.stderr or re.search(r"memory allocation of \d+ bytes failed", r.stderr) or runtime
        assert r.returncode == 0 or said, (mb, r.returncode, r.stderr)
        ends.append(r.returncode)
    assert ends[-1] == 0, "no run succeeded under 24 MB: the scan no longer reaches a working limit"


def test_a_sweep_finds_its_fmus_as_every_command_does(tmp_path):
    """Without --fmu-dir, `hev sweep` and `hev sweep-case` take the FMUs from $HEV_FMU_DIR (or
    beside the executable), as `hev simulate` does, never from a path fixed at build time."""
    fmus = tmp_path / "fmus"
    shutil.copytree(FMU_DIR, fmus)
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstop = 5.0\n\n[grid]\nstrategy = ["excluding", "mixed"]\n')
    env = {**os.environ, "HEV_FMU_DIR": str(fmus)}
    r = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(tmp_path / "out"), "--plan"], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert pathlib.Path(json.loads(r.stdout)["fmu_dir"]) == fmus.resolve()
    empty = tmp_path / "empty"
    empty.mkdir()
    r = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(tmp_path / "out2"), "--plan"], capture_output=True, text=True,
                       env={**os.environ, "HEV_FMU_DIR": str(empty)})
    assert r.returncode != 0 and str(empty) in r.stderr, r.stderr


def test_a_sweep_draws_its_plots_unless_told_not_to(tmp_path):
    """`hev sweep` draws the fuel against each numeric axis (fuel_vs_<axis>.png); with
    --no-plots it draws none."""
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstop = 30.0\n\n[grid]\n"controller.v_em_limit" = [5.0, 10.0]\n')
    for flags, drawn in [([], True), (["--no-plots"], False)]:
        out = tmp_path / f"out{len(flags)}"
        r = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(FMU_DIR), *flags], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        pngs = sorted(p.name for p in out.glob("*.png"))
        assert ("fuel_vs_controller.v_em_limit.png" in pngs) == drawn, (flags, pngs)
        if not drawn:
            assert pngs == [], pngs


def _mem_available():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    return None


# A custom cycle of 500 000 s (standing still): at 1 ms steps and a row every step, 5e8 rows
# of about 40 values (about 250 GB kept for the summary and the plots): more than any machine
# these tests run on has, refused at once instead of running until the kernel kills it.
LONG_CYCLE = "time_s,speed_kmh\n0,0\n500000,0\n"


@pytest.mark.skipif((_mem_available() or 0) > 200e9, reason="this machine has more than 200 GB available: the rows would fit")
def test_a_run_whose_recorded_rows_do_not_fit_in_memory_is_refused_before_it_starts(tmp_path):
    """(a run kept every recorded row in memory, about 0.4 kB a row, with no bound: a long cycle
    recorded every step ran until the kernel's out-of-memory killer ended it, its results.csv
    tens of GB) Refused before any step, naming the rows, the memory and what to change; no
    results.csv is written."""
    cycle = tmp_path / "long.csv"
    cycle.write_text(LONG_CYCLE)
    out = tmp_path / "out"
    r = run("simulate", "--cycle", cycle, "--max-steps", "600000000", "--output-interval", "0.001", "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1, r.stderr
    assert re.search(r"hev: error: a row every 0\.001 s over 500000 s is 500000001 rows of \d+ values, kept in memory for the summary and the plots: "
                     r"about \d+\.\d GB, more than the \d+\.\d GB this machine has available \(MemAvailable\): "
                     r"record less often \(--output-interval\) or stop sooner \(--stop\)", r.stderr), r.stderr
    assert not (out / "results.csv").exists() and not (out / "results.csv.partial").exists()
    # a row every 10 s of the same run fits (50 001 rows): it is not refused for its rows (its
    # 5e8 steps are only planned here: --stop 1 runs one second of it)
    r = run("simulate", "--cycle", cycle, "--max-steps", "600000000", "--output-interval", "10", "--stop", "10", "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr


@pytest.mark.skipif((_mem_available() or 0) > 200e9, reason="this machine has more than 200 GB available: the rows would fit")
def test_a_sweep_case_whose_recorded_rows_do_not_fit_is_its_error_row(tmp_path):
    """The same refusal in a sweep: the case's error row, in the spec's words, before its run;
    the sweep's other case runs."""
    cycle, short = tmp_path / "long.csv", tmp_path / "short.csv"
    cycle.write_text(LONG_CYCLE)
    short.write_text("time_s,speed_kmh\n0,0\n1,3.6\n2,3.6\n")
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[base]\noutput_interval = 0.001\n\n[grid]\ncycle = ["{cycle}", "{short}"]\n')
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "sweep", str(spec), "--out", str(out), "--fmu-dir", str(FMU_DIR), "--no-plots", "--max-steps", "600000000"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr  # (a sweep's error row is its result: status 0)
    import csv
    with open(out / "sweep.csv", newline="") as f:
        rows = {row["cycle"]: row for row in csv.DictReader(f)}
    assert rows[str(short)]["status"] == "ok", rows
    bad = rows[str(cycle)]
    assert bad["status"] == "error" and "is 500000001 rows of" in bad["error"], bad
    assert "record less often (output_interval) or stop sooner (stop)" in bad["error"], bad["error"]
