//! Skinning with optimized centres of rotation (Le and Hodgins 2016, "Real-time
//! skeletal skinning with optimized centers of rotation").
//!
//! Each vertex i gets, once, a centre of rotation: the average of the mesh surface
//! weighted by how alike its skin weights are to vertex i's,
//!
//! ```text
//! p*_i = ∫ s(w_i, w(x)) x dA / ∫ s(w_i, w(x)) dA,
//! s(w_p, w_v) = Σ_{j≠k} w_pj w_pk w_vj w_vk exp(-(w_pj w_vk - w_pk w_vj)² / σ²),
//! ```
//!
//! integrated over the triangles (each split into sub-triangles no longer than the
//! option says, each sample its centroid, its area and its barycentric weights).
//! Only pairs of joints that both influence vertex i count, so the integral is a sum
//! over the vertex's pairs of sums over the samples that carry the same pair: the
//! samples are bucketed by pair once, merged where their weights agree to 1/256 (their
//! area-weighted means kept), and vertices whose weights agree to 1/1024 share their
//! sums. A vertex whose weights hold one joint has no pair, and needs no centre (its
//! transform is rigid): it keeps its own position.
//!
//! At run time the rotation is the blended quaternion `q = normalize(Σ ±w_j q_j)`
//! (signs toward the first joint's hemisphere, as DQS), the translation what LBS does
//! to the centre: `v' = R_q (v - p*) + (Σ w_j M_j) p*`, the normal `R_q n` (a
//! rotation: unit normals stay unit, without renormalising). On a
//! twisted joint the rotation keeps the section's area (no candy wrapper); on a bent
//! one the volume, with less of DQS's bulge (on a wide linear blend band not none: the
//! centres of like weights lie at each ring, and LBS carries them along the chord).

use super::dqs::hemisphere_dot;
use super::{check_len, prepare, Batch, DqsPalette, Out, SkinError, SkinWeights};
use crate::mesh::Mesh;
use glam::{DVec3, Mat4, Quat, Vec3, Vec4};
use std::collections::HashMap;

/// How the centres are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorOptions {
    /// The similarity's width σ (the paper's 0.1).
    pub sigma: f32,
    /// Triangles are split until no sub-triangle edge is longer than this, in the
    /// mesh's units; `None`: the mesh's median edge length (so that long triangles of
    /// an uneven mesh are sampled as finely as the rest).
    pub max_edge: Option<f32>,
}

impl Default for CorOptions {
    fn default() -> Self {
        CorOptions {
            sigma: 0.1,
            max_edge: None,
        }
    }
}

/// One surface sample (a sub-triangle): its area, centroid and the weights of one
/// pair of joints there.
#[derive(Clone, Copy)]
struct Sample {
    wj: f64,
    wk: f64,
    area: f64,
    centroid: DVec3,
}

/// The centre of rotation of every vertex of `mesh` (skinned by `weights`).
pub fn centers_of_rotation(
    mesh: &Mesh,
    weights: &SkinWeights,
    options: &CorOptions,
) -> Result<Vec<Vec3>, SkinError> {
    let n = mesh.num_vertices();
    check_len("weights", n, weights.num_vertices())?;
    let k = weights.k();
    let (js, ws) = (weights.joints(), weights.weights());
    let row = |v: usize| (&js[v * k..(v + 1) * k], &ws[v * k..(v + 1) * k]);
    let max_edge = options
        .max_edge
        .unwrap_or_else(|| median_edge(mesh))
        .max(1e-12);
    // Samples bucketed by pair of joints (j < k), and within a pair merged by their
    // weights rounded to 1/256 (areas summed, centroid and weights area-averaged, so
    // that only the spread within a cell is lost, 1/256 against σ = 0.1): a pair holds
    // a few hundred cells where it has thousands of triangles.
    let mut buckets: HashMap<(u16, u16), HashMap<(u16, u16), Cell>> = HashMap::new();
    let mut here: Vec<(u16, f32)> = Vec::with_capacity(3 * k);
    for t in mesh.triangles() {
        let p = t.map(|i| mesh.positions[i as usize]);
        if !p.iter().all(|x| x.is_finite()) {
            continue;
        }
        let longest = (p[1] - p[0])
            .length()
            .max((p[2] - p[1]).length())
            .max((p[0] - p[2]).length());
        // Splits a side into `level` parts: level² sub-triangles.
        let level = ((longest / max_edge).ceil() as usize).clamp(1, 8);
        let total_area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
        if total_area.is_nan() || total_area <= 0.0 {
            continue;
        }
        let area = total_area / (level * level) as f32;
        let rows = t.map(|i| row(i as usize));
        for_each_subtriangle(level, |b| {
            // The weights at the sub-triangle's centroid, barycentric `b`.
            here.clear();
            for (c, (rj, rw)) in rows.iter().enumerate() {
                for (&j, &w) in rj.iter().zip(rw.iter()) {
                    if w > 0.0 {
                        match here.iter_mut().find(|(x, _)| *x == j) {
                            Some(e) => e.1 += b[c] * w,
                            None => here.push((j, b[c] * w)),
                        }
                    }
                }
            }
            let centroid = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
            for a in 0..here.len() {
                for c in a + 1..here.len() {
                    let ((ja, wa), (jc, wc)) = (here[a], here[c]);
                    let (key, wj, wk) = if ja < jc {
                        ((ja, jc), wa, wc)
                    } else {
                        ((jc, ja), wc, wa)
                    };
                    let cell = (cell_of(wj), cell_of(wk));
                    let e = buckets.entry(key).or_default().entry(cell).or_default();
                    e.area += area as f64;
                    e.moment += centroid.as_dvec3() * area as f64;
                    e.wj += wj as f64 * area as f64;
                    e.wk += wk as f64 * area as f64;
                }
            }
        });
    }
    let buckets: HashMap<(u16, u16), Vec<Sample>> = buckets
        .into_iter()
        .map(|(pair, cells)| {
            let samples = cells
                .into_values()
                .map(|c| Sample {
                    wj: c.wj / c.area,
                    wk: c.wk / c.area,
                    area: c.area,
                    centroid: c.moment / c.area,
                })
                .collect();
            (pair, samples)
        })
        .collect();
    // A vertex's pairs, as (pair, its two weights rounded alike): vertices of the same
    // weights (most of a smooth skin, to 1/1024) share one sum over the samples.
    let pairs_of = |v: usize| {
        let (rj, rw) = row(v);
        let mut out = Vec::new();
        for a in 0..k {
            for c in a + 1..k {
                let (wa, wc) = (rw[a], rw[c]);
                if wa > 0.0 && wc > 0.0 {
                    out.push(if rj[a] < rj[c] {
                        ((rj[a], rj[c]), (quantize(wa), quantize(wc)))
                    } else {
                        ((rj[c], rj[a]), (quantize(wc), quantize(wa)))
                    });
                }
            }
        }
        out
    };
    let per_vertex: Vec<Vec<PairKey>> = (0..n).map(pairs_of).collect();
    let mut keys: Vec<PairKey> = per_vertex.iter().flatten().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    let inv_sigma2 = 1.0 / (options.sigma as f64 * options.sigma as f64);
    let sums = crate::parallel::map_range(0..keys.len(), true, |i| {
        let (pair, (qa, qb)) = keys[i];
        let (pj, pk) = (qa as f64 / QUANTUM, qb as f64 / QUANTUM);
        let (mut num, mut den) = (DVec3::ZERO, 0.0f64);
        for s in buckets.get(&pair).map_or(&[][..], Vec::as_slice) {
            let d = pj * s.wk - pk * s.wj;
            let sim = pj * pk * s.wj * s.wk * (-d * d * inv_sigma2).exp() * s.area;
            num += s.centroid * sim;
            den += sim;
        }
        (num, den)
    });
    Ok(per_vertex
        .iter()
        .enumerate()
        .map(|(v, pairs)| {
            let (mut num, mut den) = (DVec3::ZERO, 0.0f64);
            for key in pairs {
                let i = keys.binary_search(key).expect("every key was gathered");
                num += sums[i].0;
                den += sums[i].1;
            }
            if den > 1e-30 {
                (num / den).as_vec3()
            } else {
                mesh.positions[v]
            }
        })
        .collect())
}

/// A pair of joints and a vertex's two weights of them, rounded.
type PairKey = ((u16, u16), (u16, u16));

/// A vertex's weights are rounded to multiples of 1/QUANTUM to share work.
const QUANTUM: f64 = 1024.0;

fn quantize(w: f32) -> u16 {
    (w as f64 * QUANTUM).round().clamp(0.0, QUANTUM) as u16
}

/// The cell of a sample's weight, 1/256 wide.
fn cell_of(w: f32) -> u16 {
    (w as f64 * 256.0).round().clamp(0.0, 256.0) as u16
}

/// Merged samples of one pair and one rounded weight pair, area-weighted sums.
#[derive(Default)]
struct Cell {
    area: f64,
    moment: DVec3,
    wj: f64,
    wk: f64,
}

/// Calls `f` with the barycentric centroid of each of the `level²` sub-triangles of a
/// triangle whose sides are cut into `level` parts.
fn for_each_subtriangle(level: usize, mut f: impl FnMut([f32; 3])) {
    let l = level as f32;
    for i in 0..level {
        for j in 0..level - i {
            // The upward sub-triangle at (i, j), then the downward one beside it.
            let (a, b) = (i as f32, j as f32);
            let up = [(a + 1.0 / 3.0) / l, (b + 1.0 / 3.0) / l];
            f([up[0], up[1], 1.0 - up[0] - up[1]]);
            if j + 1 < level - i {
                let down = [(a + 2.0 / 3.0) / l, (b + 2.0 / 3.0) / l];
                f([down[0], down[1], 1.0 - down[0] - down[1]]);
            }
        }
    }
}

fn median_edge(mesh: &Mesh) -> f32 {
    let mut e: Vec<f32> = mesh
        .triangles()
        .flat_map(|t| {
            let p = t.map(|i| mesh.positions[i as usize]);
            [
                (p[1] - p[0]).length(),
                (p[2] - p[1]).length(),
                (p[0] - p[2]).length(),
            ]
        })
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if e.is_empty() {
        return 1.0;
    }
    let m = e.len() / 2;
    *e.select_nth_unstable_by(m, f32::total_cmp).1
}

/// A palette for [`cor`]: the matrices (for the centre's LBS) and their rotations as
/// quaternions, with the hemisphere table of DQS; and for the AVX-512 kernel both in
/// one 64-byte entry a joint (the quaternion in the matrix's bottom row, which is
/// always 0 0 0 1), each entry also with its quaternion negated, and a table of which
/// to read for a vertex whose first joint is a (palettes up to 256 joints).
#[derive(Debug, Clone, Default)]
pub struct CorPalette {
    matrices: Vec<Mat4>,
    rotations: DqsPalette,
    entries: Vec<Entry>,
    flip: Vec<u32>,
}

/// A packed palette entry (see [`CorPalette`]).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub struct Entry(pub(crate) [f32; 16]);

/// Palettes up to this many joints get the packed entries and their table.
const PACKED_JOINTS: usize = 256;

impl CorPalette {
    pub fn new(palette: &[Mat4]) -> CorPalette {
        let mut p = CorPalette::default();
        p.update(palette);
        p
    }

    /// Recomputes from a palette; allocates only when it grows.
    pub fn update(&mut self, palette: &[Mat4]) {
        self.matrices.clear();
        self.matrices.extend_from_slice(palette);
        self.rotations.update(palette);
        self.entries.clear();
        self.flip.clear();
        let j = palette.len();
        if j > PACKED_JOINTS {
            return;
        }
        let q: Vec<Quat> = self.rotations.rigid().iter().map(|d| d.real).collect();
        for sign in [1.0f32, -1.0] {
            for (m, q) in palette.iter().zip(&q) {
                let mut e = m.to_cols_array();
                (e[3], e[7], e[11], e[15]) = (sign * q.x, sign * q.y, sign * q.z, sign * q.w);
                self.entries.push(Entry(e));
            }
        }
        for a in &q {
            for b in &q {
                let negate = hemisphere_dot(*b, *a) < 0.0;
                self.flip.push(if negate { 16 * j as u32 } else { 0 });
            }
        }
    }

    pub fn len(&self) -> usize {
        self.matrices.len()
    }

    /// The palette's matrices.
    pub(crate) fn matrices(&self) -> &[Mat4] {
        &self.matrices
    }

    /// Each joint's rotation (its matrix's, scale taken out).
    pub(crate) fn rotation(&self, j: usize) -> Quat {
        self.rotations.rigid()[j].real
    }

    /// Each joint's packed entry (its matrix's columns, the quaternion in the bottom
    /// row), for palettes up to 256 joints.
    pub(crate) fn packed(&self) -> Option<&[Entry]> {
        (!self.entries.is_empty()).then(|| &self.entries[..self.len()])
    }

    pub fn is_empty(&self) -> bool {
        self.matrices.is_empty()
    }
}

/// Skins `positions` (and `normals`, when both normal slices are non-empty) about
/// each vertex's centre of rotation `centers` (from [`centers_of_rotation`]).
#[allow(clippy::too_many_arguments)]
pub fn cor(
    palette: &CorPalette,
    weights: &SkinWeights,
    centers: &[Vec3],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    check_len("centres of rotation", positions.len(), centers.len())?;
    let (batch, mut out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    run(palette, centers, &batch, &mut out);
    Ok(())
}

/// [`cor`] with the vertices split over threads (rayon) in chunks of 4k vertices.
#[cfg(feature = "parallel")]
#[allow(clippy::too_many_arguments)]
pub fn cor_parallel(
    palette: &CorPalette,
    weights: &SkinWeights,
    centers: &[Vec3],
    positions: &[Vec3],
    normals: &[Vec3],
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> Result<(), SkinError> {
    check_len("centres of rotation", positions.len(), centers.len())?;
    let (batch, out) = prepare(
        palette.len(),
        weights,
        positions,
        normals,
        out_positions,
        out_normals,
    )?;
    // The chunk's first vertex says where its centres start.
    let base = positions.as_ptr() as usize;
    super::par_for_each(batch, out, |b, o| {
        let first = (b.positions.as_ptr() as usize - base) / std::mem::size_of::<Vec3>();
        run(palette, &centers[first..first + b.positions.len()], b, o)
    });
    Ok(())
}

/// Runs the AVX-512 kernel on whole blocks of sixteen where the processor has it and
/// the palette is packed, the portable one on the rest.
fn run(palette: &CorPalette, centers: &[Vec3], b: &Batch<'_>, out: &mut Out<'_>) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx512() && !palette.flip.is_empty() {
        // SAFETY: the processor has AVX-512 F, AVX2 and FMA; the batch was checked, the
        // entries are aligned (Entry), 2 J of them and J² flips, centres as many as
        // the batch's vertices (checked by the callers).
        let done = unsafe {
            super::simd512::cor_avx512(
                &palette.entries,
                &palette.flip,
                palette.len(),
                centers,
                b,
                out,
            )
        };
        if done < b.positions.len() {
            let (tail, mut rest) = super::tail(b, out, done);
            portable(palette, &centers[done..], &tail, &mut rest);
        }
        return;
    }
    portable(palette, centers, b, out)
}

/// The kernel vertex by vertex (glam), for any palette.
pub(crate) fn portable(palette: &CorPalette, centers: &[Vec3], b: &Batch<'_>, out: &mut Out<'_>) {
    let with_normals = !b.normals.is_empty();
    let (m, q) = (&palette.matrices, palette.rotations.rigid());
    let rows = b.joints.chunks_exact(b.k).zip(b.weights.chunks_exact(b.k));
    for (v, (js, ws)) in rows.enumerate().take(b.positions.len()) {
        // The centre's LBS matrix, and the blended rotation.
        let mut c = [Vec4::ZERO; 4];
        let q0 = q[js[0] as usize].real;
        let mut r = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        for (&j, &w) in js.iter().zip(ws) {
            let (mj, qj) = (&m[j as usize], q[j as usize].real);
            c[0] += mj.x_axis * w;
            c[1] += mj.y_axis * w;
            c[2] += mj.z_axis * w;
            c[3] += mj.w_axis * w;
            let s = if hemisphere_dot(qj, q0) < 0.0 { -w } else { w };
            r += qj * s;
        }
        let r = r.normalize();
        let p = centers[v];
        let moved = (c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3]).truncate();
        out.positions[v] = r * (b.positions[v] - p) + moved;
        if with_normals {
            out.normals[v] = r * b.normals[v];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{close, Rng};
    use super::*;

    /// The kernel that runs here (AVX-512 where available) against the portable one:
    /// random rigid palettes (antipodal quaternions among them), 1 to 8 influences,
    /// vertex counts around the blocks of sixteen.
    #[test]
    fn dispatched_kernel_equals_portable_kernel() {
        let mut rng = Rng::new(0x0c0f_fee0_1234_5678);
        let mut palette = rng.palette(9, false);
        palette[3] *= Mat4::from_quat(Quat::from_rotation_x(3.0));
        for k in 1..=8 {
            for v in [1usize, 15, 16, 17, 33, 64, 100] {
                let (pos, nrm, w) = rng.vertices(v, k, 9);
                let centers: Vec<Vec3> = pos.iter().map(|p| *p * 0.5 + Vec3::X).collect();
                let cp = CorPalette::new(&palette);
                let (mut p1, mut n1) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                let (mut p2, mut n2) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
                cor(&cp, &w, &centers, &pos, &nrm, &mut p1, &mut n1).unwrap();
                let (b, mut o) = prepare(9, &w, &pos, &nrm, &mut p2, &mut n2).unwrap();
                portable(&cp, &centers, &b, &mut o);
                close(&p1, &p2, 1e-5);
                close(&n1, &n2, 1e-5);
            }
        }
    }
}
