//! `hev simulate` with a hostile Battery FMU (a gcc-built wrapper around the real one, see
//! `common::hostile_fmus`): whatever the FMU does inside a call, hev ends with a message that
//! names the component, the call and the time, never silently and never with status 0; and
//! what the FMU logs cannot grow hev's memory without limit. Needs the FMUs built
//! (`cargo run --release -p build-fmu`).

#![allow(clippy::unwrap_used, clippy::panic)] // tests may unwrap and panic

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
    let cases: [Case; 7] = [
        ("", "if (t >= 1.0) exit(0)", "called exit() in fmi2DoStep at t = 1 s", Some(1), None),
        ("", "if (t >= 1.0) exit(3)", "called exit() in fmi2DoStep at t = 1 s", Some(1), None),
        ("exit(0)", "", "called exit() in fmi2Instantiate at t = 0 s", Some(1), None),
        ("exit(3)", "", "called exit() in fmi2Instantiate at t = 0 s", Some(1), None),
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

/// An FMU whose fmi2DoStep recurses without end (from t = 1 s): the stack overflows, the
/// crash is told once, from the alternate signal stack, and the process ends by a signal
/// (SIGSEGV, or SIGABRT if the Rust runtime's handler, which runs next, takes the fault as a
/// stack overflow).
#[test]
fn an_fmu_that_overflows_the_stack_is_named_once() {
    use std::os::unix::process::ExitStatusExt as _;
    for frame in [64, 4096] {
        let dir = tempfile::tempdir().unwrap();
        let act = format!("if (t >= 1.0) {{ volatile char frame[{frame}]; frame[0] = 0; fmi2DoStep(c, t + frame[0], h, no_set); }}");
        let fmus = hostile_fmus(dir.path(), &act);
        let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "5", "--out"]).arg(dir.path().join("out")).arg("--fmu-dir").arg(&fmus).output().unwrap();
        let e = stderr(&o);
        assert!(matches!(o.status.signal(), Some(11 | 6)), "{frame}: {:?} {e}", o.status);
        assert_eq!(e.matches("hev: error: ").count(), 1, "{frame}: {e}");
        let said = format!("hev: error: component 'battery' ({}) crashed with SIGSEGV in fmi2DoStep at t = 1 s: the run is cut short", fmus.join("Battery.fmu").display());
        assert!(e.contains(&said), "{frame}: {e}");
    }
}

/// `hev run` of an SSP whose Battery calls exit(0) in fmi2DoStep at t = 1 s: the same message,
/// naming the FMU inside the archive, and status 1, not 0.
#[test]
fn hev_run_names_an_fmu_that_exits_inside_a_call() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) exit(0)");
    let ssps = dir.path().join("ssp");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["export-ssp", "--out"]).arg(&ssps).arg("--fmu-dir").arg(&fmus).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("run").arg(ssps.join("parallel.ssp")).args(["--stop", "5", "--out"]).arg(&out).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    let said = format!("hev: error: component 'battery' ({}/resources/Battery.fmu) called exit() in fmi2DoStep at t = 1 s: the run is cut short", ssps.join("parallel.ssp").display());
    assert!(e.contains(&said), "{e}");
    assert!(e.contains("results.csv.partial holds the rows written to disk so far"), "{e}");
}

/// An FMU whose library initializer calls exit(7) (run by dlopen, before any FMI call): hev
/// names the FMU and that it was loading its library, and ends with status 1.
#[test]
fn an_fmu_whose_initializer_exits_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "5", "--out"]).arg(dir.path().join("out")).arg("--fmu-dir").arg(&fmus).env("HEV_TEST_CTOR_EXIT", "7").output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    let said = format!("hev: error: FMU {} called exit() in loading its library (dlopen runs its initializers): the run is cut short", fmus.join("Battery.fmu").display());
    assert!(e.contains(&said), "{e}");
}

/// What the process cannot tell itself, its supervising parent tells (hev_master::supervise):
/// an FMU that kills the process with SIGKILL inside fmi2DoStep, and one whose library
/// initializer calls _exit(7) (no atexit handler runs). hev says how the run ended and what it
/// was doing, and ends as the run did (by SIGKILL; with status 7). Without the supervisor
/// (HEV_NO_SUPERVISOR) both end without a word: the test shows the difference.
#[test]
fn what_the_process_cannot_tell_its_supervisor_tells() {
    use std::os::unix::process::ExitStatusExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) kill(getpid(), SIGKILL)");
    let run = |env: &[(&str, &str)]| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_hev"));
        cmd.args(["simulate", "--stop", "5", "--out"]).arg(dir.path().join("out")).arg("--fmu-dir").arg(&fmus);
        for (k, v) in env {
            cmd.env(k, v);
        }
        cmd.output().unwrap()
    };
    let o = run(&[]);
    let e = stderr(&o);
    assert_eq!(o.status.signal(), Some(9), "{e}");
    assert!(e.contains("hev: error: the process running the simulation was killed by SIGKILL (signal 9) while stepping the system"), "{e}");
    let o = run(&[("HEV_NO_SUPERVISOR", "1")]);
    assert_eq!((o.status.signal(), stderr(&o).contains("hev: error")), (Some(9), false), "{}", stderr(&o));

    std::fs::create_dir(dir.path().join("ctor")).unwrap();
    let fmus = hostile_fmus(&dir.path().join("ctor"), "");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hev"));
    cmd.args(["simulate", "--stop", "5", "--out"]).arg(dir.path().join("out2")).arg("--fmu-dir").arg(&fmus);
    let o = cmd.env("HEV_TEST_CTOR_UNDERSCORE_EXIT", "7").output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(7), "{e}");
    let said = format!(
        "hev: error: the process running the simulation ended with status 7 before it finished while loading the library of FMU {}",
        fmus.join("Battery.fmu").display()
    );
    assert!(e.contains(&said), "{e}");
    assert_eq!(e.matches("hev: error").count(), 1, "{e}");
}

/// Runs `hev simulate --stop 5` with the FMUs `fmus`, whose Battery creates the file
/// $HEV_TEST_HUNG when the test is to send `sig`, sends `sig` then, and
/// gives the status, stderr and the output folder (bounded waits: a broken build fails the
/// test instead of hanging it).
fn signalled(dir: &Path, fmus: &Path, sig: i32) -> (std::process::ExitStatus, String, std::path::PathBuf) {
    let mark = dir.join("hung");
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_hev"))
        .args(["simulate", "--stop", "5", "--out"])
        .arg(&out)
        .arg("--fmu-dir")
        .arg(fmus)
        .env("HEV_TEST_HUNG", &mark)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut waited = 0;
    while !mark.exists() && waited < 600 {
        std::thread::sleep(std::time::Duration::from_millis(100));
        waited += 1;
    }
    assert!(mark.exists(), "the FMU never reached t = 1 s");
    // SAFETY: a signal to the child we started.
    unsafe { libc::kill(child.id() as i32, sig) };
    for _ in 0..300 {
        if let Some(status) = child.try_wait().unwrap() {
            let mut e = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut e).unwrap();
            return (status, e, out);
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.kill().unwrap();
    panic!("signal {sig}: hev still runs 30 s after it");
}

/// An FMU whose fmi2DoStep never returns (from t = 1 s): the first SIGINT or SIGTERM, which
/// would stop the run at its next row, cannot; after the grace (2 s) hev names the call that
/// did not return and ends with 128 + the signal, as the signal would.
#[test]
fn a_call_that_never_returns_is_ended_by_the_first_signal_with_a_message() {
    for (sig, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let dir = tempfile::tempdir().unwrap();
        let act = r#"if (t >= 1.0) { fclose(fopen(getenv("HEV_TEST_HUNG"), "w")); for (;;) sleep(1); }"#;
        let (status, e, _) = signalled(dir.path(), &hostile_fmus(dir.path(), act), sig);
        assert_eq!(status.code(), Some(128 + sig), "{name}: {e}");
        let fmu = dir.path().join("fmus/Battery.fmu");
        let said = format!("hev: error: component 'battery' ({}) did not return from fmi2DoStep at t = 1 s within 2 s of {name}: the run is cut short", fmu.display());
        assert!(e.contains(&said), "{name}: {e}");
        assert!(e.contains("results.csv.partial holds the rows written to disk so far"), "{name}: {e}");
    }
}

/// A slow FMU is not a hung one: a SIGINT comes inside an fmi2DoStep that takes 1.9 s, the
/// run stops after that step, and its fmi2Terminate takes 4 s: when the grace (2 s) ends, hev
/// is inside a call, but a later one than the signal came in, and goes on to end as any
/// interrupted run (status 130, the results kept, the summary's warning).
#[test]
fn a_slow_fmu_inside_a_later_call_after_the_grace_is_not_taken_as_hung() {
    let dir = tempfile::tempdir().unwrap();
    let step = r#"if (t >= 1.0) { fclose(fopen(getenv("HEV_TEST_HUNG"), "w")); struct timespec ts = {1, 900000000}; while (nanosleep(&ts, &ts)); }"#;
    let terminate = r#"if (access(getenv("HEV_TEST_HUNG"), F_OK) == 0) { struct timespec ts = {4, 0}; while (nanosleep(&ts, &ts)); }"#;
    let fmus = common::hostile_fmus_all(dir.path(), "", step, terminate);
    let (status, e, out) = signalled(dir.path(), &fmus, libc::SIGINT);
    assert!(!e.contains("did not return"), "{e}");
    assert_eq!(status.code(), Some(130), "{e}");
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(summary.contains("WARNING: interrupted at t = 1.001 s by SIGINT"), "{e}\n{summary}");
}

/// An FMU that closes stderr, then crashes: the message is written by the supervising parent,
/// whose stderr the FMU cannot touch (before, hev ended by SIGSEGV with no word).
#[test]
fn an_fmu_that_closes_stderr_then_crashes_is_still_named() {
    use std::os::unix::process::ExitStatusExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) { close(2); *(volatile int *)0 = 1; }");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "5", "--no-plots", "--out"]).arg(dir.path().join("out")).arg("--fmu-dir").arg(&fmus).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.signal(), Some(libc::SIGSEGV), "{e}");
    let said = format!("hev: error: component 'battery' ({}) crashed with SIGSEGV in fmi2DoStep at t = 1 s: the run is cut short", fmus.join("Battery.fmu").display());
    assert!(e.contains(&said), "{e}");
    assert_eq!(e.matches("hev: error").count(), 1, "{e}");
}

/// A process that an FMU forks (a daemon that closes its standard streams and lives on) holds
/// the supervisor's report pipe: hev ends with its run, not when that process does (before, it
/// waited for it: the file it makes at its end was there when hev returned).
#[test]
fn a_process_an_fmu_forks_does_not_keep_hev_waiting() {
    let dir = tempfile::tempdir().unwrap();
    let mark = dir.path().join("daemon-ended");
    let act = format!(
        r#"static int forked; if (!forked) {{ forked = 1; if (fork() == 0) {{ close(0); close(1); close(2); sleep(20); fclose(fopen("{}", "w")); _exit(0); }} }}"#,
        mark.display()
    );
    let fmus = hostile_fmus(dir.path(), &act);
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "2", "--no-plots", "--out"]).arg(dir.path().join("out")).arg("--fmu-dir").arg(&fmus).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!mark.exists(), "hev waited for the FMU's forked process to end");
    assert!(dir.path().join("out/results.csv").is_file());
}

/// An FMU that hangs after it ignores SIGINT and SIGTERM, or blocks every signal on the thread
/// that calls it, or stops the process (SIGSTOP): the first signal still ends the run, with a
/// message that says why (before, each kept hev running after it).
#[test]
fn an_fmu_that_ignores_blocks_or_stops_on_the_signal_is_ended_by_it() {
    let hang = r#"fclose(fopen(getenv("HEV_TEST_HUNG"), "w")); for (;;) sleep(1);"#;
    let cases = [
        (format!("if (t >= 1.0) {{ signal(SIGINT, SIG_IGN); signal(SIGTERM, SIG_IGN); {hang} }}"), "the process running the simulation did not take SIGINT within 2 s"),
        (format!("if (t >= 1.0) {{ sigset_t all; sigfillset(&all); pthread_sigmask(SIG_BLOCK, &all, NULL); {hang} }}"), "a thread that runs an FMU blocks signals (code the FMU runs blocked them) and did not end within 2 s of SIGINT"),
        (r#"static int stopped; if (t >= 1.0 && !stopped) { stopped = 1; fclose(fopen(getenv("HEV_TEST_HUNG"), "w")); raise(SIGSTOP); }"#.to_owned(), "interrupted by SIGINT at t = 1"),
    ];
    for (act, said) in cases {
        let dir = tempfile::tempdir().unwrap();
        let (status, e, _) = signalled(dir.path(), &hostile_fmus(dir.path(), &act), libc::SIGINT);
        assert_eq!(status.code(), Some(130), "{act}: {e}");
        assert!(e.contains(said), "{act}: expected '{said}' in: {e}");
    }
}

/// `hev simulate --stop 2 --no-plots` with the FMUs of `fmus` into `out`.
fn simulate(fmus: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "2", "--no-plots", "--out"]).arg(out).arg("--fmu-dir").arg(fmus).output().unwrap()
}

/// An FMU that sets the rounding mode upward in every fmi2DoStep (the master's time stamps
/// `start + k h` came out 1 ulp high: 1.0000000000000002), or flush-to-zero and
/// denormals-are-zero in fmi2Instantiate (as a library built with -ffast-math does when
/// loaded): the MXCSR is the master's too. The master sets its own back after the call: its
/// results.csv is byte for byte that of the real FMUs (the real Battery steps with the master's
/// bits, as the wrapper changes them after it), and one warning, on stderr and in summary.txt,
/// names the component, the call and what changed.
#[test]
fn an_fmu_that_changes_the_floating_point_environment_is_set_back_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let good = simulate(&common::fmu_dir(), &dir.path().join("good"));
    assert_eq!(good.status.code(), Some(0), "{}", stderr(&good));
    let reference = std::fs::read(dir.path().join("good/results.csv")).unwrap();
    let cases = [
        ("", "int s = real_step(c, t, h, no_set); fesetround(FE_UPWARD); return s", "fmi2DoStep at t = 0 s changed the floating-point environment (the rounding mode from to nearest to upward)"),
        ("_mm_setcsr(_mm_getcsr() | 0x8040)", "", "fmi2Instantiate at t = 0 s changed the floating-point environment (flush-to-zero from off to on; denormals-are-zero from off to on)"),
    ];
    for (n, (inst, step, said)) in cases.into_iter().enumerate() {
        let d = dir.path().join(n.to_string());
        std::fs::create_dir(&d).unwrap();
        let fmus = common::hostile_fmus_at(&d, inst, step);
        let o = simulate(&fmus, &d.join("out"));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "{e}");
        assert!(std::fs::read(d.join("out/results.csv")).unwrap() == reference, "case {n}: results.csv differs from the real FMUs'");
        assert_eq!(e.matches("changed the floating-point environment").count(), 1, "{e}");
        assert!(e.contains("component 'battery' (") && e.contains(said), "{e}");
        let summary = std::fs::read_to_string(d.join("out/summary.txt")).unwrap();
        assert!(summary.contains("WARNING: the co-simulation: component 'battery' (") && summary.contains(said), "{summary}");
    }
}

/// An FMU that forks inside fmi2DoStep, both processes coming back from the call: the copy
/// ends there, silently, and hev's results.csv is byte for byte that of the real FMUs, exit 0.
/// Before, both went on as masters writing rows into the one open results file (twice the
/// rows) and one of them failed on the rename ("results.csv: No such file or directory").
#[test]
fn an_fmu_that_forks_and_returns_twice_leaves_one_master() {
    let dir = tempfile::tempdir().unwrap();
    let good = simulate(&common::fmu_dir(), &dir.path().join("good"));
    assert_eq!(good.status.code(), Some(0), "{}", stderr(&good));
    let fmus = hostile_fmus(dir.path(), "static int forked; if (t >= 1.0 && !forked) { forked = 1; fork(); }");
    let o = simulate(&fmus, &dir.path().join("out"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("error"), "{}", stderr(&o));
    let rows = std::fs::read(dir.path().join("out/results.csv")).unwrap();
    assert!(rows == std::fs::read(dir.path().join("good/results.csv")).unwrap(), "results.csv differs from the real FMUs'");
}

/// An FMU that changes the working folder inside a call, with a relative `--out`: every file
/// of the run is in that `--out`, none where the FMU went, exit 0. Before, the rename of
/// results.csv.partial was looked for from the FMU's folder: "out/results.csv: No such file or
/// directory", the rows left in the .partial, and the summary and plots would have gone there.
#[test]
fn an_fmu_that_changes_the_working_folder_moves_no_file_of_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(elsewhere.join("out")).unwrap();
    let fmus = hostile_fmus(dir.path(), &format!("if (t >= 1.0) chdir(\"{}\")", elsewhere.display()));
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).current_dir(dir.path()).args(["simulate", "--stop", "2", "--out", "out", "--fmu-dir"]).arg(&fmus).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in ["results.csv", "summary.txt", "summary.csv", "traces.png"] {
        assert!(dir.path().join("out").join(f).is_file(), "{f}");
    }
    assert_eq!(std::fs::read_dir(elsewhere.join("out")).unwrap().count(), 0, "files written where the FMU went");
}

/// A thread that an FMU starts in fmi2Terminate and that crashes once the run's results.csv is
/// there (while the summary and plots are written), into an `--out` that holds an earlier
/// run's files: the supervisor says so, not that the run was cut short while stepping (before:
/// "while stepping the system … from t = 0 s: the run is cut short"); hev ends by the same
/// signal, results.csv holds the complete rows and no summary or plot of the earlier run is
/// beside them (before: the earlier run's summary.txt and plots, of another stop time).
#[test]
fn a_crash_after_the_run_is_told_as_after_the_run() {
    use std::os::unix::process::ExitStatusExt as _;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let earlier = Command::new(env!("CARGO_BIN_EXE_hev")).args(["simulate", "--stop", "3", "--out"]).arg(&out).arg("--fmu-dir").arg(common::fmu_dir()).output().unwrap();
    assert!(earlier.status.success(), "{}", stderr(&earlier));
    // (the thread waits for the new results.csv: another file at the name than the earlier one)
    let late = "#include <pthread.h>\n#include <sys/stat.h>\nstatic void *late(void *a) { struct stat was, now; stat(getenv(\"HEV_TEST_RESULTS\"), &was); while (stat(getenv(\"HEV_TEST_RESULTS\"), &now) != 0 || now.st_ino == was.st_ino) usleep(100); *(volatile int *)0 = 1; return a; }";
    let fmus = common::hostile_fmus_defining(dir.path(), late, "", "", "pthread_t th; pthread_create(&th, 0, late, 0)");
    let o = Command::new(env!("CARGO_BIN_EXE_hev"))
        .args(["simulate", "--stop", "2", "--out"])
        .arg(&out)
        .arg("--fmu-dir")
        .arg(&fmus)
        .env("HEV_TEST_RESULTS", out.join("results.csv"))
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.signal(), Some(libc::SIGSEGV), "{e}");
    let said = format!(
        "hev: error: the process running the simulation was killed by SIGSEGV (signal 11) while finishing after the run (its rows complete in {}): the summary and plots not written yet are missing (none of an earlier run is left beside the rows)",
        out.join("results.csv").display()
    );
    assert!(e.contains(&said), "{e}");
    assert_eq!(std::fs::read_to_string(out.join("results.csv")).unwrap().lines().last().unwrap().split(',').next(), Some("2"));
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap_or_default();
    assert!(!summary.contains("0 to 3.0 s"), "the earlier run's summary beside the new rows: {summary}");
    for plot in ["traces.png", "operating_points.png"] {
        assert!(!out.join(plot).exists() || summary.contains("0 to 2.0 s"), "the earlier run's {plot} beside the new rows");
    }
}

/// An FMU that closes standard output (descriptor 1) inside a call: hev puts it back for its
/// summary and says so, exit 0 (before: the summary went nowhere, exit 0, not a word). One
/// that sets the umask to 0: the files hev writes keep the mode of the umask hev started with
/// (0644 under 022; before: 0666, writable by anyone).
#[test]
fn an_fmu_that_closes_stdout_or_changes_the_umask_changes_nothing_hev_writes() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) { close(1); umask(0); }");
    let out = dir.path().join("out");
    let o = Command::new("sh").arg("-c").arg("umask 022; exec \"$0\" simulate --stop 2 --out \"$1\" --fmu-dir \"$2\"").arg(env!("CARGO_BIN_EXE_hev")).arg(&out).arg(&fmus).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains(&format!("results in {}", out.display())), "stdout: {printed}");
    assert!(e.contains("hev: warning: code hev loaded (an FMU) closed or replaced standard output during the run: hev put it back for its own output"), "{e}");
    for f in ["results.csv", "summary.txt", "summary.csv", "traces.png", "operating_points.png"] {
        let mode = std::fs::metadata(out.join(f)).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "{f}: {mode:o}");
    }
}
