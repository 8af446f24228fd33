//! Random palettes and vertices for the kernels' tests (deterministic xorshift).

use super::SkinWeights;
use glam::{Mat4, Quat, Vec3};

pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// `n` random transforms: rotations and translations, and scales when `scaled`.
    pub fn palette(&mut self, n: usize, scaled: bool) -> Vec<Mat4> {
        (0..n)
            .map(|_| {
                let s = if scaled {
                    Vec3::new(0.5 + self.next(), 0.5 + self.next(), 0.5 + self.next())
                } else {
                    Vec3::ONE
                };
                let q = Quat::from_rotation_y(self.next() * 6.0)
                    * Quat::from_rotation_x(self.next() * 6.0);
                Mat4::from_scale_rotation_translation(
                    s,
                    q,
                    Vec3::new(self.next(), self.next(), self.next()) * 4.0,
                )
            })
            .collect()
    }

    /// `v` positions, unit normals and weights of `k` influences over `joints` joints.
    pub fn vertices(
        &mut self,
        v: usize,
        k: usize,
        joints: usize,
    ) -> (Vec<Vec3>, Vec<Vec3>, SkinWeights) {
        let pos = (0..v)
            .map(|_| Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0)
            .collect();
        let nrm = (0..v)
            .map(|_| (Vec3::new(self.next(), self.next(), self.next()) - 0.5).normalize())
            .collect();
        let inf: Vec<Vec<(u32, f32)>> = (0..v)
            .map(|_| {
                (0..k)
                    .map(|_| {
                        (
                            (self.next() * joints as f32) as u32 % joints as u32,
                            self.next() + 0.05,
                        )
                    })
                    .collect()
            })
            .collect();
        (
            pos,
            nrm,
            SkinWeights::from_influences(k, joints, inf).unwrap(),
        )
    }
}

pub fn close(a: &[Vec3], b: &[Vec3], tol: f32) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.abs_diff_eq(*y, tol), "vertex {i}: {x} vs {y}");
    }
}
