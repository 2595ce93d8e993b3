//! The one curve interface: every implementor's derivative agrees with a
//! central difference of its values, and arc length written once against
//! `Path` gives the same length for a track's segment measured alone.

mod common;
use glam::{DQuat, DVec2, DVec4};
use inbetween::arclen::{self, Path};
use inbetween::curve::Curve;
use inbetween::{BezierCurve, Interpolation, RotationInterpolation, RotationKey, RotationTrack};

/// Worst |derivative − central difference| over the domain's interior,
/// relative to the derivative's size (or 1).
fn worst_derivative<C: Curve>(
    c: &C,
    sub: impl Fn(C::Value, C::Value) -> DVec4,
    d: impl Fn(C::Derivative) -> DVec4,
) -> f64 {
    let (a, b) = c.domain();
    let h = 1e-6 * (b - a);
    (1..40)
        .map(|i| {
            let t = a + (b - a) * i as f64 / 40.0;
            let fd = sub(c.value(t + h), c.value(t - h)) / (2.0 * h);
            let got = d(c.derivative(t));
            // the derivative alone may take a cheaper route: rounding apart
            let both = d(c.value_and_derivative(t).1);
            assert!((got - both).abs().max_element() <= 1e-13 * got.abs().max_element().max(1.0));
            (got - fd).abs().max_element() / got.abs().max_element().max(1.0)
        })
        .fold(0.0, f64::max)
}

#[test]
fn derivatives_match_central_differences_for_every_curve() {
    let mut r = common::rng(17);
    for interp in common::piecewise() {
        if interp == Interpolation::Step {
            continue;
        }
        let t = common::rtrack(&mut r, interp, 6, 3, 5.0);
        let w = worst_derivative(&t, |x, y| x - y, |d| d);
        assert!(w < 1e-5, "{interp:?}: {w:e}");
        for s in t.segments() {
            let w = worst_derivative(s, |x, y| x - y, |d| d);
            assert!(w < 1e-5, "{interp:?} segment: {w:e}");
        }
    }
    let b = BezierCurve::new(
        "b",
        &[
            DVec2::ZERO,
            DVec2::new(1.0, 3.0),
            DVec2::new(2.0, -1.0),
            DVec2::new(4.0, 2.0),
            DVec2::new(5.0, 0.0),
        ],
    )
    .unwrap();
    assert!(worst_derivative(&b, |x, y| x - y, |d| d) < 1e-6);
    // a rotation: ω from the difference quotient of q, 2 dq q*
    let keys = (0..5)
        .map(|i| {
            RotationKey::new(
                i as f64,
                DQuat::from_euler(glam::EulerRot::ZYX, 0.6 * i as f64, 0.2, -0.3 * i as f64),
            )
        })
        .collect();
    let rot = RotationTrack::new("r", keys, RotationInterpolation::Squad).unwrap();
    let (a, b) = rot.domain();
    let h = 1e-6;
    for i in 1..40 {
        let t = a + (b - a) * i as f64 / 40.0;
        let q = rot.value(t);
        let dq = (DVec4::from(rot.value(t + h)) - DVec4::from(rot.value(t - h))) / (2.0 * h);
        let w = DQuat::from_vec4(dq) * q.conjugate() * 2.0;
        let omega = rot.derivative(t);
        assert!(
            (omega - w.xyz()).length() < 1e-6 * omega.length().max(1.0),
            "{t}"
        );
    }
    // negative control: a wrong derivative is caught
    let t = common::rtrack(&mut r, Interpolation::CatmullRom, 6, 2, 5.0);
    assert!(worst_derivative(&t, |x, y| x - y, |d| d * 1.01) > 1e-3);
}

#[test]
fn arc_length_is_written_once_for_every_path() {
    let mut r = common::rng(18);
    let t = common::rtrack(&mut r, Interpolation::KochanekBartels, 7, 3, 10.0);
    let whole = arclen::length(&t, 1e-12);
    // the segments, measured alone through the same trait, add up to it
    let sum: f64 = t.segments().iter().map(|s| arclen::length(s, 1e-13)).sum();
    assert!((sum - whole).abs() < 1e-9 * whole, "{sum} vs {whole}");
    for s in t.segments() {
        let (a, b) = s.domain();
        assert_eq!(s.breaks(), vec![a, b]);
        let alone = arclen::length(s, 1e-13);
        let within = arclen::length_between(&t, a, b, 1e-13);
        assert!((alone - within).abs() < 1e-10 * alone.max(1.0));
    }
}
