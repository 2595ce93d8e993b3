//! Crowd files: a crowd's paths, profiles, agents and emitters in JSON
//! (`"version": 1`; the schema is `schemas/crowd.schema.json`).
//!
//! ```json
//! {
//!   "version": 1,
//!   "up": [0, 1, 0],
//!   "paths": {
//!     "lane": { "interpolation": "catmull-rom", "keys": [ {"t": 0, "v": [0, 0, 0]}, {"t": 4, "v": [20, 0, 5]} ] },
//!     "walk": { "file": "walk.json", "channel": "position" },
//!     "root": { "gltf": "rig.glb", "animation": "walk", "node": "root" }
//!   },
//!   "profiles": { "stroll": "ease:0.2,0.8", "hesitant": [[0, 0], [0.5, 0.3], [1, 1]] },
//!   "agents": [ { "path": "lane", "start": 0, "speed": 1.4, "profile": "stroll", "offset": 0.5 } ],
//!   "emitters": [ { "path": "walk", "seed": 7, "count": 100, "start": {"uniform": [0, 5]},
//!                   "speed": {"normal": [1.4, 0.1]}, "offset": {"uniform": [-1, 1]},
//!                   "profile": {"constant": 3, "stroll": 1}, "loop": "loop" } ]
//! }
//! ```
//!
//! Errors are [`Error::File`] at the line and column of what is wrong (the
//! path, agent or emitter; the key for an inline path's key), like
//! keyframe files.

use crate::crowd::{Agent, Crowd, LoopMode};
use crate::error::{Error, Result};
use crate::json::{self, Ctx, Entries, offset_of};
use crate::track::Track;
use crate::velocity::Profile;
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde_json::value::RawValue;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The most agents one crowd file may make (explicit and emitted).
pub const MAX_AGENTS: usize = 1 << 27;

/// A loaded crowd file: the crowd, the names of its paths and profiles by
/// index (as the agents' `path` and `profile` refer to them), and its
/// particles: which agents live only for their duration, and the
/// attributes they carry over their age.
#[derive(Debug, Clone)]
pub struct CrowdFile {
    /// The crowd (tables built, agents validated).
    pub crowd: Crowd,
    /// Path names, in file order.
    pub paths: Vec<String>,
    /// Profile names, in order of first use.
    pub profiles: Vec<String>,
    /// Every attribute any particle emitter names (`size`, `color`, …),
    /// with its components, in order of first appearance.
    pub attributes: Vec<Attribute>,
    /// Per agent: the particle emitter it comes from (an index into
    /// `groups`), or `None` for a walker (alive at every time).
    pub group: Vec<Option<u32>>,
    /// Per particle emitter: its track over age for each of `attributes`
    /// (`None` where it has none: NaN in the output).
    pub groups: Vec<Vec<Option<Track>>>,
}

/// A particle attribute: a name and its components (1 to 4).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attribute {
    /// Its name (the output's column, or columns `name.x …`).
    pub name: String,
    /// Components.
    pub dim: usize,
}

/// The particles of a frame: who is alive and their attributes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Per agent: alive at the frame time (walkers always are).
    pub alive: Vec<bool>,
    /// Per agent, every attribute's components in `attributes` order
    /// (`width` numbers an agent; NaN where dead or without it).
    pub values: Vec<f32>,
    /// Numbers an agent in `values`.
    pub width: usize,
}

impl CrowdFile {
    /// Whether any agent is a particle.
    pub fn has_particles(&self) -> bool {
        !self.groups.is_empty()
    }

    /// Who is alive at `time` and their attributes: a particle lives on
    /// `[start, start + duration)` (alive at its start, gone at its end),
    /// its age `a = (time − start) / duration` in `[0, 1)`, and each
    /// attribute is its track at `a` (the f64 track rounded to f32). In
    /// f64 on the host; the GPU computes the same in a frame's own dispatch
    /// ([`crate::gpu::Gpu::upload_crowd_file`]).
    pub fn particles_at(&self, time: f64) -> Particles {
        let width: usize = self.attributes.iter().map(|a| a.dim).sum();
        let n = self.crowd.agents().len();
        let mut out = Particles {
            alive: Vec::with_capacity(n),
            values: vec![f32::NAN; n * width],
            width,
        };
        for (i, (a, g)) in self.crowd.agents().iter().zip(&self.group).enumerate() {
            let Some(g) = g else {
                out.alive.push(true);
                continue;
            };
            let alive = time >= a.start && time < a.start + a.duration;
            out.alive.push(alive);
            if !alive {
                continue;
            }
            let age = (time - a.start) / a.duration;
            let mut at = i * width;
            for (attr, track) in self.attributes.iter().zip(&self.groups[*g as usize]) {
                if let Some(t) = track {
                    let v = t.eval(age);
                    for c in 0..attr.dim {
                        out.values[at + c] = v[c] as f32;
                    }
                }
                at += attr.dim;
            }
        }
        out
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDef<'a> {
    version: u32,
    #[serde(default)]
    up: Option<[f64; 3]>,
    #[serde(default)]
    table: Option<usize>,
    #[serde(default)]
    newton: Option<u32>,
    #[serde(borrow)]
    paths: Entries<'a>,
    #[serde(borrow, default)]
    profiles: Option<Entries<'a>>,
    #[serde(borrow, default)]
    agents: Vec<&'a RawValue>,
    #[serde(borrow, default)]
    emitters: Vec<&'a RawValue>,
}

/// Which kind of path entry: a reference has `file` or `gltf`.
#[derive(Deserialize)]
struct PathProbe {
    file: Option<serde::de::IgnoredAny>,
    gltf: Option<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRef {
    file: String,
    channel: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GltfRef {
    gltf: String,
    animation: String,
    node: String,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ProfileDef {
    Name(String),
    Points(Vec<[f64; 2]>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AgentDef {
    path: String,
    #[serde(default)]
    start: f64,
    duration: Option<f64>,
    speed: Option<f64>,
    profile: Option<String>,
    #[serde(rename = "loop")]
    loop_mode: Option<String>,
    #[serde(default)]
    offset: f64,
}

/// A number, or a distribution to draw it from.
#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "serde_json::Value")]
enum Dist {
    Fixed(f64),
    Uniform(f64, f64),
    /// mean and standard deviation; draws are clamped to 3 of them
    Normal(f64, f64),
}

impl TryFrom<serde_json::Value> for Dist {
    type Error = String;
    fn try_from(v: serde_json::Value) -> std::result::Result<Self, String> {
        let bad = || {
            r#"expected a number, {"uniform": [low, high]} or {"normal": [mean, sd]}"#.to_string()
        };
        let pair = |v: &serde_json::Value| -> Option<(f64, f64)> {
            let a = v.as_array()?;
            match a.as_slice() {
                [x, y] => Some((x.as_f64()?, y.as_f64()?)),
                _ => None,
            }
        };
        if let Some(x) = v.as_f64() {
            return Ok(Dist::Fixed(x));
        }
        let o = v.as_object().filter(|o| o.len() == 1).ok_or_else(bad)?;
        let (k, p) = o.iter().next().ok_or_else(bad)?;
        let (a, b) = pair(p).ok_or_else(bad)?;
        if !(a.is_finite() && b.is_finite()) {
            return Err(bad());
        }
        match k.as_str() {
            "uniform" if a <= b => Ok(Dist::Uniform(a, b)),
            "uniform" => Err(format!("uniform [{a}, {b}]: low is above high")),
            "normal" if b >= 0.0 => Ok(Dist::Normal(a, b)),
            "normal" => Err(format!("normal [{a}, {b}]: a negative standard deviation")),
            _ => Err(bad()),
        }
    }
}

impl Dist {
    /// The lowest and highest value a draw can take.
    fn bounds(self) -> (f64, f64) {
        match self {
            Dist::Fixed(x) => (x, x),
            Dist::Uniform(a, b) => (a, b),
            Dist::Normal(m, s) => (m - 3.0 * s, m + 3.0 * s),
        }
    }

    /// One draw. Uniform: `low + (high − low) u` with u from 53 random
    /// bits; normal: Marsaglia's polar method (with `libm`'s logarithm, the
    /// same bits on every machine), clamped to 3 standard deviations.
    fn draw(self, r: &mut ChaCha8Rng) -> f64 {
        match self {
            Dist::Fixed(x) => x,
            Dist::Uniform(a, b) => a + (b - a) * r.random::<f64>(),
            Dist::Normal(m, s) => {
                let z = loop {
                    let u = 2.0 * r.random::<f64>() - 1.0;
                    let v = 2.0 * r.random::<f64>() - 1.0;
                    let q = u * u + v * v;
                    if q > 0.0 && q < 1.0 {
                        break u * (-2.0 * libm::log(q) / q).sqrt();
                    }
                };
                m + s * z.clamp(-3.0, 3.0)
            }
        }
    }
}

/// A name, or names with weights (drawn in proportion).
#[derive(Deserialize, Clone)]
#[serde(try_from = "serde_json::Value")]
struct Mix(Vec<(String, f64)>);

impl TryFrom<serde_json::Value> for Mix {
    type Error = String;
    fn try_from(v: serde_json::Value) -> std::result::Result<Self, String> {
        let bad = || r#"expected a name or {"name": weight, ...}"#.to_string();
        if let Some(s) = v.as_str() {
            return Ok(Mix(vec![(s.to_owned(), 1.0)]));
        }
        let o = v.as_object().filter(|o| !o.is_empty()).ok_or_else(bad)?;
        let mut out = vec![];
        for (k, w) in o {
            let w = w.as_f64().ok_or_else(bad)?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("weight {w} of '{k}' is not a number >= 0"));
            }
            out.push((k.clone(), w));
        }
        if out.iter().all(|(_, w)| *w == 0.0) {
            return Err("every weight is 0".into());
        }
        Ok(Mix(out))
    }
}

impl Mix {
    /// One name: the only one, or one drawn by weight.
    fn draw<'m>(&'m self, r: &mut ChaCha8Rng) -> &'m str {
        if self.0.len() == 1 {
            return &self.0[0].0;
        }
        let total: f64 = self.0.iter().map(|(_, w)| w).sum();
        let mut x = r.random::<f64>() * total;
        for (n, w) in &self.0 {
            if x < *w {
                return n;
            }
            x -= w;
        }
        // (rounding at the top end)
        &self
            .0
            .iter()
            .rfind(|(_, w)| *w > 0.0)
            .unwrap_or(&self.0[0])
            .0
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EmitterDef<'a> {
    path: Mix,
    seed: u64,
    count: Option<usize>,
    rate: Option<f64>,
    from: Option<f64>,
    until: Option<f64>,
    start: Option<Dist>,
    duration: Option<Dist>,
    speed: Option<Dist>,
    offset: Option<Dist>,
    profile: Option<Mix>,
    #[serde(rename = "loop")]
    loop_mode: Option<String>,
    #[serde(default)]
    particles: bool,
    #[serde(borrow, default)]
    attributes: Option<Entries<'a>>,
}

fn loop_of(name: Option<&str>) -> std::result::Result<LoopMode, String> {
    match name.unwrap_or("once") {
        "once" => Ok(LoopMode::Once),
        "loop" => Ok(LoopMode::Loop),
        "ping-pong" => Ok(LoopMode::PingPong),
        other => Err(format!("loop '{other}': expected once, loop or ping-pong")),
    }
}

/// Names to indices, in order of first use.
struct Names<T> {
    index: HashMap<String, u32>,
    names: Vec<String>,
    items: Vec<T>,
}

impl<T> Default for Names<T> {
    fn default() -> Self {
        Self {
            index: HashMap::new(),
            names: vec![],
            items: vec![],
        }
    }
}

impl<T> Names<T> {
    fn add(&mut self, name: &str, item: T) -> u32 {
        let i = self.items.len() as u32;
        self.index.insert(name.to_owned(), i);
        self.names.push(name.to_owned());
        self.items.push(item);
        i
    }
}

/// Reads and parses a crowd file; references resolve against its folder
/// (`anywhere`: also outside it, for files you trust).
/// Errors: [`Error::Io`] when it cannot be read, else those of [`parse`].
pub fn load(path: &Path, anywhere: bool) -> Result<CrowdFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let src = std::str::from_utf8(&bytes).map_err(|e| Error::File {
        file: path.display().to_string(),
        line: 1,
        column: e.valid_up_to() + 1,
        message: "the file is not UTF-8 text".into(),
        inner: None,
    })?;
    parse(
        &path.display().to_string(),
        src,
        path.parent().unwrap_or(Path::new(".")),
        anywhere,
    )
}

/// Parses a crowd file's text; `file` names it in errors, `dir` is where
/// `file` and `gltf` references are looked up (only inside it unless
/// `anywhere`; each referenced file is read once).
///
/// Agents: `duration` (seconds for the whole path) or `speed` (units per
/// second under the constant profile: length / speed), `start` (0),
/// `profile` (a name from `profiles` or `constant`, `ease-sine`,
/// `ease:A,B`; `constant` by default), `loop` (`once`, `loop`,
/// `ping-pong`), `offset` (see [`Agent::offset`]). Emitters make agents
/// from their `seed` (ChaCha8; the same agents on every machine): `count`
/// agents with `start` drawn (or uniform over `[from, until]`, or `from`),
/// or one every `1/rate` seconds from `from` while before `until`; each
/// draws, in this order, its path (a name or a weighted mix), start,
/// duration or speed, offset and profile (a name or a mix). Numbers may be
/// `{"uniform": [low, high]}` or `{"normal": [mean, sd]}` (clamped to 3
/// sd; a speed or duration must stay above 0 over that range). An emitter
/// with `"particles": true` makes particles (see
/// [`CrowdFile::particles_at`]; no loop) with `attributes`: channels of
/// the keyframe format over the particle's age in `[0, 1]`.
///
/// Errors: [`Error::File`] at the line and column of the path, profile,
/// agent or emitter at fault (a reference that cannot be read or leads out
/// of `dir`, an unknown name, a duration and a speed both or neither,
/// more than [`MAX_AGENTS`], and every error of [`Crowd::new`]).
pub fn parse(file: &str, src: &str, dir: &Path, anywhere: bool) -> Result<CrowdFile> {
    let src = json::without_bom(src);
    let cx = Ctx::new(file, &src);
    let src: &str = &src;
    let doc: FileDef = serde_json::from_str(src).map_err(|e| cx.serde(0, e, "crowd file"))?;
    if doc.version != 1 {
        return Err(cx.at(
            0,
            format!("version {}: this build reads version 1", doc.version),
            None,
        ));
    }
    // paths
    let mut paths: Names<Track> = Names::default();
    let mut path_at = vec![];
    let mut docs: HashMap<PathBuf, json::Document> = HashMap::new();
    let mut models: HashMap<PathBuf, crate::gltf::GltfFile> = HashMap::new();
    for (name, raw) in &doc.paths.0 {
        let base = offset_of(src, raw);
        let here = |m: String| cx.at(base, format!("path '{name}': {m}"), None);
        let probe: PathProbe = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
        let resolve = |rel: &str| {
            crate::error::resolve_inside(dir, rel, anywhere, "reference", "the crowd file's")
                .map_err(&here)
        };
        let track = if probe.file.is_some() {
            let r: FileRef = serde_json::from_str(raw.get())
                .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
            let p = resolve(&r.file)?;
            if !docs.contains_key(&p) {
                let d = json::load(&p).map_err(|e| here(e.to_string()))?;
                docs.insert(p.clone(), d);
            }
            docs[&p]
                .clip
                .channel(&r.channel)
                .cloned()
                .ok_or_else(|| here(format!("'{}' has no channel '{}'", r.file, r.channel)))?
        } else if probe.gltf.is_some() {
            let r: GltfRef = serde_json::from_str(raw.get())
                .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
            let p = resolve(&r.gltf)?;
            if !models.contains_key(&p) {
                let options = crate::gltf::GltfOptions {
                    allow_outside_folder: anywhere,
                    ..Default::default()
                };
                let m = crate::gltf::load(&p, options).map_err(|e| here(e.to_string()))?;
                models.insert(p.clone(), m);
            }
            let a = models[&p]
                .animation(&r.animation)
                .ok_or_else(|| here(format!("'{}' has no animation '{}'", r.gltf, r.animation)))?;
            a.channels
                .iter()
                .find(|c| c.node_name == r.node && c.path == crate::gltf::TargetPath::Translation)
                .and_then(|c| match &c.tracks {
                    crate::gltf::ChannelTracks::Vector(t) => Some(t.clone()),
                    _ => None,
                })
                .ok_or_else(|| {
                    here(format!(
                        "animation '{}' of '{}' does not move the translation of node '{}'",
                        r.animation, r.gltf, r.node
                    ))
                })?
        } else {
            json::channel(&cx, name, raw)?.0
        };
        if !track.interpolation().is_piecewise() {
            return Err(here(format!(
                "a {} channel; crowd paths are piecewise (step, linear, hermite, catmull-rom, cardinal, kochanek-bartels, bezier)",
                track.interpolation().name()
            )));
        }
        path_at.push(base);
        paths.add(name, track);
    }
    // profiles: the file's, then built-in names as they are used
    let mut profiles: Names<Profile> = Names::default();
    let mut declared: HashMap<String, (Profile, usize)> = HashMap::new();
    for (name, raw) in doc
        .profiles
        .as_ref()
        .map(|e| e.0.as_slice())
        .unwrap_or_default()
    {
        let base = offset_of(src, raw);
        let def: ProfileDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("profile '{name}'")))?;
        let p = match def {
            ProfileDef::Name(s) => Profile::parse(&s),
            ProfileDef::Points(pts) => {
                let p = Profile::Table(pts.iter().map(|p| (p[0], p[1])).collect());
                p.validate().map(|()| p)
            }
        }
        .map_err(|e| cx.at(base, format!("profile '{name}': {e}"), None))?;
        declared.insert(name.clone(), (p, base));
    }
    let mut profile = |name: &str| -> std::result::Result<u32, String> {
        if let Some(&i) = profiles.index.get(name) {
            return Ok(i);
        }
        let p = match declared.get(name) {
            Some((p, _)) => p.clone(),
            None => Profile::parse(name).map_err(|_| {
                format!("profile '{name}' is neither in \"profiles\" nor constant, ease-sine or ease:A,B")
            })?,
        };
        Ok(profiles.add(name, p))
    };
    let path_index = |name: &str| -> std::result::Result<u32, String> {
        paths
            .index
            .get(name)
            .copied()
            .ok_or_else(|| format!("no path '{name}' in \"paths\""))
    };
    let mut lengths: HashMap<u32, f64> = HashMap::new();
    // Crowd::duration_for_speed's rule, each path measured once
    let mut for_speed = |path: u32, speed: f64| -> f64 {
        let len = *lengths
            .entry(path)
            .or_insert_with(|| crate::arclen::length(&paths.items[path as usize], 1e-9));
        (len / speed).max(Crowd::MIN_DURATION)
    };
    // agents, then emitters; `made_at` the byte offset each agent comes from
    let mut agents: Vec<Agent> = vec![];
    let mut made_at: Vec<usize> = vec![];
    for (i, raw) in doc.agents.iter().enumerate() {
        let base = offset_of(src, raw);
        let here = |m: String| cx.at(base, format!("agent {i}: {m}"), None);
        let a: AgentDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("agent {i}")))?;
        let path = path_index(&a.path).map_err(&here)?;
        let duration = match (a.duration, a.speed) {
            (Some(d), None) => d,
            (None, Some(s)) if s.is_finite() && s > 0.0 => for_speed(path, s),
            (None, Some(s)) => return Err(here(format!("speed {s} is not a number > 0"))),
            _ => return Err(here("give one of duration and speed".into())),
        };
        agents.push(Agent {
            path,
            profile: profile(a.profile.as_deref().unwrap_or("constant")).map_err(&here)?,
            start: a.start,
            duration,
            loop_mode: loop_of(a.loop_mode.as_deref()).map_err(&here)?,
            offset: a.offset,
        });
        made_at.push(base);
    }
    let mut attributes: Vec<Attribute> = vec![];
    let mut groups: Vec<Vec<Option<Track>>> = vec![];
    let mut group: Vec<Option<u32>> = vec![None; agents.len()];
    for (i, raw) in doc.emitters.iter().enumerate() {
        let base = offset_of(src, raw);
        let here = |m: String| cx.at(base, format!("emitter {i}: {m}"), None);
        let e: EmitterDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("emitter {i}")))?;
        let attrs = e
            .attributes
            .as_ref()
            .map(|a| a.0.as_slice())
            .unwrap_or_default();
        if !attrs.is_empty() && !e.particles {
            return Err(here(
                "attributes are for particles (\"particles\": true)".into(),
            ));
        }
        if e.particles && e.loop_mode.as_deref().is_some_and(|l| l != "once") {
            return Err(here("particles live once: no loop".into()));
        }
        let mut tracks: Vec<Option<Track>> = vec![None; attributes.len()];
        for (name, raw) in attrs {
            let (t, _) = json::channel(&cx, name, raw)?;
            let k = match attributes.iter().position(|a| &a.name == name) {
                Some(k) if attributes[k].dim != t.dim() => {
                    return Err(cx.at(
                        offset_of(src, raw),
                        format!(
                            "attribute '{name}': {} components, {} in an earlier emitter",
                            t.dim(),
                            attributes[k].dim
                        ),
                        None,
                    ));
                }
                Some(k) => k,
                None => {
                    attributes.push(Attribute {
                        name: name.clone(),
                        dim: t.dim(),
                    });
                    for g in &mut groups {
                        g.push(None);
                    }
                    tracks.push(None);
                    attributes.len() - 1
                }
            };
            tracks[k] = Some(t);
        }
        let this_group = e.particles.then(|| {
            groups.push(tracks);
            (groups.len() - 1) as u32
        });
        let mut r = ChaCha8Rng::seed_from_u64(e.seed);
        let count = match (e.count, e.rate) {
            (Some(n), None) => n,
            (None, Some(rate)) => {
                let (Some(from), Some(until)) = (e.from, e.until) else {
                    return Err(here("a rate needs from and until".into()));
                };
                if e.start.is_some() {
                    return Err(here(
                        "a rate spaces the starts itself: no start with it".into(),
                    ));
                }
                if !(rate.is_finite() && rate > 0.0 && from.is_finite() && until.is_finite()) {
                    return Err(here(format!(
                        "rate {rate} over [{from}, {until}]: expected finite numbers, the rate > 0"
                    )));
                }
                let n = ((until - from) * rate).ceil().max(0.0);
                if n > MAX_AGENTS as f64 {
                    return Err(here(format!(
                        "rate {rate} over [{from}, {until}] makes {n:e} agents, past the limit of {MAX_AGENTS}"
                    )));
                }
                n as usize
            }
            _ => return Err(here("give one of count and rate".into())),
        };
        if agents.len().saturating_add(count) > MAX_AGENTS {
            return Err(here(format!(
                "{count} agents, past the limit of {MAX_AGENTS} a crowd file"
            )));
        }
        let start = match (e.start, e.from, e.until, e.rate) {
            (Some(d), _, _, _) => Some(d),
            (None, Some(a), Some(b), None) if a <= b => Some(Dist::Uniform(a, b)),
            (None, Some(a), Some(b), None) => {
                return Err(here(format!("from {a} is after until {b}")));
            }
            (None, from, _, None) => Some(Dist::Fixed(from.unwrap_or(0.0))),
            _ => None,
        };
        // (a rate: one agent every 1/rate seconds from `from`)
        let spaced = (e.rate.unwrap_or(1.0), e.from.unwrap_or(0.0));
        let timing = match (e.duration, e.speed) {
            (Some(d), None) => (d, false),
            (None, Some(s)) => (s, true),
            _ => return Err(here("give one of duration and speed".into())),
        };
        let (lo, _) = timing.0.bounds();
        if lo.is_nan() || lo <= 0.0 {
            return Err(here(format!(
                "{} can reach {lo}: it must stay above 0",
                if timing.1 { "speed" } else { "duration" }
            )));
        }
        let lp = loop_of(e.loop_mode.as_deref()).map_err(&here)?;
        let prof = e
            .profile
            .clone()
            .unwrap_or(Mix(vec![("constant".into(), 1.0)]));
        crate::error::try_reserve(&mut agents, count, "crowd agents")?;
        crate::error::try_reserve(&mut made_at, count, "crowd agents")?;
        crate::error::try_reserve(&mut group, count, "crowd agents")?;
        for k in 0..count {
            let path = path_index(e.path.draw(&mut r)).map_err(&here)?;
            let start = match start {
                Some(d) => d.draw(&mut r),
                None => spaced.1 + k as f64 / spaced.0,
            };
            let x = timing.0.draw(&mut r);
            let duration = if timing.1 { for_speed(path, x) } else { x };
            let offset = e.offset.map_or(0.0, |d| d.draw(&mut r));
            let profile = profile(prof.draw(&mut r)).map_err(&here)?;
            agents.push(Agent {
                path,
                profile,
                start,
                duration,
                loop_mode: lp,
                offset,
            });
            made_at.push(base);
            group.push(this_group);
        }
    }
    let up = doc.up.map(DVec3::from_array).unwrap_or(DVec3::Y);
    if !(up.is_finite() && up.length() > 0.0 && up.normalize().as_vec3().is_finite()) {
        return Err(cx.at(
            0,
            format!("up {up}: expected a finite, non-zero vector"),
            None,
        ));
    }
    let crowd = Crowd::with_options(
        paths.items,
        profiles.items,
        agents,
        doc.table.unwrap_or(Crowd::DEFAULT_TABLE),
        doc.newton.unwrap_or(Crowd::DEFAULT_NEWTON),
    )
    .and_then(|c| c.with_up(up))
    .map_err(|e| {
        // an agent's error at the agent (or its emitter), a path's at the path
        let at = match &e {
            Error::BadAgent { agent, .. } => made_at.get(*agent).copied(),
            _ => e
                .at()
                .and_then(|a| paths.index.get(&a.channel))
                .map(|&i| path_at[i as usize]),
        };
        cx.at(at.unwrap_or(0), e.to_string(), Some(e))
    })?;
    Ok(CrowdFile {
        crowd,
        paths: paths.names,
        profiles: profiles.names,
        attributes,
        group,
        groups,
    })
}
