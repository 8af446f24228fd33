//! A skeleton for a bare mesh: the curve skeleton on shapes whose medial curve is
//! known, on broken meshes, the humanoid template against the true joints of bodies
//! generated around known skeletons, and retargeting against forward kinematics.

mod common;

use osteon::builtin::cylinder;
use osteon::deform::scene::scene_mesh;
use osteon::glam::{Mat4, Vec3};
use osteon::skeletonize::humanoid::{joints_by_role, role_of};
use osteon::skeletonize::*;
use osteon::skin::Method;
use osteon::{forward_kinematics, Mesh, Skeleton};

/// What `skeleton_of` finds in `mesh`, taken as Y up and facing +Z.
fn humanoid_in(mesh: &Mesh) -> Found {
    skeleton_of(mesh, &CurveOptions::default(), Want::Auto, Vec3::Y, Vec3::Z).unwrap()
}

/// The clip of `file` in the real data's `bvh` folder.
fn real_clip(dir: &std::path::Path, file: &str) -> osteon::Clip {
    osteon::io::bvh::read_bvh(dir.join("bvh").join(file))
        .unwrap()
        .clip
}

fn ends(tree: &CurveTree) -> Vec<usize> {
    let piece = &tree.pieces()[0];
    piece
        .iter()
        .map(|&i| i as usize)
        .filter(|&i| tree.degree(i) == 1)
        .collect()
}

/// The distance from p to the segment a-b.
fn to_segment(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

#[test]
fn a_cylinder_contracts_to_its_axis() {
    // Radius 0.25, from y = 0 to y = 2, capped: the medial curve is the axis.
    let c = cylinder(41, 24);
    let (_, tree, report) = curve_skeleton(&c.mesh, &CurveOptions::default()).unwrap();
    assert_eq!(
        report.remeshed, None,
        "a closed mesh is contracted as it is"
    );
    assert_eq!(report.pieces, 1);
    let e = ends(&tree);
    assert_eq!(e.len(), 2, "one chain: {report:?}");
    let (a, b) = (Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0));
    for (i, p) in tree.nodes.iter().enumerate() {
        if tree.removed[i] {
            continue;
        }
        let d = to_segment(p.as_vec3(), a, b);
        // Within a fifth of the radius along the tube; inside it by the flat caps,
        // where a node's region of surface is lopsided (see surgery.rs), and the ends
        // (carried out to the caps) within the radius.
        let bound = if tree.degree(i) == 1 {
            0.26
        } else if p.y > 0.3 && p.y < 1.7 {
            0.05
        } else {
            0.22
        };
        assert!(
            d < bound,
            "node {i} at {p:?} is {d} off the axis (radius 0.25)"
        );
    }
    let (lo, hi) = (
        tree.nodes[e[0]].y.min(tree.nodes[e[1]].y),
        tree.nodes[e[0]].y.max(tree.nodes[e[1]].y),
    );
    assert!(
        lo < 0.35 && hi > 1.65,
        "the chain spans {lo} to {hi} of 0 to 2"
    );
}

/// A body around a star of `arms` bones from the origin.
fn star(arms: usize) -> Mesh {
    let mut joints = vec![osteon::JointDef::new("centre", None, Vec3::ZERO)];
    for k in 0..arms {
        let a = k as f32 / arms as f32 * std::f32::consts::TAU;
        joints.push(osteon::JointDef::end_site(
            format!("end{k}"),
            0,
            Vec3::new(a.cos(), a.sin(), 0.0),
        ));
    }
    let sk = Skeleton::new(joints).unwrap();
    osteon::rig::body(&sk, &Default::default()).unwrap()
}

#[test]
fn a_star_has_an_end_per_arm_and_one_branch_point() {
    let (_, tree, report) = curve_skeleton(&star(3), &CurveOptions::default()).unwrap();
    let e = ends(&tree);
    assert_eq!(e.len(), 3, "{report:?}");
    for &i in &e {
        let p = tree.nodes[i].as_vec3();
        assert!(
            p.length() > 0.7,
            "an end at {p:?}, within the arm's last third"
        );
    }
    let branch: Vec<usize> = (0..tree.len()).filter(|&i| tree.degree(i) >= 3).collect();
    assert_eq!(branch.len(), 1, "one branch point");
    assert!(tree.nodes[branch[0]].length() < 0.2);
}

#[test]
fn broken_meshes_are_repaired_or_remeshed_and_said_so() {
    let c = cylinder(31, 16);
    // A triangle soup (every triangle its own three vertices): welded, closed again.
    let soup = Mesh::new(
        c.mesh
            .indices
            .iter()
            .map(|&i| c.mesh.positions[i as usize])
            .collect(),
        (0..c.mesh.indices.len() as u32).collect(),
    )
    .unwrap();
    let (_, tree, report) = curve_skeleton(&soup, &CurveOptions::default()).unwrap();
    assert_eq!(report.remeshed, None);
    assert_eq!(report.welded_vertices, c.mesh.num_vertices());
    assert_eq!(ends(&tree).len(), 2);
    // An open border: the caps' triangles (those at a cap centre) removed.
    let n = c.mesh.num_vertices() as u32;
    let open: Vec<u32> = c
        .mesh
        .indices
        .chunks(3)
        .filter(|t| !t.contains(&(n - 1)) && !t.contains(&(n - 2)))
        .flatten()
        .copied()
        .collect();
    let open = Mesh::new(c.mesh.positions.clone(), open).unwrap();
    let (_, tree, report) = curve_skeleton(&open, &CurveOptions::default()).unwrap();
    assert_eq!(report.holes_closed, 2, "{report:?}");
    assert_eq!(report.remeshed, None, "{report:?}");
    assert_eq!(ends(&tree).len(), 2, "{report:?}");
    // A non-manifold fin (a triangle on an existing edge) and degenerate triangles.
    let mut fin = c.mesh.clone();
    let far = fin.positions.len() as u32;
    fin.positions.push(Vec3::new(2.0, 1.0, 0.0));
    let (a, b) = (fin.indices[0], fin.indices[1]);
    fin.indices.extend_from_slice(&[a, b, far, a, a, b]);
    let (_, tree, report) = curve_skeleton(&fin, &CurveOptions::default()).unwrap();
    assert!(
        matches!(report.remeshed, Some(Remeshed::NotClosed { non_manifold_edges, .. }) if non_manifold_edges > 0),
        "{report:?}"
    );
    assert!(ends(&tree).len() >= 2);
    // Two pieces far apart: two skeletons, two roots.
    let mut two = c.mesh.clone();
    two.positions.extend(
        c.mesh
            .positions
            .iter()
            .map(|p| *p + Vec3::new(3.0, 0.0, 0.0)),
    );
    two.indices.extend(c.mesh.indices.iter().map(|i| i + n));
    let found = skeleton_of(
        &two,
        &CurveOptions::default(),
        Want::Curve,
        Vec3::Y,
        Vec3::Z,
    )
    .unwrap();
    assert_eq!(found.report.pieces, 2);
    assert_eq!(found.skeleton.roots().count(), 2);
    // Nothing to contract.
    let empty = Mesh::new(vec![Vec3::ZERO], vec![]).unwrap();
    assert!(matches!(
        curve_skeleton(&empty, &CurveOptions::default()),
        Err(CurveError::Empty)
    ));
}

#[test]
fn units_do_not_matter() {
    let c = cylinder(31, 16);
    let mut big = c.mesh.clone();
    for p in &mut big.positions {
        *p *= 100.0;
    }
    let (_, t1, _) = curve_skeleton(&c.mesh, &CurveOptions::default()).unwrap();
    let (_, t2, _) = curve_skeleton(&big, &CurveOptions::default()).unwrap();
    // The collapse order follows near-equal costs, which f32 rounding of the scaled
    // input can swap: the same curve, not the same nodes. Ends at the same heights
    // within 1 % of the length (which way an end leans is not fixed), curve lengths
    // within 2 %.
    let (e1, e2) = (ends(&t1), ends(&t2));
    assert_eq!(e1.len(), e2.len());
    for &i in &e1 {
        let near = e2
            .iter()
            .map(|&j| (t1.nodes[i].y * 100.0 - t2.nodes[j].y).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(near < 0.01 * 200.0, "an end {near} away");
    }
    let length = |t: &CurveTree| -> f64 {
        (0..t.len())
            .flat_map(|a| t.adjacency[a].iter().map(move |&b| (a, b as usize)))
            .map(|(a, b)| t.nodes[a].distance(t.nodes[b]))
            .sum::<f64>()
            / 2.0
    };
    let (l1, l2) = (length(&t1) * 100.0, length(&t2));
    assert!((l1 - l2).abs() < 0.02 * l1, "{l1} vs {l2}");
}

/// Mean and worst distance, over the joints both have by role, from the fitted
/// template's joints to `truth`'s rest joints, as fractions of the height.
fn against(truth: &Skeleton, fitted: &Humanoid) -> (f32, String, f32, usize) {
    let errors = fitted.errors_against(truth);
    let n = errors.len();
    let mean = errors.iter().map(|e| e.1).sum::<f64>() / n.max(1) as f64;
    let (name, worst) = errors
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or((String::new(), 0.0), |e| (e.0.to_string(), e.1));
    (mean as f32, name, worst as f32, n)
}

fn fit_body(sk: &Skeleton) -> Humanoid {
    let body = osteon::rig::body(sk, &Default::default()).unwrap();
    let found = humanoid_in(&body);
    let h = found.humanoid.unwrap();
    // The written skeleton puts every joint where the fit did.
    let rest = osteon::rig::rest_positions(&found.skeleton);
    for (j, p) in h.joints.iter().zip(&rest) {
        assert!(
            j.position.distance(*p) < 1e-4 * h.height as f32,
            "{}",
            j.name
        );
    }
    h
}

#[test]
fn the_template_lands_on_the_joints_of_generated_bodies() {
    // Bodies generated around known skeletons: the template's joints against the
    // skeletons' own, matched by role (Hips between the hip joints, where the
    // template puts it). The goal is a mean of 2 % of the height: the walker
    // 1.18 %, games105 1.18 %, CMU 1.84 % (worst: its neck, whose base CMU puts 4 %
    // of the height below the shoulders, inside their mass, where the surface shows
    // the neck's base above them).
    let walker = osteon::builtin::walker();
    let h = fit_body(walker.skeleton());
    let (mean, worst, at, n) = against(walker.skeleton(), &h);
    eprintln!(
        "walker: mean {mean:.4}, worst {worst} {at:.4} over {n} joints, {:?}",
        h.rest_pose
    );
    assert_eq!(n, 21);
    assert!(mean < 0.02, "walker: mean {mean} (worst {worst} {at})");
    let Some(dir) = common::shared_data() else {
        return;
    };
    for (file, bound) in [("games105_walk_forward.bvh", 0.02), ("cmu_01_03.bvh", 0.02)] {
        let clip = real_clip(&dir, file);
        let h = fit_body(clip.skeleton());
        let (mean, worst, at, n) = against(clip.skeleton(), &h);
        eprintln!(
            "{file}: mean {mean:.4}, worst {worst} {at:.4} over {n} joints, {:?}",
            h.rest_pose
        );
        assert!(n >= 20, "{file}: {n} joints matched by role");
        assert!(mean < bound, "{file}: mean {mean} (worst {worst} {at})");
        assert_eq!(h.rest_pose, RestPose::TPose, "{file}");
    }
}

#[test]
fn the_fit_does_not_depend_on_the_order_of_the_vertices() {
    // The same bodies with their vertices in other orders: reversed, and as an OBJ
    // file reads them back (a vertex per position and normal pair, in the order the
    // faces first use them). Within the goal each. Found by `osteon body cmu.bvh -o
    // b.obj && osteon skeleton b.obj`: the curve then kept a spur up the shin from the
    // ankle and lost the foot (no humanoid), and games105's bodies fitted at 4 to 7 %
    // (an arm's sections followed in from the forearm stopped at the wider upper arm).
    let mut skeletons = vec![(
        "walker".to_string(),
        osteon::builtin::walker().skeleton().clone(),
    )];
    if let Some(dir) = common::shared_data() {
        for file in [
            "cmu_01_03.bvh",
            "games105_walk_forward.bvh",
            "games105_run_forward.bvh",
        ] {
            let clip = real_clip(&dir, file);
            skeletons.push((file.to_string(), clip.skeleton().clone()));
        }
    }
    for (name, sk) in &skeletons {
        let body = osteon::rig::body(sk, &Default::default()).unwrap();
        let n = body.num_vertices() as u32;
        let mut reversed = body.clone();
        reversed.positions.reverse();
        reversed.normals.reverse();
        for i in &mut reversed.indices {
            *i = n - 1 - *i;
        }
        let mut text = Vec::new();
        osteon::io::obj::write_obj_to(&mut text, &body).unwrap();
        let read = osteon::io::obj::parse_obj(&text).unwrap();
        assert_ne!(
            read.positions, body.positions,
            "{name}: the OBJ order is another"
        );
        for (order, mesh) in [("reversed", &reversed), ("read from OBJ", &read)] {
            let found = humanoid_in(mesh);
            let h = found
                .humanoid
                .unwrap_or_else(|e| panic!("{name}, {order}: {e}"));
            let (mean, worst, at, _) = against(sk, &h);
            eprintln!("{name}, {order}: mean {mean:.4}, worst {worst} {at:.4}");
            assert!(
                mean < 0.02,
                "{name}, {order}: mean {mean} (worst {worst} {at})"
            );
        }
    }
}

#[test]
fn the_fit_does_not_depend_on_units_or_axes() {
    // The walker's body in kilometres, in millimetres, and turned Z up (facing -Y,
    // told so): every joint by role within the goal of the true one, carried along.
    let walker = osteon::builtin::walker();
    let body = osteon::rig::body(walker.skeleton(), &Default::default()).unwrap();
    let truth = joints_by_role(walker.skeleton());
    let turn = osteon::glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    for (scale, q, up, front) in [
        (1e-5f32, osteon::glam::Quat::IDENTITY, Vec3::Y, Vec3::Z),
        (10.0, osteon::glam::Quat::IDENTITY, Vec3::Y, Vec3::Z),
        (1.0, turn, Vec3::Z, -Vec3::Y),
    ] {
        let mut m = body.clone();
        for p in &mut m.positions {
            *p = q * (*p * scale);
        }
        let found = skeleton_of(&m, &CurveOptions::default(), Want::Auto, up, front).unwrap();
        let h = found.humanoid.unwrap();
        let (mut sum, mut n) = (0.0, 0);
        for j in &h.joints {
            if let Some(t) = truth.iter().find(|t| t.0 == j.name) {
                sum += (q * (t.1 * scale)).distance(j.position) / h.height as f32;
                n += 1;
            }
        }
        let mean = sum / n as f32;
        assert_eq!(n, 21);
        assert!(mean < 0.02, "scale {scale}, up {up}: mean {mean}");
    }
}

#[test]
fn a_fox_is_not_taken_for_a_humanoid() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/Fox.glb")).unwrap();
    let (mesh, _) = g.character().unwrap();
    let found = humanoid_in(&mesh.mesh);
    let err = found.humanoid.unwrap_err().to_string();
    assert!(err.starts_with("not a humanoid"), "{err}");
    // It keeps its curve skeleton: a tree of its own joints.
    assert!(found.skeleton.len() >= 5);
    assert!(found.skeleton.names()[0].starts_with("Joint"));
}

#[test]
fn joint_names_of_every_convention_get_their_roles() {
    for (name, role) in [
        ("LeftUpLeg", Some("LeftUpLeg")),
        ("mixamorig:LeftUpLeg", Some("LeftUpLeg")),
        ("lHip", Some("LeftUpLeg")),
        ("thigh_l", Some("LeftUpLeg")),
        ("UpperLeg.R", Some("RightUpLeg")),
        ("rKnee", Some("RightLeg")),
        ("lShoulder", Some("LeftArm")),
        ("LeftShoulder", Some("LeftShoulder")),
        ("lTorso_Clavicle", Some("LeftShoulder")),
        ("Spine1", Some("Chest")),
        ("RootJoint", Some("Hips")),
        ("LowerArm.L", Some("LeftForeArm")),
        ("LHipJoint", None),
        ("LeftHandIndex1", None),
        ("Tail", None),
    ] {
        assert_eq!(role_of(name), role, "{name}");
    }
}

#[test]
fn a_gltf_scene_at_rest_is_every_mesh_in_world_space() {
    // What `osteon skeleton` takes from a glTF file.
    let Some(dir) = common::shared_data() else {
        return;
    };
    // RiggedFigure: one skinned mesh. At rest each vertex is the sum over its
    // influences of w (R P_j B_j^-1) v, summed here in f64 from the file's matrices
    // (P_j: the joints' world matrices at rest by forward kinematics); the figure
    // stands along +Y (its mesh space is Z up, the nodes above turn it).
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/RiggedFigure.glb")).unwrap();
    let figure = scene_mesh(&g, None, 0.0, Method::Lbs).unwrap();
    let (mesh, skin) = g.character().unwrap();
    let weights = mesh.weights.as_ref().unwrap();
    let mut model = vec![Mat4::IDENTITY; skin.skeleton.len()];
    forward_kinematics(
        &skin.skeleton,
        osteon::Pose::rest(&skin.skeleton).as_ref(),
        &mut model,
    )
    .unwrap();
    let m64 = |m: Mat4| m.as_dmat4();
    assert_eq!(figure.num_vertices(), mesh.mesh.num_vertices());
    for (v, (&p, &q)) in mesh
        .mesh
        .positions
        .iter()
        .zip(&figure.positions)
        .enumerate()
    {
        let mut sum = osteon::glam::DVec3::ZERO;
        for (j, w) in weights.vertex(v) {
            let palette = m64(skin.root_transform) * m64(model[j]) * m64(skin.inverse_bind[j]);
            sum += w as f64 * palette.transform_point3(p.as_dvec3());
        }
        assert!(
            sum.distance(q.as_dvec3()) < 1e-5,
            "vertex {v}: {q} vs {sum}"
        );
    }
    let (lo, hi) = figure.bounds().unwrap();
    assert!((hi.y - lo.y - 1.45).abs() < 0.01, "{lo} {hi}");
    assert_eq!(figure.indices, mesh.mesh.indices);
    // RobotExpressive: 14 meshes (12 rigid under its joints, its two hands skinned),
    // all of them, each triangle on its own mesh's vertices.
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/RobotExpressive.glb")).unwrap();
    let figure = scene_mesh(&g, None, 0.0, Method::Lbs).unwrap();
    assert_eq!(g.meshes.len(), 14);
    let total: usize = g.meshes.iter().map(|m| m.mesh.num_vertices()).sum();
    assert_eq!(figure.num_vertices(), total);
    let rigid = g.meshes.iter().position(|m| m.skin.is_none()).unwrap();
    let first: usize = g.meshes[..rigid]
        .iter()
        .map(|m| m.mesh.num_vertices())
        .sum();
    let p = g.meshes[rigid].mesh.positions[0];
    let moved = g.meshes[rigid].transform.transform_point3(p);
    assert!(figure.positions[first].distance(moved) < 1e-6);
}

#[test]
fn the_hips_role_is_between_the_hip_joints() {
    // CMU's root sits above its hip joints (LHipJoint, RHipJoint at zero offset, then
    // LeftUpLeg and RightUpLeg): Hips by role is their middle, from the file's
    // offsets; the other roles keep their joints' rest positions.
    let Some(dir) = common::shared_data() else {
        return;
    };
    let clip = real_clip(&dir, "cmu_01_03.bvh");
    let by_role = joints_by_role(clip.skeleton());
    let at = |role: &str| by_role.iter().find(|r| r.0 == role).unwrap().1;
    let (l, r) = (
        Vec3::new(1.36306, -1.79463, 0.83929),
        Vec3::new(-1.30552, -1.79463, 0.83929),
    );
    assert!(at("Hips").distance(0.5 * (l + r)) < 1e-5, "{}", at("Hips"));
    assert!(at("LeftUpLeg").distance(l) < 1e-5);
    // Spine: LowerBack (no role) at the root, then Spine's offset.
    assert!(at("Spine").distance(Vec3::new(0.02827, 2.03559, -0.19338)) < 1e-5);
    assert_eq!(by_role.len(), 21, "{by_role:?}");
}

fn world(sk: &Skeleton, clip: &osteon::Clip, f: usize) -> Vec<Vec3> {
    let mut m = vec![Mat4::IDENTITY; sk.len()];
    forward_kinematics(sk, clip.frame(f), &mut m).unwrap();
    m.iter().map(|m| m.w_axis.truncate()).collect()
}

#[test]
fn retargeted_bones_point_where_the_source_bones_point() {
    // A CMU clip onto the template fitted into the walker's body (arms down, with
    // other proportions): every target bone whose source bone joins the same two
    // joints directly points the same way at every frame, the rest poses' difference
    // removed; the root travels as far, scaled by the hips' heights.
    let Some(dir) = common::shared_data() else {
        return;
    };
    let clip = real_clip(&dir, "cmu_01_03.bvh");
    let walker = osteon::builtin::walker();
    let body = osteon::rig::body(walker.skeleton(), &Default::default()).unwrap();
    let found = humanoid_in(&body);
    let target = &found.skeleton;
    let out = osteon::retarget::retarget(&clip, target).unwrap();
    let src = clip.skeleton();
    assert_eq!(out.clip.num_frames(), clip.num_frames());
    let mut checked = 0;
    for f in (0..clip.num_frames()).step_by(97) {
        let (ws, wt) = (world(src, &clip, f), world(target, &out.clip, f));
        for t in 0..target.len() {
            let (Some(s), Some(p)) = (out.source_of[t], target.parent(t)) else {
                continue;
            };
            let Some(sp) = out.source_of[p] else { continue };
            if src.parent(s) != Some(sp)
                || target.children(p).find(|&c| out.source_of[c].is_some()) != Some(t)
            {
                continue;
            }
            let (dt, ds) = (wt[t] - wt[p], ws[s] - ws[sp]);
            if dt.length() < 1e-6 || ds.length() < 1e-6 {
                continue;
            }
            let (dt, ds) = (dt.normalize(), ds.normalize());
            assert!(
                dt.dot(ds) > 0.9999,
                "frame {f}, {}: {dt} vs {ds}",
                target.name(t)
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} bones checked");
    let root_s = out.source_of[0].unwrap();
    let (s0, s1) = (
        world(src, &clip, 0)[root_s],
        world(src, &clip, clip.num_frames() - 1)[root_s],
    );
    let (t0, t1) = (
        world(target, &out.clip, 0)[0],
        world(target, &out.clip, clip.num_frames() - 1)[0],
    );
    let ratio = (t1 - t0).length() / (s1 - s0).length();
    let rest_s = osteon::rig::rest_positions(src);
    let rest_t = osteon::rig::rest_positions(target);
    let low = |v: &[Vec3]| v.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let expected = (rest_t[0].y - low(&rest_t)) / (rest_s[root_s].y - low(&rest_s));
    assert!(
        (ratio - expected).abs() < 1e-3 * expected,
        "{ratio} vs {expected}"
    );
}

#[test]
fn the_template_lands_near_the_joints_of_a_real_character_stripped_of_its_skin() {
    // RiggedFigure (Khronos sample, Z up, facing -Y in its bind space): its mesh alone,
    // the template fitted, against its own bind joints matched by role by hand (its
    // names say only torso, neck, arm and leg with a number; Hips between the hip
    // joints). The goal is 3 % of the height; the fit reaches 2.3 % (worst:
    // its chest joint, at the clavicles' height, and its toe joint, a third of the
    // way along the foot).
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/RiggedFigure.glb")).unwrap();
    let (mesh, skin) = g.character().unwrap();
    let bind = osteon::rig::bind_positions(&skin.inverse_bind);
    let found = skeleton_of(
        &mesh.mesh,
        &CurveOptions::default(),
        Want::Auto,
        Vec3::Z,
        -Vec3::Y,
    )
    .unwrap();
    let h = found.humanoid.unwrap();
    let roles = [
        ("torso_joint_2", "Spine"),
        ("torso_joint_3", "Chest"),
        ("neck_joint_1", "Neck"),
        ("neck_joint_2", "Head"),
        ("arm_joint_L_1", "LeftShoulder"),
        ("arm_joint_L_2", "LeftArm"),
        ("arm_joint_L_3", "LeftForeArm"),
        ("arm_joint_R_1", "RightShoulder"),
        ("arm_joint_R_2", "RightArm"),
        ("arm_joint_R_3", "RightForeArm"),
        ("leg_joint_L_1", "LeftUpLeg"),
        ("leg_joint_L_2", "LeftLeg"),
        ("leg_joint_L_3", "LeftFoot"),
        ("leg_joint_L_5", "LeftToeBase"),
        ("leg_joint_R_1", "RightUpLeg"),
        ("leg_joint_R_2", "RightLeg"),
        ("leg_joint_R_3", "RightFoot"),
        ("leg_joint_R_5", "RightToeBase"),
    ];
    let at = |name: &str| bind[skin.skeleton.find(name).unwrap()];
    let hips = 0.5 * (at("leg_joint_L_1") + at("leg_joint_R_1"));
    let mut sum = 0.0;
    for (t, role) in roles
        .iter()
        .map(|&(name, role)| (at(name), role))
        .chain([(hips, "Hips")])
    {
        let j = h.joints.iter().find(|j| j.name == role).unwrap();
        sum += t.distance(j.position) / h.height as f32;
    }
    let mean = sum / (roles.len() + 1) as f32;
    eprintln!(
        "RiggedFigure: mean {mean:.4} of the height, {:?}",
        h.rest_pose
    );
    assert!((h.height - 1.45).abs() < 0.01, "height {}", h.height);
    assert!(mean < 0.03, "mean {mean}");
    // Its left is +X (up Z, front -Y): the left hand is there.
    let hand = h.joints.iter().find(|j| j.name == "LeftHand").unwrap();
    assert!(hand.position.x > 0.3, "{hand:?}");
}
