//! Characters in the crowd (src/crowd/characters.rs): gait that keeps the
//! feet planted, palettes of the three engines against the f64 reference,
//! the crowd file's errors, the GPU frame and the renderer.

mod common;

use glam::DVec3;
use inbetween::cpu::fast::Threads;
use inbetween::crowd::characters::Gait;
use inbetween::crowd::{CrowdFile, file};
use std::path::Path;

const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");

/// The walker's feet (joints 2 and 3 of its skin) and the phases each is
/// on the ground, as scripts/walker_example.py makes them (walk clip).
const FEET: [(usize, (f64, f64)); 2] = [(2, (0.0, 0.6)), (3, (0.5, 1.1))];
/// The walk's stride as the file holds it (its hips' keys are f32).
const WALK_STRIDE: f64 = 1.3f32 as f64;

fn parse(json: &str) -> CrowdFile {
    file::parse("test.json", json, Path::new(EXAMPLES), false).unwrap()
}

/// A crowd of walkers on one path.
fn walkers(path: &str, agents: &str) -> CrowdFile {
    parse(&format!(
        r#"{{"version": 1, "up": [0, 1, 0],
        "characters": {{"w": {{"gltf": "walker.gltf", "clip": "walk", "root": "hips"}}}},
        "paths": {{"p": {path}}},
        "agents": [{agents}]}}"#
    ))
}

/// Where joint `j`'s origin goes under its skinning matrix: the joint's
/// bind position (the inverse of its inverse bind matrix, from the file)
/// through the matrix.
fn joint_at(cf: &CrowdFile, palette: &[[f64; 12]], j: usize) -> DVec3 {
    let ch = &cf.characters.characters[0];
    let bind = ch.skeleton.inverse_bind[j].inverse().w_axis.truncate();
    let m = &palette[j];
    DVec3::new(
        m[0] * bind.x + m[1] * bind.y + m[2] * bind.z + m[3],
        m[4] * bind.x + m[5] * bind.y + m[6] * bind.z + m[7],
        m[8] * bind.x + m[9] * bind.y + m[10] * bind.z + m[11],
    )
}

/// The largest distance a planted foot moves over one contact, as a
/// fraction of the stride, over `frames` (time, gait, palette of the one
/// agent): contacts are runs of frames whose phase is inside a foot's
/// interval less a margin of 0.02 cycles at each end, split where the
/// character turns round (a ping-pong agent at the end of its path turns
/// on the spot: its hips' forward axis flips between two frames).
fn slide(cf: &CrowdFile, frames: &[(f64, Gait, Vec<[f64; 12]>)], stride: f64) -> (f64, usize) {
    let mut worst = 0.0f64;
    let mut contacts = 0;
    for (j, (a, b)) in FEET {
        let inside = |p: f64| {
            let q = if p < a { p + 1.0 } else { p };
            q > a + 0.02 && q < b - 0.02
        };
        let mut start: Option<(DVec3, f64)> = None;
        let mut facing = DVec3::ZERO;
        for (_, g, pal) in frames {
            let f = DVec3::new(pal[0][2], pal[0][6], pal[0][10]);
            if f.dot(facing) < 0.0 {
                start = None;
            }
            facing = f;
            if inside(g.phase) {
                let x = joint_at(cf, pal, j);
                match start {
                    None => {
                        start = Some((x, g.phase));
                        contacts += 1;
                    }
                    Some((x0, _)) => worst = worst.max((x - x0).length() / stride),
                }
            } else {
                start = None;
            }
        }
    }
    (worst, contacts)
}

fn frames_f64(cf: &CrowdFile, times: &[f64]) -> Vec<(f64, Gait, Vec<[f64; 12]>)> {
    times
        .iter()
        .map(|&t| {
            let (p, g) = cf.characters.palettes_f64(&cf.crowd, t).unwrap();
            (t, g[0].unwrap(), p[0].clone())
        })
        .collect()
}

fn frames_f32(cf: &CrowdFile, times: &[f64]) -> Vec<(f64, Gait, Vec<[f64; 12]>)> {
    times
        .iter()
        .map(|&t| {
            let (p, g) = cf
                .characters
                .palettes_f32(&cf.crowd, t, Threads::One)
                .unwrap();
            let g = Gait {
                phase: g[0][0] as f64,
                speed: g[0][1] as f64,
                weight: g[0][2] as f64,
            };
            (t, g, p[0].iter().map(|m| m.map(f64::from)).collect())
        })
        .collect()
}

const STRAIGHT: &str =
    r#"{"interpolation": "linear", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1, "v": [16, 0, 6]}]}"#;

#[test]
fn planted_feet_stay_put_at_constant_speed_and_eased_on_the_cpu() {
    let times: Vec<f64> = (0..2400).map(|k| 0.2 + k as f64 / 160.0).collect();
    for (agent, what) in [
        (
            r#"{"path": "p", "speed": 1.0, "character": "w"}"#,
            "constant",
        ),
        (
            r#"{"path": "p", "duration": 14, "profile": "ease-sine", "character": "w"}"#,
            "eased",
        ),
        (
            r#"{"path": "p", "duration": 6, "profile": "ease:0.3,0.7", "loop": "ping-pong", "character": "w"}"#,
            "ping-pong",
        ),
    ] {
        let cf = walkers(STRAIGHT, agent);
        let (s64, n) = slide(&cf, &frames_f64(&cf, &times), WALK_STRIDE);
        let (s32, _) = slide(&cf, &frames_f32(&cf, &times), WALK_STRIDE);
        println!(
            "{what}: {n} contacts, planted feet move {s64:.2e} (f64), {s32:.2e} (f32) of the stride"
        );
        assert!(n >= 8, "{what}: {n} contacts");
        assert!(s64 < 0.01 && s32 < 0.01, "{what}: {s64} {s32}");
    }
}

#[test]
fn a_clip_at_its_own_rate_slides() {
    // the negative control: the clip's phase from the clock (one cycle a
    // second, the clip's own rate) instead of the distance
    let cf = walkers(
        STRAIGHT,
        r#"{"path": "p", "duration": 14, "profile": "ease-sine", "character": "w"}"#,
    );
    let ch = &cf.characters.characters[0];
    let times: Vec<f64> = (0..2000).map(|k| 0.5 + k as f64 / 160.0).collect();
    let frames: Vec<_> = times
        .iter()
        .map(|&t| {
            let g = Gait {
                phase: t.rem_euclid(1.0),
                speed: 0.0,
                weight: 0.0,
            };
            let (p, h) = cf.crowd.reference(0, t, None);
            let pal = ch
                .palette_f64(&g, p.truncate(), h.truncate(), DVec3::Y)
                .unwrap();
            (t, g, pal)
        })
        .collect();
    let (s, n) = slide(&cf, &frames, WALK_STRIDE);
    println!("clock rate: {n} contacts, feet slide {s:.3} of the stride");
    assert!(s > 0.1, "{s}");
}

/// Gaits and palettes of a GPU frame at each of `times` (one agent).
fn frames_gpu(
    gpu: &inbetween::gpu::Gpu,
    cf: &CrowdFile,
    times: &[f64],
) -> Vec<(f64, Gait, Vec<[f64; 12]>)> {
    let mut gc = gpu.upload_crowd_file(cf).unwrap();
    let chars = gpu.upload_characters(cf, &mut gc).unwrap();
    times
        .iter()
        .map(|&t| {
            gpu.characters_frame(&mut gc, &chars, t).unwrap();
            let pal = gpu.read_character_palettes(&chars).unwrap();
            let g = gpu.read_gaits(&gc, cf).unwrap()[0];
            let g = Gait {
                phase: g[0] as f64,
                speed: g[1] as f64,
                weight: 0.0,
            };
            (t, g, pal[0].iter().map(|m| m.map(f64::from)).collect())
        })
        .collect()
}

#[test]
fn planted_feet_stay_put_on_the_gpu() {
    let Some(gpu) = common::gpu() else { return };
    let times: Vec<f64> = (0..600).map(|k| 0.3 + k as f64 / 48.0).collect();
    for (agent, what) in [
        (
            r#"{"path": "p", "speed": 1.0, "character": "w"}"#,
            "constant",
        ),
        (
            r#"{"path": "p", "duration": 14, "profile": "ease-sine", "character": "w"}"#,
            "eased",
        ),
    ] {
        let cf = walkers(STRAIGHT, agent);
        let frames = frames_gpu(&gpu, &cf, &times);
        let (s, n) = slide(&cf, &frames, WALK_STRIDE);
        println!("gpu {what}: {n} contacts, planted feet move {s:.2e} of the stride");
        assert!(n >= 8, "{what}: {n} contacts");
        assert!(s < 0.01, "{what}: {s}");
    }
}

/// A thousand characters: walk and run blended by speed, on 2-D and 3-D
/// paths, with offsets, every profile and loop mode. (The 3-D paths lie
/// flat: a lane beside a path that climbs while it turns is right to first
/// order in its offset, a limit of the crowd's lanes, not of the
/// characters: tests/lanes.rs.)
fn thousand() -> CrowdFile {
    parse(
        r#"{"version": 1, "up": [0, 1, 0], "table": 1024,
        "characters": {
            "w": {"gltf": "walker.gltf", "clip": "walk", "blend": {"clip": "run", "from_speed": 1.5, "to_speed": 2.5}},
            "big": {"gltf": "walker.gltf", "clip": "walk", "gait_speed": 1.2, "scale": 1.8, "forward": [0, 0, 1]}},
        "paths": {
            "ring": {"interpolation": "catmull-rom", "keys": [{"t": 0, "v": [4, 0, 0]}, {"t": 1, "v": [0, 0, 4]}, {"t": 2, "v": [-4, 0, 0]}, {"t": 3, "v": [0, 0, -4]}, {"t": 4, "v": [4, 0, 0]}]},
            "flat": {"interpolation": "kochanek-bartels", "keys": [{"t": 0, "v": [0, 0]}, {"t": 1, "v": [4.5, 1.5], "tension": 0.3}, {"t": 2, "v": [2, 6]}, {"t": 3, "v": [-2.5, 3]}]},
            "line": {"interpolation": "linear", "keys": [{"t": 0, "v": [-5, 0, -5]}, {"t": 1, "v": [5, 0, -2.5]}]}
        },
        "emitters": [
            {"path": {"ring": 2, "flat": 1, "line": 1}, "seed": 11, "count": 1000,
             "start": {"uniform": [-30, 5]}, "speed": {"uniform": [0.7, 3.3]},
             "offset": {"uniform": [-0.3, 0.3]}, "profile": {"constant": 2, "ease-sine": 1, "ease:0.2,0.8": 1},
             "loop": "loop", "character": {"w": 3, "big": 1}},
            {"path": "ring", "seed": 12, "count": 40, "start": {"uniform": [-8, 8]}, "duration": {"uniform": [12, 30]},
             "loop": "ping-pong", "profile": "ease-sine", "character": "w"},
            {"path": "line", "seed": 13, "count": 40, "start": {"uniform": [-8, 8]}, "duration": {"uniform": [6, 12]},
             "character": "big"}
        ]}"#,
    )
}

/// The largest distance between where two sets of palettes put the
/// characters' mesh vertices (each by its four influences, from the
/// file), over each character's height.
fn palette_error(a: &[Vec<[f64; 12]>], b: &[Vec<[f32; 12]>], cf: &CrowdFile) -> f64 {
    let mut worst = 0.0f64;
    for (c, (pa, pb)) in a.iter().zip(b).enumerate() {
        assert_eq!(pa.len(), pb.len());
        let ch = &cf.characters.characters[c];
        let mesh = ch.mesh.as_ref().unwrap();
        let j = ch.skeleton.joints.len();
        let skin = |pal: &[[f64; 12]], v: usize| -> DVec3 {
            let x = DVec3::from_array(mesh.positions[v].map(f64::from));
            let mut out = DVec3::ZERO;
            for k in 0..4 {
                let m = &pal[mesh.joints[v][k] as usize];
                let w = mesh.weights[v][k] as f64;
                out += w * DVec3::new(
                    m[0] * x.x + m[1] * x.y + m[2] * x.z + m[3],
                    m[4] * x.x + m[5] * x.y + m[6] * x.z + m[7],
                    m[8] * x.x + m[9] * x.y + m[10] * x.z + m[11],
                );
            }
            out
        };
        for (x, y) in pa.chunks(j).zip(pb.chunks(j)) {
            let y: Vec<[f64; 12]> = y.iter().map(|m| m.map(f64::from)).collect();
            for v in 0..mesh.positions.len() {
                worst = worst.max((skin(x, v) - skin(&y, v)).length() / ch.height);
            }
        }
    }
    worst
}

/// The f64 palettes of the characters' agents placed at `samples`'
/// positions and headings (an engine's frame) with their f64 gaits, or at
/// the engine's phases where `phases` gives them.
fn placed_f64(
    cf: &CrowdFile,
    t: f64,
    samples: &inbetween::Samples,
    phases: Option<&[[f32; 3]]>,
) -> Vec<Vec<[f64; 12]>> {
    let chars = &cf.characters;
    chars
        .agents_of()
        .iter()
        .enumerate()
        .map(|(c, list)| {
            let ch = &chars.characters[c];
            list.iter()
                .flat_map(|&i| {
                    let i = i as usize;
                    let mut g = chars.gait_f64(&cf.crowd, i, t);
                    if let Some(p) = phases {
                        g.phase = p[i][0] as f64;
                    }
                    let p = glam::Vec4::from_array(samples.values[i])
                        .as_dvec4()
                        .truncate();
                    let h = glam::Vec4::from_array(samples.derivs[i])
                        .as_dvec4()
                        .truncate();
                    let up = inbetween::crowd::characters::CrowdCharacters::world_up(&cf.crowd, i);
                    ch.palette_f64(&g, p, h, up).unwrap()
                })
                .collect()
        })
        .collect()
}

#[test]
fn palettes_of_a_thousand_agents_match_the_reference_on_cpu_and_gpu() {
    let cf = thousand();
    let n = cf.crowd.agents().len();
    assert!(cf.characters.of_agent.iter().all(Option::is_some));
    let gpu = common::gpu();
    let mut up = gpu.as_ref().map(|g| {
        let mut gc = g.upload_crowd_file(&cf).unwrap();
        let ch = g.upload_characters(&cf, &mut gc).unwrap();
        (gc, ch)
    });
    for t in [0.0, 3.7, 11.25, 27.9] {
        let (reference, gaits) = cf.characters.palettes_f64(&cf.crowd, t).unwrap();
        let (mirror, mirror_gaits) = cf
            .characters
            .palettes_f32(&cf.crowd, t, Threads::All)
            .unwrap();
        let cpu = cf.crowd.eval_cpu(t).unwrap();
        // the palette pass: gait, pose and placement at the engine's own
        // positions and headings
        let e32 = palette_error(&placed_f64(&cf, t, &cpu, None), &mirror, &cf);
        // end to end, the path's f32 error included
        let all32 = palette_error(&reference, &mirror, &cf);
        let mut phase = 0.0f64;
        for i in 0..n {
            let g = gaits[i].unwrap();
            let d = (g.phase - mirror_gaits[i][0] as f64).abs();
            phase = phase.max(d.min(1.0 - d));
        }
        println!(
            "t = {t}: f32 mirror within {e32:.2e} of the height at its positions ({all32:.2e} end to end), phases within {phase:.2e} cycles"
        );
        assert!(e32 < 1e-5, "{e32}");
        assert!(all32 < 5e-5, "{all32}");
        assert!(phase < 1e-5, "{phase}");
        if let (Some(g), Some((gc, ch))) = (&gpu, up.as_mut()) {
            g.characters_frame(gc, ch, t).unwrap();
            let got = g.read_character_palettes(ch).unwrap();
            let frame = g.read_frame(gc).unwrap();
            let gg = g.read_gaits(gc, &cf).unwrap();
            // (at the GPU's phases too: Mesa simplifies the two-float sum
            // of the frame time and the start, so lavapipe's τ is a few
            // f32 rounding steps of the time since the start off)
            let e = palette_error(&placed_f64(&cf, t, &frame, Some(&gg)), &got, &cf);
            let all = palette_error(&reference, &got, &cf);
            let mut phase = 0.0f64;
            for i in 0..n {
                let d = (gaits[i].unwrap().phase - gg[i][0] as f64).abs();
                phase = phase.max(d.min(1.0 - d));
            }
            println!(
                "t = {t}: GPU within {e:.2e} of the height at its positions and phases ({all:.2e} end to end), phases within {phase:.2e} cycles"
            );
            assert!(phase < 2e-5, "{phase}");
            assert!(e < 1e-5, "{e}");
            assert!(all < 5e-5, "{all}");
            // negative control: the reference 0.1 s later
            let (later, _) = cf.characters.palettes_f64(&cf.crowd, t + 0.1).unwrap();
            let off = palette_error(&later, &got, &cf);
            assert!(off > 1e-2, "{off}");
        }
    }
}

/// The characters' positions against the truth (tests/common/truth.rs:
/// each lane's own length by quadrature, its inverse by root finding) on
/// the GPU and the CPU.
#[test]
fn character_positions_match_the_truth() {
    let cf = thousand();
    let c = &cf.crowd;
    let t = 9.5;
    let cpu = c.eval_cpu(t).unwrap();
    let gpu = common::gpu().map(|g| {
        let mut gc = g.upload_crowd_file(&cf).unwrap();
        let ch = g.upload_characters(&cf, &mut gc).unwrap();
        g.characters_frame(&mut gc, &ch, t).unwrap();
        g.read_frame(&mut gc).unwrap()
    });
    let (mut worst, mut worst_gpu, mut control) = (0.0f64, 0.0f64, f64::INFINITY);
    for i in (0..c.agents().len()).step_by(7) {
        let a = c.agents()[i];
        let path = &c.paths()[a.path as usize];
        let axis = if path.dim() == 2 { DVec3::Z } else { c.up() };
        let truth = common::truth::Truth::narrowed(
            path,
            a.offset,
            axis,
            c.lanes()[a.path as usize].as_ref(),
        );
        let (tau, _) = inbetween::crowd::Crowd::tau(&a, t);
        let s = c.profiles()[a.profile as usize].sigma(tau);
        let want = truth.point(s);
        let l = truth.length();
        let got = glam::Vec4::from_array(cpu.values[i]).as_dvec4();
        worst = worst.max((got - want).length() / l);
        if let Some(f) = &gpu {
            let got = glam::Vec4::from_array(f.values[i]).as_dvec4();
            worst_gpu = worst_gpu.max((got - want).length() / l);
        }
        // negative control: the path's own point at that distance, not the lane's
        if a.offset.abs() > 0.1 {
            let p = common::truth::Truth::new(path).point(s);
            control = control.min((p - want).length() / l);
        }
    }
    println!(
        "positions within {worst:.2e} (CPU), {worst_gpu:.2e} (GPU) of the lane's length; the path instead of the lane: > {control:.2e}"
    );
    assert!(worst < 2e-6 && worst_gpu < 2e-6, "{worst} {worst_gpu}");
    assert!(control > 1e-3, "{control}");
}

/// The gait against the truth: the distance walked by the truth's own
/// length (quadrature, tests/common/truth.rs) and the profile's closed
/// form, over the stride, is the phase; the speed the truth's length over
/// the duration times the profile's rate.
#[test]
fn gait_follows_the_distance_walked() {
    let cf = walkers(
        r#"{"interpolation": "catmull-rom", "keys": [{"t": 0, "v": [0, 0, 0]}, {"t": 1, "v": [5, 0, 2]}, {"t": 2, "v": [7, 0, 8]}, {"t": 3, "v": [2, 0, 11]}]}"#,
        r#"{"path": "p", "duration": 9, "profile": "ease-sine", "loop": "ping-pong", "character": "w"},
           {"path": "p", "duration": 7, "loop": "loop", "character": "w"}"#,
    );
    let truth = common::truth::Truth::new(&cf.crowd.paths()[0]);
    let l = truth.length();
    let gpu = common::gpu();
    let mut up = gpu.as_ref().map(|g| {
        let mut gc = g.upload_crowd_file(&cf).unwrap();
        let ch = g.upload_characters(&cf, &mut gc).unwrap();
        (gc, ch)
    });
    let (mut worst, mut worst_gpu, mut worst_speed) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..200 {
        let t = 0.13 + k as f64 * 0.211;
        let ease =
            |x: f64| ((std::f64::consts::PI * x - std::f64::consts::FRAC_PI_2).sin() + 1.0) / 2.0;
        let ease_rate = |x: f64| {
            std::f64::consts::FRAC_PI_2
                * (std::f64::consts::PI * x - std::f64::consts::FRAC_PI_2).cos()
        };
        // agent 0: ping-pong eased, 9 s a leg
        let u = t / 9.0;
        let (n, f) = (u.floor(), u - u.floor());
        let walked0 = l * (n + ease(f));
        let speed0 = l / 9.0 * ease_rate(if n as i64 % 2 == 0 { f } else { 1.0 - f });
        // agent 1: looping at constant speed, 7 s a pass
        let walked1 = l * t / 7.0;
        let wanted = [
            (walked0 / WALK_STRIDE).rem_euclid(1.0),
            (walked1 / WALK_STRIDE).rem_euclid(1.0),
        ];
        let gpu_gaits = match (&gpu, up.as_mut()) {
            (Some(g), Some((gc, ch))) => {
                g.characters_frame(gc, ch, t).unwrap();
                Some(g.read_gaits(gc, &cf).unwrap())
            }
            _ => None,
        };
        for (i, want) in wanted.iter().enumerate() {
            let g = cf.characters.gait_f64(&cf.crowd, i, t);
            let d = (g.phase - want).abs();
            worst = worst.max(d.min(1.0 - d));
            if i == 0 {
                worst_speed = worst_speed.max((g.speed - speed0).abs());
            }
            if let Some(gg) = &gpu_gaits {
                let d = (gg[i][0] as f64 - want).abs();
                worst_gpu = worst_gpu.max(d.min(1.0 - d));
            }
        }
    }
    println!(
        "phase off the truth's: f64 {worst:.2e}, GPU {worst_gpu:.2e} cycles; speed {worst_speed:.2e}"
    );
    // (the crate's lengths are within 1e-9 of the path's; 1e-7 cycles is
    // 1.3e-7 m of stride)
    assert!(worst < 1e-7, "{worst}");
    assert!(worst_speed < 1e-7, "{worst_speed}");
    if gpu.is_some() {
        assert!(worst_gpu < 2e-5, "{worst_gpu}");
    }
}

const W: u32 = 640;
const H: u32 = 480;

/// Eight walkers on parallel straight lanes (2 m apart, walking +X at
/// different speeds and starts) and one agent drawn as an arrowhead.
fn lanes() -> CrowdFile {
    let mut paths = vec![];
    let mut agents = vec![];
    for k in 0..8 {
        let z = -7.0 + 2.0 * k as f64;
        paths.push(format!(
            r#""l{k}": {{"interpolation": "linear", "keys": [{{"t": 0, "v": [-10, 0, {z}]}}, {{"t": 1, "v": [10, 0, {z}]}}]}}"#
        ));
        agents.push(format!(
            r#"{{"path": "l{k}", "speed": {}, "start": {}, "loop": "ping-pong", "character": "w"}}"#,
            1.0 + 0.2 * k as f64,
            -(k as f64) * 1.7
        ));
    }
    paths.push(r#""a": {"interpolation": "linear", "keys": [{"t": 0, "v": [-10, 0, 9]}, {"t": 1, "v": [10, 0, 9]}]}"#.into());
    agents.push(r#"{"path": "a", "speed": 1.5, "loop": "ping-pong"}"#.into());
    parse(&format!(
        r#"{{"version": 1, "up": [0, 1, 0],
        "characters": {{"w": {{"gltf": "walker.gltf"}}}},
        "paths": {{{}}}, "agents": [{}]}}"#,
        paths.join(", "),
        agents.join(", ")
    ))
}

fn renderer(
    g: &inbetween::gpu::Gpu,
    cf: &CrowdFile,
) -> (
    inbetween::gpu::GpuCrowd,
    inbetween::gpu::GpuCharacters,
    inbetween::render::Renderer,
) {
    let mut gc = g.upload_crowd_file(cf).unwrap();
    let ch = g.upload_characters(cf, &mut gc).unwrap();
    let view = inbetween::render::View {
        tilt: 50.0,
        paths: false,
        ..inbetween::render::View::new(W, H)
    };
    let mut r = inbetween::render::Renderer::new(g, &cf.crowd, view).unwrap();
    r.set_characters(g, cf, &ch).unwrap();
    (gc, ch, r)
}

/// Compute (path and palette passes) and draw in one encoder and one
/// submission.
fn draw_frame(
    g: &inbetween::gpu::Gpu,
    (gc, ch, r): &mut (
        inbetween::gpu::GpuCrowd,
        inbetween::gpu::GpuCharacters,
        inbetween::render::Renderer,
    ),
    t: f64,
) -> Vec<u8> {
    let mut enc = g.device().create_command_encoder(&Default::default());
    g.encode_characters(gc, ch, &mut enc, t).unwrap();
    r.draw(&mut enc, gc.instances().unwrap());
    g.queue().submit([enc.finish()]);
    r.read_pixels(g).unwrap()
}

fn pixel(img: &[u8], x: i64, y: i64) -> Option<[u8; 4]> {
    if x < 0 || y < 0 || x >= W as i64 || y >= H as i64 {
        return None;
    }
    let k = 4 * (y as usize * W as usize + x as usize);
    Some([img[k], img[k + 1], img[k + 2], img[k + 3]])
}

/// Pixels of the walker's colour (its material: blue the largest) within
/// `r` px of `p`.
fn blue_near(img: &[u8], p: glam::DVec2, r: i64) -> usize {
    let mut n = 0;
    for dy in -r..=r {
        for dx in -r..=r {
            if let Some(c) = pixel(img, p.x as i64 + dx, p.y as i64 + dy) {
                if c[2] > 100 && c[2] > c[0] + 40 && c != inbetween::render::BACKGROUND {
                    n += 1;
                }
            }
        }
    }
    n
}

#[test]
fn every_character_is_drawn_around_its_true_position() {
    let Some(g) = common::gpu() else { return };
    let cf = lanes();
    let mut st = renderer(&g, &cf);
    for t in [0.5, 4.0, 9.25] {
        let img = draw_frame(&g, &mut st, t);
        let cam = *st.2.camera();
        // a character 1.6 units tall covers about this many pixels upright
        let tall = 1.6 * cam.pixels_per_unit * 50f64.to_radians().sin();
        for i in 0..8 {
            let a = cf.crowd.agents()[i];
            let path = &cf.crowd.paths()[a.path as usize];
            let truth = common::truth::Truth::new(path);
            let (tau, _) = inbetween::crowd::Crowd::tau(&a, t);
            let foot = truth.point(tau);
            let body = foot + DVec3::Y.extend(0.0) * 1.0;
            let at = cam.project(body);
            let n = blue_near(&img, at, (0.25 * tall) as i64);
            assert!(
                n > 10,
                "t = {t}: agent {i} at {at}: {n} pixels of its colour"
            );
            // negative control: 3 units along its lane, nobody (where no
            // other walker is within 1.5 units along x)
            for side in [-3.0, 3.0] {
                let p = body + DVec3::X.extend(0.0) * side;
                let crowded = (0..8).any(|j| {
                    let b = cf.crowd.agents()[j];
                    let (tb, _) = inbetween::crowd::Crowd::tau(&b, t);
                    let q = common::truth::Truth::new(&cf.crowd.paths()[j]).point(tb);
                    j != i && (q.x - p.x).abs() < 1.5
                });
                let m = blue_near(&img, cam.project(p), 2);
                assert!(
                    crowded || m == 0,
                    "t = {t}: {m} pixels {side} from agent {i}"
                );
            }
        }
        // the agent without a character is an arrowhead, not the walker
        let a = cf.crowd.agents()[8];
        let (tau, _) = inbetween::crowd::Crowd::tau(&a, t);
        let p = common::truth::Truth::new(&cf.crowd.paths()[8]).point(tau);
        let at = cam.project(p);
        let lit = (-4..=4)
            .flat_map(|dy| (-4..=4).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| {
                pixel(&img, at.x as i64 + dx, at.y as i64 + dy)
                    .is_some_and(|c| c != inbetween::render::BACKGROUND)
            })
            .count();
        // (and nothing a body's height above it, where a walker's head is)
        let above = (-3..=3)
            .filter(|&dx| {
                pixel(&img, at.x as i64 + dx, (at.y - 0.8 * tall) as i64)
                    .is_some_and(|c| c != inbetween::render::BACKGROUND)
            })
            .count();
        assert!(
            lit > 3 && above == 0,
            "arrowhead at {at}: {lit} lit, {above} above"
        );
    }
}

/// A frame of characters creates no buffer (wgpu's counters) and reads
/// nothing back; compute and draw in one submission equal two; another
/// time, the negative control, differs.
#[test]
fn a_frame_of_characters_makes_no_buffer_and_one_submission_equals_two() {
    let Some(g) = common::gpu() else { return };
    let cf = lanes();
    let mut st = renderer(&g, &cf);
    let one = draw_frame(&g, &mut st, 3.3);
    let dev = g.device().clone();
    dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let count = || {
        let k = dev.get_internal_counters();
        (k.hal.buffers.read(), k.hal.buffer_memory.read())
    };
    let before = count();
    for f in 0..10 {
        let (gc, ch, r) = &mut st;
        let mut enc = dev.create_command_encoder(&Default::default());
        g.encode_characters(gc, ch, &mut enc, 3.3 + f as f64 / 30.0)
            .unwrap();
        r.draw(&mut enc, gc.instances().unwrap());
        g.queue().submit([enc.finish()]);
    }
    dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let after = count();
    println!("buffers (live, bytes) before {before:?}, after 10 frames of characters {after:?}");
    assert!(before.0 > 0, "wgpu's counters count");
    assert_eq!(before, after, "a frame of characters created buffers");
    let _ = g.read_frame(&mut st.0).unwrap();
    assert!(
        count().0 > after.0,
        "negative control: a readback's staging buffer is counted"
    );
    // two submissions: compute, then draw
    let (gc, ch, r) = &mut st;
    g.characters_frame(gc, ch, 3.3).unwrap();
    let mut enc = dev.create_command_encoder(&Default::default());
    r.draw(&mut enc, gc.instances().unwrap());
    g.queue().submit([enc.finish()]);
    let two = r.read_pixels(&g).unwrap();
    assert!(
        one == two,
        "one submission, two submissions: the same image"
    );
    assert!(
        draw_frame(&g, &mut st, 3.4) != one,
        "negative control: another time"
    );
}

/// The crowd file's errors for characters, each at its place in the file.
#[test]
fn crowd_file_errors_for_characters_name_their_place() {
    let file = |character: &str, agent: &str| {
        format!(
            "{{\"version\": 1,\n\"characters\": {{\"w\": {character}}},\n\"paths\": {{\"p\": {{\"interpolation\": \"linear\", \"keys\": [{{\"t\": 0, \"v\": [0, 0, 0]}}, {{\"t\": 1, \"v\": [5, 0, 0]}}]}},\n  \"x\": {{\"interpolation\": \"linear\", \"keys\": [{{\"t\": 0, \"v\": 0}}, {{\"t\": 1, \"v\": 5}}]}}}},\n\"agents\": [{agent}]}}"
        )
    };
    let ok_agent = r#"{"path": "p", "speed": 1, "character": "w"}"#;
    let cases = [
        (
            r#"{"gltf": "walker.gltf", "clip": "skip"}"#,
            ok_agent,
            "test.json:2:21: character 'w': no clip 'skip' (the file has: walk, run)",
        ),
        (
            r#"{"gltf": "walker.gltf", "skin": 3}"#,
            ok_agent,
            "test.json:2:21: character 'w': skin 3: the file has 1 skins",
        ),
        (
            r#"{"gltf": "walker.gltf", "stride": 0}"#,
            ok_agent,
            "test.json:2:21: character 'w': stride 0 is not a number > 0",
        ),
        (
            r#"{"gltf": "walker.gltf", "stride": -1.3}"#,
            ok_agent,
            "test.json:2:21: character 'w': stride -1.3 is not a number > 0",
        ),
        (
            r#"{"gltf": "walker.gltf", "stride": 1, "gait_speed": 1}"#,
            ok_agent,
            "give a stride or a gait_speed, not both",
        ),
        (
            r#"{"gltf": "walker.gltf", "root": "tail"}"#,
            ok_agent,
            "root 'tail' is not a joint of skin 0 or above one",
        ),
        (
            r#"{"gltf": "walker.gltf", "forward": [0, 1, 0]}"#,
            ok_agent,
            "forward [0, 1, 0] is zero, not finite or along up [0, 1, 0]",
        ),
        (
            r#"{"gltf": "walker.gltf", "blend": {"clip": "run", "from_speed": 3, "to_speed": 2}}"#,
            ok_agent,
            "blend from_speed 3 and to_speed 2",
        ),
        (
            r#"{"gltf": "walker.gltf", "clip": "run", "rate": 1}"#,
            ok_agent,
            "test.json:2:65: character 'w': unknown field `rate`",
        ),
        (
            r#"{"gltf": "walker.gltf"}"#,
            r#"{"path": "p", "speed": 1, "character": "v"}"#,
            "test.json:5:12: agent 0: no character 'v' (the file has: w)",
        ),
        (
            r#"{"gltf": "walker.gltf"}"#,
            r#"{"path": "x", "speed": 1, "character": "w"}"#,
            "agent 0: character 'w' on path 'x', which has 1 component: characters walk 2-D and 3-D paths",
        ),
    ];
    for (character, agent, want) in cases {
        let src = file(character, agent);
        let e = file::parse("test.json", &src, Path::new(EXAMPLES), false)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        println!("{e}");
        assert!(e.contains(want), "wanted '{want}', got '{e}'");
    }
    // a glTF outside the crowd file's folder is refused (from tests/, the
    // examples' walker is outside)
    let src = file(r#"{"gltf": "../examples/walker.gltf"}"#, ok_agent);
    let e = file::parse(
        "test.json",
        &src,
        &Path::new(EXAMPLES).join("../tests"),
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("test.json:2:21: character 'w': reference '../examples/walker.gltf' leads out of the crowd file's folder"),
        "{e}"
    );
    // particles are not characters
    let src = file(r#"{"gltf": "walker.gltf"}"#, ok_agent).replace(
        "\"agents\"",
        "\"emitters\": [{\"path\": \"p\", \"seed\": 1, \"count\": 2, \"particles\": true, \"duration\": 1, \"character\": \"w\"}], \"agents\"",
    );
    let e = file::parse("test.json", &src, Path::new(EXAMPLES), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("particles are not characters"), "{e}");
    // version 1 files without characters are unchanged: the examples load
    let cf = file::load(&Path::new(EXAMPLES).join("crowd.json"), false).unwrap();
    assert!(!cf.characters.any());
}

/// `inbetween crowd FILE` with characters: the table's gait columns are
/// the library's (f32 mirror on the CPU), NaN for the agent without a
/// character; `--render` draws them.
#[test]
fn the_crowd_command_writes_gait_columns_and_renders_characters() {
    let file = format!("{EXAMPLES}/characters.json");
    let out = common::run_ok(&[
        "crowd", &file, "--times", "0:2:1", "--device", "cpu", "--format", "csv",
    ]);
    let mut lines = out.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &head[head.len() - 4..],
        ["character", "clip", "phase", "blend"]
    );
    let cf = file::load(Path::new(&file), false).unwrap();
    let n = cf.crowd.agents().len();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3 * n);
    for r in &rows {
        let (t, i) = (r[1], r[2] as usize);
        let g = cf.characters.gaits_f32(&cf.crowd, t).unwrap()[i];
        let k = r.len() - 4;
        match cf.characters.of_agent[i] {
            Some(c) => {
                assert_eq!(r[k], c as f64);
                assert_eq!(r[k + 2] as f32, g[0], "agent {i} at {t}");
                assert_eq!(r[k + 3] as f32, g[2]);
            }
            None => assert!(r[k..].iter().all(|x| x.is_nan()), "agent {i}"),
        }
    }
    if common::gpu().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("inbetween-characters-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gif = dir.join("crowd.gif");
    let said = common::run_ok(&[
        "crowd",
        &file,
        "--times",
        "0:1:0.25",
        "--render",
        gif.to_str().unwrap(),
        "--size",
        "320x240",
    ]);
    assert!(said.contains("5 frame(s), 320x240"), "{said}");
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a"));
    std::fs::remove_dir_all(&dir).ok();
}

/// On a curve the feet stay planted to first order: the character turns
/// with the path's heading while a planted foot stands off its hips, so a
/// contact slides by about the curvature times the foot's reach squared
/// (a radius-10 ring: measured, bounded at 2% of the stride; a straight
/// path: 1e-14, above).
#[test]
fn on_a_curve_planted_feet_slide_by_the_turn_alone() {
    let keys: Vec<String> = (0..=16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            format!(
                r#"{{"t": {k}, "v": [{}, 0, {}]}}"#,
                10.0 * a.cos(),
                10.0 * a.sin()
            )
        })
        .collect();
    let path = format!(
        r#"{{"interpolation": "catmull-rom", "keys": [{}]}}"#,
        keys.join(", ")
    );
    let cf = walkers(
        &path,
        r#"{"path": "p", "speed": 1.3, "loop": "loop", "character": "w"}"#,
    );
    let times: Vec<f64> = (0..1600).map(|k| 0.2 + k as f64 / 100.0).collect();
    let (s, n) = slide(&cf, &frames_f64(&cf, &times), WALK_STRIDE);
    println!("radius-10 ring: {n} contacts, planted feet move {s:.2e} of the stride");
    assert!(n >= 8 && s < 0.02, "{n} {s}");
}

/// A crowd of characters drawn without its characters: every agent an
/// arrowhead, the stopped ones too (their instances' third vec4 is a gait,
/// not a particle's life).
#[test]
fn without_set_characters_every_agent_is_an_arrowhead() {
    let Some(g) = common::gpu() else { return };
    let cf = walkers(
        STRAIGHT,
        r#"{"path": "p", "duration": 5, "character": "w"}"#,
    );
    let mut gc = g.upload_crowd_file(&cf).unwrap();
    let view = inbetween::render::View {
        paths: false,
        ..inbetween::render::View::new(W, H)
    };
    let r = inbetween::render::Renderer::new(&g, &cf.crowd, view).unwrap();
    let mut lit_at = |t: f64| {
        let mut enc = g.device().create_command_encoder(&Default::default());
        g.encode_frame(&mut gc, &mut enc, t).unwrap();
        r.draw(&mut enc, gc.instances().unwrap());
        g.queue().submit([enc.finish()]);
        let img = r.read_pixels(&g).unwrap();
        assert!(gc.instances().unwrap().has_gait());
        img.chunks(4)
            .filter(|p| *p != inbetween::render::BACKGROUND)
            .count()
    };
    // walking, then stopped at the end of its path (its rate is 0)
    let (walking, stopped) = (lit_at(2.0), lit_at(9.0));
    println!("lit pixels: walking {walking}, stopped {stopped}");
    assert!(walking > 5 && stopped > 5, "{walking} {stopped}");
}
