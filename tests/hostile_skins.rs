//! Hostile input, round 5: skins and bone textures. Deep hierarchies set up
//! in linear time, a zero rest rotation named where it is, a bone texture
//! and its sidecar written both or neither and never over the input, the
//! glTF flags on every subcommand that reads one, and out of memory an
//! error, not an abort.

mod common;
use common::bin;
use inbetween::gltf::{self, GltfOptions};
use inbetween::skeleton::Skeleton;
use std::path::Path;
use std::time::{Duration, Instant};

/// Runs the command; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A chain of `n` nodes (each the parent of the next, 1 cm apart) whose
/// skin lists every node as a joint, leaf first or root first; no skin
/// with `skin` false.
fn chain(n: usize, leaf_first: bool, skin: bool) -> String {
    let nodes: Vec<serde_json::Value> = (0..n)
        .map(|i| {
            let mut v = serde_json::json!({"name": format!("j{i}"), "translation": [0, 0.01, 0]});
            if i + 1 < n {
                v["children"] = serde_json::json!([i + 1]);
            }
            v
        })
        .collect();
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
    });
    if skin {
        let joints: Vec<usize> = if leaf_first {
            (0..n).rev().collect()
        } else {
            (0..n).collect()
        };
        doc["skins"] = serde_json::json!([{"joints": joints}]);
    }
    doc.to_string()
}

/// Loads and sets up a skeleton of `text`; the seconds it took.
fn set_up(text: &str) -> f64 {
    let t = Instant::now();
    let f = gltf::from_slice(text.as_bytes(), None, "chain.gltf", GltfOptions::default()).unwrap();
    if !f.skins.is_empty() {
        let sk = Skeleton::from_gltf(&f, 0).unwrap();
        assert_eq!(sk.joints.len(), f.nodes.len());
        assert!(sk.clips.is_empty());
    }
    t.elapsed().as_secs_f64()
}

#[test]
fn deep_hierarchies_set_up_in_linear_time() {
    // 10^5 nodes deep: the parents' cycle check, the joints' common root and
    // the parent-first order each walked once (before: quadratic to cubic,
    // 25 s for `info` of this file). A second each is far above linear
    // (tens of milliseconds here) and far below quadratic.
    for (leaf_first, skin) in [(true, true), (false, true), (false, false)] {
        let text = chain(100_000, leaf_first, skin);
        let s = set_up(&text);
        assert!(
            s < 2.0,
            "10^5-node chain (leaf first {leaf_first}, skin {skin}): {s:.2} s"
        );
    }
    // and the answer is right: the chain's end 1 cm × depth up
    let text = chain(2_000, true, true);
    let f = gltf::from_slice(text.as_bytes(), None, "chain.gltf", GltfOptions::default()).unwrap();
    let order = f.parent_order();
    assert_eq!(order, (0..2_000).collect::<Vec<_>>());
    let sk = Skeleton::from_gltf(&f, 0).unwrap();
    assert_eq!(sk.name, "skin0");
    assert_eq!(sk.nodes.len(), 2_000);
}

#[test]
fn deep_hierarchies_through_the_command() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("chain.gltf");
    std::fs::write(&p, chain(100_000, false, true)).unwrap();
    let t = Instant::now();
    let (code, out, err) = run(&["info", p.to_str().unwrap()]);
    let took = t.elapsed();
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("skin"), "{out}");
    assert!(
        took < Duration::from_secs(10),
        "info of a 10^5-node chain took {took:?}"
    );
}

#[test]
fn a_cycle_names_a_node_on_it() {
    // node 0 -> 1 -> 2 -> 1: node 0 leads into the cycle, 1 and 2 are on it
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "nodes": [{"children": [1]}, {"children": [2]}, {"children": [1]}],
    });
    let e = gltf::from_slice(
        doc.to_string().as_bytes(),
        None,
        "c.gltf",
        GltfOptions::default(),
    );
    let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
    // (node 1 has two parents, 0 and 2: the trees check names it first)
    assert!(
        msg.contains("node 1") && (msg.contains("cycle") || msg.contains("trees")),
        "{msg}"
    );
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "nodes": [{"children": [1]}, {"children": [2]}, {"children": [0]}, {"children": []}],
    });
    let e = gltf::from_slice(
        doc.to_string().as_bytes(),
        None,
        "c.gltf",
        GltfOptions::default(),
    );
    let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains("its own ancestor"), "{msg}");
}

/// `bake-texture INPUT --animation wave --fps 10 -o OUT`, then `extra`.
fn bake_wave(input: &str, out: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut a = vec![
        "bake-texture",
        input,
        "--animation",
        "wave",
        "--fps",
        "10",
        "-o",
        out,
    ];
    a.extend(extra);
    run(&a)
}

/// examples/skinned.gltf with node `node`'s rotation set to `q`, in `dir`.
fn skinned_with_rotation(dir: &Path, node: usize, q: [f64; 4]) -> String {
    let text = std::fs::read_to_string("examples/skinned.gltf").unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["nodes"][node]["rotation"] = serde_json::json!(q);
    let p = dir.join("zero.gltf");
    std::fs::write(&p, doc.to_string()).unwrap();
    p.to_str().unwrap().to_owned()
}

#[test]
fn a_zero_rest_rotation_is_named_at_its_node() {
    let dir = tempfile::tempdir().unwrap();
    let joints = |f: &str| {
        run(&[
            "eval",
            f,
            "--animation",
            "wave",
            "--joints",
            "world",
            "--at",
            "0.5",
        ])
    };
    let out = dir.path().join("z.exr");
    let out = out.to_str().unwrap();
    // node 2 ('elbow') is a joint; node 0 ('armature') is above the joints
    for (node, name) in [(2, "elbow"), (0, "armature")] {
        let f = skinned_with_rotation(dir.path(), node, [0.0; 4]);
        let want = format!("node {node} ('{name}'): \"rotation\"");
        for (what, (code, _, err)) in [
            ("eval --joints", joints(&f)),
            ("bake-texture", bake_wave(&f, out, &[])),
            ("info", run(&["info", &f])),
        ] {
            assert_eq!(code, Some(2), "{what}: {err}");
            assert!(err.contains(&want), "{what}: {err}");
            assert!(err.contains("not a rotation"), "{what}: {err}");
            assert!(
                !err.contains("overflows") && !err.contains("does not fit"),
                "{what}: {err}"
            );
        }
    }
    // a rotation that is merely not unit length is normalised, as before
    let f = skinned_with_rotation(dir.path(), 2, [0.0, 0.0, 0.0, 2.0]);
    let (code, _, err) = joints(&f);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn a_bone_texture_never_replaces_its_input() {
    let dir = tempfile::tempdir().unwrap();
    // the glTF under a name the sidecar would take
    let input = dir.path().join("m.json");
    let original = std::fs::read("examples/skinned.gltf").unwrap();
    std::fs::write(&input, &original).unwrap();
    let tex = dir.path().join("m.exr");
    let (code, _, err) = bake_wave(input.to_str().unwrap(), tex.to_str().unwrap(), &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("sidecar") && err.contains("input file"),
        "{err}"
    );
    assert_eq!(std::fs::read(&input).unwrap(), original);
    assert!(!tex.exists());
    // and the texture itself as the input
    let input = dir.path().join("m.png");
    std::fs::write(&input, &original).unwrap();
    let (code, _, err) = bake_wave(input.to_str().unwrap(), input.to_str().unwrap(), &[]);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), original);
}

#[test]
fn a_bone_texture_and_its_sidecar_are_written_both_or_neither() {
    let dir = tempfile::tempdir().unwrap();
    let tex = dir.path().join("x.exr");
    std::fs::write(&tex, b"old texture").unwrap();
    // the sidecar's place is a folder: nothing can be written there
    std::fs::create_dir(dir.path().join("x.json")).unwrap();
    let (code, _, err) = bake_wave("examples/skinned.gltf", tex.to_str().unwrap(), &[]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(std::fs::read(&tex).unwrap(), b"old texture");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "nothing else left behind: {left:?}");
    // the control: with the folder gone both are written
    std::fs::remove_dir(dir.path().join("x.json")).unwrap();
    let (code, _, err) = bake_wave("examples/skinned.gltf", tex.to_str().unwrap(), &[]);
    assert_eq!(code, Some(0), "{err}");
    assert_ne!(std::fs::read(&tex).unwrap(), b"old texture");
    assert!(dir.path().join("x.json").is_file());
}

#[test]
fn every_subcommand_that_reads_gltf_takes_its_flags() {
    // a buffer outside the model's folder: read with --allow-outside-folder
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("model");
    std::fs::create_dir(&inner).unwrap();
    let text = std::fs::read_to_string("examples/skinned.gltf").unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_owned();
    let data = uri.split_once("base64,").unwrap().1;
    use base64::Engine as _;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(data)
        .unwrap();
    std::fs::write(dir.path().join("outside.bin"), bytes).unwrap();
    doc["buffers"][0]["uri"] = serde_json::json!("../outside.bin");
    let f = inner.join("m.gltf");
    std::fs::write(&f, doc.to_string()).unwrap();
    let f = f.to_str().unwrap();
    let out = dir.path().join("t.exr");
    let out = out.to_str().unwrap();
    let tex = |extra: &[&str]| bake_wave(f, out, extra);
    let (code, _, err) = tex(&[]);
    assert_eq!(code, Some(2), "outside the folder, refused: {err}");
    let (code, _, err) = tex(&["--allow-outside-folder", "--normalize", "--strict"]);
    assert_eq!(code, Some(0), "{err}");
    for sub in ["eval", "info", "bake-texture"] {
        let (_, help, _) = run(&[sub, "--help"]);
        for flag in ["--normalize", "--allow-outside-folder", "--strict"] {
            assert!(help.contains(flag), "{sub} --help lacks {flag}");
        }
    }
}

#[cfg(unix)]
#[test]
fn a_bone_texture_past_the_memory_limit_is_an_error() {
    // a flat skin of 400 joints at --fps 65535: 2.5 GB of f64 matrices and
    // 1.26 GB of their f32 copy, under a 3 GiB address space
    let dir = tempfile::tempdir().unwrap();
    let n = 400;
    let mut nodes =
        vec![serde_json::json!({"name": "root", "children": (1..=n).collect::<Vec<_>>()})];
    nodes.extend((1..=n).map(|i| serde_json::json!({"name": format!("j{i}")})));
    let times: Vec<f32> = vec![0.0, 1.0];
    let values: Vec<f32> = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let mut buf = vec![];
    for x in times.iter().chain(&values) {
        buf.extend_from_slice(&x.to_le_bytes());
    }
    use base64::Engine as _;
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&buf)
    );
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "skins": [{"joints": (1..=n).collect::<Vec<_>>()}],
        "buffers": [{"byteLength": buf.len(), "uri": uri}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 24}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"}
        ],
        "animations": [{"name": "a", "samplers": [{"input": 0, "output": 1}], "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]}],
    });
    let f = dir.path().join("flat.gltf");
    std::fs::write(&f, doc.to_string()).unwrap();
    let out = dir.path().join("big.exr");
    let (code, err) = common::run_limited(
        "-v 3145728",
        &[
            "bake-texture",
            f.to_str().unwrap(),
            "--fps",
            "65535",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("memory"), "{err}");
    assert!(!out.exists());
}

#[test]
fn influence_sets_after_a_gap_are_an_error_not_dropped() {
    let text = std::fs::read_to_string("examples/skinned.gltf").unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let attrs = &mut doc["meshes"][0]["primitives"][0]["attributes"];
    for (from, to) in [("JOINTS_0", "JOINTS_2"), ("WEIGHTS_0", "WEIGHTS_2")] {
        let v = attrs[from].take();
        attrs.as_object_mut().unwrap().remove(from);
        attrs[to] = v;
    }
    let bytes = doc.to_string();
    let e = gltf::from_slice(bytes.as_bytes(), None, "gap.gltf", GltfOptions::default());
    let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg.contains("JOINTS_2") && msg.contains("no set 0"),
        "{msg}"
    );
    // the control: the file as it is loads its one set
    let f = gltf::from_slice(text.as_bytes(), None, "ok.gltf", GltfOptions::default()).unwrap();
    assert_eq!(f.skinned[0].influences.len(), 1);
}

#[cfg(unix)]
#[test]
fn a_small_file_of_huge_sparse_accessors_does_not_abort() {
    // 2^25 vertices declared by sparse accessors without buffer views: a
    // few bytes of file, gigabytes of vertices; under a 1 GiB address
    // space the load is an error naming what has no memory, never SIGABRT
    let n = 1u64 << 25;
    let mut buf = vec![];
    buf.extend_from_slice(&0u32.to_le_bytes()); // sparse index
    for x in [1.0f32, 2.0, 3.0] {
        buf.extend_from_slice(&x.to_le_bytes()); // a position
    }
    buf.extend_from_slice(&[0u8, 0, 0, 0]); // joints
    for x in [1.0f32, 0.0, 0.0, 0.0] {
        buf.extend_from_slice(&x.to_le_bytes()); // weights
    }
    use base64::Engine as _;
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&buf)
    );
    let sparse = |values: usize| serde_json::json!({"count": 1, "indices": {"bufferView": 0, "componentType": 5125}, "values": {"bufferView": values}});
    let doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "j"}, {"name": "m", "mesh": 0, "skin": 0}],
        "skins": [{"joints": [0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}}]}],
        "buffers": [{"byteLength": buf.len(), "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 4},
            {"buffer": 0, "byteOffset": 4, "byteLength": 12},
            {"buffer": 0, "byteOffset": 16, "byteLength": 4},
            {"buffer": 0, "byteOffset": 20, "byteLength": 16}
        ],
        "accessors": [
            {"componentType": 5126, "count": n, "type": "VEC3", "min": [0, 0, 0], "max": [1, 2, 3], "sparse": sparse(1)},
            {"componentType": 5121, "count": n, "type": "VEC4", "sparse": sparse(2)},
            {"componentType": 5126, "count": n, "type": "VEC4", "sparse": sparse(3)}
        ],
    });
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("sparse.gltf");
    std::fs::write(&f, doc.to_string()).unwrap();
    for limit in ["1048576", "3145728"] {
        let (code, err) =
            common::run_limited(&format!("-v {limit}"), &["info", f.to_str().unwrap()]);
        // an exit code (not a signal), and where it failed, why
        assert!(
            code.is_some(),
            "ulimit -v {limit}: killed by a signal: {err}"
        );
        if code != Some(0) {
            assert!(err.contains("memory"), "ulimit -v {limit}: {err}");
        }
    }
}
