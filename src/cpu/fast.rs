//! The CPU fast path: f32, power-basis segments walked in time order for
//! grids (eight samples per register, structure of arrays, chosen at run
//! time: [`simd_variant`]), glam's SIMD `Vec4` for single queries, and all
//! cores through rayon. Results agree with the GPU path within its tolerance
//! (tested): the power-basis coefficients are rounded once from the f64
//! segments, and Horner's rule in f32 stays within about 2e-6 of the
//! track's extent.

use super::eval::{GridWalk, time_diff};
use crate::error::Result;
use crate::packed::batch::{Batch, Query};
use crate::packed::layout::{EXTRAP_LINEAR, PackedGrid, PackedQuery, QUERY_REVERSED, TRACK_STEP};
use crate::track::Track;
use glam::Vec4;
use rayon::prelude::*;
use std::mem::MaybeUninit;

/// One segment's power-basis coefficients `a u³ + b u² + c u + d` (f32).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Power {
    /// u³.
    pub a: Vec4,
    /// u².
    pub b: Vec4,
    /// u.
    pub c: Vec4,
    /// 1.
    pub d: Vec4,
}

/// Tracks packed for the fast path: the GPU layout (headers, segment
/// times, packing of queries) plus f32 power-basis coefficients.
#[derive(Debug, Clone, Default)]
pub struct FastBatch {
    /// The packed tracks.
    pub batch: Batch,
    /// Per segment of `batch`, its power basis.
    pub power: Vec<Power>,
}

/// How many threads to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Threads {
    /// The calling thread only.
    One,
    /// rayon's pool (all cores by default).
    All,
}

impl FastBatch {
    /// Packs tracks (the errors of [`Batch::push`]).
    pub fn from_tracks<'a>(tracks: impl IntoIterator<Item = &'a Track>) -> Result<Self> {
        let mut out = Self::default();
        for t in tracks {
            out.batch.push(t)?;
            for s in t.segments() {
                let [a, b, c, d] = s.power();
                out.power.push(Power {
                    a: a.as_vec4(),
                    b: b.as_vec4(),
                    c: c.as_vec4(),
                    d: d.as_vec4(),
                });
            }
        }
        Ok(out)
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.batch.len()
    }

    /// Whether there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.batch.is_empty()
    }

    /// Values of every track at `samples` grid times ([`Batch::grid_time`]),
    /// track-major, written into `out` (`len() * samples` entries).
    ///
    /// Errors: [`crate::Error::TooManySamples`]. Panics never: a short `out`
    /// only gets the tracks that fit.
    pub fn grid_into(&self, samples: usize, out: &mut [Vec4], threads: Threads) -> Result<()> {
        let used = (self.len() * samples).min(out.len());
        // SAFETY: `MaybeUninit<Vec4>` has the layout of `Vec4`, and `fill`
        // leaves every item initialised (it only ever writes whole values)
        let out = unsafe { &mut *(&mut out[..used] as *mut [Vec4] as *mut [MaybeUninit<Vec4>]) };
        let steps = self.batch.grids(samples)?;
        self.fill(samples, &steps, out, threads);
        Ok(())
    }

    /// The grid into `out` (whole rows of `samples`, as many as it holds),
    /// each row zeroed and then computed by the thread that computes it (so
    /// a new buffer's pages are first touched there, in parallel).
    fn fill(
        &self,
        samples: usize,
        steps: &[PackedGrid],
        out: &mut [MaybeUninit<Vec4>],
        threads: Threads,
    ) {
        if samples == 0 {
            return;
        }
        let work = |(j, row): (usize, &mut [MaybeUninit<Vec4>])| {
            self.grid_track(j, &steps[j].step, crate::error::zeroed(row))
        };
        // several tracks per task so that small tracks do not drown in overhead
        let per_task = (16384 / samples).max(1) * samples;
        match threads {
            Threads::One => out
                .chunks_mut(samples)
                .take(self.len())
                .enumerate()
                .for_each(work),
            Threads::All => out
                .par_chunks_mut(per_task)
                .enumerate()
                .for_each(|(c, block)| {
                    let first = c * (per_task / samples);
                    block
                        .chunks_mut(samples)
                        .enumerate()
                        .for_each(|(i, row)| work((first + i, row)));
                }),
        }
    }

    /// [`FastBatch::grid_into`] into a new vector, allocated without a
    /// serial fill (each row is zeroed by the thread that computes it).
    ///
    /// Errors: as [`FastBatch::grid_into`], and [`crate::Error::HostMemory`]
    /// where the vector does not fit.
    pub fn grid(&self, samples: usize, threads: Threads) -> Result<Vec<Vec4>> {
        let steps = self.batch.grids(samples)?;
        // (a product past usize is a room that no allocation has)
        let n = self.len().saturating_mul(samples);
        let mut out: Vec<Vec4> = crate::error::try_vec(n, "grid values")?;
        self.fill(samples, &steps, &mut out.spare_capacity_mut()[..n], threads);
        // SAFETY: the capacity is at least `n`, and `fill` initialised every
        // item of the first `n` (whole rows of `samples` for every track;
        // with `samples = 0`, `n = 0`)
        unsafe { out.set_len(n) };
        Ok(out)
    }

    fn grid_track(&self, j: usize, step: &[f32; 2], row: &mut [Vec4]) {
        grid_row(&self.batch, &self.power, j, step, row)
    }

    /// One packed query's value (the mirror's `eval_track` with the power basis).
    #[inline]
    pub fn query_value(&self, q: &PackedQuery) -> (Vec4, Vec4) {
        let b = &self.batch;
        let tr = &b.tracks[q.track as usize];
        let start = Vec4::from_array(tr.start_value);
        if tr.segment_count == 0 {
            return (start, Vec4::ZERO);
        }
        let rel = q.t_hi + q.t_lo;
        if rel < 0.0 {
            let slope = Vec4::from_array(tr.start_slope);
            return if tr.extrapolation == EXTRAP_LINEAR {
                (start + slope * rel, slope)
            } else {
                (start, Vec4::ZERO)
            };
        }
        let past = time_diff(q.t_hi, q.t_lo, tr.duration_hi, tr.duration_lo);
        let end = Vec4::from_array(tr.end_value);
        if past > 0.0 {
            let slope = Vec4::from_array(tr.end_slope);
            return if tr.extrapolation == EXTRAP_LINEAR {
                (end + slope * past, slope)
            } else {
                (end, Vec4::ZERO)
            };
        }
        if tr.flags & TRACK_STEP != 0 && past >= 0.0 {
            return (end, Vec4::ZERO);
        }
        let seg = super::eval::find_segment(tr, &b.segments, q.t_hi, q.t_lo);
        let s = &b.segments[seg];
        let u = (time_diff(q.t_hi, q.t_lo, s.t_hi, s.t_lo) * s.inv_dt).clamp(0.0, 1.0);
        let p = &self.power[seg];
        let value = ((p.a * u + p.b) * u + p.c) * u + p.d;
        let mut deriv = ((p.a * (3.0 * u) + p.b * 2.0) * u + p.c) * s.inv_dt;
        if q.flags & QUERY_REVERSED != 0 {
            deriv = -deriv;
        }
        (value, deriv)
    }

    /// Values of packed queries ([`Batch::pack_queries`]) into `out`.
    pub fn queries_into(&self, packed: &[PackedQuery], out: &mut [Vec4], threads: Threads) {
        let f = |(q, o): (&PackedQuery, &mut Vec4)| *o = self.query_value(q).0;
        match threads {
            Threads::One => packed.iter().zip(out.iter_mut()).for_each(f),
            Threads::All => packed
                .par_iter()
                .zip(out.par_iter_mut())
                .with_min_len(4096)
                .for_each(f),
        }
    }

    /// Each query's value, in query order (errors of [`Batch::pack_queries`]).
    pub fn queries(&self, queries: &[Query], threads: Threads) -> Result<Vec<Vec4>> {
        let packed = self.batch.pack_queries(queries)?;
        let mut out = vec![Vec4::ZERO; packed.len()];
        self.queries_into(&packed, &mut out, threads);
        Ok(out)
    }
}

/// The SIMD extensions the fast path's grid (and the table and crowd
/// mirrors, compiled for the same targets) run with on this CPU, chosen at
/// run time: "AVX2+FMA" or "SSE4.1" on x86-64, "NEON" on AArch64, else
/// "baseline". Every variant gives the same results bit for bit (the same
/// operations in the same order, 8 samples a step where the registers hold
/// them; with AVX2, explicit AVX2 code: eight samples per register for each
/// component, then a transpose into `Vec4`s).
pub fn simd_variant() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "AVX2+FMA";
        }
        if std::arch::is_x86_feature_detected!("sse4.1") {
            return "SSE4.1";
        }
    }
    #[cfg(target_arch = "aarch64")]
    {
        if std::arch::is_aarch64_feature_detected!("neon") {
            return "NEON";
        }
    }
    "baseline"
}

/// One track's grid row: the power-basis segments walked in time order.
/// Compiled for AVX2+FMA, SSE4.1 and NEON as well as the baseline, and
/// dispatched at run time ([`simd_variant`]).
#[multiversion::multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
fn grid_row(batch: &Batch, power: &[Power], j: usize, step: &[f32; 2], row: &mut [Vec4]) {
    // the AVX2 clone evaluates eight samples with explicit AVX2 code
    let avx2 = multiversion::target::match_target! {
        "x86_64+avx2+fma" => true,
        _ => false,
    };
    let tr = &batch.tracks[j];
    let n = row.len();
    if tr.segment_count == 0 {
        row.fill(Vec4::from_array(tr.start_value));
        return;
    }
    let first = tr.first_segment as usize;
    let end = first + tr.segment_count as usize;
    let segs = &batch.segments;
    let (s_hi, s_lo) = (step[0], step[1]);
    // every sample but the last (which sits exactly on the last key)
    let inner = if n > 1 { n - 1 } else { n };
    for (seg, k0, k1) in GridWalk::new(tr, segs, (s_hi, s_lo), inner) {
        let s = &segs[seg];
        span(
            &power[seg],
            (s.t_hi, s.t_lo, s.inv_dt),
            (s_hi, s_lo),
            k0,
            &mut row[k0..k1],
            avx2,
        );
    }
    if n > 1 {
        row[n - 1] = if tr.flags & TRACK_STEP != 0 {
            Vec4::from_array(tr.end_value)
        } else {
            let p = &power[end - 1];
            let s = &segs[end - 1];
            let u = (time_diff(tr.duration_hi, tr.duration_lo, s.t_hi, s.t_lo) * s.inv_dt)
                .clamp(0.0, 1.0);
            ((p.a * u + p.b) * u + p.c) * u + p.d
        };
    } else if n == 1 {
        let p = &power[first];
        row[0] = p.d;
    }
}

/// Samples `k0 ..` of one segment (power basis `p`, start `t_hi + t_lo`,
/// 1 / duration `inv`) at grid times `k × (s_hi + s_lo)` into `out`: eight
/// at a time as structure of arrays (the u's, then each component's
/// Horner's rule across the eight, then the eight `Vec4`s), the rest one by
/// one, with the same operations either way.
#[inline(always)]
fn span(
    p: &Power,
    (t_hi, t_lo, inv): (f32, f32, f32),
    (s_hi, s_lo): (f32, f32),
    k0: usize,
    out: &mut [Vec4],
    avx2: bool,
) {
    let _ = avx2;
    let u_at = |k: usize| {
        let kf = k as i32 as f32;
        (((kf * s_hi - t_hi) + (kf * s_lo - t_lo)) * inv).clamp(0.0, 1.0)
    };
    let (a, b, c, d) = (
        p.a.to_array(),
        p.b.to_array(),
        p.c.to_array(),
        p.d.to_array(),
    );
    let mut chunks = out.chunks_exact_mut(8);
    let mut k = k0;
    for chunk in &mut chunks {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            let chunk: &mut [Vec4; 8] = chunk.try_into().expect("a chunk of 8");
            // SAFETY: `avx2` is set only in code compiled for (and run on)
            // CPUs with AVX2
            unsafe { span8_avx2(p, (t_hi, t_lo, inv), (s_hi, s_lo), k, chunk) };
            k += 8;
            continue;
        }
        let mut u = [0.0f32; 8];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = u_at(k + i);
        }
        let mut x = [[0.0f32; 8]; 4];
        for (comp, xc) in x.iter_mut().enumerate() {
            for (i, v) in xc.iter_mut().enumerate() {
                *v = ((a[comp] * u[i] + b[comp]) * u[i] + c[comp]) * u[i] + d[comp];
            }
        }
        for (i, slot) in chunk.iter_mut().enumerate() {
            *slot = Vec4::new(x[0][i], x[1][i], x[2][i], x[3][i]);
        }
        k += 8;
    }
    let rest = chunks.into_remainder();
    #[cfg(target_arch = "x86_64")]
    if avx2 && !rest.is_empty() {
        // the last few samples of the segment: eight computed, some kept
        let mut eight = [Vec4::ZERO; 8];
        // SAFETY: as above
        unsafe { span8_avx2(p, (t_hi, t_lo, inv), (s_hi, s_lo), k, &mut eight) };
        rest.copy_from_slice(&eight[..rest.len()]);
        return;
    }
    for (i, slot) in rest.iter_mut().enumerate() {
        let u = u_at(k + i);
        *slot = ((p.a * u + p.b) * u + p.c) * u + p.d;
    }
}

/// [`span`]'s eight samples `k .. k + 8` with AVX2: the u's, each
/// component's Horner's rule in one register of eight, then a 4 × 8
/// transpose into eight `Vec4`s (four 32-byte stores). The same operations
/// as [`span`]'s portable code (no fused multiply-add; `clamp` as
/// `min(1, max(0, u))`, which keeps a NaN and −0 as `f32::clamp` does), so
/// the same results bit for bit.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn span8_avx2(
    p: &Power,
    (t_hi, t_lo, inv): (f32, f32, f32),
    (s_hi, s_lo): (f32, f32),
    k: usize,
    out: &mut [Vec4; 8],
) {
    use std::arch::x86_64::*;
    let set = _mm256_set1_ps;
    let kv = _mm256_add_epi32(
        _mm256_set1_epi32(k as i32),
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
    );
    let kf = _mm256_cvtepi32_ps(kv);
    let hi = _mm256_sub_ps(_mm256_mul_ps(kf, set(s_hi)), set(t_hi));
    let lo = _mm256_sub_ps(_mm256_mul_ps(kf, set(s_lo)), set(t_lo));
    let u = _mm256_mul_ps(_mm256_add_ps(hi, lo), set(inv));
    // max/min return their second operand when either is NaN
    let u = _mm256_min_ps(set(1.0), _mm256_max_ps(set(0.0), u));
    let horner = |c: usize| {
        let (a, b, cc, d) = (p.a[c], p.b[c], p.c[c], p.d[c]);
        let x = _mm256_add_ps(_mm256_mul_ps(set(a), u), set(b));
        let x = _mm256_add_ps(_mm256_mul_ps(x, u), set(cc));
        _mm256_add_ps(_mm256_mul_ps(x, u), set(d))
    };
    let (x, y, z, w) = (horner(0), horner(1), horner(2), horner(3));
    let t0 = _mm256_unpacklo_ps(x, y);
    let t1 = _mm256_unpackhi_ps(x, y);
    let t2 = _mm256_unpacklo_ps(z, w);
    let t3 = _mm256_unpackhi_ps(z, w);
    let r0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let r1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let r2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let r3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let dst = out.as_mut_ptr() as *mut f32;
    // SAFETY: `out` holds eight `Vec4`s, 32 contiguous f32s
    unsafe {
        _mm256_storeu_ps(dst, _mm256_permute2f128_ps::<0x20>(r0, r1));
        _mm256_storeu_ps(dst.add(8), _mm256_permute2f128_ps::<0x20>(r2, r3));
        _mm256_storeu_ps(dst.add(16), _mm256_permute2f128_ps::<0x31>(r0, r1));
        _mm256_storeu_ps(dst.add(24), _mm256_permute2f128_ps::<0x31>(r2, r3));
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn avx2_span_equals_the_portable_span_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let v = |r: &mut rand_chacha::ChaCha8Rng, m: f32| {
            Vec4::from_array(std::array::from_fn(|_| r.random_range(-m..m)))
        };
        let mut differ = 0;
        for _ in 0..5000 {
            let m = 10f32.powf(r.random_range(-3.0..4.0));
            let p = Power {
                a: v(&mut r, m),
                b: v(&mut r, m),
                c: v(&mut r, m),
                d: v(&mut r, m),
            };
            let dt = 10f32.powf(r.random_range(-2.0..2.0));
            let t = (
                r.random_range(0.0..1e4),
                r.random_range(-1e-4..1e-4),
                1.0 / dt,
            );
            let n: usize = r.random_range(8..40);
            // steps that put some samples before the segment and some past it
            let step = (dt * r.random_range(0.01..0.2), r.random_range(-1e-7..1e-7));
            let k0 = ((t.0 / step.0) as usize).saturating_sub(r.random_range(0..8));
            let (mut want, mut got) = (vec![Vec4::ZERO; n], vec![Vec4::ZERO; n]);
            span(&p, t, step, k0, &mut want, false);
            span(&p, t, step, k0, &mut got, true);
            let bits = |x: &[Vec4]| -> Vec<u32> {
                x.iter()
                    .flat_map(|v| v.to_array().map(f32::to_bits))
                    .collect()
            };
            assert_eq!(bits(&got), bits(&want));
            // negative control: another segment gives other values
            let q = Power { a: p.a * 2.0, ..p };
            span(&q, t, step, k0, &mut got, true);
            differ += (bits(&got) != bits(&want)) as usize;
        }
        assert!(differ > 4000, "{differ}");
    }
}
