//! The walking kernels (issue: grids, tables and crowds that load each
//! segment once) in both mappings, against the f64 reference on fresh
//! random tracks (fixed seed) with negative controls, and bit for bit
//! against each other, the CPU mirror and their chunked selves.

mod common;
use common::*;
use inbetween::arclen::ArcTable;
use inbetween::crowd::{Agent, Crowd, LoopMode};
use inbetween::gpu::{ChunkLimits, Gpu, Mapping};
use inbetween::{Batch, Interpolation, Key, Profile, Track};
use rand::Rng;

const MAPPINGS: [Mapping; 2] = [Mapping::Runs, Mapping::Lanes];

/// Tracks that exercise the walk: every piecewise interpolant, one
/// segment, one key, thousands of keys, keys far from t = 0.
fn walk_tracks(seed: u64) -> Vec<Track> {
    let mut r = rng(seed);
    let mut out = vec![];
    for interp in piecewise() {
        out.extend(gpu_tracks(&mut r, interp, 12, 30));
        out.push(Track::new("one segment", rkeys(&mut r, 2, 3, 4.0, 0.0), interp).unwrap());
    }
    out.push(Track::new("one key", vec![Key::new(2.0, 3.5)], Interpolation::Linear).unwrap());
    out.push(
        Track::new(
            "thousands",
            rkeys(&mut r, 3000, 3, 2.0, 0.0),
            Interpolation::CatmullRom,
        )
        .unwrap(),
    );
    for t0 in [1e4, 1e6] {
        out.push(
            Track::new(
                "late",
                rkeys(&mut r, 40, 2, 3.0, t0),
                Interpolation::Hermite,
            )
            .unwrap(),
        );
    }
    out
}

fn gpu_with(mapping: Mapping) -> Option<Gpu> {
    let mut g = gpu()?;
    g.set_mapping(mapping);
    Some(g)
}

#[test]
fn grid_walks_match_the_reference_in_both_mappings() {
    let tracks = walk_tracks(70);
    let batch = Batch::from_tracks(&tracks).unwrap();
    // 64 and 65: one run and a run and a sample; 4000: runs that cross keys
    for samples in [1usize, 2, 3, 63, 64, 65, 1000, 4000] {
        let mirror = inbetween::cpu::eval::grid(&batch, samples, true).unwrap();
        let at = grid_at(&batch, samples);
        let mut first: Option<inbetween::Samples> = None;
        for mapping in MAPPINGS {
            let Some(gpu) = gpu_with(mapping) else { return };
            let up = gpu.upload(&batch).unwrap();
            let out = gpu.read(&gpu.grid(&up, samples, true).unwrap()).unwrap();
            let values = gpu.read(&gpu.grid(&up, samples, false).unwrap()).unwrap();
            let (wv, wd) = worst(&out, &tracks, &at);
            println!(
                "{mapping:?}, {samples} samples: value {wv:.2e} x extent, derivative {wd:.2e}"
            );
            assert!(
                wv <= GPU_TOL && wd <= GPU_TOL,
                "{mapping:?} {samples}: {wv:e} {wd:e}"
            );
            if samples > 1 {
                let (bad, _) = worst(&out, &perturbed(&tracks), &at);
                assert!(bad > GPU_TOL, "negative control {bad:e}");
            }
            assert!(
                out == mirror,
                "{mapping:?} {samples}: the CPU mirror, bit for bit"
            );
            assert!(
                values.values == out.values,
                "values alone are the same values"
            );
            assert!(values.derivs.is_empty());
            // the last sample sits on the last key: its value to a few ulps
            if samples > 1 {
                for (j, t) in tracks.iter().enumerate() {
                    let key = t.keys().last().unwrap().v;
                    let got = glam::Vec4::from_array(out.values[j * samples + samples - 1]);
                    let tol = 4.0 * f32::EPSILON as f64 * key.abs().max_element().max(t.extent());
                    let e = maxdiff(got.as_dvec4(), key);
                    assert!(e <= tol, "track {j}: last sample {e:e} from the last key");
                }
            }
            if let Some(f) = &first {
                assert!(&out == f, "the two mappings agree bit for bit");
            }
            first = Some(out);
        }
    }
}

#[test]
fn chunked_walks_equal_unchunked_bit_for_bit_in_both_mappings() {
    let tracks = walk_tracks(71);
    let batch = Batch::from_tracks(&tracks).unwrap();
    for mapping in MAPPINGS {
        let Some(mut gpu) = gpu_with(mapping) else {
            return;
        };
        let up = gpu.upload(&batch).unwrap();
        let samples = 333;
        let whole = gpu.read(&gpu.grid(&up, samples, true).unwrap()).unwrap();
        let tables = gpu
            .read_tables(&gpu.build_tables(&up, 100).unwrap())
            .unwrap();
        gpu.set_chunk_limits(ChunkLimits {
            max_queries: 1000,
            max_segments: batch.segments.len() / 7,
            ..gpu.chunk_limits()
        });
        let up = gpu.upload(&batch).unwrap();
        let g = gpu.grid(&up, samples, true).unwrap();
        assert!(g.chunks.len() >= 20, "{} chunks", g.chunks.len());
        assert!(gpu.read(&g).unwrap() == whole, "{mapping:?} grid");
        let t = gpu
            .read_tables(&gpu.build_tables(&up, 100).unwrap())
            .unwrap();
        assert!(t == tables, "{mapping:?} tables");
    }
}

#[test]
fn tables_match_the_reference_in_both_mappings() {
    let mut r = rng(72);
    let mut tracks = vec![];
    // (not step tracks: a grid time that rounds across a key moves a whole
    // jump to the next interval, in f32 as in f64)
    for interp in piecewise() {
        if interp != Interpolation::Step {
            tracks.extend(gpu_tracks(&mut r, interp, 10, 14));
        }
    }
    let batch = Batch::from_tracks(&tracks).unwrap();
    for k in [1usize, 64, 256, 1000] {
        let mirror = inbetween::cpu::arclen::tables(&batch, k).unwrap();
        let threaded =
            inbetween::cpu::arclen::tables_threads(&batch, k, inbetween::cpu::fast::Threads::All)
                .unwrap();
        assert!(threaded == mirror, "all threads build the same tables");
        let wm = table_error(&mirror, &tracks, k);
        assert!(wm <= GPU_TOL, "mirror K = {k}: {wm:e}");
        for mapping in MAPPINGS {
            let Some(gpu) = gpu_with(mapping) else { return };
            let up = gpu.upload(&batch).unwrap();
            let t = gpu.read_tables(&gpu.build_tables(&up, k).unwrap()).unwrap();
            let w = table_error(&t, &tracks, k);
            println!("tables {mapping:?}, K = {k}: {w:.2e} of max(L, extent) (mirror {wm:.2e})");
            assert!(w <= GPU_TOL, "{mapping:?} K = {k}: {w:e}");
            if k > 1 {
                let bad = table_error(&t, &perturbed(&tracks), k);
                assert!(bad > GPU_TOL, "negative control {bad:e}");
            }
        }
    }
}

fn crowd() -> Crowd {
    let mut r = rng(73);
    let mut paths = vec![];
    for interp in [
        Interpolation::CatmullRom,
        Interpolation::Bezier,
        Interpolation::Linear,
    ] {
        paths.extend(gpu_tracks(&mut r, interp, 20, 10));
    }
    let agents = (0..5000)
        .map(|_| {
            let path = r.random_range(0..paths.len() as u32);
            let dim = paths[path as usize].dim();
            Agent {
                path,
                profile: r.random_range(0..2),
                start: r.random_range(-3.0..3.0),
                duration: r.random_range(0.5..3.0),
                // sideways on the 2-D and 3-D paths, about up = +Z (small
                // beside the path: the heading's error at a tight turn,
                // up to 3e-3, moves the offset point by that much of it)
                offset: if dim == 2 || dim == 3 {
                    r.random_range(-3e-3..3e-3) * paths[path as usize].extent()
                } else {
                    0.0
                },
                loop_mode: [LoopMode::Once, LoopMode::Loop, LoopMode::PingPong]
                    [r.random_range(0..3)],
            }
        })
        .collect();
    Crowd::new(
        paths,
        vec![Profile::Constant, Profile::EaseInOutSine],
        agents,
    )
    .unwrap()
    .with_up(glam::DVec3::Z)
    .unwrap()
}

#[test]
fn resident_crowd_frames_match_new_buffers_and_the_reference() {
    let c = crowd();
    let Some(gpu) = gpu() else { return };
    let mut up = gpu.upload_crowd(&c).unwrap();
    let tables: Vec<ArcTable> = c.paths().iter().map(ArcTable::exact).collect();
    assert!(up.instances().is_none());
    assert!(gpu.read_frame(&mut up).is_err(), "nothing to read yet");
    // (within a few loops of the starts: far out, lavapipe folds away the
    // two-float error term of the loop phase, old kernel and new alike)
    for time in [0.0, 1.25, 2.5, 1.25] {
        gpu.crowd_frame(&mut up, time).unwrap();
        let resident = gpu.read_frame(&mut up).unwrap();
        let fresh = gpu.read_instances(&gpu.crowd(&up, time).unwrap()).unwrap();
        assert!(resident == fresh, "t = {time}: the same frame, bit for bit");
        assert_eq!(resident.derivs.len(), c.agents().len(), "headings");
        let cpu = c.eval_cpu(time).unwrap();
        // positions against the f64 reference
        let mut worst_p = 0.0f64;
        let mut worst_bad = 0.0f64;
        let mut worst_cpu = 0.0f64;
        let mut worst_lane = 0.0f64;
        let shifted = perturbed(c.paths());
        for (a, agent) in c.agents().iter().enumerate() {
            let (p, _) = c.reference(a, time, Some(&tables[agent.path as usize]));
            let path = &c.paths()[agent.path as usize];
            let scale = tables[agent.path as usize]
                .length()
                .max(path.extent())
                .max(f64::MIN_POSITIVE);
            let got = glam::Vec4::from_array(resident.values[a]).as_dvec4();
            let mirror = glam::Vec4::from_array(cpu.values[a]).as_dvec4();
            if agent.offset != 0.0 {
                // (a lane beside these rough paths, which nearly stop at
                // sharp turns: tests/crowd.rs and tests/lanes.rs measure
                // lanes; here the devices and frames agree on them)
                worst_lane = worst_lane.max(maxdiff(got, p) / scale);
                worst_lane = worst_lane.max(maxdiff(mirror, p) / scale);
            } else {
                worst_p = worst_p.max(maxdiff(got, p) / scale);
                worst_cpu = worst_cpu.max(maxdiff(mirror, p) / scale);
            }
            let probe = Crowd::new(shifted.clone(), c.profiles().to_vec(), vec![*agent]).unwrap();
            if a < 200 {
                let tab = ArcTable::exact(&shifted[agent.path as usize]);
                let bad = probe.reference(0, time, Some(&tab)).0;
                worst_bad = worst_bad.max(maxdiff(got, bad) / scale);
            }
        }
        println!(
            "resident frame t = {time}: position {worst_p:.2e} of max(L, extent) (cpu mirror {worst_cpu:.2e})"
        );
        assert!(worst_p <= CROWD_TOL, "t = {time}: {worst_p:e}");
        assert!(worst_lane <= 1e-2, "t = {time}: lanes {worst_lane:e}");
        assert!(worst_bad > CROWD_TOL, "negative control {worst_bad:e}");
        assert!(
            worst_cpu <= CROWD_TOL,
            "cpu mirror t = {time}: {worst_cpu:e}"
        );
    }
    assert!(up.instances().is_some_and(|i| i.len() == c.agents().len()));
    // readback one frame behind: the same frames, oldest first
    let times = [0.5, 0.75, 1.0];
    let fresh: Vec<_> = times
        .iter()
        .map(|&t| gpu.read_instances(&gpu.crowd(&up, t).unwrap()).unwrap())
        .collect();
    gpu.crowd_frame_readback(&mut up, times[0]).unwrap();
    gpu.crowd_frame_readback(&mut up, times[1]).unwrap();
    assert!(
        matches!(
            gpu.crowd_frame_readback(&mut up, times[2]),
            Err(inbetween::Error::Usage(_))
        ),
        "a third frame waiting is refused"
    );
    assert!(gpu.read_frame(&mut up).unwrap() == fresh[0]);
    gpu.crowd_frame_readback(&mut up, times[2]).unwrap();
    assert!(gpu.read_frame(&mut up).unwrap() == fresh[1]);
    assert!(gpu.read_frame(&mut up).unwrap() == fresh[2]);
    let t = gpu.time_crowd(&mut up, 2.0, 2).unwrap();
    assert!(t.wall_s > 0.0 && t.kernel_s.is_none_or(|k| k > 0.0));
}

#[test]
fn the_store_only_ceiling_is_measured() {
    let Some(gpu) = gpu() else { return };
    let t = gpu.time_store_only(100, 1000, 2).unwrap();
    let secs = t.kernel_s.unwrap_or(t.wall_s);
    assert!(secs > 0.0 && secs.is_finite(), "{t:?}");
}

/// An application's own instance, adapter, device and queue; the crowd's
/// frame recorded into the application's encoder, a pass of its own that
/// reads the frame's instance buffer after it, one submission: what it reads is
/// the frame, bit for bit as `Gpu::crowd` computes it; the same read
/// recorded before the frame sees the previous one (negative control).
#[test]
fn frames_record_into_the_applications_encoder_on_its_device() {
    if gpu().is_none() {
        return;
    }
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).unwrap();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .unwrap();
    let g = inbetween::gpu::Gpu::from_device(&device, &queue).unwrap();
    let c = crowd();
    let mut up = g.upload_crowd(&c).unwrap();
    let n = c.agents().len();
    let bytes = (n * std::mem::size_of::<inbetween::packed::layout::CrowdInstance>()) as u64;
    let readback = |label| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let read = |b: &wgpu::Buffer| -> Vec<[f32; 4]> {
        b.slice(..).map_async(wgpu::MapMode::Read, |r| r.unwrap());
        device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        let v = bytemuck::cast_slice(&b.slice(..).get_mapped_range().unwrap()).to_vec();
        b.unmap();
        v
    };
    let (before, after) = (readback("before"), readback("after"));
    // frame 1 at t = 0.5, then frame 2 at t = 1.5 with reads around it
    let mut enc = device.create_command_encoder(&Default::default());
    g.encode_frame(&mut up, &mut enc, 0.5).unwrap();
    queue.submit([enc.finish()]);
    let mut enc = device.create_command_encoder(&Default::default());
    let out = up.instances().unwrap();
    assert_eq!(out.bytes(), bytes);
    enc.copy_buffer_to_buffer(out.buffer(), 0, &before, 0, bytes);
    g.encode_frame(&mut up, &mut enc, 1.5).unwrap();
    let out = up.instances().unwrap();
    enc.copy_buffer_to_buffer(out.buffer(), 0, &after, 0, bytes);
    queue.submit([enc.finish()]);
    let (was, is) = (read(&before), read(&after));
    // the instance layout: position, heading, agent after agent
    let interleaved = |s: inbetween::Samples| -> Vec<[f32; 4]> {
        s.values
            .iter()
            .zip(&s.derivs)
            .flat_map(|(p, h)| [*p, *h])
            .collect()
    };
    let want = interleaved(g.read_instances(&g.crowd(&up, 1.5).unwrap()).unwrap());
    let old = interleaved(g.read_instances(&g.crowd(&up, 0.5).unwrap()).unwrap());
    assert!(is == want, "the frame, bit for bit");
    assert!(was == old, "read before the frame: the previous one");
    assert!(was != is, "negative control: the two frames differ");
}
