//! glTF skins: joint and skinning matrices against three.js (GLTFLoader and
//! AnimationMixer in Node: `tests/browser/three_skin.mjs`) on skinned files
//! written here, blends, and the errors and notices of bad skins.

mod common;

use common::rig::{Bin, f};
use inbetween::cpu::fast::Threads;
use inbetween::gltf::{self, GltfFile, GltfOptions};
use inbetween::gpu::Hierarchy;
use inbetween::skeleton::{Blend, Pose, Skeleton, Space, Wrap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// A random unit quaternion (x y z w).
fn unit(r: &mut ChaCha8Rng) -> [f64; 4] {
    loop {
        let q: [f64; 4] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
        let l = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if l > 0.2 && l < 1.0 {
            return q.map(|x| f(x / l));
        }
    }
}

fn v3(r: &mut ChaCha8Rng, s: f64) -> [f64; 3] {
    std::array::from_fn(|_| f(r.random_range(-s..s)))
}

/// One node's JSON: a random rest pose.
fn node(r: &mut ChaCha8Rng, name: &str, children: &[usize]) -> Value {
    let mut n = json!({
        "name": name,
        "translation": v3(r, 1.0),
        "rotation": unit(r),
        "scale": [f(r.random_range(0.5..1.5)), f(r.random_range(0.5..1.5)), f(r.random_range(0.5..1.5))],
    });
    if !children.is_empty() {
        n["children"] = json!(children);
    }
    n
}

/// What an animation channel animates and how.
#[derive(Clone, Copy)]
enum Keys {
    Translation(&'static str),
    Scale(&'static str),
    /// Rotation keys as floats, or quantised (5122 i16, 5120 i8).
    Rotation(&'static str, Option<u32>),
}

/// A sampler and channel on `node` with `n` keys over [0, 2] (random
/// values; CUBICSPLINE with random tangents).
fn channel(
    bin: &mut Bin,
    r: &mut ChaCha8Rng,
    node: usize,
    keys: Keys,
    n: usize,
    samplers: &mut Vec<Value>,
    channels: &mut Vec<Value>,
) {
    let times: Vec<f64> = (0..n).map(|k| f(2.0 * k as f64 / (n - 1) as f64)).collect();
    let input = bin.floats(&times, "SCALAR");
    let (path, interp) = match keys {
        Keys::Translation(i) => ("translation", i),
        Keys::Scale(i) => ("scale", i),
        Keys::Rotation(i, _) => ("rotation", i),
    };
    let per = if interp == "CUBICSPLINE" { 3 } else { 1 };
    let output = match keys {
        Keys::Translation(_) | Keys::Scale(_) => {
            let mut v = vec![];
            for k in 0..n * per {
                let tangent = per == 3 && k % 3 != 1;
                let x = v3(r, if tangent { 2.0 } else { 1.0 });
                v.extend(match keys {
                    Keys::Scale(_) if !tangent => x.map(|c| f(1.0 + 0.4 * c)),
                    _ => x,
                });
            }
            bin.floats(&v, "VEC3")
        }
        Keys::Rotation(_, quant) => {
            let mut v = vec![];
            for k in 0..n * per {
                if per == 3 && k % 3 != 1 {
                    v.extend(std::array::from_fn::<f64, 4, _>(|_| {
                        f(r.random_range(-0.5..0.5))
                    }));
                } else {
                    v.extend(unit(r));
                }
            }
            match quant {
                None => bin.floats(&v, "VEC4"),
                Some(ct) => {
                    let max = if ct == 5122 { 32767.0 } else { 127.0 };
                    let ints: Vec<i64> = v.iter().map(|&x| (x * max).round() as i64).collect();
                    bin.ints(&ints, ct, "VEC4", true)
                }
            }
        }
    };
    samplers.push(json!({"input": input, "output": output, "interpolation": interp}));
    channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}));
}

/// A skinned triangle list for skin `skin`: four vertices each with
/// influences on the first joints (u8 joints and unorm8 weights summing to
/// 255 when `quantised`, else u16 and floats).
fn mesh(bin: &mut Bin, joints: usize, quantised: bool) -> Value {
    let pos = bin.floats(
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "VEC3",
    );
    let j: Vec<i64> = (0..16).map(|k| (k % joints.min(4)) as i64).collect();
    let (jc, w) = if quantised {
        let w: Vec<i64> = (0..4).flat_map(|_| [128, 64, 63, 0]).collect();
        (5121, bin.ints(&w, 5121, "VEC4", true))
    } else {
        let w: Vec<f64> = (0..4).flat_map(|_| [0.5, 0.25, 0.25, 0.0]).collect();
        (5123, bin.floats(&w, "VEC4"))
    };
    let j = bin.ints(&j, jc, "VEC4", false);
    json!({"primitives": [{"attributes": {"POSITION": pos, "JOINTS_0": j, "WEIGHTS_0": w}}]})
}

/// Inverse bind matrices: random invertible affine matrices (column-major,
/// f32).
fn ibms(bin: &mut Bin, r: &mut ChaCha8Rng, n: usize) -> usize {
    let mut v = vec![];
    for _ in 0..n {
        let q = unit(r);
        let m = glam::DMat4::from_scale_rotation_translation(
            glam::DVec3::splat(r.random_range(0.5..2.0)),
            glam::DQuat::from_array(q).normalize(),
            glam::DVec3::from_array(v3(r, 2.0)),
        );
        v.extend(m.to_cols_array().map(f));
    }
    bin.floats(&v, "MAT4")
}

/// A case: a name and its GLB bytes.
struct Case {
    name: &'static str,
    glb: Vec<u8>,
}

/// A six-deep chain under a non-joint armature node with a non-joint
/// helper in the middle of the chain; nodes and joints listed child before
/// parent; the skinned mesh node has a transform of its own; two
/// animations: LINEAR translations, CUBICSPLINE and LINEAR rotations, STEP
/// scales, one on the armature.
fn chain() -> Case {
    let r = &mut ChaCha8Rng::seed_from_u64(1);
    let mut bin = Bin::default();
    // indices: 0 j5 (deepest) … 5 j0; 6 helper between j2 and j3; 7
    // armature; 8 mesh node
    let mut nodes = vec![Value::Null; 9];
    nodes[0] = node(r, "j5", &[]);
    nodes[1] = node(r, "j4", &[0]);
    nodes[2] = node(r, "j3", &[1]);
    nodes[6] = node(r, "helper", &[2]);
    nodes[3] = node(r, "j2", &[6]);
    nodes[4] = node(r, "j1", &[3]);
    nodes[5] = node(r, "j0", &[4]);
    nodes[7] = node(r, "armature", &[5]);
    let joints = [0usize, 2, 1, 3, 4, 5];
    let mut body = json!({"name": "body", "mesh": 0, "skin": 0, "translation": [5.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0]});
    body["rotation"] = json!(unit(r));
    nodes[8] = body;
    let m = mesh(&mut bin, joints.len(), false);
    let ibm = ibms(&mut bin, r, joints.len());
    let mut animations = vec![];
    for (name, plan) in [
        (
            "walk",
            vec![
                (5, Keys::Translation("LINEAR")),
                (4, Keys::Rotation("CUBICSPLINE", None)),
                (3, Keys::Scale("STEP")),
                (1, Keys::Rotation("LINEAR", None)),
                (7, Keys::Rotation("LINEAR", None)),
                (6, Keys::Translation("CUBICSPLINE")),
            ],
        ),
        (
            "wave",
            vec![
                (2, Keys::Rotation("CUBICSPLINE", None)),
                (0, Keys::Scale("LINEAR")),
                (5, Keys::Rotation("STEP", None)),
            ],
        ),
    ] {
        let (mut samplers, mut channels) = (vec![], vec![]);
        for (nd, k) in plan {
            channel(&mut bin, r, nd, k, 5, &mut samplers, &mut channels);
        }
        animations.push(json!({"name": name, "samplers": samplers, "channels": channels}));
    }
    let doc = json!({
        "nodes": nodes,
        "skins": [{"name": "chain", "joints": joints, "inverseBindMatrices": ibm, "skeleton": 7}],
        "meshes": [m],
        "scenes": [{"nodes": [7, 8]}],
        "scene": 0,
        "animations": animations,
    });
    Case {
        name: "chain",
        glb: bin.glb(doc),
    }
}

/// No inverse bind matrices; quantised rotation keys (i16 and i8); the
/// joints' root is not in the scene (only the mesh node is); unorm8
/// weights.
fn quantised() -> Case {
    let r = &mut ChaCha8Rng::seed_from_u64(2);
    let mut bin = Bin::default();
    let nodes = vec![
        node(r, "root", &[1, 2]),
        node(r, "left", &[3]),
        node(r, "right", &[]),
        node(r, "tip", &[]),
        json!({"name": "skin-mesh", "mesh": 0, "skin": 0}),
    ];
    let m = mesh(&mut bin, 4, true);
    let (mut samplers, mut channels) = (vec![], vec![]);
    channel(
        &mut bin,
        r,
        0,
        Keys::Rotation("LINEAR", Some(5122)),
        6,
        &mut samplers,
        &mut channels,
    );
    channel(
        &mut bin,
        r,
        1,
        Keys::Rotation("LINEAR", Some(5120)),
        4,
        &mut samplers,
        &mut channels,
    );
    channel(
        &mut bin,
        r,
        3,
        Keys::Rotation("STEP", Some(5122)),
        3,
        &mut samplers,
        &mut channels,
    );
    channel(
        &mut bin,
        r,
        2,
        Keys::Translation("LINEAR"),
        3,
        &mut samplers,
        &mut channels,
    );
    let doc = json!({
        "nodes": nodes,
        "skins": [{"joints": [0, 1, 2, 3]}],
        "meshes": [m],
        "scenes": [{"nodes": [4]}],
        "animations": [{"name": "q", "samplers": samplers, "channels": channels}],
    });
    Case {
        name: "quantised",
        glb: bin.glb(doc),
    }
}

/// 120 joints in a random tree (each node's parent an earlier one), every
/// joint's rotation animated, a third of the translations.
fn big() -> Case {
    let r = &mut ChaCha8Rng::seed_from_u64(3);
    let mut bin = Bin::default();
    let n = 120;
    let parent: Vec<Option<usize>> = (0..n)
        .map(|i| (i > 0).then(|| r.random_range(0..i)))
        .collect();
    let mut nodes: Vec<Value> = (0..n)
        .map(|i| {
            let kids: Vec<usize> = (0..n).filter(|&c| parent[c] == Some(i)).collect();
            let mut nd = node(r, &format!("b{i}"), &kids);
            // (short bones: the skeleton stays a few units across)
            nd["translation"] = json!(v3(r, 0.3));
            nd
        })
        .collect();
    nodes.push(json!({"name": "crowd-mesh", "mesh": 0, "skin": 0}));
    let m = mesh(&mut bin, n, false);
    let ibm = ibms(&mut bin, r, n);
    let (mut samplers, mut channels) = (vec![], vec![]);
    for i in 0..n {
        channel(
            &mut bin,
            r,
            i,
            Keys::Rotation("LINEAR", None),
            4,
            &mut samplers,
            &mut channels,
        );
        if i % 3 == 0 {
            channel(
                &mut bin,
                r,
                i,
                Keys::Translation("LINEAR"),
                3,
                &mut samplers,
                &mut channels,
            );
        }
    }
    let doc = json!({
        "nodes": nodes,
        "skins": [{"joints": (0..n).collect::<Vec<_>>(), "inverseBindMatrices": ibm}],
        "meshes": [m],
        "scenes": [{"nodes": [0, n]}],
        "animations": [{"name": "all", "samplers": samplers, "channels": channels}],
    });
    Case {
        name: "big",
        glb: bin.glb(doc),
    }
}

/// Two skins sharing joints (the first five and the last five of a
/// seven-joint chain), each on a mesh of its own.
fn shared() -> Case {
    let r = &mut ChaCha8Rng::seed_from_u64(4);
    let mut bin = Bin::default();
    let mut nodes: Vec<Value> = (0..7)
        .map(|i| {
            let kids: Vec<usize> = (i + 1..7).take(1).collect();
            node(r, &format!("s{i}"), &kids)
        })
        .collect();
    nodes.push(json!({"name": "a", "mesh": 0, "skin": 0}));
    nodes.push(json!({"name": "b", "mesh": 1, "skin": 1}));
    let (ma, mb) = (mesh(&mut bin, 5, false), mesh(&mut bin, 5, true));
    let (ia, ib) = (ibms(&mut bin, r, 5), ibms(&mut bin, r, 5));
    let (mut samplers, mut channels) = (vec![], vec![]);
    for i in 0..7 {
        channel(
            &mut bin,
            r,
            i,
            Keys::Rotation(if i % 2 == 0 { "LINEAR" } else { "CUBICSPLINE" }, None),
            5,
            &mut samplers,
            &mut channels,
        );
    }
    let doc = json!({
        "nodes": nodes,
        "skins": [
            {"name": "upper", "joints": [0, 1, 2, 3, 4], "inverseBindMatrices": ia},
            {"name": "lower", "joints": [2, 3, 4, 5, 6], "inverseBindMatrices": ib}
        ],
        "meshes": [ma, mb],
        "scenes": [{"nodes": [0, 7, 8]}],
        "animations": [{"name": "sway", "samplers": samplers, "channels": channels}],
    });
    Case {
        name: "shared",
        glb: bin.glb(doc),
    }
}

/// three.js's matrices for `path` at `times`, or `None` (with the reason
/// printed) where Node or three is missing and `INBETWEEN_REQUIRE_THREE`
/// is not set.
fn three(path: &Path, times: &[f64]) -> Option<Value> {
    let modules =
        std::env::var("INBETWEEN_THREE").unwrap_or_else(|_| "target/three/node_modules".into());
    let have = Path::new(&modules)
        .join("three/build/three.module.js")
        .exists()
        && std::process::Command::new("node")
            .arg("--version")
            .output()
            .is_ok();
    if !have {
        assert!(
            std::env::var_os("INBETWEEN_REQUIRE_THREE").is_none(),
            "three.js is required (INBETWEEN_REQUIRE_THREE) but {modules}/three or node is missing"
        );
        println!(
            "no three.js at {modules} (npm install --prefix target/three three): three.js comparisons skipped"
        );
        return None;
    }
    let dir = path.parent().unwrap();
    let tp = dir.join("times.json");
    let out = dir.join("three.json");
    std::fs::write(&tp, serde_json::to_string(times).unwrap()).unwrap();
    let o = std::process::Command::new("node")
        .arg("tests/browser/three_skin.mjs")
        .arg(&modules)
        .arg(path)
        .arg(&tp)
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "three.js: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    Some(serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap())
}

fn import(bytes: &[u8]) -> GltfFile {
    gltf::from_slice(bytes, None, "test.glb", GltfOptions::default()).unwrap()
}

/// The largest entry difference of row-major 3×4 matrices against three's
/// column-major 4×4 ones, and the largest translation (the extent).
fn against(ours: &[[f64; 12]], theirs: &[f64]) -> (f64, f64) {
    let (mut worst, mut extent) = (0.0f64, 0.0f64);
    for (j, m) in ours.iter().enumerate() {
        let e = &theirs[16 * j..16 * j + 16];
        for r in 0..3 {
            for c in 0..4 {
                worst = worst.max((m[4 * r + c] - e[4 * c + r]).abs());
            }
            extent = extent.max(e[12 + r].abs());
        }
    }
    (worst, extent)
}

#[test]
fn joint_matrices_match_three_js() {
    let dir = tempfile::tempdir().unwrap();
    let times = [0.0, 0.13, 0.5, 0.77, 1.01, 1.5, 1.99];
    let mut compared = 0;
    let example = Case {
        name: "example",
        glb: std::fs::read("examples/skinned.gltf").unwrap(),
    };
    for case in [chain(), quantised(), big(), shared(), example] {
        // (INBETWEEN_WRITE_SKIN_SEEDS=DIR: the files, as fuzzing seeds)
        if let Ok(d) = std::env::var("INBETWEEN_WRITE_SKIN_SEEDS") {
            std::fs::write(Path::new(&d).join(format!("skin-{}", case.name)), &case.glb).unwrap();
        }
        let ext = if case.glb.starts_with(b"glTF") {
            "glb"
        } else {
            "gltf"
        };
        let path: PathBuf = dir.path().join(format!("{}.{ext}", case.name));
        std::fs::write(&path, &case.glb).unwrap();
        let file = import(&case.glb);
        let Some(three) = three(&path, &times) else {
            return;
        };
        // (three.js dequantises normalised keys into f32: the f64 bound
        // there is f32's)
        let f64_bound = if case.name == "quantised" { 1e-7 } else { 1e-9 };
        for (s, sk3) in three["skins"].as_array().unwrap().iter().enumerate() {
            let sk = Skeleton::from_gltf(&file, s).unwrap();
            let names: Vec<&str> = sk3["joints"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            assert_eq!(sk.joint_names(), names, "{}: skin {s}", case.name);
            for (a, clip) in sk.clips.iter().enumerate() {
                let poses: Vec<Pose> = times
                    .iter()
                    .map(|&t| Pose::new(a, t, Wrap::Clamp))
                    .collect();
                for (space, key) in [(Space::World, "world"), (Space::Skin, "skin")] {
                    let want = &sk3["animations"][a.to_string()][key];
                    let ref64 = sk.joint_matrices_f64(&poses, space).unwrap();
                    let f32s = sk.joint_matrices(&poses, space, Threads::All).unwrap();
                    let j = sk.joints.len();
                    let (mut w64, mut w32, mut ext) = (0.0f64, 0.0f64, 1.0f64);
                    for (k, _) in times.iter().enumerate() {
                        let theirs: Vec<f64> = want[k]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|v| v.as_f64().unwrap())
                            .collect();
                        let (e64, x) = against(&ref64[k * j..(k + 1) * j], &theirs);
                        let ours32: Vec<[f64; 12]> = f32s[k * j..(k + 1) * j]
                            .iter()
                            .map(|m| m.map(f64::from))
                            .collect();
                        let (e32, _) = against(&ours32, &theirs);
                        (w64, w32, ext) = (w64.max(e64), w32.max(e32), ext.max(x));
                    }
                    println!(
                        "{} skin {s} '{}' {key}: f64 {:.1e}, f32 {:.1e} of the extent {ext:.2}",
                        case.name,
                        clip.name,
                        w64 / ext,
                        w32 / ext
                    );
                    assert!(w64 / ext <= f64_bound, "{}: f64 {w64:e}", case.name);
                    assert!(w32 / ext <= 1e-5, "{}: f32 {w32:e}", case.name);
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 2 * (2 + 1 + 1 + 2 + 2));
}

/// The skinned mesh node's own transform does not enter the joint
/// matrices: applying it (the negative control) puts them far from
/// three.js's.
#[test]
fn the_skinned_mesh_nodes_transform_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let case = chain();
    let path = dir.path().join("chain.glb");
    std::fs::write(&path, &case.glb).unwrap();
    let Some(three) = three(&path, &[0.5]) else {
        return;
    };
    let file = import(&case.glb);
    let sk = Skeleton::from_gltf(&file, 0).unwrap();
    let ours = sk
        .joint_matrices_f64(&[Pose::new(0, 0.5, Wrap::Clamp)], Space::Skin)
        .unwrap();
    let theirs: Vec<f64> = three["skins"][0]["animations"]["0"]["skin"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let body = file.nodes.iter().position(|n| n.name == "body").unwrap();
    let mesh_m = file.nodes[body].rest.matrix();
    let applied: Vec<[f64; 12]> = ours
        .iter()
        .map(|m| {
            let mut full = [0.0; 16];
            full[..12].copy_from_slice(m);
            full[15] = 1.0;
            let m4 = mesh_m * glam::DMat4::from_cols_array(&full).transpose();
            let r = m4.transpose().to_cols_array();
            std::array::from_fn(|i| r[i])
        })
        .collect();
    let (good, _) = against(&ours, &theirs);
    let (bad, _) = against(&applied, &theirs);
    assert!(good < 1e-9, "{good:e}");
    assert!(bad > 1e-2, "negative control {bad:e}");
}

#[test]
fn blends_end_at_the_clips_and_meet_halfway_by_the_rule() {
    let case = chain();
    let file = import(&case.glb);
    let sk = Skeleton::from_gltf(&file, 0).unwrap();
    for t in [0.1, 0.9, 1.7] {
        let (a, b) = (
            Pose::new(0, t, Wrap::Loop),
            Pose::new(1, t + 0.3, Wrap::Loop),
        );
        let blend = |w: f64| Pose {
            blend: Some(Blend {
                clip: 1,
                time: t + 0.3,
                weight: w,
            }),
            ..a
        };
        for space in [Space::World, Space::Skin] {
            let m = |p: Pose| sk.joint_matrices_f64(&[p], space).unwrap();
            let m32 = |p: Pose| sk.joint_matrices(&[p], space, Threads::One).unwrap();
            assert_eq!(m(blend(0.0)), m(a));
            assert_eq!(m(blend(1.0)), m(b));
            assert_eq!(m32(blend(0.0)), m32(a));
            assert_eq!(m32(blend(1.0)), m32(b));
            // halfway: the rule computed here from the clips' own local
            // poses (three.js plays one clip at a time: its matrices for
            // each clip are the ends this is built from)
            let half = m(blend(0.5));
            let want = halfway(&sk, t, t + 0.3, space);
            let worst = half
                .iter()
                .zip(&want)
                .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
                .fold(0.0f64, f64::max);
            assert!(worst < 1e-12, "{worst:e}");
            let mid32 = m32(blend(0.5));
            let w32 = mid32
                .iter()
                .zip(&half)
                .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (f64::from(*p) - q).abs()))
                .fold(0.0f64, f64::max);
            assert!(w32 < 1e-4, "f32 {w32:e}");
        }
    }
}

/// Clip 0 at `ta` and clip 1 at `tb` blended halfway, from each node's two
/// local transforms (lerp; nlerp with the second quaternion in the first's
/// hemisphere), composed root first.
fn halfway(sk: &Skeleton, ta: f64, tb: f64, space: Space) -> Vec<[f64; 12]> {
    use glam::{DMat4, DQuat};
    let local = |c: usize, k: usize, t: f64| {
        let ch = &sk.clips[c].channels[k];
        let rest = sk.nodes[k].rest;
        let t = Wrap::Loop.apply(t, sk.clips[c].range);
        (
            ch.translation
                .as_ref()
                .map_or(rest.translation, |x| x.eval(t).truncate()),
            ch.rotation.as_ref().map_or(rest.rotation, |x| x.eval(t)),
            ch.scale
                .as_ref()
                .map_or(rest.scale, |x| x.eval(t).truncate()),
        )
    };
    let mut g: Vec<DMat4> = vec![];
    for k in 0..sk.nodes.len() {
        let (ta_, ra, sa) = local(0, k, ta);
        let (tb_, mut rb, sb) = local(1, k, tb);
        if ra.dot(rb) < 0.0 {
            rb = -rb;
        }
        let q = DQuat::from_vec4((glam::DVec4::from(ra) + glam::DVec4::from(rb)) * 0.5).normalize();
        let m = DMat4::from_scale_rotation_translation((sa + sb) * 0.5, q, (ta_ + tb_) * 0.5);
        g.push(match sk.nodes[k].parent {
            Some(p) => g[p] * m,
            None => m,
        });
    }
    sk.joints
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            let m = match space {
                Space::World => g[k],
                Space::Skin => g[k] * sk.inverse_bind[j],
            };
            let r = m.transpose().to_cols_array();
            std::array::from_fn(|i| r[i])
        })
        .collect()
}

/// A two-joint skin on a four-vertex mesh, changed by `edit` (the JSON) after
/// writing `joints` (u8 JOINTS_0), `weights` (float WEIGHTS_0) and `ibms`
/// inverse bind matrices.
fn small(joints: &[i64], weights: &[f64], ibms: usize, edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut bin = Bin::default();
    let pos = bin.floats(
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "VEC3",
    );
    let j = bin.ints(joints, 5121, "VEC4", false);
    let w = bin.floats(weights, "VEC4");
    let ibm: Vec<f64> = (0..ibms)
        .flat_map(|_| glam::DMat4::IDENTITY.to_cols_array())
        .collect();
    let ibm = bin.floats(&ibm, "MAT4");
    let mut doc = json!({
        "nodes": [
            {"name": "root", "children": [1]},
            {"name": "child", "translation": [0.0, 1.0, 0.0]},
            {"name": "body", "mesh": 0, "skin": 0},
            {"name": "elsewhere"}
        ],
        "skins": [{"name": "s", "joints": [0, 1], "inverseBindMatrices": ibm}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "JOINTS_0": j, "WEIGHTS_0": w}}]}],
        "scenes": [{"nodes": [0, 2, 3]}],
    });
    edit(&mut doc);
    bin.glb(doc)
}

const JOINTS: [i64; 16] = [0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0];
const WEIGHTS: [f64; 16] = [
    0.5, 0.5, 0.0, 0.0, 0.25, 0.75, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
];

fn refusal(bytes: &[u8], strict: bool) -> String {
    let o = GltfOptions {
        strict,
        ..GltfOptions::default()
    };
    match gltf::from_slice(bytes, None, "bad.glb", o) {
        Ok(_) => panic!("loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn skins_and_skinned_vertices_are_read() {
    let file = import(&small(&JOINTS, &WEIGHTS, 2, |_| {}));
    assert_eq!(file.nodes[1].parent, Some(0));
    assert_eq!(file.nodes[0].children, vec![1]);
    let s = &file.skins[0];
    assert_eq!(
        (s.name.as_str(), s.joints.clone(), s.root, s.skeleton),
        ("s", vec![0, 1], 0, None)
    );
    let p = &file.skinned[0];
    assert_eq!((p.node, p.mesh, p.skin, p.positions.len()), (2, 0, 0, 4));
    assert_eq!(p.influences.len(), 1);
    assert_eq!(p.influences[0].joints[1], [0, 1, 0, 0]);
    assert_eq!(p.influences[0].weights[1], [0.25, 0.75, 0.0, 0.0]);
    assert!(file.notices.is_empty(), "{:?}", file.notices);
    // a skeleton without animations is its rest pose: the joint's world
    // matrix is its parent's translation
    let sk = Skeleton::from_gltf(&file, 0).unwrap();
    assert!(sk.clips.is_empty());
    // (no clip to pose: a pose names one)
    assert!(
        sk.joint_matrices_f64(&[Pose::new(0, 0.0, Wrap::Clamp)], Space::World)
            .is_err()
    );
    // unorm16 weights and a second influence set are read too
    let mut bin = Bin::default();
    let pos = bin.floats(&[0.0; 6], "VEC3");
    let j0 = bin.ints(&[0, 1, 0, 0, 1, 0, 0, 0], 5123, "VEC4", false);
    let w0 = bin.ints(&[30000, 20000, 0, 0, 65535, 0, 0, 0], 5123, "VEC4", true);
    let j1 = bin.ints(&[1, 0, 0, 0, 0, 0, 0, 0], 5121, "VEC4", false);
    let w1 = bin.ints(&[15535, 0, 0, 0, 0, 0, 0, 0], 5123, "VEC4", true);
    let doc = json!({
        "nodes": [{"name": "a", "children": [1]}, {"name": "b"}, {"mesh": 0, "skin": 0}],
        "skins": [{"joints": [0, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "JOINTS_0": j0, "WEIGHTS_0": w0, "JOINTS_1": j1, "WEIGHTS_1": w1}}]}],
        "scenes": [{"nodes": [0, 2]}],
    });
    let file = import(&bin.glb(doc));
    assert!(file.notices.is_empty(), "{:?}", file.notices);
    let p = &file.skinned[0];
    assert_eq!(p.influences.len(), 2);
    assert_eq!(p.influences[0].weights[0][0], (30000.0f64 / 65535.0) as f32);
    assert_eq!(p.influences[1].joints[0], [1, 0, 0, 0]);
    assert_eq!(file.skins[0].inverse_bind, vec![glam::DMat4::IDENTITY; 2]);
}

#[test]
fn bad_skins_are_errors_that_name_the_place() {
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "cycle",
            small(&JOINTS, &WEIGHTS, 2, |d| {
                d["nodes"][1]["children"] = json!([0])
            }),
            "cycle",
        ),
        (
            "two parents",
            small(&JOINTS, &WEIGHTS, 2, |d| {
                d["nodes"][3]["children"] = json!([1])
            }),
            "node 1 is a child of node 0 and of node 3",
        ),
        (
            "no common root",
            small(&JOINTS, &WEIGHTS, 2, |d| {
                d["skins"][0]["joints"] = json!([1, 3])
            }),
            "skin 0 ('s'): joints 1 and 3 have no common root",
        ),
        (
            "skeleton below the root",
            small(&JOINTS, &WEIGHTS, 2, |d| {
                d["skins"][0]["skeleton"] = json!(1)
            }),
            "its skeleton, node 1, is neither",
        ),
        (
            "too few inverse bind matrices",
            small(&JOINTS, &WEIGHTS, 1, |_| {}),
            "skin 0 ('s'): inverse bind matrices accessor 3 has 1 matrices for 2 joints",
        ),
        (
            "a joint past the skin",
            small(
                &[0, 1, 0, 0, 0, 5, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0],
                &WEIGHTS,
                2,
                |_| {},
            ),
            "node 2 mesh 0 ('') primitive 0: JOINTS_0 accessor 1 vertex 1: joint 5 past the skin's 2 joints",
        ),
        (
            "weights summing to 0",
            small(
                &JOINTS,
                &[
                    0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                ],
                2,
                |_| {},
            ),
            "vertex 1: its weights sum to 0",
        ),
        (
            "a negative weight",
            small(
                &JOINTS,
                &[
                    0.5, 0.5, 0.0, 0.0, 1.5, -0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                ],
                2,
                |_| {},
            ),
            "vertex 1: weight -0.5 is negative",
        ),
    ];
    for (what, bytes, needle) in cases {
        let e = refusal(&bytes, false);
        assert!(e.contains(needle), "{what}: {e}");
    }
    // weights off 1: normalised with a notice, refused with strict
    let off = [
        0.5, 0.4, 0.0, 0.0, 0.25, 0.75, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 0.0,
    ];
    let bytes = small(&JOINTS, &off, 2, |_| {});
    let file = import(&bytes);
    assert_eq!(file.notices.len(), 1, "{:?}", file.notices);
    assert!(
        file.notices[0].contains("2 vertices' weights do not sum to 1 (the first vertex 0"),
        "{:?}",
        file.notices
    );
    let w = &file.skinned[0].influences[0].weights;
    assert_eq!(w[0][0] + w[0][1], 1.0);
    assert_eq!(w[3][0], 1.0);
    assert_eq!(w[1], [0.25, 0.75, 0.0, 0.0]);
    let e = refusal(&bytes, true);
    assert!(
        e.contains("do not sum to 1") && e.contains("--strict"),
        "{e}"
    );
    // within the validator's tolerance (2e-7 a non-zero weight): as written
    let near = [
        0.5,
        0.5 + 1.5e-7,
        0.0,
        0.0,
        0.25,
        0.75,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
    ];
    let file = import(&small(&JOINTS, &near, 2, |_| {}));
    assert!(file.notices.is_empty(), "{:?}", file.notices);
}

/// `eval --joints` writes three.js's matrices (as f32) for every joint at
/// every time; a file without skins and a missing skin are errors.
#[test]
fn the_command_writes_joint_matrices() {
    let dir = tempfile::tempdir().unwrap();
    let case = chain();
    let path = dir.path().join("chain.glb");
    std::fs::write(&path, &case.glb).unwrap();
    let times = [0.25, 1.25];
    let p = path.to_str().unwrap();
    for (space, key) in [("world", "world"), ("skin", "skin")] {
        let text = common::run_ok(&[
            "eval",
            p,
            "--animation",
            "walk",
            "--joints",
            space,
            "--at",
            "0.25,1.25",
            "--format",
            "csv",
        ]);
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(head.len(), 1 + 12 * 6);
        assert_eq!(&head[1..4], ["j5/m00", "j5/m01", "j5/m02"]);
        assert_eq!(head[12], "j5/m23");
        let Some(three) = three(&path, &times) else {
            return;
        };
        for (k, line) in lines.enumerate() {
            let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
            assert_eq!(cells[0], times[k]);
            let ours: Vec<[f64; 12]> = cells[1..]
                .chunks(12)
                .map(|c| std::array::from_fn(|i| c[i]))
                .collect();
            let theirs: Vec<f64> = three["skins"][0]["animations"]["0"][key][k]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let (e, ext) = against(&ours, &theirs);
            assert!(e / ext.max(1.0) < 2e-7, "{space} at {}: {e:e}", times[k]);
        }
    }
    let out = common::bin()
        .args(["eval", "examples/rig.glb", "--joints", "skin", "--at", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("has no skins") || err.contains("animations"),
        "{err}"
    );
    let out = common::bin()
        .args([
            "eval",
            p,
            "--animation",
            "walk",
            "--joints",
            "skin",
            "--skin",
            "nope",
            "--at",
            "0",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no skin 'nope'; it has 'chain'"), "{err}");
}

/// The GPU's palette against the f64 reference on random poses (blends,
/// loops, clamps) of every case: within 1e-5 of the extent; the palette of
/// other times is far off (negative control).
#[test]
fn the_gpu_palette_matches_the_reference() {
    let Some(g) = common::gpu() else { return };
    let r = &mut ChaCha8Rng::seed_from_u64(9);
    let mut checked = 0;
    for case in [chain(), quantised(), big(), shared()] {
        let file = import(&case.glb);
        for s in 0..file.skins.len() {
            let sk = Skeleton::from_gltf(&file, s).unwrap();
            let clips = sk.clips.len();
            let poses: Vec<Pose> = (0..300)
                .map(|i| {
                    let wrap = if i % 3 == 0 { Wrap::Clamp } else { Wrap::Loop };
                    let blend = (i % 2 == 1).then(|| Blend {
                        clip: r.random_range(0..clips),
                        time: r.random_range(-3.0..5.0),
                        weight: if i % 10 == 1 {
                            1.0
                        } else {
                            r.random_range(0.0..1.0)
                        },
                    });
                    Pose {
                        blend,
                        ..Pose::new(r.random_range(0..clips), r.random_range(-3.0..5.0), wrap)
                    }
                })
                .collect();
            let up = g.upload_skeleton(&sk).unwrap();
            for space in [Space::World, Space::Skin] {
                let want = sk.joint_matrices_f64(&poses, space).unwrap();
                let got = g
                    .read_palette(&g.joint_matrices(&up, &poses, space).unwrap())
                    .unwrap();
                // both ways of composing the hierarchy: the same bits
                let levels = g
                    .read_palette(
                        &g.joint_matrices_with(&up, &poses, space, Hierarchy::Levels)
                            .unwrap(),
                    )
                    .unwrap();
                assert_eq!(levels, got, "{}: levels", case.name);
                assert_eq!(got.len(), want.len());
                let ext = want
                    .iter()
                    .flat_map(|m| [m[3], m[7], m[11]])
                    .fold(1.0f64, |a, x| a.max(x.abs()));
                let err = |got: &[[f32; 12]]| {
                    got.iter()
                        .zip(&want)
                        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (f64::from(*x) - y).abs()))
                        .fold(0.0f64, f64::max)
                        / ext
                };
                let e = err(&got);
                // negative control: the same poses a tenth of a second later
                let later: Vec<Pose> = poses
                    .iter()
                    .map(|p| Pose {
                        time: p.time + 0.1,
                        ..*p
                    })
                    .collect();
                let off = err(&g
                    .read_palette(&g.joint_matrices(&up, &later, space).unwrap())
                    .unwrap());
                println!(
                    "{} skin {s} {space:?}: gpu {e:.1e} of the extent {ext:.2} (0.1 s later: {off:.1e})",
                    case.name
                );
                assert!(e <= 1e-5, "{}: {e:e}", case.name);
                assert!(off > 1e-3, "{}: negative control {off:e}", case.name);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 2 * 5);
    // no poses: an empty palette; a bad pose: the CPU engines' error
    let sk = Skeleton::from_gltf(&import(&chain().glb), 0).unwrap();
    let up = g.upload_skeleton(&sk).unwrap();
    let empty = g.joint_matrices(&up, &[], Space::Skin).unwrap();
    assert!(g.read_palette(&empty).unwrap().is_empty());
    let e = g
        .joint_matrices(&up, &[Pose::new(5, 0.0, Wrap::Loop)], Space::Skin)
        .err()
        .unwrap();
    assert!(e.to_string().contains("pose 0: clip 5 of 2"), "{e}");
}

/// `bake-texture`: the EXR read back with the exr crate is the `eval
/// --joints skin` matrices at the frames' times, texel for texel; the PNG
/// is within its quantisation step of them; the sidecar says the layout.
#[test]
fn bone_textures_hold_the_skinning_matrices() {
    let dir = tempfile::tempdir().unwrap();
    let case = chain();
    let model = dir.path().join("chain.glb");
    std::fs::write(&model, &case.glb).unwrap();
    let m = model.to_str().unwrap();
    let exr_path = dir.path().join("walk.exr");
    let png_path = dir.path().join("walk.png");
    common::run_ok(&[
        "bake-texture",
        m,
        "--animation",
        "walk",
        "--fps",
        "24",
        "-o",
        exr_path.to_str().unwrap(),
    ]);
    let side: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("walk.json")).unwrap()).unwrap();
    let frames = side["frames"].as_u64().unwrap() as usize;
    // the walk's keys span [0, 2]: 49 frames at 24 fps, both ends
    assert_eq!(frames, 49);
    assert_eq!(side["width"], 18);
    assert_eq!(side["joints"][0], "j5");
    let times: Vec<String> = (0..frames)
        .map(|k| format!("{}", k as f64 / 24.0))
        .collect();
    let text = common::run_ok(&[
        "eval",
        m,
        "--animation",
        "walk",
        "--joints",
        "skin",
        "--at",
        &times.join(","),
        "--format",
        "csv",
    ]);
    let want: Vec<Vec<f32>> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|c| c.parse().unwrap()).collect())
        .collect();
    assert_eq!(want.len(), frames);
    // the EXR, texel for texel
    use exr::prelude::*;
    let img = read_first_rgba_layer_from_file(
        &exr_path,
        |res, _| vec![[0f32; 4]; res.width() * res.height()],
        |px: &mut Vec<[f32; 4]>, Vec2(x, y), (r, g, b, a): (f32, f32, f32, f32)| {
            px[y * 18 + x] = [r, g, b, a]
        },
    )
    .unwrap();
    let px = &img.layer_data.channel_data.pixels;
    let mut checked = 0;
    for (y, row) in want.iter().enumerate() {
        for x in 0..18 {
            assert_eq!(
                px[y * 18 + x][..],
                row[4 * x..4 * x + 4],
                "texel ({x}, {y})"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 18 * 49);
    // the PNG, within half a step of each entry's range
    common::run_ok(&[
        "bake-texture",
        m,
        "--animation",
        "walk",
        "--fps",
        "24",
        "-o",
        png_path.to_str().unwrap(),
    ]);
    let side: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("walk.json")).unwrap()).unwrap();
    let ranges: Vec<[f64; 2]> = side["ranges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| [r[0].as_f64().unwrap(), r[1].as_f64().unwrap()])
        .collect();
    assert_eq!(ranges.len(), 12);
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.width, info.height, info.bit_depth),
        (18, 49, png::BitDepth::Sixteen)
    );
    let mut worst = 0.0f64;
    for (y, row) in want.iter().enumerate() {
        for (i, &w) in row.iter().enumerate() {
            let at = 2 * (y * 72 + i);
            let q = f64::from(u16::from_be_bytes([buf[at], buf[at + 1]]));
            let [lo, hi] = ranges[i % 12];
            let step = (hi - lo) / 65535.0;
            let v = lo + (hi - lo) * q / 65535.0;
            let e = (v - f64::from(w)).abs();
            assert!(
                e <= 0.5 * step + 1e-7,
                "({i}, {y}): {v} vs {w}, step {step:e}"
            );
            worst = worst.max(e / step.max(f64::MIN_POSITIVE));
        }
    }
    println!("png: within {worst:.2} of a step");
    // a texture of another extension is refused
    let out = common::bin()
        .args([
            "bake-texture",
            m,
            "--animation",
            "walk",
            "--fps",
            "24",
            "-o",
            "x.tif",
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("the texture is .exr or .png"));
}
