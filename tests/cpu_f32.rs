//! The CPU f32 path (the mirror of the WGSL stages) against the f64
//! reference, with a negative control; needs no GPU.

mod common;
use common::*;
use inbetween::{Batch, Interpolation, Query};
use rand::Rng;

#[test]
fn f32_grid_and_queries_match_the_reference() {
    let mut r = rng(40);
    for interp in piecewise() {
        let tracks = gpu_tracks(&mut r, interp, 150, 20);
        let batch = Batch::from_tracks(&tracks).unwrap();
        let samples = 29;
        let g = inbetween::cpu::eval::grid(&batch, samples, true).unwrap();
        let at: Vec<(usize, f64)> = (0..batch.len())
            .flat_map(|j| (0..samples).map(move |k| (j, k)))
            .map(|(j, k)| (j, batch.grid_time(j, k, samples)))
            .collect();
        let (wv, wd) = worst(&g, &tracks, &at);
        assert!(
            wv <= GPU_TOL && wd <= GPU_TOL,
            "{} grid: {wv:e} {wd:e}",
            interp.name()
        );
        assert!(
            worst(&g, &perturbed(&tracks), &at).0 > GPU_TOL,
            "negative control"
        );
        let queries: Vec<Query> = (0..3000)
            .map(|_| {
                let j = r.random_range(0..tracks.len());
                let (t0, tn) = tracks[j].range();
                let d = (tn - t0).max(1.0);
                Query {
                    track: j as u32,
                    t: r.random_range(t0 - d..tn + 2.0 * d),
                }
            })
            .collect();
        let q = inbetween::cpu::eval::queries(&batch, &queries, true).unwrap();
        let at: Vec<(usize, f64)> = queries.iter().map(|q| (q.track as usize, q.t)).collect();
        let (wv, wd) = worst(&q, &tracks, &at);
        println!(
            "cpu f32 {:>16}: grid and queries within {wv:.2e} / {wd:.2e}",
            interp.name()
        );
        assert!(
            wv <= GPU_TOL && wd <= GPU_TOL,
            "{} queries: {wv:e} {wd:e}",
            interp.name()
        );
    }
}

#[test]
fn f32_tables_and_samples_match_the_reference() {
    use inbetween::arclen::ArcTable;
    use inbetween::packed::layout::PackedSampleQuery;
    use inbetween::velocity::{Profile, motion};
    let mut r = rng(42);
    let mut tracks = vec![];
    for interp in [
        inbetween::Interpolation::CatmullRom,
        inbetween::Interpolation::Bezier,
    ] {
        tracks.extend(gpu_tracks(&mut r, interp, 30, 10));
    }
    let batch = Batch::from_tracks(&tracks).unwrap();
    let k = 128;
    let tables = inbetween::cpu::arclen::tables(&batch, k).unwrap();
    let profiles = [
        Profile::Constant,
        Profile::Ease {
            ease_in: 0.3,
            ease_out: 0.6,
        },
    ];
    let queries: Vec<PackedSampleQuery> = (0..2000)
        .map(|_| PackedSampleQuery {
            track: r.random_range(0..tracks.len() as u32),
            profile: r.random_range(0..2),
            tau: r.random_range(0.0..=1.0f32),
            _pad: 0,
        })
        .collect();
    let out =
        inbetween::cpu::sample::samples(&batch, &tables, k, &profiles, &queries, 2, true).unwrap();
    let refs: Vec<ArcTable> = tracks.iter().map(|t| ArcTable::uniform(t, k)).collect();
    let check = |tracks: &[inbetween::Track]| {
        let mut w = 0.0f64;
        for (i, q) in queries.iter().enumerate() {
            let (t, tab) = (&tracks[q.track as usize], &refs[q.track as usize]);
            let (p, _) = motion(t, tab, &profiles[q.profile as usize], q.tau as f64, 2);
            let scale = tab.length().max(t.extent()).max(f64::MIN_POSITIVE);
            w = w.max(maxdiff(glam::Vec4::from_array(out.values[i]).as_dvec4(), p) / scale);
        }
        w
    };
    let w = check(&tracks);
    println!("cpu f32 samples: worst position error {w:.2e} of max(L, extent)");
    assert!(w <= GPU_TOL, "{w:e}");
    assert!(check(&perturbed(&tracks)) > GPU_TOL, "negative control");
    let bad = [PackedSampleQuery {
        track: 0,
        profile: 5,
        tau: 0.5,
        _pad: 0,
    }];
    assert!(matches!(
        inbetween::cpu::sample::samples(&batch, &tables, k, &profiles, &bad, 0, false),
        Err(inbetween::Error::BadQuery { .. })
    ));
}

#[test]
fn fast_path_matches_the_reference_on_one_and_all_threads() {
    use inbetween::cpu::fast::{FastBatch, Threads};
    let mut r = rng(43);
    for interp in piecewise() {
        let tracks = gpu_tracks(&mut r, interp, 120, 20);
        let fast = FastBatch::from_tracks(&tracks).unwrap();
        let samples = 37;
        let one = fast.grid(samples, Threads::One).unwrap();
        let all = fast.grid(samples, Threads::All).unwrap();
        assert_eq!(one, all, "threads do not change results");
        let at = grid_at(&fast.batch, samples);
        let (wv, _) = worst(&values_of(&one), &tracks, &at);
        println!(
            "cpu-fast {:>16}: grid within {wv:.2e} of the extent",
            interp.name()
        );
        assert!(wv <= GPU_TOL, "{}: {wv:e}", interp.name());
        assert!(
            worst(&values_of(&one), &perturbed(&tracks), &at).0 > GPU_TOL,
            "negative control"
        );
        let queries: Vec<Query> = (0..4000)
            .map(|_| {
                let j = r.random_range(0..tracks.len());
                let (t0, tn) = tracks[j].range();
                let d = (tn - t0).max(1.0);
                Query {
                    track: j as u32,
                    t: r.random_range(t0 - d..tn + 2.0 * d),
                }
            })
            .collect();
        let q = fast.queries(&queries, Threads::All).unwrap();
        let at: Vec<(usize, f64)> = queries.iter().map(|q| (q.track as usize, q.t)).collect();
        let (wq, _) = worst(&values_of(&q), &tracks, &at);
        assert!(wq <= GPU_TOL, "{} queries: {wq:e}", interp.name());
    }
}

#[test]
fn fast_grid_in_eight_lanes_matches_the_reference() {
    use inbetween::cpu::fast::{FastBatch, Threads, simd_variant};
    // few keys and many samples: long runs inside each segment, so most
    // samples go through the 8-lane step and the rest through its tail
    let mut r = rng(44);
    println!("cpu-fast variant: {}", simd_variant());
    for interp in [
        Interpolation::CatmullRom,
        Interpolation::Bezier,
        Interpolation::Linear,
    ] {
        let tracks = gpu_tracks(&mut r, interp, 40, 5);
        let fast = FastBatch::from_tracks(&tracks).unwrap();
        for samples in [7usize, 8, 9, 1000, 1001] {
            let one = fast.grid(samples, Threads::One).unwrap();
            let all = fast.grid(samples, Threads::All).unwrap();
            assert_eq!(one, all, "threads do not change results");
            let at = grid_at(&fast.batch, samples);
            let got = values_of(&one);
            let (wv, _) = worst(&got, &tracks, &at);
            assert!(wv <= GPU_TOL, "{} x {samples}: {wv:e}", interp.name());
            let (bad, _) = worst(&got, &perturbed(&tracks), &at);
            assert!(bad > GPU_TOL, "negative control {bad:e}");
        }
    }
}
