//! Scalar-generic quaternion arithmetic (f64, f32 and dual numbers), the
//! formulas the CPU reference, the f32 mirror and (by hand, in WGSL) the
//! shader share.

use std::ops::{Add, Div, Mul, Neg, Sub};

// ---- scalar-generic quaternion arithmetic ---------------------------------

/// The scalar operations the quaternion formulas need: f64, f32 and
/// [`Dual`] implement it.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn c(x: f64) -> Self;
    /// The value (for branch decisions).
    fn val(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// `atan2(self, x)`.
    fn atan2(self, x: Self) -> Self;
}

impl Real for f64 {
    fn c(x: f64) -> Self {
        x
    }
    fn val(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
}

impl Real for f32 {
    fn c(x: f64) -> Self {
        x as f32
    }
    fn val(self) -> f64 {
        self as f64
    }
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    fn sin(self) -> Self {
        f32::sin(self)
    }
    fn cos(self) -> Self {
        f32::cos(self)
    }
    fn atan2(self, x: Self) -> Self {
        f32::atan2(self, x)
    }
}

/// A first-order dual number `v + d ε` (ε² = 0) over f64 or f32:
/// forward-mode derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<T = f64> {
    /// Value.
    pub v: T,
    /// Derivative.
    pub d: T,
}

impl<T: Real> Dual<T> {
    /// A constant.
    pub fn constant(v: T) -> Self {
        Self { v, d: T::c(0.0) }
    }
    /// The variable at `x`.
    pub fn var(x: T) -> Self {
        Self { v: x, d: T::c(1.0) }
    }
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let v = self.v / o.v;
        Self {
            v,
            d: (self.d - v * o.d) / o.v,
        }
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Self {
            v: -self.v,
            d: -self.d,
        }
    }
}
impl<T: Real> Real for Dual<T> {
    fn c(x: f64) -> Self {
        Self::constant(T::c(x))
    }
    fn val(self) -> f64 {
        self.v.val()
    }
    fn sqrt(self) -> Self {
        let v = self.v.sqrt();
        let d = if v.val() > 0.0 {
            self.d / (T::c(2.0) * v)
        } else {
            T::c(0.0)
        };
        Self { v, d }
    }
    fn sin(self) -> Self {
        Self {
            v: self.v.sin(),
            d: self.d * self.v.cos(),
        }
    }
    fn cos(self) -> Self {
        Self {
            v: self.v.cos(),
            d: -(self.d * self.v.sin()),
        }
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        let d = if r2.val() > 0.0 {
            (x.v * self.d - self.v * x.d) / r2
        } else {
            T::c(0.0)
        };
        Self {
            v: self.v.atan2(x.v),
            d,
        }
    }
}

/// Hamilton product of `[x, y, z, w]` quaternions.
pub fn qmul<S: Real>(a: [S; 4], b: [S; 4]) -> [S; 4] {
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
pub fn conj<S: Real>(a: [S; 4]) -> [S; 4] {
    [-a[0], -a[1], -a[2], a[3]]
}

pub(super) fn add<S: Real>(a: [S; 4], b: [S; 4]) -> [S; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

pub(super) fn scale<S: Real>(a: [S; 4], s: S) -> [S; 4] {
    a.map(|x| x * s)
}

/// `q / |q|`.
pub fn normalize<S: Real>(q: [S; 4]) -> [S; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|x| x / n)
}

// Below this squared half-angle the series forms are used: their
// truncation error is below 1e-18 relative.
const SMALL: f64 = 1e-6;

/// log of a unit quaternion: `θ/2 · axis` (half the rotation vector).
/// Near the identity (and for w > 0) a series avoids 0/0; the identity
/// and −1 both give zero.
pub fn log_unit<S: Real>(q: [S; 4]) -> [S; 3] {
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
pub fn exp_pure<S: Real>(u: [S; 3]) -> [S; 4] {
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
pub fn slerp<S: Real>(a: [S; 4], b: [S; 4], w: S) -> [S; 4] {
    let l = log_unit(qmul(conj(a), b));
    qmul(a, exp_pure([l[0] * w, l[1] * w, l[2] * w]))
}
