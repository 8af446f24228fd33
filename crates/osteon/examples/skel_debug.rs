use osteon::glam::Vec3;
use osteon::skeletonize::humanoid::role_of;
use osteon::skeletonize::{skeleton_of, CurveOptions, Want};
fn main() {
    let mut cases: Vec<(String, osteon::Skeleton)> = vec![(
        "walker".into(),
        osteon::builtin::walker().skeleton().clone(),
    )];
    for a in [
        "../shared/data/bvh/cmu_01_03.bvh",
        "../shared/data/bvh/games105_walk_forward.bvh",
    ] {
        cases.push((
            a.into(),
            osteon::io::bvh::read_bvh(a)
                .unwrap()
                .clip
                .skeleton()
                .clone(),
        ));
    }
    {
        let g = osteon::io::gltf::read_gltf("../shared/data/mesh/RiggedFigure.glb").unwrap();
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
            ("torso_joint_1", "Hips"),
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
        println!("== RiggedFigure height {:.3}", h.height);
        let mut sum = 0.0;
        for (name, role) in roles {
            let t = bind[skin.skeleton.find(name).unwrap()];
            let j = h.joints.iter().find(|j| j.name == role).unwrap();
            let d = (j.position - t) / h.height as f32;
            sum += d.length();
            println!(
                "{:>14} err {:5.2}%  d=({:+.3},{:+.3},{:+.3})  truth=({:.3},{:.3},{:.3})",
                role,
                100.0 * d.length(),
                d.x,
                d.y,
                d.z,
                t.x / h.height as f32,
                t.y / h.height as f32,
                t.z / h.height as f32
            );
        }
        println!("mean {:.2}%", 100.0 * sum / roles.len() as f32);
        for j in &h.joints {
            if j.end_site {
                println!("  end {} {:?}", j.name, j.position / h.height as f32);
            }
        }
    }
    for (name, sk) in cases {
        let body = osteon::rig::body(&sk, &osteon::rig::BodyOptions::default()).unwrap();
        let found = skeleton_of(
            &body,
            &CurveOptions::default(),
            Want::Auto,
            Vec3::Y,
            Vec3::Z,
        )
        .unwrap();
        let h = found.humanoid.as_ref().unwrap();
        let truth = osteon::rig::rest_positions(&sk);
        println!("== {name} height {:.3}", h.height);
        let mut sum = 0.0;
        let mut n = 0;
        for j in &h.joints {
            if let Some(k) = (0..sk.len()).find(|&k| role_of(sk.name(k)) == Some(j.name.as_str())) {
                sum += truth[k].distance(j.position) / h.height as f32;
                n += 1;
            }
        }
        println!("mean {:.2}%", 100.0 * sum / n as f32);
        for j in &h.joints {
            if let Some(k) = (0..sk.len()).find(|&k| role_of(sk.name(k)) == Some(j.name.as_str())) {
                let d = (j.position - truth[k]) / h.height as f32;
                println!(
                    "{:>14} err {:5.2}%  d=({:+.3},{:+.3},{:+.3})  truth=({:.3},{:.3},{:.3})",
                    j.name,
                    100.0 * d.length(),
                    d.x,
                    d.y,
                    d.z,
                    truth[k].x / h.height as f32,
                    truth[k].y / h.height as f32,
                    truth[k].z / h.height as f32
                );
            }
        }
    }
}
