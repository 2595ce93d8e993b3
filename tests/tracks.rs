//! Validation errors (every variant), extrapolation modes and clips.

mod common;
use common::*;
use glam::{DVec3, DVec4};
use inbetween::{BezierCurve, Clip, Error, Extrapolation, Interpolation, Key, Track};

fn err(keys: Vec<Key>, interp: Interpolation) -> Error {
    Track::new("walk", keys, interp).expect_err("must be rejected")
}

#[test]
fn every_validation_error_names_channel_and_key() {
    use Interpolation::*;
    let ok = || vec![Key::new(0.0, 1.0), Key::new(1.0, 2.0), Key::new(2.0, 0.0)];

    let e = err(vec![], Linear);
    assert!(
        matches!(
            e,
            Error::TooFewKeys {
                needed: 1,
                got: 0,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("channel 'walk'"));

    let mut k = ok();
    k[1].t = f64::NAN;
    let e = err(k, Linear);
    assert!(
        matches!(&e, Error::NonFinite { at, what: "time", .. } if at.key == Some(1)),
        "{e}"
    );
    assert!(e.to_string().contains("key 1"), "{e}");

    let mut k = ok();
    k[2].v.x = f64::INFINITY;
    assert!(
        matches!(err(k, CatmullRom), Error::NonFinite { what: "value", at, .. } if at.key == Some(2))
    );

    let mut k = ok();
    k[2].t = 0.5;
    let e = err(k, Linear);
    assert!(
        matches!(&e, Error::UnsortedTimes { at, .. } if at.key == Some(2)),
        "{e}"
    );

    let mut k = ok();
    k[1].t = 0.0;
    assert!(matches!(err(k, Step), Error::RepeatedTime { at, .. } if at.key == Some(1)));

    let mut k = ok();
    k[1] = Key::new(1.0, DVec3::ONE);
    let e = err(k, Linear);
    assert!(
        matches!(&e, Error::DimensionMismatch { at, expected: 1, got: 3, .. } if at.key == Some(1)),
        "{e}"
    );

    let mut k = ok();
    k[0] = k[0].with_out(glam::DVec2::ONE);
    assert!(matches!(
        err(k, Hermite),
        Error::DimensionMismatch {
            what: "out tangent/handle",
            ..
        }
    ));

    let mut k = ok();
    k[0].dim = 5;
    assert!(matches!(err(k, Linear), Error::BadDimension { got: 5, .. }));

    let mut k: Vec<Key> = ok().into_iter().map(|k| k.with_tangent(0.0)).collect();
    k[1].tin = None;
    let e = err(k, Hermite);
    assert!(
        matches!(&e, Error::MissingTangent { at, which: "in" } if at.key == Some(1)),
        "{e}"
    );

    let mut k: Vec<Key> = ok().into_iter().map(|k| k.with_in_out(0.0, 0.0)).collect();
    k[1].tout = None;
    let e = err(k, Bezier);
    assert!(
        matches!(&e, Error::MissingHandle { at, which: "out" } if at.key == Some(1)),
        "{e}"
    );

    let mut k = ok();
    k[1] = k[1].with_tangent(f64::NAN);
    assert!(matches!(
        err(k, Hermite),
        Error::NonFinite {
            what: "in tangent/handle",
            ..
        }
    ));

    let mut k = ok();
    k[1].tcb.bias = f64::NAN;
    assert!(matches!(
        err(k, KochanekBartels),
        Error::NonFinite { what: "bias", .. }
    ));

    assert!(matches!(
        err(
            ok(),
            Cardinal {
                tension: f64::INFINITY
            }
        ),
        Error::NonFinite {
            what: "cardinal tension",
            ..
        }
    ));

    // finite keys whose tangents overflow: reported, not turned into inf
    let k = vec![Key::new(0.0, -1e308), Key::new(1e-300, 1e308)];
    assert!(matches!(
        err(k, Linear),
        Error::NonFinite {
            what: "out tangent",
            at,
            ..
        } if at.key == Some(0)
    ));

    // keys far from the origin make the Vandermonde system singular to
    // working precision: an error that says so, not garbage
    let k: Vec<Key> = (0..6).map(|i| Key::new(1e6 + i as f64, i as f64)).collect();
    let e = err(k.clone(), Polynomial);
    assert!(matches!(e, Error::SingularSystem { .. }), "{e}");
    assert!(e.to_string().contains("barycentric"));
    // ... where the barycentric form is fine
    let b = Track::new("walk", k, Barycentric).unwrap();
    assert!((b.eval(1e6 + 2.5).x - 2.5).abs() < 1e-9);

    let mut clip = Clip::new();
    clip.insert(Track::new("walk", ok(), Linear).unwrap())
        .unwrap();
    assert_eq!(
        clip.insert(Track::new("walk", ok(), Step).unwrap()),
        Err(Error::DuplicateChannel("walk".into()))
    );

    assert!(matches!(
        BezierCurve::new::<f64>("c", &[]),
        Err(Error::BadCurve { .. })
    ));
    assert!(
        matches!(BezierCurve::new("c", &[1.0, f64::NAN]), Err(Error::BadCurve { why, .. }) if why.contains("point 1"))
    );
    assert!(matches!(
        BezierCurve::from_dvec4("c", vec![DVec4::ZERO], 0),
        Err(Error::BadCurve { .. })
    ));
}

#[test]
fn extrapolation_modes_follow_their_definitions() {
    let keys = vec![Key::new(1.0, 0.0), Key::new(2.0, 2.0), Key::new(3.0, 1.0)];
    let base = Track::new("x", keys, Interpolation::CatmullRom).unwrap();
    let at = |e: Extrapolation, t: f64| base.clone().with_extrapolation(e).eval_full(t);

    // clamp holds the end values, zero slope
    assert_eq!(at(Extrapolation::Clamp, -5.0).value.x, 0.0);
    assert_eq!(at(Extrapolation::Clamp, 9.0).value.x, 1.0);
    assert_eq!(at(Extrapolation::Clamp, 9.0).d1.x, 0.0);
    // linear continues along the end tangents: m_0 = (2-0)/1, m_n = (1-2)/1
    assert_eq!(at(Extrapolation::Linear, 0.5).value.x, -1.0);
    assert_eq!(at(Extrapolation::Linear, 4.0).value.x, 0.0);
    assert_eq!(at(Extrapolation::Linear, 4.0).d1.x, -1.0);
    // cycle: period 2
    for t in [1.3, 1.9, 2.6] {
        let inside = base.eval_full(t);
        for k in [-3.0, -1.0, 1.0, 4.0] {
            let e = at(Extrapolation::Cycle, t + 2.0 * k);
            assert!(maxdiff(e.value, inside.value) < 1e-12);
            assert!(maxdiff(e.d1, inside.d1) < 1e-9);
        }
        // ping-pong: forwards on even legs, mirrored on odd legs
        // t + 2 lies 3 - (4 - t) past t_n = 3, so it mirrors to 4 - t
        let e = at(Extrapolation::PingPong, t + 2.0);
        let refl = base.eval_full(4.0 - t);
        assert!(maxdiff(e.value, refl.value) < 1e-12, "odd leg mirrors");
        assert!(maxdiff(e.d1, -refl.d1) < 1e-9, "odd leg runs backwards");
        let e = at(Extrapolation::PingPong, t + 4.0);
        assert!(maxdiff(e.value, inside.value) < 1e-12, "even leg repeats");
    }
    // NaN time gives NaN, no panic
    assert!(base.eval(f64::NAN).x.is_nan());
}

#[test]
fn step_holds_and_reaches_the_last_key() {
    let tr = Track::from_pairs(
        "s",
        &[(0.0, 1.0), (1.0, 5.0), (2.0, 3.0)],
        Interpolation::Step,
    )
    .unwrap();
    assert_eq!(tr.eval(0.999).x, 1.0);
    assert_eq!(tr.eval(1.0).x, 5.0);
    assert_eq!(tr.eval(2.0).x, 3.0);
    assert_eq!(tr.eval(7.0).x, 3.0);
    let lin = tr.clone().with_extrapolation(Extrapolation::Linear);
    assert_eq!(lin.eval(7.0).x, 3.0, "a step track's end tangent is zero");
}

#[test]
fn single_key_tracks_are_constant_for_every_interpolant() {
    for interp in all_interpolations() {
        let k = Key::new(2.0, DVec3::new(1.0, -2.0, 3.0)).with_in_out(DVec3::ZERO, DVec3::ZERO);
        for e in [
            Extrapolation::Clamp,
            Extrapolation::Linear,
            Extrapolation::Cycle,
            Extrapolation::PingPong,
        ] {
            let tr = Track::new("one", vec![k], interp)
                .unwrap()
                .with_extrapolation(e);
            for t in [-1.0, 2.0, 5.0] {
                let v = tr.eval_full(t);
                assert_eq!(
                    v.value,
                    DVec4::new(1.0, -2.0, 3.0, 0.0),
                    "{}",
                    interp.name()
                );
                assert_eq!(v.d1, DVec4::ZERO);
            }
        }
    }
}

#[test]
fn clip_channels_keep_their_own_keys() {
    let pos = Track::from_pairs(
        "position",
        &[
            (0.0, DVec3::ZERO),
            (1.5, DVec3::new(4.0, 2.0, 0.0)),
            (3.0, DVec3::new(6.0, 0.0, 1.0)),
        ],
        Interpolation::CatmullRom,
    )
    .unwrap();
    let rough = Track::from_pairs(
        "roughness",
        &[(0.0, 0.2), (2.0, 0.8)],
        Interpolation::Linear,
    )
    .unwrap();
    let clip = Clip::new().with(pos.clone()).unwrap().with(rough).unwrap();
    assert_eq!(clip.len(), 2);
    assert_eq!(clip.range(), Some((0.0, 3.0)));
    let v = clip.eval(1.0);
    assert_eq!(v[0].0, "position");
    assert_eq!(v[0].1, pos.eval(1.0));
    assert_eq!(v[1].0, "roughness");
    assert!((v[1].1.x - 0.5).abs() < 1e-15);
    // past roughness's last key it clamps while position still moves
    let v = clip.eval(2.5);
    assert_eq!(v[1].1.x, 0.8);
    assert_ne!(v[0].1, pos.eval(3.0));
}
