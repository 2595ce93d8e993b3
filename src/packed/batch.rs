//! Host-side packing: many tracks become one array of track headers and one
//! array of cubic segments (the layout of [`crate::packed::layout`]), which the
//! GPU and the CPU f32 path both evaluate.

use crate::error::{At, Error, Result};
use crate::interp::Interpolation;
use crate::packed::layout::{
    EXTRAP_CLAMP, EXTRAP_LINEAR, MAX_TIME, NO_SLOW_POINT, PackedGrid, PackedQuery, PackedSegment,
    PackedTrack, QUERY_REVERSED, ROT_CUBIC, ROT_NLERP, ROT_SHIFT, ROT_SLERP, ROT_SQUAD, TRACK_STEP,
    split, split_step,
};
use crate::rotation::{RotationInterpolation, RotationTrack};
use crate::track::{Extrapolation, Track, wrap_time};
use glam::DVec4;
use std::ops::Range;

/// Most grid samples per track: the sample index must be exact in f32 and
/// leave bits for the spacing ([`split_step`]).
pub const MAX_GRID_SAMPLES: usize = 1 << 20;

/// One query of the list shape: track `track` at absolute time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Query {
    /// Index of the track in the batch.
    pub track: u32,
    /// Time (any f64; outside the keys the track's extrapolation applies).
    pub t: f64,
}

/// What the host keeps of each packed track, in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackInfo {
    /// First key time.
    pub t0: f64,
    /// Last key time.
    pub tn: f64,
    /// Extrapolation mode.
    pub extrapolation: Extrapolation,
    /// Components per value.
    pub dim: usize,
    /// [`Track::extent`] (1 for rotations).
    pub extent: f64,
    /// For a rotation track, its interpolation; its values are unit
    /// quaternions and its derivatives world-frame angular velocities.
    pub rotation: Option<RotationInterpolation>,
}

/// Many tracks packed for evaluation in f32 (GPU or CPU).
///
/// ```
/// use inbetween::{Batch, Interpolation, Query, Track};
/// let a = Track::from_pairs("a", &[(0.0, 0.0), (1.0, 1.0)], Interpolation::Linear)?;
/// let b = Track::from_pairs("b", &[(0.0, 5.0), (2.0, 1.0), (3.0, 2.0)], Interpolation::CatmullRom)?;
/// let batch = Batch::from_tracks([&a, &b])?;  // f32 layout, checked
/// let out = inbetween::cpu::eval::queries(&batch, &[Query { track: 0, t: 0.25 }, Query { track: 1, t: 2.0 }], false)?;
/// assert_eq!(out.values[0][0], 0.25);         // the CPU mirror of the GPU kernel
/// assert_eq!(out.values[1][0], 1.0);
/// # Ok::<(), inbetween::Error>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// One header per track; `first_segment` indexes [`Batch::segments`].
    pub tracks: Vec<PackedTrack>,
    /// Every track's segments, track after track.
    pub segments: Vec<PackedSegment>,
    /// The f64 facts of each track.
    pub info: Vec<TrackInfo>,
}

fn f32x4(at: impl Fn() -> At, what: &'static str, v: DVec4) -> Result<[f32; 4]> {
    let a = v.as_vec4().to_array();
    match a.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(Error::NonFinite {
            at: at(),
            what,
            value: v[i],
        }),
        None => Ok(a),
    }
}

/// One segment starting `start` after its track's first key, lasting `dt`,
/// with four controls (Bezier control points, or a rotation segment's).
/// `at(k)` names key `k` of the track: the first two controls belong to
/// the key the segment leaves (`k = 0`), the last two to the key it
/// reaches (`k = 1`).
fn pack_segment(
    at: impl Fn(usize) -> At,
    start: f64,
    dt: f64,
    x: [DVec4; 4],
) -> Result<PackedSegment> {
    let (t_hi, t_lo) = split(start);
    let what = "control point in f32";
    Ok(PackedSegment {
        x0: f32x4(|| at(0), what, x[0])?,
        x1: f32x4(|| at(0), what, x[1])?,
        x2: f32x4(|| at(1), what, x[2])?,
        x3: f32x4(|| at(1), what, x[3])?,
        t_hi,
        t_lo,
        inv_dt: (1.0 / dt) as f32,
        dt: dt as f32,
        slow: [NO_SLOW_POINT; 4],
    })
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Packs every track in order. Errors: [`Error::Unsupported`] for the
    /// global interpolants (polynomial, Lagrange, barycentric), which are
    /// not cubic segments, and [`Error::NonFinite`] for a value that
    /// overflows f32.
    pub fn from_tracks<'a>(tracks: impl IntoIterator<Item = &'a Track>) -> Result<Self> {
        let mut b = Self::new();
        for t in tracks {
            b.push(t)?;
        }
        Ok(b)
    }

    /// Appends one track; returns its index.
    pub fn push(&mut self, track: &Track) -> Result<u32> {
        let name = track.name();
        if !track.interpolation().is_piecewise() {
            return Err(Error::Unsupported {
                at: At::channel(name),
                why: format!(
                    "{} interpolation is a global polynomial, not cubic segments; it runs on the CPU only",
                    track.interpolation().name()
                ),
            });
        }
        let (t0, tn) = track.range();
        // the keys' own values first, so the error names the key whose
        // value is too large rather than a handle computed from it
        for (i, k) in track.keys().iter().enumerate() {
            f32x4(|| At::key(name, i), "value in f32", k.v)?;
        }
        // with their slow points, where |p'| dips and the arc-length
        // pieces split
        let pieces = track.segments().iter().enumerate().map(|(i, s)| {
            let (u, n) = track.segment_slow_points(i);
            let mut slow = [NO_SLOW_POINT; 4];
            for (k, &x) in u[..n].iter().enumerate() {
                slow[k] = x as f32;
            }
            (i, s.t0, s.dt, s.bezier(), slow)
        });
        let first = self.push_segments(name, t0, pieces)?;
        let at = || At::channel(name);
        let start = track.eval_full(t0);
        let end = track.end_eval();
        let ends = [
            f32x4(at, "value in f32", start.value)?,
            f32x4(at, "slope in f32", start.d1)?,
            f32x4(at, "value in f32", end.value)?,
            f32x4(at, "slope in f32", end.d1)?,
        ];
        let extrapolation = match track.extrapolation() {
            Extrapolation::Linear => EXTRAP_LINEAR,
            _ => EXTRAP_CLAMP,
        };
        let step = track.interpolation() == Interpolation::Step;
        let info = TrackInfo {
            t0,
            tn,
            extrapolation: track.extrapolation(),
            dim: track.dim(),
            extent: track.extent(),
            rotation: None,
        };
        Ok(self.push_header(
            first,
            ends,
            extrapolation,
            if step { TRACK_STEP } else { 0 },
            info,
        ))
    }

    /// Appends the segments `(i, start, duration, controls)` of track
    /// `name`, whose first key is at `t0`; a segment with index `i` lies
    /// between keys `i` and `i + 1` (what an f32 overflow error names).
    /// Returns the first's index.
    fn push_segments(
        &mut self,
        name: &str,
        t0: f64,
        segments: impl Iterator<Item = (usize, f64, f64, [DVec4; 4], [f32; 4])>,
    ) -> Result<usize> {
        let first = self.segments.len();
        for (i, start, dt, x, slow) in segments {
            let mut s = pack_segment(|k| At::key(name, i + k), start - t0, dt, x)?;
            s.slow = slow;
            self.segments.push(s);
        }
        Ok(first)
    }

    /// Appends the header of the track whose segments start at `first`:
    /// `ends` = start value, start slope, end value, end slope; its
    /// extrapolation and flags; and its host facts. Returns its index.
    fn push_header(
        &mut self,
        first: usize,
        ends: [[f32; 4]; 4],
        extrapolation: u32,
        flags: u32,
        info: TrackInfo,
    ) -> u32 {
        let (duration_hi, duration_lo) = split(info.tn - info.t0);
        let (t0_hi, t0_lo) = split(info.t0);
        self.tracks.push(PackedTrack {
            start_value: ends[0],
            start_slope: ends[1],
            end_value: ends[2],
            end_slope: ends[3],
            first_segment: first as u32,
            segment_count: (self.segments.len() - first) as u32,
            extrapolation,
            flags,
            duration_hi,
            duration_lo,
            t0_hi,
            t0_lo,
        });
        self.info.push(info);
        (self.tracks.len() - 1) as u32
    }

    /// Appends one rotation track; returns its index. Its values are unit
    /// quaternions `[x, y, z, w]`; its derivative is the world-frame
    /// angular velocity `[ωx, ωy, ωz, 0]` in radians per unit time. Cycle
    /// and ping-pong wrap as for other tracks; clamp holds the end keys.
    pub fn push_rotation(&mut self, track: &RotationTrack) -> Result<u32> {
        let name = track.name();
        let (t0, tn) = track.range();
        let first = self.push_segments(
            name,
            t0,
            track
                .segments()
                .iter()
                .enumerate()
                .map(|(i, s)| (i, s.t0, s.dt, s.x, [NO_SLOW_POINT; 4])),
        )?;
        let keys = track.keys();
        let q = |k: usize| DVec4::from(keys[k].q).as_vec4().to_array();
        let kind = match track.interpolation() {
            RotationInterpolation::Slerp => ROT_SLERP,
            RotationInterpolation::Squad | RotationInterpolation::KochanekBartels => ROT_SQUAD,
            RotationInterpolation::CubicSpline => ROT_CUBIC,
            RotationInterpolation::Nlerp | RotationInterpolation::Step => ROT_NLERP,
        };
        let step = track.interpolation() == RotationInterpolation::Step;
        let info = TrackInfo {
            t0,
            tn,
            extrapolation: track.extrapolation(),
            dim: 4,
            extent: 1.0,
            rotation: Some(track.interpolation()),
        };
        let ends = [q(0), [0.0; 4], q(keys.len() - 1), [0.0; 4]];
        let flags = (kind << ROT_SHIFT) | if step { TRACK_STEP } else { 0 };
        Ok(self.push_header(first, ends, EXTRAP_CLAMP, flags, info))
    }

    /// Every track at every one of `times`, track-major: query
    /// `j * times.len() + k` is track `j` at `times[k]` (what a bake of
    /// channels with different key ranges at common frame times needs).
    pub fn every_track_at(&self, times: &[f64]) -> Vec<Query> {
        (0..self.len() as u32)
            .flat_map(|track| times.iter().map(move |&t| Query { track, t }))
            .collect()
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// Whether there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// The time of grid sample `k` of `samples` on track `track`:
    /// `t_0 + k (t_n − t_0)/(samples − 1)`, the last one exactly `t_n`, and
    /// `t_0` when `samples` is 1.
    pub fn grid_time(&self, track: usize, k: usize, samples: usize) -> f64 {
        let i = &self.info[track];
        if samples > 1 && k + 1 == samples {
            i.tn
        } else if samples > 1 {
            i.t0 + k as f64 * ((i.tn - i.t0) / (samples - 1) as f64)
        } else {
            i.t0
        }
    }

    /// Every track's grid of `samples` times ([`PackedGrid`]): the spacing
    /// as a split two-float ([`split_step`]), and the tables of `samples`
    /// entries laid out track after track.
    ///
    /// Errors: [`Error::TooManySamples`] past [`MAX_GRID_SAMPLES`].
    pub fn grids(&self, samples: usize) -> Result<Vec<PackedGrid>> {
        self.grids_of(|_| samples)
    }

    /// As [`Batch::grids`] with `samples[j]` grid times on track `j` (table
    /// entries: `K + 1` for `K` intervals), each table starting where the
    /// one before ends.
    ///
    /// Errors: [`Error::Usage`] when `samples` does not have one count per
    /// track or a count is 0; [`Error::TooManySamples`] past
    /// [`MAX_GRID_SAMPLES`].
    pub fn grids_sized(&self, samples: &[usize]) -> Result<Vec<PackedGrid>> {
        if samples.len() != self.len() {
            return Err(Error::Usage(format!(
                "{} grid sizes for {} tracks",
                samples.len(),
                self.len()
            )));
        }
        if let Some(j) = samples.iter().position(|&n| n == 0) {
            return Err(Error::Usage(format!("track {j}: a grid of 0 samples")));
        }
        self.grids_of(|j| samples[j])
    }

    fn grids_of(&self, samples: impl Fn(usize) -> usize) -> Result<Vec<PackedGrid>> {
        let mut base = 0u32;
        self.info
            .iter()
            .enumerate()
            .map(|(j, i)| {
                let n = samples(j);
                if n > MAX_GRID_SAMPLES {
                    return Err(Error::TooManySamples {
                        samples: n,
                        max: MAX_GRID_SAMPLES,
                    });
                }
                let step = if n > 1 {
                    (i.tn - i.t0) / (n - 1) as f64
                } else {
                    0.0
                };
                let (step_hi, step_lo) = split_step(step, n as u32);
                let g = PackedGrid {
                    step: [step_hi, step_lo],
                    samples: n as u32,
                    table_base: base,
                };
                // (wrapping: a stage's offsets are differences within one
                // table buffer, which fits in u32)
                base = base.wrapping_add(n as u32);
                Ok(g)
            })
            .collect()
    }

    /// Packs queries: the time becomes relative to the track's first key,
    /// wrapped for cycle / ping-pong in f64 exactly as [`Track::eval_full`]
    /// wraps it, and split into a two-float.
    ///
    /// Outside the keys a clamped track's time is clamped to one unit past
    /// its ends (the values held there are the same), so any finite time
    /// works; a linearly extrapolated track needs `|t − t_0| ≤`
    /// [`MAX_TIME`].
    ///
    /// Errors: [`Error::BadQuery`] for a track index out of range,
    /// [`Error::NonFiniteQuery`] for a NaN or infinite time,
    /// [`Error::OutOfRange`] for a linear-extrapolation time past
    /// [`MAX_TIME`].
    pub fn pack_queries(&self, queries: &[Query]) -> Result<Vec<PackedQuery>> {
        queries
            .iter()
            .enumerate()
            .map(|(qi, q)| self.pack_query(qi, *q))
            .collect()
    }

    /// One query of [`Batch::pack_queries`], `qi` its index in errors.
    ///
    /// Errors: those of [`Batch::pack_queries`].
    pub fn pack_query(&self, qi: usize, q: Query) -> Result<PackedQuery> {
        let info = self.info.get(q.track as usize).ok_or(Error::BadQuery {
            query: qi,
            track: q.track as usize,
            tracks: self.len(),
        })?;
        if !q.t.is_finite() {
            return Err(Error::NonFiniteQuery {
                query: qi,
                value: q.t,
            });
        }
        let (tw, sign) = wrap_time(q.t, info.t0, info.tn, info.extrapolation);
        let mut rel = tw - info.t0;
        let d = info.tn - info.t0;
        if info.extrapolation != Extrapolation::Linear || info.rotation.is_some() {
            // outside the keys a clamped track holds its end values
            // whatever the distance: keep the time where f32 holds it
            rel = rel.clamp(-1.0, d + 1.0);
        }
        if rel.abs() > MAX_TIME {
            return Err(Error::OutOfRange {
                what: format!("query {qi}: time (from its track's first key)"),
                value: q.t,
                limit: MAX_TIME,
            });
        }
        let (t_hi, t_lo) = split(rel);
        Ok(PackedQuery {
            track: q.track,
            flags: if sign < 0.0 { QUERY_REVERSED } else { 0 },
            t_hi,
            t_lo,
        })
    }

    /// Splits the tracks into consecutive ranges whose segments number at
    /// most `max_segments` each (a track with more gets a range of its own).
    pub fn segment_chunks(&self, max_segments: usize) -> Vec<Range<usize>> {
        let mut out = vec![];
        let mut start = 0;
        let mut count = 0usize;
        for (i, t) in self.tracks.iter().enumerate() {
            let n = t.segment_count as usize;
            if i > start && count + n > max_segments {
                out.push(start..i);
                start = i;
                count = 0;
            }
            count += n;
        }
        if start < self.tracks.len() {
            out.push(start..self.tracks.len());
        }
        out
    }

    /// The headers and segments of tracks `range`, with `first_segment`
    /// rebased to the returned segment slice.
    pub fn chunk(&self, range: Range<usize>) -> (Vec<PackedTrack>, &[PackedSegment]) {
        let tracks = &self.tracks[range];
        let Some(first) = tracks.first() else {
            return (vec![], &[]);
        };
        let base = first.first_segment;
        let last = tracks[tracks.len() - 1];
        let end = (last.first_segment + last.segment_count) as usize;
        let rebased = tracks
            .iter()
            .map(|t| PackedTrack {
                first_segment: t.first_segment - base,
                ..*t
            })
            .collect();
        (rebased, &self.segments[base as usize..end])
    }
}

/// Evaluation results in f32: one value per query, and one derivative per
/// query when derivatives were asked for (else `derivs` is empty).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    /// Values (components past the track's dimension are zero).
    pub values: Vec<[f32; 4]>,
    /// d/dt, or empty.
    pub derivs: Vec<[f32; 4]>,
}
