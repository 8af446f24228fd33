//! Shared by the integration tests: where the project's own test files and the real
//! data live.
#![allow(dead_code)]

use std::path::PathBuf;

pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file the project wrote itself, in `tests/data/`.
pub fn test_file(name: &str) -> PathBuf {
    repo_root().join("tests/data").join(name)
}

/// The real data folder (`OSTEON_DATA`, default `../shared/data` beside the checkout).
/// `None` when it is missing, with a message; under `CI=true` a missing folder fails.
pub fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into());
    let mut path = PathBuf::from(&dir);
    if path.is_relative() {
        path = repo_root().join(path);
    }
    if path.is_dir() {
        return Some(path);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "real data folder {} is missing (OSTEON_DATA={dir}), and CI=true",
            path.display()
        );
    }
    eprintln!(
        "skipped: real data folder {} not found (set OSTEON_DATA)",
        path.display()
    );
    None
}

/// Every `.bvh` file of the real data, sorted.
pub fn real_bvh_files() -> Vec<PathBuf> {
    let Some(dir) = shared_data() else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("bvh"))
        .expect("the bvh folder of the real data")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no BVH files in the real data");
    v
}

/// A fresh empty folder for a test's output.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("osteon-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs tools/node/check_gltf.mjs; `None` (skip) when its packages are not installed,
/// except under CI=true.
pub fn check_with_other_tools(files: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    let tools = repo_root().join("tools/node");
    if !tools.join("node_modules/gltf-validator").is_dir() {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("tools/node/node_modules is missing (npm ci in tools/node) and CI=true");
        }
        eprintln!("skipped: tools/node/node_modules not installed (cd tools/node && npm ci)");
        return None;
    }
    let out = std::process::Command::new("node")
        .arg(tools.join("check_gltf.mjs"))
        .args(files)
        .output()
        .expect("node runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(
        out.status.success(),
        "other tools refused the files:\n{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(rows)
}

/// xorshift64 (13, 7, 17): draws in [0, 1) from the top 24 bits, and small vectors.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A vector with components uniform in `[-s, s)`.
    pub fn vec(&mut self, s: f32) -> osteon::glam::Vec3 {
        osteon::glam::Vec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5) * 2.0 * s
    }
}

/// The games105 clips named (`walk_forward`, `idle`, ...) from the real data, or `None`
/// when it is missing (see [`shared_data`]).
pub fn games105(names: &[&str]) -> Option<Vec<osteon::Clip>> {
    let dir = shared_data()?;
    Some(
        names
            .iter()
            .map(|n| {
                osteon::io::bvh::read_bvh(dir.join(format!("bvh/games105_{n}.bvh")))
                    .unwrap()
                    .clip
            })
            .collect(),
    )
}
