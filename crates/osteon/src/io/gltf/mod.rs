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
mod read;
mod write;

pub use read::{parse_gltf, read_gltf, ReadError};
pub use write::{write_gltf, GltfOutput};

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
    /// World transform of the mesh's node (glTF ignores it for skinned meshes).
    pub transform: Mat4,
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
