//! Skinned glTF files written for the tests: a node hierarchy, skins,
//! skinned meshes and animations over one binary buffer, as GLB. Every
//! number in the JSON is an f32 written as the f64 it is, so that readers
//! that keep JSON numbers in f64 (three.js) and those that read them as
//! f32 (the `gltf` crate) hold the same values.

use serde_json::{Value, json};

/// The binary buffer and its views and accessors.
#[derive(Default)]
pub struct Bin {
    pub bytes: Vec<u8>,
    pub views: Vec<Value>,
    pub accessors: Vec<Value>,
}

/// `x` as the f64 of its f32.
pub fn f(x: f64) -> f64 {
    x as f32 as f64
}

impl Bin {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let offset = self.bytes.len();
        self.bytes.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    /// A float accessor of type `ty` (SCALAR, VEC3, VEC4, MAT4); scalars get
    /// their min and max (animation inputs need them).
    pub fn floats(&mut self, data: &[f64], ty: &str) -> usize {
        let comps = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            _ => unreachable!("{ty}"),
        };
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|&x| (x as f32).to_le_bytes())
            .collect();
        let v = self.view(&bytes);
        let mut acc = json!({"bufferView": v, "componentType": 5126, "count": data.len() / comps, "type": ty});
        if comps <= 3 {
            let col = |c: usize| data.iter().skip(c).step_by(comps).map(|&x| f(x));
            let min: Vec<f64> = (0..comps)
                .map(|c| col(c).fold(f64::INFINITY, f64::min))
                .collect();
            let max: Vec<f64> = (0..comps)
                .map(|c| col(c).fold(f64::NEG_INFINITY, f64::max))
                .collect();
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    /// An integer accessor of glTF component type `ctype` (5120 i8, 5121
    /// u8, 5122 i16, 5123 u16), `normalized` or not.
    pub fn ints(&mut self, data: &[i64], ctype: u32, ty: &str, normalized: bool) -> usize {
        let mut bytes = vec![];
        for &x in data {
            match ctype {
                5120 => bytes.push(x as i8 as u8),
                5121 => bytes.push(x as u8),
                5122 => bytes.extend_from_slice(&(x as i16).to_le_bytes()),
                _ => bytes.extend_from_slice(&(x as u16).to_le_bytes()),
            }
        }
        let comps = if ty == "VEC4" { 4 } else { 1 };
        let v = self.view(&bytes);
        let mut acc = json!({"bufferView": v, "componentType": ctype, "count": data.len() / comps, "type": ty});
        if normalized {
            acc["normalized"] = json!(true);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    /// `doc` (without buffers, views and accessors) with this buffer, as
    /// GLB bytes.
    pub fn glb(&self, mut doc: Value) -> Vec<u8> {
        doc["asset"] = json!({"version": "2.0"});
        doc["buffers"] = json!([{"byteLength": self.bytes.len()}]);
        doc["bufferViews"] = json!(self.views);
        doc["accessors"] = json!(self.accessors);
        glb(&serde_json::to_vec(&doc).unwrap(), &self.bytes)
    }
}

/// A GLB container of a JSON chunk and a binary chunk (each padded to 4
/// bytes: the JSON with spaces, the binary with zeros).
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut j = json.to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = vec![];
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}
