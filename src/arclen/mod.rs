//! Arc length in f64: tables by uniform and adaptive finite differencing,
//! a reference length by adaptive Gauss-Legendre quadrature, and the inverse
//! `T(s)` by table lookup with optional Newton refinement on the true curve.
//!
//! `S(t)` is the length of the curve from its start, `L = S(t_end)`,
//! `s = S/L` the normalised distance.
//!
//! Files: this one (the `Path` trait, the general quadrature and
//! `length`), `cubic.rs` (cubic segments: split at the speed's extrema,
//! Gauss-Kronrod), `planar.rs` (planar cubics: Gauss-Legendre orders from
//! the speed's singularities), `batch.rs` (many cubics at once, four to a
//! register), `table.rs` (`ArcTable` and its inverse), `auto.rs` (table sizes chosen
//! per path).

use crate::curve::Curve;
use crate::interp::bezier_curve::BezierCurve;
use crate::roots::quadratic_roots;
use crate::segment::CubicSegment;
use crate::track::Track;
use glam::DVec4;

mod auto;
mod batch;
mod cubic;
mod planar;
mod table;
pub use auto::{AutoChoice, AutoTable, TableSize, auto_intervals};
pub use batch::lengths;
pub use cubic::{MAX_PIECES, segment_length};
pub use table::{Adaptive, AdaptiveReport, ArcTable, MAX_TABLE};

/// A curve with a parameter domain: a track (its time range, no
/// extrapolation) or an any-degree Bezier curve (u in [0, 1]).
pub trait Path: Curve<Value = DVec4, Derivative = DVec4> {
    /// The point at parameter `t` ([`Curve::value`]).
    fn point(&self, t: f64) -> DVec4 {
        self.value(t)
    }
    /// `dp/dt` at `t` ([`Curve::derivative`], or something cheaper).
    fn velocity(&self, t: f64) -> DVec4 {
        self.derivative(t)
    }
    /// `dp/dt` just before `t`: at a key where the tangent jumps, the
    /// incoming one ([`Path::velocity`] gives the outgoing one).
    /// Defaults to [`Path::velocity`].
    fn velocity_before(&self, t: f64) -> DVec4 {
        self.velocity(t)
    }
    /// Parameters where `|p'|` may be less smooth (key times and the like),
    /// the domain's ends included, increasing: quadrature splits there.
    fn breaks(&self) -> Vec<f64>;
    /// The key parameters, the domain's ends included, increasing: adaptive
    /// tables start with one candidate per piece between them. Defaults to
    /// [`Path::breaks`].
    fn knots(&self) -> Vec<f64> {
        self.breaks()
    }
    /// The knots strictly between `a` and `b`, increasing. Defaults to
    /// filtering [`Path::knots`]; a track finds them by binary search, so
    /// that a call costs the knots it returns, not all of the path's.
    fn knots_within(&self, a: f64, b: f64) -> Vec<f64> {
        self.knots()
            .into_iter()
            .filter(|&t| t > a && t < b)
            .collect()
    }
    /// The breaks strictly between `a` and `b`, increasing. Defaults to
    /// filtering [`Path::breaks`]; a track looks at the keys and segments
    /// inside only.
    fn breaks_within(&self, a: f64, b: f64) -> Vec<f64> {
        self.breaks()
            .into_iter()
            .filter(|&t| t > a && t < b)
            .collect()
    }
    /// The cubic segments the path is made of, where it is (then lengths
    /// go through [`segment_length`]); `None` by default.
    fn cubic_segments(&self) -> Option<&[CubicSegment]> {
        None
    }
}

impl Path for Track {
    fn velocity(&self, t: f64) -> DVec4 {
        let (t0, tn) = self.range();
        let segs = self.segments();
        // inside the keys, a cubic segment's derivative alone; else the full rule
        if !segs.is_empty()
            && t >= t0
            && t <= tn
            && self.interpolation() != crate::Interpolation::Step
        {
            return segs[crate::track::segment_index(segs, t)].velocity(t);
        }
        self.eval_full(t).d1
    }
    fn velocity_before(&self, t: f64) -> DVec4 {
        let (t0, tn) = self.range();
        let segs = self.segments();
        if !segs.is_empty()
            && t > t0
            && t <= tn
            && self.interpolation() != crate::Interpolation::Step
        {
            // the segment whose span (t_i, t_{i+1}] holds t
            let i = segs.partition_point(|s| s.t0 < t).clamp(1, segs.len()) - 1;
            return segs[i].velocity(t);
        }
        self.velocity(t)
    }
    /// The key times and the segments' slow points
    /// ([`CubicSegment::slow_points`]): the ends of the packed segments,
    /// and of the pieces that arc lengths and their inverse work on.
    fn knots(&self) -> Vec<f64> {
        let mut out: Vec<f64> = self.keys().iter().map(|k| k.t).collect();
        for (i, s) in self.segments().iter().enumerate() {
            let (u, n) = self.segment_slow_points(i);
            out.extend(u[..n].iter().map(|&u| s.t0 + u * s.dt));
        }
        out.sort_by(f64::total_cmp);
        out
    }
    fn knots_within(&self, a: f64, b: f64) -> Vec<f64> {
        let keys = self.keys();
        let first = keys.partition_point(|k| k.t <= a);
        let mut out: Vec<f64> = keys[first..]
            .iter()
            .take_while(|k| k.t < b)
            .map(|k| k.t)
            .collect();
        let segs = self.segments();
        let first = segs.partition_point(|s| s.t1() <= a);
        let before = out.len();
        for (i, s) in segs
            .iter()
            .enumerate()
            .skip(first)
            .take_while(|(_, s)| s.t0 < b)
        {
            let (u, n) = self.segment_slow_points(i);
            out.extend(
                u[..n]
                    .iter()
                    .map(|&u| s.t0 + u * s.dt)
                    .filter(|&t| t > a && t < b),
            );
        }
        if out.len() > before {
            out.sort_by(f64::total_cmp);
        }
        out
    }
    fn breaks_within(&self, a: f64, b: f64) -> Vec<f64> {
        let mut out = self.knots_within(a, b);
        let segs = self.segments();
        let first = segs.partition_point(|s| s.t1() <= a);
        for s in segs[first..].iter().take_while(|s| s.t0 < b) {
            segment_turns(s, self.dim(), |t| {
                if t > a && t < b {
                    out.push(t);
                }
            });
        }
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }
    fn cubic_segments(&self) -> Option<&[CubicSegment]> {
        let i = self.interpolation();
        (i.is_piecewise() && i != crate::Interpolation::Step && !self.segments().is_empty())
            .then(|| self.segments())
    }
    fn breaks(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.keys().iter().map(|k| k.t).collect();
        for s in self.segments() {
            segment_turns(s, self.dim(), |t| b.push(t));
        }
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

/// The times inside segment `s` where one of its first `dim` components'
/// derivative vanishes, given to `f`.
fn segment_turns(s: &CubicSegment, dim: usize, mut f: impl FnMut(f64)) {
    let [pa, pb, pc, _] = s.power();
    for c in 0..dim {
        // d/du: 3a u² + 2b u + c
        let (roots, n) = quadratic_roots(3.0 * pa[c], 2.0 * pb[c], pc[c]);
        for &u in &roots[..n] {
            if u > 0.0 && u < 1.0 {
                f(s.t0 + u * s.dt);
            }
        }
    }
}

impl Path for BezierCurve {
    /// The ends, and where the speed `|p'|` has its extrema: the sign
    /// changes of `d|p'|²/du = 2 p'·p''` on a grid of 32 per degree (at
    /// least 256), each closed in by bisection. A near-cusp (the speed
    /// dipping towards zero) then sits at a piece's end, where the adaptive
    /// rule closes in on it, not inside a panel that the rule would trust.
    fn breaks(&self) -> Vec<f64> {
        let h1 = self.hodograph();
        let h2 = crate::interp::bezier_curve::hodograph(&h1);
        let g = |u: f64| {
            use crate::interp::bezier_curve::de_casteljau;
            de_casteljau(&h1, u).dot(de_casteljau(&h2, u))
        };
        let n = (32 * self.degree()).max(256);
        let mut b = vec![0.0];
        let mut prev = g(0.0);
        for i in 1..=n {
            let (mut lo, mut hi) = ((i - 1) as f64 / n as f64, i as f64 / n as f64);
            let next = g(hi);
            if prev.signum() * next.signum() < 0.0 {
                let s = prev.signum();
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if g(mid).signum() == s {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                b.push(0.5 * (lo + hi));
            }
            prev = next;
        }
        b.push(1.0);
        b
    }
}

impl Path for CubicSegment {
    fn breaks(&self) -> Vec<f64> {
        vec![self.t0, self.t1()]
    }
    fn cubic_segments(&self) -> Option<&[CubicSegment]> {
        Some(std::slice::from_ref(self))
    }
}

/// Gauss-Legendre 5-point nodes on [-1, 1] and weights (exact for degree 9).
fn gl5() -> ([f64; 5], [f64; 5]) {
    let a = (5.0 - 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
    let b = (5.0 + 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
    let wa = (322.0 + 13.0 * 70f64.sqrt()) / 900.0;
    let wb = (322.0 - 13.0 * 70f64.sqrt()) / 900.0;
    ([-b, -a, 0.0, a, b], [wb, wa, 128.0 / 225.0, wa, wb])
}

/// `∫_a^b |p'(t)| dt` by one 5-point Gauss-Legendre panel.
pub fn gauss_legendre(path: &impl Path, a: f64, b: f64) -> f64 {
    let (x, w) = gl5();
    let (h, m) = ((b - a) / 2.0, (a + b) / 2.0);
    x.iter()
        .zip(w)
        .map(|(&xi, wi)| wi * path.velocity(m + h * xi).length())
        .sum::<f64>()
        * h
}

/// `∫_a^b |p'|` by one 5-point Gauss-Legendre panel per piece between the
/// path's knots (key times): the rule of the f32 / GPU tables and of their
/// Newton steps ([`ArcTable::gauss`], [`ArcTable::t_of_s_gauss`]). Exact
/// when `|p'|` is a polynomial of degree ≤ 9 on each piece; less accurate
/// across a near-cusp (where `|p'|` dips to zero inside a piece).
pub fn gauss_legendre_pieces(path: &impl Path, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let mut knots = path.knots_within(a, b);
    knots.insert(0, a);
    knots.push(b);
    knots
        .windows(2)
        .map(|w| gauss_legendre(path, w[0], w[1]))
        .sum()
}

/// Most Gauss-Legendre panel pairs one [`length_between`] call evaluates,
/// beyond eight per piece between breaks.
pub const MAX_PANELS: usize = 1 << 14;

#[allow(clippy::too_many_arguments)]
fn adaptive_gl(
    path: &impl Path,
    a: f64,
    b: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    budget: &mut usize,
) -> f64 {
    let m = 0.5 * (a + b);
    let (l, r) = (gauss_legendre(path, a, m), gauss_legendre(path, m, b));
    *budget = budget.saturating_sub(1);
    // below f64's own rounding of the sum no halving helps
    let tol = tol.max(1e-15 * (l + r).abs());
    // (a sixteenth: near a cusp two levels can agree while both are off)
    if ((l + r - whole).abs() <= 0.0625 * tol && depth >= 2)
        || depth >= 48
        || m <= a
        || m >= b
        || *budget == 0
    {
        return l + r;
    }
    adaptive_gl(path, a, m, l, tol / 2.0, depth + 1, budget)
        + adaptive_gl(path, m, b, r, tol / 2.0, depth + 1, budget)
}

/// `S(b) − S(a)` by adaptive Gauss-Legendre quadrature of `|p'|`, split at
/// the path's breaks. `accuracy` is an absolute bound on the error (in
/// length units): each panel is halved until two levels agree to within its
/// share of `accuracy`, and since the finer level is far more accurate than
/// that difference for smooth pieces, the result is within `accuracy`
/// (tested by sweeping it on closed-form lengths). Depth is capped at 48
/// halvings per piece, the work at [`MAX_PANELS`] panel pairs per call
/// (or eight per piece, if more), and
/// no accuracy finer than f64's rounding of the length (1e-15 of it) is
/// sought: a curve that needs more (only ones with non-finite or extreme
/// values) gets the best estimate within that work, never a hang.
pub fn length_between(path: &impl Path, a: f64, b: f64, accuracy: f64) -> f64 {
    length_within(path, a, b, accuracy, MAX_PANELS)
}

/// [`length_between`] with at most `pairs` Gauss-Legendre panel pairs (or
/// eight per piece between breaks, if more) where the path is not made of
/// cubic segments: for callers that integrate many times (Newton steps),
/// so that a curve whose speed no finite work resolves (a wild global
/// polynomial) costs a bounded time each call, with the best estimate
/// within it.
pub(crate) fn length_within(path: &impl Path, a: f64, b: f64, accuracy: f64, pairs: usize) -> f64 {
    if b <= a {
        return 0.0;
    }
    if let Some(segs) = path.cubic_segments() {
        let (t0, tn) = path.domain();
        if a >= t0 && b <= tn {
            return cubic_pieces(segs, a, b, accuracy);
        }
    }
    let mut knots = path.breaks_within(a, b);
    knots.insert(0, a);
    knots.push(b);
    let span = b - a;
    let mut budget = pairs.max(8 * knots.len());
    knots
        .windows(2)
        .map(|w| {
            let tol = accuracy.max(0.0) * (w[1] - w[0]) / span;
            adaptive_gl(
                path,
                w[0],
                w[1],
                gauss_legendre(path, w[0], w[1]),
                tol,
                0,
                &mut budget,
            )
        })
        .sum()
}

/// `S(b) − S(a)` over cubic segments: [`segment_length`] on each one's
/// overlap with `[a, b]`, the accuracy shared in proportion to time.
fn cubic_pieces(segs: &[CubicSegment], a: f64, b: f64, accuracy: f64) -> f64 {
    let first = crate::track::segment_index(segs, a);
    let span = b - a;
    let mut total = 0.0;
    for s in &segs[first..] {
        if s.t0 >= b {
            break;
        }
        let (lo, hi) = (a.max(s.t0), b.min(s.t1()));
        if hi <= lo {
            continue;
        }
        let u0 = ((lo - s.t0) / s.dt).clamp(0.0, 1.0);
        let u1 = ((hi - s.t0) / s.dt).clamp(0.0, 1.0);
        total += segment_length(s, u0, u1, accuracy * (hi - lo) / span);
    }
    total
}

/// The whole path's length by [`length_between`].
pub fn length(path: &impl Path, accuracy: f64) -> f64 {
    let (a, b) = path.domain();
    length_between(path, a, b, accuracy)
}
