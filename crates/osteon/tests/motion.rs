//! Motion graphs: the floor alignment against a brute-force search over angles, the
//! distance matrix against window sums taken point by point, the strongly connected
//! component against plain reachability, and a synthesized minute of the games105
//! clips that never jumps and is made of their frames.

mod common;

use osteon::glam::{Quat, Vec3};
use osteon::motion::align::{align, FloorAlign};
use osteon::motion::graph::largest_component;
use osteon::motion::{distance, synth, DistanceMatrix, GraphOptions, MotionGraph};

use common::Rng;

/// Σ |a - (R b + t)|² for a turn `angle`, with the best floor shift for it (the means'
/// difference), in f64.
fn cost(a: &[Vec3], b: &[Vec3], angle: f64) -> f64 {
    let r = osteon::glam::DQuat::from_rotation_y(angle);
    let n = a.len() as f64;
    let rb: Vec<_> = b.iter().map(|p| r * p.as_dvec3()).collect();
    let (ma, mb) = (
        a.iter().map(|p| p.as_dvec3()).sum::<osteon::glam::DVec3>() / n,
        rb.iter().copied().sum::<osteon::glam::DVec3>() / n,
    );
    let t = osteon::glam::DVec3::new(ma.x - mb.x, 0.0, ma.z - mb.z);
    a.iter()
        .zip(&rb)
        .map(|(p, q)| (p.as_dvec3() - (*q + t)).length_squared())
        .sum()
}

#[test]
fn floor_alignment_matches_a_search_over_angles() {
    let mut rng = Rng(0x2545F4914F6CDD1D);
    for case in 0..50 {
        let a: Vec<Vec3> = (0..40)
            .map(|_| {
                Vec3::new(
                    rng.next() * 2.0 - 1.0,
                    rng.next() * 2.0,
                    rng.next() * 2.0 - 1.0,
                )
            })
            .collect();
        let truth = FloorAlign {
            angle: (rng.next() * 2.0 - 1.0) * 3.1,
            x: rng.next() * 10.0 - 5.0,
            z: rng.next() * 10.0 - 5.0,
        };
        // b laid on a by `truth`: b = truth⁻¹(a), with some noise.
        let inv = truth.rotation().inverse();
        let b: Vec<Vec3> = a
            .iter()
            .map(|&p| {
                let noise = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 0.05;
                inv * (p - Vec3::new(truth.x, 0.0, truth.z)) + noise
            })
            .collect();
        let (found, rms) = align(&a, &b);
        // The search: every tenth of a degree, then a finer look around the best.
        let mut best = (f64::INFINITY, 0.0);
        for s in 0..3600 {
            let ang = (s as f64 / 10.0 - 180.0).to_radians();
            best = best.min_by_cost(cost(&a, &b, ang), ang);
        }
        for s in -100..=100 {
            let ang = best.1 + s as f64 * 1e-5;
            best = best.min_by_cost(cost(&a, &b, ang), ang);
        }
        let closed = cost(&a, &b, found.angle as f64);
        assert!(
            closed <= best.0 * (1.0 + 1e-6) + 1e-9,
            "case {case}: {closed} > {}",
            best.0
        );
        let d = (found.angle as f64 - best.1).rem_euclid(std::f64::consts::TAU);
        assert!(
            d.min(std::f64::consts::TAU - d) < 1e-3,
            "case {case}: angle {} vs {}",
            found.angle,
            best.1
        );
        assert!(((closed / a.len() as f64).sqrt() - rms as f64).abs() < 1e-4);
        // The shift lays b's mean on a's.
        let moved: Vec<Vec3> = b.iter().map(|&p| found.apply(p)).collect();
        let (ma, mb) = (
            a.iter().sum::<Vec3>() / 40.0,
            moved.iter().sum::<Vec3>() / 40.0,
        );
        assert!((ma.x - mb.x).abs() < 1e-4 && (ma.z - mb.z).abs() < 1e-4);
    }
}

trait MinByCost {
    fn min_by_cost(self, c: f64, a: f64) -> Self;
}
impl MinByCost for (f64, f64) {
    fn min_by_cost(self, c: f64, a: f64) -> Self {
        if c < self.0 {
            (c, a)
        } else {
            self
        }
    }
}

fn games105() -> Option<Vec<osteon::Clip>> {
    common::games105(&["walk_forward", "walk_and_turn_left", "run_forward", "idle"])
}

/// 3,000 entries of the matrix of `clips` against the alignment run on the windows'
/// points.
fn check_against_alignment(clips: &[osteon::Clip]) {
    let k = 10;
    let m = DistanceMatrix::new(clips, k).unwrap();
    let pos = distance::positions(clips).unwrap();
    let j = clips[0].num_joints();
    let mut rng = Rng(7);
    let mut checked = 0;
    for _ in 0..3000 {
        let (i, jj) = (
            (rng.next() * m.frames as f32) as usize,
            (rng.next() * m.frames as f32) as usize,
        );
        let (ci, fi) = m.locate(i);
        let (_, fj) = m.locate(jj);
        let valid = fi + k <= clips[ci].num_frames() && fj + 1 >= k;
        assert_eq!(valid, m.get(i, jj).is_finite(), "({i}, {jj})");
        if !valid {
            continue;
        }
        let b0 = jj + 1 - k;
        let (_, rms) = align(&pos[i * j..(i + k) * j], &pos[b0 * j..(jj + 1) * j]);
        let d = m.get(i, jj);
        assert!(
            (d - rms).abs() <= 1e-3 * (1.0 + rms),
            "({i}, {jj}): {d} vs {rms}"
        );
        checked += 1;
    }
    assert!(checked > 1000);
}

#[test]
fn distance_matrix_matches_window_sums_point_by_point() {
    let Some(clips) = games105() else { return };
    check_against_alignment(&MotionGraph::prepare(&clips[..2], &GraphOptions::default()).unwrap());
    // A long clip far from the origin: many row tiles and column blocks, the half
    // mirrored (cmu_01_03 at 30 fps: 1,129 frames, 38 joints).
    let dir = common::shared_data().unwrap();
    let cmu = osteon::io::bvh::read_bvh(dir.join("bvh/cmu_01_03.bvh"))
        .unwrap()
        .clip;
    check_against_alignment(&[cmu.resample(30.0).unwrap()]);
}

#[test]
fn largest_component_against_reachability() {
    let mut rng = Rng(99);
    for case in 0..200 {
        let n = 1 + (rng.next() * 40.0) as usize;
        let out: Vec<Vec<usize>> = (0..n)
            .map(|_| {
                (0..(rng.next() * 3.0) as usize)
                    .map(|_| (rng.next() * n as f32) as usize % n)
                    .collect()
            })
            .collect();
        // Reachability by search from each node.
        let reach: Vec<Vec<bool>> = (0..n)
            .map(|s| {
                let mut seen = vec![false; n];
                let mut todo = vec![s];
                seen[s] = true;
                while let Some(v) = todo.pop() {
                    for &w in &out[v] {
                        if !seen[w] {
                            seen[w] = true;
                            todo.push(w);
                        }
                    }
                }
                seen
            })
            .collect();
        let size = |v: usize| (0..n).filter(|&w| reach[v][w] && reach[w][v]).count();
        let largest = (0..n).map(size).max().unwrap();
        let kept = largest_component(&out).unwrap();
        let members: Vec<usize> = (0..n).filter(|&v| kept[v]).collect();
        assert_eq!(members.len(), largest, "case {case}");
        for &a in &members {
            for &b in &members {
                assert!(reach[a][b], "case {case}: {a} does not reach {b}");
            }
        }
    }
}

#[test]
fn a_synthesized_minute_never_jumps_and_is_made_of_source_frames() {
    let Some(clips) = games105() else { return };
    let options = GraphOptions::default();
    let clips = MotionGraph::prepare(&clips, &options).unwrap();
    let graph = MotionGraph::build(&clips, &options).unwrap();
    eprintln!(
        "{} frames, threshold {:.3}, {} candidates, {} transitions kept, {} nodes",
        graph.kept.len(),
        graph.threshold,
        graph.candidates,
        graph.transitions.len(),
        graph.kept.iter().filter(|&&k| k).count()
    );
    assert!(!graph.transitions.is_empty());
    let largest_step = |c: &osteon::Clip| {
        let j = c.num_joints();
        let mut p = vec![Vec3::ZERO; c.num_frames() * j];
        c.world_positions(0..c.num_frames(), &mut p).unwrap();
        (1..c.num_frames())
            .flat_map(|f| (0..j).map(move |q| (f, q)))
            .map(|(f, q)| p[f * j + q].distance(p[(f - 1) * j + q]))
            .fold(0.0f32, f32::max)
    };
    let source_step = clips.iter().map(largest_step).fold(0.0f32, f32::max);
    for seed in 0..3 {
        let (out, report) = synth::walk(&graph, &clips, 60.0, seed).unwrap();
        assert_eq!(out.num_frames(), (60.0 / graph.frame_time).round() as usize);
        assert!(
            !report.transitions.is_empty(),
            "seed {seed}: no transition taken in a minute"
        );
        let step = largest_step(&out);
        assert!(
            step <= 1.5 * source_step,
            "seed {seed}: a step of {step}, sources at most {source_step}"
        );
        // Every frame outside a blend is its segment's source frame: every joint but
        // the root exactly, the root turned about the vertical.
        let k = graph.window;
        let in_blend = |f: usize| {
            report
                .transitions
                .iter()
                .any(|t| f >= t.frame && f < t.frame + k)
        };
        let mut f = 0;
        let mut seg = report.segments.iter();
        let mut checked = 0;
        while f < out.num_frames() {
            if in_blend(f) {
                f += 1;
                continue;
            }
            let s = seg
                .next()
                .expect("a segment for each stretch outside blends");
            for src in s.start..=s.end {
                if f >= out.num_frames() {
                    break;
                }
                let (a, b) = (out.frame(f), clips[s.source].frame(src));
                for q in 1..out.num_joints() {
                    assert_eq!(
                        a.rotations[q], b.rotations[q],
                        "seed {seed}, frame {f}, joint {q}"
                    );
                }
                // The root's rotation differs by a turn about Y only.
                let d = (a.rotations[0] * b.rotations[0].inverse()).normalize();
                let (axis, angle) = d.to_axis_angle();
                assert!(
                    angle < 1e-4 || axis.abs().distance(Vec3::Y) < 1e-3,
                    "seed {seed}, frame {f}"
                );
                assert!((a.translations[0].y - b.translations[0].y).abs() < 1e-3);
                f += 1;
                checked += 1;
            }
        }
        eprintln!(
            "seed {seed}: {} transitions, {checked} of {} frames outside blends",
            report.transitions.len(),
            out.num_frames()
        );
        assert!(
            checked > out.num_frames() / 3,
            "seed {seed}: {checked} frames checked"
        );
        let _ = Quat::IDENTITY;
    }
}

/// The distance from `p` to the polyline `path` (floor points).
fn off_path(p: osteon::glam::Vec2, path: &[osteon::glam::Vec2]) -> f32 {
    path.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            p.distance(a + (b - a) * t)
        })
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn a_walk_follows_a_path_on_the_floor() {
    use osteon::glam::Vec2;
    use osteon::motion::path::{follow, FloorPath, PathOptions};
    let Some(clips) = games105() else { return };
    let options = GraphOptions::default();
    let clips = MotionGraph::prepare(&clips, &options).unwrap();
    let graph = MotionGraph::build(&clips, &options).unwrap();
    // A straight line, a circle walked anticlockwise (the clips turn left) and a
    // square (whose corners the clips can only turn on the spot, slowly: by idling
    // through transitions).
    let radius = 4.0f32;
    let circle: Vec<Vec2> = (0..=48)
        .map(|i| {
            let a = i as f32 / 48.0 * std::f32::consts::TAU;
            Vec2::new(radius * (1.0 - a.cos()), radius * a.sin())
        })
        .collect();
    let paths: [Vec<Vec2>; 3] = [
        vec![Vec2::new(0.0, 0.0), Vec2::new(8.0, 0.0)],
        circle,
        vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 5.0),
            Vec2::new(-5.0, 5.0),
            Vec2::new(-5.0, 0.0),
            Vec2::new(0.0, 0.0),
        ],
    ];
    for points in paths {
        let path = FloorPath::new(&points).unwrap();
        let started = std::time::Instant::now();
        let (clip, report) = follow(&graph, &clips, &path, &PathOptions::default()).unwrap();
        let seconds = started.elapsed().as_secs_f64();
        let n = clip.num_frames();
        let root: Vec<Vec2> = (0..n)
            .map(|f| {
                let t = clip.frame(f).translations[0];
                Vec2::new(t.x, t.z)
            })
            .collect();
        let dev: Vec<f32> = root.iter().map(|&p| off_path(p, &points)).collect();
        let mean = dev.iter().sum::<f32>() / n as f32;
        let worst = dev.iter().copied().fold(0.0, f32::max);
        let end = root[n - 1].distance(*points.last().unwrap());
        let travelled: f32 = root.windows(2).map(|w| w[0].distance(w[1])).sum();
        eprintln!(
            "path of {:.1} m: {n} frames, {} transitions, off the path {mean:.3} m on average, {worst:.3} at most, ends {end:.2} m from its end, travelled {travelled:.1} m, {seconds:.2} s",
            path.length(),
            report.transitions.len()
        );
        assert!(mean < 0.25, "{mean}");
        assert!(worst < 0.8, "{worst}");
        assert!(end < 0.8, "{end}");
        assert!(travelled < 1.5 * path.length(), "{travelled}");
        // The root path is continuous: no step longer than a run's.
        let step = root
            .windows(2)
            .map(|w| w[0].distance(w[1]))
            .fold(0.0, f32::max);
        assert!(step < 0.2, "{step}");
    }
}

#[test]
fn any_block_of_the_matrix_is_the_matrix_there() {
    use osteon::motion::distance::WindowFrames;
    let Some(clips) = games105() else { return };
    let clips = MotionGraph::prepare(&clips, &GraphOptions::default()).unwrap();
    let k = 10;
    let m = DistanceMatrix::new(&clips, k).unwrap();
    let j = clips[0].num_joints();
    let frames = WindowFrames::new(&m.positions, j, &m.starts, k);
    let n = m.frames;
    // Blocks that straddle clips, the first frames, the diagonal and the last column.
    for (rows, cols) in [
        (0..n, 0..n),
        (0..7, 0..n),
        (5..60, 3..41),
        (90..200, 150..n),
        (n - 3..n, 0..9),
        (40..41, 40..41),
    ] {
        let mut out = vec![0f32; rows.len() * cols.len()];
        frames.block(rows.clone(), cols.clone(), &mut out);
        for (r, i) in rows.clone().enumerate() {
            for (c, e) in cols.clone().enumerate() {
                let (a, b) = (out[r * cols.len() + c], m.get(i, e));
                assert!(
                    (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-4 * (1.0 + b.abs()),
                    "({i}, {e}): block {a}, matrix {b}"
                );
            }
        }
    }
}

#[test]
fn the_feet_stay_planted_through_the_blends() {
    let Some(clips) = games105() else { return };
    let options = GraphOptions::default();
    let clips = MotionGraph::prepare(&clips, &options).unwrap();
    let graph = MotionGraph::build(&clips, &options).unwrap();
    let sk = clips[0].skeleton();
    let feet = osteon::ik::footlock::find_feet(sk);
    assert_eq!(feet.len(), 2);
    // How far the feet slide over the floor in blend frames during their contacts
    // (found by footlock on the walk as synthesized): what a blend between two
    // stances shows.
    let sliding =
        |c: &osteon::Clip, report: &synth::Report, contacts: &[osteon::ik::footlock::Contact]| {
            let j = c.num_joints();
            let mut p = vec![Vec3::ZERO; c.num_frames() * j];
            c.world_positions(0..c.num_frames(), &mut p).unwrap();
            let in_blend = |f: usize| {
                report
                    .transitions
                    .iter()
                    .any(|t| f > t.frame && f < t.frame + graph.window)
            };
            let mut total = 0.0;
            for ct in contacts {
                for f in ct.start + 1..=ct.end {
                    if in_blend(f) {
                        let (a, b) = (p[(f - 1) * j + ct.foot], p[f * j + ct.foot]);
                        total += ((b - a) * Vec3::new(1.0, 0.0, 1.0)).length();
                    }
                }
            }
            total
        };
    let (mut before, mut after) = (0.0, 0.0);
    for seed in 0..3 {
        let (loose, r1) = synth::walk(&graph, &clips, 60.0, seed).unwrap();
        let (planted, r2) = synth::walk_with(&graph, &clips, 60.0, seed, true).unwrap();
        assert_eq!(r1, r2);
        // Frames outside blends and the window after each are untouched, and within
        // them only the legs change.
        let k = graph.window;
        let legs: Vec<usize> = feet
            .iter()
            .flat_map(|&f| {
                let knee = sk.parent(f).unwrap();
                [f, knee, sk.parent(knee).unwrap()]
            })
            .collect();
        for f in 0..loose.num_frames() {
            let near = r1
                .transitions
                .iter()
                .any(|t| f >= t.frame && f < t.frame + 2 * k);
            for q in 0..sk.len() {
                if near && legs.contains(&q) {
                    continue;
                }
                assert_eq!(
                    loose.frame(f).rotations[q],
                    planted.frame(f).rotations[q],
                    "frame {f}, joint {q}"
                );
            }
        }
        let (_, contacts) =
            osteon::ik::footlock::footlock(&loose, Some(&feet), &Default::default()).unwrap();
        before += sliding(&loose, &r1, &contacts);
        after += sliding(&planted, &r2, &contacts);
        // And the pins make no jump: no joint steps further than in the sources.
        let step = |c: &osteon::Clip| {
            let j = c.num_joints();
            let mut p = vec![Vec3::ZERO; c.num_frames() * j];
            c.world_positions(0..c.num_frames(), &mut p).unwrap();
            (j..p.len())
                .map(|i| p[i].distance(p[i - j]))
                .fold(0.0f32, f32::max)
        };
        let source = clips.iter().map(step).fold(0.0f32, f32::max);
        assert!(
            step(&planted) <= 1.5 * source,
            "{} vs {source}",
            step(&planted)
        );
    }
    eprintln!("feet sliding in blends: {before:.3} m -> {after:.3} m (three minutes)");
    assert!(after < 0.6 * before, "{before} -> {after}");
}

#[test]
fn the_pose_metric_is_the_cores_pose_distance() {
    use osteon::motion::distance::Metric;
    let Some(clips) = games105() else { return };
    let clips = MotionGraph::prepare(&clips, &GraphOptions::default()).unwrap();
    let k = 10;
    let m = DistanceMatrix::with_metric(&clips, k, Metric::Pose).unwrap();
    let windowed = DistanceMatrix::new(&clips, k).unwrap();
    let sk = clips[0].skeleton();
    let j = sk.len();
    let model = |g: usize| {
        let (c, f) = m.locate(g);
        let mut out = vec![osteon::glam::Mat4::IDENTITY; j];
        osteon::forward_kinematics(sk, clips[c].frame(f), &mut out).unwrap();
        out
    };
    let mut rng = Rng(11);
    let mut checked = 0;
    for _ in 0..2000 {
        let (i, e) = (
            (rng.next() * m.frames as f32) as usize,
            (rng.next() * m.frames as f32) as usize,
        );
        let (a, w) = (m.get(i, e), windowed.get(i, e));
        // The same windows are valid for both metrics.
        assert_eq!(a.is_nan(), w.is_nan(), "({i}, {e})");
        if a.is_nan() {
            continue;
        }
        let want = (osteon::pose_distance(sk, &model(i), sk, &model(e + 1 - k)).unwrap()
            / j as f64)
            .sqrt();
        assert!(
            (a as f64 - want).abs() <= 1e-3 * (1.0 + want),
            "({i}, {e}): {a} vs {want}"
        );
        checked += 1;
    }
    assert!(checked > 500);
}
