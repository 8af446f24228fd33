//! Unit dual quaternions for rigid transforms: `q̂ = r + ε d` with `r` the rotation and
//! `d = ½ (0, t) r`. Blending them and normalising (dual quaternion skinning, Kavan
//! et al. 2008) interpolates rotations without the collapse of blended matrices.

use glam::{Quat, Vec3, Vec4};

/// `repr(C)`: the skinning kernels read `real` then `dual` as eight floats.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct DualQuat {
    pub real: Quat,
    pub dual: Vec4,
}

impl DualQuat {
    pub const IDENTITY: DualQuat = DualQuat {
        real: Quat::IDENTITY,
        dual: Vec4::ZERO,
    };

    /// The rigid transform "rotate by `r`, then translate by `t`".
    pub fn from_rotation_translation(r: Quat, t: Vec3) -> DualQuat {
        let d = Quat::from_xyzw(t.x, t.y, t.z, 0.0) * r;
        DualQuat {
            real: r,
            dual: Vec4::from(d) * 0.5,
        }
    }

    /// The translation: `t = 2 d r*`.
    pub fn translation(&self) -> Vec3 {
        let t = Quat::from_vec4(self.dual) * self.real.conjugate();
        Vec3::new(t.x, t.y, t.z) * 2.0
    }

    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.real * p + self.translation()
    }
}
