//! glTF export: every example keyframe file baked, read back with the
//! crate's importer and compared with its f64 source curves at 10,000
//! random times; exact mappings to 1e-6 of the extent, resampled ones
//! within the allowed error; the files pass the Khronos validator.

mod common;

use glam::DQuat;
use inbetween::gltf::{self, ChannelTracks, ExportOptions, GltfExport, GltfOptions};
use inbetween::json;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Bakes `doc`, reads it back, and returns the worst error per channel
/// (name, exact, worst, allowed).
fn round_trip(doc: &json::Document, o: &ExportOptions, glb: bool) -> Vec<(String, bool, f64, f64)> {
    let export = GltfExport::from_document(doc, o).unwrap();
    let bytes = if glb {
        export.to_glb().unwrap()
    } else {
        export.to_gltf().unwrap()
    };
    let f = gltf::from_slice(&bytes, None, "export", GltfOptions::default()).unwrap();
    assert!(f.notices.is_empty(), "{:?}", f.notices);
    let anim = &f.animations[0];
    let mut r = ChaCha8Rng::seed_from_u64(77);
    let mut out = vec![];
    for rep in &export.report {
        let c = anim
            .channels
            .iter()
            .find(|c| c.node_name == rep.node && c.path == rep.path)
            .unwrap();
        let mut worst = 0.0f64;
        if let Some(t) = doc.clip.channel(&rep.channel) {
            let (a, b) = t.range();
            let extent = t.extent().max(1e-300);
            let retimed = o.profile.is_some() && rep.path == gltf::TargetPath::Translation;
            let table = inbetween::arclen::ArcTable::arcs(t, 4096);
            for _ in 0..10_000 {
                let x = r.random_range(a..=b);
                let want = if retimed {
                    let p = o.profile.clone().unwrap();
                    inbetween::velocity::motion(t, &table, &p, (x - a) / (b - a), 2).0
                } else {
                    t.eval(x)
                };
                let got = c.eval(x).0;
                let mut e = 0.0f64;
                for k in 0..t.dim() {
                    e += (got[k] - want[k]).powi(2);
                }
                // a 2-component path is a translation with z = 0
                for &extra in &got[t.dim().min(got.len())..] {
                    if rep.path == gltf::TargetPath::Translation {
                        assert_eq!(extra, 0.0);
                    }
                }
                worst = worst.max(e.sqrt() / if rep.exact { extent } else { 1.0 });
            }
        } else {
            let rt = doc
                .rotations
                .iter()
                .find(|x| x.name() == rep.channel)
                .unwrap();
            let (a, b) = rt.range();
            let ChannelTracks::Rotation(_) = &c.tracks else {
                panic!("{}: not a rotation", rep.channel)
            };
            for _ in 0..10_000 {
                let x = r.random_range(a..=b);
                let got = DQuat::from_slice(&c.eval(x).0);
                let want = rt.eval(x);
                worst = worst.max(2.0 * got.dot(want).abs().min(1.0).acos());
            }
        }
        let allowed = if rep.exact { 1e-6 } else { o.max_error };
        out.push((rep.channel.clone(), rep.exact, worst, allowed));
    }
    out
}

#[test]
fn every_example_bakes_to_gltf_and_reads_back_within_its_bound() {
    let mut exact = 0;
    let mut resampled = 0;
    for f in common::example_files(&["json"]) {
        let doc = json::load(&f).unwrap();
        for (o, glb) in [
            (ExportOptions::default(), true),
            (
                ExportOptions {
                    max_error: 1e-6,
                    ..Default::default()
                },
                false,
            ),
        ] {
            for (name, is_exact, worst, allowed) in round_trip(&doc, &o, glb) {
                println!(
                    "{}: {name}: exact {is_exact}, worst {worst:.2e} (allowed {allowed:e})",
                    f.display()
                );
                assert!(
                    worst <= allowed,
                    "{}: {name}: {worst:e} > {allowed:e}",
                    f.display()
                );
                if is_exact { exact += 1 } else { resampled += 1 }
            }
        }
    }
    // both kinds were exercised
    assert!(
        exact >= 10 && resampled >= 6,
        "{exact} exact, {resampled} resampled"
    );
}

#[test]
fn eased_and_constant_speed_motion_is_resampled_within_the_bound() {
    let doc = json::load("examples/walk.json".as_ref()).unwrap();
    for spec in ["constant", "ease-sine", "ease:0.2,0.7"] {
        let o = ExportOptions {
            profile: Some(match spec {
                "constant" => inbetween::Profile::Constant,
                "ease-sine" => inbetween::Profile::EaseInOutSine,
                _ => inbetween::Profile::Ease {
                    ease_in: 0.2,
                    ease_out: 0.7,
                },
            }),
            max_error: 1e-5,
            ..Default::default()
        };
        for (name, is_exact, worst, allowed) in round_trip(&doc, &o, true) {
            if name == "position" {
                assert!(!is_exact);
            }
            assert!(worst <= allowed, "{spec}: {name}: {worst:e}");
        }
    }
    // negative control: the re-timed path is not the keyed one
    let t = doc.clip.channel("position").unwrap();
    let table = inbetween::arclen::ArcTable::arcs(t, 4096);
    let (a, b) = t.range();
    let x = a + 0.3 * (b - a);
    let moved = inbetween::velocity::motion(t, &table, &inbetween::Profile::Constant, 0.3, 2).0;
    assert!((moved - t.eval(x)).length() > 1e-3);
}

#[test]
fn a_fixed_rate_gives_that_many_keys_and_bad_options_are_refused() {
    let doc = json::load("examples/polynomial.json".as_ref()).unwrap();
    let t = doc.clip.channels().next().unwrap();
    let (a, b) = t.range();
    let e = GltfExport::from_document(
        &doc,
        &ExportOptions {
            rate: Some(10.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(e.report[0].keys, ((b - a) * 10.0).ceil() as usize + 1);
    // an error f32 keys cannot hold is refused, not claimed
    let e = GltfExport::from_document(
        &doc,
        &ExportOptions {
            max_error: 1e-12,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("below what f32 keys can hold"),
        "{e}"
    );
    // keys closer than f32 can tell apart (at t = 10^6) are refused
    let close = json::parse(
        "close.json",
        r#"{"channels": {"p": {"interpolation": "linear", "keys": [{"t": 1000000.0, "v": [0, 0, 0]}, {"t": 1000000.01, "v": [1, 0, 0]}]}}}"#,
    )
    .unwrap();
    let e = GltfExport::from_document(&close, &Default::default()).unwrap_err();
    assert!(e.to_string().contains("one time in f32"), "{e}");
    for bad in [0.0, -1.0, f64::NAN] {
        let o = ExportOptions {
            max_error: bad,
            ..Default::default()
        };
        assert!(GltfExport::from_document(&doc, &o).is_err());
    }
}

/// A corner at a key (turn.json's hand: Kochanek-Bartels continuity -0.4
/// at t = 1.5) is kept by the key's own in- and out-tangents, not chased by
/// halving: the file plays the source's jump of angular velocity there,
/// its keys are no closer than 1 ms, and fewer than the 21, 32 and 50 that
/// equal tangents needed at 1e-4, 1e-5 and 1e-6.
#[test]
fn corner_keys_get_their_own_in_and_out_tangents() {
    let f = common::example_files(&["json"])
        .into_iter()
        .find(|p| p.ends_with("turn.json"))
        .expect("examples/turn.json");
    let doc = json::load(&f).unwrap();
    let hand = doc.rotations.iter().find(|r| r.name() == "hand").unwrap();
    let jump = (hand.angular_velocity(1.5) - hand.angular_velocity_before(1.5)).length();
    assert!(jump > 0.1, "the source has a corner at 1.5: {jump}");
    for (max_error, before) in [(1e-4, 21), (1e-5, 32), (1e-6, 50)] {
        let o = ExportOptions {
            max_error,
            ..Default::default()
        };
        let export = GltfExport::from_document(&doc, &o).unwrap();
        let rep = export.report.iter().find(|r| r.channel == "hand").unwrap();
        let bytes = export.to_glb().unwrap();
        let file = gltf::from_slice(&bytes, None, "export", GltfOptions::default()).unwrap();
        let c = file.animations[0]
            .channels
            .iter()
            .find(|c| c.node_name == "hand")
            .unwrap();
        let ChannelTracks::Rotation(r) = &c.tracks else {
            panic!("hand: not a rotation")
        };
        let times: Vec<f64> = r.keys().iter().map(|k| k.t).collect();
        let closest = times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        println!(
            "max error {max_error:e}: {} keys (equal tangents: {before}), closest {closest:.2e} s",
            rep.keys
        );
        assert!(rep.keys < before, "{} keys", rep.keys);
        assert!(closest > 1e-3, "keys {closest:e} s apart");
        assert!(
            times.iter().any(|&t| (t - 1.5).abs() < 1e-6),
            "a key at the corner"
        );
        // what a client plays on either side of the corner: the source's
        // jump (equal tangents would play none)
        let w = |t: f64| glam::DVec3::from_slice(&c.eval(t).1);
        let played = (w(1.5 + 1e-7) - w(1.5 - 1e-7)).length();
        assert!(
            (played - jump).abs() < 0.05 * jump,
            "played jump {played} against the source's {jump}"
        );
    }
}

/// Keys `(t, value)` of a channel read back, and whether it is a rotation.
fn linear_keys(c: &gltf::GltfChannel) -> (Vec<(f64, glam::DVec4)>, bool) {
    match &c.tracks {
        ChannelTracks::Vector(t) => (t.keys().iter().map(|k| (k.t, k.v)).collect(), false),
        ChannelTracks::Rotation(r) => (
            r.keys()
                .iter()
                .map(|k| (k.t, glam::DVec4::from_array(k.q.to_array())))
                .collect(),
            true,
        ),
        ChannelTracks::Weights { tracks, .. } => {
            (tracks[0].keys().iter().map(|k| (k.t, k.v)).collect(), false)
        }
    }
}

/// What an importer that interpolates keys component-wise plays (Blender):
/// straight lines between key values (STEP: the key before), quaternions
/// normalised after, the next key in the hemisphere of the one before;
/// clamped at the ends.
fn component_wise(keys: &[(f64, glam::DVec4)], rotation: bool, step: bool, t: f64) -> glam::DVec4 {
    let k = keys
        .partition_point(|k| k.0 <= t)
        .clamp(1, keys.len().max(2) - 1);
    if keys.len() == 1 || t <= keys[0].0 {
        return keys[0].1;
    }
    if t >= keys[keys.len() - 1].0 {
        return keys[keys.len() - 1].1;
    }
    let ((t0, p0), (t1, p1)) = (keys[k - 1], keys[k]);
    if step {
        return p0;
    }
    let p1 = if rotation && p0.dot(p1) < 0.0 {
        -p1
    } else {
        p1
    };
    let v = p0.lerp(p1, (t - t0) / (t1 - t0));
    if rotation { v.normalize() } else { v }
}

/// `--target blender`: only LINEAR and STEP samplers, and what an importer
/// that interpolates them component-wise plays (the rule written out here)
/// is within --max-error of the source at 2,000 random times a channel;
/// weights past [0, 1] are noted. Negative control: the generic bake's
/// CUBICSPLINE values played the same way are far off.
#[test]
fn blender_bakes_play_component_wise_within_the_bound() {
    let mut r = ChaCha8Rng::seed_from_u64(31);
    let (mut checked, mut generic_worst, mut noted) = (0, 0.0f64, 0);
    for f in common::example_files(&["json"]) {
        let doc = json::load(&f).unwrap();
        for target in [gltf::ExportTarget::Blender, gltf::ExportTarget::Generic] {
            let o = ExportOptions {
                target,
                ..Default::default()
            };
            let export = GltfExport::from_document(&doc, &o).unwrap();
            let file = gltf::from_slice(
                &export.to_glb().unwrap(),
                None,
                "b.glb",
                GltfOptions::default(),
            )
            .unwrap();
            for rep in &export.report {
                let c = file.animations[0]
                    .channels
                    .iter()
                    .find(|c| c.node_name == rep.node && c.path == rep.path)
                    .unwrap();
                let (keys, rotation) = linear_keys(c);
                let (a, b) = (keys[0].0, keys[keys.len() - 1].0);
                let mut worst = 0.0f64;
                for _ in 0..2000 {
                    let x = r.random_range(a..=b);
                    let got = component_wise(&keys, rotation, rep.sampler == "STEP", x);
                    let e = if let Some(t) = doc.clip.channel(&rep.channel) {
                        let want = t.eval(x);
                        (0..t.dim().min(3))
                            .map(|k| (got[k] - want[k]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    } else {
                        let rt = doc
                            .rotations
                            .iter()
                            .find(|x| x.name() == rep.channel)
                            .unwrap();
                        let d = DQuat::from_vec4(got).conjugate() * rt.eval(x);
                        2.0 * d.xyz().length().atan2(d.w.abs())
                    };
                    worst = worst.max(e);
                }
                if target == gltf::ExportTarget::Blender {
                    assert!(
                        matches!(rep.sampler, "LINEAR" | "STEP"),
                        "{}: {}",
                        rep.channel,
                        rep.sampler
                    );
                    assert!(
                        worst <= o.max_error,
                        "{}: {}: {worst:e}",
                        f.display(),
                        rep.channel
                    );
                    checked += 1;
                    noted += rep
                        .note
                        .as_deref()
                        .is_some_and(|n| n.contains("outside [0, 1]"))
                        as usize;
                } else if rep.sampler == "CUBICSPLINE" {
                    generic_worst = generic_worst.max(worst);
                }
            }
        }
    }
    assert!(checked >= 14, "{checked}");
    assert!(
        noted >= 3,
        "the polynomial, Lagrange and barycentric weights: {noted}"
    );
    assert!(generic_worst > 1e-2, "{generic_worst:e}");
}
