//! Linear interpolation: `p = v_i + u (v_{i+1} − v_i)`.

use crate::keys::Key;
use crate::segment::CubicSegment;

/// One segment per key pair whose tangents are the chord, which makes the
/// Hermite cubic exactly the straight line.
pub fn segments(keys: &[Key]) -> Vec<CubicSegment> {
    keys.windows(2)
        .map(|k| {
            let m = (k[1].v - k[0].v) / (k[1].t - k[0].t);
            CubicSegment::hermite(k[0].t, k[1].t, k[0].v, m, k[1].v, m)
        })
        .collect()
}
