//! The crowd demo: agents on built-in random paths, timed on the GPU and
//! the CPU side by side and checked against the exact positions.

use super::args::Device;
use super::crowd::{CrowdArgs, MAX_FRAMES, trails};
use super::output::outln;
use super::plot::is_picture;
use glam::DVec3;
use inbetween::arclen::ArcTable;
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::{Error, Interpolation, Key, Profile, Result, Samples, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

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

/// Runs the demo (`crowd` without a file, or no subcommand).
pub fn run(a: &CrowdArgs) -> Result<()> {
    let fps = super::crowd::checked_fps(a)?;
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
    super::crowd::check_frames(a.frames)?;
    if let Some(f) = a.format {
        return Err(Error::Usage(format!(
            "--format {}: the demo writes no table (tables come from crowd files)",
            f.name()
        )));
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
        Some(p) => Some(super::render::gpu(a.device, p, &a.size)?),
        None => None,
    };
    let t = Instant::now();
    let crowd = demo_crowd(a.agents, a.paths)?;
    let frames = a.frames.max(1);
    let times = (0..frames).map(move |f| f as f64 / fps);
    if let (Some((gpu, size)), Some(p)) = (&render, &a.render) {
        let size = *size;
        let stream = crowd.frames(times, inbetween::bake::Device::Gpu(gpu))?;
        return super::render::render(stream, None, p, size, frames, fps);
    }
    outln!(
        "crowd: {} agents on {} paths, {} frames; tables of {}, {} Newton step(s); set up in {:.2} s",
        a.agents,
        crowd.paths().len(),
        frames,
        super::crowd::table_words(&crowd),
        crowd.newton(),
        t.elapsed().as_secs_f64()
    );
    let evals = (a.agents * frames) as f64;
    // (the demo times both side by side, a software adapter too)
    let (last_gpu, gpu_rate) = match super::args::pick_any_gpu(a.device)? {
        Some(gpu) => {
            let (last, rate) = time_gpu(&gpu, &crowd, times.clone(), frames)?;
            (Some(last), Some(rate))
        }
        None => (None, None),
    };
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

/// The demo's GPU line: every frame dispatched and read back (frame i + 1
/// submitted before frame i is read), the kernel timed apart; returns the
/// last frame and the end-to-end rate in agent evaluations a second.
fn time_gpu(
    gpu: &inbetween::gpu::Gpu,
    crowd: &Crowd,
    times: impl Iterator<Item = f64>,
    frames: usize,
) -> Result<(Samples, f64)> {
    let agents = crowd.agents().len();
    let evals = (agents * frames) as f64;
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
    let mut up = gpu.upload_crowd(crowd)?;
    outln!(
        "gpu: upload and tables {:.2} s (waited for)",
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let bar = super::progress::bar(frames as u64, "gpu", "frames");
    // frame i + 1 is submitted (with its readback) before frame i is
    // read, so the GPU computes while the host copies
    for (i, tm) in times.enumerate() {
        gpu.crowd_frame_readback(&mut up, tm)?;
        if i > 0 {
            // (each frame is read; the last is kept for the check)
            std::hint::black_box(gpu.read_frame(&mut up)?);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let last = gpu.read_frame(&mut up)?;
    let s = t.elapsed().as_secs_f64();
    let timing = gpu.time_crowd(&mut up, 1.0, 3)?;
    let kernel = match timing.kernel_s {
        Some(k) => format!("{:.3e} agent evaluations/s (timestamps)", agents as f64 / k),
        None => format!(
            "{:.3e} agent evaluations/s (submit to done; no timestamps)",
            agents as f64 / timing.wall_s
        ),
    };
    outln!("gpu: kernel {kernel}");
    outln!(
        "gpu: {frames} frames in {s:.3} s, {:.3e} agent evaluations/s end to end (dispatch and readback of every frame, one frame ahead)",
        evals / s
    );
    Ok((last, evals / s))
}
