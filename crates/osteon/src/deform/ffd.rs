//! Free-form deformation (Sederberg and Parry 1986): a lattice of
//! `(l+1) × (m+1) × (n+1)` control points over a box, and every point inside moved by
//! the trivariate Bernstein form of the control points.
//!
//! A point `X` of the box `[min, max]` has local coordinates
//! `(s, t, u) = (X - min) / (max - min)`, each in `[0, 1]`; with
//! `B_i^l(s) = C(l, i) s^i (1 - s)^(l - i)`, the deformed point is
//!
//! `X' = Σ_i Σ_j Σ_k B_i^l(s) B_j^m(t) B_k^n(u) P_ijk`.
//!
//! The rest lattice `P_ijk = min + (i/l, j/m, k/n) ⊙ (max - min)` gives every point back
//! (the Bernstein polynomials sum to 1 and reproduce linear functions); any affine map
//! of the control points moves the points by the same map. The control points are
//! stored `k` fastest: `P[(i (m+1) + j) (n+1) + k]`.
//!
//! As ozz's jobs: [`Lattice::embed`] computes each point's basis values once (validate,
//! allocate), then [`Embedding::deform`] runs on caller-owned buffers without
//! allocating, every frame.

use super::DeformError;
use glam::Vec3;

/// A box and its lattice's divisions `[l, m, n]` (each at least 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    pub min: Vec3,
    pub max: Vec3,
    pub divisions: [usize; 3],
}

impl Lattice {
    pub fn new(min: Vec3, max: Vec3, divisions: [usize; 3]) -> Result<Lattice, DeformError> {
        if !(min.is_finite() && max.is_finite()) || (max - min).min_element() <= 0.0 {
            return Err(DeformError::Box { min, max });
        }
        if divisions.iter().any(|&d| d == 0 || d > 32) {
            return Err(DeformError::Divisions(divisions));
        }
        Ok(Lattice {
            min,
            max,
            divisions,
        })
    }

    /// The box around `points`, grown by `margin` (a fraction of its diagonal) on
    /// every side, so that no point lies on a face.
    pub fn around(
        points: &[Vec3],
        divisions: [usize; 3],
        margin: f32,
    ) -> Result<Lattice, DeformError> {
        let Some(&first) = points.first() else {
            return Err(DeformError::NoPoints);
        };
        let (lo, hi) = points
            .iter()
            .fold((first, first), |(a, b), &p| (a.min(p), b.max(p)));
        let pad = (hi - lo).length().max(1e-6) * margin.max(0.0) + 1e-6;
        Lattice::new(lo - Vec3::splat(pad), hi + Vec3::splat(pad), divisions)
    }

    /// Control points along each axis: `[l+1, m+1, n+1]`.
    pub fn shape(&self) -> [usize; 3] {
        self.divisions.map(|d| d + 1)
    }

    pub fn num_control(&self) -> usize {
        self.shape().iter().product()
    }

    /// The rest lattice: evenly spaced over the box.
    pub fn rest_control(&self) -> Vec<Vec3> {
        let [a, b, c] = self.shape();
        let d = self.divisions.map(|x| x as f32);
        let size = self.max - self.min;
        let mut out = Vec::with_capacity(a * b * c);
        for i in 0..a {
            for j in 0..b {
                for k in 0..c {
                    let f = Vec3::new(i as f32 / d[0], j as f32 / d[1], k as f32 / d[2]);
                    out.push(self.min + f * size);
                }
            }
        }
        out
    }

    /// The local coordinates `(s, t, u)` of `p`.
    pub fn local(&self, p: Vec3) -> Vec3 {
        (p - self.min) / (self.max - self.min)
    }

    /// Whether `p` lies in the box (faces included).
    pub fn contains(&self, p: Vec3) -> bool {
        let s = self.local(p);
        s.min_element() >= 0.0 && s.max_element() <= 1.0
    }

    /// Each point's Bernstein values along the three axes: what deforming needs.
    /// Points outside the box are clamped onto it (the polynomial is not extended
    /// beyond the lattice); [`Embedding::inside`] says which were.
    pub fn embed(&self, points: &[Vec3]) -> Embedding {
        let [a, b, c] = self.shape();
        let width = a + b + c;
        let mut basis = vec![0f32; points.len() * width];
        let mut inside = Vec::with_capacity(points.len());
        for (p, out) in points.iter().zip(basis.chunks_exact_mut(width)) {
            let s = self.local(*p);
            inside.push(s.min_element() >= 0.0 && s.max_element() <= 1.0);
            let s = s.clamp(Vec3::ZERO, Vec3::ONE);
            let (x, rest) = out.split_at_mut(a);
            let (y, z) = rest.split_at_mut(b);
            bernstein(self.divisions[0], s.x as f64, x);
            bernstein(self.divisions[1], s.y as f64, y);
            bernstein(self.divisions[2], s.z as f64, z);
        }
        Embedding {
            shape: self.shape(),
            basis,
            inside,
        }
    }
}

/// `B_i^d(s)` for `i = 0..=d` into `out`, in f64 then rounded.
fn bernstein(d: usize, s: f64, out: &mut [f32]) {
    let mut binom = 1.0f64;
    for (i, o) in out.iter_mut().enumerate() {
        if i > 0 {
            binom = binom * (d + 1 - i) as f64 / i as f64;
        }
        *o = (binom * s.powi(i as i32) * (1.0 - s).powi((d - i) as i32)) as f32;
    }
}

/// Points embedded in a lattice: their Bernstein values.
#[derive(Debug, Clone, PartialEq)]
pub struct Embedding {
    shape: [usize; 3],
    basis: Vec<f32>,
    inside: Vec<bool>,
}

impl Embedding {
    pub fn len(&self) -> usize {
        self.inside.len()
    }

    pub fn is_empty(&self) -> bool {
        self.inside.is_empty()
    }

    /// Whether each point lay inside the box when it was embedded.
    pub fn inside(&self) -> &[bool] {
        &self.inside
    }

    /// The points moved by the lattice `control` (`(l+1)(m+1)(n+1)` points, `k`
    /// fastest) into `out`: the sum over `k`, then `j`, then `i` (three contractions,
    /// `(l+1)(m+1)(n+1) + (l+1)(m+1) + (l+1)` multiply-adds a point). No allocation.
    pub fn deform(&self, control: &[Vec3], out: &mut [Vec3]) -> Result<(), DeformError> {
        let [a, b, c] = self.shape;
        if control.len() != a * b * c {
            return Err(DeformError::Length {
                what: "control points",
                expected: a * b * c,
                found: control.len(),
            });
        }
        if out.len() != self.len() {
            return Err(DeformError::Length {
                what: "output points",
                expected: self.len(),
                found: out.len(),
            });
        }
        let width = a + b + c;
        let blocks = self.len() / LANES;
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: AVX2 and FMA were detected.
            unsafe {
                deform_lanes_avx2(&self.basis, self.shape, control, &mut out[..blocks * LANES])
            };
        } else {
            deform_lanes(&self.basis, self.shape, control, &mut out[..blocks * LANES]);
        }
        #[cfg(not(target_arch = "x86_64"))]
        deform_lanes(&self.basis, self.shape, control, &mut out[..blocks * LANES]);
        // The rest one at a time.
        for (o, w) in out[blocks * LANES..]
            .iter_mut()
            .zip(self.basis[blocks * LANES * width..].chunks_exact(width))
        {
            let (bx, rest) = w.split_at(a);
            let (by, bz) = rest.split_at(b);
            let mut p = Vec3::ZERO;
            for (i, &wi) in bx.iter().enumerate() {
                let mut pi = Vec3::ZERO;
                for (j, &wj) in by.iter().enumerate() {
                    let row = &control[(i * b + j) * c..(i * b + j + 1) * c];
                    let mut pj = Vec3::ZERO;
                    for (q, &wk) in row.iter().zip(bz) {
                        pj += *q * wk;
                    }
                    pi += pj * wj;
                }
                p += pi * wi;
            }
            *o = p;
        }
        Ok(())
    }
}

/// Points side by side in the sums (vector lanes).
const LANES: usize = 8;

/// Control points a lattice may have along an axis (divisions up to 32).
const MAX_AXIS: usize = 33;

/// [`deform_lanes`] with the sums in AVX2 registers: each control point broadcast,
/// multiply-adds over the eight lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn deform_lanes_avx2(basis: &[f32], shape: [usize; 3], control: &[Vec3], out: &mut [Vec3]) {
    use std::arch::x86_64::*;
    let [a, b, c] = shape;
    let width = a + b + c;
    let mut t = [[0f32; LANES]; 3 * MAX_AXIS];
    let mut res = [[0f32; LANES]; 3];
    for (block, o) in out.chunks_exact_mut(LANES).enumerate() {
        let w = &basis[block * LANES * width..(block + 1) * LANES * width];
        // The block's basis values lane by lane: t[m][lane], m over x, then y, then z.
        for lane in 0..LANES {
            for (m, &v) in w[lane * width..(lane + 1) * width].iter().enumerate() {
                t[m][lane] = v;
            }
        }
        // SAFETY: t rows are 8 floats; loads and stores are unaligned.
        let row = |m: usize| _mm256_loadu_ps(t[m].as_ptr());
        let mut acc = [_mm256_setzero_ps(); 3];
        for i in 0..a {
            let mut ai = [_mm256_setzero_ps(); 3];
            for j in 0..b {
                let cps = &control[(i * b + j) * c..(i * b + j + 1) * c];
                let mut aj = [_mm256_setzero_ps(); 3];
                for (k, q) in cps.iter().enumerate() {
                    let wk = row(a + b + k);
                    aj[0] = _mm256_fmadd_ps(_mm256_set1_ps(q.x), wk, aj[0]);
                    aj[1] = _mm256_fmadd_ps(_mm256_set1_ps(q.y), wk, aj[1]);
                    aj[2] = _mm256_fmadd_ps(_mm256_set1_ps(q.z), wk, aj[2]);
                }
                let wj = row(a + j);
                for d in 0..3 {
                    ai[d] = _mm256_fmadd_ps(aj[d], wj, ai[d]);
                }
            }
            let wi = row(i);
            for d in 0..3 {
                acc[d] = _mm256_fmadd_ps(ai[d], wi, acc[d]);
            }
        }
        for d in 0..3 {
            _mm256_storeu_ps(res[d].as_mut_ptr(), acc[d]);
        }
        for (l, p) in o.iter_mut().enumerate() {
            *p = Vec3::new(res[0][l], res[1][l], res[2][l]);
        }
    }
}

/// [`Embedding::deform`] eight points at a time (`out.len()` a multiple of eight):
/// each point's Bernstein values laid lane by lane, the same three contractions on
/// eight lanes, each control point broadcast (the portable form of
/// `deform_lanes_avx2`).
fn deform_lanes(basis: &[f32], shape: [usize; 3], control: &[Vec3], out: &mut [Vec3]) {
    let [a, b, c] = shape;
    let width = a + b + c;
    type L = [f32; LANES];
    let mut bx = [[0f32; LANES]; MAX_AXIS];
    let mut by = [[0f32; LANES]; MAX_AXIS];
    let mut bz = [[0f32; LANES]; MAX_AXIS];
    for (block, o) in out.chunks_exact_mut(LANES).enumerate() {
        let w = &basis[block * LANES * width..(block + 1) * LANES * width];
        for lane in 0..LANES {
            let p = &w[lane * width..(lane + 1) * width];
            for i in 0..a {
                bx[i][lane] = p[i];
            }
            for j in 0..b {
                by[j][lane] = p[a + j];
            }
            for k in 0..c {
                bz[k][lane] = p[a + b + k];
            }
        }
        let mut acc: [L; 3] = [[0.0; LANES]; 3];
        for i in 0..a {
            let mut ai: [L; 3] = [[0.0; LANES]; 3];
            for j in 0..b {
                let row = &control[(i * b + j) * c..(i * b + j + 1) * c];
                let mut aj: [L; 3] = [[0.0; LANES]; 3];
                for (k, q) in row.iter().enumerate() {
                    let wk = &bz[k];
                    for l in 0..LANES {
                        aj[0][l] += q.x * wk[l];
                        aj[1][l] += q.y * wk[l];
                        aj[2][l] += q.z * wk[l];
                    }
                }
                for d in 0..3 {
                    for l in 0..LANES {
                        ai[d][l] += aj[d][l] * by[j][l];
                    }
                }
            }
            for d in 0..3 {
                for l in 0..LANES {
                    acc[d][l] += ai[d][l] * bx[i][l];
                }
            }
        }
        for (l, p) in o.iter_mut().enumerate() {
            *p = Vec3::new(acc[0][l], acc[1][l], acc[2][l]);
        }
    }
}

/// `points` deformed by the lattice over `[min, max]` with `control` (its
/// divisions from `shape`: `[l+1, m+1, n+1]` control points along the axes).
pub fn ffd(
    points: &[Vec3],
    min: Vec3,
    max: Vec3,
    shape: [usize; 3],
    control: &[Vec3],
) -> Result<Vec<Vec3>, DeformError> {
    if shape.contains(&0) {
        return Err(DeformError::Divisions(shape));
    }
    let lattice = Lattice::new(min, max, shape.map(|s| s - 1))?;
    let mut out = vec![Vec3::ZERO; points.len()];
    lattice.embed(points).deform(control, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lane_paths_equal_the_point_by_point_sum() {
        let l = Lattice::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.5), [2, 3, 1]).unwrap();
        let pts: Vec<Vec3> = (0..37)
            .map(|i| {
                Vec3::new(
                    (i as f32 * 0.37).fract(),
                    (i as f32 * 0.61).fract() * 2.0,
                    (i as f32 * 0.13).fract() * 1.5,
                )
            })
            .collect();
        let control: Vec<Vec3> = l
            .rest_control()
            .iter()
            .enumerate()
            .map(|(i, c)| *c + Vec3::splat((i % 5) as f32 * 0.05))
            .collect();
        let e = l.embed(&pts);
        let mut all = vec![Vec3::ZERO; pts.len()];
        e.deform(&control, &mut all).unwrap();
        // One point at a time: the tail path on every point.
        for (p, want) in pts.iter().zip(&all) {
            let one = l.embed(std::slice::from_ref(p));
            let mut o = [Vec3::ZERO];
            one.deform(&control, &mut o).unwrap();
            assert!((o[0] - *want).length() < 1e-5);
        }
        let mut lanes = vec![Vec3::ZERO; 32];
        deform_lanes(&e.basis, e.shape, &control, &mut lanes);
        for (a, b) in lanes.iter().zip(&all) {
            assert!((*a - *b).length() < 1e-5);
        }
    }

    #[test]
    fn bernstein_values_sum_to_one_and_match_the_closed_form() {
        for d in 1..8 {
            for s in [0.0, 0.1, 0.37, 0.5, 0.99, 1.0] {
                let mut b = vec![0f32; d + 1];
                bernstein(d, s, &mut b);
                let sum: f32 = b.iter().sum();
                assert!((sum - 1.0).abs() < 1e-6, "{d} {s}");
                // C(d, 1) s (1-s)^(d-1)
                let want = d as f64 * s * (1.0 - s).powi(d as i32 - 1);
                assert!((b[1] as f64 - want).abs() < 1e-6);
            }
        }
    }
}
