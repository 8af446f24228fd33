//! Muscles that keep their volume: each a solid of revolution between an origin on
//! one bone and an insertion on another, thicker when it shortens, thinner when it
//! lengthens, pushing the skin out where it grows under it.
//!
//! A muscle of length `L` (origin to insertion) and belly radius `R` has the radius
//! `r(s) = R p(s)` at `s ∈ [0, 1]` along it, with the profile
//! `p²(s) = 1 − (2s − 1)²` (an ellipsoid) or `p²(s) = 1 − (2s − 1)⁴` (a fuller
//! spindle, closer to a capsule). Its volume is `V = π R² L k` with
//! `k = ∫₀¹ p² ds` (2/3 and 4/5), so keeping `V` means `R = R₀ √(L₀ / L)`.
//!
//! The skin: a vertex at rest distance `ρ₀` from the muscle's axis at `s₀` (its
//! projection, strictly inside the muscle's span) is `g₀ = ρ₀ − r₀(s₀)` outside the
//! rest muscle. In a pose it moves along its skinned normal by
//! `max(0, r(s₀) − r₀(s₀)) · f(g₀)`, `f` falling smoothly from 1 at `g₀ ≤ 0` to 0 at
//! `g₀ ≥ falloff`: the skin over the belly rises with it, the skin on the bone's
//! other side does not. Attachments ride on their joints' palette matrices, so a
//! muscle follows the skinning exactly.
//!
//! [`humanoid_muscles`] places biceps, triceps, forearms, deltoids, pectorals,
//! glutes, quadriceps, hamstrings and calves on a humanoid skeleton by its joint
//! names (any convention [`crate::skeletonize::humanoid::role_of`] reads), each sized
//! from the mesh around its bone; [`Muscles::to_json`] and [`Muscles::from_json`]
//! keep them in a small file a user can edit.

use super::DeformError;
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::SkinWeights;
use glam::{Mat4, Vec3};
use serde_json::{json, Value};

/// The profile along a muscle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Ellipsoid,
    Spindle,
}

impl Shape {
    /// `p²(s)`.
    fn p2(self, s: f32) -> f32 {
        let x = 2.0 * s - 1.0;
        match self {
            Shape::Ellipsoid => (1.0 - x * x).max(0.0),
            Shape::Spindle => (1.0 - x * x * x * x).max(0.0),
        }
    }

    /// `k = ∫₀¹ p²(s) ds`.
    pub fn fill(self) -> f64 {
        match self {
            Shape::Ellipsoid => 2.0 / 3.0,
            Shape::Spindle => 4.0 / 5.0,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Shape::Ellipsoid => "ellipsoid",
            Shape::Spindle => "spindle",
        }
    }
}

/// A point carried by a joint, given at rest (bind space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    pub joint: usize,
    pub point: Vec3,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Muscle {
    pub name: String,
    pub origin: Attachment,
    pub insertion: Attachment,
    /// The belly's radius at rest.
    pub radius: f32,
    pub shape: Shape,
    /// How far outside the rest muscle the skin still feels it.
    pub falloff: f32,
}

/// A muscle in one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosedMuscle {
    pub origin: Vec3,
    pub insertion: Vec3,
    /// The belly radius that keeps the rest volume at this length.
    pub radius: f32,
}

impl Muscle {
    pub fn rest_length(&self) -> f32 {
        (self.insertion.point - self.origin.point).length()
    }

    /// `π R² L k`.
    pub fn rest_volume(&self) -> f64 {
        let r = self.radius as f64;
        std::f64::consts::PI * r * r * self.rest_length() as f64 * self.shape.fill()
    }

    /// Where the palette puts it, and its radius there.
    pub fn posed(&self, palette: &[Mat4]) -> PosedMuscle {
        let o = palette[self.origin.joint].transform_point3(self.origin.point);
        let i = palette[self.insertion.joint].transform_point3(self.insertion.point);
        let l = (i - o).length().max(1e-12);
        PosedMuscle {
            origin: o,
            insertion: i,
            radius: self.radius * (self.rest_length() / l).sqrt(),
        }
    }

    /// The muscle's surface as a closed triangle mesh (`rings` along, `sides`
    /// around), in the pose of `palette`: for pictures and for measuring its volume.
    pub fn surface(&self, palette: &[Mat4], rings: usize, sides: usize) -> Mesh {
        let p = self.posed(palette);
        let axis = p.insertion - p.origin;
        let d = axis.normalize_or(Vec3::Y);
        let u = d.any_orthonormal_vector();
        let w = d.cross(u);
        let mut positions = vec![p.origin];
        for k in 1..rings {
            let s = k as f32 / rings as f32;
            let r = p.radius * self.shape.p2(s).sqrt();
            let c = p.origin + axis * s;
            for j in 0..sides {
                let a = std::f32::consts::TAU * j as f32 / sides as f32;
                positions.push(c + (u * a.cos() + w * a.sin()) * r);
            }
        }
        positions.push(p.insertion);
        let last = positions.len() as u32 - 1;
        let ring = |k: usize, j: usize| 1 + (k * sides + j % sides) as u32;
        let mut indices = Vec::new();
        for j in 0..sides {
            indices.extend([0, ring(0, j + 1), ring(0, j)]);
            indices.extend([last, ring(rings - 2, j), ring(rings - 2, j + 1)]);
        }
        for k in 0..rings - 2 {
            for j in 0..sides {
                let (a, b, c, e) = (
                    ring(k, j),
                    ring(k, j + 1),
                    ring(k + 1, j),
                    ring(k + 1, j + 1),
                );
                indices.extend([a, b, e, a, e, c]);
            }
        }
        Mesh {
            positions,
            indices,
            ..Default::default()
        }
    }
}

/// A set of muscles bound to a mesh: for every vertex near a muscle, where along it
/// and how far outside it the vertex lies at rest.
#[derive(Debug, Clone)]
pub struct Muscles {
    pub muscles: Vec<Muscle>,
    /// (vertex, muscle, s₀, f(g₀)) for every vertex a muscle moves.
    bound: Vec<(u32, u32, f32, f32)>,
}

impl Muscles {
    /// Binds `muscles` to the rest positions of a mesh.
    pub fn new(muscles: Vec<Muscle>, rest: &[Vec3], joints: usize) -> Result<Muscles, DeformError> {
        for m in &muscles {
            let bad = |what: &str| DeformError::Fit(format!("muscle {:?}: {what}", m.name));
            if m.origin.joint >= joints || m.insertion.joint >= joints {
                return Err(bad(&format!("a joint beyond the skeleton's {joints}")));
            }
            let sized =
                m.radius > 0.0 && m.radius.is_finite() && m.falloff > 0.0 && m.falloff.is_finite();
            if !sized {
                return Err(bad("radius and falloff must be positive"));
            }
            if !(m.rest_length() > 0.0 && m.rest_length().is_finite()) {
                return Err(bad("origin and insertion must differ"));
            }
        }
        let mut bound = Vec::new();
        for (k, m) in muscles.iter().enumerate() {
            let (o, i) = (m.origin.point, m.insertion.point);
            let axis = i - o;
            let l2 = axis.length_squared();
            for (v, x) in rest.iter().enumerate() {
                let s = (*x - o).dot(axis) / l2;
                if !(s > 0.0 && s < 1.0) {
                    continue;
                }
                let rho = (*x - (o + axis * s)).length();
                let gap = rho - m.radius * m.shape.p2(s).sqrt();
                let t = (gap / m.falloff).clamp(0.0, 1.0);
                let f = 1.0 - t * t * (3.0 - 2.0 * t);
                if f > 0.0 {
                    bound.push((v as u32, k as u32, s, f));
                }
            }
        }
        Ok(Muscles { muscles, bound })
    }

    /// How many (vertex, muscle) pairs move skin.
    pub fn bound(&self) -> usize {
        self.bound.len()
    }

    /// Pushes skinned `positions` out along their skinned `normals` where the
    /// muscles of the pose of `palette` have grown beyond their rest size.
    pub fn apply(
        &self,
        palette: &[Mat4],
        positions: &mut [Vec3],
        normals: &[Vec3],
    ) -> Result<(), DeformError> {
        if normals.len() != positions.len() {
            return Err(DeformError::Length {
                what: "normals",
                expected: positions.len(),
                found: normals.len(),
            });
        }
        let joints = self
            .muscles
            .iter()
            .map(|m| m.origin.joint.max(m.insertion.joint))
            .max();
        if let Some(j) = joints {
            if j >= palette.len() {
                return Err(DeformError::Length {
                    what: "palette",
                    expected: j + 1,
                    found: palette.len(),
                });
            }
        }
        if let Some(&(v, ..)) = self.bound.iter().max_by_key(|b| b.0) {
            if v as usize >= positions.len() {
                return Err(DeformError::Length {
                    what: "positions",
                    expected: v as usize + 1,
                    found: positions.len(),
                });
            }
        }
        // The bindings are grouped by muscle (made muscle after muscle): each muscle's
        // growth factor r / r₀ − 1 is computed once, when its group starts, so that
        // a frame allocates nothing.
        let (mut current, mut g) = (u32::MAX, 0.0f32);
        for &(v, k, s, f) in &self.bound {
            let m = &self.muscles[k as usize];
            if k != current {
                (current, g) = (k, m.posed(palette).radius / m.radius - 1.0);
            }
            if g > 0.0 {
                let rise = g * m.radius * m.shape.p2(s).sqrt() * f;
                positions[v as usize] += normals[v as usize] * rise;
            }
        }
        Ok(())
    }

    /// The muscles as JSON: names, shapes, radii, falloffs, and each attachment as
    /// its joint's name and its rest point.
    pub fn to_json(&self, skeleton: &Skeleton) -> Value {
        let names = skeleton.names();
        let at = |a: &Attachment| json!({"joint": names[a.joint], "point": [a.point.x, a.point.y, a.point.z]});
        json!({
            "muscles": self.muscles.iter().map(|m| json!({
                "name": m.name,
                "shape": m.shape.name(),
                "radius": m.radius,
                "falloff": m.falloff,
                "origin": at(&m.origin),
                "insertion": at(&m.insertion),
            })).collect::<Vec<_>>()
        })
    }

    /// Muscles read back from [`Muscles::to_json`]'s form (joints by name).
    pub fn from_json(text: &str, skeleton: &Skeleton) -> Result<Vec<Muscle>, String> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| format!("line {}, column {}: {e}", e.line(), e.column()))?;
        let list = v
            .get("muscles")
            .and_then(Value::as_array)
            .ok_or("expected an object with a list \"muscles\"")?;
        let mut out = Vec::new();
        for (k, m) in list.iter().enumerate() {
            let here = |what: &str| format!("muscle {k}: {what}");
            let num = |key: &str| {
                m.get(key)
                    .and_then(Value::as_f64)
                    .map(|x| x as f32)
                    .ok_or_else(|| here(&format!("expected a number \"{key}\"")))
            };
            let at = |key: &str| -> Result<Attachment, String> {
                let a = m.get(key).ok_or_else(|| here(&format!("no \"{key}\"")))?;
                let name = a
                    .get("joint")
                    .and_then(Value::as_str)
                    .ok_or_else(|| here(&format!("{key}: expected a joint name")))?;
                let joint = skeleton
                    .find(name)
                    .ok_or_else(|| here(&format!("{key}: no joint {name:?} in the skeleton")))?;
                let p: Vec<f32> = a
                    .get("point")
                    .and_then(Value::as_array)
                    .map(|p| {
                        p.iter()
                            .filter_map(Value::as_f64)
                            .map(|x| x as f32)
                            .collect()
                    })
                    .unwrap_or_default();
                if p.len() != 3 {
                    return Err(here(&format!("{key}: expected \"point\": [x, y, z]")));
                }
                Ok(Attachment {
                    joint,
                    point: Vec3::new(p[0], p[1], p[2]),
                })
            };
            let shape = match m
                .get("shape")
                .and_then(Value::as_str)
                .unwrap_or("ellipsoid")
            {
                "ellipsoid" => Shape::Ellipsoid,
                "spindle" => Shape::Spindle,
                s => return Err(here(&format!("shape {s:?}: ellipsoid or spindle"))),
            };
            out.push(Muscle {
                name: m
                    .get("name")
                    .and_then(Value::as_str)
                    .unwrap_or("muscle")
                    .to_string(),
                origin: at("origin")?,
                insertion: at("insertion")?,
                radius: num("radius")?,
                shape,
                falloff: num("falloff")?,
            });
        }
        Ok(out)
    }
}

/// Where each humanoid muscle runs: its name, the template joint it starts on and
/// how far along that joint's bone (0 at the joint, 1 at its child), the same for
/// its end, which side of the limb it lies on (front, back, out: relative to the
/// character, +Z its front), its shape.
const PLAN: &[(&str, &str, f32, &str, f32, Side, Shape)] = &[
    (
        "biceps",
        "Arm",
        0.15,
        "ForeArm",
        0.12,
        Side::Front,
        Shape::Spindle,
    ),
    (
        "triceps",
        "Arm",
        0.12,
        "ForeArm",
        0.05,
        Side::Back,
        Shape::Spindle,
    ),
    (
        "forearm",
        "ForeArm",
        0.1,
        "ForeArm",
        0.7,
        Side::Front,
        Shape::Spindle,
    ),
    (
        "deltoid",
        "Shoulder",
        0.75,
        "Arm",
        0.4,
        Side::Out,
        Shape::Ellipsoid,
    ),
    (
        "pectoral",
        "Shoulder",
        0.2,
        "Arm",
        0.15,
        Side::Front,
        Shape::Ellipsoid,
    ),
    (
        "glute",
        "UpLeg",
        -0.1,
        "UpLeg",
        0.25,
        Side::Back,
        Shape::Ellipsoid,
    ),
    (
        "quadriceps",
        "UpLeg",
        0.12,
        "Leg",
        0.04,
        Side::Front,
        Shape::Spindle,
    ),
    (
        "hamstrings",
        "UpLeg",
        0.15,
        "Leg",
        0.1,
        Side::Back,
        Shape::Spindle,
    ),
    ("calf", "Leg", 0.1, "Leg", 0.6, Side::Back, Shape::Spindle),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Front,
    Back,
    Out,
}

/// Muscles for a humanoid: [`PLAN`]'s on each side whose joints the skeleton has
/// (by role), placed on the rest pose `joints` (bind space positions), sized from
/// the mesh: each limb's radius is the median distance from its bone of the
/// vertices it carries most; a muscle's belly is 0.45 of it, set 0.35 of it toward
/// its side. `front` is the character's facing (+Z for osteon's convention).
pub fn humanoid_muscles(
    skeleton: &Skeleton,
    joints: &[Vec3],
    mesh: &Mesh,
    weights: &SkinWeights,
    front: Vec3,
) -> Result<Vec<Muscle>, DeformError> {
    let n = skeleton.len();
    if joints.len() != n {
        return Err(DeformError::Length {
            what: "joint positions",
            expected: n,
            found: joints.len(),
        });
    }
    let by_role = |role: &str| {
        (0..n).find(|&j| crate::skeletonize::humanoid::role_of(&skeleton.names()[j]) == Some(role))
    };
    // A joint's bone: from it to its first child (or on along its parent's line).
    let child = |j: usize| skeleton.children(j).next();
    let radius = limb_radii(skeleton, joints, mesh, weights);
    let front = front.normalize_or(Vec3::Z);
    let mut out = Vec::new();
    for side in ["Left", "Right"] {
        for &(name, a, ta, b, tb, place, shape) in PLAN {
            let (Some(ja), Some(jb)) = (
                by_role(&format!("{side}{a}")),
                by_role(&format!("{side}{b}")),
            ) else {
                continue;
            };
            let along = |j: usize, t: f32| {
                let end = child(j).map_or(joints[j], |c| joints[c]);
                joints[j] + (end - joints[j]) * t
            };
            let (pa, pb) = (along(ja, ta), along(jb, tb));
            let axis = (pb - pa).normalize_or(Vec3::Y);
            // Outward: away from the body's middle line, across the limb.
            let centre = by_role("Hips").map_or(Vec3::ZERO, |h| joints[h]);
            let mid = (pa + pb) * 0.5;
            let mut out_dir = mid - centre;
            out_dir -= front * out_dir.dot(front);
            let dir = match place {
                Side::Front => front,
                Side::Back => -front,
                Side::Out => out_dir.normalize_or(Vec3::Y),
            };
            let dir = (dir - axis * dir.dot(axis)).normalize_or(dir);
            let limb = radius[jb].max(radius[ja]).max(1e-6);
            let shift = dir * (0.35 * limb);
            out.push(Muscle {
                name: format!("{name}_{}", if side == "Left" { "l" } else { "r" }),
                origin: Attachment {
                    joint: ja,
                    point: pa + shift,
                },
                insertion: Attachment {
                    joint: jb,
                    point: pb + shift,
                },
                radius: 0.45 * limb,
                shape,
                falloff: 0.5 * limb,
            });
        }
    }
    Ok(out)
}

/// Per joint the median distance from its bone of the vertices it carries most (0
/// for a joint that carries none).
fn limb_radii(
    skeleton: &Skeleton,
    joints: &[Vec3],
    mesh: &Mesh,
    weights: &SkinWeights,
) -> Vec<f32> {
    let n = skeleton.len();
    let mut dist: Vec<Vec<f32>> = vec![Vec::new(); n];
    for (v, p) in mesh
        .positions
        .iter()
        .enumerate()
        .take(weights.num_vertices())
    {
        let Some((j, _)) = weights.vertex(v).max_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        let a = joints[j];
        let b = skeleton.children(j).next().map_or(a, |c| joints[c]);
        let ab = b - a;
        let t = ((*p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
        dist[j].push((*p - (a + ab * t)).length());
    }
    dist.into_iter()
        .map(|mut d| {
            if d.is_empty() {
                return 0.0;
            }
            let m = d.len() / 2;
            *d.select_nth_unstable_by(m, f32::total_cmp).1
        })
        .collect()
}
