//! Benchmark only: a one-state integrator FMU, dx/dt = u, on the project's FMI glue. The
//! smallest model there is, so that what a step costs through FMI is the glue's (and the
//! importer's) cost. Not one of the vehicle's FMUs: build-fmu does not package it;
//! `tests/bench/glue.py` builds and zips it for its measurement.

use fmi_glue::{Log, Model, ModelError, ModelInfo};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod variables;
pub use variables::{MODEL, MODEL_INFO, vr};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Integrator {
    pub x0: f64,
    pub u: f64,
    pub x: f64,
}

impl Integrator {
    /// The model's step in plain Rust: exact for u held over the step.
    #[inline]
    pub fn step(&mut self, h: f64) {
        self.x += self.u * h;
    }
}

impl Model for Integrator {
    const INFO: &'static ModelInfo = &MODEL_INFO;

    fn new(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(Integrator { x0: 0.0, u: 0.0, x: 0.0 })
    }

    fn get_real(&self, r: u32) -> Option<f64> {
        Some(match r {
            vr::x0 => self.x0,
            vr::u => self.u,
            vr::x => self.x,
            _ => return None,
        })
    }

    fn set_real(&mut self, r: u32, v: f64) -> bool {
        match r {
            vr::x0 => self.x0 = v,
            vr::u => self.u = v,
            _ => return false,
        }
        true
    }

    fn initialize(&mut self, _start_time: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.x = self.x0;
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64, _log: &mut dyn Log) -> Result<(), ModelError> {
        self.step(step);
        Ok(())
    }
}

fmi_glue::export_fmu!(Integrator);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_and_model_description_agree() {
        assert_eq!(fmi_glue::conformance::check_model::<Integrator>(None), Vec::<String>::new());
    }

    /// x(t) = x0 + u t for u held: the exact solution, to rounding.
    #[test]
    fn integrates_a_constant_rate_exactly() {
        let mut m = Integrator { x0: 2.0, u: 0.5, x: 2.0 };
        for _ in 0..1000 {
            m.step(0.001);
        }
        assert!((m.x - 2.5).abs() < 1e-12);
    }
}
