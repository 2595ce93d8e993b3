//! Mirror of `shaders/arclen.wgsl` (`build_tables_serial`, the kernel of
//! [`crate::gpu::Mapping::Runs`]): arc-length tables for inversion in f32,
//! each interval's true arc length ([`arc_length`]: 5-point Gauss-Legendre
//! on each key segment it spans) summed in order in blocks. The workgroup
//! kernel of [`crate::gpu::Mapping::Lanes`] sums the same arcs by a prefix
//! scan (the same values to within f32 rounding of the sum).
//!
//! Accuracy: an interval's arc is exact to f32 rounding wherever `|p'|` is
//! smooth across it (Gauss-Legendre with 5 nodes integrates polynomials of
//! degree 9; a cubic's speed is analytic away from its zeros), so with `K`
//! intervals an entry is within about `(16 + K/16) · 2⁻²⁴ · L` of `S(t)`;
//! where the speed nearly vanishes inside an interval (a near-cusp) the
//! rule loses accuracy, and a finer table brings it back (tested against
//! quadrature with root finding in `tests/constant_speed.rs`).

use super::eval::{grid_time, time_diff};
use super::sample::arc_length;
use crate::cpu::fast::Threads;
use crate::error::Result;
use crate::packed::batch::Batch;
use crate::packed::layout::{PackedGrid, PackedSegment, PackedTrack};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// Arcs per block of the running sum (WGSL `TABLE_BLOCK`).
pub const TABLE_BLOCK: usize = 16;

/// WGSL `build_tables_serial` for one track: `grids[ti].samples` cumulative
/// lengths, the first 0, entry `i` the sum of the true arcs of intervals
/// `0 .. i` between the grid times ([`grid_time`]). The running sum goes
/// in blocks of [`TABLE_BLOCK`] arcs, so its rounding grows with
/// `TABLE_BLOCK + K / TABLE_BLOCK`, not `K`.
pub fn build_table(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    grids: &[PackedGrid],
    ti: usize,
) -> Vec<f32> {
    let mut table = vec![0.0f32; grids[ti].samples as usize];
    table_row(tracks, segments, grids, ti, &mut table);
    table
}

/// [`build_table`] into `table` (its length is the number of entries).
fn table_row(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    grids: &[PackedGrid],
    ti: usize,
    table: &mut [f32],
) {
    let n = table.len();
    if n == 0 {
        return;
    }
    let tr = &tracks[ti];
    let first = tr.first_segment as usize;
    let end = first + tr.segment_count as usize;
    // WGSL `walk_to`: the last segment whose start is <= the time
    let mut seg = first;
    let mut prev = grid_time(tracks, grids, ti, 0);
    let (mut total, mut block) = (0.0f32, 0.0f32);
    table[0] = 0.0;
    for (i, slot) in table.iter_mut().enumerate().skip(1) {
        let q = grid_time(tracks, grids, ti, i as u32);
        while seg + 1 < end {
            let s = &segments[seg + 1];
            if time_diff(prev.0, prev.1, s.t_hi, s.t_lo) < 0.0 {
                break;
            }
            seg += 1;
        }
        block += arc_length(
            tracks,
            segments,
            ti,
            seg,
            prev,
            time_diff(q.0, q.1, prev.0, prev.1),
        );
        *slot = total + block;
        if i % TABLE_BLOCK == 0 {
            total += block;
            block = 0.0;
        }
        prev = q;
    }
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
    tables_on(batch, &batch.grids(k.max(1) + 1)?, threads)
}

/// The tables of `batch` on its `grids` ([`Batch::grids_sized`]): track
/// `j`'s `grids[j].samples` entries at `grids[j].table_base`, one after
/// another.
///
/// Errors: [`crate::Error::Usage`] for grids that are not one per track
/// laid out in order, [`crate::Error::HostMemory`].
pub fn tables_on(batch: &Batch, grids: &[PackedGrid], threads: Threads) -> Result<Vec<f32>> {
    let laid_out = grids.len() == batch.len()
        && grids
            .iter()
            .try_fold(0u32, |base, g| {
                (g.table_base == base && g.samples > 0).then(|| base.wrapping_add(g.samples))
            })
            .is_some();
    if !laid_out {
        return Err(crate::Error::Usage(format!(
            "{} table grids for {} tracks, not laid out one after another",
            grids.len(),
            batch.len()
        )));
    }
    let n = grids.iter().map(|g| g.samples as usize).sum();
    let mut out: Vec<f32> = crate::error::try_vec(n, "arc-length tables")?;
    // each table is zeroed and built by the thread that builds it (so the
    // pages are first touched there, not by one thread up front)
    let work = |(ti, row): (usize, &mut [MaybeUninit<f32>])| {
        let row = crate::error::zeroed(row);
        table_row(&batch.tracks, &batch.segments, grids, ti, row)
    };
    let mut rows = Vec::with_capacity(grids.len());
    let mut rest = &mut out.spare_capacity_mut()[..n];
    for g in grids {
        let (row, tail) = rest.split_at_mut(g.samples as usize);
        rows.push(row);
        rest = tail;
    }
    match threads {
        Threads::One => rows.into_iter().enumerate().for_each(work),
        Threads::All => rows.into_par_iter().enumerate().for_each(work),
    }
    // SAFETY: the capacity is at least `n` and the first `n` elements were
    // all initialised above (the rows cover `0 .. n`, one per track)
    unsafe { out.set_len(n) };
    Ok(out)
}
