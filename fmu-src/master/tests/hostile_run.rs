//! `hev simulate` with a hostile Battery FMU (a gcc-built wrapper around the real one, see
//! `common::hostile_fmus`): whatever the FMU does inside a call, hev ends with a message that
//! names the component, the call and the time, never silently and never with status 0; and
//! what the FMU logs cannot grow hev's memory without limit. Needs the FMUs built
//! (`cargo run --release -p build-fmu`).

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::hostile_fmus;
use std::path::Path;
use std::process::{Command, Output};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `hev simulate --stop STOP --fmu-dir FMUS --out OUT` under a limit of `kb` of virtual memory.
fn simulate_limited(fmus: &Path, out: &Path, stop: &str, kb: u32) -> Output {
    let cmd = format!("ulimit -v {kb}; exec \"$0\" simulate --stop \"$1\" --out \"$2\" --fmu-dir \"$3\"");
    Command::new("sh").arg("-c").arg(cmd).arg(env!("CARGO_BIN_EXE_hev")).arg(stop).arg(out).arg(fmus).output().unwrap()
}

/// An FMU that logs an 8 KB message at every step of 1 ms, then fails at 99.9 s: 100k messages
/// (800 MB if every one were kept) within 400 MB of virtual memory, and the error still
/// names the call and time and gives the FMU's last message.
#[test]
fn a_flood_of_log_messages_is_bounded_and_the_last_ones_are_told() {
    let dir = tempfile::tempdir().unwrap();
    let act = r#"{
        static char big[8001];
        if (!big[0]) memset(big, 'x', 8000);
        cb->logger(cb->env, "battery", 0, "flood", "message at t = %.4f s: %s", t, big);
        if (t >= 99.9) { cb->logger(cb->env, "battery", 3, "flood", "the last word at t = %.4f s", t); return 3; }
    }"#;
    let fmus = hostile_fmus(dir.path(), act);
    let o = simulate_limited(&fmus, &dir.path().join("out"), "100", 400_000);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{}", &e[..e.len().min(2000)]);
    assert!(e.contains("fmi2DoStep returned Error at t = 99.9"), "{}", &e[..e.len().min(2000)]);
    assert!(e.contains("the last word at t = 99.9"), "{}", &e[..e.len().min(2000)]);
}
