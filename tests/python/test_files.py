"""Files and paths that cannot be turned against the user: `hev` never writes through a link
planted in a folder it manages, never prints the bytes of a file it could not parse, keeps a
relative resource path inside the FMU's resources, refuses FIFOs and devices before it opens
them, and cleans up only the unpacked FMUs of runs that no longer hold their folder's lock."""
import fcntl
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import FMU_DIR
from test_whole_vehicle import HEV


def hev(*args, timeout=120, **kw):
    return subprocess.run([str(HEV), *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw)


def simulate(out, *extra, **kw):
    return hev("simulate", "--stop", 2, "--out", out, *extra, **kw)


def fmu_copy(tmp_path):
    d = tmp_path / "fmus"
    shutil.copytree(FMU_DIR, d)
    return d


# --- 1. links planted in --out ---------------------------------------------------------------

PRECIOUS = "precious, not hev's\n"


def test_links_planted_in_out_are_replaced_never_written_through(tmp_path):
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    names = ["results.csv.partial", "summary.partial", "traces.png", "operating_points.png", "results.csv", "summary.txt"]
    for n in names:
        (outside / n).write_text(PRECIOUS)
        (out / n).symlink_to(outside / n)
    r = simulate(out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 0, r.stderr
    for n in names:
        assert (outside / n).read_text() == PRECIOUS, f"written through the link {n}"
    for n in ["results.csv", "summary.txt", "summary.csv", "traces.png", "operating_points.png"]:
        assert (out / n).is_file() and not (out / n).is_symlink(), n
    assert (out / "traces.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "results.csv.partial").exists() and not (out / "summary.partial").exists()


def test_a_link_planted_as_the_lock_is_refused_and_creates_nothing(tmp_path):
    out, target = tmp_path / "out", tmp_path / "elsewhere" / "created.lock"
    out.mkdir()
    target.parent.mkdir()
    (out / ".hev.lock").symlink_to(target)  # dangling
    r = simulate(out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert f"{out / '.hev.lock'} is a symbolic link" in r.stderr, r.stderr
    assert not target.exists()
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize("out", ["/proc/self", "/proc/self/fd"])
def test_an_out_where_no_file_can_be_made_says_so(tmp_path, out):
    """(it said "/proc/self/.hev.lock: No such file or directory", as if a file were missing)"""
    r = simulate(out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert f"cannot create hev's lock {out}/.hev.lock in --out {out}: " in r.stderr, r.stderr
    assert "--out must be a folder hev can create files in" in r.stderr, r.stderr


def test_a_users_own_out_that_is_a_link_is_followed(tmp_path):
    real, link = tmp_path / "real", tmp_path / "link"
    real.mkdir()
    link.symlink_to(real)
    r = simulate(link, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert (real / "results.csv").is_file() and (real / "summary.txt").is_file()


def test_a_link_planted_in_a_reference_out_is_not_written_through(tmp_path):
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.write_text(PRECIOUS)
    (out / "results.csv.partial").symlink_to(victim)
    r = hev("reference", "--stop", 1, "--dt", 1e-3, "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 0, r.stderr
    assert victim.read_text() == PRECIOUS
    assert (out / "results.csv").is_file() and not (out / "results.csv").is_symlink()


def test_a_link_planted_as_a_reproduce_runs_folder_is_refused_not_followed(tmp_path):
    # the folders below `hev reproduce --out` are the study's own: a link planted as one
    # (damping_on/off of the shaft study) is refused before anything is written through it;
    # before, the runs wrote their results.csv, summary and lock where it pointed
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    for name in ["damping_on", "damping_off"]:
        (out / name).symlink_to(outside)
    p = subprocess.Popen([str(HEV), "reproduce", "shaft", "--out", str(out), "--fmu-dir", str(FMU_DIR)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        # (the old code ran the study through the link)
        p.kill()
        _, err = p.communicate()
    assert sorted(os.listdir(outside)) == [], err
    assert p.returncode == 1, err
    assert f"{out / 'damping_'}" in err and "is a symbolic link: refused (hev makes this folder itself; remove the link)" in err, err


def test_a_link_planted_as_the_sweeps_partial_file_is_not_written_through(tmp_path):
    """A sweep writes sweep.csv through the same fresh-file-then-rename as simulate."""
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.write_text(PRECIOUS)
    (out / "sweep.partial").symlink_to(victim)
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstop = 2.0\n\n[grid]\nstrategy = ["excluding"]\n')
    r = hev("sweep", spec, "--out", out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert victim.read_text() == PRECIOUS
    assert (out / "sweep.csv").is_file() and not (out / "sweep.csv").is_symlink()



def test_links_planted_as_a_sweeps_plots_are_replaced_never_written_through(tmp_path):
    """A sweep's plots are drawn in memory and written as a fresh file renamed into place, as
    simulate's: a link planted at a plot's name (or its `.partial`) is replaced, its target
    untouched."""
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.write_text(PRECIOUS)
    plots = ["pareto", "fuel_vs_engine.V_d"]
    for n in plots:
        (out / f"{n}.png").symlink_to(victim)
    (out / "pareto.partial").symlink_to(victim)
    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nvehicle = "parallel"\nstrategy = "excluding"\nstop = 20.0\nstep = 0.01\n\n[grid]\n"engine.V_d" = [1.0, 1.3]\n')
    r = hev("sweep", spec, "--out", out, "--fmu-dir", FMU_DIR, "--jobs", 1)
    assert r.returncode == 0, r.stderr
    assert victim.read_bytes() == PRECIOUS.encode()
    for n in plots:
        p = out / f"{n}.png"
        assert not p.is_symlink() and p.read_bytes().startswith(b"\x89PNG"), n
    assert not (out / "pareto.partial").exists() and not (out / "pareto.partial").is_symlink()


def test_links_planted_as_export_ssps_partial_files_are_not_written_through(tmp_path):
    """export-ssp writes each archive to `<name>.ssp.partial`, then renames it: a link planted
    there (or at the archive's own name) is replaced, its target untouched."""
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.write_text(PRECIOUS)
    for n in ["parallel", "series", "conventional"]:
        (out / f"{n}.ssp.partial").symlink_to(victim)
    (out / "series.ssp").symlink_to(victim)
    r = hev("export-ssp", "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 0, r.stderr
    assert victim.read_text() == PRECIOUS
    for n in ["parallel", "series", "conventional"]:
        assert (out / f"{n}.ssp").is_file() and not (out / f"{n}.ssp").is_symlink(), n
        assert not (out / f"{n}.ssp.partial").exists() and not (out / f"{n}.ssp.partial").is_symlink(), n

# --- 2. no byte of a file that failed to parse ------------------------------------------------

SECRET = "s3cr3t-Q7xK"


def test_a_cycle_from_proc_environ_prints_none_of_the_environment(tmp_path):
    r = simulate(tmp_path / "out", "--cycle", "/proc/self/environ", "--fmu-dir", FMU_DIR, "--no-plots",
                 env={**os.environ, "HEV_TEST_SECRET": SECRET})
    assert r.returncode == 1
    assert SECRET not in r.stderr + r.stdout, r.stderr
    assert "/proc/self/environ, line 1, column 1: expected the header time_s,speed_kmh" in r.stderr, r.stderr


def shadow_like(tmp_path):
    p = tmp_path / "shadow"
    p.write_text(f"root:$6${SECRET}$x:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n")
    return p


@pytest.mark.parametrize("args,at,header", [
    (lambda f: ["--set", f"battery.ocv_table={f}"], ", line 1, column 1", "soc,ocv_module_V"),
    (lambda f: ["--strategy", "replay", "--set", f"controller.split_schedule={f}"], ":1, column 1",
     "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC"),
    (lambda f: ["--cycle", f], ", line 1, column 1", "time_s,speed_kmh"),
])
def test_a_table_that_is_not_one_is_located_not_printed(tmp_path, args, at, header):
    f = shadow_like(tmp_path)
    r = simulate(tmp_path / "out", *args(f), "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert SECRET not in r.stderr + r.stdout and "root:" not in r.stderr, r.stderr
    assert f"{f}{at}: expected the header {header}" in r.stderr, r.stderr


@pytest.mark.skipif(not os.access("/etc/shadow", os.R_OK), reason="/etc/shadow is not readable here")
def test_the_real_shadow_file_as_an_ocv_table_prints_none_of_it(tmp_path):
    first = open("/etc/shadow").readline().strip()
    r = simulate(tmp_path / "out", "--set", "battery.ocv_table=/etc/shadow", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert first[:12] not in r.stderr and f"{first.split(':')[0]}:" not in r.stderr, r.stderr
    assert "/etc/shadow, line 1, column 1: expected the header soc,ocv_module_V" in r.stderr, r.stderr


def test_a_cell_that_is_not_a_number_is_located_not_printed(tmp_path):
    c = tmp_path / "c.csv"
    c.write_text(f"time_s,speed_kmh\n0,0\n1,10\n2,{SECRET}\n")
    r = simulate(tmp_path / "out", "--cycle", c, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert SECRET not in r.stderr, r.stderr
    assert f"{c}, line 4, column 2: speed_kmh is not a number" in r.stderr, r.stderr


@pytest.mark.parametrize("path", ["../../../../etc/passwd", "../resources/ocv_nimh_module.csv", "a/../../x.csv"])
def test_a_relative_ocv_table_stays_inside_the_resources(tmp_path, path):
    r = simulate(tmp_path / "out", "--set", f"battery.ocv_table={path}", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert "root:" not in r.stderr, r.stderr
    assert f"ocv_table '{path}' leaves the FMU's resources folder ('..')" in r.stderr, r.stderr


def test_the_shipped_relative_ocv_table_is_still_read(tmp_path):
    r = simulate(tmp_path / "out", "--set", "battery.ocv_table=./ocv_nimh_module.csv", "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 0, r.stderr


# --- 3. FIFOs, devices and folders in the way -------------------------------------------------

@pytest.mark.parametrize("name", ["Battery.fmu", "Controller.fmu"])
@pytest.mark.parametrize("how", ["--fmu-dir", "HEV_FMU_DIR"])
def test_a_fifo_named_as_an_fmu_is_refused_without_blocking(tmp_path, name, how):
    d = fmu_copy(tmp_path)
    (d / name).unlink()
    os.mkfifo(d / name)
    args, env = (["--fmu-dir", d], os.environ) if how == "--fmu-dir" else ([], {**os.environ, "HEV_FMU_DIR": str(d)})
    r = simulate(tmp_path / "out", *args, "--no-plots", timeout=30, env=env)
    assert r.returncode == 1
    assert f"{d / name}: not a regular file (a named pipe)" in r.stderr, r.stderr


def test_a_folder_named_as_an_fmu_says_so(tmp_path):
    d = fmu_copy(tmp_path)
    (d / "Battery.fmu").unlink()
    (d / "Battery.fmu").mkdir()
    r = simulate(tmp_path / "out", "--fmu-dir", d, "--no-plots", timeout=30)
    assert r.returncode == 1
    assert f"{d / 'Battery.fmu'}: not a regular file (a folder)" in r.stderr, r.stderr


def test_a_fifo_as_the_cycle_is_refused_naming_what_it_is(tmp_path):
    fifo = tmp_path / "c.csv"
    os.mkfifo(fifo)
    r = simulate(tmp_path / "out", "--cycle", fifo, "--fmu-dir", FMU_DIR, timeout=30)
    assert r.returncode == 1
    assert f"cannot read the drive cycle {fifo}: not a regular file (a named pipe)" in r.stderr, r.stderr


@pytest.mark.parametrize("command", ["simulate", "reference", "export-ssp"])
@pytest.mark.parametrize("kind", ["file", "/dev/null"])
def test_an_out_that_is_not_a_folder_says_so(tmp_path, command, kind):
    out = tmp_path / "a-file"
    if kind == "file":
        out.write_text(PRECIOUS)
    else:
        out = "/dev/null"
    extra = ["--stop", 1] if command != "export-ssp" else []
    r = hev(command, *extra, "--out", out, "--fmu-dir", FMU_DIR)
    assert r.returncode == 1
    assert f"--out {out} is not a folder" in r.stderr, r.stderr
    if kind == "file":
        assert out.read_text() == PRECIOUS


def test_a_folder_where_results_csv_goes_is_refused_before_the_run(tmp_path):
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)
    r = simulate(out, "--fmu-dir", FMU_DIR, "--no-plots")
    assert r.returncode == 1
    assert f"{out / 'results.csv'} is a folder: hev writes a file of that name" in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [".hev.lock", "results.csv"]


# --- 4. a relative cycle, as documented -------------------------------------------------------

def test_a_relative_cycle_is_read_from_the_current_folder(tmp_path):
    (tmp_path / "cyc").mkdir()
    (tmp_path / "cyc" / "short.csv").write_text("time_s,speed_kmh\n0,0\n10,20\n20,20\n30,0\n")
    r = hev("simulate", "--cycle", "cyc/short.csv", "--out", "out", "--fmu-dir", FMU_DIR, "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[0]) == 30.0
    assert "cycle              short" in (tmp_path / "out" / "summary.txt").read_text()


# --- 5. the cleanup of abandoned unpacked FMUs decides by a lock ------------------------------

def dead_pid():
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_a_locked_unpacked_folder_survives_a_cleanup_and_an_unlocked_one_goes(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    pid = dead_pid()  # the recorded pid: no such process here (as a run in another PID namespace)
    live, gone = tmp / f"cosim-fmu-{pid}-live", tmp / f"cosim-fmu-{pid}-gone"
    for d in (live, gone):
        (d / "binaries").mkdir(parents=True)
        (d / "binaries" / "X.so").write_text("unpacked")
        (d / ".lock").write_text("")
    # the live run: another process (not the recorded pid) holds its folder's lock
    holder = subprocess.Popen([sys.executable, "-c",
                               "import fcntl, sys, time; f = open(sys.argv[1]); fcntl.flock(f, fcntl.LOCK_EX); "
                               "print('locked', flush=True); time.sleep(600)", str(live / ".lock")],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert holder.pid != pid
        r = simulate(tmp_path / "out", "--fmu-dir", FMU_DIR, "--no-plots", env={**os.environ, "TMPDIR": str(tmp)})
        assert r.returncode == 0, r.stderr
        assert (live / "binaries" / "X.so").read_text() == "unpacked"
        assert not gone.exists()
        assert sorted(p.name for p in tmp.iterdir()) == [live.name]  # the run's own removed too
    finally:
        holder.kill()
        holder.wait()


def test_a_running_hev_holds_the_lock_of_its_unpacked_fmus(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen([str(HEV), "simulate", "--out", str(tmp_path / "out"), "--fmu-dir", str(FMU_DIR), "--no-plots"],
                         env={**os.environ, "TMPDIR": str(tmp)}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        import time
        end = time.time() + 60
        while not (tmp_path / "out" / "results.csv.partial").exists():
            assert time.time() < end and p.poll() is None
            time.sleep(0.05)
        # unpacked by the process that runs the FMUs: hev's supervised child (hev_master::supervise)
        def ppid(pid):
            return int(pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        folders = [d for d in tmp.iterdir() if d.name.startswith("cosim-fmu-")]
        assert len(folders) == 5, folders
        assert all(ppid(int(d.name.split("-")[2])) == p.pid for d in folders), folders
        for d in folders:
            with open(d / ".lock") as f:
                with pytest.raises(BlockingIOError):
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        p.kill()
        p.wait()


# --- 6. clear messages ------------------------------------------------------------------------

def test_an_exported_cycle_path_with_a_newline_is_refused(tmp_path):
    d = tmp_path / "two\nlines"
    d.mkdir()
    (d / "c.csv").write_text("time_s,speed_kmh\n0,0\n10,20\n20,0\n")
    r = hev("export-ssp", "--cycle", d / "c.csv", "--out", tmp_path / "ssp", "--fmu-dir", FMU_DIR)
    assert r.returncode == 1
    assert "has a line break or another control character" in r.stderr, r.stderr
    assert not list((tmp_path / "ssp").glob("*.ssp")) if (tmp_path / "ssp").exists() else True
