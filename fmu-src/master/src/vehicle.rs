//! The thesis's vehicles as systems of the project's FMUs: which FMUs, their parameters, and
//! how they are connected (thesis Figs 2.1, 2.2 and Appendix B).
//!
//! - parallel: Controller, Engine, ElectricMachine, Battery, Driveline (topology 1);
//! - series: the same plus a second ElectricMachine as the generator on the genset shaft
//!   (topology 2), whose battery current enters the Battery's `i_aux`;
//! - conventional: Controller, Engine (2.3 L), Driveline (topology 3, step gearbox).

use crate::ssp::{Component, Connection, System, Value};

/// Series genset power [W]: 12 kW on the 1.15 L engine's optimal operating line
/// (`hev_physics::engine::OperatingLine`) is 1260 rpm and 91 N·m at 243 g/kWh (brake efficiency
/// 0.337; the line is nearly flat, 242–245 g/kWh, from 10 to 25 kW, whereas the former 8 kW at
/// 4000 rpm was 411 g/kWh). 12 kW mechanical gives about 9.7 kW (33 A at ~295 V) into the
/// battery through the generator, below the 50 A charge limit even when the car stands still,
/// and above the series car's mean traction power on NEDC and US06.
pub const SERIES_P: f64 = 12_000.0;

/// The reference car's engine speed when the cycle starts [rad/s]: idling at 800 rpm, the
/// Controller's idle set point (there is no starter model).
pub const CONVENTIONAL_OMEGA_ICE_INIT: f64 = 800.0 * std::f64::consts::PI / 30.0;

/// Generator torque constant [N·m/A]: back-EMF k ω = 211 V at the 131.9 rad/s set point and
/// 253 V at the Controller's 1.2× overspeed cut, below the battery voltage in the series SOC
/// window (38 × 7.646 V = 290.5 V open-circuit at SOC 0.4, ADVISOR ESS_NIMH6), so the chopper
/// can always hold or reverse the current. At 91 N·m it carries 57 A.
pub const SERIES_K_GEN: f64 = 1.6;

/// Generator current limit [A]: k × 80 A = 128 N·m, above the engine's full-load torque
/// (96 N·m at 3000 rpm), so that the generator can always hold the genset's speed; 57 A at
/// the operating point leaves room for the speed PI. Same 80 A as the EM inverter's rating.
pub const SERIES_I_GEN_MAX: f64 = 80.0;

/// Neutral duty per genset speed [s/rad]: k_gen / u_batt at SOC 0.5 (292.3 V, as the
/// Controller's default for its own k 0.44).
pub const SERIES_ALPHA_GEN: f64 = SERIES_K_GEN / 292.3;

/// Series traction gear (Driveline G_em): 131 km/h (WLTC3b) stays below the no-load speed of
/// the machine (k_em 0.44 N·m/A: 622 rad/s at 273.6 V): G_em G_f <= 5.1.
pub const SERIES_G_EM: f64 = 1.25;

/// The Controller's α (eq. 2.3) for the series gear: k_em G_em G_f / (r_wheel u_batt) =
/// 0.44 · 1.25 · 4.056 / (0.3 · 292.3) (the default 0.0407 is for the parallel G_em 2.0).
pub const SERIES_ALPHA: f64 = 0.44 * SERIES_G_EM * 4.056 / (0.3 * 292.3);

/// Series traction inverter current limit [A]: twice the 80 A continuous rating of the
/// thesis's EM/battery, as a short-time peak rating (PM traction drives are typically rated
/// for 2–3× their continuous current for seconds; the thermal limit is not modelled). The
/// battery does not limit it at low speed (at 160 A and standstill the duty is 0.39 and the
/// battery current 62 A); where it would, the Controller's DC-bus limit does.
pub const SERIES_I_MOTOR_MAX: f64 = 160.0;

/// The three vehicles of the thesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    Parallel,
    Series,
    Conventional,
}

impl std::str::FromStr for Topology {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "parallel" => Ok(Topology::Parallel),
            "series" => Ok(Topology::Series),
            "conventional" => Ok(Topology::Conventional),
            _ => Err(format!("unknown vehicle '{s}' (use parallel, series or conventional)")),
        }
    }
}

impl Topology {
    pub const ALL: [Topology; 3] = [Topology::Parallel, Topology::Series, Topology::Conventional];

    pub fn name(self) -> &'static str {
        match self {
            Topology::Parallel => "parallel",
            Topology::Series => "series",
            Topology::Conventional => "conventional",
        }
    }

    /// The Driveline's `topology` parameter.
    fn driveline_topology(self) -> i32 {
        match self {
            Topology::Parallel => 1,
            Topology::Series => 2,
            Topology::Conventional => 3,
        }
    }

    /// The strategy used when none is given.
    pub fn default_strategy(self) -> &'static str {
        match self {
            Topology::Parallel => "excluding",
            Topology::Series => "series",
            Topology::Conventional => "conventional",
        }
    }

    /// Engine displacement [L]: 1.15 L in the hybrids, 2.3 L in the reference car (thesis 3.2, 3.3).
    pub fn displacement_l(self) -> f64 {
        match self {
            Topology::Conventional => 2.3,
            _ => 1.15,
        }
    }

    pub fn has_battery(self) -> bool {
        self != Topology::Conventional
    }
}

/// A vehicle to simulate: topology, strategy, cycle and parameter overrides.
#[derive(Debug, Clone)]
pub struct VehicleConfig {
    pub topology: Topology,
    pub strategy: String,
    /// A shipped cycle name or a path to a `time_s,speed_kmh` file.
    pub cycle: String,
    pub flexible_shaft: bool,
    /// `(component, parameter, value)`, applied after the defaults.
    pub overrides: Vec<(String, String, Value)>,
}

fn conn(a: &str, ac: &str, b: &str, bc: &str) -> Connection {
    Connection { start_element: a.into(), start_connector: ac.into(), end_element: b.into(), end_connector: bc.into() }
}

fn comp(name: &str, fmu: &str, parameters: Vec<(&str, Value)>) -> Component {
    Component {
        name: name.into(),
        source: format!("resources/{fmu}.fmu"),
        parameters: parameters.into_iter().map(|(n, v)| (n.to_owned(), v)).collect(),
    }
}

impl VehicleConfig {
    pub fn new(topology: Topology) -> Self {
        VehicleConfig {
            topology,
            strategy: topology.default_strategy().into(),
            cycle: "NEDC".into(),
            flexible_shaft: false,
            overrides: Vec::new(),
        }
    }

    /// The system: components with their parameters, and the connections.
    pub fn system(&self) -> System {
        use Value::*;
        let t = self.topology;
        let mut controller = vec![
            ("strategy", String(self.strategy.clone())),
            ("cycle", String(self.cycle.clone())),
            ("V_d", Real(t.displacement_l())),
        ];
        if t == Topology::Series {
            controller.extend([
                ("P_series", Real(SERIES_P)),
                ("omega_series", Real(0.0)),
                ("alpha_gen", Real(SERIES_ALPHA_GEN)),
                ("alpha", Real(SERIES_ALPHA)),
                ("k_gen", Real(SERIES_K_GEN)),
            ]);
        }
        let mut components = vec![
            comp("controller", "Controller", controller),
            comp("engine", "Engine", vec![("V_d", Real(t.displacement_l()))]),
            comp("driveline", "Driveline", {
                let mut p = vec![("topology", Integer(t.driveline_topology())), ("flexible_shaft", Boolean(self.flexible_shaft))];
                if t == Topology::Series {
                    // The series traction motor drives the whole speed range alone.
                    p.push(("G_em", Real(SERIES_G_EM)));
                }
                if t == Topology::Conventional {
                    // The reference car's engine is idling when the cycle starts (started before,
                    // warm): 800 rpm, the Controller's idle set point. There is no starter model.
                    p.push(("omega_ice_init", Real(CONVENTIONAL_OMEGA_ICE_INIT)));
                }
                p
            }),
        ];
        let mut c = vec![
            conn("controller", "S_ice", "engine", "S_ice"),
            conn("controller", "engine_on", "engine", "engine_on"),
            conn("engine", "T_ice", "driveline", "T_ice"),
            conn("controller", "S_brake", "driveline", "S_brake"),
            conn("controller", "clutch_ice", "driveline", "clutch_ice"),
            conn("driveline", "v_vehicle", "controller", "v_vehicle"),
            conn("driveline", "omega_ice", "controller", "omega_ice"),
            conn("driveline", "omega_wheel", "controller", "omega_wheel"),
            conn("driveline", "omega_final", "controller", "omega_final"),
            conn("engine", "P_ice", "controller", "P_ice"),
        ];
        match t {
            Topology::Series => c.push(conn("driveline", "omega_gen", "engine", "omega_ice")),
            _ => c.push(conn("driveline", "omega_ice", "engine", "omega_ice")),
        }
        if t == Topology::Parallel {
            c.push(conn("controller", "G_ice", "driveline", "G_ice"));
            c.push(conn("controller", "clutch_em", "driveline", "clutch_em"));
        }
        if t == Topology::Conventional {
            c.push(conn("controller", "gear", "driveline", "gear"));
        }
        if t.has_battery() {
            // The parallel EM keeps its 80 A limit, the battery's discharge limit. The series
            // traction EM is fed by the battery and the generator: its inverter may carry
            // SERIES_I_MOTOR_MAX, and the Controller keeps the battery's net current within its
            // limits (inputs u_batt and i_gen, the DC-bus limit of S_em).
            let em = if t == Topology::Series { vec![("I_motor_max", Real(SERIES_I_MOTOR_MAX))] } else { vec![] };
            components.push(comp("em", "ElectricMachine", em));
            components.push(comp("battery", "Battery", vec![]));
            c.extend([
                conn("controller", "S_em", "em", "S_em"),
                conn("battery", "u_terminal", "em", "u_batt"),
                conn("driveline", "omega_em", "em", "omega_em"),
                conn("em", "T_em", "driveline", "T_em"),
                conn("em", "i_batt", "battery", "i_batt"),
                conn("battery", "SOC", "controller", "SOC"),
                conn("battery", "i_discharge_available", "controller", "i_discharge_available"),
                conn("battery", "i_charge_available", "controller", "i_charge_available"),
                conn("driveline", "omega_em", "controller", "omega_em"),
            ]);
        }
        if t == Topology::Series {
            // The generator: the EM's equations with the ICE torque as load (thesis 2.3.5),
            // sized for the genset's operating point on the engine's optimal line (see
            // SERIES_K_GEN, SERIES_I_GEN_MAX).
            components.push(comp(
                "generator",
                "ElectricMachine",
                vec![("k_em", Real(SERIES_K_GEN)), ("I_generator_max", Real(SERIES_I_GEN_MAX))],
            ));
            c.extend([
                conn("controller", "S_gen", "generator", "S_em"),
                conn("battery", "u_terminal", "generator", "u_batt"),
                conn("driveline", "omega_gen", "generator", "omega_em"),
                conn("generator", "T_em", "driveline", "T_gen"),
                conn("generator", "i_batt", "battery", "i_aux"),
                conn("driveline", "omega_gen", "controller", "omega_gen"),
                conn("generator", "i_batt", "controller", "i_gen"),
                conn("battery", "u_terminal", "controller", "u_batt"),
            ]);
        }
        for (component, name, value) in &self.overrides {
            if let Some(cmp) = components.iter_mut().find(|c| &c.name == component) {
                cmp.parameters.retain(|(n, _)| n != name);
                cmp.parameters.push((name.clone(), value.clone()));
            }
        }
        System {
            name: format!("{}_{}", t.name(), self.strategy),
            components,
            connections: c,
            start_time: 0.0,
            stop_time: None,
        }
    }

    /// The variables recorded by default (what the summary and the plots need).
    pub fn record(&self) -> Vec<String> {
        let mut r: Vec<String> = [
            "controller.v_demand",
            "driveline.v_vehicle",
            "driveline.distance",
            "driveline.omega_ice",
            "driveline.shaft_torque",
            "driveline.omega_final",
            "driveline.omega_wheel",
            "engine.T_ice",
            "engine.P_ice",
            "engine.fuel_volume",
            "engine.m_dot_fuel",
            "engine.running",
            "controller.S_ice",
            "controller.S_brake",
            "controller.mode",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if self.topology.has_battery() {
            r.extend(
                ["battery.SOC", "battery.i_actual", "battery.u_terminal", "em.T_em", "em.p_mechanical", "em.p_electric", "em.E_electric", "controller.S_em"]
                    .iter()
                    .map(|s| s.to_string()),
            );
        }
        if self.topology == Topology::Series {
            r.extend(
                ["generator.p_electric", "generator.T_em", "generator.i_batt", "em.i_batt", "driveline.omega_gen", "controller.S_gen", "battery.limit_active"]
                    .iter()
                    .map(|s| s.to_string()),
            );
        }
        if self.topology == Topology::Parallel {
            r.push("controller.G_ice".into());
            if hev_physics::controller::Strategy::from_name(&self.strategy).is_ok_and(|s| s.uses_policy()) {
                // the online policy's split and its solve time (issue 5)
                r.extend(["controller.P_demand", "controller.P_ice_split", "controller.P_em_split", "controller.split_solve_time"].iter().map(|s| s.to_string()));
            }
        }
        if self.topology == Topology::Conventional {
            r.push("controller.gear".into());
        }
        r
    }
}

/// Parses `component.parameter=value` (value: a number, true/false, or text).
pub fn parse_override(s: &str) -> Result<(String, String, Value), String> {
    let (lhs, value) = s.split_once('=').ok_or_else(|| format!("'{s}': expected component.parameter=value"))?;
    let (component, name) = lhs.split_once('.').ok_or_else(|| format!("'{s}': expected component.parameter=value"))?;
    let v = if let Ok(i) = value.parse::<i32>() {
        // an Integer parameter accepts it; a Real one too (the master converts by type)
        Value::Integer(i)
    } else if let Ok(x) = value.parse::<f64>() {
        Value::Real(x)
    } else if value == "true" || value == "false" {
        Value::Boolean(value == "true")
    } else {
        Value::String(value.to_owned())
    };
    Ok((component.to_owned(), name.to_owned(), v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hev_model_description::{Causality, ModelDescription};
    use std::collections::HashMap;

    fn descriptions() -> HashMap<String, ModelDescription> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../modelDescription");
        ["Controller", "Engine", "ElectricMachine", "Battery", "Driveline"]
            .iter()
            .map(|n| (format!("resources/{n}.fmu"), ModelDescription::read(&dir.join(format!("{n}.xml"))).unwrap()))
            .collect()
    }

    /// Every connection, parameter and recorded variable of the three vehicles names a variable
    /// of the right causality and type in the model descriptions (the variables' one source).
    #[test]
    fn the_vehicles_are_wired_to_existing_variables() {
        let mds = descriptions();
        for t in Topology::ALL {
            let cfg = VehicleConfig::new(t);
            let sys = cfg.system();
            let md_of = |comp: &str| &mds[&sys.component(comp).unwrap_or_else(|| panic!("{comp}")).source];
            for c in &sys.connections {
                let from = md_of(&c.start_element).variable(&c.start_connector).unwrap_or_else(|| panic!("{t:?}: {}.{}", c.start_element, c.start_connector));
                let to = md_of(&c.end_element).variable(&c.end_connector).unwrap_or_else(|| panic!("{t:?}: {}.{}", c.end_element, c.end_connector));
                assert_eq!(from.causality, Causality::Output, "{t:?}: {}.{}", c.start_element, c.start_connector);
                assert_eq!(to.causality, Causality::Input, "{t:?}: {}.{}", c.end_element, c.end_connector);
                assert_eq!(from.var_type(), to.var_type(), "{t:?}: {c:?}");
            }
            // every input of every component is driven by exactly one connection, except the
            // ones a topology does not use (which keep their start values)
            for comp in &sys.components {
                for (name, _) in &comp.parameters {
                    let v = mds[&comp.source].variable(name).unwrap_or_else(|| panic!("{t:?}: {}.{name}", comp.name));
                    assert_eq!(v.causality, Causality::Parameter, "{t:?}: {}.{name}", comp.name);
                }
                let md = &mds[&comp.source];
                for v in md.variables().iter().filter(|v| v.causality == Causality::Input) {
                    let n = sys.connections.iter().filter(|c| c.end_element == comp.name && c.end_connector == v.name).count();
                    assert!(n <= 1, "{t:?}: {}.{} has {n} sources", comp.name, v.name);
                }
            }
            for r in cfg.record() {
                let (comp, var) = r.split_once('.').unwrap();
                assert!(md_of(comp).variable(var).is_some(), "{t:?}: record {r}");
            }
        }
    }

    #[test]
    fn overrides_parse_by_kind() {
        assert_eq!(parse_override("controller.v_em_limit=14.44").unwrap().2, Value::Real(14.44));
        assert_eq!(parse_override("driveline.topology=2").unwrap().2, Value::Integer(2));
        assert_eq!(parse_override("controller.shaft_damping=true").unwrap().2, Value::Boolean(true));
        assert_eq!(parse_override("controller.cycle=US06").unwrap().2, Value::String("US06".into()));
        assert!(parse_override("nonsense").is_err());
    }
}
