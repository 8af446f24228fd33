//! The rigged meshes of `../shared/data/mesh`: skinned positions from osteon (reader,
//! clip, FK, palette, LBS) against a naive f64 LBS written here from the raw glTF data.

mod common;

use base64::Engine;
use glam::{DMat4, DQuat, DVec3, Mat4, Vec3};
use osteon::io::gltf::read_gltf;
use osteon::skin::{dqs, lbs, palette, DqsPalette, NormalMode};
use serde_json::Value;

/// The raw document: JSON and buffers, read without osteon.
struct Raw {
    doc: Value,
    buffers: Vec<Vec<u8>>,
}

fn load(path: &std::path::Path) -> Raw {
    let b = std::fs::read(path).unwrap();
    let (json, bin) = if &b[..4] == b"glTF" {
        let jl = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
        let json = b[20..20 + jl].to_vec();
        let at = 20 + jl;
        let bl = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        (json, Some(b[at + 8..at + 8 + bl].to_vec()))
    } else {
        (b, None)
    };
    let doc: Value = serde_json::from_slice(&json).unwrap();
    let buffers = doc["buffers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|buf| match buf.get("uri").and_then(Value::as_str) {
            Some(uri) => base64::engine::general_purpose::STANDARD
                .decode(&uri[uri.find(',').unwrap() + 1..])
                .unwrap(),
            None => bin.clone().unwrap(),
        })
        .collect();
    Raw { doc, buffers }
}

impl Raw {
    /// Accessor `i` as f64 rows (float, or unsigned byte/short joints).
    fn rows(&self, i: usize) -> Vec<Vec<f64>> {
        let a = &self.doc["accessors"][i];
        let v = &self.doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let n = match a["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            t => panic!("{t}"),
        };
        let (size, kind) = match a["componentType"].as_u64().unwrap() {
            5126 => (4, 'f'),
            5123 => (2, 'h'),
            5121 => (1, 'b'),
            c => panic!("{c}"),
        };
        let stride = v
            .get("byteStride")
            .and_then(Value::as_u64)
            .map_or(n * size, |s| s as usize);
        let base = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize
            + a.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        let buf = &self.buffers[v["buffer"].as_u64().unwrap() as usize];
        (0..a["count"].as_u64().unwrap() as usize)
            .map(|e| {
                (0..n)
                    .map(|c| {
                        let p = base + e * stride + c * size;
                        match kind {
                            'f' => f32::from_le_bytes(buf[p..p + 4].try_into().unwrap()) as f64,
                            'h' => u16::from_le_bytes(buf[p..p + 2].try_into().unwrap()) as f64,
                            _ => buf[p] as f64,
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Local matrix of node `i` with animated values overriding its TRS.
    fn local(&self, i: usize, anim: &[(usize, &str, Vec<f64>)]) -> DMat4 {
        let n = &self.doc["nodes"][i];
        let arr = |k: &str| {
            n.get(k).map(|v| {
                v.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect::<Vec<_>>()
            })
        };
        if let Some(m) = arr("matrix") {
            return DMat4::from_cols_array(&m.try_into().unwrap());
        }
        let mut t = arr("translation").unwrap_or(vec![0.0; 3]);
        let mut r = arr("rotation").unwrap_or(vec![0.0, 0.0, 0.0, 1.0]);
        let mut s = arr("scale").unwrap_or(vec![1.0; 3]);
        for (node, path, v) in anim {
            if *node == i {
                match *path {
                    "translation" => t = v.clone(),
                    "rotation" => r = v.clone(),
                    _ => s = v.clone(),
                }
            }
        }
        DMat4::from_scale_rotation_translation(
            DVec3::new(s[0], s[1], s[2]),
            DQuat::from_xyzw(r[0], r[1], r[2], r[3]).normalize(),
            DVec3::new(t[0], t[1], t[2]),
        )
    }

    fn world(&self, i: usize, anim: &[(usize, &str, Vec<f64>)]) -> DMat4 {
        let nodes = self.doc["nodes"].as_array().unwrap();
        let parent = (0..nodes.len()).find(|&p| {
            nodes[p].get("children").is_some_and(|c| {
                c.as_array()
                    .unwrap()
                    .iter()
                    .any(|x| x.as_u64() == Some(i as u64))
            })
        });
        let l = self.local(i, anim);
        parent.map_or(l, |p| self.world(p, anim) * l)
    }
}

/// Skinned positions of the first skinned mesh at key `k` of animation `a`, by the
/// textbook formula in f64, weights normalised to sum 1.
fn naive(raw: &Raw, a: usize, k: usize) -> Vec<DVec3> {
    let node = raw.doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n.get("skin").is_some())
        .unwrap();
    let skin = &raw.doc["skins"][node["skin"].as_u64().unwrap() as usize];
    let prim = &raw.doc["meshes"][node["mesh"].as_u64().unwrap() as usize]["primitives"][0];
    let anim = &raw.doc["animations"][a];
    let values: Vec<(usize, &str, Vec<f64>)> = anim["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let s = &anim["samplers"][c["sampler"].as_u64().unwrap() as usize];
            let out = raw.rows(s["output"].as_u64().unwrap() as usize);
            (
                c["target"]["node"].as_u64().unwrap() as usize,
                c["target"]["path"].as_str().unwrap(),
                out[k].clone(),
            )
        })
        .collect();
    let joints: Vec<usize> = skin["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_u64().unwrap() as usize)
        .collect();
    let ibm = raw.rows(skin["inverseBindMatrices"].as_u64().unwrap() as usize);
    let jm: Vec<DMat4> = joints
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            raw.world(n, &values) * DMat4::from_cols_array(&ibm[i].clone().try_into().unwrap())
        })
        .collect();
    let attr = |name: &str| raw.rows(prim["attributes"][name].as_u64().unwrap() as usize);
    let (pos, js, ws) = (attr("POSITION"), attr("JOINTS_0"), attr("WEIGHTS_0"));
    (0..pos.len())
        .map(|v| {
            let p = DVec3::new(pos[v][0], pos[v][1], pos[v][2]);
            let sum: f64 = ws[v].iter().sum();
            (0..4)
                .map(|i| jm[js[v][i] as usize].transform_point3(p) * (ws[v][i] / sum))
                .sum()
        })
        .collect()
}

/// Key times of animation `a` (its channels share one input in these files).
fn key_times(raw: &Raw, a: usize) -> Vec<f64> {
    let anim = &raw.doc["animations"][a];
    let s = &anim["samplers"][0];
    raw.rows(s["input"].as_u64().unwrap() as usize)
        .into_iter()
        .map(|r| r[0])
        .collect()
}

#[test]
fn skinned_positions_match_a_naive_f64_lbs() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    for name in ["SimpleSkin.gltf", "RiggedFigure.glb", "Fox.glb"] {
        let path = dir.join("mesh").join(name);
        let g = read_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
        let raw = load(&path);
        let (asset, skin) = g.character().expect("a skinned mesh");
        let weights = asset.weights.as_ref().expect("skin weights");
        weights.validate(skin.skeleton.len()).unwrap();
        let diag = asset.mesh.diagonal() as f64;
        let n_anim = raw.doc["animations"].as_array().unwrap().len();
        assert_eq!(skin.animations.len(), n_anim, "{name}");
        let v = asset.mesh.num_vertices();
        let mut out = vec![Vec3::ZERO; v];
        let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
        let mut pal = vec![Mat4::IDENTITY; skin.skeleton.len()];
        for a in 0..n_anim {
            let clip = &skin.animations[a].clip;
            let times = key_times(&raw, a);
            let keys = times.len();
            let mut checked = Vec::new();
            for k in [0, keys / 3, keys / 2, keys * 3 / 4, keys - 1] {
                // Every key is a frame of the clip.
                let f = (times[k] - times[0]) / clip.frame_time();
                assert!(
                    (f - f.round()).abs() < 1e-3,
                    "{name} animation {a}: key {k} at {} is not on a frame",
                    times[k]
                );
                osteon::forward_kinematics(
                    &skin.skeleton,
                    clip.frame(f.round() as usize),
                    &mut model,
                )
                .unwrap();
                palette(&skin.root_transform, &model, &skin.inverse_bind, &mut pal).unwrap();
                lbs(
                    &pal,
                    weights,
                    &asset.mesh.positions,
                    &[],
                    &mut out,
                    &mut [],
                    NormalMode::Cofactor,
                )
                .unwrap();
                let want = naive(&raw, a, k);
                let worst = out
                    .iter()
                    .zip(&want)
                    .map(|(p, w)| (p.as_dvec3() - *w).length())
                    .fold(0.0, f64::max);
                assert!(
                    worst <= 1e-5 * diag,
                    "{name} animation {a} key {k}: off by {worst} (diagonal {diag})"
                );
                checked.push(worst / diag);
            }
            eprintln!(
                "{name} animation {} ({}): worst relative error {:?}",
                a, skin.animations[a].name, checked
            );
        }
    }
}

#[test]
fn bind_pose_gives_back_the_bind_mesh_with_lbs_and_dqs() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    for name in ["SimpleSkin.gltf", "RiggedFigure.glb", "Fox.glb"] {
        let g = read_gltf(dir.join("mesh").join(name)).unwrap();
        let (asset, skin) = g.character().unwrap();
        let w = asset.weights.as_ref().unwrap();
        // The bind pose: each joint's model matrix is the inverse of its inverse bind
        // matrix (relative to the root transform), so every palette entry is identity.
        let model: Vec<Mat4> = skin
            .inverse_bind
            .iter()
            .map(|b| skin.root_transform.inverse() * b.inverse())
            .collect();
        let mut pal = vec![Mat4::IDENTITY; model.len()];
        palette(&skin.root_transform, &model, &skin.inverse_bind, &mut pal).unwrap();
        let v = asset.mesh.num_vertices();
        let (mut p, mut n) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        let tol = 1e-5 * asset.mesh.diagonal();
        lbs(
            &pal,
            w,
            &asset.mesh.positions,
            &asset.mesh.normals,
            &mut p,
            &mut n,
            NormalMode::Cofactor,
        )
        .unwrap();
        for (a, b) in p.iter().zip(&asset.mesh.positions) {
            assert!(a.abs_diff_eq(*b, tol), "{name} lbs: {a} vs {b}");
        }
        dqs(
            &DqsPalette::new(&pal),
            w,
            &asset.mesh.positions,
            &asset.mesh.normals,
            &mut p,
            &mut n,
        )
        .unwrap();
        for ((a, b), (na, nb)) in p
            .iter()
            .zip(&asset.mesh.positions)
            .zip(n.iter().zip(&asset.mesh.normals))
        {
            assert!(a.abs_diff_eq(*b, tol), "{name} dqs: {a} vs {b}");
            assert!(na.abs_diff_eq(*nb, 1e-4), "{name} dqs normal: {na} vs {nb}");
        }
    }
}

#[test]
fn fox_has_its_three_clips_and_computed_normals() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = read_gltf(dir.join("mesh/Fox.glb")).unwrap();
    let (asset, skin) = g.character().unwrap();
    assert_eq!(asset.mesh.num_vertices(), 1728);
    assert_eq!(skin.skeleton.len(), 24);
    let names: Vec<&str> = skin.animations.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
    assert!((skin.animation("Walk").unwrap().clip.duration() - 0.7083333).abs() < 1e-4);
    assert!(skin.animation("2").is_some());
    assert_eq!(
        asset.mesh.normals.len(),
        1728,
        "Fox has no normals: computed"
    );
    assert!(asset
        .mesh
        .normals
        .iter()
        .all(|n| (n.length() - 1.0).abs() < 1e-4));
    assert_eq!(asset.mesh.uvs.len(), 1728);
    assert!(g.skin("0").is_some() && g.mesh("fox").is_none() || g.mesh("0").is_some());
}
