//! Lanes at their own speed: an agent offset from its path walks the
//! offset curve at the speed it was given, on both devices, against a truth
//! of this file's own (`Truth::lane`: the offset curve's length by adaptive
//! Gauss-Kronrod on a central difference of it, and root finding), and a
//! lane that would fold back is limited instead.

mod common;
use common::truth::Truth;
use common::*;
use glam::DVec3;
use inbetween::arclen::Path as _;
use inbetween::crowd::{Crowd, CrowdFile};

/// A Hermite channel along a circle of radius `r` about the origin, a key
/// every quarter turn (counter-clockwise, `turns` quarters, 1 s each), or
/// clockwise from its end when `cw`; its tangents those of the cubic
/// closest to each quarter arc.
fn arc(r: f64, quarters: usize, center: [f64; 2], start: f64, cw: bool) -> String {
    let h = 1.6568542494923806 * r; // 4 (√2 − 1) r · 4 / 3 · 3/2 per second
    let sign = if cw { -1.0 } else { 1.0 };
    let keys: Vec<String> = (0..=quarters)
        .map(|k| {
            let a = start + sign * k as f64 * std::f64::consts::FRAC_PI_2;
            let (x, y) = (center[0] + r * a.cos(), center[1] + r * a.sin());
            let (tx, ty) = (-a.sin() * h * sign, a.cos() * h * sign);
            format!(r#"{{"t": {k}, "v": [{x:?}, {y:?}], "in": [{tx:?}, {ty:?}], "out": [{tx:?}, {ty:?}]}}"#)
        })
        .collect();
    format!(
        r#"{{"interpolation": "hermite", "keys": [{}]}}"#,
        keys.join(", ")
    )
}

/// An S-bend: a half turn of radius 5 counter-clockwise, then a half turn
/// of radius 8 clockwise, joined where their tangents agree.
fn s_bend() -> String {
    let h = |r: f64| 1.6568542494923806 * r;
    let key = |t: f64, x: f64, y: f64, tx: f64, ty: f64| {
        format!(
            r#"{{"t": {t}, "v": [{x:?}, {y:?}], "in": [{tx:?}, {ty:?}], "out": [{tx:?}, {ty:?}]}}"#
        )
    };
    let keys = [
        key(0.0, 0.0, -5.0, h(5.0), 0.0),
        key(1.0, 5.0, 0.0, 0.0, h(5.0)),
        // the join: from radius 5 to radius 8 (tangent −x at the top)
        key(2.0, 0.0, 5.0, -0.5 * (h(5.0) + h(8.0)), 0.0),
        key(3.0, -8.0, 13.0, 0.0, h(8.0)),
        key(4.0, 0.0, 21.0, h(8.0), 0.0),
    ];
    format!(
        r#"{{"interpolation": "hermite", "keys": [{}]}}"#,
        keys.join(", ")
    )
}

/// The crowd file: each path with three agents at `speed` 1, offsets −2, 0
/// and +2, from time 0, once; the examples' avenue and loop among them.
fn crowd_file(paths: &[(&str, String)]) -> String {
    let named: Vec<String> = paths.iter().map(|(n, c)| format!("{n:?}: {c}")).collect();
    let agents: Vec<String> = paths
        .iter()
        .flat_map(|(n, _)| {
            [-2.0, 0.0, 2.0].map(|d| format!(r#"{{"path": {n:?}, "speed": 1.0, "offset": {d:?}}}"#))
        })
        .collect();
    format!(
        r#"{{"version": 1, "paths": {{{}}}, "agents": [{}]}}"#,
        named.join(", "),
        agents.join(", ")
    )
}

fn shapes() -> Vec<(&'static str, String)> {
    vec![
        ("r3", arc(3.0, 3, [0.0, 0.0], 0.0, false)),
        ("r5", arc(5.0, 1, [0.0, 0.0], 0.0, false)),
        ("r10", arc(10.0, 2, [1.0, 2.0], 1.0, true)),
        ("r50", arc(50.0, 2, [0.0, 0.0], 0.3, false)),
        ("s", s_bend()),
        (
            "avenue",
            r#"{"interpolation": "catmull-rom", "keys": [{"t": 0, "v": [0, 0]}, {"t": 1, "v": [12, 2]}, {"t": 2, "v": [20, 10]}, {"t": 3, "v": [22, 24]}]}"#.into(),
        ),
        (
            "loop",
            r#"{"interpolation": "kochanek-bartels", "keys": [{"t": 0, "v": [30, 0]}, {"t": 1, "v": [40, 6], "tension": 0.2}, {"t": 2, "v": [34, 16]}, {"t": 3, "v": [26, 8], "bias": 0.3}, {"t": 4, "v": [30, 0]}]}"#.into(),
        ),
    ]
}

/// The positions of a crowd's agents at a time.
type Frame<'a> = Box<dyn Fn(f64) -> Vec<[f32; 4]> + 'a>;

/// Each device's positions of `c` at a time: the CPU mirror, and the GPU
/// (uploaded once) where there is one.
fn devices(c: &Crowd) -> Vec<(&'static str, Frame<'_>)> {
    let mut out: Vec<(&'static str, Frame<'_>)> =
        vec![("cpu", Box::new(|t| c.eval_cpu(t).unwrap().values))];
    if let Some(g) = gpu() {
        let up = g.upload_crowd(c).unwrap();
        out.push((
            "gpu",
            Box::new(move |t| g.read_instances(&g.crowd(&up, t).unwrap()).unwrap().values),
        ));
    }
    out
}

fn load() -> CrowdFile {
    parse_crowd(&crowd_file(&shapes())).unwrap()
}

#[test]
fn lane_agents_walk_at_their_own_speed_on_both_devices() {
    let cf = load();
    let c = &cf.crowd;
    let (mut worst_speed, mut control, mut worst_f64) = (0.0f64, f64::INFINITY, 0.0f64);
    let (mut s_control, mut narrow_speed) = (0.0f64, 0.0f64);
    let mut narrow_control = f64::INFINITY;
    let mut worst_dev = [0.0f64; 2];
    let mut worst_narrow = 0.0f64;
    for (i, a) in c.agents().iter().enumerate() {
        let path = &c.paths()[a.path as usize];
        let d = a.offset;
        let name = cf.paths[a.path as usize].as_str();
        // (only the examples' loop, at its tight turn, is too tight for ±2:
        // its inner lanes narrow there)
        let narrowed = c.lane_narrowest(i) != d;
        assert_eq!(narrowed, name == "loop" && d > 0.0, "agent {i}");
        let truth = Truth::narrowed(path, d, DVec3::Z, c.lanes()[a.path as usize].as_ref());
        // the agent's spatial speed: its lane's length over its duration
        let speed = truth.length() / a.duration;
        worst_speed = worst_speed.max((speed - 1.0).abs());
        if narrowed {
            narrow_speed = narrow_speed.max((speed - 1.0).abs());
            // negative control: without the lane's own length where it
            // narrows (`S − d Θ` alone), its sideways drift is left out
            let nodes = c.lanes()[a.path as usize].as_ref().unwrap();
            let without = nodes.lane_length(Truth::new(path).length(), d, 0.0);
            narrow_control = narrow_control.min((truth.length() / without - 1.0).abs());
        }
        if d != 0.0 && name.starts_with('r') {
            // negative control: the path's length over the same speed, as
            // before lanes, is off by the (1 − κ d) factor on the arcs
            let path_len = Truth::new(path).length();
            control = control.min((truth.length() / path_len - 1.0).abs());
        }
        if d != 0.0 && name == "s" {
            // and on the S-bend, whose lanes are as long as the path, the
            // old rule's positions (the path's pace, moved sideways) are off
            let on_path = Truth::new(path);
            let off = (1..8)
                .map(|k| {
                    let s = k as f64 / 8.0;
                    let t = on_path.t_of_s(s);
                    let v = inbetween::arclen::Path::velocity(path, t).truncate();
                    let n = DVec3::Z.cross(v).normalize();
                    let old = path.point(t) + (n * d).extend(0.0);
                    maxdiff(old, truth.point(s)) / truth.length()
                })
                .fold(0.0f64, f64::max);
            s_control = s_control.max(off);
        }
        // the f64 reference (the crate's lane by its own quadrature) and the
        // devices, against the truth along the whole walk
        for k in 0..=8 {
            let time = a.duration * k as f64 / 8.0;
            let want = truth.point(k as f64 / 8.0);
            let (p, _) = c.reference(i, time, None);
            worst_f64 = worst_f64.max(maxdiff(p, want) / truth.length());
        }
    }
    for (di, (dev, at)) in devices(c).into_iter().enumerate() {
        for (j, b) in c.agents().iter().enumerate() {
            let path = &c.paths()[b.path as usize];
            let truth = Truth::narrowed(
                path,
                b.offset,
                DVec3::Z,
                c.lanes()[b.path as usize].as_ref(),
            );
            let narrowed = c.lane_narrowest(j) != b.offset;
            for k in 0..=8 {
                let got = at(b.duration * k as f64 / 8.0);
                let want = truth.point(k as f64 / 8.0);
                let p = glam::Vec4::from_array(got[j]).as_dvec4();
                let e = maxdiff(p, want) / truth.length();
                worst_dev[di] = worst_dev[di].max(e);
                if narrowed {
                    worst_narrow = worst_narrow.max(e);
                }
                assert!(e <= 2e-6, "{dev}: agent {j} at {k}/8: {e:e}");
            }
        }
    }
    println!(
        "speed off by {worst_speed:.1e} ({narrow_speed:.1e} on narrowed lanes; without their own length where they narrow {narrow_control:.1e}); positions: f64 {worst_f64:.1e}, cpu {:.1e}, gpu {:.1e} ({worst_narrow:.1e} on narrowed lanes); the old rule's speed off by at least {control:.1e} on the arcs, its positions by {s_control:.1e} of L on the S-bend",
        worst_dev[0], worst_dev[1]
    );
    assert!(narrow_control > 1e-4, "negative control {narrow_control:e}");
    assert!(worst_speed <= 1e-5, "{worst_speed:e}");
    assert!(worst_f64 <= 1e-6, "{worst_f64:e}");
    assert!(control > 1e-2, "negative control {control:e}");
    assert!(
        s_control > 1e-2,
        "negative control on the S-bend {s_control:e}"
    );
}

/// A U-turn of radius 1 with agents 2 to its left (inside: the lane
/// would fold back) and 2 to its right: the inner offset is limited, and
/// on both devices no agent moves backwards along the path or heads away
/// from it; the limit is reported.
#[test]
fn a_lane_that_would_fold_is_limited_and_never_moves_backwards() {
    let u = arc(1.0, 2, [0.0, 0.0], 0.0, false);
    let cf = parse_crowd(&crowd_file(&[("u", u)])).unwrap();
    let c = &cf.crowd;
    let path = &c.paths()[0];
    let d: Vec<f64> = (0..3).map(|i| c.lane_narrowest(i)).collect();
    assert!(d[2] > 0.8 && d[2] < 0.95, "inside: {}", d[2]);
    assert_eq!(
        (d[0], d[1]),
        (-2.0, 0.0),
        "outside and on the path: as given"
    );
    // negative control: the unlimited inner lane p + 2 n runs backwards
    // through the turn (its speed factor 1 − 2 κ < 0)
    let q = |t: f64| {
        let v = path.velocity(t).truncate();
        path.point(t) + (DVec3::Z.cross(v).normalize() * 2.0).extend(0.0)
    };
    let back = (0..200).any(|k| {
        let t = 2.0 * k as f64 / 200.0;
        (q(t + 0.01) - q(t))
            .truncate()
            .dot(path.velocity(t).truncate())
            < 0.0
    });
    assert!(back, "the unlimited lane folds");
    // where along the path a point is: its nearest path point's time
    let n = 20_000;
    let dense: Vec<(f64, glam::DVec4)> = (0..=n)
        .map(|k| {
            let t = 2.0 * k as f64 / n as f64;
            (t, path.point(t))
        })
        .collect();
    let along = |p: glam::DVec4| {
        dense
            .iter()
            .min_by(|a, b| (a.1 - p).length().total_cmp(&(b.1 - p).length()))
            .unwrap()
            .0
    };
    for (dev, at) in devices(c) {
        for (i, b) in c.agents().iter().enumerate() {
            let mut last = -1.0;
            for k in 0..=40 {
                let got = at(b.duration * k as f64 / 40.0);
                let p = glam::Vec4::from_array(got[i]).as_dvec4();
                let t = along(p);
                assert!(
                    t >= last - 2.0 / n as f64,
                    "{dev}: agent {i} went back: {t} after {last}"
                );
                last = t;
            }
        }
        // every agent goes the way it heads: the heading is its lane's own
        // tangent, also where the lane narrows and drifts sideways (a
        // forward difference: the lane's narrowing bends at the grid times)
        let g = gpu().filter(|_| dev == "gpu");
        let up = g.as_ref().map(|g| g.upload_crowd(c).unwrap());
        let frames = |time: f64| match (&g, &up) {
            (Some(g), Some(up)) => g.read_instances(&g.crowd(up, time).unwrap()).unwrap(),
            _ => c.eval_cpu(time).unwrap(),
        };
        let (mut worst, mut control) = (1.0f64, 1.0f64);
        for (i, b) in c.agents().iter().enumerate() {
            for k in 1..40 {
                // (off the U's middle, where the lane has a corner)
                let (time, dt) = (b.duration * (k as f64 + 0.37) / 40.0, b.duration / 20000.0);
                let now = frames(time);
                let h = glam::Vec4::from_array(now.derivs[i]).as_dvec4();
                let (p0, p1) = (now.values[i], frames(time + dt).values[i]);
                let way = (glam::Vec4::from_array(p1) - glam::Vec4::from_array(p0)).as_dvec4();
                let cos = h.dot(way.normalize());
                worst = worst.min(cos);
                // headings stay within 90° of the path's tangent where they
                // are; the path's tangent itself is the negative control
                let tangent = path
                    .velocity(along(glam::Vec4::from_array(now.values[i]).as_dvec4()))
                    .normalize();
                assert!(h.dot(tangent) > 0.0, "{dev}: agent {i} heads {h}");
                control = control.min(tangent.dot(way.normalize()));
            }
        }
        let (worst, control) = (worst.acos().to_degrees(), control.acos().to_degrees());
        println!(
            "{dev}: headings within {worst:.1} degrees of the way the agents go (the path's tangent: {control:.1})"
        );
        assert!(worst < 2.0, "{dev}: {worst} degrees");
        assert!(control > 10.0, "{dev}: negative control {control} degrees");
    }
    // the report names the limited agent
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("u.json");
    std::fs::write(
        &file,
        crowd_file(&[("u", arc(1.0, 2, [0.0, 0.0], 0.0, false))]),
    )
    .unwrap();
    let out = bin()
        .args([
            "crowd",
            file.to_str().unwrap(),
            "--at",
            "0",
            "--verbose",
            "--device",
            "cpu",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("agent 2: offset 2 narrowed to 0."), "{err}");
    assert!(!err.contains("agent 0: offset"), "{err}");
}

/// An emitter's speeds are its agents' lane speeds: their mean and
/// spread are the drawn ones (with path speeds they would spread by the
/// lanes' (1 − d/R) on top).
#[test]
fn emitted_speeds_hold_on_their_lanes() {
    let text = format!(
        r#"{{"version": 1, "paths": {{"r5": {}}}, "emitters": [{{"path": "r5", "seed": 11, "count": 400, "speed": {{"normal": [1.4, 0.1]}}, "offset": {{"uniform": [-2, 2]}}}}]}}"#,
        arc(5.0, 2, [0.0, 0.0], 0.0, false)
    );
    let cf = parse_crowd(&text).unwrap();
    let c = &cf.crowd;
    let path = &c.paths()[0];
    let path_len = Truth::new(path).length();
    let (mut lane, mut old) = (vec![], vec![]);
    for (i, a) in c.agents().iter().enumerate() {
        let truth = Truth::narrowed(path, a.offset, DVec3::Z, c.lanes()[0].as_ref());
        lane.push(truth.length() / a.duration);
        // (negative control: the same durations from the path's length)
        old.push(lane[i] * truth.length() / path_len);
    }
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        (m, sd)
    };
    let (m, sd) = stats(&lane);
    let (_, old_sd) = stats(&old);
    println!("lane speeds: mean {m:.4}, sd {sd:.4}; with path lengths sd {old_sd:.3}");
    assert!((m - 1.4).abs() < 0.02, "{m}");
    assert!((sd - 0.1).abs() < 0.015, "{sd}");
    assert!(old_sd > 0.2, "negative control {old_sd}");
}

/// 3-D lanes about `up`: on a path in a plane across up the lane's length
/// is exact (its turning is the heading's angle about up); on one that
/// climbs while it turns it is right to first order in the offset
/// (measured here on a helix of slope 0.3: 2.2e-5 of L). Headings are
/// the lane's own tangent, which on the climbing helix is not the path's.
#[test]
fn three_d_lanes_turn_about_up() {
    let helix = |climb: f64| {
        let (r, h) = (6.0, 1.6568542494923806 * 6.0);
        let keys: Vec<String> = (0..=3)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_2;
                let (x, z) = (r * a.cos(), -r * a.sin());
                let (tx, tz) = (-a.sin() * h, -a.cos() * h);
                let y = climb * h * k as f64;
                let ty = climb * h;
                format!(r#"{{"t": {k}, "v": [{x:?}, {y:?}, {z:?}], "in": [{tx:?}, {ty:?}, {tz:?}], "out": [{tx:?}, {ty:?}, {tz:?}]}}"#)
            })
            .collect();
        format!(
            r#"{{"interpolation": "hermite", "keys": [{}]}}"#,
            keys.join(", ")
        )
    };
    // (position bound of L, heading bound in degrees: the climbing lane's
    // points are right to first order in d, and so are its headings)
    for (climb, bound, turn) in [(0.0, 2e-6, 1e-3), (0.3, 5e-5, 2e-2)] {
        let cf = parse_crowd(&crowd_file(&[("h", helix(climb))])).unwrap();
        let c = &cf.crowd;
        let path = &c.paths()[0];
        let mut worst = 0.0f64;
        for (dev, at) in devices(c) {
            for (j, b) in c.agents().iter().enumerate() {
                let truth = Truth::narrowed(path, b.offset, DVec3::Y, c.lanes()[0].as_ref());
                for k in 0..=8 {
                    let got = at(b.duration * k as f64 / 8.0);
                    let p = glam::Vec4::from_array(got[j]).as_dvec4();
                    let e = maxdiff(p, truth.point(k as f64 / 8.0)) / truth.length();
                    worst = worst.max(e);
                    assert!(
                        e <= bound,
                        "climb {climb}, {dev}: agent {j} at {k}/8: {e:e}"
                    );
                }
            }
        }
        // headings: the lane's own tangent (a central difference of the
        // truth's walk), not the path's, which climbs at another slope
        let (mut angle, mut control) = (0.0f64, 0.0f64);
        let g = gpu();
        let up = g.as_ref().map(|g| g.upload_crowd(c).unwrap());
        let dense: Vec<glam::DVec4> = (0..=20_000)
            .map(|k| path.point(3.0 * k as f64 / 20_000.0))
            .collect();
        for (j, b) in c.agents().iter().enumerate() {
            let truth = Truth::narrowed(path, b.offset, DVec3::Y, c.lanes()[0].as_ref());
            for k in 1..8 {
                let u = k as f64 / 8.0;
                let way = (truth.point(u + 1e-6) - truth.point(u - 1e-6)).normalize();
                let time = b.duration * u;
                let mut got = vec![c.eval_cpu(time).unwrap().derivs[j]];
                if let (Some(g), Some(up)) = (&g, &up) {
                    got.push(
                        g.read_instances(&g.crowd(up, time).unwrap())
                            .unwrap()
                            .derivs[j],
                    );
                }
                for h in got {
                    let h = glam::Vec4::from_array(h).as_dvec4();
                    angle = angle.max(between(h, way));
                }
                // the path's tangent where the agent is
                let p = truth.point(u);
                let near = (0..dense.len())
                    .min_by(|&a, &b| (dense[a] - p).length().total_cmp(&(dense[b] - p).length()))
                    .unwrap();
                let t = 3.0 * near as f64 / 20_000.0;
                control = control.max(between(path.velocity(t), way));
            }
        }
        let (angle, control) = (angle.to_degrees(), control.to_degrees());
        println!(
            "3-D lanes, climb {climb}: {worst:.1e} of L; headings within {angle:.1e} degrees of the lane's tangent (the path's: {control:.1e})"
        );
        assert!(angle <= turn, "climb {climb}: headings {angle} degrees off");
        if climb > 0.0 {
            assert!(control > 1.0, "negative control {control} degrees");
        }
    }
}

/// The angle in radians between two directions (by their chord: `acos` of
/// a dot product loses half its digits near 0).
fn between(a: glam::DVec4, b: glam::DVec4) -> f64 {
    2.0 * (0.5 * (a.normalize() - b.normalize()).length()).asin()
}
