//! Time of the curve skeleton and the humanoid fit on generated bodies, and the
//! fitted joints against the skeletons' own by role (mean and worst, in % of the
//! height; `Hips` between the hip joints, as the template has it).
//!
//! `cargo run --release -p osteon --example skeleton_timing [BVH...]` (the walker, the
//! bodies of the files' skeletons, and the walker at a finer grid)
use osteon::glam::Vec3;
use osteon::skeletonize::humanoid::joints_by_role;
use osteon::skeletonize::{skeleton_of, CurveOptions, Want};

fn main() {
    let mut cases: Vec<(String, osteon::Skeleton)> = vec![(
        "walker".into(),
        osteon::builtin::walker().skeleton().clone(),
    )];
    for a in std::env::args().skip(1) {
        let clip = osteon::io::bvh::read_bvh(&a).expect("a BVH file").clip;
        cases.push((a, clip.skeleton().clone()));
    }
    println!("| body | vertices | seconds | mean % | worst |");
    println!("|---|---|---|---|---|");
    // The walker's body at a finer grid too: a mesh of about 50k vertices.
    let fine = (
        "walker, resolution 160".to_string(),
        osteon::builtin::walker().skeleton().clone(),
    );
    for ((name, sk), resolution) in cases
        .into_iter()
        .map(|c| (c, 96))
        .chain(std::iter::once((fine, 160)))
    {
        let options = osteon::rig::BodyOptions {
            resolution,
            ..Default::default()
        };
        let body = osteon::rig::body(&sk, &options).expect("a body");
        let t = std::time::Instant::now();
        let found = skeleton_of(
            &body,
            &CurveOptions::default(),
            Want::Auto,
            Vec3::Y,
            Vec3::Z,
        )
        .expect("a curve skeleton");
        let secs = t.elapsed().as_secs_f64();
        let Ok(h) = &found.humanoid else {
            println!(
                "| {name} | {} | {secs:.2} | {:?} | |",
                body.num_vertices(),
                found.humanoid
            );
            continue;
        };
        let truth = joints_by_role(&sk);
        let (mut sum, mut n, mut worst) = (0.0f32, 0, (0.0f32, String::new()));
        for j in &h.joints {
            if let Some(&(_, t)) = truth.iter().find(|t| t.0 == j.name) {
                let e = 100.0 * t.distance(j.position) / h.height as f32;
                sum += e;
                n += 1;
                if e > worst.0 {
                    worst = (e, j.name.clone());
                }
            }
        }
        println!(
            "| {name} | {} | {secs:.2} | {:.2} | {} {:.2} |",
            body.num_vertices(),
            sum / n.max(1) as f32,
            worst.1,
            worst.0
        );
    }
}
