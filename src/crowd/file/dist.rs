//! Distributions and mixes as a crowd file writes them (a number or
//! `{"uniform": [a, b]}`, a name or `{"name": weight, ...}`), and their
//! draws from a ChaCha8 stream: the floor of the file's shapes.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde::de::{self, MapAccess, SeqAccess, Visitor};

/// A number, a name or an object, as a draw is written: an object's
/// entries by name (sorted, as they were drawn in), a name twice refused
/// like every other duplicate of a crowd file.
enum Node {
    Number(f64),
    Name(String),
    Object(Vec<(String, serde_json::Value)>),
    /// Anything else (an array, a boolean, null).
    Other,
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Node;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, a name or an object")
            }
            fn visit_f64<E>(self, x: f64) -> std::result::Result<Node, E> {
                Ok(Node::Number(x))
            }
            fn visit_i64<E>(self, x: i64) -> std::result::Result<Node, E> {
                Ok(Node::Number(x as f64))
            }
            fn visit_u64<E>(self, x: u64) -> std::result::Result<Node, E> {
                Ok(Node::Number(x as f64))
            }
            fn visit_str<E>(self, s: &str) -> std::result::Result<Node, E> {
                Ok(Node::Name(s.to_owned()))
            }
            fn visit_bool<E>(self, _: bool) -> std::result::Result<Node, E> {
                Ok(Node::Other)
            }
            fn visit_unit<E>(self) -> std::result::Result<Node, E> {
                Ok(Node::Other)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> std::result::Result<Node, A::Error> {
                while a.next_element::<de::IgnoredAny>()?.is_some() {}
                Ok(Node::Other)
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> std::result::Result<Node, A::Error> {
                let mut out: Vec<(String, serde_json::Value)> = vec![];
                while let Some(k) = a.next_key::<String>()? {
                    if out.iter().any(|(n, _)| *n == k) {
                        return Err(de::Error::custom(format!("'{k}' appears twice")));
                    }
                    out.push((k, a.next_value()?));
                }
                out.sort_by(|x, y| x.0.cmp(&y.0));
                Ok(Node::Object(out))
            }
        }
        d.deserialize_any(V)
    }
}

/// A number, or a distribution to draw it from.
#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "Node")]
pub(super) enum Dist {
    Fixed(f64),
    Uniform(f64, f64),
    /// mean and standard deviation; draws are clamped to 3 of them
    Normal(f64, f64),
}

impl TryFrom<Node> for Dist {
    type Error = String;
    fn try_from(v: Node) -> std::result::Result<Self, String> {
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
        let o = match v {
            Node::Number(x) => return Ok(Dist::Fixed(x)),
            Node::Object(o) if o.len() == 1 => o,
            _ => return Err(bad()),
        };
        let (k, p) = o.first().ok_or_else(bad)?;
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
#[serde(try_from = "Node")]
pub(super) struct Mix(Vec<(String, f64)>);

impl TryFrom<Node> for Mix {
    type Error = String;
    fn try_from(v: Node) -> std::result::Result<Self, String> {
        let bad = || r#"expected a name or {"name": weight, ...}"#.to_string();
        let o = match v {
            Node::Name(s) => return Ok(Mix(vec![(s, 1.0)])),
            Node::Object(o) if !o.is_empty() => o,
            _ => return Err(bad()),
        };
        let mut out = vec![];
        for (k, w) in o {
            let w = w.as_f64().ok_or_else(bad)?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("weight {w} of '{k}' is not a number >= 0"));
            }
            out.push((k, w));
        }
        if out.iter().all(|(_, w)| *w == 0.0) {
            return Err("every weight is 0".into());
        }
        // (drawn as a fraction of the sum: a sum past f64 would put every
        // draw on the last name)
        let total: f64 = out.iter().map(|(_, w)| w).sum();
        if !total.is_finite() {
            return Err(format!(
                "the weights sum to {total}, past what f64 holds: scale them down"
            ));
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
