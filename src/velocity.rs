//! Velocity control: distance-time profiles σ(τ) and motion p(T(σ(τ))).

use crate::arclen::{ArcTable, Path};
use crate::error::{Error, Result};
use glam::DVec4;
use std::f64::consts::PI;

/// A distance-time profile: normalised time τ in [0, 1] to normalised
/// distance s = σ(τ) in [0, 1], monotone, σ(0) = 0, σ(1) = 1. τ outside
/// [0, 1] is clamped.
#[derive(Debug, Clone, PartialEq)]
pub enum Profile {
    /// σ(τ) = τ: constant speed.
    Constant,
    /// The lecture's ease-in/ease-out: σ(τ) = (sin(τπ − π/2) + 1)/2.
    EaseInOutSine,
    /// Constant acceleration from rest until `ease_in`, constant speed
    /// until `ease_out`, constant deceleration to rest at 1 (velocity is
    /// continuous; peak speed `2/(1 + ease_out − ease_in)`).
    Ease {
        /// End of the acceleration phase, in [0, ease_out].
        ease_in: f64,
        /// Start of the deceleration phase, in [ease_in, 1].
        ease_out: f64,
    },
    /// A user table of `(τ, s)` points, linearly interpolated; τ strictly
    /// increasing from 0 to 1, s non-decreasing from 0 to 1.
    Table(Vec<(f64, f64)>),
}

impl Profile {
    /// Parses `constant`, `ease-sine` or `ease:A,B` (accelerate until A,
    /// decelerate from B), validated. Errors: [`Error::BadProfile`] naming
    /// the text, or what [`Profile::validate`] finds.
    pub fn parse(spec: &str) -> Result<Self> {
        let p = match spec {
            "constant" => Self::Constant,
            "ease-sine" => Self::EaseInOutSine,
            _ => {
                let bad = || {
                    Error::BadProfile(format!(
                        "'{spec}': expected constant, ease-sine or ease:A,B"
                    ))
                };
                let rest = spec.strip_prefix("ease:").ok_or_else(bad)?;
                let v: Vec<f64> = rest
                    .split(',')
                    .map(|x| x.trim().parse())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| bad())?;
                let [ease_in, ease_out] = v[..] else {
                    return Err(bad());
                };
                Self::Ease { ease_in, ease_out }
            }
        };
        p.validate()?;
        Ok(p)
    }

    /// Checks the parameters. Errors: [`Error::BadProfile`].
    pub fn validate(&self) -> Result<()> {
        let bad = |why: String| Err(Error::BadProfile(why));
        match self {
            Self::Constant | Self::EaseInOutSine => Ok(()),
            Self::Ease { ease_in, ease_out } => {
                if !(ease_in.is_finite() && ease_out.is_finite())
                    || *ease_in < 0.0
                    || ease_out < ease_in
                    || *ease_out > 1.0
                {
                    return bad(format!(
                        "ease needs 0 <= ease_in <= ease_out <= 1, got {ease_in}, {ease_out}"
                    ));
                }
                Ok(())
            }
            Self::Table(p) => {
                if p.len() < 2 {
                    return bad(format!(
                        "a profile table needs at least 2 points, got {}",
                        p.len()
                    ));
                }
                if p[0] != (0.0, 0.0) || p[p.len() - 1] != (1.0, 1.0) {
                    return bad("a profile table must start at (0, 0) and end at (1, 1)".into());
                }
                for (i, w) in p.windows(2).enumerate() {
                    let increasing = w[1].0 > w[0].0 && w[1].1 >= w[0].1;
                    if !increasing || !w[1].0.is_finite() || !w[1].1.is_finite() {
                        return bad(format!(
                            "profile point {}: τ must increase and s must not decrease",
                            i + 1
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// σ(τ).
    pub fn sigma(&self, tau: f64) -> f64 {
        let x = tau.clamp(0.0, 1.0);
        match self {
            Self::Constant => x,
            Self::EaseInOutSine => ((x * PI - PI / 2.0).sin() + 1.0) / 2.0,
            &Self::Ease {
                ease_in: a,
                ease_out: b,
            } => {
                let v = 2.0 / (1.0 + b - a);
                if x < a {
                    v * x * x / (2.0 * a)
                } else if x <= b {
                    v * a / 2.0 + v * (x - a)
                } else {
                    1.0 - v * (1.0 - x) * (1.0 - x) / (2.0 * (1.0 - b))
                }
            }
            Self::Table(p) => {
                let i = p.partition_point(|q| q.0 <= x).clamp(1, p.len() - 1) - 1;
                let (a, b) = (p[i], p[i + 1]);
                a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1)
            }
        }
    }

    /// dσ/dτ (one-sided at table points: the slope of the piece holding τ).
    pub fn sigma_dot(&self, tau: f64) -> f64 {
        let x = tau.clamp(0.0, 1.0);
        match self {
            Self::Constant => 1.0,
            Self::EaseInOutSine => PI / 2.0 * (x * PI - PI / 2.0).cos(),
            &Self::Ease {
                ease_in: a,
                ease_out: b,
            } => {
                let v = 2.0 / (1.0 + b - a);
                if x < a {
                    v * x / a
                } else if x <= b {
                    v
                } else {
                    v * (1.0 - x) / (1.0 - b)
                }
            }
            Self::Table(p) => {
                let i = p.partition_point(|q| q.0 <= x).clamp(1, p.len() - 1) - 1;
                (p[i + 1].1 - p[i].1) / (p[i + 1].0 - p[i].0)
            }
        }
    }
}

/// Position and velocity (per unit of τ) of the motion p(T(σ(τ))) on a
/// path whose arc-length table is `table`. The velocity is the unit
/// tangent times `L σ'(τ)` (zero where the curve has no tangent).
/// `newton` Newton steps refine `T` on the true curve (0: table only).
pub fn motion(
    path: &impl Path,
    table: &ArcTable,
    profile: &Profile,
    tau: f64,
    newton: usize,
) -> (DVec4, DVec4) {
    let s = profile.sigma(tau);
    let t = if newton > 0 {
        table.t_of_s_newton(path, s, newton)
    } else {
        table.t_of_s(s)
    };
    let v = path.velocity(t);
    let speed = v.length();
    let dir = if speed > 0.0 { v / speed } else { DVec4::ZERO };
    (
        path.point(t),
        dir * (table.length() * profile.sigma_dot(tau)),
    )
}
