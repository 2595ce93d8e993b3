//! Stage `shaders/eval.wgsl` (mirror `cpu/eval.rs`) and `shaders/bezier.wgsl` (mirror `cpu/bezier.rs`): grid, queries, curve points.

use super::*;

impl Gpu {
    /// Every track of `batch` at `samples` evenly spaced times over its keys
    /// ([`Batch::grid_time`]; the last sample is exactly the last key),
    /// track-major (result `j * samples + k`). Results stay on the GPU.
    /// An empty batch or `samples == 0` gives an empty output.
    ///
    /// Errors: [`Error::TooManySamples`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn grid(&self, batch: &GpuBatch, samples: usize, derivative: bool) -> Result<GpuOutput> {
        let steps = batch.host.grid_steps(samples)?;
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
        for chunk in &batch.chunks {
            let step_buf = self.chunk_steps(&steps, chunk)?;
            let total = chunk.tracks.len() * samples;
            let base = chunk.tracks.start * samples;
            for (first, count) in pieces(total, self.limits.max_queries) {
                out.chunks.push(self.dispatch_results(
                    &mut enc,
                    &self.grid,
                    [&chunk.track_buf, &chunk.segment_buf, &step_buf],
                    (count, first, samples),
                    derivative,
                    grid_threads(count),
                    ChunkIndices::Range(base + first..base + first + count),
                )?);
            }
        }
        self.submit(enc)?;
        Ok(out)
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
                let qbuf = self.buffer_init(
                    "queries",
                    bytemuck::cast_slice(&local[first..first + count]),
                    wgpu::BufferUsages::STORAGE,
                )?;
                out.chunks.push(self.dispatch_results(
                    &mut enc,
                    &self.query,
                    [&chunk.track_buf, &chunk.segment_buf, &qbuf],
                    (count, 0, 0),
                    derivative,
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
            let qbuf = self.buffer_init(
                "curve queries",
                bytemuck::cast_slice(&queries[first..first + count]),
                wgpu::BufferUsages::STORAGE,
            )?;
            out.chunks.push(self.dispatch_results(
                &mut enc,
                &self.bezier,
                [&curves.curves, &curves.points, &qbuf],
                (count, 0, 0),
                derivative,
                count,
                ChunkIndices::Range(first..first + count),
            )?);
        }
        self.submit(enc)?;
        Ok(out)
    }
}
