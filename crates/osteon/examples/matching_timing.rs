//! Motion-matching query cost against database size, on one core. The database: the
//! games105 clips (walk, walk and turn, run, idle, mirrored too) at 60 fps, repeated
//! with small perturbations (every joint of every copy turned by a random 0.03 rad,
//! and a further 0.01 rad a frame) until it has the rows asked. The queries: those a
//! character steered on that database makes (random asked velocities, standing,
//! walking and running, changed every 1.5 s; one search every 0.1 s). One line a size:
//! `RESULT rows us_pruned us_within_going_on us_brute share_of_rows_compared`, the
//! second the controller's own search (only rows better than going on in the clip).
//!
//!     cargo run --release -p osteon --example matching_timing [ROWS...]

use osteon::glam::{Quat, Vec3};
use osteon::motion::controller::{Controller, ControllerOptions, Steer};
use osteon::motion::search::SearchScratch;
use osteon::motion::{MatchingDatabase, MatchingOptions};
use std::hint::black_box;
use std::time::Instant;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn turn(&mut self, angle: f32) -> Quat {
        let axis = Vec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5);
        Quat::from_axis_angle(
            axis.normalize_or(Vec3::X),
            angle * (self.next() * 2.0 - 1.0),
        )
    }
}

/// The queries a character steered on `db` makes: random asked velocities (standing,
/// walking, running), changed every 1.5 s; a search every 0.1 s.
fn controller_queries(db: &MatchingDatabase, rng: &mut Rng) -> Vec<([f32; 27], f32)> {
    let mut ctl = Controller::new(db, ControllerOptions::default());
    let n = db.clips[0].num_joints();
    let (mut r, mut t) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n]);
    let mut queries = Vec::new();
    let mut steer = Steer::default();
    for f in 0..6000 {
        if f % 90 == 0 {
            let speed = [0.0, 1.3, 1.3, 3.5][(rng.next() * 4.0) as usize % 4];
            let a = rng.next() * std::f32::consts::TAU;
            steer.velocity = Vec3::new(a.sin(), 0.0, a.cos()) * speed;
        }
        ctl.step(db, &steer, &mut r, &mut t);
        if f % 6 == 0 {
            let (q, limit) = ctl.last_search();
            queries.push((*q, limit));
        }
    }
    queries
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![10_000, 50_000, 100_000, 500_000]
    } else {
        sizes
    };
    let dir = std::path::PathBuf::from(
        std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into()),
    );
    let names = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"];
    let clips: Vec<osteon::Clip> = names
        .iter()
        .map(|n| {
            osteon::io::bvh::read_bvh(dir.join(format!("bvh/games105_{n}.bvh")))
                .expect("the games105 clips under OSTEON_DATA")
                .clip
        })
        .collect();
    let o = MatchingOptions {
        mirror: true,
        ..MatchingOptions::default()
    };
    let small = MatchingDatabase::new(&clips, &o).unwrap();
    let mut rng = Rng(0x9E3779B97F4A7C15);

    println!(
        "# queries: those of a character steered on each database; the base database has {} rows",
        small.len()
    );

    // The source clips at 60 fps, once, then perturbed copies.
    let base: Vec<osteon::Clip> = small.clips.clone();
    let plain = MatchingOptions {
        fps: None,
        ..MatchingOptions::default()
    };
    for &rows in &sizes {
        let mut copies = Vec::new();
        let mut have = 0;
        while have < rows {
            for c in &base {
                let j = c.num_joints();
                let offset: Vec<Quat> = (0..j).map(|_| rng.turn(0.03)).collect();
                let mut rot = c.rotations().to_vec();
                for (i, q) in rot.iter_mut().enumerate() {
                    *q = (offset[i % j] * rng.turn(0.01) * *q).normalize();
                }
                let copy = osteon::Clip::new(
                    c.skeleton().clone(),
                    c.frame_time(),
                    rot,
                    c.translations().to_vec(),
                )
                .unwrap();
                have += copy.num_frames() - plain.margin;
                copies.push(copy);
            }
        }
        let built = Instant::now();
        let db = MatchingDatabase::new(&copies, &plain).unwrap();
        let build_s = built.elapsed().as_secs_f64();
        let queries = controller_queries(&db, &mut rng);
        let mut scratch = SearchScratch::default();
        let mut found = Vec::with_capacity(1);
        let time = |f: &mut dyn FnMut(&[f32; 27], f32)| {
            let start = Instant::now();
            let mut rounds = 0;
            while rounds == 0 || start.elapsed().as_secs_f64() < 0.3 {
                for (q, limit) in &queries {
                    f(q, *limit);
                }
                rounds += 1;
            }
            start.elapsed().as_secs_f64() * 1e6 / (rounds * queries.len()) as f64
        };
        let (mut agree, mut agree_within) = (0, 0);
        let mut brute = Vec::with_capacity(1);
        for (q, limit) in &queries {
            db.index.nearest(q, 1, &mut scratch, &mut found);
            db.index.nearest_brute(q, 1, &mut scratch, &mut brute);
            agree += usize::from(found == brute);
            // Within the limit: the same row when it is nearer, nothing otherwise.
            let mut within = Vec::new();
            db.index
                .nearest_within(q, 1, *limit, &mut SearchScratch::default(), &mut within);
            agree_within +=
                usize::from(within == brute || (within.is_empty() && brute[0].0 >= *limit));
        }
        let rows_compared =
            scratch.leaves as f64 * osteon::motion::search::LEAF as f64 / queries.len() as f64;
        let pruned = time(&mut |q, _| {
            db.index.nearest(q, 1, &mut scratch, &mut found);
            black_box(&found);
        });
        let seeded = time(&mut |q, limit| {
            db.index
                .nearest_within(q, 1, limit, &mut scratch, &mut found);
            black_box(&found);
        });
        let scan = time(&mut |q, _| {
            db.index.nearest_brute(q, 1, &mut scratch, &mut brute);
            black_box(&brute);
        });
        println!(
            "RESULT {} {pruned:.2} {seeded:.2} {scan:.1} {:.4} agree {agree}/{} {agree_within}/{} (build {build_s:.2} s)",
            db.len(),
            rows_compared / db.len() as f64,
            queries.len(),
            queries.len()
        );
    }
}
