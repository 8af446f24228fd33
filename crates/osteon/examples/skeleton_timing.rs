//! Time of the curve skeleton and the humanoid fit on generated bodies, and the
//! fitted joints against the skeletons' own by role (mean and worst, in % of the
//! height; `Hips` between the hip joints, as the template has it).
//!
//! `cargo run --release -p osteon --example skeleton_timing [BVH...]` (the walker, the
//! bodies of the files' skeletons, and the walker at a finer grid)
use osteon::glam::Vec3;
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
        let errors = h.errors_against(&sk);
        let mean = 100.0 * errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64;
        let worst = errors
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(("", 0.0), |e| (e.0, 100.0 * e.1));
        println!(
            "| {name} | {} | {secs:.2} | {:.2} | {} {:.2} |",
            body.num_vertices(),
            mean,
            worst.0,
            worst.1
        );
    }
}
