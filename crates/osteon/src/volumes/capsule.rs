//! Capsules: the points within `radius` of the segment `a`–`b`.
//!
//! The tightest capsule about an axis direction `d` (unit): project the points on the
//! plane across `d`; the smallest circle enclosing the projections (Welzl's algorithm,
//! expected linear time) gives the axis line and `r`. A point at height `t` along the
//! axis and distance `ρ ≤ r` from it lies in the capsule of ends `t0 ≤ t1` when
//! `t0 - √(r² - ρ²) ≤ t ≤ t1 + √(r² - ρ²)`, so
//!
//! `t0 = min_p (t_p + √(r² - ρ_p²))`, `t1 = max_p (t_p - √(r² - ρ_p²))`,
//!
//! and when `t0 > t1` (a short, round part) the capsule is a sphere about the points'
//! middle. Every point is inside by construction: the fit is conservative.
//!
//! Ray casting (after Quilez's closed form): the ray enters the infinite cylinder at
//! the smaller root of `A t² + 2 B t + C = 0`; the first hit is the nearest of that
//! (when it falls between the ends) and the end balls' own first hits.

use glam::{DVec2, DVec3, Vec3};

/// The points within `radius` of the segment `a`–`b` (a sphere when `a == b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    pub a: Vec3,
    pub b: Vec3,
    pub radius: f32,
}

impl Capsule {
    /// `π r² |b - a| + 4/3 π r³`.
    pub fn volume(&self) -> f64 {
        let r = self.radius as f64;
        let l = (self.b - self.a).as_dvec3().length();
        std::f64::consts::PI * r * r * (l + 4.0 / 3.0 * r)
    }

    /// The distance from `p` to the segment minus the radius: below 0 inside.
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.length_squared().max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
        (p - (self.a + ab * t)).length() - self.radius
    }

    /// Whether `p` lies inside, `slack` allowed beyond the surface.
    pub fn contains(&self, p: Vec3, slack: f32) -> bool {
        self.signed_distance(p) <= slack
    }

    /// The smallest `t >= 0` where `origin + t dir` (dir of unit length) enters the
    /// capsule, if the ray meets it; 0 when the origin is inside.
    #[inline]
    pub fn ray(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let ba = self.b - self.a;
        let oa = origin - self.a;
        let t = ray_lane(
            [oa.x, oa.y, oa.z],
            [ba.x, ba.y, ba.z],
            self.radius * self.radius,
            ba.length() + self.radius,
            [dir.x, dir.y, dir.z],
        );
        t.is_finite().then_some(t)
    }

    /// The capsule moved by a rigid transform scaled by at most `scale`.
    pub fn transformed(&self, m: &glam::Mat4, scale: f32) -> Capsule {
        Capsule {
            a: m.transform_point3(self.a),
            b: m.transform_point3(self.b),
            radius: self.radius * scale,
        }
    }

    /// The smallest and largest corners of its bounding box.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let r = Vec3::splat(self.radius);
        (self.a.min(self.b) - r, self.a.max(self.b) + r)
    }
}

/// The ray against one capsule, branch free so that a loop over many vectorises:
/// `oa` = origin − a, `ba` = b − a, `r2` = radius², `reach` = |b − a| + radius, `d`
/// the unit direction. The first hit is the nearest of the cylinder's side (where it
/// falls between the ends) and the two end balls (the end discs lie inside the
/// balls, so they never come first); `+∞` for a miss, 0 when the origin is inside.
///
/// A far origin is first moved along the ray to `reach` before the point nearest
/// `a` (the whole capsule still ahead of it): the quadratic's terms then have the
/// capsule's size, not the camera's distance, and f32 keeps its digits.
#[inline(always)]
pub(crate) fn ray_lane(oa: [f32; 3], ba: [f32; 3], r2: f32, reach: f32, d: [f32; 3]) -> f32 {
    let dot = |u: [f32; 3], v: [f32; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let skip = (-dot(d, oa) - reach).max(0.0);
    let oa = [
        oa[0] + d[0] * skip,
        oa[1] + d[1] * skip,
        oa[2] + d[2] * skip,
    ];
    let baba = dot(ba, ba);
    let bard = dot(ba, d);
    let baoa = dot(ba, oa);
    let rdoa = dot(d, oa);
    let oaoa = dot(oa, oa);
    // Side: A t² + 2 B t + C = 0 (scaled by |ba|²).
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oaoa - baoa * baoa - r2 * baba;
    let h = qb * qb - qa * qc;
    // Each smaller root as the product of the roots over the larger one, `c / (−b +
    // √h)`: `−b − √h` cancels where the ray grazes. Where that denominator is not
    // positive both roots lie behind the origin.
    let den = h.max(0.0).sqrt() - qb;
    let t_side = qc / den.max(f32::MIN_POSITIVE);
    let y = baoa + t_side * bard;
    let side_ok = h >= 0.0 && den > 0.0 && qa > 1e-6 * baba && y > 0.0 && y < baba && t_side >= 0.0;
    // Ball at a.
    let ca = oaoa - r2;
    let ha = rdoa * rdoa - ca;
    let den_a = ha.max(0.0).sqrt() - rdoa;
    let t_a = ca / den_a.max(f32::MIN_POSITIVE);
    let a_ok = ha >= 0.0 && den_a > 0.0 && t_a >= 0.0;
    // Ball at b: origin − b = oa − ba.
    let rdob = rdoa - bard;
    let cb = oaoa - 2.0 * baoa + baba - r2;
    let hb = rdob * rdob - cb;
    let den_b = hb.max(0.0).sqrt() - rdob;
    let t_b = cb / den_b.max(f32::MIN_POSITIVE);
    let b_ok = hb >= 0.0 && den_b > 0.0 && t_b >= 0.0;
    let inside = (qc < 0.0 && baoa >= 0.0 && baoa <= baba) || ca <= 0.0 || cb <= 0.0;
    let inf = f32::INFINITY;
    let t = (if side_ok { t_side } else { inf })
        .min(if a_ok { t_a } else { inf })
        .min(if b_ok { t_b } else { inf });
    if inside {
        skip
    } else {
        t + skip
    }
}

/// [`ray_lane`] for eight capsules at once with AVX2 (`a`, `ba` lane by lane), the
/// square roots and the divisions by the hardware's estimates and one Newton step each
/// (`√x = x y (3 − x y²) / 2` with `y ≈ 1/√x`; `1/q = r (2 − q r)`, 22 bits): three roots
/// and three divisions a lane on the divider take 5 to 6 cycles for each instruction
/// while the multiply-add ports wait; the estimates go to those ports.
/// Lanes whose `r2` is negative are empty and give `+∞`.
///
/// Safety: the processor has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(crate) unsafe fn ray_lanes_avx2(
    a: &[[f32; 8]; 3],
    ba: &[[f32; 8]; 3],
    r2: &[f32; 8],
    reach: &[f32; 8],
    origin: [f32; 3],
    d: [f32; 3],
) -> [f32; 8] {
    use std::arch::x86_64::*;
    let ld = |x: &[f32; 8]| _mm256_loadu_ps(x.as_ptr());
    let set = _mm256_set1_ps;
    let (zero, inf) = (_mm256_setzero_ps(), set(f32::INFINITY));
    let dot = |u: &[__m256; 3], v: &[__m256; 3]| {
        _mm256_fmadd_ps(
            u[0],
            v[0],
            _mm256_fmadd_ps(u[1], v[1], _mm256_mul_ps(u[2], v[2])),
        )
    };
    // √x for x >= 0 (0 stays 0: the estimate of 1/√tiny is finite).
    let sqrt = |x: __m256| {
        let y = _mm256_rsqrt_ps(_mm256_max_ps(x, set(f32::MIN_POSITIVE)));
        let xy = _mm256_mul_ps(x, y);
        _mm256_mul_ps(
            _mm256_mul_ps(set(0.5), xy),
            _mm256_fnmadd_ps(xy, y, set(3.0)),
        )
    };
    let ge = |x: __m256, y: __m256| _mm256_cmp_ps::<_CMP_GE_OQ>(x, y);
    let gt = |x: __m256, y: __m256| _mm256_cmp_ps::<_CMP_GT_OQ>(x, y);
    let (and, or) = (_mm256_and_ps, _mm256_or_ps);
    let dv = [set(d[0]), set(d[1]), set(d[2])];
    let mut oa = [
        _mm256_sub_ps(set(origin[0]), ld(&a[0])),
        _mm256_sub_ps(set(origin[1]), ld(&a[1])),
        _mm256_sub_ps(set(origin[2]), ld(&a[2])),
    ];
    let ba = [ld(&ba[0]), ld(&ba[1]), ld(&ba[2])];
    let (r2, reach) = (ld(r2), ld(reach));
    // A far origin moved up to the capsule first (see ray_lane).
    let skip = _mm256_max_ps(
        _mm256_sub_ps(_mm256_sub_ps(zero, dot(&dv, &oa)), reach),
        zero,
    );
    for k in 0..3 {
        oa[k] = _mm256_fmadd_ps(dv[k], skip, oa[k]);
    }
    let baba = dot(&ba, &ba);
    let bard = dot(&ba, &dv);
    let baoa = dot(&ba, &oa);
    let rdoa = dot(&dv, &oa);
    let oaoa = dot(&oa, &oa);
    let qa = _mm256_fnmadd_ps(bard, bard, baba);
    let qb = _mm256_fmsub_ps(baba, rdoa, _mm256_mul_ps(baoa, bard));
    let qc = _mm256_fmsub_ps(
        baba,
        oaoa,
        _mm256_fmadd_ps(baoa, baoa, _mm256_mul_ps(r2, baba)),
    );
    let h = _mm256_fmsub_ps(qb, qb, _mm256_mul_ps(qa, qc));
    // The smaller roots as in ray_lane, `c / (−b + √h)`, with 1/x estimated.
    let recip = |x: __m256| {
        let q = _mm256_max_ps(x, set(f32::MIN_POSITIVE));
        let r = _mm256_rcp_ps(q);
        _mm256_mul_ps(r, _mm256_fnmadd_ps(q, r, set(2.0)))
    };
    let den = _mm256_sub_ps(sqrt(_mm256_max_ps(h, zero)), qb);
    let t_side = _mm256_mul_ps(qc, recip(den));
    let y = _mm256_fmadd_ps(t_side, bard, baoa);
    let side_ok = and(
        and(
            and(ge(h, zero), gt(den, zero)),
            gt(qa, _mm256_mul_ps(set(1e-6), baba)),
        ),
        and(and(gt(y, zero), gt(baba, y)), ge(t_side, zero)),
    );
    let ca = _mm256_sub_ps(oaoa, r2);
    let ha = _mm256_fmsub_ps(rdoa, rdoa, ca);
    let den_a = _mm256_sub_ps(sqrt(_mm256_max_ps(ha, zero)), rdoa);
    let t_a = _mm256_mul_ps(ca, recip(den_a));
    let a_ok = and(and(ge(ha, zero), gt(den_a, zero)), ge(t_a, zero));
    let rdob = _mm256_sub_ps(rdoa, bard);
    let cb = _mm256_sub_ps(
        _mm256_add_ps(_mm256_fnmadd_ps(set(2.0), baoa, oaoa), baba),
        r2,
    );
    let hb = _mm256_fmsub_ps(rdob, rdob, cb);
    let den_b = _mm256_sub_ps(sqrt(_mm256_max_ps(hb, zero)), rdob);
    let t_b = _mm256_mul_ps(cb, recip(den_b));
    let b_ok = and(and(ge(hb, zero), gt(den_b, zero)), ge(t_b, zero));
    let inside = or(
        and(gt(zero, qc), and(ge(baoa, zero), ge(baba, baoa))),
        or(ge(zero, ca), ge(zero, cb)),
    );
    let t = _mm256_min_ps(
        _mm256_blendv_ps(inf, t_side, side_ok),
        _mm256_min_ps(
            _mm256_blendv_ps(inf, t_a, a_ok),
            _mm256_blendv_ps(inf, t_b, b_ok),
        ),
    );
    let t = _mm256_blendv_ps(_mm256_add_ps(t, skip), skip, inside);
    let t = _mm256_blendv_ps(inf, t, ge(r2, zero));
    let mut out = [0.0f32; 8];
    _mm256_storeu_ps(out.as_mut_ptr(), t);
    out
}

/// The closest distance between the segments `p0`–`p1` and `q0`–`q1` (Ericson,
/// Real-Time Collision Detection §5.1.9, clamped to both segments).
pub fn segment_distance(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> f32 {
    let (d1, d2, r) = (
        (p1 - p0).as_dvec3(),
        (q1 - q0).as_dvec3(),
        (p0 - q0).as_dvec3(),
    );
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let eps = 1e-18;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let pc = p0.as_dvec3() + d1 * s;
    let qc = q0.as_dvec3() + d2 * t;
    (pc - qc).length() as f32
}

/// The tightest capsule about the unit axis direction `d` holding every point
/// (see the module's comment). `None` without points.
pub fn fit_about(points: &[DVec3], d: DVec3) -> Option<(Capsule, f64)> {
    if points.is_empty() {
        return None;
    }
    // An orthonormal frame (d, u, w).
    let u = d.any_orthonormal_vector();
    let w = d.cross(u);
    let flat: Vec<DVec2> = points
        .iter()
        .map(|p| DVec2::new(p.dot(u), p.dot(w)))
        .collect();
    let (centre, _) = enclosing_circle(&flat);
    // The radius measured again from the centre: no point outside by rounding.
    let mut r2: f64 = 0.0;
    for q in &flat {
        r2 = r2.max((*q - centre).length_squared());
    }
    let r2 = r2 * (1.0 + 1e-9) + 1e-30;
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, q) in points.iter().zip(&flat) {
        let t = p.dot(d);
        let reach = (r2 - (*q - centre).length_squared()).max(0.0).sqrt();
        t0 = t0.min(t + reach);
        t1 = t1.max(t - reach);
    }
    let axis = u * centre.x + w * centre.y;
    let capsule = if t0 <= t1 {
        Capsule {
            a: (axis + d * t0).as_vec3(),
            b: (axis + d * t1).as_vec3(),
            radius: r2.sqrt() as f32,
        }
    } else {
        // Shorter than wide: the sphere about the middle of the axis span.
        let c = axis + d * (0.5 * (t0 + t1));
        let r = points.iter().map(|p| (*p - c).length()).fold(0.0, f64::max);
        Capsule {
            a: c.as_vec3(),
            b: c.as_vec3(),
            radius: r as f32,
        }
    };
    // f32 storage: grow the radius by what rounding the ends may have cost.
    let mut c = capsule;
    let worst = points
        .iter()
        .map(|p| c.signed_distance(p.as_vec3()))
        .fold(0.0f32, f32::max);
    c.radius += worst.max(0.0) + c.radius * 1e-6;
    Some((c, c.volume()))
}

/// The smallest circle holding every point (Welzl's algorithm in its iterative
/// form, the points in a fixed pseudo-random order: expected linear time).
pub fn enclosing_circle(points: &[DVec2]) -> (DVec2, f64) {
    let mut p = points.to_vec();
    // A fixed shuffle (xorshift): deterministic fits, expected linear time.
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    for i in (1..p.len()).rev() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        p.swap(i, (s % (i as u64 + 1)) as usize);
    }
    let Some(&first) = p.first() else {
        return (DVec2::ZERO, 0.0);
    };
    let out = |c: DVec2, r2: f64, q: DVec2| (q - c).length_squared() > r2 * (1.0 + 1e-12) + 1e-300;
    let (mut c, mut r2) = (first, 0.0);
    for i in 1..p.len() {
        if !out(c, r2, p[i]) {
            continue;
        }
        (c, r2) = (p[i], 0.0);
        for j in 0..i {
            if !out(c, r2, p[j]) {
                continue;
            }
            c = (p[i] + p[j]) * 0.5;
            r2 = (p[i] - c).length_squared();
            for k in 0..j {
                if out(c, r2, p[k]) {
                    (c, r2) = circumcircle(p[i], p[j], p[k]);
                }
            }
        }
    }
    (c, r2.sqrt())
}

/// The circle through three points; for (nearly) collinear ones, the circle on the
/// farthest pair.
fn circumcircle(a: DVec2, b: DVec2, c: DVec2) -> (DVec2, f64) {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * ab.perp_dot(ac);
    let scale = ab.length_squared().max(ac.length_squared());
    if d.abs() <= 1e-12 * scale {
        let pairs = [(a, b), (a, c), (b, c)];
        let (p, q) = pairs
            .into_iter()
            .max_by(|x, y| {
                (x.0 - x.1)
                    .length_squared()
                    .total_cmp(&(y.0 - y.1).length_squared())
            })
            .expect("three pairs");
        let m = (p + q) * 0.5;
        return (m, (p - m).length_squared());
    }
    let (b2, c2) = (ab.length_squared(), ac.length_squared());
    let centre = DVec2::new(ac.y * b2 - ab.y * c2, ab.x * c2 - ac.x * b2) / d;
    (a + centre, centre.length_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 lanes (estimated roots and division) against the one-lane form on
    /// random capsules: spheres (`a == b`), thin and fat ones, origins far away,
    /// near and inside, rays along the axis, empty lanes.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn eight_lanes_give_what_one_lane_gives() {
        if !crate::cpu::has_avx2() {
            return;
        }
        let mut rng = crate::skin::testing::Rng::new(0x9E37_79B9_7F4A_7C15);
        let mut f = move || rng.next();
        let (mut hits, mut inside) = (0, 0);
        for round in 0..4000 {
            let (mut a, mut ba) = ([[0.0f32; 8]; 3], [[0.0f32; 8]; 3]);
            let (mut r2, mut reach) = ([0.0f32; 8], [0.0f32; 8]);
            for l in 0..8 {
                let p = Vec3::new(f(), f(), f()) * 2.0 - 1.0;
                let q = if l == 3 {
                    p
                } else {
                    p + (Vec3::new(f(), f(), f()) - 0.5)
                };
                let r = 0.01 + 0.4 * f();
                for k in 0..3 {
                    a[k][l] = p[k];
                    ba[k][l] = q[k] - p[k];
                }
                r2[l] = if l == 7 && round % 3 == 0 {
                    -1.0
                } else {
                    r * r
                };
                reach[l] = (q - p).length() + r;
            }
            let scale = [0.5f32, 3.0, 400.0][round % 3];
            let origin = (Vec3::new(f(), f(), f()) - 0.5) * scale;
            let d = if round % 11 == 0 {
                Vec3::new(ba[0][0], ba[1][0], ba[2][0]).normalize_or(Vec3::X)
            } else {
                ((Vec3::new(f(), f(), f()) - 0.5) - origin).normalize_or(Vec3::Y)
            };
            let (o, dv) = ([origin.x, origin.y, origin.z], [d.x, d.y, d.z]);
            // SAFETY: checked above.
            let got = unsafe { ray_lanes_avx2(&a, &ba, &r2, &reach, o, dv) };
            for l in 0..8 {
                let oa = [o[0] - a[0][l], o[1] - a[1][l], o[2] - a[2][l]];
                let want = if r2[l] < 0.0 {
                    f32::INFINITY
                } else {
                    ray_lane(oa, [ba[0][l], ba[1][l], ba[2][l]], r2[l], reach[l], dv)
                };
                if want.is_finite() {
                    hits += 1;
                    inside += (want == 0.0) as usize;
                    assert!(
                        (got[l] - want).abs() <= 2e-5 * want.max(1.0),
                        "round {round} lane {l}: {} against {want}",
                        got[l]
                    );
                } else {
                    assert_eq!(got[l], f32::INFINITY, "round {round} lane {l}");
                }
            }
        }
        assert!(hits > 2000 && inside > 50, "{hits} hits, {inside} inside");
    }
}
