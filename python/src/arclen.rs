//! Arc length and velocity control: lengths of tracks and cubics, samples
//! at constant speed or a profile.

use crate::convert::{Count, contiguous, py_err, shaped, value_error};
use crate::gpu::pick_device;
use crate::tracks::Track;
use inbetween::segment::CubicSegment;
use inbetween::{Error, Profile};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1};
use pyo3::prelude::*;

/// The arc length of `track` between `start` and `end` (default: its key
/// range), to within `accuracy` (absolute), by adaptive Gauss-Legendre
/// quadrature in f64.
#[pyfunction]
#[pyo3(signature = (track, accuracy = 1e-9, start = None, end = None))]
pub(crate) fn arc_length(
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
    let length = py.detach(|| inbetween::arclen::length_between(&t, a, b, accuracy));
    if !length.is_finite() {
        return Err(value_error(format!(
            "track '{}': its length is not finite in f64 ({length}): its values (extent {:e}) square past f64; scale the track down",
            t.name(),
            t.extent()
        )));
    }
    Ok(length)
}

/// The arc length of each cubic Bezier curve of `points` (shape `(n, 4,
/// d)`, `d` from 1 to 4: each curve's four control points), to within
/// `accuracy` (absolute) each, as `(n,)` float64: many curves four to a
/// register (`arclen::lengths`).
#[pyfunction]
#[pyo3(signature = (points, accuracy = 1e-9))]
pub(crate) fn cubic_lengths<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    accuracy: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    if !(accuracy.is_finite() && accuracy > 0.0) {
        return Err(value_error(format!(
            "accuracy {accuracy}: expected a finite number > 0"
        )));
    }
    let a: numpy::PyArrayLikeDyn<'_, f64, AllowTypeChange> =
        contiguous(points, "points", Some(3))?.extract()?;
    let a = a.as_array();
    // the speed's square of points past 1e150 overflows f64, and NaN
    // points have no length: said, not returned as NaN
    if let Some((k, x)) = a
        .iter()
        .enumerate()
        .find(|(_, x)| x.is_nan() || x.abs() > 1e150)
    {
        return Err(value_error(format!(
            "points: number {k} is {x}; control points are finite and at most 1e150 in magnitude (their speed squared must fit f64)"
        )));
    }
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
pub(crate) fn profile_of(p: &Bound<'_, PyAny>) -> PyResult<Profile> {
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
/// `derivative=True`, also the velocity per unit of τ. `table="auto"`:
/// the count of `table_intervals(track, newton, table_tolerance)`.
#[pyfunction]
#[pyo3(signature = (track, frames, profile = None, table = None, newton = 1, derivative = false, device = None, table_tolerance = 1e-6))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample<'py>(
    py: Python<'py>,
    track: PyRef<'py, Track>,
    frames: Count,
    profile: Option<&Bound<'py, PyAny>>,
    table: Option<&Bound<'py, PyAny>>,
    newton: u32,
    derivative: bool,
    device: Option<&Bound<'py, PyAny>>,
    table_tolerance: f64,
) -> PyResult<Py<PyAny>> {
    let frames = frames.0;
    let auto = match table {
        Some(t) => t.extract::<String>().ok().filter(|s| s == "auto").is_some(),
        None => false,
    };
    let table = match table {
        None => 1024,
        Some(_) if auto => {
            if newton > 255 {
                return Err(value_error(format!("newton {newton} (0 to 255)")));
            }
            auto_choice(&track.inner, newton, table_tolerance, 4096)?.0
        }
        Some(t) => t
            .extract::<Count>()
            .map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "argument 'table': expected a whole number of intervals or \"auto\", got {}",
                    t.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?
            .0,
    };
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
    // (the GPU's tables are a grid of table + 1 samples of the track)
    let most = inbetween::packed::batch::MAX_GRID_SAMPLES - 1;
    if gpu.is_some() && table > most {
        return Err(value_error(format!(
            "table {table}: the GPU's tables hold at most {most} intervals; use fewer, or device='cpu'"
        )));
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

fn auto_choice(
    track: &inbetween::Track,
    newton: u32,
    tolerance: f64,
    cap: usize,
) -> PyResult<(usize, f64, bool)> {
    let rule = inbetween::arclen::AutoTable {
        tolerance,
        cap,
        ..Default::default()
    };
    let most = inbetween::packed::batch::MAX_GRID_SAMPLES - 1;
    if cap > most {
        return Err(value_error(format!("cap {cap}: at most {most}")));
    }
    let c = inbetween::arclen::auto_intervals(track, newton as usize, rule).map_err(py_err)?;
    Ok((c.intervals, c.error, c.capped))
}

/// The fewest arc-length table intervals (8, 16, … `cap`) with which
/// `sample` (and a crowd's agents) land within `tolerance` of the track's
/// length of the exact constant-speed point with `newton` Newton steps,
/// measured on the track: `(intervals, error, capped)`, the error the
/// largest measured with that table, `capped` whether the cap came first.
#[pyfunction]
#[pyo3(signature = (track, newton = 1, tolerance = 1e-6, cap = 4096))]
pub(crate) fn table_intervals(
    py: Python<'_>,
    track: PyRef<'_, Track>,
    newton: u32,
    tolerance: f64,
    cap: usize,
) -> PyResult<(usize, f64, bool)> {
    if newton > 255 {
        return Err(value_error(format!("newton {newton} (0 to 255)")));
    }
    let t = track.inner.clone();
    py.detach(|| auto_choice(&t, newton, tolerance, cap))
}
