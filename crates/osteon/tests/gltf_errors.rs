//! Bad glTF files: errors that name the JSON path, never a panic.

use osteon::builtin::cylinder;
use osteon::io::gltf::{parse_gltf, write_gltf, GltfOutput, ReadError};
use proptest::prelude::*;
use serde_json::{json, Value};

/// A small valid skinned character written by osteon itself, as a .gltf document.
fn document() -> Value {
    let c = cylinder(5, 6);
    let dir = std::env::temp_dir().join(format!("osteon-gltf-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.gltf");
    let out = GltfOutput {
        mesh: Some((&c.mesh, &c.weights)),
        ..GltfOutput::skeleton(&c.skeleton, &[])
    };
    write_gltf(&path, &out).unwrap();
    serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap()
}

fn error_of(doc: &Value) -> (String, String) {
    match parse_gltf(&serde_json::to_vec(doc).unwrap(), None) {
        Err(ReadError::Json(e)) => (e.at, e.message),
        Err(ReadError::Io(e)) => panic!("not a document error: {e}"),
        Ok(_) => panic!("read without error"),
    }
}

fn accessor_of(doc: &Value, attr: &str) -> usize {
    doc["meshes"][0]["primitives"][0]["attributes"][attr]
        .as_u64()
        .unwrap() as usize
}

#[test]
fn the_document_itself_reads() {
    let g = parse_gltf(&serde_json::to_vec(&document()).unwrap(), None).unwrap();
    assert_eq!(g.meshes[0].mesh.num_vertices(), 32);
}

#[test]
fn errors_name_the_json_path() {
    let base = document();
    let pos = accessor_of(&base, "POSITION");
    let mut cases: Vec<(Value, String, &str)> = Vec::new();

    let mut d = base.clone();
    d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    cases.push((
        d,
        "meshes[0].primitives[0].attributes.POSITION".into(),
        "refers to accessors[99]",
    ));

    let mut d = base.clone();
    d["accessors"][pos]["count"] = json!(1000);
    cases.push((d, format!("accessors[{pos}].count"), "1000 elements"));

    let mut d = base.clone();
    let view = d["accessors"][pos]["bufferView"].as_u64().unwrap() as usize;
    d["bufferViews"][view]["byteLength"] = json!(1 << 30);
    cases.push((
        d,
        format!("bufferViews[{view}].byteLength"),
        "run past the end of buffers[0]",
    ));

    let mut d = base.clone();
    d["accessors"][pos].as_object_mut().unwrap().remove("count");
    cases.push((
        d,
        format!("accessors[{pos}].count"),
        "required field is missing",
    ));

    let mut d = base.clone();
    d["accessors"][pos]["componentType"] = json!(5121);
    cases.push((d, format!("accessors[{pos}].componentType"), "not allowed"));

    let mut d = base.clone();
    d["nodes"][0]["children"] = json!([0]);
    cases.push((
        d,
        "nodes[0].children[0]".into(),
        "two parents, or is its own",
    ));

    let mut d = base.clone();
    d["skins"][0]["joints"] = json!([0, 0]);
    cases.push((d, "skins[0].joints[1]".into(), "listed twice"));

    let mut d = base.clone();
    d["asset"]["version"] = json!("1.0");
    cases.push((d, "asset.version".into(), "expected glTF 2.x"));

    let mut d = base.clone();
    d["nodes"][1]["rotation"] = json!([0, 0, 0, 5]);
    cases.push((d, "nodes[1].rotation".into(), "unit quaternion"));

    for (doc, at, what) in cases {
        let (got_at, message) = error_of(&doc);
        assert_eq!(got_at, at, "{message}");
        assert!(message.contains(what), "{at}: {message} (wanted {what})");
    }
}

#[test]
fn indices_past_the_vertex_count_and_nan_weights() {
    let base = document();
    // Point the indices at the weights' bytes: values far past the vertex count.
    let mut d = base.clone();
    let idx = d["meshes"][0]["primitives"][0]["indices"].as_u64().unwrap() as usize;
    let w = accessor_of(&base, "WEIGHTS_0");
    let wview = d["accessors"][w]["bufferView"].clone();
    d["accessors"][idx]["bufferView"] = wview;
    d["accessors"][idx]["count"] = json!(30);
    let (at, message) = error_of(&d);
    assert_eq!(at, "meshes[0].primitives[0].indices", "{message}");
    assert!(message.contains("past the 32 vertices"), "{message}");
    // NaN in the weights: patch the buffer's bytes.
    let mut d = base.clone();
    let uri = d["buffers"][0]["uri"].as_str().unwrap().to_string();
    let comma = uri.find(',').unwrap();
    use base64::Engine;
    let mut bin = base64::engine::general_purpose::STANDARD
        .decode(&uri[comma + 1..])
        .unwrap();
    let view = &d["bufferViews"][d["accessors"][w]["bufferView"].as_u64().unwrap() as usize];
    let at_byte = view["byteOffset"].as_u64().unwrap() as usize;
    bin[at_byte..at_byte + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    d["buffers"][0]["uri"] = json!(format!(
        "{}{}",
        &uri[..comma + 1],
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    let (at, message) = error_of(&d);
    assert_eq!(at, format!("accessors[{w}]"), "{message}");
    assert!(message.contains("NaN"), "{message}");
}

#[test]
fn broken_containers() {
    for bytes in [
        &b""[..],
        b"glTF",
        b"glTF\x02\0\0\0\xff\xff\xff\xff",
        b"{",
        b"[1, 2]",
        b"{\"asset\": {}}",
    ] {
        assert!(
            parse_gltf(bytes, None).is_err(),
            "{:?}",
            String::from_utf8_lossy(bytes)
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn mutated_glb_never_panics(ops in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..16)) {
        let c = cylinder(5, 6);
        let dir = std::env::temp_dir().join(format!("osteon-glb-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.glb");
        if !path.exists() {
            let out = GltfOutput { mesh: Some((&c.mesh, &c.weights)), ..GltfOutput::skeleton(&c.skeleton, &[]) };
            write_gltf(&path, &out).unwrap();
        }
        let mut bytes = std::fs::read(&path).unwrap();
        for (at, b) in ops {
            let i = at % bytes.len();
            bytes[i] = b;
        }
        let _ = parse_gltf(&bytes, None);
    }
}

#[test]
fn animation_times_that_would_need_too_many_frames_are_refused_quickly() {
    // Keys at 0, 1 ms and 10^6 s: no grid holds them all, and 1/240 s steps over
    // 10^6 s would be 2.4e8 frames.
    let c = cylinder(5, 6);
    let clip = osteon::Clip::new(
        c.skeleton.clone(),
        0.5,
        vec![glam::Quat::IDENTITY; 9],
        vec![glam::Vec3::ZERO; 9],
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("osteon-gltf-anim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.gltf");
    let mut moved = clip.clone();
    moved.translations_mut()[3] = glam::Vec3::X;
    write_gltf(&path, &GltfOutput::skeleton(&c.skeleton, &[("a", &moved)])).unwrap();
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    // Rewrite the time accessor's bytes: 0, 0.001, 1e6.
    let input = doc["animations"][0]["samplers"][0]["input"]
        .as_u64()
        .unwrap() as usize;
    let view = doc["accessors"][input]["bufferView"].as_u64().unwrap() as usize;
    let off = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize;
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let comma = uri.find(',').unwrap();
    use base64::Engine;
    let mut bin = base64::engine::general_purpose::STANDARD
        .decode(&uri[comma + 1..])
        .unwrap();
    for (k, t) in [0.0f32, 0.001, 1e6].iter().enumerate() {
        bin[off + 4 * k..off + 4 * k + 4].copy_from_slice(&t.to_le_bytes());
    }
    doc["accessors"][input]["max"] = json!([1e6]);
    doc["buffers"][0]["uri"] = json!(format!(
        "{}{}",
        &uri[..comma + 1],
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    let t = std::time::Instant::now();
    let (at, message) = error_of(&doc);
    assert!(t.elapsed().as_secs() < 5);
    assert_eq!(at, "animations[0]", "{message}");
    assert!(message.contains("more than osteon samples"), "{message}");
}
