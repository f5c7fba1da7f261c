//! The start values `hev export-ssp` writes for a master that exchanges nothing during
//! initialization (fmpy.ssp): each connected input's value after our initialization, with the
//! input's own type. Needs the FMUs built (`cargo run --release -p build-fmu`).

#![allow(clippy::unwrap_used)] // tests may unwrap

use cosim::master::{Loaded, initial_inputs};
use cosim::ssp::Value;
use hev_master::vehicle::{Topology, VehicleConfig};
use std::path::{Path, PathBuf};

/// The reference car at the start: its gearbox in first (Integer), its engine on (Boolean),
/// idling at the Controller's set point through a locked clutch (Integer state 2 of the
/// Driveline's clutch, the engine speed a Real).
#[test]
fn the_exported_start_values_keep_each_inputs_type() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu");
    let system = VehicleConfig::new(Topology::Conventional).system();
    let paths: Vec<PathBuf> = system.components.iter().map(|c| dir.join(Path::new(&c.source).file_name().unwrap())).collect();
    let loaded = Loaded::open(&paths).unwrap();
    let values = initial_inputs(&system, &loaded).unwrap();
    let get = |name: &str| values.iter().find(|(n, _)| n == name).map(|(_, v)| v.clone()).unwrap_or_else(|| panic!("{name} missing"));
    assert_eq!(get("driveline.gear"), Value::Integer(1));
    assert_eq!(get("engine.engine_on"), Value::Boolean(true));
    assert!(matches!(get("controller.clutch_ice_state"), Value::Integer(_)), "{:?}", get("controller.clutch_ice_state"));
    let Value::Real(w) = get("engine.omega_ice") else { panic!("engine.omega_ice is not a Real") };
    let idle = hev_physics::controller::ControllerParameters::default().omega_idle;
    assert!((w - idle).abs() < 1e-9 * idle, "{w} rad/s against the idle speed {idle}");
}
