//! Test helpers shared by the CLI tests: hostile FMUs built with gcc.

#![allow(clippy::unwrap_used, dead_code)] // tests may unwrap; each test file uses some helpers

use std::path::{Path, PathBuf};
use std::process::Command;

/// The FMUs built by build-fmu.
pub fn fmu_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu")
}

/// A Battery.fmu whose fmi2DoStep does `act` (C), then steps the real Battery (a wrapper
/// library, compiled here with gcc, that needs the real one and exports only fmi2DoStep,
/// fmi2Instantiate and fmi2Terminate; every other function is the real library's; its
/// initializer calls exit($HEV_TEST_CTOR_EXIT) or _exit($HEV_TEST_CTOR_UNDERSCORE_EXIT) if that
/// is set): in `dir`/fmus with the other
/// FMUs. See [`hostile_fmus_at`].
pub fn hostile_fmus(dir: &Path, act: &str) -> PathBuf {
    hostile_fmus_at(dir, "", act)
}

/// [`hostile_fmus`] whose fmi2Instantiate also does `instantiate_act` (C) before the real
/// one. Both acts may use `cb`, the `const struct callbacks *` the master instantiated with
/// (`cb->logger(cb->env, …)` logs), and fmi2DoStep's `t` and `h`.
pub fn hostile_fmus_at(dir: &Path, instantiate_act: &str, act: &str) -> PathBuf {
    hostile_fmus_all(dir, instantiate_act, act, "")
}

/// [`hostile_fmus_at`] whose fmi2Terminate also does `terminate_act` (C) before the real one.
pub fn hostile_fmus_all(dir: &Path, instantiate_act: &str, act: &str, terminate_act: &str) -> PathBuf {
    hostile_fmus_defining(dir, "", instantiate_act, act, terminate_act)
}

/// [`hostile_fmus_all`] whose C source also has `definitions` at file scope (after `cb`), e.g. the
/// function of a thread an act starts (`#include <pthread.h>` there: it links with libc's).
pub fn hostile_fmus_defining(dir: &Path, definitions: &str, instantiate_act: &str, act: &str, terminate_act: &str) -> PathBuf {
    use std::io::{Read as _, Write as _};
    let fmus = dir.join("fmus");
    std::fs::create_dir(&fmus).unwrap();
    for e in std::fs::read_dir(fmu_dir()).unwrap() {
        let e = e.unwrap();
        if e.file_name() != "Battery.fmu" {
            std::fs::copy(e.path(), fmus.join(e.file_name())).unwrap();
        }
    }
    let mut src = zip::ZipArchive::new(std::fs::File::open(fmu_dir().join("Battery.fmu")).unwrap()).unwrap();
    let mut real = Vec::new();
    src.by_name("binaries/linux64/Battery.so").unwrap().read_to_end(&mut real).unwrap();
    let lib = dir.join("lib");
    std::fs::create_dir(&lib).unwrap();
    std::fs::write(lib.join("Battery_real.so"), &real).unwrap();
    let c = dir.join("talk.c");
    std::fs::write(
        &c,
        include_str!("hostile_battery.c")
        .replace("FILE_SCOPE", definitions)
        .replace("INSTANTIATE_ACT", instantiate_act)
        .replace("TERMINATE_ACT", terminate_act)
        .replace("ACT", act),
    )
    .unwrap();
    let so = dir.join("Battery.so");
    let o = Command::new("gcc")
        .args(["-shared", "-fPIC", "-o"])
        .arg(&so)
        .arg(&c)
        .arg(format!("-L{}", lib.display()))
        .args(["-Wl,--no-as-needed", "-l:Battery_real.so", "-Wl,-rpath,$ORIGIN", "-ldl"])
        .output()
        .unwrap();
    assert!(o.status.success(), "gcc: {}", String::from_utf8_lossy(&o.stderr));
    let mut out = zip::ZipWriter::new(std::fs::File::create(fmus.join("Battery.fmu")).unwrap());
    for i in 0..src.len() {
        let e = src.by_index(i).unwrap();
        if e.name() != "binaries/linux64/Battery.so" {
            out.raw_copy_file(e).unwrap();
        }
    }
    for (name, bytes) in [("binaries/linux64/Battery_real.so", real), ("binaries/linux64/Battery.so", std::fs::read(&so).unwrap())] {
        out.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
        out.write_all(&bytes).unwrap();
    }
    out.finish().unwrap();
    fmus
}
