//! Clips: named channels, each with its own keys ("a key frame is only key
//! for a subset of parameters").

use crate::error::{Error, Result};
use crate::rotation::RotationTrack;
use crate::track::Track;
use glam::{DMat4, DQuat, DVec3, DVec4};
use std::collections::BTreeMap;

/// A set of named tracks evaluated together; each channel keeps its own key
/// times, so a key may exist for some channels and not others.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clip {
    channels: BTreeMap<String, Track>,
}

impl Clip {
    /// An empty clip.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a track under its own name. Errors: [`Error::DuplicateChannel`].
    pub fn insert(&mut self, track: Track) -> Result<()> {
        if self.channels.contains_key(track.name()) {
            return Err(Error::DuplicateChannel(track.name().to_owned()));
        }
        self.channels.insert(track.name().to_owned(), track);
        Ok(())
    }

    /// Adds a track (builder style).
    pub fn with(mut self, track: Track) -> Result<Self> {
        self.insert(track)?;
        Ok(self)
    }

    /// The channel of that name.
    pub fn channel(&self, name: &str) -> Option<&Track> {
        self.channels.get(name)
    }

    /// All channels, in name order.
    pub fn channels(&self) -> impl Iterator<Item = &Track> {
        self.channels.values()
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// Whether the clip has no channels.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// The earliest first key and the latest last key over all channels
    /// (`None` for an empty clip).
    pub fn range(&self) -> Option<(f64, f64)> {
        self.channels
            .values()
            .map(Track::range)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// Every channel's value at `t`, in name order; each channel follows its
    /// own extrapolation outside its own keys.
    pub fn eval(&self, t: f64) -> Vec<(&str, DVec4)> {
        self.channels
            .values()
            .map(|c| (c.name(), c.eval(t)))
            .collect()
    }
}

/// Per node: translation, rotation and scale tracks, each with its own keys.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeTracks {
    /// Node index.
    pub node: usize,
    /// Node name.
    pub name: String,
    /// The pose used for the paths without a track.
    pub rest: Transform,
    /// Translation track (3 components).
    pub translation: Option<Track>,
    /// Rotation track.
    pub rotation: Option<RotationTrack>,
    /// Scale track (3 components).
    pub scale: Option<Track>,
}

/// Transform channels per node, evaluated together to a transform and a
/// matrix (`T · R · S`) per node.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformClip {
    /// The nodes, in the order their first channel appears.
    pub nodes: Vec<NodeTracks>,
}

impl TransformClip {
    /// Every node's transform at `t` (each track follows its own
    /// extrapolation outside its keys).
    pub fn eval(&self, t: f64) -> Vec<(&str, Transform)> {
        self.nodes
            .iter()
            .map(|n| {
                let v3 = |tr: &Track| tr.eval(t).truncate();
                let tf = Transform {
                    translation: n.translation.as_ref().map_or(n.rest.translation, v3),
                    rotation: n.rotation.as_ref().map_or(n.rest.rotation, |r| r.eval(t)),
                    scale: n.scale.as_ref().map_or(n.rest.scale, v3),
                };
                (n.name.as_str(), tf)
            })
            .collect()
    }

    /// Every node's matrix at `t`.
    pub fn matrices(&self, t: f64) -> Vec<(&str, glam::DMat4)> {
        self.eval(t)
            .into_iter()
            .map(|(n, tf)| (n, tf.matrix()))
            .collect()
    }

    /// Every node's matrix at each of `times`, in f32: `result[k][i]` is
    /// node `i` at `times[k]`. The translation, rotation and scale tracks
    /// are evaluated on the GPU when one is given (all of them in one batch
    /// and one dispatch), else on the CPU in f64; the host composes
    /// `T · R · S` in f32. Accuracy against the f64 matrices, relative to
    /// the matrix's largest entry (or 1): within 2e-6 from the GPU
    /// (measured 3.9e-7 on lavapipe), 2e-7 from the CPU (f32 rounding of
    /// the f64 matrix; measured 5.1e-8). Errors: a non-finite
    /// time ([`Error::NonFiniteQuery`]), a value that overflows f32, and
    /// the GPU's.
    pub fn bake_matrices(
        &self,
        gpu: Option<&crate::gpu::Gpu>,
        times: &[f64],
    ) -> Result<Vec<Vec<glam::Mat4>>> {
        if let Some((query, &value)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(Error::NonFiniteQuery { query, value });
        }
        let Some(g) = gpu else {
            return Ok(times
                .iter()
                .map(|&t| {
                    self.matrices(t)
                        .into_iter()
                        .map(|(_, m)| m.as_mat4())
                        .collect()
                })
                .collect());
        };
        // per node: the baked channel of each track, if it has one
        use crate::bake::{BakeChannel, Baker, Device};
        let mut channels = vec![];
        let mut index: Vec<[Option<usize>; 3]> = vec![];
        for n in &self.nodes {
            let parts = [
                n.translation.as_ref().map(BakeChannel::track),
                n.rotation.as_ref().map(BakeChannel::rotation),
                n.scale.as_ref().map(BakeChannel::track),
            ];
            let mut ix = [None; 3];
            for (i, c) in parts.into_iter().enumerate() {
                if let Some(mut c) = c {
                    // unique names: node names need not be
                    c.name = channels.len().to_string();
                    ix[i] = Some(channels.len());
                    channels.push(c);
                }
            }
            index.push(ix);
        }
        let baked = Baker::new(channels, Device::Gpu(g))?.bake(times, false)?;
        let nt = times.len();
        let at = |j: Option<usize>, k: usize| j.map(|j| baked.channels[j].value(k));
        Ok((0..nt)
            .map(|k| {
                self.nodes
                    .iter()
                    .zip(&index)
                    .map(|(n, &[t, r, s])| {
                        let rest = |v: glam::DVec3| v.as_vec3();
                        let v3 = |a: &[f32]| glam::Vec3::new(a[0], a[1], a[2]);
                        let tr = at(t, k).map_or(rest(n.rest.translation), v3);
                        let sc = at(s, k).map_or(rest(n.rest.scale), v3);
                        let q = at(r, k).map_or(n.rest.rotation.as_quat(), glam::Quat::from_slice);
                        glam::Mat4::from_scale_rotation_translation(sc, q, tr)
                    })
                    .collect()
            })
            .collect())
    }
}

/// A transform: translation, rotation, scale; its matrix is `T · R · S`
/// (glTF's order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation.
    pub translation: DVec3,
    /// Rotation.
    pub rotation: DQuat,
    /// Scale.
    pub scale: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
            scale: DVec3::ONE,
        }
    }
}

impl Transform {
    /// `T · R · S`.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}
