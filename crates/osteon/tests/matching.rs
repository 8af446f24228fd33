//! Motion matching on the games105 clips: features that say what the capture does
//! (a straight walk's trajectory ahead, the left foot on the left), mirrored clips
//! whose features are the originals' reflected, the search against a plain f64 scan
//! on every query of a test set, and a character steered along a script that follows
//! it, turns both ways and never pops.

mod common;

use common::{games105, Rng};
use osteon::glam::{Quat, Vec3};
use osteon::motion::controller::{steer, ControllerOptions, Steer};
use osteon::motion::features::{FEATURES, GROUPS};
use osteon::motion::search::SearchScratch;
use osteon::motion::{MatchingDatabase, MatchingOptions};

const ALL: [&str; 4] = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"];

/// Row `r`'s features as they were before normalisation.
fn raw(db: &MatchingDatabase, r: usize) -> [f32; FEATURES] {
    std::array::from_fn(|d| db.row(r)[d] * db.scale[d] + db.mean[d])
}

#[test]
fn features_say_what_the_capture_does() {
    let Some(clips) = games105(&ALL) else { return };
    let db = MatchingDatabase::new(&clips, &MatchingOptions::default()).unwrap();
    assert_eq!(db.frame_time, 1.0 / 60.0);
    // Each normalised value is centred, and each group's mean spread is its weight.
    let n = db.len() as f64;
    for (g, &(name, first, count)) in GROUPS.iter().enumerate() {
        let mut spread = 0.0;
        for d in first..first + count {
            let col: Vec<f64> = (0..db.len()).map(|r| db.row(r)[d] as f64).collect();
            let mean = col.iter().sum::<f64>() / n;
            assert!(mean.abs() < 1e-3, "{name}: value {d} has mean {mean}");
            spread += (col.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        }
        let w = db.options.weights[g] as f64;
        assert!((spread / count as f64 - w).abs() < 1e-3 * w, "{name}");
    }
    // The straight walk (clip 0): a second ahead the character is ahead of itself
    // (+Z in its space) by about a second's walk, barely to the side, and faces the
    // same way; the left foot is on the left (+X), the right on the right.
    let (start, end) = (db.row_starts[0], db.row_starts[1]);
    let mut ahead = Vec::new();
    for r in start..end {
        let x = raw(&db, r);
        let (f, _) = (x[15 + 4], x[15 + 5]);
        ahead.push(x[15 + 5]);
        assert!(f.abs() < 0.25 * x[15 + 5].abs().max(0.2), "row {r}: {x:?}");
        assert!(x[21 + 5] > 0.95, "row {r} faces {}", x[21 + 5]);
        assert!(
            x[0] > 0.0 && x[3] < 0.0,
            "row {r}: feet at x {} and {}",
            x[0],
            x[3]
        );
    }
    ahead.sort_by(f32::total_cmp);
    let median = ahead[ahead.len() / 2];
    assert!(
        (0.6..2.0).contains(&median),
        "a walk goes {median} m a second"
    );
    // The run goes further a second than the walk, the idle nowhere.
    let median_of = |c: usize| {
        let mut v: Vec<f32> = (db.row_starts[c]..db.row_starts[c + 1])
            .map(|r| raw(&db, r)[15 + 5])
            .collect();
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    assert!(
        median_of(2) > 1.8 * median,
        "run {} walk {median}",
        median_of(2)
    );
    assert!(median_of(3).abs() < 0.2, "idle {}", median_of(3));
}

#[test]
fn mirrored_clips_have_the_reflected_features() {
    let Some(clips) = games105(&["walk_and_turn_left"]) else {
        return;
    };
    let o = MatchingOptions {
        mirror: true,
        ..MatchingOptions::default()
    };
    let db = MatchingDatabase::new(&clips, &o).unwrap();
    assert_eq!(db.clips.len(), 2);
    let rows = db.row_starts[1];
    assert_eq!(db.row_starts[2] - rows, rows);
    // Reflection x -> -x in character space: x values negated, feet swapped, and the
    // turn left becomes a turn right.
    let mut worst = 0.0f32;
    for r in 0..rows {
        let (a, b) = (raw(&db, r), raw(&db, rows + r));
        let mut want = a;
        for (d, w) in want.iter_mut().enumerate() {
            let foot = |i: usize| {
                if i < 12 {
                    ((i % 6) + 3) % 6 + (i / 6) * 6
                } else {
                    i
                }
            };
            let src = a[foot(d)];
            let is_x = match d {
                0..=14 => d % 3 == 0,
                _ => (d - 15) % 2 == 0,
            };
            *w = if is_x { -src } else { src };
        }
        for d in 0..FEATURES {
            worst = worst.max((b[d] - want[d]).abs());
        }
    }
    assert!(worst < 2e-3, "largest difference {worst}");
    // The original turns left: its facing a second on is to its left (+X side).
    let x = raw(&db, rows / 2);
    let y = raw(&db, rows + rows / 2);
    assert!(
        x[21 + 4] > 0.1 && y[21 + 4] < -0.1,
        "{} {}",
        x[21 + 4],
        y[21 + 4]
    );
}

#[test]
fn the_search_equals_a_plain_scan_on_every_query() {
    let Some(clips) = games105(&ALL) else { return };
    let o = MatchingOptions {
        mirror: true,
        ..MatchingOptions::default()
    };
    let db = MatchingDatabase::new(&clips, &o).unwrap();
    let mut rng = Rng(0xDEADBEEF);
    let mut scratch = SearchScratch::default();
    let mut found = Vec::new();
    let mut pruned = 0;
    for q in 0..600 {
        // Rows with noise (what a controller asks), and points away from everything.
        let base = (rng.next() * db.len() as f32) as usize % db.len();
        let noise = if q % 3 == 2 { 3.0 } else { 0.3 };
        let query: Vec<f32> = db
            .row(base)
            .iter()
            .map(|&x| x + noise * (rng.next() - 0.5))
            .collect();
        let k = [1, 4, 10][q % 3];
        db.index.nearest(&query, k, &mut scratch, &mut found);
        let mut naive: Vec<(f64, usize)> = (0..db.len())
            .map(|r| {
                let d = db
                    .row(r)
                    .iter()
                    .zip(&query)
                    .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
                    .sum::<f64>();
                (d, r)
            })
            .collect();
        naive.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert_eq!(found.len(), k);
        for (i, (g, n)) in found.iter().zip(&naive).enumerate() {
            let close = (g.0 as f64 - n.0).abs() <= 1e-4 * (1.0 + n.0);
            assert!(close, "query {q}, rank {i}: {} vs {}", g.0, n.0);
            assert!(
                g.1 == n.1 || close,
                "query {q}, rank {i}: row {} vs {}",
                g.1,
                n.1
            );
        }
        if found[0].1 != base {
            pruned += 1;
        }
    }
    assert!(pruned > 0);
}

/// The largest distance any joint moves between two frames of `clip`.
fn largest_step(clip: &osteon::Clip) -> f32 {
    let j = clip.num_joints();
    let mut pos = vec![Vec3::ZERO; clip.num_frames() * j];
    clip.world_positions(0..clip.num_frames(), &mut pos)
        .unwrap();
    pos.chunks_exact(j)
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(w[1])
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f32::max)
        })
        .fold(0.0, f32::max)
}

#[test]
fn a_steered_character_follows_turns_both_ways_and_never_pops() {
    let Some(clips) = games105(&ALL) else { return };
    let o = MatchingOptions {
        mirror: true,
        ..MatchingOptions::default()
    };
    let db = MatchingDatabase::new(&clips, &o).unwrap();
    let source = db.clips.iter().map(largest_step).fold(0.0, f32::max);
    // 60 fps: walk north 4 s, turn to walk east 4 s, run west 4 s, stand 3 s.
    let phases: [(Vec3, usize); 4] = [
        (Vec3::new(0.0, 0.0, 1.3), 240),
        (Vec3::new(1.3, 0.0, 0.0), 240),
        (Vec3::new(-3.5, 0.0, 0.0), 240),
        (Vec3::ZERO, 180),
    ];
    let script = |f: usize| {
        let mut t = f;
        for (v, n) in phases {
            if t < n {
                return Steer {
                    velocity: v,
                    facing: None,
                };
            }
            t -= n;
        }
        Steer::default()
    };
    let frames: usize = phases.iter().map(|p| p.1).sum();
    let (clip, trace) = steer(&db, ControllerOptions::default(), frames, script).unwrap();
    let (hard, _) = steer(
        &db,
        ControllerOptions {
            halflife: 0.0,
            ..ControllerOptions::default()
        },
        frames,
        script,
    )
    .unwrap();
    let (smooth, popping) = (largest_step(&clip), largest_step(&hard));
    println!(
        "switches {}, largest joint step {smooth:.4} (without inertialization {popping:.4}, sources {source:.4})",
        trace.switches.len()
    );
    assert!(trace.switches.len() >= 4);
    assert!(smooth <= 1.5 * source, "{smooth} vs sources {source}");
    assert!(popping > smooth, "{popping} vs {smooth}");
    // At the end of each moving phase the character goes the asked way at about the
    // asked speed, and stays near the simulation.
    let mut end = 0;
    for (v, n) in phases {
        end += n;
        let (a, b) = (&trace.characters[end - 31], &trace.characters[end - 1]);
        let moved = Vec3::new(b.x - a.x, 0.0, b.z - a.z) * 2.0;
        let here = Vec3::new(b.x, 0.0, b.z);
        let gap = trace.simulation[end - 1].distance(here);
        println!(
            "asked {v}, went {moved}, facing {:.2}, {gap:.2} from the simulation",
            b.angle
        );
        // The simulation is kept within 0.3 rest sizes (0.64 m here) of the character.
        assert!(gap < 0.7, "{gap}");
        if v.length() > 0.0 {
            assert!(
                moved.normalize().dot(v.normalize()) > 0.8,
                "asked {v}, went {moved}"
            );
            assert!(
                (0.5..1.6).contains(&(moved.length() / v.length())),
                "asked {v}, went {moved}"
            );
            let facing = Vec3::new(b.angle.sin(), 0.0, b.angle.cos());
            assert!(
                facing.dot(v.normalize()) > 0.8,
                "asked {v}, faces {}",
                b.angle
            );
        } else {
            assert!(moved.length() < 0.3, "standing, went {moved}");
        }
    }
    // The root never leaves the floor's height range of the sources.
    let r = db.body.root;
    let ys: Vec<f32> = (0..clip.num_frames())
        .map(|f| clip.frame(f).translations[r].y)
        .collect();
    assert!(
        ys.iter().all(|&y| (0.5..1.2).contains(&y)),
        "{:?}",
        ys.iter()
            .fold((9.0f32, 0.0f32), |a, &y| (a.0.min(y), a.1.max(y)))
    );
    let q = clip.frame(frames - 1).rotations[r];
    assert!(q.is_normalized() && q != Quat::IDENTITY);
}
