//! Velocity profiles packed for f32 evaluation.

use super::layout::{PROFILE_CONSTANT, PROFILE_EASE, PROFILE_SINE, PROFILE_TABLE, PackedProfile};
use crate::error::{Error, Result};
use crate::velocity::Profile;

/// Packs profiles for the GPU: one [`PackedProfile`] each, table points after
/// one another. Errors: [`Error::BadProfile`] (naming the profile index).
pub fn pack_profiles(profiles: &[Profile]) -> Result<(Vec<PackedProfile>, Vec<[f32; 2]>)> {
    let mut out = Vec::with_capacity(profiles.len());
    let mut points = vec![];
    for (i, p) in profiles.iter().enumerate() {
        p.validate().map_err(|e| match e {
            Error::BadProfile(why) => Error::BadProfile(format!("profile {i}: {why}")),
            other => other,
        })?;
        let mut g = PackedProfile {
            kind: PROFILE_CONSTANT,
            first_point: points.len() as u32,
            point_count: 0,
            _pad0: 0,
            ease_in: 0.0,
            ease_out: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
        };
        match p {
            Profile::Constant => {}
            Profile::EaseInOutSine => g.kind = PROFILE_SINE,
            &Profile::Ease { ease_in, ease_out } => {
                g.kind = PROFILE_EASE;
                g.ease_in = ease_in as f32;
                g.ease_out = ease_out as f32;
            }
            Profile::Table(t) => {
                g.kind = PROFILE_TABLE;
                g.point_count = t.len() as u32;
                points.extend(t.iter().map(|&(a, b)| [a as f32, b as f32]));
            }
        }
        out.push(g);
    }
    Ok((out, points))
}

/// The profiles as the GPU's sample stage reads them (binding 8 of
/// [`crate::packed::layout::SAMPLE_BINDINGS`], WGSL `profile_words`): each
/// [`crate::packed::layout::PackedProfile`] as two `[u32; 4]`, then every
/// table profile's points as `[τ, σ, 0, 0]` (the `f32` bits), each profile's
/// `first_point` counting from the start of these words; and the number
/// of profiles. Errors: as [`pack_profiles`].
pub fn profile_words(profiles: &[Profile]) -> Result<(Vec<[u32; 4]>, usize)> {
    let (mut packed, points) = pack_profiles(profiles)?;
    let at = 2 * packed.len() as u32;
    for p in &mut packed {
        p.first_point += at;
    }
    let mut words: Vec<[u32; 4]> = bytemuck::cast_slice(&packed).to_vec();
    words.extend(
        points
            .iter()
            .map(|&[a, b]| [a.to_bits(), b.to_bits(), 0, 0]),
    );
    Ok((words, packed.len()))
}
