//! `eval` and `info` on glTF files.

use super::table::Times;
use super::{emit, pick_gpu};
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

fn load(path: &Path, options: GltfOptions) -> Result<GltfFile> {
    let f = gltf::load(path, options)?;
    for u in &f.unsupported {
        eprintln!("inbetween: {}: not imported: {u}", path.display());
    }
    for n in &f.notices {
        eprintln!(
            "inbetween: {}: the glTF specification forbids this, read anyway (--strict refuses it): {n}",
            path.display()
        );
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
            Error::Usage(format!(
                "{}: no animation '{n}'; it has {}",
                path.display(),
                names()
            ))
        }),
        None if f.animations.len() == 1 => Ok(&f.animations[0]),
        None if f.animations.is_empty() => Err(Error::Usage(format!(
            "{}: the file has no animations",
            path.display()
        ))),
        None => Err(Error::Usage(format!(
            "{}: {} animations ({}); choose one with --animation",
            path.display(),
            f.animations.len(),
            names()
        ))),
    }
}

/// Every channel of one animation at the times of `a`: columns
/// `node/path.x ...` (weights `node/weights.0 ...`), derivatives `.dx ...`
/// (angular velocity `.wx .wy .wz` for rotations), streamed chunk by chunk.
pub fn eval(a: &super::eval::EvalArgs) -> Result<()> {
    let f = load(&a.file, a.gltf_options())?;
    let anim = pick(&f, &a.file, a.animation.as_deref())?;
    let times = Times::from_args(a.samples, a.times.as_deref(), a.at.as_deref(), || {
        anim.range()
    })?;
    let gpu = pick_gpu(a.dev.device)?;
    let derivative = a.derivative;
    let mut cols = vec!["t".to_owned()];
    let names: Vec<String> = anim.channels.iter().map(|c| c.name()).collect();
    let names = super::table::unique_names(names.iter().map(String::as_str));
    for (c, n) in anim.channels.iter().zip(&names) {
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
    let baker = anim.baker(super::device(gpu.as_ref()))?;
    let shape = super::table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let table = a.out.table(&[], &cols, shape)?;
    let width: usize = anim.channels.iter().map(|c| c.components()).sum();
    super::eval::stream(table, &times, width, derivative, &baker)
}

/// Lists animations, channels, key counts, interpolation and time ranges.
pub fn info(path: &Path, options: GltfOptions) -> Result<()> {
    let f = load(path, options)?;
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
