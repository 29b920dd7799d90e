//! Result objects: typed wrappers of the Rust values, with numpy arrays, a `__repr__`,
//! `to_dict()` and pickling.
//!
//! Each Python result class is a frozen `#[pyclass]` holding the Rust value it reports
//! (`robot_kin::shaping::IsotropyResult`, `vsm_core::VsmState`, …, or a small typed struct of the
//! binding where the binding composes the result), made by [`result_class!`] from one list of
//! attributes: name, the expression that reads it from the value, docstring. Getters convert on
//! access ([`Field`]); `to_dict()` and `__repr__` walk the same list.
//!
//! Pickling (so `multiprocessing` and Dask can ship results between processes): `__reduce__` gives
//! `(Class._from_bytes, (data,))` with `data` = [`MAGIC`], the [`FORMAT`] byte, then the CBOR
//! (RFC 8949) encoding of `(class name, value)` by serde. CBOR keeps every f64 exactly, NaN and ±inf
//! included. Bytes that are not such a pickle (another format version, another class, garbled)
//! give an `InputError`, never a panic.

use nalgebra::SMatrix;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The first bytes of every pyvsrehab result pickle.
pub const MAGIC: &[u8; 4] = b"VSRB";

/// The version of the pickle format after [`MAGIC`]; a change of any wrapped type's serde layout
/// bumps it.
pub const FORMAT: u8 = 1;

/// One attribute value of a result: how it becomes a Python object and how `__repr__` shows it.
pub trait Field {
    /// To a Python object (arrays as fresh numpy arrays).
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>>;
    /// The short form in `__repr__`.
    fn short(self) -> String;
}

impl Field for f64 {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(self.into_pyobject(py)?.into_any().unbind())
    }
    fn short(self) -> String {
        format!("{self}")
    }
}

impl Field for bool {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(self.into_pyobject(py)?.to_owned().into_any().unbind())
    }
    fn short(self) -> String {
        (if self { "True" } else { "False" }).to_owned()
    }
}

impl Field for i64 {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(self.into_pyobject(py)?.into_any().unbind())
    }
    fn short(self) -> String {
        self.to_string()
    }
}

impl Field for u32 {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        i64::from(self).to_py(py)
    }
    fn short(self) -> String {
        self.to_string()
    }
}

/// Counters: a Python int, saturating at 2⁶³ − 1 as before.
impl Field for u64 {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        i64::try_from(self).unwrap_or(i64::MAX).to_py(py)
    }
    fn short(self) -> String {
        i64::try_from(self).unwrap_or(i64::MAX).to_string()
    }
}

impl Field for &str {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(self.into_pyobject(py)?.into_any().unbind())
    }
    fn short(self) -> String {
        format!("{self:?}")
    }
}

impl Field for String {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.as_str().to_py(py)
    }
    fn short(self) -> String {
        self.as_str().short()
    }
}

/// `[a, b, …]` for at most 4 values, else `<array 3×3>` (the shape).
fn short_array(shape: &[usize], data: impl ExactSizeIterator<Item = f64>) -> String {
    if data.len() <= 4 {
        let v: Vec<String> = data.map(|v| format!("{v:.4}")).collect();
        format!("[{}]", v.join(", "))
    } else {
        let s: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
        format!("<array {}>", s.join("×"))
    }
}

/// A vector (C = 1) as a 1-D array of shape (R,), a matrix as a 2-D array of shape (R, C).
impl<const R: usize, const C: usize> Field for SMatrix<f64, R, C> {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if C == 1 {
            return self.as_slice().to_py(py);
        }
        let a = Array2::from_shape_fn((R, C), |(i, j)| self[(i, j)]);
        Ok(a.into_pyarray(py).into_any().unbind())
    }
    fn short(self) -> String {
        let shape: &[usize] = if C == 1 { &[R] } else { &[R, C] };
        short_array(
            shape,
            self.transpose()
                .iter()
                .copied()
                .collect::<Vec<_>>()
                .into_iter(),
        )
    }
}

impl<const N: usize> Field for [f64; N] {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.as_slice().to_py(py)
    }
    fn short(self) -> String {
        self.as_slice().short()
    }
}

impl Field for &[f64] {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(PyArray1::from_slice(py, self).into_any().unbind())
    }
    fn short(self) -> String {
        short_array(&[self.len()], self.iter().copied())
    }
}

impl Field for Vec<f64> {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(PyArray1::from_vec(py, self).into_any().unbind())
    }
    fn short(self) -> String {
        self.as_slice().short()
    }
}

/// Rows of K values as a 2-D array of shape (N, K).
impl<const K: usize> Field for &[nalgebra::SVector<f64, K>] {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let a = Array2::from_shape_fn((self.len(), K), |(i, k)| self[i][k]);
        Ok(a.into_pyarray(py).into_any().unbind())
    }
    fn short(self) -> String {
        short_array(
            &[self.len(), K],
            self.iter()
                .flat_map(|r| r.iter().copied())
                .collect::<Vec<_>>()
                .into_iter(),
        )
    }
}

impl<const K: usize> Field for Vec<nalgebra::SVector<f64, K>> {
    fn to_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.as_slice().to_py(py)
    }
    fn short(self) -> String {
        self.as_slice().short()
    }
}

/// `Class(a=…, b=…)` with the first `max` attributes.
pub fn repr(class: &str, items: &[(&str, String)], max: usize) -> String {
    let body: Vec<String> = items
        .iter()
        .take(max)
        .map(|(n, v)| format!("{n}={v}"))
        .collect();
    let more = if items.len() > max { ", …" } else { "" };
    format!("{class}({}{more})", body.join(", "))
}

/// The pickle of `value` of the Python class `class` ([`MAGIC`], [`FORMAT`], CBOR).
pub fn encode<T: Serialize>(class: &str, value: &T) -> PyResult<Vec<u8>> {
    let mut out = MAGIC.to_vec();
    out.push(FORMAT);
    ciborium::into_writer(&(class, value), &mut out).map_err(|e| {
        crate::errors::err(
            crate::errors::Kind::Internal,
            format!("cannot pickle {class}: {e}"),
        )
    })?;
    Ok(out)
}

/// The inverse of [`encode`]: an `InputError` for anything but a pickle of `class` in [`FORMAT`].
pub fn decode<T: DeserializeOwned>(class: &str, data: &Bound<'_, PyAny>) -> PyResult<T> {
    let bad = |why: String| crate::errors::input(format!("cannot unpickle {class}: {why}"));
    let bytes = data
        .cast::<PyBytes>()
        .map_err(|_| {
            bad(format!(
                "expected bytes, got {}",
                data.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?
        .as_bytes();
    let rest = bytes
        .strip_prefix(MAGIC.as_slice())
        .ok_or_else(|| bad("not a pyvsrehab result pickle (wrong magic bytes)".to_owned()))?;
    let (&version, mut body) = rest
        .split_first()
        .ok_or_else(|| bad("truncated data (no format version)".to_owned()))?;
    if version != FORMAT {
        return Err(bad(format!(
            "format version {version}, this pyvsrehab reads version {FORMAT}"
        )));
    }
    let (name, value): (String, ciborium::Value) =
        ciborium::from_reader(&mut body).map_err(|e| bad(format!("garbled data ({e})")))?;
    if !body.is_empty() {
        return Err(bad(format!("{} unexpected trailing bytes", body.len())));
    }
    if name != class {
        return Err(bad(format!("the data hold a {name:?}, not a {class}")));
    }
    value
        .deserialized()
        .map_err(|e| bad(format!("garbled data ({e})")))
}

/// A frozen `#[pyclass]` result over the Rust value `$inner`, one getter per attribute, each with
/// its docstring (the getter's `__doc__`, which pdoc and `help()` show; the stub `_pyvsrehab.pyi`
/// repeats it for IDEs):
/// `result_class!(PyFoo, "Foo", Inner, "class doc", |s| [a = s.a => "doc of a", …])`.
/// The list's order is `to_dict()`'s and `__repr__`'s.
#[macro_export]
macro_rules! result_class {
    ($rust:ident, $py:literal, $inner:ty, $doc:literal, |$s:ident| [$($field:ident = $e:expr => $fdoc:literal),* $(,)?]) => {
        #[doc = $doc]
        #[pyo3::pyclass(name = $py, module = "pyvsrehab", frozen)]
        #[derive(Debug, Clone)]
        pub struct $rust {
            /// The Rust value.
            pub inner: $inner,
        }

        #[pyo3::pymethods]
        impl $rust {
            $(
                #[doc = $fdoc]
                #[getter]
                fn $field(&self, py: pyo3::Python<'_>) -> pyo3::PyResult<pyo3::Py<pyo3::PyAny>> {
                    let $s = &self.inner;
                    $crate::result::Field::to_py($e, py)
                }
            )*

            /// The values as a dict of plain Python/numpy values.
            ///
            /// Returns:
            ///     dict: attribute name → value.
            fn to_dict<'py>(&self, py: pyo3::Python<'py>) -> pyo3::PyResult<pyo3::Bound<'py, pyo3::types::PyDict>> {
                let $s = &self.inner;
                let d = pyo3::types::PyDict::new(py);
                $( d.set_item(stringify!($field), $crate::result::Field::to_py($e, py)?)?; )*
                Ok(d)
            }

            fn __repr__(&self) -> String {
                let $s = &self.inner;
                let items: &[(&str, String)] = &[$((stringify!($field), $crate::result::Field::short($e))),*];
                $crate::result::repr($py, items, 8)
            }

            /// Pickling: `(Class._from_bytes, (data,))`.
            fn __reduce__<'py>(
                slf: &pyo3::Bound<'py, Self>,
            ) -> pyo3::PyResult<(pyo3::Bound<'py, pyo3::PyAny>, (pyo3::Bound<'py, pyo3::types::PyBytes>,))> {
                let f = slf.get_type().getattr("_from_bytes")?;
                let data = $crate::result::encode($py, &slf.get().inner)?;
                Ok((f, (pyo3::types::PyBytes::new(slf.py(), &data),)))
            }

            /// Rebuilds a result from its pickle data (the unpickler's call).
            ///
            /// Raises:
            ///     InputError: data that are not a pickle of this class.
            #[classmethod]
            fn _from_bytes(
                _cls: &pyo3::Bound<'_, pyo3::types::PyType>,
                data: &pyo3::Bound<'_, pyo3::PyAny>,
            ) -> pyo3::PyResult<Self> {
                Ok(Self { inner: $crate::result::decode($py, data)? })
            }
        }
    };
}
