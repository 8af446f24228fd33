//! A two-level volume tree over posed capsules, for rays: the capsules split top down
//! (at the median of their centres along the longest side of their box) into
//! clusters of at most eight, each cluster a bounding box and its capsules stored
//! lane by lane. A ray tests every cluster's box (eight lanes at a time), visits
//! the clusters it enters nearest first, skips those beyond the nearest hit so far,
//! and tests a cluster's eight capsules in one branch-free pass that the compiler
//! vectorises. For a body of thirty bones that is four boxes and one to three
//! clusters a ray, instead of the pointer chasing of a binary tree.
//!
//! Rebuilt each time the volumes are posed: about a microsecond for thirty bones.

use super::capsule::{ray_lane, Capsule};
use glam::Vec3;

/// Capsules a cluster holds.
const LANES: usize = 8;

/// Up to eight capsules, lane by lane: `a`, `b − a`, radius², reach, joint (unused lanes
/// have radius² −1 and never hit).
#[derive(Debug, Clone, Copy)]
struct Cluster {
    a: [[f32; LANES]; 3],
    ba: [[f32; LANES]; 3],
    r2: [f32; LANES],
    /// |b − a| + radius.
    reach: [f32; LANES],
    joint: [u32; LANES],
}

/// The tree; clusters' boxes stored lane by lane in groups of eight.
#[derive(Debug, Clone, Default)]
pub struct CapsuleTree {
    clusters: Vec<Cluster>,
    /// Per group of eight clusters: lo x, y, z then hi x, y, z (unused lanes empty).
    boxes: Vec<[[f32; LANES]; 6]>,
    capsules: Vec<(usize, Capsule)>,
    /// Scratch kept between rebuilds, so that posing allocates nothing once warm.
    order: Vec<u32>,
    groups: Vec<(usize, usize)>,
    cluster_boxes: Vec<(Vec3, Vec3)>,
}

/// The nearest surface a ray meets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub joint: usize,
    /// Distance along the ray (its direction taken as unit).
    pub t: f32,
}

impl CapsuleTree {
    /// Rebuilds the tree over `items` (joint, capsule), keeping its buffers.
    pub fn rebuild(&mut self, items: impl IntoIterator<Item = (usize, Capsule)>) {
        self.capsules.clear();
        self.capsules.extend(items);
        self.clusters.clear();
        self.boxes.clear();
        let n = self.capsules.len();
        let (mut order, mut groups, mut boxes) = (
            std::mem::take(&mut self.order),
            std::mem::take(&mut self.groups),
            std::mem::take(&mut self.cluster_boxes),
        );
        order.clear();
        order.extend(0..n as u32);
        groups.clear();
        boxes.clear();
        split(&self.capsules, &mut order, 0, &mut groups);
        for &(first, count) in &groups {
            let mut c = Cluster {
                a: [[0.0; LANES]; 3],
                ba: [[0.0; LANES]; 3],
                r2: [-1.0; LANES],
                reach: [0.0; LANES],
                joint: [0; LANES],
            };
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            for (lane, &i) in order[first..first + count].iter().enumerate() {
                let (j, cap) = self.capsules[i as usize];
                let ba = cap.b - cap.a;
                for k in 0..3 {
                    c.a[k][lane] = cap.a[k];
                    c.ba[k][lane] = ba[k];
                }
                c.r2[lane] = cap.radius * cap.radius;
                c.reach[lane] = ba.length() + cap.radius;
                c.joint[lane] = j as u32;
                let (l, h) = cap.bounds();
                lo = lo.min(l);
                hi = hi.max(h);
            }
            self.clusters.push(c);
            boxes.push((lo, hi));
        }
        for chunk in boxes.chunks(LANES) {
            // Unused lanes: an inverted box (and masked in the query).
            let mut g = [[f32::INFINITY; LANES]; 6];
            for k in 0..3 {
                g[3 + k] = [f32::NEG_INFINITY; LANES];
            }
            for (lane, (lo, hi)) in chunk.iter().enumerate() {
                for k in 0..3 {
                    g[k][lane] = lo[k];
                    g[3 + k][lane] = hi[k];
                }
            }
            self.boxes.push(g);
        }
        (self.order, self.groups, self.cluster_boxes) = (order, groups, boxes);
    }

    pub fn is_empty(&self) -> bool {
        self.capsules.is_empty()
    }

    /// The posed capsules with their joints.
    pub fn capsules(&self) -> impl Iterator<Item = (usize, &Capsule)> {
        self.capsules.iter().map(|(j, c)| (*j, c))
    }

    /// The nearest capsule `origin + t dir` meets with `0 <= t <= max_t` (`dir` of
    /// unit length). No allocation; AVX2 where the processor has it (twice the
    /// portable path's rate).
    pub fn raycast(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the processor has AVX2 and FMA (checked just above).
            return unsafe { self.raycast_avx2(origin, dir, max_t) };
        }
        self.raycast_lanes(origin, dir, max_t)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn raycast_avx2(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        self.raycast_lanes(origin, dir, max_t)
    }

    /// The query itself, inlined into each path so that each is compiled for its
    /// instruction set.
    #[inline(always)]
    fn raycast_lanes(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        let inv = dir.recip();
        let o = [origin.x, origin.y, origin.z];
        let d = [dir.x, dir.y, dir.z];
        let mut best = max_t;
        let mut hit = None;
        for (g, group) in self.boxes.iter().enumerate() {
            // Entry distances into the group's boxes (∞ where missed).
            let mut enter = [f32::INFINITY; LANES];
            for lane in 0..LANES {
                let mut near = 0.0f32;
                let mut far = best;
                for k in 0..3 {
                    let t0 = (group[k][lane] - o[k]) * inv[k];
                    let t1 = (group[3 + k][lane] - o[k]) * inv[k];
                    near = near.max(t0.min(t1));
                    far = far.min(t0.max(t1));
                }
                enter[lane] = if near <= far { near } else { f32::INFINITY };
            }
            // Lanes past the last cluster (their inverted boxes give NaN on some rays).
            let live = (self.clusters.len() - g * LANES).min(LANES);
            enter[live..].fill(f32::INFINITY);
            // Nearest box first; stop at the first beyond the best hit.
            loop {
                let (mut lane, mut t) = (0, f32::INFINITY);
                for (l, &e) in enter.iter().enumerate() {
                    if e < t {
                        (lane, t) = (l, e);
                    }
                }
                if t > best || t == f32::INFINITY {
                    break;
                }
                enter[lane] = f32::INFINITY;
                let c = &self.clusters[g * LANES + lane];
                let mut ts = [f32::INFINITY; LANES];
                for l in 0..LANES {
                    let oa = [o[0] - c.a[0][l], o[1] - c.a[1][l], o[2] - c.a[2][l]];
                    let ba = [c.ba[0][l], c.ba[1][l], c.ba[2][l]];
                    let t = ray_lane(oa, ba, c.r2[l], c.reach[l], d);
                    ts[l] = if c.r2[l] >= 0.0 { t } else { f32::INFINITY };
                }
                for l in 0..LANES {
                    if ts[l] <= best && ts[l] < f32::INFINITY {
                        best = ts[l];
                        hit = Some(Hit {
                            joint: c.joint[l] as usize,
                            t: ts[l],
                        });
                    }
                }
            }
        }
        hit
    }

    /// [`CapsuleTree::raycast`] for a direction of any length (normalised here; `t`
    /// along the unit direction): what a click's ray or a caller's array gives. `None`
    /// also for a zero or non-finite direction or origin.
    pub fn pick(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        let dir = dir.normalize_or_zero();
        if dir == Vec3::ZERO || !origin.is_finite() {
            return None;
        }
        self.raycast(origin, dir, max_t)
    }

    /// The box around every capsule (empty tree: `None`).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.capsules
            .iter()
            .map(|(_, c)| c.bounds())
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
}

/// Splits `order[..]` (indices into `caps`, starting at `offset` of the whole order)
/// into runs of at most eight, pushed as (first, count).
fn split(
    caps: &[(usize, Capsule)],
    order: &mut [u32],
    offset: usize,
    out: &mut Vec<(usize, usize)>,
) {
    if order.len() <= LANES {
        if !order.is_empty() {
            out.push((offset, order.len()));
        }
        return;
    }
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for &i in order.iter() {
        let (a, b) = caps[i as usize].1.bounds();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let centre = |i: u32| {
        let c = &caps[i as usize].1;
        (c.a[axis] + c.b[axis]) * 0.5
    };
    // Halves of a multiple of eight where that fits, so that clusters stay full.
    let mid = (order.len() / 2).div_ceil(LANES) * LANES;
    let mid = if mid >= order.len() {
        order.len() / 2
    } else {
        mid
    };
    order.select_nth_unstable_by(mid, |&a, &b| centre(a).total_cmp(&centre(b)));
    let (left, right) = order.split_at_mut(mid);
    split(caps, left, offset, out);
    split(caps, right, offset + mid, out);
}
