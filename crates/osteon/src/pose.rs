//! Poses: local joint transforms, and forward kinematics to model space.
//!
//! Forward kinematics is one pass over the flat joint array,
//! `model[i] = model[parent(i)] * local[i]`, valid because parents come first. It
//! writes into a buffer the caller owns and allocates nothing, like ozz-animation's
//! local-to-model job: check the sizes, then run.

use crate::skeleton::Skeleton;
use glam::{Mat4, Quat, Vec3};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{what} has {found} entries, the skeleton has {expected} joints")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("the two poses belong to skeletons with different joints")]
    DifferentSkeletons,
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), PoseError> {
    if expected == found {
        Ok(())
    } else {
        Err(PoseError::Length {
            what,
            expected,
            found,
        })
    }
}

/// A local pose borrowed from somewhere (a clip frame, a [`Pose`]): per joint a
/// rotation and a translation relative to the parent, and optionally a scale (an empty
/// `scales` slice means unit scale everywhere).
#[derive(Debug, Clone, Copy)]
pub struct PoseRef<'a> {
    pub rotations: &'a [Quat],
    pub translations: &'a [Vec3],
    pub scales: &'a [Vec3],
}

/// An owned local pose, the output of sampling and blending.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pose {
    pub rotations: Vec<Quat>,
    pub translations: Vec<Vec3>,
    pub scales: Vec<Vec3>,
}

impl Pose {
    /// The skeleton's rest pose.
    pub fn rest(skeleton: &Skeleton) -> Pose {
        Pose {
            rotations: skeleton.rest().iter().map(|t| t.rotation).collect(),
            translations: skeleton.rest().iter().map(|t| t.translation).collect(),
            scales: Vec::new(),
        }
    }

    /// A pose of `joints` joints, all identity; a buffer to sample into.
    pub fn identity(joints: usize) -> Pose {
        Pose {
            rotations: vec![Quat::IDENTITY; joints],
            translations: vec![Vec3::ZERO; joints],
            scales: Vec::new(),
        }
    }

    pub fn as_ref(&self) -> PoseRef<'_> {
        PoseRef {
            rotations: &self.rotations,
            translations: &self.translations,
            scales: &self.scales,
        }
    }

    pub fn len(&self) -> usize {
        self.rotations.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rotations.is_empty()
    }
}

/// Model-space matrices of the skeleton's rest pose (allocates; for setup, not
/// per-frame work).
pub fn rest_model(skeleton: &Skeleton) -> Vec<Mat4> {
    let mut m = vec![Mat4::IDENTITY; skeleton.len()];
    forward_kinematics(skeleton, Pose::rest(skeleton).as_ref(), &mut m)
        .expect("rest pose matches its skeleton");
    m
}

/// Forward kinematics: model-space matrices of every joint of `pose` into `model`.
/// Errors when a slice's length is not the skeleton's joint count; never allocates.
pub fn forward_kinematics(
    skeleton: &Skeleton,
    pose: PoseRef<'_>,
    model: &mut [Mat4],
) -> Result<(), PoseError> {
    let n = skeleton.len();
    check_len("rotations", n, pose.rotations.len())?;
    check_len("translations", n, pose.translations.len())?;
    if !pose.scales.is_empty() {
        check_len("scales", n, pose.scales.len())?;
    }
    check_len("model output", n, model.len())?;
    let parents = skeleton.parents();
    #[cfg(target_arch = "x86_64")]
    if pose.scales.is_empty() && crate::cpu::has_avx2() {
        // SAFETY: the processor has AVX2 and FMA (checked just above); every slice has
        // the skeleton's length (checked above) and parents come before children.
        unsafe {
            crate::model_matrices::rigid_avx2(parents, pose.rotations, pose.translations, model)
        };
        return Ok(());
    }
    if pose.scales.is_empty() {
        rigid_portable(parents, pose.rotations, pose.translations, model);
    } else {
        for i in 0..n {
            let local = Mat4::from_scale_rotation_translation(
                pose.scales[i],
                pose.rotations[i],
                pose.translations[i],
            );
            model[i] = match parents[i] {
                p if p >= 0 => model[p as usize] * local,
                _ => local,
            };
        }
    }
    Ok(())
}

/// Model matrices of a rigid pose, joint by joint (the path without AVX2). Most joints
/// follow their parent directly (chains): keeping the last result in registers spares
/// the store-then-reload on the dependency chain.
pub(crate) fn rigid_portable(
    parents: &[i32],
    rotations: &[Quat],
    translations: &[Vec3],
    model: &mut [Mat4],
) {
    let mut prev = Mat4::IDENTITY;
    for i in 0..parents.len() {
        let (q, t) = (rotations[i], translations[i]);
        let p = parents[i];
        prev = if p < 0 {
            Mat4::from_rotation_translation(q, t)
        } else if p as usize == i.wrapping_sub(1) {
            compose_rigid(&prev, q, t)
        } else {
            compose_rigid(&model[p as usize], q, t)
        };
        model[i] = prev;
    }
}

/// `parent * [R(q) t; 0 1]` for an affine `parent`: the product of the 3x3 parts and
/// `parent * t`, skipping the constant bottom row that a full 4x4 product recomputes.
#[inline(always)]
fn compose_rigid(parent: &Mat4, q: Quat, t: Vec3) -> Mat4 {
    let r = glam::Mat3A::from_quat(q);
    let (c0, c1, c2) = (parent.x_axis, parent.y_axis, parent.z_axis);
    let col = |v: glam::Vec3A| c0 * v.x + c1 * v.y + c2 * v.z;
    Mat4::from_cols(
        col(r.x_axis),
        col(r.y_axis),
        col(r.z_axis),
        c0 * t.x + c1 * t.y + c2 * t.z + parent.w_axis,
    )
}

/// Joint positions in model space (the translation column of each model matrix).
pub fn joint_positions(model: &[Mat4], out: &mut [Vec3]) -> Result<(), PoseError> {
    check_len("position output", model.len(), out.len())?;
    for (o, m) in out.iter_mut().zip(model) {
        *o = m.w_axis.truncate();
    }
    Ok(())
}

/// World-to-local matrices: the inverse of each model matrix, taking a model-space
/// point into the joint's frame.
pub fn model_inverses(model: &[Mat4], out: &mut [Mat4]) -> Result<(), PoseError> {
    check_len("inverse output", model.len(), out.len())?;
    for (o, m) in out.iter_mut().zip(model) {
        *o = glam::Affine3A::from_mat4(*m).inverse().into();
    }
    Ok(())
}

/// The distance between two poses used to compare frames (motion graphs): the sum over
/// joints of the squared distance between their model-space positions. The two must
/// belong to skeletons with the same joints.
pub fn pose_distance(
    a: &Skeleton,
    model_a: &[Mat4],
    b: &Skeleton,
    model_b: &[Mat4],
) -> Result<f64, PoseError> {
    if !a.same_hierarchy(b) {
        return Err(PoseError::DifferentSkeletons);
    }
    check_len("first model pose", a.len(), model_a.len())?;
    check_len("second model pose", b.len(), model_b.len())?;
    Ok(model_a
        .iter()
        .zip(model_b)
        .map(|(x, y)| {
            let d = (x.w_axis - y.w_axis).truncate();
            (d.x as f64).powi(2) + (d.y as f64).powi(2) + (d.z as f64).powi(2)
        })
        .sum())
}
