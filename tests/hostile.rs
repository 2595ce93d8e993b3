//! Hostile and careless input: sizes that cannot be honoured, numbers that
//! cannot be represented, outputs that must not be lost or misplaced.
//! Every case is refused with a typed error (exit 2 at the command line,
//! naming the flag, key or position), streamed, or written where it
//! belongs; nothing aborts or panics.

mod common;
use common::{bin, still_channel};
use inbetween::arclen::{self, Adaptive, ArcTable};
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::{Batch, Error, Extrapolation, Interpolation, Key, Profile, Query, Track, json};
use std::path::Path;

/// Runs the command; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Exit 2, every needle in stderr, no panic, nothing on stdout.
fn refused(args: &[&str], needles: &[&str]) {
    let (code, out, err) = run(args);
    assert_eq!(code, Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks '{n}': {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.is_empty(), "{args:?}: stdout on error: {out}");
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

const WALK: &str = "examples/walk.json";

/// `"c0": {...}`, ... : `n` linear channels from 0 to their index.
fn linear_channels(n: usize) -> Vec<String> {
    (0..n)
        .map(|i| {
            format!(
                r#""c{i}": {{"interpolation": "linear", "keys": [{{"t": 0, "v": 0}}, {{"t": 1, "v": {i}}}]}}"#
            )
        })
        .collect()
}

#[test]
fn counts_past_their_limits_are_refused_with_flag_and_limit() {
    refused(
        &["eval", WALK, "--samples", "10000000000"],
        &["--samples", "limit of 1000000000"],
    );
    // the count of A:B:STEP overflows every integer type
    refused(
        &["eval", WALK, "--times", "0:1e12:1e-9"],
        &["--times", "1e21", "limit"],
    );
    refused(
        &[
            "sample",
            WALK,
            "--channel",
            "position",
            "--frames",
            "10000000000",
        ],
        &["--frames", "limit"],
    );
    refused(
        &[
            "arclength",
            WALK,
            "--channel",
            "position",
            "--method",
            "uniform",
            "--samples",
            "1000000000",
        ],
        &["--intervals", "limit of 10000000", "GB of memory"],
    );
    refused(
        &["crowd", "--agents", "1000000000"],
        &["--agents", "limit", "GB of memory"],
    );
    refused(
        &["crowd", "--agents", "18446744073709551615"],
        &["--agents", "limit"],
    );
    refused(
        &["crowd", "--agents", "10", "--frames", "1000000000"],
        &["--frames", "limit"],
    );
    // 200 channels would be a picture of 200 panels: the first 8 are
    // drawn, and the notice says how to pick
    let dir = tempfile::tempdir().unwrap();
    let chans = linear_channels(200);
    let many = write(
        dir.path(),
        "many.json",
        &format!(r#"{{"channels": {{{}}}}}"#, chans.join(",")),
    );
    let svg = dir.path().join("p.svg");
    let (code, _, err) = run(&["plot", &many, "-o", svg.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("200 channels; drawing the first 8") && err.contains("--channel NAME"),
        "{err}"
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches("class=\"key\"").count(), 8 * 2);
}

#[test]
fn host_allocations_fail_as_errors() {
    let e = inbetween::error::try_vec::<[f32; 4]>(usize::MAX / 4, "test").unwrap_err();
    assert!(matches!(e, Error::HostMemory { .. }), "{e:?}");
    assert!(!e.is_input_error());
}

#[test]
fn long_bakes_stream_in_chunks_and_match_the_reference() {
    // four channels: 131,072 rows per chunk, so 300,001 rows are three
    // chunks; every row is checked against the f64 reference in f32
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "four.json",
        r#"{"channels": {
          "a": {"interpolation": "catmull-rom", "keys": [{"t": 0, "v": [0,0,0]}, {"t": 1, "v": [1,2,3]}, {"t": 2, "v": [3,1,0]}]},
          "b": {"interpolation": "linear", "keys": [{"t": 0, "v": 0}, {"t": 2, "v": 1}]},
          "c": {"interpolation": "hermite", "keys": [{"t": 0, "v": 1, "out": 2}, {"t": 2, "v": 0, "in": -1}]},
          "d": {"interpolation": "kochanek-bartels", "keys": [{"t": 0, "v": [0,0]}, {"t": 1, "v": [1,1]}, {"t": 2, "v": [0,2]}]}}}"#,
    );
    let out = dir.path().join("bake.csv");
    let n = 300_001;
    let (code, _, err) = run(&[
        "eval",
        &f,
        "--samples",
        &n.to_string(),
        "--device",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let doc = json::load(Path::new(&f)).unwrap();
    let tracks: Vec<&Track> = doc.clip.channels().collect();
    let text = std::fs::read_to_string(&out).unwrap();
    let mut rows = 0;
    for (k, line) in text.lines().skip(1).enumerate() {
        let cells: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let t = if k + 1 == n {
            2.0
        } else {
            2.0 * k as f64 / (n - 1) as f64
        };
        assert_eq!(cells[0], t, "row {k}");
        let mut c = 1;
        for tr in &tracks {
            let v = tr.eval_full(t).value.as_vec4();
            for i in 0..tr.dim() {
                assert_eq!(cells[c] as f32, v[i], "row {k}, {}", tr.name());
                c += 1;
            }
        }
        rows += 1;
    }
    assert_eq!(rows, n);
}

#[test]
fn arc_length_options_are_validated_and_the_cap_is_spread() {
    for eps in ["0", "-1", "NaN", "inf", "1e-400"] {
        refused(
            &[
                "arclength",
                WALK,
                "--channel",
                "position",
                &format!("--epsilon={eps}"),
            ],
            &["--epsilon", "finite number > 0"],
        );
    }
    refused(
        &["arclength", WALK, "--channel", "position", "--accuracy=0"],
        &["--accuracy"],
    );
    refused(
        &[
            "arclength",
            WALK,
            "--channel",
            "position",
            "--method",
            "uniform",
            "--intervals",
            "0",
        ],
        &["--intervals 0"],
    );
    // an epsilon no table can meet: the cap is spent over the whole track,
    // so the length is still far better than the default epsilon's, and
    // the report says the test was not met
    let doc = json::load(Path::new(WALK)).unwrap();
    let t = doc.clip.channel("position").unwrap();
    let exact = arclen::length(t, 1e-12);
    let (tab, report) = ArcTable::adaptive_report(t, Adaptive::new(1e-300));
    assert!(report.capped);
    assert!(report.worst_excess > 0.0);
    assert!(tab.len() <= report.cap + 1);
    assert!(
        (tab.length() - exact).abs() < 1e-8 * exact,
        "{} vs {exact}",
        tab.length()
    );
    let (tab, report) = ArcTable::adaptive_report(t, Adaptive::new(1e-6));
    assert!(!report.capped);
    assert!((tab.length() - exact).abs() < 1e-5 * exact);
    // the warning at the command line
    let (code, _, err) = run(&[
        "arclength",
        WALK,
        "--channel",
        "position",
        "--epsilon=1e-300",
    ]);
    assert_eq!(code, Some(0));
    assert!(err.contains("was not reached"), "{err}");
}

fn far_track(extrapolation: Extrapolation) -> Track {
    Track::from_pairs(
        "far",
        &[(0.0, 1.0), (1.0, 3.0), (2.0, 2.0)],
        Interpolation::CatmullRom,
    )
    .unwrap()
    .with_extrapolation(extrapolation)
}

#[test]
fn times_far_outside_the_keys_clamp_exactly_or_are_refused() {
    let clamp = far_track(Extrapolation::Clamp);
    let lin = far_track(Extrapolation::Linear);
    let b = Batch::from_tracks([&clamp, &lin]).unwrap();
    // a clamped track holds its ends at any finite time
    for t in [1e39, -1e39, 1e300, f64::MAX] {
        let q = b.pack_queries(&[Query { track: 0, t }]).unwrap();
        assert!(q[0].t_hi.is_finite() && q[0].t_lo.is_finite(), "{t}");
        let s = inbetween::cpu::eval::queries(&b, &[Query { track: 0, t }], false).unwrap();
        let want = clamp.eval_full(t).value.as_vec4().to_array();
        assert_eq!(s.values[0], want, "{t}");
    }
    // a linear extrapolation that f32 cannot follow is refused
    let e = b.pack_queries(&[Query { track: 1, t: 1e39 }]).unwrap_err();
    assert!(matches!(e, Error::OutOfRange { .. }), "{e:?}");
    // on the GPU, the same answers as the CPU
    if let Some(g) = common::gpu() {
        let up = g.upload(&b).unwrap();
        let qs = [Query { track: 0, t: 1e39 }, Query { track: 0, t: -1e39 }];
        let s = g.read(&g.queries(&up, &qs, false).unwrap()).unwrap();
        assert_eq!(s.values[0][0], 2.0);
        assert_eq!(s.values[1][0], 1.0);
        // negative control: the packed times were not silently infinite
        assert!(
            b.pack_queries(&qs)
                .unwrap()
                .iter()
                .all(|q| q.t_hi.abs() < 4.0)
        );
        assert!(
            g.queries(&up, &[Query { track: 1, t: 1e39 }], false)
                .is_err()
        );
    }
    // the command: last key on the CPU and the GPU alike
    for device in ["cpu", "gpu"] {
        let (code, out, err) = run(&["eval", WALK, "--at", "1e39", "--device", device]);
        if code != Some(0) && device == "gpu" && err.contains("no GPU") {
            continue;
        }
        assert_eq!(code, Some(0), "{err}");
        let row: Vec<&str> = out.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(&row[1..], ["5", "-2", "1", "0.8"], "{device}");
    }
}

#[test]
fn values_past_f32_are_errors_at_the_key_on_both_paths() {
    let dir = tempfile::tempdir().unwrap();
    let lin = write(
        dir.path(),
        "lin.json",
        "{\"channels\": {\"a\": {\"interpolation\": \"linear\",\n \"keys\": [{\"t\": 0, \"v\": 0},\n {\"t\": 1, \"v\": 1e300}]}}}",
    );
    let kb = write(
        dir.path(),
        "kb.json",
        "{\"channels\": {\"b\": {\"interpolation\": \"kochanek-bartels\", \"keys\": [\n{\"t\": 0, \"v\": 0},\n{\"t\": 1, \"v\": 1},\n{\"t\": 2, \"v\": 3, \"bias\": 1e300},\n{\"t\": 3, \"v\": 0}]}}}",
    );
    for device in ["cpu", "gpu", "auto"] {
        for format in ["csv", "json"] {
            refused(
                &[
                    "eval",
                    &lin,
                    "--samples",
                    "3",
                    "--device",
                    device,
                    "--format",
                    format,
                ],
                &["lin.json:3:2", "channel 'a', key 1", "1e300"],
            );
            refused(
                &[
                    "eval",
                    &kb,
                    "--samples",
                    "3",
                    "--device",
                    device,
                    "--format",
                    format,
                ],
                &["kb.json:4:1", "channel 'b', key 2"],
            );
        }
    }
    // a value that overflows between the keys (linear extrapolation far
    // out) is an error naming the channel and time, never `inf` in JSON
    let ext = write(
        dir.path(),
        "ext.json",
        r#"{"channels": {"e": {"interpolation": "linear", "extrapolation": "linear",
            "keys": [{"t": 0, "v": 0}, {"t": 1, "v": 1e30}]}}}"#,
    );
    refused(
        &[
            "eval", &ext, "--at", "1e20", "--device", "cpu", "--format", "json",
        ],
        &["channel 'e'", "overflows f32"],
    );
    // negative control: the same file at a time that fits is valid JSON
    let (code, out, _) = run(&[
        "eval", &ext, "--at", "2", "--device", "cpu", "--format", "json",
    ]);
    assert_eq!(code, Some(0));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["rows"][0][1].as_f64().unwrap() as f32, 2e30f32);
}

#[test]
fn overflowing_tangents_name_the_key_whose_parameters_overflow() {
    // key 2's bias makes both of its tangents overflow f64; its incoming
    // tangent (the end of segment 1) is the first met
    let keys: Vec<Key> = [0.0, 1e300, 3.0, -1e300, 0.5]
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let k = Key::new(i as f64, v);
            if i == 2 {
                k.with_tcb(0.0, 0.0, 1e300)
            } else {
                k
            }
        })
        .collect();
    let e = Track::new("kb", keys, Interpolation::KochanekBartels).unwrap_err();
    match &e {
        Error::NonFinite { at, .. } => assert_eq!(at.key, Some(2), "{e}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn json_numbers_are_read_exactly() {
    let mut r = common::rng(99);
    use rand::Rng;
    let mut t = 0.0f64;
    let mut keys = vec![];
    let mut times = vec![];
    for i in 0..2000 {
        t += r.random_range(1e-3..10.0) * 10f64.powi(r.random_range(0..12));
        times.push(t);
        keys.push(format!(r#"{{"t": {t}, "v": {i}}}"#));
    }
    let src = format!(
        r#"{{"channels": {{"s": {{"interpolation": "step", "keys": [{}]}}}}}}"#,
        keys.join(",")
    );
    let doc = json::parse("keys.json", &src).unwrap();
    let s = doc.clip.channel("s").unwrap();
    for (i, (k, &t)) in s.keys().iter().zip(&times).enumerate() {
        assert_eq!(k.t.to_bits(), t.to_bits(), "key {i}");
        // a step key queried at its own time gives that key
        assert_eq!(s.eval_full(t).value.x, i as f64, "key {i}");
    }
    let doc = json::parse(
        "k.json",
        r#"{"channels": {"s": {"interpolation": "step", "keys": [{"t": 0, "v": 0}, {"t": 1000000000000000.25, "v": 1}]}}}"#,
    )
    .unwrap();
    assert_eq!(doc.clip.channel("s").unwrap().keys()[1].t, 1e15 + 0.25);
}

fn crowd_with(agent: Agent) -> inbetween::Result<Crowd> {
    let path = Track::from_pairs(
        "p",
        &[(0.0, glam::DVec2::ZERO), (1.0, glam::DVec2::new(3.0, 4.0))],
        Interpolation::Linear,
    )
    .unwrap();
    Crowd::new(vec![path], vec![Profile::Constant], vec![agent])
}

#[test]
fn crowds_refuse_what_f32_cannot_follow_on_both_paths() {
    let ok = Agent {
        path: 0,
        profile: 0,
        start: 0.0,
        duration: 2.0,
        offset: 0.0,
        loop_mode: LoopMode::Loop,
    };
    for bad in [
        Agent {
            duration: 1e-300,
            ..ok
        },
        Agent {
            duration: 1e40,
            ..ok
        },
        Agent { start: 1e39, ..ok },
    ] {
        let e = crowd_with(bad).unwrap_err();
        assert!(matches!(e, Error::BadAgent { agent: 0, .. }), "{e:?}");
    }
    let c = crowd_with(ok).unwrap();
    for t in [f64::NAN, f64::INFINITY, 1e39] {
        assert!(c.eval_cpu(t).is_err(), "{t}");
    }
    // negative control: a frame time that fits evaluates
    let s = c.eval_cpu(0.5).unwrap();
    assert!((s.values[0][0] - 0.75).abs() < 1e-6);
    if let Some(g) = common::gpu() {
        let up = g.upload_crowd(&c).unwrap();
        for t in [f64::NAN, 1e39] {
            assert!(g.crowd(&up, t).is_err(), "{t}");
        }
        let s = g.read_instances(&g.crowd(&up, 0.5).unwrap()).unwrap();
        assert!((s.values[0][0] - 0.75).abs() < 1e-6);
    }
    // a speed too fast for the shortest duration is refused, not clamped to it
    assert!(matches!(
        Crowd::duration_for_speed(c.paths(), 0, 1e300),
        Err(Error::BadAgent { .. })
    ));
    assert_eq!(Crowd::duration_for_speed(c.paths(), 0, 5e6).unwrap(), 1e-6);
}

#[test]
fn output_files_follow_links_and_leave_nothing_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // a symlink: the file it points to is replaced, the link stays a link
    let real = d.join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = d.join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let bake_to = |out: &Path| {
        let (code, _, err) = run(&[
            "eval",
            WALK,
            "--samples",
            "3",
            "--device",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(0), "{err}");
    };
    bake_to(&link);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .starts_with("t,position.x")
    );
    // a FIFO is written in place, not replaced
    let fifo = d.join("fifo");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    bake_to(&fifo);
    assert!(reader.join().unwrap().starts_with("t,position.x"));
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    // a write that fails (a 4 kB file size limit) removes the temporary
    // and leaves the old file as it was
    let out = d.join("big.csv");
    std::fs::write(&out, "old").unwrap();
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("inbetween"));
    cmd.args(["eval", WALK, "--samples", "100000", "--device", "cpu", "-o"])
        .arg(&out);
    use std::os::unix::process::CommandExt;
    // SAFETY: setrlimit is async-signal-safe
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 4096,
                rlim_max: 4096,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            Ok(())
        });
    }
    let o = cmd.output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot write"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // a place no temporary file can be made says so
    #[cfg(target_os = "linux")]
    refused_io(&["eval", WALK, "--samples", "2", "-o", "/proc/version"]);
}

#[cfg(target_os = "linux")]
fn refused_io(args: &[&str]) {
    let (code, _, err) = run(args);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("temporary file"), "{err}");
}

#[test]
fn a_closed_standard_output_is_a_quiet_exit() {
    for args in [
        &[
            "crowd", "--agents", "50", "--frames", "2", "--device", "cpu",
        ][..],
        &["info", "examples/rig.glb"],
        &["eval", WALK, "--samples", "1000", "--device", "cpu"],
        &["sample", WALK, "--channel", "position", "--frames", "1000"],
        &["arclength", WALK, "--channel", "position"],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = std::process::Command::new(assert_cmd::cargo::cargo_bin("inbetween"))
            .args(args)
            .stdout(writer)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
    }
}

#[test]
fn a_hundred_thousand_channels_parse_in_linear_time() {
    // a complexity guard, not a speed claim: the quadratic duplicate-name
    // scan took 47 s here, the linear one 0.3 s
    let chans = linear_channels(100_000);
    let src = format!(r#"{{"channels": {{{}}}}}"#, chans.join(",\n"));
    let t = std::time::Instant::now();
    let doc = json::parse("many.json", &src).unwrap();
    assert_eq!(doc.clip.channels().count(), 100_000);
    assert!(t.elapsed().as_secs_f64() < 10.0, "{:?}", t.elapsed());
    // and a duplicate is still caught, at its place
    let dup = format!(
        r#"{{"channels": {{{},{}}}}}"#,
        chans[..50].join(","),
        chans[7]
    );
    let e = json::parse("dup.json", &dup).unwrap_err();
    assert!(e.to_string().contains("duplicate name 'c7'"), "{e}");
}

#[test]
fn messages_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = d.join("utf.json");
    std::fs::write(
        &p,
        b"{\"channels\": {\n  \"b\xff\": {\"interpolation\": \"linear\", \"keys\": []}}}",
    )
    .unwrap();
    refused(
        &["eval", p.to_str().unwrap(), "--at", "0"],
        &["utf.json:2:5", "0xff", "UTF-8"],
    );
    // a byte-order mark is accepted
    let body = r#"{"channels": {"b": {"interpolation": "linear", "keys": [{"t": 0, "v": 0}, {"t": 1, "v": 1}]}}}"#;
    let bom = write(d, "bom.json", &format!("\u{feff}{body}"));
    let (code, out, err) = run(&["eval", &bom, "--at", "0.5", "--device", "cpu"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out, "t,b\n0.5,0.5\n");
    let null = write(
        d,
        "null.json",
        r#"{"channels": {"b": {"interpolation": "linear", "keys": [{"t": 0, "v": null}, {"t": 1, "v": 1}]}}}"#,
    );
    let (_, _, err) = run(&["eval", &null, "--at", "0"]);
    assert!(
        err.contains("expected a number or an array of 1 to 4 numbers"),
        "{err}"
    );
    assert!(!err.contains("untagged"), "{err}");
    // a file that cannot be read keeps the operating system's error as the
    // source, and the kind to match on
    let e = json::load(&d.join("missing.json")).unwrap_err();
    match &e {
        Error::Io { path, source } => {
            assert!(path.ends_with("missing.json"));
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
    assert!(std::error::Error::source(&e).is_some());
    // negative times in --times
    let (code, out, err) = run(&["eval", WALK, "--times", "-5:-1:1", "--device", "cpu"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out.lines().count(), 6);
    assert!(out.lines().nth(1).unwrap().starts_with("-5,"));
}

#[test]
fn gpu_tables_past_32765_intervals_are_right_or_refused_naming_the_flag() {
    let Some(_) = common::gpu() else { return };
    let length = |device: &str, k: &str| -> f64 {
        let (code, out, err) = run(&[
            "arclength",
            WALK,
            "--channel",
            "position",
            "--method",
            "quadrature",
            "--intervals",
            k,
            "--device",
            device,
        ]);
        assert_eq!(code, Some(0), "{err}");
        out.lines()
            .next()
            .unwrap()
            .trim_start_matches("# length ")
            .parse()
            .unwrap()
    };
    let cpu = length("cpu", "40000");
    for k in ["32766", "40000", "65536"] {
        let gpu = length("gpu", k);
        // (the serial kernel's table read back as zeros from about 20,000)
        assert!(
            (gpu - cpu).abs() < 1e-5 * cpu,
            "--intervals {k}: gpu {gpu}, cpu {cpu}"
        );
    }
    // sample: every frame where the CPU puts it
    let frames = |device: &str| {
        let (code, out, err) = run(&[
            "sample",
            WALK,
            "--channel",
            "position",
            "--frames",
            "9",
            "--table",
            "40000",
            "--device",
            device,
        ]);
        assert_eq!(code, Some(0), "{err}");
        out.lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|x| x.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let (c, g) = (frames("cpu"), frames("gpu"));
    let worst = c
        .iter()
        .zip(&g)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-4,
        "sample --table 40000: gpu {worst:e} from the cpu"
    );
    // negative control: the middle frame is not at the start
    assert!(g[4][2..].iter().any(|x| x.abs() > 0.1), "{:?}", g[4]);
    // past the GPU's limit: refused naming the flag, or the CPU with auto
    refused(
        &[
            "sample",
            WALK,
            "--channel",
            "position",
            "--frames",
            "2",
            "--table",
            "2000000",
            "--device",
            "gpu",
        ],
        &["--table 2000000", "1048575"],
    );
    refused(
        &[
            "arclength",
            WALK,
            "--channel",
            "position",
            "--method",
            "quadrature",
            "--intervals",
            "2000000",
            "--device",
            "gpu",
        ],
        &["--intervals 2000000"],
    );
    let (code, _, err) = run(&[
        "sample",
        WALK,
        "--channel",
        "position",
        "--frames",
        "2",
        "--table",
        "2000000",
    ]);
    assert_eq!(code, Some(0), "auto takes the CPU: {err}");
}

#[test]
fn npy_headers_past_64_kib_are_written_as_version_2_or_3() {
    // (npyz asserted at a header past 65,535 bytes: exit 101)
    let dir = tempfile::tempdir().unwrap();
    let key = |v: &str| {
        format!(
            r#"{{"interpolation": "linear", "keys": [{{"t": 0, "v": {v}}}, {{"t": 1, "v": {v}}}]}}"#
        )
    };
    let many: Vec<String> = (0..1500)
        .map(|i| format!("\"c{i}\": {}", key("[1, 2, 3]")))
        .collect();
    let long = format!(
        "\"{}\": {}, \"é\\u0000q\": {}",
        "x".repeat(70_000),
        key("1"),
        key("0")
    );
    for (name, channels, cols, version) in
        [("many", many.join(", "), 4501, 2u8), ("long", long, 3, 3u8)]
    {
        let file = write(
            dir.path(),
            &format!("{name}.json"),
            &format!("{{\"channels\": {{{channels}}}}}"),
        );
        let out = dir.path().join(format!("{name}.npy"));
        let (code, _, err) = run(&[
            "eval",
            &file,
            "--samples",
            "5",
            "--format",
            "npy",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(0), "{name}: {err}");
        let b = std::fs::read(&out).unwrap();
        assert_eq!(&b[..6], b"\x93NUMPY", "{name}");
        assert_eq!(b[6], version, "{name}: format version");
        let len = u32::from_le_bytes(b[8..12].try_into().unwrap()) as usize;
        assert!(len > 65_535, "{name}: header {len}");
        assert_eq!((12 + len) % 64, 0, "{name}: the data starts 64-aligned");
        let header = std::str::from_utf8(&b[12..12 + len]).unwrap();
        assert!(header.starts_with("{'descr': [(\"t\", '<f8'), "), "{name}");
        assert!(
            header.ends_with("'shape': (5,), }") || header.trim_end().ends_with("'shape': (5,), }")
        );
        // five rows of one <f8 and the rest <f4: t of row 1 is 0.25
        let row = 8 + 4 * (cols - 1);
        assert_eq!(b.len(), 12 + len + 5 * row, "{name}: data size");
        let t1 = f64::from_le_bytes(b[12 + len + row..12 + len + row + 8].try_into().unwrap());
        assert_eq!(t1, 0.25, "{name}");
    }
}

/// A .gltf whose sampler's `which` accessor ("input" or "output") has no
/// buffer view, `count` elements and one sparse value.
fn sparse_gltf(which: &str, count: u64) -> String {
    let (input_count, output_count) = if which == "input" {
        (count, count)
    } else {
        (2, count)
    };
    let sparse = |ty: &str| {
        // the values view: the times' bytes for a scalar, a vec3 after them
        let offset = if ty == "SCALAR" { 0 } else { 4 };
        format!(
            r#""sparse": {{"count": 1, "indices": {{"bufferView": 1, "componentType": 5121}}, "values": {{"bufferView": 2, "byteOffset": {offset}}}}}"#
        )
    };
    let input = if which == "input" {
        format!(
            r#"{{"componentType": 5126, "count": {input_count}, "type": "SCALAR", "min": [0], "max": [1], {}}}"#,
            sparse("SCALAR")
        )
    } else {
        r#"{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]}"#.to_owned()
    };
    let output = format!(
        r#"{{"componentType": 5126, "count": {output_count}, "type": "VEC3", {}}}"#,
        sparse("VEC3")
    );
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "nodes": [{{"name": "n"}}], "scenes": [{{"nodes": [0]}}],
 "buffers": [{{"byteLength": 24, "uri": "data:application/octet-stream;base64,AAAAAAAAgD8AAAAAAACAPwAAAEAAAEBA"}}],
 "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 8}}, {{"buffer": 0, "byteOffset": 8, "byteLength": 4}}, {{"buffer": 0, "byteOffset": 8, "byteLength": 16}}],
 "accessors": [{input}, {output}],
 "animations": [{{"name": "a", "samplers": [{{"input": 0, "output": 1}}], "channels": [{{"sampler": 0, "target": {{"node": 0, "path": "translation"}}}}]}}]}}"#
    )
}

#[test]
fn sparse_counts_are_checked_before_anything_is_allocated() {
    // (count 10^9 aborted allocating 24 GB, exit 134; 2^62 overflowed
    // capacity, exit 101)
    let dir = tempfile::tempdir().unwrap();
    for (which, count, needle) in [
        (
            "output",
            1_000_000_000u64,
            "1000000000 output elements for 2 keys",
        ),
        ("output", 1 << 62, "output elements for 2 keys"),
        ("input", 1_000_000_000, "without a buffer view"),
        ("input", 1 << 62, "accessor 0"),
    ] {
        let file = write(
            dir.path(),
            &format!("{which}-{count}.gltf"),
            &sparse_gltf(which, count),
        );
        refused(&["info", &file], &[needle]);
        let got = inbetween::gltf::load(Path::new(&file), Default::default());
        assert!(got.is_err(), "{which} {count}");
    }
    // the same file with a count that fits loads, the sparse value in place
    let file = write(dir.path(), "fits.gltf", &sparse_gltf("output", 2));
    let (code, out, err) = run(&["eval", &file, "--at", "0"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.lines().nth(1).unwrap().starts_with("0,1,2,3"), "{out}");
}

/// The files in `dir` whose names hold "partial".
fn partials_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial"))
        .collect()
}

#[test]
fn the_output_temporary_is_unique_exclusive_and_removed_on_signals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    // a link planted at the old fixed temporary name is never followed
    #[cfg(unix)]
    {
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, "keep me").unwrap();
        std::os::unix::fs::symlink(&victim, dir.path().join("out.csv.inbetween-partial")).unwrap();
        let (code, _, err) = run(&["eval", WALK, "--samples", "50", "-o", o]);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
        std::fs::remove_file(dir.path().join("out.csv.inbetween-partial")).unwrap();
        // a new file gets the usual permissions, not a temporary's 0600
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode & 0o044, 0o044 & !umask(), "mode {mode:o}");
    }
    // two runs to the same -o at once: the file is one whole output
    let long = ["eval", WALK, "--samples", "300000", "-o", o];
    let spawn = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .args(args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let mut a = spawn(&long);
    let mut b = spawn(&long);
    assert!(a.wait().unwrap().success() && b.wait().unwrap().success());
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 300_001, "header and every row, once");
    assert!(!text.contains('\0'));
    assert!(
        partials_in(dir.path()).is_empty(),
        "{:?}",
        partials_in(dir.path())
    );
    // stopped by a signal: nothing left behind, the old file kept
    #[cfg(unix)]
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        let before = std::fs::read(&out).unwrap();
        let mut c = spawn(&["eval", WALK, "--samples", "20000000", "-o", o]);
        // (until its temporary file exists)
        let t0 = std::time::Instant::now();
        while partials_in(dir.path()).is_empty() && t0.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        // SAFETY: signalling our own child process
        unsafe { libc::kill(c.id() as i32, sig) };
        let status = c.wait().unwrap();
        assert!(!status.success(), "signal {sig}");
        assert!(
            partials_in(dir.path()).is_empty(),
            "signal {sig}: {:?}",
            partials_in(dir.path())
        );
        assert!(
            std::fs::read(&out).unwrap() == before,
            "signal {sig}: the old file is kept"
        );
    }
}

#[cfg(unix)]
fn umask() -> u32 {
    // SAFETY: umask only swaps the process's mask; set back at once
    unsafe {
        let m = libc::umask(0o022);
        libc::umask(m);
        m as u32
    }
}

#[test]
fn colliding_column_names_are_told_apart_in_every_format() {
    // (a channel `t`, or `a.x` beside a 3-D `a`, gave two columns of one
    // name: np.load refused the file; a NUL in a name broke the header)
    let dir = tempfile::tempdir().unwrap();
    let doc = format!(
        r#"{{"channels": {{"t": {}, "a": {}, "a.x": {}}}}}"#,
        still_channel("5"),
        still_channel("[1, 2, 3]"),
        still_channel("7")
    );
    let file = write(dir.path(), "coll.json", &doc);
    let (code, csv, err) = run(&["eval", &file, "--samples", "2"]);
    assert_eq!(code, Some(0), "{err}");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let unique: std::collections::HashSet<&&str> = header.iter().collect();
    assert_eq!(unique.len(), header.len(), "{header:?}");
    assert!(
        header.contains(&"t") && header.contains(&"t#2") && header.contains(&"a.x#2"),
        "{header:?}"
    );
    // `eval FILE --format npy` into a file of `dir`: its bytes
    let npy_of = |file: &str, name: &str| {
        let out = dir.path().join(name);
        let (code, _, err) = run(&[
            "eval",
            file,
            "--samples",
            "2",
            "--format",
            "npy",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(0), "{err}");
        std::fs::read(&out).unwrap()
    };
    let bytes = npy_of(&file, "coll.npy");
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let npyz::DType::Record(fields) = npy.dtype() else {
        panic!("a structured array")
    };
    let names: Vec<String> = fields.iter().map(|f| f.name.clone()).collect();
    assert_eq!(names, header, "the npy fields are the CSV columns");
    // a NUL in a name: written escaped, in a version 2.0 header
    let doc = format!(r#"{{"channels": {{"n\u0000ul": {}}}}}"#, still_channel("1"));
    let file = write(dir.path(), "nul.json", &doc);
    let bytes = npy_of(&file, "nul.npy");
    assert_eq!(bytes[6], 2, "version 2.0");
    let len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let text = std::str::from_utf8(&bytes[12..12 + len]).unwrap();
    assert!(text.contains(r#"("n\u0000ul", '<f4')"#), "{text}");
    assert!(!text.contains('\0'));
}

#[test]
fn messages_say_what_applies() {
    // bake of a glTF file said "byte 0x80 is not UTF-8"
    refused(
        &["bake", "examples/rig.glb", "-o", "/tmp/never-written.glb"],
        &["bake takes a JSON keyframe file"],
    );
    // "1 components cannot animate"
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "one.json",
        r#"{"channels": {"n/translation": {"interpolation": "linear", "keys": [{"t": 0, "v": 1}, {"t": 1, "v": 2}]}}}"#,
    );
    let out = dir.path().join("one.glb");
    refused(
        &["bake", &file, "-o", out.to_str().unwrap()],
        &["1 component cannot animate"],
    );
    // an accuracy of 1e-300 was printed with 300 digits
    let (code, text, err) = run(&[
        "arclength",
        WALK,
        "--channel",
        "position",
        "--accuracy",
        "1e-300",
        "--intervals",
        "4",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(text.contains("# accuracy 1e-300\n"), "{text}");
    // -q twice was refused
    let (code, _, err) = run(&["-q", "eval", WALK, "--samples", "2", "-q"]);
    assert_eq!(code, Some(0), "{err}");
    // --help and --version to a full device exited 0
    #[cfg(target_os = "linux")]
    for flag in ["--help", "--version"] {
        let full = std::fs::File::create("/dev/full").unwrap();
        let s = std::process::Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .arg(flag)
            .stdout(full)
            .status()
            .unwrap();
        assert_eq!(s.code(), Some(1), "{flag} to /dev/full");
    }
    let (code, text, _) = run(&["--version"]);
    assert_eq!(code, Some(0));
    assert!(text.starts_with("inbetween "), "{text}");
    // a step channel's table said "length 2" beside "reference_length 0"
    let args = |f, c| ["arclength", f, "--channel", c, "--intervals", "4"];
    let (code, text, err) = run(&args("examples/step.json", "visible"));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        text.contains("# length 2\n# reference_length 0\n"),
        "{text}"
    );
    assert!(
        err.contains("step channel") && err.contains("counts the jumps"),
        "{err}"
    );
    let (_, _, err) = run(&args("examples/linear.json", "path"));
    assert!(!err.contains("step channel"), "negative control: {err}");
}

#[test]
fn bake_profile_re_times_what_moves_in_time_linear_in_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let out = out.to_str().unwrap();
    // a step path jumps from key to key: it was re-timed and refused with
    // "key times 1 and 1 are one time in f32 ... lower --rate"
    let step = write(
        dir.path(),
        "step.json",
        r#"{"channels": {"p": {"interpolation": "step", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1, "v": [1, 0, 0]}, {"t": 2, "v": [2, 0, 0]}]}}}"#,
    );
    let (code, text, err) = run(&["bake", &step, "--profile", "constant", "-o", out]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        text.contains("3 keys, STEP, exact; not re-timed by --profile: a step channel"),
        "{text}"
    );
    let (code, text, err) = run(&["bake", &step, "-o", out]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!text.contains("re-timed"), "negative control: {text}");
    // a 20,000-key spiral: each Newton step's arcs spanned five keys of a
    // fixed 4,096-interval table, more the more keys (73 s here); the
    // table now grows with the keys
    let keys: Vec<String> = (0..20_000)
        .map(|i| {
            let (a, r) = (i as f64 * 0.05, 1.0 + 0.001 * i as f64);
            format!(
                r#"{{"t": {}, "v": [{}, {}, {}]}}"#,
                i as f64 * 0.01,
                r * a.cos(),
                r * a.sin(),
                0.002 * i as f64
            )
        })
        .collect();
    let spiral = write(
        dir.path(),
        "spiral.json",
        &format!(
            r#"{{"channels": {{"p": {{"interpolation": "catmull-rom", "keys": [{}]}}}}}}"#,
            keys.join(",")
        ),
    );
    let t = std::time::Instant::now();
    let (code, text, err) = run(&[
        "bake",
        &spiral,
        "--profile",
        "constant",
        "--max-error",
        "1e-3",
        "-o",
        out,
    ]);
    let took = t.elapsed().as_secs_f64();
    assert_eq!(code, Some(0), "{err}");
    assert!(text.contains("resampled, max error"), "{text}");
    assert!(took < 30.0, "{took} s (3 s here)");
}

#[test]
fn rates_past_the_key_limit_are_refused_and_reports_come_before_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.glb");
    let out = out.to_str().unwrap();
    // --rate 1e9 was capped at 10^7 keys without a word, and ran 18 min
    let t = std::time::Instant::now();
    refused(
        &["bake", "examples/turn.json", "--rate", "1e9", "-o", out],
        &["channel '", "--rate 1000000000", "limit of 1000000 keys"],
    );
    assert!(t.elapsed().as_secs_f64() < 10.0);
    assert!(!Path::new(out).exists());
    let (code, _, err) = run(&["bake", "examples/turn.json", "--rate", "100", "-o", out]);
    assert_eq!(code, Some(0), "negative control: {err}");
    std::fs::remove_file(out).unwrap();
    // a report that cannot be printed left the .glb behind
    #[cfg(target_os = "linux")]
    {
        let full = std::fs::File::create("/dev/full").unwrap();
        let s = std::process::Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .args(["bake", "examples/turn.json", "-o", out])
            .stdout(full)
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert_eq!(s.code(), Some(1));
        assert!(!Path::new(out).exists(), "the .glb was left");
    }
}

#[test]
fn headless_runs_print_no_window_system_noise() {
    // Mesa's device-selection layer probed for a Wayland display and
    // libwayland printed "error: XDG_RUNTIME_DIR is invalid or not set"
    // three times on every headless run
    let run_env = |wayland: Option<&str>| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_inbetween"));
        c.arg("info");
        for k in [
            "XDG_RUNTIME_DIR",
            "DISPLAY",
            "WAYLAND_DISPLAY",
            "NODEVICE_SELECT",
        ] {
            c.env_remove(k);
        }
        if let Some(w) = wayland {
            c.env("WAYLAND_DISPLAY", w);
        }
        let out = c.output().unwrap();
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = run_env(None);
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    // negative control (where the layer is installed): with a display
    // named, the layer runs and probes as before
    let layer = std::path::Path::new("/usr/share/vulkan/implicit_layer.d")
        .read_dir()
        .map(|d| {
            d.flatten()
                .any(|e| e.file_name().to_string_lossy().contains("device_select"))
        })
        .unwrap_or(false);
    if layer {
        let err = run_env(Some("wayland-absent"));
        assert!(
            err.contains("XDG_RUNTIME_DIR"),
            "the layer did not run: {err}"
        );
    }
}
