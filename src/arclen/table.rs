//! Arc-length tables (`S` at increasing parameters) by uniform and
//! adaptive finite differencing or by quadrature, and the inverse `T(s)`.

use super::*;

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
    /// candidates per piece between knots), so one lucky midpoint cannot end it.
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
    /// The `k + 1` parameters of [`ArcTable::uniform`] (and of the GPU's
    /// tables): evenly spaced over the path's domain, the last exactly its
    /// end; `k = 0` is taken as 1.
    pub fn uniform_times(path: &impl Path, k: usize) -> Vec<f64> {
        even_params(path, k.max(1))
    }

    /// Uniform finite differencing: `k + 1` equally spaced parameters
    /// (k ≥ 1), cumulative chord lengths. The chords underestimate the
    /// length by O(1/k²) for smooth curves.
    pub fn uniform(path: &impl Path, k: usize) -> Self {
        let k = k.max(1);
        let t = even_params(path, k);
        Self::chords(path, t)
    }

    /// `k + 1` equally spaced parameters (those of [`ArcTable::uniform`])
    /// with the true length `S(t_i)` of the curve: each interval by
    /// adaptive quadrature ([`length_between`]) to `10⁻¹³ L` over the
    /// whole table. The table for inversion ([`ArcTable::t_of_s_newton`],
    /// velocity control, crowds): unlike the lecture's chord sums it has no
    /// O(1/k²) bias, so its inverse converges to the exact constant-speed
    /// point. `k = 0` is taken as 1.
    pub fn arcs(path: &impl Path, k: usize) -> Self {
        let (a, b) = path.domain();
        let rough = gauss_legendre_pieces(path, a, b);
        Self::quadrature(path, k, 1e-13 * rough)
    }

    /// The f64 twin of the f32 and GPU tables
    /// ([`crate::cpu::arclen::tables`], [`crate::gpu::Gpu::build_tables`]):
    /// `k + 1` equally spaced parameters, each interval's length by one
    /// 5-point Gauss-Legendre panel per piece between the path's knots
    /// ([`gauss_legendre_pieces`]). The same rule in f64, for checking
    /// those tables to f32 rounding; as lengths they are exact where `|p'|`
    /// is smooth across each piece and less so across a tight turn inside
    /// one ([`ArcTable::arcs`] is exact everywhere).
    pub fn gauss(path: &impl Path, k: usize) -> Self {
        Self::summed(even_params(path, k.max(1)), |a, b| {
            gauss_legendre_pieces(path, a, b)
        })
    }

    /// The table at parameters `t` whose entries are the running sum of
    /// `arc` over the intervals between them.
    fn summed(t: Vec<f64>, arc: impl Fn(f64, f64) -> f64) -> Self {
        let mut s_len = Vec::with_capacity(t.len());
        let mut acc = 0.0;
        s_len.push(acc);
        for w in t.windows(2) {
            acc += arc(w[0], w[1]);
            s_len.push(acc);
        }
        Self { t, s_len }
    }

    /// A table at the path's knots (key times and slow points; the
    /// domain's ends for a curve without keys) with `S` by adaptive
    /// quadrature to `10⁻¹³ L`:
    /// with [`ArcTable::t_of_s_exact`] the exact inverse, independent of
    /// any uniform table (the reference for the f32 and GPU paths).
    pub fn exact(path: &impl Path) -> Self {
        let (a, b) = path.domain();
        let mut t: Vec<f64> = path
            .knots()
            .into_iter()
            .filter(|&x| x > a && x < b)
            .collect();
        t.insert(0, a);
        t.push(b);
        let rough = gauss_legendre_pieces(path, a, b);
        let per = 1e-13 * rough / t.len() as f64;
        Self::summed(t, |a, b| length_between(path, a, b, per))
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
    /// starting from one candidate per piece between the path's knots (a
    /// track's keys and slow points); the table's breakpoints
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
        let per = accuracy / k as f64;
        Self::summed(even_params(path, k), |a, b| length_between(path, a, b, per))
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
    /// [`ArcTable::t_of_s_newton`], with as many safeguarded steps as it
    /// takes (at most 64) for `|∫_{t_i}^t |p'| − f ∫_{t_i}^{t_{i+1}} |p'|| ≤
    /// accuracy`, each `∫|p'|` by adaptive quadrature to a quarter of it.
    /// With a table of true lengths ([`ArcTable::exact`],
    /// [`ArcTable::arcs`], [`ArcTable::quadrature`]) this is the exact
    /// inverse to within `accuracy` plus the table's own error.
    pub fn t_of_s_exact(&self, path: &impl Path, s: f64, accuracy: f64) -> f64 {
        let acc = accuracy.max(0.0);
        self.refine(path, s, (64, acc / 2.0, true), |a, b| {
            length_between(path, a, b, acc / 4.0)
        })
    }

    /// `T(s)` refined by up to `steps` Newton steps on the true curve. With
    /// `s` a fraction `f` of the way through table interval `[t_i, t_{i+1}]`
    /// (by the table's lengths), the steps solve
    /// `∫_{t_i}^t |p'| = f ∫_{t_i}^{t_{i+1}} |p'|`, each integral by
    /// adaptive quadrature to `10⁻¹⁴` of the table's length (at most 256
    /// panel pairs an arc off cubic segments): inside the
    /// interval the distance follows the true curve and the table's
    /// entries stay fixed (s = 1 is the last key exactly). With a table of
    /// true lengths ([`ArcTable::arcs`]) that is the exact constant-speed
    /// point: one step from the start below puts it within about `10⁻⁹ L`
    /// of it with 1024 intervals, and each further step squares the error
    /// until f64 rounding (tested against an independent quadrature with
    /// root finding). With the lecture's chord tables the entries
    /// themselves are short by O(1/k²) and so is the answer.
    ///
    /// The steps start from the inverse of the interval's cubic Hermite
    /// (its lengths and end speeds; off by O(h⁴) where the speed is smooth,
    /// the straight line by O(h²)); the first step goes to the same
    /// inverse on the part of the piece that the start leaves bracketed
    /// (the arc and speed at both of its ends), the later ones along the
    /// tangent. They are safeguarded: the interval
    /// where `S(t) − sL` changes sign shrinks with each, and a Newton step
    /// that would leave it, that meets a zero speed (a cusp) or, from the
    /// fourth step on, that follows a step which did not halve the residual
    /// (Newton can jump between two points across a corner in `|p'|`) is
    /// replaced by bisection, so it always converges. `steps = 0` is
    /// [`ArcTable::t_of_s`].
    pub fn t_of_s_newton(&self, path: &impl Path, s: f64, steps: usize) -> f64 {
        let acc = 1e-14 * self.length();
        // (a bounded budget per arc: a fuzzed 256-key Lagrange track took
        // over 10 s with the reference length's)
        self.refine(path, s, (steps, 0.0, true), |a, b| {
            super::length_within(path, a, b, acc, 256)
        })
    }

    /// The f64 twin of the f32 and GPU sampler's inversion
    /// ([`crate::cpu::sample::reparam`]): [`ArcTable::t_of_s_newton`] with
    /// each arc by one 5-point Gauss-Legendre panel per piece between the
    /// path's knots, as they compute it; with an [`ArcTable::gauss`] table,
    /// for checking them to f32 rounding.
    pub fn t_of_s_gauss(&self, path: &impl Path, s: f64, steps: usize) -> f64 {
        self.refine(path, s, (steps, 0.0, false), |a, b| {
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
        (steps, tol, bracketed): (usize, f64, bool),
        arc: impl Fn(f64, f64) -> f64,
    ) -> f64 {
        let mut t = self.t_of_s(s);
        if self.length() <= 0.0 || self.t.len() < 2 || steps == 0 {
            return t;
        }
        let (i, frac) = self.locate(s);
        let (start, end) = (self.t[i], self.t[i + 1]);
        // the fraction `frac` of the way through table interval i, measured
        // along the true curve: the table's entries stay fixed points
        let whole = arc(start, end);
        let goal_arc = frac * whole;
        // the piece between the path's knots that holds it (|p'| may kink
        // at a knot, not inside a piece), and the arc before that piece
        let (mut a, mut before) = (start, 0.0);
        let mut ends_at = None;
        for k in path.knots_within(start, end) {
            let p = arc(a, k);
            if before + p >= goal_arc {
                ends_at = Some((k, p));
                break;
            }
            before += p;
            a = k;
        }
        let (b, piece) = ends_at.unwrap_or((end, (whole - before).max(0.0)));
        let goal = goal_arc - before;
        let pf = if piece > 0.0 {
            (goal / piece).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (v0, v1) = (path.velocity(a).length(), path.velocity_before(b).length());
        t = hermite_start(v0, v1, (a, b), piece, pf);
        // the bracket where f = arc(a, ·) − goal changes sign; with
        // `bracketed`, the first step goes to the inverse of the cubic
        // Hermite on the bracket it leaves (f and the speed at both of its
        // ends), not along the tangent
        let (mut lo, mut hi) = (a, b);
        let (mut lo_at, mut hi_at) = ((-goal, v0), (piece - goal, v1));
        let mut last = f64::INFINITY;
        for step in 0..steps {
            let f = arc(a, t) - goal;
            if f == 0.0 || f.abs() <= tol {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let speed = path.velocity(t).length();
            if f < 0.0 {
                lo_at = (f, speed);
            } else {
                hi_at = (f, speed);
            }
            let newton = if bracketed && step == 0 {
                let rise = hi_at.0 - lo_at.0;
                let frac = (-lo_at.0 / rise).clamp(0.0, 1.0);
                hermite_start(lo_at.1, hi_at.1, (lo, hi), rise, frac)
            } else {
                t - f / speed
            };
            if newton == t {
                break; // converged to the last bit
            }
            // Newton while it stays inside the bracket; from the fourth
            // step on also only while it halves the residual, since across
            // a corner in |p'| plain Newton can jump between two points for
            // ever
            let newton_ok =
                speed > 0.0 && newton >= lo && newton <= hi && (step < 3 || f.abs() <= 0.5 * last);
            last = f.abs();
            t = if newton_ok { newton } else { 0.5 * (lo + hi) };
        }
        t
    }
}

/// Where `S` reaches `goal` in a piece `[a, b]` of arc `ds` whose speeds
/// are `v0` at `a` and `v1` just before `b`: the inverse of the piece's
/// cubic Hermite `S(t)` (the arc from `a`, `ds` at `b`, slopes the speeds,
/// each capped at three times the mean speed `ds / (b − a)` so that the
/// cubic is monotone), by three safeguarded Newton steps on the cubic from
/// the straight line. Exact where `|p'|` is a quadratic in `t`; off by
/// O(h⁴) where it is smooth (the straight line by O(h²), the inverse
/// function's own Hermite, with slopes `1/|p'|`, by much more where the
/// speed falls across the piece). The f64 twin of
/// [`crate::cpu::sample::hermite_guess`].
fn hermite_start(v0: f64, v1: f64, (a, b): (f64, f64), ds: f64, frac: f64) -> f64 {
    let w = b - a;
    // (max and min, not clamp: `w` is NaN for a track whose times overflow)
    a + (arc_inverse(v0 * w, v1 * w, ds, frac) * w).max(0.0).min(w)
}

/// The parameter `u` in [0, 1] where the cubic `S(u)` with `S(0) = 0`,
/// `S(1) = ds`, `S'(0) = d0`, `S'(1) = d1` (per unit of `u`, each capped at
/// `3 ds`) reaches `frac · ds`: three Newton steps kept inside a shrinking
/// bracket (bisection where a step would leave it), from `u = frac`.
pub(crate) fn arc_inverse(d0: f64, d1: f64, ds: f64, frac: f64) -> f64 {
    if ds.is_nan() || ds <= 0.0 {
        return frac;
    }
    let cap = 3.0 * ds;
    let a0 = if d0 >= 0.0 { d0.min(cap) / ds } else { 0.0 };
    let a1 = if d1 >= 0.0 { d1.min(cap) / ds } else { 0.0 };
    // S(u) / ds = c3 u³ + c2 u² + c1 u
    let (c1, c2, c3) = (a0, 3.0 - 2.0 * a0 - a1, a0 + a1 - 2.0);
    let (mut lo, mut hi, mut u) = (0.0f64, 1.0f64, frac);
    for _ in 0..3 {
        let f = ((c3 * u + c2) * u + c1) * u - frac;
        if f < 0.0 {
            lo = u;
        } else {
            hi = u;
        }
        let d = (3.0 * c3 * u + 2.0 * c2) * u + c1;
        let next = u - f / d;
        u = if d > 0.0 && next >= lo && next <= hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    u
}
