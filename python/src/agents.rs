//! `Crowd(...)`'s arguments read: the agents' fields (a dict of arrays or
//! a structured array) and the particle groups' attribute tracks.

use crate::convert::{contiguous, index_of, value_error};
use crate::tracks::Track;
use inbetween::crowd::{Agent, LoopMode};
use numpy::{AllowTypeChange, PyArrayLike1};
use pyo3::prelude::*;

/// The agents of `Crowd(...)`'s `agents` (a dict of arrays or a structured
/// array), and each one's `particle` field (-1 for a walker).
pub(crate) fn agents_of(agents: &Bound<'_, PyAny>) -> PyResult<(Vec<Agent>, Vec<f64>)> {
    let col = |name: &str| -> PyResult<Option<Vec<f64>>> {
        match agents.get_item(name) {
            Ok(v) => {
                let a: PyArrayLike1<'_, f64, AllowTypeChange> =
                    contiguous(&v, &format!("agents[{name:?}]"), Some(1))?.extract()?;
                Ok(Some(a.as_array().to_vec()))
            }
            Err(_) => Ok(None),
        }
    };
    let need = |name: &str| -> PyResult<Vec<f64>> {
        col(name)?.ok_or_else(|| value_error(format!("agents: no '{name}' field")))
    };
    let (path, profile, start, duration) = (
        need("path")?,
        need("profile")?,
        need("start")?,
        need("duration")?,
    );
    let n = path.len();
    let lp = col("loop")?.unwrap_or_else(|| vec![0.0; n]);
    let offset = col("offset")?.unwrap_or_else(|| vec![0.0; n]);
    let kind = col("particle")?.unwrap_or_else(|| vec![-1.0; n]);
    for (name, c) in [
        ("profile", &profile),
        ("start", &start),
        ("duration", &duration),
        ("loop", &lp),
        ("offset", &offset),
        ("particle", &kind),
    ] {
        if c.len() != n {
            return Err(value_error(format!(
                "agents: '{name}' has {} entries, 'path' {n}",
                c.len()
            )));
        }
    }
    let agents: Vec<Agent> = (0..n)
        .map(|i| {
            let idx = |x: f64, what: &str| {
                index_of(x)
                    .ok_or_else(|| value_error(format!("agent {i}: {what} {x} is not an index")))
            };
            Ok(Agent {
                path: idx(path[i], "path")?,
                profile: idx(profile[i], "profile")?,
                start: start[i],
                duration: duration[i],
                offset: offset[i],
                loop_mode: match lp[i] {
                    0.0 => LoopMode::Once,
                    1.0 => LoopMode::Loop,
                    2.0 => LoopMode::PingPong,
                    x => {
                        return Err(value_error(format!(
                            "agent {i}: loop {x} is not 0 (once), 1 (repeat) or 2 (ping-pong)"
                        )));
                    }
                },
            })
        })
        .collect::<PyResult<_>>()?;
    Ok((agents, kind))
}

/// The attributes (by name, one size a name) of `Crowd(...)`'s particle
/// groups, each group's track per attribute, and each agent's group from
/// its `particle` field (-1: a walker).
#[allow(clippy::type_complexity)]
pub(crate) fn particle_groups(
    groups_in: Vec<std::collections::HashMap<String, PyRef<'_, Track>>>,
    loops: &[LoopMode],
    kind: &[f64],
) -> PyResult<(
    Vec<inbetween::crowd::Attribute>,
    Vec<Vec<Option<inbetween::Track>>>,
    Vec<Option<u32>>,
)> {
    // particle groups: attributes by name (one size a name), each
    // agent's group from its `particle` field (-1: a walker)
    let mut attributes: Vec<inbetween::crowd::Attribute> = vec![];
    for g in &groups_in {
        let mut names: Vec<&String> = g.keys().collect();
        names.sort();
        for name in names {
            let d = g[name].inner.dim();
            match attributes.iter().find(|a| &a.name == name) {
                Some(a) if a.dim != d => {
                    return Err(value_error(format!(
                        "particles: attribute '{name}' has {d} components in one group, {} in another",
                        a.dim
                    )));
                }
                Some(_) => {}
                None => attributes.push(inbetween::crowd::Attribute {
                    name: name.clone(),
                    dim: d,
                }),
            }
        }
    }
    let groups: Vec<Vec<Option<inbetween::Track>>> = groups_in
        .iter()
        .map(|g| {
            attributes
                .iter()
                .map(|a| g.get(&a.name).map(|t| t.inner.clone()))
                .collect()
        })
        .collect();
    let mut group = vec![None; kind.len()];
    for (i, &k) in kind.iter().enumerate() {
        if k == -1.0 {
            continue;
        }
        if !(k >= 0.0 && k.fract() == 0.0 && (k as usize) < groups.len()) {
            return Err(value_error(format!(
                "agent {i}: particle {k} is not -1 (a walker) or a group of the {} in particles",
                groups.len()
            )));
        }
        if loops[i] != LoopMode::Once {
            return Err(value_error(format!(
                "agent {i}: particles live once: loop must be 0"
            )));
        }
        group[i] = Some(k as u32);
    }
    Ok((attributes, groups, group))
}
