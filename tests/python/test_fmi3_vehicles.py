"""The whole vehicles on the FMI 3.0 FMUs (build-fmu --fmi 3, imported by the master's FMI 3.0
path) give the same numbers as on the FMI 2.0 ones, byte for byte: `hev simulate` of each car,
and `hev run` of each exported SSP (fmpy.ssp reads only FMI 2.0 archives: the FMI 3.0 SSP is
checked against the FMI 2.0 one by `hev run`)."""
import zipfile

import pytest

from conftest import FMU3_DIR, FMU_DIR
from test_whole_vehicle import hev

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
