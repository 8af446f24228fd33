//! A bounding volume tree over a mesh's triangles (axis-aligned boxes, split at the
//! median of the longest axis) for segment queries: does a segment from a vertex to a
//! bone cross the surface? (Named `aabb_tree` so as not to be confused with the BVH
//! motion format.)

use crate::mesh::Mesh;
use glam::Vec3;

#[derive(Clone, Copy)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: triangles `first..first + count` of `order`; inner: children `first`, `first + 1`.
    first: u32,
    count: u32,
}

pub struct AabbTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
    tris: Vec<[Vec3; 3]>,
    /// Vertex indices of each triangle, to skip the triangles a query starts on.
    corners: Vec<[u32; 3]>,
}

const LEAF: usize = 4;

impl AabbTree {
    pub fn new(mesh: &Mesh) -> AabbTree {
        let corners: Vec<[u32; 3]> = mesh.triangles().collect();
        let tris: Vec<[Vec3; 3]> = corners
            .iter()
            .map(|t| t.map(|i| mesh.positions[i as usize]))
            .collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            first: 0,
            count: 0,
        }];
        // Explicit stack: (node, start, end) of order.
        let mut stack = vec![(0usize, 0usize, order.len())];
        while let Some((n, a, b)) = stack.pop() {
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            for &t in &order[a..b] {
                for p in tris[t as usize] {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
            nodes[n].lo = lo;
            nodes[n].hi = hi;
            if b - a <= LEAF {
                nodes[n].first = a as u32;
                nodes[n].count = (b - a) as u32;
                continue;
            }
            let axis = (hi - lo).max_position();
            let centre = |t: u32| tris[t as usize].iter().map(|p| p[axis]).sum::<f32>();
            let mid = (a + b) / 2;
            order[a..b].select_nth_unstable_by(mid - a, |&x, &y| centre(x).total_cmp(&centre(y)));
            let left = nodes.len();
            nodes.push(Node {
                lo,
                hi,
                first: 0,
                count: 0,
            });
            nodes.push(Node {
                lo,
                hi,
                first: 0,
                count: 0,
            });
            nodes[n].first = left as u32;
            nodes[n].count = 0;
            stack.push((left, a, mid));
            stack.push((left + 1, mid, b));
        }
        AabbTree {
            nodes,
            order,
            tris,
            corners,
        }
    }

    /// Whether the open segment from `a` to `b` crosses a triangle that does not have
    /// `skip` as a corner.
    pub fn segment_hits(&self, a: Vec3, b: Vec3, skip: u32) -> bool {
        if self.tris.is_empty() {
            return false;
        }
        let d = b - a;
        let inv = d.recip();
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            // Slab test over t in [0, 1].
            let t1 = (node.lo - a) * inv;
            let t2 = (node.hi - a) * inv;
            let (tmin, tmax) = (t1.min(t2), t1.max(t2));
            let enter = tmin.max_element().max(0.0);
            let exit = tmax.min_element().min(1.0);
            if enter > exit || enter.is_nan() && !(node.lo.cmple(a).all() && node.hi.cmpge(a).all())
            {
                continue;
            }
            if node.count == 0 {
                stack.push(node.first as usize);
                stack.push(node.first as usize + 1);
                continue;
            }
            for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                if self.corners[t as usize].contains(&skip) {
                    continue;
                }
                if hit(&self.tris[t as usize], a, d) {
                    return true;
                }
            }
        }
        false
    }
}

/// Möller-Trumbore: the segment `a + s d`, `s` in (ε, 1 - ε), through the triangle.
fn hit(t: &[Vec3; 3], a: Vec3, d: Vec3) -> bool {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return false;
    }
    let inv = 1.0 / det;
    let s = a - t[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let k = e2.dot(q) * inv;
    k > 1e-4 && k < 1.0 - 1e-4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_through_a_closed_cylinder() {
        let c = crate::builtin::cylinder(11, 16);
        let tree = AabbTree::new(&c.mesh);
        // From far outside to the axis: crosses the wall.
        assert!(tree.segment_hits(Vec3::new(2.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.0), u32::MAX));
        // Inside, along the axis: nothing.
        assert!(!tree.segment_hits(Vec3::new(0.0, 0.5, 0.0), Vec3::new(0.0, 1.5, 0.0), u32::MAX));
        // From a wall vertex inwards to the axis: its own triangles are skipped.
        let v = c.middle_ring[0];
        let p = c.mesh.positions[v as usize];
        assert!(!tree.segment_hits(p, Vec3::new(0.0, p.y, 0.0), v));
        // Outside, past the cylinder: nothing.
        assert!(!tree.segment_hits(Vec3::new(2.0, 1.0, 0.0), Vec3::new(2.0, 3.0, 1.0), u32::MAX));
    }
}
