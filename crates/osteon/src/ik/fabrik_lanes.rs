//! FABRIK for eight targets of one chain at once ([`super::solve_many`]): the point
//! passes of [`super::fabrik`] run in eight lanes side by side (one target a lane,
//! structure of arrays), so that they cost the processor's throughput instead of the
//! latency of one long dependent chain of square roots and divisions. A lane that
//! reaches its aim or stalls keeps its points as they are and drops out; the rest go on.
//! Each lane's points are then turned into rotations, and finished, exactly as one
//! FABRIK solve does ([`super::fabrik::finish_points`]). Free joints only: with limits
//! every pass goes through the rotations, one target at a time.

use super::{Base, ChainSolver, Solution, SolveOptions};
use glam::{Quat, Vec3};

pub(crate) const LANES: usize = 8;
type Lane = [f32; LANES];

/// Points of the chain in lanes: `x[k][l]` is joint k's x for target l.
#[derive(Debug, Clone)]
struct LanePoints {
    x: Vec<Lane>,
    y: Vec<Lane>,
    z: Vec<Lane>,
}

impl LanePoints {
    fn new(n: usize) -> LanePoints {
        LanePoints {
            x: vec![[0.0; LANES]; n],
            y: vec![[0.0; LANES]; n],
            z: vec![[0.0; LANES]; n],
        }
    }

    fn get(&self, k: usize, l: usize) -> Vec3 {
        Vec3::new(self.x[k][l], self.y[k][l], self.z[k][l])
    }

    /// Lane `l` of `from` copied into lane `l` of `self`.
    fn keep(&mut self, from: &LanePoints, l: usize) {
        for k in 0..self.x.len() {
            self.x[k][l] = from.x[k][l];
            self.y[k][l] = from.y[k][l];
            self.z[k][l] = from.z[k][l];
        }
    }
}

/// Scratch for lane solves of one chain: the running points and each lane's points as
/// they were when it ended.
#[derive(Debug, Clone)]
pub(crate) struct Lanes {
    run: LanePoints,
    kept: LanePoints,
}

impl Lanes {
    pub(crate) fn new(n: usize) -> Lanes {
        Lanes {
            run: LanePoints::new(n),
            kept: LanePoints::new(n),
        }
    }
}

/// One backward and one forward pass in every lane, and each lane's distance from its
/// tip to its target after it (`b + l (a - b)/|a - b|`, straight up when `a = b`).
#[inline(always)]
fn passes_body(p: &mut LanePoints, lengths: &[f32], root: Vec3, t: &[Lane; 3], err: &mut Lane) {
    #[inline(always)]
    fn step(a: [&mut Lane; 3], b: [&Lane; 3], len: f32) {
        let [ax, ay, az] = a;
        for l in 0..LANES {
            let (dx, dy, dz) = (ax[l] - b[0][l], ay[l] - b[1][l], az[l] - b[2][l]);
            let d2 = dx * dx + dy * dy + dz * dz;
            let ok = d2 > 1e-30;
            let r = if ok { len / d2.sqrt() } else { 0.0 };
            ax[l] = b[0][l] + dx * r;
            ay[l] = b[1][l] + if ok { dy * r } else { len };
            az[l] = b[2][l] + dz * r;
        }
    }
    let n = p.x.len();
    p.x[n - 1] = t[0];
    p.y[n - 1] = t[1];
    p.z[n - 1] = t[2];
    for k in (0..n - 1).rev() {
        let (xa, xb) = p.x.split_at_mut(k + 1);
        let (ya, yb) = p.y.split_at_mut(k + 1);
        let (za, zb) = p.z.split_at_mut(k + 1);
        step(
            [&mut xa[k], &mut ya[k], &mut za[k]],
            [&xb[0], &yb[0], &zb[0]],
            lengths[k],
        );
    }
    p.x[0] = [root.x; LANES];
    p.y[0] = [root.y; LANES];
    p.z[0] = [root.z; LANES];
    for k in 0..n - 1 {
        let (xa, xb) = p.x.split_at_mut(k + 1);
        let (ya, yb) = p.y.split_at_mut(k + 1);
        let (za, zb) = p.z.split_at_mut(k + 1);
        step(
            [&mut xb[0], &mut yb[0], &mut zb[0]],
            [&xa[k], &ya[k], &za[k]],
            lengths[k],
        );
    }
    for l in 0..LANES {
        let (dx, dy, dz) = (
            p.x[n - 1][l] - t[0][l],
            p.y[n - 1][l] - t[1][l],
            p.z[n - 1][l] - t[2][l],
        );
        err[l] = (dx * dx + dy * dy + dz * dz).sqrt();
    }
}

/// [`passes_body`] in AVX2 registers, one register a coordinate of eight lanes, with
/// the reciprocal square root and one Newton step (as [`crate::math::inv_sqrt`]) for
/// `1/|a - b|`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn passes_avx2(
    p: &mut LanePoints,
    lengths: &[f32],
    root: Vec3,
    t: &[Lane; 3],
    e: &mut Lane,
) {
    use std::arch::x86_64::*;
    #[inline(always)]
    unsafe fn load(v: &Lane) -> __m256 {
        _mm256_loadu_ps(v.as_ptr())
    }
    #[inline(always)]
    unsafe fn store(v: &mut Lane, x: __m256) {
        _mm256_storeu_ps(v.as_mut_ptr(), x)
    }
    /// `b + len (a - b)/|a - b|`, straight up when `a = b`.
    #[inline(always)]
    unsafe fn step(a: [__m256; 3], b: [__m256; 3], len: f32) -> [__m256; 3] {
        let d = [
            _mm256_sub_ps(a[0], b[0]),
            _mm256_sub_ps(a[1], b[1]),
            _mm256_sub_ps(a[2], b[2]),
        ];
        let d2 = _mm256_fmadd_ps(
            d[0],
            d[0],
            _mm256_fmadd_ps(d[1], d[1], _mm256_mul_ps(d[2], d[2])),
        );
        let y = _mm256_rsqrt_ps(d2);
        // y (3 - x y²) / 2, times the length.
        let half = _mm256_mul_ps(_mm256_set1_ps(0.5 * len), y);
        let r = _mm256_mul_ps(
            half,
            _mm256_fnmadd_ps(_mm256_mul_ps(d2, y), y, _mm256_set1_ps(3.0)),
        );
        let ok = _mm256_cmp_ps::<_CMP_GT_OQ>(d2, _mm256_set1_ps(1e-30));
        let r = _mm256_and_ps(r, ok);
        let up = _mm256_andnot_ps(ok, _mm256_set1_ps(len));
        [
            _mm256_fmadd_ps(d[0], r, b[0]),
            _mm256_add_ps(_mm256_fmadd_ps(d[1], r, b[1]), up),
            _mm256_fmadd_ps(d[2], r, b[2]),
        ]
    }
    let n = p.x.len();
    let mut next = [load(&t[0]), load(&t[1]), load(&t[2])];
    store(&mut p.x[n - 1], next[0]);
    store(&mut p.y[n - 1], next[1]);
    store(&mut p.z[n - 1], next[2]);
    for k in (0..n - 1).rev() {
        let a = [load(&p.x[k]), load(&p.y[k]), load(&p.z[k])];
        next = step(a, next, lengths[k]);
        store(&mut p.x[k], next[0]);
        store(&mut p.y[k], next[1]);
        store(&mut p.z[k], next[2]);
    }
    let mut prev = [
        _mm256_set1_ps(root.x),
        _mm256_set1_ps(root.y),
        _mm256_set1_ps(root.z),
    ];
    store(&mut p.x[0], prev[0]);
    store(&mut p.y[0], prev[1]);
    store(&mut p.z[0], prev[2]);
    for k in 0..n - 1 {
        let a = [load(&p.x[k + 1]), load(&p.y[k + 1]), load(&p.z[k + 1])];
        prev = step(a, prev, lengths[k]);
        store(&mut p.x[k + 1], prev[0]);
        store(&mut p.y[k + 1], prev[1]);
        store(&mut p.z[k + 1], prev[2]);
    }
    let d = [
        _mm256_sub_ps(prev[0], load(&t[0])),
        _mm256_sub_ps(prev[1], load(&t[1])),
        _mm256_sub_ps(prev[2], load(&t[2])),
    ];
    let d2 = _mm256_fmadd_ps(
        d[0],
        d[0],
        _mm256_fmadd_ps(d[1], d[1], _mm256_mul_ps(d[2], d[2])),
    );
    store(e, _mm256_sqrt_ps(d2));
}

fn passes(p: &mut LanePoints, lengths: &[f32], root: Vec3, t: &[Lane; 3], e: &mut Lane) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx2() {
        // SAFETY: the processor has AVX2 and FMA (checked just above).
        return unsafe { passes_avx2(p, lengths, root, t, e) };
    }
    passes_body(p, lengths, root, t, e)
}

/// Solves `targets` (1 to [`LANES`], all within reach of the chain's first joint)
/// from `start`: `out` gets the chain's local rotations target by target, `solutions`
/// how each ended. Allocates nothing.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    s: &mut ChainSolver,
    lanes: &mut Lanes,
    base: &Base,
    start: &[Quat],
    targets: &[Vec3],
    o: &SolveOptions,
    out: &mut [Quat],
    solutions: &mut [Solution],
) {
    let n = start.len();
    let m = targets.len();
    s.forward(base, start);
    let root = s.pos[0];
    // Lanes past the last target repeat it (their results are not kept).
    let mut t = [[0.0f32; LANES]; 3];
    for l in 0..LANES {
        let g = targets[l.min(m - 1)];
        (t[0][l], t[1][l], t[2][l]) = (g.x, g.y, g.z);
    }
    let run = &mut lanes.run;
    for k in 0..n {
        run.x[k] = [s.pos[k].x; LANES];
        run.y[k] = [s.pos[k].y; LANES];
        run.z[k] = [s.pos[k].z; LANES];
    }
    let aim = super::fabrik::aim(s, o);
    let mut err = [0.0f32; LANES];
    // Each lane: the iteration it ended at (its points kept), or still running.
    let mut ended: [Option<usize>; LANES] = [None; LANES];
    for l in 0..LANES {
        err[l] = s.pos[n - 1].distance(targets[l.min(m - 1)]);
        if err[l] <= aim || l >= m {
            ended[l] = Some(0);
            lanes.kept.keep(&lanes.run, l);
        }
    }
    let mut it = 0;
    while it < o.iterations && ended.iter().any(|e| e.is_none()) {
        it += 1;
        let before = err;
        passes(&mut lanes.run, &s.lengths, root, &t, &mut err);
        for l in 0..LANES {
            let stop = err[l] <= aim || err[l] > 0.8 * before[l] || it == o.iterations;
            if ended[l].is_none() && stop {
                ended[l] = Some(it);
                lanes.kept.keep(&lanes.run, l);
            }
        }
    }
    // The rotations start from the first joint's frame (the rest of the chain is
    // placed as they go): the same for every lane.
    let (pos0, world0) = (s.pos[0], s.world[0]);
    for l in 0..m {
        for k in 0..n {
            s.points[k] = lanes.kept.get(k, l);
        }
        let local = &mut out[l * n..(l + 1) * n];
        local.copy_from_slice(start);
        (s.pos[0], s.world[0]) = (pos0, world0);
        let done = ended[l].unwrap_or(it);
        solutions[l] = super::fabrik::finish_points(s, base, local, targets[l], o, done);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 passes (reciprocal square root) and the portable ones (square root and
    /// division) move the points alike, pass after pass.
    #[test]
    fn avx2_and_portable_passes_agree() {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            let n = 11;
            let lengths: Vec<f32> = (0..n - 1).map(|k| 0.5 + 0.1 * k as f32).collect();
            let mut a = LanePoints::new(n);
            for k in 0..n {
                for l in 0..LANES {
                    let x = (k * 7 + l * 3) as f32;
                    a.x[k][l] = (0.3 * x).sin() * k as f32;
                    a.y[k][l] = (0.7 * x).cos();
                    // A lane with two joints on one point: the straight-up case.
                    a.z[k][l] = if l == 5 && k == 4 { a.z[3][5] } else { 0.1 * x };
                }
            }
            a.x[4][5] = a.x[3][5];
            a.y[4][5] = a.y[3][5];
            let mut b = a.clone();
            let mut t = [[0.0f32; LANES]; 3];
            for l in 0..LANES {
                (t[0][l], t[1][l], t[2][l]) = (1.0 + l as f32 * 0.4, 2.0 - 0.3 * l as f32, 0.5);
            }
            let root = Vec3::new(0.1, -0.2, 0.3);
            let (mut ea, mut eb) = ([0.0f32; LANES], [0.0f32; LANES]);
            for _ in 0..5 {
                unsafe { passes_avx2(&mut a, &lengths, root, &t, &mut ea) };
                passes_body(&mut b, &lengths, root, &t, &mut eb);
                for k in 0..n {
                    for l in 0..LANES {
                        assert!(
                            (a.get(k, l) - b.get(k, l)).length() < 1e-4,
                            "joint {k} lane {l}"
                        );
                    }
                }
                for l in 0..LANES {
                    assert!((ea[l] - eb[l]).abs() < 1e-4);
                }
            }
        }
    }
}
