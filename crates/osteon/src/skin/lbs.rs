//! Linear blend skinning: `v' = Σ_i w_i M_i v`.
//!
//! Normals go through the cofactor matrix of the blended 3x3 part `A` (the inverse
//! transpose up to the positive factor det A, so no inverse is needed and the normal is
//! right under any invertible blend): with `A = [a b c]` by columns,
//! `cof(A) n = (b × c) n_x + (c × a) n_y + (a × b) n_z`, then renormalised. For a
//! palette of rigid transforms [`NormalMode::Rigid`] applies `A` itself, which is
//! cheaper and differs only where blended rotations disagree.

use super::{prepare, Batch, Out, SkinError, SkinWeights};
use glam::{Mat4, Vec3, Vec3A, Vec4};

/// How normals are transformed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NormalMode {
    /// By the cofactor (inverse transpose) of the blended matrix: correct for scaled
    /// and sheared palettes.
    #[default]
    Cofactor,
    /// By the blended matrix itself: for rigid palettes.
    Rigid,
}

/// Skins `positions` (and `normals`, when both normal slices are non-empty) by the
/// palette into the output slices.
pub fn lbs(
    palette: &[Mat4],
    weights: &SkinWeights,
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) -> Result<(), SkinError> {
    let (batch, mut out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    run(palette, &batch, &mut out, mode);
    Ok(())
}

/// [`lbs`] with the vertices split over threads (rayon) in chunks of 4k vertices.
/// Called from outside rayon's pool, the caller sleeps while the pool works: an engine
/// whose frame thread is in the pool (`ThreadPoolBuilder::use_current_thread`) saves
/// a wake-up a call, which at 100 k vertices on two cores was worth 10-30 %.
#[cfg(feature = "parallel")]
pub fn lbs_parallel(
    palette: &[Mat4],
    weights: &SkinWeights,
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) -> Result<(), SkinError> {
    let (batch, out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    super::par_for_each(batch, out, |b, o| run(palette, b, o, mode));
    Ok(())
}

/// Skins direction vectors that live in the surface, such as tangents: each goes
/// through the blended 3x3 matrix itself (tangents follow the surface as it stretches,
/// unlike normals) and is renormalised. For glTF tangents `(x, y, z, w)` pass the
/// `xyz` parts; the handedness `w` does not change.
pub fn lbs_directions(
    palette: &[Mat4],
    weights: &SkinWeights,
    directions: &[Vec3],
    out: &mut [Vec3],
) -> Result<(), SkinError> {
    let (batch, _) = prepare(palette.len(), weights, directions, &[], out, &mut [])?;
    let rows = batch
        .joints
        .chunks_exact(batch.k)
        .zip(batch.weights.chunks_exact(batch.k));
    for ((js, ws), (d, o)) in rows.zip(directions.iter().zip(out.iter_mut())) {
        let c = blend::<8>(palette, js, ws);
        *o = Vec3::from(Vec3A::from_vec4(c[0] * d.x + c[1] * d.y + c[2] * d.z).normalize_or_zero());
    }
    Ok(())
}

/// The blended affine matrix of one vertex, by columns.
///
/// The joint indices must be below `palette.len()`: [`prepare`] verifies it once
/// (against the weights' largest joint) before any kernel runs, which is what lets the
/// loop read the palette without a bounds check per influence.
#[inline(always)]
pub(crate) fn blend<const K: usize>(palette: &[Mat4], joints: &[u16], w: &[f32]) -> [Vec4; 4] {
    let mut c = [Vec4::ZERO; 4];
    for i in 0..K.min(joints.len()).min(w.len()) {
        let j = joints[i] as usize;
        debug_assert!(j < palette.len());
        // SAFETY: every joint index is below palette.len(), checked by prepare.
        let m = unsafe { palette.get_unchecked(j) };
        let wi = w[i];
        c[0] += m.x_axis * wi;
        c[1] += m.y_axis * wi;
        c[2] += m.z_axis * wi;
        c[3] += m.w_axis * wi;
    }
    c
}

/// `cof(A) n` for the blended columns, renormalised, in SIMD lanes.
#[inline(always)]
pub(crate) fn cofactor_normal(c: &[Vec4; 4], n: Vec3) -> Vec3 {
    let (a, b, d) = (
        Vec3A::from_vec4(c[0]),
        Vec3A::from_vec4(c[1]),
        Vec3A::from_vec4(c[2]),
    );
    let r = b.cross(d) * n.x + d.cross(a) * n.y + a.cross(b) * n.z;
    Vec3::from(r.normalize_or_zero())
}

/// Runs the AVX-512 or the FMA kernel where the processor has it, else the portable
/// one.
fn run(palette: &[Mat4], batch: &Batch<'_>, out: &mut Out<'_>, mode: NormalMode) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx512() {
        // SAFETY: the processor has AVX-512 F, AVX2 and FMA; the batch was checked.
        unsafe { super::simd512::lbs_avx512(palette, batch, out, mode) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the processor has FMA and AVX2, and the batch was checked (prepare).
        unsafe { super::simd::lbs_fma(palette, batch, out, mode) };
        return;
    }
    portable(palette, batch, out, mode)
}

/// The kernel in portable SIMD (glam, SSE2 on x86-64); dispatches on the influence
/// count so that the inner loop has a constant length.
pub(crate) fn portable(palette: &[Mat4], batch: &Batch<'_>, out: &mut Out<'_>, mode: NormalMode) {
    match batch.k {
        1 => portable_k::<1>(palette, batch, out, mode),
        2 => portable_k::<2>(palette, batch, out, mode),
        3 => portable_k::<3>(palette, batch, out, mode),
        4 => portable_k::<4>(palette, batch, out, mode),
        _ => portable_k::<8>(palette, batch, out, mode),
    }
}

fn portable_k<const K: usize>(
    palette: &[Mat4],
    b: &Batch<'_>,
    out: &mut Out<'_>,
    mode: NormalMode,
) {
    // With K = 8 the stored count may be 5 to 8: the rows carry the real k.
    let with_normals = !b.normals.is_empty();
    let rows = b.joints.chunks_exact(b.k).zip(b.weights.chunks_exact(b.k));
    for (v, (js, ws)) in rows.enumerate().take(b.positions.len()) {
        let c = blend::<K>(palette, js, ws);
        let p = b.positions[v];
        out.positions[v] = (c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3]).truncate();
        if with_normals {
            let n = b.normals[v];
            out.normals[v] = match mode {
                NormalMode::Cofactor => cofactor_normal(&c, n),
                NormalMode::Rigid => Vec3::from(
                    Vec3A::from_vec4(c[0] * n.x + c[1] * n.y + c[2] * n.z).normalize_or_zero(),
                ),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{close, Rng};
    use super::*;

    /// The kernel that runs here (FMA where available) against the portable one, on
    /// random rigid and scaled palettes, 1 to 8 influences, vertex counts around the
    /// last-vertex special case.
    #[test]
    fn dispatched_kernel_equals_portable_kernel() {
        let mut rng = Rng::new(0x1234_5678_9abc_def1);
        let palette = rng.palette(9, true);
        for k in 1..=8 {
            for v in [1usize, 2, 7, 8, 9, 15, 16, 17, 31, 32, 33, 48, 64, 100] {
                let (pos, nrm, w) = rng.vertices(v, k, 9);
                for mode in [NormalMode::Cofactor, NormalMode::Rigid] {
                    let (mut p1, mut n1) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                    let (mut p2, mut n2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                    lbs(&palette, &w, &pos, &nrm, &mut p1, &mut n1, mode).unwrap();
                    let (b, mut o) =
                        prepare(palette.len(), &w, &pos, &nrm, &mut p2, &mut n2).unwrap();
                    portable(&palette, &b, &mut o, mode);
                    close(&p1, &p2, 1e-5);
                    close(&n1, &n2, 1e-5);
                    // Where the AVX-512 kernel runs, the AVX2 one it hands its last
                    // vertices to is checked whole as well.
                    #[cfg(target_arch = "x86_64")]
                    if crate::cpu::has_avx2() {
                        let (mut p3, mut n3) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                        let (b, mut o) =
                            prepare(palette.len(), &w, &pos, &nrm, &mut p3, &mut n3).unwrap();
                        // SAFETY: the processor has AVX2 and FMA; the batch was checked.
                        unsafe { super::super::simd::lbs_fma(&palette, &b, &mut o, mode) };
                        close(&p3, &p2, 1e-5);
                        close(&n3, &n2, 1e-5);
                    }
                    // Positions only.
                    p1.fill(Vec3::ZERO);
                    lbs(&palette, &w, &pos, &[], &mut p1, &mut [], mode).unwrap();
                    close(&p1, &p2, 1e-5);
                }
            }
        }
    }
}
