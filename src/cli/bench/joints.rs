//! The skeleton workloads of the benchmark: joint matrices en masse and a
//! frame of characters (path pass, palette pass, draw), the f64 reference
//! and the f32 mirror beside the GPU.

use super::row::{Bench, Row, best};
use inbetween::cpu::fast::Threads;
use inbetween::gpu::Gpu;
use inbetween::{Result, workloads};
use std::hint::black_box;
use std::time::Instant;

/// Workload: joint matrices of 10⁴ poses × 50 joints (10³ with `--quick`),
/// skinning matrices, looped, half the poses blending two clips: the f64
/// reference, the f32 mirror on one thread and all, the GPU kernel and a
/// new palette read back. An evaluation is one joint matrix (48 bytes).
pub(super) fn skeleton(b: &mut Bench) -> Result<()> {
    use inbetween::skeleton::Space;
    let Bench {
        quick,
        threads,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    let n = if quick { 1_000 } else { 10_000 };
    let (sk, poses) = workloads::skeleton(50, n, 11);
    let evals = (n * sk.joints.len()) as f64;
    let group = "joint matrices";
    let note = format!("{n} poses x {} joints, half blended", sk.joints.len());
    let sub = n / 20;
    let s = best(2, || {
        black_box(
            sk.joint_matrices_f64(&poses[..sub], Space::Skin)
                .expect("poses"),
        );
    });
    rows.push(
        Row::new(
            group,
            "cpu-reference (f64, 1 thread)",
            evals / 20.0,
            s,
            48.0,
        )
        .note(format!("{sub} poses x {} joints", sk.joints.len())),
    );
    let packed = sk.packed()?;
    for (t, label) in [
        (Threads::One, "1 thread".to_owned()),
        (Threads::All, format!("{threads} threads")),
    ] {
        let s = best(3, || {
            black_box(
                packed
                    .joint_matrices(&poses, Space::Skin, t)
                    .expect("poses"),
            );
        });
        rows.push(
            Row::new(group, format!("cpu mirror (f32, {label})"), evals, s, 48.0)
                .note(note.clone()),
        );
    }
    // the hierarchy alone: the same poses on clips without tracks (every
    // node at its rest pose: the blend, T · R · S and the products remain)
    let mut bare = sk.clone();
    for c in &mut bare.clips {
        for ch in &mut c.channels {
            *ch = Default::default();
        }
    }
    let bare = bare.packed()?;
    let s = best(3, || {
        black_box(
            bare.joint_matrices(&poses, Space::Skin, Threads::One)
                .expect("poses"),
        );
    });
    rows.push(
        Row::new(
            group,
            "cpu mirror (f32, 1 thread), no tracks: the hierarchy alone",
            evals,
            s,
            48.0,
        )
        .note(note.clone()),
    );
    if let Ok(g) = gpu {
        skeleton_gpu(g, &sk, &poses, &note, rows)?;
    }
    Ok(())
}

/// The joint matrices on the GPU: the kernel (a walk per pose, a dispatch
/// per depth level) by timestamps and wall time, and end to end.
fn skeleton_gpu(
    g: &Gpu,
    sk: &inbetween::skeleton::Skeleton,
    poses: &[inbetween::skeleton::Pose],
    note: &str,
    rows: &mut Vec<Row>,
) -> Result<()> {
    use inbetween::gpu::Hierarchy;
    use inbetween::skeleton::Space;
    let group = "joint matrices";
    let evals = (poses.len() * sk.joints.len()) as f64;
    let up = g.upload_skeleton(sk)?;
    for (h, what) in [
        (Hierarchy::Walk, "a walk per pose"),
        (Hierarchy::Levels, "a dispatch per depth level"),
    ] {
        let t = g.time_joint_matrices(&up, poses, (Space::Skin, h), 5)?;
        // (a timestamp span under a tenth of the wall time is not the
        // kernel's: lavapipe's, for this kernel, is)
        let mut wall_note = String::new();
        match t.kernel_s {
            Some(k) if k >= 0.1 * t.wall_s => {
                rows.push(
                    Row::new(
                        group,
                        format!("gpu kernel, {what} (kernel)"),
                        evals,
                        k,
                        48.0,
                    )
                    .note(note),
                );
            }
            Some(k) => {
                wall_note =
                    format!("timestamps span {k:.2e} s, under a tenth of this: not reported");
            }
            None => {}
        }
        rows.push(
            Row::new(
                group,
                format!("gpu dispatch, {what} (wall, submit to done)"),
                evals,
                t.wall_s,
                48.0,
            )
            .note(wall_note),
        );
    }
    let s = best(3, || {
        black_box(
            g.read_palette(&g.joint_matrices(&up, poses, Space::Skin).expect("poses"))
                .expect("read"),
        );
    });
    rows.push(Row::new(
        group,
        "gpu end to end (upload poses, dispatch, readback)",
        evals,
        s,
        48.0,
    ));
    Ok(())
}

/// Workload: a frame of 10⁴ characters (10³ with `--quick`), the walker
/// of examples/walker.gltf blended from walk to run by speed: the f64
/// reference and the f32 mirror of their palettes; on the GPU the path
/// pass (positions, headings, gaits), the palette pass (skinning
/// matrices, against the store-only ceiling by its 48 bytes a joint), the
/// draw of the skinned meshes, the whole frame in one submission, and the
/// host's cost of recording it.
pub(super) fn characters(b: &mut Bench) -> Result<()> {
    let Bench {
        quick,
        threads,
        ref gpu,
        ref mut rows,
        ..
    } = *b;
    let n = if quick { 1_000 } else { 10_000 };
    let cf = workloads::characters(n, 17)?;
    let ch = &cf.characters;
    let joints = ch.characters[0].skeleton.joints.len();
    let group = "characters";
    let note = format!("{n} walkers x {joints} joints, walk and run blended");
    let palette_bytes = 48.0 * joints as f64;
    let t = 7.3;
    // the reference on a twentieth of the agents
    let sub = cf.crowd.with_agents(cf.crowd.agents()[..n / 20].to_vec())?;
    let sub_ch = inbetween::crowd::characters::CrowdCharacters {
        characters: ch.characters.clone(),
        of_agent: ch.of_agent[..n / 20].to_vec(),
    };
    let s = best(1, || {
        black_box(sub_ch.palettes_f64(&sub, t).expect("palettes"));
    });
    rows.push(
        Row::new(
            group,
            "cpu-reference (f64, 1 thread)",
            (n / 20) as f64,
            s,
            palette_bytes,
        )
        .note(format!(
            "{} walkers; path by quadrature and root finding",
            n / 20
        )),
    );
    for (th, label) in [
        (Threads::One, "1 thread".to_owned()),
        (Threads::All, format!("{threads} threads")),
    ] {
        let s = best(3, || {
            black_box(ch.palettes_f32(&cf.crowd, t, th).expect("palettes"));
        });
        rows.push(
            Row::new(
                group,
                format!("cpu mirror (f32, {label}): path, gait, palette"),
                n as f64,
                s,
                palette_bytes,
            )
            .note(note.clone()),
        );
    }
    let Ok(g) = gpu else { return Ok(()) };
    let passes = Passes {
        n,
        t,
        note: &note,
        palette_bytes,
    };
    characters_gpu(g, &cf, &passes, rows)
}

/// What the GPU rows of the characters share.
struct Passes<'a> {
    n: usize,
    t: f64,
    note: &'a str,
    palette_bytes: f64,
}

/// The characters on the GPU: the path pass, the palette pass, then the
/// frame drawn ([`characters_drawn`]).
fn characters_gpu(
    g: &Gpu,
    cf: &inbetween::crowd::CrowdFile,
    p: &Passes<'_>,
    rows: &mut Vec<Row>,
) -> Result<()> {
    let Passes {
        n,
        t,
        note,
        palette_bytes,
    } = *p;
    let group = "characters";
    let mut gc = g.upload_crowd_file(cf)?;
    let chars = g.upload_characters(cf, &mut gc)?;
    let path = g.time_crowd(&mut gc, t, 5)?;
    rows.push(
        Row::new(
            group,
            "gpu path pass (wall, submit to done)",
            n as f64,
            path.wall_s,
            48.0,
        )
        .note("position, heading, gait: 48 bytes a walker"),
    );
    g.characters_frame(&mut gc, &chars, t)?;
    let pal = g.time_character_palettes(&chars, 5)?;
    rows.push(
        Row::new(
            group,
            "gpu palette pass (wall, submit to done)",
            n as f64,
            pal.wall_s,
            palette_bytes,
        )
        .note(note),
    );
    characters_drawn(g, cf, (&mut gc, &chars), p, rows)
}

/// The characters' frame drawn (1280 x 720): the draw alone, the whole
/// frame in one submission, and the host's cost of recording it.
fn characters_drawn(
    g: &Gpu,
    cf: &inbetween::crowd::CrowdFile,
    (gc, chars): (
        &mut inbetween::gpu::GpuCrowd,
        &inbetween::gpu::GpuCharacters,
    ),
    p: &Passes<'_>,
    rows: &mut Vec<Row>,
) -> Result<()> {
    use inbetween::render::{Renderer, View};
    let Passes { n, t, note, .. } = *p;
    let group = "characters";
    let ch = &cf.characters;
    let view = View {
        tilt: 50.0,
        ..View::new(1280, 720)
    };
    let mut r = Renderer::new(g, &cf.crowd, view)?;
    r.set_characters(g, cf, chars)?;
    let dev = g.device();
    let wait = || dev.poll(wgpu::PollType::wait_indefinitely()).map(|_| ());
    let mut run = |compute: bool, draw: bool| -> Result<(f64, f64)> {
        let (mut best_wall, mut best_host) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..5 {
            let t0 = Instant::now();
            let mut enc = dev.create_command_encoder(&Default::default());
            if compute {
                g.encode_characters(gc, chars, &mut enc, t)?;
            }
            if draw {
                r.draw(&mut enc, gc.instances().expect("a frame"));
            }
            let cmd = enc.finish();
            let host = t0.elapsed().as_secs_f64();
            g.queue().submit([cmd]);
            wait().map_err(|e| inbetween::Error::Gpu(e.to_string()))?;
            best_wall = best_wall.min(t0.elapsed().as_secs_f64());
            best_host = best_host.min(host);
        }
        Ok((best_wall, best_host))
    };
    let (draw, _) = run(false, true)?;
    rows.push(
        Row::new(
            group,
            "gpu draw, 1280x720 (wall, submit to done)",
            n as f64,
            draw,
            0.0,
        )
        .note(format!(
            "{} triangles a walker, skinned from the palette",
            ch.characters[0]
                .mesh
                .as_ref()
                .map_or(0, |m| m.triangles.len() / 3)
        )),
    );
    let (frame, host) = run(true, true)?;
    rows.push(
        Row::new(
            group,
            "gpu frame: path, palette, draw in one submission (wall)",
            n as f64,
            frame,
            0.0,
        )
        .note(note),
    );
    rows.push(
        Row::new(
            group,
            "host: recording the frame (encode, no submit)",
            n as f64,
            host,
            0.0,
        )
        .note("one buffer write and 3 passes, not per agent".to_owned()),
    );
    Ok(())
}
