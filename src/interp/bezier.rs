//! Cubic Bezier segments from per-key handles.

use crate::error::{At, Error, Result};
use crate::keys::Key;
use crate::segment::CubicSegment;

/// Segment i has control points `x0 = v_i`, `x1 = out_i`, `x2 = in_{i+1}`,
/// `x3 = v_{i+1}` (handles are points in value space), over `u` in [0, 1].
/// Key 0 needs no incoming and the last key no outgoing handle.
///
/// Errors: [`Error::MissingHandle`] naming the key and side.
pub fn segments(channel: &str, keys: &[Key]) -> Result<Vec<CubicSegment>> {
    let mut out = Vec::with_capacity(keys.len().saturating_sub(1));
    for (i, k) in keys.windows(2).enumerate() {
        let (x1, _) = k[0].tout.ok_or_else(|| Error::MissingHandle {
            at: At::key(channel, i),
            which: "out",
        })?;
        let (x2, _) = k[1].tin.ok_or_else(|| Error::MissingHandle {
            at: At::key(channel, i + 1),
            which: "in",
        })?;
        out.push(CubicSegment::from_bezier(
            k[0].t,
            k[1].t,
            [k[0].v, x1, x2, k[1].v],
        ));
    }
    Ok(out)
}
