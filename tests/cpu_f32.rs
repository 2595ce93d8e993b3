//! The CPU f32 path (the mirror of the WGSL stages) against the f64
//! reference, with a negative control; needs no GPU.

mod common;
use common::*;
use inbetween::{Batch, Query};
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
