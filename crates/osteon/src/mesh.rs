//! A triangle mesh: positions, optional normals, texture coordinates and vertex
//! colours, and triangle indices (three `u32` per triangle).

use glam::{Vec2, Vec3, Vec4};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("the index list has {0} entries, not a multiple of 3")]
    IndexCount(usize),
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexRange {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    #[error("{what} has {found} entries, the mesh has {vertices} vertices")]
    AttributeLength {
        what: &'static str,
        found: usize,
        vertices: usize,
    },
    #[error("vertex {0} has a position that is not finite")]
    NotFinite(usize),
    #[error("a mesh has at most {max} vertices, this one has {count}")]
    TooManyVertices { count: usize, max: usize },
}

/// Edges of a mesh by how many triangles meet there (see [`Mesh::edges`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EdgeReport {
    /// Distinct undirected edges.
    pub edges: usize,
    /// In one triangle only: a hole's rim.
    pub boundary: usize,
    /// In more than two triangles.
    pub non_manifold: usize,
    /// In two triangles that run it the same way: the orientation flips there.
    pub inconsistent: usize,
}

impl EdgeReport {
    /// Closed and consistently oriented: no boundary, non-manifold or inconsistent edge.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary == 0 && self.non_manifold == 0 && self.inconsistent == 0
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Unit normals, one per vertex, or empty.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, one per vertex, or empty.
    pub uvs: Vec<Vec2>,
    /// Vertex colours (RGBA, 0 to 1), one per vertex, or empty.
    pub colors: Vec<Vec4>,
    /// Tangents (glTF's TANGENT: unit xyz, handedness w = ±1), one per vertex, or empty.
    pub tangents: Vec<Vec4>,
    /// Three vertex indices per triangle, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// A mesh from positions and triangles, checked; normals left empty.
    pub fn new(positions: Vec<Vec3>, indices: Vec<u32>) -> Result<Mesh, MeshError> {
        let m = Mesh {
            positions,
            indices,
            ..Mesh::default()
        };
        m.validate()?;
        Ok(m)
    }

    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }

    pub fn num_triangles(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]])
    }

    /// Checks the index list, the attribute lengths and the positions.
    pub fn validate(&self) -> Result<(), MeshError> {
        let v = self.positions.len();
        if v > u32::MAX as usize {
            return Err(MeshError::TooManyVertices {
                count: v,
                max: u32::MAX as usize,
            });
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(MeshError::IndexCount(self.indices.len()));
        }
        if let Some(k) = self.indices.iter().position(|&i| i as usize >= v) {
            return Err(MeshError::IndexRange {
                triangle: k / 3,
                index: self.indices[k],
                vertices: v,
            });
        }
        let check = |what, n: usize| {
            if n == 0 || n == v {
                Ok(())
            } else {
                Err(MeshError::AttributeLength {
                    what,
                    found: n,
                    vertices: v,
                })
            }
        };
        check("normals", self.normals.len())?;
        check("uvs", self.uvs.len())?;
        check("colors", self.colors.len())?;
        check("tangents", self.tangents.len())?;
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NotFinite(i));
        }
        Ok(())
    }

    /// Area-weighted vertex normals: each triangle adds its unnormalised normal
    /// `(b - a) × (c - a)`, whose length is twice its area, to its three vertices; the
    /// sums are normalised. A vertex of degenerate triangles only gets +Y.
    pub fn compute_normals(&mut self) {
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for [a, b, c] in self.triangles() {
            let (pa, pb, pc) = (
                self.positions[a as usize],
                self.positions[b as usize],
                self.positions[c as usize],
            );
            let face = (pb - pa).cross(pc - pa);
            n[a as usize] += face;
            n[b as usize] += face;
            n[c as usize] += face;
        }
        for v in &mut n {
            *v = v.try_normalize().unwrap_or(Vec3::Y);
        }
        self.normals = n;
    }

    /// Enclosed volume of a closed mesh (triangles facing out), by the divergence
    /// theorem: `Σ a · (b × c) / 6` over triangles, in f64.
    pub fn volume(&self) -> f64 {
        self.volume_of(&self.positions)
    }

    /// The volume enclosed by this mesh's triangles over other vertex positions (a
    /// deformed copy).
    pub fn volume_of(&self, positions: &[Vec3]) -> f64 {
        self.triangles()
            .map(|[a, b, c]| {
                let (a, b, c) = (
                    positions[a as usize].as_dvec3(),
                    positions[b as usize].as_dvec3(),
                    positions[c as usize].as_dvec3(),
                );
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// How the triangles meet along their edges: a closed, consistently oriented
    /// manifold has every edge in exactly two triangles, once in each direction.
    pub fn edges(&self) -> EdgeReport {
        let mut directed: std::collections::HashMap<(u32, u32), u32> =
            std::collections::HashMap::new();
        for [a, b, c] in self.triangles() {
            for e in [(a, b), (b, c), (c, a)] {
                *directed.entry(e).or_default() += 1;
            }
        }
        let mut r = EdgeReport::default();
        for (&(a, b), &n) in &directed {
            let back = directed.get(&(b, a)).copied().unwrap_or(0);
            if a < b || back == 0 {
                r.edges += 1;
                match (n, back) {
                    (1, 1) => {}
                    (_, 0) | (0, _) if n + back == 1 => r.boundary += 1,
                    _ if n + back == 2 => r.inconsistent += 1,
                    _ => r.non_manifold += 1,
                }
            }
        }
        r
    }

    /// `V - E + F`: 2 for one closed piece without handles (a sphere's topology).
    pub fn euler_characteristic(&self) -> i64 {
        self.num_vertices() as i64 - self.edges().edges as i64 + self.num_triangles() as i64
    }

    /// Smallest box holding every vertex, `(min, max)`; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
        )
    }

    /// Vertices at the same place (closer than `fraction` of the diagonal, by
    /// quantised positions) taken as one: each vertex's welded number (numbered in
    /// order of first appearance), and how many there are. Seams split a surface's
    /// vertices (texture coordinates, flat normals); a walk over its edges needs them
    /// joined.
    pub fn weld(&self, fraction: f64) -> (Vec<u32>, usize) {
        let q = (fraction * self.diagonal().max(f32::MIN_POSITIVE) as f64).max(f64::MIN_POSITIVE);
        let mut ids: std::collections::HashMap<[i64; 3], u32> = std::collections::HashMap::new();
        let rep = self
            .positions
            .iter()
            .map(|p| {
                let p = p.as_dvec3();
                let key = [
                    (p.x / q).round() as i64,
                    (p.y / q).round() as i64,
                    (p.z / q).round() as i64,
                ];
                let next = ids.len() as u32;
                *ids.entry(key).or_insert(next)
            })
            .collect();
        (rep, ids.len())
    }

    /// Length of the bounding box's diagonal (0 for an empty mesh): the scale that
    /// tolerances are relative to.
    pub fn diagonal(&self) -> f32 {
        self.bounds().map_or(0.0, |(lo, hi)| (hi - lo).length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_are_area_weighted() {
        // A unit square in z = 0 split into a large and a small triangle, plus a
        // large triangle tilted up: the shared vertex leans towards the larger one.
        let mut m = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            vec![0, 1, 2, 0, 2, 3],
        )
        .unwrap();
        m.compute_normals();
        for n in &m.normals {
            assert!(n.abs_diff_eq(Vec3::Z, 1e-6));
        }
        let mut m = Mesh::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(0.0, 0.0, -3.0)],
            vec![0, 1, 2, 0, 3, 1],
        )
        .unwrap();
        m.compute_normals();
        // Triangle 0: normal +Z, area 0.5; triangle 1 (0, 3, 1): normal -Y, area 1.5.
        let want = (Vec3::Z * 1.0 - Vec3::Y * 3.0).normalize();
        assert!(m.normals[0].abs_diff_eq(want, 1e-6), "{}", m.normals[0]);
    }

    #[test]
    fn edge_report_of_a_tetrahedron_and_of_an_open_one() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let closed = Mesh::new(p.clone(), vec![0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2]).unwrap();
        assert!(closed.edges().is_closed_manifold());
        assert_eq!(closed.edges().edges, 6);
        assert_eq!(closed.euler_characteristic(), 2);
        assert!(closed.volume() > 0.0);
        let open = Mesh::new(p.clone(), vec![0, 2, 1, 0, 1, 3, 1, 2, 3]).unwrap();
        assert_eq!(open.edges().boundary, 3);
        let flipped = Mesh::new(p, vec![0, 1, 2, 0, 1, 3, 1, 2, 3, 0, 3, 2]).unwrap();
        assert!(flipped.edges().inconsistent > 0);
    }

    #[test]
    fn invalid_meshes_are_errors() {
        assert_eq!(
            Mesh::new(vec![Vec3::ZERO], vec![0, 0]),
            Err(MeshError::IndexCount(2))
        );
        assert!(matches!(
            Mesh::new(vec![Vec3::ZERO], vec![0, 0, 1]),
            Err(MeshError::IndexRange { index: 1, .. })
        ));
        assert_eq!(
            Mesh::new(vec![Vec3::NAN], vec![]),
            Err(MeshError::NotFinite(0))
        );
    }
}
