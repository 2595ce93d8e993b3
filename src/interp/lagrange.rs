//! The lecture's Lagrange form: `p(x) = Σ y_i L_i(x)`,
//! `L_i(x) = Π_{j≠i} (x − x_j)/(x_i − x_j)`. O(n²) per evaluation.

use crate::autodiff::Jet;
use crate::keys::Key;
use crate::segment::Eval;
use glam::DVec4;

/// The global polynomial through the keys in Lagrange form.
#[derive(Debug, Clone, PartialEq)]
pub struct Lagrange {
    /// Key times.
    pub t: Vec<f64>,
    /// Key values.
    pub v: Vec<DVec4>,
}

impl Lagrange {
    /// From validated keys (distinct times).
    pub fn new(keys: &[Key]) -> Self {
        Self {
            t: keys.iter().map(|k| k.t).collect(),
            v: keys.iter().map(|k| k.v).collect(),
        }
    }

    /// p, p', p'' at `x` by the product formula (derivatives by forward-mode
    /// differentiation of the same products). Exactly the key's value at a key time.
    pub fn eval(&self, x: f64) -> Eval {
        let xv = Jet::var(x);
        let mut e = Eval::default();
        // at a key the value is that key's, whatever the products of the
        // other basis polynomials do on their way to 0 (past a few hundred
        // keys they overflow first, and ∞ · 0 is NaN)
        let at_key = self.t.iter().position(|&t| t == x);
        for (i, (&ti, &yi)) in self.t.iter().zip(&self.v).enumerate() {
            let mut l = Jet::constant(1.0);
            for (j, &tj) in self.t.iter().enumerate() {
                if j != i {
                    l = l * ((xv - Jet::constant(tj)) / Jet::constant(ti - tj));
                }
            }
            e.value += yi * l.v;
            e.d1 += yi * l.d;
            e.d2 += yi * l.dd;
        }
        if let Some(k) = at_key {
            e.value = self.v[k];
        }
        e
    }
}
