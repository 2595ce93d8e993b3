//! The seeded draws of emitters: numbers from distributions and names from
//! weighted mixes, from a ChaCha8 stream (the same agents on every machine).

use super::LoopMode;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

/// A number, or a distribution to draw it from.
#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "serde_json::Value")]
pub(super) enum Dist {
    Fixed(f64),
    Uniform(f64, f64),
    /// mean and standard deviation; draws are clamped to 3 of them
    Normal(f64, f64),
}

impl TryFrom<serde_json::Value> for Dist {
    type Error = String;
    fn try_from(v: serde_json::Value) -> std::result::Result<Self, String> {
        let bad = || {
            r#"expected a number, {"uniform": [low, high]} or {"normal": [mean, sd]}"#.to_string()
        };
        let pair = |v: &serde_json::Value| -> Option<(f64, f64)> {
            let a = v.as_array()?;
            match a.as_slice() {
                [x, y] => Some((x.as_f64()?, y.as_f64()?)),
                _ => None,
            }
        };
        if let Some(x) = v.as_f64() {
            return Ok(Dist::Fixed(x));
        }
        let o = v.as_object().filter(|o| o.len() == 1).ok_or_else(bad)?;
        let (k, p) = o.iter().next().ok_or_else(bad)?;
        let (a, b) = pair(p).ok_or_else(bad)?;
        if !(a.is_finite() && b.is_finite()) {
            return Err(bad());
        }
        match k.as_str() {
            "uniform" if a <= b => Ok(Dist::Uniform(a, b)),
            "uniform" => Err(format!("uniform [{a}, {b}]: low is above high")),
            "normal" if b >= 0.0 => Ok(Dist::Normal(a, b)),
            "normal" => Err(format!("normal [{a}, {b}]: a negative standard deviation")),
            _ => Err(bad()),
        }
    }
}

impl Dist {
    /// The lowest and highest value a draw can take.
    pub(super) fn bounds(self) -> (f64, f64) {
        match self {
            Dist::Fixed(x) => (x, x),
            Dist::Uniform(a, b) => (a, b),
            Dist::Normal(m, s) => (m - 3.0 * s, m + 3.0 * s),
        }
    }

    /// One draw. Uniform: `low + (high − low) u` with u from 53 random
    /// bits; normal: Marsaglia's polar method (with `libm`'s logarithm, the
    /// same bits on every machine), clamped to 3 standard deviations.
    pub(super) fn draw(self, r: &mut ChaCha8Rng) -> f64 {
        match self {
            Dist::Fixed(x) => x,
            Dist::Uniform(a, b) => a + (b - a) * r.random::<f64>(),
            Dist::Normal(m, s) => {
                let z = loop {
                    let u = 2.0 * r.random::<f64>() - 1.0;
                    let v = 2.0 * r.random::<f64>() - 1.0;
                    let q = u * u + v * v;
                    if q > 0.0 && q < 1.0 {
                        break u * (-2.0 * libm::log(q) / q).sqrt();
                    }
                };
                m + s * z.clamp(-3.0, 3.0)
            }
        }
    }
}

/// A name, or names with weights (drawn in proportion).
#[derive(Deserialize, Clone)]
#[serde(try_from = "serde_json::Value")]
pub(super) struct Mix(Vec<(String, f64)>);

impl TryFrom<serde_json::Value> for Mix {
    type Error = String;
    fn try_from(v: serde_json::Value) -> std::result::Result<Self, String> {
        let bad = || r#"expected a name or {"name": weight, ...}"#.to_string();
        if let Some(s) = v.as_str() {
            return Ok(Mix(vec![(s.to_owned(), 1.0)]));
        }
        let o = v.as_object().filter(|o| !o.is_empty()).ok_or_else(bad)?;
        let mut out = vec![];
        for (k, w) in o {
            let w = w.as_f64().ok_or_else(bad)?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("weight {w} of '{k}' is not a number >= 0"));
            }
            out.push((k.clone(), w));
        }
        if out.iter().all(|(_, w)| *w == 0.0) {
            return Err("every weight is 0".into());
        }
        Ok(Mix(out))
    }
}

impl Mix {
    /// One name, always drawn.
    pub(super) fn one(name: &str) -> Self {
        Mix(vec![(name.to_owned(), 1.0)])
    }

    /// One name: the only one, or one drawn by weight.
    pub(super) fn draw<'m>(&'m self, r: &mut ChaCha8Rng) -> &'m str {
        if self.0.len() == 1 {
            return &self.0[0].0;
        }
        let total: f64 = self.0.iter().map(|(_, w)| w).sum();
        let mut x = r.random::<f64>() * total;
        for (n, w) in &self.0 {
            if x < *w {
                return n;
            }
            x -= w;
        }
        // (rounding at the top end)
        &self
            .0
            .iter()
            .rfind(|(_, w)| *w > 0.0)
            .unwrap_or(&self.0[0])
            .0
    }
}

/// What an emitter draws for each agent, from its seed.
pub(super) struct Draws {
    /// The ChaCha8 seed.
    pub(super) seed: u64,
    pub(super) path: Mix,
    /// The start's distribution, or `None` for starts spaced by a rate.
    pub(super) start: Option<Dist>,
    /// `(rate, from)`: agent k starts at `from + k / rate` when `start` is
    /// `None`.
    pub(super) spaced: (f64, f64),
    /// The duration's distribution, or the speed's when `by_speed`.
    pub(super) timing: Dist,
    pub(super) by_speed: bool,
    pub(super) offset: Option<Dist>,
    pub(super) profile: Mix,
    pub(super) loop_mode: LoopMode,
}

/// One agent's draws.
pub(super) struct Drawn<'m> {
    pub(super) path: &'m str,
    pub(super) start: f64,
    /// A duration, or a speed when [`Draws::by_speed`].
    pub(super) timing: f64,
    pub(super) offset: f64,
    pub(super) profile: &'m str,
}

impl Draws {
    /// Agent `k`'s draws, in this order: its path, start, duration or
    /// speed, offset and profile.
    pub(super) fn draw<'m>(&'m self, k: usize, r: &mut ChaCha8Rng) -> Drawn<'m> {
        let path = self.path.draw(r);
        let start = match self.start {
            Some(d) => d.draw(r),
            None => self.spaced.1 + k as f64 / self.spaced.0,
        };
        let timing = self.timing.draw(r);
        let offset = self.offset.map_or(0.0, |d| d.draw(r));
        let profile = self.profile.draw(r);
        Drawn {
            path,
            start,
            timing,
            offset,
            profile,
        }
    }
}
