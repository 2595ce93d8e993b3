//! Particles: agents of a crowd file that live for their duration, and the
//! attributes (size, colour, …) they carry over their age.

use super::file::CrowdFile;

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
    /// Checks what the fields must agree on when a `CrowdFile` is built by
    /// hand (the parser's are so by construction): a name for every path
    /// and profile, a group entry for every agent, every group an index of
    /// `groups` whose agents play once, every group a track (or `None`)
    /// for each of `attributes`, of that attribute's components (1 to 4).
    ///
    /// Errors: [`crate::Error::Usage`] naming the agent, group or
    /// attribute.
    pub fn check(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::Error::Usage(m));
        let c = &self.crowd;
        if self.paths.len() != c.paths().len() || self.profiles.len() != c.profiles().len() {
            return bad(format!(
                "{} path names and {} profile names for {} paths and {} profiles",
                self.paths.len(),
                self.profiles.len(),
                c.paths().len(),
                c.profiles().len()
            ));
        }
        if self.group.len() != c.agents().len() {
            return bad(format!(
                "{} group entries for {} agents",
                self.group.len(),
                c.agents().len()
            ));
        }
        for (i, (g, a)) in self.group.iter().zip(c.agents()).enumerate() {
            let Some(g) = *g else { continue };
            if g as usize >= self.groups.len() {
                return bad(format!(
                    "agent {i}: particle group {g} of {}",
                    self.groups.len()
                ));
            }
            if a.loop_mode != super::LoopMode::Once {
                return bad(format!(
                    "agent {i}: a particle lives once, not {:?}",
                    a.loop_mode
                ));
            }
        }
        for a in &self.attributes {
            if !(1..=4).contains(&a.dim) {
                return bad(format!(
                    "attribute '{}': {} components (1 to 4)",
                    a.name, a.dim
                ));
            }
        }
        for (g, tracks) in self.groups.iter().enumerate() {
            if tracks.len() != self.attributes.len() {
                return bad(format!(
                    "particle group {g}: {} tracks for {} attributes",
                    tracks.len(),
                    self.attributes.len()
                ));
            }
            for (t, a) in tracks.iter().zip(&self.attributes) {
                if let Some(t) = t.as_ref().filter(|t| t.dim() != a.dim) {
                    return bad(format!(
                        "particle group {g}: attribute '{}' has {} components, its track {}",
                        a.name,
                        a.dim,
                        t.dim()
                    ));
                }
            }
        }
        Ok(())
    }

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
    ///
    /// Errors: [`crate::Error::HostMemory`] where a frame's particles do
    /// not fit (never an abort).
    pub fn particles_at(&self, time: f64) -> crate::Result<Particles> {
        let width: usize = self.attributes.iter().map(|a| a.dim).sum();
        let n = self.crowd.agents().len();
        let mut values = crate::error::try_vec(n.saturating_mul(width), "particle attributes")?;
        values.resize(n * width, f32::NAN);
        let mut out = Particles {
            alive: crate::error::try_vec(n, "particles alive")?,
            values,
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
        Ok(out)
    }
}
