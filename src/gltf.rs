//! glTF 2.0 animation import (`.gltf` with external or embedded buffers,
//! and `.glb`), through the `gltf` crate.
//!
//! Every animation's channels become tracks named `node/path`
//! (`node` is the node's name, or `node<index>` when it has none):
//!
//! | glTF sampler | translation, scale | rotation | weights |
//! |---|---|---|---|
//! | `STEP` | [`Interpolation::Step`] | [`RotationInterpolation::Step`] | step |
//! | `LINEAR` | [`Interpolation::Linear`] | [`RotationInterpolation::Slerp`] | linear |
//! | `CUBICSPLINE` | [`Interpolation::Hermite`] | [`RotationInterpolation::CubicSpline`] | Hermite |
//!
//! CUBICSPLINE follows the specification's appendix exactly: output
//! elements come as (in-tangent a_k, value v_k, out-tangent b_k) triples;
//! on `[t_k, t_{k+1}]` with `t_d = t_{k+1} − t_k` and `h = (t − t_k)/t_d`,
//! `p = (2h³−3h²+1) v_k + t_d (h³−2h²+h) b_k + (−2h³+3h²) v_{k+1} + t_d (h³−h²) a_{k+1}`,
//! and a rotation is normalised after the cubic. The tangents are per unit
//! time, which is how this crate's Hermite keys take them, so the `t_d`
//! factor is the one every Hermite segment applies.
//!
//! Morph-target weights become N-component channels; as tracks hold 1 to
//! 4 components, a channel of N weights is split into ⌈N/4⌉ tracks that
//! share its key times ([`ChannelTracks::Weights`]).
//!
//! What is not imported is said, never dropped in silence: a file that
//! requires an extension is an error naming it (the `gltf` crate's
//! validation); a node targeted by an animation that has a `matrix`
//! instead of TRS is listed in [`GltfFile::unsupported`] (the channel still
//! applies, over the matrix's decomposition); other extensions, and
//! everything that is not animation (meshes, materials, cameras), are not
//! read. A channel the loader
//! cannot read (a target path it does not know, an accessor outside its
//! buffer, output counts that do not match the inputs, a rotation key that
//! is not unit length) is an error naming the animation, channel and key.

use crate::clip::Transform;
pub use crate::clip::{NodeTracks, TransformClip};
use crate::error::{Error, Result};
use crate::interp::Interpolation;
use crate::keys::Key;
use crate::packed::batch::Batch;
use crate::rotation::{RotationInterpolation, RotationKey, RotationTrack};
use crate::track::Track;
use ::gltf::animation::util::ReadOutputs;
use ::gltf::animation::{Interpolation as GInterp, Property};
use base64::Engine;
use glam::{DQuat, DVec3, DVec4};
use std::path::Path;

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
}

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

/// One animation channel, imported.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfChannel {
    /// Node index.
    pub node: usize,
    /// Node name (or `node<index>`).
    pub node_name: String,
    /// What it animates.
    pub path: TargetPath,
    /// The sampler's interpolation as the file writes it (`STEP`, `LINEAR`, `CUBICSPLINE`).
    pub sampler: &'static str,
    /// Number of keys.
    pub keys: usize,
    /// The tracks.
    pub tracks: ChannelTracks,
}

impl GltfChannel {
    /// `node/path`.
    pub fn name(&self) -> String {
        format!("{}/{}", self.node_name, self.path.name())
    }

    /// Components per value: 3, 4 (a quaternion) or the weight count.
    pub fn components(&self) -> usize {
        match &self.tracks {
            ChannelTracks::Vector(_) => 3,
            ChannelTracks::Rotation(_) => 4,
            ChannelTracks::Weights { count, .. } => *count,
        }
    }

    /// Components per derivative: 3 for rotations (the angular velocity),
    /// else [`GltfChannel::components`].
    pub fn deriv_components(&self) -> usize {
        match &self.tracks {
            ChannelTracks::Rotation(_) => 3,
            _ => self.components(),
        }
    }

    /// Column suffixes: `x y z`, `x y z w`, or `0 1 ... N−1`.
    pub fn component_names(&self) -> Vec<String> {
        match &self.tracks {
            ChannelTracks::Vector(_) => ["x", "y", "z"].map(String::from).to_vec(),
            ChannelTracks::Rotation(_) => ["x", "y", "z", "w"].map(String::from).to_vec(),
            ChannelTracks::Weights { count, .. } => (0..*count).map(|i| i.to_string()).collect(),
        }
    }

    /// First and last key time.
    pub fn range(&self) -> (f64, f64) {
        match &self.tracks {
            ChannelTracks::Vector(t) => t.range(),
            ChannelTracks::Rotation(r) => r.range(),
            ChannelTracks::Weights { tracks, .. } => tracks[0].range(),
        }
    }

    /// The value at `t` in f64 (clamped outside the keys) and its
    /// derivative: d/dt for vectors and weights, the world-frame angular
    /// velocity (3 numbers) for rotations.
    pub fn eval(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        match &self.tracks {
            ChannelTracks::Vector(tr) => {
                let e = tr.eval_full(t);
                (
                    e.value.to_array()[..3].to_vec(),
                    e.d1.to_array()[..3].to_vec(),
                )
            }
            ChannelTracks::Rotation(r) => {
                let e = r.eval_full(t);
                (
                    DVec4::from(e.q).to_array().to_vec(),
                    e.omega.to_array().to_vec(),
                )
            }
            ChannelTracks::Weights { tracks, count } => {
                let (mut v, mut d) = (vec![], vec![]);
                for tr in tracks {
                    let e = tr.eval_full(t);
                    v.extend_from_slice(&e.value.to_array()[..tr.dim()]);
                    d.extend_from_slice(&e.d1.to_array()[..tr.dim()]);
                }
                v.truncate(*count);
                d.truncate(*count);
                (v, d)
            }
        }
    }
}

pub use crate::bake::BakedChannel;

/// One animation, imported.
///
/// ```
/// use inbetween::bake::Device;
/// use inbetween::gltf::{self, GltfOptions};
/// let file = gltf::load("examples/rig.glb".as_ref(), GltfOptions::default())?;
/// let walk = file.animation("walk").unwrap();
/// let (t0, tn) = walk.range();
/// let baked = walk.bake(Device::Cpu, &[t0, 0.5 * (t0 + tn), tn], true)?;
/// assert_eq!(baked.channels.len(), walk.channels.len());
/// for (c, b) in walk.channels.iter().zip(&baked.channels) {
///     assert_eq!(b.value(1).len(), c.components()); // 3, 4 (x y z w) or the weight count
/// }
/// # Ok::<(), inbetween::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GltfAnimation {
    /// Its name, or `animation<index>` when it has none.
    pub name: String,
    /// Its index in the file.
    pub index: usize,
    /// Its channels, in file order.
    pub channels: Vec<GltfChannel>,
}

impl GltfAnimation {
    /// The earliest first key and latest last key over its channels
    /// (`(0, 0)` when it has none).
    pub fn range(&self) -> (f64, f64) {
        self.channels
            .iter()
            .map(GltfChannel::range)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
            .unwrap_or((0.0, 0.0))
    }

    /// Every channel at every time in `times`, on the GPU (all channels in
    /// one batch and one dispatch, read back once) or on the CPU in f64
    /// (then rounded to f32): [`crate::bake::Baker::bake`] of
    /// [`GltfAnimation::baker`]. Outside a channel's keys its end values
    /// hold. With `derivative`, also d/dt (angular velocity for rotations).
    /// Errors: a non-finite time ([`Error::NonFiniteQuery`]), a value that
    /// overflows f32, and the GPU's.
    pub fn bake(
        &self,
        device: crate::bake::Device,
        times: &[f64],
        derivative: bool,
    ) -> Result<crate::bake::Baked> {
        self.baker(device)?.bake(times, derivative)
    }

    /// The animation's channels packed (and uploaded) once, to bake at
    /// any number of time lists; channel names are `node/path`.
    pub fn baker<'a>(&'a self, device: crate::bake::Device<'a>) -> Result<crate::bake::Baker<'a>> {
        use crate::bake::{BakeChannel, Part};
        let channels = self
            .channels
            .iter()
            .map(|c| BakeChannel {
                name: c.name(),
                parts: match &c.tracks {
                    ChannelTracks::Vector(t) => vec![Part::Track(t)],
                    ChannelTracks::Rotation(r) => vec![Part::Rotation(r)],
                    ChannelTracks::Weights { tracks, .. } => {
                        tracks.iter().map(Part::Track).collect()
                    }
                },
            })
            .collect();
        crate::bake::Baker::new(channels, device)
    }

    /// Every channel's tracks packed for the GPU (or the f32 CPU path), in
    /// channel order; the returned ranges say which batch tracks belong to
    /// which channel (a weights channel has one per 4 weights).
    pub fn batch(&self) -> Result<(Batch, Vec<std::ops::Range<usize>>)> {
        let mut b = Batch::new();
        let mut ranges = vec![];
        for c in &self.channels {
            let start = b.len();
            match &c.tracks {
                ChannelTracks::Vector(t) => {
                    b.push(t)?;
                }
                ChannelTracks::Rotation(r) => {
                    b.push_rotation(r)?;
                }
                ChannelTracks::Weights { tracks, .. } => {
                    for t in tracks {
                        b.push(t)?;
                    }
                }
            }
            ranges.push(start..b.len());
        }
        Ok((b, ranges))
    }

    /// The animation as a transform clip: every node whose translation,
    /// rotation or scale it moves (weights are not transforms), with its
    /// rest pose (from `file`) for the paths it does not animate.
    pub fn transform_clip(&self, file: &GltfFile) -> TransformClip {
        let mut clip = TransformClip::default();
        for c in self
            .channels
            .iter()
            .filter(|c| c.path != TargetPath::Weights)
        {
            let n = match clip.nodes.iter().position(|n| n.node == c.node) {
                Some(i) => i,
                None => {
                    clip.nodes.push(NodeTracks {
                        node: c.node,
                        name: c.node_name.clone(),
                        rest: file.nodes.get(c.node).map(|n| n.rest).unwrap_or_default(),
                        translation: None,
                        rotation: None,
                        scale: None,
                    });
                    clip.nodes.len() - 1
                }
            };
            let node = &mut clip.nodes[n];
            match (&c.tracks, c.path) {
                (ChannelTracks::Vector(t), TargetPath::Translation) => {
                    node.translation = Some(t.clone())
                }
                (ChannelTracks::Vector(t), TargetPath::Scale) => node.scale = Some(t.clone()),
                (ChannelTracks::Rotation(r), _) => node.rotation = Some(r.clone()),
                _ => {}
            }
        }
        clip
    }
}

/// A node's name and rest pose.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfNode {
    /// Name (or `node<index>`).
    pub name: String,
    /// Rest transform (a `matrix` node's decomposition).
    pub rest: Transform,
}

/// What a glTF file holds of animation.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfFile {
    /// Every node.
    pub nodes: Vec<GltfNode>,
    /// Every animation, in file order.
    pub animations: Vec<GltfAnimation>,
    /// What was not imported, by name.
    pub unsupported: Vec<String>,
}

impl GltfFile {
    /// The animation with this name, or with this index when `name` is a
    /// number that no animation is named.
    pub fn animation(&self, name: &str) -> Option<&GltfAnimation> {
        self.animations.iter().find(|a| a.name == name).or_else(|| {
            name.parse::<usize>()
                .ok()
                .and_then(|i| self.animations.get(i))
        })
    }
}

fn gltf_error(file: &str, message: String, inner: Option<Error>) -> Error {
    Error::Gltf {
        file: file.to_owned(),
        message,
        inner: inner.map(Box::new),
    }
}

/// Reads the external buffer `uri` (percent-encoded, relative to `dir`):
/// at most `length` bytes of a regular file. Unless `anywhere`, the file
/// must lie inside `dir` after every symlink and `..` is resolved, and
/// absolute paths and URIs with a scheme (`file:`, `http:`) are refused.
fn read_external(
    dir: &Path,
    uri: &str,
    length: usize,
    anywhere: bool,
) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let decoded = percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map_err(|_| format!("URI '{uri}' does not decode to UTF-8"))?;
    let rel = Path::new(decoded.as_ref());
    let scheme = decoded
        .split_once(':')
        .is_some_and(|(s, _)| !s.is_empty() && !s.contains(['/', '\\']));
    if !anywhere && (scheme || rel.has_root() || decoded.starts_with(['/', '\\'])) {
        return Err(format!(
            "URI '{uri}' is not a path relative to the model's folder (absolute paths and schemes are refused)"
        ));
    }
    let joined = dir.join(rel);
    let real = joined
        .canonicalize()
        .map_err(|e| format!("'{}': {e}", joined.display()))?;
    if !anywhere {
        let root = dir
            .canonicalize()
            .map_err(|e| format!("the model's folder '{}': {e}", dir.display()))?;
        if !real.starts_with(&root) {
            return Err(format!(
                "URI '{uri}' leads out of the model's folder (to '{}'); only files inside it are read",
                real.display()
            ));
        }
    }
    let meta = std::fs::metadata(&real).map_err(|e| format!("'{}': {e}", real.display()))?;
    if !meta.is_file() {
        return Err(format!(
            "'{}' is not a regular file; buffers are read from regular files only",
            real.display()
        ));
    }
    let f = std::fs::File::open(&real).map_err(|e| format!("'{}': {e}", real.display()))?;
    let mut data = vec![];
    f.take(length as u64)
        .read_to_end(&mut data)
        .map_err(|e| format!("'{}': {e}", real.display()))?;
    Ok(data)
}

/// Loads a `.gltf` or `.glb` file; external buffers are read relative to
/// its folder (see [`GltfOptions::allow_outside_folder`]: by default only
/// regular files inside that folder, at most `byteLength` bytes each). Errors: [`Error::Io`] when a file cannot be read,
/// [`Error::Gltf`] for everything the file gets wrong (with the JSON line
/// and column where the parser gives them).
pub fn load(path: &Path, options: GltfOptions) -> Result<GltfFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_slice(&bytes, path.parent(), &path.display().to_string(), options)
}

/// Imports from bytes (`.gltf` JSON or `.glb`); `base` is where external
/// buffer files are looked up (none: they are an error); `label` names the
/// file in errors.
pub fn from_slice(
    bytes: &[u8],
    base: Option<&Path>,
    label: &str,
    options: GltfOptions,
) -> Result<GltfFile> {
    precheck(bytes, label)?;
    // the safety net for a panic inside the gltf crate's validation
    let parsed = std::panic::catch_unwind(|| ::gltf::Gltf::from_slice(bytes)).map_err(|_| {
        gltf_error(
            label,
            "the gltf crate failed on this file without an error message".into(),
            None,
        )
    })?;
    let g = parsed.map_err(|e| match &e {
        ::gltf::Error::Deserialize(j) => {
            gltf_error(label, format!("{}:{}: {j}", j.line(), j.column()), None)
        }
        _ => gltf_error(label, e.to_string(), None),
    })?;
    let doc = &g.document;
    let mut unsupported: Vec<String> = vec![];
    // buffers
    let mut buffers: Vec<Vec<u8>> = vec![];
    for b in doc.buffers() {
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => g.blob.clone().ok_or_else(|| {
                gltf_error(
                    label,
                    format!(
                        "buffer {} refers to a GLB chunk the file does not have",
                        b.index()
                    ),
                    None,
                )
            })?,
            ::gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (_, b64) = rest.split_once(";base64,").ok_or_else(|| {
                        gltf_error(
                            label,
                            format!("buffer {}: data URI is not base64", b.index()),
                            None,
                        )
                    })?;
                    base64::engine::general_purpose::STANDARD
                        .decode(b64)
                        .map_err(|e| {
                            gltf_error(label, format!("buffer {}: {e}", b.index()), None)
                        })?
                } else {
                    let Some(dir) = base else {
                        return Err(gltf_error(
                            label,
                            format!(
                                "buffer {}: external file '{uri}' without a folder to read it from",
                                b.index()
                            ),
                            None,
                        ));
                    };
                    read_external(dir, uri, b.length(), options.allow_outside_folder).map_err(
                        |m| gltf_error(label, format!("buffer {}: {m}", b.index()), None),
                    )?
                }
            }
        };
        if data.len() < b.length() {
            return Err(gltf_error(
                label,
                format!(
                    "buffer {} holds {} bytes, its byteLength says {}",
                    b.index(),
                    data.len(),
                    b.length()
                ),
                None,
            ));
        }
        buffers.push(data);
    }
    let nodes: Vec<GltfNode> = doc
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            GltfNode {
                name: n
                    .name()
                    .map_or_else(|| format!("node{}", n.index()), str::to_owned),
                rest: Transform {
                    translation: DVec3::from_array(t.map(f64::from)),
                    rotation: DQuat::from_array(r.map(f64::from)).normalize(),
                    scale: DVec3::from_array(s.map(f64::from)),
                },
            }
        })
        .collect();
    let mut animations = vec![];
    for a in doc.animations() {
        let aname = a
            .name()
            .map_or_else(|| format!("animation{}", a.index()), str::to_owned);
        let mut channels: Vec<GltfChannel> = vec![];
        for (ci, c) in a.channels().enumerate() {
            // the gltf crate's validation leaves channel targets unchecked,
            // and its accessors unwrap them: check the raw JSON first
            let raw = &doc.as_json().animations[a.index()].channels[ci].target;
            if raw.node.value() >= nodes.len() {
                return Err(gltf_error(
                    label,
                    format!(
                        "animation '{aname}' channel {ci}: node {} does not exist ({} nodes)",
                        raw.node.value(),
                        nodes.len()
                    ),
                    None,
                ));
            }
            if !matches!(raw.path, ::gltf::json::validation::Checked::Valid(_)) {
                return Err(gltf_error(
                    label,
                    format!(
                        "animation '{aname}' channel {ci}: the target path is not translation, rotation, scale or weights"
                    ),
                    None,
                ));
            }
            let node = c.target().node();
            let node_name = nodes[node.index()].name.clone();
            let path = match c.target().property() {
                Property::Translation => TargetPath::Translation,
                Property::Rotation => TargetPath::Rotation,
                Property::Scale => TargetPath::Scale,
                Property::MorphTargetWeights => TargetPath::Weights,
            };
            let here = format!(
                "animation '{aname}' channel {ci} ({node_name}/{})",
                path.name()
            );
            if channels
                .iter()
                .any(|o| o.node == node.index() && o.path == path)
            {
                return Err(gltf_error(
                    label,
                    format!("{here}: the node's {} is animated twice", path.name()),
                    None,
                ));
            }
            if matches!(node.transform(), ::gltf::scene::Transform::Matrix { .. })
                && path != TargetPath::Weights
            {
                unsupported.push(format!(
                    "{here}: node '{node_name}' has a matrix; glTF animates only TRS nodes, its decomposition is used as the rest pose"
                ));
            }
            let sampler = c.sampler();
            check_types(&sampler.input(), &sampler.output(), path)
                .map_err(|m| gltf_error(label, format!("{here}: {m}"), None))?;
            for acc in [sampler.input(), sampler.output()] {
                check_accessor(&acc, &buffers)
                    .map_err(|m| gltf_error(label, format!("{here}: {m}"), None))?;
            }
            let reader = c.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
            let times: Vec<f64> = reader
                .read_inputs()
                .ok_or_else(|| {
                    gltf_error(
                        label,
                        format!("{here}: the sampler's input cannot be read"),
                        None,
                    )
                })?
                .map(f64::from)
                .collect();
            let outputs: Vec<Vec<f64>> = match reader.read_outputs().ok_or_else(|| {
                gltf_error(
                    label,
                    format!("{here}: the sampler's output cannot be read"),
                    None,
                )
            })? {
                ReadOutputs::Translations(it) => it.map(|v| v.map(f64::from).to_vec()).collect(),
                ReadOutputs::Scales(it) => it.map(|v| v.map(f64::from).to_vec()).collect(),
                ReadOutputs::Rotations(r) => {
                    r.into_f32().map(|v| v.map(f64::from).to_vec()).collect()
                }
                ReadOutputs::MorphTargetWeights(w) => {
                    w.into_f32().map(|v| vec![f64::from(v)]).collect()
                }
            };
            let (kind, per_key) = match sampler.interpolation() {
                GInterp::Step => ("STEP", 1),
                GInterp::Linear => ("LINEAR", 1),
                GInterp::CubicSpline => ("CUBICSPLINE", 3),
            };
            let n = times.len();
            if n == 0 {
                return Err(gltf_error(
                    label,
                    format!("{here}: the sampler has no keys"),
                    None,
                ));
            }
            let width = if path == TargetPath::Weights {
                if !outputs.len().is_multiple_of(n * per_key) || outputs.is_empty() {
                    return Err(gltf_error(
                        label,
                        format!(
                            "{here}: {} weights do not divide into {n} keys × {per_key}",
                            outputs.len()
                        ),
                        None,
                    ));
                }
                outputs.len() / (n * per_key)
            } else {
                if outputs.len() != n * per_key {
                    return Err(gltf_error(
                        label,
                        format!(
                            "{here}: {} output elements for {n} keys; {kind} needs {}",
                            outputs.len(),
                            n * per_key
                        ),
                        None,
                    ));
                }
                1
            };
            // element e of key k, part p (0: in-tangent / value, 1: value, 2: out-tangent)
            let flat: Vec<f64> = outputs.concat();
            let comps = flat.len() / (n * per_key);
            let elem = |k: usize, p: usize| -> &[f64] {
                let start = (k * per_key + p) * comps;
                &flat[start..start + comps]
            };
            let tname = format!("{node_name}/{}", path.name());
            let wrap = |e: Error| gltf_error(label, format!("{here}: {e}"), Some(e));
            let tracks = if path == TargetPath::Rotation {
                let interp = match sampler.interpolation() {
                    GInterp::Step => RotationInterpolation::Step,
                    GInterp::Linear => RotationInterpolation::Slerp,
                    GInterp::CubicSpline => RotationInterpolation::CubicSpline,
                };
                let keys = (0..n)
                    .map(|k| {
                        let v = if per_key == 3 { elem(k, 1) } else { elem(k, 0) };
                        let mut key = RotationKey::new(times[k], DQuat::from_slice(v));
                        if per_key == 3 {
                            key = key.with_tangents(
                                DVec4::from_slice(elem(k, 0)),
                                DVec4::from_slice(elem(k, 2)),
                            );
                        }
                        key
                    })
                    .collect();
                let r = if options.normalize_rotations {
                    RotationTrack::normalized(&tname, keys, interp)
                } else {
                    RotationTrack::new(&tname, keys, interp)
                };
                ChannelTracks::Rotation(r.map_err(wrap)?)
            } else {
                let interp = match sampler.interpolation() {
                    GInterp::Step => Interpolation::Step,
                    GInterp::Linear => Interpolation::Linear,
                    GInterp::CubicSpline => Interpolation::Hermite,
                };
                let chunk = |lo: usize, hi: usize, name: &str| -> Result<Track> {
                    let d = hi - lo;
                    let v4 = |s: &[f64]| {
                        let mut a = [0.0; 4];
                        a[..d].copy_from_slice(&s[lo..hi]);
                        DVec4::from_array(a)
                    };
                    let keys = (0..n)
                        .map(|k| {
                            if per_key == 3 {
                                let mut key = Key::from_dvec4(times[k], v4(elem(k, 1)), d);
                                key.tin = Some((v4(elem(k, 0)), d));
                                key.tout = Some((v4(elem(k, 2)), d));
                                key
                            } else {
                                Key::from_dvec4(times[k], v4(elem(k, 0)), d)
                            }
                        })
                        .collect();
                    Track::new(name, keys, interp)
                };
                if path == TargetPath::Weights {
                    let tracks = (0..width.div_ceil(4))
                        .map(|j| {
                            let (lo, hi) = (4 * j, (4 * j + 4).min(width));
                            chunk(lo, hi, &format!("{tname}[{lo}..{hi}]"))
                        })
                        .collect::<Result<Vec<_>>>()
                        .map_err(wrap)?;
                    ChannelTracks::Weights {
                        tracks,
                        count: width,
                    }
                } else {
                    ChannelTracks::Vector(chunk(0, 3, &tname).map_err(wrap)?)
                }
            };
            channels.push(GltfChannel {
                node: node.index(),
                node_name,
                path,
                sampler: kind,
                keys: n,
                tracks,
            });
        }
        animations.push(GltfAnimation {
            name: aname,
            index: a.index(),
            channels,
        });
    }
    Ok(GltfFile {
        nodes,
        animations,
        unsupported,
    })
}

/// What the `gltf` crate's validation indexes without checking (1.4.1:
/// a mesh primitive's POSITION accessor), checked first so that it is an
/// error, not a panic.
fn precheck(bytes: &[u8], label: &str) -> Result<()> {
    let json: std::borrow::Cow<[u8]> = if bytes.starts_with(b"glTF") {
        match ::gltf::binary::Glb::from_slice(bytes) {
            Ok(glb) => glb.json,
            Err(_) => return Ok(()), // the parser reports it
        }
    } else {
        bytes.into()
    };
    // lossy: the gltf parser skips unknown fields without checking their
    // UTF-8, so a stray byte there must not hide the rest from this check
    let text = String::from_utf8_lossy(&json);
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(()); // the parser reports it, with its position
    };
    let accessors = v["accessors"].as_array().map_or(0, Vec::len);
    for (i, m) in v["meshes"].as_array().into_iter().flatten().enumerate() {
        for (j, p) in m["primitives"].as_array().into_iter().flatten().enumerate() {
            if let Some(pos) = p["attributes"]["POSITION"].as_u64()
                && pos as usize >= accessors
            {
                return Err(gltf_error(
                    label,
                    format!(
                        "meshes[{i}].primitives[{j}].attributes.POSITION: accessor {pos} does not exist ({accessors} accessors)"
                    ),
                    None,
                ));
            }
        }
    }
    Ok(())
}

/// The accessor types the specification allows for a sampler (the `gltf`
/// reader assumes them and panics on others): float scalar times; float
/// vec3 translation and scale; float or normalised-integer vec4 rotations
/// and scalar weights. Sparse accessors are not read.
fn check_types(
    input: &::gltf::Accessor,
    output: &::gltf::Accessor,
    path: TargetPath,
) -> std::result::Result<(), String> {
    use ::gltf::accessor::{DataType as T, Dimensions as D};
    if input.data_type() != T::F32 || input.dimensions() != D::Scalar {
        return Err(format!(
            "input accessor {} is {:?} {:?}; key times are float scalars",
            input.index(),
            input.data_type(),
            input.dimensions()
        ));
    }
    let normalized_ok =
        matches!(output.data_type(), T::I8 | T::U8 | T::I16 | T::U16) && output.normalized();
    let ok = match path {
        TargetPath::Translation | TargetPath::Scale => {
            output.data_type() == T::F32 && output.dimensions() == D::Vec3
        }
        TargetPath::Rotation => {
            (output.data_type() == T::F32 || normalized_ok) && output.dimensions() == D::Vec4
        }
        TargetPath::Weights => {
            (output.data_type() == T::F32 || normalized_ok) && output.dimensions() == D::Scalar
        }
    };
    if !ok {
        return Err(format!(
            "output accessor {} is {:?} {:?}{}, not what glTF allows for {}",
            output.index(),
            output.data_type(),
            output.dimensions(),
            if output.normalized() {
                " normalized"
            } else {
                ""
            },
            path.name()
        ));
    }
    for a in [input, output] {
        if a.sparse().is_some() {
            return Err(format!(
                "accessor {} is sparse; sparse animation data is not read",
                a.index()
            ));
        }
    }
    Ok(())
}

/// The accessor's bytes lie inside its buffer view, and the view inside
/// its buffer (the `gltf` reader slices without checking).
fn check_accessor(acc: &::gltf::Accessor, buffers: &[Vec<u8>]) -> std::result::Result<(), String> {
    let elem = acc.size();
    let check_view = |view: &::gltf::buffer::View, offset: usize, count: usize, elem: usize| {
        let data = buffers
            .get(view.buffer().index())
            .ok_or("a buffer view names a missing buffer")?;
        let end = view
            .offset()
            .checked_add(view.length())
            .ok_or("buffer view overflows")?;
        if end > data.len() {
            return Err(format!(
                "buffer view {} ends at byte {end}, its buffer has {}",
                view.index(),
                data.len()
            ));
        }
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(format!(
                "buffer view {} has byteStride {stride}, less than accessor {}'s element of {elem} bytes",
                view.index(),
                acc.index()
            ));
        }
        if count > 0 {
            let last = stride
                .checked_mul(count - 1)
                .and_then(|x| x.checked_add(offset))
                .and_then(|x| x.checked_add(elem))
                .ok_or("accessor overflows")?;
            if last > view.length() {
                return Err(format!(
                    "accessor {} reads {last} bytes from a {}-byte buffer view",
                    acc.index(),
                    view.length()
                ));
            }
        }
        Ok(())
    };
    if let Some(view) = acc.view() {
        check_view(&view, acc.offset(), acc.count(), elem)?;
    }
    Ok(())
}
