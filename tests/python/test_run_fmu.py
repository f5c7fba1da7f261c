"""`hev run` on one FMU (FMI 3.0 or 2.0) against fmpy's simulate_fmu (fmpy 0.3.32).

Probe3, the FMI 3.0 C test FMU of cosim's tests (fmu-src/cosim/tests/probe3, compiled here
against the standard's headers there): every scalar type, each output its input moved by the
steps taken. Both masters run it alone at the same step, its inputs at their start values:
every value fmpy records (the numbers and Booleans, Int64 and UInt64 as numpy's 64-bit
integers) is identical in results.csv, row by row, and so are the String and Binary outputs
(which simulate_fmu does not record) read through fmpy's FMU3Slave. A variant whose
`stop_at` is 0.35 s ends both runs with the step that reaches it (terminateSimulation).
The FMI 2.0 Probe (fmu-src/cosim/tests/probe) alone: the same columns as fmpy's, the same values.

The step is 0.125 s, a binary fraction: fmpy steps from t_k by t_(k+1) - t_k, `hev run` by the
step itself, and an FMU that adds the step to its time (Probe's y = gain x + time) differs in
the last bit with 0.1 s steps (0.5 + 0.1 is 0.6, fmpy's 0.6000000000000001 - 0.5 added to 0.5
is 0.6000000000000001); with 0.125 s both are the same sums, so both must agree exactly.
"""
import csv
import platform
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from conftest import ROOT
from test_ssp_interop import probe_fmu  # noqa: F401  (the module-scoped fixture)
from test_whole_vehicle import HEV, hev

PROBE3 = ROOT / "fmu-src" / "cosim" / "tests" / "probe3"


def build(tmp, name, stop_at=None, edit=None):
    """Probe3 as tmp/name.fmu; `stop_at` its start value in the C code and the description;
    `edit` (old, new) a change of its C source."""
    so = tmp / f"{name}.so"
    defines = [f"-DPROBE3_STOP_AT={stop_at}"] if stop_at is not None else []
    source = PROBE3 / "probe3.c"
    if edit:
        text = source.read_text()
        assert edit[0] in text
        source = tmp / f"{name}.c"
        source.write_text(text.replace(edit[0], edit[1]))
    subprocess.run(["cc", "-shared", "-fPIC", "-fvisibility=hidden", "-O1", "-Wall", "-Werror", *defines,
                    "-I", str(PROBE3), "-o", str(so), str(source)], check=True)
    md = (PROBE3 / "modelDescription.xml").read_text()
    if stop_at is not None:
        md = md.replace('name="stop_at" valueReference="30" causality="parameter" variability="fixed" start="1e9"',
                        f'name="stop_at" valueReference="30" causality="parameter" variability="fixed" start="{stop_at}"')
    fmu = tmp / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", md)
        z.write(so, f"binaries/{platform.machine()}-linux/Probe3.so")
    return fmu


def hev_rows(fmu, out, step, stop):
    stdout = hev("run", fmu, "--step", step, "--output-interval", step, "--stop", stop, "--out", out)
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    return stdout, rows[0], rows[1:]


def same_value(text, value):
    """A results.csv field is exactly fmpy's value (an integer as the integer, a float as the
    same double, a Boolean as 0 or 1)."""
    if isinstance(value, (np.bool_, bool)):
        return text == ("1" if value else "0")
    if isinstance(value, np.integer):
        return int(text) == int(value)
    return float(text) == float(value)


@pytest.mark.parametrize("stop_at", [None, 0.35])
def test_hev_run_of_an_fmi3_fmu_is_fmpys_simulate_fmu(tmp_path, stop_at):
    fmu = build(tmp_path, "Probe3", stop_at)
    assert validate_fmu(str(fmu)) == []
    step, stop = 0.125, 1.0
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=step)
    stdout, header, rows = hev_rows(fmu, tmp_path / "out", step, stop)
    # fmpy records the step to 0.375 s that ended it, and stops: so does hev run
    assert len(rows) == len(ref) == (4 if stop_at else 9), (len(rows), len(ref))
    if stop_at:
        assert "ENDED EARLY" in stdout and "(fmi3DoStep's terminateSimulation)" in stdout, stdout
    columns = {h: i for i, h in enumerate(header)}
    names = ref.dtype.names
    assert len(names) == 14  # time and the 13 outputs fmpy records (not the String, the Binary)
    for name in names:
        col = columns["time" if name == "time" else f"Probe3.{name}"]
        for k, (row, r) in enumerate(zip(rows, ref)):
            assert same_value(row[col], r[name]), (name, k, row[col], r[name])
    # the texts, by fmpy's FMI 3.0 slave stepped alike
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(extract(fmu, tmp_path / "x")), modelIdentifier="Probe3", instanceName="p")
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0, stopTime=stop)
    slave.exitInitializationMode()
    texts = []
    for k in range(len(rows)):
        texts.append((slave.getString([vr["s_out"]])[0], slave.getBinary([vr["bin_out"]])[0].hex()))
        if k + 1 < len(rows):
            slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
    slave.terminate()
    slave.freeInstance()
    assert [(row[columns["Probe3.s_out"]], row[columns["Probe3.bin_out"]]) for row in rows] == texts


def extract(fmu, dest):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    return dest


def test_hev_run_of_an_fmi2_fmu_is_fmpys_simulate_fmu(probe_fmu, tmp_path):  # noqa: F811
    step, stop = 0.125, 1.0
    ref = simulate_fmu(str(probe_fmu), stop_time=stop, output_interval=step)
    _, header, rows = hev_rows(probe_fmu, tmp_path / "out", step, stop)
    assert len(rows) == len(ref) == 9
    columns = {h: i for i, h in enumerate(header)}
    assert len(ref.dtype.names) > 5  # time, Reals, Integers, Booleans
    for name in ref.dtype.names:
        col = columns["time" if name == "time" else f"Probe.{name}"]
        for k, (row, r) in enumerate(zip(rows, ref)):
            assert same_value(row[col], r[name]), (name, k, row[col], r[name])


@pytest.mark.parametrize("call,edit", [
    # a Binary of 4 GB claimed over Probe3's 257 bytes
    ("fmi3GetBinary", ("valueSizes[i] = n + 1;", "valueSizes[i] = (size_t)4 << 30;")),
    # a String pointer that points at no string
    ("fmi3GetString", ("values[i] = p->s_out; break;", "values[i] = (fmi3String)(uintptr_t)16; break;")),
])
def test_a_value_an_fmu_gives_that_is_not_its_memory_is_named_with_its_call(tmp_path, call, edit):
    """(the master's copy of the bytes crashed outside any call, and the supervisor told the
    last phase it knew: "killed by SIGSEGV while loading the library of FMU …", which was
    done) An FMI 3.0 FMU whose fmi3GetBinary claims more bytes than it has, or whose
    fmi3GetString gives a pointer that is no string, ends the run with a message naming the
    instance, the call and the time; hev ends by SIGSEGV as the process did."""
    fmu = build(tmp_path, "Bad", edit=edit)
    r = subprocess.run([str(HEV), "run", str(fmu), "--step", "0.1", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=60)
    assert r.returncode == -11, (r.returncode, r.stderr)
    assert f"hev: error: component 'Probe3' ({fmu}) crashed with SIGSEGV in {call} at t = 0 s: the run is cut short" in r.stderr, r.stderr
    assert "loading the library" not in r.stderr, r.stderr


@pytest.mark.parametrize("last,refused", [("p->time - communicationStepSize / 2", True), ("p->time", False)])
def test_an_early_return_this_master_did_not_allow_is_an_error(tmp_path, last, refused):
    """(the step's rows were recorded as if the step were whole, exit 0) An FMI 3.0 FMU
    instantiated with earlyReturnAllowed = false that sets earlyReturn with lastSuccessfulTime
    halfway through its step ends the run with an error naming the instance, the time and
    where it stopped; one that sets the flag over a whole step (lastSuccessfulTime its end)
    has completed it."""
    fmu = build(tmp_path, "Early", edit=("*earlyReturn = false;\n    *terminateSimulation = p->time >= p->stop_at;\n    *lastSuccessfulTime = p->time;",
                                         f"*earlyReturn = p->count >= 3;\n    *terminateSimulation = p->time >= p->stop_at;\n    *lastSuccessfulTime = {last};"))
    out = tmp_path / "out"
    r = subprocess.run([str(HEV), "run", str(fmu), "--step", "0.125", "--output-interval", "0.125", "--stop", "1", "--out", str(out)], capture_output=True, text=True, timeout=60)
    if refused:
        assert r.returncode == 1, r.stderr
        assert "fmi3DoStep returned early at t = 0.25 s (earlyReturn, lastSuccessfulTime = 0.3125 s, not the step's end 0.375 s), though instantiated with earlyReturnAllowed = false" in r.stderr, r.stderr
    else:
        assert r.returncode == 0, r.stderr
        with open(out / "results.csv") as f:
            assert float(list(csv.reader(f))[-1][0]) == 1.0
