//! glTF 2.0 export: the channels of a keyframe document as one animation
//! that every engine plays (STEP, LINEAR and CUBICSPLINE samplers),
//! written with the `gltf-json` structures of the importer's crate.
//!
//! Channels map to nodes:
//!
//! - a name `node/translation`, `node/rotation`, `node/scale` or
//!   `node/weights` (what the importer writes) animates that property of
//!   node `node`;
//! - otherwise a 3-component channel is the translation of a node of its
//!   name, a 2-component one too (z = 0), a rotation channel its rotation,
//!   and a 1- or 4-component channel the morph weights of a node of its
//!   name (a mesh of that many morph targets, one triangle, is written for
//!   it).
//!
//! Exact where glTF can play the curve: STEP and linear tracks as STEP and
//! LINEAR; every other piecewise-cubic track (Hermite, Catmull-Rom,
//! cardinal, Kochanek-Bartels, Bezier: each segment a cubic in time) as
//! CUBICSPLINE with the segment tangents per unit time, as the
//! specification requires; slerp, step and CUBICSPLINE rotations as
//! LINEAR, STEP and CUBICSPLINE. Everything else — global polynomials
//! (Vandermonde, Lagrange, barycentric), squad, nlerp and
//! Kochanek-Bartels rotations, and motion re-timed by a velocity profile —
//! is resampled as CUBICSPLINE keys with the curve's own derivative as
//! tangents (for rotations dq/dt = ½ ω q); either at a
//! fixed rate, or adaptively, halving every key interval whose error at 15
//! interior points is over half the allowed error. glTF clamps outside the
//! keys; a channel that extrapolates otherwise is exported over its keys
//! and the report says so.

use super::TargetPath;
use crate::error::{Error, Result};
use crate::interp::Interpolation;
use crate::rotation::RotationTrack;
use crate::track::Track;
use ::gltf::json;
use document::Doc;

mod blender;
mod document;
mod exact;
mod keys;
mod options;
mod resample;
pub use options::{ExportOptions, ExportTarget};

pub use resample::MAX_RESAMPLED_KEYS;

/// What became of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelReport {
    /// The source channel.
    pub channel: String,
    /// The node it animates.
    pub node: String,
    /// The property.
    pub path: TargetPath,
    /// `STEP`, `LINEAR` or `CUBICSPLINE`.
    pub sampler: &'static str,
    /// Keys written.
    pub keys: usize,
    /// Whether the sampler plays the channel exactly (to f32 rounding).
    pub exact: bool,
    /// Whether the keys were resampled (else they are the channel's own).
    pub resampled: bool,
    /// The largest error of the keys as written (f32) found on a check grid
    /// of 64 points per key interval (distance, or radians): for resampled
    /// channels, and for the channel's own keys where f32 moves them.
    pub measured_error: Option<f64>,
    /// Anything the user should know (extrapolation dropped, ...).
    pub note: Option<String>,
}

/// A document's channels as a glTF animation.
#[derive(Debug, Clone)]
pub struct GltfExport {
    root: json::Root,
    bin: Vec<u8>,
    /// One entry per exported channel, in file order.
    pub report: Vec<ChannelReport>,
}

impl GltfExport {
    /// Builds the animation of every channel and rotation channel of `doc`
    /// (its any-degree curves have a parameter, not a time, and are not
    /// exported: [`GltfExport::skipped`] lists them).
    ///
    /// Errors: [`Error::Usage`] for an option out of range, a channel whose
    /// name maps it onto a property of the wrong size (a 2-component
    /// `x/rotation`), two channels on one node property, or a document
    /// without channels.
    pub fn from_document(doc: &crate::json::Document, o: &ExportOptions) -> Result<Self> {
        if !(o.max_error.is_finite() && o.max_error > 0.0) {
            return Err(Error::Usage(format!(
                "--max-error {}: expected a finite number > 0",
                o.max_error
            )));
        }
        if let Some(r) = o.rate {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::Usage(format!(
                    "--rate {r}: expected a finite number > 0"
                )));
            }
        }
        // glTF key times are f32 and not negative: a document whose keys
        // start before 0 is shifted as a whole, so its channels keep their
        // timing among themselves
        let (shift, tracks, rotations) = shifted(doc)?;
        let items: Vec<Item> = if shift > 0.0 {
            items(tracks.iter(), rotations.iter())
        } else {
            items(doc.clip.channels(), doc.rotations.iter())
        };
        if items.is_empty() {
            return Err(Error::Usage("the file has no channels to export".into()));
        }
        let mut d = Doc::new();
        let mut report: Vec<ChannelReport> = vec![];
        let mut taken: std::collections::HashSet<(u32, TargetPath)> = Default::default();
        for (name, track, rot) in items {
            let dim = track.map_or(4, |t| t.dim());
            let (node_name, path, width) = target(name, dim, rot.is_some());
            let want = match path {
                TargetPath::Translation | TargetPath::Scale => 2..=3,
                TargetPath::Rotation => 4..=4,
                TargetPath::Weights => 1..=4,
            };
            if !want.contains(&width) || (path == TargetPath::Rotation) != rot.is_some() {
                return Err(Error::Usage(format!(
                    "channel '{name}': {} component{} cannot animate a node's {}",
                    width,
                    if width == 1 { "" } else { "s" },
                    path.name()
                )));
            }
            let node = d.node(&node_name);
            if !taken.insert((node, path)) {
                return Err(Error::Usage(format!(
                    "channel '{name}': node '{node_name}' has its {} animated by another channel",
                    path.name()
                )));
            }
            let (keys, note) = channel_keys((name, track, rot), path, width, o, shift)?;
            d.channel(name, node, path, width, &keys)?;
            report.push(ChannelReport {
                channel: name.to_owned(),
                node: node_name,
                path,
                sampler: keys.sampler,
                keys: keys.times.len(),
                exact: keys.exact,
                resampled: keys.resampled,
                measured_error: keys.measured,
                note,
            });
        }
        let (root, bin) = d.finish(&o.name);
        Ok(Self { root, bin, report })
    }

    /// The any-degree curves of `doc` that an export leaves out (they have
    /// a parameter, not a time).
    pub fn skipped(doc: &crate::json::Document) -> Vec<String> {
        doc.curves.iter().map(|c| c.name.clone()).collect()
    }

    /// The binary glTF (`.glb`): JSON and buffer in one file.
    pub fn to_glb(&self) -> Result<Vec<u8>> {
        let json = json::serialize::to_vec(&self.root)
            .map_err(|e| Error::Output(format!("glTF JSON: {e}")))?;
        let glb = ::gltf::binary::Glb {
            header: ::gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length: 0,
            },
            json: std::borrow::Cow::Owned(json),
            bin: Some(std::borrow::Cow::Borrowed(&self.bin)),
        };
        glb.to_vec()
            .map_err(|e| Error::Output(format!("writing the GLB: {e}")))
    }

    /// The JSON glTF (`.gltf`) with its buffer embedded as a data URI.
    pub fn to_gltf(&self) -> Result<Vec<u8>> {
        use base64::Engine;
        let mut root = self.root.clone();
        root.buffers[0].uri = Some(format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        ));
        json::serialize::to_vec_pretty(&root).map_err(|e| Error::Output(format!("glTF JSON: {e}")))
    }
}

/// `keys` with every time (`time` of a key) `shift` later.
fn later<K: Copy>(keys: &[K], shift: f64, time: fn(&mut K) -> &mut f64) -> Vec<K> {
    keys.iter()
        .map(|k| {
            let mut k = *k;
            *time(&mut k) += shift;
            k
        })
        .collect()
}

/// `t` with every key `shift` later (tangents are per unit time, handles
/// in value space: both unchanged).
fn shift_track(t: &Track, shift: f64) -> Result<Track> {
    let keys = later(t.keys(), shift, |k| &mut k.t);
    Ok(Track::new(t.name(), keys, t.interpolation())?.with_extrapolation(t.extrapolation()))
}

/// `r` with every key `shift` later.
fn shift_rotation(r: &RotationTrack, shift: f64) -> Result<RotationTrack> {
    let keys = later(r.keys(), shift, |k| &mut k.t);
    RotationTrack::normalized(r.name(), keys, r.interpolation())?
        .with_extrapolation(r.extrapolation())
}

/// Where a channel goes: node name, property, components written.
fn target(name: &str, dim: usize, rotation: bool) -> (String, TargetPath, usize) {
    for (suffix, path) in [
        ("/translation", TargetPath::Translation),
        ("/rotation", TargetPath::Rotation),
        ("/scale", TargetPath::Scale),
        ("/weights", TargetPath::Weights),
    ] {
        if let Some(node) = name.strip_suffix(suffix) {
            if !node.is_empty() {
                return (node.to_owned(), path, dim);
            }
        }
    }
    match (rotation, dim) {
        (true, _) => (name.to_owned(), TargetPath::Rotation, 4),
        (false, 2 | 3) => (name.to_owned(), TargetPath::Translation, dim),
        _ => (name.to_owned(), TargetPath::Weights, dim),
    }
}

/// A channel to export: its name, and its track or rotation.
type Item<'a> = (&'a str, Option<&'a Track>, Option<&'a RotationTrack>);

/// The tracks, then the rotations, as items.
fn items<'a>(
    tracks: impl Iterator<Item = &'a Track>,
    rotations: impl Iterator<Item = &'a RotationTrack>,
) -> Vec<Item<'a>> {
    tracks
        .map(|t| (t.name(), Some(t), None))
        .chain(rotations.map(|r| (r.name(), None, Some(r))))
        .collect()
}

/// How much later every key of `doc` goes so that none is before 0, and
/// its channels so shifted (none where the shift is 0).
fn shifted(doc: &crate::json::Document) -> Result<(f64, Vec<Track>, Vec<RotationTrack>)> {
    let first = doc
        .clip
        .channels()
        .map(|t| t.range().0)
        .chain(doc.rotations.iter().map(|r| r.range().0))
        .fold(f64::INFINITY, f64::min);
    if first >= 0.0 || first.is_nan() {
        return Ok((0.0, vec![], vec![]));
    }
    let shift = -first;
    let tracks = doc
        .clip
        .channels()
        .map(|t| shift_track(t, shift))
        .collect::<Result<Vec<_>>>()?;
    let rotations = doc
        .rotations
        .iter()
        .map(|r| shift_rotation(r, shift))
        .collect::<Result<Vec<_>>>()?;
    Ok((shift, tracks, rotations))
}

/// The keys of one channel on `path` (`width` components) and the note
/// of its report: exact keys measured as written in f32, resampled ones
/// held to `--max-error`.
///
/// Errors: [`Error::Usage`] naming the channel where its keys as written
/// (or resampled) are over `--max-error`, and those of the resampling.
fn channel_keys(
    (name, track, rot): Item,
    path: TargetPath,
    width: usize,
    o: &ExportOptions,
    shift: f64,
) -> Result<(keys::Keys, Option<String>)> {
    // a one-key path holds still and a step path jumps from key
    // to key: neither moves along a path to re-time
    let unmoved = match track {
        Some(t) if t.keys().len() == 1 => Some("it has one key"),
        Some(t) if t.interpolation() == Interpolation::Step => {
            Some("a step channel jumps from key to key")
        }
        _ => None,
    };
    let wants_retime = o.profile.is_some() && path == TargetPath::Translation;
    let retime = wants_retime && track.is_some() && unmoved.is_none();
    let mut keys = match (track, rot) {
        (Some(t), _) => exact::track_keys(t, width, o, retime),
        (_, Some(r)) => exact::rotation_keys(r, o),
        _ => unreachable!("a channel is a track or a rotation"),
    }
    .map_err(|e| match e {
        Error::Usage(m) => Error::Usage(format!("channel '{name}': {m}")),
        e => e,
    })?;
    // keys exact in f64 measured as written (f32): keys late in
    // time (t = 10^4 at 30 fps) moved by 0.7% of the extent
    if let (true, Some(t)) = (keys.exact, track) {
        let m = exact::written_error(&keys, width, &|x| t.eval(x));
        if m > 1e-6 * t.extent().max(f64::MIN_POSITIVE) {
            if m > o.max_error {
                return Err(Error::Usage(format!(
                    "channel '{name}': its keys as glTF holds them (f32 times and values) play up to {m:.2e} off, over --max-error {:e}; keys nearer time 0 keep more digits, or allow a larger error",
                    o.max_error
                )));
            }
            keys.exact = false;
            keys.measured = Some(m);
        }
    }
    if let (None, Some(m)) = (o.rate, keys.measured) {
        if m > o.max_error {
            return Err(Error::Usage(format!(
                "channel '{name}': resampled to {} keys the error is {m:.2e}, over --max-error {:e} (below what f32 keys can hold, or past {MAX_RESAMPLED_KEYS} keys); allow a larger error",
                keys.times.len(),
                o.max_error
            )));
        }
    }
    let extrapolates = match (track, rot) {
        (Some(t), _) => t.extrapolation() != crate::Extrapolation::Clamp,
        (_, Some(r)) => r.extrapolation() != crate::Extrapolation::Clamp,
        _ => false,
    };
    let mut notes = vec![];
    if extrapolates {
        notes.push("its extrapolation past the keys is not kept (glTF clamps)".to_string());
    }
    if o.target == ExportTarget::Blender && path == TargetPath::Weights {
        notes.extend(blender::weights_note(&keys));
    }
    if let (true, Some(why)) = (wants_retime, unmoved) {
        notes.push(format!("not re-timed by --profile: {why}"));
    }
    if shift > 0.0 {
        notes.push(format!(
            "its keys are {shift} s later (glTF key times are not negative; every channel moved alike)"
        ));
    }
    Ok((keys, (!notes.is_empty()).then(|| notes.join("; "))))
}
