//! Particles: agents of a crowd file that live for their duration, and the
//! attributes (size, colour, …) they carry over their age.

use super::CrowdFile;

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
