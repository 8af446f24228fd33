//! Wavefront OBJ: `v`, `vt`, `vn` and `f` (with `v`, `v/vt`, `v//vn`, `v/vt/vn` and
//! negative, relative indices). Polygons are split into triangle fans. Groups, objects,
//! smoothing groups, materials and other statements are skipped without error.
//!
//! OBJ indexes positions, texture coordinates and normals separately; a mesh has one
//! index per vertex, so each distinct `v/vt/vn` triple becomes one mesh vertex. When
//! some face corner has no normal, all normals are computed from the triangles.

use crate::io::atomic::write_atomic;
use crate::io::number::parse_f32;
use crate::io::{Error, ParseError};
use crate::mesh::Mesh;
use glam::{Vec2, Vec3, Vec4};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// Reads an OBJ file.
pub fn read_obj(path: impl AsRef<Path>) -> Result<Mesh, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_obj(&bytes).map_err(|e| Error::Parse(e.in_file(path)))
}

struct Line<'a> {
    number: usize,
    text: &'a [u8],
    /// Byte offset of `text` in its line, for columns.
    start: usize,
}

impl<'a> Line<'a> {
    /// Whitespace-separated fields with their 1-based columns.
    fn fields(&self) -> impl Iterator<Item = (usize, &'a [u8])> + '_ {
        let t = self.text;
        let mut i = 0;
        std::iter::from_fn(move || {
            while i < t.len() && (t[i] == b' ' || t[i] == b'\t') {
                i += 1;
            }
            if i >= t.len() {
                return None;
            }
            let s = i;
            while i < t.len() && t[i] != b' ' && t[i] != b'\t' {
                i += 1;
            }
            Some((self.start + s + 1, &t[s..i]))
        })
    }

    fn error(&self, column: usize, message: impl Into<String>) -> ParseError {
        ParseError::new(self.number, column, message)
    }
}

fn describe(tok: &[u8]) -> String {
    format!("'{}'", String::from_utf8_lossy(&tok[..tok.len().min(40)]))
}

/// Parses OBJ text.
pub fn parse_obj(bytes: &[u8]) -> Result<Mesh, ParseError> {
    let mut v: Vec<Vec3> = Vec::new();
    let mut colors: Vec<Vec4> = Vec::new();
    let mut vt: Vec<Vec2> = Vec::new();
    let mut vn: Vec<Vec3> = Vec::new();
    let mut corners: HashMap<(u32, u32, u32), u32> = HashMap::new();
    let mut out_v: Vec<(u32, u32, u32)> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    let mut any_without_normal = false;
    let mut any_without_uv = false;
    const NONE: u32 = u32::MAX;

    for (n, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let text = match raw.iter().position(|&b| b == b'#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let line = Line {
            number: n + 1,
            text,
            start: 0,
        };
        let mut fields = line.fields();
        let Some((_, key)) = fields.next() else {
            continue;
        };
        let floats = |fields: &mut dyn Iterator<Item = (usize, &[u8])>,
                      min: usize,
                      max: usize,
                      what: &str|
         -> Result<Vec<f32>, ParseError> {
            let mut out = Vec::with_capacity(max);
            let mut last_col = 1;
            for (col, tok) in &mut *fields {
                last_col = col + tok.len();
                if out.len() == max {
                    return Err(line.error(
                        col,
                        format!(
                            "expected at most {max} numbers after {what}, found {}",
                            describe(tok)
                        ),
                    ));
                }
                out.push(parse_f32(tok).ok_or_else(|| {
                    line.error(
                        col,
                        format!("expected a finite number, found {}", describe(tok)),
                    )
                })?);
            }
            if out.len() < min {
                return Err(line.error(
                    last_col,
                    format!("expected {min} numbers after {what}, found {}", out.len()),
                ));
            }
            Ok(out)
        };
        match key {
            b"v" => {
                let f = floats(&mut fields, 3, 7, "v")?;
                v.push(Vec3::new(f[0], f[1], f[2]));
                // The common extension `v x y z r g b`; `v x y z w` (rational) is ignored.
                if f.len() >= 6 {
                    colors.push(Vec4::new(f[3], f[4], f[5], 1.0));
                }
            }
            b"vt" => {
                let f = floats(&mut fields, 1, 3, "vt")?;
                vt.push(Vec2::new(f[0], f.get(1).copied().unwrap_or(0.0)));
            }
            b"vn" => {
                let f = floats(&mut fields, 3, 3, "vn")?;
                vn.push(Vec3::new(f[0], f[1], f[2]));
            }
            b"f" => {
                let mut face: Vec<u32> = Vec::new();
                for (col, tok) in fields {
                    let parts: Vec<&[u8]> = tok.split(|&b| b == b'/').collect();
                    if parts.len() > 3 {
                        return Err(line.error(
                            col,
                            format!(
                                "expected v, v/vt, v//vn or v/vt/vn, found {}",
                                describe(tok)
                            ),
                        ));
                    }
                    let mut parts = parts.into_iter();
                    let resolve = |part: Option<&[u8]>,
                                   count: usize,
                                   what: &str,
                                   required: bool|
                     -> Result<u32, ParseError> {
                        match part {
                            None | Some(b"") if !required => Ok(NONE),
                            None | Some(b"") => Err(line.error(
                                col,
                                format!("expected a {what} index, found {}", describe(tok)),
                            )),
                            Some(p) => {
                                let i: i64 = std::str::from_utf8(p)
                                    .ok()
                                    .and_then(|s| s.parse().ok())
                                    .ok_or_else(|| {
                                        line.error(
                                            col,
                                            format!(
                                                "expected a {what} index, found {}",
                                                describe(tok)
                                            ),
                                        )
                                    })?;
                                // 1-based; negative counts back from the last one defined.
                                let k = if i > 0 { i - 1 } else { count as i64 + i };
                                if i == 0 || k < 0 || k >= count as i64 {
                                    return Err(line.error(col, format!("{what} index {i} is out of range: {count} defined so far")));
                                }
                                Ok(k as u32)
                            }
                        }
                    };
                    let pi = resolve(parts.next(), v.len(), "vertex", true)?;
                    let ti = resolve(parts.next(), vt.len(), "texture coordinate", false)?;
                    let ni = resolve(parts.next(), vn.len(), "normal", false)?;
                    any_without_normal |= ni == NONE;
                    any_without_uv |= ti == NONE;
                    let key = (pi, ti, ni);
                    let next = out_v.len() as u32;
                    let id = *corners.entry(key).or_insert_with(|| {
                        out_v.push(key);
                        next
                    });
                    face.push(id);
                }
                if face.len() < 3 {
                    return Err(line.error(
                        1,
                        format!("a face needs at least 3 vertices, found {}", face.len()),
                    ));
                }
                for k in 1..face.len() - 1 {
                    indices.extend_from_slice(&[face[0], face[k], face[k + 1]]);
                }
            }
            // Grouping, materials, smoothing, and the rest of the format: not meshes.
            _ => {}
        }
    }
    let mut mesh = Mesh {
        positions: out_v.iter().map(|&(p, _, _)| v[p as usize]).collect(),
        indices,
        ..Mesh::default()
    };
    if colors.len() == v.len() && !v.is_empty() {
        mesh.colors = out_v.iter().map(|&(p, _, _)| colors[p as usize]).collect();
    }
    if !any_without_uv && !out_v.is_empty() {
        mesh.uvs = out_v.iter().map(|&(_, t, _)| vt[t as usize]).collect();
    }
    if !any_without_normal && !out_v.is_empty() {
        mesh.normals = out_v
            .iter()
            .map(|&(_, _, n)| vn[n as usize].normalize_or(Vec3::Y))
            .collect();
    } else {
        mesh.compute_normals();
    }
    mesh.validate()
        .map_err(|e| ParseError::new(1, 1, e.to_string()))?;
    Ok(mesh)
}

/// Writes a mesh as OBJ through a temporary file (see [`write_atomic`]).
pub fn write_obj(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), Error> {
    write_atomic(path.as_ref(), |w| write_obj_to(w, mesh))
}

pub fn write_obj_to(w: &mut dyn Write, mesh: &Mesh) -> std::io::Result<()> {
    let mut b = ryu::Buffer::new();
    let mut out = Vec::with_capacity(64 * mesh.num_vertices() + 32 * mesh.num_triangles() + 64);
    let mut num = |out: &mut Vec<u8>, x: f32| {
        out.push(b' ');
        let s = b.format_finite(x).as_bytes();
        out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
    };
    out.extend_from_slice(b"# written by osteon\n");
    let with_colors = mesh.colors.len() == mesh.num_vertices() && !mesh.colors.is_empty();
    for (i, p) in mesh.positions.iter().enumerate() {
        out.push(b'v');
        for x in p.to_array() {
            num(&mut out, x);
        }
        if with_colors {
            for x in mesh.colors[i].truncate().to_array() {
                num(&mut out, x);
            }
        }
        out.push(b'\n');
    }
    for t in &mesh.uvs {
        out.extend_from_slice(b"vt");
        num(&mut out, t.x);
        num(&mut out, t.y);
        out.push(b'\n');
    }
    for n in &mesh.normals {
        out.extend_from_slice(b"vn");
        for x in n.to_array() {
            num(&mut out, x);
        }
        out.push(b'\n');
    }
    let (has_t, has_n) = (!mesh.uvs.is_empty(), !mesh.normals.is_empty());
    for tri in mesh.triangles() {
        out.push(b'f');
        for i in tri {
            let k = i + 1;
            let s = match (has_t, has_n) {
                (true, true) => format!(" {k}/{k}/{k}"),
                (true, false) => format!(" {k}/{k}"),
                (false, true) => format!(" {k}//{k}"),
                (false, false) => format!(" {k}"),
            };
            out.extend_from_slice(s.as_bytes());
        }
        out.push(b'\n');
        if out.len() > 1 << 20 {
            w.write_all(&out)?;
            out.clear();
        }
    }
    w.write_all(&out)?;
    w.flush()
}

/// Writes points and the segments between them as OBJ lines (`v`, then `l a b`):
/// a curve skeleton, which Blender and MeshLab read as edges.
pub fn write_polylines_obj(
    path: impl AsRef<Path>,
    points: &[glam::Vec3],
    segments: &[(u32, u32)],
) -> Result<(), Error> {
    write_atomic(path.as_ref(), |w| {
        let mut out = String::from("# written by osteon: a curve\n");
        let mut b = ryu::Buffer::new();
        for p in points {
            out.push('v');
            for x in p.to_array() {
                out.push(' ');
                out.push_str(b.format_finite(x));
            }
            out.push('\n');
        }
        for &(a, c) in segments {
            out.push_str(&format!("l {} {}\n", a + 1, c + 1));
        }
        w.write_all(out.as_bytes())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_face_forms_negative_indices_and_polygons() {
        let text = b"# a quad and a triangle\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ng side\nusemtl red\ns 1\nf 1/1/1 2/2/1 3/3/1 4/1/1\nf -4//1 -3//1 -2//1\nf 1 2 3\nf 1/1 2/2 3/3\n";
        let m = parse_obj(text).unwrap();
        // Quad: 2 triangles; then three triangles.
        assert_eq!(m.num_triangles(), 5);
        // Distinct corners: 4 (quad) + 3 (v//vn) + 3 (v) + 3 (v/vt).
        assert_eq!(m.num_vertices(), 13);
        // Some corners lack normals: normals computed, all +Z here.
        assert!(m.normals.iter().all(|n| n.abs_diff_eq(Vec3::Z, 1e-6)));
        assert!(m.uvs.is_empty());
        assert_eq!(m.positions[m.indices[3] as usize], Vec3::ZERO);
    }

    #[test]
    fn malformed_lines_name_line_and_column() {
        let cases: [(&[u8], usize, usize, &str); 6] = [
            (b"v 1 2\n", 1, 6, "expected 3 numbers after v, found 2"),
            (b"v 1 2 x\n", 1, 7, "expected a finite number, found 'x'"),
            (
                b"v 0 0 0\nv 1 0 0\nf 1 2 3\n",
                3,
                7,
                "vertex index 3 is out of range: 2 defined",
            ),
            (b"v 0 0 0\nf 1 1\n", 2, 1, "at least 3 vertices"),
            (
                b"v 0 0 0\nf 1/1/1/1 1 1\n",
                2,
                3,
                "expected v, v/vt, v//vn or v/vt/vn",
            ),
            (b"v 0 0 0\nf 1/x 1 1\n", 2, 3, "texture coordinate index"),
        ];
        for (text, line, col, what) in cases {
            let e = parse_obj(text).unwrap_err();
            assert_eq!((e.line, e.column), (line, col), "{e}");
            assert!(e.message.contains(what), "{e}");
        }
    }

    #[test]
    fn write_then_read() {
        let mut m = Mesh::new(
            vec![
                Vec3::ZERO,
                Vec3::new(1.5, -0.25, 1e-7),
                Vec3::new(0.0, 1.0, 3.0),
            ],
            vec![0, 1, 2],
        )
        .unwrap();
        m.uvs = vec![Vec2::ZERO, Vec2::X, Vec2::Y];
        m.compute_normals();
        let mut text = Vec::new();
        write_obj_to(&mut text, &m).unwrap();
        let back = parse_obj(&text).unwrap();
        assert_eq!(back.positions, m.positions);
        assert_eq!(back.indices, m.indices);
        assert_eq!(back.uvs, m.uvs);
        for (a, b) in back.normals.iter().zip(&m.normals) {
            assert!(a.abs_diff_eq(*b, 1e-6));
        }
    }
}
