//! Property tests: the flat forward pass against the recursive push/pop walk, Euler
//! round trips, BVH write-then-read on random clips, and the reader on mutated files.

mod common;

use glam::{Mat4, Quat, Vec3};
use osteon::io::bvh::{parse_bvh, write_bvh_to, ReadOptions};
use osteon::math::{euler_to_quat, quat_to_euler, quat_to_euler_near};
use osteon::{
    forward_kinematics, Axis, Channel, ChannelLayout, Clip, JointDef, PoseRef, PositionMode,
    Skeleton,
};
use proptest::prelude::*;

/// A random tree: joint i's parent is any earlier joint, or none.
fn skeleton_strategy(max: usize) -> impl Strategy<Value = Vec<Option<usize>>> {
    (1..max).prop_flat_map(|n| {
        (0..n)
            .map(|i| {
                if i == 0 {
                    Just(None).boxed()
                } else {
                    prop_oneof![1 => Just(None), 8 => (0..i).prop_map(Some)].boxed()
                }
            })
            .collect::<Vec<_>>()
    })
}

fn quat() -> impl Strategy<Value = Quat> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
        .prop_filter("non-zero", |(x, y, z, w)| {
            x * x + y * y + z * z + w * w > 0.01
        })
        .prop_map(|(x, y, z, w)| Quat::from_xyzw(x, y, z, w).normalize())
}

fn vec3(r: f32) -> impl Strategy<Value = Vec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// The lecture's recursive drawing walk: push the parent matrix, multiply the local
/// one, recurse into the children, pop.
fn recursive(parents: &[Option<usize>], local: &[Mat4], j: usize, parent: Mat4, out: &mut [Mat4]) {
    let m = parent * local[j];
    out[j] = m;
    for c in 0..parents.len() {
        if parents[c] == Some(j) {
            recursive(parents, local, c, m, out);
        }
    }
}

const ORDERS: [[Axis; 3]; 6] = [
    [Axis::X, Axis::Y, Axis::Z],
    [Axis::X, Axis::Z, Axis::Y],
    [Axis::Y, Axis::X, Axis::Z],
    [Axis::Y, Axis::Z, Axis::X],
    [Axis::Z, Axis::X, Axis::Y],
    [Axis::Z, Axis::Y, Axis::X],
];

/// A random channel layout: a subset of the six channels in a random order.
fn layout_strategy() -> impl Strategy<Value = ChannelLayout> {
    let all = vec![
        Channel::Position(Axis::X),
        Channel::Position(Axis::Y),
        Channel::Position(Axis::Z),
        Channel::Rotation(Axis::X),
        Channel::Rotation(Axis::Y),
        Channel::Rotation(Axis::Z),
    ];
    (Just(all).prop_shuffle(), 0..=6usize).prop_map(|(v, n)| ChannelLayout::new(&v[..n]).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn flat_forward_kinematics_equals_recursive_walk(
        parents in skeleton_strategy(40),
        seed in proptest::collection::vec((quat(), vec3(50.0)), 40),
    ) {
        let n = parents.len();
        let joints: Vec<JointDef> = (0..n).map(|i| JointDef::new(format!("j{i}"), parents[i], seed[i].1)).collect();
        let sk = Skeleton::new(joints).unwrap();
        let rotations: Vec<Quat> = seed[..n].iter().map(|s| s.0).collect();
        let translations: Vec<Vec3> = seed[..n].iter().map(|s| s.1).collect();
        let mut flat = vec![Mat4::IDENTITY; n];
        forward_kinematics(&sk, PoseRef { rotations: &rotations, translations: &translations, scales: &[] }, &mut flat).unwrap();
        let local: Vec<Mat4> = (0..n).map(|i| Mat4::from_rotation_translation(rotations[i], translations[i])).collect();
        let mut want = vec![Mat4::IDENTITY; n];
        for r in 0..n {
            if parents[r].is_none() {
                recursive(&parents, &local, r, Mat4::IDENTITY, &mut want);
            }
        }
        for i in 0..n {
            let depth = sk.depth(i) as f32 + 1.0;
            prop_assert!(flat[i].abs_diff_eq(want[i], 2e-4 * 50.0 * depth), "joint {i}: {} vs {}", flat[i], want[i]);
        }
    }

    #[test]
    fn euler_round_trip_every_order(order in 0..6usize, a in -3.1f32..3.1, b in -1.55f32..1.55, c in -3.1f32..3.1) {
        let axes = ORDERS[order];
        let q = euler_to_quat(&axes, &[a, b, c]);
        let e = quat_to_euler(&axes, q);
        // Inside the principal range the angles come back themselves.
        prop_assert!((e[0] - a).abs() < 1e-3 && (e[1] - b).abs() < 1e-3 && (e[2] - c).abs() < 1e-3, "{e:?} vs {:?}", [a, b, c]);
        let any = quat_to_euler(&axes, Quat::from_xyzw(a, b, c, 0.3).normalize());
        let back = euler_to_quat(&axes, &any);
        prop_assert!(back.dot(Quat::from_xyzw(a, b, c, 0.3).normalize()).abs() > 1.0 - 1e-5);
    }

    #[test]
    fn euler_near_is_continuous(order in 0..6usize, start in vec3(3.0), step in vec3(0.05)) {
        // A smooth path of rotations gives angles that never jump between neighbours.
        let axes = ORDERS[order];
        let mut prev = [0.0f32; 3];
        let mut first = true;
        for k in 0..200 {
            let ang = start + step * k as f32;
            let q = euler_to_quat(&axes, &ang.to_array());
            let e = if first { quat_to_euler(&axes, q) } else { quat_to_euler_near(&axes, q, prev) };
            prop_assert!(euler_to_quat(&axes, &e).dot(q).abs() > 1.0 - 1e-5);
            if !first {
                let jump = (e[0] - prev[0]).abs().max((e[1] - prev[1]).abs()).max((e[2] - prev[2]).abs());
                // Near gimbal lock the outer angles may move fast, but never by a turn.
                prop_assert!(jump < 3.0, "frame {k}: {prev:?} -> {e:?}");
            }
            prev = e;
            first = false;
        }
    }

    #[test]
    fn bvh_write_then_read_is_identical(
        parents in skeleton_strategy(12),
        layouts in proptest::collection::vec(layout_strategy(), 12),
        offsets in proptest::collection::vec(vec3(100.0), 12),
        frames in 0..5usize,
        raw in proptest::collection::vec(-720.0f32..720.0, 12 * 6 * 5),
        dt in 0.001f64..1.0,
    ) {
        let n = parents.len();
        let joints: Vec<JointDef> = (0..n).map(|i| JointDef::new(format!("j:{i}"), parents[i], offsets[i]).with_channels(layouts[i])).collect();
        let sk = Skeleton::new(joints).unwrap();
        let per = sk.channel_count();
        prop_assume!(per > 0);
        let values = raw[..per * frames].to_vec();
        let clip = Clip::from_channels(sk, dt, values, PositionMode::Replace).unwrap();
        let mut text = Vec::new();
        write_bvh_to(&mut text, &clip).unwrap();
        let back = parse_bvh(&text, &ReadOptions::strict()).unwrap().clip;
        prop_assert_eq!(back.frame_time(), dt);
        prop_assert_eq!(back.num_frames(), frames);
        // BVH lists joints depth first: a skeleton in another parents-first order comes
        // back reordered, so joints are matched by name.
        let (a, b) = (clip.skeleton(), back.skeleton());
        let orig: Vec<usize> = (0..n).map(|j| a.find(b.name(j)).unwrap()).collect();
        let start = |s: &Skeleton, j: usize| (0..j).map(|i| s.channels(i).len()).sum::<usize>();
        for j in 0..n {
            let o = orig[j];
            prop_assert_eq!(b.parent(j).map(|p| orig[p]), a.parent(o));
            prop_assert_eq!(b.channels(j), a.channels(o));
            prop_assert_eq!(b.offset(j), a.offset(o));
            let len = a.channels(o).len();
            for f in 0..frames {
                let (va, vb) = (clip.channel_values(), back.channel_values());
                prop_assert_eq!(&vb[f * per + start(b, j)..][..len], &va[f * per + start(a, o)..][..len]);
                prop_assert_eq!(back.frame(f).rotations[j], clip.frame(f).rotations[o]);
            }
        }
    }

    #[test]
    fn edited_clips_write_rotations_back_as_the_same_rotations(
        order in 0..6usize,
        path in proptest::collection::vec(vec3(7.0), 2..20),
    ) {
        // Rotations far outside ±180° in the file, edited, then written from quaternions.
        let layout = ChannelLayout::new(&ORDERS[order].map(Channel::Rotation)).unwrap();
        let sk = Skeleton::new(vec![JointDef::new("r", None, Vec3::ZERO).with_channels(layout), JointDef::end_site("e", 0, Vec3::Y)]).unwrap();
        let values: Vec<f32> = path.iter().flat_map(|v| v.to_array().map(f32::to_degrees)).collect();
        let mut clip = Clip::from_channels(sk, 0.1, values, PositionMode::Replace).unwrap();
        clip.rotations_mut();
        let mut text = Vec::new();
        write_bvh_to(&mut text, &clip).unwrap();
        let back = parse_bvh(&text, &ReadOptions::default()).unwrap().clip;
        for (a, b) in back.rotations().iter().zip(clip.rotations()) {
            prop_assert!(a.dot(*b).abs() > 1.0 - 1e-5);
        }
    }
}

/// Mutations of real and project files: bytes dropped, duplicated, replaced, runs cut
/// out. The reader returns (a clip or an error) and never panics.
fn mutate(bytes: &[u8], ops: &[(u8, usize, u8)]) -> Vec<u8> {
    let mut v = bytes.to_vec();
    for &(op, at, byte) in ops {
        if v.is_empty() {
            break;
        }
        let i = at % v.len();
        match op % 5 {
            0 => {
                v.remove(i);
            }
            1 => v.insert(i, v[i]),
            2 => v[i] = byte,
            3 => {
                let end = (i + 1 + byte as usize).min(v.len());
                v.drain(i..end);
            }
            _ => {
                let s: Vec<u8> = v[i..(i + byte as usize).min(v.len())].to_vec();
                v.splice(i..i, s);
            }
        }
    }
    v
}

fn mutation_corpus() -> Vec<Vec<u8>> {
    let mut files: Vec<std::path::PathBuf> = [
        "lecture_arm.bvh",
        "token_quirks.bvh",
        "channel_layouts.bvh",
        "multi_root.bvh",
    ]
    .iter()
    .map(|n| common::test_file(n))
    .collect();
    if let Some(d) = common::shared_data() {
        files.push(d.join("bvh/games105_run_forward.bvh"));
    }
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn mutated_files_never_panic(which in 0..5usize, ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..12)) {
        let corpus = mutation_corpus();
        let bytes = mutate(&corpus[which % corpus.len()], &ops);
        for opts in [ReadOptions::default(), ReadOptions::lenient(), ReadOptions::strict()] {
            if let Ok(b) = parse_bvh(&bytes, &opts) {
                // Whatever was read is usable: its frames run through FK.
                let mut m = vec![Mat4::IDENTITY; b.clip.num_joints()];
                for f in 0..b.clip.num_frames().min(3) {
                    forward_kinematics(b.clip.skeleton(), b.clip.frame(f), &mut m).unwrap();
                }
            }
        }
        let _ = osteon::io::bvh::validate_bvh(&bytes, &ReadOptions::default());
    }
}
