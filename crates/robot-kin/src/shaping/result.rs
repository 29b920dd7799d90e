//! What every shaping solve returns: the compliances, the objective, the eigen-structure of C_g,
//! whether the answer is certified global, and the solver status.

use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};

/// How a solve ended. "Did not converge" and "infeasible" are outcomes, not errors.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Status {
    /// Converged to the tolerance asked for.
    Optimal,
    /// Converged, but only to a reduced accuracy.
    ReducedAccuracy,
    /// The constraints have no solution (e.g. the tangent cannot be made a principal axis within
    /// the bounds).
    Infeasible,
    /// The objective is unbounded (does not happen for the bounded problems here).
    Unbounded,
    /// The iteration limit was reached first.
    NotConverged,
    /// The solver stopped on a numerical difficulty.
    NumericalError,
    /// The exact problem was infeasible and a relaxation was solved instead (the modes drop the
    /// "tangent is a principal axis" constraint).
    Relaxed,
}

impl Status {
    /// True for [`Status::Optimal`] and [`Status::ReducedAccuracy`] and [`Status::Relaxed`]: the
    /// result holds a usable `c`.
    pub fn has_solution(self) -> bool {
        matches!(
            self,
            Status::Optimal | Status::ReducedAccuracy | Status::Relaxed
        )
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Status::Optimal => "optimal",
            Status::ReducedAccuracy => "reduced-accuracy",
            Status::Infeasible => "infeasible",
            Status::Unbounded => "unbounded",
            Status::NotConverged => "not-converged",
            Status::NumericalError => "numerical-error",
            Status::Relaxed => "relaxed",
        };
        f.write_str(s)
    }
}

/// Which algorithm produced a result.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Method {
    /// The fixed-size barrier interior-point solver with its closed-form dual certificate.
    FastBarrier,
    /// Clarabel's interior-point method on the SDP/SOCP (PSD cones).
    Clarabel,
    /// Local Nelder–Mead (argmin) from several starts: the paper's fmincon counterpart. Never certified.
    LocalMultistart,
    /// A closed-form optimum (e.g. the passive mode: every compliance at c_max).
    ClosedForm,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::FastBarrier => "fast-barrier",
            Method::Clarabel => "clarabel",
            Method::LocalMultistart => "local-multistart",
            Method::ClosedForm => "closed-form",
        })
    }
}

/// How the fast isotropy solver was started ([`shape_isotropy_from`](super::shape_isotropy_from)).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Start {
    /// From the analytic-centre-like cold start (no previous solution given, or not the fast solver).
    #[default]
    Cold,
    /// Warm-started from the previous solution, and certified from there.
    Warm,
    /// A warm start was asked for but did not certify (or the previous point was unusable), so the
    /// solve was repeated from the cold start; `iterations` counts both.
    WarmFellBack,
}

/// The compliance ellipsoid of C_g = J diag(c) Jᵀ: eigenvalues ascending and their unit axes.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EigenStructure {
    /// C_g itself. Unit: \[m/N\] for c in [rad/(N·m)].
    pub c_g: Matrix3<f64>,
    /// λ1 ≤ λ2 ≤ λ3 of C_g.
    pub eigenvalues: Vector3<f64>,
    /// Column k is the unit principal axis of eigenvalue k (0 = stiffest, 2 = most compliant).
    pub axes: Matrix3<f64>,
}

impl EigenStructure {
    /// Aspect ratio κ = λmax/λmin (∞ when singular): Figs. 15 and 18, Nelson et al. 2020.
    pub fn aspect_ratio(&self) -> f64 {
        let (lo, hi) = (self.eigenvalues.x, self.eigenvalues.z);
        if lo <= 0.0 || lo <= hi * f64::EPSILON {
            f64::INFINITY
        } else {
            hi / lo
        }
    }

    /// The paper's alignment objective (Fig. 14): the angle in [0, π/2] between the unit `tangent`
    /// and the nearer of the two most compliant axes. Unit: \[rad\].
    pub fn misalignment(&self, tangent: &Vector3<f64>) -> f64 {
        let a1 = self.axes.column(1).dot(tangent).abs().min(1.0);
        let a2 = self.axes.column(2).dot(tangent).abs().min(1.0);
        a1.max(a2).acos()
    }
}

/// A certificate of global optimality: the objective of the returned c, a proven bound, the gap.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// True when the problem is convex, solved to a relative duality gap ≤ [`CERTIFIED_GAP`].
    pub certified: bool,
    /// A proven bound on the optimum from a dual feasible point (lower bound for a minimisation);
    /// NaN for a local solve.
    pub bound: f64,
    /// Relative duality gap |objective − bound| / max(|bound|, 1e-12); NaN for a local solve.
    pub gap: f64,
}

impl Certificate {
    /// A local (uncertified) result.
    pub fn local() -> Self {
        Self {
            certified: false,
            bound: f64::NAN,
            gap: f64::NAN,
        }
    }

    /// Builds the certificate of `objective` against a proven `bound`.
    pub fn from_bound(objective: f64, bound: f64) -> Self {
        let gap = (objective - bound).abs() / bound.abs().max(1e-12);
        let certified = gap.is_finite() && gap <= CERTIFIED_GAP;
        Self {
            certified,
            bound,
            gap,
        }
    }
}

/// The relative duality gap below which a convex solve is called certified global.
pub const CERTIFIED_GAP: f64 = 1e-7;

/// Result of [`shape_isotropy`](super::shape_isotropy): maximise λmin/λmax of C_g (Figs. 15, 18).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsotropyResult {
    /// Actuator compliances, each in [c_min, c_max]. Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// κ = λmax/λmin of C_g(c) (the paper plots this "aspect ratio"; 1 is a sphere).
    pub kappa: f64,
    /// The compliance ellipsoid at `c`.
    pub eigen: EigenStructure,
    /// Global-optimality certificate (the bound is a lower bound on the optimal κ).
    pub certificate: Certificate,
    /// Solver status.
    pub status: Status,
    /// Which solver produced it.
    pub method: Method,
    /// Iterations taken (Newton steps or interior-point iterations).
    pub iterations: u32,
    /// Cold, warm, or a warm start that fell back to a cold one.
    pub start: Start,
    /// κ* of the first stage: the certified optimum (within the relative gap of `certificate`).
    pub kappa_star: f64,
    /// The tolerance ε of the second stage: `c` satisfies κ(c) ≤ (1 + ε)·β with β the proven lower
    /// bound (`certificate.bound` ≤ κ_opt). 0 when `c` is the first stage's own optimum.
    pub epsilon: f64,
    /// How `c` was chosen among the (near-)optimal compliances.
    pub selection: Selection,
}

/// How an isotropy result's `c` was chosen ([`shape_isotropy_practical`](super::shape_isotropy_practical)).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Selection {
    /// Whatever optimal c the first-stage solver ended on, log-centred in the box (ε = 0).
    #[default]
    AnyOptimal,
    /// Among c with κ(c) ≤ (1 + ε)β, the nearest the previous waypoint's c in log c.
    NearestPrevious,
    /// Among c with κ(c) ≤ (1 + ε)β, the nearest the box's log-centre √(c_min c_max).
    MostCentral,
    /// Along a path: among c with κ(c) ≤ (1 + ε)β at every waypoint, the smoothest sequence found
    /// ([`shape_isotropy_along`](super::shape_isotropy_along)).
    Smoothest,
    /// The second stage was asked for but could not start (first stage not certified, or ε below
    /// its gap): `c` is the first stage's.
    FellBack,
}

impl std::fmt::Display for Selection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Selection::AnyOptimal => "any-optimal",
            Selection::NearestPrevious => "nearest-previous",
            Selection::MostCentral => "most-central",
            Selection::Smoothest => "smoothest",
            Selection::FellBack => "fell-back",
        })
    }
}

impl IsotropyResult {
    /// True when certified: the first stage is a convex solve with relative gap ≤ 1e-7, and, after
    /// the second stage, κ(c) ≤ (1 + ε)·β with β the proven lower bound on the optimum.
    pub fn certified(&self) -> bool {
        self.certificate.certified
            && (self.epsilon == 0.0 || self.kappa <= (1.0 + self.epsilon) * self.certificate.bound)
    }

    /// The relative duality gap.
    pub fn gap(&self) -> f64 {
        self.certificate.gap
    }
}

impl EigenStructure {
    /// Eigen-decomposition of C_g = J diag(c) Jᵀ (eq. 23, Nelson et al. 2020), eigenvalues ascending.
    pub fn of(j: &Matrix3x4<f64>, c: &Vector4<f64>) -> Self {
        Self::new(&super::fast_isotropy::weighted_gram(j, c))
    }

    /// Eigen-decomposition of the symmetric part of `c_g`, eigenvalues ascending.
    pub fn new(c_g: &Matrix3<f64>) -> Self {
        let (sym, eigenvalues, axes) = crate::compliance::sorted_eigen(c_g);
        Self {
            c_g: sym,
            eigenvalues,
            axes,
        }
    }
}
