//! The glTF document being written: accessors in one buffer, nodes,
//! samplers and channels, the one animation and its scene.

use super::keys::Keys;
use crate::error::{Error, Result};
use crate::gltf::TargetPath;
use ::gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;

/// A glTF document being assembled: its JSON root and binary buffer.
pub(super) struct Doc {
    root: json::Root,
    bin: Vec<u8>,
    /// Nodes by name (a map: 10^5 channels took 132 s by linear search).
    nodes: std::collections::HashMap<String, u32>,
    samplers: Vec<json::animation::Sampler>,
    channels: Vec<json::animation::Channel>,
}

impl Doc {
    /// An empty document: the asset, no nodes.
    pub(super) fn new() -> Self {
        Doc {
            root: json::Root {
                asset: json::Asset {
                    generator: Some(format!("inbetween {}", env!("CARGO_PKG_VERSION"))),
                    version: "2.0".into(),
                    ..Default::default()
                },
                ..Default::default()
            },
            bin: vec![],
            nodes: Default::default(),
            samplers: vec![],
            channels: vec![],
        }
    }

    /// The node called `name`, made on first use.
    pub(super) fn node(&mut self, name: &str) -> u32 {
        if let Some(&i) = self.nodes.get(name) {
            return i;
        }
        let i = self.nodes.len() as u32;
        self.nodes.insert(name.to_owned(), i);
        self.root.push(json::Node {
            name: Some(name.to_owned()),
            ..Default::default()
        });
        i
    }

    /// Writes `keys` of channel `name` as a sampler and a channel on
    /// `node`'s `path` (`width` components; weights get their node a
    /// morph mesh).
    ///
    /// Errors: [`Error::Usage`] for a value, tangent or time beyond f32
    /// (glTF's numbers) and for key times that are one time in f32.
    pub(super) fn channel(
        &mut self,
        name: &str,
        node: u32,
        path: TargetPath,
        width: usize,
        keys: &Keys,
    ) -> Result<()> {
        // translations of 2 components get z = 0; weights need a mesh
        let out_width = if path == TargetPath::Translation || path == TargetPath::Scale {
            3
        } else {
            width
        };
        let mut flat: Vec<f32> = Vec::with_capacity(keys.elements.len() * out_width);
        for e in &keys.elements {
            for c in 0..out_width {
                let fill = if path == TargetPath::Scale { 1.0 } else { 0.0 };
                flat.push(e.get(c).copied().unwrap_or(fill) as f32);
            }
        }
        // what f32 (glTF's accessors) cannot hold is refused, not
        // written as Infinity
        if let Some(e) = flat.iter().find(|x| !x.is_finite()) {
            return Err(Error::Usage(format!(
                "channel '{name}': a value or tangent ({e}) is beyond f32, glTF's numbers; scale the channel down"
            )));
        }
        let times: Vec<f32> = keys.times.iter().map(|&t| t as f32).collect();
        if let Some(t) = keys.times.iter().find(|&&t| !(t as f32).is_finite()) {
            return Err(Error::Usage(format!(
                "channel '{name}': key time {t} is beyond f32, glTF's key times"
            )));
        }
        // glTF key times are f32 and must increase
        if let Some(w) = times.windows(2).find(|w| w[1] <= w[0]) {
            return Err(Error::Usage(format!(
                "channel '{name}': key times {} and {} are one time in f32 (glTF's key times); space the keys further apart or lower --rate",
                w[0], w[1]
            )));
        }
        let input = self.floats(&times, json::accessor::Type::Scalar, true);
        let ty = match path {
            TargetPath::Rotation => json::accessor::Type::Vec4,
            TargetPath::Weights => json::accessor::Type::Scalar,
            _ => json::accessor::Type::Vec3,
        };
        let output = self.floats(&flat, ty, false);
        if path == TargetPath::Weights {
            morph_mesh(self, node, width);
        }
        let interpolation = match keys.sampler {
            "STEP" => json::animation::Interpolation::Step,
            "LINEAR" => json::animation::Interpolation::Linear,
            _ => json::animation::Interpolation::CubicSpline,
        };
        self.samplers.push(json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input: json::Index::new(input),
            interpolation: Valid(interpolation),
            output: json::Index::new(output),
        });
        self.channels.push(json::animation::Channel {
            sampler: json::Index::new(self.samplers.len() as u32 - 1),
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node: json::Index::new(node),
                path: Valid(match path {
                    TargetPath::Translation => json::animation::Property::Translation,
                    TargetPath::Rotation => json::animation::Property::Rotation,
                    TargetPath::Scale => json::animation::Property::Scale,
                    TargetPath::Weights => json::animation::Property::MorphTargetWeights,
                }),
            },
            extensions: None,
            extras: Default::default(),
        });
        Ok(())
    }

    /// The finished document: the animation called `name` of every
    /// channel written, a scene of every node, the buffer padded to 4
    /// bytes.
    pub(super) fn finish(mut self, name: &str) -> (json::Root, Vec<u8>) {
        self.root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels: self.channels,
            name: Some(name.to_owned()),
            samplers: self.samplers,
        });
        let all: Vec<json::Index<json::Node>> =
            (0..self.nodes.len() as u32).map(json::Index::new).collect();
        let scene = self.root.push(json::Scene {
            extensions: None,
            extras: Default::default(),
            name: None,
            nodes: all,
        });
        self.root.scene = Some(scene);
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.root.push(json::Buffer {
            byte_length: USize64::from(self.bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        (self.root, self.bin)
    }

    /// Appends `data` to the buffer as one f32 accessor of `ty` (with its
    /// min and max where `minmax`); returns the accessor's index.
    fn floats(&mut self, data: &[f32], ty: json::accessor::Type, minmax: bool) -> u32 {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for x in data {
            self.bin.extend_from_slice(&x.to_le_bytes());
        }
        let view = self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(data.len() * 4),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: None,
            extensions: None,
            extras: Default::default(),
        });
        let comps = ty.multiplicity();
        let (min, max) = if minmax {
            let col = |c: usize| data.iter().skip(c).step_by(comps).copied();
            let min: Vec<f32> = (0..comps)
                .map(|c| col(c).fold(f32::INFINITY, f32::min))
                .collect();
            let max: Vec<f32> = (0..comps)
                .map(|c| col(c).fold(f32::NEG_INFINITY, f32::max))
                .collect();
            (Some(serde_json::json!(min)), Some(serde_json::json!(max)))
        } else {
            (None, None)
        };
        let acc = self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len() / comps),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: Default::default(),
            type_: Valid(ty),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        });
        acc.value() as u32
    }
}

/// Gives node `node` a one-triangle mesh with `n` morph targets (what a
/// weights channel needs to be valid glTF).
fn morph_mesh(d: &mut Doc, node: u32, n: usize) {
    let tri = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let pos = d.floats(&tri, json::accessor::Type::Vec3, true);
    let targets = (0..n)
        .map(|j| {
            let s = 0.1 * (j + 1) as f32;
            let disp = [0.0f32, 0.0, s, 0.0, 0.0, s, 0.0, 0.0, s];
            json::mesh::MorphTarget {
                positions: Some(json::Index::new(d.floats(
                    &disp,
                    json::accessor::Type::Vec3,
                    true,
                ))),
                normals: None,
                tangents: None,
            }
        })
        .collect();
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(
        Valid(json::mesh::Semantic::Positions),
        json::Index::new(pos),
    );
    let mesh = d.root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: None,
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: None,
            material: None,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: Some(targets),
        }],
        weights: Some(vec![0.0; n]),
    });
    d.root.nodes[node as usize].mesh = Some(mesh);
}
