//! The glTF writer: a skeleton as a node tree, optionally a skinned mesh (positions,
//! normals, texture coordinates, JOINTS/WEIGHTS sets, inverse bind matrices), and any
//! number of clips as animations (LINEAR samplers on the clip's frame times). `.glb`
//! writes one binary file; `.gltf` a JSON file with the buffer embedded as a data URI.

use crate::clip::Clip;
use crate::io::atomic::write_atomic;
use crate::io::Error;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{rest_inverse_bind, SkinWeights};
use base64::Engine;
use glam::{Mat4, Quat, Vec3};
use serde_json::{json, Value};
use std::path::Path;

/// What to write.
#[derive(Debug, Clone, Copy)]
pub struct GltfOutput<'a> {
    pub skeleton: &'a Skeleton,
    /// A mesh skinned to `skeleton`, with its weights.
    pub mesh: Option<(&'a Mesh, &'a SkinWeights)>,
    /// One per joint; `None`: from the skeleton's rest pose.
    pub inverse_bind: Option<&'a [Mat4]>,
    /// Named clips of `skeleton`.
    pub clips: &'a [(&'a str, &'a Clip)],
    /// The transform above the skeleton (a node parenting its roots when not identity).
    pub root_transform: Mat4,
}

impl<'a> GltfOutput<'a> {
    /// A skeleton and its clips, nothing else.
    pub fn skeleton(skeleton: &'a Skeleton, clips: &'a [(&'a str, &'a Clip)]) -> Self {
        GltfOutput {
            skeleton,
            mesh: None,
            inverse_bind: None,
            clips,
            root_transform: Mat4::IDENTITY,
        }
    }
}

/// Writes `.glb` or `.gltf` (by the extension) through a temporary file.
pub fn write_gltf(path: impl AsRef<Path>, out: &GltfOutput<'_>) -> Result<(), Error> {
    let path = path.as_ref();
    let glb = !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let bytes = encode(out, glb).map_err(|m| Error::Invalid {
        path: path.to_path_buf(),
        message: m,
    })?;
    write_atomic(path, |w| w.write_all(&bytes))
}

/// The binary buffer and the JSON arrays that describe it.
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

const FLOAT: u32 = 5126;
const USHORT: u32 = 5123;
const UINT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

impl Builder {
    /// Adds `data` (already little-endian bytes) as a buffer view and an accessor.
    fn add(
        &mut self,
        data: &[u8],
        count: usize,
        component: u32,
        ty: &str,
        target: Option<u32>,
        minmax: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view =
            json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(data);
        self.views.push(view);
        let mut acc = json!({ "bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": ty });
        if let Some((lo, hi)) = minmax {
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn floats(
        &mut self,
        values: &[f32],
        width: usize,
        ty: &str,
        target: Option<u32>,
        with_bounds: bool,
    ) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let count = values.len() / width;
        let bounds = with_bounds.then(|| {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for e in values.chunks_exact(width) {
                for c in 0..width {
                    lo[c] = lo[c].min(e[c]);
                    hi[c] = hi[c].max(e[c]);
                }
            }
            (lo, hi)
        });
        self.add(&bytes, count, FLOAT, ty, target, bounds)
    }
}

fn vec3s(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

fn encode(out: &GltfOutput<'_>, glb: bool) -> Result<Vec<u8>, String> {
    let sk = out.skeleton;
    let j = sk.len();
    if j == 0 {
        return Err("the skeleton has no joints".into());
    }
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut nodes: Vec<Value> = (0..j)
        .map(|i| {
            let r = sk.rest()[i];
            let mut n = json!({ "name": sk.name(i) });
            if r.translation != Vec3::ZERO {
                n["translation"] = json!(r.translation.to_array());
            }
            if r.rotation != Quat::IDENTITY {
                n["rotation"] = json!(r.rotation.normalize().to_array());
            }
            if r.scale != Vec3::ONE {
                n["scale"] = json!(r.scale.to_array());
            }
            let kids: Vec<usize> = sk.children(i).collect();
            if !kids.is_empty() {
                n["children"] = json!(kids);
            }
            n
        })
        .collect();
    let roots: Vec<usize> = sk.roots().collect();
    let mut scene_nodes = roots.clone();
    if out.root_transform != Mat4::IDENTITY {
        nodes.push(json!({ "name": "root", "matrix": out.root_transform.to_cols_array(), "children": roots }));
        scene_nodes = vec![nodes.len() - 1];
    }
    let mut doc = json!({ "asset": { "version": "2.0", "generator": concat!("osteon ", env!("CARGO_PKG_VERSION")) } });

    if let Some((mesh, weights)) = out.mesh {
        mesh.validate().map_err(|e| e.to_string())?;
        let v = mesh.num_vertices();
        if weights.num_vertices() != v {
            return Err(format!(
                "the weights are for {} vertices, the mesh has {v}",
                weights.num_vertices()
            ));
        }
        if weights.max_joint().is_some_and(|m| m >= j) {
            return Err("the weights refer to joints the skeleton does not have".into());
        }
        let ibm: Vec<Mat4> = match out.inverse_bind {
            Some(m) if m.len() == j => m.to_vec(),
            Some(m) => return Err(format!("{} inverse bind matrices for {j} joints", m.len())),
            None => rest_inverse_bind(sk),
        };
        let mut attrs = json!({});
        attrs["POSITION"] =
            json!(b.floats(&vec3s(&mesh.positions), 3, "VEC3", Some(ARRAY_BUFFER), true));
        let mut m = mesh.clone();
        if m.normals.len() != v {
            m.compute_normals();
        }
        attrs["NORMAL"] = json!(b.floats(&vec3s(&m.normals), 3, "VEC3", Some(ARRAY_BUFFER), false));
        if mesh.tangents.len() == v {
            let t: Vec<f32> = mesh.tangents.iter().flat_map(|t| t.to_array()).collect();
            attrs["TANGENT"] = json!(b.floats(&t, 4, "VEC4", Some(ARRAY_BUFFER), false));
        }
        if mesh.uvs.len() == v {
            let uv: Vec<f32> = mesh.uvs.iter().flat_map(|t| t.to_array()).collect();
            attrs["TEXCOORD_0"] = json!(b.floats(&uv, 2, "VEC2", Some(ARRAY_BUFFER), false));
        }
        // Four influences per set; a set past the stored k is padded with zeros.
        let k = weights.k();
        for set in 0..k.div_ceil(4) {
            let mut js = Vec::with_capacity(v * 8);
            let mut ws = Vec::with_capacity(v * 4);
            for vi in 0..v {
                let inf: Vec<(usize, f32)> = weights.vertex(vi).collect();
                for c in 0..4 {
                    let (jj, w) = inf.get(set * 4 + c).copied().unwrap_or((0, 0.0));
                    let (jj, w) = if w > 0.0 { (jj, w) } else { (0, 0.0) };
                    js.extend_from_slice(&(jj as u16).to_le_bytes());
                    ws.push(w);
                }
            }
            attrs[format!("JOINTS_{set}")] =
                json!(b.add(&js, v, USHORT, "VEC4", Some(ARRAY_BUFFER), None));
            attrs[format!("WEIGHTS_{set}")] =
                json!(b.floats(&ws, 4, "VEC4", Some(ARRAY_BUFFER), false));
        }
        let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let indices = b.add(
            &idx,
            mesh.indices.len(),
            UINT,
            "SCALAR",
            Some(ELEMENT_ARRAY_BUFFER),
            None,
        );
        let ibm_flat: Vec<f32> = ibm.iter().flat_map(|m| m.to_cols_array()).collect();
        let ibm_acc = b.floats(&ibm_flat, 16, "MAT4", None, false);
        doc["meshes"] = json!([{ "name": "mesh", "primitives": [{ "attributes": attrs, "indices": indices, "mode": 4 }] }]);
        doc["skins"] = json!([{ "joints": (0..j).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": roots[0] }]);
        nodes.push(json!({ "name": "mesh", "mesh": 0, "skin": 0 }));
        scene_nodes.push(nodes.len() - 1);
    } else {
        // A skin without a mesh marks the nodes as a skeleton for readers (osteon's
        // own among them) that look for skins.
        doc["skins"] = json!([{ "joints": (0..j).collect::<Vec<_>>(), "skeleton": roots[0] }]);
    }

    let mut animations = Vec::new();
    for (name, clip) in out.clips {
        if !clip.skeleton().same_hierarchy(sk) {
            return Err(format!("clip '{name}' belongs to another skeleton"));
        }
        let f = clip.num_frames();
        if f == 0 {
            continue;
        }
        let times: Vec<f32> = (0..f)
            .map(|k| (k as f64 * clip.frame_time()) as f32)
            .collect();
        let input = b.floats(&times, 1, "SCALAR", None, true);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut add =
            |b: &mut Builder, node: usize, path: &str, values: Vec<f32>, width: usize, ty: &str| {
                let output = b.floats(&values, width, ty, None, false);
                samplers
                    .push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
                channels.push(
                json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }),
            );
            };
        for i in 0..j {
            let rest = sk.rest()[i];
            let rot: Vec<Quat> = (0..f).map(|k| clip.frame(k).rotations[i]).collect();
            if rot.iter().any(|q| q.dot(rest.rotation).abs() < 1.0 - 1e-7) {
                // Consecutive keys in one hemisphere: glTF slerps the way they point.
                let mut vals = Vec::with_capacity(4 * f);
                let mut prev = rot[0];
                for q in rot {
                    let q = if q.dot(prev) < 0.0 { -q } else { q };
                    vals.extend_from_slice(&q.normalize().to_array());
                    prev = q;
                }
                add(&mut b, i, "rotation", vals, 4, "VEC4");
            }
            let tr: Vec<Vec3> = (0..f).map(|k| clip.frame(k).translations[i]).collect();
            if tr.iter().any(|t| *t != rest.translation) {
                add(&mut b, i, "translation", vec3s(&tr), 3, "VEC3");
            }
            if !clip.scales().is_empty() {
                let sc: Vec<Vec3> = (0..f).map(|k| clip.frame(k).scales[i]).collect();
                if sc.iter().any(|s| *s != rest.scale) {
                    add(&mut b, i, "scale", vec3s(&sc), 3, "VEC3");
                }
            }
        }
        if !channels.is_empty() {
            // The exact frame time, which f32 key times cannot hold: a reader that knows
            // it gets the frame grid back number for number (osteon's reader checks the
            // keys sit on it before it trusts it).
            animations.push(
                json!({ "name": name, "samplers": samplers, "channels": channels,
                "extras": { "osteon": { "frameTime": clip.frame_time() } } }),
            );
        }
    }
    if !animations.is_empty() {
        doc["animations"] = json!(animations);
    }
    doc["nodes"] = json!(nodes);
    doc["scenes"] = json!([{ "nodes": scene_nodes }]);
    doc["scene"] = json!(0);
    doc["bufferViews"] = json!(b.views);
    doc["accessors"] = json!(b.accessors);
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    let mut buffer = json!({ "byteLength": b.bin.len() });
    if !glb {
        buffer["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&b.bin)
        ));
    }
    doc["buffers"] = json!([buffer]);
    let mut text = serde_json::to_vec(&doc).map_err(|e| e.to_string())?;
    if !glb {
        return Ok(text);
    }
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + b.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b.bin);
    Ok(out)
}
