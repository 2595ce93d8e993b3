//! A crowd onto the GPU: its paths, tables, profiles, lanes and agents
//! uploaded once (a crowd file's particles and characters too), and its
//! agents replaced in place.

use super::{CrowdPass, GpuCrowd, crowd_stage};
use crate::crowd::Crowd;
use crate::crowd::CrowdFile;
use crate::error::Result;
use crate::gpu::dispatch::{partition, pieces};
use crate::gpu::{ChunkIndices, Gpu, Kernel, Stage};
use crate::packed::layout::{PackedAgent, PackedFrame};

impl Gpu {
    /// Uploads a crowd (its up vector with it), builds its tables on the GPU, compiles the frame
    /// pipeline and waits for all of it (so that the time this call takes
    /// is the set-up's, and frame 1 pays for nothing more).
    ///
    /// Errors: [`crate::Error::OutOfMemory`], [`crate::Error::Gpu`].
    pub fn upload_crowd(&self, crowd: &Crowd) -> Result<GpuCrowd> {
        self.upload_agents(crowd, crowd.batch(), crowd.gpu_agents()?, None)
    }

    /// Uploads a crowd file's crowd with its particles: each frame's
    /// instances then carry, after the position and heading, `life` (age or
    /// progress, alive 1 or 0) and every attribute of
    /// [`CrowdFile::attributes`] at the particle's age, evaluated in the
    /// same dispatch from attribute tracks packed with the paths
    /// ([`crate::gpu::GpuInstances`]); [`Gpu::read_frame_particles`] reads them as
    /// [`CrowdFile::particles_at`] gives them on the host. Without
    /// particles, [`Gpu::upload_crowd`].
    ///
    /// Errors: as [`Gpu::upload_crowd`]; [`crate::Error::Usage`] for more
    /// than 32 attributes, or where the paths and attribute tracks do not
    /// fit one segment chunk of the device (more than
    /// [`crate::gpu::ChunkLimits::max_segments`] segments).
    pub fn upload_crowd_file(&self, cf: &CrowdFile) -> Result<GpuCrowd> {
        if cf.characters.any() {
            let agents = cf.characters.gpu_agents(&cf.crowd)?;
            let mut gc = self.upload_agents(&cf.crowd, cf.crowd.batch(), agents, None)?;
            gc.characters = true;
            self.pipeline(Kernel::new(
                Stage::CrowdCharacters,
                gc.batch.chunks.iter().any(|c| c.rotations),
            ))?;
            return Ok(gc);
        }
        if !cf.has_particles() {
            return self.upload_crowd(&cf.crowd);
        }
        let crowd = &cf.crowd;
        let k = cf.attributes.len();
        if k > 32 {
            return Err(crate::Error::Usage(format!(
                "{k} particle attributes: the GPU carries at most 32"
            )));
        }
        // a global polynomial is not cubic segments: refused at its place
        // in the file where the file is known
        for (g, group) in cf.groups.iter().enumerate() {
            for (j, t) in group.iter().enumerate() {
                let Some(t) = t.as_ref().filter(|t| !t.interpolation().is_piecewise()) else {
                    continue;
                };
                let m = format!(
                    "attribute '{}': {} interpolation is a global polynomial, not cubic segments; the GPU's frames take piecewise attributes (or run on the CPU: --device cpu)",
                    cf.attributes[j].name,
                    t.interpolation().name()
                );
                return Err(cf
                    .source
                    .as_ref()
                    .and_then(|s| s.at(g, j, m.clone()))
                    .unwrap_or(crate::Error::Usage(m)));
            }
        }
        // the paths, then each emitter's attribute tracks in order
        let mut tracks: Vec<&crate::Track> = crowd.paths().iter().collect();
        let mut first = vec![];
        let mut mask = vec![];
        for g in &cf.groups {
            first.push(tracks.len() as u32);
            let mut m = 0u32;
            for (j, t) in g.iter().enumerate() {
                if let Some(t) = t {
                    tracks.push(t);
                    m |= 1 << j;
                }
            }
            mask.push(m);
        }
        let batch = crate::packed::batch::Batch::from_tracks(tracks)?;
        if batch.segment_chunks(self.limits.max_segments).len() > 1 {
            return Err(crate::Error::Usage(format!(
                "the crowd's paths and particle attributes have {} segments, more than one chunk of this device ({}): particle attributes need them in one",
                batch.segments.len(),
                self.limits.max_segments
            )));
        }
        let mut agents = crowd.gpu_agents()?;
        for (a, g) in agents.iter_mut().zip(&cf.group) {
            if let Some(g) = g {
                a.loop_mode = crate::packed::layout::LOOP_LIFE;
                a.attr_first = first[*g as usize];
                a.attr_mask = mask[*g as usize];
            }
        }
        let dims = cf.attributes.iter().map(|a| a.dim).collect();
        self.upload_agents(crowd, &batch, agents, Some(dims))
    }

    /// [`Gpu::upload_crowd`] of `agents` over `batch` (the crowd's paths
    /// first), with particle attributes of these dimensions when `Some`.
    fn upload_agents(
        &self,
        crowd: &Crowd,
        batch: &crate::packed::batch::Batch,
        agents: Vec<PackedAgent>,
        attributes: Option<Vec<usize>>,
    ) -> Result<GpuCrowd> {
        let batch = self.upload(batch)?;
        // the paths' tables as the crowd chose them; the particle attribute
        // tracks after them are evaluated, never inverted: one interval
        let mut intervals = crowd.table_intervals().to_vec();
        intervals.resize(batch.host.len(), 1);
        // the lanes' turning, laid out as the tables (no turning and no
        // narrowing past the paths), after each chunk's tables in its
        // binding (the stage keeps to WebGPU's default 8 storage buffers)
        let mut all_turns = crowd.turns().to_vec();
        let entries: usize = intervals.iter().map(|k| k + 1).sum();
        all_turns.resize(entries, [[0.0, 0.0, 1.0, 0.0]; 2]);
        let (corrections, starts) = lane_starts(crowd, batch.host.len());
        let lanes = crate::gpu::arclen::CrowdLanes {
            turns: &all_turns,
            corrections,
            starts: &starts,
        };
        let tables = self.build_tables_with(&batch, &intervals, Some(lanes))?;
        let profiles = self.upload_profiles(crowd.profiles())?;
        let ranges: Vec<std::ops::Range<usize>> =
            tables.chunks.iter().map(|c| c.tracks.clone()).collect();
        let parts = partition(
            &ranges,
            agents,
            |_, _| {},
            |a: &PackedAgent| a.track as usize,
        );
        let mut passes = vec![];
        for (g, mut local, order) in parts {
            let base = batch.chunks[tables.chunks[g].batch_chunk].tracks.start as u32;
            for a in local.iter_mut() {
                a.track -= base;
                a.attr_first = a.attr_first.saturating_sub(base);
                a.lane_base = local_lane_base(a.lane_base, &tables.chunks[g], &starts);
            }
            let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
            for (first, n) in pieces(local.len(), self.limits.max_queries) {
                let bytes = bytemuck::cast_slice(&local[first..first + n]);
                passes.push(CrowdPass {
                    table_chunk: g,
                    agents: self.buffer_init("agents", bytes, usage)?,
                    indices: order.slice(first..first + n),
                });
            }
        }
        let up = crowd.up().as_vec3().extend(0.0).to_array();
        let k = attributes.as_ref().map(|d| d.len() as u32);
        let frame = self.buffer_init(
            "frame",
            bytemuck::bytes_of(&PackedFrame::with_attributes(0.0, up, k)),
            wgpu::BufferUsages::UNIFORM,
        )?;
        // the frame pipelines are compiled here, not in frame 1
        for rotations in [false, true] {
            if batch.chunks.iter().any(|c| c.rotations == rotations) {
                self.pipeline(Kernel::new(crowd_stage(attributes.is_some()), rotations))?;
            }
        }
        self.wait()?;
        Ok(GpuCrowd {
            batch,
            tables,
            profiles,
            passes,
            frame,
            resident: None,
            agents: crowd.agents().len(),
            newton: crowd.newton(),
            up,
            attributes,
            characters: false,
        })
    }

    /// Re-uploads the agents of `crowd` (after [`Crowd::rephase`] or other
    /// changes to starts, durations, profiles or loop modes; the paths and
    /// the offsets must be the ones uploaded: the lanes' tables were made
    /// for those, and are not uploaded again).
    ///
    /// Errors: [`crate::Error::BadAgent`] when the agent count changed,
    /// [`crate::Error::Usage`] for a crowd with particles.
    pub fn update_agents(&self, gc: &GpuCrowd, crowd: &Crowd) -> Result<()> {
        if gc.attributes.is_some() || gc.characters {
            return Err(crate::Error::Usage(
                "a crowd with particles or characters is uploaded again with upload_crowd_file"
                    .into(),
            ));
        }
        if crowd.agents().len() != gc.agents {
            return Err(crate::Error::BadAgent {
                agent: crowd.agents().len(),
                why: format!("the uploaded crowd has {} agents", gc.agents),
            });
        }
        let all = crowd.gpu_agents()?;
        let (_, starts) = lane_starts(crowd, gc.batch.host.len());
        for p in &gc.passes {
            let tc = &gc.tables.chunks[p.table_chunk];
            let base = gc.batch.chunks[tc.batch_chunk].tracks.start as u32;
            let local: Vec<PackedAgent> = match &p.indices {
                ChunkIndices::Range(r) => all[r.clone()].to_vec(),
                ChunkIndices::List(l) => l.iter().map(|&i| all[i as usize]).collect(),
            }
            .into_iter()
            .map(|a| PackedAgent {
                track: a.track - base,
                lane_base: local_lane_base(a.lane_base, tc, &starts),
                ..a
            })
            .collect();
            self.queue
                .write_buffer(&p.agents, 0, bytemuck::cast_slice(&local));
        }
        self.take_error()
    }
}

/// A crowd's narrowed lanes' corrections and where each of `tracks`
/// tracks' start (the paths' from [`Crowd::lane_corrections`], none for
/// the tracks after them), one more than the tracks.
fn lane_starts(crowd: &Crowd, tracks: usize) -> (&[f32], Vec<usize>) {
    let (values, starts) = crowd.lane_corrections();
    let mut all = starts.to_vec();
    let end = all.last().copied().unwrap_or(0);
    let len = all.len().max(tracks + 1);
    all.resize(len, end);
    (values, all)
}

/// An agent's first lane correction in its table chunk's binding: after
/// the chunk's tables (`len`) and lanes (8 `len`), less the corrections of
/// the tracks before the chunk's (wrapping where the agent has none: it is
/// never read then).
fn local_lane_base(global: u32, chunk: &crate::gpu::TableChunk, starts: &[usize]) -> u32 {
    let first = starts[chunk.tracks.start] as u32;
    global
        .wrapping_sub(first)
        .wrapping_add(9 * chunk.len as u32)
}
