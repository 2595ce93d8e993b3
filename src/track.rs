//! Tracks: validated keys, an interpolant, an extrapolation mode.

use crate::error::{At, Error, Result};
use crate::interp::{
    Interpolation, barycentric::Barycentric, bezier, cardinal, catmull_rom, hermite,
    kochanek_bartels, lagrange::Lagrange, linear, polynomial::Polynomial, step,
};
use crate::keys::Key;
use crate::segment::{CubicSegment, Eval};
use crate::value::Value;
use glam::DVec4;

/// What a track does outside `[t_0, t_n]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Extrapolation {
    /// Hold the end value (the default); derivatives are zero outside.
    #[default]
    Clamp,
    /// Continue along the end tangent (zero for step).
    Linear,
    /// Repeat the keyed range: time wraps modulo `t_n − t_0`.
    Cycle,
    /// Play the keyed range forwards, then backwards, and so on.
    PingPong,
}

impl Extrapolation {
    /// The name used in files (`clamp`, `linear`, `cycle`, `ping-pong`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Clamp => "clamp",
            Self::Linear => "linear",
            Self::Cycle => "cycle",
            Self::PingPong => "ping-pong",
        }
    }
}

/// A compiled track's curve over `[t_0, t_n]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Curve {
    /// One cubic per key pair (none for a single key).
    Segments(Vec<CubicSegment>),
    /// The Vandermonde polynomial.
    Polynomial(Polynomial),
    /// The Lagrange form.
    Lagrange(Lagrange),
    /// The barycentric form.
    Barycentric(Barycentric),
}

/// A keyframed channel: strictly increasing key times, values of 1 to 4
/// components, an interpolant and an extrapolation mode, compiled once.
///
/// A single key is valid for every interpolant: the track is constant.
///
/// ```
/// use inbetween::{Extrapolation, Interpolation, Key, Track};
/// let keys = vec![Key::new(0.0, 0.0), Key::new(1.0, 2.0).with_tcb(0.5, 0.0, 0.0), Key::new(3.0, 1.0)];
/// let t = Track::new("height", keys, Interpolation::KochanekBartels)?
///     .with_extrapolation(Extrapolation::Cycle);
/// assert_eq!(t.eval(1.0).x, 2.0);             // through its keys
/// assert_eq!(t.eval(4.0), t.eval(1.0));       // cycle: period 3
/// let e = t.eval_full(0.5);                   // value, d/dt, d²/dt²
/// assert!(e.d1.x > 0.0);
/// // bad keys are an error that names the channel and the key
/// let bad = Track::new("h", vec![Key::new(1.0, 0.0), Key::new(0.0, 1.0)], Interpolation::Linear);
/// assert!(bad.unwrap_err().to_string().contains("channel 'h', key 1"));
/// # Ok::<(), inbetween::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    name: String,
    dim: usize,
    keys: Vec<Key>,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
    curve: Curve,
}

fn check_finite(at: impl Fn() -> At, what: &'static str, v: DVec4) -> Result<()> {
    match v.to_array().into_iter().find(|x| !x.is_finite()) {
        Some(value) => Err(Error::NonFinite {
            at: at(),
            what,
            value,
        }),
        None => Ok(()),
    }
}

fn check_dim(at: impl Fn() -> At, what: &'static str, expected: usize, got: usize) -> Result<()> {
    if got != expected {
        return Err(Error::DimensionMismatch {
            at: at(),
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// Checks keys for a track named `name`: at least one key; finite times,
/// values, tangents/handles and TCB parameters; strictly increasing times;
/// one dimension (1 to 4) throughout. Returns the dimension.
pub fn validate(name: &str, keys: &[Key], interpolation: Interpolation) -> Result<usize> {
    let first = keys.first().ok_or(Error::TooFewKeys {
        at: At::channel(name),
        interpolation: interpolation.name(),
        needed: 1,
        got: 0,
    })?;
    let dim = first.dim;
    if !(1..=4).contains(&dim) {
        return Err(Error::BadDimension {
            at: At::key(name, 0),
            got: dim,
        });
    }
    if let Interpolation::Cardinal { tension } = interpolation
        && !tension.is_finite()
    {
        return Err(Error::NonFinite {
            at: At::channel(name),
            what: "cardinal tension",
            value: tension,
        });
    }
    for (i, k) in keys.iter().enumerate() {
        let at = || At::key(name, i);
        if !k.t.is_finite() {
            return Err(Error::NonFinite {
                at: at(),
                what: "time",
                value: k.t,
            });
        }
        if i > 0 {
            let prev = keys[i - 1].t;
            if k.t < prev {
                return Err(Error::UnsortedTimes {
                    at: at(),
                    t: k.t,
                    prev,
                });
            }
            if k.t == prev {
                return Err(Error::RepeatedTime { at: at(), t: k.t });
            }
        }
        check_dim(at, "value", dim, k.dim)?;
        check_finite(at, "value", k.v)?;
        for (side, what, dim_what) in [
            (k.tin, "in tangent/handle", "in tangent/handle"),
            (k.tout, "out tangent/handle", "out tangent/handle"),
        ] {
            if let Some((v, d)) = side {
                check_dim(at, dim_what, dim, d)?;
                check_finite(at, what, v)?;
            }
        }
        for (what, value) in [
            ("tension", k.tcb.tension),
            ("continuity", k.tcb.continuity),
            ("bias", k.tcb.bias),
        ] {
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    at: at(),
                    what,
                    value,
                });
            }
        }
    }
    Ok(dim)
}

impl Track {
    /// Validates `keys` (see [`validate`]) and compiles them.
    ///
    /// Errors: every validation error, [`Error::MissingTangent`] /
    /// [`Error::MissingHandle`] for Hermite / Bezier keys without what a
    /// segment needs, [`Error::SingularSystem`] for a Vandermonde system that
    /// breaks down, [`Error::HostMemory`] where the segments do not fit in
    /// memory.
    pub fn new(name: &str, keys: Vec<Key>, interpolation: Interpolation) -> Result<Self> {
        let dim = validate(name, &keys, interpolation)?;
        // room for what the interpolants build (segments and per-key
        // tangents), or Error::HostMemory: not an abort
        let per_key = std::mem::size_of::<CubicSegment>() + 2 * std::mem::size_of::<DVec4>();
        let mut probe: Vec<u8> = Vec::new();
        crate::error::try_reserve(&mut probe, keys.len().saturating_mul(per_key), "segments")?;
        drop(probe);
        let curve = match interpolation {
            Interpolation::Step => Curve::Segments(step::segments(&keys)),
            Interpolation::Linear => Curve::Segments(linear::segments(&keys)),
            Interpolation::Hermite => Curve::Segments(hermite::segments(name, &keys)?),
            Interpolation::CatmullRom => Curve::Segments(catmull_rom::segments(&keys)),
            Interpolation::Cardinal { tension } => {
                Curve::Segments(cardinal::segments(&keys, tension))
            }
            Interpolation::KochanekBartels => Curve::Segments(kochanek_bartels::segments(&keys)),
            Interpolation::Bezier => Curve::Segments(bezier::segments(name, &keys)?),
            Interpolation::Polynomial => Curve::Polynomial(Polynomial::new(name, &keys)?),
            Interpolation::Lagrange => Curve::Lagrange(Lagrange::new(&keys)),
            Interpolation::Barycentric => Curve::Barycentric(Barycentric::new(&keys)),
        };
        let track = Self {
            name: name.to_owned(),
            dim,
            keys,
            interpolation,
            extrapolation: Extrapolation::Clamp,
            curve,
        };
        track.check_overflow()?;
        Ok(track)
    }

    /// A track from `(time, value)` pairs of a typed value.
    pub fn from_pairs<V: Value>(
        name: &str,
        pairs: &[(f64, V)],
        interpolation: Interpolation,
    ) -> Result<Self> {
        Self::new(
            name,
            pairs.iter().map(|&(t, v)| Key::new(t, v)).collect(),
            interpolation,
        )
    }

    /// Sets the extrapolation mode (builder style).
    pub fn with_extrapolation(mut self, e: Extrapolation) -> Self {
        self.extrapolation = e;
        self
    }

    /// Sets the extrapolation mode.
    pub fn set_extrapolation(&mut self, e: Extrapolation) {
        self.extrapolation = e;
    }

    fn check_overflow(&self) -> Result<()> {
        if let Curve::Segments(segs) = &self.curve {
            // segment i leaves key i (d0, its out tangent) and arrives at
            // key i + 1 (d1, that key's in tangent)
            for (i, s) in segs.iter().enumerate() {
                check_finite(|| At::key(&self.name, i), "out tangent", s.d0)?;
                check_finite(|| At::key(&self.name, i + 1), "in tangent", s.d1)?;
            }
        }
        Ok(())
    }

    /// The channel name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Components per value (1 to 4).
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// The keys.
    pub fn keys(&self) -> &[Key] {
        &self.keys
    }
    /// The interpolant.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }
    /// The extrapolation mode.
    pub fn extrapolation(&self) -> Extrapolation {
        self.extrapolation
    }
    /// The compiled curve.
    pub fn curve(&self) -> &Curve {
        &self.curve
    }
    /// The cubic segments (empty for global interpolants and single keys).
    pub fn segments(&self) -> &[CubicSegment] {
        match &self.curve {
            Curve::Segments(s) => s,
            _ => &[],
        }
    }
    /// Segment `i`'s slow points ([`CubicSegment::slow_points`]), where
    /// the arc-length pieces split, f64 and packed alike; none on a step
    /// track (its segments hold still).
    pub(crate) fn segment_slow_points(&self, i: usize) -> ([f64; 2], usize) {
        if self.interpolation == Interpolation::Step {
            ([0.0; 2], 0)
        } else {
            self.segments()[i].slow_points()
        }
    }
    /// `(t_0, t_n)`.
    pub fn range(&self) -> (f64, f64) {
        (self.keys[0].t, self.keys[self.keys.len() - 1].t)
    }

    /// The largest absolute coordinate among keys, tangents and handles (the
    /// Hermite tangents scaled by their segment's duration, i.e. in value
    /// units): what f32 rounding of this track scales with.
    pub fn extent(&self) -> f64 {
        let keys = self.keys.iter().map(|k| k.v.abs().max_element());
        let segs = self.segments().iter().map(|s| s.extent());
        keys.chain(segs).fold(0.0, f64::max)
    }

    /// Evaluation inside `[t_0, t_n]` (the curve itself, no extrapolation).
    fn inner(&self, t: f64) -> Eval {
        let (_, tn) = self.range();
        match &self.curve {
            Curve::Segments(segs) => {
                if segs.is_empty() {
                    return Eval {
                        value: self.keys[0].v,
                        ..Eval::default()
                    };
                }
                if self.interpolation == Interpolation::Step && t >= tn {
                    return Eval {
                        value: self.keys[self.keys.len() - 1].v,
                        ..Eval::default()
                    };
                }
                segs[segment_index(segs, t)].eval(t)
            }
            Curve::Polynomial(p) => p.eval(t),
            Curve::Lagrange(l) => l.eval(t),
            Curve::Barycentric(b) => b.eval(t),
        }
    }

    /// Maps a time outside the keyed range onto it for Cycle / PingPong:
    /// returns the time to evaluate at and the sign of its derivative (see
    /// [`wrap_time`]).
    pub fn wrap_time(&self, t: f64) -> (f64, f64) {
        let (t0, tn) = self.range();
        wrap_time(t, t0, tn, self.extrapolation)
    }

    /// Value, first and second derivative at any time `t`, following the
    /// extrapolation mode outside `[t_0, t_n]`. At an interior key the
    /// segment starting there is used (derivatives from the right). A NaN
    /// time gives NaN.
    pub fn eval_full(&self, t: f64) -> Eval {
        let (t0, tn) = self.range();
        if t.is_nan() {
            return Eval {
                value: DVec4::NAN,
                d1: DVec4::NAN,
                d2: DVec4::NAN,
            };
        }
        if t < t0 || t > tn {
            match self.extrapolation {
                Extrapolation::Clamp => {
                    let end = if t < t0 { t0 } else { tn };
                    return Eval {
                        value: self.inner(end).value,
                        ..Eval::default()
                    };
                }
                Extrapolation::Linear => {
                    let (end, e) = if t < t0 {
                        (t0, self.inner(t0))
                    } else {
                        (tn, self.end_eval())
                    };
                    return Eval {
                        value: e.value + e.d1 * (t - end),
                        d1: e.d1,
                        d2: DVec4::ZERO,
                    };
                }
                Extrapolation::Cycle | Extrapolation::PingPong => {
                    let (tw, sign) = self.wrap_time(t);
                    let e = self.inner(tw);
                    return Eval {
                        value: e.value,
                        d1: e.d1 * sign,
                        d2: e.d2,
                    };
                }
            }
        }
        self.inner(t)
    }

    /// Value and derivatives at `t_n` from the left (the end tangent; zero for step).
    pub fn end_eval(&self) -> Eval {
        let (_, tn) = self.range();
        if let Curve::Segments(segs) = &self.curve
            && let Some(last) = segs.last()
        {
            if self.interpolation == Interpolation::Step {
                return self.inner(tn);
            }
            return last.eval(tn);
        }
        self.inner(tn)
    }

    /// p(t) (components past [`Track::dim`] are zero).
    pub fn eval(&self, t: f64) -> DVec4 {
        self.eval_full(t).value
    }

    /// p(t) as a typed value of the track's own dimension.
    ///
    /// Errors: [`crate::Error::DimensionMismatch`] when `V` has another
    /// number of components than the track (a 2-D value of a 3-D track
    /// would drop z; use [`Track::eval`] for the padded `DVec4`).
    pub fn sample<V: Value>(&self, t: f64) -> Result<V> {
        if V::DIM != self.dim {
            return Err(crate::Error::DimensionMismatch {
                at: At::channel(&self.name),
                what: "the requested value type",
                expected: self.dim,
                got: V::DIM,
            });
        }
        Ok(V::from_dvec4(self.eval(t)))
    }
}

/// Maps `t` onto `[t0, tn]` for Cycle / PingPong outside that range:
/// returns the time to evaluate at and the sign of its derivative (-1 on a
/// ping-pong backward leg). Inside the range, for Clamp / Linear, and for
/// an empty range, `t` is returned unchanged with sign 1.
pub fn wrap_time(t: f64, t0: f64, tn: f64, extrapolation: Extrapolation) -> (f64, f64) {
    let d = tn - t0;
    if (t0..=tn).contains(&t) || d <= 0.0 {
        return (t, 1.0);
    }
    match extrapolation {
        Extrapolation::Clamp | Extrapolation::Linear => (t, 1.0),
        Extrapolation::Cycle => (t0 + (t - t0).rem_euclid(d), 1.0),
        Extrapolation::PingPong => {
            let x = (t - t0).rem_euclid(2.0 * d);
            if x <= d {
                (t0 + x, 1.0)
            } else {
                (t0 + (2.0 * d - x), -1.0)
            }
        }
    }
}

/// The segment holding time `t`: the last one whose start is ≤ t, clamped to
/// the valid range (binary search on the start times).
pub fn segment_index(segs: &[CubicSegment], t: f64) -> usize {
    segs.partition_point(|s| s.t0 <= t)
        .saturating_sub(1)
        .min(segs.len().saturating_sub(1))
}
