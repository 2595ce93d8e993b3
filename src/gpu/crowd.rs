//! Crowds on the GPU: paths, tables, profiles and agents uploaded once; one
//! dispatch per chunk and frame evaluates every agent (`crowd` in
//! `shaders/sample.wgsl`).

use super::{ChunkIndices, Gpu, GpuBatch, GpuOutput, GpuProfiles, GpuTables, partition, pieces};
use crate::crowd::Crowd;
use crate::error::Result;
use crate::packed::layout::{PackedAgent, PackedFrame, split};

/// A crowd kept on the GPU ([`Gpu::upload_crowd`]).
pub struct GpuCrowd {
    /// The paths.
    pub batch: GpuBatch,
    /// Their arc-length tables.
    pub tables: GpuTables,
    profiles: GpuProfiles,
    /// Per table chunk: its index, the agents' buffer, their count and where
    /// their results go.
    groups: Vec<(usize, wgpu::Buffer, usize, ChunkIndices)>,
    agents: usize,
    newton: u32,
}

impl GpuCrowd {
    /// Number of agents.
    pub fn len(&self) -> usize {
        self.agents
    }
    /// Whether there are no agents.
    pub fn is_empty(&self) -> bool {
        self.agents == 0
    }
}

impl Gpu {
    /// Uploads a crowd and builds its tables on the GPU.
    ///
    /// Errors: [`crate::Error::OutOfMemory`], [`crate::Error::Gpu`].
    pub fn upload_crowd(&self, crowd: &Crowd) -> Result<GpuCrowd> {
        let batch = self.upload(crowd.batch())?;
        let tables = self.build_tables(&batch, crowd.table_size())?;
        let profiles = self.upload_profiles(crowd.profiles())?;
        let ranges: Vec<std::ops::Range<usize>> =
            tables.chunks.iter().map(|c| c.tracks.clone()).collect();
        let parts = partition(
            &ranges,
            crowd.gpu_agents(),
            |_, _| {},
            |a: &PackedAgent| a.track as usize,
        );
        let mut groups = vec![];
        for (g, mut local, order) in parts {
            let base = batch.chunks[tables.chunks[g].batch_chunk].tracks.start as u32;
            for a in local.iter_mut() {
                a.track -= base;
            }
            let usage = wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST;
            let buf = self.buffer_init("agents", bytemuck::cast_slice(&local), usage)?;
            groups.push((g, buf, local.len(), order));
        }
        Ok(GpuCrowd {
            batch,
            tables,
            profiles,
            groups,
            agents: crowd.agents().len(),
            newton: crowd.newton(),
        })
    }

    /// Re-uploads the agents of `crowd` (after [`Crowd::rephase`] or other
    /// changes to starts, durations, profiles or loop modes; the paths must
    /// be the ones uploaded).
    ///
    /// Errors: [`crate::Error::BadAgent`] when the agent count changed.
    pub fn update_agents(&self, gc: &GpuCrowd, crowd: &Crowd) -> Result<()> {
        if crowd.agents().len() != gc.agents {
            return Err(crate::Error::BadAgent {
                agent: crowd.agents().len(),
                why: format!("the uploaded crowd has {} agents", gc.agents),
            });
        }
        let all = crowd.gpu_agents();
        for (g, buf, _, order) in &gc.groups {
            let base = gc.batch.chunks[gc.tables.chunks[*g].batch_chunk]
                .tracks
                .start as u32;
            let local: Vec<PackedAgent> = match order {
                ChunkIndices::Range(r) => all[r.clone()].to_vec(),
                ChunkIndices::List(l) => l.iter().map(|&i| all[i as usize]).collect(),
            }
            .into_iter()
            .map(|a| PackedAgent {
                track: a.track - base,
                ..a
            })
            .collect();
            self.queue
                .write_buffer(buf, 0, bytemuck::cast_slice(&local));
        }
        self.take_error()
    }

    /// Every agent at `time`: positions, and headings as the derivatives
    /// (unit tangents in the direction of travel). Results stay on the GPU.
    /// Agent counts beyond one dispatch are split across several.
    ///
    /// Errors: a time that is not finite or past
    /// [`crate::packed::layout::MAX_TIME`] (as [`Crowd::eval_cpu`] answers),
    /// [`crate::Error::OutOfMemory`], [`crate::Error::Gpu`].
    pub fn crowd(&self, crowd: &GpuCrowd, time: f64, heading: bool) -> Result<GpuOutput> {
        crate::crowd::check_frame_time(time)?;
        self.check_output(crowd.agents, heading)?;
        let (time_hi, time_lo) = split(time);
        let frame = PackedFrame {
            time_hi,
            time_lo,
            _pad0: 0.0,
            _pad1: 0.0,
        };
        let fbuf = self.buffer_init(
            "frame",
            bytemuck::bytes_of(&frame),
            wgpu::BufferUsages::UNIFORM,
        )?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: crowd.agents,
            derivative: heading,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        let stride = std::mem::size_of::<PackedAgent>() as u64;
        for (g, agents, count, order) in &crowd.groups {
            let tc = &crowd.tables.chunks[*g];
            let chunk = &crowd.batch.chunks[tc.batch_chunk];
            for (first, n) in pieces(*count, self.limits.max_queries) {
                // this dispatch's agents: the group's buffer, or a copy of a
                // sub-range of it when the group needs several dispatches
                let sub = if n == *count {
                    agents.clone()
                } else {
                    let sub = self.buffer(
                        "agents slice",
                        n as u64 * stride,
                        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    )?;
                    enc.copy_buffer_to_buffer(
                        agents,
                        first as u64 * stride,
                        &sub,
                        0,
                        n as u64 * stride,
                    );
                    sub
                };
                out.chunks.push(self.sample_stage(
                    &mut enc,
                    &self.crowd,
                    (chunk, tc, crowd.tables.entries, &crowd.profiles),
                    (&sub, Some(&fbuf)),
                    (heading, crowd.newton),
                    order.slice(first..first + n),
                )?);
            }
        }
        self.submit(enc)?;
        Ok(out)
    }
}
