//! Drawing a crowd from its instance buffer (`inbetween::render`), checked
//! by its pixels on lavapipe: agents where the independent truth puts them
//! (quadrature + root finding, `tests/common/truth.rs`), arrowheads along
//! their headings, no readback on the drawing path, one submission equal to
//! two, and `crowd --render` writing the frames it says.

mod common;
use common::truth::Truth;
use common::{gpu, rng, rtrack};
use glam::{DVec2, DVec4};
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::render::{BACKGROUND, Renderer, View};
use inbetween::{Interpolation, Profile};
use rand::Rng;

const W: u32 = 800;
const H: u32 = 600;
const GLYPH: f32 = 5.0;

/// 300 agents on 12 random 2-D Catmull-Rom paths, each once at constant
/// speed, starts and durations spread so that no two stand together.
fn crowd() -> Crowd {
    let mut r = rng(2612);
    let paths: Vec<_> = (0..12)
        .map(|_| rtrack(&mut r, Interpolation::CatmullRom, 6, 2, 40.0))
        .collect();
    let agents = (0..300)
        .map(|i| Agent {
            path: i % 12,
            profile: 0,
            start: r.random_range(-3.0..0.0),
            duration: r.random_range(4.0..9.0),
            loop_mode: LoopMode::Once,
            offset: 0.0,
        })
        .collect();
    Crowd::new(paths, vec![Profile::Constant], agents).unwrap()
}

/// Agent `i` at `time` by the truth: position and heading (central
/// difference of the constant-speed walk).
fn truth(c: &Crowd, truths: &[Truth], i: usize, time: f64) -> (DVec4, DVec4) {
    let a = &c.agents()[i];
    let tr = &truths[a.path as usize];
    let s = ((time - a.start) / a.duration).clamp(0.0, 1.0);
    let e = 1e-6;
    let h = tr.point((s + e).min(1.0)) - tr.point((s - e).max(0.0));
    (tr.point(s), h.normalize_or_zero())
}

fn lit(img: &[u8], x: i64, y: i64) -> bool {
    if x < 0 || y < 0 || x >= W as i64 || y >= H as i64 {
        return false;
    }
    let k = 4 * (y as usize * W as usize + x as usize);
    img[k..k + 4] != BACKGROUND
}

/// Whether a lit pixel lies within `r` px of `p` (pixel centres).
fn lit_near(img: &[u8], p: DVec2, r: f64) -> bool {
    let (cx, cy) = (p.x.floor() as i64, p.y.floor() as i64);
    let k = r.ceil() as i64 + 1;
    (-k..=k).any(|dy| {
        (-k..=k).any(|dx| {
            let (x, y) = (cx + dx, cy + dy);
            let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            c.distance(p) <= r && lit(img, x, y)
        })
    })
}

fn view() -> View {
    View {
        glyph: Some(GLYPH),
        paths: false,
        ..View::new(W, H)
    }
}

/// One frame at `time`: compute and draw in one encoder, one submission.
fn frame(
    g: &inbetween::gpu::Gpu,
    up: &mut inbetween::gpu::GpuCrowd,
    r: &Renderer,
    time: f64,
) -> Vec<u8> {
    let mut enc = g.device().create_command_encoder(&Default::default());
    g.encode_frame(up, &mut enc, time).unwrap();
    r.draw(&mut enc, up.instances().unwrap());
    g.queue().submit([enc.finish()]);
    r.read_pixels(g).unwrap()
}

#[test]
fn agents_are_drawn_where_the_truth_puts_them_pointing_along_their_headings() {
    let Some(g) = gpu() else { return };
    let c = crowd();
    let truths: Vec<Truth> = c.paths().iter().map(Truth::new).collect();
    let mut up = g.upload_crowd(&c).unwrap();
    let r = Renderer::new(&g, &c, view()).unwrap();
    let cam = *r.camera();
    // the camera holds every path inside the image and fills it
    let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
    for p in c.paths() {
        let (a, b) = p.range();
        for k in 0..=200 {
            let q = cam.project(p.eval(a + (b - a) * k as f64 / 200.0));
            lo = lo.min(q);
            hi = hi.max(q);
        }
    }
    assert!(lo.x >= 0.0 && lo.y >= 0.0 && hi.x <= W as f64 && hi.y <= H as f64);
    let fill = ((hi.x - lo.x) / W as f64).max((hi.y - lo.y) / H as f64);
    assert!(fill > 0.8, "the paths fill {fill:.2} of the image");

    let time = 1.7;
    let img = frame(&g, &mut up, &r, time);
    let n = c.agents().len();
    let at: Vec<(DVec2, Option<DVec2>)> = (0..n)
        .map(|i| {
            let (p, h) = truth(&c, &truths, i, time);
            (cam.project(p), cam.direction(h))
        })
        .collect();
    // every agent has a lit pixel within 1.5 px of where the truth puts it
    let missed: Vec<usize> = (0..n).filter(|&i| !lit_near(&img, at[i].0, 1.5)).collect();
    assert!(missed.is_empty(), "agents without a lit pixel: {missed:?}");
    // the lit area lies within the agents' footprints (the arrowhead's
    // farthest corner is GLYPH px from the agent; 1 px of rasterisation)
    let reach = GLYPH as f64 + 1.0;
    let (mut total, mut inside) = (0usize, 0usize);
    for y in 0..H as i64 {
        for x in 0..W as i64 {
            if lit(&img, x, y) {
                total += 1;
                let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                inside += at.iter().any(|(p, _)| p.distance(c) <= reach) as usize;
            }
        }
    }
    let share = inside as f64 / total as f64;
    println!(
        "{n} agents: {total} lit pixels, {:.2}% inside the footprints",
        100.0 * share
    );
    assert!(total > n * 10, "{total} lit pixels");
    assert!(share >= 0.95, "{share}");
    // negative control: where the agents are 1.5 s later is mostly dark
    let later = (0..n)
        .filter(|&i| lit_near(&img, cam.project(truth(&c, &truths, i, time + 1.5).0), 1.5))
        .count();
    println!("negative control: {later} of {n} agents at t + 1.5 s find a lit pixel");
    assert!(later < n / 2, "{later}");
    // headings, with arrowheads of 8 px: the tip is 8 px ahead of the agent
    // and the back edge 4.8 px behind, so along the heading the farthest
    // lit pixel ahead lies past 5.3 px and none behind does (pixels are lit
    // where their centre is inside), for agents with no other within 2.5
    // arrowheads (20 px)
    let g8 = 8.0;
    let big = Renderer::new(
        &g,
        &c,
        View {
            glyph: Some(g8 as f32),
            ..view()
        },
    )
    .unwrap();
    let mut enc = g.device().create_command_encoder(&Default::default());
    big.draw(&mut enc, up.instances().unwrap());
    g.queue().submit([enc.finish()]);
    let img = big.read_pixels(&g).unwrap();
    let (mut checked, mut tip_ahead, mut tip_behind) = (0, 0, 0);
    for i in 0..n {
        let (p, Some(d)) = at[i] else { continue };
        if at
            .iter()
            .enumerate()
            .any(|(j, (q, _))| j != i && q.distance(p) < 2.5 * g8)
        {
            continue;
        }
        let (mut ahead, mut behind) = (f64::MIN, f64::MAX);
        let k = g8 as i64 + 2;
        let (cx, cy) = (p.x.floor() as i64, p.y.floor() as i64);
        for y in cy - k..=cy + k {
            for x in cx - k..=cx + k {
                if lit(&img, x, y) {
                    let along = (DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - p).dot(d);
                    ahead = ahead.max(along);
                    behind = behind.min(along);
                }
            }
        }
        checked += 1;
        tip_ahead += (ahead > 5.3) as usize;
        tip_behind += (-behind > 5.3) as usize;
    }
    println!(
        "headings on {checked} isolated agents: the tip ahead on {tip_ahead}, behind (turned round) on {tip_behind}"
    );
    assert!(checked >= 30, "{checked}");
    assert!(tip_ahead * 10 >= checked * 9, "{tip_ahead} of {checked}");
    assert_eq!(tip_behind, 0, "an arrowhead points backwards");
}

/// The drawing path creates no buffer (counted by wgpu's own counters)
/// and reads nothing back: its image equals the one drawn from positions
/// read back and uploaded by hand; a readback, the negative control, does
/// create one.
#[test]
fn drawing_reads_nothing_back_and_equals_a_hand_uploaded_frame() {
    let Some(g) = gpu() else { return };
    let c = crowd();
    let mut up = g.upload_crowd(&c).unwrap();
    let r = Renderer::new(&g, &c, view()).unwrap();
    let dev = g.device();
    // first frame: the crowd's instance buffer and bind groups are made
    let img = frame(&g, &mut up, &r, 0.5);
    dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let count = || {
        let k = dev.get_internal_counters();
        (k.hal.buffers.read(), k.hal.buffer_memory.read())
    };
    let before = count();
    for f in 0..10 {
        let mut enc = dev.create_command_encoder(&Default::default());
        g.encode_frame(&mut up, &mut enc, 0.5 + f as f64 / 30.0)
            .unwrap();
        r.draw(&mut enc, up.instances().unwrap());
        g.queue().submit([enc.finish()]);
    }
    dev.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let after = count();
    println!("buffers (live, bytes) before {before:?}, after 10 drawn frames {after:?}");
    assert!(before.0 > 0, "wgpu's counters count");
    assert_eq!(before, after, "the drawing path created buffers");
    let _ = g.read_frame(&mut up).unwrap();
    let read = count();
    assert!(
        read.0 > after.0,
        "negative control: a readback's staging buffer is counted"
    );

    // the frame at 0.5 drawn from its instances read back and uploaded
    let mut enc = dev.create_command_encoder(&Default::default());
    g.encode_frame(&mut up, &mut enc, 0.5).unwrap();
    g.queue().submit([enc.finish()]);
    let s = g.read_frame(&mut up).unwrap();
    let host: Vec<inbetween::packed::layout::CrowdInstance> = s
        .values
        .iter()
        .zip(&s.derivs)
        .map(|(p, h)| inbetween::packed::layout::CrowdInstance {
            position: *p,
            heading: *h,
        })
        .collect();
    let buf = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("by hand"),
        size: (host.len() * 32) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    g.queue().write_buffer(&buf, 0, bytemuck::cast_slice(&host));
    let mut enc = dev.create_command_encoder(&Default::default());
    r.draw_slice(&mut enc, buf.slice(..), host.len());
    g.queue().submit([enc.finish()]);
    let by_hand = r.read_pixels(&g).unwrap();
    assert!(by_hand == img, "the same image");
    // negative control: one agent moved by hand changes it
    let mut moved = host.clone();
    moved[7].position[0] += 5.0;
    g.queue()
        .write_buffer(&buf, 0, bytemuck::cast_slice(&moved));
    let mut enc = dev.create_command_encoder(&Default::default());
    r.draw_slice(&mut enc, buf.slice(..), host.len());
    g.queue().submit([enc.finish()]);
    assert!(r.read_pixels(&g).unwrap() != img);
}

/// Compute and draw in one encoder and one submission give the image that
/// two submissions give; a draw before the frame shows the previous one.
#[test]
fn one_submission_draws_what_two_do() {
    let Some(g) = gpu() else { return };
    let c = crowd();
    let mut up = g.upload_crowd(&c).unwrap();
    let r = Renderer::new(&g, &c, View::new(W, H)).unwrap();
    let dev = g.device();
    let one = frame(&g, &mut up, &r, 2.25);
    let _ = frame(&g, &mut up, &r, 0.25);
    let mut enc = dev.create_command_encoder(&Default::default());
    g.encode_frame(&mut up, &mut enc, 2.25).unwrap();
    g.queue().submit([enc.finish()]);
    let mut enc = dev.create_command_encoder(&Default::default());
    r.draw(&mut enc, up.instances().unwrap());
    g.queue().submit([enc.finish()]);
    let two = r.read_pixels(&g).unwrap();
    assert!(
        one == two,
        "one submission, two submissions: the same image"
    );
    // a draw recorded before the frame in the same encoder sees the last one
    let mut enc = dev.create_command_encoder(&Default::default());
    r.draw(&mut enc, up.instances().unwrap());
    g.encode_frame(&mut up, &mut enc, 0.25).unwrap();
    g.queue().submit([enc.finish()]);
    let stale = r.read_pixels(&g).unwrap();
    assert!(stale == two, "drawn before the frame: the previous frame");
    assert!(
        frame(&g, &mut up, &r, 0.25) != two,
        "negative control: another time"
    );
    // the paths are drawn: this view has lit pixels where the agents are not
    let bare = Renderer::new(&g, &c, view()).unwrap();
    let mut enc = dev.create_command_encoder(&Default::default());
    bare.draw(&mut enc, up.instances().unwrap());
    g.queue().submit([enc.finish()]);
    let without = bare.read_pixels(&g).unwrap();
    let count_lit = |img: &[u8]| img.chunks(4).filter(|p| *p != BACKGROUND).count();
    assert!(count_lit(&frame(&g, &mut up, &r, 0.25)) > count_lit(&without) + 1000);
}

#[test]
fn a_bad_size_and_a_wrong_visibility_count_are_errors() {
    let Some(g) = gpu() else { return };
    let c = crowd();
    for (w, h) in [(0, 10), (10, 0), (1 << 20, 10)] {
        match Renderer::new(&g, &c, View::new(w, h)) {
            Err(inbetween::Error::Usage(m)) => assert!(m.contains("image size"), "{m}"),
            other => panic!("{w}x{h}: {:?}", other.is_ok()),
        }
    }
    let r = Renderer::new(&g, &c, view()).unwrap();
    assert!(matches!(
        r.set_visible(&g, &[true; 3]),
        Err(inbetween::Error::Usage(_))
    ));
    // hidden agents are not drawn
    let mut up = g.upload_crowd(&c).unwrap();
    assert!(
        frame(&g, &mut up, &r, 1.0)
            .chunks(4)
            .any(|p| p != BACKGROUND)
    );
    r.set_visible(&g, &vec![false; c.agents().len()]).unwrap();
    assert!(
        frame(&g, &mut up, &r, 1.0)
            .chunks(4)
            .all(|p| p == BACKGROUND)
    );
}

/// `crowd --render`: a GIF and an APNG with the frames asked for, of the
/// size asked for, each frame unlike the one before; a PNG of the first
/// frame; bad names, sizes and devices refused.
#[test]
fn render_writes_the_frames_it_says() {
    if gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let gif_path = dir.path().join("c.gif");
    let apng_path = dir.path().join("c.apng");
    let png_path = dir.path().join("c.png");
    let base = [
        "crowd",
        "examples/crowd.json",
        "--frames",
        "6",
        "--fps",
        "12",
        "--size",
        "160x90",
    ];
    for p in [&gif_path, &apng_path, &png_path] {
        let mut args = base.to_vec();
        args.extend(["--render", p.to_str().unwrap()]);
        let out = common::run_ok(&args);
        assert!(out.contains("render: ") && out.contains("160x90"), "{out}");
    }
    // GIF: 6 frames of 160 x 90, delay 1/12 s rounded to 8 hundredths
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    assert_eq!((d.width(), d.height()), (160, 90));
    let mut frames: Vec<Vec<u8>> = vec![];
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height, f.delay), (160, 90, 8));
        frames.push(f.buffer.to_vec());
    }
    assert_eq!(frames.len(), 6);
    assert!(
        frames.windows(2).all(|w| w[0] != w[1]),
        "each GIF frame differs from the last"
    );
    // APNG: 6 frames, the same pictures as the GIF (the GIF keeps every
    // colour: the drawing has fewer than 256)
    let d = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&apng_path).unwrap(),
    ));
    let mut r = d.read_info().unwrap();
    assert_eq!(r.info().animation_control().map(|a| a.num_frames), Some(6));
    assert_eq!((r.info().width, r.info().height), (160, 90));
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    for (k, gif_frame) in frames.iter().enumerate() {
        r.next_frame(&mut buf).unwrap();
        assert!(&buf == gif_frame, "APNG frame {k} equals GIF frame {k}");
    }
    // PNG: the first frame only
    let d = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut r = d.read_info().unwrap();
    assert!(r.info().animation_control().is_none());
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    r.next_frame(&mut buf).unwrap();
    assert!(buf == frames[0]);
    // refused, each naming what is wrong
    for (extra, says) in [
        (vec!["--render", "x.bmp"], ".gif (animated)"),
        (vec!["--render", "x.gif", "--size", "0x90"], "1 to 8192"),
        (vec!["--render", "x.gif", "--size", "160"], "WIDTHxHEIGHT"),
        (
            vec!["--render", "x.gif", "--device", "cpu"],
            "not with --device cpu",
        ),
    ] {
        let mut args = vec!["crowd", "examples/crowd.json"];
        args.extend(extra);
        let out = common::bin()
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(says),
            "{args:?}: {err}"
        );
    }
}

/// 100,000 agents, 60 frames, drawn on lavapipe: it completes, and says
/// what a frame costs without encoding.
#[test]
fn a_hundred_thousand_agents_render() {
    if gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.gif");
    let t = std::time::Instant::now();
    let out = common::run_ok(&[
        "crowd",
        "--agents",
        "100000",
        "--frames",
        "60",
        "--render",
        p.to_str().unwrap(),
    ]);
    println!("{out}(in {:.1} s)", t.elapsed().as_secs_f64());
    assert!(
        out.contains("100000 agents") && out.contains("ms a frame to compute, draw and copy out")
    );
    let mut d = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&p).unwrap())
        .unwrap();
    let mut n = 0;
    while d.next_frame_info().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, 60);
}

/// A crowd file's particles are hidden by their own life flag, written in
/// the frame's dispatch: at a time when every particle of
/// `examples/crowd.json` is dead (t = 15: the last is born at 10 and lives
/// at most 4 s) the image is the one where they are hidden by hand, and
/// drawing them (the crowd without particles) is not.
#[test]
fn dead_particles_are_not_drawn() {
    let Some(g) = gpu() else { return };
    let cf =
        inbetween::crowd::file::load(std::path::Path::new("examples/crowd.json"), false).unwrap();
    let life = cf.particles_at(15.0).unwrap();
    assert!(
        life.alive.iter().filter(|a| !**a).count() == 200,
        "200 particles, all dead"
    );
    let mut with = g.upload_crowd_file(&cf).unwrap();
    let mut plain = g.upload_crowd(&cf.crowd).unwrap();
    let r = Renderer::new(&g, &cf.crowd, View::new(W, H)).unwrap();
    let hidden_by_gpu = frame(&g, &mut with, &r, 15.0);
    let drawn = frame(&g, &mut plain, &r, 15.0);
    r.set_visible(&g, &life.alive).unwrap();
    let hidden_by_hand = frame(&g, &mut plain, &r, 15.0);
    assert!(hidden_by_gpu == hidden_by_hand);
    assert!(
        drawn != hidden_by_hand,
        "negative control: the particles drawn"
    );
    // while some live (t = 5), the live ones are drawn and the others not
    let life = cf.particles_at(5.0).unwrap();
    assert!(life.alive.iter().filter(|a| !**a).count() < 200);
    r.set_visible(&g, &life.alive).unwrap();
    let by_hand = frame(&g, &mut plain, &r, 5.0);
    r.set_visible(&g, &vec![true; life.alive.len()]).unwrap();
    assert!(frame(&g, &mut with, &r, 5.0) == by_hand);
}
