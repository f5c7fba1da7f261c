"""The Controller's replay strategy (thesis 4.4.4): a precomputed split applied open
loop against time. Through fmpy: the held split is the schedule's sample at each second whatever
the measured SOC; a missing, relative or malformed schedule is an error at initialization naming
the parameter or the file and line; the schedule survives a serialized FMU state."""
import pytest

from test_controller import KMH, controller, flat_cycle, hold, init_error

HEADER = "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n"
# four 1 s samples (kW): EM alone, ICE alone, ICE charging, regenerative braking
SCHEDULE = [(6.0, 0.0, 6.0, 0.0), (12.0, 12.0, 0.0, 0.0), (9.0, 14.0, -5.0, 0.0), (-7.0, 0.0, -4.0, -3.0)]


def schedule_file(tmp_path, rows=SCHEDULE, name="split.csv"):
    text = HEADER + "".join(f"{k},{p},{i},{e},{b},0.6\n" for k, (p, i, e, b) in enumerate(rows))
    text += f"{len(rows)},,,,,0.6\n"
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def replay(make_slave, tmp_path, name="replay"):
    return controller(make_slave, {"strategy": "replay", "cycle": flat_cycle(tmp_path, 40),
                                   "split_schedule": schedule_file(tmp_path), "SOC": 0.6}, name)


def test_the_held_split_is_the_schedules_sample_whatever_the_soc(make_slave, tmp_path):
    s = replay(make_slave, tmp_path)
    t, seen = 0.0, []
    for k in range(500):  # 5 s in 10 ms steps, the SOC input swept over its whole window
        soc = 0.15 + 0.7 * (k % 50) / 49
        t = hold(s, {"v_vehicle": 40 * KMH, "omega_wheel": 40 * KMH / 0.3, "SOC": soc,
                     "i_discharge_available": 80.0, "i_charge_available": 50.0}, t)
        # the split evaluated at the start of the step: sample floor(t_start)
        seen.append((int(round(t - 0.01, 6)), s.get("P_demand"), s.get("P_ice_split"), s.get("P_em_split")))
    for k, p, i, e in seen:
        expected = tuple(1e3 * x for x in SCHEDULE[k][:3]) if k < len(SCHEDULE) else (0.0, 0.0, 0.0)
        assert (p, i, e) == pytest.approx(expected, abs=1e-9), (k, p, i, e)
    assert s.get("split_solve_time") == 0.0


def test_the_ice_runs_where_the_schedule_gives_it_power(make_slave, tmp_path):
    s = replay(make_slave, tmp_path)
    t, on = 0.0, {}
    for _ in range(300):
        t = hold(s, {"v_vehicle": 40 * KMH, "omega_wheel": 40 * KMH / 0.3, "SOC": 0.6,
                     "i_discharge_available": 80.0, "i_charge_available": 50.0}, t)
        on.setdefault(int(round(t - 0.01, 6)), []).append(s.get("engine_on"))
    # sample 0: EM alone; samples 1 and 2: the ICE (once the switch has completed)
    assert not any(on[0])
    assert on[1][-1] and all(on[2])


@pytest.mark.parametrize("value,expected", [("", "split_schedule"), ("relative/split.csv", "absolute path")])
def test_replay_needs_an_absolute_schedule_path(make_slave, log, tmp_path, value, expected):
    text = init_error(make_slave, log, {"strategy": "replay", "cycle": flat_cycle(tmp_path, 40), "split_schedule": value})
    assert expected in text, text


def test_a_malformed_schedule_names_file_and_line(make_slave, log, tmp_path):
    path = tmp_path / "bad split.csv"
    path.write_text(HEADER + "0,5,0,5,0,0.6\n1,5,x,5,0,0.6\n")
    text = init_error(make_slave, log, {"strategy": "replay", "cycle": flat_cycle(tmp_path, 40), "split_schedule": str(path)})
    assert f"{path}:3" in text and f"{path}:3, column 3: P_ice_kW is not a number" in text, text
    missing = tmp_path / "nowhere.csv"
    text = init_error(make_slave, log, {"strategy": "replay", "cycle": flat_cycle(tmp_path, 40), "split_schedule": str(missing)})
    assert str(missing) in text, text


@pytest.mark.parametrize("row,column,expected", [
    ("1,1e305,1e305,0,0,0.6", 2, "P_prop_kW = 1e305 is outside"),
    ("1,0,0,-1e6,0,0.6", 4, "P_em_kW = -1e6 is outside [-66.0, 66.0] kW"),
    ("1,5,0,5,0,7", 6, "SOC 7 is outside [0, 1]"),
])
def test_a_schedule_beyond_the_cars_ratings_is_refused_at_initialization(make_slave, log, tmp_path, row, column, expected):
    """(these ran as an all-zero schedule) The range is the parallel car's: twice its EM's
    33 kW rating; the error gives the file, line and column, never the file's text."""
    path = tmp_path / "split.csv"
    path.write_text(HEADER + "0,5,0,5,0,0.6\n" + row + "\n")
    text = init_error(make_slave, log, {"strategy": "replay", "cycle": flat_cycle(tmp_path, 40), "split_schedule": str(path)})
    assert f"{path}:3, column {column}: {expected}" in text, text


def test_serialized_state_continues_exactly_with_the_schedule_reread(make_slave, tmp_path):
    a = replay(make_slave, tmp_path, "a")
    inputs = {"v_vehicle": 40 * KMH, "omega_wheel": 40 * KMH / 0.3, "SOC": 0.6,
              "i_discharge_available": 80.0, "i_charge_available": 50.0}
    t = 0.0
    for _ in range(120):
        t = hold(a, inputs, t)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    b = replay(make_slave, tmp_path, "b")
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    names = ["P_ice_split", "P_em_split", "S_ice", "S_em", "engine_on", "mode"]
    for _ in range(150):
        t_a = hold(a, inputs, t)
        hold(b, inputs, t)
        assert [a.get(n) for n in names] == [b.get(n) for n in names], t
        t = t_a


@pytest.mark.parametrize("command", ["simulate", "reference"])
def test_hev_refuses_a_schedule_beyond_the_cars_ratings_before_running(tmp_path, command):
    """`hev simulate` (the Controller FMU) and `hev reference` (the monolithic model, the same
    policy) both end with an error naming the file, line and column; nothing is written."""
    from conftest import FMU_DIR
    from test_cli import run
    path = tmp_path / "split.csv"
    path.write_text(HEADER + "0,5,0,5,0,0.6\n1,1e305,1e305,0,0,0.6\n2,,,,,0.6\n")
    out = tmp_path / "out"
    r = run(command, "--strategy", "replay", "--set", f"controller.split_schedule={path}", "--stop", 2,
            "--out", out, "--fmu-dir", FMU_DIR, *(["--no-plots"] if command == "simulate" else []))
    assert r.returncode == 1 and f"{path}:3, column 2: P_prop_kW = 1e305 is outside" in r.stderr, r.stderr
    assert not (out / "results.csv").exists()
