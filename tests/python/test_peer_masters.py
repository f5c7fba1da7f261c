"""Other masters run the archives `hev export-ssp` writes as `hev run` runs them.

- The three archives (SSD and parameter set) are valid against the SSP 1.0 schema fmpy ships
  (fmpy/ssp/schema).
- libcosim (PyPI `libcosimpy`) and ecos (PyPI `ecospy`) read each archive as it is: libcosim
  applies each component's inline parameter set, ecos the one set named after the system (it
  gathers the components' inline sets by name). 120 s of NEDC at 1/128 s (a step whose sums are
  exact: their time is then our k h) against `hev run --ordering jacobi` (their scheme: one pass
  per step, every output read at t, every input set, every FMU steps, after an initialization
  that exchanges the connected values): speed, SOC, fuel and distance agree to 1e-6 of their
  range at every step. fmpy.ssp on the same archives: tests/python/test_ssp_interop.py.
- All three cars: neither libcosim nor ecos sees an FMI 2.0 Enumeration variable (each drops it
  when it reads the model description), so the Controller's `strategy` is an Integer in its FMI
  2.0 description (an Enumeration in FMI 3.0): both peers set the archive's value, the series
  item (4) and the conventional one (1) included, and run the strategy it means (the item
  each peer's Controller holds is the FMI 3.0 description's item of the car's strategy; the
  series car's genset and the conventional car's ICE from the start, not the parallel car's
  EM alone, are in the comparison with `hev run`).
- The peers set a step's inputs in their own order (ecos sets the conventional car's gear
  before its clutch, hev the other way round): the Driveline takes the inputs of one
  communication point together, in no order, so at the conventional car's 2 -> 1 downshift with
  the clutch opening (93.04 s of NEDC) ecos gives hev's values too.

The peers are pinned in tests/requirements.txt, which tests/run.sh installs (ecos also needs
Debian's libtbb12, which .ci/run installs); in a venv without them these tests skip, saying so.
"""
import concurrent.futures
import contextlib
import multiprocessing
import os
import pathlib
import shutil
import tempfile
import zipfile

import numpy as np
import pytest
from lxml import etree

from conftest import fmi3_enumerations
from test_whole_vehicle import hev, read_csv, ssp_dir  # noqa: F401  (the module-scoped fixture)

try:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
except ImportError:
    CosimExecution = None
try:
    from ecospy.EcosSimulation import EcosSimulation
except (ImportError, OSError):  # OSError: libtbb12 missing
    EcosSimulation = None

VEHICLES = ["parallel", "series", "conventional"]
# each car's strategy (hev's default for it, the one its archive sets)
STRATEGY = {"parallel": "excluding", "series": "series", "conventional": "conventional"}
# 120 s: the ICE of the parallel car starts at 60.9 s (above v_em_limit, 30 km/h), so the fuel is
# compared too
STOP, STEP = 120.0, 2.0**-7
N = round(STOP / STEP)
NAMES = ["driveline.v_vehicle", "driveline.distance", "engine.fuel_volume", "battery.SOC"]
needs_libcosim = pytest.mark.skipif(CosimExecution is None, reason="libcosimpy is not installed (pip install libcosimpy==0.0.6)")
needs_ecos = pytest.mark.skipif(EcosSimulation is None, reason="ecospy is not installed or cannot load (pip install ecospy==0.7.2; apt-get install libtbb12)")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_archives_are_valid_against_the_ssp_1_0_schema(ssp_dir, vehicle):  # noqa: F811
    import fmpy
    schema = pathlib.Path(fmpy.__file__).parent / "ssp" / "schema"
    ssd = etree.XMLSchema(etree.parse(str(schema / "SystemStructureDescription.xsd")))
    ssv = etree.XMLSchema(etree.parse(str(schema / "SystemStructureParameterValues.xsd")))
    with zipfile.ZipFile(ssp_dir / f"{vehicle}.ssp") as z:
        for name, xsd in [("SystemStructure.ssd", ssd), ("resources/parameters.ssv", ssv)]:
            doc = etree.fromstring(z.read(name))
            assert xsd.validate(doc), (vehicle, name, [str(e) for e in xsd.error_log])
            # no connector type the peers cannot read
            assert not doc.xpath("//ssc:Enumeration", namespaces={"ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"})


def system_name(ssp):
    with zipfile.ZipFile(ssp) as z:
        doc = etree.fromstring(z.read("SystemStructure.ssd"))
    return doc.find("{http://ssp-standard.org/SSP1/SystemStructureDescription}System").get("name")


def names_of(vehicle):
    # (the series car's genset speed too: its strategy starts the genset, no parallel one does)
    return [n for n in NAMES if vehicle != "conventional" or n != "battery.SOC"] + (["driveline.omega_gen"] if vehicle == "series" else [])


def run_libcosim(ssp, names):
    """Row k: the values after the step to k h (k = 1..N)."""
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=round(STEP * 1e9))  # ns: 7812500 exactly
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    refs = []
    for name in names:
        component, variable = name.split(".")
        i = ex.slave_index_from_instance_name(component)
        refs.append((i, next(v.reference for v in ex.slave_variables(i) if v.name.decode() == variable)))
    rows = np.empty((N, len(names)))
    for k in range(N):
        assert ex.step(1), f"libcosim: step {k} failed"
        rows[k] = [observer.last_real_values(i, [vr])[0] for i, vr in refs]
    return rows


@contextlib.contextmanager
def ecos_simulation(ssp):
    """ecos's simulation of `ssp`, which it unpacks into $TMPDIR/ecos_ssp_<uuid> and leaves
    there (4 MB a run, six a test run): here into a temporary folder of its own, removed after."""
    d = tempfile.mkdtemp(prefix="peer_ecos_")
    old = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = d  # (read by ecos's C++, std::filesystem::temp_directory_path)
    try:
        with EcosSimulation(ssp_path=str(ssp), step_size=STEP) as sim:
            yield sim
    finally:
        if old is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old
        shutil.rmtree(d, ignore_errors=True)


def run_ecos(ssp, names):
    """Row k: the values after the step to k h (k = 1..N), the system's parameter set applied."""
    with ecos_simulation(ssp) as sim:
        assert sim.init(parameter_set=system_name(ssp)), "ecos: init failed"
        rows = np.empty((N, len(names)))
        ids = [n.replace(".", "::") for n in names]
        for k in range(N):
            sim.step(1)
            rows[k] = [sim.get_real(i) for i in ids]
        assert sim.get_time() == STOP
    return rows


def in_child(f, *args):
    """f(*args) in a forked process: a peer that aborts (libcosim's reader ends the process on
    what it cannot read) fails the test instead of ending the test run."""
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        try:
            return pool.submit(f, *args).result()
        except concurrent.futures.process.BrokenProcessPool:
            pytest.fail(f"{f.__name__}{args}: the peer ended its process")


@pytest.fixture(scope="module")
def hev_jacobi(ssp_dir, tmp_path_factory):  # noqa: F811
    cache = {}

    def get(vehicle):
        if vehicle not in cache:
            out = tmp_path_factory.mktemp(f"jacobi_{vehicle}")
            hev("run", ssp_dir / f"{vehicle}.ssp", "--stop", STOP, "--step", STEP, "--ordering", "jacobi", "--output-interval", STEP, "--out", out)
            cache[vehicle] = read_csv(out / "results.csv")
        return cache[vehicle]

    return get


def relative_differences(ours, theirs, names):
    """|ours - theirs| / (the range of ours) per row k = 1..N, a column per name."""
    out = np.empty((N, len(names)))
    for j, name in enumerate(names):
        mine = ours[name][1:]
        out[:, j] = np.abs(mine - theirs[:, j]) / max(mine.max() - mine.min(), 1e-300)
    return out


PEER_CARS = ([pytest.param(run_libcosim, v, id=f"libcosim-{v}", marks=needs_libcosim) for v in VEHICLES]
             + [pytest.param(run_ecos, v, id=f"ecos-{v}", marks=needs_ecos) for v in VEHICLES])


@pytest.mark.parametrize("peer,vehicle", PEER_CARS)
def test_a_peer_master_runs_each_archive_as_hev_run_jacobi(ssp_dir, hev_jacobi, peer, vehicle):  # noqa: F811
    names = names_of(vehicle)
    theirs = in_child(peer, ssp_dir / f"{vehicle}.ssp", names)
    ours = hev_jacobi(vehicle)
    assert len(ours["time"]) == N + 1
    np.testing.assert_array_equal(ours["time"][1:], STEP * np.arange(1, N + 1))
    rel = relative_differences(ours, theirs, names)
    for j, name in enumerate(names):
        print(f"{peer.__name__} {vehicle} {name}: max difference {rel[:, j].max():.3g} of the range")
    assert rel.max() <= 1e-6, (vehicle, dict(zip(names, rel.max(axis=0))))
    assert ours["driveline.distance"][-1] > 300.0  # the car drove
    assert ours["engine.fuel_volume"][-1] > 0.0  # and the ICE ran
    # the strategy each car means, not the parallel one: the parallel car's EM alone propels
    # below 30 km/h (its ICE starts at 60.9 s), the conventional car's ICE from the start, the
    # series car's genset spins (its generator at the engine's speed, above 100 rad/s)
    fuel_at = lambda t: ours["engine.fuel_volume"][round(t / STEP)]  # noqa: E731
    if vehicle == "parallel":
        assert fuel_at(60.0) == 0.0
    elif vehicle == "conventional":
        assert fuel_at(20.0) > 0.0
    else:
        assert ours["driveline.omega_gen"].max() > 100.0


SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def inline_parameters(ssp):
    """(component, parameter, type, value) of every component's inline parameter set."""
    with zipfile.ZipFile(ssp) as z:
        doc = etree.fromstring(z.read("SystemStructure.ssd"))
    out = []
    for c in doc.iterfind(".//ssd:Component", SSD_NS):
        for p in c.iterfind(".//ssv:Parameter", SSD_NS):
            v = p[0]
            ty = etree.QName(v).localname
            text = v.get("value")
            value = {"Real": float, "Integer": int, "Boolean": lambda t: t == "true", "String": str}[ty](text)
            out.append((c.get("name"), p.get("name"), ty, value))
    return out


def libcosim_values(ssp, wanted):
    """After libcosim's initialization (and one step: parameters do not move), the values of
    `wanted` [(component, variable)], None for a variable it does not have."""
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=round(STEP * 1e9))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    assert ex.step(1)
    read = {0: observer.last_real_values, 1: observer.last_integer_values, 2: observer.last_string_values, 3: observer.last_boolean_values}
    out = []
    for component, name in wanted:
        i = ex.slave_index_from_instance_name(component)
        v = next((v for v in ex.slave_variables(i) if v.name.decode() == name), None)
        x = None if v is None else read[v.type](i, [v.reference])[0]
        out.append(x.decode() if isinstance(x, bytes) else x)
    return out


def ecos_values(ssp, wanted):
    """After ecos's initialization with the system's parameter set, the values of `wanted`
    [(component, variable, type)], None for a variable it does not have."""
    with ecos_simulation(ssp) as sim:
        assert sim.init(parameter_set=system_name(ssp))
        get = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool, "String": sim.get_string}
        out = []
        for component, name, ty in wanted:
            try:
                out.append(get[ty](f"{component}::{name}"))
            except Exception as e:  # ecospy raises a bare Exception for an unknown variable
                assert "No" in str(e) and name in str(e), e
                out.append(None)
    return out


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("peer", [pytest.param("libcosim", marks=needs_libcosim), pytest.param("ecos", marks=needs_ecos)])
def test_a_peer_master_applies_every_inline_parameter(ssp_dir, vehicle, peer):  # noqa: F811
    """Each value the archive binds (the strategy, the sized machines, the thesis parameters) is
    the value the peer's FMU holds after its initialization; the strategy's is the item of the
    car's strategy in the Controller's FMI 3.0 description."""
    ssp = ssp_dir / f"{vehicle}.ssp"
    params = inline_parameters(ssp)
    assert len(params) >= 5
    if peer == "libcosim":
        got = in_child(libcosim_values, ssp, [(c, n) for c, n, _, _ in params])
    else:
        got = in_child(ecos_values, ssp, [(c, n, t) for c, n, t, _ in params])
    for (c, n, _, want), value in zip(params, got):
        assert value == want, (peer, vehicle, c, n, value, want)
    held = {(c, n): value for (c, n, _, _), value in zip(params, got)}
    assert held[("controller", "strategy")] == dict(fmi3_enumerations("Controller")["strategy"])[STRATEGY[vehicle]]
