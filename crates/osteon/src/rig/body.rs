//! A body for any skeleton: capsules around the bones of the rest pose, blended into
//! one implicit surface and meshed by marching tetrahedra.
//!
//! The surface is the zero set of `f(p) = smin_b (|p - s_b(p)| - r_b)`, with `s_b(p)`
//! the nearest point of bone b's segment, `r_b` its radius, and `smin` the polynomial
//! smooth minimum `min(a, b) - h² k / 4`, `h = max(k - |a - b|, 0) / k`, which rounds the
//! joints. A bone's radius grows with the number of joints it carries,
//! `r = H (0.012 + 0.010 ln(1 + n))` with H the skeleton's size and n the descendants of
//! its child joint: thick at the torso, thin at the fingers.
//!
//! So that the body reads as a person, three parts get shapes of their own, found by
//! the joints' names (`Head`, `…Hand`/`…Wrist`, `…Foot`/`…Ankle`, in any case and with
//! any prefix): the head a head-sized pill (`0.052 H` in radius, `0.135 H` tall) from
//! the head joint along its bone, the hands and feet flattened capsules (paddles) whose
//! distance is measured in a space stretched across the flat axis `t`,
//! `d(p) = d_capsule(p + (s - 1)((p - a)·t) t) / √s`, so that the zero set is
//! `s` times thinner along `t` (hands palm down, feet sole down).
//!
//! Meshing: [`super::marching_tetrahedra`], closed and manifold whatever the shape.

use super::marching_tetrahedra::{mesh_field, SampleGrid};
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyOptions {
    /// Grid cells along the longest side of the body's box (refined if the thinnest
    /// bone would span fewer than three cells).
    pub resolution: usize,
    /// Multiplies every radius.
    pub thickness: f32,
}

impl Default for BodyOptions {
    fn default() -> Self {
        BodyOptions {
            resolution: 96,
            thickness: 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BodyError {
    #[error("the skeleton has no bone of non-zero length to put a body around")]
    NoBones,
    #[error("a grid of {0} cells is more than the body generator samples (64 million): lower the resolution")]
    TooFine(usize),
}

struct Capsule {
    a: Vec3,
    b: Vec3,
    r: f32,
    /// A paddle: the unit axis across which it is flat (perpendicular to `b - a`) and
    /// how many times thinner it is that way than `r`.
    flat: Option<(Vec3, f32)>,
}

impl Capsule {
    fn distance(&self, p: Vec3) -> f32 {
        let (p, norm) = match self.flat {
            Some((t, s)) => (p + (s - 1.0) * (p - self.a).dot(t) * t, s.sqrt()),
            None => (p, 1.0),
        };
        let ab = self.b - self.a;
        let u = ((p - self.a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        ((p - (self.a + ab * u)).length() - self.r) / norm
    }
}

/// What a joint is for the body's shapes, by its name.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Part {
    Head,
    Hand,
    Foot,
}

fn part_of(name: &str) -> Option<Part> {
    let n = name.to_ascii_lowercase();
    let n = n.rsplit([':', '|']).next().unwrap_or(&n);
    if n == "head" || n.ends_with("_head") || n.ends_with(".head") {
        Some(Part::Head)
    } else if n.ends_with("hand") || n.ends_with("wrist") {
        Some(Part::Hand)
    } else if n.ends_with("foot") || n.ends_with("ankle") {
        Some(Part::Foot)
    } else {
        None
    }
}

/// `v` without its component along unit `d`, unit length; `None` when too small.
fn across(v: Vec3, d: Vec3) -> Option<Vec3> {
    let w = v - d * v.dot(d);
    (w.length() > 0.3).then(|| w.normalize())
}

/// The shapes of head, hands and feet (see the module comment), in model space.
fn part_shapes(skeleton: &Skeleton, pos: &[Vec3], size: f32, thickness: f32) -> Vec<Capsule> {
    let root = pos[0];
    let mut out = Vec::new();
    for j in 0..skeleton.len() {
        if skeleton.is_end_site(j) {
            continue;
        }
        let Some(part) = part_of(skeleton.name(j)) else {
            continue;
        };
        let towards = onward(skeleton, pos, j, 1e-4 * size);
        let Some(dir) = towards.try_normalize() else {
            continue;
        };
        let h = size * thickness;
        match part {
            Part::Head => {
                let r = 0.052 * h;
                out.push(Capsule {
                    a: pos[j] + dir * 0.8 * r,
                    b: pos[j] + dir * 1.4 * r,
                    r,
                    flat: None,
                });
            }
            Part::Hand => {
                let r = 0.028 * h;
                // Palm down when the arm is out; facing the body when it hangs.
                let side = (pos[j] - root) * Vec3::new(1.0, 0.0, 1.0);
                let t = if dir.y.abs() < 0.7 {
                    across(Vec3::Y, dir)
                } else {
                    side.try_normalize().and_then(|s| across(s, dir))
                };
                out.push(Capsule {
                    a: pos[j] + dir * 0.2 * r,
                    b: pos[j] + dir * (0.09 * h - r),
                    r,
                    flat: t.map(|t| (t, 2.4)),
                });
            }
            Part::Foot => {
                // Feet lie flat: forward along the ground, sole below the ankle.
                let Some(fwd) = (towards * Vec3::new(1.0, 0.0, 1.0)).try_normalize() else {
                    continue;
                };
                let r = 0.035 * h;
                let sole = pos[j] - Vec3::Y * 0.02 * h;
                out.push(Capsule {
                    a: sole - fwd * 0.02 * h,
                    b: sole + fwd * (0.14 * h - r),
                    r,
                    flat: Some((Vec3::Y, 1.6)),
                });
            }
        }
    }
    out
}

/// Where the body goes on from joint `j`: toward the middle of its children, or of
/// the first generation of descendants off the joint where the children sit on it
/// (CMU's `LeftHand` has `LeftFingerBase` and `LThumb` at zero offset, and had no
/// hand); on from the parent for a leaf or when every descendant sits on the joint.
fn onward(skeleton: &Skeleton, pos: &[Vec3], j: usize, eps: f32) -> Vec3 {
    let mut level: Vec<usize> = skeleton.children(j).collect();
    while !level.is_empty() {
        let mean = level.iter().map(|&c| pos[c]).sum::<Vec3>() / level.len() as f32 - pos[j];
        if mean.length() > eps {
            return mean;
        }
        level = level.iter().flat_map(|&c| skeleton.children(c)).collect();
    }
    skeleton.parent(j).map_or(Vec3::Y, |p| pos[j] - pos[p])
}

fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// The capsules of the rest pose, in model space.
fn capsules(skeleton: &Skeleton, thickness: f32) -> Result<Vec<Capsule>, BodyError> {
    let pos = super::rest_positions(skeleton);
    let (lo, hi) = pos
        .iter()
        .fold((pos[0], pos[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let size = (hi - lo).length();
    // Descendants of each joint, counted from the leaves up (children come after
    // their parents).
    let mut desc = vec![0usize; skeleton.len()];
    for j in (0..skeleton.len()).rev() {
        if let Some(p) = skeleton.parent(j) {
            desc[p] += desc[j] + 1;
        }
    }
    let mut caps: Vec<Capsule> = skeleton
        .bones()
        .filter(|&(p, c)| (pos[c] - pos[p]).length() > 1e-4 * size)
        .map(|(p, c)| Capsule {
            a: pos[p],
            b: pos[c],
            r: thickness * size * (0.012 + 0.010 * (1.0 + desc[c] as f32).ln()),
            flat: None,
        })
        .collect();
    caps.extend(part_shapes(skeleton, &pos, size, thickness));
    if caps.is_empty() {
        return Err(BodyError::NoBones);
    }
    Ok(caps)
}

/// Why [`rigged_body`] failed.
#[derive(Debug, thiserror::Error)]
pub enum RiggedBodyError {
    #[error(transparent)]
    Body(#[from] BodyError),
    #[error(transparent)]
    Heat(#[from] super::HeatError),
}

/// A character from a skeleton alone: [`body`] around its rest pose, skinned to it by
/// bone heat (what the demo and the viewer show for a bare BVH).
pub fn rigged_body(
    skeleton: &Skeleton,
    options: &BodyOptions,
    heat: &super::HeatOptions,
) -> Result<(Mesh, crate::skin::SkinWeights, super::HeatReport), RiggedBodyError> {
    let mesh = body(skeleton, options)?;
    let joints = super::rest_positions(skeleton);
    let (weights, report) = super::heat_weights_at(&mesh, skeleton, &joints, heat)?;
    Ok((mesh, weights, report))
}

/// A closed mesh around the skeleton's rest pose, in the skeleton's units.
pub fn body(skeleton: &Skeleton, options: &BodyOptions) -> Result<Mesh, BodyError> {
    let caps = capsules(skeleton, options.thickness)?;
    let r_min = caps.iter().map(|c| c.r).fold(f32::INFINITY, f32::min);
    let r_max = caps.iter().map(|c| c.r).fold(0.0f32, f32::max);
    // Smoothing on the scale of the thinnest bone: it rounds the joints without
    // bridging the gap between an arm and the torso.
    let k = 0.25 * r_min.max(0.1 * r_max);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for c in &caps {
        lo = lo.min(c.a.min(c.b) - Vec3::splat(c.r));
        hi = hi.max(c.a.max(c.b) + Vec3::splat(c.r));
    }
    let extent = hi - lo;
    // At least three cells across the thinnest capsule.
    let cell = (extent.max_element() / options.resolution.max(8) as f32).min(r_min / 1.5);
    // Two cells of padding on each side: the surface never touches the grid's border.
    let origin = lo - Vec3::splat(2.0 * cell);
    let dims = ((extent / cell).ceil() + 5.0).as_uvec3();
    let total = dims.x as usize * dims.y as usize * dims.z as usize;
    if total > 64_000_000 {
        return Err(BodyError::TooFine(total));
    }
    let grid = SampleGrid { dims, origin, cell };
    let index = |x: usize, y: usize, z: usize| grid.index(x, y, z);
    let point = |i: usize| grid.point(i);
    // Each capsule is sampled only in its box grown by the smoothing width and two
    // cells: farther out it changes nothing within a cell of the surface (smin is
    // then the plain minimum), and a point no box reaches is plainly outside.
    let mut sdf = vec![f32::INFINITY; total];
    let grow = Vec3::splat(k + 2.0 * cell);
    let cell_of = |p: Vec3| ((p - origin) / cell).floor().max(Vec3::ZERO).as_uvec3();
    for c in &caps {
        let lo = cell_of(c.a.min(c.b) - Vec3::splat(c.r) - grow);
        let hi = (cell_of(c.a.max(c.b) + Vec3::splat(c.r) + grow) + 1).min(dims - 1);
        for z in lo.z as usize..=hi.z as usize {
            for y in lo.y as usize..=hi.y as usize {
                for x in lo.x as usize..=hi.x as usize {
                    let i = index(x, y, z);
                    let e = c.distance(point(i));
                    let d = sdf[i];
                    sdf[i] = if d.is_finite() { smin(d, e, k) } else { e };
                }
            }
        }
    }
    Ok(mesh_field(&mut sdf, &grid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{forward_kinematics, Pose};
    use glam::Mat4;

    /// Every vertex lies on the zero set of the blended field evaluated in full (all
    /// capsules, every point), within the grid's interpolation error.
    #[test]
    fn vertices_lie_on_the_full_field() {
        let clip = crate::builtin::walker();
        let sk = clip.skeleton();
        let opts = BodyOptions {
            resolution: 48,
            thickness: 1.0,
        };
        let m = body(sk, &opts).unwrap();
        let caps = capsules(sk, 1.0).unwrap();
        let r_min = caps.iter().map(|c| c.r).fold(f32::INFINITY, f32::min);
        let r_max = caps.iter().map(|c| c.r).fold(0.0f32, f32::max);
        let k = 0.25 * r_min.max(0.1 * r_max);
        let field = |p: Vec3| {
            caps.iter()
                .map(|c| c.distance(p))
                .reduce(|d, e| smin(d, e, k))
                .unwrap()
        };
        let (lo, hi) = m
            .positions
            .iter()
            .fold((m.positions[0], m.positions[0]), |(a, b), &p| {
                (a.min(p), b.max(p))
            });
        let cell = ((hi - lo).max_element() / 48.0).min(r_min / 1.5);
        let worst = m
            .positions
            .iter()
            .map(|&p| field(p).abs())
            .fold(0.0, f32::max);
        assert!(worst < 0.5 * cell, "{worst} against a cell of {cell}");
    }

    #[test]
    fn walker_body_is_closed_oriented_and_thicker_at_the_torso() {
        let clip = crate::builtin::walker();
        let sk = clip.skeleton();
        let m = body(sk, &BodyOptions::default()).unwrap();
        assert!(m.num_vertices() > 5_000, "{}", m.num_vertices());
        assert!(m.edges().is_closed_manifold(), "{:?}", m.edges());
        assert_eq!(m.euler_characteristic(), 2, "one piece, no handles");
        assert!(m.volume() > 0.0);
        let caps = capsules(sk, 1.0).unwrap();
        let radius_at = |name: &str| {
            let j = sk.find(name).unwrap();
            let p = sk.parent(j).unwrap();
            let mut mm = vec![Mat4::IDENTITY; sk.len()];
            forward_kinematics(sk, Pose::rest(sk).as_ref(), &mut mm).unwrap();
            let (a, b) = (mm[p].w_axis.truncate(), mm[j].w_axis.truncate());
            caps.iter().find(|c| c.a == a && c.b == b).unwrap().r
        };
        assert!(radius_at("Chest") > 1.5 * radius_at("LeftHand"));
    }

    /// Vertices within `reach` of joint `name` of the walker's body, with the rest
    /// positions and the skeleton's size.
    fn near_joint(name: &str, reach: f32) -> (Vec<Vec3>, Vec3, f32) {
        let clip = crate::builtin::walker();
        let sk = clip.skeleton();
        let m = body(sk, &BodyOptions::default()).unwrap();
        let pos = crate::rig::rest_positions(sk);
        let (lo, hi) = pos
            .iter()
            .fold((pos[0], pos[0]), |(a, b), &p| (a.min(p), b.max(p)));
        let size = (hi - lo).length();
        let at = pos[sk.find(name).unwrap()];
        let v = m
            .positions
            .iter()
            .copied()
            .filter(|p| p.distance(at) < reach * size)
            .collect();
        (v, at, size)
    }

    #[test]
    fn the_head_is_head_sized() {
        // Above the head joint, the body is as wide as a head (a tenth of the height),
        // where the bone's own capsule alone is a spike of a few hundredths.
        let (v, at, size) = near_joint("Head", 0.2);
        let above: Vec<Vec3> = v.into_iter().filter(|p| p.y > at.y + 0.04 * size).collect();
        let width = above.iter().map(|p| p.x).fold(f32::MIN, f32::max)
            - above.iter().map(|p| p.x).fold(f32::MAX, f32::min);
        assert!(width > 0.085 * size, "head width {width} of {size}");
    }

    #[test]
    fn a_hand_whose_children_sit_on_the_wrist_still_gets_its_paddle() {
        // CMU's hands: `LeftFingerBase` and `LThumb` at zero offset from `LeftHand`,
        // the fingers' bone past them. The paddle goes on along the fingers, 0.09 of
        // the size past the wrist (the fingers' own bones reach 0.03 and their
        // capsules' radii).
        use crate::skeleton::JointDef;
        let sk = Skeleton::new(vec![
            JointDef::new("Chest", None, Vec3::ZERO),
            JointDef::new("LeftArm", Some(0), Vec3::new(10.0, 0.0, 0.0)),
            JointDef::new("LeftHand", Some(1), Vec3::new(20.0, 0.0, 0.0)),
            JointDef::new("LeftFingerBase", Some(2), Vec3::ZERO),
            JointDef::new("LThumb", Some(2), Vec3::ZERO),
            JointDef::end_site("LFingersEnd", 3, Vec3::new(1.0, 0.0, 0.0)),
            JointDef::end_site("LThumbEnd", 4, Vec3::new(0.7, 0.0, 0.7)),
        ])
        .unwrap();
        let m = body(&sk, &BodyOptions::default()).unwrap();
        let pos = crate::rig::rest_positions(&sk);
        let (lo, hi) = pos
            .iter()
            .fold((pos[0], pos[0]), |(a, b), &p| (a.min(p), b.max(p)));
        let size = (hi - lo).length();
        let wrist = pos[2];
        let reach = m
            .positions
            .iter()
            .filter(|p| p.x > wrist.x)
            .map(|p| p.distance(wrist))
            .fold(f32::MIN, f32::max);
        assert!(
            reach > 0.08 * size && reach < 0.1 * size,
            "the hand reaches {reach} past the wrist ({size})"
        );
    }

    #[test]
    fn hands_and_feet_are_flat() {
        // The walker's hands hang at its sides: past the wrist, the body is thinner
        // across (x, towards the thigh) than wide (z, front to back).
        let (v, at, size) = near_joint("LeftHand", 0.2);
        let palm: Vec<Vec3> = v
            .into_iter()
            .filter(|p| p.y < at.y - 0.03 * size && p.y > at.y - 0.06 * size)
            .filter(|p| (p.x - at.x).abs() < 0.04 * size && (p.z - at.z).abs() < 0.06 * size)
            .collect();
        let ext = |v: &[Vec3], f: fn(&Vec3) -> f32| {
            v.iter().map(f).fold(f32::MIN, f32::max) - v.iter().map(f).fold(f32::MAX, f32::min)
        };
        let (x, z) = (ext(&palm, |p| p.x), ext(&palm, |p| p.z));
        assert!(
            x < 0.75 * z && z > 0.04 * size,
            "hand: across {x}, wide {z} ({size})"
        );
        // Feet: below the ankle and ahead of it, lower than wide.
        let (v, at, size) = near_joint("RightFoot", 0.2);
        let sole: Vec<Vec3> = v
            .into_iter()
            .filter(|p| p.y < at.y && p.z > at.z + 0.04 * size)
            .filter(|p| (p.x - at.x).abs() < 0.06 * size)
            .collect();
        let (x, y) = (ext(&sole, |p| p.x), ext(&sole, |p| p.y));
        assert!(
            y < 0.75 * x && x > 0.05 * size,
            "foot: high {y}, wide {x} ({size})"
        );
    }
}
