//! CPU evaluation throughput of the f64 reference, per interpolant.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use inbetween::{Interpolation, Key, Track};
use std::hint::black_box;

fn track(interp: Interpolation, n: usize) -> Track {
    let keys = (0..n)
        .map(|i| {
            let x = i as f64;
            Key::new(x * 0.5, DVec3::new(x.sin(), x.cos(), 0.1 * x))
        })
        .collect();
    Track::new("bench", keys, interp).unwrap()
}

fn reference(c: &mut Criterion) {
    let mut g = c.benchmark_group("cpu-reference/track-eval");
    let queries = 10_000;
    g.throughput(Throughput::Elements(queries as u64));
    for interp in [
        Interpolation::Linear,
        Interpolation::CatmullRom,
        Interpolation::KochanekBartels,
    ] {
        let tr = track(interp, 64);
        let (t0, tn) = tr.range();
        g.bench_with_input(BenchmarkId::new(interp.name(), queries), &tr, |b, tr| {
            b.iter(|| {
                let mut acc = 0.0;
                for i in 0..queries {
                    let t = t0 + (tn - t0) * i as f64 / queries as f64;
                    acc += tr.eval(black_box(t)).x;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, reference);
criterion_main!(benches);
