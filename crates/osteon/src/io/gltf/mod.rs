//! glTF 2.0 (`.gltf` with external or embedded buffers, and `.glb`): skins as
//! skeletons with inverse bind matrices, meshes with skin weights and morph targets,
//! animations as clips.
//!
//! A skin's joints become a [`Skeleton`] in an order with parents first; the vertices'
//! JOINTS_n are renumbered to match. The transform of the nodes above the skeleton is
//! kept as `root_transform`. An animation becomes one [`Clip`] per skin it moves,
//! sampled on frames whose spacing puts every key on a frame (the keys' own spacing
//! when even; a whole fraction of the smallest one otherwise, down to 1/240 s), so that
//! the clip holds every key exactly.

mod accessor;
mod animation;
mod materials;
mod morph;
mod read;
mod write;

pub use animation::Interpolation;
pub use materials::{Image, Materials};
pub use morph::{MorphAnimation, WeightsTrack};
pub use read::{parse_gltf, read_gltf, ReadError};
pub use write::{gltf_bytes, write_gltf, write_gltf_document, GltfOutput, MeshLook};

use crate::clip::Clip;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::SkinWeights;
use glam::{Mat4, Vec3};

/// What a glTF file holds, as osteon uses it.
#[derive(Debug, Clone)]
pub struct Gltf {
    pub skins: Vec<Skin>,
    pub meshes: Vec<MeshAsset>,
    /// Materials, textures and images, as the file gave them (for writing back).
    pub materials: Materials,
    /// Each animation's morph target weight tracks (by the animation's name).
    pub morph_animations: Vec<MorphAnimation>,
    /// Things skipped or repaired while reading, as text.
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct Skin {
    pub name: String,
    pub skeleton: Skeleton,
    /// One per skeleton joint (skeleton order).
    pub inverse_bind: Vec<Mat4>,
    /// World transform of the nodes above the skeleton's roots.
    pub root_transform: Mat4,
    /// The glTF node of each skeleton joint.
    pub joint_nodes: Vec<usize>,
    pub animations: Vec<Animation>,
}

#[derive(Debug, Clone)]
pub struct Animation {
    pub name: String,
    pub clip: Clip,
}

/// A morph target: per-vertex displacements.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphTarget {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// TANGENT deltas (x, y, z: the handedness w does not morph), or empty.
    pub tangents: Vec<Vec3>,
}

#[derive(Debug, Clone)]
pub struct MeshAsset {
    pub name: String,
    /// The mesh's primitives merged into one triangle list.
    pub mesh: Mesh,
    /// Index into [`Gltf::skins`] of the skin that deforms it.
    pub skin: Option<usize>,
    /// Weights with joints numbered as that skin's skeleton.
    pub weights: Option<SkinWeights>,
    pub morph_targets: Vec<MorphTarget>,
    /// The mesh's default morph weights (`weights`), one per target, or empty.
    pub morph_weights: Vec<f32>,
    /// The mesh's `extras` as read (target names live there), for writing back.
    pub extras: Option<serde_json::Value>,
    /// World transform of the mesh's node (glTF ignores it for skinned meshes).
    pub transform: Mat4,
    /// The glTF primitives the mesh was merged from, in order: each one's triangles
    /// and material, so that a mesh written back keeps its materials.
    pub primitives: Vec<Primitive>,
    /// A mesh without a skin whose node hangs under a joint (a helmet on a head
    /// bone): that joint and the mesh's transform relative to it, so that it moves
    /// with the joint in what is written back.
    pub parent_joint: Option<ParentJoint>,
}

/// The joint a rigid mesh hangs under: joint `joint` of skin `skin`, and the mesh
/// node's transform relative to that joint's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParentJoint {
    pub skin: usize,
    pub joint: usize,
    pub local: Mat4,
}

/// A run of a merged mesh's triangles that came from one glTF primitive: indices
/// `first .. first + count` of [`crate::Mesh::indices`], drawn with `material` (an
/// index into [`Materials::materials`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Primitive {
    pub first: usize,
    pub count: usize,
    pub material: Option<usize>,
}

impl Gltf {
    /// A skin by name, or by index written as a number.
    pub fn skin(&self, key: &str) -> Option<&Skin> {
        key.parse::<usize>()
            .ok()
            .and_then(|i| self.skins.get(i))
            .or_else(|| self.skins.iter().find(|s| s.name == key))
    }

    /// A mesh by name, or by index written as a number.
    pub fn mesh(&self, key: &str) -> Option<&MeshAsset> {
        key.parse::<usize>()
            .ok()
            .and_then(|i| self.meshes.get(i))
            .or_else(|| self.meshes.iter().find(|m| m.name == key))
    }

    /// The first skinned mesh and its skin: the character, for most files.
    pub fn character(&self) -> Option<(&MeshAsset, &Skin)> {
        self.meshes
            .iter()
            .find_map(|m| Some((m, self.skins.get(m.skin?)?)))
    }
}

/// `m` with its translation times `s` (a rigid or similarity transform in other units).
fn translation_scaled(m: Mat4, s: f32) -> Mat4 {
    let mut m = m;
    m.w_axis = (m.w_axis.truncate() * s).extend(m.w_axis.w);
    m
}

impl Gltf {
    /// The file with only the animation `keep` names (by name, or by index within a
    /// skin; `None`: every animation), each of its clips and morph weight tracks
    /// trimmed to `start..end` and resampled at `fps` alike
    /// ([`Clip::retimed`], [`MorphAnimation::edited`]). `None` when `keep` names no
    /// animation.
    pub fn retimed(
        &self,
        keep: Option<&str>,
        start: Option<f64>,
        end: Option<f64>,
        fps: Option<f64>,
    ) -> Result<Option<Gltf>, crate::clip::ClipError> {
        let mut g = self.clone();
        let chosen =
            |name: &str, i: usize| keep.is_none_or(|k| name == k || k.parse::<usize>() == Ok(i));
        let mut kept = Vec::new();
        for skin in &mut g.skins {
            let animations = std::mem::take(&mut skin.animations);
            for (i, mut a) in animations.into_iter().enumerate() {
                if chosen(&a.name, i) {
                    a.clip = a.clip.retimed(start, end, fps)?;
                    kept.push(a.name.clone());
                    skin.animations.push(a);
                }
            }
        }
        if let Some(k) = keep {
            kept.push(k.to_string());
            if kept.len() == 1 && !g.morph_animations.iter().any(|m| m.name == k) {
                return Ok(None);
            }
        }
        let edited = start.is_some() || end.is_some() || fps.is_some();
        g.morph_animations = std::mem::take(&mut g.morph_animations)
            .into_iter()
            .filter(|m| keep.is_none() || kept.contains(&m.name))
            .map(|m| match edited {
                true => m.edited(start.unwrap_or(0.0), end.unwrap_or(f64::INFINITY), fps),
                false => m,
            })
            .collect();
        Ok(Some(g))
    }

    /// The same file in other units: every length times `s` (mesh positions and morph
    /// offsets, joint offsets, clip translations, the translations of inverse bind
    /// matrices and of the transforms above skeletons and meshes). Skinned and placed
    /// meshes then land at `s` times where they were: for similarity transforms,
    /// `s (R M B v) = R' M' B' (s v)` with every primed translation scaled.
    pub fn scaled(&self, s: f32) -> Gltf {
        let mut g = self.clone();
        for skin in &mut g.skins {
            skin.skeleton = skin.skeleton.scaled(s);
            skin.root_transform = translation_scaled(skin.root_transform, s);
            for b in &mut skin.inverse_bind {
                *b = translation_scaled(*b, s);
            }
            for a in &mut skin.animations {
                a.clip = a.clip.scaled(s);
            }
        }
        for m in &mut g.meshes {
            for p in &mut m.mesh.positions {
                *p *= s;
            }
            for t in &mut m.morph_targets {
                for p in &mut t.positions {
                    *p *= s;
                }
            }
            m.transform = translation_scaled(m.transform, s);
        }
        g
    }
}

impl MeshAsset {
    /// This mesh bound to `skin` (its weights must be there).
    pub fn rig<'a>(&'a self, skin: &'a Skin) -> Option<crate::skin::Rig<'a>> {
        Some(crate::skin::Rig {
            mesh: &self.mesh,
            weights: self.weights.as_ref()?,
            skeleton: &skin.skeleton,
            inverse_bind: &skin.inverse_bind,
            root: skin.root_transform,
        })
    }
}

impl Skin {
    /// An animation by name, or by index written as a number.
    pub fn animation(&self, key: &str) -> Option<&Animation> {
        key.parse::<usize>()
            .ok()
            .and_then(|i| self.animations.get(i))
            .or_else(|| self.animations.iter().find(|a| a.name == key))
    }
}
