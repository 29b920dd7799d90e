//! Result objects: named values with numpy arrays, a `__repr__` and `to_dict()`.
//!
//! Each Python result class is a thin `#[pyclass]` over a [`Record`] (the values in order), with
//! one documented getter per listed attribute, made by [`record_class!`]. Every result pickles:
//! `__reduce__` gives `(Class._from_items, ([(name, value), ...],))`, and `_from_items` rebuilds the
//! record from those plain values (so `multiprocessing` and Dask can ship results between
//! processes).

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use std::borrow::Cow;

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

    /// From a Python value as [`Val::to_py`] makes it (the inverse, for unpickling).
    pub fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(b) = obj.cast::<PyBool>() {
            return Ok(Val::B(b.is_true()));
        }
        if obj.is_instance_of::<PyInt>() {
            return Ok(Val::I(obj.extract()?));
        }
        if let Ok(f) = obj.cast::<PyFloat>() {
            return Ok(Val::F(f.value()));
        }
        if let Ok(s) = obj.cast::<PyString>() {
            return Ok(Val::S(s.to_cow()?.into_owned()));
        }
        if let Ok(st) = obj.cast::<crate::vsm::PyVsmState>() {
            return Ok(Val::State(Box::new(st.get().rec.clone())));
        }
        if let Ok(a) = obj.cast::<numpy::PyArrayDyn<f64>>() {
            let ro = a
                .try_readonly()
                .map_err(|e| crate::errors::err(crate::errors::Kind::Input, e.to_string()))?;
            let v = ro.as_array();
            return Ok(Val::A(v.shape().to_vec(), v.iter().copied().collect()));
        }
        Err(crate::errors::input(format!(
            "cannot restore a result value from {}",
            obj.get_type().name()?
        )))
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
    pub items: Vec<(Cow<'static, str>, Val)>,
}

impl Record {
    /// Adds a value.
    pub fn with(mut self, name: &'static str, v: Val) -> Self {
        self.items.push((Cow::Borrowed(name), v));
        self
    }

    /// The value of `name` as a Python object.
    pub fn get(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.items.iter().find(|(n, _)| n == name) {
            Some((_, v)) => v.to_py(py),
            None => Ok(py.None()),
        }
    }

    /// `{name: value}`.
    pub fn dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in &self.items {
            d.set_item(n.as_ref(), v.to_py(py)?)?;
        }
        Ok(d)
    }

    /// `[(name, value), ...]` as plain Python values (what `__reduce__` pickles).
    pub fn items_py(&self, py: Python<'_>) -> PyResult<Vec<(String, Py<PyAny>)>> {
        self.items
            .iter()
            .map(|(n, v)| Ok((n.to_string(), v.to_py(py)?)))
            .collect()
    }

    /// The inverse of [`Record::items_py`].
    pub fn from_items(items: &[(String, Bound<'_, PyAny>)]) -> PyResult<Self> {
        Ok(Record {
            items: items
                .iter()
                .map(|(n, v)| Ok((Cow::Owned(n.clone()), Val::from_py(v)?)))
                .collect::<PyResult<_>>()?,
        })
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

/// A `#[pyclass]` result type over a [`Record`] with one getter per name, each with its docstring:
/// `record_class!(PyFoo, "Foo", "class doc", [a => "doc of a", b => "doc of b"])` (the getter's
/// `__doc__`, which pdoc and `help()` show; the stub `_pyvsrehab.pyi` repeats it for IDEs).
#[macro_export]
macro_rules! record_class {
    ($rust:ident, $py:literal, $doc:literal, [$($field:ident => $fdoc:literal),* $(,)?]) => {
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
                #[doc = $fdoc]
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

            /// Pickling: `(Class._from_items, (items,))`.
            fn __reduce__<'py>(
                slf: &pyo3::Bound<'py, Self>,
            ) -> pyo3::PyResult<(pyo3::Bound<'py, pyo3::PyAny>, (Vec<(String, pyo3::Py<pyo3::PyAny>)>,))> {
                let py = slf.py();
                let f = slf.get_type().getattr("_from_items")?;
                Ok((f, (slf.get().rec.items_py(py)?,)))
            }

            /// Rebuilds a result from `[(name, value), ...]` (the unpickler's call).
            #[classmethod]
            fn _from_items(
                _cls: &pyo3::Bound<'_, pyo3::types::PyType>,
                items: Vec<(String, pyo3::Bound<'_, pyo3::PyAny>)>,
            ) -> pyo3::PyResult<Self> {
                Ok(Self { rec: $crate::record::Record::from_items(&items)? })
            }
        }
    };
}
