// Joint matrices for many poses: each pose's nodes' local transforms from
// their clips' tracks (eval_track), blended, composed root first, then
// each joint's global (or skinning) matrix as three rows into the palette.
// Mirror: src/skeleton.rs PackedSkeleton::joint_matrices.
// Prepended at load time: shared/types.wgsl, shared/rotation.wgsl,
// shared/track.wgsl, shared/output.wgsl.
//
// Characters (src/crowd/characters.rs, src/gpu/characters.rs): the
// `characters` entry poses and places each agent of a character from a
// crowd frame's instances (binding 7: three vec4s an instance, position,
// heading, gait) into its part of the palette.
//
// Bindings (the sample stage's layout): 4 the palette (out_value: three
// vec4 rows a joint, joint-major within a pose, pose after pose:
// src/gpu/skeleton.rs GpuPalette), 5 the nodes' globals (out_deriv as
// scratch: three rows a node and pose),
// 6 the skeleton's numbers, 7 the poses, 8 the skeleton's indices.
// params.count: poses in this dispatch; params.first: the first's index
// (in the poses and the palette; the globals are this dispatch's own);
// params.samples: nodes; params.base: joints; params.lanes: clips;
// params.flags: 1 for skinning matrices (else world).
//
// skel_f32 (vec4s): per node its rest translation, rotation, scale (3k,
// 3k+1, 3k+2); then per joint its inverse bind matrix's rows (3 nodes +
// 3j ...). skel_u32 (vec4<u32>s): per node [parent or NONE, 0, 0, 0]
// (k); per clip and node its translation, rotation and scale tracks or
// NONE (nodes + c nodes + k); per joint [node, 0, 0, 0] (nodes (1 +
// clips) + j).

@group(0) @binding(6) var<storage, read> skel_f32: array<vec4<f32>>;
// (the poses as words: the characters' entry reads a crowd frame's
// instances from the same binding)
@group(0) @binding(7) var<storage, read> pose_words: array<vec4<u32>>;
@group(0) @binding(8) var<storage, read> skel_u32: array<vec4<u32>>;

const NONE: u32 = 0xffffffffu;

// Mirror: src/packed/layout.rs PackedPose.
struct SkeletonPose {
    clip: u32,
    // NONE: no blend
    blend_clip: u32,
    weight: f32,
    _pad: u32,
    // the pose's time, wrapped into its clip's range, and the blend's
    // (two-floats)
    t_hi: f32,
    t_lo: f32,
    b_hi: f32,
    b_lo: f32,
}

fn pose_at(i: u32) -> SkeletonPose {
    let a = pose_words[2u * i];
    let b = bitcast<vec4<f32>>(pose_words[2u * i + 1u]);
    return SkeletonPose(a.x, a.y, bitcast<f32>(a.z), a.w, b.x, b.y, b.z, b.w);
}

struct Trs {
    t: vec3<f32>,
    q: vec4<f32>,
    s: vec3<f32>,
}

// Track ti at absolute time (hi + lo): the time after its first key as a
// two-float (TwoSum of the high parts), then eval_track.
fn track_at(ti: u32, hi: f32, lo: f32) -> vec4<f32> {
    let tr = tracks[ti];
    let s = hi - tr.t0_hi;
    let bb = s - hi;
    let err = (hi - (s - bb)) + (-tr.t0_hi - bb);
    return eval_track(ti, s, err + (lo - tr.t0_lo)).value;
}

// Node k's local transform under clip c at (hi + lo).
fn local(c: u32, k: u32, hi: f32, lo: f32, nodes: u32) -> Trs {
    let ix = skel_u32[nodes + c * nodes + k];
    var r = Trs(skel_f32[3u * k].xyz, skel_f32[3u * k + 1u], skel_f32[3u * k + 2u].xyz);
    if ix.x != NONE {
        r.t = track_at(ix.x, hi, lo).xyz;
    }
    if ix.y != NONE {
        r.q = track_at(ix.y, hi, lo);
    }
    if ix.z != NONE {
        r.s = track_at(ix.z, hi, lo).xyz;
    }
    return r;
}

// a towards b by w: lerp, nlerp in a's hemisphere; 0 and 1 exactly the ends.
fn blend(a: Trs, b: Trs, w: f32) -> Trs {
    if w == 0.0 {
        return a;
    }
    if w == 1.0 {
        return b;
    }
    var qb = b.q;
    if dot(a.q, b.q) < 0.0 {
        qb = -b.q;
    }
    let q = a.q * (1.0 - w) + qb * w;
    return Trs(mix(a.t, b.t, w), q / sqrt(dot(q, q)), mix(a.s, b.s, w));
}

// T · R · S as three rows (glam's from_scale_rotation_translation).
struct Rows {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
}

fn compose(x: Trs) -> Rows {
    let q = x.q;
    let x2 = q.x + q.x;
    let y2 = q.y + q.y;
    let z2 = q.z + q.z;
    let xx = q.x * x2;
    let xy = q.x * y2;
    let xz = q.x * z2;
    let yy = q.y * y2;
    let yz = q.y * z2;
    let zz = q.z * z2;
    let wx = q.w * x2;
    let wy = q.w * y2;
    let wz = q.w * z2;
    // columns of the rotation times the scale
    let c0 = vec3<f32>(1.0 - (yy + zz), xy + wz, xz - wy) * x.s.x;
    let c1 = vec3<f32>(xy - wz, 1.0 - (xx + zz), yz + wx) * x.s.y;
    let c2 = vec3<f32>(xz + wy, yz - wx, 1.0 - (xx + yy)) * x.s.z;
    return Rows(
        vec4<f32>(c0.x, c1.x, c2.x, x.t.x),
        vec4<f32>(c0.y, c1.y, c2.y, x.t.y),
        vec4<f32>(c0.z, c1.z, c2.z, x.t.z),
    );
}

// a · b for affine matrices as rows (the fourth row 0 0 0 1).
fn times(r: vec4<f32>, b: Rows) -> vec4<f32> {
    return r.x * b.r0 + r.y * b.r1 + r.z * b.r2 + vec4<f32>(0.0, 0.0, 0.0, r.w);
}

fn mul(a: Rows, b: Rows) -> Rows {
    return Rows(times(a.r0, b), times(a.r1, b), times(a.r2, b));
}

@compute @workgroup_size(64)
fn joints(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let p = pose_at(params.first + i);
    let nodes = params.samples;
    let g0 = 3u * nodes * i;
    for (var k = 0u; k < nodes; k++) {
        node_global(p, g0, k, nodes);
    }
    let joints = params.base;
    let first_joint = nodes * (1u + params.lanes);
    for (var j = 0u; j < joints; j++) {
        let k = skel_u32[first_joint + j].x;
        let q = g0 + 3u * k;
        var m = Rows(out_deriv[q], out_deriv[q + 1u], out_deriv[q + 2u]);
        if (params.flags & 1u) != 0u {
            let b = 3u * nodes + 3u * j;
            m = mul(m, Rows(skel_f32[b], skel_f32[b + 1u], skel_f32[b + 2u]));
        }
        let o = 3u * (joints * (params.first + i) + j);
        out_value[o] = m.r0;
        out_value[o + 1u] = m.r1;
        out_value[o + 2u] = m.r2;
    }
}

// One node's global in a pose: its local transform (blended), after its
// parent's global (the globals of this dispatch's pose p at 3 nodes p).
fn node_global(p: SkeletonPose, g0: u32, k: u32, nodes: u32) {
    var x = local(p.clip, k, p.t_hi, p.t_lo, nodes);
    if p.blend_clip != NONE {
        x = blend(x, local(p.blend_clip, k, p.b_hi, p.b_lo, nodes), p.weight);
    }
    var m = compose(x);
    let parent = skel_u32[k].x;
    if parent != NONE {
        let q = g0 + 3u * parent;
        m = mul(Rows(out_deriv[q], out_deriv[q + 1u], out_deriv[q + 2u]), m);
    }
    out_deriv[g0 + 3u * k] = m.r0;
    out_deriv[g0 + 3u * k + 1u] = m.r1;
    out_deriv[g0 + 3u * k + 2u] = m.r2;
}

// The same poses one depth level at a time (src/gpu/skeleton.rs
// Hierarchy::Levels): one invocation per pose and node of the level, each
// reading its parent's global, which the level before wrote. params.base:
// the level's nodes; params.flags: where its list of nodes starts in
// skel_u32 (after the joints).
@compute @workgroup_size(64)
fn joints_level(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let local_pose = i / params.base;
    let k = skel_u32[params.flags + i % params.base].x;
    let nodes = params.samples;
    node_global(pose_at(params.first + local_pose), 3u * nodes * local_pose, k, nodes);
}

// Each joint of this dispatch's poses from the globals the levels wrote:
// one invocation per pose and joint. params.base: joints; params.flags:
// 1 for skinning matrices.
@compute @workgroup_size(64)
fn joints_out(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let joints = params.base;
    let local_pose = i / joints;
    let j = i % joints;
    let nodes = params.samples;
    let k = skel_u32[nodes * (1u + params.lanes) + j].x;
    let q = 3u * nodes * local_pose + 3u * k;
    var m = Rows(out_deriv[q], out_deriv[q + 1u], out_deriv[q + 2u]);
    if (params.flags & 1u) != 0u {
        let b = 3u * nodes + 3u * j;
        m = mul(m, Rows(skel_f32[b], skel_f32[b + 1u], skel_f32[b + 2u]));
    }
    let o = 3u * (joints * (params.first + local_pose) + j);
    out_value[o] = m.r0;
    out_value[o + 1u] = m.r1;
    out_value[o + 2u] = m.r2;
}

// A character's agents (one invocation each) from a crowd frame: pose at
// the instance's gait phase (the blend weight from its speed), the clip's
// root motion along forward taken out, placed at the instance's position
// facing its heading; skinning matrices into the palette at the
// character's base. params.first: this dispatch's first agent in the
// character's list; params.flags: where the character's words start in
// skel_u32: [clip, blend clip or NONE, palette base (matrices), 0], then
// per agent [instance, 2-D path: 1, its stride's f32 bits, 0]. Its numbers follow the inverse
// bind matrices in skel_f32: [forward, scale], [model up, from speed],
// [root start, root advance, the blend's root start, advance], [clip start,
// length, the blend's start, length], [crowd up, to speed].
// Mirror: src/crowd/characters.rs CrowdCharacters::palettes_f32.
@compute @workgroup_size(64)
fn characters(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let nodes = params.samples;
    let joints = params.base;
    let head = skel_u32[params.flags];
    let entry = skel_u32[params.flags + 1u + params.first + i];
    let f0 = 3u * nodes + 3u * joints;
    let fw = skel_f32[f0];
    let uc = skel_f32[f0 + 1u];
    let root = skel_f32[f0 + 2u];
    let clips = skel_f32[f0 + 3u];
    let crowd_up = skel_f32[f0 + 4u];
    let o = 3u * entry.x;
    let position = bitcast<vec4<f32>>(pose_words[o]).xyz;
    let heading = bitcast<vec4<f32>>(pose_words[o + 1u]).xyz;
    let gait = bitcast<vec4<f32>>(pose_words[o + 2u]);
    let phase = gait.x;
    var w = 0.0;
    if head.y != NONE {
        let speed = gait.y * bitcast<f32>(entry.z);
        w = clamp((speed - uc.w) / (crowd_up.w - uc.w), 0.0, 1.0);
    }
    let p = SkeletonPose(head.x, head.y, w, 0u, clips.x + phase * clips.y, 0.0, clips.z + phase * clips.w, 0.0);
    let g0 = 3u * nodes * i;
    for (var k = 0u; k < nodes; k++) {
        node_global(p, g0, k, nodes);
    }
    let back_walk = root.x + root.y * phase;
    let back = back_walk + ((root.z + root.w * phase) - back_walk) * w;
    var up = crowd_up.xyz;
    if entry.y == 1u {
        up = vec3<f32>(0.0, 0.0, 1.0);
    }
    let a = placement(position, heading, up, fw.xyz, uc.xyz, fw.w, back);
    let first_joint = nodes * (1u + params.lanes);
    for (var j = 0u; j < joints; j++) {
        let k = skel_u32[first_joint + j].x;
        let q = g0 + 3u * k;
        let b = 3u * nodes + 3u * j;
        let m = mul(a, mul(Rows(out_deriv[q], out_deriv[q + 1u], out_deriv[q + 2u]), Rows(skel_f32[b], skel_f32[b + 1u], skel_f32[b + 2u])));
        let out = 3u * (head.z + joints * (params.first + i) + j);
        out_value[out] = m.r0;
        out_value[out + 1u] = m.r1;
        out_value[out + 2u] = m.r2;
    }
}

// The model-to-crowd matrix: at p, forward f along the heading projected
// off up u (where that is zero: the world axis least along u, projected),
// model up uc along u, scaled, after moving back along f. Mirror:
// src/crowd/characters.rs placement_rows.
fn placement(p: vec3<f32>, heading: vec3<f32>, u: vec3<f32>, f: vec3<f32>, uc: vec3<f32>, scale: f32, back: f32) -> Rows {
    var h = heading - u * dot(heading, u);
    let l = length(h);
    if l > 0.0 {
        h = h / l;
    } else {
        let au = abs(u);
        var ax = vec3<f32>(0.0, 0.0, 1.0);
        if au.x <= au.y && au.x <= au.z {
            ax = vec3<f32>(1.0, 0.0, 0.0);
        } else if au.y <= au.z {
            ax = vec3<f32>(0.0, 1.0, 0.0);
        }
        h = normalize(ax - u * dot(ax, u));
    }
    let sw = cross(u, h);
    let sc = cross(uc, f);
    let r0 = (f * h.x + uc * u.x + sc * sw.x) * scale;
    let r1 = (f * h.y + uc * u.y + sc * sw.y) * scale;
    let r2 = (f * h.z + uc * u.z + sc * sw.z) * scale;
    return Rows(
        vec4<f32>(r0, p.x - back * dot(r0, f)),
        vec4<f32>(r1, p.y - back * dot(r1, f)),
        vec4<f32>(r2, p.z - back * dot(r2, f)),
    );
}
