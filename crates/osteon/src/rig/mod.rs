//! Automatic rigging: skin weights computed from a mesh and a skeleton in the same
//! bind pose.

pub mod distance;

pub use distance::{bones_in_pose, distance_weights, Bone};
