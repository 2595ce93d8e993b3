//! Command-line parsing and the subcommands.

mod bake;
mod bench;
mod crowd;
mod demo;
mod eval;
mod gltf;
mod info;
mod output;
mod plot;
mod progress;
mod render;
mod table;
mod texture;
mod usd;
mod velocity;

use output::Output;
pub use output::partials::on_signals;
pub use output::stdout_closed;
use table::Table;

/// Prints a line to standard output (`?` on the way: a closed standard
/// output ends the command quietly).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::cli::output::say(format_args!($($t)*))?
    };
}
pub(crate) use outln;

use clap::{Parser, Subcommand, ValueEnum};
use inbetween::Result;
use inbetween::gpu::Gpu;
use std::path::{Path, PathBuf};

/// Fills in the in-between frames of keyframed animation, on the GPU or the CPU.
///
/// With no subcommand it runs the crowd demo on built-in random paths.
#[derive(Parser, Debug)]
#[command(name = "inbetween", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// No progress bars (they are drawn on standard error only when it is a
    /// terminal) and no notices (such as which adapter runs); errors are
    /// still printed.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    quiet: u8,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate every channel of a keyframe file at a list of times.
    #[command(
        after_help = "Examples:\n  inbetween eval examples/walk.json --samples 5\n  inbetween eval examples/rig.glb --times 0:1:0.25 --derivative --format json -o rig.json"
    )]
    Eval(eval::EvalArgs),
    /// Arc length of one channel, with its table.
    #[command(
        after_help = "Example:\n  inbetween arclength examples/walk.json --channel position --method uniform --intervals 64"
    )]
    Arclength(velocity::ArclengthArgs),
    /// Positions at constant speed or eased, one row per frame.
    #[command(
        after_help = "Example:\n  inbetween sample examples/walk.json --channel position --frames 120 --profile ease:0.2,0.8 --derivative"
    )]
    Sample(velocity::SampleArgs),
    /// Draw the channels of a file as an SVG or PNG picture.
    #[command(
        after_help = "Examples:\n  inbetween plot examples/walk.json -o walk.svg\n  inbetween plot examples/walk.json --channel position -o walk.png"
    )]
    Plot(plot::PlotArgs),
    /// A crowd file's agents at every frame as a table, a USD point
    /// instancer, trails or an animation drawn on the GPU (--render);
    /// without a file, the demo: many agents on random paths, GPU and CPU
    /// side by side.
    #[command(
        after_help = "Examples:\n  inbetween crowd examples/crowd.json --frames 600 --format npy -o crowd.npy\n  inbetween crowd examples/crowd.json --frames 240 --fps 24 -o crowd.usda\n  inbetween crowd examples/crowd.json --render crowd.gif --frames 96 --fps 24 --size 480x270\n  inbetween crowd --agents 10000 --frames 30 -o trails.png"
    )]
    Crowd(crowd::CrowdArgs),
    /// The GPU adapter, backend and limits wgpu reports (or why there is
    /// none); with a glTF file, its animations and channels.
    #[command(after_help = "Examples:\n  inbetween info\n  inbetween info examples/rig.glb")]
    Info(info::InfoArgs),
    /// Measure this machine's write bandwidth, then every variant side by side.
    #[command(after_help = "Example:\n  inbetween bench --quick --format json -o bench.json")]
    Bench(bench::BenchArgs),
    /// Bake a keyframe file into a glTF animation that every engine plays.
    #[command(
        after_help = "Examples:\n  inbetween bake examples/kochanek-bartels.json -o kb.glb\n  inbetween bake examples/polynomial.json -o poly.gltf --max-error 1e-5\n  inbetween bake examples/walk.json -o walk.glb --profile ease:0.2,0.8"
    )]
    Bake(bake::BakeArgs),
    /// A skin's skinning matrices for every frame of an animation as a bone
    /// texture (OpenEXR f32 or 16-bit PNG) and a JSON sidecar.
    #[command(
        after_help = "Examples:\n  inbetween bake-texture examples/skinned.gltf --animation wave --fps 30 -o wave.exr\n  inbetween bake-texture model.glb --animation walk --fps 60 -o walk.png --skin hero"
    )]
    BakeTexture(texture::TextureArgs),
    /// Print a completion script for a shell (bash, zsh, fish, elvish, powershell).
    #[command(
        after_help = "Example:\n  inbetween completions bash > ~/.local/share/bash-completion/completions/inbetween"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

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

impl OutputArgs {
    /// Opens the output and starts a table on it in the chosen format.
    fn table(&self, meta: &[(&str, f64)], cols: &[String], shape: table::Shape) -> Result<Table> {
        Table::begin_with(
            Output::open(self.output.as_deref())?,
            self.format,
            meta,
            cols,
            shape,
        )
    }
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

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    progress::set_quiet(cli.quiet > 0);
    match cli.command {
        None => crowd::run(&crowd::CrowdArgs::default()),
        Some(Command::Eval(a)) => eval::run(&a),
        Some(Command::Arclength(a)) => velocity::arclength(&a),
        Some(Command::Sample(a)) => velocity::sample(&a),
        Some(Command::Plot(a)) => plot::run(&a.file, &a.output, &a.channel),
        Some(Command::Crowd(a)) => crowd::run(&a),
        Some(Command::Info(a)) => info::run(&a),
        Some(Command::Bench(a)) => bench::run(&a),
        Some(Command::Bake(a)) => bake::run(&a),
        Some(Command::BakeTexture(a)) => texture::run(&a),
        Some(Command::Completions { shell }) => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            let mut buf = vec![];
            clap_complete::generate(shell, &mut cmd, "inbetween", &mut buf);
            emit_bytes(None, &buf)
        }
    }
}

/// Writes `text` to `path` (see [`Output`]: nothing is left behind on
/// error), or to standard output.
pub fn emit(path: Option<&Path>, text: &str) -> Result<()> {
    output::emit_bytes(path, text.as_bytes())
}

/// [`emit`] for bytes.
pub fn emit_bytes(path: Option<&Path>, bytes: &[u8]) -> Result<()> {
    output::emit_bytes(path, bytes)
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

/// The value (and derivative) columns of one channel called `n` with
/// `dim` components: `n` and `n.d` for one component, else `n.x ...` and
/// `n.dx ...`.
pub(crate) fn channel_columns(cols: &mut Vec<String>, n: &str, dim: usize, derivative: bool) {
    if dim == 1 {
        cols.push(n.to_owned());
    } else {
        cols.extend(
            ["x", "y", "z", "w"][..dim]
                .iter()
                .map(|c| format!("{n}.{c}")),
        );
    }
    if derivative {
        if dim == 1 {
            cols.push(format!("{n}.d"));
        } else {
            cols.extend(
                ["dx", "dy", "dz", "dw"][..dim]
                    .iter()
                    .map(|c| format!("{n}.{c}")),
            );
        }
    }
}

/// The bake device for an optional GPU.
pub fn device(gpu: Option<&Gpu>) -> inbetween::bake::Device<'_> {
    gpu.map_or(inbetween::bake::Device::Cpu, inbetween::bake::Device::Gpu)
}
