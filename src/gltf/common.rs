//! What every part of the glTF import shares: the load options, what a
//! channel targets, a channel's tracks and the file's error (the floor of
//! `gltf/`: the checks, the accessors, the conversion and the skins build
//! on it; `mod.rs` re-exports it).

use crate::error::Error;
use crate::rotation::RotationTrack;
use crate::track::Track;

/// Import options.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GltfOptions {
    /// Normalise rotation keys of any non-zero length instead of rejecting
    /// the ones further than [`crate::rotation::UNIT_TOLERANCE`] from 1.
    pub normalize_rotations: bool,
    /// Read external buffer files wherever their URI points (absolute
    /// paths, `..` out of the model's folder, symlinks leading out), for
    /// files you trust. Off by default: a buffer URI must then name a
    /// regular file inside the folder of the model.
    pub allow_outside_folder: bool,
    /// Refuse what the specification forbids but players accept (listed
    /// in [`crate::gltf::GltfFile::notices`] otherwise): a negative first key time, a
    /// CUBICSPLINE sampler with one key, a sampler input without `min` and
    /// `max`, an animation without channels, a mesh whose `weights` count
    /// is not its morph-target count.
    pub strict: bool,
}

/// How far from 1 the length of a quantised rotation key (i8, u8, i16,
/// u16 components) may be: such keys are normalised after decoding (the
/// Khronos validator's tolerance for quantised data; 8-bit components
/// alone put most rotations 1e-3 off).
pub const QUANTISED_UNIT_TOLERANCE: f64 = 0.00769;

/// What a channel animates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TargetPath {
    /// Node translation (vec3).
    Translation,
    /// Node rotation (unit quaternion).
    Rotation,
    /// Node scale (vec3).
    Scale,
    /// Morph-target weights (N numbers).
    Weights,
}

impl TargetPath {
    /// The glTF name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Translation => "translation",
            Self::Rotation => "rotation",
            Self::Scale => "scale",
            Self::Weights => "weights",
        }
    }
}

/// A channel's tracks.
#[derive(Debug, Clone, PartialEq)]
pub enum ChannelTracks {
    /// Translation or scale: one 3-component track.
    Vector(Track),
    /// Rotation.
    Rotation(RotationTrack),
    /// Morph weights: tracks of up to 4 weights each, in order, `count` in all.
    Weights {
        /// The tracks, weights 0–3, 4–7, ...
        tracks: Vec<Track>,
        /// Number of weights.
        count: usize,
    },
}

/// The file's error: `message` about `file`, with the error under it.
pub(crate) fn gltf_error(file: &str, message: String, inner: Option<Error>) -> Error {
    Error::Gltf {
        file: file.to_owned(),
        message,
        inner: inner.map(Box::new),
    }
}
