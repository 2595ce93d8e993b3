//! Crowds and particles: many agents, each moving along its own path with
//! its own start, duration, velocity profile and loop mode, evaluated
//! together at a frame time on the GPU or the CPU.

pub mod characters;
mod eval;
pub mod file;
mod frames;
pub mod lane;
mod lanes;
mod particles;

pub use file::{Attribute, CrowdFile, Source};
pub use frames::{Frame, Frames};
pub use particles::Particles;

use crate::arclen::{self, AutoChoice, TableSize};
use crate::cpu::fast::Threads;
use crate::error::{Error, Result, try_vec};
use crate::packed::batch::Batch;
use crate::packed::layout::{
    LOOP_ONCE, LOOP_PING_PONG, LOOP_REPEAT, MAX_TIME, PackedAgent, PackedFrame, PackedGrid,
    PackedProfile, SIDE_NONE, SIDE_PLANE, SIDE_UP, split, split_short,
};
use crate::packed::pack_profiles;
use crate::track::Track;
use crate::velocity::Profile;
use glam::DVec3;
use rayon::prelude::*;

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
