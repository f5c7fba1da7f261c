//! `hev sweep` as a user runs it, on what can go wrong around a sweep: a second writer into
//! its `--out` (the lock `simulate` takes), another spec's rows there, a `sweep.csv` edited by
//! hand or cut short, a spec too large to expand, a reader that closes the pipe, and the checks
//! of `simulate` on the step, stop and output interval. Each case is a clear refusal before any
//! work, with the file and line, and the user's file left as it was; or it is handled and the
//! output says how. Needs the FMUs built (`cargo run --release -p build-fmu`).

#![allow(clippy::unwrap_used)] // tests may unwrap (the helpers too)

mod common;

use common::{fmu_dir, hostile_fmus, hostile_fmus_defining};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `hev sweep SPEC --out OUT --no-plots --fmu-dir … EXTRA…`.
fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hev"))
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .arg("--no-plots")
        .arg("--fmu-dir")
        .arg(fmu_dir())
        .args(extra)
        .output()
        .unwrap()
}

/// `dir/fmus` with a copy of every built FMU but `except` (a file name, or "" for none).
fn copy_of_the_fmus(dir: &Path, except: &str) -> PathBuf {
    let fmus = dir.join("fmus");
    std::fs::create_dir(&fmus).unwrap();
    for e in std::fs::read_dir(fmu_dir()).unwrap() {
        let e = e.unwrap();
        if e.file_name() != except {
            std::fs::copy(e.path(), fmus.join(e.file_name())).unwrap();
        }
    }
    fmus
}

/// `hev sweep SPEC --out OUT --plan --fmu-dir FMUS` started, its stdout to `stdout`, its
/// stderr piped.
fn spawn_plan(spec: &Path, out: &Path, fmus: &Path, stdout: Stdio) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hev"))
        .arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--plan", "--fmu-dir"])
        .arg(fmus)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The plan `hev sweep SPEC --plan` prints (its cases as the workers are sent them).
fn planned(spec: &Path, out: &Path, fmus: &Path) -> serde_json::Value {
    let plan = spawn_plan(spec, out, fmus, Stdio::piped()).wait_with_output().unwrap();
    serde_json::from_slice(&plan.stdout).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Two runs of NEDC's first 2 s.
const SPEC: &str = "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n";

/// A folder with SPEC swept into `out`: (spec, out, sweep.csv's text).
fn swept(dir: &Path) -> (PathBuf, PathBuf, String) {
    let spec = write(dir, "s.toml", SPEC);
    let out = dir.join("out");
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(text.lines().count(), 3, "{text}");
    (spec, out, text)
}

/// A refusal: the command failed, said `what` (each fragment), and left sweep.csv as `before`.
fn refused(o: &Output, out: &Path, before: &str, what: &[&str]) {
    let e = stderr(o);
    assert!(!o.status.success(), "not refused: {e}\n{}", stdout(o));
    for w in what {
        assert!(e.contains(w), "{w:?} not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), before, "sweep.csv changed");
}

/// The rows without their last cell (wall_time_s, each run's own).
fn figures(text: &str) -> Vec<String> {
    text.lines().map(|l| l.rsplit_once(',').unwrap().0.to_owned()).collect()
}

#[test]
fn a_sweep_into_an_out_another_hev_holds_is_refused_with_simulates_message() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    // the lock `hev simulate` takes (outdir::lock), held here as a running simulate holds it
    let held = hev_master::outdir::lock(&out).unwrap();
    for extra in [&[][..], &["--no-run"][..]] {
        let o = sweep(&spec, &out, extra);
        let e = stderr(&o);
        assert!(!o.status.success(), "{extra:?}: {e}");
        assert!(
            e.contains(&format!("another hev run is writing into {} (it holds {}): wait for it to end, or choose another --out", out.display(), out.join(".hev.lock").display())),
            "{extra:?}: {e}"
        );
        assert!(!out.join("sweep.csv").exists(), "{extra:?}");
    }
    drop(held);
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn another_specs_rows_in_the_out_are_refused_not_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let (_, out, before) = swept(dir.path());
    // the same columns, one run in common (excluding) and one other (ecms for mixed)
    let b = write(dir.path(), "b.toml", &SPEC.replace("\"mixed\"", "\"ecms\""));
    for extra in [&[][..], &["--plan"][..], &["--no-run"][..]] {
        let o = sweep(&b, &out, extra);
        refused(&o, &out, &before, &["1 row of", "not a case of", "line 3", "another --out", "--drop-other-rows"]);
    }
    // other columns: every row is another spec's
    let c = write(dir.path(), "c.toml", &format!("{SPEC}\"controller.v_em_limit\" = [5.0]\n"));
    refused(&sweep(&c, &out, &[]), &out, &before, &["2 rows of", "under another spec's columns", "--drop-other-rows"]);
    // asked for: the other row is dropped, and the output says so; the common run is kept
    let o = sweep(&b, &out, &["--drop-other-rows"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("dropped 1 row"), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (1 run now)"), "{}", stdout(&o));
    let after = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(after.lines().nth(1), before.lines().nth(1), "the common run's row kept as it was");
    assert!(after.lines().nth(2).unwrap().contains(",ecms,"), "{after}");
}

/// Each hand edit of sweep.csv that would lose or trust something is refused with its line
/// and what was expected, and the file is left as it was.
#[test]
fn a_hand_edited_sweep_csv_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, out, before) = swept(dir.path());
    let lines: Vec<&str> = before.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let with_cell = |line: &str, i: usize, v: &str| {
        let mut cells: Vec<&str> = line.split(',').collect();
        cells[i] = v;
        cells.join(",")
    };
    let file = |ls: &[String]| ls.iter().map(|l| format!("{l}\n")).collect::<String>();
    let own = |ls: &[&str]| ls.iter().map(|l| (*l).to_owned()).collect::<Vec<String>>();
    let mut cases: Vec<(&str, String, Vec<String>)> = Vec::new();
    cases.push(("a renamed column", before.replacen("status", "state", 1), vec!["sweep.csv:1:".into(), format!("column {} ", col("status") + 1), "`status`".into()]));
    cases.push(("';' separators", before.replace(',', ";"), vec!["sweep.csv:1:".into(), "';'".into()]));
    let mut extra = own(&lines);
    extra[0].push_str(",my_note");
    extra[1].push_str(",keep me");
    extra[2].push_str(",me too");
    cases.push(("an extra column of the user's", file(&extra), vec!["sweep.csv:1:".into(), format!("column {}", header.len() + 1)]));
    let mut dup = own(&lines);
    dup.push(with_cell(lines[1], col("fuel_l_per_10km"), "0.5"));
    cases.push(("a duplicate run_id with other figures", file(&dup), vec!["sweep.csv:4:".into(), "line 2".into(), "fuel_l_per_10km".into()]));
    for (what, v) in [("garbage", "abc"), ("nothing", "")] {
        let mut bad = own(&lines);
        bad[1] = with_cell(lines[1], col("fuel_l_per_10km"), v);
        cases.push((what, file(&bad), vec!["sweep.csv:2:".into(), format!("column {} (fuel_l_per_10km)", col("fuel_l_per_10km") + 1)]));
    }
    let mut status = own(&lines);
    status[2] = with_cell(lines[2], col("status"), "okay");
    cases.push(("an unknown status", file(&status), vec!["sweep.csv:3:".into(), "ok, stranded or error".into()]));
    let mut short = own(&lines);
    short[1] = lines[1].rsplit_once(',').unwrap().0.to_owned();
    cases.push(("a row with a cell less", file(&short), vec!["sweep.csv:2:".into(), format!("{} cells", header.len() - 1)]));
    // a NUL byte (the zeros a file system can leave at the end of a file being written when
    // the machine stops) is named where it is, not taken for a last line cut short
    cases.push(("a NUL appended", format!("{before}\0"), vec![format!("sweep.csv:{}:1: a NUL byte", lines.len() + 1)]));
    cases.push(("zeros at the end", format!("{before}{}", "\0".repeat(4096)), vec![format!("sweep.csv:{}:1: a NUL byte", lines.len() + 1)]));
    let mut nul = own(&lines);
    nul[2] = with_cell(lines[2], col("status"), "o\0k");
    let at = lines[2].split(',').take(col("status")).map(|c| c.len() + 1).sum::<usize>() + 2;
    cases.push(("a NUL in a cell", file(&nul), vec![format!("sweep.csv:3:{at}: a NUL byte")]));
    for (what, text, want) in cases {
        std::fs::write(out.join("sweep.csv"), &text).unwrap();
        let want: Vec<&str> = want.iter().map(String::as_str).collect();
        for extra in [&[][..], &["--plan"][..]] {
            let o = sweep(&spec, &out, extra);
            let e = stderr(&o);
            assert!(!o.status.success(), "{what} {extra:?}: not refused: {e}");
            for w in &want {
                assert!(e.contains(w), "{what} {extra:?}: {w:?} not in: {e}");
            }
            assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), text, "{what}: sweep.csv changed");
        }
    }
    // the same row twice, as hev writes it for two cases of one run: the same, no refusal
    std::fs::write(out.join("sweep.csv"), file(&[own(&lines), vec![lines[1].to_owned()]].concat())).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success() && stdout(&o).contains("(0 run now)"), "{}", stderr(&o));
}

/// A last line cut short (an interrupted write, no line end) is cut off and its run runs
/// again, and the output says so; a last line that only lacks its line end is kept.
#[test]
fn a_truncated_last_line_is_cut_off_and_its_run_runs_again() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, out, before) = swept(dir.path());
    let cut = &before[..before.len() - before.lines().nth(2).unwrap().len() / 2];
    std::fs::write(out.join("sweep.csv"), cut).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.csv:3: ") && stderr(&o).contains("runs again"), "{}", stderr(&o));
    assert!(stdout(&o).contains("(1 run now)"), "{}", stdout(&o));
    let after = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(figures(&after), figures(&before));
    // only the line end missing: the row is whole, nothing runs, nothing is lost
    std::fs::write(out.join("sweep.csv"), after.trim_end_matches('\n')).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success() && stdout(&o).contains("(0 run now)"), "{}\n{}", stderr(&o), stdout(&o));
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), after);
}

/// The same in a sweep.csv whose lines end in CRLF (saved by an editor on Windows): the last
/// line cut short is told at its own line and runs again, nothing else is lost; an error in a
/// whole row names that row's line. Before, the cut line was a refusal naming the line before
/// it ("sweep.csv:2: 16 cells, the header has 31"), and every error was a line early.
#[test]
fn in_a_crlf_sweep_csv_a_cut_last_line_runs_again_and_errors_name_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, out, before) = swept(dir.path());
    let crlf = before.replace('\n', "\r\n");
    let cut = &crlf[..crlf.len() - before.lines().nth(2).unwrap().len() / 2];
    std::fs::write(out.join("sweep.csv"), cut).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("sweep.csv:3: the last line is cut short"), "{}", stderr(&o));
    assert!(stdout(&o).contains("(1 run now)"), "{}", stdout(&o));
    assert_eq!(figures(&std::fs::read_to_string(out.join("sweep.csv")).unwrap()), figures(&before));
    let bad = crlf.replacen(",ok,", ",fine,", 2).replacen(",fine,", ",ok,", 1);
    std::fs::write(out.join("sweep.csv"), &bad).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(!o.status.success() && stderr(&o).contains("sweep.csv:3: "), "{}", stderr(&o));
}

/// `sh -c 'ulimit -v 3 GB; exec hev sweep SPEC --out OUT --plan EXTRA'`: a sweep expanded
/// without a limit would end in an allocation failure here, not take the machine's memory.
fn plan_bounded(spec: &Path, out: &Path, extra: &str) -> Output {
    let cmd = format!("ulimit -v 3000000; exec \"$0\" sweep \"$1\" --out \"$2\" --plan --fmu-dir \"$3\" {extra}");
    Command::new("sh").arg("-c").arg(cmd).arg(env!("CARGO_BIN_EXE_hev")).arg(spec).arg(out).arg(fmu_dir()).output().unwrap()
}

#[test]
fn a_sweep_too_large_to_expand_is_refused_before_it_is_expanded() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let axes: String = (1..=9).map(|i| format!("\"controller.x{i}\" = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]\n")).collect();
    let grid = write(dir.path(), "grid.toml", &format!("[grid]\n{axes}"));
    let sample = |n: &str| format!("[sample]\nmethod = \"random\"\nn = {n}\nranges = {{ \"controller.v_em_limit\" = [3.0, 19.0] }}\n");
    let big = write(dir.path(), "big.toml", &sample("1000000000000"));
    let mid = write(dir.path(), "mid.toml", &sample("100000000"));
    let max = write(dir.path(), "max.toml", &sample(&i64::MAX.to_string()));
    let mut table = String::from("strategy\n");
    table.push_str(&"excluding\n".repeat(1_000_001));
    write(dir.path(), "cases.csv", &table);
    let rows = write(dir.path(), "table.toml", "[table]\nfile = \"cases.csv\"\n");
    for (spec, n) in [(&grid, "1000000000"), (&big, "1000000000000"), (&mid, "100000000"), (&max, &i64::MAX.to_string()[..]), (&rows, "more than 1000000")] {
        let o = plan_bounded(spec, &out, "");
        let e = stderr(&o);
        assert!(!o.status.success() && o.status.code() == Some(1), "{}: {:?} {e}", spec.display(), o.status);
        assert!(e.contains(n) && e.contains("more than the limit of 1000000 cases (--max-cases N raises it)"), "{}: {e}", spec.display());
        assert!(!e.contains("panicked") && !e.contains("memory allocation"), "{e}");
        assert!(!out.exists());
    }
    // the limit is the flag's: 4 cases over a limit of 3, then within one of 4
    let four = write(dir.path(), "four.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n\"controller.v_em_limit\" = [5.0, 10.0]\n");
    let o = plan_bounded(&four, &out, "--max-cases 3");
    assert!(!o.status.success() && stderr(&o).contains("4 cases") && stderr(&o).contains("the limit of 3 cases"), "{}", stderr(&o));
    let o = plan_bounded(&four, &out, "--max-cases 4");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn the_plan_into_a_closed_pipe_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let mut child = spawn_plan(&spec, &dir.path().join("out"), &fmu_dir(), Stdio::piped());
    // the reader goes away before the plan is written (`| head -c 0`)
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert!(!e.contains("panicked") && !e.contains("Broken pipe"), "{e}");
    assert!(o.status.success(), "{:?}: {e}", o.status);
}

/// The sweep checks each case's step, stop and output interval with the function `hev
/// simulate` uses (study::timing): the same refusals and warnings, at the spec's line.
#[test]
fn a_sweep_applies_simulates_checks_of_step_stop_and_output_interval() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (name, base, want) in [
        ("interval", "step = 0.1\noutput_interval = 0.15\nstop = 10.0", "output_interval 0.15 s is not a whole number of step 0.1 s steps"),
        ("stop", "step = 0.3\noutput_interval = 0.3\nstop = 10.0", "stop 10 s is not a whole number of step 0.3 s steps (33.3333 steps): choose a step that divides it, or stop 9.9"),
        ("tiny", "step = 1e-9", "is 1180000000000 steps, more than the limit of 50000000 (--max-steps N raises it)"),
    ] {
        let spec = write(dir.path(), &format!("{name}.toml"), &format!("[base]\n{base}\n[grid]\nstrategy = [\"excluding\"]\n"));
        // (the plan first: a run of 1e-9 s steps that was not refused would take hours)
        for extra in [&["--plan"][..], &[][..]] {
            let o = sweep(&spec, &out, extra);
            let e = stderr(&o);
            assert!(!o.status.success(), "{name} {extra:?}: {e}");
            assert!(e.contains(&format!("{name}.toml:2: ")) && e.contains(want), "{name} {extra:?}: {e}");
            assert!(!out.exists(), "{name}: nothing written");
        }
    }
    // a step of 1 s with rows every 0.1 s: refused as simulate refuses it
    let spec = write(dir.path(), "one.toml", "[base]\nstep = 1.0\nstop = 4.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let o = sweep(&spec, &out, &["--plan"]);
    assert!(!o.status.success() && stderr(&o).contains("one.toml:2: output_interval 0.1 s is not a whole number of step 1 s steps"), "{}", stderr(&o));
    // a step of 2 s runs, with simulate's warning at the step's line
    let spec = write(dir.path(), "coarse.toml", "[base]\nstep = 2.0\noutput_interval = 2.0\nstop = 4.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let o = sweep(&spec, &out, &["--plan"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("warning").count(), 1, "{e}");
    assert!(e.contains("coarse.toml:2: warning: step 2 s is coarser than the cycle's resolution of 1 s: the demand is sampled, not followed"), "{e}");
}

/// `hev sweep-case` with its stdout closed (`>&-`) would lose every reply: refused.
#[test]
fn sweep_case_with_its_stdout_closed_is_refused() {
    let o = Command::new("sh")
        .arg("-c")
        .arg("echo '{not json' | exec \"$0\" sweep-case --serve --fmu-dir \"$1\" >&-")
        .arg(env!("CARGO_BIN_EXE_hev"))
        .arg(fmu_dir())
        .output()
        .unwrap();
    assert!(!o.status.success() && stderr(&o).contains("stdout is closed"), "{:?} {}", o.status, stderr(&o));
}

/// A line far longer than any case (1.2 GB, under a 1 GB memory limit) is refused without being
/// held, and the worker goes on to the next line.
#[test]
fn sweep_case_refuses_a_line_longer_than_any_case_and_goes_on() {
    use std::io::Write as _;
    let cmd = "ulimit -v 1000000; exec \"$0\" sweep-case --serve --fmu-dir \"$1\"";
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(cmd)
        .arg(env!("CARGO_BIN_EXE_hev"))
        .arg(fmu_dir())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        let chunk = vec![b'x'; 1 << 20];
        for _ in 0..1200 {
            if input.write_all(&chunk).is_err() {
                return;
            }
        }
        let _ = input.write_all(b"\n{not json\n");
    });
    let o = child.wait_with_output().unwrap();
    writer.join().unwrap();
    let replies: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(o.status.success(), "{:?} {}", o.status, stderr(&o));
    assert_eq!(replies.len(), 2, "{replies:?}");
    assert!(replies[0]["refused"].as_str().unwrap().contains("a line of 1258291200 bytes, longer than"), "{replies:?}");
    assert!(replies[1]["refused"].as_str().unwrap().starts_with("the case: "), "{replies:?}");
}

/// A run whose worker process ends mid-case (an FMU that segfaults or calls `exit(0)` in
/// fmi2DoStep ends the process it runs in) is an error row that says how the worker ended; a
/// new worker takes the next case and the sweep goes on to write every row. The stand-in for
/// the workers' hev: the first worker started kills itself with SIGSEGV at its first case, the
/// second exits with status 0 at its first; every later one is hev.
#[test]
fn a_run_that_ends_its_worker_is_an_error_row_and_the_sweep_goes_on() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let script = write(
        dir.path(),
        "hev-crashes",
        &format!(
            "#!/bin/sh\n[ \"$2\" = --help ] && exec \"{0}\" \"$@\"\nif mkdir \"{d}/segv\" 2>/dev/null; then read line; kill -SEGV $$; fi\nif mkdir \"{d}/exit\" 2>/dev/null; then read line; exit 0; fi\nexec \"{0}\" \"$@\"\n",
            env!("CARGO_BIN_EXE_hev")
        ),
    );
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\", \"mixed\", \"ecms\"]\n\"controller.v_em_limit\" = [5.0, 10.0]\n");
    let out = dir.path().join("out");
    let o = sweep(&spec, &out, &["--jobs", "2", "--worker-hev", script.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("6 runs (6 run now): 4 ok, 2 failed"), "{}", stdout(&o));
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let (status, error) = (h.iter().position(|c| c == "status").unwrap(), h.iter().position(|c| c == "error").unwrap());
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 6);
    let errors: Vec<&str> = rows.iter().filter(|r| &r[status] == "error").map(|r| &r[error]).collect();
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("the run ended its worker process, which was killed by signal 11 (SIGSEGV)")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("the run ended its worker process, which exited with status 0")), "{errors:?}");
    assert_eq!(rows.iter().filter(|r| &r[status] == "ok").count(), 4);
}

/// A case that takes longer than `--case-timeout` (an FMU that never returns from fmi2DoStep)
/// ends its worker and is an error row that says so; the sweep goes on. The stand-in for the
/// workers' hev: the first worker started hangs at its first case; every later one is hev.
#[test]
fn a_case_past_its_time_limit_is_an_error_row_and_the_sweep_goes_on() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display();
    let script = write(dir.path(), "hev-hangs", &format!("#!/bin/sh\n[ \"$2\" = --help ] && exec \"{0}\" \"$@\"\nif mkdir \"{d}/hung\" 2>/dev/null; then read line; exec sleep 600; fi\nexec \"{0}\" \"$@\"\n", env!("CARGO_BIN_EXE_hev")));
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    let o = sweep(&spec, &out, &["--jobs", "1", "--case-timeout", "15", "--worker-hev", script.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (2 run now): 1 ok, 1 failed"), "{}", stdout(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(text.contains("the run took longer than the limit of 15 s a case (--case-timeout), and its worker was ended"), "{text}");
    assert!(text.contains("was killed by signal 9 (SIGKILL)"), "{text}");
}

/// Without `--case-timeout` a case has its own time limit, from its number of steps: an FMU
/// that never returns from fmi2DoStep (at t = 1 s, a run of 2 s at 1 ms: 2000 steps) ends its
/// worker after 20.5 s and each run is an error row naming that limit; the sweep ends.
#[test]
fn a_case_has_a_default_time_limit_from_its_steps() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) for (;;) sleep(1)");
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--jobs", "2", "--no-plots", "--fmu-dir"]).arg(&fmus).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (2 run now): 0 ok, 2 failed"), "{}", stdout(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let said = "the run took longer than the limit of 20.5 s for its 2000 steps: by default 20 s and 0.25 ms a step; --case-timeout S sets one for every case, and its worker was ended";
    assert_eq!(text.matches(said).count(), 2, "{text}");
    assert_eq!(text.matches("was killed by signal 9 (SIGKILL)").count(), 2, "{text}");
}

/// A cycle file relative to the spec (as the README allows), the spec itself given by a
/// relative path: the runs drive it (the Controller is given its absolute path).
#[test]
fn a_cycle_file_relative_to_a_relative_spec_is_driven() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("cyc")).unwrap();
    write(&dir.path().join("cyc"), "short.csv", "time_s,speed_kmh\n0,0\n5,10\n10,20\n15,0\n20,0\n");
    write(dir.path(), "s.toml", "[base]\ncycle = \"cyc/short.csv\"\n[grid]\nstrategy = [\"excluding\"]\n");
    let o = Command::new(env!("CARGO_BIN_EXE_hev"))
        .current_dir(dir.path())
        .args(["sweep", "s.toml", "--out", "out", "--no-plots", "--fmu-dir"])
        .arg(fmu_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("1 runs (1 run now): 1 ok, 0 failed"), "{}", stdout(&o));
    let text = std::fs::read_to_string(dir.path().join("out/sweep.csv")).unwrap();
    assert!(text.lines().nth(1).unwrap().contains(",cyc/short.csv,"), "the spec's text in sweep.csv: {text}");
}

/// An FMU that prints on stdout corrupts no reply of `hev sweep-case --serve`: what it prints
/// goes to the worker's stderr, and every run of the sweep is a row.
#[test]
fn an_fmu_that_prints_on_stdout_corrupts_no_reply() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), r#"printf("the FMU talks on stdout at t = %g\n", t)"#);
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--no-plots", "--fmu-dir"]).arg(&fmus).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (2 run now): 2 ok, 0 failed"), "{}\n{}", stdout(&o), std::fs::read_to_string(out.join("sweep.csv")).unwrap_or_default());
    // the served replies themselves: each line of stdout one reply, the FMU's lines on stderr
    let plan = planned(&spec, &dir.path().join("o2"), &fmus);
    let input: String = plan["cases"].as_array().unwrap().iter().map(|c| format!("{c}\n")).collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_hev"))
        .args(["sweep-case", "--serve", "--fmu-dir"])
        .arg(&fmus)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), input.as_bytes()).unwrap();
    let o = child.wait_with_output().unwrap();
    let lines: Vec<&str> = std::str::from_utf8(&o.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    for l in lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["cells"]["status"], "ok", "{v}");
    }
    assert!(stderr(&o).contains("the FMU talks on stdout at t = "), "{}", stderr(&o));
}

/// An FMU that segfaults or calls exit(0) in fmi2DoStep (at t = 1 s of every run) ends only the
/// worker process of its run: each run is an error row that says how its worker ended and
/// what the worker said (the component, the call and the time), and the sweep writes every
/// row and ends.
#[test]
fn an_fmu_that_crashes_or_exits_ends_only_its_runs_worker() {
    for (act, how) in [
        ("if (t >= 1.0) *(volatile int *)0 = 0", "was killed by signal 11 (SIGSEGV)"),
        ("if (t >= 1.0) exit(0)", "exited with status 1"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let fmus = hostile_fmus(dir.path(), act);
        let spec = write(dir.path(), "s.toml", SPEC);
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--jobs", "2", "--no-plots", "--fmu-dir"]).arg(&fmus).output().unwrap();
        assert!(o.status.success(), "{act}: {}", stderr(&o));
        assert!(stdout(&o).contains("2 runs (2 run now): 0 ok, 2 failed"), "{act}: {}", stdout(&o));
        let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
        assert_eq!(text.matches(&format!("the run ended its worker process, which {how}")).count(), 2, "{act}: {text}");
        let said = if how.contains("SIGSEGV") { "crashed with SIGSEGV" } else { "called exit()" };
        let said = format!("its last message: hev: error: component 'battery' ({}) {said} in fmi2DoStep at t = 1 s", fmus.join("Battery.fmu").display());
        assert_eq!(text.matches(&said).count(), 2, "{act}: {text}");
    }
}

/// An FMU with an entry of 300 MB (stored, as a zip bomb's would unpack): the plan hashes the
/// archives as they are unpacked, entry by entry within the unpacking's limit (256 MB a file),
/// so it is refused with that limit under a 400 MB memory limit, never read whole to hash it.
#[test]
fn a_huge_entry_in_an_fmu_is_refused_by_the_plan_without_being_read_whole() {
    use std::io::Write as _;
    let dir = tempfile::tempdir().unwrap();
    let fmus = copy_of_the_fmus(dir.path(), "");
    let mut src = zip::ZipArchive::new(std::fs::File::open(fmu_dir().join("Battery.fmu")).unwrap()).unwrap();
    let mut out = zip::ZipWriter::new(std::fs::File::create(fmus.join("Battery.fmu")).unwrap());
    for i in 0..src.len() {
        out.raw_copy_file(src.by_index(i).unwrap()).unwrap();
    }
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored).large_file(true);
    out.start_file("documentation/big.bin", stored).unwrap();
    let chunk = vec![0u8; 1 << 20];
    for _ in 0..300 {
        out.write_all(&chunk).unwrap();
    }
    out.finish().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let cmd = "ulimit -v 400000; exec \"$0\" sweep \"$1\" --out \"$2\" --plan --fmu-dir \"$3\"";
    let o = Command::new("sh").arg("-c").arg(cmd).arg(env!("CARGO_BIN_EXE_hev")).arg(&spec).arg(dir.path().join("out")).arg(&fmus).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("Battery.fmu: 'documentation/big.bin' unpacks to more than the limit of 268435456 bytes per file"), "{e}");
}

/// A FIFO named Battery.fmu in the FMU folder is refused by the plan (not a regular file),
/// not opened and waited on.
#[test]
fn a_fifo_for_an_fmu_is_refused_by_the_plan_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = copy_of_the_fmus(dir.path(), "Battery.fmu");
    assert!(Command::new("mkfifo").arg(fmus.join("Battery.fmu")).status().unwrap().success());
    let spec = write(dir.path(), "s.toml", SPEC);
    let mut child = spawn_plan(&spec, &dir.path().join("out"), &fmus, Stdio::null());
    let started = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() && started.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    if child.try_wait().unwrap().is_none() {
        child.kill().unwrap();
        panic!("hev sweep --plan still waits on the FIFO after 60 s");
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("Battery.fmu: not a regular file (a named pipe)"), "{}", stderr(&o));
}

/// The worked examples of docs/sweeps.md are specs `hev sweep` takes, with the number of runs
/// the page gives them: an edit of hev that breaks a shipped spec, or of a spec that changes
/// its size without the page, fails here (by `--plan`: checked whole, nothing run).
#[test]
fn the_worked_examples_plan_the_runs_the_page_says() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let page = std::fs::read_to_string(root.join("docs/sweeps.md")).unwrap();
    let mut specs: Vec<PathBuf> = std::fs::read_dir(root.join("sweeps")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    specs.sort();
    assert!(specs.len() >= 2, "{specs:?}");
    for spec in specs {
        let name = format!("(`sweeps/{}`, ", spec.file_name().unwrap().to_string_lossy());
        let at = page.find(&name).unwrap_or_else(|| panic!("docs/sweeps.md does not give {name}N runs"));
        let runs: usize = page[at + name.len()..].split(' ').next().unwrap().parse().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let o = sweep(&spec, &dir.path().join("out"), &["--plan"]);
        assert!(o.status.success(), "{}: {}", spec.display(), stderr(&o));
        let plan: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(plan["cases"].as_array().unwrap().len(), runs, "{}: the page says {runs} runs", spec.display());
    }
}

/// `--in-process` has a time limit too: a run past `--case-timeout` (an FMU that sleeps 5 ms in
/// each fmi2DoStep from t = 1 s: 5 s a simulated second) is stopped between two communication
/// steps and is an error row that names the limit, the time the run reached, and that an FMU
/// call that never returns cannot be stopped in-process; the next run is a row too.
#[test]
fn an_in_process_run_past_its_time_limit_is_stopped_and_an_error_row() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) usleep(5000)");
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 20.0\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n");
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_hev"))
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--in-process", "--case-timeout", "3", "--no-plots", "--fmu-dir"])
        .arg(&fmus)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (2 run now): 0 ok, 2 failed"), "{}", stdout(&o));
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    for row in r.records().map(Result::unwrap) {
        let e = &row[col("error")];
        assert_eq!(&row[col("status")], "error", "{e}");
        assert_eq!(&row[col("fuel_l_per_10km")], "", "{e}");
        assert!(e.starts_with("the run took longer than the limit of 3 s a case (--case-timeout) and was stopped at t = "), "{e}");
        assert!(e.ends_with(" s (in process: the limit is checked between communication steps; an FMU call that never returns cannot be stopped there: run without --in-process)"), "{e}");
        // stopped in its slow part, well before its end
        let t: f64 = e.split("stopped at t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert!((1.0..20.0).contains(&t), "{e}");
    }
}

/// The rows of `out`/sweep.csv by column.
fn rows_of(out: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    r.records().map(|row| h.iter().zip(row.unwrap().iter()).map(|(k, v)| (k.to_owned(), v.to_owned())).collect()).collect()
}

/// A replayed split schedule and an OCV table named by a path relative to the spec (given by a
/// relative path itself) are the spec's files, as a cycle file is: the runs are those of the
/// same files by their absolute paths (the same run_id and figures), another run than with the
/// Battery's own table, and sweep.csv keeps the spec's text. A relative path to no file, or to
/// a table the Battery would refuse, is refused by the plan at the spec's line, naming the
/// file by its resolved path.
#[test]
fn relative_schedule_and_ocv_table_paths_are_relative_to_the_spec() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("sub");
    std::fs::create_dir_all(sub.join("tables")).unwrap();
    let schedule = write(&sub.join("tables"), "split.csv", "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n0,6,0,6,0,0.6\n1,12,12,0,0,0.6\n2,9,14,-5,0,0.6\n3,-7,0,-4,-3,0.6\n");
    let ocv = write(&sub.join("tables"), "ocv.csv", "soc,ocv_module_V\n0.0,7.6\n0.5,8.1\n1.0,8.8\n");
    let spec = |schedule: &str, ocv: &str| format!("[base]\nstop = 3.0\nstrategy = \"replay\"\nset = {{ \"controller.split_schedule\" = \"{schedule}\" }}\n[grid]\n\"battery.ocv_table\" = [\"{ocv}\"]\n");
    write(&sub, "rel.toml", &spec("tables/split.csv", "tables/ocv.csv"));
    write(&sub, "abs.toml", &spec(&schedule.display().to_string(), &ocv.display().to_string()));
    write(&sub, "own.toml", "[base]\nstop = 3.0\nstrategy = \"replay\"\nset = { \"controller.split_schedule\" = \"tables/split.csv\" }\n");
    write(&sub, "missing.toml", &spec("tables/split.csv", "tables/none.csv"));
    let run = |name: &str| Command::new(env!("CARGO_BIN_EXE_hev")).current_dir(dir.path()).args(["sweep", &format!("sub/{name}.toml"), "--out", name, "--no-plots", "--fmu-dir"]).arg(fmu_dir()).output().unwrap();
    for name in ["rel", "abs", "own"] {
        let o = run(name);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(stdout(&o).contains("1 runs (1 run now): 1 ok, 0 failed"), "{name}: {}", stdout(&o));
    }
    let ([rel], [abs], [own]) = (&rows_of(&dir.path().join("rel"))[..], &rows_of(&dir.path().join("abs"))[..], &rows_of(&dir.path().join("own"))[..]) else { panic!("one row each") };
    assert_eq!(rel["battery.ocv_table"], "tables/ocv.csv");
    let figures = |r: &std::collections::HashMap<String, String>| ["run_id", "soc_end", "fuel_l_per_10km"].map(|k| r[k].clone());
    assert_eq!(figures(rel), figures(abs));
    assert_ne!(rel["run_id"], own["run_id"], "the spec's OCV table is not the Battery's own");
    // a relative table the plan cannot read, or would refuse, is named by its resolved path
    let o = run("missing");
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let e = stderr(&o);
    assert!(e.contains("sub/missing.toml:6: ") && e.contains(&sub.join("tables/none.csv").display().to_string()), "{e}");
    write(&sub.join("tables"), "bad.csv", "soc;ocv
0;7
");
    write(&sub, "bad.toml", &spec("tables/split.csv", "tables/bad.csv"));
    let o = run("bad");
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("sub/bad.toml:6: {}, line 1", sub.join("tables/bad.csv").display())), "{e}");
}

/// A folder named Battery.fmu in the FMU folder is refused by the sweep before any run, saying
/// what it is (as `hev simulate` says it), and nothing is written into --out.
#[test]
fn a_folder_named_as_an_fmu_is_refused_by_the_sweep_saying_so() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = copy_of_the_fmus(dir.path(), "Battery.fmu");
    std::fs::create_dir(fmus.join("Battery.fmu")).unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    for extra in [&[][..], &["--plan"][..]] {
        let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--no-plots", "--fmu-dir"]).arg(&fmus).args(extra).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", stdout(&o));
        let e = stderr(&o);
        assert!(e.contains(&format!("s.toml:1: {}: not a regular file (a folder)", fmus.join("Battery.fmu").display())), "{extra:?}: {e}");
        assert!(!out.exists(), "{extra:?}: --out written");
    }
}

/// `--jobs 0` (it ran as 1 without a word) and a `--case-timeout` beyond what a duration holds
/// are refused before any run, nothing written.
#[test]
fn no_jobs_and_an_endless_case_timeout_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    let o = sweep(&spec, &out, &["--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stderr(&o).contains("invalid value '0' for '--jobs <JOBS>': 0 is not in 1.."), "{}", stderr(&o));
    let o = sweep(&spec, &out, &["--case-timeout", "1e300"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stderr(&o).contains("--case-timeout 1e300: cannot convert float seconds to Duration"), "{}", stderr(&o));
    assert!(!out.join("sweep.csv").exists());
}

/// A `--worker-hev` that is not there, or is no hev that serves cases (it made every case an
/// error row, exit status 0, that a resume with the right binary did not run again), is
/// refused before any run, nothing written; the right one then runs every case.
#[test]
fn a_worker_hev_that_cannot_serve_is_refused_before_any_run() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("out");
    let other = write(dir.path(), "not-hev", "#!/bin/sh\necho 'error: unexpected argument' >&2\nexit 2\n");
    std::fs::set_permissions(&other, std::fs::Permissions::from_mode(0o755)).unwrap();
    let missing = dir.path().join("no-such-hev");
    for (exe, said) in [(&missing, "cannot be run: No such file or directory"), (&other, "`sweep-case --help` exited with status 2: not a hev whose workers serve this sweep")] {
        let o = sweep(&spec, &out, &["--worker-hev", exe.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
        assert!(stderr(&o).contains(&format!("--worker-hev {}: {said}", exe.display())), "{}", stderr(&o));
        assert!(!out.join("sweep.csv").exists());
    }
    // with --in-process there are no workers: a --worker-hev is refused, not ignored
    let o = sweep(&spec, &out, &["--in-process", "--worker-hev", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stderr(&o).contains("the argument '--in-process' cannot be used with '--worker-hev <WORKER_HEV>'"), "{}", stderr(&o));
    let o = sweep(&spec, &out, &[]);
    assert!(stdout(&o).contains("2 runs (2 run now): 2 ok"), "{}", stdout(&o));
}

/// The pids of the processes whose command line has `needle` (as one argument).
fn pids_with(needle: &str) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| c.split(|b| *b == 0).any(|a| a == needle.as_bytes())))
        .collect()
}

/// A sweep killed (SIGKILL, nothing can end its workers then) while a worker runs a case whose
/// FMU hangs in fmi2DoStep: the worker is killed with it, not left hanging for ever.
#[test]
fn a_killed_sweeps_worker_does_not_outlive_it() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) for (;;) sleep(1)");
    let spec = write(dir.path(), "s.toml", SPEC);
    let mut sweep = Command::new(env!("CARGO_BIN_EXE_hev"))
        .arg("sweep")
        .arg(&spec)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--no-plots", "--fmu-dir"])
        .arg(&fmus)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let needle = fmus.to_str().unwrap();
    let started = std::time::Instant::now();
    let worker = loop {
        if let Some(&pid) = pids_with(needle).iter().find(|&&p| p != sweep.id()) {
            break pid;
        }
        assert!(started.elapsed() < std::time::Duration::from_secs(60), "no worker started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    // (in its hung call by then)
    std::thread::sleep(std::time::Duration::from_secs(2));
    sweep.kill().unwrap();
    sweep.wait().unwrap();
    let ended = std::time::Instant::now();
    while pids_with(needle).contains(&worker) && ended.elapsed() < std::time::Duration::from_secs(10) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let left = pids_with(needle).contains(&worker);
    if left {
        // SAFETY: kill(2) of the worker this test found, so that it does not hang on
        unsafe { libc::kill(i32::try_from(worker).unwrap(), libc::SIGKILL) };
    }
    assert!(!left, "the worker {worker} outlived its sweep");
}

/// The peak resident memory \[kB\] of `hev sweep SPEC --plan`, its JSON sent nowhere.
#[allow(clippy::zombie_processes)] // (reaped by wait4, which gives its rusage)
fn plan_peak_rss_kb(spec: &Path, out: &Path) -> i64 {
    let child = spawn_plan(spec, out, &fmu_dir(), Stdio::null());
    let pid = i32::try_from(child.id()).unwrap();
    let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
    // (stderr is a pipe: a plan that warned much could fill it; this one warns of nothing)
    assert_eq!(unsafe { libc::wait4(pid, &mut status, 0, &mut usage) }, pid);
    assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "status {status}");
    usage.ru_maxrss
}

/// (2.7 kB a case: the default limit of 1e6 cases took 2.7 GB to plan, 100 000 cases 279 MB)
/// The plan makes each case from the spec's grid when it needs it and keeps of each only its
/// key, steps and cells: the memory of a plan of 20 000 cases, above that of one of 10, is
/// under 400 bytes a case (1e6 cases planned in 136 MB).
#[test]
fn the_plan_of_a_grid_holds_a_few_hundred_bytes_a_case() {
    let dir = tempfile::tempdir().unwrap();
    let grid = |n: usize| {
        let v: Vec<String> = (0..n / 10).map(|i| format!("{:?}", 3.0 + 16.0 * i as f64 / n as f64)).collect();
        let soc: Vec<String> = (0..10).map(|i| format!("{:?}", 0.5 + 0.02 * f64::from(i))).collect();
        write(dir.path(), &format!("g{n}.toml"), &format!("[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [{}]\n\"battery.SOC_init\" = [{}]\n", v.join(", "), soc.join(", ")))
    };
    let small = plan_peak_rss_kb(&grid(10), &dir.path().join("o1"));
    let big = plan_peak_rss_kb(&grid(20_000), &dir.path().join("o2"));
    let per_case = (big - small) as f64 * 1024.0 / (20_000.0 - 10.0);
    assert!(per_case < 400.0, "{per_case:.0} bytes a case ({small} kB for 10 cases, {big} kB for 20 000)");
}

/// The peak resident memory \[kB\] of `hev sweep SPEC --out OUT --no-run --no-plots` (a
/// resume that only rewrites sweep.csv): its VmHWM, read every millisecond until it ends (wait4's
/// maxrss would be this test process's own, which a child inherits at fork and exec, and this
/// test holds its plan's JSON). The rows are held from the read to the end of the rewrite, so
/// the peak is reached well before the last reading.
fn resume_peak_rss_kb(spec: &Path, out: &Path) -> i64 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(spec).arg("--out").arg(out).args(["--no-run", "--no-plots", "--fmu-dir"]).arg(fmu_dir()).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let (status, exe) = (format!("/proc/{}/status", child.id()), format!("/proc/{}/exe", child.id()));
    let hev = std::fs::canonicalize(env!("CARGO_BIN_EXE_hev")).unwrap();
    let mut peak = 0;
    while child.try_wait().unwrap().is_none() {
        // (before its exec the child's memory is this process's: read only once it is hev)
        let is_hev = std::fs::read_link(&exe).ok().as_ref() == Some(&hev);
        let hwm = std::fs::read_to_string(&status).ok().filter(|_| is_hev).and_then(|s| s.lines().find_map(|l| l.strip_prefix("VmHWM:").and_then(|v| v.trim().trim_end_matches(" kB").trim().parse::<i64>().ok())));
        peak = peak.max(hwm.unwrap_or(0));
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    assert!(child.wait().unwrap().success() && peak > 0, "peak {peak} kB");
    peak
}

/// Writes `out/sweep.csv` with a finished row (ok, every figure a number of 16 significant
/// digits, as hev writes them) for every case of the plan of `spec`; gives its size \[bytes\].
fn finished_sweep_csv(spec: &Path, out: &Path) -> usize {
    let plan = spawn_plan(spec, out, &fmu_dir(), Stdio::piped()).wait_with_output().unwrap();
    assert!(plan.status.success(), "{}", String::from_utf8_lossy(&plan.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    let columns: Vec<&str> = plan["columns"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    let mut text = columns.join(",") + "\n";
    for c in plan["cases"].as_array().unwrap() {
        let cells: std::collections::HashMap<&str, &str> = c["case"]["cells"].as_array().unwrap().iter().map(|kv| (kv[0].as_str().unwrap(), kv[1].as_str().unwrap())).collect();
        let row: Vec<&str> = columns
            .iter()
            .map(|&k| match k {
                "run_id" => c["run_id"].as_str().unwrap(),
                "followed_trace" => "true",
                "soc_balanced_extrapolated" => "false",
                "trace_miss" | "error" => "",
                "status" => "ok",
                _ => cells.get(k).copied().unwrap_or("0.1234567890123456"),
            })
            .collect();
        text += &(row.join(",") + "\n");
    }
    std::fs::create_dir_all(out).unwrap();
    std::fs::write(out.join("sweep.csv"), &text).unwrap();
    text.len()
}

/// (a resume kept each row as a map of column names to cells and the file's bytes whole: 6.1
/// kB a row of 444 bytes here, 592 MB to resume 100 000 rows) A resume of a finished sweep
/// keeps each row compactly and reads and writes sweep.csv as a stream: its memory for 20 000
/// rows above that for 2 000 is under 4 times the rows' bytes in the file (1.4 kB a row
/// measured here; 0.75 kB a row for 100 000 rows, 94 MB).
#[test]
fn a_resume_holds_less_than_four_times_a_rows_bytes_a_row() {
    let dir = tempfile::tempdir().unwrap();
    let grid = |n: usize| {
        let v: Vec<String> = (0..n / 10).map(|i| format!("{:?}", 3.0 + 16.0 * i as f64 / n as f64)).collect();
        let soc: Vec<String> = (0..10).map(|i| format!("{:?}", 0.5 + 0.02 * f64::from(i))).collect();
        write(dir.path(), &format!("g{n}.toml"), &format!("[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [{}]\n\"battery.SOC_init\" = [{}]\n", v.join(", "), soc.join(", ")))
    };
    let (small_spec, big_spec) = (grid(2_000), grid(20_000));
    let (o1, o2) = (dir.path().join("o1"), dir.path().join("o2"));
    finished_sweep_csv(&small_spec, &o1);
    let bytes = finished_sweep_csv(&big_spec, &o2);
    let small = resume_peak_rss_kb(&small_spec, &o1);
    let big = resume_peak_rss_kb(&big_spec, &o2);
    let (per_row, row_bytes) = ((big - small) as f64 * 1024.0 / 18_000.0, bytes as f64 / 20_000.0);
    assert!(per_row < 4.0 * row_bytes, "{per_row:.0} bytes a row of {row_bytes:.0} bytes ({small} kB for 2 000 rows, {big} kB for 20 000)");
    // every row kept: the file rewritten whole, in the plan's order
    let text = std::fs::read_to_string(o2.join("sweep.csv")).unwrap();
    assert_eq!(text.lines().count(), 20_001);
}

/// `hev sweep SPEC --out OUT --no-plots` with at most 1 GB of address space (a spec read
/// without bound takes the machine's memory), ended after 20 s (one that blocks for ever):
/// its output, or None if it had to be ended.
fn bounded_sweep(spec: &Path, out: &Path) -> Option<Output> {
    use std::os::unix::process::CommandExt as _;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hev"));
    cmd.arg("sweep").arg(spec).arg("--out").arg(out).args(["--no-plots", "--fmu-dir"]).arg(fmu_dir()).stdout(Stdio::piped()).stderr(Stdio::piped());
    // SAFETY: setrlimit between fork and exec, async-signal-safe.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit { rlim_cur: 1 << 30, rlim_max: 1 << 30 };
            libc::setrlimit(libc::RLIMIT_AS, &lim);
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    let started = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > std::time::Duration::from_secs(20) {
            child.kill().unwrap();
            child.wait().unwrap();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    Some(child.wait_with_output().unwrap())
}

/// (a FIFO blocked the sweep for ever in open(), a link to /dev/zero read it until memory ran
/// out) A sweep.csv in --out that is a named pipe, or a link to a device, is refused before it
/// is opened, saying what it is; so is a spec that is a device (a pipe, `<(make-spec)`, is
/// read).
#[test]
fn a_sweep_csv_or_spec_that_is_a_pipe_or_a_device_is_refused_before_it_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n");
    for (name, make) in [("fifo", "mkfifo"), ("zero", "ln")] {
        let out = dir.path().join(name);
        std::fs::create_dir(&out).unwrap();
        let csv = out.join("sweep.csv");
        let made = if make == "ln" { Command::new("ln").arg("-s").arg("/dev/zero").arg(&csv).status() } else { Command::new("mkfifo").arg(&csv).status() };
        assert!(made.unwrap().success());
        let o = bounded_sweep(&spec, &out).unwrap_or_else(|| panic!("{name}: the sweep did not end"));
        let kind = if name == "fifo" { "a named pipe" } else { "a character device" };
        assert!(!o.status.success() && stderr(&o).contains(&format!("{}: not a regular file ({kind})", csv.display())), "{name}: {}", stderr(&o));
    }
    let o = bounded_sweep(Path::new("/dev/zero"), &dir.path().join("z")).expect("the sweep did not end");
    assert!(!o.status.success() && stderr(&o).contains("/dev/zero: not a sweep spec: a character device"), "{}", stderr(&o));
    let piped = Command::new("bash").arg("-c").arg(format!("'{}' sweep <(cat '{}') --out '{}' --plan --fmu-dir '{}'", env!("CARGO_BIN_EXE_hev"), spec.display(), dir.path().join("p").display(), fmu_dir().display())).output().unwrap();
    assert!(piped.status.success(), "{}", stderr(&piped));
}

/// (a table's key given twice took the last value: `strategy,strategy` with `excluding,mixed`
/// ran mixed alone; `pareto` naming no column drew no Pareto front, without a word) A table
/// whose header names a key twice, and a `pareto` that is not a column of numbers, are
/// refused with their line before any run.
#[test]
fn a_tables_key_given_twice_and_a_pareto_of_no_numbers_are_refused_at_their_line() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "dup.csv", "strategy,controller.v_em_limit,strategy\nexcluding,5,mixed\n");
    let spec = write(dir.path(), "dup.toml", "[base]\nstop = 2.0\n[table]\nfile = \"dup.csv\"\n");
    let o = sweep(&spec, &dir.path().join("a"), &[]);
    assert!(!o.status.success() && stderr(&o).contains(&format!("{}:1: column 3 of the header, strategy, is column 1 again", dir.path().join("dup.csv").display())), "{}", stderr(&o));
    assert!(!dir.path().join("a").join("sweep.csv").exists());
    for (pareto, ok) in [("no_such_column", false), ("trace_miss", false), ("status", false), ("fuel_l", true), ("controller.v_em_limit", true), ("battery.n_modules", false)] {
        let spec = write(dir.path(), "p.toml", &format!("[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [5.0]\n[plots]\npareto = \"{pareto}\"\n"));
        let o = sweep(&spec, &dir.path().join(format!("p-{pareto}")), &["--plan"]);
        assert_eq!(o.status.success(), ok, "{pareto}: {}", stderr(&o));
        if !ok {
            assert!(stderr(&o).contains(&format!("p.toml:6: pareto = \"{pareto}\" is not a column of sweep.csv that holds numbers")), "{pareto}: {}", stderr(&o));
        }
    }
}

/// (the worker blocked for ever in open(), hashing the file for the run's key) A case sent to
/// `hev sweep-case --serve` whose cycle names a FIFO is refused, saying what the file is, and
/// the worker goes on to the next case.
#[test]
fn a_served_case_whose_cycle_is_a_fifo_is_refused_not_waited_on() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n");
    let plan = planned(&spec, &dir.path().join("o"), &fmu_dir());
    let good = plan["cases"][0].clone();
    let fifo = dir.path().join("cycle.csv");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let mut bad = good.clone();
    bad["case"]["cycle"] = serde_json::Value::String(fifo.display().to_string());
    let mut child = Command::new(env!("CARGO_BIN_EXE_hev")).args(["sweep-case", "--serve", "--fmu-dir"]).arg(fmu_dir()).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
    {
        use std::io::Write as _;
        let mut stdin = child.stdin.take().unwrap();
        writeln!(stdin, "{bad}\n{good}").unwrap();
    }
    let started = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() && started.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let hung = child.try_wait().unwrap().is_none();
    if hung {
        child.kill().unwrap();
    }
    let out = child.wait_with_output().unwrap();
    assert!(!hung, "the worker did not end");
    let replies: Vec<serde_json::Value> = String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(replies.len(), 2);
    // refused for what the file is (its key cannot be computed without its bytes), naming it
    let refused = replies[0]["refused"].as_str().unwrap_or_default();
    assert!(refused.contains(&format!("{}: not a regular file (a named pipe)", fifo.display())), "{}", replies[0]);
    assert_eq!(replies[1]["cells"]["status"], "ok", "{}", replies[1]);
}

/// (`hev sweep-case /dev/zero` read it until memory ran out; a 20 MB file was read whole) A
/// case file is read as stdin is: a device or a folder is refused before it is opened, a file
/// longer than any case is refused, with its name.
#[test]
fn a_case_file_that_is_a_device_or_too_long_is_refused() {
    use std::os::unix::process::CommandExt as _;
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.json");
    std::fs::write(&big, vec![b' '; 20 << 20]).unwrap();
    for (file, want) in [(PathBuf::from("/dev/zero"), "/dev/zero: not a case: a character device".to_owned()), (big.clone(), format!("the case on {} is longer than 16777216 bytes", big.display()))] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_hev"));
        cmd.arg("sweep-case").arg(&file).args(["--fmu-dir"]).arg(fmu_dir());
        // SAFETY: setrlimit between fork and exec, async-signal-safe (a read without bound
        // stops at 1 GB instead of taking the machine's memory).
        unsafe {
            cmd.pre_exec(|| {
                let lim = libc::rlimit { rlim_cur: 1 << 30, rlim_max: 1 << 30 };
                libc::setrlimit(libc::RLIMIT_AS, &lim);
                Ok(())
            });
        }
        let o = cmd.output().unwrap();
        assert!(!o.status.success() && stderr(&o).contains(&want), "{}: {}", file.display(), stderr(&o));
    }
}

/// A sweep that keeps each run's files makes `runs/` and `runs/<run_id>/` itself. (Every run
/// was an error row naming a link planted as runs/, kept for good: exit 0, and a resume after
/// the link was removed ran none of them.) With `results = true`, a symbolic link planted as
/// --out's runs/, or a file as a run's folder, refuses the sweep before any run: sweep.csv is
/// not written, nothing is written through the link; once it is moved away, every run runs.
#[test]
fn a_link_planted_as_runs_refuses_a_sweep_with_results_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\nresults = true\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n");
    let (out, victim) = (dir.path().join("out"), dir.path().join("victim"));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::create_dir(&victim).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("runs")).unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(!o.status.success() && stderr(&o).contains(&format!("the sweep's runs folder {} is a symbolic link: refused", out.join("runs").display())), "{}", stderr(&o));
    assert!(!out.join("sweep.csv").exists());
    assert_eq!(std::fs::read_dir(&victim).unwrap().count(), 0);
    // a run's folder that is a file (its run was an error row, not run again once it was moved)
    std::fs::remove_file(out.join("runs")).unwrap();
    std::fs::create_dir(out.join("runs")).unwrap();
    let plan: serde_json::Value = serde_json::from_slice(&sweep(&spec, &out, &["--plan"]).stdout).unwrap();
    let id = plan["cases"][1]["run_id"].as_str().unwrap().to_owned();
    std::fs::write(out.join("runs").join(&id), "").unwrap();
    let o = sweep(&spec, &out, &[]);
    assert!(!o.status.success() && stderr(&o).contains(&format!("the run's folder {} is not a folder (a regular file): move it away", out.join("runs").join(&id).display())), "{}", stderr(&o));
    assert!(!out.join("sweep.csv").exists());
    std::fs::remove_file(out.join("runs").join(&id)).unwrap();
    assert!(sweep(&spec, &out, &[]).status.success());
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap().matches(",ok,").count(), 2);
}

/// The rewrites of `out`/sweep.csv while `child` runs, as (start, end): a rewrite starts when
/// sweep.partial appears and ends when sweep.csv is another file (another inode: the partial
/// renamed over it). Polled every 2 ms.
fn rewrites(child: &mut std::process::Child, out: &Path) -> Vec<(std::time::Instant, std::time::Instant)> {
    use std::os::unix::fs::MetadataExt as _;
    let (csv, partial) = (out.join("sweep.csv"), out.join("sweep.partial"));
    let mut ino = std::fs::metadata(&csv).unwrap().ino();
    let (mut seen, mut started) = (Vec::new(), None);
    while child.try_wait().unwrap().is_none() {
        let now = std::time::Instant::now();
        if started.is_none() && partial.exists() {
            started = Some(now);
        }
        if let Ok(m) = std::fs::metadata(&csv)
            && m.ino() != ino
        {
            ino = m.ino();
            seen.push((started.take().unwrap_or(now), now));
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    seen
}

/// (an older hev rewrote sweep.csv every second whatever its size: 2 s of every 3 spent on a
/// large file) A running sweep rewrites sweep.csv at most every max(1 s, 20 × the last
/// rewrite's duration): over a resume of 31 runs of 150 s of NEDC into a sweep.csv of 40 MB
/// (one row kept with a cell of 40 MB, as hev keeps a cell; a rewrite took 0.3 to 0.4 s),
/// each rewrite but the last (the one at the end, whenever the runs end) is followed by at
/// least 10 times its observed duration before the next begins (half the 20: the polling's
/// 2 ms and the machine's load; the old rule left 1 s and the wait for the next row).
#[test]
fn a_running_sweep_rewrites_a_large_sweep_csv_at_most_every_20_times_its_duration() {
    let dir = tempfile::tempdir().unwrap();
    // (runs of 150 s: 31 of 60 s ended 2.6-2.8 s after the first rewrite on a quick machine,
    // too soon for the window below)
    let grid = "[base]\nvehicle = \"parallel\"\nstop = 150.0\n[grid]\n\"controller.v_em_limit\" = [5.0, 10.0]\n\"battery.n_modules\" = [30, 38]\nstrategy = [\"excluding\", \"mixed\"]\n\"battery.SOC_init\" = [0.5, 0.55, 0.6, 0.65]\n";
    // one of its cases first (the same columns, the same run key), then its row made large
    let one = write(dir.path(), "one.toml", &grid.replace("[5.0, 10.0]", "[5.0]").replace("[30, 38]", "[30]").replace("[\"excluding\", \"mixed\"]", "[\"excluding\"]").replace("[0.5, 0.55, 0.6, 0.65]", "[0.5]"));
    let out = dir.path().join("out");
    let o = sweep(&one, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let error = lines[0].split(',').position(|h| h == "error").unwrap();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_owned).collect();
    assert_eq!(cells[error], "", "{}", lines[1]);
    cells[error] = "x".repeat(40 << 20);
    std::fs::write(out.join("sweep.csv"), format!("{}\n{}\n", lines[0], cells.join(","))).unwrap();
    let spec = write(dir.path(), "s.toml", grid);
    let mut child = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--no-plots", "--jobs", "1", "--fmu-dir"]).arg(fmu_dir()).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let seen = rewrites(&mut child, &out);
    assert!(child.wait().unwrap().success());
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap().lines().count(), 33, "the 32 rows");
    let shown: Vec<String> = seen.windows(2).map(|p| format!("{:?} then {:?}", p[0].1 - p[0].0, p[1].0.saturating_duration_since(p[0].1))).collect();
    eprintln!("rewrites (took, then the gap to the next): {}", shown.join("; "));
    // (the runs must outlast the first rewrite by a few seconds: a rule of a rewrite a second
    // would then have rewritten the file again, at least twice, before the last one)
    assert!(seen.len() >= 2, "{} rewrites: the runs were too short to test anything", seen.len());
    let window = seen[seen.len() - 1].0.saturating_duration_since(seen[0].1);
    assert!(window >= std::time::Duration::from_secs(3), "the runs ended {window:?} after the first rewrite: too soon to tell the rules apart");
    for (i, pair) in seen[..seen.len() - 1].windows(2).enumerate() {
        let ((start, end), (next, _)) = (pair[0], pair[1]);
        let (took, gap) = (end - start, next.saturating_duration_since(end));
        assert!(gap >= took * 10, "rewrite {} took {took:?}, and the next began {gap:?} after it ({} rewrites in all)", i + 1, seen.len());
    }
}

/// `--plan-lines` (what the Dask client reads as it comes): a first line with the columns and
/// the counts, then the entry of each run missing from sweep.csv, once, in the plan's order,
/// the same entries as `--plan`'s; a run already in sweep.csv is not listed.
#[test]
fn the_plan_lines_list_each_missing_run_once_as_the_plan_does() {
    let dir = tempfile::tempdir().unwrap();
    // two cases, two runs
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [10.0, 5.0]\nstrategy = [\"excluding\"]\n");
    let out = dir.path().join("out");
    let lines = |out: &Path| -> Vec<serde_json::Value> {
        let o = sweep(&spec, out, &["--plan-lines"]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
    };
    let plan: serde_json::Value = serde_json::from_slice(&sweep(&spec, &out, &["--plan"]).stdout).unwrap();
    let got = lines(&out);
    assert_eq!(got[0]["columns"], plan["columns"]);
    assert_eq!((got[0]["cases"].as_u64(), got[0]["pending"].as_u64()), (Some(plan["cases"].as_array().unwrap().len() as u64), Some(plan["pending"].as_array().unwrap().len() as u64)));
    let ids: Vec<&str> = got[1..].iter().map(|e| e["run_id"].as_str().unwrap()).collect();
    let pending: Vec<&str> = plan["pending"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(ids, pending);
    for e in &got[1..] {
        assert!(plan["cases"].as_array().unwrap().contains(e), "{e}");
    }
    // one run swept: only the other is listed
    let first = write(dir.path(), "one.toml", "[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [10.0]\nstrategy = [\"excluding\"]\n");
    assert!(sweep(&first, &out, &[]).status.success());
    let got = lines(&out);
    assert_eq!(got[0]["pending"].as_u64(), Some(pending.len() as u64 - 1));
    assert_eq!(got[1..].iter().map(|e| e["run_id"].as_str().unwrap()).collect::<Vec<_>>(), pending[1..]);
}

/// `hev sweep SPEC --out out --no-plots --fmu-dir FMUS` run in `dir` (its `--out` relative).
fn sweep_in(dir: &Path, spec: &Path, fmus: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hev")).current_dir(dir).arg("sweep").arg(spec).args(["--out", "out", "--no-plots", "--fmu-dir"]).arg(fmus).output().unwrap()
}

/// An FMU that forks inside fmi2DoStep, both processes coming back from the call into the
/// worker: the copy ends there, and every row of the sweep has its own case's figures, those
/// of the real FMUs. Before, the copy went on as a second worker and replied too: the sweep
/// took its reply for the next case's (the 46-module row had the 30-module run's SOC), exit 0.
#[test]
fn an_fmu_that_forks_in_a_worker_gives_no_row_another_cases_figures() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "static int forked; if (t >= 1.0 && !forked) { forked = 1; fork(); }");
    let spec = write(dir.path(), "s.toml", "[base]\nvehicle = \"parallel\"\nstop = 20.0\nstep = 0.1\n[grid]\n\"battery.n_modules\" = [30, 38, 46, 50]\n");
    let soc = |o: &Output, out: &Path| {
        assert!(o.status.success(), "{}", stderr(o));
        rows_of(out).iter().map(|r| (r["battery.n_modules"].clone(), r["status"].clone(), r["soc_end"].clone())).collect::<Vec<_>>()
    };
    let o = sweep(&spec, &dir.path().join("real"), &[]);
    let real = soc(&o, &dir.path().join("real"));
    let o = sweep_in(dir.path(), &spec, &fmus);
    let hostile = soc(&o, &dir.path().join("out"));
    assert_eq!(hostile, real);
}

/// An FMU that changes the working folder inside a call (`chdir`, to its resources, say), in a
/// sweep given a relative `--out` with `results = true`: every run's results.csv is in
/// `out/runs/<run_id>/` and nothing is written in the folder the FMU went to. Before, the
/// runs' files followed the FMU there (ok rows, their files outside `--out`), and the runs
/// on the way were error rows ("out/runs/…/results.csv: No such file or directory").
#[test]
fn an_fmu_that_changes_the_working_folder_moves_no_file_of_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(elsewhere.join("out/runs")).unwrap();
    let fmus = hostile_fmus(dir.path(), &format!("if (t >= 1.0) chdir(\"{}\")", elsewhere.display()));
    let spec = write(dir.path(), "s.toml", "[base]\nvehicle = \"parallel\"\nstop = 5.0\nstep = 0.1\nresults = true\n[grid]\n\"battery.n_modules\" = [30, 38, 46]\n");
    let o = sweep_in(dir.path(), &spec, &fmus);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = rows_of(&dir.path().join("out"));
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_eq!((r["status"].as_str(), r["error"].as_str()), ("ok", ""), "{r:?}");
        assert!(dir.path().join("out/runs").join(&r["run_id"]).join("results.csv").is_file(), "{r:?}");
    }
    assert_eq!(std::fs::read_dir(elsewhere.join("out/runs")).unwrap().count(), 0, "files written where the FMU went");
}

/// An FMU that closes standard output inside a call of a sweep run in process: hev puts it
/// back for its last line and says so (before: the line went nowhere, exit 0, not a word).
#[test]
fn an_fmu_that_closes_stdout_in_process_loses_no_line_of_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let fmus = hostile_fmus(dir.path(), "if (t >= 1.0) close(1)");
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n");
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--in-process", "--no-plots", "--fmu-dir"]).arg(&fmus).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("2 runs (2 run now): 2 ok, 0 failed"), "stdout: {}", stdout(&o));
    assert!(stderr(&o).contains("hev: warning: code hev loaded (an FMU) closed or replaced standard output during the run"), "{}", stderr(&o));
}

/// (a case's cells were put into its row unchecked: a case sent with battery.SOC_init = 0.9 in
/// its cells ran 0.5 and its row said 0.9; a cell named `status` overwrote the run's own) A
/// served case whose cells are not its settings' and parameters' values is refused, and the
/// worker goes on; the plan's own case runs and its row carries its cells.
#[test]
fn a_served_case_whose_cells_are_not_its_own_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", "[base]\nstop = 2.0\nstep = 0.01\n[grid]\n\"battery.SOC_init\" = [0.5, 0.6]\ncycle = [\"NEDC\"]\n");
    let plan = planned(&spec, &dir.path().join("o"), &fmu_dir());
    let good = plan["cases"][0].clone();
    let with_cells = |cells: serde_json::Value| {
        let mut c = good.clone();
        c["case"]["cells"] = cells;
        c
    };
    let relabelled = with_cells(serde_json::json!([["cycle", "NEDC"], ["battery.SOC_init", "0.9"], ["strategy", "excluding"]]));
    let over_status = with_cells(serde_json::json!([["battery.SOC_init", "0.5"], ["status", "ok"]]));
    let other_cycle = with_cells(serde_json::json!([["cycle", "WLTC3b"], ["battery.SOC_init", "0.5"]]));
    let unlabelled = with_cells(serde_json::json!([]));
    let input = format!("{relabelled}\n{over_status}\n{other_cycle}\n{unlabelled}\n{good}\n");
    let out = Command::new(env!("CARGO_BIN_EXE_hev"))
        .args(["sweep-case", "--serve", "--fmu-dir"])
        .arg(fmu_dir())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .and_then(|mut child| {
            use std::io::Write as _;
            child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
            child.wait_with_output()
        })
        .unwrap();
    let replies: Vec<serde_json::Value> = String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(replies.len(), 5);
    for (r, cell) in replies[..3].iter().zip(["battery.SOC_init = \"0.9\"", "status = \"ok\"", "cycle = \"WLTC3b\""]) {
        assert!(r["refused"].as_str().is_some_and(|m| m.contains(&format!("the case's cell {cell} is not one of its settings"))), "{r}");
    }
    // (a case with no cells gave a row with its labels blank)
    assert!(replies[3]["refused"].as_str().is_some_and(|m| m.contains("the case has no cell strategy, which the plan gives every case")), "{}", replies[3]);
    assert_eq!(replies[4]["cells"]["status"], "ok", "{}", replies[4]);
    assert_eq!(replies[4]["cells"]["battery.SOC_init"], "0.5", "{}", replies[4]);
}

/// (a run whose Battery ended the simulation at 1 s of 2, fmi2Discard with fmi2Terminated,
/// was an "ok" row with figures over that part; `hev simulate` refuses it) The run is an
/// error row that says the FMU ended it before the end of the cycle, with workers and in
/// process.
#[test]
fn a_run_an_fmu_ends_early_is_an_error_row_as_simulate_has_it() {
    let dir = tempfile::tempdir().unwrap();
    let terminated = "int fmi2GetBooleanStatus(void *c, int s, int *v) { (void)c; (void)s; *v = 1; return 0; }";
    let fmus = hostile_fmus_defining(dir.path(), terminated, "", "if (t >= 1.0) return 2", "");
    let spec = write(dir.path(), "s.toml", SPEC);
    for (k, extra) in [&[][..], &["--in-process"][..]].iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let o = Command::new(env!("CARGO_BIN_EXE_hev")).arg("sweep").arg(&spec).arg("--out").arg(&out).args(["--no-plots", "--fmu-dir"]).arg(&fmus).args(*extra).output().unwrap();
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        assert!(stdout(&o).contains("2 runs (2 run now): 0 ok, 2 failed"), "{extra:?}: {}", stdout(&o));
        let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
        let said = format!("battery ({}) ended the simulation at t = 1 s (fmi2Discard), before the end of the cycle", fmus.join("Battery.fmu").display());
        assert_eq!(text.matches(&said).count(), 2, "{extra:?}: {text}");
    }
}
