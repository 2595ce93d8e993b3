// Rotation segments: unit quaternions [x, y, z, w] with their derivative,
// carried as dual numbers (value, d/du) through slerp, nlerp, squad and the
// normalised cubic. Mirror: src/rotation.rs (eval_generic over Dual<f32>),
// used by src/cpu/eval.rs.
// Prepended at load time after shared/types.wgsl.

// GpuTrack.flags bits ROT_SHIFT.. hold the rotation kind (0: not a rotation)
const ROT_SHIFT: u32 = 1u;
const ROT_MASK: u32 = 7u;
const ROT_SLERP: u32 = 1u;
const ROT_NLERP: u32 = 2u;
const ROT_SQUAD: u32 = 3u;
const ROT_CUBIC: u32 = 4u;

// Below this squared half-angle, series forms (truncation < 1e-18).
const ROT_SMALL: f32 = 1e-6;

// sin, cos and atan2 to about an ulp: WGSL's built-ins may be far less
// exact (the Vulkan spec allows 2^-11 absolute for sin and cos, and
// lavapipe's cost slerp ten times the error of the CPU's f32 library).
// Cody-Waite reduction by pi/2 in three parts, then Cephes' single-
// precision minimax polynomials on [-pi/4, pi/4].
fn rot_sin_cos(x: f32) -> vec2<f32> {
    let j = round(x * 0.63661977236758134);
    let r = ((x - j * 1.5703125) - j * 4.837512969970703125e-4) - j * 7.54978995489188216e-8;
    let z = r * r;
    let sn = r + r * z * (-1.6666654611e-1 + z * (8.3321608736e-3 + z * -1.9515295891e-4));
    let cs = 1.0 - 0.5 * z + z * z * (4.166664568298827e-2 + z * (-1.388731625493765e-3 + z * 2.443315711809948e-5));
    let q = i32(j) & 3;
    if q == 0 {
        return vec2<f32>(sn, cs);
    } else if q == 1 {
        return vec2<f32>(cs, -sn);
    } else if q == 2 {
        return vec2<f32>(-sn, -cs);
    }
    return vec2<f32>(-cs, sn);
}

fn rot_atan2(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let mx = max(ax, ay);
    if mx == 0.0 {
        return 0.0;
    }
    let a = min(ax, ay) / mx;
    // atan on [0, 1]: about pi/4 for a > tan(pi/8)
    var base = 0.0;
    var t = a;
    if a > 0.41421356237309503 {
        base = 0.78539816339744831;
        t = (a - 1.0) / (a + 1.0);
    }
    let z = t * t;
    var r = base + ((((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z - 3.33329491539e-1) * z * t + t);
    if ay > ax {
        r = 1.5707963267948966 - r;
    }
    if x < 0.0 {
        r = 3.1415926535897932 - r;
    }
    return select(r, -r, y < 0.0);
}

// A quaternion and its derivative.
struct DQ {
    v: vec4<f32>,
    d: vec4<f32>,
}

fn qmul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    );
}

fn qconj(a: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(-a.xyz, a.w);
}

fn dq_mul(a: DQ, b: DQ) -> DQ {
    return DQ(qmul(a.v, b.v), qmul(a.d, b.v) + qmul(a.v, b.d));
}

fn dq_conj(a: DQ) -> DQ {
    return DQ(qconj(a.v), qconj(a.d));
}

// log of a unit quaternion: half the rotation vector (w = 0).
fn dq_log(q: DQ) -> DQ {
    let n2 = dot(q.v.xyz, q.v.xyz);
    let dn2 = 2.0 * dot(q.v.xyz, q.d.xyz);
    let w = q.v.w;
    let dw = q.d.w;
    var g = 0.0;
    var dg = 0.0;
    if n2 < ROT_SMALL && w > 0.0 {
        // atan2(n, w)/n = (1/w)(1 - r2/3 + r2^2/5), r2 = n2/w^2
        let r = 1.0 / w;
        let dr = -dw * r * r;
        let r2 = n2 * r * r;
        let dr2 = dn2 * r * r + n2 * 2.0 * r * dr;
        let p = 1.0 - r2 / 3.0 + r2 * r2 / 5.0;
        let dp = -dr2 / 3.0 + 2.0 * r2 * dr2 / 5.0;
        g = r * p;
        dg = dr * p + r * dp;
    } else if n2 > 0.0 {
        let n = sqrt(n2);
        let dn = dn2 / (2.0 * n);
        let th = rot_atan2(n, w);
        let dth = (w * dn - n * dw) / (n2 + w * w);
        g = th / n;
        dg = (dth - g * dn) / n;
    }
    return DQ(vec4<f32>(q.v.xyz * g, 0.0), vec4<f32>(q.d.xyz * g + q.v.xyz * dg, 0.0));
}

// exp of a pure quaternion (xyz): [sin|u| u/|u|, cos|u|].
fn dq_exp(u: DQ) -> DQ {
    let n2 = dot(u.v.xyz, u.v.xyz);
    let dn2 = 2.0 * dot(u.v.xyz, u.d.xyz);
    var c: f32;
    var dc: f32;
    var s: f32;
    var ds: f32;
    if n2 < ROT_SMALL {
        c = 1.0 - n2 / 2.0 + n2 * n2 / 24.0;
        dc = -dn2 / 2.0 + n2 * dn2 / 12.0;
        s = 1.0 - n2 / 6.0 + n2 * n2 / 120.0;
        ds = -dn2 / 6.0 + n2 * dn2 / 60.0;
    } else {
        let n = sqrt(n2);
        let dn = dn2 / (2.0 * n);
        let sc = rot_sin_cos(n);
        c = sc.y;
        dc = -sc.x * dn;
        s = sc.x / n;
        ds = (sc.y * dn - s * dn) / n;
    }
    return DQ(vec4<f32>(u.v.xyz * s, c), vec4<f32>(u.d.xyz * s + u.v.xyz * ds, dc));
}

// a exp(w log(a* b)); w = (value, derivative).
fn dq_slerp(a: DQ, b: DQ, w: vec2<f32>) -> DQ {
    let l = dq_log(dq_mul(dq_conj(a), b));
    return dq_mul(a, dq_exp(DQ(l.v * w.x, l.d * w.x + l.v * w.y)));
}

fn dq_normalize(p: DQ) -> DQ {
    let n = length(p.v);
    let q = p.v / n;
    return DQ(q, (p.d - q * dot(q, p.d)) / n);
}

fn dq_const(v: vec4<f32>) -> DQ {
    return DQ(v, vec4<f32>(0.0));
}

// Rotation segment s at u in [0, 1]: the unit quaternion, and the
// world-frame angular velocity 2 (dq/du) q* per unit of u (xyz).
fn rotation_eval(s: Segment, u: f32, kind: u32) -> Sample {
    let h = vec2<f32>(u, 1.0);
    let x0 = dq_const(s.x0);
    let x3 = dq_const(s.x3);
    var q: DQ;
    switch kind {
        case ROT_SLERP: {
            q = dq_slerp(x0, x3, h);
        }
        case ROT_NLERP: {
            q = dq_normalize(DQ(s.x0 * (1.0 - u) + s.x3 * u, s.x3 - s.x0));
        }
        case ROT_SQUAD: {
            let w = vec2<f32>(2.0 * u * (1.0 - u), 2.0 - 4.0 * u);
            let a = dq_slerp(x0, x3, h);
            let b = dq_slerp(dq_const(s.x1), dq_const(s.x2), h);
            q = dq_normalize(dq_slerp(a, b, w));
        }
        default: {
            let c = bezier_eval(s, u);
            q = dq_normalize(DQ(c.value, c.deriv));
        }
    }
    let omega = 2.0 * qmul(q.d, qconj(q.v)).xyz;
    return Sample(q.v, vec4<f32>(omega, 0.0));
}
