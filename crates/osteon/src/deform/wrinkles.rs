//! Dynamic wrinkles (Larboulette and Cani 2004, "Real-time dynamic wrinkles"): a
//! wrinkling curve drawn across the folds (a path of mesh vertices along the inside
//! of an elbow), a profile of `waves` folds along it, and a region of influence about
//! it. When the skin under the curve is compressed, the folds rise just enough that
//! the wrinkled curve keeps its rest length:
//!
//! with `c_k` the curve's deformed points, `n_k` their normals, `s_k ∈ [0, 1]` their
//! rest arc-length parameter and `g(s) = ½ (1 − cos 2π m s)` the profile of `m` folds
//! (zero at both ends), the amplitude `h >= 0` solves
//!
//! `L(h) = Σ_k ‖(c_{k+1} + h g(s_{k+1}) n_{k+1}) − (c_k + h g(s_k) n_k)‖ = L_0`,
//!
//! `L` convex in `h` (a sum of norms of affine maps), so that bisection finds its one
//! root above `L(0) < L_0`; with the curve at or beyond its rest length, `h = 0`. A
//! vertex of the region moves by `h g(s) f(d / r) n`, `s` the parameter of its
//! nearest point on the rest curve, `d` its distance to it at rest, and
//! `f(x) = (1 − x²)²` a falloff that vanishes at the region's edge `r`. Nothing moves
//! at rest.

use super::DeformError;
use crate::skeleton::Skeleton;
use glam::Vec3;

/// A wrinkling curve: mesh vertices in order, folds, and the reach of its region.
#[derive(Debug, Clone, PartialEq)]
pub struct Wrinkle {
    /// Vertices of the mesh along the curve, in order (two at least).
    pub path: Vec<u32>,
    /// Folds along the curve (the profile's periods).
    pub waves: usize,
    /// Distance at rest from the curve within which vertices follow it.
    pub radius: f32,
}

/// What one vertex takes from one wrinkle: `h g(s) f(d / r)` along its normal.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Influence {
    vertex: u32,
    /// `g(s) f(d / r)`.
    weight: f32,
}

/// Wrinkles bound to a rest mesh: each one's rest length, the profile at its points,
/// and the vertices of its region.
#[derive(Debug, Clone)]
pub struct Wrinkles {
    wrinkles: Vec<Bound>,
    vertices: usize,
}

#[derive(Debug, Clone)]
struct Bound {
    path: Vec<u32>,
    /// `g(s_k)` at the curve's points.
    profile: Vec<f32>,
    rest_length: f64,
    region: Vec<Influence>,
}

/// `g(s)`: `waves` folds along `[0, 1]`, zero at both ends.
fn profile(waves: usize, s: f32) -> f32 {
    0.5 * (1.0 - (std::f32::consts::TAU * waves as f32 * s).cos())
}

fn falloff(x: f32) -> f32 {
    if x >= 1.0 {
        0.0
    } else {
        let y = 1.0 - x * x;
        y * y
    }
}

impl Wrinkles {
    /// Binds `wrinkles` to the rest mesh `rest`. A path needs two distinct vertices
    /// at least, of the mesh, and as many points as folds need to show (four a fold).
    pub fn new(rest: &[Vec3], wrinkles: &[Wrinkle]) -> Result<Wrinkles, DeformError> {
        let mut out = Vec::with_capacity(wrinkles.len());
        for (w, wr) in wrinkles.iter().enumerate() {
            let bad = |m: String| DeformError::Fit(format!("wrinkle {w}: {m}"));
            if let Some(&v) = wr.path.iter().find(|&&v| v as usize >= rest.len()) {
                return Err(bad(format!(
                    "vertex {v} of its path is not one of the mesh's {}",
                    rest.len()
                )));
            }
            if wr.path.len() < 2 {
                return Err(bad("a path needs two vertices at least".into()));
            }
            if wr.waves == 0 || wr.path.len() < 4 * wr.waves {
                return Err(bad(format!(
                    "{} folds along {} points: expected 1 to {} (four points a fold)",
                    wr.waves,
                    wr.path.len(),
                    wr.path.len() / 4
                )));
            }
            if !(wr.radius.is_finite() && wr.radius > 0.0) {
                return Err(bad(format!(
                    "radius {}: expected a positive distance",
                    wr.radius
                )));
            }
            let pts: Vec<Vec3> = wr.path.iter().map(|&v| rest[v as usize]).collect();
            let mut arc = vec![0.0f64];
            for k in 1..pts.len() {
                arc.push(arc[k - 1] + (pts[k] - pts[k - 1]).length() as f64);
            }
            let length = *arc.last().unwrap();
            if length <= 0.0 {
                return Err(bad("the path has no length".into()));
            }
            let s: Vec<f32> = arc.iter().map(|a| (a / length) as f32).collect();
            // Every vertex within the radius of the rest curve: its nearest point's
            // parameter and distance.
            let mut region = Vec::new();
            for (v, &p) in rest.iter().enumerate() {
                let mut best = (f32::INFINITY, 0.0f32);
                for k in 0..pts.len() - 1 {
                    let (a, b) = (pts[k], pts[k + 1]);
                    let ab = b - a;
                    let t = ((p - a).dot(ab) / ab.length_squared().max(f32::MIN_POSITIVE))
                        .clamp(0.0, 1.0);
                    let d = (a + ab * t - p).length();
                    if d < best.0 {
                        best = (d, s[k] + (s[k + 1] - s[k]) * t);
                    }
                }
                let weight = profile(wr.waves, best.1) * falloff(best.0 / wr.radius);
                if weight > 0.0 {
                    region.push(Influence {
                        vertex: v as u32,
                        weight,
                    });
                }
            }
            out.push(Bound {
                path: wr.path.clone(),
                profile: s.iter().map(|&x| profile(wr.waves, x)).collect(),
                rest_length: length,
                region,
            });
        }
        Ok(Wrinkles {
            wrinkles: out,
            vertices: rest.len(),
        })
    }

    pub fn len(&self) -> usize {
        self.wrinkles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.wrinkles.is_empty()
    }

    /// Each wrinkle's amplitude for the deformed `positions` and `normals` (the
    /// mesh's, skinned): 0 where its curve is not compressed.
    pub fn amplitudes(
        &self,
        positions: &[Vec3],
        normals: &[Vec3],
    ) -> Result<Vec<f32>, DeformError> {
        self.check(positions, normals)?;
        Ok(self
            .wrinkles
            .iter()
            .map(|w| amplitude(w, positions, normals))
            .collect())
    }

    /// Raises the wrinkles on the deformed mesh: `positions` moved along `normals`
    /// (both the skinned mesh's), in place. Returns each wrinkle's amplitude.
    pub fn apply(&self, positions: &mut [Vec3], normals: &[Vec3]) -> Result<Vec<f32>, DeformError> {
        let h = self.amplitudes(positions, normals)?;
        for (w, &a) in self.wrinkles.iter().zip(&h) {
            if a > 0.0 {
                for i in &w.region {
                    let v = i.vertex as usize;
                    positions[v] += normals[v] * (a * i.weight);
                }
            }
        }
        Ok(h)
    }

    fn check(&self, positions: &[Vec3], normals: &[Vec3]) -> Result<(), DeformError> {
        for (what, found) in [("positions", positions.len()), ("normals", normals.len())] {
            if found != self.vertices {
                return Err(DeformError::Length {
                    what,
                    expected: self.vertices,
                    found,
                });
            }
        }
        Ok(())
    }
}

/// The length of wrinkle `w`'s curve raised by `h`.
fn raised_length(w: &Bound, positions: &[Vec3], normals: &[Vec3], h: f64) -> f64 {
    let at = |k: usize| {
        let v = w.path[k] as usize;
        positions[v].as_dvec3() + normals[v].as_dvec3() * (h * w.profile[k] as f64)
    };
    (1..w.path.len())
        .map(|k| (at(k) - at(k - 1)).length())
        .sum()
}

/// `h` with `L(h) = L_0` by bisection (see the module's doc), 0 without compression.
fn amplitude(w: &Bound, positions: &[Vec3], normals: &[Vec3]) -> f32 {
    let l0 = w.rest_length;
    if raised_length(w, positions, normals, 0.0) >= l0 {
        return 0.0;
    }
    // Grow the bracket until the raised curve is long enough: L is convex and grows
    // without bound unless the profile moves no point (normals all zero).
    let mut hi = l0 * 0.01;
    let mut tries = 0;
    while raised_length(w, positions, normals, hi) < l0 {
        hi *= 2.0;
        tries += 1;
        if tries > 60 {
            return 0.0;
        }
    }
    let mut lo = 0.0;
    // L(0) < L0 and L convex: below the root L < L0, above it L > L0.
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if raised_length(w, positions, normals, mid) < l0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-9 * l0 {
            break;
        }
    }
    (0.5 * (lo + hi)) as f32
}

/// A wrinkling curve placed across the inside of joint `joint`'s bend: the direction
/// the joint folds toward (`inside`, in the rest mesh's space: where the child bone
/// swings), the path the shortest way over the mesh's edges from a point on that side
/// of the parent bone to one on that side of the child bone, keeping to faces that
/// look the inside's way. `joints` are the skeleton's rest positions in the mesh's
/// space. The path reaches a quarter of the shorter bone on each side of the joint;
/// the region, four fifths of that about it.
pub fn across_joint(
    mesh: &crate::mesh::Mesh,
    skeleton: &Skeleton,
    joints: &[Vec3],
    joint: usize,
    inside: Vec3,
    waves: usize,
) -> Result<Wrinkle, DeformError> {
    let bad = |m: String| DeformError::Fit(format!("a wrinkle at {}: {m}", skeleton.name(joint)));
    let parent = skeleton
        .parent(joint)
        .ok_or_else(|| bad("the joint has no parent bone".into()))?;
    let child = skeleton
        .children(joint)
        .next()
        .ok_or_else(|| bad("the joint has no child bone".into()))?;
    let (pp, pj, pc) = (joints[parent], joints[joint], joints[child]);
    let (up, down) = ((pj - pp).normalize_or_zero(), (pc - pj).normalize_or_zero());
    let reach = 0.25 * (pj - pp).length().min((pc - pj).length());
    let inside = (inside - up * inside.dot(up)).normalize_or_zero();
    if reach <= 0.0 || inside == Vec3::ZERO {
        return Err(bad(
            "its bones have no length, or it bends along its bone".into()
        ));
    }
    let mut normals = mesh.normals.clone();
    if normals.len() != mesh.positions.len() {
        let mut m = mesh.clone();
        m.compute_normals();
        normals = m.normals;
    }
    // Ends: the vertex farthest toward the inside near each end of the reach.
    let end = |centre: Vec3, axis: Vec3| -> Option<u32> {
        mesh.positions
            .iter()
            .enumerate()
            .filter(|(_, &p)| {
                let along = (p - centre).dot(axis);
                let across = (p - centre - axis * along).length();
                along.abs() < 0.35 * reach && across < 4.0 * reach
            })
            .max_by(|a, b| {
                (*a.1 - centre)
                    .dot(inside)
                    .total_cmp(&(*b.1 - centre).dot(inside))
            })
            .map(|(i, _)| i as u32)
    };
    let (Some(a), Some(b)) = (end(pj - up * reach, up), end(pj + down * reach, down)) else {
        return Err(bad("no vertex of the mesh near the joint".into()));
    };
    let path = shortest_path(mesh, &normals, a, b, inside)
        .ok_or_else(|| bad("the two ends of the path are not connected over the mesh".into()))?;
    let waves = waves.clamp(1, (path.len() / 4).max(1));
    if path.len() < 4 {
        return Err(bad(format!(
            "the path over the inside has {} vertices: the mesh is too coarse for a fold",
            path.len()
        )));
    }
    Ok(Wrinkle {
        path,
        waves,
        radius: 0.8 * reach,
    })
}

/// Dijkstra over the mesh's edges from `a` to `b`, each edge's length times a charge
/// for facing away from `inside` (so that the path keeps to the inside's faces).
fn shortest_path(
    mesh: &crate::mesh::Mesh,
    normals: &[Vec3],
    a: u32,
    b: u32,
    inside: Vec3,
) -> Option<Vec<u32>> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = mesh.num_vertices();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in mesh.triangles() {
        for k in 0..3 {
            let (x, y) = (t[k], t[(k + 1) % 3]);
            adj[x as usize].push(y);
            adj[y as usize].push(x);
        }
    }
    let charge = |v: usize| 1.0 + 4.0 * (1.0 - normals[v].dot(inside).clamp(-1.0, 1.0)) as f64;
    let mut dist = vec![f64::INFINITY; n];
    let mut from = vec![u32::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[a as usize] = 0.0;
    heap.push(Reverse((ordered(0.0), a)));
    while let Some(Reverse((d, v))) = heap.pop() {
        let d = d.0;
        if v == b {
            break;
        }
        if d > dist[v as usize] {
            continue;
        }
        for &u in &adj[v as usize] {
            let len = (mesh.positions[u as usize] - mesh.positions[v as usize]).length() as f64;
            let nd = d + len * 0.5 * (charge(u as usize) + charge(v as usize));
            if nd < dist[u as usize] {
                dist[u as usize] = nd;
                from[u as usize] = v;
                heap.push(Reverse((ordered(nd), u)));
            }
        }
    }
    if !dist[b as usize].is_finite() {
        return None;
    }
    let mut path = vec![b];
    let mut v = b;
    while v != a {
        v = from[v as usize];
        path.push(v);
    }
    path.reverse();
    Some(path)
}

/// An f64 that sorts (distances are never NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ordered(f64);
impl Eq for Ordered {}
impl PartialOrd for Ordered {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Ordered {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}
fn ordered(x: f64) -> Ordered {
    Ordered(x)
}

/// The way joint `joint` folds over `clip`, in the space of `root` (the transform
/// above the skeleton, where the rest mesh lies): where its child bone swings at the
/// clip's most bent frame, seen from the parent bone's rest frame. `None` when the
/// joint never bends by more than 5 degrees (or has no parent or child).
pub fn bend_direction(
    skeleton: &Skeleton,
    root: glam::Mat4,
    clip: &crate::Clip,
    joint: usize,
) -> Option<Vec3> {
    let parent = skeleton.parent(joint)?;
    let child = skeleton.children(joint).next()?;
    let mut model = vec![glam::Mat4::IDENTITY; skeleton.len()];
    let mut local = |pose: crate::PoseRef<'_>| -> Option<Vec3> {
        crate::forward_kinematics(skeleton, pose, &mut model).ok()?;
        let world = |j: usize| root * model[j];
        let (_, r, _) = world(parent).to_scale_rotation_translation();
        let d = world(child).w_axis.truncate() - world(joint).w_axis.truncate();
        Some(r.inverse() * d.normalize_or_zero())
    };
    let rest_pose = crate::Pose::rest(skeleton);
    let rest = local(rest_pose.as_ref())?;
    let mut best = (5f32.to_radians().cos(), None);
    for f in 0..clip.num_frames() {
        let d = local(clip.frame(f))?;
        let c = d.dot(rest);
        if c < best.0 {
            best = (c, Some(d));
        }
    }
    let (_, r, _) = (root * {
        crate::forward_kinematics(skeleton, rest_pose.as_ref(), &mut model).ok()?;
        model[parent]
    })
    .to_scale_rotation_translation();
    best.1.map(|d| r * d)
}
