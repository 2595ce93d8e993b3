//! Mirror of `shaders/arclen.wgsl` (`build_tables_serial`, the kernel of
//! [`crate::gpu::Mapping::Runs`]): arc-length tables by uniform finite
//! differencing in f32, one track's chords summed in order in blocks. The
//! workgroup kernel of [`crate::gpu::Mapping::Lanes`] sums the same chords
//! by a prefix scan (the same values to within f32 rounding of the sum).

use super::eval::{GridWalk, eval_track, grid_time, time_diff};
use crate::cpu::fast::Threads;
use crate::error::Result;
use crate::packed::batch::Batch;
use crate::packed::layout::{PackedSegment, PackedTrack, ROT_MASK, ROT_SHIFT, TRACK_STEP};
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// Chords per block of the running sum (WGSL `TABLE_BLOCK`).
pub const TABLE_BLOCK: usize = 16;

/// WGSL `build_tables_serial` for one track: `entries` cumulative lengths,
/// the first 0. The running sum goes in blocks of [`TABLE_BLOCK`] chords,
/// so its rounding grows with `TABLE_BLOCK + K / TABLE_BLOCK`, not `K`.
///
/// The points are those of [`eval_track`] at [`grid_time`] (the same
/// values bit for bit), computed eight or more at a time as structure of
/// arrays for tracks of position segments (walked in time order, no search
/// per point) and one by one for rotation tracks; a chord is
/// `√((dx² + dz²) + (dy² + dw²))`.
pub fn build_table(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    entries: u32,
    ti: usize,
) -> Vec<f32> {
    let mut table = vec![0.0f32; entries as usize];
    table_row(
        tracks,
        segments,
        steps,
        ti,
        &mut table,
        &mut Points::default(),
    );
    table
}

/// One table's points as structure of arrays (x, y, z, w), kept from table
/// to table.
#[derive(Default)]
struct Points([Vec<f32>; 4]);

/// [`build_table`] into `table` (its length is the number of entries).
/// Compiled for AVX2+FMA, SSE4.1 and NEON as well as the baseline and
/// chosen at run time (the same results bit for bit: the same operations).
#[multiversion::multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
fn table_row(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    ti: usize,
    table: &mut [f32],
    pts: &mut Points,
) {
    let n = table.len();
    if n == 0 {
        return;
    }
    for c in &mut pts.0 {
        c.clear();
        c.resize(n, 0.0);
    }
    let [xs, ys, zs, ws] = &mut pts.0;
    let (xs, ys, zs, ws) = (&mut xs[..n], &mut ys[..n], &mut zs[..n], &mut ws[..n]);
    table_points(tracks, segments, steps, ti, [xs, ys, zs, ws]);
    // the chords (entry i holds the chord from point i − 1 to point i) ...
    table[0] = 0.0;
    let chords = table[1..]
        .iter_mut()
        .zip(xs.windows(2).zip(ys.windows(2)))
        .zip(zs.windows(2).zip(ws.windows(2)));
    for ((t, (x, y)), (z, w)) in chords {
        let (dx, dy, dz, dw) = (x[1] - x[0], y[1] - y[0], z[1] - z[0], w[1] - w[0]);
        *t = ((dx * dx + dz * dz) + (dy * dy + dw * dw)).sqrt();
    }
    // ... then summed in order, in blocks
    let (mut total, mut block) = (0.0f32, 0.0f32);
    for (i, slot) in table.iter_mut().enumerate().skip(1) {
        block += *slot;
        *slot = total + block;
        if i % TABLE_BLOCK == 0 {
            total += block;
            block = 0.0;
        }
    }
}

/// The points of track `ti` at the `n` grid times of a table (`n` the
/// length of each slice), as [`eval_track`] gives them.
#[inline(always)]
fn table_points(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    steps: &[[f32; 2]],
    ti: usize,
    [xs, ys, zs, ws]: [&mut [f32]; 4],
) {
    let n = xs.len();
    let tr = &tracks[ti];
    let at = |hi: f32, lo: f32| eval_track(tracks, segments, ti, hi, lo).value;
    macro_rules! set {
        ($k:expr, $p:expr) => {{
            let (k, p) = ($k, $p);
            (xs[k], ys[k], zs[k], ws[k]) = (p.x, p.y, p.z, p.w);
        }};
    }
    if (tr.flags >> ROT_SHIFT) & ROT_MASK != 0 || tr.segment_count == 0 {
        for k in 0..n {
            let (hi, lo) = grid_time(tracks, steps, n as u32, ti, k as u32);
            set!(k, at(hi, lo));
        }
        return;
    }
    let (s_hi, s_lo) = (steps[ti][0], steps[ti][1]);
    // every point but the last (which sits exactly on the last key)
    let inner = if n > 1 { n - 1 } else { n };
    // points where `eval_track` does not read a segment: past an end (a
    // grid time rounded beyond the last key) or on a step track's last key
    let step_track = tr.flags & TRACK_STEP != 0;
    let (d_hi, d_lo) = (tr.duration_hi, tr.duration_lo);
    let off_segment = |hi: f32, lo: f32| {
        let past = time_diff(hi, lo, d_hi, d_lo);
        (hi + lo < 0.0) | (past > 0.0) | (step_track & (past >= 0.0))
    };
    let mut any_off = false;
    for (seg, k0, k1) in GridWalk::new(tr, segments, (s_hi, s_lo), inner) {
        let s = &segments[seg];
        let [x0, x1, x2, x3] = [s.x0, s.x1, s.x2, s.x3];
        let outs = xs[k0..k1]
            .iter_mut()
            .zip(ys[k0..k1].iter_mut())
            .zip(zs[k0..k1].iter_mut().zip(ws[k0..k1].iter_mut()));
        for (i, ((x, y), (z, w))) in outs.enumerate() {
            let kf = (k0 + i) as i32 as f32;
            let (hi, lo) = (kf * s_hi, kf * s_lo);
            any_off |= off_segment(hi, lo);
            // `segment_eval`'s u and `bezier_eval`'s value, operation for operation
            let u = (time_diff(hi, lo, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
            let v = 1.0 - u;
            let (b0, b1, b2, b3) = (v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u);
            let comp = |c: usize| x0[c] * b0 + x1[c] * b1 + x2[c] * b2 + x3[c] * b3;
            (*x, *y, *z, *w) = (comp(0), comp(1), comp(2), comp(3));
        }
    }
    if any_off {
        for k in 0..inner {
            let kf = k as i32 as f32;
            let (hi, lo) = (kf * s_hi, kf * s_lo);
            if off_segment(hi, lo) {
                set!(k, at(hi, lo));
            }
        }
    }
    if n > 1 {
        set!(n - 1, at(tr.duration_hi, tr.duration_lo));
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
    let entries = k.max(1) + 1;
    let steps = batch.grid_steps(entries)?;
    let n = batch.len() * entries;
    let mut out: Vec<f32> = crate::error::try_vec(n, "arc-length tables")?;
    // each table is zeroed and built by the thread that builds it (so the
    // pages are first touched there, not by one thread up front)
    let work = |pts: &mut Points, (ti, row): (usize, &mut [MaybeUninit<f32>])| {
        let row = crate::error::zeroed(row);
        table_row(&batch.tracks, &batch.segments, &steps, ti, row, pts)
    };
    let spare = &mut out.spare_capacity_mut()[..n];
    match threads {
        Threads::One => {
            let mut pts = Points::default();
            spare
                .chunks_mut(entries)
                .enumerate()
                .for_each(|r| work(&mut pts, r))
        }
        Threads::All => spare
            .par_chunks_mut(entries)
            .enumerate()
            .for_each_init(Points::default, work),
    }
    // SAFETY: the capacity is at least `n` and the first `n` elements were
    // all initialised above (every chunk of `entries`, `n` a multiple of it)
    unsafe { out.set_len(n) };
    Ok(out)
}
