//! Sine and cosine of half an angle given in degrees, `x = deg · π/360`: what each
//! rotation channel of a BVH frame becomes in a quaternion, `(sin x · axis, cos x)`.
//!
//! The reduction to `[-π/4, π/4]` happens in degrees, `d = deg - 180 n` with `n` the
//! integer nearest `deg/180`, which is exact in f32 (`180 n` is an integer below 2^24
//! and, by Sterbenz's lemma, the difference of two floats within a factor 2 of each
//! other is exact). Then Taylor polynomials of degree 9 and 10 in `r = d · π/360`,
//! whose remainders are below 2e-9 for `|r| ≤ π/4`: within 2e-7 of the exact values.
//! The quadrant `q = n mod 4` swaps and negates them: `(s, c)`, `(c, -s)`, `(-s, -c)`,
//! `(-c, s)`. No branch and no table, so that a slice runs eight lanes at a time; the
//! rare angle of 2^22 degrees or more (or a NaN) is redone in f64.

use std::f32::consts::PI;

/// Angles from here on (about 11,650 turns) are redone in f64.
const LIMIT: f32 = 4_194_304.0;

/// `1.5 · 2^23`: adding it rounds an f32 below 2^22 to the nearest integer (ties to
/// even) and leaves that integer, two's complement, in the low mantissa bits.
const ROUND: f32 = 12_582_912.0;

/// `(sin x, cos x)` with `x = deg · π/360`, within 2e-7, for any finite `deg`.
#[inline]
pub fn half_sin_cos_deg(deg: f32) -> (f32, f32) {
    if needs_exact(deg) {
        exact(deg)
    } else {
        lanes(deg)
    }
}

/// [`half_sin_cos_deg`] of each angle of `deg` into `sin` and `cos` (all three of one
/// length; only the common length is written).
pub fn half_sin_cos_deg_slice(deg: &[f32], sin: &mut [f32], cos: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the processor has AVX2 and FMA (checked above).
        let big = unsafe { slice_avx2(deg, sin, cos) };
        if big {
            redo_big(deg, sin, cos);
        }
        return;
    }
    if slice_lanes(deg, sin, cos) {
        redo_big(deg, sin, cos);
    }
}

/// One lane, valid below [`LIMIT`]: the reduction, the polynomials, the quadrant.
#[inline(always)]
fn lanes(deg: f32) -> (f32, f32) {
    let rounded = deg * (1.0 / 180.0) + ROUND;
    let n = rounded - ROUND;
    let q = rounded.to_bits() & 3;
    let r = (deg - n * 180.0) * (PI / 360.0);
    let r2 = r * r;
    let s = r + r
        * r2
        * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362880.0))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0 + r2 * (-1.0 / 3628800.0)))));
    // Odd quadrants swap sine and cosine; q = 2, 3 negate the sine, q = 1, 2 the cosine.
    let odd = (q & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let s = (sb & !odd) | (cb & odd);
    let c = (cb & !odd) | (sb & odd);
    let s_sign = (q & 2) << 30;
    let c_sign = ((q ^ (q >> 1)) & 1) << 31;
    (f32::from_bits(s ^ s_sign), f32::from_bits(c ^ c_sign))
}

/// Whether [`lanes`] does not hold for `deg`: 2^22 degrees or more, or NaN.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // true for NaN as well
fn needs_exact(deg: f32) -> bool {
    !(deg.abs() < LIMIT)
}

/// The angle reduced modulo 720° (exactly, in f64) and its sine and cosine in f64.
#[cold]
fn exact(deg: f32) -> (f32, f32) {
    let (s, c) = ((deg as f64 % 720.0) * (std::f64::consts::PI / 360.0)).sin_cos();
    (s as f32, c as f32)
}

/// Every lane of the slices; whether some angle needs [`exact`]. The body the compiler
/// vectorises, once with AVX2 and FMA and once without.
#[inline(always)]
fn slice_lanes(deg: &[f32], sin: &mut [f32], cos: &mut [f32]) -> bool {
    let n = deg.len().min(sin.len()).min(cos.len());
    let (deg, sin, cos) = (&deg[..n], &mut sin[..n], &mut cos[..n]);
    let mut big = false;
    for i in 0..n {
        let (s, c) = lanes(deg[i]);
        sin[i] = s;
        cos[i] = c;
        big |= needs_exact(deg[i]);
    }
    big
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn slice_avx2(deg: &[f32], sin: &mut [f32], cos: &mut [f32]) -> bool {
    slice_lanes(deg, sin, cos)
}

#[cold]
fn redo_big(deg: &[f32], sin: &mut [f32], cos: &mut [f32]) {
    for ((&d, s), c) in deg.iter().zip(sin).zip(cos) {
        if needs_exact(d) {
            (*s, *c) = exact(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(deg: f32) -> (f64, f64) {
        ((deg as f64 % 720.0) * (std::f64::consts::PI / 360.0)).sin_cos()
    }

    fn angles() -> Vec<f32> {
        let mut v = vec![
            0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 270.0, 360.0, 540.0, 720.0, -720.0, 89.99,
            90.01, 179.999, 1e-30, 45.0, -135.0, 1e6, -3e6, 4194303.0, 4194304.0, 1e7, -1e9,
            3.4e38, -3.4e38,
        ];
        // Every quarter turn boundary and its neighbours over several turns, and a
        // pseudo-random spread as motion capture gives.
        for k in -12..=12 {
            let b = k as f32 * 90.0;
            v.extend([b, b.next_up(), b.next_down(), b + 45.0]);
        }
        let mut x = 0x9e37_79b9u32;
        for _ in 0..5000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            v.push((x as f32 / u32::MAX as f32 - 0.5) * 2000.0);
        }
        v
    }

    #[test]
    fn within_2e_7_of_f64_everywhere() {
        for d in angles() {
            let (s, c) = half_sin_cos_deg(d);
            let (rs, rc) = reference(d);
            assert!(
                (s as f64 - rs).abs() < 2e-7 && (c as f64 - rc).abs() < 2e-7,
                "{d}: ({s}, {c}) vs ({rs}, {rc})"
            );
        }
    }

    #[test]
    fn slice_matches_one_at_a_time_bit_for_bit() {
        let deg = angles();
        let (mut s, mut c) = (vec![0.0; deg.len()], vec![0.0; deg.len()]);
        half_sin_cos_deg_slice(&deg, &mut s, &mut c);
        let (mut s2, mut c2) = (vec![0.0; deg.len()], vec![0.0; deg.len()]);
        if slice_lanes(&deg, &mut s2, &mut c2) {
            redo_big(&deg, &mut s2, &mut c2);
        }
        for i in 0..deg.len() {
            let (a, b) = half_sin_cos_deg(deg[i]);
            assert_eq!((s[i].to_bits(), c[i].to_bits()), (a.to_bits(), b.to_bits()));
            assert_eq!(
                (s2[i].to_bits(), c2[i].to_bits()),
                (a.to_bits(), b.to_bits())
            );
        }
    }

    #[test]
    fn short_outputs_are_not_overrun() {
        let deg = [30.0f32; 9];
        let (mut s, mut c) = ([7.0f32; 4], [7.0f32; 9]);
        half_sin_cos_deg_slice(&deg, &mut s, &mut c);
        assert!(s.iter().all(|&v| (v as f64 - 0.2588190451).abs() < 1e-6));
        assert!(c[..4].iter().all(|&v| v != 7.0) && c[4..].iter().all(|&v| v == 7.0));
    }
}
