//! glTF 2.0 export: the channels of a keyframe document as one animation
//! that every engine plays (STEP, LINEAR and CUBICSPLINE samplers),
//! written with the `gltf-json` structures of the importer's crate.
//!
//! Channels map to nodes:
//!
//! - a name `node/translation`, `node/rotation`, `node/scale` or
//!   `node/weights` (what the importer writes) animates that property of
//!   node `node`;
//! - otherwise a 3-component channel is the translation of a node of its
//!   name, a 2-component one too (z = 0), a rotation channel its rotation,
//!   and a 1- or 4-component channel the morph weights of a node of its
//!   name (a mesh of that many morph targets, one triangle, is written for
//!   it).
//!
//! Exact where glTF can play the curve: STEP and linear tracks as STEP and
//! LINEAR; every other piecewise-cubic track (Hermite, Catmull-Rom,
//! cardinal, Kochanek-Bartels, Bezier: each segment a cubic in time) as
//! CUBICSPLINE with the segment tangents per unit time, as the
//! specification requires; slerp, step and CUBICSPLINE rotations as
//! LINEAR, STEP and CUBICSPLINE. Everything else — global polynomials
//! (Vandermonde, Lagrange, barycentric), squad, nlerp and
//! Kochanek-Bartels rotations, and motion re-timed by a velocity profile —
//! is resampled as CUBICSPLINE keys with the curve's own derivative as
//! tangents (for rotations dq/dt = ½ ω q); either at a
//! fixed rate, or adaptively, halving every key interval whose error at 15
//! interior points is over half the allowed error. glTF clamps outside the
//! keys; a channel that extrapolates otherwise is exported over its keys
//! and the report says so.

use super::TargetPath;
use crate::error::{Error, Result};
use crate::interp::Interpolation;
use crate::rotation::{RotationInterpolation, RotationTrack};
use crate::track::Track;
use crate::velocity::Profile;
use ::gltf::json;
use glam::{DQuat, DVec4};
use json::validation::Checked::Valid;
use json::validation::USize64;

/// How channels that glTF cannot play exactly are resampled.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// The largest error allowed for a resampled channel: distance in the
    /// channel's units, angle in radians for rotations (> 0).
    pub max_error: f64,
    /// Resample at this many keys per second instead of adaptively.
    pub rate: Option<f64>,
    /// Re-time every translation channel by this velocity profile over its
    /// own key range (constant speed, eased), which is then resampled.
    pub profile: Option<Profile>,
    /// The animation's name.
    pub name: String,
    /// The client the keys are for.
    pub target: ExportTarget,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            max_error: 1e-4,
            rate: None,
            profile: None,
            name: "animation".into(),
            target: ExportTarget::Generic,
        }
    }
}

/// The glTF client an export is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExportTarget {
    /// Any client that plays glTF as the specification says: cubic
    /// channels as CUBICSPLINE keys (their own, or resampled), slerp
    /// rotations as LINEAR.
    #[default]
    Generic,
    /// Importers that drop CUBICSPLINE tangents and interpolate rotation
    /// keys component-wise (Blender's: Bezier keys with automatic handles,
    /// quaternion F-curves normalised after interpolation): every channel
    /// that is not already STEP or LINEAR in value space becomes LINEAR
    /// keys placed adaptively (or at `rate`) so that what such a client
    /// plays — straight lines between keys, for rotations the normalised
    /// component-wise line `normalize((1 − s) q₀ + s q₁)` — is within
    /// `max_error` (distance; the rotation's angle in radians) on 63 points
    /// in each interval, measured on the f32 keys as written. STEP stays
    /// STEP. The report notes morph weights outside [0, 1], which Blender
    /// clamps.
    Blender,
}

/// What became of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelReport {
    /// The source channel.
    pub channel: String,
    /// The node it animates.
    pub node: String,
    /// The property.
    pub path: TargetPath,
    /// `STEP`, `LINEAR` or `CUBICSPLINE`.
    pub sampler: &'static str,
    /// Keys written.
    pub keys: usize,
    /// Whether the sampler plays the channel exactly (to f32 rounding).
    pub exact: bool,
    /// Whether the keys were resampled (else they are the channel's own).
    pub resampled: bool,
    /// The largest error of the keys as written (f32) found on a check grid
    /// of 64 points per key interval (distance, or radians): for resampled
    /// channels, and for the channel's own keys where f32 moves them.
    pub measured_error: Option<f64>,
    /// Anything the user should know (extrapolation dropped, ...).
    pub note: Option<String>,
}

/// A glTF document being assembled: its JSON root and binary buffer.
struct Doc {
    root: json::Root,
    bin: Vec<u8>,
}

impl Doc {
    fn floats(&mut self, data: &[f32], ty: json::accessor::Type, minmax: bool) -> u32 {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for x in data {
            self.bin.extend_from_slice(&x.to_le_bytes());
        }
        let view = self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(data.len() * 4),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: None,
            extensions: None,
            extras: Default::default(),
        });
        let comps = ty.multiplicity();
        let (min, max) = if minmax {
            let col = |c: usize| data.iter().skip(c).step_by(comps).copied();
            let min: Vec<f32> = (0..comps)
                .map(|c| col(c).fold(f32::INFINITY, f32::min))
                .collect();
            let max: Vec<f32> = (0..comps)
                .map(|c| col(c).fold(f32::NEG_INFINITY, f32::max))
                .collect();
            (Some(serde_json::json!(min)), Some(serde_json::json!(max)))
        } else {
            (None, None)
        };
        let acc = self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len() / comps),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: Default::default(),
            type_: Valid(ty),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        });
        acc.value() as u32
    }
}

/// A channel's keys for glTF: times, and per key 1 (STEP, LINEAR) or 3
/// (CUBICSPLINE: in-tangent, value, out-tangent) elements of `width`.
struct Keys {
    sampler: &'static str,
    times: Vec<f64>,
    elements: Vec<Vec<f64>>,
    exact: bool,
    measured: Option<f64>,
    resampled: bool,
}

/// CUBICSPLINE keys of a piecewise-cubic track: values and tangents per
/// unit time from its segments.
fn cubic_keys(t: &Track, width: usize) -> Keys {
    let segs = t.segments();
    let n = segs.len() + 1;
    let cut = |v: DVec4| v.to_array()[..width].to_vec();
    let mut elements = vec![];
    for k in 0..n {
        let a = if k > 0 {
            segs[k - 1].d1 / segs[k - 1].dt
        } else {
            DVec4::ZERO
        };
        let b = if k < segs.len() {
            segs[k].d0 / segs[k].dt
        } else {
            DVec4::ZERO
        };
        let v = if k < segs.len() {
            segs[k].p0
        } else {
            segs[k - 1].p1
        };
        elements.extend([cut(a), cut(v), cut(b)]);
    }
    let mut times: Vec<f64> = segs.iter().map(|s| s.t0).collect();
    times.push(t.range().1);
    Keys {
        sampler: "CUBICSPLINE",
        times,
        elements,
        exact: true,
        measured: None,
        resampled: false,
    }
}

/// Key times for resampling `[a, b]`: every `1/rate`, or adaptively from
/// `start` (sorted, the ends included) by halving intervals where
/// `bad(lo, hi)` says the interpolant is off. Err: the count a rate asks
/// for, past [`MAX_RESAMPLED_KEYS`].
fn resample_times(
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
fn f32_of(v: DVec4) -> DVec4 {
    v.as_vec4().as_dvec4()
}

/// `t` as an f32 key time, back in f64.
fn t32(t: f64) -> f64 {
    t as f32 as f64
}

/// The interior points an interval is checked at (15, Chebyshev-spaced,
/// so the ends of the interval are watched closely).
fn checks(lo: f64, hi: f64) -> impl Iterator<Item = f64> {
    (1..=15).map(move |i| {
        let x = 0.5 - 0.5 * (std::f64::consts::PI * i as f64 / 16.0).cos();
        lo + (hi - lo) * x
    })
}

/// The cubic Hermite through `(t0, p0, m0)` and `(t1, p1, m1)` at `t`.
fn hermite(t0: f64, p0: DVec4, m0: DVec4, t1: f64, p1: DVec4, m1: DVec4, t: f64) -> DVec4 {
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
struct Source<'a> {
    /// the value and its d/dt (from the right at a key)
    f: &'a dyn Fn(f64) -> (DVec4, DVec4),
    /// d/dt from the left, where it may differ (a corner at a key): the
    /// key's in-tangent; `None`: the same as `f`'s
    before: Option<&'a dyn Fn(f64) -> DVec4>,
    error: &'a dyn Fn(DVec4, f64) -> f64,
    /// Quaternions: each key in the hemisphere of the one before (q and
    /// −q are one rotation), and the Hermite normalised as glTF does.
    rotation: bool,
}

impl Source<'_> {
    /// The CUBICSPLINE value between keys `(t0, k0)` and `(t1, k1)` at `t`.
    fn cubic(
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

/// Resampled keys of `src` for the export's target: CUBICSPLINE, or
/// LINEAR for Blender.
fn fit(
    src: &Source,
    a: f64,
    b: f64,
    start: &[f64],
    width: usize,
    o: &ExportOptions,
) -> Result<Keys> {
    resampled(
        src,
        a,
        b,
        start,
        width,
        o,
        o.target == ExportTarget::Blender,
    )
}

/// What a client plays between LINEAR keys `(t0, p0)` and `(t1, p1)` at
/// `t`: the straight line, for rotations component-wise then normalised
/// (Blender's quaternion F-curves), `p1` taken in `p0`'s hemisphere.
fn linear_played(rotation: bool, t0: f64, p0: DVec4, t1: f64, p1: DVec4, t: f64) -> DVec4 {
    let p1 = if rotation && p0.dot(p1) < 0.0 {
        -p1
    } else {
        p1
    };
    let v = p0.lerp(p1, (t - t0) / (t1 - t0));
    if rotation { v.normalize() } else { v }
}

/// Resampled keys of `src` over `[a, b]`, `width` components written,
/// placed by halving from `start` until what a client plays between them
/// is within half of `max_error` at 15 interior points (or at `rate`); the
/// measured error is that of the keys as written (f32 times, values and
/// tangents), on 63 points an interval. CUBICSPLINE keys have `src`'s own
/// d/dt as tangents: the out-tangent from the right, the in-tangent from
/// the left, so that a corner at a key is kept, not chased by halving.
/// `linear`: LINEAR keys (values only), played as [`linear_played`].
fn resampled(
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

/// The largest distance between what a glTF client plays from `keys` as
/// written (f32 times and values, STEP / LINEAR / CUBICSPLINE) and
/// `source`, on 63 points inside each interval between the f32 key times:
/// the keys that were "exact" in f64 are measured like resampled ones.
fn written_error(keys: &Keys, width: usize, source: &dyn Fn(f64) -> DVec4) -> f64 {
    let v4 = |e: &Vec<f64>| {
        let mut a = [0.0; 4];
        for (c, x) in e.iter().take(width).enumerate() {
            a[c] = *x as f32 as f64;
        }
        DVec4::from_array(a)
    };
    let cubic = keys.sampler == "CUBICSPLINE";
    let per = if cubic { 3 } else { 1 };
    let value = |k: usize| v4(&keys.elements[per * k + usize::from(cubic)]);
    let times: Vec<f64> = keys.times.iter().map(|&t| t32(t)).collect();
    let mut worst = 0.0f64;
    for k in 0..times.len().saturating_sub(1) {
        let (a, b) = (times[k], times[k + 1]);
        if b <= a {
            continue;
        }
        for i in 1..64 {
            let t = a + (b - a) * i as f64 / 64.0;
            let played = match keys.sampler {
                "STEP" => value(k),
                "LINEAR" => value(k).lerp(value(k + 1), (t - a) / (b - a)),
                _ => hermite(
                    a,
                    value(k),
                    v4(&keys.elements[3 * k + 2]),
                    b,
                    value(k + 1),
                    v4(&keys.elements[3 * (k + 1)]),
                    t,
                ),
            };
            let want = source(t);
            let mut w = [0.0; 4];
            w[..width].copy_from_slice(&want.to_array()[..width]);
            worst = worst.max((played - DVec4::from_array(w)).length());
        }
    }
    worst
}

/// Fewest intervals of the arc-length table a re-timed channel inverts
/// (four per key where there are more keys).
const RETIME_TABLE: usize = 4096;

/// The keys of a value channel (`width` components written).
fn track_keys(t: &Track, width: usize, o: &ExportOptions, retime: bool) -> Result<Keys> {
    let (a, b) = t.range();
    let key_times: Vec<f64> = t.keys().iter().map(|k| k.t).collect();
    let cut = |v: DVec4| v.to_array()[..width].to_vec();
    let i = t.interpolation();
    if !retime && (i == Interpolation::Step || i == Interpolation::Linear || key_times.len() == 1) {
        return Ok(Keys {
            sampler: if i == Interpolation::Linear && key_times.len() > 1 {
                "LINEAR"
            } else {
                "STEP"
            },
            times: key_times,
            elements: t.keys().iter().map(|k| cut(k.v)).collect(),
            exact: true,
            measured: None,
            resampled: false,
        });
    }
    if !retime && i.is_piecewise() && !t.segments().is_empty() && o.target == ExportTarget::Generic
    {
        return Ok(cubic_keys(t, width));
    }
    let start: Vec<f64> = if i.is_piecewise() {
        key_times
    } else {
        // a global polynomial: smooth everywhere, start from 8 intervals
        (0..=8).map(|j| a + (b - a) * j as f64 / 8.0).collect()
    };
    if retime {
        let profile = o.profile.clone().unwrap_or(Profile::Constant);
        // (sized to the path: with a fixed size each Newton step's arcs
        // spanned more keys the more keys there were, quadratic time)
        let table = crate::arclen::ArcTable::arcs(t, RETIME_TABLE.max(4 * t.keys().len()));
        let dur = b - a;
        let f = move |x: f64| {
            let tau = ((x - a) / dur).clamp(0.0, 1.0);
            let (p, v) = crate::velocity::motion(t, &table, &profile, tau, 2);
            (p, v / dur)
        };
        let error = |v: DVec4, x: f64| (v - f(x).0).length();
        let src = Source {
            f: &f,
            before: None,
            error: &error,
            rotation: false,
        };
        return fit(&src, a, b, &start, width, o);
    }
    let f = |x: f64| {
        let e = t.eval_full(x);
        (e.value, e.d1)
    };
    let error = |v: DVec4, x: f64| (v - t.eval(x)).length();
    let src = Source {
        f: &f,
        before: None,
        error: &error,
        rotation: false,
    };
    fit(&src, a, b, &start, width, o)
}

/// The keys of a rotation channel.
fn rotation_keys(r: &RotationTrack, o: &ExportOptions) -> Result<Keys> {
    let keys = r.keys();
    let q4 = |q: DQuat| q.to_array().to_vec();
    let times: Vec<f64> = keys.iter().map(|k| k.t).collect();
    if keys.len() == 1 {
        // one key of any interpolation holds still: one STEP key (a
        // one-key CUBICSPLINE sampler is what glTF forbids)
        return Ok(Keys {
            sampler: "STEP",
            elements: vec![q4(keys[0].q)],
            times,
            exact: true,
            measured: None,
            resampled: false,
        });
    }
    let generic = o.target == ExportTarget::Generic;
    match r.interpolation() {
        RotationInterpolation::Slerp if !generic => {}
        RotationInterpolation::Step | RotationInterpolation::Slerp => {
            return Ok(Keys {
                sampler: if r.interpolation() == RotationInterpolation::Slerp && keys.len() > 1 {
                    "LINEAR"
                } else {
                    "STEP"
                },
                // (slerp tracks align each key with the one before: the
                // sequence they play)
                elements: times.iter().map(|&t| q4(r.eval(t))).collect(),
                times,
                exact: true,
                measured: None,
                resampled: false,
            });
        }
        RotationInterpolation::CubicSpline
            if generic && keys.iter().all(|k| k.tangents.is_some()) =>
        {
            let elements = keys
                .iter()
                .flat_map(|k| {
                    let (a, b) = k.tangents.unwrap_or_default();
                    [a.to_array().to_vec(), q4(k.q), b.to_array().to_vec()]
                })
                .collect();
            return Ok(Keys {
                sampler: "CUBICSPLINE",
                times,
                elements,
                exact: true,
                measured: None,
                resampled: false,
            });
        }
        _ => {}
    }
    let (a, b) = r.range();
    // q and dq/dt = ½ ω q (ω the world-frame angular velocity), as vec4s
    let f = |t: f64| {
        let q = r.eval(t);
        let w = r.angular_velocity(t);
        let d = DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q * 0.5;
        (
            DVec4::from_array(q.to_array()),
            DVec4::from_array(d.to_array()),
        )
    };
    // the angle between the played rotation and the source's
    // (2 atan2(|v|, |w|) of the difference quaternion: acos of the dot
    // product cannot tell angles below about 2e-8 rad apart)
    let error = |v: DVec4, t: f64| {
        let d = DQuat::from_vec4(v).conjugate() * r.eval(t);
        2.0 * d.xyz().length().atan2(d.w.abs())
    };
    // from the left: the in-tangent, where continuity or a key's own
    // tangents make a corner
    let before = |t: f64| {
        let w = r.angular_velocity_before(t);
        let d = DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * r.eval(t) * 0.5;
        DVec4::from_array(d.to_array())
    };
    let src = Source {
        f: &f,
        before: Some(&before),
        error: &error,
        rotation: true,
    };
    fit(&src, a, b, &times, 4, o)
}

/// `keys` with every time (`time` of a key) `shift` later.
fn later<K: Copy>(keys: &[K], shift: f64, time: fn(&mut K) -> &mut f64) -> Vec<K> {
    keys.iter()
        .map(|k| {
            let mut k = *k;
            *time(&mut k) += shift;
            k
        })
        .collect()
}

/// `t` with every key `shift` later (tangents are per unit time, handles
/// in value space: both unchanged).
fn shift_track(t: &Track, shift: f64) -> Result<Track> {
    let keys = later(t.keys(), shift, |k| &mut k.t);
    Ok(Track::new(t.name(), keys, t.interpolation())?.with_extrapolation(t.extrapolation()))
}

/// `r` with every key `shift` later.
fn shift_rotation(r: &RotationTrack, shift: f64) -> Result<RotationTrack> {
    let keys = later(r.keys(), shift, |k| &mut k.t);
    RotationTrack::normalized(r.name(), keys, r.interpolation())?
        .with_extrapolation(r.extrapolation())
}

/// Where a channel goes: node name, property, components written.
fn target(name: &str, dim: usize, rotation: bool) -> (String, TargetPath, usize) {
    for (suffix, path) in [
        ("/translation", TargetPath::Translation),
        ("/rotation", TargetPath::Rotation),
        ("/scale", TargetPath::Scale),
        ("/weights", TargetPath::Weights),
    ] {
        if let Some(node) = name.strip_suffix(suffix) {
            if !node.is_empty() {
                return (node.to_owned(), path, dim);
            }
        }
    }
    match (rotation, dim) {
        (true, _) => (name.to_owned(), TargetPath::Rotation, 4),
        (false, 2 | 3) => (name.to_owned(), TargetPath::Translation, dim),
        _ => (name.to_owned(), TargetPath::Weights, dim),
    }
}

/// A document's channels as a glTF animation.
#[derive(Debug, Clone)]
pub struct GltfExport {
    root: json::Root,
    bin: Vec<u8>,
    /// One entry per exported channel, in file order.
    pub report: Vec<ChannelReport>,
}

impl GltfExport {
    /// Builds the animation of every channel and rotation channel of `doc`
    /// (its any-degree curves have a parameter, not a time, and are not
    /// exported: [`GltfExport::skipped`] lists them).
    ///
    /// Errors: [`Error::Usage`] for an option out of range, a channel whose
    /// name maps it onto a property of the wrong size (a 2-component
    /// `x/rotation`), two channels on one node property, or a document
    /// without channels.
    pub fn from_document(doc: &crate::json::Document, o: &ExportOptions) -> Result<Self> {
        if !(o.max_error.is_finite() && o.max_error > 0.0) {
            return Err(Error::Usage(format!(
                "--max-error {}: expected a finite number > 0",
                o.max_error
            )));
        }
        if let Some(r) = o.rate {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::Usage(format!(
                    "--rate {r}: expected a finite number > 0"
                )));
            }
        }
        let mut d = Doc {
            root: json::Root {
                asset: json::Asset {
                    generator: Some(format!("inbetween {}", env!("CARGO_PKG_VERSION"))),
                    version: "2.0".into(),
                    ..Default::default()
                },
                ..Default::default()
            },
            bin: vec![],
        };
        // nodes by name (a map: 10^5 channels took 132 s by linear search)
        let mut nodes: std::collections::HashMap<String, u32> = Default::default();
        let mut node_of = |name: &str, d: &mut Doc| -> u32 {
            if let Some(&i) = nodes.get(name) {
                return i;
            }
            let i = nodes.len() as u32;
            nodes.insert(name.to_owned(), i);
            d.root.push(json::Node {
                name: Some(name.to_owned()),
                ..Default::default()
            });
            i
        };
        let mut samplers = vec![];
        let mut channels = vec![];
        let mut report: Vec<ChannelReport> = vec![];
        let mut taken: std::collections::HashSet<(u32, TargetPath)> = Default::default();
        // glTF key times are f32 and not negative: a document whose keys
        // start before 0 is shifted as a whole, so its channels keep their
        // timing among themselves
        let first = doc
            .clip
            .channels()
            .map(|t| t.range().0)
            .chain(doc.rotations.iter().map(|r| r.range().0))
            .fold(f64::INFINITY, f64::min);
        let shift = if first < 0.0 { -first } else { 0.0 };
        let (shifted, shifted_rot) = if shift > 0.0 {
            (
                doc.clip
                    .channels()
                    .map(|t| shift_track(t, shift))
                    .collect::<Result<Vec<_>>>()?,
                doc.rotations
                    .iter()
                    .map(|r| shift_rotation(r, shift))
                    .collect::<Result<Vec<_>>>()?,
            )
        } else {
            (vec![], vec![])
        };
        let tracks: Vec<&Track> = if shift > 0.0 {
            shifted.iter().collect()
        } else {
            doc.clip.channels().collect()
        };
        let rotations: Vec<&RotationTrack> = if shift > 0.0 {
            shifted_rot.iter().collect()
        } else {
            doc.rotations.iter().collect()
        };
        let items: Vec<(&str, Option<&Track>, Option<&RotationTrack>)> = tracks
            .into_iter()
            .map(|t| (t.name(), Some(t), None))
            .chain(rotations.into_iter().map(|r| (r.name(), None, Some(r))))
            .collect();
        if items.is_empty() {
            return Err(Error::Usage("the file has no channels to export".into()));
        }
        for (name, track, rot) in items {
            let dim = track.map_or(4, |t| t.dim());
            let (node_name, path, width) = target(name, dim, rot.is_some());
            let want = match path {
                TargetPath::Translation | TargetPath::Scale => 2..=3,
                TargetPath::Rotation => 4..=4,
                TargetPath::Weights => 1..=4,
            };
            if !want.contains(&width) || (path == TargetPath::Rotation) != rot.is_some() {
                return Err(Error::Usage(format!(
                    "channel '{name}': {} component{} cannot animate a node's {}",
                    width,
                    if width == 1 { "" } else { "s" },
                    path.name()
                )));
            }
            let node = node_of(&node_name, &mut d);
            if !taken.insert((node, path)) {
                return Err(Error::Usage(format!(
                    "channel '{name}': node '{node_name}' has its {} animated by another channel",
                    path.name()
                )));
            }
            // a one-key path holds still and a step path jumps from key
            // to key: neither moves along a path to re-time
            let unmoved = match track {
                Some(t) if t.keys().len() == 1 => Some("it has one key"),
                Some(t) if t.interpolation() == Interpolation::Step => {
                    Some("a step channel jumps from key to key")
                }
                _ => None,
            };
            let wants_retime = o.profile.is_some() && path == TargetPath::Translation;
            let retime = wants_retime && track.is_some() && unmoved.is_none();
            let keys = match (track, rot) {
                (Some(t), _) => track_keys(t, width, o, retime),
                (_, Some(r)) => rotation_keys(r, o),
                _ => unreachable!("a channel is a track or a rotation"),
            }
            .map_err(|e| match e {
                Error::Usage(m) => Error::Usage(format!("channel '{name}': {m}")),
                e => e,
            })?;
            let mut keys = keys;
            // keys exact in f64 measured as written (f32): keys late in
            // time (t = 10^4 at 30 fps) moved by 0.7% of the extent
            if let (true, Some(t)) = (keys.exact, track) {
                let m = written_error(&keys, width, &|x| t.eval(x));
                if m > 1e-6 * t.extent().max(f64::MIN_POSITIVE) {
                    if m > o.max_error {
                        return Err(Error::Usage(format!(
                            "channel '{name}': its keys as glTF holds them (f32 times and values) play up to {m:.2e} off, over --max-error {:e}; keys nearer time 0 keep more digits, or allow a larger error",
                            o.max_error
                        )));
                    }
                    keys.exact = false;
                    keys.measured = Some(m);
                }
            }
            if let (None, Some(m)) = (o.rate, keys.measured) {
                if m > o.max_error {
                    return Err(Error::Usage(format!(
                        "channel '{name}': resampled to {} keys the error is {m:.2e}, over --max-error {:e} (below what f32 keys can hold, or past {MAX_RESAMPLED_KEYS} keys); allow a larger error",
                        keys.times.len(),
                        o.max_error
                    )));
                }
            }
            let extrapolates = match (track, rot) {
                (Some(t), _) => t.extrapolation() != crate::Extrapolation::Clamp,
                (_, Some(r)) => r.extrapolation() != crate::Extrapolation::Clamp,
                _ => false,
            };
            let mut notes = vec![];
            if extrapolates {
                notes.push("its extrapolation past the keys is not kept (glTF clamps)".to_string());
            }
            if o.target == ExportTarget::Blender && path == TargetPath::Weights {
                let (lo, hi) = keys
                    .elements
                    .iter()
                    .flatten()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                        (lo.min(x), hi.max(x))
                    });
                if lo < 0.0 || hi > 1.0 {
                    notes.push(format!(
                        "its weights run from {lo:.4} to {hi:.4}, outside [0, 1]: Blender clamps shape-key values to their slider range, which its importer sets to [0, 1] unless the first key is outside"
                    ));
                }
            }
            if let (true, Some(why)) = (wants_retime, unmoved) {
                notes.push(format!("not re-timed by --profile: {why}"));
            }
            if shift > 0.0 {
                notes.push(format!(
                    "its keys are {shift} s later (glTF key times are not negative; every channel moved alike)"
                ));
            }
            let note = (!notes.is_empty()).then(|| notes.join("; "));
            // translations of 2 components get z = 0; weights need a mesh
            let out_width = if path == TargetPath::Translation || path == TargetPath::Scale {
                3
            } else {
                width
            };
            let mut flat: Vec<f32> = Vec::with_capacity(keys.elements.len() * out_width);
            for e in &keys.elements {
                for c in 0..out_width {
                    let fill = if path == TargetPath::Scale { 1.0 } else { 0.0 };
                    flat.push(e.get(c).copied().unwrap_or(fill) as f32);
                }
            }
            // what f32 (glTF's accessors) cannot hold is refused, not
            // written as Infinity
            if let Some(e) = flat.iter().find(|x| !x.is_finite()) {
                return Err(Error::Usage(format!(
                    "channel '{name}': a value or tangent ({e}) is beyond f32, glTF's numbers; scale the channel down"
                )));
            }
            let times: Vec<f32> = keys.times.iter().map(|&t| t as f32).collect();
            if let Some(t) = keys.times.iter().find(|&&t| !(t as f32).is_finite()) {
                return Err(Error::Usage(format!(
                    "channel '{name}': key time {t} is beyond f32, glTF's key times"
                )));
            }
            // glTF key times are f32 and must increase
            if let Some(w) = times.windows(2).find(|w| w[1] <= w[0]) {
                return Err(Error::Usage(format!(
                    "channel '{name}': key times {} and {} are one time in f32 (glTF's key times); space the keys further apart or lower --rate",
                    w[0], w[1]
                )));
            }
            let input = d.floats(&times, json::accessor::Type::Scalar, true);
            let ty = match path {
                TargetPath::Rotation => json::accessor::Type::Vec4,
                TargetPath::Weights => json::accessor::Type::Scalar,
                _ => json::accessor::Type::Vec3,
            };
            let output = d.floats(&flat, ty, false);
            if path == TargetPath::Weights {
                morph_mesh(&mut d, node, width);
            }
            let interpolation = match keys.sampler {
                "STEP" => json::animation::Interpolation::Step,
                "LINEAR" => json::animation::Interpolation::Linear,
                _ => json::animation::Interpolation::CubicSpline,
            };
            samplers.push(json::animation::Sampler {
                extensions: None,
                extras: Default::default(),
                input: json::Index::new(input),
                interpolation: Valid(interpolation),
                output: json::Index::new(output),
            });
            channels.push(json::animation::Channel {
                sampler: json::Index::new(samplers.len() as u32 - 1),
                target: json::animation::Target {
                    extensions: None,
                    extras: Default::default(),
                    node: json::Index::new(node),
                    path: Valid(match path {
                        TargetPath::Translation => json::animation::Property::Translation,
                        TargetPath::Rotation => json::animation::Property::Rotation,
                        TargetPath::Scale => json::animation::Property::Scale,
                        TargetPath::Weights => json::animation::Property::MorphTargetWeights,
                    }),
                },
                extensions: None,
                extras: Default::default(),
            });
            report.push(ChannelReport {
                channel: name.to_owned(),
                node: node_name,
                path,
                sampler: keys.sampler,
                keys: keys.times.len(),
                exact: keys.exact,
                resampled: keys.resampled,
                measured_error: keys.measured,
                note,
            });
        }
        d.root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels,
            name: Some(o.name.clone()),
            samplers,
        });
        let all: Vec<json::Index<json::Node>> =
            (0..nodes.len() as u32).map(json::Index::new).collect();
        let scene = d.root.push(json::Scene {
            extensions: None,
            extras: Default::default(),
            name: None,
            nodes: all,
        });
        d.root.scene = Some(scene);
        while !d.bin.len().is_multiple_of(4) {
            d.bin.push(0);
        }
        d.root.push(json::Buffer {
            byte_length: USize64::from(d.bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        Ok(Self {
            root: d.root,
            bin: d.bin,
            report,
        })
    }

    /// The any-degree curves of `doc` that an export leaves out (they have
    /// a parameter, not a time).
    pub fn skipped(doc: &crate::json::Document) -> Vec<String> {
        doc.curves.iter().map(|c| c.name.clone()).collect()
    }

    /// The binary glTF (`.glb`): JSON and buffer in one file.
    pub fn to_glb(&self) -> Result<Vec<u8>> {
        let json = json::serialize::to_vec(&self.root)
            .map_err(|e| Error::Output(format!("glTF JSON: {e}")))?;
        let glb = ::gltf::binary::Glb {
            header: ::gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length: 0,
            },
            json: std::borrow::Cow::Owned(json),
            bin: Some(std::borrow::Cow::Borrowed(&self.bin)),
        };
        glb.to_vec()
            .map_err(|e| Error::Output(format!("writing the GLB: {e}")))
    }

    /// The JSON glTF (`.gltf`) with its buffer embedded as a data URI.
    pub fn to_gltf(&self) -> Result<Vec<u8>> {
        use base64::Engine;
        let mut root = self.root.clone();
        root.buffers[0].uri = Some(format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        ));
        json::serialize::to_vec_pretty(&root).map_err(|e| Error::Output(format!("glTF JSON: {e}")))
    }
}

/// Gives node `node` a one-triangle mesh with `n` morph targets (what a
/// weights channel needs to be valid glTF).
fn morph_mesh(d: &mut Doc, node: u32, n: usize) {
    let tri = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let pos = d.floats(&tri, json::accessor::Type::Vec3, true);
    let targets = (0..n)
        .map(|j| {
            let s = 0.1 * (j + 1) as f32;
            let disp = [0.0f32, 0.0, s, 0.0, 0.0, s, 0.0, 0.0, s];
            json::mesh::MorphTarget {
                positions: Some(json::Index::new(d.floats(
                    &disp,
                    json::accessor::Type::Vec3,
                    true,
                ))),
                normals: None,
                tangents: None,
            }
        })
        .collect();
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(
        Valid(json::mesh::Semantic::Positions),
        json::Index::new(pos),
    );
    let mesh = d.root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: None,
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: None,
            material: None,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: Some(targets),
        }],
        weights: Some(vec![0.0; n]),
    });
    d.root.nodes[node as usize].mesh = Some(mesh);
}
