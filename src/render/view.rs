//! What a renderer is asked to draw ([`View`]) and the camera fitted to
//! the crowd ([`Camera`]), with the uniform the shader reads.

use crate::crowd::Crowd;
use glam::{DVec2, DVec3, DVec4};

/// What a [`crate::render::Renderer`] draws: the image's size, the arrowheads' size and
/// whether the paths are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Width in pixels (1 to the device's largest 2-D texture).
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The arrowhead's tip distance from its agent in pixels (it is 1.6
    /// times this long and 1.1 times this wide); `None`: from the image's
    /// size and the agents' count, between 2 and 7.
    pub glyph: Option<f32>,
    /// Draw the paths as faint lines (default true).
    pub paths: bool,
    /// How far the camera leans from looking straight down the up vector
    /// (2-D and 3-D crowds), in degrees from 0 to 80, looking from the
    /// image's bottom edge: 0 (the default) is top-down; characters
    /// ([`crate::render::Renderer::set_characters`]) show their shape from 40 or so.
    pub tilt: f64,
}

impl View {
    /// `width × height`, glyph size from the crowd, paths drawn.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            glyph: None,
            paths: true,
            tilt: 0.0,
        }
    }
}

/// The camera of a [`crate::render::Renderer`]: path space onto the image, top-down
/// along the crowd's up vector for 3-D paths (x right), the plane itself
/// for 2-D ones (x right, y up), the line for 1-D ones, the first three
/// components of 4-D ones; leaning by [`View::tilt`] (image up towards the
/// up vector). Fitted to the paths' samples and the agents' offsets with a
/// margin, keeping the aspect ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Path-space point at the image's centre.
    pub origin: DVec4,
    /// Unit path-space direction of the image's +x (right).
    pub u: DVec4,
    /// Unit path-space direction of the image's +y (up).
    pub v: DVec4,
    /// Pixels per unit of length.
    pub pixels_per_unit: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Towards the viewer (unit, orthogonal to `u` and `v`; zero for 1-D
    /// and 4-D crowds): what the depth test of drawn characters compares.
    pub toward: DVec4,
}

impl Camera {
    /// Where `p` (path space) lands, in pixels from the image's top-left
    /// corner (x right, y down; the centre of pixel (c, r) is (c + 0.5,
    /// r + 0.5)), in f64: the reference the pixels are tested against.
    pub fn project(&self, p: DVec4) -> DVec2 {
        let d = p - self.origin;
        let x = d.dot(self.u) * self.pixels_per_unit;
        let y = d.dot(self.v) * self.pixels_per_unit;
        DVec2::new(self.width as f64 / 2.0 + x, self.height as f64 / 2.0 - y)
    }

    /// A direction `h` (path space) as the image shows it: unit, x right,
    /// y down; `None` where it is (nearly) zero on the image.
    pub fn direction(&self, h: DVec4) -> Option<DVec2> {
        let d = DVec2::new(h.dot(self.u), -h.dot(self.v));
        (d.length() > 1e-12).then(|| d.normalize())
    }

    /// The camera for `crowd` on a `width × height` image.
    pub(super) fn fit(crowd: &Crowd, view: &View, samples: &[Vec<DVec4>]) -> Camera {
        let (width, height) = (view.width, view.height);
        let dim = crowd.paths().iter().map(|t| t.dim()).max().unwrap_or(1);
        let (u, top) = axes(dim, crowd.up());
        // (2-D crowds stand on the plane: up is +Z)
        let up = match dim {
            2 => DVec4::Z,
            3 => crowd.up().extend(0.0),
            _ => DVec4::ZERO,
        };
        let a = view.tilt.clamp(0.0, 80.0).to_radians();
        let (v, toward) = if up == DVec4::ZERO {
            (top, DVec4::ZERO)
        } else {
            (top * a.cos() + up * a.sin(), up * a.cos() - top * a.sin())
        };
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in samples.iter().flatten() {
            let q = DVec2::new(p.dot(u), p.dot(v));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        if !(lo.x <= hi.x && lo.y <= hi.y) {
            (lo, hi) = (DVec2::splat(-1.0), DVec2::splat(1.0));
        }
        let reach = crowd
            .agents()
            .iter()
            .map(|a| a.offset.abs())
            .fold(0.0f64, f64::max);
        let centre = (lo + hi) / 2.0;
        let half = ((hi - lo) / 2.0 + DVec2::splat(reach)).max(DVec2::splat(1e-9));
        // 6% margin on each side
        let ppu = (width as f64 / (2.0 * half.x)).min(height as f64 / (2.0 * half.y)) / 1.12;
        Camera {
            origin: u * centre.x + v * centre.y,
            u,
            v,
            pixels_per_unit: ppu,
            width,
            height,
            toward,
        }
    }
}

/// The image's right and up directions in path space.
fn axes(dim: usize, up: DVec3) -> (DVec4, DVec4) {
    if dim <= 2 {
        return (DVec4::X, DVec4::Y);
    }
    // top-down: right is x off the up vector's line, up on the image is
    // up × right (with up +Y: right +X, image up −Z; with +Z: +X, +Y)
    let x = if up.cross(DVec3::X).length() > 1e-6 {
        DVec3::X
    } else {
        DVec3::Y
    };
    let right = (x - up * x.dot(up)).normalize();
    let top = up.cross(right);
    (right.extend(0.0), top.extend(0.0))
}

/// The uniform of `shaders/render.wgsl` (`View`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct PackedView {
    origin: [f32; 4],
    u: [f32; 4],
    v: [f32; 4],
    ndc_per_pixel: [f32; 2],
    pixels_per_unit: f32,
    glyph: f32,
    line_color: [f32; 4],
    toward: [f32; 4],
    light: [f32; 4],
    /// depth per unit towards the viewer (NDC), 0, 0, 0
    depth: [f32; 4],
}

impl PackedView {
    /// The uniform of `camera` for `view`, arrowheads of `glyph` pixels.
    pub(super) fn of(camera: &Camera, view: &View, glyph: f32) -> Self {
        PackedView {
            origin: camera.origin.as_vec4().to_array(),
            u: camera.u.as_vec4().to_array(),
            v: camera.v.as_vec4().to_array(),
            ndc_per_pixel: [2.0 / view.width as f32, 2.0 / view.height as f32],
            pixels_per_unit: camera.pixels_per_unit as f32,
            glyph,
            line_color: [0.55, 0.6, 0.7, 0.35],
            toward: camera.toward.as_vec4().to_array(),
            // (from over the viewer's right shoulder)
            light: (camera.toward + camera.v * 0.6 + camera.u * 0.4)
                .normalize_or_zero()
                .as_vec4()
                .to_array(),
            depth: [
                (camera.pixels_per_unit / (4.0 * view.width.max(view.height) as f64)) as f32,
                0.0,
                0.0,
                0.0,
            ],
        }
    }
}
