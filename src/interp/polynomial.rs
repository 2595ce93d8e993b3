//! The global interpolating polynomial by the lecture's Vandermonde system,
//! solved by LU decomposition with partial pivoting in f64.
//!
//! Accuracy: the Vandermonde matrix of equispaced or widely spread times is
//! ill-conditioned (its condition number grows exponentially with the key
//! count), so this route loses about `log10(cond)` digits: see the test
//! `vandermonde_degrades` and docs/keyframes.md for measured errors. Use
//! [`super::barycentric`] for the same polynomial evaluated stably.

use crate::error::{At, Error, Result};
use crate::keys::Key;
use crate::segment::Eval;
use glam::DVec4;

/// The coefficients of the polynomial through all keys.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    /// `a_0 .. a_n`, highest power first: `p(t) = a_0 t^n + ... + a_n`.
    pub coeffs: Vec<DVec4>,
}

/// Solves `A x = b` for 4 right-hand sides by LU with partial pivoting.
/// `a` is row-major `n × n`. Fails with `(column, pivot)` when a pivot is
/// below `n · ε` times the largest entry of its column in the original
/// matrix (singular to working precision).
pub fn lu_solve(a: &mut [f64], n: usize, b: &mut [DVec4]) -> std::result::Result<(), (usize, f64)> {
    let col_scale: Vec<f64> = (0..n)
        .map(|c| (0..n).fold(0.0f64, |m, r| m.max(a[r * n + c].abs())))
        .collect();
    for col in 0..n {
        let tiny = n as f64 * f64::EPSILON * col_scale[col];
        let (piv_row, piv) = (col..n)
            .map(|r| (r, a[r * n + col]))
            .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
            .unwrap_or((col, 0.0));
        if piv.is_nan() || piv.abs() <= tiny {
            return Err((col, piv));
        }
        if piv_row != col {
            for k in 0..n {
                a.swap(col * n + k, piv_row * n + k);
            }
            b.swap(col, piv_row);
        }
        for r in col + 1..n {
            let f = a[r * n + col] / piv;
            a[r * n + col] = f;
            for k in col + 1..n {
                a[r * n + k] -= f * a[col * n + k];
            }
            let bc = b[col];
            b[r] -= bc * f;
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for k in col + 1..n {
            s -= b[k] * a[col * n + k];
        }
        b[col] = s / a[col * n + col];
    }
    Ok(())
}

impl Polynomial {
    /// Builds the Vandermonde system `V a = y` with `V_ij = t_i^(n−j)` and
    /// solves it. Errors: [`Error::SingularSystem`] when LU breaks down,
    /// [`Error::HostMemory`] where the n² matrix does not fit in memory.
    pub fn new(channel: &str, keys: &[Key]) -> Result<Self> {
        let n = keys.len();
        // (n² numbers: fallible, an error where they do not fit)
        let mut v = crate::error::try_vec(n.saturating_mul(n), "Vandermonde matrix")?;
        v.resize(n * n, 0.0);
        for (i, k) in keys.iter().enumerate() {
            let mut p = 1.0;
            for j in (0..n).rev() {
                v[i * n + j] = p;
                p *= k.t;
            }
        }
        let mut coeffs: Vec<DVec4> = keys.iter().map(|k| k.v).collect();
        lu_solve(&mut v, n, &mut coeffs).map_err(|(column, pivot)| Error::SingularSystem {
            at: At::channel(channel),
            column,
            pivot,
        })?;
        Ok(Self { coeffs })
    }

    /// p, p' and p'' at `t` by Horner's rule (any t; no clamping).
    pub fn eval(&self, t: f64) -> Eval {
        let (mut p, mut d1, mut d2) = (DVec4::ZERO, DVec4::ZERO, DVec4::ZERO);
        for &a in &self.coeffs {
            d2 = d2 * t + d1 * 2.0;
            d1 = d1 * t + p;
            p = p * t + a;
        }
        Eval { value: p, d1, d2 }
    }
}
