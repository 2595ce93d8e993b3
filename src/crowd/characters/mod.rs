//! Characters in a crowd: agents that play a skin's clip (a walk, a run)
//! at the pace of their paths, placed on them.
//!
//! **Gait.** An agent's clip phase (in cycles) is the distance it has
//! walked along its lane over the character's stride: the distance is the
//! lane's length times the whole legs walked before (passes of a loop, legs
//! of a ping-pong) plus the fraction `σ(τ)` the profile has reached on this
//! one (`1 − σ(τ)` on a ping-pong return leg, which walks forward, turned
//! round). Under any profile the feet then keep pace with the ground: a
//! foot planted in the clip stays put in the world while the clip's root
//! would have moved on by the distance walked. The clip's own root motion
//! along `forward` is taken out: every joint is moved back along `forward`
//! by the root's position there at the clip's start plus the root's
//! advance over the clip times the phase (bob, sway and the root's surges
//! within a cycle stay). So the stride that keeps the feet planted is the
//! root's advance over one cycle of the clip, the default.
//!
//! **Placement.** The pose's model space is put at the agent's position:
//! the character's `forward` along the agent's heading (projected off the
//! up vector), its `up` along the crowd's up vector (+Z on 2-D paths, whose
//! plane is z = 0), scaled by `scale`.
//!
//! **Blend.** With a blend clip, the weight towards it follows the agent's
//! speed, linearly from 0 at `from_speed` to 1 at `to_speed`; both clips
//! play at the same phase, and the stride is the two clips' strides blended
//! at the weight of the agent's mean speed (its lane's length over its
//! duration): exact while the speed is constant (the constant profile),
//! the blended pose's stride drifting from it where an eased agent's
//! weight changes.
//!
//! Three engines give the same palettes: the f64 reference
//! ([`CrowdCharacters::palettes_f64`]: the path by quadrature and root
//! finding, [`crate::crowd::Crowd::reference`], the gait and the poses in
//! f64), the f32 mirror of the GPU ([`CrowdCharacters::palettes_f32`]) and
//! the GPU ([`crate::gpu::Gpu::upload_characters`]).

mod engines;
pub use engines::{CrowdCharacters, GaitConstants};

use crate::error::{Error, Result};
use crate::gltf::GltfFile;
use crate::skeleton::{Blend, PackedSkeleton, Pose, Skeleton, Wrap};
use glam::{DMat4, DVec3};

/// How a character is made from its glTF file (the crowd file's
/// `characters` entries).
#[derive(Debug, Clone, PartialEq)]
pub struct CharacterOptions {
    /// The skin (index into the file's skins).
    pub skin: usize,
    /// The clip it walks with (an animation's name, or its index).
    pub clip: String,
    /// Distance per cycle of the clip; `None`: from `gait_speed`, else the
    /// clip root's advance along `forward` over one cycle.
    pub stride: Option<f64>,
    /// The clip's own speed (length units per second): stride = gait
    /// speed × the clip's length.
    pub gait_speed: Option<f64>,
    /// The root joint whose motion along `forward` is taken out (a node's
    /// name); `None`: the skin's topmost joint.
    pub root: Option<String>,
    /// The character's forward direction in its model space.
    pub forward: DVec3,
    /// The character's up direction in its model space.
    pub up: DVec3,
    /// Uniform scale from model to crowd units.
    pub scale: f64,
    /// A second clip blended in by speed: (clip, from speed, to speed).
    pub blend: Option<(String, f64, f64)>,
}

impl Default for CharacterOptions {
    /// Skin 0, clip `walk`, stride from the clip, root the topmost joint,
    /// forward +Z, up +Y (glTF's), scale 1, no blend.
    fn default() -> Self {
        Self {
            skin: 0,
            clip: "walk".into(),
            stride: None,
            gait_speed: None,
            root: None,
            forward: DVec3::Z,
            up: DVec3::Y,
            scale: 1.0,
            blend: None,
        }
    }
}

/// One clip of a character's gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitClip {
    /// The clip ([`Skeleton::clips`]).
    pub clip: usize,
    /// Its time range.
    pub range: (f64, f64),
    /// The root's position along `forward` at the clip's start.
    pub root_start: f64,
    /// The root's advance along `forward` over the clip.
    pub root_advance: f64,
    /// Distance per cycle.
    pub stride: f64,
}

/// The blend of a character's second clip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitBlend {
    /// The clip.
    pub clip: GaitClip,
    /// The speed at which its weight starts to grow from 0.
    pub from_speed: f64,
    /// The speed at which it is 1.
    pub to_speed: f64,
}

impl GaitBlend {
    /// The weight at `speed`: 0 up to `from_speed`, 1 from `to_speed`,
    /// linear between.
    pub fn weight(&self, speed: f64) -> f64 {
        ((speed - self.from_speed) / (self.to_speed - self.from_speed)).clamp(0.0, 1.0)
    }
}

/// A character's mesh for drawing: one skinned primitive, four influences
/// a vertex (the largest four of all its sets, normalised).
#[derive(Debug, Clone, PartialEq)]
pub struct CharacterMesh {
    /// Bind-pose positions.
    pub positions: Vec<[f32; 3]>,
    /// Four joints a vertex (indices into the skin's joints).
    pub joints: Vec<[u32; 4]>,
    /// Their weights (summing to 1).
    pub weights: Vec<[f32; 4]>,
    /// Triangle list indices.
    pub triangles: Vec<u32>,
    /// The material's base colour (linear RGBA).
    pub color: [f32; 4],
}

/// A character: a skeleton with its gait, placement and mesh.
#[derive(Debug, Clone)]
pub struct Character {
    /// Its name in the crowd file.
    pub name: String,
    /// The skeleton and its clips.
    pub skeleton: Skeleton,
    packed: PackedSkeleton,
    /// The clip it walks with.
    pub walk: GaitClip,
    /// The clip blended in by speed.
    pub blend: Option<GaitBlend>,
    /// The root joint ([`Skeleton::nodes`] index).
    pub root: usize,
    /// Forward in model space (unit, orthogonal to `up`).
    pub forward: DVec3,
    /// Up in model space (unit).
    pub up: DVec3,
    /// Model to crowd units.
    pub scale: f64,
    /// The bind-pose mesh's extent along `up` times the scale (the
    /// skeleton's rest pose where there is no mesh; at least 1e-9): what
    /// palette accuracy is stated against.
    pub height: f64,
    /// The mesh (the first skinned primitive of the skin), if any.
    pub mesh: Option<CharacterMesh>,
}

/// One agent's gait at a frame time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gait {
    /// The clip phase in cycles, in `[0, 1]`.
    pub phase: f64,
    /// The agent's speed along its lane (length units per second; 0 for
    /// a once agent before its start and after its end).
    pub speed: f64,
    /// The blend weight (0 without a blend).
    pub weight: f64,
}

impl Character {
    /// Character `name` from skin `options.skin` of `file`.
    ///
    /// Errors ([`Error::Usage`], naming what): a skin the file does not
    /// have, an unknown clip or root, a root that is not among the
    /// skeleton's nodes, a stride or gait speed that is not > 0 (or both
    /// given), a clip of zero length, a stride left to the clip whose root
    /// does not advance along `forward`, `forward` or `up` zero, not finite
    /// or parallel, a scale outside 1e-9 to 1e9, blend speeds not finite
    /// (in f32) with `from < to`.
    pub fn new(name: &str, file: &GltfFile, options: &CharacterOptions) -> Result<Self> {
        let bad = |m: String| Error::Usage(format!("character '{name}': {m}"));
        let skeleton = Skeleton::from_gltf(file, options.skin).map_err(|e| bad(e.to_string()))?;
        let (up, forward) = frame_of(options).map_err(bad)?;
        let root = root_of(&skeleton, options).map_err(bad)?;
        let setup = Setup {
            skeleton: &skeleton,
            root,
            forward,
        };
        let walk_clip = setup.clip_of(&options.clip).map_err(bad)?;
        let length = skeleton.clips[walk_clip].range.1 - skeleton.clips[walk_clip].range.0;
        let stride = stride_of(options, length).map_err(bad)?;
        let walk = setup.gait_clip(walk_clip, stride).map_err(bad)?;
        let blend = match &options.blend {
            None => None,
            Some((c, from, to)) => {
                if !((*from as f32).is_finite()
                    && (*to as f32).is_finite()
                    && (*from as f32) < (*to as f32))
                {
                    return Err(bad(format!(
                        "blend from_speed {from} and to_speed {to}: expected finite numbers, from < to"
                    )));
                }
                let clip = setup.clip_of(c).map_err(bad)?;
                Some(GaitBlend {
                    clip: setup.gait_clip(clip, None).map_err(bad)?,
                    from_speed: *from,
                    to_speed: *to,
                })
            }
        };
        let mesh = file
            .skinned
            .iter()
            .find(|p| p.skin == options.skin && !p.triangles.is_empty())
            .map(mesh_of);
        let height = match &mesh {
            Some(m) => extent(
                m.positions
                    .iter()
                    .map(|p| DVec3::from_array(p.map(f64::from))),
                up,
            ),
            None => {
                let g = skeleton.globals_f64(&Pose::new(walk_clip, walk.range.0, Wrap::Clamp));
                extent(g.iter().map(|m| m.w_axis.truncate()), up)
            }
        } * options.scale;
        let packed = skeleton.packed()?;
        Ok(Self {
            name: name.to_owned(),
            skeleton,
            packed,
            walk,
            blend,
            root,
            forward,
            up,
            scale: options.scale,
            height: height.max(1e-9),
            mesh,
        })
    }

    /// The stride of an agent whose mean speed is `speed`: the walk's, or
    /// blended with the blend clip's at the weight of that speed.
    pub fn stride_at(&self, speed: f64) -> f64 {
        match &self.blend {
            None => self.walk.stride,
            Some(b) => {
                let w = b.weight(speed);
                self.walk.stride + (b.clip.stride - self.walk.stride) * w
            }
        }
    }

    /// The pose at `gait` (clip times at its phase, blend at its weight)
    /// and the distance every joint is moved back along `forward`.
    pub fn pose(&self, gait: &Gait) -> (Pose, f64) {
        self.pose_with(
            |c| c.range.0 + gait.phase * (c.range.1 - c.range.0),
            |c| c.root_start + c.root_advance * gait.phase,
            gait.weight,
        )
    }

    /// The pose with its clips' times `at` and their roots' distances
    /// back `back` (blended at `weight`).
    fn pose_with<B>(
        &self,
        at: impl Fn(&GaitClip) -> f64,
        back: impl Fn(&GaitClip) -> B,
        weight: B,
    ) -> (Pose, B)
    where
        B: Copy
            + Into<f64>
            + std::ops::Add<Output = B>
            + std::ops::Sub<Output = B>
            + std::ops::Mul<Output = B>,
    {
        let w = &self.walk;
        match &self.blend {
            None => (Pose::new(w.clip, at(w), Wrap::Clamp), back(w)),
            Some(b) => (
                Pose {
                    clip: w.clip,
                    time: at(w),
                    wrap: Wrap::Clamp,
                    blend: Some(Blend {
                        clip: b.clip.clip,
                        time: at(&b.clip),
                        weight: weight.into(),
                    }),
                },
                back(w) + (back(&b.clip) - back(w)) * weight,
            ),
        }
    }

    /// The matrix from the character's model space to the crowd's: at
    /// `position`, `forward` along `heading` projected off `world_up`
    /// (where that is zero: along the world axis least aligned with up,
    /// projected), `up` along `world_up`, scaled, after moving the model
    /// back by `back` along `forward`. `world_up` must be a unit vector.
    pub fn placement(&self, position: DVec3, heading: DVec3, world_up: DVec3, back: f64) -> DMat4 {
        let mut h = (heading - world_up * heading.dot(world_up)).normalize_or_zero();
        if h == DVec3::ZERO {
            let a = least_aligned(world_up);
            h = (a - world_up * a.dot(world_up)).normalize();
        }
        let side_w = world_up.cross(h);
        let side_c = self.up.cross(self.forward);
        // R = h f^T + u_w u_c^T + s_w s_c^T
        let r = glam::DMat3::from_cols(h, world_up, side_w)
            * glam::DMat3::from_cols(self.forward, self.up, side_c).transpose();
        DMat4::from_translation(position)
            * DMat4::from_mat3(r)
            * DMat4::from_scale(DVec3::splat(self.scale))
            * DMat4::from_translation(-back * self.forward)
    }

    /// The skinning matrices of one agent in f64 ([`Skeleton::joint_matrices_f64`]
    /// of its pose, after its placement): top three rows, joint after
    /// joint. Errors: those of the pose.
    pub fn palette_f64(
        &self,
        gait: &Gait,
        position: DVec3,
        heading: DVec3,
        world_up: DVec3,
    ) -> Result<Vec<[f64; 12]>> {
        let (pose, back) = self.pose(gait);
        let a = self.placement(position, heading, world_up, back);
        let g = self.skeleton.globals_f64(&pose);
        Ok(self
            .skeleton
            .joints
            .iter()
            .zip(&self.skeleton.inverse_bind)
            .map(|(&k, ib)| rows(&(a * g[k] * *ib)))
            .collect())
    }

    /// The packed skeleton (the f32 engines' form).
    pub fn packed(&self) -> &PackedSkeleton {
        &self.packed
    }
}

/// A character's `up` and `forward` (projected off up), unit, and its
/// scale checked; the message says which is wrong.
fn frame_of(options: &CharacterOptions) -> std::result::Result<(DVec3, DVec3), String> {
    let up = options.up.normalize_or_zero();
    if !(up.is_finite() && up != DVec3::ZERO) {
        return Err(format!(
            "up {} is not a finite, non-zero vector",
            options.up
        ));
    }
    let f = options.forward - up * options.forward.dot(up);
    let forward = f.normalize_or_zero();
    if !(forward.is_finite()
        && forward != DVec3::ZERO
        && f.length() > 1e-9 * options.forward.length())
    {
        return Err(format!(
            "forward {} is zero, not finite or along up {}",
            options.forward, options.up
        ));
    }
    if !(1e-9..=1e9).contains(&options.scale) {
        return Err(format!("scale {}: expected 1e-9 to 1e9", options.scale));
    }
    Ok((up, forward))
}

/// The node whose motion along `forward` is the clip's root motion: the
/// one named, or the topmost joint (the first in parent-first order).
fn root_of(skeleton: &Skeleton, options: &CharacterOptions) -> std::result::Result<usize, String> {
    match &options.root {
        Some(r) => skeleton
            .nodes
            .iter()
            .position(|n| &n.name == r)
            .ok_or_else(|| {
                format!(
                    "root '{r}' is not a joint of skin {} or above one",
                    options.skin
                )
            }),
        None => {
            let mut joints = skeleton.joints.clone();
            joints.sort_unstable();
            joints
                .first()
                .copied()
                .ok_or_else(|| format!("skin {} has no joints", options.skin))
        }
    }
}

/// The stride given (`stride`, or `gait_speed` × the clip's `length`),
/// checked; `None` leaves it to the clip's root motion.
fn stride_of(options: &CharacterOptions, length: f64) -> std::result::Result<Option<f64>, String> {
    match (options.stride, options.gait_speed) {
        (Some(_), Some(_)) => Err("give a stride or a gait_speed, not both".into()),
        (Some(s), None) if !(s.is_finite() && s > 0.0 && (s as f32).is_normal()) => {
            Err(format!("stride {s} is not a number > 0 (that f32 holds)"))
        }
        (None, Some(g)) if !(g.is_finite() && g > 0.0 && (g as f32).is_normal()) => Err(format!(
            "gait_speed {g} is not a number > 0 (that f32 holds)"
        )),
        (s, g) => Ok(s.or(g.map(|g| g * length))),
    }
}

/// What a character's clips are measured against: the skeleton, the root
/// and the forward axis.
struct Setup<'a> {
    skeleton: &'a Skeleton,
    root: usize,
    forward: DVec3,
}

impl Setup<'_> {
    /// The clip named `c`, or a message listing the file's clips.
    fn clip_of(&self, c: &str) -> std::result::Result<usize, String> {
        let sk = self.skeleton;
        sk.clip(c).ok_or_else(|| {
            let names: Vec<&str> = sk.clips.iter().map(|c| c.name.as_str()).collect();
            format!(
                "no clip '{c}' (the file has: {})",
                if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                }
            )
        })
    }

    /// Clip `c` as a gait: its range, its root's position along `forward`
    /// at the start and advance over the clip, and its stride (`stride`,
    /// or the root's advance, which must be > 0).
    fn gait_clip(&self, c: usize, stride: Option<f64>) -> std::result::Result<GaitClip, String> {
        let sk = self.skeleton;
        let range = sk.clips[c].range;
        let length = range.1 - range.0;
        if length.is_nan() || length <= 0.0 {
            return Err(format!(
                "clip '{}' has no length ({} to {})",
                sk.clips[c].name, range.0, range.1
            ));
        }
        let at = |t: f64| -> f64 {
            let g = sk.globals_f64(&Pose::new(c, t, Wrap::Clamp));
            g[self.root].w_axis.truncate().dot(self.forward)
        };
        let (start, end) = (at(range.0), at(range.1));
        let stride = match stride {
            Some(s) => s,
            None if end - start > 0.0 => end - start,
            None => {
                return Err(format!(
                    "clip '{}': its root does not move forward ({} over the clip), so give a stride or a gait_speed",
                    sk.clips[c].name,
                    end - start
                ));
            }
        };
        Ok(GaitClip {
            clip: c,
            range,
            root_start: start,
            root_advance: end - start,
            stride,
        })
    }
}

/// The axis of X, Y, Z least along `u`.
fn least_aligned(u: DVec3) -> DVec3 {
    let a = u.abs();
    if a.x <= a.y && a.x <= a.z {
        DVec3::X
    } else if a.y <= a.z {
        DVec3::Y
    } else {
        DVec3::Z
    }
}

fn rows(m: &DMat4) -> [f64; 12] {
    let r = m.transpose().to_cols_array();
    std::array::from_fn(|i| r[i])
}

/// The extent of `points` along `u`.
fn extent(points: impl Iterator<Item = DVec3>, u: DVec3) -> f64 {
    let (lo, hi) = points.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        let h = p.dot(u);
        (lo.min(h), hi.max(h))
    });
    if hi >= lo { hi - lo } else { 0.0 }
}

/// A skinned primitive as a character's mesh: the four largest influences
/// of each vertex over all its sets, normalised.
fn mesh_of(p: &crate::gltf::SkinnedPrimitive) -> CharacterMesh {
    let n = p.positions.len();
    let mut joints = Vec::with_capacity(n);
    let mut weights = Vec::with_capacity(n);
    for v in 0..n {
        let mut all: Vec<(f32, u32)> = p
            .influences
            .iter()
            .flat_map(|s| (0..4).map(move |k| (s.weights[v][k], s.joints[v][k] as u32)))
            .collect();
        all.sort_by(|a, b| b.0.total_cmp(&a.0));
        all.resize(4, (0.0, 0));
        let sum: f32 = all.iter().map(|x| x.0).sum();
        let s = if sum > 0.0 { 1.0 / sum } else { 0.0 };
        joints.push(std::array::from_fn(|k| all[k].1));
        weights.push(std::array::from_fn(|k| all[k].0 * s));
    }
    CharacterMesh {
        positions: p.positions.clone(),
        joints,
        weights,
        triangles: p.triangles.clone(),
        color: p.base_color,
    }
}
