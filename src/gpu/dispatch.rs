//! The one chunked dispatch that every result-writing stage uses.

use super::*;

impl Gpu {
    /// One dispatch that writes `count` results: its output buffers, its
    /// parameters, the three input buffers bound before the outputs, and
    /// the record of where its results go.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dispatch_results(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        inputs: [&wgpu::Buffer; 3],
        (count, first, samples): (usize, usize, usize),
        derivative: bool,
        threads: usize,
        indices: ChunkIndices,
    ) -> Result<OutputChunk> {
        let (values, derivs) = self.out_buffers(count, derivative)?;
        let params = PackedParams {
            count: count as u32,
            first: first as u32,
            samples: samples as u32,
            flags: if derivative { PARAM_DERIVATIVE } else { 0 },
        };
        let bufs = [
            Some(inputs[0]),
            Some(inputs[1]),
            Some(inputs[2]),
            Some(&values),
            derivs.as_ref(),
        ];
        self.dispatch(
            enc,
            pipeline,
            &self.layout,
            params,
            &bufs,
            threads,
            false,
            None,
        )?;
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

    /// Records one dispatch of `pipeline`: binding 0 is `params`, bindings
    /// 1.. are `buffers` in order; `None` binds a small placeholder (a
    /// binding the entry point does not use, or derivatives not asked for).
    /// `invocations` threads of [`WORKGROUP`], or with `per_workgroup`, that
    /// many workgroups (one per item).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dispatch(
        &self,
        enc: &mut wgpu::CommandEncoder,
        pipeline: &wgpu::ComputePipeline,
        layout: &wgpu::BindGroupLayout,
        params: PackedParams,
        buffers: &[Option<&wgpu::Buffer>],
        items: usize,
        per_workgroup: bool,
        timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) -> Result<()> {
        let pbuf = self.buffer_init(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        )?;
        let placeholder = self.buffer(
            "unused",
            256,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM,
        )?;
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: pbuf.as_entire_binding(),
        }];
        for (k, b) in buffers.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: k as u32 + 1,
                resource: b.unwrap_or(&placeholder).as_entire_binding(),
            });
        }
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout,
            entries: &entries,
        });
        let groups = if per_workgroup {
            items.max(1)
        } else {
            items.div_ceil(WORKGROUP as usize).max(1)
        };
        let x = groups.min(65535);
        let y = groups.div_ceil(x);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: None,
            timestamp_writes: timestamps,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(x as u32, y as u32, 1);
        Ok(())
    }
}

/// Invocations for `count` grid samples: whole workgroups of
/// [`WORKGROUP`] threads, each thread taking [`GRID_RUN`] samples.
pub(super) fn grid_threads(count: usize) -> usize {
    count.div_ceil(WORKGROUP as usize * GRID_RUN) * WORKGROUP as usize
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
