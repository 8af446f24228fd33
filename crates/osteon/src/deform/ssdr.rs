//! A skinned rig fitted to a mesh sequence: Smooth Skinning Decomposition with Rigid
//! bones (Le and Deng 2012; EA's Dem Bones is the open reference). Given rest points
//! `p_i` and a sequence `v_i^t`, find `B` bones with rigid transforms `[R_j^t | T_j^t]`
//! per frame and weights `w_ij` (at most `K` per vertex, `w >= 0`, `Σ_j w_ij = 1`) that
//! minimise the linear blend skinning error
//!
//! `E = Σ_t Σ_i ‖ v_i^t − Σ_j w_ij (R_j^t p_i + T_j^t) ‖²`.
//!
//! - Initialisation (after Le and Deng 2014, "Robust and accurate skeletal rigging from
//!   mesh sequences"): one bone for every vertex, the bone with the largest error split
//!   in two until there are `B` (from the vertex it carries worst and its neighbours at
//!   rest, or by 2-means over its vertices' trajectories: whichever carries them
//!   better), then rounds of rigid clustering (each bone's transforms by Kabsch over
//!   its vertices, each vertex to the bone that carries it best) and of split and
//!   merge (the bone cheapest to lose takes half of the worst one while that helps).
//! - Then the block coordinate descent of the paper, for a number of rounds (each
//!   the weights once, then the transforms twice):
//!   - weights, a vertex at a time: with `d_j = stack_t (R_j^t p_i + T_j^t − v_i^t)`,
//!     the residual of bone `j` alone, and `Σ w = 1`, the error is `‖Σ_j w_j d_j‖²`,
//!     a least-squares problem over the simplex (translation invariant, whatever the
//!     origin), solved as non-negative least squares (Lawson and Hanson's active set)
//!     over the bones that carry the vertex best, with the sum held by a heavy
//!     penalty; the `K` largest kept and solved again;
//!   - transforms, a bone at a time (each sees the others' latest): with
//!     `q_i = v_i^t − Σ_{k≠j} w_ik (R_k^t p_i + T_k^t)`, minimising
//!     `Σ_i ‖w_ij (R p_i + T) − q_i‖²` is a weighted Procrustes problem in closed form:
//!     `S = Σ w²`, `p̄ = Σ w² p / S`, `q̄ = Σ w q / S`, `R` the rotation nearest to
//!     `A = Σ w q pᵀ − S q̄ p̄ᵀ` (Müller et al. 2016's iteration, warm from the last
//!     `R`), `T = q̄ − R p̄`.
//!
//! Every sum runs in f64; frames are independent in the transform step and vertices in
//! the weight step, so both run on all cores with the `parallel` feature, with the same
//! result.

use super::DeformError;
use crate::skin::SkinWeights;
use glam::{DMat3, DQuat, DVec3, Mat4, Vec3};

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Bones to find.
    pub bones: usize,
    /// Most bones a vertex follows (1 to 8; 4 by default, as glTF's first set).
    pub influences: usize,
    /// Rounds of weights then transforms after the initial clustering.
    pub iterations: usize,
    /// Stop earlier when a round lowers the error by less than this fraction.
    pub tolerance: f64,
}

impl FitOptions {
    pub fn new(bones: usize) -> FitOptions {
        FitOptions {
            bones,
            influences: 4,
            iterations: 30,
            tolerance: 1e-4,
        }
    }
}

/// A rigid transform `x -> R x + T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    pub rotation: DQuat,
    pub translation: DVec3,
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    fn apply(&self, m: &DMat3, p: DVec3) -> DVec3 {
        *m * p + self.translation
    }

    pub fn matrix(&self) -> Mat4 {
        Mat4::from_rotation_translation(
            self.rotation.as_quat().normalize(),
            self.translation.as_vec3(),
        )
    }
}

/// The fitted rig: bones that move the rest points to every frame.
#[derive(Debug, Clone)]
pub struct FittedRig {
    /// The rest points the bones move.
    pub rest: Vec<Vec3>,
    /// Bones per vertex, as a skin's weights (bone numbers as joints).
    pub weights: SkinWeights,
    /// `frames × bones`, frame-major: bone `j` at frame `t` moves a rest point `p` to
    /// `transforms[t * bones + j] p`.
    pub transforms: Vec<Rigid>,
    pub bones: usize,
    /// Each bone's centre at rest: the weighted mean of the rest points it moves
    /// (where a joint is drawn).
    pub centres: Vec<Vec3>,
    /// Root mean square distance between the sequence and the rig, over every vertex
    /// of every frame, after each round (the initial clustering first).
    pub rms_history: Vec<f64>,
}

impl FittedRig {
    pub fn frames(&self) -> usize {
        self.transforms.len() / self.bones.max(1)
    }

    /// The root mean square error of the fit.
    pub fn rms(&self) -> f64 {
        self.rms_history.last().copied().unwrap_or(0.0)
    }

    /// Frame `t` as the rig gives it.
    pub fn frame(&self, t: usize) -> Vec<Vec3> {
        let mats = self.rotations(t);
        (0..self.rest.len())
            .map(|i| blend(&self.weights, i, self.rest[i].as_dvec3(), &mats).as_vec3())
            .collect()
    }

    /// The skinning matrices of frame `t` (bind pose = the rest points).
    pub fn palette(&self, t: usize) -> Vec<Mat4> {
        self.transforms[t * self.bones..(t + 1) * self.bones]
            .iter()
            .map(Rigid::matrix)
            .collect()
    }

    /// The rig as a skeleton of root joints named `bone_0`, ... at the bones'
    /// centres, a clip of its frames `1 / fps` apart, and the inverse bind matrices
    /// that make each frame's skinning matrices the fitted transforms (what a glTF
    /// file stores).
    pub fn skeleton_clip(
        &self,
        fps: f64,
    ) -> Result<(crate::Skeleton, crate::Clip, Vec<Mat4>), DeformError> {
        let joints = self
            .centres
            .iter()
            .enumerate()
            .map(|(j, &c)| crate::skeleton::JointDef::new(format!("bone_{j}"), None, c))
            .collect();
        let skeleton = crate::Skeleton::new(joints).map_err(|e| DeformError::Fit(e.to_string()))?;
        // Joint j's world transform at frame t is [R | R c + T], so that with the
        // inverse bind [I | −c] the skinning matrix is [R | T].
        let (rotations, translations) = self
            .transforms
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let c = self.centres[k % self.bones].as_dvec3();
                (
                    r.rotation.as_quat().normalize(),
                    (DMat3::from_quat(r.rotation) * c + r.translation).as_vec3(),
                )
            })
            .unzip();
        let clip = crate::Clip::new(skeleton.clone(), 1.0 / fps, rotations, translations)
            .map_err(|e| DeformError::Fit(e.to_string()))?;
        let inverse_bind = self
            .centres
            .iter()
            .map(|&c| Mat4::from_translation(-c))
            .collect();
        Ok((skeleton, clip, inverse_bind))
    }

    fn rotations(&self, t: usize) -> Vec<(DMat3, DVec3)> {
        self.transforms[t * self.bones..(t + 1) * self.bones]
            .iter()
            .map(|r| (DMat3::from_quat(r.rotation), r.translation))
            .collect()
    }
}

/// `Σ_j w_ij (R_j p + T_j)` for vertex `i`.
fn blend(w: &SkinWeights, i: usize, p: DVec3, mats: &[(DMat3, DVec3)]) -> DVec3 {
    w.vertex(i)
        .filter(|&(_, x)| x > 0.0)
        .map(|(j, x)| (mats[j].0 * p + mats[j].1) * x as f64)
        .sum()
}

/// Fits `options.bones` rigid bones to the sequence `frames` (`F × N` points,
/// frame-major) from the rest points `rest` (`N`).
pub fn fit_rig(
    rest: &[Vec3],
    frames: &[Vec3],
    options: &FitOptions,
) -> Result<FittedRig, DeformError> {
    let n = rest.len();
    let b = options.bones;
    if n == 0 {
        return Err(DeformError::NoPoints);
    }
    if frames.is_empty() || !frames.len().is_multiple_of(n) {
        return Err(DeformError::Length {
            what: "sequence points (a whole number of frames of the rest's points)",
            expected: n * (frames.len() / n).max(1),
            found: frames.len(),
        });
    }
    if b == 0 || b > n || b > u16::MAX as usize {
        return Err(DeformError::Fit(format!(
            "{b} bones for {n} points: expected 1 to {}",
            n.min(u16::MAX as usize)
        )));
    }
    if !(1..=crate::skin::MAX_INFLUENCES).contains(&options.influences) {
        return Err(DeformError::Fit(format!(
            "{} influences a vertex: expected 1 to {}",
            options.influences,
            crate::skin::MAX_INFLUENCES
        )));
    }
    if let Some(i) = rest.iter().chain(frames).position(|p| !p.is_finite()) {
        return Err(DeformError::Fit(format!(
            "point {} of {} is not finite",
            i % n,
            if i < n {
                "the rest".to_string()
            } else {
                format!("frame {}", i / n - 1)
            }
        )));
    }
    let seq = Sequence {
        rest: rest.iter().map(|p| p.as_dvec3()).collect(),
        frames,
        n,
        f: frames.len() / n,
    };
    // Clustering compares trajectories at a few frames: it runs on those alone, then
    // each cluster's transforms are fitted at every frame.
    let sub = seq.cluster_frames();
    let few: Vec<Vec3> = sub
        .iter()
        .flat_map(|&t| frames[t * n..(t + 1) * n].iter().copied())
        .collect();
    let (labels, _) = Sequence {
        rest: seq.rest.clone(),
        frames: &few,
        n,
        f: sub.len(),
    }
    .cluster(b);
    let mut transforms = vec![Rigid::IDENTITY; seq.f * b];
    for j in 0..b {
        seq.fit_bone(&labels, j, &mut transforms, b, true);
    }
    let mut weights = SkinWeights::from_influences(
        options.influences,
        b,
        labels.iter().map(|&l| vec![(l as u32, 1.0)]),
    )?;
    let mut rms_history = vec![seq.rms(&weights, &transforms, b)];
    for _ in 0..options.iterations {
        let w = seq.solve_weights(&transforms, b, &weights, options.influences)?;
        let mut t = transforms.clone();
        // Two sweeps over the bones a round: where bones share many vertices one
        // sweep leaves the transforms far from their best for the weights, and a
        // sweep costs a fraction of the weights' step.
        for _ in 0..2 {
            seq.solve_transforms(&w, &mut t, b);
        }
        let e = seq.rms(&w, &t, b);
        let last = *rms_history.last().unwrap();
        if e > last {
            // Rounding (the weights stored in f32) or the rotation iteration stopping
            // short: the round is undone, and the fit has converged.
            break;
        }
        (weights, transforms) = (w, t);
        rms_history.push(e);
        if last - e <= options.tolerance * last {
            break;
        }
    }
    let mut centres = vec![(DVec3::ZERO, 0.0f64); b];
    for i in 0..n {
        for (j, w) in weights.vertex(i).filter(|&(_, w)| w > 0.0) {
            centres[j].0 += seq.rest[i] * w as f64;
            centres[j].1 += w as f64;
        }
    }
    Ok(FittedRig {
        rest: rest.to_vec(),
        weights,
        transforms,
        bones: b,
        centres: centres
            .iter()
            .map(|&(s, w)| {
                if w > 0.0 {
                    (s / w).as_vec3()
                } else {
                    Vec3::ZERO
                }
            })
            .collect(),
        rms_history,
    })
}

/// Frames used to compare trajectories when clustering (every frame of a short
/// sequence; evenly spread ones of a long one).
const CLUSTER_FRAMES: usize = 24;

struct Sequence<'a> {
    rest: Vec<DVec3>,
    frames: &'a [Vec3],
    n: usize,
    f: usize,
}

/// Sums for one weighted Procrustes problem (see the module's doc).
#[derive(Clone, Copy)]
struct Procrustes {
    s: f64,
    wwp: DVec3,
    wq: DVec3,
    wqp: DMat3,
}

impl Default for Procrustes {
    // Not derived: glam's default matrix is the identity, not zero.
    fn default() -> Procrustes {
        Procrustes {
            s: 0.0,
            wwp: DVec3::ZERO,
            wq: DVec3::ZERO,
            wqp: DMat3::ZERO,
        }
    }
}

impl Procrustes {
    fn add(&mut self, w: f64, p: DVec3, q: DVec3) {
        self.s += w * w;
        self.wwp += p * (w * w);
        self.wq += q * w;
        // Σ w q pᵀ: columns q p_x, q p_y, q p_z.
        let wq = q * w;
        self.wqp.x_axis += wq * p.x;
        self.wqp.y_axis += wq * p.y;
        self.wqp.z_axis += wq * p.z;
    }

    /// The best rigid transform, `last` the starting rotation (kept when no point
    /// counts).
    fn solve(&self, last: Rigid, cold: bool) -> Rigid {
        if self.s <= 1e-300 {
            return last;
        }
        let pbar = self.wwp / self.s;
        let qbar = self.wq / self.s;
        let sq = qbar * self.s;
        let mut a = DMat3::from_cols(
            self.wqp.x_axis - sq * pbar.x,
            self.wqp.y_axis - sq * pbar.y,
            self.wqp.z_axis - sq * pbar.z,
        );
        // A pull toward the last rotation (the identity from cold), a thousandth of
        // the points' own weight: where the points leave the rotation undecided (on
        // a plane or a line, a flat strip's bone) it stays where it was instead of
        // flipping; elsewhere it moves the answer by about that fraction.
        let spread = a.x_axis.length() + a.y_axis.length() + a.z_axis.length();
        let toward = if cold { DQuat::IDENTITY } else { last.rotation };
        a += DMat3::from_quat(toward) * (1e-3 * spread / 3.0);
        let rotation = if cold {
            // From identity and the three half turns: the iteration can stall on a
            // start half a turn from the answer.
            [
                DQuat::IDENTITY,
                DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
                DQuat::from_xyzw(0.0, 1.0, 0.0, 0.0),
                DQuat::from_xyzw(0.0, 0.0, 1.0, 0.0),
            ]
            .into_iter()
            .map(|q| nearest_rotation(&a, q, 60))
            .max_by(|x, y| alignment(&a, *x).total_cmp(&alignment(&a, *y)))
            .unwrap()
        } else {
            nearest_rotation(&a, last.rotation, 20)
        };
        Rigid {
            rotation,
            translation: qbar - DMat3::from_quat(rotation) * pbar,
        }
    }
}

/// `tr(Rᵀ A)`: what the nearest rotation maximises.
fn alignment(a: &DMat3, q: DQuat) -> f64 {
    let r = DMat3::from_quat(q);
    r.x_axis.dot(a.x_axis) + r.y_axis.dot(a.y_axis) + r.z_axis.dot(a.z_axis)
}

/// The rotation `R` maximising `tr(Rᵀ A)` (the rotational part of `A`'s polar
/// decomposition), by Müller, Bender, Chentanez and Macklin 2016: turn `R` about
/// `ω = Σ_c r_c × a_c / |Σ_c r_c · a_c|` until `ω` vanishes.
fn nearest_rotation(a: &DMat3, start: DQuat, iterations: usize) -> DQuat {
    let mut q = start.normalize();
    for _ in 0..iterations {
        let r = DMat3::from_quat(q);
        let omega = (r.x_axis.cross(a.x_axis)
            + r.y_axis.cross(a.y_axis)
            + r.z_axis.cross(a.z_axis))
            / ((r.x_axis.dot(a.x_axis) + r.y_axis.dot(a.y_axis) + r.z_axis.dot(a.z_axis)).abs()
                + 1e-300);
        let w = omega.length();
        if w.is_nan() || w <= 1e-13 {
            break;
        }
        q = (DQuat::from_axis_angle(omega / w, w) * q).normalize();
    }
    q
}

impl Sequence<'_> {
    fn at(&self, t: usize, i: usize) -> DVec3 {
        self.frames[t * self.n + i].as_dvec3()
    }

    fn cluster_frames(&self) -> Vec<usize> {
        if self.f <= CLUSTER_FRAMES {
            (0..self.f).collect()
        } else {
            (0..CLUSTER_FRAMES)
                .map(|k| k * (self.f - 1) / (CLUSTER_FRAMES - 1))
                .collect()
        }
    }

    /// Each frame's rigid transform of the vertices labelled `bone` (Kabsch), warm
    /// from `transforms` unless `cold`.
    fn fit_bone(
        &self,
        labels: &[usize],
        bone: usize,
        transforms: &mut [Rigid],
        b: usize,
        cold: bool,
    ) {
        let members: Vec<usize> = (0..self.n).filter(|&i| labels[i] == bone).collect();
        let fitted = crate::parallel::map_range(0..self.f, self.f * members.len() > 50_000, |t| {
            let mut pr = Procrustes::default();
            for &i in &members {
                pr.add(1.0, self.rest[i], self.at(t, i));
            }
            pr.solve(transforms[t * b + bone], cold)
        });
        for (t, r) in fitted.into_iter().enumerate() {
            transforms[t * b + bone] = r;
        }
    }

    /// `Σ_t ‖R_j^t p_i + T_j^t − v_i^t‖²` over `frames`.
    fn rigid_error(
        &self,
        mats: &[Vec<(DMat3, DVec3)>],
        frames: &[usize],
        j: usize,
        i: usize,
    ) -> f64 {
        frames
            .iter()
            .zip(mats)
            .map(|(&t, m)| (m[j].0 * self.rest[i] + m[j].1 - self.at(t, i)).length_squared())
            .sum()
    }

    fn matrices(
        &self,
        transforms: &[Rigid],
        b: usize,
        frames: &[usize],
    ) -> Vec<Vec<(DMat3, DVec3)>> {
        frames
            .iter()
            .map(|&t| {
                transforms[t * b..(t + 1) * b]
                    .iter()
                    .map(|r| (DMat3::from_quat(r.rotation), r.translation))
                    .collect()
            })
            .collect()
    }

    /// Rigid clustering into `b` bones: labels and every frame's transforms.
    fn cluster(&self, b: usize) -> (Vec<usize>, Vec<Rigid>) {
        let sub = self.cluster_frames();
        let mut labels = vec![0usize; self.n];
        let mut transforms = vec![Rigid::IDENTITY; self.f * b];
        self.fit_bone(&labels, 0, &mut transforms, b, true);
        for count in 1..b {
            self.split_worst(&mut labels, &mut transforms, b, count, &sub);
        }
        let mut total = self.reassign(&mut labels, &mut transforms, b, &sub, 8);
        // Split and merge: the bone that costs least to lose (its vertices to their
        // second best bones) takes half of the bone that carries its vertices worst,
        // kept when the whole carries better. Splitting in order leaves one bone over
        // two parts that move apart (both ends of a bar whose middle split first).
        for _ in 0..b.min(12) {
            if b < 2 {
                break;
            }
            let mats = self.matrices(&transforms, b, &sub);
            let errors = self.errors(&mats, &sub, b);
            let mut own = vec![0.0f64; b];
            let mut loss = vec![0.0f64; b];
            for i in 0..self.n {
                let row = &errors[i * b..(i + 1) * b];
                let l = labels[i];
                own[l] += row[l];
                let second = (0..b)
                    .filter(|&j| j != l)
                    .map(|j| row[j])
                    .fold(f64::INFINITY, f64::min);
                loss[l] += second - row[l];
            }
            let worst = (0..b).max_by(|&x, &y| own[x].total_cmp(&own[y])).unwrap();
            let cheap = (0..b)
                .filter(|&j| j != worst)
                .min_by(|&x, &y| loss[x].total_cmp(&loss[y]))
                .unwrap();
            if loss[cheap] >= own[worst] {
                // Losing it costs more than all the worst bone's error.
                break;
            }
            let (saved_labels, saved_transforms) = (labels.clone(), transforms.clone());
            for i in 0..self.n {
                if labels[i] == cheap {
                    let row = &errors[i * b..(i + 1) * b];
                    labels[i] = (0..b)
                        .filter(|&j| j != cheap)
                        .min_by(|&x, &y| row[x].total_cmp(&row[y]))
                        .unwrap();
                }
            }
            for j in 0..b {
                if j != cheap {
                    self.fit_bone(&labels, j, &mut transforms, b, false);
                }
            }
            self.split(&mut labels, &mut transforms, b, worst, cheap, &sub);
            let t = self.reassign(&mut labels, &mut transforms, b, &sub, 3);
            if t < total * (1.0 - 1e-6) {
                total = t;
            } else {
                (labels, transforms) = (saved_labels, saved_transforms);
                break;
            }
        }
        (labels, transforms)
    }

    /// `N × B` rigid errors over `frames` (vertex-major).
    fn errors(&self, mats: &[Vec<(DMat3, DVec3)>], frames: &[usize], b: usize) -> Vec<f64> {
        crate::parallel::map_range(0..self.n, self.n * b > 20_000, |i| {
            (0..b)
                .map(|j| self.rigid_error(mats, frames, j, i))
                .collect::<Vec<f64>>()
        })
        .concat()
    }

    /// Rounds of rigid clustering: every vertex to the bone that carries it best, the
    /// bones refitted; a bone left empty takes half of the worst one. Returns the sum
    /// of the vertices' errors.
    fn reassign(
        &self,
        labels: &mut Vec<usize>,
        transforms: &mut [Rigid],
        b: usize,
        sub: &[usize],
        rounds: usize,
    ) -> f64 {
        for _ in 0..rounds {
            let mats = self.matrices(transforms, b, sub);
            let errors = self.errors(&mats, sub, b);
            let best: Vec<usize> = (0..self.n)
                .map(|i| {
                    let row = &errors[i * b..(i + 1) * b];
                    (0..b).min_by(|&x, &y| row[x].total_cmp(&row[y])).unwrap()
                })
                .collect();
            let changed = best
                .iter()
                .zip(labels.iter())
                .filter(|(x, y)| x != y)
                .count();
            *labels = best;
            for j in 0..b {
                self.fit_bone(labels, j, transforms, b, false);
            }
            for j in 0..b {
                if !labels.contains(&j) {
                    self.split_worst(labels, transforms, b, j, sub);
                }
            }
            if changed == 0 {
                break;
            }
        }
        let mats = self.matrices(transforms, b, sub);
        (0..self.n)
            .map(|i| self.rigid_error(&mats, sub, labels[i], i))
            .sum()
    }

    /// Splits the bone that carries its vertices worst (by the sum of their errors),
    /// part of it becoming bone `new` (see [`Self::split`]).
    fn split_worst(
        &self,
        labels: &mut [usize],
        transforms: &mut [Rigid],
        b: usize,
        new: usize,
        sub: &[usize],
    ) {
        let mats = self.matrices(transforms, b, sub);
        let mut total = vec![0.0f64; b];
        let mut size = vec![0usize; b];
        for i in 0..self.n {
            total[labels[i]] += self.rigid_error(&mats, sub, labels[i], i);
            size[labels[i]] += 1;
        }
        if let Some(worst) = (0..b)
            .filter(|&j| j != new && size[j] >= 2)
            .max_by(|&x, &y| total[x].total_cmp(&total[y]))
        {
            self.split(labels, transforms, b, worst, new, sub);
        }
    }

    /// Splits bone `worst` in two, part of it becoming bone `new`; both refitted.
    fn split(
        &self,
        labels: &mut [usize],
        transforms: &mut [Rigid],
        b: usize,
        worst: usize,
        new: usize,
        sub: &[usize],
    ) {
        let mats = self.matrices(transforms, b, sub);
        let errors: Vec<f64> = (0..self.n)
            .map(|i| {
                if labels[i] == worst {
                    self.rigid_error(&mats, sub, worst, i)
                } else {
                    0.0
                }
            })
            .collect();
        let members: Vec<usize> = (0..self.n).filter(|&i| labels[i] == worst).collect();
        if members.len() < 2 {
            return;
        }
        // Two ways to start, the one that ends carrying the members better kept:
        // - the member carried worst and its nearest quarter at rest (a limb's end
        //   that the bone's motion misses);
        // - 2-means over the members' trajectories (two parts that move apart,
        //   wherever they lie).
        let seed = self.rest[*members
            .iter()
            .max_by(|&&x, &&y| errors[x].total_cmp(&errors[y]))
            .unwrap()];
        let mut near: Vec<usize> = (0..members.len()).collect();
        near.sort_by(|&x, &y| {
            (self.rest[members[x]] - seed)
                .length_squared()
                .total_cmp(&(self.rest[members[y]] - seed).length_squared())
        });
        let mut grown = vec![false; members.len()];
        for &k in &near[..(members.len() / 4).clamp(1, members.len() - 1)] {
            grown[k] = true;
        }
        let starts = [grown, self.two_means(&members, sub)];
        let few: Vec<usize> = sub.iter().copied().step_by(2).collect();
        let mut best: Option<(f64, Vec<usize>, Vec<Rigid>)> = None;
        for side in starts {
            let mut l = labels.to_vec();
            let mut t = transforms.to_vec();
            for (&i, &s) in members.iter().zip(&side) {
                l[i] = if s { new } else { worst };
            }
            let e = self.refine_pair(&mut l, &mut t, b, worst, new, &members, &few);
            if best.as_ref().is_none_or(|b| e < b.0) {
                best = Some((e, l, t));
            }
        }
        let (_, l, t) = best.unwrap();
        labels.copy_from_slice(&l);
        transforms.copy_from_slice(&t);
    }

    /// Members of one bone in two halves by 2-means over their trajectories (their
    /// points at the frames `sub`): `true` for the second half.
    fn two_means(&self, members: &[usize], sub: &[usize]) -> Vec<bool> {
        let tracks: Vec<Vec<f64>> = members
            .iter()
            .map(|&i| sub.iter().flat_map(|&t| self.at(t, i).to_array()).collect())
            .collect();
        let dist =
            |a: &[f64], c: &[f64]| -> f64 { a.iter().zip(c).map(|(x, y)| (x - y) * (x - y)).sum() };
        let mean: Vec<f64> = (0..tracks[0].len())
            .map(|d| tracks.iter().map(|t| t[d]).sum::<f64>() / tracks.len() as f64)
            .collect();
        // Seeds: the member farthest from the mean, and the one farthest from it.
        let far = |from: &[f64]| {
            (0..tracks.len())
                .max_by(|&x, &y| dist(&tracks[x], from).total_cmp(&dist(&tracks[y], from)))
                .unwrap()
        };
        let a = far(&mean);
        let c = far(&tracks[a]);
        let mut centres = [tracks[a].clone(), tracks[c].clone()];
        let mut side = vec![false; members.len()];
        for _ in 0..12 {
            for (s, tr) in side.iter_mut().zip(&tracks) {
                *s = dist(tr, &centres[1]) < dist(tr, &centres[0]);
            }
            if side.iter().all(|&s| s) || side.iter().all(|&s| !s) {
                // Every trajectory the same: halve by order.
                for (k, s) in side.iter_mut().enumerate() {
                    *s = k % 2 == 1;
                }
                break;
            }
            for (half, centre) in centres.iter_mut().enumerate() {
                let picked: Vec<&Vec<f64>> = tracks
                    .iter()
                    .zip(&side)
                    .filter(|(_, &s)| s == (half == 1))
                    .map(|(t, _)| t)
                    .collect();
                for (d, v) in centre.iter_mut().enumerate() {
                    *v = picked.iter().map(|t| t[d]).sum::<f64>() / picked.len() as f64;
                }
            }
        }
        side
    }

    /// Bones `old` and `new` fitted to their vertices among `members`, then each
    /// member to the one of the two that carries it better, a few times. Returns the
    /// members' error.
    #[allow(clippy::too_many_arguments)]
    fn refine_pair(
        &self,
        labels: &mut [usize],
        transforms: &mut [Rigid],
        b: usize,
        old: usize,
        new: usize,
        members: &[usize],
        few: &[usize],
    ) -> f64 {
        self.fit_bone(labels, new, transforms, b, true);
        self.fit_bone(labels, old, transforms, b, false);
        for _ in 0..4 {
            let mats = self.matrices(transforms, b, few);
            let sides: Vec<bool> = members
                .iter()
                .map(|&i| {
                    self.rigid_error(&mats, few, new, i) < self.rigid_error(&mats, few, old, i)
                })
                .collect();
            let count = sides.iter().filter(|&&s| s).count();
            if count == 0 || count == sides.len() {
                break;
            }
            let mut moved = false;
            for (&i, &s) in members.iter().zip(&sides) {
                let l = if s { new } else { old };
                moved |= labels[i] != l;
                labels[i] = l;
            }
            if !moved {
                break;
            }
            self.fit_bone(labels, new, transforms, b, false);
            self.fit_bone(labels, old, transforms, b, false);
        }
        let mats = self.matrices(transforms, b, few);
        members
            .iter()
            .map(|&i| self.rigid_error(&mats, few, labels[i], i))
            .sum()
    }

    /// The weights that best carry every vertex by the bones' current transforms.
    fn solve_weights(
        &self,
        transforms: &[Rigid],
        b: usize,
        last: &SkinWeights,
        k: usize,
    ) -> Result<SkinWeights, DeformError> {
        let sub = self.cluster_frames();
        let few = self.matrices(transforms, b, &sub);
        let all: Vec<usize> = (0..self.f).collect();
        let mats = self.matrices(transforms, b, &all);
        let candidates = (2 * k).max(k + 2).min(b);
        let influences = crate::parallel::map_range(0..self.n, self.n * b > 5_000, |i| {
            // Candidates: the bones that carry the vertex best alone, and the ones it
            // follows now.
            let mut by_error: Vec<(usize, f64)> = (0..b)
                .map(|j| (j, self.rigid_error(&few, &sub, j, i)))
                .collect();
            by_error.sort_by(|x, y| x.1.total_cmp(&y.1));
            let mut set: Vec<usize> = by_error[..candidates].iter().map(|x| x.0).collect();
            for (j, w) in last.vertex(i) {
                if w > 0.0 && !set.contains(&j) {
                    set.push(j);
                }
            }
            let h = self.residual_gram(&mats, i, &set);
            let c = set.len();
            let mut w = simplex_least_squares(&h, c);
            let kept: Vec<usize> = (0..c).filter(|&x| w[x] > 0.0).collect();
            if kept.len() > k {
                // The k largest, solved again among themselves.
                let mut top = kept;
                top.sort_by(|&x, &y| w[y].total_cmp(&w[x]));
                top.truncate(k);
                let sub: Vec<f64> = top
                    .iter()
                    .flat_map(|&x| top.iter().map(move |&y| (x, y)))
                    .map(|(x, y)| h[x * c + y])
                    .collect();
                let ws = simplex_least_squares(&sub, top.len());
                w = vec![0.0; c];
                for (&x, &v) in top.iter().zip(&ws) {
                    w[x] = v;
                }
            }
            // The vertex's present weights where they still do better (pruning to k
            // can lose): no round makes a vertex worse.
            let mut old = vec![0.0f64; c];
            for (j, x) in last.vertex(i) {
                if let Some(pos) = set.iter().position(|&s| s == j) {
                    old[pos] += x as f64;
                }
            }
            if quadratic(&h, &old, c) < quadratic(&h, &w, c) {
                w = old;
            }
            let out: Vec<(u32, f32)> = (0..c)
                .filter(|&x| w[x] > 0.0)
                .map(|x| (set[x] as u32, w[x] as f32))
                .collect();
            if out.is_empty() {
                return vec![(by_error[0].0 as u32, 1.0)];
            }
            out
        });
        Ok(SkinWeights::from_influences(k, b, influences)?)
    }

    /// `H = Dᵀ D` of vertex `i` over the bones `set` (row-major), `D`'s columns the
    /// residuals `d_j` (see the module's doc): its weights minimise `wᵀ H w`.
    fn residual_gram(&self, mats: &[Vec<(DMat3, DVec3)>], i: usize, set: &[usize]) -> Vec<f64> {
        let c = set.len();
        let mut h = vec![0.0f64; c * c];
        let mut d = vec![DVec3::ZERO; c];
        let p = self.rest[i];
        for (t, m) in mats.iter().enumerate() {
            let v = self.at(t, i);
            for (dj, &j) in d.iter_mut().zip(set) {
                *dj = m[j].0 * p + m[j].1 - v;
            }
            for x in 0..c {
                for y in x..c {
                    h[x * c + y] += d[x].dot(d[y]);
                }
            }
        }
        for x in 0..c {
            for y in 0..x {
                h[x * c + y] = h[y * c + x];
            }
        }
        h
    }

    /// Every bone's transforms for the weights, a frame at a time.
    fn solve_transforms(&self, weights: &SkinWeights, transforms: &mut [Rigid], b: usize) {
        let mut members: Vec<Vec<(usize, f64)>> = vec![Vec::new(); b];
        for i in 0..self.n {
            for (j, w) in weights.vertex(i).filter(|&(_, w)| w > 0.0) {
                members[j].push((i, w as f64));
            }
        }
        let solved = crate::parallel::map_range(0..self.f, self.f * self.n > 20_000, |t| {
            let mut frame = transforms[t * b..(t + 1) * b].to_vec();
            let mut mats: Vec<DMat3> = frame.iter().map(|r| DMat3::from_quat(r.rotation)).collect();
            // The rig's current reconstruction of this frame.
            let mut recon = vec![DVec3::ZERO; self.n];
            for (j, list) in members.iter().enumerate() {
                for &(i, w) in list {
                    recon[i] += frame[j].apply(&mats[j], self.rest[i]) * w;
                }
            }
            for (j, list) in members.iter().enumerate() {
                if list.is_empty() {
                    continue;
                }
                let mut pr = Procrustes::default();
                for &(i, w) in list {
                    let own = frame[j].apply(&mats[j], self.rest[i]) * w;
                    pr.add(w, self.rest[i], self.at(t, i) - (recon[i] - own));
                }
                let new = pr.solve(frame[j], false);
                let m = DMat3::from_quat(new.rotation);
                for &(i, w) in list {
                    recon[i] +=
                        (new.apply(&m, self.rest[i]) - frame[j].apply(&mats[j], self.rest[i])) * w;
                }
                frame[j] = new;
                mats[j] = m;
            }
            frame
        });
        for (t, frame) in solved.into_iter().enumerate() {
            transforms[t * b..(t + 1) * b].copy_from_slice(&frame);
        }
    }

    /// Root mean square distance between the sequence and the rig.
    fn rms(&self, weights: &SkinWeights, transforms: &[Rigid], b: usize) -> f64 {
        let sums = crate::parallel::map_range(0..self.f, self.f * self.n > 20_000, |t| {
            let mats: Vec<(DMat3, DVec3)> = transforms[t * b..(t + 1) * b]
                .iter()
                .map(|r| (DMat3::from_quat(r.rotation), r.translation))
                .collect();
            (0..self.n)
                .map(|i| (blend(weights, i, self.rest[i], &mats) - self.at(t, i)).length_squared())
                .sum::<f64>()
        });
        (sums.iter().sum::<f64>() / (self.f * self.n) as f64).sqrt()
    }
}

/// `wᵀ H w`.
fn quadratic(h: &[f64], w: &[f64], c: usize) -> f64 {
    (0..c)
        .map(|x| w[x] * (0..c).map(|y| h[x * c + y] * w[y]).sum::<f64>())
        .sum()
}

/// `min wᵀ H w` over `w >= 0`, `Σ w = 1` (`H` symmetric `c × c`, row-major):
/// Lawson and Hanson's active-set non-negative least squares on the normal equations
/// of `H + λ 1 1ᵀ` against `λ 1`, the penalty `λ` heavy enough to hold the sum, the
/// result scaled to sum 1.
fn simplex_least_squares(h: &[f64], c: usize) -> Vec<f64> {
    let trace: f64 = (0..c).map(|x| h[x * c + x]).sum();
    let scale = (trace / c as f64).max(1e-300);
    let lambda = 1e4 * scale;
    // A ridge a million times below the scale keeps coincident bones solvable.
    let q = |x: usize, y: usize| h[x * c + y] + lambda + if x == y { 1e-9 * scale } else { 0.0 };
    let mut w = vec![0.0f64; c];
    let mut passive = vec![false; c];
    let tol = 1e-12 * lambda;
    for _ in 0..3 * c + 3 {
        // Gradient of ½ wᵀQw − λ1ᵀw, negated.
        let g: Vec<f64> = (0..c)
            .map(|x| lambda - (0..c).map(|y| q(x, y) * w[y]).sum::<f64>())
            .collect();
        let Some(enter) = (0..c)
            .filter(|&x| !passive[x] && g[x] > tol)
            .max_by(|&x, &y| g[x].total_cmp(&g[y]))
        else {
            break;
        };
        passive[enter] = true;
        loop {
            let idx: Vec<usize> = (0..c).filter(|&x| passive[x]).collect();
            let s = solve_small(&idx, &q, lambda);
            if s.iter().all(|&v| v > 0.0) {
                w = vec![0.0; c];
                for (&x, &v) in idx.iter().zip(&s) {
                    w[x] = v;
                }
                break;
            }
            // Step toward s until a weight reaches zero; drop it.
            let mut alpha = 1.0f64;
            for (&x, &v) in idx.iter().zip(&s) {
                if v <= 0.0 {
                    alpha = alpha.min(w[x] / (w[x] - v));
                }
            }
            for (&x, &v) in idx.iter().zip(&s) {
                w[x] += alpha * (v - w[x]);
                if w[x] <= 1e-15 {
                    w[x] = 0.0;
                    passive[x] = false;
                }
            }
            if !passive.iter().any(|&p| p) {
                break;
            }
        }
    }
    let sum: f64 = w.iter().sum();
    if sum > 0.0 {
        for x in &mut w {
            *x /= sum;
        }
    }
    w
}

/// Solves `Q_II s = λ 1` by Gaussian elimination with partial pivoting (`I` has at
/// most a dozen entries).
fn solve_small(idx: &[usize], q: &impl Fn(usize, usize) -> f64, lambda: f64) -> Vec<f64> {
    let m = idx.len();
    let mut a: Vec<f64> = Vec::with_capacity(m * (m + 1));
    for &x in idx {
        for &y in idx {
            a.push(q(x, y));
        }
        a.push(lambda);
    }
    let w = m + 1;
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&x, &y| a[x * w + col].abs().total_cmp(&a[y * w + col].abs()))
            .unwrap();
        if piv != col {
            for k in 0..w {
                a.swap(col * w + k, piv * w + k);
            }
        }
        let d = a[col * w + col];
        if d.abs() < 1e-300 {
            continue;
        }
        for row in col + 1..m {
            let f = a[row * w + col] / d;
            for k in col..w {
                a[row * w + k] -= f * a[col * w + k];
            }
        }
    }
    let mut s = vec![0.0f64; m];
    for row in (0..m).rev() {
        let mut v = a[row * w + m];
        for k in row + 1..m {
            v -= a[row * w + k] * s[k];
        }
        let d = a[row * w + row];
        s[row] = if d.abs() < 1e-300 { 0.0 } else { v / d };
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic sequence: `b` bones moving `n` random rest points, each point on
    /// up to three bones; returns rest, frames, true weights and transforms.
    fn synthetic(
        n: usize,
        f: usize,
        b: usize,
        seed: u64,
    ) -> (Vec<Vec3>, Vec<Vec3>, SkinWeights, Vec<Rigid>) {
        let mut rng = crate::skin::testing::Rng::new(seed);
        let rest: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rng.next(), rng.next(), rng.next()) * 2.0 - 1.0)
            .collect();
        let weights = SkinWeights::from_influences(
            4,
            b,
            (0..n).map(|_| {
                (0..3)
                    .map(|_| {
                        (
                            ((rng.next() * b as f32) as u32).min(b as u32 - 1),
                            rng.next() + 0.05,
                        )
                    })
                    .collect()
            }),
        )
        .unwrap();
        let transforms: Vec<Rigid> = (0..f * b)
            .map(|_| Rigid {
                rotation: DQuat::from_scaled_axis(
                    DVec3::new(rng.next() as f64, rng.next() as f64, rng.next() as f64) * 1.2 - 0.6,
                ),
                translation: DVec3::new(rng.next() as f64, rng.next() as f64, rng.next() as f64)
                    - 0.5,
            })
            .collect();
        let fit = FittedRig {
            rest: rest.clone(),
            weights: weights.clone(),
            transforms: transforms.clone(),
            bones: b,
            centres: vec![],
            rms_history: vec![],
        };
        let frames = (0..f).flat_map(|t| fit.frame(t)).collect();
        (rest, frames, weights, transforms)
    }

    #[test]
    fn each_step_gives_the_truth_back_from_the_other_half_of_the_truth() {
        let (rest, frames, weights, transforms) = synthetic(300, 12, 6, 7);
        let seq = Sequence {
            rest: rest.iter().map(|p| p.as_dvec3()).collect(),
            frames: &frames,
            n: rest.len(),
            f: 12,
        };
        assert!(seq.rms(&weights, &transforms, 6) < 1e-6);
        let solved = seq.solve_weights(&transforms, 6, &weights, 4).unwrap();
        assert!(
            seq.rms(&solved, &transforms, 6) < 1e-5,
            "{}",
            seq.rms(&solved, &transforms, 6)
        );
        for i in 0..rest.len() {
            let mut a = vec![0.0f32; 6];
            let mut c = vec![0.0f32; 6];
            weights.vertex(i).for_each(|(j, w)| a[j] += w);
            solved.vertex(i).for_each(|(j, w)| c[j] += w);
            for j in 0..6 {
                assert!((a[j] - c[j]).abs() < 1e-3, "vertex {i}: {a:?} vs {c:?}");
            }
        }
        // Transforms from the truth's weights, starting from identities.
        let mut t = vec![Rigid::IDENTITY; transforms.len()];
        for _ in 0..300 {
            seq.solve_transforms(&weights, &mut t, 6);
        }
        assert!(
            seq.rms(&weights, &t, 6) < 1e-4,
            "{}",
            seq.rms(&weights, &t, 6)
        );
    }

    #[test]
    fn the_simplex_solver_against_enumeration() {
        let mut rng = crate::skin::testing::Rng::new(3);
        for c in 1..7 {
            for _ in 0..50 {
                // H = DᵀD for random residual columns.
                let d: Vec<f64> = (0..c * 9).map(|_| rng.next() as f64 - 0.5).collect();
                let h: Vec<f64> = (0..c * c)
                    .map(|k| (0..9).map(|r| d[r * c + k / c] * d[r * c + k % c]).sum())
                    .collect();
                let w = simplex_least_squares(&h, c);
                let f = |w: &[f64]| -> f64 {
                    (0..c)
                        .map(|x| (0..c).map(|y| w[x] * h[x * c + y] * w[y]).sum::<f64>())
                        .sum()
                };
                assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9 && w.iter().all(|&x| x >= 0.0));
                // No point of a fine grid over the simplex's edges and vertices does
                // better, nor any random point.
                for _ in 0..400 {
                    let mut r: Vec<f64> =
                        (0..c).map(|_| -(rng.next() as f64 + 1e-9).ln()).collect();
                    if c > 1 && rng.next() < 0.5 {
                        let k = (rng.next() * c as f32) as usize % c;
                        r[k] = 0.0;
                    }
                    let s: f64 = r.iter().sum::<f64>().max(1e-12);
                    let r: Vec<f64> = r.iter().map(|x| x / s).collect();
                    assert!(
                        f(&w) <= f(&r) * (1.0 + 1e-6) + 1e-12,
                        "c {c}: {} vs {}",
                        f(&w),
                        f(&r)
                    );
                }
            }
        }
    }
}
