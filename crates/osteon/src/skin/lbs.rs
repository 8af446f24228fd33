//! Linear blend skinning: `v' = Σ_i w_i M_i v`.
//!
//! Normals go through the cofactor matrix of the blended 3x3 part `A` (the inverse
//! transpose up to the positive factor det A, so no inverse is needed and the normal is
//! right under any invertible blend): with `A = [a b c]` by columns,
//! `cof(A) n = (b × c) n_x + (c × a) n_y + (a × b) n_z`, then renormalised. For a
//! palette of rigid transforms [`NormalMode::Rigid`] applies `A` itself, which is
//! cheaper and differs only where blended rotations disagree.

use super::{check_inputs, SkinError, SkinWeights};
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
    check_inputs(
        palette.len(),
        weights,
        positions.len(),
        normals.len(),
        out_positions.len(),
        out_normals.len(),
    )?;
    run_any(
        palette,
        weights.k(),
        weights.joints(),
        weights.weights(),
        positions,
        normals,
        out_positions,
        out_normals,
        mode,
    );
    Ok(())
}

/// The blended affine matrix of one vertex, by columns.
///
/// The joint indices must be below `palette.len()`: [`check_inputs`] verifies it once
/// (against the weights' largest joint) before any kernel runs, which is what lets the
/// loop read the palette without a bounds check per influence.
#[inline(always)]
pub(crate) fn blend<const K: usize>(palette: &[Mat4], joints: &[u16], w: &[f32]) -> [Vec4; 4] {
    let mut c = [Vec4::ZERO; 4];
    for i in 0..K.min(joints.len()).min(w.len()) {
        let j = joints[i] as usize;
        debug_assert!(j < palette.len());
        // SAFETY: every joint index is below palette.len(), checked by check_inputs.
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

/// Runs the FMA kernel where the processor has it, else the portable one, which
/// dispatches on the influence count so that the inner loop has a constant length.
#[allow(clippy::too_many_arguments)]
fn run_any(
    palette: &[Mat4],
    k: usize,
    joints: &[u16],
    w: &[f32],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) {
    #[cfg(target_arch = "x86_64")]
    if super::simd::available() {
        // SAFETY: the processor has FMA and AVX2, and the callers checked the sizes and
        // joint indices (check_inputs) as lbs_fma requires.
        unsafe {
            super::simd::lbs_fma(
                palette,
                k,
                joints,
                w,
                positions,
                normals,
                out_positions,
                out_normals,
                mode,
            )
        };
        return;
    }
    portable(
        palette,
        k,
        joints,
        w,
        positions,
        normals,
        out_positions,
        out_normals,
        mode,
    )
}

/// The kernel in portable SIMD (glam, SSE2 on x86-64).
#[allow(clippy::too_many_arguments)]
pub(crate) fn portable(
    palette: &[Mat4],
    k: usize,
    joints: &[u16],
    w: &[f32],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) {
    match k {
        1 => run::<1>(
            palette,
            k,
            joints,
            w,
            positions,
            normals,
            out_positions,
            out_normals,
            mode,
        ),
        2 => run::<2>(
            palette,
            k,
            joints,
            w,
            positions,
            normals,
            out_positions,
            out_normals,
            mode,
        ),
        3 => run::<3>(
            palette,
            k,
            joints,
            w,
            positions,
            normals,
            out_positions,
            out_normals,
            mode,
        ),
        4 => run::<4>(
            palette,
            k,
            joints,
            w,
            positions,
            normals,
            out_positions,
            out_normals,
            mode,
        ),
        _ => run::<8>(
            palette,
            k,
            joints,
            w,
            positions,
            normals,
            out_positions,
            out_normals,
            mode,
        ),
    }
}

#[allow(clippy::too_many_arguments)]
fn run<const K: usize>(
    palette: &[Mat4],
    k: usize,
    joints: &[u16],
    w: &[f32],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) {
    // With K = 8 the stored count may be 5 to 8: the slices carry the real k.
    let with_normals = !normals.is_empty();
    let rows = joints.chunks_exact(k).zip(w.chunks_exact(k));
    for (v, (js, ws)) in rows.enumerate().take(positions.len()) {
        let c = blend::<K>(palette, js, ws);
        let p = positions[v];
        out_positions[v] = (c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3]).truncate();
        if with_normals {
            let n = normals[v];
            out_normals[v] = match mode {
                NormalMode::Cofactor => cofactor_normal(&c, n),
                NormalMode::Rigid => Vec3::from(
                    Vec3A::from_vec4(c[0] * n.x + c[1] * n.y + c[2] * n.z).normalize_or_zero(),
                ),
            };
        }
    }
}

/// [`lbs`] with the vertices split over threads (rayon) in chunks of 16k vertices.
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
    use rayon::prelude::*;
    check_inputs(
        palette.len(),
        weights,
        positions.len(),
        normals.len(),
        out_positions.len(),
        out_normals.len(),
    )?;
    const CHUNK: usize = 16 * 1024;
    let (k, joints, w) = (weights.k(), weights.joints(), weights.weights());
    let part = |c: usize, n: usize| (c * CHUNK, c * CHUNK + n);
    if normals.is_empty() {
        out_positions
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, op)| {
                let (a, b) = part(c, op.len());
                run_any(
                    palette,
                    k,
                    &joints[a * k..b * k],
                    &w[a * k..b * k],
                    &positions[a..b],
                    &[],
                    op,
                    &mut [],
                    mode,
                );
            });
    } else {
        out_positions
            .par_chunks_mut(CHUNK)
            .zip(out_normals.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (op, on))| {
                let (a, b) = part(c, op.len());
                run_any(
                    palette,
                    k,
                    &joints[a * k..b * k],
                    &w[a * k..b * k],
                    &positions[a..b],
                    &normals[a..b],
                    op,
                    on,
                    mode,
                );
            });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    /// The kernel that runs here (FMA where available) against the portable one, on
    /// random rigid and scaled palettes, 1 to 8 influences, vertex counts around the
    /// last-vertex special case.
    #[test]
    fn dispatched_kernel_equals_portable_kernel() {
        let mut x: u64 = 0x1234_5678_9abc_def1;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 24) as f32
        };
        let palette: Vec<Mat4> = (0..9)
            .map(|_| {
                Mat4::from_scale_rotation_translation(
                    Vec3::new(0.5 + rnd(), 0.5 + rnd(), 0.5 + rnd()),
                    Quat::from_rotation_y(rnd() * 6.0) * Quat::from_rotation_x(rnd() * 6.0),
                    Vec3::new(rnd(), rnd(), rnd()) * 4.0,
                )
            })
            .collect();
        for k in 1..=8 {
            for v in [1usize, 2, 7, 64] {
                let pos: Vec<Vec3> = (0..v)
                    .map(|_| Vec3::new(rnd(), rnd(), rnd()) * 2.0 - 1.0)
                    .collect();
                let nrm: Vec<Vec3> = (0..v)
                    .map(|_| (Vec3::new(rnd(), rnd(), rnd()) - 0.5).normalize())
                    .collect();
                let w = SkinWeights::from_influences(
                    k,
                    9,
                    (0..v).map(|_| {
                        (0..k)
                            .map(|_| ((rnd() * 9.0) as u32 % 9, rnd() + 0.05))
                            .collect()
                    }),
                )
                .unwrap();
                for mode in [NormalMode::Cofactor, NormalMode::Rigid] {
                    let (mut p1, mut n1) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                    let (mut p2, mut n2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                    lbs(&palette, &w, &pos, &nrm, &mut p1, &mut n1, mode).unwrap();
                    portable(
                        &palette,
                        w.k(),
                        w.joints(),
                        w.weights(),
                        &pos,
                        &nrm,
                        &mut p2,
                        &mut n2,
                        mode,
                    );
                    for i in 0..v {
                        assert!(
                            p1[i].abs_diff_eq(p2[i], 1e-5),
                            "k {k} v {v} {i}: {} vs {}",
                            p1[i],
                            p2[i]
                        );
                        assert!(
                            n1[i].abs_diff_eq(n2[i], 1e-5),
                            "k {k} v {v} {i}: {} vs {}",
                            n1[i],
                            n2[i]
                        );
                    }
                    // Positions only.
                    lbs(&palette, &w, &pos, &[], &mut p1, &mut [], mode).unwrap();
                    assert!(p1.iter().zip(&p2).all(|(a, b)| a.abs_diff_eq(*b, 1e-5)));
                }
            }
        }
    }
}
