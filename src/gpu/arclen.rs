//! Stage `shaders/arclen.wgsl` (mirror `cpu/arclen.rs`): arc-length tables.

use super::*;

/// A crowd's lanes for the tables' buffers ([`Gpu::build_tables_with`]).
#[derive(Clone, Copy)]
pub(super) struct CrowdLanes<'a> {
    /// The turning per table entry ([`crate::crowd::Crowd::turns`]).
    pub turns: &'a [[[f32; 4]; 2]],
    /// The narrowed lanes' corrections, track after track.
    pub corrections: &'a [f32],
    /// Where each track's corrections start (and the end).
    pub starts: &'a [usize],
}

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
        self.build_tables_sized(batch, &vec![k.max(1); batch.host.len()])
    }

    /// As [`Gpu::build_tables`] with `intervals[j]` intervals (at least 1)
    /// on track `j`: each track's table on its own grid
    /// ([`crate::Batch::grids_sized`]; with [`Mapping::Runs`] a dispatch
    /// takes the serial kernel while every table of it has at most
    /// [`SERIAL_ENTRIES`] entries).
    ///
    /// Errors: those of [`Gpu::build_tables`], and [`Error::Usage`] for a
    /// count of 0 or not one count per track.
    pub fn build_tables_sized(&self, batch: &GpuBatch, intervals: &[usize]) -> Result<GpuTables> {
        self.build_tables_with(batch, intervals, None)
    }

    /// [`Gpu::build_tables_sized`], each table chunk's buffer followed by
    /// the lanes' turning (per table entry, laid out as the tables: a
    /// crowd's lanes, read by the crowd stage from [`PackedParams::lanes`])
    /// and then the chunk's tracks' narrowed lanes' corrections (track
    /// `j`'s from `starts[j]` to `starts[j + 1]`), so that tables and lanes
    /// take one binding. The turning must have one entry per table entry,
    /// `starts` one more than the tracks.
    pub(super) fn build_tables_with(
        &self,
        batch: &GpuBatch,
        intervals: &[usize],
        lanes: Option<CrowdLanes>,
    ) -> Result<GpuTables> {
        let entries: Vec<usize> = intervals.iter().map(|&k| k.saturating_add(1)).collect();
        if intervals.contains(&0) {
            return Err(Error::Usage("a table of 0 intervals".into()));
        }
        let grids = batch.host.grids_sized(&entries)?;
        let mut tables = GpuTables {
            chunks: vec![],
            entries: entries.clone(),
            tracks: batch.host.len(),
        };
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (ci, chunk) in batch.chunks.iter().enumerate() {
            let step_buf = self.buffer_init(
                "table grids",
                bytemuck::cast_slice(&grids[chunk.tracks.clone()]),
                wgpu::BufferUsages::STORAGE,
            )?;
            for (first, count) in
                table_pieces(&entries[chunk.tracks.clone()], self.limits.max_queries)
            {
                let global = chunk.tracks.start + first..chunk.tracks.start + first + count;
                let len: usize = entries[global.clone()].iter().sum();
                let longest = entries[global.clone()].iter().copied().max().unwrap_or(1);
                let usage = wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST;
                let at: usize = entries[..global.start].iter().sum();
                let lanes = lanes.map(|l| {
                    let fix = &l.corrections[l.starts[global.start]..l.starts[global.end]];
                    (
                        bytemuck::cast_slice::<_, u8>(&l.turns[at..at + len]),
                        bytemuck::cast_slice::<_, u8>(fix),
                    )
                });
                let size = (len * 4 + lanes.map_or(0, |(l, f)| l.len() + f.len())) as u64;
                let table = self.buffer("arc-length tables", size, usage)?;
                if let Some((l, f)) = lanes {
                    // (after the tables the dispatch writes; queued writes
                    // land before the submission's commands)
                    self.queue.write_buffer(&table, (len * 4) as u64, l);
                    if !f.is_empty() {
                        self.queue.write_buffer(&table, (len * 36) as u64, f);
                    }
                }
                let params = PackedParams {
                    count: count as u32,
                    first: first as u32,
                    samples: longest as u32,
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
                let serial = self.mapping == Mapping::Runs && longest <= SERIAL_ENTRIES;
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
                tables.chunks.push(TableChunk {
                    batch_chunk: ci,
                    local_first: first,
                    tracks: global,
                    len,
                    table,
                    steps: step_buf.clone(),
                });
            }
        }
        self.submit(enc)?;
        Ok(tables)
    }

    /// Reads tables back: each track's entries ([`GpuTables::entries`]),
    /// track after track.
    pub fn read_tables(&self, tables: &GpuTables) -> Result<Vec<f32>> {
        let bufs: Vec<(&wgpu::Buffer, u64)> = tables
            .chunks
            .iter()
            .map(|c| (&c.table, (c.len * 4) as u64))
            .collect();
        let bytes = self.read_buffers(&bufs)?;
        Ok(bytes
            .iter()
            .flat_map(|b| bytemuck::cast_slice::<u8, f32>(b).iter().copied())
            .collect())
    }
}

/// Consecutive runs `(first, count)` of the tracks whose tables (of
/// `entries` each) hold at most `most` entries together (a track whose
/// table alone is longer gets a run of its own).
fn table_pieces(entries: &[usize], most: usize) -> Vec<(usize, usize)> {
    let mut out = vec![];
    let (mut first, mut sum) = (0, 0usize);
    for (j, &e) in entries.iter().enumerate() {
        if j > first && sum + e > most {
            out.push((first, j - first));
            first = j;
            sum = 0;
        }
        sum += e;
    }
    if first < entries.len() {
        out.push((first, entries.len() - first));
    }
    out
}
