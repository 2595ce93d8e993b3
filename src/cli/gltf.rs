//! `eval` and `info` on glTF files.

use super::{Device, Format, emit, pick_gpu, render};
use inbetween::gltf::{self, ChannelTracks, GltfAnimation, GltfFile, GltfOptions};
use inbetween::{Error, Query, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Whether the file is glTF (by extension).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

fn load(path: &Path, normalize: bool) -> Result<GltfFile> {
    let f = gltf::load(
        path,
        GltfOptions {
            normalize_rotations: normalize,
        },
    )?;
    for u in &f.unsupported {
        eprintln!("inbetween: {}: not imported: {u}", path.display());
    }
    Ok(f)
}

fn pick<'f>(f: &'f GltfFile, path: &Path, name: Option<&str>) -> Result<&'f GltfAnimation> {
    let names = || {
        f.animations
            .iter()
            .map(|a| format!("'{}'", a.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match name {
        Some(n) => f.animation(n).ok_or_else(|| {
            Error::Io(format!(
                "{}: no animation '{n}'; it has {}",
                path.display(),
                names()
            ))
        }),
        None if f.animations.len() == 1 => Ok(&f.animations[0]),
        None if f.animations.is_empty() => Err(Error::Io(format!(
            "{}: the file has no animations",
            path.display()
        ))),
        None => Err(Error::Io(format!(
            "{}: {} animations ({}); choose one with --animation",
            path.display(),
            f.animations.len(),
            names()
        ))),
    }
}

/// Every channel of one animation at `times`: columns `node/path.x ...`
/// (weights `node/weights.0 ...`), derivatives `.dx ...` (angular velocity
/// `.wx .wy .wz` for rotations).
#[allow(clippy::too_many_arguments)]
pub fn eval(
    path: &Path,
    animation: Option<&str>,
    normalize: bool,
    times: Option<Vec<f64>>,
    samples: Option<usize>,
    derivative: bool,
    format: Format,
    device: Device,
    output: Option<&Path>,
) -> Result<()> {
    let f = load(path, normalize)?;
    let a = pick(&f, path, animation)?;
    let times = match (times, samples) {
        (Some(t), _) => t,
        (None, Some(n)) => {
            let (t0, tn) = a.range();
            super::grid_times(t0, tn, n)
        }
        (None, None) => vec![],
    };
    if let Some((i, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
        return Err(Error::NonFiniteQuery {
            query: i,
            value: *t,
        });
    }
    // per channel, per time: value and derivative components
    let mut vals: Vec<Vec<Vec<f64>>> = vec![vec![]; a.channels.len()];
    let mut ders: Vec<Vec<Vec<f64>>> = vec![vec![]; a.channels.len()];
    let gpu = pick_gpu(device)?.filter(|_| !a.channels.is_empty());
    if let Some(g) = gpu {
        let (batch, ranges) = a.batch()?;
        let up = g.upload(&batch)?;
        let queries: Vec<Query> = (0..batch.len())
            .flat_map(|j| times.iter().map(move |&t| Query { track: j as u32, t }))
            .collect();
        let out = g.read(&g.queries(&up, &queries, derivative)?)?;
        let nt = times.len();
        for (ci, c) in a.channels.iter().enumerate() {
            for k in 0..nt {
                let (mut v, mut d) = (vec![], vec![]);
                for j in ranges[ci].clone() {
                    let dim = batch.info[j].dim;
                    v.extend(out.values[j * nt + k][..dim].iter().map(|&x| f64::from(x)));
                    if derivative {
                        let dd = if matches!(c.tracks, ChannelTracks::Rotation(_)) {
                            3
                        } else {
                            dim
                        };
                        d.extend(out.derivs[j * nt + k][..dd].iter().map(|&x| f64::from(x)));
                    }
                }
                vals[ci].push(v);
                ders[ci].push(d);
            }
        }
    } else {
        for (ci, c) in a.channels.iter().enumerate() {
            for &t in &times {
                let (v, d) = c.eval(t);
                vals[ci].push(v);
                ders[ci].push(d);
            }
        }
    }
    let mut cols = vec!["t".to_owned()];
    for c in &a.channels {
        let n = c.name();
        cols.extend(c.component_names().iter().map(|s| format!("{n}.{s}")));
        if derivative {
            let d: Vec<String> = match c.tracks {
                ChannelTracks::Rotation(_) => ["wx", "wy", "wz"].map(String::from).to_vec(),
                _ => c
                    .component_names()
                    .iter()
                    .map(|s| format!("d{s}"))
                    .collect(),
            };
            cols.extend(d.iter().map(|s| format!("{n}.{s}")));
        }
    }
    // f32 round-trip digits, as for keyframe files
    let num = |x: f64| format!("{}", x as f32);
    let rows: Vec<Vec<String>> = times
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut row = vec![format!("{t}")];
            for ci in 0..a.channels.len() {
                row.extend(vals[ci][k].iter().map(|&x| num(x)));
                if derivative {
                    row.extend(ders[ci][k].iter().map(|&x| num(x)));
                }
            }
            row
        })
        .collect();
    emit(output, &render(format, &cols, &rows))
}

/// Lists animations, channels, key counts, interpolation and time ranges.
pub fn info(path: &Path, normalize: bool) -> Result<()> {
    let f = load(path, normalize)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} node(s), {} animation(s)",
        path.display(),
        f.nodes.len(),
        f.animations.len()
    );
    for a in &f.animations {
        let (t0, tn) = a.range();
        let _ = writeln!(
            s,
            "animation {} '{}': {} channel(s), t {t0} .. {tn}",
            a.index,
            a.name,
            a.channels.len()
        );
        for c in &a.channels {
            let (c0, cn) = c.range();
            let _ = writeln!(
                s,
                "  {}: {} component(s), {} key(s), {}, t {c0} .. {cn}",
                c.name(),
                c.components(),
                c.keys,
                c.sampler
            );
        }
    }
    for u in &f.unsupported {
        let _ = writeln!(s, "not imported: {u}");
    }
    emit(None, &s)
}
