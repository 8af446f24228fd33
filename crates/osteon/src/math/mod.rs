//! Math for skeletons: rigid transforms, Euler angles as BVH channels give them, and
//! quaternion interpolation. Vectors, quaternions and matrices are glam's.

pub mod dual_quat;
pub mod euler;
pub mod interp;
pub mod sincos;
pub mod transform;
pub mod transpose;

pub use dual_quat::DualQuat;
pub use euler::{euler_to_quat, quat_to_euler, quat_to_euler_near, Axis};
pub use interp::{nlerp, slerp, smoothstep, SlerpWeights};
pub use transform::Transform;
