//! Every interpolant of the lecture on the CPU: keys, continuity, identities,
//! hand-computed values, derivatives, and the Vandermonde route's decay.

mod common;
use common::*;
use glam::{DVec2, DVec4};
use inbetween::interp::{bezier_curve, kochanek_bartels};
use inbetween::segment::{BEZIER_M, basis_times};
use inbetween::{BezierCurve, Interpolation, Key, Track};

#[test]
fn every_interpolant_passes_through_its_keys() {
    let mut r = rng(1);
    for interp in all_interpolations() {
        for dim in 1..=4 {
            let n = if interp.is_piecewise() { 9 } else { 6 };
            let tr = rtrack(&mut r, interp, n, dim, 10.0);
            for (i, k) in tr.keys().iter().enumerate() {
                let e = maxdiff(tr.eval(k.t), k.v);
                assert!(
                    e < 1e-9,
                    "{} dim {dim}: key {i} missed by {e}",
                    interp.name()
                );
            }
            // components past dim stay zero
            let mid = 0.5 * (tr.range().0 + tr.range().1);
            let p = tr.eval(mid).to_array();
            assert!(p[dim..].iter().all(|&x| x == 0.0));
        }
    }
}

/// Left limit (segment before key i evaluated at its end) and right value at key i.
fn sides(tr: &Track, i: usize) -> (inbetween::Eval, inbetween::Eval) {
    let s = tr.segments();
    (s[i - 1].eval(s[i].t0), tr.eval_full(s[i].t0))
}

#[test]
fn continuity_where_the_lecture_says() {
    let mut r = rng(2);
    // C1 interpolants: value and first derivative agree from both sides.
    let mut c1 = vec![
        Interpolation::CatmullRom,
        Interpolation::Cardinal { tension: 0.4 },
        Interpolation::Linear,
    ];
    c1.push(Interpolation::Step);
    for interp in c1 {
        let tr = rtrack(&mut r, interp, 8, 3, 5.0);
        for i in 1..tr.segments().len() {
            let (l, rt) = sides(&tr, i);
            let c0 = maxdiff(l.value, rt.value);
            let d1 = maxdiff(l.d1, rt.d1);
            match interp {
                Interpolation::Step => assert!(c0 > 1e-3, "step should jump at key {i}"),
                Interpolation::Linear => {
                    assert!(c0 < 1e-12, "linear C0 at key {i}: {c0}");
                    assert!(d1 > 1e-3, "linear is only C0: slope should jump at key {i}");
                }
                _ => {
                    assert!(c0 < 1e-12, "{} C0 at key {i}: {c0}", interp.name());
                    assert!(d1 < 1e-9, "{} C1 at key {i}: {d1}", interp.name());
                }
            }
        }
    }
    // Hermite with one tangent per key is C1; with different in/out it is not.
    let keys: Vec<Key> = (0..5)
        .map(|i| Key::new(i as f64 * 0.7, (i as f64).sin()).with_tangent((i as f64).cos()))
        .collect();
    let tr = Track::new("h", keys.clone(), Interpolation::Hermite).unwrap();
    for i in 1..4 {
        let (l, rt) = sides(&tr, i);
        assert!(maxdiff(l.value, rt.value) < 1e-12 && maxdiff(l.d1, rt.d1) < 1e-12);
    }
    let mut broken = keys;
    broken[2] = broken[2].with_in_out(1.0, -1.0);
    let tr = Track::new("h", broken, Interpolation::Hermite).unwrap();
    let (l, rt) = sides(&tr, 2);
    assert!(maxdiff(l.d1, rt.d1) > 1.0);
    // Global polynomials are C2 (C-infinity) across keys.
    for interp in [
        Interpolation::Polynomial,
        Interpolation::Lagrange,
        Interpolation::Barycentric,
    ] {
        let tr = rtrack(&mut r, interp, 6, 2, 1.0);
        for k in &tr.keys()[1..5] {
            let h = 1e-7;
            let a = tr.eval_full(k.t - h);
            let b = tr.eval_full(k.t + h);
            assert!(maxdiff(a.d2, b.d2) < 1e-3 * (1.0 + a.d2.abs().max_element()));
        }
    }
}

#[test]
fn kochanek_bartels_continuity_breaks_c1_and_zero_keeps_it() {
    let mut r = rng(3);
    let mut keys = rkeys(&mut r, 6, 2, 4.0, 0.0);
    for k in keys.iter_mut() {
        k.tcb = inbetween::Tcb::new(0.2, 0.0, -0.3);
    }
    let tr = Track::new("kb", keys.clone(), Interpolation::KochanekBartels).unwrap();
    for i in 1..5 {
        let (l, rt) = sides(&tr, i);
        assert!(maxdiff(l.value, rt.value) < 1e-12);
        assert!(maxdiff(l.d1, rt.d1) < 1e-9, "C=0 keeps C1 at key {i}");
    }
    keys[3].tcb.continuity = 0.5;
    let tr = Track::new("kb", keys, Interpolation::KochanekBartels).unwrap();
    let (l, rt) = sides(&tr, 3);
    assert!(maxdiff(l.value, rt.value) < 1e-12, "still C0");
    assert!(maxdiff(l.d1, rt.d1) > 1e-3, "C != 0 breaks C1");
}

fn same_curve(a: &Track, b: &Track, tol: f64) {
    let (t0, tn) = a.range();
    for i in 0..=200 {
        let t = t0 + (tn - t0) * i as f64 / 200.0;
        let (ea, eb) = (a.eval_full(t), b.eval_full(t));
        assert!(maxdiff(ea.value, eb.value) < tol, "value at t = {t}");
        assert!(maxdiff(ea.d1, eb.d1) < tol * 100.0, "slope at t = {t}");
    }
}

#[test]
fn kb_identities_on_uniform_and_nonuniform_keys() {
    let mut r = rng(4);
    for uniform in [true, false] {
        let mut keys = rkeys(&mut r, 7, 3, 3.0, 1.0);
        if uniform {
            for (i, k) in keys.iter_mut().enumerate() {
                k.t = i as f64;
            }
        }
        let zero: Vec<Key> = keys.iter().map(|k| k.with_tcb(0.0, 0.0, 0.0)).collect();
        let kb = Track::new("kb", zero.clone(), Interpolation::KochanekBartels).unwrap();
        let cr = Track::new("cr", zero, Interpolation::CatmullRom).unwrap();
        same_curve(&kb, &cr, 1e-12);
        for c in [-0.5, 0.3, 1.0] {
            let tk: Vec<Key> = keys.iter().map(|k| k.with_tcb(c, 0.0, 0.0)).collect();
            let kb = Track::new("kb", tk.clone(), Interpolation::KochanekBartels).unwrap();
            let card = Track::new("c", tk, Interpolation::Cardinal { tension: c }).unwrap();
            same_curve(&kb, &card, 1e-12);
        }
        // a negative control: non-zero bias is not Catmull-Rom
        let biased: Vec<Key> = keys.iter().map(|k| k.with_tcb(0.0, 0.0, 0.5)).collect();
        let kb = Track::new("kb", biased.clone(), Interpolation::KochanekBartels).unwrap();
        let cr = Track::new("cr", biased, Interpolation::CatmullRom).unwrap();
        let mid = 0.5 * (kb.keys()[2].t + kb.keys()[3].t);
        assert!(maxdiff(kb.eval(mid), cr.eval(mid)) > 1e-4);
    }
}

#[test]
fn bezier_is_hermite_with_three_times_handle_tangents() {
    let mut r = rng(5);
    let mut keys = rkeys(&mut r, 6, 2, 2.0, 0.0);
    bezierize(&mut keys);
    let bz = Track::new("b", keys.clone(), Interpolation::Bezier).unwrap();
    let herm: Vec<Key> = keys
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let dt_in = if i > 0 { k.t - keys[i - 1].t } else { 1.0 };
            let dt_out = if i + 1 < keys.len() {
                keys[i + 1].t - k.t
            } else {
                1.0
            };
            let m_in = (k.v - k.tin.unwrap().0) * (3.0 / dt_in);
            let m_out = (k.tout.unwrap().0 - k.v) * (3.0 / dt_out);
            let mut h = Key::from_dvec4(k.t, k.v, 2);
            h.tin = Some((m_in, 2));
            h.tout = Some((m_out, 2));
            h
        })
        .collect();
    let he = Track::new("h", herm, Interpolation::Hermite).unwrap();
    same_curve(&bz, &he, 1e-12);
    // and each segment's power basis is the lecture's Bezier matrix times x0..x3
    for s in bz.segments() {
        let via_bezier_m = basis_times(&BEZIER_M, s.bezier());
        for (a, b) in via_bezier_m.iter().zip(s.power()) {
            assert!(maxdiff(*a, b) < 1e-12);
        }
    }
}

#[test]
fn power_basis_equals_hermite_evaluation() {
    let mut r = rng(6);
    for interp in [
        Interpolation::CatmullRom,
        Interpolation::KochanekBartels,
        Interpolation::Hermite,
    ] {
        let tr = rtrack(&mut r, interp, 8, 4, 7.0);
        for s in tr.segments() {
            for i in 0..=20 {
                let u = i as f64 / 20.0;
                assert!(maxdiff(s.eval_power(u), s.eval_u(u)[0]) < 1e-12);
            }
        }
    }
}

#[test]
fn global_polynomials_agree_for_small_n() {
    let mut r = rng(7);
    for n in 1..=8 {
        let keys = rkeys(&mut r, n, 3, 2.0, 0.0);
        let tracks: Vec<Track> = [
            Interpolation::Polynomial,
            Interpolation::Lagrange,
            Interpolation::Barycentric,
        ]
        .into_iter()
        .map(|i| Track::new("g", keys.clone(), i).unwrap())
        .collect();
        let (t0, tn) = tracks[0].range();
        for i in 0..=50 {
            let t = t0 + (tn - t0) * i as f64 / 50.0;
            let e: Vec<_> = tracks.iter().map(|tr| tr.eval_full(t)).collect();
            for w in e.windows(2) {
                assert!(maxdiff(w[0].value, w[1].value) < 1e-8, "n = {n}, t = {t}");
                assert!(maxdiff(w[0].d1, w[1].d1) < 1e-6, "n = {n}, t = {t}");
                assert!(maxdiff(w[0].d2, w[1].d2) < 1e-4, "n = {n}, t = {t}");
            }
        }
    }
}

#[test]
fn de_casteljau_equals_bernstein_and_derivatives_match() {
    let mut r = rng(8);
    for degree in [0usize, 1, 2, 3, 5, 9, 16] {
        let pts: Vec<DVec4> = (0..=degree).map(|_| rvalue(&mut r, 3, 5.0)).collect();
        let c = BezierCurve::from_dvec4("c", pts.clone(), 3).unwrap();
        assert_eq!(c.degree(), degree);
        assert!(maxdiff(c.eval_de_casteljau(0.0), pts[0]) < 1e-12);
        assert!(maxdiff(c.eval_de_casteljau(1.0), pts[degree]) < 1e-12);
        for i in 0..=40 {
            let u = i as f64 / 40.0;
            assert!(maxdiff(c.eval_bernstein(u), c.eval_de_casteljau(u)) < 1e-10);
            let [_, d1, d2] = c.eval(u);
            let h = 1e-5;
            let fd1 = (c.eval_bernstein(u + h) - c.eval_bernstein(u - h)) / (2.0 * h);
            let fd2 = (c.eval_bernstein(u + h) - c.eval_bernstein(u) * 2.0
                + c.eval_bernstein(u - h))
                / (h * h);
            let s = 1.0 + d1.abs().max_element();
            assert!(maxdiff(d1, fd1) < 1e-5 * s, "degree {degree} d1 at {u}");
            assert!(
                maxdiff(d2, fd2) < 1e-2 * (1.0 + d2.abs().max_element()),
                "degree {degree} d2 at {u}"
            );
        }
    }
    // a cubic curve is the cubic Bezier segment
    let x = [
        DVec4::ZERO,
        DVec4::new(1.0, 2.0, 0.0, 0.0),
        DVec4::new(3.0, 2.0, 0.0, 0.0),
        DVec4::new(4.0, 0.0, 0.0, 0.0),
    ];
    let seg = inbetween::CubicSegment::from_bezier(0.0, 1.0, x);
    assert!(maxdiff(bezier_curve::de_casteljau(&x, 0.3), seg.eval_u(0.3)[0]) < 1e-12);
}

#[test]
fn uniform_keys_reproduce_the_lectures_formulas() {
    // Catmull-Rom on keys (0,0), (1,1), (2,4), (3,9):
    //   m_1 = ½(p(2) − p(0)) = ½(4 − 0) = 2,  m_2 = ½(9 − 1) = 4.
    //   Segment [1,2] at u = ½: h00 = h01 = ½, h10 = ⅛, h11 = −⅛, so
    //   p = ½·1 + ⅛·2 + ½·4 − ⅛·4 = 0.5 + 0.25 + 2 − 0.5 = 2.25.
    let cr = Track::from_pairs(
        "cr",
        &[(0.0, 0.0), (1.0, 1.0), (2.0, 4.0), (3.0, 9.0)],
        Interpolation::CatmullRom,
    )
    .unwrap();
    assert_eq!(cr.eval_full(1.0).d1.x, 2.0);
    assert_eq!(cr.eval_full(2.0).d1.x, 4.0);
    assert_eq!(cr.eval(1.5), DVec4::new(2.25, 0.0, 0.0, 0.0));
    // Kochanek-Bartels, key 1 of values 0, 2, 3 at t = 0, 1, 2 with
    // T = 0.5, C = 0.5, B = −0.5; chords a = 2 − 0 = 2, b = 3 − 2 = 1:
    //   left  = (0.5·0.5·0.5)/2·2 + (0.5·1.5·1.5)/2·1 = 0.125 + 0.5625 = 0.6875
    //   right = (0.5·1.5·0.5)/2·2 + (0.5·0.5·1.5)/2·1 = 0.375 + 0.1875 = 0.5625
    // uniform spacing: the non-uniform factors 2Δ/(Δ+Δ) are 1.
    let keys = vec![
        Key::new(0.0, 0.0),
        Key::new(1.0, 2.0).with_tcb(0.5, 0.5, -0.5),
        Key::new(2.0, 3.0),
    ];
    let m = kochanek_bartels::tangents(&keys);
    assert_eq!(m[1].0.x, 0.6875);
    assert_eq!(m[1].1.x, 0.5625);
    let kb = Track::new("kb", keys, Interpolation::KochanekBartels).unwrap();
    assert_eq!(kb.segments()[0].eval(1.0).d1.x, 0.6875);
    assert_eq!(kb.eval_full(1.0).d1.x, 0.5625);
    // non-uniform: the same key with Δ_0 = 1, Δ_1 = 3 scales both by 2/(1+3):
    let keys = vec![
        Key::new(0.0, 0.0),
        Key::new(1.0, 2.0).with_tcb(0.5, 0.5, -0.5),
        Key::new(4.0, 3.0),
    ];
    let m = kochanek_bartels::tangents(&keys);
    assert_eq!(m[1].0.x, 0.6875 * 0.5);
    assert_eq!(m[1].1.x, 0.5625 * 0.5);
}

#[test]
fn derivatives_agree_with_central_differences() {
    let mut r = rng(9);
    for interp in all_interpolations() {
        let n = if interp.is_piecewise() { 7 } else { 5 };
        let tr = rtrack(&mut r, interp, n, 3, 3.0);
        let (t0, tn) = tr.range();
        for i in 0..60 {
            // stay off the keys so one-sided kinks don't matter
            let t = t0 + (tn - t0) * (i as f64 + 0.37) / 60.0;
            if tr.keys().iter().any(|k| (k.t - t).abs() < 1e-3) {
                continue;
            }
            let h = 1e-5;
            let e = tr.eval_full(t);
            let fd1 = (tr.eval(t + h) - tr.eval(t - h)) / (2.0 * h);
            let fd2 = (tr.eval_full(t + h).d1 - tr.eval_full(t - h).d1) / (2.0 * h);
            let s1 = 1.0 + e.d1.abs().max_element();
            let s2 = 1.0 + e.d2.abs().max_element();
            assert!(
                maxdiff(e.d1, fd1) < 1e-5 * s1,
                "{} d1 at {t}",
                interp.name()
            );
            assert!(
                maxdiff(e.d2, fd2) < 1e-4 * s2,
                "{} d2 at {t}",
                interp.name()
            );
        }
    }
}

/// Max error at the keys of the polynomial through n equispaced frames
/// t = 0, 1, ..., n−1 of y = sin(t/2), through each route.
fn key_error(interp: Interpolation, n: usize) -> f64 {
    let pairs: Vec<(f64, f64)> = (0..n).map(|i| (i as f64, (i as f64 / 2.0).sin())).collect();
    let tr = Track::from_pairs("v", &pairs, interp).unwrap();
    pairs
        .iter()
        .map(|&(t, y)| (tr.eval(t).x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn vandermonde_degrades_while_barycentric_stays_accurate() {
    // Measured (x86-64, f64): key errors of the Vandermonde route for
    // n = 5, 10, 20, 30 frames are printed below and listed in the README.
    let mut prev = 0.0;
    let mut errs = vec![];
    for n in [5, 10, 20, 30] {
        let ev = key_error(Interpolation::Polynomial, n);
        let eb = key_error(Interpolation::Barycentric, n);
        println!("n = {n:2}: vandermonde key error {ev:.3e}, barycentric {eb:.3e}");
        assert!(eb < 1e-14, "barycentric stays exact at the keys: {eb}");
        assert!(ev >= prev, "vandermonde error grows with n");
        prev = ev;
        errs.push(ev);
    }
    assert!(errs[0] < 1e-12, "small n is fine: {}", errs[0]);
    assert!(
        errs[3] > 1e4 * errs[0].max(1e-16),
        "n = 30 loses digits: {errs:?}"
    );
    // and the barycentric form stays accurate between keys of a well-posed
    // problem: Chebyshev-spaced keys of a smooth function, 30 of them
    let n = 30;
    let pairs: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let x = -(std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
            (x, (2.0 * x).sin())
        })
        .collect();
    let tr = Track::from_pairs("c", &pairs, Interpolation::Barycentric).unwrap();
    for i in 0..=100 {
        let x = -1.0 + 2.0 * i as f64 / 100.0;
        assert!((tr.eval(x).x - (2.0 * x).sin()).abs() < 1e-13);
    }
}

#[test]
fn typed_values_round_trip() {
    let tr = Track::from_pairs(
        "p",
        &[(0.0, DVec2::new(1.0, 2.0)), (2.0, DVec2::new(3.0, 6.0))],
        Interpolation::Linear,
    )
    .unwrap();
    assert_eq!(tr.dim(), 2);
    assert_eq!(tr.sample::<DVec2>(1.0).unwrap(), DVec2::new(2.0, 4.0));
    assert_eq!(
        tr.sample::<glam::Vec2>(1.0).unwrap(),
        glam::Vec2::new(2.0, 4.0)
    );
    // another dimension is an error, not a truncation or padding
    for e in [
        tr.sample::<glam::DVec3>(1.0).map(|_| ()),
        tr.sample::<f64>(1.0).map(|_| ()),
    ] {
        assert!(
            matches!(
                e,
                Err(inbetween::Error::DimensionMismatch { expected: 2, .. })
            ),
            "{e:?}"
        );
    }
    let tr =
        Track::from_pairs("s", &[(0.0, 1.0f32), (1.0, 3.0f32)], Interpolation::Linear).unwrap();
    assert_eq!(tr.sample::<f32>(0.25).unwrap(), 1.5);
}
