//! A mesh cut by a plane: the loops where the plane crosses the surface, and the
//! centre of the one around a limb.
//!
//! Each triangle with vertices on both sides of the plane `(p - o)·n = 0` crosses it
//! along one segment between two of its edges, at `p_a + (p_b - p_a) s_a / (s_a - s_b)`
//! with `s = (p - o)·n` (a vertex on the plane counts as above it, so that a triangle
//! crosses along exactly two edges or none). Segments that share an edge (its two
//! welded ends: seams split a mesh's vertices) are one loop. A loop's centre is its
//! segments' midpoints weighted by their lengths: the centroid of the loop as a wire,
//! which for a limb's round or oval section is its axis point.
//!
//! Why: the curve skeleton's nodes drift toward a limb's mass (a shin's nodes toward
//! the foot, a thigh's toward the crotch where the legs' curves meet); the centre of
//! the limb's own section does not.

use crate::mesh::Mesh;
use glam::{DMat3, DVec3};
use std::collections::HashMap;

/// A mesh ready to be cut: its positions in the caller's frame, welded.
pub struct Sections {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    weld: Vec<u32>,
}

/// The loop of a cut nearest a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    /// The loop's centre (see the module comment).
    pub centre: DVec3,
    /// The mean distance of the loop from its centre: a round section's radius.
    pub radius: f64,
    /// The loop's greatest distance from its centre.
    pub reach: f64,
}

impl Sections {
    /// `mesh` with its positions taken through `frame` (the fit's canonical axes).
    pub fn new(mesh: &Mesh, frame: &DMat3) -> Sections {
        let (weld, _) = mesh.weld(1e-6);
        Sections {
            positions: mesh
                .positions
                .iter()
                .map(|p| *frame * p.as_dvec3())
                .collect(),
            triangles: mesh.triangles().collect(),
            weld,
        }
    }

    /// The mesh's positions, in the frame given.
    pub fn points(&self) -> &[DVec3] {
        &self.positions
    }

    /// [`Sections::cut`] by the horizontal plane at height `y` (the frame's y axis up).
    pub fn level(&self, y: f64, near: DVec3, within: f64) -> Option<Cut> {
        self.cut(DVec3::new(0.0, y, 0.0), DVec3::Y, near, within)
    }

    /// The loop of the cut by the plane through `origin` with normal `normal` whose
    /// nearest point is nearest `near`; `None` when the plane misses the mesh or that
    /// loop's nearest point is farther than `within` from `near`.
    pub fn cut(&self, origin: DVec3, normal: DVec3, near: DVec3, within: f64) -> Option<Cut> {
        let side: Vec<f64> = self
            .positions
            .iter()
            .map(|p| (*p - origin).dot(normal))
            .collect();
        // Each crossing triangle's segment, and the welded edges it joins.
        let mut ends: HashMap<(u32, u32), usize> = HashMap::new();
        let mut parent: Vec<usize> = Vec::new();
        let mut segments: Vec<(DVec3, DVec3, usize)> = Vec::new();
        for t in &self.triangles {
            let mut found = [(DVec3::ZERO, 0usize); 2];
            let mut k = 0;
            for e in 0..3 {
                let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
                let (sa, sb) = (side[a], side[b]);
                if (sa < 0.0) == (sb < 0.0) || k == 2 {
                    continue;
                }
                let p =
                    self.positions[a] + (self.positions[b] - self.positions[a]) * (sa / (sa - sb));
                let (wa, wb) = (self.weld[a], self.weld[b]);
                let key = (wa.min(wb), wa.max(wb));
                let next = ends.len();
                let id = *ends.entry(key).or_insert_with(|| {
                    parent.push(next);
                    next
                });
                found[k] = (p, id);
                k += 1;
            }
            if k == 2 {
                union(&mut parent, found[0].1, found[1].1);
                segments.push((found[0].0, found[1].0, found[0].1));
            }
        }
        // The loop with the point nearest `near`.
        let distance = |a: DVec3, b: DVec3| {
            let ab = b - a;
            let u = ((near - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            near.distance(a + ab * u)
        };
        let (nearest, gap) = segments
            .iter()
            .map(|&(a, b, id)| (id, distance(a, b)))
            .min_by(|x, y| x.1.total_cmp(&y.1))?;
        if gap > within {
            return None;
        }
        let root = find(&mut parent, nearest);
        let mine: Vec<(DVec3, DVec3)> = segments
            .iter()
            .filter(|s| find(&mut parent, s.2) == root)
            .map(|&(a, b, _)| (a, b))
            .collect();
        let length: f64 = mine.iter().map(|(a, b)| a.distance(*b)).sum();
        if length <= 0.0 {
            return None;
        }
        let centre = mine
            .iter()
            .map(|(a, b)| (*a + *b) * 0.5 * a.distance(*b))
            .sum::<DVec3>()
            / length;
        let radius = mine
            .iter()
            .map(|(a, b)| ((*a + *b) * 0.5).distance(centre) * a.distance(*b))
            .sum::<f64>()
            / length;
        let reach = mine
            .iter()
            .flat_map(|(a, b)| [a.distance(centre), b.distance(centre)])
            .fold(0.0, f64::max);
        Some(Cut {
            centre,
            radius,
            reach,
        })
    }
}

impl Sections {
    /// A limb's axis, followed from `from` (inside it) along `dir`: each next plane a
    /// `step` on along the axis found so far, perpendicular to it, and its loop's
    /// centre the next axis point (the direction turning halfway toward the last
    /// two centres' each time). Stops at the limb's tip (the plane's nearest loop
    /// farther than the last loop's reach from the axis), where the loop grows past
    /// `merged` times the first loop's reach (the limb joins something wider: an arm
    /// the chest), or after `most` steps. The loops in order from `from` (`from`'s
    /// own first).
    pub fn follow(&self, from: DVec3, dir: DVec3, step: f64, merged: f64, most: usize) -> Vec<Cut> {
        let mut out: Vec<Cut> = Vec::new();
        let (mut p, mut d) = (from, dir.normalize_or_zero());
        if d == DVec3::ZERO {
            return out;
        }
        for _ in 0..most {
            // The next loop near the last one's reach: a wider one may follow (a
            // forearm into the upper arm) up to the `merged` factor, another limb not.
            let within = out.last().map_or(f64::INFINITY, |c| merged * c.reach);
            let Some(c) = self.cut(p, d, p, within) else {
                break;
            };
            if out.first().is_some_and(|f| c.reach > merged * f.reach) {
                break;
            }
            if let Some(last) = out.last() {
                if let Some(nd) = (c.centre - last.centre).try_normalize() {
                    if nd.dot(d) > 0.0 {
                        d = (d + nd).normalize();
                    }
                }
            }
            p = c.centre + d * step;
            out.push(c);
        }
        out
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb)] = ra.min(rb);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A closed cylinder of radius `r` around the segment from `a` to `b` (`n` sides,
    /// `rings` rings, capped).
    fn cylinder(a: Vec3, b: Vec3, r: f32, n: usize, rings: usize) -> Mesh {
        let axis = (b - a).normalize();
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let mut pos = Vec::new();
        for k in 0..=rings {
            let c = a.lerp(b, k as f32 / rings as f32);
            for i in 0..n {
                let t = std::f32::consts::TAU * i as f32 / n as f32;
                pos.push(c + (u * t.cos() + v * t.sin()) * r);
            }
        }
        let (ca, cb) = (pos.len() as u32, pos.len() as u32 + 1);
        pos.push(a);
        pos.push(b);
        let mut idx = Vec::new();
        for k in 0..rings {
            for i in 0..n {
                let (i0, i1) = ((k * n + i) as u32, (k * n + (i + 1) % n) as u32);
                let (j0, j1) = (i0 + n as u32, i1 + n as u32);
                idx.extend([i0, i1, j1, i0, j1, j0]);
            }
        }
        for i in 0..n {
            let (i0, i1) = (i as u32, ((i + 1) % n) as u32);
            idx.extend([ca, i1, i0]);
            let top = (rings * n) as u32;
            idx.extend([cb, top + i0, top + i1]);
        }
        Mesh::new(pos, idx).unwrap()
    }

    /// A closed surface of revolution about the x axis through rings `(x, r)`
    /// (`n` sides, capped at both ends).
    fn revolution(rings: &[(f32, f32)], n: usize) -> Mesh {
        let mut pos = Vec::new();
        for &(x, r) in rings {
            for i in 0..n {
                let t = std::f32::consts::TAU * i as f32 / n as f32;
                pos.push(Vec3::new(x, r * t.cos(), r * t.sin()));
            }
        }
        let (ca, cb) = (pos.len() as u32, pos.len() as u32 + 1);
        pos.push(Vec3::new(rings[0].0, 0.0, 0.0));
        pos.push(Vec3::new(rings[rings.len() - 1].0, 0.0, 0.0));
        let mut idx = Vec::new();
        for k in 0..rings.len() - 1 {
            for i in 0..n {
                let (i0, i1) = ((k * n + i) as u32, (k * n + (i + 1) % n) as u32);
                let (j0, j1) = (i0 + n as u32, i1 + n as u32);
                idx.extend([i0, i1, j1, i0, j1, j0]);
            }
        }
        let top = ((rings.len() - 1) * n) as u32;
        for i in 0..n as u32 {
            let i1 = (i + 1) % n as u32;
            idx.extend([ca, i1, i, cb, top + i, top + i1]);
        }
        Mesh::new(pos, idx).unwrap()
    }

    #[test]
    fn a_limb_is_followed_to_its_tip_and_to_where_it_widens() {
        // A thin arm (radius 0.2 from x = 0.5 to 3) out of a wide chest (radius 1 to
        // x = 0), a cone between: followed from x = 2 out along a tilted first
        // direction, the centres come onto the axis and end at the tip; in, they stop
        // where the section is 1.8 times the first one's reach (r = 0.36, at x = 0.4).
        let mut rings = vec![(-2.0, 1.0), (0.0, 1.0)];
        rings.extend((1..=60).map(|k| {
            let x = 0.5 + 2.5 * k as f32 / 60.0;
            (x, 0.2)
        }));
        rings.insert(2, (0.5, 0.2));
        rings.insert(2, (0.25, 0.6));
        let m = revolution(&rings, 32);
        let s = Sections::new(&m, &DMat3::IDENTITY);
        let from = DVec3::new(2.0, 0.05, 0.0);
        let out = s.follow(from, DVec3::new(1.0, 0.3, 0.0), 0.05, 1.8, 500);
        let last = out.last().unwrap();
        assert!(last.centre.x > 2.9 && last.centre.x <= 3.0, "{last:?}");
        for c in &out[3..] {
            assert!(c.centre.y.abs() < 0.01 && c.centre.z.abs() < 0.01, "{c:?}");
        }
        let inward = s.follow(from, -DVec3::X, 0.05, 1.8, 500);
        let end = inward.last().unwrap();
        // The cone's radius reaches 0.36 at x = 0.4 (0.2 at 0.5, 0.6 at 0.25).
        assert!(end.centre.x > 0.38 && end.centre.x < 0.5, "{end:?}");
        assert!(inward.iter().all(|c| c.reach < 1.8 * 0.2 + 1e-3));
    }

    #[test]
    fn a_forearm_is_followed_into_its_wider_upper_arm() {
        // A forearm (radius 0.2, x 2 to 4) out of an upper arm a third wider (0.27,
        // x 0.5 to 2) out of a chest (radius 1): followed in from x = 3, the sections
        // go on through the elbow's step (a wider loop than the last one) and stop at
        // the chest, not at the elbow.
        let mut rings = vec![(-2.0, 1.0), (0.0, 1.0), (0.25, 0.6)];
        rings.extend((0..=30).map(|k| (0.5 + 1.5 * k as f32 / 30.0, 0.27)));
        rings.extend((1..=40).map(|k| (2.0 + 2.0 * k as f32 / 40.0, 0.2)));
        let m = revolution(&rings, 32);
        let s = Sections::new(&m, &DMat3::IDENTITY);
        let inward = s.follow(DVec3::new(3.0, 0.0, 0.0), -DVec3::X, 0.05, 1.8, 500);
        let end = inward.last().unwrap();
        assert!(end.centre.x < 0.6, "stopped at {end:?}");
        assert!(inward.iter().any(|c| (c.radius - 0.27).abs() < 0.01));
    }

    fn joined(a: Mesh, b: Mesh) -> Mesh {
        let offset = a.positions.len() as u32;
        let mut pos = a.positions.clone();
        pos.extend(&b.positions);
        let mut idx: Vec<u32> = a.triangles().flatten().collect();
        idx.extend(b.triangles().flatten().map(|i| i + offset));
        Mesh::new(pos, idx).unwrap()
    }

    #[test]
    fn a_slanted_cylinder_is_cut_around_its_axis() {
        // Axis from (0,0,0) to (1,4,0.5): a horizontal cut at height y meets it at
        // t = y / 4; the cut is an ellipse around that point (the wire centroid of a
        // polygon inscribed in an ellipse: its centre, by symmetry).
        let (a, b) = (Vec3::ZERO, Vec3::new(1.0, 4.0, 0.5));
        let m = cylinder(a, b, 0.3, 48, 40);
        let s = Sections::new(&m, &DMat3::IDENTITY);
        for y in [0.7, 1.55, 2.0, 3.3] {
            let axis = a.as_dvec3().lerp(b.as_dvec3(), y / 4.0);
            let c = s.cut(DVec3::new(0.0, y, 0.0), DVec3::Y, axis, 1.0).unwrap();
            assert!(c.centre.distance(axis) < 2e-3, "{y}: {c:?} vs {axis}");
            // A horizontal cut of a tilted round tube is longer than its radius
            // across the tilt, never shorter.
            assert!(c.radius > 0.29 && c.reach < 0.4, "{c:?}");
        }
    }

    #[test]
    fn the_loop_nearest_the_point_is_the_one_measured() {
        // Two upright legs side by side: each cut is its own leg's.
        let left = cylinder(
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 3.0, 0.0),
            0.4,
            32,
            12,
        );
        let right = cylinder(
            Vec3::new(-1.0, 0.0, 0.2),
            Vec3::new(-1.0, 3.0, 0.2),
            0.3,
            32,
            12,
        );
        let m = joined(left, right);
        let s = Sections::new(&m, &DMat3::IDENTITY);
        let o = DVec3::new(0.0, 1.3, 0.0);
        let l = s.cut(o, DVec3::Y, DVec3::new(0.8, 1.3, 0.0), 1.0).unwrap();
        let r = s.cut(o, DVec3::Y, DVec3::new(-0.5, 1.3, 0.0), 1.0).unwrap();
        assert!(l.centre.distance(DVec3::new(1.0, 1.3, 0.0)) < 1e-3, "{l:?}");
        assert!(
            r.centre.distance(DVec3::new(-1.0, 1.3, 0.2)) < 1e-3,
            "{r:?}"
        );
        assert!((l.radius - 0.4).abs() < 0.01 && (r.radius - 0.3).abs() < 0.01);
        // Too far from both, or above them: nothing.
        assert!(s.cut(o, DVec3::Y, DVec3::new(5.0, 1.3, 0.0), 1.0).is_none());
        assert!(s
            .cut(DVec3::new(0.0, 9.0, 0.0), DVec3::Y, DVec3::ZERO, 100.0)
            .is_none());
    }

    #[test]
    fn split_seams_do_not_split_the_loop() {
        // The cylinder with every triangle's vertices its own (as a mesh with flat
        // normals or a texture seam everywhere): welded, still one loop.
        let m = cylinder(Vec3::ZERO, Vec3::new(0.0, 2.0, 0.0), 0.5, 24, 6);
        let pos: Vec<Vec3> = m
            .triangles()
            .flat_map(|t| t.map(|i| m.positions[i as usize]))
            .collect();
        let n = pos.len() as u32;
        let split = Mesh::new(pos, (0..n).collect()).unwrap();
        let s = Sections::new(&split, &DMat3::IDENTITY);
        let c = s
            .cut(
                DVec3::new(0.0, 1.1, 0.0),
                DVec3::Y,
                DVec3::new(0.5, 1.1, 0.0),
                0.1,
            )
            .unwrap();
        assert!(c.centre.distance(DVec3::new(0.0, 1.1, 0.0)) < 1e-3, "{c:?}");
        assert!((c.radius - 0.5).abs() < 0.01, "{c:?}");
    }
}
