//! Free-form deformation's cost: 100k points through lattices of 1 to 4 cells a side
//! (one core, best of 20), beside LBS of the same points with 4 influences, which a
//! skinned lattice replaces.
//!
//!     cargo run --release -p osteon --example ffd_timing

use osteon::deform::Lattice;
use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{lbs, NormalMode, SkinWeights};
use std::time::Instant;

fn best(mut f: impl FnMut()) -> f64 {
    (0..20)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let n = 100_000;
    let mut s = 1u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let pts: Vec<Vec3> = (0..n).map(|_| Vec3::new(r(), r(), r())).collect();
    let mut out = vec![Vec3::ZERO; n];
    for d in 1..=4 {
        let l = Lattice::new(Vec3::ZERO, Vec3::ONE, [d, d, d]).unwrap();
        let e = l.embed(&pts);
        let control: Vec<Vec3> = l.rest_control().iter().map(|c| *c * 1.1).collect();
        let t = best(|| e.deform(&control, &mut out).unwrap());
        println!(
            "ffd {d}x{d}x{d} ({} control points): {:.2} ms, {:.0} M points/s",
            l.num_control(),
            t * 1e3,
            n as f64 / t / 1e6
        );
    }
    let joints = 30;
    let influences: Vec<Vec<(u32, f32)>> = (0..n)
        .map(|i| {
            (0..4)
                .map(|k| (((i * 7 + k * 5) % joints) as u32, 0.25))
                .collect()
        })
        .collect();
    let w = SkinWeights::from_influences(4, joints, influences).unwrap();
    let pal: Vec<Mat4> = (0..joints)
        .map(|j| {
            Mat4::from_rotation_translation(
                Quat::from_rotation_y(j as f32 * 0.1),
                Vec3::splat(0.01 * j as f32),
            )
        })
        .collect();
    let t = best(|| lbs(&pal, &w, &pts, &[], &mut out, &mut [], NormalMode::Rigid).unwrap());
    println!(
        "lbs, 4 influences, positions only: {:.2} ms, {:.0} M points/s",
        t * 1e3,
        n as f64 / t / 1e6
    );
}
