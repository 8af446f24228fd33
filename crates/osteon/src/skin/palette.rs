//! The skinning palette: `M_j = R P_j B_j^-1`, with `P_j` joint j's model matrix in
//! the pose, `B_j^-1` its inverse bind matrix, and `R` the transform of what lies above
//! the skeleton (glTF's parent nodes; identity for BVH).

use super::{check_len, SkinError};
use crate::skeleton::Skeleton;
use glam::Mat4;

pub fn palette(
    root: &Mat4,
    model: &[Mat4],
    inverse_bind: &[Mat4],
    out: &mut [Mat4],
) -> Result<(), SkinError> {
    check_len("inverse bind matrices", model.len(), inverse_bind.len())?;
    check_len("palette output", model.len(), out.len())?;
    for ((o, m), b) in out.iter_mut().zip(model).zip(inverse_bind) {
        *o = *root * *m * *b;
    }
    Ok(())
}

/// Inverse bind matrices from the skeleton's rest pose (for a mesh modelled in it).
pub fn rest_inverse_bind(skeleton: &Skeleton) -> Vec<Mat4> {
    crate::pose::rest_model(skeleton)
        .iter()
        .map(Mat4::inverse)
        .collect()
}
