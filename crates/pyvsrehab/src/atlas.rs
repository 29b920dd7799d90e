//! `workspace_atlas`: the binding of `robot_kin::atlas` (GIL released). `pyvsrehab.atlas` builds
//! the local and the Dask-distributed calls on it.

use crate::conv::{Count, Real, N3};
use crate::errors::{detached, input, ToPyErr};
use crate::robot::PyRobot;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use robot_kin::atlas::{self, AtlasOptions};
use robot_kin::shaping::Bounds;
use robot_kin::IkBranch;

/// The workspace atlas of `points` (see `pyvsrehab.atlas`): per point the ψ of a uniform grid of
/// `psi_count` with the lowest certified κ* among those clear of `arm`, and its c, clearance,
/// cond(J) (GIL released; `threads` rayon workers, None = all cores).
///
/// Args:
///     robot: the Robot.
///     points: task points, shape (N, 3) [m]; N ≤ MAX_ROWS.
///     psi_count: ψ grid size over [−π, π), 1..=100000.
///     c_min: lower compliance bound [rad/(N·m)].
///     c_max: upper compliance bound [rad/(N·m)].
///     epsilon: ε of the practical c at the chosen ψ.
///     branch: IK branch 0–3.
///     arm: None or the patient's arm, a polyline (M, 3) [m], M ≥ 2.
///     clearance: smallest admissible robot–arm clearance [m].
///     threads: None or ≥ 1.
///
/// Returns:
///     dict: "status" (list of str: "ok", "unreachable", "no-admissible-psi"), "psi", "kappa_star",
///     "kappa", "clearance", "cond_j" (N,), "c" (N, 4), "admissible" (N,) int — NaN where the
///     status is not "ok".
///
/// Raises:
///     InputError: wrong shape or type, N too large.
///     ShapingError: bad options (psi_count, clearance, threads, bounds), a non-finite point.
#[pyfunction]
#[pyo3(signature = (robot, points, psi_count = Count(72), c_min = Real(0.01), c_max = Real(10.0), epsilon = Real(0.01), branch = Count(0), arm = None, clearance = Real(0.05), threads = None), text_signature = "(robot, points, psi_count=72, c_min=0.01, c_max=10.0, epsilon=0.01, branch=0, arm=None, clearance=0.05, threads=None)")]
#[allow(clippy::too_many_arguments)]
pub fn workspace_atlas<'py>(
    py: Python<'py>,
    robot: PyRef<'py, PyRobot>,
    points: N3,
    psi_count: Count,
    c_min: Real,
    c_max: Real,
    epsilon: Real,
    branch: Count,
    arm: Option<N3>,
    clearance: Real,
    threads: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let b = u32::try_from(branch.0)
        .ok()
        .and_then(|b| IkBranch::from_index(b).ok())
        .ok_or_else(|| input(format!("branch must be 0, 1, 2 or 3, got {}", branch.0)))?;
    let opts = AtlasOptions {
        psi_count: psi_count.0,
        bounds: Bounds::new(c_min.0, c_max.0).map_err(|e| e.to_py())?,
        epsilon: epsilon.0,
        branch: b,
        arm: arm.map(|a| a.0),
        clearance: clearance.0,
        threads: threads.map(|t| t.0),
    };
    let r = robot.inner;
    let pts = points.0;
    let out = detached(py, move || atlas::atlas(&r, &pts, &opts))?;
    let n = out.len();
    let d = PyDict::new(py);
    d.set_item(
        "status",
        out.iter().map(|p| p.status.to_string()).collect::<Vec<_>>(),
    )?;
    let col = |f: fn(&atlas::AtlasPoint) -> f64| PyArray1::from_iter(py, out.iter().map(f));
    d.set_item("psi", col(|p| p.psi))?;
    d.set_item("kappa_star", col(|p| p.kappa_star))?;
    d.set_item("kappa", col(|p| p.kappa))?;
    d.set_item("clearance", col(|p| p.clearance))?;
    d.set_item("cond_j", col(|p| p.cond_j))?;
    d.set_item(
        "admissible",
        PyArray1::from_iter(py, out.iter().map(|p| p.admissible as i64)),
    )?;
    d.set_item(
        "c",
        Array2::from_shape_fn((n, 4), |(i, k)| out[i].c[k]).into_pyarray(py),
    )?;
    Ok(d)
}
