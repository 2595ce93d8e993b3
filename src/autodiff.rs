//! Forward-mode automatic differentiation, one module for the crate:
//! [`Dual`], first order and generic over the scalar ([`Real`]: f64, f32,
//! or a dual itself), carries the angular velocity through the rotation
//! formulas on the CPU (and, written out by hand, in WGSL); [`Jet`], second
//! order in f64, gives the global interpolants p, p' and p'' from one pass
//! of their formulas. Both are exact to rounding: no step size, no
//! truncation error.

use std::ops::{Add, Div, Mul, Neg, Sub};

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
    #[inline]
    fn c(x: f64) -> Self {
        x
    }
    #[inline]
    fn val(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
}

impl Real for f32 {
    #[inline]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn val(self) -> f64 {
        self as f64
    }
    #[inline]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline]
    fn sin(self) -> Self {
        f32::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f32::cos(self)
    }
    #[inline]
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
    #[inline]
    pub fn constant(v: T) -> Self {
        Self { v, d: T::c(0.0) }
    }
    /// The variable at `x`.
    #[inline]
    pub fn var(x: T) -> Self {
        Self { v: x, d: T::c(1.0) }
    }
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    #[inline]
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
    #[inline]
    fn neg(self) -> Self {
        Self {
            v: -self.v,
            d: -self.d,
        }
    }
}
impl<T: Real> Real for Dual<T> {
    #[inline]
    fn c(x: f64) -> Self {
        Self::constant(T::c(x))
    }
    #[inline]
    fn val(self) -> f64 {
        self.v.val()
    }
    #[inline]
    fn sqrt(self) -> Self {
        let v = self.v.sqrt();
        let d = if v.val() > 0.0 {
            self.d / (T::c(2.0) * v)
        } else {
            T::c(0.0)
        };
        Self { v, d }
    }
    #[inline]
    fn sin(self) -> Self {
        Self {
            v: self.v.sin(),
            d: self.d * self.v.cos(),
        }
    }
    #[inline]
    fn cos(self) -> Self {
        Self {
            v: self.v.cos(),
            d: -(self.d * self.v.sin()),
        }
    }
    #[inline]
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

/// A value with its first and second derivative with respect to one variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// f.
    pub v: f64,
    /// f'.
    pub d: f64,
    /// f''.
    pub dd: f64,
}

impl Jet {
    /// A constant.
    #[inline]
    pub const fn constant(v: f64) -> Self {
        Self { v, d: 0.0, dd: 0.0 }
    }
    /// The variable itself at `x` (derivative 1).
    #[inline]
    pub const fn var(x: f64) -> Self {
        Self {
            v: x,
            d: 1.0,
            dd: 0.0,
        }
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
}
impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet {
            v: self.v - o.v,
            d: self.d - o.d,
            dd: self.dd - o.dd,
        }
    }
}
impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
}
impl Div for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, o: Jet) -> Jet {
        let v = self.v / o.v;
        let d = (self.d - v * o.d) / o.v;
        let dd = (self.dd - 2.0 * d * o.d - v * o.dd) / o.v;
        Jet { v, d, dd }
    }
}
