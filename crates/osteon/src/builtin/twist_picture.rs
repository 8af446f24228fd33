//! A picture of the twisted cylinder skinned by LBS (left) and DQS (right), drawn by
//! a tiny software rasteriser (z-buffer, Lambert shading, stripes around the axis so
//! that the twist shows), written as PNG without a dependency: the demo's picture of
//! where the two methods differ, `osteon example twist OUT.glb --png OUT.png`; and the
//! bent cylinder by LBS and through a skinned lattice, `osteon example lattice`.

use super::cylinder;
use super::mesh_picture::fill;
use crate::skin::{dqs, lbs, DqsPalette, NormalMode};
use glam::{Mat4, Quat, Vec3};

const W: usize = 640;
const H: usize = 220;

/// The picture of the cylinder twisted by `degrees` about its axis, as PNG bytes
/// (640x220): LBS on the left, DQS on the right.
pub fn twist_picture(degrees: f32) -> Vec<u8> {
    let c = cylinder(81, 64);
    let pal = c.palette(Quat::from_rotation_y(degrees.to_radians()));
    let v = c.mesh.num_vertices();
    let (mut pl, mut pd, mut n) = (
        vec![Vec3::ZERO; v],
        vec![Vec3::ZERO; v],
        vec![Vec3::ZERO; v],
    );
    lbs(
        &pal,
        &c.weights,
        &c.mesh.positions,
        &c.mesh.normals,
        &mut pl,
        &mut n,
        NormalMode::Cofactor,
    )
    .expect("the cylinder's palette, weights and buffers agree");
    dqs(
        &DqsPalette::new(&pal),
        &c.weights,
        &c.mesh.positions,
        &c.mesh.normals,
        &mut pd,
        &mut n,
    )
    .expect("the cylinder's palette, weights and buffers agree");

    draw(&c, [&pl, &pd], Vec3::new(0.0, 1.0, 0.0), 135.0)
}

/// The cylinder bent 90 degrees at its middle joint, skinned by LBS (left) and
/// through a skinned lattice of 2x6x2 cells (right, [`crate::deform`]), as PNG bytes,
/// and the lattice's mesh.
pub fn lattice_picture() -> (Vec<u8>, crate::mesh::Mesh) {
    let c = cylinder(81, 64);
    let pal = c.palette(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
    let v = c.mesh.num_vertices();
    let mut pl = vec![Vec3::ZERO; v];
    lbs(
        &pal,
        &c.weights,
        &c.mesh.positions,
        &[],
        &mut pl,
        &mut [],
        NormalMode::Rigid,
    )
    .expect("the cylinder's palette, weights and buffers agree");
    let joints = crate::rig::rest_positions(&c.skeleton);
    let lattice = crate::deform::Lattice::around(&c.mesh.positions, [2, 6, 2], 0.05)
        .expect("the cylinder has points");
    let sl = crate::deform::SkinnedLattice::by_distance(
        lattice,
        &c.skeleton,
        &joints,
        2,
        &c.mesh.positions,
        false,
    )
    .expect("the cylinder's skeleton weights its lattice");
    let mut control = vec![Vec3::ZERO; lattice.num_control()];
    let mut pf = vec![Vec3::ZERO; v];
    sl.deform(&pal, &[], &mut control, &mut pf)
        .expect("buffers sized for the lattice and the mesh");
    let mut mesh = c.mesh.clone();
    mesh.positions = pf.clone();
    mesh.compute_normals();
    // Bent, it reaches from y = 0 to 1 then out along -x: framed about its elbow.
    (
        draw(&c, [&pl, &pf], Vec3::new(-0.45, 0.75, 0.0), 150.0),
        mesh,
    )
}

/// The cylinder bent 60 degrees at its middle joint by LBS, without (left) and with
/// (right) dynamic wrinkles across the inside of the bend ([`crate::deform::wrinkles`]:
/// five folds on a curve placed automatically), seen from the inside of the bend, as
/// PNG bytes, and the wrinkled mesh.
pub fn wrinkle_picture() -> (Vec<u8>, crate::mesh::Mesh) {
    // The camera turned toward the inside of the bend.
    const TILT: f32 = 1.2;
    const BEND: f32 = 60.0;
    use crate::deform::wrinkles::{across_joint, Wrinkles};
    let c = cylinder(161, 64);
    let pal = c.palette(Quat::from_rotation_z(BEND.to_radians()));
    let (pl, n) = skinned(&c, &pal, &c.mesh);
    let joints = crate::rig::rest_positions(&c.skeleton);
    // A bend about +Z folds the cylinder on its -X side.
    let wrinkle = across_joint(&c.mesh, &c.skeleton, &joints, 1, -Vec3::X, 5)
        .expect("the cylinder's middle joint has bones on both sides");
    let w = Wrinkles::new(&c.mesh.positions, &[wrinkle]).expect("a path on the cylinder");
    let mut pw = pl.clone();
    w.apply(&mut pw, &n)
        .expect("buffers sized for the cylinder");
    let mut mesh = c.mesh.clone();
    mesh.positions = pw.clone();
    mesh.compute_normals();
    (
        draw_stripes(&c, [&pl, &pw], Vec3::new(-0.3, 0.8, 0.0), 170.0, TILT, 64),
        mesh,
    )
}

/// The blend shapes example ([`super::blend_shapes`]) at the end of its bend, skinned
/// by LBS without (left) and with (right) its two targets at their weights there
/// (the bulge full, the taper gone back to zero) plus the taper at half, as PNG bytes.
pub fn blend_shapes_picture() -> Vec<u8> {
    let g = super::blend_shapes();
    let c = cylinder(33, 32);
    let asset = &g.meshes[0];
    let pal = c.palette(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
    let targets =
        crate::deform::MorphTargets::from_dense(c.mesh.num_vertices(), &asset.morph_targets)
            .expect("the example's targets fit its mesh");
    let morphed = crate::deform::morph_mesh(&c.mesh, &targets, &[1.0, 0.5])
        .expect("two weights for two targets");
    let mut plain = c.mesh.clone();
    plain.compute_normals();
    let (a, b) = (skinned(&c, &pal, &plain).0, skinned(&c, &pal, &morphed).0);
    draw_stripes(&c, [&a, &b], Vec3::new(-0.45, 0.75, 0.0), 150.0, 0.35, 32)
}

/// `mesh` (the cylinder's, perhaps morphed) skinned by LBS with `pal`: positions and
/// normals.
fn skinned(
    c: &super::SkinnedCylinder,
    pal: &[Mat4],
    mesh: &crate::mesh::Mesh,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let v = mesh.num_vertices();
    let (mut p, mut n) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
    lbs(
        pal,
        &c.weights,
        &mesh.positions,
        &mesh.normals,
        &mut p,
        &mut n,
        NormalMode::Cofactor,
    )
    .expect("the cylinder's palette, weights and buffers agree");
    (p, n)
}

/// Two deformations of the cylinder side by side, `centre` in the middle of each half,
/// `scale` pixels a unit.
fn draw(c: &super::SkinnedCylinder, sides: [&[Vec3]; 2], centre: Vec3, scale: f32) -> Vec<u8> {
    draw_stripes(c, sides, centre, scale, 0.35, 64)
}

/// [`draw`] with the camera tilted by `tilt` radians about the screen's horizontal,
/// for a cylinder of `segments` around.
fn draw_stripes(
    c: &super::SkinnedCylinder,
    sides: [&[Vec3]; 2],
    centre: Vec3,
    scale: f32,
    tilt: f32,
    segments: usize,
) -> Vec<u8> {
    let mut rgb = vec![[245u8, 245, 240]; W * H];
    let mut depth = vec![f32::INFINITY; W * H];
    // The cylinder lies along X on screen: world Y becomes screen X.
    let view = Mat4::from_rotation_x(tilt) * Mat4::from_rotation_z(-std::f32::consts::FRAC_PI_2);
    for (k, positions) in sides.iter().enumerate() {
        let cx = if k == 0 {
            W as f32 * 0.25
        } else {
            W as f32 * 0.75
        };
        // Depth is -z: the camera looks down -Z, so nearer points have larger z.
        let project = |p: Vec3| {
            let q = view.transform_point3(p - centre);
            Vec3::new(cx + q.x * scale, H as f32 * 0.5 - q.y * scale, -q.z)
        };
        for (t, tri) in c.mesh.triangles().enumerate() {
            let p: Vec<Vec3> = tri.iter().map(|&i| positions[i as usize]).collect();
            let normal = view
                .transform_vector3((p[1] - p[0]).cross(p[2] - p[0]))
                .normalize_or_zero();
            let light = normal.dot(Vec3::new(-0.3, 0.6, 0.75).normalize()).max(0.0) * 0.75 + 0.25;
            // Stripes: the segment around the axis the triangle started at.
            let seg = (t / 2) % segments;
            let base = if (seg * 16 / segments).is_multiple_of(2) {
                [70.0, 130.0, 200.0]
            } else {
                [235.0, 160.0, 60.0]
            };
            let color = base.map(|c| (c * light).min(255.0) as u8);
            let s: Vec<Vec3> = p.iter().map(|&x| project(x)).collect();
            fill(&mut rgb, &mut depth, W, &s, color);
        }
    }
    crate::io::png::encode_rgb(W, H, &rgb)
}
