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
    let normalize = decoding.normalize;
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
    let width = if let Some(m) = &decoding.morphs {
        let need = n * per_key * m.count;
        if outputs.len() != need || m.count == 0 {
            return Err(gltf_error(
                label,
                format!(
                    "{here}: sampler {} has {} weights for {n} keys of {}, which has {} morph targets; {kind} needs {n} × {per_key} × {} = {need}",
                    m.sampler,
                    outputs.len(),
                    m.mesh,
                    m.count,
                    m.count
                ),
                None,
            ));
        }
        m.count
    } else if path == TargetPath::Weights {
        if !outputs.len().is_multiple_of(n * per_key) || outputs.is_empty() {
            return Err(gltf_error(
                label,
                format!(
                    "{here}: {} weights do not divide into {n} keys × {per_key}",
                    outputs.len()
                ),
                None,
            ));
        }
        outputs.len() / (n * per_key)
    } else {
        if outputs.len() != n * per_key {
            return Err(gltf_error(
                label,
                format!(
                    "{here}: {} output elements for {n} keys; {kind} needs {}",
                    outputs.len(),
                    n * per_key
                ),
                None,
            ));
        }
        1
    };
    // element e of key k, part p (0: in-tangent / value, 1: value, 2: out-tangent)
    let flat: Vec<f64> = outputs.concat();
    let comps = flat.len() / (n * per_key);
    let elem = |k: usize, p: usize| -> &[f64] {
        let start = (k * per_key + p) * comps;
        &flat[start..start + comps]
    };
    let tname = format!("{node_name}/{}", path.name());
    let wrap = |e: Error| gltf_error(label, format!("{here}: {e}"), Some(e));
    let mut notice = None;
    let tracks = if path == TargetPath::Rotation {
        let interp = match interpolation {
            GInterp::Step => RotationInterpolation::Step,
            GInterp::Linear => RotationInterpolation::Slerp,
            GInterp::CubicSpline => RotationInterpolation::CubicSpline,
        };
        let value = |k: usize| if per_key == 3 { elem(k, 1) } else { elem(k, 0) };
        if decoding.quantised && !normalize {
            for k in 0..n {
                let len = DVec4::from_slice(value(k)).length();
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
                let len = DVec4::from_slice(value(k)).length();
                let off = (len - 1.0).abs();
                if off > super::common::QUANTISED_UNIT_TOLERANCE || !len.is_finite() {
                    let e = Error::NotUnit {
                        at: crate::error::At::key(&tname, k),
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
        notice = worst.map(|(k, len)| {
            format!(
                "{here}: float quaternions off unit length by more than {} were normalised (the farthest, key {k}, has length {len})",
                crate::rotation::UNIT_TOLERANCE
            )
        });
        let keys = (0..n)
            .map(|k| {
                let v = value(k);
                let mut key = RotationKey::new(times[k], DQuat::from_slice(v));
                if per_key == 3 {
                    key = key.with_tangents(
                        DVec4::from_slice(elem(k, 0)),
                        DVec4::from_slice(elem(k, 2)),
                    );
                }
                key
            })
            .collect();
        let r = if normalize || decoding.quantised || notice.is_some() {
            RotationTrack::normalized(&tname, keys, interp)
        } else {
            RotationTrack::new(&tname, keys, interp)
        };
        ChannelTracks::Rotation(r.map_err(wrap)?)
    } else {
        let interp = match interpolation {
            GInterp::Step => Interpolation::Step,
            GInterp::Linear => Interpolation::Linear,
            GInterp::CubicSpline => Interpolation::Hermite,
        };
        let chunk = |lo: usize, hi: usize, name: &str| -> Result<Track> {
            let d = hi - lo;
            let v4 = |s: &[f64]| {
                let mut a = [0.0; 4];
                a[..d].copy_from_slice(&s[lo..hi]);
                DVec4::from_array(a)
            };
            let keys = (0..n)
                .map(|k| {
                    if per_key == 3 {
                        let mut key = Key::from_dvec4(times[k], v4(elem(k, 1)), d);
                        key.tin = Some((v4(elem(k, 0)), d));
                        key.tout = Some((v4(elem(k, 2)), d));
                        key
                    } else {
                        Key::from_dvec4(times[k], v4(elem(k, 0)), d)
                    }
                })
                .collect();
            Track::new(name, keys, interp)
        };
        if path == TargetPath::Weights {
            let tracks = (0..width.div_ceil(4))
                .map(|j| {
                    let (lo, hi) = (4 * j, (4 * j + 4).min(width));
                    chunk(lo, hi, &format!("{tname}[{lo}..{hi}]"))
                })
                .collect::<Result<Vec<_>>>()
                .map_err(wrap)?;
            ChannelTracks::Weights {
                tracks,
                count: width,
            }
        } else {
            ChannelTracks::Vector(chunk(0, 3, &tname).map_err(wrap)?)
        }
    };
    Ok((kind, n, tracks, notice))
}
