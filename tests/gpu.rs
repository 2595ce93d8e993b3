//! GPU vs the f64 CPU reference on fresh random inputs (fixed seed), with a
//! negative control in each comparison. Runs on whatever adapter wgpu finds
//! (lavapipe in CI); skips with a notice when there is none unless
//! INBETWEEN_REQUIRE_GPU=1.

mod common;
use common::*;
use glam::DVec4;
use inbetween::gpu::ChunkLimits;
use inbetween::packed::CurveBatch;
use inbetween::packed::layout::PackedCurveQuery;
use inbetween::{Batch, BezierCurve, Error, Interpolation, Key, Query, Track};
use rand::Rng;

#[test]
fn grid_matches_reference_for_every_interpolant() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(30);
    for interp in piecewise() {
        let tracks = gpu_tracks(&mut r, interp, 300, 20);
        let batch = Batch::from_tracks(&tracks).unwrap();
        let up = gpu.upload(&batch).unwrap();
        let samples = 41;
        let out = gpu.read(&gpu.grid(&up, samples, true).unwrap()).unwrap();
        let at = grid_at(&batch, samples);
        let (wv, wd) = worst(&out, &tracks, &at);
        println!(
            "grid {:>16}: worst value error {wv:.2e} x extent, derivative {wd:.2e}",
            interp.name()
        );
        assert!(wv <= GPU_TOL, "{}: {wv:e}", interp.name());
        assert!(wd <= GPU_TOL, "{}: derivative {wd:e}", interp.name());
        let (bad, _) = worst(&out, &perturbed(&tracks), &at);
        assert!(
            bad > GPU_TOL,
            "{}: a perturbed key must fail the comparison ({bad:e})",
            interp.name()
        );
    }
}

fn random_queries(r: &mut rand_chacha::ChaCha8Rng, tracks: &[Track], n: usize) -> Vec<Query> {
    (0..n)
        .map(|_| {
            let j = r.random_range(0..tracks.len());
            let (t0, tn) = tracks[j].range();
            let d = (tn - t0).max(1.0);
            Query {
                track: j as u32,
                t: r.random_range(t0 - d..tn + 2.5 * d),
            }
        })
        .collect()
}

#[test]
fn queries_match_reference_for_every_interpolant_and_extrapolation() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(31);
    for interp in piecewise() {
        let tracks = gpu_tracks(&mut r, interp, 200, 16);
        let batch = Batch::from_tracks(&tracks).unwrap();
        let up = gpu.upload(&batch).unwrap();
        let queries = random_queries(&mut r, &tracks, 6000);
        let out = gpu
            .read(&gpu.queries(&up, &queries, true).unwrap())
            .unwrap();
        let at: Vec<(usize, f64)> = queries.iter().map(|q| (q.track as usize, q.t)).collect();
        let (wv, wd) = worst(&out, &tracks, &at);
        println!(
            "queries {:>16}: worst value error {wv:.2e} x extent, derivative {wd:.2e}",
            interp.name()
        );
        assert!(wv <= GPU_TOL, "{}: {wv:e}", interp.name());
        assert!(wd <= GPU_TOL, "{}: derivative {wd:e}", interp.name());
        let (bad, _) = worst(&out, &perturbed(&tracks), &at);
        assert!(
            bad > GPU_TOL,
            "{}: negative control ({bad:e})",
            interp.name()
        );
        // without the output: results kept on the GPU
        let kept = gpu.queries(&up, &queries, false).unwrap();
        assert_eq!(kept.len, queries.len());
        assert!(kept.chunks.iter().all(|c| c.derivs.is_none()));
        let again = gpu.read(&kept).unwrap();
        assert_eq!(again.values, out.values);
        assert!(again.derivs.is_empty());
    }
}

/// A Catmull-Rom track with keys every 0.2..0.7 s from `t0`.
fn timeline(t0: f64) -> Track {
    let mut r = rng(32);
    let keys: Vec<Key> = rkeys(&mut r, 40, 3, 5.0, t0);
    Track::new("long", keys, Interpolation::CatmullRom).unwrap()
}

#[test]
fn long_timelines_are_as_accurate_as_short_ones() {
    let Some(gpu) = gpu() else { return };
    for t0 in [0.0, 10_000.0, 1.0e6] {
        let tracks = vec![timeline(t0)];
        let batch = Batch::from_tracks(&tracks).unwrap();
        let up = gpu.upload(&batch).unwrap();
        let (a, b) = tracks[0].range();
        // 60 fps frame times across the whole track
        let frames = ((b - a) * 60.0) as usize;
        let queries: Vec<Query> = (0..frames)
            .map(|f| Query {
                track: 0,
                t: a + f as f64 / 60.0,
            })
            .collect();
        let out = gpu
            .read(&gpu.queries(&up, &queries, true).unwrap())
            .unwrap();
        let at: Vec<(usize, f64)> = queries.iter().map(|q| (0, q.t)).collect();
        let (wv, wd) = worst(&out, &tracks, &at);
        println!("keys from t = {t0}: worst value error {wv:.2e}, derivative {wd:.2e}");
        assert!(wv <= GPU_TOL && wd <= GPU_TOL, "t0 = {t0}: {wv:e} {wd:e}");
        let grid = gpu.read(&gpu.grid(&up, frames, false).unwrap()).unwrap();
        let (wg, _) = worst(&grid, &tracks, &grid_at(&batch, frames));
        assert!(wg <= GPU_TOL, "grid at t0 = {t0}: {wg:e}");
        // what plain f32 absolute times would give: u from f32(t) - f32(t_i)
        if t0 >= 10_000.0 {
            let tr = &tracks[0];
            let naive = queries
                .iter()
                .map(|q| {
                    let s = tr.segments()[inbetween::track::segment_index(tr.segments(), q.t)];
                    let u = ((q.t as f32 - s.t0 as f32) / s.dt as f32) as f64;
                    maxdiff(s.eval_u(u)[0], tr.eval(q.t)) / tr.extent()
                })
                .fold(0.0, f64::max);
            println!("  plain f32 times would give {naive:.2e}");
            assert!(naive > GPU_TOL, "the test must be able to tell: {naive:e}");
        }
    }
}

#[test]
fn chunked_equals_unchunked_bit_for_bit() {
    let Some(mut gpu) = gpu() else { return };
    let mut r = rng(33);
    let tracks = gpu_tracks(&mut r, Interpolation::KochanekBartels, 120, 12);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let samples = 50;
    let queries = random_queries(&mut r, &tracks, 5000);
    let whole_up = gpu.upload(&batch).unwrap();
    let grid = gpu
        .read(&gpu.grid(&whole_up, samples, true).unwrap())
        .unwrap();
    let list = gpu
        .read(&gpu.queries(&whole_up, &queries, true).unwrap())
        .unwrap();
    let segs = batch.segments.len();
    gpu.set_chunk_limits(ChunkLimits {
        max_queries: 409,
        max_segments: segs / 11,
        ..gpu.chunk_limits()
    });
    let up = gpu.upload(&batch).unwrap();
    let g = gpu.grid(&up, samples, true).unwrap();
    let q = gpu.queries(&up, &queries, true).unwrap();
    assert!(
        g.chunks.len() >= 10 && q.chunks.len() >= 10,
        "{} and {} chunks",
        g.chunks.len(),
        q.chunks.len()
    );
    assert_eq!(gpu.read(&g).unwrap(), grid, "grid");
    assert_eq!(gpu.read(&q).unwrap(), list, "queries");
}

#[test]
fn empty_batches_and_single_keys() {
    let Some(gpu) = gpu() else { return };
    let empty = gpu.upload(&Batch::new()).unwrap();
    let g = gpu.read(&gpu.grid(&empty, 10, true).unwrap()).unwrap();
    assert!(g.values.is_empty() && g.derivs.is_empty());
    let q = gpu.read(&gpu.queries(&empty, &[], false).unwrap()).unwrap();
    assert!(q.values.is_empty());
    assert!(matches!(
        gpu.queries(&empty, &[Query { track: 0, t: 0.0 }], false),
        Err(Error::BadQuery { .. })
    ));
    // one key per track: constant, zero derivative, for every mode and time
    let tracks: Vec<Track> = piecewise()
        .into_iter()
        .enumerate()
        .map(|(i, interp)| {
            let k = Key::new(i as f64, glam::DVec2::new(i as f64, -2.0))
                .with_in_out(glam::DVec2::ZERO, glam::DVec2::ZERO);
            Track::new("one", vec![k], interp).unwrap()
        })
        .collect();
    let batch = Batch::from_tracks(&tracks).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let g = gpu.read(&gpu.grid(&up, 3, true).unwrap()).unwrap();
    for (i, v) in g.values.iter().enumerate() {
        assert_eq!(*v, [(i / 3) as f32, -2.0, 0.0, 0.0]);
        assert_eq!(g.derivs[i], [0.0; 4]);
    }
    let qs: Vec<Query> = (0..tracks.len() as u32)
        .map(|j| Query {
            track: j,
            t: -5.0 + j as f64,
        })
        .collect();
    let q = gpu.read(&gpu.queries(&up, &qs, false).unwrap()).unwrap();
    assert_eq!(q.values[3], [3.0, -2.0, 0.0, 0.0]);
}

#[test]
fn bad_input_is_an_error() {
    let Some(gpu) = gpu() else { return };
    let t =
        Track::from_pairs("poly", &[(0.0, 1.0), (1.0, 2.0)], Interpolation::Polynomial).unwrap();
    let e = Batch::from_tracks([&t]).unwrap_err();
    assert!(
        matches!(&e, Error::Unsupported { at, .. } if at.channel == "poly"),
        "{e}"
    );
    let t = Track::from_pairs("x", &[(0.0, 1.0), (1.0, 2.0)], Interpolation::Linear).unwrap();
    let up = gpu.upload(&Batch::from_tracks([&t]).unwrap()).unwrap();
    assert!(matches!(
        gpu.queries(
            &up,
            &[Query {
                track: 0,
                t: f64::NAN
            }],
            false
        ),
        Err(Error::NonFiniteQuery { query: 0, .. })
    ));
    assert!(matches!(
        gpu.queries(
            &up,
            &[Query { track: 0, t: 0.0 }, Query { track: 3, t: 0.0 }],
            false
        ),
        Err(Error::BadQuery {
            query: 1,
            track: 3,
            ..
        })
    ));
    assert!(matches!(
        gpu.grid(&up, 1 << 21, false),
        Err(Error::TooManySamples { .. })
    ));
    let big = Track::from_pairs("big", &[(0.0, 1e300), (1.0, 2.0)], Interpolation::Linear).unwrap();
    assert!(matches!(
        Batch::from_tracks([&big]),
        Err(Error::NonFinite { .. })
    ));
}

#[test]
fn any_degree_bezier_curves_on_the_gpu() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(34);
    let curves: Vec<BezierCurve> = (0..60)
        .map(|i| {
            let degree = [0, 1, 2, 3, 5, 8, 13, 21, 40, 63][i % 10];
            let scale = 10f64.powf(r.random_range(-3.0..4.0));
            let pts: Vec<DVec4> = (0..=degree).map(|_| rvalue(&mut r, 3, scale)).collect();
            BezierCurve::from_dvec4("c", pts, 3).unwrap()
        })
        .collect();
    let packed = CurveBatch::new(&curves).unwrap();
    let up = gpu.upload_curves(&packed).unwrap();
    let queries: Vec<PackedCurveQuery> = (0..4000)
        .map(|i| PackedCurveQuery {
            curve: (i % curves.len()) as u32,
            u: r.random_range(0.0..=1.0f32),
        })
        .collect();
    let out = gpu
        .read(&gpu.curve_points(&up, &queries, true).unwrap())
        .unwrap();
    let check = |curves: &[BezierCurve]| {
        let (mut wv, mut wd) = (0.0f64, 0.0f64);
        for (i, q) in queries.iter().enumerate() {
            let c = &curves[q.curve as usize];
            let ext = c
                .points
                .iter()
                .map(|p| p.abs().max_element())
                .fold(0.0, f64::max);
            let [p, d, _] = c.eval(q.u as f64);
            wv = wv.max(maxdiff(glam::Vec4::from_array(out.values[i]).as_dvec4(), p) / ext);
            let n = c.degree().max(1) as f64;
            wd = wd.max(maxdiff(glam::Vec4::from_array(out.derivs[i]).as_dvec4(), d) / (ext * n));
        }
        (wv, wd)
    };
    let (wv, wd) = check(&curves);
    println!(
        "bezier curves up to degree 63: worst value error {wv:.2e} x extent, d/du {wd:.2e} x degree x extent"
    );
    assert!(wv <= GPU_TOL && wd <= GPU_TOL, "{wv:e} {wd:e}");
    let mut bad = curves.clone();
    bad[0].points[0].x += 1e-3
        * bad[0]
            .points
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0, f64::max);
    assert!(check(&bad).0 > GPU_TOL, "negative control");
    let too_big = BezierCurve::from_dvec4("big", vec![DVec4::ZERO; 65], 1).unwrap();
    assert!(matches!(
        CurveBatch::new([&too_big]),
        Err(Error::BadCurve { .. })
    ));
    let bad_q = [PackedCurveQuery { curve: 999, u: 0.5 }];
    assert!(matches!(
        gpu.curve_points(&up, &bad_q, false),
        Err(Error::BadQuery { .. })
    ));
}

#[test]
fn gpu_agrees_with_the_cpu_f32_mirror() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(35);
    let tracks = gpu_tracks(&mut r, Interpolation::Bezier, 100, 10);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let g = gpu.read(&gpu.grid(&up, 33, true).unwrap()).unwrap();
    let c = inbetween::cpu::eval::grid(&batch, 33, true).unwrap();
    for (i, (a, b)) in g.values.iter().zip(&c.values).enumerate() {
        let ext = batch.info[i / 33].extent as f32;
        for k in 0..4 {
            assert!(
                (a[k] - b[k]).abs() <= 1e-6 * ext.max(f32::MIN_POSITIVE),
                "result {i}: {a:?} vs {b:?}"
            );
        }
    }
}

/// A STEP track's value on the GPU, and in the f32 mirror, is its key's
/// value bit for bit (the constant cubic's Bernstein weights need not sum
/// to 1 in f32: the test shows such a sum for these very keys), with zero
/// derivative.
#[test]
fn step_tracks_give_their_keys_bit_for_bit() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(2804);
    let mut tracks = gpu_tracks(&mut r, Interpolation::Step, 60, 8);
    tracks.retain(|t| t.keys().len() > 1);
    let batch = inbetween::Batch::from_tracks(&tracks).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let mut queries = vec![];
    let mut want = vec![];
    for (i, t) in tracks.iter().enumerate() {
        for w in t.keys().windows(2) {
            for f in [0.1, 0.37, 0.5, 0.83, 0.99] {
                queries.push(inbetween::Query {
                    track: i as u32,
                    t: w[0].t + f * (w[1].t - w[0].t),
                });
                want.push(w[0].v.as_vec4().to_array());
            }
        }
    }
    let got = gpu
        .read(&gpu.queries(&up, &queries, true).unwrap())
        .unwrap();
    let mirror = inbetween::cpu::eval::queries(&batch, &queries, true).unwrap();
    for (k, w) in want.iter().enumerate() {
        assert_eq!(got.values[k], *w, "query {k}");
        assert_eq!(got.derivs[k], [0.0; 4], "query {k}");
        assert_eq!(mirror.values[k], *w, "mirror, query {k}");
    }
    // the rule is needed: the Bernstein form of a constant misses some of them
    let missed = queries
        .iter()
        .zip(&want)
        .filter(|(q, w)| {
            let t = &tracks[q.track as usize];
            let k = t.keys().partition_point(|k| k.t <= q.t) - 1;
            let u = ((q.t - t.keys()[k].t) / (t.keys()[k + 1].t - t.keys()[k].t)) as f32;
            let v = 1.0 - u;
            let b = [v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u];
            w.iter()
                .any(|&x| x * b[0] + x * b[1] + x * b[2] + x * b[3] != x)
        })
        .count();
    println!(
        "{} step queries; the Bernstein form misses {missed}",
        queries.len()
    );
    assert!(missed > 0, "negative control");
}
