"""`hev run` of SSP 1.0 files as other tools write them: parameter values that match no
connector or variable are ignored, as SSP 1.0.1 has it, with one warning that lists them (on
stderr and in the run's summary on stdout); `--strict` refuses them before any work."""
from test_cli import BATTERY, param, results, run, ssd, write_ssp
from test_ssp_interop import probe_fmu  # noqa: F401  (the fixture)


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


def test_thousands_of_values_that_match_nothing_are_counted_not_all_listed(tmp_path):
    """(an .ssv of 200 000 unknown names gave a warning line of 2 MB, on stderr and again on
    stdout) The warning names the first ten and counts the rest; --strict's refusal too."""
    params = "".join(f'<ssv:Parameter name="ghost_{i}"><ssv:Real value="1"/></ssv:Parameter>' for i in range(5000))
    path = write_ssp(tmp_path / "s.ssp", ssd([BATTERY], params=param("ghost_x", "Real", "1").replace("</ssv:Parameters>", params + "</ssv:Parameters>")))
    r = run("run", path, "--stop", "0.5", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    first = ", ".join(["battery.ghost_x"] + [f"battery.ghost_{i}" for i in range(9)])
    listed = f"{path}: 5001 parameter value(s) match no connector or variable: {first} and 4991 more"
    assert f"hev: warning: {listed} (ignored" in r.stderr and len(r.stderr) < 2000, r.stderr[:3000]
    assert f"WARNING: {listed} (ignored)" in r.stdout and len(r.stdout) < 2000, r.stdout[:3000]
    r = run("run", path, "--strict", "--out", tmp_path / "out2")
    assert r.returncode == 1 and f"hev: error: {listed} (refused: --strict)" in r.stderr and len(r.stderr) < 2000, r.stderr[:3000]


def test_strict_refuses_them_before_any_work(tmp_path):
    path = unmatched_ssp(tmp_path)
    r = run("run", path, "--strict", "--out", tmp_path / "out")
    assert r.returncode == 1
    assert r.stderr.startswith(f"hev: error: {path}: 2 parameter value(s) match no connector or variable: "
                               "battery.no_such, ghost.x (refused: --strict)"), r.stderr
    assert not (tmp_path / "out").exists()


NESTED_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="top">
  <ssd:System name="top">
    <ssd:Elements>
      <ssd:Component name="src" source="resources/Probe.fmu">{y}</ssd:Component>
      <ssd:System name="sub">
        <ssd:Connectors>
          <ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:Elements>
          <ssd:Component name="p" source="resources/Probe.fmu">{xy}
            <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
                <ssv:Parameter name="gain"><ssv:Real value="2"/></ssv:Parameter>
              </ssv:Parameters></ssv:ParameterSet>
            </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="in" endElement="p" endConnector="x"/>
          <ssd:Connection startElement="p" startConnector="y" endConnector="out"/>
        </ssd:Connections>
      </ssd:System>
      <ssd:Component name="dst" source="resources/Probe.fmu">{xy}</ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="src" startConnector="y" endElement="sub" endConnector="in"/>
      <ssd:Connection startElement="sub" startConnector="out" endElement="dst" endConnector="x"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
""".replace("{xy}", '<ssd:Connectors><ssd:Connector name="x" kind="input"><ssc:Real/></ssd:Connector>'
            '<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>').replace(
    "{y}", '<ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>')


def test_a_nested_system_runs_as_fmpy_ssp_runs_it(probe_fmu, tmp_path):
    """src -> sub (a sub-system: its input to p, p's output to its output) -> dst, 1 s at 10 ms:
    `hev run --ordering jacobi` gives fmpy.ssp's values of sub.p.y (= 2 x + t) and dst.y (= x + t)
    at every step (fmpy.ssp's row k is ours at t_(k+1)), fmpy.ssp following the connections
    through the sub-system itself and given p's gain by a parameter set (it applies no binding of
    the SSD)."""
    import numpy as np
    import pandas as pd
    import zipfile
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    from test_ssp_interop import ssv
    ssp = tmp_path / "nested.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", NESTED_SSD)
        z.write(probe_fmu, "resources/Probe.fmu")
        z.writestr("resources/flat.ssv", ssv(**{"sub.p.gain": 2.0}))
    step, stop = 0.01, 1.0
    theirs = simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=read_ssv(str(ssp), resource="resources/flat.ssv"))
    r = run("run", ssp, "--ordering", "jacobi", "--step", step, "--output-interval", step, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    ours = pd.read_csv(tmp_path / "out" / "results.csv")
    n = round(stop / step)
    assert len(ours) == n + 1 and len(theirs) == n
    np.testing.assert_allclose(theirs["time"] + step, ours["time"][1:], rtol=0, atol=1e-12)
    for name in ["sub.p.y", "dst.y"]:
        a, b = ours[name].to_numpy()[1:], theirs[name][:n]
        scale = a.max() - a.min()
        assert scale > 1.0, name  # it moved: 2 x + t reaches ~3
        print(f"{name}: max difference {np.abs(a - b).max():.3g} over a range of {scale:.3g}")
        assert np.abs(a - b).max() <= 1e-9 * scale, (name, np.abs(a - b).max())
