//! The BVH reader on arbitrary bytes: it returns a clip or an error, never panics,
//! hangs or grows without bound; it gives what the careful reader alone gives (the
//! block scanner of frame lines is only a faster way); whatever it reads writes back
//! and reads again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use osteon::io::bvh::{parse_bvh, parse_bvh_careful, validate_bvh, write_bvh_to, ReadOptions};

fuzz_target!(|data: &[u8]| {
    for opts in [ReadOptions::default(), ReadOptions::lenient()] {
        let read = parse_bvh(data, &opts);
        assert_eq!(read, parse_bvh_careful(data, &opts));
        if let Ok(b) = read {
            let mut out = Vec::new();
            write_bvh_to(&mut out, &b.clip).expect("writing to memory");
            let again = parse_bvh(&out, &ReadOptions::lenient()).expect("written text reads back");
            assert_eq!(again.clip.num_frames(), b.clip.num_frames());
        }
    }
    let _ = validate_bvh(data, &ReadOptions::default());
});
