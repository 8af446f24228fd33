//! LBS and DQS throughput on one thread, in vertices per second (4 influences,
//! positions and normals). `examples/skin_bandwidth.rs` puts the same kernels against
//! the memory-bandwidth bound and two threads.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{dqs, lbs, DqsPalette, NormalMode, SkinWeights};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut x: u64 = 0x9E3779B97F4A7C15;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 40) as f32 / (1u64 << 24) as f32
    };
    let joints = 32;
    let palette: Vec<Mat4> = (0..joints)
        .map(|_| {
            Mat4::from_rotation_translation(
                Quat::from_rotation_y(rnd() * 3.0) * Quat::from_rotation_x(rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
            )
        })
        .collect();
    let dq = DqsPalette::new(&palette);
    let mut g = c.benchmark_group("skinning");
    for v in [10_000usize, 100_000, 1_000_000] {
        let positions: Vec<Vec3> = (0..v).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
        let normals: Vec<Vec3> = (0..v)
            .map(|_| Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() + 0.1).normalize())
            .collect();
        let weights = SkinWeights::from_influences(
            4,
            joints,
            (0..v).map(|_| {
                (0..4)
                    .map(|_| ((rnd() * 32.0) as u32 % 32, rnd() + 0.01))
                    .collect()
            }),
        )
        .unwrap();
        let (mut op, mut on) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        g.throughput(Throughput::Elements(v as u64));
        g.bench_function(format!("lbs_{v}"), |b| {
            b.iter(|| {
                lbs(
                    black_box(&palette),
                    &weights,
                    &positions,
                    &normals,
                    &mut op,
                    &mut on,
                    NormalMode::Cofactor,
                )
                .unwrap()
            })
        });
        g.bench_function(format!("dqs_{v}"), |b| {
            b.iter(|| {
                dqs(
                    black_box(&dq),
                    &weights,
                    &positions,
                    &normals,
                    &mut op,
                    &mut on,
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(15).measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
