//! Mirror of `shaders/arclen.wgsl`: arc-length tables by uniform finite
//! differencing in f32, each track's intervals split into the same 256 runs
//! as the workgroup's invocations, run totals then prefix-summed.

use super::eval::{eval_track, grid_time};
use crate::error::Result;
use crate::packed::batch::Batch;
use crate::packed::layout::{PackedSegment, PackedTrack};
use glam::Vec4;

/// Invocations per table workgroup (WGSL `TABLE_WORKGROUP`).
pub const TABLE_WORKGROUP: usize = 256;

/// WGSL `table_point`: the point at table entry `i` of track `ti`.
pub fn table_point(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    entries: u32,
    ti: usize,
    i: u32,
) -> Vec4 {
    let (hi, lo) = grid_time(tracks, steps, entries, ti, i);
    eval_track(tracks, segments, ti, hi, lo).value
}

/// WGSL `build_tables` for one track: `entries` cumulative lengths, the first 0.
pub fn build_table(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    entries: u32,
    ti: usize,
) -> Vec<f32> {
    let intervals = entries as usize - 1;
    let per = intervals.div_ceil(TABLE_WORKGROUP);
    let mut table = vec![0.0f32; entries as usize];
    let mut offset = 0.0f32;
    for run in 0..TABLE_WORKGROUP {
        let begin = (run * per).min(intervals);
        let end = (begin + per).min(intervals);
        let mut acc = 0.0f32;
        if begin < end {
            let mut prev = table_point(tracks, segments, steps, entries, ti, begin as u32);
            for i in begin..end {
                let next = table_point(tracks, segments, steps, entries, ti, i as u32 + 1);
                acc += (next - prev).length();
                table[i + 1] = acc + offset;
                prev = next;
            }
        }
        offset += acc;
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
