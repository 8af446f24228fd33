//! Cyclic coordinate descent: from the joint nearest the tip back to the chain's
//! first, each joint is turned by the shortest arc that points the line to the tip at
//! the target, `q_k <- arc(tip - p_k, target - p_k) q_k` in world terms, clamped to
//! its limits, until the tip is within the tolerance.
//!
//! Like FABRIK, CCD crawls as a chain nears full extension; when a sweep removes less
//! than a fifth of the error, damped least squares ([`super::dls`]) takes the rest of
//! the iterations.

use super::{Base, ChainSolver, Solution, SolveOptions};
use glam::{Quat, Vec3};

/// Starts from `s.pos` and `s.world` holding `local`'s forward kinematics, as
/// [`ChainSolver::solve_local`](super::ChainSolver::solve_local) leaves them.
pub(crate) fn solve(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    o: &SolveOptions,
) -> Solution {
    let n = s.pos.len();
    let mut error = s.error(target);
    let mut it = 0;
    while it < o.iterations && error > o.tolerance {
        it += 1;
        let before = error;
        for k in (0..n - 1).rev() {
            let tip = s.pos[n - 1];
            let (a, b) = (tip - s.pos[k], target - s.pos[k]);
            if let (Some(a), Some(b)) = (a.try_normalize(), b.try_normalize()) {
                let w = super::arc(a, b) * s.world[k];
                s.set_world(base, local, k, w);
                s.forward_from(local, k);
            }
            if s.error(target) <= o.tolerance {
                break;
            }
        }
        error = s.error(target);
        if error > 0.8 * before && error > o.tolerance {
            break;
        }
    }
    super::dls::finish(s, base, local, target, o, it)
}
