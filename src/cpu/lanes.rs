//! The crowd mirror eight agents at a time: [`crowd_agent`]'s stages as
//! structure of arrays, one agent per lane, for crowds with Newton steps.
//! The table and segment searches go in lockstep (no branch on their
//! comparisons), and the Gauss-Legendre nodes of every arc and the Newton
//! step's speed are evaluated for the eight agents' segments at once (the
//! segments gathered into columns once and used by every Newton step and
//! the end speeds of the Hermite start); the
//! final point is evaluated lane by lane on `Vec4`s as `eval_track` does.
//! Every lane performs [`crowd_agent`]'s operations in its order, so the
//! results are the same bit for bit (tested). A lane whose agent needs what
//! the lanes do not do (an arc over several key segments, a time past an
//! end of its track, a track without segments or of rotations) is computed
//! again by [`crowd_agent`].

use super::eval::{Sample, grid_time, norm, segment_eval, time_diff};
use super::sample::{GL_W, GL_X, SampleInputs, crowd_agent, sideways, sigma};
use crate::packed::layout::{
    LOOP_PING_PONG, LOOP_REPEAT, PackedAgent, PackedFrame, PackedSegment, PackedTrack, ROT_MASK,
    ROT_SHIFT, SIDE_NONE, TRACK_STEP,
};
use glam::Vec4;

/// Agents per group.
pub const LANES: usize = 8;

/// [`crowd_agent`] for each of `agents`: positions into `values`, headings
/// into `derivs` (as many as all three hold), eight agents at a time where
/// there are Newton steps (without them the lanes' bookkeeping costs more
/// than their arithmetic saves: one by one then). Returns how many were
/// computed one by one (all of them without Newton steps, else the
/// remainder of the groups and the lanes handed back to [`crowd_agent`]).
/// Compiled for AVX2+FMA, SSE4.1 and NEON as well as the baseline and
/// chosen at run time (the same results bit for bit: the same operations).
#[multiversion::multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
pub fn crowd_agents(
    inp: &SampleInputs,
    agents: &[PackedAgent],
    frame: &PackedFrame,
    values: &mut [[f32; 4]],
    derivs: &mut [[f32; 4]],
) -> usize {
    let n = agents.len().min(values.len()).min(derivs.len());
    let mut alone = 0;
    let mut put = |i: usize, s: Sample| {
        values[i] = s.value.to_array();
        derivs[i] = s.deriv.to_array();
    };
    let groups = if inp.newton > 0 { n / LANES } else { 0 };
    for g in 0..groups {
        let group: &[PackedAgent; LANES] = agents[g * LANES..(g + 1) * LANES]
            .try_into()
            .expect("a group of LANES agents");
        let (out, by_itself) = lanes(inp, group, frame);
        for l in 0..LANES {
            let s = if by_itself[l] {
                alone += 1;
                crowd_agent(inp, &group[l], frame)
            } else {
                let s = out[l];
                Sample {
                    value: sideways(s.value, s.deriv, &group[l], frame, 1.0),
                    deriv: s.deriv,
                }
            };
            put(g * LANES + l, s);
        }
    }
    for (i, a) in agents.iter().enumerate().take(n).skip(groups * LANES) {
        alone += 1;
        put(i, crowd_agent(inp, a, frame));
    }
    alone
}

/// `[f(0), …, f(LANES − 1)]`, inlined where it is used (so that it is
/// compiled for the caller's instruction set).
#[inline(always)]
fn each<T: Copy + Default>(mut f: impl FnMut(usize) -> T) -> [T; LANES] {
    let mut out = [T::default(); LANES];
    for (l, o) in out.iter_mut().enumerate() {
        *o = f(l);
    }
    out
}

/// One segment per lane, structure of arrays: control point `p`,
/// component `c`, lane `l` at `x[p][c][l]`.
struct SegLanes {
    x: [[[f32; LANES]; 4]; 4],
    t_hi: [f32; LANES],
    t_lo: [f32; LANES],
    inv_dt: [f32; LANES],
    dt: [f32; LANES],
    /// The slow points' `u` (`PackedSegment::slow`).
    slow: [[f32; LANES]; 2],
}

impl SegLanes {
    #[inline(always)]
    fn gather(segments: &[PackedSegment], seg: &[usize; LANES]) -> Self {
        let mut g = Self {
            x: [[[0.0; LANES]; 4]; 4],
            t_hi: [0.0; LANES],
            t_lo: [0.0; LANES],
            inv_dt: [0.0; LANES],
            dt: [0.0; LANES],
            slow: [[0.0; LANES]; 2],
        };
        for l in 0..LANES {
            let s = &segments[seg[l]];
            for (p, xp) in [s.x0, s.x1, s.x2, s.x3].iter().enumerate() {
                for (c, &x) in xp.iter().enumerate() {
                    g.x[p][c][l] = x;
                }
            }
            (g.t_hi[l], g.t_lo[l], g.inv_dt[l], g.dt[l]) = (s.t_hi, s.t_lo, s.inv_dt, s.dt);
            (g.slow[0][l], g.slow[1][l]) = (s.slow[0], s.slow[1]);
        }
        g
    }

    /// `segment_eval`'s derivative (`bezier_eval`'s times `inv_dt`) of
    /// component `c` at `u`, lane by lane.
    #[inline(always)]
    fn deriv(&self, c: usize, u: &[f32; LANES]) -> [f32; LANES] {
        let [x0, x1, x2, x3] = [&self.x[0][c], &self.x[1][c], &self.x[2][c], &self.x[3][c]];
        each(|l| {
            let (u, v) = (u[l], 1.0 - u[l]);
            3.0 * ((x1[l] - x0[l]) * (v * v)
                + (x2[l] - x1[l]) * (2.0 * v * u)
                + (x3[l] - x2[l]) * (u * u))
                * self.inv_dt[l]
        })
    }

    /// The norm of the derivative at `u` as `norm` computes it.
    #[inline(always)]
    fn speed(&self, u: &[f32; LANES]) -> [f32; LANES] {
        let d = [
            self.deriv(0, u),
            self.deriv(1, u),
            self.deriv(2, u),
            self.deriv(3, u),
        ];
        each(|l| {
            ((d[0][l] * d[0][l] + d[2][l] * d[2][l]) + (d[1][l] * d[1][l] + d[3][l] * d[3][l]))
                .sqrt()
        })
    }
}

/// `find_segment` for each lane's track at its time, the searches in
/// lockstep; 0 for a lane in `skip` (segments must not be empty).
#[inline(always)]
fn find_segments(
    tracks: &[PackedTrack],
    segments: &[PackedSegment],
    ti: &[usize; LANES],
    skip: &[bool; LANES],
    q: &[(f32, f32); LANES],
) -> [usize; LANES] {
    let (mut lo, mut hi) = ([0usize; LANES], [1usize; LANES]);
    for l in 0..LANES {
        if !skip[l] {
            let tr = &tracks[ti[l]];
            lo[l] = tr.first_segment as usize;
            hi[l] = lo[l] + tr.segment_count as usize;
        }
    }
    let longest = (0..LANES).map(|l| hi[l] - lo[l]).max().unwrap_or(0);
    for _ in 0..passes(longest) {
        for l in 0..LANES {
            let go = hi[l] - lo[l] > 1;
            let mid = (lo[l] + hi[l]) / 2;
            let s = &segments[mid.min(segments.len() - 1)];
            let right = time_diff(q[l].0, q[l].1, s.t_hi, s.t_lo) >= 0.0;
            lo[l] = if go && right { mid } else { lo[l] };
            hi[l] = if go && !right { mid } else { hi[l] };
        }
    }
    lo
}

/// How many halvings a binary search over a range of `n` takes at most
/// (`⌈log₂ n⌉`: a range of `n` leaves at most `⌈n/2⌉`).
#[inline(always)]
fn passes(n: usize) -> u32 {
    if n <= 1 {
        0
    } else {
        usize::BITS - (n - 1).leading_zeros()
    }
}

/// `agent_tau` for each lane: both loop rules computed, one chosen (the
/// same operations; calling `agent_tau` per lane measured 3–5% slower on
/// the whole crowd, its branches and `floor` calls not widened).
#[inline(always)]
fn agent_taus(a: &[PackedAgent; LANES], frame: &PackedFrame) -> ([f32; LANES], [f32; LANES]) {
    let (mut tau, mut sign) = ([0.0f32; LANES], [1.0f32; LANES]);
    for l in 0..LANES {
        let a = &a[l];
        let s = frame.time_hi - a.start_hi;
        let bb = s - frame.time_hi;
        let err = (frame.time_hi - (s - bb)) + (-a.start_hi - bb);
        let lo = err + (frame.time_lo - a.start_lo);
        let once = ((s + lo) * a.inv_duration).clamp(0.0, 1.0);
        let n = ((s + lo) * a.inv_duration).floor();
        let r = ((s - n * a.duration_hi) + lo) - n * a.duration_lo;
        let v = r * a.inv_duration;
        let m = n + v.floor();
        let x = v - v.floor();
        let looping = a.loop_mode == LOOP_REPEAT || a.loop_mode == LOOP_PING_PONG;
        let back = a.loop_mode == LOOP_PING_PONG && m - 2.0 * (m * 0.5).floor() != 0.0;
        tau[l] = if !looping {
            once
        } else if back {
            1.0 - x
        } else {
            x
        };
        sign[l] = if looping && back { -1.0 } else { 1.0 };
    }
    (tau, sign)
}

/// `min(end, d)` for each lane's segment `s` (the one holding `t0`, the
/// track's last when `last`; `end` its end as an offset from `t0`), and
/// whether the lane's interval `[t0, t0 + d]` reaches past that segment
/// (`newton_in_interval` then looks at the next one) or holds one of its
/// slow points (where the pieces split too).
#[inline(always)]
fn beyond_segment(
    s: &SegLanes,
    last: &[bool; LANES],
    t0: &[(f32, f32); LANES],
    d: &[f32; LANES],
) -> ([f32; LANES], [bool; LANES]) {
    let mut b = [0.0f32; LANES];
    let mut beyond = [false; LANES];
    for l in 0..LANES {
        let start = time_diff(s.t_hi[l], s.t_lo[l], t0[l].0, t0[l].1);
        let end = start + s.dt[l];
        b[l] = end.min(d[l]);
        // (a slow point inside splits the interval into pieces too)
        let inside = |u: f32| {
            let x = start + u * s.dt[l];
            x > 0.0 && x < b[l]
        };
        beyond[l] = !(end >= d[l] || last[l]) || inside(s.slow[0][l]) || inside(s.slow[1][l]);
    }
    (b, beyond)
}

/// `speed_on` at `t0 + d` for each lane on its segment `s`.
#[inline(always)]
fn speed_on_segment(s: &SegLanes, t0: &[(f32, f32); LANES], d: &[f32; LANES]) -> [f32; LANES] {
    let u: [f32; LANES] = each(|l| {
        (time_diff(t0[l].0, t0[l].1 + d[l], s.t_hi[l], s.t_lo[l]) * s.inv_dt[l]).clamp(0.0, 1.0)
    });
    s.speed(&u)
}

/// `gl5` over `[t0, t0 + d]` on each lane's segment `s` (0 where `d` is
/// not positive) and `speed_on` at `t0 + d`, as `newton_in_interval`
/// computes them on a one-segment piece.
#[inline(always)]
fn arc_on_segment(
    s: &SegLanes,
    t0: &[(f32, f32); LANES],
    d: &[f32; LANES],
) -> ([f32; LANES], [f32; LANES]) {
    // gl5 over [0, d], its nodes one after the other across the lanes
    let a = 0.0f32;
    let mut acc = [0.0f32; LANES];
    for k in 0..5 {
        let u: [f32; LANES] = each(|l| {
            let q_lo = t0[l].1 + a + (d[l] - a) * (1.0 + GL_X[k]) * 0.5;
            (time_diff(t0[l].0, q_lo, s.t_hi[l], s.t_lo[l]) * s.inv_dt[l]).clamp(0.0, 1.0)
        });
        let v = s.speed(&u);
        for l in 0..LANES {
            acc[l] += GL_W[k] * v[l];
        }
    }
    let arc: [f32; LANES] = each(|l| {
        if d[l] > a {
            acc[l] * (d[l] - a) * 0.5
        } else {
            0.0
        }
    });
    (arc, speed_on_segment(s, t0, d))
}

/// `hermite_guess` (with `arc_inverse`) for each lane, `a = 0`: the same
/// operations in the same order, each step across the lanes so that they
/// compile to vector selects (calling `hermite_guess` per lane, in `each`
/// or in a loop, ran the CPU crowd at 0.80–0.87× of this).
#[inline(always)]
fn hermite_guess_lanes(
    v0: &[f32; LANES],
    v1: &[f32; LANES],
    width: &[f32; LANES],
    ds: &[f32; LANES],
    goal: &[f32; LANES],
) -> [f32; LANES] {
    let mut frac = [0.0f32; LANES];
    let (mut c1, mut c2, mut c3) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
    let mut flat = [false; LANES];
    for l in 0..LANES {
        frac[l] = if ds[l] > 0.0 {
            (goal[l] / ds[l]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (d0, d1) = (v0[l] * width[l], v1[l] * width[l]);
        flat[l] = ds[l].is_nan() || ds[l] <= 0.0;
        let cap = 3.0 * ds[l];
        let a0 = if d0 >= 0.0 { d0.min(cap) / ds[l] } else { 0.0 };
        let a1 = if d1 >= 0.0 { d1.min(cap) / ds[l] } else { 0.0 };
        (c1[l], c2[l], c3[l]) = (a0, 3.0 - 2.0 * a0 - a1, a0 + a1 - 2.0);
    }
    let (mut lo, mut hi, mut u) = ([0.0f32; LANES], [1.0f32; LANES], frac);
    for _ in 0..3 {
        for l in 0..LANES {
            let f = ((c3[l] * u[l] + c2[l]) * u[l] + c1[l]) * u[l] - frac[l];
            if f < 0.0 {
                lo[l] = u[l];
            } else {
                hi[l] = u[l];
            }
            let d = (3.0 * c3[l] * u[l] + 2.0 * c2[l]) * u[l] + c1[l];
            let next = u[l] - f / d;
            u[l] = if d > 0.0 && next >= lo[l] && next <= hi[l] {
                next
            } else {
                0.5 * (lo[l] + hi[l])
            };
        }
    }
    // (`a + …` with a = 0: +0 for a −0 guess, as `newton_in_interval`)
    each(|l| {
        let x = if flat[l] { frac[l] } else { u[l] };
        0.0 + (x * width[l]).max(0.0).min(width[l])
    })
}

/// `crowd_agent` for eight agents of a crowd with Newton steps; a lane
/// marked in the second array is not computed here (see the module's text).
#[inline(always)]
fn lanes(
    inp: &SampleInputs,
    agents: &[PackedAgent; LANES],
    frame: &PackedFrame,
) -> ([Sample; LANES], [bool; LANES]) {
    let (tracks, segments, tables) = (inp.tracks, inp.segments, inp.tables);
    if segments.is_empty() {
        let none = Sample {
            value: Vec4::ZERO,
            deriv: Vec4::ZERO,
        };
        return ([none; LANES], [true; LANES]);
    }
    let mut entries = [0usize; LANES];
    let mut alone = [false; LANES];
    let mut ti = [0usize; LANES];
    let mut base = [0usize; LANES];
    let mut total = [0.0f32; LANES];
    let mut goal = [0.0f32; LANES];
    let (tau, sign) = agent_taus(agents, frame);
    for l in 0..LANES {
        let a = &agents[l];
        let tau = tau[l];
        ti[l] = a.track as usize;
        let tr = &tracks[ti[l]];
        alone[l] = tr.segment_count == 0
            || (tr.flags >> ROT_SHIFT) & ROT_MASK != 0
            || (a.side != SIDE_NONE && a.offset != 0.0);
        let g = &inp.steps[ti[l]];
        entries[l] = g.samples as usize;
        base[l] = g
            .table_base
            .wrapping_sub(inp.steps[inp.first as usize].table_base) as usize;
        let tab = &tables[base[l]..base[l] + entries[l]];
        total[l] = tab[entries[l] - 1];
        let (s, _) = sigma(&inp.profiles[a.profile as usize], inp.points, tau);
        goal[l] = s * total[l];
    }
    // the table searches in lockstep: `reparam`'s halvings, as many
    // passes as the longest needs (a lane already done is left as it is)
    let (mut lo, mut hi) = ([0usize; LANES], entries.map(|e| e - 1));
    for _ in 0..passes(hi.into_iter().max().unwrap_or(0)) {
        for l in 0..LANES {
            let go = hi[l] - lo[l] > 1;
            let mid = (lo[l] + hi[l]) / 2;
            let right = tables[(base[l] + mid).min(tables.len() - 1)] <= goal[l];
            lo[l] = if go && right { mid } else { lo[l] };
            hi[l] = if go && !right { mid } else { hi[l] };
        }
    }
    let mut t0 = [(0.0f32, 0.0f32); LANES];
    let mut t1 = [(0.0f32, 0.0f32); LANES];
    let mut width = [0.0f32; LANES];
    let mut frac = [0.0f32; LANES];
    let mut d = [0.0f32; LANES];
    for l in 0..LANES {
        let (s0, s1) = (tables[base[l] + lo[l]], tables[base[l] + lo[l] + 1]);
        frac[l] = if s1 > s0 {
            ((goal[l] - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        t0[l] = grid_time(tracks, inp.steps, ti[l], lo[l] as u32);
        t1[l] = grid_time(tracks, inp.steps, ti[l], lo[l] as u32 + 1);
        width[l] = time_diff(t1[l].0, t1[l].1, t0[l].0, t0[l].1);
        d[l] = frac[l] * width[l];
    }
    // (only called with Newton steps: `crowd_agents`)
    let seg = find_segments(tracks, segments, &ti, &alone, &t0);
    let last: [bool; LANES] = each(|l| {
        let tr = &tracks[ti[l]];
        seg[l] + 1 >= (tr.first_segment + tr.segment_count) as usize
    });
    let here = SegLanes::gather(segments, &seg);
    // `newton_in_interval` where the interval lies on one key segment (the
    // piece is then the whole interval, [0, b]; others go alone)
    let (b, beyond) = beyond_segment(&here, &last, &t0, &width);
    let v0 = speed_on_segment(&here, &t0, &[0.0; LANES]);
    let v1 = speed_on_segment(&here, &t0, &b);
    let mut goal = [0.0f32; LANES];
    let mut piece = [0.0f32; LANES];
    let mut done = [false; LANES];
    for l in 0..LANES {
        alone[l] |= beyond[l];
        done[l] = total[l].is_nan() || total[l] <= 0.0;
        let (s0, s1) = (tables[base[l] + lo[l]], tables[base[l] + lo[l] + 1]);
        // (the piece is the interval: no arc before it)
        piece[l] = (s1 - s0).max(0.0);
        goal[l] = frac[l] * (s1 - s0);
    }
    // (`hermite_guess` across the lanes, its branches as selects)
    let start = hermite_guess_lanes(&v0, &v1, &b, &piece, &goal);
    for l in 0..LANES {
        d[l] = if done[l] { d[l] } else { start[l] };
    }
    let (mut lo_d, mut hi_d) = ([0.0f32; LANES], b);
    for _ in 0..inp.newton {
        if done.iter().zip(&alone).all(|(d, a)| *d || *a) {
            break;
        }
        let (arc, speed) = arc_on_segment(&here, &t0, &d);
        for l in 0..LANES {
            if done[l] {
                continue;
            }
            let f = arc[l] - goal[l];
            if f == 0.0 {
                done[l] = true;
                continue;
            }
            if f < 0.0 {
                lo_d[l] = d[l];
            } else {
                hi_d[l] = d[l];
            }
            let next = d[l] - f / speed[l];
            if next == d[l] {
                done[l] = true;
                continue;
            }
            d[l] = if speed[l] > 0.0 && next >= lo_d[l] && next <= hi_d[l] {
                next
            } else {
                0.5 * (lo_d[l] + hi_d[l])
            };
        }
    }
    // the point: `eval_track` at the interval's end or at t0 + d
    let mut q = [(0.0f32, 0.0f32); LANES];
    for l in 0..LANES {
        q[l] = if d[l] >= width[l] {
            t1[l]
        } else {
            (t0[l].0, t0[l].1 + d[l])
        };
        let tr = &tracks[ti[l]];
        let (qh, ql) = q[l];
        let past = time_diff(qh, ql, tr.duration_hi, tr.duration_lo);
        alone[l] |= qh + ql < 0.0 || past > 0.0 || (tr.flags & TRACK_STEP != 0 && past >= 0.0);
    }
    // (one point a lane: `segment_eval` on `Vec4`s, as `eval_track` does)
    let at = find_segments(tracks, segments, &ti, &alone, &q);
    let none = Sample {
        value: Vec4::ZERO,
        deriv: Vec4::ZERO,
    };
    let mut out = [none; LANES];
    for (l, o) in out.iter_mut().enumerate() {
        let ps = &segments[at[l]];
        let u = (time_diff(q[l].0, q[l].1, ps.t_hi, ps.t_lo) * ps.inv_dt).clamp(0.0, 1.0);
        let r = segment_eval(&tracks[ti[l]], ps, u);
        let speed = norm(r.deriv);
        let dir = if speed > 0.0 {
            r.deriv / speed
        } else {
            Vec4::ZERO
        };
        *o = Sample {
            value: r.value,
            deriv: dir * sign[l],
        };
    }
    (out, alone)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::{Agent, Crowd, LoopMode};
    use crate::{Interpolation, Key, Profile, Track};
    use glam::DVec4;
    use rand::{Rng, SeedableRng};

    /// Paths of every piecewise kind, 1 to 4 components, 1 to 40 keys.
    fn paths(r: &mut rand_chacha::ChaCha8Rng) -> Vec<Track> {
        let kinds = [
            Interpolation::Step,
            Interpolation::Linear,
            Interpolation::CatmullRom,
            Interpolation::Cardinal { tension: 0.3 },
            Interpolation::KochanekBartels,
        ];
        (0..60)
            .map(|i| {
                let n = [1, 2, 3, 8, 40][i % 5];
                let dim = 1 + i % 4;
                let mut t = r.random_range(-5.0..5.0);
                let keys: Vec<Key> = (0..n)
                    .map(|_| {
                        let mut v = DVec4::ZERO;
                        for c in 0..dim {
                            v[c] = r.random_range(-10.0..10.0);
                        }
                        let k = Key::from_dvec4(t, v, dim);
                        t += r.random_range(0.05..2.0);
                        k
                    })
                    .collect();
                Track::new("path", keys, kinds[i % kinds.len()]).unwrap()
            })
            .collect()
    }

    #[test]
    fn eight_lanes_equal_crowd_agent_bit_for_bit() {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let paths = paths(&mut r);
        let profiles = vec![
            Profile::Constant,
            Profile::EaseInOutSine,
            Profile::Ease {
                ease_in: 0.2,
                ease_out: 0.7,
            },
            Profile::Table(vec![(0.0, 0.0), (0.3, 0.1), (0.8, 0.9), (1.0, 1.0)]),
        ];
        let agents: Vec<Agent> = (0..3001)
            .map(|_| {
                let path = r.random_range(0..paths.len() as u32);
                let dim = paths[path as usize].dim();
                Agent {
                    path,
                    profile: r.random_range(0..profiles.len() as u32),
                    start: r.random_range(-3.0..3.0),
                    duration: r.random_range(0.5..8.0),
                    // sideways on a third of the 2-D and 3-D paths' agents
                    // (who walk their lanes one by one)
                    offset: if (dim == 2 || dim == 3) && r.random_range(0..3) == 0 {
                        r.random_range(-2.0..2.0)
                    } else {
                        0.0
                    },
                    loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong]
                        [r.random_range(0..3)],
                }
            })
            .collect();
        let (mut by_lanes, mut total) = (0, 0);
        for (table, newton) in [(64, 1), (16, 0), (5, 2), (200, 3)] {
            let c = Crowd::with_options(
                paths.clone(),
                profiles.clone(),
                agents.clone(),
                table,
                newton,
            )
            .unwrap()
            .with_up(glam::DVec3::new(0.3, 0.2, 1.0))
            .unwrap();
            let inp = c.sample_inputs();
            for time in [-4.0, 0.0, 0.37, 2.5, 7.9, 1e3 + 0.1] {
                let frame = c.frame(time);
                let n = agents.len();
                let (mut v, mut d) = (vec![[0.0; 4]; n], vec![[0.0; 4]; n]);
                let packed = c.gpu_agents().unwrap();
                let alone = crowd_agents(&inp, &packed, &frame, &mut v, &mut d);
                let mut differ = 0;
                for (i, a) in packed.iter().enumerate() {
                    let s = crowd_agent(&inp, a, &frame);
                    let bits = |x: [f32; 4]| x.map(f32::to_bits);
                    assert_eq!(bits(v[i]), bits(s.value.to_array()), "agent {i} at {time}");
                    assert_eq!(bits(d[i]), bits(s.deriv.to_array()), "agent {i} at {time}");
                    // negative control: the next frame moves the agent
                    let later = crowd_agent(&inp, a, &c.frame(time + 0.01));
                    differ += (later.value != s.value) as usize;
                }
                assert!(differ > n / 2, "{differ} of {n} agents moved");
                if newton == 0 {
                    assert_eq!(alone, n, "one by one without Newton steps");
                } else {
                    by_lanes += n - alone;
                    total += n;
                }
            }
        }
        // most agents went through the lanes, not back to crowd_agent
        assert!(by_lanes * 2 > total, "{by_lanes} of {total} in lanes");
        println!("{by_lanes} of {total} agents with Newton steps in lanes");
    }
}
