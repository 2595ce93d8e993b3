//! Cubic segments, the one canonical form every piecewise interpolant compiles to.
//!
//! A segment spans `[t0, t0 + dt]` with local parameter `u = (t - t0) / dt`.
//! It is stored in Hermite form with tangents already scaled by `dt`
//! (value per unit of `u`):
//!
//! `p(u) = h00(u) p0 + h10(u) d0 + h01(u) p1 + h11(u) d1`, with
//! `d0 = dt * m_i⁺` and `d1 = dt * m_{i+1}⁻`.
//!
//! [`CubicSegment::bezier`] gives the same curve as Bezier control points
//! (`x1 = p0 + d0/3`, `x2 = p1 - d1/3`) and [`CubicSegment::power`] as the
//! power-basis coefficients `a u³ + b u² + c u + d` that the lecture's
//! `T^T M B` yields.

use glam::DVec4;

/// The lecture's Hermite basis matrix M (rows multiply `(u³ u² u 1)`),
/// applied to `B = (p(0), p(1), p'(0), p'(1))`.
pub const HERMITE_M: [[f64; 4]; 4] = [
    [2.0, -2.0, 1.0, 1.0],
    [-3.0, 3.0, -2.0, -1.0],
    [0.0, 0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0, 0.0],
];

/// The lecture's Bezier basis matrix, applied to `B = (x0, x1, x2, x3)`.
pub const BEZIER_M: [[f64; 4]; 4] = [
    [-1.0, 3.0, -3.0, 1.0],
    [3.0, -6.0, 3.0, 0.0],
    [-3.0, 3.0, 0.0, 0.0],
    [1.0, 0.0, 0.0, 0.0],
];

/// `M · B` for a 4x4 basis matrix and four control values: the power-basis
/// coefficients, highest power first.
pub fn basis_times(m: &[[f64; 4]; 4], b: [DVec4; 4]) -> [DVec4; 4] {
    let mut out = [DVec4::ZERO; 4];
    for (row, o) in m.iter().zip(out.iter_mut()) {
        *o = b[0] * row[0] + b[1] * row[1] + b[2] * row[2] + b[3] * row[3];
    }
    out
}

/// Position and its first two time derivatives at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Eval {
    /// p(t).
    pub value: DVec4,
    /// dp/dt.
    pub d1: DVec4,
    /// d²p/dt².
    pub d2: DVec4,
}

/// How slow a speed minimum inside a segment must be, as a fraction of the
/// faster of the segment's end speeds, to split the segment there
/// ([`CubicSegment::slow_points`]).
pub const SLOW_FRACTION: f64 = 0.25;

/// One cubic segment of a track, in Hermite form (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicSegment {
    /// Start time.
    pub t0: f64,
    /// Duration, > 0.
    pub dt: f64,
    /// Value at u = 0.
    pub p0: DVec4,
    /// Value at u = 1.
    pub p1: DVec4,
    /// Tangent at u = 0, per unit of u (`dt * m⁺`).
    pub d0: DVec4,
    /// Tangent at u = 1, per unit of u (`dt * m⁻`).
    pub d1: DVec4,
}

impl CubicSegment {
    /// A Hermite segment from key values and tangents in value per unit time.
    pub fn hermite(t0: f64, t1: f64, p0: DVec4, m_out: DVec4, p1: DVec4, m_in: DVec4) -> Self {
        let dt = t1 - t0;
        Self {
            t0,
            dt,
            p0,
            p1,
            d0: m_out * dt,
            d1: m_in * dt,
        }
    }

    /// A Bezier segment from its four control points (the lecture's
    /// equivalence: `m⁺ = 3(x1 − x0)/dt`, `m⁻ = 3(x3 − x2)/dt`).
    pub fn from_bezier(t0: f64, t1: f64, x: [DVec4; 4]) -> Self {
        Self {
            t0,
            dt: t1 - t0,
            p0: x[0],
            p1: x[3],
            d0: (x[1] - x[0]) * 3.0,
            d1: (x[3] - x[2]) * 3.0,
        }
    }

    /// End time `t0 + dt`.
    pub fn t1(&self) -> f64 {
        self.t0 + self.dt
    }

    /// The Bezier control points `x0..x3` of the same curve.
    pub fn bezier(&self) -> [DVec4; 4] {
        [
            self.p0,
            self.p0 + self.d0 / 3.0,
            self.p1 - self.d1 / 3.0,
            self.p1,
        ]
    }

    /// Power-basis coefficients `[a, b, c, d]` (highest power first) of
    /// `p(u) = a u³ + b u² + c u + d`: the lecture's `M B`.
    pub fn power(&self) -> [DVec4; 4] {
        basis_times(&HERMITE_M, [self.p0, self.p1, self.d0, self.d1])
    }

    /// Value and u-derivatives at local parameter `u` (not clamped: outside
    /// [0, 1] the cubic is continued).
    pub fn eval_u(&self, u: f64) -> [DVec4; 3] {
        let u2 = u * u;
        let u3 = u2 * u;
        let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
        let h10 = u3 - 2.0 * u2 + u;
        let h01 = -2.0 * u3 + 3.0 * u2;
        let h11 = u3 - u2;
        let p = self.p0 * h00 + self.d0 * h10 + self.p1 * h01 + self.d1 * h11;
        let dh00 = 6.0 * u2 - 6.0 * u;
        let dh10 = 3.0 * u2 - 4.0 * u + 1.0;
        let dh11 = 3.0 * u2 - 2.0 * u;
        let dp = (self.p0 - self.p1) * dh00 + self.d0 * dh10 + self.d1 * dh11;
        let ddh00 = 12.0 * u - 6.0;
        let ddh10 = 6.0 * u - 4.0;
        let ddh11 = 6.0 * u - 2.0;
        let ddp = (self.p0 - self.p1) * ddh00 + self.d0 * ddh10 + self.d1 * ddh11;
        [p, dp, ddp]
    }

    /// Value and time derivatives at time `t` (the cubic is continued outside
    /// the segment's span).
    pub fn eval(&self, t: f64) -> Eval {
        let u = (t - self.t0) / self.dt;
        let [p, dp, ddp] = self.eval_u(u);
        Eval {
            value: p,
            d1: dp / self.dt,
            d2: ddp / (self.dt * self.dt),
        }
    }

    /// dp/dt at time `t` alone (cheaper than [`Self::eval`]).
    #[inline]
    pub fn velocity(&self, t: f64) -> DVec4 {
        let u = (t - self.t0) / self.dt;
        let dh00 = 6.0 * u * u - 6.0 * u;
        let dh10 = (3.0 * u - 4.0) * u + 1.0;
        let dh11 = (3.0 * u - 2.0) * u;
        ((self.p0 - self.p1) * dh00 + self.d0 * dh10 + self.d1 * dh11) / self.dt
    }

    /// Value at `u` through the power basis (Horner); equal to [`Self::eval_u`]
    /// up to rounding.
    pub fn eval_power(&self, u: f64) -> DVec4 {
        let [a, b, c, d] = self.power();
        ((a * u + b) * u + c) * u + d
    }

    /// The local parameters `u` in (0.001, 0.999) where the speed `|p'(u)|`
    /// has a deep minimum: a local minimum at most [`SLOW_FRACTION`] of the
    /// larger of the speeds at the segment's ends (a near-cusp, or a path
    /// that slows nearly to a stop inside the segment), increasing, at most
    /// two. There `|p'|` has the shape of a V rounded off at the bottom,
    /// which neither a quadrature panel nor an interpolation of the arc
    /// from the ends' speeds follows: the arc-length pieces (f64 tables and
    /// inversions, and the f32 and GPU ones through
    /// [`crate::packed::layout::PackedSegment::slow`]) split there. None
    /// for a segment with a non-finite coefficient.
    pub fn slow_points(&self) -> ([f64; 2], usize) {
        let [a, b, c, _] = self.power();
        // p'(u) = A u² + B u + C
        let (sa, sb, sc) = (3.0 * a, 2.0 * b, c);
        // d/du |p'|² / 2 = 2(A·A) u³ + 3(A·B) u² + (B·B + 2 A·C) u + B·C
        let coef = [
            sb.dot(sc),
            sb.dot(sb) + 2.0 * sa.dot(sc),
            3.0 * sa.dot(sb),
            2.0 * sa.dot(sa),
        ];
        let speed = |u: f64| ((sa * u + sb) * u + sc).length();
        let ends = speed(0.0).max(speed(1.0));
        let (roots, n) = crate::roots::roots_in_unit(coef);
        let mut out = [0.0; 2];
        let mut m = 0;
        for &u in &roots[..n] {
            // a minimum: |p'|² turns from falling to rising
            let curv = (3.0 * coef[3] * u + 2.0 * coef[2]) * u + coef[1];
            if u > 1e-3 && u < 1.0 - 1e-3 && curv > 0.0 && speed(u) <= SLOW_FRACTION * ends && m < 2
            {
                out[m] = u;
                m += 1;
            }
        }
        (out, m)
    }

    /// The largest absolute coordinate among the control points: what f32
    /// rounding of this segment scales with.
    pub fn extent(&self) -> f64 {
        self.bezier()
            .iter()
            .map(|x| x.abs().max_element())
            .fold(0.0, f64::max)
    }
}
