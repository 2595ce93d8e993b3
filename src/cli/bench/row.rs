//! What every workload of the benchmark shares: the measured row, the
//! timer, the machine's description and the state handed from workload to
//! workload. The floor of `bench/`: it imports none of its siblings.

use inbetween::Result;
use inbetween::Track;
use inbetween::cpu::fast::FastBatch;
use inbetween::gpu::Gpu;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;

/// One measured line.
pub(super) struct Row {
    pub(super) group: &'static str,
    pub(super) variant: String,
    pub(super) evals: f64,
    pub(super) secs: f64,
    pub(super) bytes: f64,
    pub(super) note: String,
}

impl Row {
    /// A row without a note: `evals` evaluations in `secs`, `bytes`
    /// written per evaluation.
    pub(super) fn new(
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
    pub(super) fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }

    pub(super) fn rate(&self) -> f64 {
        self.evals / self.secs
    }
}

/// The CPU's model name and the SIMD extensions it has (from
/// `/proc/cpuinfo` on Linux, else the architecture), for the record.
pub(super) fn cpu_model() -> String {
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
pub(super) fn best(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Write bandwidth with all threads: a large fill, best of 3 (bytes/s).
pub(super) fn bandwidth(bytes: usize) -> f64 {
    let mut buf = vec![1u8; bytes];
    let per = bytes.div_ceil(rayon::current_num_threads().max(1));
    let s = best(3, || {
        buf.par_chunks_mut(per).for_each(|c| c.fill(0));
        black_box(&buf);
    });
    bytes as f64 / s
}

/// What every workload shares: the sizes, the grid's tracks and their fast
/// form, the GPU (or why there is none), and the rows measured so far.
pub(super) struct Bench {
    pub(super) quick: bool,
    pub(super) n_tracks: usize,
    pub(super) samples: usize,
    pub(super) threads: usize,
    /// Evaluations of the grid: `n_tracks * samples`.
    pub(super) evals: f64,
    pub(super) cr: Vec<Track>,
    pub(super) fast: FastBatch,
    pub(super) gpu: Result<Gpu>,
    pub(super) gpu_copy: Option<f64>,
    /// Bytes/s the store-only kernel writes (the GPU rows' ceiling).
    pub(super) gpu_ceiling: Option<f64>,
    pub(super) rows: Vec<Row>,
}
