//! The GPU evaluator: wgpu context, pipelines built once, chunked dispatch.
//!
//! ```no_run
//! use inbetween::{Batch, Interpolation, Query, Track, gpu::Gpu};
//! let track = Track::from_pairs("x", &[(0.0, 0.0), (1.0, 2.0), (2.0, 1.0)], Interpolation::CatmullRom)?;
//! let batch = Batch::from_tracks([&track])?;
//! let gpu = Gpu::new()?;
//! let tracks = gpu.upload(&batch)?;                  // stays on the GPU
//! let baked = gpu.grid(&tracks, 240, false)?;         // 240 samples per track
//! let samples = gpu.read(&baked)?;                    // one readback
//! let crowd = gpu.queries(&tracks, &[Query { track: 0, t: 0.5 }], true)?;
//! # Ok::<(), inbetween::Error>(())
//! ```

pub mod crowd;
pub mod shaders;

pub use crowd::GpuCrowd;

use crate::error::{Error, Result};
use crate::packed::CurveBatch;
use crate::packed::batch::{Batch, Query, Samples};
use crate::packed::layout::{self, PARAM_DERIVATIVE, PackedCurveQuery, PackedParams};
use std::sync::{Arc, Mutex};

/// Threads per workgroup in every stage (WGSL `WORKGROUP`).
pub const WORKGROUP: u32 = 64;
/// Grid samples per invocation (WGSL `GRID_RUN`).
pub const GRID_RUN: usize = 8;

/// How big one dispatch and one storage binding may get. Defaults come from
/// the device's limits; smaller values force more chunks (the results are
/// identical bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkLimits {
    /// Most queries (outputs) per dispatch.
    pub max_queries: usize,
    /// Most segments per bound segment buffer.
    pub max_segments: usize,
    /// Most bytes of results one call may produce (values and derivatives
    /// together); a larger request is an [`Error::OutOfMemory`] before
    /// anything is allocated. Default 8 GiB.
    pub max_output_bytes: u64,
}

/// The default [`ChunkLimits::max_output_bytes`].
pub const DEFAULT_MAX_OUTPUT: u64 = 8 << 30;

/// A wgpu device and queue with this crate's pipelines built on it.
///
/// `Gpu` is `Send + Sync`; share it across threads by reference or `Arc`.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: Option<wgpu::AdapterInfo>,
    layout: wgpu::BindGroupLayout,
    grid: wgpu::ComputePipeline,
    query: wgpu::ComputePipeline,
    bezier: wgpu::ComputePipeline,
    tables: wgpu::ComputePipeline,
    sample: wgpu::ComputePipeline,
    crowd: wgpu::ComputePipeline,
    sample_layout: wgpu::BindGroupLayout,
    limits: ChunkLimits,
    errors: Arc<Mutex<Vec<String>>>,
}

/// Tracks uploaded to the GPU, one buffer pair per segment chunk. They stay
/// there until dropped, so many frames can be evaluated without re-upload.
pub struct GpuBatch {
    chunks: Vec<TrackChunk>,
    host: Batch,
}

struct TrackChunk {
    tracks: std::ops::Range<usize>,
    track_buf: wgpu::Buffer,
    segment_buf: wgpu::Buffer,
}

/// Results kept on the GPU: one value buffer (and one derivative buffer when
/// asked for) per output chunk, each `vec4<f32>` per query, usable as
/// `STORAGE`, `VERTEX` and `COPY_SRC`.
pub struct GpuOutput {
    /// The chunks, in order.
    pub chunks: Vec<OutputChunk>,
    /// Total number of results.
    pub len: usize,
    /// Whether derivatives were written.
    pub derivative: bool,
}

/// One output chunk.
pub struct OutputChunk {
    /// Values, 16 bytes per result.
    pub values: wgpu::Buffer,
    /// Derivatives, when asked for.
    pub derivs: Option<wgpu::Buffer>,
    /// Which results these are: the positions in the full result list of
    /// this chunk's entries, in order.
    pub indices: ChunkIndices,
}

/// Where an output chunk's results go in the full list.
#[derive(Debug, Clone, PartialEq)]
pub enum ChunkIndices {
    /// `start .. start + len`.
    Range(std::ops::Range<usize>),
    /// An explicit list (queries over tracks in several segment chunks).
    List(Vec<u32>),
}

impl ChunkIndices {
    fn slice(&self, r: std::ops::Range<usize>) -> ChunkIndices {
        match self {
            Self::Range(a) => Self::Range(a.start + r.start..a.start + r.end),
            Self::List(l) => Self::List(l[r].to_vec()),
        }
    }

    /// Whether the chunk holds no results.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of results in the chunk.
    pub fn len(&self) -> usize {
        match self {
            Self::Range(r) => r.len(),
            Self::List(l) => l.len(),
        }
    }
}

/// A GPU timing ([`Gpu::time_grid`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpuTiming {
    /// GPU time between the first dispatch's start and the last one's end,
    /// from timestamp queries; `None` where the adapter has no timestamps.
    pub kernel_s: Option<f64>,
    /// Wall time around submit and wait.
    pub wall_s: f64,
}

/// Arc-length tables kept on the GPU ([`Gpu::build_tables`]).
pub struct GpuTables {
    chunks: Vec<TableChunk>,
    entries: usize,
    tracks: usize,
}

impl GpuTables {
    /// Entries per track (K + 1).
    pub fn entries(&self) -> usize {
        self.entries
    }
}

struct TableChunk {
    /// Which segment chunk of the batch.
    batch_chunk: usize,
    /// First track, relative to that segment chunk.
    local_first: usize,
    /// Tracks, as batch indices.
    tracks: std::ops::Range<usize>,
    table: wgpu::Buffer,
    steps: wgpu::Buffer,
}

/// Velocity profiles on the GPU ([`Gpu::upload_profiles`]).
pub struct GpuProfiles {
    profiles: wgpu::Buffer,
    points: wgpu::Buffer,
    count: usize,
}

/// Any-degree Bezier curves uploaded to the GPU.
pub struct GpuCurves {
    curves: wgpu::Buffer,
    points: wgpu::Buffer,
    host: CurveBatch,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn pick_adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter> {
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    if let Ok(want) = std::env::var("WGPU_ADAPTER_NAME") {
        let want = want.to_lowercase();
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&want))
            .ok_or_else(|| {
                Error::NoAdapter(format!(
                    "WGPU_ADAPTER_NAME={want} matches none of the adapters found: {names:?}"
                ))
            });
    }
    let opts = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::from_env()
            .unwrap_or(wgpu::PowerPreference::HighPerformance),
        ..Default::default()
    };
    match pollster::block_on(instance.request_adapter(&opts)) {
        Ok(a) => Ok(a),
        Err(e) => adapters
            .into_iter()
            .next()
            .ok_or_else(|| Error::NoAdapter(e.to_string())),
    }
}

impl Gpu {
    /// Finds an adapter (honouring `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and
    /// `WGPU_POWER_PREF`), creates a device with the adapter's own limits and
    /// builds the pipelines.
    ///
    /// Errors: [`Error::NoAdapter`] (with how to get lavapipe),
    /// [`Error::Gpu`] when the device cannot be created.
    pub fn new() -> Result<Self> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let instance = wgpu::Instance::new(desc);
        let adapter = pick_adapter(&instance)?;
        let info = adapter.get_info();
        let desc = wgpu::DeviceDescriptor {
            label: Some("inbetween"),
            // timestamps where the adapter has them (kernel-only timings)
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| Error::Gpu(format!("cannot create a device on {}: {e}", info.name)))?;
        Self::build(device, queue, Some(info))
    }

    /// Uses the caller's device and queue (pipelines are built on them).
    pub fn from_device(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Self> {
        Self::build(device.clone(), queue.clone(), None)
    }

    fn build(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: Option<wgpu::AdapterInfo>,
    ) -> Result<Self> {
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        let lost = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if let Ok(mut v) = lost.lock() {
                v.push(format!("device lost ({reason:?}): {msg}"));
            }
        });
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let uniform = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        // eval, bezier, arclen: params, three inputs, two outputs
        let mut entries = vec![uniform];
        entries.extend(
            [(1, true), (2, true), (3, true), (4, false), (5, false)]
                .map(|(b, r)| storage_entry(b, r)),
        );
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inbetween stage"),
            entries: &entries,
        });
        // sample and crowd: the same, then table, queries or agents,
        // profiles, profile points, and the frame time
        entries.extend((6..10).map(|b| storage_entry(b, true)));
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: 10,
            ..uniform
        });
        let sample_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inbetween sample stage"),
            entries: &entries,
        });
        let pipeline_layout = |l: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("inbetween stage"),
                bind_group_layouts: &[Some(l)],
                immediate_size: 0,
            })
        };
        let (pl, spl) = (pipeline_layout(&layout), pipeline_layout(&sample_layout));
        let module = |name: &str, src: String| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let eval = module("eval.wgsl", shaders::eval());
        let bez = module("bezier.wgsl", shaders::bezier());
        let arclen = module("arclen.wgsl", shaders::arclen());
        let samp = module("sample.wgsl", shaders::sample());
        let pipeline = |pl: &wgpu::PipelineLayout, m: &wgpu::ShaderModule, entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(pl),
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let grid = pipeline(&pl, &eval, "grid");
        let query = pipeline(&pl, &eval, "query");
        let bezier = pipeline(&pl, &bez, "curve_points");
        let tables = pipeline(&pl, &arclen, "build_tables");
        let sample = pipeline(&spl, &samp, "sample");
        let crowd = pipeline(&spl, &samp, "crowd");
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("pipeline creation failed: {e}")));
        }
        let l = device.limits();
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
        let limits = ChunkLimits {
            max_queries: (binding / 16).min(WORKGROUP as usize * 65535 * 1024).max(1),
            max_segments: (binding / std::mem::size_of::<layout::PackedSegment>()).max(1),
            max_output_bytes: DEFAULT_MAX_OUTPUT,
        };
        Ok(Self {
            device,
            queue,
            info,
            layout,
            grid,
            query,
            bezier,
            tables,
            sample,
            crowd,
            sample_layout,
            limits,
            errors,
        })
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }
    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }
    /// The adapter's description, when this context found it itself.
    pub fn adapter_info(&self) -> Option<&wgpu::AdapterInfo> {
        self.info.as_ref()
    }
    /// The chunk limits in force.
    pub fn chunk_limits(&self) -> ChunkLimits {
        self.limits
    }
    /// Sets smaller chunk limits (values are clamped to at least 1 and at
    /// most the device's own limits).
    pub fn set_chunk_limits(&mut self, limits: ChunkLimits) {
        let l = self.limits_from_device();
        self.limits = ChunkLimits {
            max_queries: limits.max_queries.clamp(1, l.max_queries),
            max_segments: limits.max_segments.clamp(1, l.max_segments),
            max_output_bytes: limits.max_output_bytes,
        };
    }

    fn limits_from_device(&self) -> ChunkLimits {
        let l = self.device.limits();
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
        ChunkLimits {
            max_queries: (binding / 16).min(WORKGROUP as usize * 65535 * 1024).max(1),
            max_segments: (binding / std::mem::size_of::<layout::PackedSegment>()).max(1),
            max_output_bytes: DEFAULT_MAX_OUTPUT,
        }
    }

    fn take_error(&self) -> Result<()> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| Error::Gpu("error sink poisoned".into()))?;
        if v.is_empty() {
            return Ok(());
        }
        let msg = v.join("; ");
        v.clear();
        Err(Error::Gpu(msg))
    }

    /// Creates a buffer with contents, reporting out-of-memory as an error.
    fn buffer_init(
        &self,
        label: &str,
        contents: &[u8],
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer> {
        let size = if contents.is_empty() {
            256
        } else {
            contents.len() as u64
        };
        self.check_size(label, size)?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        // not create_buffer_init: mapping at creation panics inside wgpu
        // when the device is lost; a queued write reports through the
        // error sink instead
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::OutOfMemory(format!("{label} ({size} bytes): {e}")));
        }
        if !contents.is_empty() {
            let aligned = contents
                .len()
                .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT as usize);
            if aligned == contents.len() {
                self.queue.write_buffer(&buf, 0, contents);
            } else {
                let mut padded = contents.to_vec();
                padded.resize(aligned, 0);
                self.queue.write_buffer(&buf, 0, &padded);
            }
        }
        self.take_error()?;
        Ok(buf)
    }

    fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> Result<wgpu::Buffer> {
        let size = size.max(16);
        self.check_size(label, size)?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::OutOfMemory(format!("{label} ({size} bytes): {e}")));
        }
        Ok(buf)
    }

    fn check_size(&self, label: &str, size: u64) -> Result<()> {
        let max = self.device.limits().max_buffer_size;
        if size > max {
            return Err(Error::OutOfMemory(format!(
                "{label}: {size} bytes is over the device's largest buffer ({max} bytes)"
            )));
        }
        Ok(())
    }

    /// Uploads a packed batch (split into segment chunks as the limits require).
    ///
    /// Errors: [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn upload(&self, batch: &Batch) -> Result<GpuBatch> {
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let mut chunks = vec![];
        for range in batch.segment_chunks(self.limits.max_segments) {
            let (tracks, segs) = batch.chunk(range.clone());
            chunks.push(TrackChunk {
                tracks: range,
                track_buf: self.buffer_init("tracks", bytemuck::cast_slice(&tracks), storage)?,
                segment_buf: self.buffer_init("segments", bytemuck::cast_slice(segs), storage)?,
            });
        }
        self.take_error()?;
        Ok(GpuBatch {
            chunks,
            host: batch.clone(),
        })
    }

    /// Uploads any-degree Bezier curves.
    pub fn upload_curves(&self, curves: &CurveBatch) -> Result<GpuCurves> {
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        Ok(GpuCurves {
            curves: self.buffer_init("curves", bytemuck::cast_slice(&curves.curves), storage)?,
            points: self.buffer_init("points", bytemuck::cast_slice(&curves.points), storage)?,
            host: curves.clone(),
        })
    }

    fn out_buffers(
        &self,
        n: usize,
        derivative: bool,
    ) -> Result<(wgpu::Buffer, Option<wgpu::Buffer>)> {
        let usage =
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::VERTEX;
        let values = self.buffer("values", n as u64 * 16, usage)?;
        let derivs = if derivative {
            Some(self.buffer("derivatives", n as u64 * 16, usage)?)
        } else {
            None
        };
        Ok((values, derivs))
    }

    /// One dispatch that writes `count` results: its output buffers, its
    /// parameters, the three input buffers bound before the outputs, and
    /// the record of where its results go.
    #[allow(clippy::too_many_arguments)]
    fn dispatch_results(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        inputs: [&wgpu::Buffer; 3],
        (count, first, samples): (usize, usize, usize),
        derivative: bool,
        threads: usize,
        indices: ChunkIndices,
    ) -> Result<OutputChunk> {
        let (values, derivs) = self.out_buffers(count, derivative)?;
        let params = PackedParams {
            count: count as u32,
            first: first as u32,
            samples: samples as u32,
            flags: if derivative { PARAM_DERIVATIVE } else { 0 },
        };
        let bufs = [
            Some(inputs[0]),
            Some(inputs[1]),
            Some(inputs[2]),
            Some(&values),
            derivs.as_ref(),
        ];
        self.dispatch(
            enc,
            pipeline,
            &self.layout,
            params,
            &bufs,
            threads,
            false,
            None,
        )?;
        Ok(OutputChunk {
            values,
            derivs,
            indices,
        })
    }

    /// Refuses a call whose results would exceed `max_output_bytes`.
    fn check_output(&self, results: usize, derivative: bool) -> Result<()> {
        let bytes = results as u64 * 16 * if derivative { 2 } else { 1 };
        if bytes > self.limits.max_output_bytes {
            return Err(Error::OutOfMemory(format!(
                "{results} results need {bytes} bytes, over the limit of {} (ChunkLimits::max_output_bytes)",
                self.limits.max_output_bytes
            )));
        }
        Ok(())
    }

    /// Records one dispatch of `pipeline`: binding 0 is `params`, bindings
    /// 1.. are `buffers` in order; `None` binds a small placeholder (a
    /// binding the entry point does not use, or derivatives not asked for).
    /// `invocations` threads of [`WORKGROUP`], or with `per_workgroup`, that
    /// many workgroups (one per item).
    #[allow(clippy::too_many_arguments)]
    fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        layout: &wgpu::BindGroupLayout,
        params: PackedParams,
        buffers: &[Option<&wgpu::Buffer>],
        items: usize,
        per_workgroup: bool,
        timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<()> {
        let pbuf = self.buffer_init(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        )?;
        let placeholder = self.buffer(
            "unused",
            256,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM,
        )?;
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: pbuf.as_entire_binding(),
        }];
        for (k, b) in buffers.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: k as u32 + 1,
                resource: b.unwrap_or(&placeholder).as_entire_binding(),
            });
        }
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout,
            entries: &entries,
        });
        let groups = if per_workgroup {
            items.max(1)
        } else {
            items.div_ceil(WORKGROUP as usize).max(1)
        };
        let x = groups.min(65535);
        let y = groups.div_ceil(x);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: timestamps,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(x as u32, y as u32, 1);
        Ok(())
    }

    fn submit(&self, enc: wgpu::CommandEncoder) -> Result<()> {
        self.queue.submit([enc.finish()]);
        self.take_error()
    }

    /// Every track of `batch` at `samples` evenly spaced times over its keys
    /// ([`Batch::grid_time`]; the last sample is exactly the last key),
    /// track-major (result `j * samples + k`). Results stay on the GPU.
    /// An empty batch or `samples == 0` gives an empty output.
    ///
    /// Errors: [`Error::TooManySamples`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn grid(&self, batch: &GpuBatch, samples: usize, derivative: bool) -> Result<GpuOutput> {
        let steps = batch.host.grid_steps(samples)?;
        self.check_output(batch.host.len() * samples, derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: batch.host.len() * samples,
            derivative,
        };
        if samples == 0 {
            return Ok(out);
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        for chunk in &batch.chunks {
            let step_buf = self.buffer_init(
                "grid steps",
                bytemuck::cast_slice(&steps[chunk.tracks.clone()]),
                wgpu::BufferUsages::STORAGE,
            )?;
            let total = chunk.tracks.len() * samples;
            let base = chunk.tracks.start * samples;
            let mut first = 0;
            while first < total {
                let count = (total - first).min(self.limits.max_queries);
                out.chunks.push(self.dispatch_results(
                    &mut enc,
                    &self.grid,
                    [&chunk.track_buf, &chunk.segment_buf, &step_buf],
                    (count, first, samples),
                    derivative,
                    grid_threads(count),
                    ChunkIndices::Range(base + first..base + first + count),
                )?);
                first += count;
            }
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Each query's track at its own time (a crowd where every agent is at
    /// its own point), in query order. Results stay on the GPU.
    ///
    /// Errors: those of [`Batch::pack_queries`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn queries(
        &self,
        batch: &GpuBatch,
        queries: &[Query],
        derivative: bool,
    ) -> Result<GpuOutput> {
        let packed = batch.host.pack_queries(queries)?;
        self.check_output(packed.len(), derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: packed.len(),
            derivative,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        let groups: Vec<std::ops::Range<usize>> =
            batch.chunks.iter().map(|c| c.tracks.clone()).collect();
        let parts = partition(
            &groups,
            packed,
            |q: &mut layout::PackedQuery, base| q.track -= base as u32,
            |q| q.track as usize,
        );
        for (g, local, order) in parts {
            let chunk = &batch.chunks[g];
            let mut first = 0;
            while first < local.len() {
                let count = (local.len() - first).min(self.limits.max_queries);
                let qbuf = self.buffer_init(
                    "queries",
                    bytemuck::cast_slice(&local[first..first + count]),
                    wgpu::BufferUsages::STORAGE,
                )?;
                out.chunks.push(self.dispatch_results(
                    &mut enc,
                    &self.query,
                    [&chunk.track_buf, &chunk.segment_buf, &qbuf],
                    (count, 0, 0),
                    derivative,
                    count,
                    order.slice(first..first + count),
                )?);
                first += count;
            }
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Any-degree Bezier curves at `(curve, u)` queries by de Casteljau;
    /// derivatives are d/du. Results stay on the GPU.
    ///
    /// Errors: [`Error::BadQuery`], [`Error::NonFiniteQuery`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn curve_points(
        &self,
        curves: &GpuCurves,
        queries: &[PackedCurveQuery],
        derivative: bool,
    ) -> Result<GpuOutput> {
        curves.host.check(queries)?;
        self.check_output(queries.len(), derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: queries.len(),
            derivative,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        let mut first = 0;
        while first < queries.len() {
            let count = (queries.len() - first).min(self.limits.max_queries);
            let qbuf = self.buffer_init(
                "curve queries",
                bytemuck::cast_slice(&queries[first..first + count]),
                wgpu::BufferUsages::STORAGE,
            )?;
            out.chunks.push(self.dispatch_results(
                &mut enc,
                &self.bezier,
                [&curves.curves, &curves.points, &qbuf],
                (count, 0, 0),
                derivative,
                count,
                ChunkIndices::Range(first..first + count),
            )?);
            first += count;
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Arc-length tables of `k + 1` entries (k ≥ 1) for every track, by
    /// uniform finite differencing at the grid times of `k + 1` samples, one
    /// workgroup per track (`shaders/arclen.wgsl`). They stay on the GPU for
    /// [`Gpu::sample`]; [`Gpu::read_tables`] reads them back.
    ///
    /// Errors: [`Error::TooManySamples`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn build_tables(&self, batch: &GpuBatch, k: usize) -> Result<GpuTables> {
        let entries = k.max(1) + 1;
        let steps = batch.host.grid_steps(entries)?;
        let per_chunk = (self.limits.max_queries / entries).max(1);
        let mut tables = GpuTables {
            chunks: vec![],
            entries,
            tracks: batch.host.len(),
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (ci, chunk) in batch.chunks.iter().enumerate() {
            let step_buf = self.buffer_init(
                "table steps",
                bytemuck::cast_slice(&steps[chunk.tracks.clone()]),
                wgpu::BufferUsages::STORAGE,
            )?;
            let mut first = 0;
            while first < chunk.tracks.len() {
                let count = (chunk.tracks.len() - first).min(per_chunk);
                let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
                let table =
                    self.buffer("arc-length tables", (count * entries * 4) as u64, usage)?;
                let params = PackedParams {
                    count: count as u32,
                    first: first as u32,
                    samples: entries as u32,
                    flags: 0,
                };
                let bufs = [
                    Some(&chunk.track_buf),
                    Some(&chunk.segment_buf),
                    Some(&step_buf),
                    Some(&table),
                    None,
                ];
                self.dispatch(
                    &mut enc,
                    &self.tables,
                    &self.layout,
                    params,
                    &bufs,
                    count,
                    true,
                    None,
                )?;
                let start = chunk.tracks.start + first;
                tables.chunks.push(TableChunk {
                    batch_chunk: ci,
                    local_first: first,
                    tracks: start..start + count,
                    table,
                    steps: step_buf.clone(),
                });
                first += count;
            }
        }
        self.submit(enc)?;
        Ok(tables)
    }

    /// Reads tables back: `k + 1` cumulative lengths per track, track after track.
    pub fn read_tables(&self, tables: &GpuTables) -> Result<Vec<f32>> {
        let bufs: Vec<(&wgpu::Buffer, u64)> = tables
            .chunks
            .iter()
            .map(|c| (&c.table, (c.tracks.len() * tables.entries * 4) as u64))
            .collect();
        let bytes = self.read_buffers(&bufs)?;
        Ok(bytes
            .iter()
            .flat_map(|b| bytemuck::cast_slice::<u8, f32>(b).iter().copied())
            .collect())
    }

    /// Uploads velocity profiles. Errors: [`Error::BadProfile`].
    pub fn upload_profiles(&self, profiles: &[crate::velocity::Profile]) -> Result<GpuProfiles> {
        let (p, pts) = crate::packed::pack_profiles(profiles)?;
        let storage = wgpu::BufferUsages::STORAGE;
        Ok(GpuProfiles {
            profiles: self.buffer_init("profiles", bytemuck::cast_slice(&p), storage)?,
            points: self.buffer_init("profile points", bytemuck::cast_slice(&pts), storage)?,
            count: p.len(),
        })
    }

    /// Constant-speed or eased motion for `(track, profile, τ)` queries in
    /// one dispatch per chunk (`shaders/sample.wgsl`): s = σ(τ), T(s) from
    /// the track's table (binary search, linear interpolation, then `newton`
    /// Newton steps on the true curve, at most 255), and the position; with
    /// `velocity`, also the velocity per unit of τ (unit tangent × L σ'(τ)).
    ///
    /// Errors: [`Error::BadQuery`] (track or profile out of range),
    /// [`Error::NonFiniteQuery`] (τ), [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn sample(
        &self,
        batch: &GpuBatch,
        tables: &GpuTables,
        profiles: &GpuProfiles,
        queries: &[layout::PackedSampleQuery],
        newton: u32,
        velocity: bool,
    ) -> Result<GpuOutput> {
        crate::packed::check_sample_queries(queries, tables.tracks, profiles.count)?;
        self.check_output(queries.len(), velocity)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: queries.len(),
            derivative: velocity,
        };
        let groups: Vec<std::ops::Range<usize>> =
            tables.chunks.iter().map(|c| c.tracks.clone()).collect();
        let mut enc = self.device.create_command_encoder(&Default::default());
        let parts = partition(&groups, queries.to_vec(), |_, _| {}, |q| q.track as usize);
        for (g, mut local, order) in parts {
            let tc = &tables.chunks[g];
            let chunk = &batch.chunks[tc.batch_chunk];
            // track indices relative to the segment chunk
            for q in local.iter_mut() {
                q.track -= chunk.tracks.start as u32;
            }
            let mut first = 0;
            while first < local.len() {
                let count = (local.len() - first).min(self.limits.max_queries);
                let qbuf = self.buffer_init(
                    "sample queries",
                    bytemuck::cast_slice(&local[first..first + count]),
                    wgpu::BufferUsages::STORAGE,
                )?;
                let (values, derivs) = self.out_buffers(count, velocity)?;
                let params = PackedParams {
                    count: count as u32,
                    first: tc.local_first as u32,
                    samples: tables.entries as u32,
                    flags: (if velocity { PARAM_DERIVATIVE } else { 0 }) | (newton.min(255) << 8),
                };
                let bufs = [
                    Some(&chunk.track_buf),
                    Some(&chunk.segment_buf),
                    Some(&tc.steps),
                    Some(&values),
                    derivs.as_ref(),
                    Some(&tc.table),
                    Some(&qbuf),
                    Some(&profiles.profiles),
                    Some(&profiles.points),
                    None,
                ];
                self.dispatch(
                    &mut enc,
                    &self.sample,
                    &self.sample_layout,
                    params,
                    &bufs,
                    count,
                    false,
                    None,
                )?;
                out.chunks.push(OutputChunk {
                    values,
                    derivs,
                    indices: order.slice(first..first + count),
                });
                first += count;
            }
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Times the grid stage: `repeats` runs of every dispatch of
    /// [`Gpu::grid`] into buffers allocated once. `kernel_s` is the GPU time
    /// of the best run from timestamp queries (None where the adapter has
    /// none); `wall_s` the best wall time around submit and wait.
    pub fn time_grid(&self, batch: &GpuBatch, samples: usize, repeats: usize) -> Result<GpuTiming> {
        let steps = batch.host.grid_steps(samples)?;
        let mut jobs = vec![];
        for chunk in &batch.chunks {
            let step_buf = self.buffer_init(
                "grid steps",
                bytemuck::cast_slice(&steps[chunk.tracks.clone()]),
                wgpu::BufferUsages::STORAGE,
            )?;
            let total = chunk.tracks.len() * samples;
            let mut first = 0;
            while first < total {
                let count = (total - first).min(self.limits.max_queries);
                let (values, _) = self.out_buffers(count, false)?;
                jobs.push((chunk, step_buf.clone(), values, first, count));
                first += count;
            }
        }
        let stamps = self
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY);
        let qs = stamps.then(|| {
            self.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("grid timing"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            })
        });
        let resolve = self.buffer(
            "timestamps",
            16,
            wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        )?;
        let (mut best_kernel, mut best_wall) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeats.max(1) {
            let mut enc = self.device.create_command_encoder(&Default::default());
            for (i, (chunk, step_buf, values, first, count)) in jobs.iter().enumerate() {
                let params = PackedParams {
                    count: *count as u32,
                    first: *first as u32,
                    samples: samples as u32,
                    flags: 0,
                };
                let ts = qs.as_ref().map(|q| wgpu::ComputePassTimestampWrites {
                    query_set: q,
                    beginning_of_pass_write_index: (i == 0).then_some(0),
                    end_of_pass_write_index: (i + 1 == jobs.len()).then_some(1),
                });
                let bufs = [
                    Some(&chunk.track_buf),
                    Some(&chunk.segment_buf),
                    Some(step_buf),
                    Some(values),
                    None,
                ];
                self.dispatch(
                    &mut enc,
                    &self.grid,
                    &self.layout,
                    params,
                    &bufs,
                    grid_threads(*count),
                    false,
                    ts,
                )?;
            }
            if let Some(q) = &qs {
                enc.resolve_query_set(q, 0..2, &resolve, 0);
            }
            let t = std::time::Instant::now();
            self.queue.submit([enc.finish()]);
            self.device
                .poll(wgpu::PollType::Wait {
                    submission_index: None,
                    timeout: None,
                })
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
            best_wall = best_wall.min(t.elapsed().as_secs_f64());
            self.take_error()?;
            if qs.is_some() {
                let bytes = self.read_buffers(&[(&resolve, 16)])?;
                let ticks: &[u64] = bytemuck::cast_slice(&bytes[0]);
                let ns = ticks[1].saturating_sub(ticks[0]) as f64
                    * self.queue.get_timestamp_period() as f64;
                best_kernel = best_kernel.min(ns * 1e-9);
            }
        }
        Ok(GpuTiming {
            kernel_s: qs.is_some().then_some(best_kernel),
            wall_s: best_wall,
        })
    }

    /// The device's copy bandwidth: a buffer-to-buffer copy of `bytes`
    /// (read and written once each), best wall time around submit and wait
    /// of `repeats`; returns bytes copied per second.
    pub fn copy_bandwidth(&self, bytes: u64, repeats: usize) -> Result<f64> {
        let bytes = bytes.min(self.device.limits().max_buffer_size) & !255;
        let src = self.buffer("copy source", bytes, wgpu::BufferUsages::COPY_SRC)?;
        let dst = self.buffer("copy target", bytes, wgpu::BufferUsages::COPY_DST)?;
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.copy_buffer_to_buffer(&src, 0, &dst, 0, bytes);
            let t = std::time::Instant::now();
            self.queue.submit([enc.finish()]);
            self.device
                .poll(wgpu::PollType::Wait {
                    submission_index: None,
                    timeout: None,
                })
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        self.take_error()?;
        Ok(bytes as f64 / best)
    }

    /// Copies buffers to mappable ones in one submission, waits, and returns
    /// their first `len` bytes each.
    fn read_buffers(&self, bufs: &[(&wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        let mut staging = vec![];
        for &(src, len) in bufs {
            let dst = self.buffer(
                "readback",
                len,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            )?;
            if len > 0 {
                enc.copy_buffer_to_buffer(src, 0, &dst, 0, len);
            }
            staging.push((dst, len));
        }
        self.queue.submit([enc.finish()]);
        let status: Arc<Mutex<Vec<String>>> = Arc::default();
        for (b, _) in &staging {
            let s = status.clone();
            b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                if let Err(e) = r
                    && let Ok(mut s) = s.lock()
                {
                    s.push(e.to_string());
                }
            });
        }
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        self.take_error()?;
        if let Some(e) = status.lock().ok().and_then(|s| s.first().cloned()) {
            return Err(Error::Gpu(format!("reading results back: {e}")));
        }
        staging
            .iter()
            .map(|(b, len)| {
                if *len == 0 {
                    return Ok(vec![]);
                }
                let view = b
                    .slice(..*len)
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading results back: {e}")))?;
                Ok(view.to_vec())
            })
            .collect()
    }

    /// Reads every chunk of `out` back in one submission, in result order.
    ///
    /// Errors: [`Error::Gpu`] (device lost, mapping failed), [`Error::OutOfMemory`],
    /// [`Error::HostMemory`] when the host cannot hold the results.
    pub fn read(&self, out: &GpuOutput) -> Result<Samples> {
        let mut bufs = vec![];
        for c in &out.chunks {
            let len = c.indices.len() as u64 * 16;
            bufs.push((&c.values, len));
            if let Some(d) = &c.derivs {
                bufs.push((d, len));
            }
        }
        let bytes = self.read_buffers(&bufs)?;
        let zeros = |what: &str| -> Result<Vec<[f32; 4]>> {
            let mut v = crate::error::try_vec(out.len, what)?;
            v.resize(out.len, [0.0; 4]);
            Ok(v)
        };
        let mut res = Samples {
            values: zeros("GPU results read back")?,
            derivs: if out.derivative {
                zeros("GPU derivatives read back")?
            } else {
                vec![]
            },
        };
        let mut it = bytes.iter();
        for c in &out.chunks {
            let place = |dst: &mut Vec<[f32; 4]>, src: &[u8]| {
                let src: &[[f32; 4]] = bytemuck::cast_slice(src);
                match &c.indices {
                    ChunkIndices::Range(r) => dst[r.clone()].copy_from_slice(src),
                    ChunkIndices::List(l) => {
                        for (&i, s) in l.iter().zip(src) {
                            dst[i as usize] = *s;
                        }
                    }
                }
            };
            if let Some(v) = it.next() {
                place(&mut res.values, v);
            }
            if c.derivs.is_some()
                && let Some(d) = it.next()
            {
                place(&mut res.derivs, d);
            }
        }
        Ok(res)
    }
}

/// Invocations for `count` grid samples: whole workgroups of
/// [`WORKGROUP`] threads, each thread taking [`GRID_RUN`] samples.
fn grid_threads(count: usize) -> usize {
    count.div_ceil(WORKGROUP as usize * GRID_RUN) * WORKGROUP as usize
}

/// Splits queries by the track group (a range of track indices) that holds
/// each one's track: for each group that has queries, its index, its queries
/// (rebased by `rebase(query, group start)`) and where they go in the full list.
fn partition<T>(
    groups: &[std::ops::Range<usize>],
    queries: Vec<T>,
    rebase: impl Fn(&mut T, usize),
    track: impl Fn(&T) -> usize,
) -> Vec<(usize, Vec<T>, ChunkIndices)> {
    if groups.len() == 1 {
        let n = queries.len();
        return vec![(0, queries, ChunkIndices::Range(0..n))];
    }
    let mut parts: Vec<(Vec<T>, Vec<u32>)> = groups.iter().map(|_| (vec![], vec![])).collect();
    for (i, mut q) in queries.into_iter().enumerate() {
        let t = track(&q);
        let g = groups.partition_point(|r| r.end <= t).min(groups.len() - 1);
        rebase(&mut q, groups[g].start);
        parts[g].0.push(q);
        parts[g].1.push(i as u32);
    }
    parts
        .into_iter()
        .enumerate()
        .filter(|(_, (q, _))| !q.is_empty())
        .map(|(g, (q, o))| (g, q, ChunkIndices::List(o)))
        .collect()
}
