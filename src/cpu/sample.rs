//! Mirror of `shaders/sample.wgsl`: σ(τ), table inversion, optional Newton
//! steps and the motion's position and velocity, in f32.

use super::eval::{Sample, eval_track, find_segment, grid_time, norm, segment_eval, time_diff};
use crate::packed::layout::{
    LOOP_PING_PONG, LOOP_REPEAT, PROFILE_EASE, PROFILE_SINE, PROFILE_TABLE, PackedAgent,
    PackedFrame, PackedProfile, PackedSampleQuery, PackedSegment, PackedTrack,
};
use glam::Vec4;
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

/// WGSL `arc_length`: ∫|p'| over `[t0, t0 + d]`, a panel per key segment,
/// from segment `seg` (the one holding `t0`); also |p'| at `t0 + d` from
/// the last panel's segment (the Newton step's speed).
pub fn arc_length(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: usize,
    seg: usize,
    t0: (f32, f32),
    d: f32,
) -> (f32, f32) {
    let tr = &tracks[ti];
    if tr.segment_count == 0 {
        return (0.0, 0.0);
    }
    let last = (tr.first_segment + tr.segment_count - 1) as usize;
    let mut seg = seg;
    let (mut a, mut acc) = (0.0f32, 0.0f32);
    loop {
        let s = &segments[seg];
        let end = time_diff(s.t_hi, s.t_lo, t0.0, t0.1) + s.dt;
        let b = end.min(d);
        if b > a {
            acc += gl5(tr, s, t0, a, b);
        }
        if end >= d || seg >= last {
            break;
        }
        a = b;
        seg += 1;
    }
    let s = &segments[seg];
    let u = (time_diff(t0.0, t0.1 + d, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
    (acc, norm(segment_eval(tr, s, u).deriv))
}

/// Everything the sample stage reads.
pub struct SampleInputs<'a> {
    /// Track headers (of the chunk).
    pub tracks: &'a [PackedTrack],
    /// Segments (of the chunk).
    pub segments: &'a [PackedSegment],
    /// Grid spacing for `entries` samples per track.
    pub steps: &'a [[f32; 2]],
    /// Tables, `entries` per track, from track `first` on.
    pub tables: &'a [f32],
    /// First track of `tables`.
    pub first: u32,
    /// Entries per table (K + 1).
    pub entries: u32,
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
}

/// WGSL `reparam`: track `ti` at τ under profile `profile`.
pub fn reparam(inp: &SampleInputs, ti: usize, profile: usize, tau: f32) -> Motion {
    let entries = inp.entries as usize;
    let base = (ti - inp.first as usize) * entries;
    let tab = &inp.tables[base..base + entries];
    let total = tab[entries - 1];
    let (s, s_dot) = sigma(&inp.profiles[profile], inp.points, tau);
    let goal = s * total;
    let (mut lo, mut hi) = (0usize, entries - 1);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if tab[mid] <= goal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (s0, s1) = (tab[lo], tab[lo + 1]);
    let frac = if s1 > s0 {
        ((goal - s0) / (s1 - s0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let t0 = grid_time(inp.tracks, inp.steps, inp.entries, ti, lo as u32);
    let t1 = grid_time(inp.tracks, inp.steps, inp.entries, ti, lo as u32 + 1);
    let width = time_diff(t1.0, t1.1, t0.0, t0.1);
    let mut d = frac * width;
    // the segment holding t0: every integral below starts there
    let tr = &inp.tracks[ti];
    // (searched only when the Newton steps need it)
    let seg = if tr.segment_count > 0 && inp.newton > 0 {
        find_segment(tr, inp.segments, t0.0, t0.1)
    } else {
        0
    };
    // Newton on the true curve: the fraction frac of the interval's arc
    let goal = if inp.newton > 0 {
        frac * arc_length(inp.tracks, inp.segments, ti, seg, t0, width).0
    } else {
        0.0
    };
    let (mut lo_d, mut hi_d) = (0.0f32, width);
    for _ in 0..inp.newton {
        if total.is_nan() || total <= 0.0 {
            break;
        }
        let (arc, speed) = arc_length(inp.tracks, inp.segments, ti, seg, t0, d);
        let f = arc - goal;
        if f == 0.0 {
            break;
        }
        if f < 0.0 {
            lo_d = d;
        } else {
            hi_d = d;
        }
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
    Motion {
        value: r.value,
        dir,
        speed: total * s_dot,
    }
}

/// WGSL `sample` for one query: position, and velocity per unit of τ.
pub fn sample(inp: &SampleInputs, q: &PackedSampleQuery) -> Sample {
    let m = reparam(inp, q.track as usize, q.profile as usize, q.tau);
    Sample {
        value: m.value,
        deriv: m.dir * m.speed,
    }
}

/// WGSL `agent_tau`: (τ, direction sign) of an agent at a frame time.
pub fn agent_tau(a: &PackedAgent, frame: &PackedFrame) -> (f32, f32) {
    let s = frame.time_hi - a.start_hi;
    let bb = s - frame.time_hi;
    let err = (frame.time_hi - (s - bb)) + (-a.start_hi - bb);
    let lo = err + (frame.time_lo - a.start_lo);
    if a.loop_mode != LOOP_REPEAT && a.loop_mode != LOOP_PING_PONG {
        return (((s + lo) * a.inv_duration).clamp(0.0, 1.0), 1.0);
    }
    let n = ((s + lo) * a.inv_duration).floor();
    let r = ((s - n * a.duration_hi) + lo) - n * a.duration_lo;
    let v = r * a.inv_duration;
    let m = n + v.floor();
    let x = v - v.floor();
    if a.loop_mode == LOOP_PING_PONG && m - 2.0 * (m * 0.5).floor() != 0.0 {
        return (1.0 - x, -1.0);
    }
    (x, 1.0)
}

/// WGSL `crowd` for one agent: position and heading.
pub fn crowd_agent(inp: &SampleInputs, a: &PackedAgent, frame: &PackedFrame) -> Sample {
    let (tau, sign) = agent_tau(a, frame);
    let m = reparam(inp, a.track as usize, a.profile as usize, tau);
    Sample {
        value: m.value,
        deriv: m.dir * sign,
    }
}

/// The sample stage on the CPU for a whole batch: `tables` as built by
/// [`crate::cpu::arclen::tables`] with `k`, in query order (velocities in
/// `derivs` when `velocity`).
///
/// Errors: [`crate::Error::BadQuery`], [`crate::Error::NonFiniteQuery`],
/// [`crate::Error::BadProfile`], [`crate::Error::TooManySamples`].
pub fn samples(
    batch: &crate::Batch,
    tables: &[f32],
    k: usize,
    profiles: &[crate::Profile],
    queries: &[PackedSampleQuery],
    newton: u32,
    velocity: bool,
) -> crate::Result<crate::Samples> {
    let entries = k.max(1) + 1;
    let steps = batch.grid_steps(entries)?;
    let (p, points) = crate::packed::pack_profiles(profiles)?;
    crate::packed::check_sample_queries(queries, batch.len(), p.len())?;
    let inp = SampleInputs {
        tracks: &batch.tracks,
        segments: &batch.segments,
        steps: &steps,
        tables,
        first: 0,
        entries: entries as u32,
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
