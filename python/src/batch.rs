//! Batches and grids: many channels at many times in one call.

use crate::convert::{Count, contiguous, py_err, value_error};
use crate::gpu::pick_device;
use crate::tracks::{Rotation, Track};
use inbetween::bake::{BakeChannel, Baker};
use inbetween::rotation::RotationTrack;
use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray3, PyArrayLike1, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// A track or a rotation, as the calls take them.
pub(crate) enum Channel {
    Track(inbetween::Track),
    Rotation(RotationTrack),
}

pub(crate) fn channels_of(tracks: &Bound<'_, PyAny>) -> PyResult<Vec<Channel>> {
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
pub(crate) fn bake<'py>(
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
        contiguous(times, "times", Some(1))?.extract()?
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
    // (no device: "auto", as documented: a CPU-type adapter is passed
    // over for the CPU, with its warning)
    let gpu = match device {
        Some(d) => pick_device(d)?,
        None => pick_device(pyo3::types::PyString::new(py, "auto").as_any())?,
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

pub(crate) fn threads_of(threads: &str) -> PyResult<inbetween::cpu::fast::Threads> {
    match threads {
        "all" => Ok(inbetween::cpu::fast::Threads::All),
        "one" => Ok(inbetween::cpu::fast::Threads::One),
        o => Err(value_error(format!("threads '{o}': 'all' or 'one'"))),
    }
}

/// Tracks packed once for the CPU fast path (f32 power-basis segments):
/// bake the same tracks again and again without packing them each time.
#[pyclass(module = "inbetween", frozen)]
pub(crate) struct Batch {
    pub(crate) fast: inbetween::cpu::fast::FastBatch,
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
        samples: Count,
        threads: &str,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let samples = samples.0;
        let th = threads_of(threads)?;
        let n = self.fast.len();
        let out = match out {
            Some(o) => {
                let o = o.cast_into::<PyArray3<f32>>().map_err(|e| {
                    let o = e.into_inner();
                    let what = o
                        .getattr("dtype")
                        .and_then(|d| {
                            d.str().map(|s| {
                                format!(
                                    "a {s} array with {} dimensions",
                                    o.getattr("ndim").map(|n| n.to_string()).unwrap_or_default()
                                )
                            })
                        })
                        .unwrap_or_else(|_| o.get_type().to_string());
                    value_error(format!(
                        "out: {what}; expected a C-contiguous float32 array ({n}, {samples}, 4)"
                    ))
                })?;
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
pub(crate) fn grid<'py>(
    py: Python<'py>,
    tracks: Vec<PyRef<'py, Track>>,
    samples: Count,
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
pub(crate) fn _time_grid(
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
