//! # inbetween
//!
//! Fills in the in-between frames of keyframed animation for thousands to
//! millions of curves at once.
//!
//! - [`keys`], [`track`], [`clip`]: keys, validated tracks, named channels.
//! - [`interp`]: every interpolant of the keyframing lecture, one file each.
//! - [`segment`]: the canonical cubic segment (Hermite ⇄ Bezier ⇄ power basis).
//!
//! ```
//! use inbetween::{Interpolation, Track};
//! use glam::DVec2;
//! let t = Track::from_pairs(
//!     "path",
//!     &[(0.0, DVec2::new(0.0, 0.0)), (1.0, DVec2::new(2.0, 1.0)), (3.0, DVec2::new(4.0, 0.0))],
//!     Interpolation::CatmullRom,
//! )?;
//! let p: DVec2 = t.sample(1.0);
//! assert_eq!(p, DVec2::new(2.0, 1.0));
//! # Ok::<(), inbetween::Error>(())
//! ```

#![warn(missing_docs)]

pub mod clip;
pub mod error;
pub mod interp;
pub mod keys;
pub mod segment;
pub mod track;
pub mod value;

pub use clip::Clip;
pub use error::{At, Error, Result};
pub use interp::Interpolation;
pub use interp::bezier_curve::BezierCurve;
pub use keys::{Key, Tcb};
pub use segment::{CubicSegment, Eval};
pub use track::{Extrapolation, Track};
pub use value::Value;
