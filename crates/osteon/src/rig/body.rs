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
//! Meshing: each grid cube is cut into six tetrahedra around its main diagonal (the
//! Kuhn triangulation, the same on both sides of every face), and each tetrahedron
//! crossed by the surface gives one or two triangles on its edges, vertices shared
//! between neighbours by edge. The piecewise linear surface this traces is closed and
//! manifold whatever the shape (no grid value is left at exactly zero), which surface
//! nets and plain marching cubes do not promise where two parts come close.

use crate::mesh::Mesh;
use crate::pose::{forward_kinematics, Pose};
use crate::skeleton::Skeleton;
use glam::{Mat4, Vec3};
use std::collections::HashMap;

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
}

impl Capsule {
    fn distance(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        (p - (self.a + ab * t)).length() - self.r
    }
}

fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// The capsules of the rest pose, in model space.
fn capsules(skeleton: &Skeleton, thickness: f32) -> Result<Vec<Capsule>, BodyError> {
    let mut m = vec![Mat4::IDENTITY; skeleton.len()];
    forward_kinematics(skeleton, Pose::rest(skeleton).as_ref(), &mut m)
        .expect("rest pose matches its skeleton");
    let pos: Vec<Vec3> = m.iter().map(|m| m.w_axis.truncate()).collect();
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
    let caps: Vec<Capsule> = skeleton
        .bones()
        .filter(|&(p, c)| (pos[c] - pos[p]).length() > 1e-4 * size)
        .map(|(p, c)| Capsule {
            a: pos[p],
            b: pos[c],
            r: thickness * size * (0.012 + 0.010 * (1.0 + desc[c] as f32).ln()),
        })
        .collect();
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
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let index = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    let point = |i: usize| {
        origin
            + Vec3::new(
                (i % nx) as f32,
                ((i / nx) % ny) as f32,
                (i / (nx * ny)) as f32,
            ) * cell
    };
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
    for v in &mut sdf {
        // Never exactly on the surface: each tetrahedron then has a clear case.
        *v = if !v.is_finite() {
            3.0 * cell
        } else if *v == 0.0 {
            1e-7 * cell
        } else {
            *v
        };
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    let mut on_edge: HashMap<(usize, usize), u32> = HashMap::new();
    let mut vertex = |a: usize, b: usize, positions: &mut Vec<Vec3>| -> u32 {
        let key = (a.min(b), a.max(b));
        *on_edge.entry(key).or_insert_with(|| {
            let (fa, fb) = (sdf[a], sdf[b]);
            positions.push(point(a).lerp(point(b), fa / (fa - fb)));
            (positions.len() - 1) as u32
        })
    };
    // The six tetrahedra of a cube: corners 0 and 7 and a path along two axes between.
    const AXES: [[usize; 2]; 6] = [[1, 2], [1, 4], [2, 1], [2, 4], [4, 1], [4, 2]];
    for z in 0..nz - 1 {
        for y in 0..ny - 1 {
            for x in 0..nx - 1 {
                let corner = |k: usize| index(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                for [a, b] in AXES {
                    let tet = [corner(0), corner(a), corner(a | b), corner(7)];
                    let inside: Vec<usize> =
                        tet.iter().copied().filter(|&g| sdf[g] < 0.0).collect();
                    let outside: Vec<usize> =
                        tet.iter().copied().filter(|&g| sdf[g] >= 0.0).collect();
                    let tris: Vec<[u32; 3]> = match (inside.len(), outside.len()) {
                        (1, 3) => vec![[
                            vertex(inside[0], outside[0], &mut positions),
                            vertex(inside[0], outside[1], &mut positions),
                            vertex(inside[0], outside[2], &mut positions),
                        ]],
                        (3, 1) => vec![[
                            vertex(outside[0], inside[0], &mut positions),
                            vertex(outside[0], inside[1], &mut positions),
                            vertex(outside[0], inside[2], &mut positions),
                        ]],
                        (2, 2) => {
                            let (p, q, r, t) = (
                                vertex(inside[0], outside[0], &mut positions),
                                vertex(inside[0], outside[1], &mut positions),
                                vertex(inside[1], outside[1], &mut positions),
                                vertex(inside[1], outside[0], &mut positions),
                            );
                            vec![[p, q, r], [p, r, t]]
                        }
                        _ => continue,
                    };
                    // Facing out: towards the outside corners.
                    let out_dir = outside.iter().map(|&g| point(g)).sum::<Vec3>()
                        / outside.len() as f32
                        - inside.iter().map(|&g| point(g)).sum::<Vec3>() / inside.len() as f32;
                    for [i, j, l] in tris {
                        let (pi, pj, pl) = (
                            positions[i as usize],
                            positions[j as usize],
                            positions[l as usize],
                        );
                        if (pj - pi).cross(pl - pi).dot(out_dir) >= 0.0 {
                            indices.extend_from_slice(&[i, j, l]);
                        } else {
                            indices.extend_from_slice(&[i, l, j]);
                        }
                    }
                }
            }
        }
    }
    let mut mesh = Mesh::new(positions, indices).expect("vertices made for every index");
    mesh.compute_normals();
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
