#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! Benchmark (not a test): the cost per FMU per step of `fmi2SetReal` + `fmi2DoStep` +
//! `fmi2GetReal` on the one-state Integrator FMU, against calling the model's Rust step
//! directly. Three ways, each timed side by side in this one process:
//! - direct: the model's own Rust step (`u` set, `step`, `x` read: what the monolithic
//!   reference does);
//! - glue: the glue's C entry points called in-process (`fmi_glue::export`, no dlopen): the
//!   glue's checks, state machine, look-ups and panic guard;
//! - glue3: the same through the FMI 3.0 entry points (`fmi_glue::export3`: fmi3SetFloat64 +
//!   fmi3DoStep with its output arguments + fmi3GetFloat64);
//! - master: the `.fmu` opened by the master's importer (`cosim::Fmu`, dlopen) and driven
//!   through its `Slave` API, as the co-simulation does.
//!
//! The input is fed back from the output (u = 1 − x/1000) so that every step depends on the
//! previous one. Prints the median of `--repeat` runs of `--steps` steps, in ns per step.
//!
//! With `--only WAY` (direct, trait, glue, glue3, master) only that way runs, e.g. under
//! valgrind's callgrind to count its instructions.
//!
//! usage: cargo run --release -p bench-integrator --example glue_overhead -- FMU [--steps N] [--repeat R] [--only WAY]

use bench_integrator::{Integrator, MODEL_INFO, vr};
use fmi_glue::Model;
use fmi_glue::ffi::{FMI2_CO_SIMULATION, FMI2_FALSE, FMI2_TRUE, Fmi2CallbackFunctions, Fmi2Status};
use std::hint::black_box;
use std::time::Instant;

const H: f64 = 1e-3;

fn feedback(x: f64) -> f64 {
    1.0 - x * 1e-3
}

fn direct(steps: u64) -> f64 {
    let mut m = black_box(Integrator { x0: 0.0, u: 0.0, x: 0.0 });
    let mut x = 0.0;
    for _ in 0..steps {
        m.u = black_box(feedback(x));
        m.step(black_box(H));
        x = black_box(m.x);
    }
    x
}

/// The model through the `Model` trait (by value reference, as the glue calls it).
fn model_trait(steps: u64) -> f64 {
    struct NoLog;
    impl fmi_glue::Log for NoLog {
        fn event(&mut self, _: &str) {}
        fn warning(&mut self, _: &str) {}
    }
    let mut m = black_box(Integrator::new(None).unwrap());
    m.initialize(0.0, &mut NoLog).unwrap();
    let mut x = 0.0;
    let mut t = 0.0;
    for _ in 0..steps {
        assert!(m.set_real(black_box(vr::u), feedback(x)));
        m.do_step(t, black_box(H), &mut NoLog).unwrap();
        t += H;
        x = black_box(m.get_real(black_box(vr::x)).unwrap());
    }
    x
}

fn glue(steps: u64) -> f64 {
    use fmi_glue::export as e;
    let callbacks = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let guid = std::ffi::CString::new(MODEL_INFO.guid).unwrap();
    // SAFETY: valid arguments per FMI; the instance is freed below.
    unsafe {
        let c = e::instantiate::<Integrator>(c"bench".as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &callbacks, FMI2_FALSE, FMI2_FALSE);
        assert!(!c.is_null());
        assert_eq!(e::setup_experiment::<Integrator>(c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0), Fmi2Status::OK);
        assert_eq!(e::enter_initialization_mode::<Integrator>(c), Fmi2Status::OK);
        assert_eq!(e::exit_initialization_mode::<Integrator>(c), Fmi2Status::OK);
        let (u, xr) = (vr::u, vr::x);
        let mut x = 0.0;
        let mut t = 0.0;
        for _ in 0..steps {
            let v = feedback(x);
            assert_eq!(e::set_real::<Integrator>(c, &u, 1, &v), Fmi2Status::OK);
            assert_eq!(e::do_step::<Integrator>(c, t, H, FMI2_TRUE), Fmi2Status::OK);
            t += H;
            assert_eq!(e::get_real::<Integrator>(c, &xr, 1, &mut x), Fmi2Status::OK);
            x = black_box(x);
        }
        e::free_instance::<Integrator>(c);
        x
    }
}

fn glue3(steps: u64) -> f64 {
    use fmi_glue::{export as e2, export3 as e};
    let guid = std::ffi::CString::new(MODEL_INFO.guid).unwrap();
    // SAFETY: valid arguments per FMI 3.0; the instance is freed below.
    unsafe {
        let c = e::instantiate_co_simulation::<Integrator>(c"bench".as_ptr(), guid.as_ptr(), std::ptr::null(), 0, 0, 0, 0, std::ptr::null(), 0,
            std::ptr::null_mut(), None, None);
        assert!(!c.is_null());
        assert_eq!(e::enter_initialization_mode::<Integrator>(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::OK);
        assert_eq!(e2::exit_initialization_mode::<Integrator>(c), Fmi2Status::OK);
        let (u, xr) = (vr::u, vr::x);
        let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
        let mut x = 0.0;
        let mut t = 0.0;
        for _ in 0..steps {
            let v = feedback(x);
            assert_eq!(e::set_float64::<Integrator>(c, &u, 1, &v, 1), Fmi2Status::OK);
            let status = e::do_step::<Integrator>(c, t, H, 1, &mut event, &mut terminate, &mut early, &mut last);
            assert_eq!(status, Fmi2Status::OK);
            t += H;
            assert_eq!(e::get_float64::<Integrator>(c, &xr, 1, &mut x, 1), Fmi2Status::OK);
            x = black_box(x);
        }
        e2::free_instance::<Integrator>(c);
        x
    }
}

fn master(fmu: &cosim::Fmu, steps: u64) -> f64 {
    let mut s = cosim::Slave::new(fmu, "bench", false).unwrap();
    s.setup_experiment(0.0, None).unwrap();
    s.enter_initialization_mode().unwrap();
    s.exit_initialization_mode().unwrap();
    let (u, xr) = (s.vr("u").unwrap(), s.vr("x").unwrap());
    let mut x = [0.0];
    let mut t = 0.0;
    for _ in 0..steps {
        s.set_real(&[u], &[feedback(x[0])]).unwrap();
        s.do_step(t, H).unwrap();
        t += H;
        s.get_real(&[xr], &mut x).unwrap();
        black_box(x[0]);
    }
    x[0]
}

fn median_ns(repeat: usize, steps: u64, mut f: impl FnMut(u64) -> f64) -> (f64, f64) {
    let mut times = Vec::new();
    let mut last = 0.0;
    for _ in 0..repeat {
        let t0 = Instant::now();
        last = f(steps);
        times.push(t0.elapsed().as_secs_f64() * 1e9 / steps as f64);
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], last)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut fmu_path = None;
    let (mut steps, mut repeat) = (2_000_000u64, 7usize);
    let mut only = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--steps" => steps = args.next().unwrap().parse().unwrap(),
            "--repeat" => repeat = args.next().unwrap().parse().unwrap(),
            "--only" => only = args.next(),
            _ => fmu_path = Some(std::path::PathBuf::from(a)),
        }
    }
    let fmu = cosim::Fmu::open(&fmu_path.expect("usage: glue_overhead FMU [--steps N] [--repeat R] [--only WAY]")).unwrap();
    if let Some(way) = only {
        let (ns, x) = match way.as_str() {
            "direct" => median_ns(repeat, steps, direct),
            "trait" => median_ns(repeat, steps, model_trait),
            "glue" => median_ns(repeat, steps, glue),
            "glue3" => median_ns(repeat, steps, glue3),
            "master" => median_ns(repeat, steps, |n| master(&fmu, n)),
            other => panic!("--only {other}: one of direct, trait, glue, glue3, master"),
        };
        println!("RESULT {way}_ns={ns:.2} x={x}");
        return;
    }
    let (d, xd) = median_ns(repeat, steps, direct);
    let (m, xm) = median_ns(repeat, steps, model_trait);
    let (g, xg) = median_ns(repeat, steps, glue);
    let (g3, xg3) = median_ns(repeat, steps, glue3);
    let (s, xs) = median_ns(repeat, steps, |n| master(&fmu, n));
    // Every way computes the same trajectory.
    assert!(xd == xm && xd == xg && xd == xg3 && xd == xs, "{xd} {xm} {xg} {xg3} {xs}");
    println!("steps per run {steps}, median of {repeat} runs, ns per FMU per step (SetReal + DoStep + GetReal):");
    println!("  direct (the model's Rust step)           {d:8.1}");
    println!("  the Model trait by value reference       {m:8.1}");
    println!("  glue in-process (fmi_glue::export)       {g:8.1}   overhead {:6.1}", g - d);
    println!("  FMI 3.0 glue in-process (export3)        {g3:8.1}   overhead {:6.1}", g3 - d);
    println!("  master importer (cosim::Slave, .fmu)     {s:8.1}   overhead {:6.1}", s - d);
    println!("RESULT direct_ns={d:.2} trait_ns={m:.2} glue_ns={g:.2} glue3_ns={g3:.2} master_ns={s:.2}");
}
