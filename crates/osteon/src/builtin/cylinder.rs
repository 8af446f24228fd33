//! The classic skinning test subject: a closed cylinder around a two-joint bone along
//! +Y, weights blending linearly from the first joint to the second across a band
//! around the middle (exactly 1/2 and 1/2 at the middle ring).

use crate::clip::Clip;
use crate::mesh::Mesh;
use crate::pose::{forward_kinematics, Pose};
use crate::skeleton::{JointDef, Skeleton};
use crate::skin::SkinWeights;
use crate::skin::{palette, rest_inverse_bind};
use glam::{Mat4, Quat, Vec3};
use std::f32::consts::TAU;

/// A skinned cylinder: its skeleton (`bone0` at the origin, `bone1` at the middle,
/// an end site at the top), the mesh, and the weights.
#[derive(Debug, Clone)]
pub struct SkinnedCylinder {
    pub skeleton: Skeleton,
    pub mesh: Mesh,
    pub weights: SkinWeights,
    /// The vertices of the middle ring, in order around it.
    pub middle_ring: Vec<u32>,
    pub length: f32,
    pub radius: f32,
}

impl SkinnedCylinder {
    /// The skinning palette with the middle joint rotated by `q` (the first joint at
    /// rest): what the twist and bend experiments deform the cylinder with.
    pub fn palette(&self, q: Quat) -> Vec<Mat4> {
        let mut pose = Pose::rest(&self.skeleton);
        pose.rotations[1] = q;
        let mut model = vec![Mat4::IDENTITY; self.skeleton.len()];
        forward_kinematics(&self.skeleton, pose.as_ref(), &mut model)
            .expect("rest pose matches its skeleton");
        let mut pal = vec![Mat4::IDENTITY; model.len()];
        palette(
            &Mat4::IDENTITY,
            &model,
            &rest_inverse_bind(&self.skeleton),
            &mut pal,
        )
        .expect("sizes match");
        pal
    }

    /// The twist and bend experiments as clips of 31 frames over one second, the
    /// middle joint going from rest to 180 degrees about the bone (`twist`) and to 90
    /// degrees across it (`bend`): the viewer's LBS-against-DQS subject.
    pub fn clips(&self) -> Vec<(String, Clip)> {
        let frames = 31;
        let make = |axis: Vec3, angle: f32| {
            let rest = Pose::rest(&self.skeleton);
            let (mut rot, mut tr) = (Vec::new(), Vec::new());
            for f in 0..frames {
                let mut r = rest.rotations.clone();
                r[1] = Quat::from_axis_angle(axis, angle * f as f32 / (frames - 1) as f32);
                rot.extend(r);
                tr.extend_from_slice(&rest.translations);
            }
            Clip::new(self.skeleton.clone(), 1.0 / 30.0, rot, tr).expect("sizes match")
        };
        vec![
            ("twist".into(), make(Vec3::Y, std::f32::consts::PI)),
            ("bend".into(), make(Vec3::Z, std::f32::consts::FRAC_PI_2)),
        ]
    }
}

/// `rings` rings (odd, so that one lies at the middle; at least 3) of `segments`
/// vertices, length 2 and radius 0.25, blend band a quarter of the length wide, and
/// a centre vertex on each cap.
pub fn cylinder(rings: usize, segments: usize) -> SkinnedCylinder {
    let rings = rings.max(3) | 1;
    let segments = segments.max(3);
    let (length, radius) = (2.0f32, 0.25f32);
    let half = length / 2.0;
    let band = length / 8.0; // half-width of the blend band
    let skeleton = Skeleton::new(vec![
        JointDef::new("bone0", None, Vec3::ZERO),
        JointDef::new("bone1", Some(0), Vec3::new(0.0, half, 0.0)),
        JointDef::end_site("bone1_end", 1, Vec3::new(0.0, half, 0.0)),
    ])
    .expect("a valid skeleton");
    let mut positions = Vec::with_capacity(rings * segments + 2);
    let mut influences = Vec::with_capacity(rings * segments + 2);
    let weight = |y: f32| ((y - (half - band)) / (2.0 * band)).clamp(0.0, 1.0);
    for r in 0..rings {
        let y = length * r as f32 / (rings - 1) as f32;
        let w1 = weight(y);
        for s in 0..segments {
            let a = TAU * s as f32 / segments as f32;
            positions.push(Vec3::new(radius * a.cos(), y, -radius * a.sin()));
            influences.push(vec![(0, 1.0 - w1), (1, w1)]);
        }
    }
    let (bottom, top) = (positions.len() as u32, positions.len() as u32 + 1);
    positions.push(Vec3::ZERO);
    positions.push(Vec3::new(0.0, length, 0.0));
    influences.push(vec![(0, 1.0)]);
    influences.push(vec![(1, 1.0)]);
    let mut indices = Vec::with_capacity(6 * rings * segments);
    let at = |r: usize, s: usize| (r * segments + s % segments) as u32;
    for r in 0..rings - 1 {
        for s in 0..segments {
            // Counter-clockwise seen from outside.
            indices.extend_from_slice(&[at(r, s), at(r, s + 1), at(r + 1, s + 1)]);
            indices.extend_from_slice(&[at(r, s), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    for s in 0..segments {
        indices.extend_from_slice(&[bottom, at(0, s + 1), at(0, s)]);
        indices.extend_from_slice(&[top, at(rings - 1, s), at(rings - 1, s + 1)]);
    }
    let mut mesh = Mesh::new(positions, indices).expect("a valid mesh");
    mesh.compute_normals();
    let weights = SkinWeights::from_influences(4, 3, influences).expect("valid weights");
    let m = rings / 2;
    SkinnedCylinder {
        skeleton,
        mesh,
        weights,
        middle_ring: (0..segments).map(|s| at(m, s)).collect(),
        length,
        radius,
    }
}
