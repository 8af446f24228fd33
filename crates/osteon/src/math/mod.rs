//! Math for skeletons: rigid transforms, Euler angles as BVH channels give them, and
//! quaternion interpolation. Vectors, quaternions and matrices are glam's.

pub mod dual_quat;
pub mod eigen;
pub mod euler;
pub mod interp;
pub mod sincos;
pub mod transform;
pub mod transpose;

pub use dual_quat::DualQuat;
pub use euler::{euler_to_quat, quat_to_euler, quat_to_euler_near, Axis};
pub use interp::{nlerp, slerp, smoothstep, SlerpWeights};
pub use transform::Transform;

/// `1/√x` for `x > 0` from the hardware's reciprocal square root (12 bits) and one
/// Newton step, `y (3 - x y²) / 2`: about 2e-7 relative, without the latency of a
/// square root and a division (what FABRIK's point passes wait on).
#[inline(always)]
pub fn inv_sqrt(x: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        // SSE is part of every x86-64.
        use std::arch::x86_64::{_mm_cvtss_f32, _mm_rsqrt_ss, _mm_set_ss};
        let y = unsafe { _mm_cvtss_f32(_mm_rsqrt_ss(_mm_set_ss(x))) };
        0.5 * y * (3.0 - x * y * y)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        1.0 / x.sqrt()
    }
}
