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
//! palette). The rotation is found by three damped Newton steps on `trace(Rᵀ A)`
//! ([`rotation_step`]) from the vertex's blended joint rotation, which also decides it where the neighbourhood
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

/// Rotation steps (from the blended rotation, three leave 2e-4 rad of 0.3), and the
/// step below which the one-vertex path stops early (radians).
const ROTATION_STEPS: usize = 3;
const CONVERGED: f32 = 1e-6;

/// The precomputed matrices of a mesh, for [`DirectDeltaMush::apply`].
#[derive(Debug, Clone)]
pub struct DirectDeltaMush {
    vertices: usize,
    /// Each vertex's `INFLUENCES` slots (the joint and its `Ω`, upper triangle
    /// `xx xy xz x yy yz y zz z 1`; an unused slot has weight 0) and `p`, the smoothed
    /// neighbourhood's centre about it, by blocks of sixteen vertices, value-major:
    /// what the sixteen-lane kernel reads in whole vectors, and the one-vertex path
    /// lane by lane.
    blocks: Blocks,
}

/// Vertices a block of [`Blocks`].
const LANES: usize = 16;

/// [`DirectDeltaMush`]'s slots by blocks of [`LANES`] vertices: block `b`, slot `s`,
/// lane `l` at `(b * INFLUENCES + s) * LANES + l` (joints), value `m` of Ω at
/// `((b * INFLUENCES + s) * 10 + m) * LANES + l`, centre coordinate `c` at
/// `(b * 3 + c) * LANES + l`. Lanes past the last vertex are zeros.
#[derive(Debug, Clone, Default)]
struct Blocks {
    joints: Vec<u32>,
    omega: Vec<f32>,
    centre: Vec<f32>,
}

impl Blocks {
    fn new(rep: &[u32], joints: &[u16], omega: &[[f32; 10]], centre: &[Vec3]) -> Blocks {
        let n = rep.len().div_ceil(LANES);
        let mut b = Blocks {
            joints: vec![0; n * INFLUENCES * LANES],
            omega: vec![0.0; n * INFLUENCES * 10 * LANES],
            centre: vec![0.0; n * 3 * LANES],
        };
        for (i, &w) in rep.iter().enumerate() {
            let (block, l, w) = (i / LANES, i % LANES, w as usize);
            for s in 0..INFLUENCES {
                let slot = block * INFLUENCES + s;
                b.joints[slot * LANES + l] = joints[w * INFLUENCES + s] as u32;
                for (m, &v) in omega[w * INFLUENCES + s].iter().enumerate() {
                    b.omega[(slot * 10 + m) * LANES + l] = v;
                }
            }
            for (c, v) in centre[w].to_array().into_iter().enumerate() {
                b.centre[(block * 3 + c) * LANES + l] = v;
            }
        }
        b
    }

    /// Vertex `i`'s joint and `Ω` in slot `s`.
    fn slot(&self, i: usize, s: usize) -> (u32, [f32; 10]) {
        let (slot, l) = ((i / LANES) * INFLUENCES + s, i % LANES);
        let omega = std::array::from_fn(|m| self.omega[(slot * 10 + m) * LANES + l]);
        (self.joints[slot * LANES + l], omega)
    }

    /// Vertex `i`'s centre `p`.
    fn centre(&self, i: usize) -> Vec3 {
        let (b, l) = (i / LANES, i % LANES);
        Vec3::from_array(std::array::from_fn(|c| {
            self.centre[(b * 3 + c) * LANES + l]
        }))
    }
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
            vertices: v,
            blocks: Blocks::new(&surface.rep, &joints, &omega, &centre),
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
        self.check(palette, positions, normals, out_positions, out_normals)?;
        let out = super::Out {
            positions: out_positions,
            normals: out_normals,
        };
        // Pieces of a multiple of sixteen: whole blocks each.
        super::par_pieces(out, 2048, |at, o| {
            let end = at + o.positions.len();
            let rn = if normals.is_empty() {
                &[][..]
            } else {
                &normals[at..end]
            };
            self.run(palette, at, &positions[at..end], rn, o.positions, o.normals);
        });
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
        let v = self.vertices;
        check_len("positions", v, positions.len())?;
        check_len("position output", v, out_positions.len())?;
        if !normals.is_empty() || !out_normals.is_empty() {
            check_len("normals", v, normals.len())?;
            check_len("normal output", v, out_normals.len())?;
        }
        match self.blocks.joints.iter().max() {
            Some(&j) if j as usize >= palette.len() => Err(SkinError::Joint {
                joint: j as usize,
                palette: palette.len(),
            }),
            _ => Ok(()),
        }
    }

    /// Vertices `first..` (as many as `positions`; `first` a multiple of 16), checked
    /// by the callers: sixteen at a time with AVX-512 where the palette is packed,
    /// else one by one.
    fn run(
        &self,
        palette: &CorPalette,
        first: usize,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(entries) = palette.packed().filter(|_| crate::cpu::has_avx512()) {
            debug_assert!(first.is_multiple_of(LANES));
            for (b, at) in (0..positions.len()).step_by(LANES).enumerate() {
                let count = (positions.len() - at).min(LANES);
                let end = at + count;
                let normals_in = if normals.is_empty() {
                    &[][..]
                } else {
                    &normals[at..end]
                };
                let normals_out = if normals.is_empty() {
                    &mut [][..]
                } else {
                    &mut out_normals[at..end]
                };
                // SAFETY: AVX-512 F (checked); the block's slots exist (blocks cover
                // every vertex) and its joints are inside the palette (checked).
                unsafe {
                    self.block_avx512(
                        entries,
                        first / LANES + b,
                        &positions[at..end],
                        normals_in,
                        &mut out_positions[at..end],
                        normals_out,
                    )
                };
            }
            return;
        }
        self.run_scalar(
            palette,
            first,
            positions,
            normals,
            out_positions,
            out_normals,
        )
    }

    /// [`Self::run`] one vertex at a time (glam): the reference of the block kernel.
    fn run_scalar(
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
            let (u, rotation) = self.vertex(palette, positions[i], first + i);
            out_positions[i] = u;
            if with_normals {
                out_normals[i] = rotation * normals[i];
            }
        }
    }

    /// Vertex `i`, at rest `u`, in the pose: its place and rotation.
    #[inline]
    fn vertex(&self, palette: &CorPalette, u: Vec3, i: usize) -> (Vec3, Quat) {
        let matrices = palette.matrices();
        let slots: [(u32, [f32; 10]); INFLUENCES] = std::array::from_fn(|s| self.blocks.slot(i, s));
        // A = Σ [R_j | o_j] Ω_ij, column by column, with each o_j taken from the first
        // joint's, o_j - o_1: the large part of o_j cancels out of A₃ - q pᵀ exactly
        // (Σ_j Ω_ij's moments about i are p and 1), and f32 keeps the small one. And
        // the blended rotation.
        let reference = matrices[slots[0].0 as usize].transform_point3(u);
        let mut cols = [Vec3::ZERO; 4];
        let mut blend = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        let mut first: Option<Quat> = None;
        for (j, o) in &slots {
            let j = *j;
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
        let (q, p) = (cols[3], self.blocks.centre(i));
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

impl DirectDeltaMush {
    /// [`Self::vertex`] for the (up to) sixteen vertices of block `block`, lane by
    /// lane in arrays that the compiler keeps in vector registers: each slot's
    /// palette entries gathered, then the same sums and a fixed three rotation steps.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn block_avx512(
        &self,
        entries: &[super::cor::Entry],
        block: usize,
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) {
        type V = [f32; LANES];
        let count = positions.len();
        let b = &self.blocks;
        let mut u = [[0f32; LANES]; 3];
        for (l, p) in positions.iter().enumerate() {
            u[0][l] = p.x;
            u[1][l] = p.y;
            u[2][l] = p.z;
        }
        // Columns of A (x, y, z, then q), the reference point, the blended rotation.
        let mut a = [[0f32; LANES]; 12];
        let mut reference = [[0f32; LANES]; 3];
        let mut blend = [[0f32; LANES]; 4];
        let mut q0 = [[0f32; LANES]; 4];
        for s in 0..INFLUENCES {
            let slot = block * INFLUENCES + s;
            let mut m = [[0f32; LANES]; 16];
            for l in 0..LANES {
                let j = *b.joints.get_unchecked(slot * LANES + l) as usize;
                let e = &entries.get_unchecked(j).0;
                for (t, row) in m.iter_mut().enumerate() {
                    row[l] = e[t];
                }
            }
            let om = |v: usize| -> &V {
                let at = (slot * 10 + v) * LANES;
                &*(b.omega.as_ptr().add(at) as *const V)
            };
            let (xx, xy, xz, x, yy, yz, y, zz, z, one) = (
                om(0),
                om(1),
                om(2),
                om(3),
                om(4),
                om(5),
                om(6),
                om(7),
                om(8),
                om(9),
            );
            for l in 0..LANES {
                // Columns of M: 0..3, 4..7, 8..11, translation 12..15; quaternion in
                // 3, 7, 11, 15.
                let mut o = [0f32; 3];
                for (c, oc) in o.iter_mut().enumerate() {
                    *oc = m[c][l] * u[0][l]
                        + m[4 + c][l] * u[1][l]
                        + m[8 + c][l] * u[2][l]
                        + m[12 + c][l];
                }
                if s == 0 {
                    for c in 0..3 {
                        reference[c][l] = o[c];
                    }
                }
                for c in 0..3 {
                    o[c] -= reference[c][l];
                }
                // A's columns: R (S column) + o (s component), and q = R s + o w.
                let cols = [
                    (xx[l], xy[l], xz[l], x[l]),
                    (xy[l], yy[l], yz[l], y[l]),
                    (xz[l], yz[l], zz[l], z[l]),
                    (x[l], y[l], z[l], one[l]),
                ];
                for (k, &(s0, s1, s2, t)) in cols.iter().enumerate() {
                    for c in 0..3 {
                        a[3 * k + c][l] +=
                            m[c][l] * s0 + m[4 + c][l] * s1 + m[8 + c][l] * s2 + o[c] * t;
                    }
                }
                let q = [m[3][l], m[7][l], m[11][l], m[15][l]];
                if s == 0 {
                    for c in 0..4 {
                        q0[c][l] = q[c];
                    }
                }
                let dot = q[0] * q0[0][l] + q[1] * q0[1][l] + q[2] * q0[2][l] + q[3] * q0[3][l];
                let signed = if dot < 0.0 { -one[l] } else { one[l] };
                for c in 0..4 {
                    blend[c][l] += q[c] * signed;
                }
            }
        }
        // The covariance A₃ - q pᵀ, and the rotation from the blend.
        let (mut rot, mut cov) = ([[0f32; LANES]; 4], [[0f32; LANES]; 9]);
        for l in 0..LANES {
            let p = [
                *b.centre.get_unchecked(block * 3 * LANES + l),
                *b.centre.get_unchecked((block * 3 + 1) * LANES + l),
                *b.centre.get_unchecked((block * 3 + 2) * LANES + l),
            ];
            for k in 0..3 {
                for c in 0..3 {
                    cov[3 * k + c][l] = a[3 * k + c][l] - a[9 + c][l] * p[k];
                }
            }
            let n2 = blend[0][l] * blend[0][l]
                + blend[1][l] * blend[1][l]
                + blend[2][l] * blend[2][l]
                + blend[3][l] * blend[3][l];
            let inv = if n2 > 1e-12 { 1.0 / n2.sqrt() } else { 0.0 };
            for c in 0..4 {
                rot[c][l] = blend[c][l] * inv;
            }
            if n2 <= 1e-12 {
                rot[3][l] = 1.0;
            }
        }
        for _ in 0..ROTATION_STEPS {
            for l in 0..LANES {
                let q = [rot[0][l], rot[1][l], rot[2][l], rot[3][l]];
                let a = [
                    [cov[0][l], cov[1][l], cov[2][l]],
                    [cov[3][l], cov[4][l], cov[5][l]],
                    [cov[6][l], cov[7][l], cov[8][l]],
                ];
                let (next, _) = rotation_step(q, &a);
                for c in 0..4 {
                    rot[c][l] = next[c];
                }
            }
        }
        for l in 0..count {
            let q = [rot[0][l], rot[1][l], rot[2][l], rot[3][l]];
            let r = quat_columns(q);
            let p = [
                *b.centre.get_unchecked(block * 3 * LANES + l),
                *b.centre.get_unchecked((block * 3 + 1) * LANES + l),
                *b.centre.get_unchecked((block * 3 + 2) * LANES + l),
            ];
            let mut out = [0f32; 3];
            for (c, oc) in out.iter_mut().enumerate() {
                *oc = reference[c][l] + a[9 + c][l]
                    - (r[0][c] * p[0] + r[1][c] * p[1] + r[2][c] * p[2]);
            }
            out_positions[l] = Vec3::from_array(out);
            if let Some(n) = normals.get(l) {
                out_normals[l] = Vec3::new(
                    r[0][0] * n.x + r[1][0] * n.y + r[2][0] * n.z,
                    r[0][1] * n.x + r[1][1] * n.y + r[2][1] * n.z,
                    r[0][2] * n.x + r[1][2] * n.y + r[2][2] * n.z,
                );
            }
        }
    }
}

/// The rotation matrix's columns of the unit quaternion `[x, y, z, w]`.
#[inline(always)]
fn quat_columns([x, y, z, w]: [f32; 4]) -> [[f32; 3]; 3] {
    let (x2, y2, z2) = (x + x, y + y, z + z);
    let (xx, xy, xz) = (x * x2, x * y2, x * z2);
    let (yy, yz, zz) = (y * y2, y * z2, z * z2);
    let (wx, wy, wz) = (w * x2, w * y2, w * z2);
    [
        [1.0 - (yy + zz), xy + wz, xz - wy],
        [xy - wz, 1.0 - (xx + zz), yz + wx],
        [xz + wy, yz - wx, 1.0 - (xx + yy)],
    ]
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
/// one), by Newton steps from `start` (see [`rotation_step`]) until the step vanishes.
pub(crate) fn nearest_rotation(a: Mat3, start: Quat) -> Quat {
    let cols = [
        a.x_axis.to_array(),
        a.y_axis.to_array(),
        a.z_axis.to_array(),
    ];
    let mut q = start.to_array();
    for _ in 0..ROTATION_STEPS {
        let (next, step) = rotation_step(q, &cols);
        q = next;
        if step < CONVERGED * CONVERGED {
            break;
        }
    }
    Quat::from_array(q)
}

/// One step toward the rotation nearest `a` (its columns) from the unit quaternion
/// `q` (`[x, y, z, w]`), and the step's squared length.
///
/// With `r_k` the columns of R and `G = Σ_k a_k r_kᵀ`, turning R by a small ω changes
/// `trace(Rᵀ A)` by `τ·ω - ½ ωᵀ H ω`, `τ = Σ_k r_k × a_k`, `H = trace(G) I - sym(G)`:
/// the Newton step is `ω = H⁻¹ τ` (at the answer, H's eigenvalues are the stretch's
/// sums of pairs; Müller et al.'s `τ / trace(G)`, H's isotropic guess, converges by a
/// factor of about two a step: 0.016 rad left of 0.3 after three steps where these,
/// damped, leave 2e-4). Where H is not positive definite (far from the answer) that
/// guess is taken instead; a direction the neighbourhood cannot decide (a flat or
/// straight one) has no torque and does not move. R turns by `(ω/2, 1)`, renormalised.
#[inline(always)]
fn rotation_step(q: [f32; 4], a: &[[f32; 3]; 3]) -> ([f32; 4], f32) {
    let r = quat_columns(q);
    let (mut t, mut g) = ([0f32; 3], [[0f32; 3]; 3]);
    for k in 0..3 {
        let (rk, ak) = (&r[k], &a[k]);
        t[0] += rk[1] * ak[2] - rk[2] * ak[1];
        t[1] += rk[2] * ak[0] - rk[0] * ak[2];
        t[2] += rk[0] * ak[1] - rk[1] * ak[0];
        for i in 0..3 {
            for j in 0..3 {
                g[i][j] += ak[i] * rk[j];
            }
        }
    }
    let tr = g[0][0] + g[1][1] + g[2][2];
    // Damped (H + ε I): a flat or thin neighbourhood leaves H nearly singular, and its
    // rounding noise must not turn the vertex (undamped, the bent cylinder came out
    // 0.043 radii from delta mush; damped by 5 % of the trace, 0.006).
    let eps = 0.05 * tr.abs() + 1e-30;
    let (h00, h11, h22) = (tr - g[0][0] + eps, tr - g[1][1] + eps, tr - g[2][2] + eps);
    let (h01, h02, h12) = (
        -0.5 * (g[0][1] + g[1][0]),
        -0.5 * (g[0][2] + g[2][0]),
        -0.5 * (g[1][2] + g[2][1]),
    );
    // H's cofactors (it is symmetric) and determinant.
    let (c00, c01, c02) = (
        h11 * h22 - h12 * h12,
        h02 * h12 - h01 * h22,
        h01 * h12 - h02 * h11,
    );
    let (c11, c12, c22) = (
        h00 * h22 - h02 * h02,
        h01 * h02 - h00 * h12,
        h00 * h11 - h01 * h01,
    );
    let det = h00 * c00 + h01 * c01 + h02 * c02;
    let newton = h00 > 0.0 && c22 > 0.0 && det > 0.0;
    let w = if newton {
        let inv = 1.0 / det;
        [
            (c00 * t[0] + c01 * t[1] + c02 * t[2]) * inv,
            (c01 * t[0] + c11 * t[1] + c12 * t[2]) * inv,
            (c02 * t[0] + c12 * t[1] + c22 * t[2]) * inv,
        ]
    } else {
        let inv = 1.0 / (tr.abs() + eps);
        [t[0] * inv, t[1] * inv, t[2] * inv]
    };
    let h = [0.5 * w[0], 0.5 * w[1], 0.5 * w[2]];
    let x = q[0] + h[0] * q[3] + h[1] * q[2] - h[2] * q[1];
    let y = q[1] - h[0] * q[2] + h[1] * q[3] + h[2] * q[0];
    let z = q[2] + h[0] * q[1] - h[1] * q[0] + h[2] * q[3];
    let s = q[3] - h[0] * q[0] - h[1] * q[1] - h[2] * q[2];
    let inv = 1.0 / (x * x + y * y + z * z + s * s).sqrt();
    (
        [x * inv, y * inv, z * inv, s * inv],
        w[0] * w[0] + w[1] * w[1] + w[2] * w[2],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel that runs here (sixteen lanes with AVX-512) against the vertex by
    /// vertex one: random rigid palettes (antipodal quaternions among them), vertex
    /// counts around the blocks of sixteen, with and without normals; a palette of
    /// more than 256 joints takes the other path, with the same numbers.
    #[test]
    fn dispatched_kernel_equals_the_vertex_by_vertex_one() {
        use super::super::testing::{close, Rng};
        let c = crate::builtin::cylinder(21, 24);
        let ddm = DirectDeltaMush::new(&c.mesh, &c.weights, 10).unwrap();
        let mut rng = Rng::new(0xdd_0123_4567);
        for round in 0..6 {
            let mut palette = rng.palette(3, false);
            if round % 2 == 1 {
                palette[1] *= glam::Mat4::from_quat(Quat::from_rotation_y(3.1));
            }
            let cp = CorPalette::new(&palette);
            for v in [1usize, 15, 16, 17, 100, c.mesh.num_vertices()] {
                let (pos, nrm) = (&c.mesh.positions[..v], &c.mesh.normals[..v]);
                let (mut p1, mut n1) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                let (mut p2, mut n2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                ddm.run(&cp, 0, pos, nrm, &mut p1, &mut n1);
                ddm.run_scalar(&cp, 0, pos, nrm, &mut p2, &mut n2);
                close(&p1, &p2, 1e-4);
                close(&n1, &n2, 1e-4);
                let mut p3 = vec![Vec3::ZERO; v];
                ddm.run(&cp, 0, pos, &[], &mut p3, &mut []);
                assert_eq!(p1, p3);
            }
        }
        // Past 256 joints the palette is not packed: one by one, the same result.
        let mut big = vec![glam::Mat4::IDENTITY; 300];
        big[..3].copy_from_slice(&rng.palette(3, false));
        let (v, pos) = (c.mesh.num_vertices(), &c.mesh.positions);
        let (mut p1, mut p2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        ddm.apply(&CorPalette::new(&big), pos, &[], &mut p1, &mut [])
            .unwrap();
        ddm.apply(&CorPalette::new(&big[..3]), pos, &[], &mut p2, &mut [])
            .unwrap();
        close(&p1, &p2, 1e-4);
    }

    #[test]
    fn the_nearest_rotation_of_a_rotated_stretch_is_the_rotation() {
        let mut rng = crate::skin::testing::Rng::new(5);
        let mut r = || rng.next() * 2.0 - 1.0;
        let mut worst = 0f32;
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
            // Started up to 0.3 rad away, as the blended joint rotation is from the fit
            // (three Newton steps are what the kernels take).
            let start =
                Quat::from_axis_angle(Vec3::new(r(), r(), r()).normalize_or(Vec3::Z), 0.3 * r())
                    * truth;
            let got = nearest_rotation(a, start);
            // The angle between them from the difference's vector part (an arccosine
            // of the dot product loses small angles to f32 rounding).
            let diff = got * truth.inverse();
            worst = worst.max(2.0 * diff.xyz().length().min(1.0).asin());
        }
        assert!(worst < 2e-4, "{worst} rad from the rotation");
        // A neighbourhood along a line (rank 1) or in a plane (rank 2): the turn about
        // an undecided axis stays the start's, the decided directions are met.
        for _ in 0..200 {
            let truth =
                Quat::from_axis_angle(Vec3::new(r(), r(), r()).normalize_or(Vec3::X), 3.0 * r());
            let start =
                Quat::from_axis_angle(Vec3::new(r(), r(), r()).normalize_or(Vec3::Z), 0.3 * r())
                    * truth;
            let line = Mat3::from_quat(truth) * Mat3::from_diagonal(Vec3::new(2.0, 0.0, 0.0));
            let got = nearest_rotation(line, start);
            assert!((got.length() - 1.0).abs() < 1e-5);
            let (want, along) = (truth * Vec3::X, got * Vec3::X);
            assert!(along.dot(want) > 1.0 - 1e-5, "{along} vs {want}");
            // About the line itself it did not turn (the start's twist is kept): the
            // turn from the start is about an axis across the line.
            let moved = (got * start.inverse()).xyz();
            assert!(
                moved.dot(want).abs() < 1e-3 * (1.0 + moved.length()),
                "{moved}"
            );
            let plane = Mat3::from_quat(truth) * Mat3::from_diagonal(Vec3::new(2.0, 1.0, 0.0));
            let got = nearest_rotation(plane, start);
            let diff = got * truth.inverse();
            assert!(
                2.0 * diff.xyz().length().min(1.0).asin() < 2e-3,
                "{got:?} vs {truth:?}"
            );
        }
    }
}
