//! The data of a rotation track: its interpolation, its keys and the
//! segments they compile to (the floor of `rotation/`: `compile.rs` turns
//! keys into segments, `mod.rs` builds and evaluates the track).

use crate::keys::Tcb;
use glam::{DQuat, DVec4};

/// How a rotation track fills in between its keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RotationInterpolation {
    /// Hold each key until the next one.
    Step,
    /// Spherical linear interpolation along the shorter arc: constant
    /// angular velocity within a segment.
    Slerp,
    /// Normalised linear interpolation of the components along the shorter
    /// arc (cheaper; the angular speed varies within a segment).
    Nlerp,
    /// Squad with Catmull-Rom intermediate quaternions (Kochanek-Bartels
    /// with T = C = B = 0): smooth, C1 at keys.
    Squad,
    /// Squad with Kochanek-Bartels intermediate quaternions, from each
    /// key's tension, continuity and bias.
    KochanekBartels,
    /// glTF 2.0 CUBICSPLINE: a cubic Hermite of the four components with
    /// each key's in / out tangents (per unit time, scaled by the key
    /// interval), normalised afterwards.
    CubicSpline,
}

impl RotationInterpolation {
    /// The name used in messages and listings.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::Slerp => "slerp",
            Self::Nlerp => "nlerp",
            Self::Squad => "squad",
            Self::KochanekBartels => "kochanek-bartels",
            Self::CubicSpline => "cubic-spline",
        }
    }
}

/// One key of a rotation track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationKey {
    /// Key time.
    pub t: f64,
    /// Orientation (unit quaternion).
    pub q: DQuat,
    /// Kochanek-Bartels parameters (for [`RotationInterpolation::KochanekBartels`]).
    pub tcb: Tcb,
    /// In and out tangents of the four components, per unit time (for
    /// [`RotationInterpolation::CubicSpline`]).
    pub tangents: Option<(DVec4, DVec4)>,
}

impl RotationKey {
    /// A key at time `t` with orientation `q`.
    pub fn new(t: f64, q: DQuat) -> Self {
        Self {
            t,
            q,
            tcb: Tcb::default(),
            tangents: None,
        }
    }
    /// Sets the Kochanek-Bartels parameters.
    pub fn with_tcb(mut self, tension: f64, continuity: f64, bias: f64) -> Self {
        self.tcb = Tcb::new(tension, continuity, bias);
        self
    }
    /// Sets the CUBICSPLINE in and out tangents (per unit time).
    pub fn with_tangents(mut self, tin: DVec4, tout: DVec4) -> Self {
        self.tangents = Some((tin, tout));
        self
    }
}

/// One compiled segment from `t0` to `t0 + dt`: four quaternion-sized
/// controls whose meaning depends on the interpolation. Slerp, nlerp and
/// step: `[q_i, q_i, q_{i+1}, q_{i+1}]` (step: all `q_i`); squad:
/// `[q_i, a_i, b_{i+1}, q_{i+1}]`; cubic spline: the Bezier control points
/// of the component cubic. The GPU packs exactly these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationSegment {
    /// Start time.
    pub t0: f64,
    /// Duration (> 0).
    pub dt: f64,
    /// The controls, as `[x, y, z, w]`.
    pub x: [DVec4; 4],
}
