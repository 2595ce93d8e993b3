//! `inbetween bench`: this machine's write bandwidth, then every variant
//! side by side in one run, with the peers on the same inputs. The
//! workloads are in `grid.rs` (the grid and the CPU peers) and `stages.rs`
//! (queries, tables, crowds, rotations, joints, characters), over what
//! `row.rs` shares; `report.rs` writes the table or the JSON.

mod grid;
mod joints;
mod report;
mod row;
mod stages;
use grid::{cubics_2d, grid, peers_1d};
use joints::{characters, skeleton};
use row::{Bench, bandwidth};
use stages::{queries, rotations, velocity};

use inbetween::cpu::fast::FastBatch;
use inbetween::gpu::Gpu;
use inbetween::workloads;
use inbetween::{Interpolation, Result};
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
    let run = report::Run {
        bandwidth: bw,
        fill,
        threads,
        gpu: gpu_name,
        seconds: started.elapsed().as_secs_f64(),
        n_tracks,
        samples,
        evals: b.evals,
        gpu_copy: b.gpu_copy,
        ceiling: b.gpu_ceiling,
        rows: b.rows,
    };
    let text = if a.json || a.format == BenchFormat::Json {
        report::json(&run)
    } else {
        report::table(run)
    };
    super::output::emit(a.output.as_deref(), &text)
}
