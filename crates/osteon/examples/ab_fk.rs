use osteon::glam::{Mat3A, Mat4, Quat, Vec3, Vec3A};
use osteon::{forward_kinematics, JointDef, Pose, Skeleton};
use std::hint::black_box;
use std::time::Instant;
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}
fn compose_rigid(parent: &Mat4, q: Quat, t: Vec3) -> Mat4 {
    let r = Mat3A::from_quat(q);
    let (c0, c1, c2) = (parent.x_axis, parent.y_axis, parent.z_axis);
    let col = |v: Vec3A| c0 * v.x + c1 * v.y + c2 * v.z;
    Mat4::from_cols(
        col(r.x_axis),
        col(r.y_axis),
        col(r.z_axis),
        c0 * t.x + c1 * t.y + c2 * t.z + parent.w_axis,
    )
}
fn old(parents: &[i32], pose: &Pose, model: &mut [Mat4]) {
    let mut prev = Mat4::IDENTITY;
    for i in 0..parents.len() {
        let (q, t) = (pose.rotations[i], pose.translations[i]);
        let p = parents[i];
        prev = if p < 0 {
            Mat4::from_rotation_translation(q, t)
        } else if p as usize == i.wrapping_sub(1) {
            compose_rigid(&prev, q, t)
        } else {
            compose_rigid(&model[p as usize], q, t)
        };
        model[i] = prev;
    }
}
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().unwrap())
        .unwrap_or(31);
    let mut r = Rng(0x9E3779B97F4A7C15);
    let mut defs = vec![JointDef::new("j0", None, Vec3::ZERO)];
    for i in 1..n {
        let p = if r.next() < 0.7 {
            i - 1
        } else {
            (r.next() * i as f32) as usize % i
        };
        defs.push(JointDef::new(format!("j{i}"), Some(p), Vec3::ZERO));
    }
    let sk = Skeleton::new(defs).unwrap();
    let pose = Pose {
        rotations: (0..n)
            .map(|_| {
                Quat::from_xyzw(
                    r.next() - 0.5,
                    r.next() - 0.5,
                    r.next() - 0.5,
                    r.next() - 0.5,
                )
                .normalize()
            })
            .collect(),
        translations: (0..n)
            .map(|_| Vec3::new(r.next(), r.next(), r.next()))
            .collect(),
        scales: vec![],
    };
    let mut m = vec![Mat4::IDENTITY; n];
    let mut m2 = vec![Mat4::IDENTITY; n];
    old(sk.parents(), &pose, &mut m2);
    forward_kinematics(&sk, pose.as_ref(), &mut m).unwrap();
    let d = m
        .iter()
        .zip(&m2)
        .map(|(a, b)| {
            (*a - *b)
                .to_cols_array()
                .iter()
                .fold(0f32, |x, y| x.max(y.abs()))
        })
        .fold(0f32, f32::max);
    println!("max diff {d}");
    let calls = 200_000;
    let mut ratios = vec![];
    for _ in 0..15 {
        let t = Instant::now();
        for _ in 0..calls {
            old(sk.parents(), black_box(&pose), &mut m2);
            black_box(&m2);
        }
        let a = t.elapsed().as_secs_f64();
        let t = Instant::now();
        for _ in 0..calls {
            forward_kinematics(&sk, black_box(pose.as_ref()), &mut m).unwrap();
            black_box(&m);
        }
        let b = t.elapsed().as_secs_f64();
        ratios.push((
            a / b,
            n as f64 * calls as f64 / b / 1e6,
            n as f64 * calls as f64 / a / 1e6,
        ));
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("n {n} new/old speed ratio median {:.2} (min {:.2} max {:.2}); new {:.0} old {:.0} M joints/s", ratios[7].0, ratios[0].0, ratios[14].0, ratios[7].1, ratios[7].2);
}
