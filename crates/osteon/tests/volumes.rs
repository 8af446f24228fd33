//! Bounding volumes per bone: the ray test against sphere tracing, the tree against
//! brute force, fits against known shapes, conservativeness on the real characters
//! at every frame (and how far a clip not fitted over sticks out), contacts and the
//! floor on posed real characters, refusals.

mod common;

use osteon::deform::scene::pose_of;
use osteon::glam::{DVec2, DVec3, Mat4, Quat, Vec3};
use osteon::io::gltf::read_gltf;
use osteon::pose::{forward_kinematics, Pose};
use osteon::volumes::{enclosing_circle, fit, Capsule, CapsuleTree, FitOptions, VolumeError};

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f32 / (1u64 << 53) as f32
    }
    fn v(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.f() - 0.5, self.f() - 0.5, self.f() - 0.5) * (2.0 * s)
    }
}

/// The first hit by sphere tracing the capsule's distance field in f64: exact for a
/// distance field, and independent of the closed form.
fn traced(c: &Capsule, o: Vec3, d: Vec3) -> Option<f64> {
    let (a, b, r) = (c.a.as_dvec3(), c.b.as_dvec3(), c.radius as f64);
    let (o, d) = (o.as_dvec3(), d.as_dvec3());
    let sd = |p: DVec3| {
        let ab = b - a;
        let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
        (p - (a + ab * t)).length() - r
    };
    let mut t = 0.0;
    for _ in 0..100_000 {
        let s = sd(o + d * t);
        if s < 1e-7 {
            return Some(t);
        }
        t += s;
        if t > 1e3 {
            return None;
        }
    }
    None
}

#[test]
fn a_ray_meets_a_capsule_where_sphere_tracing_does() {
    let mut rng = Rng(7);
    let mut hits = 0;
    for i in 0..20_000 {
        // Capsules of every shape, spheres (a == b) and rays along the axis among them.
        let a = rng.v(1.0);
        let b = if i % 10 == 0 { a } else { rng.v(1.0) };
        let c = Capsule {
            a,
            b,
            radius: 0.05 + rng.f() * 0.5,
        };
        let o = rng.v(1.0).normalize() * 4.0;
        let d = if i % 7 == 0 {
            (b - a).normalize_or(Vec3::Y)
        } else {
            (rng.v(1.0) - o).normalize()
        };
        let o = if i % 7 == 0 { a - d * 3.0 } else { o };
        let got = c.ray(o, d);
        let want = traced(&c, o, d);
        match (got, want) {
            (Some(g), Some(w)) => {
                hits += 1;
                assert!(
                    (g as f64 - w).abs() < 1e-3,
                    "{i}: {c:?} {o} {d}: {g} against {w}"
                )
            }
            (None, None) => {}
            _ => panic!("{i}: {c:?} {o} {d}: {got:?} against {want:?}"),
        }
    }
    assert!(
        hits > 2_000,
        "{hits} hits: the test should meet capsules often"
    );
    // Inside: distance 0.
    let c = Capsule {
        a: Vec3::ZERO,
        b: Vec3::Y,
        radius: 0.3,
    };
    assert_eq!(c.ray(Vec3::new(0.1, 0.5, 0.0), Vec3::X), Some(0.0));
    assert_eq!(c.ray(Vec3::new(0.0, 1.2, 0.0), Vec3::X), Some(0.0));
}

#[test]
fn the_tree_gives_the_brute_force_answer() {
    let mut rng = Rng(11);
    let mut tree = CapsuleTree::default();
    let mut worst = 0.0f32;
    for n in [0usize, 1, 5, 8, 9, 17, 30, 64, 70] {
        let caps: Vec<(usize, Capsule)> = (0..n)
            .map(|j| {
                let a = rng.v(1.0);
                (
                    j * 3 + 1,
                    Capsule {
                        a,
                        b: a + rng.v(0.4),
                        radius: 0.02 + 0.15 * rng.f(),
                    },
                )
            })
            .collect();
        tree.rebuild(caps.iter().copied());
        for _ in 0..2_000 {
            let o = rng.v(1.0).normalize() * 3.0;
            let d = (rng.v(0.8) - o).normalize();
            let max_t = if rng.f() < 0.2 { 2.5 } else { f32::INFINITY };
            let brute = caps
                .iter()
                .filter_map(|(j, c)| c.ray(o, d).map(|t| (*j, t)))
                .filter(|&(_, t)| t <= max_t)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let got = tree.raycast(o, d, max_t);
            match (got, brute) {
                (Some(h), Some((j, t))) => {
                    // The tree runs the AVX2 lanes (estimated roots, fused
                    // multiply-adds) where the processor has them, the brute force the
                    // one-lane form: both f32, rounded differently in the quadratic's
                    // constant term (measured up to 1.0e-5 of the distance).
                    worst = worst.max((h.t - t).abs() / t.max(1.0));
                    assert!(
                        (h.t - t).abs() <= 5e-5 * t.max(1.0),
                        "{n}: {} against {t}",
                        h.t
                    );
                    // Ties between two capsules may name either.
                    let theirs = caps[caps.iter().position(|c| c.0 == h.joint).unwrap()].1;
                    assert!(j == h.joint || (theirs.ray(o, d).unwrap() - t).abs() < 1e-5);
                }
                (None, None) => {}
                other => panic!("{n} capsules: {other:?}"),
            }
        }
    }
    eprintln!("tree against brute force: at most {worst:.2e} of the distance");
}

#[test]
fn the_smallest_circle_against_every_pair_and_triple() {
    let mut rng = Rng(5);
    for n in 1..12 {
        let pts: Vec<DVec2> = (0..n)
            .map(|_| DVec2::new(rng.f() as f64, rng.f() as f64 * 2.0))
            .collect();
        let (c, r) = enclosing_circle(&pts);
        assert!(pts
            .iter()
            .all(|p| (*p - c).length() <= r * (1.0 + 1e-9) + 1e-12));
        // The smallest enclosing circle passes through two or three of the points:
        // the best such circle that holds them all.
        let holds = |c: DVec2, r: f64| pts.iter().all(|p| (*p - c).length() <= r + 1e-9);
        let mut best = if n == 1 { 0.0 } else { f64::INFINITY };
        for i in 0..n {
            for j in i + 1..n {
                let m = (pts[i] + pts[j]) * 0.5;
                let rr = (pts[i] - m).length();
                if holds(m, rr) {
                    best = f64::min(best, rr);
                }
                for k in j + 1..n {
                    let (a, b, cc) = (pts[i], pts[j], pts[k]);
                    let d = 2.0 * ((b - a).perp_dot(cc - a));
                    if d.abs() < 1e-12 {
                        continue;
                    }
                    let (b2, c2) = ((b - a).length_squared(), (cc - a).length_squared());
                    let u = DVec2::new(
                        (cc - a).y * b2 - (b - a).y * c2,
                        (b - a).x * c2 - (cc - a).x * b2,
                    ) / d;
                    if holds(a + u, u.length()) {
                        best = f64::min(best, u.length());
                    }
                }
            }
        }
        assert!((r - best).abs() < 1e-9, "{n} points: {r} against {best}");
    }
}

#[test]
fn a_capsule_fitted_to_a_capsules_surface_is_that_capsule() {
    // Points on the surface of a tilted capsule (radius 0.3, axis 2 long), in a
    // joint frame at the identity: the fit must hold them all and be no bigger than a
    // few percent above the capsule they came from.
    let axis = Vec3::new(1.0, 2.0, 0.5).normalize();
    let (a, b, r) = (
        Vec3::new(0.2, -0.1, 0.3),
        Vec3::new(0.2, -0.1, 0.3) + axis * 2.0,
        0.3,
    );
    let u = axis.any_orthonormal_vector();
    let w = axis.cross(u);
    let mut rng = Rng(3);
    let mut positions = Vec::new();
    for _ in 0..3000 {
        let t = rng.f() * 1.6 - 0.3;
        let phi = rng.f() * std::f32::consts::TAU;
        let along = t.clamp(0.0, 1.0);
        let centre = a + (b - a) * along;
        let p = if (0.0..=1.0).contains(&t) {
            centre + (u * phi.cos() + w * phi.sin()) * r
        } else {
            // On the end balls.
            let s = rng.v(1.0).normalize();
            let s = if s.dot(axis) * (t - 0.5) < 0.0 { -s } else { s };
            centre + s * r
        };
        positions.push(p);
    }
    let weights =
        osteon::skin::SkinWeights::from_influences(1, 1, positions.iter().map(|_| vec![(0, 1.0)]))
            .unwrap();
    let vols = fit(
        &positions,
        &weights,
        &[Mat4::IDENTITY],
        &[],
        FitOptions::default(),
    )
    .unwrap();
    let v = vols.volumes[0].as_ref().unwrap();
    let truth = Capsule { a, b, radius: r };
    assert!(positions
        .iter()
        .all(|p| v.capsule.contains(*p, 1e-6) && v.obb.contains(*p, 1e-6)));
    let ratio = v.capsule.volume() / truth.volume();
    assert!(
        (0.97..1.03).contains(&ratio),
        "fitted {:?}: {ratio} of the true volume",
        v.capsule
    );
    assert!(v.hull_volume < truth.volume() && v.hull_volume > 0.95 * truth.volume());
    assert_eq!(v.vertices, 3000);
}

/// Every skinned vertex of `frames` inside some capsule and some box; the worst
/// distance outside the union of capsules over the frames, as a fraction of `size`.
fn worst_outside(
    vols: &osteon::volumes::BoneVolumes,
    positions: &[Vec3],
    weights: &osteon::skin::SkinWeights,
    palettes: &[Vec<Mat4>],
    size: f32,
) -> (f32, f32) {
    let (mut caps_worst, mut box_worst) = (0.0f32, 0.0f32);
    let mut skinned = vec![Vec3::ZERO; positions.len()];
    for pal in palettes {
        osteon::skin::lbs(
            pal,
            weights,
            positions,
            &[],
            &mut skinned,
            &mut [],
            osteon::skin::NormalMode::Rigid,
        )
        .unwrap();
        let caps = vols.posed_capsules(pal).unwrap();
        let boxes = vols.posed_boxes(pal).unwrap();
        for p in &skinned {
            let c = caps
                .iter()
                .map(|(_, c)| c.signed_distance(*p))
                .fold(f32::INFINITY, f32::min);
            caps_worst = caps_worst.max(c);
            if !boxes.iter().any(|(_, b)| b.contains(*p, 1e-4 * size)) {
                let d = boxes
                    .iter()
                    .map(|(_, b)| {
                        let q = b.axes.transpose() * (*p - b.centre);
                        (q.abs() - b.half).max(Vec3::ZERO).length()
                    })
                    .fold(f32::INFINITY, f32::min);
                box_worst = box_worst.max(d);
            }
        }
    }
    (caps_worst / size, box_worst / size)
}

#[test]
fn volumes_hold_real_characters_at_every_frame() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let mut checked = 0;
    for name in ["Fox.glb", "RiggedFigure.glb", "RobotExpressive.glb"] {
        let g = read_gltf(data.join("mesh").join(name)).unwrap();
        for asset in &g.meshes {
            let (Some(s), Some(_)) = (asset.skin, &asset.weights) else {
                continue;
            };
            let skin = &g.skins[s];
            let rig = asset.rig(skin).unwrap();
            let size = asset.mesh.diagonal();
            let frames_of = |anim: &str| -> Vec<Vec<Mat4>> {
                let d = skin.animation(anim).unwrap().clip.duration();
                let n = (d * 30.0).ceil() as usize + 1;
                (0..n)
                    .map(|f| {
                        rig.palette(pose_of(skin, Some(anim), (f as f64 / 30.0).min(d)).as_ref())
                            .unwrap()
                    })
                    .collect()
            };
            let Some(first) = skin.animations.first() else {
                continue;
            };
            let fitted = frames_of(&first.name);
            let refs: Vec<&[Mat4]> = fitted.iter().map(|p| p.as_slice()).collect();
            let vols = fit(
                &asset.mesh.positions,
                rig.weights,
                rig.inverse_bind,
                &refs,
                FitOptions::default(),
            )
            .unwrap();
            // Fitted over: inside, to rounding.
            let (c, b) = worst_outside(&vols, &asset.mesh.positions, rig.weights, &fitted, size);
            assert!(
                c < 1e-5 && b < 1e-5,
                "{name} {}: {c} / {b} of the diagonal outside",
                asset.name
            );
            // Tightness, reported.
            let (mut cap, mut obb, mut hull) = (0.0, 0.0, 0.0);
            for (_, v) in vols.joints() {
                assert!(
                    v.capsule.volume() >= v.hull_volume * 0.999
                        && v.obb.volume() >= v.hull_volume * 0.999
                );
                cap += v.capsule.volume();
                obb += v.obb.volume();
                hull += v.hull_volume;
            }
            // The other clips, not fitted over: how far they stick out.
            let mut out = (0.0f32, 0.0f32);
            for a in skin.animations.iter().skip(1).take(4) {
                let (c, b) = worst_outside(
                    &vols,
                    &asset.mesh.positions,
                    rig.weights,
                    &frames_of(&a.name),
                    size,
                );
                out = (out.0.max(c), out.1.max(b));
            }
            println!(
                "{name} {}: {} parts; capsules {:.2}x and boxes {:.2}x the parts' hulls; clips not fitted over stick out {:.2} % / {:.2} % of the diagonal",
                asset.name,
                vols.joints().count(),
                cap / hull,
                obb / hull,
                100.0 * out.0,
                100.0 * out.1
            );
            assert!(
                out.0 < 0.05,
                "{name}: other clips {} of the diagonal out of the capsules",
                out.0
            );
            checked += 1;
        }
    }
    assert!(checked >= 3, "{checked} skinned meshes checked");
}

/// RiggedFigure in a pose of `edit` applied to its rest pose: its palette.
fn figure_palette(
    edit: impl Fn(&osteon::Skeleton, &[Mat4], &mut Pose),
) -> Option<(osteon::io::gltf::Gltf, Vec<Mat4>, Vec<Mat4>)> {
    let data = common::shared_data()?;
    let g = read_gltf(data.join("mesh/RiggedFigure.glb")).unwrap();
    let (rest, posed) = {
        let asset = g.meshes.iter().find(|m| m.weights.is_some()).unwrap();
        let skin = &g.skins[asset.skin.unwrap()];
        let rig = asset.rig(skin).unwrap();
        let mut pose = Pose::rest(&skin.skeleton);
        let rest = rig.palette(pose.as_ref()).unwrap();
        let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
        forward_kinematics(&skin.skeleton, pose.as_ref(), &mut model).unwrap();
        edit(&skin.skeleton, &model, &mut pose);
        (rest, rig.palette(pose.as_ref()).unwrap())
    };
    Some((g, rest, posed))
}

#[test]
fn a_hand_through_the_torso_and_feet_under_the_floor_are_flagged() {
    // The left arm swung from the shoulder to point at the middle of the torso.
    let Some((g, rest, posed)) = figure_palette(|sk, model, pose| {
        let (sh, el, mid) = (
            sk.find("arm_joint_L_1").unwrap(),
            sk.find("arm_joint_L_2").unwrap(),
            sk.find("torso_joint_2").unwrap(),
        );
        let p = |j: usize| model[j].w_axis.truncate();
        let swing =
            Quat::from_rotation_arc((p(el) - p(sh)).normalize(), (p(mid) - p(sh)).normalize());
        let parent = Quat::from_mat4(&model[sk.parent(sh).unwrap()]).normalize();
        pose.rotations[sh] = parent.inverse() * swing * parent * pose.rotations[sh];
    }) else {
        return;
    };
    let asset = g.meshes.iter().find(|m| m.weights.is_some()).unwrap();
    let skin = &g.skins[asset.skin.unwrap()];
    let names = skin.skeleton.names();
    let vols = fit(
        &asset.mesh.positions,
        asset.weights.as_ref().unwrap(),
        &skin.inverse_bind,
        &[&posed],
        FitOptions::default(),
    )
    .unwrap();
    assert!(
        vols.contacts(&rest).unwrap().is_empty(),
        "the bind pose has no contact by definition"
    );
    let contacts = vols.contacts(&posed).unwrap();
    let arm =
        |j: usize| names[j].starts_with("arm_joint_L_2") || names[j].starts_with("arm_joint_L_3");
    let torso = |j: usize| names[j].starts_with("torso") || names[j].starts_with("arm_joint_R");
    assert!(
        contacts
            .iter()
            .any(|c| (arm(c.a) && torso(c.b)) || (arm(c.b) && torso(c.a))),
        "no contact of the left forearm or hand with the torso: {:?}",
        contacts
            .iter()
            .map(|c| (&names[c.a], &names[c.b], c.depth))
            .collect::<Vec<_>>()
    );
    // The floor: at rest the feet stand on it (the volumes may reach a little below
    // the soles); with the whole figure a third of its height lower, they are deep.
    // In the world, where the palette puts the mesh (its nodes may turn it).
    let mut world = vec![Vec3::ZERO; asset.mesh.num_vertices()];
    osteon::skin::lbs(
        &rest,
        asset.weights.as_ref().unwrap(),
        &asset.mesh.positions,
        &[],
        &mut world,
        &mut [],
        osteon::skin::NormalMode::Rigid,
    )
    .unwrap();
    let (lo, hi) = world
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let height = hi.y - lo.y;
    let floor = Vec3::new(0.0, lo.y, 0.0);
    let at_rest = vols.below_floor(&rest, floor, Vec3::Y).unwrap();
    assert!(
        at_rest.iter().all(|&(_, d)| d < 0.05 * height),
        "{at_rest:?}"
    );
    let down = Mat4::from_translation(Vec3::new(0.0, -height / 3.0, 0.0));
    let sunk: Vec<Mat4> = rest.iter().map(|m| down * *m).collect();
    let deep = vols.below_floor(&sunk, floor, Vec3::Y).unwrap();
    let feet: Vec<&String> = deep
        .iter()
        .filter(|(_, d)| *d > 0.25 * height)
        .map(|(j, _)| &names[*j])
        .collect();
    assert!(
        feet.iter().any(|n| n.starts_with("leg_joint_L"))
            && feet.iter().any(|n| n.starts_with("leg_joint_R")),
        "{feet:?}"
    );
}

#[test]
fn a_scaled_rig_keeps_its_volumes_around_it() {
    // The same palette scaled by 2 about the origin: the posed capsules scale too.
    let mut rng = Rng(9);
    let positions: Vec<Vec3> = (0..500).map(|_| rng.v(1.0)).collect();
    let weights = osteon::skin::SkinWeights::from_influences(
        2,
        2,
        positions
            .iter()
            .map(|p| vec![(0, 0.5 + 0.4 * p.x), (1, 0.5 - 0.4 * p.x)]),
    )
    .unwrap();
    let ib = [
        Mat4::IDENTITY,
        Mat4::from_translation(Vec3::new(-0.5, 0.0, 0.0)),
    ];
    let vols = fit(&positions, &weights, &ib, &[], FitOptions::default()).unwrap();
    let scale = Mat4::from_scale(Vec3::splat(2.0)) * Mat4::from_rotation_z(0.7);
    let pal = [scale, scale];
    let caps = vols.posed_capsules(&pal).unwrap();
    for p in &positions {
        let q = scale.transform_point3(*p);
        assert!(caps.iter().any(|(_, c)| c.contains(q, 1e-5)));
    }
}

#[test]
fn refusals() {
    let positions = vec![Vec3::ZERO, Vec3::X];
    let weights =
        osteon::skin::SkinWeights::from_influences(1, 2, [vec![(0, 1.0)], vec![(1, 1.0)]]).unwrap();
    let ib = [Mat4::IDENTITY, Mat4::IDENTITY];
    let err = |r: Result<osteon::volumes::BoneVolumes, VolumeError>| r.unwrap_err().to_string();
    assert!(err(fit(
        &positions,
        &weights,
        &ib,
        &[],
        FitOptions { threshold: 0.0 }
    ))
    .contains("threshold"));
    assert!(err(fit(
        &positions,
        &weights,
        &ib,
        &[],
        FitOptions {
            threshold: f32::NAN
        }
    ))
    .contains("threshold"));
    assert!(err(fit(
        &positions[..1],
        &weights,
        &ib,
        &[],
        FitOptions::default()
    ))
    .contains("weights"));
    assert!(err(fit(
        &positions,
        &weights,
        &ib[..1],
        &[],
        FitOptions::default()
    ))
    .contains("joint"));
    assert!(err(fit(
        &positions,
        &weights,
        &[Mat4::IDENTITY, Mat4::ZERO],
        &[],
        FitOptions::default()
    ))
    .contains("cannot be inverted"));
    let short = [Mat4::IDENTITY];
    assert!(err(fit(
        &positions,
        &weights,
        &ib,
        &[&short],
        FitOptions::default()
    ))
    .contains("palette"));
    let vols = fit(&positions, &weights, &ib, &[], FitOptions::default()).unwrap();
    assert!(vols.posed_capsules(&short).is_err() && vols.contacts(&short).is_err());
    // A joint without vertices has no volume; an empty tree meets nothing.
    let weights =
        osteon::skin::SkinWeights::from_influences(1, 2, [vec![(0, 1.0)], vec![(0, 1.0)]]).unwrap();
    let vols = fit(&positions, &weights, &ib, &[], FitOptions::default()).unwrap();
    assert!(vols.volumes[1].is_none() && vols.volumes[0].is_some());
    let tree = CapsuleTree::default();
    assert!(tree.raycast(Vec3::ZERO, Vec3::X, f32::INFINITY).is_none());
}
