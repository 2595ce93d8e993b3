//! Hostile input, round 4: crowd files and their outputs. Memory limits
//! that used to abort, references that used to hang or read without end,
//! numbers that used to be clamped or overflow silently, outputs under the
//! wrong name, and messages that named the wrong thing. Each case gives a
//! typed error (exit 2 at the command line, at its line and column) or
//! its documented output; nothing aborts, hangs or is left behind.

mod common;
use common::{bin, crowd_refusal, parse_crowd};
use inbetween::Error;
use std::path::Path;
use std::time::{Duration, Instant};

/// `{"interpolation": "linear", ...}`: 10 units along x in 1 s.
const P: &str = r#"{"interpolation":"linear","keys":[{"t":0,"v":[0,0]},{"t":1,"v":[10,0]}]}"#;

/// Runs the command (at most 20 s); returns (exit code, stdout, stderr).
fn run_in(dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let out = bin()
        .current_dir(dir)
        .args(args)
        .timeout(Duration::from_secs(20))
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Exit 2 with every needle on stderr, nothing on stdout, no panic.
fn refused_in(dir: &Path, args: &[&str], needles: &[&str]) {
    let (code, out, err) = run_in(dir, args);
    assert_eq!(code, Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks '{n}': {err}");
    }
    assert!(
        !err.contains("panicked") && out.is_empty(),
        "{args:?}: {err} {out}"
    );
}

fn partials(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".inbetween-partial"))
        .collect()
}

/// Under any address-space limit a crowd of 8.4 million emitted agents
/// either runs or fails with a typed error (exit 1), never an abort, and
/// leaves no partial output behind (at 800 MB its agents, packed again
/// every frame without a fallible allocation, aborted).
#[test]
fn no_memory_limit_aborts_a_crowd_or_leaves_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":1,"count":8388608,"duration":1}}]}}"#
    );
    std::fs::write(dir.path().join("f.json"), text).unwrap();
    let exe = assert_cmd::cargo::cargo_bin("inbetween");
    let mut failed = 0;
    for limit_kb in [400_000, 600_000, 800_000, 1_000_000, 1_200_000] {
        let out = std::process::Command::new("sh")
            .current_dir(dir.path())
            .arg("-c")
            .arg(format!(
                "ulimit -v {limit_kb}; exec '{}' crowd f.json --at 0 --device cpu --format npy -o m.npy",
                exe.display()
            ))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(
            matches!(code, Some(0 | 1)),
            "limit {limit_kb} KB: {:?} (a signal is an abort): {err}",
            out.status
        );
        if code == Some(1) {
            assert!(err.contains("out of memory"), "limit {limit_kb} KB: {err}");
            assert!(!dir.path().join("m.npy").exists(), "limit {limit_kb} KB");
            failed += 1;
        }
        assert!(
            partials(dir.path()).is_empty(),
            "limit {limit_kb} KB: {:?}",
            partials(dir.path())
        );
        let _ = std::fs::remove_file(dir.path().join("m.npy"));
    }
    assert!(failed > 0, "no limit was tight enough to test");
}

/// References are read only from regular files of a bounded length: a
/// named pipe (which blocked for ever) and /dev/zero (read until memory
/// ran out, with --allow-outside-folder) are refused at once, with the
/// flag or without.
#[cfg(unix)]
#[test]
fn references_open_only_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo.json");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let file_ref = r#"{"version":1,"paths":{"a":{"file":"fifo.json","channel":"position"}}}"#;
    let gltf_ref =
        r#"{"version":1,"paths":{"a":{"gltf":"fifo.json","animation":"walk","node":"root"}}}"#;
    let zero = r#"{"version":1,"paths":{"a":{"file":"/dev/zero","channel":"position"}}}"#;
    let zero_gltf =
        r#"{"version":1,"paths":{"a":{"gltf":"/dev/zero","animation":"walk","node":"root"}}}"#;
    for (name, text) in [
        ("f.json", file_ref),
        ("g.json", gltf_ref),
        ("z.json", zero),
        ("zg.json", zero_gltf),
    ] {
        std::fs::write(dir.path().join(name), text).unwrap();
        for flag in [None, Some("--allow-outside-folder")] {
            if flag.is_none() && name.starts_with('z') {
                continue; // (outside the folder: refused before it is opened)
            }
            let mut args = vec!["crowd", name, "--at", "0.5", "--device", "cpu"];
            args.extend(flag);
            let t = Instant::now();
            refused_in(dir.path(), &args, &[name, ":1:", "not a regular file"]);
            assert!(t.elapsed() < Duration::from_secs(5), "{args:?}");
        }
    }
}

/// The total of agents is checked before any is made: two emitters of
/// 2^26 + 1 and 2^26 agents (built for 16 s and 3.6 GB before) are refused
/// at the second, at once.
#[test]
fn the_agent_total_is_checked_before_building() {
    let text = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[
           {{"path":"a","seed":1,"count":67108865,"duration":1}},
           {{"path":"a","seed":1,"count":67108864,"duration":1}}]}}"#
    );
    let t = Instant::now();
    let (line, _, m) = crowd_refusal(&text);
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
    assert_eq!(line, 3, "{m}");
    assert!(m.contains("emitter 1") && m.contains("134217729"), "{m}");
    // at the limit it is allowed: counted, not built, here
    let under = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"agents":[{{"path":"a","duration":1}}],"emitters":[{{"path":"a","seed":1,"count":2,"duration":1}}]}}"#
    );
    assert_eq!(parse_crowd(&under).unwrap().crowd.agents().len(), 3);
}

/// A speed whose duration would be below the shortest (1e-6 s) is refused,
/// for an agent and for an emitter's draws, never clamped (a speed of 2e7
/// on 10 units ran as a duration of 1e-6 s: x = 3 at t = 3e-7 where the
/// speed asked gives 6).
#[test]
fn durations_from_speeds_are_refused_not_clamped() {
    let agent = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"agents":[{{"path":"a","speed":2e7,"loop":"loop"}}]}}"#
    );
    let (_, _, m) = crowd_refusal(&agent);
    assert!(
        m.contains("agent 0") && m.contains("shortest duration"),
        "{m}"
    );
    let drawn = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":3,"count":50,"speed":{{"uniform":[1e6,2e7]}}}}]}}"#
    );
    let (_, _, m) = crowd_refusal(&drawn);
    assert!(
        m.contains("emitter 0") && m.contains("shortest duration"),
        "{m}"
    );
    // a speed that gives 1e-6 s and more runs at that speed
    let ok =
        format!(r#"{{"version":1,"paths":{{"a":{P}}},"agents":[{{"path":"a","speed":1e7}}]}}"#);
    let cf = parse_crowd(&ok).unwrap();
    assert_eq!(cf.crowd.agents()[0].duration, 1e-6);
    // a zero-length path stays at its point whatever the speed
    let still = r#"{"version":1,"paths":{"a":{"interpolation":"linear","keys":[{"t":0,"v":[1,2]}]}},"agents":[{"path":"a","speed":3}]}"#;
    assert!(parse_crowd(still).is_ok());
    // the library's own rule says the same
    let lane = cf.crowd.paths().to_vec();
    assert!(inbetween::crowd::Crowd::duration_for_speed(&lane, 0, 2e7).is_err());
    assert_eq!(
        inbetween::crowd::Crowd::duration_for_speed(&lane, 0, 5.0).unwrap(),
        2.0
    );
}

/// Weights whose sum overflows f64 (all 1,000 agents went to the last
/// name) and a name twice in a mix (last wins, silently) are refused at
/// their place; a distribution's name twice too.
#[test]
fn mixes_refuse_overflowing_sums_and_duplicates() {
    let mix = |m: &str| {
        format!(
            r#"{{"version":1,"paths":{{"a":{P},"b":{P}}},"emitters":[{{"path":{m},"seed":1,"count":1000,"duration":1}}]}}"#
        )
    };
    let (_, _, m) = crowd_refusal(&mix(r#"{"a":1e308,"b":1e308}"#));
    assert!(m.contains("emitter 0") && m.contains("sum"), "{m}");
    let (_, _, m) = crowd_refusal(&mix(r#"{"a":1,"b":1,"a":0}"#));
    assert!(m.contains("'a' appears twice"), "{m}");
    let dist = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":1,"count":3,"duration":{{"uniform":[1,2],"uniform":[3,4]}}}}]}}"#
    );
    let (_, _, m) = crowd_refusal(&dist);
    assert!(m.contains("'uniform' appears twice"), "{m}");
    // large weights that sum within f64 draw in proportion (negative
    // control of the overflow: both names drawn)
    let cf = parse_crowd(&mix(r#"{"a":1e307,"b":1e307}"#)).unwrap();
    let on_a = cf.crowd.agents().iter().filter(|a| a.path == 0).count();
    assert!((400..600).contains(&on_a), "{on_a}");
    // the order a mix is written in does not change its draws
    let ab = parse_crowd(&mix(r#"{"a":1,"b":3}"#)).unwrap();
    let ba = parse_crowd(&mix(r#"{"b":3,"a":1}"#)).unwrap();
    assert_eq!(ab.crowd.agents(), ba.crowd.agents());
}

/// Every numeric bound of `schemas/crowd.schema.json` is one the parser
/// enforces, both ways: the bound itself (or a value just inside an
/// exclusive one) loads, one step past it is refused at its place; and
/// the schema has no bound this test does not try.
#[test]
fn the_schemas_bounds_are_the_parsers() {
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("schemas/crowd.schema.json").unwrap())
            .unwrap();
    let mut found = vec![];
    fn walk(v: &serde_json::Value, path: String, out: &mut Vec<(String, String, f64)>) {
        match v {
            serde_json::Value::Object(o) => {
                for k in ["minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"] {
                    if let Some(x) = o.get(k).and_then(|x| x.as_f64()) {
                        out.push((path.clone(), k.to_owned(), x));
                    }
                }
                for (k, x) in o {
                    walk(x, format!("{path}/{k}"), out);
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    walk(x, format!("{path}/{i}"), out);
                }
            }
            _ => {}
        }
    }
    walk(&schema, String::new(), &mut found);
    let top = |field: &str, x: &str| format!(r#"{{"version":1,{field}:{x},"paths":{{"a":{P}}}}}"#);
    let agent = |field: &str, x: &str| {
        format!(r#"{{"version":1,"paths":{{"a":{P}}},"agents":[{{"path":"a",{field}:{x}}}]}}"#)
    };
    let emitter = |fields: &str| {
        format!(
            r#"{{"version":1,"paths":{{"a":{P},"b":{P}}},"emitters":[{{"path":"a","duration":1,{fields}}}]}}"#
        )
    };
    let character = |fields: &str| {
        format!(
            r#"{{"version":1,"paths":{{"a":{P}}},"characters":{{"w":{{"gltf":"walker.gltf",{fields}}}}}}}"#
        )
    };
    // (schema path, keyword, a file at the bound, a file past it)
    let cases: Vec<(&str, &str, String, String)> = vec![
        (
            "/$defs/character/properties/skin",
            "minimum",
            character(r#""skin":0"#),
            character(r#""skin":-1"#),
        ),
        (
            "/$defs/character/properties/stride",
            "exclusiveMinimum",
            character(r#""stride":1e-30"#),
            character(r#""stride":0"#),
        ),
        (
            "/$defs/character/properties/gait_speed",
            "exclusiveMinimum",
            character(r#""gait_speed":1e-30"#),
            character(r#""gait_speed":0"#),
        ),
        (
            "/$defs/character/properties/scale",
            "minimum",
            character(r#""scale":1e-9"#),
            character(r#""scale":9.99e-10"#),
        ),
        (
            "/$defs/character/properties/scale",
            "maximum",
            character(r#""scale":1e9"#),
            character(r#""scale":1.0001e9"#),
        ),
        (
            "/properties/table/oneOf/0",
            "minimum",
            top(r#""table""#, "1"),
            top(r#""table""#, "0"),
        ),
        (
            // (a table of K intervals is a grid of K + 1 samples: 2^20 at most)
            "/properties/table/oneOf/0",
            "maximum",
            top(r#""table""#, "1048575"),
            top(r#""table""#, "1048576"),
        ),
        (
            "/properties/table/oneOf/2/properties/tolerance",
            "exclusiveMinimum",
            top(r#""table""#, r#"{"tolerance":1e-300}"#),
            top(r#""table""#, r#"{"tolerance":0}"#),
        ),
        (
            "/properties/table/oneOf/2/properties/min",
            "minimum",
            top(r#""table""#, r#"{"min":1}"#),
            top(r#""table""#, r#"{"min":0}"#),
        ),
        (
            "/properties/table/oneOf/2/properties/cap",
            "minimum",
            top(r#""table""#, r#"{"min":1,"cap":1}"#),
            top(r#""table""#, r#"{"min":1,"cap":0}"#),
        ),
        (
            "/properties/table/oneOf/2/properties/cap",
            "maximum",
            top(r#""table""#, r#"{"cap":1048575}"#),
            top(r#""table""#, r#"{"cap":1048576}"#),
        ),
        (
            "/properties/newton",
            "minimum",
            top(r#""newton""#, "0"),
            top(r#""newton""#, "-1"),
        ),
        (
            "/properties/newton",
            "maximum",
            top(r#""newton""#, "255"),
            top(r#""newton""#, "256"),
        ),
        (
            "/$defs/name_or_mix/oneOf/1/additionalProperties",
            "minimum",
            emitter(r#""seed":1,"count":4,"profile":{"constant":0,"ease-sine":1}"#),
            emitter(r#""seed":1,"count":4,"profile":{"constant":-1e-300,"ease-sine":1}"#),
        ),
        (
            "/$defs/agent/properties/duration",
            "minimum",
            agent(r#""duration""#, "1e-6"),
            agent(r#""duration""#, "9.9e-7"),
        ),
        (
            "/$defs/agent/properties/speed",
            "exclusiveMinimum",
            agent(r#""speed""#, "1e-3"),
            agent(r#""speed""#, "0"),
        ),
        (
            "/$defs/emitter/properties/seed",
            "minimum",
            emitter(r#""seed":0,"count":1"#),
            emitter(r#""seed":-1,"count":1"#),
        ),
        (
            "/$defs/emitter/properties/count",
            "minimum",
            emitter(r#""seed":1,"count":0"#),
            emitter(r#""seed":1,"count":-1"#),
        ),
        (
            "/$defs/emitter/properties/rate",
            "exclusiveMinimum",
            emitter(r#""seed":1,"rate":1e-3,"from":0,"until":1"#),
            emitter(r#""seed":1,"rate":0,"from":0,"until":1"#),
        ),
    ];
    for (path, key, at, past) in &cases {
        assert!(
            found.iter().any(|(p, k, _)| p == path && k == key),
            "the schema has no {key} at {path}"
        );
        if let Err(e) = parse_crowd(at) {
            panic!("{path} {key}: the bound itself is refused: {e}\n{at}");
        }
        match parse_crowd(past) {
            Err(Error::File { line, column, .. }) => assert!(line >= 1 && column >= 1, "{path}"),
            other => panic!(
                "{path} {key}: past the bound: {:?}\n{past}",
                other.map(|c| c.paths)
            ),
        }
    }
    for (p, k, _) in &found {
        assert!(
            cases.iter().any(|(path, key, _, _)| path == p && key == k),
            "the schema's {k} at {p} is not tried here"
        );
    }
}

/// The crowd table's own column names (frame, t, agent, position.*,
/// heading.*, alive) are reserved: an attribute named `alive` took the
/// column and the real flag became `alive#2`.
#[test]
fn attributes_cannot_take_the_tables_own_columns() {
    let with = |name: &str| {
        format!(
            r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":1,"count":2,"duration":1,"particles":true,
               "attributes":{{"{name}":{{"interpolation":"linear","keys":[{{"t":0,"v":1}},{{"t":1,"v":0}}]}}}}}}]}}"#
        )
    };
    for name in ["alive", "frame", "t", "agent", "position", "heading.x"] {
        let (line, _, m) = crowd_refusal(&with(name));
        assert!(
            line == 2 && m.contains(&format!("attribute '{name}'")),
            "{name}: {m}"
        );
    }
    assert!(parse_crowd(&with("alive_time")).is_ok() && parse_crowd(&with("size")).is_ok());
}

/// An attribute past f32 is refused when the file is read, naming the
/// attribute (the table named the path) at its key's line and column.
#[test]
fn an_attribute_past_f32_names_itself() {
    let text = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":1,"count":2,"duration":1,"particles":true,
           "attributes":{{"size":{{"interpolation":"linear","keys":[{{"t":0,"v":1}},
           {{"t":1,"v":1e39}}]}}}}}}]}}"#
    );
    let (line, _, m) = crowd_refusal(&text);
    assert_eq!(line, 3, "{m}");
    assert!(m.contains("attribute 'size'") && m.contains("key 1"), "{m}");
}

/// A top-level array was read as the fields in order ("expected an array
/// of length 3"); it is refused as what it is.
#[test]
fn a_crowd_file_is_an_object() {
    for text in ["[1,2]", " [1, [0,1,0]]", "3", "\"x\""] {
        let (line, column, m) = crowd_refusal(text);
        assert!(m.contains("a crowd file is a JSON object"), "{text}: {m}");
        assert_eq!(line, 1, "{text}");
        assert!(column <= 2, "{text}");
    }
}

/// `--frames 0` is refused (it wrote one frame); a USD name this build
/// cannot write (.usdc, .usdz) is refused (it wrote CSV under it); a
/// `--format` that the output's name contradicts is refused (it was
/// ignored); a table's name picks its format.
#[test]
fn outputs_are_what_their_names_say() {
    let dir = tempfile::tempdir().unwrap();
    let crowd = std::fs::canonicalize("examples/crowd.json").unwrap();
    let c = crowd.to_str().unwrap();
    let cpu = ["--device", "cpu"];
    let with = |more: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = vec!["crowd".into(), c.into()];
        a.extend(cpu.iter().map(|s| s.to_string()));
        a.extend(more.iter().map(|s| s.to_string()));
        a
    };
    let refuse = |more: &[&str], needles: &[&str]| {
        let a = with(more);
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        refused_in(dir.path(), &a, needles);
    };
    refuse(&["--frames", "0"], &["--frames 0"]);
    refuse(&["--frames", "0", "-o", "t.svg"], &["--frames 0"]);
    refused_in(dir.path(), &["crowd", "--frames", "0"], &["--frames 0"]);
    refuse(&["--frames", "2", "-o", "x.usdc"], &["x.usdc", ".usda"]);
    refuse(&["--frames", "2", "-o", "x.usdz"], &["x.usdz"]);
    refuse(
        &["--frames", "2", "--format", "npy", "-o", "x.usda"],
        &["--format npy", "x.usda"],
    );
    refuse(
        &["--frames", "2", "--format", "json", "-o", "x.svg"],
        &["--format json", "x.svg"],
    );
    refuse(
        &["--frames", "2", "--format", "csv", "-o", "x.npy"],
        &["--format csv", "x.npy"],
    );
    refuse(
        &["--frames", "2", "--format", "npy", "--render", "x.gif"],
        &["--format npy", "--render"],
    );
    for name in ["x.usdc", "x.usdz", "x.usda", "x.svg", "x.npy", "x.gif"] {
        assert!(!dir.path().join(name).exists(), "{name} written");
    }
    assert!(partials(dir.path()).is_empty());
    // the name picks the table's format; --format that agrees is fine
    for (name, format, magic) in [
        ("t.json", None, &b"{"[..]),
        ("t.npy", Some("npy"), &b"\x93NUMPY"[..]),
        ("t.csv", None, &b"frame,"[..]),
    ] {
        let mut more = vec!["--frames", "2", "-o", name];
        if let Some(f) = format {
            more.extend(["--format", f]);
        }
        let a = with(&more);
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        let (code, _, err) = run_in(dir.path(), &a);
        assert_eq!(code, Some(0), "{err}");
        let bytes = std::fs::read(dir.path().join(name)).unwrap();
        assert!(bytes.starts_with(magic), "{name}");
    }
}

/// Trails of a crowd far from the origin (a one-key path at 1e16) are
/// drawn, not written as `NaN` coordinates.
#[test]
fn trails_far_away_have_no_nan() {
    let dir = tempfile::tempdir().unwrap();
    for at in ["1e16", "1e12", "-3e20"] {
        let text = format!(
            r#"{{"version":1,"paths":{{"a":{{"interpolation":"linear","keys":[{{"t":0,"v":[{at},{at}]}}]}}}},"agents":[{{"path":"a","duration":1}}]}}"#
        );
        std::fs::write(dir.path().join("far.json"), text).unwrap();
        let (code, _, err) = run_in(
            dir.path(),
            &["crowd", "far.json", "--frames", "3", "-o", "t.svg"],
        );
        assert_eq!(code, Some(0), "{err}");
        let svg = std::fs::read_to_string(dir.path().join("t.svg")).unwrap();
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{at}");
        assert!(svg.contains("<circle"), "{at}");
    }
}

/// The USD writer gathers its time samples beside the layer, as every
/// output's partial file is: with `TMPDIR` gone it still writes (it
/// failed, naming neither the target nor the folder).
#[test]
fn the_usd_writer_spills_beside_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let crowd = std::fs::canonicalize("examples/crowd.json").unwrap();
    let out = bin()
        .current_dir(dir.path())
        .env("TMPDIR", dir.path().join("gone"))
        .args([
            "crowd",
            crowd.to_str().unwrap(),
            "--frames",
            "3",
            "--device",
            "cpu",
            "-o",
            "c.usda",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let layer = std::fs::read_to_string(dir.path().join("c.usda")).unwrap();
    assert!(layer.starts_with("#usda 1.0") && layer.contains("positions.timeSamples"));
    assert!(partials(dir.path()).is_empty());
}

/// `bake --rate` whose keys play over `--max-error` says so on stderr (it
/// reported the error quietly, exit 0); within it, nothing is said.
#[test]
fn a_rate_over_the_allowed_error_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let turn = std::fs::canonicalize("examples/turn.json").unwrap();
    let t = turn.to_str().unwrap();
    for target in ["generic", "blender"] {
        let (code, _, err) = run_in(
            dir.path(),
            &["bake", t, "--rate", "2", "--target", target, "-o", "a.glb"],
        );
        assert_eq!(code, Some(0), "{err}");
        assert!(
            err.contains("warning") && err.contains("over --max-error 1e-4"),
            "{target}: {err}"
        );
        let (code, _, err) = run_in(
            dir.path(),
            &[
                "bake",
                t,
                "--rate",
                "2",
                "--max-error",
                "1",
                "--target",
                target,
                "-o",
                "b.glb",
            ],
        );
        assert_eq!(code, Some(0), "{err}");
        assert!(!err.contains("warning"), "{target}: {err}");
    }
}

/// `-q` quiets the notices (what was chosen for the user), not the
/// warnings about the output: bake's Blender note goes, the `--rate`
/// warning stays; without `-q` both are printed.
#[test]
fn quiet_quiets_notices_not_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let turn = std::fs::canonicalize("examples/turn.json").unwrap();
    let t = turn.to_str().unwrap();
    let (code, _, err) = run_in(dir.path(), &["-q", "bake", t, "--rate", "2", "-o", "a.glb"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning") && !err.contains("note: Blender"),
        "{err}"
    );
    let (_, _, err) = run_in(dir.path(), &["bake", t, "--rate", "2", "-o", "b.glb"]);
    assert!(
        err.contains("warning") && err.contains("note: Blender"),
        "{err}"
    );
}

/// `-q` quiets the notice that a CPU-type adapter is passed over for the
/// CPU (printed by every command on lavapipe); without it, it is printed.
#[test]
fn quiet_quiets_the_adapter_notice() {
    let Some(g) = common::gpu() else { return };
    if !g.is_cpu_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let crowd = std::fs::canonicalize("examples/crowd.json").unwrap();
    let c = crowd.to_str().unwrap();
    let (code, _, err) = run_in(dir.path(), &["-q", "crowd", c, "--at", "0"]);
    assert_eq!(code, Some(0));
    assert!(err.is_empty(), "{err}");
    let (_, _, err) = run_in(dir.path(), &["crowd", c, "--at", "0"]);
    assert!(err.contains("CPU-type adapter"), "{err}");
}

/// A global-polynomial attribute runs on the CPU; the GPU's refusal is at
/// the attribute's line and column (it named neither).
#[test]
fn a_polynomial_attribute_on_the_gpu_is_refused_at_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"{{"version":1,"paths":{{"a":{P}}},"emitters":[{{"path":"a","seed":1,"count":3,"duration":1,"particles":true,
           "attributes":{{"size":{{"interpolation":"polynomial","keys":[{{"t":0,"v":1}},{{"t":0.5,"v":3}},{{"t":1,"v":1}}]}}}}}}]}}"#
    );
    std::fs::write(dir.path().join("p.json"), &text).unwrap();
    let (code, out, err) = run_in(
        dir.path(),
        &["crowd", "p.json", "--at", "0.25", "--device", "cpu"],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.lines().count() == 4, "{out}");
    if common::gpu().is_some() {
        refused_in(
            dir.path(),
            &["crowd", "p.json", "--at", "0.25", "--device", "gpu"],
            &["p.json:2:", "emitter 0", "attribute 'size'", "--device cpu"],
        );
    }
}

/// `"table": "auto"` (or an object of its rule) chooses each path's count;
/// anything else that is not a count is refused at the table's place.
#[test]
fn auto_tables_in_files_and_what_is_refused() {
    use inbetween::arclen::{AutoTable, TableSize};
    // a straight path and a path that nearly stops between its keys
    let bend = r#"{"interpolation":"hermite","keys":[{"t":0,"v":[0,0],"out":[6,0]},{"t":1,"v":[1,0],"in":[-5,0.2],"out":[-5,0.2]},{"t":2,"v":[2,1],"in":[6,6]}]}"#;
    let file = |table: &str| {
        format!(
            "{{\"version\":1,\n \"table\": {table},\n \"paths\":{{\"a\":{P},\"b\":{bend}}},\"agents\":[{{\"path\":\"a\",\"duration\":1}},{{\"path\":\"b\",\"duration\":1}}]}}"
        )
    };
    let cf = parse_crowd(&file(r#""auto""#)).unwrap();
    let c = &cf.crowd;
    assert_eq!(c.table(), TableSize::Auto(AutoTable::default()));
    let k = c.table_intervals();
    assert_eq!(k[0], 8, "a straight line takes the fewest");
    assert!(k[1] > k[0], "{k:?}");
    assert_eq!(c.auto_choices().len(), 2);
    let tight = parse_crowd(&file(r#"{"tolerance":1e-9,"cap":1024}"#)).unwrap();
    assert!(tight.crowd.table_intervals()[1] > k[1]);
    // fixed tables are unchanged: one count for every path
    let fixed = parse_crowd(&file("64")).unwrap();
    assert_eq!(fixed.crowd.table_intervals(), [64, 64]);
    assert!(fixed.crowd.auto_choices().is_empty());
    for bad in [
        r#""automatic""#,
        "true",
        "-3",
        "2.5",
        r#"{"tolerance":-1}"#,
        r#"{"tolerance":"small"}"#,
        r#"{"min":64,"cap":32}"#,
        r#"{"cap":2000000}"#,
        r#"{"step":2}"#,
    ] {
        let (line, column, m) = crowd_refusal(&file(bad));
        // at the value (serde's own errors inside an object, at their key)
        assert!(line == 2 && column >= 11, "{bad}: {line}:{column} {m}");
        assert!(m.contains("table"), "{bad}: {m}");
    }
}

/// `crowd FILE --verbose` names each path's table: chosen per path with
/// `"table": "auto"`, and the measured error with it.
#[test]
fn crowd_verbose_reports_each_paths_table() {
    let dir = tempfile::tempdir().unwrap();
    let bend = r#"{"interpolation":"catmull-rom","keys":[{"t":0,"v":[0,0]},{"t":1,"v":[1,0]},{"t":1.2,"v":[1.1,0.05]},{"t":3,"v":[0,2]}]}"#;
    let file = dir.path().join("c.json");
    for (table, auto) in [(r#""auto""#, true), ("32", false)] {
        std::fs::write(
            &file,
            format!(
                r#"{{"version":1,"table":{table},"paths":{{"line":{P},"bend":{bend}}},"agents":[{{"path":"line","duration":1}},{{"path":"bend","duration":2}}]}}"#
            ),
        )
        .unwrap();
        let out = bin()
            .args(["crowd", file.to_str().unwrap(), "--at", "0.5", "--verbose"])
            .args(["--device", "cpu"])
            .output()
            .unwrap();
        assert!(out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("path 0 'line': "), "{err}");
        assert!(err.contains("path 1 'bend': "), "{err}");
        assert_eq!(err.contains("measured error"), auto, "{err}");
        assert_eq!(err.contains("chosen per path"), auto, "{err}");
        if !auto {
            assert!(err.contains("'line': 32 intervals"), "{err}");
        }
        // and the table still goes to standard output
        assert!(String::from_utf8_lossy(&out.stdout).starts_with("frame,"));
    }
}
