//! The LBS and DQS kernels of [`super::lbs`] and [`super::dqs`] written with FMA (fused multiply-add) intrinsics,
//! for x86-64 processors that have them (detected at run time; others run the portable
//! kernel). Same equations: the blended affine matrix `Σ_i w_i M_i` by columns, the
//! position through it, the normal through its cofactor (or the matrix itself for
//! rigid palettes), renormalised. Fusing each multiply with its add halves the work of
//! the blend, and LBS blends two matrix columns to a 256-bit register.
//!
//! Both kernels run eight vertices at a time ([`lbs_blocks`], [`dqs_blocks`]): each
//! vertex's blend is done as a row (its matrix, or its dual quaternion), then eight rows
//! are transposed, the eight positions and normals are read as three registers x, y, z
//! ([`load_soa3`]), and the rest (transform, cofactor, normalisation, the dual
//! quaternion's rotation and translation) runs eight lanes wide before being written
//! back the same way ([`store_soa3`]). (Array `map` and other generic helpers are not
//! compiled with the kernel's target features: the hot paths spell their lanes out.)
//!
//! The vertices left over go through the one-vertex loop, where positions and normals
//! (12-byte `Vec3`s) are read and written with 16-byte loads and stores but for the
//! last vertex, the extra lane being the next vertex's first coordinate (read:
//! harmless; written: rewritten by the next vertex, in order).

#![cfg(target_arch = "x86_64")]

use super::lbs::NormalMode;
use super::{Batch, Out};
use crate::math::transpose::transpose8;
use crate::math::DualQuat;
use glam::{Mat4, Vec3};
use std::arch::x86_64::*;

/// `[body with l = 0, …, body with l = 7]`, written out. A loop filling an array
/// is left a loop over the stack (the array zeroed, stored and reloaded every block:
/// LBS 10-15 % slower on a Zen 3), and closures are not compiled with the kernel's
/// target features, so they are inlined only while small.
macro_rules! eight {
    ($l:ident => $body:expr) => {
        eight!(@ $l => $body; 0 1 2 3 4 5 6 7)
    };
    (@ $l:ident => $body:expr; $($i:literal)*) => {
        [$({
            let $l: usize = $i;
            $body
        }),*]
    };
}

#[inline(always)]
unsafe fn splat<const L: i32>(v: __m128) -> __m128 {
    _mm_shuffle_ps::<L>(v, v)
}

/// `a × b` in the first three lanes: `(a · b.yzx - a.yzx · b).yzx`.
#[inline(always)]
unsafe fn cross(a: __m128, b: __m128) -> __m128 {
    const YZX: i32 = 0b11_00_10_01;
    let c = _mm_fmsub_ps(a, splat::<YZX>(b), _mm_mul_ps(splat::<YZX>(a), b));
    splat::<YZX>(c)
}

/// `v / |v|` over the first three lanes, zero for a zero vector: the hardware's
/// reciprocal square root (12 bits) and one Newton step, `y (3 - x y²) / 2`, good to
/// about 2e-7 relative, without the latency of a square root and a division.
#[inline(always)]
unsafe fn normalize3(v: __m128) -> __m128 {
    let sq = _mm_mul_ps(v, v);
    let len2 = _mm_add_ss(
        _mm_add_ss(sq, splat::<0b01_01_01_01>(sq)),
        splat::<0b10_10_10_10>(sq),
    );
    let x = splat::<0>(len2);
    let y = _mm_rsqrt_ps(x);
    let y = _mm_mul_ps(
        _mm_mul_ps(_mm_set1_ps(0.5), y),
        _mm_fnmadd_ps(_mm_mul_ps(x, y), y, _mm_set1_ps(3.0)),
    );
    _mm_and_ps(
        _mm_mul_ps(v, y),
        _mm_cmpgt_ps(x, _mm_set1_ps(f32::MIN_POSITIVE)),
    )
}

#[inline(always)]
unsafe fn load3(p: &[Vec3], v: usize, last: bool) -> __m128 {
    if last {
        let x = p[v];
        _mm_set_ps(0.0, x.z, x.y, x.x)
    } else {
        _mm_loadu_ps(p.as_ptr().add(v) as *const f32)
    }
}

#[inline(always)]
unsafe fn store3(p: &mut [Vec3], v: usize, x: __m128, last: bool) {
    if last {
        let mut a = [0.0f32; 4];
        _mm_storeu_ps(a.as_mut_ptr(), x);
        p[v] = Vec3::new(a[0], a[1], a[2]);
    } else {
        _mm_storeu_ps(p.as_mut_ptr().add(v) as *mut f32, x);
    }
}

/// One vertex's blended LBS matrix `Σ_i w_i M_i`, two columns a 256-bit register:
/// columns 0 and 1, then 2 and 3. `js` and `ws` point at its `k` joints and weights.
#[inline(always)]
unsafe fn blend_matrix(
    m: *const f32,
    js: *const u16,
    ws: *const f32,
    k: usize,
) -> (__m256, __m256) {
    if k == 4 {
        // The four joints in one load, taken apart in registers: loads are what the
        // blend runs short of.
        let q = (js as *const u64).read_unaligned() as usize;
        let cols = |j: usize, half: usize| _mm256_loadu_ps(m.add((j & 0xffff) * 16 + half * 8));
        let mut lo = _mm256_mul_ps(cols(q, 0), _mm256_broadcast_ss(&*ws));
        let mut hi = _mm256_mul_ps(cols(q, 1), _mm256_broadcast_ss(&*ws));
        for i in 1..4 {
            let (j, wi) = (q >> (16 * i), _mm256_broadcast_ss(&*ws.add(i)));
            lo = _mm256_fmadd_ps(cols(j, 0), wi, lo);
            hi = _mm256_fmadd_ps(cols(j, 1), wi, hi);
        }
        return (lo, hi);
    }
    let cols = |i: usize, half: usize| _mm256_loadu_ps(m.add(*js.add(i) as usize * 16 + half * 8));
    let w0 = _mm256_broadcast_ss(&*ws);
    let (mut lo, mut hi) = (_mm256_mul_ps(cols(0, 0), w0), _mm256_mul_ps(cols(0, 1), w0));
    for i in 1..k {
        let wi = _mm256_broadcast_ss(&*ws.add(i));
        lo = _mm256_fmadd_ps(cols(i, 0), wi, lo);
        hi = _mm256_fmadd_ps(cols(i, 1), wi, hi);
    }
    (lo, hi)
}

/// One vertex's blended dual quaternion `Σ_i ±w_i q̂_i`, real part then dual part in a
/// 256-bit register, each sign that of `r_i · r_0` (the hemisphere of the most
/// influential joint). `q` points at the palette's dual quaternions, eight floats each;
/// `signs` at the row of the palette's hemisphere table for this vertex's first joint
/// (the sign bits, XORed into the weights), or is null: then the dot products are
/// taken here, in the order of [`super::dqs::hemisphere_dot`].
#[inline(always)]
unsafe fn blend_dual_quat(
    q: *const f32,
    signs: *const u32,
    js: *const u16,
    ws: *const f32,
    k: usize,
) -> __m256 {
    let mut blend = _mm256_setzero_ps();
    if !signs.is_null() {
        for i in 0..k {
            let j = *js.add(i) as usize;
            let s = _mm256_xor_ps(
                _mm256_broadcast_ss(&*ws.add(i)),
                _mm256_broadcast_ss(&*(signs.add(j) as *const f32)),
            );
            blend = _mm256_fmadd_ps(_mm256_loadu_ps(q.add(j * 8)), s, blend);
        }
        return blend;
    }
    let sign = _mm_set1_ps(-0.0);
    let pivot = _mm_loadu_ps(q.add(*js as usize * 8));
    for i in 0..k {
        let x = _mm256_loadu_ps(q.add(*js.add(i) as usize * 8));
        let s = _mm_xor_ps(
            _mm_broadcast_ss(&*ws.add(i)),
            _mm_and_ps(dot4(_mm256_castps256_ps128(x), pivot), sign),
        );
        blend = _mm256_fmadd_ps(x, _mm256_set_m128(s, s), blend);
    }
    blend
}

/// The row of the hemisphere table for a vertex whose first joint is `j0`, or null
/// without a table.
#[inline(always)]
unsafe fn sign_row(table: &[u32], joints: usize, j0: u16) -> *const u32 {
    if table.is_empty() {
        std::ptr::null()
    } else {
        table.as_ptr().add(j0 as usize * joints)
    }
}

/// The LBS kernel with FMA. Safety: the processor has FMA and AVX2 ([`crate::cpu::has_avx2`]),
/// and the batch was checked by `prepare` (k entries per vertex, joints below
/// `palette.len()`, outputs matching).
#[target_feature(enable = "avx2,fma")]
pub unsafe fn lbs_fma(palette: &[Mat4], b: &Batch<'_>, out: &mut Out<'_>, mode: NormalMode) {
    let (k, joints, w, positions, normals) = (b.k, b.joints, b.weights, b.positions, b.normals);
    let (out_positions, out_normals) = (&mut *out.positions, &mut *out.normals);
    let m = palette.as_ptr() as *const f32;
    let n = positions.len();
    let with_normals = !normals.is_empty();
    let done = lbs_blocks(palette, b, out_positions, out_normals, mode);
    for v in done..n {
        let last = v + 1 == n;
        let js = joints.as_ptr().add(v * k);
        let ws = w.as_ptr().add(v * k);
        let (lo, hi) = blend_matrix(m, js, ws, k);
        let (c0, c1, c2, c3) = (
            _mm256_castps256_ps128(lo),
            _mm256_extractf128_ps::<1>(lo),
            _mm256_castps256_ps128(hi),
            _mm256_extractf128_ps::<1>(hi),
        );
        let p = load3(positions, v, last);
        let r = _mm_fmadd_ps(
            c0,
            splat::<0>(p),
            _mm_fmadd_ps(
                c1,
                splat::<0b01_01_01_01>(p),
                _mm_fmadd_ps(c2, splat::<0b10_10_10_10>(p), c3),
            ),
        );
        store3(out_positions, v, r, last);
        if with_normals {
            let nv = load3(normals, v, last);
            let (nx, ny, nz) = (
                splat::<0>(nv),
                splat::<0b01_01_01_01>(nv),
                splat::<0b10_10_10_10>(nv),
            );
            let out = match mode {
                // The cofactor columns c1 × c2, c2 × c0, c0 × c1, each `(a · b.yzx -
                // a.yzx · b).yzx`: the columns rotated once, the final rotation done
                // once on the sum.
                NormalMode::Cofactor => {
                    const YZX: i32 = 0b11_00_10_01;
                    let (r0, r1, r2) = (splat::<YZX>(c0), splat::<YZX>(c1), splat::<YZX>(c2));
                    let x12 = _mm_fmsub_ps(c1, r2, _mm_mul_ps(r1, c2));
                    let x20 = _mm_fmsub_ps(c2, r0, _mm_mul_ps(r2, c0));
                    let x01 = _mm_fmsub_ps(c0, r1, _mm_mul_ps(r0, c1));
                    splat::<YZX>(_mm_fmadd_ps(
                        x12,
                        nx,
                        _mm_fmadd_ps(x20, ny, _mm_mul_ps(x01, nz)),
                    ))
                }
                NormalMode::Rigid => _mm_fmadd_ps(c0, nx, _mm_fmadd_ps(c1, ny, _mm_mul_ps(c2, nz))),
            };
            store3(out_normals, v, normalize3(out), last);
        }
    }
}

/// `(a × b)` of three-vectors held as eight lanes a component.
#[inline(always)]
unsafe fn cross8(a: [__m256; 3], b: [__m256; 3]) -> [__m256; 3] {
    [
        _mm256_fmsub_ps(a[1], b[2], _mm256_mul_ps(a[2], b[1])),
        _mm256_fmsub_ps(a[2], b[0], _mm256_mul_ps(a[0], b[2])),
        _mm256_fmsub_ps(a[0], b[1], _mm256_mul_ps(a[1], b[0])),
    ]
}

/// LBS eight vertices at a time: each vertex's matrix blended as in [`lbs_fma`], then
/// the blended matrices, positions and normals of eight vertices transposed so that
/// the transform, the cofactor and the normalisation run eight lanes wide, and
/// transposed back. Whole blocks of eight only (so that a buffer split in chunks of a
/// multiple of eight gives the very same numbers); returns how many vertices it did.
#[inline(always)]
unsafe fn lbs_blocks(
    palette: &[Mat4],
    b: &Batch<'_>,
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
    mode: NormalMode,
) -> usize {
    // A constant influence count unrolls the blend (4, glTF's, is the common case);
    // a constant normal mode leaves the cofactor's registers out of the rigid loop
    // (6 % faster on a Zen 3, where the loop is short of registers).
    match (b.k, mode) {
        (4, NormalMode::Rigid) => lbs_blocks_k::<4, true>(palette, b, out_positions, out_normals),
        (4, NormalMode::Cofactor) => {
            lbs_blocks_k::<4, false>(palette, b, out_positions, out_normals)
        }
        (_, NormalMode::Rigid) => lbs_blocks_k::<0, true>(palette, b, out_positions, out_normals),
        (_, NormalMode::Cofactor) => {
            lbs_blocks_k::<0, false>(palette, b, out_positions, out_normals)
        }
    }
}

/// What the eight-vertex loops walk: the whole blocks, and the positions and normals
/// in and out as floats.
struct Streams {
    blocks: usize,
    with_normals: bool,
    pin: *const f32,
    nin: *const f32,
    pout: *mut f32,
    nout: *mut f32,
}

#[inline(always)]
fn streams(b: &Batch<'_>, out_positions: &mut [Vec3], out_normals: &mut [Vec3]) -> Streams {
    Streams {
        blocks: b.positions.len() / 8,
        with_normals: !b.normals.is_empty(),
        pin: b.positions.as_ptr() as *const f32,
        nin: b.normals.as_ptr() as *const f32,
        pout: out_positions.as_mut_ptr() as *mut f32,
        nout: out_normals.as_mut_ptr() as *mut f32,
    }
}

/// [`lbs_blocks`] with `K` influences a vertex (0: `b.k`, read at run time), normals
/// by the blended matrix (`RIGID`) or its cofactor.
#[inline(always)]
unsafe fn lbs_blocks_k<const K: usize, const RIGID: bool>(
    palette: &[Mat4],
    b: &Batch<'_>,
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> usize {
    let (joints, w) = (b.joints, b.weights);
    let k = if K == 0 { b.k } else { K };
    let m = palette.as_ptr() as *const f32;
    let s = streams(b, out_positions, out_normals);
    let zero = _mm256_setzero_ps();
    for block in 0..s.blocks {
        let v0 = block * 8;
        let rows = eight!(l => {
            let v = v0 + l;
            blend_matrix(m, joints.as_ptr().add(v * k), w.as_ptr().add(v * k), k)
        });
        let (lo, hi) = (eight!(l => rows[l].0), eight!(l => rows[l].1));
        // Columns: a = c0.xyzw c1.xyzw, c = c2.xyzw c3.xyzw, q = p.xyz_ n.xyz_.
        let (a, c) = (transpose8(&lo), transpose8(&hi));
        let p = load_soa3(s.pin.add(3 * v0));
        let q = if s.with_normals {
            load_soa3(s.nin.add(3 * v0))
        } else {
            [zero; 3]
        };
        let (c0, c1, c2) = ([a[0], a[1], a[2]], [a[4], a[5], a[6]], [c[0], c[1], c[2]]);
        let pos = |r: usize| {
            _mm256_fmadd_ps(
                c0[r],
                p[0],
                _mm256_fmadd_ps(c1[r], p[1], _mm256_fmadd_ps(c2[r], p[2], c[4 + r])),
            )
        };
        let (px, py, pz) = (pos(0), pos(1), pos(2));
        let (mut nx, mut ny, mut nz) = (zero, zero, zero);
        if s.with_normals {
            let (x, y, z) = (q[0], q[1], q[2]);
            let (u, v, t) = if RIGID {
                (c0, c1, c2)
            } else {
                (cross8(c1, c2), cross8(c2, c0), cross8(c0, c1))
            };
            let comb = |r: usize| {
                _mm256_fmadd_ps(u[r], x, _mm256_fmadd_ps(v[r], y, _mm256_mul_ps(t[r], z)))
            };
            [nx, ny, nz] = normalize8([comb(0), comb(1), comb(2)]);
        }
        store_soa3(s.pout.add(3 * v0), [px, py, pz]);
        if s.with_normals {
            store_soa3(s.nout.add(3 * v0), [nx, ny, nz]);
        }
    }
    s.blocks * 8
}

/// Eight consecutive 3-vectors (24 floats at `p`) as three registers x, y, z: vectors
/// 0-3 in the low halves and 4-7 in the high ones (six 128-bit loads), then five
/// in-lane shuffles. No index vectors: the loops that call this are short of registers.
#[inline(always)]
unsafe fn load_soa3(p: *const f32) -> [__m256; 3] {
    let pair = |k: usize| {
        _mm256_insertf128_ps::<1>(
            _mm256_castps128_ps256(_mm_loadu_ps(p.add(4 * k))),
            _mm_loadu_ps(p.add(4 * k + 12)),
        )
    };
    // Per half: a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3.
    let (a, b, c) = (pair(0), pair(1), pair(2));
    let xy = _mm256_shuffle_ps::<0b10_01_11_10>(b, c); // x2 y2 x3 y3
    let yz = _mm256_shuffle_ps::<0b01_00_10_01>(a, b); // y0 z0 y1 z1
    [
        _mm256_shuffle_ps::<0b10_00_11_00>(a, xy),
        _mm256_shuffle_ps::<0b11_01_10_00>(yz, xy),
        _mm256_shuffle_ps::<0b11_00_11_01>(yz, c),
    ]
}

/// The inverse of [`load_soa3`]: x, y, z registers written as eight 3-vectors at `p`.
#[inline(always)]
unsafe fn store_soa3(p: *mut f32, v: [__m256; 3]) {
    let xy = _mm256_shuffle_ps::<0b10_00_10_00>(v[0], v[1]); // x0 x2 y0 y2
    let yz = _mm256_shuffle_ps::<0b11_01_11_01>(v[1], v[2]); // y1 y3 z1 z3
    let zx = _mm256_shuffle_ps::<0b11_01_10_00>(v[2], v[0]); // z0 z2 x1 x3
    let a = _mm256_shuffle_ps::<0b10_00_10_00>(xy, zx); // x0 y0 z0 x1
    let b = _mm256_shuffle_ps::<0b11_01_10_00>(yz, xy); // y1 z1 x2 y2
    let c = _mm256_shuffle_ps::<0b11_01_11_01>(zx, yz); // z2 x3 y3 z3
    _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(a, b));
    _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x30>(c, a));
    _mm256_storeu_ps(p.add(16), _mm256_permute2f128_ps::<0x31>(b, c));
}

/// `v / |v|` eight lanes wide (zero for a zero vector), as [`normalize3`].
#[inline(always)]
unsafe fn normalize8(v: [__m256; 3]) -> [__m256; 3] {
    let len2 = _mm256_fmadd_ps(
        v[0],
        v[0],
        _mm256_fmadd_ps(v[1], v[1], _mm256_mul_ps(v[2], v[2])),
    );
    let y = _mm256_rsqrt_ps(len2);
    let inv = _mm256_mul_ps(
        _mm256_mul_ps(_mm256_set1_ps(0.5), y),
        _mm256_fnmadd_ps(_mm256_mul_ps(len2, y), y, _mm256_set1_ps(3.0)),
    );
    let inv = _mm256_and_ps(
        inv,
        _mm256_cmp_ps::<_CMP_GT_OQ>(len2, _mm256_set1_ps(f32::MIN_POSITIVE)),
    );
    [
        _mm256_mul_ps(v[0], inv),
        _mm256_mul_ps(v[1], inv),
        _mm256_mul_ps(v[2], inv),
    ]
}

/// `x + s r × (r × x + w x)`: with `s = 2 / |(r, w)|²`, x rotated by the quaternion
/// (r, w), unit or not, eight lanes wide.
#[inline(always)]
unsafe fn rotate8(r: [__m256; 3], w: __m256, s: __m256, x: [__m256; 3]) -> [__m256; 3] {
    let c = cross8(r, x);
    let inner = [
        _mm256_fmadd_ps(w, x[0], c[0]),
        _mm256_fmadd_ps(w, x[1], c[1]),
        _mm256_fmadd_ps(w, x[2], c[2]),
    ];
    let c2 = cross8(r, inner);
    [
        _mm256_fmadd_ps(s, c2[0], x[0]),
        _mm256_fmadd_ps(s, c2[1], x[1]),
        _mm256_fmadd_ps(s, c2[2], x[2]),
    ]
}

/// DQS eight vertices at a time: each vertex's dual quaternion blended as in
/// [`dqs_fma`], then eight of them transposed (a component a register) for the
/// normalisation and the transform; the same bounds as [`lbs_blocks`].
#[inline(always)]
unsafe fn dqs_blocks(
    rigid: &[DualQuat],
    hemisphere: &[u32],
    b: &Batch<'_>,
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> usize {
    // As for LBS, a constant influence count unrolls the blend.
    match b.k {
        4 => dqs_blocks_k::<4>(rigid, hemisphere, b, out_positions, out_normals),
        _ => dqs_blocks_k::<0>(rigid, hemisphere, b, out_positions, out_normals),
    }
}

/// [`dqs_blocks`] with `K` influences a vertex (0: `b.k`, read at run time).
#[inline(always)]
unsafe fn dqs_blocks_k<const K: usize>(
    rigid: &[DualQuat],
    hemisphere: &[u32],
    b: &Batch<'_>,
    out_positions: &mut [Vec3],
    out_normals: &mut [Vec3],
) -> usize {
    let (joints, w) = (b.joints, b.weights);
    let k = if K == 0 { b.k } else { K };
    let q = rigid.as_ptr() as *const f32;
    let s = streams(b, out_positions, out_normals);
    let zero = _mm256_setzero_ps();
    for block in 0..s.blocks {
        let v0 = block * 8;
        let dq = eight!(l => {
            let v = v0 + l;
            let js = joints.as_ptr().add(v * k);
            let ws = w.as_ptr().add(v * k);
            let signs = sign_row(hemisphere, rigid.len(), *js);
            blend_dual_quat(q, signs, js, ws, k)
        });
        // Columns: t = real x y z w, dual x y z w; u = p.xyz_ n.xyz_.
        let t = transpose8(&dq);
        let pv = load_soa3(s.pin.add(3 * v0));
        // Not normalised: with n = |real|², a point goes to
        // x + (2/n) (r × (r × x + w x + d) + w d - e r), the rotation
        // x + (2/n) r × (r × x + w x) and the translation (2/n) (w d - e r + r × d)
        // in one; the blend is divided by |real| once, as a factor (one reciprocal,
        // no square root).
        let n2 = _mm256_fmadd_ps(
            t[0],
            t[0],
            _mm256_fmadd_ps(
                t[1],
                t[1],
                _mm256_fmadd_ps(t[2], t[2], _mm256_mul_ps(t[3], t[3])),
            ),
        );
        // 2/n: the hardware's reciprocal (12 bits) and one Newton step, y (2 - n y).
        let y = _mm256_rcp_ps(n2);
        let y = _mm256_mul_ps(y, _mm256_fnmadd_ps(n2, y, _mm256_set1_ps(2.0)));
        let s2 = _mm256_add_ps(y, y);
        let (r, wr) = ([t[0], t[1], t[2]], t[3]);
        let (d, e) = ([t[4], t[5], t[6]], t[7]);
        let c = cross8(r, pv);
        let inner = [
            _mm256_add_ps(_mm256_fmadd_ps(wr, pv[0], c[0]), d[0]),
            _mm256_add_ps(_mm256_fmadd_ps(wr, pv[1], c[1]), d[1]),
            _mm256_add_ps(_mm256_fmadd_ps(wr, pv[2], c[2]), d[2]),
        ];
        let c2 = cross8(r, inner);
        let p = |i: usize| {
            let shift = _mm256_fmsub_ps(wr, d[i], _mm256_mul_ps(e, r[i]));
            _mm256_fmadd_ps(s2, _mm256_add_ps(c2[i], shift), pv[i])
        };
        let p = [p(0), p(1), p(2)];
        let nrm = if s.with_normals {
            normalize8(rotate8(r, wr, s2, load_soa3(s.nin.add(3 * v0))))
        } else {
            [zero; 3]
        };
        store_soa3(s.pout.add(3 * v0), p);
        if s.with_normals {
            store_soa3(s.nout.add(3 * v0), nrm);
        }
    }
    s.blocks * 8
}

#[inline(always)]
unsafe fn dot4(a: __m128, b: __m128) -> __m128 {
    let m = _mm_mul_ps(a, b);
    let s = _mm_add_ps(m, splat::<0b10_11_00_01>(m));
    _mm_add_ps(s, splat::<0b01_00_11_10>(s))
}

/// The DQS kernel for rigid palettes (see [`super::dqs`] for the equations). Safety:
/// as [`lbs_fma`], with `rigid` the palette's dual quaternions and `hemisphere` its
/// table of signs (`rigid.len()²` entries) or empty.
#[target_feature(enable = "avx2,fma")]
pub unsafe fn dqs_fma(rigid: &[DualQuat], hemisphere: &[u32], b: &Batch<'_>, out: &mut Out<'_>) {
    let (k, joints, w, positions, normals) = (b.k, b.joints, b.weights, b.positions, b.normals);
    let (out_positions, out_normals) = (&mut *out.positions, &mut *out.normals);
    let q = rigid.as_ptr() as *const f32;
    let n = positions.len();
    let with_normals = !normals.is_empty();
    let done = dqs_blocks(rigid, hemisphere, b, out_positions, out_normals);
    for v in done..n {
        let last = v + 1 == n;
        let js = joints.as_ptr().add(v * k);
        let ws = w.as_ptr().add(v * k);
        let blend = blend_dual_quat(q, sign_row(hemisphere, rigid.len(), *js), js, ws, k);
        let (real, dual) = (
            _mm256_castps256_ps128(blend),
            _mm256_extractf128_ps::<1>(blend),
        );
        // As in the blocks (see dqs_blocks): not normalised, the factor 2/|real|².
        let n2 = dot4(real, real);
        let y = _mm_rcp_ps(n2);
        let y = _mm_mul_ps(y, _mm_fnmadd_ps(n2, y, _mm_set1_ps(2.0)));
        let s2 = _mm_add_ps(y, y);
        let (r, d) = (real, dual);
        let (wr, e) = (splat::<0b11_11_11_11>(r), splat::<0b11_11_11_11>(d));
        // x + s2 r × (r × x + w x + t): t = d for a point, 0 for a normal.
        let rotate = |x: __m128, t: __m128| {
            let inner = _mm_add_ps(_mm_fmadd_ps(wr, x, cross(r, x)), t);
            _mm_fmadd_ps(s2, cross(r, inner), x)
        };
        let shift = _mm_mul_ps(s2, _mm_fmsub_ps(wr, d, _mm_mul_ps(e, r)));
        let p = load3(positions, v, last);
        store3(out_positions, v, _mm_add_ps(rotate(p, d), shift), last);
        if with_normals {
            let nv = load3(normals, v, last);
            store3(
                out_normals,
                v,
                normalize3(rotate(nv, _mm_setzero_ps())),
                last,
            );
        }
    }
}
