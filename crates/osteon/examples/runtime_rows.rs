//! osteon's side of `bench/peers/ozz.sh`: the runtime jobs ozz-animation's harness
//! (`../shared/peers/ozz/harness.cc`) times, on the same inputs, printed as its lines
//! `RESULT <name> <unit> <best rate> <median rate> <reps> <items per call>`:
//!
//! - `ltm_pose_synth31`, `ltm_pose_synth100`, `ltm_pose_clip`: forward kinematics of
//!   one pose repeated (hot cache), random locals, on a random tree made by the
//!   harness's rule (parent of i is i-1 with probability 0.7, else uniform below i;
//!   xorshift64 13/7/17 from 0x9E3779B97F4A7C15, draws (s >> 40) / 2^24) and on the
//!   clip's skeleton (end sites included);
//! - `ltm_clip`: forward kinematics of every stored frame of the clip, locals given;
//! - `skin_<V>_t<T>`: LBS with 4 influences, positions and normals (normals by the
//!   blended matrix, renormalised), 32 random rigid matrices, V vertices, T threads.
//!
//! Each measurement is calibrated to about 100 ms a repetition, then run 9 times
//! (best and median rate), as the harness does.
//!
//!     cargo run --release -p osteon --features parallel --example runtime_rows FILE.bvh [--only ltm|skin]

use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{lbs, NormalMode, SkinWeights};
use osteon::{forward_kinematics, JointDef, Pose, Skeleton};
use std::hint::black_box;
use std::time::Instant;

/// The harness's xorshift64 and its draw in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn quat(&mut self) -> Quat {
        let v = Quat::from_xyzw(
            self.next() - 0.5,
            self.next() - 0.5,
            self.next() - 0.5,
            self.next() - 0.5,
        );
        if v.length_squared() < 1e-6 {
            Quat::IDENTITY
        } else {
            v.normalize()
        }
    }
}

/// Calls `f` (which does `items` items) for about 100 ms a repetition, 9 repetitions,
/// and prints the harness's line.
fn measure(name: &str, unit: &str, items: f64, scale: f64, mut f: impl FnMut()) {
    f();
    let mut calls = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        let s = t.elapsed().as_secs_f64();
        if s > 0.02 || calls > 1 << 24 {
            calls = ((calls as f64) * 0.1 / s.max(1e-9)).ceil().max(1.0) as usize;
            break;
        }
        calls *= 4;
    }
    let mut rates: Vec<f64> = (0..9)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                f();
            }
            items * calls as f64 / t.elapsed().as_secs_f64() / scale
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    println!(
        "RESULT {name} {unit} {:.2} {:.2} 9 {items}",
        rates[8], rates[4]
    );
}

/// The harness's synthetic tree of `n` joints.
fn synthetic(n: usize) -> Skeleton {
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
    Skeleton::new(defs).expect("parents come first")
}

fn ltm_pose(name: &str, sk: &Skeleton, r: &mut Rng) {
    let n = sk.len();
    let pose = Pose {
        rotations: (0..n).map(|_| r.quat()).collect(),
        translations: (0..n)
            .map(|_| Vec3::new(r.next(), r.next(), r.next()))
            .collect(),
        scales: Vec::new(),
    };
    let mut model = vec![Mat4::IDENTITY; n];
    measure(name, "Mjoints/s", n as f64, 1e6, || {
        forward_kinematics(sk, black_box(pose.as_ref()), &mut model).unwrap();
        black_box(&model);
    });
}

fn main() {
    // Two threads as the harness has them: this one and one worker, this one doing its
    // share (rayon's `use_current_thread`), rather than this one asleep while two pool
    // threads work, which costs two wake-ups a call instead of one.
    #[cfg(feature = "parallel")]
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .use_current_thread()
        .build_global()
        .expect("the global pool is built first");
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("a BVH file");
    // `--only ltm` or `--only skin`, as the harness's groups.
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .map(String::as_str);
    let want = |group: &str| only.is_none_or(|o| o.split(',').any(|g| g == group));
    let clip = osteon::io::bvh::read_bvh(path).expect("a BVH file").clip;
    let mut r = Rng(0x2545F4914F6CDD1D);
    if want("ltm") {
        ltm_rows(&clip, &mut r);
    }
    if want("skin") {
        skin_rows(&mut r);
    }
}

fn ltm_rows(clip: &osteon::Clip, r: &mut Rng) {
    ltm_pose("ltm_pose_synth31", &synthetic(31), r);
    ltm_pose("ltm_pose_synth100", &synthetic(100), r);
    ltm_pose("ltm_pose_clip", clip.skeleton(), r);
    let (frames, joints) = (clip.num_frames(), clip.num_joints());
    let mut model = vec![Mat4::IDENTITY; joints];
    measure(
        "ltm_clip",
        "Mjoints/s",
        (frames * joints) as f64,
        1e6,
        || {
            for f in 0..frames {
                forward_kinematics(clip.skeleton(), clip.frame(f), &mut model).unwrap();
            }
            black_box(&model);
        },
    );
}

fn skin_rows(r: &mut Rng) {
    let palette: Vec<Mat4> = (0..32)
        .map(|_| Mat4::from_rotation_translation(r.quat(), Vec3::new(r.next(), r.next(), r.next())))
        .collect();
    for (v, threads) in [(100_000usize, 1), (1_000_000, 1), (100_000, 2)] {
        let positions: Vec<Vec3> = (0..v)
            .map(|_| Vec3::new(r.next(), r.next(), r.next()))
            .collect();
        let normals: Vec<Vec3> = (0..v)
            .map(|_| {
                Vec3::new(r.next() - 0.5, r.next() - 0.5, r.next() - 0.5).normalize_or(Vec3::Y)
            })
            .collect();
        let weights = SkinWeights::from_influences(
            4,
            32,
            (0..v).map(|_| {
                (0..4)
                    .map(|_| ((r.next() * 32.0) as u32 % 32, r.next() + 0.01))
                    .collect()
            }),
        )
        .unwrap();
        let (mut op, mut on) = (vec![Vec3::ZERO; v], vec![Vec3::ZERO; v]);
        let name = format!("skin_{v}_t{threads}");
        measure(&name, "Mvertices/s", v as f64, 1e6, || {
            if threads == 1 {
                lbs(
                    &palette,
                    &weights,
                    &positions,
                    &normals,
                    &mut op,
                    &mut on,
                    NormalMode::Rigid,
                )
                .unwrap();
            } else {
                #[cfg(feature = "parallel")]
                osteon::skin::lbs::lbs_parallel(
                    &palette,
                    &weights,
                    &positions,
                    &normals,
                    &mut op,
                    &mut on,
                    NormalMode::Rigid,
                )
                .unwrap();
            }
            black_box(&op);
        });
    }
}
