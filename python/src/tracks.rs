//! Tracks and rotations: one channel's keys, compiled once, evaluated at
//! many times.

use crate::convert::{contiguous, py_err, rows, shaped, times_of, value_error};
use glam::{DQuat, DVec4};
use inbetween::Key;
use inbetween::rotation::{RotationKey, RotationTrack};
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;

/// Numbers a key of a pickled track: t, value (4), dim, in-tangent
/// components and value (1 + 4), out-tangent (1 + 4), tension, continuity,
/// bias.
pub(crate) const TRACK_STATE: usize = 19;
/// Numbers a key of a pickled rotation: t, quaternion (xyzw), whether it
/// has tangents, in and out tangents (4 + 4), tension, continuity, bias.
pub(crate) const ROTATION_STATE: usize = 17;

/// `interpolation` by name (with cardinal's `tension`), or the ValueError.
pub(crate) fn interpolation_of(
    name: &str,
    tension: Option<f64>,
) -> PyResult<inbetween::Interpolation> {
    inbetween::json::interpolation_from_name(name, tension)
        .ok_or_else(|| value_error(format!("interpolation '{name}' is not known")))
}

/// A rotation interpolation by name, or the ValueError.
pub(crate) fn rotation_interpolation_of(name: &str) -> PyResult<inbetween::RotationInterpolation> {
    inbetween::json::rotation_from_name(name)
        .ok_or_else(|| value_error(format!("interpolation '{name}' is not known")))
}

/// An extrapolation by name, or the ValueError.
pub(crate) fn extrapolation_of(name: &str) -> PyResult<inbetween::Extrapolation> {
    inbetween::json::extrapolation_from_name(name)
        .ok_or_else(|| value_error(format!("extrapolation '{name}' is not known")))
}

/// A value channel: keys and an interpolant, compiled once.
#[pyclass(module = "inbetween", frozen)]
#[derive(Clone)]
pub(crate) struct Track {
    pub(crate) inner: inbetween::Track,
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
        let times: PyArrayLike1<'_, f64, AllowTypeChange> =
            contiguous(times, "times", Some(1))?.extract()?;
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
            let tcb: PyArrayLike2<'_, f64, AllowTypeChange> =
                contiguous(tcb, "tcb", Some(2))?.extract()?;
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
            let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> =
                contiguous(tg, "tangents", None)?.extract()?;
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
pub(crate) fn evaluate(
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
    // a value past f64 (a global polynomial of many keys overflows between
    // them; a linear extrapolation far out) is said, not returned as NaN
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        let i = k / dim.max(1);
        return Err(value_error(format!(
            "at time {i} ({}) the value is not finite in f64 ({}); a global polynomial of many keys is not representable there: barycentric interpolation evaluates it stably, piecewise interpolants are bounded",
            ts[i], v[k]
        )));
    }
    shaped(py, v, d, ts.len(), dim, ddim, scalar, derivative)
}

/// A rotation channel: unit quaternion keys `[x, y, z, w]`.
#[pyclass(module = "inbetween", frozen)]
#[derive(Clone)]
pub(crate) struct Rotation {
    pub(crate) inner: RotationTrack,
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
        let times: PyArrayLike1<'_, f64, AllowTypeChange> =
            contiguous(times, "times", Some(1))?.extract()?;
        let times = times.as_array();
        let q: PyArrayLike2<'_, f64, AllowTypeChange> =
            contiguous(quaternions, "quaternions", Some(2))?.extract()?;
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
                    contiguous(t, "tangents", Some(3))?.extract()?;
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
