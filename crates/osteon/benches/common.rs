//! Inputs for the benchmarks: the real files when `OSTEON_DATA` (default
//! `../shared/data`) has them, and a 50 MB file made by repeating a clip's frames.
#![allow(dead_code)]

use std::path::PathBuf;

pub fn data_file(rel: &str) -> Option<PathBuf> {
    let dir = std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into());
    let mut p = PathBuf::from(dir);
    if p.is_relative() {
        p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(p);
    }
    let f = p.join(rel);
    f.is_file().then_some(f)
}

/// The CMU clip's bytes, or the built-in walker written as BVH when the data is absent.
pub fn cmu_bytes() -> (String, Vec<u8>) {
    match data_file("bvh/cmu_01_03.bvh") {
        Some(p) => ("cmu_01_03".into(), std::fs::read(p).unwrap()),
        None => {
            eprintln!("real data not found: benchmarking the built-in walker instead");
            let mut v = Vec::new();
            osteon::io::bvh::write_bvh_to(&mut v, &osteon::builtin::walker()).unwrap();
            ("walker".into(), v)
        }
    }
}

/// A BVH text of at least `target` bytes: the hierarchy of `bytes`, then its frame lines
/// repeated, with `Frames:` set to the count.
pub fn repeated(bytes: &[u8], target: usize) -> Vec<u8> {
    let text = std::str::from_utf8(bytes).unwrap();
    let ft = text.find("Frame Time").expect("a MOTION header");
    let data_start = ft + text[ft..].find('\n').unwrap() + 1;
    let frames_at = text.find("Frames:").unwrap();
    let head = &text[..frames_at];
    let time_line = &text[ft..data_start];
    let data = &text[data_start..];
    let lines = data.lines().filter(|l| !l.trim().is_empty()).count();
    let copies = target.div_ceil(data.len());
    let mut out = Vec::with_capacity(copies * data.len() + head.len() + 64);
    out.extend_from_slice(head.as_bytes());
    out.extend_from_slice(format!("Frames: {}\n", lines * copies).as_bytes());
    out.extend_from_slice(time_line.as_bytes());
    for _ in 0..copies {
        out.extend_from_slice(data.as_bytes());
        if !data.ends_with('\n') {
            out.push(b'\n');
        }
    }
    out
}
