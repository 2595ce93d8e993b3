//! The node hierarchy, skins and skinned mesh primitives (glTF 2.0,
//! "Nodes and Hierarchy", "Skins", "Skinned Mesh Attributes").
//!
//! Every node's parent is taken from its parent's `children`; a node that
//! is the child of two nodes, or a cycle, is an error naming the nodes. A
//! skin's joints must share a root (the closest common one is
//! [`GltfSkin::root`], which need not be a joint), its `skeleton` must be
//! that root or one of its ancestors, and its inverse bind matrices
//! (`MAT4` floats, identity without them) must number at least its
//! joints. A skinned primitive's `JOINTS_n` are unsigned bytes or shorts
//! below the skin's joint count; its `WEIGHTS_n` floats or normalised
//! unsigned bytes or shorts, not negative, summing over every set to more
//! than 0; a sum off 1 by more than the specification allows (for floats
//! the Khronos validator's 2e-7 per non-zero weight, for normalised
//! integers any: their raw sum must be 255 or 65535) is normalised with a
//! notice (refused with `strict`). Every set is read.

use super::accessor;
use ::gltf::accessor::{DataType, Dimensions};
use glam::DMat4;

/// A skin: its joints, their inverse bind matrices and its root.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfSkin {
    /// Its name, or `skin<index>`.
    pub name: String,
    /// Its index in the file.
    pub index: usize,
    /// The joints' nodes, in the skin's order (a vertex's joint `j` is
    /// node `joints[j]`).
    pub joints: Vec<usize>,
    /// One inverse bind matrix per joint (column-major, as the file's;
    /// identity where the skin has none).
    pub inverse_bind: Vec<DMat4>,
    /// The file's `skeleton` node, if it names one.
    pub skeleton: Option<usize>,
    /// The joints' closest common root: the deepest node that is the joints'
    /// ancestor or one of them.
    pub root: usize,
}

/// One skinned mesh primitive as a node uses it: its vertices and each
/// vertex's influences.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedPrimitive {
    /// The node that holds the mesh and the skin (its own transform does not
    /// apply to a skinned mesh).
    pub node: usize,
    /// The mesh.
    pub mesh: usize,
    /// The primitive's index in the mesh.
    pub primitive: usize,
    /// The skin ([`super::GltfFile::skins`]).
    pub skin: usize,
    /// `POSITION`.
    pub positions: Vec<[f32; 3]>,
    /// `NORMAL`, where the primitive has them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// The influence sets (`JOINTS_n`, `WEIGHTS_n` for n = 0, 1, …): per
    /// set, four joints (indices into the skin's joints) and four weights
    /// per vertex; over all sets each vertex's weights sum to 1 (normalised
    /// where the file's did not, with a notice).
    pub influences: Vec<InfluenceSet>,
    /// The triangles' vertex indices, three a triangle (`indices`, or
    /// `0 .. POSITION`'s count where the primitive has none); empty for a
    /// primitive that is not a triangle list (points, lines, strips and
    /// fans are not drawn).
    pub triangles: Vec<u32>,
    /// The material's `baseColorFactor` (linear RGBA; white without a
    /// material), the colour the crowd renderer shades a character with.
    pub base_color: [f32; 4],
}

/// One set of four influences per vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceSet {
    /// `JOINTS_n`: indices into the skin's joints.
    pub joints: Vec<[u16; 4]>,
    /// `WEIGHTS_n`, decoded (normalised integers by the specification's
    /// formulas).
    pub weights: Vec<[f32; 4]>,
}

/// Each node's parent from the nodes' `children`. Errors: a node that is
/// the child of two nodes (or twice of one), a node among its own
/// descendants.
pub(super) fn parents(doc: &::gltf::Document) -> Result<Vec<Option<usize>>, String> {
    let n = doc.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for node in doc.nodes() {
        for c in node.children() {
            let c = c.index();
            if let Some(p) = parent[c] {
                return Err(format!(
                    "node {c} is a child of node {p} and of node {}: the hierarchy must be trees",
                    node.index()
                ));
            }
            parent[c] = Some(node.index());
        }
    }
    // a cycle: walking up from a node meets a node of the same walk again;
    // a walk stops at a node an earlier walk finished (linear in the nodes)
    let mut walk = vec![usize::MAX; n];
    for start in 0..n {
        let mut at = Some(start);
        while let Some(p) = at {
            if walk[p] == start {
                return Err(format!(
                    "node {p} is its own ancestor: the hierarchy has a cycle"
                ));
            }
            if walk[p] != usize::MAX {
                break;
            }
            walk[p] = start;
            at = parent[p];
        }
    }
    Ok(parent)
}

/// The closest common root of `joints` (the deepest node that is each
/// joint or an ancestor of it), in time linear in the nodes walked: the
/// first joint's chain is marked, and every other joint walks up until it
/// meets the chain or a node an earlier walk went through. Err: a joint
/// whose root is not the first joint's, with both roots.
fn common_root(
    parent: &[Option<usize>],
    joints: &[usize],
) -> Result<usize, (usize, (usize, usize))> {
    // per node: where its walk up meets the first joint's chain (the
    // chain's index), or the root it ends at instead
    let mut meets: Vec<Option<Result<usize, usize>>> = vec![None; parent.len()];
    let mut chain = vec![joints[0]];
    chain.extend(ancestors(parent, joints[0]));
    for (k, &c) in chain.iter().enumerate() {
        meets[c] = Some(Ok(k));
    }
    let top = *chain.last().unwrap_or(&joints[0]);
    let mut highest = 0;
    let mut path = vec![];
    for &j in &joints[1..] {
        path.clear();
        let mut at = j;
        let found = loop {
            if let Some(m) = meets[at] {
                break m;
            }
            path.push(at);
            match parent[at] {
                Some(p) => at = p,
                None => break Err(at),
            }
        };
        for &v in &path {
            meets[v] = Some(found);
        }
        match found {
            Ok(k) => highest = highest.max(k),
            Err(root) => return Err((j, (top, root))),
        }
    }
    Ok(chain[highest])
}

/// `node`'s ancestors from its parent up to its root.
fn ancestors(parent: &[Option<usize>], node: usize) -> Vec<usize> {
    let mut out = vec![];
    let mut at = parent[node];
    while let Some(p) = at {
        out.push(p);
        at = parent[p];
    }
    out
}

/// Every skin of the file. Errors name the skin.
pub(super) fn skins(
    doc: &::gltf::Document,
    buffers: &[Vec<u8>],
    parent: &[Option<usize>],
) -> Result<Vec<GltfSkin>, String> {
    let mut out = vec![];
    for s in doc.skins() {
        let name = s
            .name()
            .map_or_else(|| format!("skin{}", s.index()), str::to_owned);
        let here = format!("skin {} ('{name}')", s.index());
        let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
        if joints.is_empty() {
            return Err(format!("{here} has no joints"));
        }
        let root = common_root(parent, &joints).map_err(|(j, roots)| {
            format!(
                "{here}: joints {} and {j} have no common root (their roots are nodes {} and {})",
                joints[0], roots.0, roots.1
            )
        })?;
        let skeleton = s.skeleton().map(|n| n.index());
        if let Some(k) = skeleton {
            if k != root && !ancestors(parent, root).contains(&k) {
                return Err(format!(
                    "{here}: its skeleton, node {k}, is neither the joints' closest common root (node {root}) nor an ancestor of it"
                ));
            }
        }
        let inverse_bind = match s.inverse_bind_matrices() {
            None => vec![DMat4::IDENTITY; joints.len()],
            Some(acc) => {
                if acc.dimensions() != Dimensions::Mat4 || acc.data_type() != DataType::F32 {
                    return Err(format!(
                        "{here}: inverse bind matrices accessor {} is {:?} of {:?}, not MAT4 of floats",
                        acc.index(),
                        acc.dimensions(),
                        acc.data_type()
                    ));
                }
                if acc.count() < joints.len() {
                    return Err(format!(
                        "{here}: inverse bind matrices accessor {} has {} matrices for {} joints",
                        acc.index(),
                        acc.count(),
                        joints.len()
                    ));
                }
                let v = accessor::read(&acc, buffers).map_err(|m| format!("{here}: {m}"))?;
                let m: Vec<DMat4> = v
                    .chunks_exact(16)
                    .take(joints.len())
                    .map(DMat4::from_cols_slice)
                    .collect();
                if let Some(i) = m.iter().position(|m| !m.is_finite()) {
                    return Err(format!(
                        "{here}: inverse bind matrix {i} (accessor {}) is not finite",
                        acc.index()
                    ));
                }
                m
            }
        };
        out.push(GltfSkin {
            name,
            index: s.index(),
            joints,
            inverse_bind,
            skeleton,
            root,
        });
    }
    Ok(out)
}

/// The Khronos validator's tolerance of a float weight sum: 2e-7 per
/// non-zero weight.
pub const WEIGHT_TOLERANCE: f64 = 2e-7;

/// Every skinned primitive of every node that has a skin and a mesh; what
/// the specification forbids but players accept (for the caller's
/// notices, or the error of `strict`); and what is not read (a primitive
/// without positions, which the specification lets a client skip). Errors
/// name the node, mesh, primitive and accessor.
#[allow(clippy::type_complexity)]
pub(super) fn skinned(
    doc: &::gltf::Document,
    buffers: &[Vec<u8>],
    skins: &[GltfSkin],
) -> Result<(Vec<SkinnedPrimitive>, Vec<String>, Vec<String>), String> {
    let mut out = vec![];
    let mut skipped = vec![];
    let mut notices = vec![];
    let mut tolerate = |what: String| -> Result<(), String> {
        notices.push(what);
        Ok(())
    };
    for node in doc.nodes() {
        let Some(skin) = node.skin() else { continue };
        let Some(mesh) = node.mesh() else {
            tolerate(format!(
                "node {} has skin {} but no mesh",
                node.index(),
                skin.index()
            ))?;
            continue;
        };
        let joints_in_skin = skins[skin.index()].joints.len();
        for (pi, p) in mesh.primitives().enumerate() {
            let here = format!(
                "node {} mesh {} ('{}') primitive {pi}",
                node.index(),
                mesh.index(),
                mesh.name().unwrap_or("")
            );
            let read_vec3 = |acc: &::gltf::Accessor, what: &str| -> Result<Vec<[f32; 3]>, String> {
                if acc.dimensions() != Dimensions::Vec3 || acc.data_type() != DataType::F32 {
                    return Err(format!(
                        "{here}: {what} accessor {} is {:?} of {:?}, not VEC3 of floats",
                        acc.index(),
                        acc.dimensions(),
                        acc.data_type()
                    ));
                }
                let v = accessor::read(acc, buffers).map_err(|m| format!("{here}: {m}"))?;
                let mut out = room(v.len() / 3, here.as_str(), what)?;
                out.extend(
                    v.chunks_exact(3)
                        .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]),
                );
                Ok(out)
            };
            let Some(pos) = p.get(&::gltf::Semantic::Positions) else {
                // (the specification lets a client skip a primitive without
                // positions; the gltf crate's validation refuses one first)
                skipped.push(format!("{here}: a skinned primitive without POSITION"));
                continue;
            };
            let positions = read_vec3(&pos, "POSITION")?;
            let normals = match p.get(&::gltf::Semantic::Normals) {
                Some(acc) => Some(read_vec3(&acc, "NORMAL")?),
                None => None,
            };
            let n = positions.len();
            let mut influences = influences_of(&here, &p, n, joints_in_skin, buffers)?;
            if influences.is_empty() {
                tolerate(format!(
                    "{here}: its node has a skin but it has no JOINTS_0 and WEIGHTS_0 (not skinned)"
                ))?;
                continue;
            }
            normalise(&here, &mut influences, &w_types(&p), &mut tolerate)?;
            let triangles = triangles_of(&here, &p, n, buffers)?;
            let base_color = p.material().pbr_metallic_roughness().base_color_factor();
            out.push(SkinnedPrimitive {
                node: node.index(),
                mesh: mesh.index(),
                primitive: pi,
                skin: skin.index(),
                positions,
                normals,
                influences,
                triangles,
                base_color,
            });
        }
    }
    Ok((out, notices, skipped))
}

/// An empty vector with room for `n` items of a primitive's `what`, or
/// the message that there is no memory for them (a file's accessor counts
/// are bounded by its buffers, or, sparse, by nothing: never an abort).
fn room<T>(n: usize, here: &str, what: &str) -> Result<Vec<T>, String> {
    crate::error::try_vec(n, what).map_err(|e| format!("{here}: {what}: {e}"))
}

/// The influence sets of `p` (`JOINTS_n` with `WEIGHTS_n`, n = 0, 1, …
/// while both are there) for its `n` vertices and a skin of
/// `joints_in_skin` joints.
fn influences_of(
    here: &str,
    p: &::gltf::Primitive,
    n: usize,
    joints_in_skin: usize,
    buffers: &[Vec<u8>],
) -> Result<Vec<InfluenceSet>, String> {
    let mut influences = vec![];
    for set in 0u32.. {
        let (j, w) = (
            p.get(&::gltf::Semantic::Joints(set)),
            p.get(&::gltf::Semantic::Weights(set)),
        );
        let (j, w) = match (j, w) {
            (None, None) => break,
            (Some(j), Some(w)) => (j, w),
            _ => {
                return Err(format!(
                    "{here}: JOINTS_{set} and WEIGHTS_{set} come in pairs; it has one of them"
                ));
            }
        };
        influences.push(influence_set(
            here,
            set,
            &j,
            &w,
            n,
            joints_in_skin,
            buffers,
        )?);
    }
    // sets are numbered from 0 without a gap: one past the gap is an error,
    // not an influence dropped in silence
    let read = influences.len() as u32;
    if let Some(k) = p
        .attributes()
        .filter_map(|(s, _)| match s {
            ::gltf::Semantic::Joints(k) | ::gltf::Semantic::Weights(k) => Some(k),
            _ => None,
        })
        .find(|&k| k > read)
    {
        return Err(format!(
            "{here}: it has JOINTS_{k} or WEIGHTS_{k} but no set {read}: the sets are numbered from 0 without a gap"
        ));
    }
    Ok(influences)
}

/// The triangles of `p` (mode TRIANGLES: its indices, each one of its `n`
/// vertices, or the vertices in order; none for other modes), whole
/// triangles only.
fn triangles_of(
    here: &str,
    p: &::gltf::Primitive,
    n: usize,
    buffers: &[Vec<u8>],
) -> Result<Vec<u32>, String> {
    Ok(match (p.mode(), p.indices()) {
        (::gltf::mesh::Mode::Triangles, Some(acc)) => {
            let v = accessor::read(&acc, buffers).map_err(|m| format!("{here}: {m}"))?;
            let mut t = room(v.len(), here, "indices")?;
            for x in v {
                if !(x >= 0.0 && x < n as f64 && x.fract() == 0.0) {
                    return Err(format!("{here}: index {x} is not one of its {n} vertices"));
                }
                t.push(x as u32);
            }
            t.truncate(t.len() - t.len() % 3);
            t
        }
        (::gltf::mesh::Mode::Triangles, None) => {
            let mut t = room(n - n % 3, here, "indices")?;
            t.extend(0..(n - n % 3) as u32);
            t
        }
        _ => vec![],
    })
}

/// The component type of each `WEIGHTS_n` of `p`, in order.
fn w_types(p: &::gltf::Primitive) -> Vec<DataType> {
    (0u32..)
        .map_while(|s| p.get(&::gltf::Semantic::Weights(s)))
        .map(|a| a.data_type())
        .collect()
}

/// One `JOINTS_n` / `WEIGHTS_n` pair, checked: VEC4 of the allowed types,
/// one element per vertex, joints below the skin's count, weights not
/// negative.
fn influence_set(
    here: &str,
    set: u32,
    j: &::gltf::Accessor,
    w: &::gltf::Accessor,
    vertices: usize,
    joints_in_skin: usize,
    buffers: &[Vec<u8>],
) -> Result<InfluenceSet, String> {
    if j.dimensions() != Dimensions::Vec4 || !matches!(j.data_type(), DataType::U8 | DataType::U16)
    {
        return Err(format!(
            "{here}: JOINTS_{set} accessor {} is {:?} of {:?}, not VEC4 of unsigned bytes or shorts",
            j.index(),
            j.dimensions(),
            j.data_type()
        ));
    }
    let wt = w.data_type();
    let w_ok = w.dimensions() == Dimensions::Vec4
        && (wt == DataType::F32 || (matches!(wt, DataType::U8 | DataType::U16) && w.normalized()));
    if !w_ok {
        return Err(format!(
            "{here}: WEIGHTS_{set} accessor {} is {:?} of {:?}{}, not VEC4 of floats or normalised unsigned bytes or shorts",
            w.index(),
            w.dimensions(),
            wt,
            if w.normalized() { " (normalised)" } else { "" }
        ));
    }
    for (a, what) in [(j, "JOINTS"), (w, "WEIGHTS")] {
        if a.count() != vertices {
            return Err(format!(
                "{here}: {what}_{set} accessor {} has {} elements for {vertices} vertices",
                a.index(),
                a.count()
            ));
        }
    }
    let jv = accessor::read(j, buffers).map_err(|m| format!("{here}: {m}"))?;
    let wv = accessor::read(w, buffers).map_err(|m| format!("{here}: {m}"))?;
    let mut joints = room(vertices, here, "JOINTS")?;
    let mut weights = room(vertices, here, "WEIGHTS")?;
    for (v, (jc, wc)) in jv.chunks_exact(4).zip(wv.chunks_exact(4)).enumerate() {
        let mut js = [0u16; 4];
        let mut ws = [0f32; 4];
        for k in 0..4 {
            if jc[k] >= joints_in_skin as f64 {
                return Err(format!(
                    "{here}: JOINTS_{set} accessor {} vertex {v}: joint {} past the skin's {joints_in_skin} joints",
                    j.index(),
                    jc[k]
                ));
            }
            if wc[k] < 0.0 || !wc[k].is_finite() {
                return Err(format!(
                    "{here}: WEIGHTS_{set} accessor {} vertex {v}: weight {} is negative or not finite",
                    w.index(),
                    wc[k]
                ));
            }
            js[k] = jc[k] as u16;
            ws[k] = wc[k] as f32;
        }
        joints.push(js);
        weights.push(ws);
    }
    Ok(InfluenceSet { joints, weights })
}

/// Each vertex's weights over all sets: a sum of 0 is an error; one off 1
/// by more than the specification allows is normalised (a notice).
fn normalise(
    here: &str,
    sets: &mut [InfluenceSet],
    types: &[DataType],
    tolerate: &mut dyn FnMut(String) -> Result<(), String>,
) -> Result<(), String> {
    let vertices = sets.first().map_or(0, |s| s.weights.len());
    let (mut off, mut first, mut worst) = (0usize, None, 0.0f64);
    for v in 0..vertices {
        let (mut sum, mut nonzero, mut raw_exact) = (0.0f64, 0usize, true);
        let mut raw_sum = 0.0f64;
        for (s, t) in sets.iter().zip(types) {
            for &x in &s.weights[v] {
                sum += f64::from(x);
                nonzero += usize::from(x != 0.0);
                // a normalised integer's raw value, back from its decoding
                match t {
                    DataType::U8 => raw_sum += (f64::from(x) * 255.0).round() / 255.0,
                    DataType::U16 => raw_sum += (f64::from(x) * 65535.0).round() / 65535.0,
                    _ => raw_exact = false,
                }
            }
        }
        if sum.is_nan() || sum <= 0.0 {
            return Err(format!(
                "{here}: vertex {v}: its weights sum to 0 (WEIGHTS_0{})",
                if sets.len() > 1 {
                    " and the further sets"
                } else {
                    ""
                }
            ));
        }
        let bad = if raw_exact && types.iter().all(|t| *t != DataType::F32) {
            (raw_sum - 1.0).abs() > 1e-12
        } else {
            // (the f32 sum, in order, as the validator forms it)
            let s32: f32 = sets
                .iter()
                .flat_map(|s| s.weights[v])
                .fold(0.0f32, |a, x| a + x);
            (f64::from(s32) - 1.0).abs() > WEIGHT_TOLERANCE * nonzero.max(1) as f64
        };
        if bad {
            off += 1;
            first.get_or_insert(v);
            worst = worst.max((sum - 1.0).abs());
            for s in sets.iter_mut() {
                for x in &mut s.weights[v] {
                    *x = (f64::from(*x) / sum) as f32;
                }
            }
        }
    }
    if let Some(v) = first {
        tolerate(format!(
            "{here}: {off} vertices' weights do not sum to 1 (the first vertex {v}, off by up to {worst:.3e}): normalised"
        ))?;
    }
    Ok(())
}
