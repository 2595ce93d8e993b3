//! The interpolants of the keyframing lecture, one file each.
//!
//! Piecewise interpolants ([`step`], [`linear`], [`hermite`], [`catmull_rom`],
//! [`cardinal`], [`kochanek_bartels`], [`bezier`]) compile a validated key list
//! to one [`CubicSegment`] per key pair. The global ones ([`polynomial`],
//! [`lagrange`], [`barycentric`]) build one polynomial through all keys.
//! [`bezier_curve`] is the any-degree Bezier curve over u in [0, 1].

pub mod barycentric;
pub mod bezier;
pub mod bezier_curve;
pub mod cardinal;
pub mod catmull_rom;
pub mod hermite;
pub mod kochanek_bartels;
pub mod lagrange;
pub mod linear;
pub mod polynomial;
pub mod step;

use crate::keys::Key;
use crate::segment::CubicSegment;
use glam::DVec4;

/// How a track fills in between its keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Interpolation {
    /// Holds each key's value until the next key: `v_i` on `[t_i, t_{i+1})`.
    Step,
    /// Straight lines between keys (C0).
    Linear,
    /// Cubic Hermite with the tangents given on each key (`Key::with_in_out`).
    Hermite,
    /// Cubic Hermite with Catmull-Rom tangents `(v_{i+1} − v_{i−1}) / (t_{i+1} − t_{i−1})`, C1.
    CatmullRom,
    /// Catmull-Rom tangents scaled by `1 − tension` (tension 0 is Catmull-Rom, 1 gives zero tangents).
    Cardinal {
        /// The tension c.
        tension: f64,
    },
    /// Kochanek-Bartels tangents from each key's tension, continuity and bias.
    KochanekBartels,
    /// Cubic Bezier segments with the handles given on each key.
    Bezier,
    /// The global polynomial through all keys, by the Vandermonde system (LU, f64).
    Polynomial,
    /// The same polynomial by the lecture's Lagrange product formula.
    Lagrange,
    /// The same polynomial by the barycentric formula (second form; stable).
    Barycentric,
}

impl Interpolation {
    /// The name used in files and messages (`catmull-rom`, `kochanek-bartels`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::Linear => "linear",
            Self::Hermite => "hermite",
            Self::CatmullRom => "catmull-rom",
            Self::Cardinal { .. } => "cardinal",
            Self::KochanekBartels => "kochanek-bartels",
            Self::Bezier => "bezier",
            Self::Polynomial => "polynomial",
            Self::Lagrange => "lagrange",
            Self::Barycentric => "barycentric",
        }
    }

    /// Whether this interpolant compiles to cubic segments (every one but the
    /// three global polynomials).
    pub fn is_piecewise(&self) -> bool {
        !matches!(self, Self::Polynomial | Self::Lagrange | Self::Barycentric)
    }
}

/// Hermite segments through `keys` with per-key `(incoming, outgoing)`
/// tangents in value per unit time.
pub(crate) fn hermite_segments(keys: &[Key], tangents: &[(DVec4, DVec4)]) -> Vec<CubicSegment> {
    keys.windows(2)
        .zip(tangents.windows(2))
        .map(|(k, m)| CubicSegment::hermite(k[0].t, k[1].t, k[0].v, m[0].1, k[1].v, m[1].0))
        .collect()
}
