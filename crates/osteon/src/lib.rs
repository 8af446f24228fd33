//! osteon: skeleton-based character animation.
//!
//! The layers, bottom up: [`math`] (transforms, Euler angles, slerp), [`skeleton`]
//! (the joint tree as flat arrays), [`pose`] (forward kinematics), [`clip`] (frames and
//! sampling), [`io`] (BVH), and [`builtin`] (clips made by code for demos and tests).
//!
//! Conventions: right-handed, Y up, the file's own units; BVH Euler angles are
//! intrinsic, multiplied in the channel order the file gives, degrees in files and
//! radians inside.

// Index loops read best in kernels that walk several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

pub mod builtin;
pub mod channels;
pub mod clip;
pub mod io;
pub mod math;
pub mod pose;
pub mod skeleton;

pub use channels::{Channel, ChannelLayout};
pub use clip::{Clip, ClipError, PositionMode, Wrap};
pub use glam;
pub use math::{Axis, Transform};
pub use pose::{forward_kinematics, pose_distance, Pose, PoseError, PoseRef};
pub use skeleton::{JointDef, Skeleton, SkeletonError};
