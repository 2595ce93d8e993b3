//! Arc-length tables and reparameterized sampling on the GPU against the
//! f64 reference, with negative controls.

mod common;
use common::*;
use inbetween::arclen::ArcTable;
use inbetween::gpu::ChunkLimits;
use inbetween::packed::layout::PackedSampleQuery;
use inbetween::velocity::Profile;
use inbetween::{Batch, Interpolation, Track};
use rand::Rng;

const K: usize = 256;
/// Sample positions vs the f64 reference, relative to max(L, extent).
const SAMPLE_TOL: f64 = GPU_TOL;

fn smooth_tracks(r: &mut rand_chacha::ChaCha8Rng, per: usize) -> Vec<Track> {
    let mut out = vec![];
    for interp in [
        Interpolation::Linear,
        Interpolation::Hermite,
        Interpolation::CatmullRom,
        Interpolation::KochanekBartels,
        Interpolation::Bezier,
    ] {
        out.extend(gpu_tracks(r, interp, per, 12));
    }
    out
}

#[test]
fn gpu_tables_match_the_reference() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(50);
    let tracks = smooth_tracks(&mut r, 60);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let tables = gpu.build_tables(&up, K).unwrap();
    assert_eq!(tables.entries(), vec![K + 1; tracks.len()]);
    let read = gpu.read_tables(&tables).unwrap();
    assert_eq!(read.len(), tracks.len() * (K + 1));
    let w = table_error(&read, &tracks, K);
    println!("GPU arc-length tables (K = {K}): worst error {w:.2e} of max(L, extent)");
    assert!(w <= GPU_TOL, "{w:e}");
    assert!(
        table_error(&read, &perturbed(&tracks), K) > GPU_TOL,
        "negative control"
    );
    // the CPU mirror builds the same tables
    let cpu = inbetween::cpu::arclen::tables(&batch, K).unwrap();
    assert!(table_error(&cpu, &tracks, K) <= GPU_TOL);
}

#[test]
fn gpu_samples_match_the_reference() {
    let Some(gpu) = gpu() else { return };
    let mut r = rng(51);
    let tracks = smooth_tracks(&mut r, 40);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let up = gpu.upload(&batch).unwrap();
    let tables = gpu.build_tables(&up, K).unwrap();
    let profiles = vec![
        Profile::Constant,
        Profile::EaseInOutSine,
        Profile::Ease {
            ease_in: 0.2,
            ease_out: 0.7,
        },
        Profile::Table(vec![(0.0, 0.0), (0.25, 0.1), (0.5, 0.5), (1.0, 1.0)]),
    ];
    let gp = gpu.upload_profiles(&profiles).unwrap();
    let queries: Vec<PackedSampleQuery> = (0..8000)
        .map(|_| PackedSampleQuery {
            track: r.random_range(0..tracks.len() as u32),
            profile: r.random_range(0..profiles.len() as u32),
            tau: r.random_range(0.0..=1.0f32),
            _pad: 0,
        })
        .collect();
    let refs: Vec<ArcTable> = tracks.iter().map(|t| ArcTable::gauss(t, K)).collect();
    for newton in [0u32, 2] {
        let out = gpu
            .read(
                &gpu.sample(&up, &tables, &gp, &queries, newton, true)
                    .unwrap(),
            )
            .unwrap();
        let check = |tracks: &[Track]| {
            let (mut wp, mut wv) = (0.0f64, 0.0f64);
            for (i, q) in queries.iter().enumerate() {
                let t = &tracks[q.track as usize];
                let tab = if std::ptr::eq(tracks.as_ptr(), tracks.as_ptr()) {
                    &refs[q.track as usize]
                } else {
                    unreachable!()
                };
                let (p, v) = gauss_motion(
                    t,
                    tab,
                    &profiles[q.profile as usize],
                    q.tau as f64,
                    newton as usize,
                );
                let scale = tab.length().max(t.extent()).max(f64::MIN_POSITIVE);
                let e = maxdiff(glam::Vec4::from_array(out.values[i]).as_dvec4(), p) / scale;
                wp = wp.max(e);
                wv = wv.max(maxdiff(glam::Vec4::from_array(out.derivs[i]).as_dvec4(), v) / scale);
            }
            (wp, wv)
        };
        let (wp, wv) = check(&tracks);
        println!(
            "GPU samples (K = {K}, {newton} Newton): worst position error {wp:.2e}, velocity {wv:.2e} of max(L, extent)"
        );
        // position: f32 rounding; velocity: its direction turns with the
        // curvature where the speed is small, so it gets a wider bound
        assert!(wp <= SAMPLE_TOL, "position {wp:e}");
        assert!(wv <= 1e-3, "velocity {wv:e}");
        let (bad, _) = check(&perturbed(&tracks));
        assert!(bad > SAMPLE_TOL, "negative control: {bad:e}");
    }
}

#[test]
fn tables_and_samples_chunk_bit_for_bit() {
    let Some(mut gpu) = gpu() else { return };
    let mut r = rng(52);
    let tracks = smooth_tracks(&mut r, 12);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let profiles = [Profile::EaseInOutSine];
    let queries: Vec<PackedSampleQuery> = (0..3000)
        .map(|_| PackedSampleQuery {
            track: r.random_range(0..tracks.len() as u32),
            profile: 0,
            tau: r.random_range(0.0..=1.0f32),
            _pad: 0,
        })
        .collect();
    let run = |gpu: &inbetween::gpu::Gpu| {
        let up = gpu.upload(&batch).unwrap();
        let tables = gpu.build_tables(&up, K).unwrap();
        let gp = gpu.upload_profiles(&profiles).unwrap();
        let out = gpu.sample(&up, &tables, &gp, &queries, 1, true).unwrap();
        let n = out.chunks.len();
        (
            gpu.read_tables(&tables).unwrap(),
            gpu.read(&out).unwrap(),
            n,
        )
    };
    let (t1, s1, _) = run(&gpu);
    gpu.set_chunk_limits(ChunkLimits {
        max_queries: 4 * (K + 1),
        max_segments: batch.segments.len() / 5,
        ..gpu.chunk_limits()
    });
    let (t2, s2, chunks) = run(&gpu);
    assert!(chunks >= 10, "{chunks} chunks");
    assert_eq!(t1, t2);
    assert_eq!(s1, s2);
}

#[test]
fn long_tables_are_built_whole_on_both_mappings() {
    // one invocation per table stopped writing past about 20,000
    // intervals on lavapipe (the table read back as zeros): long tables
    // take the workgroup kernel on either mapping
    let Some(mut gpu) = gpu() else { return };
    let mut r = rng(53);
    let tracks = gpu_tracks(&mut r, Interpolation::CatmullRom, 3, 6);
    let batch = Batch::from_tracks(&tracks).unwrap();
    let k = 40_000;
    let mirror = inbetween::cpu::arclen::tables(&batch, k).unwrap();
    for mapping in [
        inbetween::gpu::Mapping::Runs,
        inbetween::gpu::Mapping::Lanes,
    ] {
        gpu.set_mapping(mapping);
        let up = gpu.upload(&batch).unwrap();
        let t = gpu.read_tables(&gpu.build_tables(&up, k).unwrap()).unwrap();
        let w = table_error(&t, &tracks, k);
        println!("{mapping:?}, K = {k}: {w:.2e} of max(L, extent)");
        assert!(w <= GPU_TOL, "{mapping:?}: {w:e}");
        let wm = table_error(&mirror, &tracks, k);
        assert!(wm <= GPU_TOL, "mirror: {wm:e}");
        // negative control: zeros would be off by the whole length
        assert!(table_error(&vec![0.0; t.len()], &tracks, k) > 0.1);
    }
}
