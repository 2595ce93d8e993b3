//! Skeletons: a glTF skin's joints and the nodes above them, its clips (the
//! file's animations on those nodes), and joint matrices for many poses at
//! once.
//!
//! The rules are glTF 2.0's ("Skins"): a joint's global transform is the
//! product of the local transforms (`T · R · S`) of its ancestors and
//! itself, root first, every ancestor counted whether it is a joint or not;
//! its skinning matrix is that global transform times its inverse bind
//! matrix (identity where the skin has none); the skinned mesh node's own
//! transform does not enter. A pose is a clip at a time (looped or
//! clamped to the clip's range), optionally blended with a second clip at
//! its own time: translations and scales lerped, rotations nlerped in one
//! hemisphere (the second negated where the two are more than a half turn
//! apart), `weight` 0 the first clip's pose and 1 the second's bit for bit.
//!
//! Out: per pose, per joint in the skin's order, the top three rows of the
//! 4×4 matrix, row by row (`[m00 m01 m02 m03 m10 … m23]`; the fourth row is
//! `0 0 0 1`): joint-major within a pose, pose after pose.
//!
//! ```
//! use inbetween::gltf::{self, GltfOptions};
//! use inbetween::skeleton::{Pose, Skeleton, Space, Wrap};
//! let file = gltf::load("examples/skinned.gltf".as_ref(), GltfOptions::default())?;
//! let skeleton = Skeleton::from_gltf(&file, 0)?;
//! let poses: Vec<Pose> = (0..4).map(|i| Pose::new(0, 0.25 * i as f64, Wrap::Loop)).collect();
//! let m = skeleton.joint_matrices_f64(&poses, Space::Skin)?;
//! assert_eq!(m.len(), poses.len() * skeleton.joints.len());
//! # Ok::<(), inbetween::Error>(())
//! ```

use crate::clip::Transform;
use crate::cpu::fast::Threads;
use crate::error::{Error, Result};
use crate::gltf::{ChannelTracks, GltfAnimation, GltfFile, TargetPath};
use crate::packed::batch::{Batch, Query};
use crate::rotation::RotationTrack;
use crate::track::Track;
use glam::{DMat4, Mat4, Quat, Vec3, Vec4Swizzles};

/// One node a skeleton composes: a joint or an ancestor of one.
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonNode {
    /// The node's index in the file.
    pub node: usize,
    /// Its name.
    pub name: String,
    /// Its parent's place in [`Skeleton::nodes`] (`None` for a root).
    pub parent: Option<usize>,
    /// Its rest pose (what a clip that does not animate it uses).
    pub rest: Transform,
}

/// A clip's tracks on one skeleton node (none: the rest pose's).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeChannels {
    /// Translation (3 components).
    pub translation: Option<Track>,
    /// Rotation.
    pub rotation: Option<RotationTrack>,
    /// Scale (3 components).
    pub scale: Option<Track>,
}

/// One animation of the file on a skeleton's nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonClip {
    /// The animation's name.
    pub name: String,
    /// Its time range: the earliest first key and latest last key over all
    /// its channels (also those on nodes outside the skeleton), what
    /// [`Wrap`] loops or clamps to.
    pub range: (f64, f64),
    /// Per skeleton node (as [`Skeleton::nodes`]), its tracks.
    pub channels: Vec<NodeChannels>,
}

/// How a pose's time is taken into its clip's range `(t0, t1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// Clamped to `[t0, t1]`.
    Clamp,
    /// `t0 + (t − t0) mod (t1 − t0)` (`t0` for a clip of no length).
    Loop,
}

impl Wrap {
    /// `t` taken into `range`.
    pub fn apply(self, t: f64, (t0, t1): (f64, f64)) -> f64 {
        match self {
            Wrap::Clamp => t.clamp(t0, t1.max(t0)),
            Wrap::Loop => {
                let d = t1 - t0;
                if d > 0.0 {
                    t0 + (t - t0).rem_euclid(d)
                } else {
                    t0
                }
            }
        }
    }
}

/// A second clip a pose blends towards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blend {
    /// The clip ([`Skeleton::clips`]).
    pub clip: usize,
    /// Its time (wrapped as the pose's).
    pub time: f64,
    /// 0: the pose's own clip; 1: this one; in between the module's rule.
    pub weight: f64,
}

/// One pose: a clip at a time, optionally blended with another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The clip ([`Skeleton::clips`]).
    pub clip: usize,
    /// The time (any finite f64; wrapped by `wrap`).
    pub time: f64,
    /// How the time is taken into the clip's range.
    pub wrap: Wrap,
    /// A second clip to blend with.
    pub blend: Option<Blend>,
}

impl Pose {
    /// The pose's time and its blend's, each wrapped into its clip's range
    /// (`range` of a clip index).
    pub(crate) fn times(&self, range: impl Fn(usize) -> (f64, f64)) -> (f64, Option<(Blend, f64)>) {
        let t = self.wrap.apply(self.time, range(self.clip));
        let second = self
            .blend
            .map(|b| (b, self.wrap.apply(b.time, range(b.clip))));
        (t, second)
    }

    /// Clip `clip` at `time`, no blend.
    pub fn new(clip: usize, time: f64, wrap: Wrap) -> Self {
        Self {
            clip,
            time,
            wrap,
            blend: None,
        }
    }
}

/// Which matrix of each joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Space {
    /// Its global (world) transform.
    World,
    /// Its skinning matrix: the global transform times its inverse bind
    /// matrix.
    Skin,
}

/// A skin's joints, the nodes above them and the file's clips on them.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// The skin's name.
    pub name: String,
    /// Every joint and each of its ancestors, parents before their
    /// children (whatever order the file lists them in).
    pub nodes: Vec<SkeletonNode>,
    /// Each joint of the skin, in the skin's order: its place in `nodes`.
    pub joints: Vec<usize>,
    /// Each joint's inverse bind matrix.
    pub inverse_bind: Vec<DMat4>,
    /// Every animation of the file, as clips on `nodes`.
    pub clips: Vec<SkeletonClip>,
}

/// `T · R · S` as the top three rows, row by row.
fn rows_f64(m: &DMat4) -> [f64; 12] {
    let r = m.transpose().to_cols_array();
    let mut out = [0.0; 12];
    out.copy_from_slice(&r[..12]);
    out
}

fn rows_f32(m: &Mat4) -> [f32; 12] {
    let r = m.transpose().to_cols_array();
    let mut out = [0.0; 12];
    out.copy_from_slice(&r[..12]);
    out
}

impl Skeleton {
    /// Skin `skin` of `file` ([`GltfFile::skins`]) with every animation of
    /// the file as a clip. Errors: [`Error::Usage`] for a skin the file does
    /// not have.
    pub fn from_gltf(file: &GltfFile, skin: usize) -> Result<Self> {
        let s = file.skins.get(skin).ok_or_else(|| {
            Error::Usage(format!(
                "skin {skin}: the file has {} skins",
                file.skins.len()
            ))
        })?;
        // the joints and every ancestor, parents first
        let mut wanted = vec![false; file.nodes.len()];
        for &j in &s.joints {
            let mut at = Some(j);
            // (a walk stops where an earlier one went: linear in the nodes)
            while let Some(n) = at.filter(|&n| !wanted[n]) {
                wanted[n] = true;
                at = file.nodes[n].parent;
            }
        }
        let order: Vec<usize> = file
            .parent_order()
            .into_iter()
            .filter(|&n| wanted[n])
            .collect();
        let mut place = vec![usize::MAX; file.nodes.len()];
        for (i, &n) in order.iter().enumerate() {
            place[n] = i;
        }
        let nodes = order
            .iter()
            .map(|&n| SkeletonNode {
                node: n,
                name: file.nodes[n].name.clone(),
                parent: file.nodes[n].parent.map(|p| place[p]),
                rest: file.nodes[n].rest,
            })
            .collect();
        let clips = file
            .animations
            .iter()
            .map(|a| clip_of(a, &place, order.len()))
            .collect();
        Ok(Self {
            name: s.name.clone(),
            nodes,
            joints: s.joints.iter().map(|&j| place[j]).collect(),
            inverse_bind: s.inverse_bind.clone(),
            clips,
        })
    }

    /// The joints' names, in the skin's order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints
            .iter()
            .map(|&j| self.nodes[j].name.as_str())
            .collect()
    }

    /// The clip of this name, or of this index when `name` is a number no
    /// clip is named.
    pub fn clip(&self, name: &str) -> Option<usize> {
        self.clips
            .iter()
            .position(|c| c.name == name)
            .or_else(|| name.parse::<usize>().ok().filter(|&i| i < self.clips.len()))
    }

    /// Checks what the public fields could leave inconsistent: one inverse
    /// bind matrix per joint, joints among the nodes, each node's parent
    /// before it, one channel set per node in every clip. Errors:
    /// [`Error::Usage`].
    fn consistent(&self) -> Result<()> {
        let n = self.nodes.len();
        let bad = |why: String| Err(Error::Usage(format!("skeleton '{}': {why}", self.name)));
        if self.inverse_bind.len() != self.joints.len() {
            return bad(format!(
                "{} inverse bind matrices for {} joints",
                self.inverse_bind.len(),
                self.joints.len()
            ));
        }
        if let Some(j) = self.joints.iter().find(|&&j| j >= n) {
            return bad(format!("joint node {j} of {n}"));
        }
        if let Some(k) = (0..n).find(|&k| self.nodes[k].parent.is_some_and(|p| p >= k)) {
            return bad(format!("node {k}'s parent does not come before it"));
        }
        if let Some(c) = self.clips.iter().find(|c| c.channels.len() != n) {
            return bad(format!(
                "clip '{}' has channels for {} of {n} nodes",
                c.name,
                c.channels.len()
            ));
        }
        Ok(())
    }

    /// Node `k`'s local transform under `clip` at `t` (already wrapped), in
    /// f64.
    fn local(&self, clip: usize, k: usize, t: f64) -> Transform {
        let ch = &self.clips[clip].channels[k];
        let rest = &self.nodes[k].rest;
        Transform {
            translation: ch
                .translation
                .as_ref()
                .map_or(rest.translation, |tr| tr.eval(t).truncate()),
            rotation: ch.rotation.as_ref().map_or(rest.rotation, |r| r.eval(t)),
            scale: ch
                .scale
                .as_ref()
                .map_or(rest.scale, |tr| tr.eval(t).truncate()),
        }
    }

    /// Every node's global transform in pose `p`, in f64 (`nodes` order).
    /// The poses must be checked.
    pub(crate) fn globals_f64(&self, p: &Pose) -> Vec<DMat4> {
        let (t, second) = p.times(|c| self.clips[c].range);
        let mut g: Vec<DMat4> = Vec::with_capacity(self.nodes.len());
        for (k, n) in self.nodes.iter().enumerate() {
            let mut tf = self.local(p.clip, k, t);
            if let Some((b, tb)) = second {
                tf = blend_f64(tf, self.local(b.clip, k, tb), b.weight);
            }
            let m = tf.matrix();
            g.push(match n.parent {
                Some(q) => g[q] * m,
                None => m,
            });
        }
        g
    }

    /// The f64 reference: every pose's joint matrices (see the module's
    /// text for the layout), each track by its own f64 evaluation and the
    /// hierarchy composed in f64. Errors: [`Error::Usage`] for a pose whose
    /// clip is out of range or whose blend weight is outside `[0, 1]`, and
    /// for a skeleton whose fields disagree ([`Skeleton::packed`]);
    /// [`Error::NonFiniteQuery`] for a time that is not finite;
    /// [`Error::HostMemory`].
    pub fn joint_matrices_f64(&self, poses: &[Pose], space: Space) -> Result<Vec<[f64; 12]>> {
        self.consistent()?;
        check_poses(poses, self.clips.len())?;
        let mut out = crate::error::try_vec(poses.len() * self.joints.len(), "joint matrices")?;
        for p in poses {
            let g = self.globals_f64(p);
            for (j, &k) in self.joints.iter().enumerate() {
                let m = match space {
                    Space::World => g[k],
                    Space::Skin => g[k] * self.inverse_bind[j],
                };
                out.push(rows_f64(&m));
            }
        }
        Ok(out)
    }

    /// Every clip's tracks packed for the f32 engines, once.
    ///
    /// Errors: [`Error::Usage`] for a skeleton whose fields disagree (an
    /// inverse bind matrix per joint, parents before children), those of
    /// [`Batch::push`].
    pub fn packed(&self) -> Result<PackedSkeleton> {
        self.consistent()?;
        let mut batch = Batch::new();
        let mut index = Vec::with_capacity(self.clips.len());
        for c in &self.clips {
            let mut per = Vec::with_capacity(c.channels.len());
            for ch in &c.channels {
                let t = ch.translation.as_ref().map(|t| batch.push(t)).transpose()?;
                let r = ch
                    .rotation
                    .as_ref()
                    .map(|r| batch.push_rotation(r))
                    .transpose()?;
                let s = ch.scale.as_ref().map(|t| batch.push(t)).transpose()?;
                per.push([t, r, s]);
            }
            index.push(per);
        }
        let rest = self
            .nodes
            .iter()
            .map(|n| {
                (
                    n.rest.translation.as_vec3(),
                    n.rest.rotation.as_quat(),
                    n.rest.scale.as_vec3(),
                )
            })
            .collect();
        Ok(PackedSkeleton {
            batch,
            index,
            rest,
            parents: self.nodes.iter().map(|n| n.parent).collect(),
            joints: self.joints.clone(),
            inverse_bind: self.inverse_bind.iter().map(DMat4::as_mat4).collect(),
            ranges: self.clips.iter().map(|c| c.range).collect(),
        })
    }

    /// The f32 mirror: every pose's joint matrices as
    /// [`Skeleton::joint_matrices_f64`] lays them out, each track evaluated
    /// by the crate's f32 evaluator (the GPU kernels' mirror), the blend and
    /// the hierarchy in f32, poses spread over `threads`. Accuracy against
    /// the f64 reference: within 1e-5 of the skeleton's extent (tested
    /// against three.js). Errors: those of [`Skeleton::joint_matrices_f64`]
    /// and of [`Skeleton::packed`].
    pub fn joint_matrices(
        &self,
        poses: &[Pose],
        space: Space,
        threads: Threads,
    ) -> Result<Vec<[f32; 12]>> {
        // (the packed skeleton checks the poses)
        self.packed()?.joint_matrices(poses, space, threads)
    }
}

/// Checks `poses` against `clips` clips: clips that exist, finite times,
/// blend weights in `[0, 1]`. Errors: [`Error::Usage`] naming the pose,
/// [`Error::NonFiniteQuery`].
pub(crate) fn check_poses(poses: &[Pose], clips: usize) -> Result<()> {
    for (i, p) in poses.iter().enumerate() {
        let mut these = std::iter::once(p.clip).chain(p.blend.map(|b| b.clip));
        if let Some(c) = these.find(|&c| c >= clips) {
            return Err(Error::Usage(format!("pose {i}: clip {c} of {clips}")));
        }
        if let Some(t) = std::iter::once(p.time)
            .chain(p.blend.map(|b| b.time))
            .find(|t| !t.is_finite())
        {
            return Err(Error::NonFiniteQuery { query: i, value: t });
        }
        if let Some(b) = p.blend {
            if !(0.0..=1.0).contains(&b.weight) {
                return Err(Error::Usage(format!(
                    "pose {i}: blend weight {} is not in [0, 1]",
                    b.weight
                )));
            }
        }
    }
    Ok(())
}

/// `a` towards `b` by `w`: translations and scales lerped, rotations
/// nlerped in `a`'s hemisphere; `w` 0 is `a` and 1 is `b`, exactly.
pub fn blend_f64(a: Transform, b: Transform, w: f64) -> Transform {
    if w == 0.0 {
        return a;
    }
    if w == 1.0 {
        return b;
    }
    let rb = if a.rotation.dot(b.rotation) < 0.0 {
        -b.rotation
    } else {
        b.rotation
    };
    let q = a.rotation * (1.0 - w) + rb * w;
    Transform {
        translation: a.translation.lerp(b.translation, w),
        rotation: q.normalize(),
        scale: a.scale.lerp(b.scale, w),
    }
}

/// [`blend_f64`] in f32, the same operations.
fn blend_f32(a: (Vec3, Quat, Vec3), b: (Vec3, Quat, Vec3), w: f32) -> (Vec3, Quat, Vec3) {
    if w == 0.0 {
        return a;
    }
    if w == 1.0 {
        return b;
    }
    let rb = if a.1.dot(b.1) < 0.0 { -b.1 } else { b.1 };
    let q = a.1 * (1.0 - w) + rb * w;
    (a.0.lerp(b.0, w), q.normalize(), a.2.lerp(b.2, w))
}

/// An animation's channels on the skeleton's nodes (`place[node]`, or
/// `usize::MAX` for a node outside it).
fn clip_of(a: &GltfAnimation, place: &[usize], nodes: usize) -> SkeletonClip {
    let mut channels = vec![NodeChannels::default(); nodes];
    for c in &a.channels {
        let k = place[c.node];
        if k == usize::MAX {
            continue;
        }
        match (&c.tracks, c.path) {
            (ChannelTracks::Vector(t), TargetPath::Translation) => {
                channels[k].translation = Some(t.clone())
            }
            (ChannelTracks::Vector(t), TargetPath::Scale) => channels[k].scale = Some(t.clone()),
            (ChannelTracks::Rotation(r), _) => channels[k].rotation = Some(r.clone()),
            _ => {}
        }
    }
    SkeletonClip {
        name: a.name.clone(),
        range: a.range(),
        channels,
    }
}

/// A skeleton's clips packed for the f32 engines ([`Skeleton::packed`]).
#[derive(Debug, Clone)]
pub struct PackedSkeleton {
    /// Every clip's tracks.
    pub batch: Batch,
    /// Per clip, per node: its translation, rotation and scale tracks in
    /// `batch`.
    pub index: Vec<Vec<[Option<u32>; 3]>>,
    /// Each node's rest translation, rotation and scale.
    pub rest: Vec<(Vec3, Quat, Vec3)>,
    /// Each node's parent.
    pub parents: Vec<Option<usize>>,
    /// The joints' nodes.
    pub joints: Vec<usize>,
    /// The joints' inverse bind matrices, f32.
    pub inverse_bind: Vec<Mat4>,
    /// Each clip's range.
    pub ranges: Vec<(f64, f64)>,
}

impl PackedSkeleton {
    /// [`Skeleton::joint_matrices`] on these packed clips.
    ///
    /// Errors: [`Error::Usage`] for a pose's clip out of range or a blend
    /// weight outside `[0, 1]`, [`Error::NonFiniteQuery`] for a time that
    /// is not finite, [`Error::HostMemory`].
    pub fn joint_matrices(
        &self,
        poses: &[Pose],
        space: Space,
        threads: Threads,
    ) -> Result<Vec<[f32; 12]>> {
        use rayon::prelude::*;
        check_poses(poses, self.ranges.len())?;
        let j = self.joints.len();
        let mut out: Vec<[f32; 12]> = crate::error::try_vec(poses.len() * j, "joint matrices")?;
        out.resize(poses.len() * j, [0.0; 12]);
        if j == 0 {
            return Ok(out);
        }
        const CHUNK: usize = 64;
        let work = |(ps, o): (&[Pose], &mut [[f32; 12]])| -> Result<()> {
            let mut g = vec![Mat4::IDENTITY; self.rest.len()];
            for (p, o) in ps.iter().zip(o.chunks_mut(j)) {
                self.pose(p, space, &mut g, o)?;
            }
            Ok(())
        };
        let chunks = poses.chunks(CHUNK).zip(out.chunks_mut(CHUNK * j));
        match threads {
            Threads::One => chunks.into_iter().try_for_each(work)?,
            Threads::All => chunks
                .collect::<Vec<_>>()
                .into_par_iter()
                .try_for_each(work)?,
        }
        Ok(out)
    }

    /// Node `k`'s local TRS under clip `c` at `t` (wrapped), f32: each
    /// track by the f32 evaluator.
    fn local(&self, c: usize, k: usize, t: f64) -> Result<(Vec3, Quat, Vec3)> {
        let [ti, ri, si] = self.index[c][k];
        let (rt, rr, rs) = self.rest[k];
        let at = |track: u32| -> Result<glam::Vec4> {
            let q = self.batch.pack_query(0, Query { track, t })?;
            let b = &self.batch;
            Ok(crate::cpu::eval::eval_track_value(
                &b.tracks,
                &b.segments,
                q.track as usize,
                q.t_hi,
                q.t_lo,
            ))
        };
        Ok((
            match ti {
                Some(i) => at(i)?.xyz(),
                None => rt,
            },
            match ri {
                Some(i) => Quat::from_vec4(at(i)?),
                None => rr,
            },
            match si {
                Some(i) => at(i)?.xyz(),
                None => rs,
            },
        ))
    }

    /// One pose into `out` (one matrix per joint), `g` the nodes' globals.
    fn pose(&self, p: &Pose, space: Space, g: &mut [Mat4], out: &mut [[f32; 12]]) -> Result<()> {
        let (t, second) = p.times(|c| self.ranges[c]);
        for k in 0..self.rest.len() {
            let mut tf = self.local(p.clip, k, t)?;
            if let Some((b, tb)) = second {
                tf = blend_f32(tf, self.local(b.clip, k, tb)?, b.weight as f32);
            }
            let m = Mat4::from_scale_rotation_translation(tf.2, tf.1, tf.0);
            g[k] = match self.parents[k] {
                Some(q) => g[q] * m,
                None => m,
            };
        }
        for (j, (&k, o)) in self.joints.iter().zip(out.iter_mut()).enumerate() {
            *o = rows_f32(&match space {
                Space::World => g[k],
                Space::Skin => g[k] * self.inverse_bind[j],
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    #[test]
    fn blend_ends_are_the_clips_and_the_middle_is_nlerp_in_one_hemisphere() {
        let a = Transform {
            translation: DVec3::new(1.0, 2.0, 3.0),
            rotation: DQuat::from_rotation_y(0.3),
            scale: DVec3::ONE,
        };
        let b = Transform {
            translation: DVec3::new(-1.0, 0.0, 5.0),
            // the same rotation as from_rotation_y(2.0), the other sign
            rotation: -DQuat::from_rotation_y(2.0),
            scale: DVec3::splat(3.0),
        };
        assert_eq!(blend_f64(a, b, 0.0), a);
        assert_eq!(blend_f64(a, b, 1.0), b);
        let m = blend_f64(a, b, 0.5);
        assert_eq!(m.translation, DVec3::new(0.0, 1.0, 4.0));
        assert_eq!(m.scale, DVec3::splat(2.0));
        // nlerp halfway between two rotations about +Y is the mean angle
        let want = DQuat::from_rotation_y(1.15);
        assert!(m.rotation.dot(want).abs() > 1.0 - 1e-12, "{:?}", m.rotation);
        // without the hemisphere flip the mean would be far off
        let naive = (a.rotation * 0.5 + b.rotation * 0.5).normalize();
        assert!(naive.dot(want).abs() < 0.9);
    }

    #[test]
    fn wrap_loops_and_clamps() {
        assert_eq!(Wrap::Loop.apply(2.5, (0.0, 1.0)), 0.5);
        assert_eq!(Wrap::Loop.apply(-0.25, (0.0, 1.0)), 0.75);
        assert_eq!(Wrap::Clamp.apply(2.5, (0.0, 1.0)), 1.0);
        assert_eq!(Wrap::Loop.apply(7.0, (1.0, 1.0)), 1.0);
    }
}
