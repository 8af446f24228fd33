//! The files a dataset is built from: folders (walked, BVH and glTF files in them),
//! glob patterns (`data/**/*.bvh`, for shells that do not expand them), and files, in
//! the order given, each path once; a folder's files sorted, so that the same inputs
//! always give the same order (and the same store).

use std::path::{Path, PathBuf};

/// Extensions a folder's files are taken by (any case).
const EXTENSIONS: [&str; 3] = ["bvh", "glb", "gltf"];

fn wanted(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// The files of `inputs`; an error names an input that is no file, folder or matching
/// pattern.
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut files = Vec::new();
            walk(input, &mut files).map_err(|e| format!("{}: {e}", input.display()))?;
            files.sort();
            out.extend(files);
        } else if input.exists() {
            out.push(input.clone());
        } else {
            let text = input.to_string_lossy();
            if !text.contains(['*', '?', '[']) {
                return Err(format!("{}: no such file or folder", input.display()));
            }
            let paths = glob::glob(&text).map_err(|e| format!("{text}: bad pattern: {e}"))?;
            let mut files: Vec<PathBuf> = paths
                .filter_map(Result::ok)
                .filter(|p| p.is_file() && wanted(p))
                .collect();
            if files.is_empty() {
                return Err(format!("{text}: no BVH or glTF file matches"));
            }
            files.sort();
            out.extend(files);
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
}

/// The wanted files under `dir`; links to folders are not followed (no cycles).
fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let path = entry.path();
        let kind = entry.file_type()?;
        if kind.is_dir() {
            walk(&path, out)?;
        } else if (kind.is_file() || (kind.is_symlink() && path.is_file())) && wanted(&path) {
            out.push(path);
        }
    }
    Ok(())
}
