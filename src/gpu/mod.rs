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
//!
//! Files: `context.rs` (adapter, device, error sink, limits, pipelines),
//! `buffers.rs` (uploads, output buffers, readback), `dispatch.rs` (the
//! chunked dispatch), one file per stage (`eval.rs`, `arclen.rs`,
//! `sample.rs`, `crowd.rs`, each beside its shader and its CPU mirror) and
//! `timing.rs` (timestamps, the copy ceiling).

mod arclen;
mod buffers;
mod characters;
mod context;
pub mod crowd;
mod dispatch;
mod eval;
mod sample;
mod skeleton;
pub use arclen::SERIAL_ENTRIES;
pub use characters::GpuCharacters;
pub use sample::TrackSampler;
pub use skeleton::{GpuPalette, GpuSkeleton, Hierarchy};
pub mod shaders;
mod timing;
pub(crate) mod wait;

pub use crowd::{GpuCrowd, GpuInstances, INSTANCE_ATTRIBUTES, INSTANCE_LAYOUT};

use crate::error::{Error, Result};
use crate::packed::CurveBatch;
use crate::packed::batch::{Batch, Query, Samples};
use crate::packed::layout::{self, PARAM_DERIVATIVE, PackedCurveQuery, PackedParams, param_flags};
use std::sync::{Arc, Mutex};

/// Threads per workgroup in every stage (WGSL `WORKGROUP`).
pub const WORKGROUP: u32 = 64;
/// Consecutive grid samples per invocation with [`Mapping::Runs`] (WGSL `GRID_RUN`).
pub const GRID_RUN: usize = 64;
/// Consecutive grid samples per invocation with [`Mapping::Lanes`] (WGSL `STAGED_RUN`).
pub const STAGED_RUN: usize = 8;

/// How the grid and table kernels map work to invocations. Both walk runs
/// of consecutive samples of one track with the current segment in
/// registers; they differ in how the results reach memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mapping {
    /// Each invocation stores its own run of [`GRID_RUN`] samples, and one
    /// invocation builds each arc-length table: consecutive addresses per
    /// invocation, no workgroup barriers. What CPU-type adapters want.
    Runs,
    /// Runs of [`STAGED_RUN`] samples staged in workgroup memory, then
    /// stored lane after lane (each store instruction writes consecutive
    /// addresses); one workgroup per arc-length table with a prefix sum.
    /// What discrete GPUs want.
    Lanes,
}

/// A compute entry point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stage {
    Grid,
    GridLanes,
    StoreOnly,
    Query,
    Curves,
    Tables,
    TablesSerial,
    Sample,
    Crowd,
    /// A crowd with particles (life and attributes after each instance's
    /// position and heading).
    CrowdParticles,
    /// Joint matrices, one invocation per pose.
    Joints,
    /// Joint matrices: one depth level of the nodes' globals.
    JointsLevel,
    /// Joint matrices: the joints from the nodes' globals.
    JointsOut,
    /// A crowd of characters (each instance's gait after its position and
    /// heading).
    CrowdCharacters,
    /// Characters' skinning matrices from a frame's instances.
    Characters,
}

impl Stage {
    const ALL: [Stage; 15] = [
        Stage::Grid,
        Stage::GridLanes,
        Stage::StoreOnly,
        Stage::Query,
        Stage::Curves,
        Stage::Tables,
        Stage::TablesSerial,
        Stage::Sample,
        Stage::Crowd,
        Stage::CrowdParticles,
        Stage::Joints,
        Stage::JointsLevel,
        Stage::JointsOut,
        Stage::CrowdCharacters,
        Stage::Characters,
    ];

    fn entry(self) -> &'static str {
        match self {
            Stage::Grid => "grid",
            Stage::GridLanes => "grid_staged",
            Stage::StoreOnly => "store_only",
            Stage::Query => "query",
            Stage::Curves => "curve_points",
            Stage::Tables => "build_tables",
            Stage::TablesSerial => "build_tables_serial",
            Stage::Sample => "sample",
            Stage::Crowd => "crowd",
            Stage::CrowdParticles => "crowd_particles",
            Stage::Joints => "joints",
            Stage::JointsLevel => "joints_level",
            Stage::JointsOut => "joints_out",
            Stage::CrowdCharacters => "crowd_characters",
            Stage::Characters => "characters",
        }
    }

    /// The module of [`shaders::all`] that holds the entry point.
    fn module(self) -> &'static str {
        match self {
            Stage::Grid | Stage::GridLanes | Stage::StoreOnly | Stage::Query => "eval.wgsl",
            Stage::Curves => "bezier.wgsl",
            Stage::Tables | Stage::TablesSerial => "arclen.wgsl",
            Stage::Sample | Stage::Crowd | Stage::CrowdParticles | Stage::CrowdCharacters => {
                "sample.wgsl"
            }
            Stage::Joints | Stage::JointsLevel | Stage::JointsOut | Stage::Characters => {
                "skeleton.wgsl"
            }
        }
    }

    /// The bind group layout its pipeline is made with.
    fn bindings(self) -> &'static [(u32, crate::packed::layout::Slot)] {
        match self {
            Stage::Sample
            | Stage::Crowd
            | Stage::CrowdParticles
            | Stage::Joints
            | Stage::JointsLevel
            | Stage::JointsOut
            | Stage::CrowdCharacters
            | Stage::Characters => &crate::packed::layout::SAMPLE_BINDINGS,
            _ => &crate::packed::layout::STAGE_BINDINGS,
        }
    }

    /// Whether the stage evaluates tracks (and so has a rotation-free variant).
    fn has_tracks(self) -> bool {
        !matches!(self, Stage::Curves | Stage::StoreOnly)
    }
}

/// A pipeline: an entry point, with or without the rotation code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Kernel {
    stage: Stage,
    rotations: bool,
}

impl Kernel {
    fn new(stage: Stage, rotations: bool) -> Self {
        Self { stage, rotations }
    }

    fn slot(self) -> usize {
        let i = Stage::ALL
            .iter()
            .position(|&s| s == self.stage)
            .unwrap_or(0);
        2 * i + self.rotations as usize
    }
}

/// The shader modules and pipeline layouts that the pipelines are built from.
struct Modules {
    eval: wgpu::ShaderModule,
    bezier: wgpu::ShaderModule,
    arclen: wgpu::ShaderModule,
    sample: wgpu::ShaderModule,
    skeleton: wgpu::ShaderModule,
    stage_layout: wgpu::PipelineLayout,
    sample_layout: wgpu::PipelineLayout,
}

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
    sample_layout: wgpu::BindGroupLayout,
    modules: Modules,
    /// Built on first use, two per stage (without and with rotations).
    pipelines: [std::sync::OnceLock<wgpu::ComputePipeline>; 2 * Stage::ALL.len()],
    /// Bound where a stage's binding is unused: for read-only and uniform
    /// slots, and for read-write ones.
    placeholders: [wgpu::Buffer; 2],
    mapping: Mapping,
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
    /// Whether any of its tracks is a rotation (the kernels with the
    /// quaternion code run it; the others leave that code out).
    rotations: bool,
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
    entries: Vec<usize>,
    tracks: usize,
}

impl GpuTables {
    /// Entries of each track's table (K + 1), track after track.
    pub fn entries(&self) -> &[usize] {
        &self.entries
    }
}

struct TableChunk {
    /// Which segment chunk of the batch.
    batch_chunk: usize,
    /// First track, relative to that segment chunk.
    local_first: usize,
    /// Tracks, as batch indices.
    tracks: std::ops::Range<usize>,
    /// Entries of its tables together.
    len: usize,
    table: wgpu::Buffer,
    steps: wgpu::Buffer,
}

/// Velocity profiles on the GPU ([`Gpu::upload_profiles`]).
pub struct GpuProfiles {
    /// The profile words (profiles, then their points).
    profiles: wgpu::Buffer,
    count: usize,
}

/// Any-degree Bezier curves uploaded to the GPU.
pub struct GpuCurves {
    curves: wgpu::Buffer,
    points: wgpu::Buffer,
    host: CurveBatch,
}
