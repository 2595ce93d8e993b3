// Structs shared by every stage; src/gpu/layout.rs mirrors each one
// (a test checks sizes and offsets against naga's layout).

// One cubic segment as Bezier control points (value space, f32).
// t_hi + t_lo: the segment's start time relative to its track's first key,
// as an unevaluated sum of two f32 (a "two-float"), so times near 10,000 s
// keep sub-microsecond resolution.
struct Segment {
    x0: vec4<f32>,
    x1: vec4<f32>,
    x2: vec4<f32>,
    x3: vec4<f32>,
    t_hi: f32,
    t_lo: f32,
    inv_dt: f32,
    dt: f32,
    // the slow points' u, increasing; 2.0 where unused (the arc-length
    // pieces split there: src/segment.rs slow_points)
    slow: vec4<f32>,
}

// One track: where its segments are, and what happens outside its keys.
struct Track {
    start_value: vec4<f32>,
    // d/dt at the first key, for linear extrapolation
    start_slope: vec4<f32>,
    end_value: vec4<f32>,
    // d/dt at the last key (from the left), for linear extrapolation
    end_slope: vec4<f32>,
    first_segment: u32,
    segment_count: u32,
    // EXTRAP_*; cycle and ping-pong are wrapped on the host
    extrapolation: u32,
    // TRACK_STEP: the value jumps to end_value at the last key
    flags: u32,
    // t_n - t_0 as a two-float
    duration_hi: f32,
    duration_lo: f32,
    // t_0, the first key's time, as a two-float (for times that are not
    // relative to it: a crowd particle's age)
    t0_hi: f32,
    t0_lo: f32,
}

// One track's sample grid: the spacing of its grid times as a two-float
// (k * step.x exact), how many samples, and where its arc-length table
// starts (offsets from the dispatch's first track wrap, as u32, to the
// table buffer's). Mirror: PackedGrid.
struct Grid {
    step: vec2<f32>,
    samples: u32,
    table_base: u32,
}

// One (track, time) query; the time is relative to the track's first key,
// already wrapped for cycle / ping-pong, as a two-float.
struct Query {
    track: u32,
    // QUERY_REVERSED: a ping-pong backward leg (derivative negated)
    flags: u32,
    t_hi: f32,
    t_lo: f32,
}

// Per-dispatch parameters.
struct Params {
    // invocations that do work in this dispatch
    count: u32,
    // flat index of this dispatch's first query within its chunk
    first: u32,
    // grid: samples per track
    samples: u32,
    // PARAM_DERIVATIVE: also write d/dt; crowd: PARAM_SLOTS
    flags: u32,
    // crowd: the instance of this dispatch's first agent (without PARAM_SLOTS)
    base: u32,
    // crowd: where the lanes' turning starts in `tables` (sample.wgsl)
    lanes: u32,
    _pad1: u32,
    _pad2: u32,
}

// A value and its time derivative.
struct Sample {
    value: vec4<f32>,
    deriv: vec4<f32>,
}

const EXTRAP_CLAMP: u32 = 0u;
const EXTRAP_LINEAR: u32 = 1u;
const TRACK_STEP: u32 = 1u;
const QUERY_REVERSED: u32 = 1u;
const PARAM_DERIVATIVE: u32 = 1u;
const PARAM_SLOTS: u32 = 2u;

// q - r for two-floats, rounded to one f32. The hi parts are subtracted
// first: for nearby times that difference is exact (Sterbenz), so the
// result keeps the precision of the difference, not of the times.
fn time_diff(q_hi: f32, q_lo: f32, r_hi: f32, r_lo: f32) -> f32 {
    return (q_hi - r_hi) + (q_lo - r_lo);
}

// The cubic Bezier segment at u in [0, 1] (Bernstein form: non-negative
// weights summing to one, so the rounding error is a few ulps of the
// largest control point) and its derivative per unit of u.
fn bezier_eval(s: Segment, u: f32) -> Sample {
    let v = 1.0 - u;
    let b0 = v * v * v;
    let b1 = 3.0 * v * v * u;
    let b2 = 3.0 * v * u * u;
    let b3 = u * u * u;
    let value = s.x0 * b0 + s.x1 * b1 + s.x2 * b2 + s.x3 * b3;
    let deriv = 3.0 * ((s.x1 - s.x0) * (v * v) + (s.x2 - s.x1) * (2.0 * v * u) + (s.x3 - s.x2) * (u * u));
    return Sample(value, deriv);
}
