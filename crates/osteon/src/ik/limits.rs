//! Joint limits, relative to each joint's rest rotation (`q = rest · q_rel`):
//!
//! - a **hinge** turns about one axis only: `q_rel` is replaced by its twist about the
//!   axis (`(a (q·a), w)` normalised), angle clamped to `[min, max]`: a BVH joint
//!   with one rotation channel is such a hinge (the lecture's elbow);
//! - a **cone** splits `q_rel = swing · twist` about a twist axis (the bone's
//!   direction): the swing's angle is clamped to the cone's half-angle, the twist's to
//!   `[twist_min, twist_max]`.
//!
//! Ranges come from the skeleton (hinges for one-channel joints), from a clip
//! ([`Limits::from_clip`]: the angles a capture actually uses) or by hand.

use crate::clip::Clip;
use crate::math::Axis;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};
use std::f32::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointLimit {
    Free,
    /// Rotation about `axis` (unit, in the joint's rest frame) between `min` and `max`
    /// radians.
    Hinge {
        axis: Vec3,
        min: f32,
        max: f32,
    },
    /// Swing within `swing` radians of `axis` (unit, rest frame), twist about it
    /// between `twist_min` and `twist_max`.
    Cone {
        axis: Vec3,
        swing: f32,
        twist_min: f32,
        twist_max: f32,
    },
}

/// The twist of `q` about unit `axis` and its angle in `(-π, π]`.
fn twist(q: Quat, axis: Vec3) -> (Quat, f32) {
    let v = Vec3::new(q.x, q.y, q.z);
    let p = axis * v.dot(axis);
    let t = Quat::from_xyzw(p.x, p.y, p.z, q.w);
    let t = if t.length_squared() < 1e-12 {
        Quat::IDENTITY
    } else {
        t.normalize()
    };
    let angle = 2.0 * Vec3::new(t.x, t.y, t.z).dot(axis).atan2(t.w);
    let angle = if angle > PI {
        angle - 2.0 * PI
    } else if angle <= -PI {
        angle + 2.0 * PI
    } else {
        angle
    };
    (t, angle)
}

impl JointLimit {
    /// `q` (a local rotation) brought within the limit, relative to `rest`.
    pub fn clamp(&self, rest: Quat, q: Quat) -> Quat {
        let rel = rest.inverse() * q;
        let rel = match *self {
            JointLimit::Free => return q,
            JointLimit::Hinge { axis, min, max } => {
                let (_, a) = twist(rel, axis);
                Quat::from_axis_angle(axis, a.clamp(min, max))
            }
            JointLimit::Cone {
                axis,
                swing,
                twist_min,
                twist_max,
            } => {
                let (t, a) = twist(rel, axis);
                let sw = rel * t.inverse();
                let (sw_axis, sw_angle) = sw.to_axis_angle();
                let sw_angle = if sw_angle > PI {
                    sw_angle - 2.0 * PI
                } else {
                    sw_angle
                };
                let sw = if sw_angle.abs() > swing {
                    Quat::from_axis_angle(sw_axis, swing * sw_angle.signum())
                } else {
                    sw
                };
                sw * Quat::from_axis_angle(axis, a.clamp(twist_min, twist_max))
            }
        };
        (rest * rel).normalize()
    }

    /// Whether `q` is within the limit (to `eps` radians).
    pub fn holds(&self, rest: Quat, q: Quat, eps: f32) -> bool {
        let c = self.clamp(rest, q);
        c.dot(q).abs() > (1.0 - eps * eps).min(1.0 - 1e-7)
    }
}

/// One limit per skeleton joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    joints: Vec<JointLimit>,
}

impl Limits {
    /// Every joint free.
    pub fn free(skeleton: &Skeleton) -> Limits {
        Limits {
            joints: vec![JointLimit::Free; skeleton.len()],
        }
    }

    /// The skeleton's own degrees of freedom: a joint with one rotation channel is a
    /// hinge about that axis (any angle), a joint with none is held at rest (a hinge
    /// with no range), the others free.
    pub fn from_skeleton(skeleton: &Skeleton) -> Limits {
        let joints = (0..skeleton.len())
            .map(|j| {
                let c = skeleton.channels(j);
                let (axes, n) = c.rotation_axes_array();
                match n {
                    0 if !c.is_empty() => JointLimit::Hinge {
                        axis: Vec3::X,
                        min: 0.0,
                        max: 0.0,
                    },
                    1 => JointLimit::Hinge {
                        axis: axis_vector(axes[0]),
                        min: -PI,
                        max: PI,
                    },
                    _ => JointLimit::Free,
                }
            })
            .collect();
        Limits { joints }
    }

    /// The ranges a clip uses: hinges (from the skeleton) get the angles the clip
    /// turns them through, other joints with a child a cone about the bone to their
    /// (first) child holding every frame's swing and twist.
    pub fn from_clip(clip: &Clip) -> Limits {
        let sk = clip.skeleton();
        let mut l = Limits::from_skeleton(sk);
        let j = sk.len();
        for k in 0..j {
            let rest = sk.rest()[k].rotation;
            let rels = (0..clip.num_frames()).map(|f| rest.inverse() * clip.frame(f).rotations[k]);
            match l.joints[k] {
                JointLimit::Hinge { axis, .. }
                    if !sk.channels(k).is_empty() && sk.dof(k).0 == 1 =>
                {
                    let (lo, hi) = rels.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), q| {
                        let a = twist(q, axis).1;
                        (lo.min(a), hi.max(a))
                    });
                    if lo <= hi {
                        l.joints[k] = JointLimit::Hinge {
                            axis,
                            min: lo,
                            max: hi,
                        };
                    }
                }
                JointLimit::Free => {
                    let Some(child) = sk.children(k).next() else {
                        continue;
                    };
                    let Some(axis) = sk.rest()[child].translation.try_normalize() else {
                        continue;
                    };
                    let (mut swing, mut tmin, mut tmax) =
                        (0.0f32, f32::INFINITY, f32::NEG_INFINITY);
                    for q in rels {
                        let (t, a) = twist(q, axis);
                        let (_, sa) = (q * t.inverse()).to_axis_angle();
                        let sa = if sa > PI { 2.0 * PI - sa } else { sa };
                        swing = swing.max(sa.abs());
                        tmin = tmin.min(a);
                        tmax = tmax.max(a);
                    }
                    if tmin <= tmax {
                        l.joints[k] = JointLimit::Cone {
                            axis,
                            swing,
                            twist_min: tmin,
                            twist_max: tmax,
                        };
                    }
                }
                _ => {}
            }
        }
        l
    }

    pub fn joint(&self, j: usize) -> JointLimit {
        self.joints.get(j).copied().unwrap_or(JointLimit::Free)
    }

    /// Sets joint `j`'s limit by hand.
    pub fn set(&mut self, j: usize, limit: JointLimit) {
        if let Some(x) = self.joints.get_mut(j) {
            *x = limit;
        }
    }
}

fn axis_vector(a: Axis) -> Vec3 {
    match a {
        Axis::X => Vec3::X,
        Axis::Y => Vec3::Y,
        Axis::Z => Vec3::Z,
    }
}
