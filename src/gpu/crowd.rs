//! Crowds on the GPU: paths, tables, profiles and agents uploaded once; one
//! dispatch per chunk and frame evaluates every agent (`crowd` in
//! `shaders/sample.wgsl`).

use super::{
    ChunkIndices, Gpu, GpuBatch, GpuOutput, GpuProfiles, GpuTables, Kernel, OutputChunk, Stage,
    partition, pieces, workgroups,
};
use crate::crowd::Crowd;
use crate::error::Result;
use crate::packed::batch::Samples;
use crate::packed::layout::{PackedAgent, PackedFrame, PackedParams, param_flags};
use std::sync::{Arc, Mutex};

/// A crowd kept on the GPU ([`Gpu::upload_crowd`]): paths, tables,
/// profiles and agents, and (after the first [`Gpu::crowd_frame`]) the
/// frame's outputs, parameters, bind groups and staging buffers, which
/// every later frame reuses.
pub struct GpuCrowd {
    /// The paths.
    pub batch: GpuBatch,
    /// Their arc-length tables.
    pub tables: GpuTables,
    profiles: GpuProfiles,
    /// One per dispatch: the table chunk, the agents' buffer (each pass has
    /// its own), and where their results go.
    passes: Vec<CrowdPass>,
    /// The frame time, rewritten for each frame.
    frame: wgpu::Buffer,
    resident: Option<Resident>,
    agents: usize,
    newton: u32,
    /// The crowd's up vector, as uploaded.
    up: [f32; 4],
}

/// One dispatch of a resident frame: its pipeline, parameters, bind group
/// and workgroup grid.
struct ResidentPass {
    kernel: Kernel,
    params: wgpu::Buffer,
    bind: wgpu::BindGroup,
    groups: [u32; 2],
}

struct CrowdPass {
    table_chunk: usize,
    agents: wgpu::Buffer,
    indices: ChunkIndices,
}

/// What [`Gpu::crowd_frame`] keeps from frame to frame.
struct Resident {
    heading: bool,
    output: GpuOutput,
    passes: Vec<ResidentPass>,
    /// Two sets of staging buffers, so that one frame can be read while
    /// the next is computed and copied.
    staging: [Vec<wgpu::Buffer>; 2],
    /// Frames submitted with their readback, oldest first (at most two).
    pending: std::collections::VecDeque<Pending>,
}

/// A frame whose results are being copied to staging set `slot`.
struct Pending {
    slot: usize,
    heading: bool,
    lens: Vec<u64>,
    status: Arc<Mutex<Vec<String>>>,
    index: wgpu::SubmissionIndex,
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
    /// The outputs of the last [`Gpu::crowd_frame`] (positions; headings as
    /// the derivatives when asked), on the GPU: bind them as vertex or
    /// storage buffers to draw without a readback. `None` before the first.
    pub fn frame_output(&self) -> Option<&GpuOutput> {
        self.resident.as_ref().map(|r| &r.output)
    }
}

impl Gpu {
    /// Uploads a crowd (its up vector with it), builds its tables on the GPU, compiles the frame
    /// pipeline and waits for all of it (so that the time this call takes
    /// is the set-up's, and frame 1 pays for nothing more).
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
        let mut passes = vec![];
        for (g, mut local, order) in parts {
            let base = batch.chunks[tables.chunks[g].batch_chunk].tracks.start as u32;
            for a in local.iter_mut() {
                a.track -= base;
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
        let frame = self.buffer_init(
            "frame",
            bytemuck::bytes_of(&crowd.frame(0.0)),
            wgpu::BufferUsages::UNIFORM,
        )?;
        // the frame pipelines are compiled here, not in frame 1
        for rotations in [false, true] {
            if batch.chunks.iter().any(|c| c.rotations == rotations) {
                self.pipeline(Kernel::new(Stage::Crowd, rotations))?;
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
            up: crowd.up().as_vec3().extend(0.0).to_array(),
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
        for p in &gc.passes {
            let base = gc.batch.chunks[gc.tables.chunks[p.table_chunk].batch_chunk]
                .tracks
                .start as u32;
            let local: Vec<PackedAgent> = match &p.indices {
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
                .write_buffer(&p.agents, 0, bytemuck::cast_slice(&local));
        }
        self.take_error()
    }

    /// Every agent at `time` into new output buffers: positions, and
    /// headings as the derivatives (unit tangents in the direction of
    /// travel). Results stay on the GPU. For frame after frame,
    /// [`Gpu::crowd_frame`] reuses its buffers and bind groups instead.
    ///
    /// Errors: a time that is not finite or past
    /// [`crate::packed::layout::MAX_TIME`] (as [`Crowd::eval_cpu`] answers),
    /// [`crate::Error::OutOfMemory`], [`crate::Error::Gpu`].
    pub fn crowd(&self, crowd: &GpuCrowd, time: f64, heading: bool) -> Result<GpuOutput> {
        crate::crowd::check_frame_time(time)?;
        self.check_output(crowd.agents, heading)?;
        self.queue.write_buffer(
            &crowd.frame,
            0,
            bytemuck::bytes_of(&PackedFrame::new(time, crowd.up)),
        );
        let mut out = GpuOutput {
            chunks: vec![],
            len: crowd.agents,
            derivative: heading,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        for p in &crowd.passes {
            let tc = &crowd.tables.chunks[p.table_chunk];
            let chunk = &crowd.batch.chunks[tc.batch_chunk];
            out.chunks.push(self.sample_stage(
                &mut enc,
                Stage::Crowd,
                (chunk, tc, crowd.tables.entries, &crowd.profiles),
                (&p.agents, Some(&crowd.frame)),
                (heading, crowd.newton),
                p.indices.clone(),
            )?);
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Every agent at `time` into the crowd's own outputs
    /// ([`GpuCrowd::frame_output`]), built on the first call and reused:
    /// the frame time and (when `heading` changes) the parameters are
    /// written with `queue.write_buffer`, and the frame is one submission of
    /// one dispatch per pass. Nothing is read back ([`Gpu::read_frame`]);
    /// the call returns once the work is submitted.
    ///
    /// Errors: as [`Gpu::crowd`].
    pub fn crowd_frame(&self, crowd: &mut GpuCrowd, time: f64, heading: bool) -> Result<()> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.encode_frame(crowd, &mut enc, time, heading)?;
        self.submit(enc)
    }

    /// [`Gpu::crowd_frame`] with the frame's readback in the same
    /// submission: the results are copied to one of two staging sets and
    /// mapped when the GPU is done, and [`Gpu::read_frame`] returns them
    /// (oldest first). So a loop that submits frame n + 1 before reading
    /// frame n keeps the GPU busy while the host copies. At most two frames
    /// may wait to be read.
    ///
    /// Errors: as [`Gpu::crowd_frame`]; [`crate::Error::Usage`] when two
    /// frames already wait.
    pub fn crowd_frame_readback(
        &self,
        crowd: &mut GpuCrowd,
        time: f64,
        heading: bool,
    ) -> Result<()> {
        if crowd
            .resident
            .as_ref()
            .is_some_and(|r| r.pending.len() >= 2)
        {
            return Err(crate::Error::Usage(
                "two crowd frames already wait to be read: call read_frame first".into(),
            ));
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.encode_frame(crowd, &mut enc, time, heading)?;
        let Some(res) = crowd.resident.as_mut() else {
            return Ok(());
        };
        let slot = match res.pending.front() {
            Some(p) => 1 - p.slot,
            None => 0,
        };
        let bufs = super::buffers::output_buffers(&res.output, heading);
        let lens: Vec<u64> = bufs.iter().map(|b| b.1).collect();
        self.stage_copies(&mut enc, &bufs, &mut res.staging[slot])?;
        let index = self.queue.submit([enc.finish()]);
        self.take_error()?;
        let status = super::buffers::start_maps(&res.staging[slot], &lens);
        res.pending.push_back(Pending {
            slot,
            heading,
            lens,
            status,
            index,
        });
        Ok(())
    }

    /// Records every agent at `time` into `encoder`, the application's
    /// own, without submitting it: the compute passes that write the
    /// crowd's outputs ([`GpuCrowd::frame_output`]), so that the
    /// application's render pass that reads them can follow in the same
    /// encoder and submission (passes in one encoder run in order). The
    /// resident resources are built on the first call; the frame time
    /// (and, when `heading` changes, the parameters) go in with
    /// `queue.write_buffer`, which takes effect at the start of the next
    /// `queue.submit`: record one frame per submission (a second frame in
    /// the same encoder would see the second time). On a device of the
    /// application's ([`Gpu::from_device`]) the encoder is one of that
    /// device's. [`Gpu::crowd_frame`] is this and a submit.
    ///
    /// Errors: as [`Gpu::crowd`].
    pub fn encode_frame(
        &self,
        crowd: &mut GpuCrowd,
        encoder: &mut wgpu::CommandEncoder,
        time: f64,
        heading: bool,
    ) -> Result<()> {
        crate::crowd::check_frame_time(time)?;
        if crowd.resident.is_none() {
            crowd.resident = Some(self.resident(crowd, heading)?);
        }
        let newton = crowd.newton;
        let Some(res) = crowd.resident.as_mut() else {
            return Err(crate::Error::Gpu("no frame resources".into()));
        };
        if res.heading != heading {
            for (rp, p) in res.passes.iter().zip(&crowd.passes) {
                let tc = &crowd.tables.chunks[p.table_chunk];
                let params = crowd_params(
                    p.indices.len(),
                    &crowd.tables,
                    tc.local_first,
                    heading,
                    newton,
                );
                self.queue
                    .write_buffer(&rp.params, 0, bytemuck::bytes_of(&params));
            }
            res.heading = heading;
            res.output.derivative = heading;
        }
        self.queue.write_buffer(
            &crowd.frame,
            0,
            bytemuck::bytes_of(&PackedFrame::new(time, crowd.up)),
        );
        self.record_frame(encoder, res, None)
    }

    /// Records the dispatches of a resident frame; with `timestamps`, the
    /// first pass's start and the last one's end are written to query 0
    /// and 1 of the set.
    fn record_frame(
        &self,
        enc: &mut wgpu::CommandEncoder,
        res: &Resident,
        timestamps: Option<&wgpu::QuerySet>,
    ) -> Result<()> {
        let n = res.passes.len();
        for (i, rp) in res.passes.iter().enumerate() {
            let ts = timestamps.map(|q| wgpu::ComputePassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: (i == 0).then_some(0),
                end_of_pass_write_index: (i + 1 == n).then_some(1),
            });
            Self::record(enc, self.pipeline(rp.kernel)?, &rp.bind, rp.groups, ts);
        }
        Ok(())
    }

    /// Times [`Gpu::crowd_frame`] at `time`: `repeats` frames, the best
    /// kernel time from timestamps (None without them) and the best wall
    /// time from submit to done.
    ///
    /// Errors: as [`Gpu::crowd_frame`].
    pub fn time_crowd(
        &self,
        crowd: &mut GpuCrowd,
        time: f64,
        heading: bool,
        repeats: usize,
    ) -> Result<super::GpuTiming> {
        self.crowd_frame(crowd, time, heading)?;
        self.wait()?;
        let Some(res) = crowd.resident.as_ref() else {
            return Err(crate::Error::Gpu("no frame resources".into()));
        };
        self.time_recorded(repeats, |enc, q| self.record_frame(enc, res, q))
    }

    /// The oldest frame submitted with [`Gpu::crowd_frame_readback`] and not
    /// yet read; when there is none, the last [`Gpu::crowd_frame`], copied
    /// back now. Staging buffers are kept in the crowd (allocated on the
    /// first read, reused after).
    ///
    /// Errors: [`crate::Error::Gpu`] (also when no frame was computed),
    /// [`crate::Error::HostMemory`].
    pub fn read_frame(&self, crowd: &mut GpuCrowd) -> Result<Samples> {
        let Some(res) = crowd.resident.as_mut() else {
            return Err(crate::Error::Gpu(
                "read_frame before any crowd_frame".into(),
            ));
        };
        if let Some(p) = res.pending.pop_front() {
            let bytes =
                self.finish_maps(&res.staging[p.slot], &p.lens, &p.status, Some(p.index))?;
            return super::buffers::assemble(&res.output, p.heading, &bytes);
        }
        self.read_with(&res.output, &mut res.staging[0])
    }

    /// The frame resources of `crowd`: outputs (with room for headings),
    /// parameters and one bind group per pass.
    fn resident(&self, crowd: &GpuCrowd, heading: bool) -> Result<Resident> {
        self.check_output(crowd.agents, true)?;
        let mut output = GpuOutput {
            chunks: vec![],
            len: crowd.agents,
            derivative: heading,
        };
        let mut passes = vec![];
        for p in &crowd.passes {
            let tc = &crowd.tables.chunks[p.table_chunk];
            let chunk = &crowd.batch.chunks[tc.batch_chunk];
            let n = p.indices.len();
            let (values, derivs) = self.out_buffers(n, true)?;
            let params = crowd_params(n, &crowd.tables, tc.local_first, heading, crowd.newton);
            let pbuf = self.params_buffer(params)?;
            let bufs = self.sample_bindings(
                (chunk, tc, &crowd.profiles),
                (&p.agents, Some(&crowd.frame)),
                (&values, derivs.as_ref()),
            );
            let bind = self.bind(&self.sample_layout, &pbuf, &bufs);
            passes.push(ResidentPass {
                kernel: Kernel::new(Stage::Crowd, chunk.rotations),
                params: pbuf,
                bind,
                groups: workgroups(n, false),
            });
            output.chunks.push(OutputChunk {
                values,
                derivs,
                indices: p.indices.clone(),
            });
        }
        self.take_error()?;
        Ok(Resident {
            heading,
            output,
            passes,
            staging: [vec![], vec![]],
            pending: Default::default(),
        })
    }
}

/// The parameters of a crowd dispatch of `n` agents.
fn crowd_params(
    n: usize,
    tables: &GpuTables,
    first: usize,
    heading: bool,
    newton: u32,
) -> PackedParams {
    PackedParams {
        count: n as u32,
        first: first as u32,
        samples: tables.entries as u32,
        flags: param_flags(heading, newton),
    }
}
