//! The rehabilitation modes of §5, Nelson et al. 2020, as convex problems on the ratio of tangent to
//! normal compliance with the tangent τ kept a principal axis ([`super::principal_axis`]):
//!
//! * **assistive / resistive** — stiff along the path: minimise λ_τ/λmin(N) (the tangent stiffer
//!   than every normal direction). Both shape C_g the same way; they differ in where the controller
//!   puts the equilibrium (ahead of or behind the hand), not in c.
//! * **corrective** — stiff across the path: maximise λ_τ/λmax(N).
//! * **passive** — as soft as possible: every cᵢ = c_max maximises every eigenvalue of C_g at once
//!   (C_g is monotone in each cᵢ in the Loewner order), a closed-form certified optimum.
//!
//! When τ cannot be made an eigenvector within the box, the problem is re-solved without that
//! constraint (the same ratio of the tangent's Rayleigh quotient to the normal block) and the status
//! is [`Status::Relaxed`].
//!
//! The optima are flat in c, as the isotropy optimum is: [`shape_mode_practical`] adds the second
//! stage of [`super::practical_axis`] — among c whose ratio is within (1 + ε) of the certified
//! optimum (with τ still a principal axis), the c nearest the previous waypoint's in log c, or the
//! most central in the box.

use super::bounds::{normalised_jacobian, unit_tangent, Bounds};
use super::error::ShapingError;
use super::isotropy::check_epsilon;
use super::practical_axis::{nearest_on_axis, AxisSet};
use super::principal_axis::{normal_basis, solve_axis, Kind};
use super::result::{Certificate, EigenStructure, Method, Selection, Status};
use nalgebra::{Matrix2, Matrix3x4, Vector3, Vector4};

/// A rehabilitation mode (§5, Nelson et al. 2020): the one `Mode` of the project
/// (`rehab_core::Mode`), which LINarm's controller renders too.
pub use rehab_core::Mode;

impl From<rehab_core::UnknownMode> for ShapingError {
    fn from(_: rehab_core::UnknownMode) -> Self {
        ShapingError::UnknownName {
            what: "mode",
            name: String::new(),
            expected: "assistive, resistive, corrective or passive",
        }
    }
}

/// Result of [`shape_mode`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeResult {
    /// The mode solved.
    #[cfg_attr(feature = "serde", serde(with = "mode_name"))]
    pub mode: Mode,
    /// Compliances. Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Tangent to normal compliance: λ_τ/λmin(N) for assistive/resistive, λ_τ/λmax(N) for
    /// corrective and passive (λ_τ = τᵀC_gτ, N the 2×2 block of C_g across τ).
    pub ratio: f64,
    /// Angle between τ and C_gτ: 0 when τ is a principal axis. Unit: \[rad\].
    pub deflection: f64,
    /// The compliance ellipsoid at `c`.
    pub eigen: EigenStructure,
    /// Global-optimality certificate (Clarabel's gap, or exact for passive).
    pub certificate: Certificate,
    /// Solver status ([`Status::Relaxed`] when τ could not be kept a principal axis).
    pub status: Status,
    /// Which solver.
    pub method: Method,
    /// The first stage's certified optimal ratio (equal to `ratio` when `c` is its own point).
    pub ratio_star: f64,
    /// The tolerance ε of the second stage: `ratio` ≤ (1 + ε)·bound (assistive, resistive) or
    /// ≥ bound/(1 + ε) (corrective), the bound the first stage's certificate proves. 0 when `c` is
    /// the first stage's own point.
    pub epsilon: f64,
    /// How `c` was chosen among the (near-)optimal compliances.
    pub selection: Selection,
}

/// Ratios and deflection of C_g(c) about the tangent.
fn about_tangent(j: &Matrix3x4<f64>, c: &Vector4<f64>, t: &Vector3<f64>) -> (f64, f64, f64) {
    let cg = EigenStructure::of(j, c).c_g;
    let (n1, n2) = normal_basis(t);
    let lt = t.dot(&(cg * t));
    let n = Matrix2::new(
        n1.dot(&(cg * n1)),
        n1.dot(&(cg * n2)),
        n2.dot(&(cg * n1)),
        n2.dot(&(cg * n2)),
    );
    let ev = n.symmetric_eigenvalues();
    let ct = cg * t;
    let deflection = (ct.normalize().dot(t)).abs().min(1.0).acos();
    (lt / ev.min(), lt / ev.max(), deflection)
}

/// Shapes C_g for `mode` along `tangent` (§5, Nelson et al. 2020).
///
/// # Errors
/// [`ShapingError::NonFiniteJacobian`], [`ShapingError::RankDeficient`], [`ShapingError::InvalidTangent`].
pub fn shape_mode(
    j: &Matrix3x4<f64>,
    tangent: &Vector3<f64>,
    mode: Mode,
    bounds: &Bounds,
) -> Result<ModeResult, ShapingError> {
    let a = normalised_jacobian(j)?;
    let t = unit_tangent(tangent)?;
    if mode == Mode::Passive {
        let c = Vector4::repeat(bounds.c_max());
        let (_, r_max, deflection) = about_tangent(j, &c, &t);
        return Ok(ModeResult {
            mode,
            c,
            ratio: r_max,
            deflection,
            eigen: EigenStructure::of(j, &c),
            certificate: Certificate::from_bound(0.0, 0.0),
            status: Status::Optimal,
            method: Method::ClosedForm,
            ratio_star: r_max,
            epsilon: 0.0,
            selection: Selection::AnyOptimal,
        });
    }
    let kind = if mode == Mode::Corrective {
        Kind::TangentMostCompliant
    } else {
        Kind::TangentStiffest
    };
    let mut sol = solve_axis(&a, &t, bounds, kind, false);
    let mut status = sol.status;
    if !sol.status.has_solution() {
        sol = solve_axis(&a, &t, bounds, kind, true);
        status = if sol.status.has_solution() {
            Status::Relaxed
        } else {
            sol.status
        };
    }
    let c = if sol.c.iter().all(|v| v.is_finite()) {
        sol.c
    } else {
        Vector4::repeat((bounds.c_min() * bounds.c_max()).sqrt())
    };
    let (r_min, r_max, deflection) = about_tangent(j, &c, &t);
    let ratio = if kind == Kind::TangentMostCompliant {
        r_max
    } else {
        r_min
    };
    Ok(ModeResult {
        mode,
        c,
        ratio,
        deflection,
        eigen: EigenStructure::of(j, &c),
        certificate: if status.has_solution() {
            sol.certificate
        } else {
            Certificate::local()
        },
        status,
        method: Method::Clarabel,
        ratio_star: ratio,
        epsilon: 0.0,
        selection: Selection::AnyOptimal,
    })
}

/// [`shape_mode`], then the practical second stage: among c within (1 + ε) of the certified optimal
/// ratio (τ kept a principal axis unless the first stage was [`Status::Relaxed`]), the c nearest
/// `previous` in log c, or the most central in the box when `previous` is `None`.
///
/// `epsilon = 0`, the passive mode (its closed-form optimum c = c_max is unique) and a box of ratio
/// 1 return the first stage's result; when the second stage cannot start (first stage not
/// certified) or fails, the first stage's c with [`Selection::FellBack`].
///
/// # Errors
/// As [`shape_mode`]; [`ShapingError::InvalidOption`] for ε outside [0, 10] or non-finite.
pub fn shape_mode_practical(
    j: &Matrix3x4<f64>,
    tangent: &Vector3<f64>,
    mode: Mode,
    bounds: &Bounds,
    epsilon: f64,
    previous: Option<&Vector4<f64>>,
) -> Result<ModeResult, ShapingError> {
    check_epsilon(epsilon)?;
    let first = shape_mode(j, tangent, mode, bounds)?;
    let rho = bounds.ratio();
    if epsilon == 0.0 || mode == Mode::Passive || rho <= 1.0 {
        return Ok(first);
    }
    let mut fell_back = first;
    fell_back.selection = Selection::FellBack;
    fell_back.epsilon = epsilon;
    let beta = first.certificate.bound;
    if !(first.certificate.certified && first.status.has_solution() && beta > 0.0) {
        return Ok(fell_back);
    }
    let a = normalised_jacobian(j)?;
    let t = unit_tangent(tangent)?;
    let kind = if mode == Mode::Corrective {
        Kind::TangentMostCompliant
    } else {
        Kind::TangentStiffest
    };
    // A hair inside the promise, so the solver's tolerance never crosses it.
    let bound = match kind {
        Kind::TangentStiffest => (1.0 + epsilon) * beta * (1.0 - 1e-7),
        Kind::TangentMostCompliant => beta / (1.0 + epsilon) * (1.0 + 1e-7),
    };
    let cmin = bounds.c_min();
    let usable = previous.filter(|p| p.iter().all(|v| v.is_finite() && *v > 0.0));
    let (target, selection) = match usable {
        Some(p) => (
            p.map(|v| (v / cmin).clamp(1.0, rho)),
            Selection::NearestPrevious,
        ),
        None => (Vector4::repeat(rho.sqrt()), Selection::MostCentral),
    };
    let keep_axis = first.status != Status::Relaxed;
    let Some(choice) =
        nearest_on_axis(&a, &t, rho, AxisSet::Ratio(kind, bound), &target, keep_axis)
    else {
        return Ok(fell_back);
    };
    let c = choice.u.map(|v| (v * cmin).clamp(cmin, bounds.c_max()));
    let (r_min, r_max, deflection) = about_tangent(j, &c, &t);
    let ratio = if kind == Kind::TangentMostCompliant {
        r_max
    } else {
        r_min
    };
    let kept = match kind {
        Kind::TangentStiffest => ratio <= (1.0 + epsilon) * beta,
        Kind::TangentMostCompliant => ratio >= beta / (1.0 + epsilon),
    };
    // Never report a broken promise (ratio outside the ε-set, or τ no longer a principal axis; a
    // relaxed first stage promised no axis, only the ratio).
    if !(kept && (!keep_axis || deflection <= first.deflection + 1e-6)) {
        return Ok(fell_back);
    }
    Ok(ModeResult {
        mode,
        c,
        ratio,
        deflection,
        eigen: EigenStructure::of(j, &c),
        certificate: first.certificate,
        status: if choice.status == Status::ReducedAccuracy {
            Status::ReducedAccuracy
        } else {
            first.status
        },
        method: first.method,
        ratio_star: first.ratio,
        epsilon,
        selection,
    })
}

/// `Mode` as its name ("assistive", …) for serde: rehab-core stays free of dependencies.
#[cfg(feature = "serde")]
mod mode_name {
    use super::Mode;

    pub(super) fn serialize<S: serde::Serializer>(m: &Mode, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(m)
    }

    pub(super) fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Mode, D::Error> {
        let name = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}
