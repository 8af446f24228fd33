//! Sampling, wrap modes, resampling, trimming, pose distance.

mod common;

use glam::{Mat4, Quat, Vec3};
use osteon::io::bvh::read_bvh;
use osteon::math::slerp;
use osteon::{
    forward_kinematics, pose_distance, Clip, ClipError, JointDef, Pose, PoseError, Skeleton, Wrap,
};

/// One root turning about Y: frame k at `angles[k]` degrees, moving along X by k.
fn turning(angles: &[f32]) -> Clip {
    let sk = Skeleton::new(vec![
        JointDef::new("root", None, Vec3::ZERO),
        JointDef::end_site("tip", 0, Vec3::X),
    ])
    .unwrap();
    let mut r = Vec::new();
    let mut t = Vec::new();
    for (k, a) in angles.iter().enumerate() {
        r.extend([Quat::from_rotation_y(a.to_radians()), Quat::IDENTITY]);
        t.extend([Vec3::new(k as f32, 0.0, 0.0), Vec3::X]);
    }
    Clip::new(sk, 0.5, r, t).unwrap()
}

fn angle_y(q: Quat) -> f32 {
    let (axis, angle) = q.to_axis_angle();
    (angle * axis.y.signum()).to_degrees()
}

#[test]
fn frames_are_exact_and_between_is_slerp_and_lerp() {
    let clip = turning(&[0.0, 90.0, 100.0]);
    let mut p = Pose::identity(2);
    clip.sample(0.5, Wrap::Clamp, &mut p).unwrap();
    assert_eq!(p.rotations[0], clip.frame(1).rotations[0]);
    assert_eq!(p.translations[0], Vec3::X);
    clip.sample(0.25 * 0.5, Wrap::Clamp, &mut p).unwrap();
    assert!((angle_y(p.rotations[0]) - 22.5).abs() < 1e-4);
    assert!((p.translations[0].x - 0.25).abs() < 1e-6);
    let want = slerp(clip.frame(1).rotations[0], clip.frame(2).rotations[0], 0.3);
    clip.sample(0.5 + 0.3 * 0.5, Wrap::Clamp, &mut p).unwrap();
    assert!(p.rotations[0].abs_diff_eq(want, 1e-6));
}

#[test]
fn interpolation_takes_the_short_way_round() {
    // -10° and 350° are one orientation: halfway is still -10°, not 170°.
    let clip = turning(&[-10.0, 350.0]);
    let mut p = Pose::identity(2);
    clip.sample(0.25, Wrap::Clamp, &mut p).unwrap();
    assert!(p.rotations[0].angle_between(Quat::from_rotation_y((-10f32).to_radians())) < 1e-3);
    // 170° to -170°: 20° apart through 180°, halfway is 180°.
    let clip = turning(&[170.0, -170.0]);
    clip.sample(0.25, Wrap::Clamp, &mut p).unwrap();
    assert!(p.rotations[0].angle_between(Quat::from_rotation_y(std::f32::consts::PI)) < 1e-3);
}

#[test]
fn clamp_and_loop() {
    let clip = turning(&[0.0, 30.0, 60.0, 90.0]); // duration 1.5 s
    let mut p = Pose::identity(2);
    clip.sample(-3.0, Wrap::Clamp, &mut p).unwrap();
    assert_eq!(p.rotations[0], clip.frame(0).rotations[0]);
    clip.sample(99.0, Wrap::Clamp, &mut p).unwrap();
    assert_eq!(p.rotations[0], clip.frame(3).rotations[0]);
    // Loop: 1.5 s wraps to 0, 1.75 s to 0.25 s, -0.25 s to 1.25 s.
    clip.sample(1.75, Wrap::Loop, &mut p).unwrap();
    assert!((angle_y(p.rotations[0]) - 15.0).abs() < 1e-3);
    clip.sample(-0.25, Wrap::Loop, &mut p).unwrap();
    assert!((angle_y(p.rotations[0]) - 75.0).abs() < 1e-3);
    assert!(matches!(
        clip.sample(f64::NAN, Wrap::Loop, &mut p),
        Err(ClipError::Time(_))
    ));
    let mut small = Pose::identity(1);
    assert!(matches!(
        clip.sample(0.0, Wrap::Clamp, &mut small),
        Err(ClipError::PoseSize {
            expected: 2,
            found: 1
        })
    ));
}

#[test]
fn resample_and_trim() {
    let clip = turning(&[0.0, 30.0, 60.0, 90.0, 120.0]); // 2 fps, 2 s
    let fast = clip.resample(8.0).unwrap();
    assert_eq!(fast.num_frames(), 17);
    assert_eq!(fast.frame_time(), 0.125);
    for k in 0..17 {
        let want = 30.0 * k as f32 / 4.0;
        assert!(
            (angle_y(fast.frame(k).rotations[0]) - want).abs() < 1e-3,
            "frame {k}"
        );
    }
    let slow = clip.resample(1.0).unwrap();
    assert_eq!(slow.num_frames(), 3);
    assert_eq!(slow.frame(1).rotations[0], clip.frame(2).rotations[0]);
    let part = clip.trim(0.5, 1.5).unwrap();
    assert_eq!(part.num_frames(), 3);
    assert_eq!(part.frame(0).rotations[0], clip.frame(1).rotations[0]);
    let off = clip.trim(0.25, 1.0).unwrap();
    assert_eq!(off.num_frames(), 2);
    assert!((angle_y(off.frame(0).rotations[0]) - 15.0).abs() < 1e-3);
    assert!(matches!(
        clip.trim(5.0, 6.0),
        Err(ClipError::Interval { .. })
    ));
    assert!(matches!(clip.resample(0.0), Err(ClipError::Fps(_))));
    assert!(matches!(
        clip.resample(1e12),
        Err(ClipError::TooLarge { .. })
    ));
}

#[test]
fn resampled_real_clip_keeps_its_frames() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let clip = read_bvh(dir.join("bvh/games105_walk_forward.bvh"))
        .unwrap()
        .clip; // 100 fps
    let half = clip.resample(50.0).unwrap();
    // 100 frames are 0.99 s: 50 frames every 0.02 s, and a 51st at 1.0 s that holds
    // the last frame's pose (the last key is part of the clip).
    assert_eq!(half.num_frames(), 51);
    let last = clip.frame(clip.num_frames() - 1).rotations;
    for (a, b) in half.frame(50).rotations.iter().zip(last) {
        assert_eq!(a, b);
    }
    for k in 0..50 {
        for (a, b) in half
            .frame(k)
            .rotations
            .iter()
            .zip(clip.frame(2 * k).rotations)
        {
            assert!(a.dot(*b).abs() > 1.0 - 1e-6);
        }
    }
}

#[test]
fn world_positions_of_all_frames_match_frame_by_frame_fk() {
    let clip = turning(&[0.0, 90.0]);
    let mut all = vec![Vec3::ZERO; 4];
    clip.world_positions(0..2, &mut all).unwrap();
    assert!(all[3].abs_diff_eq(Vec3::new(1.0, 0.0, -1.0), 1e-6));
    let mut m = vec![Mat4::IDENTITY; 4];
    clip.world_matrices(0..2, &mut m).unwrap();
    let mut one = vec![Vec3::ZERO; 2];
    clip.world_positions(1..2, &mut one).unwrap();
    assert_eq!(one[1], all[3]);
    assert!(matches!(
        clip.world_positions(1..3, &mut all),
        Err(ClipError::Frames { .. })
    ));
    assert_eq!(m[3].w_axis.truncate(), all[3]);
    let mut at = vec![Vec3::ZERO; 4];
    clip.world_positions_at(&[0.5, 0.25], Wrap::Clamp, &mut at)
        .unwrap();
    assert!(at[1].abs_diff_eq(all[3], 1e-6));
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert!(
        at[3].abs_diff_eq(Vec3::new(0.5 + h, 0.0, -h), 1e-5),
        "{}",
        at[3]
    );
    assert!(matches!(
        clip.world_positions_at(&[0.0], Wrap::Clamp, &mut at),
        Err(ClipError::Length { .. })
    ));
    let (lo, hi) = clip.bounds().unwrap();
    assert!(
        lo.abs_diff_eq(Vec3::new(0.0, 0.0, -1.0), 1e-6)
            && hi.abs_diff_eq(Vec3::new(1.0, 0.0, 0.0), 1e-6)
    );
}

#[test]
fn pose_distance_sums_squared_joint_distances() {
    let clip = turning(&[0.0, 90.0]);
    let sk = clip.skeleton();
    let (mut a, mut b) = (vec![Mat4::IDENTITY; 2], vec![Mat4::IDENTITY; 2]);
    forward_kinematics(sk, clip.frame(0), &mut a).unwrap();
    forward_kinematics(sk, clip.frame(1), &mut b).unwrap();
    // Root moved by 1; tip from (1,0,0) to (1,0,-1): 1 + 1.
    let d = pose_distance(sk, &a, sk, &b).unwrap();
    assert!((d - 2.0).abs() < 1e-6, "{d}");
    assert_eq!(pose_distance(sk, &a, sk, &a).unwrap(), 0.0);
    let other = Skeleton::new(vec![
        JointDef::new("x", None, Vec3::ZERO),
        JointDef::end_site("tip", 0, Vec3::X),
    ])
    .unwrap();
    assert_eq!(
        pose_distance(sk, &a, &other, &b),
        Err(PoseError::DifferentSkeletons)
    );
    assert!(matches!(
        forward_kinematics(sk, clip.frame(0), &mut [Mat4::IDENTITY; 1]),
        Err(PoseError::Length { .. })
    ));
}

#[test]
fn model_inverses_take_world_points_into_joint_frames() {
    let clip = turning(&[0.0, 90.0]);
    let mut m = vec![Mat4::IDENTITY; 2];
    forward_kinematics(clip.skeleton(), clip.frame(1), &mut m).unwrap();
    let mut inv = vec![Mat4::IDENTITY; 2];
    osteon::pose::model_inverses(&m, &mut inv).unwrap();
    for (a, b) in m.iter().zip(&inv) {
        assert!((*a * *b).abs_diff_eq(Mat4::IDENTITY, 1e-6));
    }
    let tip_world = m[1].w_axis.truncate();
    assert!(inv[1]
        .transform_point3(tip_world)
        .abs_diff_eq(Vec3::ZERO, 1e-6));
}

#[test]
fn moving_the_roots_moves_every_frame_and_writes_back_the_same() {
    for name in [
        "lecture_arm.bvh",
        "root_offset_positions.bvh",
        "channel_layouts.bvh",
    ] {
        let clip = read_bvh(common::test_file(name)).unwrap().clip;
        let mut moved = clip.clone();
        let d = Vec3::new(1.0, -2.0, 3.0);
        moved.move_roots(d);
        assert!(moved.has_source_channels());
        let (mut a, mut b) = (
            vec![Mat4::IDENTITY; clip.num_joints()],
            vec![Mat4::IDENTITY; clip.num_joints()],
        );
        for f in 0..clip.num_frames() {
            forward_kinematics(clip.skeleton(), clip.frame(f), &mut a).unwrap();
            forward_kinematics(moved.skeleton(), moved.frame(f), &mut b).unwrap();
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    (y.w_axis.truncate() - x.w_axis.truncate() - d).length() < 1e-4,
                    "{name}"
                );
            }
        }
        // Written and read back, the moved clip is the moved motion.
        let mut text = Vec::new();
        osteon::io::bvh::write_bvh_to(&mut text, &moved).unwrap();
        let back = osteon::io::bvh::parse_bvh(&text, &Default::default())
            .unwrap()
            .clip;
        for f in 0..clip.num_frames() {
            forward_kinematics(back.skeleton(), back.frame(f), &mut a).unwrap();
            forward_kinematics(moved.skeleton(), moved.frame(f), &mut b).unwrap();
            for (x, y) in a.iter().zip(&b) {
                assert!(x.w_axis.abs_diff_eq(y.w_axis, 1e-4), "{name}");
            }
        }
    }
}

#[test]
fn world_positions_and_matrices_of_real_clips_match_an_f64_chain() {
    // Both forward kinematics (quaternions for positions, matrices for matrices; on
    // all cores for long clips) against products in f64: within 1e-6 of the reach.
    for path in common::real_bvh_files() {
        let clip = read_bvh(&path).unwrap().clip;
        let (f, j) = (clip.num_frames(), clip.num_joints());
        let mut pos = vec![Vec3::ZERO; f * j];
        clip.world_positions(0..f, &mut pos).unwrap();
        let mut m = vec![Mat4::IDENTITY; f * j];
        clip.world_matrices(0..f, &mut m).unwrap();
        let parents = clip.skeleton().parents();
        let (mut reach, mut err_p, mut err_m) = (0.0f64, 0.0f64, 0.0f64);
        for fr in 0..f {
            let pose = clip.frame(fr);
            let mut wq = vec![glam::DQuat::IDENTITY; j];
            let mut wp = vec![glam::DVec3::ZERO; j];
            for i in 0..j {
                let (q, t) = (
                    pose.rotations[i].as_dquat(),
                    pose.translations[i].as_dvec3(),
                );
                (wq[i], wp[i]) = match parents[i] {
                    p if p < 0 => (q, t),
                    p => (wq[p as usize] * q, wp[p as usize] + wq[p as usize] * t),
                };
                reach = reach.max(wp[i].length());
                err_p = err_p.max((pos[fr * j + i].as_dvec3() - wp[i]).length());
                err_m = err_m.max((m[fr * j + i].w_axis.truncate().as_dvec3() - wp[i]).length());
            }
        }
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            err_p < 1e-6 * reach && err_m < 1e-6 * reach,
            "{name}: {err_p} {err_m} of {reach}"
        );
    }
}
