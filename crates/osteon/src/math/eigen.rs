//! Eigenvalues and eigenvectors of a symmetric matrix by cyclic Jacobi rotations
//! (Golub and Van Loan §8.5): each rotation in a `(p, q)` plane,
//!
//! `θ = (a_qq - a_pp) / (2 a_pq)`, `t = sign(θ) / (|θ| + √(θ² + 1))`, `c = 1/√(t² + 1)`,
//! `s = t c`,
//!
//! zeroes `a_pq`; sweeps over every plane until the off-diagonal part is negligible.
//! Small and exact to rounding: what Wahba's problem (4 × 4) and the principal axes of
//! a feature database (27 × 27) need. In place on the caller's buffers (no allocation).

/// Diagonalises the symmetric `n × n` matrix `a` (row-major) in place: afterwards
/// `a[i * n + i]` are the eigenvalues, and column `i` of `v` (row-major, overwritten)
/// is the unit eigenvector of the `i`-th. At most `sweeps` sweeps.
pub fn jacobi_eigen(a: &mut [f64], v: &mut [f64], n: usize, sweeps: usize) {
    assert!(a.len() == n * n && v.len() == n * n);
    v.fill(0.0);
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _ in 0..sweeps {
        let mut off = 0.0;
        let mut diag = 0.0;
        for p in 0..n {
            diag += a[p * n + p] * a[p * n + p];
            for q in p + 1..n {
                off += a[p * n + q] * a[p * n + q];
            }
        }
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = if theta == 0.0 {
                    1.0
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..n {
                    let (kp, kq) = (a[r * n + p], a[r * n + q]);
                    a[r * n + p] = c * kp - s * kq;
                    a[r * n + q] = s * kp + c * kq;
                }
                for r in 0..n {
                    let (kp, kq) = (a[p * n + r], a[q * n + r]);
                    a[p * n + r] = c * kp - s * kq;
                    a[q * n + r] = s * kp + c * kq;
                }
                for r in 0..n {
                    let (vp, vq) = (v[r * n + p], v[r * n + q]);
                    v[r * n + p] = c * vp - s * vq;
                    v[r * n + q] = s * vp + c * vq;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_v_equals_v_lambda_on_random_symmetric_matrices() {
        let mut s = 3u64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [1, 2, 4, 9, 27] {
            let mut m = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..=i {
                    let x = r();
                    m[i * n + j] = x;
                    m[j * n + i] = x;
                }
            }
            let (mut a, mut v) = (m.clone(), vec![0.0; n * n]);
            jacobi_eigen(&mut a, &mut v, n, 30);
            for i in 0..n {
                for row in 0..n {
                    let av: f64 = (0..n).map(|c| m[row * n + c] * v[c * n + i]).sum();
                    assert!((av - a[i * n + i] * v[row * n + i]).abs() < 1e-9, "n {n}");
                }
                let len: f64 = (0..n).map(|row| v[row * n + i].powi(2)).sum();
                assert!((len - 1.0).abs() < 1e-9);
            }
        }
    }
}
