//! Model matrices of a rigid pose (no scales), the AVX2 + FMA kernel of
//! [`crate::pose::forward_kinematics`], eight joints at a time:
//!
//! 1. the eight joints' local rotation matrices from their quaternions side by side
//!    (loaded two to a register and transposed into one lane a joint; the entries
//!    `1 - 2(y² + z²)`, `2(xy + wz)`, ... as glam's `from_quat`) onto the stack;
//! 2. then, in joint order, `M_i = M_p · L_i`: each column of the product is
//!    `c0 l_x + c1 l_y + c2 l_z (+ c3)` with `c_k` the parent's columns and the `l`s
//!    broadcast straight from the stack and the translations from the caller's slice
//!    (load ports, not shuffles), one multiply and
//!    two or three fused multiply-adds a column. A joint that follows its parent (most
//!    do: chains) takes the parent's columns from registers; a root's parent is the
//!    identity.
//!
//! Same results as the portable path to rounding (fused multiply-adds round once).

use glam::{Mat4, Quat, Vec3};

const LANES: usize = 8;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn rigid_avx2(
    parents: &[i32],
    rotations: &[Quat],
    translations: &[Vec3],
    model: &mut [Mat4],
) {
    use std::arch::x86_64::*;
    let n = parents.len();
    let out = model.as_mut_ptr() as *mut f32;
    let load = |m: *const f32, k: usize| _mm_loadu_ps(m.add(4 * k));
    let identity = [
        _mm_setr_ps(1.0, 0.0, 0.0, 0.0),
        _mm_setr_ps(0.0, 1.0, 0.0, 0.0),
        _mm_setr_ps(0.0, 0.0, 1.0, 0.0),
        _mm_setr_ps(0.0, 0.0, 0.0, 1.0),
    ];
    let mut prev = identity;
    // Entries of the local rotation matrices, columns first: e[3k + r][lane] is row r
    // of column k. The quaternions are loaded two to a register and transposed within
    // the 128-bit halves, so lane `h` holds joint `2h` and lane `4 + h` joint `2h + 1`.
    let lane_of = |l: usize| (l >> 1) + 4 * (l & 1);
    let mut e = [[0.0f32; LANES]; 9];
    let mut tail = [Quat::IDENTITY; LANES];
    let mut start = 0;
    while start < n {
        let m = (n - start).min(LANES);
        let q: *const f32 = if m == LANES {
            rotations.as_ptr().add(start) as *const f32
        } else {
            tail[..m].copy_from_slice(&rotations[start..n]);
            tail[m..].fill(Quat::IDENTITY);
            tail.as_ptr() as *const f32
        };
        let (r0, r1, r2, r3) = (
            _mm256_loadu_ps(q),
            _mm256_loadu_ps(q.add(8)),
            _mm256_loadu_ps(q.add(16)),
            _mm256_loadu_ps(q.add(24)),
        );
        let (t0, t1) = (_mm256_unpacklo_ps(r0, r1), _mm256_unpacklo_ps(r2, r3));
        let (t2, t3) = (_mm256_unpackhi_ps(r0, r1), _mm256_unpackhi_ps(r2, r3));
        let x = _mm256_shuffle_ps::<0b01_00_01_00>(t0, t1);
        let y = _mm256_shuffle_ps::<0b11_10_11_10>(t0, t1);
        let z = _mm256_shuffle_ps::<0b01_00_01_00>(t2, t3);
        let w = _mm256_shuffle_ps::<0b11_10_11_10>(t2, t3);
        let (x2, y2, z2) = (
            _mm256_add_ps(x, x),
            _mm256_add_ps(y, y),
            _mm256_add_ps(z, z),
        );
        let (xx, xy, xz) = (
            _mm256_mul_ps(x, x2),
            _mm256_mul_ps(x, y2),
            _mm256_mul_ps(x, z2),
        );
        let (yy, yz, zz) = (
            _mm256_mul_ps(y, y2),
            _mm256_mul_ps(y, z2),
            _mm256_mul_ps(z, z2),
        );
        let (wx, wy, wz) = (
            _mm256_mul_ps(w, x2),
            _mm256_mul_ps(w, y2),
            _mm256_mul_ps(w, z2),
        );
        let one = _mm256_set1_ps(1.0);
        let entries = [
            _mm256_sub_ps(one, _mm256_add_ps(yy, zz)),
            _mm256_add_ps(xy, wz),
            _mm256_sub_ps(xz, wy),
            _mm256_sub_ps(xy, wz),
            _mm256_sub_ps(one, _mm256_add_ps(xx, zz)),
            _mm256_add_ps(yz, wx),
            _mm256_add_ps(xz, wy),
            _mm256_sub_ps(yz, wx),
            _mm256_sub_ps(one, _mm256_add_ps(xx, yy)),
        ];
        for (row, v) in e.iter_mut().zip(entries) {
            _mm256_storeu_ps(row.as_mut_ptr(), v);
        }
        for l in 0..m {
            let i = start + l;
            let p = parents[i];
            let c = if p < 0 {
                identity
            } else if p as usize == i.wrapping_sub(1) {
                prev
            } else {
                let pm = out.add(16 * p as usize) as *const f32;
                [load(pm, 0), load(pm, 1), load(pm, 2), load(pm, 3)]
            };
            let lane = lane_of(l);
            let column = |a: &f32, b: &f32, d: &f32| {
                let x = _mm_mul_ps(c[0], _mm_broadcast_ss(a));
                let x = _mm_fmadd_ps(c[1], _mm_broadcast_ss(b), x);
                _mm_fmadd_ps(c[2], _mm_broadcast_ss(d), x)
            };
            let col = |k: usize| column(&e[3 * k][lane], &e[3 * k + 1][lane], &e[3 * k + 2][lane]);
            // The translation broadcast from the caller's slice.
            let t = &translations[i];
            let cols = [
                col(0),
                col(1),
                col(2),
                _mm_add_ps(column(&t.x, &t.y, &t.z), c[3]),
            ];
            let o = out.add(16 * i);
            for (k, v) in cols.iter().enumerate() {
                _mm_storeu_ps(o.add(4 * k), *v);
            }
            prev = cols;
        }
        start += m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 kernel and the portable path give the same matrices (to rounding) on
    /// random trees of every size from 1 to 40 joints (full blocks of eight and every
    /// tail), several roots, parents anywhere above; and both match an f64 chain.
    #[test]
    fn avx2_and_portable_agree_with_f64() {
        #[cfg(target_arch = "x86_64")]
        if !crate::cpu::has_avx2() {
            return;
        }
        let mut s = 0x9E3779B97F4A7C15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        for n in 1..=40usize {
            let parents: Vec<i32> = (0..n)
                .map(|i| match i {
                    0 => -1,
                    _ if next() < 0.1 => -1,
                    _ if next() < 0.6 => i as i32 - 1,
                    _ => (next() * i as f32) as i32 % i as i32,
                })
                .collect();
            let rotations: Vec<Quat> = (0..n)
                .map(|_| {
                    Quat::from_xyzw(next() - 0.5, next() - 0.5, next() - 0.5, next() - 0.5)
                        .normalize()
                })
                .collect();
            let translations: Vec<Vec3> = (0..n)
                .map(|_| Vec3::new(next() - 0.5, next(), next() - 0.5) * 3.0)
                .collect();
            let mut a = vec![Mat4::ZERO; n];
            let mut b = vec![Mat4::ZERO; n];
            #[cfg(target_arch = "x86_64")]
            unsafe {
                rigid_avx2(&parents, &rotations, &translations, &mut a)
            };
            crate::pose::rigid_portable(&parents, &rotations, &translations, &mut b);
            // f64: rotation and position of each joint composed plainly.
            let mut rot = vec![glam::DQuat::IDENTITY; n];
            let mut pos = vec![glam::DVec3::ZERO; n];
            for i in 0..n {
                let q = rotations[i].as_dquat();
                let t = translations[i].as_dvec3();
                (rot[i], pos[i]) = match parents[i] {
                    p if p >= 0 => (rot[p as usize] * q, pos[p as usize] + rot[p as usize] * t),
                    _ => (q, t),
                };
            }
            for i in 0..n {
                let d = (a[i] - b[i])
                    .to_cols_array()
                    .iter()
                    .fold(0f32, |m, x| m.max(x.abs()));
                assert!(d < 1e-5, "{n} joints, joint {i}: differs by {d}");
                let want = glam::DMat4::from_rotation_translation(rot[i], pos[i]);
                let e = (a[i].as_dmat4() - want)
                    .to_cols_array()
                    .iter()
                    .fold(0f64, |m, x| m.max(x.abs()));
                assert!(e < 1e-4, "{n} joints, joint {i}: {e} from f64");
            }
        }
    }
}
