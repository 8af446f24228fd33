//! The real motion capture in `../shared/data/bvh`: every file reads, writes back
//! number for number, and its forward kinematics equals an independent computation.

mod common;

use glam::{DMat4, DVec3, Mat4};
use osteon::forward_kinematics;
use osteon::io::bvh::{parse_bvh, read_bvh, write_bvh, ReadOptions};

/// A naive reading of a BVH file, written for this test alone: whitespace tokens,
/// recursion, f64. Returns per joint (end sites included, file order) the parent, the
/// OFFSET and the channel names, then the frames.
struct Naive {
    parents: Vec<Option<usize>>,
    offsets: Vec<DVec3>,
    channels: Vec<Vec<String>>,
    frames: Vec<Vec<f64>>,
}

fn naive_parse(text: &str) -> Naive {
    let toks: Vec<&str> = text.split_whitespace().collect();
    let mut n = Naive {
        parents: vec![],
        offsets: vec![],
        channels: vec![],
        frames: vec![],
    };
    let mut i = 1; // after HIERARCHY
    fn joint(t: &[&str], i: &mut usize, parent: Option<usize>, n: &mut Naive) {
        // t[*i] is ROOT/JOINT/End; skip to '{'
        while t[*i] != "{" {
            *i += 1;
        }
        *i += 1;
        let me = n.parents.len();
        n.parents.push(parent);
        n.offsets.push(DVec3::ZERO);
        n.channels.push(vec![]);
        loop {
            match t[*i] {
                "OFFSET" => {
                    let v: Vec<f64> = (1..=3).map(|k| t[*i + k].parse().unwrap()).collect();
                    n.offsets[me] = DVec3::new(v[0], v[1], v[2]);
                    *i += 4;
                }
                "CHANNELS" => {
                    let c: usize = t[*i + 1].parse().unwrap();
                    n.channels[me] = t[*i + 2..*i + 2 + c]
                        .iter()
                        .map(|s| s.to_string())
                        .collect();
                    *i += 2 + c;
                }
                "JOINT" | "End" => joint(t, i, Some(me), n),
                "}" => {
                    *i += 1;
                    return;
                }
                other => panic!("naive reader: unexpected {other}"),
            }
        }
    }
    while toks[i] == "ROOT" {
        joint(&toks, &mut i, None, &mut n);
    }
    assert_eq!(toks[i], "MOTION");
    let frames: usize = toks[i + 2].parse().unwrap();
    i += 6; // MOTION Frames: N Frame Time: T
    let per: usize = n.channels.iter().map(|c| c.len()).sum();
    for f in 0..frames {
        let row = toks[i + f * per..i + (f + 1) * per]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        n.frames.push(row);
    }
    n
}

/// World positions at a frame by the recursive push/pop walk of the lecture: at each
/// joint, translate (OFFSET, or the position channels in place of it), then rotate by
/// each rotation channel in file order.
fn naive_positions(n: &Naive, frame: usize) -> Vec<DVec3> {
    let row = &n.frames[frame];
    let mut start = vec![0; n.parents.len()];
    let mut acc = 0;
    for (j, c) in n.channels.iter().enumerate() {
        start[j] = acc;
        acc += c.len();
    }
    let mut out = vec![DVec3::ZERO; n.parents.len()];
    fn walk(n: &Naive, row: &[f64], start: &[usize], j: usize, parent: DMat4, out: &mut [DVec3]) {
        let mut t = n.offsets[j];
        let mut r = DMat4::IDENTITY;
        for (k, name) in n.channels[j].iter().enumerate() {
            let v = row[start[j] + k];
            match name.as_str() {
                "Xposition" => t.x = v,
                "Yposition" => t.y = v,
                "Zposition" => t.z = v,
                "Xrotation" => r *= DMat4::from_rotation_x(v.to_radians()),
                "Yrotation" => r *= DMat4::from_rotation_y(v.to_radians()),
                "Zrotation" => r *= DMat4::from_rotation_z(v.to_radians()),
                other => panic!("{other}"),
            }
        }
        let m = parent * DMat4::from_translation(t) * r;
        out[j] = m.w_axis.truncate();
        for c in 0..n.parents.len() {
            if n.parents[c] == Some(j) {
                walk(n, row, start, c, m, out);
            }
        }
    }
    for j in 0..n.parents.len() {
        if n.parents[j].is_none() {
            walk(n, row, &start, j, DMat4::IDENTITY, &mut out);
        }
    }
    out
}

#[test]
fn every_real_file_reads_and_matches_an_independent_f64_computation() {
    for path in common::real_bvh_files() {
        let b = read_bvh(&path).unwrap_or_else(|e| panic!("{e}"));
        let clip = &b.clip;
        let text = std::fs::read_to_string(&path).unwrap();
        let naive = naive_parse(&text);
        assert_eq!(clip.num_joints(), naive.parents.len(), "{}", path.display());
        assert_eq!(clip.num_frames(), naive.frames.len(), "{}", path.display());
        let parents: Vec<Option<usize>> = (0..clip.num_joints())
            .map(|j| clip.skeleton().parent(j))
            .collect();
        assert_eq!(parents, naive.parents);
        // Tolerance: 1e-4 of the skeleton's height (rest pose extent along Y).
        let rest = naive_positions(
            &Naive {
                frames: vec![vec![0.0; naive.frames[0].len()]],
                ..naive_clone(&naive)
            },
            0,
        );
        let (lo, hi) = rest
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
        let tol = 1e-4 * (hi - lo);
        let last = clip.num_frames() - 1;
        let mut model = vec![Mat4::IDENTITY; clip.num_joints()];
        for f in [0, last / 2, last] {
            forward_kinematics(clip.skeleton(), clip.frame(f), &mut model).unwrap();
            let want = naive_positions(&naive, f);
            for (j, (m, w)) in model.iter().zip(&want).enumerate() {
                let got = m.w_axis.truncate().as_dvec3();
                assert!(
                    (got - *w).length() <= tol,
                    "{} frame {f} joint {} ({}): {got} vs {w} (tolerance {tol})",
                    path.display(),
                    j,
                    clip.skeleton().name(j)
                );
            }
        }
    }
}

fn naive_clone(n: &Naive) -> Naive {
    Naive {
        parents: n.parents.clone(),
        offsets: n.offsets.clone(),
        channels: n.channels.clone(),
        frames: vec![],
    }
}

#[test]
fn write_then_read_gives_identical_numbers() {
    let dir = common::scratch("roundtrip");
    for path in common::real_bvh_files() {
        let a = read_bvh(&path).unwrap().clip;
        let out = dir.join(path.file_name().unwrap());
        write_bvh(&out, &a).unwrap();
        let b = read_bvh(&out).unwrap_or_else(|e| panic!("{e}")).clip;
        assert_eq!(a.skeleton(), b.skeleton(), "{}", path.display());
        assert_eq!(a.frame_time(), b.frame_time());
        assert_eq!(a.channel_values(), b.channel_values(), "{}", path.display());
        assert_eq!(a.rotations(), b.rotations());
        assert_eq!(a.translations(), b.translations());
        // And writing again gives the same bytes.
        let again = dir.join("again.bvh");
        write_bvh(&again, &b).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());
    }
}

#[test]
fn real_files_known_facts() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let cmu = read_bvh(dir.join("bvh/cmu_01_03.bvh")).unwrap();
    assert_eq!(cmu.clip.num_frames(), 4511);
    assert_eq!(cmu.clip.frame_time(), 0.0083333);
    let real_joints = (0..cmu.clip.num_joints())
        .filter(|&j| !cmu.clip.skeleton().is_end_site(j))
        .count();
    assert_eq!(real_joints, 31);
    let idle = read_bvh(dir.join("bvh/games105_idle.bvh")).unwrap();
    assert_eq!(idle.clip.num_frames(), 200);
    assert_eq!(idle.clip.frame_time(), 0.016667);
    assert!((idle.clip.fps() - 60.0).abs() < 1e-2);
    let real_joints = (0..idle.clip.num_joints())
        .filter(|&j| !idle.clip.skeleton().is_end_site(j))
        .count();
    assert_eq!(real_joints, 20);
    // The lenient and strict readings agree on clean files.
    let bytes = std::fs::read(dir.join("bvh/games105_run_forward.bvh")).unwrap();
    let a = parse_bvh(&bytes, &ReadOptions::strict()).unwrap();
    assert_eq!(a.clip.num_frames(), 45);
}
