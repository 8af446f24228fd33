//! Connectivity surgery and embedding refinement (Au et al. 2008, sections 4.2 and
//! 4.3): the contracted mesh collapsed edge by edge into a 1D graph, each graph node
//! moved back to the centre of the surface region that collapsed into it.
//!
//! Edge `i → j` (i merged into j, which stays where it is) costs
//! `F = w_a F_a + w_b F_b`, the shape cost `F_a = p_jᵀ (Q_i + Q_j) p_j` (the sum of
//! squared distances from p_j to the lines of the edges that met at i and j, with
//! `Q_i = Σ K_ijᵀ K_ij`, `K_ij p = a × p - a × p_i` for the edge's unit direction a,
//! quadrics summed on collapse) and the sampling cost
//! `F_b = |p_i - p_j| Σ_{k ∈ N(i)} |p_i - p_k|`, which keeps the nodes evenly spread;
//! `w_a = 1`, `w_b = 0.1` as in the paper. Only edges that still bound a triangle are
//! collapsed; when no triangle is left the edges that remain are the curve.
//!
//! Refinement: a node moves by the mean, over the vertices it gathered, of each
//! vertex's way back from its contracted to its original place, which puts it at the
//! centre of its band of surface instead of wherever the contraction left it.
//! At an end the region is a cap and the side of the tube next to it, often
//! lopsided: ends lean towards the surface, by up to most of the radius at a flat cap.

use glam::DVec3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A curve skeleton: nodes, the edges between them, and for every vertex of the
/// surface the node it collapsed into.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CurveGraph {
    pub nodes: Vec<DVec3>,
    pub edges: Vec<(u32, u32)>,
    /// Per surface vertex, its node.
    pub region: Vec<u32>,
    /// Per node: the mean distance from it to the original vertices of its region
    /// (the local thickness of the shape).
    pub radius: Vec<f64>,
}

/// A 4x4 symmetric quadric in homogeneous coordinates, upper triangle row by row.
#[derive(Clone, Copy, Default)]
struct Quadric([f64; 10]);

impl Quadric {
    /// `K^T K` for the edge from `p` along unit `a`: the squared distance to its line.
    fn of_edge(p: DVec3, a: DVec3) -> Quadric {
        let b = a.cross(p);
        // K = [[0, -az, ay, -bx], [az, 0, -ax, -by], [-ay, ax, 0, -bz]]
        let k = [
            [0.0, -a.z, a.y, -b.x],
            [a.z, 0.0, -a.x, -b.y],
            [-a.y, a.x, 0.0, -b.z],
        ];
        let mut q = [0.0; 10];
        let mut t = 0;
        for r in 0..4 {
            for c in r..4 {
                q[t] = (0..3).map(|i| k[i][r] * k[i][c]).sum();
                t += 1;
            }
        }
        Quadric(q)
    }

    fn add(&mut self, o: &Quadric) {
        for (a, b) in self.0.iter_mut().zip(&o.0) {
            *a += b;
        }
    }

    fn eval(&self, o: &Quadric, p: DVec3) -> f64 {
        let v = [p.x, p.y, p.z, 1.0];
        let mut s = 0.0;
        let mut t = 0;
        for r in 0..4 {
            for c in r..4 {
                let q = self.0[t] + o.0[t];
                s += if r == c {
                    q * v[r] * v[r]
                } else {
                    2.0 * q * v[r] * v[c]
                };
                t += 1;
            }
        }
        s
    }
}

#[derive(PartialEq)]
struct Candidate {
    cost: f64,
    from: u32,
    to: u32,
    stamp: (u32, u32),
}

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, o: &Self) -> Ordering {
        // Cheapest first from a max-heap; ties broken by the vertices, for a fixed order.
        o.cost
            .total_cmp(&self.cost)
            .then_with(|| (o.from, o.to).cmp(&(self.from, self.to)))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const W_A: f64 = 1.0;
const W_B: f64 = 0.1;

struct Collapse<'a> {
    pos: &'a [DVec3],
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    vfaces: Vec<Vec<u32>>,
    nbr: Vec<Vec<u32>>,
    q: Vec<Quadric>,
    stamp: Vec<u32>,
    alive: Vec<bool>,
    into: Vec<u32>,
}

impl Collapse<'_> {
    fn has_face(&self, a: u32, b: u32) -> bool {
        self.vfaces[a as usize]
            .iter()
            .any(|&f| self.face_alive[f as usize] && self.faces[f as usize].contains(&b))
    }

    fn cost(&self, i: u32, j: u32) -> f64 {
        let (pi, pj) = (self.pos[i as usize], self.pos[j as usize]);
        let shape = self.q[i as usize].eval(&self.q[j as usize], pj);
        let spread: f64 = self.nbr[i as usize]
            .iter()
            .map(|&k| pi.distance(self.pos[k as usize]))
            .sum();
        W_A * shape + W_B * pi.distance(pj) * spread
    }

    fn push(&self, heap: &mut BinaryHeap<Candidate>, i: u32, j: u32) {
        if self.has_face(i, j) {
            heap.push(Candidate {
                cost: self.cost(i, j),
                from: i,
                to: j,
                stamp: (self.stamp[i as usize], self.stamp[j as usize]),
            });
        }
    }

    /// Merges vertex i into j.
    fn merge(&mut self, i: u32, j: u32) {
        let (iu, ju) = (i as usize, j as usize);
        for f in std::mem::take(&mut self.vfaces[iu]) {
            let fu = f as usize;
            if !self.face_alive[fu] {
                continue;
            }
            if self.faces[fu].contains(&j) {
                self.face_alive[fu] = false;
                continue;
            }
            for v in &mut self.faces[fu] {
                if *v == i {
                    *v = j;
                }
            }
            let mut key = self.faces[fu];
            key.sort_unstable();
            let twin = self.vfaces[ju].iter().any(|&g| {
                let mut k = self.faces[g as usize];
                k.sort_unstable();
                self.face_alive[g as usize] && k == key
            });
            if twin {
                self.face_alive[fu] = false;
            } else {
                self.vfaces[ju].push(f);
            }
        }
        self.vfaces[ju].retain(|&g| self.face_alive[g as usize]);
        for k in std::mem::take(&mut self.nbr[iu]) {
            let ku = k as usize;
            self.nbr[ku].retain(|&x| x != i);
            if k != j {
                if !self.nbr[ku].contains(&j) {
                    self.nbr[ku].push(j);
                }
                if !self.nbr[ju].contains(&k) {
                    self.nbr[ju].push(k);
                }
            }
        }
        let qi = self.q[iu];
        self.q[ju].add(&qi);
        self.alive[iu] = false;
        self.into[iu] = j;
    }
}

/// The curve of a contracted surface `contracted` (same triangles `tris` as the
/// original surface `original`).
pub fn surgery(original: &[DVec3], contracted: &[DVec3], tris: &[[u32; 3]]) -> CurveGraph {
    let n = contracted.len();
    let mut c = Collapse {
        pos: contracted,
        faces: Vec::with_capacity(tris.len()),
        face_alive: Vec::with_capacity(tris.len()),
        vfaces: vec![Vec::new(); n],
        nbr: vec![Vec::new(); n],
        q: vec![Quadric::default(); n],
        stamp: vec![0; n],
        alive: vec![true; n],
        into: (0..n as u32).collect(),
    };
    for &[a, b, d] in tris {
        if a == b || b == d || a == d {
            continue;
        }
        let f = c.faces.len() as u32;
        c.faces.push([a, b, d]);
        c.face_alive.push(true);
        for (x, y) in [(a, b), (b, d), (d, a)] {
            c.vfaces[x as usize].push(f);
            if !c.nbr[x as usize].contains(&y) {
                c.nbr[x as usize].push(y);
                c.nbr[y as usize].push(x);
            }
        }
    }
    for i in 0..n {
        let p = contracted[i];
        for &k in &c.nbr[i] {
            let d = contracted[k as usize] - p;
            let len = d.length();
            if len > 0.0 {
                let q = Quadric::of_edge(p, d / len);
                c.q[i].add(&q);
            }
        }
    }
    let used: Vec<bool> = c.vfaces.iter().map(|f| !f.is_empty()).collect();
    let mut heap = BinaryHeap::new();
    for i in 0..n as u32 {
        for &j in &c.nbr[i as usize] {
            c.push(&mut heap, i, j);
        }
    }
    while let Some(cand) = heap.pop() {
        let (i, j) = (cand.from, cand.to);
        if !c.alive[i as usize]
            || !c.alive[j as usize]
            || cand.stamp != (c.stamp[i as usize], c.stamp[j as usize])
            || !c.has_face(i, j)
        {
            continue;
        }
        c.merge(i, j);
        // Costs that changed: every edge at j (its quadric and neighbours). Edges
        // leaving j's neighbours elsewhere keep their sampling cost from before the
        // merge (their neighbour lists changed by one vertex): re-costing them made
        // the surgery quadratic in the degree, which grows as nodes gather.
        c.stamp[j as usize] += 1;
        let around = c.nbr[j as usize].clone();
        for &k in &around {
            c.push(&mut heap, j, k);
            c.push(&mut heap, k, j);
        }
    }
    // Nodes: the vertices left; each vertex's node by following merges.
    let mut node_of = vec![u32::MAX; n];
    let mut nodes = Vec::new();
    for i in 0..n {
        // A piece that collapsed to one point keeps it as a node without edges.
        if c.alive[i] && used[i] {
            node_of[i] = nodes.len() as u32;
            nodes.push(contracted[i]);
        }
    }
    let region: Vec<u32> = (0..n)
        .map(|i| {
            let mut r = i;
            while c.into[r] as usize != r {
                r = c.into[r] as usize;
            }
            node_of[r]
        })
        .collect();
    let mut edges = Vec::new();
    for i in 0..n {
        if node_of[i] == u32::MAX {
            continue;
        }
        for &k in &c.nbr[i] {
            if (i as u32) < k && node_of[k as usize] != u32::MAX {
                edges.push((node_of[i], node_of[k as usize]));
            }
        }
    }
    // Refinement: each node by the mean way back of its region's vertices.
    let mut shift = vec![DVec3::ZERO; nodes.len()];
    let mut count = vec![0usize; nodes.len()];
    for (v, &r) in region.iter().enumerate() {
        if r != u32::MAX {
            shift[r as usize] += original[v] - contracted[v];
            count[r as usize] += 1;
        }
    }
    for ((p, s), &k) in nodes.iter_mut().zip(&shift).zip(&count) {
        if k > 0 {
            *p += *s / k as f64;
        }
    }
    // Ends reach the surface: an end moves along its last edge to the farthest
    // point of its region that way (a fingertip, a toe), so that a limb's curve is
    // as long as the limb.
    let mut neighbours = vec![Vec::new(); nodes.len()];
    for &(a, b) in &edges {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    // The end itself leans (its region is lopsided), so the way out is the branch's
    // line through the nodes before it, and the end goes on that line.
    let mut reach = vec![0.0f64; nodes.len()];
    let ends: Vec<(usize, usize, DVec3)> = (0..nodes.len())
        .filter(|&e| neighbours[e].len() == 1)
        .map(|e| {
            let q = neighbours[e][0] as usize;
            let (mut prev, mut back) = (e, q);
            for _ in 0..3 {
                if neighbours[back].len() != 2 {
                    break;
                }
                let next = neighbours[back]
                    .iter()
                    .map(|&x| x as usize)
                    .find(|&x| x != prev);
                let Some(next) = next else { break };
                prev = back;
                back = next;
            }
            let d = if back != q {
                (nodes[q] - nodes[back]).normalize_or_zero()
            } else {
                (nodes[e] - nodes[q]).normalize_or_zero()
            };
            (e, q, d)
        })
        .collect();
    let mut end_of = vec![usize::MAX; nodes.len()];
    for (k, &(e, _, _)) in ends.iter().enumerate() {
        end_of[e] = k;
    }
    for (v, &r) in region.iter().enumerate() {
        if r != u32::MAX && end_of[r as usize] != usize::MAX {
            let (e, q, d) = ends[end_of[r as usize]];
            reach[e] = reach[e].max((original[v] - nodes[q]).dot(d));
        }
    }
    for &(e, q, d) in &ends {
        if d != DVec3::ZERO {
            nodes[e] = nodes[q] + d * reach[e].max(0.0);
        }
    }
    let mut radius = vec![0.0f64; nodes.len()];
    for (v, &r) in region.iter().enumerate() {
        if r != u32::MAX {
            radius[r as usize] += original[v].distance(nodes[r as usize]);
        }
    }
    for (r, &k) in radius.iter_mut().zip(&count) {
        *r /= k.max(1) as f64;
    }
    CurveGraph {
        nodes,
        edges,
        region,
        radius,
    }
}
