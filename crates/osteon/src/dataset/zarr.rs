//! Zarr version 2 on a folder, as much of it as a dataset needs: groups with JSON
//! attributes, and arrays chunked along their first axis, each chunk its C-order
//! bytes byte-shuffled (numcodecs `shuffle`: byte k of every element together, which
//! makes float exponents compressible) then LZ4-compressed (numcodecs `lz4`: a 4-byte
//! little-endian length, then an LZ4 block). zarr-python 2 and 3, xarray (the
//! `_ARRAY_DIMENSIONS` attribute names the axes), zarr.js and tensorstore read it.
//!
//! A chunk is written whole or not at all (a temporary file renamed over it), and the
//! same values always give the same bytes, whichever process writes them: a dataset
//! built on a cluster is byte for byte the one built in one process.

use crate::io::atomic::write_atomic_with;
use crate::io::Error;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The element types the store holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    F32,
    F64,
    I64,
    U8,
}

impl Dtype {
    pub fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 | Dtype::I64 => 8,
            Dtype::U8 => 1,
        }
    }

    /// The NumPy type string of `.zarray`.
    fn code(self) -> &'static str {
        match self {
            Dtype::F32 => "<f4",
            Dtype::F64 => "<f8",
            Dtype::I64 => "<i8",
            Dtype::U8 => "|u1",
        }
    }

    fn parse(s: &str) -> Option<Dtype> {
        [Dtype::F32, Dtype::F64, Dtype::I64, Dtype::U8]
            .into_iter()
            .find(|d| d.code() == s)
    }
}

/// An array's shape, chunking and element type: what `.zarray` says.
#[derive(Debug, Clone, PartialEq)]
pub struct ArrayMeta {
    /// The array's folder.
    pub path: PathBuf,
    pub dtype: Dtype,
    /// Rows (the first axis), then the shape of one row.
    pub rows: usize,
    pub row_shape: Vec<usize>,
    /// Rows per chunk; a chunk holds whole rows.
    pub chunk_rows: usize,
    /// The names of the axes (xarray's dimensions).
    pub dims: Vec<String>,
}

impl ArrayMeta {
    /// Bytes of one row.
    pub fn row_bytes(&self) -> usize {
        self.row_shape.iter().product::<usize>() * self.dtype.size()
    }

    pub fn chunks(&self) -> usize {
        self.rows.div_ceil(self.chunk_rows.max(1))
    }

    fn chunk_key(&self, c: usize) -> PathBuf {
        let mut key = c.to_string();
        for _ in &self.row_shape {
            key.push_str(".0");
        }
        self.path.join(key)
    }

    /// Writes `.zarray` and `.zattrs` (`attrs` plus the axis names).
    pub fn write(&self, attrs: &Value) -> Result<(), Error> {
        std::fs::create_dir_all(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let mut shape = vec![self.rows];
        shape.extend(&self.row_shape);
        let mut chunks = vec![self.chunk_rows.max(1)];
        chunks.extend(&self.row_shape);
        let meta = json!({
            "zarr_format": 2,
            "shape": shape,
            "chunks": chunks,
            "dtype": self.dtype.code(),
            "compressor": {"id": "lz4", "acceleration": ACCELERATION},
            // Every chunk is written: no fill value (xarray would read it as missing).
            "fill_value": null,
            "order": "C",
            "filters": [{"id": "shuffle", "elementsize": self.dtype.size()}],
            "dimension_separator": ".",
        });
        write_json(&self.path.join(".zarray"), &meta)?;
        let mut a = attrs.as_object().cloned().unwrap_or_default();
        a.insert("_ARRAY_DIMENSIONS".into(), json!(self.dims));
        write_json(&self.path.join(".zattrs"), &Value::Object(a))
    }

    /// The metadata of the array at `path` (shape, type, chunking, axis names).
    pub fn read(path: &Path) -> Result<ArrayMeta, Error> {
        let meta = read_json(&path.join(".zarray"))?;
        let attrs = read_json(&path.join(".zattrs")).unwrap_or(json!({}));
        let bad = |m: &str| Error::Invalid {
            path: path.join(".zarray"),
            message: m.to_string(),
        };
        let dims = |k: &str| -> Option<Vec<usize>> {
            meta.get(k)?
                .as_array()?
                .iter()
                .map(|v| v.as_u64().map(|u| u as usize))
                .collect()
        };
        let shape = dims("shape").ok_or_else(|| bad("no shape"))?;
        let chunks = dims("chunks").ok_or_else(|| bad("no chunks"))?;
        let dtype = meta
            .get("dtype")
            .and_then(Value::as_str)
            .and_then(Dtype::parse)
            .ok_or_else(|| bad("a dtype other than <f4, <f8, <i8 or |u1"))?;
        if shape.is_empty() || chunks.len() != shape.len() || chunks[1..] != shape[1..] {
            return Err(bad("chunks other than whole rows"));
        }
        let names = attrs
            .get("_ARRAY_DIMENSIONS")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .map(|v| v.as_str().unwrap_or("").to_string())
                    .collect()
            })
            .unwrap_or_default();
        Ok(ArrayMeta {
            path: path.to_path_buf(),
            dtype,
            rows: shape[0],
            row_shape: shape[1..].to_vec(),
            chunk_rows: chunks[0],
            dims: names,
        })
    }

    /// Writes chunk `c` from the bytes of its rows (`rows × row_bytes`, fewer for the
    /// last chunk: the rest is padded with zeros, as Zarr stores edge chunks).
    pub fn write_chunk(&self, c: usize, data: &[u8]) -> Result<(), Error> {
        self.write_chunk_parts(c, &[data])
    }

    /// [`ArrayMeta::write_chunk`] from its rows in consecutive parts (pieces of clips):
    /// shuffled straight from them, never assembled.
    pub fn write_chunk_parts(&self, c: usize, parts: &[&[u8]]) -> Result<(), Error> {
        let full = self.chunk_rows * self.row_bytes();
        let len: usize = parts.iter().map(|p| p.len()).sum();
        debug_assert!(len <= full && len.is_multiple_of(self.row_bytes().max(1)));
        let element = self.dtype.size();
        let n = full / element;
        let encoded = SHUFFLED.with_borrow_mut(|shuffled| {
            // One buffer a thread, reused: only the edge chunk's padding is zeroed.
            shuffled.resize(full, 0);
            let mut at = 0;
            for p in parts {
                shuffle_into(p, element, n, at, shuffled);
                at += p.len() / element;
            }
            for k in 0..element {
                shuffled[k * n + at..(k + 1) * n].fill(0);
            }
            compress(&shuffled[..full])
        });
        std::fs::create_dir_all(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let key = self.chunk_key(c);
        write_atomic_with(&key, false, |w| w.write_all(&encoded))
    }

    /// The rows of chunk `c` that the array holds (the padding of an edge chunk cut).
    pub fn read_chunk(&self, c: usize) -> Result<Vec<u8>, Error> {
        let key = self.chunk_key(c);
        let bytes = std::fs::read(&key).map_err(|e| Error::io(&key, e))?;
        let mut raw = decode(&bytes, self.dtype.size()).map_err(|message| Error::Invalid {
            path: key.clone(),
            message,
        })?;
        if raw.len() != self.chunk_rows * self.row_bytes() {
            return Err(Error::Invalid {
                path: key,
                message: format!(
                    "a chunk of {} bytes, expected {}",
                    raw.len(),
                    self.chunk_rows * self.row_bytes()
                ),
            });
        }
        let rows = self.chunk_rows.min(self.rows - c * self.chunk_rows);
        raw.truncate(rows * self.row_bytes());
        Ok(raw)
    }

    /// All the array's rows, as bytes.
    pub fn read_all(&self) -> Result<Vec<u8>, Error> {
        let mut out = Vec::with_capacity(self.rows * self.row_bytes());
        for c in 0..self.chunks() {
            out.extend(self.read_chunk(c)?);
        }
        Ok(out)
    }
}

thread_local! {
    static SHUFFLED: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Byte shuffle then LZ4 (numcodecs' `shuffle` filter and `lz4` compressor).
pub fn encode(raw: &[u8], element: usize) -> Vec<u8> {
    let mut shuffled = vec![0u8; raw.len()];
    shuffle_into(raw, element, raw.len() / element, 0, &mut shuffled);
    compress(&shuffled)
}

/// LZ4's acceleration: 4 compresses the rotations' planes half again as fast as 1
/// for 3 % more bytes (measured on CMU and games105 captures); readers need not know it.
const ACCELERATION: i32 = 4;

/// numcodecs' LZ4: the length as 4 bytes, little-endian, then an LZ4 block (the
/// reference C library: three times the speed of a pure Rust one on the byte planes
/// that do not compress, where it skips ahead).
fn compress(data: &[u8]) -> Vec<u8> {
    lz4::block::compress(
        data,
        Some(lz4::block::CompressionMode::FAST(ACCELERATION)),
        true,
    )
    .expect("LZ4 compresses any chunk under 2 GB")
}

/// The inverse of [`encode`].
pub fn decode(bytes: &[u8], element: usize) -> Result<Vec<u8>, String> {
    let shuffled =
        lz4::block::decompress(bytes, None).map_err(|e| format!("not an LZ4 chunk: {e}"))?;
    if !shuffled.len().is_multiple_of(element) {
        return Err(format!(
            "{} bytes, not whole elements of {element}",
            shuffled.len()
        ));
    }
    Ok(unshuffle(&shuffled, element))
}

/// numcodecs' Shuffle of the elements `at..` of a buffer of `n` elements: byte `k` of
/// element `i` goes to `k * n + i`.
fn shuffle_into(raw: &[u8], element: usize, n: usize, at: usize, out: &mut [u8]) {
    if element == 1 {
        out[at..at + raw.len()].copy_from_slice(raw);
        return;
    }
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if element == 4 && crate::cpu::has_avx2() {
        // SAFETY: AVX2 was detected.
        done = unsafe { shuffle4_avx2(raw, n, at, out) };
    }
    for (i, e) in raw.chunks_exact(element).enumerate().skip(done) {
        for (k, &b) in e.iter().enumerate() {
            out[k * n + at + i] = b;
        }
    }
}

/// Eight 4-byte elements at a time: bytes grouped by their place within each 128-bit
/// lane, then the lanes' groups side by side; the elements shuffled, returned.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn shuffle4_avx2(raw: &[u8], n: usize, at: usize, out: &mut [u8]) -> usize {
    use std::arch::x86_64::*;
    let count = raw.len() / 4;
    let blocks = count / 8;
    let group = _mm256_setr_epi8(
        0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15, 0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10,
        14, 3, 7, 11, 15,
    );
    let lanes = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
    let mut planes = [0u64; 4];
    for b in 0..blocks {
        // SAFETY: b * 32 + 32 <= raw.len(); unaligned load.
        let v = _mm256_loadu_si256(raw.as_ptr().add(b * 32) as *const __m256i);
        let v = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(v, group), lanes);
        _mm256_storeu_si256(planes.as_mut_ptr() as *mut __m256i, v);
        let i = at + b * 8;
        for (k, p) in planes.iter().enumerate() {
            out[k * n + i..k * n + i + 8].copy_from_slice(&p.to_le_bytes());
        }
    }
    blocks * 8
}

fn unshuffle(data: &[u8], element: usize) -> Vec<u8> {
    if element == 1 {
        return data.to_vec();
    }
    let n = data.len() / element;
    let mut out = vec![0u8; data.len()];
    for (i, e) in out.chunks_exact_mut(element).enumerate() {
        for (k, b) in e.iter_mut().enumerate() {
            *b = data[k * n + i];
        }
    }
    out
}

/// Flushes every file written on the file system of `path` to disk (one call for all
/// the chunks, which are written without their own flush).
pub fn sync(path: &Path) -> Result<(), Error> {
    #[cfg(target_os = "linux")]
    {
        let dir = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        use std::os::fd::AsRawFd;
        // SAFETY: syncfs on a file descriptor this function owns.
        if unsafe { libc::syncfs(dir.as_raw_fd()) } != 0 {
            return Err(Error::io(path, std::io::Error::last_os_error()));
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = path;
    }
    Ok(())
}

/// A group: `.zgroup` and its attributes.
pub fn write_group(path: &Path, attrs: &Value) -> Result<(), Error> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))?;
    write_json(&path.join(".zgroup"), &json!({"zarr_format": 2}))?;
    write_json(&path.join(".zattrs"), attrs)
}

/// A group's attributes.
pub fn read_attrs(path: &Path) -> Result<Value, Error> {
    read_json(&path.join(".zattrs"))
}

fn write_json(path: &Path, v: &Value) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(v).expect("JSON values serialise");
    write_atomic_with(path, false, |w| w.write_all(text.as_bytes()))
}

fn read_json(path: &Path) -> Result<Value, Error> {
    let text = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&text).map_err(|e| Error::Invalid {
        path: path.to_path_buf(),
        message: format!("not JSON: {e}"),
    })
}

/// An array written whole, in chunks of `chunk_rows` (small arrays: offsets, stats).
pub fn write_array(meta: &ArrayMeta, attrs: &Value, data: &[u8]) -> Result<(), Error> {
    meta.write(attrs)?;
    let chunk = meta.chunk_rows * meta.row_bytes();
    for (c, part) in data.chunks(chunk.max(1)).enumerate() {
        meta.write_chunk(c, part)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shuffle(raw: &[u8], element: usize) -> Vec<u8> {
        let mut out = vec![0u8; raw.len()];
        shuffle_into(raw, element, raw.len() / element, 0, &mut out);
        out
    }

    #[test]
    fn shuffle_places_byte_k_of_element_i_at_k_n_plus_i() {
        let raw: Vec<u8> = (0..12).collect();
        assert_eq!(shuffle(&raw, 4), vec![0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11]);
        assert_eq!(unshuffle(&shuffle(&raw, 4), 4), raw);
        // The AVX2 blocks and the byte loop agree with the definition, in parts.
        for len in [0usize, 4, 28, 32, 36, 100, 260, 1024] {
            let raw: Vec<u8> = (0..len).map(|i| (i * 7 + i / 3) as u8).collect();
            let n = raw.len() / 4;
            let mut want = vec![0u8; raw.len()];
            for i in 0..n {
                for k in 0..4 {
                    want[k * n + i] = raw[i * 4 + k];
                }
            }
            assert_eq!(shuffle(&raw, 4), want, "{len}");
            let cut = (n / 3) * 4;
            let mut parts = vec![0u8; raw.len()];
            shuffle_into(&raw[..cut], 4, n, 0, &mut parts);
            shuffle_into(&raw[cut..], 4, n, cut / 4, &mut parts);
            assert_eq!(parts, want, "{len} in two parts");
        }
        let enc = encode(&raw, 4);
        // numcodecs' LZ4: the uncompressed length first, little-endian.
        assert_eq!(&enc[..4], &12u32.to_le_bytes());
        assert_eq!(decode(&enc, 4).unwrap(), raw);
        assert!(decode(&[1, 2], 4).is_err());
    }
}
