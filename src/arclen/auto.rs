//! Table sizes chosen per path: the fewest intervals (a power of two) whose
//! table puts the constant-speed point within a stated error, measured on
//! the path itself.

use super::*;

/// How many intervals each path's arc-length table gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TableSize {
    /// The same count on every path (at least 1).
    Fixed(usize),
    /// Each path's own count, chosen by [`auto_intervals`].
    Auto(AutoTable),
}

impl Default for TableSize {
    /// [`TableSize::Fixed`] of 256, the crowds' default.
    fn default() -> Self {
        TableSize::Fixed(256)
    }
}

/// The rule of [`auto_intervals`]: the error to reach and the bounds on
/// the count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoTable {
    /// The position error to reach, as a fraction of the path's length
    /// (default `1e-6`).
    pub tolerance: f64,
    /// The fewest intervals (default 8; at least 1).
    pub min: usize,
    /// The most intervals (default 4096): a path that needs more gets
    /// these, and [`AutoChoice::capped`] says so.
    pub cap: usize,
}

impl Default for AutoTable {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            min: 8,
            cap: 4096,
        }
    }
}

/// What [`auto_intervals`] chose for one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoChoice {
    /// Table intervals.
    pub intervals: usize,
    /// The largest position error measured at the check points with that
    /// table, as a fraction of the path's length (0 for a path of no
    /// length).
    pub error: f64,
    /// The cap was reached before the error was.
    pub capped: bool,
}

/// Check points per piece of a table interval (fractions of its parameter
/// range), and how far below the tolerance the measured error must stay:
/// the error between check points can exceed theirs.
const CHECKS: [f64; 3] = [0.25, 0.5, 0.75];
const MARGIN: f64 = 0.5;

/// The fewest table intervals, doubling from `rule.min` (a power of two
/// times it) up to `rule.cap`, with which inverting the path's table by
/// `newton` Newton steps ([`ArcTable::gauss`] and
/// [`ArcTable::t_of_s_gauss`]: the rule of the f32 and GPU tables and
/// samplers, in f64) lands within `MARGIN · tolerance · L` of the exact
/// constant-speed point at every check point: three per piece of each
/// interval (the pieces between the path's keys and slow points), at a
/// quarter, half and three quarters of its parameter range. The exact
/// point there is the check point itself, its distance by adaptive
/// quadrature to `10⁻¹³ L` ([`length_between`]); the error is the
/// distance between the two points.
///
/// What it promises: on the check points, the error stays within half the
/// tolerance; between them the error of the inverse varies smoothly, and
/// the tests hold every engine to the full tolerance on dense τ grids
/// (the f32 engines to it plus their rounding, under 1e-6 of L more). It
/// costs about ten quadratures per interval of each candidate: about 2 ms
/// a path on one core for random paths that settle on 8 to 1024.
///
/// Edges: a path of no length (one key, a step track, all keys equal)
/// gets `rule.min`; `tolerance` must be positive and finite and
/// `1 ≤ min ≤ cap` (else [`crate::Error::Usage`]).
pub fn auto_intervals(
    path: &impl Path,
    newton: usize,
    rule: AutoTable,
) -> crate::Result<AutoChoice> {
    if !(rule.tolerance.is_finite() && rule.tolerance > 0.0) {
        return Err(crate::Error::Usage(format!(
            "auto table tolerance {}: expected a finite number > 0",
            rule.tolerance
        )));
    }
    if rule.min == 0 || rule.min > rule.cap {
        return Err(crate::Error::Usage(format!(
            "auto table bounds {} to {}: expected 1 <= min <= cap",
            rule.min, rule.cap
        )));
    }
    let mut k = rule.min;
    loop {
        let error = inversion_error(path, k, newton);
        if error <= MARGIN * rule.tolerance {
            return Ok(AutoChoice {
                intervals: k,
                error,
                capped: false,
            });
        }
        if k >= rule.cap {
            return Ok(AutoChoice {
                intervals: k,
                error,
                capped: true,
            });
        }
        k = (2 * k).min(rule.cap);
    }
}

/// The largest error (of L) at the check points of [`auto_intervals`]
/// with a table of `k` intervals and `newton` steps.
fn inversion_error(path: &impl Path, k: usize, newton: usize) -> f64 {
    let table = ArcTable::gauss(path, k);
    let exact = ArcTable::arcs(path, k);
    let length = exact.length();
    if length.is_nan() || length <= 0.0 || length.is_infinite() {
        return 0.0;
    }
    let acc = 1e-13 * length;
    let mut worst = 0.0f64;
    for i in 0..k {
        let (start, end) = (exact.t[i], exact.t[i + 1]);
        let mut cuts = vec![start];
        cuts.extend(path.knots_within(start, end));
        cuts.push(end);
        for w in cuts.windows(2) {
            for f in CHECKS {
                let tc = w[0] + f * (w[1] - w[0]);
                let s = (exact.s_len[i] + length_between(path, start, tc, acc)) / length;
                let t = table.t_of_s_gauss(path, s, newton);
                let e = (path.point(t) - path.point(tc)).length() / length;
                worst = worst.max(if e.is_nan() { f64::INFINITY } else { e });
            }
        }
    }
    worst
}
