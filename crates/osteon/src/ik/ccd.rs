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
        // Turning joint k moves only the joints below it, and the next joint up needs
        // only the tip: the tip is carried along by each turn, `tip' = p_k + Δ (tip -
        // p_k)`, and the chain placed once a sweep.
        let mut tip = s.pos[n - 1];
        for k in (0..n - 1).rev() {
            let (a, b) = (tip - s.pos[k], target - s.pos[k]);
            if let (Some(a), Some(b)) = (a.try_normalize(), b.try_normalize()) {
                let was = s.world[k];
                let w = super::arc(a, b) * was;
                let got = s.set_world(base, local, k, w);
                tip = s.pos[k] + (got * was.inverse()) * (tip - s.pos[k]);
            }
            if tip.distance(target) <= o.tolerance {
                break;
            }
        }
        s.forward(base, local);
        error = s.error(target);
        if error > 0.8 * before && error > o.tolerance {
            break;
        }
    }
    super::dls::finish(s, base, local, target, o, it)
}
