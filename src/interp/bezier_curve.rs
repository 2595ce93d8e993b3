//! Bezier curves of any degree over u in [0, 1]:
//! `p(u) = Σ C(n,i) (1−u)^{n−i} u^i x_i`, by Bernstein sums and by
//! de Casteljau, with derivatives `n Σ (x_{i+1} − x_i) B_{n−1,i}(u)`.

use crate::error::{Error, Result};
use crate::value::Value;
use glam::DVec4;

/// A Bezier curve of degree `points.len() − 1` (a single point is a degree-0
/// curve that stays put).
#[derive(Debug, Clone, PartialEq)]
pub struct BezierCurve {
    /// Name used in error messages.
    pub name: String,
    /// Control points `x_0 .. x_n`.
    pub points: Vec<DVec4>,
    /// Components per point (1 to 4).
    pub dim: usize,
}

impl BezierCurve {
    /// A curve from typed control points.
    ///
    /// Errors: [`Error::BadCurve`] for no points or a non-finite coordinate.
    pub fn new<V: Value>(name: &str, points: &[V]) -> Result<Self> {
        Self::from_dvec4(name, points.iter().map(|p| p.to_dvec4()).collect(), V::DIM)
    }

    /// A curve from untyped points of `dim` components (the rest must be zero).
    ///
    /// Errors: [`Error::BadCurve`] for no points, a dimension outside 1..=4, or
    /// a non-finite coordinate (naming the point).
    pub fn from_dvec4(name: &str, points: Vec<DVec4>, dim: usize) -> Result<Self> {
        let bad = |why: String| Error::BadCurve {
            name: name.to_owned(),
            why,
        };
        if points.is_empty() {
            return Err(bad("a Bezier curve needs at least one control point".into()));
        }
        if !(1..=4).contains(&dim) {
            return Err(bad(format!(
                "points have {dim} components; 1 to 4 are supported"
            )));
        }
        if let Some(i) = points.iter().position(|p| !p.is_finite()) {
            return Err(bad(format!("control point {i} is not finite")));
        }
        Ok(Self {
            name: name.to_owned(),
            points,
            dim,
        })
    }

    /// The degree n.
    pub fn degree(&self) -> usize {
        self.points.len() - 1
    }

    /// p(u) by the Bernstein sum. Binomials are formed in f64, exact up to
    /// degree 56; `u` outside [0, 1] continues the polynomial.
    pub fn eval_bernstein(&self, u: f64) -> DVec4 {
        bernstein_sum(&self.points, u)
    }

    /// p(u) by de Casteljau's repeated linear interpolation (O(n²), the
    /// stable way for u in [0, 1]).
    pub fn eval_de_casteljau(&self, u: f64) -> DVec4 {
        de_casteljau(&self.points, u)
    }

    /// The control points of the derivative curve (the hodograph), degree
    /// n − 1: `n (x_{i+1} − x_i)`. Degree 0 gives the single zero point.
    pub fn hodograph(&self) -> Vec<DVec4> {
        hodograph(&self.points)
    }

    /// p(u), p'(u), p''(u) (derivatives with respect to u) by de Casteljau
    /// on the curve and its hodographs.
    pub fn eval(&self, u: f64) -> [DVec4; 3] {
        let h1 = hodograph(&self.points);
        let h2 = hodograph(&h1);
        [
            de_casteljau(&self.points, u),
            de_casteljau(&h1, u),
            de_casteljau(&h2, u),
        ]
    }
}

/// `n (x_{i+1} − x_i)`; a single point gives `[0]`.
pub fn hodograph(x: &[DVec4]) -> Vec<DVec4> {
    if x.len() < 2 {
        return vec![DVec4::ZERO];
    }
    let n = (x.len() - 1) as f64;
    x.windows(2).map(|w| (w[1] - w[0]) * n).collect()
}

/// de Casteljau evaluation of the Bezier curve with control points `x`.
pub fn de_casteljau(x: &[DVec4], u: f64) -> DVec4 {
    let mut b = x.to_vec();
    for r in 1..b.len() {
        for i in 0..b.len() - r {
            b[i] = b[i] * (1.0 - u) + b[i + 1] * u;
        }
    }
    b.first().copied().unwrap_or(DVec4::ZERO)
}

/// Bernstein-sum evaluation of the Bezier curve with control points `x`.
pub fn bernstein_sum(x: &[DVec4], u: f64) -> DVec4 {
    let n = x.len().saturating_sub(1);
    let mut c = 1.0f64; // C(n, i)
    let mut s = DVec4::ZERO;
    for (i, &xi) in x.iter().enumerate() {
        s += xi * (c * (1.0 - u).powi((n - i) as i32) * u.powi(i as i32));
        c = c * (n - i) as f64 / (i + 1) as f64;
    }
    s
}
