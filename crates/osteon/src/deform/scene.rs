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
use crate::skin::{Method, Prepared};
use glam::{Mat3, Mat4, Vec3};
use std::sync::Arc;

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
    /// Each skinned mesh's preparation for the method it was last posed by (CoR's
    /// centres, delta mush's offsets), made the first time.
    prepared: Vec<std::sync::Mutex<Option<Arc<Prepared>>>>,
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
        let prepared = gltf.meshes.iter().map(|_| Default::default()).collect();
        Ok(Scene {
            gltf,
            morphs,
            prepared,
        })
    }

    /// The scene's animations by name, in file order: the skins' clips and the morph
    /// weight animations (an animation that moves both is named once).
    pub fn animations(&self) -> Vec<&'g str> {
        let g = self.gltf;
        let mut names: Vec<&str> = Vec::new();
        let all = g
            .skins
            .iter()
            .flat_map(|s| &s.animations)
            .map(|a| a.name.as_str())
            .chain(g.morph_animations.iter().map(|a| a.name.as_str()));
        for a in all {
            if !names.contains(&a) {
                names.push(a);
            }
        }
        names
    }

    /// The animation `key` names (an index, else a name; `none`: no animation; `None`: the
    /// first, if any). `Err` lists the animations there are.
    pub fn pick(&self, key: Option<&str>) -> Result<Option<&'g str>, String> {
        let names = self.animations();
        match key {
            Some("none") => Ok(None),
            Some(k) => k
                .parse::<usize>()
                .ok()
                .and_then(|i| names.get(i).copied())
                .or_else(|| names.iter().copied().find(|n| *n == k))
                .map(Some)
                .ok_or_else(|| format!("no animation {k:?} (animations: {names:?})")),
            None => Ok(names.first().copied()),
        }
    }

    /// The first skin clip of animation `name`: what times it.
    pub fn timing(&self, name: &str) -> Option<&'g crate::io::gltf::Animation> {
        self.gltf
            .skins
            .iter()
            .flat_map(|s| &s.animations)
            .find(|x| x.name == name)
    }

    /// How long animation `name` lasts: the longest of its clips and weights tracks.
    pub fn duration(&self, name: &str) -> f64 {
        self.gltf
            .morph_animations
            .iter()
            .filter(|m| m.name == name)
            .flat_map(|m| &m.tracks)
            .filter_map(|t| t.times.last().copied())
            .fold(
                self.timing(name).map_or(0.0, |c| c.clip.duration()),
                f64::max,
            )
    }

    /// Animation `name`'s own rate: its skin clip's frame rate; for weights alone,
    /// the keys' spacing when even (a sequence stored as morph targets); else 30.
    pub fn fps(&self, name: &str) -> f64 {
        if let Some(a) = self.timing(name) {
            return a.clip.fps();
        }
        let even = self
            .gltf
            .morph_animations
            .iter()
            .filter(|m| m.name == name)
            .flat_map(|m| &m.tracks)
            .find_map(|t| {
                let dt = t.times.get(1).map(|&b| b - t.times[0])?;
                let even = dt > 0.0
                    && t.times
                        .windows(2)
                        .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-6 * dt.max(1e-3) + 1e-6);
                even.then(|| 1.0 / dt)
            });
        even.unwrap_or(30.0)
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
                    let bind = asset.rig(skin).expect("a skinned mesh with weights");
                    let prepared = {
                        let mut slot = self.prepared[i].lock().expect("no panic holds it");
                        match slot.as_ref().filter(|p| p.serves(method)) {
                            Some(p) => p.clone(),
                            None => {
                                let p = Arc::new(Prepared::new(bind.mesh, bind.weights, method)?);
                                *slot = Some(p.clone());
                                p
                            }
                        }
                    };
                    let rig = crate::skin::Rig {
                        mesh: &base,
                        ..bind
                    };
                    rig.deform_with(
                        pose_of(skin, animation, t).as_ref(),
                        method,
                        Some(&prepared),
                    )?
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
