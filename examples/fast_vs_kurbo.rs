//! The fast path's grid against kurbo's `CubicBez::eval` in steady state:
//! the same random 2-D cubics, 1,000 samples each, one thread, many
//! repetitions (an output of 1 MB that stays in cache, and one of 40 MB).
//! `cargo run --release --example fast_vs_kurbo`
use glam::Vec4;
use inbetween::cpu::fast::{FastBatch, Threads};
use inbetween::workloads;
use kurbo::ParamCurve;
use std::time::Instant;
fn main() {
    println!("cpu-fast variant: {}", inbetween::cpu::fast::simd_variant());
    for (n, samples) in [(64usize, 1000usize), (2500, 1000)] {
        let cubics = workloads::cubics(n, 3);
        let tracks = workloads::cubic_tracks(&cubics);
        let fast = FastBatch::from_tracks(&tracks).unwrap();
        let mut out = vec![Vec4::ZERO; n * samples];
        let reps = (2_000_000 / n).max(1) / 10;
        let mut best_f = f64::INFINITY;
        let mut best_k = f64::INFINITY;
        let kb = workloads::kurbo_cubics(&cubics);
        let mut pts = vec![kurbo::Point::ZERO; n * samples];
        for _ in 0..5 {
            let t = Instant::now();
            for _ in 0..reps {
                fast.grid_into(samples, &mut out, Threads::One).unwrap();
                std::hint::black_box(&out);
            }
            best_f = best_f.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            for _ in 0..reps {
                for (c, row) in kb.iter().zip(pts.chunks_mut(samples)) {
                    for (k, o) in row.iter_mut().enumerate() {
                        *o = c.eval(k as f64 / (samples - 1) as f64);
                    }
                }
                std::hint::black_box(&pts);
            }
            best_k = best_k.min(t.elapsed().as_secs_f64());
        }
        let e = (n * samples * reps) as f64;
        println!(
            "{n} cubics x {samples}: cpu-fast {:.3e}/s, kurbo {:.3e}/s, ratio {:.2}",
            e / best_f,
            e / best_k,
            best_k / best_f
        );
    }
}
