//! The skinned cylinder with blend shapes: a character in a few lines whose every
//! vertex is morphed and skinned, for the viewer's GPU check and as a demo of glTF's
//! order (morph first, then skin). `osteon example blendshapes OUT.glb`.

use super::cylinder;
use crate::io::gltf::{
    Animation, Gltf, Interpolation, Materials, MeshAsset, MorphAnimation, MorphTarget, Skin,
    WeightsTrack,
};
use crate::skin::rest_inverse_bind;
use glam::{Mat4, Vec3};

/// The cylinder (33 rings of 32) skinned to its two bones with two targets, `bulge`
/// (the blend band swells, a muscle) and `taper` (the far end narrows), its `bend`
/// and `twist` clips, and under `bend` a weights track: the bulge grows with the bend,
/// the taper comes and goes.
pub fn blend_shapes() -> Gltf {
    let c = cylinder(33, 32);
    let mesh = &c.mesh;
    let target = |offset: &dyn Fn(Vec3) -> Vec3| -> MorphTarget {
        let mut moved = mesh.clone();
        for p in &mut moved.positions {
            *p += offset(*p);
        }
        moved.compute_normals();
        let mut base = mesh.clone();
        base.compute_normals();
        MorphTarget {
            positions: mesh.positions.iter().map(|&p| offset(p)).collect(),
            normals: moved
                .normals
                .iter()
                .zip(&base.normals)
                .map(|(a, b)| *a - *b)
                .collect(),
            tangents: Vec::new(),
        }
    };
    let radial = |p: Vec3| Vec3::new(p.x, 0.0, p.z);
    // A smooth bump over the blend band (y in 0.75..1.25) and a taper over the top half.
    let bulge = target(&|p| {
        let s = ((p.y - 1.0) / 0.25).clamp(-1.0, 1.0);
        radial(p) * 0.35 * (0.5 + 0.5 * (std::f32::consts::PI * s).cos())
    });
    let taper = target(&|p| radial(p) * (-0.5 * ((p.y - 1.0).max(0.0))));
    let clips = c.clips();
    let bend = &clips
        .iter()
        .find(|(n, _)| n == "bend")
        .expect("the cylinder's bend")
        .1;
    let frames = bend.num_frames();
    let times: Vec<f64> = (0..frames).map(|f| f as f64 * bend.frame_time()).collect();
    let values: Vec<f32> = (0..frames)
        .flat_map(|f| {
            let s = f as f32 / (frames - 1) as f32;
            [s, (std::f32::consts::PI * s).sin()]
        })
        .collect();
    let skeleton = c.skeleton.clone();
    Gltf {
        skins: vec![Skin {
            name: "cylinder".into(),
            inverse_bind: rest_inverse_bind(&skeleton),
            root_transform: Mat4::IDENTITY,
            joint_nodes: (0..skeleton.len()).collect(),
            animations: clips
                .into_iter()
                .map(|(name, clip)| Animation { name, clip })
                .collect(),
            skeleton,
        }],
        meshes: vec![MeshAsset {
            name: "cylinder".into(),
            mesh: c.mesh.clone(),
            skin: Some(0),
            weights: Some(c.weights.clone()),
            morph_targets: vec![bulge, taper],
            morph_weights: vec![0.0, 0.0],
            extras: Some(serde_json::json!({ "targetNames": ["bulge", "taper"] })),
            transform: Mat4::IDENTITY,
            primitives: Vec::new(),
            parent_joint: None,
        }],
        materials: Materials::default(),
        morph_animations: vec![MorphAnimation {
            name: "bend".into(),
            tracks: vec![WeightsTrack {
                mesh: 0,
                interpolation: Interpolation::Linear,
                times,
                values,
                targets: 2,
            }],
        }],
        warnings: Vec::new(),
    }
}
