//! `Robot`, the differential maps and the task paths (Nelson et al. 2020, §4–5).

use crate::conv::{self, Count, Name, Real, N3, V3, V4};
use crate::errors::{detached, guarded, input};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use robot_kin::batch;
use robot_kin::{IkBranch, KinError, PinvOptions, Space};

/// Parses `space`.
pub fn space(s: &str) -> PyResult<Space> {
    match s {
        "input" => Ok(Space::Input),
        "joint" => Ok(Space::Joint),
        other => Err(input(format!(
            "space must be \"input\" or \"joint\", got {other:?}"
        ))),
    }
}

/// The IK branch of index `b` (0–3), or an `InputError` naming it.
pub(crate) fn branch(b: usize) -> PyResult<IkBranch> {
    u32::try_from(b)
        .ok()
        .and_then(|b| IkBranch::from_index(b).ok())
        .ok_or_else(|| input(format!("branch must be 0, 1, 2 or 3, got {b}")))
}

/// The 4-DOF double-differential robot of Nelson, Nouaille & Poisson (2020).
///
/// Chain T = Rz(θ1) Rx(θ2) Sy(L1) Rz(θ3) Ry(θ4) Sx(L2) (eqs 1–2); the motors drive the
/// differential inputs ϕ (eq 17). SI units, angles in radians.
///
/// Args:
///     l1: upper link length L1 [m], finite and > 0.
///     l2: forearm length L2 [m], finite and > 0.
///
/// Raises:
///     KinematicsError: a length that is not finite and positive.
#[pyclass(name = "Robot", module = "pyvsrehab", frozen)]
#[derive(Debug, Clone, Copy)]
pub struct PyRobot {
    /// The core robot.
    pub inner: robot_kin::Robot,
}

#[pymethods]
impl PyRobot {
    #[new]
    #[pyo3(signature = (l1 = Real(1.0), l2 = Real(1.0)), text_signature = "(l1=1.0, l2=1.0)")]
    fn new(l1: Real, l2: Real) -> PyResult<Self> {
        guarded(|| robot_kin::Robot::new(l1.0, l2.0)).map(|inner| Self { inner })
    }

    /// Upper link length L1 [m].
    #[getter]
    fn l1(&self) -> f64 {
        self.inner.l1()
    }

    /// Forearm length L2 [m].
    #[getter]
    fn l2(&self) -> f64 {
        self.inner.l2()
    }

    /// Inner and outer radius of the reachable shell, (|L1 − L2|, L1 + L2) [m].
    #[getter]
    fn reach(&self) -> (f64, f64) {
        self.inner.reach()
    }

    fn __repr__(&self) -> String {
        format!("Robot(l1={:?}, l2={:?})", self.inner.l1(), self.inner.l2())
    }

    fn __getnewargs__(&self) -> (f64, f64) {
        (self.inner.l1(), self.inner.l2())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyRobot>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    fn __hash__(&self) -> u64 {
        self.inner.l1().to_bits() ^ self.inner.l2().to_bits().rotate_left(17)
    }

    /// End-effector position P (eq 2).
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///
    /// Returns:
    ///     numpy.ndarray: P, shape (3,) [m].
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: a non-finite angle.
    fn fk<'py>(&self, py: Python<'py>, theta: V4) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| self.inner.fk(&theta.0)).and_then(|p| conv::v3(py, &p))
    }

    /// End-effector positions of N configurations (GIL released, rows split over `threads`).
    ///
    /// Args:
    ///     thetas: joint angles, shape (N, 4) [rad]; N ≤ MAX_ROWS.
    ///     threads: worker threads for the rows: None = all cores (rayon's pool,
    ///         RAYON_NUM_THREADS), 1 = the calling thread; the result is the same for any value.
    ///
    /// Returns:
    ///     numpy.ndarray: positions, shape (N, 3) [m].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, N too large, threads 0.
    ///     KinematicsError: a non-finite angle (the message names the row).
    #[pyo3(signature = (thetas, threads = None), text_signature = "(self, thetas, threads=None)")]
    fn fk_batch<'py>(
        &self,
        py: Python<'py>,
        thetas: &Bound<'py, PyAny>,
        threads: Option<Count>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let threads = threads.map(|t| t.0);
        let (n, th) = conv::flat_rows(thetas, 4, "thetas")?;
        let pa = PyArray2::<f64>::zeros(py, [n, 3], false);
        {
            let mut pw = pa.try_readwrite().map_err(|e| input(e.to_string()))?;
            let ps = pw.as_slice_mut().map_err(|e| input(e.to_string()))?;
            let r = self.inner;
            detached(py, move || {
                batch::fk_jacobian(&r, &th, Space::Input, Some(ps), None, threads)
            })?;
        }
        Ok(pa)
    }

    /// The 4×4 homogeneous end-effector transform T of eq 2.
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///
    /// Returns:
    ///     numpy.ndarray: T, shape (4, 4).
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: a non-finite angle.
    fn transform<'py>(&self, py: Python<'py>, theta: V4) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guarded(|| self.inner.transform(&theta.0)).and_then(|t| conv::mat(py, &t))
    }

    /// Elbow position P1 = (−L1 s1 c2, L1 c1 c2, L1 s2) (eq 12).
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///
    /// Returns:
    ///     numpy.ndarray: P1, shape (3,) [m].
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: a non-finite angle.
    fn elbow<'py>(&self, py: Python<'py>, theta: V4) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(|| self.inner.elbow(&theta.0)).and_then(|p| conv::v3(py, &p))
    }

    /// Position Jacobian (eq 19 in actuator inputs ϕ, eq 18 in joint angles θ).
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///     space: "input" (ϕ, eq 19) or "joint" (θ, eq 18).
    ///
    /// Returns:
    ///     numpy.ndarray: J, shape (3, 4) [m/rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, unknown space.
    ///     KinematicsError: a non-finite angle.
    #[pyo3(signature = (theta, space = Name("input".into())), text_signature = "(self, theta, space='input')")]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        theta: V4,
        space: Name,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self::space(&space.0)?;
        guarded(|| self.inner.jacobian(&theta.0, s)).and_then(|j| conv::mat(py, &j))
    }

    /// Jacobians of N configurations (GIL released, rows split over `threads`).
    ///
    /// Args:
    ///     thetas: joint angles, shape (N, 4) [rad]; N ≤ MAX_ROWS.
    ///     space: "input" (ϕ, eq 19) or "joint" (θ, eq 18).
    ///     threads: worker threads for the rows: None = all cores (rayon's pool,
    ///         RAYON_NUM_THREADS), 1 = the calling thread; the result is the same for any value.
    ///
    /// Returns:
    ///     numpy.ndarray: J, shape (N, 3, 4) [m/rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, unknown space, N too large, threads 0.
    ///     KinematicsError: a non-finite angle (the message names the row).
    #[pyo3(signature = (thetas, space = Name("input".into()), threads = None), text_signature = "(self, thetas, space='input', threads=None)")]
    fn jacobian_batch<'py>(
        &self,
        py: Python<'py>,
        thetas: &Bound<'py, PyAny>,
        space: Name,
        threads: Option<Count>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let threads = threads.map(|t| t.0);
        let s = self::space(&space.0)?;
        let (n, th) = conv::flat_rows(thetas, 4, "thetas")?;
        let ja = PyArray3::<f64>::zeros(py, [n, 3, 4], false);
        {
            let mut jw = ja.try_readwrite().map_err(|e| input(e.to_string()))?;
            let js = jw.as_slice_mut().map_err(|e| input(e.to_string()))?;
            let r = self.inner;
            detached(py, move || {
                batch::fk_jacobian(&r, &th, s, None, Some(js), threads)
            })?;
        }
        Ok(ja)
    }

    /// End-effector positions and Jacobians of N configurations in one pass (the trigonometry of
    /// each row shared by eq 2 and eqs 18–19; GIL released).
    ///
    /// Args:
    ///     thetas: joint angles, shape (N, 4) [rad]; N ≤ MAX_ROWS.
    ///     space: "input" (ϕ, eq 19) or "joint" (θ, eq 18).
    ///     out: optional (positions, jacobians): float64 C-contiguous writable arrays of shapes
    ///         (N, 3) and (N, 3, 4), filled in place and returned (no allocation).
    ///     threads: worker threads for the rows: None = all cores (rayon's pool,
    ///         RAYON_NUM_THREADS), 1 = the calling thread; the result is the same for any value.
    ///
    /// Returns:
    ///     tuple[numpy.ndarray, numpy.ndarray]: positions (N, 3) [m], Jacobians (N, 3, 4) [m/rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, N too large, bad `out`, a non-finite result, threads 0.
    ///     KinematicsError: a non-finite angle (the message names the row).
    #[pyo3(signature = (thetas, space = Name("input".into()), out = None, threads = None), text_signature = "(self, thetas, space='input', out=None, threads=None)")]
    fn fk_jacobian_batch<'py>(
        &self,
        py: Python<'py>,
        thetas: &Bound<'py, PyAny>,
        space: Name,
        out: Option<&Bound<'py, PyAny>>,
        threads: Option<Count>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let threads = threads.map(|t| t.0);
        let s = self::space(&space.0)?;
        let (n, th) = conv::flat_rows(thetas, 4, "thetas")?;
        let (pa, ja) = match out {
            None => (
                PyArray2::<f64>::zeros(py, [n, 3], false),
                PyArray3::<f64>::zeros(py, [n, 3, 4], false),
            ),
            Some(o) => {
                let t = o.cast::<PyTuple>().map_err(|_| {
                    input("out: expected a tuple (positions (N, 3), jacobians (N, 3, 4))")
                })?;
                if t.len() != 2 {
                    return Err(input(format!(
                        "out: expected a tuple of 2 arrays, got {} items",
                        t.len()
                    )));
                }
                (
                    conv::out_array::<numpy::Ix2>(&t.get_item(0)?, &[n, 3], "out[0] (positions)")?,
                    conv::out_array::<numpy::Ix3>(
                        &t.get_item(1)?,
                        &[n, 3, 4],
                        "out[1] (jacobians)",
                    )?,
                )
            }
        };
        {
            let mut pw = pa
                .try_readwrite()
                .map_err(|e| input(format!("out[0] (positions): {e}")))?;
            let mut jw = ja
                .try_readwrite()
                .map_err(|e| input(format!("out[1] (jacobians): {e}")))?;
            let ps = pw.as_slice_mut().map_err(|e| input(e.to_string()))?;
            let js = jw.as_slice_mut().map_err(|e| input(e.to_string()))?;
            let r = self.inner;
            detached(py, move || {
                batch::fk_jacobian(&r, &th, s, Some(ps), Some(js), threads)
            })?;
        }
        PyTuple::new(py, [pa.into_any(), ja.into_any()])
    }

    /// Closed-form inverse kinematics of N points (eqs 5–16; GIL released).
    ///
    /// Args:
    ///     points: targets, shape (N, 3) [m]; N ≤ MAX_ROWS.
    ///     psi: elbow angle on the circle [rad], one float for all or shape (N,).
    ///     branch: 0, 1, 2 or 3.
    ///     threads: worker threads for the rows: None = all cores (rayon's pool,
    ///         RAYON_NUM_THREADS), 1 = the calling thread; the result is the same for any value.
    ///
    /// Returns:
    ///     numpy.ndarray: θ, shape (N, 4) [rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, N too large, bad branch, threads 0.
    ///     KinematicsError: a point out of reach, at the origin, or non-finite (the message names
    ///         the row).
    #[pyo3(signature = (points, psi = None, branch = Count(0), threads = None), text_signature = "(self, points, psi=0.0, branch=0, threads=None)")]
    fn ik_batch<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        psi: Option<&Bound<'py, PyAny>>,
        branch: Count,
        threads: Option<Count>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let threads = threads.map(|t| t.0);
        let b = self::branch(branch.0)?;
        let (n, pts) = conv::flat_rows(points, 3, "points")?;
        let psi = match psi {
            None => vec![0.0],
            Some(p) => conv::per_row(p, n, "psi")?,
        };
        let ta = PyArray2::<f64>::zeros(py, [n, 4], false);
        {
            let mut tw = ta.try_readwrite().map_err(|e| input(e.to_string()))?;
            let ts = tw.as_slice_mut().map_err(|e| input(e.to_string()))?;
            let r = self.inner;
            detached(py, move || batch::ik(&r, &pts, &psi, b, ts, threads))?;
        }
        Ok(ta)
    }

    /// The elbow circle of target p (eqs 5–10): every elbow P1 with |OP1| = L1, |P1P| = L2.
    ///
    /// Args:
    ///     p: target, shape (3,) [m].
    ///
    /// Returns:
    ///     tuple: (center (3,) [m], radius [m], axis (3,) unit vector along OP).
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: non-finite or unreachable target.
    fn elbow_circle<'py>(&self, py: Python<'py>, p: V3) -> PyResult<Bound<'py, PyTuple>> {
        let c = guarded(|| self.inner.elbow_circle(&p.0))?;
        PyTuple::new(
            py,
            [
                conv::v3(py, &c.center)?.into_any(),
                c.radius.into_pyobject(py)?.into_any(),
                conv::v3(py, &c.axis)?.into_any(),
            ],
        )
    }

    /// Closed-form IK with the elbow at angle ψ on the elbow circle (ψ = 0: elbow highest).
    ///
    /// Args:
    ///     p: target, shape (3,) [m].
    ///     psi: elbow angle ψ [rad].
    ///     branch: 0..3; bit 0 flips the sign of cos θ2, bit 1 that of cos θ4 (0: the paper's).
    ///
    /// Returns:
    ///     numpy.ndarray: θ, shape (4,) [rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, branch outside 0..3.
    ///     KinematicsError: non-finite, unreachable or at the base.
    #[pyo3(signature = (p, psi = Real(0.0), branch = Count(0)), text_signature = "(self, p, psi=0.0, branch=0)")]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        p: V3,
        psi: Real,
        branch: Count,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let b = self::branch(branch.0)?;
        guarded(|| self.inner.ik(&p.0, psi.0, b)).and_then(|t| conv::v4(py, &t))
    }

    /// Closed-form IK for a given elbow point (eqs 13–16).
    ///
    /// Args:
    ///     p: target, shape (3,) [m].
    ///     elbow: elbow point P1 on the elbow circle of p, shape (3,) [m].
    ///     branch: 0..3 as in `ik`.
    ///
    /// Returns:
    ///     numpy.ndarray: θ, shape (4,) [rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, branch outside 0..3.
    ///     KinematicsError: non-finite, unreachable, or elbow off the circle.
    #[pyo3(signature = (p, elbow, branch = Count(0)), text_signature = "(self, p, elbow, branch=0)")]
    fn ik_elbow<'py>(
        &self,
        py: Python<'py>,
        p: V3,
        elbow: V3,
        branch: Count,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let b = self::branch(branch.0)?;
        guarded(|| self.inner.ik_elbow(&p.0, &elbow.0, b)).and_then(|t| conv::v4(py, &t))
    }

    /// Tracks a path by the Jacobian pseudoinverse (eq 4), Newton-corrected at every waypoint so
    /// it does not drift (GIL released).
    ///
    /// Args:
    ///     points: waypoints, shape (N, 3) [m].
    ///     theta0: start configuration (near points[0]), shape (4,) [rad].
    ///
    /// Returns:
    ///     numpy.ndarray: θ at each waypoint, shape (N, 4) [rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: non-finite, unreachable, singular, or an empty path.
    fn ik_pinv<'py>(
        &self,
        py: Python<'py>,
        points: N3,
        theta0: V4,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = self.inner;
        detached(py, move || {
            r.ik_pinv_path(&points.0, &theta0.0, &PinvOptions::default())
        })
        .and_then(|path| conv::rows(py, &path.theta))
    }

    /// Cartesian compliance C_g = J diag(c) Jᵀ (eq 23).
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///     c: actuator compliances, shape (4,) [rad/(N·m)], each ≥ 0.
    ///     space: "input" (default, the VSMs sit on the inputs ϕ) or "joint".
    ///
    /// Returns:
    ///     numpy.ndarray: C_g, shape (3, 3) [m/N].
    ///
    /// Raises:
    ///     InputError: wrong shape or type, unknown space.
    ///     KinematicsError: non-finite input or a negative compliance.
    #[pyo3(signature = (theta, c, space = Name("input".into())), text_signature = "(self, theta, c, space='input')")]
    fn compliance<'py>(
        &self,
        py: Python<'py>,
        theta: V4,
        c: V4,
        space: Name,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self::space(&space.0)?;
        guarded(|| self.inner.compliance(&theta.0, &c.0, s)).and_then(|m| conv::mat(py, &m))
    }

    /// Elbow angle ψ of configuration θ on the elbow circle of its own end effector.
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///
    /// Returns:
    ///     float: ψ [rad].
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: non-finite, or the end effector at the base.
    fn psi_of(&self, theta: V4) -> PyResult<f64> {
        guarded(|| self.inner.psi_of(&theta.0))
    }

    /// Minimum distance between the robot's links and a human arm polyline.
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///     arm: arm polyline (e.g. shoulder, elbow, wrist), shape (M, 3) [m], M ≥ 2.
    ///
    /// Returns:
    ///     float: the clearance [m].
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: non-finite input or fewer than 2 arm points.
    fn clearance(&self, theta: V4, arm: N3) -> PyResult<f64> {
        guarded(|| self.inner.clearance(&theta.0, &arm.0)).map(|c| c.distance)
    }

    /// As `clearance`, ignoring everything within `contact_radius` of the end effector, where robot
    /// and hand touch (the handle): the paper's Fig 16 check.
    ///
    /// Args:
    ///     theta: joint angles θ, shape (4,) [rad].
    ///     arm: arm polyline, shape (M, 3) [m], M ≥ 2.
    ///     contact_radius: radius of the ignored ball about the end effector [m], ≥ 0.
    ///
    /// Returns:
    ///     float | None: the clearance [m], or None when nothing is left to compare.
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    ///     KinematicsError: non-finite input, a negative radius, fewer than 2 arm points.
    fn clearance_beyond_contact(
        &self,
        theta: V4,
        arm: N3,
        contact_radius: Real,
    ) -> PyResult<Option<f64>> {
        guarded(|| {
            self.inner
                .clearance_beyond_contact(&theta.0, &arm.0, contact_radius.0)
        })
        .map(|c| c.map(|c| c.distance))
    }
}

/// Joint angles θ → differential inputs ϕ = (θ1+θ2, θ2−θ1, θ3+θ4, θ4−θ3) (eq 17).
///
/// Args:
///     theta: joint angles, shape (4,) [rad].
///
/// Returns:
///     numpy.ndarray: ϕ, shape (4,) [rad].
///
/// Raises:
///     InputError: wrong shape or type.
#[pyfunction]
pub fn joints_to_inputs<'py>(py: Python<'py>, theta: V4) -> PyResult<Bound<'py, PyArray1<f64>>> {
    conv::v4(py, &robot_kin::joints_to_inputs(&theta.0))
}

/// Differential inputs ϕ → joint angles θ (the inverse of eq 17).
///
/// Args:
///     phi: input angles, shape (4,) [rad].
///
/// Returns:
///     numpy.ndarray: θ, shape (4,) [rad].
///
/// Raises:
///     InputError: wrong shape or type.
#[pyfunction]
pub fn inputs_to_joints<'py>(py: Python<'py>, phi: V4) -> PyResult<Bound<'py, PyArray1<f64>>> {
    conv::v4(py, &robot_kin::inputs_to_joints(&phi.0))
}

/// n equally spaced waypoints from p0 to p1, both included.
///
/// Args:
///     p0: start, shape (3,) [m].
///     p1: end, shape (3,) [m].
///     n: number of waypoints, ≥ 2.
///
/// Returns:
///     numpy.ndarray: waypoints, shape (n, 3) [m].
///
/// Raises:
///     InputError: wrong shape or type.
///     KinematicsError: non-finite, p0 = p1 or n < 2.
#[pyfunction]
pub fn line<'py>(py: Python<'py>, p0: V3, p1: V3, n: Count) -> PyResult<Bound<'py, PyArray2<f64>>> {
    conv::check_rows("line: n", n.0)?;
    guarded(|| robot_kin::line(&p0.0, &p1.0, n.0)).and_then(|p| conv::rows(py, &p.points))
}

/// A helix about the vertical through `center`: p(s) = center + (r cos 2πks, r sin 2πks, h k s),
/// s ∈ [0, 1], k = turns, h = pitch (rise per turn).
///
/// Args:
///     center: centre of the first turn's base, shape (3,) [m].
///     radius: r [m], > 0.
///     pitch: rise per turn h [m].
///     turns: k, > 0.
///     n: number of waypoints, ≥ 2.
///
/// Returns:
///     numpy.ndarray: waypoints, shape (n, 3) [m].
///
/// Raises:
///     InputError: wrong shape or type.
///     KinematicsError: non-finite, radius ≤ 0, turns ≤ 0 or n < 2.
#[pyfunction]
pub fn helix<'py>(
    py: Python<'py>,
    center: V3,
    radius: Real,
    pitch: Real,
    turns: Real,
    n: Count,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    conv::check_rows("helix: n", n.0)?;
    guarded(|| robot_kin::helix(&center.0, radius.0, pitch.0, turns.0, n.0))
        .and_then(|p| conv::rows(py, &p.points))
}

/// A synthetic human arm (shoulder, elbow, wrist) with the wrist at `hand` and the elbow hanging
/// at its lowest point (a plausible stand-in for the paper's unpublished Fig 16 arm data).
///
/// Args:
///     shoulder: shoulder position, shape (3,) [m].
///     upper_arm: upper-arm length [m], > 0.
///     forearm: forearm length [m], > 0.
///     hand: wrist position, shape (3,) [m].
///
/// Returns:
///     numpy.ndarray: the polyline (shoulder, elbow, wrist), shape (3, 3) [m].
///
/// Raises:
///     InputError: wrong shape or type.
///     KinematicsError: non-positive lengths, a hand out of reach, non-finite input.
#[pyfunction]
pub fn arm_with_lowest_elbow<'py>(
    py: Python<'py>,
    shoulder: V3,
    upper_arm: Real,
    forearm: Real,
    hand: V3,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    guarded(|| robot_kin::arm_with_lowest_elbow(&shoulder.0, upper_arm.0, forearm.0, &hand.0))
        .and_then(|a| conv::rows(py, &a))
}

/// Unit tangents of a polyline of waypoints by central differences (one-sided at the ends).
pub fn tangents(
    points: &[nalgebra::Vector3<f64>],
) -> Result<Vec<nalgebra::Vector3<f64>>, KinError> {
    let n = points.len();
    if n < 2 {
        return Err(KinError::InvalidArgument {
            name: "points",
            value: n as f64,
            reason: "need at least 2 waypoints to take a tangent (or pass tangent=)",
        });
    }
    Ok((0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let d = points[b] - points[a];
            let len = d.norm();
            if len > 0.0 && len.is_finite() {
                d / len
            } else {
                d
            }
        })
        .collect())
}
