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
use super::{prepare, Batch, Out, SkinError, SkinWeights};
use crate::math::dual_quat::DualQuat;
use glam::{Mat3, Mat4, Quat, Vec3, Vec3A, Vec4};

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

    /// Each joint's rigid part as a unit dual quaternion.
    pub fn rigid(&self) -> &[DualQuat] {
        &self.rigid
    }

    /// Each joint's scale/shear part (identity for a rigid joint).
    pub fn scale(&self) -> &[Mat4] {
        &self.scale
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
    let (batch, mut out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    run(palette, &batch, &mut out);
    Ok(())
}

/// [`dqs`] with the vertices split over threads (rayon) in chunks of 4k vertices.
#[cfg(feature = "parallel")]
pub fn dqs_parallel(
    palette: &DqsPalette,
    weights: &SkinWeights,
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    let (batch, out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    super::par_for_each(batch, out, |b, o| run(palette, b, o));
    Ok(())
}

/// Runs the FMA kernel for rigid palettes where the processor has it, else the
/// portable one.
fn run(palette: &DqsPalette, batch: &Batch<'_>, out: &mut Out<'_>) {
    #[cfg(target_arch = "x86_64")]
    if !palette.non_rigid && super::simd::available() {
        // SAFETY: the processor has FMA and AVX2, and the batch was checked (prepare).
        unsafe { super::simd::dqs_fma(&palette.rigid, batch, out) };
        return;
    }
    portable(palette, batch, out)
}

/// The kernel in portable SIMD (glam, SSE2 on x86-64), for any palette.
pub(crate) fn portable(palette: &DqsPalette, b: &Batch<'_>, out: &mut Out<'_>) {
    let with_normals = !b.normals.is_empty();
    let rows = b.joints.chunks_exact(b.k).zip(b.weights.chunks_exact(b.k));
    for (v, (js, ws)) in rows.enumerate().take(b.positions.len()) {
        // SAFETY: every joint index is below palette.len(), checked by prepare.
        let dq = |j: u16| unsafe { palette.rigid.get_unchecked(j as usize) };
        let pivot = Vec4::from(dq(js[0]).real);
        let mut real = Vec4::ZERO;
        let mut dual = Vec4::ZERO;
        for (&j, &w) in js.iter().zip(ws) {
            let q = dq(j);
            let r = Vec4::from(q.real);
            // Branch-free sign: neighbouring joints' hemispheres are not predictable.
            let s = w.copysign(r.dot(pivot));
            real += r * s;
            dual += q.dual * s;
        }
        let inv = real.length_recip();
        let (real, dual) = (real * inv, dual * inv);
        let (mut p, mut n) = (
            Vec3A::from(b.positions[v]),
            if with_normals {
                Vec3A::from(b.normals[v])
            } else {
                Vec3A::ZERO
            },
        );
        if palette.non_rigid {
            let c = super::lbs::blend::<8>(&palette.scale, js, ws);
            p = Vec3A::from_vec4(c[0] * p.x + c[1] * p.y + c[2] * p.z);
            if with_normals {
                n = Vec3A::from(cofactor_normal(&c, Vec3::from(n)));
            }
        }
        // With real part (r, w) and dual part (d, e): rotation of p by the unit real
        // part, p + 2 r × (r × p + w p), plus the translation 2 (w d - e r + r × d).
        let (r, wr) = (Vec3A::from_vec4(real), real.w);
        let (d, e) = (Vec3A::from_vec4(dual), dual.w);
        let rotate = |x: Vec3A| x + 2.0 * r.cross(r.cross(x) + wr * x);
        let t = 2.0 * (wr * d - e * r + r.cross(d));
        out.positions[v] = Vec3::from(rotate(p) + t);
        if with_normals {
            out.normals[v] = Vec3::from(rotate(n).normalize_or_zero());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{close, Rng};
    use super::*;

    /// The kernel that runs here (FMA where available) against the portable one.
    #[test]
    fn dispatched_kernel_equals_portable_kernel() {
        let mut rng = Rng::new(0x0fed_cba9_8765_4321);
        let palette = rng.palette(9, false);
        let dq = DqsPalette::new(&palette);
        assert!(dq.is_rigid());
        for k in 1..=8 {
            for v in [1usize, 2, 7, 8, 9, 16, 17, 64, 100] {
                let (pos, nrm, w) = rng.vertices(v, k, 9);
                let (mut p1, mut n1) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                let (mut p2, mut n2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                dqs(&dq, &w, &pos, &nrm, &mut p1, &mut n1).unwrap();
                let (b, mut o) = prepare(dq.len(), &w, &pos, &nrm, &mut p2, &mut n2).unwrap();
                portable(&dq, &b, &mut o);
                close(&p1, &p2, 2e-5);
                close(&n1, &n2, 2e-5);
            }
        }
    }
}
