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

mod characters;
mod pipelines;
mod view;
pub use pipelines::FORMAT;
pub use view::{Camera, View};

use crate::crowd::Crowd;
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuInstances, INSTANCE_LAYOUT};
use glam::DVec4;
use pipelines::{DEPTH, VISIBLE_LAYOUT, attachment, buffer_with, render_pipeline};
use view::PackedView;

/// The background colour (RGBA, 0–255).
pub const BACKGROUND: [u8; 4] = [20, 22, 28, 255];

/// Line-list vertices of the paths at most (the samples a path gets are
/// cut to keep under it).
const MAX_LINE_VERTICES: usize = 1 << 21;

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
        let samples = path_samples(crowd);
        let camera = Camera::fit(crowd, &view, &samples);
        let agents = crowd.agents().len();
        let glyph = view.glyph.unwrap_or_else(|| {
            let area = view.width as f64 * view.height as f64;
            (0.35 * (area / agents.max(1) as f64).sqrt()).clamp(2.0, 7.0) as f32
        });
        let packed = PackedView::of(&camera, &view, glyph);
        let scope = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::Validation);
        let oom = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::OutOfMemory);
        let uniform = buffer_with(
            gpu,
            "render view",
            bytemuck::bytes_of(&packed),
            wgpu::BufferUsages::UNIFORM,
        );
        let lines = if view.paths {
            path_lines(gpu, &samples)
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
        let (layout, bind) = view_binding(device, &uniform);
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

/// The render stage's WGSL.
pub const SHADER: &str = include_str!("../../shaders/render.wgsl");

/// Each path of `crowd` sampled on the host in f64 at up to 512 points
/// (fewer past [`MAX_LINE_VERTICES`] in all), over its key range.
fn path_samples(crowd: &Crowd) -> Vec<Vec<DVec4>> {
    let per_path = (MAX_LINE_VERTICES / 2 / crowd.paths().len().max(1)).clamp(2, 512);
    crowd
        .paths()
        .iter()
        .map(|t| {
            let (a, b) = t.range();
            (0..per_path)
                .map(|k| t.eval(a + (b - a) * k as f64 / (per_path - 1) as f64))
                .collect()
        })
        .collect()
}

/// The paths' line-list vertex buffer and its vertex count (none for no
/// segments).
fn path_lines(gpu: &Gpu, samples: &[Vec<DVec4>]) -> Option<(wgpu::Buffer, u32)> {
    let mut v: Vec<[f32; 4]> = vec![];
    for s in samples {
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
}

/// The view uniform's bind group layout (group 0) and its bind group.
fn view_binding(
    device: &wgpu::Device,
    uniform: &wgpu::Buffer,
) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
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
    (layout, bind)
}
