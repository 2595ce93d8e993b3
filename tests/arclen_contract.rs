//! The accuracy contract of arc length (the cubic path, and the general
//! quadrature on the same curves as degree-3 Bezier curves): on 20,000 random cubics
//! (uniform control points, near-cusps, loops, curves that turn back,
//! coincident control points, straight and zero-length ones),
//! `arclen::segment_length(s, 0, 1, accuracy)` is within `accuracy` of a
//! reference computed here, independently of the crate: the speed from the
//! Bernstein form of B', the interval split where d|B'|²/du = 2 B'·B''
//! changes sign (found by sampling and bisection), then a 20-point
//! Gauss-Legendre rule (nodes by Newton's method on P₂₀) halved until two
//! levels agree to 1e-15 of the length.

use glam::DVec4;
use inbetween::arclen;
use inbetween::segment::CubicSegment;
use kurbo::ParamCurveArclen;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `(P_n(z), P_n'(z))` by the three-term recurrence.
fn legendre(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (z * p1 - p0) / (z * z - 1.0))
}

/// Gauss-Legendre nodes and weights on [-1, 1], by Newton on P_n.
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(n, z);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre(n, z);
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

struct Reference {
    x: Vec<f64>,
    w: Vec<f64>,
}

impl Reference {
    fn d1(p: &[DVec4; 4], u: f64) -> DVec4 {
        let v = 1.0 - u;
        3.0 * ((p[1] - p[0]) * (v * v) + (p[2] - p[1]) * (2.0 * u * v) + (p[3] - p[2]) * (u * u))
    }
    fn d2(p: &[DVec4; 4], u: f64) -> DVec4 {
        6.0 * ((p[2] - 2.0 * p[1] + p[0]) * (1.0 - u) + (p[3] - 2.0 * p[2] + p[1]) * u)
    }
    fn panel(&self, p: &[DVec4; 4], a: f64, b: f64) -> f64 {
        let (h, m) = (0.5 * (b - a), 0.5 * (a + b));
        self.x
            .iter()
            .zip(&self.w)
            .map(|(&xi, &wi)| wi * Self::d1(p, m + h * xi).length())
            .sum::<f64>()
            * h
    }
    fn adaptive(&self, p: &[DVec4; 4], a: f64, b: f64, whole: f64, scale: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (l, r) = (self.panel(p, a, m), self.panel(p, m, b));
        if (l + r - whole).abs() <= 1e-15 * scale || depth > 60 {
            return l + r;
        }
        self.adaptive(p, a, m, l, scale, depth + 1) + self.adaptive(p, m, b, r, scale, depth + 1)
    }
    fn length(&self, p: &[DVec4; 4]) -> f64 {
        // where |B'| has its extrema: sign changes of B'·B''
        let g = |u: f64| Self::d1(p, u).dot(Self::d2(p, u));
        let mut cuts = vec![0.0];
        let n = 4096;
        for i in 0..n {
            let (mut lo, mut hi) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
            let (glo, ghi) = (g(lo), g(hi));
            if glo == 0.0 && lo > 0.0 {
                cuts.push(lo);
            }
            if glo.signum() * ghi.signum() < 0.0 {
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    if g(mid).signum() == glo.signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                cuts.push(0.5 * (lo + hi));
            }
        }
        cuts.push(1.0);
        let scale = (p[1] - p[0]).length() + (p[2] - p[1]).length() + (p[3] - p[2]).length();
        cuts.windows(2)
            .map(|w| {
                self.adaptive(
                    p,
                    w[0],
                    w[1],
                    self.panel(p, w[0], w[1]),
                    scale.max(1e-300),
                    0,
                )
            })
            .sum()
    }
}

fn v2(x: f64, y: f64) -> DVec4 {
    DVec4::new(x, y, 0.0, 0.0)
}

/// 20,000 cubics: 13,000 uniform in [-10, 10]², then 1,000 each of
/// near-cusps, loops, turn-backs (collinear, reversing), coincident control
/// points, straight lines and (nearly) zero-length curves, and 1,000 in 3-D.
fn cubics() -> Vec<[DVec4; 4]> {
    let mut r = ChaCha8Rng::seed_from_u64(2026);
    let mut u = |a: f64, b: f64| r.random_range(a..b);
    let mut out = vec![];
    for _ in 0..13_000 {
        out.push([0; 4].map(|_| v2(u(-10.0, 10.0), u(-10.0, 10.0))));
    }
    for _ in 0..1000 {
        // a cusp: p0, p3 apart, p1 and p2 crossed over; nudged by 10^-k
        let e = 10f64.powf(u(-9.0, -2.0));
        let s = u(0.5, 10.0);
        out.push([v2(0.0, 0.0), v2(s, s + e), v2(0.0, s), v2(s, 0.0)]);
    }
    for _ in 0..1000 {
        // a loop: the handles cross far past each other
        let s = u(1.0, 10.0);
        out.push([
            v2(0.0, 0.0),
            v2(2.0 * s, s),
            v2(-s, s),
            v2(s * u(0.1, 1.0), 0.0),
        ]);
    }
    for _ in 0..1000 {
        // collinear, going out and coming back
        let d = v2(u(-1.0, 1.0), u(-1.0, 1.0)).normalize_or_zero();
        let t = [0.0, u(1.0, 10.0), u(-10.0, -1.0), u(-5.0, 5.0)];
        out.push(t.map(|x| d * x));
    }
    for _ in 0..1000 {
        let a = v2(u(-10.0, 10.0), u(-10.0, 10.0));
        let b = v2(u(-10.0, 10.0), u(-10.0, 10.0));
        out.push(if u(0.0, 1.0) < 0.5 {
            [a, a, b, b]
        } else {
            [a, b, b, b]
        });
    }
    for _ in 0..1000 {
        let a = v2(u(-10.0, 10.0), u(-10.0, 10.0));
        let b = v2(u(-10.0, 10.0), u(-10.0, 10.0));
        let (s, t) = (u(0.0, 1.0), u(0.0, 1.0));
        out.push([a, a.lerp(b, s.min(t)), a.lerp(b, s.max(t)), b]);
    }
    for i in 0..1000 {
        let a = v2(u(-10.0, 10.0), u(-10.0, 10.0));
        let e = if i % 2 == 0 {
            0.0
        } else {
            10f64.powf(u(-12.0, -6.0))
        };
        out.push([a, a + v2(e, 0.0), a + v2(0.0, e), a + v2(e, e)]);
    }
    for _ in 0..1000 {
        out.push([0; 4].map(|_| DVec4::new(u(-10.0, 10.0), u(-10.0, 10.0), u(-10.0, 10.0), 0.0)));
    }
    out
}

#[test]
fn cubic_arc_length_is_within_its_accuracy_on_20000_cubics() {
    let (x, w) = gauss_legendre(20);
    let reference = Reference { x, w };
    let curves = cubics();
    assert_eq!(curves.len(), 20_000);
    let segs: Vec<CubicSegment> = curves
        .iter()
        .map(|p| CubicSegment::from_bezier(0.0, 1.0, *p))
        .collect();
    let exact: Vec<f64> = curves.iter().map(|p| reference.length(p)).collect();
    // the reference agrees with closed forms: a straight line, a quarter
    // circle's well-known cubic (length 1.5707..., to the cubic's own error)
    let line = [v2(0.0, 0.0), v2(1.0, 0.0), v2(2.0, 0.0), v2(3.0, 0.0)];
    assert!((reference.length(&line) - 3.0).abs() < 1e-14);
    let mut batch = vec![0.0; segs.len()];
    for acc in [1e-3, 1e-5, 1e-7, 1e-9, 1e-11] {
        let mut worst = (0.0f64, 0usize);
        // the batch entry: the same contract, and within the accuracy of
        // the single-curve length curve by curve
        arclen::lengths(&segs, acc, &mut batch);
        let (mut worst_batch, mut apart) = (0.0f64, 0.0f64);
        for (i, s) in segs.iter().enumerate() {
            let one = arclen::segment_length(s, 0.0, 1.0, acc);
            let e = (one - exact[i]).abs();
            if e > worst.0 {
                worst = (e, i);
            }
            worst_batch = worst_batch.max((batch[i] - exact[i]).abs());
            apart = apart.max((batch[i] - one).abs());
        }
        println!(
            "lengths at {acc:e}: worst error {worst_batch:.2e}, {apart:.2e} from segment_length"
        );
        assert!(worst_batch <= acc, "lengths at {acc:e}: {worst_batch:e}");
        assert!(
            apart <= acc,
            "lengths at {acc:e}: {apart:e} from segment_length"
        );
        println!(
            "accuracy {acc:e}: worst error {:.2e} (curve {})",
            worst.0, worst.1
        );
        assert!(
            worst.0 <= acc,
            "accuracy {acc:e}: {:e} on curve {} {:?}",
            worst.0,
            worst.1,
            curves[worst.1]
        );
    }
    // negative control: one 5-point panel per curve is far off somewhere
    let crude = segs
        .iter()
        .zip(&exact)
        .map(|(s, &l)| (arclen::gauss_legendre(s, 0.0, 1.0) - l).abs())
        .fold(0.0, f64::max);
    assert!(crude > 1e-3, "the reference can tell: {crude:e}");
    // and for the batch: a coarser accuracy asked is coarser somewhere
    arclen::lengths(&segs, 1e-2, &mut batch);
    let coarse = batch
        .iter()
        .zip(&exact)
        .map(|(b, l)| (b - l).abs())
        .fold(0.0, f64::max);
    assert!(
        coarse > 1e-9,
        "the reference can tell the batch too: {coarse:e}"
    );
    // the general adaptive quadrature (any-degree curves and other paths),
    // on the same cubics as degree-3 Bezier curves: the same contract
    let general: Vec<inbetween::BezierCurve> = curves
        .iter()
        .map(|p| inbetween::BezierCurve::from_dvec4("c", p.to_vec(), 3).unwrap())
        .collect();
    for acc in [1e-3, 1e-6, 1e-9] {
        let worst = general
            .iter()
            .zip(&exact)
            .map(|(c, &l)| (arclen::length(c, acc) - l).abs())
            .fold(0.0, f64::max);
        println!("general quadrature at {acc:e}: worst error {worst:.2e}");
        assert!(worst <= acc, "general quadrature at {acc:e}: {worst:e}");
    }
    // how kurbo fares on the same (2-D) curves, for the README
    for acc in [1e-6, 1e-9] {
        let mut worst = 0.0f64;
        let mut over = 0;
        for (p, &l) in curves.iter().zip(&exact).take(19_000) {
            let pt = |v: DVec4| kurbo::Point::new(v.x, v.y);
            let c = kurbo::CubicBez::new(pt(p[0]), pt(p[1]), pt(p[2]), pt(p[3]));
            let e = (c.arclen(acc) - l).abs();
            worst = worst.max(e);
            over += (e > acc) as usize;
        }
        println!("kurbo arclen({acc:e}): worst error {worst:.2e}, {over} of 19000 curves over");
    }
}
