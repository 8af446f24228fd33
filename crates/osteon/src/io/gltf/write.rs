//! The glTF writer: skeletons as node trees, skins (inverse bind matrices), meshes
//! (positions, normals, tangents, texture coordinates, colours, JOINTS/WEIGHTS sets,
//! morph targets, one primitive per material), materials with their textures and
//! images as they were read, and any number of clips as animations (LINEAR samplers on
//! the clip's frame times). `.glb` writes one binary file; `.gltf` a JSON file with the
//! buffer embedded as a data URI.
//!
//! Two entries, one encoder: [`write_gltf`] writes one skeleton with its clips and
//! optionally one mesh skinned to it (what `rig` and `convert` make);
//! [`write_gltf_document`] writes back a whole file osteon read (every skin, mesh,
//! material and clip), after its clips were edited.

use super::materials::Materials;
use super::{Gltf, MorphAnimation, MorphTarget, ParentJoint, Primitive};
use crate::clip::Clip;
use crate::io::atomic::write_atomic;
use crate::io::Error;
use crate::math::Transform;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{rest_inverse_bind, SkinWeights};
use base64::Engine;
use glam::{Mat4, Quat, Vec3};
use serde_json::{json, Value};
use std::path::Path;

/// What to write: a skeleton, its clips, and optionally a mesh skinned to it.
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
    /// The mesh's name and materials (from the glTF file it came from); `None`: one
    /// primitive without material, named `mesh`.
    pub look: Option<MeshLook<'a>>,
}

/// A mesh's name and how it is drawn: its primitives' materials.
#[derive(Debug, Clone, Copy)]
pub struct MeshLook<'a> {
    pub name: &'a str,
    /// Runs of the mesh's triangles and their materials; empty: one run, no material.
    pub primitives: &'a [Primitive],
    pub materials: &'a Materials,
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
            look: None,
        }
    }
}

/// Writes `.glb` or `.gltf` (by the extension) through a temporary file.
pub fn write_gltf(path: impl AsRef<Path>, out: &GltfOutput<'_>) -> Result<(), Error> {
    write_document(path.as_ref(), &output_document(out))
}

/// The bytes [`write_gltf`] would write: a GLB, or with `glb` false the JSON of a
/// `.gltf` with its buffer embedded (a download, a network reply). `Err` says what is
/// inconsistent in `out`.
pub fn gltf_bytes(out: &GltfOutput<'_>, glb: bool) -> Result<Vec<u8>, String> {
    encode(&output_document(out), glb)
}

/// One skeleton, its skin and clips, and its mesh as a [`Document`].
fn output_document<'a>(out: &GltfOutput<'a>) -> Document<'a> {
    let mesh = out.mesh.map(|(mesh, weights)| MeshPart {
        mesh,
        name: out.look.map_or("mesh", |l| l.name),
        skin: Some((0, weights)),
        transform: Mat4::IDENTITY,
        primitives: out.look.map_or(&[], |l| l.primitives),
        morph_targets: &[],
        morph_weights: &[],
        extras: None,
        parent: None,
    });
    Document {
        skeletons: vec![SkeletonPart {
            skeleton: out.skeleton,
            root_transform: out.root_transform,
            clips: out.clips.to_vec(),
        }],
        skins: vec![SkinPart {
            skeleton: 0,
            inverse_bind: out.inverse_bind,
            name: None,
        }],
        meshes: mesh.into_iter().collect(),
        materials: out.look.map(|l| l.materials),
        morph: &[],
    }
}

/// Writes a whole file osteon read: every skin (skins over the very same joints share
/// one node tree, as in the file), every mesh with its skin or its place, materials,
/// textures and images, and every skin's clips.
pub fn write_gltf_document(path: impl AsRef<Path>, g: &Gltf) -> Result<(), Error> {
    let mut skeletons: Vec<SkeletonPart<'_>> = Vec::new();
    let mut owner: Vec<(usize, &[usize])> = Vec::new(); // skeleton part, its joint nodes
    let mut skins = Vec::new();
    for s in &g.skins {
        let part = match owner
            .iter()
            .find(|(_, nodes)| *nodes == s.joint_nodes.as_slice())
        {
            Some(&(k, _)) => k,
            None => {
                skeletons.push(SkeletonPart {
                    skeleton: &s.skeleton,
                    root_transform: s.root_transform,
                    clips: s
                        .animations
                        .iter()
                        .map(|a| (a.name.as_str(), &a.clip))
                        .collect(),
                });
                owner.push((skeletons.len() - 1, &s.joint_nodes));
                skeletons.len() - 1
            }
        };
        skins.push(SkinPart {
            skeleton: part,
            inverse_bind: Some(&s.inverse_bind),
            name: Some(&s.name),
        });
    }
    let meshes = g
        .meshes
        .iter()
        .map(|m| MeshPart {
            mesh: &m.mesh,
            name: &m.name,
            skin: m.skin.zip(m.weights.as_ref()),
            transform: m.transform,
            primitives: &m.primitives,
            morph_targets: &m.morph_targets,
            morph_weights: &m.morph_weights,
            extras: m.extras.as_ref(),
            // The joint's skeleton part: skins over the same joints share one.
            parent: m.parent_joint.map(|p| ParentJoint {
                skin: skins[p.skin].skeleton,
                ..p
            }),
        })
        .collect();
    let doc = Document {
        skeletons,
        skins,
        meshes,
        materials: Some(&g.materials),
        morph: &g.morph_animations,
    };
    write_document(path.as_ref(), &doc)
}

/// One skeleton as a node tree, with the clips that move it.
struct SkeletonPart<'a> {
    skeleton: &'a Skeleton,
    root_transform: Mat4,
    clips: Vec<(&'a str, &'a Clip)>,
}

/// One glTF skin: the skeleton part it binds and its inverse bind matrices.
struct SkinPart<'a> {
    skeleton: usize,
    /// `None`: from the skeleton's rest pose.
    inverse_bind: Option<&'a [Mat4]>,
    name: Option<&'a str>,
}

/// A mesh, skinned (skin index, weights) or placed by its transform.
struct MeshPart<'a> {
    mesh: &'a Mesh,
    name: &'a str,
    skin: Option<(usize, &'a SkinWeights)>,
    transform: Mat4,
    primitives: &'a [Primitive],
    morph_targets: &'a [MorphTarget],
    morph_weights: &'a [f32],
    extras: Option<&'a Value>,
    /// For a rigid mesh under a joint: that skeleton part (in `skin`), joint, and the
    /// transform relative to it (`transform` is then unused).
    parent: Option<ParentJoint>,
}

struct Document<'a> {
    skeletons: Vec<SkeletonPart<'a>>,
    skins: Vec<SkinPart<'a>>,
    meshes: Vec<MeshPart<'a>>,
    materials: Option<&'a Materials>,
    /// Morph weight tracks; each names its mesh by index into `meshes`.
    morph: &'a [MorphAnimation],
}

fn write_document(path: &Path, doc: &Document<'_>) -> Result<(), Error> {
    let glb = !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let bytes = encode(doc, glb).map_err(|m| Error::Invalid {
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
    /// Adds `data` as a buffer view of its own (an image), without an accessor.
    fn view(&mut self, data: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len() }));
        self.bin.extend_from_slice(data);
        self.views.len() - 1
    }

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

/// A node's transform as TRS fields (what validators and importers want: a matrix
/// composed down a tree of scaled nodes is a little off TRS).
fn set_trs(node: &mut Value, m: &Mat4) {
    let t = Transform::from_mat4(m);
    if t.translation != Vec3::ZERO {
        node["translation"] = json!(t.translation.to_array());
    }
    if t.rotation != Quat::IDENTITY {
        node["rotation"] = json!(t.rotation.normalize().to_array());
    }
    if t.scale != Vec3::ONE {
        node["scale"] = json!(t.scale.to_array());
    }
}

fn vec3s(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

/// Whether a skeleton is written with a node above its roots: for its root transform,
/// or because a skin's joints must have a common root and it has several.
fn has_root_node(part: &SkeletonPart<'_>) -> bool {
    part.root_transform != Mat4::IDENTITY || part.skeleton.roots().nth(1).is_some()
}

/// The skin's `skeleton` node: the common root of a skeleton part from node `base`.
fn common_root(part: &SkeletonPart<'_>, base: usize) -> usize {
    let sk = part.skeleton;
    if has_root_node(part) {
        base + sk.len()
    } else {
        base + sk.roots().next().unwrap_or(0)
    }
}

/// The nodes of a skeleton from node index `base`: its joints in order, then a node
/// above its roots when [`has_root_node`]. Returns the nodes to list in the scene.
fn skeleton_nodes(part: &SkeletonPart<'_>, base: usize, nodes: &mut Vec<Value>) -> Vec<usize> {
    let sk = part.skeleton;
    for i in 0..sk.len() {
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
        let kids: Vec<usize> = sk.children(i).map(|c| base + c).collect();
        if !kids.is_empty() {
            n["children"] = json!(kids);
        }
        nodes.push(n);
    }
    let roots: Vec<usize> = sk.roots().map(|r| base + r).collect();
    if !has_root_node(part) {
        return roots;
    }
    let mut root = json!({ "name": "root", "children": roots });
    set_trs(&mut root, &part.root_transform);
    nodes.push(root);
    vec![nodes.len() - 1]
}

/// A mesh's accessors and its glTF mesh object. One primitive per run of triangles;
/// with several, each gets the vertices its triangles use (the runs of a mesh merged
/// from primitives use disjoint blocks of vertices), so that reading it back merges
/// the same vertices again.
fn mesh_object(
    b: &mut Builder,
    part: &MeshPart<'_>,
    joints: Option<usize>,
    materials: usize,
) -> Result<Value, String> {
    let mesh = part.mesh;
    mesh.validate()
        .map_err(|e| format!("mesh '{}': {e}", part.name))?;
    let v = mesh.num_vertices();
    if let Some((_, weights)) = part.skin {
        if weights.num_vertices() != v {
            return Err(format!(
                "mesh '{}': the weights are for {} vertices, the mesh has {v}",
                part.name,
                weights.num_vertices()
            ));
        }
        if weights
            .max_joint()
            .is_some_and(|m| m >= joints.unwrap_or(0))
        {
            return Err(format!(
                "mesh '{}': the weights refer to joints the skeleton does not have",
                part.name
            ));
        }
    }
    let normals = if mesh.normals.len() == v {
        mesh.normals.clone()
    } else {
        let mut m = mesh.clone();
        m.compute_normals();
        m.normals
    };
    let whole = [Primitive {
        first: 0,
        count: mesh.indices.len(),
        material: None,
    }];
    let runs = if part.primitives.is_empty() {
        &whole[..]
    } else {
        part.primitives
    };
    let mut prims = Vec::with_capacity(runs.len());
    for r in runs {
        let Some(idx) = mesh.indices.get(r.first..r.first + r.count) else {
            return Err(format!(
                "mesh '{}': a primitive's triangles {}..{} run past its {} indices",
                part.name,
                r.first,
                r.first + r.count,
                mesh.indices.len()
            ));
        };
        let (lo, hi) = if runs.len() == 1 {
            (0, v)
        } else {
            let lo = idx.iter().copied().min().unwrap_or(0) as usize;
            (lo, idx.iter().copied().max().map_or(lo, |m| m as usize + 1))
        };
        let mut attrs = vertex_attributes(b, part, &normals, lo..hi);
        let bytes: Vec<u8> = idx
            .iter()
            .flat_map(|&i| (i - lo as u32).to_le_bytes())
            .collect();
        let indices = b.add(
            &bytes,
            idx.len(),
            UINT,
            "SCALAR",
            Some(ELEMENT_ARRAY_BUFFER),
            None,
        );
        let targets: Vec<Value> = part
            .morph_targets
            .iter()
            .filter(|t| t.positions.len() == v)
            .map(|t| {
                let mut o = json!({ "POSITION": b.floats(&vec3s(&t.positions[lo..hi]), 3, "VEC3", Some(ARRAY_BUFFER), true) });
                if t.normals.len() == v && t.normals.iter().any(|n| *n != Vec3::ZERO) {
                    o["NORMAL"] = json!(b.floats(&vec3s(&t.normals[lo..hi]), 3, "VEC3", Some(ARRAY_BUFFER), false));
                }
                if t.tangents.len() == v && attrs.get("TANGENT").is_some() {
                    o["TANGENT"] = json!(b.floats(&vec3s(&t.tangents[lo..hi]), 3, "VEC3", Some(ARRAY_BUFFER), false));
                }
                o
            })
            .collect();
        let mut p = json!({ "attributes": attrs.take(), "indices": indices, "mode": 4 });
        if let Some(m) = r.material.filter(|&m| m < materials) {
            p["material"] = json!(m);
        }
        if !targets.is_empty() {
            p["targets"] = json!(targets);
        }
        prims.push(p);
    }
    let mut o = json!({ "name": part.name, "primitives": prims });
    if !part.morph_weights.is_empty() && part.morph_weights.len() == part.morph_targets.len() {
        o["weights"] = json!(part.morph_weights);
    }
    if let Some(e) = part.extras {
        o["extras"] = e.clone();
    }
    Ok(o)
}

/// Adds the morph weight tracks of `anim` to the animation of the same name in
/// `animations` (or to a new one): a sampler and a channel a track, on the node of its
/// mesh.
fn add_morph(
    b: &mut Builder,
    anim: &MorphAnimation,
    mesh_nodes: &[usize],
    animations: &mut Vec<Value>,
) {
    let at = match animations
        .iter()
        .position(|a| a["name"] == anim.name.as_str())
    {
        Some(i) => i,
        None => {
            animations.push(json!({ "name": anim.name, "samplers": [], "channels": [] }));
            animations.len() - 1
        }
    };
    for t in &anim.tracks {
        let Some(&node) = mesh_nodes.get(t.mesh) else {
            continue;
        };
        let times: Vec<f32> = t.times.iter().map(|&x| x as f32).collect();
        let input = b.floats(&times, 1, "SCALAR", None, true);
        let output = b.floats(&t.values, 1, "SCALAR", None, false);
        let a = &mut animations[at];
        let samplers = a["samplers"].as_array_mut().expect("an array");
        samplers.push(
            json!({ "input": input, "output": output, "interpolation": t.interpolation.name() }),
        );
        let s = samplers.len() - 1;
        a["channels"]
            .as_array_mut()
            .expect("an array")
            .push(json!({ "sampler": s, "target": { "node": node, "path": "weights" } }));
    }
}

/// The vertex attributes of vertices `range` of a mesh: positions, normals, tangents,
/// texture coordinates, colours, and JOINTS/WEIGHTS sets when skinned.
fn vertex_attributes(
    b: &mut Builder,
    part: &MeshPart<'_>,
    normals: &[Vec3],
    range: std::ops::Range<usize>,
) -> Value {
    let mesh = part.mesh;
    let v = mesh.num_vertices();
    let n = range.len();
    let mut attrs = json!({});
    attrs["POSITION"] = json!(b.floats(
        &vec3s(&mesh.positions[range.clone()]),
        3,
        "VEC3",
        Some(ARRAY_BUFFER),
        true
    ));
    attrs["NORMAL"] = json!(b.floats(
        &vec3s(&normals[range.clone()]),
        3,
        "VEC3",
        Some(ARRAY_BUFFER),
        false
    ));
    if mesh.tangents.len() == v {
        let t: Vec<f32> = mesh.tangents[range.clone()]
            .iter()
            .flat_map(|t| t.to_array())
            .collect();
        attrs["TANGENT"] = json!(b.floats(&t, 4, "VEC4", Some(ARRAY_BUFFER), false));
    }
    if mesh.uvs.len() == v {
        let uv: Vec<f32> = mesh.uvs[range.clone()]
            .iter()
            .flat_map(|t| t.to_array())
            .collect();
        attrs["TEXCOORD_0"] = json!(b.floats(&uv, 2, "VEC2", Some(ARRAY_BUFFER), false));
    }
    if mesh.colors.len() == v {
        let c: Vec<f32> = mesh.colors[range.clone()]
            .iter()
            .flat_map(|c| c.to_array())
            .collect();
        attrs["COLOR_0"] = json!(b.floats(&c, 4, "VEC4", Some(ARRAY_BUFFER), false));
    }
    if let Some((_, weights)) = part.skin {
        // Four influences per set; a set past the stored k is padded with zeros.
        let k = weights.k();
        for set in 0..k.div_ceil(4) {
            let mut js = Vec::with_capacity(n * 8);
            let mut ws = Vec::with_capacity(n * 4);
            for vi in range.clone() {
                let inf: Vec<(usize, f32)> = weights.vertex(vi).collect();
                for c in 0..4 {
                    let (jj, w) = inf.get(set * 4 + c).copied().unwrap_or((0, 0.0));
                    let (jj, w) = if w > 0.0 { (jj, w) } else { (0, 0.0) };
                    js.extend_from_slice(&(jj as u16).to_le_bytes());
                    ws.push(w);
                }
            }
            attrs[format!("JOINTS_{set}")] =
                json!(b.add(&js, n, USHORT, "VEC4", Some(ARRAY_BUFFER), None));
            attrs[format!("WEIGHTS_{set}")] =
                json!(b.floats(&ws, 4, "VEC4", Some(ARRAY_BUFFER), false));
        }
    }
    attrs
}

/// A clip's animation: a channel for each joint that moves, on nodes from `base`.
fn animation(
    b: &mut Builder,
    name: &str,
    clip: &Clip,
    sk: &Skeleton,
    base: usize,
) -> Option<Value> {
    let f = clip.num_frames();
    if f == 0 {
        return None;
    }
    let j = sk.len();
    let times: Vec<f32> = (0..f)
        .map(|k| (k as f64 * clip.frame_time()) as f32)
        .collect();
    let input = b.floats(&times, 1, "SCALAR", None, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut add = |b: &mut Builder,
                   node: usize,
                   path: &str,
                   values: Vec<f32>,
                   width: usize,
                   ty: &str| {
        let output = b.floats(&values, width, ty, None, false);
        samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
        channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": base + node, "path": path } }));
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
            add(b, i, "rotation", vals, 4, "VEC4");
        }
        let tr: Vec<Vec3> = (0..f).map(|k| clip.frame(k).translations[i]).collect();
        if tr.iter().any(|t| *t != rest.translation) {
            add(b, i, "translation", vec3s(&tr), 3, "VEC3");
        }
        if !clip.scales().is_empty() {
            let sc: Vec<Vec3> = (0..f).map(|k| clip.frame(k).scales[i]).collect();
            if sc.iter().any(|s| *s != rest.scale) {
                add(b, i, "scale", vec3s(&sc), 3, "VEC3");
            }
        }
    }
    // The exact frame time, which f32 key times cannot hold: a reader that knows it
    // gets the frame grid back number for number (osteon's reader checks the keys sit
    // on it before it trusts it).
    (!channels.is_empty()).then(|| {
        json!({ "name": name, "samplers": samplers, "channels": channels,
            "extras": { "osteon": { "frameTime": clip.frame_time() } } })
    })
}

fn encode(d: &Document<'_>, glb: bool) -> Result<Vec<u8>, String> {
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut doc = json!({ "asset": { "version": "2.0", "generator": concat!("osteon ", env!("CARGO_PKG_VERSION")) } });
    let mut nodes: Vec<Value> = Vec::new();
    let mut scene_nodes = Vec::new();
    let mut bases = Vec::with_capacity(d.skeletons.len());
    for part in &d.skeletons {
        if part.skeleton.is_empty() {
            return Err("the skeleton has no joints".into());
        }
        bases.push(nodes.len());
        scene_nodes.extend(skeleton_nodes(part, nodes.len(), &mut nodes));
    }
    // Skins; a skeleton written without a mesh still gets one, which marks its nodes as
    // a skeleton for readers (osteon's own among them) that look for skins.
    let mut skins = Vec::new();
    let mut skinned = vec![false; d.skeletons.len()];
    for (si, s) in d.skins.iter().enumerate() {
        let part = d.skeletons.get(s.skeleton).ok_or("a skin of no skeleton")?;
        let sk = part.skeleton;
        let j = sk.len();
        let base = bases[s.skeleton];
        let mut o = json!({ "joints": (base..base + j).collect::<Vec<_>>(), "skeleton": common_root(part, base) });
        let used = d
            .meshes
            .iter()
            .any(|m| m.skin.is_some_and(|(k, _)| k == si));
        if used || s.inverse_bind.is_some() {
            let ibm: Vec<Mat4> = match s.inverse_bind {
                Some(m) if m.len() == j => m.to_vec(),
                Some(m) => return Err(format!("{} inverse bind matrices for {j} joints", m.len())),
                None => rest_inverse_bind(sk),
            };
            let flat: Vec<f32> = ibm.iter().flat_map(|m| m.to_cols_array()).collect();
            o["inverseBindMatrices"] = json!(b.floats(&flat, 16, "MAT4", None, false));
        }
        if let Some(n) = s.name {
            o["name"] = json!(n);
        }
        skinned[s.skeleton] = true;
        skins.push(o);
    }
    let materials = d.materials.filter(|m| !m.is_empty());
    let mut meshes = Vec::new();
    let mut mesh_nodes = Vec::with_capacity(d.meshes.len());
    for m in &d.meshes {
        let joints = match m.skin {
            Some((k, _)) => Some(
                d.skins
                    .get(k)
                    .map(|s| d.skeletons[s.skeleton].skeleton.len())
                    .ok_or_else(|| format!("mesh '{}': skin {k} is not written", m.name))?,
            ),
            None => None,
        };
        meshes.push(mesh_object(
            &mut b,
            m,
            joints,
            materials.map_or(0, |x| x.materials.len()),
        )?);
        let mut node = json!({ "name": m.name, "mesh": meshes.len() - 1 });
        let index = nodes.len();
        mesh_nodes.push(index);
        let parent = m.parent.filter(|p| {
            d.skeletons
                .get(p.skin)
                .is_some_and(|s| p.joint < s.skeleton.len())
        });
        match (m.skin, parent) {
            (Some((k, _)), _) => {
                node["skin"] = json!(k);
                scene_nodes.push(index);
            }
            (None, Some(p)) => {
                set_trs(&mut node, &p.local);
                let joint = &mut nodes[bases[p.skin] + p.joint];
                match joint.get_mut("children").and_then(Value::as_array_mut) {
                    Some(c) => c.push(json!(index)),
                    None => joint["children"] = json!([index]),
                }
            }
            (None, None) => {
                set_trs(&mut node, &m.transform);
                scene_nodes.push(index);
            }
        }
        nodes.push(node);
    }
    if let Some(mat) = materials {
        let images: Vec<Value> = mat
            .images
            .iter()
            .map(|im| {
                let mut o = if im.bytes.is_empty() {
                    json!({ "uri": im.uri.clone().unwrap_or_default() })
                } else {
                    let v = b.view(&im.bytes);
                    json!({ "bufferView": v, "mimeType": im.mime })
                };
                if let Some(n) = &im.name {
                    o["name"] = json!(n);
                }
                o
            })
            .collect();
        doc["materials"] = json!(mat.materials);
        if !mat.textures.is_empty() {
            doc["textures"] = json!(mat.textures);
        }
        if !mat.samplers.is_empty() {
            doc["samplers"] = json!(mat.samplers);
        }
        if !images.is_empty() {
            doc["images"] = json!(images);
        }
        if !mat.extensions_used.is_empty() {
            doc["extensionsUsed"] = json!(mat.extensions_used);
        }
        if !mat.extensions_required.is_empty() {
            doc["extensionsRequired"] = json!(mat.extensions_required);
        }
    }
    let mut animations = Vec::new();
    for (k, part) in d.skeletons.iter().enumerate() {
        if !skinned[k] {
            let sk = part.skeleton;
            let base = bases[k];
            skins.push(json!({ "joints": (base..base + sk.len()).collect::<Vec<_>>(), "skeleton": common_root(part, base) }));
        }
        for (name, clip) in &part.clips {
            if !clip.skeleton().same_hierarchy(part.skeleton) {
                return Err(format!("clip '{name}' belongs to another skeleton"));
            }
            animations.extend(animation(&mut b, name, clip, part.skeleton, bases[k]));
        }
    }
    for m in d.morph {
        add_morph(&mut b, m, &mesh_nodes, &mut animations);
    }
    if !skins.is_empty() {
        doc["skins"] = json!(skins);
    }
    if !meshes.is_empty() {
        doc["meshes"] = json!(meshes);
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
