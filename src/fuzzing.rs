//! Whole-pipeline exercises for the fuzz targets under `fuzz/` and their
//! regression tests: load or build whatever the input describes, then
//! evaluate, measure and sample it every way the crate offers (CPU paths).
//! Anything may be rejected with an `Error`; nothing may panic or hang.

use crate::arclen::{self, Adaptive, ArcTable};
use crate::cpu::fast::{FastBatch, Threads};
use crate::interp::Interpolation;
use crate::keys::Key;
use crate::packed::batch::{Batch, Query};
use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
use crate::track::{Extrapolation, Track};
use crate::velocity::{Profile, motion};
use glam::{DQuat, DVec4};

/// Times worth probing on a track: ends, inside, outside, and odd values.
fn probe_times(t: &Track) -> Vec<f64> {
    let (a, b) = t.range();
    let d = b - a;
    vec![
        a,
        b,
        a + 0.37 * d,
        a - 1.0,
        b + 1.0,
        a - 3.5 * d,
        b + 7.25 * d,
        f64::NAN,
        f64::INFINITY,
        -0.0,
    ]
}

/// Evaluates, packs, measures and samples one validated track.
pub fn exercise_track(t: &Track) {
    for tm in probe_times(t) {
        let e = t.eval_full(tm);
        std::hint::black_box(e);
    }
    if t.interpolation().is_piecewise()
        && let Ok(b) = Batch::from_tracks([t])
    {
        let _ = crate::cpu::eval::grid(&b, 7, true);
        let qs: Vec<Query> = probe_times(t)
            .into_iter()
            .map(|t| Query { track: 0, t })
            .collect();
        let _ = crate::cpu::eval::queries(&b, &qs, true);
        let _ = crate::cpu::eval::queries(&b, &qs[..7], true);
        if let Ok(f) = FastBatch::from_tracks([t]) {
            let _ = f.grid(5, Threads::One);
            let _ = f.queries(&qs[..7], Threads::One);
        }
        let _ = crate::cpu::arclen::tables(&b, 16);
    }
    let extent = t.extent();
    let len = arclen::length(t, 1e-6 * extent.max(1e-300));
    std::hint::black_box(len);
    let tab = ArcTable::adaptive(t, Adaptive::new(1e-3 * extent.max(1e-300)));
    let uni = ArcTable::uniform(t, 32);
    for tau in [0.0, 0.3, 1.0] {
        for p in [
            Profile::Constant,
            Profile::EaseInOutSine,
            Profile::Ease {
                ease_in: 0.2,
                ease_out: 0.9,
            },
        ] {
            std::hint::black_box(motion(t, &tab, &p, tau, 1));
            std::hint::black_box(motion(t, &uni, &p, tau, 2));
        }
    }
}

/// Parses JSON bytes (lossily as UTF-8) and exercises every channel and curve.
pub fn exercise_json(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let Ok(doc) = crate::json::parse("fuzz", &text) else {
        return;
    };
    for t in doc.clip.channels() {
        exercise_track(t);
    }
    for r in &doc.rotations {
        exercise_rotation(r);
    }
    for c in &doc.curves {
        for u in [0.0, 0.5, 1.0, -1.0, 2.0] {
            std::hint::black_box(c.eval(u));
        }
        let ext = c
            .points
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0, f64::max);
        std::hint::black_box(arclen::length(c, 1e-6 * ext.max(1e-300)));
    }
}

/// Builds a track from raw numbers (any f64 bit patterns: NaN, infinities,
/// subnormals, huge and tiny magnitudes) and exercises it when it validates.
/// `shape` picks the interpolant, the extrapolation and the dimension.
pub fn exercise_raw(shape: u32, numbers: &[f64]) {
    let interps = [
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::Hermite,
        Interpolation::CatmullRom,
        Interpolation::Cardinal { tension: 0.25 },
        Interpolation::KochanekBartels,
        Interpolation::Bezier,
        Interpolation::Polynomial,
        Interpolation::Lagrange,
        Interpolation::Barycentric,
    ];
    let interp = interps[(shape % interps.len() as u32) as usize];
    let extrap = [
        Extrapolation::Clamp,
        Extrapolation::Linear,
        Extrapolation::Cycle,
        Extrapolation::PingPong,
    ][((shape >> 4) % 4) as usize];
    let dim = 1 + ((shape >> 6) % 4) as usize;
    // per key: t, v (dim), in (dim), out (dim), T, C, B
    let per = 1 + 3 * dim + 3;
    // times: the first number, then increments by the magnitudes of the rest
    let mut time = 0.0f64;
    let keys: Vec<Key> = numbers
        .chunks_exact(per)
        .take(if interp.is_piecewise() { 256 } else { 24 })
        .enumerate()
        .map(|(i, c)| {
            time = if i == 0 { c[0] } else { time + c[0].abs() };
            let v = |o: usize| {
                let mut a = [0.0; 4];
                a[..dim].copy_from_slice(&c[o..o + dim]);
                DVec4::from_array(a)
            };
            let mut k = Key::from_dvec4(time, v(1), dim);
            k.tin = Some((v(1 + dim), dim));
            k.tout = Some((v(1 + 2 * dim), dim));
            k.tcb = crate::keys::Tcb::new(c[per - 3], c[per - 2], c[per - 1]);
            k
        })
        .collect();
    // the same keys as a rotation track: value components as a
    // quaternion (padded with w = 1), out tangents as cubic-spline tangents
    let rot_interps = [
        RotationInterpolation::Step,
        RotationInterpolation::Slerp,
        RotationInterpolation::Nlerp,
        RotationInterpolation::Squad,
        RotationInterpolation::KochanekBartels,
        RotationInterpolation::CubicSpline,
    ];
    let ri = rot_interps[((shape >> 8) % rot_interps.len() as u32) as usize];
    let rkeys: Vec<RotationKey> = keys
        .iter()
        .map(|k| {
            let mut q = k.v;
            if dim < 4 {
                q.w = 1.0;
            }
            RotationKey {
                t: k.t,
                q: DQuat::from_vec4(q),
                tcb: k.tcb,
                tangents: k.tin.zip(k.tout).map(|(a, b)| (a.0, b.0)),
            }
        })
        .collect();
    let rextrap = if extrap == Extrapolation::Linear {
        Extrapolation::Clamp
    } else {
        extrap
    };
    if let Ok(r) = RotationTrack::normalized("fuzz-rotation", rkeys, ri)
        .and_then(|r| r.with_extrapolation(rextrap))
    {
        exercise_rotation(&r);
    }
    if let Ok(t) = Track::new("fuzz", keys, interp) {
        exercise_track(&t.with_extrapolation(extrap));
    }
}

/// Evaluates a rotation track at its probe times, in f64 and packed for
/// the f32 CPU mirror (with angular velocity).
pub fn exercise_rotation(r: &RotationTrack) {
    let (a, b) = r.range();
    let d = b - a;
    let times = [
        a,
        b,
        a + 0.37 * d,
        a - 1.0,
        b + 1.0,
        b + 7.25 * d,
        f64::NAN,
        -0.0,
    ];
    for &t in &times {
        std::hint::black_box(r.eval_full(t));
    }
    let mut batch = Batch::new();
    if batch.push_rotation(r).is_ok() {
        let qs: Vec<Query> = times.iter().map(|&t| Query { track: 0, t }).collect();
        let _ = std::hint::black_box(crate::cpu::eval::queries(&batch, &qs, true));
        let _ = std::hint::black_box(crate::cpu::eval::grid(&batch, 17, true));
    }
}

/// The `tracks` fuzz target's input: 4 bytes of shape, then 8-byte numbers
/// (even bit patterns become tame numbers in [-10, 10], odd ones any f64).
pub fn exercise_track_bytes(data: &[u8]) {
    if data.len() < 4 {
        return;
    }
    let shape = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
    let numbers: Vec<f64> = data[4..]
        .chunks_exact(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            let bits = u64::from_le_bytes(b);
            if bits & 1 == 0 {
                ((bits >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 20.0
            } else {
                f64::from_bits(bits)
            }
        })
        .collect();
    exercise_raw(shape, &numbers);
}

/// Imports arbitrary bytes as glTF (strict and normalising); whatever loads
/// has every channel evaluated at its ends, inside, outside and at NaN,
/// its tracks packed (positions, rotations and weights) and evaluated on
/// the CPU mirror with derivatives, its transform clip posed, and its
/// skins' joint matrices computed ([`exercise_skins`]).
pub fn exercise_gltf(data: &[u8]) {
    for normalize_rotations in [false, true] {
        let opts = crate::gltf::GltfOptions {
            normalize_rotations,
            ..Default::default()
        };
        let Ok(file) = crate::gltf::from_slice(data, None, "fuzz", opts) else {
            continue;
        };
        for a in &file.animations {
            let (t0, tn) = a.range();
            let times = [t0, tn, 0.5 * (t0 + tn), t0 - 1.0, tn + 1.0, f64::NAN];
            for c in &a.channels {
                for &t in &times {
                    std::hint::black_box(c.eval(t));
                }
            }
            let clip = a.transform_clip(&file);
            for &t in &times {
                std::hint::black_box(clip.matrices(t));
            }
            if let Ok((batch, _)) = a.batch() {
                let qs: Vec<Query> = (0..batch.len() as u32)
                    .flat_map(|track| times[..5].iter().map(move |&t| Query { track, t }))
                    .collect();
                let _ = std::hint::black_box(crate::cpu::eval::queries(&batch, &qs, true));
            }
        }
        exercise_skins(&file);
    }
}

/// Every skin of a loaded file as a skeleton, posed under every clip (and
/// blended with the next) at its ends, inside and outside, looped and
/// clamped, on the f64 reference and the f32 mirror, in both spaces.
fn exercise_skins(file: &crate::gltf::GltfFile) {
    use crate::skeleton::{Blend, Pose, Skeleton, Space, Wrap};
    for s in 0..file.skins.len() {
        let Ok(sk) = Skeleton::from_gltf(file, s) else {
            continue;
        };
        let n = sk.clips.len();
        let mut poses = vec![];
        for (c, clip) in sk.clips.iter().enumerate() {
            let (t0, tn) = clip.range;
            for t in [t0, tn, 0.5 * (t0 + tn), t0 - 1.0, tn + 1.0] {
                for wrap in [Wrap::Clamp, Wrap::Loop] {
                    poses.push(Pose::new(c, t, wrap));
                    poses.push(Pose {
                        blend: Some(Blend {
                            clip: (c + 1) % n,
                            time: t,
                            weight: 0.5,
                        }),
                        ..Pose::new(c, t, wrap)
                    });
                }
            }
        }
        for space in [Space::World, Space::Skin] {
            let _ = std::hint::black_box(sk.joint_matrices_f64(&poses, space));
            let _ = std::hint::black_box(sk.joint_matrices(
                &poses,
                space,
                crate::cpu::fast::Threads::One,
            ));
        }
    }
}

/// The most agents, table intervals and Newton steps an input may ask for
/// before [`exercise_crowd`] skips it (valid input that only takes long:
/// 2^27 agents parse in minutes and gigabytes).
const CROWD_BUDGET: f64 = 4096.0;

/// Whether a crowd file's JSON asks for more work than [`CROWD_BUDGET`]:
/// an emitter's `count`, or `rate × (until − from)`, or the `table`.
fn crowd_too_big(v: &serde_json::Value) -> bool {
    let num = |v: &serde_json::Value, k: &str| v.get(k).and_then(|x| x.as_f64());
    if num(v, "table").is_some_and(|t| t > CROWD_BUDGET) {
        return true;
    }
    let emitters = v.get("emitters").and_then(|e| e.as_array());
    emitters.into_iter().flatten().any(|e| {
        let count = num(e, "count").unwrap_or(0.0);
        let span = num(e, "until").unwrap_or(0.0) - num(e, "from").unwrap_or(0.0);
        let rated = num(e, "rate").unwrap_or(0.0) * span;
        !(count <= CROWD_BUDGET && rated.abs() <= CROWD_BUDGET)
    })
}

/// Parses arbitrary bytes as a crowd file (references resolved inside
/// `examples/`); whatever loads is checked ([`crate::crowd::CrowdFile::check`]),
/// evaluated at several frame times on the f32 mirror (one thread and
/// all), its particles computed, its first agents placed by the f64
/// reference, and streamed as frames.
pub fn exercise_crowd(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|v| crowd_too_big(&v)) {
        return;
    }
    let dir = std::path::Path::new("examples");
    let Ok(cf) = crate::crowd::file::parse("fuzz.json", &text, dir, false) else {
        return;
    };
    assert!(cf.check().is_ok(), "a parsed crowd file is consistent");
    let c = &cf.crowd;
    let times = [0.0, 0.5, -3.25, 17.0, 1e6, f64::NAN, 1e31];
    for &t in &times {
        let one = c.eval_cpu(t);
        let all = c.eval_cpu_threads(t, Threads::All);
        match (&one, &all) {
            (Ok(a), Ok(b)) => assert_eq!(a, b, "one thread and all agree"),
            (Err(_), Err(_)) => {}
            _ => panic!("one thread and all disagree on whether time {t} evaluates"),
        }
        let _ = std::hint::black_box(cf.particles_at(t));
    }
    for i in 0..c.agents().len().min(8) {
        std::hint::black_box(c.reference(i, 0.5, None));
    }
    // characters: the f32 mirror's palettes and gaits at every time, the
    // f64 reference's gait, finite wherever they are given
    if cf.characters.any() {
        for &t in &times {
            if let Ok((pal, gaits)) = cf.characters.palettes_f32(c, t, Threads::One) {
                assert!(
                    pal.iter().flatten().flatten().all(|x| x.is_finite()),
                    "character palettes are finite"
                );
                assert!(gaits.iter().flatten().all(|x| x.is_finite()));
            }
            for i in 0..c.agents().len().min(8) {
                let g = cf.characters.gait_f64(c, i, t);
                assert!(
                    !t.is_finite()
                        || t.abs() > 1e30
                        || (g.phase.is_finite() && g.speed.is_finite())
                );
            }
        }
    }
    if let Ok(frames) = cf.frames(times[..5].iter().copied(), crate::bake::Device::Cpu) {
        for f in frames {
            let _ = std::hint::black_box(f);
        }
    }
}
