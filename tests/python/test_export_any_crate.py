"""build-fmu packages a crate outside this workspace, written as a user would: the thermal mass of
examples/thermal-mass (its variables declared once with fmi_glue::model!), checked by fmpy and
against the closed form of its equation; a declaration that breaks an FMI rule does not compile,
and the error names the variable."""
import math
import os
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "thermal-mass"
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def build_fmu(manifest, out, *options):
    """build-fmu as a user runs it, with this workspace's target folder so that the shared
    dependencies are not compiled again."""
    exe = TARGET / "release" / "build-fmu"
    if not exe.is_file():
        pytest.fail(f"{exe} is missing: run `cargo run --release -p build-fmu` first")
    env = dict(os.environ, CARGO_TARGET_DIR=str(TARGET))
    return subprocess.run([str(exe), "--manifest-path", str(manifest), "--out", str(out), *options],
                          capture_output=True, text=True, env=env, timeout=900)


def user_copy(tmp_path, edit=None, example=EXAMPLE):
    """The example copied outside the repository, its path dependency made absolute."""
    crate = tmp_path / example.name
    shutil.copytree(example, crate, ignore=shutil.ignore_patterns("target", "Cargo.lock"))
    toml = crate / "Cargo.toml"
    toml.write_text(toml.read_text().replace('path = "../../fmu-src/fmi-glue"', f'path = "{ROOT / "fmu-src" / "fmi-glue"}"'))
    if edit:
        lib = crate / "src" / "lib.rs"
        old, new = edit
        assert old in lib.read_text()
        lib.write_text(lib.read_text().replace(old, new))
    return crate / "Cargo.toml"


@pytest.fixture(scope="module")
def thermal_mass(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("user")
    r = build_fmu(user_copy(tmp), tmp / "out")
    assert r.returncode == 0, r.stderr
    return tmp / "out" / "ThermalMass.fmu"


def code_lines(path):
    """Lines after cargo fmt, blank and comment lines aside."""
    return [l for l in path.read_text().splitlines() if l.strip() and not l.strip().startswith("//")]


def test_the_example_is_at_most_40_lines_in_2_files():
    files = [EXAMPLE / "Cargo.toml", EXAMPLE / "src" / "lib.rs"]
    assert sorted(p.relative_to(EXAMPLE).as_posix() for p in EXAMPLE.rglob("*") if p.is_file()
                  and "target" not in p.parts and p.name != "Cargo.lock") == ["Cargo.toml", "src/lib.rs"]
    assert sum(len(code_lines(p)) for p in files) <= 40


def test_fmpy_validates_it(thermal_mass):
    assert validate_fmu(str(thermal_mass)) == []


def test_its_temperature_is_the_closed_form(thermal_mass):
    """C dT/dt = Q - G (T - T_amb), T(0) = T_amb: T(t) = T_amb + Q/G (1 - exp(-t G/C))."""
    q = 1000.0
    inputs = np.array([(0.0, q), (3600.0, q)], dtype=[("time", float), ("Q_in", float)])
    r = simulate_fmu(str(thermal_mass), stop_time=3600, output_interval=10, input=inputs)
    c, g, t_amb = 50_000.0, 25.0, 293.15
    assert r["T"][0] == pytest.approx(t_amb, abs=1e-12)
    assert abs(r["T"][-1] - (t_amb + q / g * (1 - math.exp(-3600 * g / c)))) <= 1e-6


def test_its_description_states_units_ranges_and_descriptions(thermal_mass):
    from fmpy import read_model_description
    md = read_model_description(str(thermal_mass))
    v = {x.name: x for x in md.modelVariables}
    assert (v["C"].unit, v["C"].min, v["C"].max, v["C"].start) == ("J/K", "1", "1000000000", "50000")
    assert {u.name for u in md.unitDefinitions} == {"J/K", "W/K", "K", "W"}
    assert all(x.description for x in md.modelVariables)
    assert [u.variable.name for u in md.outputs] == ["T"] and md.outputs[0].dependencies == []


@pytest.mark.parametrize("edit, message", [
    (("range(1.0, 1e9)", "range(1e9, 1.0)"), "variable 'C': min is greater than max"),
    (('unit("W/K")', 'unit("W/furlong")'), "variable 'G': its unit is not in"),
    (("Real::parameter(293.15)", "Real::parameter(-1.0)"), "variable 'T_amb': the start value is outside [min, max]"),
    # a character XML 1.0 cannot hold, even as a reference (was refused by build-fmu at a line of
    # the generated description, naming no variable)
    (("/// Heat capacity", '#[doc = "Heat capacity\\u{7}"]'), "variable 'C': its description holds a control character"),
])
def test_a_declaration_that_breaks_an_fmi_rule_does_not_compile(tmp_path, edit, message):
    r = build_fmu(user_copy(tmp_path, edit), tmp_path / "out")
    assert r.returncode != 0
    assert message in r.stderr, r.stderr[-3000:]
    assert not (tmp_path / "out").exists()



@pytest.mark.parametrize("plant", ["fifo", "loop", "doc"])
def test_a_resource_that_is_no_file_is_refused_before_it_is_read(tmp_path, plant):
    """(a named pipe in the crate's resources/ hung build-fmu for ever in its read; a link to
    the folder it is in was walked until the kernel's limit of links, 2^40 paths with two
    such links; a doc.html that is a named pipe hung it too) A resource or documentation that is
    a FIFO, a device or a socket, and a link that loops, are refused, naming the path, and no
    FMU is written."""
    manifest = user_copy(tmp_path)
    res = manifest.parent / "resources"
    res.mkdir()
    (res / "table.txt").write_text("1 2\n")
    if plant == "doc":
        os.mkfifo(manifest.parent / "doc.html")
        want = f"build-fmu: error: {manifest.parent / 'doc.html'}: not a regular file or a folder (a named pipe, a device or a socket)"
    elif plant == "fifo":
        os.mkfifo(res / "pipe")
        want = f"build-fmu: error: {res / 'pipe'}: not a regular file or a folder (a named pipe, a device or a socket)"
    else:
        (res / "sub").mkdir()
        (res / "sub" / "up").symlink_to("..")
        want = f"build-fmu: error: {res / 'sub' / 'up'}: a link to a folder it is in (a loop)"
    r = build_fmu(manifest, tmp_path / "out", "--no-check")
    assert r.returncode == 1 and want in r.stderr, r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_both_versions_into_one_folder_are_refused_before_any_build(tmp_path):
    """(--fmi both with --out3 the --out folder wrote ThermalMass.fmu twice, the FMI 3.0 archive
    over the FMI 2.0 one, "wrote" said for both) Refused before any build, nothing written."""
    out = tmp_path / "out"
    r = build_fmu(user_copy(tmp_path), out, "--fmi", "both", "--out3", out, "--no-check")
    assert r.returncode == 1, r.stderr
    assert f"build-fmu: error: --fmi both into one folder ({out}): the FMI 3.0 FMUs would replace the FMI 2.0 ones" in r.stderr, r.stderr
    assert not out.exists() and "Compiling" not in r.stderr


def test_an_unknown_only_or_an_out_that_is_a_file_writes_nothing(tmp_path):
    """(--only ThermalMass --only Nope wrote ThermalMass.fmu, then failed without naming it; an
    --out that is a file gave "File exists (os error 17)") Both refused, nothing written."""
    manifest = user_copy(tmp_path)
    r = build_fmu(manifest, tmp_path / "out", "--only", "ThermalMass", "--only", "Nope", "--no-check")
    assert r.returncode == 1 and "build-fmu: error: no FMU 'Nope' among the packages built; built: ThermalMass" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    (tmp_path / "file").write_text("mine\n")
    r = build_fmu(manifest, tmp_path / "file", "--no-check")
    assert r.returncode == 1 and f"build-fmu: error: --out {tmp_path / 'file'} is not a folder" in r.stderr, r.stderr
    assert (tmp_path / "file").read_text() == "mine\n"
