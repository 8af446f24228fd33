//! The frame lines read 64 bytes at a time, for the common case: plain numbers
//! between blanks, LF or CRLF line ends, `per_frame` values a line.
//!
//! Each window of 64 bytes is classified with AVX2 into bit masks (whitespace, LF,
//! CR, points, signs, anything else); a token starts where a non-space follows a
//! space, `starts = !ws & (ws << 1 | 1)`, and ends where a space follows a non-space.
//! The window reads the tokens that end in it (the starts and the ends are visited
//! together by clearing their lowest bits) and the next window starts at the first
//! that does not. A number's length, sign and point come from the masks, and its
//! digits from [`body_digits_16`](crate::io::number::body_digits_16) (no loop, no branch on the length), so finding the
//! next number depends on no byte of the one before and the processor reads several
//! at once; the byte-by-byte reader waits on each number's end before it can begin
//! the next. Line ends count the tokens before them (a popcount) to check that each
//! line holds `per_frame` values or none.
//!
//! A token the fast reading cannot take (an exponent, more than 15 characters, too
//! near an f32 rounding boundary) goes to
//! [`parse_f32_at`](crate::io::number::parse_f32_at). Anything else (a word, a lone
//! CR, a line of the wrong length, a token of 64 bytes) makes [`scan`] stop at the
//! start of the line it was in, and the careful reader goes on from there, with lines
//! and columns for its errors: a truncated last line costs the careful reading of
//! that line, not of the whole text. What the scanner read, it read as the careful
//! reader does.

/// What [`scan`] read: the frame lines of `bytes[start..end]`.
pub(super) struct Scanned {
    /// Frame lines read.
    pub read: usize,
    /// The line number of the last frame line, if any.
    pub last_data_line: Option<usize>,
    /// Where it stopped: the end of the text, or the start of a line it could not
    /// read (`start` itself if that was the first).
    pub end: usize,
    /// The line number there, and where that line starts.
    pub line: usize,
    pub line_start: usize,
}

impl Scanned {
    /// Nothing read yet: stopped at `start`, on line `line` starting at `line_start`.
    fn nothing(start: usize, line: usize, line_start: usize) -> Scanned {
        Scanned {
            read: 0,
            last_data_line: None,
            end: start,
            line,
            line_start,
        }
    }
}

/// Reads the frame lines of `bytes[start..]` (at a token boundary on line `line`,
/// which starts at `line_start`), appending their values to `values`, up to the end
/// or to the first line that is not plain frame values (the processor lacking AVX2:
/// none).
pub(super) fn scan(
    bytes: &[u8],
    start: usize,
    (line, line_start): (usize, usize),
    per_frame: usize,
    values: &mut Vec<f32>,
) -> Scanned {
    #[cfg(target_arch = "x86_64")]
    if per_frame > 0 && crate::cpu::has_avx2() {
        // Safety: the processor has the AVX2 generation.
        return unsafe { x86::scan(bytes, start, (line, line_start), per_frame, values) };
    }
    let _ = (bytes, per_frame, values);
    Scanned::nothing(start, line, line_start)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Scanned;
    use crate::io::number::{body_digits_16, parse_f32_at, rounded};
    use std::arch::x86_64::*;

    /// What each of 64 bytes is, a bit each.
    struct Masks {
        /// Whitespace as `number::is_space`: ' ' and 9..=13.
        ws: u64,
        lf: u64,
        cr: u64,
        /// Bytes that are neither whitespace, a digit, nor a point.
        other: u64,
        point: u64,
        /// `-` or `+`, and `-`.
        sign: u64,
        minus: u64,
    }

    struct State<'v> {
        values: &'v mut Vec<f32>,
        /// The length of `values` before the scan.
        base: usize,
        per_frame: usize,
        /// Tokens so far, and before the current line.
        tokens: usize,
        line_tokens: usize,
        /// The current line: its number and start in `found`, and where to go on from
        /// if it cannot be read (`found.end`).
        found: Scanned,
    }

    impl State<'_> {
        /// A line ends with `tokens` tokens before its end: it holds a frame or nothing.
        #[inline(always)]
        fn end_line(&mut self, tokens: usize) -> Option<()> {
            let n = tokens - self.line_tokens;
            if n == self.per_frame {
                self.found.read += 1;
                self.found.last_data_line = Some(self.found.line);
            } else if n != 0 {
                return None;
            }
            self.line_tokens = tokens;
            Some(())
        }

        /// Stops at the start of the current line: the values of the lines before it
        /// are kept, its own dropped.
        fn stop(self) -> Scanned {
            self.values.truncate(self.base + self.line_tokens);
            self.found
        }
    }

    /// Safety: AVX2 generation.
    #[target_feature(enable = "avx2,bmi1,bmi2,popcnt")]
    pub(super) unsafe fn scan(
        bytes: &[u8],
        start: usize,
        (line, line_start): (usize, usize),
        per_frame: usize,
        values: &mut Vec<f32>,
    ) -> Scanned {
        let mut st = State {
            base: values.len(),
            values,
            per_frame,
            tokens: 0,
            line_tokens: 0,
            found: Scanned::nothing(start, line, line_start),
        };
        // Windows of 64 bytes from a token boundary each; a window reads the tokens
        // that end in it, and the next starts at the first that does not. A token is
        // read from the 16 bytes at its start: the text while 80 bytes remain, then
        // the rest copied into spaces.
        let mut at = start;
        while at + 80 <= bytes.len() {
            match window(&mut st, bytes, at, at) {
                Some(read) => at += read,
                None => return st.stop(),
            }
        }
        let rest = &bytes[at..];
        let mut padded = [b' '; 160];
        padded[..rest.len()].copy_from_slice(rest);
        let mut k = 0;
        while k < rest.len() {
            match window(&mut st, &padded, k, at + k) {
                Some(read) => k += read,
                None => return st.stop(),
            }
        }
        // The last line, when no line end follows it.
        if st.end_line(st.tokens).is_none() {
            return st.stop();
        }
        st.found.end = bytes.len();
        st.found
    }

    /// The masks of the 64 bytes at `p`.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn classify(p: *const u8) -> Masks {
        let lo = classify32(p);
        let hi = classify32(p.add(32));
        let join = |l: u32, h: u32| l as u64 | (h as u64) << 32;
        Masks {
            ws: join(lo[0], hi[0]),
            lf: join(lo[1], hi[1]),
            cr: join(lo[2], hi[2]),
            other: join(lo[3], hi[3]),
            point: join(lo[4], hi[4]),
            sign: join(lo[5], hi[5]),
            minus: join(lo[6], hi[6]),
        }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn classify32(p: *const u8) -> [u32; 7] {
        let v = _mm256_loadu_si256(p as *const __m256i);
        let is = |b: u8| _mm256_cmpeq_epi8(v, _mm256_set1_epi8(b as i8));
        // x in lo..=lo + n as one unsigned comparison.
        let within = |lo: u8, n: u8| {
            let d = _mm256_sub_epi8(v, _mm256_set1_epi8(lo as i8));
            _mm256_cmpeq_epi8(_mm256_min_epu8(d, _mm256_set1_epi8(n as i8)), d)
        };
        let ws = _mm256_or_si256(within(9, 4), is(b' '));
        let point = is(b'.');
        let known = _mm256_or_si256(_mm256_or_si256(ws, point), within(b'0', 9));
        let minus = is(b'-');
        [
            _mm256_movemask_epi8(ws) as u32,
            _mm256_movemask_epi8(is(b'\n')) as u32,
            _mm256_movemask_epi8(is(b'\r')) as u32,
            !_mm256_movemask_epi8(known) as u32,
            _mm256_movemask_epi8(point) as u32,
            _mm256_movemask_epi8(_mm256_or_si256(minus, is(b'+'))) as u32,
            _mm256_movemask_epi8(minus) as u32,
        ]
    }

    /// One window: the tokens ending in `src[at..at + 64]`, which is `bytes[abs..]`
    /// of the text (16 more bytes readable in `src`), and the line ends before the
    /// first token that does not end in it. Returns how far it read.
    #[target_feature(enable = "avx2,bmi1,bmi2,popcnt")]
    #[inline]
    unsafe fn window(st: &mut State, src: &[u8], at: usize, abs: usize) -> Option<usize> {
        debug_assert!(at + 80 <= src.len());
        let p = src.as_ptr().add(at);
        let m = classify(p);
        let ws = m.ws;
        // The window starts at a token boundary: a token starts at a non-space after
        // a space, and ends at a space after a non-space.
        let all = !ws & (ws << 1 | 1);
        let ends = ws & !(ws << 1 | 1);
        // The last token may go on past the window: the next window starts there.
        // So does a CR as the last byte, to see its LF.
        let mut read = match all.count_ones() > ends.count_ones() {
            true => 63 - all.leading_zeros() as usize,
            false => 64,
        };
        if read == 0 {
            // A token of 64 bytes or more.
            return None;
        }
        read -= (read == 64 && m.cr >> 63 != 0) as usize;
        let below = u64::MAX >> (64 - read);
        let starts = all & below;
        let n = starts.count_ones() as usize;
        // Every CR is followed by an LF.
        if m.cr & !(m.lf >> 1) & below != 0 {
            return None;
        }
        // Bytes other than whitespace, digits, a point, or a sign that starts a token
        // (an exponent, a word): their tokens go to `parse_f32_at`.
        let odd = m.other & !(m.sign & starts);
        st.values.reserve(n);
        let out = st.values.as_mut_ptr().add(st.values.len());
        let (mut s, mut e, mut i) = (starts, ends, 0);
        while s != 0 {
            let k = s.trailing_zeros() as usize;
            let len = e.trailing_zeros() as usize - k;
            let signed = ((m.sign >> k) & 1) as usize;
            let points = _bzhi_u64(m.point >> k, len as u32);
            let pointed = (points != 0) as usize;
            // Digits after the point; 16 without one.
            let frac = match pointed {
                1 => len.wrapping_sub(1 + points.trailing_zeros() as usize),
                _ => 16,
            };
            let body = len.wrapping_sub(signed);
            // At most one point, one digit or more, at most 15 bytes after the sign.
            let plain = (points & points.wrapping_sub(1) == 0)
                & (body > pointed)
                & (len < 16)
                & (_bzhi_u64(odd >> k, len as u32) == 0);
            let v = match plain {
                true => rounded(
                    body_digits_16(p.add(k + signed), body, frac),
                    frac & 15,
                    (m.minus >> k) & 1 != 0,
                ),
                false => None,
            };
            let v = match v {
                Some(v) => v,
                None => parse_f32_at(src, at + k)?.0,
            };
            // Within the `n` reserved.
            out.add(i).write(v);
            i += 1;
            s &= s - 1;
            e &= e - 1;
        }
        st.values.set_len(st.values.len() + n);
        // Then the line ends (after the values: a bad value above leaves the current
        // line where it was, the line to go on from).
        let mut lines = m.lf & below;
        while lines != 0 {
            let k = lines.trailing_zeros();
            st.end_line(st.tokens + (starts & ((1u64 << k) - 1)).count_ones() as usize)?;
            st.found.line += 1;
            st.found.line_start = abs + k as usize + 1;
            st.found.end = st.found.line_start;
            lines &= lines - 1;
        }
        st.tokens += n;
        Some(read)
    }
}
