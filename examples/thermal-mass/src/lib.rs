//! A first-order thermal mass, C dT/dt = Q_in - G (T - T_amb), as an FMU.
use fmi_glue::{Log, Model, ModelError, ModelInfo, decl::Real};

fmi_glue::model! {
    /// A first-order thermal mass: C dT/dt = Q_in - G (T - T_amb), T(0) = T_amb.
    ThermalMass { events: "none", experiment: (0.0, 3600.0, 10.0) }
    /// Heat capacity
    C: Real::parameter(50_000.0).unit("J/K").range(1.0, 1e9);
    /// Thermal conductance to the ambient
    G: Real::parameter(25.0).unit("W/K").range(1e-6, 1e6);
    /// Ambient temperature
    T_amb: Real::parameter(293.15).unit("K").range(0.0, 1e4);
    /// Heat flow into the mass
    Q_in: Real::input(0.0).unit("W");
    /// Temperature of the mass
    T: Real::output().unit("K").depends(&[]);
}

#[derive(Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ThermalMass([f64; 5]); // C, G, T_amb, Q_in, T: indexed by value reference

impl Model for ThermalMass {
    const INFO: &'static ModelInfo = &MODEL_INFO;
    fn new(_: Option<&std::path::Path>) -> Result<Self, String> {
        Ok(Self::default())
    }
    fn get_real(&self, vr: u32) -> Option<f64> {
        self.0.get(vr as usize).copied()
    }
    fn set_real(&mut self, vr: u32, x: f64) -> bool {
        self.0.get_mut(vr as usize).map(|v| *v = x).is_some()
    }
    fn initialize(&mut self, _: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        self.0[4] = self.0[2];
        Ok(())
    }
    /// The exact solution over the step, Q_in held: T relaxes to T_amb + Q_in/G with C/G.
    fn do_step(&mut self, _: f64, h: f64, _: &mut dyn Log) -> Result<(), ModelError> {
        let [c, g, t_amb, q, t] = self.0;
        self.0[4] = t_amb + q / g + (t - t_amb - q / g) * (-h * g / c).exp();
        Ok(())
    }
}

fmi_glue::export_fmu!(ThermalMass);
