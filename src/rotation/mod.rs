//! Rotation tracks: unit quaternions keyed in time, interpolated by step,
//! slerp, nlerp, squad (Shoemake) with Catmull-Rom or Kochanek-Bartels
//! intermediate quaternions, or glTF's CUBICSPLINE (a component-wise cubic,
//! then normalised), with the angular velocity as derivative.
//!
//! Quaternions are `[x, y, z, w]` (glam's order) and rotate vectors as
//! `q v q*`. Conventions:
//!
//! - **Shortest arc.** Before slerp, nlerp or squad, each key is negated
//!   where its dot product with the (already aligned) key before it is
//!   negative; q and −q are one orientation, so keys q and −q give a track
//!   that holds still. Keys exactly 180° apart (dot product 0) have two
//!   equally short arcs; the track then turns the way the keys' signs as
//!   written give. CUBICSPLINE keys are used as written (the glTF
//!   specification interpolates the components).
//! - **Squad.** Segment i is `squad(q_i, q_{i+1}, a_i, b_{i+1}; h) =
//!   slerp(slerp(q_i, q_{i+1}, h), slerp(a_i, b_{i+1}, h), 2h(1−h))` with
//!   `h = (t − t_i)/Δ_i`. Its body-frame rate `q⁻¹ dq/dh` at h = 0 is
//!   `c + 2 log(q_i⁻¹ a_i)` and at h = 1 `c − 2 log(q_{i+1}⁻¹ b_{i+1})`, with
//!   `c = log(q_i⁻¹ q_{i+1})` the segment's chord. The intermediate
//!   quaternions are chosen so that these rates equal the Kochanek-Bartels
//!   tangents of [`crate::interp::kochanek_bartels`] computed on the chords
//!   `log(q_{i−1}⁻¹ q_i)` and `log(q_i⁻¹ q_{i+1})` (with its non-uniform
//!   spacing rule and its reflected end keys). With T = C = B = 0 on
//!   uniform keys this is Shoemake's `a_i = b_i = q_i exp(−(log(q_i⁻¹
//!   q_{i+1}) + log(q_i⁻¹ q_{i−1}))/4)`; with C = 0 the angular velocity
//!   is continuous at keys (C1).
//! - **Angular velocity** is world-frame, in radians per unit time:
//!   `ω = 2 (dq/dt) q*` (vector part).
//! - Outside the keys: [`Extrapolation::Clamp`] holds the end key,
//!   Cycle and PingPong wrap time; Linear is not defined for rotations.

mod compile;
mod keys;
mod quat;
pub use keys::{RotationInterpolation, RotationKey, RotationSegment};

pub use crate::autodiff::{Dual, Real};
use quat::{add, scale};
pub(crate) use quat::{conj, normalize, qmul, slerp};

use crate::error::{At, Error, Result};
use crate::track::{Extrapolation, wrap_time};
use glam::{DQuat, DVec3, DVec4};

/// How far `|q|` may be from 1 in a key before it is an error (unless the
/// track is built with [`RotationTrack::normalized`]). Key quaternions
/// within it are normalised in f64. 1e-4 admits unit quaternions stored
/// in f32 or printed with six decimals.
pub const UNIT_TOLERANCE: f64 = 1e-4;

/// What [`RotationTrack`]'s builder does with a key's norm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Norm {
    /// Refuse one past [`UNIT_TOLERANCE`]; divide the others by it.
    Check,
    /// Divide every non-zero one by it.
    Normalize,
    /// Refuse one past [`UNIT_TOLERANCE`]; leave the others as they are.
    AsGiven,
}

/// Orientation and angular velocity at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotationEval {
    /// Unit quaternion.
    pub q: DQuat,
    /// World-frame angular velocity, radians per unit time.
    pub omega: DVec3,
}

/// A validated, compiled rotation track.
///
/// ```
/// use inbetween::{RotationInterpolation, RotationKey, RotationTrack};
/// use glam::DQuat;
/// let keys = vec![
///     RotationKey::new(0.0, DQuat::IDENTITY),
///     RotationKey::new(1.0, DQuat::from_rotation_y(1.0)),
///     RotationKey::new(2.0, DQuat::from_rotation_y(1.0) * DQuat::from_rotation_x(0.5)),
/// ];
/// let r = RotationTrack::new("head", keys, RotationInterpolation::Squad)?;
/// let e = r.eval_full(0.5);                   // orientation and angular velocity
/// assert!((e.q.length() - 1.0).abs() < 1e-12);
/// assert!(e.omega.y > 0.0);                   // turning about +y
/// assert!(r.eval(1.0).abs_diff_eq(DQuat::from_rotation_y(1.0), 1e-12));
/// # Ok::<(), inbetween::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RotationTrack {
    name: String,
    keys: Vec<RotationKey>,
    interpolation: RotationInterpolation,
    extrapolation: Extrapolation,
    segments: Vec<RotationSegment>,
}

impl RotationTrack {
    /// Validates and compiles. Errors (each naming the channel and key):
    /// no keys ([`Error::TooFewKeys`]), a non-finite time, component,
    /// tangent or TCB parameter ([`Error::NonFinite`]), times not strictly
    /// increasing ([`Error::UnsortedTimes`], [`Error::RepeatedTime`]), a key
    /// whose norm is more than [`UNIT_TOLERANCE`] from 1
    /// ([`Error::NotUnit`]), a CUBICSPLINE key without tangents
    /// ([`Error::MissingTangent`]). A single key gives a constant track.
    pub fn new(
        name: &str,
        keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
    ) -> Result<Self> {
        Self::build(name, keys, interpolation, Norm::Check)
    }

    /// Rebuilds a track from the keys another one's [`RotationTrack::keys`]
    /// returned (already normalised and aligned): the same checks as
    /// [`RotationTrack::new`], but no key is divided by its norm again (a
    /// norm within rounding of 1 would move the last bits), so the result
    /// evaluates bit for bit as the track the keys came from. For
    /// serialising tracks (Python's pickling).
    pub fn from_compiled_keys(
        name: &str,
        keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
    ) -> Result<Self> {
        Self::build(name, keys, interpolation, Norm::AsGiven)
    }

    /// Like [`RotationTrack::new`], but keys of any non-zero finite length
    /// are normalised instead of rejected (a zero quaternion is still
    /// [`Error::NotUnit`]). CUBICSPLINE tangents are scaled with their key.
    pub fn normalized(
        name: &str,
        keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
    ) -> Result<Self> {
        Self::build(name, keys, interpolation, Norm::Normalize)
    }

    fn build(
        name: &str,
        mut keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
        norm_rule: Norm,
    ) -> Result<Self> {
        let normalize = norm_rule == Norm::Normalize;
        if keys.is_empty() {
            return Err(Error::TooFewKeys {
                at: At::channel(name),
                interpolation: interpolation.name(),
                needed: 1,
                got: 0,
            });
        }
        for i in 0..keys.len() {
            let at = || At::key(name, i);
            let k = &mut keys[i];
            let finite = |what: &'static str, v: DVec4| match v
                .to_array()
                .into_iter()
                .find(|x| !x.is_finite())
            {
                Some(value) => Err(Error::NonFinite {
                    at: at(),
                    what,
                    value,
                }),
                None => Ok(()),
            };
            if !k.t.is_finite() {
                return Err(Error::NonFinite {
                    at: at(),
                    what: "time",
                    value: k.t,
                });
            }
            finite("quaternion", DVec4::from(k.q))?;
            let tcb = DVec4::new(k.tcb.tension, k.tcb.continuity, k.tcb.bias, 0.0);
            finite("tension, continuity or bias", tcb)?;
            if let Some((a, b)) = k.tangents {
                finite("in tangent", a)?;
                finite("out tangent", b)?;
            }
            if interpolation == RotationInterpolation::CubicSpline && k.tangents.is_none() {
                return Err(Error::MissingTangent {
                    at: at(),
                    which: "in and out",
                });
            }
            let norm = DVec4::from(k.q).length();
            if !norm.is_finite()
                || norm == 0.0
                || (!normalize && (norm - 1.0).abs() > UNIT_TOLERANCE)
            {
                return Err(Error::NotUnit { at: at(), norm });
            }
            // CUBICSPLINE interpolates the components as written (the
            // result is normalised); the other kinds start from unit keys
            if norm_rule != Norm::AsGiven
                && (normalize || interpolation != RotationInterpolation::CubicSpline)
            {
                k.q = DQuat::from_vec4(DVec4::from(k.q) / norm);
                if let Some((a, b)) = &mut k.tangents {
                    *a /= norm;
                    *b /= norm;
                }
            }
            if i > 0 {
                let prev = keys[i - 1].t;
                let t = keys[i].t;
                if t == prev {
                    return Err(Error::RepeatedTime {
                        at: At::key(name, i),
                        t,
                    });
                }
                if t < prev {
                    return Err(Error::UnsortedTimes {
                        at: At::key(name, i),
                        t,
                        prev,
                    });
                }
            }
        }
        let segments = compile::compile(&mut keys, interpolation);
        Ok(Self {
            name: name.to_owned(),
            keys,
            interpolation,
            extrapolation: Extrapolation::Clamp,
            segments,
        })
    }

    /// Sets what happens outside the keys. Errors: [`Error::Unsupported`]
    /// for [`Extrapolation::Linear`], which has no meaning for rotations.
    pub fn with_extrapolation(mut self, e: Extrapolation) -> Result<Self> {
        if e == Extrapolation::Linear {
            return Err(Error::Unsupported {
                at: At::channel(&self.name),
                why: "linear extrapolation is not defined for rotations; use clamp, cycle or ping-pong".into(),
            });
        }
        self.extrapolation = e;
        Ok(self)
    }

    /// The channel name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The keys: normalised and aligned to the shorter arc, except for
    /// CUBICSPLINE, whose keys stay as given (unless built with
    /// [`RotationTrack::normalized`]).
    pub fn keys(&self) -> &[RotationKey] {
        &self.keys
    }
    /// The interpolation.
    pub fn interpolation(&self) -> RotationInterpolation {
        self.interpolation
    }
    /// The extrapolation.
    pub fn extrapolation(&self) -> Extrapolation {
        self.extrapolation
    }
    /// The compiled segments (none for a single key).
    pub fn segments(&self) -> &[RotationSegment] {
        &self.segments
    }
    /// First and last key time.
    pub fn range(&self) -> (f64, f64) {
        (self.keys[0].t, self.keys[self.keys.len() - 1].t)
    }

    /// Orientation and angular velocity at any `t`. Inside a segment the
    /// result is unit to f64 rounding; at a key the segment starting there
    /// is used (velocity from the right), at the last key the last segment
    /// (from the left). Step tracks have zero angular velocity. A NaN time
    /// gives NaN.
    pub fn eval_full(&self, t: f64) -> RotationEval {
        if t.is_nan() {
            return RotationEval {
                q: DQuat::from_vec4(DVec4::NAN),
                omega: DVec3::NAN,
            };
        }
        let (t0, tn) = self.range();
        let (tw, sign) = wrap_time(t, t0, tn, self.extrapolation);
        let Some(last) = self.segments.last() else {
            return RotationEval {
                q: self.keys[0].q,
                omega: DVec3::ZERO,
            };
        };
        if tw < t0 {
            return RotationEval {
                q: self.keys[0].q,
                omega: DVec3::ZERO,
            };
        }
        if tw > tn || (tw == tn && self.interpolation == RotationInterpolation::Step) {
            return RotationEval {
                q: self.keys[self.keys.len() - 1].q,
                omega: DVec3::ZERO,
            };
        }
        let i = self
            .segments
            .partition_point(|s| s.t0 <= tw)
            .saturating_sub(1)
            .min(self.segments.len() - 1);
        let s = if tw == tn { last } else { &self.segments[i] };
        let h = ((tw - s.t0) / s.dt).clamp(0.0, 1.0);
        let (q, dq) = eval_segment(self.interpolation, s, h);
        let omega = if self.interpolation == RotationInterpolation::Step {
            DVec3::ZERO
        } else {
            angular_velocity(q, dq) * (sign / s.dt)
        };
        RotationEval {
            q: DQuat::from_vec4(q),
            omega,
        }
    }

    /// The angular velocity just before `t`: at a key inside the key range
    /// where the velocity jumps (Kochanek-Bartels continuity ≠ 0, a
    /// CUBICSPLINE key's own in- and out-tangents), the incoming one, from
    /// the segment that ends there; elsewhere (between keys, at the first
    /// key, outside the key range, step tracks) as
    /// [`RotationTrack::angular_velocity`].
    pub fn angular_velocity_before(&self, t: f64) -> DVec3 {
        let (t0, tn) = self.range();
        if !(t > t0 && t <= tn) || self.interpolation == RotationInterpolation::Step {
            return self.angular_velocity(t);
        }
        // the segment whose span (t_i, t_{i+1}] holds t
        let i = self
            .segments
            .partition_point(|s| s.t0 < t)
            .clamp(1, self.segments.len())
            - 1;
        let s = &self.segments[i];
        let h = ((t - s.t0) / s.dt).clamp(0.0, 1.0);
        let (q, dq) = eval_segment(self.interpolation, s, h);
        angular_velocity(q, dq) / s.dt
    }

    /// The orientation at `t` (see [`RotationTrack::eval_full`]).
    pub fn eval(&self, t: f64) -> DQuat {
        self.eval_full(t).q
    }

    /// World-frame angular velocity at `t`, radians per unit time.
    pub fn angular_velocity(&self, t: f64) -> DVec3 {
        self.eval_full(t).omega
    }
}

/// World-frame angular velocity `2 dq q*` (vector part) of unit `q` with
/// derivative `dq`.
pub fn angular_velocity(q: DVec4, dq: DVec4) -> DVec3 {
    let r = qmul(arr(dq), conj(arr(q)));
    DVec3::new(r[0], r[1], r[2]) * 2.0
}

fn arr(v: DVec4) -> [f64; 4] {
    v.to_array()
}

/// The segment at `h` in [0, 1]: the unit quaternion and its derivative
/// per unit of `h` (forward-mode, exact to rounding).
pub fn eval_segment(
    interpolation: RotationInterpolation,
    s: &RotationSegment,
    h: f64,
) -> (DVec4, DVec4) {
    let x: [[Dual; 4]; 4] = s.x.map(|v| v.to_array().map(Dual::constant));

    let q = eval_generic(interpolation, &x, Dual::var(h));
    (
        DVec4::from_array(q.map(|d| d.v)),
        DVec4::from_array(q.map(|d| d.d)),
    )
}

/// The evaluation formulas, for any scalar (f64, f32, or a dual number for
/// the derivative).
pub fn eval_generic<S: Real>(
    interpolation: RotationInterpolation,
    x: &[[S; 4]; 4],
    h: S,
) -> [S; 4] {
    let one = S::c(1.0);
    match interpolation {
        RotationInterpolation::Step => x[0],
        RotationInterpolation::Slerp => slerp(x[0], x[3], h),
        RotationInterpolation::Nlerp => normalize(add(scale(x[0], one - h), scale(x[3], h))),
        RotationInterpolation::Squad | RotationInterpolation::KochanekBartels => {
            let w = S::c(2.0) * h * (one - h);
            normalize(slerp(slerp(x[0], x[3], h), slerp(x[1], x[2], h), w))
        }
        RotationInterpolation::CubicSpline => {
            let v = one - h;
            let b = [
                v * v * v,
                S::c(3.0) * v * v * h,
                S::c(3.0) * v * h * h,
                h * h * h,
            ];
            let mut p = [S::c(0.0); 4];
            for (xi, bi) in x.iter().zip(b) {
                p = add(p, scale(*xi, bi));
            }
            normalize(p)
        }
    }
}
