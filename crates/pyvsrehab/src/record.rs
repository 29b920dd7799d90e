//! Result objects: named values with numpy arrays, a `__repr__` and `to_dict()`.
//!
//! Each Python result class is a thin `#[pyclass]` over a [`Record`] (the values in order), with
//! one getter per listed attribute, made by [`record_class!`].

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One value of a result.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    /// A float.
    F(f64),
    /// A bool.
    B(bool),
    /// An int.
    I(i64),
    /// A str.
    S(String),
    /// A float64 array of the given shape (row-major data).
    A(Vec<usize>, Vec<f64>),
    /// A nested PRBM state (a `VsmState` object).
    State(Box<Record>),
}

impl Val {
    /// A 1-D array.
    pub fn a1(v: Vec<f64>) -> Self {
        Val::A(vec![v.len()], v)
    }

    /// An (N, K) array from rows.
    pub fn a2<const K: usize>(rows: &[nalgebra::SVector<f64, K>]) -> Self {
        Val::A(
            vec![rows.len(), K],
            rows.iter().flat_map(|r| r.iter().copied()).collect(),
        )
    }

    /// An (R, C) array from a matrix.
    pub fn mat<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Self {
        let mut d = Vec::with_capacity(R * C);
        for i in 0..R {
            for j in 0..C {
                d.push(m[(i, j)]);
            }
        }
        Val::A(vec![R, C], d)
    }

    /// To a Python object (arrays as fresh numpy arrays).
    pub fn to_py(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(match self {
            Val::F(x) => x.into_pyobject(py)?.into_any().unbind(),
            Val::B(x) => x.into_pyobject(py)?.to_owned().into_any().unbind(),
            Val::I(x) => x.into_pyobject(py)?.into_any().unbind(),
            Val::S(x) => x.into_pyobject(py)?.into_any().unbind(),
            Val::State(r) => {
                pyo3::Py::new(py, crate::vsm::PyVsmState { rec: (**r).clone() })?.into_any()
            }
            Val::A(shape, data) => {
                let a = ArrayD::from_shape_vec(IxDyn(shape), data.clone()).map_err(|e| {
                    crate::errors::err(crate::errors::Kind::Internal, e.to_string())
                })?;
                a.into_pyarray(py).into_any().unbind()
            }
        })
    }

    fn short(&self) -> String {
        match self {
            Val::F(x) => format!("{x}"),
            Val::B(x) => {
                if *x {
                    "True".into()
                } else {
                    "False".into()
                }
            }
            Val::I(x) => x.to_string(),
            Val::S(x) => format!("{x:?}"),
            Val::State(_) => "VsmState(…)".into(),
            Val::A(_, data) if data.len() <= 4 => format!(
                "[{}]",
                data.iter()
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Val::A(shape, _) => format!(
                "<array {}>",
                shape
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join("×")
            ),
        }
    }
}

/// Named values in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// (name, value) pairs.
    pub items: Vec<(&'static str, Val)>,
}

impl Record {
    /// Adds a value.
    pub fn with(mut self, name: &'static str, v: Val) -> Self {
        self.items.push((name, v));
        self
    }

    /// The value of `name` as a Python object.
    pub fn get(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.items.iter().find(|(n, _)| *n == name) {
            Some((_, v)) => v.to_py(py),
            None => Ok(py.None()),
        }
    }

    /// `{name: value}`.
    pub fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in &self.items {
            d.set_item(*n, v.to_py(py)?)?;
        }
        Ok(d)
    }

    /// `Class(a=…, b=…)` with the first `max` values.
    pub fn repr(&self, class: &str, max: usize) -> String {
        let body: Vec<String> = self
            .items
            .iter()
            .take(max)
            .map(|(n, v)| format!("{n}={}", v.short()))
            .collect();
        let more = if self.items.len() > max { ", …" } else { "" };
        format!("{class}({}{more})", body.join(", "))
    }
}

/// A `#[pyclass]` result type over a [`Record`] with one getter per name.
#[macro_export]
macro_rules! record_class {
    ($rust:ident, $py:literal, $doc:literal, [$($field:ident),* $(,)?]) => {
        #[doc = $doc]
        #[pyo3::pyclass(name = $py, module = "pyvsrehab", frozen)]
        #[derive(Debug, Clone)]
        pub struct $rust {
            /// The values.
            pub rec: $crate::record::Record,
        }

        #[pyo3::pymethods]
        impl $rust {
            $(
                #[getter]
                fn $field(&self, py: pyo3::Python<'_>) -> pyo3::PyResult<pyo3::Py<pyo3::PyAny>> {
                    self.rec.get(py, stringify!($field))
                }
            )*

            /// The values as a dict of plain Python/numpy values.
            ///
            /// Returns:
            ///     dict: attribute name → value.
            fn to_dict<'py>(&self, py: pyo3::Python<'py>) -> pyo3::PyResult<pyo3::Bound<'py, pyo3::types::PyDict>> {
                self.rec.dict(py)
            }

            fn __repr__(&self) -> String {
                self.rec.repr($py, 8)
            }
        }
    };
}
