//! `inbetween crowd`: a crowd file's agents at every frame as a table, a
//! USD layer, trails or a drawn animation (each a sink of the library's
//! frame stream, [`inbetween::crowd::Frames`]); the demo without a file
//! is `demo.rs`, which builds on this one.

use super::args::Device;
use super::output::outln;
use inbetween::bake::Device as On;
use inbetween::crowd::{Crowd, CrowdFile, Frames};
use inbetween::{Error, Result};
use std::path::{Path, PathBuf};

/// Arguments of `inbetween crowd`: a crowd file's agents as data, or the
/// demo on random paths.
#[derive(clap::Args, Debug)]
pub struct CrowdArgs {
    /// A crowd file (JSON, "version": 1; see docs/crowds.md):
    /// its agents at every frame as a table (or trails, with -o x.png or
    /// x.svg). Without it: the demo on random paths.
    pub file: Option<PathBuf>,
    /// Demo: number of agents (at most 10^7).
    #[arg(long, default_value_t = 100_000)]
    pub agents: usize,
    /// Number of frames (at --fps; at most 10^6).
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Frames per second of --frames.
    #[arg(long, default_value_t = 60.0)]
    pub fps: f64,
    /// Crowd file: times A, A+STEP, ... up to B, written A:B:STEP.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "at")]
    pub times: Option<String>,
    /// Crowd file: explicit times, comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub at: Option<Vec<f64>>,
    /// Demo: distinct random paths the agents share (at most one per agent).
    #[arg(long, default_value_t = 1000)]
    pub paths: usize,
    /// Where to evaluate: auto takes the GPU when there is one (the demo
    /// runs the GPU and the CPU side by side); cpu the f32 mirror.
    #[arg(long, value_enum, default_value = "auto")]
    pub device: Device,
    /// Crowd file: output format of the table (by default the -o name's
    /// .csv, .json or .npy, else csv); not with USD, pictures or --render,
    /// whose names say what they are.
    #[arg(long, value_enum)]
    pub format: Option<super::args::Format>,
    /// Crowd file: read referenced files wherever they are (trusted files
    /// only; by default only inside the crowd file's folder).
    #[arg(long)]
    pub allow_outside_folder: bool,
    /// Write the table here (crowd file), or the trails of the first 100
    /// agents as a picture when the name ends in .svg or .png.
    #[arg(short, long, visible_alias = "plot")]
    pub output: Option<PathBuf>,
    /// Draw the crowd on the GPU, straight from its instance buffer: an
    /// animated .gif or .apng of --frames at --fps (GIF delays are whole
    /// hundredths of a second, at least 2), or the first frame as .png.
    #[arg(long, conflicts_with = "output")]
    pub render: Option<PathBuf>,
    /// Image size of --render, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x360")]
    pub size: String,
    /// Crowd file: say on standard error what was set up: each path's
    /// table intervals (with "table": "auto", chosen per path, and the
    /// error measured with them).
    #[arg(short, long)]
    pub verbose: bool,
}

impl Default for CrowdArgs {
    fn default() -> Self {
        Self {
            file: None,
            agents: 100_000,
            frames: 60,
            fps: 60.0,
            times: None,
            at: None,
            paths: 1000,
            device: Device::Auto,
            format: None,
            allow_outside_folder: false,
            output: None,
            render: None,
            size: "640x360".into(),
            verbose: false,
        }
    }
}
/// The most frames of the demo (a frame is evaluated and dropped, so this
/// bounds time, not memory: 1,000,000 frames are 4.6 hours at 60 fps).
pub const MAX_FRAMES: usize = 1_000_000;
/// The most points of a trail in the `--plot` picture.
const MAX_TRAIL: usize = 4096;

/// Whether `p` names a USD layer (.usda; .usd is written as USDA text,
/// which USD reads under either name).
fn is_usd(p: &Path) -> bool {
    matches!(extension(p).as_deref(), Some("usda" | "usd"))
}

/// `--fps`, checked.
pub(super) fn checked_fps(a: &CrowdArgs) -> Result<f64> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(Error::Usage(format!(
            "--fps {}: expected a finite number > 0",
            a.fps
        )));
    }
    Ok(a.fps)
}

/// The crowd's table sizes in words: "256 intervals", or for tables
/// chosen per path "8 to 512 intervals (chosen per path, 73 on average)".
pub(super) fn table_words(crowd: &Crowd) -> String {
    let k = crowd.table_intervals();
    let (lo, hi) = (
        k.iter().copied().min().unwrap_or(0),
        k.iter().copied().max().unwrap_or(0),
    );
    match crowd.table() {
        inbetween::arclen::TableSize::Fixed(n) => format!("{n} intervals"),
        inbetween::arclen::TableSize::Auto(rule) => {
            let range = if lo == hi {
                format!("{lo}")
            } else {
                format!("{lo} to {hi}")
            };
            format!(
                "{range} intervals (chosen per path for {:e} of the length, {:.0} on average)",
                rule.tolerance,
                k.iter().sum::<usize>() as f64 / k.len().max(1) as f64
            )
        }
    }
}

/// `--verbose`: the agents, paths and tables, then one line per path.
fn report_tables(cf: &CrowdFile) {
    let c = &cf.crowd;
    eprintln!(
        "inbetween: {} agents on {} paths; tables of {}, {} Newton step(s)",
        c.agents().len(),
        c.paths().len(),
        table_words(c),
        c.newton()
    );
    // (narrowed by more than rounding: lane_scale stays within 4e-3 of 1
    // on turns of radius twice the lane's width)
    let limited: Vec<(usize, f64, f64)> = (0..c.agents().len())
        .map(|i| (i, c.agents()[i].offset, c.lane_narrowest(i)))
        .filter(|&(_, given, kept)| (kept - given).abs() > 1e-3 * given.abs())
        .collect();
    if !limited.is_empty() {
        eprintln!(
            "inbetween: {} agents' lanes narrowed at tight turns (the widest on each side of a path to {} of the turn's radius), so that no lane folds back:",
            limited.len(),
            inbetween::crowd::lane::LANE_MARGIN
        );
        for (i, given, kept) in limited.iter().take(20) {
            eprintln!(
                "inbetween:   agent {i}: offset {given} narrowed to {kept:.4} at the tightest"
            );
        }
        if limited.len() > 20 {
            eprintln!("inbetween:   ... and {} more", limited.len() - 20);
        }
    }
    let choices = c.auto_choices();
    for (j, k) in c.table_intervals().iter().enumerate() {
        let name = cf.paths.get(j).map(String::as_str).unwrap_or("?");
        match choices.get(j) {
            Some(ch) => eprintln!(
                "inbetween: path {j} '{name}': {k} intervals, measured error {:.2e} of its length{}",
                ch.error,
                if ch.capped {
                    " (the cap: the tolerance was not reached)"
                } else {
                    ""
                }
            ),
            None => eprintln!("inbetween: path {j} '{name}': {k} intervals"),
        }
    }
}

/// The frame times of `--frames`/`--fps`, `--times` or `--at`, and the
/// frame rate, each checked once.
fn frame_times(a: &CrowdArgs) -> Result<(super::table::Times, f64)> {
    check_frames(a.frames)?;
    if a.frames > MAX_FRAMES {
        return Err(Error::TooLarge {
            what: "--frames".into(),
            count: a.frames as f64,
            limit: MAX_FRAMES as u64,
            bytes: None,
        });
    }
    let fps = checked_fps(a)?;
    if a.times.is_some() || a.at.is_some() {
        let times =
            super::table::Times::from_args(None, a.times.as_deref(), a.at.as_deref(), || {
                (0.0, 0.0)
            })?;
        return Ok((times, fps));
    }
    let times = super::table::Times::Step {
        a: 0.0,
        step: 1.0 / fps,
        n: a.frames.max(1),
    };
    Ok((times, fps))
}

/// `--frames` is at least 1.
pub(super) fn check_frames(frames: usize) -> Result<()> {
    if frames == 0 {
        return Err(Error::Usage(
            "--frames 0: expected at least one frame".into(),
        ));
    }
    Ok(())
}

/// The lower-case extension of `p`, if any.
fn extension(p: &Path) -> Option<String> {
    p.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// What `crowd FILE` writes, chosen from its flags and the output's name.
enum Sink<'a> {
    /// `--render`: drawn on the GPU.
    Render(&'a Path),
    /// `-o x.svg|x.png`: the first 100 agents' trails.
    Trails(&'a Path),
    /// `-o x.usda|x.usd`: a USD point instancer.
    Usd(&'a Path),
    /// A table in this format to `-o` or standard output.
    Table(super::args::Format),
}

impl<'a> Sink<'a> {
    /// The sink, or the usage error where the flags and the output's name
    /// disagree: `--format` beside a USD layer, a picture or `--render`;
    /// a `--format` that a table's name (.csv, .json, .npy) contradicts;
    /// a USD name this build cannot write (.usdc, .usdz: binary and zip).
    fn of(a: &'a CrowdArgs) -> Result<Self> {
        use super::args::Format;
        let sink = match (&a.render, a.output.as_deref()) {
            (Some(p), _) => Sink::Render(p),
            (None, Some(p)) if super::plot::is_picture(p) => Sink::Trails(p),
            (None, Some(p)) if is_usd(p) => Sink::Usd(p),
            (None, Some(p)) if matches!(extension(p).as_deref(), Some("usdc" | "usdz")) => {
                return Err(Error::Usage(format!(
                    "-o {}: USD is written as text here (.usda, or .usd); crate-binary and zipped layers are not",
                    p.display()
                )));
            }
            (None, out) => {
                let named = match out.and_then(extension).as_deref() {
                    Some("csv") => Some(Format::Csv),
                    Some("json") => Some(Format::Json),
                    Some("npy") => Some(Format::Npy),
                    _ => None,
                };
                match (a.format, named) {
                    (None, None) if out.and_then(extension).is_some() => {
                        return Err(Error::Usage(format!(
                            "-o {}: crowd writes tables (.csv, .json, .npy), USD layers (.usda, .usd) and trails (.svg, .png); --format names the table's format for any other name",
                            out.map(|p| p.display().to_string()).unwrap_or_default()
                        )));
                    }
                    (Some(f), Some(n)) if f != n => {
                        return Err(Error::Usage(format!(
                            "--format {}: -o {} names another format",
                            f.name(),
                            out.map(|p| p.display().to_string()).unwrap_or_default()
                        )));
                    }
                    (f, n) => Sink::Table(f.or(n).unwrap_or(Format::Csv)),
                }
            }
        };
        if let (Some(f), false) = (a.format, matches!(sink, Sink::Table(_))) {
            let what = match (&a.render, a.output.as_deref()) {
                (Some(p), _) => format!("--render {}", p.display()),
                (None, Some(p)) => format!("-o {}", p.display()),
                _ => String::new(),
            };
            return Err(Error::Usage(format!(
                "--format {} is for tables: {what} writes what its name says",
                f.name()
            )));
        }
        Ok(sink)
    }
}

/// Runs `crowd FILE`: its arguments resolved once (the sink, the frame
/// rate, the times), the file loaded, the device picked once for the
/// sink, and the frame stream handed to the sink.
pub fn run(a: &CrowdArgs, file: &Path) -> Result<()> {
    let sink = Sink::of(a)?;
    let (times, fps) = frame_times(a)?;
    let cf = inbetween::crowd::file::load(file, a.allow_outside_folder)?;
    if a.verbose {
        report_tables(&cf);
    } else if let Some(j) = cf.crowd.auto_choices().iter().position(|c| c.capped) {
        eprintln!(
            "inbetween: path {j}'s table reached the auto cap before its tolerance (--verbose lists every path)"
        );
    }
    let usd = match sink {
        Sink::Usd(p) => {
            let fps = usd_fps(&cf, &times, p)?;
            if cf.characters.any() {
                super::progress::notice(format_args!(
                    "-o {}: the layer holds every agent as a point of its PointInstancer; the characters ({}) are not written to USD: their clip, phase and pose are in the table's columns (--format csv|json|npy), and --render draws them",
                    p.display(),
                    cf.characters.characters.len()
                ));
            }
            fps
        }
        _ => fps,
    };
    // the device, picked once for the sink: --device's for the streams,
    // --render's own GPU (and its --size) for the drawing
    let gpu = match sink {
        Sink::Usd(_) | Sink::Table(_) => super::args::pick_gpu(a.device)?,
        Sink::Render(_) | Sink::Trails(_) => None,
    };
    let on = super::args::device(gpu.as_ref());
    match sink {
        Sink::Render(p) => {
            let (gpu, size) = super::render::gpu(a.device, p, &a.size)?;
            let frames = cf.frames(times.iter(), On::Gpu(&gpu))?;
            super::render::render(frames, Some(&cf), p, size, times.len(), fps)
        }
        Sink::Trails(p) => trails(&cf.crowd, &times, p),
        Sink::Usd(p) => super::usd::write(&cf, usd, p, cf.frames(times.iter(), on)?),
        Sink::Table(format) => {
            let out = super::args::OutputArgs {
                format,
                output: a.output.clone(),
            };
            table(&cf, cf.frames(times.iter(), on)?, times.len(), &out)
        }
    }
}

/// The frame rate of a USD layer's time codes: `times` must be evenly
/// spaced, and the paths of at most 3 components.
fn usd_fps(cf: &CrowdFile, times: &super::table::Times, p: &Path) -> Result<f64> {
    if cf.crowd.paths().iter().any(|t| t.dim() > 3) {
        return Err(Error::Usage(format!(
            "-o {}: USD points have 3 components; a path has 4",
            p.display()
        )));
    }
    // USD time codes are evenly spaced: frame k at k / fps after the
    // first time (the stage's time 0)
    match times {
        super::table::Times::Step { step, .. } => Ok(1.0 / step),
        _ => Err(Error::Usage(format!(
            "-o {}: USD time codes are evenly spaced; give --frames and --fps or --times A:B:STEP, not --at",
            p.display()
        ))),
    }
}

/// The table of `crowd FILE`: every agent at every frame, frame-major, one
/// row per (frame, agent): `frame, t, agent, position.*, heading.*` (then
/// the attributes and `alive` with particles; `character`, `clip` (the
/// glTF animation it walks with), `phase` and `blend` (the weight towards
/// its blend clip) with characters); a frame is computed,
/// written and dropped (memory: one frame of agents).
fn table<I: Iterator<Item = f64>>(
    cf: &CrowdFile,
    frames: Frames<'_, I>,
    count: usize,
    out: &super::args::OutputArgs,
) -> Result<()> {
    let crowd = &cf.crowd;
    let dim = crowd.paths().iter().map(|t| t.dim()).max().unwrap_or(1);
    let n = crowd.agents().len();
    let mut cols: Vec<String> = ["frame", "t", "agent"].map(String::from).to_vec();
    for what in ["position", "heading"] {
        cols.extend(
            ["x", "y", "z", "w"][..dim]
                .iter()
                .map(|c| format!("{what}.{c}")),
        );
    }
    for at in &cf.attributes {
        super::table::channel_columns(&mut cols, &at.name, at.dim, false);
    }
    if cf.has_particles() {
        cols.push("alive".into());
    }
    let chars = &cf.characters;
    if chars.any() {
        cols.extend(["character", "clip", "phase", "blend"].map(String::from));
    }
    let rows = super::table::check_rows("frames × agents", count as f64 * n as f64)?;
    let shape = super::table::Shape {
        rows,
        f64_columns: 3,
    };
    let mut table = out.table(&[], &cols, shape)?;
    for frame in frames {
        let frame = frame?;
        let (t, s, life) = (frame.time, &frame.samples, &frame.particles);
        for i in 0..n {
            table.row(frame.index as f64);
            table.time(t);
            table.number(t);
            table.number(i as f64);
            let name = &cf.paths[crowd.agents()[i].path as usize];
            let alive = life.as_ref().is_none_or(|p| p.alive[i]);
            if alive {
                table.cells(name, "value", &s.values[i][..dim])?;
                table.cells(name, "heading", &s.derivs[i][..dim])?;
            } else {
                // a particle not (or no longer) alive has no values
                table.missing(2 * dim);
            }
            if let Some(p) = life {
                for &x in &p.values[i * p.width..(i + 1) * p.width] {
                    if x.is_nan() {
                        table.missing(1);
                    } else {
                        table.cells(name, "attribute", &[x])?;
                    }
                }
                table.number(if alive { 1.0 } else { 0.0 });
            }
            if let Some(g) = &frame.gaits {
                match chars.of_agent.get(i).copied().flatten() {
                    Some(c) => {
                        let ch = &chars.characters[c as usize];
                        table.number(c as f64);
                        table.number(ch.walk.clip as f64);
                        table.cells(name, "phase", &g[i][..1])?;
                        table.cells(name, "blend weight", &g[i][2..3])?;
                    }
                    None => table.missing(4),
                }
            }
            table.end_row()?;
        }
    }
    table.finish()
}

/// The trails of the first 100 agents of `crowd` over `times` (at most
/// 4096 of them) as a picture.
pub(super) fn trails(crowd: &Crowd, times: &super::table::Times, p: &Path) -> Result<()> {
    let show = crowd.agents().len().min(100);
    let few = Crowd::new(
        crowd.paths().to_vec(),
        crowd.profiles().to_vec(),
        crowd.agents()[..show].to_vec(),
    )?
    .with_up(crowd.up())?;
    let mut trails = vec![vec![]; show];
    let every = times.len().div_ceil(MAX_TRAIL).max(1);
    for frame in few.frames(times.iter().step_by(every), On::Cpu)? {
        let out = frame?.samples;
        for (i, tr) in trails.iter_mut().enumerate() {
            tr.push((out.values[i][0] as f64, out.values[i][1] as f64));
        }
    }
    let picture = super::plot::trails(&format!("{show} agents, {} frames", times.len()), &trails);
    super::plot::emit_picture(p, &picture)?;
    outln!("plot: {}", p.display());
    Ok(())
}
