//! Stage `shaders/arclen.wgsl` (mirror `cpu/arclen.rs`): arc-length tables.

use super::*;

/// The most entries a table gets from one invocation ([`Mapping::Runs`]'s
/// serial kernel); longer tables take the workgroup kernel on every
/// adapter, at most `⌈K / 256⌉` (4,096 for the largest) intervals an
/// invocation. On lavapipe an invocation that walks some 20,000 intervals
/// or more (30,000 of the chord tables before) wrote nothing and the table
/// read back as zeros, with no error.
pub const SERIAL_ENTRIES: usize = 4097;

impl Gpu {
    /// Arc-length tables of `k + 1` entries (k ≥ 1) for every track: the
    /// true length (5-point Gauss-Legendre on each key piece of each
    /// interval) at the grid times of `k + 1` samples
    /// (`shaders/arclen.wgsl`, the f32 twin of [`crate::ArcTable::gauss`]): one workgroup per track with
    /// [`Mapping::Lanes`], one invocation per track with [`Mapping::Runs`]
    /// up to [`SERIAL_ENTRIES`] entries (identical to the CPU mirror bit for
    /// bit when k ≤ 256), the workgroup kernel beyond. They stay on the GPU for
    /// [`Gpu::sample`]; [`Gpu::read_tables`] reads them back.
    ///
    /// Errors: [`Error::TooManySamples`], [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn build_tables(&self, batch: &GpuBatch, k: usize) -> Result<GpuTables> {
        let entries = k.max(1) + 1;
        let steps = batch.host.grid_steps(entries)?;
        let per_chunk = (self.limits.max_queries / entries).max(1);
        let mut tables = GpuTables {
            chunks: vec![],
            entries,
            tracks: batch.host.len(),
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (ci, chunk) in batch.chunks.iter().enumerate() {
            let step_buf = self.buffer_init(
                "table steps",
                bytemuck::cast_slice(&steps[chunk.tracks.clone()]),
                wgpu::BufferUsages::STORAGE,
            )?;
            for (first, count) in pieces(chunk.tracks.len(), per_chunk) {
                let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
                let table =
                    self.buffer("arc-length tables", (count * entries * 4) as u64, usage)?;
                let params = PackedParams {
                    count: count as u32,
                    first: first as u32,
                    samples: entries as u32,
                    flags: 0,
                    ..Default::default()
                };
                let bufs = [
                    Some(&chunk.track_buf),
                    Some(&chunk.segment_buf),
                    Some(&step_buf),
                    Some(&table),
                    None,
                ];
                // one workgroup per table, or one invocation per table
                // while the tables are short (see SERIAL_ENTRIES)
                let serial = self.mapping == Mapping::Runs && entries <= SERIAL_ENTRIES;
                let stage = if serial {
                    Stage::TablesSerial
                } else {
                    Stage::Tables
                };
                let kernel = Kernel::new(stage, chunk.rotations);
                let per_workgroup = !serial;
                self.dispatch(
                    &mut enc,
                    kernel,
                    &self.layout,
                    params,
                    &bufs,
                    count,
                    per_workgroup,
                )?;
                let start = chunk.tracks.start + first;
                tables.chunks.push(TableChunk {
                    batch_chunk: ci,
                    local_first: first,
                    tracks: start..start + count,
                    table,
                    steps: step_buf.clone(),
                });
            }
        }
        self.submit(enc)?;
        Ok(tables)
    }

    /// Reads tables back: `k + 1` cumulative lengths per track, track after track.
    pub fn read_tables(&self, tables: &GpuTables) -> Result<Vec<f32>> {
        let bufs: Vec<(&wgpu::Buffer, u64)> = tables
            .chunks
            .iter()
            .map(|c| (&c.table, (c.tracks.len() * tables.entries * 4) as u64))
            .collect();
        let bytes = self.read_buffers(&bufs)?;
        Ok(bytes
            .iter()
            .flat_map(|b| bytemuck::cast_slice::<u8, f32>(b).iter().copied())
            .collect())
    }
}
