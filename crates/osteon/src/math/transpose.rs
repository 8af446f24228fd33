//! Rows to columns: `dst[c * rows + r] = src[r * cols + c]`, in tiles of 8 × 8 with
//! AVX2 (eight loads, 24 shuffles, eight stores a tile, where element by element is
//! 64 loads and 64 scattered stores), the edges element by element; and the register
//! transposes between eight rows of four floats (quaternions, points) and four
//! registers of eight lanes, for the kernels that work eight lanes wide.

/// `dst[c * rows + r] = src[r * cols + c]` for the `rows × cols` matrix in `src`.
pub fn transpose(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) {
    let (src, dst) = (&src[..rows * cols], &mut dst[..rows * cols]);
    let d = dst.as_mut_ptr();
    // SAFETY: row r of `src` is `cols` floats from r * cols, row c of the result
    // `rows` floats from c * rows, all inside the slices; distinct rows are disjoint.
    unsafe { transpose_rows(src.as_ptr(), cols, rows, cols, |c| d.add(c * rows)) }
}

/// Strided: `dst(c)[r] = src[r * stride + c]` for `r < rows`, `c < cols`, `dst(c)` the
/// start of result row c (rows of a larger matrix, or scattered: the distance
/// matrix's mirrored columns).
///
/// # Safety
/// `src` is readable at `r * stride + c` for every `r < rows`, `c < cols`; each
/// `dst(c)` writable for `rows` floats, none overlapping another or the source, and
/// nothing else accesses them meanwhile.
pub(crate) unsafe fn transpose_rows(
    src: *const f32,
    stride: usize,
    rows: usize,
    cols: usize,
    dst: impl Fn(usize) -> *mut f32,
) {
    let (mut r0, mut c0) = (0, 0);
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the processor has AVX2; the tiles are inside (the caller's promise).
        unsafe { tiles_avx2(src, stride, rows, cols, &dst) };
        (r0, c0) = (rows / 8 * 8, cols / 8 * 8);
    }
    // What the tiles left: the columns right of them, then the rows below.
    for r in 0..r0 {
        for c in c0..cols {
            unsafe { *dst(c).add(r) = *src.add(r * stride + c) };
        }
    }
    for r in r0..rows {
        for c in 0..cols {
            unsafe { *dst(c).add(r) = *src.add(r * stride + c) };
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tiles_avx2(
    s: *const f32,
    stride: usize,
    rows: usize,
    cols: usize,
    dst: &impl Fn(usize) -> *mut f32,
) {
    use std::arch::x86_64::*;
    for r in (0..rows / 8 * 8).step_by(8) {
        for c in (0..cols / 8 * 8).step_by(8) {
            let tile: [__m256; 8] =
                std::array::from_fn(|i| _mm256_loadu_ps(s.add((r + i) * stride + c)));
            for (i, v) in transpose8(&tile).into_iter().enumerate() {
                _mm256_storeu_ps(dst(c + i).add(r), v);
            }
        }
    }
}

/// Eight rows of eight floats into eight columns (the skinning kernels' blended rows,
/// the tiles above).
///
/// # Safety
/// The processor has AVX2; called only from functions built for it (it is inlined
/// into them, and takes their features).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn transpose8(
    r: &[std::arch::x86_64::__m256; 8],
) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(s0, s4),
        _mm256_permute2f128_ps::<0x20>(s1, s5),
        _mm256_permute2f128_ps::<0x20>(s2, s6),
        _mm256_permute2f128_ps::<0x20>(s3, s7),
        _mm256_permute2f128_ps::<0x31>(s0, s4),
        _mm256_permute2f128_ps::<0x31>(s1, s5),
        _mm256_permute2f128_ps::<0x31>(s2, s6),
        _mm256_permute2f128_ps::<0x31>(s3, s7),
    ]
}

/// Eight rows of four floats (x, y, z, w) to four registers of eight lanes: the x of
/// every row, then y, z, w. Rows k and k + 4 share a register (four inserts), then
/// the 4 × 4 transpose of [`lanes_to_rows`] in each half, its own inverse.
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn rows_to_lanes(
    r: [std::arch::x86_64::__m128; 8],
) -> [std::arch::x86_64::__m256; 4] {
    use std::arch::x86_64::*;
    let pair = |lo: __m128, hi: __m128| _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi);
    lanes_to_rows(
        pair(r[0], r[4]),
        pair(r[1], r[5]),
        pair(r[2], r[6]),
        pair(r[3], r[7]),
    )
}

/// Four registers of eight lanes (x, y, z, w) to eight rows of four, by a 4 × 4
/// transpose in each half (four unpacks, four shuffles): rows 0 to 3 in the low halves
/// of the four registers returned, 4 to 7 in the high halves.
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn lanes_to_rows(
    x: std::arch::x86_64::__m256,
    y: std::arch::x86_64::__m256,
    z: std::arch::x86_64::__m256,
    w: std::arch::x86_64::__m256,
) -> [std::arch::x86_64::__m256; 4] {
    use std::arch::x86_64::*;
    let (t0, t1) = (_mm256_unpacklo_ps(x, y), _mm256_unpackhi_ps(x, y));
    let (t2, t3) = (_mm256_unpacklo_ps(z, w), _mm256_unpackhi_ps(z, w));
    [
        _mm256_shuffle_ps::<0x44>(t0, t2),
        _mm256_shuffle_ps::<0xee>(t0, t2),
        _mm256_shuffle_ps::<0x44>(t1, t3),
        _mm256_shuffle_ps::<0xee>(t1, t3),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shape_against_the_definition() {
        for rows in 0..20 {
            for cols in 0..20 {
                let src: Vec<f32> = (0..rows * cols).map(|i| i as f32 * 0.5 - 3.0).collect();
                let mut dst = vec![f32::NAN; rows * cols];
                transpose(&src, rows, cols, &mut dst);
                for r in 0..rows {
                    for c in 0..cols {
                        assert_eq!(
                            dst[c * rows + r],
                            src[r * cols + c],
                            "{rows}x{cols} at {r},{c}"
                        );
                    }
                }
            }
        }
    }
}
