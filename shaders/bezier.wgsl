// Bezier curves of any degree (up to MAX_POINTS - 1) by de Casteljau.
// Mirror: src/cpu/bezier.rs. Prepended at load time: shared/types.wgsl.

const MAX_POINTS: u32 = 64u;

struct Curve {
    first_point: u32,
    point_count: u32,
    _pad0: u32,
    _pad1: u32,
}

struct CurveQuery {
    curve: u32,
    u: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> curves: array<Curve>;
@group(0) @binding(2) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> curve_queries: array<CurveQuery>;

// p(u) and dp/du: the last two de Casteljau points b0, b1 give
// p = (1-u) b0 + u b1 and p' = n (b1 - b0).
fn de_casteljau(c: Curve, u: f32) -> Sample {
    var b: array<vec4<f32>, MAX_POINTS>;
    let n = min(c.point_count, MAX_POINTS);
    for (var i = 0u; i < n; i++) {
        b[i] = points[c.first_point + i];
    }
    if n < 2u {
        return Sample(b[0], vec4<f32>(0.0));
    }
    for (var r = 1u; r + 1u < n; r++) {
        for (var i = 0u; i + r < n; i++) {
            b[i] = b[i] * (1.0 - u) + b[i + 1u] * u;
        }
    }
    return Sample(b[0] * (1.0 - u) + b[1] * u, (b[1] - b[0]) * f32(n - 1u));
}

@compute @workgroup_size(64)
fn curve_points(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let q = curve_queries[params.first + i];
    store(i, de_casteljau(curves[q.curve], q.u));
}
