//! Mirror of `shaders/bezier.wgsl`: any-degree Bezier curves by de Casteljau in f32.

use super::eval::Sample;
use crate::packed::MAX_POINTS;
use crate::packed::layout::PackedCurve;
use glam::Vec4;

/// WGSL `de_casteljau`: p(u) and dp/du.
pub fn de_casteljau(c: &PackedCurve, points: &[[f32; 4]], u: f32) -> Sample {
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
