//! Decimal numbers in text files, parsed to correctly rounded f32.
//!
//! Motion capture writes numbers like `-12.345678`: a sign, at most 19 digits, a point.
//! Those take a fast path: the digits as an integer `m < 2^53`, then `d = m · 10^-k` in
//! f64 (a multiplication: a division would stall the loop), within 2 f64 ulps of the
//! exact value, then rounded to f32. Each f32 rounding boundary (a midpoint between two
//! f32 values) is an f64; when `d` is more than 4 ulps from every boundary, the exact
//! value rounds to the same f32, so the result is the correctly rounded f32. Numbers
//! near a boundary, exponents and long mantissas go to `fast-float2` (Eisel-Lemire).

const NEG_POW10: [f64; 23] = [
    1e0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14,
    1e-15, 1e-16, 1e-17, 1e-18, 1e-19, 1e-20, 1e-21, 1e-22,
];

/// Whitespace that may end a number.
#[inline(always)]
pub fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// The finite number starting at `bytes[pos]` and ending at whitespace or the end of
/// the text: `Some((value, end))`, or `None` when the token there is not a finite
/// decimal number.
#[inline(always)]
pub fn parse_f32_at(bytes: &[u8], pos: usize) -> Option<(f32, usize)> {
    match fast_path(bytes, pos) {
        Some(r) => Some(r),
        None => slow_path(bytes, pos),
    }
}

#[inline(always)]
fn fast_path(bytes: &[u8], mut p: usize) -> Option<(f32, usize)> {
    let neg = match bytes.get(p) {
        Some(b'-') => {
            p += 1;
            true
        }
        Some(b'+') => {
            p += 1;
            false
        }
        _ => false,
    };
    let mut m: u64 = 0;
    let mut digits = 0usize;
    while let Some(&b) = bytes.get(p) {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        m = m.wrapping_mul(10).wrapping_add(d as u64);
        digits += 1;
        p += 1;
    }
    let mut frac = 0usize;
    if bytes.get(p) == Some(&b'.') {
        p += 1;
        while let Some(&b) = bytes.get(p) {
            let d = b.wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            m = m.wrapping_mul(10).wrapping_add(d as u64);
            frac += 1;
            p += 1;
        }
    }
    let total = digits + frac;
    if total == 0 || total > 19 || frac > 22 || m > (1u64 << 53) {
        return None;
    }
    if let Some(&b) = bytes.get(p) {
        if !is_space(b) {
            return None;
        }
    }
    Some((rounded(m, frac, neg)?, p))
}

/// `±m · 10^-frac` as the correctly rounded f32, or `None` when the f64 product is too
/// near an f32 rounding boundary to tell.
#[inline(always)]
pub(crate) fn rounded(m: u64, frac: usize, neg: bool) -> Option<f32> {
    // m < 2^53: as i64, one conversion instruction (u64 takes several without AVX-512).
    let d = (m as i64) as f64 * NEG_POW10[frac];
    // The 29 low bits of the f64 mantissa are those f32 drops; 0x1000_0000 is the
    // midpoint. Near it, the exact value might round the other way.
    // Within 4 of it: one unsigned comparison.
    let low = d.to_bits() & 0x1fff_ffff;
    if low.wrapping_sub(0x1000_0000 - 4) <= 8 {
        return None;
    }
    // The sign as a bit, not a branch: signs in motion capture follow no pattern.
    Some(f32::from_bits((d as f32).to_bits() | (neg as u32) << 31))
}

/// The digits of a number's body (its bytes after any sign: digits and at most one
/// point) as the integer they spell, `m` of `m · 10^-frac`: the 16 bytes at `p` minus
/// `'0'`, shuffled by [`BODY_SHUFFLE`] so that the digits sit at the right end of the
/// register without the point and everything else is zero, then multiply-adds join
/// neighbours into 2-, 4- and 8-digit groups (`10a + b`, `100a + b`, `10^4 a + b`)
/// and `m = hi · 10^8 + lo`. No loop, and no branch on the length.
///
/// # Safety
/// The processor has the AVX2 generation ([`crate::cpu::has_avx2`]), 16 bytes are
/// readable at `p`, the body is `len` bytes (1 to 15) of which the last `frac` follow
/// its one point (`frac` = 16: no point) and the others are digits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn body_digits_16(p: *const u8, len: usize, frac: usize) -> u64 {
    use std::arch::x86_64::*;
    debug_assert!((1..16).contains(&len) && (frac < len || frac == 16));
    let v = _mm_loadu_si128(p as *const __m128i);
    // In bounds by the contract above.
    let order = _mm_loadu_si128(
        BODY_SHUFFLE.get_unchecked(len).get_unchecked(frac).as_ptr() as *const __m128i
    );
    let x = _mm_shuffle_epi8(_mm_sub_epi8(v, _mm_set1_epi8(b'0' as i8)), order);
    let x = _mm_maddubs_epi16(x, _mm_set1_epi16(0x010a));
    let x = _mm_madd_epi16(x, _mm_set1_epi32(0x0001_0064));
    let x = _mm_packus_epi32(x, x);
    let x = _mm_madd_epi16(x, _mm_set1_epi32(0x0001_2710));
    let hi_lo = _mm_cvtsi128_si64(x) as u64;
    (hi_lo & 0xffff_ffff) * 100_000_000 + (hi_lo >> 32)
}

/// `BODY_SHUFFLE[len][frac]`: for a body of `len` bytes whose last `frac` follow a
/// point (16: none), the byte shuffle that puts its digits at the end of 16 bytes in
/// order, without the point; 0x80 (zero) before them.
#[cfg(target_arch = "x86_64")]
static BODY_SHUFFLE: [[[u8; 16]; 17]; 16] = body_shuffles();

#[cfg(target_arch = "x86_64")]
const fn body_shuffles() -> [[[u8; 16]; 17]; 16] {
    let mut t = [[[0x80u8; 16]; 17]; 16];
    let mut len = 1;
    while len < 16 {
        let mut frac = 0;
        while frac <= 16 {
            if frac < len || frac == 16 {
                // The point's index in the body, or none.
                let point = if frac == 16 {
                    usize::MAX
                } else {
                    len - 1 - frac
                };
                // Fill from the right: the last digit goes to byte 15.
                let (mut src, mut dst) = (len, 16);
                while src > 0 {
                    src -= 1;
                    if src != point {
                        dst -= 1;
                        t[len][frac][dst] = src as u8;
                    }
                }
            }
            frac += 1;
        }
        len += 1;
    }
    t
}

#[cold]
fn slow_path(bytes: &[u8], pos: usize) -> Option<(f32, usize)> {
    let rest = &bytes[pos..];
    let end = rest.iter().position(|&b| is_space(b)).unwrap_or(rest.len());
    match fast_float2::parse::<f32, _>(&rest[..end]) {
        Ok(v) if v.is_finite() => Some((v, pos + end)),
        _ => None,
    }
}

/// A whole token as a finite f32.
pub fn parse_f32(token: &[u8]) -> Option<f32> {
    match parse_f32_at(token, 0) {
        Some((v, end)) if end == token.len() => Some(v),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_std_on_many_forms() {
        let cases = [
            "0",
            "-0",
            "1",
            "-1",
            ".5",
            "-.0083333",
            "0.0083333",
            "1e-05",
            "4.0020632E-7",
            "+2",
            "123456789.123456789",
            "16777217",
            "3.4028235e38",
            "1.17549435e-38",
            "1.4e-45",
            "0.000000000000000000000000000000000000000001",
            "12345678901234567890",
            "7.",
            "-90.000000",
        ];
        for s in cases {
            let got = parse_f32(s.as_bytes()).unwrap_or_else(|| panic!("{s}"));
            let want: f32 = s.parse().unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{s}");
        }
    }

    #[test]
    fn rejects_non_numbers_and_non_finite() {
        for s in [
            "",
            "-",
            ".",
            "nan",
            "inf",
            "-infinity",
            "1.5x",
            "1,5",
            "0x10",
            "1e400",
            "--1",
            "1.2.3",
        ] {
            assert_eq!(parse_f32(s.as_bytes()), None, "{s}");
        }
    }

    #[test]
    fn numbers_inside_longer_text_agree_with_std() {
        // Numbers followed by more text, so that the eight-byte reads are taken: every
        // split of up to ten digits before and after the point, signs, and endings.
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let (ni, nf) = ((x % 11) as usize, ((x >> 8) % 11) as usize);
            // Sometimes all nines: sixteen of them pass 2^53.
            let nines = (x >> 20).is_multiple_of(5);
            let digits: String = (0..ni + nf)
                .map(|i| match nines {
                    true => '9',
                    false => char::from(b'0' + ((x >> (16 + 3 * (i % 15))) % 10) as u8),
                })
                .collect();
            let sign = ["", "-", "+"][((x >> 60) % 3) as usize];
            let point = if (x >> 62) & 1 == 0 || nf > 0 {
                "."
            } else {
                ""
            };
            let s = format!("{sign}{}{point}{}", &digits[..ni], &digits[ni..]);
            let end = [" 17.25 -3.5\n", "\n", "\t0", "x 1 2 3 4 5 6"][((x >> 56) % 4) as usize];
            let text = format!("{s}{end}");
            let want = s.parse::<f32>().ok();
            for got in [parse_f32_at(text.as_bytes(), 0)] {
                if end.starts_with('x') {
                    assert_eq!(got.map(|g| g.0), None, "{text:?}");
                    continue;
                }
                match (got, want) {
                    (Some((g, e)), Some(w)) => {
                        assert_eq!(g.to_bits(), w.to_bits(), "{text:?}");
                        assert_eq!(e, s.len(), "{text:?}");
                    }
                    (None, None) => {}
                    (g, w) => panic!("{text:?}: {g:?} vs {w:?}"),
                }
            }
        }
    }

    /// Every body length and point place against the integer its digits spell.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn body_digits_spell_the_integer_for_every_length_and_point() {
        if !crate::cpu::has_avx2() {
            return;
        }
        let mut x: u64 = 0x1234_5678_9abc_def1;
        for len in 1..16usize {
            for frac in (0..len).chain([16]) {
                for _ in 0..50 {
                    let mut body = [b' '; 32];
                    let mut want: u64 = 0;
                    for (i, b) in body[..len].iter_mut().enumerate() {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        if frac != 16 && i == len - 1 - frac {
                            *b = b'.';
                        } else {
                            let d = (x % 10) as u8;
                            *b = b'0' + d;
                            want = want * 10 + d as u64;
                        }
                    }
                    // SAFETY: AVX2 (checked); 32 bytes readable; the body as promised.
                    let got = unsafe { body_digits_16(body.as_ptr(), len, frac) };
                    assert_eq!(
                        got,
                        want,
                        "{:?} frac {frac}",
                        std::str::from_utf8(&body[..len])
                    );
                }
            }
        }
    }

    #[test]
    fn correctly_rounded_on_random_decimals() {
        // A deterministic sweep of 7- to 17-digit decimals, compared with std's parser.
        let mut x: u64 = 0x9e3779b97f4a7c15;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let digits = 7 + (x % 11) as usize;
            let m = x % 10u64.pow(digits as u32);
            let k = (x >> 40) as usize % (digits + 1);
            let s = format!("{m:0digits$}");
            let s = format!("{}.{}", &s[..digits - k], &s[digits - k..]);
            let got = parse_f32(s.as_bytes()).unwrap();
            let want: f32 = s.parse().unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{s}");
        }
    }
}
