//! A glTF file written back keeps what it was given: every mesh (names, vertices,
//! primitives and their materials, morph targets, rigid meshes under joints), every
//! skin and every clip, materials, textures and image bytes; read back by osteon and
//! checked by the Khronos validator and three.js. The skinned positions of the copy
//! against the original's, and in other units against the original's times the scale.

mod common;

use osteon::glam::Vec3;
use osteon::io::gltf::{read_gltf, write_gltf_document, Gltf};
use osteon::skin::Method;
use osteon::Wrap;
use std::path::PathBuf;

fn real_gltf_files() -> Vec<PathBuf> {
    let Some(dir) = common::shared_data() else {
        return Vec::new();
    };
    [
        "Fox.glb",
        "RobotExpressive.glb",
        "RiggedFigure.glb",
        "SimpleSkin.gltf",
        "SimpleMorph.gltf",
    ]
    .iter()
    .map(|f| dir.join("mesh").join(f))
    .collect()
}

/// Skinned positions of every skinned mesh of `g` at time `t` of each skin's clip `a`.
fn skinned_at(g: &Gltf, a: usize, t: f64) -> Vec<Vec<Vec3>> {
    g.meshes
        .iter()
        .filter_map(|m| {
            let skin = &g.skins[m.skin?];
            let rig = m.rig(skin)?;
            let mut pose = osteon::Pose::rest(&skin.skeleton);
            if let Some(anim) = skin.animations.get(a) {
                anim.clip.sample(t, Wrap::Clamp, &mut pose).unwrap();
            }
            Some(rig.deform(pose.as_ref(), Method::Lbs).unwrap().positions)
        })
        .collect()
}

fn size(g: &Gltf) -> f32 {
    g.meshes
        .iter()
        .filter_map(|m| m.mesh.bounds())
        .map(|(lo, hi)| (hi - lo).length())
        .fold(0.0, f32::max)
}

#[test]
fn real_files_written_back_keep_meshes_skins_clips_and_materials() {
    let dir = common::scratch("gltf-keep");
    let mut written = Vec::new();
    for path in real_gltf_files() {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let a = read_gltf(&path).unwrap();
        let out = dir.join(format!("{name}.glb"));
        write_gltf_document(&out, &a).unwrap_or_else(|e| panic!("{name}: {e}"));
        let b = read_gltf(&out).unwrap();
        assert_eq!(a.meshes.len(), b.meshes.len(), "{name}");
        for (x, y) in a.meshes.iter().zip(&b.meshes) {
            assert_eq!(x.name, y.name, "{name}");
            let same = x.mesh.positions == y.mesh.positions;
            assert!(
                same,
                "{name} '{}': {} vertices, {} back; first {:?} {:?}",
                x.name,
                x.mesh.positions.len(),
                y.mesh.positions.len(),
                x.mesh.positions.first(),
                y.mesh.positions.first()
            );
            assert_eq!(x.mesh.indices, y.mesh.indices, "{name} '{}'", x.name);
            assert_eq!(x.mesh.uvs, y.mesh.uvs, "{name} '{}'", x.name);
            assert_eq!(x.primitives, y.primitives, "{name} '{}'", x.name);
            assert_eq!(x.skin, y.skin, "{name} '{}'", x.name);
            assert_eq!(x.morph_targets.len(), y.morph_targets.len(), "{name}");
            assert_eq!(
                x.parent_joint.map(|p| (p.skin, p.joint)),
                y.parent_joint.map(|p| (p.skin, p.joint)),
                "{name} '{}'",
                x.name
            );
            if let (Some(p), Some(q)) = (x.parent_joint, y.parent_joint) {
                assert!(p.local.abs_diff_eq(q.local, 1e-5), "{name} '{}'", x.name);
            }
        }
        assert_eq!(a.skins.len(), b.skins.len(), "{name}");
        for (s, t) in a.skins.iter().zip(&b.skins) {
            assert_eq!(s.skeleton.names(), t.skeleton.names(), "{name}");
            let names = |s: &osteon::io::gltf::Skin| -> Vec<(String, usize)> {
                s.animations
                    .iter()
                    .map(|a| (a.name.clone(), a.clip.num_frames()))
                    .collect()
            };
            assert_eq!(names(s), names(t), "{name}");
            for (p, q) in s.animations.iter().zip(&t.animations) {
                assert_eq!(p.clip.frame_time(), q.clip.frame_time(), "{name}");
            }
        }
        // Morph weight animations: the same tracks on the same meshes.
        assert_eq!(a.morph_animations, b.morph_animations, "{name}");
        for (x, y) in a.meshes.iter().zip(&b.meshes) {
            assert_eq!(x.morph_weights, y.morph_weights, "{name}");
            assert_eq!(x.extras, y.extras, "{name}");
        }
        assert_eq!(a.materials.materials, b.materials.materials, "{name}");
        assert_eq!(a.materials.textures, b.materials.textures, "{name}");
        assert_eq!(a.materials.images.len(), b.materials.images.len(), "{name}");
        for (i, j) in a.materials.images.iter().zip(&b.materials.images) {
            assert_eq!(i.bytes, j.bytes, "{name}");
            assert_eq!(i.mime, j.mime, "{name}");
        }
        // Posed the same at the start, the middle and the end of every clip.
        let clips = a.skins.first().map_or(0, |s| s.animations.len());
        let diag = size(&a).max(1e-6);
        for c in 0..clips.max(1) {
            let d = a
                .skins
                .first()
                .and_then(|s| s.animations.get(c))
                .map_or(0.0, |x| x.clip.duration());
            for t in [0.0, d / 2.0, d] {
                for (p, q) in skinned_at(&a, c, t).iter().zip(skinned_at(&b, c, t)) {
                    for (u, v) in p.iter().zip(&q) {
                        assert!(
                            u.distance(*v) < 1e-4 * diag,
                            "{name} clip {c} at {t}: {u} {v}"
                        );
                    }
                }
            }
        }
        written.push(out);
    }
    if let Some(rows) = common::check_with_other_tools(&written) {
        for (row, path) in rows.iter().zip(real_gltf_files()) {
            assert_eq!(row["errors"], 0, "{row}");
            let a = read_gltf(&path).unwrap();
            let textured = a.meshes.iter().any(|m| {
                m.primitives.iter().any(|p| {
                    p.material
                        .is_some_and(|k| a.materials.base_color_image(k).is_some())
                })
            });
            if textured {
                assert!(
                    row["three"]["texturedMeshes"].as_u64().unwrap() > 0,
                    "{row}"
                );
            }
        }
    }
}

#[test]
fn a_file_in_other_units_skins_to_the_original_times_the_scale() {
    for path in real_gltf_files() {
        let a = read_gltf(&path).unwrap();
        let b = a.scaled(0.01);
        let diag = size(&a).max(1e-6);
        let d = a
            .skins
            .first()
            .and_then(|s| s.animations.first())
            .map_or(0.0, |x| x.clip.duration());
        for (p, q) in skinned_at(&a, 0, d / 3.0)
            .iter()
            .zip(skinned_at(&b, 0, d / 3.0))
        {
            for (u, v) in p.iter().zip(&q) {
                assert!(
                    (*u * 0.01).distance(*v) < 1e-5 * diag,
                    "{}: {u} {v}",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn morph_weight_tracks_sample_and_edit_as_their_curves_say() {
    use osteon::io::gltf::{Interpolation, MorphAnimation, WeightsTrack};
    // Two targets, keys at 0, 1, 3 s: linear between them, clamped outside.
    let t = WeightsTrack {
        mesh: 0,
        interpolation: Interpolation::Linear,
        times: vec![0.0, 1.0, 3.0],
        values: vec![0.0, 1.0, 1.0, 0.0, 0.5, 0.5],
        targets: 2,
    };
    let mut w = [0.0; 2];
    for (time, want) in [
        (-1.0, [0.0, 1.0]),
        (0.5, [0.5, 0.5]),
        (2.0, [0.75, 0.25]),
        (9.0, [0.5, 0.5]),
    ] {
        t.sample(time, &mut w);
        assert!(
            (w[0] - want[0]).abs() < 1e-6 && (w[1] - want[1]).abs() < 1e-6,
            "{time}: {w:?}"
        );
    }
    let mut step = t.clone();
    step.interpolation = Interpolation::Step;
    step.sample(2.9, &mut w);
    assert_eq!(w, [1.0, 0.0]);
    // Trimmed to 0.5..2 s: starts at 0 with the weights of 0.5 s, keeps the key at 1 s.
    let m = MorphAnimation {
        name: "a".into(),
        tracks: vec![t.clone()],
    };
    let e = m.edited(0.5, 2.0, None);
    assert_eq!(e.tracks[0].times, vec![0.0, 0.5, 1.5]);
    assert_eq!(e.tracks[0].values, vec![0.5, 0.5, 1.0, 0.0, 0.75, 0.25]);
    // At 2 fps over the whole track: 0, 0.5, ... 3 s.
    let r = m.edited(0.0, f64::INFINITY, Some(2.0));
    assert_eq!(r.tracks[0].times.len(), 7);
    assert!(
        (r.tracks[0].values[2 * 5] - 0.625).abs() < 1e-6,
        "{:?}",
        r.tracks[0].values
    );
}
