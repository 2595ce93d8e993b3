//! `crowd --render out.gif|out.apng|out.png`: the crowd drawn on the GPU
//! from its instance buffer (`inbetween::render`), each frame copied out
//! only to be encoded: an animated GIF or APNG, or the first frame as PNG.

use super::args::Device;
use super::output::Output;
use super::output::outln;
use inbetween::crowd::Frames;
use inbetween::render::{Renderer, View};
use inbetween::{Error, Result};
use std::path::Path;
use std::time::Instant;

/// What `--render` writes, from the file name's extension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// An animated GIF (frame delays in hundredths of a second).
    Gif,
    /// An animated PNG.
    Apng,
    /// The first frame as a PNG.
    Png,
}

/// The kind `p` names, or the error that lists the ones there are.
pub fn kind(p: &Path) -> Result<Kind> {
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("gif") => Ok(Kind::Gif),
        Some("apng") => Ok(Kind::Apng),
        Some("png") => Ok(Kind::Png),
        _ => Err(Error::Usage(format!(
            "--render {}: the name ends in .gif (animated), .apng (animated PNG) or .png (the first frame)",
            p.display()
        ))),
    }
}

/// `--size WxH`, checked (each side 1 to 8192; GIF sides are u16).
pub fn size(s: &str) -> Result<(u32, u32)> {
    let bad = || Error::Usage(format!("--size {s}: expected WIDTHxHEIGHT, e.g. 640x360"));
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(1..=8192).contains(&w) || !(1..=8192).contains(&h) {
        return Err(Error::Usage(format!(
            "--size {s}: each side must be 1 to 8192 pixels"
        )));
    }
    Ok((w, h))
}

/// An [`Output`] as an `io::Write` for the image encoders.
struct Sink<'a>(&'a mut Output);

impl std::io::Write for Sink<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .write(buf)
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The frames' encoder.
enum Encoder<'a> {
    Gif(gif::Encoder<Sink<'a>>),
    Apng(png::Writer<Sink<'a>>),
    Png(Option<png::Writer<Sink<'a>>>),
}

fn png_err(e: png::EncodingError) -> Error {
    Error::Output(format!("png: {e}"))
}

fn gif_err(e: gif::EncodingError) -> Error {
    Error::Output(format!("gif: {e}"))
}

impl<'a> Encoder<'a> {
    fn new(
        kind: Kind,
        out: &'a mut Output,
        (w, h): (u32, u32),
        frames: usize,
        fps: f64,
    ) -> Result<Self> {
        let sink = Sink(out);
        Ok(match kind {
            Kind::Gif => {
                let mut e = gif::Encoder::new(sink, w as u16, h as u16, &[]).map_err(gif_err)?;
                e.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
                Encoder::Gif(e)
            }
            Kind::Apng | Kind::Png => {
                let mut e = png::Encoder::new(sink, w, h);
                e.set_color(png::ColorType::Rgba);
                e.set_depth(png::BitDepth::Eight);
                if kind == Kind::Apng {
                    e.set_animated(frames as u32, 0).map_err(png_err)?;
                    let (num, den) = delay(fps);
                    e.set_frame_delay(num, den).map_err(png_err)?;
                }
                let w = e.write_header().map_err(png_err)?;
                if kind == Kind::Apng {
                    Encoder::Apng(w)
                } else {
                    Encoder::Png(Some(w))
                }
            }
        })
    }

    /// Adds one frame of RGBA pixels (`Png`: the first one only).
    fn frame(&mut self, (w, h): (u32, u32), rgba: &mut [u8], fps: f64) -> Result<()> {
        match self {
            Encoder::Gif(e) => {
                let mut f = gif_frame(w as u16, h as u16, rgba);
                f.delay = (100.0 / fps).round().clamp(2.0, 65535.0) as u16;
                e.write_frame(&f).map_err(gif_err)
            }
            Encoder::Apng(e) => e.write_image_data(rgba).map_err(png_err),
            Encoder::Png(e) => match e.take() {
                Some(mut e) => {
                    e.write_image_data(rgba).map_err(png_err)?;
                    e.finish().map_err(png_err)
                }
                None => Ok(()),
            },
        }
    }

    fn finish(self) -> Result<()> {
        match self {
            Encoder::Gif(e) => e
                .into_inner()
                .map(|_| ())
                .map_err(|e| Error::Output(format!("gif: {e}"))),
            Encoder::Apng(e) => e.finish().map_err(png_err),
            Encoder::Png(_) => Ok(()),
        }
    }
}

/// An APNG frame delay near 1 / fps as a fraction of u16s.
fn delay(fps: f64) -> (u16, u16) {
    let den = (fps * 100.0).round();
    if den <= 65535.0 {
        (100, den.max(1.0) as u16)
    } else {
        (1, fps.round().min(65535.0) as u16)
    }
}

/// A GIF frame: with the frame's own colours as the palette when there
/// are at most 256 of them (the drawing has few: no anti-aliasing), else
/// quantised by the `gif` crate (NeuQuant).
fn gif_frame(w: u16, h: u16, rgba: &mut [u8]) -> gif::Frame<'static> {
    let mut palette: Vec<[u8; 3]> = vec![];
    let mut index = std::collections::HashMap::new();
    let mut pixels = Vec::with_capacity(rgba.len() / 4);
    for p in rgba.chunks_exact(4) {
        let c = [p[0], p[1], p[2]];
        let next = palette.len();
        let k = *index.entry(c).or_insert(next);
        if k == next {
            if next == 256 {
                return gif::Frame::from_rgba_speed(w, h, rgba, 10);
            }
            palette.push(c);
        }
        pixels.push(k as u8);
    }
    gif::Frame::from_palette_pixels(w, h, pixels, palette.concat(), None)
}

/// Draws the first `count` frames of `frames` (a GPU stream; particles
/// not alive are hidden by the frame's own flags) into `path`, each
/// computed and drawn in one submission from the crowd's instance buffer;
/// prints what it took.
pub fn render<I: Iterator<Item = f64>>(
    mut frames: Frames<'_, I>,
    file: Option<&inbetween::crowd::CrowdFile>,
    path: &Path,
    (w, h): (u32, u32),
    count: usize,
    fps: f64,
) -> Result<()> {
    let gpu = frames
        .gpu()
        .ok_or_else(|| Error::Usage("--render draws on the GPU".into()))?;
    let crowd = frames.crowd();
    let kind = kind(path)?;
    if kind == Kind::Gif && (w > 65535 || h > 65535) {
        return Err(Error::Usage("--size: GIF sides are at most 65535".into()));
    }
    let t0 = Instant::now();
    let characters = file.filter(|f| f.characters.any());
    let mut view = View::new(w, h);
    if characters.is_some() {
        // (leaning, so that the characters show their shape)
        view.tilt = 50.0;
    }
    let mut r = Renderer::new(gpu, crowd, view)?;
    if let (Some(cf), Some(chars)) = (characters, frames.characters()) {
        r.set_characters(gpu, cf, chars)?;
    }
    let setup = t0.elapsed().as_secs_f64();
    let count = if kind == Kind::Png { 1 } else { count };
    let mut out = Output::open(Some(path))?;
    let mut enc = Encoder::new(kind, &mut out, (w, h), count, fps)?;
    let bar = super::progress::bar(count as u64, "render", "frames");
    let (mut gpu_s, mut encode_s) = (0.0, 0.0);
    for _ in 0..count {
        let t1 = Instant::now();
        let mut e = gpu.device().create_command_encoder(&Default::default());
        match frames.encode_next(&mut e) {
            Some(r) => r?,
            None => break,
        };
        let instances = frames
            .instances()
            .ok_or_else(|| Error::Gpu("no instance buffer after a frame".into()))?;
        r.draw(&mut e, instances);
        gpu.queue().submit([e.finish()]);
        let mut rgba = r.read_pixels(gpu)?;
        let t2 = Instant::now();
        gpu_s += (t2 - t1).as_secs_f64();
        enc.frame((w, h), &mut rgba, fps)?;
        encode_s += t2.elapsed().as_secs_f64();
        bar.inc(1);
    }
    bar.finish_and_clear();
    enc.finish()?;
    out.commit()?;
    outln!(
        "render: {} ({count} frame(s), {w}x{h}, {} agents); renderer set-up {setup:.2} s, {:.1} ms a frame to compute, draw and copy out, {:.1} ms a frame to encode",
        path.display(),
        crowd.agents().len(),
        1e3 * gpu_s / count as f64,
        1e3 * encode_s / count as f64
    );
    Ok(())
}

/// The GPU `--render` draws on and the image size it draws at, `--size`
/// parsed once: `--device cpu` is refused (the picture is drawn from the
/// GPU's buffer), and so is a machine without one.
pub(super) fn gpu(
    device: Device,
    path: &Path,
    size: &str,
) -> Result<(inbetween::gpu::Gpu, (u32, u32))> {
    if device == Device::Cpu {
        return Err(Error::Usage(
            "--render draws from the GPU's instance buffer: not with --device cpu".into(),
        ));
    }
    kind(path)?;
    let size = self::size(size)?;
    Ok((inbetween::gpu::Gpu::new()?, size))
}
