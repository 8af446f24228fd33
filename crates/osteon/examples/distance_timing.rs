//! The windowed distance matrix of a capture file at its own frame rate (window 10):
//! the workload (cmu_01_03.bvh: 4,511 frames, 38 joints). Best of five runs,
//! all cores with the `parallel` feature.
//!
//!     cargo run --release -p osteon --features parallel --example distance_timing [BVH] [FPS]

use std::time::Instant;

fn main() {
    let dir = std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into());
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| format!("{dir}/bvh/cmu_01_03.bvh"));
    let mut clip = osteon::io::bvh::read_bvh(&path).expect("a BVH file").clip;
    if let Some(fps) = std::env::args().nth(2).and_then(|a| a.parse().ok()) {
        clip = clip.resample(fps).unwrap();
    }
    let mut best = f64::INFINITY;
    let mut n = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let m = osteon::motion::DistanceMatrix::new(std::slice::from_ref(&clip), 10).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        n = m.frames;
    }
    println!(
        "RESULT distance_matrix {n} frames {} joints {:.1} ms",
        clip.num_joints(),
        best * 1e3
    );
}
