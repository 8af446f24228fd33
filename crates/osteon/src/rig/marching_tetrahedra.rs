//! Marching tetrahedra: the zero set of a field sampled on a grid, as a closed mesh.
//!
//! Each grid cube is cut into six tetrahedra around its main diagonal (the Kuhn
//! triangulation, the same on both sides of every face), and each tetrahedron crossed
//! by the surface gives one or two triangles on its edges, vertices shared between
//! neighbours by edge. The piecewise linear surface this traces is closed and manifold
//! whatever the shape (no grid value is left at exactly zero), which surface nets and
//! plain marching cubes do not promise where two parts come close. Negative is inside.

use crate::mesh::Mesh;
use glam::{UVec3, Vec3};
use std::collections::HashMap;

/// Sample points `origin + cell * (x, y, z)` on a grid of `dims`, `x` fastest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleGrid {
    pub dims: UVec3,
    pub origin: Vec3,
    pub cell: f32,
}

impl SampleGrid {
    pub fn len(&self) -> usize {
        self.dims.x as usize * self.dims.y as usize * self.dims.z as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.dims.x as usize * (y + self.dims.y as usize * z)
    }

    pub fn point(&self, i: usize) -> Vec3 {
        let (nx, ny) = (self.dims.x as usize, self.dims.y as usize);
        self.origin
            + Vec3::new(
                (i % nx) as f32,
                ((i / nx) % ny) as f32,
                (i / (nx * ny)) as f32,
            ) * self.cell
    }
}

/// The surface `field = 0` of samples on `grid`, facing out (towards positive
/// values). Values that are not finite are taken as outside; zeros are nudged
/// outside, so every tetrahedron has a clear case.
pub fn mesh_field(sdf: &mut [f32], grid: &SampleGrid) -> Mesh {
    let (nx, ny, nz) = (
        grid.dims.x as usize,
        grid.dims.y as usize,
        grid.dims.z as usize,
    );
    assert_eq!(sdf.len(), grid.len(), "one sample per grid point");
    let cell = grid.cell;
    let index = |x: usize, y: usize, z: usize| grid.index(x, y, z);
    let point = |i: usize| grid.point(i);
    for v in sdf.iter_mut() {
        // Never exactly on the surface: each tetrahedron then has a clear case.
        *v = if !v.is_finite() {
            3.0 * cell
        } else if *v == 0.0 {
            1e-7 * cell
        } else {
            *v
        };
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    let mut vertex = |a: usize, b: usize, positions: &mut Vec<Vec3>| -> u32 {
        let key = (a.min(b), a.max(b));
        *on_edge.entry(key).or_insert_with(|| {
            let (fa, fb) = (sdf[a], sdf[b]);
            positions.push(point(a).lerp(point(b), fa / (fa - fb)));
            (positions.len() - 1) as u32
        })
    };
    // The six tetrahedra of a cube: corners 0 and 7 and a path along two axes between.
    const AXES: [[usize; 2]; 6] = [[1, 2], [1, 4], [2, 1], [2, 4], [4, 1], [4, 2]];
    for z in 0..nz.saturating_sub(1) {
        for y in 0..ny.saturating_sub(1) {
            for x in 0..nx.saturating_sub(1) {
                let corner = |k: usize| index(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                for [a, b] in AXES {
                    let tet = [corner(0), corner(a), corner(a | b), corner(7)];
                    let inside: Vec<usize> =
                        tet.iter().copied().filter(|&g| sdf[g] < 0.0).collect();
                    let outside: Vec<usize> =
                        tet.iter().copied().filter(|&g| sdf[g] >= 0.0).collect();
                    // Each triangle is oriented by the grid's corners, not by the
                    // interpolated vertices (which may all but coincide where the field
                    // is near zero at a corner): a vertex on edge (i, o) lies strictly
                    // between them, so the triangle of cut edges turns the way the same
                    // triangle of the edges' midpoints does, and that one never
                    // degenerates. Facing out: towards the outside corners.
                    let mid = |a: usize, b: usize| 0.5 * (point(a) + point(b));
                    let tris: Vec<([u32; 3], Vec3)> = match (inside.len(), outside.len()) {
                        (1, 3) | (3, 1) => {
                            let (one, three) = if inside.len() == 1 {
                                (inside[0], &outside)
                            } else {
                                (outside[0], &inside)
                            };
                            let (e0, e1, e2) =
                                (mid(one, three[0]), mid(one, three[1]), mid(one, three[2]));
                            let v = [
                                vertex(one, three[0], &mut positions),
                                vertex(one, three[1], &mut positions),
                                vertex(one, three[2], &mut positions),
                            ];
                            vec![(v, (e1 - e0).cross(e2 - e0))]
                        }
                        (2, 2) => {
                            let (i0, i1, o0, o1) = (inside[0], inside[1], outside[0], outside[1]);
                            let (p, q, r, t) = (
                                vertex(i0, o0, &mut positions),
                                vertex(i0, o1, &mut positions),
                                vertex(i1, o1, &mut positions),
                                vertex(i1, o0, &mut positions),
                            );
                            // The midpoints of the four cut edges: a parallelogram.
                            let n = (mid(i1, o1) - mid(i0, o0)).cross(mid(i1, o0) - mid(i0, o1));
                            vec![([p, q, r], n), ([p, r, t], n)]
                        }
                        _ => continue,
                    };
                    let out_dir = outside.iter().map(|&g| point(g)).sum::<Vec3>()
                        / outside.len() as f32
                        - inside.iter().map(|&g| point(g)).sum::<Vec3>() / inside.len() as f32;
                    for ([i, j, l], n) in tris {
                        if n.dot(out_dir) >= 0.0 {
                            indices.extend_from_slice(&[i, j, l]);
                        } else {
                            indices.extend_from_slice(&[i, l, j]);
                        }
                    }
                }
            }
        }
    }
    let mut mesh = Mesh::new(positions, indices).expect("vertices made for every index");
    mesh.compute_normals();
    mesh
}
