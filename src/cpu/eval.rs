//! Mirror of `shaders/eval.wgsl`: the same per-invocation functions in f32.

use crate::error::Result;
use crate::packed::batch::{Batch, Query, Samples};
use crate::packed::layout::{
    EXTRAP_LINEAR, PackedGrid, PackedQuery, PackedSegment, PackedTrack, QUERY_REVERSED, ROT_MASK,
    ROT_NLERP, ROT_SHIFT, ROT_SLERP, ROT_SQUAD, TRACK_STEP,
};
use glam::Vec4;

/// A value and its time derivative (WGSL `Sample`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Value.
    pub value: Vec4,
    /// d/dt (or d/du for curves).
    pub deriv: Vec4,
}

/// WGSL `time_diff`: `(q_hi − r_hi) + (q_lo − r_lo)`.
#[inline]
pub fn time_diff(q_hi: f32, q_lo: f32, r_hi: f32, r_lo: f32) -> f32 {
    (q_hi - r_hi) + (q_lo - r_lo)
}

/// |v| as the mirrors compute it: `√((x² + z²) + (y² + w²))` (glam's
/// order on x86-64, fixed here so that every platform and every lane
/// layout gives the same bits).
#[inline]
pub fn norm(v: Vec4) -> f32 {
    ((v.x * v.x + v.z * v.z) + (v.y * v.y + v.w * v.w)).sqrt()
}

/// WGSL `bezier_eval`: the segment at `u` in Bernstein form and d/du.
#[inline]
pub fn bezier_eval(s: &PackedSegment, u: f32) -> Sample {
    let (x0, x1, x2, x3) = (
        Vec4::from_array(s.x0),
        Vec4::from_array(s.x1),
        Vec4::from_array(s.x2),
        Vec4::from_array(s.x3),
    );
    let v = 1.0 - u;
    let b0 = v * v * v;
    let b1 = 3.0 * v * v * u;
    let b2 = 3.0 * v * u * u;
    let b3 = u * u * u;
    let value = x0 * b0 + x1 * b1 + x2 * b2 + x3 * b3;
    let deriv = 3.0 * ((x1 - x0) * (v * v) + (x2 - x1) * (2.0 * v * u) + (x3 - x2) * (u * u));
    Sample { value, deriv }
}

/// The rotation interpolant of a packed track's `ROT_*` kind.
#[inline]
fn rotation_kind(kind: u32) -> crate::rotation::RotationInterpolation {
    use crate::rotation::RotationInterpolation as R;
    match kind {
        ROT_SLERP => R::Slerp,
        ROT_NLERP => R::Nlerp,
        ROT_SQUAD => R::Squad,
        _ => R::CubicSpline,
    }
}

/// WGSL `rotation_eval`: the rotation segment at `u` (the same formulas,
/// [`crate::rotation::eval_generic`], over f32 dual numbers): the unit
/// quaternion and the world-frame angular velocity per unit of `u`.
pub fn rotation_eval(s: &PackedSegment, u: f32, kind: u32) -> Sample {
    use crate::rotation::{Dual, conj, eval_generic, qmul};
    let x = [s.x0, s.x1, s.x2, s.x3].map(|v| v.map(Dual::constant));
    let q = eval_generic(rotation_kind(kind), &x, Dual::var(u));
    let (v, d) = (q.map(|c| c.v), q.map(|c| c.d));
    let w = qmul(d, conj(v));
    Sample {
        value: Vec4::from_array(v),
        deriv: Vec4::new(2.0 * w[0], 2.0 * w[1], 2.0 * w[2], 0.0),
    }
}

/// WGSL `find_segment`: the last segment of `tr` whose start is ≤ the time.
#[inline]
pub fn find_segment(tr: &PackedTrack, segments: &[PackedSegment], q_hi: f32, q_lo: f32) -> usize {
    let mut lo = tr.first_segment as usize;
    let mut hi = lo + tr.segment_count as usize;
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if time_diff(q_hi, q_lo, segments[mid].t_hi, segments[mid].t_lo) >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Grid samples `0 .. inner` (at `k × (step.0 + step.1)` after the first
/// key) of a track walked through its segments in time order: yields
/// `(segment, k0, k1)` for each segment holding samples `k0 .. k1`, in
/// order, the ranges covering `0 .. inner` (none for a track without
/// segments). Sample `k` goes to the segment [`find_segment`] would pick
/// (the count before the next key estimated, then settled with its
/// comparison), without a search per sample.
pub struct GridWalk<'a> {
    segs: &'a [PackedSegment],
    seg: usize,
    end: usize,
    step: (f32, f32),
    total: f64,
    inner: usize,
    k: usize,
}

impl<'a> GridWalk<'a> {
    /// The walk of track `tr` (segments `segs`) with grid step `step`.
    #[inline(always)]
    pub fn new(
        tr: &PackedTrack,
        segs: &'a [PackedSegment],
        step: (f32, f32),
        inner: usize,
    ) -> Self {
        let seg = tr.first_segment as usize;
        Self {
            segs,
            seg,
            end: seg + tr.segment_count as usize,
            step,
            total: step.0 as f64 + step.1 as f64,
            inner,
            k: 0,
        }
    }
}

impl Iterator for GridWalk<'_> {
    type Item = (usize, usize, usize);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        let (seg, k, inner) = (self.seg, self.k, self.inner);
        if seg >= self.end || k >= inner {
            return None;
        }
        let (s_hi, s_lo) = self.step;
        // the samples before the next segment's start: estimated, then
        // settled with the same comparison the search makes
        let k1 = if seg + 1 < self.end && self.total > 0.0 {
            let nx = &self.segs[seg + 1];
            let est = ((nx.t_hi as f64 + nx.t_lo as f64) / self.total)
                .ceil()
                .clamp(k as f64, inner as f64) as usize;
            let before = |k: usize| {
                // (k < 2³¹: through i32, the same value without the slow
                // conversion of an unsigned 64-bit integer)
                let kf = k as i32 as f32;
                time_diff(kf * s_hi, kf * s_lo, nx.t_hi, nx.t_lo) < 0.0
            };
            let mut e = est;
            while e > k && !before(e - 1) {
                e -= 1;
            }
            while e < inner && before(e) {
                e += 1;
            }
            e
        } else {
            inner
        };
        self.seg += 1;
        self.k = k1;
        Some((seg, k, k1))
    }
}

/// Past an end of track `tr`: the end value `end` moved `dt` along `slope`
/// when the track extrapolates linearly, else held.
fn extrapolate(tr: &PackedTrack, end: Vec4, slope: [f32; 4], dt: f32) -> Sample {
    if tr.extrapolation == EXTRAP_LINEAR {
        let slope = Vec4::from_array(slope);
        Sample {
            value: end + slope * dt,
            deriv: slope,
        }
    } else {
        Sample {
            value: end,
            deriv: Vec4::ZERO,
        }
    }
}

/// WGSL `eval_track`: track `ti` at time `q_hi + q_lo` after its first key.
pub fn eval_track(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: usize,
    q_hi: f32,
    q_lo: f32,
) -> Sample {
    eval_track_by(tracks, segments, ti, (q_hi, q_lo), segment_eval)
}

/// [`eval_track`]'s value alone, for callers that need no derivative (a
/// skeleton's poses): inside the keys a rotation segment by the same
/// formulas in plain f32 (no dual numbers), any other by its Bernstein sum.
/// The same value as [`eval_track`]'s, bit for bit (a rotation's
/// operations are those of the dual numbers' value parts; tested on every
/// piecewise interpolant and rotation kind).
pub fn eval_track_value(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: usize,
    q_hi: f32,
    q_lo: f32,
) -> Vec4 {
    eval_track_by(tracks, segments, ti, (q_hi, q_lo), segment_value).value
}

/// [`eval_track`] with `seg` evaluating the segment that holds the time.
#[inline(always)]
fn eval_track_by(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: usize,
    (q_hi, q_lo): (f32, f32),
    seg: impl Fn(&PackedTrack, &PackedSegment, f32) -> Sample,
) -> Sample {
    let tr = &tracks[ti];
    let zero = Vec4::ZERO;
    let start = Vec4::from_array(tr.start_value);
    if tr.segment_count == 0 {
        return Sample {
            value: start,
            deriv: zero,
        };
    }
    let rel = q_hi + q_lo;
    if rel < 0.0 {
        return extrapolate(tr, start, tr.start_slope, rel);
    }
    let end = Vec4::from_array(tr.end_value);
    let past = time_diff(q_hi, q_lo, tr.duration_hi, tr.duration_lo);
    if past > 0.0 {
        return extrapolate(tr, end, tr.end_slope, past);
    }
    if tr.flags & TRACK_STEP != 0 && past >= 0.0 {
        return Sample {
            value: end,
            deriv: zero,
        };
    }
    let lo = find_segment(tr, segments, q_hi, q_lo);
    let s = &segments[lo];
    let u = (time_diff(q_hi, q_lo, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
    seg(tr, s, u)
}

/// The value of segment `s` of track `tr` at `u` (derivative zero): a
/// step's key, a rotation by [`crate::rotation::eval_generic`] in f32, a
/// cubic by its Bernstein sum.
#[inline]
fn segment_value(tr: &PackedTrack, s: &PackedSegment, u: f32) -> Sample {
    let kind = (tr.flags >> ROT_SHIFT) & ROT_MASK;
    let value = if tr.flags & TRACK_STEP != 0 {
        Vec4::from_array(s.x0)
    } else if kind != 0 {
        let x = [s.x0, s.x1, s.x2, s.x3];
        Vec4::from_array(crate::rotation::eval_generic(rotation_kind(kind), &x, u))
    } else {
        bezier_eval(s, u).value
    };
    Sample {
        value,
        deriv: Vec4::ZERO,
    }
}

/// WGSL `segment_eval`: segment `s` of track `tr` at `u` in [0, 1],
/// derivatives per unit of time; a step track's segment is its key's value
/// bit for bit, derivative zero.
#[inline]
pub fn segment_eval(tr: &PackedTrack, s: &PackedSegment, u: f32) -> Sample {
    if tr.flags & TRACK_STEP != 0 {
        return Sample {
            value: Vec4::from_array(s.x0),
            deriv: Vec4::ZERO,
        };
    }
    let kind = (tr.flags >> ROT_SHIFT) & ROT_MASK;
    let r = if kind != 0 {
        rotation_eval(s, u, kind)
    } else {
        bezier_eval(s, u)
    };
    Sample {
        value: r.value,
        deriv: r.deriv * s.inv_dt,
    }
}

/// WGSL `grid_time_of`: grid sample `k` of `grids[ti].samples` on track
/// `ti` as a two-float time after its first key (the last exactly on the
/// last key).
#[inline]
pub fn grid_time(tracks: &[PackedTrack], grids: &[PackedGrid], ti: usize, k: u32) -> (f32, f32) {
    let g = &grids[ti];
    if k + 1 == g.samples && k > 0 {
        (tracks[ti].duration_hi, tracks[ti].duration_lo)
    } else {
        (k as f32 * g.step[0], k as f32 * g.step[1])
    }
}

/// Grid sample `flat` (track-major): track `flat / samples`, sample
/// `flat % samples`, by [`eval_track`] (what the walking `grid` kernels
/// give; `grids` of `samples` each, [`Batch::grids`]).
pub fn grid_sample(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    grids: &[PackedGrid],
    samples: u32,
    flat: u32,
) -> Sample {
    let ti = (flat / samples) as usize;
    let (q_hi, q_lo) = grid_time(tracks, grids, ti, flat % samples);
    eval_track(tracks, segments, ti, q_hi, q_lo)
}

/// WGSL `query` for one packed query.
pub fn query_sample(tracks: &[PackedTrack], segments: &[PackedSegment], q: &PackedQuery) -> Sample {
    let mut r = eval_track(tracks, segments, q.track as usize, q.t_hi, q.t_lo);
    if q.flags & QUERY_REVERSED != 0 {
        r.deriv = -r.deriv;
    }
    r
}

fn collect(n: usize, derivative: bool, f: impl Fn(usize) -> Sample) -> Result<Samples> {
    let mut out = Samples {
        values: crate::error::try_vec(n, "CPU mirror results")?,
        derivs: crate::error::try_vec(if derivative { n } else { 0 }, "CPU mirror derivatives")?,
    };
    for i in 0..n {
        let s = f(i);
        out.values.push(s.value.to_array());
        if derivative {
            out.derivs.push(s.deriv.to_array());
        }
    }
    Ok(out)
}

/// Every track at `samples` evenly spaced times over its keys
/// ([`Batch::grid_time`]), track-major: result `j * samples + k`.
///
/// Errors: [`crate::Error::TooManySamples`], [`crate::Error::HostMemory`].
pub fn grid(batch: &Batch, samples: usize, derivative: bool) -> Result<Samples> {
    let steps = batch.grids(samples)?;
    let n = batch.len() * samples;
    collect(n, derivative, |i| {
        grid_sample(
            &batch.tracks,
            &batch.segments,
            &steps,
            samples as u32,
            i as u32,
        )
    })
}

/// Each query's track at its time, in query order.
///
/// Errors: those of [`Batch::pack_queries`], [`crate::Error::HostMemory`].
pub fn queries(batch: &Batch, queries: &[Query], derivative: bool) -> Result<Samples> {
    let packed = batch.pack_queries(queries)?;
    collect(packed.len(), derivative, |i| {
        query_sample(&batch.tracks, &batch.segments, &packed[i])
    })
}
