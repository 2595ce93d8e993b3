//! The crowd file's profiles, agents, emitters and particle attributes,
//! and the crowd they make.

use super::defs::MAX_AGENTS;
use super::defs::{AgentDef, EmitterDef, ProfileDef, loop_of};
use super::emit::{emitter_count, emitter_draws};
use super::{Attribute, CrowdFile, GroupTracks, LineColumn, Parser, Source};
use crate::arclen::TableSize;
use crate::crowd::characters::CrowdCharacters;
use crate::crowd::{Agent, Crowd};
use crate::error::{Error, Result};
use crate::json::{self, Entries, offset_of};
use crate::track::Track;
use crate::velocity::Profile;
use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::value::RawValue;

impl Parser<'_> {
    /// `"profiles"`: named profiles, registered when an agent first uses
    /// them.
    pub(super) fn declare_profiles(&mut self, entries: Option<&Entries>) -> Result<()> {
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
    pub(super) fn profile(&mut self, name: &str) -> std::result::Result<u32, String> {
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
    pub(super) fn path_index(&self, name: &str) -> std::result::Result<u32, String> {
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
    pub(super) fn for_speed(&mut self, path: u32, speed: f64) -> std::result::Result<f64, String> {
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
    pub(super) fn agent(&mut self, i: usize, raw: &RawValue) -> Result<()> {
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
    pub(super) fn emitter(&mut self, i: usize, raw: &RawValue) -> Result<()> {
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
    pub(super) fn particle_attributes(
        &mut self,
        attrs: &[(String, &RawValue)],
    ) -> Result<GroupTracks> {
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
    pub(super) fn finish(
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
