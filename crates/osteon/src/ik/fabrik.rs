//! FABRIK (Aristidou and Lasenby 2011, "FABRIK: a fast, iterative solver for the
//! inverse kinematics problem"): the chain's points are moved backward from the
//! target (`p_n = t`, `p_k = p_k+1 + l_k (p_k - p_k+1)/|p_k - p_k+1|`) and forward
//! from the fixed root (`p_0 = b`, `p_k+1 = p_k + l_k (p_k+1 - p_k)/|p_k+1 - p_k|`),
//! each pass keeping every bone's length.
//!
//! The points are then turned into rotations, root first: each joint is turned by the
//! shortest arc that points its bone at its new point, clamped to its limits, and
//! forward kinematics places the next joint from the clamped rotation. So the output
//! never breaks a limit, and with free joints it is FABRIK's points exactly.
//!
//! FABRIK slows to a crawl as a chain nears full extension (each pass then gains
//! little: a captured arm at 99.7 % of its reach is still 4 tolerances short after a
//! hundred passes). When a pass removes less than a fifth of the error, the rest of
//! the iterations go to damped least squares ([`super::dls`]), which converges
//! quadratically there.

use super::{Base, ChainSolver, Solution, SolveOptions};
use glam::{Quat, Vec3};

/// `b + l (a - b)/|a - b|`: the point at distance `l` from `b` towards `a` (straight
/// up from `b` when they coincide).
#[inline(always)]
fn towards(a: Vec3, b: Vec3, l: f32) -> Vec3 {
    let d = a - b;
    let d2 = d.length_squared();
    if d2 > 1e-30 {
        b + d * (l * crate::math::inv_sqrt(d2))
    } else {
        b + Vec3::Y * l
    }
}

/// The points' backward and forward passes, from the root `root` kept fixed.
fn passes(p: &mut [Vec3], lengths: &[f32], root: Vec3, target: Vec3) {
    let n = p.len();
    p[n - 1] = target;
    for k in (0..n - 1).rev() {
        p[k] = towards(p[k], p[k + 1], lengths[k]);
    }
    p[0] = root;
    for k in 0..n - 1 {
        p[k + 1] = towards(p[k + 1], p[k], lengths[k]);
    }
}

/// Turns the joints, root first, to point each bone at its point (through the limits).
fn rotations(s: &mut ChainSolver, base: &Base, local: &mut [Quat]) {
    let n = s.pos.len();
    for k in 0..n - 1 {
        if s.lengths[k] > 0.0 {
            let bone = s.world[k] * s.offsets[k];
            let want = s.points[k + 1] - s.pos[k];
            if let (Some(a), Some(b)) = (bone.try_normalize(), want.try_normalize()) {
                let w = super::arc(a, b) * s.world[k];
                s.set_world(base, local, k, w);
            }
        }
        s.forward_next(local, k);
    }
}

/// [`rotations`] for free joints: each joint turned by the shortest arc from its bone
/// `b` to its point's direction `w`, `q = (b × w, |b||w| + b·w)` (`|b|` is the bone's
/// length: one square root for `|w|`), its world rotation `q · world` normalised, its
/// local rotation `parent⁻¹ · world` (a unit's inverse is its conjugate; no clamp).
fn rotations_free(s: &mut ChainSolver, base: &Base, local: &mut [Quat]) {
    let n = s.pos.len();
    let mut parent = base.rotation;
    for k in 0..n - 1 {
        let bone = s.world[k] * s.offsets[k];
        let want = s.points[k + 1] - s.pos[k];
        let ww = want.length_squared();
        let c = bone.cross(want);
        let w = s.lengths[k] * ww.sqrt() + bone.dot(want);
        // Opposite or degenerate (a zero bone, a point on the joint): the general arc,
        // or the joint kept.
        let q = if w > 1e-6 * s.lengths[k] * ww.sqrt() && ww > 1e-30 {
            Some(Quat::from_xyzw(c.x, c.y, c.z, w))
        } else if ww > 1e-30 && s.lengths[k] > 0.0 {
            Some(super::arc(bone / s.lengths[k], want * (1.0 / ww.sqrt())))
        } else {
            None
        };
        if let Some(q) = q {
            // Normalised once, as a product: q need not be a unit first.
            let world = super::unit(q * s.world[k]);
            local[k] = parent.conjugate() * world;
            s.world[k] = world;
            // The bone now points along `want`: the next joint without a rotation.
            s.pos[k + 1] = s.pos[k] + want * (s.lengths[k] * crate::math::inv_sqrt(ww));
        } else {
            s.world[k] = super::unit(s.world[k]);
            s.pos[k + 1] = s.pos[k] + s.world[k] * s.offsets[k];
        }
        parent = s.world[k];
        // Renormalised as part of the next joint's product.
        s.world[k + 1] = parent * local[k + 1];
    }
    let last = n - 1;
    s.world[last] = super::unit(s.world[last]);
}

/// Starts from `s.pos` and `s.world` holding `local`'s forward kinematics, as
/// [`ChainSolver::solve_local`](super::ChainSolver::solve_local) leaves them.
pub(crate) fn solve(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    o: &SolveOptions,
) -> Solution {
    let root = s.pos[0];
    let mut error = s.error(target);
    if error <= o.tolerance {
        return Solution {
            error,
            iterations: 0,
            converged: true,
        };
    }
    // With free joints the passes run on the points alone, and the rotations are made
    // once at the end (the points are FABRIK's either way); with limits each pass's
    // points go through the rotations, so that the next pass starts within them.
    let limited = s.limited;
    s.points.copy_from_slice(&s.pos);
    let mut it = 0;
    let aim = aim(s, o);
    while it < o.iterations && error > aim {
        it += 1;
        let before = error;
        if limited {
            s.points.copy_from_slice(&s.pos);
        }
        passes(&mut s.points, &s.lengths, root, target);
        if limited {
            rotations(s, base, local);
            error = s.error(target);
        } else {
            error = s.points[s.points.len() - 1].distance(target);
        }
        if error > 0.8 * before && error > aim {
            break;
        }
    }
    if !limited {
        return finish_points(s, base, local, target, o, it);
    }
    super::dls::finish(s, base, local, target, o, it)
}

/// What FABRIK's points aim at: with limits the tolerance; free, a little inside it,
/// since the rotations made from the points at the end round (f32, about 1e-6 of the
/// reach) on the way back to positions. A tip rounded past the tolerance goes on with
/// damped least squares.
pub(crate) fn aim(s: &ChainSolver, o: &SolveOptions) -> f32 {
    if s.limited {
        o.tolerance
    } else {
        (o.tolerance - 4e-6 * s.reach).max(0.5 * o.tolerance)
    }
}

/// The end of a solve of free joints after `done` passes: the rotations from the points
/// in `s.points`, then damped least squares for what the points left. Of `local`'s
/// forward kinematics only the first joint's (`s.pos[0]`, `s.world[0]`) is needed: the
/// rotations place the rest as they go.
pub(crate) fn finish_points(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    o: &SolveOptions,
    done: usize,
) -> Solution {
    rotations_free(s, base, local);
    super::dls::finish(s, base, local, target, o, done)
}
