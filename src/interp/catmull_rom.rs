//! Catmull-Rom: tangents from the neighbouring keys.

use crate::keys::Key;
use crate::segment::CubicSegment;
use glam::DVec4;

/// Catmull-Rom tangents in value per unit time:
/// `m_i = (v_{i+1} − v_{i−1}) / (t_{i+1} − t_{i−1})` inside, and the one-sided
/// differences `(v_1 − v_0)/Δ_0`, `(v_n − v_{n−1})/Δ_{n−1}` at the ends. With
/// unit key spacing this is the lecture's `½(p(t_{i+1}) − p(t_{i−1}))`.
/// A single key gets a zero tangent.
pub fn tangents(keys: &[Key]) -> Vec<DVec4> {
    let n = keys.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                DVec4::ZERO
            } else {
                let a = &keys[i.saturating_sub(1)];
                let b = &keys[(i + 1).min(n - 1)];
                (b.v - a.v) / (b.t - a.t)
            }
        })
        .collect()
}

/// Catmull-Rom segments (C1 at every key).
pub fn segments(keys: &[Key]) -> Vec<CubicSegment> {
    let m: Vec<(DVec4, DVec4)> = tangents(keys).into_iter().map(|m| (m, m)).collect();
    super::hermite_segments(keys, &m)
}
