//! glTF time and hierarchy as the specification reads them: a clip's time is the
//! file's time (frame 0 is glTF time 0, whatever the first key), and nodes above and
//! between the joints move the character when they are animated. The reference is a
//! plain reading of the specification in f64, written here: node transforms from the
//! curves, global transforms down the node tree, joint matrices `global_j * IBM_j`.
#![allow(clippy::needless_range_loop)]

mod common;

use base64::Engine;
use osteon::glam::{DMat4, DQuat, DVec3, Vec3};
use osteon::io::gltf::parse_gltf;
use osteon::skin::Method;
use osteon::{Pose, Wrap};
use serde_json::json;

const NODES: usize = 5;
// Node tree: 0 Armature (not a joint) > 1 hip (joint) > 4 helper (not a joint) >
// 2 knee (joint); 3 the mesh node, under the Armature.
const PARENT: [Option<usize>; NODES] = [None, Some(0), Some(4), Some(0), Some(1)];
const REST_T: [[f64; 3]; NODES] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, -0.5, 0.1],
    [0.0, 0.0, 0.0],
    [0.0, -0.2, 0.0],
];

/// A piecewise linear curve: (key times, values); rotations are angles about `axis`.
struct Curve {
    node: usize,
    rotation_axis: Option<DVec3>,
    times: Vec<f32>,
    values: Vec<[f64; 3]>,
}

fn curves() -> Vec<Curve> {
    let t24 = |k: f32| k / 24.0;
    vec![
        // The Armature moves from 1/24 s (the first key of many exports) ...
        Curve {
            node: 0,
            rotation_axis: None,
            times: vec![t24(1.0), 0.5, 1.0],
            values: vec![[0.0, 0.0, 1.0], [0.4, 0.1, 1.0], [1.0, 0.0, 0.5]],
        },
        // ... and turns about Y by 90 degrees.
        Curve {
            node: 0,
            rotation_axis: Some(DVec3::Y),
            times: vec![t24(1.0), 1.0],
            values: vec![[0.0; 3], [90f64.to_radians(), 0.0, 0.0]],
        },
        // The helper between the joints bends about Z.
        Curve {
            node: 4,
            rotation_axis: Some(DVec3::Z),
            times: vec![0.25, 0.75],
            values: vec![[0.0; 3], [45f64.to_radians(), 0.0, 0.0]],
        },
        // The hip turns about X from 0.5 s.
        Curve {
            node: 1,
            rotation_axis: Some(DVec3::X),
            times: vec![0.5, 1.0],
            values: vec![[0.0; 3], [30f64.to_radians(), 0.0, 0.0]],
        },
    ]
}

/// The curve at `t`: the first value before the first key, the last after the last.
fn eval(c: &Curve, t: f64) -> [f64; 3] {
    let times: Vec<f64> = c.times.iter().map(|&x| x as f64).collect();
    let n = times.len();
    if t <= times[0] {
        return c.values[0];
    }
    if t >= times[n - 1] {
        return c.values[n - 1];
    }
    let k = (0..n - 1).find(|&k| t < times[k + 1]).unwrap();
    let s = (t - times[k]) / (times[k + 1] - times[k]);
    let (a, b) = (c.values[k], c.values[k + 1]);
    [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i]))
}

/// Global matrices of every node at time `t` (`None`: the rest pose).
fn globals(t: Option<f64>) -> Vec<DMat4> {
    let mut tr: Vec<DVec3> = REST_T.iter().map(|&v| DVec3::from(v)).collect();
    let mut rot = [DQuat::IDENTITY; NODES];
    if let Some(t) = t {
        for c in curves() {
            let v = eval(&c, t);
            match c.rotation_axis {
                // Slerp between rotations about one axis is the angle interpolated.
                Some(axis) => rot[c.node] = DQuat::from_axis_angle(axis, v[0]),
                None => tr[c.node] = DVec3::from(v),
            }
        }
    }
    let mut g = vec![DMat4::IDENTITY; NODES];
    for n in [0, 1, 3, 4, 2] {
        let local = DMat4::from_rotation_translation(rot[n], tr[n]);
        g[n] = PARENT[n].map_or(local, |p| g[p] * local);
    }
    g
}

const VERTICES: [[f32; 3]; 3] = [[0.1, 0.9, 1.0], [0.0, 0.4, 1.1], [-0.1, 0.6, 1.0]];
const WEIGHTS: [[f32; 2]; 3] = [[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]];
const JOINTS: [usize; 2] = [1, 2];

fn document() -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |bin: &mut Vec<u8>, bytes: Vec<u8>, acc: serde_json::Value| {
        views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
        bin.extend(bytes);
        let mut acc = acc;
        acc["bufferView"] = json!(views.len() - 1);
        accessors.push(acc);
        accessors.len() - 1
    };
    let f32s =
        |v: &mut dyn Iterator<Item = f32>| v.flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let pos = push(
        &mut bin,
        f32s(&mut VERTICES.iter().flatten().copied()),
        json!({ "componentType": 5126, "count": 3, "type": "VEC3", "min": [-0.1, 0.4, 1.0], "max": [0.1, 0.9, 1.1] }),
    );
    let joints = push(
        &mut bin,
        [[0u16, 1, 0, 0]; 3]
            .iter()
            .flatten()
            .flat_map(|j| j.to_le_bytes())
            .collect(),
        json!({ "componentType": 5123, "count": 3, "type": "VEC4" }),
    );
    let weights = push(
        &mut bin,
        f32s(&mut WEIGHTS.iter().flat_map(|w| [w[0], w[1], 0.0, 0.0])),
        json!({ "componentType": 5126, "count": 3, "type": "VEC4" }),
    );
    let rest = globals(None);
    let ibm: Vec<f32> = JOINTS
        .iter()
        .flat_map(|&n| rest[n].inverse().to_cols_array().map(|x| x as f32))
        .collect();
    let ibm = push(
        &mut bin,
        f32s(&mut ibm.into_iter()),
        json!({ "componentType": 5126, "count": 2, "type": "MAT4" }),
    );
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for c in curves() {
        let input = push(
            &mut bin,
            f32s(&mut c.times.iter().copied()),
            json!({ "componentType": 5126, "count": c.times.len(), "type": "SCALAR", "min": [c.times[0]], "max": [c.times[c.times.len() - 1]] }),
        );
        let (values, ty, path): (Vec<f32>, &str, &str) = match c.rotation_axis {
            Some(axis) => (
                c.values
                    .iter()
                    .flat_map(|v| {
                        DQuat::from_axis_angle(axis, v[0])
                            .to_array()
                            .map(|x| x as f32)
                    })
                    .collect(),
                "VEC4",
                "rotation",
            ),
            None => (
                c.values.iter().flatten().map(|&x| x as f32).collect(),
                "VEC3",
                "translation",
            ),
        };
        let output = push(
            &mut bin,
            f32s(&mut values.into_iter()),
            json!({ "componentType": 5126, "count": c.times.len(), "type": ty }),
        );
        samplers.push(json!({ "input": input, "output": output }));
        channels.push(
            json!({ "sampler": samplers.len() - 1, "target": { "node": c.node, "path": path } }),
        );
    }
    let node = |n: usize| {
        let name = ["Armature", "hip", "knee", "body", "helper"][n];
        let mut v = json!({ "name": name, "translation": REST_T[n] });
        let kids: Vec<usize> = (0..NODES).filter(|&k| PARENT[k] == Some(n)).collect();
        if !kids.is_empty() {
            v["children"] = json!(kids);
        }
        v
    };
    let mut nodes: Vec<serde_json::Value> = (0..NODES).map(node).collect();
    nodes[3]["mesh"] = json!(0);
    nodes[3]["skin"] = json!(0);
    let doc = json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": nodes,
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": pos, "JOINTS_0": joints, "WEIGHTS_0": weights } }] }],
        "skins": [{ "joints": JOINTS, "inverseBindMatrices": ibm }],
        "animations": [{ "name": "move", "samplers": samplers, "channels": channels }],
        "buffers": [{ "byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin)) }],
        "bufferViews": views,
        "accessors": accessors,
    });
    serde_json::to_vec(&doc).unwrap()
}

/// Skinned positions at `t` by the specification: `sum_j w_j global_j(t) IBM_j v`.
fn reference(t: f64) -> Vec<DVec3> {
    let (rest, now) = (globals(None), globals(Some(t)));
    VERTICES
        .iter()
        .zip(&WEIGHTS)
        .map(|(v, w)| {
            let v = DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            (0..2)
                .map(|k| {
                    let n = JOINTS[k];
                    w[k] as f64 * (now[n] * rest[n].inverse()).transform_point3(v)
                })
                .sum()
        })
        .collect()
}

#[test]
fn animated_nodes_above_and_between_joints_move_the_skin_as_the_spec_says() {
    let g = parse_gltf(&document(), None).unwrap_or_else(|e| panic!("{e}"));
    assert!(g.warnings.is_empty(), "{:?}", g.warnings);
    let (asset, skin) = g.character().expect("a skinned mesh");
    let rig = asset.rig(skin).expect("weights");
    let clip = &skin.animations[0].clip;
    // Keys at 1/24 s steps and quarters: frames every 1/24 s from 0 to the last key.
    assert!(
        (clip.frame_time() - 1.0 / 24.0).abs() < 1e-12,
        "{}",
        clip.frame_time()
    );
    assert_eq!(clip.num_frames(), 25);
    assert!((clip.duration() - 1.0).abs() < 1e-9);
    let mut pose = Pose::identity(skin.skeleton.len());
    let mut worst: f64 = 0.0;
    for frame in 0..clip.num_frames() {
        let t = frame as f64 / 24.0;
        clip.sample(t, Wrap::Clamp, &mut pose).unwrap();
        let got = rig.deform(pose.as_ref(), Method::Lbs).unwrap();
        for (p, r) in got.positions.iter().zip(reference(t)) {
            worst = worst.max((p.as_dvec3() - r).length());
        }
    }
    assert!(
        worst < 2e-6,
        "largest distance to the specification: {worst}"
    );
}

#[test]
fn frame_zero_is_gltf_time_zero_holding_the_first_keys() {
    let g = parse_gltf(&document(), None).unwrap();
    let (asset, skin) = g.character().unwrap();
    let clip = &skin.animations[0].clip;
    let got = asset
        .rig(skin)
        .unwrap()
        .deform(clip.frame(0), Method::Lbs)
        .unwrap();
    // At time 0 every curve holds its first value: here the rest pose, since the
    // first keys are the rest values.
    let want = reference(0.0);
    for (p, r) in got.positions.iter().zip(&want) {
        assert!((p.as_dvec3() - *r).length() < 1e-6);
    }
    // The frame at 1/24 s is the first key itself, and 12/24 the Armature's second.
    let mut pose = Pose::identity(skin.skeleton.len());
    clip.sample(0.5, Wrap::Clamp, &mut pose).unwrap();
    let p = asset
        .rig(skin)
        .unwrap()
        .deform(pose.as_ref(), Method::Lbs)
        .unwrap();
    for (p, r) in p.positions.iter().zip(reference(0.5)) {
        assert!((p.as_dvec3() - r).length() < 2e-6);
    }
    assert!(
        reference(0.5)[0].distance(want[0]) > 0.1,
        "the test moves the mesh"
    );
}

/// The walker's clip written to glTF and read back: a different frame time (1/30 s
/// written as f32 key times) and, with the extras stripped, as a foreign file.
fn round_trip(clip: &osteon::Clip, strip_extras: bool) -> osteon::Clip {
    let dir = common::scratch(&format!("gltf-time-{strip_extras}-{}", clip.num_frames()));
    let path = dir.join("c.gltf");
    osteon::io::gltf::write_gltf(
        &path,
        &osteon::io::gltf::GltfOutput::skeleton(clip.skeleton(), &[("c", clip)]),
    )
    .unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    if strip_extras {
        doc["animations"][0]
            .as_object_mut()
            .unwrap()
            .remove("extras");
    }
    let g = parse_gltf(&serde_json::to_vec(&doc).unwrap(), None).unwrap();
    g.skins[0].animations[0].clip.clone()
}

#[test]
fn bvh_to_gltf_to_bvh_keeps_the_frame_grid_of_a_long_real_capture() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let bvh = osteon::io::bvh::read_bvh(dir.join("bvh/cmu_01_03.bvh")).unwrap();
    let clip = &bvh.clip;
    assert_eq!(clip.frame_time(), 0.0083333, "the file's own Frame Time");
    for strip in [false, true] {
        let back = round_trip(clip, strip);
        assert_eq!(
            back.num_frames(),
            clip.num_frames(),
            "extras stripped: {strip}"
        );
        // The frame time written in the extras comes back as it is; without them the
        // keys alone give the same grid, spelled with the fewest digits that fit.
        assert_eq!(back.frame_time(), 0.0083333, "extras stripped: {strip}");
        let last = clip.num_frames() - 1;
        let (a, b) = (clip.frame(last), back.frame(last));
        for j in 0..clip.num_joints() {
            assert!((a.translations[j] - b.translations[j]).length() < 1e-3);
            assert!(a.rotations[j].dot(b.rotations[j]).abs() > 1.0 - 1e-6);
        }
    }
}

#[test]
fn foreign_frame_rates_come_back_as_whole_frames_per_second() {
    for fps in [24.0, 25.0, 30.0, 60.0] {
        let clip = osteon::builtin::walker().resample(fps).unwrap();
        let back = round_trip(&clip, true);
        assert_eq!(back.num_frames(), clip.num_frames(), "{fps} fps");
        assert_eq!(back.frame_time(), 1.0 / fps, "{fps} fps");
    }
}

#[test]
fn resampling_keeps_the_last_key() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/Fox.glb")).unwrap();
    let skin = &g.skins[0];
    for a in &skin.animations {
        let clip = &a.clip;
        let last = clip.frame(clip.num_frames() - 1);
        for fps in [30.0, 60.0, 7.0] {
            let r = clip.resample(fps).unwrap();
            assert_eq!(r.frame_time(), 1.0 / fps);
            assert!(
                r.duration() >= clip.duration() - 1e-9,
                "{} at {fps}",
                a.name
            );
            assert!(r.duration() < clip.duration() + 1.0 / fps);
            let end = r.frame(r.num_frames() - 1);
            for j in 0..clip.num_joints() {
                assert!(end.rotations[j].dot(last.rotations[j]).abs() > 1.0 - 1e-6);
                assert!((end.translations[j] - last.translations[j]).length() < 1e-4);
            }
            let f = clip.resample_fitted(fps).unwrap();
            assert!((f.duration() - clip.duration()).abs() < 1e-9, "{}", a.name);
            assert!(f.fps() >= fps - 1e-9);
            let end = f.frame(f.num_frames() - 1);
            assert!((end.translations[0] - last.translations[0]).length() < 1e-4);
        }
    }
    // Fox's Walk: 0.708 s in the file stays 0.708 s.
    let walk = &skin.animation("Walk").unwrap().clip;
    assert!((walk.duration() - 17.0 / 24.0).abs() < 1e-6);
    let _ = Vec3::ZERO;
}
