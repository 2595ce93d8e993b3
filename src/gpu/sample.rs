//! Stage `shaders/sample.wgsl` (mirror `cpu/sample.rs`): constant-speed and eased samples.

use super::dispatch::{partition, pieces};
use super::*;

impl Gpu {
    /// Uploads velocity profiles. Errors: [`Error::BadProfile`].
    pub fn upload_profiles(&self, profiles: &[crate::velocity::Profile]) -> Result<GpuProfiles> {
        let (words, count) = crate::packed::profile_words(profiles)?;
        let storage = wgpu::BufferUsages::STORAGE;
        Ok(GpuProfiles {
            profiles: self.buffer_init("profiles", bytemuck::cast_slice(&words), storage)?,
            count,
        })
    }

    /// Constant-speed or eased motion for `(track, profile, τ)` queries in
    /// one dispatch per chunk (`shaders/sample.wgsl`): s = σ(τ), T(s) from
    /// the track's table (binary search, linear interpolation, then `newton`
    /// Newton steps on the true curve, at most 255), and the position; with
    /// `velocity`, also the velocity per unit of τ (unit tangent × L σ'(τ)).
    ///
    /// Errors: [`Error::BadQuery`] (track or profile out of range),
    /// [`Error::NonFiniteQuery`] (τ), [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn sample(
        &self,
        batch: &GpuBatch,
        tables: &GpuTables,
        profiles: &GpuProfiles,
        queries: &[layout::PackedSampleQuery],
        newton: u32,
        velocity: bool,
    ) -> Result<GpuOutput> {
        crate::packed::check_sample_queries(queries, tables.tracks, profiles.count)?;
        self.check_output(queries.len(), velocity)?;
        let mut out = GpuOutput {
            chunks: vec![],
            len: queries.len(),
            derivative: velocity,
        };
        let groups: Vec<std::ops::Range<usize>> =
            tables.chunks.iter().map(|c| c.tracks.clone()).collect();
        let mut enc = self.device.create_command_encoder(&Default::default());
        let parts = partition(&groups, queries.to_vec(), |_, _| {}, |q| q.track as usize);
        for (g, mut local, order) in parts {
            let tc = &tables.chunks[g];
            let chunk = &batch.chunks[tc.batch_chunk];
            // track indices relative to the segment chunk
            for q in local.iter_mut() {
                q.track -= chunk.tracks.start as u32;
            }
            for (first, count) in pieces(local.len(), self.limits.max_queries) {
                let qbuf = self.storage_of("sample queries", &local[first..first + count])?;
                out.chunks.push(self.sample_stage(
                    &mut enc,
                    Stage::Sample,
                    (chunk, tc, profiles),
                    (&qbuf, None),
                    (velocity, newton),
                    order.slice(first..first + count),
                )?);
            }
        }
        self.submit(enc)?;
        Ok(out)
    }

    /// One dispatch of a sample-layout stage (`sample` or `crowd`) over
    /// the inputs in `input.0` (sample queries or agents; `input.1` the
    /// crowd's frame) of table chunk `tc` on segment chunk `chunk`, with
    /// the uploaded `profiles`: new output buffers
    /// (derivatives when asked), recorded as the output chunk at `indices`.
    pub(super) fn sample_stage(
        &self,
        enc: &mut wgpu::CommandEncoder,
        stage: Stage,
        (chunk, tc, profiles): (&TrackChunk, &TableChunk, &GpuProfiles),
        input: (&wgpu::Buffer, Option<&wgpu::Buffer>),
        (derivative, newton): (bool, u32),
        indices: ChunkIndices,
    ) -> Result<OutputChunk> {
        let n = indices.len();
        let (values, derivs) = self.out_buffers(n, derivative)?;
        let params = PackedParams {
            count: n as u32,
            first: tc.local_first as u32,
            flags: param_flags(derivative, newton),
            ..Default::default()
        };
        let bufs = self.sample_bindings((chunk, tc, profiles), input, (&values, derivs.as_ref()));
        self.dispatch(
            enc,
            Kernel::new(stage, chunk.rotations),
            &self.sample_layout,
            params,
            &bufs,
            n,
            false,
        )?;
        Ok(OutputChunk {
            values,
            derivs,
            indices,
        })
    }

    /// Bindings 1 to 10 of the sample layout: the chunk's tracks, segments
    /// and grids, the outputs, the table (a crowd's with its lanes' turning
    /// after it), the queries or agents, the profiles and the crowd's frame
    /// (a placeholder for `sample`).
    pub(super) fn sample_bindings<'a>(
        &self,
        (chunk, tc, profiles): (&'a TrackChunk, &'a TableChunk, &'a GpuProfiles),
        input: (&'a wgpu::Buffer, Option<&'a wgpu::Buffer>),
        (values, derivs): (&'a wgpu::Buffer, Option<&'a wgpu::Buffer>),
    ) -> [Option<&'a wgpu::Buffer>; 9] {
        [
            Some(&chunk.track_buf),
            Some(&chunk.segment_buf),
            Some(&tc.steps),
            Some(values),
            derivs,
            Some(&tc.table),
            Some(input.0),
            Some(&profiles.profiles),
            input.1,
        ]
    }
}

/// One track made ready for constant-speed or eased sampling on the GPU:
/// uploaded, its arc-length table built and its profile uploaded once, so
/// that frames can be asked for chunk after chunk.
pub struct TrackSampler {
    batch: GpuBatch,
    tables: GpuTables,
    profiles: GpuProfiles,
}

impl TrackSampler {
    /// Packs `track` (f32 layout), builds its table of `table` intervals
    /// and uploads `profile`. Errors: as [`Gpu::upload`],
    /// [`Gpu::build_tables`] and [`Gpu::upload_profiles`].
    pub fn new(
        gpu: &Gpu,
        track: &crate::Track,
        table: usize,
        profile: &crate::velocity::Profile,
    ) -> Result<Self> {
        let batch = gpu.upload(&crate::packed::Batch::from_tracks([track])?)?;
        let tables = gpu.build_tables(&batch, table)?;
        let profiles = gpu.upload_profiles(std::slice::from_ref(profile))?;
        Ok(Self {
            batch,
            tables,
            profiles,
        })
    }

    /// Positions (and with `velocity` the velocities per unit of τ) at the
    /// normalised times `taus` (clamped to [0, 1]), `newton` Newton steps
    /// on the curve (at most 255), read back. Errors: as [`Gpu::sample`].
    pub fn sample(
        &self,
        gpu: &Gpu,
        taus: impl IntoIterator<Item = f64>,
        newton: u32,
        velocity: bool,
    ) -> Result<crate::Samples> {
        let queries: Vec<layout::PackedSampleQuery> = taus
            .into_iter()
            .map(|tau| layout::PackedSampleQuery {
                track: 0,
                profile: 0,
                tau: tau as f32,
                _pad: 0,
            })
            .collect();
        gpu.read(&gpu.sample(
            &self.batch,
            &self.tables,
            &self.profiles,
            &queries,
            newton,
            velocity,
        )?)
    }
}
