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
        for (o, w) in out.iter_mut().zip(self.basis.chunks_exact(width)) {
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
