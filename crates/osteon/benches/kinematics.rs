//! Forward kinematics over a clip, and sampling at arbitrary times plus forward
//! kinematics, in joints per second on one core.

mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use osteon::glam::Mat4;
use osteon::io::bvh::{parse_bvh, ReadOptions};
use osteon::{forward_kinematics, Pose, Wrap};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let (name, bytes) = common::cmu_bytes();
    let clip = parse_bvh(&bytes, &ReadOptions::default()).unwrap().clip;
    let sk = clip.skeleton();
    let (frames, joints) = (clip.num_frames(), clip.num_joints());
    let mut model = vec![Mat4::IDENTITY; joints];

    let mut g = c.benchmark_group("fk");
    g.throughput(Throughput::Elements((frames * joints) as u64));
    g.bench_function(format!("{name}_all_frames"), |b| {
        b.iter(|| {
            for f in 0..frames {
                forward_kinematics(sk, clip.frame(f), &mut model).unwrap();
            }
            black_box(&model);
        })
    });
    // Positions only, every frame in one call (quaternions, eight frames side by side,
    // on all cores): what `Clip.world_positions()` runs from Python.
    let mut positions = vec![glam::Vec3::ZERO; frames * joints];
    g.bench_function(format!("{name}_world_positions"), |b| {
        b.iter(|| {
            clip.world_positions(0..frames, &mut positions).unwrap();
            black_box(&positions);
        })
    });
    g.finish();

    // Times spread over the clip, not on frames (a golden-ratio walk).
    let samples = 10_000;
    let d = clip.duration();
    let times: Vec<f64> = (0..samples)
        .map(|k| (k as f64 * 0.618_033_988_75 * 7.3) % d)
        .collect();
    let mut pose = Pose::identity(joints);
    let mut g = c.benchmark_group("sample_fk");
    g.throughput(Throughput::Elements((samples * joints) as u64));
    g.bench_function(format!("{name}_slerp_then_fk"), |b| {
        b.iter(|| {
            for &t in &times {
                clip.sample(t, Wrap::Clamp, &mut pose).unwrap();
                forward_kinematics(sk, pose.as_ref(), &mut model).unwrap();
            }
            black_box(&model);
        })
    });
    g.bench_function(format!("{name}_slerp_only"), |b| {
        b.iter(|| {
            for &t in &times {
                clip.sample(t, Wrap::Clamp, &mut pose).unwrap();
            }
            black_box(&pose);
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
