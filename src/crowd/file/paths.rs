//! The crowd file's `"paths"`: inline keys, or a keyframe file's channel
//! or a glTF node's translation, read once and only inside the folder.

use super::defs::{FileRef, GltfRef, PathProbe};
use super::{Parser, Refs, read_reference};
use crate::error::Result;
use crate::json::{self, offset_of};
use crate::track::Track;
use serde_json::value::RawValue;
use std::path::{Path, PathBuf};

impl Parser<'_> {
    /// `"paths"`: one entry, inline keys or a reference.
    pub(super) fn path(&mut self, name: &str, raw: &RawValue) -> Result<()> {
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
    pub(super) fn resolve(&self, rel: &str) -> std::result::Result<PathBuf, String> {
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
    pub(super) fn read(&self, p: &Path, rel: &str) -> std::result::Result<Vec<u8>, String> {
        match self.refs {
            Refs::Dir(..) => read_reference(p),
            Refs::Files(files) => files
                .get(rel)
                .cloned()
                .ok_or_else(|| format!("'{rel}' is not among the files given")),
        }
    }

    /// A path from a keyframe file's channel.
    pub(super) fn file_path(&mut self, r: &FileRef) -> std::result::Result<Track, String> {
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
    pub(super) fn gltf_path(&mut self, r: &GltfRef) -> std::result::Result<Track, String> {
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
    pub(super) fn model(&mut self, rel: &str) -> std::result::Result<PathBuf, String> {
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
}
