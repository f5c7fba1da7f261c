// Building the C test FMUs. No inner attributes here: the doc examples of `src/lib.rs` include
// this file (`include!`) to have an FMU to run.

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Compiles `c_file` of `tests/<folder>` (with `flags`, the folder on the include path) into the
/// shared library `so`, with the system's C compiler (`$CC`, else `cc`).
pub fn compile_c(folder: &str, c_file: &str, flags: &[&str], so: &Path) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join(folder);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let st = std::process::Command::new(&cc)
        .args(["-shared", "-fPIC", "-fvisibility=hidden", "-O1", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(&src)
        .args(flags)
        .arg("-o")
        .arg(so)
        .arg(src.join(c_file))
        .status()
        .unwrap_or_else(|e| panic!("{cc}: {e}"));
    assert!(st.success(), "compiling {c_file} failed");
}

/// A zip archive `dest` of `files` (name in the archive, content).
pub fn zip_files(dest: &Path, files: &[(&str, Vec<u8>)]) {
    let mut w = zip::ZipWriter::new(std::fs::File::create(dest).unwrap());
    for (name, data) in files {
        w.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
        w.write_all(data).unwrap();
    }
    w.finish().unwrap();
}

/// Probe.fmu (`tests/probe/`: an FMI 2.0 Co-Simulation FMU of every variable type; among them
/// the Real input `x`, the parameter `gain`, the outputs `y = gain * x + time` and `ix`, the
/// integral of `x` as held over each step) built in `dir` with the C `defines`.
pub fn probe_in(dir: &Path, defines: &[&str]) -> PathBuf {
    let so = dir.join("Probe.so");
    compile_c("probe", "probe.c", defines, &so);
    let fmu = dir.join("Probe.fmu");
    let md = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/probe/modelDescription.xml")).unwrap();
    zip_files(&fmu, &[("modelDescription.xml", md), ("binaries/linux64/Probe.so", std::fs::read(&so).unwrap())]);
    fmu
}
