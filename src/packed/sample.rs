//! Checks of packed sample queries, shared by the CPU mirror and the GPU.

use super::layout::PackedSampleQuery;

/// Checks sample queries: track and profile in range, finite τ.
pub fn check_sample_queries(
    queries: &[PackedSampleQuery],
    tracks: usize,
    profiles: usize,
) -> crate::Result<()> {
    use crate::Error;
    for (i, q) in queries.iter().enumerate() {
        if q.track as usize >= tracks {
            return Err(Error::BadQuery {
                query: i,
                track: q.track as usize,
                tracks,
            });
        }
        if q.profile as usize >= profiles {
            return Err(Error::BadQuery {
                query: i,
                track: q.profile as usize,
                tracks: profiles,
            });
        }
        if !q.tau.is_finite() {
            return Err(Error::NonFiniteQuery {
                query: i,
                value: q.tau as f64,
            });
        }
    }
    Ok(())
}
