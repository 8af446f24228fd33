//! Skinning + free-form deformation, as the lecture shows it: the lattice's control
//! points are skinned to the skeleton (linear blend, `P'_c = Σ_b w_cb M_b P_c`, their
//! own weights by distance to the bones), and the mesh follows the deformed lattice
//! (`X' = Σ B_ijk(s, t, u) P'_ijk`, [`super::ffd`]). Each mesh point then moves as a
//! smooth blend of a few lattice points' skinning: smooth deformation around joints
//! from few weights, and no weights on the mesh at all.
//!
//! A region lattice (around an elbow) deforms only what it holds: with `r` the
//! distance of a point's local coordinates to the nearest face of the box, over a
//! border band `β` the point goes from its own skinning (outside) to the lattice's
//! (`smoothstep(r / β)`), so that there is no seam at the faces.

use super::ffd::{Embedding, Lattice};
use super::DeformError;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{lbs, NormalMode, Rig, SkinWeights};
use glam::{Mat4, Vec3};

/// Part of the box, in local coordinates, over which a region lattice hands over to
/// the mesh's own skinning.
pub const BORDER: f32 = 0.15;

/// A lattice bound to a skeleton and to the points it deforms.
#[derive(Debug, Clone)]
pub struct SkinnedLattice {
    pub lattice: Lattice,
    /// One influence list per control point.
    pub weights: SkinWeights,
    rest: Vec<Vec3>,
    embedding: Embedding,
    /// Region lattices: each point's share of the lattice's deformation.
    blend: Option<Vec<f32>>,
}

impl SkinnedLattice {
    /// `points` (bind pose) embedded in `lattice`, whose control points have
    /// `weights`; `region`: only the points inside the box follow it (blended).
    pub fn new(
        lattice: Lattice,
        weights: SkinWeights,
        points: &[Vec3],
        region: bool,
    ) -> Result<SkinnedLattice, DeformError> {
        let rest = lattice.rest_control();
        if weights.num_vertices() != rest.len() {
            return Err(DeformError::Length {
                what: "control point weights",
                expected: rest.len(),
                found: weights.num_vertices(),
            });
        }
        let embedding = lattice.embed(points);
        let blend = region.then(|| {
            points
                .iter()
                .map(|&p| {
                    let s = lattice.local(p);
                    let r = s.min(Vec3::ONE - s).min_element();
                    if r <= 0.0 {
                        0.0
                    } else {
                        crate::math::smoothstep((r / BORDER).min(1.0))
                    }
                })
                .collect()
        });
        Ok(SkinnedLattice {
            lattice,
            weights,
            rest,
            embedding,
            blend,
        })
    }

    /// [`SkinnedLattice::new`] with the control points' weights by inverse distance to
    /// the bones of `skeleton` with its joints at `joints` (the bind pose; power 4,
    /// `k` influences: [`crate::rig::distance_weights_at`]).
    pub fn by_distance(
        lattice: Lattice,
        skeleton: &Skeleton,
        joints: &[Vec3],
        k: usize,
        points: &[Vec3],
        region: bool,
    ) -> Result<SkinnedLattice, DeformError> {
        let cloud = Mesh {
            positions: lattice.rest_control(),
            ..Mesh::default()
        };
        let weights = crate::rig::distance_weights_at(&cloud, skeleton, joints, 4.0, k)?;
        Self::new(lattice, weights, points, region)
    }

    /// The control points skinned by `palette` into `control` (one per control
    /// point): what the lattice looks like in that pose (a viewer draws it, a GPU
    /// evaluates the points from it).
    pub fn control(&self, palette: &[Mat4], control: &mut [Vec3]) -> Result<(), DeformError> {
        lbs(
            palette,
            &self.weights,
            &self.rest,
            &[],
            control,
            &mut [],
            NormalMode::Rigid,
        )?;
        Ok(())
    }

    /// The rest control points.
    pub fn rest_control(&self) -> &[Vec3] {
        &self.rest
    }

    /// Whether only the points inside the box follow the lattice.
    pub fn is_region(&self) -> bool {
        self.blend.is_some()
    }

    /// The points deformed by `palette`: the control points skinned into `control`
    /// (caller-owned, one per control point), then the points into `out`. A region
    /// lattice blends with `skinned` (the points' own skinning by the same palette;
    /// ignored, and may be empty, for a whole lattice). No allocation.
    pub fn deform(
        &self,
        palette: &[Mat4],
        skinned: &[Vec3],
        control: &mut [Vec3],
        out: &mut [Vec3],
    ) -> Result<(), DeformError> {
        self.control(palette, control)?;
        self.embedding.deform(control, out)?;
        if let Some(blend) = &self.blend {
            if skinned.len() != out.len() {
                return Err(DeformError::Length {
                    what: "skinned points of a region lattice",
                    expected: out.len(),
                    found: skinned.len(),
                });
            }
            for ((o, &s), &w) in out.iter_mut().zip(skinned).zip(blend) {
                *o = s + (*o - s) * w;
            }
        }
        Ok(())
    }
}

impl SkinnedLattice {
    /// One lattice of `divisions` around a rigged mesh's bind pose (5 % margin), its
    /// control points weighted by distance to the bones at the bind pose (four
    /// influences).
    pub fn around_rig(rig: &Rig<'_>, divisions: [usize; 3]) -> Result<SkinnedLattice, DeformError> {
        let pts = &rig.mesh.positions;
        let lattice = Lattice::around(pts, divisions, 0.05)?;
        // The joints where the bind pose has them, in the mesh's space.
        let joints = crate::rig::bind_positions(rig.inverse_bind);
        Self::by_distance(lattice, rig.skeleton, &joints, 4, pts, false)
    }

    /// The rigged mesh in `pose`, following this lattice (from [`Self::around_rig`]):
    /// positions deformed, normals recomputed from them.
    pub fn deform_rig(
        &self,
        rig: &Rig<'_>,
        pose: crate::pose::PoseRef<'_>,
    ) -> Result<Mesh, DeformError> {
        let pal = rig.palette(pose)?;
        let mut control = vec![Vec3::ZERO; self.rest.len()];
        let mut out = rig.mesh.clone();
        self.deform(&pal, &[], &mut control, &mut out.positions)?;
        out.tangents.clear();
        out.compute_normals();
        Ok(out)
    }
}
