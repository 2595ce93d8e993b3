//! Keys: a time, a value and the per-key data some interpolants need.

use crate::value::Value;
use glam::DVec4;

/// Kochanek-Bartels parameters of one key: tension, continuity, bias.
///
/// All zero (the default) gives Catmull-Rom tangents. Each is usually kept in
/// [-1, 1]; values outside are accepted if finite (they overshoot further).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tcb {
    /// Tension T: 1 gives zero tangents (a sharp stop), -1 doubles them.
    pub tension: f64,
    /// Continuity C: 0 keeps the tangent C1; otherwise the incoming and
    /// outgoing tangents differ and the curve has a corner.
    pub continuity: f64,
    /// Bias B: positive leans the tangent towards the incoming chord.
    pub bias: f64,
}

impl Tcb {
    /// The parameters (T, C, B).
    pub const fn new(tension: f64, continuity: f64, bias: f64) -> Self {
        Self {
            tension,
            continuity,
            bias,
        }
    }
}

/// One key of a track.
///
/// `v` holds the value in its first `dim` components (the rest zero). `tin`
/// and `tout` are the incoming and outgoing tangents (value per unit time) of
/// a Hermite track, or the incoming and outgoing handles (points in value
/// space) of a Bezier track; other interpolants ignore them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Key time.
    pub t: f64,
    /// Key value.
    pub v: DVec4,
    /// Number of components of `v` (1 to 4).
    pub dim: usize,
    /// Incoming tangent (Hermite) or handle (Bezier), with its component count.
    pub tin: Option<(DVec4, usize)>,
    /// Outgoing tangent (Hermite) or handle (Bezier), with its component count.
    pub tout: Option<(DVec4, usize)>,
    /// Kochanek-Bartels parameters.
    pub tcb: Tcb,
}

impl Key {
    /// A key at time `t` with value `v`.
    pub fn new<V: Value>(t: f64, v: V) -> Self {
        Self::from_dvec4(t, v.to_dvec4(), V::DIM)
    }

    /// A key from an untyped value of `dim` components.
    pub fn from_dvec4(t: f64, v: DVec4, dim: usize) -> Self {
        Self {
            t,
            v,
            dim,
            tin: None,
            tout: None,
            tcb: Tcb::default(),
        }
    }

    /// Sets the incoming and outgoing tangents (Hermite; value per unit time)
    /// or handles (Bezier; points in value space).
    pub fn with_in_out<V: Value>(mut self, tin: V, tout: V) -> Self {
        self.tin = Some((tin.to_dvec4(), V::DIM));
        self.tout = Some((tout.to_dvec4(), V::DIM));
        self
    }

    /// Sets one tangent used for both sides (Hermite, C1 at this key).
    pub fn with_tangent<V: Value>(self, m: V) -> Self {
        self.with_in_out(m, m)
    }

    /// Sets only the incoming tangent or handle.
    pub fn with_in<V: Value>(mut self, tin: V) -> Self {
        self.tin = Some((tin.to_dvec4(), V::DIM));
        self
    }

    /// Sets only the outgoing tangent or handle.
    pub fn with_out<V: Value>(mut self, tout: V) -> Self {
        self.tout = Some((tout.to_dvec4(), V::DIM));
        self
    }

    /// Sets the Kochanek-Bartels tension, continuity and bias.
    pub fn with_tcb(mut self, tension: f64, continuity: f64, bias: f64) -> Self {
        self.tcb = Tcb::new(tension, continuity, bias);
        self
    }
}
