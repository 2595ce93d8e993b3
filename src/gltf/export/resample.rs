//! Resampling: keys placed by halving where what a client plays between
//! them is off (or at a fixed rate), measured as written in f32.

use super::keys::Keys;
use super::options::ExportOptions;
use crate::error::{Error, Result};
use glam::DVec4;

/// Key times for resampling `[a, b]`: every `1/rate`, or adaptively from
/// `start` (sorted, the ends included) by halving intervals where
/// `bad(lo, hi)` says the interpolant is off. Err: the count a rate asks
/// for, past [`MAX_RESAMPLED_KEYS`].
pub(super) fn resample_times(
    a: f64,
    b: f64,
    start: &[f64],
    rate: Option<f64>,
    bad: &dyn Fn(f64, f64) -> bool,
) -> std::result::Result<Vec<f64>, f64> {
    if let Some(r) = rate {
        let wanted = ((b - a) * r).ceil();
        // (also NaN: a range that overflows)
        if wanted.is_nan() || wanted > MAX_RESAMPLED_KEYS as f64 {
            return Err(wanted);
        }
        let n = (wanted as usize).max(1);
        return Ok((0..=n)
            .map(|i| {
                if i == n {
                    b
                } else {
                    a + (b - a) * i as f64 / n as f64
                }
            })
            .collect());
    }
    let mut out = vec![start[0]];
    let mut stack: Vec<(f64, f64, u32)> = start.windows(2).rev().map(|w| (w[0], w[1], 0)).collect();
    while let Some((lo, hi, depth)) = stack.pop() {
        let mid = 0.5 * (lo + hi);
        // (past the cap the intervals stay as they are: the measured
        // error then says the allowed one was not reached)
        let room = out.len() + stack.len() < MAX_RESAMPLED_KEYS;
        if room && depth < 40 && mid > lo && mid < hi && bad(lo, hi) {
            stack.push((mid, hi, depth + 1));
            stack.push((lo, mid, depth + 1));
        } else {
            out.push(hi);
        }
    }
    Ok(out)
}

/// The most keys a resampling writes for one channel: adaptively (the
/// error measured then says where the allowed one was not reached), or at
/// a `--rate` (more is refused).
pub const MAX_RESAMPLED_KEYS: usize = 1_000_000;

/// `v` as the f32 a glTF accessor holds, back in f64.
pub(super) fn f32_of(v: DVec4) -> DVec4 {
    v.as_vec4().as_dvec4()
}

/// `t` as an f32 key time, back in f64.
pub(super) fn t32(t: f64) -> f64 {
    t as f32 as f64
}

/// The interior points an interval is checked at (15, Chebyshev-spaced,
/// so the ends of the interval are watched closely).
pub(super) fn checks(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    (1..=15).map(move |i| {
        let x = 0.5 - 0.5 * (std::f64::consts::PI * i as f64 / 16.0).cos();
        lo + (hi - lo) * x
    })
}

/// The cubic Hermite through `(t0, p0, m0)` and `(t1, p1, m1)` at `t`.
pub(super) fn hermite(
    t0: f64,
    p0: DVec4,
    m0: DVec4,
    t1: f64,
    p1: DVec4,
    m1: DVec4,
    t: f64,
) -> DVec4 {
    let dt = t1 - t0;
    let u = (t - t0) / dt;
    let (u2, u3) = (u * u, u * u * u);
    p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
        + m0 * (dt * (u3 - 2.0 * u2 + u))
        + p1 * (-2.0 * u3 + 3.0 * u2)
        + m1 * (dt * (u3 - u2))
}

/// A curve to resample: its value and d/dt at a time (as vec4s), and the
/// error of a candidate value against it at that time.
pub(super) struct Source<'a> {
    /// the value and its d/dt (from the right at a key)
    pub(super) f: &'a dyn Fn(f64) -> (DVec4, DVec4),
    /// d/dt from the left, where it may differ (a corner at a key): the
    /// key's in-tangent; `None`: the same as `f`'s
    pub(super) before: Option<&'a dyn Fn(f64) -> DVec4>,
    pub(super) error: &'a dyn Fn(DVec4, f64) -> f64,
    /// Quaternions: each key in the hemisphere of the one before (q and
    /// −q are one rotation), and the Hermite normalised as glTF does.
    pub(super) rotation: bool,
}

impl Source<'_> {
    /// The CUBICSPLINE value between keys `(t0, k0)` and `(t1, k1)` at `t`.
    pub(super) fn cubic(
        &self,
        t0: f64,
        (p0, m0): (DVec4, DVec4),
        t1: f64,
        (p1, m1): (DVec4, DVec4),
        t: f64,
    ) -> DVec4 {
        let (p1, m1) = if self.rotation && p0.dot(p1) < 0.0 {
            (-p1, -m1)
        } else {
            (p1, m1)
        };
        let v = hermite(t0, p0, m0, t1, p1, m1, t);
        if self.rotation { v.normalize() } else { v }
    }
}

/// Resampled keys of `src` over `[a, b]`, `width` components written,
/// placed by halving from `start` until what a client plays between them
/// is within half of `max_error` at 15 interior points (or at `rate`); the
/// measured error is that of the keys as written (f32 times, values and
/// tangents), on 63 points an interval. CUBICSPLINE keys have `src`'s own
/// d/dt as tangents: the out-tangent from the right, the in-tangent from
/// the left, so that a corner at a key is kept, not chased by halving.
/// `linear`: LINEAR keys (values only), played as [`linear_played`].
pub(super) fn resampled(
    src: &Source,
    a: f64,
    b: f64,
    start: &[f64],
    width: usize,
    o: &ExportOptions,
    linear: bool,
) -> Result<Keys> {
    let f = src.f;
    // the key at t as the interval ending there sees it
    let key_in = |t: f64| {
        let (p, m) = f(t);
        (p, src.before.map_or(m, |b| b(t)))
    };
    // what the client plays between keys (t0, k0) and (t1, k1) at t
    let played = |t0: f64, k0: (DVec4, DVec4), t1: f64, k1: (DVec4, DVec4), t: f64| {
        if linear {
            linear_played(src.rotation, t0, k0.0, t1, k1.0, t)
        } else {
            src.cubic(t0, k0, t1, k1, t)
        }
    };
    let err = |lo: f64, hi: f64| {
        let (k0, k1) = (f(lo), key_in(hi));
        checks(lo, hi)
            .map(|t| (src.error)(played(lo, k0, hi, k1, t), t))
            .fold(0.0, f64::max)
    };
    let times = resample_times(a, b, start, o.rate, &|lo, hi| {
        err(lo, hi) > 0.5 * o.max_error
    })
    .map_err(|n| {
        Error::Usage(format!(
            "--rate {} asks for {n:e} keys over its {} s, past the limit of {MAX_RESAMPLED_KEYS} keys a channel; lower --rate",
            o.rate.unwrap_or_default(),
            b - a
        ))
    })?;
    let r32 = |(p, m): (DVec4, DVec4)| (f32_of(p), f32_of(m));
    let measured = times
        .windows(2)
        .map(|w| {
            let (k0, k1) = (r32(f(w[0])), r32(key_in(w[1])));
            let (a, b) = (t32(w[0]), t32(w[1]));
            (1..64)
                .map(|i| a + (b - a) * i as f64 / 64.0)
                .map(|t| (src.error)(played(a, k0, b, k1, t), t))
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    let cut = |v: DVec4| v.to_array()[..width].to_vec();
    let mut prev: Option<DVec4> = None;
    let mut elements = Vec::with_capacity(times.len() * if linear { 1 } else { 3 });
    for &t in &times {
        let (mut p, mut m) = f(t);
        let mut m_in = key_in(t).1;
        if src.rotation && prev.is_some_and(|q| q.dot(p) < 0.0) {
            (p, m, m_in) = (-p, -m, -m_in);
        }
        prev = Some(p);
        if linear {
            elements.push(cut(p));
        } else {
            elements.extend([cut(m_in), cut(p), cut(m)]);
        }
    }
    Ok(Keys {
        sampler: if linear { "LINEAR" } else { "CUBICSPLINE" },
        times,
        elements,
        exact: false,
        measured: Some(measured),
        resampled: true,
    })
}

/// What a client plays between LINEAR keys `(t0, p0)` and `(t1, p1)` at
/// `t`: the straight line, for rotations component-wise then normalised
/// (Blender's quaternion F-curves), `p1` taken in `p0`'s hemisphere.
pub(super) fn linear_played(
    rotation: bool,
    t0: f64,
    p0: DVec4,
    t1: f64,
    p1: DVec4,
    t: f64,
) -> DVec4 {
    let p1 = if rotation && p0.dot(p1) < 0.0 {
        -p1
    } else {
        p1
    };
    let v = p0.lerp(p1, (t - t0) / (t1 - t0));
    if rotation { v.normalize() } else { v }
}
