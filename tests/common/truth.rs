//! The exact constant-speed reparameterisation of a track, for tests:
//! `S(t)` by adaptive Gauss-Kronrod (7/15 points) on `|p'(t)|` split at the
//! key times, its inverse by safeguarded Newton with bisection. It shares no
//! table, quadrature rule or inversion with the crate (only the track's own
//! derivative, which the interpolant tests check on their own). Lanes beside
//! a track the same, on `|q'|` of the offset curve by a central difference.

use glam::DVec4;
use inbetween::Track;
use inbetween::curve::Curve;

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
const WK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// A track's arc length and its exact inverse (or those of a lane beside
/// it: [`Truth::lane`]).
pub struct Truth<'a> {
    point: Box<dyn Fn(f64) -> DVec4 + 'a>,
    speed: Box<dyn Fn(f64) -> f64 + 'a>,
    knots: Vec<f64>,
    cum: Vec<f64>,
    tol: f64,
}

impl<'a> Truth<'a> {
    /// Lengths between the key times to about 1e-14 of the whole.
    pub fn new(track: &'a Track) -> Self {
        Self::of(
            track,
            Box::new(|t| track.value(t)),
            Box::new(|t| track.derivative(t).length()),
        )
    }

    /// The lane `d` to the left of `track`: `q = p + d n`, `n` the unit
    /// left normal about `axis` (`axis × p'` across it, normalised; +Z for a
    /// path in the x, y plane), its speed `|q'| = |p' + d n'|` with `n'`
    /// from `p'` and `p''` of the track's own segments (nothing of the
    /// crate's lane code).
    pub fn lane(track: &'a Track, d: f64, axis: glam::DVec3) -> Self {
        Self::narrowed(track, d, axis, None)
    }

    /// [`Truth::lane`] narrowed by the crowd's `λ(t)` (the lane `p + d λ
    /// n`, `q' = p' + d λ n' + d λ' n`; `λ` linear between the grid times of
    /// `nodes`, as the crowd defines its lanes).
    pub fn narrowed(
        track: &'a Track,
        d: f64,
        axis: glam::DVec3,
        nodes: Option<&'a inbetween::crowd::lane::LaneNodes>,
    ) -> Self {
        let lam = move |t: f64| match nodes {
            Some(n) if d != 0.0 => (n.scale_at(d, t), n.scale_rate(d, t)),
            _ => (1.0, 0.0),
        };
        let across = move |v: DVec4| {
            let v = v.truncate();
            v - axis * v.dot(axis)
        };
        let q = move |t: f64| {
            let n = axis.cross(across(track.derivative(t))).normalize_or_zero();
            track.value(t) + (n * (d * lam(t).0)).extend(0.0)
        };
        let speed = move |t: f64| {
            let segs = track.segments();
            let i = segs.partition_point(|s| s.t0 <= t).clamp(1, segs.len()) - 1;
            let e = segs[i].eval(t);
            let (h, dh) = (across(e.d1), across(e.d2));
            let l = h.length();
            if l == 0.0 {
                return e.d1.length();
            }
            // d/dt of axis × h/|h|
            let n = axis.cross(h / l);
            let dn = axis.cross(dh / l - h * (h.dot(dh) / (l * l * l)));
            let (lm, dlm) = lam(t);
            (e.d1.truncate() + dn * (d * lm) + n * (d * dlm)).length()
        };
        let mut t = Self::of(track, Box::new(q), Box::new(speed));
        if let Some(n) = nodes {
            // (λ bends at the grid times: the quadrature splits there too)
            t.split_at(&n.t);
        }
        t
    }

    fn of(
        track: &Track,
        point: Box<dyn Fn(f64) -> DVec4 + 'a>,
        speed: Box<dyn Fn(f64) -> f64 + 'a>,
    ) -> Self {
        let knots: Vec<f64> = track.keys().iter().map(|k| k.t).collect();
        let rough: f64 = knots
            .windows(2)
            .map(|w| gk15(&*speed, w[0], w[1]).0)
            .sum::<f64>();
        let span = knots[knots.len() - 1] - knots[0];
        // per unit of parameter: 1e-15 of the length over the whole track
        let tol = 1e-15 * rough.max(1e-300) / span.max(1e-300);
        let mut cum = vec![0.0];
        for w in knots.windows(2) {
            let last = *cum.last().unwrap();
            cum.push(last + adaptive(&*speed, w[0], w[1], tol, 0));
        }
        Self {
            point,
            speed,
            knots,
            cum,
            tol,
        }
    }

    /// Splits the quadrature at the parameters `at` as well.
    fn split_at(&mut self, at: &[f64]) {
        let (a, b) = (self.knots[0], self.knots[self.knots.len() - 1]);
        let mut knots = self.knots.clone();
        knots.extend(at.iter().copied().filter(|&x| x > a && x < b));
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        let mut cum = vec![0.0];
        for w in knots.windows(2) {
            let last = *cum.last().unwrap();
            cum.push(last + adaptive(&*self.speed, w[0], w[1], self.tol, 0));
        }
        self.knots = knots;
        self.cum = cum;
    }

    /// The length `L`.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap()
    }

    /// `S(t)`.
    pub fn s_of_t(&self, t: f64) -> f64 {
        let i = self
            .knots
            .partition_point(|&k| k <= t)
            .clamp(1, self.knots.len() - 1)
            - 1;
        self.cum[i]
            + adaptive(
                &*self.speed,
                self.knots[i],
                t.min(self.knots[i + 1]),
                self.tol,
                0,
            )
    }

    /// The parameter where `S = s · L` (`s` in [0, 1]), to f64 rounding.
    pub fn t_of_s(&self, s: f64) -> f64 {
        let goal = s.clamp(0.0, 1.0) * self.length();
        let n = self.knots.len();
        if self.length() <= 0.0 {
            return self.knots[0];
        }
        let i = (self.cum.partition_point(|&c| c <= goal).max(1) - 1).min(n - 2);
        let (a, b) = (self.knots[i], self.knots[i + 1]);
        let local = goal - self.cum[i];
        let span = self.cum[i + 1] - self.cum[i];
        if span <= 0.0 {
            return a;
        }
        let (mut lo, mut hi) = (a, b);
        let mut t = a + (b - a) * local / span;
        for _ in 0..200 {
            let f = adaptive(&*self.speed, a, t, self.tol, 0) - local;
            if f.abs() <= 1e-15 * self.length() {
                break;
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let v = (self.speed)(t);
            let next = t - f / v;
            t = if v > 0.0 && next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= 1e-16 * (a.abs() + b.abs()) {
                break;
            }
        }
        t
    }

    /// The point of the constant-speed walk at normalised distance `s`.
    pub fn point(&self, s: f64) -> DVec4 {
        (self.point)(self.t_of_s(s))
    }
}

/// (Kronrod 15-point estimate, |Kronrod − Gauss 7-point|) on [a, b].
fn gk15(speed: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let (h, m) = (0.5 * (b - a), 0.5 * (a + b));
    let f = |x: f64| speed(m + h * x);
    let c = f(0.0);
    let (mut k, mut g) = (WK[7] * c, WG[3] * c);
    for j in 0..7 {
        let s = f(XK[j]) + f(-XK[j]);
        k += WK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// `∫_a^b speed`: panels halved until Kronrod and Gauss agree to `density`
/// per unit of parameter (or to f64 rounding of the panel).
fn adaptive(speed: &dyn Fn(f64) -> f64, a: f64, b: f64, density: f64, depth: u32) -> f64 {
    if b <= a {
        return 0.0;
    }
    let (k, err) = gk15(speed, a, b);
    let m = 0.5 * (a + b);
    if err <= density * (b - a) || err <= 1e-15 * k.abs() || depth >= 40 || m <= a || m >= b {
        return k;
    }
    adaptive(speed, a, m, density, depth + 1) + adaptive(speed, m, b, density, depth + 1)
}
