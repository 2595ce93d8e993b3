//! A crowd's characters: which agent plays which, each agent's gait, and
//! the palettes of a frame by the f64 reference and the f32 mirror of the
//! GPU (one thread or all).

use super::{Character, Gait, least_aligned};
use crate::cpu::fast::Threads;
use crate::crowd::{Agent, Crowd, LoopMode};
use crate::error::Result;
use crate::packed::layout::{LOOP_ONCE, PackedAgent, PackedFrame, split_short};
use crate::skeleton::{Pose, Space};
use glam::{DVec3, DVec4, Mat4, Vec3};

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
        crate::crowd::check_frame_time(time)?;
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
    /// [`crate::skeleton::PackedSkeleton::joint_matrices`] and its placement in f32. Laid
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
