//! The grid workload (f64 reference, fast path, the GPU in both mappings
//! and its store-only ceiling) and the CPU peers on the same inputs
//! (`splines`, kurbo).

use super::row::{Bench, Row, best};
use glam::Vec4;
use inbetween::arclen;
use inbetween::cpu::fast::{FastBatch, Threads, simd_variant};
use inbetween::gpu::Mapping;
use inbetween::segment::CubicSegment;
use inbetween::workloads;
use inbetween::{Batch, Interpolation, Key, Result, Track};
use kurbo::{ParamCurve, ParamCurveArclen};
use std::hint::black_box;

/// Workload: the grid: Catmull-Rom tracks, 3D, 16 keys; f64 reference, fast path, GPU.
pub(super) fn grid(b: &mut Bench) -> Result<()> {
    let Bench {
        quick,
        n_tracks,
        samples,
        threads,
        evals,
        ref cr,
        ref fast,
        ref mut gpu,
        ref mut gpu_copy,
        ref mut gpu_ceiling,
        ref mut rows,
        ..
    } = *b;
    // grid evaluation of Catmull-Rom tracks, 3D, 16 keys
    let mut out = vec![Vec4::ZERO; n_tracks * samples];
    let sub = (n_tracks / 50).max(1);
    let s = best(2, || {
        let mut acc = 0.0;
        for t in &cr[..sub] {
            let (t0, tn) = t.range();
            for k in 0..samples {
                acc += t.eval(t0 + (tn - t0) * k as f64 / (samples - 1) as f64).x;
            }
        }
        black_box(acc);
    });
    rows.push(
        Row::new(
            "grid",
            "cpu-reference (f64, 1 thread)",
            (sub * samples) as f64,
            s,
            32.0,
        )
        .note(format!("{sub} tracks")),
    );
    let s = best(3, || {
        fast.grid_into(samples, &mut out, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "grid",
        format!("cpu-fast (1 thread, {})", simd_variant()),
        evals,
        s,
        16.0,
    ));
    let s = best(5, || {
        fast.grid_into(samples, &mut out, Threads::All)
            .expect("grid")
    });
    rows.push(Row::new(
        "grid",
        format!("cpu-fast ({threads} threads, {})", simd_variant()),
        evals,
        s,
        16.0,
    ));
    if let Ok(g) = gpu {
        *gpu_copy = Some(g.copy_bandwidth(if quick { 128 << 20 } else { 1 << 30 }, 3)?);
        // the adapter's own ceiling: the grid's stores, nothing read
        let ceiling = g.time_store_only(n_tracks, samples, 3)?;
        let secs = ceiling.kernel_s.unwrap_or(ceiling.wall_s);
        *gpu_ceiling = Some(evals * 16.0 / secs);
        rows.push(
            Row::new("grid", "gpu store-only ceiling (kernel)", evals, secs, 16.0)
                .note("writes the grid's results, reads nothing"),
        );
        let batch = Batch::from_tracks(cr)?;
        let up = g.upload(&batch)?;
        let chosen = g.mapping();
        let other = match chosen {
            Mapping::Runs => Mapping::Lanes,
            Mapping::Lanes => Mapping::Runs,
        };
        for mapping in [chosen, other] {
            g.set_mapping(mapping);
            let timing = g.time_grid(&up, samples, 3)?;
            let which = if mapping == chosen {
                "this adapter's"
            } else {
                "the other"
            };
            rows.push(
                Row::new(
                    "grid",
                    format!("gpu kernel, {mapping:?} mapping (kernel)"),
                    evals,
                    timing.kernel_s.unwrap_or(timing.wall_s),
                    16.0,
                )
                .note(format!("{which} mapping")),
            );
        }
        g.set_mapping(chosen);
        let timing = g.time_grid(&up, samples, 3)?;
        rows.push(Row::new(
            "grid",
            "gpu dispatch (wall, submit to done)",
            evals,
            timing.wall_s,
            16.0,
        ));
        let s = best(2, || {
            let up = g.upload(&batch).expect("upload");
            let o = g.grid(&up, samples, false).expect("grid");
            black_box(g.read(&o).expect("read"));
        });
        rows.push(Row::new(
            "grid",
            "gpu end to end (upload, dispatch, readback)",
            evals,
            s,
            16.0,
        ));
    }
    Ok(())
}

/// Workload: 1-D Catmull-Rom and Bezier keys against `splines`.
pub(super) fn peers_1d(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref cr,
        ref mut rows,
        ..
    } = *b;
    // peers, one thread, on the same inputs
    let peer_tracks = n_tracks / 4;
    let one_d = workloads::x_tracks(&cr[..peer_tracks]);
    let fast1 = FastBatch::from_tracks(&one_d)?;
    let mut out1 = vec![Vec4::ZERO; peer_tracks * samples];
    let pe = (peer_tracks * samples) as f64;
    let s = best(3, || {
        fast1
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "catmull-rom 1D",
        format!("cpu-fast (1 thread, {})", simd_variant()),
        pe,
        s,
        16.0,
    ));
    let splines = workloads::splines_catmull_rom(&one_d);
    let s = best(3, || {
        black_box(workloads::splines_grid(&splines, &one_d, samples));
    });
    rows.push(Row::new(
        "catmull-rom 1D",
        "splines 5 (clamped_sample)",
        pe,
        s,
        4.0,
    ));
    // Bezier keys, 1D
    let bz: Vec<Track> = one_d
        .iter()
        .map(|t| {
            let k = t
                .keys()
                .iter()
                .map(|k| Key::new(k.t, k.v.x).with_in_out(k.v.x - 0.5, k.v.x + 0.5))
                .collect();
            Track::new(t.name(), k, Interpolation::Bezier).expect("valid")
        })
        .collect();
    let fastb = FastBatch::from_tracks(&bz)?;
    let s = best(3, || {
        fastb
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "bezier 1D",
        format!("cpu-fast (1 thread, {})", simd_variant()),
        pe,
        s,
        16.0,
    ));
    let sb = workloads::splines_of(&bz, |k| splines::Interpolation::Bezier(k.v.x as f32 + 0.5));
    let s = best(3, || {
        black_box(workloads::splines_grid(&sb, &bz, samples));
    });
    rows.push(Row::new(
        "bezier 1D",
        "splines 5 (clamped_sample)",
        pe,
        s,
        4.0,
    ));
    Ok(())
}

/// Workload: cubic Beziers in 2D against kurbo: evaluation and arc length.
pub(super) fn cubics_2d(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref mut rows,
        ..
    } = *b;
    // one cubic Bezier per track, 2D: kurbo's CubicBez::eval
    let peer_tracks = n_tracks / 4;
    let mut out1 = vec![Vec4::ZERO; peer_tracks * samples];
    let pe = (peer_tracks * samples) as f64;
    let cubics = workloads::cubics(peer_tracks, 3);
    let cubic_tracks = workloads::cubic_tracks(&cubics);
    let fastc = FastBatch::from_tracks(&cubic_tracks)?;
    let s = best(3, || {
        fastc
            .grid_into(samples, &mut out1, Threads::One)
            .expect("grid")
    });
    rows.push(Row::new(
        "cubic bezier 2D",
        format!("cpu-fast (1 thread, {})", simd_variant()),
        pe,
        s,
        16.0,
    ));
    let kb = workloads::kurbo_cubics(&cubics);
    let mut points = vec![kurbo::Point::ZERO; peer_tracks * samples];
    let s = best(3, || {
        for (c, row) in kb.iter().zip(points.chunks_mut(samples)) {
            for (k, o) in row.iter_mut().enumerate() {
                *o = c.eval(k as f64 / (samples - 1) as f64);
            }
        }
        black_box(&points);
    });
    rows.push(Row::new(
        "cubic bezier 2D",
        "kurbo 0.13 CubicBez::eval (f64)",
        pe,
        s,
        16.0,
    ));

    // arc length at equal accuracy: one curve at a time, the batch entry,
    // and kurbo, on the same cubics, 20,000 of them (on a few hundred
    // curves measured again and again the branch predictor learns each
    // curve's path through kurbo's recursion)
    let cubics = workloads::cubics((2 * n_tracks).clamp(1, 20_000), 3);
    let curves = &workloads::cubic_tracks(&cubics);
    let kb = workloads::kurbo_cubics(&cubics);
    let ncurves = curves.len() as f64;
    let segs: Vec<CubicSegment> = cubics
        .iter()
        .map(|c| CubicSegment::from_bezier(0.0, 1.0, c.map(|p| p.extend(0.0).extend(0.0))))
        .collect();
    let mut lengths = vec![0.0; segs.len()];
    for (acc, name) in [(1e-6, "arc length 1e-6"), (1e-9, "arc length 1e-9")] {
        let s = best(3, || {
            black_box(curves.iter().map(|c| arclen::length(c, acc)).sum::<f64>());
        });
        rows.push(
            Row::new(name, "inbetween arclen::length (1 thread)", ncurves, s, 8.0).note("curves/s"),
        );
        let s = best(3, || {
            arclen::lengths(&segs, acc, &mut lengths);
            black_box(&lengths);
        });
        rows.push(
            Row::new(
                name,
                "inbetween arclen::lengths, batch (1 thread)",
                ncurves,
                s,
                8.0,
            )
            .note("curves/s"),
        );
        let s = best(3, || {
            black_box(
                kb[..curves.len()]
                    .iter()
                    .map(|c| c.arclen(acc))
                    .sum::<f64>(),
            );
        });
        rows.push(Row::new(name, "kurbo 0.13 arclen", ncurves, s, 8.0).note("curves/s"));
    }
    Ok(())
}
