//! A humanoid template fitted into a curve skeleton, in the manner of Pinocchio's
//! embedding (Baran and Popović 2007) but by the curve's own structure instead of a
//! discrete search: the template's five ends (head, hands, feet) matched to the
//! curve's ends by position relative to the body (feet lowest on either side, head
//! highest near the middle, hands farthest out), its branch points found as the
//! curve's medians of those ends (the pelvis is where the paths between both feet and
//! the head meet), and each joint placed along its limb.
//!
//! The curve says which limb is which; where a joint sits along it comes from the
//! mesh's own cross-sections ([`super::section`]), whose centres are the limb's axis
//! (the curve's nodes drift toward a limb's mass):
//!
//! - hips a hundredth of the height above the crotch (the first height, going down,
//!   where the horizontal section is two loops), on the line through the thigh's
//!   section centres; knee at the bend of the leg's axis when it bends, else halfway;
//!   ankle on the shin's axis at the ankle's height; toe base halfway from the ankle to
//!   the foot's farthest point forward; `Hips` between the two hip joints;
//! - the arm's axis followed through its sections from the elbow's region in to the
//!   chest and out to the fingertips; shoulder (`LeftArm`) at the first step of the
//!   section's radius past the chest, else the farther out of where the arm leaves
//!   the chest and where the curve's thickness comes down to the arm's; wrist and
//!   elbow at the anthropometric fractions (Drillis and Contini: upper arm, forearm
//!   and hand as 0.186, 0.146 and 0.108 of the height), moved to the nearest step of
//!   the radius where there is one; clavicle (`LeftShoulder`) between the arms'
//!   junction and the shoulder;
//! - spine and chest along the trunk; `Neck` and `Head` where the neck's section ends,
//!   below (its base) and above (the base of the skull).
//!
//! The frame: `up` and `front` (Y and +Z by default), the character's left is
//! `up × front` (+X). A shape whose ends do not fall in these places is not taken
//! for a humanoid, and the error says what was found.

use super::curve::{CurveTree, PlacedJoint};
use super::section::Sections;
use crate::mesh::Mesh;
use glam::{DMat3, DVec3, Vec3};

/// The template's joints, parents first, with their parents' names (`None`: the root).
pub const TEMPLATE: [(&str, Option<&str>); 21] = [
    ("Hips", None),
    ("Spine", Some("Hips")),
    ("Chest", Some("Spine")),
    ("Neck", Some("Chest")),
    ("Head", Some("Neck")),
    ("LeftShoulder", Some("Chest")),
    ("LeftArm", Some("LeftShoulder")),
    ("LeftForeArm", Some("LeftArm")),
    ("LeftHand", Some("LeftForeArm")),
    ("RightShoulder", Some("Chest")),
    ("RightArm", Some("RightShoulder")),
    ("RightForeArm", Some("RightArm")),
    ("RightHand", Some("RightForeArm")),
    ("LeftUpLeg", Some("Hips")),
    ("LeftLeg", Some("LeftUpLeg")),
    ("LeftFoot", Some("LeftLeg")),
    ("LeftToeBase", Some("LeftFoot")),
    ("RightUpLeg", Some("Hips")),
    ("RightLeg", Some("RightUpLeg")),
    ("RightFoot", Some("RightLeg")),
    ("RightToeBase", Some("RightFoot")),
];

/// The template joint a joint of another naming convention plays, by name: the
/// common capture names (CMU, Mixamo's `mixamorig:` prefix, the games105 names,
/// `Spine1` as the chest); `None` for a joint the template has no place for.
pub fn role_of(name: &str) -> Option<&'static str> {
    let base = name.rsplit([':', '|']).next().unwrap_or(name);
    let lower = base.to_ascii_lowercase();
    // Blender's and others' side suffixes: `UpperArm.L`, `thigh_l`, `Foot_R`.
    let suffix = [".l", "_l", "-l"]
        .iter()
        .map(|s| ("Left", s))
        .chain([".r", "_r", "-r"].iter().map(|s| ("Right", s)))
        .find_map(|(side, s)| lower.strip_suffix(*s).map(|r| (side, r.to_string())));
    let (side, rest) = if let Some(found) = suffix {
        found
    } else if let Some(r) = lower.strip_prefix("left") {
        ("Left", r.to_string())
    } else if let Some(r) = lower.strip_prefix("right") {
        ("Right", r.to_string())
    } else if let Some(r) = lower.strip_prefix('l').filter(|r| SIDED.contains(r)) {
        ("Left", r.to_string())
    } else if let Some(r) = lower.strip_prefix('r').filter(|r| SIDED.contains(r)) {
        ("Right", r.to_string())
    } else {
        ("", lower.clone())
    };
    let part = match rest.trim_start_matches('_') {
        "hips" | "pelvis" | "rootjoint" | "root" if side.is_empty() => "Hips",
        "spine" | "pelvis_lowerback" if side.is_empty() => "Spine",
        "chest" | "spine1" | "spine2" | "lowerback_torso" if side.is_empty() => "Chest",
        "neck" if side.is_empty() => "Neck",
        "head" | "torso_head" if side.is_empty() => "Head",
        "shoulder" | "collar" | "clavicle" | "torso_clavicle" if !side.is_empty() => {
            // games105 calls the upper arm `lShoulder` and the clavicle
            // `lTorso_Clavicle`; every other convention here the clavicle `…Shoulder`.
            if rest == "shoulder" && lower.len() == "lshoulder".len() {
                "Arm"
            } else {
                "Shoulder"
            }
        }
        "arm" | "uparm" | "upperarm" | "upper_arm" | "humerus" if !side.is_empty() => "Arm",
        "forearm" | "lowerarm" | "lower_arm" | "elbow" | "radius" if !side.is_empty() => "ForeArm",
        "hand" | "wrist" if !side.is_empty() => "Hand",
        "upleg" | "thigh" | "hip" | "upperleg" | "upper_leg" | "femur" if !side.is_empty() => {
            "UpLeg"
        }
        "leg" | "knee" | "shin" | "calf" | "lowerleg" | "lower_leg" | "tibia"
            if !side.is_empty() =>
        {
            "Leg"
        }
        "foot" | "ankle" if !side.is_empty() => "Foot",
        "toebase" | "toe" | "toes" | "toejoint" if !side.is_empty() => "ToeBase",
        _ => return None,
    };
    let full = format!("{side}{part}");
    TEMPLATE.iter().map(|t| t.0).find(|&t| t == full)
}

/// The template's joints that `skeleton` (of any convention [`role_of`] reads) has, by
/// role, at their rest positions: what a fitted template is measured against. `Hips`
/// is taken between the two hip joints, where the template puts it, when the
/// skeleton has both (CMU's and the walker's roots sit 3 to 6 % of the height
/// above them, games105's at their height).
pub fn joints_by_role(skeleton: &crate::Skeleton) -> Vec<(&'static str, Vec3)> {
    let rest = crate::rig::rest_positions(skeleton);
    let mut found: Vec<(&'static str, Vec3)> = Vec::new();
    for (k, &p) in rest.iter().enumerate() {
        if let Some(role) = role_of(skeleton.name(k)) {
            if !found.iter().any(|f| f.0 == role) {
                found.push((role, p));
            }
        }
    }
    let at = |role: &str| found.iter().find(|f| f.0 == role).map(|f| f.1);
    if let (Some(l), Some(r)) = (at("LeftUpLeg"), at("RightUpLeg")) {
        let mid = 0.5 * (l + r);
        match found.iter_mut().find(|f| f.0 == "Hips") {
            Some(h) => h.1 = mid,
            None => found.push(("Hips", mid)),
        }
    }
    found
}

impl Humanoid {
    /// Each fitted joint that `truth` has by role ([`joints_by_role`]): its name and
    /// its distance from the true joint as a fraction of the height, in template order.
    pub fn errors_against(&self, truth: &crate::Skeleton) -> Vec<(&str, f64)> {
        let by_role = joints_by_role(truth);
        self.joints
            .iter()
            .filter_map(|j| {
                let t = by_role.iter().find(|r| r.0 == j.name)?.1;
                Some((j.name.as_str(), t.distance(j.position) as f64 / self.height))
            })
            .collect()
    }
}

/// A limb bends at its middle joint when its path leaves the chord by this fraction
/// of the height; less is the curve's own waviness, and the joint goes by proportion.
const BENT: f64 = 0.05;

/// The ankle's height above the sole, as a fraction of the height.
const ANKLE: f64 = 0.045;

/// A limb's section changes radius by this fraction at a joint, on the bodies it does
/// so (4 to 14 % on generated bodies and RiggedFigure's segments).
const STEP: f64 = 0.04;

/// The shoulder is where the arm's path is no thicker than this many times the arm.
const SHOULDER_WIDTH: f64 = 1.3;

/// Part names that take a one-letter side prefix (`lHip`, `rKnee`).
const SIDED: [&str; 10] = [
    "shoulder",
    "elbow",
    "wrist",
    "hip",
    "knee",
    "ankle",
    "toejoint",
    "torso_clavicle",
    "hand",
    "foot",
];

/// How the arms rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RestPose {
    /// Upper arms within 25° of horizontal.
    TPose,
    /// Upper arms 25° to 65° below horizontal.
    APose,
    /// Lower than that.
    ArmsDown,
}

/// The fitted template: joints (the 21 of [`TEMPLATE`], then an End Site at each of
/// the five ends, `HeadEnd`, `LeftHandEnd`, …) in the mesh's coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Humanoid {
    pub joints: Vec<PlacedJoint>,
    pub rest_pose: RestPose,
    /// 0 to 1: how well the curve's limbs agree with a human's (left against right,
    /// limbs against the height).
    pub confidence: f64,
    /// The height (along `up`) of the mesh.
    pub height: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HumanoidError {
    #[error("not a humanoid: {0}")]
    NotHumanoid(String),
}

fn not(why: impl Into<String>) -> HumanoidError {
    HumanoidError::NotHumanoid(why.into())
}

/// A polyline with its arc lengths, for placing joints along a limb.
struct Polyline {
    points: Vec<DVec3>,
    radius: Vec<f64>,
    at: Vec<f64>,
}

impl Polyline {
    fn new(tree: &CurveTree, frame: &DMat3, path: &[u32]) -> Polyline {
        let points: Vec<DVec3> = path
            .iter()
            .map(|&i| *frame * tree.nodes[i as usize])
            .collect();
        Polyline {
            radius: path.iter().map(|&i| tree.radius[i as usize]).collect(),
            ..Polyline::through(points)
        }
    }

    /// A polyline through `points` (no radii).
    fn through(points: Vec<DVec3>) -> Polyline {
        let mut at = vec![0.0];
        for w in points.windows(2) {
            at.push(at.last().unwrap() + w[0].distance(w[1]));
        }
        Polyline {
            radius: vec![0.0; points.len()],
            points,
            at,
        }
    }

    fn length(&self) -> f64 {
        *self.at.last().unwrap()
    }

    /// Where arc length `s` (clamped) falls: the node `k` ending its segment and the
    /// fraction of the way from node `k - 1`.
    fn segment(&self, s: f64) -> (usize, f64) {
        let s = s.clamp(0.0, self.length());
        let k = self
            .at
            .partition_point(|&a| a < s)
            .clamp(1, self.points.len() - 1);
        let (a, b) = (self.at[k - 1], self.at[k]);
        (k, if b > a { (s - a) / (b - a) } else { 0.0 })
    }

    /// The point at arc length `s` (clamped).
    fn point(&self, s: f64) -> DVec3 {
        let (k, t) = self.segment(s);
        self.points[k - 1].lerp(self.points[k], t)
    }

    /// The arc length of the node farthest from the chord between arc lengths `s0`
    /// and `s1`, and that distance.
    fn corner(&self, s0: f64, s1: f64) -> (f64, f64) {
        let (a, b) = (self.point(s0), self.point(s1));
        let ab = b - a;
        let mut best = (0.5 * (s0 + s1), 0.0);
        for (p, &s) in self.points.iter().zip(&self.at) {
            if s <= s0 || s >= s1 {
                continue;
            }
            let t = ((*p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            let d = p.distance(a + ab * t);
            if d > best.1 {
                best = (s, d);
            }
        }
        best
    }

    /// The radius at arc length `s` (between nodes, linearly).
    fn radius_at(&self, s: f64) -> f64 {
        let (k, t) = self.segment(s);
        self.radius[k - 1] + (self.radius[k] - self.radius[k - 1]) * t
    }

    /// The steps of the radius from `s0` to `s1`, in order: where it changes by
    /// `least` or more of itself between `w` behind and `w` ahead, each where that
    /// change is largest (the middle of the step).
    fn steps(&self, s0: f64, s1: f64, w: f64, least: f64) -> Vec<f64> {
        let change = |s: f64| {
            let (a, b) = (self.radius_at(s - w), self.radius_at(s + w));
            (b - a).abs() / a.max(b).max(1e-300)
        };
        let ds = 0.25 * w;
        let (mut s, end) = (s0.max(0.0), s1.min(self.length() - w));
        let mut found = Vec::new();
        if ds.is_nan() || ds <= 0.0 {
            return found; // a flat mesh: no length to step along
        }
        while s <= end {
            if change(s) >= least {
                while s + ds <= end && change(s + ds) > change(s) {
                    s += ds;
                }
                found.push(s);
                // On past this step.
                while s <= end && change(s) >= least {
                    s += ds;
                }
            }
            s += ds;
        }
        found
    }

    /// The arc length, between `s0` and `s1`, of the node of least radius.
    fn narrowest(&self, s0: f64, s1: f64) -> Option<f64> {
        self.at
            .iter()
            .zip(&self.radius)
            .filter(|(&s, _)| s >= s0 && s <= s1)
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(&s, _)| s)
    }

    /// The arc length of the first point of the path, from its start, at height `y`
    /// where the path goes down through it (`down`) or up.
    fn crossing(&self, y: f64, down: bool) -> Option<f64> {
        self.points
            .windows(2)
            .zip(self.at.windows(2))
            .find_map(|(w, s)| {
                let (a, b) = (w[0].y, w[1].y);
                let (high, low) = if down { (a, b) } else { (b, a) };
                (high >= y && low <= y && high > low)
                    .then(|| s[0] + (s[1] - s[0]) * (a - y) / (a - b))
            })
    }

    /// [`Polyline::crossing`] going down.
    fn arc_at_height(&self, y: f64) -> Option<f64> {
        self.crossing(y, true)
    }

    /// The least-squares line `p(y)` through the nodes with heights from `y0` to `y1`
    /// (`p` as a function of the height: a limb that is not horizontal), at `y`; `None`
    /// with fewer than two such nodes.
    fn line_at(&self, y0: f64, y1: f64, y: f64) -> Option<DVec3> {
        let nodes: Vec<DVec3> = self
            .points
            .iter()
            .filter(|p| p.y >= y0 && p.y <= y1)
            .copied()
            .collect();
        line_through(&nodes, y)
    }

    /// The first arc length from `s0` on where `f` of the path reaches `level`,
    /// between nodes where it crosses (`f` linear along each segment): `s0` if it is
    /// there already.
    fn reaches(&self, s0: f64, f: impl Fn(DVec3) -> f64, level: f64) -> Option<f64> {
        if f(self.point(s0)) >= level {
            return Some(s0);
        }
        let mut prev = (s0, f(self.point(s0)));
        for (p, &s) in self.points.iter().zip(&self.at).filter(|(_, &s)| s > s0) {
            let v = f(*p);
            if v >= level {
                let t = (level - prev.1) / (v - prev.1).max(1e-300);
                return Some(prev.0 + t * (s - prev.0));
            }
            prev = (s, v);
        }
        None
    }

    /// That point.
    fn at_height(&self, y: f64) -> Option<DVec3> {
        self.arc_at_height(y).map(|s| self.point(s))
    }

    /// The first arc length from `s0` on where `f(point)` holds.
    fn first(&self, s0: f64, f: impl Fn(DVec3) -> bool) -> Option<f64> {
        self.points
            .iter()
            .zip(&self.at)
            .find(|(p, &s)| s >= s0 && f(**p))
            .map(|(_, &s)| s)
    }
}

/// The least-squares line `p(y)` through `points` (`p` as a function of the height: a
/// limb that is not horizontal), at `y`; `None` with fewer than two points.
fn line_through(points: &[DVec3], y: f64) -> Option<DVec3> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let my = points.iter().map(|p| p.y).sum::<f64>() / n;
    let mp = points.iter().copied().sum::<DVec3>() / n;
    let var: f64 = points.iter().map(|p| (p.y - my) * (p.y - my)).sum();
    let slope = points.iter().map(|p| (p.y - my) * (*p - mp)).sum::<DVec3>() / var.max(1e-300);
    Some(mp + slope * (y - my))
}

/// `n + 1` heights evenly from `a` to `b`.
fn heights(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..=n).map(move |k| a + (b - a) * k as f64 / n as f64)
}

/// An arm's axis on the mesh: its sections followed (`Sections::follow`) from the
/// curve's arm path at arc length `s` (inside the arm), in to where the arm joins the
/// chest (the section half as wide again, and more, as its first) and out to the
/// fingertips; the centres from the inner end to the tip, with the sections' radii.
/// `None` when fewer than five sections could be followed out.
fn arm_axis(cuts: &Sections, arm: &Polyline, s: f64, height: f64) -> Option<Polyline> {
    let w = 0.01 * height;
    let (a, b) = (arm.point(s - w), arm.point(s + w));
    let from = arm.point(s);
    let step = 0.5 * w;
    let most = (2.0 * height / step) as usize;
    let out = cuts.follow(from, b - a, step, 1.8, most);
    let inward = cuts.follow(from, a - b, step, 1.8, most);
    if out.len() < 5 || inward.is_empty() {
        return None;
    }
    let sections: Vec<_> = inward.iter().rev().chain(&out[1..]).collect();
    Some(Polyline {
        radius: sections.iter().map(|c| c.radius).collect(),
        ..Polyline::through(sections.iter().map(|c| c.centre).collect())
    })
}

/// The neck's two ends, on the path from the arms' junction to the top of the head:
/// going up and down from the neck's narrowest horizontal section (in the lower 60 %
/// of the way, above a tenth of the height below the junction), the first heights
/// where the section is half as wide again, the skull above (`Head`, the base of the
/// skull) and the shoulders or trunk below (`Neck`, its base); each at the centre of
/// the last narrow section. `None` when the neck does not narrow so.
fn neck_ends(cuts: &Sections, path: &Polyline, height: f64) -> Option<(DVec3, DVec3)> {
    let start = path.points[0];
    let top = path.points.last()?.y;
    // The path's point at height `y` (going up), the junction's below it.
    let near = |y: f64| {
        path.crossing(y, false)
            .map_or(DVec3::new(start.x, y, start.z), |s| path.point(s))
    };
    let step = 0.003 * height;
    if step.is_nan() || step <= 0.0 {
        return None;
    }
    let (y0, y1) = (start.y - 0.1 * height, start.y + 0.6 * (top - start.y));
    let n = ((y1 - y0) / step).ceil().max(1.0) as usize;
    let cut: Vec<(f64, Option<super::section::Cut>)> = (0..=n)
        .map(|k| {
            let y = y0 + step * k as f64;
            (y, cuts.level(y, near(y), 0.1 * height))
        })
        .collect();
    let (narrowest, r_min) = cut
        .iter()
        .enumerate()
        .filter_map(|(k, (_, c))| c.map(|c| (k, c.radius)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let wide = 1.5 * r_min;
    // From the narrowest section toward `dir`, the height where the radius reaches
    // `wide` (between steps) and the last narrow section's centre.
    let end = |dir: isize| -> Option<DVec3> {
        let mut k = narrowest as isize;
        loop {
            let next = k + dir;
            if next < 0 || next as usize >= cut.len() {
                return None;
            }
            let (y, c) = cut[next as usize];
            let c = c?;
            if c.radius >= wide {
                let (y_in, c_in) = (cut[k as usize].0, cut[k as usize].1?);
                let t = (wide - c_in.radius) / (c.radius - c_in.radius).max(1e-300);
                return Some(DVec3::new(
                    c_in.centre.x,
                    y_in + t * (y - y_in),
                    c_in.centre.z,
                ));
            }
            k = next;
        }
    };
    Some((end(-1)?, end(1)?))
}

/// The node where the paths between three nodes meet.
fn median(tree: &CurveTree, a: usize, b: usize, c: usize) -> Option<usize> {
    let ab = tree.path(a, b)?;
    let ac = tree.path(a, c)?;
    let common = ab.iter().zip(&ac).take_while(|(x, y)| x == y).count();
    Some(ab[common.max(1) - 1] as usize)
}

/// The template fitted into the largest piece of `tree`, the curve skeleton of `mesh`;
/// `up` and `front` unit axes of the mesh.
pub fn fit_humanoid(
    tree: &CurveTree,
    mesh: &Mesh,
    up: Vec3,
    front: Vec3,
) -> Result<Humanoid, HumanoidError> {
    let (up, front) = (up.as_dvec3().normalize(), front.as_dvec3().normalize());
    if up.dot(front).abs() > 1e-6 {
        return Err(not("the up and front axes are not perpendicular"));
    }
    let left = up.cross(front);
    // Canonical coordinates: x left, y up, z front.
    let frame = DMat3::from_cols(left, up, front).transpose();
    let back = frame.transpose();
    let cuts = Sections::new(mesh, &frame);
    // The mesh's box in the canonical frame, from its points there.
    let first = *cuts
        .points()
        .first()
        .ok_or_else(|| not("the mesh is empty"))?;
    let (lo, hi) = cuts
        .points()
        .iter()
        .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let height = hi.y - lo.y;
    let cx = 0.5 * (lo.x + hi.x);
    let pieces = tree.pieces();
    let piece = pieces
        .first()
        .ok_or_else(|| not("the curve skeleton is empty"))?;
    let at = |i: usize| frame * tree.nodes[i];
    let ends: Vec<usize> = piece
        .iter()
        .map(|&i| i as usize)
        .filter(|&i| tree.degree(i) == 1)
        .collect();
    if ends.len() < 5 {
        return Err(not(format!(
            "its curve skeleton has {} ends; a humanoid has five (head, hands, feet)",
            ends.len()
        )));
    }
    // Feet: the lowest ends on either side, the most forward of the low ones.
    let low: Vec<usize> = ends
        .iter()
        .copied()
        .filter(|&i| at(i).y < lo.y + 0.2 * height)
        .collect();
    let foot = |side: f64| {
        low.iter()
            .copied()
            .filter(|&i| (at(i).x - cx) * side > 0.0)
            .max_by(|&a, &b| at(a).z.total_cmp(&at(b).z))
    };
    let (Some(foot_l), Some(foot_r)) = (foot(1.0), foot(-1.0)) else {
        return Err(not(format!(
            "{} of its {} ends are in the lowest fifth of its height, not one on each side",
            low.len(),
            ends.len()
        )));
    };
    let high: Vec<usize> = ends
        .iter()
        .copied()
        .filter(|&i| at(i).y > lo.y + 0.55 * height)
        .collect();
    let head = high
        .iter()
        .copied()
        .filter(|&i| (at(i).x - cx).abs() < 0.12 * height)
        .max_by(|&a, &b| at(a).y.total_cmp(&at(b).y))
        .ok_or_else(|| not("no end near the middle in the upper half of its height (a head)"))?;
    let hand = |side: f64| {
        ends.iter()
            .copied()
            .filter(|&i| i != head && !low.contains(&i))
            .filter(|&i| (at(i).x - cx) * side > 0.08 * height)
            .max_by(|&a, &b| ((at(a).x - cx) * side).total_cmp(&((at(b).x - cx) * side)))
    };
    let (Some(hand_l), Some(hand_r)) = (hand(1.0), hand(-1.0)) else {
        return Err(not(
            "no end on each side away from the middle above the feet (hands)",
        ));
    };
    let none = || not("the curve skeleton's ends are in several pieces");
    let pelvis = median(tree, foot_l, foot_r, head).ok_or_else(none)?;
    let neck = median(tree, hand_l, hand_r, head).ok_or_else(none)?;
    let arm_root = |h: usize, f: usize| median(tree, h, head, f).ok_or_else(none);
    let (root_l, root_r) = (arm_root(hand_l, foot_l)?, arm_root(hand_r, foot_r)?);
    if at(neck).y <= at(pelvis).y {
        return Err(not("the arms join the body below the legs"));
    }
    let line = |a: usize, b: usize| -> Result<Polyline, HumanoidError> {
        let p = tree.path(a, b).ok_or_else(none)?;
        Ok(Polyline::new(tree, &frame, &p))
    };
    let trunk = line(pelvis, neck)?;
    let neck_head = line(neck, head)?;
    // The trunk's radius: the median over its nodes.
    let mut radii = trunk.radius.clone();
    radii.sort_by(f64::total_cmp);
    let trunk_radius = radii[radii.len() / 2];
    let pelvis_y = at(pelvis).y;

    let mut place: Vec<(String, DVec3)> = Vec::new();
    // Both legs first: the hips' height is where the legs part (the crotch).
    let mut paths = Vec::new();
    for foot_end in [foot_l, foot_r] {
        let leg = line(pelvis, foot_end)?;
        let len = leg.length();
        // The ankle: where the path comes down to the ankle's height above the sole
        // (0.045 of the height; Drillis and Contini give 0.039 to the malleolus), else
        // where the leg turns into the foot.
        let ankle_s = leg
            .arc_at_height(lo.y + ANKLE * height)
            .unwrap_or_else(|| leg.corner(0.5 * len, len).0);
        paths.push((leg, ankle_s));
    }
    let ankle_y = paths
        .iter()
        .map(|(l, s)| l.point(*s).y)
        .fold(f64::INFINITY, f64::min);
    let drop = (pelvis_y - ankle_y).max(1e-9);
    // The thighs: the legs' paths between 30 % and 70 % of the way down.
    let (y0, y1) = (pelvis_y - 0.3 * drop, pelvis_y - 0.7 * drop);
    let mut thigh_r: Vec<f64> = paths
        .iter()
        .flat_map(|(l, _)| {
            l.points
                .iter()
                .zip(&l.radius)
                .filter(|(p, _)| p.y <= y0 && p.y >= y1)
                .map(|(_, &r)| r)
        })
        .collect();
    thigh_r.sort_by(f64::total_cmp);
    let thigh_radius = thigh_r
        .get(thigh_r.len() / 2)
        .copied()
        .unwrap_or(0.05 * height);
    // The crotch: going down from the pelvis, the first height where the mesh's
    // horizontal section around the two legs' paths is two loops, not one.
    let apart = |y: f64| -> bool {
        let loops = || {
            let (a, b) = (paths[0].0.at_height(y)?, paths[1].0.at_height(y)?);
            Some((cuts.level(y, a, height)?, cuts.level(y, b, height)?))
        };
        loops().is_some_and(|(ca, cb)| ca.centre.distance(cb.centre) > 1e-9 * height)
    };
    // Else (a skirt, legs that touch all the way down), where the legs' paths are two
    // thighs' radii apart.
    let paths_apart = |y: f64| match (paths[0].0.at_height(y), paths[1].0.at_height(y)) {
        (Some(a), Some(b)) => DVec3::new(a.x - b.x, 0.0, a.z - b.z).length() >= 2.0 * thigh_radius,
        _ => false,
    };
    let steps = 200;
    let down = || (0..=steps).map(|k| pelvis_y - 0.5 * drop * k as f64 / steps as f64);
    // The hip joints a hundredth of the height above the surface's crotch (0.005 to
    // 0.018 on the four bodies measured, generated and real; the paths' parting, the
    // first rule, was 0.3 to 3.3 % off); at the paths' parting where the surface has
    // none.
    let hip_y = down()
        .find(|&y| apart(y))
        .map(|y| y + 0.01 * height)
        .or_else(|| down().find(|&y| paths_apart(y)))
        .unwrap_or(pelvis_y)
        .min(pelvis_y);
    // The centres of a leg's horizontal sections at heights `ys`, each around the
    // curve's point at its height, where the section is the leg's alone (no wider than
    // two thighs' radii: not merged with the other leg or a hand).
    let widest = 2.0 * thigh_radius;
    let centres = |leg: &Polyline, ys: &mut dyn Iterator<Item = f64>| -> Vec<DVec3> {
        ys.filter_map(|y| {
            let near = leg.at_height(y)?;
            let c = cuts.level(y, near, widest)?;
            (c.reach <= widest).then_some(c.centre)
        })
        .collect()
    };
    let mut legs = Vec::new();
    for ((side, _), (leg, ankle_s)) in [("Left", foot_l), ("Right", foot_r)]
        .into_iter()
        .zip(&paths)
    {
        let (leg, ankle_s) = (leg, *ankle_s);
        let len = leg.length();
        let ankle = leg.point(ankle_s);
        // The leg's axis: its sections' centres from the hips' height to the ankle's
        // (the curve's nodes lean toward the crotch, where the legs' curves meet, and
        // toward the foot).
        let fall = hip_y - ankle.y;
        let axis = centres(
            leg,
            &mut heights(hip_y - 0.1 * fall, ankle.y + 0.1 * fall, 16),
        );
        // The axis' centres with heights from `y0` to `y1`.
        let between = |y0: f64, y1: f64| -> Vec<DVec3> {
            axis.iter()
                .copied()
                .filter(|p| p.y >= y0 && p.y <= y1)
                .collect()
        };
        // The thigh's line, fitted to the axis above the knee, taken to the hips' height.
        let thigh = between(hip_y - 0.45 * fall, hip_y - 0.15 * fall);
        let hip = line_through(&thigh, hip_y)
            .or_else(|| leg.line_at(y1, y0, hip_y))
            .unwrap_or_else(|| leg.point(0.15 * len));
        let hip = DVec3::new(hip.x, hip_y, hip.z);
        // The knee: where the axis bends between hip and ankle (only in its middle
        // half: it turns at its ends into the pelvis and foot), or halfway.
        // (Three sections at least: a mesh whose legs cannot be cut keeps halfway.)
        let bend = (axis.len() > 2).then(|| {
            let axis = Polyline::through(axis.clone());
            let span = axis.length();
            let (s, d) = axis.corner(0.0, span);
            (
                axis.point(s),
                d > BENT * height && (s - 0.5 * span).abs() < 0.25 * span,
            )
        });
        let bent = bend.filter(|b| b.1).map(|b| b.0);
        let knee_y = bent.map_or(0.5 * (hip.y + ankle.y), |p| p.y);
        // The ankle on the shin's line (its sections' centres over the middle half of
        // the shin) at the ankle's height: the curve's path turns toward the toes above
        // the ankle, drawn by the foot's mass (2.7 to 9 % of the height forward of the
        // joint).
        let reach = knee_y - ankle.y;
        let (s0, s1) = (ankle.y + 0.25 * reach, knee_y - 0.25 * reach);
        let shin = between(s0, s1);
        let ankle = line_through(&shin, ankle.y)
            .or_else(|| leg.line_at(s0, s1, ankle.y))
            .unwrap_or(ankle);
        let knee = if let Some(p) = bent {
            p
        } else {
            // On the leg's axis at the knee's height: its section's centre there.
            centres(leg, &mut std::iter::once(knee_y))
                .pop()
                .unwrap_or_else(|| hip.lerp(ankle, 0.5))
        };
        // The toes' tip: the foot's point farthest forward (the mesh below the ankle,
        // on this side, within a foot's length of it); the toe base halfway there
        // from the ankle (0.47 to 0.54 of the way on the skeletons measured, the path
        // of the curve often stopping short or at the heel), at the centre of the
        // foot's section across it.
        let sign = if side == "Left" { 1.0 } else { -1.0 };
        let flat = |p: DVec3| DVec3::new(p.x, 0.0, p.z);
        let tip = cuts
            .points()
            .iter()
            .filter(|p| p.y < ankle.y && (p.x - cx) * sign > 0.0)
            .filter(|p| flat(**p - ankle).length() < 0.3 * height)
            .max_by(|a, b| a.z.total_cmp(&b.z))
            .copied()
            .unwrap_or_else(|| leg.point(len));
        let toe_near = ankle.lerp(tip, 0.5);
        let toe = flat(tip - ankle)
            .try_normalize()
            .and_then(|along| cuts.cut(toe_near, along, toe_near, 0.1 * height))
            .map_or(toe_near, |c| c.centre);
        place.push((format!("{side}UpLeg"), hip));
        place.push((format!("{side}Leg"), knee));
        place.push((format!("{side}Foot"), ankle));
        place.push((format!("{side}ToeBase"), toe));
        place.push((format!("{side}ToeBaseEnd"), DVec3::new(tip.x, toe.y, tip.z)));
        legs.push((hip, knee, ankle));
    }
    let hips = 0.5 * (legs[0].0 + legs[1].0);
    // Spine, chest and neck along the trunk from the hips' height to where the arms
    // join, in the body's plane of symmetry (the template's spine lies in it; the
    // curve's junction of the arms often leans to one side, toward the arm whose
    // branch the contraction reached first): across, they take the hips' middle.
    let mid = |p: DVec3| DVec3::new(hips.x, p.y, p.z);
    let trunk_from = trunk.first(0.0, |p| p.y >= hips.y).unwrap_or(0.0);
    let span = trunk.length() - trunk_from;
    let neck_p = mid(trunk.point(trunk.length()));
    place.push(("Spine".into(), mid(trunk.point(trunk_from + 0.3 * span))));
    place.push(("Chest".into(), mid(trunk.point(trunk_from + 0.65 * span))));
    // Neck and head where the neck's own section ends, below and above; else the
    // arms' junction and the curve's narrowest node of the neck.
    let (neck, head) = match neck_ends(&cuts, &neck_head, height) {
        Some((n, h)) => (mid(n), mid(h)),
        None => {
            let head_s = neck_head
                .narrowest(0.1 * neck_head.length(), 0.6 * neck_head.length())
                .unwrap_or(0.35 * neck_head.length());
            (neck_p, neck_head.point(head_s))
        }
    };
    place.push(("Neck".into(), neck));
    place.push(("Head".into(), head));
    place.push(("HeadEnd".into(), neck_head.point(neck_head.length())));
    // The shoulders. The curve's rule: on each arm's path, where its thickness comes
    // down to the arm's (the median over the path's outer half, the hand excepted),
    // going out from the trunk; the trunk's nodes gather the chest and are thicker.
    // The mesh's, where its sections can be followed (`arm_axis`): at the first step
    // of the section's radius past where the arm leaves the chest (a segmented
    // figure's shoulder, a generated body's long clavicle), else the farther out of
    // there and of the curve's rule (where the arm leaves the chest, the shoulder's
    // centre is hidden in it on a body with short clavicles; the curve's thickness
    // errs only inward). Each arm: its side, the line its joints go on, the sign of
    // its side, the shoulder's distance from the plane of symmetry, and whether the
    // line is the mesh's axis.
    let w = 0.01 * height;
    let mut limbs = Vec::new();
    for (side, hand_end, root, sign) in [
        ("Left", hand_l, root_l, 1.0),
        ("Right", hand_r, root_r, -1.0),
    ] {
        let arm = line(root, hand_end)?;
        let len = arm.length();
        let mut outer: Vec<f64> = arm
            .at
            .iter()
            .zip(&arm.radius)
            .filter(|(&s, _)| s > 0.4 * len && s < 0.75 * len)
            .map(|(_, &r)| r)
            .collect();
        outer.sort_by(f64::total_cmp);
        let arm_radius = outer.get(outer.len() / 2).copied().unwrap_or(0.0);
        let axis_x = at(root).x;
        let by_width = arm
            .at
            .iter()
            .zip(&arm.radius)
            .find(|(_, &r)| r <= SHOULDER_WIDTH * arm_radius)
            .map(|(&s, _)| s);
        let s = by_width
            .or_else(|| arm.first(0.0, |p| (p.x - axis_x) * sign >= trunk_radius))
            .unwrap_or(0.0)
            .min(0.5 * len);
        let out_of = |line: &Polyline, s: f64| (line.point(s).x - hips.x) * sign;
        let on_curve = out_of(&arm, s);
        match arm_axis(&cuts, &arm, s + 0.4 * (arm.length() - s), height) {
            Some(axis) => {
                let lateral = match axis.steps(1.5 * w, 10.0 * w, w, STEP).first() {
                    Some(&t) => out_of(&axis, t),
                    None => out_of(&axis, 0.0).max(on_curve),
                };
                limbs.push((side, axis, sign, lateral, true));
            }
            None => limbs.push((side, arm, sign, on_curve, false)),
        }
    }
    // Both at the same distance from the plane of symmetry, the farther of the two:
    // each rule errs inward more often than out (the curve's thickness only inward,
    // where the chest's nodes reach onto the arm, as they do on one side more than the
    // other: 2 to 10 % of the height on the bodies measured).
    let lateral = limbs.iter().map(|l| l.3).fold(f64::NEG_INFINITY, f64::max);
    let mut arms = Vec::new();
    for (side, arm, sign, _, mesh) in limbs {
        let shoulder_s = arm
            .reaches(0.0, |p| (p.x - hips.x) * sign, lateral)
            .unwrap_or(0.0)
            .min(0.5 * arm.length());
        let shoulder = arm.point(shoulder_s);
        let reach = arm.length() - shoulder_s;
        // On the mesh's axis, wrist and elbow at the step of the section's radius
        // nearest where the proportions put them (a generated body's and a segmented
        // figure's limbs change thickness at their joints), if there is one.
        let step_near = |s: f64, within: f64| {
            if !mesh {
                return s;
            }
            arm.steps(s - within, s + within, w, STEP)
                .into_iter()
                .min_by(|a, b| (a - s).abs().total_cmp(&(b - s).abs()))
                .unwrap_or(s)
        };
        // Upper arm, forearm and hand: 0.186, 0.146, 0.108 of the height.
        let wrist_s = step_near(
            shoulder_s + reach * (0.186 + 0.146) / (0.186 + 0.146 + 0.108),
            5.0 * w,
        );
        let span = wrist_s - shoulder_s;
        let (bend_s, bend) = arm.corner(shoulder_s, wrist_s);
        let elbow_s =
            if bend > BENT * height && (bend_s - shoulder_s - 0.5 * span).abs() < 0.25 * span {
                bend_s
            } else {
                step_near(
                    shoulder_s + (wrist_s - shoulder_s) * 0.186 / (0.186 + 0.146),
                    5.0 * w,
                )
            };
        let clavicle = neck_p.lerp(shoulder, 0.25);
        place.push((format!("{side}Shoulder"), clavicle));
        place.push((format!("{side}Arm"), shoulder));
        place.push((format!("{side}ForeArm"), arm.point(elbow_s)));
        place.push((format!("{side}Hand"), arm.point(wrist_s)));
        place.push((format!("{side}HandEnd"), arm.point(arm.length())));
        arms.push((
            shoulder,
            arm.point(elbow_s),
            arm.point(wrist_s),
            arm.length() - shoulder_s,
        ));
    }
    place.push(("Hips".into(), hips));
    // Rest pose from the upper arms' angle below horizontal.
    let droop = arms
        .iter()
        .map(|(s, e, _, _)| {
            let d = (*e - *s).normalize_or_zero();
            (-d.y).clamp(-1.0, 1.0).asin().to_degrees()
        })
        .sum::<f64>()
        / 2.0;
    let rest_pose = if droop < 25.0 {
        RestPose::TPose
    } else if droop < 65.0 {
        RestPose::APose
    } else {
        RestPose::ArmsDown
    };
    // Confidence: left against right, and limbs against the height.
    let agree = |a: f64, b: f64| (a.min(b) / a.max(b).max(1e-300)).clamp(0.0, 1.0);
    let leg_len = |l: &(DVec3, DVec3, DVec3)| l.0.distance(l.1) + l.1.distance(l.2);
    let (ll, lr) = (leg_len(&legs[0]), leg_len(&legs[1]));
    let (al, ar) = (arms[0].3, arms[1].3);
    let plausible = |x: f64, lo: f64, hi: f64| {
        if x < lo {
            x / lo
        } else if x > hi {
            hi / x
        } else {
            1.0
        }
    };
    let confidence = agree(ll, lr)
        * agree(al, ar)
        * plausible(0.5 * (ll + lr) / height, 0.35, 0.6)
        * plausible(0.5 * (al + ar) / height, 0.3, 0.5);
    // In template order, with the five ends after their limbs' last joints.
    let find = |name: &str| {
        place
            .iter()
            .find(|p| p.0 == name)
            .map(|p| (back * p.1).as_vec3())
            .expect("every template joint placed")
    };
    let mut joints: Vec<PlacedJoint> = Vec::new();
    let index = |joints: &Vec<PlacedJoint>, name: &str| joints.iter().position(|j| j.name == name);
    for (name, parent) in TEMPLATE {
        let parent = parent.map(|p| index(&joints, p).expect("parents first"));
        joints.push(PlacedJoint {
            name: name.into(),
            parent,
            position: find(name),
            end_site: false,
        });
        let end = match name {
            "Head" | "LeftHand" | "RightHand" | "LeftToeBase" | "RightToeBase" => {
                format!("{name}End")
            }
            _ => continue,
        };
        let parent = Some(joints.len() - 1);
        joints.push(PlacedJoint {
            position: find(&end),
            name: end,
            parent,
            end_site: true,
        });
    }
    Ok(Humanoid {
        joints,
        rest_pose,
        confidence,
        height,
    })
}
