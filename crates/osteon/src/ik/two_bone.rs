//! Two-bone IK, analytic (hip–knee–ankle, shoulder–elbow–wrist). With `a` the first
//! joint, bones of lengths `l1`, `l2` and the target at distance `d` from `a` along
//! the unit `u`, the middle joint goes to `a + l1 (cos α u + sin α v)` by the law of
//! cosines, `cos α = (l1² + d² - l2²) / (2 l1 d)`, with `v` the unit direction, across
//! `u`, of the pole (a point the middle joint bends towards) or else of where the middle
//! joint is now: the bend stays in its plane. The tip then goes to `a + d u`.
//!
//! `d` is clamped to `[|l1 - l2|, l1 + l2]`: an unreachable target gets the chain fully
//! extended pointing at it, a target at the root the chain folded. With a softness
//! `s > 0`, the last `s` of the reach is approached smoothly,
//! `d' = (L - s) + s (1 - e^{-(d - (L - s))/s})`, so that the knee does not snap
//! straight as the target moves out. The two joints are turned by shortest arcs
//! (the first to point at the new middle, the middle to point at the tip), clamped
//! to their limits.

use super::{Base, ChainSolver, IkError, Solution, SolveOptions};
use glam::{Quat, Vec3};

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoBoneOptions {
    /// A model-space point the middle joint bends towards (a knee's pole).
    pub pole: Option<Vec3>,
    /// The distance before full extension over which reaching slows (0: none).
    pub softness: f32,
}

/// The closed form: where the middle joint and the tip go, from the first joint `a`,
/// the middle joint now `b`, the bone lengths, the target and the options. `None`
/// for a zero-length bone.
pub fn positions(
    a: Vec3,
    b: Vec3,
    l1: f32,
    l2: f32,
    target: Vec3,
    o: &TwoBoneOptions,
) -> Option<(Vec3, Vec3)> {
    if !(l1 > 0.0 && l2 > 0.0) {
        return None;
    }
    let to = target - a;
    let reach = l1 + l2;
    // A target at the root points nowhere: keep the direction to the current tip.
    let u = to
        .try_normalize()
        .or_else(|| (b - a).try_normalize())
        .unwrap_or(Vec3::Y);
    let mut d = to.length();
    let s = o.softness.clamp(0.0, reach);
    if s > 0.0 && d > reach - s {
        d = (reach - s) + s * (1.0 - (-(d - (reach - s)) / s).exp());
    }
    let d = d.clamp((l1 - l2).abs(), reach);
    let cos_a = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d.max(1e-12))).clamp(-1.0, 1.0);
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let hint = o.pole.map_or(b - a, |p| p - a);
    let v = (hint - u * hint.dot(u))
        .try_normalize()
        .unwrap_or_else(|| u.any_orthonormal_vector());
    let mid = a + l1 * (cos_a * u + sin_a * v);
    Some((mid, a + d * u))
}

pub(crate) fn solve(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    t: &TwoBoneOptions,
    o: &SolveOptions,
) -> Result<Solution, IkError> {
    if s.pos.len() != 3 {
        return Err(IkError::NotTwoBones(s.pos.len()));
    }
    s.forward(base, local);
    let (a, b) = (s.pos[0], s.pos[1]);
    let (mid, tip) =
        positions(a, b, s.lengths[0], s.lengths[1], target, t).ok_or(IkError::ZeroLength)?;
    for (k, want) in [(0, mid), (1, tip)] {
        let bone = s.world[k] * s.offsets[k];
        if let (Some(x), Some(y)) = (bone.try_normalize(), (want - s.pos[k]).try_normalize()) {
            let w = super::arc(x, y) * s.world[k];
            s.set_world(base, local, k, w);
        }
        s.forward_next(local, k);
    }
    let error = s.error(target);
    Ok(Solution {
        error,
        iterations: 1,
        converged: error <= o.tolerance,
    })
}

impl ChainSolver {
    /// Two-bone IK with a pole and softness (the chain must have three joints).
    pub fn solve_two_bone(
        &mut self,
        base: &Base,
        local: &mut [Quat],
        target: Vec3,
        t: &TwoBoneOptions,
        o: &SolveOptions,
    ) -> Result<Solution, IkError> {
        if !target.is_finite() {
            return Err(IkError::Target(target));
        }
        solve(self, base, local, target, t, o)
    }
}
