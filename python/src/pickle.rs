//! Pickling: the state rows that `__reduce__` writes and the rebuilders
//! that read them back (not API).

use crate::convert::{index_of, py_err, value_error};
use crate::crowd::Crowd;
use crate::tracks::{
    ROTATION_STATE, Rotation, TRACK_STATE, Track, extrapolation_of, interpolation_of,
    rotation_interpolation_of,
};
use glam::{DQuat, DVec4};
use inbetween::crowd::{Agent, LoopMode};
use inbetween::rotation::{RotationKey, RotationTrack};
use inbetween::{Key, Profile};
use numpy::{AllowTypeChange, PyArrayLike2};
use pyo3::prelude::*;

/// A pickled state's rows of `width` numbers each, flattened, or the
/// ValueError that names what they should be.
pub(crate) fn state_rows(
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
pub(crate) fn track_key(r: &[f64]) -> PyResult<Key> {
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
pub(crate) fn _track_from_state(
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
/// start, duration, loop, offset, particle group or -1), (up, table size
/// as `crowd::table_state`, Newton steps), attributes (name, dim), each particle group's tracks,
/// (path names, profile names).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _crowd_from_state(
    py: Python<'_>,
    paths: Vec<PyRef<'_, Track>>,
    profiles: Vec<(u8, Vec<f64>)>,
    agents: PyArrayLike2<'_, f64, AllowTypeChange>,
    options: ([f64; 3], crate::crowd::TableState, u32),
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
                2.0 => LoopMode::PingPong,
                x => return Err(value_error(format!("a pickled agent's loop mode {x}"))),
            },
            offset: r[5],
        });
        group.push(if r[6] < 0.0 { None } else { Some(idx(r[6])?) });
    }
    let (up, table, newton) = options;
    let table = crate::crowd::table_of_state(table)?;
    let crowd = py
        .detach(|| {
            inbetween::crowd::Crowd::with_table(paths, profiles, list, table, newton)?
                .with_up(glam::DVec3::from_array(up))
        })
        .map_err(py_err)?;
    let cf = inbetween::crowd::CrowdFile {
        crowd,
        paths: names.0,
        profiles: names.1,
        attributes: attributes
            .into_iter()
            .map(|(name, dim)| inbetween::crowd::Attribute { name, dim })
            .collect(),
        group,
        groups: groups
            .into_iter()
            .map(|g| g.into_iter().map(|t| t.map(|t| t.inner.clone())).collect())
            .collect(),
        source: None,
        characters: Default::default(),
    };
    cf.check().map_err(py_err)?;
    Ok(Crowd {
        cf,
        gpu: None,
        dim,
        characters: std::sync::Mutex::new(None),
    })
}

/// Rebuilds a rotation pickled by `Rotation.__reduce__` (not API).
#[pyfunction]
pub(crate) fn _rotation_from_state(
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
