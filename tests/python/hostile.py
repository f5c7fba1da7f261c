"""A hostile Battery.fmu for the Python tests, built as the Rust tests build theirs
(fmu-src/master/tests/common/mod.rs, from the same C source): a wrapper library, compiled
with gcc, whose fmi2DoStep does `act` (C; `t` and `h` are its arguments) and then steps the
real Battery."""
import pathlib
import shutil
import subprocess
import zipfile

from conftest import FMU_DIR, ROOT

SOURCE = ROOT / "fmu-src" / "master" / "tests" / "common" / "hostile_battery.c"
REAL = "binaries/linux64/Battery.so"


def hostile_fmus(dir: pathlib.Path, act: str, file_scope: str = "", rename: tuple[bytes, bytes] = (b"", b""), instantiate_act: str = "") -> pathlib.Path:
    """`dir`/fmus: the built FMUs, with a Battery.fmu whose fmi2DoStep does `act` first
    (`file_scope`: C definitions before it; `instantiate_act`: what fmi2Instantiate does first); `rename` (old, new: of one length) replaces a
    name in the built library, for a symbol name C cannot spell."""
    fmus = dir / "fmus"
    fmus.mkdir()
    for f in FMU_DIR.glob("*.fmu"):
        if f.name != "Battery.fmu":
            shutil.copy(f, fmus / f.name)
    with zipfile.ZipFile(FMU_DIR / "Battery.fmu") as src:
        real = src.read(REAL)
        entries = [(i, src.read(i)) for i in src.infolist() if i.filename != REAL]
    lib = dir / "lib"
    lib.mkdir()
    (lib / "Battery_real.so").write_bytes(real)
    c = dir / "hostile.c"
    c.write_text(SOURCE.read_text().replace("FILE_SCOPE", file_scope).replace("INSTANTIATE_ACT", instantiate_act).replace("TERMINATE_ACT", "").replace("ACT", act))
    so = dir / "Battery.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(so), str(c), f"-L{lib}", "-Wl,--no-as-needed", "-l:Battery_real.so", "-Wl,-rpath,$ORIGIN", "-ldl"], check=True, capture_output=True)
    with zipfile.ZipFile(fmus / "Battery.fmu", "w", zipfile.ZIP_DEFLATED) as out:
        for info, data in entries:
            out.writestr(info, data)
        out.writestr("binaries/linux64/Battery_real.so", real)
        out.writestr(REAL, so.read_bytes().replace(*rename) if rename[0] else so.read_bytes())
    return fmus
