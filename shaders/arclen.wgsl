// Arc-length tables for inversion, one workgroup per track: each table
// interval's true arc length (arc_length: 5-point Gauss-Legendre on each
// key segment it spans, shared/track.wgsl), each invocation summing those
// of its run of intervals, then a workgroup prefix sum turns the runs into
// cumulative lengths. (The lecture's chord tables are the CPU's
// ArcTable::uniform.)
// Track j's table holds S at its own grid's K_j + 1 times (grids[j]:
// Batch::grid): table[base_j + i], S(t_0) = 0, base_j its table_base less
// that of the dispatch's first track.
// Mirror: src/cpu/arclen.rs. Prepended at load time: shared/types.wgsl,
// shared/track.wgsl.

const TABLE_WORKGROUP: u32 = 256u;
// arcs per block of the serial running sum (src/cpu/arclen.rs TABLE_BLOCK)
const TABLE_BLOCK: u32 = 16u;

@group(0) @binding(4) var<storage, read_write> table: array<f32>;

var<workgroup> run_total: array<f32, TABLE_WORKGROUP>;

@compute @workgroup_size(256)
fn build_tables(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let track = wid.x + wid.y * groups.x;
    let valid = track < params.count;
    let ti = params.first + track;
    // (clamped so that the threads past the last track stay in bounds:
    // every thread reaches the barriers below)
    let g = grids[min(ti, arrayLength(&grids) - 1u)];
    let entries = g.samples;
    let intervals = entries - 1u;
    let per = (intervals + TABLE_WORKGROUP - 1u) / TABLE_WORKGROUP;
    let begin = min(lid * per, intervals);
    let end = min(begin + per, intervals);
    let base = g.table_base - grids[params.first].table_base;
    // this invocation's run: local cumulative sums
    // (walking the track: one segment load per key crossed, not per point)
    var acc = 0.0;
    if valid && begin < end {
        let tr = tracks[ti];
        var prev = grid_time_of(tr, g, begin);
        var w = walk_start(tr, prev.x, prev.y);
        for (var i = begin; i < end; i++) {
            let q = grid_time_of(tr, g, i + 1u);
            if tr.segment_count > 0u {
                walk_to(&w, prev.x, prev.y);
            }
            acc += arc_length(w, prev, time_diff(q.x, q.y, prev.x, prev.y));
            table[base + i + 1u] = acc;
            prev = q;
        }
    }
    run_total[lid] = acc;
    workgroupBarrier();
    // inclusive Hillis-Steele scan of the run totals
    for (var off = 1u; off < TABLE_WORKGROUP; off = off * 2u) {
        var add = 0.0;
        if lid >= off {
            add = run_total[lid - off];
        }
        workgroupBarrier();
        run_total[lid] += add;
        workgroupBarrier();
    }
    if valid {
        var offset = 0.0;
        if lid > 0u {
            offset = run_total[lid - 1u];
        }
        for (var i = begin; i < end; i++) {
            table[base + i + 1u] += offset;
        }
        if lid == 0u {
            table[base] = 0.0;
        }
    }
}

// The same tables with one invocation per track, each walking all of its
// track's intervals in order (for CPU-type adapters, where a workgroup's
// barriers cost more than the scan saves), with a blocked running sum.
// Mirror: src/cpu/arclen.rs build_table.
@compute @workgroup_size(64)
fn build_tables_serial(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let track = gid.x + gid.y * groups.x * 64u;
    if track >= params.count {
        return;
    }
    let ti = params.first + track;
    let g = grids[ti];
    let entries = g.samples;
    let base = g.table_base - grids[params.first].table_base;
    let tr = tracks[ti];
    var prev = grid_time_of(tr, g, 0u);
    var w = walk_start(tr, prev.x, prev.y);
    // the running sum in blocks of TABLE_BLOCK arcs, so that its
    // rounding grows with TABLE_BLOCK + K / TABLE_BLOCK, not with K
    var total = 0.0;
    var block = 0.0;
    table[base] = 0.0;
    for (var i = 1u; i < entries; i++) {
        let q = grid_time_of(tr, g, i);
        if tr.segment_count > 0u {
            walk_to(&w, prev.x, prev.y);
        }
        block += arc_length(w, prev, time_diff(q.x, q.y, prev.x, prev.y));
        table[base + i] = total + block;
        if i % TABLE_BLOCK == 0u {
            total += block;
            block = 0.0;
        }
        prev = q;
    }
}
