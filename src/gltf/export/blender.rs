//! The Blender target: LINEAR keys where Blender's importer would drop
//! CUBICSPLINE tangents, played as it plays them.

use super::exact::Keys;
use super::resample::{Source, resampled};
use super::{ExportOptions, ExportTarget};
use crate::error::Result;
use glam::DVec4;

/// Resampled keys of `src` for the export's target: CUBICSPLINE, or
/// LINEAR for Blender.
pub(super) fn fit(
    src: &Source,
    a: f64,
    b: f64,
    start: &[f64],
    width: usize,
    o: &ExportOptions,
) -> Result<Keys> {
    resampled(
        src,
        a,
        b,
        start,
        width,
        o,
        o.target == ExportTarget::Blender,
    )
}

/// What a client plays between LINEAR keys `(t0, p0)` and `(t1, p1)` at
/// `t`: the straight line, for rotations component-wise then normalised
/// (Blender's quaternion F-curves), `p1` taken in `p0`'s hemisphere.
pub(super) fn linear_played(
    rotation: bool,
    t0: f64,
    p0: DVec4,
    t1: f64,
    p1: DVec4,
    t: f64,
) -> DVec4 {
    let p1 = if rotation && p0.dot(p1) < 0.0 {
        -p1
    } else {
        p1
    };
    let v = p0.lerp(p1, (t - t0) / (t1 - t0));
    if rotation { v.normalize() } else { v }
}

/// The note for morph weights that Blender would clamp: keys outside
/// [0, 1].
pub(super) fn weights_note(keys: &Keys) -> Option<String> {
    let (lo, hi) = keys
        .elements
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    (lo < 0.0 || hi > 1.0).then(|| format!(
        "its weights run from {lo:.4} to {hi:.4}, outside [0, 1]: Blender clamps shape-key values to their slider range, which its importer sets to [0, 1] unless the first key is outside"
    ))
}
