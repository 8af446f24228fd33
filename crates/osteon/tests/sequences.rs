//! Mesh sequences and the way back to a rig: sequences baked from the real characters
//! (the known answer: a skin moved them) fitted by smooth skinning decomposition with
//! as many bones as the skin has joints, the fitted rig written as glTF, read back and
//! skinned again by the reader and the LBS kernel, compared with the sequence; the
//! sequence formats read back what was written.

mod common;

use osteon::deform::scene::Scene;
use osteon::deform::sequence::{read_sequence, write_sequence, MeshSequence};
use osteon::deform::{fit_rig, DeformError, FitOptions};
use osteon::glam::Vec3;
use osteon::io::gltf::read_gltf;
use osteon::skin::Method;

fn rms(a: &[Vec3], b: &[Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).as_dvec3().length_squared())
        .sum::<f64>()
        / a.len() as f64)
        .sqrt()
}

#[test]
fn rigs_fitted_to_baked_real_characters_come_within_half_a_percent_of_the_diagonal() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let out = common::scratch("fit-rig");
    let mut written = Vec::new();
    // (file, animation, frames a second)
    for (file, anim, fps) in [
        ("Fox.glb", "Survey", 24.0),
        ("Fox.glb", "Run", 24.0),
        ("RiggedFigure.glb", "animation0", 30.0),
        ("RobotExpressive.glb", "Dance", 15.0),
        ("SimpleSkin.gltf", "animation0", 2.0),
    ] {
        let g = read_gltf(data.join("mesh").join(file)).unwrap();
        let scene = Scene::new(&g).unwrap();
        let rest = scene.mesh_at(None, 0.0, Method::Lbs).unwrap();
        let (_, seq) = scene.bake(anim, fps, Method::Lbs).unwrap();
        let bones = g
            .skins
            .iter()
            .find(|s| s.animations.iter().any(|a| a.name == anim))
            .unwrap()
            .skeleton
            .len();
        let fit = fit_rig(&rest.positions, &seq.positions, &FitOptions::new(bones)).unwrap();
        let diag = rest.diagonal() as f64;
        let frames = seq.samples();
        // The rig's own frames against the sequence, computed here from its weights and
        // transforms.
        let mut all = Vec::new();
        for t in 0..frames {
            all.extend(fit.frame(t));
        }
        let e = rms(&all, &seq.positions);
        eprintln!(
            "{file} '{anim}': {} vertices, {frames} frames, {bones} bones: rms {:.5} % of the diagonal ({} rounds)",
            rest.num_vertices(),
            100.0 * e / diag,
            fit.rms_history.len() - 1
        );
        assert!((e - fit.rms()).abs() <= 1e-6 * diag, "{e} vs {}", fit.rms());
        assert!(e <= 0.005 * diag, "{file} '{anim}': {e} of {diag}");
        // Weights as a skin needs them: at most 4, non-negative, summing to 1.
        for v in 0..rest.num_vertices() {
            let w: Vec<(usize, f32)> = fit.weights.vertex(v).filter(|x| x.1 > 0.0).collect();
            assert!(!w.is_empty() && w.len() <= 4);
            assert!((w.iter().map(|x| x.1).sum::<f32>() - 1.0).abs() < 1e-5);
        }
        // The error never grows from one round to the next by more than rounding.
        for w in fit.rms_history.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-6) + 1e-12 * diag,
                "{:?}",
                fit.rms_history
            );
        }
        // Written as glTF, read back, skinned by the reader's skin: the same frames.
        let (skeleton, clip, ibm) = fit.skeleton_clip(fps).unwrap();
        let path = out.join(format!("{file}-{anim}.glb"));
        let clips = [("fit", &clip)];
        let mut mesh = rest.clone();
        mesh.compute_normals();
        osteon::io::gltf::write_gltf(
            &path,
            &osteon::io::gltf::GltfOutput {
                mesh: Some((&mesh, &fit.weights)),
                inverse_bind: Some(&ibm),
                ..osteon::io::gltf::GltfOutput::skeleton(&skeleton, &clips)
            },
        )
        .unwrap();
        written.push(path.clone());
        let back = read_gltf(&path).unwrap();
        let (_, replay) = Scene::new(&back)
            .unwrap()
            .bake("fit", fps, Method::Lbs)
            .unwrap();
        assert_eq!(replay.samples(), frames);
        let r = rms(&replay.positions, &all);
        // f32 in the file (transforms, key times): some millionths of the diagonal.
        assert!(
            r <= 5e-5 * diag,
            "{file}: the glTF replays the rig within {r}"
        );
    }
    // The Khronos validator finds nothing wrong (joints of several roots share a
    // common root node) and three.js loads a skinned mesh with its clip.
    if let Some(rows) = common::check_with_other_tools(&written) {
        for r in rows {
            assert_eq!(r["errors"], 0, "{r}");
            assert_eq!(r["three"]["skinnedMeshes"], 1, "{r}");
            assert_eq!(r["three"]["animations"], 1, "{r}");
        }
    }
}

#[test]
fn fewer_bones_fit_worse_but_never_fail() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let g = read_gltf(data.join("mesh/Fox.glb")).unwrap();
    let scene = Scene::new(&g).unwrap();
    let rest = scene.mesh_at(None, 0.0, Method::Lbs).unwrap();
    let (_, seq) = scene.bake("Walk", 24.0, Method::Lbs).unwrap();
    let mut last = 0.0;
    for bones in [24, 8, 2, 1] {
        let fit = fit_rig(&rest.positions, &seq.positions, &FitOptions::new(bones)).unwrap();
        assert!(
            fit.rms() >= last * 0.99,
            "{bones} bones: {} after {last}",
            fit.rms()
        );
        last = fit.rms();
    }
    assert!(last > 0.0, "the Fox's walk is not one rigid motion");
}

#[test]
fn a_rig_refuses_what_it_cannot_fit() {
    let rest = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
    let frames = [rest.clone(), rest.clone()].concat();
    let fit = |r: &[Vec3], f: &[Vec3], b: usize, k: usize| {
        fit_rig(
            r,
            f,
            &FitOptions {
                influences: k,
                ..FitOptions::new(b)
            },
        )
        .map(|_| ())
    };
    assert!(matches!(
        fit(&rest, &frames, 4, 4),
        Err(DeformError::Fit(_))
    ));
    assert!(matches!(
        fit(&rest, &frames, 0, 4),
        Err(DeformError::Fit(_))
    ));
    assert!(matches!(
        fit(&rest, &frames, 2, 9),
        Err(DeformError::Fit(_))
    ));
    assert!(matches!(
        fit(&rest, &frames[..5], 1, 4),
        Err(DeformError::Length { .. })
    ));
    assert!(matches!(
        fit(&[], &frames, 1, 4),
        Err(DeformError::NoPoints)
    ));
    let mut bad = frames.clone();
    bad[4].y = f32::NAN;
    let e = fit(&rest, &bad, 1, 4).unwrap_err().to_string();
    assert!(e.contains("point 1 of frame 1"), "{e}");
    // Points that never move: one bone at rest, no error.
    let f = fit_rig(&rest, &frames, &FitOptions::new(2)).unwrap();
    assert!(f.rms() < 1e-9);
}

#[test]
fn sequences_read_back_what_was_written_in_every_format() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let out = common::scratch("sequences");
    let g = read_gltf(data.join("mesh/Fox.glb")).unwrap();
    let scene = Scene::new(&g).unwrap();
    let fps = 24.0;
    let (first, frames) = scene.bake("Walk", fps, Method::Lbs).unwrap();
    let n = frames.samples();
    assert_eq!(n, 18); // 0.7083 s at 24 fps, both ends
    for name in ["walk.pc2", "walk.glb", "walk.gltf", "walk_obj"] {
        let path = out.join(name);
        write_sequence(&path, fps, n, |k| {
            scene.mesh_at(
                Some("Walk"),
                (k as f64 / fps).min(scene.duration("Walk")),
                Method::Lbs,
            )
        })
        .unwrap();
        let back: MeshSequence = read_sequence(&path, None, None).unwrap();
        assert_eq!(back.frames.samples(), n, "{name}");
        assert_eq!(back.frames.points, first.num_vertices());
        let e = rms(&back.frames.positions, &frames.positions);
        assert!(e < 1e-5 * first.diagonal() as f64, "{name}: {e}");
        if name != "walk.pc2" {
            assert_eq!(back.mesh.as_ref().unwrap().indices, first.indices, "{name}");
        }
        if name.starts_with("walk.gl") {
            assert!(
                (back.fps.unwrap() - fps).abs() < 1e-3,
                "{name}: {:?}",
                back.fps
            );
            // Between two keys, LINEAR weights blend the neighbouring frames.
            let g2 = read_gltf(&path).unwrap();
            let s2 = Scene::new(&g2).unwrap();
            let half = s2
                .mesh_at(Some("sequence"), 2.5 / fps, Method::Lbs)
                .unwrap();
            let mid: Vec<Vec3> = frames
                .sample(2)
                .iter()
                .zip(frames.sample(3))
                .map(|(a, b)| (*a + *b) * 0.5)
                .collect();
            assert!(rms(&half.positions, &mid) < 1e-5 * first.diagonal() as f64);
        }
    }
    // The morph-animation files pass the validator; three.js sees one weights track.
    if let Some(rows) =
        common::check_with_other_tools(&[out.join("walk.glb"), out.join("walk.gltf")])
    {
        for r in rows {
            assert_eq!(
                (r["errors"].as_u64(), r["warnings"].as_u64()),
                (Some(0), Some(0)),
                "{r}"
            );
            assert_eq!(r["three"]["animations"], 1, "{r}");
        }
    }
    // OBJ files in the order of the numbers in their names, whatever the padding.
    let dir = out.join("unpadded");
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..n {
        let src = out.join("walk_obj").join(format!("frame_{k:04}.obj"));
        std::fs::copy(src, dir.join(format!("f{k}.obj"))).unwrap();
    }
    let back = read_sequence(&dir, None, None).unwrap();
    assert!(rms(&back.frames.positions, &frames.positions) < 1e-5 * first.diagonal() as f64);
    // What is not a sequence says so, naming the file.
    let e = read_sequence(&out.join("x.txt"), None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.txt") && e.contains("PC2"), "{e}");
    let e = read_sequence(&out.join("empty_dir_that_is_missing"), None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty_dir_that_is_missing"), "{e}");
    // A frame that is not the first one's mesh leaves nothing behind.
    let path = out.join("broken.pc2");
    let e = write_sequence(&path, fps, 3, |k| {
        let mut m = first.clone();
        if k == 2 {
            m.positions.pop();
            m.indices.clear();
        }
        Ok(m)
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("frame 2"), "{e}");
    assert!(!path.exists());
}
