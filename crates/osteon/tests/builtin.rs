//! The built-in clips: the lecture's robot arm and a walker that reads as walking.

use glam::{Mat4, Vec3};
use osteon::builtin::{robot, walker};
use osteon::forward_kinematics;

fn positions(clip: &osteon::Clip, f: usize) -> Vec<Vec3> {
    let mut m = vec![Mat4::IDENTITY; clip.num_joints()];
    forward_kinematics(clip.skeleton(), clip.frame(f), &mut m).unwrap();
    m.iter().map(|m| m.w_axis.truncate()).collect()
}

#[test]
fn robot_is_the_lecture_arm() {
    let c = robot();
    let sk = c.skeleton();
    assert_eq!(
        sk.names(),
        [
            "Bras",
            "AvantBras",
            "PinceHaut",
            "PinceHaut_end",
            "PinceBas",
            "PinceBas_end"
        ]
    );
    for j in [0, 1, 2, 4] {
        assert_eq!(sk.dof(j), (1, 0));
        assert_eq!(sk.channels(j).to_string(), "Zrotation");
    }
    assert_eq!(sk.offset(0), Vec3::new(20.0, 20.0, 0.0));
    // The arm stays in the plane z = 0 and keeps its bone lengths.
    for f in 0..c.num_frames() {
        let p = positions(&c, f);
        assert!(p.iter().all(|v| v.z.abs() < 1e-4));
        assert!(((p[1] - p[0]).length() - 80.0).abs() < 1e-3);
    }
}

#[test]
fn walker_walks() {
    let c = walker();
    let sk = c.skeleton();
    let real = (0..sk.len()).filter(|&j| !sk.is_end_site(j)).count();
    assert_eq!(real, 21);
    let find = |n: &str| sk.find(n).unwrap();
    let (hips, lfoot, rfoot, lhand, rhand) = (
        find("Hips"),
        find("LeftFoot"),
        find("RightFoot"),
        find("LeftHand"),
        find("RightHand"),
    );
    let (ltoe, rtoe) = (find("LeftToe_end"), find("RightToe_end"));
    let mut lead_changes = 0;
    let mut corr = (0.0f32, 0.0f32, 0.0f32);
    let mut last_lead = 0.0f32;
    let first = positions(&c, 0);
    let last = positions(&c, c.num_frames() - 1);
    // Moves forward (+Z) at about 1.2 m/s, upright.
    let speed = (last[hips].z - first[hips].z) / c.duration() as f32;
    assert!((speed - 120.0).abs() < 1.0, "{speed}");
    for f in 0..c.num_frames() {
        let p = positions(&c, f);
        // Some foot touches the ground, none goes through it.
        let lowest = [lfoot, rfoot, ltoe, rtoe]
            .iter()
            .map(|&j| p[j].y)
            .fold(f32::MAX, f32::min);
        assert!(lowest.abs() < 1e-3, "frame {f}: lowest foot at {lowest}");
        assert!(p[hips].y > 80.0 && p[hips].y < 100.0);
        // Feet swap the lead; the hand on the side of the leading foot is behind.
        let lead = p[lfoot].z - p[rfoot].z;
        if lead * last_lead < 0.0 {
            lead_changes += 1;
        }
        let hands = p[lhand].z - p[rhand].z;
        corr.0 += lead * hands;
        corr.1 += lead * lead;
        corr.2 += hands * hands;
        last_lead = lead;
    }
    // The arms swing against the legs: the hand on the side of the leading foot is
    // behind (a strongly negative correlation over the clip).
    let r = corr.0 / (corr.1 * corr.2).sqrt();
    assert!(r < -0.8, "correlation of foot and hand lead: {r}");
    // Two cycles: four steps.
    assert!((3..=5).contains(&lead_changes), "{lead_changes}");
}
