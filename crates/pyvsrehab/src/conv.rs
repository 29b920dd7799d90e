//! Python ⇄ Rust conversions. Every argument goes through one of these extractors, which accept
//! numpy arrays or (nested) sequences of numbers and raise `InputError` naming the expected shape,
//! never a bare `TypeError`. Values are not range-checked here: NaN and ∞ pass through to the core
//! crates, which refuse them with their own typed errors.

use crate::errors::input;
use nalgebra::{Matrix3x4, Vector3, Vector4};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyFloat, PyInt, PyString};

static ASCONTIGUOUS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_owned())
}

/// The most elements an array argument may have: 5·10⁷ float64 values (400 MB). Checked from the
/// argument's shape *before* anything is copied or allocated, so a broadcast view of 10⁹ rows is an
/// `InputError` naming its size, not an aborted interpreter.
pub const MAX_ELEMENTS: usize = 50_000_000;

/// The most rows of a batch argument (configurations, points, Jacobians, dl values) and of a
/// generated path (`line`, `helix`): 10⁷.
pub const MAX_ROWS: usize = 10_000_000;

/// Refuses a shape whose element count overflows or exceeds [`MAX_ELEMENTS`].
pub fn check_size(what: &str, shape: &[usize]) -> PyResult<usize> {
    let n = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .filter(|&n| n <= MAX_ELEMENTS);
    n.ok_or_else(|| {
        let total: f64 = shape.iter().map(|&d| d as f64).product();
        input(format!(
            "{what}: an array of shape {} has {total:.3e} elements, more than the limit of \
             {MAX_ELEMENTS} elements per array argument (pyvsrehab.MAX_ELEMENTS); split the batch",
            shape_str(shape)
        ))
    })
}

/// Refuses a batch of more than [`MAX_ROWS`] rows.
pub fn check_rows(what: &str, n: usize) -> PyResult<()> {
    if n > MAX_ROWS {
        return Err(input(format!(
            "{what}: {n} rows, more than the limit of {MAX_ROWS} rows per call \
             (pyvsrehab.MAX_ROWS); split the batch"
        )));
    }
    Ok(())
}

/// The shape an object announces (`.shape` of a numpy array or any array-like), if any.
fn announced_shape(obj: &Bound<'_, PyAny>) -> Option<Vec<usize>> {
    obj.getattr("shape").ok()?.extract::<Vec<usize>>().ok()
}

/// A float64 C-contiguous array from any array-like, with its shape and data.
pub fn float_array(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let py = obj.py();
    if obj.is_instance_of::<PyString>() {
        return Err(input(format!("{what}: expected numbers, got a str")));
    }
    if let Some(shape) = announced_shape(obj) {
        check_size(what, &shape)?;
    }
    let complex = obj.is_instance_of::<pyo3::types::PyComplex>()
        || obj
            .getattr("dtype")
            .and_then(|d| d.getattr("kind"))
            .and_then(|k| k.extract::<String>())
            .is_ok_and(|k| k == "c");
    if complex {
        return Err(input(format!("{what}: expected real numbers, got complex")));
    }
    let arr = if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        a.clone()
    } else {
        let f = ASCONTIGUOUS.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
            Ok(py.import("numpy")?.getattr("asarray")?.unbind())
        })?;
        let kw = pyo3::types::PyDict::new(py);
        kw.set_item("dtype", "float64")?;
        kw.set_item("order", "C")?;
        let a = f.bind(py).call((obj,), Some(&kw)).map_err(|e| {
            input(format!(
                "{what}: expected an array of real numbers, got {} ({})",
                type_name(obj),
                e.value(py)
            ))
        })?;
        a.cast_into::<PyArrayDyn<f64>>().map_err(|_| {
            input(format!(
                "{what}: could not convert {} to float64",
                type_name(obj)
            ))
        })?
    };
    let ro = arr
        .try_readonly()
        .map_err(|e| input(format!("{what}: array is not readable ({e})")))?;
    let view = ro.as_array();
    let shape = view.shape().to_vec();
    check_size(what, &shape)?;
    // A C-contiguous array is one copy of its buffer; any other layout walks the view in order.
    let data: Vec<f64> = match view.as_slice() {
        Some(flat) => flat.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok((shape, data))
}

fn shape_str(s: &[usize]) -> String {
    match s.len() {
        0 => "() (a scalar)".to_owned(),
        1 => format!("({},)", s[0]),
        _ => format!(
            "({})",
            s.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn expect_shape(what: &str, want: &str, got: &[usize]) -> PyErr {
    input(format!(
        "{what}: expected shape {want}, got shape {}",
        shape_str(got)
    ))
}

/// A real number (float, int, bool or a 0-d array / numpy scalar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Real(pub f64);

impl<'a, 'py> FromPyObject<'a, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(f) = obj.cast::<PyFloat>() {
            return Ok(Real(f.value()));
        }
        if obj.is_instance_of::<PyInt>() {
            // Arbitrary-size ints: go through float (may be ±inf for huge ints, refused downstream).
            return obj
                .call_method0("__float__")
                .and_then(|f| f.extract::<f64>())
                .map(Real)
                .map_err(|_| input("expected a real number, got an int out of float range"));
        }
        let (shape, data) = float_array(&obj, "value")?;
        match data.as_slice() {
            [x] if shape.iter().all(|&d| d == 1) => Ok(Real(*x)),
            _ => Err(input(format!(
                "expected a real number, got {} of shape {}",
                type_name(&obj),
                shape_str(&shape)
            ))),
        }
    }
}

/// A non-negative count (an int, not a bool or a float).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Count(pub usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Count {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_instance_of::<PyBool>() || !obj.hasattr("__index__").unwrap_or(false) {
            return Err(input(format!(
                "expected a non-negative int, got {}",
                type_name(&obj)
            )));
        }
        let i: i128 = obj
            .call_method0("__index__")
            .and_then(|v| v.extract())
            .map_err(|_| input("expected a non-negative int that fits in 64 bits"))?;
        usize::try_from(i)
            .map(Count)
            .map_err(|_| input(format!("expected a non-negative int, got {i}")))
    }
}

/// An option name (a str).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Name(pub String);

impl<'a, 'py> FromPyObject<'a, 'py> for Name {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        obj.cast::<PyString>()
            .map_err(|_| input(format!("expected a str, got {}", type_name(&obj))))
            .and_then(|s| {
                Ok(Name(
                    s.to_cow().map_err(|_| input("invalid str"))?.into_owned(),
                ))
            })
    }
}

macro_rules! fixed {
    ($name:ident, $t:ty, $n:expr, $shape:expr, $what:expr, $build:expr) => {
        #[doc = concat!("An array of shape ", $shape, ": ", $what, ".")]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name(pub $t);

        impl<'a, 'py> FromPyObject<'a, 'py> for $name {
            type Error = PyErr;
            fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
                let (shape, data) = float_array(&obj, $what)?;
                let want: &[usize] = &$n;
                if shape.as_slice() != want {
                    return Err(expect_shape($what, $shape, &shape));
                }
                #[allow(clippy::redundant_closure_call)]
                Ok($name(($build)(&data)))
            }
        }
    };
}

fixed!(
    V3,
    Vector3<f64>,
    [3],
    "(3,)",
    "a 3-vector",
    |d: &[f64]| Vector3::from_column_slice(d)
);
fixed!(
    V4,
    Vector4<f64>,
    [4],
    "(4,)",
    "a 4-vector (θ, ϕ or c)",
    |d: &[f64]| Vector4::from_column_slice(d)
);
fixed!(
    M34,
    Matrix3x4<f64>,
    [3, 4],
    "(3, 4)",
    "a 3×4 Jacobian",
    |d: &[f64]| Matrix3x4::from_row_slice(d)
);

macro_rules! batch {
    ($name:ident, $t:ty, $k:expr, $shape:expr, $what:expr, $build:expr) => {
        #[doc = concat!("An array of shape ", $shape, ": ", $what, ".")]
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name(pub Vec<$t>);

        impl<'a, 'py> FromPyObject<'a, 'py> for $name {
            type Error = PyErr;
            fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
                let (shape, data) = float_array(&obj, $what)?;
                let k: &[usize] = &$k;
                if shape.len() != k.len() + 1 || &shape[1..] != k {
                    return Err(expect_shape($what, $shape, &shape));
                }
                check_rows($what, shape[0])?;
                let stride: usize = k.iter().product();
                #[allow(clippy::redundant_closure_call)]
                Ok($name(
                    data.chunks_exact(stride.max(1)).map($build).collect(),
                ))
            }
        }
    };
}

batch!(
    N3,
    Vector3<f64>,
    [3],
    "(N, 3)",
    "N points",
    |d: &[f64]| Vector3::from_column_slice(d)
);

/// A 1-D float array of any length.
#[derive(Debug, Clone, PartialEq)]
pub struct Floats(pub Vec<f64>);

impl<'a, 'py> FromPyObject<'a, 'py> for Floats {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let (shape, data) = float_array(&obj, "a 1-D array")?;
        check_rows("a 1-D array", data.len())?;
        match shape.len() {
            0 | 1 => Ok(Floats(data)),
            _ => Err(expect_shape("a 1-D array", "(N,)", &shape)),
        }
    }
}

/// (3,) numpy array.
pub fn v3<'py>(py: Python<'py>, v: &Vector3<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    finite_out("a 3-vector", v.as_slice())?;
    Ok(PyArray1::from_slice(py, v.as_slice()))
}

/// (4,) numpy array.
pub fn v4<'py>(py: Python<'py>, v: &Vector4<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    finite_out("a 4-vector", v.as_slice())?;
    Ok(PyArray1::from_slice(py, v.as_slice()))
}

/// 1-D numpy array.
pub fn arr1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}

/// (R, C) numpy array from a column-major nalgebra matrix.
pub fn mat<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    finite_out("a matrix", m.as_slice())?;
    Ok(Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py))
}

/// (N, K) numpy array from N K-vectors.
pub fn rows<'py, const K: usize>(
    py: Python<'py>,
    v: &[nalgebra::SVector<f64, K>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    for r in v {
        finite_out("an (N, K) array", r.as_slice())?;
    }
    Ok(Array2::from_shape_fn((v.len(), K), |(i, j)| v[i][j]).into_pyarray(py))
}

/// Broadcasts array-likes against each other (numpy's rules): the common shape and each one's
/// values expanded to it, in row-major order.
pub fn broadcast(
    _py: Python<'_>,
    objs: &[&Bound<'_, PyAny>],
) -> PyResult<(Vec<usize>, Vec<Vec<f64>>)> {
    let arrays: Vec<(Vec<usize>, Vec<f64>)> = objs
        .iter()
        .map(|o| float_array(o, "array argument"))
        .collect::<PyResult<_>>()?;
    let ndim = arrays.iter().map(|(s, _)| s.len()).max().unwrap_or(0);
    let mut shape = vec![1usize; ndim];
    for (s, _) in &arrays {
        for (k, &d) in s.iter().enumerate() {
            let slot = &mut shape[ndim - s.len() + k];
            if *slot == 1 {
                *slot = d;
            } else if d != 1 && d != *slot {
                let all: Vec<String> = arrays.iter().map(|(s, _)| shape_str(s)).collect();
                return Err(input(format!(
                    "arguments do not broadcast together: shapes {}",
                    all.join(", ")
                )));
            }
        }
    }
    let total = check_size("broadcast arguments", &shape)?;
    let mut out = Vec::with_capacity(arrays.len());
    for (s, data) in &arrays {
        // Row-major strides of `s` aligned right, 0 where broadcast.
        let mut strides = vec![0usize; ndim];
        let mut acc = 1usize;
        for k in (0..s.len()).rev() {
            let j = ndim - s.len() + k;
            strides[j] = if s[k] == 1 { 0 } else { acc };
            acc *= s[k];
        }
        let mut v = Vec::with_capacity(total);
        let mut idx = vec![0usize; ndim];
        for _ in 0..total {
            let off: usize = idx.iter().zip(&strides).map(|(i, st)| i * st).sum();
            v.push(data.get(off).copied().unwrap_or(f64::NAN));
            for j in (0..ndim).rev() {
                idx[j] += 1;
                if idx[j] < shape[j] {
                    break;
                }
                idx[j] = 0;
            }
        }
        out.push(v);
    }
    Ok((shape, out))
}

/// A float (for shape ()) or an array of `shape`.
pub fn shaped(py: Python<'_>, shape: &[usize], data: Vec<f64>) -> PyResult<Py<PyAny>> {
    if shape.is_empty() {
        let x = data.first().copied().unwrap_or(f64::NAN);
        return Ok(x.into_pyobject(py)?.into_any().unbind());
    }
    let a = numpy::ndarray::ArrayD::from_shape_vec(numpy::ndarray::IxDyn(shape), data)
        .map_err(|e| input(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any().unbind())
}

/// A truth value (anything with `__bool__`; numpy bools included).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flag(pub bool);

impl<'a, 'py> FromPyObject<'a, 'py> for Flag {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        obj.is_truthy()
            .map(Flag)
            .map_err(|_| input(format!("expected a bool, got {}", type_name(&obj))))
    }
}

/// Refuses a result with a NaN or an infinity in it: finite inputs at the edge of f64's range
/// (1e308 lengths, 1e-300 compliance bounds) can overflow inside a model, and a silent NaN is a
/// wrong answer. Results that can legitimately hold NaN carry a status instead and skip this.
pub fn finite_out(what: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(input(format!(
            "{what}: the result is not finite ({} at index {i}): the inputs are outside the range \
             where the model can be evaluated in float64 (too large or too small)",
            values[i]
        ))),
    }
}

/// [`finite_out`] for one value, passed through.
pub fn finite_f(what: &str, x: f64) -> PyResult<f64> {
    finite_out(what, &[x])?;
    Ok(x)
}

/// An (N, k) float array as (N, its row-major data), N capped by [`MAX_ROWS`].
pub fn flat_rows(obj: &Bound<'_, PyAny>, k: usize, what: &str) -> PyResult<(usize, Vec<f64>)> {
    let (shape, data) = float_array(obj, what)?;
    if shape.len() != 2 || shape[1] != k {
        return Err(expect_shape(what, &format!("(N, {k})"), &shape));
    }
    check_rows(what, shape[0])?;
    Ok((shape[0], data))
}

/// An (N, r, c) float array as (N, its row-major data), N capped by [`MAX_ROWS`].
pub fn flat_stack(
    obj: &Bound<'_, PyAny>,
    r: usize,
    c: usize,
    what: &str,
) -> PyResult<(usize, Vec<f64>)> {
    let (shape, data) = float_array(obj, what)?;
    if shape.len() != 3 || shape[1] != r || shape[2] != c {
        return Err(expect_shape(what, &format!("(N, {r}, {c})"), &shape));
    }
    check_rows(what, shape[0])?;
    Ok((shape[0], data))
}

/// A float or an (n,) array: one value for every row, or one per row.
pub fn per_row(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let (shape, data) = float_array(obj, what)?;
    match shape.as_slice() {
        [] | [1] => Ok(data),
        [m] if *m == n => Ok(data),
        _ => Err(expect_shape(what, &format!("() or ({n},)"), &shape)),
    }
}

/// An `out=` array: float64, writable, C-contiguous, of exactly `shape`.
pub fn out_array<'py, D: numpy::ndarray::Dimension>(
    obj: &Bound<'py, PyAny>,
    shape: &[usize],
    what: &str,
) -> PyResult<Bound<'py, numpy::PyArray<f64, D>>> {
    let a = obj.cast::<numpy::PyArray<f64, D>>().map_err(|_| {
        input(format!(
            "{what}: expected a float64 numpy array of shape {}, got {}",
            shape_str(shape),
            type_name(obj)
        ))
    })?;
    if a.shape() != shape {
        return Err(expect_shape(what, &shape_str(shape), a.shape()));
    }
    if !a.is_c_contiguous() {
        return Err(input(format!("{what}: the array must be C-contiguous")));
    }
    Ok(a.clone())
}
