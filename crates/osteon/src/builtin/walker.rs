//! A humanoid of 21 joints with a procedural walk cycle, in centimetres, Y up, walking
//! towards +Z.
//!
//! The legs follow a sinusoidal gait: hip flexion, a knee that bends in the swing phase
//! (a 1-DOF joint, `CHANNELS 1 Xrotation`, like the elbows), an ankle that keeps the foot
//! near flat, arms swinging against the legs, and a pelvis that turns with the stride.
//! The root height is set each frame by forward kinematics so that the lower foot
//! touches the ground.

use super::Builder;
use crate::channels::ChannelLayout;
use crate::clip::{Clip, PositionMode};
use crate::math::Axis;
use crate::pose::forward_kinematics;
use crate::skeleton::Skeleton;
use glam::Mat4;
use std::f32::consts::{PI, TAU};

const FPS: f32 = 60.0;
const PERIOD: f32 = 1.1; // seconds per cycle (two steps)
const SPEED: f32 = 120.0; // centimetres per second
const CYCLES: usize = 2;

fn skeleton() -> Skeleton {
    let zxy = || ChannelLayout::rotation(&[Axis::Z, Axis::X, Axis::Y]);
    let hinge = || ChannelLayout::rotation(&[Axis::X]);
    let mut b = Builder::default();
    let hips = b.joint(
        "Hips",
        None,
        [0.0, 95.0, 0.0],
        ChannelLayout::root([Axis::Z, Axis::X, Axis::Y]),
    );
    let spine = b.joint("Spine", Some(hips), [0.0, 10.0, 0.0], zxy());
    let chest = b.joint("Chest", Some(spine), [0.0, 20.0, 0.0], zxy());
    let neck = b.joint("Neck", Some(chest), [0.0, 22.0, 0.0], zxy());
    let head = b.joint("Head", Some(neck), [0.0, 9.0, 1.0], zxy());
    b.end(head, [0.0, 16.0, 0.0]);
    for (side, sx) in [("Left", 1.0f32), ("Right", -1.0)] {
        let sh = b.joint(
            &format!("{side}Shoulder"),
            Some(chest),
            [6.0 * sx, 18.0, 0.0],
            zxy(),
        );
        let arm = b.joint(
            &format!("{side}Arm"),
            Some(sh),
            [11.0 * sx, 0.0, 0.0],
            zxy(),
        );
        // The rest pose holds the arms a little away from the body (an A-pose), so
        // that a body made around the skeleton keeps the hands off the thighs.
        let fore = b.joint(
            &format!("{side}ForeArm"),
            Some(arm),
            [7.0 * sx, -28.0, 0.0],
            hinge(),
        );
        let hand = b.joint(
            &format!("{side}Hand"),
            Some(fore),
            [6.0 * sx, -25.0, 0.0],
            zxy(),
        );
        b.end(hand, [2.0 * sx, -9.0, 0.0]);
    }
    for (side, sx) in [("Left", 1.0f32), ("Right", -1.0)] {
        let up = b.joint(
            &format!("{side}UpLeg"),
            Some(hips),
            [9.0 * sx, -5.0, 0.0],
            zxy(),
        );
        let leg = b.joint(&format!("{side}Leg"), Some(up), [0.0, -42.0, 0.0], hinge());
        let foot = b.joint(&format!("{side}Foot"), Some(leg), [0.0, -42.0, 0.0], zxy());
        let toe = b.joint(
            &format!("{side}Toe"),
            Some(foot),
            [0.0, -6.0, 12.0],
            hinge(),
        );
        b.end(toe, [0.0, 0.0, 6.0]);
    }
    Skeleton::new(b.joints).expect("a valid skeleton")
}

/// Channel values of one leg at gait phase `p` (0 at heel strike of this leg):
/// (hip ZXY, knee X, ankle ZXY, toe X), degrees. Positive X rotation swings a limb
/// backwards (the limbs hang along -Y, the walk goes to +Z).
fn leg(p: f32) -> ([f32; 3], f32, [f32; 3], f32) {
    let hip = -25.0 * p.cos(); // forward at heel strike, back at toe off
                               // Swing is the second half of the cycle; the knee folds most in mid-swing.
    let swing = (-(p.sin())).max(0.0);
    let knee = 5.0 + 60.0 * swing.powf(1.5);
    let ankle = -(hip + knee) * 0.85 + 8.0 * swing;
    let toe = 20.0 * (-(p - 0.45 * PI).sin()).max(0.0).powi(4);
    ([0.0, hip, 0.0], knee, [0.0, ankle, 0.0], toe)
}

/// Two walk cycles at 60 frames per second (133 frames; the last repeats the first
/// pose one stride further on).
pub fn walker() -> Clip {
    let sk = skeleton();
    let frames = (CYCLES as f32 * PERIOD * FPS).round() as usize + 1;
    let per_frame = sk.channel_count();
    let mut values = Vec::with_capacity(frames * per_frame);
    for f in 0..frames {
        let t = f as f32 / FPS;
        let p = TAU * t / PERIOD;
        let (l, r) = (leg(p), leg(p + PI));
        let arm = |q: f32| 18.0 * q.cos(); // opposite to the leg of the same side
        let turn = 6.0 * p.cos();
        #[rustfmt::skip]
        let row: Vec<f32> = [
            // Hips: position, then Z X Y rotation.
            &[0.0, 95.0, SPEED * t, 2.5 * (2.0 * p).cos(), 4.0, turn][..],
            &[0.0, 2.0, -0.5 * turn], // Spine
            &[0.0, 2.0, -0.5 * turn], // Chest
            &[0.0, -4.0, 0.0],        // Neck
            &[0.0, -2.0, 0.0],        // Head
            &[0.0, 0.0, 0.0], &[0.0, arm(p), 0.0], &[-15.0 - 10.0 * (0.5 + 0.5 * p.cos())], &[0.0, 0.0, 0.0],
            &[0.0, 0.0, 0.0], &[0.0, arm(p + PI), 0.0], &[-15.0 - 10.0 * (0.5 - 0.5 * p.cos())], &[0.0, 0.0, 0.0],
            &l.0, &[l.1], &l.2, &[l.3],
            &r.0, &[r.1], &r.2, &[r.3],
        ]
        .concat();
        debug_assert_eq!(row.len(), per_frame);
        values.extend_from_slice(&row);
    }
    // Drop the root so that the lower foot touches the ground (y = 0).
    let clip = Clip::from_channels(
        sk.clone(),
        1.0 / FPS as f64,
        values.clone(),
        PositionMode::Replace,
    )
    .expect("consistent sizes");
    let mut model = vec![Mat4::IDENTITY; sk.len()];
    let feet: Vec<usize> = (0..sk.len())
        .filter(|&i| sk.name(i).contains("Toe") || sk.name(i).ends_with("Foot"))
        .collect();
    for f in 0..frames {
        forward_kinematics(&sk, clip.frame(f), &mut model).expect("sizes match");
        let lowest = feet
            .iter()
            .map(|&i| model[i].w_axis.y)
            .fold(f32::INFINITY, f32::min);
        values[f * per_frame + 1] -= lowest;
    }
    Clip::from_channels(sk, 1.0 / FPS as f64, values, PositionMode::Replace)
        .expect("consistent sizes")
}
