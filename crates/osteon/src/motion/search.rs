//! Exact nearest neighbours in a motion-matching database: the same answer as
//! comparing the query with every row, without comparing it with most of them.
//!
//! Rows stay in the database's order (frame after frame of each clip: neighbours in
//! time are close in feature space), in leaves of 16 rows stored value-major, so that
//! one leaf's 16 squared distances are `D` vector subtractions and multiply-adds.
//! Bounding boxes cover each leaf, each 8 leaves and each 64 leaves (Holden's boxes
//! over blocks of frames, one level more). The lower bound of a box,
//!
//! `b(q) = Σ_d max(lo_d - q_d, 0, q_d - hi_d)²`,
//!
//! is at most the squared distance of any row inside it, so a box whose bound exceeds
//! the k-th best distance found so far holds no better row and is skipped. The top
//! boxes are visited in the order of their bounds, and the search ends at the first
//! whose bound exceeds that distance: the rest are further still. Ties are broken by
//! the lower row, as a scan in order breaks them.

/// Rows a leaf; leaves a middle box; middle boxes a top box.
pub const LEAF: usize = 16;
const FAN: usize = 8;

#[derive(Debug, Clone, PartialEq)]
pub struct SearchIndex {
    pub dim: usize,
    pub rows: usize,
    /// Leaf `b`, value `d`, row `r` at `(b * dim + d) * LEAF + r`; rows past the end
    /// repeat the last one (and are never reported).
    leaves: Vec<f32>,
    /// Boxes of leaves, of 8 leaves and of 64: `[lo; dim]` then `[hi; dim]` each.
    boxes: [Vec<f32>; 3],
}

/// What a search reuses from one query to the next (no allocation once grown).
#[derive(Debug, Clone, Default)]
pub struct SearchScratch {
    order: Vec<(f32, u32)>,
}

impl SearchIndex {
    /// The index of `features` (`rows × dim`, row-major).
    pub fn new(features: &[f32], dim: usize) -> SearchIndex {
        assert!(dim > 0 && features.len().is_multiple_of(dim));
        let rows = features.len() / dim;
        let nleaves = rows.div_ceil(LEAF);
        let mut leaves = vec![0f32; nleaves * dim * LEAF];
        for b in 0..nleaves {
            for r in 0..LEAF {
                let row = (b * LEAF + r).min(rows - 1);
                for d in 0..dim {
                    leaves[(b * dim + d) * LEAF + r] = features[row * dim + d];
                }
            }
        }
        let mut level0 = vec![0f32; nleaves * 2 * dim];
        for b in 0..nleaves {
            let bx = &mut level0[b * 2 * dim..(b + 1) * 2 * dim];
            for d in 0..dim {
                let col = &leaves[(b * dim + d) * LEAF..(b * dim + d + 1) * LEAF];
                bx[d] = col.iter().copied().fold(f32::INFINITY, f32::min);
                bx[dim + d] = col.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            }
        }
        let merge = |inner: &[f32]| -> Vec<f32> {
            let n = inner.len() / (2 * dim);
            let mut out = Vec::with_capacity(n.div_ceil(FAN) * 2 * dim);
            for group in inner.chunks(FAN * 2 * dim) {
                let mut lo = vec![f32::INFINITY; dim];
                let mut hi = vec![f32::NEG_INFINITY; dim];
                for bx in group.chunks_exact(2 * dim) {
                    for d in 0..dim {
                        lo[d] = lo[d].min(bx[d]);
                        hi[d] = hi[d].max(bx[dim + d]);
                    }
                }
                out.extend(lo);
                out.extend(hi);
            }
            out
        };
        let level1 = merge(&level0);
        let level2 = merge(&level1);
        SearchIndex {
            dim,
            rows,
            leaves,
            boxes: [level0, level1, level2],
        }
    }

    /// The `k` rows nearest `query` into `out` (squared distance, row), nearest first.
    pub fn nearest(
        &self,
        query: &[f32],
        k: usize,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        assert_eq!(query.len(), self.dim, "a query has one value a feature");
        out.clear();
        if k == 0 || self.rows == 0 {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.nearest_avx2(query, k, scratch, out) };
        }
        self.nearest_with::<false>(query, k, scratch, out)
    }

    /// Every row compared (the leaves' vector loop without the boxes): the brute
    /// force the search must agree with, and what it is measured against.
    pub fn nearest_brute(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        assert_eq!(query.len(), self.dim, "a query has one value a feature");
        out.clear();
        if k == 0 || self.rows == 0 {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.brute_avx2(query, k, out) };
        }
        self.brute_with::<false>(query, k, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn brute_avx2(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        self.brute_with::<true>(query, k, out)
    }

    #[inline(always)]
    fn brute_with<const FMA: bool>(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        for leaf in 0..self.leaves.len() / (self.dim * LEAF) {
            self.scan_leaf::<FMA>(leaf, query, k, out);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn nearest_avx2(
        &self,
        query: &[f32],
        k: usize,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.nearest_with::<true>(query, k, scratch, out)
    }

    #[inline(always)]
    fn nearest_with<const FMA: bool>(
        &self,
        q: &[f32],
        k: usize,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        let dim = self.dim;
        let [leaf_boxes, mid_boxes, top_boxes] = &self.boxes;
        let nleaves = leaf_boxes.len() / (2 * dim);
        let nmid = mid_boxes.len() / (2 * dim);
        scratch.order.clear();
        for (t, bx) in top_boxes.chunks_exact(2 * dim).enumerate() {
            scratch.order.push((bound::<FMA>(bx, q), t as u32));
        }
        scratch.order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for &(b, t) in &scratch.order {
            if b > worst(out, k) {
                break;
            }
            let t = t as usize;
            for m in t * FAN..((t + 1) * FAN).min(nmid) {
                if bound::<FMA>(&mid_boxes[m * 2 * dim..(m + 1) * 2 * dim], q) > worst(out, k) {
                    continue;
                }
                for leaf in m * FAN..((m + 1) * FAN).min(nleaves) {
                    let bx = &leaf_boxes[leaf * 2 * dim..(leaf + 1) * 2 * dim];
                    if bound::<FMA>(bx, q) > worst(out, k) {
                        continue;
                    }
                    self.scan_leaf::<FMA>(leaf, q, k, out);
                }
            }
        }
    }

    /// The 16 rows of `leaf` against `q`, kept where they beat the k-th best.
    #[inline(always)]
    fn scan_leaf<const FMA: bool>(
        &self,
        leaf: usize,
        q: &[f32],
        k: usize,
        out: &mut Vec<(f32, usize)>,
    ) {
        let dim = self.dim;
        let cols = &self.leaves[leaf * dim * LEAF..(leaf + 1) * dim * LEAF];
        let mut acc = [0f32; LEAF];
        for (col, &qd) in cols.chunks_exact(LEAF).zip(q) {
            for r in 0..LEAF {
                let e = col[r] - qd;
                acc[r] = if FMA {
                    e.mul_add(e, acc[r])
                } else {
                    acc[r] + e * e
                };
            }
        }
        let first = leaf * LEAF;
        for (r, &d) in acc.iter().enumerate() {
            let row = first + r;
            if row < self.rows && better(out, k, d, row) {
                insert(out, k, d, row);
            }
        }
    }
}

#[inline(always)]
fn bound<const FMA: bool>(bx: &[f32], q: &[f32]) -> f32 {
    let (lo, hi) = bx.split_at(q.len());
    let mut s = 0.0f32;
    for d in 0..q.len() {
        let e = (lo[d] - q[d]).max(0.0) + (q[d] - hi[d]).max(0.0);
        s = if FMA { e.mul_add(e, s) } else { s + e * e };
    }
    s
}

#[inline(always)]
fn worst(out: &[(f32, usize)], k: usize) -> f32 {
    if out.len() < k {
        f32::INFINITY
    } else {
        out[k - 1].0
    }
}

#[inline(always)]
fn better(out: &[(f32, usize)], k: usize, d: f32, row: usize) -> bool {
    out.len() < k || {
        let (wd, wr) = out[k - 1];
        d < wd || (d == wd && row < wr)
    }
}

fn insert(out: &mut Vec<(f32, usize)>, k: usize, d: f32, row: usize) {
    let at = out.partition_point(|&(e, r)| e < d || (e == d && r < row));
    if out.len() == k {
        out.pop();
    }
    out.insert(at, (d, row));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_a_plain_scan_on_random_rows() {
        let mut s = 99u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        for (rows, dim) in [(1, 3), (15, 5), (17, 27), (1000, 27), (5000, 8)] {
            // Clustered rows, like frames of a clip.
            let mut f = Vec::new();
            let mut p: Vec<f32> = (0..dim).map(|_| r()).collect();
            for _ in 0..rows {
                for x in p.iter_mut() {
                    *x += 0.05 * (r() - 0.5);
                }
                f.extend_from_slice(&p);
            }
            let index = SearchIndex::new(&f, dim);
            let mut scratch = SearchScratch::default();
            let (mut got, mut brute) = (Vec::new(), Vec::new());
            for _ in 0..50 {
                let q: Vec<f32> = (0..dim).map(|_| r() * 1.5 - 0.25).collect();
                for k in [1, 3, 20] {
                    index.nearest(&q, k, &mut scratch, &mut got);
                    index.nearest_brute(&q, k, &mut brute);
                    // The reference: f64 distances, every row.
                    let mut naive: Vec<(f64, usize)> = (0..rows)
                        .map(|i| {
                            let d = (0..dim)
                                .map(|d| (f[i * dim + d] as f64 - q[d] as f64).powi(2))
                                .sum();
                            (d, i)
                        })
                        .collect();
                    naive.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    naive.truncate(k);
                    assert_eq!(got, brute);
                    assert_eq!(got.len(), naive.len());
                    for (g, n) in got.iter().zip(&naive) {
                        assert!((g.0 as f64 - n.0).abs() <= 1e-5 * (1.0 + n.0));
                    }
                    // Same rows, unless two distances tie to float rounding.
                    for (g, n) in got.iter().zip(&naive) {
                        assert!(g.1 == n.1 || (g.0 as f64 - n.0).abs() < 1e-5 * (1.0 + n.0));
                    }
                }
            }
        }
    }
}
