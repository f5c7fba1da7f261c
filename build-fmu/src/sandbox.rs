//! The generic checks ([`crate::checks`]) in a child process: build-fmu runs itself with
//! `--check-binary`, so that an FMU that crashes (a segmentation fault, an abort) or hangs in
//! a check is an error naming that check, and the packager itself neither crashes nor hangs.
//!
//! The child reports on stdout, one line each: `running<TAB>check`, `failed<TAB>check<TAB>what`,
//! `error<TAB>message`, and `done` at the end.

use crate::{Error, binary, checks, io};
use fmi_model_description::ModelDescription;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The most the child's report may hold (its lines are short; an FMU printing on stdout is cut).
const REPORT_LIMIT: u64 = 1 << 20;

/// A path as the path of a `file:` URI (RFC 3986: unreserved characters and `/` as they are).
fn percent_encoded(p: &Path) -> String {
    let mut out = String::new();
    for &b in p.as_os_str().as_encoded_bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Runs the checks on the built library `lib` of `package` in a child process, its resources
/// staged in a temporary folder as the archive will hold them. An error names each check that
/// failed, or the one during which the FMU crashed or overran `timeout` seconds.
pub fn check(lib: &Path, resources: &[(String, PathBuf)], package: &str, timeout: f64) -> Result<(), Error> {
    let staged = tempfile::Builder::new().prefix("build-fmu-check-").tempdir().map_err(io(&std::env::temp_dir()))?;
    let dir = staged.path().join("resources");
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    for (name, file) in resources {
        let dest = dir.join(name);
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        std::fs::copy(file, &dest).map_err(io(file))?;
    }
    let exe = std::env::current_exe().map_err(io(Path::new("build-fmu")))?;
    let mut child = Command::new(&exe)
        .arg("--check-binary")
        .arg(lib)
        .arg("--check-resources")
        .arg(format!("file://{}", percent_encoded(&dir)))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(io(&exe))?;
    let stdout = child.stdout.take();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(out) = stdout {
            let _ = out.take(REPORT_LIMIT).read_to_string(&mut text);
        }
        text
    });
    let deadline = Instant::now() + Duration::from_secs_f64(timeout);
    let status = loop {
        if let Some(status) = child.try_wait().map_err(io(&exe))? {
            break Some(status);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let report = reader.join().unwrap_or_default();
    let mut running = "loading the binary";
    let mut failures = Vec::new();
    let mut done = false;
    for line in report.lines() {
        let mut fields = line.splitn(3, '\t');
        match (fields.next(), fields.next(), fields.next()) {
            (Some("running"), Some(c), None) => running = c,
            (Some("failed"), Some(c), Some(what)) => failures.push(format!("{c}: {what}")),
            (Some("error"), Some(message), None) => return Err(Error::Message(format!("{package} ({}): {message}", lib.display()))),
            (Some("done"), None, None) => done = true,
            _ => {}
        }
    }
    let whose = format!("{package} ({})", lib.display());
    match status {
        None => return Err(Error::Message(format!("{whose}: the check '{running}' did not finish within {timeout} s (--check-timeout)"))),
        Some(s) if !done => {
            use std::os::unix::process::ExitStatusExt;
            let how = s.signal().map_or_else(|| format!("exit status {s}"), |n| format!("signal {n}"));
            return Err(Error::Message(format!("{whose}: the FMU crashed in the check '{running}' ({how})")));
        }
        Some(_) => {}
    }
    if failures.is_empty() {
        return Ok(());
    }
    Err(Error::Message(format!(
        "{whose}: {} of the {} generic FMI checks failed (--no-check skips them):\n  - {}",
        failures.len(),
        checks::CHECKS.len(),
        failures.join("\n  - ")
    )))
}

/// The child: the checks on `lib` in this process, reported on stdout.
pub fn child(lib: &Path, resources: Option<&str>) -> Result<(), Error> {
    let mut out = std::io::stdout();
    let one_line = |s: &str| s.replace(['\n', '\t'], " ");
    let result = (|| {
        let texts = binary::descriptions(lib, &[2])?;
        let xml = texts.into_iter().next().flatten().ok_or_else(|| Error::Message("its binary provides no FMI 2.0 description".into()))?;
        let md = ModelDescription::parse(&xml, &format!("{} (generated)", lib.display()))?;
        let library = binary::Library::open(lib)?;
        let api = checks::Api::load(&library).map_err(Error::Message)?;
        let mut progress = std::io::stdout();
        let failures = checks::run(&api, &md, resources, &mut |c| {
            let _ = writeln!(progress, "running\t{c}");
            let _ = progress.flush();
        })
        .map_err(Error::Message)?;
        Ok::<_, Error>(failures)
    })();
    let written = match result {
        Ok(failures) => failures
            .iter()
            .try_for_each(|f| writeln!(out, "failed\t{}\t{}", f.check, one_line(&f.what)))
            .and_then(|()| writeln!(out, "done")),
        Err(e) => writeln!(out, "error\t{}", one_line(&e.to_string())),
    };
    written.and_then(|()| out.flush()).map_err(io(Path::new("stdout")))
}
