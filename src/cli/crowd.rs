//! `inbetween crowd`: the crowd demo on built-in random paths.

use super::{Device, outln};
use glam::DVec3;
use inbetween::arclen::ArcTable;
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::crowd_file::Particles;
use inbetween::{Error, Interpolation, Key, Profile, Result, Samples, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `inbetween crowd`: a crowd file's agents as data, or the
/// demo on random paths.
#[derive(clap::Args, Debug)]
pub struct CrowdArgs {
    /// A crowd file (JSON, "version": 1; see the README's "Crowd files"):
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
    /// Crowd file: output format of the table.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: super::Format,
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
            format: super::Format::Csv,
            allow_outside_folder: false,
            output: None,
            render: None,
            size: "640x360".into(),
        }
    }
}

/// `count` random 2D/3D Catmull-Rom and Kochanek-Bartels paths (fixed seed).
pub fn random_paths(count: usize, seed: u64) -> Vec<Track> {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let n = r.random_range(4..10);
            let mut p = DVec3::new(
                r.random_range(-50.0..50.0),
                r.random_range(-50.0..50.0),
                0.0,
            );
            let flat = i % 2 == 0;
            let mut t = 0.0;
            let keys = (0..n)
                .map(|_| {
                    let k = Key::new(t, p).with_tcb(
                        r.random_range(-0.3..0.5),
                        r.random_range(-0.2..0.2),
                        r.random_range(-0.4..0.4),
                    );
                    t += r.random_range(0.5..2.0);
                    let z = if flat { 0.0 } else { r.random_range(-2.0..2.0) };
                    p += DVec3::new(r.random_range(-12.0..12.0), r.random_range(-12.0..12.0), z);
                    k
                })
                .collect();
            let interp = if i % 3 == 0 {
                Interpolation::CatmullRom
            } else {
                Interpolation::KochanekBartels
            };
            Track::new(&format!("path{i}"), keys, interp).expect("built-in paths are valid")
        })
        .collect()
}

/// The demo crowd: `agents` agents on `paths` paths (fixed seed), up +Z
/// (the paths wander in the XY plane).
pub fn demo_crowd(agents: usize, paths: usize) -> Result<Crowd> {
    let paths = random_paths(paths.clamp(1, agents.max(1)), 2026);
    let mut r = ChaCha8Rng::seed_from_u64(7);
    let profiles = vec![
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.8,
        },
    ];
    let agents = (0..agents)
        .map(|_| Agent {
            path: r.random_range(0..paths.len() as u32),
            profile: r.random_range(0..3),
            start: r.random_range(-2.0..1.0),
            duration: r.random_range(2.0..8.0),
            offset: 0.0,
            loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong][r.random_range(0..3)],
        })
        .collect();
    Crowd::new(paths, profiles, agents)?.with_up(DVec3::Z)
}

/// Worst position error (relative to max(L, extent)) and heading error of
/// `out` against the exact constant-speed (or eased) position
/// ([`Crowd::reference`]: quadrature and root finding, no table), over
/// `probe` agents spread evenly.
fn worst(c: &Crowd, out: &Samples, time: f64, probe: usize) -> (f64, f64) {
    let n = c.agents().len();
    let step = (n / probe.max(1)).max(1);
    let mut tables: Vec<Option<ArcTable>> = vec![None; c.paths().len()];
    let (mut wp, mut wh) = (0.0f64, 0.0f64);
    for i in (0..n).step_by(step) {
        let path = c.agents()[i].path as usize;
        let tab = tables[path].get_or_insert_with(|| ArcTable::exact(&c.paths()[path]));
        let (p, h) = c.reference(i, time, Some(tab));
        let scale = tab
            .length()
            .max(c.paths()[path].extent())
            .max(f64::MIN_POSITIVE);
        let gp = glam::Vec4::from_array(out.values[i]).as_dvec4();
        let gh = glam::Vec4::from_array(out.derivs[i]).as_dvec4();
        wp = wp.max((gp - p).abs().max_element() / scale);
        wh = wh.max((gh - h).abs().max_element());
    }
    (wp, wh)
}

/// The most agents of the demo: about 500 bytes each on the GPU and CPU
/// side by side (agents, outputs, readback, the adapter's copies; 480 MB
/// peak measured at a million on lavapipe), so 10 million take about 5 GB.
pub const MAX_AGENTS: usize = 10_000_000;
/// The most frames of the demo (a frame is evaluated and dropped, so this
/// bounds time, not memory: 1,000,000 frames are 4.6 hours at 60 fps).
pub const MAX_FRAMES: usize = 1_000_000;
/// The most points of a trail in the `--plot` picture.
const MAX_TRAIL: usize = 4096;

/// Whether `p` names a picture (.svg or .png).
fn is_picture(p: &std::path::Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg") || e.eq_ignore_ascii_case("png"))
}

/// Whether `p` names a USD layer (.usda; .usd is written as USDA text,
/// which USD reads under either name).
fn is_usd(p: &std::path::Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("usda") || e.eq_ignore_ascii_case("usd"))
}

/// `--fps`, checked.
fn checked_fps(a: &CrowdArgs) -> Result<f64> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(Error::Usage(format!(
            "--fps {}: expected a finite number > 0",
            a.fps
        )));
    }
    Ok(a.fps)
}

/// The frame times of `--frames`/`--fps`, `--times` or `--at`.
fn frame_times(a: &CrowdArgs) -> Result<super::table::Times> {
    if a.frames > MAX_FRAMES {
        return Err(Error::TooLarge {
            what: "--frames".into(),
            count: a.frames as f64,
            limit: MAX_FRAMES as u64,
            bytes: None,
        });
    }
    checked_fps(a)?;
    if a.times.is_some() || a.at.is_some() {
        return super::table::Times::from_args(None, a.times.as_deref(), a.at.as_deref(), || {
            (0.0, 0.0)
        });
    }
    Ok(super::table::Times::Step {
        a: 0.0,
        step: 1.0 / a.fps,
        n: a.frames.max(1),
    })
}

/// `crowd FILE`: every agent at every frame, frame-major, one row per
/// (frame, agent): `frame, t, agent, position.*, heading.*`; a frame is
/// computed, written and dropped (memory: one frame of agents).
fn run_file(a: &CrowdArgs, file: &std::path::Path) -> Result<()> {
    let cf = inbetween::crowd_file::load(file, a.allow_outside_folder)?;
    let crowd = &cf.crowd;
    let times = frame_times(a)?;
    if let Some(p) = &a.render {
        let gpu = render_gpu(a)?;
        let all: Vec<f64> = (0..times.len()).map(|f| times.at(f)).collect();
        let size = super::render::size(&a.size)?;
        let up = gpu.upload_crowd_file(&cf)?;
        return super::render::render(&gpu, crowd, up, p, size, &all, checked_fps(a)?);
    }
    if let Some(p) = a.output.as_deref().filter(|p| is_picture(p)) {
        return trails(crowd, &times, p);
    }
    let gpu = super::pick_gpu(a.device)?;
    let mut up = match &gpu {
        Some(g) => Some(g.upload_crowd_file(&cf)?),
        None => None,
    };
    // (on the GPU into the crowd's own instance buffer, reused frame after
    // frame, particles' life and attributes in the same dispatch; on the
    // CPU the f32 mirror, and the particles on the host in f64)
    let mut frame = |t: f64| -> Result<(Samples, Particles)> {
        match (&gpu, &mut up) {
            (Some(g), Some(u)) => {
                g.crowd_frame(u, t)?;
                let (s, p) = g.read_frame_particles(u)?;
                Ok((s, p.unwrap_or_else(|| cf.particles_at(t))))
            }
            _ => Ok((
                crowd.eval_cpu_threads(t, inbetween::cpu::fast::Threads::All)?,
                cf.particles_at(t),
            )),
        }
    };
    if let Some(p) = a.output.as_deref().filter(|p| is_usd(p)) {
        if crowd.paths().iter().any(|t| t.dim() > 3) {
            return Err(Error::Usage(format!(
                "-o {}: USD points have 3 components; a path has 4",
                p.display()
            )));
        }
        // USD time codes are evenly spaced: frame k at k / fps after the
        // first time (the stage's time 0)
        let fps = match &times {
            super::table::Times::Step { step, .. } => 1.0 / step,
            _ => {
                return Err(Error::Usage(format!(
                    "-o {}: USD time codes are evenly spaced; give --frames and --fps or --times A:B:STEP, not --at",
                    p.display()
                )));
            }
        };
        let out = super::output::Output::open(Some(p))?;
        return super::usd::write(&cf, &times, fps, out, &mut frame);
    }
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
        super::channel_columns(&mut cols, &at.name, at.dim, false);
    }
    let particles = cf.has_particles();
    if particles {
        cols.push("alive".into());
    }
    let rows = super::table::check_rows("frames × agents", times.len() as f64 * n as f64)?;
    let out = super::OutputArgs {
        format: a.format,
        output: a.output.clone(),
    };
    let shape = super::table::Shape {
        rows,
        f64_columns: 3,
    };
    let mut table = out.table(&[], &cols, shape)?;
    for f in 0..times.len() {
        let t = times.at(f);
        let (frame, life) = frame(t)?;
        let life = particles.then_some(life);
        for i in 0..n {
            table.row(f as f64);
            table.time(t);
            table.number(t);
            table.number(i as f64);
            let name = &cf.paths[crowd.agents()[i].path as usize];
            let alive = life.as_ref().is_none_or(|p| p.alive[i]);
            if alive {
                table.cells(name, "value", &frame.values[i][..dim])?;
                table.cells(name, "heading", &frame.derivs[i][..dim])?;
            } else {
                // a particle not (or no longer) alive has no values
                table.missing(2 * dim);
            }
            if let Some(p) = &life {
                for &x in &p.values[i * p.width..(i + 1) * p.width] {
                    if x.is_nan() {
                        table.missing(1);
                    } else {
                        table.cells(name, "attribute", &[x])?;
                    }
                }
                table.number(if alive { 1.0 } else { 0.0 });
            }
            table.end_row()?;
        }
    }
    table.finish()
}

/// The trails of the first 100 agents of `crowd` over `times` (at most
/// 4096 of them) as a picture.
fn trails(crowd: &Crowd, times: &super::table::Times, p: &std::path::Path) -> Result<()> {
    let show = crowd.agents().len().min(100);
    let few = Crowd::new(
        crowd.paths().to_vec(),
        crowd.profiles().to_vec(),
        crowd.agents()[..show].to_vec(),
    )?
    .with_up(crowd.up())?;
    let mut trails = vec![vec![]; show];
    let every = times.len().div_ceil(MAX_TRAIL).max(1);
    for f in (0..times.len()).step_by(every) {
        let out = few.eval_cpu(times.at(f))?;
        for (i, tr) in trails.iter_mut().enumerate() {
            tr.push((out.values[i][0] as f64, out.values[i][1] as f64));
        }
    }
    let picture = super::plot::trails(&format!("{show} agents, {} frames", times.len()), &trails);
    super::plot::emit_picture(p, &picture)?;
    outln!("plot: {}", p.display());
    Ok(())
}

/// The GPU `--render` draws on: `--device cpu` is refused (the picture is
/// drawn from the GPU's buffer), and so is a machine without one.
fn render_gpu(a: &CrowdArgs) -> Result<inbetween::gpu::Gpu> {
    if a.device == Device::Cpu {
        return Err(Error::Usage(
            "--render draws from the GPU's instance buffer: not with --device cpu".into(),
        ));
    }
    super::render::kind(a.render.as_deref().unwrap_or(std::path::Path::new("")))?;
    super::render::size(&a.size)?;
    inbetween::gpu::Gpu::new()
}

/// Runs `crowd FILE`, or the demo without a file.
pub fn run(a: &CrowdArgs) -> Result<()> {
    if let Some(f) = &a.file {
        return run_file(a, f);
    }
    if a.times.is_some() || a.at.is_some() {
        return Err(Error::Usage(
            "--times and --at are for crowd files; the demo runs --frames at --fps".into(),
        ));
    }
    if a.output.as_deref().is_some_and(|p| !is_picture(p)) {
        return Err(Error::Usage(
            "-o: the demo draws trails to an .svg or .png file; tables come from crowd files"
                .into(),
        ));
    }
    // (flag, asked, limit, bytes each when memory is what limits it)
    for (flag, n, max, each) in [
        ("--agents", a.agents, MAX_AGENTS, Some(500.0)),
        ("--frames", a.frames, MAX_FRAMES, None),
        ("--paths", a.paths, MAX_AGENTS, None),
    ] {
        if n > max {
            return Err(Error::TooLarge {
                what: flag.into(),
                count: n as f64,
                limit: max as u64,
                bytes: each.map(|b: f64| n as f64 * b),
            });
        }
    }
    let render = match &a.render {
        Some(_) => Some(render_gpu(a)?),
        None => None,
    };
    let t = Instant::now();
    let crowd = demo_crowd(a.agents, a.paths)?;
    let frames = a.frames.max(1);
    let fps = checked_fps(a)?;
    if let (Some(gpu), Some(p)) = (&render, &a.render) {
        let times: Vec<f64> = (0..frames).map(|f| f as f64 / fps).collect();
        let size = super::render::size(&a.size)?;
        let up = gpu.upload_crowd(&crowd)?;
        return super::render::render(gpu, &crowd, up, p, size, &times, fps);
    }
    let times = (0..frames).map(move |f| f as f64 / fps);
    outln!(
        "crowd: {} agents on {} paths, {} frames; tables of {} intervals, {} Newton step(s); set up in {:.2} s",
        a.agents,
        crowd.paths().len(),
        frames,
        crowd.table_size(),
        crowd.newton(),
        t.elapsed().as_secs_f64()
    );
    let evals = (a.agents * frames) as f64;
    let mut last_gpu = None;
    let mut gpu_rate = None;
    // (the demo times both side by side, a software adapter too)
    if let Some(gpu) = super::pick_any_gpu(if a.device == Device::Cpu {
        Device::Cpu
    } else {
        a.device
    })? {
        let name = gpu
            .adapter_info()
            .map(|i| format!("{} ({:?})", i.name, i.backend))
            .unwrap_or_default();
        if gpu.is_cpu_adapter() {
            outln!(
                "gpu: {name} is a CPU-type adapter: its kernels run on this machine's cores, the ones the cpu line uses too"
            );
        }
        let t = Instant::now();
        let mut up = gpu.upload_crowd(&crowd)?;
        outln!(
            "gpu: upload and tables {:.2} s (waited for)",
            t.elapsed().as_secs_f64()
        );
        let t = Instant::now();
        let bar = super::progress::bar(frames as u64, "gpu", "frames");
        // frame i + 1 is submitted (with its readback) before frame i is
        // read, so the GPU computes while the host copies
        for (i, tm) in times.clone().enumerate() {
            gpu.crowd_frame_readback(&mut up, tm)?;
            if i > 0 {
                // (each frame is read; the last is kept for the check below)
                std::hint::black_box(gpu.read_frame(&mut up)?);
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        last_gpu = Some(gpu.read_frame(&mut up)?);
        let s = t.elapsed().as_secs_f64();
        gpu_rate = Some(evals / s);
        let timing = gpu.time_crowd(&mut up, 1.0, 3)?;
        let kernel = match timing.kernel_s {
            Some(k) => format!(
                "{:.3e} agent evaluations/s (timestamps)",
                a.agents as f64 / k
            ),
            None => format!(
                "{:.3e} agent evaluations/s (submit to done; no timestamps)",
                a.agents as f64 / timing.wall_s
            ),
        };
        outln!("gpu: kernel {kernel}");
        outln!(
            "gpu: {frames} frames in {s:.3} s, {:.3e} agent evaluations/s end to end (dispatch and readback of every frame, one frame ahead)",
            evals / s
        );
    }
    let mut cpu_rate = None;
    let mut last_cpu = None;
    if a.device != Device::Gpu {
        let t = Instant::now();
        let bar = super::progress::bar(frames as u64, "cpu", "frames");
        for tm in times.clone() {
            last_cpu = Some(crowd.eval_cpu(tm)?);
            bar.inc(1);
        }
        bar.finish_and_clear();
        let s = t.elapsed().as_secs_f64();
        cpu_rate = Some(evals / s);
        outln!(
            "cpu: {frames} frames in {s:.3} s, {:.3e} agent evaluations/s (f32, one thread)",
            evals / s
        );
    }
    if let (Some(g), Some(c)) = (gpu_rate, cpu_rate) {
        outln!("gpu / cpu: {:.2}x (end to end)", g / c);
    }
    let tm = (frames - 1) as f64 / fps;
    for (label, out) in [("gpu", &last_gpu), ("cpu", &last_cpu)] {
        if let Some(out) = out {
            let (wp, wh) = worst(&crowd, out, tm, 1000);
            outln!(
                "{label}: worst error against the exact constant-speed or eased position (quadrature and root finding) on 1000 agents: position {wp:.2e} of the path's size, heading {wh:.2e}"
            );
        }
    }
    if let Some(p) = &a.output {
        let span = super::table::Times::Step {
            a: 0.0,
            step: 1.0 / fps,
            n: frames.max(2) * 2,
        };
        trails(&crowd, &span, p)?;
    }
    Ok(())
}
