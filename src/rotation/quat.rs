//! Scalar-generic quaternion arithmetic (f64, f32 and dual numbers), the
//! formulas the CPU reference, the f32 mirror and (by hand, in WGSL) the
//! shader share.

use crate::autodiff::Real;

// ---- scalar-generic quaternion arithmetic ---------------------------------

/// Hamilton product of `[x, y, z, w]` quaternions.
pub(crate) fn qmul<S: Real>(a: [S; 4], b: [S; 4]) -> [S; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// The conjugate (the inverse of a unit quaternion).
pub(crate) fn conj<S: Real>(a: [S; 4]) -> [S; 4] {
    [-a[0], -a[1], -a[2], a[3]]
}

pub(super) fn add<S: Real>(a: [S; 4], b: [S; 4]) -> [S; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

pub(super) fn scale<S: Real>(a: [S; 4], s: S) -> [S; 4] {
    a.map(|x| x * s)
}

/// `q / |q|`.
pub(crate) fn normalize<S: Real>(q: [S; 4]) -> [S; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|x| x / n)
}

// Below this squared half-angle the series forms are used: their
// truncation error is below 1e-18 relative.
const SMALL: f64 = 1e-6;

/// log of a unit quaternion: `θ/2 · axis` (half the rotation vector).
/// Near the identity (and for w > 0) a series avoids 0/0; the identity
/// and −1 both give zero.
pub(crate) fn log_unit<S: Real>(q: [S; 4]) -> [S; 3] {
    let [x, y, z, w] = q;
    let n2 = x * x + y * y + z * z;
    let g = if n2.val() < SMALL && w.val() > 0.0 {
        // atan2(n, w)/n = (1/w)(1 − r²/3 + r⁴/5), r = n/w
        let r = S::c(1.0) / w;
        let r2 = n2 * r * r;
        r * (S::c(1.0) - r2 / S::c(3.0) + r2 * r2 / S::c(5.0))
    } else if n2.val() == 0.0 {
        S::c(0.0)
    } else {
        let n = n2.sqrt();
        n.atan2(w) / n
    };
    [x * g, y * g, z * g]
}

/// exp of a pure quaternion `u` (half a rotation vector): `[sin|u| û, cos|u|]`.
pub(crate) fn exp_pure<S: Real>(u: [S; 3]) -> [S; 4] {
    let n2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    let (c, s) = if n2.val() < SMALL {
        let one = S::c(1.0);
        (
            one - n2 / S::c(2.0) + n2 * n2 / S::c(24.0),
            one - n2 / S::c(6.0) + n2 * n2 / S::c(120.0),
        )
    } else {
        let n = n2.sqrt();
        (n.cos(), n.sin() / n)
    };
    [u[0] * s, u[1] * s, u[2] * s, c]
}

/// `a exp(w log(a⁻¹ b))`: from a (w = 0) to b (w = 1) at constant angular
/// velocity along the arc that `a⁻¹ b` describes (the shorter one when
/// `a · b ≥ 0`).
pub(crate) fn slerp<S: Real>(a: [S; 4], b: [S; 4], w: S) -> [S; 4] {
    let l = log_unit(qmul(conj(a), b));
    qmul(a, exp_pure([l[0] * w, l[1] * w, l[2] * w]))
}
