//! The robot arm of the lecture the project grew from: an arm (Bras), a forearm
//! (AvantBras) and two gripper fingers (PinceHaut, PinceBas), each turning about Z, with
//! the offsets of the lecture's BVH. Four parameters animate it.

use super::Builder;
use crate::channels::ChannelLayout;
use crate::clip::{Clip, PositionMode};
use crate::math::Axis;
use crate::skeleton::Skeleton;
use std::f32::consts::TAU;

/// Four seconds at 30 frames per second: the arm swings, the forearm bends, the
/// gripper opens and closes twice. Units: the lecture's (centimetres).
pub fn robot() -> Clip {
    let z = || ChannelLayout::rotation(&[Axis::Z]);
    let mut b = Builder::default();
    let arm = b.joint("Bras", None, [20.0, 20.0, 0.0], z());
    let fore = b.joint("AvantBras", Some(arm), [80.0, 0.0, 0.0], z());
    let top = b.joint("PinceHaut", Some(fore), [50.0, 0.0, 0.0], z());
    b.end(top, [20.0, 4.0, 0.0]);
    let bottom = b.joint("PinceBas", Some(fore), [50.0, 0.0, 0.0], z());
    b.end(bottom, [20.0, -4.0, 0.0]);
    let skeleton = Skeleton::new(b.joints).expect("a valid skeleton");
    let fps = 30.0;
    let frames = 121;
    let mut values = Vec::with_capacity(frames * 4);
    for f in 0..frames {
        let t = f as f32 / fps;
        let s = t / 4.0; // one full cycle over the clip
        let a = 30.0 * (TAU * s).sin();
        let bend = 40.0 * (0.5 - 0.5 * (TAU * s).cos());
        let grip = 10.0 + 10.0 * (2.0 * TAU * s).sin();
        values.extend_from_slice(&[a, bend, grip, -grip]);
    }
    Clip::from_channels(skeleton, 1.0 / fps as f64, values, PositionMode::Replace)
        .expect("consistent sizes")
}
