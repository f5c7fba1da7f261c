//! `hev sweep` on small sweeps (20 s of NEDC, a handful of runs): the grid's, table's and
//! sample's cases, the spec checked whole with its lines, resuming, a failing case as an
//! error row, and the same sweep.csv with 1 and 2 threads. Needs the FMUs built
//! (`cargo run --release -p build-fmu`, as tests/run.sh does first).

#![allow(clippy::unwrap_used)] // tests may unwrap (the helpers too)

use hev_master::sweep::run::{self, ExecOptions};
use hev_master::sweep::{Descriptions, Planned, Resolver, plan, resume, spec};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn fmu_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The spec and each of its cases resolved.
fn planned(path: &Path) -> Result<(spec::Spec, Vec<Planned>), String> {
    hev_master::sweep::cli::planned(path, &fmu_dir()).map(|(s, _, all)| (s, all))
}

/// The cases of spec `s` missing from `rows` run, as `hev sweep` runs them.
fn execute(s: &spec::Spec, opts: &ExecOptions, rows: HashMap<String, hev_master::sweep::stored::Stored>) -> Result<run::Report, String> {
    let mut r = Resolver::new(s, &opts.fmu_dir);
    let p = plan(&mut r)?;
    run::execute(&p, &s.keys, &std::sync::Mutex::new(r), opts, rows, &mut |_, _| {})
}

fn sweep(path: &Path, out: &Path, jobs: usize) -> run::Report {
    try_sweep(path, out, jobs, false).unwrap()
}

/// As `hev sweep` resumes: the rows of out/sweep.csv read strictly, then the missing runs.
fn try_sweep(path: &Path, out: &Path, jobs: usize, drop_other_rows: bool) -> Result<run::Report, String> {
    let s = spec::read(path, spec::MAX_CASES)?;
    let mut r = Resolver::new(&s, &fmu_dir());
    let p = plan(&mut r)?;
    let rows = resume::read(&out.join("sweep.csv"), &s.keys, &p, path, drop_other_rows)?.rows;
    let opts = ExecOptions { fmu_dir: fmu_dir(), out: out.to_path_buf(), jobs, keep_results: false, workers: None, case_timeout: None };
    run::execute(&p, &s.keys, &std::sync::Mutex::new(r), &opts, rows, &mut |_, _| {})
}

/// sweep.csv's rows by run_id, as written.
fn read_rows(path: &Path) -> HashMap<String, run::Row> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    r.records().map(|rec| rec.unwrap()).map(|rec| {
        let row: run::Row = h.iter().zip(rec.iter()).map(|(a, b)| (a.to_owned(), b.to_owned())).collect();
        (row["run_id"].clone(), row)
    }).collect()
}

/// sweep.csv without its last column (wall_time_s, the one that differs between two sweeps).
fn figures(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    text.lines().map(|l| l.rsplit_once(',').unwrap().0.to_owned()).collect()
}

/// A table saved with CRLF line ends (an editor on Windows): each case names its own CSV line,
/// and so does a row with a cell too many. Before, each was a line early (csv gives a record
/// after a CRLF the position of the LF).
#[test]
fn a_crlf_tables_cases_and_errors_name_their_own_lines() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "cases.csv", "strategy,controller.v_em_limit\r\nexcluding,5\r\nmixed,\r\necms,8\r\n");
    let t = write(dir.path(), "t.toml", "[base]\nstop = 20.0\n[table]\nfile = \"cases.csv\"\n");
    let s = spec::read(&t, spec::MAX_CASES).unwrap();
    let lines: Vec<usize> = (0..3).map(|i| s.cases.get(i).unwrap().get("strategy").unwrap().1.line).collect();
    assert_eq!(lines, [2, 3, 4]);
    write(dir.path(), "cases.csv", "strategy,controller.v_em_limit\r\nexcluding,5\r\nmixed,6,7\r\n");
    let e = spec::read(&t, spec::MAX_CASES).err().unwrap();
    assert!(e.contains("cases.csv:3: "), "{e}");
}

const SMALL: &str = r#"[base]
vehicle = "parallel"
stop = 20.0

[grid]
"controller.v_em_limit" = [5.0, 10.0]
strategy = ["excluding", "mixed"]
"#;

#[test]
fn the_grid_is_the_product_of_its_axes_and_each_row_or_sample_point_is_combined_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.toml", "[base]\nstop = 20.0\n[grid]\n\"engine.V_d\" = [1.0, 1.15, 1.5]\n\"battery.n_modules\" = [30, 38]\ncycle = [\"NEDC\", \"US06\"]\n");
    let s = spec::read(&p, spec::MAX_CASES).unwrap();
    assert_eq!(s.cases.len(), 12);
    // the first axis varies slowest
    let v: Vec<String> = s.cases.iter().map(|c| c.get("engine.V_d").unwrap().0.cell()).collect();
    assert_eq!(v[..4], ["1", "1", "1", "1"]);
    assert_eq!(s.cases.get(1).unwrap().get("cycle").unwrap().0.cell(), "US06");
    // a table of 3 cases × a grid of 2
    write(dir.path(), "cases.csv", "strategy,controller.v_em_limit\nexcluding,5\nmixed,\necms,8\n");
    let t = write(dir.path(), "t.toml", "[base]\nstop = 20.0\n[table]\nfile = \"cases.csv\"\n[grid]\n\"battery.SOC_init\" = [0.5, 0.7]\n");
    let s = spec::read(&t, spec::MAX_CASES).unwrap();
    assert_eq!(s.cases.len(), 6);
    assert!(s.cases.get(2).unwrap().get("controller.v_em_limit").is_none(), "an empty cell leaves the base's value");
    assert_eq!(s.cases.get(2).unwrap().get("strategy").unwrap().1.line, 3, "a table's case names its CSV line");
    // a Latin hypercube: each of n strata of each range once; the same seed the same points
    let l = write(dir.path(), "l.toml", "[sample]\nmethod = \"lhs\"\nn = 10\nseed = 7\nranges = { \"controller.v_em_limit\" = [0.0, 10.0], \"battery.n_modules\" = [30, 39] }\n");
    let s = spec::read(&l, spec::MAX_CASES).unwrap();
    assert_eq!(s.cases.len(), 10);
    let mut strata: Vec<usize> = s.cases.iter().map(|c| c.get("controller.v_em_limit").unwrap().0.as_f64().unwrap() as usize).collect();
    strata.sort();
    assert_eq!(strata, (0..10).collect::<Vec<_>>());
    let mut modules: Vec<i64> = s.cases.iter().map(|c| c.get("battery.n_modules").unwrap().0.as_f64().unwrap() as i64).collect();
    modules.sort();
    assert_eq!(modules, (30..40).collect::<Vec<_>>(), "integer ranges give integers, each stratum once");
    let again = spec::read(&l, spec::MAX_CASES).unwrap();
    assert_eq!(format!("{:?}", again.cases.iter().collect::<Vec<_>>()), format!("{:?}", s.cases.iter().collect::<Vec<_>>()));
}

#[test]
fn the_whole_spec_is_checked_before_any_run_with_each_error_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "bad.toml",
        "[base]\nvehicle = \"parallel\"\nstop = 20.0\nset = { \"controller.no_such\" = 1.0 }\n\n[grid]\n\"battery.n_modules\" = [30, 2000]\nstrategy = [\"excluding\", \"warp\"]\n\"battery.SOC_init\" = [\"high\"]\n\"engine.T_ice\" = [1.0]\n",
    );
    let e = planned(&p).unwrap_err();
    for (line, what) in [
        (4, "Controller.fmu has no variable 'no_such'"),
        (7, "battery.n_modules = 2000 is above the parameter's maximum 1000"),
        (8, "no strategy 'warp'"),
        (9, "the value high is text"),
        (10, "not a parameter"),
    ] {
        assert!(e.contains(&format!("bad.toml:{line}: ")) && e.contains(what), "line {line}, {what}: {e}");
    }
    // a syntax error, a component the vehicle lacks, a missing table
    let p = write(dir.path(), "b2.toml", "[base]\nstep = \"x\"\n");
    assert!(planned(&p).unwrap_err().contains("b2.toml:2:"));
    let p = write(dir.path(), "b3.toml", "[base]\nvehicle = \"conventional\"\n[grid]\n\"battery.n_modules\" = [30]\n");
    assert!(planned(&p).unwrap_err().contains("b3.toml:4: battery.n_modules: the conventional vehicle has no component 'battery'"));
    let p = write(dir.path(), "b4.toml", "[table]\nfile = \"missing.csv\"\n");
    assert!(planned(&p).unwrap_err().contains("b4.toml:2: cannot read the table"));
    // nothing ran
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_sweep_resumes_with_only_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.toml", SMALL);
    let out = dir.path().join("out");
    let r = sweep(&p, &out, 2);
    assert_eq!((r.total, r.ran, r.ok, r.failed), (4, 4, 4, 0));
    let first = figures(&out);
    assert_eq!(first.len(), 5);
    // again: nothing to run, the same file
    let r = sweep(&p, &out, 2);
    assert_eq!(r.ran, 0);
    assert_eq!(figures(&out), first);
    // one row deleted: that one runs again, with the same figures
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(out.join("sweep.csv"), format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[3], lines[4])).unwrap();
    let r = sweep(&p, &out, 2);
    assert_eq!(r.ran, 1);
    assert_eq!(figures(&out), first);
    // a value set to what the FMU has anyway is the same run
    let same = write(dir.path(), "same.toml", &SMALL.replace("stop = 20.0", "stop = 20.0\nset = { \"battery.SOC_init\" = 0.6, \"battery.n_modules\" = 38 }"));
    let r = sweep(&same, &out, 2);
    assert_eq!((r.total, r.ran), (4, 0));
    // a changed value is another run: the rows of the runs no longer in the spec are not
    // dropped without a word (refused, sweep.csv as it was), only when asked to
    let changed = write(dir.path(), "s.toml", &SMALL.replace("[5.0, 10.0]", "[5.0, 12.0]"));
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let e = try_sweep(&changed, &out, 2, false).unwrap_err();
    assert!(e.contains("holds 2 rows of runs that are not a case of") && e.contains("--drop-other-rows"), "{e}");
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), before);
    let r = try_sweep(&changed, &out, 2, true).unwrap();
    assert_eq!((r.total, r.ran), (4, 2));
}

/// A split schedule that the Controller can replay: 1 s samples (kW) of the EM alone, the ICE
/// alone, the ICE charging, regenerative braking (test_replay.py's).
const SCHEDULE: &str = "time_s,P_prop_kW,P_ice_kW,P_em_kW,P_brake_kW,SOC\n0,6,0,6,0,0.6\n1,12,12,0,0,0.6\n2,9,14,-5,0,0.6\n3,-7,0,-4,-3,0.6\n";

#[test]
fn a_failing_run_is_an_error_row_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let schedule = write(dir.path(), "schedule.csv", SCHEDULE);
    write(dir.path(), "cases.csv", &format!("strategy,controller.split_schedule,controller.v_em_limit\nexcluding,,6\nreplay,{},\nmixed,,6\n", schedule.display()));
    let p = write(dir.path(), "f.toml", "[base]\nstop = 20.0\n[table]\nfile = \"cases.csv\"\n");
    let out = dir.path().join("out");
    // the schedule checked by the plan, then gone before its run
    let s = spec::read(&p, spec::MAX_CASES).unwrap();
    let mut resolver = Resolver::new(&s, &fmu_dir());
    let planned = plan(&mut resolver).unwrap();
    std::fs::remove_file(&schedule).unwrap();
    let opts = ExecOptions { fmu_dir: fmu_dir(), out: out.clone(), jobs: 2, keep_results: false, workers: None, case_timeout: None };
    let r = run::execute(&planned, &s.keys, &std::sync::Mutex::new(resolver), &opts, HashMap::new(), &mut |_, _| {}).unwrap();
    assert_eq!((r.total, r.ok, r.failed), (3, 2, 1));
    let rows = read_rows(&out.join("sweep.csv"));
    let failed: Vec<_> = rows.values().filter(|r| r["status"] == "error").collect();
    assert_eq!(failed.len(), 1);
    assert!(failed[0]["error"].contains("split schedule"), "{:?}", failed[0]["error"]);
    assert_eq!(failed[0]["fuel_l_per_10km"], "", "no figure for a failed run");
    // a failed run is a row: it does not run again (the schedule back, as the plan wants it)
    write(dir.path(), "schedule.csv", SCHEDULE);
    assert_eq!(sweep(&p, &out, 2).ran, 0);
}

/// A replayed split schedule is checked by the plan, as the cycles are, before any run: one
/// that the Controller would refuse (beyond the car's ratings, or missing) is refused at the
/// spec's line with the schedule's file, line and column and the limit.
#[test]
fn a_replayed_schedule_beyond_the_cars_ratings_is_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.csv", &SCHEDULE.replace("1,12,12,0,0,0.6", "1,1e305,1e305,0,0,0.6").replace("3,-7,0,-4,-3,0.6", "3,-7,0,-4,-3,7"));
    write(dir.path(), "cases.csv", &format!("strategy,controller.split_schedule\nexcluding,\nreplay,{}\nreplay,/nonexistent/schedule.csv\n", bad.display()));
    let p = write(dir.path(), "f.toml", "[base]\nstop = 20.0\n[table]\nfile = \"cases.csv\"\n");
    let e = planned(&p).unwrap_err();
    let cases = dir.path().join("cases.csv");
    assert!(e.contains(&format!("{}:3: {}:3, column 2: P_prop_kW = 1e305 is outside", cases.display(), bad.display())), "{e}");
    assert!(e.contains(&format!("{}:4: ", cases.display())) && e.contains("/nonexistent/schedule.csv"), "{e}");
}

/// A replayed schedule's contents are in its run's key, as a cycle file's are: the same file
/// gives the same run_id, an edited one another run, so a row of the old schedule is not taken
/// for the new one (a resume refuses it as another spec's row).
#[test]
fn an_edited_schedule_is_another_run() {
    let dir = tempfile::tempdir().unwrap();
    let schedule = write(dir.path(), "schedule.csv", SCHEDULE);
    write(dir.path(), "cases.csv", &format!("strategy,controller.split_schedule\nreplay,{}\n", schedule.display()));
    let p = write(dir.path(), "f.toml", "[base]\nstop = 4.0\n[table]\nfile = \"cases.csv\"\n");
    let id = |p: &Path| planned(p).unwrap().1[0].run_id.clone();
    let first = id(&p);
    assert_eq!(id(&p), first);
    let out = dir.path().join("out");
    assert_eq!(sweep(&p, &out, 1).ok, 1);
    write(dir.path(), "schedule.csv", &SCHEDULE.replace("1,12,12,0,0,0.6", "1,12,10,2,0,0.6"));
    assert_ne!(id(&p), first);
    let e = try_sweep(&p, &out, 1, false).unwrap_err();
    assert!(e.contains("not a case of") && e.contains("--drop-other-rows"), "{e}");
}

/// An OCV table given to the Battery by its absolute path is checked by the plan as the
/// Battery reads it: a voltage that is not positive is refused at the spec's line with the
/// table's line, before any run (the shipped curve's own file passes).
#[test]
fn an_ocv_table_the_battery_would_refuse_is_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.csv", hev_physics::battery::NIMH_MODULE_OCV_CSV);
    let bad = write(dir.path(), "bad.csv", "soc,ocv_module_V\n0,6.5\n0.5,-7.2\n1,8.1\n");
    write(dir.path(), "cases.csv", &format!("battery.ocv_table\n{}\n{}\n", good.display(), bad.display()));
    let p = write(dir.path(), "f.toml", "[base]\nstop = 20.0\n[table]\nfile = \"cases.csv\"\n");
    let e = planned(&p).unwrap_err();
    assert!(e.contains("1 error(s)"), "{e}");
    assert!(e.contains(&format!("{}:3: {}, line 3: open-circuit voltage -7.2 V is not positive", dir.path().join("cases.csv").display(), bad.display())), "{e}");
}

#[test]
fn one_and_two_threads_give_the_same_sweep_csv() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.toml", SMALL);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    sweep(&p, &a, 1);
    sweep(&p, &b, 2);
    assert_eq!(figures(&a), figures(&b));
    // the figures are those of `hev simulate`'s summary: a short excerpt misses the distance
    // tolerance and says so
    let rows = read_rows(&a.join("sweep.csv"));
    assert!(rows.values().all(|r| r["status"] == "ok" && r["end_time_s"] == "20" && !r["speed_error_rms_kmh"].is_empty()));
    assert!(rows.values().all(|r| r["followed_trace"] == "false" && r["trace_miss"].contains("distance")), "{rows:?}");
}

#[test]
fn runs_that_differ_only_in_their_start_soc_give_the_soc_balanced_fuel() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "b.toml", "[base]\nstrategy = \"ecms\"\nstop = 60.0\n[grid]\n\"battery.SOC_init\" = [0.5, 0.6, 0.7]\n");
    let out = dir.path().join("out");
    sweep(&p, &out, 2);
    let rows = read_rows(&out.join("sweep.csv"));
    let mut rows: Vec<_> = rows.into_values().collect();
    rows.sort_by(|a, b| a["battery.SOC_init"].cmp(&b["battery.SOC_init"]));
    let b: Vec<&String> = rows.iter().map(|r| &r["fuel_l_per_10km_soc_balanced"]).collect();
    assert!(!b[0].is_empty() && b.iter().all(|x| *x == b[0]), "{b:?}");
    let points: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r["soc_end"].parse::<f64>().unwrap() - r["soc_start"].parse::<f64>().unwrap(), r["fuel_l_per_10km"].parse::<f64>().unwrap()))
        .collect();
    assert_eq!(hev_master::reproduce::soc_balanced_fuel(&points).unwrap().to_string(), *b[0]);
    let one_side = points.iter().all(|p| p.0 < 0.0) || points.iter().all(|p| p.0 > 0.0);
    assert!(rows.iter().all(|r| r["soc_balanced_extrapolated"] == one_side.to_string()));
}

#[test]
fn with_results_each_run_keeps_its_results_csv_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "r.toml", "[base]\nstop = 20.0\nresults = true\n[grid]\nstrategy = [\"excluding\", \"mixed\"]\n");
    let (s, planned) = planned(&p).unwrap();
    assert!(s.fixed.results);
    let out = dir.path().join("out");
    let opts = ExecOptions { fmu_dir: fmu_dir(), out: out.clone(), jobs: 2, keep_results: s.fixed.results, workers: None, case_timeout: None };
    execute(&s, &opts, HashMap::new()).unwrap();
    for p in &planned {
        let d = out.join("runs").join(&p.run_id);
        let csv = std::fs::read_to_string(d.join("results.csv")).unwrap();
        assert!(csv.starts_with("time,controller.v_demand,") && csv.lines().count() == 202, "{} rows", csv.lines().count());
        assert!(std::fs::read_to_string(d.join("summary.txt")).unwrap().contains(&format!("strategy           {}", p.case.strategy)));
    }
}

#[test]
fn a_served_case_with_results_replies_with_its_files() {
    use hev_master::sweep::cli::{self, PlanEntry};
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "r.toml", "[base]\nstop = 20.0\nresults = true\n[grid]\nstrategy = [\"excluding\"]\n");
    let (_, planned) = planned(&p).unwrap();
    let entry = |results| serde_json::to_string(&PlanEntry { run_id: planned[0].run_id.clone(), case: planned[0].case.clone(), results }).unwrap();
    // a plan's entry has no "results" (and still parses: serde's default)
    assert!(!entry(false).contains("\"results\""));
    let input = format!("{}\n{}\n", entry(true), entry(false));
    let mut out = Vec::new();
    cli::serve(&mut run::Worker::new(&fmu_dir()), input.as_bytes(), &mut out, None).unwrap();
    let replies: Vec<serde_json::Value> = String::from_utf8(out).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(replies.len(), 2);
    assert_eq!(replies[0]["cells"]["status"], "ok");
    let csv = replies[0]["files"]["results.csv"].as_str().unwrap();
    let mut r = csv::Reader::from_reader(csv.as_bytes());
    assert_eq!(&r.headers().unwrap()[0], "time");
    let times: Vec<f64> = r.records().map(|rec| rec.unwrap()[0].parse().unwrap()).collect();
    assert_eq!(times.len(), 201, "20 s recorded every 0.1 s, and t = 0");
    assert!((times[200] - 20.0).abs() < 1e-9);
    assert!(replies[0]["files"]["summary.txt"].as_str().unwrap().contains("strategy           excluding"));
    // a case that does not ask has no files, and the same row (wall_time_s aside)
    assert!(replies[1].get("files").is_none());
    let without_wall = |v: &serde_json::Value| {
        let mut c = v["cells"].as_object().unwrap().clone();
        c.remove("wall_time_s");
        c
    };
    assert_eq!(without_wall(&replies[1]), without_wall(&replies[0]));
}

#[test]
fn a_stop_between_two_steps_is_refused_as_simulate_refuses_it() {
    // steps of 0.1 s and a stop at 2.05 s: not a whole number of steps; `hev simulate` refuses
    // it and names the stop that is (2 s), and so does the sweep, at the step's line
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.toml", "[base]\nstep = 0.1\nstop = 2.05\n[grid]\nstrategy = [\"excluding\"]\n");
    let e = planned(&p).unwrap_err();
    assert!(e.contains("s.toml:2: stop 2.05 s is not a whole number of step 0.1 s steps (20.5000 steps): choose a step that divides it, or stop 2"), "{e}");
}

/// `hev sweep-case` (a Dask worker) checks a case's step, stop and output interval as `hev
/// simulate` does: a case with a key of its own (made by another client) that `simulate`
/// would refuse is refused, not run.
#[test]
fn a_worker_refuses_a_case_simulate_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "w.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let (_, planned) = planned(&p).unwrap();
    let mut mds = Descriptions::new(&fmu_dir());
    let mut w = run::Worker::new(&fmu_dir());
    for (step, stop, interval, want) in [
        (0.3, 10.0, 0.3, "stop 10 s is not a whole number of step 0.3 s steps"),
        (0.1, 2.0, 0.15, "output_interval 0.15 s is not a whole number of step 0.1 s steps"),
    ] {
        let mut case = planned[0].case.clone();
        (case.step, case.stop, case.output_interval) = (step, Some(stop), interval);
        let cfg = case.config().unwrap();
        let key = case.key(&mds.effective_parameters(&cfg).unwrap(), &mds.guids(&cfg).unwrap(), None).unwrap();
        match w.run(&key, &case, None) {
            Err(run::NoRow::Refused(e)) => assert!(e.contains(want), "{e}"),
            Err(other) => panic!("step {step}, stop {stop}, interval {interval}: not refused: {other:?}"),
            Ok(row) => panic!("step {step}, stop {stop}, interval {interval}: run, not refused: {row:?}"),
        }
    }
}

#[test]
fn each_row_of_sweep_csv_has_its_own_cases_axis_values() {
    // the grid's cases in the spec's order (the first axis slowest), each row with its values
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.toml", "[base]\nstop = 2.0\n[grid]\n\"controller.v_em_limit\" = [5.0, 10.0]\nstrategy = [\"excluding\", \"mixed\"]\n");
    let out = dir.path().join("out");
    sweep(&p, &out, 2);
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (v, s) = (col("controller.v_em_limit"), col("strategy"));
    let got: Vec<(String, String)> = r.records().map(|rec| rec.unwrap()).map(|rec| (rec[v].to_owned(), rec[s].to_owned())).collect();
    let want = [("5", "excluding"), ("5", "mixed"), ("10", "excluding"), ("10", "mixed")];
    assert_eq!(got, want.map(|(a, b)| (a.to_owned(), b.to_owned())));
}

#[test]
fn a_worker_keeps_a_shipped_cycle_for_its_next_cases() {
    // the worker reads a shipped cycle from Controller.fmu once: with the archive gone after
    // the first case (its FMUs already open), the same case runs again and gives the same row
    let fmus = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(fmu_dir()).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), fmus.path().join(e.file_name())).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "w.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let (_, planned) = planned(&p).unwrap();
    let mut w = run::Worker::new(fmus.path());
    let first = w.run(&planned[0].run_id, &planned[0].case, None).unwrap();
    assert_eq!(first["status"], "ok", "{first:?}");
    std::fs::remove_file(fmus.path().join("Controller.fmu")).unwrap();
    let mut again = w.run(&planned[0].run_id, &planned[0].case, None).unwrap();
    let mut first = first;
    first.remove("wall_time_s");
    again.remove("wall_time_s");
    assert_eq!(again, first);
}

#[test]
fn a_boolean_of_the_spec_is_a_boolean_value() {
    // TOML's true and false, in [grid] and in [base]'s set: booleans, true/false in sweep.csv
    let spec = "[base]\nset = { \"controller.flag_b\" = false }\n[grid]\n\"controller.shaft_damping\" = [true, false]\n";
    let s = spec::parse(spec, Path::new("b.toml"), spec::MAX_CASES).unwrap();
    assert_eq!(s.cases.len(), 2);
    for (c, want) in s.cases.iter().zip([true, false]) {
        let (v, o) = c.get("controller.shaft_damping").unwrap();
        assert_eq!((v, v.cell(), o.line), (&spec::Scalar::Bool(want), want.to_string(), 4));
        assert_eq!(c.get("controller.flag_b").unwrap().0, spec::Scalar::Bool(false));
    }
}

/// A run's key names the FMUs it ran on: the same case on an identical copy of the FMUs has
/// the same key, on a copy whose Battery.fmu holds one more file (another build of an FMU
/// with the same GUID) another key, so that a resumed sweep never mixes their figures.
#[test]
fn a_runs_key_changes_with_the_fmus_it_runs_on() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "k.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let spec = spec::read(&p, spec::MAX_CASES).unwrap();
    let key = |fmus: &Path| plan(&mut Resolver::new(&spec, fmus)).unwrap().run_id(0).to_owned();
    let copy = |name: &str| {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        for e in std::fs::read_dir(fmu_dir()).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
        }
        d
    };
    let same = copy("same");
    let other = copy("other");
    // Battery.fmu again with one more entry (documentation/note.txt)
    let mut src = zip::ZipArchive::new(std::fs::File::open(fmu_dir().join("Battery.fmu")).unwrap()).unwrap();
    let mut out = zip::ZipWriter::new(std::fs::File::create(other.join("Battery.fmu")).unwrap());
    for i in 0..src.len() {
        out.raw_copy_file(src.by_index(i).unwrap()).unwrap();
    }
    out.start_file("documentation/note.txt", zip::write::SimpleFileOptions::default()).unwrap();
    std::io::Write::write_all(&mut out, b"another build").unwrap();
    out.finish().unwrap();
    assert_eq!(key(&same), key(&fmu_dir()));
    assert_ne!(key(&other), key(&fmu_dir()));
}

/// A case edited after its plan (another value under the same run_id) is refused by a worker
/// without the key the edited case has there, which would let it be sent again as that.
#[test]
fn a_worker_refuses_an_edited_case_without_telling_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "w.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let (_, planned) = planned(&p).unwrap();
    let mut edited = planned[0].case.clone();
    edited.stop = Some(1.0);
    let mut mds = Descriptions::new(&fmu_dir());
    let cfg = edited.config().unwrap();
    let key = edited.key(&mds.effective_parameters(&cfg).unwrap(), &mds.guids(&cfg).unwrap(), None).unwrap();
    let run::NoRow::Refused(e) = run::Worker::new(&fmu_dir()).run(&planned[0].run_id, &edited, None).unwrap_err() else { panic!("not refused") };
    assert!(e.contains("differ from the client's") && !e.contains(&key), "{e}");
}

/// What a worker sends back for a case whose files it cannot take (sent by whoever can reach
/// `sweep-case --serve`, under its own run_id, so that the worker goes on to read them): a
/// cycle file that is no cycle is located (file, line, column), none of its bytes told; an OCV
/// table path that leaves the Battery's resources folder is refused before it is opened.
#[test]
fn a_served_case_tells_no_byte_of_a_file_it_cannot_take() {
    const SECRET: &str = "Qx7secretHashValue";
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "w.toml", "[base]\nstop = 2.0\n[grid]\nstrategy = [\"excluding\"]\n");
    let (_, planned) = planned(&p).unwrap();
    let shadow = write(dir.path(), "shadow", &format!("root:$6${SECRET}$x:19000:0:99999:7:::\ndaemon:*:19000::\n"));
    let mut worker = run::Worker::new(&fmu_dir());
    let mut served = |case: &hev_master::sweep::RunCase| {
        let mut mds = Descriptions::new(&fmu_dir());
        let cfg = case.config().unwrap();
        let bytes = hev_master::sweep::cycle_file_bytes(&case.cycle).unwrap();
        let key = case.key(&mds.effective_parameters(&cfg).unwrap(), &mds.guids(&cfg).unwrap(), bytes.as_deref()).unwrap();
        match worker.run(&key, case, None) {
            Ok(row) => format!("{:?}", row),
            Err(run::NoRow::Refused(e)) => e,
            Err(other) => format!("{other:?}"),
        }
    };

    let mut cycle = planned[0].case.clone();
    cycle.cycle = shadow.to_string_lossy().into_owned();
    let told = served(&cycle);
    assert!(!told.contains(SECRET) && !told.contains("root:"), "{told}");
    assert!(told.contains(&format!("{}, line 1, column 1", shadow.display())), "{told}");

    let mut table = planned[0].case.clone();
    table.parameters.push(("battery.ocv_table".into(), hev_master::sweep::ParamValue::String("../../../../etc/passwd".into())));
    let told = served(&table);
    assert!(!told.contains("root:") && !told.contains("/bin/"), "{told}");
    assert!(told.contains("ocv_table '../../../../etc/passwd' leaves the FMU's resources folder ('..')"), "{told}");
}
