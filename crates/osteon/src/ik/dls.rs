//! Damped least squares (Buss, "Introduction to inverse kinematics with Jacobian
//! transpose, pseudoinverse and damped least squares methods", 2004) for a chain's tip:
//! with each joint free to turn about the three world axes at its position `p_k`, the
//! Jacobian's columns are `e_i × r_k`, `r_k = tip - p_k`, and the step
//! `Δθ = Jᵀ (J Jᵀ + λ² I)⁻¹ e` towards the error `e = target - tip` comes in closed
//! form: `J Jᵀ = Σ_k (|r_k|² I - r_k r_kᵀ)`, and joint k turns by `ω_k = r_k × y` with
//! `y = (J Jᵀ + λ² I)⁻¹ e` (a 3 × 3 solve, whatever the chain's length).
//!
//! Each joint's turn is applied in its parent's frame as it was (first order, all at
//! once), clamped to its limits, then forward kinematics places the chain. It
//! converges quadratically near a solution, where FABRIK and CCD slow down (a chain
//! nearly straight): FABRIK hands over to it when its steps stall.

use super::{Base, ChainSolver, Solution, SolveOptions};
use glam::{Mat3, Quat, Vec3};

/// One damped least squares step; `damping` is λ (a length).
pub(crate) fn step(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    damping: f32,
) {
    let n = s.pos.len();
    let tip = s.pos[n - 1];
    let e = target - tip;
    let mut a = Mat3::from_diagonal(Vec3::splat(damping * damping));
    for k in 0..n - 1 {
        let r = tip - s.pos[k];
        let rr = Mat3::from_cols(r * r.x, r * r.y, r * r.z);
        a += Mat3::from_diagonal(Vec3::splat(r.length_squared())) - rr;
    }
    if a.determinant().abs() < 1e-30 {
        return;
    }
    let y = a.inverse() * e;
    for k in 0..n - 1 {
        let w = (tip - s.pos[k]).cross(y);
        let angle = w.length();
        if angle < 1e-12 || !angle.is_finite() {
            continue;
        }
        let dq = Quat::from_axis_angle(w / angle, angle.min(0.5));
        let parent = if k == 0 {
            base.rotation
        } else {
            s.world[k - 1]
        };
        let q = (parent.inverse() * dq * parent * local[k]).normalize();
        local[k] = s.limits[k].clamp(s.rest[k], q);
    }
    s.forward(base, local);
}

/// Damped least squares until the tolerance or `options.iterations` steps, from
/// `s.pos` and `s.world` holding `local`'s forward kinematics.
pub(crate) fn solve(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    o: &SolveOptions,
) -> Solution {
    let mut error = s.error(target);
    let mut it = 0;
    while it < o.iterations && error > o.tolerance {
        it += 1;
        // Damping on the scale of the chain, smaller as the tip closes in.
        step(s, base, local, target, 0.01 * s.reach.min(10.0 * error));
        error = s.error(target);
    }
    Solution {
        error,
        iterations: it,
        converged: error <= o.tolerance,
    }
}

/// How a solver that ran `done` of `o.iterations` iterations ends: with the remaining
/// iterations given to damped least squares when it is still short of the tolerance
/// (FABRIK and CCD stall near full extension), as it is otherwise.
pub(crate) fn finish(
    s: &mut ChainSolver,
    base: &Base,
    local: &mut [Quat],
    target: Vec3,
    o: &SolveOptions,
    done: usize,
) -> Solution {
    let error = s.error(target);
    if error > o.tolerance && done < o.iterations {
        let rest = SolveOptions {
            iterations: o.iterations - done,
            ..*o
        };
        let d = solve(s, base, local, target, &rest);
        return Solution {
            iterations: done + d.iterations,
            ..d
        };
    }
    Solution {
        error,
        iterations: done,
        converged: error <= o.tolerance,
    }
}
