//! The seeded draws of emitters: how many agents each makes and what it
//! draws for each, from a ChaCha8 stream (the same agents on every machine).

use super::defs::{EmitterDef, MAX_AGENTS, loop_of};
use super::dist::{Dist, Mix};
use crate::crowd::LoopMode;
use rand_chacha::ChaCha8Rng;

/// What an emitter draws for each agent, from its seed.
pub(super) struct Draws {
    /// The ChaCha8 seed.
    pub(super) seed: u64,
    pub(super) path: Mix,
    /// The start's distribution, or `None` for starts spaced by a rate.
    pub(super) start: Option<Dist>,
    /// `(rate, from)`: agent k starts at `from + k / rate` when `start` is
    /// `None`.
    pub(super) spaced: (f64, f64),
    /// The duration's distribution, or the speed's when `by_speed`.
    pub(super) timing: Dist,
    pub(super) by_speed: bool,
    pub(super) offset: Option<Dist>,
    pub(super) profile: Mix,
    pub(super) loop_mode: LoopMode,
}

/// One agent's draws.
pub(super) struct Drawn<'m> {
    pub(super) path: &'m str,
    pub(super) start: f64,
    /// A duration, or a speed when [`Draws::by_speed`].
    pub(super) timing: f64,
    pub(super) offset: f64,
    pub(super) profile: &'m str,
}

impl Draws {
    /// Agent `k`'s draws, in this order: its path, start, duration or
    /// speed, offset and profile.
    pub(super) fn draw<'m>(&'m self, k: usize, r: &mut ChaCha8Rng) -> Drawn<'m> {
        let path = self.path.draw(r);
        let start = match self.start {
            Some(d) => d.draw(r),
            None => self.spaced.1 + k as f64 / self.spaced.0,
        };
        let timing = self.timing.draw(r);
        let offset = self.offset.map_or(0.0, |d| d.draw(r));
        let profile = self.profile.draw(r);
        Drawn {
            path,
            start,
            timing,
            offset,
            profile,
        }
    }
}

/// How many agents an emitter makes: `count`, or one every `1/rate`
/// seconds over `[from, until)`.
pub(super) fn emitter_count(e: &EmitterDef) -> std::result::Result<usize, String> {
    match (e.count, e.rate) {
        (Some(n), None) => Ok(n),
        (None, Some(rate)) => {
            let (Some(from), Some(until)) = (e.from, e.until) else {
                return Err("a rate needs from and until".into());
            };
            if e.start.is_some() {
                return Err("a rate spaces the starts itself: no start with it".into());
            }
            if !(rate.is_finite() && rate > 0.0 && from.is_finite() && until.is_finite()) {
                return Err(format!(
                    "rate {rate} over [{from}, {until}]: expected finite numbers, the rate > 0"
                ));
            }
            let n = ((until - from) * rate).ceil().max(0.0);
            if n > MAX_AGENTS as f64 {
                return Err(format!(
                    "rate {rate} over [{from}, {until}] makes {n:e} agents, past the limit of {MAX_AGENTS}"
                ));
            }
            Ok(n as usize)
        }
        _ => Err("give one of count and rate".into()),
    }
}

/// What an emitter draws for each agent, checked.
pub(super) fn emitter_draws(e: EmitterDef) -> std::result::Result<Draws, String> {
    let start = match (e.start, e.from, e.until, e.rate) {
        (Some(d), _, _, _) => Some(d),
        (None, Some(a), Some(b), None) if a <= b => Some(Dist::Uniform(a, b)),
        (None, Some(a), Some(b), None) => return Err(format!("from {a} is after until {b}")),
        (None, from, _, None) => Some(Dist::Fixed(from.unwrap_or(0.0))),
        _ => None,
    };
    let (timing, by_speed) = match (e.duration, e.speed) {
        (Some(d), None) => (d, false),
        (None, Some(s)) => (s, true),
        _ => return Err("give one of duration and speed".into()),
    };
    let (lo, _) = timing.bounds();
    if lo.is_nan() || lo <= 0.0 {
        return Err(format!(
            "{} can reach {lo}: it must stay above 0",
            if by_speed { "speed" } else { "duration" }
        ));
    }
    Ok(Draws {
        seed: e.seed,
        path: e.path,
        start,
        spaced: (e.rate.unwrap_or(1.0), e.from.unwrap_or(0.0)),
        timing,
        by_speed,
        offset: e.offset,
        profile: e.profile.unwrap_or_else(|| Mix::one("constant")),
        loop_mode: loop_of(e.loop_mode.as_deref())?,
    })
}
