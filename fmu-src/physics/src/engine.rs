//! The internal combustion engine (thesis section 2.3.2, eqs. 2.4–2.13): a mean value engine
//! model (after Eriksson & Nielsen, the thesis's reference [4]) of a naturally aspirated,
//! port-injected four-stroke spark-ignition engine.
//!
//! - Intake manifold: isothermal filling and emptying (eq. 2.5) between the air flow past the
//!   throttle, `m_at`, and the air flow into the cylinders, `m_ac` (eq. 2.4).
//! - Throttle: the isentropic compressible flow of a restriction (Eriksson & Nielsen, *Modeling
//!   and Control of Engines and Drivelines*, Wiley 2014, ch. 7): `m_at = p_amb / sqrt(R T_amb)
//!   · A_th(S_ice) · Ψ(p_im / p_amb)`, with the flow function linearised close to Π = 1 (their
//!   `Π_li`) so that it stays Lipschitz. The effective area grows linearly with the
//!   accelerator signal from a leakage area (idle air) at `S_ice = 0` to `A_th_max`.
//! - Fuel: wall wetting (eq. 2.6, Aquino's fuel puddle) and the injection of eq. 2.7 with a
//!   closed λ loop: `λ_reg` is the state of an integral controller on a measured λ (a
//!   first-order λ sensor), so a fast change of the air flow shows the λ excursion of the film.
//! - Torque: indicated gross work (2.10), pumping work (2.9) and friction work with the FMEP
//!   model (2.11, 2.12). Eqs. 2.8 and 2.13 with 2.9–2.12 are linear in BMEP, which is solved in
//!   closed form ([`bmep`]).
//! - Starter: a 12 V pinion starter through its overrunning (Bendix) clutch, with the linear
//!   torque–speed characteristic of a DC starter referred to the crankshaft
//!   ([`EngineParameters::starter_torque`]); the thesis has no engine start, so this is an
//!   extension (issue 9), kept apart from the engine's own torque, fuel and work.
//!
//! The same equations in steady state (`m_at = m_ac`, λ = 1, no film transient) give the
//! engine map and the fuel-optimal operating line (thesis Figs. 4.1–4.2): [`steady_state`],
//! [`steady_state_for_torque`], [`engine_map`], [`optimal_operating_line`] and the CSV writers.
//!
//! Units are SI throughout (m³, Pa, K, kg/s, rad/s); `N` is the engine speed in revolutions
//! per second (the thesis's N in eq. 2.4 and 2.10).

use crate::table::Table1D;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::io::Write;

/// Revolutions per cycle, n_r (four-stroke).
pub const N_R: f64 = 2.0;
/// The largest internal integration sub-step [s] of [`Engine::step`].
pub const MAX_SUBSTEP: f64 = 1e-3;
/// Below this pressure ratio's distance from 1 (Π > `PI_LI`) the throttle flow function is
/// linear in Π (Eriksson & Nielsen's `Π_li`), so that dΨ/dΠ stays finite at Π = 1.
pub const PI_LI: f64 = 0.99;
/// The λ reported when (almost) no fuel reaches the cylinders: the lean end of a wide-band
/// λ sensor.
pub const LAMBDA_REPORT_MAX: f64 = 10.0;
/// Limits of the λ correction factor λ_reg (anti-windup of the integral controller).
pub const LAMBDA_REG_MIN: f64 = 0.5;
pub const LAMBDA_REG_MAX: f64 = 2.0;

/// Default stall torque of the starter at the crankshaft per litre of displacement [N·m/L]
/// (see the Engine FMU's documentation for the sizing).
pub const STARTER_TORQUE_PER_LITRE: f64 = 20.0;
/// Default free speed of the starter at the crankshaft [rad/s] (1400 rpm).
pub const STARTER_FREE_SPEED: f64 = 1400.0 * PI / 30.0;

/// rpm to rad/s.
pub fn rpm(n: f64) -> f64 {
    n * PI / 30.0
}

/// rad/s to rpm.
pub fn to_rpm(omega: f64) -> f64 {
    omega * 30.0 / PI
}

/// Engine parameters (SI units). Defaults: the 1.15 L engine of the thesis's hybrids; see the
/// Engine FMU's model description and documentation for each source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineParameters {
    /// Displacement V_d [m³] (eq. 2.4, 2.9, 2.11, 2.13).
    pub v_d: f64,
    /// Number of cylinders (bore and stroke follow from V_d, this and `bore_stroke_ratio`).
    pub n_cyl: u32,
    /// Bore / stroke [-].
    pub bore_stroke_ratio: f64,
    /// Compression ratio r_c (eq. 2.10).
    pub r_c: f64,
    /// η_ig,ch (eq. 2.10).
    pub eta_ig_ch: f64,
    /// In-cylinder specific heat ratio γ (eq. 2.10).
    pub gamma_cyl: f64,
    /// Fuel heating value q_HV [J/kg].
    pub q_hv: f64,
    /// Stoichiometric air/fuel ratio AF_s (eq. 2.7).
    pub af_s: f64,
    /// Fuel density [kg/m³].
    pub rho_fuel: f64,
    /// Intake manifold volume relative to the displacement, V_i / V_d.
    pub v_i_rel: f64,
    /// Intake manifold temperature T_i [K] (isothermal, eq. 2.4, 2.5).
    pub t_im: f64,
    /// Ambient pressure and temperature upstream of the throttle [Pa], [K].
    pub p_amb: f64,
    pub t_amb: f64,
    /// Exhaust manifold pressure p_em [Pa] (eq. 2.9).
    pub p_em: f64,
    /// Gas constant of air R [J/(kg·K)].
    pub r_air: f64,
    /// Specific heat ratio of the air through the throttle.
    pub gamma_air: f64,
    /// Effective (discharge coefficient × geometric) throttle area at full opening per
    /// displacement, A_th_max / V_d [m²/m³].
    pub a_th_per_vd: f64,
    /// Leakage (idle air) area at S_ice = 0, relative to A_th_max.
    pub a_leak_rel: f64,
    /// Volumetric efficiency η_vol(N) = eta_vol_max − eta_vol_drop ((ω − ω_vol_peak)/ω_vol_peak)².
    pub eta_vol_max: f64,
    pub omega_vol_peak: f64,
    pub eta_vol_drop: f64,
    /// Fraction of the injected fuel deposited on the wall, χ (eq. 2.6).
    pub chi: f64,
    /// Fuel puddle evaporation time constant τ_fp [s] (eq. 2.6).
    pub tau_fp: f64,
    /// Integral gain of the λ controller, dλ_reg/dt = k_lambda (λ_measured − 1) [1/s].
    pub k_lambda: f64,
    /// Time constant of the λ sensor [s].
    pub tau_lambda_sensor: f64,
    /// ξ_aux and Π_bl of the FMEP model (eq. 2.12).
    pub xi_aux: f64,
    pub pi_bl: f64,
    /// Below this speed the engine cannot run (no combustion, no injection) [rad/s].
    pub omega_min: f64,
    /// Below this speed the drag torque of a non-running engine fades linearly to 0 at
    /// standstill [rad/s].
    pub omega_drag_ramp: f64,
    /// Stall torque of the starter at the crankshaft per displacement [N·m/m³] (the starter is
    /// sized with the engine: its drag scales with V_d).
    pub t_starter_per_vd: f64,
    /// Free (no-load) speed of the starter referred to the crankshaft [rad/s]; above it the
    /// overrunning clutch lets the crankshaft run away from the pinion.
    pub omega_starter_free: f64,
}

impl Default for EngineParameters {
    fn default() -> Self {
        EngineParameters {
            v_d: 1.15e-3,
            n_cyl: 4,
            bore_stroke_ratio: 0.885,
            r_c: 13.0,
            eta_ig_ch: 0.677,
            gamma_cyl: 1.3,
            q_hv: 44.0e6,
            af_s: 14.7,
            rho_fuel: 740.0,
            v_i_rel: 1.2,
            t_im: 300.0,
            p_amb: 101_325.0,
            t_amb: 298.15,
            p_em: 101_325.0,
            r_air: 287.0,
            gamma_air: 1.4,
            a_th_per_vd: 0.8, // 8 cm² per litre
            a_leak_rel: 0.0045,
            eta_vol_max: 0.92,
            omega_vol_peak: rpm(4000.0),
            eta_vol_drop: 0.16,
            chi: 0.3,
            tau_fp: 0.25,
            k_lambda: 2.0,
            tau_lambda_sensor: 0.1,
            xi_aux: 1.0,
            pi_bl: 1.0,
            omega_min: rpm(500.0),
            omega_drag_ramp: rpm(100.0),
            t_starter_per_vd: STARTER_TORQUE_PER_LITRE * 1e3,
            omega_starter_free: STARTER_FREE_SPEED,
        }
    }
}

impl EngineParameters {
    /// The defaults with another displacement (e.g. 2.3e-3 m³ for the conventional reference
    /// car): bore, stroke, manifold volume and throttle area scale with it by their rules.
    pub fn with_displacement(v_d: f64) -> Self {
        EngineParameters { v_d, ..EngineParameters::default() }
    }

    /// Bore B [m]: V_d / n_cyl = π B² S / 4 with S = B / (bore/stroke).
    pub fn bore(&self) -> f64 {
        (4.0 * self.bore_stroke_ratio * self.v_d / (PI * f64::from(self.n_cyl))).cbrt()
    }

    /// Stroke S [m].
    pub fn stroke(&self) -> f64 {
        self.bore() / self.bore_stroke_ratio
    }

    /// Intake manifold volume V_i [m³].
    pub fn v_i(&self) -> f64 {
        self.v_i_rel * self.v_d
    }

    /// Stall torque of the starter at the crankshaft [N·m]: `t_starter_per_vd · V_d`.
    pub fn starter_stall_torque(&self) -> f64 {
        self.t_starter_per_vd * self.v_d
    }

    /// Is the starter cranking: switched on and its overrunning clutch engaged, i.e. the
    /// crankshaft below the starter's free speed (a negative speed counts as standstill)?
    pub fn starter_cranking(&self, omega: f64, starter: bool) -> bool {
        starter && omega.max(0.0) < self.omega_starter_free
    }

    /// The starter's torque at the crankshaft [N·m]: the linear characteristic of a DC
    /// starter motor (the thesis's DC machine, eqs. 2.14–2.15, in steady state at a fixed
    /// voltage: the torque is proportional to the armature current, which falls linearly with
    /// the back EMF, i.e. the speed) through its fixed pinion/ring-gear ratio,
    /// `T = T_stall (1 − ω/ω_free)` while cranking; 0 at and above the free speed (the
    /// overrunning clutch transmits no negative torque) and when the starter is off.
    pub fn starter_torque(&self, omega: f64, starter: bool) -> f64 {
        if !self.starter_cranking(omega, starter) {
            return 0.0;
        }
        (self.starter_stall_torque() * (1.0 - omega.max(0.0) / self.omega_starter_free)).max(0.0)
    }

    /// Effective throttle area at full opening [m²].
    pub fn a_th_max(&self) -> f64 {
        self.a_th_per_vd * self.v_d
    }

    /// Checks that every parameter is finite and physical; the message names the parameter.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("V_d", self.v_d),
            ("bore_stroke_ratio", self.bore_stroke_ratio),
            ("eta_ig_ch", self.eta_ig_ch),
            ("q_HV", self.q_hv),
            ("AF_s", self.af_s),
            ("rho_fuel", self.rho_fuel),
            ("V_i_rel", self.v_i_rel),
            ("T_im", self.t_im),
            ("p_amb", self.p_amb),
            ("T_amb", self.t_amb),
            ("p_em", self.p_em),
            ("R_air", self.r_air),
            ("A_th_per_litre", self.a_th_per_vd),
            ("eta_vol_max", self.eta_vol_max),
            ("N_vol_peak", self.omega_vol_peak),
            ("tau_fp", self.tau_fp),
            ("tau_lambda_sensor", self.tau_lambda_sensor),
            ("xi_aux", self.xi_aux),
            ("Pi_bl", self.pi_bl),
            ("N_min", self.omega_min),
            ("N_drag_ramp", self.omega_drag_ramp),
            ("omega_starter_free", self.omega_starter_free),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("parameter {name} = {x} must be a positive finite number"));
            }
        }
        let others = [
            ("r_c", self.r_c),
            ("gamma_cyl", self.gamma_cyl),
            ("gamma_air", self.gamma_air),
            ("A_leak_rel", self.a_leak_rel),
            ("eta_vol_drop", self.eta_vol_drop),
            ("chi", self.chi),
            ("k_lambda", self.k_lambda),
            ("T_starter_per_litre", self.t_starter_per_vd),
        ];
        for (name, x) in others {
            if !x.is_finite() {
                return Err(format!("parameter {name} = {x} is not finite"));
            }
        }
        if self.n_cyl == 0 {
            return Err("parameter n_cyl must be at least 1".into());
        }
        if self.r_c <= 1.0 {
            return Err(format!("parameter r_c = {} must be greater than 1", self.r_c));
        }
        if self.gamma_cyl <= 1.0 || self.gamma_cyl >= 2.0 || self.gamma_air <= 1.0 || self.gamma_air >= 2.0 {
            return Err(format!(
                "parameters gamma_cyl = {} and gamma_air = {} must lie in (1, 2)",
                self.gamma_cyl, self.gamma_air
            ));
        }
        if self.eta_ig_ch > 1.0 {
            return Err(format!("parameter eta_ig_ch = {} must not exceed 1", self.eta_ig_ch));
        }
        if !(0.0..1.0).contains(&self.a_leak_rel) {
            return Err(format!("parameter A_leak_rel = {} must lie in [0, 1)", self.a_leak_rel));
        }
        if !(0.0..1.0).contains(&self.chi) {
            return Err(format!("parameter chi = {} must lie in [0, 1)", self.chi));
        }
        if self.t_starter_per_vd < 0.0 {
            return Err(format!(
                "parameter T_starter_per_litre = {} N.m/L must not be negative (0: no starter)",
                self.t_starter_per_vd * 1e-3
            ));
        }
        if self.k_lambda < 0.0 {
            return Err(format!("parameter k_lambda = {} must not be negative", self.k_lambda));
        }
        // eta_vol stays positive over its whole range (down to eta_vol_max − 2.25 eta_vol_drop)
        if self.eta_vol_drop < 0.0 || 2.25 * self.eta_vol_drop >= self.eta_vol_max || self.eta_vol_max > 1.2 {
            return Err(format!(
                "parameters eta_vol_max = {} and eta_vol_drop = {} must satisfy 0 <= 2.25 eta_vol_drop < eta_vol_max <= 1.2",
                self.eta_vol_max, self.eta_vol_drop
            ));
        }
        if self.omega_drag_ramp > self.omega_min {
            return Err(format!(
                "parameter N_drag_ramp ({} rpm) must not exceed N_min ({} rpm)",
                to_rpm(self.omega_drag_ramp),
                to_rpm(self.omega_min)
            ));
        }
        Ok(())
    }

    /// η_vol at a speed [rad/s]: a mild parabola with its maximum at `omega_vol_peak`, never
    /// below `eta_vol_max − 2.25 eta_vol_drop` up to 2.5 × the peak speed.
    pub fn eta_vol(&self, omega: f64) -> f64 {
        let x = ((omega - self.omega_vol_peak) / self.omega_vol_peak).min(1.5);
        self.eta_vol_max - self.eta_vol_drop * x * x
    }

    /// Eq. 2.4 divided by p_im: m_ac = c_ac · p_im [kg/(s·Pa)], at a speed [rad/s].
    pub fn c_ac(&self, omega: f64) -> f64 {
        let n = omega.max(0.0) / (2.0 * PI);
        self.eta_vol(omega) * self.v_d * n / (N_R * self.r_air * self.t_im)
    }

    /// Air flow into the cylinders m_ac [kg/s] (eq. 2.4).
    pub fn m_ac(&self, omega: f64, p_im: f64) -> f64 {
        self.c_ac(omega) * p_im
    }

    /// Effective throttle area A_th(S_ice) [m²]: leakage at 0, `A_th_max` at 1.
    pub fn throttle_area(&self, s_ice: f64) -> f64 {
        let a = self.a_th_max();
        let leak = self.a_leak_rel * a;
        leak + s_ice.clamp(0.0, 1.0) * (a - leak)
    }

    /// The terms of the throttle, combustion and friction equations that depend on the
    /// parameters only, for a computation that evaluates them many times (a step's Newton
    /// iterations, a steady-state solve): see [`EngineTerms`].
    pub fn terms(&self) -> EngineTerms {
        let g = self.gamma_air;
        let (a, b) = (2.0 / g, (g + 1.0) / g);
        let psi_factor = 2.0 * g / (g - 1.0);
        // The isentropic flow function Ψ(Π) without linearisation, for Π in [Π_crit, 1].
        let psi_isentropic = |pi: f64| {
            let v = pi.powf(a) - pi.powf(b);
            (psi_factor * v.max(0.0)).sqrt()
        };
        // Critical pressure ratio of the throttle (choked flow below it).
        let pi_crit = (2.0 / (g + 1.0)).powf(g / (g - 1.0));
        EngineTerms {
            pi_crit,
            psi_choked: psi_isentropic(pi_crit),
            slope_linear: -psi_isentropic(PI_LI) / (1.0 - PI_LI),
            a,
            b,
            a1: a - 1.0,
            b1: b - 1.0,
            psi_factor,
            dpsi_factor: g / (g - 1.0),
            throttle_factor: self.p_amb / (self.r_air * self.t_amb).sqrt(),
            p_amb: self.p_amb,
            eta_ig: self.eta_ig_ch * (1.0 - self.r_c.powf(1.0 - self.gamma_cyl)),
            stroke: self.stroke(),
            fmep_k: self.xi_aux * (0.075 / self.bore()).sqrt(),
            pi_bl: self.pi_bl,
        }
    }

    /// The throttle flow function Ψ(Π) and its derivative dΨ/dΠ: choked (constant) below
    /// Π_crit, isentropic up to Π_li, then linear through Ψ(1) = 0 (and beyond 1, a reverse
    /// flow, reached only transiently).
    pub fn psi(&self, pi: f64) -> (f64, f64) {
        self.terms().psi(pi)
    }

    /// Air flow past the throttle m_at [kg/s] and d m_at / d p_im.
    pub fn m_at(&self, area: f64, p_im: f64) -> (f64, f64) {
        self.terms().m_at(area, p_im)
    }

    /// (1 − 1/r_c^(γ−1)) η_ig,ch: the indicated gross efficiency at λ ≥ 1 (eq. 2.10).
    pub fn eta_ig(&self) -> f64 {
        self.eta_ig_ch * (1.0 - self.r_c.powf(1.0 - self.gamma_cyl))
    }

    /// The FMEP of eq. 2.12 written as `fmep = f0 + f1 · BMEP` at a speed: (f0 [Pa], f1 [-]).
    pub fn fmep_coefficients(&self, omega: f64) -> (f64, f64) {
        self.terms().fmep_coefficients(omega)
    }

    /// Torque from BMEP, eq. 2.13.
    pub fn torque_from_bmep(&self, bmep: f64) -> f64 {
        self.v_d * bmep / (2.0 * PI * N_R)
    }
}

/// The terms of the engine's equations that depend on the parameters only (Π_crit, Ψ(Π_crit),
/// the slope of Ψ's linear branch, η_ig, the stroke, the FMEP's factor, the exponents), from
/// [`EngineParameters::terms`]. A step computes them once instead of at every Newton
/// iteration: the powers of the parameters (`powf`, `cbrt`) leave the inner loops, and every
/// result is the same operations on the same numbers as before, bit for bit (tested against
/// the former code in `terms_are_bit_identical_to_the_former_formulas`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineTerms {
    pi_crit: f64,
    psi_choked: f64,
    slope_linear: f64,
    /// The exponents 2/γ and (γ+1)/γ of Ψ, and each minus one.
    a: f64,
    b: f64,
    a1: f64,
    b1: f64,
    /// 2γ/(γ−1) and γ/(γ−1).
    psi_factor: f64,
    dpsi_factor: f64,
    /// p_amb / √(R T_amb).
    throttle_factor: f64,
    p_amb: f64,
    pub eta_ig: f64,
    stroke: f64,
    /// ξ_aux √(0.075 m / B).
    fmep_k: f64,
    pi_bl: f64,
}

impl EngineTerms {
    /// Ψ(Π) without linearisation, for Π in [Π_crit, 1].
    #[inline]
    fn psi_isentropic(&self, pi: f64) -> f64 {
        let v = pi.powf(self.a) - pi.powf(self.b);
        (self.psi_factor * v.max(0.0)).sqrt()
    }

    /// [`EngineParameters::psi`].
    #[inline]
    pub fn psi(&self, pi: f64) -> (f64, f64) {
        if pi <= self.pi_crit {
            (self.psi_choked, 0.0)
        } else if pi <= PI_LI {
            let psi = self.psi_isentropic(pi);
            let dv = self.a * pi.powf(self.a1) - self.b * pi.powf(self.b1);
            let dpsi = if psi > 0.0 { self.dpsi_factor * dv / psi } else { 0.0 };
            (psi, dpsi)
        } else {
            (self.slope_linear * (pi - 1.0), self.slope_linear)
        }
    }

    /// [`EngineParameters::m_at`].
    #[inline]
    pub fn m_at(&self, area: f64, p_im: f64) -> (f64, f64) {
        let c = self.throttle_factor * area;
        let (psi, dpsi) = self.psi(p_im / self.p_amb);
        (c * psi, c * dpsi / self.p_amb)
    }

    /// [`EngineParameters::fmep_coefficients`].
    #[inline]
    pub fn fmep_coefficients(&self, omega: f64) -> (f64, f64) {
        let n = omega.max(0.0) / (2.0 * PI);
        let mps = 2.0 * self.stroke * n; // mean piston speed [m/s]
        let k = self.fmep_k;
        (k * (0.464 + 0.0072 * mps.powf(1.8)) * self.pi_bl * 1e5, k * 0.0215)
    }
}

/// [`bmep`] with the parameter terms computed beforehand.
#[inline]
pub fn bmep_with(p: &EngineParameters, t: &EngineTerms, w_ig: f64, p_im: f64, omega: f64) -> f64 {
    let (f0, f1) = t.fmep_coefficients(omega);
    (w_ig / p.v_d - (p.p_em - p_im) - f0) / (1.0 + f1)
}

/// BMEP [Pa] from eqs. 2.8–2.13 in closed form. With W = V_d·BMEP (2.13 and 2.8:
/// V_d BMEP = W_ig − W_p − W_f), W_p = V_d (p_em − p_im) (2.9) and
/// W_f = V_d (f0 + f1 BMEP) (2.11, 2.12) the relation is linear in BMEP:
/// `BMEP = (W_ig / V_d − (p_em − p_im) − f0) / (1 + f1)`.
pub fn bmep(p: &EngineParameters, w_ig: f64, p_im: f64, omega: f64) -> f64 {
    let (f0, f1) = p.fmep_coefficients(omega);
    (w_ig / p.v_d - (p.p_em - p_im) - f0) / (1.0 + f1)
}

/// The inputs of the engine, held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineInputs {
    /// Accelerator signal S_ice in [0, 1] (clamped).
    pub s_ice: f64,
    /// Engine speed [rad/s]; a negative speed is treated as 0.
    pub omega: f64,
    /// Engine switched on (ignition and injection enabled).
    pub on: bool,
}

impl EngineInputs {
    fn omega(&self) -> f64 {
        self.omega.max(0.0)
    }
}

/// The states of the engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineState {
    /// Intake manifold pressure p_im [Pa] (eq. 2.5).
    pub p_im: f64,
    /// Fuel puddle mass m_fp [kg] (eq. 2.6).
    pub m_fp: f64,
    /// λ correction factor λ_reg (eq. 2.7), the integral controller's state.
    pub lambda_reg: f64,
    /// The λ sensor's reading.
    pub lambda_meas: f64,
    /// Fuel injected (taken from the tank) since the start [kg].
    pub fuel_mass: f64,
    /// Brake work delivered at the crankshaft since the start [J].
    pub work: f64,
    /// The starter's mechanical work at the crankshaft since the start [J] (not engine work).
    #[serde(default)]
    pub starter_work: f64,
}

/// Everything the engine computes from its states and inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EngineOutputs {
    /// Combustion possible: switched on and at least the minimum speed.
    pub running: bool,
    pub torque: f64,
    pub power: f64,
    pub bmep: f64,
    pub m_at: f64,
    pub m_ac: f64,
    /// Injected fuel flow m_fi [kg/s] (eq. 2.7), the flow out of the tank.
    pub m_fi: f64,
    /// Fuel flow into the cylinders m_fc [kg/s] (eq. 2.6).
    pub m_fc: f64,
    /// In-cylinder air/fuel equivalence ratio λ (reported at most `LAMBDA_REPORT_MAX`).
    pub lambda: f64,
    /// Brake efficiency P / (m_fc q_HV) while running and delivering power, else 0.
    pub eta_brake: f64,
}

/// The time derivatives of the fuel-path states and the integrated flows.
#[derive(Debug, Clone, Copy)]
struct FuelRates {
    m_fp: f64,
    lambda_reg: f64,
    lambda_meas: f64,
    fuel: f64,
    work: f64,
}

/// The engine model: parameters and states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Engine {
    pub p: EngineParameters,
    pub x: EngineState,
}

impl Engine {
    /// An engine at the steady state of `inputs` (see [`Engine::reset_to_steady_state`]).
    pub fn new(p: EngineParameters, inputs: EngineInputs) -> Result<Self, String> {
        p.check()?;
        let x = EngineState { p_im: p.p_amb, m_fp: 0.0, lambda_reg: 1.0, lambda_meas: 1.0, fuel_mass: 0.0, work: 0.0, starter_work: 0.0 };
        let mut e = Engine { p, x };
        e.reset_to_steady_state(inputs);
        Ok(e)
    }

    /// Sets the states to the steady state of the inputs: p_im with m_at = m_ac, the puddle
    /// in equilibrium (m_fp = χ τ_fp m_fi), λ_reg = λ_measured = 1; the integrals to 0.
    pub fn reset_to_steady_state(&mut self, inputs: EngineInputs) {
        let running = self.running(&inputs);
        let area = self.throttle_area(&inputs);
        let p_im = steady_pressure(&self.p, area, inputs.omega());
        let m_fi = if running { self.p.m_ac(inputs.omega(), p_im) / self.p.af_s } else { 0.0 };
        self.x = EngineState {
            p_im,
            m_fp: self.p.chi * self.p.tau_fp * m_fi,
            lambda_reg: 1.0,
            lambda_meas: 1.0,
            fuel_mass: 0.0,
            work: 0.0,
            starter_work: 0.0,
        };
    }

    /// Can the engine burn fuel with these inputs?
    pub fn running(&self, inputs: &EngineInputs) -> bool {
        inputs.on && inputs.omega() >= self.p.omega_min
    }

    /// The throttle area: the accelerator's while on, the leakage area while off.
    fn throttle_area(&self, inputs: &EngineInputs) -> f64 {
        self.p.throttle_area(if inputs.on { inputs.s_ice } else { 0.0 })
    }

    /// The outputs for states `x` and inputs.
    pub fn outputs_at(&self, x: &EngineState, inputs: &EngineInputs) -> EngineOutputs {
        self.outputs_with(&self.p.terms(), x, inputs)
    }

    /// [`Engine::outputs_at`] with the parameter terms computed beforehand.
    fn outputs_with(&self, t: &EngineTerms, x: &EngineState, inputs: &EngineInputs) -> EngineOutputs {
        let p = &self.p;
        let omega = inputs.omega();
        let running = self.running(inputs);
        let area = self.throttle_area(inputs);
        let p_im = x.p_im.max(0.0);
        let (m_at, _) = t.m_at(area, p_im);
        let m_ac = p.m_ac(omega, p_im);
        // Eq. 2.7: injection proportional to the air flow, corrected by λ_reg; none unless running.
        let m_fi = if running { m_ac * x.lambda_reg / p.af_s } else { 0.0 };
        // Eq. 2.6: the direct part and the evaporation from the puddle.
        let m_fc = (1.0 - p.chi) * m_fi + x.m_fp.max(0.0) / p.tau_fp;
        let lambda = if m_fc * LAMBDA_REPORT_MAX * p.af_s > m_ac { m_ac / (p.af_s * m_fc) } else { LAMBDA_REPORT_MAX };
        let n = omega / (2.0 * PI);
        // Eq. 2.10 with m_f = m_fc n_r / N, the fuel per cycle; no combustion unless running.
        let w_ig = if running && n > 0.0 { m_fc * N_R / n * p.q_hv * t.eta_ig * lambda.min(1.0) } else { 0.0 };
        let b = bmep_with(p, t, w_ig, p_im, omega);
        // A stopped engine has no drag: fade it in over the first N_drag_ramp (only ever
        // reached while not running, since N_drag_ramp <= N_min).
        let fade = (omega / p.omega_drag_ramp).min(1.0);
        let torque = p.torque_from_bmep(b) * fade;
        let power = torque * omega;
        let eta_brake = if running && power > 0.0 && m_fc > 0.0 { power / (m_fc * p.q_hv) } else { 0.0 };
        EngineOutputs { running, torque, power, bmep: b * fade, m_at, m_ac, m_fi, m_fc, lambda, eta_brake }
    }

    /// The outputs now.
    pub fn outputs(&self, inputs: &EngineInputs) -> EngineOutputs {
        self.outputs_at(&self.x, inputs)
    }

    /// Solves the stage equation `Y = c + a f(Y)` of the implicit scheme for p_im, where
    /// f = (R T_i / V_i)(m_at − m_ac). g(Y) = Y − c − a f(Y) has g' >= 1 (f decreases with
    /// p_im), so the root is unique and lies between Y0 and Y0 − g(Y0); safeguarded Newton.
    fn solve_stage(&self, t: &EngineTerms, c: f64, a: f64, area: f64, c_ac: f64, y0: f64) -> f64 {
        let p = &self.p;
        let k = p.r_air * p.t_im / p.v_i();
        let g = |y: f64| {
            let (m_at, dm_at) = t.m_at(area, y);
            (y - c - a * k * (m_at - c_ac * y), 1.0 - a * k * (dm_at - c_ac))
        };
        let (g0, _) = g(y0);
        if g0 == 0.0 {
            return y0;
        }
        let (mut lo, mut hi) = if g0 < 0.0 { (y0, y0 - g0) } else { (y0 - g0, y0) };
        let mut y = y0;
        let tol = 1e-10 * p.p_amb;
        for _ in 0..100 {
            let (gy, dg) = g(y);
            if gy == 0.0 {
                return y;
            }
            if gy < 0.0 {
                lo = y;
            } else {
                hi = y;
            }
            let mut next = y - gy / dg;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - y).abs() <= tol || hi - lo <= tol {
                return next;
            }
            y = next;
        }
        y
    }

    /// Advances p_im over one sub-step `h` by the two-stage, L-stable, stiffly accurate SDIRK
    /// method of order 2 (Alexander), γ = 1 − 1/√2.
    fn step_pressure(&self, t: &EngineTerms, p_im: f64, area: f64, c_ac: f64, h: f64) -> f64 {
        let gamma = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
        let y1 = self.solve_stage(t, p_im, gamma * h, area, c_ac, p_im);
        let k1 = (y1 - p_im) / (gamma * h);
        let c2 = p_im + (1.0 - gamma) * h * k1;
        self.solve_stage(t, c2, gamma * h, area, c_ac, y1)
    }

    fn fuel_rates(&self, t: &EngineTerms, x: &EngineState, inputs: &EngineInputs) -> FuelRates {
        let p = &self.p;
        let o = self.outputs_with(t, x, inputs);
        let (lambda_meas, lambda_reg) = if o.running {
            // The sensor reads λ; the controller integrates its error (eq. 2.7's λ_reg).
            ((o.lambda - x.lambda_meas) / p.tau_lambda_sensor, p.k_lambda * (x.lambda_meas - 1.0))
        } else {
            (0.0, 0.0) // closed loop held while not running
        };
        FuelRates {
            m_fp: p.chi * o.m_fi - x.m_fp / p.tau_fp,
            lambda_reg,
            lambda_meas,
            fuel: o.m_fi,
            work: o.power,
        }
    }

    /// Advances the states by `h` seconds with the inputs held. Fixed sub-steps of at most
    /// [`MAX_SUBSTEP`]: p_im by an L-stable SDIRK2 (its time constant goes down to a fraction
    /// of a millisecond at full throttle), then the fuel path (time constants of 0.01 s and
    /// more) by Heun's method with p_im at both ends of the sub-step. The fuel consumed and the
    /// work are integrated with the same Heun stages, so the fuel mass balance
    /// `fuel_mass = ∫ m_fc dt + Δm_fp` holds to rounding.
    pub fn step(&mut self, inputs: &EngineInputs, h: f64) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let n = (h / MAX_SUBSTEP).ceil().max(1.0);
        let dt = h / n;
        let area = self.throttle_area(inputs);
        let c_ac = self.p.c_ac(inputs.omega());
        let terms = self.p.terms();
        let t = &terms;
        let steps = n as u64;
        for _ in 0..steps {
            let x0 = self.x;
            let p1 = self.step_pressure(t, x0.p_im, area, c_ac, dt).max(0.0);
            let k1 = self.fuel_rates(t, &x0, inputs);
            let pred = EngineState {
                p_im: p1,
                m_fp: x0.m_fp + dt * k1.m_fp,
                lambda_reg: x0.lambda_reg + dt * k1.lambda_reg,
                lambda_meas: x0.lambda_meas + dt * k1.lambda_meas,
                ..x0
            };
            let k2 = self.fuel_rates(t, &pred, inputs);
            let half = 0.5 * dt;
            self.x = EngineState {
                p_im: p1,
                m_fp: (x0.m_fp + half * (k1.m_fp + k2.m_fp)).max(0.0),
                lambda_reg: (x0.lambda_reg + half * (k1.lambda_reg + k2.lambda_reg))
                    .clamp(LAMBDA_REG_MIN, LAMBDA_REG_MAX),
                lambda_meas: x0.lambda_meas + half * (k1.lambda_meas + k2.lambda_meas),
                fuel_mass: x0.fuel_mass + half * (k1.fuel + k2.fuel),
                work: x0.work + half * (k1.work + k2.work),
                starter_work: x0.starter_work,
            };
        }
    }

    /// The starter's torque at the crankshaft for these inputs [N·m] (see
    /// [`EngineParameters::starter_torque`]).
    pub fn starter_torque(&self, inputs: &EngineInputs, starter: bool) -> f64 {
        self.p.starter_torque(inputs.omega(), starter)
    }

    /// The torque the engine delivers to the driveline [N·m]: its brake torque (eqs. 2.8–2.13)
    /// plus the starter's torque while it cranks.
    pub fn shaft_torque(&self, inputs: &EngineInputs, starter: bool) -> f64 {
        self.outputs(inputs).torque + self.starter_torque(inputs, starter)
    }

    /// [`Engine::step`] with the starter: the engine's states as there, and the starter's
    /// work `∫ T_starter ω dt`, exact for the speed held over the step (the starter has no
    /// state of its own: its torque is a function of the held speed).
    pub fn step_with_starter(&mut self, inputs: &EngineInputs, starter: bool, h: f64) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let power = self.starter_torque(inputs, starter) * inputs.omega();
        self.step(inputs, h);
        self.x.starter_work += power * h;
    }
}

/// The manifold pressure where m_at = m_ac [Pa], for a throttle area and a speed. m_at − m_ac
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

/// A point of the optimal operating line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OptimalPoint {
    /// The demanded power [W].
    pub power: f64,
    pub point: OperatingPoint,
}

/// The fuel-optimal operating line: for each demanded power [W], the steady operating point of
/// least fuel flow among the candidate speeds `omegas` [rad/s] with an accelerator signal in
/// [0, `s_max`] (a power no candidate speed reaches is left out). This is what the CVT and the
/// optimization of thesis chapter 4 use (Figs. 4.1–4.2): the best speed for a demanded power.
pub fn optimal_operating_line(p: &EngineParameters, powers: &[f64], omegas: &[f64], s_max: f64) -> Vec<OptimalPoint> {
    powers
        .iter()
        .filter_map(|&power| {
            omegas
                .iter()
                .filter(|&&w| w > 0.0)
                .filter_map(|&w| steady_state_for_torque(p, w, power / w, s_max))
                .min_by(|a, b| a.fuel.total_cmp(&b.fuel))
                .map(|point| OptimalPoint { power, point })
        })
        .collect()
}

/// The optimal operating line as look-up tables over the demanded power, for a controller or
/// an optimizer: the best speed, its torque, accelerator signal and fuel flow for a power
/// (linear interpolation between the computed points, clamped at the ends).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingLine {
    /// Speed [rad/s] over power [W].
    pub omega: Table1D,
    /// Torque [N·m] over power [W].
    pub torque: Table1D,
    /// Accelerator signal [-] over power [W].
    pub s_ice: Table1D,
    /// Fuel mass flow [kg/s] over power [W].
    pub fuel: Table1D,
}

impl OperatingLine {
    /// The line from 0 W to the largest multiple of `power_step` [W] that a candidate speed
    /// reaches with an accelerator signal up to `s_max`.
    pub fn new(p: &EngineParameters, power_step: f64, omegas: &[f64], s_max: f64) -> Result<Self, String> {
        p.check()?;
        if !(power_step.is_finite() && power_step > 0.0) {
            return Err(format!("power step {power_step} W must be positive"));
        }
        let s_top = s_max.clamp(0.0, 1.0);
        let p_max = omegas.iter().map(|&w| steady_state(p, w, s_top).power).fold(0.0, f64::max);
        let n = (p_max / power_step).floor() as usize;
        let powers: Vec<f64> = (0..=n).map(|k| k as f64 * power_step).collect();
        let line = optimal_operating_line(p, &powers, omegas, s_top);
        if line.len() < 2 {
            return Err("the optimal operating line has fewer than 2 points".into());
        }
        let pw: Vec<f64> = line.iter().map(|o| o.power).collect();
        let table = |f: fn(&OperatingPoint) -> f64| Table1D::new(pw.clone(), line.iter().map(|o| f(&o.point)).collect());
        Ok(OperatingLine {
            omega: table(|o| o.omega)?,
            torque: table(|o| o.torque)?,
            s_ice: table(|o| o.s_ice)?,
            fuel: table(|o| o.fuel)?,
        })
    }

    /// The default line of an engine: 500 W steps, candidate speeds of [`default_line_speeds`],
    /// accelerator up to 1.
    pub fn default_for(p: &EngineParameters) -> Result<Self, String> {
        OperatingLine::new(p, 500.0, &default_line_speeds(), 1.0)
    }

    /// The largest power on the line [W].
    pub fn max_power(&self) -> f64 {
        self.omega.x().last().copied().unwrap_or(0.0)
    }
}

/// The speed grid of the default map: 1000 … 6000 rpm in 250 rpm steps.
pub fn default_map_speeds() -> Vec<f64> {
    linspace(1000.0, 6000.0, 21).into_iter().map(rpm).collect()
}

/// The candidate speeds of the default optimal line: 1000 … 6000 rpm in 10 rpm steps (the
/// lower bound, above idle, keeps the engine out of the region a real calibration avoids).
pub fn default_line_speeds() -> Vec<f64> {
    linspace(1000.0, 6000.0, 501).into_iter().map(rpm).collect()
}

/// The thesis's linearised fuel model, eq. 4.7: ψ = 10⁻³ (0.1026 + 0.0001 P) litres per second.
pub fn thesis_linear_fuel_l_per_s(power: f64) -> f64 {
    1e-3 * (0.1026 + 0.0001 * power)
}

const POINT_HEADER: &str =
    "speed_rpm,omega_rad_s,S_ice,p_im_Pa,m_air_kg_s,torque_Nm,power_W,bmep_Pa,fuel_kg_s,fuel_l_s,bsfc_g_kWh,eta_brake";

fn write_point(w: &mut dyn Write, op: &OperatingPoint) -> std::io::Result<()> {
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

/// Writes the optimal operating line as CSV: the demanded power, the operating point, and the
/// thesis's linear fuel model (eq. 4.7) at that power for comparison.
pub fn write_optimal_line_csv(w: &mut dyn Write, line: &[OptimalPoint]) -> std::io::Result<()> {
    writeln!(w, "power_demand_W,{POINT_HEADER},psi_eq_4_7_l_s")?;
    for o in line {
        write!(w, "{:.3},", o.power)?;
        write_point(w, &o.point)?;
        writeln!(w, ",{:.6e}", thesis_linear_fuel_l_per_s(o.power))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> EngineParameters {
        EngineParameters::default()
    }

    fn on(s_ice: f64, omega: f64) -> EngineInputs {
        EngineInputs { s_ice, omega, on: true }
    }

    /// The engine's equations as they were written before [`EngineTerms`] (verbatim), to show
    /// that computing the parameter terms once changes no result by a single bit.
    mod former {
        use super::super::{EngineParameters, PI, PI_LI};
        fn pi_crit(p: &EngineParameters) -> f64 {
            let g = p.gamma_air;
            (2.0 / (g + 1.0)).powf(g / (g - 1.0))
        }
        fn psi_isentropic(p: &EngineParameters, pi: f64) -> f64 {
            let g = p.gamma_air;
            let v = pi.powf(2.0 / g) - pi.powf((g + 1.0) / g);
            (2.0 * g / (g - 1.0) * v.max(0.0)).sqrt()
        }
        pub fn psi(p: &EngineParameters, pi: f64) -> (f64, f64) {
            let pc = pi_crit(p);
            if pi <= pc {
                (psi_isentropic(p, pc), 0.0)
            } else if pi <= PI_LI {
                let g = p.gamma_air;
                let (a, b) = (2.0 / g, (g + 1.0) / g);
                let psi = psi_isentropic(p, pi);
                let dv = a * pi.powf(a - 1.0) - b * pi.powf(b - 1.0);
                let dpsi = if psi > 0.0 { g / (g - 1.0) * dv / psi } else { 0.0 };
                (psi, dpsi)
            } else {
                let slope = -psi_isentropic(p, PI_LI) / (1.0 - PI_LI);
                (slope * (pi - 1.0), slope)
            }
        }
        pub fn m_at(p: &EngineParameters, area: f64, p_im: f64) -> (f64, f64) {
            let c = p.p_amb / (p.r_air * p.t_amb).sqrt() * area;
            let (psi, dpsi) = psi(p, p_im / p.p_amb);
            (c * psi, c * dpsi / p.p_amb)
        }
        pub fn eta_ig(p: &EngineParameters) -> f64 {
            p.eta_ig_ch * (1.0 - p.r_c.powf(1.0 - p.gamma_cyl))
        }
        pub fn fmep_coefficients(p: &EngineParameters, omega: f64) -> (f64, f64) {
            let n = omega.max(0.0) / (2.0 * PI);
            let mps = 2.0 * p.stroke() * n;
            let k = p.xi_aux * (0.075 / p.bore()).sqrt();
            (k * (0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5, k * 0.0215)
        }
        pub fn bmep(p: &EngineParameters, w_ig: f64, p_im: f64, omega: f64) -> f64 {
            let (f0, f1) = fmep_coefficients(p, omega);
            (w_ig / p.v_d - (p.p_em - p_im) - f0) / (1.0 + f1)
        }
    }

    /// Bit for bit: Ψ, dΨ/dΠ, m_at and its derivative, η_ig, the FMEP coefficients and the
    /// BMEP through [`EngineTerms`] against the former formulas, over the whole range of
    /// pressure ratios (choked, isentropic, linear, reverse), speeds and three parameter sets.
    #[test]
    fn terms_are_bit_identical_to_the_former_formulas() {
        let sets = [
            p(),
            EngineParameters::with_displacement(2.3e-3),
            EngineParameters { gamma_air: 1.33, gamma_cyl: 1.25, r_c: 9.5, xi_aux: 1.3, pi_bl: 0.8, ..p() },
        ];
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for q in &sets {
            let t = q.terms();
            assert!(same(t.eta_ig, former::eta_ig(q)) && same(q.eta_ig(), former::eta_ig(q)));
            for k in 0..=20_000 {
                let pi = -0.05 + 1.15 * f64::from(k) / 20_000.0;
                let (a, b) = (t.psi(pi), former::psi(q, pi));
                assert!(same(a.0, b.0) && same(a.1, b.1), "psi({pi}): {a:?} vs {b:?}");
                assert_eq!(q.psi(pi), t.psi(pi));
                let p_im = pi * q.p_amb;
                for area in [0.0, 1e-6, 3.3e-4] {
                    let (a, b) = (t.m_at(area, p_im), former::m_at(q, area, p_im));
                    assert!(same(a.0, b.0) && same(a.1, b.1), "m_at({area}, {p_im})");
                }
            }
            for k in 0..=5_000 {
                let omega = -10.0 + 800.0 * f64::from(k) / 5_000.0;
                let (a, b) = (t.fmep_coefficients(omega), former::fmep_coefficients(q, omega));
                assert!(same(a.0, b.0) && same(a.1, b.1), "fmep({omega})");
                for (w_ig, p_im) in [(0.0, 3e4), (150.0, 6e4), (900.0, 1e5)] {
                    assert!(same(bmep_with(q, &t, w_ig, p_im, omega), former::bmep(q, w_ig, p_im, omega)));
                    assert!(same(bmep(q, w_ig, p_im, omega), former::bmep(q, w_ig, p_im, omega)));
                }
            }
        }
    }

    #[test]
    fn geometry_of_the_default_engine() {
        let p = p();
        let (b, s) = (p.bore(), p.stroke());
        let v = f64::from(p.n_cyl) * PI * b * b / 4.0 * s;
        assert!((v - 1.15e-3).abs() < 1e-12);
        assert!((b / s - 0.885).abs() < 1e-12);
        assert!(b > 0.065 && b < 0.075, "bore {b}");
    }

    #[test]
    fn bmep_solves_the_linear_relation_of_eqs_2_8_to_2_13() {
        let p = p();
        for &(w_ig, p_im, omega) in &[(300.0, 0.9e5, rpm(3000.0)), (50.0, 0.3e5, rpm(1500.0)), (0.0, 0.2e5, rpm(5000.0))] {
            let b = bmep(&p, w_ig, p_im, omega);
            let torque = p.torque_from_bmep(b);
            // eq. 2.12 with this BMEP, then eq. 2.8 must give the same torque
            let n = omega / (2.0 * PI);
            let mps = 2.0 * p.stroke() * n;
            let fmep = p.xi_aux * (0.075 / p.bore()).sqrt() * ((0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5 + 0.0215 * b);
            let t28 = (w_ig - p.v_d * (p.p_em - p_im) - p.v_d * fmep) / (4.0 * PI);
            assert!((torque - t28).abs() < 1e-9 * (1.0 + torque.abs()), "{torque} vs {t28}");
        }
    }

    #[test]
    fn throttle_flow_function_is_continuous_and_decreasing() {
        let p = p();
        let mut last = f64::INFINITY;
        for k in 0..=2000 {
            let pi = k as f64 / 2000.0;
            let (psi, d) = p.psi(pi);
            assert!(psi <= last + 1e-12, "Ψ increases at {pi}");
            assert!(d <= 0.0);
            last = psi;
        }
        assert_eq!(p.psi(1.0).0, 0.0);
        // choked value for γ = 1.4: sqrt(γ (2/(γ+1))^((γ+1)/(γ−1))) = 0.6847
        assert!((p.psi(0.3).0 - 0.684_731).abs() < 1e-5);
        // linearisation is continuous at Π_li
        let below = p.psi(PI_LI - 1e-9).0;
        let above = p.psi(PI_LI + 1e-9).0;
        assert!((below - above).abs() < 1e-6);
    }

    #[test]
    fn full_load_torque_is_plausible_for_a_1_15_litre_si_engine() {
        let p = p();
        let curve = full_load_curve(&p, &linspace(1000.0, 6000.0, 51).into_iter().map(rpm).collect::<Vec<_>>());
        let (peak_i, peak) = curve.iter().enumerate().max_by(|a, b| a.1.torque.total_cmp(&b.1.torque)).unwrap();
        let pmax = curve.iter().map(|o| o.power).fold(0.0, f64::max);
        eprintln!(
            "full load: peak {:.1} N.m at {:.0} rpm, {:.1} N.m at 1000 rpm, {:.1} N.m at 6000 rpm, peak power {:.1} kW",
            peak.torque,
            to_rpm(curve[peak_i].omega),
            curve[0].torque,
            curve[50].torque,
            pmax / 1e3
        );
        // 80–100 N.m per litre is the range of naturally aspirated SI engines
        assert!(peak.torque / 1.15 > 80.0 && peak.torque / 1.15 < 105.0, "{}", peak.torque);
        let n_peak = to_rpm(peak.omega);
        assert!((2500.0..=4500.0).contains(&n_peak), "{n_peak}");
        assert!(pmax > 40e3 && pmax < 60e3, "{pmax}");
        // the torque curve is flat-ish: within 20 % of the peak from 1000 to 6000 rpm
        assert!(curve.iter().all(|o| o.torque > 0.8 * peak.torque));
    }

    #[test]
    fn peak_brake_efficiency_is_plausible_and_at_mid_speed_high_load() {
        let p = p();
        let map = engine_map(&p, &default_map_speeds(), &linspace(0.0, 1.0, 101));
        let best = map.iter().max_by(|a, b| a.eta_brake.total_cmp(&b.eta_brake)).unwrap();
        let full = steady_state(&p, best.omega, 1.0);
        eprintln!(
            "peak brake efficiency {:.4} ({:.0} g/kWh) at {:.0} rpm, {:.1} N.m (full load {:.1} N.m), S_ice {:.2}",
            best.eta_brake,
            best.bsfc_g_per_kwh(),
            to_rpm(best.omega),
            best.torque,
            full.torque,
            best.s_ice
        );
        assert!(best.eta_brake > 0.30 && best.eta_brake < 0.37, "{}", best.eta_brake);
        // At high load. Eq. 2.10 has no speed dependence of the indicated efficiency (no heat
        // transfer), so the friction (eq. 2.12, growing with the piston speed) alone decides
        // along the full-load curve: the best point is at its low-speed end, with a flat
        // island up to mid speed, and the efficiency falls towards the top speed.
        assert!(best.torque > 0.95 * full.torque);
        for n in [1000.0, 2000.0, 3000.0] {
            let e = steady_state(&p, rpm(n), 1.0).eta_brake;
            assert!(e > 0.97 * best.eta_brake, "{n} rpm: {e}");
        }
        assert!(steady_state(&p, rpm(6000.0), 1.0).eta_brake < 0.93 * best.eta_brake);
        // efficiency falls at part load: at a quarter of the full-load torque well below the peak
        let part = steady_state_for_torque(&p, best.omega, 0.25 * full.torque, 1.0).unwrap();
        assert!(part.eta_brake < 0.8 * best.eta_brake, "{}", part.eta_brake);
        // and at fixed speed the efficiency grows with the load (Fig. 4.1: most efficient at high torque)
        let at_speed: Vec<_> = map.iter().filter(|o| o.omega == best.omega && o.power > 0.0).collect();
        assert!(at_speed.windows(2).all(|w| w[1].eta_brake >= w[0].eta_brake - 1e-9));
    }

    #[test]
    fn the_steady_state_for_a_torque_inverts_the_map() {
        let p = p();
        for &(n, s) in &[(1500.0, 0.05), (3000.0, 0.2), (4500.0, 0.7)] {
            let op = steady_state(&p, rpm(n), s);
            let back = steady_state_for_torque(&p, rpm(n), op.torque, 1.0).unwrap();
            assert!((back.s_ice - s).abs() < 1e-6, "{} vs {s}", back.s_ice);
            assert!((back.p_im - op.p_im).abs() < 1e-3);
        }
        assert!(steady_state_for_torque(&p, rpm(2000.0), 500.0, 1.0).is_none());
    }

    #[test]
    fn optimal_line_is_monotone_and_beats_every_other_speed() {
        let p = p();
        let powers = linspace(2e3, 45e3, 44);
        let line = optimal_operating_line(&p, &powers, &default_line_speeds(), 1.0);
        assert!(line.len() >= 40, "{}", line.len());
        for w in line.windows(2) {
            assert!(w[1].point.omega >= w[0].point.omega, "speed falls from {} to {} W", w[0].power, w[1].power);
            assert!(w[1].point.fuel > w[0].point.fuel);
        }
        for o in &line {
            assert!((o.point.power - o.power).abs() < 1e-6 * o.power);
            for &n in &[1000.0, 2000.0, 3000.0, 4000.0, 5000.0] {
                if let Some(other) = steady_state_for_torque(&p, rpm(n), o.power / rpm(n), 1.0) {
                    assert!(other.fuel >= o.point.fuel - 1e-12);
                }
            }
        }
        let at20 = line.iter().find(|o| (o.power - 20e3).abs() < 1.0).unwrap();
        eprintln!(
            "optimal line at 20 kW: {:.0} rpm, {:.1} N.m, eta {:.3}, {:.3e} l/s (eq. 4.7: {:.3e} l/s)",
            to_rpm(at20.point.omega),
            at20.point.torque,
            at20.point.eta_brake,
            at20.point.fuel_volume * 1e3,
            thesis_linear_fuel_l_per_s(20e3)
        );
    }

    #[test]
    fn conventional_2_3_litre_engine_scales() {
        let small = p();
        let big = EngineParameters::with_displacement(2.3e-3);
        let ts = steady_state(&small, rpm(3500.0), 1.0).torque;
        let tb = steady_state(&big, rpm(3500.0), 1.0).torque;
        eprintln!("full load at 3500 rpm: 1.15 L {ts:.1} N.m, 2.3 L {tb:.1} N.m");
        assert!(tb / ts > 1.9 && tb / ts < 2.2, "{}", tb / ts);
    }

    #[test]
    fn steady_state_is_an_equilibrium_of_the_dynamics() {
        let p = p();
        let inp = on(0.15, rpm(2500.0));
        let mut e = Engine::new(p.clone(), inp).unwrap();
        let o0 = e.outputs(&inp);
        e.step(&inp, 2.0);
        let o1 = e.outputs(&inp);
        assert!((o1.torque - o0.torque).abs() < 1e-6 * o0.torque.abs());
        assert!((o0.lambda - 1.0).abs() < 1e-12);
        let ss = steady_state(&p, rpm(2500.0), 0.15);
        assert!((o1.torque - ss.torque).abs() < 1e-6 * ss.torque.abs());
        assert!((o0.m_at - o0.m_ac).abs() < 1e-9 * o0.m_ac);
    }

    #[test]
    fn manifold_time_constant_matches_the_linearisation() {
        let p = p();
        let omega = rpm(2000.0);
        let mut e = Engine::new(p.clone(), on(0.05, omega)).unwrap();
        let inp = on(0.052, omega);
        let p0 = e.x.p_im;
        let p_end = steady_pressure(&p, p.throttle_area(0.052), omega);
        // τ = (V_i / (R T_i)) / (∂m_ac/∂p − ∂m_at/∂p) at the new steady state
        let (_, dm_at) = p.m_at(p.throttle_area(0.052), p_end);
        let tau = p.v_i() / (p.r_air * p.t_im) / (p.c_ac(omega) - dm_at);
        let target = p0 + (1.0 - (-1.0f64).exp()) * (p_end - p0);
        let mut t = 0.0;
        let dt = 1e-4;
        while e.x.p_im < target {
            e.step(&inp, dt);
            t += dt;
        }
        eprintln!("manifold time constant at 2000 rpm: {t:.4} s (linearisation {tau:.4} s)");
        assert!((t - tau).abs() < 0.02 * tau + dt, "{t} vs {tau}");
    }

    #[test]
    fn one_second_step_is_as_accurate_as_fine_steps() {
        // A full throttle opening (the stiffest case: the manifold time constant falls below
        // 1 ms near full load) in one communication step of 1 s (1 ms sub-steps) against
        // 10 000 steps of 0.1 ms.
        let p = p();
        let inp = on(1.0, rpm(3000.0));
        let start = Engine::new(p, on(0.05, rpm(3000.0))).unwrap();
        let mut a = start.clone();
        let mut b = start.clone();
        a.step(&inp, 1.0);
        for _ in 0..10_000 {
            b.step(&inp, 1e-4);
        }
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        eprintln!(
            "1 s step vs 0.1 ms steps: p_im {:.1e}, m_fp {:.1e}, fuel {:.1e}, work {:.1e}, lambda_reg {:.1e}",
            rel(a.x.p_im, b.x.p_im),
            rel(a.x.m_fp, b.x.m_fp),
            rel(a.x.fuel_mass, b.x.fuel_mass),
            rel(a.x.work, b.x.work),
            rel(a.x.lambda_reg, b.x.lambda_reg)
        );
        assert!(rel(a.x.p_im, b.x.p_im) < 1e-6);
        assert!(rel(a.x.fuel_mass, b.x.fuel_mass) < 1e-4);
        assert!(rel(a.x.work, b.x.work) < 1e-4);
        assert!(rel(a.x.m_fp, b.x.m_fp) < 1e-4);
    }

    #[test]
    fn operating_line_tables_follow_the_line() {
        let p = p();
        let line = OperatingLine::default_for(&p).unwrap();
        assert!(line.max_power() > 50e3 && line.max_power() < 54e3, "{}", line.max_power());
        let direct = optimal_operating_line(&p, &[20e3], &default_line_speeds(), 1.0);
        assert!((line.omega.eval(20e3) - direct[0].point.omega).abs() < 1e-9);
        assert!((line.fuel.eval(20e3) - direct[0].point.fuel).abs() < 1e-15);
        // zero power: part load at the lowest speed, idle-like fuel flow
        assert!((to_rpm(line.omega.eval(0.0)) - 1000.0).abs() < 1e-6);
        assert!(line.fuel.eval(0.0) > 0.0 && line.torque.eval(0.0).abs() < 1e-9);
    }

    #[test]
    fn fuel_mass_balance_and_no_negative_fuel() {
        let p = p();
        let mut e = Engine::new(p.clone(), on(0.1, rpm(2000.0))).unwrap();
        let m_fp0 = e.x.m_fp;
        let mut burnt = 0.0;
        let seq = [(0.9, 2000.0, true), (0.0, 4000.0, true), (0.5, 400.0, true), (1.0, 3000.0, false), (0.3, 2500.0, true)];
        for &(s, n, on_) in &seq {
            let inp = EngineInputs { s_ice: s, omega: rpm(n), on: on_ };
            for _ in 0..2000 {
                let x0 = e.x;
                let o0 = e.outputs(&inp);
                e.step(&inp, 1e-3);
                let o1 = e.outputs(&inp);
                // trapezoidal ∫ m_fc: exact for Heun's stages up to the sub-step's O(dt³)
                burnt += 0.5e-3 * (o0.m_fc + o1.m_fc);
                assert!(o0.m_fi >= 0.0 && o0.m_fc >= 0.0 && e.x.m_fp >= 0.0);
                assert!(e.x.fuel_mass >= x0.fuel_mass);
                if !on_ {
                    assert_eq!(e.x.fuel_mass, x0.fuel_mass);
                }
            }
        }
        let balance = e.x.fuel_mass - (burnt + e.x.m_fp - m_fp0);
        assert!(balance.abs() < 1e-5 * e.x.fuel_mass, "{balance} of {}", e.x.fuel_mass);
    }

    #[test]
    fn lambda_excursion_decays_with_the_film_time_constant_in_open_loop() {
        // K_λ = 0: after the manifold has settled, 1/λ − 1 = (m_fc − m_fi)/m_fi decays as
        // exp(−t/τ_fp) (eq. 2.6 with a constant m_fi).
        let p = EngineParameters { k_lambda: 0.0, ..p() };
        let omega = rpm(2000.0);
        let mut e = Engine::new(p.clone(), on(0.05, omega)).unwrap();
        let inp = on(0.3, omega);
        let mut series = Vec::new();
        for k in 0..2000 {
            e.step(&inp, 1e-3);
            series.push(((k + 1) as f64 * 1e-3, e.outputs(&inp).lambda));
        }
        let peak = series.iter().map(|s| s.1).fold(0.0, f64::max);
        assert!(peak > 1.05 && peak < 1.0 / (1.0 - p.chi), "{peak}");
        let y = |t: f64| 1.0 - 1.0 / series[(t * 1e3) as usize - 1].1;
        let tau = (1.0 - 0.5) / (y(0.5) / y(1.0)).ln();
        assert!((tau - p.tau_fp).abs() < 0.01 * p.tau_fp, "{tau}");
    }

    #[test]
    fn closed_lambda_loop_returns_to_one() {
        let p = p();
        let omega = rpm(2000.0);
        let mut e = Engine::new(p, on(0.05, omega)).unwrap();
        let inp = on(0.3, omega);
        e.step(&inp, 5.0);
        let o = e.outputs(&inp);
        assert!((o.lambda - 1.0).abs() < 1e-3, "{}", o.lambda);
        assert!((e.x.lambda_reg - 1.0).abs() < 1e-2);
    }

    #[test]
    fn engine_off_burns_no_fuel_and_drags_only_while_spinning() {
        let p = p();
        let mut e = Engine::new(p, on(0.3, rpm(2000.0))).unwrap();
        let off = EngineInputs { s_ice: 0.8, omega: rpm(2000.0), on: false };
        e.step(&off, 3.0);
        let o = e.outputs(&off);
        assert!(!o.running && o.m_fi == 0.0 && o.torque < 0.0 && o.eta_brake == 0.0);
        let fuel = e.x.fuel_mass;
        e.step(&off, 3.0);
        assert_eq!(e.x.fuel_mass, fuel);
        let stopped = EngineInputs { omega: 0.0, ..off };
        assert_eq!(e.outputs(&stopped).torque, 0.0);
        let backwards = EngineInputs { omega: -10.0, ..off };
        assert_eq!(e.outputs(&backwards).torque, 0.0);
        // on, but below the minimum speed: no combustion
        let slow = on(1.0, rpm(450.0));
        let o = e.outputs(&slow);
        assert!(!o.running && o.m_fi == 0.0 && o.torque <= 0.0);
    }

    /// The ICE inertia of the thesis (Appendix A) [kg·m²]: the Driveline integrates the ICE
    /// speed with it.
    const I_ICE: f64 = 0.1;
    /// The documented starter: stall torque per litre [N·m/L] and free speed [rpm].
    const STALL_PER_LITRE: f64 = 20.0;
    const FREE_RPM: f64 = 1400.0;

    /// A start from standstill as the Driveline integrates it: `I_ice dω/dt = T_shaft`
    /// (explicit Euler over steps `h`, the engine stepped with the speed held), starter on.
    /// Rows: (t, ω, starter torque, shaft torque, injected fuel flow, running).
    fn start(p: &EngineParameters, s_ice: f64, h: f64, t_end: f64) -> Vec<(f64, f64, f64, f64, f64, bool)> {
        let mut inp = on(s_ice, 0.0);
        let mut e = Engine::new(p.clone(), inp).unwrap();
        let mut rows = Vec::new();
        let mut t = 0.0;
        while t < t_end {
            let o = e.outputs(&inp);
            let ts = e.starter_torque(&inp, true);
            let shaft = e.shaft_torque(&inp, true);
            assert_eq!(shaft, o.torque + ts);
            rows.push((t, inp.omega, ts, shaft, o.m_fi, o.running));
            e.step_with_starter(&inp, true, h);
            inp.omega += h * shaft / I_ICE;
            t += h;
        }
        rows
    }

    /// Drag bounds of the engine not running [N·m] from eqs. 2.9, 2.12, 2.13 written here:
    /// friction only (p_im = p_em, the least drag) and friction plus pumping against a full
    /// vacuum (p_im = 0, the most), faded below N_drag_ramp.
    fn drag_bounds(p: &EngineParameters, omega: f64) -> (f64, f64) {
        let bore = (4.0 * p.bore_stroke_ratio * p.v_d / (PI * f64::from(p.n_cyl))).cbrt();
        let mps = 2.0 * bore / p.bore_stroke_ratio * omega / (2.0 * PI);
        let k = p.xi_aux * (0.075 / bore).sqrt();
        let f0 = k * (0.464 + 0.0072 * mps.powf(1.8)) * p.pi_bl * 1e5;
        // BMEP (1 + 0.0215 k) = −(pumping + f0), T = V_d BMEP / (4π)
        let t = |pump: f64| p.v_d * (pump + f0) / (1.0 + 0.0215 * k) / (4.0 * PI);
        let fade = (omega / p.omega_drag_ramp).min(1.0);
        (t(0.0) * fade, t(p.p_em) * fade)
    }

    /// Time to reach `omega_end` from standstill with the linear starter characteristic
    /// written here minus a drag `d(ω)`: t = ∫ I dω / (T_stall (1 − ω/ω_free) − d(ω)),
    /// midpoint rule; infinite if the net torque is not positive on the way.
    fn start_time_bound(p: &EngineParameters, omega_end: f64, d: impl Fn(f64) -> f64) -> f64 {
        let n = 20_000;
        let dw = omega_end / f64::from(n);
        let stall = STALL_PER_LITRE * 1e3 * p.v_d;
        (0..n)
            .map(|k| {
                let w = (f64::from(k) + 0.5) * dw;
                let net = stall * (1.0 - w / rpm(FREE_RPM)) - d(w);
                if net > 0.0 { I_ICE * dw / net } else { f64::INFINITY }
            })
            .sum()
    }

    #[test]
    fn starter_torque_falls_linearly_from_stall_to_zero_at_the_free_speed() {
        for litres in [1.15, 2.3] {
            let p = EngineParameters::with_displacement(litres * 1e-3);
            // the documented rule: 20 N.m per litre, free speed 1400 rpm
            let stall = STALL_PER_LITRE * litres;
            assert!((p.starter_stall_torque() - stall).abs() < 1e-9);
            for n in [0.0, 100.0, 300.0, 500.0, 900.0, 1399.0] {
                let t = p.starter_torque(rpm(n), true);
                assert!((t - stall * (1.0 - n / FREE_RPM)).abs() < 1e-9, "{n} rpm: {t}");
                assert!(p.starter_cranking(rpm(n), true) && !p.starter_cranking(rpm(n), false));
                assert_eq!(p.starter_torque(rpm(n), false), 0.0);
            }
            // overrunning clutch: never a negative torque, disengaged at and above the free speed
            for n in [1400.0, 1401.0, 2000.0, 6000.0] {
                assert_eq!(p.starter_torque(rpm(n), true), 0.0);
                assert!(!p.starter_cranking(rpm(n), true));
            }
            // a negative speed counts as standstill: the stall torque
            assert!((p.starter_torque(-5.0, true) - stall).abs() < 1e-9);
            // the peak mechanical power T_stall ω_free / 4 at half the free speed: the power
            // class of 12 V starters for these displacements (0.84 and 1.69 kW)
            let p_max = p.starter_torque(rpm(FREE_RPM / 2.0), true) * rpm(FREE_RPM / 2.0);
            assert!((p_max - stall * rpm(FREE_RPM) / 4.0).abs() < 1e-9);
            eprintln!("starter for {litres} L: stall {stall:.1} N.m, peak power {:.2} kW", p_max / 1e3);
            assert!(p_max > 0.7e3 * litres && p_max < 0.75e3 * litres);
        }
    }

    #[test]
    fn drag_torque_of_the_cranked_engine_at_low_speed() {
        // The drag the starter must overcome, throttle closed (S_ice = 0, the leakage area)
        // and open (S_ice = 1), in the manifold's steady state at each speed, between the
        // bounds of friction alone and friction plus pumping against a vacuum.
        for litres in [1.15, 2.3] {
            let p = EngineParameters::with_displacement(litres * 1e-3);
            for n in [300.0, 400.0, 490.0] {
                let (lo, hi) = drag_bounds(&p, rpm(n));
                let mut row = Vec::new();
                for s in [0.0, 1.0] {
                    let inp = EngineInputs { s_ice: s, omega: rpm(n), on: true };
                    let mut e = Engine::new(p.clone(), inp).unwrap();
                    // not running below N_min: the state of a cranked engine (no fuel)
                    let crank = inp;
                    e.step(&crank, 5.0);
                    let drag = -e.outputs(&crank).torque;
                    assert!(drag >= lo - 1e-9 && drag <= hi + 1e-9, "{litres} L {n} rpm S {s}: {drag} not in [{lo}, {hi}]");
                    row.push(drag);
                }
                eprintln!(
                    "{litres} L at {n} rpm: drag {:.2} N.m closed, {:.2} N.m open (bounds {lo:.2} .. {hi:.2}); starter {:.2} N.m",
                    row[0],
                    row[1],
                    p.starter_torque(rpm(n), true)
                );
                assert!(row[0] > row[1]);
            }
        }
    }

    #[test]
    fn the_starter_brings_the_engine_to_n_min_within_the_time_its_torque_curve_predicts() {
        for litres in [1.15, 2.3] {
            let p = EngineParameters::with_displacement(litres * 1e-3);
            let (lo_bound, hi_bound) = (
                start_time_bound(&p, p.omega_min, |w| drag_bounds(&p, w).0),
                start_time_bound(&p, p.omega_min, |w| drag_bounds(&p, w).1),
            );
            for s_ice in [0.0, 0.1, 1.0] {
                let h = 1e-3;
                let rows = start(&p, s_ice, h, 2.0);
                let i = rows.iter().position(|r| r.5).unwrap();
                let t_run = rows[i].0;
                eprintln!(
                    "{litres} L, S_ice {s_ice}: N_min reached after {t_run:.3} s (bounds {lo_bound:.3} .. {hi_bound:.3} s), \
                     speed after 2 s {:.0} rpm",
                    to_rpm(rows.last().unwrap().1)
                );
                // within the bounds of the starter curve minus the least and the most drag
                // (the explicit speed integration may lag by a step)
                assert!(t_run >= lo_bound - h && t_run <= hi_bound + 2.0 * h, "{t_run}");
                // a realistic start time (the 2.3 L engine is faster: the thesis's one I_ice
                // for both displacements)
                assert!(t_run > 0.15 && t_run < 1.0, "{t_run}");
                // no fuel until N_min, then the engine runs
                assert!(rows[..i].iter().all(|r| r.4 == 0.0 && !r.5 && r.1 < p.omega_min));
                assert!(rows[i].4 > 0.0);
                // the starter torque follows its curve while cranking, and is 0 above the free speed
                for r in &rows {
                    let expected =
                        if r.1 < rpm(FREE_RPM) { STALL_PER_LITRE * litres * (1.0 - r.1 / rpm(FREE_RPM)) } else { 0.0 };
                    assert!((r.2 - expected).abs() < 1e-9 && r.2 >= 0.0);
                }
            }
        }
    }

    #[test]
    fn starter_work_is_the_integral_of_its_power_and_not_engine_work() {
        let p = p();
        let mut inp = on(0.1, 0.0);
        let mut e = Engine::new(p, inp).unwrap();
        let mut reference = 0.0;
        let h = 1e-3;
        for k in 0..1500 {
            let starter = k < 1200;
            let ts = e.starter_torque(&inp, starter);
            let shaft = e.shaft_torque(&inp, starter);
            let work0 = e.x.work;
            let o = e.outputs(&inp);
            e.step_with_starter(&inp, starter, h);
            reference += ts * inp.omega * h; // ∫ T ω dt with the speed held over the step
            // the brake work integrates the engine's own power only
            assert!((e.x.work - work0 - h * o.power).abs() < 0.05 * h * o.power.abs() + 1e-9);
            inp.omega += h * shaft / I_ICE;
        }
        assert!(reference > 100.0, "{reference}");
        assert!((e.x.starter_work - reference).abs() < 1e-9 * reference);
        // off: no more starter work
        let w = e.x.starter_work;
        e.step_with_starter(&inp, false, 0.5);
        assert_eq!(e.x.starter_work, w);
    }

    #[test]
    fn csv_writers_write_a_header_and_a_line_per_point() {
        let p = p();
        let map = engine_map(&p, &[rpm(2000.0), rpm(3000.0)], &[0.0, 0.5, 1.0]);
        let mut buf = Vec::new();
        write_map_csv(&mut buf, &map).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(text.lines().count(), 7);
        assert!(text.starts_with("speed_rpm,"));
        assert_eq!(text.lines().nth(1).unwrap().split(',').count(), 12);
        let line = optimal_operating_line(&p, &[10e3, 20e3], &default_line_speeds(), 1.0);
        let mut buf = Vec::new();
        write_optimal_line_csv(&mut buf, &line).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert_eq!(text.lines().nth(2).unwrap().split(',').count(), 14);
    }
}
