//! Crowd files: every field, every error at its line and column,
//! references and their containment, deterministic emitters, positions
//! against the exact constant-speed walk, and `inbetween crowd FILE`.

mod common;
use common::truth::Truth;
use common::*;
use inbetween::crowd::LoopMode;
use inbetween::crowd::{self, CrowdFile};
use inbetween::{Error, Profile};
use std::path::Path;

fn parse_in(dir: &Path, text: &str) -> inbetween::Result<CrowdFile> {
    crowd::file::parse("crowd.json", text, dir, false)
}

const LANE: &str = r#""lane": {"interpolation": "linear", "keys": [{"t": 0, "v": [0, 0]}, {"t": 1, "v": [10, 0]}]}"#;

#[test]
fn every_field_of_the_example_is_read() {
    let cf = crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    assert_eq!(cf.paths, ["avenue", "loop", "walk"]);
    let c = &cf.crowd;
    // one agent, 200 from the counted emitter, 20 at 2 a second over 10 s,
    // 200 particles at 20 a second
    assert_eq!(c.agents().len(), 421);
    assert_eq!(cf.group.iter().filter(|g| g.is_some()).count(), 200);
    assert_eq!(
        cf.attributes,
        [("size", 1), ("color", 4)].map(|(n, d)| crowd::Attribute {
            name: n.into(),
            dim: d
        })
    );
    assert_eq!(c.up(), glam::DVec3::Z);
    let walk = inbetween::json::load(Path::new("examples/walk.json")).unwrap();
    assert_eq!(&c.paths()[2], walk.clip.channel("position").unwrap());
    let first = c.agents()[0];
    assert_eq!(
        (first.path, first.duration, first.loop_mode),
        (2, 6.0, LoopMode::PingPong)
    );
    assert_eq!(cf.profiles[first.profile as usize], "ease-sine");
    // the rate emitter: starts 0, 0.5, ... 9.5, offset -3, duration 20
    let rated = &c.agents()[201..221];
    for (k, a) in rated.iter().enumerate() {
        assert_eq!(a.start, k as f64 * 0.5);
        assert_eq!((a.offset, a.duration, a.path), (-3.0, 20.0, 0));
    }
    // the counted one: draws inside their ranges, every profile and both
    // paths of the mixes used, speeds around 1.4 (duration = the length of
    // the agent's own lane / speed: the truth's lane, beside the path)
    let counted = &c.agents()[1..201];
    let mut used = std::collections::HashSet::new();
    let mut mean_speed = 0.0;
    for a in counted {
        assert!((-10.0..0.0).contains(&a.start) && (-2.0..2.0).contains(&a.offset));
        assert!(a.path < 2 && a.loop_mode == LoopMode::Loop);
        let path = &c.paths()[a.path as usize];
        let lane = Truth::narrowed(
            path,
            a.offset,
            glam::DVec3::Z,
            c.lanes()[a.path as usize].as_ref(),
        );
        let speed = lane.length() / a.duration;
        assert!(
            (1.4 - 0.45 - 1e-9..=1.4 + 0.45 + 1e-9).contains(&speed),
            "{speed}"
        );
        mean_speed += speed / 200.0;
        used.insert((a.path, cf.profiles[a.profile as usize].clone()));
    }
    assert!((mean_speed - 1.4).abs() < 0.05, "{mean_speed}");
    assert!(used.len() >= 6, "{used:?}");
    let p = |name: &str| &c.profiles()[cf.profiles.iter().position(|n| n == name).unwrap()];
    assert_eq!(
        p("stroll"),
        &Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.8
        }
    );
    assert!(matches!(p("hesitant"), Profile::Table(t) if t.len() == 4));
}

#[test]
fn emitters_give_the_same_agents_on_every_run_and_another_seed_others() {
    let text = |seed: u64| {
        format!(
            r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [{{"path": "lane", "seed": {seed}, "count": 1000,
               "start": {{"normal": [0, 2]}}, "duration": {{"uniform": [1, 3]}}, "offset": {{"normal": [0, 0.5]}},
               "profile": {{"constant": 1, "ease-sine": 1}}}}]}}"#
        )
    };
    let a = parse_crowd(&text(1)).unwrap();
    let b = parse_crowd(&text(1)).unwrap();
    let bits = |c: &CrowdFile| -> Vec<[u64; 3]> {
        c.crowd
            .agents()
            .iter()
            .map(|a| [a.start.to_bits(), a.duration.to_bits(), a.offset.to_bits()])
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    // the documented draws, made here from the seed: ChaCha8, then per
    // agent start (normal: Marsaglia's polar method with libm's log,
    // clamped to 3 sd), duration (uniform), offset (normal), profile (mix)
    use rand::{Rng, SeedableRng};
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let normal = |r: &mut rand_chacha::ChaCha8Rng, m: f64, s: f64| loop {
        let (u, v) = (2.0 * r.random::<f64>() - 1.0, 2.0 * r.random::<f64>() - 1.0);
        let q = u * u + v * v;
        if q > 0.0 && q < 1.0 {
            break m + s * (u * (-2.0 * libm::log(q) / q).sqrt()).clamp(-3.0, 3.0);
        }
    };
    let first = a.crowd.agents()[0];
    let start = normal(&mut r, 0.0, 2.0);
    let duration = 1.0 + 2.0 * r.random::<f64>();
    let offset = normal(&mut r, 0.0, 0.5);
    assert_eq!(
        [first.start, first.duration, first.offset].map(f64::to_bits),
        [start, duration, offset].map(f64::to_bits)
    );
    let c = parse_crowd(&text(2)).unwrap();
    assert_ne!(bits(&a), bits(&c), "negative control: another seed");
    // normal draws clamped to 3 sd, around their mean
    let starts: Vec<f64> = a.crowd.agents().iter().map(|a| a.start).collect();
    assert!(starts.iter().all(|s| s.abs() <= 6.0));
    let mean = starts.iter().sum::<f64>() / 1000.0;
    let sd = (starts.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / 999.0).sqrt();
    assert!(mean.abs() < 0.2 && (sd - 2.0).abs() < 0.15, "{mean} {sd}");
    // the same agents on the GPU as on the CPU (host-made), positions alike
    if let Some(gpu) = gpu() {
        let up = gpu.upload_crowd(&a.crowd).unwrap();
        let g = gpu.read_instances(&gpu.crowd(&up, 0.7).unwrap()).unwrap();
        let cpu = a.crowd.eval_cpu(0.7).unwrap();
        for (x, y) in g.values.iter().zip(&cpu.values) {
            for c in 0..2 {
                assert!((x[c] - y[c]).abs() <= 1e-4, "{x:?} {y:?}");
            }
        }
    }
}

#[test]
fn agents_walk_where_the_exact_constant_speed_walk_puts_them() {
    let cf = crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    let c = &cf.crowd;
    let truths: Vec<Truth> = c.paths().iter().map(Truth::new).collect();
    let mut worst = 0.0f64;
    for time in [0.0, 2.5, 7.25] {
        let out = c.eval_cpu(time).unwrap();
        for (i, a) in c.agents().iter().enumerate() {
            // (constant-profile agents without offsets: the truth is the
            // path's point at σ(τ) L along it)
            if a.offset != 0.0 || c.profiles()[a.profile as usize] != Profile::Constant {
                continue;
            }
            let (tau, _) = inbetween::crowd::Crowd::tau(a, time);
            let tr = &truths[a.path as usize];
            let want = tr.point(tau * tr.length());
            let got = glam::Vec4::from_array(out.values[i]).as_dvec4();
            worst = worst.max(maxdiff(got, want) / tr.length());
        }
    }
    assert!(worst <= CROWD_TOL, "{worst:e}");
}

#[test]
fn errors_say_where() {
    let doc = |rest: &str| format!("{{\"version\": 1, \"paths\": {{{LANE}}}{rest}}}");
    let cases: Vec<(String, &str)> = vec![
        ("{\"version\": 2, \"paths\": {}}".into(), "version 2"),
        (doc(", \"extra\": 1"), "unknown field `extra`"),
        (doc(",\n \"agents\": [{\"path\": \"road\", \"duration\": 1}]"), "no path 'road'"),
        (doc(",\n \"agents\": [{\"path\": \"lane\"}]"), "one of duration and speed"),
        (doc(",\n \"agents\": [{\"path\": \"lane\", \"duration\": 1, \"speed\": 2}]"), "one of duration and speed"),
        (doc(",\n \"agents\": [{\"path\": \"lane\", \"speed\": -1}]"), "speed -1"),
        (doc(",\n \"agents\": [{\"path\": \"lane\", \"duration\": 1, \"profile\": \"brisk\"}]"), "profile 'brisk'"),
        (doc(",\n \"agents\": [{\"path\": \"lane\", \"duration\": 1, \"loop\": \"twice\"}]"), "loop 'twice'"),
        (doc(",\n \"agents\": [{\"path\": \"lane\", \"duration\": -1}]"), "duration -1"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"duration\": 1}]"), "one of count and rate"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"rate\": 2, \"duration\": 1}]"), "needs from and until"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"count\": 3, \"speed\": {\"normal\": [1, 0.5]}}]"), "speed can reach"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"count\": 3, \"duration\": {\"uniform\": [3, 1]}}]"), "low is above high"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"count\": 3, \"duration\": {\"gauss\": [3, 1]}}]"), "expected a number"),
        (doc(",\n \"emitters\": [{\"path\": {\"lane\": 0}, \"seed\": 1, \"count\": 3, \"duration\": 1}]"), "every weight is 0"),
        (doc(",\n \"emitters\": [{\"path\": \"lane\", \"seed\": 1, \"rate\": 1e30, \"from\": 0, \"until\": 1, \"duration\": 1}]"), "past the limit"),
        (doc(",\n \"profiles\": {\"odd\": [[0, 0], [0.5, 0.7], [0.4, 1]]}"), "profile 'odd'"),
        (doc(", \"up\": [0, 0, 0]"), "up"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"interpolation\": \"lagrange\", \"keys\": [{\"t\": 0, \"v\": [0, 0]}, {\"t\": 1, \"v\": [1, 1]}]}}}".into(), "piecewise"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"interpolation\": \"linear\",\n \"keys\": [{\"t\": 0, \"v\": [0, 0]}, {\"t\": 0, \"v\": [1, 1]}]}}}".into(), "key 1"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"file\": \"walk.json\", \"channel\": \"nose\"}}}".into(), "no channel 'nose'"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"file\": \"../Cargo.toml\", \"channel\": \"x\"}}}".into(), "leads out of the crowd file's folder"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"file\": \"/etc/passwd\", \"channel\": \"x\"}}}".into(), "not a path relative"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"gltf\": \"rig.glb\", \"animation\": \"walk\", \"node\": \"arm\"}}}".into(), "does not move the translation of node 'arm'"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"gltf\": \"rig.glb\", \"animation\": \"run\", \"node\": \"hip\"}}}".into(), "no animation 'run'"),
        ("{\"version\": 1, \"paths\": {\"p\": {\"interpolation\": \"linear\", \"keys\": [{\"t\": 0, \"v\": 1}, {\"t\": 1, \"v\": 2}]}},\n \"agents\": [{\"path\": \"p\", \"duration\": 1, \"offset\": 1}]}".into(), "offsets need a 2-D or 3-D path"),
    ];
    for (text, needle) in &cases {
        let (line, column, message) = crowd_refusal(text);
        assert!(
            message.contains(needle),
            "{text}\n-> {line}:{column}: {message}"
        );
        // the place: on the line of what is wrong (agents and emitters sit
        // on line 2 of the multi-line cases)
        if text.contains(",\n \"agents\"") || text.contains(",\n \"emitters\"") {
            assert_eq!(line, 2, "{text}: {message}");
            assert!(column >= 13, "{text}: column {column}");
        }
    }
    // references that hold: a keyframe file's channel and a glTF node's
    // translation, each file read once however often it is named
    let cf = parse_crowd(
        r#"{"version": 1, "paths": {"a": {"file": "walk.json", "channel": "position"},
            "b": {"file": "walk.json", "channel": "position"},
            "hip": {"gltf": "rig.glb", "animation": "walk", "node": "hip"}},
            "agents": [{"path": "hip", "duration": 2}]}"#,
    )
    .unwrap();
    assert_eq!(cf.paths, ["a", "b", "hip"]);
    assert_eq!(cf.crowd.paths()[0], cf.crowd.paths()[1]);
    let rig = inbetween::gltf::load(Path::new("examples/rig.glb"), Default::default()).unwrap();
    let hip = &rig.animation("walk").unwrap().channels[0];
    match &hip.tracks {
        inbetween::gltf::ChannelTracks::Vector(t) => assert_eq!(&cf.crowd.paths()[2], t),
        _ => panic!("the hip's translation"),
    }
    // outside the folder with the permission
    let dir = tempfile::tempdir().unwrap();
    let outside = format!(
        r#"{{"version": 1, "paths": {{"p": {{"file": "{}", "channel": "position"}}}}}}"#,
        std::fs::canonicalize("examples/walk.json")
            .unwrap()
            .display()
    );
    assert!(parse_in(dir.path(), &outside).is_err());
    assert!(crowd::file::parse("c.json", &outside, dir.path(), true).is_ok());
}

#[test]
fn a_hundred_thousand_emitted_agents_parse_in_well_under_a_second() {
    let text = format!(
        r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [{{"path": "lane", "seed": 3, "count": 100000,
           "start": {{"uniform": [0, 10]}}, "speed": {{"normal": [1.4, 0.2]}}, "offset": {{"uniform": [-1, 1]}}}}]}}"#
    );
    let t = std::time::Instant::now();
    let cf = parse_crowd(&text).unwrap();
    let took = t.elapsed().as_secs_f64();
    assert_eq!(cf.crowd.agents().len(), 100_000);
    println!("10^5 agents parsed in {took:.3} s");
    assert!(took < 0.5, "{took} s");
}

/// The library's frame stream (`CrowdFile::frames`) gives the rows the
/// command writes, on the CPU and (where there is one) the GPU: positions,
/// headings, attributes and alive flags, frame by frame; a stream one
/// frame late differs (negative control).
#[test]
fn the_frame_stream_gives_the_commands_rows() {
    use inbetween::bake::Device;
    let cf = crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    let n = cf.crowd.agents().len();
    let gpu = gpu();
    let mut devices = vec![("cpu", Device::Cpu)];
    if let Some(g) = &gpu {
        devices.push(("gpu", Device::Gpu(g)));
    }
    for (name, device) in devices {
        let out = run_ok(&[
            "crowd",
            "examples/crowd.json",
            "--times",
            "0:3:0.25",
            "--device",
            name,
        ]);
        let rows: Vec<Vec<f64>> = out
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 13 * n, "{name}");
        let times: Vec<f64> = rows.iter().step_by(n).map(|r| r[1]).collect();
        let same = |a: f64, b: f32| (a.is_nan() && b.is_nan()) || a as f32 == b;
        let matches = |frames: Vec<inbetween::crowd::Frame>| -> usize {
            let mut equal = 0;
            for (f, frame) in frames.iter().enumerate() {
                let life = frame.particles.as_ref().expect("the file has particles");
                for i in 0..n {
                    let r = &rows[f * n + i];
                    let alive = life.alive[i];
                    let mut cells: Vec<f32> = vec![];
                    for c in 0..3 {
                        let nan = f32::NAN;
                        cells.push(if alive {
                            frame.samples.values[i][c]
                        } else {
                            nan
                        });
                    }
                    for c in 0..3 {
                        let nan = f32::NAN;
                        cells.push(if alive {
                            frame.samples.derivs[i][c]
                        } else {
                            nan
                        });
                    }
                    cells.extend_from_slice(&life.values[i * life.width..(i + 1) * life.width]);
                    cells.push(if alive { 1.0 } else { 0.0 });
                    let ok = r[0] == f as f64
                        && r[1] == frame.time
                        && r[2] == i as f64
                        && r[3..].iter().zip(&cells).all(|(a, b)| same(*a, *b));
                    equal += ok as usize;
                }
            }
            equal
        };
        let stream: Vec<_> = cf
            .frames(times.iter().copied(), device)
            .unwrap()
            .collect::<inbetween::Result<_>>()
            .unwrap();
        assert_eq!(stream.len(), 13);
        assert_eq!(matches(stream), 13 * n, "{name}: every row");
        // negative control: each frame a quarter second late
        let late: Vec<_> = cf
            .frames(times.iter().map(|t| t + 0.25), device)
            .unwrap()
            .collect::<inbetween::Result<_>>()
            .unwrap();
        let equal = matches(late);
        assert!(
            equal < 13 * n / 2,
            "{name}: {equal} rows equal a frame late"
        );
    }
    // a CPU stream has no dispatch to record, nor an instance buffer
    if let Some(g) = &gpu {
        let mut frames = cf.frames([0.5], Device::Cpu).unwrap();
        let mut e = g.device().create_command_encoder(&Default::default());
        assert!(matches!(
            frames.encode_next(&mut e),
            Some(Err(Error::Usage(_)))
        ));
        assert!(frames.instances().is_none() && frames.gpu().is_none());
        assert!(
            frames.encode_next(&mut e).is_none(),
            "one time: the stream has ended"
        );
    }
    // a bad time is that frame's error; the stream goes on
    let mut frames = cf.frames([f64::NAN, 1.0], Device::Cpu).unwrap();
    assert!(frames.next().unwrap().is_err());
    assert_eq!(frames.next().unwrap().unwrap().index, 1);
    assert!(frames.next().is_none());
}

#[test]
fn the_command_writes_every_agent_at_every_frame() {
    let rows = |args: &[&str]| -> Vec<Vec<f64>> {
        let mut a = vec!["crowd", "examples/crowd.json", "--device", "cpu"];
        a.extend_from_slice(args);
        run_ok(&a)
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    const N: usize = 421;
    let both = rows(&["--at", "0.5,1.25"]);
    assert_eq!(both.len(), 2 * N);
    // frame-major: frame, t, agent, position, heading, size, color, alive
    assert_eq!(&both[N][..3], &[1.0, 1.25, 0.0]);
    assert!(both.iter().all(|r| r.len() == 15));
    // frame by frame is the same as frames one at a time (NaN as NaN)
    let one = rows(&["--at", "1.25"]);
    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
    for (a, b) in both[N..].iter().zip(&one) {
        assert!(
            a[1..].iter().zip(&b[1..]).all(|(x, y)| same(*x, *y)),
            "{a:?} {b:?}"
        );
    }
    // and what the library computes
    let cf = crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    let out = cf.crowd.eval_cpu(1.25).unwrap();
    let life = cf.particles_at(1.25).unwrap();
    for (i, r) in one.iter().enumerate() {
        assert_eq!(r[14], if life.alive[i] { 1.0 } else { 0.0 });
        for c in 0..3 {
            if life.alive[i] {
                assert_eq!(r[3 + c] as f32, out.values[i][c]);
                assert_eq!(r[6 + c] as f32, out.derivs[i][c]);
            } else {
                assert!(r[3 + c].is_nan() && r[6 + c].is_nan());
            }
        }
    }
    assert!(
        life.alive.iter().filter(|a| !**a).count() > 100,
        "particles yet unborn or gone"
    );
    // --frames at --fps
    let f = rows(&["--frames", "3", "--fps", "4"]);
    assert_eq!(f.len(), 3 * N);
    assert_eq!(f[2 * N][1], 0.5);
    // npy: one structured array of 3 x 421 rows
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("c.npy");
    run_ok(&[
        "crowd",
        "examples/crowd.json",
        "--frames",
        "3",
        "--format",
        "npy",
        "-o",
        npy.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&npy).unwrap();
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]);
    assert!(
        text.contains("'frame', '<f8'") && text.contains("'position.x', '<f4'"),
        "{text}"
    );
    assert!(text.contains("'shape': (1263, )"), "{text}");
    // trails: a .png is a PNG (it was the SVG text), a .svg an SVG
    for (name, magic) in [("t.png", &b"\x89PNG"[..]), ("t.svg", &b"<svg"[..])] {
        let p = dir.path().join(name);
        run_ok(&[
            "crowd",
            "examples/crowd.json",
            "--frames",
            "30",
            "-o",
            p.to_str().unwrap(),
        ]);
        assert!(std::fs::read(&p).unwrap().starts_with(magic), "{name}");
    }
}

#[test]
fn the_guides_crowd_file_loads() {
    let guide = std::fs::read_to_string("docs/crowds.md").unwrap();
    let part = &guide[guide.find("## Crowd files").unwrap()..];
    let start = part.find("```json\n").unwrap() + 8;
    let end = start + part[start..].find("```").unwrap();
    let cf = parse_crowd(&part[start..end]).unwrap();
    assert_eq!(cf.paths, ["avenue", "walk", "hip"]);
    assert_eq!(cf.crowd.agents().len(), 421);
    assert_eq!(cf.attributes.len(), 1);
}

/// Particles live on [start, start + duration): alive at the start, gone
/// at the end; their attributes are the tracks at the age (time − start) /
/// duration, here linear tracks checked against their closed form (to f32
/// rounding of the extent), with a negative control (the age in seconds).
#[test]
fn particles_live_their_duration_and_carry_their_attributes() {
    let text = format!(
        r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [
           {{"path": "lane", "seed": 5, "count": 300, "particles": true, "start": {{"uniform": [0, 4]}},
             "duration": {{"uniform": [0.5, 2]}},
             "attributes": {{"size": {{"interpolation": "linear", "keys": [{{"t": 0, "v": 2}}, {{"t": 1, "v": 6}}]}},
                            "color": {{"interpolation": "linear", "keys": [{{"t": 0, "v": [1, 0, 0]}}, {{"t": 1, "v": [0, 0, 1]}}]}}}}}},
           {{"path": "lane", "seed": 6, "count": 5, "duration": 3}}]}}"#
    );
    let cf = parse_crowd(&text).unwrap();
    let agents = cf.crowd.agents();
    let (mut checked, mut control) = (0, 0.0f64);
    for a in &agents[..300] {
        let at = |t: f64| cf.particles_at(t).unwrap();
        let i = agents.iter().position(|b| b == a).unwrap();
        assert!(at(a.start).alive[i], "alive at its start");
        assert!(!at(a.start + a.duration).alive[i], "gone at its end");
        assert!(!at(a.start - 1e-9).alive[i], "not yet born");
        assert!(at(a.start + a.duration * (1.0 - 1e-9)).alive[i]);
        let t = a.start + 0.37 * a.duration;
        let p = at(t);
        let age = (t - a.start) / a.duration;
        let row = &p.values[i * 4..i * 4 + 4];
        let want = [2.0 + 4.0 * age, 1.0 - age, 0.0, age];
        for (g, w) in row.iter().zip(want) {
            assert!((*g as f64 - w).abs() <= 1e-6 * 4.0, "{g} {w}");
        }
        control = control.max((row[0] as f64 - (2.0 + 4.0 * (t - a.start))).abs());
        checked += 1;
        // dead: no attributes
        assert!(
            at(a.start + a.duration + 0.1).values[i * 4..i * 4 + 4]
                .iter()
                .all(|x| x.is_nan())
        );
    }
    assert_eq!(checked, 300);
    assert!(
        control > 1e-3,
        "negative control: the age in seconds is another size"
    );
    // walkers are always alive and have no attributes
    let p = cf.particles_at(100.0).unwrap();
    assert!(p.alive[300..].iter().all(|a| *a));
    assert!(p.values[300 * 4..].iter().all(|x| x.is_nan()));
    // what particles refuse
    for (bad, needle) in [
        (r#""particles": true, "loop": "loop""#, "no loop"),
        (
            r#""attributes": {"size": {"interpolation": "linear", "keys": [{"t": 0, "v": 1}]}}"#,
            "are for particles",
        ),
    ] {
        let t = format!(
            r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [{{"path": "lane", "seed": 1, "count": 2, "duration": 1, {bad}}}]}}"#
        );
        let (_, _, m) = crowd_refusal(&t);
        assert!(m.contains(needle), "{m}");
    }
}

#[test]
fn usd_primvar_names_are_identifiers_and_distinct() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [{{"path": "lane", "seed": 1, "count": 3, "duration": 1,
            "particles": true, "attributes": {{"a.b": {}, "a_b": {}, "2x": {}}}}}]}}"#,
        still_channel("1"),
        still_channel("[1, 2]"),
        still_channel("3")
    );
    let file = dir.path().join("c.json");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("c.usda");
    run_ok(&[
        "crowd",
        file.to_str().unwrap(),
        "--frames",
        "2",
        "--device",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ]);
    let usda = std::fs::read_to_string(&out).unwrap();
    for decl in [
        "float[] primvars:a_b (",
        "float2[] primvars:a_b_2 (",
        "float[] primvars:_2x (",
    ] {
        assert!(usda.contains(decl), "{decl}");
    }
    assert!(usda.contains("int64[] invisibleIds.timeSamples"));
    // every path 2-D (in the XY plane): the stage is Z-up, whatever `up`
    assert!(usda.contains("upAxis = \"Z\""), "the lane is 2-D");
    // --times: its step is the time codes' rate; --at has no even spacing
    let o = out.to_str().unwrap();
    let f = file.to_str().unwrap();
    run_ok(&[
        "crowd", f, "--times", "1:2:0.25", "--device", "cpu", "-o", o,
    ]);
    let usda = std::fs::read_to_string(&out).unwrap();
    assert!(usda.contains("timeCodesPerSecond = 4\n") && usda.contains("endTimeCode = 4\n"));
    assert!(usda.contains("frames from t = 1 s"));
    let (code, _, err) = {
        let r = bin()
            .args(["crowd", f, "--at", "0,1", "-o", o])
            .output()
            .unwrap();
        (
            r.status.code(),
            (),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        )
    };
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("evenly spaced"), "{err}");
}

/// On the GPU the command writes, frame after frame, what `Gpu::crowd`
/// computes for each time (the crowd's outputs reused between frames).
#[test]
fn the_command_on_the_gpu_writes_each_frame_the_gpu_computes() {
    let Some(gpu) = gpu() else { return };
    let text = run_ok(&[
        "crowd",
        "examples/crowd.json",
        "--device",
        "gpu",
        "--at",
        "0.5,1.25,3",
    ]);
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let cf = crowd::file::load(Path::new("examples/crowd.json"), false).unwrap();
    let up = gpu.upload_crowd(&cf.crowd).unwrap();
    let n = cf.crowd.agents().len();
    let mut compared = 0;
    for (f, t) in [0.5, 1.25, 3.0].into_iter().enumerate() {
        let want = gpu.read_instances(&gpu.crowd(&up, t).unwrap()).unwrap();
        let life = cf.particles_at(t).unwrap();
        for i in (0..n).filter(|&i| life.alive[i]) {
            let r = &rows[f * n + i];
            for c in 0..3 {
                assert_eq!(r[3 + c] as f32, want.values[i][c], "frame {f} agent {i}");
                assert_eq!(r[6 + c] as f32, want.derivs[i][c], "frame {f} agent {i}");
            }
            compared += 1;
        }
    }
    assert!(compared > 500, "{compared}");
    // negative control: the frames differ from one another
    assert_ne!(rows[3][3], rows[n + 3][3]);
}

/// Particles on the GPU: life and attributes come out of the frame's own
/// dispatch (`Gpu::upload_crowd_file`, `read_frame_particles`), against the
/// closed form of linear tracks over the age (one starting at age 0.25);
/// two emitters with different attributes (each NaN where its particles
/// lack it), walkers alive without
/// attributes; positions bit for bit those of the crowd without particles.
#[test]
fn particles_live_and_carry_their_attributes_on_the_gpu() {
    let Some(gpu) = gpu() else { return };
    let text = format!(
        r#"{{"version": 1, "paths": {{{LANE}}}, "emitters": [
           {{"path": "lane", "seed": 5, "count": 300, "particles": true, "start": {{"uniform": [0, 4]}},
             "duration": {{"uniform": [0.5, 2]}},
             "attributes": {{"size": {{"interpolation": "linear", "keys": [{{"t": 0, "v": 2}}, {{"t": 1, "v": 6}}]}}}}}},
           {{"path": "lane", "seed": 7, "count": 200, "particles": true, "start": {{"uniform": [0, 4]}},
             "duration": {{"uniform": [1, 3]}},
             "attributes": {{"color": {{"interpolation": "linear", "keys": [{{"t": 0.25, "v": [1, 0, 0]}}, {{"t": 1, "v": [0, 0, 1]}}]}}}}}},
           {{"path": "lane", "seed": 6, "count": 5, "duration": 3}}]}}"#
    );
    let cf = parse_crowd(&text).unwrap();
    assert_eq!(cf.attributes.len(), 2);
    let agents = cf.crowd.agents().to_vec();
    let mut up = gpu.upload_crowd_file(&cf).unwrap();
    let mut plain = gpu.upload_crowd(&cf.crowd).unwrap();
    assert!(
        gpu.update_agents(&up, &cf.crowd).is_err(),
        "re-upload the file instead"
    );
    let (mut checked, mut near, mut worst, mut control) = (0, 0, 0.0f64, 0.0f64);
    for f in 0..60 {
        let t = -0.5 + f as f64 * 0.1037;
        gpu.crowd_frame(&mut up, t).unwrap();
        let (s, p) = gpu.read_frame_particles(&mut up).unwrap();
        let p = p.expect("particles");
        gpu.crowd_frame(&mut plain, t).unwrap();
        let (s0, none) = gpu.read_frame_particles(&mut plain).unwrap();
        assert!(none.is_none());
        assert!(s == s0, "t = {t}: positions and headings bit for bit");
        assert_eq!(p.width, 4);
        for (i, a) in agents.iter().enumerate() {
            let row = &p.values[i * 4..i * 4 + 4];
            if i >= 500 {
                assert!(p.alive[i] && row.iter().all(|x| x.is_nan()), "walker {i}");
                continue;
            }
            let d = t - a.start;
            if d.abs() < 1e-5 || (d - a.duration).abs() < 1e-5 {
                near += 1;
                continue;
            }
            let alive = d >= 0.0 && d < a.duration;
            assert_eq!(p.alive[i], alive, "agent {i} at {t}");
            if !alive {
                assert!(row.iter().all(|x| x.is_nan()), "dead {i}: {row:?}");
                continue;
            }
            let age = d / a.duration;
            let (want, lacks): (Vec<f64>, &[f32]) = if i < 300 {
                (vec![2.0 + 4.0 * age], &row[1..])
            } else {
                // (its keys start at age 0.25: held before)
                let f = ((age - 0.25) / 0.75).max(0.0);
                (vec![1.0 - f, 0.0, f], &row[..1])
            };
            let got = if i < 300 { &row[..1] } else { &row[1..] };
            // as a fraction of the attribute's extent (size 2..6, colour 0..1)
            let extent = if i < 300 { 4.0 } else { 1.0 };
            for (g, w) in got.iter().zip(&want) {
                worst = worst.max((*g as f64 - w).abs() / extent);
            }
            assert!(lacks.iter().all(|x| x.is_nan()), "agent {i}: {row:?}");
            if i < 300 {
                control = control.max((row[0] as f64 - (2.0 + 4.0 * d)).abs());
            }
            checked += 1;
        }
    }
    println!(
        "{checked} live particles checked, {near} skipped within 1e-5 s of birth or death; worst attribute error {worst:.2e}"
    );
    assert!(checked > 5000, "{checked}");
    assert!(worst <= 6.0 * 4e-7, "{worst:e}");
    assert!(control > 1e-3, "negative control: the age in seconds");
}

/// A crowd file read without a file system (what the browser package
/// does): its references come from a map of names to bytes, and give the
/// crowd that the folder gives; a reference not in the map is an error at
/// its place that names the files given.
#[test]
fn references_can_come_from_memory() {
    let text = std::fs::read_to_string("examples/crowd.json").unwrap();
    let from_dir = parse_in(Path::new("examples"), &text).unwrap();
    let mut files = std::collections::HashMap::new();
    files.insert(
        "walk.json".to_string(),
        std::fs::read("examples/walk.json").unwrap(),
    );
    let from_memory =
        inbetween::crowd::file::parse_with_files("crowd.json", &text, &files).unwrap();
    assert_eq!(from_memory.paths, from_dir.paths);
    assert_eq!(from_memory.crowd.agents(), from_dir.crowd.agents());
    for t in [0.0, 1.3, 4.9] {
        assert_eq!(
            from_memory.crowd.eval_cpu(t).unwrap(),
            from_dir.crowd.eval_cpu(t).unwrap()
        );
    }
    // without the file: an error at the reference, naming what was given
    files.clear();
    files.insert("other.json".to_string(), b"{}".to_vec());
    let e = inbetween::crowd::file::parse_with_files("crowd.json", &text, &files)
        .unwrap_err()
        .to_string();
    let line = text.lines().position(|l| l.contains("walk.json")).unwrap() + 1;
    assert!(e.starts_with(&format!("crowd.json:{line}:")), "{e}");
    assert!(
        e.contains("'walk.json' is not among the files given (other.json)"),
        "{e}"
    );
}
