//! Timing: GPU timestamps of the grid, the store-only ceiling and crowd
//! frames, and the copy bandwidth.

use super::dispatch::{pieces, run_start, runs_per_track, workgroups};
use super::*;

impl Gpu {
    /// Runs what `record` records `repeats` times (at least once), each in
    /// its own submission: the best kernel time from timestamps (`record`
    /// is given the query set, None where the adapter has no timestamps)
    /// and the best wall time around submit and wait.
    pub(super) fn time_recorded(
        &self,
        repeats: usize,
        mut record: impl FnMut(&mut wgpu::CommandEncoder, Option<&wgpu::QuerySet>) -> Result<()>,
    ) -> Result<GpuTiming> {
        let stamps = self
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY);
        let qs = stamps.then(|| {
            self.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("kernel timing"),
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
            record(&mut enc, qs.as_ref())?;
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

    /// Records `jobs` (with bind groups built once) for timing: the first
    /// pass starts the timestamps, the last one ends them.
    pub(super) fn record_jobs(
        &self,
        enc: &mut wgpu::CommandEncoder,
        jobs: &[(Kernel, wgpu::BindGroup, [u32; 2])],
        qs: Option<&wgpu::QuerySet>,
    ) -> Result<()> {
        for (i, (kernel, bind, groups)) in jobs.iter().enumerate() {
            // (a pass between the first and the last writes no timestamp:
            // wgpu refuses timestamp writes with neither index)
            let (first, last) = (i == 0, i + 1 == jobs.len());
            let ts = qs
                .filter(|_| first || last)
                .map(|q| wgpu::ComputePassTimestampWrites {
                    query_set: q,
                    beginning_of_pass_write_index: first.then_some(0),
                    end_of_pass_write_index: last.then_some(1),
                });
            Self::record(enc, self.pipeline(*kernel)?, bind, *groups, ts);
        }
        Ok(())
    }

    /// Times the grid stage: `repeats` runs of every dispatch of
    /// [`Gpu::grid`] (in the current [`Mapping`], values only) into
    /// buffers allocated once.
    pub fn time_grid(&self, batch: &GpuBatch, samples: usize, repeats: usize) -> Result<GpuTiming> {
        let steps = batch.host.grids(samples)?;
        let mut jobs = vec![];
        for job in self.grid_jobs(batch, &steps, samples, false)? {
            let (values, _) = self.out_buffers(job.outputs.len(), false)?;
            let pbuf = self.params_buffer(job.params)?;
            let bufs = [
                Some(&job.chunk.track_buf),
                Some(&job.chunk.segment_buf),
                Some(&job.steps),
                Some(&values),
                None,
            ];
            let bind = self.bind(&self.layout, &pbuf, &bufs);
            jobs.push((
                job.kernel,
                bind,
                workgroups(job.params.count as usize, false),
            ));
        }
        self.time_recorded(repeats, |enc, q| self.record_jobs(enc, &jobs, q))
    }

    /// The adapter's store-only ceiling: a kernel that writes the grid's
    /// results (`tracks × samples` values, [`GRID_RUN`] consecutive per
    /// invocation, as [`Mapping::Runs`] stores them) from numbers made of
    /// the index, reading no storage. Best of `repeats`; what any
    /// result-writing kernel of this shape can reach on this adapter.
    pub fn time_store_only(
        &self,
        tracks: usize,
        samples: usize,
        repeats: usize,
    ) -> Result<GpuTiming> {
        let per = (self.limits.max_queries / GRID_RUN).max(1);
        let runs = tracks * runs_per_track(samples, GRID_RUN);
        let mut jobs = vec![];
        for (first, count) in pieces(runs, per) {
            let outputs =
                run_start(first + count, samples, GRID_RUN) - run_start(first, samples, GRID_RUN);
            let (values, _) = self.out_buffers(outputs, false)?;
            let pbuf = self.params_buffer(PackedParams {
                count: count as u32,
                first: first as u32,
                samples: samples as u32,
                flags: 0,
                ..Default::default()
            })?;
            let bufs = [None, None, None, Some(&values), None];
            let bind = self.bind(&self.layout, &pbuf, &bufs);
            jobs.push((
                Kernel::new(Stage::StoreOnly, false),
                bind,
                workgroups(count, false),
            ));
        }
        self.time_recorded(repeats, |enc, q| self.record_jobs(enc, &jobs, q))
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

    /// Waits until the GPU has finished all submitted work.
    ///
    /// Errors: [`Error::Gpu`] (device lost or an error reported).
    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        self.take_error()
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
