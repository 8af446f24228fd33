//! Exact nearest neighbours in a motion-matching database: the same answer as
//! comparing the query with every row, without comparing it with most of them.
//!
//! The rows are put in the order of a k-d tree (split in two at the median of the
//! value that spreads most, again and again, down to 16 rows), so that rows side by
//! side are close in feature space, and stored in leaves of 16 rows value-major: one
//! leaf's 16 squared distances are `D` vector subtractions and multiply-adds. The
//! values are stored widest spread first, and every 8 values the partial sums are
//! compared with the best distance so far: they only grow, so a leaf whose 16 all
//! exceed it is left there (at 500k rows a fifth of the searched leaves' values are
//! never read; brute force at 100k rows, every leaf scanned, a quarter faster).
//! Bounding boxes cover each leaf, then each 4 boxes of the level below, up to a
//! level of at most 4 (Holden's boxes over blocks of frames, which he takes in time
//! order: the tree's order makes them tighter), stored in half precision rounded
//! outward. The lower bound of a box,
//!
//! `b(q) = Σ_d max(lo_d - q_d, 0, q_d - hi_d)²`,
//!
//! is at most the squared distance of any row inside it, so a box whose bound exceeds
//! the k-th best distance found so far holds no better row and is skipped. The search
//! goes depth first, each box's children in the order of their bounds, and leaves a
//! box at the first child whose bound exceeds that distance (the rest are further
//! still). Ties are broken by the lower row, as a scan in order breaks them.
//!
//! At 500k rows a query reads about 1,100 boxes and 160 leaves, half a megabyte, and
//! waits on memory: so the boxes take 2 bytes a value (a box of 27 values in two cache
//! lines, not four), and a looser box only costs a little more searching, never a
//! wrong answer; and the children a box may visit are all asked of memory before the
//! first is visited, whose subtree hides the latency of the others' reads (about a
//! tenth faster at 500k rows). In the cache the bounds are the work: a box's four
//! children are bounded side by side and sorted without a branch.

/// Rows a leaf; boxes of one level in a box of the next.
pub const LEAF: usize = 16;
const FAN: usize = 4;
// The children's sorting network and the side-by-side bounds are written for four.
const _: () = assert!(FAN == 4);
/// Values of a leaf summed between two looks at whether any of its rows can still
/// beat the best (partial sums only grow: a leaf whose 16 all exceed it is left).
const CHECK: usize = 8;

/// The instruction sets a search is compiled for (a const parameter, so that each
/// path is one function with its loops inlined).
const PORTABLE: u8 = 0;
const AVX2: u8 = 1;
const AVX512: u8 = 2;

#[derive(Debug, Clone, PartialEq)]
pub struct SearchIndex {
    pub dim: usize,
    pub rows: usize,
    /// Leaf `b`, value `d`, slot `r` at `(b * dim + d) * LEAF + r`; slots past the
    /// end repeat the last row (and are never reported).
    leaves: Vec<f32>,
    /// The row in each slot (the tree's order).
    order: Vec<u32>,
    /// Boxes of leaves, of 8 leaves, of 64 and so on to at most 8: `[lo; pad]` then
    /// `[hi; pad]` each, `pad` the values rounded up to 8 (zeros after them, which
    /// bound nothing), so that a bound is a few whole vectors. Half-precision bits, `lo`
    /// rounded down and `hi` up.
    boxes: Vec<Vec<u16>>,
    pad: usize,
    /// The feature stored `i`-th (leaves and boxes): the widest spread first, so that
    /// a leaf's partial sums pass the best distance early, when they do.
    dims: Vec<u32>,
}

/// What a search reuses from one query to the next (no allocation once grown).
#[derive(Debug, Clone, Default)]
pub struct SearchScratch {
    /// The query, padded as the boxes are.
    padded: Vec<f32>,
    /// Leaves compared so far (what the boxes did not spare), for measurements.
    pub leaves: usize,
}

impl SearchIndex {
    /// The index of `features` (`rows × dim`, row-major).
    pub fn new(features: &[f32], dim: usize) -> SearchIndex {
        assert!(dim > 0 && features.len().is_multiple_of(dim));
        let rows = features.len() / dim;
        assert!(rows < u32::MAX as usize);
        let nleaves = rows.div_ceil(LEAF);
        let mut order: Vec<u32> = (0..rows as u32).collect();
        kd_order(features, dim, &mut order);
        let dims = widest_first(features, dim);
        let mut leaves = vec![0f32; nleaves * dim * LEAF];
        for b in 0..nleaves {
            for r in 0..LEAF {
                let row = order[(b * LEAF + r).min(rows - 1)] as usize;
                for (d, &from) in dims.iter().enumerate() {
                    leaves[(b * dim + d) * LEAF + r] = features[row * dim + from as usize];
                }
            }
        }
        let pad = dim.next_multiple_of(8);
        let mut level0 = vec![0f32; nleaves * 2 * pad];
        for b in 0..nleaves {
            let bx = &mut level0[b * 2 * pad..(b + 1) * 2 * pad];
            for d in 0..dim {
                let col = &leaves[(b * dim + d) * LEAF..(b * dim + d + 1) * LEAF];
                bx[d] = col.iter().copied().fold(f32::INFINITY, f32::min);
                bx[pad + d] = col.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            }
        }
        let merge = |inner: &[f32]| -> Vec<f32> {
            let mut out = Vec::new();
            for group in inner.chunks(FAN * 2 * pad) {
                let mut lo = vec![f32::INFINITY; pad];
                let mut hi = vec![f32::NEG_INFINITY; pad];
                for bx in group.chunks_exact(2 * pad) {
                    for d in 0..pad {
                        lo[d] = lo[d].min(bx[d]);
                        hi[d] = hi[d].max(bx[pad + d]);
                    }
                }
                out.extend(lo);
                out.extend(hi);
            }
            out
        };
        let mut levels = vec![level0];
        while levels.last().unwrap().len() > FAN * 2 * pad {
            let up = merge(levels.last().unwrap());
            levels.push(up);
        }
        let boxes = levels
            .iter()
            .map(|level| {
                level
                    .chunks_exact(pad)
                    .enumerate()
                    .flat_map(|(half, values)| {
                        let upper = half % 2 == 1;
                        values.iter().map(move |&v| half_outward(v, upper))
                    })
                    .collect()
            })
            .collect();
        SearchIndex {
            dim,
            rows,
            leaves,
            order,
            boxes,
            pad,
            dims,
        }
    }

    /// `query` in the stored order of the features, padded with zeros to the boxes'.
    fn arrange(&self, query: &[f32], padded: &mut Vec<f32>) {
        assert_eq!(query.len(), self.dim, "a query has one value a feature");
        padded.clear();
        padded.extend(self.dims.iter().map(|&d| query[d as usize]));
        padded.resize(self.pad, 0.0);
    }

    /// The `k` rows nearest `query` into `out` (squared distance, row), nearest first.
    pub fn nearest(
        &self,
        query: &[f32],
        k: usize,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.nearest_within(query, k, f32::INFINITY, scratch, out)
    }

    /// [`Self::nearest`] among the rows nearer than `limit` (a squared distance): what
    /// a controller asks with the cost of going on in the clip it plays (Holden's
    /// search starts from it), so that only better rows are looked for. Fewer than `k`
    /// when fewer are nearer.
    pub fn nearest_within(
        &self,
        query: &[f32],
        k: usize,
        limit: f32,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.arrange(query, &mut scratch.padded);
        out.clear();
        if k == 0 || self.rows == 0 {
            return;
        }
        let top = self.boxes.len();
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx512() {
            // SAFETY: the processor has AVX-512 F, AVX2 and FMA (checked just above).
            return unsafe { self.visit_avx512(top, 0, k, limit, scratch, out) };
        } else if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.visit_avx2(top, 0, k, limit, scratch, out) };
        }
        self.visit::<PORTABLE>(top, 0, k, limit, scratch, out)
    }

    /// Every row compared (the leaves' vector loop without the boxes): the brute
    /// force the search must agree with, and what it is measured against.
    pub fn nearest_brute(
        &self,
        query: &[f32],
        k: usize,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.arrange(query, &mut scratch.padded);
        out.clear();
        if k == 0 || self.rows == 0 {
            return;
        }
        let query = &scratch.padded[..self.dim];
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx512() {
            // SAFETY: the processor has AVX-512 F, AVX2 and FMA (checked just above).
            return unsafe { self.brute_avx512(query, k, out) };
        } else if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.brute_avx2(query, k, out) };
        }
        self.brute_with::<PORTABLE>(query, k, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn brute_avx2(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        self.brute_with::<AVX2>(query, k, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn brute_avx512(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        self.brute_with::<AVX512>(query, k, out)
    }

    #[inline(always)]
    fn brute_with<const ISA: u8>(&self, query: &[f32], k: usize, out: &mut Vec<(f32, usize)>) {
        for leaf in 0..self.leaves.len() / (self.dim * LEAF) {
            self.scan_leaf::<ISA>(leaf, query, k, f32::INFINITY, out);
        }
    }

    /// Box `i` of `level` (level 0: the leaves; `boxes.len()`: the whole index): its
    /// children nearest first, until one is bound to be no better.
    #[inline(always)]
    fn visit<const ISA: u8>(
        &self,
        level: usize,
        i: usize,
        k: usize,
        limit: f32,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        let pad = self.pad;
        let below = &self.boxes[level - 1];
        let n = below.len() / (2 * pad);
        let first = if level == self.boxes.len() {
            0
        } else {
            i * FAN
        };
        let last = if level == self.boxes.len() {
            n
        } else {
            ((i + 1) * FAN).min(n)
        };
        let m = last - first;
        let bounds = self.bounds::<ISA>(below, first, m, &scratch.padded);
        // The children least bound first, ties by the lower child: bounds are not
        // negative, so their bits order as they do, and a key is the bound's bits
        // over the child's number, sorted by a network (no branch to mispredict).
        let mut keys = [u64::MAX; FAN];
        for j in 0..m {
            keys[j] = (bounds[j].to_bits() as u64) << 32 | (first + j) as u64;
        }
        for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
            let (x, y) = (keys[a], keys[b]);
            keys[a] = x.min(y);
            keys[b] = x.max(y);
        }
        let kids = keys.map(|key| (f32::from_bits((key >> 32) as u32), key as u32));
        // Ask memory now for every child that may be visited (the search's time is
        // memory's: the first child's subtree hides the others' latency).
        let w = worst(out, k, limit);
        for &(b, c) in &kids[..m] {
            if b > w {
                break;
            }
            let c = c as usize;
            if level == 1 {
                let leaf = self.dim * LEAF;
                crate::memory::prefetch(&self.leaves[c * leaf..(c + 1) * leaf]);
            } else {
                let group = &self.boxes[level - 2];
                let span = FAN * 2 * pad;
                crate::memory::prefetch(&group[c * span..((c + 1) * span).min(group.len())]);
            }
        }
        for &(b, c) in &kids[..m] {
            if b > worst(out, k, limit) {
                break;
            }
            if level == 1 {
                scratch.leaves += 1;
                self.scan_leaf::<ISA>(c as usize, &scratch.padded[..self.dim], k, limit, out);
            } else {
                self.visit_deeper::<ISA>(level - 1, c as usize, k, limit, scratch, out);
            }
        }
    }

    /// [`Self::visit`] one level down (not inlined: it recurses).
    #[inline(never)]
    fn visit_deeper<const ISA: u8>(
        &self,
        level: usize,
        i: usize,
        k: usize,
        limit: f32,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        #[cfg(target_arch = "x86_64")]
        match ISA {
            // SAFETY: ISA is only AVX512 (AVX2) on the path that checked for it.
            AVX512 => return unsafe { self.visit_avx512(level, i, k, limit, scratch, out) },
            AVX2 => return unsafe { self.visit_avx2(level, i, k, limit, scratch, out) },
            _ => {}
        }
        self.visit::<PORTABLE>(level, i, k, limit, scratch, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn visit_avx512(
        &self,
        level: usize,
        i: usize,
        k: usize,
        limit: f32,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.visit::<AVX512>(level, i, k, limit, scratch, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn visit_avx2(
        &self,
        level: usize,
        i: usize,
        k: usize,
        limit: f32,
        scratch: &mut SearchScratch,
        out: &mut Vec<(f32, usize)>,
    ) {
        self.visit::<AVX2>(level, i, k, limit, scratch, out)
    }

    /// The lower bounds of the `m` (at most [`FAN`]) boxes from `first` of `boxes`.
    #[inline(always)]
    fn bounds<const ISA: u8>(
        &self,
        boxes: &[u16],
        first: usize,
        m: usize,
        q: &[f32],
    ) -> [f32; FAN] {
        let span = 2 * self.pad;
        let boxes = &boxes[first * span..(first + m) * span];
        #[cfg(target_arch = "x86_64")]
        if ISA == AVX512 {
            // SAFETY: only on the path that checked for AVX-512 F; `m` whole boxes of
            // `2 q.len()` values, a multiple of 8.
            return unsafe { bounds_avx512(boxes, m, q) };
        }
        let mut out = [f32::INFINITY; FAN];
        for (b, bx) in out.iter_mut().zip(boxes.chunks_exact(span)) {
            *b = self.bound::<ISA>(bx, q);
        }
        out
    }

    /// A box's lower bound for the (padded) query `q`.
    #[inline(always)]
    fn bound<const ISA: u8>(&self, bx: &[u16], q: &[f32]) -> f32 {
        // SAFETY: ISA is only AVX2 on the path that checked for it; the box has
        // `2 q.len()` values, a multiple of 8.
        #[cfg(target_arch = "x86_64")]
        if ISA == AVX2 {
            return unsafe { bound_avx2(bx, q) };
        }
        let (lo, hi) = bx.split_at(q.len());
        let value = |bits: u16| half::f16::from_bits(bits).to_f32();
        let mut acc = [0f32; 8];
        for d in 0..q.len() {
            let e = positive(value(lo[d]) - q[d]) + positive(q[d] - value(hi[d]));
            acc[d % 8] += e * e;
        }
        acc.iter().sum()
    }

    /// The 16 rows of `leaf` against `q`, kept where they beat the k-th best.
    #[inline(always)]
    fn scan_leaf<const ISA: u8>(
        &self,
        leaf: usize,
        q: &[f32],
        k: usize,
        limit: f32,
        out: &mut Vec<(f32, usize)>,
    ) {
        let dim = self.dim;
        let cols = &self.leaves[leaf * dim * LEAF..(leaf + 1) * dim * LEAF];
        let w = worst(out, k, limit);
        let mut acc = [0f32; LEAF];
        #[cfg(target_arch = "x86_64")]
        if ISA == AVX512 {
            // SAFETY: only on the path that checked for AVX-512 F.
            if unsafe { leaf_avx512(cols, q, w, &mut acc) } {
                return;
            }
        }
        if ISA != AVX512 {
            for (part, qs) in cols.chunks(CHECK * LEAF).zip(q.chunks(CHECK)) {
                for (col, &qd) in part.chunks_exact(LEAF).zip(qs) {
                    for r in 0..LEAF {
                        let e = col[r] - qd;
                        acc[r] = if ISA == AVX2 {
                            e.mul_add(e, acc[r])
                        } else {
                            acc[r] + e * e
                        };
                    }
                }
                // Partial sums only grow (squares added, rounded to nearest).
                if acc.iter().all(|&d| d > w) {
                    return;
                }
            }
        }
        let first = leaf * LEAF;
        for (r, &d) in acc.iter().enumerate() {
            let slot = first + r;
            if slot >= self.rows {
                break;
            }
            let row = self.order[slot] as usize;
            if better(out, k, d, row, limit) {
                insert(out, k, d, row);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
#[inline]
unsafe fn bound_avx2(bx: &[u16], q: &[f32]) -> f32 {
    use std::arch::x86_64::*;
    let n = q.len();
    debug_assert!(n.is_multiple_of(8) && bx.len() == 2 * n);
    let (lo, hi, qp) = (bx.as_ptr(), bx.as_ptr().add(n), q.as_ptr());
    // Eight half-precision values from `p` as floats.
    let load = |p: *const u16| _mm256_cvtph_ps(_mm_loadu_si128(p.cast()));
    let zero = _mm256_setzero_ps();
    let mut acc = zero;
    for c in (0..n).step_by(8) {
        let v = _mm256_loadu_ps(qp.add(c));
        let below = _mm256_max_ps(_mm256_sub_ps(load(lo.add(c)), v), zero);
        let above = _mm256_max_ps(_mm256_sub_ps(v, load(hi.add(c))), zero);
        let e = _mm256_add_ps(below, above);
        acc = _mm256_fmadd_ps(e, e, acc);
    }
    let h = _mm_add_ps(_mm256_castps256_ps128(acc), _mm256_extractf128_ps::<1>(acc));
    let h = _mm_add_ps(h, _mm_movehl_ps(h, h));
    _mm_cvtss_f32(_mm_add_ss(h, _mm_movehdup_ps(h)))
}

/// [`bound_avx2`] for `m` (1 to [`FAN`]) boxes side by side, sixteen values at a
/// time (and eight for the rest): the boxes' sums are independent chains, so the
/// processor runs them together. Past `m` the bounds are infinite.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma,f16c")]
#[inline]
unsafe fn bounds_avx512(boxes: &[u16], m: usize, q: &[f32]) -> [f32; FAN] {
    use std::arch::x86_64::*;
    let n = q.len();
    debug_assert!(n.is_multiple_of(8) && (1..=FAN).contains(&m) && boxes.len() == 2 * n * m);
    // Children past `m` repeat the last one (their bounds are dropped).
    let at = |j: usize| boxes.as_ptr().add(2 * n * j.min(m - 1));
    let bx = [at(0), at(1), at(2), at(3)];
    let qp = q.as_ptr();
    let load = |p: *const u16| _mm512_cvtph_ps(_mm256_loadu_si256(p.cast()));
    let zero = _mm512_setzero_ps();
    let mut acc = [zero; FAN];
    let mut c = 0;
    while c + 16 <= n {
        let v = _mm512_loadu_ps(qp.add(c));
        for j in 0..FAN {
            let below = _mm512_max_ps(_mm512_sub_ps(load(bx[j].add(c)), v), zero);
            let above = _mm512_max_ps(_mm512_sub_ps(v, load(bx[j].add(n + c))), zero);
            let e = _mm512_add_ps(below, above);
            acc[j] = _mm512_fmadd_ps(e, e, acc[j]);
        }
        c += 16;
    }
    if c < n {
        // The last eight (n is a multiple of 8), in the low half of the sums.
        let load8 =
            |p: *const u16| _mm512_castps256_ps512(_mm256_cvtph_ps(_mm_loadu_si128(p.cast())));
        let v = _mm512_castps256_ps512(_mm256_loadu_ps(qp.add(c)));
        for j in 0..FAN {
            let below = _mm512_max_ps(_mm512_sub_ps(load8(bx[j].add(c)), v), zero);
            let above = _mm512_max_ps(_mm512_sub_ps(v, load8(bx[j].add(n + c))), zero);
            let e = _mm512_add_ps(below, above);
            acc[j] = _mm512_mask3_fmadd_ps(e, e, acc[j], 0x00ff);
        }
    }
    let mut out = [f32::INFINITY; FAN];
    for j in 0..m {
        out[j] = _mm512_reduce_add_ps(acc[j]);
    }
    out
}

/// A leaf's 16 squared distances to `q` into `acc` (values of a leaf: `dim` columns
/// of 16); true when all exceed `worst`, so that none is looked at. Even and odd
/// values go to two sums (two chains of multiply-adds, not one twice as long), added
/// every [`CHECK`] values to compare: each sum only grows, and so does their rounded
/// total, so a leaf left early would have been left at the end.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn leaf_avx512(cols: &[f32], q: &[f32], worst: f32, acc: &mut [f32; LEAF]) -> bool {
    use std::arch::x86_64::*;
    let dim = q.len();
    debug_assert!(cols.len() == dim * LEAF);
    let e = |d: usize| {
        _mm512_sub_ps(
            _mm512_loadu_ps(cols.as_ptr().add(d * LEAF)),
            _mm512_set1_ps(*q.get_unchecked(d)),
        )
    };
    let w = _mm512_set1_ps(worst);
    let (mut even, mut odd) = (_mm512_setzero_ps(), _mm512_setzero_ps());
    let mut d = 0;
    loop {
        let end = (d + CHECK).min(dim);
        while d + 2 <= end {
            let (a, b) = (e(d), e(d + 1));
            even = _mm512_fmadd_ps(a, a, even);
            odd = _mm512_fmadd_ps(b, b, odd);
            d += 2;
        }
        if d < end {
            let a = e(d);
            even = _mm512_fmadd_ps(a, a, even);
            d += 1;
        }
        let sum = _mm512_add_ps(even, odd);
        let none = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(sum, w) == 0;
        if d == dim {
            _mm512_storeu_ps(acc.as_mut_ptr(), sum);
            return none;
        }
        if none {
            return true;
        }
    }
}

/// The features in order of their spread over the rows (variance, widest first).
fn widest_first(features: &[f32], dim: usize) -> Vec<u32> {
    let rows = (features.len() / dim).max(1) as f64;
    let (mut sum, mut squares) = (vec![0f64; dim], vec![0f64; dim]);
    for row in features.chunks_exact(dim) {
        for (d, &v) in row.iter().enumerate() {
            sum[d] += v as f64;
            squares[d] += v as f64 * v as f64;
        }
    }
    let spread: Vec<f64> = (0..dim)
        .map(|d| squares[d] / rows - (sum[d] / rows).powi(2))
        .collect();
    let mut dims: Vec<u32> = (0..dim as u32).collect();
    dims.sort_by(|&a, &b| spread[b as usize].total_cmp(&spread[a as usize]));
    dims
}

/// `order` (rows) rearranged in the order of a k-d tree's leaves: each range split at
/// the median of its widest value, the left part a whole number of leaves.
fn kd_order(features: &[f32], dim: usize, order: &mut [u32]) {
    if order.len() <= LEAF {
        return;
    }
    let value = |r: u32, d: usize| features[r as usize * dim + d];
    let widest = (0..dim)
        .map(|d| {
            let (lo, hi) = order
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &r| {
                    (lo.min(value(r, d)), hi.max(value(r, d)))
                });
            (hi - lo, d)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(0, |w| w.1);
    let left = order.len().div_ceil(LEAF) / 2 * LEAF;
    order.select_nth_unstable_by(left, |&a, &b| value(a, widest).total_cmp(&value(b, widest)));
    let (a, b) = order.split_at_mut(left);
    kd_order(features, dim, a);
    kd_order(features, dim, b);
}

/// `v` in half precision (its bits), rounded down (`up`: up) where it is not exact:
/// a box's low and high ends so that it still holds what it held.
fn half_outward(v: f32, up: bool) -> u16 {
    use half::f16;
    let h = f16::from_f32(v);
    let back = h.to_f32();
    if back == v || v.is_nan() {
        return h.to_bits();
    }
    let bits = h.to_bits();
    // One half-precision step up or down (through zero's two signs).
    let step = |b: u16, toward_up: bool| -> u16 {
        match (b, toward_up) {
            (0x0000, false) => 0x8001,
            (0x8000, true) => 0x0001,
            (b, true) if b & 0x8000 != 0 => b - 1,
            (b, true) => b + 1,
            (b, false) if b & 0x8000 != 0 => b + 1,
            (b, false) => b - 1,
        }
    };
    match (up, back < v) {
        (true, true) => step(bits, true),
        (false, false) => step(bits, false),
        _ => bits,
    }
}

/// `max(x, 0)` as one vector instruction (NaN never reaches here: rows are finite).
#[inline(always)]
fn positive(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

#[inline(always)]
fn worst(out: &[(f32, usize)], k: usize, limit: f32) -> f32 {
    if out.len() < k {
        limit
    } else {
        out[k - 1].0.min(limit)
    }
}

#[inline(always)]
fn better(out: &[(f32, usize)], k: usize, d: f32, row: usize, limit: f32) -> bool {
    d < limit
        && (out.len() < k || {
            let (wd, wr) = out[k - 1];
            d < wd || (d == wd && row < wr)
        })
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
    fn half_precision_ends_hold_the_value() {
        let mut x = 7u32;
        let mut values = vec![
            0.0, -0.0, 1.0, -1.0, 1e-9, -1e-9, 7e-6, 65504.0, 1e5, -1e5, 3.4e38,
        ];
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            // Any sign, exponents from 2^-30 to 2^20.
            let e = (x % 50) as i32 - 30;
            values.push(
                f32::from_bits(x >> 9 | 0x3f80_0000)
                    * 2f32.powi(e)
                    * if x & 1 == 0 { 1.0 } else { -1.0 },
            );
        }
        for v in values {
            let (lo, hi) = (
                half::f16::from_bits(half_outward(v, false)).to_f32(),
                half::f16::from_bits(half_outward(v, true)).to_f32(),
            );
            assert!(lo <= v && v <= hi, "{v}: {lo} {hi}");
            // At most one half-precision step apart (none when v is one).
            let nearest = half::f16::from_f32(v).to_f32();
            assert!(lo == nearest || hi == nearest, "{v}: {lo} {hi} {nearest}");
        }
    }

    #[test]
    fn agrees_with_a_plain_scan_on_random_rows() {
        let mut s = 99u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        // Dimensions whose padding is eight values (3, 5, 8), sixteen and eight
        // (20), whole sixteens (27, 41).
        for (rows, dim) in [
            (1, 3),
            (15, 5),
            (17, 27),
            (1000, 27),
            (5000, 8),
            (3000, 20),
            (700, 41),
        ] {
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
                    index.nearest_brute(&q, k, &mut scratch, &mut brute);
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
                    // Within a limit (between two rows' distances: at a row's own
                    // distance rounding decides): the rows nearer, in the same order.
                    let m = (k / 2).min(naive.len() - 1);
                    let next = naive.get(m + 1).map_or(naive[m].0 + 1.0, |n| n.0);
                    let limit = ((naive[m].0 + next) / 2.0) as f32;
                    let mut within = Vec::new();
                    index.nearest_within(&q, k, limit, &mut scratch, &mut within);
                    let want: Vec<_> = brute.iter().copied().filter(|&(d, _)| d < limit).collect();
                    assert_eq!(within, want);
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
