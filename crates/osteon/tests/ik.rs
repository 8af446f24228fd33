//! Inverse kinematics against independent computations: the two-bone closed form
//! checked by its own geometry (bone lengths, the target reached, the bend plane),
//! targets taken from other frames of real captures (reachable by construction:
//! FABRIK must reach 99.9 % of them, CCD 99 %), unreachable targets against the
//! fully extended chain, limits never broken, and a million random degenerate chains
//! that must give finite rotations or an error, never NaN or a panic.

mod common;

use osteon::glam::{Quat, Vec3};
use osteon::ik::two_bone::{positions, TwoBoneOptions};
use osteon::ik::{joint_position, Chain, ChainSolver, JointLimit, Limits, Method, SolveOptions};
use osteon::{JointDef, Pose, Skeleton};

use common::Rng;

#[test]
fn two_bone_closed_form_keeps_lengths_reaches_and_bends_towards_the_pole() {
    let mut r = Rng(7);
    for _ in 0..10_000 {
        let (a, b) = (r.vec(1.0), r.vec(1.0));
        let (l1, l2) = (0.1 + r.next(), 0.1 + r.next());
        let target = a + r.vec(1.5);
        let pole = a + r.vec(2.0);
        let o = TwoBoneOptions {
            pole: Some(pole),
            softness: 0.0,
        };
        let (mid, tip) = positions(a, b, l1, l2, target, &o).unwrap();
        assert!((mid.distance(a) - l1).abs() < 1e-4 * (l1 + l2));
        assert!((tip.distance(mid) - l2).abs() < 1e-4 * (l1 + l2));
        let d = target.distance(a);
        if d <= l1 + l2 && d >= (l1 - l2).abs() {
            assert!(tip.distance(target) < 1e-4 * (l1 + l2), "{tip} {target}");
            // The middle joint lies on the pole's side of the line a-target.
            let u = (target - a).normalize();
            let off = |p: Vec3| (p - a) - u * (p - a).dot(u);
            assert!(off(mid).dot(off(pole)) >= -1e-5);
        } else if d > l1 + l2 {
            // Fully extended, pointing at the target.
            let u = (target - a).normalize();
            assert!(tip.distance(a + u * (l1 + l2)) < 1e-4 * (l1 + l2));
        }
    }
    // Softness: short of a target at full reach, and smooth in d.
    let o = TwoBoneOptions {
        pole: None,
        softness: 0.2,
    };
    let (_, tip) = positions(
        Vec3::ZERO,
        Vec3::new(0.0, 1.0, 0.5),
        1.0,
        1.0,
        Vec3::new(0.0, 2.0, 0.0),
        &o,
    )
    .unwrap();
    assert!(tip.y < 2.0 && tip.y > 1.8, "{tip}");
}

/// The walker's left leg: hip, knee, ankle.
fn walker_leg() -> (Skeleton, Pose, Chain) {
    let clip = osteon::builtin::walker();
    let sk = clip.skeleton().clone();
    let hip = sk.find("LeftUpLeg").unwrap();
    let ankle = sk.find("LeftFoot").unwrap();
    let chain = Chain::new(&sk, hip, ankle).unwrap();
    let mut pose = Pose::rest(&sk);
    pose.rotations.copy_from_slice(clip.frame(10).rotations);
    pose.translations
        .copy_from_slice(clip.frame(10).translations);
    (sk, pose, chain)
}

#[test]
fn every_solver_puts_the_walkers_foot_on_a_reachable_target() {
    let (sk, pose, chain) = walker_leg();
    let tip = chain.tip();
    let start = joint_position(&sk, &pose, tip);
    for method in [Method::TwoBone, Method::Fabrik, Method::Ccd, Method::Dls] {
        let mut solver = ChainSolver::new(&sk, chain.clone(), None).unwrap();
        let mut p = pose.clone();
        let target = start + Vec3::new(5.0, 8.0, -4.0);
        let s = solver
            .solve(
                &sk,
                &mut p,
                target,
                &SolveOptions {
                    method,
                    tolerance: 1e-3,
                    iterations: 200,
                    ..Default::default()
                },
            )
            .unwrap();
        let got = joint_position(&sk, &p, tip);
        assert!(
            got.distance(target) < 2e-3,
            "{method:?}: {got} for {target} ({s:?})"
        );
        // Only the chain's joints changed.
        for j in 0..sk.len() {
            if !chain.joints()[..2].contains(&j) {
                assert_eq!(
                    p.rotations[j], pose.rotations[j],
                    "{method:?} moved joint {j}"
                );
            }
        }
    }
}

/// Chains of the real captures: three bones up from each end site whose joints carry
/// no position channels (so that their bones keep the rest lengths in every frame).
fn real_chains(sk: &Skeleton) -> Vec<Chain> {
    let mut out = Vec::new();
    for tip in 0..sk.len() {
        if !sk.is_end_site(tip) {
            continue;
        }
        let mut root = tip;
        for _ in 0..3 {
            root = match sk.parent(root) {
                Some(p) => p,
                None => break,
            };
        }
        let Ok(c) = Chain::new(sk, root, tip) else {
            continue;
        };
        if c.joints().len() == 4 && c.joints()[1..].iter().all(|&j| sk.dof(j).1 == 0) {
            out.push(c);
        }
    }
    out
}

#[test]
fn targets_from_other_frames_of_real_captures_are_reached() {
    let files = common::real_bvh_files();
    let (mut tried, mut fabrik_ok, mut ccd_ok, mut dls_ok) = (0usize, 0usize, 0usize, 0usize);
    for path in &files {
        let clip = osteon::io::bvh::read_bvh(path).unwrap().clip;
        let sk = clip.skeleton();
        let frame = |f: usize| Pose {
            rotations: clip.frame(f).rotations.to_vec(),
            translations: clip.frame(f).translations.to_vec(),
            scales: Vec::new(),
        };
        let start = frame(0);
        for chain in real_chains(sk) {
            let mut solver = ChainSolver::new(sk, chain.clone(), None).unwrap();
            let reach: f32 = chain.joints()[1..]
                .iter()
                .map(|&j| sk.rest()[j].translation.length())
                .sum();
            let base0 = solver.base(sk, &start);
            for f in (1..clip.num_frames()).step_by(7) {
                // The tip of frame f, in frame f's base, put in frame 0's base.
                let pf = frame(f);
                let bf = solver.base(sk, &pf);
                let tip_f = joint_position(sk, &pf, chain.tip());
                let rel = bf.rotation.inverse() * (tip_f - bf.position);
                let target = base0.position
                    + base0.rotation * rel
                    + base0.rotation
                        * (start.translations[chain.joints()[0]]
                            - pf.translations[chain.joints()[0]]);
                tried += 1;
                for (method, ok) in [
                    (Method::Fabrik, &mut fabrik_ok),
                    (Method::Ccd, &mut ccd_ok),
                    (Method::Dls, &mut dls_ok),
                ] {
                    let mut p = start.clone();
                    let o = SolveOptions {
                        method,
                        tolerance: 1e-4 * reach,
                        iterations: 100,
                        ..Default::default()
                    };
                    let s = solver.solve(sk, &mut p, target, &o).unwrap();
                    let got = joint_position(sk, &p, chain.tip());
                    assert!(s.error.is_finite());
                    if got.distance(target) <= 1e-4 * reach * 1.01 {
                        *ok += 1;
                    } else if std::env::var("IK_DEBUG").is_ok() {
                        let root = joint_position(sk, &start, chain.joints()[0]);
                        eprintln!("{method:?} {} f{f}: err {} (tol {}) its {} solver err {} dist/reach {}", path.display(), got.distance(target), 1e-4*reach, s.iterations, s.error, root.distance(target)/reach);
                    }
                }
            }
        }
    }
    assert!(tried > 1000, "{tried} targets");
    eprintln!("{tried} targets: FABRIK reached {fabrik_ok}, CCD {ccd_ok}, DLS {dls_ok}");
    assert!(
        fabrik_ok as f64 >= 0.999 * tried as f64,
        "FABRIK {fabrik_ok} of {tried}"
    );
    assert!(
        dls_ok as f64 >= 0.999 * tried as f64,
        "DLS {dls_ok} of {tried}"
    );
    assert!(
        ccd_ok as f64 >= 0.99 * tried as f64,
        "CCD {ccd_ok} of {tried}"
    );
}

/// A straight chain of `n` unit bones along X from the origin.
fn unit_chain(n: usize) -> Skeleton {
    let mut defs = vec![JointDef::new("j0", None, Vec3::ZERO)];
    for k in 1..=n {
        defs.push(JointDef::new(format!("j{k}"), Some(k - 1), Vec3::X));
    }
    Skeleton::new(defs).unwrap()
}

#[test]
fn unreachable_targets_get_the_fully_extended_chain_pointing_at_them() {
    let sk = unit_chain(10);
    let chain = Chain::new(&sk, 0, 10).unwrap();
    let mut r = Rng(3);
    for method in [Method::Fabrik, Method::Ccd, Method::Dls] {
        let mut solver = ChainSolver::new(&sk, chain.clone(), None).unwrap();
        for _ in 0..200 {
            let dir = r.vec(1.0).normalize();
            let target = dir * (10.5 + 5.0 * r.next());
            let mut p = Pose::rest(&sk);
            solver
                .solve(
                    &sk,
                    &mut p,
                    target,
                    &SolveOptions {
                        method,
                        ..Default::default()
                    },
                )
                .unwrap();
            for k in 1..=10 {
                let at = joint_position(&sk, &p, k);
                let want = dir * k as f32;
                let tol = 1e-3 * k as f32;
                assert!(
                    at.distance(want) < tol,
                    "{method:?} joint {k}: {at} vs {want}"
                );
            }
        }
    }
}

#[test]
fn limits_are_never_broken() {
    // The lecture's arm: one Z rotation channel a joint, hinges about Z; ranges from
    // its clip.
    let b = osteon::io::bvh::read_bvh(common::test_file("lecture_arm.bvh")).unwrap();
    let sk = b.clip.skeleton().clone();
    let hinges = Limits::from_skeleton(&sk);
    let learned = Limits::from_clip(&b.clip);
    let tip = (0..sk.len()).rev().find(|&j| sk.is_end_site(j)).unwrap();
    let root = sk.roots().next().unwrap();
    let chain = Chain::new(&sk, root, tip).unwrap();
    let mut r = Rng(11);
    for limits in [&hinges, &learned] {
        for method in [Method::Fabrik, Method::Ccd, Method::Dls] {
            let mut solver = ChainSolver::new(&sk, chain.clone(), Some(limits)).unwrap();
            for _ in 0..300 {
                let mut p = Pose::rest(&sk);
                let target = r.vec(120.0);
                solver
                    .solve(
                        &sk,
                        &mut p,
                        target,
                        &SolveOptions {
                            method,
                            ..Default::default()
                        },
                    )
                    .unwrap();
                for &j in chain.joints() {
                    let q = sk.rest()[j].rotation.inverse() * p.rotations[j];
                    assert!(
                        q.x.abs() < 1e-5 && q.y.abs() < 1e-5,
                        "{method:?}: joint {j} turned off its hinge: {q}"
                    );
                    if let JointLimit::Hinge { min, max, .. } = limits.joint(j) {
                        let a = 2.0 * q.z.atan2(q.w);
                        let a = if a > std::f32::consts::PI {
                            a - 2.0 * std::f32::consts::PI
                        } else {
                            a
                        };
                        assert!(
                            a >= min - 1e-4 && a <= max + 1e-4,
                            "joint {j} at {a} outside {min}..{max}"
                        );
                    }
                }
            }
        }
    }
    // A cone: the swing stays inside it whatever is asked.
    let cone = JointLimit::Cone {
        axis: Vec3::X,
        swing: 0.5,
        twist_min: -0.2,
        twist_max: 0.3,
    };
    for _ in 0..10_000 {
        let q = Quat::from_axis_angle(r.vec(1.0).normalize_or(Vec3::Y), 6.0 * r.next());
        let c = cone.clamp(Quat::IDENTITY, q);
        let swung = c * Vec3::X;
        assert!(swung.angle_between(Vec3::X) <= 0.5 + 1e-4);
        assert!(cone.holds(Quat::IDENTITY, c, 1e-3));
    }
}

#[test]
fn a_million_random_degenerate_chains_never_give_nan() {
    let mut r = Rng(99);
    let mut solved = 0;
    for case in 0..1_000_000 {
        // Chains of 2 to 5 joints whose bones may be of zero length or collinear, and
        // targets anywhere: at the root, far, on the chain, NaN now and then.
        let n = 2 + (r.next() * 4.0) as usize;
        let mut defs = vec![JointDef::new("j0", None, Vec3::ZERO)];
        for k in 1..n {
            let off = match (r.next() * 4.0) as u32 {
                0 => Vec3::ZERO,
                1 => Vec3::X,
                _ => r.vec(1.0),
            };
            defs.push(JointDef::new(format!("j{k}"), Some(k - 1), off));
        }
        let sk = Skeleton::new(defs).unwrap();
        let chain = Chain::new(&sk, 0, n - 1).unwrap();
        let Ok(mut solver) = ChainSolver::new(&sk, chain, None) else {
            continue;
        };
        let target = match case % 7 {
            0 => Vec3::ZERO,
            1 => Vec3::new(f32::NAN, 0.0, 0.0),
            2 => Vec3::X * 1e6,
            _ => r.vec(3.0),
        };
        let method = [Method::Fabrik, Method::Ccd, Method::TwoBone, Method::Dls][case % 4];
        let mut p = Pose::rest(&sk);
        let o = SolveOptions {
            method,
            tolerance: 1e-3,
            iterations: 8,
            ..Default::default()
        };
        if let Ok(s) = solver.solve(&sk, &mut p, target, &o) {
            solved += 1;
            assert!(s.error.is_finite() || !target.is_finite());
            assert!(
                p.rotations
                    .iter()
                    .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-3),
                "case {case}: {:?}",
                p.rotations
            );
        }
    }
    assert!(solved > 500_000, "{solved}");
}

/// A real walk whose root goes 15 % too far each step (as a retargeted clip does):
/// the feet skate.
fn skating(path: &std::path::Path) -> osteon::Clip {
    let clip = osteon::io::bvh::read_bvh(path).unwrap().clip;
    let j = clip.num_joints();
    let root = clip.skeleton().roots().next().unwrap();
    let mut c = clip.clone();
    let t0 = clip.frame(0).translations[root];
    let frames = c.num_frames();
    let t = c.translations_mut();
    for f in 0..frames {
        let p = &mut t[f * j + root];
        p.x = t0.x + 1.15 * (p.x - t0.x);
        p.z = t0.z + 1.15 * (p.z - t0.z);
    }
    c
}

#[test]
fn footlock_pins_the_feet_of_a_skating_walk() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    for (file, min_contacts) in [("games105_walk_forward.bvh", 2), ("cmu_01_03.bvh", 20)] {
        let clip = skating(&dir.join("bvh").join(file));
        let sk = clip.skeleton();
        let feet = osteon::ik::footlock::find_feet(sk);
        assert_eq!(feet.len(), 2, "{file}: feet {feet:?}");
        let (out, contacts) =
            osteon::ik::footlock::footlock(&clip, None, &Default::default()).unwrap();
        assert!(
            contacts.len() >= min_contacts,
            "{file}: {} contacts",
            contacts.len()
        );
        let before: f32 = contacts.iter().map(|c| c.sliding_before).sum();
        let after: f32 = contacts.iter().map(|c| c.sliding_after).sum();
        eprintln!(
            "{file}: {} contacts, sliding {before:.4} -> {after:.4}",
            contacts.len()
        );
        assert!(after < 0.2 * before, "{file}: sliding {before} -> {after}");
        // Only the legs' joints changed (hip, knee, foot of each).
        let legs: Vec<usize> = feet
            .iter()
            .flat_map(|&f| {
                let k = sk.parent(f).unwrap();
                [f, k, sk.parent(k).unwrap()]
            })
            .collect();
        for f in 0..clip.num_frames() {
            for jj in 0..sk.len() {
                if !legs.contains(&jj) {
                    assert_eq!(
                        out.frame(f).rotations[jj],
                        clip.frame(f).rotations[jj],
                        "{file}: joint {jj} changed"
                    );
                }
            }
        }
        // The clip still reads the same way (lengths kept: translations untouched).
        assert_eq!(out.translations(), clip.translations());
    }
}

/// The model rotation of joint `j` in `pose` (an f64-free walk up its ancestors).
fn joint_rotation(sk: &Skeleton, pose: &Pose, mut j: usize) -> Quat {
    let mut q = pose.rotations[j];
    while let Some(p) = sk.parent(j) {
        q = pose.rotations[p] * q;
        j = p;
    }
    q.normalize()
}

/// Both hands and the head of CMU 01_03 put where another frame has them: by damped
/// least squares, by FABRIK on the tree, and by damped least squares with the hands'
/// orientations too.
#[test]
fn several_effectors_reach_hands_and_head_from_other_frames() {
    use osteon::ik::multi::{EffectorTarget, MultiSolver};
    use osteon::ik::Solution;
    let Some(dir) = common::shared_data() else {
        return;
    };
    let clip = osteon::io::bvh::read_bvh(dir.join("bvh/cmu_01_03.bvh"))
        .unwrap()
        .clip;
    let sk = clip.skeleton();
    let tips: Vec<usize> = ["LeftHand", "RightHand", "Head"]
        .iter()
        .map(|n| sk.find(n).unwrap())
        .collect();
    let root = sk.roots().next().unwrap();
    let mut solver = MultiSolver::new(sk, root, &tips, None).unwrap();
    let frame = |f: usize| Pose {
        rotations: clip.frame(f).rotations.to_vec(),
        translations: clip.frame(f).translations.to_vec(),
        scales: Vec::new(),
    };
    let start = frame(0);
    let size = 60.0f32;
    let tol = 1e-3 * size;
    for (method, oriented) in [
        (Method::Dls, false),
        (Method::Fabrik, false),
        (Method::Dls, true),
    ] {
        let (mut tried, mut ok) = (0, 0);
        let mut sols = [Solution {
            error: 0.0,
            iterations: 0,
            converged: false,
        }; 3];
        for f in (1..clip.num_frames()).step_by(45) {
            let pf = frame(f);
            // Frame f's hands and head, moved with its root to frame 0's root position.
            let shift = start.translations[root] - pf.translations[root];
            let targets: Vec<EffectorTarget> = tips
                .iter()
                .enumerate()
                .map(|(i, &t)| EffectorTarget {
                    position: joint_position(sk, &pf, t) + shift,
                    orientation: (oriented && i < 2).then(|| joint_rotation(sk, &pf, t)),
                    weight: 1.0,
                })
                .collect();
            let mut p = start.clone();
            let o = SolveOptions {
                method,
                tolerance: tol,
                iterations: 200,
                ..Default::default()
            };
            solver.solve(sk, &mut p, &targets, &o, &mut sols).unwrap();
            tried += 1;
            // Checked by the test's own forward kinematics: positions within the
            // tolerance, orientations within tolerance / size radians.
            let reached = tips.iter().zip(&targets).all(|(&t, g)| {
                joint_position(sk, &p, t).distance(g.position) <= 1.01 * tol
                    && g.orientation.is_none_or(|q| {
                        let d = (q * joint_rotation(sk, &p, t).inverse()).normalize();
                        2.0 * d.w.abs().min(1.0).acos() <= 1.01 * tol / solver.reach()
                    })
            });
            ok += usize::from(reached);
            assert_eq!(reached, sols.iter().all(|s| s.converged), "frame {f}");
            assert!(p.rotations.iter().all(|q| q.is_finite()));
            assert_eq!(p.translations, start.translations, "the root stays");
        }
        eprintln!(
            "{method:?}{}: {ok} of {tried} frames with both hands and the head on their targets",
            if oriented {
                " with the hands' orientations"
            } else {
                ""
            }
        );
        assert!(
            ok as f64 >= 0.95 * tried as f64,
            "{method:?}: {ok} of {tried}"
        );
    }
}

/// With `translate_root`, a target beyond the chain's reach is reached by moving the
/// chain's first joint by the shortfall, and a reachable one moves nothing; the same
/// for several effectors, pulled a third of the body's height away.
#[test]
fn the_root_translates_only_when_asked_and_needed() {
    use osteon::ik::multi::{EffectorTarget, MultiSolver};
    use osteon::ik::Solution;
    let sk = unit_chain(5);
    let chain = Chain::new(&sk, 0, 5).unwrap();
    let mut solver = ChainSolver::new(&sk, chain, None).unwrap();
    for method in [Method::Fabrik, Method::Ccd, Method::Dls] {
        for (target, far) in [
            (Vec3::new(2.0, 2.0, 1.0), false),
            (Vec3::new(7.0, 3.0, 1.0), true),
        ] {
            let o = SolveOptions {
                method,
                tolerance: 1e-4,
                iterations: 100,
                translate_root: true,
            };
            let mut p = Pose::rest(&sk);
            let s = solver.solve(&sk, &mut p, target, &o).unwrap();
            assert!(s.converged, "{method:?} {target}: {s:?}");
            assert!(joint_position(&sk, &p, 5).distance(target) <= 1.01e-4);
            let moved = p.translations[0].length();
            if far {
                // Straight at the target, the root a chain's length short of it.
                let shortfall = target.length() - 5.0;
                assert!(
                    (moved - shortfall).abs() < 1e-3,
                    "{method:?}: moved {moved}"
                );
            } else {
                assert_eq!(moved, 0.0, "{method:?}: a reachable target moved the root");
            }
            // Without the option the far target stays out of reach.
            let mut q = Pose::rest(&sk);
            let o = SolveOptions {
                translate_root: false,
                ..o
            };
            assert_eq!(
                !solver.solve(&sk, &mut q, target, &o).unwrap().converged,
                far
            );
        }
    }
    let Some(dir) = common::shared_data() else {
        return;
    };
    let clip = osteon::io::bvh::read_bvh(dir.join("bvh/cmu_01_03.bvh"))
        .unwrap()
        .clip;
    let sk = clip.skeleton();
    let tips: Vec<usize> = ["LeftHand", "RightHand", "Head"]
        .iter()
        .map(|n| sk.find(n).unwrap())
        .collect();
    let root = sk.roots().next().unwrap();
    let pose = Pose {
        rotations: clip.frame(0).rotations.to_vec(),
        translations: clip.frame(0).translations.to_vec(),
        scales: Vec::new(),
    };
    let pull = Vec3::new(20.0, 0.0, 0.0);
    let targets: Vec<EffectorTarget> = tips
        .iter()
        .map(|&t| EffectorTarget::at(joint_position(sk, &pose, t) + pull))
        .collect();
    let mut solver = MultiSolver::new(sk, root, &tips, None).unwrap();
    let mut sols = [Solution {
        error: 0.0,
        iterations: 0,
        converged: false,
    }; 3];
    for method in [Method::Dls, Method::Fabrik] {
        let mut p = pose.clone();
        let o = SolveOptions {
            method,
            tolerance: 0.06,
            iterations: 200,
            translate_root: true,
        };
        solver.solve(sk, &mut p, &targets, &o, &mut sols).unwrap();
        assert!(sols.iter().all(|s| s.converged), "{method:?}: {sols:?}");
        for (&t, g) in tips.iter().zip(&targets) {
            assert!(joint_position(sk, &p, t).distance(g.position) <= 0.0601);
        }
        let moved = p.translations[root] - pose.translations[root];
        assert!(moved.x > 1.0, "{method:?}: the root moved {moved}");
    }
}

/// A joint turned in model space by the gizmo's rotation: its model rotation becomes
/// `by · before` (checked by the test's own composition), its position and everything
/// above stay, its children swing about it; a hinge keeps only the turn about its axis.
#[test]
fn turning_a_joint_in_model_space() {
    let sk = unit_chain(4);
    let mut pose = Pose::rest(&sk);
    for (k, q) in pose.rotations.iter_mut().enumerate() {
        *q = Quat::from_rotation_z(0.2 * k as f32) * Quat::from_rotation_x(0.1);
    }
    let before = pose.clone();
    let by = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.8);
    osteon::ik::turn_joint(&sk, &mut pose, 2, by, JointLimit::Free).unwrap();
    let r0 = joint_rotation(&sk, &before, 2);
    let r1 = joint_rotation(&sk, &pose, 2);
    assert!(r1.angle_between(by * r0) < 1e-5);
    for j in 0..=2 {
        assert!(joint_position(&sk, &pose, j).distance(joint_position(&sk, &before, j)) < 1e-5);
    }
    // The child swings about the joint: its offset from the joint turned by `by`.
    let p2 = joint_position(&sk, &before, 2);
    let (a, b) = (
        joint_position(&sk, &before, 3) - p2,
        joint_position(&sk, &pose, 3) - p2,
    );
    assert!((by * a).distance(b) < 1e-5);
    // A hinge about its rest X keeps the X part only.
    let hinge = JointLimit::Hinge {
        axis: Vec3::X,
        min: -1.0,
        max: 1.0,
    };
    let mut p = Pose::rest(&sk);
    osteon::ik::turn_joint(
        &sk,
        &mut p,
        1,
        Quat::from_euler(osteon::glam::EulerRot::XYZ, 0.5, 0.3, 0.0),
        hinge,
    )
    .unwrap();
    let (axis, angle) = p.rotations[1].to_axis_angle();
    assert!(
        axis.abs().distance(Vec3::X) < 1e-4 && angle > 0.1,
        "{axis} {angle}"
    );
    assert!(osteon::ik::turn_joint(&sk, &mut p, 9, Quat::IDENTITY, hinge).is_err());
    assert!(
        osteon::ik::turn_joint(&sk, &mut p, 1, Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), hinge).is_err()
    );
}

/// `solve_many` (FABRIK on free joints goes eight targets at a time in lanes) against
/// one solve at a time: every target reached in both, each output's tip where the
/// test's own forward kinematics puts it, the reported error that distance.
#[test]
fn batched_fabrik_reaches_what_single_solves_reach() {
    use osteon::ik::{solve_many, Base, Solution};
    let sk = unit_chain(10);
    let chain = Chain::new(&sk, 0, 10).unwrap();
    let mut solver = ChainSolver::new(&sk, chain, None).unwrap();
    let base = Base {
        rotation: Quat::from_rotation_y(0.3),
        position: Vec3::new(0.5, 1.0, 0.0),
        translation: Vec3::ZERO,
    };
    let mut rng = Rng(7);
    // Near, far, beyond reach, and on the first joint.
    let mut targets: Vec<Vec3> = (0..999)
        .map(|k| {
            let d = [2.0, 8.0, 12.0][k % 3];
            base.position + rng.vec(1.0).normalize_or(Vec3::X) * d * rng.next().max(0.05)
        })
        .collect();
    targets.push(base.position);
    let start: Vec<Quat> = (0..11)
        .map(|k| Quat::from_rotation_z(0.05 * k as f32))
        .collect();
    let o = SolveOptions {
        method: Method::Fabrik,
        tolerance: 1e-3,
        iterations: 100,
        ..Default::default()
    };
    let none = Solution {
        error: 0.0,
        iterations: 0,
        converged: false,
    };
    let mut out = vec![Quat::IDENTITY; 11 * targets.len()];
    let mut sols = vec![none; targets.len()];
    solve_many(&solver, &base, &start, &targets, &o, &mut out, &mut sols).unwrap();
    for (i, &t) in targets.iter().enumerate() {
        let mut one = start.clone();
        let single = solver.solve_local(&base, &mut one, t, &o).unwrap();
        assert_eq!(
            sols[i].converged, single.converged,
            "target {i} {t}: {:?} vs {single:?}",
            sols[i]
        );
        // The tip by a plain composition of the batch's rotations.
        let (mut q, mut p) = (base.rotation, base.position);
        for k in 0..10 {
            q = (q * out[11 * i + k]).normalize();
            p += q * Vec3::X;
        }
        assert!(
            (p.distance(t) - sols[i].error).abs() < 1e-4,
            "target {i}: error {:?}, tip {p}",
            sols[i]
        );
        if t.distance(base.position) < 9.99 {
            assert!(
                sols[i].converged && p.distance(t) <= 1.01e-3,
                "target {i} {t}: {:?}",
                sols[i]
            );
        }
        assert!(out[11 * i..11 * i + 11]
            .iter()
            .all(|q| (q.length() - 1.0).abs() < 1e-5));
    }
}
