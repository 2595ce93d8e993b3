//! Arc length in f64: tables by uniform and adaptive finite differencing,
//! a reference length by adaptive Gauss-Legendre quadrature, and the inverse
//! `T(s)` by table lookup with optional Newton refinement on the true curve.
//!
//! `S(t)` is the length of the curve from its start, `L = S(t_end)`,
//! `s = S/L` the normalised distance.

use crate::curve::Curve;
use crate::interp::bezier_curve::BezierCurve;
use crate::segment::CubicSegment;
use crate::track::Track;
use glam::DVec4;

mod cubic;
pub use cubic::{MAX_PIECES, segment_length};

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
    /// Parameters where `|p'|` may be less smooth (key times and the like),
    /// the domain's ends included, increasing: quadrature splits there.
    fn breaks(&self) -> Vec<f64>;
    /// The key parameters, the domain's ends included, increasing: adaptive
    /// tables start with one candidate per piece between them. Defaults to
    /// [`Path::breaks`].
    fn knots(&self) -> Vec<f64> {
        self.breaks()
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
    /// The key times, and inside each cubic segment the times where a
    /// component's derivative vanishes (a 1-D track turning back, or a
    /// cusp), where `|p'|` has a kink that one quadrature panel would miss.
    fn knots(&self) -> Vec<f64> {
        self.keys().iter().map(|k| k.t).collect()
    }
    fn cubic_segments(&self) -> Option<&[CubicSegment]> {
        let i = self.interpolation();
        (i.is_piecewise() && i != crate::Interpolation::Step && !self.segments().is_empty())
            .then(|| self.segments())
    }
    fn breaks(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.keys().iter().map(|k| k.t).collect();
        for s in self.segments() {
            let [pa, pb, pc, _] = s.power();
            for c in 0..self.dim() {
                // d/du: 3a u² + 2b u + c
                for u in quadratic_roots(3.0 * pa[c], 2.0 * pb[c], pc[c]) {
                    if u > 0.0 && u < 1.0 {
                        b.push(s.t0 + u * s.dt);
                    }
                }
            }
        }
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

/// Real roots of `a x² + b x + c` (none when the polynomial vanishes or is
/// a non-zero constant).
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return vec![];
    }
    let (a, b, c) = (a / scale, b / scale, c / scale);
    if a.abs() < 1e-12 {
        return if b != 0.0 { vec![-c / b] } else { vec![] };
    }
    let d = b * b - 4.0 * a * c;
    if d < 0.0 {
        return vec![];
    }
    // the stable form: no cancellation in either root
    let q = -0.5 * (b + b.signum() * d.sqrt());
    let mut r = vec![q / a];
    if q != 0.0 {
        r.push(c / q);
    }
    r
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
/// path's knots (key times): the rule the sample stage uses for its Newton steps, so
/// that the f64 reference and the f32 / GPU paths mean the same thing. Exact
/// when `|p'|` is a polynomial of degree ≤ 9 on each piece; less accurate
/// across a near-cusp (where `|p'|` dips to zero inside a piece).
pub fn gauss_legendre_pieces(path: &impl Path, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let mut knots: Vec<f64> = path
        .knots()
        .into_iter()
        .filter(|&t| t > a && t < b)
        .collect();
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
    if b <= a {
        return 0.0;
    }
    if let Some(segs) = path.cubic_segments() {
        let (t0, tn) = path.domain();
        if a >= t0 && b <= tn {
            return cubic_pieces(segs, a, b, accuracy);
        }
    }
    let mut knots: Vec<f64> = path
        .breaks()
        .into_iter()
        .filter(|&t| t > a && t < b)
        .collect();
    knots.insert(0, a);
    knots.push(b);
    let span = b - a;
    let mut budget = MAX_PANELS.max(8 * knots.len());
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

/// An arc-length table: increasing parameters `t` and the cumulative length
/// `s_len` at each (starting at 0). Built by [`ArcTable::uniform`],
/// [`ArcTable::adaptive`] or [`ArcTable::quadrature`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArcTable {
    /// Parameters, increasing, from the domain's start to its end.
    pub t: Vec<f64>,
    /// `S(t_i)`, non-decreasing, `s_len[0] = 0`.
    pub s_len: Vec<f64>,
}

/// Most entries of an adaptive table beyond 64 per key piece: past it no
/// candidate is split (a guard against an epsilon far below what the
/// curve's size allows).
pub const MAX_TABLE: usize = 1 << 16;

/// What [`ArcTable::adaptive_report`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveReport {
    /// The entry cap was reached before every candidate passed the test.
    pub capped: bool,
    /// The largest chord excess among the candidates left unsplit by the
    /// cap (0 when not capped): the table meets this in place of epsilon.
    pub worst_excess: f64,
    /// The cap that applied.
    pub cap: usize,
}

/// A candidate interval of the adaptive table, ordered by its score
/// (the unconditional halvings of `min_depth` first).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    forced: bool,
    score: f64,
    lo: f64,
    hi: f64,
    depth: u32,
    /// Curve points at 0, ¼, ½, ¾ and 1 of `[lo, hi]`.
    p: [DVec4; 5],
}

impl PartialEq for Candidate {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Candidate {
    // worst first; ties by earlier start, so the order is deterministic
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.forced
            .cmp(&o.forced)
            .then_with(|| self.score.total_cmp(&o.score))
            .then_with(|| o.lo.total_cmp(&self.lo))
    }
}

/// Options for [`ArcTable::adaptive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptive {
    /// Split a candidate `[a, b]` while
    /// `|‖p(m)−p(a)‖ + ‖p(b)−p(m)‖ − ‖p(b)−p(a)‖| > epsilon`, m = (a+b)/2
    /// (the curve point at the parameter midpoint: the slide's
    /// `(p(a)+p(b))/2` would make the test identically zero).
    pub epsilon: f64,
    /// Halvings of every key segment made before any test (default 2: four
    /// candidates per key segment), so one lucky midpoint cannot end it.
    pub min_depth: u32,
    /// Most halvings of a key segment (default 24).
    pub max_depth: u32,
    /// Accept a candidate only when both of its halves pass the test too
    /// (default true): an S-bend whose midpoint lies on its chord passes a
    /// single test but not the look-ahead.
    pub look_ahead: bool,
}

impl Adaptive {
    /// The defaults with this epsilon.
    pub fn new(epsilon: f64) -> Self {
        Self {
            epsilon,
            min_depth: 2,
            max_depth: 24,
            look_ahead: true,
        }
    }
}

/// `k + 1` equally spaced parameters over the path's domain, the last
/// exactly its end.
fn even_params(path: &impl Path, k: usize) -> Vec<f64> {
    let (a, b) = path.domain();
    (0..=k)
        .map(|i| {
            if i == k {
                b
            } else {
                a + (b - a) * i as f64 / k as f64
            }
        })
        .collect()
}

impl ArcTable {
    /// Uniform finite differencing: `k + 1` equally spaced parameters
    /// (k ≥ 1), cumulative chord lengths. The chords underestimate the
    /// length by O(1/k²) for smooth curves.
    pub fn uniform(path: &impl Path, k: usize) -> Self {
        let k = k.max(1);
        let t = even_params(path, k);
        Self::chords(path, t)
    }

    /// Cumulative chord lengths through the parameters `t`.
    pub fn chords(path: &impl Path, t: Vec<f64>) -> Self {
        let p: Vec<DVec4> = t.iter().map(|&x| path.point(x)).collect();
        let mut s_len = Vec::with_capacity(t.len());
        let mut acc = 0.0;
        s_len.push(0.0);
        for w in p.windows(2) {
            acc += (w[1] - w[0]).length();
            s_len.push(acc);
        }
        Self { t, s_len }
    }

    /// The lecture's adaptive finite differencing (see [`Adaptive`]),
    /// starting from one candidate per key segment; the table's breakpoints
    /// are the parameters it settled on. See [`ArcTable::adaptive_report`]
    /// for what happens when the entry cap is reached.
    pub fn adaptive(path: &impl Path, opts: Adaptive) -> Self {
        Self::adaptive_report(path, opts).0
    }

    /// [`ArcTable::adaptive`], and whether the test was met everywhere.
    ///
    /// Candidates are split worst first (largest chord excess, counting the
    /// look-ahead halves), so the table is the same as a depth-first split
    /// whenever every candidate passes, and when the cap of
    /// `max(MAX_TABLE, 64 per key segment)` entries is reached first (an
    /// epsilon far below what the curve's size allows, or 0) the entries
    /// are spent where the chords are worst over the whole track instead of
    /// on its first segment. The report says so and gives the worst chord
    /// excess left, so a caller can warn or refuse.
    pub fn adaptive_report(path: &impl Path, opts: Adaptive) -> (Self, AdaptiveReport) {
        let breaks = path.knots();
        let (a, b) = path.domain();
        let starts: Vec<f64> = if breaks.len() >= 2 {
            breaks
        } else {
            vec![a, b]
        };
        let cap = MAX_TABLE.max(64 * starts.len());
        // a candidate carries its curve points at 0, ¼, ½, ¾ and 1 of its
        // span, so the test and the look-ahead cost two new points per
        // candidate, and its halves inherit three of them
        let make = |lo: f64, hi: f64, depth: u32, p_lo: DVec4, p_m: DVec4, p_hi: DVec4| {
            let m = 0.5 * (lo + hi);
            let (q1, q3) = (0.5 * (lo + m), 0.5 * (m + hi));
            let p = [p_lo, path.point(q1), p_m, path.point(q3), p_hi];
            let excess = |a: DVec4, m: DVec4, b: DVec4| {
                ((m - a).length() + (b - m).length() - (b - a).length()).abs()
            };
            let mut score = excess(p[0], p[2], p[4]);
            if opts.look_ahead {
                score = score
                    .max(excess(p[0], p[1], p[2]))
                    .max(excess(p[2], p[3], p[4]));
            }
            Candidate {
                forced: depth < opts.min_depth,
                score,
                lo,
                hi,
                depth,
                p,
            }
        };
        let splits = |c: &Candidate| {
            let m = 0.5 * (c.lo + c.hi);
            c.depth < opts.max_depth && m > c.lo && m < c.hi && (c.forced || c.score > opts.epsilon)
        };
        let mut done: Vec<f64> = vec![];
        let mut heap = std::collections::BinaryHeap::new();
        for w in starts.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            let c = make(
                lo,
                hi,
                0,
                path.point(lo),
                path.point(0.5 * (lo + hi)),
                path.point(hi),
            );
            if splits(&c) {
                heap.push(c);
            } else {
                done.push(lo);
            }
        }
        let (mut capped, mut worst_excess) = (false, 0.0f64);
        // every piece is one table interval: the table has count + 1 entries
        let mut count = done.len() + heap.len();
        while let Some(c) = heap.pop() {
            if count + 1 >= cap {
                capped = true;
                worst_excess = worst_excess.max(c.score);
                done.push(c.lo);
                continue;
            }
            count += 1;
            let m = 0.5 * (c.lo + c.hi);
            let halves = [
                make(c.lo, m, c.depth + 1, c.p[0], c.p[1], c.p[2]),
                make(m, c.hi, c.depth + 1, c.p[2], c.p[3], c.p[4]),
            ];
            for h in halves {
                if splits(&h) {
                    heap.push(h);
                } else {
                    done.push(h.lo);
                }
            }
        }
        done.sort_by(f64::total_cmp);
        done.push(starts[starts.len() - 1]);
        let report = AdaptiveReport {
            capped,
            worst_excess,
            cap,
        };
        (Self::chords(path, done), report)
    }

    /// `k + 1` equally spaced parameters with `S(t_i)` by quadrature to
    /// `accuracy` (absolute): the reference table.
    pub fn quadrature(path: &impl Path, k: usize, accuracy: f64) -> Self {
        let k = k.max(1);
        let t = even_params(path, k);
        let mut s_len = vec![0.0];
        let per = accuracy / k as f64;
        for w in t.windows(2) {
            let last = s_len[s_len.len() - 1];
            s_len.push(last + length_between(path, w[0], w[1], per));
        }
        Self { t, s_len }
    }

    /// Total length `L` as the table sees it.
    pub fn length(&self) -> f64 {
        self.s_len.last().copied().unwrap_or(0.0)
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the table is empty (never, for the constructors here).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Normalised `s_i = S(t_i)/L` (all 0 for a zero-length curve).
    pub fn s(&self, i: usize) -> f64 {
        let l = self.length();
        if l > 0.0 { self.s_len[i] / l } else { 0.0 }
    }

    /// `S(t)` by linear interpolation in the table (t clamped to it).
    pub fn s_of_t(&self, t: f64) -> f64 {
        let n = self.t.len();
        if t <= self.t[0] {
            return 0.0;
        }
        if t >= self.t[n - 1] {
            return self.length();
        }
        let i = self.t.partition_point(|&x| x <= t) - 1;
        let f = (t - self.t[i]) / (self.t[i + 1] - self.t[i]);
        self.s_len[i] + f * (self.s_len[i + 1] - self.s_len[i])
    }

    /// The entry interval `i` holding normalised distance `s` (clamped to
    /// [0, 1]) and the fraction within it.
    fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.t.len();
        let target = s.clamp(0.0, 1.0) * self.length();
        if n < 2 {
            return (0, 0.0);
        }
        let i = (self.s_len.partition_point(|&x| x <= target).max(1) - 1).min(n - 2);
        let ds = self.s_len[i + 1] - self.s_len[i];
        let f = if ds > 0.0 {
            ((target - self.s_len[i]) / ds).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (i, f)
    }

    /// The inverse `T(s)`: binary search on the lengths, linear
    /// interpolation between entries. `s` is clamped to [0, 1]. A
    /// zero-length curve maps `s` linearly onto the parameter range (every
    /// parameter gives the same point).
    pub fn t_of_s(&self, s: f64) -> f64 {
        let n = self.t.len();
        if self.length() <= 0.0 {
            return self.t[0] + s.clamp(0.0, 1.0) * (self.t[n - 1] - self.t[0]);
        }
        let (i, f) = self.locate(s);
        if n < 2 {
            return self.t[0];
        }
        self.t[i] + f * (self.t[i + 1] - self.t[i])
    }

    /// `T(s)` on the true curve to `accuracy` (in length units): as
    /// [`ArcTable::t_of_s_newton`], but each `∫|p'|` by adaptive quadrature
    /// ([`length_between`]) and as many safeguarded steps as it takes (at
    /// most 64) for `|∫_{t_i}^t |p'| − f ∫_{t_i}^{t_{i+1}} |p'|| ≤ accuracy`.
    /// Slower; exact also where `|p'|` kinks or vanishes inside an interval.
    pub fn t_of_s_exact(&self, path: &impl Path, s: f64, accuracy: f64) -> f64 {
        let acc = accuracy.max(0.0);
        self.refine(path, s, 64, acc / 2.0, |a, b| {
            length_between(path, a, b, acc / 4.0)
        })
    }

    /// `T(s)` refined by up to `steps` Newton steps on the true curve. With
    /// `s` a fraction `f` of the way through table interval `[t_i, t_{i+1}]`
    /// (by the table's lengths), the steps solve
    /// `∫_{t_i}^t |p'| = f ∫_{t_i}^{t_{i+1}} |p'|`, the integrals by one
    /// 5-point Gauss-Legendre panel per key piece
    /// ([`gauss_legendre_pieces`], as on the GPU): inside the interval the
    /// distance follows the true curve, and the table's entries stay fixed
    /// (s = 1 is the last key exactly, whatever the chords' error). With a
    /// [`ArcTable::quadrature`] table this is the true inverse. The
    /// steps are safeguarded: the interval where `S(t) − sL` changes sign
    /// shrinks with each, and a Newton step that would leave it, that meets
    /// a zero speed (a cusp) or, from the fourth step on, that follows a
    /// step which did not halve the residual (Newton can jump between two
    /// points across a corner in `|p'|`) is replaced by bisection, so it
    /// always converges.
    pub fn t_of_s_newton(&self, path: &impl Path, s: f64, steps: usize) -> f64 {
        self.refine(path, s, steps, 0.0, |a, b| {
            gauss_legendre_pieces(path, a, b)
        })
    }

    /// Safeguarded Newton inside the table interval holding `s`: solves
    /// `arc(t_i, t) = f · arc(t_i, t_{i+1})` with `arc` the given integral of
    /// `|p'|`, keeping a bracket where the residual changes sign and
    /// bisecting where a Newton step would leave it; stops after `steps`,
    /// when the residual is within `tol`, or when a step no longer moves `t`.
    fn refine(
        &self,
        path: &impl Path,
        s: f64,
        steps: usize,
        tol: f64,
        arc: impl Fn(f64, f64) -> f64,
    ) -> f64 {
        let mut t = self.t_of_s(s);
        if self.length() <= 0.0 || self.t.len() < 2 {
            return t;
        }
        let (i, frac) = self.locate(s);
        let (start, end) = (self.t[i], self.t[i + 1]);
        // the fraction `frac` of the way through table interval i, measured
        // along the true curve: the table's entries stay fixed points
        let goal = frac * arc(start, end);
        let (mut lo, mut hi) = (start, end);
        let mut last = f64::INFINITY;
        for step in 0..steps {
            // f changes sign in [lo, hi]: f(start) = -goal <= 0 <= f(end)
            let f = arc(start, t) - goal;
            if f == 0.0 || f.abs() <= tol {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let speed = path.velocity(t).length();
            let newton = t - f / speed;
            if newton == t {
                break; // converged to the last bit
            }
            // Newton while it stays inside the bracket; from the fourth
            // step on also only while it halves the residual, since across
            // a corner in |p'| plain Newton can jump between two points for
            // ever. (The first three steps are those of the GPU's sampler,
            // which the f64 reference must match step for step.)
            let newton_ok =
                speed > 0.0 && newton >= lo && newton <= hi && (step < 3 || f.abs() <= 0.5 * last);
            last = f.abs();
            t = if newton_ok { newton } else { 0.5 * (lo + hi) };
        }
        t
    }
}
