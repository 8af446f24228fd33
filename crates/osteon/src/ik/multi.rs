//! Several effectors at once (both hands and the head of a humanoid) by damped least
//! squares over the sub-tree that joins them. With `m` effectors at `e_i`, joint `k`
//! at `p_k` turning about the world axes, `r_ik = e_i - p_k` when k is above effector
//! i (else the block is zero), the Jacobian's blocks are `J_ik = -[r_ik]×`, so
//!
//! `(J Jᵀ)_il = Σ_k ((r_ik · r_lk) I - r_lk r_ikᵀ)`,
//! `(J Jᵀ + λ² I) y = (w_i (t_i - e_i))_i`, `ω_k = Σ_i r_ik × y_i`,
//!
//! a `3m × 3m` system however many joints (solved by Cholesky in f64 on the stack, up to
//! [`MAX_EFFECTORS`]). Weights `w_i` say which target matters more when not all can be
//! reached. Each joint's turn is applied in its parent's frame as it was, clamped to
//! its limits; forward kinematics then places the sub-tree.

use super::{IkError, JointLimit, Limits, Solution, SolveOptions};
use crate::pose::Pose;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};

pub const MAX_EFFECTORS: usize = 8;
const N: usize = 3 * MAX_EFFECTORS;

/// A target of one effector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectorTarget {
    pub position: Vec3,
    pub weight: f32,
}

/// A sub-tree of a skeleton ready to solve for several effectors.
#[derive(Debug, Clone)]
pub struct MultiSolver {
    /// The joints that turn, parents first (skeleton indices).
    joints: Vec<usize>,
    /// For each effector: its joint, and a bit per entry of `joints` above it.
    tips: Vec<usize>,
    above: Vec<Vec<bool>>,
    limits: Vec<JointLimit>,
    rest: Vec<Quat>,
    // Scratch: model rotations and positions of every skeleton joint.
    world: Vec<Quat>,
    pos: Vec<Vec3>,
}

impl MultiSolver {
    /// The effectors `tips`, moved by the joints from `root` down to them (`root`
    /// turns too).
    pub fn new(
        skeleton: &Skeleton,
        root: usize,
        tips: &[usize],
        limits: Option<&Limits>,
    ) -> Result<MultiSolver, IkError> {
        if tips.is_empty() || tips.len() > MAX_EFFECTORS {
            return Err(IkError::TooShort(tips.len()));
        }
        let mut member = vec![false; skeleton.len()];
        let mut chains = Vec::new();
        for &t in tips {
            let c = super::Chain::new(skeleton, root, t)?;
            for &j in &c.joints()[..c.joints().len() - 1] {
                member[j] = true;
            }
            chains.push(c);
        }
        let joints: Vec<usize> = (0..skeleton.len()).filter(|&j| member[j]).collect();
        let above = chains
            .iter()
            .map(|c| {
                joints
                    .iter()
                    .map(|j| c.joints()[..c.joints().len() - 1].contains(j))
                    .collect()
            })
            .collect();
        Ok(MultiSolver {
            limits: joints
                .iter()
                .map(|&j| limits.map_or(JointLimit::Free, |l| l.joint(j)))
                .collect(),
            rest: joints
                .iter()
                .map(|&j| skeleton.rest()[j].rotation)
                .collect(),
            joints,
            tips: tips.to_vec(),
            above,
            world: vec![Quat::IDENTITY; skeleton.len()],
            pos: vec![Vec3::ZERO; skeleton.len()],
        })
    }

    fn forward(&mut self, skeleton: &Skeleton, pose: &Pose) {
        for j in 0..skeleton.len() {
            let (q, t) = (pose.rotations[j], pose.translations[j]);
            match skeleton.parent(j) {
                Some(p) => {
                    self.pos[j] = self.pos[p] + self.world[p] * t;
                    self.world[j] = (self.world[p] * q).normalize();
                }
                None => {
                    self.pos[j] = t;
                    self.world[j] = q;
                }
            }
        }
    }

    /// Solves `pose` (the sub-tree's rotations change) for one target an effector, in
    /// the order given to [`MultiSolver::new`]; one [`Solution`] an effector in `out`.
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        targets: &[EffectorTarget],
        options: &SolveOptions,
        out: &mut [Solution],
    ) -> Result<(), IkError> {
        let m = self.tips.len();
        if targets.len() != m || out.len() != m {
            return Err(IkError::PoseSize {
                expected: m,
                found: targets.len(),
            });
        }
        if pose.rotations.len() != skeleton.len() || pose.translations.len() != skeleton.len() {
            return Err(IkError::PoseSize {
                expected: skeleton.len(),
                found: pose.rotations.len(),
            });
        }
        if let Some(t) = targets
            .iter()
            .find(|t| !(t.position.is_finite() && t.weight.is_finite()))
        {
            return Err(IkError::Target(t.position));
        }
        self.forward(skeleton, pose);
        let size = self
            .joints
            .iter()
            .map(|&j| self.pos[j])
            .fold(Vec3::ZERO, |a, p| a.max(p.abs()))
            .length()
            .max(1e-6);
        let mut it = 0;
        loop {
            let worst = (0..m)
                .map(|i| self.pos[self.tips[i]].distance(targets[i].position))
                .fold(0.0f32, f32::max);
            if worst <= options.tolerance || it >= options.iterations {
                break;
            }
            it += 1;
            self.step(pose, targets, 0.01 * size.min(10.0 * worst));
            self.forward(skeleton, pose);
        }
        for i in 0..m {
            let error = self.pos[self.tips[i]].distance(targets[i].position);
            out[i] = Solution {
                error,
                iterations: it,
                converged: error <= options.tolerance,
            };
        }
        Ok(())
    }

    fn step(&mut self, pose: &mut Pose, targets: &[EffectorTarget], damping: f32) {
        let m = self.tips.len();
        let n = 3 * m;
        let mut a = [0.0f64; N * N];
        let mut b = [0.0f64; N];
        for i in 0..m {
            let e = targets[i].position - self.pos[self.tips[i]];
            for c in 0..3 {
                b[3 * i + c] = (targets[i].weight * e[c]) as f64;
            }
        }
        for (k, &j) in self.joints.iter().enumerate() {
            let p = self.pos[j];
            for i in 0..m {
                if !self.above[i][k] {
                    continue;
                }
                let ri = self.pos[self.tips[i]] - p;
                for l in 0..m {
                    if !self.above[l][k] {
                        continue;
                    }
                    let rl = self.pos[self.tips[l]] - p;
                    let d = ri.dot(rl) as f64;
                    for r in 0..3 {
                        for c in 0..3 {
                            let diag = if r == c { d } else { 0.0 };
                            a[(3 * i + r) * N + 3 * l + c] += diag - (rl[r] * ri[c]) as f64;
                        }
                    }
                }
            }
        }
        for r in 0..n {
            a[r * N + r] += (damping * damping) as f64;
        }
        if !cholesky_solve(&mut a, &mut b, n) {
            return;
        }
        for (k, &j) in self.joints.iter().enumerate() {
            let mut w = Vec3::ZERO;
            for i in 0..m {
                if self.above[i][k] {
                    let y = Vec3::new(b[3 * i] as f32, b[3 * i + 1] as f32, b[3 * i + 2] as f32);
                    w += (self.pos[self.tips[i]] - self.pos[j]).cross(y);
                }
            }
            let angle = w.length();
            if !(angle > 1e-12 && angle.is_finite()) {
                continue;
            }
            let dq = Quat::from_axis_angle(w / angle, angle.min(0.5));
            let parent = self.parent_world(j, pose);
            let q = (parent.inverse() * dq * parent * pose.rotations[j]).normalize();
            pose.rotations[j] = self.limits[k].clamp(self.rest[k], q);
        }
    }

    /// The world rotation of `j`'s parent as it was before this step.
    fn parent_world(&self, j: usize, pose: &Pose) -> Quat {
        (self.world[j] * pose.rotations[j].inverse()).normalize()
    }
}

/// Solves `a x = b` in place (`a` symmetric positive definite, `n × n` in an `N × N`
/// array, row-major); `x` in `b`. `false` when `a` is not positive definite.
fn cholesky_solve(a: &mut [f64; N * N], b: &mut [f64; N], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * N + j];
        for k in 0..j {
            d -= a[j * N + k] * a[j * N + k];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[j * N + j] = d;
        for i in j + 1..n {
            let mut s = a[i * N + j];
            for k in 0..j {
                s -= a[i * N + k] * a[j * N + k];
            }
            a[i * N + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * N + k] * b[k];
        }
        b[i] = s / a[i * N + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * N + i] * b[k];
        }
        b[i] = s / a[i * N + i];
    }
    true
}

/// The lowest joint above (or at) every one of `tips`: where a sub-tree that moves them
/// all starts. `None` when they lie in different trees.
pub fn common_root(skeleton: &Skeleton, tips: &[usize]) -> Option<usize> {
    let mut r = *tips.first()?;
    loop {
        if tips.iter().all(|&t| is_above(skeleton, r, t)) {
            return Some(r);
        }
        r = skeleton.parent(r)?;
    }
}

fn is_above(skeleton: &Skeleton, a: usize, mut b: usize) -> bool {
    loop {
        if a == b {
            return true;
        }
        match skeleton.parent(b) {
            Some(p) => b = p,
            None => return false,
        }
    }
}
