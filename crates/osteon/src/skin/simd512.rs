//! The LBS kernel of [`super::lbs`] for processors with AVX-512 (detected at run time;
//! others run the AVX2 kernel of [`super::simd`] or the portable one), and the
//! centre-of-rotation kernel of [`super::cor`] built on the same blocks. Same equations:
//! the blended affine matrix `M = Σ_i w_i M_i`, the position through it, the normal
//! through its cofactor (or `M` itself for rigid palettes), renormalised.
//!
//! Sixteen vertices at a time, and the reason it is faster than eight: a vertex's
//! whole 4x4 blend is one 512-bit register, so each influence costs one load and one
//! fused multiply-add (two of each with 256 bits), and the sixteen blended matrices
//! become twelve registers of one matrix entry for sixteen vertices in 60 shuffles
//! (3.75 a vertex; the AVX2 kernel's two 8x8 transposes take 6):
//!
//! 1. for each group of four vertices, a 4x4 transpose of 128-bit blocks (8
//!    `vshuff32x4`): register `X[g][c]` holds column `c` of vertices `4g..4g+4`;
//! 2. for each column, a 4x4 transpose inside the 128-bit blocks of `X[0..4][c]` (4
//!    `vunpck*ps`, 3 `vunpck*pd`; the w row is never formed): lane `L = 4l + g` of the
//!    result holds vertex `4g + l`.
//!
//! The lanes are thus in the order `π(L) = 4 (L mod 4) + L / 4`, an involution, and
//! the positions and normals are read and written in that same order by the two-source
//! permutes that turn 16 packed 3-vectors into x, y, z registers ([`load_soa3`],
//! [`store_soa3`]), which cost the same for any order. Whole blocks of sixteen only; the
//! vertices left over go to the AVX2 kernel, so that a buffer split in chunks of a
//! multiple of sixteen gives the very same numbers.

#![cfg(target_arch = "x86_64")]

use super::lbs::NormalMode;
use super::{Batch, Out};
use glam::Mat4;
use std::arch::x86_64::*;

/// The vertex at lane `l` of a block (see the module's comment).
const fn lane_vertex(l: usize) -> usize {
    4 * (l % 4) + l / 4
}

/// Permute indices that gather component `comp` of the block's 16 vertices, in lane
/// order, from 48 packed floats: the first from the first 32 floats (two-source
/// permute), then, under `mask`, from the last 16.
const fn gather_indices(comp: usize) -> ([i32; 16], [i32; 16], u16) {
    let (mut lo, mut hi, mut mask) = ([0i32; 16], [0i32; 16], 0u16);
    let mut l = 0;
    while l < 16 {
        let f = 3 * lane_vertex(l) + comp;
        if f < 32 {
            lo[l] = f as i32;
        } else {
            hi[l] = (f - 32) as i32;
            mask |= 1 << l;
        }
        l += 1;
    }
    (lo, hi, mask)
}

/// Permute indices that write floats `16 o .. 16 o + 16` of the packed output from the
/// x, y, z registers: x or y by a two-source permute (16 + lane for y), then z under
/// `mask`.
const fn scatter_indices(o: usize) -> ([i32; 16], [i32; 16], u16) {
    let (mut xy, mut z, mut mask) = ([0i32; 16], [0i32; 16], 0u16);
    let mut i = 0;
    while i < 16 {
        let f = 16 * o + i;
        let (v, comp) = (f / 3, f % 3);
        // The lane holding vertex v: π is its own inverse.
        let lane = lane_vertex(v) as i32;
        match comp {
            0 => xy[i] = lane,
            1 => xy[i] = 16 + lane,
            _ => {
                z[i] = lane;
                mask |= 1 << i;
            }
        }
        i += 1;
    }
    (xy, z, mask)
}

const GATHER: [([i32; 16], [i32; 16], u16); 3] =
    [gather_indices(0), gather_indices(1), gather_indices(2)];
const SCATTER: [([i32; 16], [i32; 16], u16); 3] =
    [scatter_indices(0), scatter_indices(1), scatter_indices(2)];

#[inline(always)]
unsafe fn indices(a: &[i32; 16]) -> __m512i {
    _mm512_loadu_si512(a.as_ptr() as *const __m512i)
}

/// 16 packed 3-vectors (48 floats at `p`) as x, y, z registers in the block's lane
/// order.
#[inline(always)]
unsafe fn load_soa3(p: *const f32) -> [__m512; 3] {
    let (a, b, c) = (
        _mm512_loadu_ps(p),
        _mm512_loadu_ps(p.add(16)),
        _mm512_loadu_ps(p.add(32)),
    );
    [
        gather(a, b, c, &GATHER[0]),
        gather(a, b, c, &GATHER[1]),
        gather(a, b, c, &GATHER[2]),
    ]
}

#[inline(always)]
unsafe fn gather(
    a: __m512,
    b: __m512,
    c: __m512,
    (lo, hi, mask): &([i32; 16], [i32; 16], u16),
) -> __m512 {
    let t = _mm512_permutex2var_ps(a, indices(lo), b);
    _mm512_mask_permutexvar_ps(t, *mask, indices(hi), c)
}

/// The inverse of [`load_soa3`]: x, y, z registers written as 16 packed 3-vectors.
#[inline(always)]
unsafe fn store_soa3(p: *mut f32, v: [__m512; 3]) {
    for (o, (xy, z, mask)) in SCATTER.iter().enumerate() {
        let t = _mm512_permutex2var_ps(v[0], indices(xy), v[1]);
        _mm512_storeu_ps(
            p.add(16 * o),
            _mm512_mask_permutexvar_ps(t, *mask, indices(z), v[2]),
        );
    }
}

/// `(a × b)` of three-vectors held as sixteen lanes a component.
#[inline(always)]
unsafe fn cross(a: &[__m512; 3], b: &[__m512; 3]) -> [__m512; 3] {
    [
        _mm512_fmsub_ps(a[1], b[2], _mm512_mul_ps(a[2], b[1])),
        _mm512_fmsub_ps(a[2], b[0], _mm512_mul_ps(a[0], b[2])),
        _mm512_fmsub_ps(a[0], b[1], _mm512_mul_ps(a[1], b[0])),
    ]
}

/// `v / |v|`, zero for a zero vector: the hardware's reciprocal square root (14 bits)
/// and one Newton step, `y (3 - x y²) / 2`.
#[inline(always)]
unsafe fn normalize(v: [__m512; 3]) -> [__m512; 3] {
    let len2 = _mm512_fmadd_ps(
        v[0],
        v[0],
        _mm512_fmadd_ps(v[1], v[1], _mm512_mul_ps(v[2], v[2])),
    );
    let y = _mm512_rsqrt14_ps(len2);
    let inv = _mm512_mul_ps(
        _mm512_mul_ps(_mm512_set1_ps(0.5), y),
        _mm512_fnmadd_ps(_mm512_mul_ps(len2, y), y, _mm512_set1_ps(3.0)),
    );
    let keep = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(len2, _mm512_set1_ps(f32::MIN_POSITIVE));
    let inv = _mm512_maskz_mov_ps(keep, inv);
    [
        _mm512_mul_ps(v[0], inv),
        _mm512_mul_ps(v[1], inv),
        _mm512_mul_ps(v[2], inv),
    ]
}

/// `a x + b y + c z + d` of 3-vectors held as sixteen lanes a component.
#[inline(always)]
unsafe fn combine(
    a: &[__m512; 3],
    b: &[__m512; 3],
    c: &[__m512; 3],
    p: [__m512; 3],
    d: [__m512; 3],
) -> [__m512; 3] {
    let mut r = d;
    for i in 0..3 {
        r[i] = _mm512_fmadd_ps(
            a[i],
            p[0],
            _mm512_fmadd_ps(b[i], p[1], _mm512_fmadd_ps(c[i], p[2], d[i])),
        );
    }
    r
}

/// Column `c`'s x, y, z for the sixteen vertices of a block, from the 128-bit block
/// transposes `x` (step 2 of the module's comment).
#[inline(always)]
unsafe fn column(x: &[[__m512; 4]; 4], c: usize) -> [__m512; 3] {
    let u0 = _mm512_castps_pd(_mm512_unpacklo_ps(x[0][c], x[1][c]));
    let u1 = _mm512_castps_pd(_mm512_unpackhi_ps(x[0][c], x[1][c]));
    let u2 = _mm512_castps_pd(_mm512_unpacklo_ps(x[2][c], x[3][c]));
    let u3 = _mm512_castps_pd(_mm512_unpackhi_ps(x[2][c], x[3][c]));
    [
        _mm512_castpd_ps(_mm512_unpacklo_pd(u0, u2)),
        _mm512_castpd_ps(_mm512_unpackhi_pd(u0, u2)),
        _mm512_castpd_ps(_mm512_unpacklo_pd(u1, u3)),
    ]
}

/// Column `c`'s bottom entry (the w row) for the sixteen vertices of a block.
#[inline(always)]
unsafe fn bottom(x: &[[__m512; 4]; 4], c: usize) -> __m512 {
    let u1 = _mm512_castps_pd(_mm512_unpackhi_ps(x[0][c], x[1][c]));
    let u3 = _mm512_castps_pd(_mm512_unpackhi_ps(x[2][c], x[3][c]));
    _mm512_castpd_ps(_mm512_unpackhi_pd(u1, u3))
}

/// Where a blend reads its palette entries (16 floats, one register, each).
trait Entries {
    /// The entry of joint `j` for a vertex whose first joint is `j0`.
    unsafe fn entry(&self, j0: usize, j: usize) -> *const f32;
}

/// A plain palette: entry j at 16 j.
struct Plain(*const f32);

impl Entries for Plain {
    #[inline(always)]
    unsafe fn entry(&self, _: usize, j: usize) -> *const f32 {
        self.0.add(j * 16)
    }
}

/// Packed centre-of-rotation entries ([`super::cor::CorPalette`]): the matrix with the
/// joint's rotation quaternion in its unused bottom row, and after the J entries the
/// same with the quaternion negated; `flip[j0 J + j]` is 0 or 16 J floats, so that the
/// quaternion is read in the hemisphere of the vertex's first joint.
struct Flipped {
    m: *const f32,
    flip: *const u32,
    joints: usize,
}

impl Entries for Flipped {
    #[inline(always)]
    unsafe fn entry(&self, j0: usize, j: usize) -> *const f32 {
        self.m
            .add(*self.flip.add(j0 * self.joints + j) as usize + j * 16)
    }
}

/// One vertex's blended entry `Σ_i w_i E_i` (the matrix `Σ_i w_i M_i`, its four
/// columns in one register).
#[inline(always)]
unsafe fn blend<const K: usize, E: Entries>(
    e: &E,
    js: *const u16,
    ws: *const f32,
    k: usize,
) -> __m512 {
    let k = if K == 0 { k } else { K };
    if K == 4 {
        // The four joints in one load, taken apart in registers: loads are what the
        // blend runs short of.
        let q = (js as *const u64).read_unaligned() as usize;
        let j0 = q & 0xffff;
        let col = |j: usize| _mm512_loadu_ps(e.entry(j0, j & 0xffff));
        let mut acc = _mm512_mul_ps(col(q), _mm512_set1_ps(*ws));
        acc = _mm512_fmadd_ps(col(q >> 16), _mm512_set1_ps(*ws.add(1)), acc);
        acc = _mm512_fmadd_ps(col(q >> 32), _mm512_set1_ps(*ws.add(2)), acc);
        return _mm512_fmadd_ps(col(q >> 48), _mm512_set1_ps(*ws.add(3)), acc);
    }
    let j0 = *js as usize;
    let mut acc = _mm512_mul_ps(_mm512_loadu_ps(e.entry(j0, j0)), _mm512_set1_ps(*ws));
    for i in 1..k {
        let col = _mm512_loadu_ps(e.entry(j0, *js.add(i) as usize));
        acc = _mm512_fmadd_ps(col, _mm512_set1_ps(*ws.add(i)), acc);
    }
    acc
}

/// The LBS kernel with AVX-512. Safety: the processor has AVX-512 F, AVX2 and FMA
/// ([`crate::cpu::has_avx512`]), and the batch was checked by `prepare`.
#[target_feature(enable = "avx512f,avx2,fma")]
pub unsafe fn lbs_avx512(palette: &[Mat4], b: &Batch<'_>, out: &mut Out<'_>, mode: NormalMode) {
    let done = match b.k {
        4 => blocks::<4>(palette, b, out, mode),
        _ => blocks::<0>(palette, b, out, mode),
    };
    if done < b.positions.len() {
        let (tail, mut rest) = super::tail(b, out, done);
        super::simd::lbs_fma(palette, &tail, &mut rest, mode);
    }
}

/// Blocks ahead whose inputs are asked of memory while this one is skinned: a block
/// is 16 vertices, 768 bytes of four streams. The hardware's own prefetchers leave
/// the kernel waiting at 1 M vertices; 2 to 8 blocks ahead all gave 5 to 14 % there
/// (medians of twelve rounds, alternated in one process, three runs), 16 less.
const AHEAD: usize = 4;

/// Palettes up to this many joints are copied to a 64-byte boundary.
const ALIGNED_JOINTS: usize = 256;

#[repr(C, align(64))]
struct Aligned([Mat4; ALIGNED_JOINTS]);

/// Step 1 of the module's comment for vertices `v..v + 4`: their blended matrices,
/// then column c of the four in register c.
#[inline(always)]
unsafe fn group<const K: usize, E: Entries>(
    e: &E,
    js: *const u16,
    ws: *const f32,
    k: usize,
    v: usize,
) -> [__m512; 4] {
    let b0 = blend::<K, E>(e, js.add(v * k), ws.add(v * k), k);
    let b1 = blend::<K, E>(e, js.add((v + 1) * k), ws.add((v + 1) * k), k);
    let b2 = blend::<K, E>(e, js.add((v + 2) * k), ws.add((v + 2) * k), k);
    let b3 = blend::<K, E>(e, js.add((v + 3) * k), ws.add((v + 3) * k), k);
    let t0 = _mm512_shuffle_f32x4::<0x44>(b0, b1);
    let t1 = _mm512_shuffle_f32x4::<0xEE>(b0, b1);
    let t2 = _mm512_shuffle_f32x4::<0x44>(b2, b3);
    let t3 = _mm512_shuffle_f32x4::<0xEE>(b2, b3);
    [
        _mm512_shuffle_f32x4::<0x88>(t0, t2),
        _mm512_shuffle_f32x4::<0xDD>(t0, t2),
        _mm512_shuffle_f32x4::<0x88>(t1, t3),
        _mm512_shuffle_f32x4::<0xDD>(t1, t3),
    ]
}

/// Step 1 for the block of sixteen vertices from `v0` (spelt out, so that the sixteen
/// registers stay registers).
#[inline(always)]
unsafe fn transposed<const K: usize, E: Entries>(
    e: &E,
    js: *const u16,
    ws: *const f32,
    k: usize,
    v0: usize,
) -> [[__m512; 4]; 4] {
    [
        group::<K, E>(e, js, ws, k, v0),
        group::<K, E>(e, js, ws, k, v0 + 4),
        group::<K, E>(e, js, ws, k, v0 + 8),
        group::<K, E>(e, js, ws, k, v0 + 12),
    ]
}

/// The whole blocks of sixteen; returns how many vertices they hold.
#[inline(always)]
unsafe fn blocks<const K: usize>(
    palette: &[Mat4],
    b: &Batch<'_>,
    out: &mut Out<'_>,
    mode: NormalMode,
) -> usize {
    let k = b.k;
    // A palette entry is one 512-bit load: from a palette not on a 64-byte boundary
    // every load would straddle two cache lines. Copied when small, the copy costs
    // a vertex's worth of work per 16 joints.
    let mut aligned = std::mem::MaybeUninit::<Aligned>::uninit();
    let m = if palette.len() <= ALIGNED_JOINTS && !(palette.as_ptr() as usize).is_multiple_of(64) {
        let to = aligned.as_mut_ptr() as *mut Mat4;
        std::ptr::copy_nonoverlapping(palette.as_ptr(), to, palette.len());
        to as *const f32
    } else {
        palette.as_ptr() as *const f32
    };
    let with_normals = !b.normals.is_empty();
    let (pin, nin) = (
        b.positions.as_ptr() as *const f32,
        b.normals.as_ptr() as *const f32,
    );
    let (pout, nout) = (
        out.positions.as_mut_ptr() as *mut f32,
        out.normals.as_mut_ptr() as *mut f32,
    );
    let (js, ws) = (b.joints.as_ptr(), b.weights.as_ptr());
    let count = b.positions.len() / 16;
    let zero = _mm512_setzero_ps();
    for block in 0..count {
        let v0 = 16 * block;
        if block + AHEAD < count {
            // Block AHEAD's positions, normals, joints and weights.
            let (a, e) = (v0 + 16 * AHEAD, v0 + 16 * AHEAD + 16);
            crate::memory::prefetch(&b.positions[a..e]);
            if with_normals {
                crate::memory::prefetch(&b.normals[a..e]);
            }
            crate::memory::prefetch(&b.joints[a * k..e * k]);
            crate::memory::prefetch(&b.weights[a * k..e * k]);
        }
        // Step 1: x[g][c], column c of vertices 4g..4g+4, a 128-bit block each.
        let x = transposed::<K, _>(&Plain(m), js, ws, k, v0);
        // Step 2: column c's x, y, z for the sixteen vertices.
        let (c0, c1, c2, c3) = (column(&x, 0), column(&x, 1), column(&x, 2), column(&x, 3));
        let p = load_soa3(pin.add(3 * v0));
        store_soa3(pout.add(3 * v0), combine(&c0, &c1, &c2, p, c3));
        if with_normals {
            let q = load_soa3(nin.add(3 * v0));
            let (u, v, t) = match mode {
                NormalMode::Cofactor => (cross(&c1, &c2), cross(&c2, &c0), cross(&c0, &c1)),
                NormalMode::Rigid => (c0, c1, c2),
            };
            store_soa3(
                nout.add(3 * v0),
                normalize(combine(&u, &v, &t, q, [zero; 3])),
            );
        }
    }
    16 * count
}

/// `x + s r × (r × x + w x)`: x rotated by the quaternion (r, w), unit or not, with
/// `s = 2 / |(r, w)|²`.
#[inline(always)]
unsafe fn rotate(r: &[__m512; 3], w: __m512, s: __m512, x: [__m512; 3]) -> [__m512; 3] {
    let c = cross(r, &x);
    let inner = [
        _mm512_fmadd_ps(w, x[0], c[0]),
        _mm512_fmadd_ps(w, x[1], c[1]),
        _mm512_fmadd_ps(w, x[2], c[2]),
    ];
    let c2 = cross(r, &inner);
    [
        _mm512_fmadd_ps(s, c2[0], x[0]),
        _mm512_fmadd_ps(s, c2[1], x[1]),
        _mm512_fmadd_ps(s, c2[2], x[2]),
    ]
}

/// Skinning about centres of rotation ([`super::cor`]) with AVX-512, sixteen
/// vertices at a time as LBS: one blend gives both the matrix (for the centre) and
/// the quaternion (its bottom row), then `v' = R_q (v - c) + M c`, `n' = R_q n`.
/// Returns how many vertices it did (whole blocks). Safety: as [`lbs_avx512`]; the
/// entries are 64-byte aligned, `2 joints` of them, `flip` `joints²` long, and
/// `centers` as long as the batch.
#[target_feature(enable = "avx512f,avx2,fma")]
pub unsafe fn cor_avx512(
    entries: &[super::cor::Entry],
    flip: &[u32],
    joints: usize,
    centers: &[glam::Vec3],
    b: &Batch<'_>,
    out: &mut Out<'_>,
) -> usize {
    let e = Flipped {
        m: entries.as_ptr() as *const f32,
        flip: flip.as_ptr(),
        joints,
    };
    match b.k {
        4 => cor_blocks::<4>(&e, centers, b, out),
        _ => cor_blocks::<0>(&e, centers, b, out),
    }
}

#[inline(always)]
unsafe fn cor_blocks<const K: usize>(
    e: &Flipped,
    centers: &[glam::Vec3],
    b: &Batch<'_>,
    out: &mut Out<'_>,
) -> usize {
    let k = b.k;
    let with_normals = !b.normals.is_empty();
    let (pin, nin, cin) = (
        b.positions.as_ptr() as *const f32,
        b.normals.as_ptr() as *const f32,
        centers.as_ptr() as *const f32,
    );
    let (pout, nout) = (
        out.positions.as_mut_ptr() as *mut f32,
        out.normals.as_mut_ptr() as *mut f32,
    );
    let (js, ws) = (b.joints.as_ptr(), b.weights.as_ptr());
    let count = b.positions.len() / 16;
    for block in 0..count {
        let v0 = 16 * block;
        let x = transposed::<K, _>(e, js, ws, k, v0);
        let (c0, c1, c2, c3) = (column(&x, 0), column(&x, 1), column(&x, 2), column(&x, 3));
        let r = [bottom(&x, 0), bottom(&x, 1), bottom(&x, 2)];
        let w = bottom(&x, 3);
        let len2 = _mm512_fmadd_ps(
            r[0],
            r[0],
            _mm512_fmadd_ps(r[1], r[1], _mm512_fmadd_ps(r[2], r[2], _mm512_mul_ps(w, w))),
        );
        let s = _mm512_div_ps(_mm512_set1_ps(2.0), len2);
        let c = load_soa3(cin.add(3 * v0));
        let moved = combine(&c0, &c1, &c2, c, c3);
        let p = load_soa3(pin.add(3 * v0));
        let d = [
            _mm512_sub_ps(p[0], c[0]),
            _mm512_sub_ps(p[1], c[1]),
            _mm512_sub_ps(p[2], c[2]),
        ];
        let turned = rotate(&r, w, s, d);
        store_soa3(
            pout.add(3 * v0),
            [
                _mm512_add_ps(turned[0], moved[0]),
                _mm512_add_ps(turned[1], moved[1]),
                _mm512_add_ps(turned[2], moved[2]),
            ],
        );
        if with_normals {
            let n = load_soa3(nin.add(3 * v0));
            // A rotation keeps the normal's length: no renormalisation.
            store_soa3(nout.add(3 * v0), rotate(&r, w, s, n));
        }
    }
    16 * count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_order_is_an_involution_and_the_permutes_cover_every_float() {
        for l in 0..16 {
            assert_eq!(lane_vertex(lane_vertex(l)), l);
        }
        // Every float of the 48 is read once per component, and written once.
        let mut read = [0u8; 48];
        for (lo, hi, mask) in GATHER {
            for l in 0..16 {
                let f = if mask & (1 << l) != 0 {
                    32 + hi[l]
                } else {
                    lo[l]
                };
                read[f as usize] += 1;
            }
        }
        assert!(read.iter().all(|&r| r == 1), "{read:?}");
        let mut written = [false; 48];
        for (o, (xy, z, mask)) in SCATTER.iter().enumerate() {
            for i in 0..16 {
                let (comp, lane) = if mask & (1 << i) != 0 {
                    (2, z[i])
                } else {
                    ((xy[i] >= 16) as usize, xy[i] % 16)
                };
                let f = 16 * o + i;
                assert_eq!(f % 3, comp);
                assert_eq!(lane_vertex(lane as usize), f / 3);
                written[f] = true;
            }
        }
        assert!(written.iter().all(|&w| w));
    }
}
