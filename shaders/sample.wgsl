// Reparameterized sampling: for (track, profile, τ) queries, s = σ(τ), then
// T(s) from the track's arc-length table (binary search, linear
// interpolation, optional Newton steps on the true curve), then the
// position and the velocity (unit tangent × L σ'(τ)), per unit of τ.
// The tables hold true arc lengths (shaders/arclen.wgsl), so the Newton
// steps solve arc(t0, t) = sL − S(t0) with the same Gauss-Legendre panels,
// inside the key segment's piece of the table interval that holds the
// point, starting from the inverse of that piece's cubic Hermite (its end
// speeds).
// Mirror: src/cpu/sample.rs. Prepended at load time: shared/types.wgsl,
// shared/rotation.wgsl, shared/track.wgsl, shared/output.wgsl. params.first: the first track of the table chunk;
// each track's table entries and start in grids (Grid); params.flags: bit 0
// derivative, bits 8..15 Newton steps.


struct Profile {
    // PROFILE_*
    kind: u32,
    first_point: u32,
    point_count: u32,
    _pad0: u32,
    ease_in: f32,
    ease_out: f32,
    _pad1: f32,
    _pad2: f32,
}

struct SampleQuery {
    track: u32,
    profile: u32,
    tau: f32,
    _pad: u32,
}

// One agent of a crowd: its path, profile, loop mode, start time (a
// two-float), 1 / duration, and the duration as a two-float whose high
// part has 8 significant bits (n * duration_hi is exact for n < 2^16);
// slot: its index in the crowd, where the frame writes it.
struct Agent {
    track: u32,
    profile: u32,
    loop_mode: u32,
    side: u32,
    start_hi: f32,
    start_lo: f32,
    inv_duration: f32,
    duration_hi: f32,
    duration_lo: f32,
    offset: f32,
    slot: u32,
    // a particle's first attribute track and which attributes it has
    attr_first: u32,
    attr_mask: u32,
    // where its own lane length corrections start in the tables binding
    // (read only where its side narrows: lane slot > 0)
    lane_base: u32,
}

// The frame time of a crowd dispatch (a two-float) and the crowd's up
// vector (for SIDE_UP offsets).
struct Frame {
    time_hi: f32,
    time_lo: f32,
    // vec4s an instance (2, or 3 + attributes with particles)
    stride: u32,
    attributes: u32,
    up: vec4<f32>,
    // the bits of a missing attribute (a quiet NaN: WGSL rejects a NaN
    // constant expression, so it comes from the host at run time)
    missing: u32,
}

const PARAM_NEWTON_SHIFT: u32 = 8u;
const PARAM_NEWTON_MASK: u32 = 255u;
const LOOP_ONCE: u32 = 0u;
const LOOP_REPEAT: u32 = 1u;
const LOOP_PING_PONG: u32 = 2u;
const LOOP_LIFE: u32 = 3u;
const SIDE_NONE: u32 = 0u;
const SIDE_PLANE: u32 = 1u;
const SIDE_UP: u32 = 2u;
const PROFILE_CONSTANT: u32 = 0u;
const PROFILE_SINE: u32 = 1u;
const PROFILE_EASE: u32 = 2u;
const PROFILE_TABLE: u32 = 3u;
const PI: f32 = 3.14159265358979;

@group(0) @binding(6) var<storage, read> tables: array<f32>;
@group(0) @binding(7) var<storage, read> sample_queries: array<SampleQuery>;
// the profiles, two words each (Profile's fields), then the table
// profiles' points (τ, σ bits, 0, 0) at Profile.first_point: one binding,
// so that the stage keeps to WebGPU's default 8 storage buffers
@group(0) @binding(8) var<storage, read> profile_words: array<vec4<u32>>;
// the crowd entry's agents (in the slot of the sample queries) and frame
@group(0) @binding(7) var<storage, read> agents: array<Agent>;
@group(0) @binding(10) var<uniform> frame: Frame;
// The lanes of lane `lane` at table entry e: its side's (Θ, λ κ, λ, slot) —
// the turning per unit of offset, its rate per unit length, the narrowing,
// and how many intervals before it the narrowing changes across (a lane's
// length is S − d Θ plus, past such intervals, its own correction number
// `slot` from the agent's lane_base: src/crowd/lane.rs lane_lengths).
// A crowd's `tables` binding holds them after the tables, from params.lanes:
// eight f32 per table entry, the lanes to the left of the path, then those
// to its right (Crowd::turns); the corrections follow from 9 params.lanes.
fn lane_at(e: u32, lane: f32) -> vec4<f32> {
    let o = params.lanes + 8u * e + select(4u, 0u, lane > 0.0);
    return vec4<f32>(tables[o], tables[o + 1u], tables[o + 2u], tables[o + 3u]);
}

// Profile i of the profile words.
fn profile_at(i: u32) -> Profile {
    let a = profile_words[2u * i];
    let b = bitcast<vec4<f32>>(profile_words[2u * i + 1u]);
    return Profile(a.x, a.y, a.z, 0u, b.x, b.y, 0.0, 0.0);
}

// Point k of the table profiles: (τ, σ).
fn profile_point(k: u32) -> vec2<f32> {
    return bitcast<vec2<f32>>(profile_words[k].xy);
}

// (σ(τ), σ'(τ)), τ clamped to [0, 1].
fn sigma(p: Profile, tau: f32) -> vec2<f32> {
    let x = clamp(tau, 0.0, 1.0);
    switch p.kind {
        case PROFILE_SINE: {
            // (rot_sin_cos, to about an ulp: WGSL's sin and cos may be off
            // by 2^-11, which SwiftShader's are, 7e-4 of a path here)
            let sc = rot_sin_cos(x * PI - PI / 2.0);
            return vec2<f32>((sc.x + 1.0) / 2.0, PI / 2.0 * sc.y);
        }
        case PROFILE_EASE: {
            let a = p.ease_in;
            let b = p.ease_out;
            let v = 2.0 / (1.0 + b - a);
            if x < a {
                return vec2<f32>(v * x * x / (2.0 * a), v * x / a);
            }
            if x <= b {
                return vec2<f32>(v * a / 2.0 + v * (x - a), v);
            }
            return vec2<f32>(1.0 - v * (1.0 - x) * (1.0 - x) / (2.0 * (1.0 - b)), v * (1.0 - x) / (1.0 - b));
        }
        case PROFILE_TABLE: {
            // last point with τ <= x, among the first n - 1
            var lo = p.first_point;
            var hi = p.first_point + p.point_count - 1u;
            while hi - lo > 1u {
                let mid = (lo + hi) / 2u;
                if profile_point(mid).x <= x {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let a = profile_point(lo);
            let b = profile_point(lo + 1u);
            let slope = (b.y - a.y) / (b.x - a.x);
            return vec2<f32>(a.y + (x - a.x) * slope, slope);
        }
        default: {
            return vec2<f32>(x, 1.0);
        }
    }
}

// The u in [0, 1] where the cubic S(u) with S(0) = 0, S(1) = ds and end
// slopes d0, d1 (per unit of u, capped at 3 ds so that it is monotone)
// reaches frac * ds: three Newton steps on the cubic inside a shrinking
// bracket, bisection where a step would leave it. Mirror:
// src/cpu/sample.rs arc_inverse.
fn arc_inverse(d0: f32, d1: f32, ds: f32, frac: f32) -> f32 {
    if !(ds > 0.0) {
        return frac;
    }
    let cap = 3.0 * ds;
    var a0 = 0.0;
    if d0 >= 0.0 {
        a0 = min(d0, cap) / ds;
    }
    var a1 = 0.0;
    if d1 >= 0.0 {
        a1 = min(d1, cap) / ds;
    }
    let c1 = a0;
    let c2 = 3.0 - 2.0 * a0 - a1;
    let c3 = a0 + a1 - 2.0;
    var lo = 0.0;
    var hi = 1.0;
    var u = frac;
    for (var i = 0u; i < 3u; i++) {
        let f = ((c3 * u + c2) * u + c1) * u - frac;
        if f < 0.0 {
            lo = u;
        } else {
            hi = u;
        }
        let d = (3.0 * c3 * u + 2.0 * c2) * u + c1;
        let next = u - f / d;
        if d > 0.0 && next >= lo && next <= hi {
            u = next;
        } else {
            u = 0.5 * (lo + hi);
        }
    }
    return u;
}

// Where the Newton steps start in a piece [0, width] of arc ds whose
// speeds are v0, v1 at its ends: the fraction frac of the arc through the
// inverse of the piece's cubic Hermite S(t) (slopes the speeds). Exact
// where |p'| is a quadratic in t, off by O(width^4) where it is smooth
// (the straight line: O(width^2)). Mirror: src/cpu/sample.rs
// hermite_guess.
fn hermite_guess(v0: f32, v1: f32, width: f32, ds: f32, frac: f32) -> f32 {
    return min(max(arc_inverse(v0 * width, v1 * width, ds, frac) * width, 0.0), width);
}

// The motion's point for track ti (of this chunk) at τ under profile p:
// value, unit tangent, and L σ'(τ) (the speed along it per unit of τ).
struct Motion {
    value: vec4<f32>,
    dir: vec4<f32>,
    speed: f32,
    // the lane's narrowing here (1 on the path and on unnarrowed lanes)
    scale: f32,
    // the parts of the lane's own velocity per unit of time: (|p'|,
    // lane λ κ |p'|, lane dλ/dt) — along the path's tangent, against its
    // turning (`turned`) and along its left normal
    lean: vec3<f32>,
}

// A lane's own length correction at a table entry of its lanes e: 0 while
// the slot is 0. Mirror: src/cpu/sample.rs lane_fix.
fn lane_fix(e: vec4<f32>, lane_base: u32) -> f32 {
    let k = u32(e.w);
    if k == 0u {
        return 0.0;
    }
    return tables[lane_base + k - 1u];
}

// Table entry i of the lane `lane` to the left of the track whose table
// starts at base: S_i − lane Θ_i and the lane's own correction (the track's
// own S_i on lane 0).
fn lane_entry(base: u32, i: u32, lane: f32, lane_base: u32) -> f32 {
    if lane == 0.0 {
        return tables[base + i];
    }
    let e = lane_at(base + i, lane);
    return tables[base + i] - lane * e.x + lane_fix(e, lane_base);
}

// The path's arc x in [0, ds] from the start of table interval i (base +
// i) where the lane `lane` has gone `r` of its own length: x − lane (Θ(x)
// − Θ_i) + c x / ds = r, with Θ the cubic Hermite in arc length of the
// interval's end turnings and their rates and c the lane's own correction
// across the interval; four Newton steps kept inside the bracket
// (bisection where one would leave it), from x = ds · frac.
// Mirror: src/cpu/sample.rs lane_arc.
fn lane_arc(base: u32, i: u32, lane: f32, lane_base: u32, ds: f32, r: f32, frac: f32) -> f32 {
    if !(ds > 0.0) {
        return 0.0;
    }
    let e0 = lane_at(base + i, lane);
    let e1 = lane_at(base + i + 1u, lane);
    let dth = e1.x - e0.x;
    // (the lane's own correction, linear across the interval)
    let drift = (lane_fix(e1, lane_base) - lane_fix(e0, lane_base)) / ds;
    var lo = 0.0;
    var hi = ds;
    var x = frac * ds;
    for (var n = 0u; n < 4u; n++) {
        let u = x / ds;
        let u2 = u * u;
        let th = dth * (3.0 * u2 - 2.0 * u2 * u) + ds * (e0.y * (u2 * u - 2.0 * u2 + u) + e1.y * (u2 * u - u2));
        let dthdx = (dth * (6.0 * u - 6.0 * u2)) / ds + e0.y * (3.0 * u2 - 4.0 * u + 1.0) + e1.y * (3.0 * u2 - 2.0 * u);
        let f = x - lane * th + drift * x - r;
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let dfdx = 1.0 - lane * dthdx + drift;
        let next = x - f / dfdx;
        if dfdx > 0.0 && next >= lo && next <= hi {
            x = next;
        } else {
            x = 0.5 * (lo + hi);
        }
    }
    return x;
}

fn reparam(ti: u32, profile: u32, tau: f32, lane: f32, lane_base: u32) -> Motion {
    let g = grids[ti];
    let entries = g.samples;
    let base = g.table_base - grids[params.first].table_base;
    let total = lane_entry(base, entries - 1u, lane, lane_base);
    let sd = sigma(profile_at(profile), tau);
    let goal = sd.x * total;
    // the table interval holding the goal: last entry <= goal
    var lo = 0u;
    var hi = entries - 1u;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if lane_entry(base, mid, lane, lane_base) <= goal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s0 = tables[base + lo];
    let s1 = tables[base + lo + 1u];
    var frac = 0.0;
    if lane == 0.0 {
        if s1 > s0 {
            frac = clamp((goal - s0) / (s1 - s0), 0.0, 1.0);
        }
    } else {
        // the lane's fraction of its own interval, then the path's arc there
        let l0 = lane_entry(base, lo, lane, lane_base);
        let l1 = lane_entry(base, lo + 1u, lane, lane_base);
        if l1 > l0 {
            let lf = clamp((goal - l0) / (l1 - l0), 0.0, 1.0);
            let ds = s1 - s0;
            if ds > 0.0 {
                frac = clamp(lane_arc(base, lo, lane, lane_base, ds, lf * (l1 - l0), lf) / ds, 0.0, 1.0);
            }
        }
    }
    let tr = tracks[ti];
    let t0 = grid_time_of(tr, g, lo);
    let t1 = grid_time_of(tr, g, lo + 1u);
    let width = time_diff(t1.x, t1.y, t0.x, t0.y);
    var d = frac * width;
    // every evaluation below is at or after t0: one walk from there
    var w = walk_start(tr, t0.x, t0.y);
    let newton = (params.flags >> PARAM_NEWTON_SHIFT) & PARAM_NEWTON_MASK;
    if newton > 0u && total > 0.0 {
        // the table holds true arc lengths: the arc still to go from t0
        let goal_arc = frac * (s1 - s0);
        // the interval's key-segment piece [a, b] (offsets from t0) that
        // holds it, the arc before that piece and the piece's own: inside a
        // piece |p'| is smooth, so the start below and Newton's steps
        // converge as they should (across a key it may kink)
        let last = tr.first_segment + tr.segment_count - 1u;
        var seg = w.seg;
        var s = w.s;
        var a = 0.0;
        var b = width;
        var before = 0.0;
        var piece = 0.0;
        // the pieces end at key segments' ends and at their slow points;
        // k is the next slow point of seg to look at
        var k = 0u;
        loop {
            let start = time_diff(s.t_hi, s.t_lo, t0.x, t0.y);
            let seg_end = start + s.dt;
            var end = seg_end;
            var at_slow = false;
            loop {
                if k >= 2u {
                    break;
                }
                let x = start + select(s.slow.y, s.slow.x, k == 0u) * s.dt;
                if x > a && x < seg_end {
                    end = x;
                    at_slow = true;
                    break;
                }
                k += 1u;
            }
            b = min(end, width);
            if end >= width || (!at_slow && seg >= last) {
                piece = max((s1 - s0) - before, 0.0);
                break;
            }
            var arc = 0.0;
            if b > a {
                arc = gl5(tr, s, t0, a, b);
            }
            if before + arc >= goal_arc {
                piece = arc;
                break;
            }
            before += arc;
            a = b;
            if at_slow {
                k += 1u;
            } else {
                seg += 1u;
                s = segments[seg];
                k = 0u;
            }
        }
        let goal = goal_arc - before;
        var pf = 0.0;
        if piece > 0.0 {
            pf = clamp(goal / piece, 0.0, 1.0);
        }
        let v0 = speed_on(tr, s, t0, a);
        let v1 = speed_on(tr, s, t0, b);
        d = a + hermite_guess(v0, v1, b - a, piece, pf);
        // Newton on the true curve, safeguarded: the arc from a minus the
        // goal changes sign in [lo_d, hi_d]
        var lo_d = a;
        var hi_d = b;
        for (var n = 0u; n < newton; n++) {
            var arc = 0.0;
            if d > a {
                arc = gl5(tr, s, t0, a, d);
            }
            let f = arc - goal;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo_d = d;
            } else {
                hi_d = d;
            }
            let speed = speed_on(tr, s, t0, d);
            let next = d - f / speed;
            if next == d {
                break;
            }
            if speed > 0.0 && next >= lo_d && next <= hi_d {
                d = next;
            } else {
                d = 0.5 * (lo_d + hi_d);
            }
        }
    }
    // at the interval's end, its exact time (t0 + width may round past it)
    var r: Sample;
    if d >= width {
        r = walk_eval(&w, t1.x, t1.y);
    } else {
        r = walk_eval(&w, t0.x, t0.y + d);
    }
    let speed = length(r.deriv);
    var dir = vec4<f32>(0.0);
    if speed > 0.0 {
        dir = r.deriv / speed;
    }
    // the lane's narrowing at the point and its turning rate λ κ: linear
    // in time across the interval; the lane's velocity from them
    // (q = p + lane λ n: q' = p' + lane λ n' + lane λ' n)
    var scale = 1.0;
    var lean = vec3<f32>(speed, 0.0, 0.0);
    if lane != 0.0 {
        let e0 = lane_at(base + lo, lane);
        let e1 = lane_at(base + lo + 1u, lane);
        var f = 0.0;
        var rate = 0.0;
        if width > 0.0 {
            f = clamp(d / width, 0.0, 1.0);
            rate = (e1.z - e0.z) / width;
        }
        scale = e0.z + (e1.z - e0.z) * f;
        let bend = e0.y + (e1.y - e0.y) * f;
        lean = vec3<f32>(speed, lane * bend * speed, lane * rate);
    }
    return Motion(r.value, dir, total * sd.y, scale, lean);
}

@compute @workgroup_size(64)
fn sample(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let q = sample_queries[i];
    let m = reparam(q.track, q.profile, q.tau, 0.0, 0u);
    store(i, Sample(m.value, m.dir * m.speed));
}

// time - start of an agent at the frame time, exactly, as a two-float
// (TwoSum on the high parts; it needs IEEE addition, which WGSL keeps).
fn since_start(a: Agent) -> vec2<f32> {
    let s = frame.time_hi - a.start_hi;
    let bb = s - frame.time_hi;
    let err = (frame.time_hi - (s - bb)) + (-a.start_hi - bb);
    return vec2<f32>(s, err + (frame.time_lo - a.start_lo));
}

// τ of an agent at the frame time: (time - start) / duration, then its loop
// mode; returns (τ, direction sign: -1 on a ping-pong backward leg).
// time - start is formed exactly as a two-float (since_start), and whole
// periods are taken off in two-float before dividing, so an agent looping
// for hours keeps its phase to about 1e-6 of a period.
fn agent_tau(a: Agent) -> vec2<f32> {
    return agent_leg(a).xy;
}

// agent_tau and the whole legs walked before this one (passes of a loop,
// legs of a ping-pong; 0 for once). Mirror: src/cpu/sample.rs agent_leg.
fn agent_leg(a: Agent) -> vec3<f32> {
    let since = since_start(a);
    let s = since.x;
    let lo = since.y;
    if a.loop_mode == LOOP_ONCE || a.loop_mode == LOOP_LIFE {
        return vec3<f32>(clamp((s + lo) * a.inv_duration, 0.0, 1.0), 1.0, 0.0);
    }
    let n = floor((s + lo) * a.inv_duration);
    let r = ((s - n * a.duration_hi) + lo) - n * a.duration_lo;
    let v = r * a.inv_duration;
    let m = n + floor(v);
    let x = v - floor(v);
    if a.loop_mode == LOOP_PING_PONG && m - 2.0 * floor(m * 0.5) != 0.0 {
        return vec3<f32>(1.0 - x, -1.0, m);
    }
    return vec3<f32>(x, 1.0, m);
}

// An agent's motion at the frame time: its tau (and direction sign), and
// its position (moved sideways) and heading (the unit tangent in the
// direction of travel).
struct AgentMotion {
    tau: vec2<f32>,
    position: vec4<f32>,
    heading: vec4<f32>,
}

fn agent_motion(a: Agent) -> AgentMotion {
    let tau = agent_tau(a);
    var lane = 0.0;
    if a.side != SIDE_NONE {
        lane = a.offset;
    }
    let m = reparam(a.track, a.profile, tau.x, lane, a.lane_base);
    // (the lane is the path's: to its left both ways, also on a
    // ping-pong agent's way back)
    let n = left_of(m.dir, a);
    var h = m.dir;
    if lane != 0.0 {
        // the lane's own tangent (the path's where it is zero)
        let g = m.dir * m.lean.x - turned(m.dir, a) * m.lean.y + n * m.lean.z;
        let l = length(g);
        if l > 0.0 {
            h = g / l;
        }
    }
    return AgentMotion(tau, m.value + n * (lane * m.scale), h * tau.y);
}

// Every agent of the crowd at the frame time into the instance buffer (bound
// at binding 4, two vec4s an agent at its slot, params.base + i or the
// agent's own with PARAM_SLOTS: src/packed/layout.rs CrowdInstance):
// position and heading.
@compute @workgroup_size(64)
fn crowd(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let a = agents[i];
    let m = agent_motion(a);
    // (consecutive agents write consecutive instances: a store the
    // compiler sees is contiguous, a tenth faster on lavapipe than at
    // a.slot)
    let slot = agent_slot(i, a);
    out_value[2u * slot] = m.position;
    out_value[2u * slot + 1u] = m.heading;
}

// The same for a crowd of characters (src/crowd/characters.rs): instances
// of three vec4s, position, heading and gait = (phase, rate, 0, 0): the
// phase of the character's clip (the distance walked over its stride, in
// cycles, in [0, 1]) and its rate (cycles per second: the agent's speed
// over its stride). The agent's attr_first and attr_mask hold its cycles
// per leg (its lane's length over its stride) as a two-float whose high
// part has 8 significant bits (split_short: legs · hi is exact below 2^16
// legs). Mirror: src/crowd/characters.rs CrowdCharacters::gait_f32.
@compute @workgroup_size(64)
fn crowd_characters(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let a = agents[i];
    let m = agent_motion(a);
    let o = 3u * agent_slot(i, a);
    out_value[o] = m.position;
    out_value[o + 1u] = m.heading;
    out_value[o + 2u] = agent_gait(a);
}

fn agent_gait(a: Agent) -> vec4<f32> {
    let leg = agent_leg(a);
    let sd = sigma(profile_at(a.profile), leg.x);
    var within = sd.x;
    if leg.y < 0.0 {
        within = 1.0 - sd.x;
    }
    let c_hi = bitcast<f32>(a.attr_first);
    let c_lo = bitcast<f32>(a.attr_mask);
    let k = leg.z * c_hi;
    let w = (k - floor(k)) + (leg.z * c_lo + within * c_lo) + within * c_hi;
    var rate = sd.y * (c_hi + c_lo) * a.inv_duration;
    if a.loop_mode == LOOP_ONCE && (leg.x <= 0.0 || leg.x >= 1.0) {
        rate = 0.0;
    }
    return vec4<f32>(w - floor(w), rate, 0.0, 0.0);
}

// The same for a crowd with particles: instances of frame.stride vec4s
// (`particle`).
@compute @workgroup_size(64)
fn crowd_particles(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = flat_index(gid, groups);
    if i >= params.count {
        return;
    }
    let a = agents[i];
    let m = agent_motion(a);
    particle(frame.stride * agent_slot(i, a), m.position, m.heading, a, m.tau.x);
}

// The instance dispatch entry `i` (agent `a`) writes.
fn agent_slot(i: u32, a: Agent) -> u32 {
    if (params.flags & PARAM_SLOTS) != 0u {
        return a.slot;
    }
    return params.base + i;
}

// A crowd with particles: at instance word `o`, the position, the heading,
// life = (age or tau, alive: 1 or 0, 0, 0) and each attribute at the age
// (NaN where the particle lacks it or is not alive; walkers have none and
// are alive). A particle lives on [start, start + duration) of the exact
// time - start; its age is its tau (a particle's loop mode is once).
fn particle(o: u32, p: vec4<f32>, h: vec4<f32>, a: Agent, tau: f32) {
    out_value[o] = p;
    out_value[o + 1u] = h;
    let age = tau;
    var alive = true;
    if a.loop_mode == LOOP_LIFE {
        let since = since_start(a);
        let d = since.x + since.y;
        alive = d >= 0.0 && d < a.duration_hi + a.duration_lo;
    }
    out_value[o + 2u] = vec4<f32>(age, select(0.0, 1.0, alive), 0.0, 0.0);
    // (NaN from the uniform: a constant one is a shader-creation error)
    let nan = vec4<f32>(bitcast<f32>(frame.missing));
    var k = 0u;
    for (var j = 0u; j < frame.attributes; j++) {
        var v = nan;
        if ((a.attr_mask >> j) & 1u) != 0u {
            if alive {
                // the track's own time after its first key
                let tr = tracks[a.attr_first + k];
                v = eval_track(a.attr_first + k, age - tr.t0_hi, -tr.t0_lo).value;
            }
            k += 1u;
        }
        out_value[o + 3u + j] = v;
    }
}

// n' = −κ |p'| turned(h) for the path's tangent h and its turning rate κ
// (Crowd::turns): h itself in 2-D; in 3-D h across up over its squared
// length (κ weighs the turning about up by that length); zero where h is
// along up or zero.
fn turned(h: vec4<f32>, a: Agent) -> vec4<f32> {
    if a.side == SIDE_UP {
        let u = frame.up;
        let c = h - u * dot(h, u);
        let l2 = dot(c, c);
        if l2 > 0.0 {
            return c / l2;
        }
        return vec4<f32>(0.0);
    }
    return h;
}

// The unit normal to the left of the path's tangent `h` (a unit vector or
// zero) for agent a's side: in 2-D (-h.y, h.x), in 3-D up x h over its
// length (zero where h is along up or zero, and for agents without a side).
fn left_of(h: vec4<f32>, a: Agent) -> vec4<f32> {
    if a.side == SIDE_PLANE {
        return vec4<f32>(-h.y, h.x, 0.0, 0.0);
    }
    if a.side == SIDE_UP {
        let u = frame.up;
        let c = vec3<f32>(u.y * h.z - u.z * h.y, u.z * h.x - u.x * h.z, u.x * h.y - u.y * h.x);
        let l = sqrt(c.x * c.x + c.y * c.y + c.z * c.z);
        if l > 0.0 {
            return vec4<f32>(c / l, 0.0);
        }
    }
    return vec4<f32>(0.0);
}
