//! The benchmark's figures as text: the aligned table for people, or one
//! JSON document (what `scripts/bench_table.py` turns into BENCHMARKS.md's
//! table and picture).

use super::row::{Row, cpu_model};
use std::fmt::Write as _;

/// A finished run: the machine's figures and every measured row.
pub(super) struct Run {
    /// Write bandwidth with all threads (bytes/s).
    pub(super) bandwidth: f64,
    /// The bytes of the fill that measured it.
    pub(super) fill: usize,
    pub(super) threads: usize,
    /// The adapter's name and backend, or why there is none.
    pub(super) gpu: String,
    pub(super) seconds: f64,
    pub(super) n_tracks: usize,
    pub(super) samples: usize,
    /// Evaluations of the grid.
    pub(super) evals: f64,
    /// The GPU's buffer-to-buffer copy bandwidth (bytes/s).
    pub(super) gpu_copy: Option<f64>,
    /// Bytes/s the store-only kernel writes.
    pub(super) ceiling: Option<f64>,
    pub(super) rows: Vec<Row>,
}

impl Run {
    /// Each row's rate × bytes as a fraction of the adapter's store-only
    /// ceiling (GPU rows that write something).
    fn of_ceiling(&self) -> Vec<Option<f64>> {
        self.rows
            .iter()
            .map(|r| {
                self.ceiling
                    .filter(|_| r.variant.starts_with("gpu") && r.bytes > 0.0)
                    .map(|c| r.rate() * r.bytes / c)
            })
            .collect()
    }
}

/// The run as one pretty-printed JSON document, with a final newline.
pub(super) fn json(run: &Run) -> String {
    let bw = run.bandwidth;
    let v: Vec<serde_json::Value> = run
        .rows
        .iter()
        .zip(&run.of_ceiling())
        .map(|(r, f)| serde_json::json!({"group": r.group, "variant": r.variant, "evaluations": r.evals, "seconds": r.secs, "per_second": r.rate(), "bytes_per_evaluation": r.bytes, "fraction_of_floor": r.rate() * r.bytes / bw, "fraction_of_gpu_ceiling": f, "note": r.note}))
        .collect();
    let doc = serde_json::json!({"bandwidth_bytes_per_second": bw, "gpu_copy_bytes_per_second": run.gpu_copy, "gpu_store_only_bytes_per_second": run.ceiling, "threads": run.threads, "gpu": run.gpu, "cpu": cpu_model(), "seconds": run.seconds, "rows": v});
    let text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    format!("{text}\n")
}

/// The run as aligned columns under the machine's description.
pub(super) fn table(mut run: Run) -> String {
    let fractions = run.of_ceiling();
    for (r, f) in run.rows.iter_mut().zip(&fractions) {
        if let Some(f) = f {
            let sep = if r.note.is_empty() { "" } else { "; " };
            r.note = format!("{}{sep}{:.0}% of the store-only ceiling", r.note, f * 100.0);
        }
    }
    let mut s = header(&run);
    let _ = writeln!(
        s,
        "{:<22} {:<46} {:>12} {:>6} {:>8} {:>10}  note",
        "workload", "variant", "per second", "B/ev", "floor", "vs first"
    );
    let mut first_of_group: Option<(&str, f64)> = None;
    for r in &run.rows {
        let base = match first_of_group {
            Some((g, b)) if g == r.group => b,
            _ => {
                first_of_group = Some((r.group, r.rate()));
                r.rate()
            }
        };
        let floor = r.rate() * r.bytes / run.bandwidth;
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
        "\n'floor': evaluations/s x bytes written per evaluation / measured write bandwidth. 'vs first': against the first line of the workload. Total {:.1} s.",
        run.seconds
    );
    s
}

/// The lines above the table: the CPU, the machine, the GPU's copy
/// bandwidth and the grid's size.
fn header(run: &Run) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "cpu: {}", cpu_model());
    let _ = writeln!(
        s,
        "machine: {} threads; write bandwidth {:.1} GB/s (fill of {} MiB); gpu: {}",
        run.threads,
        run.bandwidth / 1e9,
        run.fill >> 20,
        run.gpu
    );
    if let Some(c) = run.gpu_copy {
        let kernel = run
            .rows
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
        "grid: {} Catmull-Rom tracks (3D, 16 keys) x {} samples = {:.0} evaluations\n",
        run.n_tracks, run.samples, run.evals
    );
    s
}
