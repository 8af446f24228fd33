//! The rigid motion in the floor plane that best lays point cloud `b` on point cloud
//! `a` (Kovar et al. 2002, §3.1): `min_{θ, t} Σ w |a_i - (R_y(θ) b_i + t)|²` with `t`
//! in the floor (Y up). With `ā`, `b̄` the weighted means in x and z and the primed
//! sums taken about them,
//!
//! `C = Σ w (a_x b_x + a_z b_z) - W (ā_x b̄_x + ā_z b̄_z)`,
//! `S = Σ w (a_x b_z - a_z b_x) - W (ā_x b̄_z - ā_z b̄_x)`,
//!
//! the turn is `θ = atan2(S, C)` (`R_y(θ)` takes `x` to `(cos θ, 0, -sin θ)`), the shift
//! `t = ā - R_y(θ) b̄`, and the smallest sum
//! `Σ w |a|² - W |ā|² + Σ w |b|² - W |b̄|² - 2 (Σ w a_y b_y + √(C² + S²))`.

use glam::{Quat, Vec3};

/// `a - b` wrapped to `(-π, π]`: the turn from facing `b` to facing `a`.
pub fn angle_diff(a: f32, b: f32) -> f32 {
    use std::f32::consts::PI;
    let d = (a - b).rem_euclid(2.0 * PI);
    if d > PI {
        d - 2.0 * PI
    } else {
        d
    }
}

/// A turn about the vertical and a floor translation: `p ↦ R_y(angle) p + (x, 0, z)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorAlign {
    pub angle: f32,
    pub x: f32,
    pub z: f32,
}

impl FloorAlign {
    pub const IDENTITY: FloorAlign = FloorAlign {
        angle: 0.0,
        x: 0.0,
        z: 0.0,
    };

    pub fn rotation(&self) -> Quat {
        Quat::from_rotation_y(self.angle)
    }

    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation() * p + Vec3::new(self.x, 0.0, self.z)
    }

    /// `self ∘ other`: `other` first.
    pub fn then_after(&self, other: &FloorAlign) -> FloorAlign {
        let t = self.apply(Vec3::new(other.x, 0.0, other.z));
        FloorAlign {
            angle: self.angle + other.angle,
            x: t.x,
            z: t.z,
        }
    }
}

/// The sums the closed form needs, of two clouds of equal weight `w`: gathered once,
/// they give the alignment and the distance ([`Sums::solve`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sums {
    /// Total weight.
    pub w: f64,
    /// Σ a_x, Σ a_z, Σ b_x, Σ b_z.
    pub ax: f64,
    pub az: f64,
    pub bx: f64,
    pub bz: f64,
    /// Σ |a|², Σ |b|².
    pub aa: f64,
    pub bb: f64,
    /// Σ (a_x b_x + a_z b_z), Σ (a_x b_z - a_z b_x), Σ a_y b_y.
    pub p: f64,
    pub q: f64,
    pub y: f64,
}

impl Sums {
    /// The sums of clouds `a` and `b` (pairs, weight 1 each).
    pub fn of(a: &[Vec3], b: &[Vec3]) -> Sums {
        let mut s = Sums::default();
        for (a, b) in a.iter().zip(b) {
            let (a, b) = (a.as_dvec3(), b.as_dvec3());
            s.w += 1.0;
            s.ax += a.x;
            s.az += a.z;
            s.bx += b.x;
            s.bz += b.z;
            s.aa += a.length_squared();
            s.bb += b.length_squared();
            s.p += a.x * b.x + a.z * b.z;
            s.q += a.x * b.z - a.z * b.x;
            s.y += a.y * b.y;
        }
        s
    }

    /// The best alignment of `b` on `a` and the smallest weighted sum of squared
    /// distances after it.
    pub fn solve(&self) -> (FloorAlign, f64) {
        let w = self.w.max(1e-300);
        let (ax, az, bx, bz) = (self.ax / w, self.az / w, self.bx / w, self.bz / w);
        let c = self.p - w * (ax * bx + az * bz);
        let s = self.q - w * (ax * bz - az * bx);
        let angle = s.atan2(c);
        let (sin, cos) = angle.sin_cos();
        // t = ā - R b̄ in the floor: (R b)_x = c b_x + s b_z, (R b)_z = -s b_x + c b_z.
        let x = ax - (cos * bx + sin * bz);
        let z = az - (-sin * bx + cos * bz);
        let d = self.aa - w * (ax * ax + az * az) + self.bb
            - w * (bx * bx + bz * bz)
            - 2.0 * (self.y + (c * c + s * s).sqrt());
        (
            FloorAlign {
                angle: angle as f32,
                x: x as f32,
                z: z as f32,
            },
            d.max(0.0),
        )
    }
}

/// The best alignment of cloud `b` on cloud `a` (pairs of points, equal weights) and
/// the root mean square distance after it.
pub fn align(a: &[Vec3], b: &[Vec3]) -> (FloorAlign, f32) {
    let s = Sums::of(a, b);
    let (t, d) = s.solve();
    (t, (d / s.w.max(1.0)).sqrt() as f32)
}
