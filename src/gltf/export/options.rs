//! What an export is told (the floor of `export/`): the error allowed,
//! the rate, the re-timing and the client the keys are for.

use crate::velocity::Profile;

/// How channels that glTF cannot play exactly are resampled.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// The largest error allowed for a resampled channel: distance in the
    /// channel's units, angle in radians for rotations (> 0).
    pub max_error: f64,
    /// Resample at this many keys per second instead of adaptively.
    pub rate: Option<f64>,
    /// Re-time every translation channel by this velocity profile over its
    /// own key range (constant speed, eased), which is then resampled.
    pub profile: Option<Profile>,
    /// The animation's name.
    pub name: String,
    /// The client the keys are for.
    pub target: ExportTarget,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            max_error: 1e-4,
            rate: None,
            profile: None,
            name: "animation".into(),
            target: ExportTarget::Generic,
        }
    }
}

/// The glTF client an export is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExportTarget {
    /// Any client that plays glTF as the specification says: cubic
    /// channels as CUBICSPLINE keys (their own, or resampled), slerp
    /// rotations as LINEAR.
    #[default]
    Generic,
    /// Importers that drop CUBICSPLINE tangents and interpolate rotation
    /// keys component-wise (Blender's: Bezier keys with automatic handles,
    /// quaternion F-curves normalised after interpolation): every channel
    /// that is not already STEP or LINEAR in value space becomes LINEAR
    /// keys placed adaptively (or at `rate`) so that what such a client
    /// plays — straight lines between keys, for rotations the normalised
    /// component-wise line `normalize((1 − s) q₀ + s q₁)` — is within
    /// `max_error` (distance; the rotation's angle in radians) on 63 points
    /// in each interval, measured on the f32 keys as written. STEP stays
    /// STEP. The report notes morph weights outside [0, 1], which Blender
    /// clamps.
    Blender,
}
