//! `inbetween bake`: a keyframe file as one glTF animation.

use super::output;
use super::output::emit_bytes;
use super::output::outln;
use clap::ValueEnum;
use inbetween::json;
use inbetween::velocity::Profile;
use inbetween::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct BakeArgs {
    /// JSON keyframe file.
    pub(super) file: PathBuf,
    /// The glTF file to write: .glb (binary) or .gltf (JSON, buffer embedded).
    #[arg(short, long)]
    pub(super) output: PathBuf,
    /// Largest error of a resampled channel (distance in its units; radians
    /// for rotations).
    #[arg(long, default_value_t = 1e-4)]
    pub(super) max_error: f64,
    /// Resample at this many keys per second instead of adaptively (at most
    /// 10^6 keys a channel; more is refused).
    #[arg(long)]
    pub(super) rate: Option<f64>,
    /// Re-time every translation channel: constant, ease-sine or ease:A,B.
    #[arg(long)]
    pub(super) profile: Option<String>,
    /// The animation's name in the file.
    #[arg(long, default_value = "animation")]
    pub(super) name: String,
    /// The client the file is for: generic (CUBICSPLINE keys, as the glTF
    /// specification plays them) or blender (LINEAR keys placed so that
    /// Blender's importer, which drops CUBICSPLINE tangents and
    /// interpolates quaternions component-wise, plays them within
    /// --max-error).
    #[arg(long, value_enum, default_value = "generic")]
    pub(super) target: BakeTarget,
}

/// `bake --target`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum BakeTarget {
    /// Any glTF client that follows the specification.
    Generic,
    /// Blender's glTF importer (and others that drop CUBICSPLINE tangents).
    Blender,
}

pub(super) fn run(a: &BakeArgs) -> Result<()> {
    use inbetween::gltf::{ExportOptions, ExportTarget, GltfExport};
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("glb" | "gltf")) {
        return Err(Error::Usage(format!(
            "-o {}: bake writes .glb or .gltf files",
            a.output.display()
        )));
    }
    if super::gltf::is_gltf(&a.file) {
        return Err(Error::Usage(format!(
            "{}: bake takes a JSON keyframe file, this is glTF (`inbetween eval` and `info` read it)",
            a.file.display()
        )));
    }
    // the output must not replace the input it is made from
    if let (Ok(i), Ok(o)) = (a.file.canonicalize(), a.output.canonicalize()) {
        if i == o {
            return Err(Error::Usage(format!(
                "-o {}: that is the input file",
                a.output.display()
            )));
        }
    }
    let doc = json::load(&a.file)?;
    let options = ExportOptions {
        max_error: a.max_error,
        rate: a.rate,
        profile: a.profile.as_deref().map(Profile::parse).transpose()?,
        name: a.name.clone(),
        target: match a.target {
            BakeTarget::Generic => ExportTarget::Generic,
            BakeTarget::Blender => ExportTarget::Blender,
        },
    };
    let export = GltfExport::from_document(&doc, &options)?;
    for c in GltfExport::skipped(&doc) {
        super::progress::notice(format_args!("curve '{c}' has no time and is not exported"));
    }
    let bytes = if ext.as_deref() == Some("glb") {
        export.to_glb()?
    } else {
        export.to_gltf()?
    };
    // the report first: where it cannot be printed (a closed or full
    // standard output) no file is left behind
    for r in &export.report {
        let how = match r.measured_error {
            _ if r.exact => "exact".to_owned(),
            Some(e) if r.resampled => {
                format!("resampled, max error {e:.2e} (allowed {:e})", a.max_error)
            }
            Some(e) => format!(
                "its own keys, max error {e:.2e} in f32 (allowed {:e})",
                a.max_error
            ),
            None => "resampled".to_owned(),
        };
        outln!(
            "{} -> {}/{}: {} key{}, {}, {how}{}",
            r.channel,
            r.node,
            r.path.name(),
            r.keys,
            if r.keys == 1 { "" } else { "s" },
            r.sampler,
            r.note
                .as_deref()
                .map(|n| format!("; {n}"))
                .unwrap_or_default()
        );
    }
    // keys at a fixed --rate are what they are: where they play further
    // from the source than --max-error, that is said (the file is still
    // written, as asked)
    if let Some(rate) = a.rate {
        for r in &export.report {
            if let Some(e) = r.measured_error.filter(|&e| e > a.max_error) {
                eprintln!(
                    "inbetween: warning: channel '{}': at --rate {rate} its keys play up to {e:.2e} off, over --max-error {:e} (leave out --rate to place keys until they hold it)",
                    r.channel, a.max_error
                );
            }
        }
    }
    if a.target == BakeTarget::Generic && export.report.iter().any(|r| r.sampler == "CUBICSPLINE") {
        super::progress::notice(format_args!(
            "note: Blender's glTF importer drops CUBICSPLINE tangents (it plays such channels with automatic handles, far from these keys); for Blender bake with --target blender"
        ));
    }
    emit_bytes(Some(&a.output), &bytes)?;
    let said = output::say(format_args!("wrote {}", a.output.display()));
    if said.is_err() {
        let _ = std::fs::remove_file(&a.output);
    }
    said
}
