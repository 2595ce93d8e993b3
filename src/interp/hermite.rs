//! Hermite interpolation with explicit tangents.

use crate::error::{At, Error, Result};
use crate::keys::Key;
use crate::segment::CubicSegment;

/// One segment per key pair from the keys' own tangents (value per unit
/// time): segment i uses key i's outgoing and key i+1's incoming tangent, so
/// key 0 needs no incoming and the last key no outgoing tangent (a missing
/// one counts as zero for linear extrapolation).
///
/// Errors: [`Error::MissingTangent`] naming the key and side.
pub fn segments(channel: &str, keys: &[Key]) -> Result<Vec<CubicSegment>> {
    let mut out = Vec::with_capacity(keys.len().saturating_sub(1));
    for (i, k) in keys.windows(2).enumerate() {
        let (m_out, _) = k[0].tout.ok_or_else(|| Error::MissingTangent {
            at: At::key(channel, i),
            which: "out",
        })?;
        let (m_in, _) = k[1].tin.ok_or_else(|| Error::MissingTangent {
            at: At::key(channel, i + 1),
            which: "in",
        })?;
        out.push(CubicSegment::hermite(
            k[0].t, k[1].t, k[0].v, m_out, k[1].v, m_in,
        ));
    }
    Ok(out)
}
