//! Bone heat on meshes as they come: valid weights everywhere, vertices next to a bone
//! held by it, and broken meshes (duplicate vertices, degenerate triangles, a
//! non-manifold fin, stray points, boxes that see no bone) rigged anyway, with a report
//! of what was repaired.

use osteon::glam::Vec3;
use osteon::rig::{body, bones_in_pose, heat_weights, BodyOptions, HeatOptions};
use osteon::Mesh;

/// A closed box, faces outwards, 8 vertices.
fn cube(centre: Vec3, half: f32) -> (Vec<Vec3>, Vec<u32>) {
    let p = (0..8)
        .map(|i| {
            centre
                + half
                    * Vec3::new(
                        if i & 1 == 0 { -1.0 } else { 1.0 },
                        if i & 2 == 0 { -1.0 } else { 1.0 },
                        if i & 4 == 0 { -1.0 } else { 1.0 },
                    )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let idx = quads
        .iter()
        .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
        .collect();
    (p, idx)
}

fn append(mesh: &mut Mesh, (p, idx): (Vec<Vec3>, Vec<u32>)) {
    let k = mesh.positions.len() as u32;
    mesh.positions.extend(p);
    mesh.indices.extend(idx.iter().map(|i| i + k));
}

#[test]
fn walker_body_weights_are_valid_and_follow_the_nearest_bone() {
    let walker = osteon::builtin::walker();
    let sk = walker.skeleton();
    let mesh = body(sk, &BodyOptions::default()).unwrap();
    let (w, report) = heat_weights(&mesh, sk, &HeatOptions::default()).unwrap();
    w.validate(sk.len()).unwrap();
    assert!(report.blind_pieces.is_empty());
    for v in 0..mesh.num_vertices() {
        let sum: f32 = w.vertex(v).map(|x| x.1).sum();
        assert!((sum - 1.0).abs() < 1e-4, "vertex {v}: sum {sum}");
        assert!(w.vertex(v).all(|x| x.1 >= 0.0));
        assert!(
            w.vertex(v).next().unwrap().1 > 0.0,
            "vertex {v} has no influence"
        );
    }
    // A vertex far nearer one bone than any other (less than half the distance) is
    // dominated by that bone's joint.
    let bones = bones_in_pose(sk);
    let (mut near, mut held) = (0, 0);
    for (v, &p) in mesh.positions.iter().enumerate() {
        let mut d: Vec<(f32, usize)> = bones.iter().map(|b| (b.distance(p), b.joint)).collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        if d.len() > 1 && d[0].0 < 0.5 * d[1].0 && d[0].1 != d[1].1 {
            near += 1;
            held += usize::from(w.vertex(v).next().unwrap().0 == d[0].1);
        }
    }
    assert!(near > 1000, "{near}");
    assert!(held as f64 > 0.97 * near as f64, "{held} of {near}");
}

#[test]
fn broken_meshes_rig_with_a_report() {
    let walker = osteon::builtin::walker();
    let sk = walker.skeleton();
    let mut mesh = body(
        sk,
        &BodyOptions {
            resolution: 48,
            thickness: 1.0,
        },
    )
    .unwrap();
    let size = mesh.diagonal();
    let n = mesh.num_vertices() as u32;
    // Duplicate vertices: the first triangle's corners again, and a triangle on them
    // (as a texture seam leaves them).
    let t: Vec<u32> = mesh.indices[..3].to_vec();
    let dup: Vec<Vec3> = t.iter().map(|&i| mesh.positions[i as usize]).collect();
    mesh.positions.extend(&dup);
    mesh.indices.extend([n, n + 1, n + 2]);
    // Degenerate triangles: a repeated index, and three points on a line.
    mesh.indices.extend([0, 0, 1]);
    let m = mesh.positions.len() as u32;
    let a = mesh.positions[0];
    mesh.positions
        .extend([a, a + Vec3::X * 0.01 * size, a + Vec3::X * 0.02 * size]);
    mesh.indices.extend([m, m + 1, m + 2]);
    // A non-manifold fin: a third triangle on the first triangle's first edge.
    let f = mesh.positions.len() as u32;
    mesh.positions.push(a + Vec3::Y * 0.05 * size);
    mesh.indices.extend([t[0], t[1], f]);
    // A box far to the side, and a small box inside it: neither sees a bone (a segment
    // from them to any bone crosses the body's skin).
    let far = Vec3::new(3.0 * size, 0.5 * size, 0.0);
    append(&mut mesh, cube(far, 0.2 * size));
    append(&mut mesh, cube(far, 0.05 * size));
    mesh.compute_normals();

    let (w, report) = heat_weights(&mesh, sk, &HeatOptions::default()).unwrap();
    w.validate(sk.len()).unwrap();
    assert_eq!(w.num_vertices(), mesh.num_vertices());
    assert!(report.welded_vertices >= 6, "{report:?}");
    assert!(report.degenerate_triangles >= 2, "{report:?}");
    // The boxes are blind; so may be the two stray points of the line-shaped triangle
    // (one piece each), depending on whether a bone sees them past the skin at vertex 0.
    let mut blind = report.blind_pieces.clone();
    blind.sort_unstable();
    blind.retain(|&n| n != 1);
    assert_eq!(blind, vec![8, 8], "{report:?}");
    assert!(report.blind_pieces.len() <= 4, "{report:?}");
    assert_eq!(report.pieces, 5, "{report:?}");
    for v in 0..mesh.num_vertices() {
        assert!(
            w.vertex(v).next().unwrap().1 > 0.0,
            "vertex {v} has no influence"
        );
    }
}
