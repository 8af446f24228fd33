//! Blend shapes + skinning, the case: 52 sparse targets each moving 5 % of the
//! vertices (as a face rig has), every weight non-zero, on a 50k-vertex mesh skinned
//! by LBS with four influences, positions and normals, one core; best of 50 runs.
//!
//!     cargo run --release -p osteon --example morph_timing

use osteon::deform::{MorphTargets, SparseTarget};
use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{lbs, NormalMode, SkinWeights};
use std::time::Instant;

fn main() {
    let (n, targets, joints) = (50_000usize, 52usize, 60usize);
    let mut s = 7u64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let pos: Vec<Vec3> = (0..n).map(|_| Vec3::new(r(), r(), r())).collect();
    let nrm: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize())
        .collect();
    // Each target: a contiguous patch of 5 % of the vertices (a face region).
    let moved = n / 20;
    let sparse: Vec<SparseTarget> = (0..targets)
        .map(|t| {
            let start = (t * 977) % (n - moved);
            SparseTarget {
                vertices: (start as u32..(start + moved) as u32).collect(),
                positions: (0..moved)
                    .map(|_| Vec3::new(r(), r(), r()) * 0.01)
                    .collect(),
                normals: (0..moved)
                    .map(|_| Vec3::new(r(), r(), r()) * 0.01)
                    .collect(),
                tangents: Vec::new(),
            }
        })
        .collect();
    let m = MorphTargets::new(n, sparse).unwrap();
    let w: Vec<f32> = (0..targets).map(|_| 0.1 + r() * 0.9).collect();
    let infl: Vec<Vec<(u32, f32)>> = (0..n)
        .map(|i| {
            (0..4)
                .map(|k| (((i / 97 + k * 3) % joints) as u32, [0.4, 0.3, 0.2, 0.1][k]))
                .collect()
        })
        .collect();
    let sw = SkinWeights::from_influences(4, joints, infl).unwrap();
    let pal: Vec<Mat4> = (0..joints)
        .map(|j| {
            Mat4::from_rotation_translation(
                Quat::from_rotation_y(j as f32 * 0.05),
                Vec3::splat(0.01 * j as f32),
            )
        })
        .collect();
    let (mut mp, mut mn) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let (mut sp, mut sn) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let mut best = [f64::INFINITY; 3];
    for _ in 0..50 {
        let t0 = Instant::now();
        m.morph(&w, &pos, &nrm, &mut mp, &mut mn).unwrap();
        let t1 = Instant::now();
        lbs(&pal, &sw, &mp, &mn, &mut sp, &mut sn, NormalMode::Rigid).unwrap();
        let t2 = Instant::now();
        best[0] = best[0].min((t1 - t0).as_secs_f64());
        best[1] = best[1].min((t2 - t1).as_secs_f64());
        best[2] = best[2].min((t2 - t0).as_secs_f64());
    }
    println!(
        "{targets} targets x {moved} vertices on {n} vertices: morph {:.3} ms, LBS {:.3} ms, morph + LBS {:.3} ms (goal 1 ms)",
        best[0] * 1e3,
        best[1] * 1e3,
        best[2] * 1e3
    );
}
