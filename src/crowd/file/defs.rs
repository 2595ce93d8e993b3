//! The crowd file's JSON shapes, as serde reads them (`schemas/crowd.schema.json`
//! describes the same), and the name tables the parser fills.

use super::dist::{Dist, Mix};
use crate::crowd::LoopMode;
use crate::json::Entries;
use serde::Deserialize;
use serde_json::value::RawValue;
use std::collections::HashMap;

/// The most agents one crowd file may make (explicit and emitted).
pub const MAX_AGENTS: usize = 1 << 27;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileDef<'a> {
    pub(super) version: u32,
    #[serde(default)]
    pub(super) up: Option<[f64; 3]>,
    #[serde(default)]
    #[serde(borrow)]
    pub(super) table: Option<&'a RawValue>,
    #[serde(borrow)]
    pub(super) newton: Option<&'a RawValue>,
    #[serde(borrow)]
    pub(super) paths: Entries<'a>,
    #[serde(borrow, default)]
    pub(super) profiles: Option<Entries<'a>>,
    #[serde(borrow, default)]
    pub(super) agents: Vec<&'a RawValue>,
    #[serde(borrow, default)]
    pub(super) emitters: Vec<&'a RawValue>,
    #[serde(borrow, default)]
    pub(super) characters: Option<Entries<'a>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CharacterDef {
    pub(super) gltf: String,
    #[serde(default)]
    pub(super) skin: usize,
    pub(super) clip: Option<String>,
    pub(super) stride: Option<f64>,
    pub(super) gait_speed: Option<f64>,
    pub(super) root: Option<String>,
    pub(super) forward: Option<[f64; 3]>,
    pub(super) up: Option<[f64; 3]>,
    pub(super) scale: Option<f64>,
    pub(super) blend: Option<BlendDef>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BlendDef {
    pub(super) clip: String,
    pub(super) from_speed: f64,
    pub(super) to_speed: f64,
}

/// Which kind of path entry: a reference has `file` or `gltf`.
#[derive(Deserialize)]
pub(super) struct PathProbe {
    pub(super) file: Option<serde::de::IgnoredAny>,
    pub(super) gltf: Option<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileRef {
    pub(super) file: String,
    pub(super) channel: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GltfRef {
    pub(super) gltf: String,
    pub(super) animation: String,
    pub(super) node: String,
}

#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum ProfileDef {
    Name(String),
    Points(Vec<[f64; 2]>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AgentDef {
    pub(super) path: String,
    #[serde(default)]
    pub(super) start: f64,
    pub(super) duration: Option<f64>,
    pub(super) speed: Option<f64>,
    pub(super) profile: Option<String>,
    #[serde(rename = "loop")]
    pub(super) loop_mode: Option<String>,
    #[serde(default)]
    pub(super) offset: f64,
    pub(super) character: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EmitterDef<'a> {
    pub(super) path: Mix,
    pub(super) seed: u64,
    pub(super) count: Option<usize>,
    pub(super) rate: Option<f64>,
    pub(super) from: Option<f64>,
    pub(super) until: Option<f64>,
    pub(super) start: Option<Dist>,
    pub(super) duration: Option<Dist>,
    pub(super) speed: Option<Dist>,
    pub(super) offset: Option<Dist>,
    pub(super) profile: Option<Mix>,
    #[serde(rename = "loop")]
    pub(super) loop_mode: Option<String>,
    #[serde(default)]
    pub(super) particles: bool,
    #[serde(borrow, default)]
    pub(super) attributes: Option<Entries<'a>>,
    pub(super) character: Option<Mix>,
}

pub(super) fn loop_of(name: Option<&str>) -> std::result::Result<LoopMode, String> {
    match name.unwrap_or("once") {
        "once" => Ok(LoopMode::Once),
        "loop" => Ok(LoopMode::Loop),
        "ping-pong" => Ok(LoopMode::PingPong),
        other => Err(format!("loop '{other}': expected once, loop or ping-pong")),
    }
}

/// Names to indices, in order of first use.
pub(super) struct Names<T> {
    pub(super) index: HashMap<String, u32>,
    pub(super) names: Vec<String>,
    pub(super) items: Vec<T>,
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
    pub(super) fn add(&mut self, name: &str, item: T) -> u32 {
        let i = self.items.len() as u32;
        self.index.insert(name.to_owned(), i);
        self.names.push(name.to_owned());
        self.items.push(item);
        i
    }
}
