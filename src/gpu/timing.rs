//! Timing: GPU timestamps of the grid kernel and the copy bandwidth ceiling.

use super::*;

impl Gpu {
    /// Times the grid stage: `repeats` runs of every dispatch of
    /// [`Gpu::grid`] into buffers allocated once. `kernel_s` is the GPU time
    /// of the best run from timestamp queries (None where the adapter has
    /// none); `wall_s` the best wall time around submit and wait.
    pub fn time_grid(&self, batch: &GpuBatch, samples: usize, repeats: usize) -> Result<GpuTiming> {
        let steps = batch.host.grid_steps(samples)?;
        let mut jobs = vec![];
        for chunk in &batch.chunks {
            let step_buf = self.chunk_steps(&steps, chunk)?;
            let total = chunk.tracks.len() * samples;
            for (first, count) in pieces(total, self.limits.max_queries) {
                let (values, _) = self.out_buffers(count, false)?;
                jobs.push((chunk, step_buf.clone(), values, first, count));
            }
        }
        let stamps = self
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY);
        let qs = stamps.then(|| {
            self.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("grid timing"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            })
        });
        let resolve = self.buffer(
            "timestamps",
            16,
            wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        )?;
        let (mut best_kernel, mut best_wall) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeats.max(1) {
            let mut enc = self.device.create_command_encoder(&Default::default());
            for (i, (chunk, step_buf, values, first, count)) in jobs.iter().enumerate() {
                let params = PackedParams {
                    count: *count as u32,
                    first: *first as u32,
                    samples: samples as u32,
                    flags: 0,
                };
                let ts = qs.as_ref().map(|q| wgpu::ComputePassTimestampWrites {
                    query_set: q,
                    beginning_of_pass_write_index: (i == 0).then_some(0),
                    end_of_pass_write_index: (i + 1 == jobs.len()).then_some(1),
                });
                let bufs = [
                    Some(&chunk.track_buf),
                    Some(&chunk.segment_buf),
                    Some(step_buf),
                    Some(values),
                    None,
                ];
                self.dispatch(
                    &mut enc,
                    &self.grid,
                    &self.layout,
                    params,
                    &bufs,
                    grid_threads(*count),
                    false,
                    ts,
                )?;
            }
            if let Some(q) = &qs {
                enc.resolve_query_set(q, 0..2, &resolve, 0);
            }
            best_wall = best_wall.min(self.submit_and_wait(enc)?);
            self.take_error()?;
            if qs.is_some() {
                let bytes = self.read_buffers(&[(&resolve, 16)])?;
                let ticks: &[u64] = bytemuck::cast_slice(&bytes[0]);
                let ns = ticks[1].saturating_sub(ticks[0]) as f64
                    * self.queue.get_timestamp_period() as f64;
                best_kernel = best_kernel.min(ns * 1e-9);
            }
        }
        Ok(GpuTiming {
            kernel_s: qs.is_some().then_some(best_kernel),
            wall_s: best_wall,
        })
    }

    /// The device's copy bandwidth: a buffer-to-buffer copy of `bytes`
    /// (read and written once each), best wall time around submit and wait
    /// of `repeats`; returns bytes copied per second.
    pub fn copy_bandwidth(&self, bytes: u64, repeats: usize) -> Result<f64> {
        let bytes = bytes.min(self.device.limits().max_buffer_size) & !255;
        let src = self.buffer("copy source", bytes, wgpu::BufferUsages::COPY_SRC)?;
        let dst = self.buffer("copy target", bytes, wgpu::BufferUsages::COPY_DST)?;
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let mut enc = self.device.create_command_encoder(&Default::default());
            enc.copy_buffer_to_buffer(&src, 0, &dst, 0, bytes);
            best = best.min(self.submit_and_wait(enc)?);
        }
        self.take_error()?;
        Ok(bytes as f64 / best)
    }

    /// Submits `enc` and waits for the GPU; returns the wall seconds.
    fn submit_and_wait(&self, enc: wgpu::CommandEncoder) -> Result<f64> {
        let t = std::time::Instant::now();
        self.queue.submit([enc.finish()]);
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        Ok(t.elapsed().as_secs_f64())
    }
}
