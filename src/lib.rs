//! # inbetween
//!
//! Fills in the in-between frames of keyframed animation for thousands to
//! millions of curves at once.
//!
//! - [`keys`], [`track`], [`clip`]: keys, validated tracks, named channels.
//! - [`interp`]: every interpolant of the keyframing lecture, one file each.
//! - [`segment`]: the canonical cubic segment (Hermite ⇄ Bezier ⇄ power basis).
//! - [`rotation`]: quaternion tracks (slerp, nlerp, squad, Kochanek-Bartels,
//!   glTF cubic spline); [`gltf`]: glTF 2.0 animation import.
//! - [`packed`]: the data contract under both engines: tracks, curves,
//!   profiles and queries packed into the f32 layout the shaders mirror.
//! - [`cpu`] and [`gpu`]: the two engines over [`packed`] (the f32 mirror
//!   and fast path; the wgpu evaluator); neither imports the other.
//! - [`bake`]: one device-aware bake of many channels at many times;
//!   [`arclen`], [`velocity`], [`crowd`]: arc length, velocity control,
//!   crowds ([`crowd::Frames`]: a crowd's frames as a stream).
//! - [`guide`]: the guide's chapters (the `docs/` folder).
//!
//! ```
//! use inbetween::{Interpolation, Track};
//! use glam::DVec2;
//! let t = Track::from_pairs(
//!     "path",
//!     &[(0.0, DVec2::new(0.0, 0.0)), (1.0, DVec2::new(2.0, 1.0)), (3.0, DVec2::new(4.0, 0.0))],
//!     Interpolation::CatmullRom,
//! )?;
//! let p: DVec2 = t.sample(1.0)?; // a 2-D track: DVec2 or Vec2
//! assert_eq!(p, DVec2::new(2.0, 1.0));
//! # Ok::<(), inbetween::Error>(())
//! ```

#![warn(missing_docs)]

pub mod arclen;
pub mod autodiff;
pub mod bake;
pub mod clip;
pub mod cpu;
pub mod crowd;
pub mod curve;
pub mod error;
#[cfg(feature = "fuzzing")]
pub mod fuzzing;
pub mod gltf;
pub mod gpu;
pub mod interp;
pub mod json;
pub mod keys;
pub mod packed;
pub mod render;
mod roots;
pub mod rotation;
pub mod segment;
pub mod skeleton;
pub mod track;
pub mod value;
pub mod velocity;
pub mod workloads;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The guide: the chapters of `docs/`, one page each; their Rust examples
/// are compiled and run as doctests.
pub mod guide {
    #[doc = include_str!("../docs/command.md")]
    pub mod command {}
    #[doc = include_str!("../docs/keyframes.md")]
    pub mod keyframes {}
    #[doc = include_str!("../docs/crowds.md")]
    pub mod crowds {}
    #[doc = include_str!("../docs/gpu.md")]
    pub mod gpu {}
    #[doc = include_str!("../docs/web.md")]
    pub mod web {}
    #[doc = include_str!("../docs/velocity.md")]
    pub mod velocity {}
    #[doc = include_str!("../docs/gltf.md")]
    pub mod gltf {}
    #[doc = include_str!("../docs/skins.md")]
    pub mod skins {}
    #[doc = include_str!("../docs/characters.md")]
    pub mod characters {}
    #[doc = include_str!("../docs/python.md")]
    pub mod python {}
    #[doc = include_str!("../docs/precision.md")]
    pub mod precision {}
    #[doc = include_str!("../docs/errors.md")]
    pub mod errors {}
    #[doc = include_str!("../docs/layout.md")]
    pub mod layout {}
}

pub use arclen::{Adaptive, AdaptiveReport, ArcTable, Path};
pub use clip::{Clip, NodeTracks, Transform, TransformClip};
pub use curve::Curve;
pub use error::{At, Error, ErrorKind, Result};
pub use interp::Interpolation;
pub use interp::bezier_curve::BezierCurve;
pub use keys::{Key, Tcb};
pub use packed::{Batch, Query, Samples};
pub use rotation::{RotationInterpolation, RotationKey, RotationTrack};
pub use segment::{CubicSegment, Eval};
pub use track::{Extrapolation, Track};
pub use value::Value;
pub use velocity::Profile;
