//! Clips: named channels, each with its own keys ("a key frame is only key
//! for a subset of parameters").

use crate::error::{Error, Result};
use crate::track::Track;
use glam::DVec4;
use std::collections::BTreeMap;

/// A set of named tracks evaluated together; each channel keeps its own key
/// times, so a key may exist for some channels and not others.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clip {
    channels: BTreeMap<String, Track>,
}

impl Clip {
    /// An empty clip.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a track under its own name. Errors: [`Error::DuplicateChannel`].
    pub fn insert(&mut self, track: Track) -> Result<()> {
        if self.channels.contains_key(track.name()) {
            return Err(Error::DuplicateChannel(track.name().to_owned()));
        }
        self.channels.insert(track.name().to_owned(), track);
        Ok(())
    }

    /// Adds a track (builder style).
    pub fn with(mut self, track: Track) -> Result<Self> {
        self.insert(track)?;
        Ok(self)
    }

    /// The channel of that name.
    pub fn channel(&self, name: &str) -> Option<&Track> {
        self.channels.get(name)
    }

    /// All channels, in name order.
    pub fn channels(&self) -> impl Iterator<Item = &Track> {
        self.channels.values()
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// Whether the clip has no channels.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// The earliest first key and the latest last key over all channels
    /// (`None` for an empty clip).
    pub fn range(&self) -> Option<(f64, f64)> {
        self.channels
            .values()
            .map(Track::range)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// Every channel's value at `t`, in name order; each channel follows its
    /// own extrapolation outside its own keys.
    pub fn eval(&self, t: f64) -> Vec<(&str, DVec4)> {
        self.channels
            .values()
            .map(|c| (c.name(), c.eval(t)))
            .collect()
    }
}
