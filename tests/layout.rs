//! Every shader parses and validates with naga (no GPU needed), and every
//! Rust struct that crosses to the GPU has the size and field offsets that
//! naga computes for its WGSL twin.

use inbetween::gpu::shaders;
use inbetween::packed::layout::*;
use std::mem::{offset_of, size_of};

fn module(src: &str, name: &str) -> naga::Module {
    let m = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("{name} does not validate: {e:?}"));
    m
}

/// (span, [(member name, offset)]) of WGSL struct `name`.
fn wgsl_struct(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    for (_, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name)
            && let naga::TypeInner::Struct { members, span } = &ty.inner
        {
            return (
                *span,
                members
                    .iter()
                    .map(|mb| (mb.name.clone().unwrap_or_default(), mb.offset))
                    .collect(),
            );
        }
    }
    panic!("no WGSL struct {name}");
}

macro_rules! same_layout {
    ($m:expr, $wgsl:literal, $rust:ty, [$($field:ident),* $(,)?]) => {{
        let (span, members) = wgsl_struct($m, $wgsl);
        assert_eq!(span as usize, size_of::<$rust>(), "size of {}", $wgsl);
        let rust: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($rust, $field) as u32)),*];
        assert_eq!(members, rust, "fields and offsets of {}", $wgsl);
    }};
}

#[test]
fn every_shader_validates() {
    for (name, src) in shaders::all() {
        module(&src, name);
    }
}

#[test]
fn rust_structs_match_their_wgsl_twins() {
    let eval = module(&shaders::eval(), "eval.wgsl");
    same_layout!(
        &eval,
        "Segment",
        PackedSegment,
        [x0, x1, x2, x3, t_hi, t_lo, inv_dt, dt, slow]
    );
    same_layout!(
        &eval,
        "Track",
        PackedTrack,
        [
            start_value,
            start_slope,
            end_value,
            end_slope,
            first_segment,
            segment_count,
            extrapolation,
            flags,
            duration_hi,
            duration_lo,
            t0_hi,
            t0_lo
        ]
    );
    same_layout!(&eval, "Query", PackedQuery, [track, flags, t_hi, t_lo]);
    same_layout!(
        &eval,
        "Params",
        PackedParams,
        [count, first, samples, flags, base, lanes, _pad1, _pad2]
    );
    let skeleton = module(&shaders::skeleton(), "skeleton.wgsl");
    same_layout!(
        &skeleton,
        "SkeletonPose",
        PackedPose,
        [clip, blend_clip, weight, _pad, t_hi, t_lo, b_hi, b_lo]
    );
    let sample = module(&shaders::sample(), "sample.wgsl");
    same_layout!(
        &sample,
        "Profile",
        PackedProfile,
        [
            kind,
            first_point,
            point_count,
            _pad0,
            ease_in,
            ease_out,
            _pad1,
            _pad2
        ]
    );
    same_layout!(
        &sample,
        "SampleQuery",
        PackedSampleQuery,
        [track, profile, tau, _pad]
    );
    same_layout!(
        &sample,
        "Agent",
        PackedAgent,
        [
            track,
            profile,
            loop_mode,
            side,
            start_hi,
            start_lo,
            inv_duration,
            duration_hi,
            duration_lo,
            offset,
            slot,
            attr_first,
            attr_mask,
            lane_base
        ]
    );
    same_layout!(
        &sample,
        "Frame",
        PackedFrame,
        [time_hi, time_lo, stride, attributes, up, missing]
    );
    same_layout!(&sample, "Grid", PackedGrid, [step, samples, table_base]);
    let bez = module(&shaders::bezier(), "bezier.wgsl");
    same_layout!(
        &bez,
        "Curve",
        PackedCurve,
        [first_point, point_count, _pad0, _pad1]
    );
    same_layout!(&bez, "CurveQuery", PackedCurveQuery, [curve, u]);
}

#[test]
fn shader_constants_match_rust() {
    let src = shaders::TYPES;
    for (name, value) in [
        ("EXTRAP_CLAMP", EXTRAP_CLAMP),
        ("EXTRAP_LINEAR", EXTRAP_LINEAR),
        ("TRACK_STEP", TRACK_STEP),
        ("QUERY_REVERSED", QUERY_REVERSED),
        ("PARAM_DERIVATIVE", PARAM_DERIVATIVE),
        ("PARAM_SLOTS", PARAM_SLOTS),
    ] {
        assert!(
            src.contains(&format!("const {name}: u32 = {value}u;")),
            "{name} = {value} in types.wgsl"
        );
    }
    use inbetween::packed::layout::{
        ROT_CUBIC, ROT_MASK, ROT_NLERP, ROT_SHIFT, ROT_SLERP, ROT_SQUAD,
    };
    for (name, value) in [
        ("ROT_SHIFT", ROT_SHIFT),
        ("ROT_MASK", ROT_MASK),
        ("ROT_SLERP", ROT_SLERP),
        ("ROT_NLERP", ROT_NLERP),
        ("ROT_SQUAD", ROT_SQUAD),
        ("ROT_CUBIC", ROT_CUBIC),
    ] {
        assert!(
            shaders::ROTATION.contains(&format!("const {name}: u32 = {value}u;")),
            "{name} = {value} in rotation.wgsl"
        );
    }
    let src = shaders::sample();
    for (name, value) in [
        ("PROFILE_CONSTANT", PROFILE_CONSTANT),
        ("PROFILE_SINE", PROFILE_SINE),
        ("PROFILE_EASE", PROFILE_EASE),
        ("PROFILE_TABLE", PROFILE_TABLE),
        ("LOOP_ONCE", LOOP_ONCE),
        ("LOOP_REPEAT", LOOP_REPEAT),
        ("LOOP_PING_PONG", LOOP_PING_PONG),
        ("LOOP_LIFE", LOOP_LIFE),
        ("SIDE_NONE", inbetween::packed::layout::SIDE_NONE),
        ("SIDE_PLANE", inbetween::packed::layout::SIDE_PLANE),
        ("SIDE_UP", inbetween::packed::layout::SIDE_UP),
        (
            "PARAM_NEWTON_SHIFT",
            inbetween::packed::layout::PARAM_NEWTON_SHIFT,
        ),
        (
            "PARAM_NEWTON_MASK",
            inbetween::packed::layout::PARAM_NEWTON_MASK,
        ),
    ] {
        assert!(
            src.contains(&format!("const {name}: u32 = {value}u;")),
            "{name} = {value} in sample.wgsl"
        );
    }
    assert!(shaders::eval().contains(&format!(
        "const WORKGROUP: u32 = {}u;",
        inbetween::gpu::WORKGROUP
    )));
    assert!(shaders::bezier().contains(&format!(
        "const MAX_POINTS: u32 = {}u;",
        inbetween::packed::MAX_POINTS
    )));
}

#[test]
fn split_step_makes_k_times_hi_exact() {
    for samples in [2u32, 3, 100, 1000, 4097, 1 << 20] {
        for step in [1.0 / 60.0, 0.1, 3.7, 1e-4, 12345.678] {
            let (hi, lo) = split_step(step, samples);
            // hi keeps 24 - b bits, so hi + lo carries about 48 - b bits
            let b = 32 - (samples - 1).leading_zeros();
            let tol = step * 2f64.powi(-(47 - b as i32));
            assert!(
                ((hi as f64 + lo as f64) - step).abs() <= tol,
                "samples {samples}, step {step}"
            );
            for k in [1u32, 7, samples / 2, samples - 1]
                .into_iter()
                .filter(|&k| k < samples)
            {
                let exact = k as f64 * hi as f64;
                assert_eq!(
                    (k as f32 * hi) as f64,
                    exact,
                    "samples {samples}, step {step}, k {k}"
                );
            }
        }
    }
}

/// Every `@group(0) @binding(N)` a stage declares is in the table the GPU
/// builds its bind group layout from, with the same kind of buffer.
fn bindings_match(m: &naga::Module, name: &str, table: &[(u32, Slot)]) -> usize {
    let mut seen = 0;
    for (_, v) in m.global_variables.iter() {
        let Some(rb) = &v.binding else { continue };
        assert_eq!(rb.group, 0, "{name}: {:?}", v.name);
        let slot = table
            .iter()
            .find(|(b, _)| *b == rb.binding)
            .map(|&(_, s)| s)
            .unwrap_or_else(|| panic!("{name}: binding {} is not in the table", rb.binding));
        let kind = match v.space {
            naga::AddressSpace::Uniform => Slot::Uniform,
            naga::AddressSpace::Storage { access }
                if access.contains(naga::StorageAccess::STORE) =>
            {
                Slot::ReadWrite
            }
            naga::AddressSpace::Storage { .. } => Slot::Read,
            other => panic!("{name}: {:?} in {other:?}", v.name),
        };
        assert_eq!(kind, slot, "{name}: binding {} ({:?})", rb.binding, v.name);
        seen += 1;
    }
    seen
}

#[test]
fn shader_bindings_match_the_rust_binding_tables() {
    let stages = [
        ("eval.wgsl", shaders::eval(), &STAGE_BINDINGS[..]),
        ("arclen.wgsl", shaders::arclen(), &STAGE_BINDINGS[..]),
        ("bezier.wgsl", shaders::bezier(), &STAGE_BINDINGS[..]),
        ("sample.wgsl", shaders::sample(), &SAMPLE_BINDINGS[..]),
        ("skeleton.wgsl", shaders::skeleton(), &SAMPLE_BINDINGS[..]),
    ];
    for (name, src, table) in stages {
        let m = module(&src, name);
        assert!(
            bindings_match(&m, name, table) >= 5,
            "{name} declares its bindings"
        );
    }
    // negative control: a declaration of the wrong kind is caught
    let bad = shaders::eval().replace(
        "@group(0) @binding(3) var<storage, read> queries",
        "@group(0) @binding(3) var<storage, read_write> queries",
    );
    let m = module(&bad, "bad");
    assert!(std::panic::catch_unwind(|| bindings_match(&m, "bad", &STAGE_BINDINGS)).is_err());
}
