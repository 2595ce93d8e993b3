//! The flags every computing subcommand shares (`--format`, `-o`,
//! `--device`) and the choice of GPU they lead to: the floor of the
//! command, imported by the subcommands, importing none of them.

use clap::ValueEnum;
use inbetween::Result;
use inbetween::gpu::Gpu;
use std::path::PathBuf;

use super::progress;

/// Output format of the computing subcommands.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values, RFC 4180 (a header row, then one row per time).
    Csv,
    /// `{"columns": [...], "rows": [[...], ...]}`.
    Json,
    /// NumPy `.npy`: one structured array, a field per column (times
    /// `<f8`, values `<f4`), streamed.
    Npy,
}

impl Format {
    /// The name `--format` takes for it.
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Json => "json",
            Format::Npy => "npy",
        }
    }
}

/// `--format` and `-o`, the same in every subcommand that writes a table.
#[derive(clap::Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Write to this file instead of standard output (nothing is written on error).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// `--device`, the same in every subcommand that computes.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct DeviceArgs {
    /// Where to compute: auto takes the GPU when there is a hardware one
    /// (else the CPU, with a notice: no adapter, or only a software one such
    /// as lavapipe, slower than the CPU path), cpu the f64 reference, gpu the
    /// GPU (software adapters too) or an error.
    #[arg(long, value_enum, default_value = "auto")]
    pub device: Device,
}

/// Where to evaluate.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Device {
    /// The GPU when a hardware adapter exists, else the CPU (with a
    /// notice; a CPU-type adapter such as lavapipe is slower than the CPU
    /// path).
    Auto,
    /// The CPU (f64 reference).
    Cpu,
    /// The GPU; an error when there is none.
    Gpu,
}

/// The GPU for `device`: `None` for the CPU. With `auto`, `None` and a
/// one-line notice on stderr where there is no adapter, or where the only
/// one is a CPU-type adapter (lavapipe, SwiftShader, WARP: its kernels run
/// on the cores the CPU path uses, 2–4× slower than it, and in f32 where
/// the CPU path is f64); `gpu` runs on whatever adapter there is.
pub fn pick_gpu(device: Device) -> Result<Option<Gpu>> {
    match pick_any_gpu(device)? {
        Some(g) if device == Device::Auto && g.is_cpu_adapter() => {
            let name = g.adapter_info().map(|i| i.name.clone()).unwrap_or_default();
            progress::notice(format_args!(
                "the GPU adapter '{name}' is a CPU-type adapter (software, on this machine's cores), slower than the CPU path: using the CPU (--device gpu runs on it)"
            ));
            Ok(None)
        }
        g => Ok(g),
    }
}

/// [`pick_gpu`], but `auto` takes a CPU-type adapter too: for what only the
/// GPU does (the crowd demo's side-by-side timing, drawing).
pub fn pick_any_gpu(device: Device) -> Result<Option<Gpu>> {
    match device {
        Device::Cpu => Ok(None),
        Device::Gpu => Gpu::new().map(Some),
        Device::Auto => match Gpu::new() {
            Ok(g) => Ok(Some(g)),
            Err(e) => {
                progress::notice(format_args!("no GPU ({e}); using the CPU"));
                Ok(None)
            }
        },
    }
}

/// The bake device for an optional GPU.
pub fn device(gpu: Option<&Gpu>) -> inbetween::bake::Device<'_> {
    gpu.map_or(inbetween::bake::Device::Cpu, inbetween::bake::Device::Gpu)
}
