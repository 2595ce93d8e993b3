//! A crowd's lanes: where agents with offsets walk beside their paths,
//! set up once when the crowd is made (each side's turning, narrowing and
//! the narrowed lanes' own lengths), and what the engines read of them.

use super::{Agent, Crowd, LaneFix, lane};
use crate::arclen;
use crate::error::{Result, try_vec};

impl Crowd {
    /// The lanes of the agents with offsets ([`lane`]): on each path with
    /// offset agents, each side's turning, its rate and narrowing at the
    /// table's grid times ([`lane::lane_nodes`] for the widest offset on
    /// that side), for the lane lengths `S − d Θ` the f32 engines invert;
    /// and each path's length.
    ///
    /// Errors: [`Error::HostMemory`].
    pub(super) fn with_lanes(mut self) -> Result<Self> {
        let widest = self.widest_offsets();
        let entries: usize = self.grids.iter().map(|g| g.samples as usize).sum();
        let mut turns = try_vec(entries, "lane turning tables")?;
        let mut lanes = Vec::with_capacity(self.paths.len());
        for (j, path) in self.paths.iter().enumerate() {
            let n = self.grids[j].samples as usize;
            let axis = lane::turn_axis(path.dim(), self.up).filter(|_| widest[j] != (0.0, 0.0));
            let Some(axis) = axis else {
                turns.extend(std::iter::repeat_n([[0.0, 0.0, 1.0, 0.0]; 2], n));
                lanes.push(None);
                continue;
            };
            let t: Vec<f64> = (0..n).map(|i| self.batch.grid_time(j, i, n)).collect();
            let nodes = lane::lane_nodes(path, &t, axis, widest[j]);
            let at = |s: &lane::SideNodes, i: usize| {
                [
                    s.theta[i] as f32,
                    s.kappa[i] as f32,
                    s.scale[i] as f32,
                    s.slot[i] as f32,
                ]
            };
            turns.extend((0..n).map(|i| [at(&nodes.left, i), at(&nodes.right, i)]));
            lanes.push(Some(nodes));
        }
        self.lengths = self.paths.iter().map(|p| arclen::length(p, 1e-9)).collect();
        self.turns = turns;
        self.lanes = lanes;
        self.with_lane_lengths()
    }

    /// The narrowed lanes' own lengths ([`lane::lane_lengths`]) for each
    /// offset of the agents on a side of a path that narrows (one set per
    /// path and offset, path after path, on all threads), and where each
    /// agent's are.
    ///
    /// Errors: [`Error::HostMemory`].
    pub(super) fn with_lane_lengths(mut self) -> Result<Self> {
        use rayon::prelude::*;
        let narrows = |a: &Agent| {
            self.lanes[a.path as usize]
                .as_ref()
                .is_some_and(|n| a.offset != 0.0 && n.side(a.offset).narrows())
        };
        let count = self.agents.iter().filter(|a| narrows(a)).count();
        let mut wanted: Vec<(u32, u64)> = try_vec(count, "narrowed lanes")?;
        wanted.extend(
            self.agents
                .iter()
                .filter(|a| narrows(a))
                .map(|a| (a.path, a.offset.to_bits())),
        );
        wanted.sort_unstable();
        wanted.dedup();
        let up = self.up;
        let sets: Vec<Vec<f64>> = wanted
            .par_iter()
            .map(|&(j, d)| {
                let path = &self.paths[j as usize];
                let (d, nodes) = (f64::from_bits(d), self.lanes[j as usize].as_ref());
                match (nodes, lane::turn_axis(path.dim(), up)) {
                    (Some(nodes), Some(axis)) => lane::lane_lengths(path, nodes, axis, d),
                    _ => vec![],
                }
            })
            .collect();
        let mut fix = LaneFix {
            values: vec![],
            path_start: vec![0; self.paths.len() + 1],
            agent: vec![],
        };
        if wanted.is_empty() {
            self.lane_fix = fix;
            return Ok(self);
        }
        fix.agent = try_vec(self.agents.len(), "narrowed lanes (per agent)")?;
        fix.agent.resize(self.agents.len(), (0, 0.0));
        let mut at = std::collections::HashMap::new();
        for (&(j, d), set) in wanted.iter().zip(&sets) {
            at.insert(
                (j, d),
                (fix.values.len() as u32, set.last().copied().unwrap_or(0.0)),
            );
            fix.values.extend(set.iter().map(|&x| x as f32));
            fix.path_start[j as usize + 1] = fix.values.len();
        }
        for j in 1..fix.path_start.len() {
            fix.path_start[j] = fix.path_start[j].max(fix.path_start[j - 1]);
        }
        for (a, slot) in self.agents.iter().zip(&mut fix.agent) {
            if let Some(&v) = at.get(&(a.path, a.offset.to_bits())) {
                *slot = v;
            }
        }
        self.lane_fix = fix;
        Ok(self)
    }

    /// Each path's widest offset to its left and to its right among the
    /// agents (0 where none).
    pub(super) fn widest_offsets(&self) -> Vec<(f64, f64)> {
        let mut widest = vec![(0.0f64, 0.0f64); self.paths.len()];
        for a in &self.agents {
            let w = &mut widest[a.path as usize];
            if a.offset > 0.0 {
                w.0 = w.0.max(a.offset);
            } else if a.offset < 0.0 {
                w.1 = w.1.max(-a.offset);
            }
        }
        widest
    }

    /// The length of agent `i`'s lane, which its duration walks: the
    /// path's `L`, less `d Θ` at its end on a lane of offset `d`, plus
    /// where it narrows the lane's own length there less `S − d Θ`
    /// ([`lane::lane_lengths`]).
    pub fn lane_length(&self, i: usize) -> f64 {
        let a = &self.agents[i];
        let j = a.path as usize;
        match &self.lanes[j] {
            Some(nodes) if a.offset != 0.0 => {
                let fix = self.lane_fix.agent.get(i).map_or(0.0, |f| f.1);
                nodes.lane_length(self.lengths[j], a.offset, fix)
            }
            _ => self.lengths[j],
        }
    }

    /// The narrowed lanes' own length corrections, in f32, path after path
    /// ([`lane::lane_lengths`] of each path's offsets on sides that narrow),
    /// and where each path's start (one more than the paths: the end).
    /// Agent `i`'s are from [`crate::packed::layout::PackedAgent::lane_base`].
    pub fn lane_corrections(&self) -> (&[f32], &[usize]) {
        (&self.lane_fix.values, &self.lane_fix.path_start)
    }

    /// The narrowest agent `i`'s lane gets (its offset times the least
    /// narrowing on its side of the path: the offset itself on a lane that
    /// is never narrowed).
    pub fn lane_narrowest(&self, i: usize) -> f64 {
        let a = &self.agents[i];
        match &self.lanes[a.path as usize] {
            Some(nodes) if a.offset != 0.0 => {
                let least = nodes
                    .side(a.offset)
                    .scale
                    .iter()
                    .copied()
                    .fold(1.0f64, f64::min);
                a.offset * least
            }
            _ => a.offset,
        }
    }

    /// Each path's lanes at its grid times (`None` on a path without
    /// offset agents).
    pub fn lanes(&self) -> &[Option<lane::LaneNodes>] {
        &self.lanes
    }

    /// Each table entry's lanes: `[Θ, λ κ, λ, slot]` ([`lane::SideNodes`];
    /// the slot as an f32 count) for the left side, then
    /// the right, laid out as [`Crowd::tables`] (no turning and no
    /// narrowing on paths without offset agents).
    pub fn turns(&self) -> &[[[f32; 4]; 2]] {
        &self.turns
    }
}
