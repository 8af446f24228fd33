//! The viewer embeds three.js from `viewer/node_modules` (pinned by
//! `viewer/package-lock.json`): say how to get it when it is missing, rather than
//! failing on a bare path.

use std::path::Path;

fn main() {
    let three = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../viewer/node_modules/three/build/three.module.min.js");
    println!("cargo:rerun-if-changed={}", three.display());
    if !three.exists() {
        // One line that says what to run, without a build-script backtrace.
        eprintln!(
            "error: {} is missing: run `npm ci` in viewer/ (or build with `make`, which does it)",
            three.display()
        );
        println!(
            "cargo:warning=three.js is missing: run `npm ci` in viewer/ (or build with `make`)"
        );
        std::process::exit(1);
    }
}
