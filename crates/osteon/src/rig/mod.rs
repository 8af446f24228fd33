//! Automatic rigging: skin weights computed from a mesh and a skeleton in the same
//! bind pose, and a body generated around a skeleton that has no mesh.

pub mod aabb_tree;
pub mod body;
pub mod distance;
pub mod fit;
pub mod heat;
pub mod laplacian;
pub mod marching_tetrahedra;

pub use body::{body, rigged_body, BodyError, BodyOptions, RiggedBodyError};
pub use distance::{
    bind_positions, bones_at, bones_in_pose, distance_weights, distance_weights_at, rest_positions,
    rest_size, Bone,
};
pub use fit::{check_overlap, fit, fitted_clip, fitted_skeleton};
pub use heat::{
    heat_weights, heat_weights_at, heat_weights_with_progress, HeatError, HeatOptions, HeatPhase,
    HeatReport, HeatTimings,
};
