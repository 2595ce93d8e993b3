//! Rotation tracks on the GPU (and its f32 CPU mirror) against the f64
//! reference: fresh random tracks of every kind (fixed seed), long
//! timelines, wrapped extrapolation, with a negative control.

mod common;

use common::gpu;
use glam::{DQuat, DVec3, DVec4, Vec4};
use inbetween::{
    Batch, Extrapolation, Query, RotationInterpolation as R, RotationKey, RotationTrack, Samples,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stated GPU tolerance for orientations: the angle between the GPU's and
/// the f64 reference's quaternion, in radians (about 8 f32 ulps; measured
/// worst on lavapipe 4.9e-7, slerp on the grid).
const ANGLE_TOL: f64 = 1e-6;
/// Stated GPU tolerance for angular velocity: relative to the track's
/// largest key-to-key rate (measured worst 1.4e-6, Kochanek-Bartels).
const OMEGA_TOL: f64 = 5e-6;

const KINDS: [R; 6] = [
    R::Step,
    R::Slerp,
    R::Nlerp,
    R::Squad,
    R::KochanekBartels,
    R::CubicSpline,
];

fn rand_track(r: &mut ChaCha8Rng, i: usize) -> RotationTrack {
    let kind = KINDS[i % KINDS.len()];
    let n = r.random_range(1..12);
    // a third of the tracks sit late on a long timeline
    let mut t = match i % 3 {
        0 => r.random_range(-10.0..10.0),
        1 => 10_000.0 + r.random_range(0.0..1.0),
        _ => 1e5 + r.random_range(0.0..1.0),
    };
    let mut q = DQuat::from_scaled_axis(DVec3::new(
        r.random_range(-2.0..2.0),
        r.random_range(-2.0..2.0),
        r.random_range(-2.0..2.0),
    ));
    let keys: Vec<RotationKey> = (0..n)
        .map(|_| {
            let dt: f64 = r.random_range(0.02..1.5);
            let mut k = RotationKey::new(t, q).with_tcb(
                r.random_range(-0.5..0.5),
                r.random_range(-0.5..0.5),
                r.random_range(-0.5..0.5),
            );
            let tan = |r: &mut ChaCha8Rng| {
                DVec4::new(
                    r.random_range(-0.5..0.5),
                    r.random_range(-0.5..0.5),
                    r.random_range(-0.5..0.5),
                    r.random_range(-0.5..0.5),
                ) / dt.max(0.3)
            };
            k = k.with_tangents(tan(r), tan(r));
            t += dt;
            let step = DQuat::from_scaled_axis(DVec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            ));
            q = if r.random_bool(0.3) {
                -(step * q)
            } else {
                step * q
            };
            k
        })
        .collect();
    let mut keys: Vec<RotationKey> = keys;
    if kind == R::CubicSpline {
        // as exporters write them: keys in one hemisphere, tangents near
        // the components' central differences (with 20% noise)
        for k in 1..keys.len() {
            if keys[k - 1].q.dot(keys[k].q) < 0.0 {
                keys[k].q = -keys[k].q;
            }
        }
        let q: Vec<(f64, DVec4)> = keys.iter().map(|k| (k.t, DVec4::from(k.q))).collect();
        for (k, key) in keys.iter_mut().enumerate() {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(q.len() - 1));
            let m = if a == b {
                DVec4::ZERO
            } else {
                (q[b].1 - q[a].1) / (q[b].0 - q[a].0)
            };
            let mut noise = || m * (1.0 + r.random_range(-0.2..0.2));
            let (tin, tout) = (noise(), noise());
            *key = key.with_tangents(tin, tout);
        }
    }
    let e = [
        Extrapolation::Clamp,
        Extrapolation::Cycle,
        Extrapolation::PingPong,
    ][r.random_range(0..3)];
    RotationTrack::new(&format!("rot{i}"), keys, kind)
        .unwrap()
        .with_extrapolation(e)
        .unwrap()
}

fn angle(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

/// The largest key-to-key angular rate of a track (rad per unit time).
fn rate_scale(tr: &RotationTrack) -> f64 {
    tr.keys()
        .windows(2)
        .map(|w| angle(w[0].q, w[1].q) / (w[1].t - w[0].t))
        .fold(1.0, f64::max)
}

/// Worst (angle, relative ω error) of f32 results against the reference.
fn worst(s: &Samples, tracks: &[RotationTrack], at: &[(usize, f64)]) -> (f64, f64) {
    let (mut wa, mut ww) = (0.0f64, 0.0f64);
    for (i, &(j, t)) in at.iter().enumerate() {
        let e = tracks[j].eval_full(t);
        let q = DQuat::from_vec4(Vec4::from_array(s.values[i]).as_dvec4());
        assert!(
            (q.length() - 1.0).abs() < 1e-6,
            "unit to f32 precision: {}",
            q.length()
        );
        wa = wa.max(angle(q, e.q));
        if !s.derivs.is_empty() {
            let w = Vec4::from_array(s.derivs[i]).as_dvec4().truncate();
            ww = ww.max((w - e.omega).length() / rate_scale(&tracks[j]));
        }
    }
    (wa, ww)
}

/// Tracks, their batch, queries, and each query's (track, time).
type Setup = (Vec<RotationTrack>, Batch, Vec<Query>, Vec<(usize, f64)>);

fn setup(seed: u64, n: usize) -> Setup {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let tracks: Vec<RotationTrack> = (0..n).map(|i| rand_track(&mut r, i)).collect();
    let mut b = Batch::new();
    for t in &tracks {
        b.push_rotation(t).unwrap();
    }
    let qs: Vec<Query> = (0..4000)
        .map(|_| {
            let j = r.random_range(0..n);
            let (t0, tn) = tracks[j].range();
            let span = (tn - t0).max(0.1);
            Query {
                track: j as u32,
                t: r.random_range(t0 - span..tn + 2.0 * span),
            }
        })
        .collect();
    let at = qs.iter().map(|q| (q.track as usize, q.t)).collect();
    (tracks, b, qs, at)
}

fn grid_at(b: &Batch, n: usize, samples: usize) -> Vec<(usize, f64)> {
    (0..n)
        .flat_map(|j| (0..samples).map(move |k| (j, b.grid_time(j, k, samples))))
        .collect()
}

#[test]
fn cpu_f32_mirror_matches_the_reference() {
    let (tracks, b, qs, at) = setup(11, 120);
    let s = inbetween::cpu::eval::queries(&b, &qs, true).unwrap();
    let (wa, ww) = worst(&s, &tracks, &at);
    println!("cpu f32 rotations: angle {wa:.2e} rad, omega {ww:.2e}");
    assert!(wa <= ANGLE_TOL && ww <= OMEGA_TOL, "{wa:e} {ww:e}");
}

#[test]
fn gpu_rotations_match_the_f64_reference() {
    let Some(gpu) = gpu() else { return };
    let (tracks, b, qs, at) = setup(12, 300);
    let up = gpu.upload(&b).unwrap();
    let s = gpu.read(&gpu.queries(&up, &qs, true).unwrap()).unwrap();
    let (wa, ww) = worst(&s, &tracks, &at);
    println!("gpu rotations (queries): angle {wa:.2e} rad, omega {ww:.2e}");
    assert!(wa <= ANGLE_TOL && ww <= OMEGA_TOL, "{wa:e} {ww:e}");

    let samples = 33;
    let g = gpu.read(&gpu.grid(&up, samples, true).unwrap()).unwrap();
    let (wa, ww) = worst(&g, &tracks, &grid_at(&b, tracks.len(), samples));
    println!("gpu rotations (grid): angle {wa:.2e} rad, omega {ww:.2e}");
    assert!(wa <= ANGLE_TOL && ww <= OMEGA_TOL, "{wa:e} {ww:e}");

    // negative control: the same comparison against a reference whose
    // keys are turned by 1e-4 rad must fail
    let nudged: Vec<RotationTrack> = tracks
        .iter()
        .map(|t| {
            let keys = t
                .keys()
                .iter()
                .map(|k| RotationKey {
                    q: DQuat::from_rotation_x(1e-4) * k.q,
                    ..*k
                })
                .collect();
            RotationTrack::new(t.name(), keys, t.interpolation())
                .unwrap()
                .with_extrapolation(t.extrapolation())
                .unwrap()
        })
        .collect();
    let (wa, _) = worst(&g, &nudged, &grid_at(&b, tracks.len(), samples));
    assert!(
        wa > ANGLE_TOL,
        "the comparison must see a 1e-4 rad error: {wa:e}"
    );
}

#[test]
fn rotations_and_positions_share_one_batch() {
    let Some(gpu) = gpu() else { return };
    let mut r = ChaCha8Rng::seed_from_u64(13);
    let rot = rand_track(&mut r, 3);
    let pos = inbetween::Track::from_pairs(
        "pos",
        &[(0.0, DVec3::ZERO), (1.0, DVec3::X), (2.0, DVec3::Y)],
        inbetween::Interpolation::CatmullRom,
    )
    .unwrap();
    let mut b = Batch::new();
    b.push(&pos).unwrap();
    b.push_rotation(&rot).unwrap();
    let up = gpu.upload(&b).unwrap();
    let s = gpu.read(&gpu.grid(&up, 9, false).unwrap()).unwrap();
    for k in 0..9 {
        let p = Vec4::from_array(s.values[k]).as_dvec4();
        assert!((p - pos.eval(b.grid_time(0, k, 9))).abs().max_element() < 1e-6);
        let q = DQuat::from_vec4(Vec4::from_array(s.values[9 + k]).as_dvec4());
        assert!(angle(q, rot.eval(b.grid_time(1, k, 9))) < ANGLE_TOL);
    }
}
