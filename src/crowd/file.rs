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

use super::characters::{Character, CharacterOptions, CrowdCharacters};
use super::defs::{
    AgentDef, CharacterDef, EmitterDef, FileDef, FileRef, GltfRef, Names, PathProbe, ProfileDef,
    loop_of,
};
use super::emit::{emitter_count, emitter_draws};
use super::{Agent, Attribute, Crowd};
use crate::arclen::{AutoTable, TableSize};
use crate::error::{Error, Result};
use crate::json::{self, Ctx, Entries, offset_of};
use crate::track::Track;
use crate::velocity::Profile;
use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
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
    /// Where the parts came from, for errors that only a later stage finds
    /// (the GPU refuses a global-polynomial attribute): `None` for a
    /// crowd file built by hand.
    pub source: Option<Source>,
    /// The file's characters and which agent plays which
    /// ([`super::characters`]; none in a file without `characters`).
    pub characters: CrowdCharacters,
}

/// Where a parsed crowd file's parts are in its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Source {
    /// The file's name, as errors give it.
    pub file: String,
    /// Per particle group (as [`CrowdFile::groups`]), the emitter it comes
    /// from and, per attribute, the line and column of its track (`None`
    /// where the group has none).
    pub groups: Vec<(usize, Vec<Option<LineColumn>>)>,
}

/// A line and a column (1-based) in a file.
pub type LineColumn = (usize, usize);

/// A particle group's track per attribute, and where each is in the file.
type GroupTracks = (Vec<Option<Track>>, Vec<Option<LineColumn>>);

impl Source {
    /// `e` placed at group `g`'s track of attribute `k`, where known.
    pub fn at(&self, g: usize, k: usize, message: String) -> Option<Error> {
        let (emitter, places) = self.groups.get(g)?;
        let (line, column) = (*places.get(k)?)?;
        Some(Error::File {
            file: self.file.clone(),
            line,
            column,
            message: format!("emitter {emitter}: {message}"),
            inner: None,
        })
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
    parse_from(file, src, Refs::Dir(dir, anywhere))
}

/// [`parse`] without a file system (a browser page, data held in memory):
/// each `file` and `gltf` reference is the entry of `files` under the name
/// as the crowd file writes it (a glTF file's own buffers must be inside
/// it: `.glb` or data URIs). Errors: those of [`parse`], a reference not
/// among `files` at its place in the file.
pub fn parse_with_files(
    file: &str,
    src: &str,
    files: &HashMap<String, Vec<u8>>,
) -> Result<CrowdFile> {
    parse_from(file, src, Refs::Files(files))
}

/// Where a crowd file's references are read from.
#[derive(Clone, Copy)]
enum Refs<'a> {
    /// A folder (and whether outside it too).
    Dir(&'a Path, bool),
    /// Named byte strings.
    Files(&'a HashMap<String, Vec<u8>>),
}

fn parse_from(file: &str, src: &str, refs: Refs<'_>) -> Result<CrowdFile> {
    let src = json::without_bom(src);
    let cx = Ctx::new(file, &src);
    let src: &str = &src;
    // (serde would take an array as the fields in order)
    let first = src.trim_start().chars().next();
    if first.is_some_and(|c| c != '{') {
        return Err(cx.at(
            src.len() - src.trim_start().len(),
            "a crowd file is a JSON object ({\"version\": 1, \"paths\": ...})".into(),
            None,
        ));
    }
    let doc: FileDef = serde_json::from_str(src).map_err(|e| cx.serde(0, e, "crowd file"))?;
    if doc.version != 1 {
        return Err(cx.at(
            0,
            format!("version {}: this build reads version 1", doc.version),
            None,
        ));
    }
    // (the bounds of the schema, at their place in the file)
    let bounded = |raw: Option<&RawValue>, name: &str, lo: u64, hi: u64| -> Result<Option<u64>> {
        let Some(raw) = raw else { return Ok(None) };
        let at = offset_of(src, raw);
        let n: u64 = serde_json::from_str(raw.get()).map_err(|e| cx.serde(at, e, name))?;
        if !(lo..=hi).contains(&n) {
            return Err(cx.at(at, format!("{name} {n}: expected {lo} to {hi}"), None));
        }
        Ok(Some(n))
    };
    let table = match doc.table {
        Some(raw)
            if !raw
                .get()
                .trim_start()
                .starts_with(|c: char| c.is_ascii_digit()) =>
        {
            Some(auto_table(&cx, src, raw)?)
        }
        raw => bounded(raw, "table", 1, u32::MAX as u64 - 1)?.map(|n| TableSize::Fixed(n as usize)),
    };
    let newton = bounded(doc.newton, "newton", 0, 255)?.map(|n| n as u32);
    emitted_total(&cx, src, doc.agents.len(), &doc.emitters)?;
    let mut p = Parser {
        cx: &cx,
        src,
        refs,
        paths: Names::default(),
        path_at: vec![],
        docs: HashMap::new(),
        models: HashMap::new(),
        profiles: Names::default(),
        declared: HashMap::new(),
        lengths: HashMap::new(),
        speeds: vec![],
        agents: vec![],
        made_at: vec![],
        attributes: vec![],
        groups: vec![],
        group: vec![],
        places: vec![],
        characters: Names::default(),
        character_of: vec![],
    };
    for (name, raw) in &doc.paths.0 {
        p.path(name, raw)?;
    }
    p.declare_profiles(doc.profiles.as_ref())?;
    if let Some(entries) = &doc.characters {
        for (name, raw) in &entries.0 {
            p.character(name, raw)?;
        }
    }
    for (i, raw) in doc.agents.iter().enumerate() {
        p.agent(i, raw)?;
    }
    p.group = vec![None; p.agents.len()];
    for (i, raw) in doc.emitters.iter().enumerate() {
        p.emitter(i, raw)?;
    }
    p.finish(doc.up, table, newton)
}

/// `"table": "auto"` (each path's count chosen by
/// [`crate::arclen::auto_intervals`] with [`AutoTable::default`]) or
/// `"table": {"tolerance": 1e-7, "min": 8, "cap": 4096}` (the same with
/// any of those set), at its place in the file when it is neither.
fn auto_table(cx: &Ctx, src: &str, raw: &RawValue) -> Result<TableSize> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Rule {
        tolerance: Option<f64>,
        min: Option<usize>,
        cap: Option<usize>,
    }
    let at = offset_of(src, raw);
    let why = "table: expected a number of intervals (1 to 4294967294), \"auto\", or {\"tolerance\": .., \"min\": .., \"cap\": ..}";
    let mut rule = AutoTable::default();
    if raw.get().trim_start().starts_with('{') {
        let r: Rule = serde_json::from_str(raw.get()).map_err(|e| cx.serde(at, e, "table"))?;
        rule.tolerance = r.tolerance.unwrap_or(rule.tolerance);
        rule.min = r.min.unwrap_or(rule.min);
        rule.cap = r.cap.unwrap_or(rule.cap);
    } else if serde_json::from_str::<String>(raw.get()).ok().as_deref() != Some("auto") {
        return Err(cx.at(at, why.into(), None));
    }
    if !(rule.tolerance.is_finite() && rule.tolerance > 0.0) {
        return Err(cx.at(
            at,
            format!(
                "table tolerance {}: expected a finite number > 0",
                rule.tolerance
            ),
            None,
        ));
    }
    let most = crate::packed::batch::MAX_GRID_SAMPLES - 1;
    if !(1..=rule.cap).contains(&rule.min) || rule.cap > most {
        return Err(cx.at(
            at,
            format!(
                "table min {} and cap {}: expected 1 <= min <= cap <= {most}",
                rule.min, rule.cap
            ),
            None,
        ));
    }
    Ok(TableSize::Auto(rule))
}

/// The agents a file makes, counted before any is made: the explicit ones
/// and each emitter's, at most [`MAX_AGENTS`] together.
///
/// Errors: [`Error::File`] at the emitter whose agents pass the limit (and
/// at an emitter that does not parse, or whose count cannot be told).
fn emitted_total(cx: &Ctx, src: &str, explicit: usize, emitters: &[&RawValue]) -> Result<()> {
    let mut total = explicit;
    for (i, raw) in emitters.iter().enumerate() {
        let base = offset_of(src, raw);
        let e: EmitterDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("emitter {i}")))?;
        let count =
            emitter_count(&e).map_err(|m| cx.at(base, format!("emitter {i}: {m}"), None))?;
        total = total.saturating_add(count);
        if total > MAX_AGENTS {
            return Err(cx.at(
                base,
                format!(
                    "emitter {i}: {count} agents make {total} with those before, past the limit of {MAX_AGENTS} a crowd file"
                ),
                None,
            ));
        }
    }
    Ok(())
}

/// The most bytes of a file that a crowd file references (a keyframe file
/// or a glTF file).
pub const MAX_REFERENCE_BYTES: u64 = 1 << 30;

/// The bytes of the referenced file `p`: a regular file (a FIFO, a device
/// or a folder is refused without being read, with or without
/// `--allow-outside-folder`) of at most [`MAX_REFERENCE_BYTES`].
fn read_reference(p: &Path) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let at = |e: std::io::Error| format!("'{}': {e}", p.display());
    let mut open = std::fs::OpenOptions::new();
    open.read(true);
    // (a FIFO opened for reading blocks until a writer comes: opened
    // without blocking, then refused by its type)
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut open, libc::O_NONBLOCK);
    let f = open.open(p).map_err(at)?;
    let meta = f.metadata().map_err(at)?;
    if !meta.is_file() {
        return Err(format!(
            "'{}' is not a regular file; references are read from regular files only",
            p.display()
        ));
    }
    if meta.len() > MAX_REFERENCE_BYTES {
        return Err(format!(
            "'{}' has {} bytes, past the limit of {MAX_REFERENCE_BYTES} for a referenced file",
            p.display(),
            meta.len()
        ));
    }
    let mut data = vec![];
    data.try_reserve_exact(meta.len() as usize).map_err(|_| {
        format!(
            "'{}': out of memory for its {} bytes",
            p.display(),
            meta.len()
        )
    })?;
    // (a file that grew since: still no more than the limit)
    f.take(MAX_REFERENCE_BYTES + 1)
        .read_to_end(&mut data)
        .map_err(at)?;
    if data.len() as u64 > MAX_REFERENCE_BYTES {
        return Err(format!(
            "'{}' grew past the limit of {MAX_REFERENCE_BYTES} bytes for a referenced file",
            p.display()
        ));
    }
    Ok(data)
}

/// A crowd file on its way in: each section adds to what the ones before
/// it made.
struct Parser<'a> {
    cx: &'a Ctx<'a>,
    src: &'a str,
    refs: Refs<'a>,
    paths: Names<Track>,
    /// Per path, the byte offset of its entry.
    path_at: Vec<usize>,
    /// Each referenced keyframe file and glTF file, read once.
    docs: HashMap<PathBuf, json::Document>,
    models: HashMap<PathBuf, crate::gltf::GltfFile>,
    /// The file's profiles, then built-in names as they are used.
    profiles: Names<Profile>,
    declared: HashMap<String, (Profile, usize)>,
    /// Each path's length, measured once for the speeds that use it.
    lengths: HashMap<u32, f64>,
    /// The agents given a speed, and the speed: their durations are their
    /// lanes' lengths over it, once the crowd's lanes are known.
    speeds: Vec<(usize, f64)>,
    agents: Vec<Agent>,
    /// The byte offset each agent comes from (its entry or its emitter).
    made_at: Vec<usize>,
    attributes: Vec<Attribute>,
    groups: Vec<Vec<Option<Track>>>,
    group: Vec<Option<u32>>,
    /// Per group, its emitter and each attribute track's place.
    places: Vec<(usize, Vec<Option<LineColumn>>)>,
    characters: Names<Character>,
    /// Per agent, its character (empty in a file without characters).
    character_of: Vec<Option<u32>>,
}

impl Parser<'_> {
    /// `"paths"`: one entry, inline keys or a reference.
    fn path(&mut self, name: &str, raw: &RawValue) -> Result<()> {
        let (cx, base) = (self.cx, offset_of(self.src, raw));
        let here = |m: String| cx.at(base, format!("path '{name}': {m}"), None);
        let probe: PathProbe = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
        let track = if probe.file.is_some() {
            let r: FileRef = serde_json::from_str(raw.get())
                .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
            self.file_path(&r).map_err(here)?
        } else if probe.gltf.is_some() {
            let r: GltfRef = serde_json::from_str(raw.get())
                .map_err(|e| cx.serde(base, e, &format!("path '{name}'")))?;
            self.gltf_path(&r).map_err(here)?
        } else {
            json::channel(cx, name, raw)?.0
        };
        if !track.interpolation().is_piecewise() {
            return Err(here(format!(
                "a {} channel; crowd paths are piecewise (step, linear, hermite, catmull-rom, cardinal, kochanek-bartels, bezier)",
                track.interpolation().name()
            )));
        }
        self.path_at.push(base);
        self.paths.add(name, track);
        Ok(())
    }

    /// A reference inside the crowd file's folder (or anywhere, when
    /// allowed; the name itself for in-memory files), or the message why
    /// not.
    fn resolve(&self, rel: &str) -> std::result::Result<PathBuf, String> {
        match self.refs {
            Refs::Dir(dir, anywhere) => {
                crate::error::resolve_inside(dir, rel, anywhere, "reference", "the crowd file's")
            }
            Refs::Files(files) if files.contains_key(rel) => Ok(PathBuf::from(rel)),
            Refs::Files(files) => {
                let mut names: Vec<&str> = files.keys().map(|k| k.as_str()).collect();
                names.sort_unstable();
                let names = if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                };
                Err(format!("'{rel}' is not among the files given ({names})"))
            }
        }
    }

    /// The bytes of the reference `rel`, resolved to `p`.
    fn read(&self, p: &Path, rel: &str) -> std::result::Result<Vec<u8>, String> {
        match self.refs {
            Refs::Dir(..) => read_reference(p),
            Refs::Files(files) => files
                .get(rel)
                .cloned()
                .ok_or_else(|| format!("'{rel}' is not among the files given")),
        }
    }

    /// A path from a keyframe file's channel.
    fn file_path(&mut self, r: &FileRef) -> std::result::Result<Track, String> {
        let p = self.resolve(&r.file)?;
        if !self.docs.contains_key(&p) {
            let bytes = self.read(&p, &r.file)?;
            let d =
                json::parse_bytes(&p.display().to_string(), &bytes).map_err(|e| e.to_string())?;
            self.docs.insert(p.clone(), d);
        }
        self.docs[&p]
            .clip
            .channel(&r.channel)
            .cloned()
            .ok_or_else(|| format!("'{}' has no channel '{}'", r.file, r.channel))
    }

    /// A path from the translation of a glTF animation's node.
    fn gltf_path(&mut self, r: &GltfRef) -> std::result::Result<Track, String> {
        let p = self.model(&r.gltf)?;
        let a = self.models[&p]
            .animation(&r.animation)
            .ok_or_else(|| format!("'{}' has no animation '{}'", r.gltf, r.animation))?;
        a.channels
            .iter()
            .find(|c| c.node_name == r.node && c.path == crate::gltf::TargetPath::Translation)
            .and_then(|c| match &c.tracks {
                crate::gltf::ChannelTracks::Vector(t) => Some(t.clone()),
                _ => None,
            })
            .ok_or_else(|| {
                format!(
                    "animation '{}' of '{}' does not move the translation of node '{}'",
                    r.animation, r.gltf, r.node
                )
            })
    }

    /// The glTF file `rel` (read and parsed once), by its resolved path.
    fn model(&mut self, rel: &str) -> std::result::Result<PathBuf, String> {
        let p = self.resolve(rel)?;
        if !self.models.contains_key(&p) {
            let (base, anywhere) = match self.refs {
                Refs::Dir(_, anywhere) => (p.parent(), anywhere),
                // (in memory: no folder for the model's own buffer files)
                Refs::Files(_) => (None, false),
            };
            let options = crate::gltf::GltfOptions {
                allow_outside_folder: anywhere,
                ..Default::default()
            };
            let bytes = self.read(&p, rel)?;
            let label = p.display().to_string();
            let m = crate::gltf::from_slice(&bytes, base, &label, options)
                .map_err(|e| e.to_string())?;
            self.models.insert(p.clone(), m);
        }
        Ok(p)
    }

    /// `"characters"`: one entry, a skin of a glTF file with its gait.
    fn character(&mut self, name: &str, raw: &RawValue) -> Result<()> {
        let (cx, base) = (self.cx, offset_of(self.src, raw));
        let here = |m: String| cx.at(base, format!("character '{name}': {m}"), None);
        let d: CharacterDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("character '{name}'")))?;
        let p = self.model(&d.gltf).map_err(here)?;
        let defaults = CharacterOptions::default();
        let options = CharacterOptions {
            skin: d.skin,
            clip: d.clip.unwrap_or(defaults.clip),
            stride: d.stride,
            gait_speed: d.gait_speed,
            root: d.root,
            forward: d.forward.map_or(defaults.forward, DVec3::from_array),
            up: d.up.map_or(defaults.up, DVec3::from_array),
            scale: d.scale.unwrap_or(defaults.scale),
            blend: d.blend.map(|b| (b.clip, b.from_speed, b.to_speed)),
        };
        let c = Character::new(name, &self.models[&p], &options).map_err(|e| {
            // (the character's name is already in the message)
            let m = match e {
                Error::Usage(m) => m,
                e => e.to_string(),
            };
            cx.at(base, m, None)
        })?;
        self.characters.add(name, c);
        Ok(())
    }

    /// A character's index by name, or why not.
    fn character_index(&self, name: &str) -> std::result::Result<u32, String> {
        self.characters.index.get(name).copied().ok_or_else(|| {
            let names = &self.characters.names;
            format!(
                "no character '{name}' (the file has: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )
        })
    }

    /// A character for an agent on `path`, or why not (a path of 1 or 4
    /// components has no heading to face along and no up).
    fn character_on(&self, name: &str, path: u32) -> std::result::Result<u32, String> {
        let c = self.character_index(name)?;
        let dim = self.paths.items[path as usize].dim();
        if !(dim == 2 || dim == 3) {
            return Err(format!(
                "character '{name}' on path '{}', which has {dim} component{}: characters walk 2-D and 3-D paths",
                self.paths.names[path as usize],
                if dim == 1 { "" } else { "s" }
            ));
        }
        Ok(c)
    }

    /// `"profiles"`: named profiles, registered when an agent first uses
    /// them.
    fn declare_profiles(&mut self, entries: Option<&Entries>) -> Result<()> {
        let cx = self.cx;
        for (name, raw) in entries.map(|e| e.0.as_slice()).unwrap_or_default() {
            let base = offset_of(self.src, raw);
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
            self.declared.insert(name.clone(), (p, base));
        }
        Ok(())
    }

    /// A profile's index by name: the file's, or a built-in one.
    fn profile(&mut self, name: &str) -> std::result::Result<u32, String> {
        if let Some(&i) = self.profiles.index.get(name) {
            return Ok(i);
        }
        let p = match self.declared.get(name) {
            Some((p, _)) => p.clone(),
            None => Profile::parse(name).map_err(|_| {
                format!("profile '{name}' is neither in \"profiles\" nor constant, ease-sine or ease:A,B")
            })?,
        };
        Ok(self.profiles.add(name, p))
    }

    /// A path's index by name.
    fn path_index(&self, name: &str) -> std::result::Result<u32, String> {
        self.paths
            .index
            .get(name)
            .copied()
            .ok_or_else(|| format!("no path '{name}' in \"paths\""))
    }

    /// [`Crowd::duration_for_speed`]'s rule, each path measured once: the
    /// path's length over `speed`, refused (the message) where that is
    /// shorter than [`Crowd::MIN_DURATION`] (a zero-length path, which stays
    /// at its point at any duration, gets that). An agent with an offset
    /// walks its lane: [`Parser::finish`] sets its duration from its lane's
    /// length once the lanes are known (this one stands in till then).
    fn for_speed(&mut self, path: u32, speed: f64) -> std::result::Result<f64, String> {
        let paths = &self.paths.items;
        let len = *self
            .lengths
            .entry(path)
            .or_insert_with(|| crate::arclen::length(&paths[path as usize], 1e-9));
        self.speeds.push((self.agents.len(), speed));
        Crowd::duration_of(len, speed)
            .map_err(|e| format!("path '{}': {e}", self.paths.names[path as usize]))
    }

    /// `"agents"`: one agent.
    fn agent(&mut self, i: usize, raw: &RawValue) -> Result<()> {
        let (cx, base) = (self.cx, offset_of(self.src, raw));
        let here = |m: String| cx.at(base, format!("agent {i}: {m}"), None);
        let a: AgentDef = serde_json::from_str(raw.get())
            .map_err(|e| cx.serde(base, e, &format!("agent {i}")))?;
        let path = self.path_index(&a.path).map_err(here)?;
        let duration = match (a.duration, a.speed) {
            (Some(d), None) => d,
            (None, Some(s)) if s.is_finite() && s > 0.0 => self.for_speed(path, s).map_err(here)?,
            (None, Some(s)) => return Err(here(format!("speed {s} is not a number > 0"))),
            _ => return Err(here("give one of duration and speed".into())),
        };
        let agent = Agent {
            path,
            profile: self
                .profile(a.profile.as_deref().unwrap_or("constant"))
                .map_err(here)?,
            start: a.start,
            duration,
            loop_mode: loop_of(a.loop_mode.as_deref()).map_err(here)?,
            offset: a.offset,
        };
        let character = a
            .character
            .as_deref()
            .map(|c| self.character_on(c, path))
            .transpose()
            .map_err(here)?;
        self.agents.push(agent);
        self.made_at.push(base);
        if !self.characters.items.is_empty() {
            self.character_of.push(character);
        }
        Ok(())
    }

    /// `"emitters"`: one emitter's agents (or particles), drawn from its
    /// seed.
    fn emitter(&mut self, i: usize, raw: &RawValue) -> Result<()> {
        let (cx, base) = (self.cx, offset_of(self.src, raw));
        let here = |m: String| cx.at(base, format!("emitter {i}: {m}"), None);
        let mut e: EmitterDef = serde_json::from_str(raw.get())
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
        if e.particles && e.character.is_some() {
            return Err(here(
                "particles are not characters: no character on a particle emitter".into(),
            ));
        }
        let (tracks, places) = self.particle_attributes(attrs)?;
        let this_group = e.particles.then(|| {
            self.places.push((i, places));
            self.groups.push(tracks);
            (self.groups.len() - 1) as u32
        });
        let count = emitter_count(&e).map_err(here)?;
        if self.agents.len().saturating_add(count) > MAX_AGENTS {
            return Err(here(format!(
                "{count} agents, past the limit of {MAX_AGENTS} a crowd file"
            )));
        }
        let character = e.character.take();
        let draws = emitter_draws(e).map_err(here)?;
        let loop_mode = draws.loop_mode;
        crate::error::try_reserve(&mut self.agents, count, "crowd agents")?;
        crate::error::try_reserve(&mut self.made_at, count, "crowd agents")?;
        crate::error::try_reserve(&mut self.group, count, "crowd agents")?;
        // (per agent only in a file with characters)
        if !self.characters.items.is_empty() {
            crate::error::try_reserve(&mut self.character_of, count, "crowd agents")?;
        }
        let mut r = ChaCha8Rng::seed_from_u64(draws.seed);
        for k in 0..count {
            let d = draws.draw(k, &mut r);
            let path = self.path_index(d.path).map_err(here)?;
            let duration = if draws.by_speed {
                self.for_speed(path, d.timing).map_err(here)?
            } else {
                d.timing
            };
            let profile = self.profile(d.profile).map_err(here)?;
            // (drawn after the rest: an emitter's other draws do not change
            // with a character)
            let ch = character
                .as_ref()
                .map(|m| self.character_on(m.draw(&mut r), path))
                .transpose()
                .map_err(here)?;
            if !self.characters.items.is_empty() {
                self.character_of.push(ch);
            }
            self.agents.push(Agent {
                path,
                profile,
                start: d.start,
                duration,
                loop_mode,
                offset: d.offset,
            });
            self.made_at.push(base);
            self.group.push(this_group);
        }
        Ok(())
    }

    /// A particle emitter's attribute tracks, in the order of the file's
    /// attributes (new names added to it, `None` where it has none).
    fn particle_attributes(&mut self, attrs: &[(String, &RawValue)]) -> Result<GroupTracks> {
        let mut tracks: Vec<Option<Track>> = vec![None; self.attributes.len()];
        let mut places: Vec<Option<LineColumn>> = vec![None; self.attributes.len()];
        for (name, raw) in attrs {
            let reserved = ["frame", "t", "agent", "alive"].contains(&name.as_str())
                || ["position", "heading"]
                    .iter()
                    .any(|c| name == c || name.starts_with(&format!("{c}.")));
            if reserved {
                return Err(self.cx.at(
                    offset_of(self.src, raw),
                    format!(
                        "attribute '{name}': a name of the crowd table's own columns (frame, t, agent, position, heading, alive)"
                    ),
                    None,
                ));
            }
            let (t, place) = json::channel(self.cx, name, raw)?;
            // what the f32 engines (the GPU's dispatch, the table) hold:
            // refused at the key, naming the attribute
            let packs = crate::bake::Baker::new(
                vec![crate::bake::BakeChannel::track(&t)],
                crate::bake::Device::Cpu,
            );
            if let Err(e) = packs {
                let key = e.at().and_then(|a| a.key);
                let (line, column) = key.and_then(|k| place.1.get(k).copied()).unwrap_or(place.0);
                return Err(Error::File {
                    file: self.cx.file().to_owned(),
                    line,
                    column,
                    message: format!("attribute '{name}': {e}"),
                    inner: Some(Box::new(e)),
                });
            }
            let k = match self.attributes.iter().position(|a| &a.name == name) {
                Some(k) if self.attributes[k].dim != t.dim() => {
                    return Err(self.cx.at(
                        offset_of(self.src, raw),
                        format!(
                            "attribute '{name}': {} components, {} in an earlier emitter",
                            t.dim(),
                            self.attributes[k].dim
                        ),
                        None,
                    ));
                }
                Some(k) => k,
                None => {
                    self.attributes.push(Attribute {
                        name: name.clone(),
                        dim: t.dim(),
                    });
                    for g in &mut self.groups {
                        g.push(None);
                    }
                    for (_, p) in &mut self.places {
                        p.push(None);
                    }
                    tracks.push(None);
                    places.push(None);
                    self.attributes.len() - 1
                }
            };
            tracks[k] = Some(t);
            places[k] = Some(place.0);
        }
        Ok((tracks, places))
    }

    /// The crowd: `up`, tables and Newton steps, every agent validated
    /// (an agent's error at the agent or its emitter, a path's at the
    /// path).
    fn finish(
        self,
        up: Option<[f64; 3]>,
        table: Option<TableSize>,
        newton: Option<u32>,
    ) -> Result<CrowdFile> {
        let cx = self.cx;
        let up = up.map(DVec3::from_array).unwrap_or(DVec3::Y);
        if !(up.is_finite() && up.length() > 0.0 && up.normalize().as_vec3().is_finite()) {
            return Err(cx.at(
                0,
                format!("up {up}: expected a finite, non-zero vector"),
                None,
            ));
        }
        let (made_at, path_at, index) = (&self.made_at, &self.path_at, &self.paths.index);
        let names = &self.paths.names;
        let speeds = &self.speeds;
        let crowd = Crowd::with_table(
            self.paths.items,
            self.profiles.items,
            self.agents,
            table.unwrap_or(TableSize::Fixed(Crowd::DEFAULT_TABLE)),
            newton.unwrap_or(Crowd::DEFAULT_NEWTON),
        )
        .and_then(|c| c.with_up(up))
        .and_then(|c| {
            // agents with an offset and a speed: their own lanes' lengths
            // over it (the lanes are the crowd's, fixed by its offsets)
            if !speeds.iter().any(|&(i, _)| c.agents()[i].offset != 0.0) {
                return Ok(c);
            }
            let mut agents = c.agents().to_vec();
            for &(i, speed) in speeds {
                if agents[i].offset != 0.0 {
                    agents[i].duration =
                        Crowd::duration_of(c.lane_length(i), speed).map_err(|why| {
                            Error::BadAgent {
                                agent: i,
                                why: format!("path '{}': {why}", names[agents[i].path as usize]),
                            }
                        })?;
                }
            }
            c.with_agents(agents)
        })
        .map_err(|e| {
            let at = match &e {
                Error::BadAgent { agent, .. } => made_at.get(*agent).copied(),
                _ => e
                    .at()
                    .and_then(|a| index.get(&a.channel))
                    .map(|&i| path_at[i as usize]),
            };
            cx.at(at.unwrap_or(0), e.to_string(), Some(e))
        })?;
        let characters = CrowdCharacters {
            characters: self.characters.items,
            of_agent: if self.character_of.iter().any(Option::is_some) {
                self.character_of
            } else {
                vec![]
            },
        };
        // a phase of more cycles a leg than f32 counts would lose every digit
        for (i, c) in characters.of_agent.iter().enumerate() {
            let Some(_) = c else { continue };
            let k = characters.constants(&crowd, i);
            if !(k.cycles_per_leg < (1u64 << 24) as f64 && (k.mean_speed as f32).is_finite()) {
                return Err(cx.at(
                    made_at[i],
                    format!(
                        "agent {i}: its lane's {} length units over the stride {} are {:e} cycles a leg, past 2^24: the clip's phase would lose every digit",
                        crowd.lane_length(i),
                        k.stride,
                        k.cycles_per_leg
                    ),
                    None,
                ));
            }
        }
        if characters.any() && !self.groups.is_empty() {
            return Err(cx.at(
                0,
                "characters and particles do not mix in one crowd file".into(),
                None,
            ));
        }
        Ok(CrowdFile {
            characters,
            crowd,
            paths: self.paths.names,
            profiles: self.profiles.names,
            attributes: self.attributes,
            group: self.group,
            groups: self.groups,
            source: Some(Source {
                file: cx.file().to_owned(),
                groups: self.places,
            }),
        })
    }
}
