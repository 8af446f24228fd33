//! Dual quaternion skinning (Kavan, Collins, Žára, O'Sullivan, "Geometric skinning
//! with approximate dual quaternion blending", 2008).
//!
//! Each palette matrix is split as `M_j = [R_j | t_j] S_j`: a rigid part, turned into a
//! unit dual quaternion `q̂_j`, and a scale/shear part `S_j = R_j^T A_j` (exact, with
//! `R_j` from the normalised columns of `A_j`). Per vertex the rigid parts are blended,
//! `b̂ = Σ w_i s_i q̂_i`, with `s_i = ±1` so that every real part lies in the hemisphere
//! of the most influential joint's (the antipodality check), and normalised by
//! `|b_real|`; a non-rigid palette first applies the linearly blended `Σ w_i S_i` to the
//! vertex, as the paper prescribes. Normals are rotated by the blended rotation (after
//! the cofactor of the blended scale part, when there is one).

use super::lbs::cofactor_normal;
use super::{check_inputs, SkinError, SkinWeights};
use crate::math::dual_quat::DualQuat;
use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

/// The palette as dual quaternions plus scale parts, recomputed each frame into
/// buffers that are reused.
#[derive(Debug, Clone, Default)]
pub struct DqsPalette {
    rigid: Vec<DualQuat>,
    /// Each joint's scale/shear part, as an affine matrix with no translation.
    scale: Vec<Mat4>,
    /// Whether any scale part differs from the identity.
    non_rigid: bool,
}

impl DqsPalette {
    pub fn new(palette: &[Mat4]) -> DqsPalette {
        let mut p = DqsPalette::default();
        p.update(palette);
        p
    }

    /// Recomputes from a palette; allocates only when it grows.
    pub fn update(&mut self, palette: &[Mat4]) {
        self.rigid.clear();
        self.scale.clear();
        self.non_rigid = false;
        for m in palette {
            let a = Mat3::from_mat4(*m);
            let r = Mat3::from_cols(
                a.x_axis.normalize_or(Vec3::X),
                a.y_axis.normalize_or(Vec3::Y),
                a.z_axis.normalize_or(Vec3::Z),
            );
            let q = Quat::from_mat3(&r).normalize();
            // S = R^T A with R the rotation of q (orthonormal, unlike r under shear).
            let s = Mat3::from_quat(q).transpose() * a;
            self.non_rigid |= !s.abs_diff_eq(Mat3::IDENTITY, 1e-5);
            self.rigid
                .push(DualQuat::from_rotation_translation(q, m.w_axis.truncate()));
            self.scale.push(Mat4::from_mat3(s));
        }
    }

    pub fn len(&self) -> usize {
        self.rigid.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rigid.is_empty()
    }

    pub fn is_rigid(&self) -> bool {
        !self.non_rigid
    }
}

/// Skins `positions` (and `normals`, when both normal slices are non-empty) by dual
/// quaternion blending into the output slices.
pub fn dqs(
    palette: &DqsPalette,
    weights: &SkinWeights,
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    check_inputs(
        palette.len(),
        weights,
        positions.len(),
        normals.len(),
        out_positions.len(),
        out_normals.len(),
    )?;
    let (k, joints, w) = (weights.k(), weights.joints(), weights.weights());
    let with_normals = !normals.is_empty();
    for v in 0..positions.len() {
        let (js, ws) = (&joints[v * k..(v + 1) * k], &w[v * k..(v + 1) * k]);
        let pivot = Vec4::from(palette.rigid[js[0] as usize].real);
        let mut real = Vec4::ZERO;
        let mut dual = Vec4::ZERO;
        for i in 0..k {
            let q = &palette.rigid[js[i] as usize];
            let r = Vec4::from(q.real);
            let s = if r.dot(pivot) < 0.0 { -ws[i] } else { ws[i] };
            real += r * s;
            dual += q.dual * s;
        }
        let inv = 1.0 / real.length();
        let b = DualQuat {
            real: Quat::from_vec4(real * inv),
            dual: dual * inv,
        };
        let (mut p, mut n) = (
            positions[v],
            if with_normals { normals[v] } else { Vec3::ZERO },
        );
        if palette.non_rigid {
            let c = super::lbs::blend::<8>(&palette.scale, js, ws);
            p = (c[0] * p.x + c[1] * p.y + c[2] * p.z).truncate();
            if with_normals {
                n = cofactor_normal(&c, n);
            }
        }
        out_positions[v] = b.transform_point(p);
        if with_normals {
            out_normals[v] = (b.real * n).normalize_or_zero();
        }
    }
    Ok(())
}
