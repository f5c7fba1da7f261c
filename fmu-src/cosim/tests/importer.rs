#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! The importer against the project's Battery.fmu (built by build-fmu before the Rust tests run
//! in tests/run.sh) and against broken archives made from it.

use cosim::{Error, Fmu, Slave};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

fn battery_fmu() -> PathBuf {
    let dir = std::env::var_os("HEV_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu"));
    let p = dir.join("Battery.fmu");
    assert!(p.is_file(), "{} is missing: run `cargo run --release -p build-fmu` first", p.display());
    p
}

/// A copy of Battery.fmu with entries changed: `edit(name, data)` returns the new (name, data)
/// or None to drop the entry; `extra` entries are appended.
fn rewritten(dir: &Path, edit: impl Fn(&str, Vec<u8>) -> Option<(String, Vec<u8>)>, extra: &[(&str, &[u8])]) -> PathBuf {
    let mut src = zip::ZipArchive::new(std::fs::File::open(battery_fmu()).unwrap()).unwrap();
    let out = dir.join("edited.fmu");
    let mut w = zip::ZipWriter::new(std::fs::File::create(&out).unwrap());
    let opts = zip::write::SimpleFileOptions::default();
    for i in 0..src.len() {
        let mut e = src.by_index(i).unwrap();
        let name = e.name().to_owned();
        let mut data = Vec::new();
        e.read_to_end(&mut data).unwrap();
        if let Some((n, d)) = edit(&name, data) {
            w.start_file(n, opts).unwrap();
            w.write_all(&d).unwrap();
        }
    }
    for (n, d) in extra {
        w.start_file(*n, opts).unwrap();
        w.write_all(d).unwrap();
    }
    w.finish().unwrap();
    out
}

fn load_error(path: &Path) -> String {
    match Fmu::open(path) {
        Err(e @ Error::Load { .. }) => e.to_string(),
        Err(e) => panic!("unexpected error kind: {e}"),
        Ok(_) => panic!("{} should not load", path.display()),
    }
}

#[test]
fn runs_the_battery_against_eq_2_17() {
    let fmu = Fmu::open(&battery_fmu()).unwrap();
    let mut a = Slave::new(&fmu, "a", false).unwrap();
    let mut b = Slave::new(&fmu, "b", false).unwrap();
    let (i, soc) = (a.vr("i_batt").unwrap(), a.vr("SOC").unwrap());
    for (s, current) in [(&mut a, 10.0), (&mut b, -5.0)] {
        s.setup_experiment(0.0, Some(100.0)).unwrap();
        s.enter_initialization_mode().unwrap();
        s.set_real(&[i], &[current]).unwrap();
        s.exit_initialization_mode().unwrap();
        for k in 0..100 {
            s.do_step(k as f64, 1.0).unwrap();
        }
        let mut v = [0.0];
        s.get_real(&[soc], &mut v).unwrap();
        let expected = 0.6 - current * 100.0 / (3600.0 * 6.2);
        assert!((v[0] - expected).abs() < 1e-12, "{} vs {expected}", v[0]);
    }
}

#[test]
fn an_fmu_error_names_the_instance_call_time_and_cause() {
    let fmu = Fmu::open(&battery_fmu()).unwrap();
    let mut s = Slave::new(&fmu, "battery_1", false).unwrap();
    s.setup_experiment(0.0, None).unwrap();
    s.enter_initialization_mode().unwrap();
    s.exit_initialization_mode().unwrap();
    s.do_step(0.0, 2.0).unwrap();
    let i = s.vr("i_batt").unwrap();
    let e = s.set_real(&[i], &[f64::NAN]).unwrap_err().to_string();
    assert!(e.contains("battery_1") && e.contains("fmi2SetReal") && e.contains("t = 2") && e.contains("not a finite number"), "{e}");
}

#[test]
fn broken_archives_are_refused_with_the_file_and_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let garbage = tmp.path().join("garbage.fmu");
    std::fs::write(&garbage, b"not a zip").unwrap();
    assert!(load_error(&garbage).contains("garbage.fmu: not a valid FMU"));

    let slip = rewritten(tmp.path(), |n, d| Some((n.to_owned(), d)), &[("../../escaped.txt", b"x")]);
    let e = load_error(&slip);
    assert!(e.contains("edited.fmu") && e.contains("outside the FMU's folder"), "{e}");

    let no_binary = rewritten(tmp.path(), |n, d| (!n.ends_with(".so")).then(|| (n.to_owned(), d)), &[]);
    assert!(load_error(&no_binary).contains("binaries/linux64/Battery.so is missing"));

    let not_a_library = rewritten(tmp.path(), |n, d| Some((n.to_owned(), if n.ends_with(".so") { b"junk".to_vec() } else { d })), &[]);
    assert!(load_error(&not_a_library).contains("binaries/linux64/Battery.so is not a shared library (no ELF header)"));

    let wrong_guid = rewritten(
        tmp.path(),
        |n, d| {
            let d = if n == "modelDescription.xml" {
                // one character of the GUID changed (whatever the GUID is)
                let i = String::from_utf8(d.clone()).unwrap().find("guid=\"{").unwrap() + 7;
                let mut d = d;
                d[i] = if d[i] == b'0' { b'1' } else { b'0' };
                d
            } else {
                d
            };
            Some((n.to_owned(), d))
        },
        &[],
    );
    let fmu = Fmu::open(&wrong_guid).unwrap();
    let e = Slave::new(&fmu, "g", false).err().expect("a GUID mismatch must fail").to_string();
    assert!(e.contains("edited.fmu") && e.contains("fmuGUID"), "{e}");
}
