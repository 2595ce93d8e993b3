//! `inbetween bench`: this machine's write bandwidth, then every variant
//! side by side in one run, with the peers on the same inputs. The
//! workloads are in `grid.rs` (the grid and the CPU peers) and `stages.rs`
//! (queries, tables, crowds, rotations).

mod grid;
mod stages;
use grid::{cubics_2d, grid, peers_1d};
use stages::{characters, queries, rotations, skeleton, velocity};

use inbetween::cpu::fast::FastBatch;
use inbetween::gpu::Gpu;
use inbetween::workloads;
use inbetween::{Interpolation, Result, Track};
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
    /// table (for people) or json (every row with its figures).
    #[arg(long, value_enum, default_value = "table")]
    pub format: BenchFormat,
    /// The same as --format json (kept for scripts that use it).
    #[arg(long, hide = true)]
    pub json: bool,
    /// Write to this file instead of standard output.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
}

/// What `bench` prints.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchFormat {
    /// Aligned columns with the machine's description above them.
    Table,
    /// One JSON document.
    Json,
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
const WORKLOADS: [fn(&mut Bench) -> Result<()>; 8] = [
    grid, peers_1d, cubics_2d, queries, velocity, rotations, skeleton, characters,
];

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
    let bar = super::progress::bar(WORKLOADS.len() as u64, "bench", "workloads");
    for workload in WORKLOADS {
        workload(&mut b)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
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
    if a.json || a.format == BenchFormat::Json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .zip(&fractions)
            .map(|(r, f)| serde_json::json!({"group": r.group, "variant": r.variant, "evaluations": r.evals, "seconds": r.secs, "per_second": r.rate(), "bytes_per_evaluation": r.bytes, "fraction_of_floor": r.rate() * r.bytes / bw, "fraction_of_gpu_ceiling": f, "note": r.note}))
            .collect();
        let doc = serde_json::json!({"bandwidth_bytes_per_second": bw, "gpu_copy_bytes_per_second": gpu_copy, "gpu_store_only_bytes_per_second": ceiling, "threads": threads, "gpu": gpu_name, "cpu": cpu_model(), "seconds": total, "rows": v});
        let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
        return super::emit(a.output.as_deref(), &format!("{text}\n"));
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
    super::emit(a.output.as_deref(), &s)
}
