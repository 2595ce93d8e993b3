//! Lanes: an agent offset `d` to the left of its path walks the offset
//! curve `q = p + d n` (`n` the left normal: `(−T_y, T_x)` on a 2-D path,
//! `up × T` normalised on a 3-D one) at its own speed. Its length from the
//! start is `S(t) − d Θ(t)`, `Θ` the path's turning (the heading's signed
//! angle about the axis: +Z in the plane, `up` in 3-D, weighted by the
//! share of the motion across the axis): exact on planar paths and on 3-D
//! paths in a plane across `up`; on a 3-D path that climbs while it turns
//! it is right to first order in `d` (the lane's speed also has a part of
//! order `d² φ'² (1 − c²) / |p'|` that this leaves out; measured in the
//! tests). Where `1 − d κ` (κ = dΘ/ds) would reach 0 the
//! lane would fold back; an agent's offset is limited to
//! [`LANE_MARGIN`] of the path's tightest radius on its side.

use crate::arclen::Path;
use crate::curve::Curve;
use crate::track::Track;
use glam::{DVec3, DVec4};

/// The largest share of the tightest radius of curvature on its side
/// that an agent's offset keeps: a lane of offset `d` has `1 − d κ ≥ 1 −`
/// this everywhere (at the sampled points), so it never folds back.
pub const LANE_MARGIN: f64 = 0.9;

/// Sub-steps per piece of the turning tables (the turning between two is
/// the angle between their tangents, well under half a turn).
const TURN_STEPS: usize = 16;
/// Samples per key segment for the tightest radius.
const RADIUS_SAMPLES: usize = 64;

/// The turning axis of a path of `dim` components: +Z for 2-D paths (their
/// x, y plane), `up` for 3-D; `None` for paths that take no offset.
pub fn turn_axis(dim: usize, up: DVec3) -> Option<DVec3> {
    match dim {
        2 => Some(DVec3::Z),
        3 => Some(up.normalize_or_zero()),
        _ => None,
    }
}

/// The part of `v` across `axis`.
fn across(v: DVec4, axis: DVec3) -> DVec3 {
    let v = v.truncate();
    v - axis * v.dot(axis)
}

/// The signed angle about `axis` from `a` to `b` (both across it), in
/// (−π, π]; 0 where either is zero.
fn angle(a: DVec3, b: DVec3, axis: DVec3) -> f64 {
    if a == DVec3::ZERO || b == DVec3::ZERO {
        return 0.0;
    }
    axis.dot(a.cross(b)).atan2(a.dot(b))
}

/// Position, velocity and acceleration of `track` at `t` from the segment
/// that holds it (`before`: the one ending there, at a key).
fn eval(track: &Track, t: f64, before: bool) -> (DVec4, DVec4, DVec4) {
    let segs = track.segments();
    if segs.is_empty() {
        return (track.value(t), DVec4::ZERO, DVec4::ZERO);
    }
    let i = if before {
        segs.partition_point(|s| s.t0 < t).clamp(1, segs.len()) - 1
    } else {
        crate::track::segment_index(segs, t)
    };
    let e = segs[i].eval(t);
    (e.value, e.d1, e.d2)
}

/// dΘ/ds at `t` (`before`: from the left at a key), 0 where the path
/// stops: the heading's turning rate about `axis` per unit of the path's
/// length, times the share `c = |p'_across| / |p'|` of the motion across
/// the axis (1 on a path in a plane across it).
pub fn curvature(track: &Track, t: f64, axis: DVec3, before: bool) -> f64 {
    let (_, v, a) = eval(track, t, before);
    let h = across(v, axis);
    let h2 = h.length_squared();
    let speed = v.length();
    if h2 == 0.0 || speed == 0.0 {
        return 0.0;
    }
    let c = h2.sqrt() / speed;
    c * axis.dot(h.cross(across(a, axis))) / h2 / speed
}

/// The turning `Θ` at each of the increasing parameters `t` (the first 0):
/// the heading's angle about `axis`, each sub-step's weighted by the mean
/// share `c` of the motion across the axis at its ends (`Θ = ∫ c dφ`: the
/// lane's length `S − d Θ` is then right to first order in `d` on a path
/// that climbs, and exact on one in a plane across the axis), summed over
/// sub-steps between the path's knots (a tangent that jumps at a corner,
/// or flips through a cusp at a knot, adds nothing: the lane's two sides
/// do not join there).
pub fn turning(track: &Track, t: &[f64], axis: DVec3) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut total = 0.0;
    out.push(0.0);
    for w in t.windows(2) {
        let mut cuts = vec![w[0]];
        cuts.extend(track.knots_within(w[0], w[1]));
        cuts.push(w[1]);
        let mut within = 0.0f64;
        for c in cuts.windows(2) {
            if c[1] <= c[0] {
                continue;
            }
            let share = |v: DVec4, h: DVec3| {
                let l = v.length();
                if l > 0.0 { h.length() / l } else { 1.0 }
            };
            let v0 = track.velocity(c[0]);
            let mut prev = across(v0, axis);
            let mut prev_c = share(v0, prev);
            for k in 1..=TURN_STEPS {
                let x = c[0] + (c[1] - c[0]) * k as f64 / TURN_STEPS as f64;
                let v = if k == TURN_STEPS {
                    track.velocity_before(c[1])
                } else {
                    track.velocity(x)
                };
                let h = across(v, axis);
                let ch = share(v, h);
                within += angle(prev, h, axis) * 0.5 * (prev_c + ch);
                if h != DVec3::ZERO {
                    prev = h;
                    prev_c = ch;
                }
            }
        }
        total += within;
        out.push(total);
    }
    out
}

/// The tightest radius of curvature of the path where it turns left
/// (κ > 0) and where it turns right (κ < 0), from samples of each key
/// segment, its ends and its slow points (infinite where it never turns
/// that way).
pub fn tightest(track: &Track, axis: DVec3) -> (f64, f64) {
    let (mut left, mut right) = (f64::INFINITY, f64::INFINITY);
    let mut at = |t: f64, before: bool| {
        let k = curvature(track, t, axis, before);
        if k > 0.0 {
            left = left.min(1.0 / k);
        } else if k < 0.0 {
            right = right.min(-1.0 / k);
        }
    };
    for s in track.segments() {
        for j in 0..=RADIUS_SAMPLES {
            let t = s.t0 + s.dt * j as f64 / RADIUS_SAMPLES as f64;
            at(t, j == RADIUS_SAMPLES);
        }
    }
    for t in track.knots() {
        at(t, false);
        at(t, true);
    }
    (left, right)
}

/// The offset an agent keeps: `d` limited to [`LANE_MARGIN`] of the
/// tightest radius on its side (left for `d > 0`).
pub fn limited(d: f64, (left, right): (f64, f64)) -> f64 {
    d.clamp(-LANE_MARGIN * right, LANE_MARGIN * left)
}

/// A path's lane data for durations from speeds: its length, its total
/// turning, and its tightest radii (left, right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneGeometry {
    /// The path's length.
    pub length: f64,
    /// Its total turning about the axis (radians, left positive).
    pub turning: f64,
    /// The tightest radius where it turns left, and right.
    pub radii: (f64, f64),
}

impl LaneGeometry {
    /// The geometry of `track` about `axis` (`None`: a path without
    /// offsets, only its length).
    pub fn of(track: &Track, axis: Option<DVec3>) -> Self {
        let length = crate::arclen::length(track, 1e-9);
        let Some(axis) = axis else {
            return Self {
                length,
                turning: 0.0,
                radii: (f64::INFINITY, f64::INFINITY),
            };
        };
        let (a, b) = track.domain();
        // (the whole path: each piece between its knots in eight, as
        // fine as the tables' sub-steps or finer)
        let mut knots = vec![a];
        knots.extend(track.knots().into_iter().filter(|&x| x > a && x < b));
        knots.push(b);
        let mut t = vec![a];
        for w in knots.windows(2) {
            t.extend((1..=8).map(|k| w[0] + (w[1] - w[0]) * k as f64 / 8.0));
        }
        let turning = turning(track, &t, axis)[t.len() - 1];
        Self {
            length,
            turning,
            radii: tightest(track, axis),
        }
    }

    /// The lane of offset `d` (limited first): its length `L − d Θ`.
    pub fn lane_length(&self, d: f64) -> f64 {
        (self.length - limited(d, self.radii) * self.turning).max(0.0)
    }
}

/// The offset curve `p + d n` of a track as a [`Path`], for the exact
/// lane reference (its length by quadrature of `|p' + d n'|`).
pub struct LaneCurve<'a> {
    /// The path.
    pub track: &'a Track,
    /// The offset (already limited).
    pub d: f64,
    /// The turning axis.
    pub axis: DVec3,
}

impl LaneCurve<'_> {
    fn normal(&self, v: DVec4) -> DVec3 {
        self.axis.cross(across(v, self.axis)).normalize_or_zero()
    }
    fn at(&self, t: f64, before: bool) -> (DVec4, DVec4) {
        let (p, v, a) = eval(self.track, t, before);
        let h = across(v, self.axis);
        let hl = h.length();
        let n = self.normal(v);
        // n' = axis × (h'/|h| − h (h·h')/|h|³)
        let dn = if hl > 0.0 {
            let dh = across(a, self.axis);
            self.axis.cross(dh / hl - h * (h.dot(dh) / (hl * hl * hl)))
        } else {
            DVec3::ZERO
        };
        (p + (n * self.d).extend(0.0), v + (dn * self.d).extend(0.0))
    }
}

impl Curve for LaneCurve<'_> {
    type Value = DVec4;
    type Derivative = DVec4;
    fn domain(&self) -> (f64, f64) {
        self.track.domain()
    }
    fn value(&self, t: f64) -> DVec4 {
        self.at(t, false).0
    }
    fn value_and_derivative(&self, t: f64) -> (DVec4, DVec4) {
        self.at(t, false)
    }
}

impl Path for LaneCurve<'_> {
    fn velocity_before(&self, t: f64) -> DVec4 {
        self.at(t, true).1
    }
    fn breaks(&self) -> Vec<f64> {
        self.track.breaks()
    }
    fn knots(&self) -> Vec<f64> {
        self.track.knots()
    }
}
