//! Inertialization (Bollo 2016) with decaying spring offsets (Holden, "Spring-It-On"):
//! a switch to another stretch of capture plays the new motion at once, plus an
//! offset that starts as the difference between where the old motion was (and how
//! fast it moved) and where the new one is, and decays to nothing. So the output never
//! jumps, and its velocity does not either.
//!
//! The offset `x` (a vector, or a rotation as its scaled axis) with velocity `v`
//! decays as a critically damped spring towards zero, exactly for a step `dt`:
//!
//! `y = 2 ln 2 / h`, `j = v + y x`, `x ← e^{-y dt} (x + j dt)`, `v ← e^{-y dt} (v - y j dt)`,
//!
//! `h` the half-life. At a switch from `(x_s, v_s)` to `(x_d, v_d)` the offsets become
//! `x ← (x + x_s) - x_d`, `v ← (v + v_s) - v_d` (rotations: `x ← x x_s x_d⁻¹`), so that a
//! switch during the decay of another is seamless too; the output is `x_d + x` (`x x_d`).

use glam::{Quat, Vec3};

/// A pose and how fast it moves: each joint's rotation and angular velocity (scaled
/// axis a second, on the left: `q(t + dt) ≈ exp(ω dt) q(t)`), position and velocity.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseMotion {
    pub rotations: Vec<Quat>,
    pub angular: Vec<Vec3>,
    pub positions: Vec<Vec3>,
    pub velocities: Vec<Vec3>,
}

impl PoseMotion {
    pub fn new(joints: usize) -> PoseMotion {
        PoseMotion {
            rotations: vec![Quat::IDENTITY; joints],
            angular: vec![Vec3::ZERO; joints],
            positions: vec![Vec3::ZERO; joints],
            velocities: vec![Vec3::ZERO; joints],
        }
    }

    /// Velocities from two poses `dt` apart (`self` holds the first, `next` the
    /// second's rotations and positions).
    pub fn set_velocities(&mut self, next_rot: &[Quat], next_pos: &[Vec3], dt: f32) {
        for j in 0..self.rotations.len() {
            self.angular[j] = quat_log(next_rot[j] * self.rotations[j].inverse()) / dt;
            self.velocities[j] = (next_pos[j] - self.positions[j]) / dt;
        }
    }
}

/// The rotation `q` (made the short way round) as its scaled axis.
pub fn quat_log(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    q.to_scaled_axis()
}

/// Offsets decaying after switches.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertializer {
    /// Seconds for an offset to halve (about); 0 switches without blending.
    pub halflife: f32,
    offset: PoseMotion,
}

impl Inertializer {
    pub fn new(joints: usize, halflife: f32) -> Inertializer {
        Inertializer {
            halflife,
            offset: PoseMotion::new(joints),
        }
    }

    /// Offsets for a switch from `src` (what was playing, before its offsets) to `dst`.
    pub fn transition(&mut self, src: &PoseMotion, dst: &PoseMotion) {
        let o = &mut self.offset;
        for j in 0..o.rotations.len() {
            let r = o.rotations[j] * src.rotations[j] * dst.rotations[j].inverse();
            o.rotations[j] = if r.w < 0.0 { -r } else { r }.normalize();
            o.angular[j] += src.angular[j] - dst.angular[j];
            o.positions[j] += src.positions[j] - dst.positions[j];
            o.velocities[j] += src.velocities[j] - dst.velocities[j];
        }
    }

    /// The offsets `dt` seconds later.
    pub fn update(&mut self, dt: f32) {
        if self.halflife <= 0.0 {
            let o = &mut self.offset;
            o.rotations.fill(Quat::IDENTITY);
            for v in [&mut o.angular, &mut o.positions, &mut o.velocities] {
                v.fill(Vec3::ZERO);
            }
            return;
        }
        let y = 2.0 * std::f32::consts::LN_2 / self.halflife;
        let e = (-y * dt).exp();
        let decay = |x: &mut Vec3, v: &mut Vec3| {
            let j = *v + y * *x;
            *x = e * (*x + j * dt);
            *v = e * (*v - y * dt * j);
        };
        let o = &mut self.offset;
        for j in 0..o.rotations.len() {
            let mut x = quat_log(o.rotations[j]);
            decay(&mut x, &mut o.angular[j]);
            o.rotations[j] = Quat::from_scaled_axis(x);
            decay(&mut o.positions[j], &mut o.velocities[j]);
        }
    }

    /// Joint `j`'s rotation and position with its offsets.
    #[inline]
    pub fn apply(&self, j: usize, rotation: Quat, position: Vec3) -> (Quat, Vec3) {
        (
            (self.offset.rotations[j] * rotation).normalize(),
            position + self.offset.positions[j],
        )
    }

    /// The largest rotation offset (radians) and position offset left.
    pub fn remaining(&self) -> (f32, f32) {
        let o = &self.offset;
        let r = o
            .rotations
            .iter()
            .map(|q| quat_log(*q).length())
            .fold(0.0, f32::max);
        let p = o.positions.iter().map(|p| p.length()).fold(0.0, f32::max);
        (r, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_is_continuous_at_a_switch_and_the_offset_decays() {
        // One joint moving at constant velocity, switched to another motion.
        let dt = 1.0 / 60.0;
        let mut a = PoseMotion::new(1);
        a.rotations[0] = Quat::from_rotation_z(0.3);
        a.positions[0] = Vec3::new(1.0, 0.0, 0.0);
        let mut b = PoseMotion::new(1);
        b.rotations[0] = Quat::from_rotation_x(-0.5);
        b.positions[0] = Vec3::new(0.0, 2.0, 0.0);
        let mut i = Inertializer::new(1, 0.1);
        let before = i.apply(0, a.rotations[0], a.positions[0]);
        i.transition(&a, &b);
        let after = i.apply(0, b.rotations[0], b.positions[0]);
        assert!(before.0.angle_between(after.0) < 1e-5);
        assert!(before.1.distance(after.1) < 1e-6);
        // After ten half-lives almost nothing is left, and it never grew.
        let mut last = i.remaining();
        for _ in 0..60 {
            i.update(dt);
            let r = i.remaining();
            assert!(r.0 <= last.0 + 1e-6 && r.1 <= last.1 + 1e-6);
            last = r;
        }
        assert!(last.0 < 1e-2 && last.1 < 1e-2, "{last:?}");
        // The decay of a position offset is the critically damped closed form
        // x(t) = (x0 + (v0 + y x0) t) e^{-yt}, whatever the steps.
        let mut i = Inertializer::new(1, 0.1);
        let mut a2 = a.clone();
        a2.velocities[0] = Vec3::new(0.0, 3.0, 0.0);
        i.transition(&a2, &PoseMotion::new(1));
        let (x0, v0) = (a2.positions[0], a2.velocities[0]);
        let y = 2.0 * std::f32::consts::LN_2 / 0.1;
        for (n, step) in [(7, dt), (5, dt / 3.0), (9, 2.0 * dt)] {
            let mut k = i.clone();
            for _ in 0..n {
                k.update(step);
            }
            let t = n as f32 * step;
            let want = (x0 + (v0 + y * x0) * t) * (-y * t).exp();
            let got = k.apply(0, Quat::IDENTITY, Vec3::ZERO).1;
            assert!(got.distance(want) < 1e-5, "{got} {want}");
        }
    }
}
