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

pub mod layout;
pub mod shaders;

use crate::batch::{Batch, Query, Samples};
use crate::cpu::bezier::CurveBatch;
use crate::error::{Error, Result};
use layout::{GpuCurveQuery, GpuParams, PARAM_DERIVATIVE};
use std::sync::{Arc, Mutex};
use wgpu::util::DeviceExt;

/// Threads per workgroup in every stage (WGSL `WORKGROUP`).
pub const WORKGROUP: u32 = 64;

/// How big one dispatch and one storage binding may get. Defaults come from
/// the device's limits; smaller values force more chunks (the results are
/// identical bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkLimits {
    /// Most queries (outputs) per dispatch.
    pub max_queries: usize,
    /// Most segments per bound segment buffer.
    pub max_segments: usize,
}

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
    fn len(&self) -> usize {
        match self {
            Self::Range(r) => r.len(),
            Self::List(l) => l.len(),
        }
    }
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
            required_features: wgpu::Features::empty(),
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
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inbetween stage"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, false),
                storage_entry(5, false),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("inbetween stage"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = |name: &str, src: String| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let eval = module("eval.wgsl", shaders::eval());
        let bez = module("bezier.wgsl", shaders::bezier());
        let pipeline = |m: &wgpu::ShaderModule, entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let grid = pipeline(&eval, "grid");
        let query = pipeline(&eval, "query");
        let bezier = pipeline(&bez, "curve_points");
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("pipeline creation failed: {e}")));
        }
        let l = device.limits();
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
        let limits = ChunkLimits {
            max_queries: (binding / 16).min(WORKGROUP as usize * 65535 * 1024).max(1),
            max_segments: (binding / std::mem::size_of::<layout::GpuSegment>()).max(1),
        };
        Ok(Self {
            device,
            queue,
            info,
            layout,
            grid,
            query,
            bezier,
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
        };
    }

    fn limits_from_device(&self) -> ChunkLimits {
        let l = self.device.limits();
        let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
        ChunkLimits {
            max_queries: (binding / 16).min(WORKGROUP as usize * 65535 * 1024).max(1),
            max_segments: (binding / std::mem::size_of::<layout::GpuSegment>()).max(1),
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
        let buf = if contents.is_empty() {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        } else {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::OutOfMemory(format!("{label} ({size} bytes): {e}")));
        }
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

    /// Records one dispatch of `pipeline` over `count` invocations.
    #[allow(clippy::too_many_arguments)]
    fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        params: GpuParams,
        b1: &wgpu::Buffer,
        b2: &wgpu::Buffer,
        b3: &wgpu::Buffer,
        values: &wgpu::Buffer,
        derivs: Option<&wgpu::Buffer>,
    ) -> Result<()> {
        let pbuf = self.buffer_init(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        )?;
        let dummy;
        let derivs = match derivs {
            Some(d) => d,
            None => {
                dummy = self.buffer("no derivatives", 16, wgpu::BufferUsages::STORAGE)?;
                &dummy
            }
        };
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: pbuf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: b1.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: b2.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: b3.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: values.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: derivs.as_entire_binding(),
                },
            ],
        });
        let groups = (params.count as usize).div_ceil(WORKGROUP as usize).max(1);
        let x = groups.min(65535);
        let y = groups.div_ceil(x);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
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
                let (values, derivs) = self.out_buffers(count, derivative)?;
                let params = GpuParams {
                    count: count as u32,
                    first: first as u32,
                    samples: samples as u32,
                    flags: if derivative { PARAM_DERIVATIVE } else { 0 },
                };
                self.dispatch(
                    &mut enc,
                    &self.grid,
                    params,
                    &chunk.track_buf,
                    &chunk.segment_buf,
                    &step_buf,
                    &values,
                    derivs.as_ref(),
                )?;
                out.chunks.push(OutputChunk {
                    values,
                    derivs,
                    indices: ChunkIndices::Range(base + first..base + first + count),
                });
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
        let mut out = GpuOutput {
            chunks: vec![],
            len: packed.len(),
            derivative,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        let single = batch.chunks.len() == 1;
        for chunk in &batch.chunks {
            // the queries whose tracks live in this chunk, re-indexed to it
            let (local, order): (Vec<layout::GpuQuery>, Option<Vec<u32>>) = if single {
                (packed.clone(), None)
            } else {
                let mut local = vec![];
                let mut order = vec![];
                for (i, q) in packed.iter().enumerate() {
                    if chunk.tracks.contains(&(q.track as usize)) {
                        local.push(layout::GpuQuery {
                            track: q.track - chunk.tracks.start as u32,
                            ..*q
                        });
                        order.push(i as u32);
                    }
                }
                (local, Some(order))
            };
            let mut first = 0;
            while first < local.len() {
                let count = (local.len() - first).min(self.limits.max_queries);
                let qbuf = self.buffer_init(
                    "queries",
                    bytemuck::cast_slice(&local[first..first + count]),
                    wgpu::BufferUsages::STORAGE,
                )?;
                let (values, derivs) = self.out_buffers(count, derivative)?;
                let params = GpuParams {
                    count: count as u32,
                    first: 0,
                    samples: 0,
                    flags: if derivative { PARAM_DERIVATIVE } else { 0 },
                };
                self.dispatch(
                    &mut enc,
                    &self.query,
                    params,
                    &chunk.track_buf,
                    &chunk.segment_buf,
                    &qbuf,
                    &values,
                    derivs.as_ref(),
                )?;
                let indices = match &order {
                    None => ChunkIndices::Range(first..first + count),
                    Some(o) => ChunkIndices::List(o[first..first + count].to_vec()),
                };
                out.chunks.push(OutputChunk {
                    values,
                    derivs,
                    indices,
                });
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
        queries: &[GpuCurveQuery],
        derivative: bool,
    ) -> Result<GpuOutput> {
        curves.host.check(queries)?;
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
            let (values, derivs) = self.out_buffers(count, derivative)?;
            let params = GpuParams {
                count: count as u32,
                first: 0,
                samples: 0,
                flags: if derivative { PARAM_DERIVATIVE } else { 0 },
            };
            self.dispatch(
                &mut enc,
                &self.bezier,
                params,
                &curves.curves,
                &curves.points,
                &qbuf,
                &values,
                derivs.as_ref(),
            )?;
            out.chunks.push(OutputChunk {
                values,
                derivs,
                indices: ChunkIndices::Range(first..first + count),
            });
            first += count;
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Reads every chunk of `out` back in one submission, in result order.
    ///
    /// Errors: [`Error::Gpu`] (device lost, mapping failed), [`Error::OutOfMemory`].
    pub fn read(&self, out: &GpuOutput) -> Result<Samples> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        let mut staging = vec![];
        for c in &out.chunks {
            let bytes = c.indices.len() as u64 * 16;
            let read = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
            let v = self.buffer("readback", bytes, read)?;
            enc.copy_buffer_to_buffer(&c.values, 0, &v, 0, bytes);
            let d = match &c.derivs {
                Some(src) => {
                    let d = self.buffer("readback", bytes, read)?;
                    enc.copy_buffer_to_buffer(src, 0, &d, 0, bytes);
                    Some(d)
                }
                None => None,
            };
            staging.push((v, d, bytes));
        }
        self.queue.submit([enc.finish()]);
        let status: Arc<Mutex<Vec<String>>> = Arc::default();
        for (v, d, _) in &staging {
            for b in std::iter::once(v).chain(d.iter()) {
                let s = status.clone();
                b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                    if let Err(e) = r
                        && let Ok(mut s) = s.lock()
                    {
                        s.push(e.to_string());
                    }
                });
            }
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
        let mut res = Samples {
            values: vec![[0.0; 4]; out.len],
            derivs: if out.derivative {
                vec![[0.0; 4]; out.len]
            } else {
                vec![]
            },
        };
        for (c, (v, d, bytes)) in out.chunks.iter().zip(&staging) {
            let take = |b: &wgpu::Buffer, dst: &mut Vec<[f32; 4]>| -> Result<()> {
                let view = b
                    .slice(..*bytes)
                    .get_mapped_range()
                    .map_err(|e| Error::Gpu(format!("reading results back: {e}")))?;
                let src: &[[f32; 4]] = bytemuck::cast_slice(&view);
                match &c.indices {
                    ChunkIndices::Range(r) => dst[r.clone()].copy_from_slice(src),
                    ChunkIndices::List(l) => {
                        for (&i, s) in l.iter().zip(src) {
                            dst[i as usize] = *s;
                        }
                    }
                }
                Ok(())
            };
            take(v, &mut res.values)?;
            if let Some(d) = d {
                take(d, &mut res.derivs)?;
            }
        }
        Ok(res)
    }
}
