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

mod agents;
mod characters;
mod defs;
mod dist;
mod emit;
mod paths;

use crate::arclen::{AutoTable, TableSize};
use crate::crowd::characters::{Character, CrowdCharacters};
use crate::crowd::{Agent, Crowd};
use crate::error::{Error, Result};
use crate::json::{self, Ctx, offset_of};
use crate::packed::batch::MAX_GRID_SAMPLES;
use crate::track::Track;
use crate::velocity::Profile;
pub use defs::MAX_AGENTS;
use defs::{EmitterDef, FileDef, Names};
use emit::emitter_count;
use serde_json::value::RawValue;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A particle attribute: a name and its components (1 to 4).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attribute {
    /// Its name (the output's column, or columns `name.x …`).
    pub name: String,
    /// Components.
    pub dim: usize,
}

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
        // (a table of K intervals is a grid of K + 1 samples per path)
        raw => bounded(raw, "table", 1, MAX_GRID_SAMPLES as u64 - 1)?
            .map(|n| TableSize::Fixed(n as usize)),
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
