//! From a curve graph to a skeleton: cycles broken (the shortest spanning forest),
//! twigs pruned, joints kept at branch points, ends and bends, one root per piece.
//!
//! Joints along a branch are where the curve bends: the Douglas–Peucker
//! simplification of the branch's polyline at a tolerance relative to the shape's
//! size keeps a node where the curve leaves the chord between its kept neighbours by
//! more than that. The root of a piece is its centre (the middle of its longest
//! path), so that a humanoid's root lands in its trunk, not at a fingertip.

use super::surgery::CurveGraph;
use crate::channels::ChannelLayout;
use crate::math::Axis;
use crate::skeleton::{JointDef, Skeleton};
use glam::{DVec3, Vec3};

/// A curve as a forest: each node's neighbours, cycles removed.
#[derive(Clone, Debug, Default)]
pub struct CurveTree {
    pub nodes: Vec<DVec3>,
    pub radius: Vec<f64>,
    pub adjacency: Vec<Vec<u32>>,
    /// Edges dropped to break cycles (the longest of each cycle).
    pub cycles_broken: usize,
    /// Per node, whether it was pruned as a twig.
    pub removed: Vec<bool>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

impl CurveTree {
    /// The shortest spanning forest of the graph (Kruskal).
    pub fn new(graph: &CurveGraph) -> CurveTree {
        let n = graph.nodes.len();
        let mut edges = graph.edges.clone();
        let len = |e: &(u32, u32)| graph.nodes[e.0 as usize].distance(graph.nodes[e.1 as usize]);
        edges.sort_by(|a, b| len(a).total_cmp(&len(b)).then(a.cmp(b)));
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut adjacency = vec![Vec::new(); n];
        let mut cycles_broken = 0;
        for (a, b) in edges {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra == rb {
                cycles_broken += 1;
                continue;
            }
            parent[ra as usize] = rb;
            adjacency[a as usize].push(b);
            adjacency[b as usize].push(a);
        }
        CurveTree {
            nodes: graph.nodes.clone(),
            radius: graph.radius.clone(),
            adjacency,
            cycles_broken,
            removed: vec![false; n],
        }
    }

    /// Nodes removed as twigs.
    pub fn pruned(&self) -> usize {
        self.removed.iter().filter(|&&r| r).count()
    }

    /// The nodes as points and every edge once (`a < b`): the curve as segments.
    pub fn segments(&self) -> (Vec<Vec3>, Vec<(u32, u32)>) {
        let points = self.nodes.iter().map(|p| p.as_vec3()).collect();
        let segments = self
            .adjacency
            .iter()
            .enumerate()
            .flat_map(|(a, adj)| {
                adj.iter()
                    .filter(move |&&b| (a as u32) < b)
                    .map(move |&b| (a as u32, b))
            })
            .collect();
        (points, segments)
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn degree(&self, i: usize) -> usize {
        self.adjacency[i].len()
    }

    /// Removes leaf branches that end at a branch point (so that a plain chain is never
    /// eaten from its ends) and are shorter than `length` or than `thickness` times the
    /// shape's radius at that branch point (a bump, not a limb), or than `fold` when
    /// they turn back (their tip nearer the nodes' centroid than their branch point:
    /// a spur up a shin from a thick ankle, where the foot's own twigs are short
    /// against the ankle's radius), until none is left.
    pub fn prune(&mut self, length: f64, thickness: f64, fold: f64) {
        let (sum, live) = (0..self.len())
            .filter(|&i| self.degree(i) > 0)
            .fold((DVec3::ZERO, 0usize), |(s, n), i| {
                (s + self.nodes[i], n + 1)
            });
        let centre = sum / live.max(1) as f64;
        // The shortest twig first, then look again: two twigs at one branch point
        // leave the longer one a longer branch once the shorter is gone (a fingertip
        // beside a bump is kept, not eaten twig by twig). Twigs that turn back go
        // before the others, so that the ones going on outward are the last kept.
        loop {
            let shortest = (0..self.len())
                .filter(|&leaf| self.degree(leaf) == 1)
                .filter_map(|leaf| {
                    let path = self.walk_to_branch(leaf);
                    let end = *path.last().expect("a path from a leaf") as usize;
                    let len = self.path_length(&path);
                    let bump = thickness * self.radius[end];
                    let back = self.nodes[leaf].distance(centre) < self.nodes[end].distance(centre);
                    let limit = if back {
                        length.max(bump).max(fold)
                    } else {
                        length.max(bump)
                    };
                    (self.degree(end) >= 3 && len < limit).then_some(((!back, len), path))
                })
                .min_by(|a, b| a.0 .0.cmp(&b.0 .0).then(a.0 .1.total_cmp(&b.0 .1)));
            let Some((_, path)) = shortest else { break };
            for w in path.windows(2) {
                let (a, b) = (w[0] as usize, w[1] as usize);
                self.adjacency[a].retain(|&x| x as usize != b);
                self.adjacency[b].retain(|&x| x as usize != a);
            }
            for &i in &path[..path.len() - 1] {
                self.removed[i as usize] = true;
            }
        }
    }

    /// `rounds` of Laplacian smoothing of the nodes inside branches (branch points and
    /// ends stay): `p ← p/2 + (prev + next)/4`. The refined nodes zigzag by a fraction
    /// of the local thickness; smoothing keeps bends and drops that noise.
    pub fn smooth(&mut self, rounds: usize) {
        for _ in 0..rounds {
            let prev = self.nodes.clone();
            for (i, p) in self.nodes.iter_mut().enumerate() {
                if let [a, b] = self.adjacency[i][..] {
                    *p = 0.5 * prev[i] + 0.25 * (prev[a as usize] + prev[b as usize]);
                }
            }
        }
    }

    /// From `start` along degree-2 nodes to the first node that is not (included).
    pub fn walk_to_branch(&self, start: usize) -> Vec<u32> {
        let mut path = vec![start as u32];
        let mut prev = usize::MAX;
        let mut cur = start;
        loop {
            let next = self.adjacency[cur].iter().find(|&&x| x as usize != prev);
            let Some(&next) = next else { break };
            path.push(next);
            prev = cur;
            cur = next as usize;
            if self.degree(cur) != 2 {
                break;
            }
        }
        path
    }

    pub fn path_length(&self, path: &[u32]) -> f64 {
        path.windows(2)
            .map(|w| self.nodes[w[0] as usize].distance(self.nodes[w[1] as usize]))
            .sum()
    }

    /// Distances along the tree from `from` to every node (infinite where unreached),
    /// and each node's predecessor on its path from `from`.
    pub fn distances(&self, from: usize) -> (Vec<f64>, Vec<u32>) {
        let mut dist = vec![f64::INFINITY; self.len()];
        let mut prev = vec![u32::MAX; self.len()];
        dist[from] = 0.0;
        let mut stack = vec![from];
        while let Some(i) = stack.pop() {
            for &j in &self.adjacency[i] {
                let j = j as usize;
                if dist[j].is_infinite() {
                    dist[j] = dist[i] + self.nodes[i].distance(self.nodes[j]);
                    prev[j] = i as u32;
                    stack.push(j);
                }
            }
        }
        (dist, prev)
    }

    /// The path from `a` to `b` (both included), if they are in one piece.
    pub fn path(&self, a: usize, b: usize) -> Option<Vec<u32>> {
        let (dist, prev) = self.distances(a);
        if dist[b].is_infinite() {
            return None;
        }
        let mut path = vec![b as u32];
        let mut cur = b;
        while cur != a {
            cur = prev[cur] as usize;
            path.push(cur as u32);
        }
        path.reverse();
        Some(path)
    }

    /// The pieces (nodes with at least one edge, or alone), largest total length first.
    pub fn pieces(&self) -> Vec<Vec<u32>> {
        let mut seen = vec![false; self.len()];
        let mut out = Vec::new();
        for s in 0..self.len() {
            if seen[s] || self.removed[s] {
                continue;
            }
            let (dist, _) = self.distances(s);
            let piece: Vec<u32> = (0..self.len() as u32)
                .filter(|&i| dist[i as usize].is_finite())
                .collect();
            for &i in &piece {
                seen[i as usize] = true;
            }
            out.push(piece);
        }
        let size = |p: &Vec<u32>| -> f64 {
            p.iter()
                .map(|&i| {
                    self.adjacency[i as usize]
                        .iter()
                        .map(|&j| self.nodes[i as usize].distance(self.nodes[j as usize]))
                        .sum::<f64>()
                })
                .sum()
        };
        out.sort_by(|a, b| size(b).total_cmp(&size(a)));
        out
    }

    /// The centre of a piece: the node halfway along its longest path.
    pub fn centre(&self, piece: &[u32]) -> usize {
        let first = piece[0] as usize;
        let far = |from: usize| {
            let (d, _) = self.distances(from);
            piece
                .iter()
                .map(|&i| i as usize)
                .max_by(|&a, &b| d[a].total_cmp(&d[b]))
                .expect("a non-empty piece")
        };
        let u = far(first);
        let v = far(u);
        let path = self.path(u, v).expect("one piece");
        let half = 0.5 * self.path_length(&path);
        let mut run = 0.0;
        for w in path.windows(2) {
            let step = self.nodes[w[0] as usize].distance(self.nodes[w[1] as usize]);
            if run + step >= half {
                return if half - run < run + step - half {
                    w[0] as usize
                } else {
                    w[1] as usize
                };
            }
            run += step;
        }
        path[0] as usize
    }
}

/// Indices into `points` kept by Douglas–Peucker at `tolerance` (ends always).
pub fn simplify(points: &[DVec3], tolerance: f64) -> Vec<usize> {
    fn rec(p: &[DVec3], lo: usize, hi: usize, tol: f64, keep: &mut Vec<usize>) {
        if hi <= lo + 1 {
            return;
        }
        let (a, b) = (p[lo], p[hi]);
        let ab = b - a;
        let len2 = ab.length_squared();
        let (mut worst, mut at) = (0.0, lo);
        for (k, &q) in p.iter().enumerate().take(hi).skip(lo + 1) {
            let t = if len2 > 0.0 {
                ((q - a).dot(ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = q.distance(a + ab * t);
            if d > worst {
                worst = d;
                at = k;
            }
        }
        if worst > tol {
            rec(p, lo, at, tol, keep);
            keep.push(at);
            rec(p, at, hi, tol, keep);
        }
    }
    if points.is_empty() {
        return Vec::new();
    }
    let mut keep = vec![0];
    rec(points, 0, points.len() - 1, tolerance, &mut keep);
    if points.len() > 1 {
        keep.push(points.len() - 1);
    }
    keep
}

/// A joint of a skeleton being built: its place (model space) and parent.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedJoint {
    pub name: String,
    pub parent: Option<usize>,
    pub position: Vec3,
    /// A leaf written as a BVH End Site.
    pub end_site: bool,
}

/// A skeleton whose rest pose has these joints at these places: offsets from the
/// parents, zero rotations; roots with position and rotation channels, the others
/// rotations (Z, X, Y, the CMU order). `joints` lists parents first.
pub fn skeleton_from_places(joints: &[PlacedJoint]) -> Skeleton {
    let defs =
        joints
            .iter()
            .map(|j| match j.parent {
                None => JointDef::new(&j.name, None, j.position)
                    .with_channels(ChannelLayout::root([Axis::Z, Axis::X, Axis::Y])),
                Some(p) if j.end_site => {
                    JointDef::end_site(&j.name, p, j.position - joints[p].position)
                }
                Some(p) => JointDef::new(&j.name, Some(p), j.position - joints[p].position)
                    .with_channels(ChannelLayout::rotation(&[Axis::Z, Axis::X, Axis::Y])),
            })
            .collect();
    Skeleton::new(defs).expect("parents first, unique names, finite offsets")
}

/// The joints of a curve tree: per piece (largest first), its centre as root, then
/// branch points, ends and the bends of each branch at `tolerance`, named
/// `Joint<k>` (`Piece<p>Joint<k>` beyond the first piece), ends as End Sites.
pub fn curve_joints(tree: &CurveTree, tolerance: f64) -> Vec<PlacedJoint> {
    let mut out: Vec<PlacedJoint> = Vec::new();
    for (p, piece) in tree.pieces().iter().enumerate() {
        let prefix = if p == 0 {
            String::new()
        } else {
            format!("Piece{p}")
        };
        let root = tree.centre(piece);
        let name = |k: usize| format!("{prefix}Joint{k}");
        let mut count = 0;
        out.push(PlacedJoint {
            name: name(count),
            parent: None,
            position: tree.nodes[root].as_vec3(),
            end_site: false,
        });
        count += 1;
        // Depth first over branches: (joint index, node, the neighbour it came from).
        let mut stack: Vec<(usize, usize, usize)> = tree.adjacency[root]
            .iter()
            .rev()
            .map(|&n| (out.len() - 1, n as usize, root))
            .collect();
        while let Some((parent, first, from)) = stack.pop() {
            // Walk the branch to its next branch point or end.
            let mut nodes = vec![from, first];
            let (mut prev, mut cur) = (from, first);
            while tree.degree(cur) == 2 {
                let next = tree.adjacency[cur]
                    .iter()
                    .map(|&x| x as usize)
                    .find(|&x| x != prev)
                    .expect("degree two");
                nodes.push(next);
                prev = cur;
                cur = next;
            }
            let pts: Vec<DVec3> = nodes.iter().map(|&i| tree.nodes[i]).collect();
            let keep = simplify(&pts, tolerance);
            let mut last = parent;
            for &k in &keep[1..] {
                let leaf = k == nodes.len() - 1 && tree.degree(cur) == 1;
                out.push(PlacedJoint {
                    name: if leaf {
                        format!("{}_End", name(count))
                    } else {
                        name(count)
                    },
                    parent: Some(last),
                    position: pts[k].as_vec3(),
                    end_site: leaf,
                });
                count += 1;
                last = out.len() - 1;
            }
            if tree.degree(cur) > 2 {
                for &n in tree.adjacency[cur].iter().rev() {
                    if n as usize != prev {
                        stack.push((last, n as usize, cur));
                    }
                }
            }
        }
        // A piece that is a single node still has its root; nothing else to add.
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tree from points and edges (radii given per node).
    fn tree(nodes: &[[f64; 3]], radius: &[f64], edges: &[(u32, u32)]) -> CurveTree {
        let mut adjacency = vec![Vec::new(); nodes.len()];
        for &(a, b) in edges {
            adjacency[a as usize].push(b);
            adjacency[b as usize].push(a);
        }
        CurveTree {
            nodes: nodes.iter().map(|&p| DVec3::from(p)).collect(),
            radius: radius.to_vec(),
            adjacency,
            cycles_broken: 0,
            removed: vec![false; nodes.len()],
        }
    }

    #[test]
    fn a_spur_turning_back_goes_and_the_limb_going_on_stays() {
        // A trunk (0-1-2) with two legs down to ankles (4, 8) of wide radius; at the
        // first ankle a short foot twig going on down (5) and a longer spur back up
        // the shin (6); at the second, only its foot (9). Twig and bump limits alone
        // (length 1, bump 2 x the ankle's 1.5 = 3) keep the spur (3.5 long) and drop
        // the foot (1.2): the ankle's end would be halfway up the shin.
        let nodes = [
            [0.0, 10.0, 0.0], // 0 head end
            [0.0, 5.0, 0.0],  // 1 chest
            [0.0, 0.0, 0.0],  // 2 pelvis (branch)
            [-2.0, -5.0, 0.0],
            [-2.0, -10.0, 0.0], // 4 ankle (branch)
            [-2.0, -11.2, 0.0], // 5 foot end
            [-1.6, -6.5, 0.0],  // 6 spur end, back up the shin
            [2.0, -5.0, 0.0],
            [2.0, -10.0, 0.0], // 8 ankle
            [2.0, -11.2, 0.0], // 9 foot end
        ];
        let radius = [0.5, 2.0, 2.0, 1.0, 1.5, 0.5, 0.2, 1.0, 1.5, 0.5];
        let edges = [
            (0, 1),
            (1, 2),
            (2, 3),
            (3, 4),
            (4, 5),
            (4, 6),
            (2, 7),
            (7, 8),
            (8, 9),
        ];
        let mut without = tree(&nodes, &radius, &edges);
        without.prune(1.0, 2.0, 0.0);
        assert!(without.removed[5] && !without.removed[6]);
        let mut with = tree(&nodes, &radius, &edges);
        with.prune(1.0, 2.0, 4.0);
        assert!(with.removed[6] && !with.removed[5], "{:?}", with.removed);
        // Every leaf left is a real end: head and both feet.
        let leaves: Vec<usize> = (0..with.len()).filter(|&i| with.degree(i) == 1).collect();
        assert_eq!(leaves, vec![0, 5, 9]);
    }
}
