//! The one chunked dispatch that every result-writing stage uses.

use super::*;

impl Gpu {
    /// One dispatch of `kernel` that writes `outputs` results with
    /// `threads` invocations: its output buffers (derivatives when
    /// `params.flags` asks), its parameters, the three input buffers bound
    /// before the outputs, and the record of where its results go.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dispatch_results(
        &self,
        enc: &mut wgpu::CommandEncoder,
        kernel: Kernel,
        inputs: [&wgpu::Buffer; 3],
        params: PackedParams,
        outputs: usize,
        threads: usize,
        indices: ChunkIndices,
    ) -> Result<OutputChunk> {
        let derivative = params.flags & PARAM_DERIVATIVE != 0;
        let (values, derivs) = self.out_buffers(outputs, derivative)?;
        let bufs = [
            Some(inputs[0]),
            Some(inputs[1]),
            Some(inputs[2]),
            Some(&values),
            derivs.as_ref(),
        ];
        self.dispatch(enc, kernel, &self.layout, params, &bufs, threads, false)?;
        Ok(OutputChunk {
            values,
            derivs,
            indices,
        })
    }

    /// Refuses a call whose results would exceed `max_output_bytes`.
    pub(super) fn check_output(&self, results: usize, derivative: bool) -> Result<()> {
        let bytes = results as u64 * 16 * if derivative { 2 } else { 1 };
        if bytes > self.limits.max_output_bytes {
            return Err(Error::OutOfMemory(format!(
                "{results} results need {bytes} bytes, over the limit of {} (ChunkLimits::max_output_bytes)",
                self.limits.max_output_bytes
            )));
        }
        Ok(())
    }

    /// A uniform buffer holding `params`, rewritable with `queue.write_buffer`.
    pub(super) fn params_buffer(&self, params: PackedParams) -> Result<wgpu::Buffer> {
        self.buffer_init(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        )
    }

    /// A bind group of `layout`: binding 0 is `params`, bindings 1.. are
    /// `buffers` in order; `None` binds the placeholder (a binding the entry
    /// point does not use, or derivatives not asked for).
    pub(super) fn bind(
        &self,
        layout: &wgpu::BindGroupLayout,
        params: &wgpu::Buffer,
        buffers: &[Option<&wgpu::Buffer>],
    ) -> wgpu::BindGroup {
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: params.as_entire_binding(),
        }];
        // (the sample layout's bindings have gaps; the stage layout's are
        // the first of them)
        for (k, b) in buffers.iter().enumerate() {
            let Some(&(binding, slot)) = layout::SAMPLE_BINDINGS.get(k + 1) else {
                break;
            };
            // a read-write slot gets its own placeholder: one buffer may
            // not be bound read-only and read-write in one dispatch
            let rw = slot == layout::Slot::ReadWrite;
            let unused = &self.placeholders[rw as usize];
            entries.push(wgpu::BindGroupEntry {
                binding,
                resource: b.unwrap_or(unused).as_entire_binding(),
            });
        }
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout,
            entries: &entries,
        })
    }

    /// Records one compute pass of `pipeline` over `groups` workgroups.
    pub(super) fn record(
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        bind: &wgpu::BindGroup,
        groups: [u32; 2],
        timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: timestamps,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind, &[]);
        pass.dispatch_workgroups(groups[0], groups[1], 1);
    }

    /// Records one dispatch of `kernel` with new parameters and a new bind
    /// group (see [`Gpu::bind`]) over `items` invocations of [`WORKGROUP`]
    /// threads, or with `per_workgroup`, that many workgroups.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        kernel: Kernel,
        layout: &wgpu::BindGroupLayout,
        params: PackedParams,
        buffers: &[Option<&wgpu::Buffer>],
        items: usize,
        per_workgroup: bool,
    ) -> Result<()> {
        let pipeline = self.pipeline(kernel)?;
        let pbuf = self.params_buffer(params)?;
        let bind = self.bind(layout, &pbuf, buffers);
        Self::record(enc, pipeline, &bind, workgroups(items, per_workgroup), None);
        Ok(())
    }
}

/// The workgroup grid for `items` invocations of [`WORKGROUP`] threads (or
/// `items` workgroups with `per_workgroup`): x at most 65,535, y as needed.
pub(super) fn workgroups(items: usize, per_workgroup: bool) -> [u32; 2] {
    let groups = if per_workgroup {
        items.max(1)
    } else {
        items.div_ceil(WORKGROUP as usize).max(1)
    };
    let x = groups.min(65535);
    [x as u32, groups.div_ceil(x) as u32]
}

/// The runs of a grid of `samples` per track over `tracks` tracks, `len`
/// samples a run (the last of each track shorter): runs per track.
pub(super) fn runs_per_track(samples: usize, len: usize) -> usize {
    samples.div_ceil(len)
}

/// Flat index (track-major) of the first sample of run `run`.
pub(super) fn run_start(run: usize, samples: usize, len: usize) -> usize {
    let per = runs_per_track(samples, len);
    (run / per) * samples + (run % per) * len
}

/// Splits queries by the track group (a range of track indices) that holds
/// each one's track: for each group that has queries, its index, its queries
/// (rebased by `rebase(query, group start)`) and where they go in the full list.
pub(super) fn partition<T>(
    groups: &[std::ops::Range<usize>],
    queries: Vec<T>,
    rebase: impl Fn(&mut T, usize),
    track: impl Fn(&T) -> usize,
) -> Vec<(usize, Vec<T>, ChunkIndices)> {
    if groups.len() == 1 {
        let n = queries.len();
        return vec![(0, queries, ChunkIndices::Range(0..n))];
    }
    let mut parts: Vec<(Vec<T>, Vec<u32>)> = groups.iter().map(|_| (vec![], vec![])).collect();
    for (i, mut q) in queries.into_iter().enumerate() {
        let t = track(&q);
        let g = groups.partition_point(|r| r.end <= t).min(groups.len() - 1);
        rebase(&mut q, groups[g].start);
        parts[g].0.push(q);
        parts[g].1.push(i as u32);
    }
    parts
        .into_iter()
        .enumerate()
        .filter(|(_, (q, _))| !q.is_empty())
        .map(|(g, (q, o))| (g, q, ChunkIndices::List(o)))
        .collect()
}

/// `(first, count)` for consecutive pieces of `total` items, at most `per`
/// each: the one chunk loop of every stage (a dispatch, a buffer binding).
pub(super) fn pieces(total: usize, per: usize) -> impl Iterator<Item = (usize, usize)> {
    let per = per.max(1);
    (0..total.div_ceil(per)).map(move |i| (i * per, per.min(total - i * per)))
}
