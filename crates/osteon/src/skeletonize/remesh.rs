//! A closed surface for any mesh, by voxels: the triangles are drawn into a grid,
//! the grid closed morphologically (dilated, the outside flooded in from the border,
//! the outside dilated back), and the solid's boundary meshed by marching tetrahedra.
//!
//! What this repairs, for the contraction that follows: holes and open borders
//! narrower than twice the closing radius are sealed, several pieces that touch
//! become one, non-manifold edges, duplicated vertices and degenerate triangles are
//! gone, and a mesh of any size comes out with a vertex count set by the grid. What it
//! loses: detail finer than a cell (fingers thinner than a cell merge or vanish).
//! Thin sheets (an open surface with no inside) keep a solid a cell or two thick; parts
//! two cells apart stay apart (legs side by side).

use crate::mesh::Mesh;
use crate::rig::marching_tetrahedra::{mesh_field, SampleGrid};
use glam::{UVec3, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemeshOptions {
    /// About this many vertices come out: the cell is chosen from the mesh's area
    /// (marching tetrahedra give about [`VERTICES_PER_CELL_AREA`] vertices per cell
    /// face of surface).
    pub vertices: usize,
    /// At least this many cells along the longest side of the mesh's box (thin
    /// limbs keep a few cells across).
    pub resolution: usize,
    /// The closing radius in cells: holes up to about twice this wide are sealed.
    pub closing: usize,
}

impl Default for RemeshOptions {
    fn default() -> Self {
        RemeshOptions {
            vertices: 24_000,
            resolution: 48,
            closing: 2,
        }
    }
}

/// Vertices per `cell²` of surface that the marching tetrahedra of a blurred solid
/// give (measured on generated bodies).
pub const VERTICES_PER_CELL_AREA: f64 = 6.0;

/// The blurred solid's level where the surface is.
const SURFACE_LEVEL: f32 = 0.35;

/// Flags on the voxels' centres (`grid`'s points).
struct Grid {
    grid: SampleGrid,
    cells: Vec<bool>,
}

impl Grid {
    /// The six face neighbours of cell `i` inside the grid.
    fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let [nx, ny, nz] = self.grid.dims.to_array().map(|d| d as usize);
        let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
        [
            (x > 0).then(|| i - 1),
            (x + 1 < nx).then(|| i + 1),
            (y > 0).then(|| i - nx),
            (y + 1 < ny).then(|| i + nx),
            (z > 0).then(|| i - nx * ny),
            (z + 1 < nz).then(|| i + nx * ny),
        ]
        .into_iter()
        .flatten()
    }

    /// Grown by one cell across faces, `times` times.
    fn dilated(&self, times: usize) -> Vec<bool> {
        let mut cur = self.cells.clone();
        for _ in 0..times {
            let prev = cur.clone();
            for (i, &set) in prev.iter().enumerate() {
                if set {
                    for j in self.neighbours(i) {
                        cur[j] = true;
                    }
                }
            }
        }
        cur
    }
}

/// The closed surface of `mesh`'s solid, as described in the module doc. `None` for
/// a mesh with no triangle or no extent.
pub fn solid_remesh(mesh: &Mesh, options: &RemeshOptions) -> Option<Mesh> {
    let (lo, hi) = mesh.bounds()?;
    let extent = (hi - lo).max_element();
    if mesh.num_triangles() == 0 || !extent.is_finite() || extent <= 0.0 {
        return None;
    }
    let area: f64 = mesh
        .triangles()
        .map(|[a, b, c]| {
            let (pa, pb, pc) = (
                mesh.positions[a as usize],
                mesh.positions[b as usize],
                mesh.positions[c as usize],
            );
            0.5 * (pb - pa).cross(pc - pa).length() as f64
        })
        .filter(|a| a.is_finite())
        .sum();
    let by_count = (VERTICES_PER_CELL_AREA * area / options.vertices.max(100) as f64).sqrt() as f32;
    let res = options.resolution.max(8);
    let cell = by_count.min(extent / res as f32).max(extent / 1024.0);
    // Padding: the closing's reach and two cells more, so that the flood starts
    // outside everything and the blurred field is outside at the border.
    let pad = options.closing + 3;
    let origin = lo - Vec3::splat(pad as f32 * cell);
    let grid = SampleGrid {
        dims: ((hi - lo) / cell).ceil().as_uvec3() + UVec3::splat(2 * pad as u32 + 1),
        origin: origin + Vec3::splat(0.5 * cell),
        cell,
    };
    let dims = grid.dims.to_array().map(|d| d as usize);
    let mut walls = Grid {
        grid,
        cells: vec![false; grid.len()],
    };
    let cell_of = |p: Vec3| {
        let c = ((p - origin) / cell).floor().max(Vec3::ZERO).as_uvec3();
        (
            (c.x as usize).min(dims[0] - 1),
            (c.y as usize).min(dims[1] - 1),
            (c.z as usize).min(dims[2] - 1),
        )
    };
    // Each triangle sampled at under half a cell: every cell it crosses is marked.
    for [a, b, c] in mesh.triangles() {
        let (pa, pb, pc) = (
            mesh.positions[a as usize],
            mesh.positions[b as usize],
            mesh.positions[c as usize],
        );
        if !(pa.is_finite() && pb.is_finite() && pc.is_finite()) {
            continue;
        }
        let longest = (pb - pa)
            .length()
            .max((pc - pb).length())
            .max((pa - pc).length());
        let n = ((longest / (0.5 * cell)).ceil() as usize).clamp(1, 4096);
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let (x, y, z) = cell_of(pa + (pb - pa) * u + (pc - pa) * v);
                let k = grid.index(x, y, z);
                walls.cells[k] = true;
            }
        }
    }
    // Close: the walls grown, the outside flooded from a corner, grown back.
    let grown = walls.dilated(options.closing);
    let mut outside = Grid {
        grid,
        cells: vec![false; grown.len()],
    };
    let mut stack = vec![0usize];
    outside.cells[0] = true;
    while let Some(i) = stack.pop() {
        let next: Vec<usize> = outside
            .neighbours(i)
            .filter(|&j| !grown[j] && !outside.cells[j])
            .collect();
        for j in next {
            outside.cells[j] = true;
            stack.push(j);
        }
    }
    let outside = outside.dilated(options.closing);
    // The walls stay solid: a sheet with no inside keeps its one or two cells.
    let solid: Vec<f32> = outside
        .iter()
        .zip(&walls.cells)
        .map(|(&o, &w)| if !o || w { 1.0 } else { 0.0 })
        .collect();
    // One [1 2 1]/4 blur along each axis: the marching tetrahedra then cut cell edges
    // at varying places, a smoother surface than the voxels' faces.
    let mut field = solid;
    for axis in 0..3 {
        let stride = [1, dims[0], dims[0] * dims[1]][axis];
        let prev = field.clone();
        for (i, v) in field.iter_mut().enumerate() {
            let c = (i / stride) % dims[axis];
            let before = if c > 0 { prev[i - stride] } else { 0.0 };
            let after = if c + 1 < dims[axis] {
                prev[i + stride]
            } else {
                0.0
            };
            *v = 0.25 * before + 0.5 * prev[i] + 0.25 * after;
        }
    }
    // The surface at 0.35 of the blurred solid, not halfway: a sheet one cell thick
    // (0.5 at its middle after the blur) stays, a gap of two empty cells between two
    // parts (0.25 in it) stays open; only a one-cell gap (0.5) closes.
    for v in &mut field {
        *v = SURFACE_LEVEL - *v;
    }
    let out = mesh_field(&mut field, &grid);
    (out.num_triangles() > 0).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin::cylinder;

    #[test]
    fn parts_apart_stay_apart_and_sheets_stay() {
        // Two capped tubes (radius 0.25) 0.15 apart: the cell (0.02 here) is far finer
        // than the gap, so the closed surface has two spheres' topology (χ = 4).
        let c = cylinder(31, 16);
        let mut two = c.mesh.clone();
        let n = two.num_vertices() as u32;
        two.positions.extend(
            c.mesh
                .positions
                .iter()
                .map(|p| *p + Vec3::new(0.65, 0.0, 0.0)),
        );
        two.indices.extend(c.mesh.indices.iter().map(|i| i + n));
        let options = RemeshOptions {
            closing: 0,
            ..Default::default()
        };
        let re = solid_remesh(&two, &options).unwrap();
        assert!(re.edges().is_closed_manifold());
        assert_eq!(re.euler_characteristic(), 4);
        // A flat square with no inside: a closed slab a cell or two thick.
        let sheet = Mesh::new(
            vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(0.0, 0.0, 1.0),
            ],
            vec![0, 1, 2, 0, 2, 3],
        )
        .unwrap();
        let re = solid_remesh(&sheet, &RemeshOptions::default()).unwrap();
        assert!(re.edges().is_closed_manifold());
        assert_eq!(re.euler_characteristic(), 2);
        let (lo, hi) = re.bounds().unwrap();
        assert!(hi.y - lo.y < 0.1, "{lo} {hi}");
    }
}
