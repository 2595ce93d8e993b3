//! A glTF sampler's keys as this crate's tracks: STEP, LINEAR and
//! CUBICSPLINE for translation and scale, rotations and morph weights.

use super::common::{ChannelTracks, TargetPath, gltf_error};
use crate::error::{Error, Result};
use crate::interp::Interpolation;
use crate::keys::Key;
use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
use crate::track::Track;
use ::gltf::animation::Interpolation as GInterp;
use glam::{DQuat, DVec4};

/// The morph targets a weights channel's mesh has, for the count check.
pub(super) struct Morphs {
    /// Morph targets of the mesh (its first primitive's).
    pub count: usize,
    /// The mesh, for messages.
    pub mesh: String,
    /// The sampler's index, for messages.
    pub sampler: usize,
}

/// How a channel's outputs are taken.
pub(super) struct Decoding {
    /// Normalise rotation keys of any length (`--normalize`).
    pub normalize: bool,
    /// The output accessor holds integers (decoded already): rotation keys
    /// within [`super::common::QUANTISED_UNIT_TOLERANCE`] of unit length are
    /// normalised.
    pub quantised: bool,
    /// For weights: the mesh's morph targets.
    pub morphs: Option<Morphs>,
}

/// The tracks of one channel from its key `times` and output elements;
/// returns the sampler's name, the key count, the tracks and a notice when
/// float rotation keys off unit length by more than
/// [`crate::rotation::UNIT_TOLERANCE`] (but within
/// [`super::common::QUANTISED_UNIT_TOLERANCE`]) were normalised. `here` names
/// the channel in errors (the output count, a track's validation error).
#[allow(clippy::too_many_arguments)]
pub(super) fn channel_tracks(
    interpolation: GInterp,
    path: TargetPath,
    times: &[f64],
    outputs: &[Vec<f64>],
    node_name: &str,
    here: &str,
    label: &str,
    decoding: Decoding,
) -> Result<(&'static str, usize, ChannelTracks, Option<String>)> {
    let (kind, per_key) = match interpolation {
        GInterp::Step => ("STEP", 1),
        GInterp::Linear => ("LINEAR", 1),
        GInterp::CubicSpline => ("CUBICSPLINE", 3),
    };
    let n = times.len();
    if n == 0 {
        return Err(gltf_error(
            label,
            format!("{here}: the sampler has no keys"),
            None,
        ));
    }
    let width = width_of(path, outputs, (n, per_key, kind), &decoding.morphs)
        .map_err(|m| gltf_error(label, format!("{here}: {m}"), None))?;
    // element e of key k, part p (0: in-tangent / value, 1: value, 2: out-tangent)
    let flat: Vec<f64> = outputs.concat();
    let keys = Keys {
        times,
        comps: flat.len() / (n * per_key),
        flat,
        per_key,
    };
    let tname = format!("{node_name}/{}", path.name());
    let at = Named {
        tname: &tname,
        here,
        label,
    };
    let (tracks, notice) = if path == TargetPath::Rotation {
        rotation_tracks(interpolation, &keys, &at, &decoding)?
    } else {
        (vector_tracks(interpolation, path, &keys, &at, width)?, None)
    };
    Ok((kind, n, tracks, notice))
}

/// The components a key's element has, from the output count: the mesh's
/// morph targets for weights (checked), else 1 element a key part; the
/// message says what does not fit.
fn width_of(
    path: TargetPath,
    outputs: &[Vec<f64>],
    (n, per_key, kind): (usize, usize, &str),
    morphs: &Option<Morphs>,
) -> std::result::Result<usize, String> {
    if let Some(m) = morphs {
        let need = n * per_key * m.count;
        if outputs.len() != need || m.count == 0 {
            return Err(format!(
                "sampler {} has {} weights for {n} keys of {}, which has {} morph targets; {kind} needs {n} × {per_key} × {} = {need}",
                m.sampler,
                outputs.len(),
                m.mesh,
                m.count,
                m.count
            ));
        }
        Ok(m.count)
    } else if path == TargetPath::Weights {
        if !outputs.len().is_multiple_of(n * per_key) || outputs.is_empty() {
            return Err(format!(
                "{} weights do not divide into {n} keys × {per_key}",
                outputs.len()
            ));
        }
        Ok(outputs.len() / (n * per_key))
    } else {
        if outputs.len() != n * per_key {
            return Err(format!(
                "{} output elements for {n} keys; {kind} needs {}",
                outputs.len(),
                n * per_key
            ));
        }
        Ok(1)
    }
}

/// A sampler's keys: times, and the output elements flattened, `per_key`
/// parts of `comps` numbers a key.
struct Keys<'a> {
    times: &'a [f64],
    flat: Vec<f64>,
    comps: usize,
    per_key: usize,
}

impl Keys<'_> {
    /// Part `p` of key `k` (0: in-tangent or value, 1: value, 2: out-tangent).
    fn elem(&self, k: usize, p: usize) -> &[f64] {
        let start = (k * self.per_key + p) * self.comps;
        &self.flat[start..start + self.comps]
    }

    /// The value of key `k`.
    fn value(&self, k: usize) -> &[f64] {
        if self.per_key == 3 {
            self.elem(k, 1)
        } else {
            self.elem(k, 0)
        }
    }
}

/// How a channel is named in errors: its track's name, the channel, the file.
struct Named<'a> {
    tname: &'a str,
    here: &'a str,
    label: &'a str,
}

impl Named<'_> {
    /// A track's validation error, wrapped with the channel.
    fn wrap(&self, e: Error) -> Error {
        gltf_error(self.label, format!("{}: {e}", self.here), Some(e))
    }
}

/// A rotation channel's track, the keys' lengths checked (quantised keys
/// within [`super::common::QUANTISED_UNIT_TOLERANCE`], float keys too, with
/// a notice past [`crate::rotation::UNIT_TOLERANCE`]) unless `--normalize`.
fn rotation_tracks(
    interpolation: GInterp,
    keys: &Keys<'_>,
    at: &Named<'_>,
    decoding: &Decoding,
) -> Result<(ChannelTracks, Option<String>)> {
    let (here, label, tname) = (at.here, at.label, at.tname);
    let normalize = decoding.normalize;
    let n = keys.times.len();
    let interp = match interpolation {
        GInterp::Step => RotationInterpolation::Step,
        GInterp::Linear => RotationInterpolation::Slerp,
        GInterp::CubicSpline => RotationInterpolation::CubicSpline,
    };
    if decoding.quantised && !normalize {
        for k in 0..n {
            let len = DVec4::from_slice(keys.value(k)).length();
            if (len - 1.0).abs() > super::common::QUANTISED_UNIT_TOLERANCE {
                return Err(gltf_error(
                    label,
                    format!(
                        "{here}: key {k}: the quantised quaternion has length {len}, more than {} from 1 (--normalize takes it anyway)",
                        super::common::QUANTISED_UNIT_TOLERANCE
                    ),
                    None,
                ));
            }
        }
    }
    // float keys as exporters write them (AnimatedTriangle's 0.99984)
    // are taken within the quantised tolerance, with a notice
    let mut worst: Option<(usize, f64)> = None;
    if !decoding.quantised && !normalize {
        for k in 0..n {
            let len = DVec4::from_slice(keys.value(k)).length();
            let off = (len - 1.0).abs();
            if off > super::common::QUANTISED_UNIT_TOLERANCE || !len.is_finite() {
                let e = Error::NotUnit {
                    at: crate::error::At::key(tname, k),
                    norm: len,
                };
                return Err(gltf_error(
                    label,
                    format!(
                        "{here}: {e} (more than {} off: --normalize takes any length)",
                        super::common::QUANTISED_UNIT_TOLERANCE
                    ),
                    Some(e),
                ));
            }
            if off > crate::rotation::UNIT_TOLERANCE
                && worst.is_none_or(|(_, l)| off > (l - 1.0).abs())
            {
                worst = Some((k, len));
            }
        }
    }
    let notice = worst.map(|(k, len)| {
        format!(
            "{here}: float quaternions off unit length by more than {} were normalised (the farthest, key {k}, has length {len})",
            crate::rotation::UNIT_TOLERANCE
        )
    });
    let rkeys = (0..n)
        .map(|k| {
            let mut key = RotationKey::new(keys.times[k], DQuat::from_slice(keys.value(k)));
            if keys.per_key == 3 {
                key = key.with_tangents(
                    DVec4::from_slice(keys.elem(k, 0)),
                    DVec4::from_slice(keys.elem(k, 2)),
                );
            }
            key
        })
        .collect();
    let r = if normalize || decoding.quantised || notice.is_some() {
        RotationTrack::normalized(tname, rkeys, interp)
    } else {
        RotationTrack::new(tname, rkeys, interp)
    };
    Ok((ChannelTracks::Rotation(r.map_err(|e| at.wrap(e))?), notice))
}

/// A translation or scale channel's track, or a weights channel's tracks
/// of up to 4 weights each (`width` in all).
fn vector_tracks(
    interpolation: GInterp,
    path: TargetPath,
    keys: &Keys<'_>,
    at: &Named<'_>,
    width: usize,
) -> Result<ChannelTracks> {
    let interp = match interpolation {
        GInterp::Step => Interpolation::Step,
        GInterp::Linear => Interpolation::Linear,
        GInterp::CubicSpline => Interpolation::Hermite,
    };
    let n = keys.times.len();
    let chunk = |lo: usize, hi: usize, name: &str| -> Result<Track> {
        let d = hi - lo;
        let v4 = |s: &[f64]| {
            let mut a = [0.0; 4];
            a[..d].copy_from_slice(&s[lo..hi]);
            DVec4::from_array(a)
        };
        let ks = (0..n)
            .map(|k| {
                if keys.per_key == 3 {
                    let mut key = Key::from_dvec4(keys.times[k], v4(keys.elem(k, 1)), d);
                    key.tin = Some((v4(keys.elem(k, 0)), d));
                    key.tout = Some((v4(keys.elem(k, 2)), d));
                    key
                } else {
                    Key::from_dvec4(keys.times[k], v4(keys.elem(k, 0)), d)
                }
            })
            .collect();
        Track::new(name, ks, interp)
    };
    if path == TargetPath::Weights {
        let tracks = (0..width.div_ceil(4))
            .map(|j| {
                let (lo, hi) = (4 * j, (4 * j + 4).min(width));
                chunk(lo, hi, &format!("{}[{lo}..{hi}]", at.tname))
            })
            .collect::<Result<Vec<_>>>()
            .map_err(|e| at.wrap(e))?;
        Ok(ChannelTracks::Weights {
            tracks,
            count: width,
        })
    } else {
        Ok(ChannelTracks::Vector(
            chunk(0, 3, at.tname).map_err(|e| at.wrap(e))?,
        ))
    }
}
