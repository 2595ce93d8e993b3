//! One interface for everything that has a value at a parameter: value
//! tracks, rotation tracks, cubic segments and Bezier curves of any degree.
//!
//! Small capabilities that build on each other, as in kurbo: [`Curve`]
//! (a domain, a value and its derivative at any parameter), then
//! [`crate::arclen::Path`] (a `DVec4`-valued curve with the parameters
//! where it may be less smooth) on which arc length, arc-length tables and
//! velocity control are written once.
//!
//! ```
//! use inbetween::curve::Curve;
//! use inbetween::{BezierCurve, Interpolation, RotationInterpolation, RotationKey, RotationTrack, Track};
//! use glam::{DQuat, DVec2};
//!
//! fn middle<C: Curve>(c: &C) -> C::Value {
//!     let (a, b) = c.domain();
//!     c.value(0.5 * (a + b))
//! }
//! let t = Track::from_pairs("x", &[(0.0, 0.0), (2.0, 4.0)], Interpolation::Linear)?;
//! assert_eq!(middle(&t).x, 2.0);
//! let r = RotationTrack::new("r", vec![RotationKey::new(0.0, DQuat::IDENTITY), RotationKey::new(1.0, DQuat::from_rotation_z(1.0))], RotationInterpolation::Slerp)?;
//! assert!(middle(&r).abs_diff_eq(DQuat::from_rotation_z(0.5), 1e-12));
//! let b = BezierCurve::new("b", &[DVec2::ZERO, DVec2::new(1.0, 2.0), DVec2::new(2.0, 0.0)])?;
//! assert_eq!(middle(&b).y, 1.0);
//! # Ok::<(), inbetween::Error>(())
//! ```

use crate::interp::bezier_curve::BezierCurve;
use crate::rotation::RotationTrack;
use crate::segment::CubicSegment;
use crate::track::Track;
use glam::{DQuat, DVec3, DVec4};

/// A parametric curve.
pub trait Curve {
    /// What it evaluates to (`DVec4` with the unused components zero for
    /// value tracks and Bezier curves, `DQuat` for rotations).
    type Value: Copy + std::fmt::Debug;
    /// Its derivative with respect to the parameter (for rotations the
    /// world-frame angular velocity, radians per unit).
    type Derivative: Copy + std::fmt::Debug;
    /// `(start, end)` of the parameter: a track's first and last key time,
    /// a segment's span, `(0, 1)` for a Bezier curve. Outside it each type
    /// follows its own rule (a track its extrapolation, a segment or a
    /// Bezier curve continues its polynomial).
    fn domain(&self) -> (f64, f64);
    /// The value at `t`.
    fn value(&self, t: f64) -> Self::Value;
    /// The value and its derivative at `t`.
    fn value_and_derivative(&self, t: f64) -> (Self::Value, Self::Derivative);
    /// The derivative at `t`.
    fn derivative(&self, t: f64) -> Self::Derivative {
        self.value_and_derivative(t).1
    }
}

impl Curve for Track {
    type Value = DVec4;
    type Derivative = DVec4;
    fn domain(&self) -> (f64, f64) {
        self.range()
    }
    fn value(&self, t: f64) -> DVec4 {
        self.eval(t)
    }
    fn value_and_derivative(&self, t: f64) -> (DVec4, DVec4) {
        let e = self.eval_full(t);
        (e.value, e.d1)
    }
}

impl Curve for RotationTrack {
    type Value = DQuat;
    type Derivative = DVec3;
    fn domain(&self) -> (f64, f64) {
        self.range()
    }
    fn value(&self, t: f64) -> DQuat {
        self.eval(t)
    }
    fn value_and_derivative(&self, t: f64) -> (DQuat, DVec3) {
        let e = self.eval_full(t);
        (e.q, e.omega)
    }
}

impl Curve for CubicSegment {
    type Value = DVec4;
    type Derivative = DVec4;
    fn domain(&self) -> (f64, f64) {
        (self.t0, self.t1())
    }
    fn value(&self, t: f64) -> DVec4 {
        self.eval(t).value
    }
    fn value_and_derivative(&self, t: f64) -> (DVec4, DVec4) {
        let e = self.eval(t);
        (e.value, e.d1)
    }
    fn derivative(&self, t: f64) -> DVec4 {
        self.velocity(t)
    }
}

impl Curve for BezierCurve {
    type Value = DVec4;
    type Derivative = DVec4;
    fn domain(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn value(&self, u: f64) -> DVec4 {
        self.eval_de_casteljau(u)
    }
    fn value_and_derivative(&self, u: f64) -> (DVec4, DVec4) {
        let [p, d, _] = self.eval(u);
        (p, d)
    }
}
