//! Quaternion tracks: slerp, nlerp, squad and Kochanek-Bartels rotations,
//! checked against glam's axis-angle arithmetic (an independent route).

use glam::{DQuat, DVec3};
use inbetween::rotation::{RotationEval, eval_segment};
use inbetween::{Error, Extrapolation, RotationInterpolation as R, RotationKey, RotationTrack};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rand_quat(r: &mut ChaCha8Rng) -> DQuat {
    let axis = DVec3::new(
        r.random_range(-1.0..1.0),
        r.random_range(-1.0..1.0),
        r.random_range(-1.0..1.0),
    )
    .normalize();
    DQuat::from_axis_angle(axis, r.random_range(-3.0..3.0))
}

/// Random keys with random times; consecutive keys within 2 rad.
fn rand_keys(r: &mut ChaCha8Rng, n: usize, tcb: bool) -> Vec<RotationKey> {
    let mut t = r.random_range(-5.0..5.0);
    let mut q = rand_quat(r);
    (0..n)
        .map(|_| {
            let mut k = RotationKey::new(t, q);
            if tcb {
                k = k.with_tcb(
                    r.random_range(-0.5..0.5),
                    r.random_range(-0.5..0.5),
                    r.random_range(-0.5..0.5),
                );
            }
            t += r.random_range(0.2..2.0);
            let step = DQuat::from_scaled_axis(
                DVec3::new(
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                ) * 1.1,
            );
            // a random sign: the track must take the shorter arc anyway
            q = if r.random_bool(0.5) {
                step * q
            } else {
                -(step * q)
            };
            k
        })
        .collect()
}

/// Angle between two orientations (q and −q are one).
fn angle(a: DQuat, b: DQuat) -> f64 {
    // atan2 of the relative rotation keeps full precision near zero (acos does not)
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

/// ω by a central difference of glam quaternions: 2 log(q(t+h) q(t−h)⁻¹) / 2h.
fn omega_fd(tr: &RotationTrack, t: f64) -> DVec3 {
    let h = 1e-5;
    let mut a = tr.eval(t + h);
    let b = tr.eval(t - h);
    if a.dot(b) < 0.0 {
        a = -a;
    }
    (a * b.conjugate()).to_scaled_axis() / (2.0 * h)
}

#[test]
fn slerp_turns_at_constant_angular_velocity_with_unit_norm() {
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let keys = rand_keys(&mut r, 6, false);
    let tr = RotationTrack::new("rot", keys.clone(), R::Slerp).unwrap();
    for (i, w) in keys.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let total = angle(a.q, b.q);
        let expected_omega = {
            let mut bq = b.q;
            if a.q.dot(bq) < 0.0 {
                bq = -bq;
            }
            (bq * a.q.conjugate()).to_scaled_axis() / (b.t - a.t)
        };
        // (at f = 1 the next segment's velocity applies)
        for j in 0..20 {
            let f = j as f64 / 20.0;
            let t = a.t + f * (b.t - a.t);
            let RotationEval { q, omega } = tr.eval_full(t);
            assert!(
                (q.length() - 1.0).abs() < 1e-14,
                "unit norm: {}",
                q.length()
            );
            // the angle travelled grows linearly, along the shorter arc
            assert!(
                (angle(a.q, q) - f * total).abs() < 1e-9,
                "segment {i} at {f}: {} vs {}",
                angle(a.q, q),
                f * total
            );
            assert!(
                (omega - expected_omega).length() < 1e-9,
                "segment {i} at {f}: {omega} vs {expected_omega}"
            );
        }
        assert!(angle(tr.eval(a.t), a.q) < 1e-12, "passes through key {i}");
    }
}

#[test]
fn antipodal_and_opposite_keys() {
    // q and −q are the same orientation: the track holds still
    let q = DQuat::from_rotation_y(0.7);
    let tr = RotationTrack::new(
        "anti",
        vec![RotationKey::new(0.0, q), RotationKey::new(1.0, -q)],
        R::Slerp,
    )
    .unwrap();
    for j in 0..=10 {
        let e = tr.eval_full(j as f64 / 10.0);
        assert!(angle(e.q, q) < 1e-12 && e.omega.length() < 1e-12, "{e:?}");
    }
    // keys 180° apart (dot 0): the turn follows the keys' signs as written
    let a = DQuat::IDENTITY;
    let b = DQuat::from_xyzw(0.0, 0.0, 1.0, 0.0);
    for (bb, sign) in [(b, 1.0), (-b, -1.0)] {
        let tr = RotationTrack::new(
            "half",
            vec![RotationKey::new(0.0, a), RotationKey::new(1.0, bb)],
            R::Slerp,
        )
        .unwrap();
        let w = tr.angular_velocity(0.5);
        assert!(
            (w - DVec3::Z * std::f64::consts::PI * sign).length() < 1e-9,
            "{w}"
        );
        assert!(angle(tr.eval(1.0), b) < 1e-9);
    }
}

#[test]
fn nlerp_follows_the_slerp_arc() {
    let mut r = ChaCha8Rng::seed_from_u64(2);
    let keys = rand_keys(&mut r, 5, false);
    let s = RotationTrack::new("s", keys.clone(), R::Slerp).unwrap();
    let n = RotationTrack::new("n", keys.clone(), R::Nlerp).unwrap();
    for w in keys.windows(2) {
        let mid = 0.5 * (w[0].t + w[1].t);
        // same great circle, same midpoint by symmetry; elsewhere it leads or lags
        assert!(angle(s.eval(mid), n.eval(mid)) < 1e-12);
        let quarter = w[0].t + 0.25 * (w[1].t - w[0].t);
        let (qs, qn) = (s.eval(quarter), n.eval(quarter));
        assert!((qn.length() - 1.0).abs() < 1e-14);
        let on_arc = angle(w[0].q, qn) + angle(qn, w[1].q) - angle(w[0].q, w[1].q);
        assert!(on_arc.abs() < 1e-9, "nlerp leaves the arc by {on_arc}");
        assert!(
            angle(qs, qn) > 1e-6,
            "nlerp's speed varies: it cannot equal slerp here"
        );
        assert!((n.angular_velocity(quarter) - omega_fd(&n, quarter)).length() < 1e-6);
    }
}

#[test]
fn squad_passes_keys_with_continuous_angular_velocity() {
    let mut r = ChaCha8Rng::seed_from_u64(3);
    for round in 0..20 {
        let keys = rand_keys(&mut r, 2 + round % 6, false);
        let tr = RotationTrack::new("sq", keys.clone(), R::Squad).unwrap();
        for (i, k) in keys.iter().enumerate() {
            assert!(angle(tr.eval(k.t), k.q) < 1e-12, "key {i}");
        }
        let segs = tr.segments();
        for i in 1..segs.len() {
            // ω at the end of segment i−1 and at the start of segment i
            let (ql, dl) = eval_segment(R::Squad, &segs[i - 1], 1.0);
            let (qr, dr) = eval_segment(R::Squad, &segs[i], 0.0);
            let wl = inbetween::rotation::angular_velocity(ql, dl) / segs[i - 1].dt;
            let wr = inbetween::rotation::angular_velocity(qr, dr) / segs[i].dt;
            assert!(
                (wl - wr).length() < 1e-9 * (1.0 + wl.length()),
                "round {round} key {i}: {wl} vs {wr}"
            );
        }
        // the forward-mode angular velocity against a finite difference
        let (t0, tn) = tr.range();
        for j in 1..40 {
            let t = t0 + (tn - t0) * j as f64 / 40.0;
            let (w, fd) = (tr.angular_velocity(t), omega_fd(&tr, t));
            assert!((w - fd).length() < 1e-5 * (1.0 + w.length()), "{w} vs {fd}");
            assert!((tr.eval(t).length() - 1.0).abs() < 1e-14);
        }
    }
}

#[test]
fn squad_matches_shoemake_on_uniform_keys() {
    // Shoemake: s_i = q_i exp(−(log(q_i⁻¹ q_{i+1}) + log(q_i⁻¹ q_{i−1}))/4),
    // here with glam's scaled-axis log (= 2 log)
    let mut r = ChaCha8Rng::seed_from_u64(4);
    let mut keys = rand_keys(&mut r, 6, false);
    for (i, k) in keys.iter_mut().enumerate() {
        k.t = i as f64;
    }
    let tr = RotationTrack::new("u", keys, R::Squad).unwrap();
    let q: Vec<DQuat> = tr.keys().iter().map(|k| k.q).collect();
    for i in 1..q.len() - 1 {
        let l_next = (q[i].conjugate() * q[i + 1]).to_scaled_axis() / 2.0;
        let l_prev = (q[i].conjugate() * q[i - 1]).to_scaled_axis() / 2.0;
        let s = q[i] * DQuat::from_scaled_axis(-(l_next + l_prev) / 4.0 * 2.0);
        let segs = tr.segments();
        let a = DQuat::from_vec4(segs[i].x[1]);
        let b = DQuat::from_vec4(segs[i - 1].x[2]);
        assert!(angle(a, s) < 1e-12 && angle(b, s) < 1e-12, "key {i}");
    }
}

#[test]
fn kochanek_bartels_rotations() {
    let mut r = ChaCha8Rng::seed_from_u64(5);
    let keys = rand_keys(&mut r, 6, false);
    // T = C = B = 0 is squad
    let kb = RotationTrack::new("kb", keys.clone(), R::KochanekBartels).unwrap();
    let sq = RotationTrack::new("sq", keys.clone(), R::Squad).unwrap();
    let (t0, tn) = kb.range();
    for j in 0..=50 {
        let t = t0 + (tn - t0) * j as f64 / 50.0;
        assert!(angle(kb.eval(t), sq.eval(t)) < 1e-14);
    }
    // tension 1 stops the turn at the key
    let mut tense = keys.clone();
    tense[2] = tense[2].with_tcb(1.0, 0.0, 0.0);
    let tt = RotationTrack::new("t", tense, R::KochanekBartels).unwrap();
    assert!(tt.angular_velocity(keys[2].t).length() < 1e-9);
    assert!(sq.angular_velocity(keys[2].t).length() > 1e-3);
    // continuity ≠ 0 gives a corner: ω jumps at the key; still through the key
    let mut corner = keys.clone();
    corner[3] = corner[3].with_tcb(0.0, 0.6, 0.0);
    let c = RotationTrack::new("c", corner, R::KochanekBartels).unwrap();
    let segs = c.segments();
    let (ql, dl) = eval_segment(R::KochanekBartels, &segs[2], 1.0);
    let (qr, dr) = eval_segment(R::KochanekBartels, &segs[3], 0.0);
    let wl = inbetween::rotation::angular_velocity(ql, dl) / segs[2].dt;
    let wr = inbetween::rotation::angular_velocity(qr, dr) / segs[3].dt;
    assert!((wl - wr).length() > 1e-3, "continuity 0.6 must break C1");
    assert!(angle(c.eval(keys[3].t), keys[3].q) < 1e-12);
    // random TCB: still through every key, unit, ω matches a finite difference
    let keys = rand_keys(&mut r, 7, true);
    let kb = RotationTrack::new("rk", keys.clone(), R::KochanekBartels).unwrap();
    for k in &keys {
        assert!(angle(kb.eval(k.t), k.q) < 1e-12);
    }
    let (t0, tn) = kb.range();
    for j in 1..60 {
        let t = t0 + (tn - t0) * (j as f64 + 0.3) / 60.0;
        assert!(
            (kb.angular_velocity(t) - omega_fd(&kb, t)).length()
                < 1e-5 * (1.0 + kb.angular_velocity(t).length())
        );
    }
}

#[test]
fn bad_keys_are_errors_naming_the_key() {
    let q = DQuat::from_rotation_x(0.3);
    let long = DQuat::from_xyzw(q.x * 1.01, q.y * 1.01, q.z * 1.01, q.w * 1.01);
    let keys = vec![RotationKey::new(0.0, q), RotationKey::new(1.0, long)];
    match RotationTrack::new("arm", keys.clone(), R::Slerp) {
        Err(Error::NotUnit { at, norm }) => {
            assert_eq!((at.channel.as_str(), at.key), ("arm", Some(1)));
            assert!((norm - 1.01).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    let ok = RotationTrack::normalized("arm", keys, R::Slerp).unwrap();
    assert!(angle(ok.eval(1.0), q) < 1e-12);
    let zero = vec![RotationKey::new(0.0, DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0))];
    assert!(matches!(
        RotationTrack::normalized("z", zero, R::Slerp),
        Err(Error::NotUnit { .. })
    ));
    let nan = vec![RotationKey::new(f64::NAN, q)];
    assert!(matches!(
        RotationTrack::new("n", nan, R::Slerp),
        Err(Error::NonFinite { what: "time", .. })
    ));
    let unsorted = vec![RotationKey::new(1.0, q), RotationKey::new(0.5, q)];
    assert!(matches!(
        RotationTrack::new("u", unsorted, R::Squad),
        Err(Error::UnsortedTimes { .. })
    ));
    let no_tangents = vec![RotationKey::new(0.0, q), RotationKey::new(1.0, q)];
    assert!(matches!(
        RotationTrack::new("c", no_tangents.clone(), R::CubicSpline),
        Err(Error::MissingTangent { .. })
    ));
    assert!(matches!(
        RotationTrack::new("e", vec![], R::Slerp),
        Err(Error::TooFewKeys { .. })
    ));
    let tr = RotationTrack::new("x", no_tangents, R::Slerp).unwrap();
    assert!(matches!(
        tr.clone().with_extrapolation(Extrapolation::Linear),
        Err(Error::Unsupported { .. })
    ));
    // cycle and ping-pong wrap; ping-pong's backward leg turns back
    let b = DQuat::from_rotation_y(1.0);
    let tr = RotationTrack::new(
        "pp",
        vec![
            RotationKey::new(0.0, DQuat::IDENTITY),
            RotationKey::new(1.0, b),
        ],
        R::Slerp,
    )
    .unwrap();
    let pp = tr
        .clone()
        .with_extrapolation(Extrapolation::PingPong)
        .unwrap();
    assert!(angle(pp.eval(1.25), tr.eval(0.75)) < 1e-12);
    assert!((pp.angular_velocity(1.25) + tr.angular_velocity(0.75)).length() < 1e-12);
    let cy = tr.clone().with_extrapolation(Extrapolation::Cycle).unwrap();
    assert!(angle(cy.eval(2.25), tr.eval(0.25)) < 1e-12);
    assert!(angle(tr.eval(5.0), b) < 1e-12 && tr.angular_velocity(5.0) == DVec3::ZERO);
}

#[test]
fn step_holds_each_key() {
    let mut r = ChaCha8Rng::seed_from_u64(6);
    let keys = rand_keys(&mut r, 4, false);
    let tr = RotationTrack::new("s", keys.clone(), R::Step).unwrap();
    for w in keys.windows(2) {
        let mid = 0.5 * (w[0].t + w[1].t);
        assert!(angle(tr.eval(mid), w[0].q) < 1e-15);
        assert_eq!(tr.angular_velocity(mid), DVec3::ZERO);
    }
    assert!(angle(tr.eval(keys[3].t), keys[3].q) < 1e-15);
}

#[test]
fn json_rotation_channels_and_their_errors() {
    use inbetween::json;
    let src = r#"{
  "channels": { "p": { "interpolation": "linear", "keys": [ {"t": 0, "v": 1}, {"t": 1, "v": 2} ] } },
  "rotations": {
    "head": { "interpolation": "squad", "extrapolation": "ping-pong",
              "keys": [ {"t": 0, "q": [0, 0, 0, 1]}, {"t": 1, "q": [0, 0.6, 0, 0.8]}, {"t": 2, "q": [0.6, 0, 0, 0.8], "tension": 0.2} ] },
    "tail": { "interpolation": "cubic-spline",
              "keys": [ {"t": 0, "q": [0, 0, 0, 1], "in": [0, 0, 0, 0], "out": [0, 0.5, 0, 0]}, {"t": 1, "q": [0, 0.6, 0, 0.8], "in": [0, 0.4, 0, -0.3], "out": [0, 0, 0, 0]} ] }
  }
}"#;
    let doc = json::parse("r.json", src).unwrap();
    assert_eq!(doc.rotations.len(), 2);
    let head = &doc.rotations[0];
    assert_eq!(
        (head.name(), head.interpolation(), head.extrapolation()),
        ("head", R::Squad, Extrapolation::PingPong)
    );
    assert!(angle(head.eval(1.0), DQuat::from_xyzw(0.0, 0.6, 0.0, 0.8)) < 1e-12);
    assert!(angle(head.eval(3.0), head.eval(1.0)) < 1e-12, "ping-pong");
    assert_eq!(doc.rotations[1].interpolation(), R::CubicSpline);

    let err = |s: &str| json::parse("bad.json", s).unwrap_err().to_string();
    let e = err(r#"{"rotations": {"r": {"interpolation": "slerp", "keys": [
{"t": 0, "q": [0, 0, 0, 1]},
{"t": 1, "q": [0, 0, 0, 2]}]}}}"#);
    assert!(
        e.starts_with("bad.json:3:1: channel 'r', key 1: the quaternion has length 2"),
        "{e}"
    );
    let ok = json::parse(
        "n.json",
        r#"{"rotations": {"r": {"interpolation": "slerp", "normalize": true, "keys": [{"t": 0, "q": [0, 0, 0, 2]}]}}}"#,
    )
    .unwrap();
    assert!((ok.rotations[0].eval(0.0).length() - 1.0).abs() < 1e-15);
    let e = err(r#"{"rotations": {"r": {"interpolation": "lerp", "keys": []}}}"#);
    assert!(
        e.contains("unknown interpolation 'lerp' (step, slerp"),
        "{e}"
    );
    let e = err(
        r#"{"rotations": {"r": {"interpolation": "slerp", "extrapolation": "linear", "keys": [{"t": 0, "q": [0, 0, 0, 1]}]}}}"#,
    );
    assert!(
        e.contains("linear extrapolation is not defined for rotations"),
        "{e}"
    );
    let e = err(
        r#"{"rotations": {"r": {"interpolation": "slerp", "keys": [{"t": 0, "q": [0, 0, 1]}]}}}"#,
    );
    assert!(e.contains("key 0") && e.contains("bad.json:1:"), "{e}");
    let e = err(
        r#"{"channels": {"r": {"interpolation": "step", "keys": [{"t": 0, "v": 1}]}}, "rotations": {"r": {"interpolation": "slerp", "keys": [{"t": 0, "q": [0, 0, 0, 1]}]}}}"#,
    );
    assert!(e.contains("rotation 'r': a channel has that name"), "{e}");
    let e = err(
        r#"{"rotations": {"r": {"interpolation": "cubic-spline", "keys": [{"t": 0, "q": [0, 0, 0, 1]}]}}}"#,
    );
    assert!(e.contains("tangent"), "{e}");
}
