//! A two-level volume tree over posed capsules, for rays: the capsules split top down
//! (by the surface area heuristic, see [`split`]) into clusters of at most eight,
//! each cluster a bounding box and its capsules stored lane by lane. A ray tests
//! every cluster's box (eight lanes at a time), visits the clusters it enters in
//! their order, skips those that begin beyond the nearest hit so far, and tests a
//! cluster's eight capsules in one branch-free pass (AVX2 where the processor has
//! it). For a body of thirty bones that is four boxes and one or two clusters a ray,
//! instead of the pointer chasing of a binary tree. Visiting the entered clusters
//! nearest first, to stop at the first beyond the best hit, saved visits but cost
//! more in mispredicted branches than it saved: 11 to 12 M rays/s against 13 to 18 on
//! the characters of `volumes_timing`.
//!
//! Rebuilt each time the volumes are posed: 1 to 5 µs for twenty to thirty bones.

#[cfg(target_arch = "x86_64")]
use super::capsule::ray_lanes_avx2;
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
    extents: Vec<Extent>,
    sweep: Vec<f32>,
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
        self.extents.clear();
        self.extents.extend(self.capsules.iter().map(|(_, c)| {
            let (lo, hi) = c.bounds();
            Extent {
                centre: (c.a + c.b) * 0.5,
                lo,
                hi,
            }
        }));
        split(&self.extents, &mut order, 0, &mut groups, &mut self.sweep);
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
        self.raycast_lanes::<false>(origin, dir, max_t)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn raycast_avx2(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        self.raycast_lanes::<true>(origin, dir, max_t)
    }

    /// The query itself, inlined into each path so that each is compiled for its
    /// instruction set; `AVX2`: the clusters' capsules by [`ray_lanes_avx2`] (only
    /// from [`CapsuleTree::raycast_avx2`]).
    #[inline(always)]
    fn raycast_lanes<const AVX2: bool>(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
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
                // Plain comparisons, one instruction each (f32::min and max spend
                // three on NaN, which here, 0 × ∞ on a slab's plane, leaves the
                // bound as it was either way).
                for k in 0..3 {
                    let t0 = (group[k][lane] - o[k]) * inv[k];
                    let t1 = (group[3 + k][lane] - o[k]) * inv[k];
                    let (lo, hi) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
                    near = if lo > near { lo } else { near };
                    far = if hi < far { hi } else { far };
                }
                enter[lane] = if near <= far { near } else { f32::INFINITY };
            }
            // Lanes past the last cluster (their inverted boxes give NaN on some rays).
            let live = (self.clusters.len() - g * LANES).min(LANES);
            enter[live..].fill(f32::INFINITY);
            // In order, each box only if it begins before the best hit so far.
            for lane in 0..LANES {
                if enter[lane] > best || enter[lane] == f32::INFINITY {
                    continue;
                }
                let c = &self.clusters[g * LANES + lane];
                let ts = if AVX2 {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: AVX2 is only true in raycast_avx2, whose caller checked.
                    unsafe {
                        ray_lanes_avx2(&c.a, &c.ba, &c.r2, &c.reach, o, d)
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    unreachable!()
                } else {
                    std::array::from_fn(|l| {
                        let oa = [o[0] - c.a[0][l], o[1] - c.a[1][l], o[2] - c.a[2][l]];
                        let ba = [c.ba[0][l], c.ba[1][l], c.ba[2][l]];
                        let t = ray_lane(oa, ba, c.r2[l], c.reach[l], d);
                        if c.r2[l] >= 0.0 {
                            t
                        } else {
                            f32::INFINITY
                        }
                    })
                };
                let (l, t) = nearest::<AVX2>(&ts);
                if t <= best && t < f32::INFINITY {
                    best = t;
                    hit = Some(Hit {
                        joint: c.joint[l] as usize,
                        t,
                    });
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

/// The smallest of eight values (`+∞` if all are) and the first lane that holds it.
/// `AVX2`: in registers, by three pairwise minima and a mask (the caller has AVX2);
/// else one lane after another.
#[inline(always)]
fn nearest<const AVX2: bool>(v: &[f32; LANES]) -> (usize, f32) {
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        use std::arch::x86_64::*;
        // SAFETY: AVX2 is only true on the path its caller checked.
        return unsafe {
            let x = _mm256_loadu_ps(v.as_ptr());
            let m = _mm256_min_ps(x, _mm256_permute2f128_ps::<1>(x, x));
            let m = _mm256_min_ps(m, _mm256_permute_ps::<0b0100_1110>(m));
            let m = _mm256_min_ps(m, _mm256_permute_ps::<0b1011_0001>(m));
            let t = _mm256_cvtss_f32(m);
            let eq = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(x, m)) as u32;
            ((eq.trailing_zeros() as usize).min(LANES - 1), t)
        };
    }
    let (mut lane, mut t) = (0, f32::INFINITY);
    for (l, &e) in v.iter().enumerate() {
        if e < t {
            (lane, t) = (l, e);
        }
    }
    (lane, t)
}

/// A capsule's box and centre, what the splits sort and grow by.
#[derive(Debug, Clone, Copy)]
struct Extent {
    centre: Vec3,
    lo: Vec3,
    hi: Vec3,
}

/// Splits `order[..]` (indices into `caps`, starting at `offset` of the whole order)
/// into runs of at most eight, pushed as (first, count). Each split is the one, along
/// any axis (the capsules sorted by their centres), that keeps the fewest clusters
/// and least box surface, `Σ area(box) × clusters`: a ray enters a box with a
/// chance in proportion to its area (the surface area heuristic). Halving at the
/// median of the longest side gave the Fox boxes that overlap and rays that enter
/// 1.9 clusters on average.
fn split(
    caps: &[Extent],
    order: &mut [u32],
    offset: usize,
    out: &mut Vec<(usize, usize)>,
    sweep: &mut Vec<f32>,
) {
    let n = order.len();
    if n <= LANES {
        if n > 0 {
            out.push((offset, n));
        }
        return;
    }
    let clusters = |k: usize| k.div_ceil(LANES);
    let area = |(lo, hi): (Vec3, Vec3)| {
        let e = (hi - lo).max(Vec3::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    };
    let centre = |i: u32, axis: usize| caps[i as usize].centre[axis];
    let grow = |b: (Vec3, Vec3), i: u32| {
        let e = &caps[i as usize];
        (b.0.min(e.lo), b.1.max(e.hi))
    };
    let empty = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    let fewest = clusters(n);
    let mut best = (f32::INFINITY, 0, n / 2);
    for axis in 0..3 {
        order.sort_unstable_by(|&a, &b| centre(a, axis).total_cmp(&centre(b, axis)));
        // sweep[k]: the area of the box around order[k..], times its clusters.
        sweep.clear();
        sweep.resize(n + 1, 0.0);
        let mut b = empty;
        for k in (1..n).rev() {
            b = grow(b, order[k]);
            sweep[k] = area(b) * clusters(n - k) as f32;
        }
        let mut b = empty;
        for k in 1..n {
            b = grow(b, order[k - 1]);
            if clusters(k) + clusters(n - k) != fewest {
                continue;
            }
            let cost = area(b) * clusters(k) as f32 + sweep[k];
            if cost < best.0 {
                best = (cost, axis, k);
            }
        }
    }
    let (_, axis, mid) = best;
    if axis != 2 {
        order.sort_unstable_by(|&a, &b| centre(a, axis).total_cmp(&centre(b, axis)));
    }
    let (left, right) = order.split_at_mut(mid);
    split(caps, left, offset, out, sweep);
    split(caps, right, offset + mid, out, sweep);
}
