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

use crate::error::{At, Error, Result};
use crate::keys::Tcb;
use crate::track::{Extrapolation, wrap_time};
use glam::{DMat4, DQuat, DVec3, DVec4};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// How far `|q|` may be from 1 in a key before it is an error (unless the
/// track is built with [`RotationTrack::normalized`]). Key quaternions
/// within it are normalised in f64. 1e-4 admits unit quaternions stored
/// in f32 or printed with six decimals.
pub const UNIT_TOLERANCE: f64 = 1e-4;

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

/// Orientation and angular velocity at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotationEval {
    /// Unit quaternion.
    pub q: DQuat,
    /// World-frame angular velocity, radians per unit time.
    pub omega: DVec3,
}

/// A validated, compiled rotation track.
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
        Self::build(name, keys, interpolation, false)
    }

    /// Like [`RotationTrack::new`], but keys of any non-zero finite length
    /// are normalised instead of rejected (a zero quaternion is still
    /// [`Error::NotUnit`]). CUBICSPLINE tangents are scaled with their key.
    pub fn normalized(
        name: &str,
        keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
    ) -> Result<Self> {
        Self::build(name, keys, interpolation, true)
    }

    fn build(
        name: &str,
        mut keys: Vec<RotationKey>,
        interpolation: RotationInterpolation,
        normalize: bool,
    ) -> Result<Self> {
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
            if normalize || interpolation != RotationInterpolation::CubicSpline {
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
        let segments = compile(&mut keys, interpolation);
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

fn compile(keys: &mut [RotationKey], interpolation: RotationInterpolation) -> Vec<RotationSegment> {
    use RotationInterpolation as R;
    if interpolation != R::CubicSpline {
        for i in 1..keys.len() {
            if keys[i - 1].q.dot(keys[i].q) < 0.0 {
                keys[i].q = -keys[i].q;
            }
        }
    }
    let n = keys.len();
    if n < 2 {
        return vec![];
    }
    let q: Vec<[f64; 4]> = keys.iter().map(|k| arr(DVec4::from(k.q))).collect();
    let v4 = DVec4::from_array;
    // squad only: the chord out of key i, log(q_i⁻¹ q_{i+1}), and the
    // KB tangents of every key (empty for the other kinds)
    let squad = matches!(interpolation, R::Squad | R::KochanekBartels);
    let chords: Vec<[f64; 3]> = if squad {
        (0..n - 1)
            .map(|i| log_unit(qmul(conj(q[i]), q[i + 1])))
            .collect()
    } else {
        vec![]
    };
    let tangents: Vec<(DVec3, DVec3)> = if !squad {
        vec![]
    } else {
        (0..n)
            .map(|i| {
                let (a, da) = if i == 0 {
                    (chords[0], keys[1].t - keys[0].t)
                } else {
                    (chords[i - 1], keys[i].t - keys[i - 1].t)
                };
                let (b, db) = if i == n - 1 {
                    (chords[n - 2], keys[i].t - keys[i - 1].t)
                } else {
                    (chords[i], keys[i + 1].t - keys[i].t)
                };
                let tcb = if interpolation == R::KochanekBartels {
                    keys[i].tcb
                } else {
                    Tcb::default()
                };
                crate::interp::kochanek_bartels::key_tangents(
                    DVec3::from_array(a),
                    DVec3::from_array(b),
                    da,
                    db,
                    tcb,
                )
            })
            .collect()
    };
    (0..n - 1)
        .map(|i| {
            let dt = keys[i + 1].t - keys[i].t;
            let x = match interpolation {
                R::Step => [v4(q[i]); 4],
                R::Slerp | R::Nlerp => [v4(q[i]), v4(q[i]), v4(q[i + 1]), v4(q[i + 1])],
                R::Squad | R::KochanekBartels => {
                    let c = DVec3::from_array(chords[i]);
                    let out = tangents[i].1 * dt;
                    let inc = tangents[i + 1].0 * dt;
                    let a = qmul(q[i], exp_pure(((out - c) * 0.5).to_array()));
                    let b = qmul(q[i + 1], exp_pure(((c - inc) * 0.5).to_array()));
                    [v4(q[i]), v4(a), v4(b), v4(q[i + 1])]
                }
                R::CubicSpline => {
                    let out = keys[i].tangents.map_or(DVec4::ZERO, |t| t.1);
                    let inc = keys[i + 1].tangents.map_or(DVec4::ZERO, |t| t.0);
                    [
                        v4(q[i]),
                        v4(q[i]) + out * (dt / 3.0),
                        v4(q[i + 1]) - inc * (dt / 3.0),
                        v4(q[i + 1]),
                    ]
                }
            };
            RotationSegment {
                t0: keys[i].t,
                dt,
                x,
            }
        })
        .collect()
}

/// A transform: translation, rotation, scale; its matrix is `T · R · S`
/// (glTF's order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation.
    pub translation: DVec3,
    /// Rotation.
    pub rotation: DQuat,
    /// Scale.
    pub scale: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
            scale: DVec3::ONE,
        }
    }
}

impl Transform {
    /// `T · R · S`.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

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

fn add<S: Real>(a: [S; 4], b: [S; 4]) -> [S; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

fn scale<S: Real>(a: [S; 4], s: S) -> [S; 4] {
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
