//! A glTF scene's meshes at a time of one of its animations, in world space, as a
//! viewer would draw them: each mesh morphed first (the animation's weights track,
//! else its default weights), then placed: a skinned mesh by its skin in the skin's
//! pose, a rigid mesh under a joint (a head on a neck bone) by that joint's world
//! transform, any other mesh by its node's transform. Without an animation, every
//! skin in its rest pose.

use super::morph::{morph_mesh, weights_at, MorphTargets};
use super::DeformError;
use crate::clip::Wrap;
use crate::io::gltf::{Gltf, Skin};
use crate::mesh::Mesh;
use crate::pose::{forward_kinematics, Pose};
use crate::skin::Method;
use glam::{Mat3, Mat4, Vec3};

/// A skin's pose at time `t` of the animation named `animation` (clamped to the
/// clip), or its rest pose without one or when the skin has no such animation.
pub fn pose_of(skin: &Skin, animation: Option<&str>, t: f64) -> Pose {
    let mut pose = Pose::rest(&skin.skeleton);
    if let Some(a) = animation.and_then(|a| skin.animations.iter().find(|x| x.name == a)) {
        let c = &a.clip;
        let t = t.clamp(0.0, c.duration());
        c.sample(t, Wrap::Clamp, &mut pose)
            .expect("a time within the clip and a pose of its skeleton");
    }
    pose
}

/// A glTF scene ready to pose: each mesh's morph targets made sparse once, for every
/// time it is posed at (a bake poses it at every sample).
pub struct Scene<'g> {
    pub gltf: &'g Gltf,
    morphs: Vec<Option<MorphTargets>>,
}

impl<'g> Scene<'g> {
    pub fn new(gltf: &'g Gltf) -> Result<Scene<'g>, DeformError> {
        let morphs = gltf
            .meshes
            .iter()
            .map(|m| {
                (!m.morph_targets.is_empty())
                    .then(|| MorphTargets::from_dense(m.mesh.num_vertices(), &m.morph_targets))
                    .transpose()
            })
            .collect::<Result<_, _>>()?;
        Ok(Scene { gltf, morphs })
    }

    /// Every mesh at time `t` of `animation`, in world space, one after the other in
    /// one mesh (positions, normals, triangles; UVs when every mesh has them).
    pub fn mesh_at(
        &self,
        animation: Option<&str>,
        t: f64,
        method: Method,
    ) -> Result<Mesh, DeformError> {
        let g = self.gltf;
        let mut out = Mesh::default();
        let all_uvs = g
            .meshes
            .iter()
            .all(|m| m.mesh.uvs.len() == m.mesh.num_vertices());
        for (i, (asset, morphs)) in g.meshes.iter().zip(&self.morphs).enumerate() {
            let base = match morphs {
                Some(targets) => morph_mesh(&asset.mesh, targets, &weights_at(g, i, animation, t))?,
                None => {
                    let mut m = asset.mesh.clone();
                    if m.normals.len() != m.positions.len() {
                        m.compute_normals();
                    }
                    m
                }
            };
            let placed = match (asset.skin.and_then(|s| g.skins.get(s)), &asset.parent_joint) {
                (Some(skin), _) if asset.weights.is_some() => {
                    let rig = crate::skin::Rig {
                        mesh: &base,
                        ..asset.rig(skin).expect("a skinned mesh with weights")
                    };
                    rig.deform(pose_of(skin, animation, t).as_ref(), method)?
                }
                (_, Some(pj)) if pj.skin < g.skins.len() => {
                    let skin = &g.skins[pj.skin];
                    let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
                    forward_kinematics(
                        &skin.skeleton,
                        pose_of(skin, animation, t).as_ref(),
                        &mut model,
                    )
                    .expect("a pose of the skin's skeleton");
                    transformed(base, skin.root_transform * model[pj.joint] * pj.local)
                }
                _ => transformed(base, asset.transform),
            };
            let first = out.positions.len() as u32;
            out.positions.extend(&placed.positions);
            out.normals.extend(&placed.normals);
            if all_uvs {
                out.uvs.extend(&placed.uvs);
            }
            out.indices
                .extend(placed.indices.iter().map(|&k| k + first));
        }
        Ok(out)
    }
}

/// Every mesh of `g` at time `t` of `animation` ([`Scene::mesh_at`], once).
pub fn scene_mesh(
    g: &Gltf,
    animation: Option<&str>,
    t: f64,
    method: Method,
) -> Result<Mesh, DeformError> {
    Scene::new(g)?.mesh_at(animation, t, method)
}

/// `m` moved by `world`: positions by it, normals by its inverse transpose.
fn transformed(mut m: Mesh, world: Mat4) -> Mesh {
    let normal = Mat3::from_mat4(world).inverse().transpose();
    for p in &mut m.positions {
        *p = world.transform_point3(*p);
    }
    for n in &mut m.normals {
        *n = (normal * *n).normalize_or(Vec3::Y);
    }
    m.tangents.clear();
    m
}
