//! The engine's parameters (SI units) and the terms of its equations that depend on them
//! only: the volumetric efficiency and the air flow into the cylinders (eq. 2.4), the throttle
//! flow (Eriksson & Nielsen, ch. 7), the indicated gross efficiency (eq. 2.10), the FMEP
//! (eqs. 2.11–2.12) and BMEP in closed form (eqs. 2.8–2.13).

use super::starter::{STARTER_FREE_SPEED, STARTER_TORQUE_PER_LITRE};
use super::{N_R, rpm, to_rpm};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Below this pressure ratio's distance from 1 (Π > `PI_LI`) the throttle flow function is
/// linear in Π (Eriksson & Nielsen's `Π_li`), so that dΨ/dΠ stays finite at Π = 1.
pub const PI_LI: f64 = 0.99;

/// Engine parameters (SI units). Defaults: the 1.15 L engine of the thesis's hybrids; see the
/// Engine FMU's model description and documentation for each source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineParameters {
    /// Displacement V_d \[m³\] (eq. 2.4, 2.9, 2.11, 2.13).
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
    /// Intake manifold temperature T_i \[K\] (isothermal, eq. 2.4, 2.5).
    pub t_im: f64,
    /// Ambient pressure and temperature upstream of the throttle \[Pa\], \[K\].
    pub p_amb: f64,
    pub t_amb: f64,
    /// Exhaust manifold pressure p_em \[Pa\] (eq. 2.9).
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
    /// Fuel puddle evaporation time constant τ_fp \[s\] (eq. 2.6).
    pub tau_fp: f64,
    /// Integral gain of the λ controller, dλ_reg/dt = k_lambda (λ_measured − 1) [1/s].
    pub k_lambda: f64,
    /// Time constant of the λ sensor \[s\].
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

    /// Bore B \[m\]: V_d / n_cyl = π B² S / 4 with S = B / (bore/stroke).
    pub fn bore(&self) -> f64 {
        (4.0 * self.bore_stroke_ratio * self.v_d / (PI * f64::from(self.n_cyl))).cbrt()
    }

    /// Stroke S \[m\].
    pub fn stroke(&self) -> f64 {
        self.bore() / self.bore_stroke_ratio
    }

    /// Intake manifold volume V_i \[m³\].
    pub fn v_i(&self) -> f64 {
        self.v_i_rel * self.v_d
    }

    /// Effective throttle area at full opening \[m²\].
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

    /// Effective throttle area A_th(S_ice) \[m²\]: leakage at 0, `A_th_max` at 1.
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

    /// The FMEP of eq. 2.12 written as `fmep = f0 + f1 · BMEP` at a speed: (f0 \[Pa\], f1 [-]).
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

/// BMEP \[Pa\] from eqs. 2.8–2.13 in closed form. With W = V_d·BMEP (2.13 and 2.8:
/// V_d BMEP = W_ig − W_p − W_f), W_p = V_d (p_em − p_im) (2.9) and
/// W_f = V_d (f0 + f1 BMEP) (2.11, 2.12) the relation is linear in BMEP:
/// `BMEP = (W_ig / V_d − (p_em − p_im) − f0) / (1 + f1)`.
pub fn bmep(p: &EngineParameters, w_ig: f64, p_im: f64, omega: f64) -> f64 {
    let (f0, f1) = p.fmep_coefficients(omega);
    (w_ig / p.v_d - (p.p_em - p_im) - f0) / (1.0 + f1)
}
