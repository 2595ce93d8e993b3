//! Constant speed from small tables on hard paths: random Catmull-Rom and
//! Hermite paths whose speed falls to 1% of its mean or less somewhere
//! inside (a near-stop between keys), sampled at the crowd's defaults
//! (`Crowd::DEFAULT_TABLE` intervals, `Crowd::DEFAULT_NEWTON` step) on
//! every engine — the f64 library, the f32 mirror, the crowd's lanes, the
//! GPU's sampler and crowd — against the quadrature + root-finding truth of
//! `common/truth.rs`. The negative control is the straight-line first
//! guess with one exact Newton step, computed here from the truth alone.

mod common;
use common::hard::{gentle_paths, hard_paths, keyframe_json, slowest};
use common::truth::Truth;
use common::*;
use glam::DVec4;
use inbetween::arclen::{ArcTable, Path};
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::packed::layout::PackedSampleQuery;
use inbetween::velocity::motion;
use inbetween::{Batch, Profile, Track};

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
    assert_eq!(cr.table(), inbetween::arclen::TableSize::Fixed(K));
    assert_eq!(cr.table_intervals(), vec![K; c.paths.len()]);
    assert_eq!(cr.newton(), NEWTON);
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

/// The devices `sample` runs on here: the CPU, and the GPU where there is one.
fn devices() -> &'static [&'static str] {
    if gpu().is_some() {
        &["cpu", "gpu"]
    } else {
        &["cpu"]
    }
}

/// `track` written to `file` as the channel `path`, and the track the
/// command reads back from it (its keys as the file holds them).
fn written(file: &std::path::Path, track: &Track) -> Track {
    std::fs::write(file, keyframe_json(track)).unwrap();
    let doc = inbetween::json::load(file).unwrap();
    doc.clip.channel("path").unwrap().clone()
}

/// `sample FILE --channel path --frames N --table T --device D`, then
/// `extra`; its standard output.
fn sample_cmd(
    file: &std::path::Path,
    frames: usize,
    table: &str,
    dev: &str,
    extra: &[&str],
) -> String {
    let frames = frames.to_string();
    let mut args = vec!["sample", file.to_str().unwrap(), "--channel", "path"];
    args.extend(["--frames", &frames, "--table", table, "--device", dev]);
    args.extend(extra);
    run_ok(&args)
}

#[test]
fn sample_with_256_intervals_lands_within_1e6_on_either_device() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 161;
    let devices = devices();
    for (j, p) in hard_paths().iter().enumerate().take(6) {
        let file = dir.path().join(format!("hard{j}.json"));
        let track = &written(&file, p);
        let truth = Truth::new(track);
        for dev in devices {
            let text = sample_cmd(&file, frames, "256", dev, &[]);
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

/// The worst error on `paths` of the f64 library with tables of
/// `intervals[j]` on path j, against the truth.
fn f64_worst(paths: &[Track], intervals: &[usize]) -> f64 {
    let mut w = 0.0f64;
    for (p, &k) in paths.iter().zip(intervals) {
        let truth = Truth::new(p);
        let table = ArcTable::arcs(p, k);
        for prof in profiles() {
            for tau in taus() {
                let got = motion(p, &table, &prof, tau, NEWTON as usize).0;
                w = w.max(maxdiff(got, truth.point(prof.sigma(tau))) / truth.length());
            }
        }
    }
    w
}

#[test]
fn auto_tables_reach_their_tolerance_on_every_engine() {
    use inbetween::arclen::{AutoTable, TableSize};
    let c = case();
    let agents = crowd(&c).agents().to_vec();
    let clock = std::time::Instant::now();
    let cr = Crowd::with_table(
        c.paths.clone(),
        profiles(),
        agents,
        TableSize::Auto(AutoTable::default()),
        NEWTON,
    )
    .unwrap();
    let k = cr.table_intervals().to_vec();
    let choices = cr.auto_choices();
    println!(
        "auto intervals on the hard paths: {k:?} (crowd set up in {:.0} ms)",
        clock.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(choices.len(), c.paths.len());
    for (ch, &kj) in choices.iter().zip(&k) {
        assert!(
            !ch.capped && ch.intervals == kj && ch.error <= 0.5e-6,
            "{ch:?}"
        );
        assert!(kj.is_power_of_two() && (8..=4096).contains(&kj));
    }
    // the choice is the path's own: the hard paths do not all get one count
    assert!(k.iter().any(|&x| x != k[0]), "{k:?}");
    // f64
    let w = c.worst(
        c.paths
            .iter()
            .zip(&k)
            .flat_map(|(p, &kj)| {
                let table = ArcTable::arcs(p, kj);
                profiles()
                    .into_iter()
                    .flat_map(|prof| {
                        taus()
                            .map(|tau| motion(p, &table, &prof, tau, NEWTON as usize).0)
                            .collect::<Vec<_>>()
                    })
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>(),
    );
    println!("f64 on auto tables: {w:.2e} of L");
    assert!(w <= 1e-6, "f64 {w:e}");
    // the f32 mirror on the same per-path tables
    let batch = Batch::from_tracks(&c.paths).unwrap();
    let entries: Vec<usize> = k.iter().map(|x| x + 1).collect();
    let grids = batch.grids_sized(&entries).unwrap();
    let tables =
        inbetween::cpu::arclen::tables_on(&batch, &grids, inbetween::cpu::fast::Threads::One)
            .unwrap();
    assert_eq!(tables, cr.tables(), "the crowd's tables are these");
    let s = inbetween::cpu::sample::samples_on(
        &batch,
        &grids,
        &tables,
        &profiles(),
        &c.queries(),
        (NEWTON, false),
    )
    .unwrap();
    let as64 = |v: &[[f32; 4]]| -> Vec<DVec4> {
        v.iter()
            .map(|v| glam::Vec4::from_array(*v).as_dvec4())
            .collect()
    };
    let w = c.worst(as64(&s.values));
    println!("f32 mirror on auto tables: {w:.2e} of L");
    assert!(w <= 2e-6, "f32 mirror {w:e}");
    // the crowd's lanes
    let cpu = cr
        .eval_cpu_threads(0.0, inbetween::cpu::fast::Threads::All)
        .unwrap();
    let w = c.worst(as64(&cpu.values));
    println!("crowd lanes on auto tables: {w:.2e} of L");
    assert!(w <= 2e-6, "lanes {w:e}");
    if let Some(g) = gpu() {
        // the GPU's tables of these sizes, its sampler and its crowd
        let up = g.upload(&batch).unwrap();
        let gt = g.build_tables_sized(&up, &k).unwrap();
        assert_eq!(gt.entries(), entries);
        let read = g.read_tables(&gt).unwrap();
        assert_eq!(read.len(), tables.len());
        let gp = g.upload_profiles(&profiles()).unwrap();
        let out = g
            .read(
                &g.sample(&up, &gt, &gp, &c.queries(), NEWTON, false)
                    .unwrap(),
            )
            .unwrap();
        let w = c.worst(as64(&out.values));
        println!("GPU sampler on auto tables: {w:.2e} of L");
        assert!(w <= 2e-6, "GPU sampler {w:e}");
        let gc = g.upload_crowd(&cr).unwrap();
        let out = g.read_instances(&g.crowd(&gc, 0.0).unwrap()).unwrap();
        let w = c.worst(as64(&out.values));
        println!("GPU crowd on auto tables: {w:.2e} of L");
        assert!(w <= 2e-6, "GPU crowd {w:e}");
    }
}

#[test]
fn auto_tables_are_small_on_gentle_paths_and_hold_there() {
    use inbetween::arclen::{AutoTable, auto_intervals};
    let paths = gentle_paths();
    let k: Vec<usize> = paths
        .iter()
        .map(|p| {
            auto_intervals(p, NEWTON as usize, AutoTable::default())
                .unwrap()
                .intervals
        })
        .collect();
    println!("auto intervals on the gentle paths: {k:?}");
    assert!(k.iter().all(|&x| x < 256), "{k:?}");
    let w = f64_worst(&paths, &k);
    println!("f64 on them: {w:.2e} of L");
    assert!(w <= 1e-6, "{w:e}");
    // negative control: the same check fails with 8 intervals on the
    // hard paths
    let hard = hard_paths();
    let eights = f64_worst(&hard, &vec![8; hard.len()]);
    assert!(eights > 1e-6, "8 intervals on the hard paths: {eights:e}");
}

#[test]
fn a_tighter_tolerance_takes_more_intervals_and_reaches_it() {
    use inbetween::arclen::{AutoTable, auto_intervals};
    let paths: Vec<Track> = hard_paths().into_iter().take(4).collect();
    let rule = |tolerance| AutoTable {
        tolerance,
        ..Default::default()
    };
    for p in &paths {
        let loose = auto_intervals(p, 1, rule(1e-4)).unwrap();
        let tight = auto_intervals(p, 1, rule(1e-8)).unwrap();
        assert!(loose.intervals < tight.intervals, "{loose:?} {tight:?}");
        let w = f64_worst(std::slice::from_ref(p), &[tight.intervals]);
        assert!(w <= 1e-8 || tight.capped, "{w:e} with {tight:?}");
        // more Newton steps need no more intervals
        let three = auto_intervals(p, 3, rule(1e-8)).unwrap();
        assert!(three.intervals <= tight.intervals, "{three:?} {tight:?}");
    }
    // a cap below the need is reported, not hidden (path 1 takes 256)
    let capped = auto_intervals(
        &paths[1],
        1,
        AutoTable {
            cap: 16,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        capped.capped && capped.intervals == 16 && capped.error > 0.5e-6,
        "{capped:?}"
    );
    // bad rules are errors
    for bad in [
        AutoTable {
            tolerance: 0.0,
            ..Default::default()
        },
        AutoTable {
            tolerance: f64::NAN,
            ..Default::default()
        },
        AutoTable {
            min: 0,
            ..Default::default()
        },
        AutoTable {
            min: 64,
            cap: 32,
            ..Default::default()
        },
    ] {
        assert!(auto_intervals(&paths[0], 1, bad).is_err(), "{bad:?}");
    }
}

#[test]
fn sample_table_auto_reports_its_count_and_lands_within_1e6() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 161;
    let devices = devices();
    let paths: Vec<Track> = hard_paths()
        .into_iter()
        .take(3)
        .chain(gentle_paths().into_iter().take(2))
        .collect();
    let mut counts = vec![];
    for (j, p) in paths.iter().enumerate() {
        let file = dir.path().join(format!("auto{j}.json"));
        let track = &written(&file, p);
        let truth = Truth::new(track);
        let want =
            inbetween::arclen::auto_intervals(track, 1, inbetween::arclen::AutoTable::default())
                .unwrap();
        for dev in devices {
            let text = sample_cmd(&file, frames, "auto", dev, &["--format", "json"]);
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["table_intervals"], want.intervals as f64, "{dev}");
            assert!(v["table_error"].as_f64().unwrap() <= 0.5e-6);
            let rows = v["rows"].as_array().unwrap();
            assert_eq!(rows.len(), frames);
            let mut w = 0.0f64;
            for (f, row) in rows.iter().enumerate() {
                let mut got = DVec4::ZERO;
                for c in 0..track.dim() {
                    got[c] = row[2 + c].as_f64().unwrap();
                }
                let want = truth.point(f as f64 / (frames - 1) as f64);
                w = w.max(maxdiff(got, want) / truth.length());
            }
            println!(
                "path {j}, sample --table auto ({}) --device {dev}: {w:.2e} of L",
                want.intervals
            );
            assert!(w <= 1e-6, "path {j} on {dev}: {w:e}");
        }
        counts.push(want.intervals);
    }
    // the hard paths take more than the gentle ones
    assert!(
        counts[..3].iter().min() > counts[3..].iter().max(),
        "{counts:?}"
    );
    // a fixed table writes no table metadata; a bad --table is refused
    let file = dir.path().join("auto0.json");
    let text = sample_cmd(&file, 3, "64", "cpu", &[]);
    assert!(!text.contains("table_intervals"), "{text}");
    for bad in [["--table", "some"], ["--table-tolerance", "0"]] {
        let out = bin()
            .args(["sample", file.to_str().unwrap(), "--channel", "path"])
            .args(["--frames", "3", "--table", "auto", "--device", "cpu"])
            .args(bad)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(bad[0]) || err.contains("table"),
            "{bad:?}: {err}"
        );
    }
}
