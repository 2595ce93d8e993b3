//! criterion benchmarks, parameterised over the query count (10^3 .. 10^7):
//! grid evaluation, crowd queries, arc-length tables, constant-speed
//! sampling and rotation grids, for the f64 reference, the CPU fast path (1 thread and all),
//! the GPU, and the peers (`splines`, `kurbo`) on the same inputs.
//!
//! `cargo bench --bench eval` (all), `cargo bench --bench eval -- grid` (one group).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec4;
use inbetween::cpu::fast::{FastBatch, Threads};
use inbetween::gpu::Gpu;
use inbetween::workloads;
use inbetween::{Batch, Interpolation, Query};
use kurbo::{ParamCurve, ParamCurveArclen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 5] = [1_000, 10_000, 100_000, 1_000_000, 10_000_000];
/// Samples per track in the grid: size = tracks x SAMPLES.
const SAMPLES: usize = 1000;

fn gpu() -> Option<Gpu> {
    Gpu::new()
        .map_err(|e| eprintln!("no GPU for the benchmarks: {e}"))
        .ok()
}

fn grid(c: &mut Criterion) {
    let gpu = gpu();
    let mut g = c.benchmark_group("grid");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for n in SIZES {
        let (count, samples) = if n >= SAMPLES {
            (n / SAMPLES, SAMPLES)
        } else {
            (1, n)
        };
        let tr = workloads::tracks(count, 16, Interpolation::CatmullRom, 1);
        let fast = FastBatch::from_tracks(&tr).unwrap();
        let mut out = vec![Vec4::ZERO; count * samples];
        g.throughput(Throughput::Elements((count * samples) as u64));
        if n <= 100_000 {
            g.bench_with_input(BenchmarkId::new("cpu-reference", n), &tr, |b, tr| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for t in tr {
                        let (t0, tn) = t.range();
                        for k in 0..samples {
                            acc += t
                                .eval(t0 + (tn - t0) * k as f64 / (samples.max(2) - 1) as f64)
                                .x;
                        }
                    }
                    black_box(acc)
                })
            });
        }
        // the rows name the SIMD variant the grid dispatched to
        let variant = inbetween::cpu::fast::simd_variant();
        g.bench_function(BenchmarkId::new(format!("cpu-fast-1 {variant}"), n), |b| {
            b.iter(|| fast.grid_into(samples, &mut out, Threads::One).unwrap())
        });
        g.bench_function(
            BenchmarkId::new(format!("cpu-fast-all {variant}"), n),
            |b| b.iter(|| fast.grid_into(samples, &mut out, Threads::All).unwrap()),
        );
        if let Some(gpu) = &gpu {
            let up = gpu.upload(&Batch::from_tracks(&tr).unwrap()).unwrap();
            g.bench_function(BenchmarkId::new("gpu-dispatch", n), |b| {
                b.iter_custom(|iters| {
                    let t = gpu.time_grid(&up, samples, iters as usize).unwrap();
                    Duration::from_secs_f64(t.wall_s * iters as f64)
                })
            });
            g.bench_function(BenchmarkId::new("gpu-end-to-end", n), |b| {
                b.iter(|| black_box(gpu.read(&gpu.grid(&up, samples, false).unwrap()).unwrap()))
            });
        }
        if n <= 1_000_000 {
            // peers: splines (1D Catmull-Rom keys), kurbo (one cubic per track, 2D)
            let sp = workloads::splines_catmull_rom(&tr);
            let mut o = vec![0.0f32; count * samples];
            g.bench_function(BenchmarkId::new("peer-splines", n), |b| {
                b.iter(|| {
                    for ((s, t), row) in sp.iter().zip(&tr).zip(o.chunks_mut(samples)) {
                        let (t0, tn) = t.range();
                        for (k, x) in row.iter_mut().enumerate() {
                            *x = s
                                .clamped_sample(
                                    (t0 + (tn - t0) * k as f64 / (samples.max(2) - 1) as f64)
                                        as f32,
                                )
                                .unwrap_or(0.0);
                        }
                    }
                    black_box(&o);
                })
            });
            let kb: Vec<kurbo::CubicBez> = tr
                .iter()
                .map(|t| {
                    let x = t.segments()[0].bezier();
                    kurbo::CubicBez::new(
                        (x[0].x, x[0].y),
                        (x[1].x, x[1].y),
                        (x[2].x, x[2].y),
                        (x[3].x, x[3].y),
                    )
                })
                .collect();
            let mut p = vec![kurbo::Point::ZERO; count * samples];
            g.bench_function(BenchmarkId::new("peer-kurbo-eval", n), |b| {
                b.iter(|| {
                    for (c, row) in kb.iter().zip(p.chunks_mut(samples)) {
                        for (k, x) in row.iter_mut().enumerate() {
                            *x = c.eval(k as f64 / (samples.max(2) - 1) as f64);
                        }
                    }
                    black_box(&p);
                })
            });
        }
    }
    g.finish();
}

fn queries(c: &mut Criterion) {
    let gpu = gpu();
    let tr = workloads::tracks(1000, 16, Interpolation::KochanekBartels, 1);
    let fast = FastBatch::from_tracks(&tr).unwrap();
    let up = gpu.as_ref().map(|g| g.upload(&fast.batch).unwrap());
    let mut g = c.benchmark_group("queries");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for n in SIZES {
        let mut r = ChaCha8Rng::seed_from_u64(2);
        let q: Vec<Query> = (0..n)
            .map(|_| {
                let j = r.random_range(0..tr.len());
                let (t0, tn) = tr[j].range();
                Query {
                    track: j as u32,
                    t: r.random_range(t0..tn),
                }
            })
            .collect();
        let packed = fast.batch.pack_queries(&q).unwrap();
        let mut out = vec![Vec4::ZERO; n];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("cpu-fast-1", n), |b| {
            b.iter(|| fast.queries_into(&packed, &mut out, Threads::One))
        });
        g.bench_function(BenchmarkId::new("cpu-fast-all", n), |b| {
            b.iter(|| fast.queries_into(&packed, &mut out, Threads::All))
        });
        if let (Some(gpu), Some(up)) = (&gpu, &up) {
            g.bench_function(BenchmarkId::new("gpu-end-to-end", n), |b| {
                b.iter(|| black_box(gpu.read(&gpu.queries(up, &q, false).unwrap()).unwrap()))
            });
        }
    }
    g.finish();
}

fn arclength(c: &mut Criterion) {
    let gpu = gpu();
    let mut g = c.benchmark_group("arc-length");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    let k = 256;
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        // n table entries: n / (k + 1) tracks
        let tr = workloads::tracks((n / (k + 1)).max(1), 16, Interpolation::CatmullRom, 1);
        let batch = Batch::from_tracks(&tr).unwrap();
        g.throughput(Throughput::Elements((tr.len() * (k + 1)) as u64));
        g.bench_function(BenchmarkId::new("tables-cpu", n), |b| {
            b.iter(|| black_box(inbetween::cpu::arclen::tables(&batch, k).unwrap()))
        });
        if let Some(gpu) = &gpu {
            let up = gpu.upload(&batch).unwrap();
            g.bench_function(BenchmarkId::new("tables-gpu", n), |b| {
                b.iter(|| black_box(gpu.read_tables(&gpu.build_tables(&up, k).unwrap()).unwrap()))
            });
        }
    }
    // kurbo: arclen and inv_arclen at equal accuracy on the same cubics
    let cubics = workloads::cubics(1000, 3);
    let ours = workloads::cubic_tracks(&cubics);
    let kb = workloads::kurbo_cubics(&cubics);
    g.throughput(Throughput::Elements(1000));
    for acc in [1e-3, 1e-6, 1e-9] {
        g.bench_function(BenchmarkId::new("length-inbetween", acc), |b| {
            b.iter(|| {
                black_box(
                    ours.iter()
                        .map(|c| inbetween::arclen::length(c, acc))
                        .sum::<f64>(),
                )
            })
        });
        g.bench_function(BenchmarkId::new("length-kurbo", acc), |b| {
            b.iter(|| black_box(kb.iter().map(|c| c.arclen(acc)).sum::<f64>()))
        });
        g.bench_function(BenchmarkId::new("inverse-kurbo", acc), |b| {
            b.iter(|| {
                black_box(
                    kb.iter()
                        .map(|c| c.inv_arclen(0.5 * c.arclen(acc), acc))
                        .sum::<f64>(),
                )
            })
        });
        g.bench_function(BenchmarkId::new("inverse-inbetween", acc), |b| {
            b.iter(|| {
                black_box(
                    ours.iter()
                        .map(|c| {
                            let tab = inbetween::ArcTable::quadrature(c, 8, acc);
                            tab.t_of_s_newton(c, 0.5, 4)
                        })
                        .sum::<f64>(),
                )
            })
        });
    }
    g.finish();
}

fn constant_speed(c: &mut Criterion) {
    let gpu = gpu();
    let mut g = c.benchmark_group("constant-speed");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        let mut r = ChaCha8Rng::seed_from_u64(5);
        let paths = workloads::tracks(100, 16, Interpolation::CatmullRom, 1);
        let agents = (0..n)
            .map(|_| inbetween::crowd::Agent {
                path: r.random_range(0..100),
                profile: 0,
                start: 0.0,
                duration: r.random_range(2.0..8.0),
                offset: 0.0,
                loop_mode: inbetween::crowd::LoopMode::Loop,
            })
            .collect();
        let crowd = inbetween::crowd::Crowd::new(paths, vec![inbetween::Profile::Constant], agents)
            .unwrap();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("cpu-1", n), |b| {
            b.iter(|| black_box(crowd.eval_cpu(1.5).unwrap()))
        });
        if let Some(gpu) = &gpu {
            let up = gpu.upload_crowd(&crowd).unwrap();
            g.bench_function(BenchmarkId::new("gpu-end-to-end", n), |b| {
                b.iter(|| black_box(gpu.read_instances(&gpu.crowd(&up, 1.5).unwrap()).unwrap()))
            });
        }
    }
    g.finish();
}

/// Squad rotation tracks (16 keys), grid of orientations with angular
/// velocity: the f64 reference (duals), the f32 mirror, and the GPU.
fn rotations(c: &mut Criterion) {
    let gpu = gpu();
    let mut g = c.benchmark_group("rotations");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    let all = workloads::squad_tracks(1000, 9);
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        let count = (n / SAMPLES).max(1);
        let samples = n / count;
        let tr = &all[..count];
        let mut batch = Batch::new();
        for t in tr {
            batch.push_rotation(t).unwrap();
        }
        g.throughput(Throughput::Elements((count * samples) as u64));
        if n <= 100_000 {
            g.bench_function(BenchmarkId::new("cpu-reference", n), |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for t in tr {
                        let (t0, tn) = t.range();
                        for k in 0..samples {
                            let x = t0 + (tn - t0) * k as f64 / (samples - 1) as f64;
                            acc += t.eval_full(x).omega.x;
                        }
                    }
                    black_box(acc)
                })
            });
        }
        g.bench_function(BenchmarkId::new("cpu-mirror-1", n), |b| {
            b.iter(|| black_box(inbetween::cpu::eval::grid(&batch, samples, true).unwrap()))
        });
        if let Some(gpu) = &gpu {
            let up = gpu.upload(&batch).unwrap();
            g.bench_function(BenchmarkId::new("gpu-dispatch-readback", n), |b| {
                b.iter(|| black_box(gpu.read(&gpu.grid(&up, samples, true).unwrap()).unwrap()))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, grid, queries, arclength, constant_speed, rotations);
criterion_main!(benches);
