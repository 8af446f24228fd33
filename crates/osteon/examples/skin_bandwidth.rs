//! Skinning throughput against the memory-bandwidth bound, measured in one run:
//! a copy loop gives the machine's bandwidth, each kernel's bytes per vertex give its
//! bound, and LBS and DQS are timed (best of several runs) on 10k, 100k and 1M
//! vertices with 4 influences, positions and normals, on one thread and (with the
//! `parallel` feature) on all threads.
//!
//!     cargo run --release --example skin_bandwidth --features parallel

use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{dqs, lbs, DqsPalette, NormalMode, SkinWeights};
use std::time::Instant;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn best(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Bytes a vertex reads and writes: position and normal in (24), joints (4 x u16) and
/// weights (4 x f32) in (24), position and normal out (24).
const BYTES_PER_VERTEX: f64 = 72.0;

fn main() {
    // Copy bandwidth, counted as bytes read plus bytes written (as STREAM does).
    let n = 64 << 20;
    let src = vec![1u8; n];
    let mut dst = vec![0u8; n];
    let copy = best(5, || dst.copy_from_slice(std::hint::black_box(&src)));
    let bw = 2.0 * n as f64 / copy;
    println!(
        "copy bandwidth, one thread: {:.1} GB/s (read + write)",
        bw / 1e9
    );
    #[cfg(feature = "parallel")]
    let bw2 = {
        use rayon::prelude::*;
        let t = best(5, || {
            dst.par_chunks_mut(1 << 20)
                .zip(src.par_chunks(1 << 20))
                .for_each(|(d, s)| d.copy_from_slice(s));
        });
        let b = 2.0 * n as f64 / t;
        println!(
            "copy bandwidth, {} threads: {:.1} GB/s",
            rayon::current_num_threads(),
            b / 1e9
        );
        b
    };
    drop((src, dst));

    let mut rng = Rng(0x2545F4914F6CDD1D);
    let joints = 32;
    let palette: Vec<Mat4> = (0..joints)
        .map(|_| {
            let axis = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
            Mat4::from_rotation_translation(
                Quat::from_axis_angle(axis, rng.next() * 3.0),
                Vec3::new(rng.next(), rng.next(), rng.next()),
            )
        })
        .collect();
    let dq = DqsPalette::new(&palette);
    println!(
        "{:>9} {:>10} {:>14} {:>14} {:>9}",
        "vertices", "kernel", "threads", "M vertices/s", "of bound"
    );
    for v in [10_000usize, 100_000, 1_000_000] {
        let positions: Vec<Vec3> = (0..v)
            .map(|_| Vec3::new(rng.next(), rng.next(), rng.next()))
            .collect();
        let normals: Vec<Vec3> = (0..v)
            .map(|_| Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize())
            .collect();
        let weights = SkinWeights::from_influences(
            4,
            joints,
            (0..v).map(|_| {
                (0..4)
                    .map(|_| {
                        (
                            (rng.next() * joints as f32) as u32 % joints as u32,
                            rng.next() + 0.01,
                        )
                    })
                    .collect()
            }),
        )
        .unwrap();
        let (mut op, mut on) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        let runs = (20_000_000 / v).clamp(5, 200);
        let report = |name: &str, threads: &str, t: f64, bound: f64| {
            let rate = v as f64 / t;
            println!(
                "{v:>9} {name:>10} {threads:>14} {:>14.1} {:>8.0}%",
                rate / 1e6,
                100.0 * rate / bound
            );
        };
        let bound1 = bw / BYTES_PER_VERTEX;
        let t = best(runs, || {
            lbs(
                &palette,
                &weights,
                &positions,
                &normals,
                &mut op,
                &mut on,
                NormalMode::Cofactor,
            )
            .unwrap()
        });
        report("lbs", "1", t, bound1);
        let t = best(runs, || {
            lbs(
                &palette,
                &weights,
                &positions,
                &normals,
                &mut op,
                &mut on,
                NormalMode::Rigid,
            )
            .unwrap()
        });
        report("lbs rigid", "1", t, bound1);
        let t = best(runs, || {
            dqs(&dq, &weights, &positions, &normals, &mut op, &mut on).unwrap()
        });
        report("dqs", "1", t, bound1);
        #[cfg(feature = "parallel")]
        {
            let th = format!("{}", rayon::current_num_threads());
            let bound2 = bw2 / BYTES_PER_VERTEX;
            let t = best(runs, || {
                osteon::skin::lbs::lbs_parallel(
                    &palette,
                    &weights,
                    &positions,
                    &normals,
                    &mut op,
                    &mut on,
                    NormalMode::Cofactor,
                )
                .unwrap()
            });
            report("lbs", &th, t, bound2);
            let t = best(runs, || {
                osteon::skin::dqs::dqs_parallel(
                    &dq, &weights, &positions, &normals, &mut op, &mut on,
                )
                .unwrap()
            });
            report("dqs", &th, t, bound2);
        }
    }
}
