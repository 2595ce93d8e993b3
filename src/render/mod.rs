//! Drawing a crowd from the GPU's own buffer: a small wgpu render pipeline
//! (`shaders/render.wgsl`) that draws each agent as an arrowhead along its
//! heading, instanced from the crowd's instance buffer
//! ([`crate::gpu::GpuInstances`], never read back), and the paths as faint
//! lines, through an orthographic camera fitted to the paths, into an
//! offscreen texture. [`Renderer::read_pixels`] copies a frame out for the
//! one use that needs it on the host: encoding an image.
//!
//! ```no_run
//! # use inbetween::{crowd::Crowd, gpu::Gpu, render::{Renderer, View}};
//! # fn f(crowd: &Crowd) -> inbetween::Result<()> {
//! let gpu = Gpu::new()?;
//! let mut on_gpu = gpu.upload_crowd(crowd)?;
//! let r = Renderer::new(&gpu, crowd, View::new(640, 360))?;
//! for frame in 0..60 {
//!     let mut enc = gpu.device().create_command_encoder(&Default::default());
//!     gpu.encode_frame(&mut on_gpu, &mut enc, frame as f64 / 30.0)?; // compute
//!     r.draw(&mut enc, on_gpu.instances().unwrap());                   // draw
//!     gpu.queue().submit([enc.finish()]);
//!     let rgba = r.read_pixels(&gpu)?; // only to encode it
//! #   let _ = rgba;
//! }
//! # Ok(()) }
//! ```

use crate::crowd::Crowd;
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuInstances, INSTANCE_LAYOUT};
use glam::{DVec2, DVec3, DVec4};

/// The texture format frames are drawn in (8-bit RGBA, not sRGB: the
/// colours are written as they are).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The background colour (RGBA, 0–255).
pub const BACKGROUND: [u8; 4] = [20, 22, 28, 255];

/// Line-list vertices of the paths at most (the samples a path gets are
/// cut to keep under it).
const MAX_LINE_VERTICES: usize = 1 << 21;

/// What a [`Renderer`] draws: the image's size, the arrowheads' size and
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
    /// ([`Renderer::set_characters`]) show their shape from 40 or so.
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

/// The camera of a [`Renderer`]: path space onto the image, top-down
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
    fn fit(crowd: &Crowd, view: &View, samples: &[Vec<DVec4>]) -> Camera {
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
struct PackedView {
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

/// A crowd's renderer: pipelines, camera, path lines and the target
/// texture, built once ([`Renderer::new`]); [`Renderer::draw`] records a
/// frame from an instance buffer into the application's encoder.
pub struct Renderer {
    agents_pipeline: wgpu::RenderPipeline,
    /// Pipelines for instances with particles, by instance stride (built on
    /// first use).
    particle_pipelines: std::sync::Mutex<Vec<(u64, bool, wgpu::RenderPipeline)>>,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    device: wgpu::Device,
    lines_pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    _uniform: wgpu::Buffer,
    lines: Option<(wgpu::Buffer, u32)>,
    visible: wgpu::Buffer,
    texture: wgpu::Texture,
    target: wgpu::TextureView,
    camera: Camera,
    glyph: f32,
    agents: usize,
    depth: wgpu::TextureView,
    view_layout: wgpu::BindGroupLayout,
    characters: Option<CharacterDraw>,
}

/// What [`Renderer::set_characters`] keeps: the mesh pipeline and each
/// character's mesh.
struct CharacterDraw {
    pipeline: wgpu::RenderPipeline,
    meshes: Vec<MeshDraw>,
}

struct MeshDraw {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    triangles: u32,
    agents: u32,
    bind: wgpu::BindGroup,
    _uniform: wgpu::Buffer,
}

/// The per-character uniform of `character_vs` (WGSL `Mesh`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PackedMesh {
    base: u32,
    joints: u32,
    _pad: [u32; 2],
    color: [f32; 4],
}

/// One vertex of a character's mesh (WGSL `character_vs`'s inputs).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshVertex {
    position: [f32; 3],
    joints: [u32; 4],
    weights: [f32; 4],
}

/// The depth buffer's format (characters are depth-tested; lines and
/// arrowheads are not).
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Renderer {
    /// The renderer of `crowd` at `view`: the camera fitted to its paths
    /// (sampled on the host, f64, at up to 512 points each, fewer past
    /// 2²¹ points in all), every agent visible.
    ///
    /// Errors: [`Error::Usage`] for a size of 0 or past the device's
    /// largest 2-D texture, [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn new(gpu: &Gpu, crowd: &Crowd, view: View) -> Result<Renderer> {
        let device = gpu.device();
        let max = device.limits().max_texture_dimension_2d;
        if view.width == 0 || view.height == 0 || view.width > max || view.height > max {
            return Err(Error::Usage(format!(
                "image size {}x{}: each side must be 1 to {max} pixels on this device",
                view.width, view.height
            )));
        }
        let per_path = (MAX_LINE_VERTICES / 2 / crowd.paths().len().max(1)).clamp(2, 512);
        let samples: Vec<Vec<DVec4>> = crowd
            .paths()
            .iter()
            .map(|t| {
                let (a, b) = t.range();
                (0..per_path)
                    .map(|k| t.eval(a + (b - a) * k as f64 / (per_path - 1) as f64))
                    .collect()
            })
            .collect();
        let camera = Camera::fit(crowd, &view, &samples);
        let agents = crowd.agents().len();
        let glyph = view.glyph.unwrap_or_else(|| {
            let area = view.width as f64 * view.height as f64;
            (0.35 * (area / agents.max(1) as f64).sqrt()).clamp(2.0, 7.0) as f32
        });
        let packed = PackedView {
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
        };
        let scope = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::Validation);
        let oom = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::OutOfMemory);
        let uniform = buffer_with(
            gpu,
            "render view",
            bytemuck::bytes_of(&packed),
            wgpu::BufferUsages::UNIFORM,
        );
        let lines = if view.paths {
            let mut v: Vec<[f32; 4]> = vec![];
            for s in &samples {
                for w in s.windows(2) {
                    v.push(w[0].as_vec4().to_array());
                    v.push(w[1].as_vec4().to_array());
                }
            }
            (!v.is_empty()).then(|| {
                (
                    buffer_with(
                        gpu,
                        "path lines",
                        bytemuck::cast_slice(&v),
                        wgpu::BufferUsages::VERTEX,
                    ),
                    v.len() as u32,
                )
            })
        } else {
            None
        };
        let visible = buffer_with(
            gpu,
            "agents visible",
            bytemuck::cast_slice(&vec![1.0f32; agents.max(1)]),
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        );
        let size = (view.width, view.height);
        let texture = attachment(
            device,
            "crowd frame",
            size,
            FORMAT,
            wgpu::TextureUsages::COPY_SRC,
        );
        let target = texture.create_view(&Default::default());
        let depth = attachment(
            device,
            "crowd depth",
            size,
            DEPTH,
            wgpu::TextureUsages::empty(),
        )
        .create_view(&Default::default());
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render view"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: 16,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x4],
        };
        let pipeline = |label, entry, buffers: &[Option<wgpu::VertexBufferLayout>], topology| {
            render_pipeline(
                device,
                &pipeline_layout,
                &module,
                (label, entry),
                buffers,
                topology,
            )
        };
        let agents_pipeline = pipeline(
            "crowd agents",
            "agent_vs",
            &[Some(INSTANCE_LAYOUT), Some(VISIBLE_LAYOUT)],
            wgpu::PrimitiveTopology::TriangleList,
        );
        let lines_pipeline = pipeline(
            "crowd paths",
            "line_vs",
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
        );
        if let Some(e) = oom.error() {
            return Err(Error::OutOfMemory(format!("renderer: {e}")));
        }
        if let Some(e) = scope.error() {
            return Err(Error::Gpu(format!("renderer: {e}")));
        }
        Ok(Renderer {
            agents_pipeline,
            particle_pipelines: Default::default(),
            module: module.clone(),
            pipeline_layout: pipeline_layout.clone(),
            device: device.clone(),
            lines_pipeline,
            bind,
            _uniform: uniform,
            lines,
            visible,
            texture,
            target,
            camera,
            glyph,
            agents,
            depth,
            view_layout: layout,
            characters: None,
        })
    }

    /// The camera (for projecting points on the host).
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The arrowheads' tip distance from their agents, in pixels.
    pub fn glyph(&self) -> f32 {
        self.glyph
    }

    /// The texture frames are drawn into ([`FORMAT`], `COPY_SRC` usage).
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// Which agents are drawn from the next submission on (one flag each,
    /// agent order; a particle is drawn where it is flagged and alive):
    /// 4 bytes an agent written with `queue.write_buffer`.
    ///
    /// Errors: [`Error::Usage`] when `visible` has not one flag per agent.
    pub fn set_visible(&self, gpu: &Gpu, visible: &[bool]) -> Result<()> {
        if visible.len() != self.agents {
            return Err(Error::Usage(format!(
                "{} visibility flags for {} agents",
                visible.len(),
                self.agents
            )));
        }
        if visible.is_empty() {
            return Ok(());
        }
        let v: Vec<f32> = visible.iter().map(|&b| b as u8 as f32).collect();
        gpu.queue()
            .write_buffer(&self.visible, 0, bytemuck::cast_slice(&v));
        Ok(())
    }

    /// Records one frame into `encoder`: clear to [`BACKGROUND`], the
    /// paths, then every instance of `instances` (one arrowhead each,
    /// instance `i` with the colour and visibility of agent `i`; with
    /// particles, [`Gpu::upload_crowd_file`], those not alive at the frame
    /// are not drawn: the frame's dispatch says so in the instance). Nothing
    /// is read back and nothing is allocated: the instance buffer is bound
    /// as a vertex buffer as the compute pass left it, so a frame recorded
    /// after [`Gpu::encode_frame`] in the same encoder draws that frame.
    /// An instance buffer longer than the crowd this renderer was made for
    /// draws only the crowd's count.
    pub fn draw(&self, encoder: &mut wgpu::CommandEncoder, instances: &GpuInstances) {
        self.draw_strided(encoder, instances, &self.target);
    }

    /// [`Renderer::draw`] into `target` instead of the renderer's own
    /// texture: a view of a [`FORMAT`] texture of the renderer's size (a
    /// WebGPU canvas configured with [`FORMAT`], say); [`Renderer::read_pixels`]
    /// does not see these frames. A view of another format or size is the
    /// device's validation error.
    pub fn draw_into(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        instances: &GpuInstances,
        target: &wgpu::TextureView,
    ) {
        self.draw_strided(encoder, instances, target);
    }

    /// [`Renderer::draw`] from any vertex buffer slice of `count`
    /// [`crate::packed::layout::CrowdInstance`]s (one the application
    /// filled itself, say).
    pub fn draw_slice(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        instances: wgpu::BufferSlice<'_>,
        count: usize,
    ) {
        self.draw_into_pass(encoder, instances, (count, 32, false), &self.target);
    }

    /// The agents' pipeline for instances of `stride` bytes: 32, a crowd
    /// of characters (`gait`: every agent drawn), or a crowd with
    /// particles (its life.y hides the dead); the last two built on first
    /// use.
    fn agents_pipeline(&self, stride: u64, gait: bool) -> wgpu::RenderPipeline {
        if stride == 32 {
            return self.agents_pipeline.clone();
        }
        let mut cache = self
            .particle_pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some((_, _, p)) = cache.iter().find(|(s, g, _)| *s == stride && *g == gait) {
            return p.clone();
        }
        if gait {
            // a crowd of characters: position and heading, every agent alive
            let layout = wgpu::VertexBufferLayout {
                array_stride: stride,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
            };
            let p = render_pipeline(
                &self.device,
                &self.pipeline_layout,
                &self.module,
                ("character crowd agents", "agent_vs"),
                &[Some(layout), Some(VISIBLE_LAYOUT)],
                wgpu::PrimitiveTopology::TriangleList,
            );
            cache.push((stride, gait, p.clone()));
            return p;
        }
        let attributes = [
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 0,
                shader_location: 0,
            },
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32x4,
                offset: 16,
                shader_location: 1,
            },
            // life = (age, alive, 0, 0)
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Float32,
                offset: 36,
                shader_location: 3,
            },
        ];
        let layout = wgpu::VertexBufferLayout {
            array_stride: stride,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &attributes,
        };
        let p = render_pipeline(
            &self.device,
            &self.pipeline_layout,
            &self.module,
            ("crowd particles", "particle_vs"),
            &[Some(layout), Some(VISIBLE_LAYOUT)],
            wgpu::PrimitiveTopology::TriangleList,
        );
        cache.push((stride, gait, p.clone()));
        p
    }

    fn draw_strided(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        instances: &GpuInstances,
        target: &wgpu::TextureView,
    ) {
        let shape = (
            instances.len(),
            instances.stride() as u64,
            instances.has_gait(),
        );
        self.draw_into_pass(encoder, instances.slice(), shape, target);
    }

    /// One frame's render pass from `instances` (`count` of `stride` bytes;
    /// `gait`: a crowd of characters') into `target`.
    fn draw_into_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        instances: wgpu::BufferSlice<'_>,
        (count, stride, gait): (usize, u64, bool),
        target: &wgpu::TextureView,
    ) {
        let agents = self.agents_pipeline(stride, gait);
        let [r, g, b, a] = BACKGROUND.map(|c| c as f64 / 255.0);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("crowd"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.bind, &[]);
        if let Some((buf, n)) = &self.lines {
            pass.set_pipeline(&self.lines_pipeline);
            pass.set_vertex_buffer(0, buf.slice(..));
            pass.draw(0..*n, 0..1);
        }
        let count = count.min(self.agents) as u32;
        if count > 0 {
            pass.set_pipeline(&agents);
            pass.set_vertex_buffer(0, instances);
            pass.set_vertex_buffer(1, self.visible.slice(..));
            pass.draw(0..3, 0..count);
        }
        if let Some(c) = &self.characters {
            pass.set_pipeline(&c.pipeline);
            for m in c.meshes.iter().filter(|m| m.agents > 0) {
                pass.set_bind_group(1, &m.bind, &[]);
                pass.set_vertex_buffer(0, m.vertices.slice(..));
                pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..m.triangles, 0, 0..m.agents);
            }
        }
    }

    /// Draws `cf`'s characters from now on: each character's mesh (its
    /// first skinned primitive, four influences a vertex) instanced in one
    /// draw for all its agents, skinned in the vertex shader from `chars`'
    /// palette (the frame's, [`Gpu::encode_characters`] in the same
    /// encoder before [`Renderer::draw`]), flat shaded by one directional
    /// light in the material's base colour, depth-tested; the agents of a
    /// character are no longer drawn as arrowheads (the others still are;
    /// [`Renderer::set_visible`] hides arrowheads only). A character
    /// without a mesh is not drawn. Their instances are the characters'
    /// crowd's (48 bytes: [`Gpu::upload_crowd_file`]).
    ///
    /// Errors: [`Error::Usage`] when `cf` has another count of agents than
    /// this renderer's crowd; [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn set_characters(
        &mut self,
        gpu: &Gpu,
        cf: &crate::crowd::CrowdFile,
        chars: &crate::gpu::GpuCharacters,
    ) -> Result<()> {
        let device = gpu.device();
        if cf.crowd.agents().len() != self.agents {
            return Err(Error::Usage(format!(
                "characters of {} agents for a renderer of {}",
                cf.crowd.agents().len(),
                self.agents
            )));
        }
        let scope = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::Validation);
        let oom = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::OutOfMemory);
        let storage = |binding, ty, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let mesh_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("character mesh"),
            entries: &[
                storage(
                    0,
                    wgpu::BufferBindingType::Storage { read_only: true },
                    wgpu::ShaderStages::VERTEX,
                ),
                storage(
                    1,
                    wgpu::BufferBindingType::Uniform,
                    wgpu::ShaderStages::VERTEX_FRAGMENT,
                ),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("characters"),
            bind_group_layouts: &[Some(&self.view_layout), Some(&mesh_layout)],
            immediate_size: 0,
        });
        let vertex = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32x4, 2 => Float32x4],
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("characters"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("character_vs"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex)],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("character_fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let mut meshes = vec![];
        for (c, &(base, agents, joints)) in chars.parts().iter().enumerate() {
            let Some(mesh) = &cf.characters.characters[c].mesh else {
                continue;
            };
            let verts: Vec<MeshVertex> = (0..mesh.positions.len())
                .map(|v| MeshVertex {
                    position: mesh.positions[v],
                    joints: mesh.joints[v],
                    weights: mesh.weights[v],
                })
                .collect();
            let uniform = buffer_with(
                gpu,
                "character mesh",
                bytemuck::bytes_of(&PackedMesh {
                    base: base as u32,
                    joints: joints as u32,
                    _pad: [0; 2],
                    color: mesh.color,
                }),
                wgpu::BufferUsages::UNIFORM,
            );
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("character mesh"),
                layout: &mesh_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: chars.palette().as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: uniform.as_entire_binding(),
                    },
                ],
            });
            meshes.push(MeshDraw {
                vertices: buffer_with(
                    gpu,
                    "character vertices",
                    bytemuck::cast_slice(&verts),
                    wgpu::BufferUsages::VERTEX,
                ),
                indices: buffer_with(
                    gpu,
                    "character triangles",
                    bytemuck::cast_slice(&mesh.triangles),
                    wgpu::BufferUsages::INDEX,
                ),
                triangles: mesh.triangles.len() as u32,
                agents: agents as u32,
                bind,
                _uniform: uniform,
            });
        }
        if let Some(e) = oom.error() {
            return Err(Error::OutOfMemory(format!("characters: {e}")));
        }
        if let Some(e) = scope.error() {
            return Err(Error::Gpu(format!("characters: {e}")));
        }
        let hidden: Vec<bool> = (0..self.agents)
            .map(|i| cf.characters.of_agent.get(i).copied().flatten().is_none())
            .collect();
        self.set_visible(gpu, &hidden)?;
        self.characters = Some(CharacterDraw { pipeline, meshes });
        Ok(())
    }

    /// The last frame drawn (submitted), copied out: RGBA, 4 bytes a
    /// pixel, rows top to bottom. This waits for the GPU; it is for
    /// encoding images, not for drawing.
    ///
    /// Errors: [`Error::Gpu`], [`Error::OutOfMemory`].
    pub fn read_pixels(&self, gpu: &Gpu) -> Result<Vec<u8>> {
        let (w, h) = (self.camera.width, self.camera.height);
        let row = (w * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let device = gpu.device();
        let oom = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::OutOfMemory);
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame pixels"),
            size: row as u64 * h as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        if let Some(e) = oom.error() {
            return Err(Error::OutOfMemory(format!("frame pixels: {e}")));
        }
        let mut enc = device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            self.texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue().submit([enc.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("frame pixels: {e}")))?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(Error::Gpu(format!("frame pixels: {e}"))),
            Err(e) => return Err(Error::Gpu(format!("frame pixels: {e}"))),
        }
        let data = slice
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("frame pixels: {e}")))?;
        let mut out = crate::error::try_vec(w as usize * h as usize * 4, "frame pixels")?;
        for r in data.chunks(row as usize).take(h as usize) {
            out.extend_from_slice(&r[..w as usize * 4]);
        }
        Ok(out)
    }
}

/// A render pipeline of `module`'s vertex `entry` and fragment `fs`,
/// alpha-blended into [`FORMAT`].
fn render_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    (label, entry): (&str, &str),
    buffers: &[Option<wgpu::VertexBufferLayout>],
    topology: wgpu::PrimitiveTopology,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology,
            ..Default::default()
        },
        // (drawn over what is there: the pass's depth buffer is for the
        // characters)
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: FORMAT,
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The per-instance visibility flags' layout (vertex buffer slot 1).
const VISIBLE_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 4,
    step_mode: wgpu::VertexStepMode::Instance,
    attributes: &[wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32,
        offset: 0,
        shader_location: 2,
    }],
};

/// A 2-D render attachment of `size`, with `usage` besides.
fn attachment(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
        view_formats: &[],
    })
}

/// The render stage's WGSL.
pub const SHADER: &str = include_str!("../../shaders/render.wgsl");

/// A buffer holding `contents` (padded to 4 bytes).
fn buffer_with(gpu: &Gpu, label: &str, contents: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    let buf = gpu.device().create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (contents.len().max(16) as u64).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
        usage: usage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut padded = contents.to_vec();
    padded.resize(contents.len().next_multiple_of(4), 0);
    if !padded.is_empty() {
        gpu.queue().write_buffer(&buf, 0, &padded);
    }
    buf
}
