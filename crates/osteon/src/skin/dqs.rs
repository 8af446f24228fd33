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

/// Palettes of up to this many joints carry the table of their hemisphere signs.
const HEMISPHERE_JOINTS: usize = 128;

/// The palette as dual quaternions plus scale parts, recomputed each frame into
/// buffers that are reused.
#[derive(Debug, Clone, Default)]
pub struct DqsPalette {
    rigid: Vec<DualQuat>,
    /// Each joint's scale/shear part, as an affine matrix with no translation.
    scale: Vec<Mat4>,
    /// Whether any scale part differs from the identity.
    non_rigid: bool,
    /// The antipodality check of every pair of joints, done once per palette rather
    /// than once per influence of every vertex: entry `a · J + b` is the sign bit of
    /// [`hemisphere_dot`]`(r_a, r_b)`, `0` or `0x8000_0000`, to be XORed into a weight.
    /// Empty above [`HEMISPHERE_JOINTS`] joints (`J²` entries), where the kernels take
    /// the dot products themselves.
    hemisphere: Vec<u32>,
}

/// `r_a · r_b` summed as `(x x' + y y') + (z z' + w w')`: the order every kernel uses,
/// so that a sign never depends on which kernel ran.
#[inline(always)]
pub(crate) fn hemisphere_dot(a: Quat, b: Quat) -> f32 {
    (a.x * b.x + a.y * b.y) + (a.z * b.z + a.w * b.w)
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
        self.build_hemisphere();
    }

    /// The table of signs from the rigid parts (see the field).
    fn build_hemisphere(&mut self) {
        self.hemisphere.clear();
        if self.rigid.len() <= HEMISPHERE_JOINTS {
            for a in &self.rigid {
                for b in &self.rigid {
                    let dot = hemisphere_dot(b.real, a.real);
                    self.hemisphere.push(dot.to_bits() & 0x8000_0000);
                }
            }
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
    if !palette.non_rigid && crate::cpu::has_avx2() {
        // SAFETY: the processor has FMA and AVX2, and the batch was checked (prepare).
        unsafe { super::simd::dqs_fma(&palette.rigid, &palette.hemisphere, batch, out) };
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
        let pivot = dq(js[0]).real;
        let signs = (!palette.hemisphere.is_empty())
            .then(|| &palette.hemisphere[js[0] as usize * palette.len()..]);
        let mut real = Vec4::ZERO;
        let mut dual = Vec4::ZERO;
        for (&j, &w) in js.iter().zip(ws) {
            let q = dq(j);
            // Branch-free sign: neighbouring joints' hemispheres are not predictable.
            let sign = match signs {
                Some(row) => row[j as usize],
                None => hemisphere_dot(q.real, pivot).to_bits() & 0x8000_0000,
            };
            let s = f32::from_bits(w.to_bits() ^ sign);
            real += Vec4::from(q.real) * s;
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

    /// The kernel that runs here (FMA where available) against the portable one, with
    /// the table of hemisphere signs (9 joints) and without (200).
    #[test]
    fn dispatched_kernel_equals_portable_kernel() {
        for joints in [9, 200] {
            dispatched_equals_portable(joints);
        }
    }

    /// Negating a dual quaternion leaves its rigid transform as it was: the
    /// antipodality check must give the same skin, whatever the signs in the palette.
    #[test]
    fn negated_palette_entries_skin_the_same() {
        let mut rng = Rng::new(0x1357_9bdf_2468_ace0);
        for joints in [9, 200] {
            let dq = DqsPalette::new(&rng.palette(joints, false));
            let mut flipped = dq.clone();
            for q in flipped.rigid.iter_mut().step_by(2) {
                (q.real, q.dual) = (-q.real, -q.dual);
            }
            flipped.build_hemisphere();
            assert_eq!(flipped.hemisphere.is_empty(), joints > HEMISPHERE_JOINTS);
            let (pos, nrm, w) = rng.vertices(203, 4, joints);
            let run = |p: &DqsPalette, portable_kernel: bool| {
                let (mut op, mut on) = (vec![Vec3::ZERO; 203], vec![Vec3::ZERO; 203]);
                if portable_kernel {
                    let (b, mut o) = prepare(p.len(), &w, &pos, &nrm, &mut op, &mut on).unwrap();
                    portable(p, &b, &mut o);
                } else {
                    dqs(p, &w, &pos, &nrm, &mut op, &mut on).unwrap();
                }
                (op, on)
            };
            for portable_kernel in [false, true] {
                let (a, an) = run(&dq, portable_kernel);
                let (b, bn) = run(&flipped, portable_kernel);
                close(&a, &b, 1e-5);
                close(&an, &bn, 1e-5);
            }
        }
    }

    fn dispatched_equals_portable(joints: usize) {
        let mut rng = Rng::new(0x0fed_cba9_8765_4321);
        let palette = rng.palette(joints, false);
        let dq = DqsPalette::new(&palette);
        assert!(dq.is_rigid());
        for k in 1..=8 {
            for v in [1usize, 2, 7, 8, 9, 16, 17, 64, 100] {
                let (pos, nrm, w) = rng.vertices(v, k, joints);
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
