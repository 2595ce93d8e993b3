//! The Blender target: LINEAR keys where Blender's importer would drop
//! CUBICSPLINE tangents, played as it plays them.

use super::keys::Keys;
use super::options::{ExportOptions, ExportTarget};
use super::resample::{Source, resampled};
use crate::error::Result;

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
