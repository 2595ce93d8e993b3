//! Lanes: an agent offset `d` to the left of its path walks the offset
//! curve `q = p + d n` (`n` the left normal: `(−T_y, T_x)` on a 2-D path,
//! `up × T` normalised on a 3-D one) at its own speed. Its length from the
//! start is `S(t) − d Θ(t)`, `Θ` the path's turning (the heading's signed
//! angle about the axis: +Z in the plane, `up` in 3-D, weighted by the
//! share of the motion across the axis): exact on planar paths and on 3-D
//! paths in a plane across `up`; on a 3-D path that climbs while it turns
//! it is right to first order in `d` (the lane's speed also has a part of
//! order `d² φ'² (1 − c²) / |p'|` that this leaves out; measured in the
//! tests). Where `1 − d κ` (κ = dΘ/ds) would reach 0 the lane would fold
//! back; there each side's lanes are narrowed together ([`lane_scale`],
//! [`lane_nodes`]), the widest to [`LANE_MARGIN`] of the local radius.
//! A lane that narrows also drifts sideways, which lengthens it by an
//! amount that does not separate in `d`: across the table intervals where
//! the narrowing changes each narrowed lane's own length is measured
//! ([`lane_lengths`]) and added to `S − d Θ`, so a narrowed lane is walked
//! at its own speed too.

use crate::arclen::Path;
use crate::curve::Curve;
use crate::track::Track;
use glam::{DVec3, DVec4};

/// The largest share of the local radius of curvature that a lane's
/// offset reaches on the inside of a turn: the widest lane on each side of
/// a path is narrowed where `d κ` would pass this ([`lane_scale`]), the
/// others with it in proportion, so `1 − d κ ≥ 1 −` this (at the sampled
/// points) and no lane folds back.
pub const LANE_MARGIN: f64 = 0.9;

/// How much a side's lanes are narrowed where the widest of them, `w`,
/// meets a turn of curvature `κ` on that side. With `x = κ w / m` (`m`
/// [`LANE_MARGIN`]): `λ = 1` while `x ≤ 3/4` (the lanes keep their
/// offsets: `κ w ≤ 0.675`), and beyond `x λ = 3/4 + tanh(4 (x − 3/4)) / 4`,
/// which rises from 3/4 with slope 1 (no kink) and stays below 1, so
/// `κ w λ < m` however tight the turn.
pub fn lane_scale(kw: f64) -> f64 {
    const A: f64 = 0.75;
    let x = kw / LANE_MARGIN;
    if x.is_nan() || x <= A {
        return 1.0;
    }
    (A + (1.0 - A) * ((x - A) / (1.0 - A)).tanh()) / x
}

/// One side's lanes at the grid times: the turning each offset unit takes
/// off the lane's length (`Θ = ∫ λ c dφ`), its rate per unit of the path's
/// length (`λ κ`), and the narrowing `λ` (linear in time between the grid
/// times).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SideNodes {
    /// `Θ` at each grid time (0 at the first).
    pub theta: Vec<f64>,
    /// `dΘ/ds` at each grid time (from the left at the last).
    pub kappa: Vec<f64>,
    /// `λ` at each grid time.
    pub scale: Vec<f64>,
    /// How many of the intervals before each grid time the narrowing
    /// changes across ([`SideNodes::changes`]): where a lane narrows it
    /// also drifts sideways, and its length there depends on its offset in
    /// a way no shared table holds, so each narrowed lane's own length
    /// across those intervals is measured apart ([`lane_lengths`]); entry
    /// `i`'s lane length is `S_i − d Θ_i` plus that lane's own correction
    /// number `slot[i]` (none while it is 0).
    pub slot: Vec<u32>,
}

impl SideNodes {
    /// The intervals (from grid time `i` to `i + 1`) across which `λ`
    /// changes, in order.
    pub fn changes(&self) -> impl Iterator<Item = usize> + '_ {
        self.scale
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[0] != w[1])
            .map(|(i, _)| i)
    }
    /// Whether the side's lanes narrow anywhere.
    pub fn narrows(&self) -> bool {
        self.slot.last().is_some_and(|&k| k > 0)
    }
}

/// A path's lanes at its grid times: the left side (offsets > 0) and the
/// right.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LaneNodes {
    /// The grid times.
    pub t: Vec<f64>,
    /// The path's length from its start at each grid time.
    pub length: Vec<f64>,
    /// Lanes to the left (offsets > 0).
    pub left: SideNodes,
    /// Lanes to the right (offsets < 0).
    pub right: SideNodes,
}

impl LaneNodes {
    /// The side of offset `d`.
    pub fn side(&self, d: f64) -> &SideNodes {
        if d > 0.0 { &self.left } else { &self.right }
    }
    /// The narrowing of offset `d`'s lane at time `t` (linear between the
    /// grid times; 1 outside them).
    pub fn scale_at(&self, d: f64, t: f64) -> f64 {
        let n = self.t.len();
        if n < 2 || t <= self.t[0] || t >= self.t[n - 1] {
            let s = &self.side(d).scale;
            return if t <= self.t.first().copied().unwrap_or(0.0) {
                s.first().copied().unwrap_or(1.0)
            } else {
                s.last().copied().unwrap_or(1.0)
            };
        }
        let i = (self.t.partition_point(|&x| x <= t).max(1) - 1).min(n - 2);
        let f = (t - self.t[i]) / (self.t[i + 1] - self.t[i]);
        let s = &self.side(d).scale;
        s[i] + (s[i + 1] - s[i]) * f
    }
    /// `dλ/dt` of offset `d`'s lane at `t` (0 outside the grid).
    pub fn scale_rate(&self, d: f64, t: f64) -> f64 {
        let n = self.t.len();
        if n < 2 || t < self.t[0] || t > self.t[n - 1] {
            return 0.0;
        }
        let i = (self.t.partition_point(|&x| x <= t).max(1) - 1).min(n - 2);
        let s = &self.side(d).scale;
        (s[i + 1] - s[i]) / (self.t[i + 1] - self.t[i])
    }
    /// The length of offset `d`'s lane, `L − d Θ` at the end plus
    /// `correction`, the last of the lane's own corrections
    /// ([`lane_lengths`]; 0 on a side that does not narrow). `L` the path's
    /// length.
    pub fn lane_length(&self, length: f64, d: f64, correction: f64) -> f64 {
        let th = self.side(d).theta.last().copied().unwrap_or(0.0);
        (length - d * th + correction).max(0.0)
    }
}

/// The lane of offset `d` where its side narrows: for each interval of
/// [`SideNodes::changes`] in order, the lane's length so far less `S − d
/// Θ` there (`S` the path's length, `Θ` the side's turning), cumulative —
/// what [`SideNodes::slot`] numbers. The lane's length across each such
/// interval is its quadrature (the crate's adaptive Gauss-Legendre to
/// 1e-12 of the interval's length) of `|q'|`, `q = p + d λ n`
/// ([`LaneCurve`]), so the engines' lane lengths are the lane's own at
/// every grid time to f32 rounding. Empty for `d` 0 or on a side that
/// does not narrow.
pub fn lane_lengths(track: &Track, nodes: &LaneNodes, axis: DVec3, d: f64) -> Vec<f64> {
    let side = nodes.side(d);
    if d == 0.0 || !side.narrows() {
        return vec![];
    }
    let lane = LaneCurve {
        track,
        d,
        axis,
        nodes: Some(nodes),
    };
    let mut total = 0.0;
    side.changes()
        .map(|i| {
            let (t0, t1) = (nodes.t[i], nodes.t[i + 1]);
            let ds = nodes.length[i + 1] - nodes.length[i];
            let own = crate::arclen::length_between(&lane, t0, t1, 1e-12);
            total += own - ds + d * (side.theta[i + 1] - side.theta[i]);
            total
        })
        .collect()
}

/// The lanes of a path at its grid times `t` about `axis`, for lanes up to
/// `widest = (left, right)` wide (0: none on that side): each side's
/// narrowing `λ` at a grid time from the tightest turn on that side in
/// the two intervals beside it ([`lane_scale`] of `κ w`, `κ` sampled at
/// the sub-steps below and the knots), so that between grid times too
/// `d κ λ < ` [`LANE_MARGIN`] for every `|d| ≤ w`, then ramped in and out
/// over [`RAMP`] widths per unit of `λ`; then `Θ = ∫ λ c dφ`
/// over 16 sub-steps per piece between the path's knots (each weighted by
/// the mean share `c` of the motion across the axis at its ends: the
/// lane's length `S − d Θ` is then right to first order in `d` on a path
/// that climbs, exact on one in a plane across the axis), and `λ κ`.
pub fn lane_nodes(track: &Track, t: &[f64], axis: DVec3, widest: (f64, f64)) -> LaneNodes {
    let n = t.len();
    // per interval: the turning of each sub-step (its mid time) and the
    // tightest curvature on each side
    let mut steps: Vec<Vec<(f64, f64)>> = Vec::with_capacity(n.saturating_sub(1));
    let (mut kl, mut kr) = (vec![0.0f64; n.max(1) - 1], vec![0.0f64; n.max(1) - 1]);
    for (i, w) in t.windows(2).enumerate() {
        let mut cuts = vec![w[0]];
        cuts.extend(track.knots_within(w[0], w[1]));
        cuts.push(w[1]);
        let mut these = vec![];
        let mut note = |x: f64, before: bool| {
            let k = curvature(track, x, axis, before);
            kl[i] = kl[i].max(k);
            kr[i] = kr[i].max(-k);
        };
        for c in cuts.windows(2) {
            if c[1] <= c[0] {
                continue;
            }
            note(c[0], false);
            note(c[1], true);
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
                if k < TURN_STEPS {
                    note(x, false);
                }
                let h = across(v, axis);
                let ch = share(v, h);
                let mid = x - 0.5 * (c[1] - c[0]) / TURN_STEPS as f64;
                these.push((mid, angle(prev, h, axis) * 0.5 * (prev_c + ch)));
                if h != DVec3::ZERO {
                    prev = h;
                    prev_c = ch;
                }
            }
        }
        steps.push(these);
    }
    // the path's length at the grid times, for the narrowing's ramps
    let mut s_at = vec![0.0f64; n];
    for i in 1..n {
        s_at[i] = s_at[i - 1] + crate::arclen::length_between(track, t[i - 1], t[i], 1e-10);
    }
    let side = |kmax: &[f64], w: f64| {
        let mut scale: Vec<f64> = (0..n)
            .map(|i| {
                let k = match (i.checked_sub(1).and_then(|j| kmax.get(j)), kmax.get(i)) {
                    (Some(a), Some(b)) => a.max(*b),
                    (Some(a), None) | (None, Some(a)) => *a,
                    (None, None) => 0.0,
                };
                if w > 0.0 { lane_scale(k * w) } else { 1.0 }
            })
            .collect();
        // narrowing ramps in and out over `RAMP` lane widths of the path's
        // length per unit of λ (the lowest envelope that rises no faster),
        // so a lane drifts sideways at most 1/RAMP as fast as the path goes on
        if w > 0.0 {
            let rate = 1.0 / (RAMP * w);
            for i in 1..n {
                scale[i] = scale[i].min(scale[i - 1] + rate * (s_at[i] - s_at[i - 1]));
            }
            for i in (0..n.saturating_sub(1)).rev() {
                scale[i] = scale[i].min(scale[i + 1] + rate * (s_at[i + 1] - s_at[i]));
            }
        }
        let mut theta = Vec::with_capacity(n);
        let mut total = 0.0;
        theta.push(0.0);
        for (i, these) in steps.iter().enumerate() {
            for &(mid, dth) in these {
                let f = ((mid - t[i]) / (t[i + 1] - t[i])).clamp(0.0, 1.0);
                total += (scale[i] + (scale[i + 1] - scale[i]) * f) * dth;
            }
            theta.push(total);
        }
        let kappa = (0..n)
            .map(|i| scale[i] * curvature(track, t[i], axis, i + 1 == n))
            .collect();
        let mut slot = Vec::with_capacity(n);
        slot.push(0u32);
        for i in 1..n {
            slot.push(slot[i - 1] + u32::from(scale[i] != scale[i - 1]));
        }
        SideNodes {
            theta,
            kappa,
            scale,
            slot,
        }
    };
    let (left, right) = (side(&kl, widest.0), side(&kr, widest.1));
    LaneNodes {
        t: t.to_vec(),
        length: s_at,
        left,
        right,
    }
}

/// The share of the motion across the axis, `|v_across| / |v|` (1 where
/// the path stops).
fn share(v: DVec4, h: DVec3) -> f64 {
    let l = v.length();
    if l > 0.0 { h.length() / l } else { 1.0 }
}

/// How gradually a side's lanes narrow: λ changes by at most 1 over this
/// many widths of the widest lane along the path (the lanes drift sideways
/// at most a quarter as fast as the path goes on, which on the inside
/// of a tight turn can be faster than they go on).
pub const RAMP: f64 = 4.0;

/// Sub-steps per piece of the turning tables (the turning between two is
/// the angle between their tangents, well under half a turn; a tangent
/// that jumps at a corner, or flips through a cusp at a knot, adds
/// nothing: the lane's two sides do not join there).
const TURN_STEPS: usize = 16;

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

/// The lane `p + d λ n` of a track as a [`Path`], for the exact lane
/// reference (its length by quadrature of `|q'|`, `q' = p' + d λ n' + d λ'
/// n`): `λ` the narrowing of [`LaneNodes`] (1 without).
pub struct LaneCurve<'a> {
    /// The path.
    pub track: &'a Track,
    /// The offset.
    pub d: f64,
    /// The turning axis.
    pub axis: DVec3,
    /// The path's lanes (their narrowing), if any.
    pub nodes: Option<&'a LaneNodes>,
}

impl LaneCurve<'_> {
    /// `t` with the grid times where the narrowing bends, sorted.
    fn with_grid(&self, mut t: Vec<f64>) -> Vec<f64> {
        if let Some(nodes) = self.nodes {
            t.extend(&nodes.t);
            t.sort_by(f64::total_cmp);
            t.dedup();
        }
        t
    }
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
        let (lam, dlam) = match self.nodes {
            Some(nodes) => {
                // (at a grid time from the left: the interval before it)
                let x = if before {
                    t - 1e-12 * t.abs().max(1.0)
                } else {
                    t
                };
                (nodes.scale_at(self.d, t), nodes.scale_rate(self.d, x))
            }
            None => (1.0, 0.0),
        };
        let w = self.d * lam;
        (
            p + (n * w).extend(0.0),
            v + (dn * w + n * (self.d * dlam)).extend(0.0),
        )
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
        self.with_grid(self.track.breaks())
    }
    fn knots(&self) -> Vec<f64> {
        self.with_grid(self.track.knots())
    }
}
