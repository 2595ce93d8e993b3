//! Constant speed from small tables on hard paths: random Catmull-Rom and
//! Hermite paths whose speed falls to 1% of its mean or less somewhere
//! inside (a near-stop between keys), sampled at the crowd's defaults
//! (`Crowd::DEFAULT_TABLE` intervals, `Crowd::DEFAULT_NEWTON` step) on
//! every engine — the f64 library, the f32 mirror, the crowd's lanes, the
//! GPU's sampler and crowd — against the quadrature + root-finding truth of
//! `common/truth.rs`. The negative control is the straight-line first
//! guess with one exact Newton step, computed here from the truth alone.

mod common;
use common::truth::Truth;
use common::*;
use glam::DVec4;
use inbetween::arclen::{ArcTable, Path};
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::packed::layout::PackedSampleQuery;
use inbetween::velocity::motion;
use inbetween::{Batch, Interpolation, Key, Profile, Track};
use rand::Rng;

/// Twelve random paths (Catmull-Rom and Hermite, 2-D and 3-D, 4 to 10 keys
/// 0.2 to 2 s apart, values in ±3, Hermite tangents in ±6 per second),
/// kept only where the speed somewhere strictly inside falls to 1% of its
/// mean or less.
fn hard_paths() -> Vec<Track> {
    let mut r = rng(3601);
    let mut out = vec![];
    while out.len() < 12 {
        let interp = if out.len() % 2 == 0 {
            Interpolation::CatmullRom
        } else {
            Interpolation::Hermite
        };
        let dim = 2 + (out.len() / 2) % 2;
        let n = r.random_range(4..=10);
        let mut t = 0.0;
        let keys: Vec<Key> = (0..n)
            .map(|_| {
                let v = rvalue(&mut r, dim, 3.0);
                let m = rvalue(&mut r, dim, 6.0);
                let mut k = Key::from_dvec4(t, v, dim);
                k.tin = Some((m, dim));
                k.tout = Some((m, dim));
                t += r.random_range(0.2..2.0);
                k
            })
            .collect();
        let track = Track::new("hard", keys, interp).unwrap();
        if slowest(&track) <= 0.01 {
            out.push(track);
        }
    }
    out
}

/// The smallest speed strictly inside the path over its mean speed (on a
/// grid of 20,000).
fn slowest(track: &Track) -> f64 {
    let (a, b) = (track.keys()[0].t, track.keys().last().unwrap().t);
    let speeds: Vec<f64> = (1..20_000)
        .map(|i| track.velocity(a + (b - a) * i as f64 / 20_000.0).length())
        .collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    speeds.iter().copied().fold(f64::INFINITY, f64::min) / mean
}

fn profiles() -> Vec<Profile> {
    vec![
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.7,
        },
    ]
}

const FRAMES: usize = 241;

fn taus() -> impl Iterator<Item = f64> {
    (0..FRAMES).map(|f| f as f64 / (FRAMES - 1) as f64)
}

/// The paths, their truths and the exact points of every (path, profile,
/// frame), computed once.
struct Case {
    paths: Vec<Track>,
    lengths: Vec<f64>,
    want: Vec<DVec4>,
}

fn case() -> Case {
    let paths = hard_paths();
    let mut want = vec![];
    let mut lengths = vec![];
    for p in &paths {
        let truth = Truth::new(p);
        lengths.push(truth.length());
        for prof in profiles() {
            want.extend(taus().map(|tau| truth.point(prof.sigma(tau))));
        }
    }
    Case {
        paths,
        lengths,
        want,
    }
}

impl Case {
    /// Worst position error as a fraction of the path's length for
    /// positions `got` in (path, profile, frame) order.
    fn worst(&self, got: impl IntoIterator<Item = DVec4>) -> f64 {
        let per = profiles().len() * FRAMES;
        let mut n = 0;
        let mut w = 0.0f64;
        for (i, g) in got.into_iter().enumerate() {
            w = w.max(maxdiff(g, self.want[i]) / self.lengths[i / per]);
            n += 1;
        }
        assert_eq!(n, self.want.len());
        w
    }

    fn queries(&self) -> Vec<PackedSampleQuery> {
        let mut q = vec![];
        for j in 0..self.paths.len() {
            for pi in 0..profiles().len() {
                for tau in taus() {
                    q.push(PackedSampleQuery {
                        track: j as u32,
                        profile: pi as u32,
                        tau: tau as f32,
                        _pad: 0,
                    });
                }
            }
        }
        q
    }
}

const K: usize = Crowd::DEFAULT_TABLE;
const NEWTON: u32 = Crowd::DEFAULT_NEWTON;

#[test]
fn every_path_slows_nearly_to_a_stop() {
    for p in hard_paths() {
        assert!(slowest(&p) <= 0.01);
    }
}

#[test]
fn f64_at_the_crowd_defaults_lands_within_1e6() {
    let c = case();
    let tables: Vec<ArcTable> = c.paths.iter().map(|t| ArcTable::arcs(t, K)).collect();
    let mut got = vec![];
    for (j, p) in c.paths.iter().enumerate() {
        for prof in profiles() {
            got.extend(taus().map(|tau| motion(p, &tables[j], &prof, tau, NEWTON as usize).0));
        }
    }
    let w = c.worst(got);
    println!("f64, K = {K}, {NEWTON} Newton step: {w:.2e} of L");
    assert!(w <= 1e-6, "{w:e}");
}

#[test]
fn f32_mirror_at_the_crowd_defaults_lands_within_2e6() {
    let c = case();
    let batch = Batch::from_tracks(&c.paths).unwrap();
    let tables = inbetween::cpu::arclen::tables(&batch, K).unwrap();
    let s = inbetween::cpu::sample::samples(
        &batch,
        &tables,
        K,
        &profiles(),
        &c.queries(),
        NEWTON,
        false,
    )
    .unwrap();
    let w = c.worst(
        s.values
            .iter()
            .map(|v| glam::Vec4::from_array(*v).as_dvec4()),
    );
    println!("f32 mirror, K = {K}, {NEWTON} Newton step: {w:.2e} of L");
    assert!(w <= 2e-6, "{w:e}");
}

#[test]
fn gpu_sampler_at_the_crowd_defaults_lands_within_2e6() {
    let Some(gpu) = gpu() else { return };
    let c = case();
    let batch = Batch::from_tracks(&c.paths).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let tables = gpu.build_tables(&up, K).unwrap();
    let gp = gpu.upload_profiles(&profiles()).unwrap();
    let out = gpu
        .read(
            &gpu.sample(&up, &tables, &gp, &c.queries(), NEWTON, false)
                .unwrap(),
        )
        .unwrap();
    let w = c.worst(
        out.values
            .iter()
            .map(|v| glam::Vec4::from_array(*v).as_dvec4()),
    );
    println!("GPU sampler, K = {K}, {NEWTON} Newton step: {w:.2e} of L");
    assert!(w <= 2e-6, "{w:e}");
}

/// One agent per (path, profile, frame): frame `f` of `FRAMES` at time 0
/// is τ = f / (FRAMES − 1), by its start time (duration 1, played once).
fn crowd(c: &Case) -> Crowd {
    let mut agents = vec![];
    for j in 0..c.paths.len() {
        for pi in 0..profiles().len() {
            for tau in taus() {
                agents.push(Agent {
                    path: j as u32,
                    profile: pi as u32,
                    start: -tau,
                    duration: 1.0,
                    offset: 0.0,
                    loop_mode: LoopMode::Once,
                });
            }
        }
    }
    Crowd::new(c.paths.clone(), profiles(), agents).unwrap()
}

#[test]
fn crowds_at_their_defaults_land_within_2e6() {
    let c = case();
    let cr = crowd(&c);
    assert_eq!((cr.table_size(), cr.newton()), (K, NEWTON));
    // the lanes (all threads) and the GPU's crowd entry
    let cpu = cr
        .eval_cpu_threads(0.0, inbetween::cpu::fast::Threads::All)
        .unwrap();
    let w = c.worst(
        cpu.values
            .iter()
            .map(|v| glam::Vec4::from_array(*v).as_dvec4()),
    );
    println!("crowd lanes at the defaults: {w:.2e} of L");
    assert!(w <= 2e-6, "lanes {w:e}");
    if let Some(g) = gpu() {
        let up = g.upload_crowd(&cr).unwrap();
        let out = g.read_instances(&g.crowd(&up, 0.0).unwrap()).unwrap();
        let w = c.worst(
            out.values
                .iter()
                .map(|v| glam::Vec4::from_array(*v).as_dvec4()),
        );
        println!("crowd GPU at the defaults: {w:.2e} of L");
        assert!(w <= 2e-6, "gpu {w:e}");
    }
}

#[test]
fn a_straight_line_first_guess_does_not_land() {
    // negative control, from the truth alone: the table's straight line
    // between exact entries, then one Newton step with the exact arc
    let c = case();
    let mut got = vec![];
    for p in &c.paths {
        let truth = Truth::new(p);
        let (a, b) = (p.keys()[0].t, p.keys().last().unwrap().t);
        let t: Vec<f64> = (0..=K).map(|i| a + (b - a) * i as f64 / K as f64).collect();
        let s: Vec<f64> = t.iter().map(|&x| truth.s_of_t(x)).collect();
        for prof in profiles() {
            for tau in taus() {
                let goal = prof.sigma(tau) * truth.length();
                let i = (s.partition_point(|&x| x <= goal).max(1) - 1).min(K - 1);
                let f = if s[i + 1] > s[i] {
                    (goal - s[i]) / (s[i + 1] - s[i])
                } else {
                    0.0
                };
                let mut x = t[i] + f * (t[i + 1] - t[i]);
                let v = p.velocity_before(x).length();
                let next = x - (truth.s_of_t(x) - goal) / v;
                if v > 0.0 && next >= t[i] && next <= t[i + 1] {
                    x = next;
                }
                got.push(p.point(x));
            }
        }
    }
    let w = c.worst(got);
    println!("straight-line guess, one exact Newton step: {w:.2e} of L");
    assert!(w > 1e-5, "negative control {w:e}");
}

/// The velocity chapter's table (docs/velocity.md): worst error on these
/// paths by table size and Newton steps, f64 and the f32 mirror.
/// `cargo test --release --test hard_paths -- --ignored --nocapture`
#[test]
#[ignore]
fn accuracy_by_table_size_and_newton_steps() {
    let c = case();
    let batch = Batch::from_tracks(&c.paths).unwrap();
    println!("| intervals | Newton steps | f64 | f32 mirror |\n|---|---|---|---|");
    for k in [16usize, 32, 64, 128, 256, 512, 1024] {
        let tables: Vec<ArcTable> = c.paths.iter().map(|t| ArcTable::arcs(t, k)).collect();
        let f32_tables = inbetween::cpu::arclen::tables(&batch, k).unwrap();
        for newton in [1u32, 2, 3] {
            let mut got = vec![];
            for (j, p) in c.paths.iter().enumerate() {
                for prof in profiles() {
                    got.extend(
                        taus().map(|tau| motion(p, &tables[j], &prof, tau, newton as usize).0),
                    );
                }
            }
            let w64 = c.worst(got);
            let s = inbetween::cpu::sample::samples(
                &batch,
                &f32_tables,
                k,
                &profiles(),
                &c.queries(),
                newton,
                false,
            )
            .unwrap();
            let w32 = c.worst(
                s.values
                    .iter()
                    .map(|v| glam::Vec4::from_array(*v).as_dvec4()),
            );
            println!("| {k} | {newton} | {w64:.1e} | {w32:.1e} |");
        }
    }
}

/// A keyframe file holding `track` as the channel `path`.
fn keyframe_json(track: &Track) -> String {
    let dim = track.dim();
    let vec = |v: DVec4| {
        let parts: Vec<String> = (0..dim).map(|c| format!("{:?}", v[c])).collect();
        format!("[{}]", parts.join(", "))
    };
    let hermite = track.interpolation() == Interpolation::Hermite;
    let keys: Vec<String> = track
        .keys()
        .iter()
        .map(|k| {
            let mut s = format!("{{\"t\": {:?}, \"v\": {}", k.t, vec(k.v));
            if hermite {
                let (tin, tout) = (k.tin.unwrap().0, k.tout.unwrap().0);
                s += &format!(", \"in\": {}, \"out\": {}", vec(tin), vec(tout));
            }
            s + "}"
        })
        .collect();
    let name = if hermite { "hermite" } else { "catmull-rom" };
    format!(
        "{{\"channels\": {{\"path\": {{\"interpolation\": \"{name}\", \"keys\": [{}]}}}}}}",
        keys.join(", ")
    )
}

#[test]
fn sample_with_256_intervals_lands_within_1e6_on_either_device() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 161;
    let devices: &[&str] = if gpu().is_some() {
        &["cpu", "gpu"]
    } else {
        &["cpu"]
    };
    for (j, p) in hard_paths().iter().enumerate().take(6) {
        let file = dir.path().join(format!("hard{j}.json"));
        std::fs::write(&file, keyframe_json(p)).unwrap();
        // the file's own track (the one the command reads) and its truth
        let doc = inbetween::json::load(&file).unwrap();
        let track = doc.clip.channel("path").unwrap();
        let truth = Truth::new(track);
        for dev in devices {
            let text = run_ok(&[
                "sample",
                file.to_str().unwrap(),
                "--channel",
                "path",
                "--frames",
                &frames.to_string(),
                "--table",
                "256",
                "--device",
                dev,
            ]);
            let mut w = 0.0f64;
            for (f, line) in text.lines().skip(1).enumerate() {
                let x: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
                let mut got = DVec4::ZERO;
                for c in 0..track.dim() {
                    got[c] = x[2 + c];
                }
                let want = truth.point(f as f64 / (frames - 1) as f64);
                w = w.max(maxdiff(got, want) / truth.length());
            }
            println!("path {j}, sample --table 256 --device {dev}: {w:.2e} of L");
            assert!(w <= 1e-6, "path {j} on {dev}: {w:e}");
        }
    }
}

#[test]
fn slow_points_are_the_deep_minima_of_the_speed() {
    use inbetween::segment::{CubicSegment, SLOW_FRACTION};
    let mut r = rng(3602);
    let (mut found, mut none) = (0, 0);
    for _ in 0..2000 {
        let b: [glam::DVec4; 4] = [(); 4].map(|_| rvalue(&mut r, 2, 3.0));
        let s = CubicSegment::from_bezier(0.0, 1.0, b);
        let (u, n) = s.slow_points();
        // the truth by dense sampling: local minima of |p'| inside, and
        // which of them are at most SLOW_FRACTION of the faster end
        let speed = |x: f64| s.velocity(x).length();
        let m = 20_000;
        let ends = speed(0.0).max(speed(1.0));
        let mut want = vec![];
        for i in 21..m - 20 {
            let x = i as f64 / m as f64;
            let (a, v, c) = (
                speed(x - 1.0 / m as f64),
                speed(x),
                speed(x + 1.0 / m as f64),
            );
            if v < a && v <= c && v <= SLOW_FRACTION * ends * (1.0 - 1e-6) {
                want.push(x);
            }
        }
        // (minima within a grid step of the bound or the margins may go
        // either way; these draws have none)
        assert_eq!(n, want.len(), "{b:?}: {:?} against {want:?}", &u[..n]);
        for (got, w) in u[..n].iter().zip(&want) {
            assert!(
                (got - w).abs() <= 2.0 / m as f64,
                "{b:?}: {got} against {w}"
            );
        }
        if n > 0 {
            found += 1;
        } else {
            none += 1;
        }
    }
    // both cases occur, so the test can fail either way
    assert!(found > 20 && none > 20, "{found} with, {none} without");
}
