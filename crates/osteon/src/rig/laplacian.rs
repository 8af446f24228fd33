//! The cotangent Laplacian of a triangle surface, shared by the heat solve and the
//! mesh contraction: `(L x)_i = Σ_j w_ij (x_j - x_i)` with
//! `w_ij = (cot α_ij + cot β_ij) / 2`, the angles opposite edge `ij` in its two
//! triangles, and the lumped vertex areas `A_i` (a third of each triangle around `i`).
//!
//! Triangles with a repeated vertex or of zero area (below `1e-12 size²`) are left
//! out and counted: their cotangents are not defined.

use glam::DVec3;
use std::collections::HashMap;

/// The edges of a triangle list, each once (`a < b`), and each triangle's three edges
/// (edge `k` is opposite corner `k`), so that weights are summed by index, not by hash.
#[derive(Clone, Debug, Default)]
pub struct SurfaceEdges {
    pub edges: Vec<(u32, u32)>,
    pub of_triangle: Vec<[u32; 3]>,
}

impl SurfaceEdges {
    pub fn new(tris: &[[u32; 3]]) -> SurfaceEdges {
        let mut id: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * tris.len() / 2);
        let mut edges = Vec::with_capacity(3 * tris.len() / 2);
        let of_triangle = tris
            .iter()
            .map(|&[a, b, c]| {
                [(b, c), (c, a), (a, b)].map(|(i, j)| {
                    *id.entry((i.min(j), i.max(j))).or_insert_with(|| {
                        edges.push((i.min(j), i.max(j)));
                        (edges.len() - 1) as u32
                    })
                })
            })
            .collect();
        SurfaceEdges { edges, of_triangle }
    }
}

/// Cotangent weights per edge (of [`SurfaceEdges::edges`]) and lumped areas per vertex.
#[derive(Clone, Debug, Default)]
pub struct Cotangent {
    pub weights: Vec<f64>,
    pub areas: Vec<f64>,
    /// Per triangle: whether it was used (not degenerate).
    pub used: Vec<bool>,
    pub degenerate: usize,
}

/// The weights at positions `pos`; each cotangent clamped to `±max_cot` (infinity for
/// none: the contraction clamps, since its triangles flatten on purpose).
pub fn cotangent(
    pos: &[DVec3],
    tris: &[[u32; 3]],
    edges: &SurfaceEdges,
    size: f64,
    max_cot: f64,
) -> Cotangent {
    let mut out = Cotangent {
        weights: vec![0.0; edges.edges.len()],
        areas: vec![0.0; pos.len()],
        used: vec![false; tris.len()],
        degenerate: 0,
    };
    for (t, (&[a, b, c], ids)) in tris.iter().zip(&edges.of_triangle).enumerate() {
        if a == b || b == c || a == c {
            out.degenerate += 1;
            continue;
        }
        let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
        let twice = (pb - pa).cross(pc - pa).length();
        if twice <= 1e-12 * size * size {
            out.degenerate += 1;
            continue;
        }
        out.used[t] = true;
        let corner = [a, b, c];
        for slot in 0..3 {
            // The angle at corner k is opposite edge i-j, the triangle's edge `slot`.
            let (k, i, j) = (corner[slot], corner[(slot + 1) % 3], corner[(slot + 2) % 3]);
            let (u, v) = (
                pos[i as usize] - pos[k as usize],
                pos[j as usize] - pos[k as usize],
            );
            let cot = (u.dot(v) / u.cross(v).length()).clamp(-max_cot, max_cot);
            out.weights[ids[slot] as usize] += 0.5 * cot;
            out.areas[k as usize] += twice / 6.0;
        }
    }
    out
}

/// Midpoint subdivision: each triangle into four, a new vertex at the middle of each
/// edge (shared by the two triangles on it), orientation kept.
pub fn subdivide(pos: &mut Vec<DVec3>, tris: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut middle = |a: u32, b: u32, pos: &mut Vec<DVec3>| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            pos.push(0.5 * (pos[a as usize] + pos[b as usize]));
            (pos.len() - 1) as u32
        })
    };
    let mut out = Vec::with_capacity(4 * tris.len());
    for &[a, b, c] in tris {
        let (ab, bc, ca) = (middle(a, b, pos), middle(b, c, pos), middle(c, a, pos));
        out.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}
