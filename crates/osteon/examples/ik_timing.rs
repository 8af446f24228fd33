//! IK solves per second on one core, the workload of three.js's CCDIKSolver in
//! `bench/peers/ik_three.mjs`: a chain of 10 unit bones along X, tolerance 0.01, at most
//! 100 iterations, the chain reset straight before each solve; targets near (0.5 to 5
//! from the root) and far (5 to 9.5), drawn by the same generator (mulberry32) as the
//! three.js side. Also two-bone IK on random two-bone chains. One line a measurement:
//! `RESULT name solves_per_s success_percent`.
//!
//!     cargo run --release -p osteon --example ik_timing [SOLVES] [BVH]
//!
//! With a BVH file (a humanoid with LeftHand, RightHand and Head), also damped least
//! squares and FABRIK on the tree with those three effectors, targets from the file's
//! other frames.

use osteon::glam::{Quat, Vec3};
use osteon::ik::two_bone::{positions, TwoBoneOptions};
use osteon::ik::{Base, Chain, ChainSolver, Method, SolveOptions};
use osteon::{JointDef, Skeleton};
use std::hint::black_box;
use std::time::Instant;

/// mulberry32, as in ik_three.mjs.
struct Mulberry(u32);
impl Mulberry {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x6D2B79F5);
        let mut t = self.0;
        t = (t ^ (t >> 15)).wrapping_mul(t | 1);
        t ^= t.wrapping_add((t ^ (t >> 7)).wrapping_mul(t | 61));
        ((t ^ (t >> 14)) as f64 / 4294967296.0) as f32
    }
}

/// Targets at distances `lo..hi` from the origin, in directions uniform on the sphere.
pub fn targets(seed: u32, n: usize, lo: f32, hi: f32) -> Vec<Vec3> {
    let mut r = Mulberry(seed);
    (0..n)
        .map(|_| {
            let z = 2.0 * r.next() - 1.0;
            let a = std::f32::consts::TAU * r.next();
            let s = (1.0 - z * z).max(0.0).sqrt();
            let d = lo + (hi - lo) * r.next();
            Vec3::new(s * a.cos(), z, s * a.sin()) * d
        })
        .collect()
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20_000);
    let mut defs = vec![JointDef::new("j0", None, Vec3::ZERO)];
    for k in 1..=10 {
        defs.push(JointDef::new(format!("j{k}"), Some(k - 1), Vec3::X));
    }
    let sk = Skeleton::new(defs).unwrap();
    let chain = Chain::new(&sk, 0, 10).unwrap();
    let mut solver = ChainSolver::new(&sk, chain, None).unwrap();
    let base = Base {
        rotation: Quat::IDENTITY,
        position: Vec3::ZERO,
        translation: Vec3::ZERO,
    };
    let mut local = vec![Quat::IDENTITY; 11];
    for (set, seed, lo, hi) in [("near", 1u32, 0.5f32, 5.0f32), ("far", 2, 5.0, 9.5)] {
        let ts = targets(seed, n, lo, hi);
        for method in [Method::Fabrik, Method::Ccd, Method::Dls] {
            let o = SolveOptions {
                method,
                tolerance: 0.01,
                iterations: 100,
                ..Default::default()
            };
            let mut ok = 0usize;
            // Best of three passes over the targets.
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                ok = 0;
                let t = Instant::now();
                for &target in &ts {
                    local.fill(Quat::IDENTITY);
                    let s = solver.solve_local(&base, &mut local, target, &o).unwrap();
                    ok += usize::from(s.converged);
                    black_box(&local);
                }
                best = best.min(t.elapsed().as_secs_f64());
            }
            println!(
                "RESULT {:?}_{set} {:.0} {:.2}",
                method,
                n as f64 / best,
                100.0 * ok as f64 / n as f64
            );
        }
    }
    // FABRIK in batches (solve_many: eight targets at a time in lanes), one core:
    // batches of 256 targets, below solve_many's threshold for going parallel.
    for (set, seed, lo, hi) in [("near", 1u32, 0.5f32, 5.0f32), ("far", 2, 5.0, 9.5)] {
        let ts = targets(seed, n, lo, hi);
        let o = SolveOptions {
            method: Method::Fabrik,
            tolerance: 0.01,
            iterations: 100,
            ..Default::default()
        };
        let start = vec![Quat::IDENTITY; 11];
        let mut out = vec![Quat::IDENTITY; 11 * 256];
        let mut sols = vec![
            osteon::ik::Solution {
                error: 0.0,
                iterations: 0,
                converged: false
            };
            256
        ];
        let (mut best, mut ok) = (f64::INFINITY, 0);
        for _ in 0..3 {
            ok = 0;
            let t = Instant::now();
            for chunk in ts.chunks(256) {
                let m = chunk.len();
                osteon::ik::solve_many(
                    &solver,
                    &base,
                    &start,
                    chunk,
                    &o,
                    &mut out[..11 * m],
                    &mut sols[..m],
                )
                .unwrap();
                ok += sols[..m].iter().filter(|s| s.converged).count();
                black_box(&out);
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "RESULT Fabrik_batch_{set} {:.0} {:.2}",
            n as f64 / best,
            100.0 * ok as f64 / n as f64
        );
    }
    // Two-bone: the closed form on random chains and targets.
    let mut r = Mulberry(3);
    let cases: Vec<(Vec3, Vec3, f32, f32, Vec3)> = (0..n)
        .map(|_| {
            let v = |r: &mut Mulberry| Vec3::new(r.next() - 0.5, r.next() - 0.5, r.next() - 0.5);
            (
                v(&mut r),
                v(&mut r),
                0.3 + r.next(),
                0.3 + r.next(),
                v(&mut r) * 2.0,
            )
        })
        .collect();
    let o = TwoBoneOptions {
        pole: None,
        softness: 0.0,
    };
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for &(a, b, l1, l2, target) in &cases {
            black_box(positions(a, b, l1, l2, target, &o));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("RESULT two_bone_closed_form {:.0} 100.00", n as f64 / best);
    // Two-bone on a chain: rotations out (the leg of a pose).
    let leg = Skeleton::new(vec![
        JointDef::new("hip", None, Vec3::ZERO),
        JointDef::new("knee", Some(0), Vec3::new(0.0, -1.0, 0.05)),
        JointDef::new("ankle", Some(1), Vec3::new(0.0, -1.0, -0.05)),
    ])
    .unwrap();
    let mut solver = ChainSolver::new(&leg, Chain::new(&leg, 0, 2).unwrap(), None).unwrap();
    let ts = targets(4, n, 0.2, 1.9);
    let o = SolveOptions {
        method: Method::TwoBone,
        tolerance: 1e-4,
        iterations: 1,
        ..Default::default()
    };
    let mut local = vec![Quat::IDENTITY; 3];
    let (mut best, mut ok) = (f64::INFINITY, 0);
    for _ in 0..5 {
        ok = 0;
        let t = Instant::now();
        for &target in &ts {
            local.fill(Quat::IDENTITY);
            ok += usize::from(
                solver
                    .solve_local(&base, &mut local, target, &o)
                    .unwrap()
                    .converged,
            );
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "RESULT two_bone_chain {:.0} {:.2}",
        n as f64 / best,
        100.0 * ok as f64 / n as f64
    );
    if let Some(path) = std::env::args().nth(2) {
        three_effectors(&path, n / 20);
    }
}

/// Damped least squares with three effectors (both hands and the head) on a captured
/// skeleton, targets from its other frames: the humanoid case.
fn three_effectors(path: &str, n: usize) {
    use osteon::ik::multi::{EffectorTarget, MultiSolver};
    use osteon::ik::Solution;
    let clip = osteon::io::bvh::read_bvh(path).expect("a BVH file").clip;
    let sk = clip.skeleton();
    let names = ["LeftHand", "RightHand", "Head"];
    let Some(tips) = names.iter().map(|n| sk.find(n)).collect::<Option<Vec<_>>>() else {
        eprintln!("{path}: no LeftHand, RightHand and Head");
        return;
    };
    let root = sk.roots().next().unwrap();
    let mut solver = MultiSolver::new(sk, root, &tips, None).unwrap();
    let pose_of = |f: usize| osteon::Pose {
        rotations: clip.frame(f).rotations.to_vec(),
        translations: clip.frame(f).translations.to_vec(),
        scales: Vec::new(),
    };
    let start = pose_of(0);
    let targets: Vec<Vec<EffectorTarget>> = (0..n)
        .map(|k| {
            let f = 1 + (k * 7919) % (clip.num_frames() - 1);
            let p = pose_of(f);
            let shift = start.translations[root] - p.translations[root];
            tips.iter()
                .map(|&t| EffectorTarget::at(osteon::ik::joint_position(sk, &p, t) + shift))
                .collect()
        })
        .collect();
    let mut sols = [Solution {
        error: 0.0,
        iterations: 0,
        converged: false,
    }; 3];
    for method in [Method::Dls, Method::Fabrik] {
        let o = SolveOptions {
            method,
            tolerance: 0.01,
            iterations: 100,
            ..Default::default()
        };
        let (mut best, mut ok) = (f64::INFINITY, 0);
        for _ in 0..3 {
            ok = 0;
            let t = Instant::now();
            for ts in &targets {
                let mut p = start.clone();
                solver.solve(sk, &mut p, ts, &o, &mut sols).unwrap();
                ok += usize::from(sols.iter().all(|s| s.converged));
                black_box(&p);
            }
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "RESULT {}_three_effectors_{}_joints {:.0} {:.2}",
            format!("{method:?}").to_lowercase(),
            sk.len(),
            n as f64 / best,
            100.0 * ok as f64 / n as f64
        );
    }
}
