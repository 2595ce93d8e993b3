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

use super::{Agent, Crowd, LoopMode};
use crate::cpu::fast::Threads;
use crate::error::{Error, Result};
use crate::gltf::GltfFile;
use crate::packed::layout::{LOOP_ONCE, PackedAgent, PackedFrame, split_short};
use crate::skeleton::{Blend, PackedSkeleton, Pose, Skeleton, Space, Wrap};
use glam::{DMat4, DVec3, DVec4, Mat4, Vec3};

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
        let up = options.up.normalize_or_zero();
        if !(up.is_finite() && up != DVec3::ZERO) {
            return Err(bad(format!(
                "up {} is not a finite, non-zero vector",
                options.up
            )));
        }
        let f = options.forward - up * options.forward.dot(up);
        let forward = f.normalize_or_zero();
        if !(forward.is_finite()
            && forward != DVec3::ZERO
            && f.length() > 1e-9 * options.forward.length())
        {
            return Err(bad(format!(
                "forward {} is zero, not finite or along up {}",
                options.forward, options.up
            )));
        }
        if !(1e-9..=1e9).contains(&options.scale) {
            return Err(bad(format!(
                "scale {}: expected 1e-9 to 1e9",
                options.scale
            )));
        }
        let root = match &options.root {
            Some(r) => skeleton
                .nodes
                .iter()
                .position(|n| &n.name == r)
                .ok_or_else(|| {
                    bad(format!(
                        "root '{r}' is not a joint of skin {} or above one",
                        options.skin
                    ))
                })?,
            None => {
                // the topmost joint: the first in parent-first order
                let mut joints = skeleton.joints.clone();
                joints.sort_unstable();
                *joints
                    .first()
                    .ok_or_else(|| bad(format!("skin {} has no joints", options.skin)))?
            }
        };
        let clip_of = |c: &str| -> Result<usize> {
            skeleton.clip(c).ok_or_else(|| {
                let names: Vec<&str> = skeleton.clips.iter().map(|c| c.name.as_str()).collect();
                bad(format!(
                    "no clip '{c}' (the file has: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                ))
            })
        };
        let gait_clip = |c: usize, stride: Option<f64>| -> Result<GaitClip> {
            let range = skeleton.clips[c].range;
            let length = range.1 - range.0;
            if length.is_nan() || length <= 0.0 {
                return Err(bad(format!(
                    "clip '{}' has no length ({} to {})",
                    skeleton.clips[c].name, range.0, range.1
                )));
            }
            let at = |t: f64| -> f64 {
                let g = skeleton.globals_f64(&Pose::new(c, t, Wrap::Clamp));
                g[root].w_axis.truncate().dot(forward)
            };
            let (start, end) = (at(range.0), at(range.1));
            let stride = match stride {
                Some(s) => s,
                None if end - start > 0.0 => end - start,
                None => {
                    return Err(bad(format!(
                        "clip '{}': its root does not move forward ({} over the clip), so give a stride or a gait_speed",
                        skeleton.clips[c].name,
                        end - start
                    )));
                }
            };
            Ok(GaitClip {
                clip: c,
                range,
                root_start: start,
                root_advance: end - start,
                stride,
            })
        };
        let walk_clip = clip_of(&options.clip)?;
        let length = skeleton.clips[walk_clip].range.1 - skeleton.clips[walk_clip].range.0;
        let stride = match (options.stride, options.gait_speed) {
            (Some(_), Some(_)) => {
                return Err(bad("give a stride or a gait_speed, not both".into()));
            }
            (Some(s), None) if !(s.is_finite() && s > 0.0 && (s as f32).is_normal()) => {
                return Err(bad(format!(
                    "stride {s} is not a number > 0 (that f32 holds)"
                )));
            }
            (None, Some(g)) if !(g.is_finite() && g > 0.0 && (g as f32).is_normal()) => {
                return Err(bad(format!(
                    "gait_speed {g} is not a number > 0 (that f32 holds)"
                )));
            }
            (s, g) => s.or(g.map(|g| g * length)),
        };
        let walk = gait_clip(walk_clip, stride)?;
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
                Some(GaitBlend {
                    clip: gait_clip(clip_of(c)?, None)?,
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

/// A crowd's characters and which agent plays which.
#[derive(Debug, Clone, Default)]
pub struct CrowdCharacters {
    /// The characters.
    pub characters: Vec<Character>,
    /// Per agent, its character (`None`: drawn as an arrowhead).
    pub of_agent: Vec<Option<u32>>,
}

/// An agent's gait constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitConstants {
    /// Cycles of the clip per leg (pass) of the agent: its lane's length
    /// over its stride.
    pub cycles_per_leg: f64,
    /// The agent's mean speed: its lane's length over its duration.
    pub mean_speed: f64,
    /// Its stride ([`Character::stride_at`] its mean speed).
    pub stride: f64,
}

impl CrowdCharacters {
    /// Whether any agent plays a character.
    pub fn any(&self) -> bool {
        self.of_agent.iter().any(Option::is_some)
    }

    /// Each character's agents, in agent order (the order of its palette
    /// and its instanced draw).
    pub fn agents_of(&self) -> Vec<Vec<u32>> {
        let mut out = vec![vec![]; self.characters.len()];
        for (i, c) in self.of_agent.iter().enumerate() {
            if let Some(c) = c {
                out[*c as usize].push(i as u32);
            }
        }
        out
    }

    /// Agent `i`'s gait constants (zero for an agent without a character).
    pub fn constants(&self, crowd: &Crowd, i: usize) -> GaitConstants {
        let Some(c) = self.of_agent.get(i).copied().flatten() else {
            return GaitConstants {
                cycles_per_leg: 0.0,
                mean_speed: 0.0,
                stride: 0.0,
            };
        };
        let ch = &self.characters[c as usize];
        let a = &crowd.agents()[i];
        let length = crowd.lane_length(i);
        let mean = length / a.duration;
        let stride = ch.stride_at(mean);
        GaitConstants {
            cycles_per_leg: length / stride,
            mean_speed: mean,
            stride,
        }
    }

    /// The agents in GPU form for a frame of characters: as
    /// [`Crowd::gpu_agents`], with each character agent's cycles per leg
    /// as a two-float in `attr_first` and `attr_mask` (f32 bits; the high
    /// part of 8 significant bits, [`crate::packed::layout::split_short`]:
    /// WGSL `agent_gait`).
    ///
    /// Errors: those of [`Crowd::gpu_agents`].
    pub fn gpu_agents(&self, crowd: &Crowd) -> Result<Vec<PackedAgent>> {
        let mut agents = crowd.gpu_agents()?;
        for (i, a) in agents.iter_mut().enumerate() {
            let (hi, lo) = split_short(self.constants(crowd, i).cycles_per_leg);
            a.attr_first = hi.to_bits();
            a.attr_mask = lo.to_bits();
        }
        Ok(agents)
    }

    /// The f64 reference of agent `i`'s gait at `time` (see the module's
    /// text): the distance walked from the agent's loop mode, profile
    /// (`σ`, `σ'` in f64) and lane length ([`Crowd::lane_length`]).
    pub fn gait_f64(&self, crowd: &Crowd, i: usize, time: f64) -> Gait {
        let a: &Agent = &crowd.agents()[i];
        let k = self.constants(crowd, i);
        let profile = &crowd.profiles()[a.profile as usize];
        let u = (time - a.start) / a.duration;
        let (legs, tau, forward, moving) = match a.loop_mode {
            LoopMode::Once => (0.0, u.clamp(0.0, 1.0), true, u > 0.0 && u < 1.0),
            LoopMode::Loop => (u.floor(), u - u.floor(), true, true),
            LoopMode::PingPong => {
                let n = u.floor();
                let f = u - n;
                let even = n.rem_euclid(2.0) == 0.0;
                (n, if even { f } else { 1.0 - f }, even, true)
            }
        };
        let s = profile.sigma(tau);
        let within = if forward { s } else { 1.0 - s };
        let cycles = (legs * k.cycles_per_leg).rem_euclid(1.0) + within * k.cycles_per_leg;
        let speed = if moving {
            profile.sigma_dot(tau) * k.mean_speed
        } else {
            0.0
        };
        let weight = self
            .of_agent
            .get(i)
            .copied()
            .flatten()
            .and_then(|c| self.characters[c as usize].blend.as_ref())
            .map_or(0.0, |b| b.weight(speed));
        Gait {
            phase: cycles.rem_euclid(1.0),
            speed,
            weight,
        }
    }

    /// The f32 mirror of the GPU's gait (WGSL `agent_gait`) of a packed
    /// agent from [`CrowdCharacters::gpu_agents`]: `(phase, rate)`, the
    /// rate in cycles per second (the speed over the stride). The phase's
    /// accuracy: about `6e-8` of the cycles walked on the leg (the profile's
    /// and τ's f32 rounding; measured within 3.3e-6 cycles of the f64
    /// gait) and exact whole legs below 2^16 legs. ([`Crowd::rephase`]
    /// moves a character's phase where its periods' cycles are not whole.)
    pub fn gait_f32(crowd: &Crowd, a: &PackedAgent, frame: &PackedFrame) -> (f32, f32) {
        let inp = crowd.sample_inputs();
        let (tau, sign, legs) = crate::cpu::sample::agent_leg(a, frame);
        let (s, ds) = crate::cpu::sample::sigma(&inp.profiles[a.profile as usize], inp.points, tau);
        let within = if sign < 0.0 { 1.0 - s } else { s };
        let (c_hi, c_lo) = (f32::from_bits(a.attr_first), f32::from_bits(a.attr_mask));
        let k = legs * c_hi;
        let w = (k - k.floor()) + (legs * c_lo + within * c_lo) + within * c_hi;
        let mut rate = ds * (c_hi + c_lo) * a.inv_duration;
        if a.loop_mode == LOOP_ONCE && (tau <= 0.0 || tau >= 1.0) {
            rate = 0.0;
        }
        (w - w.floor(), rate)
    }

    /// Agent `i`'s `(phase, speed, weight)` from a phase and rate of
    /// [`CrowdCharacters::gait_f32`] (or the GPU's frame): the speed the
    /// rate times its stride, the weight from that speed (in f32, as the
    /// GPU's palette pass forms them).
    pub fn gait_of_rate(&self, crowd: &Crowd, i: usize, phase: f32, rate: f32) -> [f32; 3] {
        let Some(c) = self.of_agent.get(i).copied().flatten() else {
            return [0.0; 3];
        };
        let speed = rate * self.constants(crowd, i).stride as f32;
        let weight = self.characters[c as usize].blend.as_ref().map_or(0.0, |b| {
            ((speed - b.from_speed as f32) / (b.to_speed as f32 - b.from_speed as f32))
                .clamp(0.0, 1.0)
        });
        [phase, speed, weight]
    }

    /// Every agent's `(phase, speed, weight)` at `time` by the f32 mirror
    /// ([`CrowdCharacters::gait_f32`], [`CrowdCharacters::gait_of_rate`];
    /// zero without a character).
    ///
    /// Errors: those of [`crate::crowd::check_frame_time`] and of
    /// [`Crowd::gpu_agents`].
    pub fn gaits_f32(&self, crowd: &Crowd, time: f64) -> Result<Vec<[f32; 3]>> {
        super::check_frame_time(time)?;
        let frame = crowd.frame(time);
        Ok(self
            .gpu_agents(crowd)?
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let (phase, rate) = Self::gait_f32(crowd, a, &frame);
                self.gait_of_rate(crowd, i, phase, rate)
            })
            .collect())
    }

    /// The world up of agent `i`'s character: the crowd's on a 3-D path,
    /// +Z on a 2-D path.
    pub fn world_up(crowd: &Crowd, i: usize) -> DVec3 {
        let a = &crowd.agents()[i];
        if crowd.paths()[a.path as usize].dim() == 2 {
            DVec3::Z
        } else {
            crowd.up()
        }
    }

    /// The f64 reference palettes at `time`: per character, its agents'
    /// skinning matrices (agent after agent in [`CrowdCharacters::agents_of`]
    /// order, joint after joint), each agent at its
    /// [`Crowd::reference`] position and heading with its
    /// [`CrowdCharacters::gait_f64`]. Also each agent's gait (per agent,
    /// `None` without a character).
    ///
    /// Errors: those of the poses.
    #[allow(clippy::type_complexity)]
    pub fn palettes_f64(
        &self,
        crowd: &Crowd,
        time: f64,
    ) -> Result<(Vec<Vec<[f64; 12]>>, Vec<Option<Gait>>)> {
        let mut gaits = vec![None; self.of_agent.len()];
        let mut out = vec![];
        for (c, agents) in self.agents_of().iter().enumerate() {
            let ch = &self.characters[c];
            let mut pal = Vec::with_capacity(agents.len() * ch.skeleton.joints.len());
            for &i in agents {
                let i = i as usize;
                let g = self.gait_f64(crowd, i, time);
                let (p, h) = crowd.reference(i, time, None);
                pal.extend(ch.palette_f64(&g, xyz(p), xyz(h), Self::world_up(crowd, i))?);
                gaits[i] = Some(g);
            }
            out.push(pal);
        }
        Ok((out, gaits))
    }

    /// The f32 mirror of the GPU's frame of characters at `time`: the
    /// positions and headings of [`Crowd::eval_cpu`], each agent's gait by
    /// [`CrowdCharacters::gait_f32`], its pose by
    /// [`PackedSkeleton::joint_matrices`] and its placement in f32. Laid
    /// out as [`CrowdCharacters::palettes_f64`]; the gaits as `(phase,
    /// speed, weight)` per agent (zero without a character).
    ///
    /// Errors: those of [`Crowd::eval_cpu`] and of the poses.
    #[allow(clippy::type_complexity)]
    pub fn palettes_f32(
        &self,
        crowd: &Crowd,
        time: f64,
        threads: Threads,
    ) -> Result<(Vec<Vec<[f32; 12]>>, Vec<[f32; 3]>)> {
        let samples = crowd.eval_cpu_threads(time, threads)?;
        let frame = crowd.frame(time);
        let agents = self.gpu_agents(crowd)?;
        let mut gaits = vec![[0.0f32; 3]; agents.len()];
        let mut out = vec![];
        for (c, list) in self.agents_of().iter().enumerate() {
            let ch = &self.characters[c];
            let mut poses = Vec::with_capacity(list.len());
            let mut places = Vec::with_capacity(list.len());
            for &i in list {
                let i = i as usize;
                let (phase, rate) = Self::gait_f32(crowd, &agents[i], &frame);
                gaits[i] = self.gait_of_rate(crowd, i, phase, rate);
                let weight = gaits[i][2];
                let (pose, back) = ch.pose_f32(phase, weight);
                poses.push(pose);
                let p = samples.values[i];
                let h = samples.derivs[i];
                places.push(ch.placement_f32(
                    Vec3::new(p[0], p[1], p[2]),
                    Vec3::new(h[0], h[1], h[2]),
                    Self::world_up(crowd, i).as_vec3(),
                    back,
                ));
            }
            let skin = ch.packed.joint_matrices(&poses, Space::Skin, threads)?;
            let j = ch.skeleton.joints.len();
            let mut pal = Vec::with_capacity(skin.len());
            for (k, m) in skin.iter().enumerate() {
                let a = places[k / j.max(1)];
                pal.push(times_rows(&a, m));
            }
            out.push(pal);
        }
        Ok((out, gaits))
    }
}

fn xyz(v: DVec4) -> DVec3 {
    v.truncate()
}

/// `a` (as three rows) times `b` (three rows), both affine: three rows.
fn times_rows(a: &[f32; 12], b: &[f32; 12]) -> [f32; 12] {
    let mut out = [0.0f32; 12];
    for r in 0..3 {
        for c in 0..4 {
            let mut x = a[4 * r] * b[c] + a[4 * r + 1] * b[4 + c] + a[4 * r + 2] * b[8 + c];
            if c == 3 {
                x += a[4 * r + 3];
            }
            out[4 * r + c] = x;
        }
    }
    out
}

impl Character {
    /// [`Character::pose`] from an f32 phase and weight, as the GPU forms
    /// it (clip times `start + phase · length` in f32).
    fn pose_f32(&self, phase: f32, weight: f32) -> (Pose, f32) {
        self.pose_with(
            |c| (c.range.0 as f32 + phase * (c.range.1 - c.range.0) as f32) as f64,
            |c| c.root_start as f32 + c.root_advance as f32 * phase,
            weight,
        )
    }

    /// [`Character::placement`] in f32, as the GPU forms it: three rows.
    fn placement_f32(&self, position: Vec3, heading: Vec3, world_up: Vec3, back: f32) -> [f32; 12] {
        let (r, t) = placement_rows(
            position,
            heading,
            world_up,
            self.forward.as_vec3(),
            self.up.as_vec3(),
            self.scale as f32,
            back,
        );
        let mut out = [0.0; 12];
        for i in 0..3 {
            out[4 * i..4 * i + 3].copy_from_slice(&r[i].to_array());
            out[4 * i + 3] = t[i];
        }
        out
    }

    /// The matrix [`Character::placement`] in f32 as a [`Mat4`].
    pub fn placement_mat4(&self, position: Vec3, heading: Vec3, world_up: Vec3, back: f32) -> Mat4 {
        let r = self.placement_f32(position, heading, world_up, back);
        Mat4::from_cols_array(&[
            r[0], r[4], r[8], 0.0, r[1], r[5], r[9], 0.0, r[2], r[6], r[10], 0.0, r[3], r[7],
            r[11], 1.0,
        ])
    }
}

/// The placement's rows (rotation times scale) and translation in f32: the
/// operations of WGSL `placement` in `shaders/skeleton.wgsl`.
fn placement_rows(
    p: Vec3,
    heading: Vec3,
    u: Vec3,
    f: Vec3,
    uc: Vec3,
    scale: f32,
    back: f32,
) -> ([Vec3; 3], [f32; 3]) {
    let mut h = heading - u * heading.dot(u);
    let l = h.length();
    if l > 0.0 {
        h /= l;
    } else {
        let a = least_aligned(u.as_dvec3()).as_vec3();
        h = (a - u * a.dot(u)).normalize();
    }
    let sw = u.cross(h);
    let sc = uc.cross(f);
    // row i of R·S: (h_i f + u_i uc + sw_i sc) · scale
    let r = [0, 1, 2].map(|i| (f * h[i] + uc * u[i] + sc * sw[i]) * scale);
    // translation: p − R S (back f)
    let t = [0, 1, 2].map(|i| p[i] - back * r[i].dot(f));
    (r, t)
}
