//! Crowds: every agent's position and heading at a frame time, GPU and CPU
//! against the f64 reference, with a negative control.

mod common;
use common::*;
use inbetween::arclen::ArcTable;
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::gpu::ChunkLimits;
use inbetween::{Error, Interpolation, Profile, Track};
use rand::Rng;

/// Headings against the exact walk's: the direction turns with the
/// curvature, so at a tight turn a position off by δ along the path turns
/// the heading by κδ.
const HEADING_TOL: f64 = 3e-3;

fn crowd(seed: u64, agents: usize, paths: usize) -> Crowd {
    let mut r = rng(seed);
    let mut tracks = vec![];
    for interp in [
        Interpolation::CatmullRom,
        Interpolation::KochanekBartels,
        Interpolation::Bezier,
    ] {
        tracks.extend(gpu_tracks(&mut r, interp, paths / 3, 8));
    }
    let profiles = vec![
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.25,
            ease_out: 0.75,
        },
    ];
    let agents = (0..agents)
        .map(|_| Agent {
            path: r.random_range(0..tracks.len() as u32),
            profile: r.random_range(0..3),
            start: r.random_range(-5.0..5.0),
            duration: r.random_range(0.5..4.0),
            offset: 0.0,
            loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong][r.random_range(0..3)],
        })
        .collect();
    Crowd::new(tracks, profiles, agents).unwrap()
}

/// Worst (position, heading) error against the exact walk: position relative
/// to max(L, extent) of the path (a fifth of it on 1-component paths).
fn errors(c: &Crowd, tracks: &[Track], out: &inbetween::Samples, time: f64) -> (f64, f64) {
    let tables: Vec<ArcTable> = tracks.iter().map(ArcTable::exact).collect();
    let (mut wp, mut wh) = (0.0f64, 0.0f64);
    let probe = Crowd::with_table(
        tracks.to_vec(),
        c.profiles().to_vec(),
        c.agents().to_vec(),
        c.table(),
        c.newton(),
    )
    .unwrap();
    for i in 0..c.agents().len() {
        let a = c.agents()[i];
        let tab = &tables[a.path as usize];
        let (p, h) = probe.reference(i, time, Some(tab));
        let scale = tab
            .length()
            .max(tracks[a.path as usize].extent())
            .max(f64::MIN_POSITIVE);
        let e = maxdiff(glam::Vec4::from_array(out.values[i]).as_dvec4(), p) / scale;
        // a 1-component track that turns back inside a segment has a
        // corner in |p'| there, which the f32 paths' Gauss-Legendre arcs
        // and Newton steps see as a smooth piece: within five times the bound
        let one_d = tracks[a.path as usize].dim() == 1;
        wp = wp.max(if one_d { e / 5.0 } else { e });
        wh = wh.max(maxdiff(glam::Vec4::from_array(out.derivs[i]).as_dvec4(), h));
    }
    (wp, wh)
}

#[test]
fn crowd_on_cpu_and_gpu_matches_the_reference() {
    let c = crowd(60, 3000, 60);
    let mut c = c;
    for time in [-6.0, 0.0, 1.7, 9.3, 10_000.25] {
        if time > 1000.0 {
            c.rephase(time - 1.0);
        }
        let cpu = c.eval_cpu(time).unwrap();
        let (wp, wh) = errors(&c, c.paths(), &cpu, time);
        println!("crowd at t = {time}: cpu f32 position {wp:.2e}, heading {wh:.2e}");
        assert!(wp <= CROWD_TOL && wh <= HEADING_TOL, "cpu: {wp:e} {wh:e}");
    }
    let Some(gpu) = gpu() else { return };
    let c = crowd(60, 3000, 60);
    let up = gpu.upload_crowd(&c).unwrap();
    assert_eq!(up.len(), 3000);
    let mut c = c;
    for time in [-6.0, 0.0, 1.7, 9.3, 10_000.25] {
        if time > 1000.0 {
            // far out: rebase the loops' starts, a whole number of periods
            let before = c.reference(5, time, None);
            c.rephase(time - 1.0);
            let after = c.reference(5, time, None);
            assert!(
                maxdiff(before.0, after.0) < 1e-9,
                "rephasing changes nothing"
            );
            gpu.update_agents(&up, &c).unwrap();
        }
        let out = gpu.read_instances(&gpu.crowd(&up, time).unwrap()).unwrap();
        let (wp, wh) = errors(&c, c.paths(), &out, time);
        println!("crowd at t = {time}: gpu position {wp:.2e}, heading {wh:.2e}");
        assert!(wp <= CROWD_TOL && wh <= HEADING_TOL, "gpu: {wp:e} {wh:e}");
        let (bad, _) = errors(&c, &perturbed(c.paths()), &out, time);
        assert!(bad > CROWD_TOL, "negative control {bad:e}");
    }
}

#[test]
fn crowd_chunks_give_the_same_frame() {
    let Some(mut gpu) = gpu() else { return };
    let c = crowd(61, 2000, 30);
    let one = gpu.upload_crowd(&c).unwrap();
    assert_eq!(one.dispatches(), 1);
    let whole = gpu.read_instances(&gpu.crowd(&one, 2.5).unwrap()).unwrap();
    gpu.set_chunk_limits(ChunkLimits {
        max_queries: 65 * 3,
        max_segments: c.batch().segments.len() / 4,
        ..gpu.chunk_limits()
    });
    let up = gpu.upload_crowd(&c).unwrap();
    assert!(up.dispatches() >= 10, "{} dispatches", up.dispatches());
    let out = gpu.crowd(&up, 2.5).unwrap();
    assert_eq!(gpu.read_instances(&out).unwrap(), whole);
    // an instance buffer past the limit is refused, naming it; one agent
    // fewer than the limit allows is not (negative control)
    gpu.set_chunk_limits(ChunkLimits {
        max_output_bytes: 32 * 1999,
        ..gpu.chunk_limits()
    });
    let up = gpu.upload_crowd(&c).unwrap();
    match gpu.crowd(&up, 2.5) {
        Err(inbetween::Error::OutOfMemory(m)) => {
            assert!(m.contains("2000 agents") && m.contains("1999 each"), "{m}")
        }
        other => panic!("{:?}", other.map(|i| i.len())),
    }
    gpu.set_chunk_limits(ChunkLimits {
        max_output_bytes: 32 * 2000,
        ..gpu.chunk_limits()
    });
    assert_eq!(
        gpu.read_instances(&gpu.crowd(&up, 2.5).unwrap()).unwrap(),
        whole
    );
}

#[test]
fn loop_modes_and_bad_agents() {
    let a = |m| Agent {
        path: 0,
        profile: 0,
        start: 1.0,
        duration: 2.0,
        offset: 0.0,
        loop_mode: m,
    };
    assert_eq!(Crowd::tau(&a(LoopMode::Once), 0.0), (0.0, 1.0));
    assert_eq!(Crowd::tau(&a(LoopMode::Once), 2.0), (0.5, 1.0));
    assert_eq!(Crowd::tau(&a(LoopMode::Once), 9.0), (1.0, 1.0));
    assert_eq!(Crowd::tau(&a(LoopMode::Loop), 4.0), (0.5, 1.0));
    assert_eq!(Crowd::tau(&a(LoopMode::PingPong), 4.0), (0.5, -1.0));
    assert_eq!(Crowd::tau(&a(LoopMode::PingPong), 6.0), (0.5, 1.0));
    let t = Track::from_pairs(
        "p",
        &[(0.0, glam::DVec2::ZERO), (1.0, glam::DVec2::ONE)],
        Interpolation::Linear,
    )
    .unwrap();
    let bad = |agent: Agent| {
        Crowd::new(vec![t.clone()], vec![Profile::Constant], vec![agent]).unwrap_err()
    };
    assert!(matches!(
        bad(Agent {
            path: 3,
            ..a(LoopMode::Once)
        }),
        Error::BadAgent { agent: 0, .. }
    ));
    assert!(matches!(
        bad(Agent {
            profile: 1,
            ..a(LoopMode::Once)
        }),
        Error::BadAgent { .. }
    ));
    assert!(matches!(
        bad(Agent {
            duration: 0.0,
            ..a(LoopMode::Once)
        }),
        Error::BadAgent { .. }
    ));
    assert!(matches!(
        bad(Agent {
            start: f64::NAN,
            ..a(LoopMode::Once)
        }),
        Error::BadAgent { .. }
    ));
    let d = Crowd::duration_for_speed(&[t], 0, 2.0).unwrap();
    assert!((d - 2f64.sqrt() / 2.0).abs() < 1e-9);
}

/// Frames of `c` on the CPU and, where there is one, the GPU.
fn frames_on_devices(c: &Crowd, time: f64) -> Vec<(&'static str, inbetween::Samples)> {
    let mut out = vec![("cpu", c.eval_cpu(time).unwrap())];
    if let Some(gpu) = gpu() {
        let up = gpu.upload_crowd(c).unwrap();
        out.push((
            "gpu",
            gpu.read_instances(&gpu.crowd(&up, time).unwrap()).unwrap(),
        ));
    }
    out
}

/// Offsets on rough random paths (2-D, and 3-D about up +Y or +Z): each
/// agent walks its lane, against the f64 reference's lane (its own length
/// by quadrature), on both devices, within 0.1 of the path's length:
/// these paths nearly stop at sharp turns inside one table interval, where
/// a lane outside the turn swings around it while the path barely moves
/// and its turning is interpolated across the interval (measured 2.8e-3
/// to 5.1e-2, and up to 1 heading in 18 off by more than 8°; tests/lanes.rs
/// holds smooth paths to 2e-6). The devices agree with each other to 1e-4
/// of L. Negative control: the rule before lanes (the path's pace, moved
/// sideways) is further off (9.6e-2 to 1.7e-1).
#[test]
fn offsets_put_agents_on_their_lanes_on_both_devices() {
    const LANE_ROUGH: f64 = 0.1;
    let mut r = rng(2026);
    for (dim, up) in [
        (2, glam::DVec3::Y),
        (3, glam::DVec3::Y),
        (3, glam::DVec3::Z),
    ] {
        // (3-D paths that climb gently along up: where a path runs along
        // up, its left about up is undefined)
        let paths: Vec<Track> = (0..6)
            .map(|i| {
                let mut keys = rkeys(&mut r, 5 + i, dim, 10.0, -1.0);
                for k in keys.iter_mut().filter(|_| dim == 3) {
                    let v = k.v;
                    let along = up.dot(v.truncate());
                    k.v = v - (up * (0.8 * along)).extend(0.0);
                }
                Track::new("path", keys, Interpolation::CatmullRom).unwrap()
            })
            .collect();
        let agents: Vec<Agent> = (0..200)
            .map(|i| Agent {
                path: (i % 6) as u32,
                profile: (i % 2) as u32,
                start: r.random_range(-2.0..1.0),
                duration: r.random_range(1.0..4.0),
                loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong][i % 3],
                offset: r.random_range(-3.0..3.0),
            })
            .collect();
        let profiles = vec![Profile::Constant, Profile::EaseInOutSine];
        let with = Crowd::new(paths.clone(), profiles.clone(), agents.clone())
            .unwrap()
            .with_up(up)
            .unwrap();
        let plain: Vec<Agent> = agents.iter().map(|a| Agent { offset: 0.0, ..*a }).collect();
        let without = Crowd::new(paths.clone(), profiles, plain).unwrap();
        let lengths: Vec<f64> = paths.iter().map(|p| ArcTable::exact(p).length()).collect();
        for time in [0.3, 1.7] {
            let moved = frames_on_devices(&with, time);
            let still = frames_on_devices(&without, time);
            if let [(_, cpu), (_, gpu)] = &moved[..] {
                // the two devices walk the same lanes
                let apart = agents
                    .iter()
                    .enumerate()
                    .map(|(i, a)| {
                        let (p, q) = (cpu.values[i], gpu.values[i]);
                        let d = glam::Vec4::from_array(p) - glam::Vec4::from_array(q);
                        d.as_dvec4().abs().max_element() / lengths[a.path as usize]
                    })
                    .fold(0.0f64, f64::max);
                assert!(apart <= 1e-4, "cpu and gpu {apart:e} apart");
            }
            for ((dev, m), (_, s)) in moved.iter().zip(&still) {
                let (mut worst, mut control, mut checked) = (0.0f64, 0.0f64, 0);
                let mut turned = 0;
                for (i, a) in agents.iter().enumerate() {
                    let p = glam::Vec4::from_array(m.values[i]).as_dvec4();
                    let h = glam::Vec4::from_array(m.derivs[i]).as_dvec4();
                    assert!(
                        (h.length() - 1.0).abs() < 1e-5,
                        "{dev}: agent {i}'s heading {h}"
                    );
                    // the truth: the lane's own length by quadrature and
                    // root finding (no table of the crowd's)
                    let (truth, th) = with.reference(i, time, None);
                    let scale = lengths[a.path as usize];
                    let e = maxdiff(p, truth) / scale;
                    worst = worst.max(e);
                    turned += (h.dot(th) <= 0.99) as usize;
                    // negative control: the rule before lanes, the path's
                    // point at the path's pace moved sideways
                    let q = glam::Vec4::from_array(s.values[i]).as_dvec4();
                    let hq = glam::Vec4::from_array(s.derivs[i]).as_dvec4();
                    let left = match dim {
                        2 => glam::DVec4::new(-hq.y, hq.x, 0.0, 0.0),
                        _ => up.cross(hq.truncate()).normalize_or_zero().extend(0.0),
                    };
                    control = control.max(maxdiff(q + left * a.offset, truth) / scale);
                    checked += 1;
                }
                println!(
                    "{dim}-D up {up}, {dev}, t {time}: lanes off the truth by {worst:.1e} ({turned} headings), the old rule by {control:.1e}"
                );
                assert!(checked == agents.len());
                // (headings differ only where the point does, at those turns)
                assert!(turned * 10 <= agents.len(), "{dev}: {turned} headings off");
                // (these random paths nearly stop at sharp turns, inside
                // one table interval: a lane outside such a turn swings
                // around it while the path barely moves, and its turning
                // there is interpolated across the interval; tests/lanes.rs
                // holds smooth paths to 2e-6)
                assert!(worst <= LANE_ROUGH, "{dev}: {worst:e}");
                assert!(control > 1.5 * worst, "negative control {control:e}");
            }
        }
    }
    // offsets on 1-D paths and past f32 are refused; up must be a direction
    let line = Track::new("line", rkeys(&mut r, 3, 1, 1.0, 0.0), Interpolation::Linear).unwrap();
    let one = |offset| {
        Crowd::new(
            vec![line.clone()],
            vec![Profile::Constant],
            vec![Agent {
                offset,
                ..Agent::default()
            }],
        )
    };
    assert!(matches!(one(1.0), Err(Error::BadAgent { agent: 0, .. })));
    assert!(one(0.0).is_ok());
    let flat = Track::new("flat", rkeys(&mut r, 3, 2, 1.0, 0.0), Interpolation::Linear).unwrap();
    for bad in [f64::NAN, 1e39] {
        let c = Crowd::new(
            vec![flat.clone()],
            vec![Profile::Constant],
            vec![Agent {
                offset: bad,
                ..Agent::default()
            }],
        );
        assert!(matches!(c, Err(Error::BadAgent { agent: 0, .. })), "{bad}");
    }
    let c = Crowd::new(vec![flat], vec![Profile::Constant], vec![Agent::default()]).unwrap();
    assert!(c.clone().with_up(glam::DVec3::ZERO).is_err());
    assert!(c.with_up(glam::DVec3::new(0.0, 0.0, 2.0)).unwrap().up() == glam::DVec3::Z);
}
