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

pub(super) fn load(path: &Path, options: GltfOptions) -> Result<GltfFile> {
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

pub(super) fn pick<'f>(
    f: &'f GltfFile,
    path: &Path,
    name: Option<&str>,
) -> Result<&'f GltfAnimation> {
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
    if let Some(which) = a.joints {
        return joints(a, &f, anim, &times, which);
    }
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

/// The skin `name` names (by name or index), or the only one.
pub(super) fn pick_skin(f: &GltfFile, path: &Path, name: Option<&str>) -> Result<usize> {
    let names = || {
        f.skins
            .iter()
            .map(|s| format!("'{}'", s.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match name {
        Some(n) => f
            .skins
            .iter()
            .position(|s| s.name == n)
            .or_else(|| n.parse::<usize>().ok().filter(|&i| i < f.skins.len()))
            .ok_or_else(|| {
                Error::Usage(format!(
                    "{}: no skin '{n}'; it has {}",
                    path.display(),
                    names()
                ))
            }),
        None if f.skins.len() == 1 => Ok(0),
        None if f.skins.is_empty() => Err(Error::Usage(format!(
            "{}: the file has no skins",
            path.display()
        ))),
        None => Err(Error::Usage(format!(
            "{}: {} skins ({}); choose one with --skin",
            path.display(),
            f.skins.len(),
            names()
        ))),
    }
}

/// `eval --joints`: per time, each joint of the skin as the top three rows
/// of its matrix (`<joint>/m00 … m23`), the animation's pose clamped to
/// its range, by the f64 reference.
fn joints(
    a: &super::eval::EvalArgs,
    f: &GltfFile,
    anim: &GltfAnimation,
    times: &Times,
    which: super::eval::JointsArg,
) -> Result<()> {
    use inbetween::skeleton::{Pose, Skeleton, Space, Wrap};
    let skin = pick_skin(f, &a.file, a.skin.as_deref())?;
    let sk = Skeleton::from_gltf(f, skin)?;
    let space = match which {
        super::eval::JointsArg::World => Space::World,
        super::eval::JointsArg::Skin => Space::Skin,
    };
    let names: Vec<&str> = sk.joint_names();
    let names = super::table::unique_names(names.iter().copied());
    let mut cols = vec!["t".to_owned()];
    for n in &names {
        for r in 0..3 {
            for c in 0..4 {
                cols.push(format!("{n}/m{r}{c}"));
            }
        }
    }
    let shape = super::table::Shape {
        rows: times.len(),
        f64_columns: 1,
    };
    let mut table = a.out.table(&[], &cols, shape)?;
    let clip = f
        .animations
        .iter()
        .position(|x| std::ptr::eq(x, anim))
        .unwrap_or(0);
    let j = sk.joints.len().max(1);
    for range in times.chunks((super::table::CHUNK_EVALUATIONS / (12 * j)).max(1)) {
        let ts = times.chunk(range);
        let poses: Vec<Pose> = ts
            .iter()
            .map(|&t| Pose::new(clip, t, Wrap::Clamp))
            .collect();
        let m = sk.joint_matrices_f64(&poses, space)?;
        for (k, &t) in ts.iter().enumerate() {
            table.row(t);
            for (name, row) in names.iter().zip(&m[k * sk.joints.len()..]) {
                table.cells(name, "value", &row.map(|x| x as f32))?;
            }
            table.end_row()?;
        }
    }
    table.finish()
}

/// Lists animations, channels, key counts, interpolation and time ranges.
pub fn info(path: &Path, options: GltfOptions) -> Result<()> {
    let f = load(path, options)?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} node(s), {} animation(s), {} skin(s)",
        path.display(),
        f.nodes.len(),
        f.animations.len(),
        f.skins.len()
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
    for sk in &f.skins {
        let prims = f.skinned.iter().filter(|p| p.skin == sk.index).count();
        let _ = writeln!(
            s,
            "skin {} '{}': {} joint(s), closest common root node {} ('{}'), {} skinned primitive(s)",
            sk.index,
            sk.name,
            sk.joints.len(),
            sk.root,
            f.nodes[sk.root].name,
            prims
        );
    }
    for u in &f.unsupported {
        let _ = writeln!(s, "not imported: {u}");
    }
    emit(None, &s)
}
