//! Crowds on the GPU: paths, tables, profiles and agents uploaded once; one
//! dispatch per chunk and frame evaluates every agent (`crowd` in
//! `shaders/sample.wgsl`).

mod upload;

use crate::crowd::Particles;
use crate::error::Result;
use crate::gpu::dispatch::workgroups;
use crate::gpu::{ChunkIndices, Gpu, GpuBatch, GpuProfiles, GpuTables, Kernel, Stage};
use crate::packed::batch::Samples;
use crate::packed::layout::{CrowdInstance, PARAM_SLOTS, PackedFrame, PackedParams, param_flags};
use std::sync::{Arc, Mutex};

/// A crowd kept on the GPU ([`Gpu::upload_crowd`]): paths, tables,
/// profiles and agents, and (after the first [`Gpu::crowd_frame`] or
/// [`Gpu::encode_frame`]) the frame's instance buffer, parameters, bind
/// groups and staging buffers, which every later frame reuses.
pub struct GpuCrowd {
    /// The paths.
    pub batch: GpuBatch,
    /// Their arc-length tables, each chunk's followed by its lanes' turning
    /// (laid out as its tables, eight `f32` an entry: WGSL `lane_at`).
    pub tables: GpuTables,
    profiles: GpuProfiles,
    /// One per dispatch: the table chunk, the agents' buffer (each pass has
    /// its own), and which agents they are.
    passes: Vec<CrowdPass>,
    /// The frame time, rewritten for each frame.
    frame: wgpu::Buffer,
    resident: Option<Resident>,
    agents: usize,
    newton: u32,
    /// The crowd's up vector, as uploaded.
    up: [f32; 4],
    /// With particles: the components of each attribute.
    attributes: Option<Vec<usize>>,
    /// Whether its frames carry each agent's gait for characters
    /// ([`Gpu::upload_characters`]).
    pub(super) characters: bool,
}

/// One dispatch of a frame: its pipeline, parameters, bind group and
/// workgroup grid.
struct FramePass {
    kernel: Kernel,
    bind: wgpu::BindGroup,
    groups: [u32; 2],
}

struct CrowdPass {
    table_chunk: usize,
    agents: wgpu::Buffer,
    indices: ChunkIndices,
}

/// What [`Gpu::crowd_frame`] keeps from frame to frame.
struct Resident {
    instances: GpuInstances,
    passes: Vec<FramePass>,
    /// The passes' parameter buffers (kept alive with their bind groups).
    _params: Vec<wgpu::Buffer>,
    /// Two staging buffers, so that one frame can be read while the next
    /// is computed and copied.
    staging: [Vec<wgpu::Buffer>; 2],
    /// Frames submitted with their readback, oldest first (at most two).
    pending: std::collections::VecDeque<Pending>,
}

/// A frame whose results are being copied to staging set `slot`.
struct Pending {
    slot: usize,
    status: Arc<Mutex<Vec<String>>>,
    index: wgpu::SubmissionIndex,
}

/// A crowd frame on the GPU: one buffer of [`CrowdInstance`]s, instance
/// `i` being agent `i`, created with `STORAGE | VERTEX | COPY_SRC` usage
/// (with particles, longer instances that start with one:
/// [`GpuInstances::stride`]).
/// Bind [`GpuInstances::slice`] as a vertex buffer with
/// [`INSTANCE_LAYOUT`] (`step_mode: Instance`) or the buffer as a storage
/// buffer of `CrowdInstance`s to draw the crowd without reading it back.
pub struct GpuInstances {
    buffer: wgpu::Buffer,
    len: usize,
    stride: usize,
    attributes: Vec<wgpu::VertexAttribute>,
    /// Whether each instance's third `vec4` is a character's gait (else,
    /// past two, a particle's life).
    gait: bool,
}

impl GpuInstances {
    /// The buffer (at least one instance long: an empty crowd's holds one
    /// unused instance).
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }
    /// Number of instances (the crowd's agents).
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether each instance carries a character's gait after its position
    /// and heading (a crowd of characters, [`Gpu::upload_crowd_file`]),
    /// not a particle's life.
    pub fn has_gait(&self) -> bool {
        self.gait
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Bytes of the instances: `len() × stride()`.
    pub fn bytes(&self) -> u64 {
        (self.len * self.stride()) as u64
    }
    /// Bytes an instance: 32 ([`CrowdInstance`]), or for a crowd uploaded
    /// with particles ([`Gpu::upload_crowd_file`]) `48 + 16 k` for its `k`
    /// attributes: position, heading, life `(age, alive, 0, 0)`, then each
    /// attribute (a `vec4<f32>`, components past its own 0; NaN where the
    /// particle lacks it or is not alive).
    pub fn stride(&self) -> usize {
        16 * self.stride
    }
    /// The vertex buffer layout of these instances, stepped per instance:
    /// every `vec4<f32>` of an instance at locations 0, 1, 2, … in order
    /// ([`INSTANCE_LAYOUT`] for a crowd without particles).
    pub fn layout(&self) -> wgpu::VertexBufferLayout<'_> {
        wgpu::VertexBufferLayout {
            array_stride: self.stride() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &self.attributes,
        }
    }
    /// The instances as a slice to bind with `set_vertex_buffer` (the
    /// whole buffer for an empty crowd: wgpu has no empty slices; draw 0
    /// instances).
    pub fn slice(&self) -> wgpu::BufferSlice<'_> {
        if self.len == 0 {
            self.buffer.slice(..)
        } else {
            self.buffer.slice(..self.bytes())
        }
    }
}

/// The vertex attributes of [`CrowdInstance`]: the position at shader
/// location 0, the heading at 1, both `Float32x4`.
pub const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4];

/// The vertex buffer layout of an instance buffer ([`GpuInstances`]):
/// 32 bytes an instance, stepped per instance, [`INSTANCE_ATTRIBUTES`].
/// A pipeline that wants other locations builds its own from the same
/// offsets (0 and 16).
pub const INSTANCE_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<CrowdInstance>() as u64,
    step_mode: wgpu::VertexStepMode::Instance,
    attributes: &INSTANCE_ATTRIBUTES,
};

impl GpuCrowd {
    /// Number of agents.
    pub fn len(&self) -> usize {
        self.agents
    }
    /// Whether there are no agents.
    pub fn is_empty(&self) -> bool {
        self.agents == 0
    }
    /// The frame uniform at `time`.
    fn packed_frame(&self, time: f64) -> PackedFrame {
        let k = self.attributes.as_ref().map(|d| d.len() as u32);
        PackedFrame::with_attributes(time, self.up, k)
    }
    /// `vec4<f32>`s an instance: 2, 3 with characters (the gait), or 3 +
    /// attributes with particles.
    fn stride(&self) -> usize {
        if self.characters {
            return 3;
        }
        self.attributes.as_ref().map_or(2, |d| 3 + d.len())
    }
    /// The frame's entry point.
    fn stage(&self) -> Stage {
        if self.characters {
            Stage::CrowdCharacters
        } else {
            crowd_stage(self.attributes.is_some())
        }
    }
    /// Dispatches a frame takes: one per table chunk and per
    /// [`super::ChunkLimits::max_queries`] agents of it (each writes its
    /// agents into the one instance buffer).
    pub fn dispatches(&self) -> usize {
        self.passes.len()
    }
    /// Builds the frame resources (instance buffer, bind groups) now.
    pub(super) fn build_resident(&mut self, gpu: &Gpu) -> Result<()> {
        self.resident = Some(gpu.resident(self)?);
        Ok(())
    }
    /// The instance buffer the frames write ([`Gpu::crowd_frame`],
    /// [`Gpu::encode_frame`]), on the GPU: bind it as a vertex or storage
    /// buffer to draw without a readback. `None` before the first frame.
    pub fn instances(&self) -> Option<&GpuInstances> {
        self.resident.as_ref().map(|r| &r.instances)
    }
}

impl Gpu {
    /// Every agent at `time` into a new instance buffer: positions and
    /// headings (unit tangents in the direction of travel). Results stay on
    /// the GPU ([`Gpu::read_instances`] reads them). For frame after frame,
    /// [`Gpu::crowd_frame`] reuses one buffer and its bind groups instead.
    ///
    /// Errors: a time that is not finite or past
    /// [`crate::packed::layout::MAX_TIME`] (as [`crate::crowd::Crowd::eval_cpu`] answers),
    /// [`crate::Error::OutOfMemory`] (also for an instance buffer past the
    /// device's largest storage binding), [`crate::Error::Gpu`].
    pub fn crowd(&self, crowd: &GpuCrowd, time: f64) -> Result<GpuInstances> {
        crate::crowd::check_frame_time(time)?;
        let mut instances = self.instance_buffer(crowd.agents, crowd.stride())?;
        instances.gait = crowd.characters;
        let (passes, _params) = self.frame_passes(crowd, &instances.buffer)?;
        self.queue.write_buffer(
            &crowd.frame,
            0,
            bytemuck::bytes_of(&crowd.packed_frame(time)),
        );
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.record_frame(&mut enc, &passes, None)?;
        self.submit(enc)?;
        Ok(instances)
    }

    /// Every agent at `time` into the crowd's own instance buffer
    /// ([`GpuCrowd::instances`]), built on the first call and reused: the
    /// frame time is written with `queue.write_buffer`, and the frame is
    /// one submission of one dispatch per pass. Nothing is read back
    /// ([`Gpu::read_frame`]); the call returns once the work is submitted.
    ///
    /// Errors: as [`Gpu::crowd`].
    pub fn crowd_frame(&self, crowd: &mut GpuCrowd, time: f64) -> Result<()> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.encode_frame(crowd, &mut enc, time)?;
        self.submit(enc)
    }

    /// [`Gpu::crowd_frame`] with the frame's readback in the same
    /// submission: the instances are copied to one of two staging buffers
    /// and mapped when the GPU is done, and [`Gpu::read_frame`] returns them
    /// (oldest first). So a loop that submits frame n + 1 before reading
    /// frame n keeps the GPU busy while the host copies. At most two frames
    /// may wait to be read.
    ///
    /// Errors: as [`Gpu::crowd_frame`]; [`crate::Error::Usage`] when two
    /// frames already wait.
    pub fn crowd_frame_readback(&self, crowd: &mut GpuCrowd, time: f64) -> Result<()> {
        if crowd
            .resident
            .as_ref()
            .is_some_and(|r| r.pending.len() >= 2)
        {
            return Err(crate::Error::Usage(
                "two crowd frames already wait to be read: call read_frame first".into(),
            ));
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.encode_frame(crowd, &mut enc, time)?;
        let Some(res) = crowd.resident.as_mut() else {
            return Ok(());
        };
        let slot = match res.pending.front() {
            Some(p) => 1 - p.slot,
            None => 0,
        };
        let bytes = res.instances.bytes();
        self.stage_copies(
            &mut enc,
            &[(&res.instances.buffer, bytes)],
            &mut res.staging[slot],
        )?;
        let index = self.queue.submit([enc.finish()]);
        self.take_error()?;
        let status = super::buffers::start_maps(&res.staging[slot], &[bytes]);
        res.pending.push_back(Pending {
            slot,
            status,
            index,
        });
        Ok(())
    }

    /// Records every agent at `time` into `encoder`, the application's
    /// own, without submitting it: the compute passes that write the
    /// crowd's instance buffer ([`GpuCrowd::instances`]), so that the
    /// application's render pass that reads it can follow in the same
    /// encoder and submission (passes in one encoder run in order). The
    /// resident resources are built on the first call; the frame time goes
    /// in with `queue.write_buffer`, which takes effect at the start of the
    /// next `queue.submit`: record one frame per submission (a second frame
    /// in the same encoder would see the second time). On a device of the
    /// application's ([`Gpu::from_device`]) the encoder is one of that
    /// device's. [`Gpu::crowd_frame`] is this and a submit. The host's
    /// work does not grow with the agents: one buffer write and one
    /// dispatch per pass.
    ///
    /// Errors: as [`Gpu::crowd`].
    pub fn encode_frame(
        &self,
        crowd: &mut GpuCrowd,
        encoder: &mut wgpu::CommandEncoder,
        time: f64,
    ) -> Result<()> {
        crate::crowd::check_frame_time(time)?;
        if crowd.resident.is_none() {
            crowd.resident = Some(self.resident(crowd)?);
        }
        let Some(res) = crowd.resident.as_ref() else {
            return Err(crate::Error::Gpu("no frame resources".into()));
        };
        self.queue.write_buffer(
            &crowd.frame,
            0,
            bytemuck::bytes_of(&crowd.packed_frame(time)),
        );
        self.record_frame(encoder, &res.passes, None)
    }

    /// Records the dispatches of a frame; with `timestamps`, the first
    /// pass's start and the last one's end are written to query 0 and 1 of
    /// the set.
    fn record_frame(
        &self,
        enc: &mut wgpu::CommandEncoder,
        passes: &[FramePass],
        timestamps: Option<&wgpu::QuerySet>,
    ) -> Result<()> {
        let n = passes.len();
        for (i, rp) in passes.iter().enumerate() {
            let ts = timestamps.map(|q| wgpu::ComputePassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: (i == 0).then_some(0),
                end_of_pass_write_index: (i + 1 == n).then_some(1),
            });
            Self::record(enc, self.pipeline(rp.kernel)?, &rp.bind, rp.groups, ts);
        }
        Ok(())
    }

    /// Times [`Gpu::crowd_frame`] at `time`: `repeats` frames, the best
    /// kernel time from timestamps (None without them) and the best wall
    /// time from submit to done.
    ///
    /// Errors: as [`Gpu::crowd_frame`].
    pub fn time_crowd(
        &self,
        crowd: &mut GpuCrowd,
        time: f64,
        repeats: usize,
    ) -> Result<super::GpuTiming> {
        self.crowd_frame(crowd, time)?;
        self.wait()?;
        let Some(res) = crowd.resident.as_ref() else {
            return Err(crate::Error::Gpu("no frame resources".into()));
        };
        self.time_recorded(repeats, |enc, q| self.record_frame(enc, &res.passes, q))
    }

    /// The oldest frame submitted with [`Gpu::crowd_frame_readback`] and not
    /// yet read; when there is none, the last [`Gpu::crowd_frame`], copied
    /// back now: positions as the values, headings as the derivatives, in
    /// agent order. Staging buffers are kept in the crowd (allocated on the
    /// first read, reused after).
    ///
    /// For a crowd uploaded with particles ([`Gpu::upload_crowd_file`]),
    /// also who is alive and their attributes, as
    /// [`crate::crowd::CrowdFile::particles_at`] lays them out (computed on the GPU in
    /// f32: ages to about 1e-7, alive where `0 ≤ time − start < duration`
    /// in f32, which can differ from the f64 rule within about 1e-7 of a
    /// particle's birth or death).
    ///
    /// Errors: [`crate::Error::Gpu`] (also when no frame was computed),
    /// [`crate::Error::HostMemory`].
    pub fn read_frame_particles(
        &self,
        crowd: &mut GpuCrowd,
    ) -> Result<(Samples, Option<Particles>)> {
        let Some(res) = crowd.resident.as_mut() else {
            return Err(crate::Error::Gpu(
                "read_frame before any crowd_frame".into(),
            ));
        };
        let (n, stride) = (res.instances.len, res.instances.stride);
        let lens = [res.instances.bytes()];
        let bytes = if let Some(p) = res.pending.pop_front() {
            self.finish_maps(&res.staging[p.slot], &lens, &p.status, Some(p.index))?
        } else {
            self.read_buffers_with(&[(&res.instances.buffer, lens[0])], &mut res.staging[0])?
        };
        frame_of(crowd, &bytes[0], n, stride)
    }

    /// [`Gpu::read_frame_particles`] without blocking (what a browser
    /// needs): the last frame recorded ([`Gpu::encode_frame`] and its
    /// submit, or [`Gpu::crowd_frame`]), through a staging buffer of its
    /// own; the future resolves once the copy is mapped.
    ///
    /// Errors: as [`Gpu::read_frame_particles`].
    pub async fn read_frame_particles_async(
        &self,
        crowd: &GpuCrowd,
    ) -> Result<(Samples, Option<Particles>)> {
        let Some(res) = crowd.resident.as_ref() else {
            return Err(crate::Error::Gpu(
                "read_frame before any crowd_frame".into(),
            ));
        };
        let (n, stride) = (res.instances.len, res.instances.stride);
        let bytes = self
            .read_buffers_async(&[(&res.instances.buffer, res.instances.bytes())])
            .await?;
        frame_of(crowd, &bytes[0], n, stride)
    }

    /// [`Gpu::read_frame_particles`] without the particles.
    ///
    /// Errors: as [`Gpu::read_frame_particles`].
    pub fn read_frame(&self, crowd: &mut GpuCrowd) -> Result<Samples> {
        self.read_frame_particles(crowd).map(|f| f.0)
    }

    /// Reads an instance buffer back: positions as the values, headings as
    /// the derivatives, in agent order.
    ///
    /// Errors: [`crate::Error::Gpu`], [`crate::Error::HostMemory`].
    pub fn read_instances(&self, instances: &GpuInstances) -> Result<Samples> {
        let bytes = self.read_buffers(&[(&instances.buffer, instances.bytes())])?;
        split_instances(&bytes[0], instances.len, instances.stride)
    }

    /// [`Gpu::read_instances`] without blocking (what a browser needs): the
    /// future resolves once the copy is mapped. Errors: as
    /// [`Gpu::read_instances`].
    pub async fn read_instances_async(&self, instances: &GpuInstances) -> Result<Samples> {
        let bytes = self
            .read_buffers_async(&[(&instances.buffer, instances.bytes())])
            .await?;
        split_instances(&bytes[0], instances.len, instances.stride)
    }

    /// A new instance buffer for `agents` of `stride` vec4s each, or the
    /// error that names the device's limit it would pass.
    fn instance_buffer(&self, agents: usize, stride: usize) -> Result<GpuInstances> {
        let size = 16 * stride as u64;
        let bytes = agents as u64 * size;
        let l = self.device.limits();
        let max = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
        if bytes > max || bytes > self.limits.max_output_bytes {
            return Err(crate::Error::OutOfMemory(format!(
                "a frame of {agents} agents needs {bytes} bytes of instances ({size} an agent); \
                 this device binds at most {max} bytes in one storage buffer and the output \
                 limit is {} (ChunkLimits::max_output_bytes): split the agents into crowds of \
                 at most {} each",
                self.limits.max_output_bytes,
                max.min(self.limits.max_output_bytes) / size
            )));
        }
        let usage =
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC;
        Ok(GpuInstances {
            buffer: self.buffer("crowd instances", bytes.max(size), usage)?,
            len: agents,
            stride,
            attributes: (0..stride as u32)
                .map(|k| wgpu::VertexAttribute {
                    format: wgpu::VertexFormat::Float32x4,
                    offset: 16 * k as u64,
                    shader_location: k,
                })
                .collect(),
            gait: false,
        })
    }

    /// One dispatch per pass of `crowd`, writing into `instances`, and the
    /// parameter buffers their bind groups hold.
    fn frame_passes(
        &self,
        crowd: &GpuCrowd,
        instances: &wgpu::Buffer,
    ) -> Result<(Vec<FramePass>, Vec<wgpu::Buffer>)> {
        let mut passes = vec![];
        let mut params = vec![];
        for p in &crowd.passes {
            let tc = &crowd.tables.chunks[p.table_chunk];
            let chunk = &crowd.batch.chunks[tc.batch_chunk];
            let n = p.indices.len();
            // a dispatch over consecutive agents writes at base + i; one
            // over agents picked out of several table chunks at their slots
            let (base, slots) = match &p.indices {
                ChunkIndices::Range(r) => (r.start as u32, 0),
                ChunkIndices::List(_) => (0, PARAM_SLOTS),
            };
            let pbuf = self.params_buffer(PackedParams {
                count: n as u32,
                first: tc.local_first as u32,
                flags: param_flags(false, crowd.newton) | slots,
                base,
                lanes: tc.len as u32,
                ..Default::default()
            })?;
            let bufs = self.sample_bindings(
                (chunk, tc, &crowd.profiles),
                (&p.agents, Some(&crowd.frame)),
                (instances, None),
            );
            passes.push(FramePass {
                kernel: Kernel::new(crowd.stage(), chunk.rotations),
                bind: self.bind(&self.sample_layout, &pbuf, &bufs),
                groups: workgroups(n, false),
            });
            params.push(pbuf);
        }
        self.take_error()?;
        Ok((passes, params))
    }

    /// The frame resources of `crowd`: its instance buffer and one bind
    /// group per pass.
    fn resident(&self, crowd: &GpuCrowd) -> Result<Resident> {
        let mut instances = self.instance_buffer(crowd.agents, crowd.stride())?;
        instances.gait = crowd.characters;
        let (passes, params) = self.frame_passes(crowd, &instances.buffer)?;
        Ok(Resident {
            instances,
            passes,
            _params: params,
            staging: [vec![], vec![]],
            pending: Default::default(),
        })
    }
}

/// The frame's entry point: with particles or without (whose code it does
/// not carry).
fn crowd_stage(particles: bool) -> Stage {
    if particles {
        Stage::CrowdParticles
    } else {
        Stage::Crowd
    }
}

/// A crowd frame's `n` instances of `stride` vec4s read back: positions
/// and headings, and the particles where `crowd` has them.
fn frame_of(
    crowd: &GpuCrowd,
    bytes: &[u8],
    n: usize,
    stride: usize,
) -> Result<(Samples, Option<Particles>)> {
    let out = split_instances(bytes, n, stride)?;
    let particles = crowd.attributes.as_ref().map(|d| particles_of(bytes, n, d));
    Ok((out, particles))
}

/// Positions and headings out of the bytes of `n` instances of `stride`
/// vec4s (each starting with a [`CrowdInstance`]).
pub(super) fn split_instances(bytes: &[u8], n: usize, stride: usize) -> Result<Samples> {
    let size = 16 * stride;
    let mut values = crate::error::try_vec(n, "crowd positions")?;
    let mut derivs = crate::error::try_vec(n, "crowd headings")?;
    for c in bytes[..n * size].chunks_exact(size) {
        let i: CrowdInstance = bytemuck::pod_read_unaligned(&c[..32]);
        values.push(i.position);
        derivs.push(i.heading);
    }
    Ok(Samples { values, derivs })
}

/// The particles of `n` instances with attributes of `dims` components.
fn particles_of(bytes: &[u8], n: usize, dims: &[usize]) -> Particles {
    let size = 16 * (3 + dims.len());
    let width = dims.iter().sum();
    let mut out = Particles {
        alive: Vec::with_capacity(n),
        values: Vec::with_capacity(n * width),
        width,
    };
    for c in bytes[..n * size].chunks_exact(size) {
        let f: Vec<f32> = bytemuck::pod_collect_to_vec(c);
        out.alive.push(f[9] != 0.0);
        for (j, &d) in dims.iter().enumerate() {
            out.values.extend_from_slice(&f[12 + 4 * j..12 + 4 * j + d]);
        }
    }
    out
}
