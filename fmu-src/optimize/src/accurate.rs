//! The more accurate model that is still convex (thesis §5.2 "a more accurate model, that is
//! still convex"):
//!
//! - fuel ψ(P_ice): the lower convex hull (a max of affine pieces, simplified to within
//!   1e-6 l/s) of the Engine's own
//!   fuel-optimal operating line (`hev_physics::engine::OperatingLine`, the steady state of
//!   eqs. 2.4–2.13 at the best speed for each power; the thesis's η_ice(P_ice) of eq. 4.6);
//! - the EM with a constant efficiency η_em both ways (terminal power P_t = P_em/η_em
//!   motoring, η_em P_em generating);
//! - the battery with its internal resistance (eq. 2.16 with a constant source voltage U):
//!   P_t = U I − R I², so the SOC-changing power P_batt = U I is a convex function of P_em;
//!   the current limits bound P_batt = U I; SOC dynamics dSOC/dt = −P_batt/(Q_max U)
//!   (eq. 2.17, coulombic efficiency 1 as the Battery FMU's default).
//!
//! [`AccurateModel`] is also a [`Plant`] with the exact curves, for DP, ECMS and MPC; the DP
//! may also let the engine stop at P_ice = 0, which is not convex. The convex programs on it
//! (an LP with tangents, an SOCP) are in [`crate::convex`]; the model with the
//! ElectricMachine's DC machine in [`crate::machine`].
use crate::model::MODULE_NOMINAL_V;
use crate::plant::Plant;
use hev_physics::battery::BatteryParameters;
use hev_physics::engine::{EngineParameters, OperatingLine};
use hev_physics::table::Table1D;


/// An affine piece a + b x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    pub a: f64,
    pub b: f64,
}

impl Affine {
    pub fn eval(&self, x: f64) -> f64 {
        self.a + self.b * x
    }
}

/// The pieces of the lower convex hull of points (x sorted increasing): the largest convex
/// function below all points, as a max of affine functions.
pub fn lower_convex_hull(x: &[f64], y: &[f64]) -> Vec<Affine> {
    simplified_convex_hull(x, y, -1.0)
}

/// The vertices of the lower convex hull (x sorted increasing).
fn hull_vertices(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for (&xi, &yi) in x.iter().zip(y) {
        while hull.len() >= 2 {
            let (x1, y1) = hull[hull.len() - 2];
            let (x2, y2) = hull[hull.len() - 1];
            if (y2 - y1) * (xi - x1) >= (yi - y1) * (x2 - x1) {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push((xi, yi));
    }
    hull
}

/// The lower convex hull with fewer pieces: a vertex is dropped while the chord that replaces
/// it stays within `tol` above every dropped vertex. The result is still convex, at or above
/// the hull by at most `tol`, and equal to it at the kept vertices (both ends are kept).
pub fn simplified_convex_hull(x: &[f64], y: &[f64], tol: f64) -> Vec<Affine> {
    let v = hull_vertices(x, y);
    if v.len() < 2 {
        return Vec::new();
    }
    let mut kept = vec![v[0]];
    let mut i = 0;
    // (a negative tolerance keeps every vertex: the exact hull)
    while i < v.len() - 1 {
        let mut j = i + 1;
        while j + 1 < v.len() {
            let (a, b) = (v[i], v[j + 1]);
            let ok = v[i + 1..=j].iter().all(|&(px, py)| a.1 + (b.1 - a.1) * (px - a.0) / (b.0 - a.0) - py <= tol);
            if !ok {
                break;
            }
            j += 1;
        }
        kept.push(v[j]);
        i = j;
    }
    kept.windows(2)
        .map(|w| {
            let b = (w[1].1 - w[0].1) / (w[1].0 - w[0].0);
            Affine { a: w[0].1 - b * w[0].0, b }
        })
        .collect()
}

/// Tolerance of the fuel hull's simplification [l/s] (0.05 % of the fuel rate at 20 kW).
pub const HULL_TOL_L_PER_S: f64 = 1e-6;

/// Max of affine pieces.
pub fn max_affine(pieces: &[Affine], x: f64) -> f64 {
    pieces.iter().map(|p| p.eval(x)).fold(f64::NEG_INFINITY, f64::max)
}

/// Which fuel curve a [`Plant`] evaluation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FuelCurve {
    /// The convex hull (what the LP optimizes).
    Hull,
    /// The operating line itself (linear interpolation of the engine's steady states).
    Line,
}

/// The accurate quasi-static model.
#[derive(Debug, Clone, PartialEq)]
pub struct AccurateModel {
    pub ts: f64,
    /// Source voltage U \[V\] (the thesis's constant 273.6 V).
    pub u: f64,
    pub capacity_ah: f64,
    /// Pack resistance \[Ω\] while discharging / charging.
    pub r_discharge: f64,
    pub r_charge: f64,
    pub eta_em: f64,
    pub i_discharge_max: f64,
    pub i_charge_max: f64,
    pub soc_min: f64,
    pub soc_max: f64,
    pub soc_start: f64,
    pub p_ice_max: f64,
    /// Fuel [l/s] over P_ice \[W\] along the optimal operating line.
    pub line: Table1D,
    /// Engine speed [rad/s] over P_ice \[W\] along the same line.
    pub line_omega: Table1D,
    /// Its lower convex hull, simplified to within [`HULL_TOL_L_PER_S`].
    pub hull: Vec<Affine>,
    pub fuel_curve: FuelCurve,
    pub engine_can_stop: bool,
}

impl AccurateModel {
    /// The defaults: the 1.15 L engine of `EngineParameters::default()`, the battery of
    /// `BatteryParameters::default()` (38 modules, 0.030 / 0.020 Ω each, 80 / 50 A),
    /// U = 273.6 V, η_em = 0.9 (a typical permanent-magnet machine of this size; the thesis
    /// gives none for its "more accurate model"), SOC window of the battery defaults.
    pub fn default_for(ts: f64) -> Result<Self, String> {
        let e = EngineParameters::default();
        let line = OperatingLine::default_for(&e)?;
        let to_l = 1e3 / e.rho_fuel;
        let fuel = Table1D::new(line.fuel.x().to_vec(), line.fuel.y().iter().map(|m| m * to_l).collect())?;
        let hull = simplified_convex_hull(fuel.x(), fuel.y(), HULL_TOL_L_PER_S);
        let b = BatteryParameters::default();
        let n = f64::from(b.n_modules);
        Ok(AccurateModel {
            ts,
            u: MODULE_NOMINAL_V * n,
            capacity_ah: b.capacity_ah,
            r_discharge: n * b.r_module_discharge,
            r_charge: n * b.r_module_charge,
            eta_em: 0.9,
            i_discharge_max: b.i_discharge_max,
            i_charge_max: b.i_charge_max,
            soc_min: b.soc_min,
            soc_max: b.soc_max,
            soc_start: 0.6,
            p_ice_max: line.max_power(),
            line_omega: line.omega.clone(),
            line: fuel,
            hull,
            fuel_curve: FuelCurve::Hull,
            engine_can_stop: false,
        })
    }

    /// Terminal power for an EM power.
    pub fn terminal_power(&self, p_em: f64) -> f64 {
        if p_em >= 0.0 { p_em / self.eta_em } else { p_em * self.eta_em }
    }

    /// Battery current for a terminal power: U I − R I² = P_t (the smaller root).
    pub fn current(&self, p_t: f64) -> Option<f64> {
        let r = if p_t >= 0.0 { self.r_discharge } else { self.r_charge };
        if r <= 0.0 {
            return Some(p_t / self.u);
        }
        let disc = self.u * self.u - 4.0 * r * p_t;
        (disc >= 0.0).then(|| 2.0 * p_t / (self.u + disc.sqrt()))
    }

    /// P_batt = U I(P_t(P_em)): convex and increasing.
    pub fn battery_power_exact(&self, p_em: f64) -> f64 {
        self.current(self.terminal_power(p_em)).map_or(f64::INFINITY, |i| self.u * i)
    }

    /// The most ICE power on the operating line at an engine speed of at most `omega` \[W\]
    /// (the line's speed grows with its power; 0 below its lowest speed).
    pub fn line_power_at_speed(&self, omega: f64) -> f64 {
        let (x, y) = (self.line_omega.x(), self.line_omega.y());
        let mut best = 0.0;
        for i in 0..x.len() {
            if y[i] <= omega {
                best = x[i];
            } else {
                if i > 0 && y[i] > y[i - 1] {
                    best = x[i - 1] + (x[i] - x[i - 1]) * (omega - y[i - 1]) / (y[i] - y[i - 1]);
                }
                break;
            }
        }
        best.min(self.p_ice_max)
    }

    /// The most propulsion power the ICE and the EM give together \[W\].
    pub fn max_propulsion_power(&self) -> f64 {
        self.p_ice_max + self.em_range().1
    }

    /// The EM power range the current limits allow.
    pub fn em_range(&self) -> (f64, f64) {
        let pt_max = self.u * self.i_discharge_max - self.r_discharge * self.i_discharge_max.powi(2);
        let pt_min = -(self.u * self.i_charge_max + self.r_charge * self.i_charge_max.powi(2));
        (pt_min / self.eta_em, pt_max * self.eta_em)
    }

    /// Tangents of P_batt(P_em) at `n` points over the EM range on each side of 0 (and the
    /// two lines through 0).
    pub fn battery_tangents(&self, n: usize) -> Vec<Affine> {
        let (lo, hi) = self.em_range();
        let mut t = Vec::new();
        let h = 1e-3;
        for side in [lo, hi] {
            for k in 0..=n {
                let x = side * k as f64 / n as f64;
                // one-sided derivative away from 0
                let s = if side < 0.0 { -1.0 } else { 1.0 };
                let x0 = if k == 0 { 0.0 } else { x };
                let d = if k == 0 {
                    (self.battery_power_exact(s * h) - self.battery_power_exact(0.0)) / (s * h)
                } else {
                    (self.battery_power_exact(x0 + h) - self.battery_power_exact(x0 - h)) / (2.0 * h)
                };
                let y = self.battery_power_exact(x0);
                t.push(Affine { a: y - d * x0, b: d });
            }
        }
        t
    }

    pub fn energy_capacity_j(&self) -> f64 {
        self.capacity_ah * 3600.0 * self.u
    }
}

impl Plant for AccurateModel {
    fn ts(&self) -> f64 {
        self.ts
    }
    fn energy_capacity(&self) -> f64 {
        self.energy_capacity_j()
    }
    fn p_em_range(&self) -> (f64, f64) {
        self.em_range()
    }
    fn p_ice_max(&self) -> f64 {
        self.p_ice_max
    }
    fn soc_range(&self) -> (f64, f64) {
        (self.soc_min, self.soc_max)
    }
    fn battery_power(&self, p_em: f64) -> f64 {
        self.battery_power_exact(p_em)
    }
    fn em_for_battery_power(&self, p_batt: f64) -> Option<f64> {
        let i = p_batt / self.u;
        if i > self.i_discharge_max * (1.0 + 1e-12) || i < -self.i_charge_max * (1.0 + 1e-12) {
            return None;
        }
        let r = if i >= 0.0 { self.r_discharge } else { self.r_charge };
        let p_t = self.u * i - r * i * i;
        Some(if p_t >= 0.0 { p_t * self.eta_em } else { p_t / self.eta_em })
    }
    fn fuel_rate(&self, p_ice: f64) -> f64 {
        match self.fuel_curve {
            FuelCurve::Hull => max_affine(&self.hull, p_ice),
            FuelCurve::Line => self.line.eval(p_ice),
        }
    }
    fn engine_can_stop(&self) -> bool {
        self.engine_can_stop
    }
}
