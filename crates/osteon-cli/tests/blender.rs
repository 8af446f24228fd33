//! Blender imports what `osteon rig` writes and poses it as osteon does: a generated,
//! heat-rigged walker written as GLB, opened by Blender's own glTF importer (run
//! headless), evaluated at two times of its clip, vertex by vertex against
//! `osteon skin` at the same times. Skipped, with a message, where Blender is not
//! installed (`.ci/run` installs Debian's).

use std::path::PathBuf;
use std::process::Command;

fn osteon(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_osteon"))
        .args(args)
        .output()
        .expect("the osteon binary runs");
    assert!(
        o.status.success(),
        "osteon {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn points(text: &str, obj: bool) -> Vec<[f64; 3]> {
    text.lines()
        .filter_map(|l| match obj {
            true => l.strip_prefix("v "),
            false => Some(l),
        })
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn blender_poses_a_rigged_walker_as_osteon_does() {
    let found = Command::new("blender").arg("--version").output();
    if !found.is_ok_and(|o| o.status.success()) {
        // Written to the process's stderr itself, not through eprintln! (which the test
        // harness captures and drops for a passing test), so that a CI log shows it.
        use std::io::Write;
        let why = if std::env::var("CI").is_ok_and(|v| v == "true") {
            "SKIPPED under CI: Blender is not installed (.ci/run tried apt-get install blender python3-numpy; see its warning above)"
        } else {
            "skipped: Blender not found (apt-get install blender python3-numpy)"
        };
        let _ = writeln!(
            std::io::stderr(),
            "blender_poses_a_rigged_walker_as_osteon_does: {why}"
        );
        return;
    }
    let dir = std::env::temp_dir().join(format!("osteon-blender-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let at = |name: &str| dir.join(name).to_string_lossy().into_owned();
    osteon(&["example", "walker", &at("walker.bvh")]);
    osteon(&["rig", "--body", &at("walker.bvh"), "-o", &at("walker.glb")]);
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/blender/skinned_positions.py");
    for time in ["0.5", "1.3"] {
        osteon(&[
            "skin",
            &at("walker.glb"),
            "--time",
            time,
            "-o",
            &at("ours.obj"),
        ]);
        let o = Command::new("blender")
            .args(["-b", "--factory-startup", "--python"])
            .arg(&script)
            .args(["--", &at("walker.glb"), time, &at("blender.txt")])
            .output()
            .unwrap();
        let log = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success() && !log.contains("Traceback"), "{log}");
        let ours = points(&std::fs::read_to_string(at("ours.obj")).unwrap(), true);
        let theirs = points(&std::fs::read_to_string(at("blender.txt")).unwrap(), false);
        assert_eq!(ours.len(), theirs.len());
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for p in &ours {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let diag = (0..3).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt();
        let worst = ours
            .iter()
            .zip(&theirs)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        eprintln!(
            "t = {time} s: Blender against osteon, worst vertex {:.1e} of the diagonal",
            worst / diag
        );
        assert!(worst < 1e-5 * diag, "t = {time}: {worst} of {diag}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
