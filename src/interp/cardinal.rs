//! Cardinal splines: Catmull-Rom tangents scaled by `1 − c`.

use crate::keys::Key;
use crate::segment::CubicSegment;
use glam::DVec4;

/// Cardinal segments with tension `c`: every tangent (the ends included) is
/// `(1 − c)` times the Catmull-Rom tangent. `c = 0` is Catmull-Rom, `c = 1`
/// gives zero tangents (C1, with a stop at every key).
pub fn segments(keys: &[Key], c: f64) -> Vec<CubicSegment> {
    let m: Vec<(DVec4, DVec4)> = super::catmull_rom::tangents(keys)
        .into_iter()
        .map(|m| (m * (1.0 - c), m * (1.0 - c)))
        .collect();
    super::hermite_segments(keys, &m)
}
