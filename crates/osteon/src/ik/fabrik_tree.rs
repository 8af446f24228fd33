//! FABRIK on a sub-tree with several end effectors (Aristidou and Lasenby 2011, §4.3,
//! "multiple end effectors"): the backward pass runs from every effector up; where
//! branches meet, the joint goes to the weighted centroid of the positions its
//! branches (and its own target, when it is an effector) ask of it,
//!
//! `p_j = (Σ_c m_c (p_c + l_c (p_j - p_c)/|p_j - p_c|) + w_j t_j) / (Σ_c m_c + w_j)`
//!
//! (`m_c` the weight of the effectors below child `c`); the forward pass runs from the
//! fixed root down every branch, `p_c = p_j + l_c (p_c - p_j)/|p_c - p_j|`.
//!
//! A joint with several children in the sub-tree (the chest, under the neck and both
//! clavicles) is rigid: its children cannot all follow their points. Its rotation is
//! the one that best points its bones at them, the `R` maximising `Σ_c m_c (R a_c)·b_c`
//! (bones `a_c`, directions to the points `b_c`: Wahba's problem, solved in closed
//! form by Horn's quaternion method, [`best_rotation`]). Each
//! pass starts from the rigid sub-tree its rotations give (limits applied), so FABRIK
//! converges to a pose the skeleton can take; when a pass gains less than a fifth,
//! damped least squares takes the iterations left ([`super::multi`]).

use super::multi::{EffectorTarget, MultiSolver};
use super::SolveOptions;
use crate::pose::Pose;
use crate::skeleton::Skeleton;
use glam::{Quat, Vec3};

/// The point at distance `l` from `b` towards `a` (straight up when they coincide).
fn towards(a: Vec3, b: Vec3, l: f32) -> Vec3 {
    b + (a - b).normalize_or(Vec3::Y) * l
}

/// Runs FABRIK passes on `pose` from `s.pos`/`s.world` holding its forward kinematics;
/// returns the passes run. Positions only: orientation targets are left to the
/// damped least squares that follows.
pub(crate) fn solve(
    s: &mut MultiSolver,
    skeleton: &Skeleton,
    pose: &mut Pose,
    targets: &[EffectorTarget],
    o: &SolveOptions,
) -> usize {
    let n = s.joints.len();
    let worst = |s: &MultiSolver| {
        (0..s.tips.len())
            .map(|i| s.pos[s.tips[i]].distance(targets[i].position))
            .fold(0.0f32, f32::max)
    };
    let mut error = worst(s);
    let mut it = 0;
    while it < o.iterations && error > o.tolerance {
        it += 1;
        let before = error;
        // Backward: children before parents (the entries are parents first).
        for k in 0..n {
            s.points[k] = s.pos[s.joints[k]];
            s.sum[k] = Vec3::ZERO;
            s.mass[k] = 0.0;
        }
        for k in (0..n).rev() {
            if let Some(e) = s.effector[k] {
                let w = targets[e].weight.max(1e-6);
                s.sum[k] += w * targets[e].position;
                s.mass[k] += w;
            }
            if s.mass[k] > 0.0 {
                s.points[k] = s.sum[k] / s.mass[k];
            }
            if let Some(p) = s.parent[k] {
                let l = pose.translations[s.joints[k]].length();
                let ask = towards(s.points[p], s.points[k], l);
                s.sum[p] += s.mass[k] * ask;
                s.mass[p] += s.mass[k];
            }
        }
        // Forward: the root back where it is, then down every branch.
        s.points[0] = s.pos[s.joints[0]];
        for k in 1..n {
            if let Some(p) = s.parent[k] {
                let l = pose.translations[s.joints[k]].length();
                s.points[k] = towards(s.points[k], s.points[p], l);
            }
        }
        rotations(s, pose);
        s.forward(skeleton, pose);
        error = worst(s);
        if error > 0.8 * before {
            break;
        }
    }
    it
}

/// Turns each joint of the sub-tree, parents first, to point its bones at its
/// children's points (one child: the shortest arc; several: the best rotation), within
/// its limits, placing its children from the rotation it got.
fn rotations(s: &mut MultiSolver, pose: &mut Pose) {
    const MAX: usize = super::multi::MAX_EFFECTORS;
    let n = s.joints.len();
    for k in 0..n {
        let j = s.joints[k];
        let (mut a, mut b, mut m) = ([Vec3::ZERO; MAX], [Vec3::ZERO; MAX], [0.0f32; MAX]);
        let mut c = 0;
        for &i in s.children[k].iter().take(MAX) {
            let bone = s.world[j] * pose.translations[s.joints[i]];
            let want = s.points[i] - s.pos[j];
            if let (Some(x), Some(y)) = (bone.try_normalize(), want.try_normalize()) {
                (a[c], b[c], m[c]) = (x, y, s.mass[i].max(1e-6));
                c += 1;
            }
        }
        if c > 0 {
            let turn = if c == 1 {
                super::arc(a[0], b[0])
            } else {
                best_rotation(&a[..c], &b[..c], &m[..c])
            };
            let parent = s.parent_world(j, pose);
            let q = (parent.inverse() * turn * s.world[j]).normalize();
            pose.rotations[j] = s.limits[k].clamp(s.rest[k], q);
            s.world[j] = (parent * pose.rotations[j]).normalize();
        }
        // The children of `j` in the sub-tree from the rotation it got (their world
        // rotations with their own, not yet turned, local rotations).
        for &i in &s.children[k] {
            let ci = s.joints[i];
            s.pos[ci] = s.pos[j] + s.world[j] * pose.translations[ci];
            s.world[ci] = (s.world[j] * pose.rotations[ci]).normalize();
        }
    }
}

/// The rotation `R` maximising `Σ m_c (R a_c)·b_c` (Wahba's problem), in closed form
/// (Horn 1987): with `S_ij = Σ m a_i b_j`, the unit quaternion `(w, x, y, z)` is the
/// eigenvector of the largest eigenvalue of the symmetric
///
/// ```text
/// | Sxx+Syy+Szz  Syz-Szy      Szx-Sxz      Sxy-Syx     |
/// | Syz-Szy      Sxx-Syy-Szz  Sxy+Syx      Szx+Sxz     |
/// | Szx-Sxz      Sxy+Syx     -Sxx+Syy-Szz  Syz+Szy     |
/// | Sxy-Syx      Szx+Sxz      Syz+Szy     -Sxx-Syy+Szz |
/// ```
///
/// found by cyclic Jacobi rotations (f64). Exact for any rotation, and for two
/// vectors (a plane) as well as three.
pub(crate) fn best_rotation(a: &[Vec3], b: &[Vec3], m: &[f32]) -> Quat {
    let mut s = [[0.0f64; 3]; 3];
    for ((a, b), &m) in a.iter().zip(b).zip(m) {
        for i in 0..3 {
            for j in 0..3 {
                s[i][j] += m as f64 * a[i] as f64 * b[j] as f64;
            }
        }
    }
    let [[xx, xy, xz], [yx, yy, yz], [zx, zy, zz]] = s;
    let k = [
        [xx + yy + zz, yz - zy, zx - xz, xy - yx],
        [yz - zy, xx - yy - zz, xy + yx, zx + xz],
        [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
        [xy - yx, zx + xz, yz + zy, -xx - yy + zz],
    ];
    let v = largest_eigenvector(&k);
    let q = Quat::from_xyzw(v[1] as f32, v[2] as f32, v[3] as f32, v[0] as f32);
    if q.length_squared() > 0.5 {
        q.normalize()
    } else {
        Quat::IDENTITY
    }
}

/// The unit eigenvector of the largest eigenvalue of a symmetric 4 × 4 matrix, by
/// cyclic Jacobi rotations.
fn largest_eigenvector(k: &[[f64; 4]; 4]) -> [f64; 4] {
    let mut a = [0.0f64; 16];
    for (i, row) in k.iter().enumerate() {
        a[i * 4..i * 4 + 4].copy_from_slice(row);
    }
    let mut v = [0.0f64; 16];
    crate::math::eigen::jacobi_eigen(&mut a, &mut v, 4, 12);
    let best = (0..4)
        .max_by(|&i, &j| a[i * 5].total_cmp(&a[j * 5]))
        .unwrap_or(0);
    [v[best], v[4 + best], v[8 + best], v[12 + best]]
}
