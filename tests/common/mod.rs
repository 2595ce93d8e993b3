//! Helpers shared by the integration tests: fixed-seed random keys and tracks.
#![allow(dead_code)]

use glam::DVec4;
use inbetween::{Interpolation, Key, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fixed-seed generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random value of `dim` components in [-scale, scale].
pub fn rvalue(r: &mut ChaCha8Rng, dim: usize, scale: f64) -> DVec4 {
    let mut a = [0.0; 4];
    for x in a.iter_mut().take(dim) {
        *x = r.random_range(-scale..scale);
    }
    DVec4::from_array(a)
}

/// `n` random keys with non-uniform times starting at `t0`, handles/tangents
/// and TCB parameters filled in for every interpolant.
pub fn rkeys(r: &mut ChaCha8Rng, n: usize, dim: usize, scale: f64, t0: f64) -> Vec<Key> {
    let mut t = t0;
    (0..n)
        .map(|_| {
            let v = rvalue(r, dim, scale);
            let tin = rvalue(r, dim, scale);
            let tout = rvalue(r, dim, scale);
            let mut k = Key::from_dvec4(t, v, dim);
            k.tin = Some((tin, dim));
            k.tout = Some((tout, dim));
            k.tcb.tension = r.random_range(-0.8..0.8);
            k.tcb.continuity = r.random_range(-0.8..0.8);
            k.tcb.bias = r.random_range(-0.8..0.8);
            t += r.random_range(0.2..1.5);
            k
        })
        .collect()
}

/// Bezier keys need handles in value space near the key: shift the random
/// handles to sit around the value.
pub fn bezierize(keys: &mut [Key]) {
    for k in keys.iter_mut() {
        let v = k.v;
        for (h, _) in [&mut k.tin, &mut k.tout].into_iter().flatten() {
            *h = v + *h * 0.3;
        }
    }
}

/// Every interpolant with the piecewise ones first.
pub fn all_interpolations() -> Vec<Interpolation> {
    vec![
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::Hermite,
        Interpolation::CatmullRom,
        Interpolation::Cardinal { tension: 0.3 },
        Interpolation::KochanekBartels,
        Interpolation::Bezier,
        Interpolation::Polynomial,
        Interpolation::Lagrange,
        Interpolation::Barycentric,
    ]
}

/// A random track of the given interpolant.
pub fn rtrack(
    r: &mut ChaCha8Rng,
    interp: Interpolation,
    n: usize,
    dim: usize,
    scale: f64,
) -> Track {
    let t0 = r.random_range(-5.0..5.0);
    let mut keys = rkeys(r, n, dim, scale, t0);
    if interp == Interpolation::Bezier {
        bezierize(&mut keys);
    }
    Track::new("random", keys, interp).expect("random track is valid")
}

/// Max absolute component difference.
pub fn maxdiff(a: DVec4, b: DVec4) -> f64 {
    (a - b).abs().max_element()
}
