//! Hard paths for constant speed: speeds that fall nearly to a stop
//! between keys and gentle paths
//! that never slow much (tests/hard_paths.rs).

use super::*;
use inbetween::arclen::Path;
use inbetween::{Interpolation, Key, Track};
use rand::Rng;

/// Path `i`'s interpolation and dimension: Catmull-Rom and Hermite by
/// turns, two of each in 2-D, then two in 3-D.
fn kind(i: usize) -> (Interpolation, usize) {
    let interp = if i.is_multiple_of(2) {
        Interpolation::CatmullRom
    } else {
        Interpolation::Hermite
    };
    (interp, 2 + (i / 2) % 2)
}

/// Twelve random paths (Catmull-Rom and Hermite, 2-D and 3-D, 4 to 10 keys
/// 0.2 to 2 s apart, values in ±3, Hermite tangents in ±6 per second),
/// kept only where the speed somewhere strictly inside falls to 1% of its
/// mean or less.
pub fn hard_paths() -> Vec<Track> {
    let mut r = rng(3601);
    let mut out = vec![];
    while out.len() < 12 {
        let (interp, dim) = kind(out.len());
        let n = r.random_range(4..=10);
        let mut t = 0.0;
        let keys: Vec<Key> = (0..n)
            .map(|_| {
                let v = rvalue(&mut r, dim, 3.0);
                let m = rvalue(&mut r, dim, 6.0);
                let mut k = Key::from_dvec4(t, v, dim);
                k.tin = Some((m, dim));
                k.tout = Some((m, dim));
                t += r.random_range(0.2..2.0);
                k
            })
            .collect();
        let track = Track::new("hard", keys, interp).unwrap();
        if slowest(&track) <= 0.01 {
            out.push(track);
        }
    }
    out
}

/// The smallest speed strictly inside the path over its mean speed (on a
/// grid of 20,000).
pub fn slowest(track: &Track) -> f64 {
    let (a, b) = (track.keys()[0].t, track.keys().last().unwrap().t);
    let speeds: Vec<f64> = (1..20_000)
        .map(|i| track.velocity(a + (b - a) * i as f64 / 20_000.0).length())
        .collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    speeds.iter().copied().fold(f64::INFINITY, f64::min) / mean
}

/// A keyframe file holding `track` as the channel `path`.
pub fn keyframe_json(track: &Track) -> String {
    let dim = track.dim();
    let vec = |v: DVec4| {
        let parts: Vec<String> = (0..dim).map(|c| format!("{:?}", v[c])).collect();
        format!("[{}]", parts.join(", "))
    };
    let hermite = track.interpolation() == Interpolation::Hermite;
    let keys: Vec<String> = track
        .keys()
        .iter()
        .map(|k| {
            let mut s = format!("{{\"t\": {:?}, \"v\": {}", k.t, vec(k.v));
            if hermite {
                let (tin, tout) = (k.tin.unwrap().0, k.tout.unwrap().0);
                s += &format!(", \"in\": {}, \"out\": {}", vec(tin), vec(tout));
            }
            s + "}"
        })
        .collect();
    let name = if hermite { "hermite" } else { "catmull-rom" };
    format!(
        "{{\"channels\": {{\"path\": {{\"interpolation\": \"{name}\", \"keys\": [{}]}}}}}}",
        keys.join(", ")
    )
}

/// Gentle paths: Catmull-Rom and Hermite, 2-D and 3-D, 4 to 10 keys 0.5 to
/// 1.5 s apart on a wandering line (each key 0.6 to 1.2 units on from the
/// last within 40° of the way before), tangents the chord rule's: their
/// speed never falls below a fifth of its mean.
pub fn gentle_paths() -> Vec<Track> {
    let mut r = rng(3603);
    let mut out = vec![];
    while out.len() < 12 {
        let (interp, dim) = kind(out.len());
        let n = r.random_range(4..=10);
        let (mut t, mut p, mut heading) = (0.0, DVec4::ZERO, 0.0f64);
        let mut keys = vec![];
        let mut pts = vec![];
        for _ in 0..n {
            pts.push((t, p));
            heading += r.random_range(-0.7..0.7);
            let step = r.random_range(0.6..1.2);
            let z = if dim == 3 {
                r.random_range(-0.3..0.3)
            } else {
                0.0
            };
            p += DVec4::new(heading.cos(), heading.sin(), z, 0.0) * step;
            t += r.random_range(0.5..1.5);
        }
        for i in 0..n {
            let (ti, v) = pts[i];
            let (a, b) = (pts[i.saturating_sub(1)], pts[(i + 1).min(n - 1)]);
            let m = (b.1 - a.1) / (b.0 - a.0);
            let mut k = Key::from_dvec4(ti, v, dim);
            k.tin = Some((m, dim));
            k.tout = Some((m, dim));
            keys.push(k);
        }
        let track = Track::new("gentle", keys, interp).unwrap();
        if slowest(&track) >= 0.2 {
            out.push(track);
        }
    }
    out
}
