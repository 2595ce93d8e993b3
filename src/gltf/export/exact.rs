//! Exact samplers: STEP, LINEAR and CUBICSPLINE keys of the channels glTF
//! plays as they are, the choice per channel of exact or resampled keys,
//! and the error of keys as written in f32.

use super::blender::fit;
use super::keys::Keys;
use super::options::{ExportOptions, ExportTarget};
use super::resample::{Source, hermite, t32};
use crate::error::Result;
use crate::interp::Interpolation;
use crate::rotation::{RotationInterpolation, RotationTrack};
use crate::track::Track;
use crate::velocity::Profile;
use glam::{DQuat, DVec4};

/// CUBICSPLINE keys of a piecewise-cubic track: values and tangents per
/// unit time from its segments.
pub(super) fn cubic_keys(t: &Track, width: usize) -> Keys {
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

/// The largest distance between what a glTF client plays from `keys` as
/// written (f32 times and values, STEP / LINEAR / CUBICSPLINE) and
/// `source`, on 63 points inside each interval between the f32 key times:
/// the keys that were "exact" in f64 are measured like resampled ones.
pub(super) fn written_error(keys: &Keys, width: usize, source: &dyn Fn(f64) -> DVec4) -> f64 {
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
pub(super) const RETIME_TABLE: usize = 4096;

/// The keys of a value channel (`width` components written).
pub(super) fn track_keys(t: &Track, width: usize, o: &ExportOptions, retime: bool) -> Result<Keys> {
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
pub(super) fn rotation_keys(r: &RotationTrack, o: &ExportOptions) -> Result<Keys> {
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
