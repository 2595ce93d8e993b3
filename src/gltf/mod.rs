//! glTF 2.0 animation import (`.gltf` with external or embedded buffers,
//! and `.glb`), through the `gltf` crate.
//!
//! Every animation's channels become tracks named `node/path`
//! (`node` is the node's name, or `node<index>` when it has none):
//!
//! | glTF sampler | translation, scale | rotation | weights |
//! |---|---|---|---|
//! | `STEP` | [`Interpolation::Step`](crate::Interpolation::Step) | [`RotationInterpolation::Step`](crate::RotationInterpolation::Step) | step |
//! | `LINEAR` | [`Interpolation::Linear`](crate::Interpolation::Linear) | [`RotationInterpolation::Slerp`](crate::RotationInterpolation::Slerp) | linear |
//! | `CUBICSPLINE` | [`Interpolation::Hermite`](crate::Interpolation::Hermite) | [`RotationInterpolation::CubicSpline`](crate::RotationInterpolation::CubicSpline) | Hermite |
//!
//! CUBICSPLINE follows the specification's appendix exactly: output
//! elements come as (in-tangent a_k, value v_k, out-tangent b_k) triples;
//! on `[t_k, t_{k+1}]` with `t_d = t_{k+1} − t_k` and `h = (t − t_k)/t_d`,
//! `p = (2h³−3h²+1) v_k + t_d (h³−2h²+h) b_k + (−2h³+3h²) v_{k+1} + t_d (h³−h²) a_{k+1}`,
//! and a rotation is normalised after the cubic. The tangents are per unit
//! time, which is how this crate's Hermite keys take them, so the `t_d`
//! factor is the one every Hermite segment applies.
//!
//! Morph-target weights become N-component channels, N the morph targets
//! of the node's mesh (a sampler whose output count does not fit is an
//! error); as tracks hold 1 to 4 components, a channel of N weights is
//! split into ⌈N/4⌉ tracks that share its key times
//! ([`ChannelTracks::Weights`]).
//!
//! Accessors are read as the specification defines them (`accessor.rs`):
//! sparse substitutions over a buffer view or zeros, normalised integers
//! decoded by its formulas; quantised rotation keys within
//! [`QUANTISED_UNIT_TOLERANCE`] of unit length are normalised, and so are
//! float keys off by more than [`crate::rotation::UNIT_TOLERANCE`] but
//! within it (exporters write such keys: a notice, an error with
//! [`GltfOptions::strict`]); past it a key is an error that names
//! `--normalize` ([`GltfOptions::normalize_rotations`]).
//!
//! What the specification forbids but players accept is loaded and listed
//! in [`GltfFile::notices`], or refused with [`GltfOptions::strict`]: among
//! it a node targeted by an animation that has a `matrix` instead of TRS
//! (the channel applies over the matrix's decomposition).
//!
//! What is not imported is said, never dropped in silence: a file that
//! requires an extension is an error naming it (the `gltf` crate's
//! validation); a channel whose
//! target an extension defines (no `node`: `KHR_animation_pointer`) is
//! listed in [`GltfFile::unsupported`], with
//! the extension's name, the rest of the file loading as it is (channels
//! keep the file's numbering in messages). The node hierarchy, skins and
//! skinned mesh primitives are read ([`GltfSkin`], [`SkinnedPrimitive`],
//! `skin.rs`; docs/skins.md); other extensions, and the rest of what is
//! not animation (other meshes, materials, cameras), are not read. A
//! channel the loader
//! cannot read (a target path it does not know, an accessor outside its
//! buffer, output counts that do not match the inputs, a rotation key that
//! is not unit length) is an error naming the animation, channel and key.

use crate::clip::Transform;
pub use crate::clip::{NodeTracks, TransformClip};
use crate::error::Result;
use crate::packed::batch::Batch;
use glam::DVec4;

mod accessor;
mod checks;
mod common;
pub use common::{ChannelTracks, GltfOptions, QUANTISED_UNIT_TOLERANCE, TargetPath};
mod convert;
mod export;
mod load;
pub use load::{from_slice, load};
mod skin;
pub use export::{ChannelReport, ExportOptions, ExportTarget, GltfExport};
pub use skin::{GltfSkin, InfluenceSet, SkinnedPrimitive, WEIGHT_TOLERANCE};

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
    /// Errors: a non-finite time ([`crate::Error::NonFiniteQuery`]), a value that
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

/// A node's name, rest pose and place in the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfNode {
    /// Name (or `node<index>`).
    pub name: String,
    /// Rest transform (a `matrix` node's decomposition).
    pub rest: Transform,
    /// The node whose `children` list it (`None` for a root).
    pub parent: Option<usize>,
    /// Its children, in the file's order.
    pub children: Vec<usize>,
}

/// What a glTF file holds of animation.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfFile {
    /// Every node.
    pub nodes: Vec<GltfNode>,
    /// Every animation, in file order.
    pub animations: Vec<GltfAnimation>,
    /// Every skin, in file order ([`GltfSkin`]).
    pub skins: Vec<GltfSkin>,
    /// Every skinned mesh primitive, per node that uses it
    /// ([`SkinnedPrimitive`]).
    pub skinned: Vec<SkinnedPrimitive>,
    /// What was not imported, by name.
    pub unsupported: Vec<String>,
    /// What the specification forbids and this import tolerated (see
    /// [`GltfOptions::strict`]), by place.
    pub notices: Vec<String>,
}

impl GltfFile {
    /// Every node, parents before their children (roots first, then depth
    /// by depth; within a depth in index order).
    pub fn parent_order(&self) -> Vec<usize> {
        // each node's depth, from the nearest ancestor whose depth is known
        // (linear in the nodes: every node is walked through once)
        let mut depth: Vec<Option<usize>> = vec![None; self.nodes.len()];
        let mut path = vec![];
        for i in 0..self.nodes.len() {
            let mut at = i;
            let base = loop {
                if let Some(d) = depth[at] {
                    break d + 1;
                }
                path.push(at);
                match self.nodes[at].parent {
                    Some(p) => at = p,
                    None => break 0,
                }
            };
            for (k, &v) in path.iter().rev().enumerate() {
                depth[v] = Some(base + k);
            }
            path.clear();
        }
        let mut order: Vec<(usize, usize)> = depth
            .iter()
            .enumerate()
            .map(|(i, d)| (d.unwrap_or(0), i))
            .collect();
        order.sort_unstable();
        order.into_iter().map(|(_, i)| i).collect()
    }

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
