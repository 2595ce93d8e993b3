//! Property tests on random tracks of every type (a fixed number of cases,
//! so CI time stays bounded): keys are passed through, the GPU matches the
//! CPU reference, arc length is monotone and inverts, constant-speed samples
//! are evenly spaced along the curve, and chunking changes nothing.

mod common;
use common::*;
use glam::DVec4;
use inbetween::arclen::{self, ArcTable};
use inbetween::gpu::{ChunkLimits, Gpu};
use inbetween::{Batch, Interpolation, Key, Query, Track};
use proptest::prelude::*;
use std::sync::OnceLock;

fn shared_gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(gpu).as_ref()
}

const INTERPS: [Interpolation; 10] = [
    Interpolation::Step,
    Interpolation::Linear,
    Interpolation::Hermite,
    Interpolation::CatmullRom,
    Interpolation::Cardinal { tension: 0.35 },
    Interpolation::KochanekBartels,
    Interpolation::Bezier,
    Interpolation::Polynomial,
    Interpolation::Lagrange,
    Interpolation::Barycentric,
];

/// A random valid track: interpolant index, dimension, keys of (Δt, value,
/// in, out, T, C, B), and a value scale.
fn track_strategy(max_keys: usize, piecewise_only: bool) -> impl Strategy<Value = Track> {
    let n_interp: usize = if piecewise_only { 7 } else { 10 };
    (
        0..n_interp,
        1usize..=4,
        -3i32..4,
        proptest::collection::vec(
            (
                0.05f64..2.0,
                proptest::array::uniform4(-1.0f64..1.0),
                proptest::array::uniform4(-1.0f64..1.0),
                proptest::array::uniform4(-1.0f64..1.0),
                proptest::array::uniform3(-0.9f64..0.9),
            ),
            1..=max_keys,
        ),
    )
        .prop_map(move |(ii, dim, exp, raw)| {
            let interp = INTERPS[ii];
            let scale = 10f64.powi(exp);
            let mut t = -1.0;
            let keys: Vec<Key> = raw
                .iter()
                .map(|(dt, v, tin, tout, tcb)| {
                    t += dt;
                    let mask = |a: [f64; 4]| {
                        let mut m = [0.0; 4];
                        m[..dim].copy_from_slice(&a[..dim]);
                        DVec4::from_array(m) * scale
                    };
                    let val = mask(*v);
                    let mut k = Key::from_dvec4(t, val, dim);
                    let (hi, ho) = if interp == Interpolation::Bezier {
                        (val + mask(*tin) * 0.3, val + mask(*tout) * 0.3)
                    } else {
                        (mask(*tin), mask(*tout))
                    };
                    k.tin = Some((hi, dim));
                    k.tout = Some((ho, dim));
                    k.tcb = inbetween::Tcb::new(tcb[0], tcb[1], tcb[2]);
                    k
                })
                .collect();
            Track::new("prop", keys, interp).expect("generated keys are valid")
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        // fixed: the same 64 cases on every run (plus the saved regressions)
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_212),
        .. ProptestConfig::default()
    })]

    #[test]
    fn every_interpolant_passes_through_its_keys(t in track_strategy(10, false)) {
        let tol = if t.interpolation().is_piecewise() { 1e-12 } else { 1e-8 };
        for k in t.keys() {
            let e = maxdiff(t.eval(k.t), k.v);
            prop_assert!(e <= tol * (1.0 + t.extent()), "{}: {e}", t.interpolation().name());
        }
    }

    #[test]
    fn gpu_matches_the_cpu_reference(tracks in proptest::collection::vec(track_strategy(12, true), 1..8), times in proptest::collection::vec(-1.5f64..1.5, 1..40)) {
        let Some(gpu) = shared_gpu() else { return Ok(()) };
        let batch = Batch::from_tracks(&tracks).unwrap();
        let up = gpu.upload(&batch).unwrap();
        let queries: Vec<Query> = tracks.iter().enumerate().flat_map(|(j, t)| {
            let (a, b) = t.range();
            times.iter().map(move |&x| Query { track: j as u32, t: a + (b - a + 0.1) * x })
        }).collect();
        let out = gpu.read(&gpu.queries(&up, &queries, true).unwrap()).unwrap();
        let at: Vec<(usize, f64)> = queries.iter().map(|q| (q.track as usize, q.t)).collect();
        let (wv, wd) = worst(&out, &tracks, &at);
        prop_assert!(wv <= GPU_TOL && wd <= GPU_TOL, "{wv:e} {wd:e}");
        // chunked equals unchunked
        let mut small = Gpu::from_device(gpu.device(), gpu.queue()).unwrap();
        small.set_chunk_limits(ChunkLimits { max_queries: 7, max_segments: 5, ..small.chunk_limits() });
        let up2 = small.upload(&batch).unwrap();
        prop_assert_eq!(small.read(&small.queries(&up2, &queries, true).unwrap()).unwrap(), out);
    }

    #[test]
    fn arc_length_is_monotone_and_inverts(t in track_strategy(8, false)) {
        let tab = ArcTable::uniform(&t, 64);
        prop_assert!(tab.s_len.windows(2).all(|w| w[1] >= w[0]));
        prop_assert!(tab.length().is_finite());
        let (a, b) = t.range();
        for i in 0..=10 {
            let x = a + (b - a) * i as f64 / 10.0;
            let s = tab.s_of_t(x) / tab.length().max(f64::MIN_POSITIVE);
            if tab.length() > 0.0 {
                // T(S(t)) = t wherever the curve moves
                let back = tab.t_of_s(s);
                prop_assert!((tab.s_of_t(back) - tab.s_of_t(x)).abs() <= 1e-9 * tab.length(), "t = {x}: {back}");
            }
        }
    }

    #[test]
    fn constant_speed_samples_are_evenly_spaced_along_the_curve(t in track_strategy(6, true)) {
        prop_assume!(t.interpolation() != Interpolation::Step);
        let exact = arclen::length(&t, 1e-10 * (1.0 + t.extent()));
        prop_assume!(exact > 1e-6 * (1.0 + t.extent()));
        // the reference table (lengths by quadrature at the entries) and the
        // exact inverse, so the spacing tests the inversion, not the chords'
        // corner-cutting nor one Gauss-Legendre panel across a kink in |p'|
        let tab = ArcTable::quadrature(&t, 64, 1e-10 * exact);
        let n = 40;
        let ts: Vec<f64> = (0..=n).map(|i| tab.t_of_s_exact(&t, i as f64 / n as f64, 1e-9 * exact)).collect();
        for w in ts.windows(2) {
            // the arc between consecutive samples, measured by quadrature
            let arc = arclen::length_between(&t, w[0], w[1], 1e-10 * exact);
            prop_assert!((arc - exact / n as f64).abs() <= 1e-6 * exact / n as f64, "arc {arc} vs {}", exact / n as f64);
        }
    }
}
