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
    /// The vertices at its place (a seam's copies) share one normal: their sum's.
    group: u32,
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
    /// The group (see [`Influence::group`]) of each point of the path.
    path_groups: Vec<u32>,
    groups: usize,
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
        let (weld, _) = crate::mesh::Mesh {
            positions: rest.to_vec(),
            ..Default::default()
        }
        .weld(1e-6);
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
                let fall = falloff(best.0 / wr.radius);
                if fall > 0.0 {
                    region.push(Influence {
                        vertex: v as u32,
                        weight: profile(wr.waves, best.1) * fall,
                        group: weld[v],
                    });
                }
            }
            // Groups renumbered within the region (the path lies in it: distance 0).
            let mut local = std::collections::HashMap::new();
            for i in &mut region {
                let next = local.len() as u32;
                i.group = *local.entry(i.group).or_insert(next);
            }
            let path_groups = wr.path.iter().map(|&v| local[&weld[v as usize]]).collect();
            out.push(Bound {
                path_groups,
                groups: local.len(),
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

    /// Each vertex's strongest wrinkle and its `g(s) f(d / r)` there (weight 0: none):
    /// what a GPU shader needs to raise the folds, given each frame's amplitudes.
    pub fn strongest(&self) -> Vec<(u32, f32)> {
        let mut out = vec![(0u32, 0.0f32); self.vertices];
        for (k, w) in self.wrinkles.iter().enumerate() {
            for i in &w.region {
                let o = &mut out[i.vertex as usize];
                if i.weight > o.1 {
                    *o = (k as u32, i.weight);
                }
            }
        }
        out
    }

    /// The vertices the amplitudes depend on (the curves' points and their copies on
    /// seams), sorted: [`Wrinkles::amplitudes`] reads only these of its arrays, so a
    /// caller may deform these alone.
    pub fn needed_vertices(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for w in &self.wrinkles {
            let on_path: std::collections::HashSet<u32> = w.path_groups.iter().copied().collect();
            out.extend(
                w.region
                    .iter()
                    .filter(|i| on_path.contains(&i.group))
                    .map(|i| i.vertex),
            );
            out.extend(&w.path);
        }
        out.sort_unstable();
        out.dedup();
        out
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
            .map(|w| amplitude(w, positions, &w.normals(normals)))
            .collect())
    }

    /// Raises the wrinkles on the deformed mesh: `positions` moved along `normals`
    /// (both the skinned mesh's; copies of a vertex along a seam move along their
    /// normals' mean, so that the seam stays closed), in place. Returns each
    /// wrinkle's amplitude.
    pub fn apply(&self, positions: &mut [Vec3], normals: &[Vec3]) -> Result<Vec<f32>, DeformError> {
        self.check(positions, normals)?;
        let mut h = Vec::with_capacity(self.wrinkles.len());
        for w in &self.wrinkles {
            let n = w.normals(normals);
            let a = amplitude(w, positions, &n);
            if a > 0.0 {
                for i in &w.region {
                    positions[i.vertex as usize] += n[i.group as usize] * (a * i.weight);
                }
            }
            h.push(a);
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

impl Bound {
    /// The unit normal of each of the region's groups: its vertices' normals summed.
    fn normals(&self, normals: &[Vec3]) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; self.groups];
        for i in &self.region {
            n[i.group as usize] += normals[i.vertex as usize];
        }
        for x in &mut n {
            *x = x.normalize_or_zero();
        }
        n
    }
}

/// The length of wrinkle `w`'s curve raised by `h`, `normals` its groups'.
fn raised_length(w: &Bound, positions: &[Vec3], normals: &[Vec3], h: f64) -> f64 {
    let at = |k: usize| {
        let v = w.path[k] as usize;
        let n = normals[w.path_groups[k] as usize];
        positions[v].as_dvec3() + n.as_dvec3() * (h * w.profile[k] as f64)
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
    // Ends: where a ray from each end of the reach toward the inside leaves the limb,
    // as the vertex nearest to that ray (within a few reaches of the bone, so that
    // the chest an elbow folds toward is not taken for the arm).
    let end = |centre: Vec3| -> Option<u32> {
        mesh.positions
            .iter()
            .enumerate()
            .filter_map(|(i, &p)| {
                let t = (p - centre).dot(inside);
                let off = (p - centre - inside * t).length();
                (t > 0.0 && t < 4.0 * reach).then_some((i, off))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i as u32)
    };
    let (Some(a), Some(b)) = (end(pj - up * reach), end(pj + down * reach)) else {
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
    // Over the welded surface (seams joined), each welded vertex standing for its
    // first copy.
    let (weld, count) = mesh.weld(1e-6);
    let mut first = vec![u32::MAX; count];
    for (v, &w) in weld.iter().enumerate().rev() {
        first[w as usize] = v as u32;
    }
    let n = mesh.num_vertices();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in mesh.triangles() {
        let t = t.map(|v| first[weld[v as usize] as usize]);
        for k in 0..3 {
            let (x, y) = (t[k], t[(k + 1) % 3]);
            adj[x as usize].push(y);
            adj[y as usize].push(x);
        }
    }
    let (a, b) = (
        first[weld[a as usize] as usize],
        first[weld[b as usize] as usize],
    );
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

/// Whether a joint's name is an elbow's or a knee's, as capture and rigs name them
/// (`LeftForeArm`, `LowerArm.L`, `lower_leg`, `RightKnee`, `b_LeftLeg02`, ...).
pub fn is_elbow_or_knee(name: &str) -> bool {
    let n: String = name
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .collect::<String>()
        .to_ascii_lowercase();
    [
        "forearm", "lowerarm", "elbow", "knee", "shin", "calf", "lowerleg", "leg02", "leg2",
    ]
    .iter()
    .any(|p| n.contains(p))
        // CMU's LeftLeg is the shin (its thigh is LeftUpLeg).
        || (n.ends_with("leg") && !n.contains("up"))
}

/// Wrinkles of a skinned character from a spec: `"auto"` (a curve across the inside
/// of every elbow and knee, by name, that bends in `clip`), or a JSON document
/// `{"wrinkles": [{"joint": "LeftForeArm", "waves": 3}, {"path": [12, 40, ...],
/// "waves": 2, "radius": 0.03}]}`: curves across named joints placed as
/// [`across_joint`] places them (their `radius` optional), or given as vertex paths.
/// `mesh` is the rest mesh the paths number, `joints` the skeleton's rest positions
/// in its space, `root` the transform above the skeleton.
pub fn from_spec(
    spec: &str,
    mesh: &crate::mesh::Mesh,
    skeleton: &Skeleton,
    joints: &[Vec3],
    root: glam::Mat4,
    clip: Option<&crate::Clip>,
) -> Result<Vec<Wrinkle>, DeformError> {
    let bad = |m: String| DeformError::Fit(format!("wrinkles: {m}"));
    let across = |j: usize, waves: usize| -> Result<Wrinkle, DeformError> {
        let clip =
            clip.ok_or_else(|| bad(format!("{} bends in no clip (give one)", skeleton.name(j))))?;
        let inside = bend_direction(skeleton, root, clip, j)
            .ok_or_else(|| bad(format!("{} does not bend in the clip", skeleton.name(j))))?;
        across_joint(mesh, skeleton, joints, j, inside, waves)
    };
    if spec.trim() == "auto" {
        // Every elbow and knee that bends and whose inside the mesh lets a curve
        // cross (a robot's separate limb pieces do not): the others skipped.
        let placed: Vec<Wrinkle> = (0..skeleton.len())
            .filter(|&j| is_elbow_or_knee(skeleton.name(j)))
            .filter(|&j| clip.is_some_and(|c| bend_direction(skeleton, root, c, j).is_some()))
            .filter_map(|j| across(j, 3).ok())
            .collect();
        if placed.is_empty() {
            return Err(bad(
                "no elbow or knee (by name) bends in the clip over one piece of mesh: name the joints or give paths in a JSON file".into(),
            ));
        }
        return Ok(placed);
    }
    let doc: serde_json::Value = serde_json::from_str(spec)
        .map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))?;
    let list = doc
        .get("wrinkles")
        .and_then(|w| w.as_array())
        .ok_or_else(|| bad("expected {\"wrinkles\": [...]}".into()))?;
    list.iter()
        .enumerate()
        .map(|(k, w)| {
            let at = |m: &str| bad(format!("wrinkles[{k}]: {m}"));
            let waves = match w.get("waves") {
                None => 3,
                Some(v) => v
                    .as_u64()
                    .filter(|&x| x >= 1)
                    .ok_or_else(|| at("waves: expected a whole number >= 1"))?
                    as usize,
            };
            let radius = match w.get("radius") {
                None => None,
                Some(v) => Some(
                    v.as_f64()
                        .filter(|r| r.is_finite() && *r > 0.0)
                        .ok_or_else(|| at("radius: expected a positive number"))?
                        as f32,
                ),
            };
            let mut wr = if let Some(name) = w.get("joint") {
                let name = name
                    .as_str()
                    .ok_or_else(|| at("joint: expected a joint's name"))?;
                let j = skeleton
                    .find(name)
                    .ok_or_else(|| at(&format!("no joint {name:?} in the skeleton")))?;
                across(j, waves)?
            } else if let Some(path) = w.get("path") {
                let path = path
                    .as_array()
                    .and_then(|p| {
                        p.iter()
                            .map(|v| v.as_u64().map(|x| x as u32))
                            .collect::<Option<Vec<u32>>>()
                    })
                    .ok_or_else(|| at("path: expected vertex numbers"))?;
                Wrinkle {
                    path,
                    waves,
                    radius: radius.ok_or_else(|| at("a path needs its radius"))?,
                }
            } else {
                return Err(at("expected \"joint\" or \"path\""));
            };
            if let Some(r) = radius {
                wr.radius = r;
            }
            Ok(wr)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn elbows_and_knees_by_their_usual_names() {
        for n in [
            "LeftForeArm",
            "LowerArm.L",
            "lower_leg_r",
            "RightKnee",
            "b_LeftLeg02_016",
            "LeftLeg",
            "RightLeg",
        ] {
            assert!(super::is_elbow_or_knee(n), "{n}");
        }
        for n in [
            "LeftUpLeg",
            "UpperArm.L",
            "Hips",
            "b_LeftLeg01_015",
            "LeftArm",
            "Spine",
        ] {
            assert!(!super::is_elbow_or_knee(n), "{n}");
        }
    }
}
