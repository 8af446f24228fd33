//! Reads a BVH file many times: a target for profilers (`perf record`), and a split
//! of the time between parsing and the Euler-to-quaternion conversion, and the time
//! of the world positions of every joint at every frame.
use osteon::io::bvh::parse_bvh;
use osteon::Clip;
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("a BVH file");
    let n: usize = std::env::args().nth(2).map_or(50, |s| s.parse().unwrap());
    let bytes = std::fs::read(&path).unwrap();
    // The fastest of n runs: the least disturbed by the rest of the machine.
    let mut s = f64::MAX;
    let mut total = 0.0;
    let mut clip = None;
    for _ in 0..n {
        let t = Instant::now();
        clip = Some(std::hint::black_box(parse_bvh(&bytes, &Default::default()).unwrap()).clip);
        s = s.min(t.elapsed().as_secs_f64());
        total += t.elapsed().as_secs_f64();
    }
    let mean = total / n as f64;
    println!(
        "read: {:.2} ms, {:.0} MB/s",
        s * 1e3,
        bytes.len() as f64 / s / 1e6
    );
    println!(
        "mean: {:.2} ms, {:.0} MB/s",
        mean * 1e3,
        bytes.len() as f64 / mean / 1e6
    );
    let mut s4 = f64::MAX;
    for _ in 0..n {
        let t = Instant::now();
        std::hint::black_box(osteon::io::bvh::read_bvh(&path).unwrap());
        s4 = s4.min(t.elapsed().as_secs_f64());
    }
    println!(
        "read_bvh (the file opened and read too): {:.2} ms",
        s4 * 1e3
    );
    let clip = clip.unwrap();
    let values = clip.channel_values().into_owned();
    let mut s2 = f64::MAX;
    for _ in 0..n {
        let v = values.clone();
        let t = Instant::now();
        let c = Clip::from_channels(
            clip.skeleton().clone(),
            clip.frame_time(),
            v,
            clip.position_mode(),
        );
        std::hint::black_box(c.unwrap());
        s2 = s2.min(t.elapsed().as_secs_f64());
    }
    println!("of which channels to quaternions: {:.2} ms", s2 * 1e3);
    let mut out = vec![osteon::glam::Vec3::ZERO; clip.num_frames() * clip.num_joints()];
    let mut s3 = f64::MAX;
    for _ in 0..n {
        let t = Instant::now();
        clip.world_positions(0..clip.num_frames(), &mut out)
            .unwrap();
        std::hint::black_box(&out);
        s3 = s3.min(t.elapsed().as_secs_f64());
    }
    println!("world positions of every frame: {:.2} ms", s3 * 1e3);
}
