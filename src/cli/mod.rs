//! Command-line parsing and the subcommands.

mod bench;
mod crowd;
mod gltf;
mod plot;

use clap::{Parser, Subcommand, ValueEnum};
use inbetween::arclen::{self, Adaptive, ArcTable};
use inbetween::gpu::Gpu;
use inbetween::json::{self, Document};
use inbetween::velocity::{Profile, motion};
use inbetween::{Batch, Error, Result, Track};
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
enum Format {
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
    /// N evenly spaced times over the file's key range (the last on the last key).
    #[arg(long)]
    samples: Option<usize>,
    /// Times A, A+STEP, ... up to B, written A:B:STEP.
    #[arg(long)]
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
    /// Table intervals (uniform, quadrature).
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
    /// Number of frames (τ = 0 to 1 inclusive).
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
            Some(f) if gltf::is_gltf(f) => gltf::info(f, a.normalize),
            Some(f) => Err(Error::Io(format!(
                "{}: info reads .gltf and .glb files",
                f.display()
            ))),
            None => info(),
        },
        Some(Command::Bench(a)) => bench::run(&a),
    }
}

/// Writes `text` to `path` (via a temporary file renamed into place, so a
/// failure leaves nothing behind), or to standard output.
pub fn emit(path: Option<&Path>, text: &str) -> Result<()> {
    emit_bytes(path, text.as_bytes())
}

/// [`emit`] for bytes.
pub fn emit_bytes(path: Option<&Path>, bytes: &[u8]) -> Result<()> {
    match path {
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)
                .map_err(|e| Error::Output(format!("standard output: {e}")))
        }
        Some(p) => {
            let tmp = p.with_extension("inbetween-partial");
            std::fs::write(&tmp, bytes)
                .map_err(|e| Error::Output(format!("{}: {e}", p.display())))?;
            std::fs::rename(&tmp, p).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                Error::Output(format!("{}: {e}", p.display()))
            })
        }
    }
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

fn parse_times(spec: &str) -> Result<Vec<f64>> {
    let bad = || {
        Error::Io(format!(
            "--times {spec}: expected A:B:STEP with finite A <= B and STEP > 0"
        ))
    };
    let p: Vec<f64> = spec
        .split(':')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad())?;
    let [a, b, step] = p[..] else {
        return Err(bad());
    };
    if !(a.is_finite() && b.is_finite() && step.is_finite() && step > 0.0 && a <= b) {
        return Err(bad());
    }
    let n = ((b - a) / step + 1e-9).floor() as usize + 1;
    if n > 10_000_000 {
        return Err(Error::Io(format!(
            "--times {spec}: {n} times is more than 10,000,000"
        )));
    }
    Ok((0..n).map(|i| a + i as f64 * step).collect())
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

/// `n` evenly spaced times over `[t0, tn]`, the last exactly `tn`.
pub fn grid_times(t0: f64, tn: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if n > 1 && i + 1 == n {
                tn
            } else if n > 1 {
                t0 + (tn - t0) * i as f64 / (n - 1) as f64
            } else {
                t0
            }
        })
        .collect()
}

fn eval(a: &EvalArgs) -> Result<()> {
    if gltf::is_gltf(&a.file) {
        let times = match (&a.times, &a.at) {
            (Some(spec), _) => Some(parse_times(spec)?),
            (None, Some(at)) => Some(at.clone()),
            _ => None,
        };
        return gltf::eval(
            &a.file,
            a.animation.as_deref(),
            a.normalize,
            times,
            a.samples,
            a.derivative,
            a.format,
            a.device,
            a.output.as_deref(),
        );
    }
    if a.animation.is_some() {
        return Err(Error::Io(format!(
            "{}: --animation is for glTF files (.gltf, .glb)",
            a.file.display()
        )));
    }
    let doc = json::load(&a.file)?;
    let tracks: Vec<&Track> = doc.clip.channels().collect();
    let rots = &doc.rotations;
    if tracks.is_empty() && rots.is_empty() {
        return Err(Error::Io(format!(
            "{}: the file has no channels",
            a.file.display()
        )));
    }
    let times = if let Some(n) = a.samples {
        let (t0, tn) = doc
            .clip
            .range()
            .into_iter()
            .chain(rots.iter().map(|r| r.range()))
            .reduce(|x, y| (x.0.min(y.0), x.1.max(y.1)))
            .unwrap_or((0.0, 0.0));
        grid_times(t0, tn, n)
    } else if let Some(spec) = &a.times {
        parse_times(spec)?
    } else {
        a.at.clone().unwrap_or_default()
    };
    if let Some((i, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
        return Err(Error::NonFiniteQuery {
            query: i,
            value: *t,
        });
    }
    // values[channel][time] and derivatives, as f32
    let mut values: Vec<Vec<[f32; 4]>> = vec![vec![]; tracks.len()];
    let mut derivs: Vec<Vec<[f32; 4]>> = vec![vec![]; tracks.len()];
    // the same for rotations: quaternions, angular velocities
    let mut rvalues: Vec<Vec<[f32; 4]>> = vec![vec![]; rots.len()];
    let mut rderivs: Vec<Vec<[f32; 4]>> = vec![vec![]; rots.len()];
    let gpu = pick_gpu(a.device)?;
    let on_gpu: Vec<usize> = match &gpu {
        Some(_) => (0..tracks.len())
            .filter(|&i| tracks[i].interpolation().is_piecewise())
            .collect(),
        None => vec![],
    };
    if let Some(g) = &gpu {
        for t in tracks.iter().filter(|t| !t.interpolation().is_piecewise()) {
            eprintln!(
                "inbetween: channel '{}' ({}) is a global polynomial; evaluated on the CPU",
                t.name(),
                t.interpolation().name()
            );
        }
        let mut batch = Batch::from_tracks(on_gpu.iter().map(|&i| tracks[i]))?;
        for r in rots {
            batch.push_rotation(r)?;
        }
        let up = g.upload(&batch)?;
        let queries = batch.every_track_at(&times);
        let out = g.read(&g.queries(&up, &queries, a.derivative)?)?;
        let range = |j: usize| j * times.len()..(j + 1) * times.len();
        for (j, &ci) in on_gpu.iter().enumerate() {
            values[ci] = out.values[range(j)].to_vec();
            if a.derivative {
                derivs[ci] = out.derivs[range(j)].to_vec();
            }
        }
        for ri in 0..rots.len() {
            let j = on_gpu.len() + ri;
            rvalues[ri] = out.values[range(j)].to_vec();
            if a.derivative {
                rderivs[ri] = out.derivs[range(j)].to_vec();
            }
        }
    } else {
        for (ri, r) in rots.iter().enumerate() {
            for &tm in &times {
                let e = r.eval_full(tm);
                rvalues[ri].push(glam::DVec4::from(e.q).as_vec4().to_array());
                rderivs[ri].push(e.omega.extend(0.0).as_vec4().to_array());
            }
        }
    }
    for (ci, t) in tracks.iter().enumerate() {
        if on_gpu.contains(&ci) {
            continue;
        }
        for &tm in &times {
            let e = t.eval_full(tm);
            values[ci].push(e.value.as_vec4().to_array());
            derivs[ci].push(e.d1.as_vec4().to_array());
        }
    }
    let mut cols = columns(&tracks, a.derivative);
    for r in rots {
        let n = r.name();
        cols.extend(["x", "y", "z", "w"].map(|c| format!("{n}.{c}")));
        if a.derivative {
            cols.extend(["wx", "wy", "wz"].map(|c| format!("{n}.{c}")));
        }
    }
    let mut rows: Vec<Vec<String>> = Vec::with_capacity(times.len());
    for (k, &tm) in times.iter().enumerate() {
        let mut row = vec![format!("{tm}")];
        for (ci, t) in tracks.iter().enumerate() {
            row.extend(values[ci][k][..t.dim()].iter().map(|x| format!("{x}")));
            if a.derivative {
                row.extend(derivs[ci][k][..t.dim()].iter().map(|x| format!("{x}")));
            }
        }
        for ri in 0..rots.len() {
            row.extend(rvalues[ri][k].iter().map(|x| format!("{x}")));
            if a.derivative {
                row.extend(rderivs[ri][k][..3].iter().map(|x| format!("{x}")));
            }
        }
        rows.push(row);
    }
    emit(a.output.as_deref(), &render(a.format, &cols, &rows))
}

fn render(format: Format, cols: &[String], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    match format {
        Format::Csv => {
            s.push_str(&cols.join(","));
            s.push('\n');
            for r in rows {
                s.push_str(&r.join(","));
                s.push('\n');
            }
        }
        Format::Json => {
            let quoted: Vec<String> = cols
                .iter()
                .map(|c| serde_json::to_string(c).unwrap_or_default())
                .collect();
            let _ = write!(s, "{{\"columns\": [{}],\n \"rows\": [", quoted.join(", "));
            for (i, r) in rows.iter().enumerate() {
                let sep = if i == 0 { "\n  " } else { ",\n  " };
                let _ = write!(s, "{sep}[{}]", r.join(", "));
            }
            s.push_str("\n]}\n");
        }
    }
    s
}

fn channel<'d>(doc: &'d Document, file: &Path, name: &str) -> Result<&'d Track> {
    doc.clip.channel(name).ok_or_else(|| {
        let names: Vec<&str> = doc.clip.channels().map(|t| t.name()).collect();
        if doc.rotations.iter().any(|r| r.name() == name) {
            return Error::Io(format!(
                "{}: '{name}' is a rotation; arc length and sampling work on value channels ({names:?})",
                file.display()
            ));
        }
        Error::Io(format!(
            "{}: no channel '{name}' (the file has {names:?})",
            file.display()
        ))
    })
}

fn arclength(a: &ArclengthArgs) -> Result<()> {
    let doc = json::load(&a.file)?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let table = match a.method {
        Method::Uniform => ArcTable::uniform(t, a.samples),
        Method::Adaptive => ArcTable::adaptive(t, Adaptive::new(a.epsilon)),
        Method::Quadrature => ArcTable::quadrature(t, a.samples, a.accuracy),
    };
    let mut s = String::new();
    let _ = writeln!(s, "# length {}", table.length());
    let _ = writeln!(
        s,
        "# reference length {} (quadrature, accuracy {})",
        arclen::length(t, a.accuracy),
        a.accuracy
    );
    s.push_str("t,s,S\n");
    for i in 0..table.len() {
        let _ = writeln!(s, "{},{},{}", table.t[i], table.s(i), table.s_len[i]);
    }
    emit(a.output.as_deref(), &s)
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
    let doc = json::load(&a.file)?;
    let t = channel(&doc, &a.file, &a.channel)?;
    let profile = parse_profile(&a.profile)?;
    let table = ArcTable::uniform(t, 1024);
    let mut s = String::new();
    let comps = ["x", "y", "z", "w"];
    let _ = writeln!(s, "frame,tau,{}", comps[..t.dim()].join(","));
    for f in 0..a.frames {
        let tau = if a.frames > 1 {
            f as f64 / (a.frames - 1) as f64
        } else {
            0.0
        };
        let (p, _) = motion(t, &table, &profile, tau, 1);
        let v = p.as_vec4().to_array();
        let vals: Vec<String> = v[..t.dim()].iter().map(|x| format!("{x}")).collect();
        let _ = writeln!(s, "{f},{tau},{}", vals.join(","));
    }
    emit(a.output.as_deref(), &s)
}

fn info() -> Result<()> {
    let g = Gpu::new()?;
    let d = g.device();
    if let Some(i) = g.adapter_info() {
        println!("adapter: {} ({:?}, {:?})", i.name, i.device_type, i.backend);
        println!("driver: {} {}", i.driver, i.driver_info);
    }
    let l = d.limits();
    println!(
        "max_storage_buffer_binding_size: {}",
        l.max_storage_buffer_binding_size
    );
    println!("max_buffer_size: {}", l.max_buffer_size);
    println!(
        "max_compute_workgroups_per_dimension: {}",
        l.max_compute_workgroups_per_dimension
    );
    println!(
        "max_compute_invocations_per_workgroup: {}",
        l.max_compute_invocations_per_workgroup
    );
    println!(
        "timestamp queries: {}",
        d.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    );
    let c = g.chunk_limits();
    println!(
        "chunks: at most {} queries per dispatch, {} segments per binding",
        c.max_queries, c.max_segments
    );
    Ok(())
}
