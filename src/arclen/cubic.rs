//! The arc length of cubic segments. Planar ones (the third and fourth
//! components 0, as for every 2-D track) go to `planar.rs`: Gauss-Legendre
//! orders chosen up front from the speed's singularities, with an error
//! bound. The others: Gauss-Kronrod quadrature (10 and 21
//! points) of the speed `|p'(u)|`, on pieces split where the speed has its
//! extrema (so that a near-cusp, where the speed dips towards zero, sits at
//! a piece's end and the bisection closes in on it): a piece is accepted
//! alone where its two rules agree and its speed does not dip at the ends,
//! else bisected until its estimate and the sum of its halves' agree, each
//! to a quarter of its share of the accuracy.
//! No allocation; the speed is a quadratic `A u² + B u + C` in each
//! component, evaluated directly.

use crate::roots::roots_in_unit;
use crate::segment::CubicSegment;
use glam::DVec4;

/// Kronrod nodes on [0, 1] of the 21-point rule (the 10-point Gauss nodes
/// are the odd ones), from QUADPACK's `qk21`.
const XK: [f64; 11] = [
    0.995_657_163_025_808_1,
    0.973_906_528_517_171_7,
    0.930_157_491_355_708_2,
    0.865_063_366_688_984_5,
    0.780_817_726_586_416_9,
    0.679_409_568_299_024_4,
    0.562_757_134_668_604_7,
    0.433_395_394_129_247_2,
    0.294_392_862_701_460_2,
    0.148_874_338_981_631_2,
    0.0,
];
/// Kronrod weights.
const WK: [f64; 11] = [
    0.011_694_638_867_371_874,
    0.032_558_162_307_964_73,
    0.054_755_896_574_352,
    0.075_039_674_810_919_95,
    0.093_125_454_583_697_6,
    0.109_387_158_802_297_64,
    0.123_491_976_262_065_85,
    0.134_709_217_311_473_33,
    0.142_775_938_577_060_08,
    0.147_739_104_901_338_5,
    0.149_445_554_002_916_9,
];
/// Gauss weights of the nodes `XK[1]`, `XK[3]`, … `XK[9]`.
const WG: [f64; 5] = [
    0.066_671_344_308_688_14,
    0.149_451_349_150_580_6,
    0.219_086_362_515_982_04,
    0.269_266_719_309_996_36,
    0.295_524_224_714_752_87,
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

    /// The 21-point Kronrod estimate of `∫_lo^hi` and its difference from
    /// the 10-point Gauss estimate on the same nodes.
    #[inline]
    fn gk(&self, lo: f64, hi: f64) -> (f64, f64) {
        let h = 0.5 * (hi - lo);
        let m = 0.5 * (hi + lo);
        let mut k = self.at(m) * WK[10];
        let mut g = 0.0;
        for j in 0..10 {
            let x = h * XK[j];
            let f = self.at(m - x) + self.at(m + x);
            k += WK[j] * f;
            if j % 2 == 1 {
                g += WG[j / 2] * f;
            }
        }
        (k * h, (k - g).abs() * h)
    }

    /// `∫_lo^hi |p'|` to within `tol` (absolute), given the piece's
    /// estimate and error estimate: accepted on its own when the 10- and
    /// 21-point rules agree to a quarter of `tol` and the speed at both
    /// ends is at least a quarter of its mean (no dip that both rules could
    /// miss); else its halves are estimated, and accepted when their sum
    /// agrees with the piece's to a quarter of `tol` and their own rules
    /// agree too; else each half is refined with half the tolerance.
    fn adaptive(
        &self,
        lo: f64,
        hi: f64,
        (whole, err): (f64, f64),
        tol: f64,
        budget: &mut usize,
    ) -> f64 {
        let mean = whole / (hi - lo);
        if err <= 0.25 * tol && self.at(lo).min(self.at(hi)) >= 0.25 * mean {
            return whole;
        }
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return whole;
        }
        let (l, el) = self.gk(lo, mid);
        let (r, er) = self.gk(mid, hi);
        // below f64's own rounding of the piece no bisection helps
        let tol = tol.max(4e-16 * (l + r));
        // (a quarter: near a cusp the halves' sum can be off by as much as
        // its difference from the whole)
        if ((l + r - whole).abs() <= 0.25 * tol && el + er <= 0.25 * tol) || *budget == 0 {
            return l + r;
        }
        *budget -= 1;
        self.adaptive(lo, mid, (l, el), 0.5 * tol, budget)
            + self.adaptive(mid, hi, (r, er), 0.5 * tol, budget)
    }
}

/// The length of segment `s` between `u0` and `u1` (0 ≤ u0 ≤ u1 ≤ 1, in the
/// segment's own parameter), to within `accuracy` (absolute, in length
/// units). Planar segments (components 3 and 4 zero): the speed's complex
/// singularities in closed form, each piece given the smallest
/// Gauss-Legendre order whose a-priori error bound meets its share of the
/// accuracy, split at a near singularity only where that bound asks for
/// more than 48 points. Others: split where the speed has its extrema,
/// then Gauss-Kronrod (10/21) on each piece, accepted alone where the two
/// rules agree and the speed does not dip at its ends, else bisected until
/// a piece and its two halves agree. Both are tested at 1e-3 … 1e-11 on
/// 20,000 cubics against an independent reference
/// (`tests/arclen_contract.rs`). Accuracies finer than
/// f64's rounding of the length are taken as that; `u0 >= u1` gives 0; a
/// segment with non-finite values gives NaN. Work is capped at
/// [`MAX_PIECES`] bisections.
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
    let planar = [sp.a, sp.b, sp.c].iter().all(|v| v.z == 0.0 && v.w == 0.0);
    if planar {
        let xy = |v: DVec4| v.truncate().truncate();
        return super::planar::length(xy(sp.a), xy(sp.b), xy(sp.c), u0, u1, accuracy);
    }
    // d/du |p'|² / 2 = 2(A·A) u³ + 3(A·B) u² + (B·B + 2 A·C) u + B·C
    let coef = [
        sp.b.dot(sp.c),
        sp.b.dot(sp.b) + 2.0 * sp.a.dot(sp.c),
        3.0 * sp.a.dot(sp.b),
        2.0 * sp.a.dot(sp.a),
    ];
    let (r, n) = roots_in_unit(coef);
    pieces(&sp, &r[..n], u0, u1, accuracy)
}

/// `∫_u0^u1` of the speed, split at `roots`, each piece to its share of
/// `accuracy`.
fn pieces(sp: &Speed, roots: &[f64], u0: f64, u1: f64, accuracy: f64) -> f64 {
    let mut budget = MAX_PIECES;
    let span = u1 - u0;
    let tol = accuracy.max(0.0);
    let mut total = 0.0;
    let mut lo = u0;
    for &x in roots.iter().chain(std::iter::once(&u1)) {
        let hi = x.min(u1);
        if hi > lo {
            let whole = sp.gk(lo, hi);
            total += sp.adaptive(lo, hi, whole, tol * (hi - lo) / span, &mut budget);
            lo = hi;
        }
    }
    total
}
