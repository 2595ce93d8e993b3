//! Any-degree Bezier curves packed for f32 evaluation: headers and one
//! control-point array (mirrored by `shaders/bezier.wgsl`).

use super::layout::{PackedCurve, PackedCurveQuery};
use crate::error::{Error, Result};
use crate::interp::bezier_curve::BezierCurve;

/// Most control points per curve on the GPU (WGSL `MAX_POINTS`): degree 63.
pub const MAX_POINTS: usize = 64;

/// Curves packed for the GPU: headers and one point array.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CurveBatch {
    /// One header per curve.
    pub curves: Vec<PackedCurve>,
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
            b.curves.push(PackedCurve {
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
    pub fn check(&self, queries: &[PackedCurveQuery]) -> Result<()> {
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
