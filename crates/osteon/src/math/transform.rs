//! A local transform: rotation quaternion, translation and scale.
//!
//! Composition of rigid transforms follows `q_ab = q_a q_b`, `t_ab = q_a t_b + t_a`:
//! applying `a * b` to a point applies `b` first, then `a`, like matrices.

use glam::{Mat4, Quat, Vec3};

/// Rotation, translation and scale, applied as scale first, then rotation, then
/// translation: `p' = t + q (s * p)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub rotation: Quat,
    pub translation: Vec3,
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        rotation: Quat::IDENTITY,
        translation: Vec3::ZERO,
        scale: Vec3::ONE,
    };

    /// A rigid transform (unit scale).
    pub fn from_rotation_translation(rotation: Quat, translation: Vec3) -> Self {
        Transform {
            rotation,
            translation,
            scale: Vec3::ONE,
        }
    }

    pub fn from_translation(translation: Vec3) -> Self {
        Self::from_rotation_translation(Quat::IDENTITY, translation)
    }

    /// `self * other`: `other` applied first. Exact when `self.scale` is uniform (or
    /// `other` has no rotation); a non-uniform scale followed by a rotation is a shear,
    /// which no Transform can hold: use matrices (`to_mat4`) for those chains.
    pub fn mul(&self, other: &Transform) -> Transform {
        Transform {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * (self.scale * other.translation) + self.translation,
            scale: self.scale * other.scale,
        }
    }

    /// The inverse, exact for uniform scale: `s' = 1/s`, `q' = q^-1`, `t' = -q'(t)/s`.
    pub fn inverse(&self) -> Transform {
        let rotation = self.rotation.inverse();
        let scale = self.scale.recip();
        Transform {
            rotation,
            translation: scale * (rotation * -self.translation),
            scale,
        }
    }

    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation * (self.scale * p) + self.translation
    }

    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.rotation * (self.scale * v)
    }

    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// Decomposes an affine matrix without shear into scale, rotation and translation.
    pub fn from_mat4(m: &Mat4) -> Transform {
        let (scale, rotation, translation) = m.to_scale_rotation_translation();
        Transform {
            rotation,
            translation,
            scale,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.rotation.is_finite() && self.translation.is_finite() && self.scale.is_finite()
    }
}

impl std::ops::Mul for Transform {
    type Output = Transform;
    fn mul(self, rhs: Transform) -> Transform {
        Transform::mul(&self, &rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composition_matches_matrices() {
        let a = Transform {
            rotation: Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0),
            translation: Vec3::new(1.0, -2.0, 3.0),
            scale: Vec3::splat(1.5),
        };
        let b = Transform {
            rotation: Quat::from_euler(glam::EulerRot::ZYX, -0.7, 0.2, 0.9),
            translation: Vec3::new(-4.0, 0.5, 2.0),
            scale: Vec3::new(0.5, 2.0, 1.0),
        };
        let m = a.to_mat4() * b.to_mat4();
        let ab = (a * b).to_mat4();
        assert!(m.abs_diff_eq(ab, 1e-5), "{m} vs {ab}");
        let p = Vec3::new(0.3, 0.1, -0.8);
        assert!((a * b)
            .transform_point(p)
            .abs_diff_eq(a.transform_point(b.transform_point(p)), 1e-5));
    }

    #[test]
    fn inverse_undoes() {
        let a = Transform {
            rotation: Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 1.2),
            translation: Vec3::new(1.0, -2.0, 3.0),
            scale: Vec3::splat(2.0),
        };
        let id = a * a.inverse();
        assert!(id.to_mat4().abs_diff_eq(Mat4::IDENTITY, 1e-5));
        let m = Transform::from_mat4(&a.to_mat4());
        assert!(m.to_mat4().abs_diff_eq(a.to_mat4(), 1e-5));
    }
}
