//! Smooth skinning decomposition on sequences baked from the real characters: each
//! glTF character's first animation baked as `osteon bake` does, a rig with as many
//! bones as the skin's joints fitted back, its error against the box diagonal.
//!
//! `cargo run --release -p osteon --features parallel --example fit_rig_timing [DATA]`
use osteon::deform::scene::Scene;
use osteon::deform::{fit_rig, FitOptions};
use osteon::skin::Method;
use std::time::Instant;

fn main() {
    let data = std::env::args()
        .nth(1)
        .unwrap_or_else(|| std::env::var("OSTEON_DATA").unwrap_or("../shared/data".into()));
    if !std::path::Path::new(&data).join("mesh").is_dir() {
        eprintln!("skipped: no real data at {data} (set OSTEON_DATA)");
        return;
    }
    for name in [
        "Fox.glb",
        "RiggedFigure.glb",
        "RobotExpressive.glb",
        "SimpleSkin.gltf",
    ] {
        let path = std::path::Path::new(&data).join("mesh").join(name);
        let g = osteon::io::gltf::read_gltf(&path).expect("a readable character");
        let scene = Scene::new(&g).unwrap();
        for skin in &g.skins {
            for anim in skin.animations.iter().take(2) {
                let fps = anim.clip.fps().min(30.0);
                let samples = (anim.clip.duration() * fps).floor() as usize + 1;
                let rest = scene.mesh_at(None, 0.0, Method::Lbs).unwrap();
                let mut frames = Vec::new();
                for k in 0..samples {
                    let m = scene
                        .mesh_at(Some(&anim.name), k as f64 / fps, Method::Lbs)
                        .unwrap();
                    frames.extend(m.positions);
                }
                let diag = rest.diagonal() as f64;
                let bones = skin.skeleton.len();
                let t = Instant::now();
                let fit = fit_rig(&rest.positions, &frames, &FitOptions::new(bones)).unwrap();
                println!(
                    "{name} '{}': {} vertices, {samples} frames, {bones} bones: rms {:.4} % of the diagonal ({} rounds, init {:.4} %) in {:.2} s",
                    anim.name,
                    rest.num_vertices(),
                    100.0 * fit.rms() / diag,
                    fit.rms_history.len() - 1,
                    100.0 * fit.rms_history[0] / diag,
                    t.elapsed().as_secs_f64()
                );
            }
        }
    }
}
