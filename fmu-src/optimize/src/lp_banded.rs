//! The LP of Table 4.1 ([`crate::linear::build`]) solved by a primal–dual interior-point
//! method that uses its structure: one state (the SOC), so after eliminating the inequality
//! multipliers the Newton system's Schur complement on the SOC dynamics (eq. 4.3 with 4.9) is
//! tridiagonal, solved in O(n) per iteration (Thomas algorithm) instead of a sparse LDLᵀ.
//!
//! Method: Mehrotra's predictor–corrector (Mehrotra, "On the implementation of a primal-dual
//! interior point method", SIAM J. Optim. 2(4), 1992; Nocedal & Wright, *Numerical
//! Optimization*, 2nd ed., Algorithm 14.3), infeasible start, separate primal and dual steps.
//! The problem is the same as [`crate::lp::Lp`] gives Clarabel, in Clarabel's convention
//! (min qᵀv, A_eq v = b_eq, A_in v + σ = b_in, σ ≥ 0; dual q + A_eqᵀ y + A_inᵀ λ = 0, λ ≥ 0), with
//! the same inequality rows, hence the same barrier and the same central path: on the LP's
//! wide optimal face (the thesis's linear problem is degenerate, see the crate's README) both
//! end near its analytic centre. The duals are returned in the row layout of
//! [`crate::linear::build`], so that [`crate::lp::Lp::certificate`] checks the answer
//! independently.
//!
//! Variables (units of `linear::build`: kW, %): P_ice,k, P_em,k (k < n) and SOC_1..SOC_{n−1};
//! SOC_0 and SOC_n are fixed by eq. 4.4 and enter the right-hand side.

#![allow(clippy::needless_range_loop)] // index loops over the rows read as the equations do

use crate::lp::LpSolution;
use crate::model::LinearProblem;

/// The problem in the solver's terms (kW, %, ml).
struct Problem {
    n: usize,
    /// fuel per kW of P_ice over a sample [ml/kW]
    q_ice: f64,
    /// SOC per kW of P_em over a sample [%/kW]
    c: f64,
    p: Vec<f64>,
    ice_max: f64,
    em_min: f64,
    em_max: f64,
    soc_min: f64,
    soc_max: f64,
    soc0: f64,
    soc_end: f64,
}

/// Per sample: the five rows −x ≤ 0, x ≤ X, e ≤ E⁺, −e ≤ −E⁻, −x − e ≤ −p; per inner SOC:
/// s ≤ S⁺, −s ≤ −S⁻ (the order of `linear::build`).
const ROWS_PER_SAMPLE: usize = 5;

struct State {
    /// x_k, e_k, s_1..s_{n−1}
    x: Vec<f64>,
    e: Vec<f64>,
    s: Vec<f64>,
    /// duals of the dynamics rows
    y: Vec<f64>,
    /// slacks and multipliers of the sample rows (5 n) and the SOC rows (2 (n − 1))
    sig: Vec<f64>,
    lam: Vec<f64>,
}

impl Problem {
    fn m_in(&self) -> usize {
        ROWS_PER_SAMPLE * self.n + 2 * (self.n - 1)
    }

    /// b_in − A_in v for the current point (the slack the point leaves).
    fn slack_of(&self, x: &[f64], e: &[f64], s: &[f64], out: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            let r = &mut out[5 * k..5 * k + 5];
            r[0] = x[k];
            r[1] = self.ice_max - x[k];
            r[2] = self.em_max - e[k];
            r[3] = e[k] - self.em_min;
            r[4] = x[k] + e[k] - self.p[k];
        }
        for j in 0..n - 1 {
            out[5 * n + 2 * j] = self.soc_max - s[j];
            out[5 * n + 2 * j + 1] = s[j] - self.soc_min;
        }
    }

    /// s_k with the fixed ends (k = 0..=n).
    fn soc(&self, s: &[f64], k: usize) -> f64 {
        if k == 0 {
            self.soc0
        } else if k == self.n {
            self.soc_end
        } else {
            s[k - 1]
        }
    }

    /// A_eq v − b_eq: s_{k+1} − s_k + c e_k (ends included as constants).
    fn primal_eq(&self, e: &[f64], s: &[f64], out: &mut [f64]) {
        for k in 0..self.n {
            out[k] = self.soc(s, k + 1) - self.soc(s, k) + self.c * e[k];
        }
    }

    /// A_eq v alone (the ends' constants left out).
    fn eq_op(&self, e: &[f64], s: &[f64], out: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            let up = if k + 1 < n { s[k] } else { 0.0 };
            let down = if k >= 1 { s[k - 1] } else { 0.0 };
            out[k] = up - down + self.c * e[k];
        }
    }

    /// q + A_eqᵀ y + A_inᵀ λ, split into the x, e and s parts.
    fn dual_res(&self, y: &[f64], lam: &[f64], rx: &mut [f64], re: &mut [f64], rs: &mut [f64]) {
        self.dual_op(self.q_ice, y, lam, rx, re, rs);
    }

    /// q_ice 1 + A_eqᵀ y + A_inᵀ λ (q_ice = 0: the transposed constraint matrix alone).
    fn dual_op(&self, q_ice: f64, y: &[f64], lam: &[f64], rx: &mut [f64], re: &mut [f64], rs: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            let l = &lam[5 * k..5 * k + 5];
            rx[k] = q_ice - l[0] + l[1] - l[4];
            re[k] = self.c * y[k] + l[2] - l[3] - l[4];
        }
        for j in 0..n - 1 {
            // s_{j+1} is +1 in row j, −1 in row j + 1
            rs[j] = y[j] - y[j + 1] + lam[5 * n + 2 * j] - lam[5 * n + 2 * j + 1];
        }
    }
}

/// The Newton direction for given right-hand sides (see the module doc): inputs the dual
/// residual parts, the equality residual, the inequality residual r_i = A_in v + σ − b_in and
/// the complementarity target r_c = σλ − τ; outputs Δx, Δe, Δs, Δy, Δσ, Δλ.
struct Newton {
    // H blocks
    hxx: Vec<f64>,
    hxe: Vec<f64>,
    hee: Vec<f64>,
    hs: Vec<f64>,
    det: Vec<f64>,
    // 1/G_k and the tridiagonal factor
    ginv: Vec<f64>,
    diag: Vec<f64>,
    off: Vec<f64>,
    w: Vec<f64>,
    // work
    gx: Vec<f64>,
    g4: Vec<f64>,
    dsum: Vec<f64>,
    ge: Vec<f64>,
    gs: Vec<f64>,
    rhs: Vec<f64>,
}

/// A direction.
struct Dir {
    x: Vec<f64>,
    e: Vec<f64>,
    s: Vec<f64>,
    y: Vec<f64>,
    sig: Vec<f64>,
    lam: Vec<f64>,
}

impl Dir {
    fn new(n: usize, m: usize) -> Self {
        Dir { x: vec![0.0; n], e: vec![0.0; n], s: vec![0.0; n.saturating_sub(1)], y: vec![0.0; n], sig: vec![0.0; m], lam: vec![0.0; m] }
    }
}

impl Newton {
    fn new(n: usize, m: usize) -> Self {
        let z = |k: usize| vec![0.0; k];
        Newton {
            hxx: z(n),
            hxe: z(n),
            hee: z(n),
            hs: z(n.saturating_sub(1)),
            det: z(n),
            ginv: z(n),
            diag: z(n),
            off: z(n),
            w: z(m),
            gx: z(n),
            g4: z(n),
            dsum: z(n),
            ge: z(n),
            gs: z(n.saturating_sub(1)),
            rhs: z(n),
        }
    }

    /// Forms and factors the system at slacks σ and multipliers λ (W = λ/σ).
    fn factor(&mut self, pb: &Problem, sig: &[f64], lam: &[f64]) -> Result<(), String> {
        let n = pb.n;
        for (w, (l, s)) in self.w.iter_mut().zip(lam.iter().zip(sig)) {
            *w = l / s;
        }
        for k in 0..n {
            let w = &self.w[5 * k..5 * k + 5];
            // H_k = diag(a, b) + w₄ [1 1; 1 1]: a, b the bounds' weights, w₄ the balance row's
            self.hxx[k] = w[0] + w[1];
            self.hxe[k] = w[4];
            self.hee[k] = w[2] + w[3];
            // det = h_xx h_ee − h_xe², without the cancellation of the balance row's weight
            let (w01, w23) = (w[0] + w[1], w[2] + w[3]);
            self.det[k] = w[4] * (w01 + w23) + w01 * w23;
        }
        for j in 0..n - 1 {
            self.hs[j] = self.w[5 * n + 2 * j] + self.w[5 * n + 2 * j + 1];
        }
        // Eliminating (x, e) and then the dynamics' multipliers leaves the SOC:
        // M = H_s + A_sᵀ G⁻¹ A_s, G_k = c² (H⁻¹)_ee,k, tridiagonal SPD of size n − 1 (the
        // multipliers' own Schur complement would be near-singular when no SOC bound binds:
        // its null direction is the single budget multiplier)
        for k in 0..n {
            let det = self.det[k];
            self.ginv[k] = det / (pb.c * pb.c * (self.hxx[k] + self.hxe[k]));
        }
        // LDLᵀ without cancellation: the pivot is d_j = 1/G_{j+1} + r_j with
        // r_j = h_s,j + (1/G_j) r_{j−1} / (1/G_j + r_{j−1}), r_{−1} = ∞ (the subtraction
        // M_jj − M_{j,j−1}²/d_{j−1} written as a series combination of positive terms);
        // off ← L's subdiagonal −(1/G_{j+1}) / d_j
        let mut r_prev = f64::INFINITY;
        for j in 0..n - 1 {
            let g = self.ginv[j];
            let t = if r_prev.is_infinite() { g } else { g * r_prev / (g + r_prev) };
            let r = self.hs[j] + t;
            self.diag[j] = self.ginv[j + 1] + r;
            self.off[j] = -self.ginv[j + 1] / self.diag[j];
            r_prev = r;
        }
        if self.diag[..n - 1].iter().chain(&self.ginv).any(|d| !(d.is_finite() && *d > 0.0)) {
            return Err("structured LP: the Newton system is singular".into());
        }
        Ok(())
    }

    /// Solves for a direction. `rd*` dual residuals, `rp` equality residual, `ri`, `rc`.
    #[allow(clippy::too_many_arguments)]
    fn solve(&mut self, pb: &Problem, sig: &[f64], lam: &[f64], rdx: &[f64], rde: &[f64], rds: &[f64], rp: &[f64], ri: &[f64], rc: &[f64], d: &mut Dir) {
        let n = pb.n;
        // u = W r_i − r_c/σ, then g = −r_d − A_inᵀ u
        let m = self.w.len();
        for i in 0..m {
            d.lam[i] = self.w[i] * ri[i] - rc[i] / sig[i]; // u, kept in d.lam for now
        }
        let u = &d.lam;
        for k in 0..n {
            let uk = &u[5 * k..5 * k + 5];
            // A_inᵀ u: x gets −u0 + u1 − u4; e gets u2 − u3 − u4
            // g without the balance row's u₄, which enters both alike (kept apart: the two
            // would cancel in H⁻¹ g)
            self.gx[k] = -rdx[k] + uk[0] - uk[1];
            self.ge[k] = -rde[k] - uk[2] + uk[3];
            self.g4[k] = uk[4];
        }
        for j in 0..n - 1 {
            self.gs[j] = -rds[j] - (u[5 * n + 2 * j] - u[5 * n + 2 * j + 1]);
        }
        // v_k = c (H⁻¹ g)_e,k + r_p,k; M Δs = g_s − A_sᵀ G⁻¹ v; Δy = G⁻¹ (A_s Δs + v)
        for k in 0..n {
            let det = self.det[k];
            let he = (self.hxx[k] * (self.ge[k] + self.g4[k]) + self.hxe[k] * (self.ge[k] - self.gx[k])) / det;
            self.rhs[k] = pb.c * he + rp[k];
        }
        for j in 0..n - 1 {
            d.s[j] = self.gs[j] - (self.ginv[j] * self.rhs[j] - self.ginv[j + 1] * self.rhs[j + 1]);
        }
        let m1 = n - 1;
        for j in 1..m1 {
            d.s[j] -= self.off[j - 1] * d.s[j - 1];
        }
        for j in 0..m1 {
            d.s[j] /= self.diag[j];
        }
        for j in (0..m1.saturating_sub(1)).rev() {
            d.s[j] -= self.off[j] * d.s[j + 1];
        }
        for k in 0..n {
            let up = if k + 1 < n { d.s[k] } else { 0.0 };
            let down = if k >= 1 { d.s[k - 1] } else { 0.0 };
            d.y[k] = self.ginv[k] * (up - down + self.rhs[k]);
        }
        // Δv = H⁻¹ (g − A_eqᵀ Δy)
        for k in 0..n {
            let (bx, be, u4) = (self.gx[k], self.ge[k] - pb.c * d.y[k], self.g4[k]);
            let det = self.det[k];
            d.x[k] = (self.hee[k] * (bx + u4) + self.hxe[k] * (bx - be)) / det;
            d.e[k] = (self.hxx[k] * (be + u4) + self.hxe[k] * (be - bx)) / det;
            self.dsum[k] = (self.hee[k] * (bx + u4) + self.hxx[k] * (be + u4)) / det;
        }
        // Δσ = −r_i − A_in Δv;  Δλ = −(r_c + λ Δσ)/σ
        for k in 0..n {
            let (dx, de) = (d.x[k], d.e[k]);
            let a = [-dx, dx, de, -de, -self.dsum[k]];
            for (r, ak) in a.iter().enumerate() {
                d.sig[5 * k + r] = -ri[5 * k + r] - ak;
            }
        }
        for j in 0..n - 1 {
            d.sig[5 * n + 2 * j] = -ri[5 * n + 2 * j] - d.s[j];
            d.sig[5 * n + 2 * j + 1] = -ri[5 * n + 2 * j + 1] + d.s[j];
        }
        for i in 0..m {
            d.lam[i] = -(rc[i] + lam[i] * d.sig[i]) / sig[i];
        }
    }
}

/// Work space of the iterative refinement.
struct Refine {
    ex: Vec<f64>,
    ee: Vec<f64>,
    es: Vec<f64>,
    ep: Vec<f64>,
    zero: Vec<f64>,
    corr: Dir,
}

impl Refine {
    fn new(n: usize, m: usize) -> Self {
        Refine { ex: vec![0.0; n], ee: vec![0.0; n], es: vec![0.0; n.saturating_sub(1)], ep: vec![0.0; n], zero: vec![0.0; m], corr: Dir::new(n, m) }
    }

    /// The direction with two steps of iterative refinement (Golub & Van Loan, *Matrix
    /// Computations*, 4th ed., §3.5.3) on the equations the elimination leaves inexact: the
    /// dual A_eqᵀΔy + A_inᵀΔλ = −r_d and the dynamics A_eq Δv = −r_p (the other two hold by
    /// construction).
    #[allow(clippy::too_many_arguments)]
    fn solve(&mut self, nt: &mut Newton, pb: &Problem, sig: &[f64], lam: &[f64], rdx: &[f64], rde: &[f64], rds: &[f64], rp: &[f64], ri: &[f64], rc: &[f64], d: &mut Dir) {
        nt.solve(pb, sig, lam, rdx, rde, rds, rp, ri, rc, d);
        for _ in 0..2 {
            pb.dual_op(0.0, &d.y, &d.lam, &mut self.ex, &mut self.ee, &mut self.es);
            for (a, b) in self.ex.iter_mut().zip(rdx) {
                *a += b;
            }
            for (a, b) in self.ee.iter_mut().zip(rde) {
                *a += b;
            }
            for (a, b) in self.es.iter_mut().zip(rds) {
                *a += b;
            }
            pb.eq_op(&d.e, &d.s, &mut self.ep);
            for (a, b) in self.ep.iter_mut().zip(rp) {
                *a += b;
            }
            // refine while rounding leaves more than 1e-10 of the right-hand side
            let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let scale = inf(rdx).max(inf(rde)).max(inf(rds)).max(inf(rp)).max(inf(ri)).max(1e-300);
            if inf(&self.ex).max(inf(&self.ee)).max(inf(&self.es)).max(inf(&self.ep)) <= 1e-10 * scale {
                break;
            }
            nt.solve(pb, sig, lam, &self.ex, &self.ee, &self.es, &self.ep, &self.zero, &self.zero, &mut self.corr);
            let c = &self.corr;
            for (a, b) in d.x.iter_mut().zip(&c.x).chain(d.e.iter_mut().zip(&c.e)).chain(d.s.iter_mut().zip(&c.s)).chain(d.y.iter_mut().zip(&c.y)) {
                *a += b;
            }
            for (a, b) in d.sig.iter_mut().zip(&c.sig).chain(d.lam.iter_mut().zip(&c.lam)) {
                *a += b;
            }
        }
    }
}

/// The largest step in [0, 1] that keeps v + α Δv ≥ 0.
fn max_step(v: &[f64], dv: &[f64]) -> f64 {
    v.iter().zip(dv).fold(1.0, |a, (&x, &d)| if d < 0.0 { a.min(-x / d) } else { a })
}

/// Solves the LP of `linear::build(pb, p_prop, soc0, soc_end)`; the solution in that LP's
/// variable and row layout (x: P_ice, P_em \[kW\], SOC [%]; z: its rows' duals).
pub fn solve(pb: &LinearProblem, p_prop: &[f64], soc0: f64, soc_end: f64) -> Result<LpSolution, String> {
    let start = std::time::Instant::now();
    let n = p_prop.len();
    if n == 0 {
        return Err("an optimization interval needs at least one sample".into());
    }
    let prob = Problem {
        n,
        q_ice: pb.ts * pb.psi1 * 1e6,
        c: 100.0 * pb.ts * 1e3 / (pb.eta_em * pb.energy_capacity),
        p: p_prop.iter().map(|p| p / 1e3).collect(),
        ice_max: pb.p_ice_max / 1e3,
        em_min: pb.p_em_min / 1e3,
        em_max: pb.p_em_max / 1e3,
        soc_min: 100.0 * pb.soc_min,
        soc_max: 100.0 * pb.soc_max,
        soc0: 100.0 * soc0,
        soc_end: 100.0 * soc_end,
    };
    // Infeasible at a glance (as Clarabel reports it): a sample the ICE and the EM cannot
    // serve, or an end SOC out of the EM's reach (eq. 4.3 summed over the interval).
    let em_lo: Vec<f64> = prop_lo(&prob);
    if em_lo.iter().any(|&l| l > prob.em_max) {
        return Err("structured LP: PrimalInfeasible (a sample needs more than the ICE and the EM give)".into());
    }
    let need = (prob.soc0 - prob.soc_end) / prob.c; // Σ e_k [kW·samples]
    let (sum_lo, sum_hi) = (em_lo.iter().sum::<f64>(), n as f64 * prob.em_max);
    let tol = 1e-9 * (1.0 + sum_hi.abs() + sum_lo.abs());
    if need < sum_lo - tol || need > sum_hi + tol {
        return Err("structured LP: PrimalInfeasible (the end SOC is out of reach)".into());
    }
    if n > 1 && prob.soc_min >= prob.soc_max {
        return Err("structured LP: PrimalInfeasible (empty SOC window)".into());
    }
    let m = prob.m_in();
    // start: the centre of each box, the balance row's slack from it; σ, λ ≥ 1
    let mut st = State {
        x: vec![0.5 * prob.ice_max; n],
        e: vec![0.5 * (prob.em_min + prob.em_max); n],
        s: vec![0.5 * (prob.soc_min + prob.soc_max); n - 1],
        y: vec![0.0; n],
        sig: vec![0.0; m],
        lam: vec![1.0; m],
    };
    prob.slack_of(&st.x, &st.e, &st.s, &mut st.sig);
    for v in st.sig.iter_mut() {
        *v = v.max(1.0);
    }
    let mut nt = Newton::new(n, m);
    let mut rf = Refine::new(n, m);
    let (mut d_aff, mut d) = (Dir::new(n, m), Dir::new(n, m));
    let (mut rdx, mut rde, mut rds) = (vec![0.0; n], vec![0.0; n], vec![0.0; n - 1]);
    let (mut rp, mut ri, mut rc) = (vec![0.0; n], vec![0.0; m], vec![0.0; m]);
    let mut slack = vec![0.0; m];
    let bscale = 1.0 + prob.p.iter().fold(prob.ice_max.max(prob.em_max).max(-prob.em_min).max(prob.soc_max), |a, v| a.max(v.abs()));
    let qscale = 1.0 + prob.q_ice;
    let mut iterations = 0;
    loop {
        // residuals
        prob.dual_res(&st.y, &st.lam, &mut rdx, &mut rde, &mut rds);
        prob.primal_eq(&st.e, &st.s, &mut rp);
        prob.slack_of(&st.x, &st.e, &st.s, &mut slack);
        for i in 0..m {
            ri[i] = st.sig[i] - slack[i];
        }
        let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let primal = inf(&rp).max(inf(&ri)) / bscale;
        let dual = inf(&rdx).max(inf(&rde)).max(inf(&rds)) / qscale;
        let mu = st.sig.iter().zip(&st.lam).map(|(s, l)| s * l).sum::<f64>() / m as f64;
        let qv: f64 = st.x.iter().map(|x| prob.q_ice * x).sum();
        let gap = mu * m as f64 / (1.0 + qv.abs());
        if primal < 1e-10 && dual < 1e-10 && gap < 1e-10 {
            break;
        }
        if iterations >= 100 {
            return Err(format!("structured LP: Infeasible or not converged after {iterations} iterations (primal {primal:e}, dual {dual:e}, gap {gap:e})"));
        }
        iterations += 1;
        nt.factor(&prob, &st.sig, &st.lam)?;
        // predictor (affine scaling)
        for i in 0..m {
            rc[i] = st.sig[i] * st.lam[i];
        }
        rf.solve(&mut nt, &prob, &st.sig, &st.lam, &rdx, &rde, &rds, &rp, &ri, &rc, &mut d_aff);
        let ap = max_step(&st.sig, &d_aff.sig);
        let ad = max_step(&st.lam, &d_aff.lam);
        let mu_aff = st.sig.iter().zip(&d_aff.sig).zip(st.lam.iter().zip(&d_aff.lam)).map(|((s, ds), (l, dl))| (s + ap * ds) * (l + ad * dl)).sum::<f64>() / m as f64;
        let tau = (mu_aff / mu).powi(3) * mu;
        // corrector: σλ + Δσ_aff Δλ_aff − τ
        for i in 0..m {
            rc[i] = st.sig[i] * st.lam[i] + d_aff.sig[i] * d_aff.lam[i] - tau;
        }
        rf.solve(&mut nt, &prob, &st.sig, &st.lam, &rdx, &rde, &rds, &rp, &ri, &rc, &mut d);
        let eta = 0.99;
        let ap = (eta * max_step(&st.sig, &d.sig)).min(1.0);
        let ad = (eta * max_step(&st.lam, &d.lam)).min(1.0);
        for k in 0..n {
            st.x[k] += ap * d.x[k];
            st.e[k] += ap * d.e[k];
            st.y[k] += ad * d.y[k];
        }
        for j in 0..n - 1 {
            st.s[j] += ap * d.s[j];
        }
        for i in 0..m {
            st.sig[i] += ap * d.sig[i];
            st.lam[i] += ad * d.lam[i];
        }
    }
    // the layout of `linear::build`: x = (P_ice, P_em, SOC_0..SOC_n); rows: the two end
    // equalities, the n dynamics, then the inequalities in our order
    let mut x = Vec::with_capacity(3 * n + 1);
    x.extend_from_slice(&st.x);
    x.extend_from_slice(&st.e);
    x.extend((0..=n).map(|k| prob.soc(&st.s, k)));
    let mut z = Vec::with_capacity(n + 2 + m);
    // stationarity of the fixed ends: column SOC_0 has +1 in its row and −1 in dynamics row 0,
    // column SOC_n +1 in its row and +1 in dynamics row n − 1 (q = 0 for both)
    z.push(st.y[0]);
    z.push(-st.y[n - 1]);
    z.extend_from_slice(&st.y);
    z.extend_from_slice(&st.lam);
    let objective = st.x.iter().map(|v| prob.q_ice * v).sum();
    Ok(LpSolution { x, z, objective, iterations, solve_time: start.elapsed().as_secs_f64() })
}

/// The least EM power each sample allows: P_em ≥ max(P_em,min, P_prop − P_ice,max) [kW].
fn prop_lo(p: &Problem) -> Vec<f64> {
    p.p.iter().map(|&pk| p.em_min.max(pk - p.ice_max)).collect()
}

