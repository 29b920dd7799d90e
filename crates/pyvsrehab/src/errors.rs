//! The exception tree: one root, one class per Rust error type, bad input also a `ValueError`.
//!
//! | Python class | derives from | raised for |
//! |---|---|---|
//! | `VsRehabError` | `Exception` | root, never raised itself |
//! | `InputError` | `VsRehabError`, `ValueError` | arguments the binding refuses (shape, type, option name) |
//! | `KinematicsError` | `VsRehabError`, `ValueError` | `robot_kin::KinError` |
//! | `ShapingError` | `VsRehabError`, `ValueError` | `robot_kin::shaping::ShapingError` |
//! | `VsmError` | `VsRehabError`, `ValueError` | `vsm_core::VsmError` |
//! | `LinarmError` | `VsRehabError`, `RuntimeError` | `linarm_ctl::LinarmError` |
//! | `InternalError` | `VsRehabError`, `RuntimeError` | a Rust panic caught at the boundary (a bug) |
//!
//! The classes are made at import with `type(name, bases, {})` (pyo3's `create_exception!` takes a
//! single base) and kept in [`PyOnceLock`]s.

use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static ROOT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INPUT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static KIN: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SHAPING: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static VSM: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static LINARM: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Which exception class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `InputError`.
    Input,
    /// `KinematicsError`.
    Kinematics,
    /// `ShapingError`.
    Shaping,
    /// `VsmError`.
    Vsm,
    /// `LinarmError`.
    Linarm,
    /// `InternalError`.
    Internal,
}

fn make<'py>(
    py: Python<'py>,
    name: &str,
    bases: Bound<'py, PyTuple>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let ns = PyDict::new(py);
    ns.set_item("__doc__", doc)?;
    ns.set_item("__module__", "pyvsrehab")?;
    let ty = py
        .get_type::<PyType>()
        .call1((name, bases, ns))?
        .cast_into::<PyType>()?;
    Ok(ty.unbind())
}

/// Creates the classes and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let value = py.get_type::<PyValueError>();
    let runtime = py.get_type::<PyRuntimeError>();
    let root = make(
        py,
        "VsRehabError",
        PyTuple::new(py, [py.get_type::<PyException>()])?,
        "Root of every error pyvsrehab raises.",
    )?;
    let r = root.bind(py).clone();
    type Def<'a, 'py> = (
        &'a PyOnceLock<Py<PyType>>,
        &'a str,
        &'a Bound<'py, PyType>,
        &'a str,
    );
    let defs: [Def<'_, '_>; 6] = [
        (&INPUT, "InputError", &value, "An argument the binding refuses: wrong type, shape or option name (the message names what was expected)."),
        (&KIN, "KinematicsError", &value, "The kinematics refused its input (robot_kin::KinError): non-finite, unreachable, singular, off the elbow circle."),
        (&SHAPING, "ShapingError", &value, "The stiffness shaping refused its input (robot_kin::shaping::ShapingError)."),
        (&VSM, "VsmError", &value, "A variable-stiffness model refused its input (vsm_core::VsmError)."),
        (&LINARM, "LinarmError", &runtime, "The LINarm link, simulator or session failed (linarm_ctl::LinarmError)."),
        (&INTERNAL, "InternalError", &runtime, "A bug: a Rust panic caught at the boundary. Please report it."),
    ];
    for (cell, name, base, doc) in defs {
        let ty = make(py, name, PyTuple::new(py, [r.clone(), base.clone()])?, doc)?;
        m.add(name, ty.bind(py))?;
        let _ = cell.set(py, ty);
    }
    m.add("VsRehabError", root.bind(py))?;
    let _ = ROOT.set(py, root);
    Ok(())
}

fn class(py: Python<'_>, kind: Kind) -> Bound<'_, PyType> {
    let cell = match kind {
        Kind::Input => &INPUT,
        Kind::Kinematics => &KIN,
        Kind::Shaping => &SHAPING,
        Kind::Vsm => &VSM,
        Kind::Linarm => &LINARM,
        Kind::Internal => &INTERNAL,
    };
    match cell.get(py).or_else(|| ROOT.get(py)) {
        Some(t) => t.bind(py).clone(),
        // Only before the module finished importing; never seen by a user.
        None => py.get_type::<PyValueError>(),
    }
}

/// A `PyErr` of class `kind` with `msg`.
pub fn err(kind: Kind, msg: impl Into<String>) -> PyErr {
    let msg: String = msg.into();
    Python::attach(|py| PyErr::from_type(class(py, kind), msg))
}

/// An `InputError`.
pub fn input(msg: impl Into<String>) -> PyErr {
    err(Kind::Input, msg)
}

/// Conversion of a core error into its one Python class.
pub trait ToPyErr {
    /// The Python exception.
    fn to_py(self) -> PyErr;
}

impl ToPyErr for robot_kin::KinError {
    fn to_py(self) -> PyErr {
        err(Kind::Kinematics, self.to_string())
    }
}

impl ToPyErr for robot_kin::shaping::ShapingError {
    fn to_py(self) -> PyErr {
        err(Kind::Shaping, self.to_string())
    }
}

impl ToPyErr for vsm_core::VsmError {
    fn to_py(self) -> PyErr {
        err(Kind::Vsm, self.to_string())
    }
}

impl ToPyErr for linarm_ctl::LinarmError {
    fn to_py(self) -> PyErr {
        use linarm_ctl::LinarmError as E;
        // The caller's arguments are `InputError` (also a `ValueError`); the device's trouble is
        // `LinarmError`.
        let kind = match &self {
            E::OutOfRange { .. }
            | E::ExerciseParameter { .. }
            | E::UnknownExercise { .. }
            | E::UnknownMode { .. }
            | E::BaudTooLow { .. }
            | E::BaudOutOfRange { .. }
            | E::ForbiddenBaud { .. }
            | E::PathExists { .. } => Kind::Input,
            _ => Kind::Linarm,
        };
        err(kind, self.to_string())
    }
}

impl ToPyErr for PyErr {
    fn to_py(self) -> PyErr {
        self
    }
}

/// Runs `f` with the interpreter detached (the GIL released), catching any panic as an
/// `InternalError` and mapping the core error to its class.
pub fn detached<T, E, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: FnOnce() -> Result<T, E> + Send,
    T: Send,
    E: ToPyErr + Send,
{
    let r = py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    finish(r)
}

/// As [`detached`], but attached (for short calls, where releasing the GIL costs more than it saves).
pub fn guarded<T, E, F>(f: F) -> PyResult<T>
where
    F: FnOnce() -> Result<T, E>,
    E: ToPyErr,
{
    finish(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)))
}

/// Maps a caught result (see [`detached`]) to a `PyResult`.
pub fn finish_pub<T, E: ToPyErr>(r: std::thread::Result<Result<T, E>>) -> PyResult<T> {
    finish(r)
}

fn finish<T, E: ToPyErr>(r: std::thread::Result<Result<T, E>>) -> PyResult<T> {
    match r {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(e.to_py()),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(err(
                Kind::Internal,
                format!("internal error (a bug, please report): {what}"),
            ))
        }
    }
}
