//! Constant speed that is constant: `sample` and crowds put a point where
//! the exact constant-speed (or eased) walk puts it, checked against the
//! quadrature + root-finding truth of `common/truth.rs` (no table, rule or
//! inversion shared with the crate) on random paths with tight turns, a
//! near-cusp and a path that turns back on itself; chord tables (the
//! lecture's) as the negative control.

mod common;
use common::truth::Truth;
use common::*;
use glam::{DVec2, DVec4};
use inbetween::arclen::ArcTable;
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::packed::layout::PackedSampleQuery;
use inbetween::velocity::motion;
use inbetween::{Batch, Interpolation, Key, Profile, Track};
use rand::Rng;

/// A dozen paths: random Catmull-Rom, Hermite, Bezier and Kochanek-Bartels
/// paths of 4 to 9 keys in 2-D and 3-D, a Hermite with a near-cusp (the
/// speed dips to 1e-3 of its mean inside a segment), a Catmull-Rom path
/// that turns back on itself, and a Kochanek-Bartels path with corners.
fn paths() -> Vec<Track> {
    let mut r = rng(2317);
    let mut out = vec![];
    for interp in [
        Interpolation::CatmullRom,
        Interpolation::Hermite,
        Interpolation::Bezier,
        Interpolation::KochanekBartels,
    ] {
        for dim in [2, 3] {
            let n = r.random_range(4..=9);
            let mut keys = rkeys(&mut r, n, dim, 10.0, 0.0);
            if interp == Interpolation::Bezier {
                bezierize(&mut keys);
            }
            out.push(Track::new("random", keys, interp).unwrap());
        }
    }
    // a near-cusp: p(u) = ((u - ½)³, (u - ½)² + εu) on the middle segment
    let eps = 1e-3;
    let key = |t: f64, v: DVec2, m: DVec2| {
        let mut k = Key::from_dvec4(t, DVec4::new(v.x, v.y, 0.0, 0.0), 2);
        let m4 = DVec4::new(m.x, m.y, 0.0, 0.0);
        k.tin = Some((m4, 2));
        k.tout = Some((m4, 2));
        k
    };
    let keys = vec![
        key(-1.0, DVec2::new(-1.0, 1.0), DVec2::new(1.0, -1.0)),
        key(0.0, DVec2::new(-0.125, 0.25), DVec2::new(0.75, -1.0 + eps)),
        key(
            1.0,
            DVec2::new(0.125, 0.25 + eps),
            DVec2::new(0.75, 1.0 + eps),
        ),
        key(2.0, DVec2::new(1.0, 1.0), DVec2::new(1.0, 0.5)),
    ];
    out.push(Track::new("near-cusp", keys, Interpolation::Hermite).unwrap());
    // turns back on itself
    let back = [(0.0, 0.0), (5.0, 0.0), (0.0, 0.3), (5.0, 0.6), (4.0, 3.0)];
    let pairs: Vec<(f64, DVec2)> = back
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| (i as f64 * 0.8, DVec2::new(x, y)))
        .collect();
    out.push(Track::from_pairs("turns back", &pairs, Interpolation::CatmullRom).unwrap());
    // corners: continuity -0.8 at every key
    let mut keys = rkeys(&mut r, 7, 2, 10.0, 0.0);
    for k in &mut keys {
        k.tcb.tension = 0.0;
        k.tcb.continuity = -0.8;
        k.tcb.bias = 0.0;
    }
    out.push(Track::new("corners", keys, Interpolation::KochanekBartels).unwrap());
    out
}

fn profiles() -> Vec<Profile> {
    vec![
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.7,
        },
        Profile::Table(vec![(0.0, 0.0), (0.3, 0.1), (0.8, 0.9), (1.0, 1.0)]),
    ]
}

/// τ of frame `f` of `frames`, as `inbetween sample` spaces them.
fn taus(frames: usize) -> impl Iterator<Item = f64> {
    (0..frames).map(move |f| f as f64 / (frames - 1) as f64)
}

const FRAMES: usize = 301;

/// Worst distance (max component) from the truth over every path, profile
/// and frame, as a fraction of the path's length, for positions given by
/// `got(path index, profile index, τ)`.
fn worst(
    paths: &[Track],
    truths: &[Truth],
    mut got: impl FnMut(usize, usize, f64) -> DVec4,
) -> f64 {
    let mut w = 0.0f64;
    for (j, truth) in truths.iter().enumerate() {
        for (pi, p) in profiles().iter().enumerate() {
            for tau in taus(FRAMES) {
                let want = truth.point(p.sigma(tau));
                let e = maxdiff(got(j, pi, tau), want) / truth.length();
                w = w.max(e);
            }
        }
        let _ = &paths[j];
    }
    w
}

/// The f32 mirror of the sample stage with `k` intervals and `newton` steps.
fn mirror(paths: &[Track], k: usize, newton: u32) -> impl FnMut(usize, usize, f64) -> DVec4 {
    let batch = Batch::from_tracks(paths).unwrap();
    let tables = inbetween::cpu::arclen::tables(&batch, k).unwrap();
    move |j, pi, tau| {
        let q = PackedSampleQuery {
            track: j as u32,
            profile: pi as u32,
            tau: tau as f32,
            _pad: 0,
        };
        let s =
            inbetween::cpu::sample::samples(&batch, &tables, k, &profiles(), &[q], newton, false)
                .unwrap();
        glam::Vec4::from_array(s.values[0]).as_dvec4()
    }
}

/// The f64 library path: `ArcTable::arcs` and `motion` with `newton` steps.
fn library(paths: &[Track], k: usize, newton: usize) -> impl FnMut(usize, usize, f64) -> DVec4 {
    let tables: Vec<ArcTable> = paths.iter().map(|t| ArcTable::arcs(t, k)).collect();
    move |j, pi, tau| motion(&paths[j], &tables[j], &profiles()[pi], tau, newton).0
}

fn truths(paths: &[Track]) -> Vec<Truth<'_>> {
    paths.iter().map(Truth::new).collect()
}

#[test]
fn f64_sampling_is_the_exact_constant_speed_walk() {
    let paths = paths();
    let truths = truths(&paths);
    // the command's defaults: 1024 intervals, one Newton step
    let w1 = worst(&paths, &truths, library(&paths, 1024, 1));
    let w2 = worst(&paths, &truths, library(&paths, 1024, 2));
    println!("f64, K = 1024: 1 Newton step {w1:.2e} of L, 2 steps {w2:.2e}");
    assert!(w1 <= 1e-11, "{w1:e}");
    assert!(w2 <= 1e-13, "{w2:e}");
    // negative control: the lecture's chord table, the same Newton steps
    let chords: Vec<ArcTable> = paths.iter().map(|t| ArcTable::uniform(t, 1024)).collect();
    let bad = worst(&paths, &truths, |j, pi, tau| {
        motion(&paths[j], &chords[j], &profiles()[pi], tau, 3).0
    });
    println!("f64 chord table, 3 Newton steps: {bad:.2e}");
    assert!(bad > 1e-6, "negative control {bad:e}");
}

#[test]
fn each_newton_step_brings_the_f64_walk_closer() {
    let paths = paths();
    let truths = truths(&paths);
    for (pi, p) in profiles().iter().enumerate() {
        let mut errs = vec![];
        for newton in 0..=3 {
            let tables: Vec<ArcTable> = paths.iter().map(|t| ArcTable::arcs(t, 256)).collect();
            let mut w = 0.0f64;
            for (j, truth) in truths.iter().enumerate() {
                for tau in taus(FRAMES) {
                    let got = motion(&paths[j], &tables[j], p, tau, newton).0;
                    w = w.max(maxdiff(got, truth.point(p.sigma(tau))) / truth.length());
                }
            }
            errs.push(w);
        }
        println!("{p:?}: K = 256, 0..3 Newton steps: {errs:?}");
        // each step gains at least a digit until f64 rounding
        for n in 1..errs.len() {
            assert!(
                errs[n] < 0.1 * errs[n - 1] || errs[n - 1] < 1e-13,
                "{p:?}: step {n} {:e} after {:e}",
                errs[n],
                errs[n - 1]
            );
        }
        let _ = pi;
    }
}

#[test]
fn f32_mirror_sampling_is_the_exact_constant_speed_walk() {
    let paths = paths();
    let truths = truths(&paths);
    let w = worst(&paths, &truths, mirror(&paths, 1024, 1));
    let crowd = worst(&paths, &truths, mirror(&paths, Crowd::DEFAULT_TABLE, 1));
    let crowd3 = worst(&paths, &truths, mirror(&paths, Crowd::DEFAULT_TABLE, 3));
    println!(
        "f32 mirror: K = 1024, 1 step {w:.2e}; K = {}: 1 step {crowd:.2e}, 3 steps {crowd3:.2e}",
        Crowd::DEFAULT_TABLE
    );
    assert!(w <= 1e-6, "{w:e}");
    assert!(crowd <= 2e-6, "{crowd:e}");
    assert!(crowd3 <= 2e-6, "{crowd3:e}");
    // negative control: a moved key
    let moved = perturbed(&paths);
    let bad = worst(&paths, &truths, mirror(&moved, 1024, 1));
    assert!(bad > 1e-6, "negative control {bad:e}");
}

#[test]
fn gpu_sampling_is_the_exact_constant_speed_walk() {
    let Some(gpu) = gpu() else { return };
    let paths = paths();
    let truths = truths(&paths);
    let run = |tracks: &[Track], k: usize, newton: u32| {
        let batch = Batch::from_tracks(tracks).unwrap();
        let up = gpu.upload(&batch).unwrap();
        let tables = gpu.build_tables(&up, k).unwrap();
        let gp = gpu.upload_profiles(&profiles()).unwrap();
        let mut queries = vec![];
        for j in 0..tracks.len() {
            for pi in 0..profiles().len() {
                for tau in taus(FRAMES) {
                    queries.push(PackedSampleQuery {
                        track: j as u32,
                        profile: pi as u32,
                        tau: tau as f32,
                        _pad: 0,
                    });
                }
            }
        }
        let out = gpu
            .read(
                &gpu.sample(&up, &tables, &gp, &queries, newton, false)
                    .unwrap(),
            )
            .unwrap();
        let mut it = out.values.into_iter();
        worst(&paths, &truths, move |_, _, _| {
            glam::Vec4::from_array(it.next().unwrap()).as_dvec4()
        })
    };
    let w = run(&paths, 1024, 1);
    let crowd = run(&paths, Crowd::DEFAULT_TABLE, 1);
    println!("GPU: K = 1024, 1 step {w:.2e}; crowd defaults {crowd:.2e}");
    assert!(w <= 1e-6, "{w:e}");
    assert!(crowd <= 2e-6, "{crowd:e}");
    let bad = run(&perturbed(&paths), 1024, 1);
    assert!(bad > 1e-6, "negative control {bad:e}");
}

/// A crowd on the dozen paths, every profile and loop mode.
fn crowd(paths: &[Track]) -> Crowd {
    let mut r = rng(2318);
    let agents = (0..2000)
        .map(|_| Agent {
            path: r.random_range(0..paths.len() as u32),
            profile: r.random_range(0..profiles().len() as u32),
            start: r.random_range(-5.0..5.0),
            duration: r.random_range(0.5..4.0),
            offset: 0.0,
            loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong][r.random_range(0..3)],
        })
        .collect();
    Crowd::new(paths.to_vec(), profiles(), agents).unwrap()
}

/// Worst agent position error against the truth, as a fraction of its
/// path's length.
fn crowd_error(c: &Crowd, truths: &[Truth], values: &[[f32; 4]], time: f64) -> f64 {
    let mut w = 0.0f64;
    for (i, a) in c.agents().iter().enumerate() {
        let (tau, _) = Crowd::tau(a, time);
        let truth = &truths[a.path as usize];
        let s = c.profiles()[a.profile as usize].sigma(tau);
        let got = glam::Vec4::from_array(values[i]).as_dvec4();
        w = w.max(maxdiff(got, truth.point(s)) / truth.length());
    }
    w
}

#[test]
fn crowd_agents_walk_at_the_exact_constant_speed() {
    let paths = paths();
    let truths = truths(&paths);
    let c = crowd(&paths);
    // the library's own f64 reference is the truth too
    for (i, a) in c.agents().iter().enumerate().take(200) {
        let (p, _) = c.reference(i, 1.3, None);
        let truth = &truths[a.path as usize];
        let s = c.profiles()[a.profile as usize].sigma(Crowd::tau(a, 1.3).0);
        let e = maxdiff(p, truth.point(s)) / truth.length();
        assert!(e <= 1e-11, "agent {i}: reference {e:e} from the truth");
    }
    let gpu = gpu();
    let up = gpu.as_ref().map(|g| g.upload_crowd(&c).unwrap());
    for time in [-1.0, 0.4, 1.7, 3.3] {
        let cpu = c.eval_cpu(time).unwrap();
        let wc = crowd_error(&c, &truths, &cpu.values, time);
        println!("crowd at {time}: cpu mirror {wc:.2e} of L from the truth");
        assert!(wc <= 2e-6, "cpu {wc:e}");
        if let (Some(g), Some(up)) = (&gpu, &up) {
            let out = g.read_instances(&g.crowd(up, time).unwrap()).unwrap();
            let wg = crowd_error(&c, &truths, &out.values, time);
            println!("crowd at {time}: gpu {wg:.2e} of L from the truth");
            assert!(wg <= 2e-6, "gpu {wg:e}");
        }
    }
    // negative control: the same agents a frame later
    let cpu = c.eval_cpu(1.7 + 1.0 / 60.0).unwrap();
    let bad = crowd_error(&c, &truths, &cpu.values, 1.7);
    assert!(bad > 2e-6, "negative control {bad:e}");
}

/// The f32 tables' stated accuracy (a fraction of L) with `k` intervals on
/// these paths: Gauss-Legendre's where an interval spans a tight turn, f32
/// rounding of the running sum once the intervals are fine (from 256 on).
fn table_tol(k: usize) -> f64 {
    match k {
        ..=16 => 1e-3,
        17..=64 => 1e-5,
        _ => 1e-6,
    }
}

#[test]
fn tables_hold_true_arc_lengths() {
    let paths = paths();
    let truths = truths(&paths);
    let batch = Batch::from_tracks(&paths).unwrap();
    let check = |tables: &[f32], k: usize| {
        let mut w = 0.0f64;
        for (j, (t, truth)) in paths.iter().zip(&truths).enumerate() {
            let (a, b) = (t.keys()[0].t, t.keys().last().unwrap().t);
            for i in 0..=k {
                let x = if i == k {
                    b
                } else {
                    a + (b - a) * i as f64 / k as f64
                };
                let e = (tables[j * (k + 1) + i] as f64 - truth.s_of_t(x)).abs() / truth.length();
                w = w.max(e);
            }
        }
        w
    };
    for k in [16usize, 64, 256, 1024] {
        let cpu = inbetween::cpu::arclen::tables(&batch, k).unwrap();
        let wc = check(&cpu, k);
        let f64s = paths
            .iter()
            .zip(&truths)
            .map(|(t, truth)| {
                let tab = ArcTable::arcs(t, k);
                (0..=k)
                    .map(|i| (tab.s_len[i] - truth.s_of_t(tab.t[i])).abs() / truth.length())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        println!("K = {k}: f32 mirror tables {wc:.2e} of L from the truth, f64 {f64s:.2e}");
        assert!(wc <= table_tol(k), "K = {k}: {wc:e}");
        assert!(f64s <= 1e-12, "K = {k}: {f64s:e}");
        if let Some(g) = gpu() {
            let up = g.upload(&batch).unwrap();
            let gt = g.read_tables(&g.build_tables(&up, k).unwrap()).unwrap();
            let wg = check(&gt, k);
            println!("K = {k}: GPU tables {wg:.2e}");
            assert!(wg <= table_tol(k), "K = {k}: gpu {wg:e}");
        }
        // negative control: chord sums are short
        let chords: Vec<f32> = paths
            .iter()
            .flat_map(|t| ArcTable::uniform(t, k).s_len.into_iter().map(|x| x as f32))
            .collect();
        assert!(check(&chords, k) > 1e-6, "chords");
    }
}
