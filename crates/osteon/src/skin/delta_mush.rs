//! Delta Mush (Mancewicz, Derksen, Rijpkema and Wilson 2014): a correction after LBS
//! that gives back the detail smoothing takes away.
//!
//! Once, at rest: smooth the mesh (`n` rounds of `x_i ← x_i + λ (mean_{j~i} x_j − x_i)`,
//! λ = 1/2), and store each vertex's offset from its smoothed place in the smoothed
//! surface's local frame there, `d_i = F_iᵀ (p_i − s_i)`, `F_i = [t_i b_i n_i]` (normal,
//! a tangent toward a fixed neighbour, their cross product). Each pose: skin by LBS,
//! smooth the skinned mesh the same way, and put the offsets back in the new frames,
//! `p'_i = s'_i + F'_i d_i`. The smoothing removes LBS's collapse and creases along with
//! the detail; the offsets restore the detail, carried by the surface rather than by
//! the bones. Seams (vertices split for texture coordinates) are welded for the
//! smoothing, so that they move as one.

use super::SkinError;
use crate::mesh::Mesh;
use glam::{Mat3, Vec3};

/// A mesh's rest offsets and neighbourhoods, for [`DeltaMush::apply`].
#[derive(Debug, Clone)]
pub struct DeltaMush {
    surface: Welded,
    iterations: usize,
    /// Each vertex's offset in its smoothed frame.
    deltas: Vec<Vec3>,
}

/// A mesh's vertices welded where they coincide (seams split for texture coordinates
/// move as one), with their neighbours: what both delta mushes smooth over.
#[derive(Debug, Clone)]
pub(crate) struct Welded {
    /// Each vertex's welded number.
    pub rep: Vec<u32>,
    pub welded: usize,
    /// Welded neighbours, compressed rows.
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
    /// Triangles over welded numbers (the frames' normals).
    triangles: Vec<[u32; 3]>,
}

impl Welded {
    pub fn new(rest: &Mesh) -> Welded {
        let (rep, welded) = rest.weld(1e-7);
        let triangles: Vec<[u32; 3]> = rest
            .triangles()
            .map(|t| t.map(|i| rep[i as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0])
            .collect();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); welded];
        for t in &triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                lists[a as usize].push(b);
                lists[b as usize].push(a);
            }
        }
        let mut offsets = Vec::with_capacity(welded + 1);
        let mut neighbors = Vec::new();
        offsets.push(0);
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
            neighbors.extend_from_slice(l);
            offsets.push(neighbors.len() as u32);
        }
        Welded {
            rep,
            welded,
            offsets,
            neighbors,
            triangles,
        }
    }

    /// `rounds` rounds of `x_i ← x_i + ½ (mean_{j~i} x_j − x_i)` on the welded values
    /// `a` (the result left there), `b` the other buffer; a vertex without neighbours
    /// keeps its value.
    pub fn smooth<T: Smoothed>(&self, a: &mut Vec<T>, b: &mut Vec<T>, rounds: usize) {
        b.clear();
        b.resize(self.welded, T::ZERO);
        for _ in 0..rounds {
            for (i, out) in b.iter_mut().enumerate() {
                let (lo, hi) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
                *out = if hi > lo {
                    let sum = self.neighbors[lo..hi]
                        .iter()
                        .fold(T::ZERO, |s, &j| s.plus(a[j as usize]));
                    a[i].halfway(sum, 1.0 / (hi - lo) as f32)
                } else {
                    a[i]
                };
            }
            std::mem::swap(a, b);
        }
    }
}

/// What [`Welded::smooth`] smooths: positions, and the moments direct delta mush
/// carries.
pub(crate) trait Smoothed: Copy {
    const ZERO: Self;
    fn plus(self, other: Self) -> Self;
    /// `self + ½ (sum × per − self)`: halfway to the neighbours' mean.
    fn halfway(self, sum: Self, per: f32) -> Self;
}

impl Smoothed for Vec3 {
    const ZERO: Vec3 = Vec3::ZERO;
    fn plus(self, other: Vec3) -> Vec3 {
        self + other
    }
    fn halfway(self, sum: Vec3, per: f32) -> Vec3 {
        self + 0.5 * (sum * per - self)
    }
}

impl<const N: usize> Smoothed for [f64; N] {
    const ZERO: [f64; N] = [0.0; N];
    fn plus(mut self, other: [f64; N]) -> [f64; N] {
        for (a, b) in self.iter_mut().zip(other) {
            *a += b;
        }
        self
    }
    fn halfway(mut self, sum: [f64; N], per: f32) -> [f64; N] {
        for (a, s) in self.iter_mut().zip(sum) {
            *a += 0.5 * (s * per as f64 - *a);
        }
        self
    }
}

/// Buffers [`DeltaMush::apply`] reuses from one pose to the next (no allocation once
/// they have grown).
#[derive(Debug, Clone, Default)]
pub struct MushScratch {
    a: Vec<Vec3>,
    b: Vec<Vec3>,
    normals: Vec<Vec3>,
}

/// Smoothing rounds by default: enough to take out a joint's crease on meshes of
/// tens of thousands of vertices.
pub const ITERATIONS: usize = 10;

impl DeltaMush {
    /// The offsets of `rest` (the bind mesh) after `iterations` rounds of smoothing.
    pub fn new(rest: &Mesh, iterations: usize) -> Result<DeltaMush, SkinError> {
        let mut m = DeltaMush {
            surface: Welded::new(rest),
            iterations,
            deltas: Vec::new(),
        };
        let mut scratch = MushScratch::default();
        m.smooth(&rest.positions, &mut scratch);
        face_normals(&m.surface.triangles, &scratch.a, &mut scratch.normals);
        let deltas = rest
            .positions
            .iter()
            .zip(&m.surface.rep)
            .map(|(p, &r)| {
                let r = r as usize;
                m.frame(&scratch.a, &scratch.normals, r).transpose() * (*p - scratch.a[r])
            })
            .collect();
        m.deltas = deltas;
        Ok(m)
    }

    /// The LBS-skinned positions of the rest mesh's vertices corrected in place, and
    /// the result's normals into `normals` (one per vertex).
    pub fn apply(
        &self,
        positions: &mut [Vec3],
        normals: &mut [Vec3],
        scratch: &mut MushScratch,
    ) -> Result<(), SkinError> {
        super::check_len("positions", self.deltas.len(), positions.len())?;
        super::check_len("normals", self.deltas.len(), normals.len())?;
        self.smooth(positions, scratch);
        let w = &self.surface;
        face_normals(&w.triangles, &scratch.a, &mut scratch.normals);
        for ((p, d), &r) in positions.iter_mut().zip(&self.deltas).zip(&w.rep) {
            let r = r as usize;
            *p = scratch.a[r] + self.frame(&scratch.a, &scratch.normals, r) * *d;
        }
        // The result's normals, over the welded surface (seams alike).
        scratch.b.clear();
        scratch.b.resize(w.welded, Vec3::ZERO);
        for (p, &r) in positions.iter().zip(&w.rep) {
            scratch.b[r as usize] = *p;
        }
        face_normals(&w.triangles, &scratch.b, &mut scratch.normals);
        for (n, &r) in normals.iter_mut().zip(&w.rep) {
            *n = scratch.normals[r as usize];
        }
        Ok(())
    }

    /// `positions` welded and smoothed into `scratch.a`.
    fn smooth(&self, positions: &[Vec3], scratch: &mut MushScratch) {
        let w = &self.surface;
        let (a, b) = (&mut scratch.a, &mut scratch.b);
        a.clear();
        a.resize(w.welded, Vec3::ZERO);
        for (p, &r) in positions.iter().zip(&w.rep) {
            a[r as usize] = *p;
        }
        w.smooth(a, b, self.iterations);
    }

    /// The local frame `[t b n]` of welded vertex `i` on the surface `s` whose vertex
    /// normals are `normals`.
    fn frame(&self, s: &[Vec3], normals: &[Vec3], i: usize) -> Mat3 {
        let (w, n) = (&self.surface, normals[i]);
        let lo = w.offsets[i] as usize;
        let toward = if lo < w.offsets[i + 1] as usize {
            s[w.neighbors[lo] as usize] - s[i]
        } else {
            Vec3::X
        };
        let mut t = toward - n * toward.dot(n);
        if t.length_squared() <= 1e-24 {
            t = n.any_orthonormal_vector();
        }
        let t = t.normalize();
        Mat3::from_cols(t, n.cross(t), n)
    }
}

/// Area-weighted vertex normals of `triangles` over `positions` into `out`.
fn face_normals(triangles: &[[u32; 3]], positions: &[Vec3], out: &mut Vec<Vec3>) {
    out.clear();
    out.resize(positions.len(), Vec3::ZERO);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            out[i as usize] += n;
        }
    }
    for n in out.iter_mut() {
        *n = n.try_normalize().unwrap_or(Vec3::Y);
    }
}
