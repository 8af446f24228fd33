//! Laplacian mesh contraction (Au, Tai, Chu, Cohen-Or and Lee, "Skeleton extraction
//! by mesh contraction", SIGGRAPH 2008): the surface shrunk towards its medial curve
//! by iterated implicit smoothing that is held back where it would lose the shape,
//!
//! `[W_L L; W_H] V' = [0; W_H V]`, solved in least squares:
//! `(L^T W_L² L + W_H²) V' = W_H² V`,
//!
//! with `L` the cotangent Laplacian of the current surface (recomputed every round),
//! `W_L` the contraction weight (the same for all vertices, times `s_L` each round)
//! and `W_H,i = sqrt(A⁰_i / A_i)` the attraction weight of vertex i, which grows as
//! its one-ring area `A_i` shrinks: parts already thin stop moving while the rest
//! catches up. Contraction ends when the area is a tiny fraction of the start
//! (`area_ratio`) or after `max_rounds`.
//!
//! Care where triangles flatten (they all do, by design): cotangents are clamped, a
//! triangle of zero area drops out of `L` (see [`crate::rig::laplacian`]), and a
//! vertex whose one-ring area is gone is pinned (`W_H` capped, no contraction row).

use crate::rig::laplacian::{cotangent, SurfaceEdges};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Mat, Side};
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContractionOptions {
    /// The first round's contraction weight (dimensionless: cotangent weights are
    /// scale-free, so the same mesh in any unit contracts the same).
    pub w_l: f64,
    /// `W_L` is multiplied by this every round.
    pub s_l: f64,
    /// Stop once the surface's area is below this fraction of the start.
    pub area_ratio: f64,
    pub max_rounds: usize,
}

impl Default for ContractionOptions {
    fn default() -> Self {
        ContractionOptions {
            w_l: 4.0,
            s_l: 1.5,
            area_ratio: 1e-4,
            max_rounds: 20,
        }
    }
}

/// The contracted positions and how the contraction went.
#[derive(Clone, Debug, Default)]
pub struct Contracted {
    pub positions: Vec<DVec3>,
    pub rounds: usize,
    /// Area after the last round over the area at the start.
    pub area_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContractionError {
    #[error("the contraction system could not be factorised: {0}")]
    Solver(String),
}

/// Largest cotangent kept: an angle of about 0.06° (the triangle is a sliver).
const MAX_COT: f64 = 1e3;
/// Largest contraction weight: beyond it the system is too stiff for a Cholesky
/// factorisation in f64, and the shape is a curve already.
const MAX_W_L: f64 = 2048.0;
/// Largest attraction weight: a vertex whose area shrank by 1e8 stays where it is.
const MAX_W_H: f64 = 1e4;

/// The fixed sparsity of `L^T W_L² L + W_H²` (the two-ring of every vertex), lower
/// triangle, and where each vertex's outer product lands in it: assembled once, so
/// each round only refills values and reuses the symbolic factorisation.
struct Pattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// Per vertex: its row of L as (vertex, edge id; `u32::MAX` for itself), sorted
    /// by vertex, in `around[start[i]..start[i + 1]]`.
    around: Vec<(u32, u32)>,
    start: Vec<usize>,
    /// Per vertex, the value slots of its pairs `(p, q ≤ p)` in row order.
    slots: Vec<u32>,
    slot_start: Vec<usize>,
    diagonal: Vec<u32>,
}

impl Pattern {
    fn new(n: usize, edges: &[(u32, u32)]) -> Pattern {
        let mut rows: Vec<Vec<(u32, u32)>> = (0..n as u32).map(|i| vec![(i, u32::MAX)]).collect();
        for (e, &(a, b)) in edges.iter().enumerate() {
            rows[a as usize].push((b, e as u32));
            rows[b as usize].push((a, e as u32));
        }
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); n];
        for r in &mut rows {
            r.sort_unstable();
            for (p, &(a, _)) in r.iter().enumerate() {
                for &(b, _) in &r[..=p] {
                    // Row a, column b, a >= b since the row is sorted.
                    cols[b as usize].push(a);
                }
            }
        }
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend(c.iter().map(|&r| r as usize));
            col_ptr.push(row_idx.len());
        }
        let slot = |row: u32, col: u32| -> u32 {
            let (lo, hi) = (col_ptr[col as usize], col_ptr[col as usize + 1]);
            (lo + row_idx[lo..hi]
                .binary_search(&(row as usize))
                .expect("in the pattern")) as u32
        };
        let (mut slots, mut slot_start) = (Vec::new(), vec![0]);
        for r in &rows {
            for (p, &(a, _)) in r.iter().enumerate() {
                for &(b, _) in &r[..=p] {
                    slots.push(slot(a, b));
                }
            }
            slot_start.push(slots.len());
        }
        let diagonal = (0..n as u32).map(|i| slot(i, i)).collect();
        let mut start = vec![0];
        let mut around = Vec::new();
        for r in rows {
            around.extend(r);
            start.push(around.len());
        }
        Pattern {
            symbolic: SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
            around,
            start,
            slots,
            slot_start,
            diagonal,
        }
    }

    fn row(&self, i: usize) -> (&[(u32, u32)], &[u32]) {
        (
            &self.around[self.start[i]..self.start[i + 1]],
            &self.slots[self.slot_start[i]..self.slot_start[i + 1]],
        )
    }
}

/// Contracts the surface `(pos, tris)`; every vertex must be on some triangle.
pub fn contract(
    pos: &[DVec3],
    tris: &[[u32; 3]],
    options: &ContractionOptions,
) -> Result<Contracted, ContractionError> {
    let n = pos.len();
    let (lo, hi) = pos.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), &p| (a.min(p), b.max(p)),
    );
    let size = (hi - lo).length().max(f64::MIN_POSITIVE);
    let edges = SurfaceEdges::new(tris);
    let mut cur = pos.to_vec();
    let start = cotangent(&cur, tris, &edges, size, MAX_COT);
    let area0: f64 = start.areas.iter().sum();
    let mut a0 = start.areas.clone();
    for a in &mut a0 {
        *a = a.max(1e-12 * size * size);
    }
    let mut w_l = options.w_l;
    let mut out = Contracted {
        positions: cur.clone(),
        rounds: 0,
        area_ratio: 1.0,
    };
    let mut cot = start;

    let system = Pattern::new(n, &edges.edges);
    let symbolic = SymbolicLlt::try_new(system.symbolic.as_ref(), Side::Lower)
        .map_err(|e| ContractionError::Solver(format!("{e:?}")))?;
    let mut values = vec![0.0f64; system.symbolic.row_idx().len()];
    let mut w_h = vec![0.0f64; n];
    for _ in 0..options.max_rounds {
        values.fill(0.0);
        let w2 = w_l * w_l;
        let mut row: Vec<f64> = Vec::new();
        for i in 0..n {
            let ratio = a0[i] / cot.areas[i].max(1e-300);
            w_h[i] = ratio.sqrt().min(MAX_W_H);
            let (around, slots) = system.row(i);
            if w_h[i] < MAX_W_H && around.len() > 1 {
                // Row i of L (its vertices in `around`, i among them) enters
                // L^T W_L² L as its outer product, lower triangle only.
                row.clear();
                let mut sum = 0.0;
                for &(_, e) in around {
                    let w = if e == u32::MAX {
                        0.0
                    } else {
                        cot.weights[e as usize]
                    };
                    sum += w;
                    row.push(w);
                }
                for (r, &(_, e)) in row.iter_mut().zip(around) {
                    if e == u32::MAX {
                        *r = -sum;
                    }
                }
                let mut s = slots.iter();
                for (p, &lp) in row.iter().enumerate() {
                    for &lq in &row[..=p] {
                        values[*s.next().expect("a slot per pair") as usize] += w2 * lp * lq;
                    }
                }
            }
            values[system.diagonal[i] as usize] += w_h[i] * w_h[i];
        }
        let a = SparseColMatRef::new(system.symbolic.as_ref(), &values);
        // A system too stiff to factorise ends the contraction where it is (after the
        // first round; before it, that is an error).
        let llt = match Llt::try_new_with_symbolic(symbolic.clone(), a, Side::Lower) {
            Ok(f) => f,
            Err(_) if out.rounds > 0 => break,
            Err(e) => return Err(ContractionError::Solver(format!("{e:?}"))),
        };
        let mut rhs = Mat::<f64>::zeros(n, 3);
        for i in 0..n {
            let h2 = w_h[i] * w_h[i];
            for k in 0..3 {
                rhs[(i, k)] = h2 * cur[i][k];
            }
        }
        llt.solve_in_place(rhs.as_mut());
        let next: Vec<DVec3> = (0..n)
            .map(|i| DVec3::new(rhs[(i, 0)], rhs[(i, 1)], rhs[(i, 2)]))
            .collect();
        if next.iter().any(|p| !p.is_finite()) {
            break;
        }
        let next_cot = cotangent(&next, tris, &edges, size, MAX_COT);
        let ratio = next_cot.areas.iter().sum::<f64>() / area0.max(f64::MIN_POSITIVE);
        // The area grows again once flattened triangles fold (their cotangents no
        // longer describe the surface): the round before is the result.
        if ratio >= out.area_ratio {
            break;
        }
        cur = next;
        cot = next_cot;
        out.positions.clone_from(&cur);
        out.rounds += 1;
        out.area_ratio = ratio;
        if out.area_ratio < options.area_ratio {
            break;
        }
        w_l = (w_l * options.s_l).min(MAX_W_L);
    }
    Ok(out)
}
