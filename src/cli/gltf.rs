//! `eval` and `info` on glTF files.

use super::{Device, Format, emit, pick_gpu, render};
use inbetween::gltf::{self, ChannelTracks, GltfAnimation, GltfFile, GltfOptions};
use inbetween::{Error, Result};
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
    let gpu = pick_gpu(device)?;
    let baked = a.bake(gpu.as_ref(), &times, derivative)?;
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
    let rows: Vec<Vec<String>> = times
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut row = vec![format!("{t}")];
            for b in &baked {
                let (n, d) = (b.components, b.deriv_components);
                row.extend(b.values[k * n..(k + 1) * n].iter().map(|x| format!("{x}")));
                if derivative {
                    row.extend(b.derivs[k * d..(k + 1) * d].iter().map(|x| format!("{x}")));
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
