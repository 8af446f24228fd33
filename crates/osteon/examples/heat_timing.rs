//! Bone heat weights on generated bodies of the walker (resolutions 96, 200 and 320:
//! about 25k, 70k and 180k vertices): time of the whole solve (Laplacian, visibility, factorisation, solves).
//!
//!     cargo run --release --example heat_timing

use osteon::rig::{body, heat_weights, BodyOptions, HeatOptions};
use std::time::Instant;

fn main() {
    let walker = osteon::builtin::walker();
    for resolution in [96usize, 200, 320] {
        let t = Instant::now();
        let mesh = body(
            walker.skeleton(),
            &BodyOptions {
                resolution,
                thickness: 1.0,
            },
        )
        .unwrap();
        let tb = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (w, report) = heat_weights(&mesh, walker.skeleton(), &HeatOptions::default()).unwrap();
        let th = t.elapsed().as_secs_f64();
        let t = report.timings;
        println!(
            "{:>7} vertices: body {:.2} s, heat weights {:.2} s (Laplacian {:.2}, visibility {:.2}, factorisation {:.2}, solves {:.2}; {} joints, {} pieces, {} blind vertices, k = {})",
            mesh.num_vertices(),
            tb,
            th,
            t.laplacian,
            t.visibility,
            t.factorisation,
            t.solves,
            walker.num_joints(),
            report.pieces,
            report.blind_vertices,
            w.k()
        );
    }
}
