//! The glTF writer: real characters and BVH clips written, checked by the Khronos
//! validator and three.js's GLTFLoader (Node, tools/node), and read back.

mod common;

use glam::{Mat4, Vec3};
use osteon::io::gltf::{read_gltf, write_gltf, GltfOutput};
use osteon::skin::{lbs, palette, NormalMode};
use std::path::Path;

fn skinned(path: &Path, anim: usize, frame: usize) -> Vec<Vec3> {
    let g = read_gltf(path).unwrap_or_else(|e| panic!("{e}"));
    let (asset, skin) = g.character().unwrap();
    let clip = &skin.animations[anim].clip;
    let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
    osteon::forward_kinematics(&skin.skeleton, clip.frame(frame), &mut model).unwrap();
    let mut pal = vec![Mat4::IDENTITY; model.len()];
    palette(&skin.root_transform, &model, &skin.inverse_bind, &mut pal).unwrap();
    let mut out = vec![Vec3::ZERO; asset.mesh.num_vertices()];
    lbs(
        &pal,
        asset.weights.as_ref().unwrap(),
        &asset.mesh.positions,
        &[],
        &mut out,
        &mut [],
        NormalMode::Rigid,
    )
    .unwrap();
    out
}

#[test]
fn real_characters_write_validate_and_read_back() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let out_dir = common::scratch("gltf-write");
    let mut written = Vec::new();
    for name in ["Fox.glb", "RiggedFigure.glb", "SimpleSkin.gltf"] {
        let src = dir.join("mesh").join(name);
        let g = read_gltf(&src).unwrap();
        let (asset, skin) = g.character().unwrap();
        let clips: Vec<(&str, &osteon::Clip)> = skin
            .animations
            .iter()
            .map(|a| (a.name.as_str(), &a.clip))
            .collect();
        let out = GltfOutput {
            skeleton: &skin.skeleton,
            mesh: Some((&asset.mesh, asset.weights.as_ref().unwrap())),
            inverse_bind: Some(&skin.inverse_bind),
            clips: &clips,
            root_transform: skin.root_transform,
            look: None,
        };
        for ext in ["glb", "gltf"] {
            let dst = out_dir.join(format!("{}.{ext}", name.split('.').next().unwrap()));
            write_gltf(&dst, &out).unwrap();
            // Read back: the same character, moving the same way.
            let back = read_gltf(&dst).unwrap();
            let (a2, s2) = back.character().unwrap();
            assert_eq!(a2.mesh.num_vertices(), asset.mesh.num_vertices());
            assert_eq!(s2.skeleton.names(), skin.skeleton.names());
            assert_eq!(s2.animations.len(), skin.animations.len());
            let diag = asset.mesh.diagonal();
            for (ai, a) in skin.animations.iter().enumerate() {
                for f in [0, a.clip.num_frames() / 2, a.clip.num_frames() - 1] {
                    let (p, q) = (skinned(&src, ai, f), skinned(&dst, ai, f));
                    let worst = p
                        .iter()
                        .zip(&q)
                        .map(|(a, b)| (*a - *b).length())
                        .fold(0.0, f32::max);
                    assert!(
                        worst <= 1e-5 * diag,
                        "{name} -> {ext}: animation {ai} frame {f} off by {worst}"
                    );
                }
            }
            written.push(dst);
        }
    }
    if let Some(rows) = common::check_with_other_tools(&written) {
        for r in &rows {
            assert_eq!(r["errors"], 0, "{r}");
            assert_eq!(r["three"]["skinnedMeshes"], 1, "{r}");
        }
    }
}

#[test]
fn a_bvh_clip_becomes_a_skeleton_with_an_animation() {
    let walker = osteon::builtin::walker();
    let dir = common::scratch("gltf-bvh");
    let dst = dir.join("walker.glb");
    write_gltf(
        &dst,
        &GltfOutput::skeleton(walker.skeleton(), &[("walk", &walker)]),
    )
    .unwrap();
    let g = read_gltf(&dst).unwrap();
    let skin = &g.skins[0];
    assert_eq!(skin.skeleton.names(), walker.skeleton().names());
    let clip = &skin.animation("walk").unwrap().clip;
    assert_eq!(clip.num_frames(), walker.num_frames());
    assert!((clip.frame_time() - walker.frame_time()).abs() < 1e-6);
    let (mut a, mut b) = (
        vec![Mat4::IDENTITY; clip.num_joints()],
        vec![Mat4::IDENTITY; clip.num_joints()],
    );
    for f in [0, 40, 132] {
        osteon::forward_kinematics(walker.skeleton(), walker.frame(f), &mut a).unwrap();
        osteon::forward_kinematics(&skin.skeleton, clip.frame(f), &mut b).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!(
                x.w_axis.abs_diff_eq(y.w_axis, 1e-3),
                "frame {f}: {} vs {}",
                x.w_axis,
                y.w_axis
            );
        }
    }
    if let Some(rows) = common::check_with_other_tools(&[dst]) {
        assert_eq!(rows[0]["errors"], 0, "{}", rows[0]);
        assert_eq!(rows[0]["three"]["animations"], 1, "{}", rows[0]);
    }
}

#[test]
fn eight_influences_write_as_two_sets_and_read_back() {
    // The cylinder's weights widened to 8 influences with small extra weights.
    let c = osteon::builtin::cylinder(9, 8);
    let skeleton = osteon::Skeleton::new(
        (0..10)
            .map(|i| {
                osteon::JointDef::new(
                    format!("j{i}"),
                    if i == 0 { None } else { Some(i - 1) },
                    Vec3::new(0.0, 0.2, 0.0),
                )
            })
            .collect(),
    )
    .unwrap();
    let v = c.mesh.num_vertices();
    let weights = osteon::skin::SkinWeights::from_influences(
        8,
        10,
        (0..v).map(|i| {
            (0..8)
                .map(|k| (((i + k) % 10) as u32, 1.0 + k as f32))
                .collect()
        }),
    )
    .unwrap();
    let dir = common::scratch("gltf-8");
    let path = dir.join("eight.glb");
    let out = GltfOutput {
        mesh: Some((&c.mesh, &weights)),
        ..GltfOutput::skeleton(&skeleton, &[])
    };
    write_gltf(&path, &out).unwrap();
    let g = read_gltf(&path).unwrap();
    let back = g.meshes[0].weights.as_ref().unwrap();
    assert_eq!(back.k(), 8);
    for i in 0..v {
        let (a, b): (Vec<_>, Vec<_>) = (weights.vertex(i).collect(), back.vertex(i).collect());
        for ((ja, wa), (jb, wb)) in a.iter().zip(&b) {
            assert_eq!(ja, jb);
            assert!((wa - wb).abs() < 1e-6);
        }
    }
    if let Some(rows) = common::check_with_other_tools(&[path]) {
        assert_eq!(rows[0]["errors"], 0, "{}", rows[0]);
    }
}

#[test]
fn tangents_are_written_read_and_skinned() {
    let mut c = osteon::builtin::cylinder(9, 12);
    // Around the axis: the derivative of (r cos a, y, -r sin a) in a.
    c.mesh.tangents = c
        .mesh
        .positions
        .iter()
        .map(|p| {
            let t = Vec3::new(p.z, 0.0, -p.x).normalize_or(Vec3::X);
            t.extend(1.0)
        })
        .collect();
    let dir = common::scratch("gltf-tangents");
    let path = dir.join("tangents.glb");
    let out = GltfOutput {
        mesh: Some((&c.mesh, &c.weights)),
        ..GltfOutput::skeleton(&c.skeleton, &[])
    };
    write_gltf(&path, &out).unwrap();
    let g = read_gltf(&path).unwrap();
    let (asset, skin) = g.character().unwrap();
    assert_eq!(asset.mesh.tangents, c.mesh.tangents);
    let mut pose = osteon::Pose::rest(&skin.skeleton);
    pose.rotations[1] = glam::Quat::from_rotation_z(1.0);
    let bent = asset
        .rig(skin)
        .unwrap()
        .deform(pose.as_ref(), osteon::skin::Method::Lbs)
        .unwrap();
    for t in &bent.tangents {
        assert!(
            (t.truncate().length() - 1.0).abs() < 1e-4 && t.w == 1.0,
            "{t}"
        );
    }
    if let Some(rows) = common::check_with_other_tools(&[path]) {
        assert_eq!(rows[0]["errors"], 0, "{}", rows[0]);
    }
}
