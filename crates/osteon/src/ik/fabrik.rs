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

/// The points' backward and forward passes, from the root `s.points[0]` kept fixed.
fn passes(p: &mut [Vec3], lengths: &[f32], root: Vec3, target: Vec3) {
    let n = p.len();
    p[n - 1] = target;
    for k in (0..n - 1).rev() {
        let d = p[k] - p[k + 1];
        p[k] = p[k + 1] + d.normalize_or(Vec3::Y) * lengths[k];
    }
    p[0] = root;
    for k in 0..n - 1 {
        let d = p[k + 1] - p[k];
        p[k + 1] = p[k] + d.normalize_or(Vec3::Y) * lengths[k];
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
        s.forward_from(local, k);
    }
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
    let limited = s.limits.iter().any(|l| *l != super::JointLimit::Free);
    s.points.copy_from_slice(&s.pos);
    let mut it = 0;
    // The points aim at half the tolerance: the rotations made from them at the end
    // round a little (f32) on the way back to positions. A stall, or a tip rounded past
    // the tolerance, goes on with damped least squares.
    let aim = if limited {
        o.tolerance
    } else {
        0.5 * o.tolerance
    };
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
        rotations(s, base, local);
    }
    super::dls::finish(s, base, local, target, o, it)
}
