//! A crowd evaluated on the CPU: each agent's τ, the f64 reference by
//! quadrature and root finding, and the f32 mirror of the GPU on one
//! thread or all; rephasing for long runs.

use super::{Agent, Crowd, LoopMode, check_frame_time, lane};
use crate::arclen::{ArcTable, Path};
use crate::cpu::fast::Threads;
use crate::cpu::lanes::crowd_agents;
use crate::cpu::sample::SampleInputs;
use crate::error::{Result, try_vec, zeroed};
use crate::packed::batch::Samples;
use crate::packed::layout::PackedAgent;
use glam::DVec4;
use rayon::prelude::*;
use std::mem::MaybeUninit;

impl Crowd {
    /// Moves every looping agent's start by whole periods (an even number
    /// for ping-pong) to just before `time`. Nothing an agent does changes,
    /// but the f32 paths (GPU and CPU), which subtract the start from the
    /// frame time in single precision, keep their full phase precision near
    /// `time`: call it now and then in a long-running simulation (then
    /// [`crate::gpu::Gpu::update_agents`]). Without it, at 10⁴ s the phase
    /// error is about 1e-5 of a period where the device keeps IEEE addition
    /// and up to 1e-3 where its compiler simplifies float expressions (Mesa).
    /// A character's clip phase ([`crate::crowd::characters`]) counts the legs walked
    /// since the start: moving the start moves the phase by those legs'
    /// cycles where they are not whole, so crowds of characters are not
    /// rephased.
    pub fn rephase(&mut self, time: f64) {
        for a in &mut self.agents {
            let period = match a.loop_mode {
                LoopMode::Once => continue,
                LoopMode::Loop => a.duration,
                LoopMode::PingPong => 2.0 * a.duration,
            };
            let k = ((time - a.start) / period).floor();
            if k.is_finite() {
                a.start += k * period;
            }
        }
    }

    /// τ and the direction sign of agent `a` at `time`, in f64.
    pub fn tau(a: &Agent, time: f64) -> (f64, f64) {
        let u = (time - a.start) / a.duration;
        match a.loop_mode {
            LoopMode::Once => (u.clamp(0.0, 1.0), 1.0),
            LoopMode::Loop => (u - u.floor(), 1.0),
            LoopMode::PingPong => {
                let x = (u / 2.0 - (u / 2.0).floor()) * 2.0;
                if x <= 1.0 { (x, 1.0) } else { (2.0 - x, -1.0) }
            }
        }
    }

    /// The f64 reference for agent `i` at `time`: position and heading (unit
    /// tangent in the direction of travel) at the exact constant-speed (or
    /// eased) point, `T(s)` by adaptive quadrature and safeguarded root
    /// finding to `10⁻¹²` of the path's length ([`ArcTable::exact`] and
    /// [`ArcTable::t_of_s_exact`]): no table of the crowd's size and none
    /// of its Newton steps, so the f32 paths are checked against the truth.
    /// An agent with an offset `d` walks its lane, `p + d λ n`
    /// ([`lane::LaneCurve`], `λ` its side's narrowing, [`Crowd::lanes`]):
    /// `T(s)` on the lane's own length, by quadrature of `|q'|` (no
    /// turning table: the engines' `S − d Θ` and narrowed lanes' lengths
    /// are checked against it); its heading is the lane's own tangent.
    /// `table` may pass the path's [`ArcTable::exact`] to save building it
    /// for agents without an offset (any other table of true lengths gives
    /// the same answer to within its accuracy).
    pub fn reference(&self, i: usize, time: f64, table: Option<&ArcTable>) -> (DVec4, DVec4) {
        let a = &self.agents[i];
        let path = &self.paths[a.path as usize];
        let (tau, sign) = Self::tau(a, time);
        let s = self.profiles[a.profile as usize].sigma(tau);
        let d = a.offset;
        let axis = lane::turn_axis(path.dim(), self.up).filter(|_| d != 0.0);
        let (p, v) = if let Some(axis) = axis {
            // the lane itself: its own length by quadrature of |p' + d n'|
            let lane = lane::LaneCurve {
                track: path,
                d,
                axis,
                // (a lane that never narrows is the plain offset curve)
                nodes: self.lanes[a.path as usize]
                    .as_ref()
                    .filter(|n| n.side(d).scale.iter().any(|&x| x != 1.0)),
            };
            let table = ArcTable::exact(&lane);
            let t = table.t_of_s_exact(&lane, s, 1e-12 * table.length());
            // (the lane's own tangent, the path's where it has none)
            let v = lane.velocity(t);
            (
                lane.point(t),
                if v == DVec4::ZERO {
                    path.velocity(t)
                } else {
                    v
                },
            )
        } else {
            let own;
            let table = match table {
                Some(t) => t,
                None => {
                    own = ArcTable::exact(path);
                    &own
                }
            };
            let t = table.t_of_s_exact(path, s, 1e-12 * table.length());
            (path.point(t), path.velocity(t))
        };
        let len = v.length();
        let h = if len > 0.0 { v / len } else { DVec4::ZERO } * sign;
        (p, h)
    }

    /// Every agent at `time` on the CPU (f32, the mirror of the GPU's
    /// `crowd` entry), on the calling thread: positions in `values`,
    /// headings in `derivs`.
    pub fn eval_cpu(&self, time: f64) -> Result<Samples> {
        self.eval_cpu_threads(time, Threads::One)
    }

    /// What the CPU mirror of the `crowd` stage reads.
    pub(crate) fn sample_inputs(&self) -> SampleInputs<'_> {
        SampleInputs {
            tracks: &self.batch.tracks,
            segments: &self.batch.segments,
            steps: &self.grids,
            tables: &self.tables,
            first: 0,
            turns: &self.turns,
            lane_lengths: &self.lane_fix.values,
            profiles: &self.packed_profiles.0,
            points: &self.packed_profiles.1,
            newton: self.newton,
        }
    }

    /// [`Crowd::eval_cpu`] on one thread or all of rayon's (same results).
    ///
    /// Errors: [`crate::Error::NonFiniteQuery`] for a NaN or infinite `time`,
    /// [`crate::Error::OutOfRange`] past [`crate::packed::layout::MAX_TIME`] (the GPU's
    /// [`crate::gpu::Gpu::crowd`] answers the same), [`crate::Error::HostMemory`].
    pub fn eval_cpu_threads(&self, time: f64, threads: Threads) -> Result<Samples> {
        check_frame_time(time)?;
        let inp = self.sample_inputs();
        let frame = self.frame(time);
        let agents = self.gpu_agents()?;
        let n = agents.len();
        let mut values: Vec<[f32; 4]> = try_vec(n, "crowd positions")?;
        let mut derivs: Vec<[f32; 4]> = try_vec(n, "crowd headings")?;
        // whole groups of eight agents per chunk, each chunk's outputs
        // zeroed and filled where it is computed
        const CHUNK: usize = 1024;
        type Out<'a> = &'a mut [MaybeUninit<[f32; 4]>];
        let work = |((a, v), d): ((&[PackedAgent], Out), Out)| {
            crowd_agents(&inp, a, &frame, zeroed(v), zeroed(d));
        };
        let (v, d) = (
            &mut values.spare_capacity_mut()[..n],
            &mut derivs.spare_capacity_mut()[..n],
        );
        match threads {
            Threads::One => agents
                .chunks(CHUNK)
                .zip(v.chunks_mut(CHUNK))
                .zip(d.chunks_mut(CHUNK))
                .for_each(work),
            Threads::All => agents
                .par_chunks(CHUNK)
                .zip(v.par_chunks_mut(CHUNK))
                .zip(d.par_chunks_mut(CHUNK))
                .for_each(work),
        }
        // SAFETY: both have capacity for `n` and their first `n` items were
        // all initialised above (the chunks cover `0 .. n`)
        unsafe {
            values.set_len(n);
            derivs.set_len(n);
        }
        Ok(Samples { values, derivs })
    }
}
