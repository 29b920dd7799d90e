//! Stiffness shaping: `shape_isotropy`, `shape_alignment`, `shape_mode`, `shape_path`.

use crate::conv::{Name, Real, M34, N3, V3};
use crate::errors::{detached, ToPyErr};
use crate::record::{Record, Val};
use crate::record_class;
use crate::robot::{tangents, PyRobot};
use pyo3::prelude::*;
use robot_kin::shaping::{self as sh, Bounds, EigenStructure, ShapingError};

record_class!(
    PyIsotropyResult,
    "IsotropyResult",
    "Result of `shape_isotropy`: compliances maximising λmin/λmax of C_g (Nelson Figs 15, 18).",
    [
        c,
        kappa,
        certified,
        gap,
        status,
        bound,
        method,
        iterations,
        eigenvalues,
        axes,
        c_g
    ]
);
record_class!(
    PyAlignmentResult,
    "AlignmentResult",
    "Result of `shape_alignment`: compliances aligning the two most compliant axes with the path tangent (Nelson Fig 14).",
    [c, misalignment, certified, status, lower_bound, method, eigenvalues, axes, local_c, local_misalignment, principal_axis_c, principal_axis_misalignment, principal_axis_ratio]
);
record_class!(
    PyModeResult,
    "ModeResult",
    "Result of `shape_mode`: compliances for a rehabilitation mode (Nelson §5).",
    [
        mode,
        c,
        ratio,
        certified,
        gap,
        status,
        deflection,
        method,
        eigenvalues,
        axes
    ]
);
record_class!(
    PyPathShape,
    "PathShape",
    "Result of `shape_path`: one shaping per waypoint, plus the fixed-elbow (z = 0) reference.",
    [
        theta,
        psi,
        c,
        kappa,
        misalignment,
        cond_j,
        ratio,
        cost,
        certified,
        status,
        total_cost,
        reference_theta,
        reference_psi,
        reference_c,
        reference_kappa,
        reference_misalignment,
        reference_cond_j,
        reference_cost
    ]
);

fn bounds(c_min: Real, c_max: Real) -> Result<Bounds, ShapingError> {
    Bounds::new(c_min.0, c_max.0)
}

fn eigen(r: Record, e: &EigenStructure) -> Record {
    r.with("eigenvalues", Val::a1(e.eigenvalues.as_slice().to_vec()))
        .with("axes", Val::mat(&e.axes))
}

fn c4(c: &nalgebra::Vector4<f64>) -> Val {
    Val::a1(c.as_slice().to_vec())
}

/// Compliances c ∈ [c_min, c_max]⁴ that make C_g = J diag(c) Jᵀ as isotropic as possible
/// (maximise λmin/λmax; a convex SDP solved with a duality-gap certificate; GIL released).
///
/// Args:
///     jacobian: J, shape (3, 4) (the input-space Jacobian of eq 19 by default) [m/rad].
///     c_min: lower compliance bound [rad/(N·m)], > 0.
///     c_max: upper compliance bound [rad/(N·m)], ≥ c_min.
///
/// Returns:
///     IsotropyResult: `.c` (4,), `.kappa` = λmax/λmin, `.certified`, `.gap`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: non-finite or rank-deficient J, bad bounds.
#[pyfunction]
#[pyo3(signature = (jacobian, c_min = Real(0.01), c_max = Real(10.0)), text_signature = "(jacobian, c_min=0.01, c_max=10.0)")]
pub fn shape_isotropy(
    py: Python<'_>,
    jacobian: M34,
    c_min: Real,
    c_max: Real,
) -> PyResult<PyIsotropyResult> {
    let r = detached(py, move || {
        sh::shape_isotropy(&jacobian.0, &bounds(c_min, c_max)?)
    })?;
    let rec = Record::default()
        .with("c", c4(&r.c))
        .with("kappa", Val::F(r.kappa))
        .with("certified", Val::B(r.certified()))
        .with("gap", Val::F(r.gap()))
        .with("status", Val::S(r.status.to_string()))
        .with("bound", Val::F(r.certificate.bound))
        .with("method", Val::S(format!("{:?}", r.method)))
        .with("iterations", Val::I(i64::from(r.iterations)))
        .with("c_g", Val::mat(&r.eigen.c_g));
    Ok(PyIsotropyResult {
        rec: eigen(rec, &r.eigen),
    })
}

/// Compliances minimising the paper's alignment objective: the angle between the path tangent and
/// the nearer of the two most compliant axes of C_g (Nelson Fig 14; local multistart as fmincon,
/// plus the convex principal-axis problem solved globally; GIL released).
///
/// Args:
///     jacobian: J, shape (3, 4) [m/rad].
///     tangent: path direction, shape (3,), non-zero.
///     c_min: lower compliance bound [rad/(N·m)].
///     c_max: upper compliance bound [rad/(N·m)].
///
/// Returns:
///     AlignmentResult: `.c`, `.misalignment` [rad], `.certified`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: non-finite or rank-deficient J, zero tangent, bad bounds.
#[pyfunction]
#[pyo3(signature = (jacobian, tangent, c_min = Real(0.01), c_max = Real(10.0)), text_signature = "(jacobian, tangent, c_min=0.01, c_max=10.0)")]
pub fn shape_alignment(
    py: Python<'_>,
    jacobian: M34,
    tangent: V3,
    c_min: Real,
    c_max: Real,
) -> PyResult<PyAlignmentResult> {
    let r = detached(py, move || {
        sh::shape_alignment(&jacobian.0, &tangent.0, &bounds(c_min, c_max)?)
    })?;
    let rec = Record::default()
        .with("c", c4(&r.c))
        .with("misalignment", Val::F(r.misalignment))
        .with("certified", Val::B(r.certified))
        .with("status", Val::S(r.status.to_string()))
        .with("lower_bound", Val::F(r.lower_bound))
        .with("method", Val::S(format!("{:?}", r.method)))
        .with("local_c", c4(&r.local.c))
        .with("local_misalignment", Val::F(r.local.misalignment))
        .with("principal_axis_c", c4(&r.principal_axis.c))
        .with(
            "principal_axis_misalignment",
            Val::F(r.principal_axis.misalignment),
        )
        .with("principal_axis_ratio", Val::F(r.principal_axis.ratio));
    Ok(PyAlignmentResult {
        rec: eigen(rec, &r.eigen),
    })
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
///
/// Returns:
///     ModeResult: `.c`, `.ratio` (tangent to normal compliance), `.certified`, `.status`, ….
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: unknown mode, non-finite or rank-deficient J, zero tangent, bad bounds.
#[pyfunction]
#[pyo3(signature = (jacobian, tangent, mode, c_min = Real(0.01), c_max = Real(10.0)), text_signature = "(jacobian, tangent, mode, c_min=0.01, c_max=10.0)")]
pub fn shape_mode(
    py: Python<'_>,
    jacobian: M34,
    tangent: V3,
    mode: Name,
    c_min: Real,
    c_max: Real,
) -> PyResult<PyModeResult> {
    let m: sh::Mode = mode.0.parse().map_err(|e: ShapingError| e.to_py())?;
    let r = detached(py, move || {
        sh::shape_mode(&jacobian.0, &tangent.0, m, &bounds(c_min, c_max)?)
    })?;
    let rec = Record::default()
        .with("mode", Val::S(mode.0.clone()))
        .with("c", c4(&r.c))
        .with("ratio", Val::F(r.ratio))
        .with("certified", Val::B(r.certificate.certified))
        .with("gap", Val::F(r.certificate.gap))
        .with("status", Val::S(r.status.to_string()))
        .with("deflection", Val::F(r.deflection))
        .with("method", Val::S(format!("{:?}", r.method)));
    Ok(PyModeResult {
        rec: eigen(rec, &r.eigen),
    })
}

fn path_rec(rec: Record, prefix: bool, w: &[sh::WaypointShape]) -> Record {
    let col = |f: fn(&sh::WaypointShape) -> f64| Val::a1(w.iter().map(f).collect());
    let theta: Vec<_> = w.iter().map(|s| s.theta).collect();
    let c: Vec<_> = w.iter().map(|s| s.c).collect();
    let name = |plain: &'static str, pre: &'static str| if prefix { pre } else { plain };
    let mut rec = rec
        .with(name("theta", "reference_theta"), Val::a2(&theta))
        .with(name("psi", "reference_psi"), col(|s| s.psi))
        .with(name("c", "reference_c"), Val::a2(&c))
        .with(name("kappa", "reference_kappa"), col(|s| s.kappa))
        .with(
            name("misalignment", "reference_misalignment"),
            col(|s| s.misalignment),
        )
        .with(name("cond_j", "reference_cond_j"), col(|s| s.cond_j));
    if !prefix {
        rec = rec
            .with("ratio", col(|s| s.ratio))
            .with("cost", col(|s| s.cost))
            .with("certified", Val::B(w.iter().all(|s| s.certified)))
            .with(
                "status",
                Val::S(
                    w.iter()
                        .map(|s| s.status)
                        .find(|s| *s != sh::Status::Optimal)
                        .unwrap_or(sh::Status::Optimal)
                        .to_string(),
                ),
            );
    }
    rec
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
///
/// Returns:
///     PathShape: `.theta` (N, 4), `.psi` (N,), `.c` (N, 4), `.kappa`, `.misalignment`, `.cond_j`
///     (N,), and the same with a `reference_` prefix for the fixed z = 0 elbow.
///
/// Raises:
///     InputError: wrong shape or type.
///     ShapingError: unknown objective/elbow, bad bounds, a waypoint the robot cannot reach.
///     KinematicsError: fewer than 2 points without `tangent`.
#[pyfunction]
#[pyo3(
    signature = (robot, points, objective = Name("isotropy".into()), elbow = Name("z0".into()), c_min = Real(0.01), c_max = Real(10.0), tangent = None),
    text_signature = "(robot, points, objective='isotropy', elbow='z0', c_min=0.01, c_max=10.0, tangent=None)"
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
    let path = robot_kin::Path {
        points: pts,
        tangents: tans,
    };
    let r = detached(py, move || {
        sh::shape_path(
            &robot,
            &path,
            obj,
            elb,
            &bounds(c_min, c_max)?,
            &sh::RedundancyOptions::default(),
        )
    })?;
    let rec =
        path_rec(Record::default(), false, &r.waypoints).with("total_cost", Val::F(r.total_cost));
    let rec = path_rec(rec, true, &r.reference).with("reference_cost", Val::F(r.reference_cost));
    Ok(PyPathShape { rec })
}
