//! The windowed point-cloud distance between frames (Kovar et al. 2002, §3.1): for a
//! transition from frame `i` of one clip to frame `j` of another, the joint positions
//! of frames `i .. i+k` against those of `j-k+1 ..= j`, the second cloud laid on the
//! first by the best turn and floor shift ([`super::align`]); the root mean square
//! distance after it, in the clips' units.
//!
//! Every sum the closed form needs is a sum over the window of per-frame-pair sums,
//! `P(f, g) = Σ_joints (x_f x_g + z_f z_g)`, `Q(f, g) = Σ (x_f z_g - z_f x_g)`,
//! `Y(f, g) = Σ y_f y_g`: with `X`, `Z`, `Y` the frames' coordinates a row each,
//! `[P Q] = [X Z] [[X Z]; [Z -X]]ᵀ` and `Y = Y Yᵀ` are matrix products (faer's
//! kernels), and each window pair adds `k` of them along a diagonal. Each clip's
//! positions are taken about its own mean point on the floor: a shift the same for a
//! whole window changes no distance (the alignment takes it away), and the sums stay
//! small enough for f32 (a clip that walks 40 m is within 20 m of its mean). The
//! matrix is computed in blocks of window starts × window ends (tiles on all cores;
//! on a Dask cluster, blocks on its workers, [`WindowFrames::block`]). All joints
//! weigh the same, and so do the window's frames.

use super::MotionError;
use crate::clip::Clip;
use glam::Vec3;

/// Distances between the windows of a set of clips (frames numbered one clip after
/// the other).
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    /// Frames in all, and the window.
    pub frames: usize,
    pub window: usize,
    /// Where each clip's frames start, and the end (`clips + 1` entries).
    pub starts: Vec<usize>,
    /// `d[i * frames + j]`: from the window starting at `i` to the window ending at
    /// `j`; NaN where a window would leave its clip.
    pub d: Vec<f32>,
    /// Every joint's model position at every frame (`frames × joints`), what the
    /// distances were computed from (transitions are aligned on them).
    pub positions: Vec<Vec3>,
}

/// Every joint's model position at every frame of `clips`, one clip after the other.
pub fn positions(clips: &[Clip]) -> Result<Vec<Vec3>, MotionError> {
    let mut out = Vec::new();
    for c in clips {
        let start = out.len();
        out.resize(start + c.num_frames() * c.num_joints(), Vec3::ZERO);
        c.world_positions(0..c.num_frames(), &mut out[start..])?;
    }
    Ok(out)
}

/// What a matrix of `clips` (one skeleton, each a window `k` long) is computed from:
/// every joint's model position at every frame, clip after clip, and where each clip
/// starts (the end last).
pub fn window_positions(clips: &[Clip], k: usize) -> Result<(Vec<Vec3>, Vec<usize>), MotionError> {
    check(clips, k)?;
    let mut starts = vec![0];
    for c in clips {
        starts.push(starts.last().unwrap() + c.num_frames());
    }
    Ok((positions(clips)?, starts))
}

/// What the distances of any block of the matrix are computed from: each frame's
/// coordinates (about its clip's floor mean) as the rows of the products, and each
/// window's sums.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowFrames {
    pub frames: usize,
    pub joints: usize,
    pub window: usize,
    pub starts: Vec<usize>,
    /// Distinct points a frame: joints that share a point in every frame (a zero
    /// offset and no translation: CMU's hip, shoulder and finger joints, 10 of 38)
    /// are one point weighing their number, the same sums from fewer products.
    points: usize,
    /// A row a frame: `[x; D] [z; D]`, and `[y; D]` (the products' `[z; D] [-x; D]`
    /// rows are made from the first for each block), each point scaled by the square
    /// root of its weight.
    xz: Vec<f32>,
    y: Vec<f32>,
    /// Window starting at `i` (a window leaving) and window ending at `j` (one
    /// arriving): `Σ|p|² - W|p̄|²` and the mean x and z; NaN where it leaves its clip.
    leaving: Vec<[f32; 3]>,
    /// The arriving windows' three values, each its own array (read eight at a time).
    arriving: [Vec<f32>; 3],
}

/// The buffers of [`WindowFrames::block_into`], kept from one block to the next.
#[derive(Debug, Clone, Default)]
pub struct BlockScratch {
    pq: Vec<f32>,
    yy: Vec<f32>,
    rhs: Vec<f32>,
    bases: Vec<(usize, usize, usize)>,
}

/// Rows of window starts a tile (the products of a tile stay in the caches' reach).
const TILE: usize = 64;
/// Columns a block (with TILE rows, the block's products take about 0.9 MB).
const COLS: usize = 1024;

impl WindowFrames {
    /// From `positions` (`frames × joints`, clip after clip, clips starting at
    /// `starts`, the last entry the end) and the window `k`.
    pub fn new(positions: &[Vec3], joints: usize, starts: &[usize], k: usize) -> WindowFrames {
        let n = *starts.last().unwrap_or(&0);
        assert_eq!(positions.len(), n * joints, "a position a joint a frame");
        let j = joints;
        let groups = shared_points(positions, j, n);
        let dp = groups.len();
        let (mut xz, mut y) = (vec![0f32; n * 2 * dp], vec![0f32; n * dp]);
        // Per-frame sums (f64), and their running totals for window sums.
        let (mut sx, mut sz, mut sq) = (vec![0f64; n + 1], vec![0f64; n + 1], vec![0f64; n + 1]);
        for c in 0..starts.len() - 1 {
            let frames = starts[c]..starts[c + 1];
            let pts = &positions[frames.start * j..frames.end * j];
            let count = pts.len().max(1) as f64;
            let mx = pts.iter().map(|p| p.x as f64).sum::<f64>() / count;
            let mz = pts.iter().map(|p| p.z as f64).sum::<f64>() / count;
            for f in frames {
                let (mut ax, mut az, mut aq) = (0f64, 0f64, 0f64);
                for (d, &(q, weight)) in groups.iter().enumerate() {
                    let p = positions[f * j + q];
                    let (px, pz) = (p.x as f64 - mx, p.z as f64 - mz);
                    let scale = (weight as f64).sqrt();
                    xz[f * 2 * dp + d] = (px * scale) as f32;
                    xz[f * 2 * dp + dp + d] = (pz * scale) as f32;
                    y[f * dp + d] = (p.y as f64 * scale) as f32;
                }
                for q in 0..j {
                    let p = positions[f * j + q];
                    let (px, pz) = ((p.x as f64 - mx) as f32, (p.z as f64 - mz) as f32);
                    ax += px as f64;
                    az += pz as f64;
                    aq += (px as f64).powi(2) + (pz as f64).powi(2) + (p.y as f64).powi(2);
                }
                sx[f + 1] = sx[f] + ax;
                sz[f + 1] = sz[f] + az;
                sq[f + 1] = sq[f] + aq;
            }
        }
        let w = (k * j) as f64;
        // The sums of frames a..b: Σ|p|² - W|p̄|² and the means.
        let window = |a: usize, b: usize| -> [f32; 3] {
            let (x, z) = ((sx[b] - sx[a]) / w, (sz[b] - sz[a]) / w);
            [
                ((sq[b] - sq[a]) - w * (x * x + z * z)) as f32,
                x as f32,
                z as f32,
            ]
        };
        let leaving = (0..n)
            .map(|i| {
                if super::window_leaves(starts, k, i) {
                    window(i, i + k)
                } else {
                    [f32::NAN; 3]
                }
            })
            .collect();
        let arriving: Vec<[f32; 3]> = (0..n)
            .map(|e| {
                if super::window_arrives(starts, k, e) {
                    window(e + 1 - k, e + 1)
                } else {
                    [f32::NAN; 3]
                }
            })
            .collect();
        let arriving = [0, 1, 2].map(|v| arriving.iter().map(|a| a[v]).collect());
        WindowFrames {
            frames: n,
            joints: j,
            window: k,
            starts: starts.to_vec(),
            points: dp,
            xz,
            y,
            leaving,
            arriving,
        }
    }

    /// The distances from the windows starting at `rows` to those ending at `cols`
    /// into `out` (`rows.len() × cols.len()`, row-major), on one thread.
    pub fn block(
        &self,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        out: &mut [f32],
    ) {
        assert_eq!(out.len(), rows.len() * cols.len());
        let width = cols.len();
        self.block_into(rows, cols, out, width, &mut BlockScratch::default());
    }

    /// [`Self::block`] into rows `stride` apart, reusing `scratch`.
    pub fn block_into(
        &self,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        out: &mut [f32],
        stride: usize,
        scratch: &mut BlockScratch,
    ) {
        let n = self.frames;
        assert!(rows.end <= n && cols.end <= n && rows.start <= rows.end && cols.start <= cols.end);
        assert!(
            stride >= cols.len() && out.len() >= rows.len().saturating_sub(1) * stride + cols.len()
        );
        // SAFETY: the rows lie inside `out` (asserted), and `out` is this call's alone.
        unsafe { self.block_raw(rows, cols, out.as_mut_ptr(), stride, scratch) }
    }

    /// [`Self::block_into`] into rows of a matrix others write too (its own rows of
    /// the whole distance matrix, straight: no block copied in afterwards).
    ///
    /// # Safety
    /// `out + r * stride` is writable for `cols.len()` floats for each row `r` of the
    /// block, and nothing else touches those meanwhile; the ranges are as
    /// [`Self::block_into`] asserts.
    unsafe fn block_raw(
        &self,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        out: *mut f32,
        stride: usize,
        scratch: &mut BlockScratch,
    ) {
        if rows.is_empty() || cols.is_empty() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.block_avx2(rows, cols, out, stride, scratch) };
        }
        unsafe { self.block_with(rows, cols, out, stride, scratch) }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn block_avx2(
        &self,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        out: *mut f32,
        stride: usize,
        scratch: &mut BlockScratch,
    ) {
        unsafe { self.block_with(rows, cols, out, stride, scratch) }
    }

    /// Safety: as [`Self::block_raw`].
    #[inline(always)]
    unsafe fn block_with(
        &self,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        out: *mut f32,
        stride: usize,
        scratch: &mut BlockScratch,
    ) {
        let (n, j, k) = (self.frames, self.points, self.window);
        // The frames the windows touch.
        let fr = rows.start..(rows.end + k - 1).min(n);
        let fc = cols.start.saturating_sub(k - 1)..cols.end;
        let (nr, nc) = (fr.len(), fc.len());
        // [P Q] (nr × 2 nc) and Y (nr × nc).
        let BlockScratch { pq, yy, rhs, bases } = scratch;
        pq.resize(nr * 2 * nc, 0.0);
        yy.resize(nr * nc, 0.0);
        rhs.clear();
        rhs.extend_from_slice(&self.xz[fc.start * 2 * j..fc.end * 2 * j]);
        for row in self.xz[fc.start * 2 * j..fc.end * 2 * j].chunks_exact(2 * j) {
            let (x, z) = row.split_at(j);
            rhs.extend_from_slice(z);
            rhs.extend(x.iter().map(|v| -v));
        }
        product(&self.xz[fr.start * 2 * j..fr.end * 2 * j], rhs, 2 * j, pq);
        product(
            &self.y[fr.start * j..fr.end * j],
            &self.y[fc.start * j..fc.end * j],
            j,
            yy,
        );
        let w = (k * self.joints) as f32;
        let width = cols.len();
        // Column c is the window ending at e = cols.start + c: its m-th frame is
        // e + 1 - k + m, at index c + off_m in the block's frames, off_m = off_0 + m.
        // Columns before `c_lo` would start before frame 0: not windows (NaN).
        let off0 = (cols.start + 1) as isize - (k + fc.start) as isize;
        let c_lo = ((-off0).max(0) as usize).min(width);
        let (eb, bx, bz) = (
            &self.arriving[0][cols.clone()],
            &self.arriving[1][cols.clone()],
            &self.arriving[2][cols.clone()],
        );
        for (r, i) in rows.clone().enumerate() {
            // SAFETY: row r of the block is the caller's (block_raw's contract).
            let row = unsafe { std::slice::from_raw_parts_mut(out.add(r * stride), width) };
            let [ea, ax, az] = self.leaving[i];
            if ea.is_nan() {
                row.fill(f32::NAN);
                continue;
            }
            row[..c_lo].fill(f32::NAN);
            // Where each of the k frames' rows of P, Q and Y starts for column 0.
            bases.clear();
            bases.extend((0..k).map(|m| {
                let fi = i - fr.start + m;
                let g = (off0 + m as isize) as usize;
                (fi * 2 * nc + g, fi * 2 * nc + nc + g, fi * nc + g)
            }));
            let one = |c: usize| {
                let (mut sp, mut sq, mut sy) = (0f32, 0f32, 0f32);
                for &(a, b, y) in bases.iter() {
                    sp += pq[a + c];
                    sq += pq[b + c];
                    sy += yy[y + c];
                }
                (sp, sq, sy)
            };
            let close = |c: usize, sp: f32, sq: f32, sy: f32| {
                let cc = sp - w * (ax * bx[c] + az * bz[c]);
                let ss = sq - w * (ax * bz[c] - az * bx[c]);
                let d2 = (ea + eb[c] - 2.0 * (sy + (cc * cc + ss * ss).sqrt())) / w;
                // Rounding can take a zero below 0; NaN (eb NaN: the arriving window is
                // not one) stays NaN.
                (if d2 < 0.0 { 0.0 } else { d2 }).sqrt()
            };
            let mut c = c_lo;
            #[cfg(target_arch = "x86_64")]
            if crate::cpu::has_avx2() {
                // SAFETY: AVX2 and FMA are there (checked); every base + column + 8 is
                // inside pq and yy (the block's frames cover every window it reads).
                // (An AVX-512 version timed the same: the sums wait on their loads.)
                c = unsafe { row_avx2(pq, yy, bases, [eb, bx, bz], [ea, ax, az, w], row, c) };
            }
            while c < width {
                let (sp, sq, sy) = one(c);
                row[c] = close(c, sp, sq, sy);
                c += 1;
            }
        }
    }
}

/// Which joints share one point in every frame of `positions` (`frames × joints`):
/// each distinct point's first joint and how many joints are there.
fn shared_points(positions: &[Vec3], joints: usize, frames: usize) -> Vec<(usize, u32)> {
    let mut groups: Vec<(usize, u32)> = Vec::with_capacity(joints);
    for q in 0..joints {
        let same =
            |r: usize| (0..frames).all(|f| positions[f * joints + r] == positions[f * joints + q]);
        match groups.iter_mut().find(|(r, _)| frames > 0 && same(*r)) {
            Some(group) => group.1 += 1,
            None => groups.push((q, 1)),
        }
    }
    groups
}

/// Columns `c_lo..` of one row, eight at a time: the k frames' P, Q and Y summed in
/// registers, then the closed form. Returns the first column left (fewer than 8).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2(
    pq: &[f32],
    yy: &[f32],
    bases: &[(usize, usize, usize)],
    arriving: [&[f32]; 3],
    [ea, ax, az, w]: [f32; 4],
    row: &mut [f32],
    c_lo: usize,
) -> usize {
    use std::arch::x86_64::*;
    let [eb, bx, bz] = arriving;
    let width = row.len();
    let (pp, yp) = (pq.as_ptr(), yy.as_ptr());
    let (wax, waz) = (_mm256_set1_ps(w * ax), _mm256_set1_ps(w * az));
    let (eav, inv_w, two) = (
        _mm256_set1_ps(ea),
        _mm256_set1_ps(1.0 / w),
        _mm256_set1_ps(2.0),
    );
    let zero = _mm256_setzero_ps();
    let mut c = c_lo;
    while c + 8 <= width {
        let (mut sp, mut sq, mut sy) = (zero, zero, zero);
        for &(a, b, y) in bases {
            debug_assert!(a.max(b) + c + 8 <= pq.len() && y + c + 8 <= yy.len());
            sp = _mm256_add_ps(sp, _mm256_loadu_ps(pp.add(a + c)));
            sq = _mm256_add_ps(sq, _mm256_loadu_ps(pp.add(b + c)));
            sy = _mm256_add_ps(sy, _mm256_loadu_ps(yp.add(y + c)));
        }
        let (vx, vz, ve) = (
            _mm256_loadu_ps(bx.as_ptr().add(c)),
            _mm256_loadu_ps(bz.as_ptr().add(c)),
            _mm256_loadu_ps(eb.as_ptr().add(c)),
        );
        // C = P - W(āx b̄x + āz b̄z), S = Q - W(āx b̄z - āz b̄x).
        let cc = _mm256_fnmadd_ps(waz, vz, _mm256_fnmadd_ps(wax, vx, sp));
        let ss = _mm256_fmadd_ps(waz, vx, _mm256_fnmadd_ps(wax, vz, sq));
        let r = _mm256_sqrt_ps(_mm256_fmadd_ps(cc, cc, _mm256_mul_ps(ss, ss)));
        let d2 = _mm256_mul_ps(
            _mm256_fnmadd_ps(two, _mm256_add_ps(sy, r), _mm256_add_ps(eav, ve)),
            inv_w,
        );
        // max(0, d2) keeps a NaN (the second operand is returned when either is).
        let d = _mm256_sqrt_ps(_mm256_max_ps(zero, d2));
        _mm256_storeu_ps(row.as_mut_ptr().add(c), d);
        c += 8;
    }
    c
}

/// [`Metric::Pose`]: `d(i, e) = √(Σ_joints |p_i - p_g|² / J)`, `g = e - k + 1`, NaN
/// where either window leaves its clip; from the products of the positions (about
/// their mean, which changes no difference), tiles on all cores.
fn pose_matrix(pos: &[Vec3], j: usize, starts: &[usize], k: usize) -> Vec<f32> {
    let n = *starts.last().unwrap_or(&0);
    let mean =
        pos.iter().fold(glam::DVec3::ZERO, |a, p| a + p.as_dvec3()) / pos.len().max(1) as f64;
    // f64: without an alignment the positions stay where the clips put them, and the
    // norms' cancellation would swamp small distances in f32.
    let rows: Vec<f64> = pos
        .iter()
        .flat_map(|p| (p.as_dvec3() - mean).to_array())
        .collect();
    let norms: Vec<f64> = rows
        .chunks_exact(3 * j)
        .map(|r| r.iter().map(|v| v * v).sum())
        .collect();
    let mut d = vec![0f32; n * n];
    crate::memory::huge_pages(&mut d);
    crate::parallel::for_each_with(
        d.chunks_mut(TILE * n.max(1)).enumerate(),
        n > TILE,
        Vec::new,
        |g: &mut Vec<f64>, (t, out)| {
            let r = t * TILE..((t + 1) * TILE).min(n);
            g.resize(r.len() * n, 0.0);
            product(&rows[r.start * 3 * j..r.end * 3 * j], &rows, 3 * j, g);
            for (a, i) in r.enumerate() {
                let row = &mut out[a * n..(a + 1) * n];
                for (e, o) in row.iter_mut().enumerate() {
                    *o = if super::window_leaves(starts, k, i)
                        && super::window_arrives(starts, k, e)
                    {
                        let b = e + 1 - k;
                        let d2 = norms[i] + norms[b] - 2.0 * g[a * n + b];
                        (d2.max(0.0) / j as f64).sqrt() as f32
                    } else {
                        f32::NAN
                    };
                }
            }
        },
    );
    d
}

/// `out = a bᵀ` for row-major `a` (`n × kk`) and `b` (`m × kk`): faer's kernels, one
/// thread (the tiles are the parallel work).
fn product<T: Real>(a: &[T], b: &[T], kk: usize, out: &mut [T]) {
    let (n, m) = (a.len() / kk, b.len() / kk);
    if n == 0 || m == 0 {
        return;
    }
    let a = faer::MatRef::from_row_major_slice(a, n, kk);
    let b = faer::MatRef::from_row_major_slice(b, m, kk);
    let out = faer::MatMut::from_row_major_slice_mut(out, n, m);
    faer::linalg::matmul::matmul(
        out,
        faer::Accum::Replace,
        a,
        b.transpose(),
        T::ONE,
        faer::Par::Seq,
    );
}

/// The two float types the products run in.
trait Real: faer::traits::ComplexField + Copy {
    const ONE: Self;
}
impl Real for f32 {
    const ONE: f32 = 1.0;
}
impl Real for f64 {
    const ONE: f64 = 1.0;
}

/// What the matrix measures between a window leaving and one arriving.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Metric {
    /// The windowed point-cloud distance after the best floor alignment (Kovar).
    #[default]
    Windowed,
    /// The core's plain pose distance ([`crate::pose_distance`]) between the two
    /// windows' first frames, no window and no alignment, as a root mean square over
    /// the joints: for comparison (it counts where the character stands and faces).
    Pose,
}

impl DistanceMatrix {
    /// The distances between all windows of `clips` (one skeleton), window `k` frames.
    pub fn new(clips: &[Clip], k: usize) -> Result<DistanceMatrix, MotionError> {
        Self::with_metric(clips, k, Metric::Windowed)
    }

    /// The matrix by `metric`.
    pub fn with_metric(
        clips: &[Clip],
        k: usize,
        metric: Metric,
    ) -> Result<DistanceMatrix, MotionError> {
        let (pos, starts) = window_positions(clips, k)?;
        let j = clips[0].num_joints();
        if metric == Metric::Pose {
            let d = pose_matrix(&pos, j, &starts, k);
            return Ok(DistanceMatrix {
                frames: pos.len() / j.max(1),
                window: k,
                starts,
                d,
                positions: pos,
            });
        }
        let frames = WindowFrames::new(&pos, j, &starts, k);
        let n = frames.frames;
        // The matrix is symmetric in window starts: d(i, e) = d(e - k + 1, i + k - 1).
        // Each tile of rows computes the columns of windows starting at or after its
        // own first row, and writes each block's entries again, transposed, where
        // the rows below want them (while the block is still in the cache).
        let mut d = vec![0f32; n * n];
        crate::memory::huge_pages(&mut d);
        let shared = Shared(d.as_mut_ptr());
        crate::parallel::for_each_with(
            0..n.div_ceil(TILE),
            n > TILE,
            BlockScratch::default,
            |scratch, t| {
                let rows = t * TILE..((t + 1) * TILE).min(n);
                let c0 = (rows.start + k - 1).min(n);
                for i in rows.clone() {
                    // Entries no other tile writes: windows arriving before frame 0,
                    // and the whole left part of rows whose window leaves the end.
                    let end = if i + k > n { c0 } else { (k - 1).min(c0) };
                    // SAFETY: row i is this tile's, and columns ..c0 of it that no
                    // mirrored block reaches (they start at column k - 1, and none
                    // comes from a window past the end).
                    unsafe { shared.row(i * n, end) }.fill(f32::NAN);
                }
                // Blocks of COLS columns: a block's products stay in the core's cache.
                for c in (c0..n).step_by(COLS) {
                    let cols = c..(c + COLS).min(n);
                    // SAFETY: columns c0.. of this tile's rows are its alone; the
                    // ranges are inside the matrix.
                    unsafe {
                        frames.block_raw(
                            rows.clone(),
                            cols.clone(),
                            shared.0.add(rows.start * n + c),
                            n,
                            scratch,
                        )
                    };
                    // Column e holds d(i, e) = d(e - k + 1, i + k - 1) for the rows
                    // below this tile's (e >= rows.end + k - 1): their entries left of
                    // their own tiles' first computed column; written eight by eight
                    // through registers (one by one, reading down a column, they took
                    // a tenth of the time).
                    let e0 = cols.start.max(rows.end + k - 1);
                    if e0 < cols.end {
                        // SAFETY: the source is this tile's block, just written; row
                        // e - k + 1 >= rows.end is another tile's, and columns
                        // rows.start + k - 1 .. rows.end + k - 1 of it are left of that
                        // tile's first computed column and right of its NaN part: only
                        // this tile writes them.
                        unsafe {
                            crate::math::transpose::transpose_rows(
                                shared.0.add(rows.start * n + e0),
                                n,
                                rows.len(),
                                cols.end - e0,
                                |t| shared.0.add((e0 + t + 1 - k) * n + c0),
                            )
                        };
                    }
                }
            },
        );
        Ok(DistanceMatrix {
            frames: n,
            window: k,
            starts,
            d,
            positions: pos,
        })
    }
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.d[i * self.frames + j]
    }

    /// The clip of global frame `f`, and the frame in it.
    pub fn locate(&self, f: usize) -> (usize, usize) {
        super::locate(&self.starts, f)
    }
}

/// The matrix, shared by the tiles that write disjoint parts of it (see the SAFETY
/// notes where it is used).
struct Shared(*mut f32);
// SAFETY: the tiles write disjoint entries through it; nothing reads an entry another
// tile writes.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}
impl Shared {
    /// The `len` entries from `offset` (a method, so that closures capture the whole
    /// wrapper).
    ///
    /// # Safety
    /// They lie inside the matrix, and no other tile touches them meanwhile.
    #[allow(clippy::mut_from_ref)]
    unsafe fn row(&self, offset: usize, len: usize) -> &mut [f32] {
        unsafe { std::slice::from_raw_parts_mut(self.0.add(offset), len) }
    }
}

/// Clips of one skeleton, each at least a window long.
pub(crate) fn check(clips: &[Clip], k: usize) -> Result<(), MotionError> {
    let first = clips.first().ok_or(MotionError::NoClips)?;
    if k < 2 {
        return Err(MotionError::Window(k));
    }
    for (i, c) in clips.iter().enumerate() {
        if !c.skeleton().same_hierarchy(first.skeleton()) {
            return Err(MotionError::Skeleton(i));
        }
        if c.num_frames() < k + 1 {
            return Err(MotionError::Short {
                clip: i,
                frames: c.num_frames(),
                window: k,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_share_a_point_only_when_they_do_in_every_frame() {
        // Joints 0 and 2 coincide in both frames, 1 and 3 only in the first.
        let p = |x: f32| Vec3::new(x, 1.0, -x);
        let positions = [
            p(0.0),
            p(1.0),
            p(0.0),
            p(1.0),
            p(2.0),
            p(3.0),
            p(2.0),
            p(4.0),
        ];
        assert_eq!(
            shared_points(&positions, 4, 2),
            vec![(0, 2), (1, 1), (3, 1)]
        );
        // The matrix is the one of the points counted once each, with weights: the
        // window sums do not change when a duplicate joint is added.
        let clip_points = |dup: bool| -> Vec<Vec3> {
            (0..30)
                .flat_map(|f| {
                    let t = f as f32 * 0.1;
                    let mut v = vec![Vec3::new(t.sin(), 1.0, t), Vec3::new(t.cos(), 0.5, 2.0 * t)];
                    if dup {
                        v.push(v[0]);
                    }
                    v
                })
                .collect()
        };
        let (one, two) = (clip_points(false), clip_points(true));
        let a = WindowFrames::new(&one, 2, &[0, 30], 4);
        let b = WindowFrames::new(&two, 3, &[0, 30], 4);
        assert_eq!(b.points, 2);
        let (mut da, mut db) = (vec![0f32; 30 * 30], vec![0f32; 30 * 30]);
        a.block(0..30, 0..30, &mut da);
        b.block(0..30, 0..30, &mut db);
        // Each against the plain alignment of its own joints (b weighs joint 0 twice:
        // its distances are not a's).
        for (frames, pts, d) in [(&one, 2, &da), (&two, 3, &db)] {
            for i in 0..27 {
                for e in 3..30 {
                    let g = e - 3;
                    let (_, rms) = super::super::align::align(
                        &frames[i * pts..(i + 4) * pts],
                        &frames[g * pts..(g + 4) * pts],
                    );
                    let got = d[i * 30 + e];
                    // Squared: f32's cancellation leaves ~1e-6 in a zero's square.
                    assert!(
                        (got * got - rms * rms).abs() < 1e-4,
                        "({i}, {e}): {got} vs {rms}"
                    );
                }
            }
        }
    }
}
