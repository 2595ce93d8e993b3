// Evaluation of packed cubic segments: a grid of K samples per track, or a
// list of (track, time) queries. Mirror: src/cpu/eval.rs.
// Prepended at load time: shared/types.wgsl.

const WORKGROUP: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tracks: array<Track>;
@group(0) @binding(2) var<storage, read> segments: array<Segment>;
// grid: per track, the sample spacing as a two-float whose hi part has few
// enough bits that k * hi is exact; queries: the query list
@group(0) @binding(3) var<storage, read> grid_steps: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> queries: array<Query>;
@group(0) @binding(4) var<storage, read_write> out_value: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> out_deriv: array<vec4<f32>>;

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
    // binary search: the last segment whose start is <= the query time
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
    let s = segments[lo];
    let u = clamp(time_diff(q_hi, q_lo, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
    let r = bezier_eval(s, u);
    return Sample(r.value, r.deriv * s.inv_dt);
}

fn flat_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.x + gid.y * groups.x * WORKGROUP;
}

fn store(i: u32, r: Sample) {
    out_value[i] = r.value;
    if (params.flags & PARAM_DERIVATIVE) != 0u {
        out_deriv[i] = r.deriv;
    }
}

@compute @workgroup_size(64)
fn grid(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let flat = params.first + i;
    let ti = flat / params.samples;
    let k = flat % params.samples;
    var q_hi: f32;
    var q_lo: f32;
    if k + 1u == params.samples && k > 0u {
        // the last sample sits exactly on the last key
        q_hi = tracks[ti].duration_hi;
        q_lo = tracks[ti].duration_lo;
    } else {
        let step = grid_steps[ti];
        q_hi = f32(k) * step.x;
        q_lo = f32(k) * step.y;
    }
    store(i, eval_track(ti, q_hi, q_lo));
}

@compute @workgroup_size(64)
fn query(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let q = queries[params.first + i];
    var r = eval_track(q.track, q.t_hi, q.t_lo);
    if (q.flags & QUERY_REVERSED) != 0u {
        r.deriv = -r.deriv;
    }
    store(i, r);
}
