//! Several effectors at once (both hands and the head of a humanoid) over the sub-tree
//! that joins them, by damped least squares or by FABRIK on the tree
//! ([`super::fabrik_tree`]).
//!
//! Damped least squares: with joint `k` at `p_k` turning about the world axes, each
//! position target `i` (effector at `e_i`, `r_ik = e_i - p_k` when k is at or above it,
//! else the block is zero) has the Jacobian blocks `J_ik = -[r_ik]×`, each orientation
//! target the blocks `s I` (`s` the sub-tree's reach, so that a radian weighs like a
//! length). With `B_bk` the blocks of row group `b`,
//!
//! `(J Jᵀ)_bc = Σ_k B_bk B_ckᵀ`, `(J Jᵀ + λ² I) y = (w_b e_b)_b`, `ω_k = Σ_b B_bkᵀ y_b`,
//!
//! where `e_b` is `t_i - e_i` for a position and `s` times the rotation vector of
//! `R_target R_effector⁻¹` for an orientation: a system of three rows a target
//! however many joints (solved by Cholesky in f64 on the stack, up to
//! [`MAX_EFFECTORS`] effectors, each with a position and an orientation). Weights `w_i`
//! say which target matters more when not all can be reached. Each joint's turn is
//! applied in its parent's frame as it was, clamped to its limits; forward kinematics
//! then places the sub-tree.
//!
//! With [`SolveOptions::translate_root`] the sub-tree's first joint also moves, only
//! when needed: when the rotations alone leave targets unreached (the solve stalls),
//! damped least squares goes on with the root's translation as three more unknowns
//! (blocks `I` for positions, `0` for orientations), for as many iterations again. So
//! reachable targets never move it.

use super::{IkError, JointLimit, Limits, Method, Solution, SolveOptions};
use crate::pose::Pose;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};

pub const MAX_EFFECTORS: usize = 8;
/// Row groups of three: a position and an orientation an effector.
const GROUPS: usize = 2 * MAX_EFFECTORS;

/// A target of one effector: where it must be, and optionally how it must be turned
/// (its model-space rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectorTarget {
    pub position: Vec3,
    pub orientation: Option<Quat>,
    pub weight: f32,
}

impl EffectorTarget {
    /// A position target of weight 1.
    pub fn at(position: Vec3) -> EffectorTarget {
        EffectorTarget {
            position,
            orientation: None,
            weight: 1.0,
        }
    }
}

/// A sub-tree of a skeleton ready to solve for several effectors.
#[derive(Debug, Clone)]
pub struct MultiSolver {
    /// The joints that turn, parents first (skeleton indices): the sub-tree's joints
    /// from its root down to the effectors, the effectors included (an orientation
    /// target turns its own joint).
    pub(crate) joints: Vec<usize>,
    pub(crate) tips: Vec<usize>,
    /// For each effector, a flag per entry of `joints`: at or above it.
    pub(crate) above: Vec<Vec<bool>>,
    /// Each entry of `joints`: its parent's entry (`None` for the sub-tree's root).
    pub(crate) parent: Vec<Option<usize>>,
    /// Each entry of `joints`: its children's entries.
    pub(crate) children: Vec<Vec<usize>>,
    /// Each entry of `joints`: the effector it is, if any.
    pub(crate) effector: Vec<Option<usize>>,
    pub(crate) limits: Vec<JointLimit>,
    pub(crate) rest: Vec<Quat>,
    /// The longest reach from the root to an effector (its bones' rest lengths).
    reach: f32,
    // Scratch: model rotations and positions of every skeleton joint; FABRIK's points,
    // sums and weights an entry of `joints`.
    pub(crate) world: Vec<Quat>,
    pub(crate) pos: Vec<Vec3>,
    pub(crate) points: Vec<Vec3>,
    pub(crate) sum: Vec<Vec3>,
    pub(crate) mass: Vec<f32>,
    /// Damped least squares' normal equations (`3g × 3g`, `g` row groups in use) and
    /// right-hand side.
    a: Vec<f64>,
    y: Vec<f64>,
    /// The sub-tree's rotations before a step (taken back if it makes things worse).
    saved: Vec<Quat>,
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
            return Err(IkError::Effectors(tips.len()));
        }
        let mut member = vec![false; skeleton.len()];
        let mut chains = Vec::new();
        for &t in tips {
            let c = super::Chain::new(skeleton, root, t)?;
            for &j in c.joints() {
                member[j] = true;
            }
            chains.push(c);
        }
        // Skeletons list parents before children: the members in index order are.
        let joints: Vec<usize> = (0..skeleton.len()).filter(|&j| member[j]).collect();
        let above = chains
            .iter()
            .map(|c| joints.iter().map(|j| c.joints().contains(j)).collect())
            .collect();
        let parent: Vec<Option<usize>> = joints
            .iter()
            .map(|&j| {
                skeleton
                    .parent(j)
                    .and_then(|p| joints.iter().position(|&k| k == p))
                    .filter(|_| j != root)
            })
            .collect();
        let mut children = vec![Vec::new(); joints.len()];
        for (k, p) in parent.iter().enumerate() {
            if let Some(p) = *p {
                children[p].push(k);
            }
        }
        let effector = joints
            .iter()
            .map(|j| tips.iter().position(|t| t == j))
            .collect();
        let n = joints.len();
        let reach = chains
            .iter()
            .map(|c| {
                c.joints()[1..]
                    .iter()
                    .map(|&j| skeleton.rest()[j].translation.length())
                    .sum::<f32>()
            })
            .fold(0.0f32, f32::max);
        if !(reach > 0.0 && reach.is_finite()) {
            return Err(IkError::ZeroLength);
        }
        Ok(MultiSolver {
            reach,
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
            parent,
            children,
            effector,
            world: vec![Quat::IDENTITY; skeleton.len()],
            pos: vec![Vec3::ZERO; skeleton.len()],
            points: vec![Vec3::ZERO; n],
            sum: vec![Vec3::ZERO; n],
            mass: vec![0.0; n],
            a: vec![0.0; 36 * tips.len() * tips.len()],
            y: vec![0.0; 6 * tips.len()],
            saved: vec![Quat::IDENTITY; n],
        })
    }

    /// The effectors, in the order targets are given.
    pub fn tips(&self) -> &[usize] {
        &self.tips
    }

    pub(crate) fn forward(&mut self, skeleton: &Skeleton, pose: &Pose) {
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

    /// The longest reach from the sub-tree's root to an effector (the sum of its
    /// bones' rest lengths): the scale of the damping, and of orientations: an
    /// orientation `θ` radians off counts as an error of `reach · θ` (so that it is
    /// within the tolerance when `θ <= tolerance / reach`).
    pub fn reach(&self) -> f32 {
        self.reach
    }

    /// The largest error over the targets: distances, and orientations as `size` times
    /// their angle.
    fn worst(&self, targets: &[EffectorTarget], size: f32) -> f32 {
        (0..self.tips.len())
            .map(|i| {
                let t = self.tips[i];
                let d = self.pos[t].distance(targets[i].position);
                match targets[i].orientation {
                    Some(q) => d.max(size * angle_between(q, self.world[t])),
                    None => d,
                }
            })
            .fold(0.0f32, f32::max)
    }

    /// Solves `pose` (the sub-tree's rotations change, and its root's translation with
    /// `translate_root`) for one target an effector, in the order given to
    /// [`MultiSolver::new`]; one [`Solution`] an effector in `out`. Methods: damped
    /// least squares, or FABRIK on the tree (orientation targets, and what FABRIK
    /// leaves when it stalls, are finished by damped least squares).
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
        if let Some(t) = targets.iter().find(|t| {
            !(t.position.is_finite()
                && t.weight.is_finite()
                && t.weight >= 0.0
                && t.orientation
                    .is_none_or(|q| q.is_finite() && q.length() > 0.5))
        }) {
            return Err(IkError::Target(t.position));
        }
        if !matches!(options.method, Method::Dls | Method::Fabrik) {
            return Err(IkError::MultiMethod(options.method));
        }
        let size = self.reach;
        self.forward(skeleton, pose);
        let mut it = 0;
        if options.method == Method::Fabrik {
            it = super::fabrik_tree::solve(self, skeleton, pose, targets, options);
        }
        let rest = SolveOptions {
            iterations: options.iterations - it.min(options.iterations),
            ..*options
        };
        it += self.dls(skeleton, pose, targets, &rest, size, false);
        // Out of reach of the rotations: the root's translation joins the solve.
        if options.translate_root && self.worst(targets, size) > options.tolerance {
            it += self.dls(skeleton, pose, targets, options, size, true);
        }
        self.forward(skeleton, pose);
        for i in 0..m {
            let t = self.tips[i];
            let mut error = self.pos[t].distance(targets[i].position);
            if let Some(q) = targets[i].orientation {
                error = error.max(size * angle_between(q, self.world[t]));
            }
            out[i] = Solution {
                error,
                iterations: it,
                converged: error <= options.tolerance,
            };
        }
        Ok(())
    }

    /// Damped least squares steps until every target is within the tolerance, from
    /// `pos`/`world` holding `pose`'s forward kinematics; returns the steps taken.
    fn dls(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        targets: &[EffectorTarget],
        options: &SolveOptions,
        size: f32,
        translate: bool,
    ) -> usize {
        let (mut it, mut best, mut stalled) = (0, f32::INFINITY, 0);
        // Levenberg-Marquardt's safeguard: a step that makes the worst error grow is
        // taken back and the damping raised fourfold (near a singular pose, a stretched
        // arm asked to bend, undamped steps overshoot and oscillate); each step taken
        // lowers it again.
        let mut scale = 1.0f32;
        let root = self.joints[0];
        let mut worst = self.worst(targets, size);
        loop {
            // Ten steps without a gain of a thousandth: as close as it gets (targets
            // out of reach), which is when a root that may translate moves.
            if worst < 0.999 * best {
                (best, stalled) = (worst, 0);
            } else {
                stalled += 1;
            }
            if worst <= options.tolerance || it >= options.iterations || stalled >= 10 {
                return it;
            }
            it += 1;
            for (k, &j) in self.joints.iter().enumerate() {
                self.saved[k] = pose.rotations[j];
            }
            let saved_root = pose.translations[root];
            let damping = scale * 0.01 * size.min(10.0 * worst);
            self.step(skeleton, pose, targets, size, damping, translate);
            self.forward(skeleton, pose);
            let now = self.worst(targets, size);
            if now > worst {
                for (k, &j) in self.joints.iter().enumerate() {
                    pose.rotations[j] = self.saved[k];
                }
                pose.translations[root] = saved_root;
                self.forward(skeleton, pose);
                scale = (scale * 4.0).min(1e6);
            } else {
                worst = now;
                scale = (scale * 0.5).max(1.0);
            }
        }
    }

    /// The blocks `B_bk` of row group `b` (effector `b / 2`, a position when even) for
    /// entry `k` of `joints`, as `(r, s)`: `B = -[r]×` for a position, `s I` for an
    /// orientation; `None` when zero.
    fn block(&self, b: usize, k: usize, size: f32) -> Option<(Vec3, f32)> {
        let i = b / 2;
        if !self.above[i][k] {
            return None;
        }
        if b.is_multiple_of(2) {
            Some((self.pos[self.tips[i]] - self.pos[self.joints[k]], 0.0))
        } else {
            Some((Vec3::ZERO, size))
        }
    }

    /// The row groups in use (every position, the orientations asked for) and their
    /// count.
    fn groups(targets: &[EffectorTarget]) -> ([usize; GROUPS], usize) {
        let mut groups = [0usize; GROUPS];
        let mut g = 0;
        for (i, t) in targets.iter().enumerate() {
            groups[g] = 2 * i;
            g += 1;
            if t.orientation.is_some() {
                groups[g] = 2 * i + 1;
                g += 1;
            }
        }
        (groups, g)
    }

    /// `J Jᵀ` into `a` (row-major, `3g × 3g` for `g` row groups) and the weighted
    /// errors into `y`, for the row groups `groups`.
    fn normal_equations(
        &self,
        targets: &[EffectorTarget],
        groups: &[usize],
        size: f32,
        translate: bool,
        a: &mut [f64],
        y: &mut [f64],
    ) {
        // Row-major with stride n: only the part in use is cleared.
        let n = 3 * groups.len();
        a[..n * n].fill(0.0);
        y[..n].fill(0.0);
        for (r, &b) in groups.iter().enumerate() {
            let t = &targets[b / 2];
            let tip = self.tips[b / 2];
            let e = if b.is_multiple_of(2) {
                t.position - self.pos[tip]
            } else {
                size * rotation_vector(t.orientation.unwrap() * self.world[tip].inverse())
            };
            for c in 0..3 {
                y[3 * r + c] = (t.weight * e[c]) as f64;
            }
        }
        for k in 0..self.joints.len() {
            for (r, &b) in groups.iter().enumerate() {
                let Some(bb) = self.block(b, k, size) else {
                    continue;
                };
                for (c, &d) in groups.iter().enumerate() {
                    let Some(dd) = self.block(d, k, size) else {
                        continue;
                    };
                    let m = block_product(bb, dd);
                    for u in 0..3 {
                        for v in 0..3 {
                            a[(3 * r + u) * n + 3 * c + v] += m[u][v];
                        }
                    }
                }
            }
        }
        // The root's translation: `I` blocks for every position, so `I` in `J Jᵀ` for
        // every pair of positions.
        if translate {
            for (r, &b) in groups.iter().enumerate() {
                for (c, &d) in groups.iter().enumerate() {
                    if b.is_multiple_of(2) && d.is_multiple_of(2) {
                        for u in 0..3 {
                            a[(3 * r + u) * n + 3 * c + u] += 1.0;
                        }
                    }
                }
            }
        }
    }

    fn step(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        targets: &[EffectorTarget],
        size: f32,
        damping: f32,
        translate: bool,
    ) {
        let (groups, g) = Self::groups(targets);
        let groups = &groups[..g];
        let n = 3 * g;
        let (mut a, mut y) = (std::mem::take(&mut self.a), std::mem::take(&mut self.y));
        self.normal_equations(targets, groups, size, translate, &mut a, &mut y);
        for r in 0..n {
            a[r * n + r] += (damping * damping) as f64;
        }
        if cholesky_solve(&mut a, &mut y, n) {
            self.apply(skeleton, pose, groups, &y, size, translate);
        }
        (self.a, self.y) = (a, y);
    }

    /// Turns the joints (and moves the root) by the step `y` solved for.
    fn apply(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        groups: &[usize],
        y: &[f64],
        size: f32,
        translate: bool,
    ) {
        for (k, &j) in self.joints.iter().enumerate() {
            // ω_k = Σ_b B_bkᵀ y_b: r × y for a position, s y for an orientation.
            let mut w = Vec3::ZERO;
            for (r, &b) in groups.iter().enumerate() {
                if let Some((rv, s)) = self.block(b, k, size) {
                    let yb = Vec3::new(y[3 * r] as f32, y[3 * r + 1] as f32, y[3 * r + 2] as f32);
                    w += if b.is_multiple_of(2) {
                        rv.cross(yb)
                    } else {
                        s * yb
                    };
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
        if translate {
            // Δx = Σ_b y_b over the positions, at most half the reach a step.
            let mut d = Vec3::ZERO;
            for (r, &b) in groups.iter().enumerate() {
                if b.is_multiple_of(2) {
                    d += Vec3::new(y[3 * r] as f32, y[3 * r + 1] as f32, y[3 * r + 2] as f32);
                }
            }
            let d = d.clamp_length_max(0.5 * size);
            let root = self.joints[0];
            let parent = skeleton
                .parent(root)
                .map_or(Quat::IDENTITY, |p| self.world[p]);
            pose.translations[root] += parent.inverse() * d;
        }
    }

    /// The world rotation of `j`'s parent as it was before this step.
    pub(crate) fn parent_world(&self, j: usize, pose: &Pose) -> Quat {
        (self.world[j] * pose.rotations[j].inverse()).normalize()
    }
}

/// `B Dᵀ` for two blocks as [`MultiSolver::block`] gives them (`-[r]×` or `s I`):
/// `[r]×[d]×ᵀ = (r·d) I - d rᵀ`, `-[r]× (s I) = -s[r]×`, `s I (-[d]×)ᵀ = s [d]×`,
/// `s t I`.
fn block_product(b: (Vec3, f32), d: (Vec3, f32)) -> [[f64; 3]; 3] {
    let mut m = [[0.0f64; 3]; 3];
    let skew = |v: Vec3, f: f32| {
        let v = v * f;
        [[0.0, -v.z, v.y], [v.z, 0.0, -v.x], [-v.y, v.x, 0.0]]
            .map(|row: [f32; 3]| row.map(f64::from))
    };
    match (b.1 == 0.0, d.1 == 0.0) {
        (true, true) => {
            let (r, dv) = (b.0, d.0);
            let dot = r.dot(dv) as f64;
            for (u, row) in m.iter_mut().enumerate() {
                for (v, x) in row.iter_mut().enumerate() {
                    *x = if u == v { dot } else { 0.0 } - (dv[u] * r[v]) as f64;
                }
            }
        }
        (true, false) => m = skew(b.0, -d.1),
        (false, true) => m = skew(d.0, b.1),
        (false, false) => {
            for (u, row) in m.iter_mut().enumerate() {
                row[u] = (b.1 * d.1) as f64;
            }
        }
    }
    m
}

/// The rotation vector (axis times angle in `[0, π]`) of unit `q`.
pub(crate) fn rotation_vector(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = Vec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        return 2.0 * v;
    }
    v * (2.0 * s.atan2(q.w) / s)
}

/// The angle of the rotation between two unit quaternions, in `[0, π]`.
pub(crate) fn angle_between(a: Quat, b: Quat) -> f32 {
    rotation_vector(a * b.inverse()).length()
}

/// Solves `a x = b` in place (`a` symmetric positive definite, `n × n` in an `N × N`
/// array, row-major); `x` in `b`. `false` when `a` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::JointDef;

    /// A branched skeleton (a spine splitting into two arms) in a bent pose.
    fn branched() -> (Skeleton, Pose) {
        let defs = vec![
            JointDef::new("root", None, Vec3::ZERO),
            JointDef::new("spine", Some(0), Vec3::new(0.0, 1.0, 0.1)),
            JointDef::new("chest", Some(1), Vec3::new(0.1, 0.8, 0.0)),
            JointDef::new("l_arm", Some(2), Vec3::new(0.5, 0.2, 0.0)),
            JointDef::new("l_hand", Some(3), Vec3::new(0.7, -0.1, 0.1)),
            JointDef::new("r_arm", Some(2), Vec3::new(-0.5, 0.2, 0.0)),
            JointDef::new("r_hand", Some(5), Vec3::new(-0.6, 0.0, -0.2)),
        ];
        let sk = Skeleton::new(defs).unwrap();
        let mut pose = Pose::rest(&sk);
        for (k, q) in pose.rotations.iter_mut().enumerate() {
            let k = k as f32;
            *q = Quat::from_euler(glam::EulerRot::ZXY, 0.3 * k.sin(), 0.2 * k.cos(), 0.1 * k);
        }
        (sk, pose)
    }

    /// `J Jᵀ` from the blocks equals `J Jᵀ` of the Jacobian measured by central
    /// differences of the forward kinematics (each joint turned about a world axis in
    /// its parent's frame, as a step turns it), positions and orientations.
    #[test]
    fn jacobian_blocks_match_finite_differences() {
        let (sk, pose) = branched();
        let tips = [4, 6];
        let mut s = MultiSolver::new(&sk, 0, &tips, None).unwrap();
        let targets = [
            EffectorTarget {
                position: Vec3::new(1.0, 2.0, 0.5),
                orientation: Some(Quat::from_rotation_y(0.4)),
                weight: 1.0,
            },
            EffectorTarget::at(Vec3::new(-1.0, 1.5, 0.0)),
        ];
        s.forward(&sk, &pose);
        let size = s.reach();
        let (groups, g) = MultiSolver::groups(&targets);
        let groups = &groups[..g];
        let n = 3 * GROUPS;
        let (mut a, mut a_moving, mut y) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n]);
        s.normal_equations(&targets, groups, size, false, &mut a, &mut y);
        s.normal_equations(&targets, groups, size, true, &mut a_moving, &mut y);
        let n = 3 * g;
        // Measured Jacobian: 3g rows, 3 columns a turning joint, then 3 for the root's
        // translation.
        let cols = 3 * s.joints.len();
        let mut jac = vec![vec![0.0f64; cols]; 3 * g];
        let eps = 1e-3f32;
        let measure = |p: &Pose| {
            let mut t = s.clone();
            t.forward(&sk, p);
            groups
                .iter()
                .map(|&b| {
                    let tip = tips[b / 2];
                    if b.is_multiple_of(2) {
                        t.pos[tip]
                    } else {
                        // Orientation rows are size times the rotation vector.
                        size * rotation_vector(t.world[tip] * s.world[tip].inverse())
                    }
                })
                .collect::<Vec<Vec3>>()
        };
        for (k, &j) in s.joints.iter().enumerate() {
            for axis in 0..3 {
                let e = Vec3::AXES[axis];
                let turned = |angle: f32| {
                    let mut p = pose.clone();
                    let parent = s.parent_world(j, &pose);
                    let dq = Quat::from_axis_angle(e, angle);
                    p.rotations[j] = parent.inverse() * dq * parent * pose.rotations[j];
                    measure(&p)
                };
                let (plus, minus) = (turned(eps), turned(-eps));
                for r in 0..g {
                    let d = (plus[r] - minus[r]) / (2.0 * eps);
                    for c in 0..3 {
                        jac[3 * r + c][3 * k + axis] = d[c] as f64;
                    }
                }
            }
        }
        let mut moving = jac.clone();
        for axis in 0..3 {
            let moved = |d: f32| {
                let mut p = pose.clone();
                p.translations[0] += Vec3::AXES[axis] * d;
                measure(&p)
            };
            let (plus, minus) = (moved(eps), moved(-eps));
            for (r, row) in moving.iter_mut().enumerate() {
                row.push(((plus[r / 3] - minus[r / 3]) / (2.0 * eps))[r % 3] as f64);
            }
        }
        let mut worst = 0.0f64;
        for r in 0..3 * g {
            for c in 0..3 * g {
                let jjt: f64 = (0..cols).map(|x| jac[r][x] * jac[c][x]).sum();
                worst = worst.max((jjt - a[r * n + c]).abs());
                let jjt: f64 = (0..cols + 3).map(|x| moving[r][x] * moving[c][x]).sum();
                worst = worst.max((jjt - a_moving[r * n + c]).abs());
            }
        }
        let big = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            worst < 1e-4 * big,
            "J Jᵀ differs from finite differences by {worst} (largest entry {big})"
        );
    }

    /// The best rotation recovers a rotation applied to two or three directions.
    #[test]
    fn best_rotation_recovers_a_known_rotation() {
        for k in 0..200 {
            let t = k as f32;
            let r = Quat::from_euler(glam::EulerRot::XYZ, 1.3 * t.sin(), 0.7 * t, 0.5 * t.cos())
                .normalize();
            let a = [
                Vec3::new(t.cos(), 0.3, t.sin()).normalize(),
                Vec3::new(-0.2, (2.0 * t).sin(), 1.0).normalize(),
                Vec3::new(0.5, -1.0, (3.0 * t).cos()).normalize(),
            ];
            let b = a.map(|v| r * v);
            for c in [2, 3] {
                let q = super::super::fabrik_tree::best_rotation(&a[..c], &b[..c], &[1.0; 3][..c]);
                for i in 0..c {
                    assert!(
                        (q * a[i]).distance(b[i]) < 1e-4,
                        "case {k}, {c} vectors {} {:?} {:?}",
                        (q * a[i]).distance(b[i]),
                        q,
                        r
                    );
                }
            }
        }
    }
}
