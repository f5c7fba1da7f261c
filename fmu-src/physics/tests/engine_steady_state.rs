//! The engine's steady operating points (hev_physics::engine; the module's own tests are in
//! engine.rs).
#![allow(clippy::unwrap_used)]

use hev_physics::engine::{EngineParameters, steady_state};

/// A steady operating point reports the accelerator signal it was computed for, clamped to
/// [0, 1] as the throttle is.
#[test]
fn a_steady_state_reports_its_accelerator_signal() {
    let p = EngineParameters::default();
    for s in [0.05, 0.37, 1.0] {
        assert_eq!(steady_state(&p, 250.0, s).s_ice, s);
    }
    assert_eq!(steady_state(&p, 250.0, 1.5).s_ice, 1.0);
    assert_eq!(steady_state(&p, 250.0, -0.2).s_ice, 0.0);
    // a wider throttle gives more torque at the same speed
    assert!(steady_state(&p, 250.0, 0.6).torque > steady_state(&p, 250.0, 0.3).torque);
}
