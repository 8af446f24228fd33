//! Bounding volumes per bone: a capsule and an oriented box in each joint's frame,
//! holding every vertex the joint carries, at rest and in every pose fitted over;
//! posed by the skinning palette into a tree for ray picking, with contact tests
//! between body parts and against the floor.
//!
//! A vertex belongs to its most influential joint, and to every other joint whose
//! weight reaches [`FitOptions::threshold`]: the union of the volumes holds the whole
//! mesh. In joint `j`'s frame a bind vertex `v` is `B_j⁻¹ v`; a skinned vertex `s` of
//! a pose is `P_j⁻¹ s`, with the joint's posed matrix `P_j = M_j B_j` from the palette
//! `M` and the bind matrices `B_j` (the inverse binds' inverses). The volumes are
//! fitted to those points over the bind pose and every frame given, so that they hold
//! the skinned mesh at each of them (LBS does not move a blended vertex rigidly with
//! any one joint: a pose not fitted over may stick out a little, which the tests
//! measure).
//!
//! Posed volumes scale with the palette's largest axis scale, so that they stay
//! conservative under a scaled rig.

mod capsule;
mod hull;
mod obb;
mod tree;

pub use capsule::{enclosing_circle, segment_distance, Capsule};
pub use hull::convex_hull_volume;
pub use obb::Obb;
pub use tree::{CapsuleTree, Hit};

use crate::skin::{lbs, NormalMode, SkinError, SkinWeights, WeightsError};
use glam::{DVec3, Mat3, Mat4, Vec3};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VolumeError {
    #[error(transparent)]
    Skin(#[from] SkinError),
    #[error(transparent)]
    Weights(#[from] WeightsError),
    #[error("the weight threshold {0} is outside (0, 1]")]
    Threshold(f32),
    #[error("{what} has {found} entries, expected {expected}")]
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("joint {0}'s inverse bind matrix cannot be inverted")]
    Singular(usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Besides its most influential joint, a vertex belongs to every joint whose
    /// weight reaches this.
    pub threshold: f32,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { threshold: 0.5 }
    }
}

/// One joint's volumes, in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BoneVolume {
    pub capsule: Capsule,
    pub obb: Obb,
    /// How many vertices it holds.
    pub vertices: usize,
    /// The convex hull of the points it was fitted to: what tightness is measured by.
    pub hull_volume: f64,
}

/// Per joint its volumes (`None` for a joint that carries no vertex).
#[derive(Debug, Clone)]
pub struct BoneVolumes {
    pub volumes: Vec<Option<BoneVolume>>,
    /// `B_j`: each joint's matrix in the bind pose (the inverse binds' inverses).
    pub bind: Vec<Mat4>,
    /// Pairs of joints whose capsules touch in the bind pose: neighbours, never a
    /// contact (`a < b`).
    pub neighbours: Vec<(usize, usize)>,
}

/// Fits volumes to the mesh skinned by linear blending with each palette (and in the
/// bind pose, always included).
pub fn fit(
    positions: &[Vec3],
    weights: &SkinWeights,
    inverse_bind: &[Mat4],
    palettes: &[&[Mat4]],
    options: FitOptions,
) -> Result<BoneVolumes, VolumeError> {
    let mut frames = Vec::with_capacity(palettes.len());
    for pal in palettes {
        let mut out = vec![Vec3::ZERO; positions.len()];
        lbs(
            pal,
            weights,
            positions,
            &[],
            &mut out,
            &mut [],
            NormalMode::Rigid,
        )?;
        frames.push(out);
    }
    let given: Vec<(&[Mat4], &[Vec3])> = palettes
        .iter()
        .zip(&frames)
        .map(|(p, f)| (*p, f.as_slice()))
        .collect();
    fit_skinned(positions, weights, inverse_bind, &given, options)
}

/// Fits volumes to given skinned frames, each a palette with the positions it
/// produced (by any skinning method), and to the bind positions.
pub fn fit_skinned(
    positions: &[Vec3],
    weights: &SkinWeights,
    inverse_bind: &[Mat4],
    frames: &[(&[Mat4], &[Vec3])],
    options: FitOptions,
) -> Result<BoneVolumes, VolumeError> {
    let FitOptions { threshold } = options;
    if !(threshold > 0.0 && threshold <= 1.0) {
        return Err(VolumeError::Threshold(threshold));
    }
    let joints = inverse_bind.len();
    let v = positions.len();
    check("the weights", v, weights.num_vertices())?;
    weights.validate(joints)?;
    let mut bind = Vec::with_capacity(joints);
    for (j, ib) in inverse_bind.iter().enumerate() {
        let det = ib.determinant();
        if !det.is_finite() || det.abs() < 1e-12 {
            return Err(VolumeError::Singular(j));
        }
        bind.push(ib.inverse());
    }
    for (pal, pos) in frames {
        check("a palette", joints, pal.len())?;
        check("a frame's positions", v, pos.len())?;
    }
    // Which joints hold each vertex.
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); joints];
    for vi in 0..v {
        let mut best = (0usize, -1.0f32);
        for (j, w) in weights.vertex(vi) {
            if w > best.1 {
                best = (j, w);
            }
        }
        for (j, w) in weights.vertex(vi) {
            if (j == best.0 || w >= threshold) && w > 0.0 {
                let m = &mut members[j];
                if m.last() != Some(&(vi as u32)) {
                    m.push(vi as u32);
                }
            }
        }
    }
    // Each frame's inverse joint matrices: P_j⁻¹ = (M_j B_j)⁻¹.
    let inverses: Vec<Vec<Mat4>> = frames
        .iter()
        .map(|(pal, _)| {
            pal.iter()
                .zip(&bind)
                .map(|(m, b)| (*m * *b).inverse())
                .collect()
        })
        .collect();
    let mut volumes = Vec::with_capacity(joints);
    let mut points: Vec<DVec3> = Vec::new();
    for j in 0..joints {
        points.clear();
        let local = inverse_bind[j].as_dmat4();
        points.extend(
            members[j]
                .iter()
                .map(|&i| local.transform_point3(positions[i as usize].as_dvec3())),
        );
        for (f, (_, pos)) in frames.iter().enumerate() {
            let inv = inverses[f][j].as_dmat4();
            points.extend(
                members[j]
                    .iter()
                    .map(|&i| inv.transform_point3(pos[i as usize].as_dvec3())),
            );
        }
        volumes.push(fit_points(&points, members[j].len()));
    }
    let mut out = BoneVolumes {
        volumes,
        bind,
        neighbours: Vec::new(),
    };
    // Neighbours: capsules that touch in the bind pose.
    let identity = vec![Mat4::IDENTITY; joints];
    let rest = out.posed_capsules(&identity)?;
    for (i, (a, ca)) in rest.iter().enumerate() {
        for (b, cb) in &rest[i + 1..] {
            if segment_distance(ca.a, ca.b, cb.a, cb.b) <= ca.radius + cb.radius {
                out.neighbours.push(((*a).min(*b), (*a).max(*b)));
            }
        }
    }
    out.neighbours.sort_unstable();
    Ok(out)
}

/// Both volumes for one joint's points: the box, the capsule about the best of
/// five axes (the points' principal axis, the box's longest side, the frame's
/// three), then that axis tilted by a pattern search (steps halving from 0.1 rad)
/// while the capsule shrinks: a principal axis is a few hundredths of a radian off
/// on an unevenly sampled limb, which costs several percent of radius.
fn fit_points(points: &[DVec3], vertices: usize) -> Option<BoneVolume> {
    let obb = obb::fit_obb(points)?;
    // The axis is searched on at most 16k of the points (evenly taken), the capsule
    // about it then fitted to all: the search's cost no longer grows with the frames.
    let every = points.len().div_ceil(16_384).max(1);
    let sample: Vec<DVec3> = points.iter().step_by(every).copied().collect();
    let few = sample.as_slice();
    let candidates = [
        obb.axes.col(0).as_dvec3(),
        longest_axis(&obb).as_dvec3(),
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
    ];
    let (mut axis, mut best) = candidates
        .into_iter()
        .filter_map(|d| {
            let d = d.normalize_or(DVec3::Y);
            capsule::fit_about(few, d).map(|c| (d, c))
        })
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let mut step = 0.1;
    while step > 1e-3 {
        let u = axis.any_orthonormal_vector();
        let w = axis.cross(u);
        let mut moved = false;
        for e in [u, -u, w, -w] {
            let d = (axis + e * step).normalize();
            if let Some(c) = capsule::fit_about(few, d) {
                if c.1 < best.1 {
                    (axis, best, moved) = (d, c, true);
                    break;
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    let best = if every > 1 {
        capsule::fit_about(points, axis)?
    } else {
        best
    };
    Some(BoneVolume {
        capsule: best.0,
        obb,
        vertices,
        hull_volume: convex_hull_volume(points),
    })
}

fn longest_axis(b: &Obb) -> Vec3 {
    let h = b.half;
    if h.x >= h.y && h.x >= h.z {
        b.axes.x_axis
    } else if h.y >= h.z {
        b.axes.y_axis
    } else {
        b.axes.z_axis
    }
}

fn check(what: &'static str, expected: usize, found: usize) -> Result<(), VolumeError> {
    if expected == found {
        Ok(())
    } else {
        Err(VolumeError::Length {
            what,
            expected,
            found,
        })
    }
}

/// An upper bound on how much `m` stretches any vector: its largest column length
/// when the columns are orthogonal (rotation and scale), else the Frobenius norm.
fn stretch(m: &Mat4) -> f32 {
    let a = Mat3::from_mat4(*m);
    let (x, y, z) = (a.x_axis, a.y_axis, a.z_axis);
    let l = [x.length(), y.length(), z.length()];
    let big = l[0].max(l[1]).max(l[2]);
    let skew = x.dot(y).abs().max(y.dot(z).abs()).max(z.dot(x).abs());
    if skew <= 1e-5 * big * big {
        big * (1.0 + 1e-6)
    } else {
        (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt()
    }
}

impl BoneVolumes {
    /// Joints with volumes.
    pub fn joints(&self) -> impl Iterator<Item = (usize, &BoneVolume)> {
        self.volumes
            .iter()
            .enumerate()
            .filter_map(|(j, v)| v.as_ref().map(|v| (j, v)))
    }

    /// Each joint's volumes placed by the palette: `place(volume, P_j, stretch)` with
    /// the joint's posed matrix `P_j = M_j B_j` and how much it may stretch a length.
    fn placed<'a, T>(
        &'a self,
        palette: &'a [Mat4],
        place: impl Fn(&BoneVolume, &Mat4, f32) -> T + 'a,
    ) -> Result<impl Iterator<Item = (usize, T)> + 'a, VolumeError> {
        check("the palette", self.bind.len(), palette.len())?;
        Ok(self.joints().map(move |(j, v)| {
            let p = palette[j] * self.bind[j];
            (j, place(v, &p, stretch(&p)))
        }))
    }

    /// Each joint's capsule placed by the palette.
    pub fn posed_capsules(&self, palette: &[Mat4]) -> Result<Vec<(usize, Capsule)>, VolumeError> {
        Ok(self
            .placed(palette, |v, p, s| v.capsule.transformed(p, s))?
            .collect())
    }

    /// Each joint's box placed by the palette.
    pub fn posed_boxes(&self, palette: &[Mat4]) -> Result<Vec<(usize, Obb)>, VolumeError> {
        Ok(self
            .placed(palette, |v, p, s| v.obb.transformed(p, s))?
            .collect())
    }

    /// The volumes placed by `palette` in a ray tree (its buffers reused: no allocation
    /// once the tree has been built once).
    pub fn pose_into(&self, palette: &[Mat4], tree: &mut CapsuleTree) -> Result<(), VolumeError> {
        tree.rebuild(self.placed(palette, |v, p, s| v.capsule.transformed(p, s))?);
        Ok(())
    }

    /// Pairs of body parts whose capsules overlap in the pose of `palette`, leaving
    /// out the bind pose's neighbours: (joint a, joint b, depth of the overlap).
    pub fn contacts(&self, palette: &[Mat4]) -> Result<Vec<Contact>, VolumeError> {
        let posed = self.posed_capsules(palette)?;
        let mut out = Vec::new();
        for (i, (a, ca)) in posed.iter().enumerate() {
            for (b, cb) in &posed[i + 1..] {
                let d = segment_distance(ca.a, ca.b, cb.a, cb.b);
                let depth = ca.radius + cb.radius - d;
                let pair = ((*a).min(*b), (*a).max(*b));
                if depth > 0.0 && self.neighbours.binary_search(&pair).is_err() {
                    out.push(Contact {
                        a: pair.0,
                        b: pair.1,
                        depth,
                    });
                }
            }
        }
        Ok(out)
    }

    /// Per joint, how far its volumes reach below the floor (the plane through
    /// `floor` with normal `up`) in the pose of `palette`: the higher of the posed
    /// capsule's and box's lowest points, which bounds the part's lowest vertex from
    /// below. Only joints that reach below it, deepest first.
    pub fn below_floor(
        &self,
        palette: &[Mat4],
        floor: Vec3,
        up: Vec3,
    ) -> Result<Vec<(usize, f32)>, VolumeError> {
        let up = up.normalize_or(Vec3::Y);
        let caps = self.posed_capsules(palette)?;
        let boxes = self.posed_boxes(palette)?;
        let mut out = Vec::new();
        for ((j, c), (_, b)) in caps.iter().zip(&boxes) {
            let low_c = (c.a - floor).dot(up).min((c.b - floor).dot(up)) - c.radius;
            let low_b = b
                .corners()
                .iter()
                .map(|p| (*p - floor).dot(up))
                .fold(f32::INFINITY, f32::min);
            let low = low_c.max(low_b);
            if low < 0.0 {
                out.push((*j, -low));
            }
        }
        out.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(out)
    }
}

/// Two body parts whose volumes overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub a: usize,
    pub b: usize,
    /// How far the capsules overlap (sum of radii minus axis distance).
    pub depth: f32,
}
