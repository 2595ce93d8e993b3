//! End-to-end tests of the `inbetween` binary on the files under examples/.

mod common;
use assert_cmd::Command;
use inbetween::json;
use std::path::{Path, PathBuf};

fn bin() -> Command {
    Command::cargo_bin("inbetween").unwrap()
}

fn examples() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    v.sort();
    v
}

fn run_ok(args: &[&str]) -> String {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

#[test]
fn every_example_evaluates_to_the_library_reference() {
    let files = examples();
    assert!(files.len() >= 11, "one example per interpolation type");
    for f in &files {
        let doc = json::load(f).unwrap();
        let text = run_ok(&[
            "eval",
            f.to_str().unwrap(),
            "--samples",
            "17",
            "--derivative",
            "--device",
            "cpu",
        ]);
        let (head, rows) = csv(&text);
        assert_eq!(rows.len(), 17);
        let mut col = 1;
        for t in doc.clip.channels() {
            for row in &rows {
                let e = t.eval_full(row[0]);
                for c in 0..t.dim() {
                    assert_eq!(
                        row[col + c] as f32,
                        e.value[c] as f32,
                        "{}: {} at t = {}",
                        f.display(),
                        head[col + c],
                        row[0]
                    );
                    assert_eq!(
                        row[col + t.dim() + c] as f32,
                        e.d1[c] as f32,
                        "{}: derivative",
                        f.display()
                    );
                }
            }
            col += 2 * t.dim();
        }
        for r in &doc.rotations {
            for row in &rows {
                let e = r.eval_full(row[0]);
                let q = glam::DVec4::from(e.q);
                for c in 0..4 {
                    assert_eq!(
                        row[col + c] as f32,
                        q[c] as f32,
                        "{}: {}",
                        f.display(),
                        head[col + c]
                    );
                }
                for c in 0..3 {
                    assert_eq!(
                        row[col + 4 + c] as f32,
                        e.omega[c] as f32,
                        "{}: {}",
                        f.display(),
                        head[col + 4 + c]
                    );
                }
            }
            assert_eq!(head[col], format!("{}.x", r.name()));
            assert_eq!(head[col + 4], format!("{}.wx", r.name()));
            col += 7;
        }
        assert_eq!(col, head.len());
    }
}

#[test]
fn cpu_and_gpu_agree_within_the_gpu_tolerance() {
    if common::gpu().is_none() {
        return;
    }
    for f in examples() {
        let doc = json::load(&f).unwrap();
        let path = f.to_str().unwrap();
        let (_, cpu) = csv(&run_ok(&[
            "eval",
            path,
            "--samples",
            "50",
            "--derivative",
            "--device",
            "cpu",
        ]));
        let (head, gpu) = csv(&run_ok(&[
            "eval",
            path,
            "--samples",
            "50",
            "--derivative",
            "--device",
            "gpu",
        ]));
        let extent = doc.clip.channels().map(|t| t.extent()).fold(0.0, f64::max);
        let rotation = |h: &str| {
            doc.rotations
                .iter()
                .any(|r| h.starts_with(&format!("{}.", r.name())))
        };
        for (a, b) in cpu.iter().zip(&gpu) {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                if rotation(&head[k]) {
                    // quaternion components within the rotation tolerance
                    // (1e-6 rad), angular velocity within 1e-5 relative
                    let tol = if head[k].ends_with(".wx")
                        || head[k].ends_with(".wy")
                        || head[k].ends_with(".wz")
                    {
                        1e-5 * (1.0 + x.abs())
                    } else {
                        1e-6
                    };
                    assert!(
                        (x - y).abs() <= tol,
                        "{}: {} {x} vs {y}",
                        f.display(),
                        head[k]
                    );
                    continue;
                }
                let scale = if head[k].contains(".d") {
                    100.0 * extent
                } else {
                    extent
                };
                assert!(
                    (x - y).abs() <= common::GPU_TOL * scale.max(1e-30),
                    "{}: {} {x} vs {y}",
                    f.display(),
                    head[k]
                );
            }
        }
    }
}

#[test]
fn times_json_and_explicit_lists() {
    let text = run_ok(&[
        "eval",
        "examples/walk.json",
        "--times",
        "0:2:0.5",
        "--device",
        "cpu",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["columns"][0], "t");
    assert_eq!(v["rows"].as_array().unwrap().len(), 5);
    let (_, rows) = csv(&run_ok(&[
        "eval",
        "examples/walk.json",
        "--at",
        "-1,0.25,9",
        "--device",
        "cpu",
    ]));
    assert_eq!(
        rows.iter().map(|r| r[0]).collect::<Vec<_>>(),
        vec![-1.0, 0.25, 9.0]
    );
}

fn fails_with(args: &[&str], code: i32, needle: &str) {
    let out = bin().args(args).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(code),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(needle),
        "{args:?}: stderr lacks '{needle}': {err}"
    );
    assert!(out.stdout.is_empty(), "nothing on stdout on error");
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

#[test]
fn every_error_path_has_its_message_and_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let malformed = write(
        d,
        "bad.json",
        "{\n  \"channels\": {\n    \"x\": { \"interpolation\": \"linear\", \"keys\": [ {\"t\": 0, \"v\": 1},, ] }\n  }\n}\n",
    );
    fails_with(&["eval", &malformed, "--samples", "3"], 2, "bad.json:3:");
    let unsorted = write(
        d,
        "unsorted.json",
        r#"{"channels": {"x": {"interpolation": "linear", "keys": [{"t": 0, "v": 1}, {"t": 2, "v": 1},
        {"t": 1, "v": 3}]}}}"#,
    );
    fails_with(
        &["eval", &unsorted, "--samples", "3"],
        2,
        "unsorted.json:2:9: channel 'x', key 2",
    );
    let nan = write(
        d,
        "nan.json",
        r#"{"channels": {"x": {"interpolation": "linear", "keys": [{"t": 0, "v": NaN}]}}}"#,
    );
    fails_with(&["eval", &nan, "--samples", "3"], 2, "nan.json:1:");
    let dims = write(
        d,
        "dims.json",
        r#"{"channels": {"p": {"interpolation": "linear", "keys": [{"t": 0, "v": [1, 2]}, {"t": 1, "v": [1, 2, 3]}]}}}"#,
    );
    fails_with(
        &["eval", &dims, "--samples", "3"],
        2,
        "channel 'p', key 1: value has 3 component(s), the track has 2",
    );
    let unknown = write(
        d,
        "unknown.json",
        r#"{"channels": {"p": {"interpolation": "cubic-ish", "keys": [{"t": 0, "v": 1}]}}}"#,
    );
    fails_with(
        &["eval", &unknown, "--samples", "3"],
        2,
        "unknown interpolation 'cubic-ish'",
    );
    let field = write(
        d,
        "field.json",
        r#"{"channels": {"p": {"interpolation": "linear", "keys": [{"t": 0, "v": 1, "tangent": 3}]}}}"#,
    );
    fails_with(
        &["eval", &field, "--samples", "3"],
        2,
        "unknown field `tangent`",
    );
    let types = write(
        d,
        "types.json",
        r#"{"channels": {"p": {"interpolation": "linear", "keys": [{"t": "zero", "v": 1}]}}}"#,
    );
    fails_with(&["eval", &types, "--samples", "3"], 2, "types.json:1:");
    fails_with(
        &[
            "eval",
            d.join("missing.json").to_str().unwrap(),
            "--samples",
            "3",
        ],
        2,
        "missing.json",
    );
    fails_with(
        &[
            "eval",
            "examples/walk.json",
            "--samples",
            "3",
            "--no-such-flag",
        ],
        2,
        "--no-such-flag",
    );
    fails_with(&["eval", "examples/walk.json"], 2, "required");
    fails_with(
        &["eval", "examples/walk.json", "--times", "3:1:0.5"],
        2,
        "A:B:STEP",
    );
    fails_with(
        &[
            "sample",
            "examples/walk.json",
            "--channel",
            "position",
            "--frames",
            "3",
            "--profile",
            "ease:0.9,0.1",
        ],
        2,
        "ease",
    );
    fails_with(
        &["arclength", "examples/walk.json", "--channel", "nope"],
        2,
        "no channel 'nope'",
    );
    // nothing is written on error
    let out = d.join("out.csv");
    fails_with(
        &[
            "eval",
            &unsorted,
            "--samples",
            "3",
            "-o",
            out.to_str().unwrap(),
        ],
        2,
        "key 2",
    );
    assert!(!out.exists(), "no partial output file");
    assert_eq!(
        std::fs::read_dir(d)
            .unwrap()
            .filter(|e| e
                .as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "inbetween-partial"))
            .count(),
        0
    );
    // and written on success
    run_ok(&[
        "eval",
        "examples/walk.json",
        "--samples",
        "3",
        "--device",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 4);
}

#[test]
fn plots_are_well_formed_svg_with_every_key() {
    let dir = tempfile::tempdir().unwrap();
    for f in examples() {
        let out = dir.path().join("p.svg");
        run_ok(&["plot", f.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let text = std::fs::read_to_string(&out).unwrap();
        let xml =
            roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let count = |class: &str| {
            xml.descendants()
                .filter(|n| n.attribute("class") == Some(class))
                .count()
        };
        let doc = json::load(&f).unwrap();
        let keys: usize = doc.clip.channels().map(|t| t.keys().len()).sum();
        assert_eq!(count("key"), keys, "{}", f.display());
        let paths = doc.clip.channels().filter(|t| t.dim() > 1).count();
        assert_eq!(count("arc-dot"), 24 * paths);
        assert_eq!(count("time-dot"), 24 * paths);
    }
}

#[test]
fn arclength_and_constant_speed_sampling() {
    let text = run_ok(&[
        "arclength",
        "examples/linear.json",
        "--channel",
        "path",
        "--method",
        "adaptive",
    ]);
    let length: f64 = text
        .lines()
        .next()
        .unwrap()
        .trim_start_matches("# length ")
        .parse()
        .unwrap();
    // three straight pieces of length √5; adaptive tables start at the keys
    let exact = 3.0 * 5f64.sqrt();
    assert!((length - exact).abs() < 1e-12, "{length} vs {exact}");
    let text = run_ok(&[
        "sample",
        "examples/catmull-rom.json",
        "--channel",
        "path",
        "--frames",
        "200",
    ]);
    let (_, rows) = csv(&text);
    let d: Vec<f64> = rows
        .windows(2)
        .map(|w| ((w[1][2] - w[0][2]).powi(2) + (w[1][3] - w[0][3]).powi(2)).sqrt())
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    // within the chord-versus-arc effect at the sharpest key (2.8e-3 here)
    let spread = d.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max) / mean;
    assert!(spread < 1e-2, "constant speed: {spread}");
    // while plain time steps vary by far more
    let (_, timed) = csv(&run_ok(&[
        "eval",
        "examples/catmull-rom.json",
        "--samples",
        "200",
        "--device",
        "cpu",
    ]));
    let dt: Vec<f64> = timed
        .windows(2)
        .map(|w| ((w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .collect();
    let mt = dt.iter().sum::<f64>() / dt.len() as f64;
    assert!(dt.iter().map(|x| (x - mt).abs()).fold(0.0, f64::max) / mt > 10.0 * spread);
}

#[test]
fn info_reports_the_adapter_or_why_not() {
    let out = bin().arg("info").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout) + String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        assert!(
            text.contains("adapter:") && text.contains("max_storage_buffer_binding_size"),
            "{text}"
        );
    } else {
        assert_eq!(out.status.code(), Some(1));
        assert!(text.contains("mesa-vulkan-drivers"), "{text}");
    }
}

#[test]
fn small_crowd_demo_runs() {
    let text = run_ok(&[
        "crowd", "--agents", "2000", "--frames", "3", "--paths", "50",
    ]);
    assert!(text.contains("agent evaluations/s"), "{text}");
    assert!(
        text.contains("worst error against the f64 reference"),
        "{text}"
    );
}

#[test]
fn rotation_channels_are_named_where_they_do_not_apply() {
    let out = bin()
        .args([
            "sample",
            "examples/turn.json",
            "--channel",
            "head",
            "--frames",
            "3",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("'head' is a rotation"));
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("t.svg");
    let out = bin()
        .args(["plot", "examples/turn.json", "-o", svg.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rotation channels [\"head\", \"hand\"] are not drawn"),
        "{err}"
    );
    assert!(svg.exists());
}
