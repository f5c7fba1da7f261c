//! A mass on a linear spring and a viscous damper, m a = F - k x - d v, as an FMU.
use fmi_glue::{Log, Model, ModelError, ModelInfo, decl::Real};

fmi_glue::model! {
    /// A mass-spring-damper: m dv/dt = F - k x - d v, dx/dt = v; x(0) = x0, v(0) = v0.
    MassSpringDamper { events: "none", experiment: (0.0, 10.0, 0.01) }
    /// Mass
    m: Real::parameter(1.0).unit("kg").range(1e-6, 1e6);
    /// Spring stiffness
    k: Real::parameter(4.0).unit("N/m").range(0.0, 1e9);
    /// Damping coefficient
    d: Real::parameter(0.4).unit("N.s/m").range(0.0, 1e9);
    /// Initial position
    x0: Real::parameter(0.1).unit("m").range(-1e6, 1e6);
    /// Initial velocity
    v0: Real::parameter(0.0).unit("m/s").range(-1e6, 1e6);
    /// External force on the mass, held over each step
    F: Real::input(0.0).unit("N");
    /// Position
    x: Real::output().unit("m").depends(&[]);
    /// Velocity
    v: Real::output().unit("m/s").depends(&[]);
    /// Acceleration, (F - k x - d v) / m
    a: Real::output().unit("m/s2").depends(&[F]);
}

/// The variables, indexed by value reference: m, k, d, x0, v0, F, x, v, a.
#[derive(Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct MassSpringDamper([f64; 9]);

impl MassSpringDamper {
    /// The derivatives (dx/dt, dv/dt) at (x, v) with the force held.
    fn rate(&self, x: f64, v: f64) -> (f64, f64) {
        let [m, k, d, _, _, f, ..] = self.0;
        (v, (f - k * x - d * v) / m)
    }
}

impl Model for MassSpringDamper {
    const INFO: &'static ModelInfo = &MODEL_INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(Self::default())
    }
    fn get_real(&self, vr: u32) -> Option<f64> {
        self.0.get(vr as usize).copied()
    }
    fn set_real(&mut self, vr: u32, value: f64) -> bool {
        self.0.get_mut(vr as usize).map(|v| *v = value).is_some()
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.0[6] = self.0[3];
        self.0[7] = self.0[4];
        self.update_outputs()
    }
    fn update_outputs(&mut self) -> Result<(), ModelError> {
        self.0[8] = self.rate(self.0[6], self.0[7]).1;
        Ok(())
    }
    /// Classical Runge-Kutta (RK4) in equal sub-steps short against the period sqrt(m/k)
    /// and the damping time m/d, so that the error stays far below 1e-9 of the amplitude.
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        let [m, k, d, ..] = self.0;
        let fastest = (k / m).sqrt().max(d / m);
        let n = (h / 1e-3).max(h * fastest / 2e-3).ceil();
        if n > 1e7 {
            return Err(ModelError::Discard(format!(
                "a step of {h} s takes {n} RK4 sub-steps: take shorter steps"
            )));
        }
        let dt = h / n;
        let (mut x, mut v) = (self.0[6], self.0[7]);
        for _ in 0..n as u64 {
            let (k1x, k1v) = self.rate(x, v);
            let (k2x, k2v) = self.rate(x + dt / 2.0 * k1x, v + dt / 2.0 * k1v);
            let (k3x, k3v) = self.rate(x + dt / 2.0 * k2x, v + dt / 2.0 * k2v);
            let (k4x, k4v) = self.rate(x + dt * k3x, v + dt * k3v);
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        (self.0[6], self.0[7]) = (x, v);
        self.update_outputs()
    }
}

fmi_glue::export_fmu!(MassSpringDamper);
