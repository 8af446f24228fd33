//! Oriented boxes: a centre, three orthonormal axes and half extents along them.
//!
//! Fitted to points as the smaller of two boxes: about the points' principal axes
//! (the eigenvectors of their covariance) and about the frame's own axes (a bone's
//! frame is often aligned with it). The extents are the points' extremes along each
//! axis, so every point is inside: the fit is conservative.

use crate::math::eigen::jacobi_eigen;
use glam::{DMat3, DVec3, Mat3, Mat4, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    pub centre: Vec3,
    /// Unit axes by columns.
    pub axes: Mat3,
    pub half: Vec3,
}

impl Obb {
    pub fn volume(&self) -> f64 {
        8.0 * self.half.as_dvec3().element_product()
    }

    /// Whether `p` lies inside, `slack` allowed beyond each face.
    pub fn contains(&self, p: Vec3, slack: f32) -> bool {
        let d = self.axes.transpose() * (p - self.centre);
        (d.abs() - self.half).max_element() <= slack
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let mut out = [Vec3::ZERO; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            *c = self.centre + self.axes * (s * self.half);
        }
        out
    }

    /// The box moved by a rigid transform scaled by at most `scale` (the axes stay
    /// unit, the extents grow by `scale`).
    pub fn transformed(&self, m: &Mat4, scale: f32) -> Obb {
        let r = Mat3::from_mat4(*m);
        let axes = Mat3::from_cols(
            (r * self.axes.x_axis).normalize_or(Vec3::X),
            (r * self.axes.y_axis).normalize_or(Vec3::Y),
            (r * self.axes.z_axis).normalize_or(Vec3::Z),
        );
        Obb {
            centre: m.transform_point3(self.centre),
            axes,
            half: self.half * scale,
        }
    }
}

/// The smaller of the principal-axes box and the frame-aligned box. `None` without
/// points.
pub fn fit_obb(points: &[DVec3]) -> Option<Obb> {
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f64;
    let mean = points.iter().copied().sum::<DVec3>() / n;
    let mut cov = [0.0f64; 9];
    for p in points {
        let d = *p - mean;
        let d = [d.x, d.y, d.z];
        for i in 0..3 {
            for j in 0..3 {
                cov[i * 3 + j] += d[i] * d[j] / n;
            }
        }
    }
    let mut v = [0.0f64; 9];
    jacobi_eigen(&mut cov, &mut v, 3, 32);
    let col = |i: usize| DVec3::new(v[i], v[3 + i], v[6 + i]).normalize_or(DVec3::X);
    let (e0, e1) = (col(0), col(1));
    // Orthonormal and right-handed whatever the eigen solver's rounding.
    let e1 = (e1 - e0 * e0.dot(e1)).normalize_or(e0.any_orthonormal_vector());
    let principal = DMat3::from_cols(e0, e1, e0.cross(e1));
    [principal, DMat3::IDENTITY]
        .into_iter()
        .map(|axes| box_along(points, axes))
        .min_by(|a, b| a.volume().total_cmp(&b.volume()))
}

fn box_along(points: &[DVec3], axes: DMat3) -> Obb {
    let t = axes.transpose();
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in points {
        let q = t * *p;
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let centre = axes * ((lo + hi) * 0.5);
    let half = (hi - lo) * 0.5;
    // f32 storage: a hair of slack so that no point falls out by rounding.
    let pad = 1e-6 * half.max_element().max(centre.abs().max_element()) + 1e-12;
    Obb {
        centre: centre.as_vec3(),
        axes: axes.as_mat3(),
        half: (half + DVec3::splat(pad)).as_vec3(),
    }
}
