//! `inbetween bake-texture`: a skin's skinning matrices for every frame of
//! an animation as a bone texture (OpenEXR f32 or 16-bit PNG) and a JSON
//! sidecar.

use super::output::Output;
use inbetween::skeleton::{Pose, Skeleton, Space, Wrap};
use inbetween::{Error, Result};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub(super) struct TextureArgs {
    /// A glTF 2.0 file (.gltf, .glb) with a skin.
    pub(super) file: PathBuf,
    /// The animation, by name or index (needed when the file has several).
    #[arg(long)]
    pub(super) animation: Option<String>,
    /// The skin, by name or index (needed when the file has several).
    #[arg(long)]
    pub(super) skin: Option<String>,
    /// Frames per second: frame k at t0 + k / fps, from the animation's
    /// first key to its last (the last frame at or before it).
    #[arg(long)]
    pub(super) fps: f64,
    /// The texture: .exr (RGBA f32) or .png (RGBA 16 bits, quantised per
    /// matrix entry); its sidecar is the same name with .json.
    #[arg(short, long)]
    pub(super) output: PathBuf,
    #[command(flatten)]
    pub(super) gltf: super::gltf::GltfArgs,
}

/// The texture's format, from the output's extension.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Exr,
    Png,
}

/// Most frames a texture holds (rows; also the PNG's and EXR's limits are
/// far above).
const MAX_FRAMES: usize = 1 << 16;

pub(super) fn run(a: &TextureArgs) -> Result<()> {
    let kind = match a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("exr") => Kind::Exr,
        Some("png") => Kind::Png,
        _ => {
            return Err(Error::Usage(format!(
                "{}: the texture is .exr or .png",
                a.output.display()
            )));
        }
    };
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(Error::Usage(format!("--fps {}: a positive number", a.fps)));
    }
    // neither the texture nor its sidecar may replace the input
    let sidecar = sidecar_path(&a.output);
    if let Ok(input) = a.file.canonicalize() {
        for (flag, p) in [("-o", &a.output), ("-o (its sidecar)", &sidecar)] {
            if p.canonicalize().is_ok_and(|o| o == input) {
                return Err(Error::Usage(format!(
                    "{flag} {}: that is the input file",
                    p.display()
                )));
            }
        }
    }
    let f = super::gltf::load(&a.file, a.gltf.options())?;
    let anim = super::gltf::pick(&f, &a.file, a.animation.as_deref())?;
    let skin = super::gltf::pick_skin(&f, &a.file, a.skin.as_deref())?;
    let sk = Skeleton::from_gltf(&f, skin)?;
    let clip = f
        .animations
        .iter()
        .position(|x| std::ptr::eq(x, anim))
        .unwrap_or(0);
    let (t0, t1) = sk.clips[clip].range;
    let span = ((t1 - t0) * a.fps).floor();
    if span.is_nan() || span + 1.0 > MAX_FRAMES as f64 {
        return Err(Error::Usage(format!(
            "{} frames at --fps {} over {t0} .. {t1}: at most {MAX_FRAMES}",
            span + 1.0,
            a.fps
        )));
    }
    let frames = span as usize + 1;
    let times: Vec<f64> = (0..frames).map(|k| t0 + k as f64 / a.fps).collect();
    let poses: Vec<Pose> = times
        .iter()
        .map(|&t| Pose::new(clip, t, Wrap::Clamp))
        .collect();
    let m64 = sk.joint_matrices_f64(&poses, Space::Skin)?;
    let mut m: Vec<[f32; 12]> = inbetween::error::try_vec(m64.len(), "skinning matrices (f32)")?;
    m.extend(m64.iter().map(|r| r.map(|x| x as f32)));
    drop(m64);
    if m.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::Usage(format!(
            "{}: a skinning matrix does not fit in f32",
            a.file.display()
        )));
    }
    let joints = sk.joints.len();
    let width = 3 * joints;
    // texel (3 j + r, frame): row r of joint j's matrix
    let texel = |x: usize, y: usize| -> [f32; 4] {
        let row = &m[y * joints + x / 3];
        let r = x % 3;
        [row[4 * r], row[4 * r + 1], row[4 * r + 2], row[4 * r + 3]]
    };
    let (bytes, ranges) = match kind {
        Kind::Exr => (exr_bytes(width, frames, texel)?, None),
        Kind::Png => {
            let (b, r) = png_bytes(width, frames, &m)?;
            (b, Some(r))
        }
    };
    let sidecar_doc = serde_json::json!({
        "joints": sk.joint_names(),
        "frames": frames,
        "fps": a.fps,
        "start": t0,
        "width": width,
        "height": frames,
        "format": if kind == Kind::Exr { "exr rgba f32" } else { "png rgba u16" },
        "layout": "texel (3 j + r, frame) holds row r (0..2) of joint j's skinning matrix (world × inverse bind), its four entries as RGBA; joints in the skin's order, frame k at start + k / fps",
        "ranges": ranges,
        "ranges_layout": "png: per entry m_rc of the 3×4 (12 pairs, row by row), [min, max]; value = min + (max − min) · q / 65535",
        "shader": "let r = textureLoad(bones, vec2<i32>(3 * joint + row, frame), 0);  // row `row` of the joint's matrix",
    });
    let text = serde_json::to_string_pretty(&sidecar_doc).unwrap_or_default();
    // the texture and its sidecar are one output: both written beside
    // their places first, then both renamed into place (neither replaced
    // where either cannot be written)
    let mut tex = Output::open(Some(&a.output))?;
    tex.write(&bytes)?;
    let mut side = Output::open(Some(&sidecar))?;
    side.write(format!("{text}\n").as_bytes())?;
    tex.commit()?;
    side.commit()
}

/// The sidecar of texture `p`: the same path with `.json`.
pub(super) fn sidecar_path(p: &Path) -> PathBuf {
    p.with_extension("json")
}

/// An OpenEXR image of `w × h` RGBA f32 texels.
fn exr_bytes(
    w: usize,
    h: usize,
    texel: impl Fn(usize, usize) -> [f32; 4] + Sync,
) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
        let t = texel(x, y);
        (t[0], t[1], t[2], t[3])
    });
    let image = Image::from_channels((w, h), channels);
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|e| inbetween::Error::Output(format!("exr: {e}")))?;
    Ok(out.into_inner())
}

/// A 16-bit RGBA PNG of the matrices (one row of texels per frame, three
/// texels per joint), each of the 12 entries quantised over its own range;
/// the ranges, entry by entry.
fn png_bytes(w: usize, h: usize, m: &[[f32; 12]]) -> Result<(Vec<u8>, Vec<[f64; 2]>)> {
    let mut ranges = [[f64::INFINITY, f64::NEG_INFINITY]; 12];
    for row in m {
        for (r, &x) in ranges.iter_mut().zip(row) {
            r[0] = r[0].min(f64::from(x));
            r[1] = r[1].max(f64::from(x));
        }
    }
    let mut data = Vec::with_capacity(w * h * 8);
    for row in m {
        for (c, &x) in row.iter().enumerate() {
            let [lo, hi] = ranges[c];
            let q = if hi > lo {
                ((f64::from(x) - lo) / (hi - lo) * 65535.0).round()
            } else {
                0.0
            };
            data.extend_from_slice(&(q.clamp(0.0, 65535.0) as u16).to_be_bytes());
        }
    }
    let mut out = vec![];
    {
        let mut e = png::Encoder::new(&mut out, w as u32, h as u32);
        e.set_color(png::ColorType::Rgba);
        e.set_depth(png::BitDepth::Sixteen);
        let mut wr = e
            .write_header()
            .map_err(|e| Error::Output(format!("png: {e}")))?;
        wr.write_image_data(&data)
            .map_err(|e| Error::Output(format!("png: {e}")))?;
    }
    Ok((out, ranges.to_vec()))
}
