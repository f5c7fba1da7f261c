"""`hev run` of SSP 1.0 files as other tools write them: parameter values that match no
connector or variable are ignored, as SSP 1.0.1 has it, with one warning that lists them (on
stderr and in the run's summary on stdout); `--strict` refuses them before any work."""
from test_cli import BATTERY, param, results, run, ssd, write_ssp


def unmatched_ssp(tmp_path):
    """A battery with a value for a variable it does not have, a value it has (SOC_init 0.5),
    and a system binding naming no component."""
    params = param("no_such", "Real", "1.0").replace(
        "</ssv:Parameters>", '<ssv:Parameter name="SOC_init"><ssv:Real value="0.5"/></ssv:Parameter></ssv:Parameters>')
    text = ssd([BATTERY], params=params)
    system = param("ghost.x", "Real", "2.0")
    text = text.replace('<ssd:System name="t">', f'<ssd:System name="t">{system}', 1)
    return write_ssp(tmp_path / "s.ssp", text)


def test_values_that_match_nothing_are_ignored_with_one_warning(tmp_path):
    path = unmatched_ssp(tmp_path)
    r = run("run", path, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    listed = f"{path}: 2 parameter value(s) match no connector or variable: battery.no_such, ghost.x"
    assert r.stderr.count("warning:") == 1 and f"hev: warning: {listed} (ignored" in r.stderr, r.stderr
    assert f"WARNING: {listed} (ignored)" in r.stdout, r.stdout
    header, body = results(tmp_path / "out" / "results.csv")
    # the value that matches is applied: the SOC starts at 0.5
    assert float(body[0][header.index("battery.SOC")]) == 0.5


def test_strict_refuses_them_before_any_work(tmp_path):
    path = unmatched_ssp(tmp_path)
    r = run("run", path, "--strict", "--out", tmp_path / "out")
    assert r.returncode == 1
    assert r.stderr.startswith(f"hev: error: {path}: 2 parameter value(s) match no connector or variable: "
                               "battery.no_such, ghost.x (refused: --strict)"), r.stderr
    assert not (tmp_path / "out").exists()
