//! The inputs of the benchmarks, one definition for `inbetween bench` and
//! `cargo bench`: random tracks from a fixed seed, and the same curves in
//! the forms the peers (`splines`, `kurbo`) take, so that every variant of a
//! workload evaluates the same thing.

use crate::interp::Interpolation;
use crate::keys::Key;
use crate::track::Track;
use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` random 3-D tracks of `keys` keys (seed `seed`): x and y in ±10, z in
/// ±1, key intervals 0.3 to 1.2 (non-uniform), every key with in and out
/// handles (tangents for Hermite) at `v ∓ 0.3`, so any interpolant builds.
pub fn tracks(n: usize, keys: usize, interp: Interpolation, seed: u64) -> Vec<Track> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut t = 0.0;
            let k = (0..keys)
                .map(|_| {
                    let v = DVec3::new(
                        r.random_range(-10.0..10.0),
                        r.random_range(-10.0..10.0),
                        r.random_range(-1.0..1.0),
                    );
                    let key =
                        Key::new(t, v).with_in_out(v - DVec3::splat(0.3), v + DVec3::splat(0.3));
                    t += r.random_range(0.3..1.2);
                    key
                })
                .collect();
            Track::new(&format!("t{i}"), k, interp).expect("the workload's keys are valid")
        })
        .collect()
}

/// The x components of `tracks` as 1-D Catmull-Rom tracks (what the
/// `splines` peer takes).
pub fn x_tracks(tracks: &[Track]) -> Vec<Track> {
    tracks
        .iter()
        .map(|t| {
            Track::new(
                t.name(),
                t.keys().iter().map(|k| Key::new(k.t, k.v.x)).collect(),
                Interpolation::CatmullRom,
            )
            .expect("the workload's keys are valid")
        })
        .collect()
}

#[cfg(feature = "bench-peers")]
/// 1-D tracks as `splines` splines of f32 (its `clamped_sample` is the
/// peer of a grid), each key with the interpolation `interp` gives it.
pub fn splines_of(
    tracks: &[Track],
    interp: impl Fn(&Key) -> splines::Interpolation<f32, f32>,
) -> Vec<splines::Spline<f32, f32>> {
    tracks
        .iter()
        .map(|t| {
            splines::Spline::from_vec(
                t.keys()
                    .iter()
                    .map(|k| splines::Key::new(k.t as f32, k.v.x as f32, interp(k)))
                    .collect(),
            )
        })
        .collect()
}

#[cfg(feature = "bench-peers")]
/// [`splines_of`] with Catmull-Rom keys.
pub fn splines_catmull_rom(tracks: &[Track]) -> Vec<splines::Spline<f32, f32>> {
    splines_of(tracks, |_| splines::Interpolation::CatmullRom)
}

#[cfg(feature = "bench-peers")]
/// Every grid time of `tracks` (`samples` evenly over each one's keys) at
/// its `splines` twin, summed so the work cannot be skipped.
pub fn splines_grid(
    splines: &[splines::Spline<f32, f32>],
    tracks: &[Track],
    samples: usize,
) -> f32 {
    let mut acc = 0.0f32;
    for (sp, t) in splines.iter().zip(tracks) {
        let (t0, tn) = t.range();
        for k in 0..samples {
            acc += sp
                .clamped_sample((t0 + (tn - t0) * k as f64 / (samples.max(2) - 1) as f64) as f32)
                .unwrap_or(0.0);
        }
    }
    acc
}

/// `n` random 2-D cubic Beziers (control points in ±10, seed `seed`).
pub fn cubics(n: usize, seed: u64) -> Vec<[DVec2; 4]> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            [(); 4].map(|_| DVec2::new(r.random_range(-10.0..10.0), r.random_range(-10.0..10.0)))
        })
        .collect()
}

/// Each cubic as a one-segment Bezier track over t in [0, 1].
pub fn cubic_tracks(cubics: &[[DVec2; 4]]) -> Vec<Track> {
    cubics
        .iter()
        .map(|x| {
            Track::new(
                "c",
                vec![
                    Key::new(0.0, x[0]).with_out(x[1]),
                    Key::new(1.0, x[3]).with_in(x[2]),
                ],
                Interpolation::Bezier,
            )
            .expect("the workload's keys are valid")
        })
        .collect()
}

#[cfg(feature = "bench-peers")]
/// Each cubic as kurbo's `CubicBez`.
pub fn kurbo_cubics(cubics: &[[DVec2; 4]]) -> Vec<kurbo::CubicBez> {
    cubics
        .iter()
        .map(|x| {
            kurbo::CubicBez::new(
                (x[0].x, x[0].y),
                (x[1].x, x[1].y),
                (x[2].x, x[2].y),
                (x[3].x, x[3].y),
            )
        })
        .collect()
}

/// `n` squad rotation tracks of 16 keys, random orientations (scaled axes
/// in [−2, 2]³) at key spacings in [0.3, 1.2): the rotation workload of
/// `inbetween bench` and the criterion benchmarks.
pub fn squad_tracks(n: usize, seed: u64) -> Vec<crate::rotation::RotationTrack> {
    use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut t = 0.0;
            let keys = (0..16)
                .map(|_| {
                    let q = glam::DQuat::from_scaled_axis(DVec3::new(
                        r.random_range(-2.0..2.0),
                        r.random_range(-2.0..2.0),
                        r.random_range(-2.0..2.0),
                    ));
                    t += r.random_range(0.3..1.2);
                    RotationKey::new(t, q)
                })
                .collect();
            RotationTrack::new(&format!("r{i}"), keys, RotationInterpolation::Squad)
                .expect("the workload's keys are valid")
        })
        .collect()
}

/// A skeleton of `joints` joints in a random tree (each joint's parent an
/// earlier one) with two clips of 2 s, every joint's rotation animated
/// (slerp, 9 keys) and a third of its translations (linear, 5 keys), and
/// `poses` poses: each clip at a random time, looped, every other pose
/// blending towards the other clip: the skeleton workload of `inbetween
/// bench`.
pub fn skeleton(
    joints: usize,
    poses: usize,
    seed: u64,
) -> (crate::skeleton::Skeleton, Vec<crate::skeleton::Pose>) {
    use crate::clip::Transform;
    use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
    use crate::skeleton::{Blend, NodeChannels, Pose, Skeleton, SkeletonClip, SkeletonNode, Wrap};
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let axis = |r: &mut ChaCha8Rng, s: f64| {
        DVec3::new(
            r.random_range(-s..s),
            r.random_range(-s..s),
            r.random_range(-s..s),
        )
    };
    let nodes: Vec<SkeletonNode> = (0..joints)
        .map(|i| SkeletonNode {
            node: i,
            name: format!("j{i}"),
            parent: (i > 0).then(|| r.random_range(0..i)),
            rest: Transform {
                translation: axis(&mut r, 0.3),
                rotation: glam::DQuat::from_scaled_axis(axis(&mut r, 1.0)),
                scale: DVec3::ONE,
            },
        })
        .collect();
    let clips = (0..2)
        .map(|c| SkeletonClip {
            name: format!("clip{c}"),
            range: (0.0, 2.0),
            channels: (0..joints)
                .map(|i| {
                    let keys = (0..9)
                        .map(|k| {
                            RotationKey::new(
                                0.25 * k as f64,
                                glam::DQuat::from_scaled_axis(axis(&mut r, 1.0)),
                            )
                        })
                        .collect();
                    let rotation =
                        RotationTrack::new(&format!("r{i}"), keys, RotationInterpolation::Slerp)
                            .expect("the workload's keys are valid");
                    let translation = (i % 3 == 0).then(|| {
                        let keys: Vec<Key> = (0..5)
                            .map(|k| Key::new(0.5 * k as f64, axis(&mut r, 0.3)))
                            .collect();
                        Track::new(&format!("t{i}"), keys, Interpolation::Linear)
                            .expect("the workload's keys are valid")
                    });
                    NodeChannels {
                        translation,
                        rotation: Some(rotation),
                        scale: None,
                    }
                })
                .collect(),
        })
        .collect();
    let sk = Skeleton {
        name: "workload".into(),
        joints: (0..joints).collect(),
        inverse_bind: vec![glam::DMat4::IDENTITY; joints],
        nodes,
        clips,
    };
    let poses = (0..poses)
        .map(|i| Pose {
            blend: (i % 2 == 1).then(|| Blend {
                clip: 1,
                time: r.random_range(0.0..2.0),
                weight: r.random_range(0.0..1.0),
            }),
            ..Pose::new(i % 2, r.random_range(0.0..4.0), Wrap::Loop)
        })
        .collect();
    (sk, poses)
}

/// The walker of `examples/walker.gltf` (scripts/walker_example.py): four
/// joints, a walk and a run clip.
pub const WALKER_GLTF: &[u8] = include_bytes!("../examples/walker.gltf");

/// A crowd file of `agents` walkers ([`WALKER_GLTF`], walk blended into
/// run from 2 to 3 units/s) on eight flat 3-D loops and lines, looping at
/// speeds from 0.8 to 3.4 with offsets up to 1.5, drawn from `seed`.
///
/// Errors: those of [`crate::crowd::file::parse_with_files`] (none for
/// this text).
pub fn characters(agents: usize, seed: u64) -> crate::Result<crate::crowd::CrowdFile> {
    let mut paths = vec![];
    for k in 0..8 {
        let (x, z) = ((k % 4) as f64 * 30.0, (k / 4) as f64 * 30.0);
        paths.push(format!(
            r#""p{k}": {{"interpolation": "catmull-rom", "keys": [{{"t": 0, "v": [{}, 0, {}]}}, {{"t": 1, "v": [{}, 0, {}]}}, {{"t": 2, "v": [{}, 0, {}]}}, {{"t": 3, "v": [{}, 0, {}]}}, {{"t": 4, "v": [{}, 0, {}]}}]}}"#,
            x + 10.0, z, x, z + 10.0, x - 10.0, z, x, z - 10.0 + k as f64, x + 10.0, z
        ));
    }
    let mix: Vec<String> = (0..8).map(|k| format!("\"p{k}\": 1")).collect();
    let src = format!(
        r#"{{"version": 1, "up": [0, 1, 0],
        "characters": {{"walker": {{"gltf": "walker.gltf", "blend": {{"clip": "run", "from_speed": 2, "to_speed": 3}}}}}},
        "paths": {{{}}},
        "emitters": [{{"path": {{{}}}, "seed": {seed}, "count": {agents}, "start": {{"uniform": [-60, 0]}},
            "speed": {{"uniform": [0.8, 3.4]}}, "offset": {{"uniform": [-1.5, 1.5]}}, "loop": "loop", "character": "walker"}}]}}"#,
        paths.join(", "),
        mix.join(", ")
    );
    let files =
        std::collections::HashMap::from([("walker.gltf".to_string(), WALKER_GLTF.to_vec())]);
    crate::crowd::file::parse_with_files("characters.json", &src, &files)
}
