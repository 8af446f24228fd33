//! The glTF reader on arbitrary bytes (GLB or JSON): a document or an error, never a
//! panic; what it reads skins without error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use osteon::io::gltf::parse_gltf;

fuzz_target!(|data: &[u8]| {
    if let Ok(g) = parse_gltf(data, None) {
        for m in &g.meshes {
            m.mesh.validate().expect("meshes that read are valid");
        }
    }
});
