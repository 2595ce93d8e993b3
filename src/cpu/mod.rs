//! CPU evaluators in f32 that mirror the WGSL stages one to one (same
//! per-invocation functions, same names), over the same packed layout; the
//! crowd stage also eight agents at a time ([`lanes`], the same bits); and
//! the fast path ([`fast`]) for throughput.

pub mod arclen;
pub mod bezier;
pub mod eval;
pub mod fast;
pub mod lanes;
pub mod sample;
