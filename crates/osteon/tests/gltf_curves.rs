//! glTF animation curves (STEP, LINEAR, CUBICSPLINE) sampled into clips, against the
//! formulas of the specification evaluated here, on a document built by the test.
#![allow(clippy::needless_range_loop)]

use base64::Engine;
use osteon::io::gltf::parse_gltf;
use serde_json::json;

/// A one-joint skin whose translation follows `values` at `times` with `interp`.
fn document(interp: &str, times: &[f32], values: &[[f32; 3]]) -> Vec<u8> {
    let mut bin: Vec<u8> = times.iter().flat_map(|t| t.to_le_bytes()).collect();
    let out_offset = bin.len();
    bin.extend(values.iter().flatten().flat_map(|v| v.to_le_bytes()));
    let doc = json!({
        "asset": { "version": "2.0" },
        "nodes": [{ "name": "j" }],
        "skins": [{ "joints": [0] }],
        "buffers": [{ "byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin)) }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": out_offset },
            { "buffer": 0, "byteOffset": out_offset, "byteLength": bin.len() - out_offset }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": times.len(), "type": "SCALAR", "min": [times[0]], "max": [times[times.len() - 1]] },
            { "bufferView": 1, "componentType": 5126, "count": values.len(), "type": "VEC3" }
        ],
        "animations": [{ "name": "a", "samplers": [{ "input": 0, "output": 1, "interpolation": interp }], "channels": [{ "sampler": 0, "target": { "node": 0, "path": "translation" } }] }]
    });
    serde_json::to_vec(&doc).unwrap()
}

/// Translation of the joint at every frame, with the frame times.
fn frames(bytes: &[u8]) -> Vec<(f64, [f32; 3])> {
    let g = parse_gltf(bytes, None).unwrap_or_else(|e| panic!("{e}"));
    let clip = &g.skins[0].animations[0].clip;
    (0..clip.num_frames())
        .map(|f| {
            (
                f as f64 * clip.frame_time(),
                clip.frame(f).translations[0].to_array(),
            )
        })
        .collect()
}

// Keys at 0, 0.25 and 1 s: frames every 0.25 s, two of them between the last keys.
const TIMES: [f32; 3] = [0.0, 0.25, 1.0];

#[test]
fn step_holds_each_key_until_the_next() {
    let v = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [5.0, 5.0, 5.0]];
    let f = frames(&document("STEP", &TIMES, &v));
    assert_eq!(f.len(), 5);
    assert_eq!(f[2].1, v[1], "t = 0.5 holds the key at 0.25");
    assert_eq!(f[3].1, v[1]);
    assert_eq!(f[4].1, v[2]);
}

#[test]
fn linear_interpolates_between_keys() {
    let v = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [4.0, 2.0, 0.0]];
    let f = frames(&document("LINEAR", &TIMES, &v));
    // t = 0.5: a third of the way from 0.25 to 1.
    let want = [2.0, 2.0, 2.0];
    for c in 0..3 {
        assert!((f[2].1[c] - want[c]).abs() < 1e-5, "{:?}", f[2]);
    }
}

#[test]
fn cubic_spline_follows_the_hermite_curve() {
    // Per key: in-tangent, value, out-tangent.
    let keys = [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([2.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-4.0, 3.0, 1.0]),
        ([0.5, -1.0, 2.0], [3.0, 0.0, 2.0], [0.0, 0.0, 0.0]),
    ];
    let values: Vec<[f32; 3]> = keys.iter().flat_map(|&(a, v, b)| [a, v, b]).collect();
    let f = frames(&document("CUBICSPLINE", &TIMES, &values));
    assert_eq!(f.len(), 5);
    for &(t, got) in &f {
        // The specification's curve, in f64.
        let k = if t < 0.25 { 0 } else { 1 };
        let (t0, t1) = (TIMES[k] as f64, TIMES[k + 1] as f64);
        let dt = t1 - t0;
        let s = ((t - t0) / dt).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        for c in 0..3 {
            let (v0, b0) = (keys[k].1[c] as f64, keys[k].2[c] as f64);
            let (a1, v1) = (keys[k + 1].0[c] as f64, keys[k + 1].1[c] as f64);
            let want = (2.0 * s3 - 3.0 * s2 + 1.0) * v0
                + (s3 - 2.0 * s2 + s) * dt * b0
                + (-2.0 * s3 + 3.0 * s2) * v1
                + (s3 - s2) * dt * a1;
            assert!(
                (got[c] as f64 - want).abs() < 1e-5,
                "t {t} component {c}: {} vs {want}",
                got[c]
            );
        }
    }
}

#[test]
fn morph_targets_are_read_and_kept() {
    // A triangle with one morph target moving its first vertex up.
    let pos: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let delta: [[f32; 3]; 3] = [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let bin: Vec<u8> = pos
        .iter()
        .chain(&delta)
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let doc = json!({
        "asset": { "version": "2.0" },
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "name": "tri", "primitives": [{ "attributes": { "POSITION": 0 }, "targets": [{ "POSITION": 1 }] }] }],
        "buffers": [{ "byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin)) }],
        "bufferViews": [{ "buffer": 0, "byteOffset": 0, "byteLength": 36 }, { "buffer": 0, "byteOffset": 36, "byteLength": 36 }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3" }
        ]
    });
    let g = parse_gltf(&serde_json::to_vec(&doc).unwrap(), None).unwrap();
    let m = g.mesh("tri").unwrap();
    assert_eq!(
        m.mesh.num_triangles(),
        1,
        "no indices: the vertices in order"
    );
    assert_eq!(m.morph_targets.len(), 1);
    assert_eq!(m.morph_targets[0].positions[0].to_array(), [0.0, 0.0, 1.0]);
    assert_eq!(m.morph_targets[0].normals.len(), 3);
    assert!(m.skin.is_none() && m.weights.is_none());
}
