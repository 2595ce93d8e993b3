//! Numeric edge cases, GPU faults and thread safety.

mod common;
use common::*;
use glam::{DVec2, DVec4};
use inbetween::arclen::{self, ArcTable};
use inbetween::gpu::{ChunkLimits, Gpu};
use inbetween::velocity::{Profile, motion};
use inbetween::{Batch, Error, Interpolation, Key, Query, Track};
use rand::Rng;
use std::sync::Arc;

#[test]
fn keys_a_nanosecond_apart() {
    let pairs: Vec<(f64, f64)> = (0..50)
        .map(|i| (5.0 + i as f64 * 1e-9, (i as f64 * 0.3).sin()))
        .collect();
    let t = Track::from_pairs("fast", &pairs, Interpolation::CatmullRom).unwrap();
    for &(tk, v) in &pairs {
        assert!((t.eval(tk).x - v).abs() < 1e-12);
    }
    let d = t.eval_full(5.0 + 10.5e-9).d1.x;
    assert!(
        d.is_finite() && d.abs() > 1e6,
        "slopes per second are huge: {d}"
    );
    let b = Batch::from_tracks([&t]).unwrap();
    let qs: Vec<Query> = (0..200)
        .map(|i| Query {
            track: 0,
            t: 5.0 + i as f64 * 0.245e-9,
        })
        .collect();
    let out = inbetween::cpu::eval::queries(&b, &qs, false).unwrap();
    let at: Vec<(usize, f64)> = qs.iter().map(|q| (0, q.t)).collect();
    let (w, _) = worst(&out, std::slice::from_ref(&t), &at);
    assert!(w <= GPU_TOL, "{w:e}");
    if let Some(gpu) = gpu() {
        let up = gpu.upload(&b).unwrap();
        let g = gpu.read(&gpu.queries(&up, &qs, false).unwrap()).unwrap();
        let (w, _) = worst(&g, &[t], &at);
        assert!(w <= GPU_TOL, "gpu: {w:e}");
    }
}

#[test]
fn a_million_keys_in_one_track() {
    let n = 1_000_000;
    let keys: Vec<Key> = (0..n)
        .map(|i| {
            Key::new(
                i as f64 * 0.01,
                DVec2::new((i as f64 * 0.001).sin(), i as f64 * 1e-3),
            )
        })
        .collect();
    let t = Track::new("long", keys, Interpolation::CatmullRom).unwrap();
    assert_eq!(t.segments().len(), n - 1);
    let mut r = rng(70);
    let b = Batch::from_tracks([&t]).unwrap();
    let qs: Vec<Query> = (0..20_000)
        .map(|_| Query {
            track: 0,
            t: r.random_range(0.0..(n - 1) as f64 * 0.01),
        })
        .collect();
    let at: Vec<(usize, f64)> = qs.iter().map(|q| (0, q.t)).collect();
    let cpu = inbetween::cpu::eval::queries(&b, &qs, false).unwrap();
    let tracks = [t];
    assert!(worst(&cpu, &tracks, &at).0 <= GPU_TOL);
    if let Some(gpu) = gpu() {
        let up = gpu.upload(&b).unwrap();
        let g = gpu.read(&gpu.queries(&up, &qs, false).unwrap()).unwrap();
        let (w, _) = worst(&g, &tracks, &at);
        println!("a million keys: gpu within {w:.2e}");
        assert!(w <= GPU_TOL, "{w:e}");
    }
}

#[test]
fn values_near_f32_max_are_reported_not_turned_into_inf() {
    let t = Track::from_pairs(
        "big",
        &[(0.0, 3.0e38), (1.0, -3.0e38), (2.0, 3.0e38)],
        Interpolation::CatmullRom,
    )
    .unwrap();
    // f64 evaluation is fine
    assert!(t.eval(0.5).x.is_finite());
    // the f32 paths cannot hold the Bezier control points: an error names the channel
    let e = Batch::from_tracks([&t]).unwrap_err();
    assert!(
        matches!(&e, Error::NonFinite { at, .. } if at.channel == "big"),
        "{e}"
    );
    assert!(inbetween::cpu::fast::FastBatch::from_tracks([&t]).is_err());
}

#[test]
fn zero_length_segments_and_curves() {
    let p = DVec2::new(1.0, -2.0);
    let t = Track::from_pairs(
        "still",
        &[(0.0, p), (1.0, p), (2.0, p), (3.0, DVec2::new(2.0, -2.0))],
        Interpolation::Linear,
    )
    .unwrap();
    let tab = ArcTable::uniform(&t, 30);
    assert!((tab.length() - 1.0).abs() < 1e-12);
    // zero-length stretch: constant speed jumps straight over it, nothing divides by zero
    for i in 0..=20 {
        let (pos, vel) = motion(&t, &tab, &Profile::Constant, i as f64 / 20.0, 3);
        assert!(pos.is_finite() && vel.is_finite());
        assert!((pos.x - (1.0 + i as f64 / 20.0)).abs() < 1e-9, "{pos:?}");
    }
    let still =
        Track::from_pairs("point", &[(0.0, p), (1.0, p)], Interpolation::CatmullRom).unwrap();
    assert_eq!(arclen::length(&still, 1e-9), 0.0);
    let table = ArcTable::adaptive(&still, inbetween::Adaptive::new(1e-9));
    let (pos, vel) = motion(&still, &table, &Profile::EaseInOutSine, 0.4, 2);
    assert_eq!((pos, vel), (DVec4::new(1.0, -2.0, 0.0, 0.0), DVec4::ZERO));
}

#[test]
fn cusps_in_inverse_arc_length() {
    // p'(1/2) is 3/4 (x3 + x2 - x1 - x0): zero for x2 - x1 = x0 - x3, a
    // cusp where the curve turns back on itself
    let k0 = Key::new(0.0, DVec2::new(0.0, 0.0)).with_out(DVec2::new(3.0, 1.0));
    let k1 = Key::new(1.0, DVec2::new(0.0, 1.0)).with_in(DVec2::new(3.0, 0.0));
    let t = Track::new("cusp", vec![k0, k1], Interpolation::Bezier).unwrap();
    let v = inbetween::arclen::Path::velocity(&t, 0.5);
    assert!(v.length() < 1e-12, "a cusp at u = 0.5: {v:?}");
    let exact = arclen::length(&t, 1e-10);
    let tab = ArcTable::quadrature(&t, 16, 1e-11);
    for i in 0..=40 {
        let s = i as f64 / 40.0;
        let tt = tab.t_of_s_newton(&t, s, 8);
        assert!(tt.is_finite() && (0.0..=1.0).contains(&tt));
        let got = arclen::length_between(&t, 0.0, tt, 1e-11) / exact;
        assert!((got - s).abs() < 1e-6, "s = {s}: {got}");
    }
}

#[test]
fn gpu_faults_are_errors_and_a_new_context_works() {
    let Some(mut gpu) = gpu() else { return };
    let t = Track::from_pairs("x", &[(0.0, 0.0), (1.0, 1.0)], Interpolation::Linear).unwrap();
    let b = Batch::from_tracks([&t]).unwrap();
    // more output than allowed: refused before anything is allocated
    gpu.set_chunk_limits(ChunkLimits {
        max_output_bytes: 1 << 20,
        ..gpu.chunk_limits()
    });
    let up = gpu.upload(&b).unwrap();
    let e = gpu
        .grid(&up, 1 << 20, false)
        .err()
        .expect("16 MiB of output is over the 1 MiB limit");
    assert!(matches!(e, Error::OutOfMemory(_)), "{e}");
    // the device lost mid-batch
    gpu.device().destroy();
    let r = gpu.grid(&up, 10, false).and_then(|o| gpu.read(&o));
    assert!(
        matches!(r, Err(Error::Gpu(_))),
        "a lost device is an error: {:?}",
        r.map(|s| s.values.len())
    );
    let again = Gpu::new().expect("a new context after a lost device");
    let up = again.upload(&b).unwrap();
    let out = again.read(&again.grid(&up, 3, false).unwrap()).unwrap();
    assert_eq!(out.values[2], [1.0, 0.0, 0.0, 0.0]);
}

#[test]
fn shared_across_threads() {
    fn is_send_sync<T: Send + Sync>() {}
    is_send_sync::<Track>();
    is_send_sync::<Batch>();
    is_send_sync::<inbetween::crowd::Crowd>();
    is_send_sync::<Gpu>();
    is_send_sync::<inbetween::gpu::GpuBatch>();
    is_send_sync::<inbetween::gpu::GpuOutput>();
    let mut r = rng(71);
    let tracks = gpu_tracks(&mut r, Interpolation::CatmullRom, 50, 10);
    let batch = Arc::new(Batch::from_tracks(&tracks).unwrap());
    let tracks = Arc::new(tracks);
    let gpu = gpu().map(Arc::new);
    let up = gpu.as_ref().map(|g| Arc::new(g.upload(&batch).unwrap()));
    let handles: Vec<_> = (0..4)
        .map(|i| {
            let (batch, tracks, gpu, up) = (batch.clone(), tracks.clone(), gpu.clone(), up.clone());
            std::thread::spawn(move || {
                let qs: Vec<Query> = (0..500)
                    .map(|k| Query {
                        track: ((k * 7 + i) % 50) as u32,
                        t: k as f64 * 0.01,
                    })
                    .collect();
                let at: Vec<(usize, f64)> = qs.iter().map(|q| (q.track as usize, q.t)).collect();
                let cpu = inbetween::cpu::eval::queries(&batch, &qs, false).unwrap();
                assert!(worst(&cpu, &tracks, &at).0 <= GPU_TOL);
                if let (Some(g), Some(u)) = (gpu, up) {
                    let out = g.read(&g.queries(&u, &qs, false).unwrap()).unwrap();
                    assert!(worst(&out, &tracks, &at).0 <= GPU_TOL);
                }
                let v: DVec4 = tracks[i].eval(0.3);
                v
            })
        })
        .collect();
    for h in handles {
        assert!(h.join().unwrap().is_finite());
    }
}

#[test]
fn error_kinds_group_the_variants_and_reach_the_track_error_inside_a_file() {
    use inbetween::ErrorKind;
    // A key out of order inside a file: a File error whose track error
    // names the channel and key.
    let src = r#"{"channels": {"x": {"interpolation": "linear",
        "keys": [{"t": 0, "v": 0}, {"t": 2, "v": 1}, {"t": 1, "v": 2}]}}}"#;
    let e = inbetween::json::parse("bad.json", src).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::File, "{e}");
    let inner = e.track_error().expect("the track error is kept");
    assert_eq!(inner.kind(), ErrorKind::Track);
    let at = inner.at().expect("it names where");
    assert_eq!((at.channel.as_str(), at.key), ("x", Some(2)));
    assert!(
        std::error::Error::source(&e).is_some(),
        "the cause chain is kept"
    );

    // The same mistake straight from the API is a Track error.
    let keys = vec![Key::new(0.0, 0.0), Key::new(2.0, 1.0), Key::new(1.0, 2.0)];
    let e = Track::new("x", keys, Interpolation::Linear).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Track);
    assert_eq!(e.track_error(), Some(&e));

    // A missing file is Io, with the io::Error as its source.
    let e = inbetween::json::load(std::path::Path::new("/nonexistent/x.json")).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert!(e.track_error().is_none());
    let src = std::error::Error::source(&e).expect("io source");
    assert!(src.to_string().contains("No such file"), "{src}");

    // Negative control: a query error is neither a track nor a file error.
    let t = Track::from_pairs("x", &[(0.0, 0.0), (1.0, 1.0)], Interpolation::Linear).unwrap();
    let b = Batch::from_tracks([&t]).unwrap();
    let e = inbetween::cpu::eval::queries(&b, &[Query { track: 3, t: 0.0 }], false).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Query, "{e}");
    assert!(e.track_error().is_none());
}
