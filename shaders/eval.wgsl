// Evaluation of packed cubic segments: a grid of K samples per track, or a
// list of (track, time) queries. Mirror: src/cpu/eval.rs.
// Prepended at load time: shared/types.wgsl, shared/rotation.wgsl,
// shared/track.wgsl, shared/output.wgsl.
//
// The grid is cut into runs of consecutive samples of one track; an
// invocation walks its run with the current segment in registers (one
// search at the start, one segment load per key crossed). params.first is
// the dispatch's first run and params.count its number of runs. Two
// mappings of runs to stores (src/gpu/mod.rs Mapping):
// - grid: each invocation stores its own GRID_RUN samples (consecutive
//   addresses per invocation: what CPU-type adapters such as lavapipe want);
// - grid_staged: STAGED_RUN samples per invocation go through workgroup
//   memory, and the workgroup then stores its samples lane after lane, so
//   each store instruction writes consecutive addresses (coalesced, for
//   discrete GPUs).
// Both give what eval_track gives at grid_time_of, bit for bit.

@group(0) @binding(3) var<storage, read> queries: array<Query>;

const GRID_RUN: u32 = 64u;
const STAGED_RUN: u32 = 8u;
// WORKGROUP * STAGED_RUN
const STAGED_SLOTS: u32 = 512u;

// A run's place: its track, its first and end sample, and the index of its
// first result in this dispatch's output.
struct Run {
    track: u32,
    k0: u32,
    k1: u32,
    out0: u32,
}

fn grid_run(i: u32, len: u32) -> Run {
    let per_track = (params.samples + len - 1u) / len;
    let run = params.first + i;
    let ti = run / per_track;
    let k0 = (run % per_track) * len;
    let first = (params.first / per_track) * params.samples + (params.first % per_track) * len;
    return Run(ti, k0, min(k0 + len, params.samples), ti * params.samples + k0 - first);
}

@compute @workgroup_size(64)
fn grid(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let r = grid_run(i, GRID_RUN);
    let tr = tracks[r.track];
    let g = grids[r.track];
    let step = g.step;
    let want_deriv = (params.flags & PARAM_DERIVATIVE) != 0u;
    // the samples before the track's last (which sits exactly on its last
    // key, and is evaluated with every check below); times k × step inside
    // the keys, so no extrapolation applies to them
    var inner = r.k1;
    if r.k1 == params.samples && params.samples > 1u {
        inner = r.k1 - 1u;
    }
    if tr.segment_count == 0u {
        inner = r.k0;
    }
    var k = r.k0;
    if k < inner {
        let q0 = grid_time_of(tr, g, k);
        var w = walk_start(tr, q0.x, q0.y);
        loop {
            // the samples in the current segment, then the next segment
            let e = walk_until(&w, step, k, inner);
            let s = w.s;
            if want_deriv {
                for (; k < e; k++) {
                    let u = clamp(time_diff(f32(k) * step.x, f32(k) * step.y, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
                    store(r.out0 + k - r.k0, segment_eval(tr, s, u));
                }
            } else {
                // (a loop of its own, so that the derivative is left out)
                for (; k < e; k++) {
                    let u = clamp(time_diff(f32(k) * step.x, f32(k) * step.y, s.t_hi, s.t_lo) * s.inv_dt, 0.0, 1.0);
                    out_value[r.out0 + k - r.k0] = segment_eval(tr, s, u).value;
                }
            }
            if k >= inner {
                break;
            }
            walk_load(&w, w.seg + 1u);
        }
    }
    // the last sample, and every sample of a one-key track
    for (; k < r.k1; k++) {
        let q = grid_time_of(tr, g, k);
        store(r.out0 + k - r.k0, eval_track(r.track, q.x, q.y));
    }
}

// 16,384 bytes: WebGPU's default maxComputeWorkgroupStorageSize, so the
// kernel needs no raised limit (each lane's run is recomputed for the
// stores rather than kept here)
var<workgroup> staged_value: array<vec4<f32>, STAGED_SLOTS>;
var<workgroup> staged_deriv: array<vec4<f32>, STAGED_SLOTS>;

@compute @workgroup_size(64)
fn grid_staged(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = flat_index(gid, groups);
    if i < params.count {
        let r = grid_run(i, STAGED_RUN);
        let tr = tracks[r.track];
        let g = grids[r.track];
        let q0 = grid_time_of(tr, g, r.k0);
        var w = walk_start(tr, q0.x, q0.y);
        for (var k = r.k0; k < r.k1; k++) {
            let q = grid_time_of(tr, g, k);
            let s = walk_eval(&w, q.x, q.y);
            staged_value[lid * STAGED_RUN + k - r.k0] = s.value;
            staged_deriv[lid * STAGED_RUN + k - r.k0] = s.deriv;
        }
    }
    workgroupBarrier();
    // slot j * WORKGROUP + lid: consecutive lanes, consecutive results (the
    // workgroup's invocations have consecutive indices, i - lid the first)
    for (var j = 0u; j < STAGED_RUN; j++) {
        let slot = j * WORKGROUP + lid;
        let lane = i - lid + slot / STAGED_RUN;
        let o = slot % STAGED_RUN;
        if lane < params.count {
            let r = grid_run(lane, STAGED_RUN);
            if o < r.k1 - r.k0 {
                store(r.out0 + o, Sample(staged_value[slot], staged_deriv[slot]));
            }
        }
    }
}

// The store-only ceiling: the grid's stores (GRID_RUN consecutive results
// per invocation, values and, when asked, derivatives) of numbers made
// from the index, with no storage reads. What the adapter can write is the
// bound of every result-writing kernel.
@compute @workgroup_size(64)
fn store_only(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let r = grid_run(i, GRID_RUN);
    for (var k = r.k0; k < r.k1; k++) {
        let x = f32(k);
        store(r.out0 + k - r.k0, Sample(vec4<f32>(x, x, x, 1.0), vec4<f32>(1.0, x, 0.0, 0.0)));
    }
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
