//! A whole skinned mesh deformed by a pose in one call: forward kinematics, palette,
//! then LBS, DQS, CoR, delta mush or direct delta mush on positions and normals. For tools and front ends; engines with a
//! frame loop call the kernels on their own buffers.

use super::{lbs_directions, palette, DqsPalette, NormalMode, SkinError, SkinWeights};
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
    /// Direct Delta Mush ([`super::direct_delta_mush`]): delta mush's smoothing
    /// folded into matrices computed once.
    DirectDeltaMush,
}

impl Method {
    /// Every method by the name the command line, the viewer and Python take.
    pub const NAMES: [(&'static str, Method); 5] = [
        ("lbs", Method::Lbs),
        ("dqs", Method::Dqs),
        ("cor", Method::Cor),
        ("delta-mush", Method::DeltaMush),
        ("direct-delta-mush", Method::DirectDeltaMush),
    ];

    /// The method of that name, or an error that names them all.
    pub fn from_name(name: &str) -> Result<Method, String> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, m)| *m)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::NAMES.iter().map(|(n, _)| *n).collect();
                format!("method {name:?}: {}", names.join(", "))
            })
    }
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
    /// copied. [`Method::Cor`] and the delta mushes prepare the bind mesh first:
    /// who poses a mesh many times prepares it once ([`Prepared::new`]) and calls
    /// [`Rig::deform_with`].
    pub fn deform(&self, pose: PoseRef<'_>, method: Method) -> Result<Mesh, SkinError> {
        self.deform_with(pose, method, None)
    }

    /// [`Rig::deform`] with the method's preparation of the bind mesh given.
    pub fn deform_with(
        &self,
        pose: PoseRef<'_>,
        method: Method,
        prepared: Option<&Prepared>,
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
        skin_mesh(
            &pal,
            self.weights,
            self.mesh,
            &normals,
            method,
            prepared,
            &mut out.positions,
            &mut out.normals,
        )?;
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

/// What a method computes once from the bind mesh and its weights: nothing for LBS and
/// DQS, each vertex's centre of rotation for CoR, the rest offsets for delta mush, the
/// smoothed moments for direct delta mush.
#[derive(Debug, Clone)]
pub enum Prepared {
    Nothing,
    Centers(Vec<Vec3>),
    Mush(super::DeltaMush),
    Direct(super::DirectDeltaMush),
}

impl Prepared {
    pub fn new(mesh: &Mesh, weights: &SkinWeights, method: Method) -> Result<Prepared, SkinError> {
        Ok(match method {
            Method::Lbs | Method::Dqs => Prepared::Nothing,
            Method::Cor => Prepared::Centers(super::centers_of_rotation(
                mesh,
                weights,
                &Default::default(),
            )?),
            Method::DeltaMush => {
                Prepared::Mush(super::DeltaMush::new(mesh, super::delta_mush::ITERATIONS)?)
            }
            Method::DirectDeltaMush => Prepared::Direct(super::DirectDeltaMush::new(
                mesh,
                weights,
                super::delta_mush::ITERATIONS,
            )?),
        })
    }

    /// The centres of rotation, for CoR.
    pub fn centers(&self) -> Option<&[Vec3]> {
        match self {
            Prepared::Centers(c) => Some(c),
            _ => None,
        }
    }

    /// Whether this is what `method` needs (so that it need not be made again).
    pub fn serves(&self, method: Method) -> bool {
        matches!(
            (method, self),
            (Method::Lbs | Method::Dqs, _)
                | (Method::Cor, Prepared::Centers(_))
                | (Method::DeltaMush, Prepared::Mush(_))
                | (Method::DirectDeltaMush, Prepared::Direct(_))
        )
    }
}

/// `mesh`'s positions (and `normals`, one a vertex, when `out_normals` is not empty)
/// skinned by `palette` with `method`, on all cores with the `parallel` feature (large meshes
/// only: the kernels decide); `prepared` for CoR and delta mush (made here when `None`
/// or made for another method). The one dispatch of the methods, for the whole-mesh
/// callers ([`Rig`], the Python module).
#[allow(clippy::too_many_arguments)]
pub fn skin_mesh(
    palette: &[Mat4],
    weights: &SkinWeights,
    mesh: &Mesh,
    normals: &[Vec3],
    method: Method,
    prepared: Option<&Prepared>,
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    #[cfg(not(feature = "parallel"))]
    use super::{cor, dqs, lbs, DirectDeltaMush};
    #[cfg(not(feature = "parallel"))]
    let direct_apply = DirectDeltaMush::apply;
    #[cfg(feature = "parallel")]
    let direct_apply = super::DirectDeltaMush::apply_parallel;
    #[cfg(feature = "parallel")]
    use super::{cor::cor_parallel as cor, dqs::dqs_parallel as dqs, lbs::lbs_parallel as lbs};
    let normals: &[Vec3] = if out_normals.is_empty() { &[] } else { normals };
    let owned;
    let prepared = match prepared {
        Some(p) if p.serves(method) => p,
        _ => {
            owned = Prepared::new(mesh, weights, method)?;
            &owned
        }
    };
    match (method, prepared) {
        (Method::Dqs, _) => dqs(
            &DqsPalette::new(palette),
            weights,
            &mesh.positions,
            normals,
            out_positions,
            out_normals,
        ),
        (Method::Cor, Prepared::Centers(centers)) => cor(
            &super::CorPalette::new(palette),
            weights,
            centers,
            &mesh.positions,
            normals,
            out_positions,
            out_normals,
        ),
        (Method::DeltaMush, Prepared::Mush(mush)) => {
            lbs(
                palette,
                weights,
                &mesh.positions,
                &[],
                out_positions,
                &mut [],
                NormalMode::Cofactor,
            )?;
            // The corrected surface's normals come with it, asked for or not.
            let mut scratch_normals;
            let n = if out_normals.is_empty() {
                scratch_normals = vec![Vec3::ZERO; out_positions.len()];
                &mut scratch_normals[..]
            } else {
                out_normals
            };
            mush.apply(out_positions, n, &mut Default::default())
        }
        (Method::DirectDeltaMush, Prepared::Direct(direct)) => direct_apply(
            direct,
            &super::CorPalette::new(palette),
            &mesh.positions,
            normals,
            out_positions,
            out_normals,
        ),
        _ => lbs(
            palette,
            weights,
            &mesh.positions,
            normals,
            out_positions,
            out_normals,
            NormalMode::Cofactor,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::Method;

    #[test]
    fn every_method_by_its_name_and_a_wrong_name_lists_them() {
        for (name, m) in Method::NAMES {
            assert_eq!(Method::from_name(name), Ok(m));
        }
        let err = Method::from_name("mush").unwrap_err();
        assert!(
            err.contains("\"mush\"") && err.contains("direct-delta-mush"),
            "{err}"
        );
    }
}
