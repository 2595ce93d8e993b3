//! NumPy conversion and errors: arrays of any dtype and order in, shaped
//! float arrays out, the crate's errors as Python exceptions.

use inbetween::{Error, ErrorKind};
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike1};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    inbetween,
    GpuError,
    PyRuntimeError,
    "The GPU failed, or none is there when one was asked for."
);

/// The crate's error as the Python exception of its kind.
pub(crate) fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    if matches!(e, Error::HostMemory { .. }) {
        return pyo3::exceptions::PyMemoryError::new_err(msg);
    }
    match e.kind() {
        ErrorKind::Gpu => GpuError::new_err(msg),
        ErrorKind::Io => PyOSError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub(crate) fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `x` as a C-contiguous float64 array (`numpy.ascontiguousarray`: no copy
/// when it is one already; fields of structured arrays, other dtypes and
/// orders are converted once).
///
/// `name` names the argument in errors; `ndim`, where given, is the number
/// of dimensions it must have (a `ValueError` naming the argument
/// otherwise). A masked array with anything masked is a `TypeError`: its
/// mask would be dropped.
pub(crate) fn contiguous<'py>(
    x: &Bound<'py, PyAny>,
    name: &str,
    ndim: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let np = x.py().import("numpy")?;
    if np
        .getattr("ma")?
        .call_method1("is_masked", (x,))?
        .is_truthy()?
    {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{name}: a masked array with masked entries (the mask would be ignored); fill or compress it first"
        )));
    }
    // numbers only: complex values lost their imaginary part with a
    // warning, datetime64 became days, None became NaN
    let a = np.call_method1("asarray", (x,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dtype = a.getattr("dtype")?.str()?.to_string();
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{name}: expected real numbers (a float or integer array), got dtype {dtype}"
        )));
    }
    let dims: usize = a.getattr("ndim")?.extract()?;
    if let Some(want) = ndim.filter(|&w| w != dims) {
        let shape = a.getattr("shape")?.str()?.to_string();
        return Err(value_error(format!(
            "{name}: {dims} dimension{} (shape {shape}), expected {want}",
            if dims == 1 { "" } else { "s" }
        )));
    }
    np.call_method1("ascontiguousarray", (a, "float64"))
}

/// Times from a float, a sequence or an array of any float dtype.
pub(crate) fn times_of(t: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, bool)> {
    if let Ok(x) = t.extract::<f64>() {
        return Ok((vec![x], true));
    }
    let a: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(t, "times", Some(1))?.extract()?;
    let a = a.as_array();
    // (fallible: a MemoryError where the copy does not fit, not an abort)
    let mut v = inbetween::error::try_vec(a.len(), "times").map_err(py_err)?;
    v.extend(a.iter().copied());
    Ok((v, false))
}

/// `x` as an index (a whole number in `0..u32::MAX`), or `None`.
pub(crate) fn index_of(x: f64) -> Option<u32> {
    (x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64).then_some(x as u32)
}

/// Rows of `x` as vectors: `(n,)` gives 1-component rows, `(n, d)` rows of
/// d; `what` names it in errors.
pub(crate) fn rows(x: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<(Vec<f64>, usize)> {
    let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> =
        contiguous(x, what, None)?.extract()?;
    let a = a.as_array();
    let dim = match a.shape() {
        [m] if *m == n => 1,
        [m, d] if *m == n => *d,
        sh => {
            return Err(value_error(format!(
                "{what}: shape {sh:?}, expected ({n},) or ({n}, dim) for {n} times"
            )));
        }
    };
    // (fallible: a MemoryError where the copy does not fit, not an abort)
    let mut flat = inbetween::error::try_vec(a.len(), what).map_err(py_err)?;
    flat.extend(a.iter().copied());
    Ok((flat, dim))
}

/// `(values, derivs)` as arrays `(n, dim)` / `(n, ddim)` (or `(dim,)` for
/// one scalar time); the derivatives only when asked for.
#[allow(clippy::too_many_arguments)]
pub(crate) fn shaped<T: numpy::Element>(
    py: Python<'_>,
    v: Vec<T>,
    d: Vec<T>,
    n: usize,
    dim: usize,
    ddim: usize,
    scalar: bool,
    derivative: bool,
) -> PyResult<Py<PyAny>> {
    let arr = |x: Vec<T>, w: usize| -> PyResult<Py<PyAny>> {
        Ok(if scalar {
            Array1::from_vec(x).into_pyarray(py).into_any().unbind()
        } else {
            Array2::from_shape_vec((n, w), x)
                .map_err(|e| value_error(e.to_string()))?
                .into_pyarray(py)
                .into_any()
                .unbind()
        })
    };
    let values = arr(v, dim)?;
    if !derivative {
        return Ok(values);
    }
    let derivs = arr(d, ddim)?;
    Ok((values, derivs).into_pyobject(py)?.into_any().unbind())
}

/// A count or size taken as an argument: a whole number from 0 to
/// `usize::MAX`. Anything else (a negative number, a float, a bool) is a
/// `TypeError` that PyO3 prefixes with the argument's name (a negative
/// int was an `OverflowError` naming nothing).
#[derive(Clone, Copy)]
pub(crate) struct Count(pub(crate) usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Count {
    type Error = PyErr;
    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let bad = || {
            let shown = obj.repr().map(|r| r.to_string()).unwrap_or_default();
            pyo3::exceptions::PyTypeError::new_err(format!(
                "expected a whole number from 0 to {}, got {shown}",
                usize::MAX
            ))
        };
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(bad());
        }
        let n: i128 = obj.extract().map_err(|_| bad())?;
        usize::try_from(n).map(Count).map_err(|_| bad())
    }
}
