//! The arc length of cubic segments: Gauss-Kronrod quadrature (7 and 15
//! points) of the speed `|p'(u)|`, on pieces split where the speed has its
//! extrema (so that a near-cusp, where the speed dips towards zero, sits at
//! a piece's end and the bisection closes in on it), bisected until a
//! piece's estimate and the sum of its halves' agree to within its share of
//! the accuracy.
//! No allocation; the speed is a quadratic `A u² + B u + C` in each
//! component, evaluated directly.

use crate::segment::CubicSegment;
use glam::DVec4;

/// Kronrod nodes on [0, 1] of the 15-point rule (the 7-point Gauss nodes
/// are the odd ones), from QUADPACK's `qk15`.
const XK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights.
const WK: [f64; 8] = [
    0.022_935_322_010_529_225,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];
/// Gauss weights of the nodes `XK[1]`, `XK[3]`, `XK[5]` and `XK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Most bisections one segment may take (a guard: a segment with finite
/// values needs a few dozen at 1e-11).
pub const MAX_PIECES: usize = 4096;

/// The speed of one cubic, `|A u² + B u + C|`.
#[derive(Debug, Clone, Copy)]
struct Speed {
    a: DVec4,
    b: DVec4,
    c: DVec4,
}

impl Speed {
    #[inline(always)]
    fn at(&self, u: f64) -> f64 {
        ((self.a * u + self.b) * u + self.c).length()
    }

    /// The 15-point Kronrod estimate of `∫_lo^hi` and its difference from
    /// the 7-point Gauss estimate on the same nodes.
    #[inline]
    fn gk15(&self, lo: f64, hi: f64) -> (f64, f64) {
        let h = 0.5 * (hi - lo);
        let m = 0.5 * (hi + lo);
        let fc = self.at(m);
        let (mut k, mut g) = (fc * WK[7], fc * WG[3]);
        for j in 0..7 {
            let x = h * XK[j];
            let f = self.at(m - x) + self.at(m + x);
            k += WK[j] * f;
            if j % 2 == 1 {
                g += WG[j / 2] * f;
            }
        }
        (k * h, (k - g).abs() * h)
    }

    /// `∫_lo^hi |p'|` to within `tol` (absolute), given `whole`, the
    /// 15-point estimate on the piece: its halves are estimated, and the
    /// piece is accepted when their sum agrees with `whole` to within `tol`
    /// and the halves' own 7- and 15-point rules agree too (the sum of the
    /// halves is then far more accurate than either test), else each half
    /// is refined with half the tolerance.
    fn adaptive(&self, lo: f64, hi: f64, whole: f64, tol: f64, budget: &mut usize) -> f64 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return whole;
        }
        let (l, el) = self.gk15(lo, mid);
        let (r, er) = self.gk15(mid, hi);
        // below f64's own rounding of the piece no bisection helps
        let tol = tol.max(4e-16 * (l + r));
        // (a quarter of the tolerance: near a cusp the halves' sum can be
        // off by as much as its difference from the whole)
        if ((l + r - whole).abs() <= 0.25 * tol && el + er <= 0.25 * tol) || *budget == 0 {
            return l + r;
        }
        *budget -= 1;
        self.adaptive(lo, mid, l, 0.5 * tol, budget) + self.adaptive(mid, hi, r, 0.5 * tol, budget)
    }
}

/// Real roots of `c3 x³ + c2 x² + c1 x + c0` in the open interval (0, 1),
/// increasing, at most three: the cubic's monotone stretches (split at the
/// roots of its derivative) each searched by safeguarded Newton steps.
fn roots_in_unit(c: [f64; 4]) -> ([f64; 3], usize) {
    let mut out = [0.0; 3];
    let mut n = 0;
    let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return (out, 0);
    }
    let [c0, c1, c2, c3] = c.map(|x| x / scale);
    let f = |x: f64| ((c3 * x + c2) * x + c1) * x + c0;
    let df = |x: f64| (3.0 * c3 * x + 2.0 * c2) * x + c1;
    // the derivative's roots split [0, 1] into monotone stretches
    let mut cuts = [0.0, 1.0, 1.0, 1.0];
    let mut m = 1;
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let push = |x: f64, cuts: &mut [f64; 4], m: &mut usize| {
        if x > 0.0 && x < 1.0 {
            cuts[*m] = x;
            *m += 1;
        }
    };
    if qa.abs() > 1e-14 {
        let d = qb * qb - 4.0 * qa * qc;
        if d >= 0.0 {
            let q = -0.5 * (qb + qb.signum() * d.sqrt());
            let (r1, r2) = (q / qa, if q != 0.0 { qc / q } else { q / qa });
            let (r1, r2) = (r1.min(r2), r1.max(r2));
            push(r1, &mut cuts, &mut m);
            if r2 != r1 {
                push(r2, &mut cuts, &mut m);
            }
        }
    } else if qb.abs() > 1e-14 {
        push(-qc / qb, &mut cuts, &mut m);
    }
    cuts[m] = 1.0;
    for w in 0..m {
        let (mut lo, mut hi) = (cuts[w], cuts[w + 1]);
        let (flo, fhi) = (f(lo), f(hi));
        if flo == 0.0 && lo > 0.0 {
            if n == 0 || out[n - 1] != lo {
                out[n] = lo;
                n += 1;
            }
            continue;
        }
        if flo.signum() == fhi.signum() || fhi == 0.0 {
            continue;
        }
        let rising = fhi > flo;
        let mut x = 0.5 * (lo + hi);
        for _ in 0..100 {
            let fx = f(x);
            if fx == 0.0 {
                break;
            }
            if (fx > 0.0) == rising {
                hi = x;
            } else {
                lo = x;
            }
            let d = df(x);
            let next = x - fx / d;
            x = if d != 0.0 && next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= 4.0 * f64::EPSILON * hi.max(1e-300) {
                break;
            }
        }
        if x > 0.0 && x < 1.0 && n < 3 {
            out[n] = x;
            n += 1;
        }
    }
    (out, n)
}

/// The length of segment `s` between `u0` and `u1` (0 ≤ u0 ≤ u1 ≤ 1, in the
/// segment's own parameter), to within `accuracy` (absolute, in length
/// units): split where the speed has its extrema, then Gauss-Kronrod on
/// each piece, bisected until a piece and its two halves agree to within
/// its share (tested on 20,000 cubics against an independent reference,
/// `tests/arclen_contract.rs`). Accuracies finer than f64's rounding of
/// the length are taken as that; a segment with non-finite values gives
/// NaN. Work is capped at [`MAX_PIECES`] bisections.
pub fn segment_length(s: &CubicSegment, u0: f64, u1: f64, accuracy: f64) -> f64 {
    // (also when either is NaN)
    if u1.partial_cmp(&u0) != Some(std::cmp::Ordering::Greater) {
        return 0.0;
    }
    let [a, b, c, _] = s.power();
    // p'(u) = 3a u² + 2b u + c
    let sp = Speed {
        a: 3.0 * a,
        b: 2.0 * b,
        c,
    };
    // d/du |p'|² / 2 = 2(A·A) u³ + 3(A·B) u² + (B·B + 2 A·C) u + B·C
    let coef = [
        sp.b.dot(sp.c),
        sp.b.dot(sp.b) + 2.0 * sp.a.dot(sp.c),
        3.0 * sp.a.dot(sp.b),
        2.0 * sp.a.dot(sp.a),
    ];
    let (r, n) = roots_in_unit(coef);
    let mut budget = MAX_PIECES;
    let span = u1 - u0;
    let tol = accuracy.max(0.0);
    let mut total = 0.0;
    let mut lo = u0;
    for &x in r[..n].iter().chain(std::iter::once(&u1)) {
        let hi = x.min(u1);
        if hi > lo {
            let whole = sp.gk15(lo, hi).0;
            total += sp.adaptive(lo, hi, whole, tol * (hi - lo) / span, &mut budget);
            lo = hi;
        }
    }
    total
}
