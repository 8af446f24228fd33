//! Mean and standard deviation of every value of a feature's row over a corpus, in
//! one pass that merges: each clip's moments `(n, mean, M2)` (`M2 = Σ (x - mean)²`,
//! computed in two passes over the clip, in f64), combined by Chan, Golub and LeVeque's
//! rule
//!
//! `n = na + nb,  δ = mean_b - mean_a,  mean = mean_a + δ nb / n,
//!  M2 = M2a + M2b + δ² na nb / n`.
//!
//! Merged in clip order, the figures are the same bits whichever process computed
//! which clip; `std = sqrt(M2 / n)` (the population's).

/// The moments of each of `width` values over `n` rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    pub n: u64,
    pub mean: Vec<f64>,
    pub m2: Vec<f64>,
}

impl Moments {
    pub fn empty(width: usize) -> Moments {
        Moments {
            n: 0,
            mean: vec![0.0; width],
            m2: vec![0.0; width],
        }
    }

    /// The moments of rows of `width` values.
    pub fn of(rows: &[f32], width: usize) -> Moments {
        Self::of_rows(rows, width, |x| x as f64)
    }

    pub fn of_u8(rows: &[u8], width: usize) -> Moments {
        Self::of_rows(rows, width, |x| x as f64)
    }

    /// One pass, row by row, about the first row `c` (shifted sums in f64:
    /// `mean = c + Σ(x - c) / n`, `M2 = Σ(x - c)² - (Σ(x - c))² / n`, exact where the
    /// values' spread is not many orders above their distance to `c`, which within
    /// one clip it is not).
    fn of_rows<T: Copy>(rows: &[T], width: usize, x: impl Fn(T) -> f64) -> Moments {
        let mut m = Moments::empty(width);
        if width == 0 || rows.len() < width {
            return m;
        }
        let n = rows.len() / width;
        let c: Vec<f64> = rows[..width].iter().map(|&v| x(v)).collect();
        for r in rows.chunks_exact(width) {
            for (((s1, s2), &c), &v) in m.mean.iter_mut().zip(m.m2.iter_mut()).zip(&c).zip(r) {
                let d = x(v) - c;
                *s1 += d;
                *s2 += d * d;
            }
        }
        for ((s1, s2), &c) in m.mean.iter_mut().zip(m.m2.iter_mut()).zip(&c) {
            *s2 = (*s2 - *s1 * *s1 / n as f64).max(0.0);
            *s1 = c + *s1 / n as f64;
        }
        m.n = n as u64;
        m
    }

    /// `self` followed by `other` (Chan's rule).
    pub fn merge(&mut self, other: &Moments) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = other.clone();
            return;
        }
        let (na, nb) = (self.n as f64, other.n as f64);
        let n = na + nb;
        for k in 0..self.mean.len() {
            let d = other.mean[k] - self.mean[k];
            self.mean[k] += d * nb / n;
            self.m2[k] += other.m2[k] + d * d * na * nb / n;
        }
        self.n += other.n;
    }

    /// Population standard deviations.
    pub fn std(&self) -> Vec<f64> {
        self.m2
            .iter()
            .map(|&m| {
                if self.n == 0 {
                    0.0
                } else {
                    (m / self.n as f64).sqrt()
                }
            })
            .collect()
    }

    /// The moments back from stored `(n, mean, std)`.
    pub fn from_stored(n: u64, mean: Vec<f64>, std: &[f64]) -> Moments {
        Moments {
            n,
            m2: std.iter().map(|s| s * s * n as f64).collect(),
            mean,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_parts_equal_one_pass() {
        let rows: Vec<f32> = (0..300)
            .map(|i| ((i * 37 % 101) as f32).sin() * 10.0 + 3.0)
            .collect();
        let whole = Moments::of(&rows, 3);
        let mut parts = Moments::empty(3);
        for piece in [&rows[..30], &rows[30..33], &rows[33..210], &rows[210..]] {
            parts.merge(&Moments::of(piece, 3));
        }
        // Naive f64 reference.
        for k in 0..3 {
            let v: Vec<f64> = rows.iter().skip(k).step_by(3).map(|&x| x as f64).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
            assert!((parts.mean[k] - mean).abs() < 1e-12);
            assert!((parts.std()[k] - var.sqrt()).abs() < 1e-12);
            assert!((whole.std()[k] - var.sqrt()).abs() < 1e-12);
        }
        assert_eq!(parts.n, 100);
    }
}
