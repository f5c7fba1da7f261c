//! The online MPC's convex program solved through its structure: one state (SOC), one
//! coupling constraint (the window's SOC budget), everything else separable per sample.
//!
//! The program is the SOCP of [`crate::convex`] (`solve_interval_socp`,
//! `solve_interval_socp_machine`): minimise T_s Σ ψ(P_ice,k) (thesis eqs. 4.8/4.10 with the
//! accurate fuel hull ψ, a max of affine pieces) subject to, per sample, P_ice + P_em ≥ P_prop
//! (eq. 4.1 with P_brake ≤ 0), 0 ≤ P_ice ≤ P_ice,max,k, P_em within the sample's EM range, the
//! battery power P_batt ≥ g_k(P_em) (eq. 2.16 with the terminal power of the EM: constant η_em,
//! or the DC machine's P_t = P_em + a_k P_em², eq. 2.15 in steady state), the SOC dynamics
//! SOC_{k+1} = SOC_k − T_s P_batt,k / (Q_max U) (eqs. 4.3/2.17) and SOC_n = SOC_end (eq. 4.4).
//!
//! Eliminating the SOC, the only coupling is the budget Σ_k T_s P_batt,k = (SOC_0 − SOC_end) Q_max U
//! (the intermediate SOC bounds are checked afterwards; if one binds the caller falls back to
//! the general solver). The Lagrangian with one multiplier μ [l/J] of the budget separates
//! (Boyd & Vandenberghe, *Convex Optimization*, 2004, §5.1.6 and §5.5.3: strong duality holds,
//! Slater's condition being the existence of a strictly feasible point): per sample
//!
//!   min over P_em of  h_k(P_em) = ψ(max(0, P_prop,k − P_em)) + μ g_k(P_em),
//!
//! which is ECMS with the equivalence factor μ/ψ′ (the thesis's §5.2 "equivalent fuel" cost;
//! Paganelli et al. 2002). Because g_k is strictly convex (the battery's R I² and the machine's
//! copper loss) each h_k has a unique minimiser P*_k(μ) for μ > 0, continuous and non-increasing
//! in μ, so Σ_k g_k(P*_k(μ)) = budget is a 1-D monotone root find; P*_k(μ*) is then the unique
//! optimum of the program (the KKT conditions of the SOCP hold with the budget's multiplier μ*).
//!
//! On each affine piece j of ψ (slope s_j) the stationarity s_j = μ g′(P) is solved in closed
//! form (below); the piece holding the optimum follows from the thresholds μ ≥ s_j / g′(r_j),
//! r_j the piece's right end in P_em, which are independent of μ and computed once.
//!
//! The cases the dual cannot answer uniquely are handed back to the caller (`Delegate`):
//! μ* = 0 (the window must spend more charge than it can use: where it is wasted is not
//! unique), an intermediate SOC bound that binds, and budgets within rounding of the feasible
//! set's edge.

#![allow(clippy::needless_range_loop)] // index loops over the samples read as the equations do

use crate::convex::{AccurateModel, Affine};
use crate::machine::MachinePlant;
use crate::model::Split;
use crate::plant::Plant;

/// The battery (eq. 2.16 with constant source voltage U): P_t = U I − R I², R by the sign.
#[derive(Debug, Clone, Copy)]
struct Battery {
    u: f64,
    r_discharge: f64,
    r_charge: f64,
}

/// One sample of the window.
#[derive(Debug, Clone, Copy)]
struct Sample {
    p_prop: f64,
    /// Where the optimum can lie for μ > 0: P_em ∈ [lo, right] (see [`prepare`]).
    lo: f64,
    right: f64,
    /// The EM's upper limit (the waste side, for the feasibility test).
    hi: f64,
    /// P_t = e P + a P² (e_pos for P ≥ 0, e_neg below).
    e_pos: f64,
    e_neg: f64,
    a: f64,
    /// This sample's pieces in `Window::segs`.
    first: usize,
    end: usize,
}

/// A piece of ψ over an interval of P_em, with its threshold μ ≥ s / g′(r⁻).
#[derive(Debug, Clone, Copy)]
struct Seg {
    s: f64,
    l: f64,
    r: f64,
    threshold: f64,
}

/// What the structured solver concluded.
#[derive(Debug, Clone)]
pub enum Outcome {
    Solved(BudgetSolution),
    /// No feasible point (the general solver reports the same).
    Infeasible,
    /// The structure gives no unique answer here; solve the general program.
    Delegate(&'static str),
    /// The window must spend more charge than it can use (μ* = 0): its optimum is not unique
    /// (where the surplus is burnt), but its first element is (see `waste`).
    First { p_ice: f64, p_em: f64, p_brake: f64 },
}

/// μ* = 0: every optimum has each sample at its fuel minimum P_em ≥ right_k (otherwise more EM
/// power there, paid from the surplus, would save fuel), and burns the rest of the budget where
/// fuel is flat (P_em in [right_k, hi_k], or the SOCP's relaxation slack P_batt > g(P_em),
/// up to U I_d,max per sample). The first element is therefore unique when the first sample's
/// flat part is a point (right_0 = hi_0: the EM at its limit, or at rest); else delegated.
fn waste(w: &Window, b: f64) -> Outcome {
    let n = w.samples.len() as f64;
    let most = n * w.battery.u * w.i_discharge_max;
    if b > most * (1.0 + 1e-9) {
        return Outcome::Infeasible;
    }
    if b > most * (1.0 - 1e-9) {
        return Outcome::Delegate("the budget at the edge of the feasible set (all discharging)");
    }
    let s0 = &w.samples[0];
    if s0.hi - s0.right > 1e-9 * (1.0 + s0.hi.abs()) {
        return Outcome::Delegate("the window must waste charge (multiplier 0) and its first element is not unique");
    }
    let p_em = s0.right;
    let p_ice = (s0.p_prop - p_em).max(0.0);
    Outcome::First { p_ice, p_em, p_brake: (s0.p_prop - p_ice - p_em).min(0.0) }
}

/// A solution with its multiplier.
#[derive(Debug, Clone)]
pub struct BudgetSolution {
    pub split: Split,
    /// Battery power per sample \[W\] (on the exact curve).
    pub p_batt: Vec<f64>,
    /// The budget's multiplier μ* [l/J of battery energy].
    pub mu: f64,
    /// The dual bound D(μ*) \[l\] (the Lagrangian's minimum): fuel − dual is the duality gap.
    pub dual: f64,
    /// Root-find iterations.
    pub iterations: u32,
}

impl Battery {
    fn r(&self, p: f64) -> f64 {
        if p >= 0.0 { self.r_discharge } else { self.r_charge }
    }
}

impl Sample {
    fn e(&self, p: f64) -> f64 {
        if p >= 0.0 { self.e_pos } else { self.e_neg }
    }
    fn terminal(&self, p: f64) -> f64 {
        self.e(p) * p + self.a * p * p
    }
    /// P_batt = U I with U I − R I² = P_t (the smaller root; `AccurateModel::current`).
    fn battery_power(&self, b: &Battery, p: f64) -> f64 {
        let pt = self.terminal(p);
        let r = b.r(p);
        if r <= 0.0 {
            return pt;
        }
        let disc = (b.u * b.u - 4.0 * r * pt).max(0.0);
        b.u * 2.0 * pt / (b.u + disc.sqrt())
    }
    /// g′(P) = U (e + 2 a P) / √(U² − 4 R P_t); at P = 0 the left (`left`) or right derivative.
    fn slope(&self, b: &Battery, p: f64, left: bool) -> f64 {
        let pos = p > 0.0 || (p == 0.0 && !left);
        let (e, r) = if pos { (self.e_pos, b.r_discharge) } else { (self.e_neg, b.r_charge) };
        let pt = e * p + self.a * p * p;
        let disc = (b.u * b.u - 4.0 * r * pt).max(0.0);
        b.u * (e + 2.0 * self.a * p) / disc.sqrt()
    }
    /// The P with g′(P) = d ≥ 0 (closed form): squaring U (e + 2aP) = d √(U² − 4R(eP + aP²))
    /// gives 4aK P² + 4eK P + U²(e² − d²) = 0, K = aU² + Rd², whose root on the branch
    /// e + 2aP ≥ 0 is P = U²(d² − e²) / (2K (e + √(e² + aU²(d² − e²)/K))).
    fn slope_inverse(&self, b: &Battery, d: f64) -> f64 {
        let (e, r) = if d > self.e_pos {
            (self.e_pos, b.r_discharge)
        } else if d < self.e_neg {
            (self.e_neg, b.r_charge)
        } else {
            return 0.0; // within the kink of g at 0 (η_em one way, 1/η_em the other)
        };
        let k = self.a * b.u * b.u + r * d * d;
        let num = b.u * b.u * (d * d - e * e);
        if k <= 0.0 {
            return if num > 0.0 { f64::INFINITY } else { f64::NEG_INFINITY };
        }
        let root = (e * e + self.a * b.u * b.u * (d * d - e * e) / k).max(0.0).sqrt();
        num / (2.0 * k * (e + root))
    }
}

/// The upper envelope of affine pieces on [0, ∞) as (slope, intercept, right end in P_ice),
/// slopes increasing (the hull of `convex::simplified_convex_hull` already is one; this also
/// drops pieces that are never the maximum).
fn envelope(pieces: &[Affine]) -> Vec<(f64, f64, f64)> {
    let mut p: Vec<Affine> = pieces.iter().copied().filter(|a| a.a.is_finite() && a.b.is_finite()).collect();
    p.sort_by(|x, y| x.b.total_cmp(&y.b).then(x.a.total_cmp(&y.a)));
    // equal slopes: keep the highest
    let mut q: Vec<Affine> = Vec::with_capacity(p.len());
    for a in p {
        if let Some(last) = q.last_mut()
            && last.b == a.b
        {
            *last = a;
            continue;
        }
        q.push(a);
    }
    // lines sorted by slope; piece i is the max on [x_{i-1}, x_i], x = crossing with the next
    let mut env: Vec<(Affine, f64)> = Vec::new(); // (piece, left end)
    for a in q {
        loop {
            let Some(&(last, start)) = env.last() else {
                env.push((a, f64::NEG_INFINITY));
                break;
            };
            let x = (last.a - a.a) / (a.b - last.b);
            if x <= start {
                env.pop();
            } else {
                env.push((a, x));
                break;
            }
        }
    }
    // only what is the maximum somewhere on [0, ∞)
    let mut out = Vec::new();
    for (i, &(a, _)) in env.iter().enumerate() {
        let right = env.get(i + 1).map_or(f64::INFINITY, |n| n.1);
        if right > 0.0 {
            out.push((a.b, a.a, right));
        }
    }
    out
}

/// The window in the solver's terms.
struct Window {
    battery: Battery,
    samples: Vec<Sample>,
    segs: Vec<Seg>,
    /// ψ's envelope (slope, intercept, right end) for the fuel.
    psi: Vec<(f64, f64, f64)>,
    ts: f64,
    capacity_j: f64,
    soc_min: f64,
    soc_max: f64,
    i_discharge_max: f64,
}

impl Window {
    fn fuel_rate(&self, p_ice: f64) -> f64 {
        self.psi.iter().map(|&(s, a, _)| a + s * p_ice).fold(f64::NEG_INFINITY, f64::max)
    }

    /// P*_k(μ) for μ > 0.
    fn p_star(&self, k: usize, mu: f64) -> f64 {
        let sm = &self.samples[k];
        for sg in &self.segs[sm.first..sm.end] {
            if mu >= sg.threshold {
                let c = sm.slope_inverse(&self.battery, sg.s / mu);
                return c.min(sg.r).max(sg.l);
            }
        }
        sm.right
    }

    /// Σ_k g_k(P*_k(μ)) [W].
    fn spent(&self, mu: f64) -> f64 {
        (0..self.samples.len()).map(|k| self.samples[k].battery_power(&self.battery, self.p_star(k, mu))).sum()
    }
}

/// Builds the window: `ranges[k]` = (P_em lo, hi, P_ice max, a_k, e_pos, e_neg). Returns
/// `Err(Outcome)` for a sample without a feasible point (or at its edge).
fn prepare(
    m: &AccurateModel,
    p_prop: &[f64],
    ranges: impl Iterator<Item = (f64, f64, f64, f64, f64, f64)>,
) -> Result<Window, Box<Outcome>> {
    let battery = Battery { u: m.u, r_discharge: m.r_discharge, r_charge: m.r_charge };
    let psi = envelope(&m.hull);
    if psi.is_empty() {
        return Err(Box::new(Outcome::Delegate("no fuel curve")));
    }
    let mut samples = Vec::with_capacity(p_prop.len());
    let mut segs = Vec::with_capacity(4 * p_prop.len());
    for (&pp, (lo, hi, ice_max, a, e_pos, e_neg)) in p_prop.iter().zip(ranges) {
        // P_ice = P_prop − P_em ≤ P_ice,max; below −e/(2a) the terminal power would grow again
        // as P_em falls (never optimal for μ > 0: more fuel and more battery power)
        let mut l = lo.max(pp - ice_max);
        if a > 0.0 {
            l = l.max(-e_neg / (2.0 * a));
        }
        let tol = 1e-9 * (1.0 + hi.abs() + lo.abs() + pp.abs());
        if l > hi + tol {
            return Err(Box::new(Outcome::Infeasible));
        }
        if l > hi - tol && hi > lo + tol {
            return Err(Box::new(Outcome::Delegate("a sample at the edge of its feasible set")));
        }
        let l = l.min(hi);
        // fuel falls as P_em grows only while the ICE runs: P_em ≤ P_prop
        let right = if pp >= l { hi.min(pp) } else { l };
        let first = segs.len();
        let sm = Sample { p_prop: pp, lo: l, right, hi, e_pos, e_neg, a, first, end: first };
        // ψ's pieces over P_ice ∈ [P_prop − right, P_prop − l], in increasing P_em
        if right > l {
            let (ice_lo, ice_hi) = (pp - right, pp - l);
            let mut x_hi = ice_hi;
            for i in (0..psi.len()).rev() {
                let s = psi[i].0;
                let x_left = if i == 0 { f64::NEG_INFINITY } else { psi[i - 1].2 };
                // this piece covers P_ice ∈ [x_left, x_right]
                if x_left >= x_hi {
                    continue;
                }
                let seg_ice_lo = x_left.max(ice_lo);
                let (pl, pr) = (pp - x_hi, pp - seg_ice_lo);
                if pr > pl {
                    let g = sm.slope(&battery, pr, true);
                    let threshold = if g > 0.0 { s / g } else { f64::INFINITY };
                    segs.push(Seg { s, l: pl, r: pr, threshold });
                }
                x_hi = seg_ice_lo;
                if x_hi <= ice_lo {
                    break;
                }
            }
        }
        samples.push(Sample { end: segs.len(), ..sm });
    }
    Ok(Window { battery, samples, segs, psi, ts: m.ts, capacity_j: m.energy_capacity_j(), soc_min: m.soc_min, soc_max: m.soc_max, i_discharge_max: m.i_discharge_max })
}

/// The end condition.
#[derive(Debug, Clone, Copy)]
enum End {
    Exact(f64),
    /// SOC_end ∈ [soc_min, target], each % short of target costing `price_ml_per_pct` ml.
    Soft { target: f64, price_ml_per_pct: f64 },
}

fn solve(w: &Window, soc0: f64, end: End) -> Outcome {
    match solve_window(w, soc0, end) {
        // where the first sample's EM power has a single feasible value (at rest, declutched,
        // or pinned by the ICE's limit) every optimum starts with it, whatever the rest
        Outcome::Delegate(_) if w.samples.first().is_some_and(|s0| s0.hi - s0.lo <= 1e-9 * (1.0 + s0.hi.abs())) => {
            let s0 = &w.samples[0];
            let p_em = s0.lo;
            let p_ice = (s0.p_prop - p_em).max(0.0);
            Outcome::First { p_ice, p_em, p_brake: (s0.p_prop - p_ice - p_em).min(0.0) }
        }
        o => o,
    }
}

fn solve_window(w: &Window, soc0: f64, end: End) -> Outcome {
    let n = w.samples.len();
    if n == 0 {
        return Outcome::Infeasible;
    }
    let to_soc = w.ts / w.capacity_j;
    let spend_lo: f64 = w.samples.iter().map(|s| s.battery_power(&w.battery, s.lo)).sum();
    let spend_useful: f64 = w.samples.iter().map(|s| s.battery_power(&w.battery, s.right)).sum();
    let spend_hi: f64 = w.samples.iter().map(|s| s.battery_power(&w.battery, s.hi)).sum();
    let scale = 1.0 + (spend_hi - spend_lo).abs() + spend_lo.abs();
    let tol = 1e-9 * scale;
    // the multiplier's bracket: at or below mu_lo every sample sits at its right end, at or
    // above mu_hi at its left end (finite unless g′(lo) = 0)
    let mut mu_lo = f64::INFINITY;
    let mut mu_hi: f64 = 0.0;
    for s in &w.samples {
        let sg = &w.segs[s.first..s.end];
        if let (Some(f), Some(l)) = (sg.first(), sg.last()) {
            mu_lo = mu_lo.min(l.threshold);
            let g = s.slope(&w.battery, s.lo, false);
            mu_hi = mu_hi.max(if g > 0.0 { f.s / g } else { f64::INFINITY });
        }
    }
    let target_spend = |soc_end: f64| (soc0 - soc_end) / to_soc;
    let mu = match end {
        End::Exact(soc_end) => {
            let b = target_spend(soc_end);
            // (more than the useful spend is not infeasible: the relaxation P_batt ≥ g(P_em)
            // of the SOCP can burn charge in its slack, μ* = 0; delegated below)
            if b < spend_lo - tol {
                return Outcome::Infeasible;
            }
            if b < spend_lo + tol {
                return Outcome::Delegate("the budget at the edge of the feasible set (all charging)");
            }
            if b > spend_useful + tol {
                return waste(w, b);
            }
            match root(w, b, mu_lo, mu_hi, 1e-4 * tol) {
                Some(r) => r,
                None => return Outcome::Delegate("no bracket for the multiplier"),
            }
        }
        End::Soft { target, price_ml_per_pct } => {
            // −price·SOC_end [ml, SOC in %] = price·100·T_s/(Q U)·Σ P_batt + const: in l/J
            let mu_p = price_ml_per_pct * 100.0 / (1e3 * w.capacity_j);
            let soc_end = soc0 - to_soc * w.spent(mu_p);
            if soc_end > target {
                return solve(w, soc0, End::Exact(target));
            }
            if soc_end < w.soc_min {
                return solve(w, soc0, End::Exact(w.soc_min));
            }
            if soc_end > target - 1e-12 || soc_end < w.soc_min + 1e-12 {
                return Outcome::Delegate("the soft end at one of its bounds");
            }
            (mu_p, 0)
        }
    };
    let (mu, iterations) = mu;
    let mut split = Split { ts: w.ts, soc: vec![soc0], ..Default::default() };
    let mut p_batt = Vec::with_capacity(n);
    let mut soc = soc0;
    let mut lagrangian = 0.0;
    for k in 0..n {
        let sm = &w.samples[k];
        let p_em = w.p_star(k, mu);
        let p_ice = (sm.p_prop - p_em).max(0.0);
        let pb = sm.battery_power(&w.battery, p_em);
        let f = w.ts * w.fuel_rate(p_ice);
        split.fuel += f;
        lagrangian += f + mu * w.ts * pb;
        soc -= to_soc * pb;
        split.p_prop.push(sm.p_prop);
        split.p_em.push(p_em);
        split.p_ice.push(p_ice);
        split.p_brake.push((sm.p_prop - p_ice - p_em).min(0.0));
        split.soc.push(soc);
        p_batt.push(pb);
        if k + 1 < n && !(w.soc_min..=w.soc_max).contains(&soc) {
            return Outcome::Delegate("an intermediate SOC bound binds");
        }
    }
    // D(μ) = min_x L(x, μ) = Σ_k T_s h_k(P*_k) − μ T_s · budget
    let budget = match end {
        End::Exact(soc_end) => target_spend(soc_end),
        End::Soft { .. } => (soc0 - soc) / to_soc,
    };
    let dual = lagrangian - mu * w.ts * budget;
    Outcome::Solved(BudgetSolution { split, p_batt, mu, dual, iterations })
}

/// μ > 0 with Σ g_k(P*_k(μ)) = b (non-increasing in μ): bracketing, then the Illinois variant
/// of regula falsi in log μ with bisection as safeguard.
fn root(w: &Window, b: f64, mu_lo: f64, mu_hi: f64, tol: f64) -> Option<(f64, u32)> {
    let f = |mu: f64| w.spent(mu) - b;
    if !(mu_lo.is_finite() && mu_lo > 0.0) {
        return None;
    }
    let (mut x0, mut x1) = (mu_lo.ln(), if mu_hi.is_finite() && mu_hi > mu_lo { mu_hi.ln() } else { mu_lo.ln() + 1.0 });
    let mut f0 = f(x0.exp());
    if f0 <= tol {
        return Some((mu_lo, 1)); // every sample at its right end: the useful spend, met
    }
    let mut f1 = f(x1.exp());
    let mut it = 2;
    while f1 > 0.0 {
        // g′(lo) = 0 somewhere: widen
        x0 = x1;
        f0 = f1;
        x1 += 2.0;
        f1 = f(x1.exp());
        it += 1;
        if it > 60 {
            return None;
        }
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if f1.abs() <= tol {
            return Some((x1.exp(), it));
        }
        if f0.abs() <= tol {
            return Some((x0.exp(), it));
        }
        if (x1 - x0).abs() < 1e-15 * x1.abs().max(1.0) {
            return Some(((0.5 * (x0 + x1)).exp(), it));
        }
        let mut x = x1 - f1 * (x1 - x0) / (f1 - f0);
        if !(x.is_finite() && x > x0.min(x1) && x < x0.max(x1)) {
            x = 0.5 * (x0 + x1);
        }
        let fx = f(x.exp());
        it += 1;
        if fx > 0.0 {
            // f0 > 0 side
            x0 = x;
            f0 = fx;
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            x1 = x;
            f1 = fx;
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        }
    }
    Some((x1.exp(), it))
}

fn accurate_window(m: &AccurateModel, p_prop: &[f64]) -> Result<Window, Box<Outcome>> {
    let (lo, hi) = m.em_range();
    prepare(m, p_prop, std::iter::repeat((lo, hi, m.p_ice_max, 0.0, 1.0 / m.eta_em, m.eta_em)))
}

fn machine_window(mp: &MachinePlant, p_prop: &[f64]) -> Result<Window, Box<Outcome>> {
    if mp.omega.len() < p_prop.len() {
        return Err(Box::new(Outcome::Delegate("the machine plant is shorter than the demand")));
    }
    prepare(
        &mp.base,
        p_prop,
        (0..p_prop.len()).map(|k| {
            let (lo, hi) = mp.p_em_range_at(k);
            let a = mp.loss_coefficient(k);
            // at rest (no coefficient) the range is a point: P_em = 0 = P_t
            (lo, hi, mp.p_ice_max_at(k), a.unwrap_or(0.0), 1.0, 1.0)
        }),
    )
}

/// `convex::solve_interval_socp` (constant η_em) by the structure.
pub fn solve_accurate(m: &AccurateModel, p_prop: &[f64], soc0: f64, soc_end: f64) -> Outcome {
    match accurate_window(m, p_prop) {
        Ok(w) => solve(&w, soc0, End::Exact(soc_end)),
        Err(o) => *o,
    }
}

/// `convex::solve_interval_socp_machine` (the DC machine) by the structure.
pub fn solve_machine(mp: &MachinePlant, p_prop: &[f64], soc0: f64, soc_end: f64) -> Outcome {
    match machine_window(mp, p_prop) {
        Ok(w) => solve(&w, soc0, End::Exact(soc_end)),
        Err(o) => *o,
    }
}

/// `convex::solve_interval_socp_machine_soft` by the structure.
pub fn solve_machine_soft(mp: &MachinePlant, p_prop: &[f64], soc0: f64, soc_target: f64, price_ml_per_pct: f64) -> Outcome {
    match machine_window(mp, p_prop) {
        Ok(w) => solve(&w, soc0, End::Soft { target: soc_target, price_ml_per_pct }),
        Err(o) => *o,
    }
}

/// The per-sample cost h_k(P_em) = ψ(max(0, P_prop − P_em)) + μ P_batt(P_em) on the plant's own
/// curves (for the independent optimality check: P*_k must minimise it over the sample's range).
pub fn sample_cost(plant: &dyn Plant, k: usize, p_prop: f64, mu: f64, p_em: f64) -> f64 {
    plant.fuel_rate((p_prop - p_em).max(0.0)) + mu * plant.battery_power_at(k, p_em)
}
