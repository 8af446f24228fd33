//! Automatic rigging: skin weights computed from a mesh and a skeleton in the same
//! bind pose, and a body generated around a skeleton that has no mesh.

pub mod body;
pub mod distance;

pub use body::{body, BodyError, BodyOptions};
pub use distance::{bones_in_pose, distance_weights, Bone};
