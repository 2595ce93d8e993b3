//! The structs that cross to the GPU, `#[repr(C)]` twins of the WGSL structs
//! in `shaders/shared/types.wgsl` and `shaders/bezier.wgsl` (the test
//! `tests/layout.rs` checks every size and offset against naga's layout).
//!
//! | struct | WGSL | size | align |
//! |---|---|---|---|
//! | [`PackedSegment`] | `Segment` | 96 | 16 |
//! | [`PackedTrack`] | `Track` | 96 | 16 |
//! | [`PackedQuery`] | `Query` | 16 | 4 |
//! | [`PackedParams`] | `Params` | 32 | 4 |
//! | [`PackedCurve`] | `Curve` | 16 | 4 |
//! | [`PackedCurveQuery`] | `CurveQuery` | 8 | 4 |
//! | [`PackedProfile`] | `Profile` | 32 | 4 |
//! | [`PackedSampleQuery`] | `SampleQuery` | 16 | 4 |
//! | [`PackedAgent`] | `Agent` | 56 | 4 |
//! | [`PackedFrame`] | `Frame` (uniform) | 48 | 16 |
//! | [`PackedGrid`] | `Grid` | 16 | 4 |
//! | [`CrowdInstance`] | two `vec4<f32>` (the crowd frame's output) | 32 | 4 |
//!
//! Values travel as `[f32; 4]` (WGSL `vec4<f32>`, 16-byte aligned); no
//! `glam::Vec3` ever crosses (WGSL `vec3<f32>` is 16-byte aligned, glam's is not).

use bytemuck::{Pod, Zeroable};

/// WGSL `Track.extrapolation`: hold the end values.
pub const EXTRAP_CLAMP: u32 = 0;
/// WGSL `Track.extrapolation`: continue along the end slopes.
pub const EXTRAP_LINEAR: u32 = 1;
/// WGSL `Track.flags`: a step track (jumps to `end_value` at the last key).
pub const TRACK_STEP: u32 = 1;
/// WGSL `Track.flags`: the rotation kind sits in bits `ROT_SHIFT..ROT_SHIFT+3`
/// (0: not a rotation track).
pub const ROT_SHIFT: u32 = 1;
/// Mask of the rotation kind after shifting.
pub const ROT_MASK: u32 = 7;
/// Rotation kind: slerp from `x0` to `x3`.
pub const ROT_SLERP: u32 = 1;
/// Rotation kind: normalised lerp from `x0` to `x3` (also step rotations,
/// whose four controls are equal).
pub const ROT_NLERP: u32 = 2;
/// Rotation kind: squad of `x0`, `x3` with intermediates `x1`, `x2`.
pub const ROT_SQUAD: u32 = 3;
/// Rotation kind: the Bezier cubic of the components, normalised (glTF
/// CUBICSPLINE).
pub const ROT_CUBIC: u32 = 4;
/// WGSL `Query.flags`: a ping-pong backward leg (derivative negated).
pub const QUERY_REVERSED: u32 = 1;
/// WGSL `Params.flags`: write derivatives too.
pub const PARAM_DERIVATIVE: u32 = 1;
/// WGSL `Params.flags`, crowd frames: each agent writes the instance of its
/// own [`PackedAgent::slot`] (a dispatch over agents that are not
/// consecutive: the crowd's paths span several table chunks); without it
/// agent `i` of the dispatch writes instance `base + i`, a store the
/// compiler sees is contiguous.
pub const PARAM_SLOTS: u32 = 2;
/// `PackedParams::flags`: the sample and crowd stages' Newton steps sit at
/// this bit ...
pub const PARAM_NEWTON_SHIFT: u32 = 8;
/// ... masked by this (at most 255 steps).
pub const PARAM_NEWTON_MASK: u32 = 255;

/// The flags of a dispatch: derivatives or not, and Newton steps (clamped
/// to [`PARAM_NEWTON_MASK`]).
pub fn param_flags(derivative: bool, newton: u32) -> u32 {
    (if derivative { PARAM_DERIVATIVE } else { 0 })
        | (newton.min(PARAM_NEWTON_MASK) << PARAM_NEWTON_SHIFT)
}

/// One cubic segment as Bezier control points; `t_hi + t_lo` is its start
/// relative to the track's first key (a two-float).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedSegment {
    /// Control point x0 (= the key value).
    pub x0: [f32; 4],
    /// Control point x1.
    pub x1: [f32; 4],
    /// Control point x2.
    pub x2: [f32; 4],
    /// Control point x3 (= the next key value).
    pub x3: [f32; 4],
    /// Start time after the first key, high part.
    pub t_hi: f32,
    /// Start time after the first key, low part.
    pub t_lo: f32,
    /// 1 / duration.
    pub inv_dt: f32,
    /// Duration.
    pub dt: f32,
    /// Where the arc-length pieces split the segment: the local parameters
    /// `u` of its slow points ([`crate::segment::CubicSegment::slow_points`]),
    /// increasing, the unused ones [`NO_SLOW_POINT`] (the last two always).
    pub slow: [f32; 4],
}

/// [`PackedSegment::slow`]'s mark for no slow point: beyond the segment.
pub const NO_SLOW_POINT: f32 = 2.0;

/// One track's header.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedTrack {
    /// Value at the first key.
    pub start_value: [f32; 4],
    /// d/dt at the first key (linear extrapolation).
    pub start_slope: [f32; 4],
    /// Value at the last key.
    pub end_value: [f32; 4],
    /// d/dt at the last key from the left (linear extrapolation).
    pub end_slope: [f32; 4],
    /// Index of its first segment in the chunk's segment buffer.
    pub first_segment: u32,
    /// Number of segments (0 for a single key).
    pub segment_count: u32,
    /// [`EXTRAP_CLAMP`] or [`EXTRAP_LINEAR`] (cycle and ping-pong are wrapped on the host).
    pub extrapolation: u32,
    /// [`TRACK_STEP`] or 0.
    pub flags: u32,
    /// `t_n − t_0`, high part.
    pub duration_hi: f32,
    /// `t_n − t_0`, low part.
    pub duration_lo: f32,
    /// `t_0`, the first key's time, high part (for times that are not
    /// relative to it: a crowd particle's age).
    pub t0_hi: f32,
    /// `t_0`, low part.
    pub t0_lo: f32,
}

/// One (track, time) query.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedQuery {
    /// Track index within the chunk.
    pub track: u32,
    /// [`QUERY_REVERSED`] or 0.
    pub flags: u32,
    /// Time after the track's first key (wrapped), high part.
    pub t_hi: f32,
    /// Low part.
    pub t_lo: f32,
}

/// Per-dispatch parameters (a uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
pub struct PackedParams {
    /// Invocations that do work.
    pub count: u32,
    /// First query of this dispatch within its chunk.
    pub first: u32,
    /// Grid samples per track.
    pub samples: u32,
    /// [`param_flags`]: [`PARAM_DERIVATIVE`], and Newton steps above
    /// [`PARAM_NEWTON_SHIFT`]; [`PARAM_SLOTS`].
    pub flags: u32,
    /// Crowd frames: the instance this dispatch's first agent writes (agent
    /// `i` of the dispatch writes instance `base + i`), unless
    /// [`PARAM_SLOTS`].
    pub base: u32,
    /// Crowd frames: where the lanes' turning starts in the tables binding
    /// (its `f32` index, after the chunk's tables: [`SAMPLE_BINDINGS`]).
    pub lanes: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

impl PackedParams {
    /// The parameters of a dispatch over `count` listed queries (no grid),
    /// derivatives when `derivative`.
    pub fn list(count: usize, derivative: bool) -> Self {
        Self {
            count: count as u32,
            first: 0,
            samples: 0,
            flags: param_flags(derivative, 0),
            ..Default::default()
        }
    }
}

/// One any-degree Bezier curve's place in the point buffer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedCurve {
    /// Index of its first control point.
    pub first_point: u32,
    /// Number of control points (degree + 1).
    pub point_count: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
}

/// One (curve, u) query.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedCurveQuery {
    /// Curve index.
    pub curve: u32,
    /// Curve parameter.
    pub u: f32,
}

/// WGSL `Profile.kind`: σ(τ) = τ.
pub const PROFILE_CONSTANT: u32 = 0;
/// WGSL `Profile.kind`: the lecture's ease-in/ease-out sine.
pub const PROFILE_SINE: u32 = 1;
/// WGSL `Profile.kind`: accelerate, cruise, decelerate.
pub const PROFILE_EASE: u32 = 2;
/// WGSL `Profile.kind`: a user table.
pub const PROFILE_TABLE: u32 = 3;

/// A velocity profile σ(τ) (WGSL `Profile`, in `shaders/sample.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedProfile {
    /// `PROFILE_*`.
    pub kind: u32,
    /// First point of a table profile.
    pub first_point: u32,
    /// Points of a table profile.
    pub point_count: u32,
    /// Padding.
    pub _pad0: u32,
    /// End of acceleration (ease).
    pub ease_in: f32,
    /// Start of deceleration (ease).
    pub ease_out: f32,
    /// Padding.
    pub _pad1: f32,
    /// Padding.
    pub _pad2: f32,
}

/// One (track, profile, τ) query of the sample stage.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedSampleQuery {
    /// Track index in the batch.
    pub track: u32,
    /// Profile index.
    pub profile: u32,
    /// Normalised time τ (clamped to [0, 1]).
    pub tau: f32,
    /// Padding.
    pub _pad: u32,
}

/// One pose of the skeleton stage (`shaders/skeleton.wgsl`
/// `SkeletonPose`): its clip and time (wrapped into the clip's range on the
/// host, as a two-float), and the clip it blends with (or
/// [`POSE_NO_BLEND`]), its time and the weight.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedPose {
    /// The clip.
    pub clip: u32,
    /// The clip blended with, or [`POSE_NO_BLEND`].
    pub blend_clip: u32,
    /// The blend weight (0: `clip`, 1: `blend_clip`).
    pub weight: f32,
    /// Padding.
    pub _pad: u32,
    /// The time, high part.
    pub t_hi: f32,
    /// The time, low part.
    pub t_lo: f32,
    /// The blend's time, high part.
    pub b_hi: f32,
    /// The blend's time, low part.
    pub b_lo: f32,
}

/// [`PackedPose::blend_clip`] of a pose without a blend (WGSL `NONE`).
pub const POSE_NO_BLEND: u32 = u32::MAX;

/// WGSL `Agent.loop_mode`: play once and hold the end.
pub const LOOP_ONCE: u32 = 0;
/// WGSL `Agent.loop_mode`: start over at the end.
pub const LOOP_REPEAT: u32 = 1;
/// WGSL `Agent.loop_mode`: forwards, then backwards.
pub const LOOP_PING_PONG: u32 = 2;
/// WGSL `Agent.loop_mode`: a particle: once, and alive only on
/// `[start, start + duration)`.
pub const LOOP_LIFE: u32 = 3;

/// One crowd agent (WGSL `Agent`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedAgent {
    /// Path (track) index within the chunk.
    pub track: u32,
    /// Profile index.
    pub profile: u32,
    /// `LOOP_*`.
    pub loop_mode: u32,
    /// `SIDE_*`: which way `offset` displaces the agent.
    pub side: u32,
    /// Start time, high part.
    pub start_hi: f32,
    /// Start time, low part.
    pub start_lo: f32,
    /// 1 / duration.
    pub inv_duration: f32,
    /// Duration, high part (8 significant bits, [`split_short`]).
    pub duration_hi: f32,
    /// Duration, low part.
    pub duration_lo: f32,
    /// Sideways displacement (length units, + to the left of the heading).
    pub offset: f32,
    /// The agent's index in its crowd: the frame kernel writes it to
    /// instance `slot` of the instance buffer (a [`CrowdInstance`] each).
    pub slot: u32,
    /// A particle's first attribute track (within its chunk, like
    /// `track`): the attributes it has follow in order.
    pub attr_first: u32,
    /// Which of the crowd's attributes the particle has (bit `j`: attribute
    /// `j`; 0 for a walker).
    pub attr_mask: u32,
    /// Where the agent's own lane length corrections start
    /// ([`crate::crowd::Crowd::lane_corrections`]; on the GPU an index into
    /// the tables binding, after the chunk's lanes), read only where its
    /// side of the path narrows (table entries' lane slot > 0).
    pub lane_base: u32,
}

/// One agent of a crowd frame as the GPU writes it: the instance buffer
/// ([`crate::gpu::GpuInstances`]) holds one per agent, in agent order
/// (instance `i` is agent `i`), 32 bytes, no padding between them. A
/// render pipeline binds that buffer as a vertex buffer with
/// `step_mode: Instance` and `crate::gpu::INSTANCE_LAYOUT` (positions at
/// shader location 0, headings at 1), or as a storage buffer of this
/// struct (WGSL `struct { position: vec4<f32>, heading: vec4<f32> }`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct CrowdInstance {
    /// The position (with its sideways offset); components past the path's
    /// dimension are 0.
    pub position: [f32; 4],
    /// The heading: the unit tangent in the direction of travel (zero where
    /// the path stands still).
    pub heading: [f32; 4],
}

/// WGSL `Agent.side`: no sideways offset.
pub const SIDE_NONE: u32 = 0;
/// WGSL `Agent.side`: a 2-D path, offset along the heading's left normal
/// `(−h.y, h.x)`.
pub const SIDE_PLANE: u32 = 1;
/// WGSL `Agent.side`: a 3-D path, offset along `up × h / |up × h|` (none
/// where the heading is along `up`).
pub const SIDE_UP: u32 = 2;

/// One track's sample grid (WGSL `Grid`): the spacing of its grid times,
/// how many there are, and where its arc-length table starts
/// ([`crate::packed::Batch::grids_sized`]). The eval stage reads the spacing and
/// the count; the table stages also the start.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
pub struct PackedGrid {
    /// The spacing `(t_n − t_0)/(samples − 1)` as a two-float `[hi, lo]`
    /// whose high part has few enough bits that `k · hi` is exact for
    /// every sample `k` ([`split_step`]); 0 for one sample.
    pub step: [f32; 2],
    /// Grid samples (table entries, `K + 1` for `K` intervals), at least 1.
    pub samples: u32,
    /// The first entry of the track's table: the sum of the earlier
    /// tracks' samples, modulo 2³² (stages subtract the first track's
    /// start of their dispatch, which wraps back to the offset in their
    /// table buffer).
    pub table_base: u32,
}

/// A crowd dispatch's frame time (WGSL `Frame`, a uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedFrame {
    /// Frame time, high part.
    pub time_hi: f32,
    /// Frame time, low part.
    pub time_lo: f32,
    /// `vec4<f32>`s an instance: 2 ([`CrowdInstance`]), or with particles
    /// 3 + `attributes` ([`crate::gpu::GpuInstances`]).
    pub stride: u32,
    /// Particle attributes an instance carries.
    pub attributes: u32,
    /// The crowd's up vector (unit; `w` 0) for [`SIDE_UP`] offsets.
    pub up: [f32; 4],
    /// The bits written where a particle attribute is missing:
    /// [`MISSING_BITS`], a quiet NaN. WGSL rejects a constant expression
    /// that evaluates to NaN (Tint refuses the module; naga lets it
    /// through), so the kernel takes it from this uniform at run time.
    pub missing: u32,
    /// Padding to the uniform's 16-byte size.
    pub _pad: [u32; 3],
}

/// The quiet NaN a crowd kernel writes for a missing particle attribute
/// ([`PackedFrame::missing`]).
pub const MISSING_BITS: u32 = 0x7fc0_0000;

impl PackedFrame {
    /// The frame at `time`, split into a two-float, with up +Y.
    pub fn at(time: f64) -> Self {
        Self::new(time, [0.0, 1.0, 0.0, 0.0])
    }
    /// The frame at `time` with the crowd's `up`, instances of 2 vec4s.
    pub fn new(time: f64, up: [f32; 4]) -> Self {
        Self::with_attributes(time, up, None)
    }
    /// The frame at `time` with the crowd's `up`; with `Some(k)`, particle
    /// instances of `3 + k` vec4s.
    pub fn with_attributes(time: f64, up: [f32; 4], attributes: Option<u32>) -> Self {
        let (time_hi, time_lo) = split(time);
        Self {
            time_hi,
            time_lo,
            stride: attributes.map_or(2, |k| 3 + k),
            attributes: attributes.unwrap_or(0),
            up,
            missing: MISSING_BITS,
            _pad: [0; 3],
        }
    }
}

/// The largest time magnitude the f32 paths accept: a query's time from its
/// track's first key (after clamping and wrapping), a crowd's frame time and
/// an agent's start. Past it `f32` sums of two such times could overflow.
pub const MAX_TIME: f64 = 1e30;

/// `x` as a two-float `(hi, lo)` with `hi = f32(x)` and `lo = f32(x − hi)`:
/// their sum carries about 48 bits.
pub fn split(x: f64) -> (f32, f32) {
    let hi = x as f32;
    (hi, (x - hi as f64) as f32)
}

/// The grid spacing `step` as a two-float whose high part has at most
/// `24 − ceil(log2(samples))` significant bits, so `k · hi` is exact in f32
/// for every `k < samples` (no fused multiply-add needed on the device).
/// With `b` the bit length of `samples − 1`, `hi + lo` is within
/// `step · 2^-(47−b)` of `step`, so every sample time is within
/// `duration · 2^-(47−b)` of exact: 7.5e-9 of the duration at a million
/// samples, 7e-12 at a thousand (plain f32 times: 6e-8).
pub fn split_step(step: f64, samples: u32) -> (f32, f32) {
    let bits = 32 - samples.max(1).saturating_sub(1).leading_zeros();
    let hi = f32::from_bits((step as f32).to_bits() & !((1u32 << bits.min(23)) - 1));
    (hi, (step - hi as f64) as f32)
}

/// `x` as a two-float whose high part keeps only 8 significant bits, so
/// that `n · hi` is exact in f32 for every integer `n < 2^16`; `hi + lo`
/// carries about 32 bits.
pub fn split_short(x: f64) -> (f32, f32) {
    let hi = f32::from_bits((x as f32).to_bits() & !((1u32 << 16) - 1));
    (hi, (x - hi as f64) as f32)
}

/// What a binding slot of a stage's bind group holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// A uniform buffer (`var<uniform>`).
    Uniform,
    /// A read-only storage buffer (`var<storage, read>`).
    Read,
    /// A read-write storage buffer (`var<storage, read_write>`).
    ReadWrite,
}

/// The bind group of the eval, bezier and arc-length stages: 0 the
/// [`PackedParams`] uniform, 1 to 3 inputs (tracks, segments, grid steps or
/// queries; curves, points, curve queries), 4 values (or the table), 5
/// derivatives. The GPU builds its layout from this table and
/// `tests/layout.rs` checks every shader's declarations against it.
pub const STAGE_BINDINGS: [(u32, Slot); 6] = [
    (0, Slot::Uniform),
    (1, Slot::Read),
    (2, Slot::Read),
    (3, Slot::Read),
    (4, Slot::ReadWrite),
    (5, Slot::ReadWrite),
];

/// The bind group of the sample and crowd stages: [`STAGE_BINDINGS`], then
/// 6 the arc-length tables (for crowds followed by the lanes' turning,
/// `[Θ, λκ, λ, slot]` left and right per table entry from
/// [`PackedParams::lanes`], [`crate::crowd::Crowd::turns`], then the
/// chunk's narrowed lanes' length corrections from `9 · lanes`,
/// [`PackedAgent::lane_base`]), 7 sample
/// queries or agents, 8 the profiles ([`PackedProfile`]s, then their points
/// as `[τ, σ, 0, 0]`, [`crate::packed::profile_words`]), 10 the
/// [`PackedFrame`] uniform. Eight storage buffers: WebGPU's default
/// `maxStorageBuffersPerShaderStage`.
pub const SAMPLE_BINDINGS: [(u32, Slot); 10] = [
    (0, Slot::Uniform),
    (1, Slot::Read),
    (2, Slot::Read),
    (3, Slot::Read),
    (4, Slot::ReadWrite),
    (5, Slot::ReadWrite),
    (6, Slot::Read),
    (7, Slot::Read),
    (8, Slot::Read),
    (10, Slot::Uniform),
];
