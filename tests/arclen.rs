//! Arc length, its inverse and velocity profiles in f64, against closed forms.

mod common;
use common::*;
use glam::{DVec2, DVec3, DVec4};
use inbetween::arclen::{self, Adaptive, ArcTable, Path};
use inbetween::velocity::{Profile, motion};
use inbetween::{BezierCurve, Error, Interpolation, Key, Track};
use rand::Rng;

/// y = x² for x in [0, 1] as one cubic Bezier segment (the degree-elevated
/// parabola): length (2√5 + asinh 2)/4.
fn parabola() -> (Track, f64) {
    let k0 = Key::new(0.0, DVec2::ZERO).with_out(DVec2::new(1.0 / 3.0, 0.0));
    let k1 = Key::new(1.0, DVec2::ONE).with_in(DVec2::new(2.0 / 3.0, 1.0 / 3.0));
    let t = Track::new("parabola", vec![k0, k1], Interpolation::Bezier).unwrap();
    (t, (2.0 * 5f64.sqrt() + 2f64.asinh()) / 4.0)
}

/// A helix x = cos θ, y = sin θ, z = 0.3 θ as Hermite keys with exact tangents.
fn helix(keys: usize, turns: f64) -> Track {
    let k = (0..keys)
        .map(|i| {
            let th = turns * std::f64::consts::TAU * i as f64 / (keys - 1) as f64;
            Key::new(th, DVec3::new(th.cos(), th.sin(), 0.3 * th)).with_tangent(DVec3::new(
                -th.sin(),
                th.cos(),
                0.3,
            ))
        })
        .collect();
    Track::new("helix", k, Interpolation::Hermite).unwrap()
}

#[test]
fn straight_lines_are_exact_for_every_method() {
    let t = Track::from_pairs(
        "line",
        &[
            (0.0, DVec3::ZERO),
            (1.0, DVec3::new(3.0, 4.0, 0.0)),
            (3.0, DVec3::new(6.0, 8.0, 0.0)),
        ],
        Interpolation::Linear,
    )
    .unwrap();
    let exact = 10.0;
    assert!((arclen::length(&t, 1e-12) - exact).abs() < 1e-12);
    assert!((ArcTable::uniform(&t, 7).length() - exact).abs() < 1e-12);
    assert!((ArcTable::adaptive(&t, Adaptive::new(1e-9)).length() - exact).abs() < 1e-12);
    let c = BezierCurve::new(
        "c",
        &[DVec2::ZERO, DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0)],
    )
    .unwrap();
    assert!((arclen::length(&c, 1e-12) - 8f64.sqrt()).abs() < 1e-12);
}

#[test]
fn quadrature_honours_its_accuracy_on_closed_forms() {
    let (p, exact) = parabola();
    let h = helix(65, 2.0);
    // the helix track is a Hermite approximation: its own length by a very
    // tight quadrature is the reference; it is close to the true helix
    let h_ref = arclen::length(&h, 1e-14);
    let true_helix = (1.0 + 0.09f64).sqrt() * 2.0 * std::f64::consts::TAU;
    assert!(
        (h_ref - true_helix).abs() < 1e-5 * true_helix,
        "{h_ref} vs {true_helix}"
    );
    let deg2 = BezierCurve::new("p", &[DVec2::ZERO, DVec2::new(0.5, 0.0), DVec2::ONE]).unwrap();
    for acc in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12] {
        let e = (arclen::length(&p, acc) - exact).abs();
        assert!(e <= acc, "parabola track at accuracy {acc}: error {e}");
        let e = (arclen::length(&deg2, acc) - exact).abs();
        assert!(
            e <= acc,
            "degree-2 Bezier parabola at accuracy {acc}: error {e}"
        );
        let e = (arclen::length(&h, acc) - h_ref).abs();
        assert!(e <= acc, "helix at accuracy {acc}: error {e}");
    }
    // quarter circle by the usual cubic (k = 0.5523): close to π/2, and the
    // quadrature agrees with a fine chord table
    let k = 0.5522847498;
    let q = BezierCurve::new(
        "q",
        &[
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, k),
            DVec2::new(k, 1.0),
            DVec2::new(0.0, 1.0),
        ],
    )
    .unwrap();
    let lq = arclen::length(&q, 1e-12);
    assert!((lq - std::f64::consts::FRAC_PI_2).abs() < 5e-4, "{lq}");
    let chords = ArcTable::uniform(&q, 4096).length();
    assert!(
        (chords - lq).abs() < 1e-7,
        "uniform 4096 chords {chords} vs quadrature {lq}"
    );
}

#[test]
fn uniform_tables_converge_quadratically() {
    let (p, exact) = parabola();
    let mut prev = f64::INFINITY;
    for k in [8, 16, 32, 64, 128] {
        let e = exact - ArcTable::uniform(&p, k).length();
        assert!(e > 0.0, "chords are shorter than the curve");
        assert!(e < prev / 3.5, "k = {k}: error {e} after {prev}");
        prev = e;
    }
}

/// A 2D path with one tight bend: a long straight run, a hairpin, and back.
fn tight_bend() -> Track {
    let pts = [
        (0.0, DVec2::new(0.0, 0.0)),
        (1.0, DVec2::new(10.0, 0.0)),
        (1.05, DVec2::new(10.2, 0.15)),
        (1.1, DVec2::new(10.0, 0.3)),
        (2.1, DVec2::new(0.0, 0.3)),
    ];
    Track::from_pairs("bend", &pts, Interpolation::CatmullRom).unwrap()
}

#[test]
fn adaptive_needs_fewer_samples_than_uniform_on_a_tight_bend() {
    let t = tight_bend();
    let exact = arclen::length(&t, 1e-13);
    let target = 1e-5 * exact;
    let mut k = 4;
    let uniform = loop {
        let tab = ArcTable::uniform(&t, k);
        if (exact - tab.length()).abs() <= target {
            break tab.len();
        }
        k *= 2;
    };
    let mut eps = 1e-2;
    let adaptive = loop {
        let tab = ArcTable::adaptive(&t, Adaptive::new(eps));
        if (exact - tab.length()).abs() <= target {
            break tab.len();
        }
        eps /= 2.0;
    };
    println!("length error <= 1e-5 L: uniform needs {uniform} samples, adaptive {adaptive}");
    assert!(
        adaptive * 2 < uniform,
        "adaptive {adaptive} vs uniform {uniform}"
    );
}

#[test]
fn an_s_bend_that_fools_one_midpoint_test_is_measured_right() {
    // symmetric S: the parameter midpoint (1.5, 0) lies on the chord
    let x = [
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 2.0),
        DVec2::new(2.0, -2.0),
        DVec2::new(3.0, 0.0),
    ];
    let k0 = Key::new(0.0, x[0]).with_out(x[1]);
    let k1 = Key::new(1.0, x[3]).with_in(x[2]);
    let s = Track::new("s", vec![k0, k1], Interpolation::Bezier).unwrap();
    assert!(s.point(0.5).distance(DVec4::new(1.5, 0.0, 0.0, 0.0)) < 1e-15);
    let exact = arclen::length(&s, 1e-13);
    let naive = ArcTable::adaptive(
        &s,
        Adaptive {
            min_depth: 0,
            look_ahead: false,
            ..Adaptive::new(1e-6)
        },
    );
    assert!(
        (naive.length() - 3.0).abs() < 1e-12,
        "a single midpoint test accepts the chord: {}",
        naive.length()
    );
    let safe = ArcTable::adaptive(&s, Adaptive::new(1e-6));
    // the chord error of the accepted pieces adds up to about 2e-5 of L at
    // this epsilon; the fooled test is off by a quarter
    assert!(
        (safe.length() - exact).abs() < 1e-4 * exact,
        "{} vs {exact}",
        safe.length()
    );
    assert!((naive.length() - exact).abs() > 0.2 * exact);
    // and a loop (start = end) is measured too
    let l0 = Key::new(0.0, DVec2::ZERO).with_out(DVec2::new(2.0, 2.0));
    let l1 = Key::new(1.0, DVec2::ZERO).with_in(DVec2::new(-2.0, 2.0));
    let lp = Track::new("loop", vec![l0, l1], Interpolation::Bezier).unwrap();
    let exact = arclen::length(&lp, 1e-13);
    let tab = ArcTable::adaptive(&lp, Adaptive::new(1e-7));
    assert!(exact > 2.0 && (tab.length() - exact).abs() < 1e-5 * exact);
}

#[test]
fn inverse_arc_length_and_newton() {
    let (p, _) = parabola();
    let tab = ArcTable::uniform(&p, 64);
    let reference = ArcTable::quadrature(&p, 64, 1e-13);
    for i in 0..=20 {
        let s = i as f64 / 20.0;
        // T(S(t)) = t on the table itself
        let t = tab.t_of_s(s);
        assert!((tab.s_of_t(t) / tab.length() - s).abs() < 1e-12);
        // Newton on the true curve with the reference table: S(T(s)) = sL
        let tn = reference.t_of_s_newton(&p, s, 4);
        let st = arclen::length_between(&p, 0.0, tn, 1e-13);
        assert!((st - s * reference.length()).abs() < 1e-11, "s = {s}: {st}");
        // ... and it improves on the table alone
        let tl = reference.t_of_s(s);
        let sl = arclen::length_between(&p, 0.0, tl, 1e-13);
        assert!((st - s * reference.length()).abs() <= (sl - s * reference.length()).abs() + 1e-15);
    }
    // zero-length curve: stays put, nothing divides by zero
    let z = Track::from_pairs(
        "z",
        &[(0.0, DVec2::ONE), (1.0, DVec2::ONE)],
        Interpolation::CatmullRom,
    )
    .unwrap();
    let zt = ArcTable::adaptive(&z, Adaptive::new(1e-6));
    assert_eq!(zt.length(), 0.0);
    for s in [0.0, 0.3, 1.0] {
        let (pos, vel) = motion(&z, &zt, &Profile::EaseInOutSine, s, 3);
        assert_eq!(pos, DVec4::new(1.0, 1.0, 0.0, 0.0));
        assert_eq!(vel, DVec4::ZERO);
        assert!(zt.t_of_s_newton(&z, s, 3).is_finite());
    }
}

fn spacing_spread(points: &[DVec4]) -> f64 {
    let d: Vec<f64> = points.windows(2).map(|w| w[0].distance(w[1])).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    d.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max) / mean
}

/// Table size and Newton steps for constant-speed sampling (stated in the README).
const TABLE: usize = 1024;
const NEWTON: usize = 1;

#[test]
fn constant_speed_and_eased_sampling() {
    let mut r = rng(41);
    // smooth paths (continuity 0): at a corner any two samples straddling it
    // are closer than their arc, whatever the table
    let mut t = 0.0;
    let keys = (0..10)
        .map(|i| {
            let x = i as f64;
            t += r.random_range(0.5..1.5);
            Key::new(t, DVec3::new(2.0 * x, 1.5 * x.sin(), (0.7 * x).cos())).with_tcb(0.3, 0.0, 0.2)
        })
        .collect();
    let kb = Track::new("kb", keys, Interpolation::KochanekBartels).unwrap();
    let tracks = [parabola().0, helix(17, 1.5), kb];
    for t in &tracks {
        let tab = ArcTable::uniform(t, TABLE);
        let n = 1000;
        let at = |i: usize| i as f64 / (n - 1) as f64;
        let spread = |tab: &ArcTable, newton| {
            let pts: Vec<DVec4> = (0..n)
                .map(|i| motion(t, tab, &Profile::Constant, at(i), newton).0)
                .collect();
            spacing_spread(&pts)
        };
        let (table_only, refined) = (spread(&tab, 0), spread(&tab, NEWTON));
        let fine = spread(&ArcTable::uniform(t, 8 * TABLE), 0);
        println!(
            "{}: constant-speed spacing varies by {refined:.2e} of its mean (uniform table of {TABLE}, {NEWTON} Newton step); table only: {table_only:.2e}, table of {}: {fine:.2e}",
            t.name(),
            8 * TABLE
        );
        assert!(refined < 1e-3, "{}: {refined}", t.name());
        // the raw parameter is far from constant speed (the control; the
        // Hermite helix is nearly constant speed by construction)
        if t.name() != "helix" {
            let (a, b) = t.range();
            let raw: Vec<DVec4> = (0..n).map(|i| t.point(a + (b - a) * at(i))).collect();
            assert!(spacing_spread(&raw) > 1e-2, "{}", t.name());
        }
        // ease-in/ease-out: the distance travelled follows σ(τ)
        let exact = arclen::length(t, 1e-12);
        for i in 0..=100 {
            let tau = i as f64 / 100.0;
            let s = Profile::EaseInOutSine.sigma(tau);
            let tt = tab.t_of_s(s);
            let travelled = arclen::length_between(t, t.range().0, tt, 1e-12) / exact;
            assert!(
                (travelled - s).abs() < 1e-3,
                "{}: τ = {tau}: {travelled} vs {s}",
                t.name()
            );
        }
    }
}

#[test]
fn profiles_are_monotone_with_continuous_velocity() {
    let profiles = [
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.7,
        },
        Profile::Ease {
            ease_in: 0.0,
            ease_out: 1.0,
        },
        Profile::Ease {
            ease_in: 0.5,
            ease_out: 0.5,
        },
        Profile::Table(vec![(0.0, 0.0), (0.3, 0.1), (0.6, 0.8), (1.0, 1.0)]),
    ];
    for p in &profiles {
        p.validate().unwrap();
        assert_eq!(p.sigma(0.0), 0.0);
        assert!((p.sigma(1.0) - 1.0).abs() < 1e-15);
        let mut prev = 0.0;
        for i in 1..=1000 {
            let tau = i as f64 / 1000.0;
            let s = p.sigma(tau);
            assert!(s >= prev, "{p:?} decreases at {tau}");
            let h = 1e-7;
            let fd =
                (p.sigma((tau + h).min(1.0)) - p.sigma(tau - h)) / ((tau + h).min(1.0) - (tau - h));
            if !matches!(p, Profile::Table(_)) {
                assert!((fd - p.sigma_dot(tau)).abs() < 1e-5, "{p:?} σ' at {tau}");
            }
            prev = s;
        }
    }
    // velocity continuity of ease at its break points
    let e = Profile::Ease {
        ease_in: 0.2,
        ease_out: 0.7,
    };
    for b in [0.2, 0.7] {
        assert!((e.sigma_dot(b - 1e-9) - e.sigma_dot(b + 1e-9)).abs() < 1e-6);
    }
    assert!(
        Profile::EaseInOutSine.sigma_dot(0.0).abs() < 1e-15,
        "eases in from rest"
    );
    for bad in [
        Profile::Ease {
            ease_in: 0.8,
            ease_out: 0.2,
        },
        Profile::Ease {
            ease_in: f64::NAN,
            ease_out: 0.2,
        },
        Profile::Table(vec![(0.0, 0.0), (0.5, 0.6), (0.4, 0.7), (1.0, 1.0)]),
        Profile::Table(vec![(0.0, 0.0), (0.5, 0.6), (0.7, 0.5), (1.0, 1.0)]),
        Profile::Table(vec![(0.0, 0.1), (1.0, 1.0)]),
    ] {
        assert!(
            matches!(bad.validate(), Err(Error::BadProfile(_))),
            "{bad:?}"
        );
    }
}

/// A 1-D Bezier track that turns back at a key (|p'| has a corner there):
/// plain safeguarded Newton jumped between the two sides of the key for
/// ever and stopped 5% of a spacing off; the exact inverse must land.
#[test]
fn exact_inverse_across_a_turn_at_a_key() {
    use glam::DVec4;
    let k = |t: f64, v: f64, a: f64, b: f64| {
        let mut k = inbetween::Key::from_dvec4(t, DVec4::new(v, 0.0, 0.0, 0.0), 1);
        k.tin = Some((DVec4::new(a, 0.0, 0.0, 0.0), 1));
        k.tout = Some((DVec4::new(b, 0.0, 0.0, 0.0), 1));
        k
    };
    let keys = vec![
        k(
            -0.95,
            -0.9176319915911917,
            -0.9176319915911917,
            -0.7210773289463762,
        ),
        k(
            0.712301325807073,
            -0.848889867862235,
            -0.672599248523239,
            -0.925888000538526,
        ),
        k(
            0.762301325807073,
            -0.8238899069619203,
            -0.8238899069619203,
            -0.8382013000971035,
        ),
        k(
            0.9353759456500957,
            -0.8757676057834965,
            -1.0917079117752517,
            -0.9978388335838201,
        ),
        k(
            2.797559741056115,
            -0.44759208914839815,
            -0.6933558461027174,
            -0.44759208914839815,
        ),
    ];
    let t = inbetween::Track::new("turn", keys, inbetween::Interpolation::Bezier).unwrap();
    let exact = inbetween::arclen::length(&t, 1e-10 * (1.0 + t.extent()));
    let tab = inbetween::ArcTable::quadrature(&t, 64, 1e-10 * exact);
    for i in 0..=40 {
        let s = i as f64 / 40.0;
        let x = tab.t_of_s_exact(&t, s, 1e-9 * exact);
        let got = inbetween::arclen::length_between(&t, -0.95, x, 1e-12);
        assert!(
            (got - s * exact).abs() <= 2e-9 * exact,
            "s = {s}: S(T(s)) = {got}, want {}",
            s * exact
        );
    }
}
