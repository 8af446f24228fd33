//! Skin weights by distance to the bones: for vertex `v` and joint `j`,
//! `w_j ∝ 1 / max(d_j(v), ε)^p`, with `d_j` the distance from `v` to the nearest of
//! the segments from joint j to its children (end sites count as bone ends; a leaf
//! joint is a point), `ε` a thousandth of the skeleton's size so that the weights do
//! not depend on units, and the top K kept and renormalised. Robust on any mesh; the
//! fallback of the heat method.

use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{SkinWeights, WeightsError};
use glam::{Mat4, Vec3};

/// A segment that moves with `joint`: from the joint to one of its children.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bone {
    pub joint: usize,
    pub a: Vec3,
    pub b: Vec3,
}

impl Bone {
    /// Distance from `p` to the segment.
    pub fn distance(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let len2 = ab.length_squared();
        let t = if len2 > 0.0 {
            ((p - self.a).dot(ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (self.a + ab * t)).length()
    }
}

/// The bones of `skeleton` in the rest pose, in model space. End sites move with their
/// parent and get no bone of their own.
pub fn bones_in_pose(skeleton: &Skeleton) -> Vec<Bone> {
    bones_at(skeleton, &rest_positions(skeleton))
}

/// Model-space joint positions of the skeleton's rest pose: the bind pose of a mesh
/// modelled around a BVH skeleton. (For glTF, the bind pose is the inverse of each
/// inverse bind matrix: see [`bind_positions`].)
pub fn rest_positions(skeleton: &Skeleton) -> Vec<Vec3> {
    crate::pose::rest_model(skeleton)
        .iter()
        .map(|m| m.w_axis.truncate())
        .collect()
}

/// The size of a skeleton: the diagonal of its rest joints' box (at least 1e-6), the
/// scale tolerances and thresholds are taken relative to.
pub fn rest_size(skeleton: &Skeleton) -> f32 {
    let p = rest_positions(skeleton);
    let Some(&first) = p.first() else { return 1e-6 };
    let (lo, hi) = p
        .iter()
        .fold((first, first), |(a, b), &q| (a.min(q), b.max(q)));
    (hi - lo).length().max(1e-6)
}

/// Joint positions in the mesh's space from inverse bind matrices: `B_j^-1` maps the
/// joint's frame to the mesh, so its translation is where the joint was at binding.
pub fn bind_positions(inverse_bind: &[Mat4]) -> Vec<Vec3> {
    inverse_bind
        .iter()
        .map(|b| b.inverse().w_axis.truncate())
        .collect()
}

/// The bones of `skeleton` with its joints at `pos` (model space, one per joint).
pub fn bones_at(skeleton: &Skeleton, pos: &[Vec3]) -> Vec<Bone> {
    let mut bones = Vec::new();
    for j in 0..skeleton.len() {
        if skeleton.is_end_site(j) {
            continue;
        }
        let mut any = false;
        for c in skeleton.children(j) {
            bones.push(Bone {
                joint: j,
                a: pos[j],
                b: pos[c],
            });
            any = true;
        }
        if !any {
            bones.push(Bone {
                joint: j,
                a: pos[j],
                b: pos[j],
            });
        }
    }
    bones
}

/// Weights for every vertex of `mesh` by inverse distance to the bones of `skeleton`
/// (rest pose), falloff power `power` (4 is a good default), `k` influences.
pub fn distance_weights(
    mesh: &Mesh,
    skeleton: &Skeleton,
    power: f32,
    k: usize,
) -> Result<SkinWeights, WeightsError> {
    distance_weights_at(mesh, skeleton, &rest_positions(skeleton), power, k)
}

/// [`distance_weights`] with the joints at `joint_positions` (the bind pose).
pub fn distance_weights_at(
    mesh: &Mesh,
    skeleton: &Skeleton,
    joint_positions: &[Vec3],
    power: f32,
    k: usize,
) -> Result<SkinWeights, WeightsError> {
    let bones = bones_at(skeleton, joint_positions);
    let size = bones
        .iter()
        .flat_map(|b| [b.a, b.b])
        .fold(None, |acc: Option<(Vec3, Vec3)>, p| {
            Some(acc.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
        })
        .map_or(1.0, |(lo, hi)| (hi - lo).length().max(f32::MIN_POSITIVE));
    let eps = 1e-3 * size;
    let joints = skeleton.len();
    let mut nearest = vec![f32::INFINITY; joints];
    SkinWeights::from_influences(
        k,
        joints,
        mesh.positions.iter().map(|&p| {
            nearest.fill(f32::INFINITY);
            for b in &bones {
                nearest[b.joint] = nearest[b.joint].min(b.distance(p));
            }
            // Relative to the nearest bone, so that far vertices keep finite weights.
            let dmin = nearest
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min)
                .max(eps);
            nearest
                .iter()
                .enumerate()
                .filter(|(_, d)| d.is_finite())
                .map(|(j, &d)| (j as u32, (dmin / d.max(eps)).powf(power)))
                .filter(|&(_, w)| w > 1e-6)
                .collect()
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin::cylinder;

    #[test]
    fn a_vertex_on_a_bone_is_dominated_by_it_and_units_do_not_matter() {
        let c = cylinder(21, 16);
        let w = distance_weights(&c.mesh, &c.skeleton, 4.0, 4).unwrap();
        w.validate(c.skeleton.len()).unwrap();
        // The bottom cap's centre lies on bone0, the top one's on bone1.
        let n = c.mesh.num_vertices();
        assert_eq!(w.vertex(n - 2).next().unwrap().0, 0);
        assert_eq!(w.vertex(n - 1).next().unwrap().0, 1);
        // The same mesh and skeleton in centimetres give the same weights.
        let mut big = c.mesh.clone();
        for p in &mut big.positions {
            *p *= 100.0;
        }
        let w2 = distance_weights(&big, &c.skeleton.scaled(100.0), 4.0, 4).unwrap();
        for (a, b) in w.weights().iter().zip(w2.weights()) {
            assert!((a - b).abs() < 1e-5);
        }
    }
}
