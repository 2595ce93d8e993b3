//! Mirror of `shaders/bezier.wgsl`: any-degree Bezier curves by de Casteljau in f32.

use super::eval::Sample;
use crate::error::{Error, Result};
use crate::gpu::layout::{GpuCurve, GpuCurveQuery};
use crate::interp::bezier_curve::BezierCurve;
use glam::Vec4;

/// Most control points per curve on the GPU (WGSL `MAX_POINTS`): degree 63.
pub const MAX_POINTS: usize = 64;

/// Curves packed for the GPU: headers and one point array.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CurveBatch {
    /// One header per curve.
    pub curves: Vec<GpuCurve>,
    /// Every curve's control points, curve after curve.
    pub points: Vec<[f32; 4]>,
}

impl CurveBatch {
    /// Packs curves. Errors: [`Error::BadCurve`] for more than
    /// [`MAX_POINTS`] control points or a point that overflows f32.
    pub fn new<'a>(curves: impl IntoIterator<Item = &'a BezierCurve>) -> Result<Self> {
        let mut b = Self::default();
        for c in curves {
            if c.points.len() > MAX_POINTS {
                return Err(Error::BadCurve {
                    name: c.name.clone(),
                    why: format!(
                        "degree {} is above the GPU's {} (evaluate it on the CPU)",
                        c.degree(),
                        MAX_POINTS - 1
                    ),
                });
            }
            b.curves.push(GpuCurve {
                first_point: b.points.len() as u32,
                point_count: c.points.len() as u32,
                _pad0: 0,
                _pad1: 0,
            });
            for (i, p) in c.points.iter().enumerate() {
                let a = p.as_vec4().to_array();
                if a.iter().any(|x| !x.is_finite()) {
                    return Err(Error::BadCurve {
                        name: c.name.clone(),
                        why: format!("control point {i} overflows f32"),
                    });
                }
                b.points.push(a);
            }
        }
        Ok(b)
    }

    /// Checks queries: curve index in range, finite u.
    pub fn check(&self, queries: &[GpuCurveQuery]) -> Result<()> {
        for (i, q) in queries.iter().enumerate() {
            if q.curve as usize >= self.curves.len() {
                return Err(Error::BadQuery {
                    query: i,
                    track: q.curve as usize,
                    tracks: self.curves.len(),
                });
            }
            if !q.u.is_finite() {
                return Err(Error::NonFiniteQuery {
                    query: i,
                    value: q.u as f64,
                });
            }
        }
        Ok(())
    }
}

/// WGSL `de_casteljau`: p(u) and dp/du.
pub fn de_casteljau(c: &GpuCurve, points: &[[f32; 4]], u: f32) -> Sample {
    let n = (c.point_count as usize).min(MAX_POINTS);
    let mut b = [Vec4::ZERO; MAX_POINTS];
    for (i, bi) in b.iter_mut().enumerate().take(n) {
        *bi = Vec4::from_array(points[c.first_point as usize + i]);
    }
    if n < 2 {
        return Sample {
            value: b[0],
            deriv: Vec4::ZERO,
        };
    }
    for r in 1..n - 1 {
        for i in 0..n - r {
            b[i] = b[i] * (1.0 - u) + b[i + 1] * u;
        }
    }
    Sample {
        value: b[0] * (1.0 - u) + b[1] * u,
        deriv: (b[1] - b[0]) * (n - 1) as f32,
    }
}
