//! The LBS and DQS kernels of [`super::lbs`] and [`super::dqs`] written with FMA (fused multiply-add) intrinsics,
//! for x86-64 processors that have them (detected at run time; others run the portable
//! kernel). Same equations: the blended affine matrix `Σ_i w_i M_i` by columns, the
//! position through it, the normal through its cofactor (or the matrix itself for
//! rigid palettes), renormalised. Fusing each multiply with its add halves the work of
//! the blend, and LBS blends two matrix columns to a 256-bit register.
//!
//! Positions and normals are 12-byte `Vec3`s: all but the last vertex are read and
//! written with 16-byte loads and stores, the extra lane being the next vertex's first
//! coordinate (read: harmless; written: rewritten by the next vertex, in order).

#![cfg(target_arch = "x86_64")]

use super::lbs::NormalMode;
use super::{Batch, Out};
use crate::math::DualQuat;
use glam::{Mat4, Vec3};
use std::arch::x86_64::*;
use std::sync::atomic::{AtomicU8, Ordering};

static HAVE_FMA: AtomicU8 = AtomicU8::new(2);

/// Whether this processor has AVX2 and FMA (checked once).
pub fn available() -> bool {
    match HAVE_FMA.load(Ordering::Relaxed) {
        2 => {
            let yes = is_x86_feature_detected!("fma") && is_x86_feature_detected!("avx2");
            HAVE_FMA.store(yes as u8, Ordering::Relaxed);
            yes
        }
        v => v == 1,
    }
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

/// The LBS kernel with FMA. Safety: the processor has FMA and AVX2 ([`available`]),
/// and the batch was checked by `prepare` (k entries per vertex, joints below
/// `palette.len()`, outputs matching).
#[target_feature(enable = "avx2,fma")]
pub unsafe fn lbs_fma(palette: &[Mat4], b: &Batch<'_>, out: &mut Out<'_>, mode: NormalMode) {
    let (k, joints, w, positions, normals) = (b.k, b.joints, b.weights, b.positions, b.normals);
    let (out_positions, out_normals) = (&mut *out.positions, &mut *out.normals);
    let m = palette.as_ptr() as *const f32;
    let n = positions.len();
    let with_normals = !normals.is_empty();
    for v in 0..n {
        let last = v + 1 == n;
        let js = joints.as_ptr().add(v * k);
        let ws = w.as_ptr().add(v * k);
        // Two columns a 256-bit register: columns 0 and 1, then 2 and 3.
        let cols =
            |i: usize, half: usize| _mm256_loadu_ps(m.add(*js.add(i) as usize * 16 + half * 8));
        let w0 = _mm256_broadcast_ss(&*ws);
        let (mut lo, mut hi) = (_mm256_mul_ps(cols(0, 0), w0), _mm256_mul_ps(cols(0, 1), w0));
        for i in 1..k {
            let wi = _mm256_broadcast_ss(&*ws.add(i));
            lo = _mm256_fmadd_ps(cols(i, 0), wi, lo);
            hi = _mm256_fmadd_ps(cols(i, 1), wi, hi);
        }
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

#[inline(always)]
unsafe fn dot4(a: __m128, b: __m128) -> __m128 {
    let m = _mm_mul_ps(a, b);
    let s = _mm_add_ps(m, splat::<0b10_11_00_01>(m));
    _mm_add_ps(s, splat::<0b01_00_11_10>(s))
}

/// The DQS kernel for rigid palettes (see [`super::dqs`] for the equations). Safety:
/// as [`lbs_fma`], with `rigid` the palette's dual quaternions.
#[target_feature(enable = "avx2,fma")]
pub unsafe fn dqs_fma(rigid: &[DualQuat], b: &Batch<'_>, out: &mut Out<'_>) {
    let (k, joints, w, positions, normals) = (b.k, b.joints, b.weights, b.positions, b.normals);
    let (out_positions, out_normals) = (&mut *out.positions, &mut *out.normals);
    let q = rigid.as_ptr() as *const f32;
    let n = positions.len();
    let with_normals = !normals.is_empty();
    let sign = _mm_set1_ps(-0.0);
    for v in 0..n {
        let last = v + 1 == n;
        let js = joints.as_ptr().add(v * k);
        let ws = w.as_ptr().add(v * k);
        let pivot = _mm_loadu_ps(q.add(*js as usize * 8));
        let (mut real, mut dual) = (_mm_setzero_ps(), _mm_setzero_ps());
        for i in 0..k {
            let base = q.add(*js.add(i) as usize * 8);
            let (r, d) = (_mm_loadu_ps(base), _mm_loadu_ps(base.add(4)));
            // The weight with the sign of r · pivot: the hemisphere of the pivot.
            let s = _mm_xor_ps(
                _mm_broadcast_ss(&*ws.add(i)),
                _mm_and_ps(dot4(r, pivot), sign),
            );
            real = _mm_fmadd_ps(r, s, real);
            dual = _mm_fmadd_ps(d, s, dual);
        }
        let x = dot4(real, real);
        let y = _mm_rsqrt_ps(x);
        let inv = _mm_mul_ps(
            _mm_mul_ps(_mm_set1_ps(0.5), y),
            _mm_fnmadd_ps(_mm_mul_ps(x, y), y, _mm_set1_ps(3.0)),
        );
        let (r, d) = (_mm_mul_ps(real, inv), _mm_mul_ps(dual, inv));
        let (wr, e) = (splat::<0b11_11_11_11>(r), splat::<0b11_11_11_11>(d));
        // p + 2 r × (r × p + w p), and the translation 2 (w d - e r + r × d).
        let rotate = |p: __m128| {
            let t = _mm_fmadd_ps(wr, p, cross(r, p));
            _mm_fmadd_ps(_mm_set1_ps(2.0), cross(r, t), p)
        };
        let two = _mm_set1_ps(2.0);
        let tr = _mm_mul_ps(
            two,
            _mm_add_ps(_mm_fmsub_ps(wr, d, _mm_mul_ps(e, r)), cross(r, d)),
        );
        let p = load3(positions, v, last);
        store3(out_positions, v, _mm_add_ps(rotate(p), tr), last);
        if with_normals {
            let nv = load3(normals, v, last);
            store3(out_normals, v, normalize3(rotate(nv)), last);
        }
    }
}
