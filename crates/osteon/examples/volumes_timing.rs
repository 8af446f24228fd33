//! Bounding volumes per bone on the real characters: fit time, tightness (capsule and
//! box against each part's convex hull), and ray queries a second on one core
//! against the posed tree, rays aimed at the character as a picking camera casts
//! them.
//!
//! `cargo run --release -p osteon --example volumes_timing -- ../shared/data/mesh/*.glb`

use osteon::deform::scene::pose_of;
use osteon::glam::{Mat4, Vec3};
use osteon::io::gltf::read_gltf;
use osteon::volumes::{fit, CapsuleTree, FitOptions};
use std::time::Instant;

fn main() {
    // Generated bodies with heat weights: the walker (21 joints) and, given a BVH
    // file, its skeleton (cmu_01_03: 31 joints, the 30-bone character).
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut bodies = vec![(
        "walker (generated body, heat weights)".to_string(),
        osteon::builtin::walker(),
    )];
    for path in args.iter().filter(|a| a.ends_with(".bvh")) {
        let clip = osteon::io::bvh::read_bvh(path).expect("a BVH file").clip;
        bodies.push((format!("{path} (generated body, heat weights)"), clip));
    }
    for (name, walker) in &bodies {
        generated(name, walker);
    }
    for path in args.iter().filter(|a| !a.ends_with(".bvh")) {
        real(path);
    }
}

fn generated(name: &str, walker: &osteon::Clip) {
    let sk = walker.skeleton();
    let body = osteon::rig::body(sk, &osteon::rig::BodyOptions::default()).expect("a body");
    let (weights, _) = osteon::rig::heat_weights(&body, sk, &Default::default()).expect("weights");
    let inverse_bind = osteon::skin::rest_inverse_bind(sk);
    let palettes: Vec<Vec<Mat4>> = (0..walker.num_frames())
        .map(|f| {
            let mut model = vec![Mat4::IDENTITY; sk.len()];
            osteon::forward_kinematics(sk, walker.frame(f), &mut model).unwrap();
            model
                .iter()
                .zip(&inverse_bind)
                .map(|(m, b)| *m * *b)
                .collect()
        })
        .collect();
    // Every fourth frame of the walk, every sixteenth of a 120 fps capture: the
    // volumes hold these.
    let every = if walker.fps() > 60.0 { 16 } else { 4 };
    let palettes: Vec<Vec<Mat4>> = palettes.into_iter().step_by(every).collect();
    measure(name, &body.positions, &weights, &inverse_bind, &palettes);
}

fn real(path: &str) {
    {
        let g = read_gltf(path).expect("a glTF file");
        for asset in &g.meshes {
            let (Some(s), Some(_)) = (asset.skin, &asset.weights) else {
                continue;
            };
            let skin = &g.skins[s];
            let rig = asset.rig(skin).expect("a rig");
            let anim = skin.animations.first().map(|a| a.name.as_str());
            let dur = anim.map_or(0.0, |a| {
                skin.animation(a).map_or(0.0, |x| x.clip.duration())
            });
            let frames = (dur * 30.0).ceil() as usize + 1;
            let palettes: Vec<Vec<Mat4>> = (0..frames)
                .map(|f| {
                    rig.palette(pose_of(skin, anim, f as f64 / 30.0).as_ref())
                        .unwrap()
                })
                .collect();
            let name = format!("{path} {}", asset.name);
            measure(
                &name,
                &asset.mesh.positions,
                rig.weights,
                rig.inverse_bind,
                &palettes,
            );
        }
    }
}

fn measure(
    name: &str,
    positions: &[Vec3],
    weights: &osteon::skin::SkinWeights,
    inverse_bind: &[Mat4],
    palettes: &[Vec<Mat4>],
) {
    let frames = palettes.len();
    let refs: Vec<&[Mat4]> = palettes.iter().map(|p| p.as_slice()).collect();
    let t0 = Instant::now();
    let vols = fit(
        positions,
        weights,
        inverse_bind,
        &refs,
        FitOptions::default(),
    )
    .expect("volumes");
    let fit_s = t0.elapsed().as_secs_f64();
    let (mut cap, mut obb, mut hull) = (0.0, 0.0, 0.0);
    for (_, v) in vols.joints() {
        cap += v.capsule.volume();
        obb += v.obb.volume();
        hull += v.hull_volume;
    }
    let n = vols.joints().count();
    println!(
        "{name}: {} vertices, {n} parts, {frames} frames, fit {fit_s:.3} s; capsules/hulls {:.2}, boxes/hulls {:.2}",
        positions.len(),
        cap / hull,
        obb / hull
    );
    // Rays: a camera 3 sizes away, aimed at points spread over the character's box.
    let mut tree = CapsuleTree::default();
    vols.pose_into(&palettes[frames / 2], &mut tree).unwrap();
    let (lo, hi) = tree.bounds().unwrap();
    let centre = (lo + hi) * 0.5;
    let size = (hi - lo).length();
    let eye = centre + Vec3::new(0.3, 0.2, 1.0).normalize() * 3.0 * size;
    let mut rng = 0x1234_5678u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f32 / (1u64 << 53) as f32
    };
    let rays: Vec<(Vec3, Vec3)> = (0..100_000)
        .map(|_| {
            let target = lo + (hi - lo) * Vec3::new(next(), next(), next());
            (eye, (target - eye).normalize())
        })
        .collect();
    let mut hits = 0usize;
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t0 = Instant::now();
        hits = 0;
        for (o, d) in &rays {
            if tree.raycast(*o, *d, f32::INFINITY).is_some() {
                hits += 1;
            }
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    let t0 = Instant::now();
    for _ in 0..1000 {
        vols.pose_into(&palettes[frames / 3], &mut tree).unwrap();
    }
    let pose_us = t0.elapsed().as_secs_f64() * 1e3;
    println!(
        "  rays: {:.1} M/s one core (best of 7 rounds of 100k; {:.0} % hit), posing the tree {pose_us:.2} us",
        rays.len() as f64 / best / 1e6,
        100.0 * hits as f64 / rays.len() as f64
    );
}
