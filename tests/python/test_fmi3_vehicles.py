"""The whole vehicles on the FMI 3.0 FMUs (build-fmu --fmi 3, imported by the master's FMI 3.0
path) give the same numbers as on the FMI 2.0 ones, byte for byte: `hev simulate` of each car,
and `hev run` of each exported SSP (fmpy.ssp reads only FMI 2.0 archives: the FMI 3.0 SSP is
checked against the FMI 2.0 one by `hev run`)."""
import os
import subprocess
import zipfile

import pytest

from conftest import FMU3_DIR, FMU_DIR
from test_whole_vehicle import HEV, hev

CARS = ["parallel", "series", "conventional"]


@pytest.mark.parametrize("vehicle", CARS)
def test_simulate_writes_the_same_results_with_fmi3(tmp_path, vehicle):
    out = {}
    for version, folder in (("2", FMU_DIR), ("3", FMU3_DIR)):
        out[version] = tmp_path / version
        hev("simulate", "--vehicle", vehicle, "--cycle", "NEDC", "--stop", 60, "--no-plots",
            "--fmu-dir", folder, "--out", out[version])
    a, b = ((out[v] / "results.csv").read_bytes() for v in "23")
    assert len(a.splitlines()) == 1 + 601 and a == b  # the header, 0 to 60 s every 0.1 s


@pytest.fixture(scope="module")
def ssps(tmp_path_factory):
    root = tmp_path_factory.mktemp("ssp")
    for version, folder in (("2", FMU_DIR), ("3", FMU3_DIR)):
        hev("export-ssp", "--fmu-dir", folder, "--out", root / version)
    return root


@pytest.mark.parametrize("vehicle", CARS)
def test_an_ssp_of_fmi3_fmus_runs_as_the_fmi2_one(tmp_path, ssps, vehicle):
    with zipfile.ZipFile(ssps / "3" / f"{vehicle}.ssp") as z:
        inner = [n for n in z.namelist() if n.endswith(".fmu")]
        assert inner
        for n in inner:
            with z.open(n) as f, zipfile.ZipFile(f) as fmu:
                assert b'fmiVersion="3.0"' in fmu.read("modelDescription.xml")
    for version in "23":
        hev("run", ssps / version / f"{vehicle}.ssp", "--stop", 30, "--out", tmp_path / version)
    a, b = ((tmp_path / v / "results.csv").read_bytes() for v in "23")
    assert len(a.splitlines()) > 30 and a == b


def _hev_env(env_extra, *args):
    env = {**os.environ, **env_extra}
    return subprocess.run([str(HEV), *map(str, args)], capture_output=True, text=True, env=env)


def test_fmi_3_takes_build_fmus_fmi3_folder_and_refuses_fmus_of_the_other_version(tmp_path):
    """`--fmi 3` without `--fmu-dir` runs build-fmu's FMI 3.0 folder ($HEV_FMU3_DIR when set):
    the same rows as `--fmu-dir` on it; FMUs of the other version, by --fmu-dir or by the
    default folder, are refused before any run, naming the FMU and its version."""
    env = {"HEV_FMU3_DIR": str(FMU3_DIR), "HEV_FMU_DIR": str(FMU_DIR)}
    run = ["simulate", "--vehicle", "parallel", "--stop", 5, "--no-plots"]
    a = _hev_env(env, *run, "--fmi", 3, "--out", tmp_path / "a")
    b = _hev_env(env, *run, "--fmu-dir", FMU3_DIR, "--out", tmp_path / "b")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    for extra, folder, found in ((["--fmi", 3, "--fmu-dir", FMU_DIR], FMU_DIR, "2.0"),
                                 (["--fmi", 2, "--fmu-dir", FMU3_DIR], FMU3_DIR, "3.0")):
        r = _hev_env(env, *run, *extra, "--out", tmp_path / "c")
        assert r.returncode != 0 and f"{folder / 'Controller.fmu'} is an FMI {found} FMU" in r.stderr, r.stderr
        assert not (tmp_path / "c" / "results.csv").exists()
    r = _hev_env({**env, "HEV_FMU3_DIR": str(FMU_DIR)}, *run, "--fmi", 3, "--out", tmp_path / "d")
    assert r.returncode != 0 and "is an FMI 2.0 FMU" in r.stderr, r.stderr
    for command in (["export-ssp", "--out", tmp_path / "e"], ["reference", "--vehicle", "parallel", "--stop", 1]):
        r = _hev_env(env, *command, "--fmi", 3, "--fmu-dir", FMU_DIR)
        assert r.returncode != 0 and "is an FMI 2.0 FMU" in r.stderr, (command, r.stderr)
