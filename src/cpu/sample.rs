//! Mirror of `shaders/sample.wgsl`: σ(τ), table inversion, optional Newton
//! steps and the motion's position and velocity, in f32; also the arcs
//! (`arc_length`, WGSL `shared/track.wgsl`) that the tables sum.

use super::eval::{Sample, eval_track, find_segment, grid_time, norm, segment_eval, time_diff};
use crate::packed::layout::{
    LOOP_PING_PONG, LOOP_REPEAT, PROFILE_EASE, PROFILE_SINE, PROFILE_TABLE, PackedAgent,
    PackedFrame, PackedGrid, PackedProfile, PackedSampleQuery, PackedSegment, PackedTrack,
    SIDE_NONE, SIDE_PLANE, SIDE_UP,
};
use glam::{Vec3, Vec4};
use std::f32::consts::PI;

/// WGSL `sigma`: (σ(τ), σ'(τ)).
pub fn sigma(p: &PackedProfile, points: &[[f32; 2]], tau: f32) -> (f32, f32) {
    let x = tau.clamp(0.0, 1.0);
    match p.kind {
        PROFILE_SINE => (
            ((x * PI - PI / 2.0).sin() + 1.0) / 2.0,
            PI / 2.0 * (x * PI - PI / 2.0).cos(),
        ),
        PROFILE_EASE => {
            let (a, b) = (p.ease_in, p.ease_out);
            let v = 2.0 / (1.0 + b - a);
            if x < a {
                (v * x * x / (2.0 * a), v * x / a)
            } else if x <= b {
                (v * a / 2.0 + v * (x - a), v)
            } else {
                (
                    1.0 - v * (1.0 - x) * (1.0 - x) / (2.0 * (1.0 - b)),
                    v * (1.0 - x) / (1.0 - b),
                )
            }
        }
        PROFILE_TABLE => {
            let mut lo = p.first_point as usize;
            let mut hi = lo + p.point_count as usize - 1;
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                if points[mid][0] <= x {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let (a, b) = (points[lo], points[lo + 1]);
            let slope = (b[1] - a[1]) / (b[0] - a[0]);
            (a[1] + (x - a[0]) * slope, slope)
        }
        _ => (x, 1.0),
    }
}

pub(crate) const GL_X: [f32; 5] = [-0.906_179_85, -0.538_469_3, 0.0, 0.538_469_3, 0.906_179_85];
pub(crate) const GL_W: [f32; 5] = [
    0.236_926_88,
    0.478_628_67,
    0.568_888_9,
    0.478_628_67,
    0.236_926_88,
];

/// WGSL `gl5`: ∫|p'| over `[t0 + a, t0 + b]` on segment `s` of track `tr`
/// (the nodes evaluated on the segment already loaded).
pub fn gl5(tr: &PackedTrack, s: &PackedSegment, t0: (f32, f32), a: f32, b: f32) -> f32 {
    let mut acc = 0.0;
    for k in 0..5 {
        let q_lo = t0.1 + a + (b - a) * (1.0 + GL_X[k]) * 0.5;
        let u = (time_diff(t0.0, q_lo, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
        acc += GL_W[k] * norm(segment_eval(tr, s, u).deriv);
    }
    acc * (b - a) * 0.5
}

/// WGSL `gl5_pieces`: [`gl5`] over `[t0 + a, t0 + b]` on segment `s`, a
/// panel per piece between its slow points ([`PackedSegment::slow`]).
#[inline(always)]
pub fn gl5_pieces(tr: &PackedTrack, s: &PackedSegment, t0: (f32, f32), a: f32, b: f32) -> f32 {
    let start = time_diff(s.t_hi, s.t_lo, t0.0, t0.1);
    let (mut lo, mut acc) = (a, 0.0f32);
    for &u in &s.slow[..2] {
        let x = start + u * s.dt;
        if x > lo && x < b {
            acc += gl5(tr, s, t0, lo, x);
            lo = x;
        }
    }
    acc + gl5(tr, s, t0, lo, b)
}

/// WGSL `arc_length`: ∫|p'| over `[t0, t0 + d]` (`d ≥ 0`), a panel per
/// piece between key segments' ends and their slow points, from segment
/// `seg` (the one holding `t0`). The tables sum these over their
/// intervals; the Newton steps use the same panels ([`gl5`]) on one piece.
pub fn arc_length(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: usize,
    seg: usize,
    t0: (f32, f32),
    d: f32,
) -> f32 {
    let tr = &tracks[ti];
    if tr.segment_count == 0 {
        return 0.0;
    }
    let last = (tr.first_segment + tr.segment_count - 1) as usize;
    let mut seg = seg;
    let (mut a, mut acc) = (0.0f32, 0.0f32);
    loop {
        let s = &segments[seg];
        let end = time_diff(s.t_hi, s.t_lo, t0.0, t0.1) + s.dt;
        let b = end.min(d);
        if b > a {
            acc += gl5_pieces(tr, s, t0, a, b);
        }
        if end >= d || seg >= last {
            break;
        }
        a = b;
        seg += 1;
    }
    acc
}

/// WGSL `speed_on`: |p'| at `t0 + x` on segment `s` of track `tr`.
#[inline(always)]
pub fn speed_on(tr: &PackedTrack, s: &PackedSegment, t0: (f32, f32), x: f32) -> f32 {
    let u = (time_diff(t0.0, t0.1 + x, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
    norm(segment_eval(tr, s, u).deriv)
}

/// WGSL `hermite_guess`: where the Newton steps start in a piece
/// `[0, width]` of arc `ds` whose speeds are `v0`, `v1` at its ends: the
/// fraction `frac` of the arc through the inverse of the piece's cubic
/// Hermite `S(t)` (slopes the speeds, each capped at three times the mean
/// so that it is monotone), by three safeguarded Newton steps on the cubic.
/// Exact where `|p'|` is a quadratic in `t`, off by O(width⁴) where it is
/// smooth (the straight line: O(width²)). The f32 twin of the f64 rule.
#[inline(always)]
pub fn hermite_guess(v0: f32, v1: f32, width: f32, ds: f32, frac: f32) -> f32 {
    (arc_inverse(v0 * width, v1 * width, ds, frac) * width)
        .max(0.0)
        .min(width)
}

/// WGSL `arc_inverse`: the `u` in [0, 1] where the cubic `S(u)` with
/// `S(0) = 0`, `S(1) = ds`, end slopes `d0`, `d1` (capped at `3 ds`)
/// reaches `frac · ds`; three Newton steps inside a shrinking bracket.
#[inline(always)]
pub fn arc_inverse(d0: f32, d1: f32, ds: f32, frac: f32) -> f32 {
    if ds.is_nan() || ds <= 0.0 {
        return frac;
    }
    let cap = 3.0 * ds;
    let a0 = if d0 >= 0.0 { d0.min(cap) / ds } else { 0.0 };
    let a1 = if d1 >= 0.0 { d1.min(cap) / ds } else { 0.0 };
    let (c1, c2, c3) = (a0, 3.0 - 2.0 * a0 - a1, a0 + a1 - 2.0);
    let (mut lo, mut hi, mut u) = (0.0f32, 1.0f32, frac);
    for _ in 0..3 {
        let f = ((c3 * u + c2) * u + c1) * u - frac;
        if f < 0.0 {
            lo = u;
        } else {
            hi = u;
        }
        let d = (3.0 * c3 * u + 2.0 * c2) * u + c1;
        let next = u - f / d;
        u = if d > 0.0 && next >= lo && next <= hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    u
}

/// Everything the sample stage reads.
pub struct SampleInputs<'a> {
    /// Track headers (of the chunk).
    pub tracks: &'a [PackedTrack],
    /// Segments (of the chunk).
    pub segments: &'a [PackedSegment],
    /// Each track's grid: spacing, table entries (K + 1) and the table's
    /// start ([`crate::Batch::grids_sized`]).
    pub steps: &'a [PackedGrid],
    /// Tables, from track `first` on: track `j`'s at
    /// `steps[j].table_base − steps[first].table_base`.
    pub tables: &'a [f32],
    /// First track of `tables`.
    pub first: u32,
    /// The lanes per table entry, `[Θ, λ κ, λ, slot]` left then right (laid
    /// out as `tables`; empty where no agent has an offset:
    /// [`crate::crowd::Crowd::turns`]).
    pub turns: &'a [[[f32; 4]; 2]],
    /// The narrowed lanes' own length corrections
    /// ([`crate::crowd::Crowd::lane_corrections`]): agent `a`'s slot `k >
    /// 0` at `a.lane_base + k − 1`.
    pub lane_lengths: &'a [f32],
    /// Profiles.
    pub profiles: &'a [PackedProfile],
    /// Profile table points.
    pub points: &'a [[f32; 2]],
    /// Newton steps.
    pub newton: u32,
}

/// WGSL `Motion`: a point of the motion, its unit tangent, and the speed
/// along it per unit of τ (L σ'(τ)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Position.
    pub value: Vec4,
    /// Unit tangent (zero where the curve has none).
    pub dir: Vec4,
    /// L σ'(τ).
    pub speed: f32,
    /// The lane's narrowing here (1 on the path itself and on lanes that
    /// are not narrowed).
    pub scale: f32,
    /// The parts of the lane's own velocity per unit of time: `(|p'|, lane
    /// λ κ |p'|, lane dλ/dt)` — along the path's unit tangent, against its
    /// turning ([`turned`]) and along its left normal (`(|p'|, 0, 0)` on
    /// the path itself).
    pub lean: [f32; 3],
}

/// The side of lane `lane` in [`SampleInputs::turns`]: 0 left (`lane >
/// 0`), 1 right.
#[inline]
fn side(lane: f32) -> usize {
    if lane > 0.0 { 0 } else { 1 }
}

/// A lane's own length correction at table entry `i` (the path's table
/// starting at `base`): 0 while its slot is 0, else its `slot`th from
/// `lane_base`.
#[inline]
fn lane_fix(inp: &SampleInputs, e: &[f32; 4], lane_base: u32) -> f32 {
    let k = e[3] as u32;
    if k == 0 {
        return 0.0;
    }
    inp.lane_lengths[(lane_base + k - 1) as usize]
}

/// WGSL `lane_entry`: table entry `i` of lane `lane` (`S_i − lane Θ_i`
/// and the lane's own correction where it narrows; the path's own on lane
/// 0).
#[inline]
fn lane_entry(inp: &SampleInputs, base: usize, i: usize, (lane, lane_base): (f32, u32)) -> f32 {
    if lane == 0.0 {
        return inp.tables[base + i];
    }
    let e = &inp.turns[base + i][side(lane)];
    inp.tables[base + i] - lane * e[0] + lane_fix(inp, e, lane_base)
}

/// WGSL `lane_arc`: the path's arc `x` in `[0, ds]` from the start of
/// table interval `i` (entry `at`) where lane `lane` has gone `r` of
/// its own length: `x − lane (Θ(x) − Θ_i) + c x / ds = r`, `Θ` the cubic
/// Hermite in arc length of the interval's end turnings and their rates,
/// `c` the lane's own correction across the interval (where it narrows),
/// by four Newton steps kept inside the bracket from `x = ds · frac`.
pub fn lane_arc(
    inp: &SampleInputs,
    at: usize,
    (lane, lane_base): (f32, u32),
    (ds, r, frac): (f32, f32, f32),
) -> f32 {
    if ds.is_nan() || ds <= 0.0 {
        return 0.0;
    }
    let (e0, e1) = (&inp.turns[at][side(lane)], &inp.turns[at + 1][side(lane)]);
    let dth = e1[0] - e0[0];
    // (the lane's own correction, linear across the interval)
    let drift = (lane_fix(inp, e1, lane_base) - lane_fix(inp, e0, lane_base)) / ds;
    let (mut lo, mut hi, mut x) = (0.0f32, ds, frac * ds);
    for _ in 0..4 {
        let u = x / ds;
        let u2 = u * u;
        let th = dth * (3.0 * u2 - 2.0 * u2 * u)
            + ds * (e0[1] * (u2 * u - 2.0 * u2 + u) + e1[1] * (u2 * u - u2));
        let dthdx = (dth * (6.0 * u - 6.0 * u2)) / ds
            + e0[1] * (3.0 * u2 - 4.0 * u + 1.0)
            + e1[1] * (3.0 * u2 - 2.0 * u);
        let f = x - lane * th + drift * x - r;
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let dfdx = 1.0 - lane * dthdx + drift;
        let next = x - f / dfdx;
        x = if dfdx > 0.0 && next >= lo && next <= hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    x
}

/// WGSL `reparam`: track `ti` at τ under profile `profile`, on the lane
/// `lane.0` to its left (0: the track itself) whose own corrections start
/// at `lane.1` ([`SampleInputs::lane_lengths`]).
pub fn reparam(
    inp: &SampleInputs,
    ti: usize,
    profile: usize,
    tau: f32,
    lane_of: (f32, u32),
) -> Motion {
    let lane = lane_of.0;
    let g = &inp.steps[ti];
    let entries = g.samples as usize;
    let base = g
        .table_base
        .wrapping_sub(inp.steps[inp.first as usize].table_base) as usize;
    let tab = &inp.tables[base..base + entries];
    let total = lane_entry(inp, base, entries - 1, lane_of);
    let (s, s_dot) = sigma(&inp.profiles[profile], inp.points, tau);
    let goal = s * total;
    let (mut lo, mut hi) = (0usize, entries - 1);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if lane_entry(inp, base, mid, lane_of) <= goal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (s0, s1) = (tab[lo], tab[lo + 1]);
    let mut frac = 0.0;
    if lane == 0.0 {
        if s1 > s0 {
            frac = ((goal - s0) / (s1 - s0)).clamp(0.0, 1.0);
        }
    } else {
        // the lane's fraction of its own interval, then the path's arc there
        let (l0, l1) = (
            lane_entry(inp, base, lo, lane_of),
            lane_entry(inp, base, lo + 1, lane_of),
        );
        if l1 > l0 {
            let lf = ((goal - l0) / (l1 - l0)).clamp(0.0, 1.0);
            let ds = s1 - s0;
            if ds > 0.0 {
                let x = lane_arc(inp, base + lo, lane_of, (ds, lf * (l1 - l0), lf));
                frac = (x / ds).clamp(0.0, 1.0);
            }
        }
    }
    let t0 = grid_time(inp.tracks, inp.steps, ti, lo as u32);
    let t1 = grid_time(inp.tracks, inp.steps, ti, lo as u32 + 1);
    let width = time_diff(t1.0, t1.1, t0.0, t0.1);
    let mut d = frac * width;
    if inp.newton > 0 && total > 0.0 {
        d = newton_in_interval(inp, ti, t0, width, (s0, s1), frac);
    }
    // at the interval's end, its exact time (t0 + width may round past it)
    let r = if d >= width {
        eval_track(inp.tracks, inp.segments, ti, t1.0, t1.1)
    } else {
        eval_track(inp.tracks, inp.segments, ti, t0.0, t0.1 + d)
    };
    let speed = norm(r.deriv);
    let dir = if speed > 0.0 {
        r.deriv / speed
    } else {
        Vec4::ZERO
    };
    // the lane's narrowing at the point and its turning rate λ κ: linear
    // in time across the interval; the lane's velocity from them
    // (q = p + lane λ n: q' = p' + lane λ n' + lane λ' n)
    let (scale, lean) = if lane == 0.0 {
        (1.0, [speed, 0.0, 0.0])
    } else {
        let (e0, e1) = (
            inp.turns[base + lo][side(lane)],
            inp.turns[base + lo + 1][side(lane)],
        );
        let (f, rate) = if width > 0.0 {
            ((d / width).clamp(0.0, 1.0), (e1[2] - e0[2]) / width)
        } else {
            (0.0, 0.0)
        };
        let bend = e0[1] + (e1[1] - e0[1]) * f;
        (
            e0[2] + (e1[2] - e0[2]) * f,
            [speed, lane * bend * speed, lane * rate],
        )
    };
    Motion {
        value: r.value,
        dir,
        speed: total * s_dot,
        scale,
        lean,
    }
}

/// WGSL `reparam`'s Newton steps (with `inp.newton > 0` and a track of
/// positive length): the offset from `t0` of the point `frac` of the way
/// along the arc of table interval `[t0, t0 + width]` (entries `s0`,
/// `s1`), found in the key segment's piece of the interval that holds it.
fn newton_in_interval(
    inp: &SampleInputs,
    ti: usize,
    t0: (f32, f32),
    width: f32,
    (s0, s1): (f32, f32),
    frac: f32,
) -> f32 {
    let (tr, segments) = (&inp.tracks[ti], inp.segments);
    // the table holds true arc lengths: the arc still to go from t0
    let goal_arc = frac * (s1 - s0);
    let last = (tr.first_segment + tr.segment_count - 1) as usize;
    let mut seg = find_segment(tr, segments, t0.0, t0.1);
    // the pieces end at key segments' ends and at their slow points; `k`
    // is the next slow point of `seg` to look at
    let (mut a, mut before, mut k) = (0.0f32, 0.0f32, 0usize);
    let (b, piece) = loop {
        let s = &segments[seg];
        let start = time_diff(s.t_hi, s.t_lo, t0.0, t0.1);
        let seg_end = start + s.dt;
        let mut end = seg_end;
        let mut at_slow = false;
        while k < 2 {
            let x = start + s.slow[k] * s.dt;
            if x > a && x < seg_end {
                (end, at_slow) = (x, true);
                break;
            }
            k += 1;
        }
        let b = end.min(width);
        if end >= width || (!at_slow && seg >= last) {
            break (b, ((s1 - s0) - before).max(0.0));
        }
        let arc = if b > a { gl5(tr, s, t0, a, b) } else { 0.0 };
        if before + arc >= goal_arc {
            break (b, arc);
        }
        before += arc;
        a = b;
        if at_slow {
            k += 1;
        } else {
            seg += 1;
            k = 0;
        }
    };
    let s = &segments[seg];
    let goal = goal_arc - before;
    let pf = if piece > 0.0 {
        (goal / piece).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (v0, v1) = (speed_on(tr, s, t0, a), speed_on(tr, s, t0, b));
    let mut d = a + hermite_guess(v0, v1, b - a, piece, pf);
    // safeguarded: the arc from a minus the goal changes sign in [lo_d, hi_d]
    let (mut lo_d, mut hi_d) = (a, b);
    for _ in 0..inp.newton {
        let arc = if d > a { gl5(tr, s, t0, a, d) } else { 0.0 };
        let f = arc - goal;
        if f == 0.0 {
            break;
        }
        if f < 0.0 {
            lo_d = d;
        } else {
            hi_d = d;
        }
        let speed = speed_on(tr, s, t0, d);
        let next = d - f / speed;
        if next == d {
            break;
        }
        d = if speed > 0.0 && next >= lo_d && next <= hi_d {
            next
        } else {
            0.5 * (lo_d + hi_d)
        };
    }
    d
}

/// WGSL `sample` for one query: position, and velocity per unit of τ.
pub fn sample(inp: &SampleInputs, q: &PackedSampleQuery) -> Sample {
    let m = reparam(inp, q.track as usize, q.profile as usize, q.tau, (0.0, 0));
    Sample {
        value: m.value,
        deriv: m.dir * m.speed,
    }
}

/// WGSL `agent_tau`: (τ, direction sign) of an agent at a frame time.
pub fn agent_tau(a: &PackedAgent, frame: &PackedFrame) -> (f32, f32) {
    let (tau, sign, _) = agent_leg(a, frame);
    (tau, sign)
}

/// WGSL `agent_leg`: (τ, direction sign, whole legs walked before this
/// one: passes of a loop, legs of a ping-pong; 0 for once) of an agent at
/// a frame time.
pub fn agent_leg(a: &PackedAgent, frame: &PackedFrame) -> (f32, f32, f32) {
    let s = frame.time_hi - a.start_hi;
    let bb = s - frame.time_hi;
    let err = (frame.time_hi - (s - bb)) + (-a.start_hi - bb);
    let lo = err + (frame.time_lo - a.start_lo);
    if a.loop_mode != LOOP_REPEAT && a.loop_mode != LOOP_PING_PONG {
        return (((s + lo) * a.inv_duration).clamp(0.0, 1.0), 1.0, 0.0);
    }
    let n = ((s + lo) * a.inv_duration).floor();
    let r = ((s - n * a.duration_hi) + lo) - n * a.duration_lo;
    let v = r * a.inv_duration;
    let m = n + v.floor();
    let x = v - v.floor();
    if a.loop_mode == LOOP_PING_PONG && m - 2.0 * (m * 0.5).floor() != 0.0 {
        return (1.0 - x, -1.0, m);
    }
    (x, 1.0, m)
}

/// WGSL `crowd` for one agent: position and heading.
pub fn crowd_agent(inp: &SampleInputs, a: &PackedAgent, frame: &PackedFrame) -> Sample {
    let (tau, sign) = agent_tau(a, frame);
    let lane = if a.side != SIDE_NONE { a.offset } else { 0.0 };
    let m = reparam(
        inp,
        a.track as usize,
        a.profile as usize,
        tau,
        (lane, a.lane_base),
    );
    // (the lane is the path's: to its left both ways)
    let n = left_of(m.dir, a, frame);
    let mut h = m.dir;
    if lane != 0.0 {
        // the lane's own tangent (the path's where it is zero)
        let g = m.dir * m.lean[0] - turned(m.dir, a, frame) * m.lean[1] + n * m.lean[2];
        let l = norm(g);
        if l > 0.0 {
            h = g / l;
        }
    }
    Sample {
        value: m.value + n * (lane * m.scale),
        deriv: h * sign,
    }
}

/// WGSL `turned`: `n' = −κ |p'| turned(h)` for the path's unit tangent
/// `h` and its turning rate `κ` ([`SampleInputs::turns`]): `h` itself in
/// 2-D; for [`SIDE_UP`] `h` across `up` over its squared length (`κ`
/// weighs the turning about `up` by that length); zero where `h` is along
/// `up` or zero.
pub fn turned(h: Vec4, a: &PackedAgent, frame: &PackedFrame) -> Vec4 {
    if a.side == SIDE_UP {
        let u = Vec4::from_array(frame.up);
        let c = h - u * h.dot(u);
        let l2 = c.dot(c);
        return if l2 > 0.0 { c / l2 } else { Vec4::ZERO };
    }
    h
}

/// WGSL `left_of`: the unit normal to the left of the path's tangent `h`
/// (a unit vector or zero) for agent `a`'s side: for [`SIDE_PLANE`]
/// `(−h.y, h.x)`, for [`SIDE_UP`] `up × h` over its length; zero where `h`
/// is along `up` or zero, and for agents without a side.
pub fn left_of(h: Vec4, a: &PackedAgent, frame: &PackedFrame) -> Vec4 {
    if a.side == SIDE_PLANE {
        return Vec4::new(-h.y, h.x, 0.0, 0.0);
    }
    if a.side == SIDE_UP {
        let u = frame.up;
        let c = Vec3::new(
            u[1] * h.z - u[2] * h.y,
            u[2] * h.x - u[0] * h.z,
            u[0] * h.y - u[1] * h.x,
        );
        let l = (c.x * c.x + c.y * c.y + c.z * c.z).sqrt();
        if l > 0.0 {
            return (c / l).extend(0.0);
        }
    }
    Vec4::ZERO
}

/// `p` moved `a.offset · scale` (the lane narrowed by `scale`) along
/// [`left_of`] the path's tangent `h`.
pub fn sideways(p: Vec4, h: Vec4, a: &PackedAgent, frame: &PackedFrame, scale: f32) -> Vec4 {
    p + left_of(h, a, frame) * (a.offset * scale)
}

/// The sample stage on the CPU for a whole batch: `tables` as built by
/// [`crate::cpu::arclen::tables`] with `k`, in query order (velocities in
/// `derivs` when `velocity`).
///
/// Errors: [`crate::Error::BadQuery`], [`crate::Error::NonFiniteQuery`],
/// [`crate::Error::BadProfile`], [`crate::Error::TooManySamples`],
/// [`crate::Error::Usage`] for tables of another length.
pub fn samples(
    batch: &crate::Batch,
    tables: &[f32],
    k: usize,
    profiles: &[crate::Profile],
    queries: &[PackedSampleQuery],
    newton: u32,
    velocity: bool,
) -> crate::Result<crate::Samples> {
    let grids = batch.grids(k.max(1) + 1)?;
    samples_on(batch, &grids, tables, profiles, queries, (newton, velocity))
}

/// [`samples`] on tables of any size per track: `grids` from
/// [`crate::Batch::grids_sized`], `tables` from
/// [`crate::cpu::arclen::tables_on`] on them.
///
/// Errors: those of [`samples`].
pub fn samples_on(
    batch: &crate::Batch,
    grids: &[PackedGrid],
    tables: &[f32],
    profiles: &[crate::Profile],
    queries: &[PackedSampleQuery],
    (newton, velocity): (u32, bool),
) -> crate::Result<crate::Samples> {
    let entries: usize = grids.iter().map(|g| g.samples as usize).sum();
    if grids.len() != batch.len() || tables.len() != entries {
        return Err(crate::Error::Usage(format!(
            "{} table entries on {} grids for {} tracks: expected {entries}, one grid a track",
            tables.len(),
            grids.len(),
            batch.len()
        )));
    }
    let (p, points) = crate::packed::pack_profiles(profiles)?;
    crate::packed::check_sample_queries(queries, batch.len(), p.len())?;
    let inp = SampleInputs {
        tracks: &batch.tracks,
        segments: &batch.segments,
        steps: grids,
        tables,
        first: 0,
        turns: &[],
        lane_lengths: &[],
        profiles: &p,
        points: &points,
        newton: newton.min(255),
    };
    let mut out = crate::Samples::default();
    for q in queries {
        let s = sample(&inp, q);
        out.values.push(s.value.to_array());
        if velocity {
            out.derivs.push(s.deriv.to_array());
        }
    }
    Ok(out)
}
