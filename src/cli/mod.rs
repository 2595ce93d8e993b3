//! Command-line parsing and the subcommands.

mod bench;
mod crowd;
mod demo;
mod gltf;
mod output;
mod plot;
mod progress;
mod render;
mod table;
mod usd;

use output::Output;
pub use output::partials::on_signals;
pub use output::stdout_closed;
use table::{Table, Times};

/// Prints a line to standard output (`?` on the way: a closed standard
/// output ends the command quietly).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::cli::output::say(format_args!($($t)*))?
    };
}
pub(crate) use outln;

use clap::{Parser, Subcommand, ValueEnum};
use inbetween::arclen::{self, Adaptive, ArcTable};
use inbetween::bake::{self, BakeChannel, Baker};
use inbetween::gpu::Gpu;
use inbetween::json::{self, Document};
use inbetween::velocity::{Profile, motion};
use inbetween::{Error, Result, Track};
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
    /// terminal).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    quiet: u8,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate every channel of a keyframe file at a list of times.
    #[command(
        after_help = "Examples:\n  inbetween eval examples/walk.json --samples 5\n  inbetween eval examples/rig.glb --times 0:1:0.25 --derivative --format json -o rig.json"
    )]
    Eval(EvalArgs),
    /// Arc length of one channel, with its table.
    #[command(
        after_help = "Example:\n  inbetween arclength examples/walk.json --channel position --method uniform --intervals 64"
    )]
    Arclength(ArclengthArgs),
    /// Positions at constant speed or eased, one row per frame.
    #[command(
        after_help = "Example:\n  inbetween sample examples/walk.json --channel position --frames 120 --profile ease:0.2,0.8 --derivative"
    )]
    Sample(SampleArgs),
    /// Draw the channels of a file as an SVG or PNG picture.
    #[command(
        after_help = "Examples:\n  inbetween plot examples/walk.json -o walk.svg\n  inbetween plot examples/walk.json --channel position -o walk.png"
    )]
    Plot(PlotArgs),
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
    Info(InfoArgs),
    /// Measure this machine's write bandwidth, then every variant side by side.
    #[command(after_help = "Example:\n  inbetween bench --quick --format json -o bench.json")]
    Bench(bench::BenchArgs),
    /// Bake a keyframe file into a glTF animation that every engine plays.
    #[command(
        after_help = "Examples:\n  inbetween bake examples/kochanek-bartels.json -o kb.glb\n  inbetween bake examples/polynomial.json -o poly.gltf --max-error 1e-5\n  inbetween bake examples/walk.json -o walk.glb --profile ease:0.2,0.8"
    )]
    Bake(BakeArgs),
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

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("when").required(true).args(["samples", "times", "at"])))]
struct EvalArgs {
    /// JSON keyframe file, or a glTF 2.0 file (.gltf, .glb).
    file: PathBuf,
    /// glTF: the animation to evaluate, by name or index (needed when the
    /// file has several).
    #[arg(long)]
    animation: Option<String>,
    /// glTF: normalise rotation keys that are not unit length instead of failing.
    #[arg(long)]
    normalize: bool,
    /// glTF: read buffer files wherever their URIs point (only for files you
    /// trust; by default only regular files inside the model's folder).
    #[arg(long)]
    allow_outside_folder: bool,
    /// glTF: refuse what the specification forbids but players accept
    /// (without it: a notice on stderr).
    #[arg(long)]
    strict: bool,
    /// N evenly spaced times over the file's key range (the last on the last
    /// key); at most 10^9, written as they are computed.
    #[arg(long)]
    samples: Option<usize>,
    /// Times A, A+STEP, ... up to B, written A:B:STEP (A and B may be negative).
    #[arg(long, allow_hyphen_values = true)]
    times: Option<String>,
    /// Explicit times, comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    at: Option<Vec<f64>>,
    /// Also print d/dt of every channel.
    #[arg(long)]
    derivative: bool,
    #[command(flatten)]
    out: OutputArgs,
    #[command(flatten)]
    dev: DeviceArgs,
}

#[derive(clap::Args, Debug)]
struct InfoArgs {
    /// A .gltf or .glb file to list (without one: the GPU).
    file: Option<PathBuf>,
    /// Normalise rotation keys that are not unit length instead of failing.
    #[arg(long)]
    normalize: bool,
    /// Read buffer files wherever their URIs point (trusted files only).
    #[arg(long)]
    allow_outside_folder: bool,
    /// Refuse what the glTF specification forbids but players accept.
    #[arg(long)]
    strict: bool,
}

impl EvalArgs {
    fn gltf_options(&self) -> inbetween::gltf::GltfOptions {
        inbetween::gltf::GltfOptions {
            normalize_rotations: self.normalize,
            allow_outside_folder: self.allow_outside_folder,
            strict: self.strict,
        }
    }
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Method {
    Uniform,
    Adaptive,
    Quadrature,
}

#[derive(clap::Args, Debug)]
struct ArclengthArgs {
    /// JSON keyframe file.
    file: PathBuf,
    /// The channel to measure.
    #[arg(long)]
    channel: String,
    /// Table construction (the GPU builds uniform tables; adaptive and
    /// quadrature run on the CPU).
    #[arg(long, value_enum, default_value = "adaptive")]
    method: Method,
    /// Table intervals (uniform, quadrature), 1 to 10^7.
    #[arg(long, visible_alias = "samples", default_value_t = 256)]
    intervals: usize,
    /// Split threshold of the adaptive method, in length units.
    #[arg(long, default_value_t = 1e-6)]
    epsilon: f64,
    /// Absolute accuracy of the quadrature.
    #[arg(long, default_value_t = 1e-9)]
    accuracy: f64,
    #[command(flatten)]
    out: OutputArgs,
    #[command(flatten)]
    dev: DeviceArgs,
}

#[derive(clap::Args, Debug)]
struct SampleArgs {
    /// JSON keyframe file.
    file: PathBuf,
    /// The channel to move along.
    #[arg(long)]
    channel: String,
    /// Number of frames (τ = 0 to 1 inclusive), at most 10^9.
    #[arg(long)]
    frames: usize,
    /// constant, ease-sine, or ease:A,B (accelerate until A, decelerate from B).
    #[arg(long, default_value = "constant")]
    profile: String,
    /// Intervals of the arc-length table that T(s) is looked up in, 1 to 10^7.
    #[arg(long, default_value_t = 1024)]
    table: usize,
    /// Newton steps that refine T(s) on the true curve, 0 to 255.
    #[arg(long, default_value_t = 1)]
    newton: u32,
    /// Also print the velocity per unit of τ (`<channel>.dx ...`).
    #[arg(long)]
    derivative: bool,
    #[command(flatten)]
    out: OutputArgs,
    #[command(flatten)]
    dev: DeviceArgs,
}

#[derive(clap::Args, Debug)]
struct BakeArgs {
    /// JSON keyframe file.
    file: PathBuf,
    /// The glTF file to write: .glb (binary) or .gltf (JSON, buffer embedded).
    #[arg(short, long)]
    output: PathBuf,
    /// Largest error of a resampled channel (distance in its units; radians
    /// for rotations).
    #[arg(long, default_value_t = 1e-4)]
    max_error: f64,
    /// Resample at this many keys per second instead of adaptively (at most
    /// 10^6 keys a channel; more is refused).
    #[arg(long)]
    rate: Option<f64>,
    /// Re-time every translation channel: constant, ease-sine or ease:A,B.
    #[arg(long)]
    profile: Option<String>,
    /// The animation's name in the file.
    #[arg(long, default_value = "animation")]
    name: String,
    /// The client the file is for: generic (CUBICSPLINE keys, as the glTF
    /// specification plays them) or blender (LINEAR keys placed so that
    /// Blender's importer, which drops CUBICSPLINE tangents and
    /// interpolates quaternions component-wise, plays them within
    /// --max-error).
    #[arg(long, value_enum, default_value = "generic")]
    target: BakeTarget,
}

/// `bake --target`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum BakeTarget {
    /// Any glTF client that follows the specification.
    Generic,
    /// Blender's glTF importer (and others that drop CUBICSPLINE tangents).
    Blender,
}

#[derive(clap::Args, Debug)]
struct PlotArgs {
    /// JSON keyframe file.
    file: PathBuf,
    /// Output file: SVG, or PNG when it ends in .png.
    #[arg(short, long)]
    output: PathBuf,
    /// A channel to draw (repeatable; default: all, at most 8).
    #[arg(long)]
    channel: Vec<String>,
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    progress::set_quiet(cli.quiet > 0);
    match cli.command {
        None => crowd::run(&crowd::CrowdArgs::default()),
        Some(Command::Eval(a)) => eval(&a),
        Some(Command::Arclength(a)) => arclength(&a),
        Some(Command::Sample(a)) => sample(&a),
        Some(Command::Plot(a)) => plot::run(&a.file, &a.output, &a.channel),
        Some(Command::Crowd(a)) => crowd::run(&a),
        Some(Command::Info(a)) => match &a.file {
            Some(f) if gltf::is_gltf(f) => gltf::info(
                f,
                inbetween::gltf::GltfOptions {
                    normalize_rotations: a.normalize,
                    allow_outside_folder: a.allow_outside_folder,
                    strict: a.strict,
                },
            ),
            Some(f) => Err(Error::Usage(format!(
                "{}: info reads .gltf and .glb files",
                f.display()
            ))),
            None => info(),
        },
        Some(Command::Bench(a)) => bench::run(&a),
        Some(Command::Bake(a)) => bake_gltf(&a),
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
            eprintln!(
                "inbetween: the GPU adapter '{name}' is a CPU-type adapter (software, on this machine's cores), slower than the CPU path: using the CPU (--device gpu runs on it)"
            );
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
                eprintln!("inbetween: no GPU ({e}); using the CPU");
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

fn eval(a: &EvalArgs) -> Result<()> {
    if gltf::is_gltf(&a.file) {
        return gltf::eval(a);
    }
    if a.animation.is_some() {
        return Err(Error::Usage(format!(
            "{}: --animation is for glTF files (.gltf, .glb)",
            a.file.display()
        )));
    }
    let doc = json::load(&a.file)?;
    let tracks: Vec<&Track> = doc.clip.channels().collect();
    let rots = &doc.rotations;
    if tracks.is_empty() && rots.is_empty() {
        return Err(Error::Usage(format!(
            "{}: the file has no channels",
            a.file.display()
        )));
    }
    let times = Times::from_args(a.samples, a.times.as_deref(), a.at.as_deref(), || {
        doc.clip
            .range()
            .into_iter()
            .chain(rots.iter().map(|r| r.range()))
            .reduce(|x, y| (x.0.min(y.0), x.1.max(y.1)))
            .unwrap_or((0.0, 0.0))
    })?;
    let gpu = pick_gpu(a.dev.device)?;
    let mut channels: Vec<BakeChannel> = tracks.iter().map(|t| BakeChannel::track(t)).collect();
    channels.extend(rots.iter().map(BakeChannel::rotation));
    let baker = Baker::new(channels, device(gpu.as_ref())).map_err(|e| doc.locate(e))?;
    for name in baker.cpu_only() {
        eprintln!("inbetween: channel '{name}' is a global polynomial; evaluated on the CPU");
    }
    let names = table::unique_names(
        tracks
            .iter()
            .map(|t| t.name())
            .chain(rots.iter().map(|r| r.name())),
    );
    let mut cols = vec!["t".to_owned()];
    for (t, n) in tracks.iter().zip(&names) {
        channel_columns(&mut cols, n, t.dim(), a.derivative);
    }
    for n in &names[tracks.len()..] {
        cols.extend(["x", "y", "z", "w"].map(|c| format!("{n}.{c}")));
        if a.derivative {
            cols.extend(["wx", "wy", "wz"].map(|c| format!("{n}.{c}")));
        }
    }
    let shape = table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let table = a.out.table(&[], &cols, shape)?;
    let width = tracks.iter().map(|t| t.dim()).sum::<usize>() + 4 * rots.len();
    stream(table, &times, width, a.derivative, &baker)
}

/// The bake device for an optional GPU.
pub fn device(gpu: Option<&Gpu>) -> bake::Device<'_> {
    gpu.map_or(bake::Device::Cpu, bake::Device::Gpu)
}

/// Bakes `times` chunk by chunk (about [`table::CHUNK_EVALUATIONS`]
/// components at a time, `width` per time) and writes every channel's
/// values (and derivatives) as a row per time.
pub fn stream(
    mut table: Table,
    times: &Times,
    width: usize,
    derivative: bool,
    baker: &Baker,
) -> Result<()> {
    // a bar for bakes of a second or more (about 10⁶ rows)
    let bar = if times.len() >= 1_000_000 {
        progress::bar(times.len() as u64, "bake", "rows")
    } else {
        indicatif::ProgressBar::hidden()
    };
    for range in times.chunks(table::CHUNK_EVALUATIONS / width.max(1)) {
        bar.inc(range.len() as u64);
        let ts = times.chunk(range);
        let baked = baker.bake(&ts, derivative)?;
        for (k, &t) in ts.iter().enumerate() {
            table.row(t);
            for c in &baked.channels {
                table.cells(&c.name, "value", c.value(k))?;
                if derivative {
                    table.cells(&c.name, "derivative", c.derivative(k))?;
                }
            }
            table.end_row()?;
        }
    }
    bar.finish_and_clear();
    table.finish()
}

fn channel<'d>(doc: &'d Document, file: &Path, name: &str) -> Result<&'d Track> {
    doc.clip.channel(name).ok_or_else(|| {
        let names: Vec<&str> = doc.clip.channels().map(|t| t.name()).collect();
        if doc.rotations.iter().any(|r| r.name() == name) {
            return Error::Usage(format!(
                "{}: '{name}' is a rotation; arc length and sampling work on value channels ({names:?})",
                file.display()
            ));
        }
        Error::Usage(format!(
            "{}: no channel '{name}' (the file has {names:?})",
            file.display()
        ))
    })
}

/// The most intervals of an arc-length table from the command line (uniform
/// and quadrature tables: 48 bytes an entry while it is built).
pub const MAX_TABLE_INTERVALS: usize = 10_000_000;

/// A positive, finite number for `flag`.
fn positive(flag: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(Error::Usage(format!(
            "{flag} {x}: expected a finite number > 0"
        )))
    }
}

/// `--intervals` / `--table` checked: 1 to [`MAX_TABLE_INTERVALS`].
fn table_intervals(flag: &str, k: usize) -> Result<usize> {
    if k == 0 {
        return Err(Error::Usage(format!(
            "{flag} 0: a table needs at least 1 interval"
        )));
    }
    if k > MAX_TABLE_INTERVALS {
        return Err(Error::TooLarge {
            what: format!("{flag} (table intervals)"),
            count: k as f64,
            limit: MAX_TABLE_INTERVALS as u64,
            bytes: Some(k as f64 * 48.0),
        });
    }
    Ok(k)
}

/// Whether the GPU holds a table of `k` intervals (its grid of `k + 1`
/// times: at most [`inbetween::packed::batch::MAX_GRID_SAMPLES`]).
fn gpu_table_fits(flag: &str, k: usize) -> std::result::Result<(), String> {
    let max = inbetween::packed::batch::MAX_GRID_SAMPLES - 1;
    if k > max {
        Err(format!(
            "{flag} {k}: the GPU's tables hold at most {max} intervals; the CPU takes more (--device cpu)"
        ))
    } else {
        Ok(())
    }
}

/// The GPU for a stage it can run: `None` for the CPU; `auto` takes the
/// CPU without a word where `gpu_can` is false, `gpu` is then an error
/// that says why.
fn pick_gpu_for(device: Device, gpu_can: std::result::Result<(), String>) -> Result<Option<Gpu>> {
    match (device, gpu_can) {
        (Device::Gpu, Err(why)) => Err(Error::Usage(format!("--device gpu: {why}"))),
        (Device::Auto, Err(_)) => Ok(None),
        _ => pick_gpu(device),
    }
}

fn arclength(a: &ArclengthArgs) -> Result<()> {
    let accuracy = positive("--accuracy", a.accuracy)?;
    if a.method != Method::Adaptive {
        table_intervals("--intervals", a.intervals)?;
    }
    let doc = json::load(&a.file)?;
    let t = channel(&doc, &a.file, &a.channel)?;
    // the GPU's tables are those that `sample` inverts: true lengths at
    // equal time steps, the f32 twin of `--method quadrature`
    let can = if a.method == Method::Quadrature {
        doc.check_f32()
            .map_err(|_| "the channel's keys do not fit f32".to_owned())
            .and(gpu_table_fits("--intervals", a.intervals))
    } else {
        Err("the GPU builds tables of true lengths only (--method quadrature); uniform and adaptive are the lecture's chord tables, on the CPU".to_owned())
    };
    let gpu = pick_gpu_for(a.dev.device, can)?;
    let (ts, s_len, length): (Vec<f64>, Vec<f64>, f64) = if let Some(g) = &gpu {
        let batch = inbetween::packed::Batch::from_tracks([t])?;
        let up = g.upload(&batch)?;
        let s_len: Vec<f64> = g
            .read_tables(&g.build_tables(&up, a.intervals)?)?
            .into_iter()
            .map(f64::from)
            .collect();
        let grid = ArcTable::uniform_times(t, a.intervals);
        let l = s_len.last().copied().unwrap_or(0.0);
        (grid, s_len, l)
    } else {
        let table = match a.method {
            Method::Uniform => ArcTable::uniform(t, a.intervals),
            Method::Adaptive => {
                let eps = positive("--epsilon", a.epsilon)?;
                let (table, report) = ArcTable::adaptive_report(t, Adaptive::new(eps));
                if report.capped {
                    eprintln!(
                        "inbetween: --epsilon {eps:e} was not reached within the table's cap of {} entries; the entries went where the chords were worst, and the worst chord excess left is {:e}",
                        report.cap, report.worst_excess
                    );
                }
                table
            }
            Method::Quadrature => ArcTable::quadrature(t, a.intervals, accuracy),
        };
        let l = table.length();
        (table.t, table.s_len, l)
    };
    let reference = arclen::length(t, accuracy);
    if t.interpolation() == inbetween::Interpolation::Step && length != reference {
        eprintln!(
            "inbetween: channel '{}' is a step channel: it jumps from key to key, so its table's length ({length}) counts the jumps, while the integral of its speed (reference_length) is {reference}",
            t.name()
        );
    }
    let cols = ["t", "s", "S"].map(String::from);
    let meta = [
        ("length", length),
        ("reference_length", reference),
        ("accuracy", accuracy),
    ];
    let shape = table::Shape {
        rows: ts.len(),
        f64_columns: 3,
    };
    let mut out = a.out.table(&meta, &cols, shape)?;
    for (i, (&ti, &si)) in ts.iter().zip(&s_len).enumerate() {
        out.row(ti);
        out.number(if length > 0.0 {
            si / length
        } else {
            i as f64 / (ts.len().max(2) - 1) as f64
        });
        out.number(si);
        out.end_row()?;
    }
    out.finish()
}

/// Frames written per chunk by `sample` (memory stays bounded).
const SAMPLE_CHUNK: usize = 1 << 18;

fn sample(a: &SampleArgs) -> Result<()> {
    let frames = table::check_rows("--frames", a.frames as f64)?;
    let k = table_intervals("--table", a.table)?;
    if a.newton > 255 {
        return Err(Error::Usage(format!(
            "--newton {}: at most 255 steps",
            a.newton
        )));
    }
    let doc = json::load(&a.file)?;
    doc.check_f32()?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let profile = Profile::parse(&a.profile)?;
    let gpu = pick_gpu_for(a.dev.device, gpu_table_fits("--table", a.table))?;
    let mut cols = vec!["frame".to_owned(), "tau".to_owned()];
    channel_columns(&mut cols, t.name(), t.dim(), a.derivative);
    let shape = table::Shape {
        rows: frames,
        f64_columns: 2,
    };
    let mut out = a.out.table(&[], &cols, shape)?;
    let tau_of = |f: usize| {
        if frames > 1 {
            f as f64 / (frames - 1) as f64
        } else {
            0.0
        }
    };
    let dim = t.dim();
    if let Some(g) = &gpu {
        let sampler = inbetween::gpu::TrackSampler::new(g, t, k, &profile)?;
        for start in (0..frames).step_by(SAMPLE_CHUNK) {
            let end = (start + SAMPLE_CHUNK).min(frames);
            let got = sampler.sample(g, (start..end).map(tau_of), a.newton, a.derivative)?;
            for (i, f) in (start..end).enumerate() {
                out.row(f as f64);
                out.number(tau_of(f));
                out.cells(t.name(), "value", &got.values[i][..dim])?;
                if a.derivative {
                    out.cells(t.name(), "derivative", &got.derivs[i][..dim])?;
                }
                out.end_row()?;
            }
        }
        return out.finish();
    }
    let arc = ArcTable::arcs(t, k);
    for f in 0..frames {
        let tau = tau_of(f);
        let (p, v) = motion(t, &arc, &profile, tau, a.newton as usize);
        out.row(f as f64);
        out.number(tau);
        out.cells(t.name(), "value", &p.as_vec4().to_array()[..dim])?;
        if a.derivative {
            out.cells(t.name(), "derivative", &v.as_vec4().to_array()[..dim])?;
        }
        out.end_row()?;
    }
    out.finish()
}

fn bake_gltf(a: &BakeArgs) -> Result<()> {
    use inbetween::gltf::{ExportOptions, ExportTarget, GltfExport};
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("glb" | "gltf")) {
        return Err(Error::Usage(format!(
            "-o {}: bake writes .glb or .gltf files",
            a.output.display()
        )));
    }
    if gltf::is_gltf(&a.file) {
        return Err(Error::Usage(format!(
            "{}: bake takes a JSON keyframe file, this is glTF (`inbetween eval` and `info` read it)",
            a.file.display()
        )));
    }
    // the output must not replace the input it is made from
    if let (Ok(i), Ok(o)) = (a.file.canonicalize(), a.output.canonicalize()) {
        if i == o {
            return Err(Error::Usage(format!(
                "-o {}: that is the input file",
                a.output.display()
            )));
        }
    }
    let doc = json::load(&a.file)?;
    let options = ExportOptions {
        max_error: a.max_error,
        rate: a.rate,
        profile: a.profile.as_deref().map(Profile::parse).transpose()?,
        name: a.name.clone(),
        target: match a.target {
            BakeTarget::Generic => ExportTarget::Generic,
            BakeTarget::Blender => ExportTarget::Blender,
        },
    };
    let export = GltfExport::from_document(&doc, &options)?;
    for c in GltfExport::skipped(&doc) {
        eprintln!("inbetween: curve '{c}' has no time and is not exported");
    }
    let bytes = if ext.as_deref() == Some("glb") {
        export.to_glb()?
    } else {
        export.to_gltf()?
    };
    // the report first: where it cannot be printed (a closed or full
    // standard output) no file is left behind
    for r in &export.report {
        let how = match r.measured_error {
            _ if r.exact => "exact".to_owned(),
            Some(e) if r.resampled => {
                format!("resampled, max error {e:.2e} (allowed {:e})", a.max_error)
            }
            Some(e) => format!(
                "its own keys, max error {e:.2e} in f32 (allowed {:e})",
                a.max_error
            ),
            None => "resampled".to_owned(),
        };
        outln!(
            "{} -> {}/{}: {} key{}, {}, {how}{}",
            r.channel,
            r.node,
            r.path.name(),
            r.keys,
            if r.keys == 1 { "" } else { "s" },
            r.sampler,
            r.note
                .as_deref()
                .map(|n| format!("; {n}"))
                .unwrap_or_default()
        );
    }
    if a.target == BakeTarget::Generic && export.report.iter().any(|r| r.sampler == "CUBICSPLINE") {
        eprintln!(
            "inbetween: note: Blender's glTF importer drops CUBICSPLINE tangents (it plays such channels with automatic handles, far from these keys); for Blender bake with --target blender"
        );
    }
    emit_bytes(Some(&a.output), &bytes)?;
    let said = output::say(format_args!("wrote {}", a.output.display()));
    if said.is_err() {
        let _ = std::fs::remove_file(&a.output);
    }
    said
}

fn info() -> Result<()> {
    let g = Gpu::new()?;
    let d = g.device();
    if let Some(i) = g.adapter_info() {
        outln!("adapter: {} ({:?}, {:?})", i.name, i.device_type, i.backend);
        outln!("driver: {} {}", i.driver, i.driver_info);
    }
    let l = d.limits();
    outln!(
        "max_storage_buffer_binding_size: {}",
        l.max_storage_buffer_binding_size
    );
    outln!("max_buffer_size: {}", l.max_buffer_size);
    outln!(
        "max_compute_workgroups_per_dimension: {}",
        l.max_compute_workgroups_per_dimension
    );
    outln!(
        "max_compute_invocations_per_workgroup: {}",
        l.max_compute_invocations_per_workgroup
    );
    outln!(
        "timestamp queries: {}",
        d.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    );
    let c = g.chunk_limits();
    outln!(
        "chunks: at most {} queries per dispatch, {} segments per binding",
        c.max_queries,
        c.max_segments
    );
    Ok(())
}
