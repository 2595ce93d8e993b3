//! Stage `shaders/eval.wgsl` (mirror `cpu/eval.rs`) and `shaders/bezier.wgsl` (mirror `cpu/bezier.rs`): grid, queries, curve points.

use super::dispatch::{partition, pieces, run_start, runs_per_track};
use super::*;

impl Gpu {
    /// Every track of `batch` at `samples` evenly spaced times over its keys
    /// ([`Batch::grid_time`]; the last sample is exactly the last key),
    /// track-major (result `j * samples + k`). Results stay on the GPU.
    /// An empty batch or `samples == 0` gives an empty output.
    ///
    /// Errors: [`Error::TooManySamples`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn grid(&self, batch: &GpuBatch, samples: usize, derivative: bool) -> Result<GpuOutput> {
        let steps = batch.host.grids(samples)?;
        self.check_output(batch.host.len() * samples, derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: batch.host.len() * samples,
            derivative,
        };
        if samples == 0 {
            return Ok(out);
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        for job in self.grid_jobs(batch, &steps, samples, derivative)? {
            out.chunks.push(self.dispatch_results(
                &mut enc,
                job.kernel,
                [&job.chunk.track_buf, &job.chunk.segment_buf, &job.steps],
                job.params,
                job.outputs.len(),
                job.params.count as usize,
                ChunkIndices::Range(job.outputs),
            )?);
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// The dispatches of a grid of `samples` per track over `batch` in the
    /// current [`Mapping`]: runs of consecutive samples of one track, as
    /// many runs per dispatch as `max_queries` results allow.
    pub(super) fn grid_jobs<'a>(
        &self,
        batch: &'a GpuBatch,
        steps: &[layout::PackedGrid],
        samples: usize,
        derivative: bool,
    ) -> Result<Vec<GridJob<'a>>> {
        let (stage, len) = match self.mapping {
            Mapping::Runs => (Stage::Grid, GRID_RUN),
            Mapping::Lanes => (Stage::GridLanes, STAGED_RUN),
        };
        let mut jobs = vec![];
        if samples == 0 {
            return Ok(jobs);
        }
        for chunk in &batch.chunks {
            let step_buf = self.chunk_steps(steps, chunk)?;
            let runs = chunk.tracks.len() * runs_per_track(samples, len);
            let base = chunk.tracks.start * samples;
            for (first, count) in pieces(runs, (self.limits.max_queries / len).max(1)) {
                let (o0, o1) = (
                    run_start(first, samples, len),
                    run_start(first + count, samples, len),
                );
                jobs.push(GridJob {
                    kernel: Kernel::new(stage, chunk.rotations),
                    chunk,
                    steps: step_buf.clone(),
                    params: PackedParams {
                        count: count as u32,
                        first: first as u32,
                        samples: samples as u32,
                        flags: if derivative { PARAM_DERIVATIVE } else { 0 },
                        ..Default::default()
                    },
                    outputs: base + o0..base + o1,
                });
            }
        }
        Ok(jobs)
    }

    /// Each query's track at its own time (a crowd where every agent is at
    /// its own point), in query order. Results stay on the GPU.
    ///
    /// Errors: those of [`Batch::pack_queries`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn queries(
        &self,
        batch: &GpuBatch,
        queries: &[Query],
        derivative: bool,
    ) -> Result<GpuOutput> {
        let packed = batch.host.pack_queries(queries)?;
        self.check_output(packed.len(), derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: packed.len(),
            derivative,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        let groups: Vec<std::ops::Range<usize>> =
            batch.chunks.iter().map(|c| c.tracks.clone()).collect();
        let parts = partition(
            &groups,
            packed,
            |q: &mut layout::PackedQuery, base| q.track -= base as u32,
            |q| q.track as usize,
        );
        for (g, local, order) in parts {
            let chunk = &batch.chunks[g];
            for (first, count) in pieces(local.len(), self.limits.max_queries) {
                let qbuf = self.storage_of("queries", &local[first..first + count])?;
                out.chunks.push(self.dispatch_results(
                    &mut enc,
                    Kernel::new(Stage::Query, chunk.rotations),
                    [&chunk.track_buf, &chunk.segment_buf, &qbuf],
                    PackedParams::list(count, derivative),
                    count,
                    count,
                    order.slice(first..first + count),
                )?);
            }
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// Any-degree Bezier curves at `(curve, u)` queries by de Casteljau;
    /// derivatives are d/du. Results stay on the GPU.
    ///
    /// Errors: [`Error::BadQuery`], [`Error::NonFiniteQuery`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn curve_points(
        &self,
        curves: &GpuCurves,
        queries: &[PackedCurveQuery],
        derivative: bool,
    ) -> Result<GpuOutput> {
        curves.host.check(queries)?;
        self.check_output(queries.len(), derivative)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: queries.len(),
            derivative,
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (first, count) in pieces(queries.len(), self.limits.max_queries) {
            let qbuf = self.storage_of("curve queries", &queries[first..first + count])?;
            out.chunks.push(self.dispatch_results(
                &mut enc,
                Kernel::new(Stage::Curves, false),
                [&curves.curves, &curves.points, &qbuf],
                PackedParams::list(count, derivative),
                count,
                count,
                ChunkIndices::Range(first..first + count),
            )?);
        }
        self.submit(enc)?;
        Ok(out)
    }
}

/// One dispatch of a grid ([`Gpu::grid_jobs`]).
pub(super) struct GridJob<'a> {
    pub(super) kernel: Kernel,
    pub(super) chunk: &'a TrackChunk,
    pub(super) steps: wgpu::Buffer,
    pub(super) params: PackedParams,
    /// The flat result indices (track-major over the batch) it writes.
    pub(super) outputs: std::ops::Range<usize>,
}
