//! A small sparse linear-program builder on top of Clarabel (an interior-point conic solver),
//! and an independent check of its answer through the LP's dual certificate.
//!
//! Standard form (Clarabel's): minimise qᵀx subject to A x + s = b,
//! s ∈ {0}^{m_eq} × R₊^{m_in} × Q³ × … × Q³ (second-order cones Q³ = {(t, u, w): t ≥ ‖(u, w)‖}).
//! Rows are ordered: equalities, inequalities `a·x ≤ b`, then the rows of each cone.
//! The dual is: maximise −bᵀz subject to Aᵀz + q = 0, z_in ≥ 0, each cone's z in Q³
//! (self-dual), z_eq free. (With no cones it is an LP.)

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// A sparse row `a·x` and its right-hand side b.
pub type Row = (Vec<(usize, f64)>, f64);

/// A linear program under construction.
#[derive(Debug, Clone, Default)]
pub struct Lp {
    pub q: Vec<f64>,
    eq: Vec<Row>,
    ineq: Vec<Row>,
    /// Second-order cones: each three rows (a, b) with s = b − a·x ∈ Q³.
    cones: Vec<[Row; 3]>,
}

/// A solution with the solver's dual variables.
#[derive(Debug, Clone)]
pub struct LpSolution {
    pub x: Vec<f64>,
    /// Duals of the equality rows, then of the inequality rows.
    pub z: Vec<f64>,
    pub objective: f64,
    pub iterations: u32,
    pub solve_time: f64,
}

/// What the certificate check measured (all relative to the problem's scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// max |A_eq x − b_eq|, and max violation of A_in x ≤ b_in.
    pub primal_residual: f64,
    /// max |Aᵀz + q|.
    pub dual_residual: f64,
    /// The most negative inequality dual, or cone-dual violation z0 − ‖z_rest‖ < 0 (0 if none).
    pub dual_sign_violation: f64,
    /// |qᵀx + bᵀz| / (1 + |qᵀx|): the duality gap.
    pub relative_gap: f64,
}

impl Certificate {
    /// Whether all measures are below `tol`.
    pub fn holds(&self, tol: f64) -> bool {
        self.primal_residual < tol && self.dual_residual < tol && self.dual_sign_violation < tol && self.relative_gap < tol
    }
}

impl Lp {
    pub fn new(n: usize) -> Self {
        Lp { q: vec![0.0; n], ..Default::default() }
    }

    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Adds the row `a·x = b`.
    pub fn eq(&mut self, a: Vec<(usize, f64)>, b: f64) {
        self.eq.push((a, b));
    }

    /// Adds the row `a·x ≤ b`.
    pub fn le(&mut self, a: Vec<(usize, f64)>, b: f64) {
        self.ineq.push((a, b));
    }

    /// Adds a second-order cone b − a·x ∈ Q³ (three rows: t, u, w with t ≥ ‖(u, w)‖).
    pub fn cone(&mut self, rows: [Row; 3]) {
        self.cones.push(rows);
    }

    /// The equality rows `a·x = b`, in the order they were added.
    pub fn equalities(&self) -> &[Row] {
        &self.eq
    }

    /// The inequality rows `a·x ≤ b`, in the order they were added.
    pub fn inequalities(&self) -> &[Row] {
        &self.ineq
    }

    fn rows(&self) -> impl Iterator<Item = &Row> {
        self.eq.iter().chain(self.ineq.iter()).chain(self.cones.iter().flat_map(|c| c.iter()))
    }

    fn n_rows(&self) -> usize {
        self.eq.len() + self.ineq.len() + 3 * self.cones.len()
    }

    /// Solves with Clarabel (default tolerances, tightened a little).
    pub fn solve(&self) -> Result<LpSolution, String> {
        let n = self.n();
        let m = self.n_rows();
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::with_capacity(m);
        for (r, (a, rhs)) in self.rows().enumerate() {
            for &(j, v) in a {
                if j >= n {
                    return Err(format!("row {r} refers to variable {j} of {n}"));
                }
                ii.push(r);
                jj.push(j);
                vv.push(v);
            }
            b.push(*rhs);
        }
        let a = CscMatrix::new_from_triplets(m, n, ii, jj, vv);
        let p = CscMatrix::zeros((n, n));
        let mut cones = Vec::new();
        if !self.eq.is_empty() {
            cones.push(SupportedConeT::ZeroConeT(self.eq.len()));
        }
        if !self.ineq.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(self.ineq.len()));
        }
        for _ in &self.cones {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .tol_gap_abs(1e-9)
            .tol_gap_rel(1e-9)
            .tol_feas(1e-9)
            .max_iter(400)
            .build()
            .map_err(|e| format!("clarabel settings: {e:?}"))?;
        let mut solver =
            DefaultSolver::new(&p, &self.q, &a, &b, &cones, settings).map_err(|e| format!("clarabel setup: {e:?}"))?;
        solver.solve();
        let s = &solver.solution;
        match s.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(LpSolution {
                x: s.x.clone(),
                z: s.z.clone(),
                objective: s.obj_val,
                iterations: s.iterations,
                solve_time: s.solve_time,
            }),
            other => Err(format!("clarabel: {other:?}")),
        }
    }

    /// Checks a primal/dual pair against the problem data only (not the solver's own report):
    /// primal feasibility, dual feasibility Aᵀz + q = 0 with z_in ≥ 0, and the duality gap
    /// qᵀx + bᵀz = 0 (weak duality makes qᵀx then optimal to within the gap).
    pub fn certificate(&self, x: &[f64], z: &[f64]) -> Certificate {
        let scale = |a: &[(usize, f64)], b: f64| 1.0 + b.abs() + a.iter().map(|&(j, v)| (v * x[j]).abs()).fold(0.0, f64::max);
        let mut primal: f64 = 0.0;
        for (a, b) in &self.eq {
            let ax: f64 = a.iter().map(|&(j, v)| v * x[j]).sum();
            primal = primal.max((ax - b).abs() / scale(a, *b));
        }
        for (a, b) in &self.ineq {
            let ax: f64 = a.iter().map(|&(j, v)| v * x[j]).sum();
            primal = primal.max((ax - b).max(0.0) / scale(a, *b));
        }
        let norm = |v: [f64; 3]| (v[1] * v[1] + v[2] * v[2]).sqrt() - v[0];
        for c in &self.cones {
            let sv = c.clone().map(|(a, b)| b - a.iter().map(|&(j, v)| v * x[j]).sum::<f64>());
            let sc = 1.0 + sv.iter().map(|v| v.abs()).fold(0.0, f64::max);
            primal = primal.max(norm(sv).max(0.0) / sc);
        }
        let mut atz = self.q.clone();
        let mut bz = 0.0;
        for (r, (a, b)) in self.rows().enumerate() {
            for &(j, v) in a {
                atz[j] += v * z[r];
            }
            bz += b * z[r];
        }
        let qscale = 1.0 + self.q.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let dual = atz.iter().map(|v| v.abs()).fold(0.0, f64::max) / qscale;
        let n_lin = self.eq.len() + self.ineq.len();
        let mut sign = z[self.eq.len()..n_lin].iter().map(|&v| (-v).max(0.0)).fold(0.0, f64::max) / qscale;
        for c in 0..self.cones.len() {
            let r = n_lin + 3 * c;
            sign = sign.max(norm([z[r], z[r + 1], z[r + 2]]).max(0.0) / qscale);
        }
        let qx: f64 = self.q.iter().zip(x).map(|(a, b)| a * b).sum();
        Certificate {
            primal_residual: primal,
            dual_residual: dual,
            dual_sign_violation: sign,
            relative_gap: (qx + bz).abs() / (1.0 + qx.abs()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Certificate, Lp};

    /// The primal residual of a point that violates a row, relative to the row's scale
    /// 1 + |b| + max |a_j x_j|: x = 3 against x ≤ 1 is 2 / 5, against x = 1 also 2 / 5, and a
    /// point that keeps x ≤ 1 has none.
    #[test]
    fn the_primal_residual_is_each_rows_violation_over_its_scale() {
        let mut le = Lp::new(1);
        le.le(vec![(0, 1.0)], 1.0);
        let mut eq = Lp::new(1);
        eq.eq(vec![(0, 1.0)], 1.0);
        for lp in [&le, &eq] {
            assert!((lp.certificate(&[3.0], &[0.0]).primal_residual - 0.4).abs() < 1e-15);
        }
        assert_eq!(le.certificate(&[0.5], &[0.0]).primal_residual, 0.0);
    }

    /// A certificate holds when every measure is below the tolerance: one measure at the
    /// tolerance itself is enough to fail it.
    #[test]
    fn a_certificate_holds_only_with_every_measure_below_the_tolerance() {
        let below = Certificate { primal_residual: 0.9e-6, dual_residual: 0.9e-6, dual_sign_violation: 0.0, relative_gap: 0.9e-6 };
        assert!(below.holds(1e-6));
        let at: [fn(&mut Certificate); 4] =
            [|c| c.primal_residual = 1e-6, |c| c.dual_residual = 1e-6, |c| c.dual_sign_violation = 1e-6, |c| c.relative_gap = 1e-6];
        for (i, set) in at.iter().enumerate() {
            let mut c = below;
            set(&mut c);
            assert!(!c.holds(1e-6), "measure {i} at the tolerance: {c:?}");
        }
    }
}
