// Track evaluation shared by the eval, arclen and sample stages: the
// tracks, their segments, and the per-track grid spacing; eval_track is the
// per-invocation function. Mirror: src/cpu/eval.rs.
// Prepended at load time: shared/types.wgsl, shared/rotation.wgsl.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tracks: array<Track>;
@group(0) @binding(2) var<storage, read> segments: array<Segment>;
// per track, the grid spacing as a two-float whose hi part has few enough
// bits that k * hi is exact (Batch::grid_steps); unused by the query entry
@group(0) @binding(3) var<storage, read> grid_steps: array<vec2<f32>>;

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

// Track `ti` at time (q_hi + q_lo) after its first key.
fn eval_track(ti: u32, q_hi: f32, q_lo: f32) -> Sample {
    let tr = tracks[ti];
    if tr.segment_count == 0u {
        return Sample(tr.start_value, vec4<f32>(0.0));
    }
    let rel = q_hi + q_lo;
    if rel < 0.0 {
        if tr.extrapolation == EXTRAP_LINEAR {
            return Sample(tr.start_value + tr.start_slope * rel, tr.start_slope);
        }
        return Sample(tr.start_value, vec4<f32>(0.0));
    }
    let past = time_diff(q_hi, q_lo, tr.duration_hi, tr.duration_lo);
    if past > 0.0 {
        if tr.extrapolation == EXTRAP_LINEAR {
            return Sample(tr.end_value + tr.end_slope * past, tr.end_slope);
        }
        return Sample(tr.end_value, vec4<f32>(0.0));
    }
    if (tr.flags & TRACK_STEP) != 0u && past >= 0.0 {
        return Sample(tr.end_value, vec4<f32>(0.0));
    }
    let lo = find_segment(tr, q_hi, q_lo);
    let s = segments[lo];
    let u = clamp(time_diff(q_hi, q_lo, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    let kind = (tr.flags >> ROT_SHIFT) & ROT_MASK;
    var r: Sample;
    if kind != 0u {
        // the quaternion, and the angular velocity in place of d/du
        r = rotation_eval(s, u, kind);
    } else {
        r = bezier_eval(s, u);
    }
    return Sample(r.value, r.deriv * s.inv_dt);
}

// Grid sample k of params.samples on track ti, as a two-float time after
// the first key; the last sample sits exactly on the last key.
fn grid_time(ti: u32, k: u32) -> vec2<f32> {
    if k + 1u == params.samples && k > 0u {
        return vec2<f32>(tracks[ti].duration_hi, tracks[ti].duration_lo);
    }
    let step = grid_steps[ti];
    return vec2<f32>(f32(k) * step.x, f32(k) * step.y);
}
