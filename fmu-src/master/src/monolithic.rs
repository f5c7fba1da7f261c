//! The monolithic reference: the same vehicle as [`crate::vehicle`], run by calling the physics
//! of `hev_physics` directly (no FMI, no master), every coupling updated at every step of a
//! single fixed step `dt`. With a small `dt` it is the reference the co-simulation converges to
//! as its communication step shrinks; at the same step it measures what FMI costs.
//!
//! Each step is the co-simulation's Gauss-Seidel step of the FMUs, call for call: the same
//! order (the Engine, the series generator, the Battery, the EM, the Driveline, then the
//! Controller with the measurements at t + dt, which it steps from t), the values each FMU
//! holds as inputs (the Battery takes the EM's current with the inputs the EM held over the
//! last step; the Driveline applies the configuration inputs of an instant together when it
//! steps, as the FMU does), and the master's initialization (the connected values exchanged until
//! they settle, so the Driveline's initial coupling follows the Controller's initial clutch
//! commands and the Engine starts at the steady state of its initial inputs). At the
//! co-simulation's step the two agree to round-off, apart from the master's exchange at each
//! recorded point.
//!
//! The parameters are the physics' defaults (the same values as the FMUs' start values) with
//! the component parameters of the co-simulated system, [`crate::vehicle::VehicleConfig::system`]
//! (the vehicle's own settings and the run's overrides), applied by name as each FMU applies
//! them ([`Plant::of`]): one vehicle configuration for both runs. A parameter this reference
//! does not know is refused by name.

use crate::vehicle::{Topology, VehicleConfig};
use cosim::master::Recorder;
use cosim::ssp::Value;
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

/// A vehicle's parameters: the physics' defaults, which are the FMUs' start values, with the
/// component parameters of [`VehicleConfig::system`] (the vehicle's settings and its
/// overrides) applied by name as each FMU applies them.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub engine: EngineParameters,
    pub driveline: DrivelineParameters,
    pub traction: hev_physics::electric_machine::ElectricMachineParameters,
    pub generator: hev_physics::electric_machine::ElectricMachineParameters,
    pub battery: BatteryParameters,
    pub controller: ControllerParameters,
    /// The Controller's `strategy` and `split_schedule`.
    pub strategy: String,
    pub split_schedule: String,
}

impl Plant {
    /// The parameters of `cfg`'s system; a parameter no FMU of this reference applies is an
    /// error naming it.
    pub fn of(cfg: &VehicleConfig) -> Result<Plant, String> {
        let mut plant = Plant {
            engine: EngineParameters::default(),
            driveline: DrivelineParameters::default(),
            traction: hev_physics::electric_machine::ElectricMachineParameters::default(),
            generator: hev_physics::electric_machine::ElectricMachineParameters::default(),
            battery: BatteryParameters::default(),
            controller: ControllerParameters::default(),
            strategy: cfg.strategy.clone(),
            split_schedule: String::new(),
        };
        for c in cfg.system().components {
            for (name, v) in &c.parameters {
                plant.apply(&c.name, name, v).map_err(|e| format!("the monolithic reference does not support {}.{name}: {e}", c.name))?;
            }
        }
        Ok(plant)
    }

    /// The split schedule that `cfg`'s Controller replays (strategy replay), read and checked
    /// as the Controller FMU reads it ([`hev_optimize::online::policy_for`]: an absolute path,
    /// every power within the car's ratings, errors at the file's line and column), so that a
    /// sweep refuses a bad one before any run. Only the Controller's parameters are applied:
    /// the ratings are its own copies.
    pub fn check_replayed_schedule(cfg: &VehicleConfig, cycle: &DriveCycle) -> Result<(), String> {
        let mut plant = Plant { strategy: cfg.strategy.clone(), ..Plant::of(&VehicleConfig::new(cfg.topology))? };
        for c in cfg.system().components.iter().filter(|c| c.name == "controller") {
            for (name, v) in &c.parameters {
                plant.apply(&c.name, name, v).map_err(|e| format!("controller.{name}: {e}"))?;
            }
        }
        hev_optimize::online::policy_for(Strategy::Replay, &plant.controller, cycle, &plant.split_schedule).map(drop)
    }

    /// One component parameter, converted as its FMU converts it (the model descriptions'
    /// units: litres for V_d, SI otherwise).
    fn apply(&mut self, component: &str, name: &str, v: &Value) -> Result<(), String> {
        let real = match v {
            Value::Real(x) => Some(*x),
            Value::Integer(i) => Some(f64::from(*i)),
            _ => None,
        };
        let unknown = || Err("not a parameter it applies".to_owned());
        let machine = |m: &mut hev_physics::electric_machine::ElectricMachineParameters, x: f64| -> Result<(), String> {
            match name {
                "R_em" => m.resistance = x,
                "L_em" => m.inductance = x,
                "k_em" => m.k = x,
                "I_motor_max" => m.i_motor_max = x,
                "I_generator_max" => m.i_generator_max = x,
                "omega_base" => m.omega_base = x,
                "T_max" => m.t_max = x,
                "P_max" => m.p_max = x,
                "omega_max" => m.omega_max = x,
                _ => return unknown(),
            }
            Ok(())
        };
        match (component, real, v) {
            // the Controller FMU's value of the strategy (or its name)
            ("controller", _, Value::Integer(i)) if name == "strategy" => self.strategy = Strategy::from_item(*i)?.name().to_owned(),
            ("controller", _, Value::String(x)) => match name {
                "strategy" => self.strategy = x.clone(),
                // the cycle: the caller's DriveCycle, loaded from the same name
                "cycle" => {}
                "split_schedule" => self.split_schedule = x.clone(),
                _ => return unknown(),
            },
            ("controller", _, Value::Boolean(b)) => match name {
                "shaft_damping" => self.controller.shaft_damping = *b,
                "cvt_stepped" => self.controller.cvt_stepped = *b,
                _ => return unknown(),
            },
            ("controller", Some(x), _) => {
                let p = &mut self.controller;
                match name {
                    "V_d" => p.v_d = x * 1e-3,
                    "G_em" => p.g_em = x,
                    "k_em" => p.em.k = x,
                    "R_em" => p.em.resistance = x,
                    "omega_base_em" => p.em.omega_base = x,
                    "I_em_motor_max" => p.em.i_motor_max = x,
                    "I_em_generator_max" => p.em.i_generator_max = x,
                    "T_em_max" => p.em.t_max = x,
                    "P_em_max" => p.em.p_max = x,
                    "omega_em_max" => p.em.omega_max = x,
                    "P_series" => p.p_series = x,
                    "omega_series" => p.omega_series = x,
                    "alpha_gen" => p.alpha_gen = x,
                    "k_gen" => p.k_gen = x,
                    "R_gen" => p.r_gen = x,
                    "omega_base_gen" => p.omega_base_gen = x,
                    "K_p_gen" => p.k_p_gen = x,
                    "K_i_gen" => p.k_i_gen = x,
                    "v_behind" => p.v_behind = x,
                    "v_em_limit" => p.v_em_limit = x,
                    "mpc_horizon" => p.mpc_horizon = x,
                    "ecms_s0" => p.ecms_s0 = x,
                    "ecms_k_p" => p.ecms_k_p = x,
                    _ => return unknown(),
                }
            }
            ("engine", Some(x), _) if name == "V_d" => self.engine.v_d = x * 1e-3,
            ("driveline", _, Value::Integer(i)) if name == "topology" => self.driveline.topology = *i,
            ("driveline", _, Value::Boolean(b)) if name == "flexible_shaft" => self.driveline.flexible_shaft = *b,
            ("driveline", Some(x), _) => {
                let d = &mut self.driveline;
                match name {
                    "I_em" => d.i_em = x,
                    "G_em" => d.g_em = x,
                    "I_gen" => d.i_gen = x,
                    "T_clutch_max" => d.t_clutch_max = x,
                    "omega_ice_init" => d.omega_ice_init = x,
                    "C_rr" => d.c_rr = x,
                    _ => return unknown(),
                }
            }
            ("em", Some(x), _) => machine(&mut self.traction, x)?,
            ("generator", Some(x), _) => machine(&mut self.generator, x)?,
            ("battery", _, Value::Integer(n)) if name == "n_modules" => {
                self.battery.n_modules = u32::try_from(*n).map_err(|_| format!("{n} is negative"))?;
            }
            ("battery", Some(x), _) => {
                let b = &mut self.battery;
                match name {
                    "SOC_init" => b.soc_init = x,
                    "Q_max" => b.capacity_ah = x,
                    "R_module_discharge" => b.r_module_discharge = x,
                    "R_module_charge" => b.r_module_charge = x,
                    "I_discharge_max" => b.i_discharge_max = x,
                    "I_charge_max" => b.i_charge_max = x,
                    "SOC_min" => b.soc_min = x,
                    "SOC_max" => b.soc_max = x,
                    "eta_coulomb" => b.eta_coulomb = x,
                    _ => return unknown(),
                }
            }
            _ => return unknown(),
        }
        Ok(())
    }
}

/// Runs `cfg` on `cycle` to `stop` (at most the cycle's end) with the fixed step `dt`,
/// recording nothing.
pub fn run(cfg: &VehicleConfig, cycle: DriveCycle, stop: f64, dt: f64, progress: &mut dyn FnMut(u64, u64)) -> Result<Outcome, String> {
    run_recorded(cfg, cycle, stop, dt, u64::MAX, &mut cosim::master::NoRecording, progress)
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
    // The vehicle as VehicleConfig::system has it: its FMUs' parameters.
    let Plant { engine: ep, driveline: dp, traction, generator: generator_p, battery: bp, controller: cp, strategy, split_schedule } = Plant::of(cfg)?;
    let strategy = Strategy::from_name(&strategy)?;
    let end = stop.min(cycle.end_time());
    // The online strategies' policy, built as the Controller FMU builds it.
    let policy = hev_optimize::online::policy_for(strategy, &cp, &cycle, &split_schedule)?;
    let mut ctl = Controller::new(cp, strategy, cycle)?;

    let mut driveline = Driveline::new(dp);
    let mut em = ElectricMachine::new(traction)?;
    let mut generator = ElectricMachine::new(generator_p)?;
    let ocv = read_ocv_csv(NIMH_MODULE_OCV_CSV, "built-in NiMH curve")?;
    let mut battery = Battery::new(bp, ocv)?;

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
    // The Driveline's inputs from the Controller (the reference car has no G_ice or clutch_em
    // connection, the series car no clutch engagement or gear); the step applies them together,
    // as the FMU does.
    let drive_commands = |c: &hev_physics::controller::Commands, d: &mut Driveline, du: &mut DrivelineInputs| {
        du.s_brake = c.s_brake;
        du.clutch_ice = c.clutch_ice;
        if t == Topology::Parallel {
            du.g_ice = c.g_ice;
            du.clutch_em = c.clutch_em;
        }
        if !series {
            d.clutch_ice_engagement = c.clutch_ice_engagement;
        }
        if t == Topology::Conventional {
            du.gear = c.gear;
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
        drive_commands(&c, &mut driveline, &mut du);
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
    // takes its inputs from the others' outputs at that moment. The Driveline applies its
    // configuration inputs (clutch_ice, G_ice, clutch_em, clutch_ice_engagement, gear) together
    // with the torques when it steps.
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
        drive_commands(&c, &mut driveline, &mut du);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Machines;

    /// Every parameter the co-simulated system sets is applied to the physics, for every
    /// vehicle and machine set, to the value the system gives it (as its FMU converts it).
    #[test]
    fn the_plant_is_the_systems_parameters() {
        for t in Topology::ALL {
            for machines in Machines::ALL {
                let cfg = VehicleConfig { machines, ..VehicleConfig::new(t) };
                let p = Plant::of(&cfg).unwrap();
                let sys = cfg.system();
                let real = |comp: &str, name: &str| match sys.component(comp).and_then(|c| c.parameters.iter().find(|(n, _)| n == name)) {
                    Some((_, Value::Real(x))) => Some(*x),
                    _ => None,
                };
                assert_eq!(p.engine.v_d, real("engine", "V_d").unwrap() * 1e-3, "{t:?}");
                assert_eq!(p.controller.v_d, p.engine.v_d);
                assert_eq!(p.strategy, t.default_strategy());
                if t.has_battery() {
                    // the rotor inertias are the Driveline's parameters (eqs. 2.21, 2.27), not the
                    // ElectricMachine's: compared there
                    let traction = machines.traction(t);
                    assert_eq!(hev_physics::electric_machine::ElectricMachineParameters { inertia: traction.inertia, ..p.traction.clone() }, traction, "{t:?} {machines:?}");
                    assert_eq!((p.controller.em.k, p.controller.em.t_max), (p.traction.k, p.traction.t_max));
                    assert_eq!(Some(p.driveline.i_em), real("driveline", "I_em"));
                }
                if t == Topology::Series {
                    let generator = machines.generator();
                    assert_eq!(hev_physics::electric_machine::ElectricMachineParameters { inertia: generator.inertia, ..p.generator.clone() }, generator);
                    assert_eq!(Some(p.driveline.i_gen), real("driveline", "I_gen"));
                    assert_eq!(p.driveline.i_gen, generator.inertia);
                    assert_eq!(Some(p.controller.k_gen), real("controller", "k_gen"));
                    assert_eq!(Some(p.driveline.g_em), real("driveline", "G_em"));
                }
            }
        }
    }

    /// The run's overrides reach the physics; one this reference cannot apply is refused by name.
    #[test]
    fn overrides_are_applied_or_refused_by_name() {
        let mut cfg = VehicleConfig::new(Topology::Parallel);
        cfg.overrides = vec![
            ("battery".into(), "n_modules".into(), Value::Integer(30)),
            ("controller".into(), "v_em_limit".into(), Value::Real(12.0)),
        ];
        let p = Plant::of(&cfg).unwrap();
        assert_eq!((p.battery.n_modules, p.controller.v_em_limit), (30, 12.0));
        cfg.overrides = vec![("engine".into(), "chi".into(), Value::Real(0.2))];
        assert_eq!(Plant::of(&cfg).unwrap_err(), "the monolithic reference does not support engine.chi: not a parameter it applies");
    }
}
