//! Real roots of low-degree polynomials in f64, the floor under segments
//! and arc length: no allocation, no tables.

/// Real roots of `a x² + b x + c` (none when the polynomial vanishes or is
/// a non-zero constant), with their count; no allocation. The coefficients
/// are scaled to the largest first; below 1e-12 of it `a` counts as zero.
pub(crate) fn quadratic_roots(a: f64, b: f64, c: f64) -> ([f64; 2], usize) {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return ([0.0; 2], 0);
    }
    let (a, b, c) = (a / scale, b / scale, c / scale);
    if a.abs() < 1e-12 {
        return if b != 0.0 {
            ([-c / b, 0.0], 1)
        } else {
            ([0.0; 2], 0)
        };
    }
    let d = b * b - 4.0 * a * c;
    if d < 0.0 {
        return ([0.0; 2], 0);
    }
    // the stable form: no cancellation in either root
    let q = -0.5 * (b + b.signum() * d.sqrt());
    if q != 0.0 {
        ([q / a, c / q], 2)
    } else {
        ([q / a, 0.0], 1)
    }
}

/// Real roots of `c3 x³ + c2 x² + c1 x + c0` in the open interval (0, 1),
/// increasing, at most three: the cubic's monotone stretches (split at the
/// roots of its derivative) each searched by safeguarded Newton steps.
pub(crate) fn roots_in_unit(c: [f64; 4]) -> ([f64; 3], usize) {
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
    let (mut d, nd) = quadratic_roots(3.0 * c3, 2.0 * c2, c1);
    if nd == 2 && d[1] < d[0] {
        d.swap(0, 1);
    }
    for &x in &d[..nd] {
        if x > 0.0 && x < 1.0 && x != cuts[m - 1] {
            cuts[m] = x;
            m += 1;
        }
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
            let prev = x;
            x = if d != 0.0 && next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            // converged: the step (or the bracket) is down to rounding
            let eps = 4.0 * f64::EPSILON * x.abs().max(1e-300);
            if (x - prev).abs() <= eps || hi - lo <= eps {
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
