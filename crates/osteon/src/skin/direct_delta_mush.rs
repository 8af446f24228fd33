//! Direct Delta Mush (Le and Lewis 2019, its first variant): delta mush's smoothing
//! folded into per-vertex matrices computed once, so that a pose needs no smoothing.
//!
//! Once, at rest: for each vertex i and joint j, the 4 × 4 moment of the rest mesh
//! about i, weighted by the joint's skin weights and smoothed as delta mush smooths
//! (`ψ`: the same rounds of halfway-to-the-neighbours' mean, over the welded surface),
//!
//! ```text
//! Ω_ij = Σ_k ψ_ik w_kj [u_k − u_i; 1] [u_k − u_i; 1]ᵀ,
//! ```
//!
//! kept for the K joints of largest smoothed weight `Ω_ij[3][3]` (those scaled to sum 1).
//! Each pose, with `[R_j | o_j] = M_j` moved to the vertex (`o_j = M_j u_i`):
//!
//! ```text
//! A = Σ_j [R_j | o_j] Ω_ij   (3 × 4),   q = A e₄,   p = Σ_j Ω_ij[0..3][3],
//! R = the rotation nearest A₃ − q pᵀ,   u'_i = q − R p,   n'_i = R n_i,
//! ```
//!
//! the rigid motion that best carries the smoothed, weighted neighbourhood of i where
//! the joints take it (a weighted Procrustes fit; `Σ_j M_j Ω_ij` is linear in the
//! palette). The rotation is found by Müller et al.'s iteration (2016) from the
//! vertex's blended joint rotation, which also decides it where the neighbourhood
//! cannot (a 180° twist flattens it to a line): so a vertex never flips. Moments are
//! taken about the vertex itself, so that f32 holds them on a mesh far from the
//! origin. Scale in the palette is not what this method models (Enhanced DDM does).

use super::delta_mush::Welded;
use super::dqs::hemisphere_dot;
use super::{check_len, CorPalette, SkinError, SkinWeights};
use crate::mesh::Mesh;
use glam::{DVec3, Mat3, Quat, Vec3};

/// Joints a vertex keeps (its smoothed weights spread over more than its own).
pub const INFLUENCES: usize = 4;

/// Rotation iterations at most (from the blended rotation, two or three suffice), and
/// the step below which it has converged (radians).
const ROTATION_STEPS: usize = 3;
const CONVERGED: f32 = 1e-6;

/// The precomputed matrices of a mesh, for [`DirectDeltaMush::apply`].
#[derive(Debug, Clone)]
pub struct DirectDeltaMush {
    /// Each vertex's welded number.
    rep: Vec<u32>,
    /// Per welded vertex, `INFLUENCES` slots: the joint and its `Ω` (upper triangle,
    /// `xx xy xz x yy yz y zz z 1`); an unused slot has weight 0.
    joints: Vec<u16>,
    omega: Vec<[f32; 10]>,
    /// Per welded vertex, `p`: the smoothed neighbourhood's centre about it.
    centre: Vec<Vec3>,
}

impl DirectDeltaMush {
    /// The matrices of `rest` bound by `weights`, smoothed `iterations` rounds
    /// ([`super::delta_mush::ITERATIONS`] is delta mush's default).
    pub fn new(
        rest: &Mesh,
        weights: &SkinWeights,
        iterations: usize,
    ) -> Result<DirectDeltaMush, SkinError> {
        let v = rest.num_vertices();
        check_len("weights", v, weights.num_vertices())?;
        let surface = Welded::new(rest);
        let n = surface.welded;
        // Each welded vertex's position and weights (those of its first vertex).
        let mut first = vec![usize::MAX; n];
        for (i, &r) in surface.rep.iter().enumerate() {
            if first[r as usize] == usize::MAX {
                first[r as usize] = i;
            }
        }
        let position = |w: usize| rest.positions[first[w]].as_dvec3();
        let joints_used = weights.max_joint().map_or(0, |j| j + 1);
        let k = weights.k();
        // Per welded vertex, the best slots so far: (smoothed weight, joint, moments).
        let mut best: Vec<Vec<(f64, u16, [f64; 10])>> = vec![Vec::new(); n];
        let (mut a, mut b): (Vec<[f64; 10]>, Vec<[f64; 10]>) = (Vec::new(), Vec::new());
        for j in 0..joints_used {
            a.clear();
            a.resize(n, [0.0; 10]);
            let mut any = false;
            for w in 0..n {
                let i = first[w];
                let (js, ws) = (
                    &weights.joints()[i * k..(i + 1) * k],
                    &weights.weights()[i * k..(i + 1) * k],
                );
                let wt: f64 = js
                    .iter()
                    .zip(ws)
                    .filter(|(&jj, _)| jj as usize == j)
                    .map(|(_, &x)| x as f64)
                    .sum();
                if wt > 0.0 {
                    a[w] = moments(position(w), wt);
                    any = true;
                }
            }
            if !any {
                continue;
            }
            surface.smooth(&mut a, &mut b, iterations);
            for (w, m) in a.iter().enumerate() {
                if m[9] > 1e-9 {
                    let slots = &mut best[w];
                    slots.push((m[9], j as u16, about(m, position(w))));
                    if slots.len() > INFLUENCES {
                        let least = (0..slots.len())
                            .min_by(|&x, &y| slots[x].0.total_cmp(&slots[y].0))
                            .unwrap_or(0);
                        slots.swap_remove(least);
                    }
                }
            }
        }
        let mut joints = vec![0u16; n * INFLUENCES];
        let mut omega = vec![[0f32; 10]; n * INFLUENCES];
        let mut centre = vec![Vec3::ZERO; n];
        for (w, slots) in best.iter_mut().enumerate() {
            // Heaviest first: the blended rotation's hemisphere follows the first.
            slots.sort_by(|x, y| y.0.total_cmp(&x.0));
            let total: f64 = slots.iter().map(|s| s.0).sum();
            let mut c = DVec3::ZERO;
            for (s, (_, j, m)) in slots.iter().enumerate() {
                joints[w * INFLUENCES + s] = *j;
                omega[w * INFLUENCES + s] = m.map(|x| (x / total) as f32);
                c += DVec3::new(m[3], m[6], m[8]) / total;
            }
            centre[w] = c.as_vec3();
        }
        Ok(DirectDeltaMush {
            rep: surface.rep,
            joints,
            omega,
            centre,
        })
    }

    /// Skins `positions` (the rest mesh's) and `normals` (one per vertex, or both
    /// normal slices empty) by `palette` (its matrices and their rotations, as for
    /// CoR) into the outputs.
    pub fn apply(
        &self,
        palette: &CorPalette,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> Result<(), SkinError> {
        self.check(palette, positions, normals, out_positions, out_normals)?;
        self.run(palette, 0, positions, normals, out_positions, out_normals);
        Ok(())
    }

    /// [`Self::apply`] with the vertices split over threads (rayon) in chunks.
    #[cfg(feature = "parallel")]
    pub fn apply_parallel(
        &self,
        palette: &CorPalette,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> Result<(), SkinError> {
        use rayon::prelude::*;
        const CHUNK: usize = 2048;
        self.check(palette, positions, normals, out_positions, out_normals)?;
        if normals.is_empty() {
            out_positions
                .par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(c, p)| {
                    let at = c * CHUNK;
                    self.run(palette, at, &positions[at..at + p.len()], &[], p, &mut []);
                });
        } else {
            out_positions
                .par_chunks_mut(CHUNK)
                .zip(out_normals.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, (p, n))| {
                    let at = c * CHUNK;
                    let (rp, rn) = (&positions[at..at + p.len()], &normals[at..at + p.len()]);
                    self.run(palette, at, rp, rn, p, n);
                });
        }
        Ok(())
    }

    /// The sizes, and every joint kept inside the palette.
    fn check(
        &self,
        palette: &CorPalette,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &[Vec3],
        out_normals: &[Vec3],
    ) -> Result<(), SkinError> {
        let v = self.rep.len();
        check_len("positions", v, positions.len())?;
        check_len("position output", v, out_positions.len())?;
        if !normals.is_empty() || !out_normals.is_empty() {
            check_len("normals", v, normals.len())?;
            check_len("normal output", v, out_normals.len())?;
        }
        match self.joints.iter().max() {
            Some(&j) if j as usize >= palette.len() => Err(SkinError::Joint {
                joint: j as usize,
                palette: palette.len(),
            }),
            _ => Ok(()),
        }
    }

    /// Vertices `first..` (as many as `positions`), checked by the callers.
    fn run(
        &self,
        palette: &CorPalette,
        first: usize,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) {
        let with_normals = !normals.is_empty();
        for i in 0..positions.len() {
            let w = self.rep[first + i] as usize;
            let (u, rotation) = self.vertex(palette, positions[i], w);
            out_positions[i] = u;
            if with_normals {
                out_normals[i] = rotation * normals[i];
            }
        }
    }

    /// Vertex at rest `u` (welded number `w`) in the pose: its place and rotation.
    #[inline]
    fn vertex(&self, palette: &CorPalette, u: Vec3, w: usize) -> (Vec3, Quat) {
        let matrices = palette.matrices();
        let slots = w * INFLUENCES..(w + 1) * INFLUENCES;
        let (joints, omega) = (&self.joints[slots.clone()], &self.omega[slots]);
        // A = Σ [R_j | o_j] Ω_ij, column by column, with each o_j taken from the first
        // joint's, o_j - o_1: the large part of o_j cancels out of A₃ - q pᵀ exactly
        // (Σ_j Ω_ij's moments about i are p and 1), and f32 keeps the small one. And
        // the blended rotation.
        let reference = matrices[joints[0] as usize].transform_point3(u);
        let mut cols = [Vec3::ZERO; 4];
        let mut blend = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        let mut first: Option<Quat> = None;
        for (&j, o) in joints.iter().zip(omega) {
            if o[9] == 0.0 {
                break;
            }
            let m = &matrices[j as usize];
            let r = Mat3::from_mat4(*m);
            let origin = m.transform_point3(u) - reference;
            let [xx, xy, xz, x, yy, yz, y, zz, z, one] = *o;
            cols[0] += r * Vec3::new(xx, xy, xz) + origin * x;
            cols[1] += r * Vec3::new(xy, yy, yz) + origin * y;
            cols[2] += r * Vec3::new(xz, yz, zz) + origin * z;
            cols[3] += r * Vec3::new(x, y, z) + origin * one;
            let q = palette.rotation(j as usize);
            let q0 = *first.get_or_insert(q);
            blend += q * if hemisphere_dot(q, q0) < 0.0 {
                -one
            } else {
                one
            };
        }
        let (q, p) = (cols[3], self.centre[w]);
        let cov = Mat3::from_cols(cols[0] - q * p.x, cols[1] - q * p.y, cols[2] - q * p.z);
        let start = if blend.length_squared() > 1e-12 {
            blend.normalize()
        } else {
            Quat::IDENTITY
        };
        let rotation = nearest_rotation(cov, start);
        (reference + (q - rotation * p), rotation)
    }
}

/// `w [d; 1] [d; 1]ᵀ`'s upper triangle for the point `d` (absolute, at first).
fn moments(d: DVec3, w: f64) -> [f64; 10] {
    [
        w * d.x * d.x,
        w * d.x * d.y,
        w * d.x * d.z,
        w * d.x,
        w * d.y * d.y,
        w * d.y * d.z,
        w * d.y,
        w * d.z * d.z,
        w * d.z,
        w,
    ]
}

/// Absolute moments `m` taken about the point `c` instead of the origin (in f64,
/// where the cancellation costs nothing).
fn about(m: &[f64; 10], c: DVec3) -> [f64; 10] {
    let [xx, xy, xz, x, yy, yz, y, zz, z, w] = *m;
    [
        xx - 2.0 * c.x * x + w * c.x * c.x,
        xy - c.x * y - c.y * x + w * c.x * c.y,
        xz - c.x * z - c.z * x + w * c.x * c.z,
        x - w * c.x,
        yy - 2.0 * c.y * y + w * c.y * c.y,
        yz - c.y * z - c.z * y + w * c.y * c.z,
        y - w * c.y,
        zz - 2.0 * c.z * z + w * c.z * c.z,
        z - w * c.z,
        w,
    ]
}

/// The rotation R maximising `trace(Rᵀ A)` (the polar factor of `A` where it has
/// one), by Müller, Bender, Chentanez and Macklin's iteration (2016) from `start`:
/// `ω = Σ_c r_c × a_c / |Σ_c r_c · a_c|`, `R ← exp(ω) R` (to first order in ω, the
/// quaternion renormalised), until ω vanishes.
pub(crate) fn nearest_rotation(a: Mat3, start: Quat) -> Quat {
    let mut q = start;
    for _ in 0..ROTATION_STEPS {
        let r = Mat3::from_quat(q);
        let torque = r.x_axis.cross(a.x_axis) + r.y_axis.cross(a.y_axis) + r.z_axis.cross(a.z_axis);
        let along = r.x_axis.dot(a.x_axis) + r.y_axis.dot(a.y_axis) + r.z_axis.dot(a.z_axis);
        let omega = torque / (along.abs() + 1e-12 * (1.0 + a.x_axis.length_squared()));
        let step = (omega * 0.5).extend(1.0);
        q = (Quat::from_vec4(step) * q).normalize();
        if omega.length_squared() < CONVERGED * CONVERGED {
            break;
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_rotation_of_a_rotated_stretch_is_the_rotation() {
        let mut s = 5u32;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        for _ in 0..500 {
            let axis = Vec3::new(r(), r(), r()).normalize_or(Vec3::X);
            let truth = Quat::from_axis_angle(axis, 3.0 * r());
            // A symmetric positive definite stretch, well conditioned.
            let (sx, sy, sz) = (1.0 + r().abs(), 1.0 + r().abs(), 1.0 + r().abs());
            let turn = Mat3::from_quat(Quat::from_axis_angle(
                Vec3::new(r(), r(), r()).normalize_or(Vec3::Y),
                r(),
            ));
            let stretch = turn * Mat3::from_diagonal(Vec3::new(sx, sy, sz)) * turn.transpose();
            let a = Mat3::from_quat(truth) * stretch;
            // Started a quarter turn away.
            let start =
                Quat::from_axis_angle(Vec3::new(r(), r(), r()).normalize_or(Vec3::Z), 1.5 * r())
                    * truth;
            let got = nearest_rotation(a, start);
            assert!(got.dot(truth).abs() > 1.0 - 1e-5, "{got:?} vs {truth:?}");
        }
    }
}
