//! Stiffness shaping: `shape_isotropy`, `shape_alignment`, `shape_mode`, `shape_path`.

use crate::conv::{self, Name, Real, M34, N3, V3};
use crate::errors::{detached, ToPyErr};
use crate::result_class;
use crate::robot::{tangents, PyRobot};
use pyo3::prelude::*;
use robot_kin::shaping::{self as sh, Bounds, ShapingError};

result_class!(
    PyIsotropyResult,
    "IsotropyResult",
    sh::IsotropyResult,
    "Result of `shape_isotropy`: compliances maximising λmin/λmax of C_g (Nelson Figs 15, 18).",
    |s| [
        c = s.c
            => "Actuator compliances c, shape (4,), each in [c_min, c_max] [rad/(N·m)].",
        kappa = s.kappa
            => "Aspect ratio κ = λmax/λmin of C_g at `c` (1 is a sphere); dimensionless.",
        certified = s.certified()
            => "True when the first stage is certified (convex solve, relative duality gap ≤ 1e-7) and, with ε > 0, κ(c) ≤ (1 + ε)·`bound`.",
        gap = s.gap()
            => "Relative duality gap |`κ*` − bound| / max(|bound|, 1e-12) of the first stage; NaN without a certificate.",
        status = s.status.to_string()
            => "Solver status: \"optimal\", \"reduced-accuracy\", \"infeasible\", \"unbounded\", \"not-converged\", \"numerical-error\" or \"relaxed\" (\"reduced-accuracy\" also when the second stage did not converge).",
        bound = s.certificate.bound
            => "Proven lower bound β on the optimal κ (from a dual feasible point); NaN without a certificate.",
        method = s.method.to_string()
            => "Solver of the first stage: \"fast-barrier\", \"clarabel\", or \"closed-form\" (c_min = c_max, c fixed).",
        iterations = s.iterations
            => "Iterations taken: Newton or interior-point steps of the first stage plus the second stage's Newton steps.",
        c_g = s.eigen.c_g
            => "Cartesian compliance matrix C_g = J diag(c) Jᵀ at `c` (its symmetric part), shape (3, 3) [m/N].",
        kappa_star = s.kappa_star
            => "`κ*`, the first stage's certified optimal aspect ratio; dimensionless.",
        epsilon = s.epsilon
            => "Tolerance ε of the second stage (`c` has κ(c) ≤ (1 + ε)·`bound`); 0 when `c` is the first stage's own optimum.",
        selection = s.selection.to_string()
            => "How `c` was chosen: \"any-optimal\" (the first stage's own c, ε = 0), \"nearest-previous\" (nearest `previous` in log c), \"most-central\" or \"fell-back\" (second stage could not run).",
        eigenvalues = s.eigen.eigenvalues
            => "Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N].",
        axes = s.eigen.axes
            => "Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant).",
    ]
);

result_class!(
    PyAlignmentResult,
    "AlignmentResult",
    sh::AlignmentResult,
    "Result of `shape_alignment`: compliances aligning the two most compliant axes with the path tangent (Nelson Fig 14).",
    |s| [
        c = s.c
            => "Actuator compliances c, shape (4,) [rad/(N·m)]: the answer (local or principal-axis) with the smaller misalignment, or the practical choice.",
        misalignment = s.misalignment
            => "Alignment objective at `c` (Nelson Fig 14): angle between the tangent and the nearer of the two most compliant axes of C_g, in [0, π/2] [rad].",
        certified = s.certified
            => "True when `misalignment` is proven globally optimal (`c` is the convex principal-axis answer, certified at 0).",
        status = s.status.to_string()
            => "Status of the answer `c` came from: \"optimal\", \"reduced-accuracy\", \"infeasible\", \"unbounded\", \"not-converged\", \"numerical-error\" or \"relaxed\".",
        lower_bound = s.lower_bound
            => "Proven lower bound on the alignment objective over the box [rad] (0 when certified; raised to `bracket_lower` when a bracket was computed).",
        method = s.method.to_string()
            => "Which answer `c` came from: \"clarabel\" (convex principal-axis problem) or \"local-multistart\" (local Nelder–Mead).",
        local_c = s.local.c
            => "Compliances of the local multistart answer, shape (4,) [rad/(N·m)].",
        local_misalignment = s.local.misalignment
            => "Alignment objective at `local_c` [rad].",
        principal_axis_c = s.principal_axis.c
            => "Compliances of the convex answer (tangent made the most compliant principal axis), shape (4,) [rad/(N·m)]; NaN when infeasible.",
        principal_axis_misalignment = s.principal_axis.misalignment
            => "Alignment objective at `principal_axis_c` [rad]; NaN when infeasible.",
        principal_axis_ratio = s.principal_axis.ratio
            => "Optimal λ_τ/λmax(N) of the convex answer (0 when the tangent cannot be made an eigenvector in the box); dimensionless.",
        selection = s.selection.to_string()
            => "How `c` was chosen: \"any-optimal\" (the solver's own point), \"nearest-previous\", \"most-central\" (among the exactly aligned c) or \"fell-back\".",
        bracket_lower = s.bracket.map_or(f64::NAN, |b| b.lower)
            => "Proven lower end of the certified bracket on the optimal misalignment [rad]; NaN without `bracket_tolerance` or when certified 0.",
        bracket_upper = s.bracket.map_or(f64::NAN, |b| b.upper)
            => "Upper end of the bracket: the best misalignment the bracket search reached [rad]; NaN when there is no bracket.",
        bracket_complete = s.bracket.is_some_and(|b| b.complete)
            => "True when the bracket search reached its tolerance; False when it stopped at its solve budget, or without a bracket.",
        eigenvalues = s.eigen.eigenvalues
            => "Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N].",
        axes = s.eigen.axes
            => "Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant).",
    ]
);

result_class!(
    PyModeResult,
    "ModeResult",
    sh::ModeResult,
    "Result of `shape_mode`: compliances for a rehabilitation mode (Nelson §5).",
    |s| [
        mode = s.mode.name()
            => "The mode solved: \"assistive\", \"resistive\", \"corrective\" or \"passive\".",
        c = s.c
            => "Actuator compliances c, shape (4,), each in [c_min, c_max] [rad/(N·m)].",
        ratio = s.ratio
            => "Tangent to normal compliance at `c`: λ_τ/λmin(N) for assistive/resistive, λ_τ/λmax(N) for corrective/passive (λ_τ = τᵀC_gτ, N: C_g across τ); dimensionless.",
        certified = s.certificate.certified
            => "True when the first stage's convex solve is certified (relative duality gap ≤ 1e-7; exact for passive).",
        gap = s.certificate.gap
            => "Relative duality gap of the first stage's certificate; NaN when it found no solution.",
        status = s.status.to_string()
            => "Solver status: \"optimal\", \"reduced-accuracy\", \"infeasible\", \"unbounded\", \"not-converged\", \"numerical-error\" or \"relaxed\" (\"relaxed\": the tangent could not be kept a principal axis).",
        deflection = s.deflection
            => "Angle between the tangent τ and C_g τ at `c` (0 when τ is a principal axis) [rad].",
        method = s.method.to_string()
            => "Solver: \"clarabel\", or \"closed-form\" (passive: every compliance at c_max).",
        ratio_star = s.ratio_star
            => "The first stage's certified optimal ratio (equal to `ratio` when `c` is its own point); dimensionless.",
        epsilon = s.epsilon
            => "Tolerance ε of the second stage: `ratio` ≤ (1 + ε)·bound (assistive, resistive) or ≥ bound/(1 + ε) (corrective); 0 when `c` is the first stage's own point.",
        selection = s.selection.to_string()
            => "How `c` was chosen: \"any-optimal\" (the first stage's own c), \"nearest-previous\", \"most-central\" or \"fell-back\" (second stage could not run).",
        eigenvalues = s.eigen.eigenvalues
            => "Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N].",
        axes = s.eigen.axes
            => "Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant).",
    ]
);

result_class!(
    PyPathShape,
    "PathShape",
    PathResult,
    "Result of `shape_path`: one shaping per waypoint, plus the fixed-elbow (z = 0) reference.",
    |s| [
        theta = rows(&s.shape.waypoints, |w| w.theta)
            => "Joint angles θ at each waypoint, shape (N, 4) [rad].",
        psi = col(&s.shape.waypoints, |w| w.psi)
            => "Elbow angle ψ on the elbow circle at each waypoint, shape (N,) [rad].",
        c = rows(&s.shape.waypoints, |w| w.c)
            => "Actuator compliances at each waypoint, shape (N, 4) [rad/(N·m)].",
        kappa = col(&s.shape.waypoints, |w| w.kappa)
            => "Aspect ratio κ = λmax/λmin of C_g(c) at each waypoint, shape (N,); dimensionless.",
        misalignment = col(&s.shape.waypoints, |w| w.misalignment)
            => "Alignment objective (Nelson Fig 14) at each waypoint's c, shape (N,) [rad].",
        cond_j = col(&s.shape.waypoints, |w| w.cond_j)
            => "Condition number of the actuator-input Jacobian J at each waypoint, shape (N,).",
        kappa_star = col(&s.shape.waypoints, |w| w.kappa_star)
            => "Certified optimal `κ*` at each waypoint's θ, shape (N,); NaN unless the objective is isotropy.",
        clearance = col(&s.shape.waypoints, |w| w.clearance)
            => "Robot–arm clearance beyond the contact ball at each waypoint, shape (N,) [m]; NaN without an arm, +inf when nothing is left to compare.",
        ratio = col(&s.shape.waypoints, |w| w.ratio)
            => "Mode ratio (tangent to normal compliance) at each waypoint, shape (N,); NaN unless the objective is a mode.",
        cost = col(&s.shape.waypoints, |w| w.cost)
            => "Node cost f(ψ) at each waypoint, shape (N,): ln `κ*` (isotropy), the misalignment in rad (alignment), ±ln of the optimal ratio (modes), −ln λmin (passive).",
        certified = s.shape.waypoints.iter().all(|w| w.certified)
            => "True when every waypoint's shaping is certified.",
        status = path_status(&s.shape.waypoints)
            => "The first waypoint status other than \"optimal\", else \"optimal\" (the values of `IsotropyResult.status`).",
        total_cost = s.shape.total_cost
            => "Total cost of the path: the node costs `cost` plus the smoothness terms in ψ and ln c.",
        reference_theta = rows(&s.shape.reference, |w| w.theta)
            => "Joint angles θ of the fixed z = 0 elbow reference, shape (N, 4) [rad].",
        reference_psi = col(&s.shape.reference, |w| w.psi)
            => "Elbow angle ψ of the reference at each waypoint, shape (N,) [rad].",
        reference_c = rows(&s.shape.reference, |w| w.c)
            => "Actuator compliances of the reference, shape (N, 4) [rad/(N·m)].",
        reference_kappa = col(&s.shape.reference, |w| w.kappa)
            => "Aspect ratio κ of the reference at each waypoint, shape (N,).",
        reference_misalignment = col(&s.shape.reference, |w| w.misalignment)
            => "Alignment objective of the reference at each waypoint, shape (N,) [rad].",
        reference_cond_j = col(&s.shape.reference, |w| w.cond_j)
            => "Condition number of J for the reference at each waypoint, shape (N,).",
        reference_kappa_star = col(&s.shape.reference, |w| w.kappa_star)
            => "`κ*` of the reference at each waypoint, shape (N,); NaN unless isotropy.",
        reference_clearance = col(&s.shape.reference, |w| w.clearance)
            => "Robot–arm clearance of the reference at each waypoint, shape (N,) [m]; NaN without an arm.",
        reference_cost = s.shape.reference_cost
            => "Total cost of the reference path (as `total_cost`).",
        constraints_met = s.shape.constraints_met
            => "True when the path meets the ψ-rate, joint-rate and clearance constraints; False when none did and the fixed-elbow path was kept, or it breaks them.",
        max_psi_step = s.shape.max_psi_step()
            => "Largest |wrap(ψ_k − ψ_(k−1))| between neighbouring waypoints [rad].",
        dl = s.dl.as_slice()
            => "Carriage position of each joint's antagonistic VSM pair at each waypoint (both carriages of joint i at dl_i), shape (N, 4) [m]; NaN without `vsm`.",
        carriage_travel = s.carriage_travel.as_slice()
            => "Largest |dl_i,k − dl_i,(k−1)| over the four joints from the previous waypoint, shape (N,) (0 at the first) [m]; NaN without `vsm`.",
    ]
);

/// The rehabilitation mode named `mode`, or a `ShapingError` listing the names.
pub(crate) fn parse_mode(mode: &Name) -> PyResult<sh::Mode> {
    mode.0.parse().map_err(|_| {
        ShapingError::UnknownName {
            what: "mode",
            name: mode.0.clone(),
            expected: "assistive, resistive, corrective or passive",
        }
        .to_py()
    })
}

fn bounds(c_min: Real, c_max: Real) -> Result<Bounds, ShapingError> {
    Bounds::new(c_min.0, c_max.0)
}

/// Compliances c ∈ [c_min, c_max]⁴ that make C_g = J diag(c) Jᵀ as isotropic as possible
/// (maximise λmin/λmax; a convex SDP solved with a duality-gap certificate), then the practical
/// choice: among c with κ(c) ≤ (1 + ε)·β (β the proven lower bound on the optimum) the c nearest
/// `previous` in log c, or without `previous` the most central in the box (GIL released).
///
/// Args:
///     jacobian: J, shape (3, 4) (the input-space Jacobian of eq 19 by default) [m/rad].
///     c_min: lower compliance bound [rad/(N·m)], > 0.
///     c_max: upper compliance bound [rad/(N·m)], ≥ c_min.
///     epsilon: ε ∈ [0, 10]; 0 returns the optimiser's own (arbitrary) optimal c.
///     previous: the previous waypoint's c, shape (4,), or None.
///
/// Returns:
///     IsotropyResult: `.c` (4,), `.kappa` = κ(c), `.kappa_star` (certified optimum), `.epsilon`,
///     `.selection`, `.certified`, `.gap`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: non-finite or rank-deficient J, bad bounds, ε out of range.
#[pyfunction]
#[pyo3(signature = (jacobian, c_min = Real(0.01), c_max = Real(10.0), epsilon = Real(0.01), previous = None), text_signature = "(jacobian, c_min=0.01, c_max=10.0, epsilon=0.01, previous=None)")]
pub fn shape_isotropy(
    py: Python<'_>,
    jacobian: M34,
    c_min: Real,
    c_max: Real,
    epsilon: Real,
    previous: Option<crate::conv::V4>,
) -> PyResult<PyIsotropyResult> {
    let prev = previous.map(|p| p.0);
    let r = detached(py, move || {
        sh::shape_isotropy_practical(
            &jacobian.0,
            &bounds(c_min, c_max)?,
            epsilon.0,
            prev.as_ref(),
        )
    })?;
    conv::finite_out(
        "shape_isotropy",
        &[r.c[0], r.c[1], r.c[2], r.c[3], r.kappa, r.kappa_star],
    )?;
    Ok(PyIsotropyResult { inner: r })
}

/// Compliances minimising the paper's alignment objective: the angle between the path tangent and
/// the nearer of the two most compliant axes of C_g (Nelson Fig 14; local multistart as fmincon,
/// plus the convex principal-axis problem solved globally; GIL released). Where the convex answer
/// certifies 0, `practical` picks among the exactly aligned c the one nearest `previous` in log c
/// (or the most central); `bracket_tolerance` asks for a certified bracket on the optimum where it
/// is not certified 0 (branch and bound, up to seconds).
///
/// Args:
///     jacobian: J, shape (3, 4) [m/rad].
///     tangent: path direction, shape (3,), non-zero.
///     c_min: lower compliance bound [rad/(N·m)].
///     c_max: upper compliance bound [rad/(N·m)].
///     previous: the previous waypoint's c, shape (4,), or None.
///     practical: choose among the exactly aligned c (False: the SDP's own point).
///     bracket_tolerance: width of the certified bracket [rad], > 0, or None.
///
/// Returns:
///     AlignmentResult: `.c`, `.misalignment` [rad], `.certified`, `.lower_bound` [rad],
///     `.selection`, `.bracket_lower`/`.bracket_upper` [rad], `.bracket_complete`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: non-finite or rank-deficient J, zero tangent, bad bounds, bad tolerance.
#[pyfunction]
#[pyo3(signature = (jacobian, tangent, c_min = Real(0.01), c_max = Real(10.0), previous = None, practical = true, bracket_tolerance = None), text_signature = "(jacobian, tangent, c_min=0.01, c_max=10.0, previous=None, practical=True, bracket_tolerance=None)")]
#[allow(clippy::too_many_arguments)] // the Python signature
pub fn shape_alignment(
    py: Python<'_>,
    jacobian: M34,
    tangent: V3,
    c_min: Real,
    c_max: Real,
    previous: Option<crate::conv::V4>,
    practical: bool,
    bracket_tolerance: Option<Real>,
) -> PyResult<PyAlignmentResult> {
    let opts = sh::AlignmentOptions {
        practical,
        previous: previous.map(|p| p.0),
        bracket_tolerance: bracket_tolerance.map(|t| t.0),
        ..sh::AlignmentOptions::default()
    };
    let r = detached(py, move || {
        sh::shape_alignment_with(&jacobian.0, &tangent.0, &bounds(c_min, c_max)?, &opts)
    })?;
    conv::finite_out(
        "shape_alignment",
        &[r.c[0], r.c[1], r.c[2], r.c[3], r.misalignment],
    )?;
    Ok(PyAlignmentResult { inner: r })
}

/// Compliances for a rehabilitation mode along a tangent (Nelson §5): "assistive" and
/// "resistive" stiff along the tangent, "corrective" stiff across it, "passive" as compliant as the
/// bounds allow (GIL released).
///
/// Args:
///     jacobian: J, shape (3, 4) [m/rad].
///     tangent: path direction, shape (3,), non-zero.
///     mode: "assistive", "resistive", "corrective" or "passive".
///     c_min: lower compliance bound [rad/(N·m)].
///     c_max: upper compliance bound [rad/(N·m)].
///     epsilon: ε ∈ [0, 10] of the practical second stage (among c within (1 + ε) of the certified
///         optimal ratio, the nearest `previous` in log c, or the most central); 0: the optimiser's
///         own (extreme) c.
///     previous: the previous waypoint's c, shape (4,), or None.
///
/// Returns:
///     ModeResult: `.c`, `.ratio` (tangent to normal compliance at c), `.ratio_star` (the
///     certified optimum), `.epsilon`, `.selection`, `.certified`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: unknown mode, non-finite or rank-deficient J, zero tangent, bad bounds.
#[pyfunction]
#[pyo3(signature = (jacobian, tangent, mode, c_min = Real(0.01), c_max = Real(10.0), epsilon = Real(0.01), previous = None), text_signature = "(jacobian, tangent, mode, c_min=0.01, c_max=10.0, epsilon=0.01, previous=None)")]
#[allow(clippy::too_many_arguments)] // the Python signature
pub fn shape_mode(
    py: Python<'_>,
    jacobian: M34,
    tangent: V3,
    mode: Name,
    c_min: Real,
    c_max: Real,
    epsilon: Real,
    previous: Option<crate::conv::V4>,
) -> PyResult<PyModeResult> {
    let m = parse_mode(&mode)?;
    let prev = previous.map(|p| p.0);
    let r = detached(py, move || {
        sh::shape_mode_practical(
            &jacobian.0,
            &tangent.0,
            m,
            &bounds(c_min, c_max)?,
            epsilon.0,
            prev.as_ref(),
        )
    })?;
    conv::finite_out("shape_mode", &[r.c[0], r.c[1], r.c[2], r.c[3], r.ratio])?;
    Ok(PyModeResult { inner: r })
}

/// The `shape_path` result: robot_kin's path shaping plus what the binding adds, the carriage
/// positions of the VSM pair and their travel (NaN without `vsm`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PathResult {
    /// The path shaping.
    shape: sh::PathShape,
    /// Carriage position of each joint's pair at each waypoint [m].
    dl: Vec<nalgebra::Vector4<f64>>,
    /// Largest carriage step over the four joints from the previous waypoint [m].
    carriage_travel: Vec<f64>,
}

/// One value of each waypoint.
fn col(w: &[sh::WaypointShape], f: impl Fn(&sh::WaypointShape) -> f64) -> Vec<f64> {
    w.iter().map(f).collect()
}

/// One 4-vector of each waypoint, as the rows of an (N, 4) array.
fn rows(
    w: &[sh::WaypointShape],
    f: impl Fn(&sh::WaypointShape) -> nalgebra::Vector4<f64>,
) -> Vec<nalgebra::Vector4<f64>> {
    w.iter().map(f).collect()
}

/// The first waypoint status other than optimal, else optimal.
fn path_status(w: &[sh::WaypointShape]) -> String {
    w.iter()
        .map(|s| s.status)
        .find(|s| *s != sh::Status::Optimal)
        .unwrap_or(sh::Status::Optimal)
        .to_string()
}

/// Shapes the compliances along a path, with the elbow placed by `elbow`: "z0" (elbow in the plane
/// z = 0, Nelson Fig 12), "pinv" (pseudoinverse path, Fig 13) or "free" (the elbow angle ψ
/// optimised together with the compliances by dynamic programming; never worse than z0). GIL
/// released.
///
/// Args:
///     robot: the Robot.
///     points: waypoints, shape (N, 3) [m].
///     objective: "isotropy", "alignment" or a mode name ("assistive", …).
///     elbow: "z0", "pinv" or "free".
///     c_min: lower compliance bound [rad/(N·m)].
///     c_max: upper compliance bound [rad/(N·m)].
///     tangent: path tangents, shape (N, 3) or (3,); default: central differences of `points`.
///     epsilon: ε of the practical isotropy stage (κ within (1 + ε) of the certified optimum,
///         the smoothest c along the path); 0 for the optimiser's own optimal c.
///     arm: the patient's arm: None, "synthetic" (the Fig 16 stand-in: shoulder (0.1, 0.8, 0.9),
///         segments 0.55/0.5, elbow lowest) or one polyline per waypoint, shape (N, M, 3) [m].
///     clearance: smallest admissible robot–arm clearance [m] (free ψ excludes closer elbows).
///     psi_rate: largest ψ step between neighbouring waypoints [rad].
///     joint_rate: largest joint-angle step between neighbouring waypoints [rad].
///     vsm: None, a preset name ("fig8", "fig9"), or a mechanism (`BeltIdlerVsm`: the
///         antagonistic pair of two such spans; `AntagonisticVsm`): the antagonistic VSM joint on
///         every actuator; the compliance bounds become the pair's reachable range over the
///         carriage range (c_min, c_max are ignored) and `.dl`, `.carriage_travel` are filled.
///     carriage: (dl_min, dl_max), the carriage range of `vsm`; default: the preset's range (a
///         mechanism equal to a preset's takes that preset's range; any other needs it).
///
/// Returns:
///     PathShape: `.theta` (N, 4), `.psi` (N,), `.c` (N, 4), `.kappa`, `.kappa_star`,
///     `.misalignment`, `.cond_j`, `.clearance` (N,; NaN without an arm), `.constraints_met`,
///     `.max_psi_step`, `.dl` (N, 4) and `.carriage_travel` (N,) with a VSM (NaN without one), and the
///     same with a `reference_` prefix for the fixed z = 0 elbow.
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: unknown objective/elbow, bad bounds or options, a waypoint the robot cannot reach.
///     KinematicsError: fewer than 2 points without `tangent`.
///     VsmError: a VSM preset without a usable stiffness range.
#[pyfunction]
#[pyo3(
    signature = (robot, points, objective = Name("isotropy".into()), elbow = Name("z0".into()), c_min = Real(0.01), c_max = Real(10.0), tangent = None, epsilon = Real(sh::DEFAULT_EPSILON), arm = None, clearance = Real(sh::DEFAULT_CLEARANCE), psi_rate = Real(sh::DEFAULT_PSI_RATE), joint_rate = Real(sh::DEFAULT_JOINT_RATE), vsm = None, carriage = None),
    text_signature = "(robot, points, objective='isotropy', elbow='z0', c_min=0.01, c_max=10.0, tangent=None, epsilon=0.01, arm=None, clearance=0.05, psi_rate=0.25, joint_rate=0.35, vsm=None, carriage=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn shape_path(
    py: Python<'_>,
    robot: &Bound<'_, PyAny>,
    points: N3,
    objective: Name,
    elbow: Name,
    c_min: Real,
    c_max: Real,
    tangent: Option<&Bound<'_, PyAny>>,
    epsilon: Real,
    arm: Option<&Bound<'_, PyAny>>,
    clearance: Real,
    psi_rate: Real,
    joint_rate: Real,
    vsm: Option<&Bound<'_, PyAny>>,
    carriage: Option<(Real, Real)>,
) -> PyResult<PyPathShape> {
    let robot = robot
        .cast::<PyRobot>()
        .map_err(|_| {
            crate::errors::input(format!(
                "robot: expected a Robot, got {}",
                robot
                    .get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?
        .get()
        .inner;
    let obj: sh::Objective = objective.0.parse().map_err(|e: ShapingError| e.to_py())?;
    let elb: sh::Elbow = elbow.0.parse().map_err(|e: ShapingError| e.to_py())?;
    let pts = points.0;
    let tans = match tangent {
        None => tangents(&pts).map_err(|e| e.to_py())?,
        Some(t) if t.is_none() => tangents(&pts).map_err(|e| e.to_py())?,
        Some(t) => match t.extract::<N3>() {
            Ok(n) if n.0.len() == pts.len() => n.0,
            Ok(n) => {
                return Err(crate::errors::input(format!(
                    "tangent: expected shape ({}, 3) or (3,), got ({}, 3)",
                    pts.len(),
                    n.0.len()
                )))
            }
            Err(_) => vec![t.extract::<V3>()?.0; pts.len()],
        },
    };
    let human = match arm {
        None => None,
        Some(a) if a.is_none() => None,
        Some(a) => match a.extract::<String>() {
            Ok(name) if name == "synthetic" => Some(robot_kin::HumanArm::synthetic()),
            Ok(name) => {
                return Err(crate::errors::input(format!(
                "arm: expected None, \"synthetic\" or polylines of shape (N, M, 3), got {name:?}"
            )))
            }
            Err(_) => {
                let lines: Vec<N3> = a.extract().map_err(|_| {
                    crate::errors::input(
                        "arm: expected None, \"synthetic\" or polylines of shape (N, M, 3)"
                            .to_owned(),
                    )
                })?;
                Some(robot_kin::HumanArm::Measured(
                    lines.into_iter().map(|l| l.0).collect(),
                ))
            }
        },
    };
    let map = match vsm_joint(vsm, carriage)? {
        None => None,
        Some((pair, dl_min, dl_max)) => Some(
            pair.stiffness_map(dl_min, dl_max, 81)
                .map_err(|e| e.to_py())?,
        ),
    };
    let b = match &map {
        Some(m) => Bounds::new(1.0 / m.k_max(), 1.0 / m.k_min()).map_err(|e| e.to_py())?,
        None => bounds(c_min, c_max).map_err(|e| e.to_py())?,
    };
    let opts = sh::RedundancyOptions {
        epsilon: epsilon.0,
        clearance: clearance.0,
        psi_rate: psi_rate.0,
        joint_rate: joint_rate.0,
        ..sh::RedundancyOptions::default()
    };
    let path = robot_kin::Path {
        points: pts,
        tangents: tans,
    };
    let r = detached(py, move || {
        sh::shape_path_with(&robot, &path, obj, elb, &b, &opts, human.as_ref())
    })?;
    let (dl, carriage_travel) = match &map {
        Some(m) => {
            // The carriage positions of the pair (both carriages of joint i at dl_i), from the map.
            let mut dl: Vec<nalgebra::Vector4<f64>> = Vec::with_capacity(r.waypoints.len());
            let mut travel = Vec::with_capacity(r.waypoints.len());
            for w in &r.waypoints {
                let mut d = nalgebra::Vector4::repeat(f64::NAN);
                for i in 0..4 {
                    let k = (1.0 / w.c[i]).clamp(m.k_min(), m.k_max());
                    d[i] = m.dl_for(k).map_or(f64::NAN, |s| s.dl);
                }
                travel.push(dl.last().map_or(0.0, |p: &nalgebra::Vector4<f64>| {
                    (0..4).map(|i| (d[i] - p[i]).abs()).fold(0.0, f64::max)
                }));
                dl.push(d);
            }
            (dl, travel)
        }
        None => {
            let n = r.waypoints.len();
            (
                vec![nalgebra::Vector4::repeat(f64::NAN); n],
                vec![f64::NAN; n],
            )
        }
    };
    Ok(PyPathShape {
        inner: PathResult {
            shape: r,
            dl,
            carriage_travel,
        },
    })
}

/// [`shape_isotropy`] for N Jacobians in one call (GIL released, rows split over `threads`),
/// each waypoint independent (no `previous`: the most central ε-optimal c of each).
///
/// Args:
///     jacobians: J, shape (N, 3, 4) [m/rad]; N ≤ MAX_ROWS.
///     c_min: lower compliance bound [rad/(N·m)], > 0.
///     c_max: upper compliance bound [rad/(N·m)], ≥ c_min.
///     epsilon: ε ∈ [0, 10].
///     threads: worker threads for the rows: None = all cores (rayon's pool, RAYON_NUM_THREADS),
///         1 = the calling thread; the result is the same for any value.
///
/// Returns:
///     dict: "c" (N, 4), "kappa" (N,), "kappa_star" (N,), "certified" (N,) bool, "gap" (N,),
///     "status" (list of N str, the values of `IsotropyResult.status`).
///
/// Raises:
///     InputError: wrong shape or type, N too large, a non-finite result (names the row),
///         threads 0.
///     ShapingError: non-finite or rank-deficient J, bad bounds, ε out of range (names the row).
#[pyfunction]
#[pyo3(signature = (jacobians, c_min = Real(0.01), c_max = Real(10.0), epsilon = Real(0.01), threads = None), text_signature = "(jacobians, c_min=0.01, c_max=10.0, epsilon=0.01, threads=None)")]
pub fn shape_isotropy_batch<'py>(
    py: Python<'py>,
    jacobians: &Bound<'py, PyAny>,
    c_min: Real,
    c_max: Real,
    epsilon: Real,
    threads: Option<conv::Count>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    use numpy::PyArray1;
    let (n, js) = conv::flat_stack(jacobians, 3, 4, "jacobians")?;
    let b = bounds(c_min, c_max).map_err(|e| e.to_py())?;
    let eps = epsilon.0;
    let threads = threads.map(|t| t.0);
    let results = detached(py, move || {
        let js: Vec<nalgebra::Matrix3x4<f64>> = js
            .chunks_exact(12)
            .map(nalgebra::Matrix3x4::from_row_slice)
            .collect();
        robot_kin::batch::shape_isotropy(&js, &b, eps, threads)
    })?;
    // Straight from the results, a column at a time.
    let col = |f: fn(&sh::IsotropyResult) -> f64| PyArray1::from_iter(py, results.iter().map(f));
    let d = pyo3::types::PyDict::new(py);
    let c = numpy::ndarray::Array2::from_shape_fn((n, 4), |(i, k)| results[i].c[k]);
    d.set_item("c", numpy::IntoPyArray::into_pyarray(c, py))?;
    d.set_item("kappa", col(|r| r.kappa))?;
    d.set_item("kappa_star", col(|r| r.kappa_star))?;
    d.set_item(
        "certified",
        PyArray1::from_iter(py, results.iter().map(|r| r.certified())),
    )?;
    d.set_item("gap", col(|r| r.gap()))?;
    d.set_item(
        "status",
        results
            .iter()
            .map(|r| r.status.to_string())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// The antagonistic joint and carriage range that `shape_path(vsm=..., carriage=...)` names.
#[allow(clippy::type_complexity)]
fn vsm_joint(
    vsm: Option<&Bound<'_, PyAny>>,
    carriage: Option<(Real, Real)>,
) -> PyResult<Option<(vsm_core::AntagonisticVsm, f64, f64)>> {
    let Some(v) = vsm else { return Ok(None) };
    if v.is_none() {
        return Ok(None);
    }
    let (pair, preset) = if let Ok(name) = v.extract::<Name>() {
        let p = vsm_core::VsmPreset::by_name(&name.0).ok_or_else(|| {
            crate::errors::input(format!(
                "vsm: expected None, \"fig8\", \"fig9\", a BeltIdlerVsm or an AntagonisticVsm, got {:?}",
                name.0
            ))
        })?;
        (vsm_core::AntagonisticVsm::from_span(p.vsm), Some(p))
    } else {
        let pair = if let Ok(b) = v.cast::<crate::vsm::PyBeltIdlerVsm>() {
            vsm_core::AntagonisticVsm::from_span(b.get().inner)
        } else if let Ok(a) = v.cast::<crate::vsm::PyAntagonisticVsm>() {
            a.get().inner
        } else {
            return Err(crate::errors::input(format!(
                "vsm: expected None, a preset name, a BeltIdlerVsm or an AntagonisticVsm, got {}",
                v.get_type().name()?
            )));
        };
        let preset = ["fig8", "fig9"]
            .iter()
            .filter_map(|n| vsm_core::VsmPreset::by_name(n))
            .find(|p| p.vsm == *pair.span());
        (pair, preset)
    };
    let (dl_min, dl_max) = match (carriage, preset) {
        (Some((a, b)), _) => (a.0, b.0),
        (None, Some(p)) => (p.dl_min, p.dl_max),
        (None, None) => {
            return Err(crate::errors::input(
                "vsm: a mechanism that is not a preset needs carriage=(dl_min, dl_max)",
            ))
        }
    };
    Ok(Some((pair, dl_min, dl_max)))
}
