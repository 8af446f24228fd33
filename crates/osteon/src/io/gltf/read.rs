//! The glTF reader: container (GLB chunks or JSON with buffers), node tree, skins,
//! meshes, animations.

use super::accessor::{self, err, item, opt_floats, opt_usize, Component, JsonError, Result};
use super::animation::skin_clips;
use super::materials::read_materials;
use super::morph::morph_animations;
use super::{Gltf, MeshAsset, MorphTarget, ParentJoint, Primitive, Skin};
use crate::io::Error;
use crate::math::Transform;
use crate::mesh::Mesh;
use crate::skeleton::{JointDef, Skeleton};
use crate::skin::SkinWeights;
use base64::Engine;
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use serde_json::Value;
use std::path::Path;

/// Reads a `.gltf` (buffers embedded as data URIs or in files beside it) or `.glb`.
pub fn read_gltf(path: impl AsRef<Path>) -> std::result::Result<Gltf, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let dir = path.parent().map(Path::to_path_buf);
    parse_gltf(&bytes, dir.as_deref()).map_err(|e| match e {
        ReadError::Json(j) => Error::Json {
            path: path.to_path_buf(),
            at: j.at,
            message: j.message,
        },
        ReadError::Io(e) => e,
    })
}

/// Why parsing failed: something in the document, or a buffer file.
#[derive(Debug)]
pub enum ReadError {
    Json(JsonError),
    Io(Error),
}

/// A document error at `at` as a [`ReadError`].
fn json_error(at: impl Into<String>, message: impl Into<String>) -> ReadError {
    ReadError::Json(JsonError {
        at: at.into(),
        message: message.into(),
    })
}

impl From<JsonError> for ReadError {
    fn from(e: JsonError) -> Self {
        ReadError::Json(e)
    }
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Json(j) => write!(f, "{}: {}", j.at, j.message),
            ReadError::Io(e) => write!(f, "{e}"),
        }
    }
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F534A;
const CHUNK_BIN: u32 = 0x004E4942;

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// Splits a GLB into its JSON and binary chunks.
fn glb_chunks(b: &[u8]) -> Result<(&[u8], Option<&[u8]>)> {
    let version = u32_at(b, 4).unwrap_or(0);
    if version != 2 {
        return err("GLB header", format!("expected version 2, found {version}"));
    }
    let total = u32_at(b, 8).unwrap_or(0) as usize;
    if total > b.len() || total < 20 {
        return err(
            "GLB header",
            format!("declares {total} bytes, the file has {}", b.len()),
        );
    }
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    while at + 8 <= total {
        let len = u32_at(b, at).unwrap_or(0) as usize;
        let kind = u32_at(b, at + 4).unwrap_or(0);
        let start = at + 8;
        if start + len > total {
            return err(
                format!("GLB chunk at byte {at}"),
                format!("{len} bytes run past the end of the file"),
            );
        }
        match kind {
            CHUNK_JSON if json.is_none() => json = Some(&b[start..start + len]),
            CHUNK_BIN if bin.is_none() => bin = Some(&b[start..start + len]),
            _ => {}
        }
        at = start + len.div_ceil(4) * 4;
    }
    match json {
        Some(j) => Ok((j, bin)),
        None => err("GLB", "no JSON chunk"),
    }
}

fn load_buffers(
    doc: &Value,
    bin: Option<&[u8]>,
    dir: Option<&Path>,
) -> std::result::Result<Vec<Vec<u8>>, ReadError> {
    let mut out = Vec::new();
    let list = doc
        .get("buffers")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (i, b) in list.iter().enumerate() {
        let at = format!("buffers[{i}]");
        let len = accessor::req_usize(b, &at, "byteLength")?;
        let data: Vec<u8> = match b.get("uri").and_then(Value::as_str) {
            None => match (i, bin) {
                (0, Some(bin)) => bin.to_vec(),
                _ => {
                    return Err(json_error(
                        format!("{at}.uri"),
                        "no uri, and not the GLB binary chunk",
                    ))
                }
            },
            Some(uri) if uri.starts_with("data:") => {
                let Some(comma) = uri.find(',') else {
                    return Err(json_error(
                        format!("{at}.uri"),
                        "a data URI without a comma",
                    ));
                };
                if !uri[..comma].ends_with(";base64") {
                    return Err(json_error(
                        format!("{at}.uri"),
                        "only base64 data URIs are supported",
                    ));
                }
                base64::engine::general_purpose::STANDARD
                    .decode(&uri[comma + 1..])
                    .map_err(|e| JsonError {
                        at: format!("{at}.uri"),
                        message: format!("invalid base64: {e}"),
                    })?
            }
            Some(uri) => {
                let rel = percent_decode(uri);
                if rel.contains("..") || Path::new(&rel).is_absolute() {
                    return Err(json_error(
                        format!("{at}.uri"),
                        format!("{uri:?} leaves the file's folder"),
                    ));
                }
                let p = dir.unwrap_or(Path::new(".")).join(&rel);
                std::fs::read(&p).map_err(|e| ReadError::Io(Error::io(&p, e)))?
            }
        };
        if data.len() < len {
            return Err(json_error(
                format!("{at}.byteLength"),
                format!("declares {len} bytes, the data has {}", data.len()),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// `%20`-style escapes of a URI decoded (bytes, so that any text is safe).
pub(super) fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push(h * 16 + l);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A node's local transform (TRS, or a matrix decomposed).
fn node_transform(n: &Value, at: &str) -> Result<Transform> {
    if let Some(m) = opt_floats(n, at, "matrix", 16)? {
        let m = Mat4::from_cols_array(&m.try_into().expect("16 values"));
        return Ok(Transform::from_mat4(&m));
    }
    let t =
        opt_floats(n, at, "translation", 3)?.map_or(Vec3::ZERO, |v| Vec3::new(v[0], v[1], v[2]));
    let r = opt_floats(n, at, "rotation", 4)?
        .map_or(Quat::IDENTITY, |v| Quat::from_xyzw(v[0], v[1], v[2], v[3]));
    let s = opt_floats(n, at, "scale", 3)?.map_or(Vec3::ONE, |v| Vec3::new(v[0], v[1], v[2]));
    let len = r.length();
    if (len - 1.0).abs() > 1e-2 {
        return err(
            format!("{at}.rotation"),
            format!("expected a unit quaternion, found length {len}"),
        );
    }
    Ok(Transform {
        rotation: r / len,
        translation: t,
        scale: s,
    })
}

/// The node tree: local transforms, parents, world matrices, names.
pub(super) struct Nodes {
    pub local: Vec<Transform>,
    pub parent: Vec<Option<usize>>,
    pub world: Vec<Mat4>,
    pub names: Vec<String>,
    /// Depth-first visiting order from the roots.
    pub order: Vec<usize>,
}

fn nodes(doc: &Value) -> Result<Nodes> {
    let list = doc
        .get("nodes")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let n = list.len();
    let mut local = Vec::with_capacity(n);
    let mut parent = vec![None; n];
    let mut names = Vec::with_capacity(n);
    for (i, node) in list.iter().enumerate() {
        let at = format!("nodes[{i}]");
        local.push(node_transform(node, &at)?);
        names.push(
            node.get("name")
                .and_then(Value::as_str)
                .map_or_else(|| format!("node{i}"), str::to_string),
        );
        if let Some(children) = node.get("children") {
            let Some(arr) = children.as_array() else {
                return err(
                    format!("{at}.children"),
                    "expected an array of node indices",
                );
            };
            for (k, c) in arr.iter().enumerate() {
                let c = c.as_u64().map(|c| c as usize).filter(|&c| c < n);
                let Some(c) = c else {
                    return err(
                        format!("{at}.children[{k}]"),
                        format!("expected a node index below {n}"),
                    );
                };
                if parent[c].is_some() || c == i {
                    return err(
                        format!("{at}.children[{k}]"),
                        format!("node {c} has two parents, or is its own"),
                    );
                }
                parent[c] = Some(i);
            }
        }
    }
    // Depth-first order; a node never reached from a root is part of a cycle.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, node) in list.iter().enumerate() {
        if let Some(arr) = node.get("children").and_then(Value::as_array) {
            children[i] = arr
                .iter()
                .filter_map(|c| c.as_u64().map(|c| c as usize))
                .collect();
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<usize> = (0..n).filter(|&i| parent[i].is_none()).rev().collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(children[i].iter().rev());
    }
    if order.len() != n {
        let lost = (0..n).find(|i| !order.contains(i)).unwrap_or(0);
        return err(format!("nodes[{lost}]"), "the node hierarchy has a cycle");
    }
    let mut world = vec![Mat4::IDENTITY; n];
    for &i in &order {
        let m = local[i].to_mat4();
        world[i] = parent[i].map_or(m, |p| world[p] * m);
    }
    Ok(Nodes {
        local,
        parent,
        world,
        names,
        order,
    })
}

/// Unique names: a repeated name gets `_2`, `_3` ...
fn unique(names: Vec<String>) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    names
        .into_iter()
        .map(|n| {
            let mut m = n.clone();
            let mut k = 2;
            while !seen.insert(m.clone()) {
                m = format!("{n}_{k}");
                k += 1;
            }
            m
        })
        .collect()
}

struct SkinLayout {
    skin: Skin,
    /// skeleton index of each entry of the glTF `joints` list.
    from_gltf: Vec<usize>,
}

fn skin(doc: &Value, buffers: &[Vec<u8>], nodes: &Nodes, index: usize) -> Result<SkinLayout> {
    let at = format!("skins[{index}]");
    let s = item(doc, "skins", index, "skins")?;
    let joints: Vec<usize> = match s.get("joints").and_then(Value::as_array) {
        Some(a) if !a.is_empty() => a
            .iter()
            .enumerate()
            .map(|(k, j)| match j.as_u64() {
                Some(j) if (j as usize) < nodes.local.len() => Ok(j as usize),
                _ => err(
                    format!("{at}.joints[{k}]"),
                    format!("expected a node index below {}", nodes.local.len()),
                ),
            })
            .collect::<Result<_>>()?,
        _ => {
            return err(
                format!("{at}.joints"),
                "expected a non-empty array of node indices",
            )
        }
    };
    let mut in_skin = vec![None; nodes.local.len()];
    for (k, &j) in joints.iter().enumerate() {
        if in_skin[j].is_some() {
            return err(
                format!("{at}.joints[{k}]"),
                format!("node {j} is listed twice"),
            );
        }
        in_skin[j] = Some(k);
    }
    let ibm: Vec<Mat4> = match opt_usize(s, &at, "inverseBindMatrices")? {
        Some(a) => {
            let d = accessor::read(
                doc,
                buffers,
                a,
                &format!("{at}.inverseBindMatrices"),
                &["MAT4"],
                &[Component::F32],
            )?;
            if d.count() < joints.len() {
                return err(
                    format!("accessors[{a}].count"),
                    format!(
                        "{} inverse bind matrices for {} joints",
                        d.count(),
                        joints.len()
                    ),
                );
            }
            (0..joints.len())
                .map(|i| {
                    let e: Vec<f32> = d.element(i).iter().map(|&v| v as f32).collect();
                    Mat4::from_cols_array(&e.try_into().expect("16 values"))
                })
                .collect()
        }
        None => vec![Mat4::IDENTITY; joints.len()],
    };
    // Skeleton order: the joints as a depth-first walk of the node tree meets them,
    // so that parents come first; a joint's parent is its nearest joint ancestor.
    let order: Vec<usize> = nodes
        .order
        .iter()
        .copied()
        .filter(|&n| in_skin[n].is_some())
        .collect();
    let mut skel_index = vec![usize::MAX; nodes.local.len()];
    for (i, &n) in order.iter().enumerate() {
        skel_index[n] = i;
    }
    let joint_parent = |n: usize| {
        let mut p = nodes.parent[n];
        while let Some(q) = p {
            if in_skin[q].is_some() {
                return Some(q);
            }
            p = nodes.parent[q];
        }
        None
    };
    // The nodes above the first root make the root transform; other roots with other
    // ancestors get theirs folded into their rest transform.
    let above = |n: usize| nodes.parent[n].map_or(Mat4::IDENTITY, |p| nodes.world[p]);
    let root_transform = above(order[0]);
    let root_inv = root_transform.inverse();
    let names = unique(order.iter().map(|&n| nodes.names[n].clone()).collect());
    let mut defs = Vec::with_capacity(order.len());
    for (i, &n) in order.iter().enumerate() {
        let parent = joint_parent(n);
        let rest = match parent {
            // Non-joint nodes between two joints: their transforms fold in.
            Some(p) if nodes.parent[n] != Some(p) => {
                Transform::from_mat4(&(nodes.world[p].inverse() * nodes.world[n]))
            }
            Some(_) => nodes.local[n],
            None if above(n) != root_transform => {
                Transform::from_mat4(&(root_inv * nodes.world[n]))
            }
            None => nodes.local[n],
        };
        defs.push(JointDef {
            name: names[i].clone(),
            parent: parent.map(|p| skel_index[p]),
            rest,
            channels: crate::channels::ChannelLayout::NONE,
            end_site: false,
        });
    }
    let skeleton = Skeleton::new(defs).map_err(|e| JsonError {
        at: at.clone(),
        message: e.to_string(),
    })?;
    let from_gltf: Vec<usize> = joints.iter().map(|&n| skel_index[n]).collect();
    let mut inverse_bind = vec![Mat4::IDENTITY; order.len()];
    for (k, &si) in from_gltf.iter().enumerate() {
        inverse_bind[si] = ibm[k];
    }
    let name = s
        .get("name")
        .and_then(Value::as_str)
        .map_or_else(|| format!("skin{index}"), str::to_string);
    Ok(SkinLayout {
        skin: Skin {
            name,
            skeleton,
            inverse_bind,
            root_transform,
            joint_nodes: order,
            animations: Vec::new(),
        },
        from_gltf,
    })
}

fn vec3s(d: &accessor::Data) -> Vec<Vec3> {
    (0..d.count())
        .map(|i| {
            let e = d.element(i);
            Vec3::new(e[0] as f32, e[1] as f32, e[2] as f32)
        })
        .collect()
}

/// One primitive's triangles, as vertex indices local to the primitive.
fn triangles(
    doc: &Value,
    buffers: &[Vec<u8>],
    p: &Value,
    at: &str,
    vertices: usize,
) -> Result<Option<Vec<u32>>> {
    let mode = opt_usize(p, at, "mode")?.unwrap_or(4);
    let idx: Vec<u32> = match opt_usize(p, at, "indices")? {
        Some(a) => {
            let d = accessor::read(
                doc,
                buffers,
                a,
                &format!("{at}.indices"),
                &["SCALAR"],
                &[Component::U8, Component::U16, Component::U32],
            )?;
            d.values.iter().map(|&v| v as u32).collect()
        }
        None => (0..vertices as u32).collect(),
    };
    if let Some(k) = idx.iter().position(|&i| i as usize >= vertices) {
        return err(
            format!("{at}.indices"),
            format!(
                "index {} at position {k} is past the {vertices} vertices",
                idx[k]
            ),
        );
    }
    Ok(match mode {
        4 => Some(idx[..idx.len() / 3 * 3].to_vec()),
        5 => Some(
            (2..idx.len())
                .flat_map(|k| {
                    if k % 2 == 0 {
                        [idx[k - 2], idx[k - 1], idx[k]]
                    } else {
                        [idx[k - 1], idx[k - 2], idx[k]]
                    }
                })
                .collect(),
        ),
        6 => Some(
            (2..idx.len())
                .flat_map(|k| [idx[0], idx[k - 1], idx[k]])
                .collect(),
        ),
        _ => None,
    })
}

fn mesh_asset(
    doc: &Value,
    buffers: &[Vec<u8>],
    index: usize,
    node: Option<(usize, &Nodes)>,
    skin: Option<(usize, &SkinLayout)>,
    warnings: &mut Vec<String>,
) -> Result<MeshAsset> {
    let at = format!("meshes[{index}]");
    let m = item(doc, "meshes", index, "meshes")?;
    let prims = m
        .get("primitives")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut mesh = Mesh::default();
    let mut influences: Vec<Vec<(u32, f32)>> = Vec::new();
    let mut targets: Vec<MorphTarget> = Vec::new();
    let mut have_normals = true;
    let mut have_uvs = true;
    let mut have_tangents = true;
    let mut primitives = Vec::new();
    for (pi, p) in prims.iter().enumerate() {
        let pat = format!("{at}.primitives[{pi}]");
        let attrs = p.get("attributes").cloned().unwrap_or(Value::Null);
        let attr = |name: &str| opt_usize(&attrs, &format!("{pat}.attributes"), name);
        let Some(pos_acc) = attr("POSITION")? else {
            return err(
                format!("{pat}.attributes.POSITION"),
                "required attribute is missing",
            );
        };
        let pos = vec3s(&accessor::read(
            doc,
            buffers,
            pos_acc,
            &format!("{pat}.attributes.POSITION"),
            &["VEC3"],
            &[Component::F32],
        )?);
        let nv = pos.len();
        let Some(tris) = triangles(doc, buffers, p, &pat, nv)? else {
            warnings.push(format!(
                "{pat}: mode {} is points or lines, not triangles: skipped",
                p.get("mode").unwrap_or(&Value::Null)
            ));
            continue;
        };
        let check_count = |a: usize, d: &accessor::Data, name: &str| {
            if d.count() == nv {
                Ok(())
            } else {
                err(
                    format!("accessors[{a}].count"),
                    format!("{name} has {} elements, POSITION has {nv}", d.count()),
                )
            }
        };
        let base = mesh.positions.len() as u32;
        match attr("NORMAL")? {
            Some(a) => {
                let d = accessor::read(
                    doc,
                    buffers,
                    a,
                    &format!("{pat}.attributes.NORMAL"),
                    &["VEC3"],
                    &[Component::F32],
                )?;
                check_count(a, &d, "NORMAL")?;
                mesh.normals
                    .extend(vec3s(&d).into_iter().map(|n| n.normalize_or(Vec3::Y)));
            }
            None => have_normals = false,
        }
        match attr("TEXCOORD_0")? {
            Some(a) => {
                let d = accessor::read(
                    doc,
                    buffers,
                    a,
                    &format!("{pat}.attributes.TEXCOORD_0"),
                    &["VEC2"],
                    &[Component::F32, Component::U8, Component::U16],
                )?;
                check_count(a, &d, "TEXCOORD_0")?;
                mesh.uvs.extend(
                    (0..nv).map(|i| Vec2::new(d.element(i)[0] as f32, d.element(i)[1] as f32)),
                );
            }
            None => have_uvs = false,
        }
        match attr("TANGENT")? {
            Some(a) => {
                let d = accessor::read(
                    doc,
                    buffers,
                    a,
                    &format!("{pat}.attributes.TANGENT"),
                    &["VEC4"],
                    &[Component::F32],
                )?;
                check_count(a, &d, "TANGENT")?;
                mesh.tangents.extend((0..nv).map(|i| {
                    let e = d.element(i);
                    Vec4::new(e[0] as f32, e[1] as f32, e[2] as f32, e[3] as f32)
                }));
            }
            None => have_tangents = false,
        }
        if let Some(a) = attr("COLOR_0")? {
            let d = accessor::read(
                doc,
                buffers,
                a,
                &format!("{pat}.attributes.COLOR_0"),
                &["VEC3", "VEC4"],
                &[Component::F32, Component::U8, Component::U16],
            )?;
            check_count(a, &d, "COLOR_0")?;
            mesh.colors.extend((0..nv).map(|i| {
                let e = d.element(i);
                Vec4::new(
                    e[0] as f32,
                    e[1] as f32,
                    e[2] as f32,
                    e.get(3).map_or(1.0, |&w| w as f32),
                )
            }));
        }
        if let Some((_, layout)) = skin {
            let mut inf: Vec<Vec<(u32, f32)>> = vec![Vec::new(); nv];
            let mut any = false;
            for set in 0..2 {
                let (Some(ja), Some(wa)) = (
                    attr(&format!("JOINTS_{set}"))?,
                    attr(&format!("WEIGHTS_{set}"))?,
                ) else {
                    continue;
                };
                any = true;
                let jd = accessor::read(
                    doc,
                    buffers,
                    ja,
                    &format!("{pat}.attributes.JOINTS_{set}"),
                    &["VEC4"],
                    &[Component::U8, Component::U16],
                )?;
                let wd = accessor::read(
                    doc,
                    buffers,
                    wa,
                    &format!("{pat}.attributes.WEIGHTS_{set}"),
                    &["VEC4"],
                    &[Component::F32, Component::U8, Component::U16],
                )?;
                check_count(ja, &jd, &format!("JOINTS_{set}"))?;
                check_count(wa, &wd, &format!("WEIGHTS_{set}"))?;
                for v in 0..nv {
                    for c in 0..4 {
                        let (j, w) = (jd.element(v)[c] as usize, wd.element(v)[c]);
                        if !(w.is_finite() && w >= 0.0) {
                            return err(
                                format!("accessors[{wa}]"),
                                format!("vertex {v} has weight {w}"),
                            );
                        }
                        if w == 0.0 {
                            continue;
                        }
                        if j >= layout.from_gltf.len() {
                            return err(
                                format!("accessors[{ja}]"),
                                format!(
                                    "vertex {v} refers to joint {j}, the skin has {}",
                                    layout.from_gltf.len()
                                ),
                            );
                        }
                        inf[v].push((layout.from_gltf[j] as u32, w as f32));
                    }
                }
            }
            if any {
                influences.extend(inf);
            }
        }
        if let Some(ts) = p.get("targets").and_then(Value::as_array) {
            for (ti, t) in ts.iter().enumerate() {
                let tat = format!("{pat}.targets[{ti}]");
                let get = |name: &str| -> Result<Vec<Vec3>> {
                    match opt_usize(t, &tat, name)? {
                        Some(a) => {
                            let d = accessor::read(
                                doc,
                                buffers,
                                a,
                                &format!("{tat}.{name}"),
                                &["VEC3"],
                                &[Component::F32, Component::I8, Component::I16],
                            )?;
                            check_count(a, &d, name)?;
                            Ok(vec3s(&d))
                        }
                        None => Ok(vec![Vec3::ZERO; nv]),
                    }
                };
                let (dp, dn, dt) = (get("POSITION")?, get("NORMAL")?, get("TANGENT")?);
                if pi == 0 {
                    targets.push(MorphTarget {
                        positions: dp,
                        normals: dn,
                        tangents: dt,
                    });
                } else if let Some(target) = targets.get_mut(ti) {
                    target.positions.extend(dp);
                    target.normals.extend(dn);
                    target.tangents.extend(dt);
                }
            }
        }
        mesh.positions.extend(pos);
        let material = opt_usize(p, &pat, "material")?;
        primitives.push(Primitive {
            first: mesh.indices.len(),
            count: tris.len(),
            material,
        });
        mesh.indices.extend(tris.iter().map(|&i| i + base));
    }
    if !have_normals || mesh.normals.len() != mesh.positions.len() {
        mesh.compute_normals();
    }
    if !have_uvs || mesh.uvs.len() != mesh.positions.len() {
        mesh.uvs.clear();
    }
    if mesh.colors.len() != mesh.positions.len() {
        mesh.colors.clear();
    }
    if !have_tangents || mesh.tangents.len() != mesh.positions.len() {
        mesh.tangents.clear();
    }
    targets.retain(|t| t.positions.len() == mesh.positions.len());
    // Tangent deltas only where the mesh has tangents and some delta is not zero.
    for t in &mut targets {
        if mesh.tangents.is_empty() || t.tangents.iter().all(|d| *d == Vec3::ZERO) {
            t.tangents.clear();
        }
    }
    let weights = match skin {
        Some((_, layout)) if influences.len() == mesh.positions.len() && !influences.is_empty() => {
            let k = influences
                .iter()
                .map(Vec::len)
                .max()
                .unwrap_or(1)
                .clamp(1, 8)
                .max(4);
            Some(
                SkinWeights::from_influences(k, layout.skin.skeleton.len(), influences).map_err(
                    |e| JsonError {
                        at: format!("{at}.primitives"),
                        message: format!("skin weights: {e}"),
                    },
                )?,
            )
        }
        _ => None,
    };
    Ok(MeshAsset {
        name: m
            .get("name")
            .and_then(Value::as_str)
            .map_or_else(|| format!("mesh{index}"), str::to_string),
        mesh,
        skin: skin.map(|(i, _)| i),
        weights,
        morph_targets: targets,
        transform: node.map_or(Mat4::IDENTITY, |(n, nodes)| nodes.world[n]),
        primitives,
        parent_joint: None,
        morph_weights: m
            .get("weights")
            .and_then(Value::as_array)
            .map(|w| {
                w.iter()
                    .filter_map(Value::as_f64)
                    .map(|x| x as f32)
                    .collect()
            })
            .unwrap_or_default(),
        extras: m.get("extras").cloned(),
    })
}

/// The nearest joint above node `n` among the skins' joints, if any.
fn parent_joint(nodes: &Nodes, layouts: &[SkinLayout], n: usize) -> Option<ParentJoint> {
    let mut p = nodes.parent[n];
    while let Some(q) = p {
        for (si, l) in layouts.iter().enumerate() {
            if let Some(j) = l.skin.joint_nodes.iter().position(|&x| x == q) {
                return Some(ParentJoint {
                    skin: si,
                    joint: j,
                    local: nodes.world[q].inverse() * nodes.world[n],
                });
            }
        }
        p = nodes.parent[q];
    }
    None
}

/// Parses glTF from bytes: a GLB, or JSON whose external buffers are looked up in
/// `dir`.
pub fn parse_gltf(bytes: &[u8], dir: Option<&Path>) -> std::result::Result<Gltf, ReadError> {
    let (json, bin) = if bytes.starts_with(GLB_MAGIC) {
        glb_chunks(bytes)?
    } else {
        (bytes, None)
    };
    let doc: Value = serde_json::from_slice(json).map_err(|e| JsonError {
        at: format!("line {} column {}", e.line(), e.column()),
        message: format!("invalid JSON: {e}"),
    })?;
    let version = doc
        .pointer("/asset/version")
        .and_then(Value::as_str)
        .unwrap_or("");
    if !version.starts_with("2.") {
        return Err(json_error(
            "asset.version",
            format!("expected glTF 2.x, found {version:?}"),
        ));
    }
    let buffers = load_buffers(&doc, bin, dir)?;
    let nodes = nodes(&doc)?;
    let mut warnings = Vec::new();
    let skin_count = doc
        .get("skins")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut layouts = Vec::with_capacity(skin_count);
    for s in 0..skin_count {
        layouts.push(skin(&doc, &buffers, &nodes, s)?);
    }
    // Meshes: those placed by a node (with that node's skin), then any not placed.
    let mesh_count = doc
        .get("meshes")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut meshes = Vec::new();
    let mut placed = vec![false; mesh_count];
    let mut mesh_of_node = vec![None; nodes.local.len()];
    let node_list = doc
        .get("nodes")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    for (ni, n) in node_list.iter().enumerate() {
        let at = format!("nodes[{ni}]");
        let Some(mi) = opt_usize(n, &at, "mesh")? else {
            continue;
        };
        if mi >= mesh_count {
            return Err(json_error(
                format!("{at}.mesh"),
                format!("refers to meshes[{mi}], the file has {mesh_count}"),
            ));
        }
        let skin = match opt_usize(n, &at, "skin")? {
            Some(s) if s < layouts.len() => Some((s, &layouts[s])),
            Some(s) => {
                return Err(json_error(
                    format!("{at}.skin"),
                    format!("refers to skins[{s}], the file has {}", layouts.len()),
                ))
            }
            None => None,
        };
        let mut asset = mesh_asset(&doc, &buffers, mi, Some((ni, &nodes)), skin, &mut warnings)?;
        if skin.is_none() {
            asset.parent_joint = parent_joint(&nodes, &layouts, ni);
        }
        meshes.push(asset);
        mesh_of_node[ni] = Some(meshes.len() - 1);
        placed[mi] = true;
    }
    for mi in (0..mesh_count).filter(|&m| !placed[m]) {
        meshes.push(mesh_asset(&doc, &buffers, mi, None, None, &mut warnings)?);
    }
    let mut skins: Vec<Skin> = layouts.into_iter().map(|l| l.skin).collect();
    for s in &mut skins {
        s.animations = skin_clips(&doc, &buffers, &nodes, s, &mut warnings)?;
    }
    let materials = read_materials(&doc, &buffers, dir, &mut warnings)?;
    let targets: Vec<usize> = meshes.iter().map(|m| m.morph_targets.len()).collect();
    let morph_animations = morph_animations(&doc, &buffers, &mesh_of_node, &targets)?;
    if let Some((mi, k)) = meshes.iter().enumerate().find_map(|(mi, m)| {
        m.primitives
            .iter()
            .filter_map(|p| p.material)
            .find(|&k| k >= materials.materials.len())
            .map(|k| (mi, k))
    }) {
        return Err(json_error(
            format!("meshes[{mi}].primitives"),
            format!(
                "refers to materials[{k}], the file has {}",
                materials.materials.len()
            ),
        ));
    }
    Ok(Gltf {
        skins,
        meshes,
        materials,
        morph_animations,
        warnings,
    })
}
