//! Model-space joint positions of `L` poses without scales, side by side, by
//! quaternions: world rotations `Q_i = Q_p q_i` and positions `x_i = x_p + Q_p t_i`
//! (the rotation of a vector by a unit quaternion, `v + w τ + u × τ` with `u` the
//! vector part and `τ = 2 u × v`).
//!
//! Each lane is one pose: the components of the lanes' rotations and positions sit in
//! arrays of `L`, so that each product runs over the `L` poses at once (eight lanes
//! fill an AVX2 register), and every pose is a chain of dependent products down the
//! tree that the others do not wait on. Every lane does the same operations in the
//! same order, so a pose gets the same positions whatever `L` and on every processor
//! (Rust does not fuse multiplications and additions on its own).

use glam::{Quat, Vec3};
use std::mem::MaybeUninit;

/// `L` quaternions and `L` points, a component an array.
#[derive(Clone, Copy)]
pub(crate) struct Lanes<const L: usize> {
    q: [[f32; L]; 4],
    x: [[f32; L]; 3],
}

impl<const L: usize> Default for Lanes<L> {
    fn default() -> Self {
        Lanes {
            q: [[0.0; L]; 4],
            x: [[0.0; L]; 3],
        }
    }
}

/// The positions of `L` poses of the skeleton with `parents`: pose `k` is
/// `rotations[k * n..][..n]` and the same of `translations`, its positions go to
/// `out[k * n..][..n]` (every entry written); `world` is caller-owned scratch of `n`
/// (the joint count).
pub(crate) fn rigid_positions<const L: usize>(
    parents: &[i32],
    rotations: &[Quat],
    translations: &[Vec3],
    world: &mut [Lanes<L>],
    out: &mut [MaybeUninit<Vec3>],
) {
    #[cfg(target_arch = "x86_64")]
    if L == 8 && crate::cpu::has_avx2() {
        // SAFETY: the processor has the AVX2 generation (checked above); L is 8.
        let world = unsafe { &mut *(world as *mut [Lanes<L>] as *mut [Lanes<8>]) };
        return unsafe { avx2::rigid_positions_8(parents, rotations, translations, world, out) };
    }
    rigid_positions_in::<L>(parents, rotations, translations, world, out)
}

#[inline(always)]
fn rigid_positions_in<const L: usize>(
    parents: &[i32],
    rotations: &[Quat],
    translations: &[Vec3],
    world: &mut [Lanes<L>],
    out: &mut [MaybeUninit<Vec3>],
) {
    let n = parents.len();
    let (rotations, translations) = (&rotations[..L * n], &translations[..L * n]);
    let (world, out) = (&mut world[..n], &mut out[..L * n]);
    for i in 0..n {
        let mut local = Lanes::<L>::default();
        for k in 0..L {
            let (q, t) = (rotations[k * n + i], translations[k * n + i]);
            for (c, v) in [q.x, q.y, q.z, q.w].into_iter().enumerate() {
                local.q[c][k] = v;
            }
            for (c, v) in [t.x, t.y, t.z].into_iter().enumerate() {
                local.x[c][k] = v;
            }
        }
        let w = placed(world, parents[i], local);
        world[i] = w;
        for k in 0..L {
            out[k * n + i].write(Vec3::new(w.x[0][k], w.x[1][k], w.x[2][k]));
        }
    }
}

/// Eight poses with AVX2: the same products, the lanes loaded and stored by register
/// transposes (eight quaternions or points to four rows of eight: four loads, four
/// inserts, eight shuffles) instead of one component at a time.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{placed, Lanes};
    use crate::math::transpose::{lanes_to_rows, rows_to_lanes};
    use glam::{Quat, Vec3};
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    /// Safety: AVX2 generation.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rigid_positions_8(
        parents: &[i32],
        rotations: &[Quat],
        translations: &[Vec3],
        world: &mut [Lanes<8>],
        out: &mut [MaybeUninit<Vec3>],
    ) {
        let n = parents.len();
        let (rotations, translations) = (&rotations[..8 * n], &translations[..8 * n]);
        let (world, out) = (&mut world[..n], &mut out[..8 * n]);
        let (q, t) = (
            rotations.as_ptr() as *const f32,
            translations.as_ptr() as *const f32,
        );
        // A point is read as 16 bytes, its last 4 the next one's: all but the last.
        let safe_points = 8 * n - 1;
        let o = out.as_mut_ptr() as *mut f32;
        for i in 0..n {
            let rows = |k: usize| k * n + i;
            let q4 = |k: usize| _mm_loadu_ps(q.add(4 * rows(k)));
            let rot = rows_to_lanes([q4(0), q4(1), q4(2), q4(3), q4(4), q4(5), q4(6), q4(7)]);
            let t4 = |k: usize| match rows(k) < safe_points {
                true => _mm_loadu_ps(t.add(3 * rows(k))),
                false => {
                    let v = translations[rows(k)];
                    _mm_setr_ps(v.x, v.y, v.z, 0.0)
                }
            };
            let tr = rows_to_lanes([t4(0), t4(1), t4(2), t4(3), t4(4), t4(5), t4(6), t4(7)]);
            let lanes = |v: __m256| std::mem::transmute::<__m256, [f32; 8]>(v);
            let local = Lanes {
                q: [lanes(rot[0]), lanes(rot[1]), lanes(rot[2]), lanes(rot[3])],
                x: [lanes(tr[0]), lanes(tr[1]), lanes(tr[2])],
            };
            let w = placed(world, parents[i], local);
            world[i] = w;
            // Back to eight points of four floats. Each is stored as 16 bytes, the
            // last 4 over the next joint of the pose, written after it; but not the
            // pose's last joint (the next pose's first is written already).
            let reg = |c: usize| std::mem::transmute::<[f32; 8], __m256>(w.x[c]);
            let [a, b, c, d] = lanes_to_rows(reg(0), reg(1), reg(2), reg(2));
            let points = [
                _mm256_castps256_ps128(a),
                _mm256_castps256_ps128(b),
                _mm256_castps256_ps128(c),
                _mm256_castps256_ps128(d),
                _mm256_extractf128_ps::<1>(a),
                _mm256_extractf128_ps::<1>(b),
                _mm256_extractf128_ps::<1>(c),
                _mm256_extractf128_ps::<1>(d),
            ];
            for (k, v) in points.into_iter().enumerate() {
                let at = o.add(3 * rows(k));
                if i + 1 < n {
                    _mm_storeu_ps(at, v);
                } else {
                    _mm_storel_pd(at as *mut f64, _mm_castps_pd(v));
                    *at.add(2) = _mm_cvtss_f32(_mm_movehl_ps(v, v));
                }
            }
        }
    }
}

/// A joint's world rotations and positions from its local ones and its parent's
/// (already in `world`; none for a root).
#[inline(always)]
fn placed<const L: usize>(world: &[Lanes<L>], parent: i32, local: Lanes<L>) -> Lanes<L> {
    if parent < 0 {
        return local;
    }
    let p = &world[parent as usize];
    Lanes {
        q: product(&p.q, &local.q),
        x: moved(&p.q, &p.x, &local.x),
    }
}

/// `a b`, lane by lane (Hamilton's product; components x, y, z, w).
#[inline(always)]
fn product<const L: usize>(a: &[[f32; L]; 4], b: &[[f32; L]; 4]) -> [[f32; L]; 4] {
    let mut r = [[0.0; L]; 4];
    for k in 0..L {
        let [ax, ay, az, aw] = [a[0][k], a[1][k], a[2][k], a[3][k]];
        let [bx, by, bz, bw] = [b[0][k], b[1][k], b[2][k], b[3][k]];
        r[0][k] = aw * bx + ax * bw + (ay * bz - az * by);
        r[1][k] = aw * by + ay * bw + (az * bx - ax * bz);
        r[2][k] = aw * bz + az * bw + (ax * by - ay * bx);
        r[3][k] = aw * bw - (ax * bx + ay * by + az * bz);
    }
    r
}

/// `x + Q t`, lane by lane, for unit `Q`.
#[inline(always)]
fn moved<const L: usize>(q: &[[f32; L]; 4], x: &[[f32; L]; 3], t: &[[f32; L]; 3]) -> [[f32; L]; 3] {
    let mut r = [[0.0; L]; 3];
    for k in 0..L {
        let [ux, uy, uz, w] = [q[0][k], q[1][k], q[2][k], q[3][k]];
        let [vx, vy, vz] = [t[0][k], t[1][k], t[2][k]];
        // τ = 2 u × v
        let (tx, ty, tz) = (
            2.0 * (uy * vz - uz * vy),
            2.0 * (uz * vx - ux * vz),
            2.0 * (ux * vy - uy * vx),
        );
        r[0][k] = x[0][k] + (vx + w * tx + (uy * tz - uz * ty));
        r[1][k] = x[1][k] + (vy + w * ty + (uz * tx - ux * tz));
        r[2][k] = x[2][k] + (vz + w * tz + (ux * ty - uy * tx));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against an f64 chain of rotation matrices, on a random tree with random
    /// rotations, for one lane and eight: the same positions bit for bit, within
    /// 1e-6 of the reach.
    #[test]
    fn agrees_with_an_f64_matrix_chain_in_every_lane() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let n = 40;
        let parents: Vec<i32> = (0..n)
            .map(|i| {
                if i == 0 {
                    -1
                } else {
                    (next().abs() * i as f64) as i32
                }
            })
            .collect();
        const L: usize = 8;
        let rotations: Vec<Quat> = (0..L * n)
            .map(|_| {
                Quat::from_xyzw(next() as f32, next() as f32, next() as f32, next() as f32)
                    .normalize()
            })
            .collect();
        let translations: Vec<Vec3> = (0..L * n)
            .map(|_| Vec3::new(next() as f32, next() as f32, next() as f32) * 10.0)
            .collect();
        let mut out = vec![MaybeUninit::new(Vec3::ZERO); L * n];
        let mut world = vec![Lanes::<L>::default(); n];
        rigid_positions::<L>(&parents, &rotations, &translations, &mut world, &mut out);
        let out: Vec<Vec3> = out.iter().map(|v| unsafe { v.assume_init() }).collect();
        let mut world1 = vec![Lanes::<1>::default(); n];
        for k in 0..L {
            let mut one = vec![MaybeUninit::new(Vec3::ZERO); n];
            let (r, t) = (&rotations[k * n..][..n], &translations[k * n..][..n]);
            rigid_positions::<1>(&parents, r, t, &mut world1, &mut one);
            let one: Vec<Vec3> = one.iter().map(|v| unsafe { v.assume_init() }).collect();
            assert_eq!(one, out[k * n..][..n], "lane {k}");
            // The f64 chain.
            let mut m = vec![[[0.0f64; 3]; 3]; n];
            let mut p = vec![[0.0f64; 3]; n];
            let mut reach = 0.0f64;
            for i in 0..n {
                let q = r[i].as_dquat();
                let local = glam::DMat3::from_quat(q).to_cols_array_2d();
                let tt = t[i].as_dvec3();
                let (pm, pp) = match parents[i] {
                    a if a < 0 => (
                        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                        [0.0; 3],
                    ),
                    a => (m[a as usize], p[a as usize]),
                };
                let apply = |v: [f64; 3]| {
                    [0, 1, 2].map(|row| (0..3).map(|c| pm[c][row] * v[c]).sum::<f64>())
                };
                let moved = apply([tt.x, tt.y, tt.z]);
                p[i] = [0, 1, 2].map(|c| pp[c] + moved[c]);
                m[i] = [0, 1, 2].map(|c| apply(local[c]));
                reach = reach.max(p[i].iter().map(|v| v.abs()).fold(0.0, f64::max));
            }
            for i in 0..n {
                let got = out[k * n + i];
                for c in 0..3 {
                    assert!(
                        (got[c] as f64 - p[i][c]).abs() <= 1e-6 * reach.max(1.0),
                        "lane {k} joint {i}: {got} vs {:?}",
                        p[i]
                    );
                }
            }
        }
    }
}
