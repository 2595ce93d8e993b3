//! `inbetween bench`: this machine's write bandwidth, then every variant
//! side by side in one run, with the peers on the same inputs.

use glam::{DQuat, DVec3, Vec4};
use inbetween::arclen;
use inbetween::cpu::fast::{FastBatch, Threads};
use inbetween::gpu::{Gpu, Mapping};
use inbetween::workloads;
use inbetween::{
    Batch, Interpolation, Key, Query, Result, RotationInterpolation, RotationKey, RotationTrack,
    Track,
};
use kurbo::{ParamCurve, ParamCurveArclen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

/// Arguments of the benchmark.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// A smaller run that finishes in well under 30 seconds.
    #[arg(long)]
    pub quick: bool,
    /// Print the results as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One measured line.
struct Row {
    group: &'static str,
    variant: String,
    evals: f64,
    secs: f64,
    bytes: f64,
    note: String,
}

impl Row {
    /// A row without a note: `evals` evaluations in `secs`, `bytes`
    /// written per evaluation.
    fn new(
        group: &'static str,
        variant: impl Into<String>,
        evals: f64,
        secs: f64,
        bytes: f64,
    ) -> Self {
        Self {
            group,
            variant: variant.into(),
            evals,
            secs,
            bytes,
            note: String::new(),
        }
    }

    /// The row with a note.
    fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }

    fn rate(&self) -> f64 {
        self.evals / self.secs
    }
}

/// The CPU's model name and the SIMD extensions it has (from
/// `/proc/cpuinfo` on Linux, else the architecture), for the record.
fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split(':').nth(1))
            .map(|v| v.trim().to_owned())
    };
    let Some(model) = field("model name") else {
        return std::env::consts::ARCH.to_owned();
    };
    let flags = field("flags").unwrap_or_default();
    let simd: Vec<&str> = [
        "sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl",
    ]
    .into_iter()
    .filter(|f| flags.split_whitespace().any(|x| x == *f))
    .collect();
    format!("{model} ({})", simd.join(" "))
}

/// Best of `n` runs of `f`, in seconds.
fn best(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Write bandwidth with all threads: a large fill, best of 3 (bytes/s).
fn bandwidth(bytes: usize) -> f64 {
    let mut buf = vec![1u8; bytes];
    let per = bytes.div_ceil(rayon::current_num_threads().max(1));
    let s = best(3, || {
        buf.par_chunks_mut(per).for_each(|c| c.fill(0));
        black_box(&buf);
    });
    bytes as f64 / s
}

/// Runs the benchmark and prints the table (or JSON).
/// What every workload shares: the sizes, the grid's tracks and their fast
/// form, the GPU (or why there is none), and the rows measured so far.
struct Bench {
    quick: bool,
    n_tracks: usize,
    samples: usize,
    threads: usize,
    /// Evaluations of the grid: `n_tracks * samples`.
    evals: f64,
    cr: Vec<Track>,
    fast: FastBatch,
    gpu: Result<Gpu>,
    gpu_copy: Option<f64>,
    /// Bytes/s the store-only kernel writes (the GPU rows' ceiling).
    gpu_ceiling: Option<f64>,
    rows: Vec<Row>,
}

/// The workloads, in the order of the table.
const WORKLOADS: [fn(&mut Bench) -> Result<()>; 6] =
    [grid, peers_1d, cubics_2d, queries, velocity, rotations];

/// Runs the benchmark and prints the table (or JSON).
pub fn run(a: &BenchArgs) -> Result<()> {
    let started = Instant::now();
    let (n_tracks, samples, fill) = if a.quick {
        (2_000, 500, 256 << 20)
    } else {
        (10_000, 1_000, 1 << 30)
    };
    let bw = bandwidth(fill);
    let threads = rayon::current_num_threads();
    let cr = workloads::tracks(n_tracks, 16, Interpolation::CatmullRom, 1);
    let fast = FastBatch::from_tracks(&cr)?;
    let gpu = Gpu::new();
    let gpu_name = match &gpu {
        Ok(g) => g
            .adapter_info()
            .map(|i| format!("{} ({:?})", i.name, i.backend))
            .unwrap_or_default(),
        Err(e) => format!("none ({e})"),
    };
    let mut b = Bench {
        quick: a.quick,
        n_tracks,
        samples,
        threads,
        evals: (n_tracks * samples) as f64,
        cr,
        fast,
        gpu,
        gpu_copy: None,
        gpu_ceiling: None,
        rows: vec![],
    };
    for workload in WORKLOADS {
        workload(&mut b)?;
    }
    let evals = b.evals;
    let (mut rows, gpu_copy, ceiling) = (b.rows, b.gpu_copy, b.gpu_ceiling);
    // every GPU row as a fraction of the adapter's store-only ceiling
    let of_ceiling = |r: &Row| {
        ceiling
            .filter(|_| r.variant.starts_with("gpu") && r.bytes > 0.0)
            .map(|c| r.rate() * r.bytes / c)
    };
    let fractions: Vec<Option<f64>> = rows.iter().map(of_ceiling).collect();
    let total = started.elapsed().as_secs_f64();
    if a.json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .zip(&fractions)
            .map(|(r, f)| serde_json::json!({"group": r.group, "variant": r.variant, "evaluations": r.evals, "seconds": r.secs, "per_second": r.rate(), "bytes_per_evaluation": r.bytes, "fraction_of_floor": r.rate() * r.bytes / bw, "fraction_of_gpu_ceiling": f, "note": r.note}))
            .collect();
        let doc = serde_json::json!({"bandwidth_bytes_per_second": bw, "gpu_copy_bytes_per_second": gpu_copy, "gpu_store_only_bytes_per_second": ceiling, "threads": threads, "gpu": gpu_name, "cpu": cpu_model(), "seconds": total, "rows": v});
        let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
        return super::emit(None, &format!("{text}\n"));
    }
    for (r, f) in rows.iter_mut().zip(&fractions) {
        if let Some(f) = f {
            let sep = if r.note.is_empty() { "" } else { "; " };
            r.note = format!("{}{sep}{:.0}% of the store-only ceiling", r.note, f * 100.0);
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "cpu: {}", cpu_model());
    let _ = writeln!(
        s,
        "machine: {threads} threads; write bandwidth {:.1} GB/s (fill of {} MiB); gpu: {gpu_name}",
        bw / 1e9,
        fill >> 20
    );
    if let Some(c) = gpu_copy {
        let kernel = rows
            .iter()
            .find(|r| r.variant.starts_with("gpu kernel"))
            .map(|r| r.rate() * r.bytes);
        let _ = write!(
            s,
            "gpu copy bandwidth {:.1} GB/s (buffer to buffer, wall)",
            c / 1e9
        );
        if let Some(k) = kernel {
            let _ = write!(
                s,
                "; grid kernel writes {:.1} GB/s = {:.1}% of it",
                k / 1e9,
                100.0 * k / c
            );
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "grid: {n_tracks} Catmull-Rom tracks (3D, 16 keys) x {samples} samples = {evals:.0} evaluations\n"
    );
    let _ = writeln!(
        s,
        "{:<22} {:<46} {:>12} {:>6} {:>8} {:>10}  note",
        "workload", "variant", "per second", "B/ev", "floor", "vs first"
    );
    let mut first_of_group: Option<(&str, f64)> = None;
    for r in &rows {
        let base = match first_of_group {
            Some((g, b)) if g == r.group => b,
            _ => {
                first_of_group = Some((r.group, r.rate()));
                r.rate()
            }
        };
        let floor = r.rate() * r.bytes / bw;
        let _ = writeln!(
            s,
            "{:<22} {:<46} {:>12.3e} {:>6.0} {:>7.1}% {:>9.2}x  {}",
            r.group,
            r.variant,
            r.rate(),
            r.bytes,
            floor * 100.0,
            r.rate() / base,
            r.note
        );
    }
    let _ = writeln!(
        s,
        "\n'floor': evaluations/s x bytes written per evaluation / measured write bandwidth. 'vs first': against the first line of the workload. Total {total:.1} s."
    );
    super::emit(None, &s)
}

/// Workload: the grid: Catmull-Rom tracks, 3D, 16 keys; f64 reference, fast path, GPU.
fn grid(b: &mut Bench) -> Result<()> {
    let Bench {
        quick,
        n_tracks,
        samples,
        threads,
        evals,
        ref cr,
        ref fast,
        ref mut gpu,
        ref mut gpu_copy,
        ref mut gpu_ceiling,
        ref mut rows,
        ..
    } = *b;
    // grid evaluation of Catmull-Rom tracks, 3D, 16 keys
    let mut out = vec![Vec4::ZERO; n_tracks * samples];
    let sub = (n_tracks / 50).max(1);
    let s = best(2, || {
        let mut acc = 0.0;
        for t in &cr[..sub] {
            let (t0, tn) = t.range();
            for k in 0..samples {
                acc += t.eval(t0 + (tn - t0) * k as f64 / (samples - 1) as f64).x;
            }
        }
        black_box(acc);
    });
    rows.push(
        Row::new(
            "grid",
            "cpu-reference (f64, 1 thread)",
            (sub * samples) as f64,
            s,
            32.0,
        )
        .note(format!("{sub} tracks")),
    );
    let s = best(3, || {
        fast.grid_into(samples, &mut out, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new("grid", "cpu-fast (1 thread)", evals, s, 16.0));
    let s = best(5, || {
        fast.grid_into(samples, &mut out, Threads::All)
            .expect("grid")
    });
    rows.push(Row::new(
        "grid",
        format!("cpu-fast ({threads} threads)"),
        evals,
        s,
        16.0,
    ));
    if let Ok(g) = gpu {
        *gpu_copy = Some(g.copy_bandwidth(if quick { 128 << 20 } else { 1 << 30 }, 3)?);
        // the adapter's own ceiling: the grid's stores, nothing read
        let ceiling = g.time_store_only(n_tracks, samples, 3)?;
        let secs = ceiling.kernel_s.unwrap_or(ceiling.wall_s);
        *gpu_ceiling = Some(evals * 16.0 / secs);
        rows.push(
            Row::new("grid", "gpu store-only ceiling (kernel)", evals, secs, 16.0)
                .note("writes the grid's results, reads nothing"),
        );
        let batch = Batch::from_tracks(cr)?;
        let up = g.upload(&batch)?;
        let chosen = g.mapping();
        let other = match chosen {
            Mapping::Runs => Mapping::Lanes,
            Mapping::Lanes => Mapping::Runs,
        };
        for mapping in [chosen, other] {
            g.set_mapping(mapping);
            let timing = g.time_grid(&up, samples, 3)?;
            let which = if mapping == chosen {
                "this adapter's"
            } else {
                "the other"
            };
            rows.push(
                Row::new(
                    "grid",
                    format!("gpu kernel, {mapping:?} mapping (kernel)"),
                    evals,
                    timing.kernel_s.unwrap_or(timing.wall_s),
                    16.0,
                )
                .note(format!("{which} mapping")),
            );
        }
        g.set_mapping(chosen);
        let timing = g.time_grid(&up, samples, 3)?;
        rows.push(Row::new(
            "grid",
            "gpu dispatch (wall, submit to done)",
            evals,
            timing.wall_s,
            16.0,
        ));
        let s = best(2, || {
            let up = g.upload(&batch).expect("upload");
            let o = g.grid(&up, samples, false).expect("grid");
            black_box(g.read(&o).expect("read"));
        });
        rows.push(Row::new(
            "grid",
            "gpu end to end (upload, dispatch, readback)",
            evals,
            s,
            16.0,
        ));
    }
    Ok(())
}

/// Workload: 1-D Catmull-Rom and Bezier keys against `splines`.
fn peers_1d(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref cr,
        ref mut rows,
        ..
    } = *b;
    // peers, one thread, on the same inputs
    let peer_tracks = n_tracks / 4;
    let one_d = workloads::x_tracks(&cr[..peer_tracks]);
    let fast1 = FastBatch::from_tracks(&one_d)?;
    let mut out1 = vec![Vec4::ZERO; peer_tracks * samples];
    let pe = (peer_tracks * samples) as f64;
    let s = best(3, || {
        fast1
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "catmull-rom 1D",
        "cpu-fast (1 thread)",
        pe,
        s,
        16.0,
    ));
    let splines = workloads::splines_catmull_rom(&one_d);
    let s = best(3, || {
        black_box(workloads::splines_grid(&splines, &one_d, samples));
    });
    rows.push(Row::new(
        "catmull-rom 1D",
        "splines 5 (clamped_sample)",
        pe,
        s,
        4.0,
    ));
    // Bezier keys, 1D
    let bz: Vec<Track> = one_d
        .iter()
        .map(|t| {
            let k = t
                .keys()
                .iter()
                .map(|k| Key::new(k.t, k.v.x).with_in_out(k.v.x - 0.5, k.v.x + 0.5))
                .collect();
            Track::new(t.name(), k, Interpolation::Bezier).expect("valid")
        })
        .collect();
    let fastb = FastBatch::from_tracks(&bz)?;
    let s = best(3, || {
        fastb
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new("bezier 1D", "cpu-fast (1 thread)", pe, s, 16.0));
    let sb = workloads::splines_of(&bz, |k| splines::Interpolation::Bezier(k.v.x as f32 + 0.5));
    let s = best(3, || {
        black_box(workloads::splines_grid(&sb, &bz, samples));
    });
    rows.push(Row::new(
        "bezier 1D",
        "splines 5 (clamped_sample)",
        pe,
        s,
        4.0,
    ));
    Ok(())
}

/// Workload: cubic Beziers in 2D against kurbo: evaluation and arc length.
fn cubics_2d(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref mut rows,
        ..
    } = *b;
    // one cubic Bezier per track, 2D: kurbo's CubicBez::eval
    let peer_tracks = n_tracks / 4;
    let mut out1 = vec![Vec4::ZERO; peer_tracks * samples];
    let pe = (peer_tracks * samples) as f64;
    let cubics = workloads::cubics(peer_tracks, 3);
    let cubic_tracks = workloads::cubic_tracks(&cubics);
    let fastc = FastBatch::from_tracks(&cubic_tracks)?;
    let s = best(3, || {
        fastc
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "cubic bezier 2D",
        "cpu-fast (1 thread)",
        pe,
        s,
        16.0,
    ));
    let kb = workloads::kurbo_cubics(&cubics);
    let mut points = vec![kurbo::Point::ZERO; peer_tracks * samples];
    let s = best(3, || {
        for (c, row) in kb.iter().zip(points.chunks_mut(samples)) {
            for (k, o) in row.iter_mut().enumerate() {
                *o = c.eval(k as f64 / (samples - 1) as f64);
            }
        }
        black_box(&points);
    });
    rows.push(Row::new(
        "cubic bezier 2D",
        "kurbo 0.13 CubicBez::eval (f64)",
        pe,
        s,
        16.0,
    ));

    // arc length at equal accuracy
    let acc = 1e-6;
    let curves = &cubic_tracks[..(peer_tracks / 4).max(1)];
    let ncurves = curves.len() as f64;
    let s = best(3, || {
        black_box(curves.iter().map(|c| arclen::length(c, acc)).sum::<f64>());
    });
    rows.push(
        Row::new(
            "arc length 1e-6",
            "inbetween arclen::length (1 thread)",
            ncurves,
            s,
            8.0,
        )
        .note("curves/s"),
    );
    let s = best(3, || {
        black_box(
            kb[..curves.len()]
                .iter()
                .map(|c| c.arclen(acc))
                .sum::<f64>(),
        );
    });
    rows.push(Row::new("arc length 1e-6", "kurbo 0.13 arclen", ncurves, s, 8.0).note("curves/s"));
    Ok(())
}

/// Workload: queries: each (track, time) its own.
fn queries(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        threads,
        ref cr,
        ref fast,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    // crowd queries: each (track, time) its own
    let nq = n_tracks * samples / 10;
    let mut r = ChaCha8Rng::seed_from_u64(4);
    let queries: Vec<Query> = (0..nq)
        .map(|_| {
            let j = r.random_range(0..n_tracks);
            let (t0, tn) = cr[j].range();
            Query {
                track: j as u32,
                t: r.random_range(t0..tn),
            }
        })
        .collect();
    let packed = fast.batch.pack_queries(&queries)?;
    let mut qout = vec![Vec4::ZERO; nq];
    let s = best(3, || fast.queries_into(&packed, &mut qout, Threads::One));
    rows.push(Row::new(
        "queries",
        "cpu-fast (1 thread)",
        nq as f64,
        s,
        32.0,
    ));
    let s = best(3, || fast.queries_into(&packed, &mut qout, Threads::All));
    rows.push(Row::new(
        "queries",
        format!("cpu-fast ({threads} threads)"),
        nq as f64,
        s,
        32.0,
    ));
    if let Ok(g) = &gpu {
        let up = g.upload(&Batch::from_tracks(cr)?)?;
        let s = best(2, || {
            black_box(
                g.read(&g.queries(&up, &queries, false).expect("queries"))
                    .expect("read"),
            );
        });
        rows.push(Row::new(
            "queries",
            "gpu (pack, upload, dispatch, readback)",
            nq as f64,
            s,
            32.0,
        ));
    }
    Ok(())
}

/// Workload: arc-length tables and a constant-speed crowd.
fn velocity(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        threads,
        ref cr,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    // arc-length tables and constant-speed sampling
    let nq = n_tracks * samples / 10;
    let k = 256;
    let tab_tracks = &cr[..(n_tracks / 4).max(1)];
    let tb = Batch::from_tracks(tab_tracks)?;
    let te = (tab_tracks.len() * (k + 1)) as f64;
    let s = best(2, || {
        black_box(inbetween::cpu::arclen::tables(&tb, k).expect("tables"));
    });
    rows.push(
        Row::new("arc-length tables", "cpu mirror (1 thread)", te, s, 4.0)
            .note(format!("K = {k}, entries/s")),
    );
    if let Ok(g) = &gpu {
        let up = g.upload(&tb)?;
        let s = best(2, || {
            let t = g.build_tables(&up, k).expect("tables");
            black_box(g.read_tables(&t).expect("read"));
        });
        rows.push(
            Row::new("arc-length tables", "gpu (build and read back)", te, s, 4.0)
                .note(format!("K = {k}, entries/s")),
        );
    }
    // the bench's crowd and the demo's (`inbetween crowd` defaults) side by side
    for (agents, label) in [(nq / 4, "bench"), (100_000, "demo")] {
        let crowd = super::crowd::demo_crowd(agents, 1000)?;
        crowd_rows(&crowd, label, threads, gpu, rows)?;
    }
    // per-frame host cost of a crowd frame that stays on the GPU
    if let Ok(g) = &gpu {
        let crowd = super::crowd::demo_crowd(1000, 100)?;
        let mut up = g.upload_crowd(&crowd)?;
        g.crowd_frame(&mut up, 0.0, true)?;
        g.wait()?;
        let frames = 200;
        let mut host = 0.0;
        // the host's time in the call (encode, write the frame time,
        // submit); the GPU's work is waited for outside it
        for f in 0..frames {
            let t = Instant::now();
            g.crowd_frame(&mut up, f as f64 / 60.0, true)?;
            host += t.elapsed().as_secs_f64();
            g.wait()?;
        }
        g.wait()?;
        rows.push(
            Row::new(
                "crowd frame host cost",
                "gpu crowd_frame, 1,000 agents, no readback",
                frames as f64,
                host,
                0.0,
            )
            .note(format!(
                "{:.3} ms a frame on the host",
                host / frames as f64 * 1e3
            )),
        );
    }
    Ok(())
}

/// The rows of one crowd: the CPU mirror on one and all threads, and on
/// the GPU new buffers per frame, the resident frame (buffers and bind
/// groups kept, staging reused) and its kernel time.
fn crowd_rows(
    crowd: &inbetween::crowd::Crowd,
    label: &str,
    threads: usize,
    gpu: &Result<Gpu>,
    rows: &mut Vec<Row>,
) -> Result<()> {
    let group = "constant-speed crowd";
    let ne = crowd.agents().len() as f64;
    let note = format!(
        "{label}: {} agents on {} paths, agents/s",
        crowd.agents().len(),
        crowd.paths().len()
    );
    let s = best(2, || {
        black_box(crowd.eval_cpu(1.0).expect("crowd"));
    });
    rows.push(Row::new(group, "cpu mirror (1 thread)", ne, s, 32.0).note(note.clone()));
    let s = best(2, || {
        black_box(crowd.eval_cpu_threads(1.0, Threads::All).expect("crowd"));
    });
    rows.push(
        Row::new(
            group,
            format!("cpu mirror ({threads} threads)"),
            ne,
            s,
            32.0,
        )
        .note(note.clone()),
    );
    if let Ok(g) = &gpu {
        let mut up = g.upload_crowd(crowd)?;
        let s = best(2, || {
            black_box(
                g.read(&g.crowd(&up, 1.0, true).expect("crowd"))
                    .expect("read"),
            );
        });
        rows.push(
            Row::new(group, "gpu new buffers (dispatch, readback)", ne, s, 32.0).note(note.clone()),
        );
        g.crowd_frame(&mut up, 1.0, true)?;
        g.read_frame(&mut up)?;
        let s = best(3, || {
            g.crowd_frame(&mut up, 1.0, true).expect("crowd");
            black_box(g.read_frame(&mut up).expect("read"));
        });
        rows.push(
            Row::new(
                group,
                "gpu resident frame (dispatch, readback)",
                ne,
                s,
                32.0,
            )
            .note(note.clone()),
        );
        // four frames, each submitted with its readback before the one
        // before it is read
        let s = best(3, || {
            for f in 0..4 {
                g.crowd_frame_readback(&mut up, 1.0 + f as f64 / 60.0, true)
                    .expect("crowd");
                if f > 0 {
                    black_box(g.read_frame(&mut up).expect("read"));
                }
            }
            black_box(g.read_frame(&mut up).expect("read"));
        });
        rows.push(
            Row::new(
                group,
                "gpu resident frame, readback one frame behind",
                4.0 * ne,
                s,
                32.0,
            )
            .note(note.clone()),
        );
        let t = g.time_crowd(&mut up, 1.0, true, 3)?;
        rows.push(
            Row::new(
                group,
                "gpu resident frame (kernel)",
                ne,
                t.kernel_s.unwrap_or(t.wall_s),
                32.0,
            )
            .note(note),
        );
    }
    Ok(())
}

/// Workload: squad rotation tracks with angular velocity.
fn rotations(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    // rotations: squad tracks (16 keys), orientation and angular velocity
    let rot_tracks: Vec<RotationTrack> = {
        let mut r = ChaCha8Rng::seed_from_u64(7);
        (0..n_tracks / 4)
            .map(|i| {
                let mut t = 0.0;
                let keys = (0..16)
                    .map(|_| {
                        let q = DQuat::from_scaled_axis(DVec3::new(
                            r.random_range(-2.0..2.0),
                            r.random_range(-2.0..2.0),
                            r.random_range(-2.0..2.0),
                        ));
                        t += r.random_range(0.3..1.2);
                        RotationKey::new(t, q)
                    })
                    .collect();
                RotationTrack::new(&format!("r{i}"), keys, RotationInterpolation::Squad)
                    .expect("valid")
            })
            .collect()
    };
    let mut rot_batch = Batch::new();
    for t in &rot_tracks {
        rot_batch.push_rotation(t)?;
    }
    let rot_evals = (rot_tracks.len() * samples) as f64;
    let sub_r = (rot_tracks.len() / 50).max(1);
    let s = best(2, || {
        let mut acc = 0.0;
        for t in &rot_tracks[..sub_r] {
            let (t0, tn) = t.range();
            for k in 0..samples {
                acc += t
                    .eval_full(t0 + (tn - t0) * k as f64 / (samples - 1) as f64)
                    .omega
                    .x;
            }
        }
        black_box(acc);
    });
    rows.push(
        Row::new(
            "rotation grid (squad)",
            "cpu-reference (f64 duals, 1 thread)",
            (sub_r * samples) as f64,
            s,
            32.0,
        )
        .note(format!("{sub_r} tracks, with angular velocity")),
    );
    let s = best(2, || {
        black_box(inbetween::cpu::eval::grid(&rot_batch, samples, true).expect("grid"));
    });
    rows.push(
        Row::new(
            "rotation grid (squad)",
            "cpu mirror (f32 duals, 1 thread)",
            rot_evals,
            s,
            32.0,
        )
        .note(format!("{} tracks", rot_tracks.len())),
    );
    if let Ok(g) = &gpu {
        let up = g.upload(&rot_batch)?;
        let s = best(3, || {
            black_box(
                g.read(&g.grid(&up, samples, true).expect("grid"))
                    .expect("read"),
            );
        });
        rows.push(Row::new(
            "rotation grid (squad)",
            "gpu (dispatch, readback)",
            rot_evals,
            s,
            32.0,
        ));
    }
    Ok(())
}
