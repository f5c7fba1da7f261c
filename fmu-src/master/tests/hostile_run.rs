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

/// An FMU that calls exit() (with 0, as a success, or 3) or crashes (a segfault, abort())
/// inside fmi2DoStep at t = 1 s or inside fmi2Instantiate: hev says which component, which call
/// and the time, and what is on disk; an exit ends it with status 1 (never 0), a crash by the
/// same signal (as a shell or a supervisor reports it).
#[test]
fn an_fmu_that_exits_or_crashes_inside_a_call_is_named_with_the_call_and_time() {
    use std::os::unix::process::ExitStatusExt as _;
    let segv = "*(volatile int *)0 = 0";
    // (fmi2Instantiate's act, fmi2DoStep's, what hev says, exit status, signal)
    type Case<'a> = (&'a str, &'a str, &'a str, Option<i32>, Option<i32>);
    let cases: [Case; 6] = [
        ("", "if (t >= 1.0) exit(0)", "called exit() in fmi2DoStep at t = 1 s", Some(1), None),
        ("", "if (t >= 1.0) exit(3)", "called exit() in fmi2DoStep at t = 1 s", Some(1), None),
        ("exit(0)", "", "called exit() in fmi2Instantiate at t = 0 s", Some(1), None),
        ("", &format!("if (t >= 1.0) {segv}"), "crashed with SIGSEGV in fmi2DoStep at t = 1 s", None, Some(11)),
        ("", "if (t >= 1.0) abort()", "crashed with SIGABRT in fmi2DoStep at t = 1 s", None, Some(6)),
        (segv, "", "crashed with SIGSEGV in fmi2Instantiate at t = 0 s", None, Some(11)),
    ];
    for (inst, step, said, code, signal) in cases {
        let dir = tempfile::tempdir().unwrap();
        let fmus = common::hostile_fmus_at(dir.path(), inst, step);
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "5", "--out"]).arg(&out).arg("--fmu-dir").arg(&fmus).output().unwrap();
        let e = stderr(&o);
        assert_eq!((o.status.code(), o.status.signal()), (code, signal), "{inst} {step}: {e}");
        let battery = format!("hev: error: component 'battery' ({}) {said}", fmus.join("Battery.fmu").display());
        assert!(e.contains(&battery), "{inst} {step}: {e}");
        let csv = out.join("results.csv");
        assert!(e.contains(&format!("; {} is as before the run; {}.partial holds the rows written to disk so far", csv.display(), csv.display())), "{inst} {step}: {e}");
        assert!(!csv.exists(), "{inst} {step}");
    }
}
