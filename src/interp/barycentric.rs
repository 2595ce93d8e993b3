//! The global polynomial by the barycentric formula (second form):
//! `p(x) = Σ w_i y_i/(x − x_i) / Σ w_i/(x − x_i)`, `w_i = 1/Π_{j≠i}(x_i − x_j)`.
//!
//! O(n) per evaluation after O(n²) set-up, and numerically stable (Higham
//! 2004): the error is governed by the problem's conditioning, not the
//! Vandermonde matrix's.

use crate::autodiff::Jet;
use crate::keys::Key;
use crate::segment::Eval;
use glam::DVec4;

/// The barycentric form of the global polynomial.
#[derive(Debug, Clone, PartialEq)]
pub struct Barycentric {
    /// Key times.
    pub t: Vec<f64>,
    /// Key values.
    pub v: Vec<DVec4>,
    /// Barycentric weights, scaled by a common factor (which cancels) so they
    /// neither overflow nor underflow for many keys.
    pub w: Vec<f64>,
}

impl Barycentric {
    /// From validated keys (distinct times).
    pub fn new(keys: &[Key]) -> Self {
        let t: Vec<f64> = keys.iter().map(|k| k.t).collect();
        let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
        let c = if span > 0.0 { 4.0 / span } else { 1.0 };
        let w = (0..t.len())
            .map(|i| {
                let mut p = 1.0;
                for j in 0..t.len() {
                    if j != i {
                        p *= (t[i] - t[j]) * c;
                    }
                }
                1.0 / p
            })
            .collect();
        Self {
            t,
            v: keys.iter().map(|k| k.v).collect(),
            w,
        }
    }

    /// p, p', p'' at `x`, stably everywhere, at and near the keys included.
    ///
    /// With `x_j` the key nearest to `x` and `h = x − x_j`, the polynomial is
    /// written `p(x) = y_j + h g(x)`, where `g(x) = p[x, x_j]` is the degree
    /// n−1 polynomial through `(x_i, (y_i − y_j)/(x_i − x_j))`, i ≠ j, whose
    /// barycentric weights are `w_i (x_i − x_j)`. `x` is at least half a key
    /// spacing from every node of `g`, so `g` and its derivatives (by
    /// forward-mode differentiation of the barycentric formula) carry no
    /// cancellation, and `p' = g + h g'`, `p'' = 2g' + h g''`.
    pub fn eval(&self, x: f64) -> Eval {
        let n = self.t.len();
        if n == 1 {
            return Eval {
                value: self.v[0],
                ..Eval::default()
            };
        }
        let j = {
            let k = self.t.partition_point(|&ti| ti < x).min(n - 1);
            if k > 0 && (x - self.t[k - 1]).abs() <= (self.t[k] - x).abs() {
                k - 1
            } else {
                k
            }
        };
        let (tj, yj) = (self.t[j], self.v[j]);
        let h = x - tj;
        let xv = Jet::var(x);
        let mut den = Jet::constant(0.0);
        let mut num = [Jet::constant(0.0); 4];
        for i in (0..n).filter(|&i| i != j) {
            let d = self.t[i] - tj;
            let r = Jet::constant(self.w[i] * d) / (xv - Jet::constant(self.t[i]));
            let g = (self.v[i] - yj) / d;
            den = den + r;
            for (c, nc) in num.iter_mut().enumerate() {
                *nc = *nc + r * Jet::constant(g[c]);
            }
        }
        let g = num.map(|nc| nc / den);
        let gv = DVec4::new(g[0].v, g[1].v, g[2].v, g[3].v);
        let gd = DVec4::new(g[0].d, g[1].d, g[2].d, g[3].d);
        let gdd = DVec4::new(g[0].dd, g[1].dd, g[2].dd, g[3].dd);
        Eval {
            value: yj + gv * h,
            d1: gv + gd * h,
            d2: gd * 2.0 + gdd * h,
        }
    }
}
