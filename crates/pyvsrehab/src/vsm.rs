//! Variable-stiffness mechanisms: Nelson's belt–idler–beam VSM and LINarm's quadrangular spring.

use crate::conv::{self, Floats, Name, Real};
use crate::errors::{detached, guarded, input, ToPyErr};
use crate::result_class;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use vsm_core::{AntagonisticVsm, BeltIdlerVsm, EncoderResolution, QuadSpring, VsmError, VsmPreset};

result_class!(
    PyVsmState,
    "VsmState",
    vsm_core::VsmState,
    "The PRBM equilibrium of the belt–idler–beam VSM at one carriage position (Nelson eqs 24–39).",
    |s| [
        dl = s.dl
            => "Carriage position dl [m].",
        theta = s.theta
            => "PRB angle Θ (eqs 30–31), negative when the beam is pushed down [rad].",
        n = s.n
            => "Howell's load ratio n (n > 0: compression; eq 35); dimensionless.",
        gamma = s.gamma
            => "Characteristic radius factor γ(n) at the fixed point; dimensionless.",
        k_theta = s.k_theta
            => "Stiffness coefficient K_Θ(n); dimensionless.",
        k = s.k
            => "PRB torsion spring K = γ K_Θ EI / L_b (eq 36) [N·m/rad].",
        moment = s.moment
            => "Beam base moment M = K Θ (eq 37) [N·m].",
        alpha = s.alpha
            => "Transmission ratio α = sin(φ_F − Θ − φ) (eq 38); dimensionless.",
        k_app = s.k_app
            => "Apparent stiffness K_app = M/α (eq 39) [N·m].",
        phi_f = s.phi_f
            => "Direction φ_F of the belt force on the idler (eq 34) [rad].",
        idler = s.idler
            => "Idler centre P = (x, y) (eqs 28–31), shape (2,) [m].",
        tip_force = s.tip_force
            => "Magnitude of the belt force on the beam tip, |F| = M/(γ L_b α) [N].",
        belt_tension = s.belt_tension
            => "Belt tension T = |F| / (2 cos(half the angle between the belt segments)) [N].",
        beam_angle_ratio = s.beam_angle_ratio
            => "Beam angle ratio |Θ|/Θmax(n) (Nelson Figs 8–9; ≤ 1 inside the PRBM's validity); dimensionless.",
        screw_load_ratio = s.screw_load_ratio
            => "Lead-screw load ratio |F_x|/|F| (Nelson Figs 8–9); dimensionless.",
        prbm_valid = s.prbm_valid
            => "True when n is inside the PRBM fits' range (−5, 10] and |Θ| ≤ Θmax(n).",
        iterations = s.iterations
            => "Fixed-point iterations of γ ↔ n.",
        status = s.status.to_string()
            => "How the γ ↔ n fixed point ended (tolerance |Δγ| < 1e-12): \"converged\", \"max-iterations\" or \"numerical-failure\".",
    ]
);
result_class!(
    PyExactState,
    "ExactState",
    vsm_core::ExactState,
    "The equilibrium with the exact elastica instead of the PRBM, and the PRBM's error against it.",
    |s| [
        dl = s.dl
            => "Carriage position dl [m].",
        theta0 = s.theta0
            => "Tip slope change θ₀ of the elastica, counter-clockwise positive [rad].",
        n = s.n
            => "Howell's load ratio n of the belt force; dimensionless.",
        phi_f = s.phi_f
            => "Direction φ_F of the belt force [rad].",
        idler = s.idler
            => "Idler centre P = (x, y) on the belt ellipse, shape (2,) [m].",
        tip_force = s.tip_force
            => "Magnitude of the belt force on the beam tip [N].",
        moment = s.moment
            => "Clamp moment of the beam, counter-clockwise positive [N·m].",
        belt_tension = s.belt_tension
            => "Belt tension [N].",
        screw_load_ratio = s.screw_load_ratio
            => "Lead-screw load ratio |F_x|/|F|; dimensionless.",
        prbm_error = s.prbm_error.tip_force
            => "Relative tip-force error of the PRBM, |F_PRBM − F_exact| / F_exact (0 where both vanish).",
        prbm_idler_error = s.prbm_error.idler
            => "Relative idler error of the PRBM, |P_PRBM − P_exact| / |P_exact − undeflected tip| (0 where both vanish).",
        prbm_tip_force = s.prbm.tip_force
            => "The PRBM's tip force at the same dl (`prbm.tip_force`) [N].",
        prbm_idler = s.prbm.idler
            => "The PRBM's idler centre at the same dl (`prbm.idler`), shape (2,) [m].",
        prbm_moment = s.prbm.moment
            => "The PRBM's beam base moment at the same dl (`prbm.moment`) [N·m].",
        prbm = s.prbm
            => "The whole PRBM `VsmState` at the same dl (the exact solve's starting point).",
        iterations = s.iterations
            => "Fixed-point iterations on the force direction φ_F.",
        status = s.status.to_string()
            => "How the φ_F fixed point ended (tolerance |Δφ_F| < 1e-12): \"converged\", \"max-iterations\" or \"numerical-failure\".",
    ]
);

const STATE_KEYS: [&str; 18] = [
    "dl",
    "theta",
    "n",
    "gamma",
    "k_theta",
    "k",
    "moment",
    "alpha",
    "k_app",
    "phi_f",
    "idler",
    "tip_force",
    "belt_tension",
    "beam_angle_ratio",
    "screw_load_ratio",
    "prbm_valid",
    "iterations",
    "status",
];

/// `f` over the broadcast of `args` (numpy's rules; a float for scalar arguments, else an array of
/// the broadcast shape), with the GIL released; a non-finite value is an `InputError`.
fn vectorised<F>(
    py: Python<'_>,
    what: &str,
    args: &[&Bound<'_, PyAny>],
    f: F,
) -> PyResult<Py<PyAny>>
where
    F: Fn(&[f64]) -> Result<f64, VsmError> + Send,
{
    let (shape, cols) = conv::broadcast(py, args)?;
    let n = cols.first().map_or(0, |c| c.len());
    let out = detached(py, move || -> Result<Vec<f64>, VsmError> {
        let mut row = [0.0; 4];
        (0..n)
            .map(|i| {
                for (k, c) in cols.iter().enumerate().take(4) {
                    row[k] = c[i];
                }
                f(&row[..cols.len().min(4)])
            })
            .collect()
    })?;
    conv::finite_out(what, &out)?;
    conv::shaped(py, &shape, out)
}

/// The float (or iteration count) of `state` that `sweep` reports under `key`; NaN for any other.
fn state_number(s: &vsm_core::VsmState, key: &str) -> f64 {
    match key {
        "dl" => s.dl,
        "theta" => s.theta,
        "n" => s.n,
        "gamma" => s.gamma,
        "k_theta" => s.k_theta,
        "k" => s.k,
        "moment" => s.moment,
        "alpha" => s.alpha,
        "k_app" => s.k_app,
        "phi_f" => s.phi_f,
        "tip_force" => s.tip_force,
        "belt_tension" => s.belt_tension,
        "beam_angle_ratio" => s.beam_angle_ratio,
        "screw_load_ratio" => s.screw_load_ratio,
        "iterations" => f64::from(s.iterations),
        _ => f64::NAN,
    }
}

/// A nested PRBM state (`ExactState.prbm`) is a `VsmState` object.
impl crate::result::Field for vsm_core::VsmState {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(Py::new(py, PyVsmState { inner: self })?.into_any())
    }
    fn short(self) -> String {
        "VsmState(…)".into()
    }
}

/// The belt–idler–beam variable-stiffness mechanism of Nelson et al. (2020), §6: a beam on a
/// lead-screw carriage pushes an idler against the belt between two pulleys; the carriage position
/// dl sets the stiffness. Any consistent unit system (the paper's examples are unitless).
///
/// Args:
///     c: half spacing of the pulley centres.
///     l_b: beam length L_b.
///     phi: undeflected beam angle φ [rad], in (0, π).
///     ei: flexural rigidity EI.
///     pulley_radius: pulley radius r.
///
/// Raises:
///     VsmError: non-finite or non-positive parameters, φ outside (0, π).
#[pyclass(name = "BeltIdlerVsm", module = "pyvsrehab", frozen)]
#[derive(Debug, Clone, Copy)]
pub struct PyBeltIdlerVsm {
    /// The core model.
    pub inner: BeltIdlerVsm,
}

#[pymethods]
impl PyBeltIdlerVsm {
    #[new]
    #[pyo3(
        signature = (c = Real(10.0), l_b = Real(4.0), phi = Real(std::f64::consts::FRAC_PI_6), ei = Real(3.0), pulley_radius = Real(1.0)),
        text_signature = "(c=10.0, l_b=4.0, phi=0.5235987755982988, ei=3.0, pulley_radius=1.0)"
    )]
    fn new(c: Real, l_b: Real, phi: Real, ei: Real, pulley_radius: Real) -> PyResult<Self> {
        guarded(|| BeltIdlerVsm::new(c.0, l_b.0, phi.0, ei.0, pulley_radius.0))
            .map(|inner| Self { inner })
    }

    /// The paper's example VSM of Fig 8 ("fig8") or Fig 9 ("fig9"), with its carriage range.
    ///
    /// Args:
    ///     name: "fig8" or "fig9".
    ///
    /// Returns:
    ///     tuple: (BeltIdlerVsm, dl_min, dl_max).
    ///
    /// Raises:
    ///     InputError: unknown name.
    #[staticmethod]
    fn preset(name: Name) -> PyResult<(Self, f64, f64)> {
        let p = VsmPreset::by_name(&name.0).ok_or_else(|| {
            input(format!(
                "preset must be \"fig8\" or \"fig9\", got {:?}",
                name.0
            ))
        })?;
        Ok((Self { inner: p.vsm }, p.dl_min, p.dl_max))
    }

    fn __repr__(&self) -> String {
        let v = &self.inner;
        format!(
            "BeltIdlerVsm(c={:?}, l_b={:?}, phi={:?}, ei={:?}, pulley_radius={:?})",
            v.c(),
            v.l_b(),
            v.phi(),
            v.ei(),
            v.pulley_radius()
        )
    }

    fn __getnewargs__(&self) -> (f64, f64, f64, f64, f64) {
        let v = &self.inner;
        (v.c(), v.l_b(), v.phi(), v.ei(), v.pulley_radius())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyBeltIdlerVsm>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    /// Half spacing of the pulleys c.
    #[getter]
    fn c(&self) -> f64 {
        self.inner.c()
    }
    /// Beam length L_b.
    #[getter]
    fn l_b(&self) -> f64 {
        self.inner.l_b()
    }
    /// Undeflected beam angle φ [rad].
    #[getter]
    fn phi(&self) -> f64 {
        self.inner.phi()
    }
    /// Flexural rigidity EI.
    #[getter]
    fn ei(&self) -> f64 {
        self.inner.ei()
    }
    /// Pulley radius r.
    #[getter]
    fn pulley_radius(&self) -> f64 {
        self.inner.pulley_radius()
    }
    /// Belt ellipse semi-axes (a_e, b_e) (eqs 24–25).
    #[getter]
    fn ellipse(&self) -> (f64, f64) {
        self.inner.ellipse()
    }
    /// Carriage position without beam preload, dl = −L_b cos φ.
    #[getter]
    fn neutral_dl(&self) -> f64 {
        self.inner.neutral_dl()
    }

    /// The PRBM equilibrium at carriage position dl (the γ ↔ n fixed point, eqs 26–39).
    ///
    /// Args:
    ///     dl: carriage position.
    ///
    /// Returns:
    ///     VsmState: `.theta` (PRB angle Θ), `.n`, `.gamma`, `.k_theta`, `.k` (eq 36), `.moment`
    ///     (eq 37), `.alpha` (eq 38), `.k_app` (eq 39), `.phi_f`, `.idler` (2,), `.tip_force`, ….
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite dl, or the beam tip cannot reach the belt ellipse.
    fn state(&self, dl: Real) -> PyResult<PyVsmState> {
        let s = guarded(|| self.inner.state(dl.0))?;
        conv::finite_out(
            "state",
            &[
                s.theta,
                s.n,
                s.gamma,
                s.k_theta,
                s.k,
                s.moment,
                s.k_app,
                s.tip_force,
            ],
        )?;
        Ok(PyVsmState { inner: s })
    }

    /// `state` at every carriage position (GIL released); positions without an equilibrium give NaN
    /// and their error message in "status".
    ///
    /// Args:
    ///     dl: carriage positions, shape (N,).
    ///
    /// Returns:
    ///     dict: the keys of `VsmState`, each an array of shape (N,) ("idler": (N, 2);
    ///     "status": list of str; "prbm_valid": bool array), plus "ok" (bool array).
    ///
    /// Raises:
    ///     InputError: wrong shape or type.
    fn sweep<'py>(&self, py: Python<'py>, dl: Floats) -> PyResult<Bound<'py, PyDict>> {
        let v = self.inner;
        let dls = dl.0;
        let rows = detached(py, move || {
            Ok::<_, VsmError>(
                v.sweep(&dls)
                    .into_iter()
                    .zip(dls.iter().copied())
                    .collect::<Vec<_>>(),
            )
        })?;
        let out = PyDict::new(py);
        let n = rows.len();
        for key in STATE_KEYS {
            match key {
                "status" => {
                    let l: Vec<String> = rows
                        .iter()
                        .map(|(r, _)| match r {
                            Ok(s) => s.status.to_string(),
                            Err(e) => format!("error: {e}"),
                        })
                        .collect();
                    out.set_item(key, PyList::new(py, l)?)?;
                }
                "prbm_valid" => {
                    let l: Vec<bool> = rows
                        .iter()
                        .map(|(r, _)| r.as_ref().map(|s| s.prbm_valid).unwrap_or(false))
                        .collect();
                    out.set_item(key, numpy::PyArray1::from_vec(py, l))?;
                }
                "idler" => {
                    let mut d = Vec::with_capacity(2 * n);
                    for (r, _) in &rows {
                        d.extend_from_slice(&r.as_ref().map(|s| s.idler).unwrap_or([f64::NAN; 2]));
                    }
                    out.set_item(key, conv::shaped(py, &[n, 2], d)?)?;
                }
                _ => {
                    let d: Vec<f64> = rows
                        .iter()
                        .map(|(r, dl)| match r {
                            Ok(s) => state_number(s, key),
                            Err(_) if key == "dl" => *dl,
                            Err(_) => f64::NAN,
                        })
                        .collect();
                    out.set_item(key, conv::arr1(py, d))?;
                }
            }
        }
        let ok: Vec<bool> = rows.iter().map(|(r, _)| r.is_ok()).collect();
        out.set_item("ok", numpy::PyArray1::from_vec(py, ok))?;
        Ok(out)
    }

    /// The equilibrium with the exact elastica instead of the PRBM (GIL released).
    ///
    /// Args:
    ///     dl: carriage position.
    ///
    /// Returns:
    ///     ExactState: `.theta0` (tip slope change), `.n`, `.phi_f`, `.idler` (2,), `.tip_force`,
    ///     `.moment`, …, `.prbm_error` (relative tip-force error of the PRBM), `.prbm_idler_error`,
    ///     the PRBM's own `.prbm_tip_force`, `.prbm_idler`, `.prbm_moment`, and `.prbm`, the whole
    ///     PRBM `VsmState` at the same dl (for the PRBM-only quantities Θ, γ, K, α, K_app).
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite dl, or no equilibrium.
    fn state_exact(&self, py: Python<'_>, dl: Real) -> PyResult<PyExactState> {
        let v = self.inner;
        let s = detached(py, move || v.state_exact(dl.0))?;
        Ok(PyExactState { inner: s })
    }

    /// Joint torque τ(Δ) = T r for a relative rotation Δ of the output vs the input pulley.
    ///
    /// Args:
    ///     dl: carriage position.
    ///     delta: relative rotation Δ [rad].
    ///
    /// Returns:
    ///     float: τ [N·m].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, Δ too large, no equilibrium.
    fn joint_torque(
        &self,
        py: Python<'_>,
        dl: &Bound<'_, PyAny>,
        delta: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        let v = self.inner;
        vectorised(py, "joint_torque", &[dl, delta], move |a| {
            v.joint_torque(a[0], a[1])
        })
    }

    /// Joint stiffness dτ/dΔ at Δ = 0 (implicit derivative of the PRBM equilibrium).
    ///
    /// Args:
    ///     dl: carriage position.
    ///
    /// Returns:
    ///     float: dτ/dΔ [N·m/rad].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite dl, or no equilibrium.
    fn joint_stiffness(&self, py: Python<'_>, dl: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let v = self.inner;
        vectorised(py, "joint_stiffness", &[dl], move |a| {
            v.joint_stiffness(a[0]).map(|j| j.stiffness)
        })
    }

    /// The carriage position in [dl_min, dl_max] whose joint stiffness is k (GIL released).
    ///
    /// Args:
    ///     k: joint stiffness dτ/dΔ [N·m/rad].
    ///     dl_min: lower end of the carriage range.
    ///     dl_max: upper end of the carriage range.
    ///
    /// Returns:
    ///     float: dl.
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, empty interval, k out of reach.
    fn dl_for_joint_stiffness(
        &self,
        py: Python<'_>,
        k: Real,
        dl_min: Real,
        dl_max: Real,
    ) -> PyResult<f64> {
        let v = self.inner;
        detached(py, move || {
            v.dl_for_joint_stiffness(k.0, dl_min.0, dl_max.0)
        })
        .map(|s| s.dl)
    }
}

/// The agonist/antagonist VSM joint: two belt–idler–beam mechanisms (the parameters of
/// `BeltIdlerVsm`), one on each belt span between the pulleys, in opposition (Nelson et al. 2020,
/// §5: "two agonist/antagonist actuators"). τ(Δ) = r·(T(dl_a, Δ) − T(dl_b, −Δ)): odd in Δ with
/// τ(0) = 0 at symmetric settings, dτ/dΔ the sum of the two spans'. One `BeltIdlerVsm` is
/// one-sided and preloaded (τ(0) = T₀r ≠ 0).
///
/// Args:
///     c: half spacing of the pulley centres.
///     l_b: beam length L_b.
///     phi: undeflected beam angle φ [rad], in (0, π).
///     ei: flexural rigidity EI.
///     pulley_radius: pulley radius r (the paper gives none; its examples are taken with r = 1).
///
/// Raises:
///     VsmError: non-finite or non-positive parameters, φ outside (0, π).
#[pyclass(name = "AntagonisticVsm", module = "pyvsrehab", frozen)]
#[derive(Debug, Clone, Copy)]
pub struct PyAntagonisticVsm {
    /// The core model.
    pub inner: AntagonisticVsm,
}

#[pymethods]
impl PyAntagonisticVsm {
    #[new]
    #[pyo3(
        signature = (c = Real(10.0), l_b = Real(4.0), phi = Real(std::f64::consts::FRAC_PI_6), ei = Real(3.0), pulley_radius = Real(1.0)),
        text_signature = "(c=10.0, l_b=4.0, phi=0.5235987755982988, ei=3.0, pulley_radius=1.0)"
    )]
    fn new(c: Real, l_b: Real, phi: Real, ei: Real, pulley_radius: Real) -> PyResult<Self> {
        guarded(|| AntagonisticVsm::new(c.0, l_b.0, phi.0, ei.0, pulley_radius.0))
            .map(|inner| Self { inner })
    }

    fn __repr__(&self) -> String {
        let v = self.inner.span();
        format!(
            "AntagonisticVsm(c={:?}, l_b={:?}, phi={:?}, ei={:?}, pulley_radius={:?})",
            v.c(),
            v.l_b(),
            v.phi(),
            v.ei(),
            v.pulley_radius()
        )
    }

    fn __getnewargs__(&self) -> (f64, f64, f64, f64, f64) {
        let v = self.inner.span();
        (v.c(), v.l_b(), v.phi(), v.ei(), v.pulley_radius())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyAntagonisticVsm>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    /// One span's mechanism (the antagonist is its mirror image).
    #[getter]
    fn span(&self) -> PyBeltIdlerVsm {
        PyBeltIdlerVsm {
            inner: *self.inner.span(),
        }
    }

    /// Pulley radius r.
    #[getter]
    fn pulley_radius(&self) -> f64 {
        self.inner.pulley_radius()
    }

    /// Joint torque τ(Δ) with both carriages at dl: odd in Δ, τ(0) = 0.
    ///
    /// Args:
    ///     dl: carriage position of both mechanisms.
    ///     delta: relative rotation Δ [rad].
    ///
    /// Returns:
    ///     float: τ [N·m] (restoring: positive for Δ > 0).
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, Δ too large, no equilibrium.
    fn joint_torque(
        &self,
        py: Python<'_>,
        dl: &Bound<'_, PyAny>,
        delta: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        let v = self.inner;
        vectorised(py, "joint_torque", &[dl, delta], move |a| {
            v.joint_torque(a[0], a[1])
        })
    }

    /// Joint stiffness dτ/dΔ at Δ = 0 with both carriages at dl (twice one span's).
    ///
    /// Args:
    ///     dl: carriage position of both mechanisms.
    ///
    /// Returns:
    ///     float: dτ/dΔ [N·m/rad].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite dl, or no equilibrium.
    fn joint_stiffness(&self, py: Python<'_>, dl: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let v = self.inner;
        vectorised(py, "joint_stiffness", &[dl], move |a| {
            v.joint_stiffness(a[0]).map(|j| j.stiffness)
        })
    }

    /// Joint torque with the agonist at dl_a and the antagonist at dl_b.
    ///
    /// Args:
    ///     dl_a: agonist carriage position.
    ///     dl_b: antagonist carriage position.
    ///     delta: relative rotation Δ [rad].
    ///
    /// Returns:
    ///     float: τ [N·m].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, Δ too large, no equilibrium.
    fn joint_torque_pair(&self, dl_a: Real, dl_b: Real, delta: Real) -> PyResult<f64> {
        guarded(|| self.inner.joint_torque_pair(dl_a.0, dl_b.0, delta.0))
            .and_then(|x| conv::finite_f("joint_torque_pair", x))
    }

    /// Belt pretension of each span at the symmetric setting dl.
    ///
    /// Args:
    ///     dl: carriage position of both mechanisms.
    ///
    /// Returns:
    ///     float: T₀ [N].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite dl, or no equilibrium.
    fn pretension(&self, dl: Real) -> PyResult<f64> {
        guarded(|| self.inner.pretension(dl.0)).and_then(|x| conv::finite_f("pretension", x))
    }

    /// The carriage position (of both mechanisms) on the monotone branch of [dl_min, dl_max] whose
    /// joint stiffness is k (GIL released).
    ///
    /// Args:
    ///     k: joint stiffness dτ/dΔ [N·m/rad].
    ///     dl_min: lower end of the carriage range.
    ///     dl_max: upper end of the carriage range.
    ///
    /// Returns:
    ///     float: dl.
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, empty interval, k out of reach.
    fn dl_for_joint_stiffness(
        &self,
        py: Python<'_>,
        k: Real,
        dl_min: Real,
        dl_max: Real,
    ) -> PyResult<f64> {
        let v = self.inner;
        detached(py, move || {
            v.stiffness_map(dl_min.0, dl_max.0, 81)?.dl_for(k.0)
        })
        .map(|s| s.dl)
    }
}

/// LINarm's quadrangular spring: two triangular springs of coil springs in opposition (Malosio
/// et al., §II-B, eqs 5–6). SI units.
///
/// Args:
///     k_s: coil spring stiffness [N/m].
///     l_s0: coil spring free length [m].
///     b: hinge half distance [m].
///     l_s_max: maximum coil spring length [m].
///
/// Raises:
///     VsmError: non-finite or non-positive parameters, l_s_max not above b and l_s0.
#[pyclass(name = "QuadSpring", module = "pyvsrehab", frozen)]
#[derive(Debug, Clone, Copy)]
pub struct PyQuadSpring {
    /// The core model.
    pub inner: QuadSpring,
}

impl PyQuadSpring {
    fn map2(
        &self,
        py: Python<'_>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
        f: impl Fn(&QuadSpring, f64, f64) -> Result<f64, VsmError>,
    ) -> PyResult<Py<PyAny>> {
        let (shape, v) = conv::broadcast(py, &[d_q, l_q])?;
        let (d, l) = match v.as_slice() {
            [d, l] => (d, l),
            _ => return Err(input("internal: broadcast")),
        };
        let out = guarded(|| {
            d.iter()
                .zip(l)
                .map(|(&d, &l)| f(&self.inner, d, l))
                .collect::<Result<Vec<f64>, VsmError>>()
        })?;
        conv::finite_out("QuadSpring", &out)?;
        conv::shaped(py, &shape, out)
    }
}

#[pymethods]
impl PyQuadSpring {
    #[new]
    fn new(k_s: Real, l_s0: Real, b: Real, l_s_max: Real) -> PyResult<Self> {
        guarded(|| QuadSpring::new(k_s.0, l_s0.0, b.0, l_s_max.0)).map(|inner| Self { inner })
    }

    /// The LINarm prototype (Malosio et al. §IV): k_s = 250 N/m, l_s0 = b = 44.4 mm, l_s,max = 150.4 mm.
    ///
    /// Returns:
    ///     QuadSpring: the prototype's spring pair.
    #[staticmethod]
    fn linarm_prototype() -> Self {
        Self {
            inner: QuadSpring::linarm_prototype(),
        }
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "QuadSpring(k_s={:?}, l_s0={:?}, b={:?}, l_s_max={:?})",
            s.k_s(),
            s.l_s0(),
            s.b(),
            s.l_s_max()
        )
    }

    fn __getnewargs__(&self) -> (f64, f64, f64, f64) {
        let s = &self.inner;
        (s.k_s(), s.l_s0(), s.b(), s.l_s_max())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyQuadSpring>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    /// Coil spring stiffness k_s [N/m].
    #[getter]
    fn k_s(&self) -> f64 {
        self.inner.k_s()
    }
    /// Coil spring free length l_s0 [m].
    #[getter]
    fn l_s0(&self) -> f64 {
        self.inner.l_s0()
    }
    /// Hinge half distance b [m].
    #[getter]
    fn b(&self) -> f64 {
        self.inner.b()
    }
    /// Maximum coil spring length l_s,max [m].
    #[getter]
    fn l_s_max(&self) -> f64 {
        self.inner.l_s_max()
    }
    /// Largest vertex distance l_q,max [m].
    #[getter]
    fn l_q_max(&self) -> f64 {
        self.inner.l_q_max()
    }
    /// Largest triangular-spring span l_t,max [m].
    #[getter]
    fn l_t_max(&self) -> f64 {
        self.inner.l_t_max()
    }
    /// Reachable stiffness at d_q = 0, (k_min, k_max) [N/m].
    #[getter]
    fn stiffness_range(&self) -> (f64, f64) {
        self.inner.stiffness_range()
    }

    /// Spring force on the handle f_q(d_q, l_q) (eq 5); broadcasts like numpy.
    ///
    /// Args:
    ///     d_q: handle displacement from the carriages' midpoint [m] (float or array).
    ///     l_q: carriage distance [m], ≥ 0 (float or array).
    ///
    /// Returns:
    ///     float | numpy.ndarray: f_q [N].
    ///
    /// Raises:
    ///     InputError: wrong type, shapes that do not broadcast.
    ///     VsmError: non-finite, l_q < 0, or a coil spring beyond l_s,max.
    fn force(
        &self,
        py: Python<'_>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        self.map2(py, d_q, l_q, |s, d, l| s.force(d, l))
    }

    /// Restoring stiffness k_q,d = −∂f_q/∂d_q (eq 6); broadcasts like numpy.
    ///
    /// Args:
    ///     d_q: handle displacement [m].
    ///     l_q: carriage distance [m], ≥ 0.
    ///
    /// Returns:
    ///     float | numpy.ndarray: k_q,d [N/m].
    ///
    /// Raises:
    ///     InputError: wrong type, shapes that do not broadcast.
    ///     VsmError: non-finite, l_q < 0, or a coil spring beyond l_s,max.
    fn stiffness(
        &self,
        py: Python<'_>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        self.map2(py, d_q, l_q, |s, d, l| s.stiffness(d, l))
    }

    /// Set-point sensitivity k_q,l = ∂f_q/∂l_q (eq 6); broadcasts like numpy.
    ///
    /// Args:
    ///     d_q: handle displacement [m].
    ///     l_q: carriage distance [m], ≥ 0.
    ///
    /// Returns:
    ///     float | numpy.ndarray: k_q,l [N/m].
    ///
    /// Raises:
    ///     InputError: wrong type, shapes that do not broadcast.
    ///     VsmError: non-finite, l_q < 0, or a coil spring beyond l_s,max.
    fn stiffness_l(
        &self,
        py: Python<'_>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        self.map2(py, d_q, l_q, |s, d, l| s.stiffness_l(d, l))
    }

    /// Force estimate from positions only, f_m = −f_q(d_q, l_q) (Malosio §III); broadcasts.
    ///
    /// Args:
    ///     d_q: handle displacement [m].
    ///     l_q: carriage distance [m], ≥ 0.
    ///
    /// Returns:
    ///     float | numpy.ndarray: f_m [N].
    ///
    /// Raises:
    ///     InputError: wrong type, shapes that do not broadcast.
    ///     VsmError: non-finite, l_q < 0, or a coil spring beyond l_s,max.
    fn estimate_force(
        &self,
        py: Python<'_>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        self.map2(py, d_q, l_q, |s, d, l| s.estimate_force(d, l))
    }

    /// Worst-case errors of the force estimate and of k_q,d from the encoder resolutions (Malosio
    /// Fig 15): exact over the quantisation cell, and first order; broadcasts.
    ///
    /// Args:
    ///     d_q: handle displacement [m].
    ///     l_q: carriage distance [m], ≥ 0.
    ///     motor_resolution: carriage encoder resolution [m] (default: the prototype's 0.02 mm).
    ///     handle_resolution: handle encoder resolution [m] (default: the prototype's 0.95 mm).
    ///
    /// Returns:
    ///     dict: "force", "force_bound" (first order), "force_bound_exact" [N], "stiffness",
    ///     "stiffness_bound" (first order), "stiffness_bound_exact" [N/m].
    ///
    /// Raises:
    ///     InputError: wrong type, shapes that do not broadcast.
    ///     VsmError: non-finite, negative resolution, or a coil spring beyond l_s,max.
    #[pyo3(signature = (d_q, l_q, motor_resolution = None, handle_resolution = None))]
    fn estimate_error<'py>(
        &self,
        py: Python<'py>,
        d_q: &Bound<'_, PyAny>,
        l_q: &Bound<'_, PyAny>,
        motor_resolution: Option<Real>,
        handle_resolution: Option<Real>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let proto = EncoderResolution::linarm_prototype();
        let res = EncoderResolution {
            motor: motor_resolution.map_or(proto.motor, |r| r.0),
            handle: handle_resolution.map_or(proto.handle, |r| r.0),
        };
        let (shape, v) = conv::broadcast(py, &[d_q, l_q])?;
        let (d, l) = match v.as_slice() {
            [d, l] => (d, l),
            _ => return Err(input("internal: broadcast")),
        };
        let e = guarded(|| {
            d.iter()
                .zip(l)
                .map(|(&d, &l)| self.inner.estimate_error(d, l, res))
                .collect::<Result<Vec<_>, VsmError>>()
        })?;
        let out = PyDict::new(py);
        out.set_item(
            "force",
            conv::shaped(py, &shape, e.iter().map(|x| x.force).collect())?,
        )?;
        out.set_item(
            "force_bound",
            conv::shaped(py, &shape, e.iter().map(|x| x.force_bound).collect())?,
        )?;
        out.set_item(
            "stiffness",
            conv::shaped(py, &shape, e.iter().map(|x| x.stiffness).collect())?,
        )?;
        out.set_item(
            "stiffness_bound",
            conv::shaped(py, &shape, e.iter().map(|x| x.stiffness_bound).collect())?,
        )?;
        out.set_item(
            "force_bound_exact",
            conv::shaped(py, &shape, e.iter().map(|x| x.force_bound_exact).collect())?,
        )?;
        out.set_item(
            "stiffness_bound_exact",
            conv::shaped(
                py,
                &shape,
                e.iter().map(|x| x.stiffness_bound_exact).collect(),
            )?,
        )?;
        Ok(out)
    }

    /// Carriage set-points that put the unloaded equilibrium at x_e with stiffness k_q at d_q = 0.
    ///
    /// Args:
    ///     x_e: equilibrium position [m].
    ///     k_q: stiffness [N/m], within `stiffness_range`.
    ///
    /// Returns:
    ///     tuple: (x1, x2) [m].
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input or k_q out of range.
    fn setpoints(&self, x_e: Real, k_q: Real) -> PyResult<(f64, f64)> {
        guarded(|| self.inner.setpoints(x_e.0, k_q.0)).and_then(|(a, b)| {
            conv::finite_out("setpoints", &[a, b])?;
            Ok((a, b))
        })
    }

    /// Handle position under an external force with the carriages at x1 ≤ x2.
    ///
    /// Args:
    ///     x1: carriage 1 position [m].
    ///     x2: carriage 2 position [m].
    ///     f_ext: external force on the handle [N], positive towards +x.
    ///
    /// Returns:
    ///     tuple: (x_m [m], d_q [m], stiffness k_q,d [N/m]).
    ///
    /// Raises:
    ///     InputError: wrong type.
    ///     VsmError: non-finite input, x2 < x1, a force beyond the stroke.
    fn equilibrium(&self, x1: Real, x2: Real, f_ext: Real) -> PyResult<(f64, f64, f64)> {
        guarded(|| self.inner.equilibrium(x1.0, x2.0, f_ext.0)).and_then(|e| {
            conv::finite_out("equilibrium", &[e.x_m, e.d_q, e.stiffness])?;
            Ok((e.x_m, e.d_q, e.stiffness))
        })
    }
}

impl ToPyErr for std::convert::Infallible {
    fn to_py(self) -> PyErr {
        match self {}
    }
}
