//! The private Clarabel adapter: a tiny dense conic-program builder and its solve.
//!
//! Clarabel's standard form (P = 0 here): minimise qᵀx subject to A x + s = b, s ∈ K, with K a
//! product of zero, nonnegative, second-order and PSD (triangle) cones. The dual is
//! maximise −bᵀz subject to Aᵀz + q = 0, z ∈ K*. Nothing of Clarabel leaves this file: callers see
//! [`ConicProblem`], [`ConicSolution`] and the crate's own [`Status`].

use super::result::Status;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Matrix3;

/// One block of the cone K, in the order the rows were added.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cone {
    Zero(usize),
    Nonneg(usize),
    Soc(usize),
    Psd(usize),
}

/// A small dense conic program in Clarabel's form, built row block by row block.
#[derive(Debug, Clone)]
pub(crate) struct ConicProblem {
    n: usize,
    q: Vec<f64>,
    rows: Vec<Vec<f64>>,
    b: Vec<f64>,
    cones: Vec<Cone>,
}

/// What a conic solve returns.
#[derive(Debug, Clone)]
pub(crate) struct ConicSolution {
    /// Primal solution x.
    pub x: Vec<f64>,
    /// Dual solution z (same layout as the rows).
    pub z: Vec<f64>,
    /// Our status.
    pub status: Status,
    /// Primal objective qᵀx.
    pub primal: f64,
    /// Dual objective −bᵀz.
    pub dual: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// Number of svec entries of a d×d symmetric matrix.
const fn tri(d: usize) -> usize {
    d * (d + 1) / 2
}

/// svec of a symmetric matrix: upper triangle column by column, off-diagonals times √2
/// (Clarabel's PSD triangle convention).
fn svec<const D: usize>(m: &nalgebra::SMatrix<f64, D, D>) -> Vec<f64> {
    let mut out = Vec::with_capacity(tri(D));
    for col in 0..D {
        for row in 0..=col {
            let v = if row == col {
                m[(row, col)]
            } else {
                m[(row, col)] * std::f64::consts::SQRT_2
            };
            out.push(v);
        }
    }
    out
}

/// Inverse of [`svec`] for a 3×3 block given as its 6 svec entries.
pub(crate) fn smat3(z: &[f64]) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    let mut idx = 0;
    for col in 0..3 {
        for row in 0..=col {
            let v = z.get(idx).copied().unwrap_or(0.0);
            if row == col {
                m[(row, col)] = v;
            } else {
                m[(row, col)] = v * std::f64::consts::FRAC_1_SQRT_2;
                m[(col, row)] = v * std::f64::consts::FRAC_1_SQRT_2;
            }
            idx += 1;
        }
    }
    m
}

impl ConicProblem {
    /// A problem in `n` variables minimising `q`ᵀx (q is padded or cut to length n).
    pub(crate) fn new(n: usize, q: &[f64]) -> Self {
        let mut qq = vec![0.0; n];
        for (dst, src) in qq.iter_mut().zip(q) {
            *dst = *src;
        }
        Self {
            n,
            q: qq,
            rows: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
        }
    }

    fn push_row(&mut self, a: &[f64], b: f64) {
        let mut row = vec![0.0; self.n];
        for (dst, src) in row.iter_mut().zip(a) {
            *dst = *src;
        }
        self.rows.push(row);
        self.b.push(b);
    }

    /// Equalities aᵀx = b, one per row.
    pub(crate) fn eq(&mut self, rows: &[(Vec<f64>, f64)]) {
        // a x + s = b with s = 0.
        for (a, b) in rows {
            self.push_row(a, *b);
        }
        self.cones.push(Cone::Zero(rows.len()));
    }

    /// Inequalities aᵀx ≤ b, one per row.
    /// The homogenised compliance box of every shaping problem: c_min t ≤ xᵢ ≤ c_max t, scaled by
    /// c_min, i.e. t ≤ xᵢ ≤ ρ t for x₁..x₄ (variables 0..4) with t the variable at index 4.
    pub(crate) fn homogenised_box(&mut self, rho: f64) {
        let mut rows = Vec::with_capacity(8);
        for i in 0..4 {
            let mut lo = vec![0.0; self.n];
            if let Some(v) = lo.get_mut(i) {
                *v = -1.0;
            }
            if let Some(v) = lo.get_mut(4) {
                *v = 1.0;
            }
            rows.push((lo, 0.0));
            let mut hi = vec![0.0; self.n];
            if let Some(v) = hi.get_mut(i) {
                *v = 1.0;
            }
            if let Some(v) = hi.get_mut(4) {
                *v = -rho;
            }
            rows.push((hi, 0.0));
        }
        self.le(&rows);
    }

    pub(crate) fn le(&mut self, rows: &[(Vec<f64>, f64)]) {
        for (a, b) in rows {
            self.push_row(a, *b);
        }
        self.cones.push(Cone::Nonneg(rows.len()));
    }

    /// A second-order cone ‖(f_1(x), …)‖ ≤ f_0(x) with affine fᵢ(x) = gᵢᵀx + hᵢ, given as rows (gᵢ, hᵢ).
    pub(crate) fn soc(&mut self, rows: &[(Vec<f64>, f64)]) {
        // s = b − A x = f(x) → A = −g, b = h.
        for (g, h) in rows {
            let neg: Vec<f64> = g.iter().map(|v| -v).collect();
            self.push_row(&neg, *h);
        }
        self.cones.push(Cone::Soc(rows.len()));
    }

    /// An LMI F0 + Σₖ xₖ Fₖ ≽ 0 of size D (`terms[k]` multiplies variable k; missing terms are 0).
    pub(crate) fn lmi<const D: usize>(
        &mut self,
        f0: &nalgebra::SMatrix<f64, D, D>,
        terms: &[nalgebra::SMatrix<f64, D, D>],
    ) {
        let b = svec(f0);
        let cols: Vec<Vec<f64>> = terms.iter().map(svec).collect();
        for (r, br) in b.iter().enumerate() {
            let a: Vec<f64> = cols
                .iter()
                .map(|c| -c.get(r).copied().unwrap_or(0.0))
                .collect();
            self.push_row(&a, *br);
        }
        self.cones.push(Cone::Psd(D));
    }

    /// Solves with Clarabel at the given gap tolerance (absolute and relative).
    pub(crate) fn solve(&self, tol: f64) -> ConicSolution {
        let m = self.rows.len();
        // Dense rows → CSC, zeros dropped, row indices increasing within each column.
        let mut colptr = Vec::with_capacity(self.n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for col in 0..self.n {
            for (r, row) in self.rows.iter().enumerate() {
                let v = row.get(col).copied().unwrap_or(0.0);
                if v != 0.0 {
                    rowval.push(r);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, self.n, colptr, rowval, nzval);
        let p = CscMatrix::zeros((self.n, self.n));
        let cones: Vec<SupportedConeT<f64>> = self
            .cones
            .iter()
            .map(|c| match *c {
                Cone::Zero(k) => SupportedConeT::ZeroConeT(k),
                Cone::Nonneg(k) => SupportedConeT::NonnegativeConeT(k),
                Cone::Soc(k) => SupportedConeT::SecondOrderConeT(k),
                Cone::Psd(d) => SupportedConeT::PSDTriangleConeT(d),
            })
            .collect();
        let settings = DefaultSettings::<f64> {
            verbose: false,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            presolve_enable: false,
            ..DefaultSettings::default()
        };
        let failed = |status| ConicSolution {
            x: vec![f64::NAN; self.n],
            z: vec![f64::NAN; m],
            status,
            primal: f64::NAN,
            dual: f64::NAN,
            iterations: 0,
        };
        let Ok(mut solver) = DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, settings) else {
            return failed(Status::NumericalError);
        };
        solver.solve();
        let sol = &solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => Status::Optimal,
            SolverStatus::AlmostSolved => Status::ReducedAccuracy,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Status::Infeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Status::Unbounded,
            SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress => Status::NotConverged,
            _ => Status::NumericalError,
        };
        ConicSolution {
            x: sol.x.clone(),
            z: sol.z.clone(),
            status,
            primal: sol.obj_val,
            dual: sol.obj_val_dual,
            iterations: sol.iterations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svec_smat_round_trip() {
        let m = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 5.0, 3.0, 5.0, 6.0);
        assert!((smat3(&svec(&m)) - m).norm() < 1e-13);
    }

    #[test]
    fn tiny_lp_solves() {
        // min −x0 − x1 s.t. x0 + x1 ≤ 1, x ≥ 0 → objective −1.
        let mut p = ConicProblem::new(2, &[-1.0, -1.0]);
        p.le(&[
            (vec![1.0, 1.0], 1.0),
            (vec![-1.0, 0.0], 0.0),
            (vec![0.0, -1.0], 0.0),
        ]);
        let s = p.solve(1e-9);
        assert_eq!(s.status, Status::Optimal);
        assert!((s.primal + 1.0).abs() < 1e-7);
    }

    #[test]
    fn lmi_min_eigenvalue() {
        // max t s.t. A − tI ≽ 0 → t = λmin(A).
        let a = Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 3.0);
        let mut p = ConicProblem::new(1, &[-1.0]);
        p.lmi(&a, &[-Matrix3::identity()]);
        let s = p.solve(1e-9);
        assert_eq!(s.status, Status::Optimal);
        assert!((s.x[0] - 1.0).abs() < 1e-7, "{:?}", s.x);
    }
}
