//! What the `gltf` crate leaves unchecked and then indexes or unwraps,
//! checked first so that it is an error, not a panic; and the buffers,
//! read by the rules for external files.

use super::common::{GltfOptions, TargetPath, gltf_error};
use crate::error::Result;
use base64::Engine;
use std::path::Path;

/// Every buffer's bytes: the GLB chunk, a base64 data URI, or an external
/// file by [`read_external`]'s rules (none without a `base` folder); each
/// at least its `byteLength`.
pub(super) fn buffers(
    doc: &::gltf::Document,
    blob: Option<&Vec<u8>>,
    base: Option<&Path>,
    label: &str,
    options: GltfOptions,
) -> Result<Vec<Vec<u8>>> {
    let mut buffers: Vec<Vec<u8>> = vec![];
    for b in doc.buffers() {
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => blob.cloned().ok_or_else(|| {
                gltf_error(
                    label,
                    format!(
                        "buffer {} refers to a GLB chunk the file does not have",
                        b.index()
                    ),
                    None,
                )
            })?,
            ::gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (_, b64) = rest.split_once(";base64,").ok_or_else(|| {
                        gltf_error(
                            label,
                            format!("buffer {}: data URI is not base64", b.index()),
                            None,
                        )
                    })?;
                    base64::engine::general_purpose::STANDARD
                        .decode(b64)
                        .map_err(|e| {
                            gltf_error(label, format!("buffer {}: {e}", b.index()), None)
                        })?
                } else {
                    let Some(dir) = base else {
                        return Err(gltf_error(
                            label,
                            format!(
                                "buffer {}: external file '{uri}' without a folder to read it from",
                                b.index()
                            ),
                            None,
                        ));
                    };
                    read_external(dir, uri, b.length(), options.allow_outside_folder).map_err(
                        |m| gltf_error(label, format!("buffer {}: {m}", b.index()), None),
                    )?
                }
            }
        };
        if data.len() < b.length() {
            return Err(gltf_error(
                label,
                format!(
                    "buffer {} holds {} bytes, its byteLength says {}",
                    b.index(),
                    data.len(),
                    b.length()
                ),
                None,
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// Reads the external buffer `uri` (percent-encoded, relative to `dir`):
/// at most `length` bytes of a regular file. Unless `anywhere`, the file
/// must lie inside `dir` after every symlink and `..` is resolved, and
/// absolute paths and URIs with a scheme (`file:`, `http:`) are refused.
pub(super) fn read_external(
    dir: &Path,
    uri: &str,
    length: usize,
    anywhere: bool,
) -> std::result::Result<Vec<u8>, String> {
    use std::io::Read;
    let decoded = percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map_err(|_| format!("URI '{uri}' does not decode to UTF-8"))?;
    let real = crate::error::resolve_inside(dir, decoded.as_ref(), anywhere, "URI", "the model's")?;
    let meta = std::fs::metadata(&real).map_err(|e| format!("'{}': {e}", real.display()))?;
    if !meta.is_file() {
        return Err(format!(
            "'{}' is not a regular file; buffers are read from regular files only",
            real.display()
        ));
    }
    let f = std::fs::File::open(&real).map_err(|e| format!("'{}': {e}", real.display()))?;
    let mut data = vec![];
    f.take(length as u64)
        .read_to_end(&mut data)
        .map_err(|e| format!("'{}': {e}", real.display()))?;
    Ok(data)
}

/// What is checked on the file's JSON before the `gltf` crate reads it,
/// parsed once here: what the crate's validation indexes without checking
/// ([`positions`]), and the channels it cannot read
/// ([`extension_channels`]). JSON (or a GLB) the parser cannot read is
/// left to the `gltf` crate, which gives its position.
pub(super) fn precheck(bytes: &[u8], label: &str) -> Result<ExtensionChannels> {
    let glb = if bytes.starts_with(b"glTF") {
        match ::gltf::binary::Glb::from_slice(bytes) {
            Ok(glb) => Some(glb),
            Err(_) => return Ok(ExtensionChannels::default()),
        }
    } else {
        None
    };
    let json: &[u8] = glb.as_ref().map_or(bytes, |g| &g.json);
    // lossy: the gltf parser skips unknown fields without checking their
    // UTF-8, so a stray byte there must not hide the rest from these checks
    let text = String::from_utf8_lossy(json);
    let Ok(mut v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(ExtensionChannels::default());
    };
    positions(&v, label)?;
    extension_channels(&mut v, glb, label)
}

/// What the `gltf` crate's validation indexes without checking (1.4.1:
/// a mesh primitive's POSITION accessor), checked first so that it is an
/// error, not a panic.
fn positions(v: &serde_json::Value, label: &str) -> Result<()> {
    let accessors = v["accessors"].as_array().map_or(0, Vec::len);
    for (i, m) in v["meshes"].as_array().into_iter().flatten().enumerate() {
        for (j, p) in m["primitives"].as_array().into_iter().flatten().enumerate() {
            if let Some(pos) = p["attributes"]["POSITION"].as_u64()
                && pos as usize >= accessors
            {
                return Err(gltf_error(
                    label,
                    format!(
                        "meshes[{i}].primitives[{j}].attributes.POSITION: accessor {pos} does not exist ({accessors} accessors)"
                    ),
                    None,
                ));
            }
        }
    }
    Ok(())
}

/// The accessor types the specification allows for a sampler (the `gltf`
/// reader assumes them and panics on others): float scalar times; float
/// vec3 translation and scale; float or normalised-integer vec4 rotations
/// and scalar weights. (Sparse accessors are read: `accessor.rs`.)
pub(super) fn check_types(
    input: &::gltf::Accessor,
    output: &::gltf::Accessor,
    path: TargetPath,
) -> std::result::Result<(), String> {
    use ::gltf::accessor::{DataType as T, Dimensions as D};
    if input.data_type() != T::F32 || input.dimensions() != D::Scalar {
        return Err(format!(
            "input accessor {} is {:?} {:?}; key times are float scalars",
            input.index(),
            input.data_type(),
            input.dimensions()
        ));
    }
    let normalized_ok =
        matches!(output.data_type(), T::I8 | T::U8 | T::I16 | T::U16) && output.normalized();
    let ok = match path {
        TargetPath::Translation | TargetPath::Scale => {
            output.data_type() == T::F32 && output.dimensions() == D::Vec3
        }
        TargetPath::Rotation => {
            (output.data_type() == T::F32 || normalized_ok) && output.dimensions() == D::Vec4
        }
        TargetPath::Weights => {
            (output.data_type() == T::F32 || normalized_ok) && output.dimensions() == D::Scalar
        }
    };
    if !ok {
        return Err(format!(
            "output accessor {} is {:?} {:?}{}, not what glTF allows for {}",
            output.index(),
            output.data_type(),
            output.dimensions(),
            if output.normalized() {
                " normalized"
            } else {
                ""
            },
            path.name()
        ));
    }
    Ok(())
}

/// The file without the animation channels whose target an extension
/// defines (no `node`: `KHR_animation_pointer`'s, which animate materials,
/// cameras, lights …), which the `gltf` crate cannot read (its channel
/// target requires `node`).
#[derive(Default)]
pub(super) struct ExtensionChannels {
    /// the file without them (`.gltf` JSON or `.glb` with its JSON chunk
    /// replaced); `None` where there are none (the bytes as they were)
    pub bytes: Option<Vec<u8>>,
    /// one line each: animation, channel and extension, for "not imported"
    pub dropped: Vec<String>,
    /// per animation, the file's index of each channel kept
    pub index: Vec<Vec<usize>>,
    /// per animation, whether channels were taken out
    pub emptied: Vec<bool>,
}

/// Finds the channels whose target has no `node` and an extension
/// (named in `target.extensions`) in the file's JSON `v` (of `glb`, where it
/// is one), takes them out and numbers the others as the file does. A
/// target with neither `node` nor an extension, and a channel whose
/// sampler, target, path or node the parser would refuse by position only,
/// are errors naming the animation and channel.
fn extension_channels(
    v: &mut serde_json::Value,
    glb: Option<::gltf::binary::Glb>,
    label: &str,
) -> Result<ExtensionChannels> {
    let Some(animations) = v.get_mut("animations").and_then(|a| a.as_array_mut()) else {
        return Ok(ExtensionChannels::default());
    };
    let mut out = ExtensionChannels::default();
    for (ai, a) in animations.iter_mut().enumerate() {
        let name = a
            .get("name")
            .and_then(|n| n.as_str())
            .map_or_else(|| format!("animation{ai}"), str::to_owned);
        let mut kept = vec![];
        if let Some(channels) = a.get_mut("channels").and_then(|c| c.as_array_mut()) {
            let mut keep = vec![];
            for (ci, c) in channels.iter().enumerate() {
                // what the parser would report by position only, by
                // animation and channel
                let wrong = |what: &str| {
                    Err(gltf_error(
                        label,
                        format!("animation '{name}' channel {ci}: {what}"),
                        None,
                    ))
                };
                let target = &c["target"];
                if !c.is_object() {
                    return wrong("not an object");
                }
                if !c["sampler"].is_u64() {
                    return wrong("its sampler is missing or not an index");
                }
                if !target.is_object() {
                    return wrong("its target is missing or not an object");
                }
                if !target["path"].is_string() {
                    return wrong("its target has no path");
                }
                if let Some(node) = target.get("node") {
                    if !node.is_u64() {
                        return wrong("its target's node is not an index");
                    }
                    keep.push(true);
                    kept.push(ci);
                    continue;
                }
                let Some(ext) = target
                    .get("extensions")
                    .and_then(|e| e.as_object())
                    .filter(|e| !e.is_empty())
                else {
                    return Err(gltf_error(
                        label,
                        format!(
                            "animation '{name}' channel {ci}: the target has no node and no extension defines it"
                        ),
                        None,
                    ));
                };
                let names: Vec<&str> = ext.keys().map(String::as_str).collect();
                let pointer = ext
                    .get("KHR_animation_pointer")
                    .and_then(|p| p.get("pointer"))
                    .and_then(|p| p.as_str())
                    .map(|p| format!(" (pointer {p})"))
                    .unwrap_or_default();
                out.dropped.push(format!(
                    "animation '{name}' channel {ci}: its target is defined by {}{pointer}; only node translation, rotation, scale and weights are read",
                    names.join(", ")
                ));
                keep.push(false);
            }
            let before = channels.len();
            let mut k = keep.iter();
            channels.retain(|_| *k.next().unwrap_or(&true));
            out.emptied.push(channels.len() < before);
        } else {
            out.emptied.push(false);
        }
        out.index.push(kept);
    }
    if out.dropped.is_empty() {
        return Ok(ExtensionChannels::default());
    }
    let json = serde_json::to_vec(&*v)
        .map_err(|e| gltf_error(label, format!("rewriting the JSON: {e}"), None))?;
    out.bytes = Some(match glb {
        Some(g) => ::gltf::binary::Glb {
            header: g.header,
            json: json.into(),
            bin: g.bin,
        }
        .to_vec()
        .map_err(|e| gltf_error(label, format!("rewriting the GLB: {e}"), None))?,
        None => json,
    });
    Ok(out)
}
