//! `import inbetween`: tracks, baking, arc length, velocity control and
//! crowds with NumPy arrays in and out. Inputs of any float dtype and any
//! memory order are converted once; outputs are float64 from the CPU
//! reference (`Track.__call__`, `arc_length`, `sample` on the CPU) and
//! float32 from the f32 engines (`bake`, `grid`, the GPU, crowds). The GIL
//! is released while the engines run. Errors: `ValueError` for bad input
//! (the message names the channel and key as the command does), `OSError`
//! for files, `GpuError` (a `RuntimeError`) for the device.

use glam::{DQuat, DVec4};
use inbetween::bake::{BakeChannel, Baker};
use inbetween::crowd::{Agent, LoopMode};
use inbetween::gpu::Gpu as CoreGpu;
use inbetween::rotation::{RotationKey, RotationTrack};
use inbetween::segment::CubicSegment;
use inbetween::{Error, ErrorKind, Key, Profile};
use numpy::ndarray::{Array1, Array2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray3, PyArrayLike1, PyArrayLike2, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Arc, Mutex};

create_exception!(
    inbetween,
    GpuError,
    PyRuntimeError,
    "The GPU failed, or none is there when one was asked for."
);

/// The crate's error as the Python exception of its kind.
fn py_err(e: Error) -> PyErr {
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

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// The GPU a call may share: created on first use and kept.
static SHARED_GPU: Mutex<Option<Arc<CoreGpu>>> = Mutex::new(None);

fn shared_gpu() -> Result<Arc<CoreGpu>, Error> {
    let mut g = SHARED_GPU.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(g) = g.as_ref() {
        return Ok(g.clone());
    }
    let new = Arc::new(CoreGpu::new()?);
    *g = Some(new.clone());
    Ok(new)
}

/// A GPU context (adapter and device), created once and shared by the
/// calls that are given it (`device=gpu`).
#[pyclass(module = "inbetween", frozen)]
struct Gpu {
    inner: Arc<CoreGpu>,
}

#[pymethods]
impl Gpu {
    /// Opens the default adapter. Raises `GpuError` where there is none.
    #[new]
    fn new(py: Python<'_>) -> PyResult<Self> {
        let inner = py.detach(shared_gpu).map_err(py_err)?;
        Ok(Self { inner })
    }
    /// The adapter's name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    #[getter]
    fn name(&self) -> String {
        self.inner
            .adapter_info()
            .map(|i| i.name.clone())
            .unwrap_or_default()
    }
    /// The graphics API wgpu uses ("Vulkan", "Metal", ...).
    #[getter]
    fn backend(&self) -> String {
        self.inner
            .adapter_info()
            .map(|i| format!("{:?}", i.backend))
            .unwrap_or_default()
    }
    /// Whether the adapter is a CPU-type one (lavapipe, SwiftShader,
    /// WARP): its kernels run on the cores the CPU path uses, so
    /// `device="auto"` takes the CPU.
    #[getter]
    fn is_cpu_adapter(&self) -> bool {
        self.inner.is_cpu_adapter()
    }
    fn __repr__(&self) -> String {
        format!("Gpu({:?}, {})", self.name(), self.backend())
    }
}

/// Where to compute: `None` for the CPU.
fn pick_device(device: &Bound<'_, PyAny>) -> PyResult<Option<Arc<CoreGpu>>> {
    if let Ok(g) = device.cast::<Gpu>() {
        return Ok(Some(g.get().inner.clone()));
    }
    let name: String = device
        .extract()
        .map_err(|_| value_error("device: 'auto', 'cpu', 'gpu' or an inbetween.Gpu"))?;
    match name.as_str() {
        "cpu" => Ok(None),
        "gpu" => shared_gpu().map(Some).map_err(py_err),
        "auto" => match shared_gpu().ok() {
            // a CPU-type adapter (lavapipe, SwiftShader, WARP) runs on the
            // cores the CPU path uses, and slower: the CPU, with a warning
            Some(g) if g.is_cpu_adapter() => {
                let name = g.adapter_info().map(|i| i.name.clone()).unwrap_or_default();
                let msg = std::ffi::CString::new(format!(
                    "device='auto': the GPU adapter '{name}' is a CPU-type adapter (software, on this machine's cores), slower than the CPU path: using the CPU (device='gpu' runs on it)"
                ))
                .unwrap_or_default();
                let py = device.py();
                PyErr::warn(
                    py,
                    &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                    &msg,
                    1,
                )?;
                Ok(None)
            }
            g => Ok(g),
        },
        other => Err(value_error(format!(
            "device '{other}': expected 'auto', 'cpu', 'gpu' or an inbetween.Gpu"
        ))),
    }
}

/// `x` as a C-contiguous float64 array (`numpy.ascontiguousarray`: no copy
/// when it is one already; fields of structured arrays, other dtypes and
/// orders are converted once).
fn contiguous<'py>(x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let np = x.py().import("numpy")?;
    // numbers only: complex values lost their imaginary part with a
    // warning, datetime64 became days, None became NaN
    let a = np.call_method1("asarray", (x,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dtype = a.getattr("dtype")?.str()?.to_string();
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "expected real numbers (a float or integer array), got dtype {dtype}"
        )));
    }
    np.call_method1("ascontiguousarray", (a, "float64"))
}

/// Times from a float, a sequence or an array of any float dtype.
fn times_of(t: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, bool)> {
    if let Ok(x) = t.extract::<f64>() {
        return Ok((vec![x], true));
    }
    let a: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(t)?.extract()?;
    let a = a.as_array();
    // (fallible: a MemoryError where the copy does not fit, not an abort)
    let mut v = inbetween::error::try_vec(a.len(), "times").map_err(py_err)?;
    v.extend(a.iter().copied());
    Ok((v, false))
}

/// A value channel: keys and an interpolant, compiled once.
/// `interpolation` by name (with cardinal's `tension`), or the ValueError.
fn interpolation_of(name: &str, tension: Option<f64>) -> PyResult<inbetween::Interpolation> {
    inbetween::json::interpolation_from_name(name, tension)
        .ok_or_else(|| value_error(format!("interpolation '{name}' is not known")))
}

/// A rotation interpolation by name, or the ValueError.
fn rotation_interpolation_of(name: &str) -> PyResult<inbetween::RotationInterpolation> {
    inbetween::json::rotation_from_name(name)
        .ok_or_else(|| value_error(format!("interpolation '{name}' is not known")))
}

/// An extrapolation by name, or the ValueError.
fn extrapolation_of(name: &str) -> PyResult<inbetween::Extrapolation> {
    inbetween::json::extrapolation_from_name(name)
        .ok_or_else(|| value_error(format!("extrapolation '{name}' is not known")))
}

/// `x` as an index (a whole number in `0..u32::MAX`), or `None`.
fn index_of(x: f64) -> Option<u32> {
    (x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64).then_some(x as u32)
}

#[pyclass(module = "inbetween", frozen)]
#[derive(Clone)]
struct Track {
    inner: inbetween::Track,
}

#[pymethods]
impl Track {
    /// A track through `values` (shape `(n,)` or `(n, dim)`, dim 1 to 4)
    /// at increasing `times` (shape `(n,)`).
    ///
    /// `interpolation`: step, linear, hermite, catmull-rom, cardinal,
    /// kochanek-bartels, bezier, polynomial, lagrange, barycentric.
    /// `tcb`: `(n, 3)` tension, continuity, bias per key
    /// (kochanek-bartels). `tangents`: `(n, dim)` one tangent per key (in =
    /// out) or `(n, 2, dim)` in and out (hermite: per unit time; bezier:
    /// the handle points). `tension`: cardinal's. `extrapolation`: clamp,
    /// linear, cycle, ping-pong. Raises `ValueError` naming the key for
    /// times that do not increase, non-finite values and the like.
    #[new]
    #[pyo3(signature = (times, values, interpolation = "kochanek-bartels", tcb = None, tangents = None, extrapolation = "clamp", tension = None, name = "track"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        times: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
        interpolation: &str,
        tcb: Option<&Bound<'_, PyAny>>,
        tangents: Option<&Bound<'_, PyAny>>,
        extrapolation: &str,
        tension: Option<f64>,
        name: &str,
    ) -> PyResult<Self> {
        let times: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(times)?.extract()?;
        let times = times.as_array();
        let n = times.len();
        let (values, dim) = rows(values, n, "values")?;
        if !(1..=4).contains(&dim) {
            return Err(value_error(format!(
                "values: {dim} components; a track has 1 to 4"
            )));
        }
        let interp = interpolation_of(interpolation, tension)?;
        let extr = extrapolation_of(extrapolation)?;
        let v4 = |v: &[f64]| {
            let mut a = [0.0; 4];
            a[..v.len()].copy_from_slice(v);
            DVec4::from_array(a)
        };
        let mut keys: Vec<Key> = inbetween::error::try_vec(n, "keys").map_err(py_err)?;
        keys.extend(
            (0..n).map(|k| Key::from_dvec4(times[k], v4(&values[k * dim..(k + 1) * dim]), dim)),
        );
        if let Some(tcb) = tcb {
            let tcb: PyArrayLike2<'_, f64, AllowTypeChange> = contiguous(tcb)?.extract()?;
            let tcb = tcb.as_array();
            if tcb.shape() != [n, 3] {
                return Err(value_error(format!(
                    "tcb: shape {:?}, expected ({n}, 3)",
                    tcb.shape()
                )));
            }
            for (k, key) in keys.iter_mut().enumerate() {
                *key = (*key).with_tcb(tcb[[k, 0]], tcb[[k, 1]], tcb[[k, 2]]);
            }
        }
        if let Some(tg) = tangents {
            let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> = contiguous(tg)?.extract()?;
            let a = a.as_array();
            let sh = a.shape().to_vec();
            let pair = match sh.as_slice() {
                [m, d] if *m == n && *d == dim => false,
                [m, 2, d] if *m == n && *d == dim => true,
                [m] if *m == n && dim == 1 => false,
                _ => {
                    return Err(value_error(format!(
                        "tangents: shape {sh:?}, expected ({n}, {dim}) or ({n}, 2, {dim})"
                    )));
                }
            };
            let mut flat = inbetween::error::try_vec(a.len(), "tangents").map_err(py_err)?;
            flat.extend(a.iter().copied());
            for (k, key) in keys.iter_mut().enumerate() {
                let (tin, tout) = if pair {
                    (
                        v4(&flat[(2 * k) * dim..(2 * k + 1) * dim]),
                        v4(&flat[(2 * k + 1) * dim..(2 * k + 2) * dim]),
                    )
                } else {
                    let t = v4(&flat[k * dim..(k + 1) * dim]);
                    (t, t)
                };
                key.tin = Some((tin, dim));
                key.tout = Some((tout, dim));
            }
        }
        let t = inbetween::Track::new(name, keys, interp).map_err(py_err)?;
        Ok(Self {
            inner: t.with_extrapolation(extr),
        })
    }

    /// Pickles by the keys (times, values, tangents, TCB; about 150 bytes
    /// a key), not by the compiled segments: `pickle.loads` builds the
    /// same track again, which evaluates bit for bit as this one.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = &self.inner;
        let mut rows = Vec::with_capacity(t.keys().len() * TRACK_STATE);
        for k in t.keys() {
            rows.push(k.t);
            rows.extend(k.v.to_array());
            rows.push(k.dim as f64);
            for side in [k.tin, k.tout] {
                let (v, d) = side.unwrap_or((DVec4::ZERO, 0));
                rows.push(d as f64);
                rows.extend(v.to_array());
            }
            rows.extend([k.tcb.tension, k.tcb.continuity, k.tcb.bias]);
        }
        let keys = Array2::from_shape_vec((t.keys().len(), TRACK_STATE), rows)
            .map_err(|e| value_error(e.to_string()))?
            .into_pyarray(py);
        let interp = t.interpolation();
        let tension = match interp {
            inbetween::Interpolation::Cardinal { tension } => tension,
            _ => 0.0,
        };
        let f = py.import("inbetween")?.getattr("_track_from_state")?;
        let args = (
            t.name().to_owned(),
            interp.name(),
            tension,
            t.extrapolation().name(),
            keys,
        );
        (f, args).into_pyobject(py).map(|o| o.into_any())
    }

    /// The track at `t` (a float or an array of times): shape `(dim,)` for
    /// a float, `(len(t), dim)` otherwise, float64 (the f64 reference).
    /// With `derivative=True`, `(values, d/dt)`.
    #[pyo3(signature = (t, derivative = false))]
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        derivative: bool,
    ) -> PyResult<Py<PyAny>> {
        let (tr, dim) = (&self.inner, self.inner.dim());
        evaluate(py, t, dim, dim, derivative, |x, v, d| {
            let e = tr.eval_full(x);
            v.extend_from_slice(&e.value.to_array()[..dim]);
            if derivative {
                d.extend_from_slice(&e.d1.to_array()[..dim]);
            }
        })
    }

    /// The channel's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }
    /// Components (1 to 4).
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    /// The interpolation's name.
    #[getter]
    fn interpolation(&self) -> &'static str {
        self.inner.interpolation().name()
    }
    /// `(first key time, last key time)`.
    #[getter]
    fn range(&self) -> (f64, f64) {
        self.inner.range()
    }
    /// The key times, float64.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.keys().iter().map(|k| k.t)).into_pyarray(py)
    }
    fn __repr__(&self) -> String {
        format!(
            "Track({:?}, {} keys, dim {}, {})",
            self.inner.name(),
            self.inner.keys().len(),
            self.inner.dim(),
            self.inner.interpolation().name()
        )
    }
}

/// `each(time, values, derivatives)` at every time of `t` (a float or an
/// array), appending `dim` values and `ddim` derivatives, as [`shaped`]
/// arrays, with the GIL released; a non-finite time is a `ValueError`.
fn evaluate(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    dim: usize,
    ddim: usize,
    derivative: bool,
    each: impl Fn(f64, &mut Vec<f64>, &mut Vec<f64>) + Sync,
) -> PyResult<Py<PyAny>> {
    let (ts, scalar) = times_of(t)?;
    if let Some((i, x)) = ts.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(value_error(format!("time {i} is {x}; times are finite")));
    }
    // (fallible: a MemoryError where the results do not fit, not an abort)
    let room = |w: usize, what: &str| {
        let n = ts.len().saturating_mul(w);
        inbetween::error::try_vec(n, what).map_err(py_err)
    };
    let mut v = room(dim, "values")?;
    let mut d = room(if derivative { ddim } else { 0 }, "derivatives")?;
    py.detach(|| {
        for &x in &ts {
            each(x, &mut v, &mut d);
        }
    });
    shaped(py, v, d, ts.len(), dim, ddim, scalar, derivative)
}

/// Rows of `x` as vectors: `(n,)` gives 1-component rows, `(n, d)` rows of
/// d; `what` names it in errors.
fn rows(x: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<(Vec<f64>, usize)> {
    let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> = contiguous(x)?.extract()?;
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
fn shaped<T: numpy::Element>(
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

/// A rotation channel: unit quaternion keys `[x, y, z, w]`.
#[pyclass(module = "inbetween", frozen)]
#[derive(Clone)]
struct Rotation {
    inner: RotationTrack,
}

#[pymethods]
impl Rotation {
    /// Rotations through `quaternions` (shape `(n, 4)`, `[x, y, z, w]`) at
    /// increasing `times`. `interpolation`: step, slerp, nlerp, squad,
    /// kochanek-bartels, cubic-spline (with `tangents` `(n, 2, 4)`, glTF's
    /// in and out tangents). Keys further than 1e-4 from unit length raise
    /// `ValueError` unless `normalize=True`.
    #[new]
    #[pyo3(signature = (times, quaternions, interpolation = "slerp", tangents = None, normalize = false, name = "rotation"))]
    fn new(
        times: &Bound<'_, PyAny>,
        quaternions: &Bound<'_, PyAny>,
        interpolation: &str,
        tangents: Option<&Bound<'_, PyAny>>,
        normalize: bool,
        name: &str,
    ) -> PyResult<Self> {
        let times: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(times)?.extract()?;
        let times = times.as_array();
        let q: PyArrayLike2<'_, f64, AllowTypeChange> = contiguous(quaternions)?.extract()?;
        let q = q.as_array();
        let n = times.len();
        if q.shape() != [n, 4] {
            return Err(value_error(format!(
                "quaternions: shape {:?}, expected ({n}, 4)",
                q.shape()
            )));
        }
        let interp = rotation_interpolation_of(interpolation)?;
        // (they were ignored silently for every other interpolation)
        if tangents.is_some() && interp != inbetween::RotationInterpolation::CubicSpline {
            return Err(value_error(format!(
                "tangents: only a cubic-spline rotation takes them, not {interpolation}"
            )));
        }
        let tg: Option<Vec<f64>> = match tangents {
            Some(t) => {
                let t: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> =
                    contiguous(t)?.extract()?;
                let t = t.as_array();
                if t.shape() != [n, 2, 4] {
                    return Err(value_error(format!(
                        "tangents: shape {:?}, expected ({n}, 2, 4)",
                        t.shape()
                    )));
                }
                Some(t.iter().copied().collect())
            }
            None => None,
        };
        let keys: Vec<RotationKey> = (0..n)
            .map(|k| {
                let key = RotationKey::new(
                    times[k],
                    DQuat::from_xyzw(q[[k, 0]], q[[k, 1]], q[[k, 2]], q[[k, 3]]),
                );
                match &tg {
                    Some(t) => key.with_tangents(
                        DVec4::from_slice(&t[8 * k..8 * k + 4]),
                        DVec4::from_slice(&t[8 * k + 4..8 * k + 8]),
                    ),
                    None => key,
                }
            })
            .collect();
        let r = if normalize {
            RotationTrack::normalized(name, keys, interp)
        } else {
            RotationTrack::new(name, keys, interp)
        };
        Ok(Self {
            inner: r.map_err(py_err)?,
        })
    }

    /// The rotation at `t`: `(4,)` or `(len(t), 4)` float64 quaternions;
    /// with `derivative=True`, also the world-frame angular velocity
    /// `(len(t), 3)`.
    /// Pickles by the keys (as compiled: normalised and aligned, tangents,
    /// TCB), not by the segments: `pickle.loads` builds the same rotation,
    /// which evaluates bit for bit as this one.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let r = &self.inner;
        let mut rows = Vec::with_capacity(r.keys().len() * ROTATION_STATE);
        for k in r.keys() {
            rows.push(k.t);
            rows.extend([k.q.x, k.q.y, k.q.z, k.q.w]);
            let (tin, tout) = k.tangents.unwrap_or((DVec4::ZERO, DVec4::ZERO));
            rows.push(k.tangents.is_some() as u8 as f64);
            rows.extend(tin.to_array());
            rows.extend(tout.to_array());
            rows.extend([k.tcb.tension, k.tcb.continuity, k.tcb.bias]);
        }
        let keys = Array2::from_shape_vec((r.keys().len(), ROTATION_STATE), rows)
            .map_err(|e| value_error(e.to_string()))?
            .into_pyarray(py);
        let f = py.import("inbetween")?.getattr("_rotation_from_state")?;
        let args = (
            r.name().to_owned(),
            r.interpolation().name(),
            r.extrapolation().name(),
            keys,
        );
        (f, args).into_pyobject(py).map(|o| o.into_any())
    }

    #[pyo3(signature = (t, derivative = false))]
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        derivative: bool,
    ) -> PyResult<Py<PyAny>> {
        let r = &self.inner;
        evaluate(py, t, 4, 3, derivative, |x, v, d| {
            v.extend_from_slice(&r.eval(x).to_array());
            if derivative {
                d.extend_from_slice(&r.angular_velocity(x).to_array());
            }
        })
    }

    /// The channel's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }
    /// `(first key time, last key time)`.
    #[getter]
    fn range(&self) -> (f64, f64) {
        self.inner.range()
    }
    fn __repr__(&self) -> String {
        format!(
            "Rotation({:?}, {} keys, {})",
            self.inner.name(),
            self.inner.keys().len(),
            self.inner.interpolation().name()
        )
    }
}

/// A track or a rotation, as the calls take them.
enum Channel {
    Track(inbetween::Track),
    Rotation(RotationTrack),
}

fn channels_of(tracks: &Bound<'_, PyAny>) -> PyResult<Vec<Channel>> {
    let mut out = vec![];
    for item in tracks.try_iter()? {
        let item = item?;
        if let Ok(t) = item.cast::<Track>() {
            out.push(Channel::Track(t.get().inner.clone()));
        } else if let Ok(r) = item.cast::<Rotation>() {
            out.push(Channel::Rotation(r.get().inner.clone()));
        } else {
            return Err(value_error(
                "tracks: expected inbetween.Track and inbetween.Rotation objects",
            ));
        }
    }
    Ok(out)
}

/// Every channel of `tracks` at `times`, in one batch: a list of float32
/// arrays `(len(times), dim)` in the order given (rotations `(…, 4)`);
/// with `derivative=True`, `(values, derivatives)` (angular velocity
/// `(…, 3)` for rotations). `device`: "auto" (the GPU when there is a
/// hardware one; a CPU-type adapter such as lavapipe is slower than the CPU
/// path, so "auto" takes the CPU there, with a `UserWarning`), "cpu" (the
/// f64 reference rounded to f32), "gpu" (any adapter), or an
/// `inbetween.Gpu`.
#[pyfunction]
#[pyo3(signature = (tracks, times, derivative = false, device = None))]
fn bake<'py>(
    py: Python<'py>,
    tracks: &Bound<'py, PyAny>,
    times: &Bound<'py, PyAny>,
    derivative: bool,
    device: Option<&Bound<'py, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let chans = channels_of(tracks)?;
    // contiguous float64 times are read in place (no copy)
    let arr: PyArrayLike1<'py, f64, AllowTypeChange> = if let Ok(x) = times.extract::<f64>() {
        numpy::PyArray1::from_vec(py, vec![x])
            .into_any()
            .extract()?
    } else {
        contiguous(times)?.extract()?
    };
    let view = arr.as_array();
    let owned: Vec<f64>;
    let ts: &[f64] = match view.as_slice() {
        Some(s) => s,
        None => {
            owned = view.iter().copied().collect();
            &owned
        }
    };
    let gpu = match device {
        Some(d) => pick_device(d)?,
        None => shared_gpu().ok(),
    };
    let baked = py
        .detach(|| {
            let list: Vec<BakeChannel> = chans
                .iter()
                .map(|c| match c {
                    Channel::Track(t) => BakeChannel::track(t),
                    Channel::Rotation(r) => BakeChannel::rotation(r),
                })
                .collect();
            let dev = gpu
                .as_deref()
                .map_or(inbetween::bake::Device::Cpu, inbetween::bake::Device::Gpu);
            Baker::new(list, dev)?.bake(ts, derivative)
        })
        .map_err(py_err)?;
    let n = ts.len();
    let mut values = vec![];
    let mut derivs = vec![];
    for c in baked.channels {
        values.push(
            Array2::from_shape_vec((n, c.components), c.values)
                .map_err(|e| value_error(e.to_string()))?
                .into_pyarray(py),
        );
        if derivative {
            derivs.push(
                Array2::from_shape_vec((n, c.deriv_components), c.derivs)
                    .map_err(|e| value_error(e.to_string()))?
                    .into_pyarray(py),
            );
        }
    }
    if derivative {
        Ok((values, derivs).into_pyobject(py)?.into_any().unbind())
    } else {
        Ok(values.into_pyobject(py)?.into_any().unbind())
    }
}

fn threads_of(threads: &str) -> PyResult<inbetween::cpu::fast::Threads> {
    match threads {
        "all" => Ok(inbetween::cpu::fast::Threads::All),
        "one" => Ok(inbetween::cpu::fast::Threads::One),
        o => Err(value_error(format!("threads '{o}': 'all' or 'one'"))),
    }
}

/// Tracks packed once for the CPU fast path (f32 power-basis segments):
/// bake the same tracks again and again without packing them each time.
#[pyclass(module = "inbetween", frozen)]
struct Batch {
    fast: inbetween::cpu::fast::FastBatch,
}

#[pymethods]
impl Batch {
    /// Packs `tracks` (a sequence of `Track`s). Raises `ValueError` for a
    /// track the f32 layout cannot hold (values past f32, 10^9 segments).
    #[new]
    fn new(py: Python<'_>, tracks: Vec<PyRef<'_, Track>>) -> PyResult<Self> {
        let owned: Vec<inbetween::Track> = tracks.iter().map(|t| t.inner.clone()).collect();
        let fast = py
            .detach(|| inbetween::cpu::fast::FastBatch::from_tracks(owned.iter()))
            .map_err(py_err)?;
        Ok(Self { fast })
    }

    /// Every track at `samples` evenly spaced times over its own key
    /// range, as one float32 array `(len(tracks), samples, 4)` (components
    /// past a track's dim are 0), computed into the array NumPy allocated,
    /// on all threads (`threads="all"`) or one ("one"). Within about 2e-6
    /// of each track's extent of the f64 reference. `out`: a float32
    /// C-contiguous array of that shape to write into instead (reused from
    /// frame to frame, no allocation).
    #[pyo3(signature = (samples, threads = "all", out = None))]
    fn grid<'py>(
        &self,
        py: Python<'py>,
        samples: usize,
        threads: &str,
        out: Option<Bound<'py, PyArray3<f32>>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let th = threads_of(threads)?;
        let n = self.fast.len();
        let out = match out {
            Some(o) => {
                if o.shape() != [n, samples, 4] || !o.is_c_contiguous() {
                    return Err(value_error(format!(
                        "out: shape {:?}, expected a C-contiguous float32 array ({n}, {samples}, 4)",
                        o.shape()
                    )));
                }
                o
            }
            // numpy.empty: a MemoryError where the array does not fit;
            // `grid_into` writes every element
            None => py
                .import("numpy")?
                .call_method1("empty", ((n, samples, 4), "float32"))?
                .cast_into::<PyArray3<f32>>()?,
        };
        {
            // (a read-only array, or one another call is writing, is a
            // ValueError, not a panic)
            let mut rw = out.try_readwrite().map_err(|e| {
                value_error(format!(
                    "out: not writable here ({e}): a writable array that no other call is using"
                ))
            })?;
            let flat = rw.as_slice_mut().map_err(|e| value_error(e.to_string()))?;
            let fast = &self.fast;
            let res = match bytemuck::try_cast_slice_mut::<f32, glam::Vec4>(flat) {
                // numpy's buffer is 16-byte aligned: written in place
                Ok(v4) => py.detach(|| fast.grid_into(samples, v4, th)),
                Err(_) => {
                    let mut tmp = vec![glam::Vec4::ZERO; n * samples];
                    let r = py.detach(|| fast.grid_into(samples, &mut tmp, th));
                    for (o, v) in flat.chunks_exact_mut(4).zip(&tmp) {
                        o.copy_from_slice(&v.to_array());
                    }
                    r
                }
            };
            res.map_err(py_err)?;
        }
        Ok(out)
    }

    fn __len__(&self) -> usize {
        self.fast.len()
    }
}

/// `Batch(tracks).grid(samples, threads)`: the CPU fast path for tracks
/// baked once (pack them into a `Batch` to bake them again).
#[pyfunction]
#[pyo3(signature = (tracks, samples, threads = "all"))]
fn grid<'py>(
    py: Python<'py>,
    tracks: Vec<PyRef<'py, Track>>,
    samples: usize,
    threads: &str,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    Batch::new(py, tracks)?.grid(py, samples, threads, None)
}

/// The best of `reps` times (seconds) of the Rust fast path doing what
/// [`Batch::grid`] does, with no Python in it: `FastBatch::grid_into` on
/// the batch's tracks into one buffer (as `grid(out=...)` does), or with
/// `fresh`, `FastBatch::grid` (a new output each time). What the binding's
/// overhead is measured against (`python/bench.py`).
#[pyfunction]
#[pyo3(signature = (batch, samples, threads = "all", reps = 5, fresh = false))]
fn _time_grid(
    py: Python<'_>,
    batch: PyRef<'_, Batch>,
    samples: usize,
    threads: &str,
    reps: usize,
    fresh: bool,
) -> PyResult<f64> {
    let th = threads_of(threads)?;
    let fast = &batch.fast;
    py.detach(|| {
        let mut buf = vec![glam::Vec4::ZERO; if fresh { 0 } else { fast.len() * samples }];
        let mut best = f64::INFINITY;
        for _ in 0..reps.max(1) {
            let t = std::time::Instant::now();
            if fresh {
                std::hint::black_box(fast.grid(samples, th)?);
            } else {
                fast.grid_into(samples, &mut buf, th)?;
                std::hint::black_box(&buf);
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        Ok(best)
    })
    .map_err(py_err)
}

/// The arc length of `track` between `start` and `end` (default: its key
/// range), to within `accuracy` (absolute), by adaptive Gauss-Legendre
/// quadrature in f64.
#[pyfunction]
#[pyo3(signature = (track, accuracy = 1e-9, start = None, end = None))]
fn arc_length(
    py: Python<'_>,
    track: PyRef<'_, Track>,
    accuracy: f64,
    start: Option<f64>,
    end: Option<f64>,
) -> PyResult<f64> {
    if !(accuracy.is_finite() && accuracy > 0.0) {
        return Err(value_error(format!(
            "accuracy {accuracy}: expected a finite number > 0"
        )));
    }
    let t = track.inner.clone();
    let (a, b) = t.range();
    let (a, b) = (start.unwrap_or(a), end.unwrap_or(b));
    // (NaN or infinite ends gave NaN, an end before the start 0.0)
    if !(a.is_finite() && b.is_finite()) || b < a {
        return Err(value_error(format!(
            "start {a}, end {b}: expected finite times with start <= end"
        )));
    }
    Ok(py.detach(|| inbetween::arclen::length_between(&t, a, b, accuracy)))
}

/// The arc length of each cubic Bezier curve of `points` (shape `(n, 4,
/// d)`, `d` from 1 to 4: each curve's four control points), to within
/// `accuracy` (absolute) each, as `(n,)` float64: many curves four to a
/// register (`arclen::lengths`).
#[pyfunction]
#[pyo3(signature = (points, accuracy = 1e-9))]
fn cubic_lengths<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    accuracy: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !(accuracy.is_finite() && accuracy > 0.0) {
        return Err(value_error(format!(
            "accuracy {accuracy}: expected a finite number > 0"
        )));
    }
    let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> = contiguous(points)?.extract()?;
    let a = a.as_array();
    let (n, d) = match a.shape() {
        [n, 4, d] if (1..=4).contains(d) => (*n, *d),
        sh => {
            return Err(value_error(format!(
                "points: shape {sh:?}, expected (n, 4, d) with d from 1 to 4"
            )));
        }
    };
    let mut segs =
        inbetween::error::try_vec::<CubicSegment>(n, "cubic_lengths points").map_err(py_err)?;
    for c in 0..n {
        let p = |k: usize| {
            let mut v = [0.0; 4];
            for (j, x) in v.iter_mut().enumerate().take(d) {
                *x = a[[c, k, j]];
            }
            glam::DVec4::from_array(v)
        };
        segs.push(CubicSegment::from_bezier(
            0.0,
            1.0,
            [p(0), p(1), p(2), p(3)],
        ));
    }
    let mut out = inbetween::error::try_vec::<f64>(n, "cubic_lengths").map_err(py_err)?;
    out.resize(n, 0.0);
    py.detach(|| inbetween::arclen::lengths(&segs, accuracy, &mut out));
    Ok(out.into_pyarray(py))
}

/// A velocity profile from a name (constant, ease-sine, ease:A,B) or a
/// sequence of `(τ, s)` points.
fn profile_of(p: &Bound<'_, PyAny>) -> PyResult<Profile> {
    if let Ok(s) = p.extract::<String>() {
        return Profile::parse(&s).map_err(py_err);
    }
    let prof = Profile::Table(p.extract()?);
    prof.validate().map_err(py_err)?;
    Ok(prof)
}

/// Positions along `track` at constant speed (or eased) for `frames`
/// frames, τ = 0 … 1: float64 `(frames, dim)` from the CPU (T(s) from a
/// uniform table of `table` intervals refined by `newton` Newton steps),
/// float32 from the GPU (`device="gpu"` or a `Gpu`); with
/// `derivative=True`, also the velocity per unit of τ.
#[pyfunction]
#[pyo3(signature = (track, frames, profile = None, table = 1024, newton = 1, derivative = false, device = None))]
#[allow(clippy::too_many_arguments)]
fn sample<'py>(
    py: Python<'py>,
    track: PyRef<'py, Track>,
    frames: usize,
    profile: Option<&Bound<'py, PyAny>>,
    table: usize,
    newton: u32,
    derivative: bool,
    device: Option<&Bound<'py, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let prof = match profile {
        Some(p) => profile_of(p)?,
        None => Profile::Constant,
    };
    if !(1..=10_000_000).contains(&table) || newton > 255 {
        return Err(value_error(format!(
            "table {table} (1 to 10^7), newton {newton} (0 to 255)"
        )));
    }
    let t = track.inner.clone();
    let dim = t.dim();
    let tau = |f: usize| {
        if frames > 1 {
            f as f64 / (frames - 1) as f64
        } else {
            0.0
        }
    };
    let gpu = match device {
        Some(d) => pick_device(d)?,
        None => None,
    };
    if frames as u64 > 1_000_000_000 {
        return Err(value_error(format!("frames {frames}: at most 10^9")));
    }
    if let Some(g) = gpu {
        // in chunks, so that the queries and readbacks stay bounded
        let (v, d) = py
            .detach(|| -> Result<(Vec<f32>, Vec<f32>), Error> {
                let sampler = inbetween::gpu::TrackSampler::new(&g, &t, table, &prof)?;
                let total = frames * dim;
                let mut v = inbetween::error::try_vec(total, "sampled positions")?;
                let mut d = inbetween::error::try_vec(
                    if derivative { total } else { 0 },
                    "sampled velocities",
                )?;
                for start in (0..frames).step_by(1 << 18) {
                    let end = (start + (1 << 18)).min(frames);
                    let s = sampler.sample(&g, (start..end).map(tau), newton, derivative)?;
                    v.extend(s.values.iter().flat_map(|x| x[..dim].to_vec()));
                    d.extend(s.derivs.iter().flat_map(|x| x[..dim].to_vec()));
                }
                Ok((v, d))
            })
            .map_err(py_err)?;
        return shaped(py, v, d, frames, dim, dim, false, derivative);
    }
    let (v, d) = py
        .detach(|| -> Result<(Vec<f64>, Vec<f64>), Error> {
            let arc = inbetween::arclen::ArcTable::arcs(&t, table);
            let total = frames.saturating_mul(dim);
            let mut v = inbetween::error::try_vec(total, "sampled positions")?;
            let mut d = inbetween::error::try_vec(
                if derivative { total } else { 0 },
                "sampled velocities",
            )?;
            for f in 0..frames {
                let (p, vel) =
                    inbetween::velocity::motion(&t, &arc, &prof, tau(f), newton as usize);
                v.extend_from_slice(&p.to_array()[..dim]);
                if derivative {
                    d.extend_from_slice(&vel.to_array()[..dim]);
                }
            }
            Ok((v, d))
        })
        .map_err(py_err)?;
    shaped(py, v, d, frames, dim, dim, false, derivative)
}

/// Agents on paths: each moves along its path at a velocity profile,
/// starting at its time, taking its duration, then stopping, repeating or
/// going back and forth.
/// (`Send`: a crowd made on one thread may be used from another; two calls
/// at once on one crowd get a RuntimeError from the borrow check)
#[pyclass(module = "inbetween")]
struct Crowd {
    cf: inbetween::crowd_file::CrowdFile,
    gpu: Option<(Arc<CoreGpu>, inbetween::gpu::GpuCrowd)>,
    dim: usize,
}

#[pymethods]
impl Crowd {
    /// `paths`: a list of `Track`s (piecewise, 1 to 4 components);
    /// `profiles`: names ("constant", "ease-sine", "ease:A,B") or `(τ, s)`
    /// tables; `agents`: a dict of arrays or a structured array with fields
    /// `path`, `profile` (indices), `start`, `duration` (seconds) and
    /// optionally `loop` (0 once, 1 repeat, 2 ping-pong) and `offset`
    /// (length units to the left of the heading: the left normal on 2-D
    /// paths, `up × heading` on 3-D ones; `up` a 3-vector, +Y by default)
    /// and `particle` (an index into `particles`, -1 for a walker: a
    /// particle lives on `[start, start + duration)`, loop 0). `particles`:
    /// a list of groups, each a dict of attribute name to `Track` over the
    /// particle's age in `[0, 1]` (what `frames` returns with `alive`).
    /// The GPU (`device`) gets the crowd uploaded once; frames reuse it.
    #[new]
    #[pyo3(signature = (paths, profiles, agents, device = None, up = None, particles = None))]
    fn new(
        py: Python<'_>,
        paths: Vec<PyRef<'_, Track>>,
        profiles: &Bound<'_, PyAny>,
        agents: &Bound<'_, PyAny>,
        device: Option<&Bound<'_, PyAny>>,
        up: Option<[f64; 3]>,
        particles: Option<Vec<std::collections::HashMap<String, PyRef<'_, Track>>>>,
    ) -> PyResult<Self> {
        let paths: Vec<inbetween::Track> = paths.iter().map(|t| t.inner.clone()).collect();
        let dim = paths.iter().map(|t| t.dim()).max().unwrap_or(1);
        let profs: Vec<Profile> = profiles
            .try_iter()?
            .map(|p| profile_of(&p?))
            .collect::<PyResult<_>>()?;
        let col = |name: &str| -> PyResult<Option<Vec<f64>>> {
            match agents.get_item(name) {
                Ok(v) => {
                    let a: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(&v)?.extract()?;
                    Ok(Some(a.as_array().to_vec()))
                }
                Err(_) => Ok(None),
            }
        };
        let need = |name: &str| -> PyResult<Vec<f64>> {
            col(name)?.ok_or_else(|| value_error(format!("agents: no '{name}' field")))
        };
        let (path, profile, start, duration) = (
            need("path")?,
            need("profile")?,
            need("start")?,
            need("duration")?,
        );
        let n = path.len();
        let lp = col("loop")?.unwrap_or_else(|| vec![0.0; n]);
        let offset = col("offset")?.unwrap_or_else(|| vec![0.0; n]);
        let kind = col("particle")?.unwrap_or_else(|| vec![-1.0; n]);
        for (name, c) in [
            ("profile", &profile),
            ("start", &start),
            ("duration", &duration),
            ("loop", &lp),
            ("offset", &offset),
            ("particle", &kind),
        ] {
            if c.len() != n {
                return Err(value_error(format!(
                    "agents: '{name}' has {} entries, 'path' {n}",
                    c.len()
                )));
            }
        }
        let agents: Vec<Agent> = (0..n)
            .map(|i| {
                let idx = |x: f64, what: &str| {
                    index_of(x).ok_or_else(|| {
                        value_error(format!("agent {i}: {what} {x} is not an index"))
                    })
                };
                Ok(Agent {
                    path: idx(path[i], "path")?,
                    profile: idx(profile[i], "profile")?,
                    start: start[i],
                    duration: duration[i],
                    offset: offset[i],
                    loop_mode: match lp[i] {
                        0.0 => LoopMode::Once,
                        1.0 => LoopMode::Loop,
                        2.0 => LoopMode::PingPong,
                        x => {
                            return Err(value_error(format!(
                                "agent {i}: loop {x} is not 0 (once), 1 (repeat) or 2 (ping-pong)"
                            )));
                        }
                    },
                })
            })
            .collect::<PyResult<_>>()?;
        let crowd = py
            .detach(|| {
                let c = inbetween::crowd::Crowd::new(paths, profs, agents)?;
                match up {
                    Some(u) => c.with_up(glam::DVec3::from_array(u)),
                    None => Ok(c),
                }
            })
            .map_err(py_err)?;
        // particle groups: attributes by name (one size a name), each
        // agent's group from its `particle` field (-1: a walker)
        let groups_in = particles.unwrap_or_default();
        let mut attributes: Vec<inbetween::crowd_file::Attribute> = vec![];
        for g in &groups_in {
            let mut names: Vec<&String> = g.keys().collect();
            names.sort();
            for name in names {
                let d = g[name].inner.dim();
                match attributes.iter().find(|a| &a.name == name) {
                    Some(a) if a.dim != d => {
                        return Err(value_error(format!(
                            "particles: attribute '{name}' has {d} components in one group, {} in another",
                            a.dim
                        )));
                    }
                    Some(_) => {}
                    None => attributes.push(inbetween::crowd_file::Attribute {
                        name: name.clone(),
                        dim: d,
                    }),
                }
            }
        }
        let groups: Vec<Vec<Option<inbetween::Track>>> = groups_in
            .iter()
            .map(|g| {
                attributes
                    .iter()
                    .map(|a| g.get(&a.name).map(|t| t.inner.clone()))
                    .collect()
            })
            .collect();
        let mut group = vec![None; kind.len()];
        for (i, &k) in kind.iter().enumerate() {
            if k == -1.0 {
                continue;
            }
            if !(k >= 0.0 && k.fract() == 0.0 && (k as usize) < groups.len()) {
                return Err(value_error(format!(
                    "agent {i}: particle {k} is not -1 (a walker) or a group of the {} in particles",
                    groups.len()
                )));
            }
            if lp[i] != 0.0 {
                return Err(value_error(format!(
                    "agent {i}: particles live once: loop must be 0"
                )));
            }
            group[i] = Some(k as u32);
        }
        let cf = inbetween::crowd_file::CrowdFile {
            paths: (0..crowd.paths().len())
                .map(|i| format!("path{i}"))
                .collect(),
            profiles: (0..crowd.profiles().len())
                .map(|i| format!("profile{i}"))
                .collect(),
            attributes,
            group,
            groups,
            crowd,
        };
        Self::with_device(py, cf, device, dim)
    }

    /// A crowd file (JSON, `"version": 1`: paths inline or referenced,
    /// profiles, agents and seeded emitters; see the README's "Crowd
    /// files"). References are read from the file's folder only unless
    /// `allow_outside_folder`. Raises `ValueError` at the line and column
    /// of what is wrong, `OSError` when a file cannot be read.
    #[staticmethod]
    #[pyo3(signature = (path, device = None, allow_outside_folder = false))]
    fn from_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        device: Option<&Bound<'_, PyAny>>,
        allow_outside_folder: bool,
    ) -> PyResult<Self> {
        let cf = py
            .detach(|| inbetween::crowd_file::load(&path, allow_outside_folder))
            .map_err(py_err)?;
        let dim = cf.crowd.paths().iter().map(|t| t.dim()).max().unwrap_or(1);
        Self::with_device(py, cf, device, dim)
    }

    /// Number of agents.
    fn __len__(&self) -> usize {
        self.cf.crowd.agents().len()
    }

    /// Pickles by the crowd's description (paths by their keys, profiles,
    /// agents, up, table size, Newton steps, particle attributes), not by
    /// its tables or GPU buffers: `pickle.loads` builds the same crowd on
    /// the CPU, whose frames equal this one's CPU frames bit for bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let cf = &self.cf;
        let c = &cf.crowd;
        let paths: Vec<Track> = c
            .paths()
            .iter()
            .map(|t| Track { inner: t.clone() })
            .collect();
        let profiles: Vec<(u8, Vec<f64>)> = c
            .profiles()
            .iter()
            .map(|p| match p {
                Profile::Constant => (0, vec![]),
                Profile::EaseInOutSine => (1, vec![]),
                Profile::Ease { ease_in, ease_out } => (2, vec![*ease_in, *ease_out]),
                Profile::Table(pts) => (3, pts.iter().flat_map(|&(a, b)| [a, b]).collect()),
            })
            .collect();
        let mut rows = Vec::with_capacity(c.agents().len() * 7);
        for (a, g) in c.agents().iter().zip(&cf.group) {
            rows.extend([
                a.path as f64,
                a.profile as f64,
                a.start,
                a.duration,
                match a.loop_mode {
                    LoopMode::Once => 0.0,
                    LoopMode::Loop => 1.0,
                    LoopMode::PingPong => 2.0,
                },
                a.offset,
                g.map_or(-1.0, |g| g as f64),
            ]);
        }
        let agents = Array2::from_shape_vec((c.agents().len(), 7), rows)
            .map_err(|e| value_error(e.to_string()))?
            .into_pyarray(py);
        let attributes: Vec<(String, usize)> = cf
            .attributes
            .iter()
            .map(|a| (a.name.clone(), a.dim))
            .collect();
        let groups: Vec<Vec<Option<Track>>> = cf
            .groups
            .iter()
            .map(|g| {
                g.iter()
                    .map(|t| t.as_ref().map(|t| Track { inner: t.clone() }))
                    .collect()
            })
            .collect();
        let names = (cf.paths.clone(), cf.profiles.clone());
        let f = py.import("inbetween")?.getattr("_crowd_from_state")?;
        let options = (c.up().to_array(), c.table_size(), c.newton());
        let args = (paths, profiles, agents, options, attributes, groups, names);
        (f, args).into_pyobject(py).map(|o| o.into_any())
    }

    /// Agents `start .. stop` as a crowd of their own (the same paths,
    /// profiles and particle attributes; uploaded to `device` as the
    /// constructor's), for evaluating a crowd in chunks of agents.
    #[pyo3(signature = (start, stop, device = None))]
    fn _agents(
        &self,
        py: Python<'_>,
        start: usize,
        stop: usize,
        device: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cf = &self.cf;
        let n = cf.crowd.agents().len();
        if start > stop || stop > n {
            return Err(value_error(format!("agents {start}..{stop} of {n}")));
        }
        let c = &cf.crowd;
        let crowd = py
            .detach(|| {
                inbetween::crowd::Crowd::with_options(
                    c.paths().to_vec(),
                    c.profiles().to_vec(),
                    c.agents()[start..stop].to_vec(),
                    c.table_size(),
                    c.newton(),
                )?
                .with_up(c.up())
            })
            .map_err(py_err)?;
        let sub = inbetween::crowd_file::CrowdFile {
            crowd,
            paths: cf.paths.clone(),
            profiles: cf.profiles.clone(),
            attributes: cf.attributes.clone(),
            group: cf.group[start..stop].to_vec(),
            groups: cf.groups.clone(),
        };
        Self::with_device(py, sub, device, self.dim)
    }

    /// Every agent at `time` (seconds): `(positions, headings)`, float32
    /// arrays `(n_agents, dim)`, headings unit tangents (zero where the
    /// path has none), on the GPU when the crowd was made with one.
    fn frame<'py>(&mut self, py: Python<'py>, time: f64) -> PyResult<Py<PyAny>> {
        let s = self.sample(py, time)?;
        let dim = self.dim;
        let n = s.values.len();
        let v: Vec<f32> = s.values.iter().flat_map(|x| x[..dim].to_vec()).collect();
        let d: Vec<f32> = s.derivs.iter().flat_map(|x| x[..dim].to_vec()).collect();
        shaped(py, v, d, n, dim, dim, false, true)
    }

    /// Every agent at every one of `times`, as the structured array that
    /// `inbetween crowd FILE --format npy` writes: one row per (frame,
    /// agent), frame-major, fields `frame`, `t`, `agent` (float64), then
    /// `position.x …`, `heading.x …`, each particle attribute (`size`,
    /// `color.x …`) and, with particles, `alive` (float32; NaN where a
    /// particle is not alive). All rows in memory: `len(times) × len(self)`.
    fn frames<'py>(&mut self, py: Python<'py>, times: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let times: PyArrayLike1<'_, f64, AllowTypeChange> = contiguous(times)?.extract()?;
        let times = times.as_array().to_vec();
        let n = self.cf.crowd.agents().len();
        let rows = times
            .len()
            .checked_mul(n)
            .ok_or_else(|| value_error("too many rows"))?;
        let dim = self.dim;
        let xyzw = ["x", "y", "z", "w"];
        let mut names: Vec<String> = ["frame", "t", "agent"].map(String::from).to_vec();
        for what in ["position", "heading"] {
            names.extend(xyzw[..dim].iter().map(|c| format!("{what}.{c}")));
        }
        for a in &self.cf.attributes {
            if a.dim == 1 {
                names.push(a.name.clone());
            } else {
                names.extend(xyzw[..a.dim].iter().map(|c| format!("{}.{c}", a.name)));
            }
        }
        let particles = self.cf.has_particles();
        if particles {
            names.push("alive".into());
        }
        let try_col = |what: &str| inbetween::error::try_vec::<f32>(rows, what).map_err(py_err);
        let mut wide: Vec<Vec<f64>> = vec![];
        for what in ["frame", "t", "agent"] {
            wide.push(inbetween::error::try_vec(rows, what).map_err(py_err)?);
        }
        let mut narrow: Vec<Vec<f32>> = vec![];
        for name in &names[3..] {
            narrow.push(try_col(name)?);
        }
        for (f, &t) in times.iter().enumerate() {
            let (s, life) = self.sample_particles(py, t)?;
            for i in 0..n {
                wide[0].push(f as f64);
                wide[1].push(t);
                wide[2].push(i as f64);
                let alive = life.alive[i];
                let nan = |x: f32| if alive { x } else { f32::NAN };
                let mut k = 0;
                for c in 0..dim {
                    narrow[k].push(nan(s.values[i][c]));
                    narrow[k + dim].push(nan(s.derivs[i][c]));
                    k += 1;
                }
                k += dim;
                for &x in &life.values[i * life.width..(i + 1) * life.width] {
                    narrow[k].push(x);
                    k += 1;
                }
                if particles {
                    narrow[k].push(if alive { 1.0 } else { 0.0 });
                }
            }
        }
        let np = py.import("numpy")?;
        let dtype: Vec<(String, &str)> = names
            .iter()
            .enumerate()
            .map(|(j, n)| (n.clone(), if j < 3 { "<f8" } else { "<f4" }))
            .collect();
        let out = np.call_method1("empty", (rows, dtype))?;
        for (name, col) in names.iter().zip(wide) {
            out.set_item(name, numpy::PyArray1::from_vec(py, col))?;
        }
        for (name, col) in names[3..].iter().zip(narrow) {
            out.set_item(name, numpy::PyArray1::from_vec(py, col))?;
        }
        Ok(out.unbind())
    }
}

impl Crowd {
    /// Every agent at `time` and the particles: on the GPU, in the same
    /// dispatch, when the crowd has one; else the f32 mirror and the
    /// particles on the host in f64.
    fn sample_particles(
        &mut self,
        py: Python<'_>,
        time: f64,
    ) -> PyResult<(inbetween::Samples, inbetween::crowd_file::Particles)> {
        if let Some((g, up)) = &mut self.gpu {
            let g = g.clone();
            g.crowd_frame_readback(up, time).map_err(py_err)?;
            let (s, p) = g.read_frame_particles(up).map_err(py_err)?;
            return Ok((s, p.unwrap_or_else(|| self.cf.particles_at(time))));
        }
        let s = self.sample(py, time)?;
        Ok((s, self.cf.particles_at(time)))
    }

    /// Every agent at `time`, on the GPU when the crowd has one.
    fn sample(&mut self, py: Python<'_>, time: f64) -> PyResult<inbetween::Samples> {
        match &mut self.gpu {
            Some((g, up)) => {
                let (g, up) = (g.clone(), up);
                g.crowd_frame_readback(up, time).map_err(py_err)?;
                g.read_frame(up).map_err(py_err)
            }
            None => {
                let c = &self.cf.crowd;
                py.detach(|| c.eval_cpu_threads(time, inbetween::cpu::fast::Threads::All))
                    .map_err(py_err)
            }
        }
    }

    /// The crowd, uploaded to the GPU where `device` says so.
    fn with_device(
        py: Python<'_>,
        cf: inbetween::crowd_file::CrowdFile,
        device: Option<&Bound<'_, PyAny>>,
        dim: usize,
    ) -> PyResult<Self> {
        let gpu = match device {
            Some(d) => pick_device(d)?,
            None => None,
        };
        let gpu = match gpu {
            Some(g) => {
                let up = py.detach(|| g.upload_crowd_file(&cf)).map_err(py_err)?;
                Some((g, up))
            }
            None => None,
        };
        Ok(Self { cf, gpu, dim })
    }
}

/// Every channel and rotation channel of a JSON keyframe file, by name.
#[pyfunction]
fn load_json<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let doc = py.detach(|| inbetween::json::load(&path)).map_err(py_err)?;
    let d = PyDict::new(py);
    for t in doc.clip.channels() {
        d.set_item(t.name(), Track { inner: t.clone() })?;
    }
    for r in &doc.rotations {
        d.set_item(r.name(), Rotation { inner: r.clone() })?;
    }
    Ok(d)
}

/// Bakes a JSON keyframe file into a glTF animation at `output` (`.glb`
/// or `.gltf`), as `inbetween bake` does, and returns its report: one dict
/// per channel (`channel`, `node`, `path`, `sampler`, `keys`, `exact`,
/// `resampled`, `measured_error`, `note`). `target`: "generic" (CUBICSPLINE
/// keys, as the specification plays them) or "blender" (LINEAR keys placed
/// so that Blender's importer, which drops CUBICSPLINE tangents and
/// interpolates quaternions component-wise, plays them within
/// `max_error`). `profile`: a name or `(τ, s)` points re-timing the
/// translations.
#[pyfunction]
#[pyo3(signature = (path, output, max_error = 1e-4, rate = None, profile = None, name = "animation", target = "generic"))]
#[allow(clippy::too_many_arguments)]
fn bake_gltf<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    output: std::path::PathBuf,
    max_error: f64,
    rate: Option<f64>,
    profile: Option<Bound<'py, PyAny>>,
    name: &str,
    target: &str,
) -> PyResult<Bound<'py, PyList>> {
    use inbetween::gltf::{ExportOptions, ExportTarget, GltfExport};
    let target = match target {
        "generic" => ExportTarget::Generic,
        "blender" => ExportTarget::Blender,
        other => {
            return Err(value_error(format!(
                "target '{other}': expected 'generic' or 'blender'"
            )));
        }
    };
    let glb = match output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
    {
        Some(e) if e == "glb" => true,
        Some(e) if e == "gltf" => false,
        _ => {
            return Err(value_error(format!(
                "output {}: a .glb or .gltf file",
                output.display()
            )));
        }
    };
    let options = ExportOptions {
        max_error,
        rate,
        profile: profile.as_ref().map(profile_of).transpose()?,
        name: name.to_owned(),
        target,
    };
    let export = py
        .detach(|| {
            let doc = inbetween::json::load(&path)?;
            let export = GltfExport::from_document(&doc, &options)?;
            let bytes = if glb {
                export.to_glb()?
            } else {
                export.to_gltf()?
            };
            std::fs::write(&output, bytes).map_err(|e| inbetween::Error::io(&output, e))?;
            Ok::<_, inbetween::Error>(export)
        })
        .map_err(py_err)?;
    let list = PyList::empty(py);
    for r in &export.report {
        let d = PyDict::new(py);
        d.set_item("channel", &r.channel)?;
        d.set_item("node", &r.node)?;
        d.set_item("path", r.path.name())?;
        d.set_item("sampler", r.sampler)?;
        d.set_item("keys", r.keys)?;
        d.set_item("exact", r.exact)?;
        d.set_item("resampled", r.resampled)?;
        d.set_item("measured_error", r.measured_error)?;
        d.set_item("note", r.note.as_deref())?;
        list.append(d)?;
    }
    Ok(list)
}

/// The channels of one animation of a glTF file (`.gltf`, `.glb`), by
/// name: `node/translation` and `node/scale` as `Track`s, `node/rotation`
/// as `Rotation`s, `node/weights` as a list of `Track`s of up to four
/// weights each. `animation`: a name or index (needed when the file has
/// several). What was not imported, and what the specification forbids
/// but was read, come as `UserWarning`s; `strict=True` refuses the latter.
#[pyfunction]
#[pyo3(signature = (path, animation = None, normalize = false, strict = false))]
fn load_gltf<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    animation: Option<&str>,
    normalize: bool,
    strict: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use inbetween::gltf::{ChannelTracks, GltfOptions};
    let opts = GltfOptions {
        normalize_rotations: normalize,
        strict,
        ..Default::default()
    };
    let f = py
        .detach(|| inbetween::gltf::load(&path, opts))
        .map_err(py_err)?;
    // what was not imported, and what the specification forbids but was
    // read anyway, as Python warnings
    let warn = py.import("warnings")?;
    for (what, list) in [
        ("not imported", &f.unsupported),
        (
            "read although the glTF specification forbids it (strict=True refuses it)",
            &f.notices,
        ),
    ] {
        for item in list {
            warn.call_method1("warn", (format!("{}: {what}: {item}", path.display()),))?;
        }
    }
    let anim = match animation {
        Some(a) => f
            .animation(a)
            .ok_or_else(|| value_error(format!("{}: no animation '{a}'", path.display())))?,
        None if f.animations.len() == 1 => &f.animations[0],
        None => {
            return Err(value_error(format!(
                "{}: {} animations; name one with animation=",
                path.display(),
                f.animations.len()
            )));
        }
    };
    let d = PyDict::new(py);
    for c in &anim.channels {
        match &c.tracks {
            ChannelTracks::Vector(t) => d.set_item(c.name(), Track { inner: t.clone() })?,
            ChannelTracks::Rotation(r) => d.set_item(c.name(), Rotation { inner: r.clone() })?,
            ChannelTracks::Weights { tracks, .. } => {
                let list: Vec<Track> = tracks.iter().map(|t| Track { inner: t.clone() }).collect();
                d.set_item(c.name(), list)?
            }
        }
    }
    Ok(d)
}

/// NumPy arrays in and out for keyframe interpolation on the CPU and the GPU.
/// Numbers a key of a pickled track: t, value (4), dim, in-tangent
/// components and value (1 + 4), out-tangent (1 + 4), tension, continuity,
/// bias.
const TRACK_STATE: usize = 19;
/// Numbers a key of a pickled rotation: t, quaternion (xyzw), whether it
/// has tangents, in and out tangents (4 + 4), tension, continuity, bias.
const ROTATION_STATE: usize = 17;

/// A pickled state's rows of `width` numbers each, flattened, or the
/// ValueError that names what they should be.
fn state_rows(
    a: &PyArrayLike2<'_, f64, AllowTypeChange>,
    width: usize,
    what: &str,
    each: &str,
) -> PyResult<Vec<f64>> {
    let a = a.as_array();
    if a.ncols() != width {
        return Err(value_error(format!(
            "a pickled {what} has {} numbers {each}, not {width}",
            a.ncols()
        )));
    }
    Ok(a.iter().copied().collect())
}

/// The state of a pickled track's key row `r` as a key.
fn track_key(r: &[f64]) -> PyResult<Key> {
    let dim_of = |x: f64| -> PyResult<usize> {
        if x.fract() == 0.0 && (0.0..=4.0).contains(&x) {
            Ok(x as usize)
        } else {
            Err(value_error(format!("a pickled key's dimension {x}")))
        }
    };
    let v4 = |s: &[f64]| DVec4::new(s[0], s[1], s[2], s[3]);
    let side = |d: usize, s: &[f64]| (d > 0).then(|| (v4(s), d));
    let mut k = Key::from_dvec4(r[0], v4(&r[1..5]), dim_of(r[5])?);
    k.tin = side(dim_of(r[6])?, &r[7..11]);
    k.tout = side(dim_of(r[11])?, &r[12..16]);
    Ok(k.with_tcb(r[16], r[17], r[18]))
}

/// Rebuilds a track pickled by `Track.__reduce__` (not API).
#[pyfunction]
fn _track_from_state(
    py: Python<'_>,
    name: &str,
    interpolation: &str,
    tension: f64,
    extrapolation: &str,
    keys: PyArrayLike2<'_, f64, AllowTypeChange>,
) -> PyResult<Track> {
    let rows = state_rows(&keys, TRACK_STATE, "track", "a key")?;
    let keys = rows
        .chunks(TRACK_STATE)
        .map(track_key)
        .collect::<PyResult<Vec<Key>>>()?;
    let interp = interpolation_of(interpolation, Some(tension))?;
    let extr = extrapolation_of(extrapolation)?;
    let t = py
        .detach(|| inbetween::Track::new(name, keys, interp))
        .map_err(py_err)?;
    Ok(Track {
        inner: t.with_extrapolation(extr),
    })
}

/// Rebuilds a crowd pickled by `Crowd.__reduce__` (not API), on the CPU:
/// paths, profiles as (kind, numbers), agents `(n, 7)` (path, profile,
/// start, duration, loop, offset, particle group or -1), (up, table size,
/// Newton steps), attributes (name, dim), each particle group's tracks,
/// (path names, profile names).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn _crowd_from_state(
    py: Python<'_>,
    paths: Vec<PyRef<'_, Track>>,
    profiles: Vec<(u8, Vec<f64>)>,
    agents: PyArrayLike2<'_, f64, AllowTypeChange>,
    options: ([f64; 3], usize, u32),
    attributes: Vec<(String, usize)>,
    groups: Vec<Vec<Option<PyRef<'_, Track>>>>,
    names: (Vec<String>, Vec<String>),
) -> PyResult<Crowd> {
    let paths: Vec<inbetween::Track> = paths.iter().map(|t| t.inner.clone()).collect();
    let dim = paths.iter().map(|t| t.dim()).max().unwrap_or(1);
    let profiles: Vec<Profile> = profiles
        .into_iter()
        .map(|(kind, v)| match (kind, v.as_slice()) {
            (0, []) => Ok(Profile::Constant),
            (1, []) => Ok(Profile::EaseInOutSine),
            (2, [a, b]) => Ok(Profile::Ease {
                ease_in: *a,
                ease_out: *b,
            }),
            (3, pts) if pts.len() % 2 == 0 => Ok(Profile::Table(
                pts.chunks(2).map(|p| (p[0], p[1])).collect(),
            )),
            _ => Err(value_error(format!("a pickled profile of kind {kind}"))),
        })
        .collect::<PyResult<_>>()?;
    let rows = state_rows(&agents, 7, "crowd", "an agent")?;
    let mut list = vec![];
    let mut group = vec![];
    for r in rows.chunks(7) {
        let idx = |x: f64| -> PyResult<u32> {
            index_of(x).ok_or_else(|| value_error(format!("a pickled agent's index {x}")))
        };
        list.push(Agent {
            path: idx(r[0])?,
            profile: idx(r[1])?,
            start: r[2],
            duration: r[3],
            loop_mode: match r[4] {
                0.0 => LoopMode::Once,
                1.0 => LoopMode::Loop,
                _ => LoopMode::PingPong,
            },
            offset: r[5],
        });
        group.push(if r[6] < 0.0 { None } else { Some(idx(r[6])?) });
    }
    let (up, table, newton) = options;
    let crowd = py
        .detach(|| {
            inbetween::crowd::Crowd::with_options(paths, profiles, list, table, newton)?
                .with_up(glam::DVec3::from_array(up))
        })
        .map_err(py_err)?;
    let cf = inbetween::crowd_file::CrowdFile {
        crowd,
        paths: names.0,
        profiles: names.1,
        attributes: attributes
            .into_iter()
            .map(|(name, dim)| inbetween::crowd_file::Attribute { name, dim })
            .collect(),
        group,
        groups: groups
            .into_iter()
            .map(|g| g.into_iter().map(|t| t.map(|t| t.inner.clone())).collect())
            .collect(),
    };
    Ok(Crowd { cf, gpu: None, dim })
}

/// Rebuilds a rotation pickled by `Rotation.__reduce__` (not API).
#[pyfunction]
fn _rotation_from_state(
    name: &str,
    interpolation: &str,
    extrapolation: &str,
    keys: PyArrayLike2<'_, f64, AllowTypeChange>,
) -> PyResult<Rotation> {
    let rows = state_rows(&keys, ROTATION_STATE, "rotation", "a key")?;
    let keys: Vec<RotationKey> = rows
        .chunks(ROTATION_STATE)
        .map(|r| {
            let k = RotationKey::new(r[0], DQuat::from_xyzw(r[1], r[2], r[3], r[4]))
                .with_tcb(r[14], r[15], r[16]);
            if r[5] != 0.0 {
                k.with_tangents(DVec4::from_slice(&r[6..10]), DVec4::from_slice(&r[10..14]))
            } else {
                k
            }
        })
        .collect();
    let interp = rotation_interpolation_of(interpolation)?;
    let extr = extrapolation_of(extrapolation)?;
    let r = RotationTrack::from_compiled_keys(name, keys, interp)
        .and_then(|r| r.with_extrapolation(extr))
        .map_err(py_err)?;
    Ok(Rotation { inner: r })
}

#[pymodule]
#[pyo3(name = "_inbetween")]
fn inbetween_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Track>()?;
    m.add_class::<Rotation>()?;
    m.add_class::<Gpu>()?;
    m.add_class::<Crowd>()?;
    m.add_class::<Batch>()?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(grid, m)?)?;
    m.add_function(wrap_pyfunction!(_time_grid, m)?)?;
    m.add_function(wrap_pyfunction!(arc_length, m)?)?;
    m.add_function(wrap_pyfunction!(cubic_lengths, m)?)?;
    m.add_function(wrap_pyfunction!(sample, m)?)?;
    m.add_function(wrap_pyfunction!(load_json, m)?)?;
    m.add_function(wrap_pyfunction!(load_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(bake_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(_track_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_rotation_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_crowd_from_state, m)?)?;
    m.add("GpuError", m.py().get_type::<GpuError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
