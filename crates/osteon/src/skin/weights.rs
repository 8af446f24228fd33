//! Skin weights: for each vertex up to K (joint, weight) influences, K <= 8, stored
//! sorted by decreasing weight, non-negative and summing to 1.

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    #[error("{0} influences per vertex: osteon stores 1 to 8")]
    Influences(usize),
    #[error("vertex {vertex}: weight {weight} is negative or not finite")]
    BadWeight { vertex: usize, weight: f32 },
    #[error("vertex {vertex}: weights sum to {sum}, not 1")]
    Sum { vertex: usize, sum: f32 },
    #[error("vertex {vertex}: joint {joint} does not exist ({joints} joints)")]
    Joint {
        vertex: usize,
        joint: u32,
        joints: usize,
    },
    #[error("the weights hold {found} values, expected {expected}")]
    Length { expected: usize, found: usize },
}

/// Influences of every vertex: `joints[v * k + i]`, `weights[v * k + i]`, i = 0 the
/// most influential; unused slots have weight 0 (and joint 0).
#[derive(Debug, Clone, PartialEq)]
pub struct SkinWeights {
    k: usize,
    joints: Vec<u16>,
    weights: Vec<f32>,
    /// The largest joint with a non-zero weight: what the kernels check against the
    /// palette's size, once, instead of at every vertex.
    max_joint: Option<usize>,
}

/// Largest number of influences a vertex may have.
pub const MAX_INFLUENCES: usize = 8;

impl SkinWeights {
    /// From per-vertex influence lists (any order, any number): the K largest are
    /// kept, sorted, and renormalised to sum 1. Negative or non-finite weights, joints
    /// out of range, and a vertex whose weights sum to 0 are errors.
    pub fn from_influences(
        k: usize,
        joints: usize,
        influences: impl IntoIterator<Item = Vec<(u32, f32)>>,
    ) -> Result<SkinWeights, WeightsError> {
        if !(1..=MAX_INFLUENCES).contains(&k) {
            return Err(WeightsError::Influences(k));
        }
        if joints > u16::MAX as usize + 1 {
            return Err(WeightsError::Joint {
                vertex: 0,
                joint: joints as u32 - 1,
                joints: u16::MAX as usize + 1,
            });
        }
        let mut out = SkinWeights {
            k,
            joints: Vec::new(),
            weights: Vec::new(),
            max_joint: None,
        };
        for (v, mut inf) in influences.into_iter().enumerate() {
            for &(j, w) in &inf {
                if !(w.is_finite() && w >= 0.0) {
                    return Err(WeightsError::BadWeight {
                        vertex: v,
                        weight: w,
                    });
                }
                if j as usize >= joints {
                    return Err(WeightsError::Joint {
                        vertex: v,
                        joint: j,
                        joints,
                    });
                }
            }
            // Merge repeated joints, then keep the k largest.
            inf.sort_by_key(|&(j, _)| j);
            inf.dedup_by(|b, a| {
                if a.0 == b.0 {
                    a.1 += b.1;
                    true
                } else {
                    false
                }
            });
            inf.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            inf.truncate(k);
            let sum: f32 = inf.iter().map(|i| i.1).sum();
            if sum <= 0.0 {
                return Err(WeightsError::Sum { vertex: v, sum });
            }
            for i in 0..k {
                let (j, w) = inf.get(i).copied().unwrap_or((0, 0.0));
                out.joints.push(j as u16);
                out.weights.push(w / sum);
                if w > 0.0 {
                    out.max_joint = out.max_joint.max(Some(j as usize));
                }
            }
        }
        Ok(out)
    }

    /// From a dense `vertices x joints` matrix (row-major): top K per vertex,
    /// renormalised.
    pub fn from_dense(k: usize, joints: usize, dense: &[f32]) -> Result<SkinWeights, WeightsError> {
        if joints == 0 || !dense.len().is_multiple_of(joints) {
            return Err(WeightsError::Length {
                expected: dense.len().div_ceil(joints.max(1)) * joints,
                found: dense.len(),
            });
        }
        SkinWeights::from_influences(
            k,
            joints,
            dense.chunks_exact(joints).map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(_, &w)| w != 0.0)
                    .map(|(j, &w)| (j as u32, w))
                    .collect()
            }),
        )
    }

    /// The largest joint index with a non-zero weight.
    pub fn max_joint(&self) -> Option<usize> {
        self.max_joint
    }

    /// Influences per vertex.
    /// The most influences any vertex uses (weights above zero): what a file written
    /// with 2 influences a vertex holds, whatever `k` it is stored with.
    pub fn max_influences(&self) -> usize {
        self.weights
            .chunks_exact(self.k.max(1))
            .map(|w| w.iter().filter(|&&x| x > 0.0).count())
            .max()
            .unwrap_or(0)
    }

    pub fn k(&self) -> usize {
        self.k
    }

    pub fn num_vertices(&self) -> usize {
        self.weights.len() / self.k
    }

    pub fn joints(&self) -> &[u16] {
        &self.joints
    }

    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// The influences of vertex `v`, most influential first, unused slots included.
    pub fn vertex(&self, v: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let r = v * self.k..(v + 1) * self.k;
        self.joints[r.clone()]
            .iter()
            .zip(&self.weights[r])
            .map(|(&j, &w)| (j as usize, w))
    }

    /// Checks the invariants: weights non-negative, sorted, summing to 1 within 1e-4,
    /// joints below `joints`.
    pub fn validate(&self, joints: usize) -> Result<(), WeightsError> {
        for v in 0..self.num_vertices() {
            let mut sum = 0.0;
            let mut prev = f32::INFINITY;
            for (j, w) in self.vertex(v) {
                if !(w.is_finite() && w >= 0.0 && w <= prev) {
                    return Err(WeightsError::BadWeight {
                        vertex: v,
                        weight: w,
                    });
                }
                if w > 0.0 && j >= joints {
                    return Err(WeightsError::Joint {
                        vertex: v,
                        joint: j as u32,
                        joints,
                    });
                }
                prev = w;
                sum += w;
            }
            if (sum - 1.0).abs() > 1e-4 {
                return Err(WeightsError::Sum { vertex: v, sum });
            }
        }
        Ok(())
    }

    /// The same weights with `k` influences per vertex (fewer: the smallest dropped and
    /// the rest renormalised; more: zero slots added).
    pub fn with_influences(&self, k: usize) -> Result<SkinWeights, WeightsError> {
        SkinWeights::from_influences(
            k,
            u16::MAX as usize + 1,
            (0..self.num_vertices()).map(|v| {
                self.vertex(v)
                    .filter(|i| i.1 > 0.0)
                    .map(|(j, w)| (j as u32, w))
                    .collect()
            }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_k_sorted_and_renormalised() {
        let w = SkinWeights::from_influences(
            2,
            4,
            vec![
                vec![(0, 0.1), (3, 0.6), (1, 0.3)],
                vec![(2, 2.0)],
                vec![(1, 0.25), (1, 0.25)],
            ],
        )
        .unwrap();
        assert_eq!(
            w.vertex(0).collect::<Vec<_>>(),
            vec![(3, 0.6 / 0.9), (1, 0.3 / 0.9)]
        );
        assert_eq!(w.vertex(1).collect::<Vec<_>>(), vec![(2, 1.0), (0, 0.0)]);
        assert_eq!(w.vertex(2).collect::<Vec<_>>(), vec![(1, 1.0), (0, 0.0)]);
        w.validate(4).unwrap();
        let d = SkinWeights::from_dense(1, 3, &[0.2, 0.5, 0.3]).unwrap();
        assert_eq!(d.vertex(0).collect::<Vec<_>>(), vec![(1, 1.0)]);
    }

    #[test]
    fn bad_weights_are_errors() {
        assert!(matches!(
            SkinWeights::from_influences(4, 2, vec![vec![(0, f32::NAN)]]),
            Err(WeightsError::BadWeight { .. })
        ));
        assert!(matches!(
            SkinWeights::from_influences(4, 2, vec![vec![(0, -0.5), (1, 1.5)]]),
            Err(WeightsError::BadWeight { .. })
        ));
        assert!(matches!(
            SkinWeights::from_influences(4, 2, vec![vec![(5, 1.0)]]),
            Err(WeightsError::Joint { joint: 5, .. })
        ));
        assert!(matches!(
            SkinWeights::from_influences(4, 2, vec![vec![]]),
            Err(WeightsError::Sum { .. })
        ));
        assert!(matches!(
            SkinWeights::from_influences(9, 2, vec![]),
            Err(WeightsError::Influences(9))
        ));
    }
}
