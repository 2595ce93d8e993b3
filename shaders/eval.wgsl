// Evaluation of packed cubic segments: a grid of K samples per track, or a
// list of (track, time) queries. Mirror: src/cpu/eval.rs.
// Prepended at load time: shared/types.wgsl, shared/rotation.wgsl,
// shared/track.wgsl, shared/output.wgsl.

@group(0) @binding(3) var<storage, read> queries: array<Query>;

// Each invocation evaluates GRID_RUN samples, WORKGROUP apart, so that a
// workgroup covers WORKGROUP * GRID_RUN consecutive samples and every store
// instruction of a workgroup writes consecutive addresses.
const GRID_RUN: u32 = 8u;

@compute @workgroup_size(64)
fn grid(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let inv = flat_index(gid, groups);
    let lane = inv % WORKGROUP;
    let base = (inv / WORKGROUP) * WORKGROUP * GRID_RUN + lane;
    for (var j = 0u; j < GRID_RUN; j++) {
        let i = base + j * WORKGROUP;
        if i >= params.count {
            return;
        }
        let flat = params.first + i;
        let ti = flat / params.samples;
        let k = flat % params.samples;
        let q = grid_time(ti, k);
        store(i, eval_track(ti, q.x, q.y));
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
