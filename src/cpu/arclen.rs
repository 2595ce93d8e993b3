//! Mirror of `shaders/arclen.wgsl` (`build_tables_serial`, the kernel of
//! [`crate::gpu::Mapping::Runs`]): arc-length tables by uniform finite
//! differencing in f32, one track's chords summed in order in blocks. The
//! workgroup kernel of [`crate::gpu::Mapping::Lanes`] sums the same chords
//! by a prefix scan (the same values to within f32 rounding of the sum).

use super::eval::{eval_track, grid_time};
use crate::error::Result;
use crate::packed::batch::Batch;
use crate::packed::layout::{PackedSegment, PackedTrack};

/// Chords per block of the running sum (WGSL `TABLE_BLOCK`).
pub const TABLE_BLOCK: usize = 16;

/// WGSL `build_tables_serial` for one track: `entries` cumulative lengths,
/// the first 0. The running sum goes in blocks of [`TABLE_BLOCK`] chords,
/// so its rounding grows with `TABLE_BLOCK + K / TABLE_BLOCK`, not `K`.
pub fn build_table(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    entries: u32,
    ti: usize,
) -> Vec<f32> {
    let point = |i: u32| {
        let (hi, lo) = grid_time(tracks, steps, entries, ti, i);
        eval_track(tracks, segments, ti, hi, lo).value
    };
    let mut table = vec![0.0f32; entries as usize];
    let (mut total, mut block) = (0.0f32, 0.0f32);
    let mut prev = point(0);
    for (i, slot) in table.iter_mut().enumerate().skip(1) {
        let next = point(i as u32);
        block += (next - prev).length();
        *slot = total + block;
        if i % TABLE_BLOCK == 0 {
            total += block;
            block = 0.0;
        }
        prev = next;
    }
    table
}

/// Tables of `k + 1` entries (k ≥ 1) for every track of `batch`, track after
/// track: entry `j (k+1) + i` is S at [`Batch::grid_time`]`(j, i, k + 1)`.
///
/// Errors: [`crate::Error::TooManySamples`].
pub fn tables(batch: &Batch, k: usize) -> Result<Vec<f32>> {
    let entries = k.max(1) + 1;
    let steps = batch.grid_steps(entries)?;
    let mut out = Vec::with_capacity(batch.len() * entries);
    for ti in 0..batch.len() {
        out.extend(build_table(
            &batch.tracks,
            &batch.segments,
            &steps,
            entries as u32,
            ti,
        ));
    }
    Ok(out)
}
