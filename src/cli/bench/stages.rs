//! The GPU stages past the grid against their CPU mirrors: queries,
//! arc-length tables, constant-speed crowds (and a frame's host cost),
//! rotations.

use super::row::{Bench, Row, best};
use glam::Vec4;
use inbetween::cpu::fast::{Threads, simd_variant};
use inbetween::gpu::Gpu;
use inbetween::{Batch, Query, Result, workloads};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// Workload: queries: each (track, time) its own.
pub(super) fn queries(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        threads,
        ref cr,
        ref fast,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    // crowd queries: each (track, time) its own
    let nq = n_tracks * samples / 10;
    let mut r = ChaCha8Rng::seed_from_u64(4);
    let queries: Vec<Query> = (0..nq)
        .map(|_| {
            let j = r.random_range(0..n_tracks);
            let (t0, tn) = cr[j].range();
            Query {
                track: j as u32,
                t: r.random_range(t0..tn),
            }
        })
        .collect();
    let packed = fast.batch.pack_queries(&queries)?;
    let mut qout = vec![Vec4::ZERO; nq];
    let s = best(3, || fast.queries_into(&packed, &mut qout, Threads::One));
    rows.push(Row::new(
        "queries",
        "cpu-fast (1 thread)",
        nq as f64,
        s,
        32.0,
    ));
    let s = best(3, || fast.queries_into(&packed, &mut qout, Threads::All));
    rows.push(Row::new(
        "queries",
        format!("cpu-fast ({threads} threads)"),
        nq as f64,
        s,
        32.0,
    ));
    if let Ok(g) = &gpu {
        let up = g.upload(&Batch::from_tracks(cr)?)?;
        let s = best(2, || {
            black_box(
                g.read(&g.queries(&up, &queries, false).expect("queries"))
                    .expect("read"),
            );
        });
        rows.push(Row::new(
            "queries",
            "gpu (pack, upload, dispatch, readback)",
            nq as f64,
            s,
            32.0,
        ));
    }
    Ok(())
}

/// Workload: arc-length tables and a constant-speed crowd.
pub(super) fn velocity(b: &mut Bench) -> Result<()> {
    let Bench {
        quick,
        n_tracks,
        samples,
        threads,
        ref cr,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    table_rows(tables_of(cr, n_tracks), threads, gpu, rows)?;
    // the bench's crowd and the demo's (`inbetween crowd` defaults) side by side
    let nq = n_tracks * samples / 10;
    for (agents, label) in [(nq / 4, "bench"), (100_000, "demo")] {
        let crowd = crate::cli::demo::demo_crowd(agents, 1000)?;
        crowd_rows(&crowd, label, threads, gpu, rows)?;
    }
    if let Ok(g) = &gpu {
        host_cost_rows(g, quick, rows)?;
        drawn_rows(g, rows)?;
    }
    Ok(())
}

/// The tracks of the arc-length table rows: a quarter of the grid's.
fn tables_of(cr: &[inbetween::Track], n_tracks: usize) -> &[inbetween::Track] {
    &cr[..(n_tracks / 4).max(1)]
}

/// Arc-length tables of `tab_tracks` (K = 256): the CPU mirror on one and
/// all threads, the GPU built and read back.
fn table_rows(
    tab_tracks: &[inbetween::Track],
    threads: usize,
    gpu: &Result<Gpu>,
    rows: &mut Vec<Row>,
) -> Result<()> {
    let k = 256;
    let tb = Batch::from_tracks(tab_tracks)?;
    let te = (tab_tracks.len() * (k + 1)) as f64;
    let s = best(2, || {
        black_box(inbetween::cpu::arclen::tables(&tb, k).expect("tables"));
    });
    rows.push(
        Row::new(
            "arc-length tables",
            format!("cpu mirror (1 thread, {})", simd_variant()),
            te,
            s,
            4.0,
        )
        .note(format!("K = {k}, entries/s")),
    );
    let s = best(2, || {
        black_box(inbetween::cpu::arclen::tables_threads(&tb, k, Threads::All).expect("tables"));
    });
    rows.push(
        Row::new(
            "arc-length tables",
            format!("cpu mirror ({threads} threads, {})", simd_variant()),
            te,
            s,
            4.0,
        )
        .note(format!("K = {k}, entries/s")),
    );
    if let Ok(g) = &gpu {
        let up = g.upload(&tb)?;
        let s = best(2, || {
            let t = g.build_tables(&up, k).expect("tables");
            black_box(g.read_tables(&t).expect("read"));
        });
        rows.push(
            Row::new("arc-length tables", "gpu (build and read back)", te, s, 4.0)
                .note(format!("K = {k}, entries/s")),
        );
    }
    Ok(())
}

/// The per-frame host cost of a crowd frame that stays on the GPU: the
/// host's time in encode_frame and submit (the GPU's work is waited for
/// outside it), which should not grow with the agents.
fn host_cost_rows(g: &Gpu, quick: bool, rows: &mut Vec<Row>) -> Result<()> {
    let sizes: &[(usize, usize)] = if quick {
        &[(1000, 50), (100_000, 5)]
    } else {
        &[(1000, 200), (100_000, 40), (1_000_000, 8)]
    };
    for &(agents, frames) in sizes {
        let crowd = crate::cli::demo::demo_crowd(agents, 100)?;
        let mut up = g.upload_crowd(&crowd)?;
        g.crowd_frame(&mut up, 0.0)?;
        g.wait()?;
        let (mut encode, mut submit) = (0.0, 0.0);
        for f in 0..frames {
            let t = Instant::now();
            let mut enc = g.device().create_command_encoder(&Default::default());
            g.encode_frame(&mut up, &mut enc, f as f64 / 60.0)?;
            let commands = enc.finish();
            let t2 = Instant::now();
            g.queue().submit([commands]);
            submit += t2.elapsed().as_secs_f64();
            encode += (t2 - t).as_secs_f64();
            g.wait()?;
        }
        let ms = |s: f64| s / frames as f64 * 1e3;
        rows.push(
            Row::new(
                "crowd frame host cost",
                format!("gpu encode_frame + submit, {agents} agents, no readback"),
                frames as f64,
                encode + submit,
                0.0,
            )
            .note(format!(
                "{:.3} ms a frame on the host: encode_frame {:.3}, queue.submit {:.3}",
                ms(encode + submit),
                ms(encode),
                ms(submit)
            )),
        );
    }
    Ok(())
}

/// A frame drawn (inbetween::render, 640 x 360, from the instance buffer)
/// against the frame alone, each waited for.
fn drawn_rows(g: &Gpu, rows: &mut Vec<Row>) -> Result<()> {
    let crowd = crate::cli::demo::demo_crowd(100_000, 1000)?;
    let mut up = g.upload_crowd(&crowd)?;
    let r = inbetween::render::Renderer::new(g, &crowd, inbetween::render::View::new(640, 360))?;
    let frame = |up: &mut inbetween::gpu::GpuCrowd, draw: bool| {
        let mut enc = g.device().create_command_encoder(&Default::default());
        g.encode_frame(up, &mut enc, 1.0).expect("crowd");
        if draw {
            r.draw(&mut enc, up.instances().expect("instances"));
        }
        g.queue().submit([enc.finish()]);
        g.wait().expect("wait");
    };
    frame(&mut up, true);
    let note = "100,000 agents, 640 x 360, frames/s (submit to done)";
    let alone = best(3, || frame(&mut up, false));
    rows.push(Row::new("crowd drawn", "gpu frame alone", 1.0, alone, 0.0).note(note));
    let drawn = best(3, || frame(&mut up, true));
    rows.push(
        Row::new(
            "crowd drawn",
            "gpu frame + draw (one submission)",
            1.0,
            drawn,
            0.0,
        )
        .note(format!("{note}; {:.2}x the frame alone", drawn / alone)),
    );
    Ok(())
}

/// The rows of one crowd: the CPU mirror on one and all threads, and on
/// the GPU new buffers per frame, the resident frame (buffers and bind
/// groups kept, staging reused) and its kernel time.
pub(super) fn crowd_rows(
    crowd: &inbetween::crowd::Crowd,
    label: &str,
    threads: usize,
    gpu: &Result<Gpu>,
    rows: &mut Vec<Row>,
) -> Result<()> {
    let group = "constant-speed crowd";
    let ne = crowd.agents().len() as f64;
    let note = format!(
        "{label}: {} agents on {} paths, agents/s",
        crowd.agents().len(),
        crowd.paths().len()
    );
    let s = best(2, || {
        black_box(crowd.eval_cpu(1.0).expect("crowd"));
    });
    rows.push(
        Row::new(
            group,
            format!("cpu mirror (1 thread, {})", simd_variant()),
            ne,
            s,
            32.0,
        )
        .note(note.clone()),
    );
    let s = best(2, || {
        black_box(crowd.eval_cpu_threads(1.0, Threads::All).expect("crowd"));
    });
    rows.push(
        Row::new(
            group,
            format!("cpu mirror ({threads} threads, {})", simd_variant()),
            ne,
            s,
            32.0,
        )
        .note(note.clone()),
    );
    if let Ok(g) = &gpu {
        let mut up = g.upload_crowd(crowd)?;
        let s = best(2, || {
            black_box(
                g.read_instances(&g.crowd(&up, 1.0).expect("crowd"))
                    .expect("read"),
            );
        });
        rows.push(
            Row::new(group, "gpu new buffers (dispatch, readback)", ne, s, 32.0).note(note.clone()),
        );
        g.crowd_frame(&mut up, 1.0)?;
        g.read_frame(&mut up)?;
        let s = best(3, || {
            g.crowd_frame(&mut up, 1.0).expect("crowd");
            black_box(g.read_frame(&mut up).expect("read"));
        });
        rows.push(
            Row::new(
                group,
                "gpu resident frame (dispatch, readback)",
                ne,
                s,
                32.0,
            )
            .note(note.clone()),
        );
        // four frames, each submitted with its readback before the one
        // before it is read
        let s = best(3, || {
            for f in 0..4 {
                g.crowd_frame_readback(&mut up, 1.0 + f as f64 / 60.0)
                    .expect("crowd");
                if f > 0 {
                    black_box(g.read_frame(&mut up).expect("read"));
                }
            }
            black_box(g.read_frame(&mut up).expect("read"));
        });
        rows.push(
            Row::new(
                group,
                "gpu resident frame, readback one frame behind",
                4.0 * ne,
                s,
                32.0,
            )
            .note(note.clone()),
        );
        let t = g.time_crowd(&mut up, 1.0, 3)?;
        rows.push(
            Row::new(
                group,
                "gpu resident frame (kernel)",
                ne,
                t.kernel_s.unwrap_or(t.wall_s),
                32.0,
            )
            .note(note),
        );
    }
    Ok(())
}

/// Workload: squad rotation tracks with angular velocity.
pub(super) fn rotations(b: &mut Bench) -> Result<()> {
    let Bench {
        n_tracks,
        samples,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    // rotations: squad tracks (16 keys), orientation and angular velocity
    let rot_tracks = workloads::squad_tracks(n_tracks / 4, 7);
    let mut rot_batch = Batch::new();
    for t in &rot_tracks {
        rot_batch.push_rotation(t)?;
    }
    let rot_evals = (rot_tracks.len() * samples) as f64;
    let sub_r = (rot_tracks.len() / 50).max(1);
    let s = best(2, || {
        let mut acc = 0.0;
        for t in &rot_tracks[..sub_r] {
            let (t0, tn) = t.range();
            for k in 0..samples {
                acc += t
                    .eval_full(t0 + (tn - t0) * k as f64 / (samples - 1) as f64)
                    .omega
                    .x;
            }
        }
        black_box(acc);
    });
    rows.push(
        Row::new(
            "rotation grid (squad)",
            "cpu-reference (f64 duals, 1 thread)",
            (sub_r * samples) as f64,
            s,
            32.0,
        )
        .note(format!("{sub_r} tracks, with angular velocity")),
    );
    let s = best(2, || {
        black_box(inbetween::cpu::eval::grid(&rot_batch, samples, true).expect("grid"));
    });
    rows.push(
        Row::new(
            "rotation grid (squad)",
            "cpu mirror (f32 duals, 1 thread)",
            rot_evals,
            s,
            32.0,
        )
        .note(format!("{} tracks", rot_tracks.len())),
    );
    if let Ok(g) = &gpu {
        let up = g.upload(&rot_batch)?;
        let s = best(3, || {
            black_box(
                g.read(&g.grid(&up, samples, true).expect("grid"))
                    .expect("read"),
            );
        });
        rows.push(Row::new(
            "rotation grid (squad)",
            "gpu (dispatch, readback)",
            rot_evals,
            s,
            32.0,
        ));
    }
    Ok(())
}
