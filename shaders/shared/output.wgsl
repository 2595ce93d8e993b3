// The outputs of the result-writing stages (eval, sample, bezier): values at
// binding 4 and derivatives at binding 5, written only when the dispatch's
// flags ask for them; the workgroup size (src/gpu/mod.rs WORKGROUP) and the
// flat invocation index of a dispatch that may span two grid dimensions.
// Prepended at load time to those stages (src/gpu/shaders.rs).

const WORKGROUP: u32 = 64u;

@group(0) @binding(4) var<storage, read_write> out_value: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> out_deriv: array<vec4<f32>>;

fn flat_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.x + gid.y * groups.x * WORKGROUP;
}

fn store(i: u32, r: Sample) {
    out_value[i] = r.value;
    if (params.flags & PARAM_DERIVATIVE) != 0u {
        out_deriv[i] = r.deriv;
    }
}
