//! The engine in steady state (`m_at = m_ac`, λ = 1, the fuel puddle in equilibrium): the
//! manifold pressure, the operating point at a speed and accelerator signal or torque, the map
//! (thesis Fig. 4.1) and its CSV writer.

use super::parameters::{EngineParameters, EngineTerms, bmep_with};
use super::{N_R, rpm, to_rpm};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::io::Write;

/// The manifold pressure where m_at = m_ac \[Pa\], for a throttle area and a speed. m_at − m_ac
/// decreases strictly in p_im from m_at(0) >= 0 to −m_ac(p_amb) <= 0: bisection on
/// [0, p_amb] refined by Newton. With no pumping (standstill) the manifold is at p_amb.
pub fn steady_pressure(p: &EngineParameters, area: f64, omega: f64) -> f64 {
    let c_ac = p.c_ac(omega);
    if c_ac <= 0.0 {
        return p.p_amb;
    }
    let t = p.terms();
    let (mut lo, mut hi) = (0.0, p.p_amb);
    let mut y = 0.5 * p.p_amb;
    for _ in 0..200 {
        let (m_at, dm_at) = t.m_at(area, y);
        let r = m_at - c_ac * y;
        if r > 0.0 {
            lo = y;
        } else {
            hi = y;
        }
        let d = dm_at - c_ac;
        let mut next = if d < 0.0 { y - r / d } else { 0.5 * (lo + hi) };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - y).abs() <= 1e-9 * p.p_amb || hi - lo <= 1e-9 * p.p_amb {
            return next;
        }
        y = next;
    }
    y
}

/// A steady operating point of the engine (λ = 1, m_at = m_ac, puddle in equilibrium).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    pub omega: f64,
    pub s_ice: f64,
    pub p_im: f64,
    /// Air flow, m_at = m_ac [kg/s].
    pub m_air: f64,
    pub torque: f64,
    pub power: f64,
    pub bmep: f64,
    /// Fuel flow m_fc = m_fi = m_ac / AF_s [kg/s].
    pub fuel: f64,
    /// Fuel volume flow [m³/s].
    pub fuel_volume: f64,
    /// Brake efficiency P / (fuel q_HV), 0 where P <= 0.
    pub eta_brake: f64,
}

impl OperatingPoint {
    /// Brake specific fuel consumption [g/kWh] (infinite where P <= 0).
    pub fn bsfc_g_per_kwh(&self) -> f64 {
        if self.power > 0.0 { self.fuel / self.power * 3.6e9 } else { f64::INFINITY }
    }
}

/// The steady operating point at a speed [rad/s] and manifold pressure, with the accelerator
/// signal that holds it (NaN if none in [0, 1] does). Explicit: no iteration.
fn point_at_pressure(p: &EngineParameters, t: &EngineTerms, omega: f64, p_im: f64) -> OperatingPoint {
    let m_air = p.m_ac(omega, p_im);
    let fuel = m_air / p.af_s;
    let n = omega / (2.0 * PI);
    let w_ig = if n > 0.0 { fuel * N_R / n * p.q_hv * t.eta_ig } else { 0.0 };
    let b = bmep_with(p, t, w_ig, p_im, omega);
    let torque = p.torque_from_bmep(b);
    let power = torque * omega;
    // The accelerator signal: the area that passes m_air at this pressure ratio.
    let (psi, _) = t.psi(p_im / p.p_amb);
    let c = p.p_amb / (p.r_air * p.t_amb).sqrt();
    let a_max = p.a_th_max();
    let leak = p.a_leak_rel * a_max;
    let s_ice = if psi > 0.0 { (m_air / (c * psi) - leak) / (a_max - leak) } else { f64::NAN };
    OperatingPoint {
        omega,
        s_ice,
        p_im,
        m_air,
        torque,
        power,
        bmep: b,
        fuel,
        fuel_volume: fuel / p.rho_fuel,
        eta_brake: if power > 0.0 && fuel > 0.0 { power / (fuel * p.q_hv) } else { 0.0 },
    }
}

/// The steady state of the engine (running, λ = 1) at a speed [rad/s] and accelerator signal.
pub fn steady_state(p: &EngineParameters, omega: f64, s_ice: f64) -> OperatingPoint {
    let s = s_ice.clamp(0.0, 1.0);
    let p_im = steady_pressure(p, p.throttle_area(s), omega);
    OperatingPoint { s_ice: s, ..point_at_pressure(p, &p.terms(), omega, p_im) }
}

/// The steady operating point delivering `torque` at `omega` (running, λ = 1), if an
/// accelerator signal in [0, `s_max`] reaches it. Closed form: at a fixed speed the torque is
/// affine in p_im (eqs. 2.4, 2.8–2.13 with m_fc = m_ac / AF_s), and the throttle area follows
/// from m_at = m_ac.
pub fn steady_state_for_torque(p: &EngineParameters, omega: f64, torque: f64, s_max: f64) -> Option<OperatingPoint> {
    if omega.is_nan() || omega <= 0.0 {
        return None;
    }
    let terms = p.terms();
    let t0 = point_at_pressure(p, &terms, omega, 0.0).torque;
    let t1 = point_at_pressure(p, &terms, omega, p.p_amb).torque;
    if t1.is_nan() || t0.is_nan() || t1 <= t0 {
        return None;
    }
    let p_im = p.p_amb * (torque - t0) / (t1 - t0);
    if !(p_im > 0.0 && p_im < p.p_amb) {
        return None;
    }
    let op = point_at_pressure(p, &terms, omega, p_im);
    (op.s_ice.is_finite() && op.s_ice >= 0.0 && op.s_ice <= s_max.min(1.0)).then_some(op)
}

/// The steady-state map over a grid of speeds [rad/s] × accelerator signals (row-major:
/// all accelerator values of the first speed, then the next speed).
pub fn engine_map(p: &EngineParameters, omegas: &[f64], s_values: &[f64]) -> Vec<OperatingPoint> {
    omegas.iter().flat_map(|&w| s_values.iter().map(move |&s| steady_state(p, w, s))).collect()
}

/// The full-load (S_ice = 1) torque curve at the given speeds.
pub fn full_load_curve(p: &EngineParameters, omegas: &[f64]) -> Vec<OperatingPoint> {
    omegas.iter().map(|&w| steady_state(p, w, 1.0)).collect()
}

/// `n` equally spaced values from `a` to `b` inclusive.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![a],
        _ => (0..n).map(|k| a + (b - a) * k as f64 / (n - 1) as f64).collect(),
    }
}
/// The speed grid of the default map: 1000 … 6000 rpm in 250 rpm steps.
pub fn default_map_speeds() -> Vec<f64> {
    linspace(1000.0, 6000.0, 21).into_iter().map(rpm).collect()
}

pub(super) const POINT_HEADER: &str =
    "speed_rpm,omega_rad_s,S_ice,p_im_Pa,m_air_kg_s,torque_Nm,power_W,bmep_Pa,fuel_kg_s,fuel_l_s,bsfc_g_kWh,eta_brake";

pub(super) fn write_point(w: &mut dyn Write, op: &OperatingPoint) -> std::io::Result<()> {
    let bsfc = op.bsfc_g_per_kwh();
    let bsfc = if bsfc.is_finite() { format!("{bsfc:.3}") } else { String::new() };
    write!(
        w,
        "{:.3},{:.6},{:.6},{:.3},{:.6e},{:.6},{:.3},{:.3},{:.6e},{:.6e},{},{:.6}",
        to_rpm(op.omega),
        op.omega,
        op.s_ice,
        op.p_im,
        op.m_air,
        op.torque,
        op.power,
        op.bmep,
        op.fuel,
        op.fuel_volume * 1e3,
        bsfc,
        op.eta_brake
    )
}

/// Writes operating points (a map or a full-load curve) as CSV with a header line.
pub fn write_map_csv(w: &mut dyn Write, points: &[OperatingPoint]) -> std::io::Result<()> {
    writeln!(w, "{POINT_HEADER}")?;
    for op in points {
        write_point(w, op)?;
        writeln!(w)?;
    }
    Ok(())
}
