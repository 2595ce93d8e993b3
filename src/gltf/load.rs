//! The import itself: the file parsed (with the gltf crate's validation
//! and the checks it leaves out), its buffers, nodes, skins and skinned
//! primitives, then each animation's channels as tracks.

use super::checks::{self, ExtensionChannels, check_types, precheck};
use super::common::{GltfOptions, TargetPath, gltf_error};
use super::{GltfAnimation, GltfChannel, GltfFile, GltfNode, accessor, convert, skin};
use crate::clip::Transform;
use crate::error::{Error, Result};
use ::gltf::animation::Property;
use glam::{DQuat, DVec3};
use std::path::Path;

/// Loads a `.gltf` or `.glb` file; external buffers are read relative to
/// its folder (see [`GltfOptions::allow_outside_folder`]: by default only
/// regular files inside that folder, at most `byteLength` bytes each). Errors: [`Error::Io`] when a file cannot be read,
/// [`Error::Gltf`] for everything the file gets wrong (with the JSON line
/// and column where the parser gives them).
pub fn load(path: &Path, options: GltfOptions) -> Result<GltfFile> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    from_slice(&bytes, path.parent(), &path.display().to_string(), options)
}

/// Imports from bytes (`.gltf` JSON or `.glb`); `base` is where external
/// buffer files are looked up (none: they are an error); `label` names the
/// file in errors.
pub fn from_slice(
    bytes: &[u8],
    base: Option<&Path>,
    label: &str,
    options: GltfOptions,
) -> Result<GltfFile> {
    // (and channels whose target an extension defines: listed, not read)
    let ext = precheck(bytes, label)?;
    let g = parse(ext.bytes.as_deref().unwrap_or(bytes), label)?;
    let doc = &g.document;
    let mut ld = Load {
        label,
        options,
        notices: vec![],
        unsupported: ext.dropped.clone(),
    };
    let morph_targets = ld.morph_targets(doc)?;
    let buffers = checks::buffers(doc, g.blob.as_ref(), base, label, options)?;
    let parents = skin::parents(doc).map_err(|m| ld.err(m))?;
    let nodes = nodes_of(doc, &parents).map_err(|m| ld.err(m))?;
    let skins = skin::skins(doc, &buffers, &parents).map_err(|m| ld.err(m))?;
    let (skinned, skin_notices, not_read) =
        skin::skinned(doc, &buffers, &skins).map_err(|m| ld.err(m))?;
    for n in skin_notices {
        ld.tolerate(n)?;
    }
    ld.unsupported.extend(not_read);
    let file = FileParts {
        doc,
        ext: &ext,
        nodes: &nodes,
        buffers: &buffers,
        morph_targets: &morph_targets,
    };
    let animations = doc
        .animations()
        .map(|a| ld.animation(&file, &a))
        .collect::<Result<Vec<_>>>()?;
    Ok(GltfFile {
        nodes,
        animations,
        skins,
        skinned,
        unsupported: ld.unsupported,
        notices: ld.notices,
    })
}

/// The gltf crate's parse and validation, its errors at their line and
/// column (a panic inside it an error too).
fn parse(bytes: &[u8], label: &str) -> Result<::gltf::Gltf> {
    // the safety net for a panic inside the gltf crate's validation
    let parsed = std::panic::catch_unwind(|| ::gltf::Gltf::from_slice(bytes)).map_err(|_| {
        gltf_error(
            label,
            "the gltf crate failed on this file without an error message".into(),
            None,
        )
    })?;
    parsed.map_err(|e| match &e {
        ::gltf::Error::Deserialize(j) => {
            // the position once: serde_json's message ends with it too
            let text = j.to_string();
            let at = format!(" at line {} column {}", j.line(), j.column());
            let what = text.strip_suffix(&at).unwrap_or(&text);
            gltf_error(label, format!("{}:{}: {what}", j.line(), j.column()), None)
        }
        _ => gltf_error(label, e.to_string(), None),
    })
}

/// Every node's name, rest transform, parent and children. A rest
/// rotation of zero (or not finite) length is no rotation: an error that
/// names the node and its field (`rotation`, or the rotation of its
/// `matrix`); others are normalised.
fn nodes_of(
    doc: &::gltf::Document,
    parents: &[Option<usize>],
) -> std::result::Result<Vec<GltfNode>, String> {
    doc.nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            let name = n
                .name()
                .map_or_else(|| format!("node{}", n.index()), str::to_owned);
            let q = DQuat::from_array(r.map(f64::from));
            let len = q.length();
            if !(len.is_finite() && len > 1e-12) {
                let field = match n.transform() {
                    ::gltf::scene::Transform::Matrix { .. } => "the rotation of its \"matrix\"",
                    ::gltf::scene::Transform::Decomposed { .. } => "\"rotation\"",
                };
                return Err(format!(
                    "node {} ('{name}'): {field} {r:?} has length {len}: not a rotation (a unit quaternion [x, y, z, w])",
                    n.index()
                ));
            }
            Ok(GltfNode {
                name,
                rest: Transform {
                    translation: DVec3::from_array(t.map(f64::from)),
                    rotation: q.normalize(),
                    scale: DVec3::from_array(s.map(f64::from)),
                },
                parent: parents[n.index()],
                children: n.children().map(|c| c.index()).collect(),
            })
        })
        .collect()
}

/// What the channels are read against: the document, the channels an
/// extension took, the nodes, the buffers and each mesh's morph targets.
struct FileParts<'a> {
    doc: &'a ::gltf::Document,
    ext: &'a ExtensionChannels,
    nodes: &'a [GltfNode],
    buffers: &'a [Vec<u8>],
    morph_targets: &'a [usize],
}

/// What a load collects as it goes: the file's label, the options, and
/// what is listed rather than refused.
struct Load<'a> {
    label: &'a str,
    options: GltfOptions,
    notices: Vec<String>,
    unsupported: Vec<String>,
}

impl Load<'_> {
    /// The file's error with `message`.
    fn err(&self, message: String) -> Error {
        gltf_error(self.label, message, None)
    }

    /// A forbidden-but-tolerated case: a notice, or with `strict` an error.
    fn tolerate(&mut self, what: String) -> Result<()> {
        if self.options.strict {
            Err(self.err(format!("{what} (refused by --strict)")))
        } else {
            self.notices.push(what);
            Ok(())
        }
    }

    /// Each mesh's morph targets (its first primitive's: all have as
    /// many); a mesh whose default weights are not as many is tolerated.
    fn morph_targets(&mut self, doc: &::gltf::Document) -> Result<Vec<usize>> {
        let morph_targets: Vec<usize> = doc
            .meshes()
            .map(|m| {
                m.primitives()
                    .next()
                    .map_or(0, |p| p.morph_targets().count())
            })
            .collect();
        for m in doc.meshes() {
            let targets = morph_targets[m.index()];
            if let Some(w) = m.weights()
                && w.len() != targets
            {
                self.tolerate(format!(
                    "mesh {} ('{}'): {} default weights for {targets} morph targets",
                    m.index(),
                    m.name().unwrap_or(""),
                    w.len()
                ))?;
            }
        }
        Ok(morph_targets)
    }

    /// One animation: its name (or `animation<index>`) and channels.
    fn animation(
        &mut self,
        file: &FileParts<'_>,
        a: &::gltf::Animation<'_>,
    ) -> Result<GltfAnimation> {
        let aname = a
            .name()
            .map_or_else(|| format!("animation{}", a.index()), str::to_owned);
        let mut channels: Vec<GltfChannel> = vec![];
        let emptied = file.ext.emptied.get(a.index()).copied().unwrap_or(false);
        if a.channels().next().is_none() && !emptied {
            self.tolerate(format!("animation '{aname}' has no channels"))?;
        }
        for (i, c) in a.channels().enumerate() {
            // the channel's index in the file
            let ci = file
                .ext
                .index
                .get(a.index())
                .and_then(|v| v.get(i))
                .copied()
                .unwrap_or(i);
            let raw = &file.doc.as_json().animations[a.index()].channels[i].target;
            let at = ChannelAt {
                aname: &aname,
                ci,
                raw,
            };
            let channel = self.channel(file, &at, &c, &channels)?;
            channels.push(channel);
        }
        Ok(GltfAnimation {
            name: aname,
            index: a.index(),
            channels,
        })
    }
}

/// Where a channel is: its animation's name, its index in the file, and
/// its target as the JSON writes it.
struct ChannelAt<'a> {
    aname: &'a str,
    ci: usize,
    raw: &'a ::gltf::json::animation::Target,
}

impl Load<'_> {
    /// One channel: its target checked (the gltf crate's validation leaves
    /// channel targets unchecked, and its accessors unwrap them: the raw
    /// JSON first), its keys read and converted to tracks.
    fn channel(
        &mut self,
        file: &FileParts<'_>,
        at: &ChannelAt<'_>,
        c: &::gltf::animation::Channel<'_>,
        channels: &[GltfChannel],
    ) -> Result<GltfChannel> {
        let (aname, ci, raw) = (at.aname, at.ci, at.raw);
        if raw.node.value() >= file.nodes.len() {
            return Err(self.err(format!(
                "animation '{aname}' channel {ci}: node {} does not exist ({} nodes)",
                raw.node.value(),
                file.nodes.len()
            )));
        }
        if !matches!(raw.path, ::gltf::json::validation::Checked::Valid(_)) {
            return Err(self.err(format!(
                "animation '{aname}' channel {ci}: the target path is not translation, rotation, scale or weights"
            )));
        }
        let node = c.target().node();
        let node_name = file.nodes[node.index()].name.clone();
        let path = match c.target().property() {
            Property::Translation => TargetPath::Translation,
            Property::Rotation => TargetPath::Rotation,
            Property::Scale => TargetPath::Scale,
            Property::MorphTargetWeights => TargetPath::Weights,
        };
        let here = format!(
            "animation '{aname}' channel {ci} ({node_name}/{})",
            path.name()
        );
        if channels
            .iter()
            .any(|o| o.node == node.index() && o.path == path)
        {
            return Err(self.err(format!(
                "{here}: the node's {} is animated twice",
                path.name()
            )));
        }
        if matches!(node.transform(), ::gltf::scene::Transform::Matrix { .. })
            && path != TargetPath::Weights
        {
            // (imported over the matrix's decomposition: the specification
            // forbids a matrix on an animated node, players take it so)
            self.tolerate(format!(
                "{here}: node '{node_name}' has a matrix, which the specification forbids on an animated node; the channel applies over the matrix's decomposition"
            ))?;
        }
        let sampler = c.sampler();
        let (times, outputs) = self.keys(file, &sampler, path, &here)?;
        // weights: as many per key as the node's mesh has morph targets
        let targets = if path == TargetPath::Weights {
            let Some(mesh) = node.mesh() else {
                return Err(self.err(format!(
                    "{here}: node '{node_name}' has no mesh to take weights"
                )));
            };
            Some(convert::Morphs {
                count: file.morph_targets[mesh.index()],
                mesh: format!("mesh {} ('{}')", mesh.index(), mesh.name().unwrap_or("")),
                sampler: sampler.index(),
            })
        } else {
            None
        };
        let (kind, n, tracks, notice) = convert::channel_tracks(
            sampler.interpolation(),
            path,
            &times,
            &outputs,
            &node_name,
            &here,
            self.label,
            convert::Decoding {
                normalize: self.options.normalize_rotations,
                quantised: sampler.output().data_type() != ::gltf::accessor::DataType::F32,
                morphs: targets,
            },
        )?;
        if let Some(what) = notice {
            self.tolerate(what)?;
        }
        Ok(GltfChannel {
            node: node.index(),
            node_name,
            path,
            sampler: kind,
            keys: n,
            tracks,
        })
    }

    /// A sampler's key times and output elements, their types checked and
    /// the output's count bounded by the input's before either is read
    /// (a guard against allocating for a count nothing bounds: up to 2^16
    /// morph weights a key; the exact count is checked with the keys,
    /// `convert::channel_tracks`); what players accept tolerated.
    fn keys(
        &mut self,
        file: &FileParts<'_>,
        sampler: &::gltf::animation::Sampler<'_>,
        path: TargetPath,
        here: &str,
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        let (input, output) = (sampler.input(), sampler.output());
        check_types(&input, &output, path).map_err(|m| self.err(format!("{here}: {m}")))?;
        let read = |acc: &::gltf::Accessor| {
            accessor::read(acc, file.buffers).map_err(|m| self.err(format!("{here}: {m}")))
        };
        let cubic = sampler.interpolation() == ::gltf::animation::Interpolation::CubicSpline;
        let per_key = if cubic { 3 } else { 1 };
        let most = input
            .count()
            .saturating_mul(per_key)
            .saturating_mul(1 << 16);
        if output.count() > most {
            return Err(self.err(format!(
                "{here}: output accessor {}: {} output elements for {} keys",
                output.index(),
                output.count(),
                input.count()
            )));
        }
        let times = read(&input)?;
        let comps = output.dimensions().multiplicity();
        let outputs: Vec<Vec<f64>> = read(&output)?
            .chunks_exact(comps)
            .map(<[f64]>::to_vec)
            .collect();
        if input.min().is_none() || input.max().is_none() {
            self.tolerate(format!(
                "{here}: input accessor {} has no min and max",
                input.index()
            ))?;
        }
        if times.first().is_some_and(|&t| t < 0.0) {
            self.tolerate(format!("{here}: the first key time is {} < 0", times[0]))?;
        }
        if times.len() == 1 && cubic {
            self.tolerate(format!("{here}: a CUBICSPLINE sampler with one key"))?;
        }
        Ok((times, outputs))
    }
}
