//! Quaternion interpolation on the shortest arc.
//!
//! Slerp: `slerp(a, b, t) = sin((1-t)θ)/sin θ · a + sin(tθ)/sin θ · b`, `cos θ = a·b`,
//! after `b` is negated when `a·b < 0` (the hemisphere check: `b` and `-b` are the same
//! rotation, and only one of them is the short way round).
//!
//! For the small angles between neighbouring frames the weights are computed without
//! trigonometry, from the series of Eberly ("A fast and accurate algorithm for
//! computing SLERP", 2011): with `x = cos θ`,
//! `sin(tθ)/sin θ = Σ_i b_i(t) (x - 1)^i`, `b_0 = t`, `b_i = b_{i-1} (t² - i²) / (i (2i + 1))`.
//! The coefficients depend on `t` alone, so [`SlerpWeights`] computes them once for a
//! whole pose; each joint then costs a dot product and two short polynomials.

use glam::{Quat, Vec4};

/// Below this `cos θ` (θ above about 18°) the series would need many terms; the
/// trigonometric form is used instead.
const SERIES_MIN_COS: f32 = 0.95;
/// Terms kept: each is below 0.025 times the one before for `x >= 0.95`, so six terms
/// leave an error under 1e-9.
const TERMS: usize = 6;

/// Slerp weights for one interpolation parameter `t`, reusable for every joint of a pose.
#[derive(Clone, Copy, Debug)]
pub struct SlerpWeights {
    t: f32,
    start: [f32; TERMS], // coefficients for the weight of `a`, parameter 1 - t
    end: [f32; TERMS],   // coefficients for the weight of `b`, parameter t
}

fn series(t: f32) -> [f32; TERMS] {
    let mut c = [0.0f32; TERMS];
    let mut b = t as f64;
    c[0] = b as f32;
    let t2 = (t as f64) * (t as f64);
    for (i, ci) in c.iter_mut().enumerate().skip(1) {
        let fi = i as f64;
        b *= (t2 - fi * fi) / (fi * (2.0 * fi + 1.0));
        *ci = b as f32;
    }
    c
}

#[inline(always)]
fn horner(c: &[f32; TERMS], u: f32) -> f32 {
    let mut acc = c[TERMS - 1];
    for i in (0..TERMS - 1).rev() {
        // Not mul_add: without FMA in the target that is a call to libm's fmaf.
        acc = acc * u + c[i];
    }
    acc
}

impl SlerpWeights {
    pub fn new(t: f32) -> Self {
        SlerpWeights {
            t,
            start: series(1.0 - t),
            end: series(t),
        }
    }

    pub fn t(&self) -> f32 {
        self.t
    }

    /// Slerp from `a` to `b` on the shortest arc.
    #[inline]
    pub fn apply(&self, a: Quat, b: Quat) -> Quat {
        let (va, mut vb) = (Vec4::from(a), Vec4::from(b));
        let mut x = va.dot(vb);
        if x < 0.0 {
            x = -x;
            vb = -vb;
        }
        let (wa, wb) = if x >= SERIES_MIN_COS {
            let u = x - 1.0;
            (horner(&self.start, u), horner(&self.end, u))
        } else {
            let theta = x.min(1.0).acos();
            let inv = 1.0 / theta.sin();
            (
                ((1.0 - self.t) * theta).sin() * inv,
                (self.t * theta).sin() * inv,
            )
        };
        Quat::from_vec4(va * wa + vb * wb)
    }
}

/// `3x² - 2x³` on `x` clamped to [0, 1]: a weight that eases in and out (blends of
/// keys and of foot pins).
pub fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Spherical linear interpolation on the shortest arc; `t = 0` gives `a`, `t = 1`
/// gives `b` (or `-b`, the same rotation).
pub fn slerp(a: Quat, b: Quat, t: f32) -> Quat {
    SlerpWeights::new(t).apply(a, b)
}

/// Normalised linear interpolation on the shortest arc: cheaper than slerp, same path,
/// not constant speed.
pub fn nlerp(a: Quat, b: Quat, t: f32) -> Quat {
    let (va, mut vb) = (Vec4::from(a), Vec4::from(b));
    if va.dot(vb) < 0.0 {
        vb = -vb;
    }
    Quat::from_vec4(va.lerp(vb, t).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, Vec3};

    /// Textbook slerp in f64, the reference.
    fn slerp_f64(a: Quat, b: Quat, t: f64) -> DQuat {
        let a = DQuat::from_xyzw(a.x as f64, a.y as f64, a.z as f64, a.w as f64);
        let mut b = DQuat::from_xyzw(b.x as f64, b.y as f64, b.z as f64, b.w as f64);
        let mut d = a.dot(b);
        if d < 0.0 {
            b = -b;
            d = -d;
        }
        if d > 1.0 - 1e-15 {
            return a;
        }
        let th = d.acos();
        let s = th.sin();
        a * (((1.0 - t) * th).sin() / s) + b * ((t * th).sin() / s)
    }

    #[test]
    fn wraps_the_short_way() {
        // -10° and 350° are the same rotation: halfway is -10°, not 170°.
        let a = Quat::from_rotation_y((-10f32).to_radians());
        let b = Quat::from_rotation_y(350f32.to_radians());
        let mid = slerp(a, b, 0.5);
        assert!(mid.angle_between(a) < 1e-3, "{mid:?}");
        let c = Quat::from_rotation_y(30f32.to_radians());
        let m = slerp(a, c, 0.5);
        assert!(m.angle_between(Quat::from_rotation_y(10f32.to_radians())) < 1e-4);
        let n = nlerp(a, b, 0.5);
        assert!(n.angle_between(a) < 1e-3);
    }

    #[test]
    fn within_1e6_of_f64_slerp_over_all_angles() {
        let axis = Vec3::new(0.3, -0.8, 0.5).normalize();
        let base = Quat::from_axis_angle(Vec3::new(1.0, 1.0, 0.0).normalize(), 0.7);
        let mut worst = 0.0f64;
        for k in 0..=400 {
            let angle = k as f32 * std::f32::consts::PI / 400.0 * 1.999;
            let b = base * Quat::from_axis_angle(axis, angle);
            for j in 0..=20 {
                let t = j as f32 / 20.0;
                let got = slerp(base, b, t);
                let want = slerp_f64(base, b, t as f64);
                let e = (got.x as f64 - want.x)
                    .abs()
                    .max((got.y as f64 - want.y).abs())
                    .max((got.z as f64 - want.z).abs())
                    .max((got.w as f64 - want.w).abs());
                worst = worst.max(e);
            }
        }
        assert!(worst < 1e-6, "worst component error {worst}");
    }

    #[test]
    fn constant_angular_speed() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_z(1.2);
        for j in 0..=10 {
            let t = j as f32 / 10.0;
            let q = slerp(a, b, t);
            assert!((q.angle_between(a) - 1.2 * t).abs() < 1e-5);
        }
    }
}
