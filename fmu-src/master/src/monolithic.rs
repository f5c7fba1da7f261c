//! The monolithic reference: the same vehicle as [`crate::vehicle`], run by calling the physics
//! of `hev_physics` directly (no FMI, no master), every coupling updated at every step of a
//! single fixed step `dt`. With a small `dt` it is the reference the co-simulation converges to
//! as its communication step shrinks; at the same step it measures what FMI costs.
//!
//! Each step is the co-simulation's Gauss-Seidel step of the FMUs, call for call: the same
//! order (the Engine, the series generator, the Battery, the EM, the Driveline, then the
//! Controller with the measurements at t + dt, which it steps from t), the values each FMU
//! holds as inputs (the Battery takes the EM's current with the inputs the EM held over the
//! last step; the Driveline commits its configuration inputs one at a time, in the order the
//! master sets them), and the master's initialization (the connected values exchanged until
//! they settle, so the Driveline's initial coupling follows the Controller's initial clutch
//! commands and the Engine starts at the steady state of its initial inputs). At the
//! co-simulation's step the two agree to round-off, apart from the master's exchange at each
//! recorded point.
//!
//! The parameters are the physics' defaults (the same values as the FMUs' start values) with
//! the vehicle's own settings of [`crate::vehicle::VehicleConfig::system`] (displacement,
//! topology, series gear, generator magnetization, idling reference car, strategy, cycle,
//! flexible shaft). Other overrides are not supported here.

use crate::vehicle::{self, Topology, VehicleConfig};
use cosim::master::Recorder;
use hev_physics::battery::{Battery, BatteryParameters, NIMH_MODULE_OCV_CSV, read_ocv_csv};
use hev_physics::controller::{Controller, ControllerParameters, Measurements, Strategy};
use hev_physics::cycle::DriveCycle;
use hev_physics::driveline::{Driveline, DrivelineInputs, DrivelineParameters};
use hev_physics::electric_machine::{ElectricMachine, MachineInputs};
use hev_physics::engine::{Engine, EngineInputs, EngineParameters};

/// What the reference run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub end_time: f64,
    pub distance_m: f64,
    pub fuel_l: f64,
    pub soc_end: Option<f64>,
    pub steps: u64,
}

/// The plant's parameters of a vehicle (the physics' defaults, which are the FMUs' start
/// values, with the vehicle's own settings of [`VehicleConfig::system`]); its overrides are not
/// applied.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub engine: EngineParameters,
    pub driveline: DrivelineParameters,
    pub traction: hev_physics::electric_machine::ElectricMachineParameters,
    pub generator: hev_physics::electric_machine::ElectricMachineParameters,
    pub battery: BatteryParameters,
}

impl Plant {
    pub fn of(cfg: &VehicleConfig) -> Plant {
        let t = cfg.topology;
        let traction = cfg.machines.traction(t);
        let generator_p = cfg.machines.generator();
        let ep = EngineParameters::with_displacement(t.displacement_l() * 1e-3);
        let mut dp = DrivelineParameters {
            topology: match t {
                Topology::Parallel => 1,
                Topology::Series => 2,
                Topology::Conventional => 3,
            },
            flexible_shaft: cfg.flexible_shaft,
            ..DrivelineParameters::default()
        };
        if t.has_battery() {
            dp.i_em = traction.inertia;
        }
        if t == Topology::Series {
            dp.g_em = vehicle::SERIES_G_EM;
            dp.i_gen = generator_p.inertia;
        }
        if t == Topology::Parallel {
            dp.t_clutch_max = vehicle::HYBRID_T_CLUTCH_MAX;
        }
        if t == Topology::Conventional {
            dp.omega_ice_init = vehicle::CONVENTIONAL_OMEGA_ICE_INIT;
        }
        Plant { engine: ep, driveline: dp, traction, generator: generator_p, battery: BatteryParameters::default() }
    }
}

/// Runs `cfg` on `cycle` to `stop` (at most the cycle's end) with the fixed step `dt`,
/// recording nothing.
pub fn run(cfg: &VehicleConfig, cycle: DriveCycle, stop: f64, dt: f64, progress: &mut dyn FnMut(u64, u64)) -> Result<Outcome, String> {
    run_recorded(cfg, cycle, stop, dt, u64::MAX, &mut NoResults, progress)
}

/// A recorder that keeps nothing (a reference run without results.csv).
pub struct NoResults;

impl Recorder for NoResults {
    fn header(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn row(&mut self, _: f64, _: &[f64]) -> std::io::Result<()> {
        Ok(())
    }
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The columns the reference records ([`run_recorded`]), named as the co-simulation records
/// the same quantities ([`VehicleConfig::record`]), so that the two results.csv compare column
/// by column.
pub fn recorded(t: Topology) -> Vec<String> {
    let mut r = vec!["controller.v_demand", "driveline.v_vehicle", "driveline.distance", "driveline.omega_ice", "engine.fuel_volume", "controller.S_ice"];
    if t.has_battery() {
        r.extend(["battery.SOC", "controller.S_em"]);
    }
    r.into_iter().map(str::to_owned).collect()
}

/// [`run`], recording [`recorded`] into `recorder` at t = 0, every `every` steps and at the end.
/// The run ends early, with that step recorded, when the recorder asks to stop
/// ([`Recorder::stop_requested`], e.g. after a signal): [`Outcome::end_time`] is then that
/// step's time. A write error ends the run with the error.
pub fn run_recorded(
    cfg: &VehicleConfig,
    cycle: DriveCycle,
    stop: f64,
    dt: f64,
    every: u64,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, String> {
    let result = run_inner(cfg, cycle, stop, dt, every, recorder, progress);
    let flushed = recorder.finish().map_err(|e| format!("writing results: {e}"));
    let outcome = result?;
    flushed?;
    Ok(outcome)
}

#[allow(clippy::too_many_arguments)]
fn run_inner(
    cfg: &VehicleConfig,
    cycle: DriveCycle,
    stop: f64,
    dt: f64,
    every: u64,
    recorder: &mut dyn Recorder,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, String> {
    let t = cfg.topology;
    // The machines and the Controller's settings as VehicleConfig::system has them.
    let traction = cfg.machines.traction(t);
    let generator_p = cfg.machines.generator();
    let mut cp = ControllerParameters { v_d: t.displacement_l() * 1e-3, em: traction.clone(), ..ControllerParameters::default() };
    if t == Topology::Series {
        cp.p_series = vehicle::SERIES_P;
        cp.omega_series = 0.0;
        cp.alpha_gen = generator_p.k / hev_physics::controller::U_BATT_NOMINAL;
        cp.k_gen = generator_p.k;
        cp.r_gen = generator_p.resistance;
        cp.omega_base_gen = generator_p.omega_base;
        cp.v_behind = vehicle::SERIES_V_BEHIND;
        (cp.k_p_gen, cp.k_i_gen) = vehicle::Machines::generator_gains(&generator_p, DrivelineParameters::default().i_ice + generator_p.inertia);
    }
    let mut split_schedule = String::new();
    for (c, name, v) in &cfg.overrides {
        use cosim::ssp::Value;
        let real = match v {
            Value::Real(x) => Some(*x),
            Value::Integer(i) => Some(f64::from(*i)),
            _ => None,
        };
        match (c.as_str(), name.as_str(), real, v) {
            ("controller", "v_em_limit", Some(x), _) => cp.v_em_limit = x,
            ("controller", "mpc_horizon", Some(x), _) => cp.mpc_horizon = x,
            ("controller", "ecms_s0", Some(x), _) => cp.ecms_s0 = x,
            ("controller", "ecms_k_p", Some(x), _) => cp.ecms_k_p = x,
            ("controller", "shaft_damping", _, Value::Boolean(b)) => cp.shaft_damping = *b,
            ("controller", "split_schedule", _, Value::String(x)) => split_schedule = x.clone(),
            _ => return Err(format!("the monolithic reference does not support the override {c}.{name}")),
        }
    }
    let strategy = Strategy::from_name(&cfg.strategy)?;
    let end = stop.min(cycle.end_time());
    // The online strategies' policy, built as the Controller FMU builds it.
    let policy = hev_optimize::online::policy_for(strategy, &cp, &cycle, &split_schedule)?;
    let mut ctl = Controller::new(cp, strategy, cycle)?;

    let Plant { engine: ep, driveline: dp, .. } = Plant::of(cfg);
    let mut driveline = Driveline::new(dp);
    let mut em = ElectricMachine::new(traction)?;
    let mut generator = ElectricMachine::new(generator_p)?;
    let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in NiMH curve")?;
    let mut battery = Battery::new(BatteryParameters::default(), ocv)?;

    // The FMUs' held inputs (as each instance holds them between calls). Unconnected inputs keep
    // the FMUs' own values: the Controller's battery measurements of the reference car, its
    // generator current and speed of the parallel car, its clutch state of the series car.
    let series = t == Topology::Series;
    let engine_speed = |o: &hev_physics::driveline::DrivelineOutputs| if series { o.omega_gen } else { o.omega_ice };
    let mut du = DrivelineInputs::default();
    let mut ei = EngineInputs { s_ice: 0.0, omega: 0.0, on: false };
    let mut starter = false;
    let mut mi = MachineInputs::default();
    let mut gi = MachineInputs::default();
    let (mut i_batt, mut i_aux) = (0.0, 0.0);
    let mut m = Measurements::default();
    let mut engine = Engine::new(ep.clone(), ei)?;
    // What the Controller measures, from the plant's outputs with the inputs each holds.
    let measure = |m: &mut Measurements, o: &hev_physics::driveline::DrivelineOutputs, b: &Battery, p_ice: f64, u_batt: f64, i_gen: f64| {
        m.v_vehicle = o.v_vehicle;
        m.omega_ice = o.omega_ice;
        m.omega_wheel = o.omega_wheel;
        m.omega_final = o.omega_final;
        m.p_ice = p_ice;
        if t.has_battery() {
            m.soc = b.soc;
            m.i_discharge_available = b.discharge_available();
            m.i_charge_available = b.charge_available();
            m.omega_em = o.omega_em;
            m.u_batt = u_batt;
        }
        if series {
            m.omega_gen = o.omega_gen;
            m.i_gen = i_gen;
        } else {
            m.clutch_ice_state = o.clutch_ice_state.as_i32();
        }
    };
    // The Controller's commands into the Engine's and the machines' held inputs.
    let command = |c: &hev_physics::controller::Commands, ei: &mut EngineInputs, starter: &mut bool, mi: &mut MachineInputs, gi: &mut MachineInputs| {
        ei.s_ice = c.s_ice;
        ei.on = c.engine_on;
        if !series {
            *starter = c.starter;
        }
        mi.s = c.s_em;
        gi.s = c.s_gen;
    };
    // The Driveline's inputs from the Controller, in the order of the connections (the
    // reference car has no G_ice or clutch_em connection, the series car no clutch engagement
    // or gear); `commit` after each configuration input (the FMU applies it when set).
    let drive_commands = |c: &hev_physics::controller::Commands, d: &mut Driveline, du: &mut DrivelineInputs, commit: bool| {
        let set = |d: &mut Driveline, du: &DrivelineInputs| {
            if commit {
                d.apply_configuration(du);
            }
        };
        du.s_brake = c.s_brake;
        du.clutch_ice = c.clutch_ice;
        set(d, du);
        if t == Topology::Parallel {
            du.g_ice = c.g_ice;
            set(d, du);
            du.clutch_em = c.clutch_em;
            set(d, du);
        }
        if !series {
            d.clutch_ice_engagement = c.clutch_ice_engagement;
            set(d, du);
        }
        if t == Topology::Conventional {
            du.gear = c.gear;
            set(d, du);
        }
    };

    // Initialization as the master does it: the connected values exchanged until they settle,
    // each FMU initialized with the inputs it then holds (the Driveline's initial coupling from
    // the Controller's initial clutch commands, the Engine at the steady state of its inputs,
    // the Controller with the plant's initial outputs).
    let mut settled = false;
    for _ in 0..50 {
        ctl.initialize(0.0, &m);
        let c = ctl.out;
        let before = (du.clone(), ei, starter, mi, gi, i_batt, i_aux, m, driveline.clutch_ice_engagement);
        command(&c, &mut ei, &mut starter, &mut mi, &mut gi);
        drive_commands(&c, &mut driveline, &mut du, false);
        driveline.initialize(&du)?;
        let o = driveline.outputs(&du);
        ei.omega = engine_speed(&o);
        engine = Engine::new(ep.clone(), ei)?;
        du.t_ice = engine.shaft_torque(&ei, starter);
        let u_batt = battery.terminal_voltage(battery.accepted_current(i_batt + i_aux));
        if t.has_battery() {
            mi.u_batt = u_batt;
            mi.r_source = battery.resistance(battery.accepted_current(i_batt + i_aux));
            mi.omega = o.omega_em;
            du.t_em = em.torque_at(mi.omega);
            i_batt = em.battery_current(&mi);
        }
        if series {
            gi.u_batt = u_batt;
            gi.r_source = battery.resistance(battery.accepted_current(i_batt + i_aux));
            gi.omega = o.omega_gen;
            du.t_gen = generator.torque_at(gi.omega);
            i_aux = generator.battery_current(&gi);
        }
        let u_batt = battery.terminal_voltage(battery.accepted_current(i_batt + i_aux));
        measure(&mut m, &o, &battery, engine.outputs(&ei).power, u_batt, generator.battery_current(&gi));
        if before == (du.clone(), ei, starter, mi, gi, i_batt, i_aux, m, driveline.clutch_ice_engagement) {
            settled = true;
            break;
        }
    }
    if !settled {
        return Err("the monolithic reference's initial values do not settle".into());
    }
    ctl.initialize(0.0, &m);

    // Each step as the co-simulation's Gauss-Seidel ordering runs it (sources first, the order
    // cosim derives from the connections): the Engine, (the series generator,) the Battery,
    // the EM, the Driveline, then the Controller with the measurements at t + dt; every FMU
    // takes its inputs from the others' outputs at that moment. The Driveline commits its
    // configuration inputs one after the other as the master sets them, in the order of the
    // connections (clutch_ice, G_ice, clutch_em, clutch_ice_engagement, gear), the EM torque
    // set after them.
    let n = (end / dt).floor() as u64;
    let has_battery = t.has_battery();
    let mut values: Vec<f64> = Vec::with_capacity(8);
    let mut record = |recorder: &mut dyn Recorder, time: f64, c: &hev_physics::controller::Commands, o: &hev_physics::driveline::DrivelineOutputs, engine: &Engine, battery: &Battery| {
        values.clear();
        // in the order of `recorded`
        values.extend([c.v_demand, o.v_vehicle, o.distance, o.omega_ice, engine.x.fuel_mass / engine.p.rho_fuel * 1e3, c.s_ice]);
        if has_battery {
            values.extend([battery.soc, c.s_em]);
        }
        recorder.row(time, &values).map_err(|e| format!("writing results: {e}"))
    };
    recorder.header(&recorded(t)).map_err(|e| format!("writing results: {e}"))?;
    record(recorder, 0.0, &ctl.out, &driveline.outputs(&du), &engine, &battery)?;
    let mut end_step = n;
    for k in 0..n {
        let time = k as f64 * dt;
        let c = ctl.out;
        ei.s_ice = c.s_ice;
        ei.on = c.engine_on;
        if !series {
            starter = c.starter;
        }
        // Engine
        ei.omega = engine_speed(&driveline.outputs(&du));
        engine.step_with_starter(&ei, starter, dt);
        if t.has_battery() {
            if series {
                // the generator (stepped before the battery in the series car's order)
                gi.s = c.s_gen;
                gi.u_batt = battery.terminal_voltage(battery.accepted_current(i_batt + i_aux));
                gi.r_source = battery.resistance(battery.accepted_current(i_batt + i_aux));
                gi.omega = driveline.outputs(&du).omega_gen;
                generator.step(&gi, dt);
                i_aux = generator.battery_current(&gi);
            }
            // Battery: the EM's current with the inputs it held over the last step
            i_batt = em.battery_current(&mi);
            battery.step(i_batt + i_aux, dt);
            // EM
            mi.s = c.s_em;
            mi.u_batt = battery.terminal_voltage(battery.accepted_current(i_batt + i_aux));
            mi.r_source = battery.resistance(battery.accepted_current(i_batt + i_aux));
            mi.omega = driveline.outputs(&du).omega_em;
            em.step(&mi, dt);
        }
        // Driveline
        du.t_ice = engine.shaft_torque(&ei, starter);
        drive_commands(&c, &mut driveline, &mut du, true);
        if t.has_battery() {
            du.t_em = em.torque_at(mi.omega);
        }
        if series {
            du.t_gen = generator.torque_at(gi.omega);
        }
        driveline.step(&du, dt);
        // Controller
        let o = driveline.outputs(&du);
        let u_batt = battery.terminal_voltage(battery.accepted_current(i_batt + i_aux));
        measure(&mut m, &o, &battery, engine.outputs(&ei).power, u_batt, generator.battery_current(&gi));
        match &policy {
            Some(p) => {
                ctl.step_with_policy(time, dt, &m, p.as_ref()).map_err(|e| format!("controller at t = {time} s: {e}"))?;
            }
            None => {
                ctl.step(time, dt, &m);
            }
        }
        let done = k + 1;
        let stopping = recorder.stop_requested();
        if done % every.max(1) == 0 || done == n || stopping {
            record(recorder, done as f64 * dt, &ctl.out, &o, &engine, &battery)?;
        }
        progress(done, n);
        if stopping {
            end_step = done;
            break;
        }
    }
    let o = driveline.outputs(&du);
    Ok(Outcome {
        end_time: end_step as f64 * dt,
        distance_m: o.distance,
        fuel_l: engine.x.fuel_mass / engine.p.rho_fuel * 1e3,
        soc_end: t.has_battery().then_some(battery.soc),
        steps: end_step,
    })
}
