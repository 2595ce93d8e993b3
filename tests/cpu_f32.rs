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
    use inbetween::velocity::Profile;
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
    let refs: Vec<ArcTable> = tracks.iter().map(|t| ArcTable::gauss(t, k)).collect();
    let check = |tracks: &[inbetween::Track]| {
        let mut w = 0.0f64;
        for (i, q) in queries.iter().enumerate() {
            let (t, tab) = (&tracks[q.track as usize], &refs[q.track as usize]);
            let (p, _) = gauss_motion(t, tab, &profiles[q.profile as usize], q.tau as f64, 2);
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

/// The tables as the mirror's definition gives them: each interval's arc
/// by `arc_length` from the segment a binary search finds for its start
/// (the mirror walks the segments instead), summed in order in blocks of 16.
fn tables_point_by_point(batch: &Batch, k: usize) -> Vec<f32> {
    use inbetween::cpu::eval::{find_segment, grid_time};
    let entries = k + 1;
    let steps = batch.grids(entries).unwrap();
    let mut out = vec![];
    for ti in 0..batch.len() {
        let at = |i: usize| grid_time(&batch.tracks, &steps, ti, i as u32);
        let tr = &batch.tracks[ti];
        let (mut total, mut block) = (0.0f32, 0.0f32);
        out.push(0.0);
        for i in 1..entries {
            let (p, q) = (at(i - 1), at(i));
            let seg = if tr.segment_count > 0 {
                find_segment(tr, &batch.segments, p.0, p.1)
            } else {
                0
            };
            let d = (q.0 - p.0) + (q.1 - p.1);
            block +=
                inbetween::cpu::sample::arc_length(&batch.tracks, &batch.segments, ti, seg, p, d);
            out.push(total + block);
            if i % inbetween::cpu::arclen::TABLE_BLOCK == 0 {
                total += block;
                block = 0.0;
            }
        }
    }
    out
}

#[test]
fn tables_walked_along_the_segments_equal_searched_ones_bit_for_bit() {
    use inbetween::cpu::arclen::tables_threads;
    use inbetween::cpu::fast::Threads;
    use inbetween::{Key, RotationInterpolation, RotationKey, RotationTrack, Track};
    let mut r = rng(41);
    let mut tracks = vec![];
    for interp in piecewise() {
        tracks.extend(gpu_tracks(&mut r, interp, 40, 40));
    }
    tracks.push(Track::new("one key", vec![Key::new(2.0, 3.5)], Interpolation::Linear).unwrap());
    for t0 in [1e4, 1e6] {
        let keys = rkeys(&mut r, 40, 3, 3.0, t0);
        tracks.push(Track::new("late", keys, Interpolation::Hermite).unwrap());
    }
    let mut batch = Batch::from_tracks(&tracks).unwrap();
    let q = |a: f64| glam::DQuat::from_rotation_z(a);
    let keys = vec![
        RotationKey::new(0.0, q(0.0)),
        RotationKey::new(0.7, q(1.0)),
        RotationKey::new(1.5, q(-0.5)),
    ];
    let rot = RotationTrack::new("turn", keys, RotationInterpolation::Slerp).unwrap();
    batch.push_rotation(&rot).unwrap();
    for k in [1usize, 2, 7, 8, 9, 16, 17, 100, 256] {
        let want = tables_point_by_point(&batch, k);
        let one = inbetween::cpu::arclen::tables(&batch, k).unwrap();
        let all = tables_threads(&batch, k, Threads::All).unwrap();
        let same = |a: &[f32]| a.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(one.len() == want.len() && same(&one), "K = {k}, one thread");
        assert!(same(&all), "K = {k}, all threads");
        // negative control: a moved key (of the first linear track: step
        // tracks have no length) changes a table
        let mut moved = tracks.clone();
        moved.swap(0, 40);
        let mut moved = perturbed(&moved);
        moved.swap(0, 40);
        let other = Batch::from_tracks(&moved).unwrap();
        let moved = inbetween::cpu::arclen::tables(&other, k).unwrap();
        assert!(!same(&moved[..]), "K = {k}: a moved key changes a table");
    }
}

/// The value-only evaluation (skeletons' poses) gives the values the full
/// one gives, on rotation tracks of every kind and on cubic tracks, inside
/// the keys and past both ends; a wrong segment (the next one's) does not
/// (negative control).
#[test]
fn value_only_evaluation_is_the_full_evaluations_value() {
    use inbetween::cpu::eval::{eval_track, eval_track_value};
    use inbetween::rotation::{RotationInterpolation, RotationTrack};
    let mut b = Batch::new();
    for interp in all_interpolations()
        .into_iter()
        .filter(|i| i.is_piecewise())
    {
        for t in inbetween::workloads::tracks(4, 6, interp, 3) {
            b.push(&t).unwrap();
        }
    }
    for r in inbetween::workloads::squad_tracks(6, 5) {
        for kind in [
            RotationInterpolation::Slerp,
            RotationInterpolation::Nlerp,
            RotationInterpolation::Squad,
            RotationInterpolation::Step,
        ] {
            let keys = r.keys().to_vec();
            b.push_rotation(&RotationTrack::new("r", keys, kind).unwrap())
                .unwrap();
        }
    }
    let mut r = rng(41);
    let (mut checked, mut moved) = (0, 0);
    for ti in 0..b.len() {
        let info = b.info[ti];
        for _ in 0..50 {
            let t = r.random_range(info.t0 - 1.0..info.tn + 1.0);
            let q = b
                .pack_query(
                    0,
                    Query {
                        track: ti as u32,
                        t,
                    },
                )
                .unwrap();
            let full = eval_track(&b.tracks, &b.segments, ti, q.t_hi, q.t_lo).value;
            let value = eval_track_value(&b.tracks, &b.segments, ti, q.t_hi, q.t_lo);
            assert_eq!(value, full, "track {ti} at {t}");
            let later = eval_track_value(&b.tracks, &b.segments, ti, q.t_hi + 0.37, q.t_lo);
            moved += usize::from(later != full);
            checked += 1;
        }
    }
    assert!(
        checked > 1000 && moved > checked / 2,
        "{moved} of {checked}"
    );
}
