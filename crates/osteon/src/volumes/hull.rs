//! The volume of a point set's convex hull, by Quickhull (Barber, Dobkin and
//! Huhdanpaa 1996): start from a tetrahedron of four extreme points, give every
//! other point to one face it lies outside of, then, while a face has points, add its
//! farthest: the faces that point sees go, the horizon (edges between a seen face and
//! an unseen one) is joined to it, and the points of the faces gone are given to the
//! new faces or dropped when inside. The seen faces are found by testing every face
//! (no adjacency to keep consistent under rounding). The volume is the sum of the
//! faces' tetrahedra with an inner point.
//!
//! For the tightness report of the bounding volumes: how much bigger a capsule or a
//! box is than the part's own hull.

use glam::DVec3;
use std::collections::{HashMap, HashSet};

struct Face {
    tri: [usize; 3],
    normal: DVec3,
    offset: f64,
    outside: Vec<usize>,
}

/// The volume of the convex hull of `points` (0 for fewer than four points or a flat
/// set).
pub fn convex_hull_volume(points: &[DVec3]) -> f64 {
    let (lo, hi) = points
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let scale = (hi - lo).max_element();
    if !(scale > 0.0 && scale.is_finite()) {
        return 0.0;
    }
    // Points snapped to a grid of 1e-6 of the set's size and made unique: a vertex
    // seen in many frames of a rigid part is one point, not a cluster whose slivers
    // have normals made of rounding.
    let cell = 1e-6 * scale;
    let mut keys: Vec<[i64; 3]> = points
        .iter()
        .map(|p| {
            let q = ((*p - lo) / cell).round();
            [q.x as i64, q.y as i64, q.z as i64]
        })
        .collect();
    keys.sort_unstable();
    keys.dedup();
    let points: Vec<DVec3> = keys
        .iter()
        .map(|k| lo + DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64) * cell)
        .collect();
    let points = points.as_slice();
    let Some(start) = tetrahedron(points) else {
        return 0.0;
    };
    let eps = 1e-5 * scale;
    let inner = start.iter().map(|&i| points[i]).sum::<DVec3>() / 4.0;
    // A face wound (a, b, c) counter-clockwise seen from outside. New faces take
    // their winding from the horizon edge they stand on, never from a normal that
    // a sliver would compute wrong.
    let make = |a: usize, b: usize, c: usize| {
        let (pa, pb, pc) = (points[a], points[b], points[c]);
        let n = (pb - pa).cross(pc - pa).normalize_or_zero();
        let tri = [a, b, c];
        Face {
            tri,
            normal: n,
            offset: n.dot(pa),
            outside: Vec::new(),
        }
    };
    let [a, b, c, d] = start;
    let outward = |a: usize, b: usize, c: usize| {
        let n = (points[b] - points[a]).cross(points[c] - points[a]);
        if n.dot(points[a] - inner) < 0.0 {
            make(a, c, b)
        } else {
            make(a, b, c)
        }
    };
    let mut faces = vec![
        outward(a, b, c),
        outward(a, b, d),
        outward(a, c, d),
        outward(b, c, d),
    ];
    for p in 0..points.len() {
        if !start.contains(&p) {
            if let Some(f) = faces
                .iter_mut()
                .find(|f| f.normal.dot(points[p]) - f.offset > eps)
            {
                f.outside.push(p);
            }
        }
    }
    // Faces keep their index for life (`alive` says whether they are on the hull);
    // `owner` maps each directed edge of a live face to it.
    let mut alive = vec![true; faces.len()];
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    for (k, f) in faces.iter().enumerate() {
        let [x, y, z] = f.tri;
        owner.extend([((x, y), k), ((y, z), k), ((z, x), k)]);
    }
    let mut pending: Vec<usize> = (0..faces.len()).collect();
    let mut seen: Vec<usize> = Vec::new();
    let mut edges: HashSet<(usize, usize)> = HashSet::new();
    let mut orphans: Vec<usize> = Vec::new();
    while let Some(f) = pending.pop() {
        if !alive[f] || faces[f].outside.is_empty() {
            continue;
        }
        let eye = *faces[f]
            .outside
            .iter()
            .max_by(|&&x, &&y| {
                let h = |q: usize| faces[f].normal.dot(points[q]);
                h(x).total_cmp(&h(y))
            })
            .expect("outside points");
        let pe = points[eye];
        // The faces it sees, grown from its own face across edges: a connected
        // region, whose border is one loop even where rounding would make a face
        // between two seen ones look unseen.
        seen.clear();
        seen.push(f);
        alive[f] = false;
        let mut next = 0;
        while next < seen.len() {
            let [x, y, z] = faces[seen[next]].tri;
            next += 1;
            for (p, q) in [(x, y), (y, z), (z, x)] {
                if let Some(&n) = owner.get(&(q, p)) {
                    if alive[n] && faces[n].normal.dot(pe) - faces[n].offset > eps {
                        alive[n] = false;
                        seen.push(n);
                    }
                }
            }
        }
        edges.clear();
        orphans.clear();
        for &k in &seen {
            let [x, y, z] = faces[k].tri;
            edges.extend([(x, y), (y, z), (z, x)]);
            orphans.extend(faces[k].outside.drain(..).filter(|&q| q != eye));
        }
        for e in &edges {
            owner.remove(e);
        }
        let first = faces.len();
        for &(x, y) in edges.iter() {
            if !edges.contains(&(y, x)) {
                let k = faces.len();
                faces.push(make(x, y, eye));
                alive.push(true);
                owner.extend([((x, y), k), ((y, eye), k), ((eye, x), k)]);
            }
        }
        for &q in &orphans {
            if let Some(f) = faces[first..]
                .iter_mut()
                .find(|f| f.normal.dot(points[q]) - f.offset > eps)
            {
                f.outside.push(q);
            }
        }
        pending.extend(first..faces.len());
    }
    faces
        .iter()
        .zip(&alive)
        .filter(|(_, &a)| a)
        .map(|(f, _)| {
            let t = f.tri;
            let (pa, pb, pc) = (
                points[t[0]] - inner,
                points[t[1]] - inner,
                points[t[2]] - inner,
            );
            pa.dot(pb.cross(pc)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

/// Four points spanning a tetrahedron of real volume: the extremes along x, the one
/// farthest from their line, the one farthest from that plane.
fn tetrahedron(points: &[DVec3]) -> Option<[usize; 4]> {
    if points.len() < 4 {
        return None;
    }
    let by = |f: &dyn Fn(&DVec3) -> f64| {
        (0..points.len())
            .max_by(|&i, &j| f(&points[i]).total_cmp(&f(&points[j])))
            .expect("points")
    };
    let a = by(&|p| -p.x);
    let b = by(&|p| (*p - points[a]).length_squared());
    let ab = points[b] - points[a];
    if ab.length_squared() == 0.0 {
        return None;
    }
    let c = by(&|p| ab.cross(*p - points[a]).length_squared());
    let n = ab.cross(points[c] - points[a]);
    let d = by(&|p| n.dot(*p - points[a]).abs());
    let size = ab.length();
    let flat = n.dot(points[d] - points[a]).abs() <= 1e-12 * size * size * size;
    (!flat && n.length_squared() > 0.0).then_some([a, b, c, d])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_and_sphere_points() {
        // The unit cube's corners with points inside: volume 1.
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push(DVec3::new(
                (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        for i in 0..100 {
            let t = i as f64 / 100.0;
            pts.push(DVec3::new(t, (t * 7.0).fract(), (t * 13.0).fract()));
        }
        assert!((convex_hull_volume(&pts) - 1.0).abs() < 1e-12);
        // Points on a sphere: the hull's volume approaches 4/3 π from below.
        let mut s = Vec::new();
        let n = 4000;
        for i in 0..n {
            // Fibonacci sphere.
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            s.push(DVec3::new(r * phi.cos(), r * phi.sin(), z));
        }
        let v = convex_hull_volume(&s);
        let ball = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(v < ball && v > 0.995 * ball, "{v} against {ball}");
        // Flat sets have none.
        let flat: Vec<DVec3> = (0..10)
            .map(|i| DVec3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        assert_eq!(convex_hull_volume(&flat), 0.0);
    }
}
