//! The device-aware bake: every interpolant (global polynomials included)
//! and rotations, on the GPU and the CPU, against the f64 reference.

mod common;
use inbetween::bake::{BakeChannel, Baker, Device};
use inbetween::{Interpolation, RotationInterpolation, RotationKey, RotationTrack, Track};

fn tracks(seed: u64) -> Vec<Track> {
    let mut r = common::rng(seed);
    use rand::Rng;
    common::all_interpolations()
        .into_iter()
        .enumerate()
        .map(|(i, interp)| {
            let n = if interp.is_piecewise() { 7 } else { 5 };
            let scale = r.random_range(0.5..50.0);
            let t = common::rtrack(&mut r, interp, n, 1 + i % 4, scale);
            let name = format!("c{i}");
            Track::new(&name, t.keys().to_vec(), interp).unwrap()
        })
        .collect()
}

fn rotation() -> RotationTrack {
    let keys = (0..5)
        .map(|i| {
            let a = i as f64 * 0.7;
            RotationKey::new(
                i as f64 * 0.6,
                glam::DQuat::from_euler(glam::EulerRot::XYZ, a, 0.3 * a, -0.2 * a),
            )
        })
        .collect();
    RotationTrack::new("turn", keys, RotationInterpolation::Squad).unwrap()
}

/// Worst value error relative to each track's extent and worst rotation
/// angle, of `baked` against the f64 reference of `reference`.
fn worst(baker: &Baker, reference: &[Track], rot: &RotationTrack, times: &[f64]) -> (f64, f64) {
    let baked = baker.bake(times, true).unwrap();
    let (mut wv, mut wa) = (0.0f64, 0.0f64);
    for (k, &t) in times.iter().enumerate() {
        for tr in reference {
            let c = baked.channel(tr.name()).unwrap();
            let want = tr.eval_full(t).value;
            for (i, &x) in c.value(k).iter().enumerate() {
                wv = wv.max((x as f64 - want[i]).abs() / tr.extent().max(1e-300));
            }
        }
        let q = baked.channel("turn").unwrap().value(k);
        let got = glam::DQuat::from_xyzw(q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64);
        // the angle of the relative rotation, well conditioned near 0
        let rel = got.normalize() * rot.eval_full(t).q.inverse();
        wa = wa.max(2.0 * rel.xyz().length().atan2(rel.w.abs()));
    }
    (wv, wa)
}

#[test]
fn one_bake_for_every_channel_on_either_device() {
    let ts = tracks(404);
    let rot = rotation();
    let times: Vec<f64> = (0..=300).map(|i| -6.0 + 18.0 * i as f64 / 300.0).collect();
    let channels = || {
        let mut c: Vec<BakeChannel> = ts.iter().map(BakeChannel::track).collect();
        c.push(BakeChannel::rotation(&rot));
        c
    };
    // the CPU: the f64 reference rounded to f32, exactly
    let cpu = Baker::new(channels(), Device::Cpu).unwrap();
    assert!(cpu.cpu_only().is_empty());
    let baked = cpu.bake(&times, true).unwrap();
    for (k, &t) in times.iter().enumerate() {
        for tr in &ts {
            let e = tr.eval_full(t);
            let c = baked.channel(tr.name()).unwrap();
            assert_eq!(c.value(k), &e.value.as_vec4().to_array()[..tr.dim()]);
            assert_eq!(c.derivative(k), &e.d1.as_vec4().to_array()[..tr.dim()]);
        }
    }
    let (wv, wa) = worst(&cpu, &ts, &rot, &times);
    assert!(wv < 1e-7 && wa < 1e-6, "{wv:e} {wa:e}");
    let Some(gpu) = common::gpu() else { return };
    let g = Baker::new(channels(), Device::Gpu(&gpu)).unwrap();
    // the three global polynomials run on the CPU by themselves
    assert_eq!(g.cpu_only().len(), 3, "{:?}", g.cpu_only());
    let (wv, wa) = worst(&g, &ts, &rot, &times);
    println!("bake on the GPU: values {wv:.1e} of the extent, rotation {wa:.1e} rad");
    assert!(wv < 4e-6 && wa < 1e-6, "{wv:e} {wa:e}");
    // negative control: the same bake against perturbed references fails
    let moved = common::perturbed(&ts);
    let (pv, _) = worst(&g, &moved, &rot, &times);
    assert!(pv > 4e-6, "the comparison must see a moved key ({pv:e})");
}

/// A GPU bake of more queries than one submission holds (2²² tracks ×
/// times) goes in stretches of times: every entry as the f64 reference
/// has it, and those around the seam bit for bit as a bake of those times
/// alone (2 × 10⁸ times once aborted for the 6.4 GB of queries at once).
#[test]
fn long_gpu_bakes_go_in_stretches_and_agree_across_the_seam() {
    let Some(gpu) = common::gpu() else { return };
    let ts: Vec<Track> = tracks(405)
        .into_iter()
        .filter(|t| t.interpolation().is_piecewise() && t.interpolation() != Interpolation::Step)
        .take(3)
        .collect();
    let n = 1_500_000;
    // (inside every track's keys, where no extrapolation holds it still)
    let lo = ts.iter().map(|t| t.range().0).fold(f64::MIN, f64::max);
    let hi = ts.iter().map(|t| t.range().1).fold(f64::MAX, f64::min);
    assert!(hi > lo);
    let times: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect();
    let baker = || {
        Baker::new(
            ts.iter().map(BakeChannel::track).collect(),
            Device::Gpu(&gpu),
        )
        .unwrap()
    };
    let b = baker();
    let all = b.bake(&times, false).unwrap();
    let mut worst = 0.0f64;
    for tr in &ts {
        let c = all.channel(tr.name()).unwrap();
        for (k, &t) in times.iter().enumerate().step_by(7) {
            let want = tr.eval_full(t).value;
            for (i, &x) in c.value(k).iter().enumerate() {
                worst = worst.max((x as f64 - want[i]).abs() / tr.extent().max(1e-300));
            }
        }
    }
    assert!(worst < 4e-6, "{worst:e}");
    let seam = (1 << 22) / ts.len();
    let near = &times[seam - 40..seam + 40];
    let alone = b.bake(near, false).unwrap();
    let shifted: Vec<f64> = near.iter().map(|t| t + 1e-3 * (hi - lo)).collect();
    let later = b.bake(&shifted, false).unwrap();
    for tr in &ts {
        let (c, a) = (
            all.channel(tr.name()).unwrap(),
            alone.channel(tr.name()).unwrap(),
        );
        for k in 0..near.len() {
            assert_eq!(c.value(seam - 40 + k), a.value(k), "{} at {k}", tr.name());
        }
        // negative control: times a thousandth of the range later give
        // other values
        let moved = (0..near.len())
            .filter(|&k| c.value(seam - 40 + k) != later.channel(tr.name()).unwrap().value(k))
            .count();
        assert!(moved > near.len() / 2, "{}: {moved}", tr.name());
    }
}
