//! A whole skinned mesh deformed by a pose in one call: forward kinematics, palette,
//! then LBS or DQS on positions and normals. For tools and front ends; engines with a
//! frame loop call the kernels on their own buffers.

use super::{dqs, lbs, lbs_directions, palette, DqsPalette, NormalMode, SkinError, SkinWeights};
use crate::mesh::Mesh;
use crate::pose::{forward_kinematics, PoseRef};
use crate::skeleton::Skeleton;
use glam::{Mat4, Vec3};

/// The skinning method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Linear blend skinning.
    #[default]
    Lbs,
    /// Dual quaternion skinning.
    Dqs,
    /// Skinning about optimized centres of rotation ([`super::cor`]).
    Cor,
    /// LBS corrected by Delta Mush ([`super::delta_mush`]).
    DeltaMush,
}

/// A mesh bound to a skeleton.
#[derive(Clone, Copy, Debug)]
pub struct Rig<'a> {
    pub mesh: &'a Mesh,
    pub weights: &'a SkinWeights,
    pub skeleton: &'a Skeleton,
    /// One per joint.
    pub inverse_bind: &'a [Mat4],
    /// The transform above the skeleton.
    pub root: Mat4,
}

impl Rig<'_> {
    /// The skinning palette of `pose`: forward kinematics, then the transform above
    /// the skeleton and the inverse binds.
    pub fn palette(&self, pose: PoseRef<'_>) -> Result<Vec<Mat4>, SkinError> {
        let j = self.skeleton.len();
        let mut model = vec![Mat4::IDENTITY; j];
        forward_kinematics(self.skeleton, pose, &mut model).map_err(|_| SkinError::Length {
            what: "pose",
            expected: j,
            found: pose.rotations.len(),
        })?;
        let mut pal = vec![Mat4::IDENTITY; j];
        palette(&self.root, &model, self.inverse_bind, &mut pal)?;
        Ok(pal)
    }

    /// The mesh in `pose`: positions, normals and tangents skinned; everything else
    /// copied. [`Method::Cor`] computes the mesh's centres of rotation first: who poses
    /// a mesh many times computes them once and calls [`Rig::deform_with`].
    pub fn deform(&self, pose: PoseRef<'_>, method: Method) -> Result<Mesh, SkinError> {
        self.deform_with(pose, method, None)
    }

    /// [`Rig::deform`] with the centres of rotation given (for [`Method::Cor`]; from
    /// [`super::centers_of_rotation`] of the bind mesh).
    pub fn deform_with(
        &self,
        pose: PoseRef<'_>,
        method: Method,
        centers: Option<&[Vec3]>,
    ) -> Result<Mesh, SkinError> {
        let pal = self.palette(pose)?;
        let mut out = self.mesh.clone();
        let v = self.mesh.num_vertices();
        let mut normals = self.mesh.normals.clone();
        if normals.len() != v {
            let mut m = self.mesh.clone();
            m.compute_normals();
            normals = m.normals;
        }
        out.normals = vec![Vec3::ZERO; v];
        match method {
            Method::Lbs => lbs(
                &pal,
                self.weights,
                &self.mesh.positions,
                &normals,
                &mut out.positions,
                &mut out.normals,
                NormalMode::Cofactor,
            )?,
            Method::Dqs => dqs(
                &DqsPalette::new(&pal),
                self.weights,
                &self.mesh.positions,
                &normals,
                &mut out.positions,
                &mut out.normals,
            )?,
            Method::DeltaMush => {
                lbs(
                    &pal,
                    self.weights,
                    &self.mesh.positions,
                    &[],
                    &mut out.positions,
                    &mut [],
                    NormalMode::Cofactor,
                )?;
                super::DeltaMush::new(self.mesh, super::delta_mush::ITERATIONS)?.apply(
                    &mut out.positions,
                    &mut out.normals,
                    &mut Default::default(),
                )?
            }
            Method::Cor => {
                let owned;
                let centers = match centers {
                    Some(c) => c,
                    None => {
                        owned = super::centers_of_rotation(
                            self.mesh,
                            self.weights,
                            &Default::default(),
                        )?;
                        &owned
                    }
                };
                super::cor(
                    &super::CorPalette::new(&pal),
                    self.weights,
                    centers,
                    &self.mesh.positions,
                    &normals,
                    &mut out.positions,
                    &mut out.normals,
                )?
            }
        }
        if self.mesh.tangents.len() == v {
            // Tangents follow the surface through the blended matrix (for DQS too: an
            // approximation of its blended rotation), handedness kept.
            let dirs: Vec<Vec3> = self.mesh.tangents.iter().map(|t| t.truncate()).collect();
            let mut moved = vec![Vec3::ZERO; v];
            lbs_directions(&pal, self.weights, &dirs, &mut moved)?;
            for (t, m) in out.tangents.iter_mut().zip(moved) {
                *t = m.extend(t.w);
            }
        }
        Ok(out)
    }
}
