//! Step: each key's value holds until the next key.

use crate::keys::Key;
use crate::segment::CubicSegment;
use glam::DVec4;

/// Constant segments: segment i is `v_i` throughout (tangents zero). The
/// track returns `v_n` from `t_n` on, so the last key's value is reached.
pub fn segments(keys: &[Key]) -> Vec<CubicSegment> {
    keys.windows(2)
        .map(|k| CubicSegment::hermite(k[0].t, k[1].t, k[0].v, DVec4::ZERO, k[0].v, DVec4::ZERO))
        .collect()
}
