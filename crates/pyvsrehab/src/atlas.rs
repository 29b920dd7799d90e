//! `workspace_atlas`, `workspace_atlas_modes`: the bindings of `robot_kin::atlas`, and
//! `vsm_design_sweep`: of `vsm_core::DesignSpace` (GIL released). `pyvsrehab.atlas` builds the
//! local and the Dask-distributed calls on them.

use crate::conv::{check_rows, flat_rows, Count, Name, Real, N3};
use crate::errors::{detached, err, Kind, ToPyErr};
use crate::robot::PyRobot;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use robot_kin::atlas::{self, AtlasOptions};
use robot_kin::shaping::Bounds;
use vsm_core::{Design, DesignEval, DesignSpace, VsmError};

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
    let b = crate::robot::branch(branch.0)?;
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

/// The mode atlas of `points` × `tangents` (see `pyvsrehab.atlas`): per point and tangent τ the ψ
/// of a uniform grid of `psi_count` with the best certified mode ratio (Nelson §5; the lowest for
/// "assistive"/"resistive", the highest for "corrective"/"passive") among those clear of `arm`, and
/// its practical c, clearance, cond(J) (GIL released; `threads` rayon workers, None = all cores).
/// τ and −τ give the same result (each tangent is reported in a canonical sign).
///
/// Args:
///     robot: the Robot.
///     points: task points, shape (N, 3) [m]; N·T ≤ MAX_ROWS.
///     tangents: path directions, shape (T, 3), non-zero (any length); T ≤ 10000.
///     mode: "assistive", "resistive", "corrective" or "passive".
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
///     dict: "status" (N lists of T str: "ok", "unreachable", "no-admissible-psi"), "solve" (N
///     lists of T str: the mode solve's status at ψ, "relaxed" when τ could not be kept a
///     principal axis), "psi", "ratio_star", "ratio", "deflection", "clearance", "cond_j" (N, T),
///     "c" (N, T, 4), "admissible" (N, T) int, "tangents" (T, 3) the unit tangents in their
///     canonical sign — NaN where the status is not "ok".
///
/// Raises:
///     InputError: wrong shape or type, N·T too large, branch not 0–3.
///     ShapingError: unknown mode, bad options (psi_count, clearance, threads, bounds, tangents),
///         a non-finite point, a zero or non-finite tangent.
#[pyfunction]
#[pyo3(signature = (robot, points, tangents, mode = Name("assistive".to_owned()), psi_count = Count(72), c_min = Real(0.01), c_max = Real(10.0), epsilon = Real(0.01), branch = Count(0), arm = None, clearance = Real(0.05), threads = None), text_signature = "(robot, points, tangents, mode='assistive', psi_count=72, c_min=0.01, c_max=10.0, epsilon=0.01, branch=0, arm=None, clearance=0.05, threads=None)")]
#[allow(clippy::too_many_arguments)]
pub fn workspace_atlas_modes<'py>(
    py: Python<'py>,
    robot: PyRef<'py, PyRobot>,
    points: N3,
    tangents: N3,
    mode: Name,
    psi_count: Count,
    c_min: Real,
    c_max: Real,
    epsilon: Real,
    branch: Count,
    arm: Option<N3>,
    clearance: Real,
    threads: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let b = crate::robot::branch(branch.0)?;
    let m = crate::shaping::parse_mode(&mode)?;
    let (n, t) = (points.0.len(), tangents.0.len());
    check_rows("points × tangents", n.saturating_mul(t))?;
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
    let (pts, ts) = (points.0, tangents.0);
    let canon: Vec<_> = ts.iter().map(atlas::canonical_tangent).collect();
    let out = detached(py, move || atlas::atlas_modes(&r, &pts, &ts, m, &opts))?;
    let d = PyDict::new(py);
    let strs = |f: fn(&atlas::ModeAtlasPoint) -> String| -> Vec<Vec<String>> {
        (0..n)
            .map(|i| out[i * t..(i + 1) * t].iter().map(f).collect())
            .collect()
    };
    d.set_item("status", strs(|p| p.status.to_string()))?;
    d.set_item("solve", strs(|p| p.solve.to_string()))?;
    let col = |f: fn(&atlas::ModeAtlasPoint) -> f64| {
        Array2::from_shape_fn((n, t), |(i, k)| f(&out[i * t + k])).into_pyarray(py)
    };
    d.set_item("psi", col(|p| p.psi))?;
    d.set_item("ratio_star", col(|p| p.ratio_star))?;
    d.set_item("ratio", col(|p| p.ratio))?;
    d.set_item("deflection", col(|p| p.deflection))?;
    d.set_item("clearance", col(|p| p.clearance))?;
    d.set_item("cond_j", col(|p| p.cond_j))?;
    d.set_item(
        "admissible",
        Array2::from_shape_fn((n, t), |(i, k)| out[i * t + k].admissible as i64).into_pyarray(py),
    )?;
    d.set_item(
        "c",
        Array3::from_shape_fn((n, t, 4), |(i, k, j)| out[i * t + k].c[j]).into_pyarray(py),
    )?;
    // Every tangent passed the core's check, so each has its canonical form.
    d.set_item(
        "tangents",
        Array2::from_shape_fn((t, 3), |(k, j)| canon[k].map_or(f64::NAN, |v| v[j]))
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// The VSM design sweep (see `pyvsrehab.design_sweep`): per design row (L_b, φ, EI, r, dl_min,
/// dl_max) of Nelson's belt–idler–beam VSM (§6–7) with pulley half spacing `c`, over
/// `dl_samples` carriage positions of its window: the joint stiffness range dτ/dΔ, K_app (eq 39),
/// the worst lead-screw load, and the PRBM's error against the exact elastica (GIL released;
/// `threads` rayon workers, None = all cores).
///
/// Args:
///     designs: shape (N, 6), rows (l_b [m], phi [rad], ei [N·m²], pulley_radius [m], dl_min [m],
///         dl_max [m]); N ≤ MAX_ROWS.
///     c: pulley half spacing [m].
///     dl_samples: carriage positions per design, 2..=100000.
///     prbm_error: also solve the exact elastica (the two error columns; else NaN).
///     threads: None or ≥ 1.
///
/// Returns:
///     dict of (N,) arrays: "l_b", "phi", "ei", "pulley_radius", "dl_min", "dl_max" (the designs),
///     "valid_samples", "exact_samples" (int), "joint_k_min", "joint_k_max" [N·m/rad],
///     "k_app_min", "k_app_max" [N·m], "max_screw_load" [N], "max_screw_load_ratio",
///     "max_beam_angle_ratio", "prbm_stiffness_error", "prbm_force_error" (max relative errors of
///     dτ/dΔ and of the tip force against the exact elastica over the valid positions) — NaN where
///     a design has no valid position.
///
/// Raises:
///     InputError: wrong shape or type, N too large, threads 0.
///     VsmError: a design or option the model refuses (the message names the row), before any work.
#[pyfunction]
#[pyo3(signature = (designs, c = Real(10.0), dl_samples = Count(13), prbm_error = true, threads = None), text_signature = "(designs, c=10.0, dl_samples=13, prbm_error=True, threads=None)")]
pub fn vsm_design_sweep<'py>(
    py: Python<'py>,
    designs: &Bound<'py, PyAny>,
    c: Real,
    dl_samples: Count,
    prbm_error: bool,
    threads: Option<Count>,
) -> PyResult<Bound<'py, PyDict>> {
    let (n, data) = flat_rows(designs, 6, "designs")?;
    let space = DesignSpace {
        c: c.0,
        dl_samples: u32::try_from(dl_samples.0).unwrap_or(u32::MAX),
        prbm_error,
    };
    let rows: Vec<Design> = data
        .chunks_exact(6)
        .map(|r| Design {
            l_b: r[0],
            phi: r[1],
            ei: r[2],
            pulley_radius: r[3],
            dl_min: r[4],
            dl_max: r[5],
        })
        .collect();
    for (i, d) in rows.iter().enumerate() {
        space
            .check_design(d)
            .map_err(|e| err(Kind::Vsm, format!("designs row {i}: {e}")))?;
    }
    let threads = threads.map(|t| t.0);
    let out = detached(py, move || {
        robot_kin::batch::in_pool(threads, || -> Result<Vec<DesignEval>, VsmError> {
            rows.par_iter().map(|d| space.evaluate(d)).collect()
        })
    })?
    .map_err(ToPyErr::to_py)?;
    debug_assert_eq!(out.len(), n);
    let d = PyDict::new(py);
    let col = |f: fn(&DesignEval) -> f64| PyArray1::from_iter(py, out.iter().map(f));
    d.set_item("l_b", col(|e| e.design.l_b))?;
    d.set_item("phi", col(|e| e.design.phi))?;
    d.set_item("ei", col(|e| e.design.ei))?;
    d.set_item("pulley_radius", col(|e| e.design.pulley_radius))?;
    d.set_item("dl_min", col(|e| e.design.dl_min))?;
    d.set_item("dl_max", col(|e| e.design.dl_max))?;
    let int =
        |f: fn(&DesignEval) -> u32| PyArray1::from_iter(py, out.iter().map(|e| i64::from(f(e))));
    d.set_item("valid_samples", int(|e| e.valid_samples))?;
    d.set_item("exact_samples", int(|e| e.exact_samples))?;
    d.set_item("joint_k_min", col(|e| e.joint_k_min))?;
    d.set_item("joint_k_max", col(|e| e.joint_k_max))?;
    d.set_item("k_app_min", col(|e| e.k_app_min))?;
    d.set_item("k_app_max", col(|e| e.k_app_max))?;
    d.set_item("max_screw_load", col(|e| e.max_screw_load))?;
    d.set_item("max_screw_load_ratio", col(|e| e.max_screw_load_ratio))?;
    d.set_item("max_beam_angle_ratio", col(|e| e.max_beam_angle_ratio))?;
    d.set_item("prbm_stiffness_error", col(|e| e.prbm_stiffness_error))?;
    d.set_item("prbm_force_error", col(|e| e.prbm_force_error))?;
    Ok(d)
}
