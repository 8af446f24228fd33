//! The BVH reader on arbitrary bytes: it returns a clip or an error, never panics,
//! hangs or grows without bound; whatever it reads writes back and reads again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use osteon::io::bvh::{parse_bvh, validate_bvh, write_bvh_to, ReadOptions};

fuzz_target!(|data: &[u8]| {
    for opts in [ReadOptions::default(), ReadOptions::lenient()] {
        if let Ok(b) = parse_bvh(data, &opts) {
            let mut out = Vec::new();
            write_bvh_to(&mut out, &b.clip).expect("writing to memory");
            let again = parse_bvh(&out, &ReadOptions::lenient()).expect("written text reads back");
            assert_eq!(again.clip.num_frames(), b.clip.num_frames());
        }
    }
    let _ = validate_bvh(data, &ReadOptions::default());
});
