//! Bone heat weights on generated bodies of the walker (26 joints) of about 10k, 50k and
//! 200k vertices (the 10k body is twice as thick: at the walker's own thickness the
//! grid's floor, three cells across the thinnest bone, gives 25k): the time of each
//! phase of the solve (Laplacian, visibility, factorisation, solves).
//!
//!     cargo run --release --example heat_timing

use osteon::rig::{body, heat_weights, BodyOptions, HeatOptions};
use std::time::Instant;

fn main() {
    let walker = osteon::builtin::walker();
    for (thickness, resolution) in [(2.0f32, 40usize), (1.0, 168), (1.0, 336)] {
        let t = Instant::now();
        let mesh = body(
            walker.skeleton(),
            &BodyOptions {
                resolution,
                thickness,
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
