//! Inputs built to hurt: huge declared counts, deep nesting, large junk. Each must end
//! in an error or a clip, quickly and in bounded memory.

mod common;

use osteon::io::bvh::{parse_bvh, read_bvh, ReadOptions};

#[test]
fn a_huge_declared_frame_count_allocates_nothing_large() {
    let text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 999999999999999\nFrame Time: 0.01\n1 2 3\n";
    let e = parse_bvh(text, &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("declares 999999999999999"), "{e}");
    let b = parse_bvh(text, &ReadOptions::lenient()).unwrap();
    assert_eq!(b.clip.num_frames(), 1);
    // And with no channels at all, no frame lines to count.
    let text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 999999999999999\nFrame Time: 0.01\n";
    let e = parse_bvh(text, &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("no channels"), "{e}");
    let text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 5\nFrame Time: 0.01\n\n\n";
    let b = parse_bvh(text, &ReadOptions::default()).unwrap();
    assert_eq!(b.clip.num_frames(), 5);
}

#[test]
fn deep_nesting_does_not_overflow_the_stack() {
    let depth = 100_000;
    let mut s = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n");
    for i in 1..depth {
        s.push_str(&format!(
            "JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n"
        ));
    }
    for _ in 0..depth {
        s.push_str("}\n");
    }
    s.push_str("MOTION\nFrames: 1\nFrame Time: 0.1\n");
    s.push_str(&vec!["1"; depth].join(" "));
    s.push('\n');
    let b = parse_bvh(s.as_bytes(), &ReadOptions::default()).unwrap();
    assert_eq!(b.clip.num_joints(), depth);
    let mut w = Vec::new();
    osteon::io::bvh::write_bvh_to(&mut w, &b.clip).unwrap();
    // Unclosed nesting is an error at the end of the file.
    let open = s.split("}\n").next().unwrap();
    let e = parse_bvh(open.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("the end of the file"), "{e}");
}

#[test]
fn large_junk_is_refused_at_once() {
    let dir = common::scratch("junk");
    let path = dir.join("junk.bvh");
    // 64 MiB of pseudo-random bytes (a stand-in for the 1 GB file of the issue; the
    // reader refuses it from its first 4 KiB, whatever the size).
    let mut x: u64 = 88172645463325252;
    let mut junk = Vec::with_capacity(64 << 20);
    while junk.len() < 64 << 20 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        junk.extend_from_slice(&x.to_le_bytes());
    }
    junk[..16].copy_from_slice(b"NOT A BVH FILE! ");
    std::fs::write(&path, &junk).unwrap();
    let e = read_bvh(&path).unwrap_err().to_string();
    assert!(e.contains("expected HIERARCHY"), "{e}");
    // Junk after a valid header: an error at the first bad frame line.
    let mut text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n".to_vec();
    text.extend_from_slice(&junk);
    let e = parse_bvh(&text, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, 10, "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn binary_zeroes_and_invalid_utf8_names() {
    let e = parse_bvh(&[0u8; 1000], &ReadOptions::default()).unwrap_err();
    assert_eq!((e.line, e.column), (1, 1));
    let text = b"HIERARCHY\nROOT \xff\xfe\n{\nOFFSET 0 0 0\n}\n";
    let e = parse_bvh(text, &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("UTF-8"), "{e}");
}
