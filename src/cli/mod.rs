//! Command-line parsing and the subcommands.

mod bench;
mod crowd;
mod gltf;
mod output;
mod plot;
mod table;

use output::Output;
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
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Fills in the in-between frames of keyframed animation, on the GPU or the CPU.
///
/// With no subcommand it runs the crowd demo on built-in random paths.
#[derive(Parser, Debug)]
#[command(name = "inbetween", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate every channel of a keyframe file at a list of times.
    Eval(EvalArgs),
    /// Arc length of one channel, with its table.
    Arclength(ArclengthArgs),
    /// Positions at constant speed or eased, one row per frame.
    Sample(SampleArgs),
    /// Draw the channels of a file as an SVG picture.
    Plot(PlotArgs),
    /// The crowd demo: many agents on random paths, GPU and CPU side by side.
    Crowd(crowd::CrowdArgs),
    /// The GPU adapter, backend and limits wgpu reports (or why there is
    /// none); with a glTF file, its animations and channels.
    Info(InfoArgs),
    /// Measure this machine's write bandwidth, then every variant side by side.
    Bench(bench::BenchArgs),
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Json,
}

/// Where to evaluate.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Device {
    /// The GPU when an adapter exists, else the CPU (with a notice).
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
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    format: Format,
    /// Where to evaluate.
    #[arg(long, value_enum, default_value = "auto")]
    device: Device,
    /// Write to this file instead of standard output (nothing is written on error).
    #[arg(short, long)]
    output: Option<PathBuf>,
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
    /// Table construction.
    #[arg(long, value_enum, default_value = "adaptive")]
    method: Method,
    /// Table intervals (uniform, quadrature), 1 to 10^7.
    #[arg(long, default_value_t = 256)]
    samples: usize,
    /// Split threshold of the adaptive method, in length units.
    #[arg(long, default_value_t = 1e-6)]
    epsilon: f64,
    /// Absolute accuracy of the quadrature.
    #[arg(long, default_value_t = 1e-9)]
    accuracy: f64,
    /// Write to this file instead of standard output.
    #[arg(short, long)]
    output: Option<PathBuf>,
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
    /// Write to this file instead of standard output.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct PlotArgs {
    /// JSON keyframe file.
    file: PathBuf,
    /// Output file: SVG, or PNG when it ends in .png.
    #[arg(short, long)]
    output: PathBuf,
    /// Only this channel (default: all).
    #[arg(long)]
    channel: Option<String>,
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => crowd::run(&crowd::CrowdArgs::default()),
        Some(Command::Eval(a)) => eval(&a),
        Some(Command::Arclength(a)) => arclength(&a),
        Some(Command::Sample(a)) => sample(&a),
        Some(Command::Plot(a)) => plot::run(&a.file, &a.output, a.channel.as_deref()),
        Some(Command::Crowd(a)) => crowd::run(&a),
        Some(Command::Info(a)) => match &a.file {
            Some(f) if gltf::is_gltf(f) => gltf::info(f, a.normalize, a.allow_outside_folder),
            Some(f) => Err(Error::Usage(format!(
                "{}: info reads .gltf and .glb files",
                f.display()
            ))),
            None => info(),
        },
        Some(Command::Bench(a)) => bench::run(&a),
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

/// The GPU for `device`: `None` for the CPU; with `auto` and no adapter, a
/// one-line notice on stderr and `None`.
pub fn pick_gpu(device: Device) -> Result<Option<Gpu>> {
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

fn columns(tracks: &[&Track], derivative: bool) -> Vec<String> {
    let mut cols = vec!["t".to_owned()];
    for t in tracks {
        let n = t.name();
        if t.dim() == 1 {
            cols.push(n.to_owned());
        } else {
            cols.extend(
                ["x", "y", "z", "w"][..t.dim()]
                    .iter()
                    .map(|c| format!("{n}.{c}")),
            );
        }
        if derivative {
            if t.dim() == 1 {
                cols.push(format!("{n}.d"));
            } else {
                cols.extend(
                    ["dx", "dy", "dz", "dw"][..t.dim()]
                        .iter()
                        .map(|c| format!("{n}.{c}")),
                );
            }
        }
    }
    cols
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
    let gpu = pick_gpu(a.device)?;
    let mut channels: Vec<BakeChannel> = tracks.iter().map(|t| BakeChannel::track(t)).collect();
    channels.extend(rots.iter().map(BakeChannel::rotation));
    let baker = Baker::new(channels, device(gpu.as_ref())).map_err(|e| doc.locate(e))?;
    for name in baker.cpu_only() {
        eprintln!("inbetween: channel '{name}' is a global polynomial; evaluated on the CPU");
    }
    let mut cols = columns(&tracks, a.derivative);
    for r in rots {
        let n = r.name();
        cols.extend(["x", "y", "z", "w"].map(|c| format!("{n}.{c}")));
        if a.derivative {
            cols.extend(["wx", "wy", "wz"].map(|c| format!("{n}.{c}")));
        }
    }
    let table = Table::begin(Output::open(a.output.as_deref())?, a.format, &cols)?;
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
    for range in times.chunks(table::CHUNK_EVALUATIONS / width.max(1)) {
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

fn arclength(a: &ArclengthArgs) -> Result<()> {
    let accuracy = positive("--accuracy", a.accuracy)?;
    if a.method != Method::Adaptive && !(1..=MAX_TABLE_INTERVALS).contains(&a.samples) {
        if a.samples == 0 {
            return Err(Error::Usage(
                "--samples 0: a table needs at least 1 interval".into(),
            ));
        }
        return Err(Error::TooLarge {
            what: "--samples (table intervals)".into(),
            count: a.samples as f64,
            limit: MAX_TABLE_INTERVALS as u64,
            bytes: Some(a.samples as f64 * 48.0),
        });
    }
    let doc = json::load(&a.file)?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let table = match a.method {
        Method::Uniform => ArcTable::uniform(t, a.samples),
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
        Method::Quadrature => ArcTable::quadrature(t, a.samples, accuracy),
    };
    let mut out = Output::open(a.output.as_deref())?;
    let mut s = String::new();
    let _ = writeln!(s, "# length {}", table.length());
    let _ = writeln!(
        s,
        "# reference length {} (quadrature, accuracy {})",
        arclen::length(t, accuracy),
        accuracy
    );
    s.push_str("t,s,S\n");
    for i in 0..table.len() {
        let _ = writeln!(s, "{},{},{}", table.t[i], table.s(i), table.s_len[i]);
        if s.len() >= 1 << 20 {
            out.write(s.as_bytes())?;
            s.clear();
        }
    }
    out.write(s.as_bytes())?;
    out.commit()
}

/// Parses `constant`, `ease-sine` or `ease:A,B`.
pub fn parse_profile(spec: &str) -> Result<Profile> {
    let p = match spec {
        "constant" => Profile::Constant,
        "ease-sine" => Profile::EaseInOutSine,
        _ => {
            let bad = || {
                Error::BadProfile(format!(
                    "'{spec}': expected constant, ease-sine or ease:A,B"
                ))
            };
            let rest = spec.strip_prefix("ease:").ok_or_else(bad)?;
            let v: Vec<f64> = rest
                .split(',')
                .map(|x| x.trim().parse())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| bad())?;
            let [ease_in, ease_out] = v[..] else {
                return Err(bad());
            };
            Profile::Ease { ease_in, ease_out }
        }
    };
    p.validate()?;
    Ok(p)
}

fn sample(a: &SampleArgs) -> Result<()> {
    let frames = table::check_rows("--frames", a.frames as f64)?;
    let doc = json::load(&a.file)?;
    doc.check_f32()?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let profile = parse_profile(&a.profile)?;
    let arc = ArcTable::uniform(t, 1024);
    let comps = ["x", "y", "z", "w"];
    let mut cols = vec!["frame".to_owned(), "tau".to_owned()];
    cols.extend(comps[..t.dim()].iter().map(|c| c.to_string()));
    let mut out = Table::begin(Output::open(a.output.as_deref())?, Format::Csv, &cols)?;
    for f in 0..frames {
        let tau = if frames > 1 {
            f as f64 / (frames - 1) as f64
        } else {
            0.0
        };
        let (p, _) = motion(t, &arc, &profile, tau, 1);
        out.row(f as f64);
        out.number(tau);
        out.cells(t.name(), "value", &p.as_vec4().to_array()[..t.dim()])?;
        out.end_row()?;
    }
    out.finish()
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
