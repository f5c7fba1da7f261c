//! A discrete PI controller with limits and anti-windup, sampled at the communication points.
use fmi_glue::decl::{Boolean, Integer, Real};
use fmi_glue::{Log, Model, ModelError, ModelInfo};
use serde::{Deserialize, Serialize};

fmi_glue::model! {
    /// A discrete PI controller: e = r - y, u = clamp(Kp e + I, u_min, u_max), I += Ki h e
    /// at each step of length h, except while u is at a limit and e drives it further out
    /// (conditional integration, the anti-windup).
    PiController { events: "none", experiment: (0.0, 10.0, 0.1) }
    /// Proportional gain
    Kp: Real::parameter(0.5).unit("1").range(0.0, 1e6);
    /// Integral gain
    Ki: Real::parameter(1.0).unit("1/s").range(0.0, 1e6);
    /// Lower limit of the control output
    u_min: Real::parameter(-1.0).unit("1").range(-1e9, 1e9);
    /// Upper limit of the control output
    u_max: Real::parameter(1.0).unit("1").range(-1e9, 1e9);
    /// Setpoint
    r: Real::input(0.0).unit("1");
    /// Measurement
    y: Real::input(0.0).unit("1");
    /// Mode: 0 off (u = 0), 1 proportional only, 2 PI; I is reset to 0 outside mode 2
    mode: Integer::input(2).range(0, 2);
    /// While false, u holds its last value and I is frozen
    enable: Boolean::input(true);
    /// Control output
    u: Real::output().unit("1").discrete().depends(&[r, y, mode, enable]);
    /// Integral part of the control output
    I: Real::local().unit("1").discrete();
}

#[derive(Clone, Serialize, Deserialize)]
pub struct PiController {
    /// Kp, Ki, u_min, u_max, r, y, (unused), (unused), u, I: indexed by value reference
    real: [f64; 10],
    mode: i32,
    enable: bool,
}

impl PiController {
    fn error(&self) -> f64 {
        self.real[vr::r as usize] - self.real[vr::y as usize]
    }
    /// The unlimited control output Kp e (+ I in mode 2).
    fn unlimited(&self) -> f64 {
        let p = self.real[vr::Kp as usize] * self.error();
        match self.mode {
            2 => p + self.real[vr::I as usize],
            1 => p,
            _ => 0.0,
        }
    }
}

impl Model for PiController {
    const INFO: &'static ModelInfo = &MODEL_INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(PiController {
            real: [0.0; 10],
            mode: 2,
            enable: true,
        })
    }
    fn get_real(&self, vr: u32) -> Option<f64> {
        self.real.get(vr as usize).copied()
    }
    fn set_real(&mut self, vr: u32, value: f64) -> bool {
        self.real.get_mut(vr as usize).map(|v| *v = value).is_some()
    }
    fn get_integer(&self, vr: u32) -> Option<i32> {
        (vr == vr::mode).then_some(self.mode)
    }
    fn set_integer(&mut self, vr: u32, value: i32) -> bool {
        (vr == vr::mode).then(|| self.mode = value).is_some()
    }
    fn get_boolean(&self, vr: u32) -> Option<bool> {
        (vr == vr::enable).then_some(self.enable)
    }
    fn set_boolean(&mut self, vr: u32, value: bool) -> bool {
        (vr == vr::enable).then(|| self.enable = value).is_some()
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        let [_, _, lo, hi, ..] = self.real;
        if lo > hi {
            return Err(ModelError::Error(format!(
                "u_min = {lo} is greater than u_max = {hi}"
            )));
        }
        self.real[vr::I as usize] = 0.0;
        self.update_outputs()
    }
    fn update_outputs(&mut self) -> Result<(), ModelError> {
        if self.enable {
            let [_, _, lo, hi, ..] = self.real;
            self.real[vr::u as usize] = self.unlimited().clamp(lo, hi);
        }
        Ok(())
    }
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        let [_, ki, lo, hi, ..] = self.real;
        let (e, v) = (self.error(), self.unlimited());
        if self.enable && self.mode != 2 {
            self.real[vr::I as usize] = 0.0;
        } else if self.enable && !(v >= hi && e > 0.0 || v <= lo && e < 0.0) {
            self.real[vr::I as usize] += ki * h * e;
        }
        self.update_outputs()
    }
}

fmi_glue::export_fmu!(PiController);
