//! Compiling rotation keys into segments: shortest-arc alignment, squad's
//! intermediate quaternions from Kochanek-Bartels tangents on the chords,
//! glTF cubic-spline Bezier controls.

use super::keys::{RotationInterpolation, RotationKey, RotationSegment};
use super::quat::{conj, exp_pure, log_unit, qmul};
use crate::keys::Tcb;
use glam::{DVec3, DVec4};

pub(super) fn compile(
    keys: &mut [RotationKey],
    interpolation: RotationInterpolation,
) -> Vec<RotationSegment> {
    use RotationInterpolation as R;
    if interpolation != R::CubicSpline {
        for i in 1..keys.len() {
            if keys[i - 1].q.dot(keys[i].q) < 0.0 {
                keys[i].q = -keys[i].q;
            }
        }
    }
    let n = keys.len();
    if n < 2 {
        return vec![];
    }
    let q: Vec<[f64; 4]> = keys.iter().map(|k| DVec4::from(k.q).to_array()).collect();
    let v4 = DVec4::from_array;
    // squad only: the chord out of key i, log(q_i⁻¹ q_{i+1}), and the
    // KB tangents of every key (empty for the other kinds)
    let squad = matches!(interpolation, R::Squad | R::KochanekBartels);
    let chords: Vec<[f64; 3]> = if squad {
        (0..n - 1)
            .map(|i| log_unit(qmul(conj(q[i]), q[i + 1])))
            .collect()
    } else {
        vec![]
    };
    let tangents: Vec<(DVec3, DVec3)> = if !squad {
        vec![]
    } else {
        (0..n)
            .map(|i| {
                let (a, da) = if i == 0 {
                    (chords[0], keys[1].t - keys[0].t)
                } else {
                    (chords[i - 1], keys[i].t - keys[i - 1].t)
                };
                let (b, db) = if i == n - 1 {
                    (chords[n - 2], keys[i].t - keys[i - 1].t)
                } else {
                    (chords[i], keys[i + 1].t - keys[i].t)
                };
                let tcb = if interpolation == R::KochanekBartels {
                    keys[i].tcb
                } else {
                    Tcb::default()
                };
                crate::interp::kochanek_bartels::key_tangents(
                    DVec3::from_array(a),
                    DVec3::from_array(b),
                    da,
                    db,
                    tcb,
                )
            })
            .collect()
    };
    (0..n - 1)
        .map(|i| {
            let dt = keys[i + 1].t - keys[i].t;
            let x = match interpolation {
                R::Step => [v4(q[i]); 4],
                R::Slerp | R::Nlerp => [v4(q[i]), v4(q[i]), v4(q[i + 1]), v4(q[i + 1])],
                R::Squad | R::KochanekBartels => {
                    let c = DVec3::from_array(chords[i]);
                    let out = tangents[i].1 * dt;
                    let inc = tangents[i + 1].0 * dt;
                    let a = qmul(q[i], exp_pure(((out - c) * 0.5).to_array()));
                    let b = qmul(q[i + 1], exp_pure(((c - inc) * 0.5).to_array()));
                    [v4(q[i]), v4(a), v4(b), v4(q[i + 1])]
                }
                R::CubicSpline => {
                    let out = keys[i].tangents.map_or(DVec4::ZERO, |t| t.1);
                    let inc = keys[i + 1].tangents.map_or(DVec4::ZERO, |t| t.0);
                    [
                        v4(q[i]),
                        v4(q[i]) + out * (dt / 3.0),
                        v4(q[i + 1]) - inc * (dt / 3.0),
                        v4(q[i + 1]),
                    ]
                }
            };
            RotationSegment {
                t0: keys[i].t,
                dt,
                x,
            }
        })
        .collect()
}
