// Arc-length tables by uniform finite differencing, one workgroup per track:
// each invocation sums the chords of its run of table intervals, then a
// workgroup prefix sum turns the runs into cumulative lengths.
// Table j holds S at the K + 1 grid times of track j (Batch::grid_time with
// K + 1 samples): table[j * (K + 1) + i], S(t_0) = 0.
// Mirror: src/cpu/arclen.rs. Prepended at load time: shared/types.wgsl,
// shared/track.wgsl.

const TABLE_WORKGROUP: u32 = 256u;

@group(0) @binding(4) var<storage, read_write> table: array<f32>;

var<workgroup> run_total: array<f32, TABLE_WORKGROUP>;

// The point at table entry i of track ti (grid sample i of K + 1).
fn table_point(ti: u32, i: u32) -> vec4<f32> {
    let q = grid_time(ti, i);
    return eval_track(ti, q.x, q.y).value;
}

@compute @workgroup_size(256)
fn build_tables(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let track = wid.x + wid.y * groups.x;
    let valid = track < params.count;
    let ti = params.first + track;
    let entries = params.samples;
    let intervals = entries - 1u;
    let per = (intervals + TABLE_WORKGROUP - 1u) / TABLE_WORKGROUP;
    let begin = min(lid * per, intervals);
    let end = min(begin + per, intervals);
    let base = track * entries;
    // this invocation's run: local cumulative sums
    var acc = 0.0;
    if valid && begin < end {
        var prev = table_point(ti, begin);
        for (var i = begin; i < end; i++) {
            let next = table_point(ti, i + 1u);
            acc += length(next - prev);
            table[base + i + 1u] = acc;
            prev = next;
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
