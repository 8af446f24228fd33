//! Inverse kinematics: given where an end effector must be, the joint rotations that
//! put it there.
//!
//! Solvers: [`two_bone`] (analytic, law of cosines), [`fabrik`] (Aristidou and Lasenby
//! 2011), [`ccd`] (cyclic coordinate descent) and [`dls`] (damped least squares) on a
//! [`Chain`] of a skeleton, all
//! honouring [`JointLimit`]s ([`limits`]). They follow the job shape of the runtime: a
//! [`ChainSolver`] is made once for a chain (checked, scratch allocated), then each
//! solve reads and writes the caller's local rotations without allocating. Bone
//! lengths are kept by construction: only rotations change.

pub mod ccd;
pub mod dls;
pub mod fabrik;
mod fabrik_lanes;
pub mod fabrik_tree;
pub mod footlock;
pub mod limits;
pub mod multi;
pub mod two_bone;

pub use limits::{JointLimit, Limits};

use crate::pose::Pose;
use crate::skeleton::Skeleton;
use glam::{Mat4, Quat, Vec3};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error("joint {0} is not an ancestor of joint {1}: no chain between them")]
    NotAChain(usize, usize),
    #[error("a chain needs at least two joints (a bone), found {0}")]
    TooShort(usize),
    #[error("joint {0} does not exist: the skeleton has {1} joints")]
    NoJoint(usize, usize),
    #[error("the target must be a finite point, found {0}")]
    Target(Vec3),
    #[error("the chain has no length: every bone of it is of zero length")]
    ZeroLength,
    #[error("the pose has {found} joints, the skeleton {expected}")]
    PoseSize { expected: usize, found: usize },
    #[error("two-bone IK needs a chain of three joints (two bones), found {0}")]
    NotTwoBones(usize),
    #[error("several effectors take 1 to {max} effectors, found {0}", max = multi::MAX_EFFECTORS)]
    Effectors(usize),
    #[error("several effectors are solved by fabrik or dls, not {0:?}")]
    MultiMethod(Method),
    #[error("orientation targets are solved with the others over one sub-tree: by fabrik or dls, with one root (or none) named for all")]
    Orientation,
    #[error("the targets' joints lie in different trees of the skeleton")]
    Disjoint,
    #[error("a turn must be a finite, non-zero quaternion, found {0}")]
    Rotation(Quat),
}

/// Joints from a chain's first joint (which rotates too) down to its tip, each the
/// parent of the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    joints: Vec<usize>,
}

impl Chain {
    /// The chain from `root` down to `tip`; `root` must be an ancestor of `tip`.
    pub fn new(skeleton: &Skeleton, root: usize, tip: usize) -> Result<Chain, IkError> {
        let n = skeleton.len();
        for j in [root, tip] {
            if j >= n {
                return Err(IkError::NoJoint(j, n));
            }
        }
        let mut joints = vec![tip];
        let mut j = tip;
        while j != root {
            j = skeleton.parent(j).ok_or(IkError::NotAChain(root, tip))?;
            joints.push(j);
        }
        joints.reverse();
        if joints.len() < 2 {
            return Err(IkError::TooShort(joints.len()));
        }
        Ok(Chain { joints })
    }

    pub fn joints(&self) -> &[usize] {
        &self.joints
    }

    pub fn tip(&self) -> usize {
        self.joints[self.joints.len() - 1]
    }
}

/// How many times a solve that may translate its root solves again after moving it.
pub const TRANSLATE_ROUNDS: usize = 4;

/// Which solver, and how hard it tries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    pub method: Method,
    /// Stop when the tip is this close to the target (skeleton units).
    pub tolerance: f32,
    pub iterations: usize,
    /// Whether the chain's first joint may also translate (in its parent's frame), as
    /// little as needed: only when the rotations leave the target unreached, by what
    /// they left (see [`ChainSolver::solve`] and [`multi`]).
    pub translate_root: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            method: Method::Fabrik,
            tolerance: 1e-4,
            iterations: 100,
            translate_root: false,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Fabrik,
    Ccd,
    /// Damped least squares.
    Dls,
    TwoBone,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// Distance from the tip to the target after the solve.
    pub error: f32,
    pub iterations: usize,
    /// Whether the error is within the tolerance (an unreachable target never is).
    pub converged: bool,
}

/// A chain made ready to solve: the bones' offsets and lengths from the skeleton's
/// rest pose (the translations a solve keeps), the limits of its joints, and scratch
/// for positions and rotations.
#[derive(Debug, Clone)]
pub struct ChainSolver {
    pub(crate) chain: Chain,
    /// Translation of chain joint k+1 in joint k's frame, and its length.
    pub(crate) offsets: Vec<Vec3>,
    pub(crate) lengths: Vec<f32>,
    pub(crate) reach: f32,
    pub(crate) limits: Vec<JointLimit>,
    /// Whether any of them is not free.
    pub(crate) limited: bool,
    /// Rest rotations of the chain's joints (limits are relative to them).
    pub(crate) rest: Vec<Quat>,
    // Scratch: model positions, world rotations, FABRIK's points.
    pub(crate) pos: Vec<Vec3>,
    pub(crate) world: Vec<Quat>,
    pub(crate) points: Vec<Vec3>,
    pub(crate) local: Vec<Quat>,
}

/// The frame above a chain's first joint: its parent's model rotation and position
/// (unit scale), and the first joint's own translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Base {
    pub rotation: Quat,
    pub position: Vec3,
    pub translation: Vec3,
}

impl ChainSolver {
    /// A solver for `chain` of `skeleton`, with `limits` (one per skeleton joint, or
    /// none: free joints).
    pub fn new(
        skeleton: &Skeleton,
        chain: Chain,
        limits: Option<&Limits>,
    ) -> Result<ChainSolver, IkError> {
        let j = &chain.joints;
        let offsets: Vec<Vec3> = j[1..]
            .iter()
            .map(|&c| skeleton.rest()[c].translation)
            .collect();
        let lengths: Vec<f32> = offsets.iter().map(|o| o.length()).collect();
        let reach: f32 = lengths.iter().sum();
        if !(reach > 0.0 && reach.is_finite()) {
            return Err(IkError::ZeroLength);
        }
        let limits: Vec<JointLimit> = j
            .iter()
            .map(|&k| limits.map_or(JointLimit::Free, |l| l.joint(k)))
            .collect();
        let n = j.len();
        Ok(ChainSolver {
            rest: j.iter().map(|&k| skeleton.rest()[k].rotation).collect(),
            chain,
            offsets,
            lengths,
            reach,
            limited: limits.iter().any(|l| *l != JointLimit::Free),
            limits,
            pos: vec![Vec3::ZERO; n],
            world: vec![Quat::IDENTITY; n],
            points: vec![Vec3::ZERO; n],
            local: vec![Quat::IDENTITY; n],
        })
    }

    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The base of the chain in `pose` of `skeleton` (forward kinematics down to the
    /// first joint's parent).
    pub fn base(&self, skeleton: &Skeleton, pose: &Pose) -> Base {
        let first = self.chain.joints[0];
        // Composed bottom-up, `(q, t) = local(j) * (q, t)` from the parent to the root:
        // no list of ancestors to allocate.
        let (mut q, mut p) = (Quat::IDENTITY, Vec3::ZERO);
        let mut k = skeleton.parent(first);
        while let Some(j) = k {
            p = pose.rotations[j] * p + pose.translations[j];
            q = pose.rotations[j] * q;
            k = skeleton.parent(j);
        }
        Base {
            rotation: q.normalize(),
            position: p,
            translation: pose.translations[first],
        }
    }

    /// Positions and world rotations of the chain's joints from `local` (one rotation a
    /// chain joint).
    pub(crate) fn forward(&mut self, base: &Base, local: &[Quat]) {
        self.world[0] = (base.rotation * local[0]).normalize();
        self.pos[0] = base.position + base.rotation * base.translation;
        for k in 0..self.chain.joints.len() - 1 {
            self.forward_next(local, k);
        }
    }

    /// Sets chain joint `k`'s rotation so that its world rotation becomes `world`,
    /// within its limits; returns the world rotation it got.
    pub(crate) fn set_world(
        &mut self,
        base: &Base,
        local: &mut [Quat],
        k: usize,
        world: Quat,
    ) -> Quat {
        let parent = if k == 0 {
            base.rotation
        } else {
            self.world[k - 1]
        };
        let q = (parent.inverse() * world).normalize();
        local[k] = self.limits[k].clamp(self.rest[k], q);
        self.world[k] = (parent * local[k]).normalize();
        self.world[k]
    }

    /// Solves for the tip at `target`, reading and writing `local` (the local rotations
    /// of the chain's joints, in chain order).
    pub fn solve_local(
        &mut self,
        base: &Base,
        local: &mut [Quat],
        target: Vec3,
        options: &SolveOptions,
    ) -> Result<Solution, IkError> {
        if !target.is_finite() {
            return Err(IkError::Target(target));
        }
        // Out of reach: the closed form, the chain straightened towards the target.
        // The forward kinematics done here is where the iterative solvers start.
        if options.method != Method::TwoBone {
            self.forward(base, local);
            if self.pos[0].distance(target) >= self.reach {
                self.reach_towards(base, local, target);
                let error = self.error(target);
                return Ok(Solution {
                    error,
                    iterations: 1,
                    converged: error <= options.tolerance,
                });
            }
        }
        match options.method {
            Method::Fabrik => Ok(fabrik::solve(self, base, local, target, options)),
            Method::Ccd => Ok(ccd::solve(self, base, local, target, options)),
            Method::Dls => Ok(dls::solve(self, base, local, target, options)),
            Method::TwoBone => two_bone::solve(
                self,
                base,
                local,
                target,
                &two_bone::TwoBoneOptions::default(),
                options,
            ),
        }
    }

    /// Solves on a whole pose of `skeleton`: the chain's joints' rotations in `pose`
    /// change, nothing else; with `translate_root`, also the first joint's translation
    /// when the rotations alone leave the target unreached: it moves by what they left
    /// (in its parent's frame) and the chain is solved again, up to
    /// [`TRANSLATE_ROUNDS`] times.
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        target: Vec3,
        options: &SolveOptions,
    ) -> Result<Solution, IkError> {
        if pose.rotations.len() != skeleton.len() || pose.translations.len() != skeleton.len() {
            return Err(IkError::PoseSize {
                expected: skeleton.len(),
                found: pose.rotations.len(),
            });
        }
        let mut base = self.base(skeleton, pose);
        let mut local = std::mem::take(&mut self.local);
        for (q, &j) in local.iter_mut().zip(&self.chain.joints) {
            *q = pose.rotations[j];
        }
        let rounds = if options.translate_root {
            TRANSLATE_ROUNDS
        } else {
            1
        };
        let mut s = self.solve_local(&base, &mut local, target, options);
        let mut done = 0;
        for _ in 1..rounds {
            let Ok(sol) = s else { break };
            done += sol.iterations;
            if sol.converged {
                break;
            }
            let shift = target - self.pos[self.pos.len() - 1];
            base.translation += base.rotation.inverse() * shift;
            s = self.solve_local(&base, &mut local, target, options);
        }
        if let Ok(sol) = &mut s {
            sol.iterations += done;
        }
        pose.translations[self.chain.joints[0]] = base.translation;
        for (&j, q) in self.chain.joints.iter().zip(&local) {
            pose.rotations[j] = *q;
        }
        self.local = local;
        s
    }

    /// The tip's position for `local`.
    pub fn tip_position(&mut self, base: &Base, local: &[Quat]) -> Vec3 {
        self.forward(base, local);
        self.pos[self.pos.len() - 1]
    }

    /// Straightens the chain towards `target` (what an unreachable target gets): each
    /// bone in turn turned, by the shortest arc, to point at it. Like the iterative
    /// solvers, it starts from `pos` and `world` holding `local`'s forward kinematics.
    pub(crate) fn reach_towards(&mut self, base: &Base, local: &mut [Quat], target: Vec3) {
        let n = self.chain.joints.len();
        for k in 0..n - 1 {
            let bone = self.world[k] * self.offsets[k];
            let want = target - self.pos[k];
            if let (Some(a), Some(b)) = (bone.try_normalize(), want.try_normalize()) {
                let w = arc(a, b) * self.world[k];
                self.set_world(base, local, k, w);
            }
            self.forward_next(local, k);
        }
    }

    /// Places chain joint `k + 1` from joint `k`'s world rotation: what a pass that sets
    /// the joints root first needs before the next joint (the ones further down are
    /// placed in their turn, so the pass stays linear in the chain's length).
    #[inline(always)]
    pub(crate) fn forward_next(&mut self, local: &[Quat], k: usize) {
        self.pos[k + 1] = self.pos[k] + self.world[k] * self.offsets[k];
        self.world[k + 1] = unit(self.world[k] * local[k + 1]);
    }

    pub(crate) fn error(&self, target: Vec3) -> f32 {
        self.pos[self.pos.len() - 1].distance(target)
    }
}

/// `q / |q|` by [`crate::math::inv_sqrt`]: the solvers renormalise a quaternion at
/// every joint of every pass, one after the other, and wait on it.
#[inline(always)]
pub(crate) fn unit(q: Quat) -> Quat {
    q * crate::math::inv_sqrt(q.length_squared())
}

/// The shortest rotation taking unit `a` to unit `b`, `q = (a × b, 1 + a·b)`
/// normalised: exact down to the smallest angles (glam's `from_rotation_arc` returns
/// the identity below 7e-4 rad, which stalls a solver 1e-4 of a metre-long chain
/// short); half a turn about any axis across `a` when they are opposite.
pub(crate) fn arc(a: Vec3, b: Vec3) -> Quat {
    let w = 1.0 + a.dot(b);
    if w < 1e-6 {
        return Quat::from_axis_angle(a.any_orthonormal_vector(), std::f32::consts::PI);
    }
    let c = a.cross(b);
    Quat::from_xyzw(c.x, c.y, c.z, w).normalize()
}

/// Model matrices are not needed by the solvers; this helper gives the tip's model
/// position of a pose for tests and front ends.
pub fn joint_position(skeleton: &Skeleton, pose: &Pose, joint: usize) -> Vec3 {
    let mut m = vec![Mat4::IDENTITY; skeleton.len()];
    crate::pose::forward_kinematics(skeleton, pose.as_ref(), &mut m)
        .expect("a pose of this skeleton");
    m[joint].w_axis.truncate()
}

/// Forward kinematics editing (a rotation gizmo): `joint` of `pose` turned by `by`, a
/// rotation in model space about the joint's own position, `L' = P⁻¹ · by · P · L`
/// (`P` the parent's model rotation), then brought within `limit` (relative to
/// `rest`: a hinge keeps only the part of the turn about its axis). Everything below
/// the joint follows; nothing else changes.
pub fn turn_joint(
    skeleton: &Skeleton,
    pose: &mut Pose,
    joint: usize,
    by: Quat,
    limit: JointLimit,
) -> Result<(), IkError> {
    if joint >= skeleton.len() || pose.rotations.len() != skeleton.len() {
        return Err(IkError::NoJoint(joint, skeleton.len()));
    }
    if !(by.is_finite() && by.length() > 1e-6) {
        return Err(IkError::Rotation(by));
    }
    let mut parent = Quat::IDENTITY;
    let mut k = skeleton.parent(joint);
    while let Some(j) = k {
        parent = pose.rotations[j] * parent;
        k = skeleton.parent(j);
    }
    let parent = parent.normalize();
    let q = (parent.inverse() * by.normalize() * parent * pose.rotations[joint]).normalize();
    pose.rotations[joint] = limit.clamp(skeleton.rest()[joint].rotation, q);
    Ok(())
}

/// The chain a target on `tip` moves when no root is named: up from `tip` to just
/// below the nearest ancestor where the tree branches (a hand's chain starts at the
/// clavicle, below the chest; a foot's at the thigh, below the hips), at most
/// `max_bones` bones.
pub fn default_chain(skeleton: &Skeleton, tip: usize, max_bones: usize) -> Result<Chain, IkError> {
    if tip >= skeleton.len() {
        return Err(IkError::NoJoint(tip, skeleton.len()));
    }
    let mut root = tip;
    let mut bones = 0;
    while let Some(p) = skeleton.parent(root) {
        if bones >= max_bones || (skeleton.children(p).len() > 1 && bones >= 1) {
            break;
        }
        root = p;
        bones += 1;
    }
    Chain::new(skeleton, root, tip)
}

/// The chain a drag of `tip` moves: up to its nearest ancestor among `pins` (which
/// turns but stays where it is), or [`default_chain`]'s when none is above it.
pub fn chain_to_pins(skeleton: &Skeleton, tip: usize, pins: &[usize]) -> Result<Chain, IkError> {
    if tip >= skeleton.len() {
        return Err(IkError::NoJoint(tip, skeleton.len()));
    }
    let mut k = skeleton.parent(tip);
    while let Some(p) = k {
        if pins.contains(&p) {
            return Chain::new(skeleton, p, tip);
        }
        k = skeleton.parent(p);
    }
    default_chain(skeleton, tip, 4)
}

/// Many targets for one chain from one starting pose: `out` gets, target by target,
/// the chain's local rotations (`chain length` a target), `solutions` how each solve
/// ended. On all cores with the feature `parallel` (each worker with its own copy of
/// the solver's scratch); the same results either way.
pub fn solve_many(
    solver: &ChainSolver,
    base: &Base,
    start: &[Quat],
    targets: &[Vec3],
    options: &SolveOptions,
    out: &mut [Quat],
    solutions: &mut [Solution],
) -> Result<(), IkError> {
    let n = solver.chain.joints.len();
    if start.len() != n || out.len() != n * targets.len() || solutions.len() != targets.len() {
        return Err(IkError::PoseSize {
            expected: n * targets.len(),
            found: out.len(),
        });
    }
    if let Some(t) = targets.iter().find(|t| !t.is_finite()) {
        return Err(IkError::Target(*t));
    }
    if options.method == Method::TwoBone && n != 3 {
        return Err(IkError::NotTwoBones(n));
    }
    const BLOCK: usize = 256;
    let blocks = out
        .chunks_mut(n * BLOCK)
        .zip(solutions.chunks_mut(BLOCK))
        .zip(targets.chunks(BLOCK));
    // FABRIK on free joints: eight targets at a time in lanes.
    let lanes = options.method == Method::Fabrik && !solver.limited;
    crate::parallel::for_each_with(
        blocks,
        targets.len() >= 2 * BLOCK,
        || (solver.clone(), Batch::new(n, lanes)),
        |(s, batch), ((out, sols), ts)| {
            s.forward(base, start);
            let root = s.pos[0];
            for ((local, sol), &t) in out.chunks_mut(n).zip(sols.iter_mut()).zip(ts) {
                if lanes && root.distance(t) < s.reach {
                    // Within reach: to the lanes, eight at a time, after this loop.
                    continue;
                }
                local.copy_from_slice(start);
                *sol = s.solve_local(base, local, t, options).unwrap_or(Solution {
                    error: f32::NAN,
                    iterations: 0,
                    converged: false,
                });
            }
            if lanes {
                batch.run(s, base, start, root, ts, options, out, sols);
            }
        },
    );
    Ok(())
}

/// Scratch of [`solve_many`]'s lane solves: the lanes, and the targets waiting for them.
struct Batch {
    lanes: Option<fabrik_lanes::Lanes>,
    waiting: Vec<usize>,
    goals: Vec<Vec3>,
    out: Vec<Quat>,
    sols: Vec<Solution>,
}

impl Batch {
    fn new(n: usize, lanes: bool) -> Batch {
        let none = Solution {
            error: f32::NAN,
            iterations: 0,
            converged: false,
        };
        Batch {
            lanes: lanes.then(|| fabrik_lanes::Lanes::new(n)),
            waiting: Vec::with_capacity(fabrik_lanes::LANES),
            goals: Vec::with_capacity(fabrik_lanes::LANES),
            out: vec![Quat::IDENTITY; n * fabrik_lanes::LANES],
            sols: vec![none; fabrik_lanes::LANES],
        }
    }

    /// Solves, eight at a time, the targets of `ts` within reach of `root` (the chain's
    /// first joint; the others are solved already), writing into their places of `out`
    /// and `sols`.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        s: &mut ChainSolver,
        base: &Base,
        start: &[Quat],
        root: Vec3,
        ts: &[Vec3],
        o: &SolveOptions,
        out: &mut [Quat],
        sols: &mut [Solution],
    ) {
        let Some(lanes) = self.lanes.as_mut() else {
            return;
        };
        let n = start.len();
        let mut k = 0;
        while k < ts.len() {
            self.waiting.clear();
            self.goals.clear();
            while k < ts.len() && self.waiting.len() < fabrik_lanes::LANES {
                if root.distance(ts[k]) < s.reach {
                    self.waiting.push(k);
                    self.goals.push(ts[k]);
                }
                k += 1;
            }
            if self.waiting.is_empty() {
                break;
            }
            let m = self.waiting.len();
            fabrik_lanes::solve(
                s,
                lanes,
                base,
                start,
                &self.goals,
                o,
                &mut self.out[..m * n],
                &mut self.sols[..m],
            );
            for (l, &i) in self.waiting.iter().enumerate() {
                out[i * n..(i + 1) * n].copy_from_slice(&self.out[l * n..(l + 1) * n]);
                sols[i] = self.sols[l];
            }
        }
    }
}

/// A target of a pose: the tip joint, the chain's first joint (`None`: as
/// [`default_chain`] finds it, or the lowest joint above all the targets when they are
/// solved together), the model-space point and optionally the tip's model rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub tip: usize,
    pub root: Option<usize>,
    pub position: Vec3,
    pub orientation: Option<Quat>,
}

impl Target {
    /// A position for `tip`, its chain found by [`default_chain`].
    pub fn at(tip: usize, position: Vec3) -> Target {
        Target {
            tip,
            root: None,
            position,
            orientation: None,
        }
    }
}

/// The solvers for a set of targets on one skeleton, made once, solved on many poses:
/// the targets together over the sub-tree that joins them ([`multi::MultiSolver`],
/// from the root they all name, or the lowest joint above them all) when the method
/// is FABRIK or damped least squares, they name one root or none, and there are
/// several of them or an orientation; otherwise chain by chain, one target after the
/// other, each on its own chain.
#[derive(Debug, Clone)]
pub enum PoseSolver {
    Together(Box<multi::MultiSolver>),
    Chains(Vec<ChainSolver>),
}

impl PoseSolver {
    pub fn new(
        skeleton: &Skeleton,
        targets: &[Target],
        method: Method,
        limits: Option<&Limits>,
    ) -> Result<PoseSolver, IkError> {
        let oriented = targets.iter().any(|t| t.orientation.is_some());
        // Together when they share a root (none named, or the same for all).
        let named = targets.first().and_then(|t| t.root);
        let together = matches!(method, Method::Fabrik | Method::Dls)
            && targets.iter().all(|t| t.root == named)
            && (targets.len() > 1 || oriented);
        if together {
            let tips: Vec<usize> = targets.iter().map(|t| t.tip).collect();
            if let Some(&t) = tips.iter().find(|&&t| t >= skeleton.len()) {
                return Err(IkError::NoJoint(t, skeleton.len()));
            }
            let root = match (named, tips.as_slice()) {
                (Some(r), _) => r,
                // A lone oriented target: its default chain's first joint.
                (None, [t]) => default_chain(skeleton, *t, 4)?.joints()[0],
                (None, _) => multi::common_root(skeleton, &tips).ok_or(IkError::Disjoint)?,
            };
            return Ok(PoseSolver::Together(Box::new(multi::MultiSolver::new(
                skeleton, root, &tips, limits,
            )?)));
        }
        if oriented {
            return Err(IkError::Orientation);
        }
        targets
            .iter()
            .map(|t| {
                let chain = match t.root {
                    Some(r) => Chain::new(skeleton, r, t.tip)?,
                    None => default_chain(skeleton, t.tip, 4)?,
                };
                ChainSolver::new(skeleton, chain, limits)
            })
            .collect::<Result<Vec<_>, _>>()
            .map(PoseSolver::Chains)
    }

    /// Solves `pose` for `targets` (the same joints, in the order given to
    /// [`PoseSolver::new`]); one [`Solution`] a target in `out`.
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut Pose,
        targets: &[Target],
        options: &SolveOptions,
        out: &mut [Solution],
    ) -> Result<(), IkError> {
        if out.len() != targets.len() {
            return Err(IkError::PoseSize {
                expected: targets.len(),
                found: out.len(),
            });
        }
        match self {
            PoseSolver::Together(m) => {
                let mut goals = [multi::EffectorTarget::at(Vec3::ZERO); multi::MAX_EFFECTORS];
                for (g, t) in goals.iter_mut().zip(targets) {
                    *g = multi::EffectorTarget {
                        position: t.position,
                        orientation: t.orientation,
                        weight: 1.0,
                    };
                }
                m.solve(skeleton, pose, &goals[..targets.len()], options, out)
            }
            PoseSolver::Chains(solvers) => {
                if solvers.len() != targets.len() {
                    return Err(IkError::PoseSize {
                        expected: solvers.len(),
                        found: targets.len(),
                    });
                }
                for ((s, t), o) in solvers.iter_mut().zip(targets).zip(out.iter_mut()) {
                    *o = s.solve(skeleton, pose, t.position, options)?;
                }
                Ok(())
            }
        }
    }
}

/// A copy of `clip` with frames `frames` solved so that each target's tip is at its
/// point (each frame from its own pose, by a [`PoseSolver`]); what `osteon ik` does.
/// Returns the clip and, per frame and target, how the solve ended.
pub fn solve_frames(
    clip: &crate::clip::Clip,
    frames: std::ops::Range<usize>,
    targets: &[Target],
    options: &SolveOptions,
    limits: Option<&Limits>,
) -> Result<(crate::clip::Clip, Vec<Solution>), IkError> {
    let sk = clip.skeleton();
    let j = sk.len();
    let mut solver = PoseSolver::new(sk, targets, options.method, limits)?;
    let mut out = clip.clone();
    let frames = frames.start.min(clip.num_frames())..frames.end.min(clip.num_frames());
    let none = Solution {
        error: f32::NAN,
        iterations: 0,
        converged: false,
    };
    let mut solutions = vec![none; frames.len() * targets.len()];
    for (k, f) in frames.enumerate() {
        let mut pose = Pose {
            rotations: out.frame(f).rotations.to_vec(),
            translations: out.frame(f).translations.to_vec(),
            scales: Vec::new(),
        };
        let sols = &mut solutions[k * targets.len()..(k + 1) * targets.len()];
        solver.solve(sk, &mut pose, targets, options, sols)?;
        out.rotations_mut()[f * j..(f + 1) * j].copy_from_slice(&pose.rotations);
        if options.translate_root {
            out.translations_mut()[f * j..(f + 1) * j].copy_from_slice(&pose.translations);
        }
    }
    Ok((out, solutions))
}
