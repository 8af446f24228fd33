//! BVH read and write throughput, in bytes of BVH text per second.

mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use osteon::io::bvh::{parse_bvh, write_bvh_to, ReadOptions};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let (name, small) = common::cmu_bytes();
    let big = common::repeated(&small, 50_000_000);
    let opts = ReadOptions::default();
    let mut g = c.benchmark_group("bvh_read");
    for (label, bytes) in [
        (name.clone(), &small),
        (format!("{name}_x{}MB", big.len() / 1_000_000), &big),
    ] {
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(&label, |b| {
            b.iter(|| parse_bvh(black_box(bytes), &opts).unwrap())
        });
    }
    g.finish();

    let clip = parse_bvh(&small, &opts).unwrap().clip;
    let mut out = Vec::with_capacity(small.len() * 2);
    write_bvh_to(&mut out, &clip).unwrap();
    let mut g = c.benchmark_group("bvh_write");
    g.throughput(Throughput::Bytes(out.len() as u64));
    g.bench_function(&name, |b| {
        b.iter(|| {
            out.clear();
            write_bvh_to(&mut out, black_box(&clip)).unwrap();
        })
    });
    // An edited clip: quaternions converted back to Euler angles on the way out.
    let mut edited = clip.clone();
    edited.rotations_mut();
    g.bench_function(format!("{name}_from_quaternions"), |b| {
        b.iter(|| {
            out.clear();
            write_bvh_to(&mut out, black_box(&edited)).unwrap();
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
