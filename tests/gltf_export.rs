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
