//! What the `gltf` crate leaves unchecked and then indexes or unwraps,
//! checked first so that it is an error, not a panic; and the buffers,
//! read by the rules for external files.

use super::{GltfOptions, TargetPath, gltf_error};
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

/// What the `gltf` crate's validation indexes without checking (1.4.1:
/// a mesh primitive's POSITION accessor), checked first so that it is an
/// error, not a panic.
pub(super) fn precheck(bytes: &[u8], label: &str) -> Result<()> {
    let json: std::borrow::Cow<[u8]> = if bytes.starts_with(b"glTF") {
        match ::gltf::binary::Glb::from_slice(bytes) {
            Ok(glb) => glb.json,
            Err(_) => return Ok(()), // the parser reports it
        }
    } else {
        bytes.into()
    };
    // lossy: the gltf parser skips unknown fields without checking their
    // UTF-8, so a stray byte there must not hide the rest from this check
    let text = String::from_utf8_lossy(&json);
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(()); // the parser reports it, with its position
    };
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
