//! The OBJ reader on arbitrary bytes: a valid mesh or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = osteon::io::obj::parse_obj(data) {
        m.validate().expect("meshes that read are valid");
    }
});
