//! Euler angles as BVH channels give them: intrinsic rotations multiplied in channel
//! order, `R = R_a0(θ0) R_a1(θ1) R_a2(θ2)`, for any sequence of up to three distinct
//! axes (the six Tait-Bryan orders, and the one- and two-axis joints of real files).
//!
//! Quaternion to Euler follows Bernardes and Viollet, "Quaternion to Euler angles
//! conversion: a direct, general and computationally efficient method" (PLoS ONE 2022),
//! computed in f64. Intrinsic `(a0, a1, a2)` equals extrinsic `(a2, a1, a0)` with the
//! angles reversed, which is the form the paper solves.

use glam::{DQuat, DVec3, Quat, Vec3, Vec4};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// A rotation axis of a BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X = 0,
    Y = 1,
    Z = 2,
}

impl Axis {
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_index(i: usize) -> Axis {
        match i {
            0 => Axis::X,
            1 => Axis::Y,
            _ => Axis::Z,
        }
    }

    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => Vec3::X,
            Axis::Y => Vec3::Y,
            Axis::Z => Vec3::Z,
        }
    }

    pub fn letter(self) -> char {
        ['X', 'Y', 'Z'][self.index()]
    }
}

/// The quaternion of one rotation about a principal axis, angle in radians.
#[inline]
pub fn axis_quat(axis: Axis, angle: f32) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    match axis {
        Axis::X => Quat::from_xyzw(s, 0.0, 0.0, c),
        Axis::Y => Quat::from_xyzw(0.0, s, 0.0, c),
        Axis::Z => Quat::from_xyzw(0.0, 0.0, s, c),
    }
}

/// `q * R_axis(θ)` given `(s, c)`, the sine and cosine of `θ/2`, without a general
/// quaternion product: with `q = (x, y, z, w)`,
/// X: `c q + s (w, z, -y, -x)`, Y: `c q + s (-z, w, x, -y)`, Z: `c q + s (y, -x, w, -z)`.
#[inline(always)]
pub fn mul_axis(q: Quat, axis: Axis, s: f32, c: f32) -> Quat {
    use glam::Vec4Swizzles;
    let v = Vec4::from(q);
    let (perm, sign) = match axis {
        Axis::X => (v.wzyx(), Vec4::new(1.0, 1.0, -1.0, -1.0)),
        Axis::Y => (v.zwxy(), Vec4::new(-1.0, 1.0, 1.0, -1.0)),
        Axis::Z => (v.yxwz(), Vec4::new(1.0, -1.0, 1.0, -1.0)),
    };
    Quat::from_vec4(v * c + perm * (sign * s))
}

/// `q * R_axis(deg)`, angle in degrees.
#[inline(always)]
pub fn mul_axis_deg(q: Quat, axis: Axis, deg: f32) -> Quat {
    let (s, c) = super::sincos::half_sin_cos_deg(deg);
    mul_axis(q, axis, s, c)
}

/// `R_a0(θ0) R_a1(θ1) ...` for the axes given, angles in radians (as many as axes).
#[inline]
pub fn euler_to_quat(axes: &[Axis], angles: &[f32]) -> Quat {
    let mut q = Quat::IDENTITY;
    for (&axis, &angle) in axes.iter().zip(angles) {
        q *= axis_quat(axis, angle);
    }
    q
}

/// Angles (radians) about `axes` whose product is `q`, each in `[-π, π]`. Only the
/// first `axes.len()` entries are meaningful. A rotation that the axes cannot express
/// (a two-axis joint given a full 3D rotation) gets its nearest expressible part; the
/// axes must be distinct.
pub fn quat_to_euler(axes: &[Axis], q: Quat) -> [f32; 3] {
    solve(axes, q, None)
}

/// Like [`quat_to_euler`], but of all the angle sets that give `q`, the one nearest to
/// `prev` (the previous frame's angles): no jumps of 360°, and at gimbal lock the last
/// angle keeps its previous value. Writing a resampled clip back to Euler channels uses
/// this frame after frame.
pub fn quat_to_euler_near(axes: &[Axis], q: Quat, prev: [f32; 3]) -> [f32; 3] {
    solve(axes, q, Some(prev))
}

fn solve(axes: &[Axis], q: Quat, prev: Option<[f32; 3]>) -> [f32; 3] {
    let q = DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64).normalize();
    let p = prev.map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]);
    let out: [f64; 3] = match axes.len() {
        0 => [0.0; 3],
        1 => {
            let a = axes[0].index();
            let theta = 2.0 * f64::atan2(comp(q, a), q.w);
            [near_or_wrap(theta, p.map(|p| p[0])), 0.0, 0.0]
        }
        2 => {
            let (a0, a1) = (axes[0].index(), axes[1].index());
            let full = [a0, a1, 3 - a0 - a1];
            // Of the two Tait-Bryan solutions keep the one whose third angle is nearest
            // to zero: that is the part the two axes express.
            let (x, y) = tait_bryan_pair(full, q, 0.0);
            let s = if wrap(x[2]).abs() <= wrap(y[2]).abs() {
                x
            } else {
                y
            };
            match p {
                Some(p) => [unwrap_near(s[0], p[0]), unwrap_near(s[1], p[1]), 0.0],
                None => [wrap(s[0]), wrap(s[1]), 0.0],
            }
        }
        _ => {
            let full = [axes[0].index(), axes[1].index(), axes[2].index()];
            let (x, y) = tait_bryan_pair(full, q, p.map_or(0.0, |p| p[2]));
            match p {
                Some(p) => {
                    let x = x.map_with(&p, unwrap_near);
                    let y = y.map_with(&p, unwrap_near);
                    if dist(&x, &p) <= dist(&y, &p) {
                        x
                    } else {
                        y
                    }
                }
                None => [wrap(x[0]), wrap(x[1]), wrap(x[2])],
            }
        }
    };
    [out[0] as f32, out[1] as f32, out[2] as f32]
}

trait MapWith {
    fn map_with(self, other: &[f64; 3], f: fn(f64, f64) -> f64) -> [f64; 3];
}

impl MapWith for [f64; 3] {
    fn map_with(self, o: &[f64; 3], f: fn(f64, f64) -> f64) -> [f64; 3] {
        [f(self[0], o[0]), f(self[1], o[1]), f(self[2], o[2])]
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).abs() + (a[1] - b[1]).abs() + (a[2] - b[2]).abs()
}

fn comp(q: DQuat, axis: usize) -> f64 {
    [q.x, q.y, q.z][axis]
}

fn dquat_axis(axis: usize, angle: f64) -> DQuat {
    let v = [DVec3::X, DVec3::Y, DVec3::Z][axis];
    DQuat::from_axis_angle(v, angle)
}

/// Both Tait-Bryan solutions for intrinsic axes `a` (distinct): `(θ0, θ1, θ2)` and
/// `(θ0 + π, π - θ1, θ2 + π)`. At gimbal lock (`θ1 = ±π/2`) only `θ0 ± θ2` is defined:
/// `θ2` is set to `last_hint` and `θ0` solved from the rest.
fn tait_bryan_pair(a: [usize; 3], q: DQuat, last_hint: f64) -> ([f64; 3], [f64; 3]) {
    // Extrinsic form (i, j, k) = (a2, a1, a0).
    let (i, j, k) = (a[2], a[1], a[0]);
    let eps = ((i as i64 - j as i64) * (j as i64 - k as i64) * (k as i64 - i as i64) / 2) as f64;
    let (qi, qj, qk) = (comp(q, i), comp(q, j), comp(q, k));
    let (qa, qb, qc, qd) = (q.w - qj, qi + qk * eps, qj + q.w, qk * eps - qi);
    let mid = 2.0 * f64::atan2(qc.hypot(qd), qa.hypot(qb));
    let theta1 = mid - FRAC_PI_2;
    let degenerate = mid.abs() < 1e-7 || (mid - PI).abs() < 1e-7;
    let x = if degenerate {
        let theta2 = last_hint;
        // R_a0(θ0) = q R_a2(-θ2) R_a1(-θ1)
        let r = q * dquat_axis(a[2], -theta2) * dquat_axis(a[1], -theta1);
        let theta0 = 2.0 * f64::atan2(comp(r, a[0]), r.w);
        [theta0, theta1, theta2]
    } else {
        let half_sum = f64::atan2(qb, qa);
        let half_diff = f64::atan2(qd, qc);
        let first = half_sum - half_diff; // about i = a2
        let third = (half_sum + half_diff) * eps; // about k = a0
        [third, theta1, first]
    };
    let y = [x[0] + PI, PI - x[1], x[2] + PI];
    (x, y)
}

/// `theta` moved by whole turns to the value nearest `reference`.
fn unwrap_near(theta: f64, reference: f64) -> f64 {
    theta + TAU * ((reference - theta) / TAU).round()
}

fn wrap(theta: f64) -> f64 {
    unwrap_near(theta, 0.0)
}

fn near_or_wrap(theta: f64, reference: Option<f64>) -> f64 {
    match reference {
        Some(r) => unwrap_near(theta, r),
        None => wrap(theta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ORDERS: [[Axis; 3]; 6] = [
        [Axis::X, Axis::Y, Axis::Z],
        [Axis::X, Axis::Z, Axis::Y],
        [Axis::Y, Axis::X, Axis::Z],
        [Axis::Y, Axis::Z, Axis::X],
        [Axis::Z, Axis::X, Axis::Y],
        [Axis::Z, Axis::Y, Axis::X],
    ];

    fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
        a.dot(b).abs() > 1.0 - tol
    }

    #[test]
    fn matches_matrix_product_in_channel_order() {
        // Independent: rotation matrices multiplied left to right.
        let angles = [0.4f32, -1.2, 2.5];
        for order in ORDERS {
            let q = euler_to_quat(&order, &angles);
            let mut m = glam::Mat3::IDENTITY;
            for (ax, an) in order.iter().zip(angles) {
                m *= glam::Mat3::from_axis_angle(ax.unit(), an);
            }
            assert!(same_rotation(q, Quat::from_mat3(&m), 1e-6), "{order:?}");
        }
    }

    #[test]
    fn round_trip_all_orders_including_gimbal_lock() {
        let mids = [-1.5707964f32, -1.3, -0.2, 0.0, 0.7, 1.5707964, 1.2];
        for order in ORDERS {
            for &mid in &mids {
                for a in [-3.0f32, -0.5, 0.0, 1.0, 2.9] {
                    for c in [-2.0f32, 0.0, 0.3, 3.1] {
                        let q = euler_to_quat(&order, &[a, mid, c]);
                        let e = quat_to_euler(&order, q);
                        let back = euler_to_quat(&order, &e);
                        assert!(
                            same_rotation(q, back, 2e-6),
                            "{order:?} {a} {mid} {c} -> {e:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fast_half_angle_sin_cos_matches_f64() {
        let mut worst = 0.0f64;
        let mut d = -100000.0f32;
        while d < 100000.0 {
            for v in [d, d + 0.1, -d * 0.5, d * 0.01] {
                let (s, c) = super::super::sincos::half_sin_cos_deg(v);
                let x = (v as f64).to_radians() / 2.0;
                worst = worst
                    .max((s as f64 - x.sin()).abs())
                    .max((c as f64 - x.cos()).abs());
            }
            d += 3.7;
        }
        assert!(worst < 2e-7, "{worst}");
        let base = Quat::from_xyzw(0.1, -0.5, 0.7, 0.3).normalize();
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            for deg in [37.0f32, -170.0, 400.0, 90.0, -90.0, 180.0] {
                let want = base * axis_quat(axis, deg.to_radians());
                assert!(
                    mul_axis_deg(base, axis, deg).abs_diff_eq(want, 1e-6),
                    "{axis:?} {deg}"
                );
            }
        }
    }

    #[test]
    fn one_and_two_axis_joints() {
        let q = euler_to_quat(&[Axis::Z], &[1.0]);
        assert!((quat_to_euler(&[Axis::Z], q)[0] - 1.0).abs() < 1e-6);
        let two = [Axis::Y, Axis::X];
        let q = euler_to_quat(&two, &[-2.0, 0.5]);
        let e = quat_to_euler(&two, q);
        assert!(
            (e[0] + 2.0).abs() < 1e-5 && (e[1] - 0.5).abs() < 1e-5,
            "{e:?}"
        );
    }

    #[test]
    fn near_keeps_continuity_through_full_turns() {
        let order = ORDERS[5];
        let mut prev = [0.0f32; 3];
        for step in 0..=200 {
            let yaw = step as f32 * 0.1; // 20 rad: more than three turns
            let q = euler_to_quat(&order, &[0.3, yaw, -0.2]);
            let e = quat_to_euler_near(&order, q, prev);
            assert!((e[1] - yaw).abs() < 1e-3, "step {step}: {e:?}");
            prev = e;
        }
    }
}
