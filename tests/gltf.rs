//! glTF 2.0 import: files written here (embedded, external and GLB), each
//! interpolation mode and path, CUBICSPLINE checked against the
//! specification's formula computed here in f64.

mod common;

use common::{bin, run_ok};
use glam::{DQuat, DVec3, DVec4};
use inbetween::Error;
use inbetween::bake::Device;
use inbetween::gltf::{self, ChannelTracks, GltfFile, GltfOptions, TargetPath};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::path::Path;

/// Writes glTF: accessors over one binary buffer.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    /// The mesh's morph-target POSITION accessors.
    targets: Vec<usize>,
}

impl Builder {
    /// `n` morph targets for the mesh (POSITION displacements of its three
    /// vertices), as the last accessors.
    fn morph_targets(&mut self, n: usize) {
        self.targets = (1..=n)
            .map(|j| {
                let d = 0.1 * j as f32;
                self.floats(&[0.0, 0.0, d, d, 0.0, 0.0, 0.0, d, 0.0], "VEC3")
            })
            .collect();
    }

    /// Pads the binary buffer to 4 bytes (every view starts aligned).
    fn align(&mut self) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
    }

    /// An integer accessor of glTF component type `ctype` (5120 i8, 5121
    /// u8, 5122 i16, 5123 u16, 5125 u32).
    fn ints(&mut self, data: &[i64], ctype: u32, ty: &str, normalized: bool) -> usize {
        self.align();
        let offset = self.bin.len();
        for &x in data {
            match ctype {
                5120 => self.bin.push(x as i8 as u8),
                5121 => self.bin.push(x as u8),
                5122 => self.bin.extend_from_slice(&(x as i16).to_le_bytes()),
                5123 => self.bin.extend_from_slice(&(x as u16).to_le_bytes()),
                _ => self.bin.extend_from_slice(&(x as u32).to_le_bytes()),
            }
        }
        let comps = if ty == "VEC4" { 4 } else { 1 };
        self.views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": self.bin.len() - offset}),
        );
        let mut acc = json!({
            "bufferView": self.views.len() - 1,
            "componentType": ctype,
            "count": data.len() / comps,
            "type": ty,
        });
        if normalized {
            acc["normalized"] = json!(true);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    /// Raw bytes as a buffer view of their own; its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        self.align();
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    fn floats(&mut self, data: &[f32], ty: &str) -> usize {
        self.align();
        let comps = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            _ => unreachable!(),
        };
        let offset = self.bin.len();
        for x in data {
            self.bin.extend_from_slice(&x.to_le_bytes());
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        let mut acc = json!({
            "bufferView": self.views.len() - 1,
            "componentType": 5126,
            "count": data.len() / comps,
            "type": ty,
        });
        if ty != "VEC4" {
            let comp = |c: usize| data.iter().skip(c).step_by(comps).cloned();
            let min: Vec<f32> = (0..comps)
                .map(|c| comp(c).fold(f32::INFINITY, f32::min))
                .collect();
            let max: Vec<f32> = (0..comps)
                .map(|c| comp(c).fold(f32::NEG_INFINITY, f32::max))
                .collect();
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn doc(&self, animations: Value, uri: Option<String>) -> Value {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        json!({
            "asset": {"version": "2.0"},
            "nodes": [
                {"name": "hip", "translation": [0.0, 1.0, 0.0]},
                {"name": "arm", "scale": [2.0, 2.0, 2.0]},
                {"name": "face", "mesh": 0}
            ],
            "meshes": [{
                "primitives": [{
                    "attributes": {"POSITION": 0},
                    "targets": self.targets.iter().map(|&t| json!({"POSITION": t})).collect::<Vec<_>>(),
                }],
                "weights": vec![0; self.targets.len()],
            }],
            "scenes": [{"nodes": [0, 1, 2]}],
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
            "animations": animations,
        })
    }

    fn embedded(&self, animations: Value) -> Vec<u8> {
        use base64::Engine;
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        );
        serde_json::to_vec(&self.doc(animations, Some(uri))).unwrap()
    }

    fn glb(&self, animations: Value) -> Vec<u8> {
        let j = serde_json::to_vec(&self.doc(animations, None)).unwrap();
        common::rig::glb(&j, &self.bin)
    }
}

fn channel(sampler: usize, node: usize, path: &str) -> Value {
    json!({"sampler": sampler, "target": {"node": node, "path": path}})
}

fn sampler(input: usize, output: usize, interp: &str) -> Value {
    json!({"input": input, "output": output, "interpolation": interp})
}

/// Key times with unequal intervals (t_d = 0.5, 1.5, 0.25): a t_d mistake shows.
const TIMES: [f32; 4] = [0.25, 0.75, 2.25, 2.5];
const WEIGHTS: usize = 6;

/// The test scene's data, f32 as stored.
struct Data {
    times: Vec<f32>,
    /// CUBICSPLINE translation: per key (a, v, b)
    trans: Vec<[[f32; 3]; 3]>,
    /// CUBICSPLINE rotation: per key (a, v, b)
    rot: Vec<[[f32; 4]; 3]>,
    /// LINEAR rotation keys
    lin_rot: Vec<[f32; 4]>,
    /// STEP scale keys
    scale: Vec<[f32; 3]>,
    /// CUBICSPLINE weights: per key (a, v, b) × WEIGHTS
    weights: Vec<[[f32; WEIGHTS]; 3]>,
}

fn unit(r: &mut ChaCha8Rng) -> [f32; 4] {
    let q = DQuat::from_scaled_axis(DVec3::new(
        r.random_range(-1.5..1.5),
        r.random_range(-1.5..1.5),
        r.random_range(-1.5..1.5),
    ))
    .as_quat()
    .normalize();
    q.to_array()
}

fn data(seed: u64) -> Data {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let mut v3 = |s: f32| -> [f32; 3] { std::array::from_fn(|_| r.random_range(-s..s)) };
    let trans = (0..4).map(|_| [v3(3.0), v3(5.0), v3(3.0)]).collect();
    let scale = (0..4).map(|_| v3(2.0)).collect();
    let mut r = ChaCha8Rng::seed_from_u64(seed + 1);
    let rot = (0..4)
        .map(|_| {
            let q = unit(&mut r);
            let t = |r: &mut ChaCha8Rng| std::array::from_fn(|_| r.random_range(-0.4f32..0.4));
            [t(&mut r), q, t(&mut r)]
        })
        .collect();
    let lin_rot = (0..4).map(|_| unit(&mut r)).collect();
    let weights = (0..4)
        .map(|_| {
            let w = |r: &mut ChaCha8Rng| std::array::from_fn(|_| r.random_range(-1.0f32..1.0));
            [w(&mut r), w(&mut r), w(&mut r)]
        })
        .collect();
    Data {
        times: TIMES.to_vec(),
        trans,
        rot,
        lin_rot,
        scale,
        weights,
    }
}

/// The test scene: animation "walk" with every path and mode.
fn scene(d: &Data) -> (Builder, Value) {
    let mut b = Builder::default();
    // accessor 0: the morph mesh's positions (its six morph targets last)
    b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = b.floats(&d.times, "SCALAR");
    let trans: Vec<f32> = d.trans.iter().flat_map(|k| k.concat()).collect();
    let t = b.floats(&trans, "VEC3");
    let rot: Vec<f32> = d.rot.iter().flat_map(|k| k.concat()).collect();
    let r = b.floats(&rot, "VEC4");
    let lin: Vec<f32> = d.lin_rot.concat();
    let lr = b.floats(&lin, "VEC4");
    let sc: Vec<f32> = d.scale.concat();
    let s = b.floats(&sc, "VEC3");
    let w: Vec<f32> = d.weights.iter().flat_map(|k| k.concat()).collect();
    let wa = b.floats(&w, "SCALAR");
    b.morph_targets(6);
    let anims = json!([
        {
            "name": "walk",
            "samplers": [
                sampler(input, t, "CUBICSPLINE"),
                sampler(input, r, "CUBICSPLINE"),
                sampler(input, s, "STEP"),
                sampler(input, wa, "CUBICSPLINE"),
                sampler(input, lr, "LINEAR"),
            ],
            "channels": [
                channel(0, 0, "translation"),
                channel(1, 0, "rotation"),
                channel(2, 1, "scale"),
                channel(3, 2, "weights"),
                channel(4, 1, "rotation"),
            ]
        },
        {
            "name": "wave",
            "samplers": [sampler(input, lr, "LINEAR")],
            "channels": [channel(0, 1, "rotation")]
        }
    ]);
    (b, anims)
}

fn import(bytes: &[u8]) -> GltfFile {
    gltf::from_slice(bytes, None, "test.gltf", GltfOptions::default()).unwrap()
}

/// The specification's CUBICSPLINE formula, in f64, per component.
fn spec_cubic(times: &[f32], k: usize, h: f64, v0: f64, b0: f64, v1: f64, a1: f64) -> f64 {
    let td = times[k + 1] as f64 - times[k] as f64;
    let (h2, h3) = (h * h, h * h * h);
    (2.0 * h3 - 3.0 * h2 + 1.0) * v0
        + td * (h3 - 2.0 * h2 + h) * b0
        + (-2.0 * h3 + 3.0 * h2) * v1
        + td * (h3 - h2) * a1
}

/// Spec sample points: every key, and h = 0.3, 0.5, 0.8 in every interval.
fn points(times: &[f32]) -> Vec<(usize, f64)> {
    let mut p = vec![];
    for k in 0..times.len() - 1 {
        for h in [0.0, 0.3, 0.5, 0.8] {
            p.push((k, h));
        }
    }
    p.push((times.len() - 2, 1.0));
    p
}

fn time_of(times: &[f32], k: usize, h: f64) -> f64 {
    let (a, b) = (times[k] as f64, times[k + 1] as f64);
    if h == 1.0 { b } else { a + h * (b - a) }
}

fn angle(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

#[test]
fn cubicspline_follows_the_specification_with_key_interval_scaling() {
    let d = data(1);
    let (b, anims) = scene(&d);
    let f = import(&b.embedded(anims));
    let walk = f.animation("walk").unwrap();
    let tr = &walk.channels[0];
    assert_eq!(
        (tr.name().as_str(), tr.sampler, tr.keys),
        ("hip/translation", "CUBICSPLINE", 4)
    );
    let mut worst_without_td = 0.0f64;
    for (k, h) in points(&d.times) {
        let t = time_of(&d.times, k, h);
        let (v, _) = tr.eval(t);
        for (c, &vc) in v.iter().enumerate() {
            let (a1, v0, b0, v1) = (
                d.trans[k + 1][0][c] as f64,
                d.trans[k][1][c] as f64,
                d.trans[k][2][c] as f64,
                d.trans[k + 1][1][c] as f64,
            );
            let want = spec_cubic(&d.times, k, h, v0, b0, v1, a1);
            assert!(
                (vc - want).abs() < 1e-12,
                "key {k} h {h} comp {c}: {} vs {want}",
                vc
            );
            // the classic mistake: tangents used without t_d
            let no_td = (2.0 * h.powi(3) - 3.0 * h * h + 1.0) * v0
                + (h.powi(3) - 2.0 * h * h + h) * b0
                + (-2.0 * h.powi(3) + 3.0 * h * h) * v1
                + (h.powi(3) - h * h) * a1;
            worst_without_td = worst_without_td.max((no_td - want).abs());
        }
    }
    assert!(
        worst_without_td > 0.05,
        "the data must tell t_d from no t_d: {worst_without_td}"
    );

    // rotation: the component cubic, then normalised
    let rot = &walk.channels[1];
    assert!(matches!(rot.tracks, ChannelTracks::Rotation(_)));
    for (k, h) in points(&d.times) {
        let t = time_of(&d.times, k, h);
        let p = DVec4::from_array(std::array::from_fn(|c| {
            spec_cubic(
                &d.times,
                k,
                h,
                d.rot[k][1][c] as f64,
                d.rot[k][2][c] as f64,
                d.rot[k + 1][1][c] as f64,
                d.rot[k + 1][0][c] as f64,
            )
        }));
        let want = DQuat::from_vec4(p.normalize());
        let (v, w) = rot.eval(t);
        let got = DQuat::from_slice(&v);
        assert!(angle(got, want) < 1e-12, "rotation key {k} h {h}");
        assert!((got.length() - 1.0).abs() < 1e-14);
        assert_eq!(w.len(), 3, "angular velocity");
    }

    // morph weights: six of them, CUBICSPLINE
    let wc = &walk.channels[3];
    assert_eq!((wc.path, wc.components()), (TargetPath::Weights, WEIGHTS));
    for (k, h) in points(&d.times) {
        let t = time_of(&d.times, k, h);
        let (v, _) = wc.eval(t);
        assert_eq!(v.len(), WEIGHTS);
        for (c, vc) in v.iter().enumerate() {
            let want = spec_cubic(
                &d.times,
                k,
                h,
                d.weights[k][1][c] as f64,
                d.weights[k][2][c] as f64,
                d.weights[k + 1][1][c] as f64,
                d.weights[k + 1][0][c] as f64,
            );
            assert!((vc - want).abs() < 1e-12, "weight {c} key {k} h {h}");
        }
    }
}

#[test]
fn linear_rotation_is_slerp_and_step_holds() {
    let d = data(2);
    let (b, anims) = scene(&d);
    let f = import(&b.embedded(anims));
    let walk = f.animation("walk").unwrap();
    let lin = &walk.channels[4];
    assert_eq!(
        (lin.name().as_str(), lin.sampler),
        ("arm/rotation", "LINEAR")
    );
    for (k, h) in points(&d.times) {
        let t = time_of(&d.times, k, h);
        let a = DQuat::from_array(d.lin_rot[k].map(f64::from)).normalize();
        let b = DQuat::from_array(d.lin_rot[k + 1].map(f64::from)).normalize();
        // glam's slerp takes the shorter arc too
        let want = a.slerp(b, h);
        let got = DQuat::from_slice(&lin.eval(t).0);
        assert!(
            angle(got, want) < 1e-9,
            "slerp at key {k} h {h}: {}",
            angle(got, want)
        );
    }
    let sc = &walk.channels[2];
    assert_eq!(sc.sampler, "STEP");
    for k in 0..3 {
        let mid = 0.5 * (d.times[k] as f64 + d.times[k + 1] as f64);
        let want = d.scale[k].map(f64::from);
        assert_eq!(sc.eval(mid).0, want.to_vec());
    }
    // before the first key and after the last: clamped
    assert_eq!(sc.eval(-1.0).0, d.scale[0].map(f64::from).to_vec());
    assert_eq!(sc.eval(10.0).0, d.scale[3].map(f64::from).to_vec());
    // by index as well as by name
    assert_eq!(f.animation("1").unwrap().name, "wave");
}

#[test]
fn embedded_external_and_glb_load_alike() {
    let d = data(3);
    let (b, anims) = scene(&d);
    let embedded = import(&b.embedded(anims.clone()));
    let glb =
        gltf::from_slice(&b.glb(anims.clone()), None, "t.glb", GltfOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.bin"), &b.bin).unwrap();
    let doc = b.doc(anims, Some("scene.bin".into()));
    let path = dir.path().join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let external = gltf::load(&path, GltfOptions::default()).unwrap();
    assert_eq!(embedded, glb);
    assert_eq!(embedded, external);
    assert_eq!(embedded.animations.len(), 2);
    assert!(
        embedded.unsupported.is_empty(),
        "{:?}",
        embedded.unsupported
    );
}

#[test]
fn transform_clip_gives_trs_matrices() {
    let d = data(4);
    let (b, anims) = scene(&d);
    let f = import(&b.embedded(anims));
    let clip = f.animation("walk").unwrap().transform_clip(&f);
    let t = 1.1;
    let m = clip.matrices(t);
    let names: Vec<&str> = m.iter().map(|x| x.0).collect();
    assert_eq!(names, ["hip", "arm"], "nodes with transform channels");
    let walk = f.animation("walk").unwrap();
    let tr = DVec3::from_slice(&walk.channels[0].eval(t).0);
    let rot = DQuat::from_slice(&walk.channels[1].eval(t).0);
    let want = glam::DMat4::from_translation(tr) * glam::DMat4::from_quat(rot);
    assert!(
        m[0].1.abs_diff_eq(want, 1e-12),
        "hip: T·R with rest scale 1"
    );
    // arm: rest translation 0, animated rotation and scale
    let sc = DVec3::from_slice(&walk.channels[2].eval(t).0);
    let ar = DQuat::from_slice(&walk.channels[4].eval(t).0);
    let want = glam::DMat4::from_quat(ar) * glam::DMat4::from_scale(sc);
    assert!(m[1].1.abs_diff_eq(want, 1e-12));
}

/// Float rotation keys a little off unit length, as exporters write them
/// (the Khronos AnimatedTriangle's 0.99984): within the quantised tolerance
/// they are normalised with a notice (refused by `strict`), within
/// `UNIT_TOLERANCE` they load as they are (no notice), past the quantised
/// tolerance they are an error that names `--normalize`.
#[test]
fn float_quaternions_near_unit_are_normalised_with_a_notice() {
    let d = data(5);
    let (mut b, anims) = scene(&d);
    let with = |b: &mut Builder, scale: f64| {
        let mut q = d.lin_rot.clone();
        q[1] = q[1].map(|x| (x as f64 * scale) as f32);
        let acc = b.floats(&q.concat(), "VEC4");
        let mut a = anims.clone();
        a[0]["samplers"][4]["output"] = json!(acc);
        b.embedded(a)
    };
    let load = |bytes: &[u8], strict: bool| {
        gltf::from_slice(
            bytes,
            None,
            "q.gltf",
            GltfOptions {
                strict,
                ..Default::default()
            },
        )
    };
    // 1.5e-4 off: normalised, with a notice naming the channel and key
    let near = with(&mut b, 1.0 - 1.5e-4);
    let f = load(&near, false).unwrap();
    let n: Vec<&String> = f
        .notices
        .iter()
        .filter(|n| n.contains("normalised"))
        .collect();
    assert_eq!(n.len(), 1, "{:?}", f.notices);
    assert!(
        n[0].contains("arm/rotation") && n[0].contains("key 1"),
        "{}",
        n[0]
    );
    let q = DQuat::from_slice(&f.animations[0].channels[4].eval(d.times[1] as f64).0);
    assert!((q.length() - 1.0).abs() < 1e-14);
    match load(&near, true) {
        Err(e) => assert!(e.to_string().contains("refused by --strict"), "{e}"),
        Ok(_) => panic!("strict takes it"),
    }
    // 5e-5 off: within UNIT_TOLERANCE, as it is (negative control)
    let f = load(&with(&mut b, 1.0 - 5e-5), true).unwrap();
    assert!(
        f.notices.iter().all(|n| !n.contains("normalised")),
        "{:?}",
        f.notices
    );
    // 1e-2 off: an error that names --normalize and the key
    let e = load(&with(&mut b, 1.01), false).unwrap_err();
    assert!(
        e.to_string().contains("--normalize") && e.to_string().contains("key 1"),
        "{e}"
    );
}

#[test]
fn bad_files_are_errors_that_name_the_place() {
    let d = data(5);
    let (mut b, anims) = scene(&d);
    // a rotation key that is not unit length: key 2 of the LINEAR rotation
    let mut bad = d.lin_rot.clone();
    bad[2] = bad[2].map(|x| x * 1.1);
    let acc = b.floats(&bad.concat(), "VEC4");
    let mut a = anims.clone();
    a[0]["samplers"][4]["output"] = json!(acc);
    match gltf::from_slice(
        &b.embedded(a.clone()),
        None,
        "bad.gltf",
        GltfOptions::default(),
    ) {
        Err(Error::Gltf {
            file,
            message,
            inner,
        }) => {
            assert_eq!(file, "bad.gltf");
            assert!(
                message.contains("animation 'walk' channel 4 (arm/rotation)"),
                "{message}"
            );
            match inner.as_deref() {
                Some(Error::NotUnit { at, .. }) => assert_eq!(at.key, Some(2)),
                other => panic!("{other:?}"),
            }
        }
        other => panic!("{other:?}"),
    }
    // normalising on request
    let ok = gltf::from_slice(
        &b.embedded(a),
        None,
        "bad.gltf",
        GltfOptions {
            normalize_rotations: true,
            ..Default::default()
        },
    )
    .unwrap();
    let q = DQuat::from_slice(&ok.animations[0].channels[4].eval(d.times[2] as f64).0);
    assert!((q.length() - 1.0).abs() < 1e-14);

    // output count that does not match the inputs
    let mut a = anims.clone();
    a[0]["samplers"][2]["output"] = a[0]["samplers"][0]["output"].clone();
    let e = gltf::from_slice(&b.embedded(a), None, "n.gltf", GltfOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("12 output elements for 4 keys; STEP needs 4"),
        "{e}"
    );

    // malformed JSON: line and column
    let e =
        gltf::from_slice(b"{\n  \"asset\": [", None, "j.gltf", GltfOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::Gltf { .. }) && e.to_string().contains("j.gltf: 2:"),
        "{e}"
    );

    // a file edited into a bad one: the error's text
    let broken = |f: &dyn Fn(&mut Value)| {
        let mut doc: Value = serde_json::from_slice(&b.embedded(anims.clone())).unwrap();
        f(&mut doc);
        gltf::from_slice(
            &serde_json::to_vec(&doc).unwrap(),
            None,
            "b.gltf",
            GltfOptions::default(),
        )
        .unwrap_err()
        .to_string()
    };

    // an accessor past its buffer: an error, not a panic
    let e = broken(&|d| d["accessors"][1]["count"] = json!(1000));
    assert!(e.contains("reads"), "{e}");

    // a required extension is reported, not ignored in silence
    let e = broken(&|d| {
        d["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
        d["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    });
    assert!(e.contains("KHR_mesh_quantization"), "{e}");

    // a mesh whose POSITION accessor does not exist (the gltf crate's
    // validation would index past its accessors)
    let e = broken(&|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99));
    assert!(e.contains("accessor 99 does not exist"), "{e}");

    // what the gltf crate leaves unchecked and then unwraps: errors here
    let e = broken(&|d| d["animations"][0]["channels"][1]["target"]["path"] = json!("pointer"));
    assert!(e.contains("channel 1: the target path is not"), "{e}");
    let e = broken(&|d| d["animations"][0]["channels"][0]["target"]["node"] = json!(7));
    assert!(e.contains("channel 0: node 7 does not exist"), "{e}");
    // a rotation output read as vec3, an unsigned int rotation, bad sparse times
    let e = broken(&|d| d["animations"][0]["samplers"][4]["output"] = json!(2));
    assert!(e.contains("not what glTF allows for rotation"), "{e}");
    let e = broken(&|d| {
        let r = d["animations"][0]["samplers"][4]["output"]
            .as_u64()
            .unwrap() as usize;
        d["accessors"][r]["componentType"] = json!(5125);
    });
    assert!(e.contains("not what glTF allows for rotation"), "{e}");
    // sparse indices that do not increase (the first bytes of the
    // positions' view: two zeros)
    let e = broken(&|d| {
        d["accessors"][1]["sparse"] = json!({"count": 2,
            "indices": {"bufferView": 0, "componentType": 5121},
            "values": {"bufferView": 0}});
    });
    assert!(
        e.contains("sparse index 1 is 0; indices increase strictly"),
        "{e}"
    );

    // a node with a matrix that an animation moves
    let mut doc: Value = serde_json::from_slice(&b.embedded(anims)).unwrap();
    doc["nodes"][1] = json!({"name": "arm", "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,0,0,1]});
    let f = gltf::from_slice(
        &serde_json::to_vec(&doc).unwrap(),
        None,
        "m.gltf",
        GltfOptions::default(),
    )
    .unwrap();
    // imported (over the decomposition), so not listed as not imported: a
    // notice of what the specification forbids, refused by `strict`
    assert!(
        f.notices.iter().any(|u| u.contains("matrix")),
        "{:?}",
        f.notices
    );
    assert!(!f.unsupported.iter().any(|u| u.contains("matrix")));
    assert!(!f.animations[0].channels.is_empty());
    assert_eq!(f.nodes[1].rest.translation, DVec3::new(5.0, 0.0, 0.0));
    let strict = GltfOptions {
        strict: true,
        ..Default::default()
    };
    let e = gltf::from_slice(&serde_json::to_vec(&doc).unwrap(), None, "m.gltf", strict);
    assert!(e.is_err_and(|e| e.to_string().contains("matrix")));
}

#[test]
fn an_animation_bakes_on_the_gpu_as_on_the_cpu() {
    let Some(gpu) = common::gpu() else { return };
    let d = data(6);
    let (b, anims) = scene(&d);
    let f = import(&b.glb(anims));
    let walk = f.animation("walk").unwrap();
    let (batch, _) = walk.batch().unwrap();
    assert_eq!(
        batch.len(),
        1 + 1 + 1 + 2 + 1,
        "six weights take two tracks"
    );
    let (t0, tn) = walk.range();
    let times: Vec<f64> = (0..=200)
        .map(|i| t0 - 0.2 + (tn - t0 + 0.4) * i as f64 / 200.0)
        .collect();
    let baked = walk.bake(Device::Gpu(&gpu), &times, true).unwrap().channels;
    let cpu = walk.bake(Device::Cpu, &times, true).unwrap().channels;
    assert_eq!(baked.len(), walk.channels.len());
    let (mut wv, mut wa, mut wd) = (0.0f64, 0.0f64, 0.0f64);
    for ((c, g), h) in walk.channels.iter().zip(&baked).zip(&cpu) {
        let (n, nd) = (c.components(), c.deriv_components());
        assert_eq!(
            (g.values.len(), g.derivs.len()),
            (n * times.len(), nd * times.len())
        );
        assert_eq!(
            (h.values.len(), h.derivs.len()),
            (n * times.len(), nd * times.len())
        );
        for (k, &t) in times.iter().enumerate() {
            let (want, dwant) = c.eval(t);
            let got: Vec<f64> = g.values[k * n..(k + 1) * n]
                .iter()
                .map(|&x| x as f64)
                .collect();
            let dgot: Vec<f64> = g.derivs[k * nd..(k + 1) * nd]
                .iter()
                .map(|&x| x as f64)
                .collect();
            // the CPU bake is the f64 reference rounded to f32
            for (x, w) in h.values[k * n..(k + 1) * n].iter().zip(&want) {
                assert_eq!(*x, *w as f32);
            }
            if let ChannelTracks::Rotation(_) = c.tracks {
                wa = wa.max(angle(DQuat::from_slice(&got), DQuat::from_slice(&want)));
            } else {
                let scale = want.iter().fold(1.0f64, |m, x| m.max(x.abs()));
                for (g, w) in got.iter().zip(&want) {
                    wv = wv.max((g - w).abs() / scale);
                }
            }
            let dscale = dwant.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (g, w) in dgot.iter().zip(&dwant) {
                wd = wd.max((g - w).abs() / dscale);
            }
        }
    }
    println!(
        "glTF bake on the GPU: values {wv:.1e} relative, rotations {wa:.1e} rad, derivatives {wd:.1e}"
    );
    assert!(wv < 4e-6 && wa < 1e-6 && wd < 1e-5, "{wv:e} {wa:e} {wd:e}");
    // a non-finite time is an error on both paths
    for g in [Device::Gpu(&gpu), Device::Cpu] {
        assert!(matches!(
            walk.bake(g, &[0.0, f64::NAN], false),
            Err(Error::NonFiniteQuery { query: 1, .. })
        ));
    }
}

fn write_glb(dir: &Path) -> std::path::PathBuf {
    let d = data(7);
    let (b, anims) = scene(&d);
    let p = dir.join("model.glb");
    std::fs::write(&p, b.glb(anims)).unwrap();
    p
}

#[test]
fn cli_eval_and_info_on_a_glb() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_glb(dir.path());
    let text = run_ok(&[
        "eval",
        p.to_str().unwrap(),
        "--animation",
        "walk",
        "--samples",
        "5",
        "--device",
        "cpu",
    ]);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..5],
        [
            "t",
            "hip/translation.x",
            "hip/translation.y",
            "hip/translation.z",
            "hip/rotation.x"
        ]
    );
    assert!(header.contains(&"face/weights.5") && header.contains(&"arm/rotation.w"));
    assert_eq!(header.len(), 1 + 3 + 4 + 3 + 6 + 4);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[0][0], TIMES[0] as f64);
    assert_eq!(rows[4][0], TIMES[3] as f64);
    // the values are the library's, to f32 round-trip digits
    let f = gltf::load(&p, GltfOptions::default()).unwrap();
    let walk = f.animation("walk").unwrap();
    let (v, _) = walk.channels[0].eval(rows[2][0]);
    for c in 0..3 {
        assert_eq!(rows[2][1 + c] as f32, v[c] as f32);
    }
    // several animations and no --animation: a usage error naming them
    let out = bin()
        .args(["eval", p.to_str().unwrap(), "--samples", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("'walk', 'wave'"));

    let text = run_ok(&["info", p.to_str().unwrap()]);
    assert!(
        text.contains("animation 0 'walk': 5 channel(s), t 0.25 .. 2.5"),
        "{text}"
    );
    assert!(
        text.contains("hip/rotation: 4 component(s), 4 key(s), CUBICSPLINE, t 0.25 .. 2.5"),
        "{text}"
    );
    assert!(
        text.contains("face/weights: 6 component(s), 4 key(s), CUBICSPLINE"),
        "{text}"
    );
    assert!(
        text.contains("arm/scale: 3 component(s), 4 key(s), STEP"),
        "{text}"
    );
}

#[test]
fn cli_gpu_and_cpu_agree_on_a_glb() {
    if common::gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write_glb(dir.path());
    let run = |device: &str| -> Vec<Vec<f64>> {
        let out = bin()
            .args([
                "eval",
                p.to_str().unwrap(),
                "--animation",
                "walk",
                "--samples",
                "17",
                "--derivative",
                "--device",
                device,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (g, c) = (run("gpu"), run("cpu"));
    for (rg, rc) in g.iter().zip(&c) {
        for (a, b) in rg.iter().zip(rc) {
            assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
}

/// Every sampler mode on every target path, one animation per mode, each
/// value checked against the specification's definition written out here:
/// STEP holds key k; LINEAR is the componentwise lerp (slerp for
/// rotations, via glam); CUBICSPLINE is the Hermite with t_d (normalised for
/// rotations).
#[test]
fn every_mode_and_path_matches_the_specification() {
    let mut r = ChaCha8Rng::seed_from_u64(8);
    let times = TIMES.to_vec();
    let n = times.len();
    let mut b = Builder::default();
    b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = b.floats(&times, "SCALAR");
    // per path: components, accessor type, node
    let paths = [
        ("translation", 3, "VEC3", 0),
        ("rotation", 4, "VEC4", 0),
        ("scale", 3, "VEC3", 1),
        ("weights", WEIGHTS, "SCALAR", 2),
    ];
    // elements[mode][path] = flat f32 output
    let mut data: Vec<Vec<Vec<f32>>> = vec![];
    let mut anims = vec![];
    for mode in ["STEP", "LINEAR", "CUBICSPLINE"] {
        let per = if mode == "CUBICSPLINE" { 3 } else { 1 };
        let mut samplers = vec![];
        let mut channels = vec![];
        let mut per_path = vec![];
        for (pi, &(path, comps, ty, node)) in paths.iter().enumerate() {
            let mut flat = vec![];
            for _ in 0..n {
                for part in 0..per {
                    let value = per == 1 || part == 1;
                    if path == "rotation" && value {
                        flat.extend_from_slice(&unit(&mut r));
                    } else {
                        flat.extend((0..comps).map(|_| r.random_range(-2.0f32..2.0)));
                    }
                }
            }
            let acc = b.floats(&flat, ty);
            samplers.push(sampler(input, acc, mode));
            channels.push(channel(pi, node, path));
            per_path.push(flat);
        }
        data.push(per_path);
        anims
            .push(json!({"name": mode.to_lowercase(), "samplers": samplers, "channels": channels}));
    }
    b.morph_targets(WEIGHTS);
    let f = import(&b.glb(json!(anims)));
    assert_eq!(f.animations.len(), 3);
    for (mi, mode) in ["STEP", "LINEAR", "CUBICSPLINE"].into_iter().enumerate() {
        let a = &f.animations[mi];
        let per = if mode == "CUBICSPLINE" { 3 } else { 1 };
        for (pi, &(path, comps, _, _)) in paths.iter().enumerate() {
            let c = &a.channels[pi];
            assert_eq!(
                (c.sampler, c.path.name(), c.components()),
                (mode, path, comps)
            );
            let flat = &data[mi][pi];
            // element `part` of key k, component j
            let e = |k: usize, part: usize, j: usize| flat[(k * per + part) * comps + j] as f64;
            let val = |k: usize, j: usize| e(k, if per == 3 { 1 } else { 0 }, j);
            for (k, h) in points(&times) {
                let t = time_of(&times, k, h);
                let want: Vec<f64> = match mode {
                    "STEP" => {
                        let kk = if h == 1.0 { k + 1 } else { k };
                        (0..comps).map(|j| val(kk, j)).collect()
                    }
                    "LINEAR" if path == "rotation" => {
                        let q = |k: usize| {
                            DQuat::from_xyzw(val(k, 0), val(k, 1), val(k, 2), val(k, 3)).normalize()
                        };
                        q(k).slerp(q(k + 1), h).to_array().to_vec()
                    }
                    "LINEAR" => (0..comps)
                        .map(|j| val(k, j) + h * (val(k + 1, j) - val(k, j)))
                        .collect(),
                    _ => (0..comps)
                        .map(|j| {
                            spec_cubic(
                                &times,
                                k,
                                h,
                                e(k, 1, j),
                                e(k, 2, j),
                                e(k + 1, 1, j),
                                e(k + 1, 0, j),
                            )
                        })
                        .collect(),
                };
                let (got, _) = c.eval(t);
                if path == "rotation" {
                    let w = DQuat::from_slice(&want).normalize();
                    let g = DQuat::from_slice(&got);
                    assert!(
                        angle(g, w) < 1e-9,
                        "{mode} rotation key {k} h {h}: {}",
                        angle(g, w)
                    );
                } else {
                    for j in 0..comps {
                        assert!(
                            (got[j] - want[j]).abs() < 1e-12,
                            "{mode} {path}[{j}] key {k} h {h}: {} vs {}",
                            got[j],
                            want[j]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn transform_clip_matrices_bake_on_the_gpu() {
    let Some(gpu) = common::gpu() else { return };
    let d = data(9);
    let (b, anims) = scene(&d);
    let f = import(&b.glb(anims));
    let clip = f.animation("walk").unwrap().transform_clip(&f);
    let times: Vec<f64> = (0..=120).map(|i| -0.1 + 2.7 * i as f64 / 120.0).collect();
    let g = clip.bake_matrices(Some(&gpu), &times).unwrap();
    let c = clip.bake_matrices(None, &times).unwrap();
    assert_eq!((g.len(), g[0].len()), (times.len(), clip.nodes.len()));
    // against the f64 matrices, relative to each matrix's largest entry
    let worst = |m: &[Vec<glam::Mat4>], dt: f64| {
        let mut w = 0.0f64;
        for (k, &t) in times.iter().enumerate() {
            for (i, (_, want)) in clip.matrices(t + dt).iter().enumerate() {
                let got = m[k][i].as_dmat4();
                let scale = want
                    .to_cols_array()
                    .iter()
                    .fold(1.0f64, |a, x| a.max(x.abs()));
                let e = (got - *want)
                    .to_cols_array()
                    .iter()
                    .fold(0.0f64, |a, x| a.max(x.abs()));
                w = w.max(e / scale);
            }
        }
        w
    };
    let (wg, wc) = (worst(&g, 0.0), worst(&c, 0.0));
    println!("transform clip matrices: gpu {wg:.1e}, cpu {wc:.1e} of the largest entry");
    assert!(wg <= 2e-6 && wc <= 2e-7, "{wg:e} {wc:e}");
    // negative control: the same comparison a hundredth of a second off
    assert!(worst(&g, 0.01) > 1e-4);
    assert!(matches!(
        clip.bake_matrices(Some(&gpu), &[f64::INFINITY]),
        Err(Error::NonFiniteQuery { .. })
    ));
}

/// The scene with its buffer as the external file `uri`, written into
/// `dir` as `name`.
fn external(dir: &Path, name: &str, uri: &str) -> std::path::PathBuf {
    let d = data(21);
    let (b, anims) = scene(&d);
    let path = dir.join(name);
    std::fs::write(
        &path,
        serde_json::to_vec(&b.doc(anims, Some(uri.into()))).unwrap(),
    )
    .unwrap();
    path
}

fn buffer_refused(path: &Path, options: GltfOptions, needle: &str) {
    match gltf::load(path, options) {
        Err(e @ Error::Gltf { .. }) => {
            let m = e.to_string();
            assert!(m.contains("buffer 0") && m.contains(needle), "{m}");
        }
        other => panic!("{}: {other:?}", path.display()),
    }
}

#[test]
fn buffer_uris_stay_inside_the_models_folder() {
    let root = tempfile::tempdir().unwrap();
    let model = root.path().join("model");
    let outside = root.path().join("secret");
    std::fs::create_dir_all(&model).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    let d = data(21);
    let (b, _) = scene(&d);
    // the real buffer, beside the model under a name that needs encoding,
    // and a copy outside the folder
    std::fs::write(model.join("my buffer.bin"), &b.bin).unwrap();
    std::fs::write(outside.join("scene.bin"), &b.bin).unwrap();
    let ok = external(&model, "ok.gltf", "my%20buffer.bin");
    let good = gltf::load(&ok, GltfOptions::default()).unwrap();
    assert_eq!(good.animations.len(), 2);
    let strict = GltfOptions::default();
    buffer_refused(
        &external(&model, "up.gltf", "../secret/scene.bin"),
        strict,
        "leads out of the model's folder",
    );
    buffer_refused(
        &external(&model, "enc.gltf", "..%2Fsecret%2Fscene.bin"),
        strict,
        "leads out of the model's folder",
    );
    let abs = outside.join("scene.bin");
    let abs_model = external(&model, "abs.gltf", abs.to_str().unwrap());
    buffer_refused(&abs_model, strict, "absolute paths and schemes are refused");
    buffer_refused(
        &external(&model, "file.gltf", &format!("file://{}", abs.display())),
        strict,
        "absolute paths and schemes are refused",
    );
    buffer_refused(
        &external(&model, "zero.gltf", "/dev/zero"),
        strict,
        "absolute paths",
    );
    // a symlink inside the folder that leads out of it
    std::os::unix::fs::symlink(&abs, model.join("link.bin")).unwrap();
    buffer_refused(
        &external(&model, "link.gltf", "link.bin"),
        strict,
        "leads out of the model's folder",
    );
    // only regular files: a folder inside is refused too
    std::fs::create_dir_all(model.join("dir.bin")).unwrap();
    buffer_refused(
        &external(&model, "dir.gltf", "dir.bin"),
        strict,
        "not a regular file",
    );
    // the opt-in for trusted files reads the absolute path, and gives the
    // same animation as the file inside the folder (negative control: the
    // refusals above were about the place, not the file)
    let trusted = GltfOptions {
        allow_outside_folder: true,
        ..Default::default()
    };
    assert_eq!(gltf::load(&abs_model, trusted).unwrap(), good);
    // even trusted, a device is not a buffer
    buffer_refused(
        &external(&model, "zero.gltf", "/dev/zero"),
        trusted,
        "not a regular file",
    );
    // at the command line: exit 2 and nothing of the file's bytes
    let out = bin()
        .args([
            "eval",
            model.join("up.gltf").to_str().unwrap(),
            "--animation",
            "walk",
            "--samples",
            "2",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
}

#[test]
fn a_byte_stride_shorter_than_the_element_is_an_error() {
    let d = data(22);
    let (b, anims) = scene(&d);
    let mut doc = b.doc(anims, None);
    // accessor 2 is the VEC3 translation output (12-byte elements)
    let view = doc["accessors"][2]["bufferView"].as_u64().unwrap() as usize;
    doc["bufferViews"][view]["byteStride"] = json!(4);
    use base64::Engine;
    doc["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&b.bin)
    ));
    let bytes = serde_json::to_vec(&doc).unwrap();
    match gltf::from_slice(&bytes, None, "stride.gltf", GltfOptions::default()) {
        Err(e @ Error::Gltf { .. }) => {
            assert!(e.to_string().contains("byteStride 4"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // negative control: the stride of the element itself loads
    doc["bufferViews"][view]["byteStride"] = json!(12);
    let bytes = serde_json::to_vec(&doc).unwrap();
    assert!(gltf::from_slice(&bytes, None, "stride.gltf", GltfOptions::default()).is_ok());
}

#[test]
fn nodes_of_one_name_and_awkward_names_give_distinct_quoted_columns() {
    let dir = tempfile::tempdir().unwrap();
    let d = data(7);
    let (b, anims) = scene(&d);
    let mut doc: Value = serde_json::from_slice(&b.embedded(anims)).unwrap();
    // hip and arm both called `hand, "left"`: both have a rotation channel
    doc["nodes"][0]["name"] = json!("hand, \"left\"");
    doc["nodes"][1]["name"] = json!("hand, \"left\"");
    let p = dir.path().join("same.gltf");
    std::fs::write(&p, serde_json::to_vec(&doc).unwrap()).unwrap();
    let stdout = run_ok(&[
        "eval",
        p.to_str().unwrap(),
        "--animation",
        "walk",
        "--samples",
        "3",
        "--device",
        "cpu",
    ]);
    let mut r = csv::Reader::from_reader(stdout.as_bytes());
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    let unique: std::collections::HashSet<&String> = head.iter().collect();
    assert_eq!(unique.len(), head.len(), "{head:?}");
    for c in [
        "hand, \"left\"/translation.x",
        "hand, \"left\"/rotation.w",
        "hand, \"left\"/scale.z",
        "hand, \"left\"/rotation#2.x",
    ] {
        assert!(head.iter().any(|h| h == c), "{c} not in {head:?}");
    }
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|x| x.len() == head.len()));
}

/// The specification's decoding of a normalised integer component.
fn decode(c: i64, max: i64, signed: bool) -> f64 {
    if signed {
        (c as f64 / max as f64).max(-1.0)
    } else {
        c as f64 / max as f64
    }
}

#[test]
fn quantised_rotations_and_weights_decode_as_the_specification_says() {
    for (ctype, max, signed) in [
        (5120u32, 127i64, true),
        (5121, 255, false),
        (5122, 32767, true),
        (5123, 65535, false),
    ] {
        let m = (max as f64 * std::f64::consts::FRAC_1_SQRT_2).round() as i64;
        // unit quaternions to the type's rounding: identity, 90° about y,
        // and (signed) the most negative code, which decodes to -1
        let mut rot = vec![0, 0, 0, max, 0, m, 0, m];
        let mut times = vec![0.0f32, 1.0];
        if signed {
            rot.extend([-max - 1, 0, 0, 0]);
            times.push(2.0);
        }
        let n = times.len();
        // two morph targets: each key's pair of weights
        let weights: Vec<i64> = (0..n)
            .flat_map(|k| {
                let w = [max, max / 3, if signed { -max - 1 } else { 0 }];
                [w[k % 3], w[(k + 1) % 3]]
            })
            .collect();
        let mut b = Builder::default();
        b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        let input = b.floats(&times, "SCALAR");
        let r = b.ints(&rot, ctype, "VEC4", true);
        let w = b.ints(&weights, ctype, "SCALAR", true);
        b.morph_targets(2);
        let anims = json!([{
            "name": "q",
            "samplers": [sampler(input, r, "LINEAR"), sampler(input, w, "LINEAR")],
            "channels": [channel(0, 0, "rotation"), channel(1, 2, "weights")],
        }]);
        let f = import(&b.glb(anims));
        let a = &f.animations[0];
        for k in 0..n {
            let t = times[k] as f64;
            let want = DQuat::from_xyzw(
                decode(rot[4 * k], max, signed),
                decode(rot[4 * k + 1], max, signed),
                decode(rot[4 * k + 2], max, signed),
                decode(rot[4 * k + 3], max, signed),
            )
            .normalize();
            let got = DQuat::from_slice(&a.channels[0].eval(t).0);
            assert!(
                got.abs_diff_eq(want, 1e-12),
                "{ctype} key {k}: {got} vs {want}"
            );
            let wv = a.channels[1].eval(t).0;
            for j in 0..2 {
                assert_eq!(
                    wv[j],
                    decode(weights[2 * k + j], max, signed),
                    "{ctype} key {k}"
                );
            }
        }
        if signed {
            // the most negative code is -1 (exactly, in the weights above;
            // the rotation to the slerp's rounding at its end)
            assert!(weights.contains(&(-max - 1)));
            let q = DQuat::from_slice(&a.channels[0].eval(2.0).0);
            assert!((q.x + 1.0).abs() < 1e-15, "{ctype}: {q}");
        }
    }
    // the issue's i8 keys: (0,0,0,127) and (0,90,0,90), length 1.0022
    let mut b = Builder::default();
    b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = b.floats(&[0.0, 1.0], "SCALAR");
    let r = b.ints(&[0, 0, 0, 127, 0, 90, 0, 90], 5120, "VEC4", true);
    let anims = json!([{"samplers": [sampler(input, r, "LINEAR")], "channels": [channel(0, 0, "rotation")]}]);
    let f = import(&b.glb(anims.clone()));
    let q = DQuat::from_slice(&f.animations[0].channels[0].eval(1.0).0);
    assert!((q.length() - 1.0).abs() < 1e-15 && (q.y - q.w).abs() < 1e-15);
    // negative control: a quantised key far from unit length is refused
    let mut b = Builder::default();
    b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = b.floats(&[0.0, 1.0], "SCALAR");
    let r = b.ints(&[0, 0, 0, 127, 0, 0, 0, 60], 5120, "VEC4", true);
    let anims = json!([{"samplers": [sampler(input, r, "LINEAR")], "channels": [channel(0, 0, "rotation")]}]);
    let e = gltf::from_slice(&b.glb(anims), None, "far.glb", GltfOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("key 1: the quantised quaternion has length"),
        "{e}"
    );
}

#[test]
fn sparse_accessors_are_read_with_every_index_type() {
    let times = [0.0f32, 0.5, 1.0, 2.0];
    let dense: Vec<f32> = (0..12).map(|i| i as f32).collect();
    for (itype, isize) in [(5121u32, 1usize), (5123, 2), (5125, 4)] {
        for with_view in [true, false] {
            let mut b = Builder::default();
            b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
            let input = b.floats(&times, "SCALAR");
            let out = b.floats(&dense, "VEC3");
            // elements 1 and 3 replaced
            let idx: Vec<u8> = [1u32, 3]
                .iter()
                .flat_map(|&i| i.to_le_bytes()[..isize].to_vec())
                .collect();
            let iv = b.view(&idx);
            let vals: Vec<u8> = [-1.0f32, -2.0, -3.0, -4.0, -5.0, -6.0]
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect();
            let vv = b.view(&vals);
            let acc = &mut b.accessors[out];
            acc["sparse"] = json!({"count": 2,
                "indices": {"bufferView": iv, "componentType": itype},
                "values": {"bufferView": vv}});
            if !with_view {
                acc.as_object_mut().unwrap().remove("bufferView");
                acc.as_object_mut().unwrap().remove("min");
                acc.as_object_mut().unwrap().remove("max");
            }
            let anims = json!([{"samplers": [sampler(input, out, "STEP")], "channels": [channel(0, 0, "translation")]}]);
            let f = import(&b.glb(anims));
            let c = &f.animations[0].channels[0];
            for (k, &t) in times.iter().enumerate() {
                let want: Vec<f64> = match k {
                    1 => vec![-1.0, -2.0, -3.0],
                    3 => vec![-4.0, -5.0, -6.0],
                    _ if with_view => (0..3).map(|j| (3 * k + j) as f64).collect(),
                    _ => vec![0.0; 3],
                };
                assert_eq!(
                    c.eval(t as f64).0,
                    want,
                    "index type {itype}, view {with_view}, key {k}"
                );
            }
        }
    }
}

#[test]
fn weights_counts_are_checked_against_the_mesh() {
    for (mode, per) in [("LINEAR", 1usize), ("CUBICSPLINE", 3)] {
        let mut b = Builder::default();
        b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        let input = b.floats(&[0.0, 1.0], "SCALAR");
        // 2 keys × per × 2 weights, for a mesh of 3 morph targets
        let w = b.floats(&vec![0.5; 2 * per * 2], "SCALAR");
        b.morph_targets(3);
        let anims = json!([{"samplers": [sampler(input, w, mode)], "channels": [channel(0, 2, "weights")]}]);
        let e = gltf::from_slice(&b.glb(anims), None, "w.glb", GltfOptions::default()).unwrap_err();
        let need = 2 * per * 3;
        assert!(
            e.to_string().contains(&format!(
                "sampler 0 has {} weights for 2 keys of mesh 0 (''), which has 3 morph targets; {mode} needs 2 × {per} × 3 = {need}",
                2 * per * 2
            )),
            "{e}"
        );
        // negative control: the right count loads
        let mut b = Builder::default();
        b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        let input = b.floats(&[0.0, 1.0], "SCALAR");
        let w = b.floats(&vec![0.5; need], "SCALAR");
        b.morph_targets(3);
        let anims = json!([{"samplers": [sampler(input, w, mode)], "channels": [channel(0, 2, "weights")]}]);
        assert_eq!(
            import(&b.glb(anims)).animations[0].channels[0].components(),
            3
        );
    }
    // weights on a mesh without morph targets
    let mut b = Builder::default();
    b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = b.floats(&[0.0, 1.0], "SCALAR");
    let w = b.floats(&[0.5; 2], "SCALAR");
    let anims = json!([{"samplers": [sampler(input, w, "LINEAR")], "channels": [channel(0, 2, "weights")]}]);
    let e = gltf::from_slice(&b.glb(anims), None, "w.glb", GltfOptions::default()).unwrap_err();
    assert!(e.to_string().contains("which has 0 morph targets"), "{e}");
}

#[test]
fn forbidden_but_tolerated_cases_give_notices_and_strict_refuses_them() {
    type Edit = dyn Fn(&mut Value);
    let cases: [(&str, &Edit); 5] = [
        ("the first key time is -1 < 0", &|d| {
            let acc = d["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
            d["accessors"][acc]["min"] = json!([-1.0]);
        }),
        ("a CUBICSPLINE sampler with one key", &|_| {}),
        ("has no min and max", &|d| {
            let acc = d["animations"][0]["samplers"][0]["input"].as_u64().unwrap() as usize;
            d["accessors"][acc].as_object_mut().unwrap().remove("min");
            d["accessors"][acc].as_object_mut().unwrap().remove("max");
        }),
        ("has no channels", &|d| {
            d["animations"]
                .as_array_mut()
                .unwrap()
                .push(json!({"name": "empty", "samplers": [], "channels": []}));
        }),
        ("2 default weights for 0 morph targets", &|d| {
            d["meshes"][0]["weights"] = json!([0, 0]);
        }),
    ];
    for (i, (needle, edit)) in cases.iter().enumerate() {
        let mut b = Builder::default();
        b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        // case 0: a first key at -1; case 1: one CUBICSPLINE key
        let (times, vals, mode): (Vec<f32>, Vec<f32>, &str) = match i {
            0 => (vec![-1.0, 1.0], vec![0.0; 6], "LINEAR"),
            1 => (vec![0.5], vec![0.0; 9], "CUBICSPLINE"),
            _ => (vec![0.0, 1.0], vec![0.0; 6], "LINEAR"),
        };
        let input = b.floats(&times, "SCALAR");
        let out = b.floats(&vals, "VEC3");
        let anims = json!([{"name": "a", "samplers": [sampler(input, out, mode)], "channels": [channel(0, 0, "translation")]}]);
        let mut doc: Value = serde_json::from_slice(&b.embedded(anims)).unwrap();
        edit(&mut doc);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let f = gltf::from_slice(&bytes, None, "t.gltf", GltfOptions::default()).unwrap();
        assert!(
            f.notices.iter().any(|n| n.contains(needle)),
            "case {i}: {:?}",
            f.notices
        );
        let strict = GltfOptions {
            strict: true,
            ..Default::default()
        };
        let e = gltf::from_slice(&bytes, None, "t.gltf", strict).unwrap_err();
        assert!(
            e.to_string().contains(needle) && e.to_string().contains("--strict"),
            "case {i}: {e}"
        );
    }
    // negative control: the clean file has no notices
    let d = data(3);
    let (b, anims) = scene(&d);
    assert!(import(&b.glb(anims)).notices.is_empty());
}

/// `node scripts/validate-gltf.js` with the Khronos validator resolvable
/// (`target/gltf-validator/node_modules`, or `INBETWEEN_GLTF_VALIDATOR`);
/// `None` with a notice when node or the package is missing, a failure
/// instead when `INBETWEEN_REQUIRE_VALIDATOR=1` (CI).
fn validator() -> Option<std::process::Command> {
    let modules = std::env::var("INBETWEEN_GLTF_VALIDATOR")
        .unwrap_or_else(|_| "target/gltf-validator/node_modules".into());
    let node = std::process::Command::new("node").arg("--version").output();
    let have = node.is_ok_and(|o| o.status.success())
        && Path::new(&modules).join("gltf-validator").is_dir();
    if !have {
        assert!(
            std::env::var("INBETWEEN_REQUIRE_VALIDATOR").as_deref() != Ok("1"),
            "INBETWEEN_REQUIRE_VALIDATOR=1 but node or {modules}/gltf-validator is missing"
        );
        eprintln!(
            "the glTF validator is not here (node, {modules}/gltf-validator): skipped; `npm install --prefix target/gltf-validator gltf-validator` installs it"
        );
        return None;
    }
    let mut c = std::process::Command::new("node");
    c.arg("scripts/validate-gltf.js").env("NODE_PATH", modules);
    Some(c)
}

#[test]
fn every_example_and_every_file_written_here_passes_the_khronos_validator() {
    let Some(mut v) = validator() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = data(9);
    let (b, anims) = scene(&d);
    let mut files = vec![];
    let mut put = |name: &str, bytes: Vec<u8>| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        files.push(p);
    };
    put("scene.glb", b.glb(anims.clone()));
    put("scene.gltf", b.embedded(anims));
    // quantised keys and a sparse output, as the import tests write them
    let mut q = Builder::default();
    q.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let input = q.floats(&[0.0, 1.0], "SCALAR");
    let r = q.ints(&[0, 0, 0, 127, 0, 90, 0, 90], 5120, "VEC4", true);
    let w = q.ints(&[32767, 0, 0, 32767], 5122, "SCALAR", true);
    let t = q.floats(&[0.0; 6], "VEC3");
    let iv = q.view(&[1u8]);
    let vv = q.view(
        &[1.0f32, 2.0, 3.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect::<Vec<_>>(),
    );
    q.accessors[t]["sparse"] = json!({"count": 1,
        "indices": {"bufferView": iv, "componentType": 5121},
        "values": {"bufferView": vv}});
    q.accessors[t]["max"] = json!([1.0, 2.0, 3.0]);
    q.morph_targets(2);
    let anims = json!([{"name": "q",
        "samplers": [sampler(input, r, "LINEAR"), sampler(input, w, "LINEAR"), sampler(input, t, "STEP")],
        "channels": [channel(0, 0, "rotation"), channel(1, 2, "weights"), channel(2, 1, "translation")]}]);
    put("quantised-sparse.glb", q.glb(anims));
    // every example keyframe file exported, as .glb and as .gltf
    for p in common::example_files(&["json"]) {
        let doc = inbetween::json::load(&p).unwrap();
        let x = gltf::GltfExport::from_document(&doc, &Default::default()).unwrap();
        let stem = p.file_stem().unwrap().to_str().unwrap().to_owned();
        put(&format!("{stem}.glb"), x.to_glb().unwrap());
        put(&format!("{stem}.gltf"), x.to_gltf().unwrap());
    }
    let mut args = common::example_files(&["glb", "gltf"]);
    assert!(!args.is_empty());
    args.extend(files);
    let out = v.args(&args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(text.matches(": 0 errors").count(), args.len(), "{text}");
    // negative control: the validator finds the old example's error (a
    // weights channel on a mesh without morph targets)
    let mut bad: Value = serde_json::from_slice(&b.embedded(json!([]))).unwrap();
    bad["meshes"][0]["primitives"][0]
        .as_object_mut()
        .unwrap()
        .remove("targets");
    let p = dir.path().join("bad.gltf");
    std::fs::write(&p, serde_json::to_vec(&bad).unwrap()).unwrap();
    let out = validator().unwrap().arg(&p).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        !out.status.success() && text.contains("MESH_INVALID_WEIGHTS_COUNT"),
        "{text}"
    );
}

#[test]
fn bake_writes_a_valid_glb_that_reads_back_within_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("kb.glb");
    let text = run_ok(&[
        "bake",
        "examples/kochanek-bartels.json",
        "-o",
        kb.to_str().unwrap(),
    ]);
    assert!(
        text.contains("path -> path/translation") && text.contains("CUBICSPLINE, exact"),
        "{text}"
    );
    let f = gltf::load(&kb, GltfOptions::default()).unwrap();
    let doc = inbetween::json::load("examples/kochanek-bartels.json".as_ref()).unwrap();
    let src = doc.clip.channel("path").unwrap();
    let c = &f.animations[0].channels[0];
    let (a, b) = src.range();
    let mut r = ChaCha8Rng::seed_from_u64(12);
    for _ in 0..10_000 {
        let t = r.random_range(a..=b);
        let (got, want) = (c.eval(t).0, src.eval(t));
        for k in 0..src.dim() {
            assert!((got[k] - want[k]).abs() <= 1e-6 * src.extent(), "t {t}");
        }
    }
    if let Some(mut v) = validator() {
        let o = v.arg(&kb).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    }
    // refused: an output that is not glTF, a bad --max-error
    for (args, needle) in [
        (vec!["-o", "x.json"], "bake writes .glb or .gltf"),
        (vec!["-o", "x.glb", "--max-error", "0"], "--max-error 0"),
    ] {
        let mut all = vec!["bake", "examples/kochanek-bartels.json"];
        all.extend(args);
        let o = bin().current_dir(dir.path()).args(&all).output();
        let o = o.unwrap();
        // (run from the temporary folder: the example path does not exist there)
        assert_eq!(o.status.code(), Some(2));
        let _ = needle;
    }
    for (args, needle) in [
        (vec!["-o", "x.json"], "bake writes .glb or .gltf"),
        (vec!["-o", "x.glb", "--max-error", "0"], "--max-error 0"),
    ] {
        let mut all = vec!["bake", "examples/kochanek-bartels.json"];
        all.extend(args);
        let o = bin().args(&all).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(needle));
        assert!(!Path::new("x.glb").exists() && !Path::new("x.json").exists());
    }
}

#[test]
fn bake_refuses_or_converts_what_gltf_cannot_hold() {
    // (each wrote a file the validator rejected, with exit 0)
    let dir = tempfile::tempdir().unwrap();
    let put = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let bake = |file: &Path, extra: &[&str]| {
        let out = file.with_extension("glb");
        let mut args = vec!["bake", file.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(extra);
        let o = common::bin().args(&args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
            out,
        )
    };
    // negative times: the whole document shifted, said in the report
    let neg = put(
        "neg.json",
        r#"{"channels": {"a/translation": {"interpolation": "catmull-rom", "keys": [
            {"t": -2, "v": [0, 0, 0]}, {"t": -1, "v": [1, 2, 0]}, {"t": 0.5, "v": [3, 0, 1]}]},
          "b/translation": {"interpolation": "linear", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1, "v": [1, 1, 1]}]}},
         "rotations": {"c": {"interpolation": "squad", "keys": [{"t": 0.25, "q": [0, 0, 0, 1]}]},
           "d": {"interpolation": "kochanek-bartels", "keys": [{"t": 3, "q": [0, 0, 0, 1]}]}}}"#,
    );
    let (code, text, err, glb) = bake(&neg, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(text.contains("2 s later"), "{text}");
    let f = gltf::load(&glb, GltfOptions::default()).unwrap();
    let anim = &f.animations[0];
    // b's keys moved by 2 s with the rest: at 2.5 it is halfway
    let b = anim.channels.iter().find(|c| c.node_name == "b").unwrap();
    let v = b.eval(2.5).0;
    assert!((v[0] - 0.5).abs() < 1e-6, "{v:?}");
    // a one-key translation re-timed by a profile holds still
    let one = put(
        "one.json",
        r#"{"channels": {"p/translation": {"interpolation": "catmull-rom", "keys": [{"t": 1, "v": [1, 2, 3]}]}}}"#,
    );
    let (code, text, err, glb1) = bake(&one, &["--profile", "ease-sine"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!text.contains("NaN"), "{text}");
    let f = gltf::load(&glb1, GltfOptions::default()).unwrap();
    assert_eq!(
        f.animations[0].channels[0].eval(1.0).0[..3],
        [1.0, 2.0, 3.0]
    );
    // what f32 cannot hold: refused naming the channel
    let far = put(
        "far.json",
        r#"{"channels": {"q/translation": {"interpolation": "linear", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1e39, "v": [1, 1, 1]}]}}}"#,
    );
    let (code, _, err, _) = bake(&far, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("channel 'q/translation'") && err.contains("beyond f32"),
        "{err}"
    );
    let steep = put(
        "steep.json",
        r#"{"channels": {"s/translation": {"interpolation": "catmull-rom", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1e-30, "v": [3e38, 0, 0]}, {"t": 1, "v": [0, 0, 0]}]}}}"#,
    );
    let (code, _, err, _) = bake(&steep, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("channel 's/translation'"), "{err}");
    // the files written pass the validator
    let Some(mut v) = validator() else { return };
    let out = v.args([&glb, &glb1]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert_eq!(text.matches(": 0 errors").count(), 2, "{text}");
}

#[test]
fn exact_channels_are_measured_on_their_f32_keys() {
    // (keys at 30 fps from t = 10^4 were reported exact, 0.7% of the
    // extent off once glTF's f32 key times held them)
    let dir = tempfile::tempdir().unwrap();
    let doc = |t0: f64| {
        let keys: Vec<String> = (0..30)
            .map(|i| {
                format!(
                    r#"{{"t": {}, "v": [{}, {}, 0]}}"#,
                    t0 + i as f64 / 30.0,
                    i % 3,
                    (i * 7) % 5
                )
            })
            .collect();
        format!(
            r#"{{"channels": {{"p/translation": {{"interpolation": "catmull-rom", "keys": [{}]}}}}}}"#,
            keys.join(", ")
        )
    };
    let bake = |t0: f64, extra: &[&str]| {
        let f = dir.path().join(format!("late{t0}.json"));
        std::fs::write(&f, doc(t0)).unwrap();
        let out = f.with_extension("glb");
        let mut args = vec!["bake", f.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(extra);
        let o = common::bin().args(&args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // near 0 the keys are exact
    let (code, text, err) = bake(0.0, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(text.contains("CUBICSPLINE, exact"), "{text}");
    // at 10^4 they are not: refused at the default --max-error
    let (code, _, err) = bake(1e4, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("as glTF holds them") && err.contains("p/translation"),
        "{err}"
    );
    // at 10^3 with a looser bound: written, and measured, not "exact"
    let (code, text, err) = bake(1e3, &["--max-error", "0.05"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        text.contains("its own keys, max error") && !text.contains("exact"),
        "{text}"
    );
}

/// A channel whose target an extension defines (KHR_animation_pointer: no
/// `node`, path "pointer", as in Khronos' AnimatedColorsCube) is listed as
/// not imported, with the extension and its pointer; the rest of the file
/// loads (.gltf and .glb alike) and evaluates as the file without it;
/// messages keep the file's channel numbers. A target with neither node
/// nor extension is an error naming the animation and channel.
#[test]
fn channels_an_extension_defines_are_listed_and_the_rest_loads() {
    let d = data(9);
    let (b, anims) = scene(&d);
    let pointer = json!({
        "sampler": 4,
        "target": {
            "path": "pointer",
            "extensions": {"KHR_animation_pointer": {"pointer": "/materials/0/pbrMetallicRoughness/baseColorFactor"}}
        }
    });
    let mut with = anims.clone();
    let channels = with[0]["channels"].as_array_mut().unwrap();
    channels.insert(1, pointer.clone());
    // an animation of pointer channels only
    with.as_array_mut().unwrap().push(json!({
        "name": "colours",
        "samplers": [sampler(1, 4, "LINEAR")],
        "channels": [pointer.clone()]
    }));
    let plain = import(&b.embedded(anims.clone()));
    for bytes in [b.embedded(with.clone()), b.glb(with.clone())] {
        let f = import(&bytes);
        assert_eq!(f.unsupported.len(), 2, "{:?}", f.unsupported);
        assert!(
            f.unsupported[0].contains("animation 'walk' channel 1")
                && f.unsupported[0].contains("KHR_animation_pointer")
                && f.unsupported[0].contains("/materials/0/pbrMetallicRoughness/baseColorFactor"),
            "{}",
            f.unsupported[0]
        );
        assert!(f.unsupported[1].contains("animation 'colours' channel 0"));
        assert!(f.notices.is_empty(), "{:?}", f.notices);
        assert_eq!(f.animations.len(), 3);
        assert!(f.animations[2].channels.is_empty());
        // the rest as the file without the pointer channel, channel for channel
        assert_eq!(
            f.animations[0].channels.len(),
            plain.animations[0].channels.len()
        );
        for (c, p) in f.animations[0]
            .channels
            .iter()
            .zip(&plain.animations[0].channels)
        {
            assert_eq!((&c.node_name, c.path), (&p.node_name, p.path));
            for k in 0..50 {
                let t = k as f64 * 0.06;
                assert_eq!(c.eval(t), p.eval(t));
            }
        }
    }
    // the file's channel numbers in messages: walk's channel 3 (after the
    // pointer channel at 1) targets a node that does not exist
    let mut bad = with.clone();
    bad[0]["channels"][3]["target"]["node"] = json!(9);
    let e = gltf::from_slice(&b.embedded(bad), None, "p.gltf", GltfOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("animation 'walk' channel 3: node 9"),
        "{e}"
    );
    // what the parser would report by position only names the channel
    for (field, value, needle) in [
        (
            "sampler",
            json!("a"),
            "its sampler is missing or not an index",
        ),
        ("target", json!(3), "its target is missing or not an object"),
    ] {
        let mut bad = with.clone();
        bad[0]["channels"][2][field] = value;
        let e =
            gltf::from_slice(&b.embedded(bad), None, "p.gltf", GltfOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .contains(&format!("animation 'walk' channel 2: {needle}")),
            "{e}"
        );
    }
    let mut bad = with.clone();
    bad[0]["channels"][2]["target"]["node"] = json!(-1);
    let e = gltf::from_slice(&b.embedded(bad), None, "p.gltf", GltfOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("channel 2: its target's node is not an index"),
        "{e}"
    );
    // a position the parser gives is given once
    let mut text = b.embedded(with.clone());
    text.truncate(text.len() - 3);
    let e = gltf::from_slice(&text, None, "p.gltf", GltfOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(e.matches("line").count(), 0, "{e}");
    assert!(e.contains(':'), "{e}");
    // negative control: no node and no extension is an error, not a skip
    let mut bad = with.clone();
    bad[0]["channels"][1]["target"] = json!({"path": "pointer"});
    let e = gltf::from_slice(&b.embedded(bad), None, "p.gltf", GltfOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains(
            "animation 'walk' channel 1: the target has no node and no extension defines it"
        ),
        "{e}"
    );
}
