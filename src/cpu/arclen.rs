//! Mirror of `shaders/arclen.wgsl` (`build_tables_serial`, the kernel of
//! [`crate::gpu::Mapping::Runs`]): arc-length tables by uniform finite
//! differencing in f32, one track's chords summed in order in blocks. The
//! workgroup kernel of [`crate::gpu::Mapping::Lanes`] sums the same chords
//! by a prefix scan (the same values to within f32 rounding of the sum).

use super::eval::{eval_track, grid_time};
use crate::cpu::fast::Threads;
use crate::error::Result;
use crate::packed::batch::Batch;
use crate::packed::layout::{PackedSegment, PackedTrack};
use rayon::prelude::*;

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
    tables_threads(batch, k, Threads::One)
}

/// [`tables`] on the calling thread or on all of rayon's (the same values:
/// each table is built alone).
///
/// Errors: [`crate::Error::TooManySamples`], [`crate::Error::HostMemory`].
pub fn tables_threads(batch: &Batch, k: usize, threads: Threads) -> Result<Vec<f32>> {
    let entries = k.max(1) + 1;
    let steps = batch.grid_steps(entries)?;
    let mut out = crate::error::try_vec(batch.len() * entries, "arc-length tables")?;
    out.resize(batch.len() * entries, 0.0);
    let work = |(ti, row): (usize, &mut [f32])| {
        row.copy_from_slice(&build_table(
            &batch.tracks,
            &batch.segments,
            &steps,
            entries as u32,
            ti,
        ))
    };
    match threads {
        Threads::One => out.chunks_mut(entries).enumerate().for_each(work),
        Threads::All => out.par_chunks_mut(entries).enumerate().for_each(work),
    }
    Ok(out)
}
