//! PC2 point caches (Blender's and 3ds Max's mesh sequences): a 32-byte header, then
//! every sample's points, little-endian:
//!
//! `char[12] "POINTCACHE2\0"`, `i32 version (1)`, `i32 points`, `f32 start frame`,
//! `f32 sample rate` (frames between samples), `i32 samples`, then
//! `samples × points × (f32 x, y, z)`.
//!
//! A file whose sizes do not add up is refused with the byte offset and what was
//! expected, never read past its end.

use super::atomic::write_atomic;
use super::Error;
use glam::Vec3;
use std::path::Path;

const MAGIC: &[u8; 12] = b"POINTCACHE2\0";
const HEADER: usize = 32;

/// A mesh sequence: `samples` frames of `points` positions each, frame-major.
#[derive(Debug, Clone, PartialEq)]
pub struct PointCache {
    /// The frame of the first sample.
    pub start: f32,
    /// Frames from one sample to the next.
    pub rate: f32,
    pub points: usize,
    pub positions: Vec<Vec3>,
}

impl PointCache {
    pub fn samples(&self) -> usize {
        self.positions.len() / self.points.max(1)
    }

    /// Sample `k`'s points.
    pub fn sample(&self, k: usize) -> &[Vec3] {
        &self.positions[k * self.points..(k + 1) * self.points]
    }
}

fn invalid(path: Option<&Path>, message: String) -> Error {
    Error::Invalid {
        path: path.map(Path::to_path_buf).unwrap_or_default(),
        message,
    }
}

/// A sequence of OBJ files (one a frame, in the order given) as a cache: every file
/// must have the first one's vertices and triangles (a mesh sequence moves points, it
/// does not change the mesh). Start frame 0, one frame a file.
pub fn read_obj_sequence(
    paths: &[std::path::PathBuf],
) -> Result<(crate::mesh::Mesh, PointCache), Error> {
    let Some(first) = paths.first() else {
        return Err(invalid(
            None,
            "an OBJ sequence needs at least one file".into(),
        ));
    };
    let mesh = super::obj::read_obj(first)?;
    let mut positions = Vec::with_capacity(paths.len() * mesh.num_vertices());
    for p in paths {
        let m = if p == first {
            mesh.clone()
        } else {
            super::obj::read_obj(p)?
        };
        if m.num_vertices() != mesh.num_vertices() || m.indices != mesh.indices {
            return Err(invalid(
                Some(p),
                format!(
                    "{} vertices and {} triangles, where {} has {} and {}: not the same mesh",
                    m.num_vertices(),
                    m.num_triangles(),
                    first.display(),
                    mesh.num_vertices(),
                    mesh.num_triangles()
                ),
            ));
        }
        positions.extend(m.positions);
    }
    let points = mesh.num_vertices();
    Ok((
        mesh,
        PointCache {
            start: 0.0,
            rate: 1.0,
            points,
            positions,
        },
    ))
}

/// Reads a PC2 file.
pub fn read_pc2(path: impl AsRef<Path>) -> Result<PointCache, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_pc2(&bytes).map_err(|m| invalid(Some(path), m))
}

/// A PC2 file's bytes; the error says at which byte what was wrong.
pub fn parse_pc2(b: &[u8]) -> Result<PointCache, String> {
    if b.len() < HEADER {
        return Err(format!(
            "byte 0: a PC2 header is {HEADER} bytes, the file has {}",
            b.len()
        ));
    }
    if &b[..12] != MAGIC {
        return Err("byte 0: expected \"POINTCACHE2\\0\", found other bytes".to_string());
    }
    let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
    let f32_at = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
    let version = i32_at(12);
    if version != 1 {
        return Err(format!("byte 12: expected version 1, found {version}"));
    }
    let (points, start, rate, samples) = (i32_at(16), f32_at(20), f32_at(24), i32_at(28));
    if points < 0 {
        return Err(format!("byte 16: a negative number of points, {points}"));
    }
    if samples < 0 {
        return Err(format!("byte 28: a negative number of samples, {samples}"));
    }
    if !(start.is_finite() && rate.is_finite()) {
        return Err(format!(
            "byte 20: start frame {start} and sample rate {rate} must be finite"
        ));
    }
    let want = (points as u128) * (samples as u128) * 12;
    let have = (b.len() - HEADER) as u128;
    if want != have {
        return Err(format!(
            "byte {HEADER}: {samples} samples of {points} points need {want} bytes, the file has {have}"
        ));
    }
    let positions = b[HEADER..]
        .chunks_exact(12)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes(c[k..k + 4].try_into().expect("4 bytes"));
            Vec3::new(f(0), f(4), f(8))
        })
        .collect();
    Ok(PointCache {
        start,
        rate,
        points: points as usize,
        positions,
    })
}

/// The cache as PC2 bytes.
pub fn pc2_bytes(c: &PointCache) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + c.positions.len() * 12);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&1i32.to_le_bytes());
    out.extend_from_slice(&(c.points as i32).to_le_bytes());
    out.extend_from_slice(&c.start.to_le_bytes());
    out.extend_from_slice(&c.rate.to_le_bytes());
    out.extend_from_slice(&(c.samples() as i32).to_le_bytes());
    for p in &c.positions {
        for v in p.to_array() {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes a PC2 file (whole or not at all).
pub fn write_pc2(path: impl AsRef<Path>, c: &PointCache) -> Result<(), Error> {
    let bytes = pc2_bytes(c);
    write_atomic(path.as_ref(), |w| w.write_all(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let c = PointCache {
            start: 0.0,
            rate: 1.0,
            points: 2,
            positions: vec![
                Vec3::X,
                Vec3::Y,
                Vec3::Z,
                Vec3::ONE,
                -Vec3::X,
                Vec3::splat(0.5),
            ],
        };
        let b = pc2_bytes(&c);
        assert_eq!(b.len(), 32 + 6 * 12);
        assert_eq!(parse_pc2(&b).unwrap(), c);
        assert_eq!(c.samples(), 3);
        assert!(parse_pc2(&b[..40]).unwrap_err().contains("need 72 bytes"));
        assert!(parse_pc2(&b[..10]).unwrap_err().starts_with("byte 0"));
        let mut v = b.clone();
        v[12] = 2;
        assert!(parse_pc2(&v).unwrap_err().contains("version"));
        let mut n = b.clone();
        n[19] = 0x80; // points < 0
        assert!(parse_pc2(&n).unwrap_err().contains("negative"));
        // Every truncation and every one-byte corruption of the header: an answer,
        // never a panic.
        for cut in 0..b.len() {
            let _ = parse_pc2(&b[..cut]);
        }
        for at in 0..32 {
            for x in [0u8, 0x7f, 0x80, 0xff] {
                let mut m = b.clone();
                m[at] = x;
                let _ = parse_pc2(&m);
            }
        }
    }
}
