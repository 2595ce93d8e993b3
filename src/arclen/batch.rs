//! The lengths of many cubic segments at once. Planar ones are planned as
//! [`super::segment_length`] plans them (`planar.rs`: the speed's complex
//! roots, the same a-priori Gauss-Legendre orders and splits), but four
//! curves or pieces to a register: the roots of four curves, the orders of
//! four pieces, then every piece of every curve that needs the same order
//! evaluated four pieces at a time, one node of the rule across the lanes.
//!
//! Curves go in blocks of [`BLOCK`], so that the scratch (the curves'
//! velocities and roots, the pieces waiting to be planned and the pieces of
//! each order) stays in cache and is allocated once per call. The lanes are
//! AVX2 (x86-64); elsewhere, or without AVX2, each curve goes to
//! [`super::segment_length`].

// (off x86-64 the lanes' plan and scratch go unused: every curve takes
// `segment_length`)
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code, unused_imports))]

use super::planar::{MAX_ORDER, MAX_SPLITS, NEAR_REAL, RULES, Rule, SPLIT_ABOVE};
use crate::segment::CubicSegment;
use glam::DVec4;

/// Curves planned and evaluated together.
const BLOCK: usize = 256;

/// The length of each segment of `segs` over its whole parameter range
/// (`u` from 0 to 1), written to `out[i]`, each to within `accuracy`
/// (absolute, in length units) as [`super::segment_length`] gives it: the
/// same plan and bound (tested against it and against an independent
/// reference at 1e-3 … 1e-11), not always the same bits (the roots are
/// computed four at a time and a curve's pieces are added in another
/// order). Planar segments (components 3 and 4 of the velocity zero, as
/// for every 2-D track) are the fast case; others take
/// [`super::segment_length`] one at a time. The edges are its: accuracies
/// finer than f64's rounding of a length are taken as that, a segment with
/// non-finite values gives NaN. Panics never: a short `out` gets the
/// segments that fit, a long one keeps its extra entries.
pub fn lengths(segs: &[CubicSegment], accuracy: f64, out: &mut [f64]) {
    let n = segs.len().min(out.len());
    let (segs, out) = (&segs[..n], &mut out[..n]);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        let mut s = Scratch::new();
        for (segs, out) in segs.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            // SAFETY: AVX2 and FMA were detected above
            unsafe { s.block(segs, accuracy, out) };
        }
        return;
    }
    for (s, o) in segs.iter().zip(out) {
        *o = super::segment_length(s, 0.0, 1.0, accuracy);
    }
}

/// A piece waiting to be planned: its curve (in the block), its parameter
/// interval and its share of the accuracy.
#[derive(Clone, Copy)]
struct Piece {
    curve: usize,
    lo: f64,
    hi: f64,
    tol: f64,
}

/// A piece planned: its curve, the order of its rule, its centre and
/// half-width.
#[derive(Clone, Copy, Default)]
struct Planned {
    curve: u32,
    n: u32,
    m: f64,
    h: f64,
}

/// Four pieces' plans: the order each needs (past [`SPLIT_ABOVE`]: split,
/// at `c`, `tl` of the tolerance to the left part).
#[derive(Clone, Copy, Default)]
struct Plan4 {
    n: [i32; 4],
    c: [f64; 4],
    tl: [f64; 4],
}

/// What a call reuses from block to block: per curve of the block its
/// velocity `a u² + b u + c` and what [`Planar`] holds (structure of
/// arrays, so that four curves load as one register), then the pieces.
struct Scratch {
    /// `a.x, a.y, b.x, b.y, c.x, c.y` of the velocity
    coef: [Vec<f64>; 6],
    /// real and imaginary parts of the roots
    re: [Vec<f64>; 2],
    im: [Vec<f64>; 2],
    lead: Vec<f64>,
    tol: Vec<f64>,
    /// splits left to each curve
    splits: Vec<usize>,
    queue: Vec<Piece>,
    /// the plan of each four curves' whole range
    first: Vec<Plan4>,
    /// the generation being planned, and its plans (four pieces each)
    next: Vec<Piece>,
    plans: Vec<Plan4>,
    /// the planned pieces, then the same sorted by order
    planned: Vec<Planned>,
    sorted: Vec<Planned>,
}

impl Scratch {
    fn new() -> Scratch {
        let v = || vec![0.0; BLOCK];
        Scratch {
            coef: std::array::from_fn(|_| v()),
            re: [v(), v()],
            im: [v(), v()],
            lead: v(),
            tol: v(),
            splits: vec![0; BLOCK],
            queue: Vec::new(),
            first: vec![Plan4::default(); BLOCK / 4],
            next: Vec::new(),
            plans: Vec::new(),
            planned: Vec::new(),
            sorted: Vec::new(),
        }
    }

    /// The lengths of up to [`BLOCK`] segments.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn block(&mut self, segs: &[CubicSegment], accuracy: f64, out: &mut [f64]) {
        let n = segs.len();
        self.queue.clear();
        self.planned.clear();
        // the velocities; `regular[i]` false where components 3 and 4 move
        let mut regular = [false; BLOCK];
        for (i, s) in segs.iter().enumerate() {
            let [a, b, c] = velocity(s);
            regular[i] = [a, b, c].iter().all(|v| v.z == 0.0 && v.w == 0.0);
            for (k, x) in [a.x, a.y, b.x, b.y, c.x, c.y].into_iter().enumerate() {
                self.coef[k][i] = x;
            }
        }
        // the roots, four curves at a time; `regular[i]` false also where
        // the lanes' case does not apply
        for i in (0..n).step_by(4) {
            // SAFETY: AVX2 (this function's precondition)
            unsafe { self.roots4(i, n, accuracy, &mut regular) };
        }
        for (i, &regular) in regular[..n].iter().enumerate() {
            if regular {
                self.splits[i] = MAX_SPLITS;
                out[i] = 0.0;
                let piece = Piece {
                    curve: i,
                    lo: 0.0,
                    hi: 1.0,
                    tol: self.tol[i],
                };
                let plan = self.first[i / 4];
                self.follow(piece, &plan, i % 4);
            } else {
                out[i] = super::segment_length(&segs[i], 0.0, 1.0, accuracy);
            }
        }
        // the splits planned a generation at a time: the pieces' plans
        // four to a register (independent of each other), then their
        // splits make the next generation
        while !self.queue.is_empty() {
            let count = self.queue.len();
            let last = self.queue[count - 1];
            // the lanes past the pieces repeat the last one
            while !self.queue.len().is_multiple_of(4) {
                self.queue.push(last);
            }
            self.plans.clear();
            for four in self.queue.chunks_exact(4) {
                let four: &[Piece; 4] = four.try_into().expect("4");
                // SAFETY: AVX2 (this function's precondition)
                self.plans.push(unsafe { self.plan4(four) });
            }
            std::mem::swap(&mut self.queue, &mut self.next);
            self.queue.clear();
            for j in 0..count {
                let (piece, plan) = (self.next[j], self.plans[j / 4]);
                self.follow(piece, &plan, j % 4);
            }
        }
        // the pieces by order (a counting sort), each order's rule four
        // pieces at a time
        let mut at = [0usize; MAX_ORDER + 2];
        for p in &self.planned {
            at[p.n as usize + 1] += 1;
        }
        for n in 1..at.len() {
            at[n] += at[n - 1];
        }
        self.sorted.clear();
        self.sorted.resize(self.planned.len(), Planned::default());
        for p in &self.planned {
            self.sorted[at[p.n as usize]] = *p;
            at[p.n as usize] += 1;
        }
        let mut rest = &self.sorted[..];
        while let Some(first) = rest.first() {
            let n = first.n as usize;
            let run = rest.iter().take_while(|p| p.n as usize == n).count();
            let (same, after) = rest.split_at(run);
            rest = after;
            for four in same.chunks(4) {
                // the lanes past the pieces repeat the last one, with no width
                let lane = |k: usize| {
                    four.get(k).copied().unwrap_or(Planned {
                        h: 0.0,
                        ..four[four.len() - 1]
                    })
                };
                let lanes = [lane(0), lane(1), lane(2), lane(3)];
                // SAFETY: AVX2 (this function's precondition)
                let sums = unsafe { rule4(&self.coef, &RULES[n], n, &lanes) };
                for (p, s) in four.iter().zip(sums) {
                    out[p.curve as usize] += s;
                }
            }
        }
    }

    /// What lane `k` of `plan` says for `piece`: split it (the parts
    /// queued for the next generation) or take its rule.
    #[inline]
    fn follow(&mut self, piece: Piece, plan: &Plan4, k: usize) {
        let Piece { curve, lo, hi, tol } = piece;
        let (n, c, tl) = (plan.n[k], plan.c[k], plan.tl[k]);
        if n as usize > SPLIT_ABOVE && self.splits[curve] > 0 && c > lo && c < hi {
            self.splits[curve] -= 1;
            self.queue.push(Piece {
                curve,
                lo,
                hi: c,
                tol: tl,
            });
            self.queue.push(Piece {
                curve,
                lo: c,
                hi,
                tol: tol - tl,
            });
        } else {
            self.planned.push(Planned {
                curve: curve as u32,
                n: (n as u32).min(MAX_ORDER as u32),
                m: 0.5 * (hi + lo),
                h: 0.5 * (hi - lo),
            });
        }
    }

    /// The roots, lead and tolerance of curves `i … i + 3` (those past
    /// `n` are computed from stale values and never read) by the quadratic
    /// formula of [`Planar`] (its stable form), `regular[i + k]` cleared
    /// where that case does not apply: the velocity is not quadratic, its
    /// `q` is zero, a root is within [`NEAR_REAL`] of the real axis (a
    /// kink or nearly one, which the single-curve planner weighs) or a
    /// value is not finite.
    ///
    /// # Safety
    /// The CPU must have AVX2; `i + 4 <= BLOCK`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    unsafe fn roots4(&mut self, i: usize, n: usize, accuracy: f64, regular: &mut [bool; BLOCK]) {
        use std::arch::x86_64::*;
        let set = _mm256_set1_pd;
        // SAFETY: every array holds BLOCK entries and i + 4 <= BLOCK
        let load = |v: &[f64]| unsafe { _mm256_loadu_pd(v[i..i + 4].as_ptr()) };
        let (ax, ay, bx, by, cx, cy) = (
            load(&self.coef[0]),
            load(&self.coef[1]),
            load(&self.coef[2]),
            load(&self.coef[3]),
            load(&self.coef[4]),
            load(&self.coef[5]),
        );
        let (add, sub, mul, div) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);
        let zero = _mm256_setzero_pd();
        // β² − 4αγ
        let (fx, fy) = (mul(set(4.0), ax), mul(set(4.0), ay));
        let dre = sub(sub(mul(bx, bx), mul(by, by)), sub(mul(fx, cx), mul(fy, cy)));
        let dim = sub(mul(set(2.0), mul(bx, by)), add(mul(fx, cy), mul(fy, cx)));
        // its principal square root
        let r = _mm256_sqrt_pd(add(mul(dre, dre), mul(dim, dim)));
        let sre = _mm256_sqrt_pd(_mm256_max_pd(mul(set(0.5), add(r, dre)), zero));
        let sim = _mm256_sqrt_pd(_mm256_max_pd(mul(set(0.5), sub(r, dre)), zero));
        let sign = _mm256_and_pd(dim, set(-0.0));
        let sim = _mm256_xor_pd(
            sim,
            _mm256_and_pd(sign, _mm256_cmp_pd::<_CMP_LT_OQ>(dim, zero)),
        );
        // against cancellation: the root with Re(conj(β) d) >= 0
        let flip = _mm256_cmp_pd::<_CMP_LT_OQ>(add(mul(bx, sre), mul(by, sim)), zero);
        let neg = _mm256_and_pd(flip, set(-0.0));
        let (sre, sim) = (_mm256_xor_pd(sre, neg), _mm256_xor_pd(sim, neg));
        // q = −(β + s)/2, z₁ = q/α, z₂ = γ/q
        let qre = mul(set(-0.5), add(bx, sre));
        let qim = mul(set(-0.5), add(by, sim));
        let cdiv = |are: __m256d, aim: __m256d, bre: __m256d, bim: __m256d| {
            let nn = add(mul(bre, bre), mul(bim, bim));
            (
                div(add(mul(are, bre), mul(aim, bim)), nn),
                div(sub(mul(aim, bre), mul(are, bim)), nn),
            )
        };
        let (z1re, z1im) = cdiv(qre, qim, ax, ay);
        let (z2re, z2im) = cdiv(cx, cy, qre, qim);
        let al2 = add(mul(ax, ax), mul(ay, ay));
        let q2 = add(mul(qre, qre), mul(qim, qim));
        let lead = _mm256_sqrt_pd(al2);
        let len = |x: __m256d, y: __m256d| _mm256_sqrt_pd(add(mul(x, x), mul(y, y)));
        let rough = add(add(len(ax, ay), len(bx, by)), len(cx, cy));
        let tol = _mm256_max_pd(set(accuracy), mul(set(4e-16), rough));
        let abs = |x: __m256d| _mm256_andnot_pd(set(-0.0), x);
        let finite = |x: __m256d| _mm256_cmp_pd::<_CMP_LT_OQ>(abs(x), set(f64::INFINITY));
        let off_axis = |im: __m256d| _mm256_cmp_pd::<_CMP_GT_OQ>(abs(im), set(NEAR_REAL));
        let ok = [
            _mm256_cmp_pd::<_CMP_GT_OQ>(q2, zero),
            off_axis(z1im),
            off_axis(z2im),
            finite(z1re),
            finite(z2re),
            finite(lead),
            finite(tol),
        ]
        .into_iter()
        .fold(_mm256_cmp_pd::<_CMP_GT_OQ>(al2, zero), |a, b| {
            _mm256_and_pd(a, b)
        });
        // SAFETY: every array holds BLOCK entries and i + 4 <= BLOCK
        let store =
            |v: &mut [f64], x: __m256d| unsafe { _mm256_storeu_pd(v[i..i + 4].as_mut_ptr(), x) };
        store(&mut self.re[0], z1re);
        store(&mut self.im[0], z1im);
        store(&mut self.re[1], z2re);
        store(&mut self.im[1], z2im);
        store(&mut self.lead, lead);
        store(&mut self.tol, tol);
        // and the plan of the whole range
        // SAFETY: AVX2 (this function's precondition)
        self.first[i / 4] =
            unsafe { plan_lanes(set(0.0), set(1.0), tol, lead, [(z1re, z1im), (z2re, z2im)]) };
        let ok = _mm256_movemask_pd(ok);
        for k in 0..4.min(n - i) {
            regular[i + k] &= ok & (1 << k) != 0;
        }
    }

    /// [`plan_lanes`] for four pieces from the queue.
    ///
    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn plan4(&self, four: &[Piece; 4]) -> Plan4 {
        use std::arch::x86_64::*;
        let [p0, p1, p2, p3] = four;
        let of = |v: &[f64]| _mm256_setr_pd(v[p0.curve], v[p1.curve], v[p2.curve], v[p3.curve]);
        let lo = _mm256_setr_pd(p0.lo, p1.lo, p2.lo, p3.lo);
        let hi = _mm256_setr_pd(p0.hi, p1.hi, p2.hi, p3.hi);
        let tol = _mm256_setr_pd(p0.tol, p1.tol, p2.tol, p3.tol);
        let roots = [0, 1].map(|r| (of(&self.re[r]), of(&self.im[r])));
        // SAFETY: AVX2 (this function's precondition)
        unsafe { plan_lanes(lo, hi, tol, of(&self.lead), roots) }
    }
}

/// [`Planar::plan_ellipse`] for four pieces `[lo, hi]` of curves with two
/// roots, neither near the real axis: the order chosen for each, and where
/// that is past [`SPLIT_ABOVE`] where to split it and the left part's share
/// of `tol` ([`planar::split_at`]), across the lanes of one register: the
/// same operations in the same order, so the same bits (tested), with the
/// branches of `order_for` as selects.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn plan_lanes(
    lo: std::arch::x86_64::__m256d,
    hi: std::arch::x86_64::__m256d,
    tol: std::arch::x86_64::__m256d,
    lead: std::arch::x86_64::__m256d,
    roots: [(std::arch::x86_64::__m256d, std::arch::x86_64::__m256d); 2],
) -> Plan4 {
    use std::arch::x86_64::*;
    let set = _mm256_set1_pd;
    let h = _mm256_mul_pd(set(0.5), _mm256_sub_pd(hi, lo));
    let m = _mm256_mul_pd(set(0.5), _mm256_add_pd(hi, lo));
    let dist = |re: __m256d, im2: __m256d, at: __m256d| {
        let x = _mm256_sub_pd(re, at);
        _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(x, x), im2))
    };
    let inf = set(f64::INFINITY);
    let one = set(1.0);
    let (mut a, mut nearest) = (inf, m);
    let roots = roots.map(|(re, im)| (re, _mm256_mul_pd(im, im)));
    for (re, im2) in roots {
        let s = _mm256_div_pd(
            _mm256_add_pd(
                dist(re, im2, _mm256_sub_pd(m, h)),
                dist(re, im2, _mm256_add_pd(m, h)),
            ),
            _mm256_mul_pd(set(2.0), h),
        );
        let closer = _mm256_cmp_pd::<_CMP_LT_OQ>(s, a);
        a = _mm256_blendv_pd(a, s, closer);
        nearest = _mm256_blendv_pd(nearest, re, closer);
    }
    // the bound: lead · Π (|m − z| + h a)
    let mut bound = lead;
    for (re, im2) in roots {
        bound = _mm256_mul_pd(bound, _mm256_add_pd(dist(re, im2, m), _mm256_mul_pd(h, a)));
    }
    // order_for(a, bound, h, tol)
    let rho = _mm256_add_pd(a, _mm256_sqrt_pd(_mm256_sub_pd(_mm256_mul_pd(a, a), one)));
    let r2 = _mm256_mul_pd(rho, rho);
    let t = _mm256_div_pd(
        _mm256_mul_pd(_mm256_mul_pd(h, set(64.0 / 15.0)), bound),
        _mm256_mul_pd(_mm256_sub_pd(r2, one), tol),
    );
    let mut pow = [r2; 6];
    for i in 1..6 {
        pow[i] = _mm256_mul_pd(pow[i - 1], pow[i - 1]);
    }
    let top = _mm256_mul_pd(
        _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(pow[5], pow[3]), pow[2]), pow[1]),
        pow[0],
    );
    let (mut k, mut acc) = (_mm256_setzero_pd(), one);
    for bit in (0..6).rev() {
        let next = _mm256_mul_pd(acc, pow[bit]);
        let below = _mm256_cmp_pd::<_CMP_LT_OQ>(next, t);
        acc = _mm256_blendv_pd(acc, next, below);
        k = _mm256_add_pd(k, _mm256_and_pd(below, set((1 << bit) as f64)));
    }
    let mut n = _mm256_add_pd(k, set(2.0));
    // order_for's early answers, the last one first so that the
    // earlier ones take precedence
    let too_many = set((MAX_ORDER + 1) as f64);
    n = _mm256_blendv_pd(n, too_many, _mm256_cmp_pd::<_CMP_LT_OQ>(top, t));
    n = _mm256_blendv_pd(n, set(2.0), _mm256_cmp_pd::<_CMP_LE_OQ>(t, r2));
    // t not finite (NaN included): |t| < ∞ fails
    let abs_t = _mm256_andnot_pd(set(-0.0), t);
    n = _mm256_blendv_pd(n, too_many, _mm256_cmp_pd::<_CMP_NLT_UQ>(abs_t, inf));
    let bad = _mm256_or_pd(
        _mm256_or_pd(
            _mm256_cmp_pd::<_CMP_UNORD_Q>(a, a),
            _mm256_cmp_pd::<_CMP_LE_OQ>(a, one),
        ),
        _mm256_or_pd(
            _mm256_cmp_pd::<_CMP_UNORD_Q>(tol, tol),
            _mm256_cmp_pd::<_CMP_LE_OQ>(tol, _mm256_setzero_pd()),
        ),
    );
    n = _mm256_blendv_pd(n, too_many, bad);
    n = _mm256_blendv_pd(n, set(2.0), _mm256_cmp_pd::<_CMP_EQ_OQ>(a, inf));
    // planar::split_at: at the nearest root's real part where that is
    // well inside, else in half
    let len = _mm256_sub_pd(hi, lo);
    let margin = _mm256_mul_pd(set(0.05), len);
    let inside = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_GT_OQ>(nearest, _mm256_add_pd(lo, margin)),
        _mm256_cmp_pd::<_CMP_LT_OQ>(nearest, _mm256_sub_pd(hi, margin)),
    );
    let c = _mm256_blendv_pd(
        _mm256_mul_pd(set(0.5), _mm256_add_pd(lo, hi)),
        nearest,
        inside,
    );
    let tl = _mm256_div_pd(_mm256_mul_pd(tol, _mm256_sub_pd(c, lo)), len);
    let mut plan = Plan4 {
        n: [0; 4],
        c: [0.0; 4],
        tl: [0.0; 4],
    };
    // SAFETY: the arrays hold four values each
    unsafe {
        _mm_storeu_si128(plan.n.as_mut_ptr().cast(), _mm256_cvttpd_epi32(n));
        _mm256_storeu_pd(plan.c.as_mut_ptr(), c);
        _mm256_storeu_pd(plan.tl.as_mut_ptr(), tl);
    }
    plan
}

/// The `n`-point rule's sums `h (w₀ f(m) + Σ wᵢ (f(m − h xᵢ) + f(m +
/// h xᵢ)))` on four pieces, one a lane.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn rule4(coef: &[Vec<f64>; 6], rule: &Rule, n: usize, four: &[Planned; 4]) -> [f64; 4] {
    use std::arch::x86_64::*;
    let set = _mm256_set1_pd;
    let [p0, p1, p2, p3] = four;
    let of = |v: &[f64]| {
        let at = |p: &Planned| v[p.curve as usize];
        _mm256_setr_pd(at(p0), at(p1), at(p2), at(p3))
    };
    let (ax, ay, bx, by, cx, cy) = (
        of(&coef[0]),
        of(&coef[1]),
        of(&coef[2]),
        of(&coef[3]),
        of(&coef[4]),
        of(&coef[5]),
    );
    let m = _mm256_setr_pd(p0.m, p1.m, p2.m, p3.m);
    let h = _mm256_setr_pd(p0.h, p1.h, p2.h, p3.h);
    let (add, sub, mul, fma) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_fmadd_pd);
    // the velocity at m + h x as a quadratic in x: e(x²) + o x with
    // e = a h² x² + F(m), o = F'(m) h
    let h2 = mul(h, h);
    let (eax, eay) = (mul(ax, h2), mul(ay, h2));
    let (ox, oy) = (
        mul(fma(mul(set(2.0), ax), m, bx), h),
        mul(fma(mul(set(2.0), ay), m, by), h),
    );
    let (fx, fy) = (fma(fma(ax, m, bx), m, cx), fma(fma(ay, m, by), m, cy));
    let norm = |x: __m256d, y: __m256d| _mm256_sqrt_pd(fma(x, x, mul(y, y)));
    let mut acc = mul(set(rule.centre), norm(fx, fy));
    for (x, w) in rule.xs[..n / 2].iter().zip(&rule.ws) {
        let (x, x2) = (set(*x), set(x * x));
        let (ex, ey) = (fma(eax, x2, fx), fma(eay, x2, fy));
        let (dx, dy) = (mul(ox, x), mul(oy, x));
        let f = add(
            norm(add(ex, dx), add(ey, dy)),
            norm(sub(ex, dx), sub(ey, dy)),
        );
        acc = fma(set(*w), f, acc);
    }
    let mut sum = [0.0; 4];
    // SAFETY: `sum` holds four f64s
    unsafe { _mm256_storeu_pd(sum.as_mut_ptr(), mul(acc, h)) };
    sum
}

/// `p'(u) = 3a u² + 2b u + c` of the segment's power form `a u³ + b u² +
/// c u + d` ([`CubicSegment::power`]'s sums, without its zero terms).
#[inline(always)]
fn velocity(s: &CubicSegment) -> [DVec4; 3] {
    let a = s.p0 * 2.0 + s.p1 * -2.0 + s.d0 + s.d1;
    let b = s.p0 * -3.0 + s.p1 * 3.0 + s.d0 * -2.0 - s.d1;
    [3.0 * a, 2.0 * b, s.d0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arclen::planar::{Planar, Step};
    use glam::DVec2;
    use rand::{Rng, SeedableRng};

    /// The lanes plan each piece as `Planar::plan_ellipse` does, bit for
    /// bit: orders, split points and tolerance shares.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_plan_as_the_single_curve_planner() {
        use std::arch::x86_64::*;
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            eprintln!("no AVX2 and FMA on this CPU: nothing to compare");
            return;
        }
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut splits, mut rules, mut checked, mut differ) = (0, 0, 0, 0);
        while checked < 40_000 {
            // half the curves from random coefficients, half from roots
            // placed near the parameter range (their pieces split)
            let s = 10f64.powf(r.random_range(-2.0..3.0));
            let mut v = || DVec2::new(r.random_range(-s..s), r.random_range(-s..s));
            let (a, b, c) = (v(), v(), v());
            let p = if checked % 8 < 4 {
                Planar::new(a, b, c)
            } else {
                use num_complex::Complex64;
                let mut z = || {
                    let im = 10f64.powf(r.random_range(-2.9..-0.5));
                    Complex64::new(r.random_range(-0.2..1.2), im)
                };
                let (z1, z2, al) = (z(), z(), Complex64::new(a.x, a.y));
                let (be, ga) = (-al * (z1 + z2), al * z1 * z2);
                Planar::new(a, DVec2::new(be.re, be.im), DVec2::new(ga.re, ga.im))
            };
            if p.n_roots != 2 || p.roots.iter().any(|z| z.im.abs() <= NEAR_REAL) {
                continue;
            }
            let pieces: [(f64, f64, f64); 4] = std::array::from_fn(|_| {
                let (a, b) = (r.random_range(0.0..1.0), r.random_range(0.0..1.0));
                let tol = 10f64.powf(r.random_range(-12.0..-1.0));
                (
                    f64::min(a, b),
                    f64::max(a, b).max(f64::min(a, b) + 1e-6),
                    tol,
                )
            });
            let lane = |f: &dyn Fn(usize) -> f64| unsafe { _mm256_setr_pd(f(0), f(1), f(2), f(3)) };
            let roots = [0, 1].map(|k| (lane(&|_| p.roots[k].re), lane(&|_| p.roots[k].im)));
            // SAFETY: AVX2 and FMA were detected above
            let plan = unsafe {
                plan_lanes(
                    lane(&|k| pieces[k].0),
                    lane(&|k| pieces[k].1),
                    lane(&|k| pieces[k].2),
                    lane(&|_| p.lead),
                    roots,
                )
            };
            for (k, &(lo, hi, tol)) in pieces.iter().enumerate() {
                let want = p.plan_ellipse(lo, hi, tol, [false; 2]);
                let n = plan.n[k] as usize;
                let got = if n <= SPLIT_ABOVE {
                    rules += 1;
                    Step::Rule(n)
                } else {
                    splits += 1;
                    Step::Split(plan.c[k], plan.tl[k], n)
                };
                assert_eq!(got, want, "{p:?} on [{lo}, {hi}] to {tol:e}");
                // negative control: another tolerance, another plan
                differ += (p.plan_ellipse(lo, hi, 1e-3 * tol, [false; 2]) != got) as usize;
                checked += 1;
            }
        }
        assert!(
            splits > 4000 && rules > 4000,
            "{splits} splits, {rules} rules"
        );
        assert!(differ > 30_000, "{differ}");
    }

    /// The edges: non-finite and 3-D segments as `segment_length` gives
    /// them, a short `out` gets the segments that fit, nothing panics on
    /// empty input; and lengths depend on the curve (negative control).
    #[test]
    fn edges_as_segment_length() {
        let v = |x: f64, y: f64, z: f64| DVec4::new(x, y, z, 0.0);
        // the first and third control points shared; the second and the
        // last one's z vary
        let seg = |p1: DVec4, z3: f64| {
            CubicSegment::from_bezier(
                0.0,
                1.0,
                [v(0.0, 0.0, 0.0), p1, v(3.0, -1.0, 0.0), v(4.0, 0.5, z3)],
            )
        };
        let flat = seg(v(1.0, 2.0, 0.0), 0.0);
        let tall = seg(v(1.0, 2.0, 3.0), 1.0);
        let bad = seg(v(f64::NAN, 2.0, 0.0), 0.0);
        let segs = [flat, tall, bad, flat, tall];
        let mut out = [-1.0; 7];
        lengths(&segs, 1e-9, &mut out);
        for (s, o) in segs.iter().zip(&out) {
            let want = crate::arclen::segment_length(s, 0.0, 1.0, 1e-9);
            assert!(want.is_nan() == o.is_nan() && (want.is_nan() || (o - want).abs() <= 1e-9));
        }
        assert!(out[2].is_nan());
        assert_eq!(out[5..], [-1.0, -1.0], "a long out keeps its extra entries");
        assert!((out[0] - out[1]).abs() > 0.1, "{} {}", out[0], out[1]);
        let mut short = [0.0; 2];
        lengths(&segs, 1e-9, &mut short);
        assert_eq!(short, [out[0], out[1]]);
        lengths(&[], 1e-9, &mut short);
        lengths(&segs, 1e-9, &mut []);
        assert_eq!(short, [out[0], out[1]]);
    }
}
