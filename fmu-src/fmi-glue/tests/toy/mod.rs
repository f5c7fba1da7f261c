//! The toy model of the glue's tests (glue.rs for FMI 2.0, glue3.rs for FMI 3.0).
#![allow(dead_code, clippy::panic)]

use fmi_glue::*;
use serde::{Deserialize, Serialize};

fmi_glue::model! {
    /// A toy model for the glue's tests.
    Toy { events: "none", experiment: (0.0, 1.0, 0.1) }
    /// gain of the integrator
    k: decl::Real::parameter(1.0).range(0.0, 10.0);
    /// gain of the feedthrough
    g: decl::Real::parameter(2.0).tunable();
    /// input
    u: decl::Real::input(0.0);
    /// integral of k u
    x: decl::Real::output().depends(&[]);
    /// g u
    y: decl::Real::output().depends(&[u]);
    /// x > 0
    positive: decl::Boolean::output().depends(&[]);
    /// x does not integrate while true
    hold: decl::Boolean::input(false);
}

pub const K: u32 = vr::k;
pub const G: u32 = vr::g;
pub const U: u32 = vr::u;
pub const XS: u32 = vr::x;
pub const Y: u32 = vr::y;
pub const POS: u32 = vr::positive;
pub const HOLD: u32 = vr::hold;
pub static INFO: &ModelInfo = &MODEL_INFO;
pub const VARS: &[VariableInfo; 7] = match MODEL.variables.as_array() {
    Some(a) => a,
    None => panic!("seven variables"),
};

/// dx/dt = k u, y = g u. u = 13 panics, u = -1 discards, x > 100 terminates.
#[derive(Clone, Serialize, Deserialize)]
pub struct Toy {
    pub k: f64,
    pub g: f64,
    pub u: f64,
    pub x: f64,
    /// y = g u, computed when the glue brings the outputs up to date (as the FMUs' outputs
    /// are), so that a get after a set shows whether the glue asked for it
    pub y: f64,
    /// x does not integrate while held
    pub hold: bool,
}

impl Model for Toy {
    const INFO: &'static ModelInfo = INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(Toy { k: f64::NAN, g: f64::NAN, u: f64::NAN, x: 0.0, y: f64::NAN, hold: false })
    }
    fn get_real(&self, vr: u32) -> Option<f64> {
        Some(match vr {
            K => self.k,
            G => self.g,
            U => self.u,
            XS => self.x,
            Y => self.y,
            _ => return None,
        })
    }
    fn set_real(&mut self, vr: u32, v: f64) -> bool {
        match vr {
            K => self.k = v,
            G => self.g = v,
            U => self.u = v,
            _ => return false,
        }
        true
    }
    fn get_boolean(&self, vr: u32) -> Option<bool> {
        match vr {
            POS => Some(self.x > 0.0),
            HOLD => Some(self.hold),
            _ => None,
        }
    }
    fn set_boolean(&mut self, vr: u32, v: bool) -> bool {
        if vr != HOLD {
            return false;
        }
        self.hold = v;
        true
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.x = 0.0;
        self.y = self.g * self.u;
        Ok(())
    }
    fn update_outputs(&mut self) -> Result<(), ModelError> {
        self.y = self.g * self.u;
        Ok(())
    }
    #[allow(clippy::panic)]
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        if self.u == 13.0 {
            panic!("unlucky input");
        }
        if self.u == -1.0 {
            return Err(ModelError::Discard("u = -1 is refused".into()));
        }
        let next = if self.hold { self.x } else { self.x + self.k * self.u * h };
        if next > 100.0 {
            return Err(ModelError::Terminate("x would pass 100".into()));
        }
        self.x = next;
        Ok(())
    }
}
