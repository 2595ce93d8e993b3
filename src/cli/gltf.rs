//! `eval` and `info` on glTF files.

use super::output::emit;
use inbetween::gltf::{self, GltfAnimation, GltfFile, GltfOptions};
use inbetween::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The flags of every subcommand that reads a glTF file (`eval`, `info`,
/// `bake-texture`): how its rotation keys, buffers and tolerated faults
/// are taken.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub(super) struct GltfArgs {
    /// glTF: normalise rotation keys that are not unit length instead of failing.
    #[arg(long)]
    pub(super) normalize: bool,
    /// glTF: read buffer files wherever their URIs point (only for files you
    /// trust; by default only regular files inside the model's folder).
    #[arg(long)]
    pub(super) allow_outside_folder: bool,
    /// glTF: refuse what the specification forbids but players accept
    /// (without it: a notice on stderr).
    #[arg(long)]
    pub(super) strict: bool,
}

impl GltfArgs {
    /// The import options these flags ask for.
    pub(super) fn options(&self) -> GltfOptions {
        GltfOptions {
            normalize_rotations: self.normalize,
            allow_outside_folder: self.allow_outside_folder,
            strict: self.strict,
        }
    }
}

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
