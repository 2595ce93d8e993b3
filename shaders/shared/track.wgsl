// Track evaluation shared by the eval, arclen and sample stages: the
// tracks, their segments, and the per-track grid spacing; eval_track is the
// per-invocation function. Mirror: src/cpu/eval.rs.
// Prepended at load time: shared/types.wgsl, shared/rotation.wgsl.

// false in the pipelines for batches without rotation tracks
override ROTATIONS: bool = true;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tracks: array<Track>;
@group(0) @binding(2) var<storage, read> segments: array<Segment>;
// per track, its grid: the spacing as a two-float whose hi part has few
// enough bits that k * hi is exact, the samples, the table's start
// (Batch::grid); unused by the query entry
@group(0) @binding(3) var<storage, read> grids: array<Grid>;

// The last segment of track tr whose start is <= the time (binary search).
fn find_segment(tr: Track, q_hi: f32, q_lo: f32) -> u32 {
    var lo = tr.first_segment;
    var hi = tr.first_segment + tr.segment_count;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if time_diff(q_hi, q_lo, segments[mid].t_hi, segments[mid].t_lo) >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// What track tr gives at time (q_hi + q_lo) without a segment: a track of
// one key, extrapolation before the first key and past the last, the step
// at the last key. `inside` is false then, and `sample` is the answer.
struct Edge {
    inside: bool,
    sample: Sample,
}

fn edge_eval(tr: Track, q_hi: f32, q_lo: f32) -> Edge {
    let zero = vec4<f32>(0.0);
    if tr.segment_count == 0u {
        return Edge(false, Sample(tr.start_value, zero));
    }
    let rel = q_hi + q_lo;
    if rel < 0.0 {
        if tr.extrapolation == EXTRAP_LINEAR {
            return Edge(false, Sample(tr.start_value + tr.start_slope * rel, tr.start_slope));
        }
        return Edge(false, Sample(tr.start_value, zero));
    }
    let past = time_diff(q_hi, q_lo, tr.duration_hi, tr.duration_lo);
    if past > 0.0 {
        if tr.extrapolation == EXTRAP_LINEAR {
            return Edge(false, Sample(tr.end_value + tr.end_slope * past, tr.end_slope));
        }
        return Edge(false, Sample(tr.end_value, zero));
    }
    if (tr.flags & TRACK_STEP) != 0u && past >= 0.0 {
        return Edge(false, Sample(tr.end_value, zero));
    }
    return Edge(true, Sample(zero, zero));
}

// Track `ti` at time (q_hi + q_lo) after its first key.
fn eval_track(ti: u32, q_hi: f32, q_lo: f32) -> Sample {
    let tr = tracks[ti];
    let edge = edge_eval(tr, q_hi, q_lo);
    if !edge.inside {
        return edge.sample;
    }
    let lo = find_segment(tr, q_hi, q_lo);
    let s = segments[lo];
    let u = clamp(time_diff(q_hi, q_lo, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    return segment_eval(tr, s, u);
}

// Segment s of track tr at u in [0, 1], derivatives per unit of time. With
// ROTATIONS overridden to false (the position pipelines) the quaternion
// code is folded away. A step track's segment is its key's value bit for
// bit (the Bernstein weights of a constant cubic need not sum to 1 in f32).
fn segment_eval(tr: Track, s: Segment, u: f32) -> Sample {
    if (tr.flags & TRACK_STEP) != 0u {
        return Sample(s.x0, vec4<f32>(0.0));
    }
    let kind = (tr.flags >> ROT_SHIFT) & ROT_MASK;
    var r: Sample;
    if ROTATIONS && kind != 0u {
        // the quaternion, and the angular velocity in place of d/du
        r = rotation_eval(s, u, kind);
    } else {
        r = bezier_eval(s, u);
    }
    return Sample(r.value, r.deriv * s.inv_dt);
}

// A walk along one track at non-decreasing times: the header, the current
// segment and the next segment's start held in registers, so that a time
// inside the current segment loads nothing and crossing a key loads one
// segment. walk_eval gives what eval_track gives, bit for bit.
struct Walk {
    tr: Track,
    seg: u32,
    s: Segment,
    // start of segment seg + 1 (a two-float); 3e38 after the last
    next_hi: f32,
    next_lo: f32,
}

// Loads segment i into the walk, with the next one's start.
fn walk_load(w: ptr<function, Walk>, i: u32) {
    (*w).seg = i;
    (*w).s = segments[i];
    if i + 1u < (*w).tr.first_segment + (*w).tr.segment_count {
        (*w).next_hi = segments[i + 1u].t_hi;
        (*w).next_lo = segments[i + 1u].t_lo;
    } else {
        // far past any time (not inf: drivers may assume finite math)
        (*w).next_hi = 3.0e38;
        (*w).next_lo = 0.0;
    }
}

// A walk on track tr starting at the segment that holds time q (one search).
fn walk_start(tr: Track, q_hi: f32, q_lo: f32) -> Walk {
    var w: Walk;
    w.tr = tr;
    if w.tr.segment_count > 0u {
        walk_load(&w, find_segment(w.tr, q_hi, q_lo));
    }
    return w;
}

// Moves the walk on to the binary search's answer for time q (the last
// segment whose start is <= q), no earlier than any time it was at before;
// the track must have segments.
fn walk_to(w: ptr<function, Walk>, q_hi: f32, q_lo: f32) {
    while time_diff(q_hi, q_lo, (*w).next_hi, (*w).next_lo) >= 0.0 {
        walk_load(w, (*w).seg + 1u);
    }
}

// The walk's track at time q, no earlier than any time it was asked before.
fn walk_eval(w: ptr<function, Walk>, q_hi: f32, q_lo: f32) -> Sample {
    let tr = (*w).tr;
    let edge = edge_eval(tr, q_hi, q_lo);
    if !edge.inside {
        return edge.sample;
    }
    walk_to(w, q_hi, q_lo);
    let s = (*w).s;
    let u = clamp(time_diff(q_hi, q_lo, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    return segment_eval(tr, s, u);
}

// Where the walk must load its next segment: the first k in [k, end)
// whose grid time k × step is at or past the next segment's start (end if
// none). Estimated by a division, then settled with walk_eval's own
// comparison, so the samples before it are those that the binary search
// puts in the current segment. For times k × step only (not the track's
// last sample, which grid_time_of puts exactly on the last key).
fn walk_until(w: ptr<function, Walk>, step: vec2<f32>, k: u32, end: u32) -> u32 {
    let nh = (*w).next_hi;
    let nl = (*w).next_lo;
    let total = step.x + step.y;
    if (*w).seg + 1u >= (*w).tr.first_segment + (*w).tr.segment_count || !(total > 0.0) {
        return end;
    }
    var e = u32(clamp(ceil((nh + nl) / total), f32(k), f32(end)));
    while e > k && time_diff(f32(e - 1u) * step.x, f32(e - 1u) * step.y, nh, nl) >= 0.0 {
        e -= 1u;
    }
    while e < end && time_diff(f32(e) * step.x, f32(e) * step.y, nh, nl) < 0.0 {
        e += 1u;
    }
    return e;
}

// Grid sample k of g.samples on track tr, as a two-float time after the
// first key; the last sample sits exactly on the last key. Mirror:
// src/cpu/eval.rs grid_time.
fn grid_time_of(tr: Track, g: Grid, k: u32) -> vec2<f32> {
    if k + 1u == g.samples && k > 0u {
        return vec2<f32>(tr.duration_hi, tr.duration_lo);
    }
    return vec2<f32>(f32(k) * g.step.x, f32(k) * g.step.y);
}

// One Gauss-Legendre node on segment s of track tr: weight × |p'| at
// t0 + a + (b - a)(1 + x)/2.
fn gl_node(tr: Track, s: Segment, t0: vec2<f32>, a: f32, b: f32, x: f32, w: f32) -> f32 {
    let q_lo = t0.y + a + (b - a) * (1.0 + x) * 0.5;
    let u = clamp(time_diff(t0.x, q_lo, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    return w * length(segment_eval(tr, s, u).deriv);
}

// ∫ |p'| over [t0 + a, t0 + b] by 5-point Gauss-Legendre on segment s (the
// nodes evaluated on the segment already loaded; t0 a two-float).
fn gl5(tr: Track, s: Segment, t0: vec2<f32>, a: f32, b: f32) -> f32 {
    let x1 = 0.5384693101056831;
    let x2 = 0.9061798459386640;
    let w1 = 0.4786286704993665;
    let w2 = 0.2369268850561891;
    let sum = gl_node(tr, s, t0, a, b, -x2, w2) + gl_node(tr, s, t0, a, b, -x1, w1)
        + gl_node(tr, s, t0, a, b, 0.0, 0.5688888888888889) + gl_node(tr, s, t0, a, b, x1, w1)
        + gl_node(tr, s, t0, a, b, x2, w2);
    return sum * (b - a) * 0.5;
}

// gl5 over [t0 + a, t0 + b] on segment s, a panel per piece between its
// slow points (Segment.slow). Mirror: src/cpu/sample.rs gl5_pieces.
fn gl5_pieces(tr: Track, s: Segment, t0: vec2<f32>, a: f32, b: f32) -> f32 {
    let start = time_diff(s.t_hi, s.t_lo, t0.x, t0.y);
    var lo = a;
    var acc = 0.0;
    // (the two slow points one after the other, no indexing of the vector)
    let x0 = start + s.slow.x * s.dt;
    if x0 > lo && x0 < b {
        acc += gl5(tr, s, t0, lo, x0);
        lo = x0;
    }
    let x1 = start + s.slow.y * s.dt;
    if x1 > lo && x1 < b {
        acc += gl5(tr, s, t0, lo, x1);
        lo = x1;
    }
    return acc + gl5(tr, s, t0, lo, b);
}

// ∫ |p'| over [t0, t0 + d] (d >= 0), one Gauss-Legendre panel per piece
// between the key segments it crosses (|p'| may kink at keys) and their
// slow points (where |p'| dips to a rounded V), from the walk's segment (the
// one that holds t0): one segment load per panel. The arc-length tables
// sum these over their intervals, and the sampler's Newton steps use the
// same panels (gl5) inside one, so both measure the same arcs.
fn arc_length(w: Walk, t0: vec2<f32>, d: f32) -> f32 {
    let tr = w.tr;
    if tr.segment_count == 0u {
        return 0.0;
    }
    let last = tr.first_segment + tr.segment_count - 1u;
    var seg = w.seg;
    var s = w.s;
    var a = 0.0;
    var acc = 0.0;
    loop {
        let end = time_diff(s.t_hi, s.t_lo, t0.x, t0.y) + s.dt;
        let b = min(end, d);
        if b > a {
            acc += gl5_pieces(tr, s, t0, a, b);
        }
        if end >= d || seg >= last {
            break;
        }
        a = b;
        seg += 1u;
        s = segments[seg];
    }
    return acc;
}

// |p'| at t0 + x on segment s of track tr (x an offset from the two-float
// t0, clamped to the segment).
fn speed_on(tr: Track, s: Segment, t0: vec2<f32>, x: f32) -> f32 {
    let u = clamp(time_diff(t0.x, t0.y + x, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    return length(segment_eval(tr, s, u).deriv);
}
