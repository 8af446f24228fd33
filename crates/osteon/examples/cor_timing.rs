//! Skinning about optimized centres of rotation: the precomputation on generated
//! bodies of the walker of about 50k and 200k vertices (bone heat weights), and the
//! run-time kernel against LBS, DQS, LBS + delta mush and direct delta mush on the 50k
//! body, one thread (best of 20 calls each, a pose of the walk).
//!
//!     cargo run --release -p osteon --features parallel --example cor_timing

use osteon::glam::{Mat4, Vec3};
use osteon::rig::{body, heat_weights, BodyOptions, HeatOptions};
use osteon::skin::{
    centers_of_rotation, cor, dqs, lbs, CorOptions, CorPalette, DeltaMush, DirectDeltaMush,
    DqsPalette, MushScratch, NormalMode,
};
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
    let walker = osteon::builtin::walker();
    let skeleton = walker.skeleton();
    for resolution in [168usize, 336] {
        let mut mesh = body(
            skeleton,
            &BodyOptions {
                resolution,
                thickness: 1.0,
            },
        )
        .unwrap();
        mesh.compute_normals();
        let (w, _) = heat_weights(&mesh, skeleton, &HeatOptions::default()).unwrap();
        let t = Instant::now();
        let centers = centers_of_rotation(&mesh, &w, &CorOptions::default()).unwrap();
        let tc = t.elapsed().as_secs_f64();
        println!(
            "{:>7} vertices ({} influences): centres of rotation {:.2} s",
            mesh.num_vertices(),
            w.k(),
            tc
        );
        if resolution != 168 {
            continue;
        }
        // A pose of the walk: its palette against the rest pose.
        let mut model = vec![Mat4::IDENTITY; skeleton.len()];
        osteon::forward_kinematics(skeleton, walker.frame(40), &mut model).unwrap();
        let inverse_bind = osteon::skin::rest_inverse_bind(skeleton);
        let pal: Vec<Mat4> = model
            .iter()
            .zip(&inverse_bind)
            .map(|(m, b)| *m * *b)
            .collect();
        let v = mesh.num_vertices();
        let (mut p, mut n) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        let (mp, mn) = (&mesh.positions, &mesh.normals);
        let tl = best(|| lbs(&pal, &w, mp, mn, &mut p, &mut n, NormalMode::Rigid).unwrap());
        let dq = DqsPalette::new(&pal);
        let td = best(|| dqs(&dq, &w, mp, mn, &mut p, &mut n).unwrap());
        let cp = CorPalette::new(&pal);
        let tr = best(|| cor(&cp, &w, &centers, mp, mn, &mut p, &mut n).unwrap());
        let t = Instant::now();
        let mush = DeltaMush::new(&mesh, osteon::skin::delta_mush::ITERATIONS).unwrap();
        let tp = t.elapsed().as_secs_f64();
        let mut scratch = MushScratch::default();
        let tm = best(|| {
            lbs(&pal, &w, mp, &[], &mut p, &mut [], NormalMode::Rigid).unwrap();
            mush.apply(&mut p, &mut n, &mut scratch).unwrap();
        });
        let t = Instant::now();
        let direct = DirectDeltaMush::new(&mesh, &w, osteon::skin::delta_mush::ITERATIONS).unwrap();
        let tdp = t.elapsed().as_secs_f64();
        let tdd = best(|| direct.apply(&cp, mp, mn, &mut p, &mut n).unwrap());
        println!(
            "  one thread: LBS {:.3} ms, DQS {:.3} ms ({:.2}x), CoR {:.3} ms ({:.2}x LBS), delta mush {:.2} ms ({:.1}x LBS; precomputed in {:.3} s), direct delta mush {:.2} ms ({:.1}x LBS; precomputed in {:.2} s)",
            1e3 * tl,
            1e3 * td,
            td / tl,
            1e3 * tr,
            tr / tl,
            1e3 * tm,
            tm / tl,
            tp,
            1e3 * tdd,
            tdd / tl,
            tdp
        );
    }
}
