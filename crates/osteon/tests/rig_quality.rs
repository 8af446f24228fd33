//! Automatic weights against the artists' on `RiggedFigure.glb` and `Fox.glb`: the
//! weights are recomputed from the mesh and the skeleton alone (bind pose from the
//! inverse bind matrices), then compared (a) weight by weight and (b) by the skinned
//! positions over every frame of the files' clips.

mod common;

use glam::{Mat4, Vec3};
use osteon::io::gltf::read_gltf;
use osteon::rig::{bind_positions, distance_weights_at, heat_weights_at, HeatOptions};
use osteon::skin::{lbs, palette, NormalMode, SkinWeights};

/// Mean over vertices of the L1 distance between two weight vectors (0 to 2).
fn weight_difference(a: &SkinWeights, b: &SkinWeights, joints: usize) -> f64 {
    let dense = |w: &SkinWeights, v: usize| {
        let mut d = vec![0.0f64; joints];
        for (j, x) in w.vertex(v) {
            d[j] += x as f64;
        }
        d
    };
    (0..a.num_vertices())
        .map(|v| {
            dense(a, v)
                .iter()
                .zip(dense(b, v))
                .map(|(x, y)| (x - y).abs())
                .sum::<f64>()
        })
        .sum::<f64>()
        / a.num_vertices() as f64
}

/// Mean and maximum distance, relative to the diagonal, between the mesh skinned with
/// `a` and with `b` over every frame of every clip.
fn skinned_difference(g: &osteon::io::gltf::Gltf, a: &SkinWeights, b: &SkinWeights) -> (f64, f64) {
    let (asset, skin) = g.character().unwrap();
    let diag = asset.mesh.diagonal() as f64;
    let v = asset.mesh.num_vertices();
    let (mut pa, mut pb) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
    let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
    let mut pal = vec![Mat4::IDENTITY; skin.skeleton.len()];
    let (mut sum, mut count, mut max) = (0.0f64, 0usize, 0.0f64);
    for anim in &skin.animations {
        for f in 0..anim.clip.num_frames() {
            osteon::forward_kinematics(&skin.skeleton, anim.clip.frame(f), &mut model).unwrap();
            palette(&skin.root_transform, &model, &skin.inverse_bind, &mut pal).unwrap();
            lbs(
                &pal,
                a,
                &asset.mesh.positions,
                &[],
                &mut pa,
                &mut [],
                NormalMode::Rigid,
            )
            .unwrap();
            lbs(
                &pal,
                b,
                &asset.mesh.positions,
                &[],
                &mut pb,
                &mut [],
                NormalMode::Rigid,
            )
            .unwrap();
            for (x, y) in pa.iter().zip(&pb) {
                let d = (*x - *y).length() as f64 / diag;
                sum += d;
                max = max.max(d);
                count += 1;
            }
        }
    }
    (sum / count as f64, max)
}

#[test]
fn heat_and_distance_weights_against_the_artists() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    for name in ["RiggedFigure.glb", "Fox.glb"] {
        let g = read_gltf(dir.join("mesh").join(name)).unwrap();
        let (asset, skin) = g.character().unwrap();
        let artist = asset.weights.as_ref().unwrap();
        let joints = skin.skeleton.len();
        // The mesh lives in the space the inverse bind matrices map from; the root
        // transform is applied after them, so the bind positions are in mesh space.
        let bind = bind_positions(&skin.inverse_bind);
        let dist = distance_weights_at(&asset.mesh, &skin.skeleton, &bind, 4.0, 4).unwrap();
        let (heat, report) =
            heat_weights_at(&asset.mesh, &skin.skeleton, &bind, &HeatOptions::default()).unwrap();
        heat.validate(joints).unwrap();
        dist.validate(joints).unwrap();
        let (wd, wh) = (
            weight_difference(artist, &dist, joints),
            weight_difference(artist, &heat, joints),
        );
        let (sd, sh) = (
            skinned_difference(&g, artist, &dist),
            skinned_difference(&g, artist, &heat),
        );
        eprintln!(
            "{name}: weights |artist - distance| {wd:.3}, |artist - heat| {wh:.3}; skinned distance to artist: distance mean {:.5} max {:.4}, heat mean {:.5} max {:.4} (of the diagonal); {report:?}",
            sd.0, sd.1, sh.0, sh.1
        );
        assert!(wd < 2.0 && wh < 2.0);
        // The bar: heat beats distance on the skinned mesh, mean and worst vertex.
        assert!(
            sh.0 < sd.0 && sh.1 < sd.1,
            "{name}: heat {sh:?} against distance {sd:?}"
        );
    }
}
