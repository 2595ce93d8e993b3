//! End-to-end tests of the `inbetween` binary on the files under examples/.

mod common;
use common::{bin, run_ok};
use inbetween::json;
use std::path::{Path, PathBuf};

fn examples() -> Vec<PathBuf> {
    common::example_files(&["json"])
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
        // a speed panel under every path: keyed, constant and eased speed
        for c in ["speed-keyed", "speed-constant", "speed-eased"] {
            assert_eq!(count(c), paths, "{}: {c}", f.display());
        }
        let panels = doc.clip.channels().count() + paths;
        assert_eq!(count("legend"), panels, "{}", f.display());
        // ticks on both axes of every panel, labelled with numbers, inside
        // the picture, grid lines beside them
        let root = xml.root_element();
        let (w, h): (f64, f64) = (
            root.attribute("width").unwrap().parse().unwrap(),
            root.attribute("height").unwrap().parse().unwrap(),
        );
        for axis in ["x", "y"] {
            let ticks: Vec<_> = xml
                .descendants()
                .filter(|n| n.attribute("class") == Some(&format!("tick-{axis}")))
                .collect();
            assert!(
                ticks.len() >= 3 * panels,
                "{}: {} {axis} ticks",
                f.display(),
                ticks.len()
            );
            assert_eq!(count(&format!("grid-{axis}")), ticks.len());
            for t in ticks {
                let at = |a: &str| t.attribute(a).unwrap().parse::<f64>().unwrap();
                assert!((0.0..=w).contains(&at("x")) && (0.0..=h).contains(&at("y")));
                let text = t.text().unwrap();
                assert!(text.parse::<f64>().is_ok(), "tick label {text:?}");
            }
        }
        assert!(count("axis-label") >= 2 * panels);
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
        text.contains("worst error against the exact constant-speed or eased position"),
        "{text}"
    );
    // the figure it prints is within the crowd's stated accuracy
    let line = text.lines().find(|l| l.contains("worst error")).unwrap();
    let pos: f64 = line
        .split(": position ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(pos < 2e-6, "{line}");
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

/// A CSV table read by a CSV parser (comment lines `#` skipped): the
/// header and the numbers.
fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let head = r.headers().unwrap().iter().map(str::to_owned).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

#[test]
fn awkward_channel_names_round_trip_through_a_csv_parser() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "names.json",
        r#"{"channels": {
            "hand, left": {"interpolation": "linear", "keys": [{"t": 0, "v": [0, 1]}, {"t": 1, "v": [2, 3]}]},
            "say \"hi\"": {"interpolation": "linear", "keys": [{"t": 0, "v": 5}, {"t": 1, "v": 7}]},
            "two\nlines": {"interpolation": "step", "keys": [{"t": 0, "v": 1}]}
        }}"#,
    );
    let text = run_ok(&["eval", &file, "--samples", "3", "--device", "cpu"]);
    let (head, rows) = parse_csv(&text);
    let mut want = vec![
        "t",
        "hand, left.x",
        "hand, left.y",
        "say \"hi\"",
        "two\nlines",
    ];
    want.sort();
    let mut got: Vec<&str> = head.iter().map(String::as_str).collect();
    got.sort();
    assert_eq!(got, want, "{text}");
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r.len() == head.len()));
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    assert_eq!(rows[1][col("say \"hi\"")], 6.0);
    assert_eq!(rows[2][col("hand, left.y")], 3.0);
    // the naive split the old writer invited would not even agree on widths
    assert_ne!(text.lines().next().unwrap().split(',').count(), head.len());
}

#[test]
fn arclength_and_sample_agree_between_gpu_and_cpu_with_every_flag() {
    let Some(_) = common::gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    // arclength: tables of true lengths on both, the GPU in f32
    let table = |device: &str, format: &str| {
        let out = dir.path().join(format!("arc-{device}.{format}"));
        run_ok(&[
            "arclength",
            "examples/walk.json",
            "--channel",
            "position",
            "--method",
            "quadrature",
            "--intervals",
            "200",
            "--device",
            device,
            "--format",
            format,
            "-o",
            out.to_str().unwrap(),
        ]);
        std::fs::read_to_string(out).unwrap()
    };
    let (hc, cpu) = parse_csv(&table("cpu", "csv"));
    let (hg, gpu) = parse_csv(&table("gpu", "csv"));
    assert_eq!(hc, ["t", "s", "S"]);
    assert_eq!((hc, cpu.len()), (hg, gpu.len()));
    assert_eq!(cpu.len(), 201);
    let length = cpu.last().unwrap()[2];
    let worst = cpu
        .iter()
        .zip(&gpu)
        .map(|(c, g)| (c[0] - g[0]).abs().max((c[2] - g[2]).abs()))
        .fold(0.0, f64::max);
    // f32 sums of 200 Gauss-Legendre arcs: a few ulps of the length
    assert!(worst < 2e-6 * length, "{worst:e} of {length}");
    // negative control: the adaptive table is a different table
    let (_, adaptive) = parse_csv(&run_ok(&[
        "arclength",
        "examples/walk.json",
        "--channel",
        "position",
    ]));
    assert_ne!(adaptive.len(), cpu.len());
    // JSON carries the same numbers and the lengths
    let doc: serde_json::Value = serde_json::from_str(&table("cpu", "json")).unwrap();
    assert_eq!(doc["rows"].as_array().unwrap().len(), 201);
    assert!((doc["length"].as_f64().unwrap() - length).abs() < 1e-12 * length);
    assert!(doc["reference_length"].as_f64().unwrap() >= length);

    // sample: positions and velocities, every flag
    let sample = |device: &str, table: &str, newton: &str| {
        parse_csv(&run_ok(&[
            "sample",
            "examples/walk.json",
            "--channel",
            "position",
            "--frames",
            "300",
            "--profile",
            "ease:0.2,0.8",
            "--table",
            table,
            "--newton",
            newton,
            "--derivative",
            "--device",
            device,
        ]))
    };
    let (hc, cpu) = sample("cpu", "512", "2");
    let (hg, gpu) = sample("gpu", "512", "2");
    assert_eq!(
        hc,
        [
            "frame",
            "tau",
            "position.x",
            "position.y",
            "position.z",
            "position.dx",
            "position.dy",
            "position.dz"
        ]
    );
    assert_eq!(hc, hg);
    let worst = |a: &[Vec<f64>], b: &[Vec<f64>], cols: std::ops::Range<usize>| {
        a.iter()
            .zip(b)
            .flat_map(|(x, y)| cols.clone().map(move |c| (x[c] - y[c]).abs()))
            .fold(0.0, f64::max)
    };
    // positions within the GPU sampler's f32 tolerance (extent ~ 7)
    assert!(
        worst(&cpu, &gpu, 2..5) < 5e-5,
        "{:e}",
        worst(&cpu, &gpu, 2..5)
    );
    // velocities (speed up to L σ' ~ 20) within the same relative margin
    assert!(
        worst(&cpu, &gpu, 5..8) < 5e-4,
        "{:e}",
        worst(&cpu, &gpu, 5..8)
    );
    // negative control: without Newton steps on a coarse table the CPU moves
    let (_, coarse) = sample("cpu", "4", "0");
    assert!(worst(&cpu, &coarse, 2..5) > 1e-3);
}

#[test]
fn every_subcommand_has_an_example_and_the_version_is_printed() {
    for c in [
        "eval",
        "arclength",
        "sample",
        "plot",
        "crowd",
        "info",
        "bench",
        "completions",
    ] {
        let help = run_ok(&[c, "--help"]);
        assert!(
            help.lines()
                .any(|l| l.trim_start().starts_with("inbetween ")),
            "{c}: {help}"
        );
    }
    let v = run_ok(&["--version"]);
    assert_eq!(v.trim(), format!("inbetween {}", env!("CARGO_PKG_VERSION")));
    let script = run_ok(&["completions", "bash"]);
    assert!(script.contains("arclength") && script.contains("--intervals"));
    // the shared flags are the same on every computing subcommand
    for c in ["eval", "arclength", "sample"] {
        let help = run_ok(&[c, "--help"]);
        for flag in ["--device", "--format", "--output"] {
            assert!(help.contains(flag), "{c} lacks {flag}");
        }
    }
    // the old spellings still parse
    fails_with(
        &[
            "arclength",
            "examples/walk.json",
            "--channel",
            "position",
            "--method",
            "uniform",
            "--samples",
            "0",
        ],
        2,
        "--intervals 0",
    );
}

#[test]
fn crowd_writes_its_picture_with_dash_o_and_the_old_flag() {
    let dir = tempfile::tempdir().unwrap();
    for flag in ["-o", "--plot"] {
        let svg = dir.path().join(format!("trails{flag}.svg"));
        run_ok(&[
            "crowd",
            "--agents",
            "500",
            "--frames",
            "2",
            "--paths",
            "20",
            "--device",
            "cpu",
            flag,
            svg.to_str().unwrap(),
        ]);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.starts_with("<svg") || text.starts_with("<?xml"),
            "{flag}"
        );
        assert!(
            text.contains("<path") || text.contains("<polyline"),
            "{flag}"
        );
    }
}

#[test]
fn npy_output_reads_back_as_the_csv_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let runs: [&[&str]; 4] = [
        &[
            "eval",
            "examples/walk.json",
            "--samples",
            "1000",
            "--derivative",
        ],
        &[
            "eval",
            "examples/skinned.gltf",
            "--animation",
            "wave",
            "--joints",
            "skin",
            "--samples",
            "50",
        ],
        &[
            "sample",
            "examples/walk.json",
            "--channel",
            "position",
            "--frames",
            "77",
            "--derivative",
        ],
        &[
            "arclength",
            "examples/walk.json",
            "--channel",
            "position",
            "--method",
            "uniform",
            "--intervals",
            "33",
        ],
    ];
    for args in runs {
        let mut with = args.to_vec();
        with.extend(["--device", "cpu"]);
        let text = run_ok(&with);
        let (head, _) = parse_csv(&text);
        // the cells as written, to parse each at its own width
        let rows: Vec<Vec<String>> = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes())
            .records()
            .map(|r| r.unwrap().iter().map(str::to_owned).collect())
            .collect();
        let path = dir.path().join("out.npy");
        let p = path.to_str().unwrap();
        with.extend(["--format", "npy", "-o", p]);
        run_ok(&with);
        let bytes = std::fs::read(&path).unwrap();
        let file = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(file.shape(), [rows.len() as u64], "{args:?}");
        let npyz::DType::Record(fields) = file.dtype() else {
            panic!("{args:?}: not a structured array")
        };
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, head, "{args:?}");
        let wide: Vec<bool> = fields.iter().map(|f| f.dtype.descr() == "'<f8'").collect();
        let row_size: usize = wide.iter().map(|&w| if w { 8 } else { 4 }).sum();
        let data = &bytes[bytes.len() - rows.len() * row_size..];
        for (i, want) in rows.iter().enumerate() {
            let mut at = i * row_size;
            for (c, (&w, x)) in wide.iter().zip(want).enumerate() {
                if w {
                    let v = f64::from_le_bytes(data[at..at + 8].try_into().unwrap());
                    at += 8;
                    assert_eq!(
                        v,
                        x.parse::<f64>().unwrap(),
                        "{args:?}: row {i}, {}",
                        head[c]
                    );
                } else {
                    let v = f32::from_le_bytes(data[at..at + 4].try_into().unwrap());
                    at += 4;
                    assert_eq!(
                        v,
                        x.parse::<f32>().unwrap(),
                        "{args:?}: row {i}, {}",
                        head[c]
                    );
                }
            }
        }
    }
}

#[test]
fn progress_is_drawn_on_a_terminal_only_and_never_with_quiet() {
    let bin_path = assert_cmd::cargo::cargo_bin("inbetween");
    let args = "crowd --agents 20000 --frames 120 --paths 50 --device cpu";
    // not a terminal (the test's pipe): nothing on stderr
    let out = bin().args(args.split(' ')).output().unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("frames"), "progress on a pipe: {err}");
    // on a terminal (script(1) gives the command one): the bar, unless --quiet
    let on_tty = |quiet: &str| {
        std::process::Command::new("script")
            .args([
                "-qec",
                &format!("{} {quiet} {args} > /dev/null", bin_path.display()),
                "/dev/null",
            ])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
    };
    match on_tty("") {
        Some(tty) => {
            assert!(tty.contains("/120 frames"), "no bar on a terminal: {tty:?}");
            let quiet = on_tty("--quiet").unwrap();
            assert!(!quiet.contains("frames"), "--quiet: {quiet:?}");
        }
        None => eprintln!("script(1) is not here: the terminal half of this test is skipped"),
    }
}

#[test]
fn plot_channel_repeats_and_picks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.svg");
    let o = out.to_str().unwrap();
    let legends = |args: &[&str]| {
        let mut a = vec!["plot", "examples/walk.json", "-o", o];
        a.extend_from_slice(args);
        run_ok(&a);
        std::fs::read_to_string(&out)
            .unwrap()
            .matches("class=\"legend\"")
            .count()
    };
    // a path is two panels (its speed under it), a value channel one
    assert_eq!(legends(&["--channel", "position"]), 2);
    assert_eq!(legends(&["--channel", "roughness"]), 1);
    assert_eq!(
        legends(&["--channel", "roughness", "--channel", "position"]),
        3
    );
    fails_with(
        &["plot", "examples/walk.json", "-o", o, "--channel", "nope"],
        2,
        "no channel 'nope'",
    );
}

#[test]
fn bench_writes_json_to_the_file_of_dash_o() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench.json");
    let text = run_ok(&[
        "bench",
        "--quick",
        "--format",
        "json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(text.is_empty(), "nothing on stdout with -o: {text}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert!(rows.len() > 10);
    assert!(doc["cpu"].as_str().is_some_and(|c| !c.is_empty()));
    // every row has its figures; the fast path names its SIMD variant
    for r in rows {
        assert!(r["per_second"].as_f64().is_some_and(|x| x > 0.0), "{r}");
    }
    assert!(rows.iter().any(|r| {
        let v = r["variant"].as_str().unwrap_or("");
        v.starts_with("cpu-fast")
            && ["AVX2", "SSE", "NEON", "scalar"]
                .iter()
                .any(|s| v.contains(s))
    }));
    fails_with(&["bench", "--format", "yaml"], 2, "yaml");
}

/// `--device auto` takes the CPU on a CPU-type adapter (lavapipe here),
/// saying why: its output is the CPU's bit for bit, the GPU's (`--device
/// gpu`, still run there) differs in f32's last digits. On a hardware
/// adapter `auto` is the GPU's.
#[test]
fn auto_takes_the_cpu_on_a_software_adapter() {
    let Some(g) = common::gpu() else {
        return;
    };
    let path = examples()
        .into_iter()
        .find(|p| p.ends_with("walk.json"))
        .expect("examples/walk.json");
    let path = path.to_str().unwrap();
    let eval = |device: &str| {
        let out = bin()
            .args(["eval", path, "--samples", "200", "--device", device])
            .output()
            .unwrap();
        assert!(out.status.success());
        (
            out.stdout,
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (auto, notice) = eval("auto");
    let (cpu, _) = eval("cpu");
    let (gpu, _) = eval("gpu");
    assert_ne!(cpu, gpu, "the GPU's f32 output differs from the CPU's");
    if g.is_cpu_adapter() {
        assert_eq!(
            auto,
            cpu,
            "auto is the CPU's output on {:?}",
            g.adapter_info()
        );
        assert!(
            notice.contains("CPU-type adapter") && notice.contains("--device gpu"),
            "{notice}"
        );
    } else {
        assert_eq!(auto, gpu, "auto is the GPU's output on a hardware adapter");
        assert!(!notice.contains("CPU-type adapter"), "{notice}");
    }
}

/// `bake --target blender` writes LINEAR keys only; a generic bake with
/// CUBICSPLINE keys says on stderr that Blender drops their tangents and
/// names the flag (a bake of LINEAR keys only does not).
#[test]
fn bake_says_which_target_blender_needs() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("t.glb");
    let bake = |file: &str, target: &str| {
        let out = bin()
            .args(["bake", file, "-o", o.to_str().unwrap(), "--target", target])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (report, notice) = bake("examples/turn.json", "generic");
    assert!(report.contains("CUBICSPLINE"), "{report}");
    assert!(
        notice.contains("Blender") && notice.contains("--target blender"),
        "{notice}"
    );
    let (report, notice) = bake("examples/turn.json", "blender");
    assert!(
        !report.contains("CUBICSPLINE") && report.contains("LINEAR"),
        "{report}"
    );
    assert!(!notice.contains("--target blender"), "{notice}");
    let (_, notice) = bake("examples/linear.json", "generic");
    assert!(!notice.contains("--target blender"), "{notice}");
    fails_with(
        &[
            "bake",
            "examples/turn.json",
            "-o",
            o.to_str().unwrap(),
            "--target",
            "maya",
        ],
        2,
        "generic",
    );
}
