//! The crowd file's `"characters"`: a skinned glTF walking a clip at the
//! pace of its path, by name on agents and emitters.

use super::Parser;
use super::defs::CharacterDef;
use crate::crowd::characters::{Character, CharacterOptions};
use crate::error::{Error, Result};
use crate::json::offset_of;
use glam::DVec3;
use serde_json::value::RawValue;

impl Parser<'_> {
    /// `"characters"`: one entry, a skin of a glTF file with its gait.
    pub(super) fn character(&mut self, name: &str, raw: &RawValue) -> Result<()> {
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
    pub(super) fn character_index(&self, name: &str) -> std::result::Result<u32, String> {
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
    pub(super) fn character_on(&self, name: &str, path: u32) -> std::result::Result<u32, String> {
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
}
