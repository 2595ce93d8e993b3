//! The arc length of a planar cubic with its Gauss-Legendre orders chosen
//! up front, from where the speed's singularities are.
//!
//! In the plane the velocity `p'(u) = A u² + B u + C` is the complex
//! quadratic `F(u) = α u² + β u + γ` (α = A.x + i A.y, …), and for real `u`
//! the speed is `|F(u)| = |α| |u − z₁| |u − z₂|`, with `z₁`, `z₂` the roots of
//! `F`, found in closed form. Continued off the real line the speed is
//! `√(F(u) F̄(u))`, analytic except at `z₁, z₂` and their conjugates. So for
//! a piece `[lo, hi]` the largest Bernstein ellipse in which the speed is
//! analytic is known exactly, and with it an error bound for the `n`-point
//! Gauss-Legendre rule (Trefethen, *Is Gauss quadrature better than
//! Clenshaw-Curtis?*, SIAM Review 50 (2008), Theorem 4.5):
//! `|I − Iₙ| ≤ h · (64/15) · M · ρ^(−2(n−1)) / (ρ² − 1)`, `h` the piece's
//! half-width, `ρ` the ellipse's parameter, `M` a bound of `|√(F F̄)|` in it
//! (from the factored form). The order is the smallest whose bound meets
//! the piece's share of the accuracy; a piece is split (at the real part of
//! the nearest root when that lies inside, else in half) only where two
//! halves need fewer evaluations than the whole.
//!
//! A root within rounding of the real line (a cusp, or a straight curve
//! turning back) is a kink of the speed, not a branch point: it is taken as
//! real where the bound on what that changes (the integral and the rule's
//! sum, `δ²`-small in the root's distance δ from the axis) fits in a quarter
//! of the piece's share, and the piece is split exactly there.
//!
//! No allocation: the rules for 1 … [`MAX_ORDER`] points are computed once.

use glam::DVec2;
use num_complex::Complex64;
use std::sync::LazyLock;

/// The highest Gauss-Legendre order used on one piece.
pub const MAX_ORDER: usize = 48;
/// Pieces needing more points than this are split.
pub(super) const SPLIT_ABOVE: usize = 48;
/// Most splits of one segment (a guard; a cubic with finite values needs a
/// few dozen at 1e-11).
pub(super) const MAX_SPLITS: usize = 4096;
/// A root within this fraction of a piece's length from the real axis is
/// weighed as a kink ([`Planar::plan`]).
pub(super) const NEAR_REAL: f64 = 1e-3;

/// One n-point rule on [-1, 1]: the nodes x > 0 with their weights (each
/// used at ±x), the weight of the node at 0 (odd n; else 0), and
/// `Σ wᵢ / (1 − xᵢ)` over all nodes (the sum bounding how much a kink's
/// rounding at an end changes the rule's value).
pub(super) struct Rule {
    /// the nodes x > 0, padded with zero weights to a multiple of 4
    pub(super) xs: Vec<f64>,
    /// their weights
    pub(super) ws: Vec<f64>,
    pub(super) centre: f64,
    near_end: f64,
}

pub(super) static RULES: LazyLock<Vec<Rule>> =
    LazyLock::new(|| (0..=MAX_ORDER).map(rule).collect());

/// The n-point Gauss-Legendre rule, nodes by Newton's method on `P_n`.
fn rule(n: usize) -> Rule {
    let legendre = |z: f64| {
        let (mut p0, mut p1) = (1.0, z);
        for k in 2..=n {
            let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        (p1, n as f64 * (z * p1 - p0) / (z * z - 1.0))
    };
    let mut r = Rule {
        xs: vec![],
        ws: vec![],
        centre: 0.0,
        near_end: 0.0,
    };
    if n == 0 {
        return r;
    }
    if n == 1 {
        r.centre = 2.0;
        r.near_end = 2.0;
        return r;
    }
    for i in 0..n / 2 {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        // (converged when the step is within a few ulps of z: further
        // steps only move it by rounding)
        for _ in 0..100 {
            let (p, dp) = legendre(z);
            let dz = p / dp;
            z -= dz;
            if dz.abs() <= 4.0 * f64::EPSILON * z.abs() {
                break;
            }
        }
        let (_, dp) = legendre(z);
        let w = 2.0 / ((1.0 - z * z) * dp * dp);
        r.xs.push(z);
        r.ws.push(w);
        r.near_end += w / (1.0 - z) + w / (1.0 + z);
    }
    if n % 2 == 1 {
        let (_, dp) = legendre(0.0);
        r.centre = 2.0 / (dp * dp);
        r.near_end += r.centre;
    }
    while !r.xs.len().is_multiple_of(4) {
        r.xs.push(0.0);
        r.ws.push(0.0);
    }
    r
}

/// A planar cubic's velocity, its complex form and the roots of that.
#[derive(Debug)]
pub(super) struct Planar {
    pub(super) a: DVec2,
    pub(super) b: DVec2,
    pub(super) c: DVec2,
    /// `|α|`, or `|β|` when α = 0 (F linear), or `|γ|` (F constant).
    pub(super) lead: f64,
    pub(super) roots: [Complex64; 2],
    pub(super) n_roots: usize,
}

/// The principal square root, algebraically (no trigonometry).
#[inline]
fn csqrt(z: Complex64) -> Complex64 {
    let r = z.norm_sqr().sqrt();
    let re = (0.5 * (r + z.re)).max(0.0).sqrt();
    let im = (0.5 * (r - z.re)).max(0.0).sqrt();
    Complex64::new(re, if z.im < 0.0 { -im } else { im })
}

/// `|z − m|` for real `m`.
#[inline]
fn dist(z: Complex64, m: f64) -> f64 {
    let x = z.re - m;
    (x * x + z.im * z.im).sqrt()
}

/// How far (in half-widths) the ellipse through `z` reaches along the real
/// axis from the piece's centre `m`: its semi-major axis `a` (the ellipse
/// parameter is `ρ = a + √(a² − 1)`).
#[inline]
fn semi_major(z: Complex64, m: f64, h: f64) -> f64 {
    (dist(z, m - h) + dist(z, m + h)) / (2.0 * h)
}

impl Planar {
    pub(super) fn new(a: DVec2, b: DVec2, c: DVec2) -> Planar {
        let al = Complex64::new(a.x, a.y);
        let be = Complex64::new(b.x, b.y);
        let ga = Complex64::new(c.x, c.y);
        let mut p = Planar {
            a,
            b,
            c,
            lead: 0.0,
            roots: [Complex64::new(0.0, 0.0); 2],
            n_roots: 0,
        };
        if al.norm_sqr() > 0.0 {
            // the stable form: q = −(β + √(β² − 4αγ))/2 with the root's
            // sign chosen against cancellation; z₁ = q/α, z₂ = γ/q
            let d = csqrt(be * be - 4.0 * al * ga);
            let s = if (be.conj() * d).re >= 0.0 { d } else { -d };
            let q = -0.5 * (be + s);
            p.lead = al.norm();
            if q.norm_sqr() > 0.0 {
                p.roots = [q / al, ga / q];
            } else {
                // β = γ = 0: F = α u², a double root at 0
                p.roots = [Complex64::new(0.0, 0.0); 2];
            }
            p.n_roots = 2;
        } else if be.norm_sqr() > 0.0 {
            p.lead = be.norm();
            p.roots[0] = -ga / be;
            p.n_roots = 1;
        } else {
            p.lead = ga.norm();
        }
        p
    }

    #[inline(always)]
    pub(super) fn speed(&self, u: f64) -> f64 {
        ((self.a * u + self.b) * u + self.c).length()
    }

    /// The bound `|α| Π (|m − zₖ| + h a)` of the speed on the ellipse of
    /// semi-major axis `a` (in half-widths) around the piece, the roots
    /// taken as given in `roots`.
    #[inline]
    fn bound(&self, roots: &[Complex64], m: f64, h: f64, a: f64) -> f64 {
        roots
            .iter()
            .fold(self.lead, |acc, z| acc * (dist(*z, m) + h * a))
    }

    /// Whether a root lies within [`NEAR_REAL`] of `len` (a piece's length) from
    /// the real axis: then [`Planar::plan`] weighs taking it as a kink.
    /// A root that is not near real for a piece is not for any part of it.
    #[inline(always)]
    fn near_real(&self, len: f64) -> bool {
        self.roots[..self.n_roots]
            .iter()
            .any(|z| z.im.abs() <= NEAR_REAL * len)
    }

    /// What to do with the piece `[lo, hi]` and its share `tol`: the rule
    /// of the smallest order whose bound meets `tol`, or a split.
    #[inline(always)]
    fn plan(&self, lo: f64, hi: f64, tol: f64) -> Step {
        if self.near_real(hi - lo) {
            return self.plan_near_real(lo, hi, tol);
        }
        self.plan_ellipse(lo, hi, tol, [false; 2])
    }

    /// The order for `[lo, hi]` from the ellipse through the nearest root
    /// not taken as real (`as_real`: those are kinks at their real parts),
    /// or a split where more than [`SPLIT_ABOVE`] points would be needed.
    #[inline(always)]
    pub(super) fn plan_ellipse(&self, lo: f64, hi: f64, tol: f64, as_real: [bool; 2]) -> Step {
        let (h, m) = (0.5 * (hi - lo), 0.5 * (hi + lo));
        let mut a = f64::INFINITY;
        let mut nearest = m;
        let mut taken = [Complex64::new(0.0, 0.0); 2];
        for (k, z) in self.roots[..self.n_roots].iter().enumerate() {
            taken[k] = if as_real[k] {
                Complex64::new(z.re, 0.0)
            } else {
                let s = semi_major(*z, m, h);
                if s < a {
                    a = s;
                    nearest = z.re;
                }
                *z
            };
        }
        let n = order_for(a, self.bound(&taken[..self.n_roots], m, h, a), h, tol);
        if n <= SPLIT_ABOVE {
            return Step::Rule(n);
        }
        split_at(lo, hi, nearest, tol, n)
    }

    /// [`Planar::plan`] where a root lies within [`NEAR_REAL`] of the piece's
    /// length from the real axis: taken as real (a kink, split at) where
    /// what that changes fits in a quarter of `tol`.
    #[inline(never)]
    fn plan_near_real(&self, lo: f64, hi: f64, tol: f64) -> Step {
        let (h, m) = (0.5 * (hi - lo), 0.5 * (hi + lo));
        let mut as_real = [false; 2];
        let mut real_cost = 0.0;
        let roots = &self.roots[..self.n_roots];
        let len = hi - lo;
        for (k, z) in roots.iter().enumerate() {
            let d = z.im.abs();
            if d > NEAR_REAL * len {
                continue;
            }
            // the other factors' bound on the piece (real u)
            let other = roots
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .fold(self.lead, |acc, (_, y)| acc * (dist(*y, m) + h));
            // ∫ (√(x² + δ²) − |x|) over the piece, and its rule's sum
            let n_max = RULES[MAX_ORDER].near_end;
            let cost =
                other * 0.5 * d * d * (1.0 + (2.0 * len / d.max(1e-300)).ln().max(0.0) + n_max);
            if cost <= 0.25 * tol - real_cost {
                as_real[k] = true;
                real_cost += cost;
                let c = z.re;
                if c > lo && c < hi && (c - lo).min(hi - c) > 1e-14 * len {
                    return Step::Split(c, tol * (c - lo) / len, MAX_ORDER + 1);
                }
            }
        }
        // the ellipse: limited by the roots not taken as real
        self.plan_ellipse(lo, hi, tol - real_cost, as_real)
    }
}

/// What [`Planar::plan`] decides for a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Step {
    /// the rule with this many points
    Rule(usize),
    /// split at this parameter, the left part's share of the tolerance,
    /// and the order the whole would have needed (used where no more
    /// splits are allowed)
    Split(f64, f64, usize),
}

/// Split `[lo, hi]` at `at` (the real part of the root limiting its
/// ellipse) where that lies well inside, else in half.
#[inline(always)]
pub(super) fn split_at(lo: f64, hi: f64, at: f64, tol: f64, n: usize) -> Step {
    let len = hi - lo;
    let c = if at > lo + 0.05 * len && at < hi - 0.05 * len {
        at
    } else {
        0.5 * (lo + hi)
    };
    Step::Split(c, tol * (c - lo) / len, n)
}

/// `∫_u0^u1 |F|` to within `tol`: pieces planned and integrated from a
/// stack, left to right (at most [`MAX_SPLITS`] splits; at the stack's
/// depth, or past the splits, a piece takes the highest order).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
pub(super) fn integrate(p: &Planar, u0: f64, u1: f64, tol: f64) -> f64 {
    // the x86-64 clones evaluate four nodes per register with AVX2 code
    let avx2 = multiversion::target::match_target! {
        "x86_64+avx512f+avx512vl+fma" => true,
        "x86_64+avx2+fma" => true,
        _ => false,
    };
    let _ = avx2;
    const DEPTH: usize = 64;
    let mut stack = [(0.0f64, 0.0f64, 0.0f64); DEPTH];
    stack[0] = (u0, u1, tol);
    let mut top = 1;
    let mut splits = MAX_SPLITS;
    let mut total = 0.0;
    while top > 0 {
        top -= 1;
        let (lo, hi, tol) = stack[top];
        let (h, m) = (0.5 * (hi - lo), 0.5 * (hi + lo));
        if p.n_roots == 0 {
            // constant speed
            total += (hi - lo) * p.lead;
            continue;
        }
        let n = match p.plan(lo, hi, tol) {
            Step::Rule(n) => n,
            Step::Split(c, tl, n) => {
                if top + 2 <= DEPTH && splits > 0 && c > lo && c < hi {
                    splits -= 1;
                    // the right part under the left, so the left goes first
                    stack[top] = (c, hi, tol - tl);
                    stack[top + 1] = (lo, c, tl);
                    top += 2;
                    continue;
                }
                n
            }
        };
        let r = &RULES[n.min(MAX_ORDER)];
        let mut acc = [0.0f64; 4];
        for (x4, w4) in r.xs.chunks_exact(4).zip(r.ws.chunks_exact(4)) {
            let (x4, w4) = (x4.try_into().expect("4"), w4.try_into().expect("4"));
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: `avx2` is set only in code compiled for (and run
                // on) CPUs with AVX2
                unsafe { nodes4_avx2(p, m, h, x4, w4, &mut acc) };
                continue;
            }
            nodes4(p, m, h, x4, w4, &mut acc);
        }
        total += (r.centre * p.speed(m) + ((acc[0] + acc[2]) + (acc[1] + acc[3]))) * h;
    }
    total
}

/// One chunk of [`integrate`]'s nodes: the speeds at `m ∓ h x` for four
/// nodes `x`, added to `acc` with their weights.
#[inline(always)]
fn nodes4(p: &Planar, m: f64, h: f64, x4: &[f64; 4], w4: &[f64; 4], acc: &mut [f64; 4]) {
    let mut f = [0.0f64; 4];
    for j in 0..4 {
        let x = h * x4[j];
        f[j] = p.speed(m - x) + p.speed(m + x);
    }
    for j in 0..4 {
        acc[j] += w4[j] * f[j];
    }
}

/// [`nodes4`] with AVX2: the four nodes across the lanes of one register
/// (each component's Horner's rule and the square root four at a time).
/// The same operations (no fused multiply-add), so the same bits.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn nodes4_avx2(
    p: &Planar,
    m: f64,
    h: f64,
    x4: &[f64; 4],
    w4: &[f64; 4],
    acc: &mut [f64; 4],
) {
    use std::arch::x86_64::*;
    let set = _mm256_set1_pd;
    // SAFETY: the arrays hold four f64s each
    let (x4, w4, a4) = unsafe {
        (
            _mm256_loadu_pd(x4.as_ptr()),
            _mm256_loadu_pd(w4.as_ptr()),
            _mm256_loadu_pd(acc.as_ptr()),
        )
    };
    let speed = |u: __m256d| {
        let x = _mm256_add_pd(_mm256_mul_pd(set(p.a.x), u), set(p.b.x));
        let x = _mm256_add_pd(_mm256_mul_pd(x, u), set(p.c.x));
        let y = _mm256_add_pd(_mm256_mul_pd(set(p.a.y), u), set(p.b.y));
        let y = _mm256_add_pd(_mm256_mul_pd(y, u), set(p.c.y));
        _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)))
    };
    let hx = _mm256_mul_pd(set(h), x4);
    let f = _mm256_add_pd(
        speed(_mm256_sub_pd(set(m), hx)),
        speed(_mm256_add_pd(set(m), hx)),
    );
    let a4 = _mm256_add_pd(a4, _mm256_mul_pd(w4, f));
    // SAFETY: `acc` holds four f64s
    unsafe { _mm256_storeu_pd(acc.as_mut_ptr(), a4) };
}

/// The smallest n ≥ 2 with `h (64/15) M ρ^(−2(n−1)) / (ρ² − 1) ≤ tol`, for the
/// ellipse of semi-major axis `a` (`MAX_ORDER + 1` where none is; 2 where
/// the speed has no singularity): `n − 1` found bit by bit from the powers
/// `ρ², ρ⁴, … ρ⁶⁴` (multiplications and comparisons only).
#[inline]
fn order_for(a: f64, m: f64, h: f64, tol: f64) -> usize {
    if a.is_infinite() {
        return 2;
    }
    if a.is_nan() || a <= 1.0 || tol.is_nan() || tol <= 0.0 {
        return MAX_ORDER + 1;
    }
    let rho = a + (a * a - 1.0).sqrt();
    let r2 = rho * rho;
    // the order's condition: r2^(n−1) ≥ t
    let t = h * (64.0 / 15.0) * m / ((r2 - 1.0) * tol);
    if !t.is_finite() {
        // (also NaN)
        return MAX_ORDER + 1;
    }
    if t <= r2 {
        return 2;
    }
    let mut pow = [r2; 6];
    for i in 1..6 {
        pow[i] = pow[i - 1] * pow[i - 1];
    }
    if pow[5] * pow[3] * pow[2] * pow[1] * pow[0] < t {
        // r2^47 < t: more than 48 points
        return MAX_ORDER + 1;
    }
    // the largest k with r2^k < t, then n − 1 = k + 1
    let (mut k, mut acc) = (0usize, 1.0);
    for bit in (0..6).rev() {
        if acc * pow[bit] < t {
            acc *= pow[bit];
            k += 1 << bit;
        }
    }
    (k + 2).max(2)
}

/// The length between `u0` and `u1` (0 ≤ u0 < u1 ≤ 1) of the planar cubic
/// with velocity `a u² + b u + c`, to within `accuracy` (absolute), taken no
/// finer than f64's rounding of the length.
pub(super) fn length(a: DVec2, b: DVec2, c: DVec2, u0: f64, u1: f64, accuracy: f64) -> f64 {
    let p = Planar::new(a, b, c);
    if !(p.lead.is_finite() && p.roots.iter().all(|z| z.re.is_finite() && z.im.is_finite())) {
        return f64::NAN;
    }
    // f64's own rounding of the length, from a rough estimate of it
    let rough = (u1 - u0) * (a.length() + b.length() + c.length());
    let tol = accuracy.max(4e-16 * rough);
    integrate(&p, u0, u1, tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_nodes_equal_the_portable_nodes_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        use rand::{Rng, SeedableRng};
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut next = |scale: f64| r.random_range(-1.0..1.0) * scale;
        let mut differ = 0;
        for _ in 0..20_000 {
            let s = 10f64.powf(next(3.0));
            let p = Planar::new(
                DVec2::new(next(s), next(s)),
                DVec2::new(next(s), next(s)),
                DVec2::new(next(s), next(s)),
            );
            let (m, h) = (0.5 + next(0.5), next(0.5).abs());
            let x4 = [next(1.0), next(1.0), next(1.0), next(1.0)];
            let w4 = [next(1.0).abs(), next(1.0).abs(), 0.0, next(1.0).abs()];
            let start = [next(9.0), next(9.0), next(9.0), next(9.0)];
            let (mut want, mut got) = (start, start);
            nodes4(&p, m, h, &x4, &w4, &mut want);
            // SAFETY: AVX2 was detected above
            unsafe { nodes4_avx2(&p, m, h, &x4, &w4, &mut got) };
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits));
            // negative control: other nodes give other sums
            let mut moved = start;
            nodes4(
                &p,
                m,
                h,
                &[x4[0] * 0.5, x4[1], x4[2], x4[3]],
                &w4,
                &mut moved,
            );
            differ += (moved != want) as usize;
        }
        assert!(differ > 15_000, "{differ}");
    }

    /// The bit-by-bit search gives the smallest order whose bound meets
    /// the tolerance, as a plain count upwards does.
    #[test]
    fn order_search_is_the_smallest_order_meeting_the_bound() {
        let mut seen = [false; MAX_ORDER + 2];
        for i in 0..20_000 {
            let f = |k: u32| ((i as f64 + 0.5) * (0.618_033_988_749_895 * k as f64 + 0.1)).fract();
            let a = 1.0 + 10f64.powf(-4.0 + 5.0 * f(1));
            let (m, h, tol) = (
                10f64.powf(3.0 * f(2)),
                0.5 * f(3) + 1e-3,
                10f64.powf(-12.0 + 10.0 * f(4)),
            );
            let rho = a + (a * a - 1.0).sqrt();
            let bound = |n: usize| {
                h * (64.0 / 15.0) * m * rho.powi(-2 * (n as i32 - 1)) / (rho * rho - 1.0)
            };
            let want = (2..=MAX_ORDER)
                .find(|&n| bound(n) <= tol)
                .unwrap_or(MAX_ORDER + 1);
            let got = order_for(a, m, h, tol);
            seen[got] = true;
            // equal, or off by one where the bound sits within rounding of tol
            assert!(
                got == want || (bound(want.min(got)) / tol - 1.0).abs() < 1e-12,
                "a {a} m {m} h {h} tol {tol}: {got} against {want}"
            );
        }
        assert!(
            seen[2] && seen[10] && seen[MAX_ORDER + 1],
            "the inputs reach both ends"
        );
    }

    /// A curve split anywhere: the parts add up to the whole, within the
    /// accuracies asked; a non-finite curve gives NaN.
    #[test]
    fn parts_add_up_and_non_finite_curves_give_nan() {
        let (a, b, c) = (
            DVec2::new(-30.0, 12.0),
            DVec2::new(24.0, -30.0),
            DVec2::new(3.0, 9.0),
        );
        let whole = length(a, b, c, 0.0, 1.0, 1e-13);
        for u in [1e-9, 0.1, 0.37, 0.5, 0.99] {
            let parts = length(a, b, c, 0.0, u, 1e-12) + length(a, b, c, u, 1.0, 1e-12);
            assert!(
                (parts - whole).abs() < 3e-12,
                "{u}: {parts} against {whole}"
            );
        }
        assert!(length(DVec2::new(f64::NAN, 0.0), b, c, 0.0, 1.0, 1e-6).is_nan());
        assert!(length(a, DVec2::new(f64::INFINITY, 0.0), c, 0.0, 1.0, 1e-6).is_nan());
    }
}
