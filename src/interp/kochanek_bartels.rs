//! Kochanek-Bartels (TCB) splines.
//!
//! The lecture's combined formula (its last KB slide), per key i with
//! tension T, continuity C and bias B, chords `a = v_i − v_{i−1}` and
//! `b = v_{i+1} − v_i`:
//!
//! - incoming ("left", end of segment i−1):
//!   `TD = (1−T)(1−C)(1+B)/2 · a + (1−T)(1+C)(1−B)/2 · b`
//! - outgoing ("right", start of segment i):
//!   `TS = (1−T)(1+C)(1+B)/2 · a + (1−T)(1−C)(1−B)/2 · b`
//!
//! These are per unit of segment parameter for unit key spacing. For any
//! spacing, Kochanek & Bartels scale the outgoing one by `2Δ_i/(Δ_{i−1}+Δ_i)`
//! and the incoming one by `2Δ_{i−1}/(Δ_{i−1}+Δ_i)`; divided by the length of
//! the segment they belong to, both become `2·TS/(Δ_{i−1}+Δ_i)` and
//! `2·TD/(Δ_{i−1}+Δ_i)` in value per unit time. End keys reflect the missing
//! neighbour: `v_{−1} = 2v_0 − v_1`, `Δ_{−1} = Δ_0`, likewise at the end.

use crate::keys::{Key, Tcb};
use crate::segment::CubicSegment;
use glam::DVec4;
use std::ops::{Add, Mul};

/// `(incoming, outgoing)` tangents of every key, in value per unit time.
/// A single key gets zero tangents.
pub fn tangents(keys: &[Key]) -> Vec<(DVec4, DVec4)> {
    let n = keys.len();
    if n < 2 {
        return vec![(DVec4::ZERO, DVec4::ZERO); n];
    }
    (0..n)
        .map(|i| {
            let (a, da) = if i == 0 {
                (keys[1].v - keys[0].v, keys[1].t - keys[0].t)
            } else {
                (keys[i].v - keys[i - 1].v, keys[i].t - keys[i - 1].t)
            };
            let (b, db) = if i == n - 1 {
                (keys[i].v - keys[i - 1].v, keys[i].t - keys[i - 1].t)
            } else {
                (keys[i + 1].v - keys[i].v, keys[i + 1].t - keys[i].t)
            };
            key_tangents(a, b, da, db, keys[i].tcb)
        })
        .collect()
}

/// The `(incoming, outgoing)` tangents, in value per unit time, of a key
/// with incoming chord `a` over `da` and outgoing chord `b` over `db`
/// (the formulas above, with the non-uniform scaling). Generic so that
/// rotation tracks apply the same rule to their logarithmic chords.
pub fn key_tangents<V>(a: V, b: V, da: f64, db: f64, tcb: Tcb) -> (V, V)
where
    V: Copy + Add<Output = V> + Mul<f64, Output = V>,
{
    let (t, c, bi) = (tcb.tension, tcb.continuity, tcb.bias);
    let td = a * ((1.0 - t) * (1.0 - c) * (1.0 + bi) / 2.0)
        + b * ((1.0 - t) * (1.0 + c) * (1.0 - bi) / 2.0);
    let ts = a * ((1.0 - t) * (1.0 + c) * (1.0 + bi) / 2.0)
        + b * ((1.0 - t) * (1.0 - c) * (1.0 - bi) / 2.0);
    let s = 2.0 / (da + db);
    (td * s, ts * s)
}

/// Kochanek-Bartels segments: C1 at keys with continuity 0, a corner otherwise.
pub fn segments(keys: &[Key]) -> Vec<CubicSegment> {
    super::hermite_segments(keys, &tangents(keys))
}
