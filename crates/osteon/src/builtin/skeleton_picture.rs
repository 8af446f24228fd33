//! A skeleton found in a mesh, as a picture: the mesh from the front (left), and the
//! same outline behind the curve skeleton (blue) and the skeleton's bones and joints
//! (red) (right). `osteon skeleton --png` draws it.

use super::mesh_picture::meshes_picture_from;
use crate::mesh::Mesh;
use crate::skeletonize::{CurveTree, PlacedJoint};
use glam::{Mat4, Vec3};

/// Geometry to draw: positions, triangles, a colour a vertex.
#[derive(Default)]
struct Drawing {
    positions: Vec<Vec3>,
    triangles: Vec<u32>,
    colors: Vec<[u8; 3]>,
}

impl Drawing {
    /// A square prism of half-width `r` from `a` to `b`.
    fn bar(&mut self, a: Vec3, b: Vec3, r: f32, color: [u8; 3]) {
        let d = (b - a).normalize_or_zero();
        if d == Vec3::ZERO {
            return self.cube(a, r, color);
        }
        let u = d.any_orthonormal_vector() * r;
        let v = d.cross(u);
        let k = self.positions.len() as u32;
        for end in [a, b] {
            for (x, y) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
                self.positions.push(end + u * x + v * y);
                self.colors.push(color);
            }
        }
        for s in 0..4u32 {
            let (p, q) = (s, (s + 1) % 4);
            self.triangles.extend_from_slice(&[
                k + p,
                k + q,
                k + 4 + q,
                k + p,
                k + 4 + q,
                k + 4 + p,
            ]);
        }
    }

    /// A cube of half-width `r` at `c`.
    fn cube(&mut self, c: Vec3, r: f32, color: [u8; 3]) {
        let k = self.positions.len() as u32;
        for i in 0..8 {
            let s = |bit: u32| if i & bit == 0 { -r } else { r };
            self.positions.push(c + Vec3::new(s(1), s(2), s(4)));
            self.colors.push(color);
        }
        const FACES: [[u32; 4]; 6] = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        for f in FACES {
            self.triangles.extend_from_slice(&[
                k + f[0],
                k + f[1],
                k + f[2],
                k + f[0],
                k + f[2],
                k + f[3],
            ]);
        }
    }
}

/// The PNG (900 x 600): `mesh` seen along `-front` with `up` up, then its outline
/// pushed back behind the curve `tree` and the `joints`.
pub fn skeleton_picture(
    mesh: &Mesh,
    tree: &CurveTree,
    joints: &[PlacedJoint],
    up: Vec3,
    front: Vec3,
) -> Vec<u8> {
    // The camera looks at the character's front: its left on the picture's right.
    let left = up.cross(front);
    let view = Mat4::from_cols(
        (-left).extend(0.0),
        up.extend(0.0),
        front.extend(0.0),
        glam::Vec4::W,
    )
    .transpose();
    let size = mesh.diagonal().max(f32::MIN_POSITIVE);
    let grey = vec![[200u8, 196, 188]; mesh.num_vertices()];
    // Behind everything on the right: the outline, pale.
    let mut right = Drawing {
        positions: mesh
            .positions
            .iter()
            .map(|&p| p - front * 10.0 * size)
            .collect(),
        triangles: mesh.indices.clone(),
        colors: vec![[232u8, 230, 224]; mesh.num_vertices()],
    };
    let (points, segments) = tree.segments();
    for (a, b) in segments {
        let (p, q) = (points[a as usize], points[b as usize]);
        right.bar(
            p + front * size,
            q + front * size,
            0.003 * size,
            [60, 90, 220],
        );
    }
    for j in joints {
        let p = j.position + front * 2.0 * size;
        if let Some(parent) = j.parent {
            let q = joints[parent].position + front * 2.0 * size;
            right.bar(p, q, 0.004 * size, [215, 60, 50]);
        }
        right.cube(p, 0.009 * size, [150, 20, 20]);
    }
    meshes_picture_from(
        &[
            (&mesh.positions, &mesh.indices, &grey),
            (&right.positions, &right.triangles, &right.colors),
        ],
        900,
        600,
        view,
    )
}
