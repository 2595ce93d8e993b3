//! Crowds and particles: many agents, each moving along its own path with
//! its own start, duration, velocity profile and loop mode, evaluated
//! together at a frame time on the GPU or the CPU.

pub mod characters;
pub mod file;
mod frames;
pub mod lane;
mod particles;

pub use file::{Attribute, CrowdFile, Source};
pub use frames::{Frame, Frames};
pub use particles::Particles;

use crate::arclen::{self, ArcTable, AutoChoice, Path, TableSize};
use crate::cpu::fast::Threads;
use crate::cpu::lanes::crowd_agents;
use crate::cpu::sample::SampleInputs;
use crate::error::{Error, Result, try_vec, zeroed};
use crate::packed::batch::{Batch, Samples};
use crate::packed::layout::{
    LOOP_ONCE, LOOP_PING_PONG, LOOP_REPEAT, MAX_TIME, PackedAgent, PackedFrame, PackedGrid,
    PackedProfile, SIDE_NONE, SIDE_PLANE, SIDE_UP, split, split_short,
};
use crate::packed::pack_profiles;
use crate::track::Track;
use crate::velocity::Profile;
use glam::{DVec3, DVec4};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// What an agent does after its duration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopMode {
    /// Play once and stay at the end (before the start: stay at the start).
    #[default]
    Once,
    /// Start over from the beginning.
    Loop,
    /// Walk back, then forth again.
    PingPong,
}

impl LoopMode {
    fn gpu(self) -> u32 {
        match self {
            Self::Once => LOOP_ONCE,
            Self::Loop => LOOP_REPEAT,
            Self::PingPong => LOOP_PING_PONG,
        }
    }
}

/// One agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agent {
    /// Index of its path in the crowd's paths.
    pub path: u32,
    /// Index of its velocity profile.
    pub profile: u32,
    /// When it sets off.
    pub start: f64,
    /// How long one pass along the whole path takes (> 0).
    pub duration: f64,
    /// What it does after that.
    pub loop_mode: LoopMode,
    /// How far it walks to the left of its path (length units; negative:
    /// to the right): along the path tangent's left normal `(−h.y, h.x)` on
    /// a 2-D path, along `up × h` (normalised, the crowd's [`Crowd::up`])
    /// on a 3-D path, not at all where the tangent is zero or along `up`;
    /// narrowed where the lane would fold ([`Crowd::lane_narrowest`]). The
    /// heading is the lane's own tangent (the path's where the lane has
    /// none). The lane belongs to the path: on a ping-pong return leg the
    /// heading turns round and the agent walks back along the same lane.
    /// 0 on 1-D and 4-D paths.
    pub offset: f64,
}

impl Default for Agent {
    /// Path 0, profile 0, starting at 0, one unit of time, once, no offset.
    fn default() -> Self {
        Self {
            path: 0,
            profile: 0,
            start: 0.0,
            duration: 1.0,
            loop_mode: LoopMode::Once,
            offset: 0.0,
        }
    }
}

/// A crowd: paths (any piecewise track of 1 to 4 components), profiles and
/// agents, with the packed form and the f32 arc-length tables built once.
///
/// ```
/// use inbetween::crowd::{Agent, Crowd, LoopMode};
/// use inbetween::{Interpolation, Profile, Track};
/// use glam::DVec2;
/// let lane = Track::from_pairs("lane", &[(0.0, DVec2::ZERO), (1.0, DVec2::new(3.0, 4.0))], Interpolation::Linear)?;
/// let agents = (0..100)
///     .map(|i| Agent { path: 0, profile: 0, start: -0.01 * i as f64, duration: 2.0, loop_mode: LoopMode::Once, offset: 0.0 })
///     .collect();
/// let crowd = Crowd::new(vec![lane], vec![Profile::Constant], agents)?;
/// let frame = crowd.eval_cpu(1.0)?;           // or Gpu::crowd on the uploaded crowd
/// assert!((frame.values[0][0] - 1.5).abs() < 1e-5); // halfway along 5 units
/// assert!(crowd.eval_cpu(f64::NAN).is_err());
/// # Ok::<(), inbetween::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Crowd {
    paths: Vec<Track>,
    profiles: Vec<Profile>,
    agents: Vec<Agent>,
    table: TableSize,
    intervals: Vec<usize>,
    choices: Vec<AutoChoice>,
    newton: u32,
    batch: Batch,
    grids: Vec<PackedGrid>,
    tables: Vec<f32>,
    turns: Vec<[[f32; 4]; 2]>,
    lanes: Vec<Option<lane::LaneNodes>>,
    lane_fix: LaneFix,
    lengths: Vec<f64>,
    packed_profiles: (Vec<PackedProfile>, Vec<[f32; 2]>),
    up: DVec3,
}

/// The narrowed lanes' own lengths where their side narrows
/// ([`Crowd::lane_corrections`]).
#[derive(Debug, Clone, Default)]
struct LaneFix {
    /// Each path's offsets' corrections, path after path.
    values: Vec<f32>,
    /// Where each path's start in `values` (and the end).
    path_start: Vec<usize>,
    /// Each agent's first correction and its last (f64; 0 for an agent
    /// whose lane does not narrow; empty where no lane narrows).
    agent: Vec<(u32, f64)>,
}

impl Crowd {
    /// Arc-length table intervals per path by default: with one Newton
    /// step agents are within 1e-6 of the path's length of the exact
    /// constant-speed position in f32 (tested: 4.6e-7) even on paths that
    /// slow to 1% of their mean speed inside an interval (64 intervals:
    /// 1.8e-4 there; see docs/velocity.md). 1 KiB of table per path. A
    /// path with a sharp turn inside one interval can need more (about 5%
    /// of random Catmull-Rom paths with keys in ±3 measured above 1e-6):
    /// [`TableSize::Auto`] sizes each path's table to the error.
    pub const DEFAULT_TABLE: usize = 256;
    /// Newton steps per sample by default.
    pub const DEFAULT_NEWTON: u32 = 1;

    /// The shortest duration an agent may have: below it the f32 phase
    /// `(time − start) / duration` of the GPU and the mirror loses every
    /// digit (and at 1e-39 its reciprocal is infinite).
    pub const MIN_DURATION: f64 = 1e-6;

    /// Validates and packs. Errors: [`Error::BadAgent`] (path or profile
    /// index out of range, a start that is not finite or past
    /// [`MAX_TIME`], a duration outside [`Crowd::MIN_DURATION`] ..=
    /// [`MAX_TIME`], an offset past f32 or on a path of 1 or 4
    /// components), [`Error::BadProfile`], and those of [`Batch::push`].
    /// The up vector is +Y ([`Crowd::with_up`]).
    pub fn new(paths: Vec<Track>, profiles: Vec<Profile>, agents: Vec<Agent>) -> Result<Self> {
        Self::with_options(
            paths,
            profiles,
            agents,
            Self::DEFAULT_TABLE,
            Self::DEFAULT_NEWTON,
        )
    }

    /// As [`Crowd::new`] with `table_size` intervals per arc-length table
    /// (1 to `u32::MAX − 1`; a grid holds at most
    /// [`crate::packed::batch::MAX_GRID_SAMPLES`] entries) and `newton`
    /// Newton steps per sample (0 to 255).
    ///
    /// Errors: those of [`Crowd::new`], and [`Error::Usage`] for a table
    /// size or a number of Newton steps outside those ranges (never
    /// clamped into them), [`Error::TooManySamples`] past the grid's.
    pub fn with_options(
        paths: Vec<Track>,
        profiles: Vec<Profile>,
        agents: Vec<Agent>,
        table_size: usize,
        newton: u32,
    ) -> Result<Self> {
        Self::with_table(
            paths,
            profiles,
            agents,
            TableSize::Fixed(table_size),
            newton,
        )
    }

    /// As [`Crowd::with_options`] with the table's size fixed or, with
    /// [`TableSize::Auto`], chosen per path ([`arclen::auto_intervals`]
    /// with this `newton`, on all of rayon's threads): the choices are in
    /// [`Crowd::auto_choices`].
    ///
    /// Errors: those of [`Crowd::with_options`], and those of
    /// [`arclen::auto_intervals`] for its rule (a cap past the grid's
    /// entries is [`Error::Usage`]).
    pub fn with_table(
        paths: Vec<Track>,
        profiles: Vec<Profile>,
        agents: Vec<Agent>,
        table: TableSize,
        newton: u32,
    ) -> Result<Self> {
        let biggest = match table {
            TableSize::Fixed(k) => k,
            TableSize::Auto(rule) => rule.cap,
        };
        if !(1..u32::MAX as usize).contains(&biggest) {
            return Err(Error::Usage(format!(
                "table size {biggest}: expected 1 to {} intervals",
                u32::MAX - 1
            )));
        }
        if newton > 255 {
            return Err(Error::Usage(format!(
                "{newton} Newton steps: expected 0 to 255"
            )));
        }
        check_agents(&paths, &profiles, &agents)?;
        let packed_profiles = pack_profiles(&profiles)?;
        let batch = Batch::from_tracks(&paths)?;
        let (intervals, choices) = match table {
            TableSize::Fixed(k) => (vec![k; paths.len()], vec![]),
            TableSize::Auto(rule) => {
                let choices = paths
                    .par_iter()
                    .map(|p| arclen::auto_intervals(p, newton as usize, rule))
                    .collect::<Result<Vec<_>>>()?;
                (choices.iter().map(|c| c.intervals).collect(), choices)
            }
        };
        let entries: Vec<usize> = intervals.iter().map(|k| k + 1).collect();
        let grids = batch.grids_sized(&entries)?;
        let tables = crate::cpu::arclen::tables_on(&batch, &grids, Threads::All)?;
        Self {
            paths,
            profiles,
            agents,
            table,
            intervals,
            choices,
            newton,
            batch,
            grids,
            tables,
            turns: vec![],
            lanes: vec![],
            lane_fix: LaneFix::default(),
            lengths: vec![],
            packed_profiles,
            up: DVec3::Y,
        }
        .with_lanes()
    }

    /// The lanes of the agents with offsets ([`lane`]): on each path with
    /// offset agents, each side's turning, its rate and narrowing at the
    /// table's grid times ([`lane::lane_nodes`] for the widest offset on
    /// that side), for the lane lengths `S − d Θ` the f32 engines invert;
    /// and each path's length.
    ///
    /// Errors: [`Error::HostMemory`].
    fn with_lanes(mut self) -> Result<Self> {
        let widest = self.widest_offsets();
        let entries: usize = self.grids.iter().map(|g| g.samples as usize).sum();
        let mut turns = try_vec(entries, "lane turning tables")?;
        let mut lanes = Vec::with_capacity(self.paths.len());
        for (j, path) in self.paths.iter().enumerate() {
            let n = self.grids[j].samples as usize;
            let axis = lane::turn_axis(path.dim(), self.up).filter(|_| widest[j] != (0.0, 0.0));
            let Some(axis) = axis else {
                turns.extend(std::iter::repeat_n([[0.0, 0.0, 1.0, 0.0]; 2], n));
                lanes.push(None);
                continue;
            };
            let t: Vec<f64> = (0..n).map(|i| self.batch.grid_time(j, i, n)).collect();
            let nodes = lane::lane_nodes(path, &t, axis, widest[j]);
            let at = |s: &lane::SideNodes, i: usize| {
                [
                    s.theta[i] as f32,
                    s.kappa[i] as f32,
                    s.scale[i] as f32,
                    s.slot[i] as f32,
                ]
            };
            turns.extend((0..n).map(|i| [at(&nodes.left, i), at(&nodes.right, i)]));
            lanes.push(Some(nodes));
        }
        self.lengths = self.paths.iter().map(|p| arclen::length(p, 1e-9)).collect();
        self.turns = turns;
        self.lanes = lanes;
        self.with_lane_lengths()
    }

    /// The narrowed lanes' own lengths ([`lane::lane_lengths`]) for each
    /// offset of the agents on a side of a path that narrows (one set per
    /// path and offset, path after path, on all threads), and where each
    /// agent's are.
    ///
    /// Errors: [`Error::HostMemory`].
    fn with_lane_lengths(mut self) -> Result<Self> {
        use rayon::prelude::*;
        let narrows = |a: &Agent| {
            self.lanes[a.path as usize]
                .as_ref()
                .is_some_and(|n| a.offset != 0.0 && n.side(a.offset).narrows())
        };
        let count = self.agents.iter().filter(|a| narrows(a)).count();
        let mut wanted: Vec<(u32, u64)> = try_vec(count, "narrowed lanes")?;
        wanted.extend(
            self.agents
                .iter()
                .filter(|a| narrows(a))
                .map(|a| (a.path, a.offset.to_bits())),
        );
        wanted.sort_unstable();
        wanted.dedup();
        let up = self.up;
        let sets: Vec<Vec<f64>> = wanted
            .par_iter()
            .map(|&(j, d)| {
                let path = &self.paths[j as usize];
                let (d, nodes) = (f64::from_bits(d), self.lanes[j as usize].as_ref());
                match (nodes, lane::turn_axis(path.dim(), up)) {
                    (Some(nodes), Some(axis)) => lane::lane_lengths(path, nodes, axis, d),
                    _ => vec![],
                }
            })
            .collect();
        let mut fix = LaneFix {
            values: vec![],
            path_start: vec![0; self.paths.len() + 1],
            agent: vec![],
        };
        if wanted.is_empty() {
            self.lane_fix = fix;
            return Ok(self);
        }
        fix.agent = try_vec(self.agents.len(), "narrowed lanes (per agent)")?;
        fix.agent.resize(self.agents.len(), (0, 0.0));
        let mut at = std::collections::HashMap::new();
        for (&(j, d), set) in wanted.iter().zip(&sets) {
            at.insert(
                (j, d),
                (fix.values.len() as u32, set.last().copied().unwrap_or(0.0)),
            );
            fix.values.extend(set.iter().map(|&x| x as f32));
            fix.path_start[j as usize + 1] = fix.values.len();
        }
        for j in 1..fix.path_start.len() {
            fix.path_start[j] = fix.path_start[j].max(fix.path_start[j - 1]);
        }
        for (a, slot) in self.agents.iter().zip(&mut fix.agent) {
            if let Some(&v) = at.get(&(a.path, a.offset.to_bits())) {
                *slot = v;
            }
        }
        self.lane_fix = fix;
        Ok(self)
    }

    /// The length of agent `i`'s lane, which its duration walks: the
    /// path's `L`, less `d Θ` at its end on a lane of offset `d`, plus
    /// where it narrows the lane's own length there less `S − d Θ`
    /// ([`lane::lane_lengths`]).
    pub fn lane_length(&self, i: usize) -> f64 {
        let a = &self.agents[i];
        let j = a.path as usize;
        match &self.lanes[j] {
            Some(nodes) if a.offset != 0.0 => {
                let fix = self.lane_fix.agent.get(i).map_or(0.0, |f| f.1);
                nodes.lane_length(self.lengths[j], a.offset, fix)
            }
            _ => self.lengths[j],
        }
    }

    /// The narrowed lanes' own length corrections, in f32, path after path
    /// ([`lane::lane_lengths`] of each path's offsets on sides that narrow),
    /// and where each path's start (one more than the paths: the end).
    /// Agent `i`'s are from [`PackedAgent::lane_base`].
    pub fn lane_corrections(&self) -> (&[f32], &[usize]) {
        (&self.lane_fix.values, &self.lane_fix.path_start)
    }

    /// The narrowest agent `i`'s lane gets (its offset times the least
    /// narrowing on its side of the path: the offset itself on a lane that
    /// is never narrowed).
    pub fn lane_narrowest(&self, i: usize) -> f64 {
        let a = &self.agents[i];
        match &self.lanes[a.path as usize] {
            Some(nodes) if a.offset != 0.0 => {
                let least = nodes
                    .side(a.offset)
                    .scale
                    .iter()
                    .copied()
                    .fold(1.0f64, f64::min);
                a.offset * least
            }
            _ => a.offset,
        }
    }

    /// Each path's lanes at its grid times (`None` on a path without
    /// offset agents).
    pub fn lanes(&self) -> &[Option<lane::LaneNodes>] {
        &self.lanes
    }

    /// Each table entry's lanes: `[Θ, λ κ, λ, slot]` ([`lane::SideNodes`];
    /// the slot as an f32 count) for the left side, then
    /// the right, laid out as [`Crowd::tables`] (no turning and no
    /// narrowing on paths without offset agents).
    pub fn turns(&self) -> &[[[f32; 4]; 2]] {
        &self.turns
    }

    /// The same crowd (paths, profiles, tables, up vector) with other
    /// agents: a part of a crowd to evaluate on its own, without building
    /// or choosing its tables again.
    ///
    /// Errors: those of [`Crowd::new`] for the agents.
    pub fn with_agents(&self, agents: Vec<Agent>) -> Result<Self> {
        check_agents(&self.paths, &self.profiles, &agents)?;
        // the lanes stay the crowd's while no new offset is wider than its
        // widest on that side (a part of the crowd walks where the whole
        // does); else they are made for these agents
        let widest = self.widest_offsets();
        let fits = agents.iter().all(|a| {
            let (left, right) = widest[a.path as usize];
            a.offset == 0.0
                || (a.offset > 0.0 && a.offset <= left)
                || (a.offset < 0.0 && -a.offset <= right)
        });
        let c = Self {
            agents,
            ..self.clone()
        };
        if fits {
            c.with_lane_lengths()
        } else {
            c.with_lanes()
        }
    }

    /// The crowd with `up` (normalised) as the up vector of 3-D offsets
    /// ([`Agent::offset`]); +Y by default.
    /// Errors: [`Error::BadAgent`] for an up vector that is zero or not
    /// finite.
    pub fn with_up(mut self, up: DVec3) -> Result<Self> {
        let n = up.normalize_or_zero();
        if n == DVec3::ZERO || !n.is_finite() || !n.as_vec3().is_finite() {
            return Err(Error::BadAgent {
                agent: 0,
                why: format!("up vector {up} is not a finite, non-zero vector"),
            });
        }
        if n == self.up {
            return Ok(self); // (the lanes are made about this up already)
        }
        self.up = n;
        self.with_lanes()
    }

    /// Each path's widest offset to its left and to its right among the
    /// agents (0 where none).
    fn widest_offsets(&self) -> Vec<(f64, f64)> {
        let mut widest = vec![(0.0f64, 0.0f64); self.paths.len()];
        for a in &self.agents {
            let w = &mut widest[a.path as usize];
            if a.offset > 0.0 {
                w.0 = w.0.max(a.offset);
            } else if a.offset < 0.0 {
                w.1 = w.1.max(-a.offset);
            }
        }
        widest
    }

    /// The up vector of 3-D offsets (unit).
    pub fn up(&self) -> DVec3 {
        self.up
    }

    /// The frame uniform at `time`: the time and the up vector.
    pub(crate) fn frame(&self, time: f64) -> PackedFrame {
        PackedFrame::new(time, self.up.as_vec3().extend(0.0).to_array())
    }

    /// The duration that makes an agent on `path` itself (no offset) move
    /// at `speed` (length units per unit time) under the constant profile:
    /// length / speed. An agent with an offset walks its lane: its
    /// duration is [`Crowd::lane_length`] over the speed.
    /// A zero-length path gets [`Crowd::MIN_DURATION`] (crowd files apply
    /// the same rule, measuring each path once).
    /// Errors: [`Error::BadAgent`] for a path out of range, a speed not > 0,
    /// and a duration that would be shorter than [`Crowd::MIN_DURATION`]
    /// (never rounded up to it).
    pub fn duration_for_speed(paths: &[Track], path: usize, speed: f64) -> Result<f64> {
        let t = paths.get(path).ok_or_else(|| Error::BadAgent {
            agent: 0,
            why: format!("path {path} of {}", paths.len()),
        })?;
        if !(speed.is_finite() && speed > 0.0) {
            return Err(Error::BadAgent {
                agent: 0,
                why: format!("speed {speed} is not a positive number"),
            });
        }
        Self::duration_of(arclen::length(t, 1e-9), speed)
            .map_err(|why| Error::BadAgent { agent: 0, why })
    }

    /// `length / speed`, or why not: shorter than [`Crowd::MIN_DURATION`]
    /// (a zero length gets that: the agent stays at its point).
    pub(crate) fn duration_of(length: f64, speed: f64) -> std::result::Result<f64, String> {
        if length == 0.0 {
            return Ok(Self::MIN_DURATION);
        }
        let d = length / speed;
        if d.is_nan() || d < Self::MIN_DURATION {
            return Err(format!(
                "speed {speed} over a length of {length} takes {d:e} s, shorter than the shortest duration {:e} s",
                Self::MIN_DURATION
            ));
        }
        Ok(d)
    }

    /// The paths.
    pub fn paths(&self) -> &[Track] {
        &self.paths
    }
    /// The profiles.
    pub fn profiles(&self) -> &[Profile] {
        &self.profiles
    }
    /// The agents.
    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }
    /// How the table sizes were set.
    pub fn table(&self) -> TableSize {
        self.table
    }
    /// Table intervals of each path (with [`TableSize::Fixed`], all the
    /// same).
    pub fn table_intervals(&self) -> &[usize] {
        &self.intervals
    }
    /// With [`TableSize::Auto`], what was chosen for each path and the
    /// error measured with it; empty with [`TableSize::Fixed`].
    pub fn auto_choices(&self) -> &[AutoChoice] {
        &self.choices
    }
    /// Each path's grid and the start of its table in [`Crowd::tables`].
    pub fn grids(&self) -> &[PackedGrid] {
        &self.grids
    }
    /// The f32 arc-length tables, path after path
    /// ([`crate::cpu::arclen::tables_on`] on [`Crowd::grids`]).
    pub fn tables(&self) -> &[f32] {
        &self.tables
    }
    /// Newton steps per sample.
    pub fn newton(&self) -> u32 {
        self.newton
    }
    /// The packed paths.
    pub fn batch(&self) -> &Batch {
        &self.batch
    }

    /// The agents in GPU form (track indices as in the batch).
    ///
    /// Errors: [`Error::HostMemory`] where they do not fit (56 bytes an
    /// agent): never an abort.
    pub fn gpu_agents(&self) -> Result<Vec<PackedAgent>> {
        let mut out = try_vec(self.agents.len(), "crowd agents (packed)")?;
        out.extend(self.agents.iter().enumerate().map(|(slot, a)| {
            let (start_hi, start_lo) = split(a.start);
            let (duration_hi, duration_lo) = split_short(a.duration);
            let dim = self.paths[a.path as usize].dim();
            PackedAgent {
                track: a.path,
                profile: a.profile,
                loop_mode: a.loop_mode.gpu(),
                side: match dim {
                    _ if a.offset == 0.0 => SIDE_NONE,
                    2 => SIDE_PLANE,
                    3 => SIDE_UP,
                    _ => SIDE_NONE,
                },
                start_hi,
                start_lo,
                inv_duration: (1.0 / a.duration) as f32,
                duration_hi,
                duration_lo,
                offset: a.offset as f32,
                slot: slot as u32,
                attr_first: 0,
                attr_mask: 0,
                lane_base: self.lane_fix.agent.get(slot).map_or(0, |f| f.0),
            }
        }));
        Ok(out)
    }

    /// Moves every looping agent's start by whole periods (an even number
    /// for ping-pong) to just before `time`. Nothing an agent does changes,
    /// but the f32 paths (GPU and CPU), which subtract the start from the
    /// frame time in single precision, keep their full phase precision near
    /// `time`: call it now and then in a long-running simulation (then
    /// [`crate::gpu::Gpu::update_agents`]). Without it, at 10⁴ s the phase
    /// error is about 1e-5 of a period where the device keeps IEEE addition
    /// and up to 1e-3 where its compiler simplifies float expressions (Mesa).
    /// A character's clip phase ([`characters`]) counts the legs walked
    /// since the start: moving the start moves the phase by those legs'
    /// cycles where they are not whole, so crowds of characters are not
    /// rephased.
    pub fn rephase(&mut self, time: f64) {
        for a in &mut self.agents {
            let period = match a.loop_mode {
                LoopMode::Once => continue,
                LoopMode::Loop => a.duration,
                LoopMode::PingPong => 2.0 * a.duration,
            };
            let k = ((time - a.start) / period).floor();
            if k.is_finite() {
                a.start += k * period;
            }
        }
    }

    /// τ and the direction sign of agent `a` at `time`, in f64.
    pub fn tau(a: &Agent, time: f64) -> (f64, f64) {
        let u = (time - a.start) / a.duration;
        match a.loop_mode {
            LoopMode::Once => (u.clamp(0.0, 1.0), 1.0),
            LoopMode::Loop => (u - u.floor(), 1.0),
            LoopMode::PingPong => {
                let x = (u / 2.0 - (u / 2.0).floor()) * 2.0;
                if x <= 1.0 { (x, 1.0) } else { (2.0 - x, -1.0) }
            }
        }
    }

    /// The f64 reference for agent `i` at `time`: position and heading (unit
    /// tangent in the direction of travel) at the exact constant-speed (or
    /// eased) point, `T(s)` by adaptive quadrature and safeguarded root
    /// finding to `10⁻¹²` of the path's length ([`ArcTable::exact`] and
    /// [`ArcTable::t_of_s_exact`]): no table of the crowd's size and none
    /// of its Newton steps, so the f32 paths are checked against the truth.
    /// An agent with an offset `d` walks its lane, `p + d λ n`
    /// ([`lane::LaneCurve`], `λ` its side's narrowing, [`Crowd::lanes`]):
    /// `T(s)` on the lane's own length, by quadrature of `|q'|` (no
    /// turning table: the engines' `S − d Θ` and narrowed lanes' lengths
    /// are checked against it); its heading is the lane's own tangent.
    /// `table` may pass the path's [`ArcTable::exact`] to save building it
    /// for agents without an offset (any other table of true lengths gives
    /// the same answer to within its accuracy).
    pub fn reference(&self, i: usize, time: f64, table: Option<&ArcTable>) -> (DVec4, DVec4) {
        let a = &self.agents[i];
        let path = &self.paths[a.path as usize];
        let (tau, sign) = Self::tau(a, time);
        let s = self.profiles[a.profile as usize].sigma(tau);
        let d = a.offset;
        let axis = lane::turn_axis(path.dim(), self.up).filter(|_| d != 0.0);
        let (p, v) = if let Some(axis) = axis {
            // the lane itself: its own length by quadrature of |p' + d n'|
            let lane = lane::LaneCurve {
                track: path,
                d,
                axis,
                // (a lane that never narrows is the plain offset curve)
                nodes: self.lanes[a.path as usize]
                    .as_ref()
                    .filter(|n| n.side(d).scale.iter().any(|&x| x != 1.0)),
            };
            let table = ArcTable::exact(&lane);
            let t = table.t_of_s_exact(&lane, s, 1e-12 * table.length());
            // (the lane's own tangent, the path's where it has none)
            let v = lane.velocity(t);
            (
                lane.point(t),
                if v == DVec4::ZERO {
                    path.velocity(t)
                } else {
                    v
                },
            )
        } else {
            let own;
            let table = match table {
                Some(t) => t,
                None => {
                    own = ArcTable::exact(path);
                    &own
                }
            };
            let t = table.t_of_s_exact(path, s, 1e-12 * table.length());
            (path.point(t), path.velocity(t))
        };
        let len = v.length();
        let h = if len > 0.0 { v / len } else { DVec4::ZERO } * sign;
        (p, h)
    }

    /// Every agent at `time` on the CPU (f32, the mirror of the GPU's
    /// `crowd` entry), on the calling thread: positions in `values`,
    /// headings in `derivs`.
    pub fn eval_cpu(&self, time: f64) -> Result<Samples> {
        self.eval_cpu_threads(time, Threads::One)
    }

    /// What the CPU mirror of the `crowd` stage reads.
    pub(crate) fn sample_inputs(&self) -> SampleInputs<'_> {
        SampleInputs {
            tracks: &self.batch.tracks,
            segments: &self.batch.segments,
            steps: &self.grids,
            tables: &self.tables,
            first: 0,
            turns: &self.turns,
            lane_lengths: &self.lane_fix.values,
            profiles: &self.packed_profiles.0,
            points: &self.packed_profiles.1,
            newton: self.newton,
        }
    }

    /// [`Crowd::eval_cpu`] on one thread or all of rayon's (same results).
    ///
    /// Errors: [`Error::NonFiniteQuery`] for a NaN or infinite `time`,
    /// [`Error::OutOfRange`] past [`MAX_TIME`] (the GPU's
    /// [`crate::gpu::Gpu::crowd`] answers the same), [`Error::HostMemory`].
    pub fn eval_cpu_threads(&self, time: f64, threads: Threads) -> Result<Samples> {
        check_frame_time(time)?;
        let inp = self.sample_inputs();
        let frame = self.frame(time);
        let agents = self.gpu_agents()?;
        let n = agents.len();
        let mut values: Vec<[f32; 4]> = try_vec(n, "crowd positions")?;
        let mut derivs: Vec<[f32; 4]> = try_vec(n, "crowd headings")?;
        // whole groups of eight agents per chunk, each chunk's outputs
        // zeroed and filled where it is computed
        const CHUNK: usize = 1024;
        type Out<'a> = &'a mut [MaybeUninit<[f32; 4]>];
        let work = |((a, v), d): ((&[PackedAgent], Out), Out)| {
            crowd_agents(&inp, a, &frame, zeroed(v), zeroed(d));
        };
        let (v, d) = (
            &mut values.spare_capacity_mut()[..n],
            &mut derivs.spare_capacity_mut()[..n],
        );
        match threads {
            Threads::One => agents
                .chunks(CHUNK)
                .zip(v.chunks_mut(CHUNK))
                .zip(d.chunks_mut(CHUNK))
                .for_each(work),
            Threads::All => agents
                .par_chunks(CHUNK)
                .zip(v.par_chunks_mut(CHUNK))
                .zip(d.par_chunks_mut(CHUNK))
                .for_each(work),
        }
        // SAFETY: both have capacity for `n` and their first `n` items were
        // all initialised above (the chunks cover `0 .. n`)
        unsafe {
            values.set_len(n);
            derivs.set_len(n);
        }
        Ok(Samples { values, derivs })
    }
}

/// [`Crowd::new`]'s checks of the agents against the paths and profiles.
fn check_agents(paths: &[Track], profiles: &[Profile], agents: &[Agent]) -> Result<()> {
    for (i, a) in agents.iter().enumerate() {
        let bad = |why: String| Err(Error::BadAgent { agent: i, why });
        if a.path as usize >= paths.len() {
            return bad(format!("path {} of {}", a.path, paths.len()));
        }
        if a.profile as usize >= profiles.len() {
            return bad(format!("profile {} of {}", a.profile, profiles.len()));
        }
        if !(a.start.is_finite() && a.start.abs() <= MAX_TIME) {
            return bad(format!(
                "start {} is not a number of magnitude at most {MAX_TIME:e}",
                a.start
            ));
        }
        if !(a.duration.is_finite() && (Crowd::MIN_DURATION..=MAX_TIME).contains(&a.duration)) {
            return bad(format!(
                "duration {} is not a number from {:e} to {MAX_TIME:e}",
                a.duration,
                Crowd::MIN_DURATION
            ));
        }
        if !(a.offset.is_finite() && (a.offset as f32).is_finite()) {
            return bad(format!("offset {} is not a number f32 holds", a.offset));
        }
        let dim = paths[a.path as usize].dim();
        if a.offset != 0.0 && !(dim == 2 || dim == 3) {
            return bad(format!(
                "offset {} on path {}, which has {dim} component{}: offsets need a 2-D or 3-D path",
                a.offset,
                a.path,
                if dim == 1 { "" } else { "s" }
            ));
        }
    }
    Ok(())
}

/// A crowd frame time must be finite and at most [`MAX_TIME`] in
/// magnitude; the CPU and the GPU check it alike.
pub fn check_frame_time(time: f64) -> Result<()> {
    if !time.is_finite() {
        return Err(Error::NonFiniteQuery {
            query: 0,
            value: time,
        });
    }
    if time.abs() > MAX_TIME {
        return Err(Error::OutOfRange {
            what: "crowd frame time".into(),
            value: time,
            limit: MAX_TIME,
        });
    }
    Ok(())
}
